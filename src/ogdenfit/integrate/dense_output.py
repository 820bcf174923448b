"""Dense output of a Rosenbrock integration: the solution between its step nodes.

Each accepted step stores its end state and two coefficient vectors of the method's
continuous extension; :class:`RosenbrockDense` evaluates it at any time (vectorised), one
component at a time (root finding), or at the steps' midpoints.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.integrate import jit
from ogdenfit.integrate.rodas4 import StepLog, dense_eval

Array = NDArray[np.float64]


class RosenbrockDense:
    """Dense output of the RODAS4 steps (nodes + per-step polynomial coefficients)."""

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
