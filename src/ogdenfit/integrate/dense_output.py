"""Dense output of a Rosenbrock integration: the solution between its step nodes.

Each accepted step stores its end state and two coefficient vectors of the method's
continuous extension (:func:`dense_eval`, order 3 for RODAS4); :class:`RosenbrockDense`
evaluates it at any time (vectorised; compiled for many times when numba is there, see
:mod:`ogdenfit.integrate.dense_compiled`), one component at a time (root finding), or at the
steps' midpoints. Build it from a :class:`~ogdenfit.integrate.ivp.StepLog`
(:meth:`RosenbrockDense.from_log`) or from the arrays that
:func:`~ogdenfit.integrate.rodas4.rodas4_steps` returns (concatenated over the pieces, with
the starting node in front).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.integrate import jit
from ogdenfit.integrate.ivp import StepLog

Array = NDArray[np.float64]


def dense_eval(y0: Array, y1: Array, h1: Array, h2: Array, theta: Array | float) -> Array:
    """RODAS4 continuous extension at fractions ``theta`` of a step (broadcasting):
    ``(1 - theta) y0 + theta y1 + theta (1 - theta) (h1 + theta h2)``."""
    th = np.asarray(theta, dtype=float)
    return (1.0 - th) * y0 + th * y1 + th * (1.0 - th) * (h1 + th * h2)


class RosenbrockDense:
    """Dense output of the RODAS4 steps (nodes + per-step polynomial coefficients).

    Parameters
    ----------
    t : ndarray, shape (S + 1,)
        Node times, strictly increasing.
    y : ndarray, shape (S + 1, N)
        States at the nodes.
    h1, h2 : ndarray, shape (S, N)
        Dense-output coefficients of each step (zero: the chord).
    """

    def __init__(self, t: Array, y: Array, h1: Array, h2: Array):
        self.t = t
        self.y = y
        self.h1 = h1
        self.h2 = h2

    @classmethod
    def from_log(cls, log: StepLog) -> RosenbrockDense:
        y = np.asarray(log.y, dtype=float)
        n = y.shape[1]
        return cls(
            np.asarray(log.t, dtype=float),
            y,
            np.asarray(log.h1, dtype=float).reshape(len(log.h1), n),
            np.asarray(log.h2, dtype=float).reshape(len(log.h2), n),
        )

    def scalar(self, t: float, j: int) -> float:
        """Component ``j`` at time ``t`` (fast path for root finding)."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        i = min(max(i, 0), self.t.size - 2)
        th = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        y0 = self.y[i, j]
        y1 = self.y[i + 1, j]
        return (1.0 - th) * y0 + th * y1 + th * (1.0 - th) * (self.h1[i, j] + th * self.h2[i, j])

    def __call__(self, times: ArrayLike) -> Array:
        t = np.atleast_1d(np.asarray(times, dtype=float))
        ns = self.t.size - 1
        if ns == 0:
            return np.repeat(self.y[:1], t.size, axis=0)
        if t.size > 16 and jit.enabled():  # the same polynomial, compiled
            from ogdenfit.integrate.dense_compiled import dense_at

            return dense_at(self.t, self.y, self.h1, self.h2, np.ravel(t))
        idx = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, ns - 1)
        dt = self.t[idx + 1] - self.t[idx]
        th = ((t - self.t[idx]) / dt)[:, None]
        return dense_eval(self.y[idx], self.y[idx + 1], self.h1[idx], self.h2[idx], th)

    def midpoints(self) -> tuple[Array, Array]:
        tm = 0.5 * (self.t[:-1] + self.t[1:])
        ym = dense_eval(self.y[:-1], self.y[1:], self.h1, self.h2, 0.5)
        return tm, ym
