"""Binary states and transitions read from recorded stretches, robust to noise.

The rule is the simulator's (:mod:`ogdenfit.simulation.events`): a chamber's bit is the
direction of the last threshold it crossed, rising past ``lam_A`` or ``lam_B`` -> 1, falling
below either -> 0. A recorded stretch is noisy, so a crossing counts only once it is
*confirmed* by a margin: for each threshold ``theta`` a chamber has a side, above or below,
which changes only when a frame lies beyond ``theta + m s`` (now above) or below
``theta - m s`` (now below), with ``s`` the frame's noise sd and ``m`` the margin (default
:data:`MARGIN` = 3). Noise about a threshold inside that dead band never flips a bit
(hysteresis). A confirmed change of side that changes the bit is a *recorded transition*.

Its time is bracketed by the last frame beyond the band on the old side and the confirming
frame: the chamber is known to be on the old side at the first and on the new at the second,
whatever the noise. A snap from outside the band gives two consecutive frames; a frame inside
the band before the jump (a chamber that crept up to ``lam_A`` before it snapped) widens the
bracket by that frame. The estimate inside the bracket is the last raw crossing of ``theta``
(no margin), linearly interpolated between the two frames that straddle it; the interval
between those two frames is the transition's local frame interval (``gap``).

At the first frame each threshold's side is the raw one (``lam > theta``) and the bits follow
the simulator's initial labelling (:meth:`ogdenfit.simulation.events.Thresholds.initial_labels`).
A snap that crosses both thresholds between two frames crosses the nearer one first (rising:
``lam_A`` then ``lam_B``), as it does in the simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.chamber import LimitPoints
from ogdenfit.simulation.events import Thresholds, state_string

__all__ = ["MARGIN", "RecordedStates", "RecordedTransition", "read_states", "state_sequence"]

Array = NDArray[np.float64]

#: confirmation margin, in noise sd
MARGIN = 3.0


@dataclass(frozen=True)
class RecordedTransition:
    """One change of a chamber's bit read from a recording (times on the recording's clock).

    Attributes
    ----------
    chamber : int
        1-based chamber number.
    direction : int
        +1 rising (bit to 1), -1 falling (bit to 0).
    threshold : str
        ``"lam_a"`` or ``"lam_b"``: the threshold whose crossing changed the bit.
    before, after : float
        The bracket, s: the last frame beyond the margin on the old side, and the first
        beyond it on the new side (the confirming frame).
    estimate : float
        The last raw crossing of the threshold inside the bracket, linearly interpolated
        between the two frames that straddle it, s.
    gap : float
        The interval between those two frames (the local frame interval), s.
    frame_before, frame_after : int
        Row indices of the bracket's frames in the recording.
    """

    chamber: int
    direction: int
    threshold: str
    before: float
    after: float
    estimate: float
    gap: float
    frame_before: int
    frame_after: int


@dataclass(frozen=True)
class RecordedStates:
    """States read from a recording.

    Attributes
    ----------
    initial : tuple of int
        Bits at the first frame, chamber 1 first.
    transitions : tuple of RecordedTransition
        Sorted by ``estimate`` (ties by chamber).
    labels : ndarray of int, shape (M, N)
        Each chamber's bit at each frame (after that frame's confirmed crossings).
    """

    initial: tuple[int, ...]
    transitions: tuple[RecordedTransition, ...]
    labels: NDArray[np.int64]

    def states(self) -> list[str]:
        """The sequence of distinct states, transitions taken in the order of ``transitions``."""
        return state_sequence(self.initial, self.transitions)


def state_sequence(initial: Sequence[int], transitions: Sequence[RecordedTransition]) -> list[str]:
    """Distinct consecutive states (chamber 1 rightmost) from bits and ordered transitions."""
    bits = list(initial)
    seq = [state_string(bits)]
    for tr in transitions:
        bits[tr.chamber - 1] = 1 if tr.direction > 0 else 0
        s = state_string(bits)
        if s != seq[-1]:
            seq.append(s)
    return seq


def _thresholds(limit: LimitPoints | None) -> list[tuple[str, float]]:
    if limit is None:
        return []
    out = [("lam_a", float(limit.lam_a))]
    if limit.lam_b is not None:
        out.append(("lam_b", float(limit.lam_b)))
    return out


def _beyond(value: float, theta: float, band: float, side: int) -> bool:
    """True when ``value`` lies beyond ``theta`` by more than ``band`` on ``side`` (+1 above)."""
    band = band if np.isfinite(band) else 0.0
    return bool(value > theta + band) if side > 0 else bool(value < theta - band)


def _read_chamber(
    t: Array, y: Array, sd: Array, limit: LimitPoints | None, chamber: int, margin: float
) -> tuple[int, list[RecordedTransition], NDArray[np.int64]]:
    """Initial bit, transitions and per-frame bits of one chamber (NaN frames skipped)."""
    labels = np.zeros(t.size, dtype=np.int64)
    ok = np.flatnonzero(np.isfinite(y))
    ths = _thresholds(limit)
    if ok.size == 0 or not ths:
        return 0, [], labels
    lam_a = float(limit.lam_a) if limit is not None else np.nan
    lam_b = float(limit.lam_b) if limit is not None and limit.lam_b is not None else np.nan
    y0 = y[ok[0]]
    bit = Thresholds(np.array([lam_a]), np.array([lam_b])).initial_labels(np.array([y0]))[0]
    bit0 = bit
    side = {name: 1 if y0 > theta else -1 for name, theta in ths}
    out: list[RecordedTransition] = []
    labels[: ok[0] + 1] = bit
    for pos in range(1, ok.size):
        k = ok[pos]
        band = margin * sd[k] if np.isfinite(sd[k]) else 0.0
        changes = []
        for name, theta in ths:
            if side[name] < 0 and y[k] > theta + band:
                changes.append((theta, name, 1))
            elif side[name] > 0 and y[k] < theta - band:
                changes.append((theta, name, -1))
        # a jump crosses the nearer threshold first: rising in ascending, falling descending
        changes.sort(key=lambda c: c[0] * c[2])
        for theta, name, d in changes:
            side[name] = d
            if (1 if d > 0 else 0) == bit:
                continue
            bit = 1 if d > 0 else 0
            # the bracket: the last frame confirmed on the old side (beyond the band)
            # and the confirming frame; the estimate interpolates the last raw crossing
            lo = pos - 1
            while lo > 0 and not _beyond(y[ok[lo]], theta, margin * sd[ok[lo]], -d):
                lo -= 1
            q = pos - 1
            while q > lo and (y[ok[q]] > theta if d > 0 else y[ok[q]] < theta):
                q -= 1
            fa, fb = int(ok[q]), int(ok[q + 1])
            ya, yb = y[fa], y[fb]
            frac = (theta - ya) / (yb - ya) if yb != ya else 0.5
            est = t[fa] + float(np.clip(frac, 0.0, 1.0)) * (t[fb] - t[fa])
            out.append(
                RecordedTransition(
                    chamber,
                    d,
                    name,
                    float(t[ok[lo]]),
                    float(t[k]),
                    float(est),
                    float(t[fb] - t[fa]),
                    int(ok[lo]),
                    int(k),
                )
            )
        nxt = ok[pos + 1] if pos + 1 < ok.size else t.size
        labels[k:nxt] = bit
    return bit0, out, labels


def read_states(
    time: ArrayLike,
    stretch: ArrayLike,
    limit_points: Sequence[LimitPoints | None],
    noise_sd: ArrayLike,
    margin: float = MARGIN,
) -> RecordedStates:
    """Read the bits and transitions of every chamber from recorded stretches.

    Parameters
    ----------
    time : array_like, shape (M,)
        Frame times, s (the recording's clock), strictly increasing.
    stretch : array_like, shape (M, N)
        Recorded stretches; NaN frames are skipped for that chamber.
    limit_points : sequence of LimitPoints or None, length N
        Each chamber's thresholds (``Chain.limit_points``); None for a monotone chamber,
        whose bit is always 0.
    noise_sd : array_like, shape (M, N), (N,) or scalar
        Stretch noise sd per frame and chamber (sets the confirmation band).
    margin : float
        Confirmation margin in noise sd (>= 0).

    Returns
    -------
    RecordedStates
    """
    t = np.asarray(time, dtype=float)
    lam = np.asarray(stretch, dtype=float)
    if lam.ndim != 2 or lam.shape[0] != t.size:
        raise ValueError(f"stretch must have shape ({t.size}, N); got {lam.shape}")
    n = lam.shape[1]
    if len(limit_points) != n:
        raise ValueError(f"limit_points has {len(limit_points)} entries for {n} chambers")
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a finite number >= 0 (noise sd); got {margin!r}")
    sd = np.broadcast_to(np.asarray(noise_sd, dtype=float), lam.shape)
    initial, trans, labels = [], [], np.zeros(lam.shape, dtype=np.int64)
    for j in range(n):
        b0, tr, lab = _read_chamber(t, lam[:, j], sd[:, j], limit_points[j], j + 1, margin)
        initial.append(b0)
        trans.extend(tr)
        labels[:, j] = lab
    trans.sort(key=lambda r: (r.estimate, r.chamber))
    return RecordedStates(tuple(initial), tuple(trans), labels)
