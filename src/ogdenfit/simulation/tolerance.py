"""Tolerances of a simulation: derived from the chain's quasi-static pressure lag, or given.

The default relative tolerance is a fraction of the smallest lag-to-peak-pressure ratio of the
run (:func:`default_tolerance`); every trajectory records the tolerance it used and why
(:class:`Tolerance`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ogdenfit.chamber import _cacheable, _first_window
from ogdenfit.simulation.chain import Chain, chain_memo
from ogdenfit.simulation.protocol import Piece, Protocol

logger = logging.getLogger(__name__)
Array = NDArray[np.float64]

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


#: chains of at most this many chambers take their peak pressure from their laws' cached
#: extrema directly (the values of ``chain.limit_points``, without forming them)
DIRECT_PEAK_CHAMBERS = 16


def _peak_pressure(chain: Chain) -> float:
    ode = chain_memo(chain).get("ode")  # the simulator's ChainODE keeps it (equal chains)
    if ode is not None and ode.peak_pressure is not None:
        return ode.peak_pressure  # type: ignore[no-any-return]
    p = _peak_pressure_of(chain)
    if ode is not None:
        ode.peak_pressure = p
    return p


def _peak_pressure_of(chain: Chain) -> float:
    chambers = chain.chambers
    if (
        "limit_points" not in chain.__dict__
        and chain.n <= DIRECT_PEAK_CHAMBERS
        and all(_cacheable(ch.law) for ch in chambers)
    ):  # each distinct chamber's p_a = float(scale * T_a), as its LimitPoints holds it
        ps = []
        for group in chain.identical_groups:
            ch = chambers[group[0]]
            w = _first_window(ch.law)
            if w is not None:
                ps.append(float(ch.scale * w[1]))
    else:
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
    if n <= 16:  # R_i (n - i) / n in Python floats: the same products, without numpy's cost
        r_eff = min(r * ((n - i) / n) for i, r in enumerate(chain.resistances.tolist(), 1))
    else:
        share = (n - np.arange(1, n)) / n  # (n - i) / n, the same correctly rounded quotients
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
    chain: Chain,
    protocol: Protocol,
    initial_volume: float | None = None,
    *,
    pieces: tuple[Piece, ...] | None = None,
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
    stress-free one, so the relative part governs). ``pieces``: the protocol already resolved
    from ``initial_volume`` (:meth:`Protocol.resolve`; resolved here when not given).
    """
    if pieces is None:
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
    atol = tuple(((ATOL_FRACTION * rtol) * chain.volume0).tolist())
    return Tolerance(rtol, atol, reason, float(lag), float(p_ref))


def resolve_tolerance(
    chain: Chain,
    protocol: Protocol,
    v_total0: float,
    rtol: Any,
    atol: Any,
    pieces: tuple[Piece, ...] | None = None,
) -> Tolerance:
    derived = default_tolerance(chain, protocol, v_total0, pieces=pieces)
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
