"""Event location on a dense solution: threshold crossings, state labels, snaps, checks.

Everything here works on a solution already integrated (the step nodes plus a dense
interpolant), so that locating events never perturbs the step-size control. Sign changes are
looked for at the step nodes *and* at the middle of every step (one dense evaluation per step,
vectorised), then each bracketed crossing is located by Brent's method on the dense output.
Nothing is found by scanning output samples.

State labels (documented in the README, "Simulation"):
  every bistable chamber has two thresholds, its pressure maximum ``lam_A`` and the following
  minimum ``lam_B``. A chamber's bit is the direction of the last threshold it crossed:
  rising past ``lam_A`` or ``lam_B`` makes it ``1``, falling below either makes it ``0``.
  So below ``lam_A`` it is always ``0`` and above ``lam_B`` always ``1``; inside the bistable
  window ``lam_A < lam < lam_B`` (the falling branch of p(lam)) it is ``1`` if it came from
  the small branch and ``0`` if it came from the big one: the bit flips the moment a chamber
  *leaves* its stable branch, towards the branch it is heading for. A chamber with a maximum
  but no minimum uses ``lam_A`` alone; a chamber with a monotone p(lam) is always ``0``.

Snap or continuous: a label change is a *snap* when the chain is unstable (it has a growing
mode, :func:`ogdenfit.simulation.chain_ode.stability_indicator` < 0) at some time while that chamber
is inside its window on the transit that the label change begins (or ends); otherwise the
chamber moved through the window along stable equilibria and the change is *continuous*.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Crossing:
    """One located crossing of a threshold by one chamber (0-based index)."""

    t: float
    chamber: int
    threshold: str  # "lam_a" | "lam_b" | "stability" | ...
    direction: int  # +1 rising, -1 falling


def locate_crossings(
    t_fine: Array,
    g_fine: Array,
    scalar: Callable[[float, int], float] | None,
    name: str,
    xtol: float,
) -> list[Crossing]:
    """Sign changes of ``g`` (shape (M, K)) between consecutive fine times, located exactly.

    Parameters
    ----------
    t_fine : ndarray, shape (M,)
        Increasing times (step nodes and step midpoints).
    g_fine : ndarray, shape (M, K)
        Event functions at those times (NaN columns are ignored).
    scalar : callable or None
        ``scalar(t, k)``: event function ``k`` at any time ``t`` (dense output); None
        locates by linear interpolation between the fine times (enough only where the
        ordering of events matters: across a kink of ``g`` between the samples, e.g. the
        stability indicator's where a chamber enters its window, it can be far off).
    name : str
        Threshold name recorded on each crossing.
    xtol : float
        Absolute time tolerance of the root finder, s.
    """
    if g_fine.size == 0 or t_fine.size < 2:
        return []
    pos = g_fine > 0
    valid = np.isfinite(g_fine)
    change = (pos[1:] != pos[:-1]) & valid[1:] & valid[:-1]
    out: list[Crossing] = []
    if scalar is not None and change.any():
        from scipy.optimize import brentq  # here: a compiled analysis never needs scipy
    for i, k in zip(*np.nonzero(change), strict=True):
        ta, tb = float(t_fine[i]), float(t_fine[i + 1])
        ga, gb = float(g_fine[i, k]), float(g_fine[i + 1, k])
        if ga == 0.0:
            tc = ta
        elif gb == 0.0:
            tc = tb
        elif scalar is None:
            tc = ta + (tb - ta) * ga / (ga - gb)
        else:
            try:
                tc = float(brentq(lambda t, k=k: scalar(t, int(k)), ta, tb, xtol=xtol, rtol=1e-12))
            except ValueError:  # dense output disagrees with the nodes at round-off level
                tc = ta + (tb - ta) * ga / (ga - gb)
        out.append(Crossing(tc, int(k), name, 1 if gb > ga else -1))
    out.sort(key=lambda c: (c.t, c.chamber))
    return out


def episodes(
    t0: float, t_end: float, negative_at_start: bool, crossings: list[Crossing]
) -> list[tuple[float, float]]:
    """Intervals on which a scalar event function is negative, from its crossings."""
    out = []
    start = t0 if negative_at_start else None
    for c in crossings:
        if c.direction < 0 and start is None:
            start = c.t
        elif c.direction > 0 and start is not None:
            out.append((start, c.t))
            start = None
    if start is not None:
        out.append((start, t_end))
    return out


@dataclass(frozen=True)
class Thresholds:
    """Per-chamber thresholds: ``lam_a`` (nan when monotone), ``lam_b`` (nan when absent)."""

    lam_a: Array
    lam_b: Array

    def initial_labels(self, lam0: Array) -> list[int]:
        """Labels at t0 (no history): 0 below lam_A, 1 above lam_B, in the window 1 if nearer
        lam_A than lam_B in log-stretch (it most likely came from the small branch)."""
        return self.start(lam0)[0]

    def inside(self, lam: Array) -> NDArray[np.bool_]:
        """:meth:`in_window` of every chamber at stretches ``lam`` (shape (N,))."""
        return np.array(self.start(lam)[1], dtype=bool)

    def start(self, lam0: Array) -> tuple[list[int], list[bool]]:
        """:meth:`initial_labels` and :meth:`inside` at ``lam0`` together, in one pass over
        Python floats (numpy's per-call overhead was most of a short chain's labelling)."""
        lam = np.asarray(lam0, dtype=float).tolist()
        a_all = np.asarray(self.lam_a, dtype=float).tolist()
        b_all = np.asarray(self.lam_b, dtype=float).tolist()
        labels, inside = [], []
        for x, a, b in zip(lam, a_all, b_all, strict=True):
            has_a, has_b = math.isfinite(a), math.isfinite(b)
            above_a = has_a and x > a
            ins = above_a and (not has_b or x < b)
            label = above_a and (not has_b or x >= b)
            if ins and has_b:  # in the window: the nearer threshold
                label = math.log(x / a) < math.log(b / x)
            labels.append(int(label))
            inside.append(bool(ins))
        return labels, inside

    def in_window(self, lam: float, j: int) -> bool:
        a, b = self.lam_a[j], self.lam_b[j]
        if not np.isfinite(a):
            return False
        return bool(lam > a and (not np.isfinite(b) or lam < b))


def state_string(labels: list[int]) -> str:
    """State string with chamber 1 rightmost: labels [1, 0] (chamber 1 big) -> '01'."""
    return "".join(str(b) for b in reversed(labels))


@dataclass(frozen=True)
class Transition:
    """One change of a chamber's bit."""

    t: float
    chamber: int  # 1-based
    before: str
    after: str
    kind: str  # "snap" | "continuous"
    crossing: str  # e.g. "rose past lam_a"
    stretch: float


def label_transitions(
    thresholds: Thresholds,
    lam0: Array,
    crossings: list[Crossing],
    unstable: list[tuple[float, float]],
    t_end: float,
    stretch_at: Callable[[float, int], float],
) -> tuple[list[Transition], list[int], list[list[tuple[float, float]]]]:
    """Apply the labelling rule to time-ordered threshold crossings.

    Returns
    -------
    transitions : list of Transition
    labels0 : list of int
        Labels at the start.
    windows : list (per chamber) of intervals spent inside the bistable window.
    """
    n = lam0.size
    labels, inside = thresholds.start(lam0)
    labels0 = list(labels)
    entered = [0.0 if inside[j] else math.nan for j in range(n)]
    windows: list[list[tuple[float, float]]] = [[] for _ in range(n)]
    # first pass: window intervals per chamber
    ev = sorted(crossings, key=lambda c: (c.t, c.chamber))
    ins = list(inside)
    ent = list(entered)
    t_first = 0.0
    for c in ev:
        j = c.chamber
        enter = (c.threshold == "lam_a" and c.direction > 0) or (
            c.threshold == "lam_b" and c.direction < 0
        )
        if enter and not ins[j]:
            ins[j] = True
            ent[j] = c.t
        elif not enter and ins[j]:
            ins[j] = False
            windows[j].append((ent[j], c.t))
    for j in range(n):
        if ins[j]:
            windows[j].append((ent[j] if np.isfinite(ent[j]) else t_first, t_end))

    def window_containing(j: int, t: float, side: str) -> tuple[float, float] | None:
        for a, b in windows[j]:
            if side == "start" and abs(a - t) <= 1e-9 * max(1.0, abs(t)):
                return (a, b)
            if side == "end" and abs(b - t) <= 1e-9 * max(1.0, abs(t)):
                return (a, b)
        return None

    def overlaps_unstable(iv: tuple[float, float] | None) -> bool:
        if iv is None:
            return False
        a, b = iv
        return any(u0 < b and u1 > a for u0, u1 in unstable)

    out: list[Transition] = []
    for c in ev:
        j = c.chamber
        new = 1 if c.direction > 0 else 0
        if new == labels[j]:
            continue
        before = state_string(labels)
        labels[j] = new
        after = state_string(labels)
        enter = (c.threshold == "lam_a" and c.direction > 0) or (
            c.threshold == "lam_b" and c.direction < 0
        )
        iv = window_containing(j, c.t, "start" if enter else "end")
        kind = "snap" if overlaps_unstable(iv) else "continuous"
        verb = "rose past" if c.direction > 0 else "fell below"
        out.append(
            Transition(c.t, j + 1, before, after, kind, f"{verb} {c.threshold}", stretch_at(c.t, j))
        )
    return out, labels0, windows


def window_overlaps(
    windows: list[list[tuple[float, float]]], groups: tuple[tuple[int, ...], ...]
) -> list[tuple[float, float, tuple[int, ...]]]:
    """Intervals on which two or more identical chambers are inside their window together.

    Returns ``(start, end, chambers)`` with 1-based chamber numbers.
    """
    out = []
    for g in groups:
        if len(g) < 2:
            continue
        edges = []
        for j in g:
            for a, b in windows[j]:
                edges.append((a, 1, j))
                edges.append((b, -1, j))
        edges.sort(key=lambda e: (e[0], e[1]))
        active: set[int] = set()
        start = None
        for t, d, j in edges:
            if d > 0:
                active.add(j)
                if len(active) == 2 and start is None:
                    start = t
            else:
                if len(active) == 2 and start is not None:
                    out.append((start, t, tuple(sorted(k + 1 for k in active))))
                    start = None
                active.discard(j)
    return out
