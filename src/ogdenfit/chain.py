"""A chain of chambers joined by viscous tubes, the fluid in it, and the pump protocol.

Physics (Ben-Haim, Salem, Or & Gat): ``N`` chambers in series, tube ``i`` joins chamber ``i``
and ``i + 1`` and carries the volume flow ``q_i = (p_i - p_(i+1)) / R_i`` with the Poiseuille
resistance ``R_i = 8 eta l_i / (pi a_i**4)`` (Pa s/m^3). The far end is closed
(``q_N = 0``); the only input is the pump's flow ``q_0(t)`` into chamber 1. The paper writes
the balance in mass flow, ``Q = rho q`` with ``R_mass = R / rho``; both are supported here
(:meth:`Tube.resistance`, :meth:`Tube.mass_resistance`, ``basis="mass"`` in
:class:`Protocol`).

Everything here is a small frozen object; nothing integrates (that is
:mod:`ogdenfit.simulate`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit._validation import finite_scalar, positive_scalar
from ogdenfit.chamber import Chamber, LimitPoints

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]
Basis = Literal["volume", "mass"]


# ---------------------------------------------------------------------------- fluid, tube
@dataclass(frozen=True)
class Fluid:
    """Incompressible Newtonian fluid.

    Parameters
    ----------
    viscosity : float
        Dynamic viscosity eta, Pa s (the paper's water-diluted glycerol: about 1.2).
    density : float, default 1000.0
        Density rho, kg/m^3 (the paper's glycerol mix: about 1260). Only needed to convert
        mass flow (kg/s) to volume flow (m^3/s).
    """

    viscosity: float
    density: float = 1000.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "viscosity", positive_scalar(self.viscosity, "viscosity", "Pa s"))
        object.__setattr__(self, "density", positive_scalar(self.density, "density", "kg/m^3"))

    @classmethod
    def glycerol(cls) -> Fluid:
        """The paper's water-diluted glycerol: eta = 1.2 Pa s, rho = 1260 kg/m^3."""
        return cls(viscosity=1.2, density=1260.0)

    def to_dict(self) -> dict[str, float]:
        """Plain JSON-able data (SI)."""
        return {"viscosity": self.viscosity, "density": self.density}


@dataclass(frozen=True)
class Tube:
    """Thin circular tube with fully developed Poiseuille flow.

    Parameters
    ----------
    length : float
        Length l, m (the paper: 0.4).
    radius : float
        Inner radius a, m (the paper: 1.5e-3).
    """

    length: float
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", positive_scalar(self.length, "length", "m"))
        object.__setattr__(self, "radius", positive_scalar(self.radius, "radius", "m"))

    def resistance(self, fluid: Fluid) -> float:
        """Volume-flow resistance ``R = 8 eta l / (pi a**4)``, Pa s/m^3 (``q = dp / R``)."""
        return 8.0 * fluid.viscosity * self.length / (math.pi * self.radius**4)

    def mass_resistance(self, fluid: Fluid) -> float:
        """Mass-flow resistance ``R / rho`` (the paper's R_i), Pa s/kg (``Q = dp / R_mass``)."""
        return self.resistance(fluid) / fluid.density

    def to_dict(self) -> dict[str, float]:
        """Plain JSON-able data (SI)."""
        return {"length": self.length, "radius": self.radius}


# ---------------------------------------------------------------------------- chain
@dataclass(frozen=True, init=False)
class Chain:
    """``N`` chambers in series, joined by ``N - 1`` tubes, filled with one fluid.

    Parameters
    ----------
    chambers : sequence of Chamber
        Chamber 1 (next to the pump) first. Each has its own law (or fitted model), r0, d0
        and asymmetry factor c.
    tubes : sequence of Tube or Tube
        ``N - 1`` tubes, tube ``i`` joining chamber ``i`` and ``i + 1``; a single Tube is
        used for every joint. May be omitted for ``N = 1``.
    fluid : Fluid
        The fluid filling the chain.

    Examples
    --------
    >>> import ogdenfit as of
    >>> law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    >>> ch = of.Chamber(law, r0=0.01, d0=3e-4)
    >>> chain = of.Chain([ch, ch], tubes=[of.Tube(0.4, 1.5e-3)], fluid=of.Fluid(1.2, 1260))
    >>> chain.n
    2
    """

    chambers: tuple[Chamber, ...]
    tubes: tuple[Tube, ...]
    fluid: Fluid

    def __init__(
        self,
        chambers: Sequence[Chamber],
        tubes: Sequence[Tube] | Tube | None = None,
        fluid: Fluid | None = None,
    ):
        if isinstance(chambers, Chamber):
            chambers = [chambers]
        try:
            chs = tuple(chambers)
        except TypeError:
            raise ValueError(f"chambers must be a sequence of Chamber; got {chambers!r}") from None
        if not chs:
            raise ValueError("chambers must hold at least one Chamber; got an empty sequence")
        for i, ch in enumerate(chs):
            if not isinstance(ch, Chamber):
                raise ValueError(f"chambers[{i}] must be a Chamber; got {ch!r}")
        n = len(chs)
        if tubes is None:
            tb: tuple[Tube, ...] = ()
        elif isinstance(tubes, Tube):
            tb = (tubes,) * (n - 1)
        else:
            tb = tuple(tubes)
        for i, t in enumerate(tb):
            if not isinstance(t, Tube):
                raise ValueError(f"tubes[{i}] must be a Tube; got {t!r}")
        if len(tb) != n - 1:
            raise ValueError(
                f"tubes must hold N - 1 = {n - 1} Tube(s) for {n} chambers; got {len(tb)}"
            )
        if fluid is None:
            if n > 1:
                raise ValueError("fluid is required for a chain of more than one chamber")
            fluid = Fluid(viscosity=1.0)
        if not isinstance(fluid, Fluid):
            raise ValueError(f"fluid must be a Fluid; got {fluid!r}")
        object.__setattr__(self, "chambers", chs)
        object.__setattr__(self, "tubes", tb)
        object.__setattr__(self, "fluid", fluid)

    @classmethod
    def uniform(cls, chamber: Chamber, n: int, tube: Tube, fluid: Fluid) -> Chain:
        """``n`` identical chambers joined by identical tubes."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer; got {n!r}")
        return cls([chamber] * int(n), tubes=tube, fluid=fluid)

    # ------------------------------------------------------------------ sizes, scales
    @property
    def n(self) -> int:
        """Number of chambers N."""
        return len(self.chambers)

    def __len__(self) -> int:
        return len(self.chambers)

    @cached_property
    def resistances(self) -> Array:
        """Volume-flow resistances of the tubes, shape (N-1,), Pa s/m^3."""
        return np.array([t.resistance(self.fluid) for t in self.tubes], dtype=float)

    @cached_property
    def volume0(self) -> Array:
        """Stress-free volumes of the chambers, shape (N,), m^3."""
        return np.array([ch.volume0 for ch in self.chambers], dtype=float)

    @cached_property
    def limit_points(self) -> tuple[LimitPoints | None, ...]:
        """Limit points of each chamber's p(lam) (None for a monotone chamber).

        Computed once per distinct chamber (identical chambers share the result).
        """
        cache: dict[Any, LimitPoints | None] = {}
        out = []
        for ch in self.chambers:
            key = _chamber_key(ch)
            if key not in cache:
                cache[key] = ch.limit_points()
            out.append(cache[key])
        return tuple(out)

    @cached_property
    def identical_groups(self) -> tuple[tuple[int, ...], ...]:
        """Indices (0-based) of chambers that are identical (same law, r0, d0 and c)."""
        groups: dict[Any, list[int]] = {}
        for i, ch in enumerate(self.chambers):
            groups.setdefault(_chamber_key(ch), []).append(i)
        return tuple(tuple(g) for g in groups.values())

    def stretch(self, volumes: ArrayLike) -> Array:
        """Stretch of each chamber for volumes ``(..., N)`` in m^3 (must be > 0)."""
        v = np.asarray(volumes, dtype=float)
        if v.shape[-1:] != (self.n,):
            raise ValueError(f"volumes must have last dimension N = {self.n}; got shape {v.shape}")
        if np.any(~np.isfinite(v) | (v <= 0)):
            raise ValueError("volumes must be finite and > 0 (m^3)")
        return np.cbrt(v / self.volume0)

    def volume(self, stretches: ArrayLike) -> Array:
        """Volumes (m^3) of the chambers at stretches ``(..., N)``."""
        lam = np.asarray(stretches, dtype=float)
        return self.volume0 * lam**3

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able description (laws as ``{"law": name, "params": {...}}``)."""
        return {
            "chambers": [
                {
                    "law": _law_dict(ch.law),
                    "r0": ch.r0,
                    "d0": ch.d0,
                    "c": ch.c,
                }
                for ch in self.chambers
            ],
            "tubes": [t.to_dict() for t in self.tubes],
            "fluid": self.fluid.to_dict(),
        }


def _law_dict(law: Any) -> Any:
    to_dict = getattr(law, "to_dict", None)
    return to_dict() if callable(to_dict) else repr(law)


def _chamber_key(ch: Chamber) -> Any:
    try:
        hash(ch)
        return ch
    except TypeError:  # a fitted model that is not hashable: identity only
        return ("id", id(ch))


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

    Integration restarts at every segment boundary (and at every sample of a recording),
    so a jump in the inflow is never smeared by the step-size control.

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
            duration in s (> 0). A rate of 0 is a hold.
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
        """Zero inflow for ``duration`` s."""
        d = _duration(duration, "duration")
        return cls([Segment("ramp", 0.0, 0.0, d, None, "volume")])

    @classmethod
    def ramp(
        cls, start_rate: float, end_rate: float, duration: float, basis: Basis = "volume"
    ) -> Protocol:
        """Inflow changing linearly from ``start_rate`` to ``end_rate`` over ``duration`` s."""
        basis = _check_basis(basis)
        unit = "m^3/s" if basis == "volume" else "kg/s"
        r0 = finite_scalar(start_rate, "start_rate", unit)
        r1 = finite_scalar(end_rate, "end_rate", unit)
        d = _duration(duration, "duration")
        return cls([Segment("ramp", r0, r1, d, None, basis)])

    @classmethod
    def until_volume(cls, rate: float, volume: float, basis: Basis = "volume") -> Protocol:
        """Constant ``rate`` until the chain's total volume reaches ``volume`` (m^3).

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
        cls, time: Any, inflow: ArrayLike | None = None, basis: Basis = "volume"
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

        Notes
        -----
        Each interval between two samples becomes a ramp segment, so integration restarts
        at every sample (the interpolant has a kink there). A step of the pump between two
        samples is spread over that interval by the interpolation; the volume pumped is the
        trapezoid rule on the samples.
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
        t = np.asarray(time, dtype=float)
        q = np.asarray(inflow, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"time must be a 1-D array of at least 2 samples; got shape {t.shape}")
        if q.shape != t.shape:
            raise ValueError(f"inflow must have the shape of time {t.shape}; got {q.shape}")
        for name, arr in (("time", t), ("inflow", q)):
            bad = ~np.isfinite(arr)
            if np.any(bad):
                i = int(np.argmax(bad))
                raise ValueError(f"{name} must be finite; got {arr[i]!r} at index {i}")
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0))
            raise ValueError(
                f"time must be strictly increasing; time[{i + 1}] = {t[i + 1]!r} "
                f"follows time[{i}] = {t[i]!r}"
            )
        segs = [
            Segment("ramp", float(q[i]), float(q[i + 1]), float(dt[i]), None, basis)
            for i in range(t.size - 1)
        ]
        return cls(segs)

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

        Inflate at ``rate`` until the total volume is ``overshoot`` times the volume at
        which the last chamber snaps (N - 1 chambers on the big branch at ``p_A`` plus one
        at ``lam_A``), hold for ``hold`` s, deflate at ``-rate`` until every chamber could
        sit at ``floor_stretch`` (total ``sum V0_i floor_stretch**3``).

        Parameters
        ----------
        chain : Chain
            Its chambers must be bistable (p(lam) with a maximum and a minimum).
        rate : float, default 1e-9
            Pump flow, m^3/s. "Slow" means a lag ``rate * R`` well below ``p_A``: for the
            paper's chamber (r0 = 0.01 m, d0 = 3e-4 m) and tubes, 1e-9 m^3/s gives a lag of
            1.5 % of ``p_A``.
        hold : float, default 2e4
            Hold at zero inflow, s.
        overshoot : float, default 1.1
            Margin on the inflation target (the lag delays the last snap).
        floor_stretch : float, default 1.25
            Stretch that sets the deflation target.
        """
        from scipy.optimize import brentq

        r = positive_scalar(rate, "rate", "m^3/s")
        big = []
        small = []
        for i, (ch, lp) in enumerate(zip(chain.chambers, chain.limit_points, strict=True)):
            if lp is None or lp.lam_b is None:
                raise ValueError(
                    f"chamber {i + 1} is not bistable (its p(lam) has no maximum and minimum)"
                )
            hi = lp.lam_b * 2.0
            while float(ch.pressure(hi)) < lp.p_a:
                hi *= 1.5
                if hi > 1e3:
                    raise ValueError(f"chamber {i + 1}: p(lam) never returns to p_A")
            lam_big = float(
                brentq(lambda x, ch=ch, pa=lp.p_a: float(ch.pressure(x)) - pa, lp.lam_b, hi)
            )
            big.append(ch.volume0 * lam_big**3)
            small.append(ch.volume0 * lp.lam_a**3)
        v_last = sum(big) - max(big) + small[int(np.argmax(big))]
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
            vol += float(piece.volume_in(t + dur))
            t += dur
            pieces.append(piece)
        return tuple(pieces)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: the list of segments."""
        return {"segments": [s.to_dict() for s in self.segments]}
