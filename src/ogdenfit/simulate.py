"""Forward simulation of a chamber chain driven by one pump.

:func:`simulate` integrates the chain's volume ODE (:mod:`ogdenfit._chain_ode`) over a
:class:`~ogdenfit.chain.Protocol`, piece by piece (integration restarts at every breakpoint),
and returns a :class:`Trajectory`: a pandas frame of the solution, the chambers' binary
states and their transitions found by event location, the volume invariant, the tolerance
used and why, and a plausibility check.

Default solver: ``method="rodas4"``, a six-stage, order-4, L-stable Rosenbrock method with
the analytic tridiagonal Jacobian (:mod:`ogdenfit._ode`), chosen by measurement (see
``benchmarks/README.md``). Any ``scipy.integrate.solve_ivp`` method ("RK45", "DOP853",
"Radau", "BDF", "LSODA", ...) and ``"odeint"`` can be asked for instead, with or without the
analytic Jacobian (``jacobian=False``), e.g. for benchmarks.

Low-level access for other solvers: :class:`ChainODE` (``rhs``, ``jacobian_banded``, ...),
:func:`default_tolerance`.
"""

from __future__ import annotations

import functools
import inspect
import logging
import math
import os
import sys
import time as _time
import types
import warnings
import weakref
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit._chain_ode import ChainODE, growth_rate, growth_rate_bound, stability_indicator
from ogdenfit._events import (
    Crossing,
    Thresholds,
    Transition,
    episodes,
    label_transitions,
    locate_crossings,
    state_string,
    window_overlaps,
)
from ogdenfit._ode import IntegrationError, OutOfDomain, StepLog, dense_eval, rodas4
from ogdenfit.chain import Chain, Piece, Protocol

if TYPE_CHECKING:
    import pandas as pd

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

__all__ = [
    "ChainODE",
    "IntegrationError",
    "ChamberEmptied",
    "Tolerance",
    "Trajectory",
    "default_tolerance",
    "simulate",
    "METHODS",
]

#: methods :func:`simulate` accepts
METHODS = ("rodas4", "RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA", "odeint")

#: the default rtol is this fraction of the smallest lag-to-peak-pressure ratio; chosen on
#: the measured margin (``reports/lag_margin.md``: 37 chains, N = 2..50, tube resistances
#: over four decades, asymmetric chambers): the loosest rtol that still gives the right state
#: sequence was at least 0.46 lag/p_A, so 3e-2 keeps a factor >= 15 below it everywhere
LAG_FRACTION = 3e-2
RTOL_MAX = 1e-4
RTOL_MIN = 1e-11
RTOL_NO_LAG = 1e-6
#: absolute tolerance per chamber, as a fraction of rtol times its stress-free volume
ATOL_FRACTION = 1e-3
#: smallest relative slack of the deflation floor (round-off at rest on the floor is not a
#: crossing); the slack in use is ``max(FLOOR_SLACK, FLOOR_SLACK_RTOL * rtol)`` so that the
#: integration error a chamber resting at the floor may carry (a few rtol) does not stop a run
FLOOR_SLACK = 1e-9
#: slack of the deflation floor per unit of the relative tolerance in use
FLOOR_SLACK_RTOL = 10.0
#: an unstable chain must not be stepped faster than this many e-folds of its growth bound
UNSTABLE_STEP = 1.0
#: e-folds beyond ln(1/initial difference) that identical chambers started together on
#: the falling branch may take to part (see :func:`_overlap_warning`)
EFOLD_MARGIN = 5.0


class ChamberEmptied(IntegrationError):
    """A chamber was deflated below ``min_stretch`` (raised with ``on_empty="raise"``)."""


def _warn(message: str) -> None:
    """``warnings.warn(message, RuntimeWarning)`` attributed to the first caller outside this
    module (however :func:`simulate` was reached: the function, its wrapper or the module)."""
    level = 2
    frame = sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__") == __name__:
        frame = frame.f_back
        level += 1
    warnings.warn(message, RuntimeWarning, stacklevel=level)


# ---------------------------------------------------------------------------- tolerance
@dataclass(frozen=True)
class Tolerance:
    """Tolerances of a run and where they came from.

    Attributes
    ----------
    rtol : float
        Relative tolerance of the local error.
    atol : tuple of float
        Absolute tolerance per chamber, m^3.
    reason : str
        Why these values (derived from the lag, or given by the user).
    lag : float
        Smallest quasi-static pressure lag over driven segments, Pa (0 without inflow).
    peak_pressure : float
        Reference pressure (largest ``p_A`` of the chambers), Pa.
    """

    rtol: float
    atol: tuple[float, ...]
    reason: str
    lag: float
    peak_pressure: float


def _peak_pressure(chain: Chain) -> float:
    ps = [lp.p_a for lp in chain.limit_points if lp is not None]
    if ps:
        return float(max(ps))
    lam = np.array([2.0])
    return float(max(abs(float(ch.pressure(lam)[0])) for ch in chain.chambers))


def quasi_static_lag(chain: Chain, pieces: tuple[Piece, ...]) -> float:
    """Smallest pressure difference the viscous flow builds across a tube, Pa.

    With identical chambers inflating together, tube ``i`` carries ``q (N - i) / N`` of the
    pump's flow ``q``, so its pressure drop is ``|q| R_i (N - i) / N``; the last tube has the
    smallest. Taken over the driven pieces (the smallest ``|q|`` of each), 0 when nothing is
    pumped.
    """
    n = chain.n
    if n < 2:
        return 0.0
    share = np.array([(n - i) / n for i in range(1, n)])
    r_eff = float(np.min(chain.resistances * share))
    qs = []
    for p in pieces:
        if p.q0 == 0.0 and p.q1 == 0.0:
            continue
        if p.q0 * p.q1 < 0:  # a ramp through zero: its lag vanishes mid-way; use the ends
            qs.append(max(abs(p.q0), abs(p.q1)))
        else:
            qs.append(min(abs(p.q0), abs(p.q1)) or max(abs(p.q0), abs(p.q1)))
    if not qs:
        return 0.0
    return min(qs) * r_eff


def default_tolerance(
    chain: Chain, protocol: Protocol, initial_volume: float | None = None
) -> Tolerance:
    """The tolerance that resolves the chain's pressure lag.

    Which chamber snaps first is decided by the lag ``Delta p ~ q R`` that the viscous flow
    builds between neighbours, against the peak pressure ``p_A``; the relative volume
    difference it creates between chambers is about ``Delta p / p_A``. A relative error
    larger than that can pick the wrong chamber. The default is
    ``rtol = LAG_FRACTION * Delta p_min / p_A`` (:data:`LAG_FRACTION` = 3e-2: measured, the
    sequence was right down to rtol >= 0.46 Delta p_min / p_A on every chain tried, see
    ``reports/lag_margin.md``), clipped to ``[1e-11, 1e-4]`` (``1e-6`` when no segment
    pumps), and ``atol = 1e-3 * rtol * V0_i`` per chamber (the volume never falls below the
    stress-free one, so the relative part governs).
    """
    v_init = float(np.sum(chain.volume0)) if initial_volume is None else float(initial_volume)
    pieces = protocol.resolve(chain.fluid, v_init)
    lag = quasi_static_lag(chain, pieces)
    p_ref = _peak_pressure(chain)
    if lag <= 0.0 or p_ref <= 0.0:
        rtol = RTOL_NO_LAG
        reason = (
            f"no driven segment (or a single chamber): no pressure lag to resolve; "
            f"rtol = {RTOL_NO_LAG:g}"
        )
    else:
        ratio = lag / p_ref
        raw = LAG_FRACTION * ratio
        rtol = float(min(RTOL_MAX, max(RTOL_MIN, raw)))
        clip = ""
        if raw > RTOL_MAX:
            clip = f", clipped to {RTOL_MAX:g}"
        elif raw < RTOL_MIN:
            clip = (
                f", clipped to {RTOL_MIN:g} (so the lag is not resolved with the usual margin "
                f"and the sequence is not guaranteed: see the plausibility check, or pass "
                f"rtol down to ~1e-12)"
            )
        reason = (
            f"smallest quasi-static lag q*R*(N-i)/N = {lag:.4g} Pa against peak pressure "
            f"p_A = {p_ref:.4g} Pa (ratio {ratio:.3g}); rtol = {LAG_FRACTION:g} * ratio = "
            f"{raw:.3g}{clip}"
        )
    atol = tuple(float(ATOL_FRACTION * rtol * v) for v in chain.volume0)
    return Tolerance(rtol, atol, reason, float(lag), float(p_ref))


# ---------------------------------------------------------------------------- problem
class _PieceProblem:
    """The chain on one protocol piece, in the interface of :func:`ogdenfit._ode.rodas4`."""

    def __init__(self, ode: ChainODE, piece: Piece):
        self.ode = ode
        self.t0 = piece.t0
        self.q0 = piece.q0
        self.slope = piece.slope
        self.vmax = ode.volume_max
        self.bounded = bool(np.any(np.isfinite(ode.volume_max)))
        gsum = np.zeros(ode.n)
        if ode.n > 1:
            gsum[:-1] += ode.conductances
            gsum[1:] += ode.conductances
        self.gsum = gsum
        if self.slope != 0.0:
            d = np.zeros(ode.n)
            d[0] = self.slope
            self._dfdt: Array | None = d
        else:
            self._dfdt = None

    def _check(self, y: Array) -> None:
        if not (y > 0.0).all():
            raise OutOfDomain("volume <= 0")
        if self.bounded and not (y < self.vmax).all():
            raise OutOfDomain("beyond lock-up")

    def rhs(self, t: float, y: Array) -> Array:
        self._check(y)
        return self.ode.rhs(t, y, self.q0 + self.slope * (t - self.t0))

    def rhs_jac(self, t: float, y: Array) -> tuple[Array, Array, Array, Array, float]:
        self._check(y)
        f, lo, di, up, k = self.ode.rhs_jacobian(t, y, self.q0 + self.slope * (t - self.t0))
        cap = math.inf
        if (k < 0).any() and float(stability_indicator(k)) < 0:
            mu = growth_rate_bound(k, self.gsum)
            if mu > 0:
                cap = UNSTABLE_STEP / mu
        return f, lo, di, up, cap

    def dfdt(self, t: float) -> Array | None:
        return self._dfdt


# ---------------------------------------------------------------------------- dense solution
class _RodasDense:
    """Dense output of the RODAS4 steps (nodes + per-step polynomial coefficients)."""

    def __init__(self, t: Array, y: Array, h1: Array, h2: Array):
        self.t = t
        self.y = y
        self.h1 = h1
        self.h2 = h2

    @classmethod
    def from_log(cls, log: StepLog) -> _RodasDense:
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
        if t.size > 16 and _compiled_analysis():  # the same polynomial, compiled
            from ogdenfit import _analysis_jit

            return _analysis_jit.dense_at(self.t, self.y, self.h1, self.h2, np.ravel(t))
        idx = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, ns - 1)
        dt = self.t[idx + 1] - self.t[idx]
        th = ((t - self.t[idx]) / dt)[:, None]
        return dense_eval(self.y[idx], self.y[idx + 1], self.h1[idx], self.h2[idx], th)

    def midpoints(self) -> tuple[Array, Array]:
        tm = 0.5 * (self.t[:-1] + self.t[1:])
        ym = dense_eval(self.y[:-1], self.y[1:], self.h1, self.h2, 0.5)
        return tm, ym


class _ScipyDense:
    """Dense output of solve_ivp / odeint runs (one OdeSolution or Hermite per piece)."""

    def __init__(self, t_nodes: Array, y_nodes: Array, sols: list[tuple[float, float, Any]]):
        self.t = t_nodes
        self.y = y_nodes
        self.sols = sols  # (t0, t1, callable(t) -> (N, M))
        self._starts = np.array([s[0] for s in sols])

    def __call__(self, times: ArrayLike) -> Array:
        t = np.atleast_1d(np.asarray(times, dtype=float))
        out = np.empty((t.size, self.y.shape[1]))
        which = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, len(self.sols) - 1)
        for k in np.unique(which):
            sel = which == k
            out[sel] = np.asarray(self.sols[k][2](t[sel])).T
        return out

    def midpoints(self) -> tuple[Array, Array]:
        tm = 0.5 * (self.t[:-1] + self.t[1:])
        return tm, self(tm)

    def scalar(self, t: float, j: int) -> float:
        """Component ``j`` at time ``t``."""
        return float(self(np.array([t]))[0, j])


def _hermite(t: Array, y: Array, f: Array) -> Any:
    from scipy.interpolate import CubicHermiteSpline

    spline = CubicHermiteSpline(t, y, f, axis=0)
    return lambda tt: spline(tt).T


# ---------------------------------------------------------------------------- trajectory
@dataclass(frozen=True)
class StopInfo:
    """Why a run ended before the protocol did."""

    time: float
    chamber: int  # 1-based
    reason: str


@dataclass(frozen=True)
class SolverStats:
    """Counters and timing of one run."""

    method: str
    n_steps: int
    n_rejected: int
    n_rhs: int
    n_jac: int
    wall_time: float  # s, integration only
    message: str = ""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated run: solution, binary states, transitions and checks.

    Attributes
    ----------
    chain : Chain
    protocol : Protocol
    pieces : tuple of Piece
        The protocol resolved to volume flow with absolute times.
    tolerance : Tolerance
        rtol/atol used and why.
    solver : SolverStats
    t_end : float
        Last simulated time, s (earlier than the protocol's end when ``stopped``).
    stopped : StopInfo or None
        Set when a chamber reached ``min_stretch`` during deflation.
    volume_error : float
        Largest ``|sum V_i - (V_tot(0) + integral of inflow)| / V_tot(0)`` over the output
        samples (the volume invariant).
    warnings : tuple of str
        Plausibility warnings (also emitted with :func:`warnings.warn`).

    Notes
    -----
    :attr:`frame` has one row per output time (step nodes, events, breakpoints and a
    uniform grid) with columns ``time`` (s), ``inflow`` (m^3/s), ``stretch_i``,
    ``volume_i`` (m^3), ``pressure_i`` (Pa) for each chamber ``i = 1..N``, ``flow_i``
    (m^3/s) in each tube ``i = 1..N-1`` (from chamber i to i+1), ``state_i`` (0/1) and
    ``state`` (string, chamber 1 rightmost).
    """

    chain: Chain
    protocol: Protocol
    pieces: tuple[Piece, ...]
    tolerance: Tolerance
    solver: SolverStats
    t_end: float
    stopped: StopInfo | None
    volume_error: float
    warnings: tuple[str, ...]
    _dense: Any = field(repr=False)
    _ode: ChainODE = field(repr=False)
    _transitions: tuple[Transition, ...] = field(repr=False)
    _labels0: tuple[int, ...] = field(repr=False)
    _unstable: tuple[tuple[float, float], ...] = field(repr=False)
    _windows: tuple[tuple[tuple[float, float], ...], ...] = field(repr=False)
    _n_grid: int = field(default=1001, repr=False)

    # ------------------------------------------------------------------ evaluation
    @property
    def n(self) -> int:
        """Number of chambers."""
        return self.chain.n

    @property
    def plausible(self) -> bool:
        """True when no plausibility warning was raised."""
        return not self.warnings

    @property
    def unstable_intervals(self) -> tuple[tuple[float, float], ...]:
        """Time intervals (s) on which the chain had a growing mode (snaps)."""
        return self._unstable

    @property
    def window_intervals(self) -> tuple[tuple[tuple[float, float], ...], ...]:
        """Per chamber, the intervals (s) it spent on the falling branch of p(lam)."""
        return self._windows

    def volumes_at(self, times: ArrayLike) -> Array:
        """Chamber volumes (m^3), shape (M, N), at any times in ``[0, t_end]`` (dense output)."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        if np.any((t < 0) | (t > self.t_end * (1 + 1e-12) + 1e-300)):
            raise ValueError(f"times must lie in [0, t_end = {self.t_end:.9g}] s")
        return self._dense(t)

    def inflow_at(self, times: ArrayLike) -> Array:
        """Pump inflow (m^3/s) at times (right-continuous at breakpoints)."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        starts = np.array([p.t0 for p in self.pieces])
        idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        q0 = np.array([p.q0 for p in self.pieces])
        sl = np.array([p.slope for p in self.pieces])
        return q0[idx] + sl[idx] * (t - starts[idx])

    def pumped_volume(self, times: ArrayLike) -> Array:
        """Volume pumped in since t = 0 (m^3) at times (exact integral of the inflow)."""
        return _pumped(self.pieces, np.atleast_1d(np.asarray(times, dtype=float)))

    def labels_at(self, times: ArrayLike) -> Array:
        """Binary label of each chamber (shape (M, N), 0/1) at times, from the transitions."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        out = np.tile(np.array(self._labels0, dtype=int), (t.size, 1))
        for tr in self._transitions:
            bit = int(tr.after[self.n - tr.chamber])
            out[t >= tr.t, tr.chamber - 1] = bit
        return out

    def at(self, times: ArrayLike) -> pd.DataFrame:
        """The solution as a frame (columns as :attr:`frame`) at any times in [0, t_end]."""
        import pandas as pd

        t = np.atleast_1d(np.asarray(times, dtype=float))
        v = self.volumes_at(t)
        lam = self._ode.stretch(v)
        p = self._ode.kernel.pressure(lam)
        n = self.n
        cols: dict[str, Any] = {"time": t, "inflow": self.inflow_at(t)}
        for i in range(n):
            cols[f"stretch_{i + 1}"] = lam[:, i]
        for i in range(n):
            cols[f"volume_{i + 1}"] = v[:, i]
        for i in range(n):
            cols[f"pressure_{i + 1}"] = p[:, i]
        g = self._ode.conductances
        for i in range(n - 1):
            cols[f"flow_{i + 1}"] = (p[:, i] - p[:, i + 1]) * g[i]
        labels = self.labels_at(t)
        for i in range(n):
            cols[f"state_{i + 1}"] = labels[:, i]
        cols["state"] = ["".join(str(b) for b in row[::-1]) for row in labels]
        return pd.DataFrame(cols)

    @cached_property
    def frame(self) -> pd.DataFrame:
        """The solution at the step nodes, events, breakpoints and a uniform grid."""
        nodes = self._dense.t
        nodes = nodes[nodes <= self.t_end]
        extra = [self.t_end]
        extra += [tr.t for tr in self._transitions]
        extra += [p.t0 for p in self.pieces if p.t0 <= self.t_end]
        grid = np.linspace(0.0, self.t_end, self._n_grid)
        t = np.unique(np.concatenate([nodes, np.asarray(extra), grid]))
        return self.at(t)

    def mass_flows(self) -> pd.DataFrame:
        """Tube flows and inflow of :attr:`frame` as mass flows (kg/s)."""
        f = self.frame
        rho = self.chain.fluid.density
        cols = ["inflow"] + [f"flow_{i + 1}" for i in range(self.n - 1)]
        out = f[["time"] + cols].copy()
        out[cols] = out[cols] * rho
        return out

    # ------------------------------------------------------------------ states
    def states(self) -> list[str]:
        """The sequence of distinct binary states visited (chamber 1 rightmost)."""
        seq = [state_string(list(self._labels0))]
        for tr in self._transitions:
            if tr.after != seq[-1]:
                seq.append(tr.after)
        return seq

    def state_intervals(self) -> pd.DataFrame:
        """Each visited state with its start and end time (s)."""
        import pandas as pd

        rows = []
        cur = state_string(list(self._labels0))
        t0 = 0.0
        for tr in self._transitions:
            rows.append((cur, t0, tr.t))
            cur, t0 = tr.after, tr.t
        rows.append((cur, t0, self.t_end))
        return pd.DataFrame(rows, columns=["state", "start", "end"])

    def transitions(self) -> pd.DataFrame:
        """Every change of a chamber's bit, located by event detection.

        Columns: ``time`` (s), ``from``, ``to`` (state strings), ``chamber`` (1-based),
        ``kind`` ("snap" or "continuous"), ``crossing`` (which threshold, which way) and
        ``stretch`` of that chamber at the crossing.
        """
        import pandas as pd

        return pd.DataFrame(
            [
                (tr.t, tr.before, tr.after, tr.chamber, tr.kind, tr.crossing, tr.stretch)
                for tr in self._transitions
            ],
            columns=["time", "from", "to", "chamber", "kind", "crossing", "stretch"],
        )

    def summary(self) -> dict[str, Any]:
        """Plain JSON-able summary: states, transitions, tolerance, invariant, solver."""
        return {
            "states": self.states(),
            "transitions": [
                {
                    "time": tr.t,
                    "from": tr.before,
                    "to": tr.after,
                    "chamber": tr.chamber,
                    "kind": tr.kind,
                    "crossing": tr.crossing,
                }
                for tr in self._transitions
            ],
            "t_end": self.t_end,
            "stopped": None if self.stopped is None else vars(self.stopped),
            "tolerance": {
                "rtol": self.tolerance.rtol,
                "atol": list(self.tolerance.atol),
                "reason": self.tolerance.reason,
                "lag_Pa": self.tolerance.lag,
                "peak_pressure_Pa": self.tolerance.peak_pressure,
            },
            "volume_error": self.volume_error,
            "warnings": list(self.warnings),
            "solver": vars(self.solver),
        }


# ---------------------------------------------------------------------------- driver
_ODE_CACHE: weakref.WeakKeyDictionary[Chain, ChainODE] = weakref.WeakKeyDictionary()


def _ode_for(chain: Chain) -> ChainODE:
    try:
        ode = _ODE_CACHE.get(chain)
    except TypeError:  # unhashable chamber law
        return ChainODE(chain)
    if ode is None:
        ode = ChainODE(chain)
        try:
            _ODE_CACHE[chain] = ode
        except TypeError:
            pass
    return ode


def _initial_volumes(chain: Chain, initial_stretch: Any, ode: ChainODE) -> Array:
    if initial_stretch is None:
        lam = np.ones(chain.n)
    else:
        lam = np.asarray(initial_stretch, dtype=float)
        if lam.ndim == 0:
            lam = np.full(chain.n, float(lam))
        if lam.shape != (chain.n,):
            raise ValueError(
                f"initial_stretch must be a number or {chain.n} numbers; got shape {lam.shape}"
            )
        bad = ~np.isfinite(lam) | (lam <= 0)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"initial_stretch must be finite and > 0; got {lam[i]!r} at index {i}")
        over = lam >= ode.lam_max
        if np.any(over):
            i = int(np.argmax(over))
            raise ValueError(
                f"initial_stretch[{i}] = {lam[i]!r} is at or beyond the lock-up stretch "
                f"{ode.lam_max[i]:.6g} of chamber {i + 1}"
            )
    return chain.volume0 * lam**3


def simulate(
    chain: Chain,
    protocol: Protocol,
    *,
    initial_stretch: ArrayLike | float | None = None,
    method: str = "rodas4",
    rtol: float | None = None,
    atol: float | ArrayLike | None = None,
    jacobian: bool = True,
    min_stretch: float = 1.0,
    on_empty: str = "stop",
    max_step: float | None = None,
    n_grid: int = 1001,
    jit: bool | None = None,
) -> Trajectory:
    """Simulate a chain of chambers under a pump protocol.

    Parameters
    ----------
    chain : Chain
        Chambers, tubes and fluid.
    protocol : Protocol
        The pump's inflow.
    initial_stretch : float or array_like, optional
        Stretch of each chamber at t = 0 (default 1, the stress-free state, p = 0).
    method : str, default "rodas4"
        ``"rodas4"`` (ogdenfit's integrator), a ``solve_ivp`` method (``"RK45"``,
        ``"RK23"``, ``"DOP853"``, ``"Radau"``, ``"BDF"``, ``"LSODA"``) or ``"odeint"``.
    rtol : float, optional
        Relative tolerance. Default: derived from the chain's pressure lag, see
        :func:`default_tolerance`; the trajectory records which and why.
    atol : float or array_like, optional
        Absolute tolerance on the volumes, m^3 (scalar or one per chamber). Default
        ``1e-3 * rtol * V0_i``.
    jacobian : bool, default True
        Give the analytic Jacobian to the implicit solve_ivp/odeint methods (banded for
        LSODA/odeint, sparse for BDF/Radau on long chains). ``rodas4`` always uses it.
    min_stretch : float, default 1.0
        Deflation floor. Below its stress-free size a thin membrane would be in compression
        and buckle, outside this model; when a chamber reaches ``min_stretch`` (its volume
        less a relative 1e-9; ``rodas4`` detects it with a slack ``max(1e-9, 10 rtol)`` so
        that the integration error of a chamber at rest on the floor does not count, then
        locates the crossing of the floor itself) the run stops there
        (``on_empty="stop"``: a warning, ``Trajectory.stopped`` says when and which
        chamber) or raises :class:`ChamberEmptied` (``on_empty="raise"``). Volumes never
        become negative.
    on_empty : {"stop", "raise"}
    max_step : float, optional
        Largest step, s.
    n_grid : int, default 1001
        Uniform samples added to the step nodes in :attr:`Trajectory.frame`.
    jit : bool, optional
        ``rodas4`` only: run the numba-compiled kernel (``True``), the numpy one
        (``False``), or the compiled one whenever numba is installed and every chamber's
        law is a power sum (Ogden, Mooney-Rivlin, neo-Hookean) (``None``, default; the
        environment variable ``OGDENFIT_JIT=0`` turns the automatic choice off). Both
        implement the same method and agree to round-off.

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError
        Bad arguments (the message names the argument and value).
    IntegrationError
        The solver failed or returned a state outside the physical domain; carries the
        time, the state and the solver's message.
    """
    if not isinstance(chain, Chain):
        raise ValueError(f"chain must be a Chain; got {chain!r}")
    if not isinstance(protocol, Protocol):
        raise ValueError(f"protocol must be a Protocol; got {protocol!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    if on_empty not in ("stop", "raise"):
        raise ValueError(f"on_empty must be 'stop' or 'raise'; got {on_empty!r}")
    try:
        min_stretch = float(min_stretch)
    except (TypeError, ValueError):
        raise ValueError(f"min_stretch must be a number > 0; got {min_stretch!r}") from None
    if not (np.isfinite(min_stretch) and min_stretch > 0):
        raise ValueError(f"min_stretch must be finite and > 0; got {min_stretch!r}")
    if int(n_grid) != n_grid or n_grid < 2:
        raise ValueError(f"n_grid must be an integer >= 2; got {n_grid!r}")
    if max_step is not None and not (np.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be finite and > 0 (s); got {max_step!r}")

    ode = _ode_for(chain)
    v0 = _initial_volumes(chain, initial_stretch, ode)
    lam0 = ode.stretch(v0)
    low = lam0 < min_stretch * (1 - 1e-12)
    if np.any(low):
        i = int(np.argmax(low))
        raise ValueError(
            f"initial_stretch of chamber {i + 1} ({lam0[i]:.6g}) is below min_stretch "
            f"({min_stretch:g})"
        )
    v_total0 = float(np.sum(v0))
    pieces = protocol.resolve(chain.fluid, v_total0)
    tol = _tolerance(chain, protocol, v_total0, rtol, atol)
    # the floor, less a relative 1e-9: round-off must not stop a chamber that rests at it
    vmin = chain.volume0 * min_stretch**3 * (1.0 - FLOOR_SLACK)
    # rodas4 detects the floor with a slack scaled by rtol (the integration error of a
    # chamber at rest on the floor is not a crossing) and then locates the crossing of vmin
    slack = max(FLOOR_SLACK, FLOOR_SLACK_RTOL * tol.rtol)
    v_detect = chain.volume0 * min_stretch**3 * (1.0 - slack)

    t_start = _time.perf_counter()
    if method == "rodas4":
        use_jit = _use_jit(jit, ode)
        dense, stats, stop = _run_rodas(ode, pieces, v0, tol, vmin, v_detect, max_step, use_jit)
    else:
        dense, stats, stop = _run_scipy(ode, pieces, v0, tol, vmin, max_step, method, jacobian)
    wall = _time.perf_counter() - t_start
    stats = SolverStats(
        stats.method, stats.n_steps, stats.n_rejected, stats.n_rhs, stats.n_jac, wall, stats.message
    )
    t_end = pieces[-1].t1 if stop is None else stop.time
    if stop is not None:
        msg = (
            f"simulation stopped at t = {stop.time:.6g} s: chamber {stop.chamber} reached "
            f"min_stretch = {min_stretch:g} ({stop.reason}); the rest of the protocol "
            f"(until t = {pieces[-1].t1:.6g} s) was not simulated"
        )
        if on_empty == "raise":
            vs = dense(np.array([stop.time]))[0]
            raise ChamberEmptied(msg, stop.time, vs, "chamber reached min_stretch")
        _warn(msg)
        logger.info(msg)
    return _analyse(chain, protocol, pieces, tol, stats, dense, ode, v0, t_end, stop, int(n_grid))


def _use_jit(jit: bool | None, ode: ChainODE) -> bool:
    if jit is False or (jit is None and os.environ.get("OGDENFIT_JIT") == "0"):
        return False
    from ogdenfit import _ode_jit

    ok = _ode_jit.AVAILABLE and ode.kernel.all_power
    if jit and not ok:
        raise ValueError(
            "jit=True needs numba installed and power-sum laws (Ogden, Mooney-Rivlin, "
            "neo-Hookean) in every chamber; use jit=None or False"
        )
    return bool(ok)


def _tolerance(
    chain: Chain, protocol: Protocol, v_total0: float, rtol: Any, atol: Any
) -> Tolerance:
    derived = default_tolerance(chain, protocol, v_total0)
    if rtol is None and atol is None:
        return derived
    r = derived.rtol
    reason_parts = []
    if rtol is not None:
        try:
            r = float(rtol)
        except (TypeError, ValueError):
            raise ValueError(f"rtol must be a number in (0, 1); got {rtol!r}") from None
        if not (0 < r < 1):
            raise ValueError(f"rtol must be in (0, 1); got {rtol!r}")
        reason_parts.append(f"rtol = {r:g} given by the user")
    if atol is None:
        a = tuple(float(ATOL_FRACTION * r * v) for v in chain.volume0)
        reason_parts.append("atol = 1e-3 * rtol * V0_i")
    else:
        arr = np.asarray(atol, dtype=float)
        if arr.ndim == 0:
            arr = np.full(chain.n, float(arr))
        if arr.shape != (chain.n,) or np.any(~np.isfinite(arr) | (arr <= 0)):
            raise ValueError(
                f"atol must be a positive number or {chain.n} positive numbers (m^3); got {atol!r}"
            )
        a = tuple(float(x) for x in arr)
        reason_parts.append("atol given by the user")
    reason = (
        "; ".join(reason_parts) + f" (the lag-derived default would be rtol = {derived.rtol:.3g})"
    )
    return Tolerance(r, a, reason, derived.lag, derived.peak_pressure)


def _locate_stop(
    dense_fn: Any, ta: float, tb: float, vmin: Array, ya: Array, yb: Array
) -> tuple[float, int]:
    from scipy.optimize import brentq

    best_t, best_j = tb, int(np.argmax(yb < vmin))
    for j in np.nonzero(yb < vmin)[0]:
        if ya[j] < vmin[j]:
            return ta, int(j)
        tj = float(
            brentq(
                lambda t, j=j: float(dense_fn(np.array([t]))[0, j] - vmin[j]),
                ta,
                tb,
                xtol=1e-12 * max(1.0, tb),
            )
        )
        if tj < best_t:
            best_t, best_j = tj, int(j)
    return best_t, best_j


def _rodas_failure(ode: ChainODE, piece: Piece, t: float, y: Array, why: str) -> IntegrationError:
    """The error of a failed rodas4 step: time, protocol segment, stretches, solver message."""
    lam = ode.stretch(y)
    return IntegrationError(
        f"rodas4 failed at t = {t:.9g} s (protocol segment {piece.segment}, "
        f"stretches {np.array2string(lam, precision=6)}): {why}",
        t,
        y,
        why,
    )


def _locate_floor(dense: _RodasDense, vmin: Array, v_detect: Array) -> tuple[float, int]:
    """Time and chamber of the last fall below ``vmin`` of the chambers that ended below
    ``v_detect`` (the earliest of them): the floor's crossing, not the detection's."""
    from scipy.optimize import brentq

    best_t, best_j = math.inf, -1
    for j in np.nonzero(dense.y[-1] < v_detect)[0]:
        above = np.nonzero(dense.y[:, j] >= vmin[j])[0]
        if above.size == 0:
            tj = float(dense.t[0])
        else:
            i = int(above[-1])  # y[i] >= vmin > y[i + 1]: this chamber's own crossing
            ta, tb = float(dense.t[i]), float(dense.t[i + 1])
            tj = float(
                brentq(
                    lambda t, j=int(j): dense.scalar(t, j) - vmin[j],
                    ta,
                    tb,
                    xtol=1e-12 * max(1.0, tb),
                )
            )
        if tj < best_t:
            best_t, best_j = tj, int(j)
    return best_t, best_j


def _run_rodas(
    ode: ChainODE,
    pieces: tuple[Piece, ...],
    v0: Array,
    tol: Tolerance,
    vmin: Array,
    v_detect: Array,
    max_step: float | None,
    use_jit: bool,
) -> tuple[_RodasDense, SolverStats, StopInfo | None]:
    atol = np.asarray(tol.atol)
    hmax = math.inf if max_step is None else float(max_step)
    stop_info = None
    if use_jit:
        from ogdenfit import _ode_jit

        c_pair, e_pair = _ode_jit.pair_form(ode.kernel._C1, ode.kernel._E1)  # once per run
        kern = (c_pair, e_pair, ode._inv_v0, ode.conductances, ode._gsum)
        ts, ys, h1s, h2s = [np.array([0.0])], [v0[None, :].copy()], [], []
        y = v0.copy()
        h = 0.0
        counters = np.zeros(5, dtype=np.int64)
        for piece in pieces:
            out = _ode_jit.run_piece(
                piece.t0,
                piece.t1,
                y,
                tol.rtol,
                atol,
                h,
                hmax,
                1_000_000,
                kern,
                piece.q0,
                piece.slope,
                v_detect,
                ode.volume_max,
                UNSTABLE_STEP,
                paired=True,
            )
            t_s, y_s, a1, a2, status, h, t_reached, y_reached, cnt = out
            counters += cnt
            ts.append(t_s)
            ys.append(y_s)
            h1s.append(a1)
            h2s.append(a2)
            if status < 0:
                why = {
                    _ode_jit.STATUS_UNDERFLOW: "step size too small",
                    _ode_jit.STATUS_BUDGET: "step budget exhausted",
                    _ode_jit.STATUS_SINGULAR: "singular iteration matrix",
                }[int(status)]
                raise _rodas_failure(ode, piece, float(t_reached), y_reached, why)
            y = y_reached.copy()
            if status == _ode_jit.STATUS_STOPPED:
                break
        dense = _RodasDense(
            np.concatenate(ts), np.concatenate(ys), np.concatenate(h1s), np.concatenate(h2s)
        )
        n_rej, _, n_rhs, n_jac, _ = (int(c) for c in counters)
        label = "rodas4 (numba)"
    else:
        log = StepLog(t=[0.0], y=[v0.copy()])
        y = v0.copy()
        h0 = None
        status = 0
        stop_fn = lambda yy: bool((yy < v_detect).any())  # noqa: E731
        for piece in pieces:
            prob = _PieceProblem(ode, piece)
            try:
                res = rodas4(
                    prob,
                    piece.t0,
                    piece.t1,
                    y,
                    rtol=tol.rtol,
                    atol=atol,
                    log=log,
                    h0=h0,
                    max_step=hmax,
                    stop=stop_fn,
                )
            except IntegrationError as err:
                raise _rodas_failure(ode, piece, err.t, err.y, err.solver_message) from err
            y = res.y_end
            h0 = res.h_next
            if res.stopped:
                status = 1
                break
        dense = _RodasDense.from_log(log)
        n_rej, n_rhs, n_jac = log.n_rejected, log.n_rhs, log.n_jac
        label = "rodas4 (numpy)"
    if dense.t.size >= 2 and bool((dense.y[-1] < v_detect).any()):
        t_stop, j = _locate_floor(dense, vmin, v_detect)
        stop_info = StopInfo(t_stop, j + 1, "deflation would shrink it below its floor")
    stats = SolverStats(label, dense.t.size - 1, n_rej, n_rhs, n_jac, 0.0)
    return dense, stats, stop_info


def _run_scipy(
    ode: ChainODE,
    pieces: tuple[Piece, ...],
    v0: Array,
    tol: Tolerance,
    vmin: Array,
    max_step: float | None,
    method: str,
    jacobian: bool,
) -> tuple[_ScipyDense, SolverStats, StopInfo | None]:
    from scipy.integrate import odeint, solve_ivp

    atol = np.asarray(tol.atol)
    y = v0.copy()
    t_nodes = [np.array([0.0])]
    y_nodes = [v0[None, :]]
    sols: list[tuple[float, float, Any]] = []
    n_rhs = n_jac = n_steps = 0
    stop_info = None
    n = ode.n
    for piece in pieces:
        q0, sl, tp = piece.q0, piece.slope, piece.t0

        # the last state the right-hand side accepted (where a failure is reported)
        last: list[Any] = [piece.t0, y]

        def fun(
            t: float, v: Array, q0: float = q0, sl: float = sl, tp: float = tp, last=last
        ) -> Array:
            with np.errstate(invalid="ignore"):
                out = ode.rhs(t, v, q0 + sl * (t - tp))
            if np.all(np.isfinite(out)):
                last[0], last[1] = t, v
            return out

        try:
            if method == "odeint":
                # odeint cannot restart on an event: output on a grid, check the floor after
                grid = np.linspace(piece.t0, piece.t1, 201)
                kw: dict[str, Any] = {}
                if jacobian:
                    kw = {"Dfun": lambda v, t: ode.jacobian_banded(v), "ml": 1, "mu": 1}
                yy, info = odeint(
                    lambda v, t: fun(t, v),
                    y,
                    grid,
                    rtol=tol.rtol,
                    atol=atol,
                    full_output=True,
                    **kw,
                )
                n_rhs += int(info["nfe"][-1])
                n_jac += int(info["nje"][-1])
                n_steps += int(info["nst"][-1])
                if info["message"] != "Integration successful.":
                    raise IntegrationError(
                        f"odeint failed in protocol segment {piece.segment}: {info['message']}",
                        piece.t0,
                        y,
                        str(info["message"]),
                    )
                ff = np.array([fun(t, v) for t, v in zip(grid, yy, strict=True)])
                ts, ys = grid, yy
                interp = _hermite(ts, ys, ff)
                status = 0
            else:
                kw = {}
                if jacobian and method in ("Radau", "BDF", "LSODA"):
                    if method == "LSODA":
                        kw = {"jac": lambda t, v: ode.jacobian_banded(v), "lband": 1, "uband": 1}
                    elif n > 50:
                        kw = {"jac": lambda t, v: ode.jacobian_sparse(v)}
                    else:
                        kw = {"jac": lambda t, v: ode.jacobian(v)}

                def floor(t: float, v: Array) -> float:
                    return float(np.min(v - vmin))

                floor.terminal = True  # type: ignore[attr-defined]
                floor.direction = -1  # type: ignore[attr-defined]
                sol = solve_ivp(
                    fun,
                    (piece.t0, piece.t1),
                    y,
                    method=method,
                    rtol=tol.rtol,
                    atol=atol,
                    dense_output=True,
                    events=floor,
                    max_step=np.inf if max_step is None else max_step,
                    **kw,
                )
                n_rhs += int(sol.nfev)
                n_jac += int(sol.njev)
                n_steps += len(sol.t) - 1
                if sol.status < 0:
                    lam = np.array2string(ode.stretch(sol.y[:, -1]), precision=6)
                    raise IntegrationError(
                        f"{method} failed at t = {sol.t[-1]:.9g} s (protocol segment "
                        f"{piece.segment}, stretches {lam}): {sol.message}",
                        float(sol.t[-1]),
                        sol.y[:, -1],
                        str(sol.message),
                    )
                ts, ys = sol.t, sol.y.T
                interp = sol.sol
                status = sol.status
        except ValueError as err:  # a law (or the solver) refused a state inside the solver
            t_ok, v_ok = float(last[0]), np.array(last[1], dtype=float)
            raise IntegrationError(
                f"{method} left the physical domain in protocol segment {piece.segment} after "
                f"t = {t_ok:.9g} s (stretches "
                f"{np.array2string(ode.stretch(v_ok), precision=6)}): {err}",
                t_ok,
                v_ok,
                str(err),
            ) from err
        bad = ~np.isfinite(ys) | (ys <= 0)
        if np.any(bad):
            i = int(np.argmax(bad.any(axis=1)))
            raise IntegrationError(
                f"{method} returned a state outside the physical domain at t = {ts[i]:.9g} s "
                f"(volumes {np.array2string(ys[i], precision=4)} m^3) while reporting success",
                float(ts[i]),
                ys[i],
                "non-finite or non-positive volume",
            )
        t_nodes.append(ts[1:])
        y_nodes.append(ys[1:])
        sols.append((piece.t0, float(ts[-1]), interp))
        y = ys[-1].copy()
        if method == "odeint" and np.any(ys < vmin):
            i = int(np.argmax((ys < vmin).any(axis=1)))
            dense = _ScipyDense(np.concatenate(t_nodes), np.concatenate(y_nodes), sols)
            t_stop, j = _locate_stop(dense, ts[i - 1], ts[i], vmin, ys[i - 1], ys[i])
            stop_info = StopInfo(t_stop, j + 1, "deflation would shrink it below its floor")
            break
        if method != "odeint" and status == 1:
            j = int(np.argmin(ys[-1] - vmin))
            stop_info = StopInfo(float(ts[-1]), j + 1, "deflation would shrink it below its floor")
            break
    dense = _ScipyDense(np.concatenate(t_nodes), np.concatenate(y_nodes), sols)
    return dense, SolverStats(method, n_steps, 0, n_rhs, n_jac, 0.0), stop_info


# ---------------------------------------------------------------------------- analysis
def _analyse(
    chain: Chain,
    protocol: Protocol,
    pieces: tuple[Piece, ...],
    tol: Tolerance,
    stats: SolverStats,
    dense: Any,
    ode: ChainODE,
    v0: Array,
    t_end: float,
    stop: StopInfo | None,
    n_grid: int,
) -> Trajectory:
    lps = chain.limit_points
    lam_a = np.array([lp.lam_a if lp is not None else np.nan for lp in lps])
    lam_b = np.array(
        [lp.lam_b if (lp is not None and lp.lam_b is not None) else np.nan for lp in lps]
    )
    thr = Thresholds(lam_a, lam_b)
    xtol = 1e-10 * max(t_end, 1.0)
    inv_v0 = 1.0 / chain.volume0

    def lam_scalar(t: float, j: int) -> float:
        return math.cbrt(dense.scalar(t, j) * inv_v0[j])

    if isinstance(dense, _RodasDense) and _compiled_analysis():
        t_fine, s_fine, lam_first, crossings = _events_compiled(
            ode, dense, t_end, lam_a, lam_b, xtol
        )
    else:
        t_fine, s_fine, lam_first, crossings = _events_numpy(
            ode, dense, t_end, lam_a, lam_b, xtol, lam_scalar
        )
    t_nodes, y_nodes = _nodes_until(dense, t_end)

    s_cross = locate_crossings(t_fine, s_fine[:, None], None, "stability", xtol)
    unstable = episodes(0.0, t_end, bool(s_fine[0] < 0), s_cross)

    transitions, labels0, windows = label_transitions(
        thr, lam_first, crossings, unstable, t_end, lam_scalar
    )

    # volume invariant on the nodes
    traj_tmp_pieces = pieces
    expected = float(np.sum(v0)) + _pumped(traj_tmp_pieces, t_nodes)
    total = np.sum(y_nodes, axis=1)
    vol_err = float(np.max(np.abs(total - expected)) / np.sum(v0))

    warns: list[str] = []
    lam0 = lam_first
    for a, b, chs in window_overlaps(windows, chain.identical_groups):
        w = _overlap_warning(ode, dense, lam0, a, b, chs)
        if w:
            warns.append(w)
    if vol_err > max(1e-9, 100 * tol.rtol):
        warns.append(
            f"total volume drifted by {vol_err:.3g} of the initial volume from the integrated "
            f"inflow"
        )
    for w in warns:
        _warn(w)
        logger.info(w)

    return Trajectory(
        chain=chain,
        protocol=protocol,
        pieces=pieces,
        tolerance=tol,
        solver=stats,
        t_end=float(t_end),
        stopped=stop,
        volume_error=vol_err,
        warnings=tuple(warns),
        _dense=dense,
        _ode=ode,
        _transitions=tuple(transitions),
        _labels0=tuple(labels0),
        _unstable=tuple(unstable),
        _windows=tuple(tuple(w) for w in windows),
        _n_grid=n_grid,
    )


def _compiled_analysis() -> bool:
    """Whether the compiled event location runs (numba installed, ``OGDENFIT_JIT`` not 0)."""
    if os.environ.get("OGDENFIT_JIT") == "0":
        return False
    from ogdenfit import _analysis_jit

    return bool(_analysis_jit.AVAILABLE)


def _nodes_until(dense: Any, t_end: float) -> tuple[Array, Array]:
    """Step nodes up to ``t_end`` (views) and ``t_end`` itself when it falls inside a step."""
    n_keep = int(np.searchsorted(dense.t, t_end, side="right"))
    t_nodes = dense.t[:n_keep]
    y_nodes = dense.y[:n_keep]
    if t_nodes[-1] < t_end:
        t_nodes = np.append(t_nodes, t_end)
        y_nodes = np.vstack([y_nodes, dense(np.array([t_end]))])
    return t_nodes, y_nodes


def _domain_error(t: float, y: Array) -> IntegrationError:
    return IntegrationError(
        f"the dense solution left the physical domain at t = {t:.9g} s",
        float(t),
        y,
        "non-finite or non-positive interpolated volume",
    )


def _check_domain(t_fine: Array, y_fine: Array) -> None:
    """Raise at the first sample with a non-finite or non-positive volume."""
    bad = ~np.isfinite(y_fine) | (y_fine <= 0)
    if np.any(bad):
        i = int(np.argmax(bad.any(axis=1)))
        raise _domain_error(t_fine[i], y_fine[i])


def _events_numpy(
    ode: ChainODE,
    dense: Any,
    t_end: float,
    lam_a: Array,
    lam_b: Array,
    xtol: float,
    lam_scalar: Any,
) -> tuple[Array, Array, Array, list[Crossing]]:
    """Fine samples (nodes + step midpoints up to ``t_end``), the stability indicator on
    them, the stretches at t = 0 and the threshold crossings, with numpy and ``brentq``."""
    t_nodes, y_nodes = _nodes_until(dense, t_end)
    tm, ym = dense.midpoints()
    mkeep = tm < t_end
    t_fine = np.concatenate([t_nodes, tm[mkeep]])
    y_fine = np.concatenate([y_nodes, ym[mkeep]])
    order = np.argsort(t_fine, kind="stable")
    t_fine, y_fine = t_fine[order], y_fine[order]
    _check_domain(t_fine, y_fine)
    lam_fine = ode.stretch(y_fine)
    s_fine = _stability_on_samples(ode, lam_fine, y_fine)
    crossings: list[Crossing] = []
    for name, th in (("lam_a", lam_a), ("lam_b", lam_b)):
        cols = np.nonzero(np.isfinite(th))[0]
        if cols.size == 0:
            continue
        g = lam_fine[:, cols] - th[cols]
        sub = locate_crossings(
            t_fine,
            g,
            lambda t, k, cols=cols, th=th: lam_scalar(t, int(cols[k])) - th[cols[k]],
            name,
            xtol,
        )
        crossings += [Crossing(c.t, int(cols[c.chamber]), c.threshold, c.direction) for c in sub]
    return t_fine, s_fine, lam_fine[0], crossings


def _events_compiled(
    ode: ChainODE, dense: _RodasDense, t_end: float, lam_a: Array, lam_b: Array, xtol: float
) -> tuple[Array, Array, Array, list[Crossing]]:
    """:func:`_events_numpy` on the RODAS4 dense output, compiled (:mod:`._analysis_jit`):
    the same samples, the same crossings (to the root finder's ``xtol``)."""
    from ogdenfit import _analysis_jit as aj

    t, y, h1, h2 = dense.t, dense.y, dense.h1, dense.h2
    if t.size < 2:  # nothing was integrated (t_end = 0): the start is the only sample
        t, y = t[:1], y[:1]
        h1 = h2 = np.zeros((0, y.shape[1]))
    kern = ode.kernel
    if kern.all_power:
        from ogdenfit._ode_jit import pair_form

        c_pair, e_pair = pair_form(kern._C1, kern._E1)  # the integrator's power sum
        t_fine, s_fine, bad = aj.stability_samples(
            t, y, h1, h2, float(t_end), c_pair, e_pair, ode._inv_v0
        )
        if bad >= 0:
            raise _domain_error(t_fine[bad], dense(np.array([t_fine[bad]]))[0])
    else:
        t_fine, y_fine = aj.fine_samples(t, y, h1, h2, float(t_end))
        _check_domain(t_fine, y_fine)
        s_fine = _stability_on_samples(ode, ode.stretch(y_fine), y_fine)
    crossings: list[Crossing] = []  # in the order found; label_transitions sorts them by time
    for name, th in (("lam_a", lam_a), ("lam_b", lam_b)):
        if not np.any(np.isfinite(th)):
            continue
        v_th = ode.volume0 * th**3
        tc, ch, dr = aj.threshold_crossings(t, y, h1, h2, float(t_end), v_th, float(xtol))
        crossings += [
            Crossing(float(a), int(b), name, int(c)) for a, b, c in zip(tc, ch, dr, strict=True)
        ]
    return t_fine, s_fine, ode.stretch(y[0]), crossings


# Elements (samples x chambers) per block of the analysis' stability evaluation: the
# pressure kernel builds (terms x samples x chambers) temporaries, so the samples are taken a
# block at a time to keep memory O(block) instead of O(terms x samples x chambers).
_ANALYSIS_BLOCK_ELEMENTS = 1 << 18


def _stability_on_samples(ode: ChainODE, lam: Array, y: Array) -> Array:
    """Stability indicator at every fine sample, evaluated in blocks of samples.

    Every operation is row-wise, so the result does not depend on the block size; memory is
    bounded by ``terms x _ANALYSIS_BLOCK_ELEMENTS`` floats instead of growing with the run.
    """
    m, n = lam.shape
    rows = max(1, _ANALYSIS_BLOCK_ELEMENTS // max(n, 1))
    out = np.empty(m)
    for i in range(0, m, rows):
        lam_b = lam[i : i + rows]
        _, dp = ode.kernel.pressure_slope(lam_b)
        out[i : i + rows] = stability_indicator(dp * lam_b / (3.0 * y[i : i + rows]))
    return out


def _overlap_warning(
    ode: ChainODE, dense: Any, lam0: Array, a: float, b: float, chs: tuple[int, ...]
) -> str | None:
    """The plausibility warning for identical chambers ``chs`` (1-based) on the falling
    branch together from ``a`` to ``b`` (s), or None when that is physically possible.

    Two identical chambers on the falling branch make the chain unstable (two negative
    ``dF/dV``): the mode that separates them grows, so they cannot stay there together. A
    run that starts with them apart and later has them there together was held on the
    unstable branch by its solver: always a warning. A run that *starts* with them there
    (``initial_stretch``) must let them part within the time the growing mode needs to
    amplify their initial relative difference ``delta`` (at least round-off, 1e-16) to order
    one: ``ln(1/delta)`` e-folds, plus a margin of :data:`EFOLD_MARGIN`; an exactly
    symmetric start is an unstable equilibrium that only round-off could break.
    """
    idx = [c - 1 for c in chs]
    if a > 0.0:
        return (
            f"identical chambers {list(chs)} were on the falling branch of p(lam) together "
            f"from t = {a:.6g} s to {b:.6g} s (a solver holding them on the unstable branch?)"
        )
    delta = max(float(np.max(lam0[idx]) / np.min(lam0[idx]) - 1.0), 1e-16)
    allowed = math.log(1.0 / delta) + EFOLD_MARGIN
    t = np.linspace(a, b, 257)
    mu = [growth_rate(*ode.jacobian_tridiagonal(v)) for v in dense(t)]
    efolds = float(np.trapezoid(mu, t))
    if efolds <= allowed:
        logger.info(
            "identical chambers %s started together on the falling branch and parted after "
            "%.3g e-folds of the growing mode (initial difference %.2g)",
            list(chs),
            efolds,
            delta,
        )
        return None
    return (
        f"identical chambers {list(chs)} started together on the falling branch of p(lam) "
        f"(initial_stretch) and stayed there until t = {b:.6g} s: {efolds:.3g} e-folds of the "
        f"growing mode, more than the {allowed:.3g} that amplify their initial relative "
        f"difference {delta:.2g} to order one (an exactly symmetric start is an unstable "
        f"equilibrium; a solver held them on the unstable branch?)"
    )


def _pumped(pieces: tuple[Piece, ...], t: Array) -> Array:
    starts = np.array([p.t0 for p in pieces])
    before = np.concatenate(([0.0], np.cumsum([float(p.volume_in(p.t1)) for p in pieces])))
    idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(pieces) - 1)
    out = np.empty(t.size)
    for k in np.unique(idx):
        sel = idx == k
        out[sel] = before[k] + pieces[k].volume_in(t[sel])
    return out


class _PublicSimulate:
    """The object ``ogdenfit.simulate.simulate``: the function :func:`simulate` that also
    answers for the names of its module.

    ``import ogdenfit as of; of.simulate(chain, protocol)`` is the API contract, while the
    package attribute ``ogdenfit.simulate`` is also the submodule's name: depending on what was
    imported first it holds the function (the package's lazy loader) or the module (the import
    system binds a submodule to its parent). Either way it must be callable *and* have the
    module's names (``import ogdenfit.simulate as sim; sim.Trajectory``). The module is made
    callable by :class:`_CallableModule`; the function is wrapped here so that attribute
    lookups it lacks go to the module. Signature, docstring, ``help()`` and pickling are those
    of the function.
    """

    def __init__(self, fn: Any):
        functools.update_wrapper(self, fn)

    def __call__(self, *args: Any, **kwargs: Any) -> Trajectory:
        return self.__wrapped__(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        # only called for names the function does not have: the module's names
        try:
            return getattr(sys.modules[__name__], name)
        except AttributeError:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None

    def __reduce__(self) -> str:
        return "simulate"  # pickled by reference, like a function

    def __repr__(self) -> str:
        return f"<function {__name__}.simulate>"


class _CallableModule(types.ModuleType):
    """``ogdenfit.simulate`` is both this module and the function :func:`simulate`.

    The package exposes ``of.simulate(chain, protocol)`` (the API contract); importing the
    submodule ``ogdenfit.simulate`` (``from ogdenfit.simulate import ChainODE``) makes the
    import system bind the *module* to that attribute of the package. Calling the module
    calls the function, so both spellings work whatever was imported first.
    """

    def __call__(self, *args: Any, **kwargs: Any) -> Trajectory:
        return simulate(*args, **kwargs)


simulate = _PublicSimulate(simulate)  # type: ignore[assignment]
#: the function's signature, for ``inspect.signature`` of the callable module
__signature__ = inspect.signature(simulate)
sys.modules[__name__].__class__ = _CallableModule
