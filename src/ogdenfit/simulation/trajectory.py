"""The trajectory of a simulated chain: the solution, its states and transitions, and checks."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.simulation.chain import Chain
from ogdenfit.simulation.chain_ode import (
    ChainODE,
)
from ogdenfit.simulation.events import (
    Transition,
    state_string,
)
from ogdenfit.simulation.protocol import Piece, Protocol, pumped_volume
from ogdenfit.simulation.tolerance import Tolerance

if TYPE_CHECKING:
    import pandas as pd
logger = logging.getLogger(__name__)
Array = NDArray[np.float64]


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
        Plausibility warnings (also emitted with :func:`warnings.warn`), including the
        :attr:`calibration_warnings` (a fitted law used beyond its calibrated stretch range).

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
    _calibration: tuple[str, ...] = field(default=(), repr=False)
    _burst: Any = field(default=(), repr=False, compare=False)  # or a callable forming them
    _peak_stretch: tuple[float, ...] = field(default=(), repr=False)
    _summary: Any = field(default="", repr=False, compare=False)  # str, or a callable forming it

    # ------------------------------------------------------------------ evaluation
    @property
    def n(self) -> int:
        """Number of chambers."""
        return self.chain.n

    @property
    def plausible(self) -> bool:
        """True when no plausibility warning of the numerics was raised.

        A run that extrapolates (:attr:`extrapolation_warnings`: a chamber beyond its law's
        calibrated stretch, or beyond burst scale) is still plausible numerically: the
        integration is sound, the law is used where no data back it. Check
        :attr:`extrapolated` for that; both are reported by ``ogdenfit simulate`` (which exits
        1 with ``--strict`` on a calibrated range exceeded) and in the report.
        """
        extrapolation = set(self.extrapolation_warnings)
        return all(w in extrapolation for w in self.warnings)

    @property
    def calibration_warnings(self) -> tuple[str, ...]:
        """The :attr:`warnings` about chambers that went beyond their calibrated stretch.

        A chamber built from a fitted model knows the stretch range of the data its law was
        fitted on (:attr:`ogdenfit.Chamber.calibrated_stretch`); each message names the
        chamber, that range, the largest stretch reached and when (s), and by how much it
        went beyond. Empty when every chamber stayed within 1 % of the top of its range or
        has no recorded range.
        """
        return self._calibration

    @property
    def burst_warnings(self) -> tuple[str, ...]:
        """Warnings about stretches beyond burst scale.

        Empty, or one message naming every chamber whose stretch went above
        :data:`~ogdenfit.simulation.trajectory_analysis.BURST_STRETCH` (8: beyond the burst
        stretch of typical latex balloons and thin silicone chambers), with its largest
        stretch and when; given whether or not the law has a calibrated range. A caveat about
        the material, not the run: listed here and in :attr:`extrapolation_warnings` (so
        shown by ``ogdenfit simulate`` and the report), logged, but neither in
        :attr:`warnings` nor emitted with :func:`warnings.warn`.
        """
        if callable(self._burst):  # formed on first use (most runs never ask)
            object.__setattr__(self, "_burst", tuple(self._burst()))
        return self._burst  # type: ignore[no-any-return]

    @property
    def extrapolation_warnings(self) -> tuple[str, ...]:
        """:attr:`calibration_warnings` then :attr:`burst_warnings`: why the run's numbers
        may not describe a real chamber even though the integration is sound."""
        return self._calibration + self.burst_warnings

    @property
    def extrapolated(self) -> bool:
        """Whether any :attr:`extrapolation_warnings` was raised."""
        return bool(self._calibration or self._burst)

    @property
    def peak_stretch(self) -> tuple[float, ...]:
        """The largest stretch of each chamber over the run (on the step nodes)."""
        return self._peak_stretch

    def extrapolation_summary(self) -> str:
        """One line for the top of a report or a CLI output; empty when not :attr:`extrapolated`.

        It names the chambers beyond their calibrated range (how far, relative to the top of
        the range) and those beyond burst scale, e.g. ``"law extrapolated: chambers 1-3
        reached stretch up to 93.2, 1764% beyond the calibrated range 1..5; burst scale
        (stretch > 8): chambers 1-3"``.
        """
        if callable(self._summary):  # formed on first use (most runs never ask)
            object.__setattr__(self, "_summary", str(self._summary()))
        return str(self._summary)

    @property
    def unstable_intervals(self) -> tuple[tuple[float, float], ...]:
        """Time intervals (s) on which the chain had a growing mode (snaps).

        Their ends are the roots of the stability indicator
        (:func:`~ogdenfit.simulation.chain_ode.stability_indicator`) on the dense output,
        located by ``brentq`` to ``1e-10 t_end``: the Jacobian's largest non-zero eigenvalue
        changes sign there.
        """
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
        return pumped_volume(self.pieces, np.atleast_1d(np.asarray(times, dtype=float)))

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

    @property
    def transition_events(self) -> tuple[Transition, ...]:
        """The transitions as frozen records (``t``, ``chamber``, ``before``, ``after``,
        ``kind``, ``crossing``, ``stretch``), in time order: :meth:`transitions` without
        pandas (the command line prints them without importing it, ~0.5 s)."""
        return self._transitions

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
            "calibration_warnings": list(self._calibration),
            "burst_warnings": list(self.burst_warnings),
            "extrapolated": self.extrapolated,
            "solver": vars(self.solver),
        }
