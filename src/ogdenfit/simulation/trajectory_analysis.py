"""Analysis of an integrated run: state labels, transitions, stability along the solution,
the volume invariant and the plausibility checks that make a :class:`Trajectory`.
"""

from __future__ import annotations

import bisect
import functools
import logging
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ogdenfit.chamber import _cacheable, _first_window
from ogdenfit.core.formatting import fmt_duration
from ogdenfit.core.warn import warn_caller
from ogdenfit.integrate import jit
from ogdenfit.integrate.dense_output import RosenbrockDense
from ogdenfit.integrate.rodas4 import IntegrationError
from ogdenfit.simulation import event_kernels as aj
from ogdenfit.simulation.chain import Chain, chain_memo
from ogdenfit.simulation.chain_ode import (
    ChainODE,
    growth_rate,
    stability_indicator,
)
from ogdenfit.simulation.events import (
    Crossing,
    Thresholds,
    episodes,
    label_transitions,
    locate_crossings,
    window_overlaps,
)
from ogdenfit.simulation.protocol import Piece, Protocol, pumped_volume
from ogdenfit.simulation.stability_roots import (
    falling_volumes,
    screened_samples,
    stability_crossings,
)
from ogdenfit.simulation.tolerance import Tolerance
from ogdenfit.simulation.trajectory import SolverStats, StopInfo, Trajectory

logger = logging.getLogger(__name__)
Array = NDArray[np.float64]


# ---------------------------------------------------------------------------- analysis
#: e-folds beyond ln(1/initial difference) that identical chambers started together on
#: the falling branch may take to part (see :func:`_overlap_warning`)
EFOLD_MARGIN = 5.0
#: a chamber may exceed the top of its calibrated stretch range by this fraction before the
#: run warns (the law is extrapolated beyond it; a percent is within the data's own scatter)
CALIBRATION_MARGIN = 0.01
#: stretch lam = r/r0 above which a thin rubber chamber is beyond burst scale: natural-latex
#: party balloons burst at equibiaxial stretches of about 5 to 7 and thin silicone (Ecoflex,
#: Dragon Skin) membranes at most a little higher, so a run above 8 describes a chamber that
#: would have burst, whatever its law says (and whether or not the law has a calibrated range).
#: The paper's Ogden law (Treloar's rubber) puts a snapped chamber near 11 on its rising
#: branch, so its chain runs are flagged too: the model goes where a latex balloon cannot.
BURST_STRETCH = 8.0


def analyse(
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
    lam_a, lam_b, v_th = _thresholds(chain, ode)
    thr = Thresholds(lam_a, lam_b)
    xtol = 1e-10 * max(t_end, 1.0)
    inv_v0 = ode._inv_v0.tolist()  # 1 / chain.volume0, as Python floats (the same values)

    if isinstance(dense, RosenbrockDense):
        t_list: list[float] = []

        def lam_scalar(t: float, j: int) -> float:
            # dense.scalar(t, j) in Python floats (the same operations, the same bits; a
            # third of the cost of numpy's scalar indexing and searchsorted)
            if not t_list:
                t_list.extend(dense.t.tolist())
            i = min(max(bisect.bisect_right(t_list, t) - 1, 0), len(t_list) - 2)
            ta = t_list[i]
            th = (t - ta) / (t_list[i + 1] - ta)
            y0 = dense.y[i, j]
            y1 = dense.y[i + 1, j]
            v = (1.0 - th) * y0 + th * y1 + th * (1.0 - th) * (dense.h1[i, j] + th * dense.h2[i, j])
            return math.cbrt(v * inv_v0[j])

    else:

        def lam_scalar(t: float, j: int) -> float:
            return math.cbrt(dense.scalar(t, j) * inv_v0[j])

    screen = None
    if isinstance(dense, RosenbrockDense) and jit.enabled():
        if ode.kernel.compiled_table is not None:
            screen = getattr(ode, "falling", None)  # once per chain
            if screen is None:
                shape = _shape_facts(chain)
                screen = shape.get("falling") if shape is not None else None
                if screen is None:
                    screen = falling_volumes(ode, chain.chambers, chain.identical_groups)
                    if shape is not None:
                        shape["falling"] = screen
                ode.falling = screen
        t_fine, s_fine, lam_first, crossings = _events_compiled(
            ode, dense, t_end, lam_a, lam_b, xtol, screen, v_th
        )
    else:
        t_fine, s_fine, lam_first, crossings = _events_numpy(
            ode, dense, t_end, lam_a, lam_b, xtol, lam_scalar
        )
    t_nodes, y_nodes = _nodes_until(dense, t_end)

    # the indicator has kinks (where a chamber enters its window) between the samples, so the
    # episodes' ends are roots of the indicator on the dense output, not interpolated
    if screen is not None and dense.t.size >= 2:  # the same search, compiled
        tc, dc = stability_crossings(
            dense.t, dense.y, dense.h1, dense.h2, t_end, ode.kernel.compiled_table,
            ode._inv_v0, screen, s_fine, xtol,
        )  # fmt: skip
        s_cross = [
            Crossing(a, 0, "stability", d) for a, d in zip(tc.tolist(), dc.tolist(), strict=True)
        ]
    else:
        stability_at = _compiled_stability(ode) if isinstance(dense, RosenbrockDense) else None

        def stability_scalar(t: float, _k: int) -> float:
            y = dense(np.array([t]))
            if stability_at is not None:
                return float(stability_at(y[0]))
            return float(_stability_on_samples(ode, ode.stretch(y), y)[0])

        s_cross = locate_crossings(t_fine, s_fine[:, None], stability_scalar, "stability", xtol)
    unstable = episodes(0.0, t_end, bool(s_fine[0] < 0), s_cross)

    transitions, labels0, windows = label_transitions(
        thr, lam_first, crossings, unstable, t_end, lam_scalar
    )

    # volume invariant on the nodes
    v_total0 = float(v0.sum())
    expected = v_total0 + pumped_volume(pieces, t_nodes)
    total = y_nodes.sum(axis=1)
    vol_err = float(np.abs(total - expected).max()) / v_total0

    lam_nodes = ode.stretch(y_nodes)
    calibration = calibration_warnings(chain, t_nodes, lam_nodes)
    ks = np.argmax(lam_nodes, axis=0) if lam_nodes.size else None  # each chamber's first peak
    # the largest stretches: the values at the column argmax (np.max's, NaN where one is)
    peaks = tuple(lam_nodes[ks, np.arange(lam_nodes.shape[1])].tolist()) if ks is not None else ()
    # burst_warnings(t_nodes, lam_nodes), its message formed when asked for (or logged)
    burst: Any = ()
    if any(x > BURST_STRETCH for x in peaks):
        burst = functools.partial(burst_warnings, t_nodes, lam_nodes, peak_rows=ks)
    # burst scale is a caveat about the material, not about the run or a fitted law's claim:
    # listed (Trajectory.burst_warnings, extrapolation_warnings), logged, not warned, since
    # the paper's own law puts a snapped chamber near lam = 11 in every chain run
    if burst and logger.isEnabledFor(logging.INFO):
        burst = tuple(burst())
        for w in burst:
            logger.info(w)
    warns: list[str] = list(calibration)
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
        warn_caller(w)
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
        _calibration=tuple(calibration),
        _burst=burst,
        _peak_stretch=peaks,
        _summary=functools.partial(extrapolation_summary, chain, peaks),  # when asked for
    )


def calibration_warnings(chain: Chain, t: Array, lam: Array) -> list[str]:
    """One warning per chamber whose stretch went above its calibrated range.

    Parameters
    ----------
    chain : Chain
        Its chambers' :attr:`~ogdenfit.Chamber.calibrated_stretch` (None: no claim).
    t : ndarray
        Sample times, s, shape (M,) (the step nodes: the solution's own points).
    lam : ndarray
        Stretches at ``t``, shape (M, N).

    Returns
    -------
    list of str
        For each chamber whose largest stretch exceeds ``max * (1 + CALIBRATION_MARGIN)``:
        the chamber, its calibrated range, the stretch reached and when.
    """
    out: list[str] = []
    if lam.shape[0] == 0:
        return out
    memo = chain_memo(chain)  # the chambers with a range, once per chain object
    claims = memo.get("calibrated")
    if claims is None:
        claims = memo["calibrated"] = tuple(
            (j, ch.calibrated_stretch)
            for j, ch in enumerate(chain.chambers)
            if ch.calibrated_stretch is not None
        )
    for j, (lo, hi) in claims:
        k = int(np.argmax(lam[:, j]))
        top = float(lam[k, j])
        if top > hi * (1.0 + CALIBRATION_MARGIN):
            out.append(
                f"chamber {j + 1} reached stretch {top:.4g} at t = {fmt_duration(t[k], 6)}, "
                "beyond the "
                f"stretch range its law was calibrated on ({lo:.4g}..{hi:.4g}): the law is "
                f"extrapolated there (by {top / hi - 1:.1%})"
            )
    return out


def burst_warnings(
    t: Array, lam: Array, limit: float = BURST_STRETCH, peak_rows: Array | None = None
) -> list[str]:
    """One warning for the chambers whose stretch went above burst scale.

    Parameters
    ----------
    t : ndarray
        Sample times, s, shape (M,).
    lam : ndarray
        Stretches at ``t``, shape (M, N).
    limit : float
        The burst-scale stretch (:data:`BURST_STRETCH`).
    peak_rows : ndarray of int, optional
        ``np.argmax(lam, axis=0)`` when the caller has it already.

    Returns
    -------
    list of str
        Empty, or one message naming each chamber above ``limit``, the largest stretch it
        reached and when (s).
    """
    if lam.shape[0] == 0:
        return []
    over = []
    ks = np.argmax(lam, axis=0) if peak_rows is None else peak_rows  # each column's first max
    for j in np.nonzero(lam[ks, np.arange(lam.shape[1])] > limit)[0]:
        k = int(ks[j])
        over.append(
            f"chamber {j + 1} reached {float(lam[k, j]):.4g} at t = {fmt_duration(t[k], 6)}"
        )
    if not over:
        return []
    return [
        f"stretch beyond burst scale (lam > {limit:g}, beyond the burst stretch of typical "
        f"latex balloons and thin silicone chambers): {'; '.join(over)}; a real chamber "
        "would have burst before, so the run past that point describes no experiment"
    ]


def extrapolation_summary(chain: Chain, peaks: tuple[float, ...]) -> str:
    """The one line of :meth:`Trajectory.extrapolation_summary` (empty when nothing is flagged).

    Parameters
    ----------
    chain : Chain
        Its chambers' calibrated stretch ranges.
    peaks : tuple of float
        The largest stretch of each chamber.

    Returns
    -------
    str
        The chambers beyond their calibrated range (how far above the top of the range) and
        those beyond :data:`BURST_STRETCH`.
    """
    if not peaks:
        return ""
    parts = []
    beyond = [
        (j, ch.calibrated_stretch)
        for j, ch in enumerate(chain.chambers)
        if ch.calibrated_stretch is not None
        and peaks[j] > ch.calibrated_stretch[1] * (1.0 + CALIBRATION_MARGIN)
    ]
    if beyond:
        top = max(peaks[j] for j, _ in beyond)
        ranges = sorted({cal for _, cal in beyond})
        worst = max(peaks[j] / cal[1] - 1.0 for j, cal in beyond)
        parts.append(
            f"law extrapolated: {_chambers_text([j + 1 for j, _ in beyond])} reached "
            f"stretch up to {top:.4g}, {worst:.0%} beyond the calibrated range "
            + ", ".join(f"{lo:.4g}..{hi:.4g}" for lo, hi in ranges)
        )
    burst = [j + 1 for j, x in enumerate(peaks) if x > BURST_STRETCH]
    if burst:
        parts.append(
            f"burst scale (stretch > {BURST_STRETCH:g}, beyond the burst stretch of typical "
            f"latex balloons): {_chambers_text(burst)}, up to "
            f"{max(peaks[j - 1] for j in burst):.4g}"
        )
    return "; ".join(parts)


def _chambers_text(ids: list[int]) -> str:
    """``"chamber 2"``, ``"chambers 1, 3"`` or ``"chambers 1-5"`` (1-based, sorted)."""
    if len(ids) == 1:
        return f"chamber {ids[0]}"
    if ids == list(range(ids[0], ids[-1] + 1)) and len(ids) > 2:
        return f"chambers {ids[0]}-{ids[-1]}"
    return "chambers " + ", ".join(str(i) for i in ids)


def _threshold_volumes(
    ode: ChainODE, lam_a: Array, lam_b: Array
) -> tuple[Array | None, Array | None]:
    """The thresholds as volumes, m^3 (None where no chamber has that threshold)."""
    return tuple(  # type: ignore[return-value]
        ode.volume0 * th**3 if np.any(np.isfinite(th)) else None for th in (lam_a, lam_b)
    )


def _thresholds(
    chain: Chain, ode: ChainODE
) -> tuple[Array, Array, tuple[Array | None, Array | None]]:
    """Each chamber's ``lam_A`` and ``lam_B`` (NaN where it has none) and both as volumes,
    once per ChainODE (equal chains share it, and their limit points)."""
    hit = getattr(ode, "thresholds", None)
    if hit is not None:
        return hit  # type: ignore[no-any-return]
    shape = _shape_facts(chain)
    hit = shape.get("thresholds") if shape is not None else None
    if hit is None:
        if shape is not None and "limit_points" not in chain.__dict__:
            # the cached extrema's first window per distinct chamber (chain.limit_points'
            # lam_a and lam_b, without forming them; shape: every law cacheable, N <= 16)
            nan = math.nan
            a_list = [nan] * chain.n
            b_list = [nan] * chain.n
            for group in chain.identical_groups:
                w = _first_window(chain.chambers[group[0]].law)
                if w is not None:
                    for i in group:
                        a_list[i] = w[0]
                        b_list[i] = nan if w[2] is None else w[2]
            lam_a = np.array(a_list)
            lam_b = np.array(b_list)
            v_th = tuple(  # _threshold_volumes, its test of finite values in Python floats
                ode.volume0 * th**3 if any(map(math.isfinite, xs)) else None
                for th, xs in ((lam_a, a_list), (lam_b, b_list))
            )
        else:
            lps = chain.limit_points
            lam_a = np.array([lp.lam_a if lp is not None else np.nan for lp in lps])
            lam_b = np.array(
                [lp.lam_b if (lp is not None and lp.lam_b is not None) else np.nan for lp in lps]
            )
            v_th = _threshold_volumes(ode, lam_a, lam_b)
        hit = (lam_a, lam_b, v_th)
        if shape is not None:
            shape["thresholds"] = hit
    ode.thresholds = hit
    return hit  # type: ignore[no-any-return]


#: chains of at most this many chambers share their thresholds and falling volumes with an
#: earlier chain of the same laws, r0 and d0 (a longer chain's key would cost more to hash
#: than a short call's bookkeeping; a long chain is rebuilt rarely)
SHAPE_CACHE_CHAMBERS = 16
#: chains' shapes kept (the most recent first out when full)
SHAPE_CACHE_SIZE = 64
_SHAPE_CACHE: dict[tuple[Any, ...], dict[str, Any]] = {}


def _shape_facts(chain: Chain) -> dict[str, Any] | None:
    """The facts of a chain that do not depend on its chambers' asymmetries ``c`` (their
    thresholds in stretch and as volumes, their falling intervals as volumes), shared by
    every chain of the same laws, ``r0`` and ``d0`` in the same order (a fit over ``c``
    builds one per call; ``c`` scales the pressure only). Kept in this very chain's memo;
    None for a long chain or a law whose extrema are not cached per value
    (:func:`ogdenfit.chamber._cacheable`)."""
    memo = chain_memo(chain)
    if "shape" in memo:
        return memo["shape"]  # type: ignore[no-any-return]
    facts: dict[str, Any] | None = None
    if chain.n <= SHAPE_CACHE_CHAMBERS:
        try:
            key = tuple((ch.law, ch.r0, ch.d0) for ch in chain.chambers)
            if all(_cacheable(ch.law) for ch in chain.chambers):
                facts = _SHAPE_CACHE.get(key)
                if facts is None:
                    if len(_SHAPE_CACHE) >= SHAPE_CACHE_SIZE:
                        del _SHAPE_CACHE[next(iter(_SHAPE_CACHE))]
                    facts = _SHAPE_CACHE[key] = {}
        except TypeError:  # a law that is not hashable
            facts = None
    memo["shape"] = facts
    return facts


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


def _compiled_stability(ode: ChainODE) -> Any:
    """The stability indicator at one state as compiled code (the chain's law table), or
    None when the compiled analysis does not apply (numba off, a law without compiled form)."""
    if not jit.enabled():
        return None
    table = ode.kernel.compiled_table
    if table is None:
        return None
    inv_v0 = ode._inv_v0
    return lambda y: aj.stability_at(np.ascontiguousarray(y, dtype=float), *table, inv_v0)


def _events_compiled(
    ode: ChainODE,
    dense: RosenbrockDense,
    t_end: float,
    lam_a: Array,
    lam_b: Array,
    xtol: float,
    screen: tuple[Array, Array, Array] | None = None,
    v_th: tuple[Array | None, Array | None] | None = None,
) -> tuple[Array, Array, Array, list[Crossing]]:
    """:func:`_events_numpy` on the RODAS4 dense output, compiled (:mod:`.event_kernels`):
    the same samples, the same crossings (to the root finder's ``xtol``); with ``screen``
    (:func:`~ogdenfit.simulation.stability_roots.falling_volumes`) the stability indicator
    evaluates the slopes only where it needs them
    (:func:`~ogdenfit.simulation.stability_roots.screened_samples`)."""
    t, y, h1, h2 = dense.t, dense.y, dense.h1, dense.h2
    if t.size < 2:  # nothing was integrated (t_end = 0): the start is the only sample
        t, y = t[:1], y[:1]
        h1 = h2 = np.zeros((0, y.shape[1]))
    table = ode.kernel.compiled_table  # the integrator's own evaluation of the laws
    if table is not None and screen is not None:
        t_fine, s_fine, bad = screened_samples(
            t, y, h1, h2, float(t_end), table, ode._inv_v0, screen
        )
        if bad >= 0:
            raise _domain_error(t_fine[bad], dense(np.array([t_fine[bad]]))[0])
    elif table is not None:
        t_fine, s_fine, bad = aj.stability_samples(t, y, h1, h2, float(t_end), *table, ode._inv_v0)
        if bad >= 0:
            raise _domain_error(t_fine[bad], dense(np.array([t_fine[bad]]))[0])
    else:
        t_fine, y_fine = aj.fine_samples(t, y, h1, h2, float(t_end))
        _check_domain(t_fine, y_fine)
        s_fine = _stability_on_samples(ode, ode.stretch(y_fine), y_fine)
    crossings: list[Crossing] = []  # in the order found; label_transitions sorts them by time
    if v_th is None:
        v_th = _threshold_volumes(ode, lam_a, lam_b)
    for name, vol in zip(("lam_a", "lam_b"), v_th, strict=True):
        if vol is None:  # no chamber has this threshold
            continue
        tc, ch, dr = aj.threshold_crossings(t, y, h1, h2, float(t_end), vol, float(xtol))
        crossings += [
            Crossing(a, b, name, c)
            for a, b, c in zip(tc.tolist(), ch.tolist(), dr.tolist(), strict=True)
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
            f"from t = {fmt_duration(a, 6)} to {fmt_duration(b, 6)} (a solver holding them on "
            "the unstable branch?)"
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
        f"(initial_stretch) and stayed there until t = {fmt_duration(b, 6)}: {efolds:.3g} "
        "e-folds of the "
        f"growing mode, more than the {allowed:.3g} that amplify their initial relative "
        f"difference {delta:.2g} to order one (an exactly symmetric start is an unstable "
        f"equilibrium; a solver held them on the unstable branch?)"
    )
