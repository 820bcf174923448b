"""The Rosenbrock continuous extension, compiled (numba): one step, and many times at once.

Imported by :class:`ogdenfit.integrate.dense_output.RosenbrockDense` for many evaluation
times, and by the compiled event location of :mod:`ogdenfit.simulation.event_kernels`.
"""

from __future__ import annotations

import numpy as np

from ogdenfit.integrate.jit import jitable, njit


@jitable
def dense_step(y0, y1, a1, a2, th):  # pragma: no cover - compiled
    """RODAS4 continuous extension at fraction ``th`` of a step (as ``dense_eval``)."""
    return (1.0 - th) * y0 + th * y1 + th * (1.0 - th) * (a1 + th * a2)


@njit(cache=True)
def dense_at(t, y, h1, h2, times):  # pragma: no cover - compiled
    """The dense solution at ``times`` (any order), shape (len(times), N).

    The step containing each time is found by bisection, as ``np.searchsorted(t, time,
    side="right") - 1`` clipped to the steps (times outside extrapolate the first or last
    step's polynomial, as the numpy path does).
    """
    n = y.shape[1]
    m = times.size
    out = np.empty((m, n))
    ns = t.size - 1
    for r in range(m):
        x = times[r]
        if ns == 0:
            for i in range(n):
                out[r, i] = y[0, i]
            continue
        k = np.searchsorted(t, x, side="right") - 1
        k = min(max(k, 0), ns - 1)
        th = (x - t[k]) / (t[k + 1] - t[k])
        for i in range(n):
            out[r, i] = dense_step(y[k, i], y[k + 1, i], h1[k, i], h2[k, i], th)
    return out
