"""Merging a sampled inflow's frame intervals into few linear ramps, within a bound.

A recording's pump is known at its frames; :meth:`Protocol.from_recording
<ogdenfit.simulation.protocol.Protocol.from_recording>` drives the chain with the linear
interpolant ``L(t)`` of those samples. Integration restarts at every ramp, so one ramp per
frame interval is slow when the pump runs at a few constant rates over thousands of frames.
:func:`merge_ramps` keeps only the breakpoints where ``L`` bends by more than a tolerance:

* on every kept run ``[t_a, t_b]`` the inflow is one line ``s(t)`` with
  ``|s(t) - L(t)| <= eps`` for every ``t`` in it (``eps`` absolute, m^3/s);
* ``s`` pumps exactly the volume of ``L`` over the run (the trapezoid rule on the samples),
  so the pumped volume agrees with the trapezoid rule at every kept breakpoint, and in
  between it is off by at most ``eps * min(t - t_a, t_b - t) <= eps (t_b - t_a) / 2``.

The line of a run is the chord from ``(t_a, q_a)`` to ``(t_b, q_b)`` shifted by the constant
that makes its volume the run's trapezoid sum (ramps may jump at a kept breakpoint by at
most ``2 eps``; integration restarts there anyway). Both ``s`` and ``L`` are linear between
samples, so checking ``|s - L|`` on the samples bounds it everywhere. The runs are found by a
Douglas-Peucker split (at the sample farthest from the run's chord, until every run fits) inside the
stretches between *forced* breakpoints: a sample that sits more than ``2 eps`` off the chord
of its two neighbours cannot be inside any run that fits (the run's line would be within
``eps`` of all three samples, hence its value at the middle one within ``2 eps`` of that
chord), so a noisy inflow, where almost every sample is forced, costs one vectorised pass.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]

__all__ = ["merge_ramps", "ROUNDOFF"]

#: round-off allowed on top of ``eps``, per unit of ``max|q|``: exactly collinear samples
#: (a constant rate) merge even with a tolerance of 0
ROUNDOFF = 64 * float(np.finfo(float).eps)


def merge_ramps(t: Array, q: Array, eps: float) -> tuple[Index, Array, Array]:
    """Few linear ramps that stay within ``eps`` of the samples' linear interpolant.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s, strictly increasing, finite (checked by the caller), n >= 2.
    q : ndarray, shape (n,)
        Inflow at those times (any unit; ``eps`` in the same unit), finite.
    eps : float
        Largest allowed deviation from the interpolant, >= 0, in the unit of ``q``. A
        round-off allowance of :data:`ROUNDOFF` ``* max|q|`` is added.

    Returns
    -------
    kept : ndarray of int, shape (m + 1,)
        Indices of the kept samples (the first and last always): run ``j`` is
        ``[t[kept[j]], t[kept[j + 1]]]``.
    start, end : ndarray, shape (m,)
        Inflow at the start and end of each run. A run of one frame interval keeps the
        samples themselves; a longer one has ``(start + end) / 2 * (t_b - t_a)`` equal to
        the trapezoid sum of its intervals.
    """
    n = t.size
    qmax = float(np.max(np.abs(q))) if n else 0.0
    slack = float(eps) + ROUNDOFF * qmax
    dt = np.diff(t)
    trap = 0.5 * (q[:-1] + q[1:]) * dt
    anchors = np.array([0, n - 1], dtype=np.intp)
    if n > 2:
        w = (t[2:] - t[1:-1]) / (t[2:] - t[:-2])
        bend = np.abs(q[1:-1] - (w * q[:-2] + (1.0 - w) * q[2:]))
        forced = np.flatnonzero(bend > 2.0 * slack) + 1
        anchors = np.concatenate(([0], forced, [n - 1])).astype(np.intp)
    extra: list[int] = []
    for g in np.flatnonzero(np.diff(anchors) > 1):
        extra.extend(_split(t, q, trap, int(anchors[g]), int(anchors[g + 1]), slack)[1:])
    kept = np.union1d(anchors, np.asarray(extra, dtype=np.intp)).astype(np.intp)
    a, b = kept[:-1], kept[1:]
    start = q[a].astype(float)
    end = q[b].astype(float)
    long = np.flatnonzero(b - a > 1)
    if long.size:
        # volume of each long run: its trapezoid sum (reduceat over the interval starts)
        vol = np.add.reduceat(trap, a)[long]
        shift = vol / (t[b[long]] - t[a[long]]) - 0.5 * (q[a[long]] + q[b[long]])
        start[long] += shift
        end[long] += shift
    return kept, start, end


def _chord_offsets(t: Array, q: Array, trap: Array, a: int, b: int) -> tuple[Array, float]:
    """Chord minus samples on ``a..b``, and the shift that gives the chord the run's volume:
    the run's line deviates from the samples by ``offsets + shift``."""
    span = t[b] - t[a]
    chord = q[a] + (q[b] - q[a]) * ((t[a : b + 1] - t[a]) / span)
    shift = float(np.sum(trap[a:b])) / span - 0.5 * (q[a] + q[b])
    return chord - q[a : b + 1], shift


def _split(t: Array, q: Array, trap: Array, a: int, b: int, slack: float) -> list[int]:
    """Douglas-Peucker on ``[a, b]``: the starts of runs that fit, in order (``a`` first)."""
    out: list[int] = []
    stack = [(a, b)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo == 1:
            out.append(lo)
            continue
        off, shift = _chord_offsets(t, q, trap, lo, hi)
        if float(np.max(np.abs(off + shift))) <= slack:
            out.append(lo)
            continue
        # split where the samples bend farthest from the chord (not where the shifted line
        # is farthest, which for a curved run is next to an end and would peel off one frame
        # at a time)
        k = lo + 1 + int(np.argmax(np.abs(off[1:-1])))
        stack.append((k, hi))
        stack.append((lo, k))
    return out
