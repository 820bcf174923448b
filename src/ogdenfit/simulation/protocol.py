"""The pump protocol: the single inflow ``q_0(t)`` that drives a chain.

A :class:`Protocol` is a list of :class:`Segment` s (constant steps, holds, linear ramps,
"inflate until the chain holds this volume", a recording's pump); :meth:`Protocol.resolve`
turns it into :class:`Piece` s of linear volume inflow on fixed time intervals, which the
integrator takes one at a time. Rates are volume flows (m^3/s) or mass flows (kg/s,
``basis="mass"``, converted with the fluid's density).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.core.arguments import finite_scalar, positive_scalar
from ogdenfit.simulation.chain import Chain, Fluid
from ogdenfit.simulation.inflow_merge import merge_ramps

logger = logging.getLogger(__name__)
Array = NDArray[np.float64]
Basis = Literal["volume", "mass"]

#: default ``tolerance`` of :meth:`Protocol.from_recording`: relative to ``max|inflow|``,
#: merges what is one line to round-off
DEFAULT_MERGE_TOLERANCE = 1e-9


# ---------------------------------------------------------------------------- protocol
@dataclass(frozen=True)
class Segment:
    """One piece of a pump protocol.

    Attributes
    ----------
    kind : {"ramp", "until_volume"}
        ``"ramp"``: inflow goes linearly from ``rate`` to ``end_rate`` over ``duration``
        (a constant step or a hold when they are equal). ``"until_volume"``: constant
        ``rate`` until the chain's total volume reaches ``target_volume``.
    rate, end_rate : float
        Inflow at the start and end of the segment, in m^3/s (``basis="volume"``) or kg/s
        (``basis="mass"``); positive inflates.
    duration : float or None
        Length in s (None for ``until_volume``, whose length follows from the volumes).
    target_volume : float or None
        Total chain volume (m^3) that ends an ``until_volume`` segment.
    basis : {"volume", "mass"}
        Unit of the rates.
    """

    kind: Literal["ramp", "until_volume"]
    rate: float
    end_rate: float
    duration: float | None
    target_volume: float | None = None
    basis: Basis = "volume"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data."""
        return {
            "kind": self.kind,
            "rate": self.rate,
            "end_rate": self.end_rate,
            "duration": self.duration,
            "target_volume": self.target_volume,
            "basis": self.basis,
        }


@dataclass(frozen=True)
class Piece:
    """A resolved protocol piece in volume flow: ``q(t)`` linear on ``[t0, t1]``."""

    t0: float
    t1: float
    q0: float  # m^3/s at t0
    q1: float  # m^3/s at t1
    segment: int  # index of the protocol segment it came from

    @property
    def slope(self) -> float:
        """dq/dt, m^3/s^2."""
        return (self.q1 - self.q0) / (self.t1 - self.t0)

    def inflow(self, t: ArrayLike) -> Array:
        """Inflow (m^3/s) at times ``t`` inside the piece."""
        return self.q0 + self.slope * (np.asarray(t, dtype=float) - self.t0)

    def volume_in(self, t: ArrayLike) -> Array:
        """Volume pumped in (m^3) from ``t0`` to ``t``."""
        dt = np.asarray(t, dtype=float) - self.t0
        return self.q0 * dt + 0.5 * self.slope * dt**2


def _check_basis(basis: str) -> Basis:
    if basis not in ("volume", "mass"):
        raise ValueError(f"basis must be 'volume' (m^3/s) or 'mass' (kg/s); got {basis!r}")
    return basis  # type: ignore[return-value]


def _duration(value: Any, name: str) -> float:
    return positive_scalar(value, name, "s")


@dataclass(frozen=True, init=False)
class Protocol:
    """The pump's inflow ``q_0(t)``: a sequence of segments, integrated one at a time.

    Build with the class methods and join with ``+``::

        Protocol.steps([(1e-8, 6e5), (0.0, 2e4), (-1e-8, 6e5)])   # (m^3/s, s)
        Protocol.until_volume(1e-8, 7e-3) + Protocol.hold(2e4) + Protocol.until_volume(-1e-8, 2e-5)

    Integration restarts at every segment boundary (for a recording: wherever its sampled
    inflow bends, see :meth:`from_recording`), so a jump in the inflow is never smeared by
    the step-size control.

    Parameters
    ----------
    segments : sequence of Segment
    """

    segments: tuple[Segment, ...]

    def __init__(self, segments: Iterable[Segment]):
        segs = tuple(segments)
        for i, s in enumerate(segs):
            if not isinstance(s, Segment):
                raise ValueError(f"segments[{i}] must be a Segment; got {s!r}")
        if not segs:
            raise ValueError("a Protocol needs at least one segment")
        object.__setattr__(self, "segments", segs)

    # ------------------------------------------------------------------ builders
    @classmethod
    def steps(cls, steps: Iterable[tuple[float, float]], basis: Basis = "volume") -> Protocol:
        """Piecewise-constant inflow from ``(rate, duration)`` pairs.

        Parameters
        ----------
        steps : iterable of (float, float)
            ``(rate, duration)``: inflow in m^3/s (or kg/s with ``basis="mass"``), and
            duration in s (> 0). A rate of 0 is a hold. Either may be a quantity instead,
            ``("2 uL/min", "5 h")`` (a string or a pint Quantity).
        basis : {"volume", "mass"}
        """
        basis = _check_basis(basis)
        segs = []
        for i, item in enumerate(steps):
            try:
                rate, dur = item
            except (TypeError, ValueError):
                raise ValueError(
                    f"steps[{i}] must be a (rate, duration) pair; got {item!r}"
                ) from None
            r = finite_scalar(rate, f"steps[{i}] rate", "m^3/s" if basis == "volume" else "kg/s")
            d = _duration(dur, f"steps[{i}] duration")
            segs.append(Segment("ramp", r, r, d, None, basis))
        if not segs:
            raise ValueError("steps must hold at least one (rate, duration) pair")
        return cls(segs)

    @classmethod
    def hold(cls, duration: float) -> Protocol:
        """Zero inflow for ``duration`` s (or a quantity such as ``"5 h"``)."""
        d = _duration(duration, "duration")
        return cls([Segment("ramp", 0.0, 0.0, d, None, "volume")])

    @classmethod
    def ramp(
        cls, start_rate: float, end_rate: float, duration: float, basis: Basis = "volume"
    ) -> Protocol:
        """Inflow changing linearly from ``start_rate`` to ``end_rate`` over ``duration`` s.

        Rates in m^3/s (kg/s with ``basis="mass"``) and the duration in s, or quantities
        such as ``"2 uL/min"`` and ``"30 min"``.
        """
        basis = _check_basis(basis)
        unit = "m^3/s" if basis == "volume" else "kg/s"
        r0 = finite_scalar(start_rate, "start_rate", unit)
        r1 = finite_scalar(end_rate, "end_rate", unit)
        d = _duration(duration, "duration")
        return cls([Segment("ramp", r0, r1, d, None, basis)])

    @classmethod
    def until_volume(cls, rate: float, volume: float, basis: Basis = "volume") -> Protocol:
        """Constant ``rate`` until the chain's total volume reaches ``volume`` (m^3).

        ``rate`` (m^3/s, or kg/s with ``basis="mass"``) and ``volume`` may be quantities such
        as ``"2 uL/min"`` and ``"7 mL"``.

        Positive ``rate`` inflates, negative deflates; the segment's length follows from
        the total volume at its start (initial volume plus everything pumped so far), which
        must lie on the right side of ``volume``.
        """
        basis = _check_basis(basis)
        r = finite_scalar(rate, "rate", "m^3/s" if basis == "volume" else "kg/s")
        if r == 0.0:
            raise ValueError(
                "rate must be non-zero for until_volume (a hold never reaches a volume)"
            )
        v = positive_scalar(volume, "volume", "m^3")
        return cls([Segment("until_volume", r, r, None, v, basis)])

    @classmethod
    def from_recording(
        cls,
        time: Any,
        inflow: ArrayLike | None = None,
        basis: Basis = "volume",
        *,
        tolerance: float = DEFAULT_MERGE_TOLERANCE,
        merge: bool = True,
    ) -> Protocol:
        """Inflow taken from a recording, linearly interpolated between samples.

        ``Protocol.from_recording(of.load_recording(path))`` takes a
        :class:`~ogdenfit.data.Recording` directly; ``Protocol.from_recording(time, inflow)``
        takes the two arrays.

        Parameters
        ----------
        time : array_like or Recording
            Sample times, s, strictly increasing (the protocol starts at ``time[0]``: time 0
            of the simulation is the recording's first sample). Or a Recording, whose
            ``time`` (s) and ``inflow`` (volume flow, m^3/s: the loader has already converted
            mass rates and differentiated cumulative pump volumes) are used.
        inflow : array_like, optional
            Inflow at those times, m^3/s (or kg/s with ``basis="mass"``); required with
            arrays, not allowed with a Recording.
        basis : {"volume", "mass"}
            Unit of ``inflow``; a Recording's inflow is always a volume flow.
        tolerance : float, default 1e-9
            With ``merge``: largest deviation allowed from the samples' linear interpolant,
            relative to ``max|inflow|`` (>= 0). The default merges only what is one line to
            round-off (a pump at constant rates, a commanded linear ramp); raise it to about
            the inflow's relative measurement noise to simplify a measured, varying inflow.
        merge : bool, default True
            Merge consecutive frame intervals whose interpolant is one line within
            ``tolerance`` into one ramp segment. False: one ramp segment per frame
            interval (integration restarts at every sample), as before merging existed.

        Notes
        -----
        Between two samples the inflow is linear: a step of the pump between two frames is
        spread over that interval, and the volume pumped up to any sample is the trapezoid
        rule on the samples.

        With ``merge`` (:func:`~ogdenfit.simulation.inflow_merge.merge_ramps`), each segment
        covers a run of frames ``[t_a, t_b]`` on which the inflow is one line within
        ``eps = tolerance * max|inflow|`` of the interpolant at every instant, and pumps
        exactly the interpolant's volume over the run. So the pumped volume equals the
        trapezoid rule at every kept breakpoint (to round-off) and is off by at most
        ``eps * (t_b - t_a) / 2`` inside a run. Constant rates merge exactly: three pump
        rates over thousands of frames give five segments (three runs and the two frame
        intervals that straddle the rate changes), and integration restarts only there.
        """
        if hasattr(time, "time") and hasattr(time, "inflow") and not isinstance(time, np.ndarray):
            rec = time
            if inflow is not None:
                raise ValueError(
                    "inflow must not be given with a Recording (its inflow column is used); "
                    f"got inflow={inflow!r}"
                )
            if basis != "volume":
                raise ValueError(
                    f"a Recording's inflow is a volume flow (m^3/s); basis must be 'volume', "
                    f"got {basis!r}"
                )
            time, inflow = rec.time, rec.inflow
        elif inflow is None:
            raise ValueError(
                "from_recording needs a Recording, or time and inflow arrays; got time "
                f"{type(time).__name__} and no inflow"
            )
        basis = _check_basis(basis)
        tol = finite_scalar(tolerance, "tolerance")
        if tol < 0:
            raise ValueError(f"tolerance must be >= 0 (relative to max|inflow|); got {tol!r}")
        t = np.asarray(time, dtype=float)
        q = np.asarray(inflow, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"time must be a 1-D array of at least 2 samples; got shape {t.shape}")
        if q.shape != t.shape:
            raise ValueError(f"inflow must have the shape of time {t.shape}; got {q.shape}")
        bad = ~np.isfinite(t)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"time must be finite; got {float(t[i])!r} at index {i}")
        bad = ~np.isfinite(q)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(
                f"inflow must be finite; got {float(q[i])!r} at index {i} (time {float(t[i])!r} s)"
            )
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0))
            raise ValueError(
                f"time must be strictly increasing; time[{i + 1}] = {float(t[i + 1])!r} "
                f"follows time[{i}] = {float(t[i])!r}"
            )
        if not merge:
            return cls(
                Segment("ramp", float(q[i]), float(q[i + 1]), float(dt[i]), None, basis)
                for i in range(t.size - 1)
            )
        qmax = float(np.max(np.abs(q)))
        kept, start, end = merge_ramps(t, q, tol * qmax)
        span = t[kept[1:]] - t[kept[:-1]]
        logger.debug(
            "from_recording: %d samples merged into %d ramps (tolerance %g of max|q| = %g)",
            t.size,
            span.size,
            tol,
            qmax,
        )
        return cls(
            Segment("ramp", float(r0), float(r1), float(d), None, basis)
            for r0, r1, d in zip(start, end, span, strict=True)
        )

    @classmethod
    def inflate_hold_deflate(
        cls,
        chain: Chain,
        rate: float = 1e-9,
        hold: float = 2e4,
        overshoot: float = 1.1,
        floor_stretch: float = 1.25,
    ) -> Protocol:
        """The paper's protocol family: slow inflation, a hold, slow deflation.

        Inflate at ``rate`` until the total volume is ``overshoot`` times the volume beyond
        which no equilibrium at one pressure has a chamber off its big branch
        (:func:`last_snap_volume`), hold for ``hold`` s, deflate at ``-rate`` until every
        chamber could sit at ``floor_stretch`` (total ``sum V0_i floor_stretch**3``).

        Parameters
        ----------
        chain : Chain
            Its chambers must be bistable (p(lam) with a maximum and a minimum).
        rate : float, str or pint.Quantity, default 1e-9
            Pump flow: m^3/s, or a quantity such as ``"60 uL/min"``. "Slow" means a lag
            ``rate * R`` well below ``p_A``: for the paper's chamber (r0 = 0.01 m, d0 = 3e-4 m)
            and tubes, 1e-9 m^3/s gives a lag of 1.5 % of ``p_A``.
        hold : float, str or pint.Quantity, default 2e4
            Hold at zero inflow: s, or a quantity such as ``"5 h"``.
        overshoot : float, default 1.1
            Margin on the inflation target (the lag delays the last snap).
        floor_stretch : float, default 1.25
            Stretch that sets the deflation target.
        """
        r = positive_scalar(rate, "rate", "m^3/s")
        v_last = last_snap_volume(chain)
        v_hi = positive_scalar(overshoot, "overshoot") * v_last
        v_lo = float(np.sum(chain.volume0)) * positive_scalar(floor_stretch, "floor_stretch") ** 3
        return (
            cls.until_volume(r, v_hi)
            + cls.hold(positive_scalar(hold, "hold", "s"))
            + cls.until_volume(-r, v_lo)
        )

    def __add__(self, other: Protocol) -> Protocol:
        if not isinstance(other, Protocol):
            return NotImplemented
        return Protocol(self.segments + other.segments)

    def __len__(self) -> int:
        return len(self.segments)

    # ------------------------------------------------------------------ resolution
    def resolve(self, fluid: Fluid, initial_volume: float) -> tuple[Piece, ...]:
        """Pieces in volume flow (m^3/s) with absolute times, starting at t = 0.

        Parameters
        ----------
        fluid : Fluid
            Converts mass-flow segments (kg/s) with its density.
        initial_volume : float
            Total chain volume at t = 0, m^3 (fixes the length of ``until_volume``
            segments).

        Raises
        ------
        ValueError
            When an ``until_volume`` target is already passed, or would need the pump to
            run the other way; the message names the segment and the volumes.
        """
        t = 0.0
        vol = float(initial_volume)
        pieces = []
        for i, s in enumerate(self.segments):
            scale = 1.0 if s.basis == "volume" else 1.0 / fluid.density
            q0 = s.rate * scale
            q1 = s.end_rate * scale
            if s.kind == "until_volume":
                assert s.target_volume is not None
                need = s.target_volume - vol
                dur = need / q0
                if not dur > 0:
                    raise ValueError(
                        f"segment {i} (until_volume, rate {s.rate!r}): the total volume at its "
                        f"start is {vol:.6g} m^3, so rate {s.rate!r} never reaches "
                        f"target_volume {s.target_volume:.6g} m^3"
                    )
            else:
                assert s.duration is not None
                dur = s.duration
            piece = Piece(t, t + dur, q0, q1, i)
            dt = (t + dur) - t  # piece.volume_in(t + dur) in Python floats (the same bits)
            vol += piece.q0 * dt + 0.5 * piece.slope * (dt * dt)
            t += dur
            pieces.append(piece)
        return tuple(pieces)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: the list of segments."""
        return {"segments": [s.to_dict() for s in self.segments]}


def pumped_volume(pieces: tuple[Piece, ...], t: Array) -> Array:
    """Volume pumped in (m^3) from t = 0 to each time ``t`` (s) over resolved ``pieces``."""
    # each piece's volume_in(t1) (the same arithmetic as numpy's: span**2 is span * span,
    # the sum runs in order) and volume_in(t), vectorised over t
    rows = []
    acc = 0.0
    for p in pieces:
        slope = p.slope
        span = p.t1 - p.t0
        rows.append((p.t0, p.q0, slope, acc))
        acc = acc + (p.q0 * span + 0.5 * slope * (span * span))
    tab = np.array(rows)  # (pieces, 4): start, q0, slope, volume before it
    # the piece of each time (searchsorted is at most len(pieces): no upper clip needed)
    idx = np.maximum(np.searchsorted(tab[:, 0], t, side="right") - 1, 0)
    c = tab[idx]
    dt = np.asarray(t, dtype=float) - c[..., 0]
    return c[..., 3] + (c[..., 1] * dt + 0.5 * c[..., 2] * dt**2)


# ---------------------------------------------------------------------------- inflation target
#: pressures sampled on each chamber's falling branch by :func:`last_snap_volume` (the
#: maximum is then refined twice on a grid as fine around the best sample)
_TARGET_SAMPLES = 257
#: points of the table that brackets each inversion of p(lam) on a branch, and the most
#: steps of the safeguarded Newton iteration that refines it
_TABLE_POINTS = 1025
_NEWTON_STEPS = 60
#: relative step that ends it (the pressure's round-off moves the root by ~1e-15)
_NEWTON_RTOL = 1e-13


def last_snap_volume(chain: Chain) -> float:
    """Total volume (m^3) beyond which every chamber of a slowly inflated chain is big.

    At a slow rate the chambers share one pressure ``p``. A chamber ``m`` not on its big
    branch sits on its small branch (``p <= p_A,m``) or in its window (the falling branch,
    ``p_B,m <= p <= p_A,m``); every other chamber ``j`` holds at most its big-branch
    volume at ``p`` when that branch exists (``p >= p_B,j``) and its small-branch volume
    otherwise. So no equilibrium with chamber ``m`` off its big branch holds more than

    ``V_m = max over lam in [lam_A,m, lam_B,m] of V0_m lam**3 + sum_(j != m) V_j(p_m(lam))``

    (below ``lam_A,m`` the total only falls with the pressure), and past ``max_m V_m`` the
    chain must be all big. For identical chambers this is ``(N - 1) V_big(p_A) + V0
    lam_A**3`` and the little more that the fold of the total volume just past ``lam_A``
    adds (where the chain loses stability, ``sum_i 1/k_i = 0``; 8.6e-7 of it for two of
    the paper's chambers). With
    unequal chambers the chamber of largest ``p_A`` sets it: the others sit on their big
    branches at its larger ``p_A``, not at their own (taking each chamber to its own
    ``p_A`` under-inflated a chain of c = (0, 0.3) by a third: its stiffer chamber never
    snapped).

    Parameters
    ----------
    chain : Chain
        Its chambers must be bistable (p(lam) with a maximum and a minimum).

    Returns
    -------
    float
        The volume, m^3 (the maximum sampled on :data:`_TARGET_SAMPLES` stretches of each
        window, then twice on as many around the best one: for two paper chambers it
        agrees with a bounded Brent maximisation to 4e-14).

    Raises
    ------
    ValueError
        When a chamber is not bistable or its pressure never returns to the largest
        ``p_A`` of the chain on its big branch.
    """
    lps = chain.limit_points
    for i, lp in enumerate(lps):
        if lp is None or lp.lam_b is None:
            raise ValueError(
                f"chamber {i + 1} is not bistable (its p(lam) has no maximum and minimum)"
            )
    p_top = max(lp.p_a for lp in lps)
    # identical chambers (equal Chamber objects) are inverted once: (chamber, limit points,
    # inverse of its big and small branches, how many of them)
    kinds: list[list[Any]] = []
    for i, (ch, lp) in enumerate(zip(chain.chambers, lps, strict=True)):
        same = next((k for k in kinds if k[0] == ch), None)
        if same is None:
            top = _big_branch_top(ch, lp.lam_b, p_top, i)
            kinds.append([ch, lp, _Branch(ch, lp.lam_b, top), _Branch(ch, 1.0, lp.lam_a), 1])
        else:
            same[4] += 1

    def held(p: Array, kind: list[Any]) -> Array:
        """Volume of one chamber of ``kind`` at pressures ``p``: big when it can be."""
        ch, lp, big_branch, small_branch, _ = kind
        big = p >= lp.p_b
        lam = np.empty_like(p)
        lam[big] = big_branch(p[big])
        lam[~big] = small_branch(p[~big])
        return ch.volume0 * lam**3

    best = 0.0
    for kind_m in kinds:
        ch, lp = kind_m[0], kind_m[1]
        lo, hi = lp.lam_a, lp.lam_b
        for _ in range(3):  # a grid on [lo, hi], then twice around its best point
            lam = np.linspace(lo, hi, _TARGET_SAMPLES)
            p = np.asarray(ch.pressure(lam), dtype=float)
            total = ch.volume0 * lam**3
            for kind in kinds:
                count = kind[4] - (kind is kind_m)
                if count:
                    total = total + count * held(p, kind)
            k = int(np.argmax(total))
            step = lam[1] - lam[0]
            lo, hi = max(lp.lam_a, lam[k] - step), min(lp.lam_b, lam[k] + step)
            best = max(best, float(total[k]))
    return best


def _big_branch_top(ch: Any, lam_b: float, p: float, i: int) -> float:
    """A stretch past ``lam_b`` where the chamber's pressure is at least ``p``.

    Grown from ``2 lam_b``, or halfway towards the law's lock-up stretch when it has one
    (Gent: the pressure diverges there, and the law is undefined beyond).
    """
    lock = float(ch.law.max_stretch())
    hi = lam_b * 2.0 if not math.isfinite(lock) else min(2.0 * lam_b, 0.5 * (lam_b + lock))
    while float(ch.pressure(hi)) < p:
        hi = hi * 1.5 if not math.isfinite(lock) else 0.5 * (hi + lock)
        if hi > 1e3 or (math.isfinite(lock) and lock - hi <= 1e-12 * lock):
            raise ValueError(
                f"chamber {i + 1}: p(lam) never returns to {p:.6g} Pa (the chain's largest "
                f"p_A) on its big branch"
            )
    return hi


class _Branch:
    """Inverse of a chamber's p(lam) on ``[lo, hi]``, where it rises: a table bracketing
    each root between neighbouring points, then a safeguarded Newton iteration (a step
    leaving the bracket is a bisection) to a relative step of :data:`_NEWTON_RTOL`."""

    def __init__(self, ch: Any, lo: float, hi: float) -> None:
        self.ch = ch
        self.lam = np.linspace(float(lo), float(hi), _TABLE_POINTS)
        self.p = np.maximum.accumulate(np.asarray(ch.pressure(self.lam), dtype=float))

    def __call__(self, p: Array) -> Array:
        lam, tab = self.lam, self.p
        out = np.where(p <= tab[0], lam[0], lam[-1])  # at or beyond an end: that end
        inner = np.flatnonzero((p > tab[0]) & (p < tab[-1]))
        out[inner] = self._newton(p[inner])
        return out

    def _newton(self, p: Array) -> Array:
        lam, tab = self.lam, self.p
        i = np.clip(np.searchsorted(tab, p), 1, lam.size - 1)
        a, b = lam[i - 1], lam[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = a + (b - a) * np.clip((p - tab[i - 1]) / (tab[i] - tab[i - 1]), 0.0, 1.0)
            for _ in range(_NEWTON_STEPS):
                f = np.asarray(self.ch.pressure(x), dtype=float) - p
                below = f < 0
                a = np.where(below, x, a)
                b = np.where(below, b, x)
                new = x - f / np.asarray(self.ch.dpressure(x), dtype=float)
                new = np.where((new >= a) & (new <= b), new, 0.5 * (a + b))
                done = np.abs(new - x) <= _NEWTON_RTOL * x
                x = new
                if np.all(done | (f == 0)):
                    break
        return x
