"""The ends of the chain's unstable episodes, located in compiled code (numba, optional).

After an integration the analysis (:func:`ogdenfit.simulation.trajectory_analysis.analyse`)
needs the times at which the chain's stability indicator
(:func:`ogdenfit.simulation.chain_ode.stability_indicator`) changes sign: the ends of its
unstable episodes, which decide whether a label change is a snap. The indicator has kinks
and jumps between the samples (where a chamber enters its bistable window), so each sign
change bracketed by the samples is located on the dense output, not interpolated.

Done with ``scipy.optimize.brentq`` on a Python function of time, every evaluation costs a
dense-output call and a trip into compiled code: about 30 us, 30 evaluations per snap, most of
the analysis of a short run. :func:`stability_crossings` does the same search in one compiled
pass: for each sign change between consecutive samples (the same samples and indicator
values as :func:`ogdenfit.simulation.event_kernels.stability_samples`) it brackets the root
inside that step's dense polynomial and narrows it by regula falsi (Illinois) with a bisection
whenever the bracket fails to halve in three iterations, to the analysis' time tolerance
``xtol``, as ``brentq(xtol=xtol)`` does. ``tests/simulation/test_stability_roots.py`` checks
that both give the same times to ``xtol``.

Screening (:func:`screened_samples`): the indicator needs every chamber's slope only when
exactly one chamber is on a falling branch of its p(lam) (then it is ``1 - k_neg sum 1/k_i``);
with none it is 1 and with two or more -1, whatever the slopes. Which chambers are on a
falling branch follows from their volumes against the chambers' limit points (the falling
intervals between each maximum of p(lam) and the next minimum, as volumes), a comparison
instead of a law evaluation; a chamber above the limit-point search's range or at its
lock-up volume is evaluated in full. So the indicator is the one of
:func:`ogdenfit.simulation.event_kernels.stability_samples` at every sample (up to a volume
within round-off of a limit point, where the slope itself is round-off) at a fraction of the
cost on long chains, where few chambers are ever on the falling branch at once.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ogdenfit.integrate.jit import jitable, njit, source_fingerprint
from ogdenfit.simulation.event_kernels import _fill, _indicator, _samples

Array = NDArray[np.float64]

#: the modules compiled into the kernel besides this one (its cache key covers them)
KERNEL_SOURCES = (
    "ogdenfit.simulation.event_kernels",
    "ogdenfit.simulation.law_kernels",
    "ogdenfit.simulation.power_sum_kernel",
    "ogdenfit.integrate.dense_compiled",
)


@jitable
def _screen(buf, vlo, vhi, vcap):  # pragma: no cover - compiled
    """The indicator at volumes ``buf`` where the chambers' falling intervals ``(vlo[i, w],
    vhi[i, w])`` (NaN padded) decide it: 1 with none of them inside one, -1 with two or
    more, NaN outside the domain; 0 where the slopes are needed (exactly one inside, or a
    volume at or above ``vcap``): the caller then evaluates :func:`_indicator`, which is
    never 0 there (a falling chamber's term makes it differ from 1 and -1, and 0 only at a
    root, which the caller's evaluation gives itself).

    Kept free of the law evaluation: with the call to :func:`_indicator` inside it, the
    compiled screen cost ~60 ns per sample and chamber instead of ~5 (the sample loop of a
    short run took 40 us instead of 5 with no chamber falling).
    """
    n = buf.size
    nneg = 0
    for i in range(n):
        v = buf[i]
        if not (math.isfinite(v) and v > 0.0):
            return math.nan
        if v >= vcap[i]:  # beyond what the limit points describe: the full evaluation
            return 0.0
        for w in range(vlo.shape[1]):
            if vlo[i, w] < v < vhi[i, w]:
                nneg += 1
                break
    if nneg == 0:
        return 1.0
    if nneg >= 2:
        return -1.0
    return 0.0


def _build(fingerprint: int) -> Any:

    def screened_samples(
        t, y, h1, h2, t_end, code, C, E, P, inv_v0, vlo, vhi, vcap
    ):  # pragma: no cover - compiled
        """Sample times, the indicator at each (screened) and the first sample outside the
        physical domain (-1 when none), as ``event_kernels.stability_samples``."""
        if fingerprint < 0:  # never: ties numba's cache key to the sources compiled in
            t_end = -1.0
        ks, ths, ts = _samples(t, t_end)
        ss = np.empty(ts.size)
        buf = np.empty(y.shape[1])
        bad = -1
        for r in range(ts.size):
            _fill(y, h1, h2, ks[r], ths[r], buf)
            g = _screen(buf, vlo, vhi, vcap)
            if g == 0.0:  # the slopes are needed
                g = _indicator(buf, code, C, E, P, inv_v0)
            ss[r] = g
            if bad < 0 and math.isnan(ss[r]):
                bad = r
        return ts, ss, bad

    def stability_crossings(
        t, y, h1, h2, t_end, code, C, E, P, inv_v0, vlo, vhi, vcap, ss, xtol
    ):  # pragma: no cover - compiled
        """Times and directions (+1 rising, -1 falling) of the indicator's sign changes.

        ``ss`` are the indicator's values at the samples of :func:`screened_samples`.
        """
        if fingerprint < 0:  # never (as above)
            xtol = -xtol
        ks, ths, ts = _samples(t, t_end)
        m = ts.size
        n = y.shape[1]
        buf = np.empty(n)
        times = np.empty(max(m - 1, 1))
        dirs = np.empty(max(m - 1, 1), dtype=np.int64)
        count = 0
        for r in range(m - 1):
            ga = ss[r]
            gb = ss[r + 1]
            if not (math.isfinite(ga) and math.isfinite(gb)):
                continue
            if (ga > 0.0) == (gb > 0.0):
                continue
            if ga == 0.0:
                tc = ts[r]
            elif gb == 0.0:
                tc = ts[r + 1]
            else:
                k = ks[r + 1]  # the step that holds (ts[r], ts[r + 1]]
                tha = ths[r] if ks[r] == k else 0.0
                thb = ths[r + 1]
                dt = t[k + 1] - t[k]
                tol = max(xtol / dt, 4e-16) if dt > 0.0 else 1.0
                side = 0
                width = thb - tha
                slow = 0
                for _ in range(400):
                    if thb - tha <= tol:
                        break
                    th = (tha * gb - thb * ga) / (gb - ga)
                    if slow >= 3 or not (tha < th < thb):
                        th = 0.5 * (tha + thb)
                        slow = 0
                    _fill(y, h1, h2, k, th, buf)
                    g = _screen(buf, vlo, vhi, vcap)
                    if g == 0.0:  # the slopes are needed
                        g = _indicator(buf, code, C, E, P, inv_v0)
                    if not math.isfinite(g):
                        break
                    if g == 0.0:
                        tha = th
                        thb = th
                        break
                    if (g > 0.0) == (gb > 0.0):
                        thb, gb = th, g
                        if side == -1:
                            ga *= 0.5
                        side = -1
                    else:
                        tha, ga = th, g
                        if side == 1:
                            gb *= 0.5
                        side = 1
                    if thb - tha > 0.5 * width:
                        slow += 1
                    else:
                        slow = 0
                        width = thb - tha
                tc = t[k] + 0.5 * (tha + thb) * dt
            times[count] = tc
            dirs[count] = 1 if ss[r + 1] > ss[r] else -1
            count += 1
        return times[:count].copy(), dirs[:count].copy()

    return (
        njit(cache=True, name=f"{__name__}.screened_samples")(screened_samples),
        njit(cache=True, name=f"{__name__}.stability_crossings")(stability_crossings),
    )


_KERNELS: Any = None


def _kernels() -> Any:
    global _KERNELS
    if _KERNELS is None:
        _KERNELS = _build(source_fingerprint(*KERNEL_SOURCES))
    return _KERNELS


def falling_volumes(
    ode: Any, chambers: tuple[Any, ...], groups: tuple[tuple[int, ...], ...] | None = None
) -> tuple[Array, Array, Array]:
    """The chambers' falling intervals of p(lam) as volumes, and the volume up to which
    they are known.

    Parameters
    ----------
    ode : ChainODE
        Its stress-free volumes and lock-up volumes (``volume0``, ``volume_max``).
    chambers : tuple of Chamber
        The chain's chambers (their laws' extrema: the search behind
        :meth:`ogdenfit.Chamber.limit_points`, cached per law).
    groups : tuple of tuple of int, optional
        Indices of identical chambers (:attr:`ogdenfit.Chain.identical_groups`), which
        share their intervals; found here when not given.

    Returns
    -------
    vlo, vhi : ndarray, shape (N, W)
        Ends of each chamber's falling intervals (between a maximum and the next minimum,
        from the start before a first minimum, to infinity after a last maximum), m^3; NaN
        padding. A chamber without extrema is falling everywhere or nowhere, by the sign of
        its slope at lam = 2.
    vcap : ndarray, shape (N,)
        Volume from which a chamber is evaluated in full: the top of the limit-point
        search (:data:`ogdenfit.chamber.DEFAULT_SEARCH_STRETCH`) or its lock-up volume; 0
        for a Mullins law (its unloading curve is not its law's).
    """
    from ogdenfit.chamber import DEFAULT_SEARCH_STRETCH, _law_extrema

    v0 = np.asarray(ode.volume0, dtype=float)
    n = v0.size
    chambers = tuple(chambers)
    if groups is None:
        found: dict[Any, list[int]] = {}  # identical chambers share their intervals
        for i, ch in enumerate(chambers):
            try:
                found.setdefault(ch, []).append(i)
            except TypeError:  # unhashable: its own group
                found.setdefault(("id", i), []).append(i)
        groups = tuple(tuple(g) for g in found.values())
    per_group: list[tuple[list[int], list[tuple[float, float]]]] = []
    mullins: list[int] = []
    from ogdenfit.laws.mullins import Mullins

    for group in groups:
        rows = list(group)
        ch = chambers[rows[0]]
        if isinstance(ch.law, Mullins):  # its curve depends on the history: in full always
            mullins += rows
        ext = _law_extrema(ch.law, None)  # (lam, T, is_max), in order of stretch
        own: list[tuple[float, float]] = []
        if not ext:
            if float(ch.dpressure(np.array([2.0]))[0]) < 0.0:
                own.append((0.0, math.inf))
        elif not ext[0][2]:  # a minimum first: falling from the start
            own.append((0.0, ext[0][0]))
        for i, (lam, _, is_max) in enumerate(ext):
            if is_max:
                own.append((lam, ext[i + 1][0] if i + 1 < len(ext) else math.inf))
        per_group.append((rows, own))
    w = max(1, max(len(own) for _, own in per_group))
    lo = np.full((n, w), np.nan)
    hi = np.full((n, w), np.nan)
    for rows, own in per_group:
        for j, (a, b) in enumerate(own):
            lo[rows, j] = a
            hi[rows, j] = b
    cube = v0[:, None]
    with np.errstate(invalid="ignore"):
        vlo = cube * lo**3
        vhi = cube * hi**3  # inf stays inf, NaN padding stays NaN
    vcap = np.minimum(v0 * DEFAULT_SEARCH_STRETCH**3, np.asarray(ode.volume_max, dtype=float))
    vcap[mullins] = 0.0
    return vlo, vhi, vcap


def screened_samples(
    t: Array,
    y: Array,
    h1: Array,
    h2: Array,
    t_end: float,
    table: tuple[Any, ...],
    inv_v0: Array,
    falling: tuple[Array, Array, Array],
) -> tuple[Array, Array, int]:
    """The stability indicator at the analysis' samples, screened by the limit points.

    Parameters
    ----------
    t, y, h1, h2 : ndarray
        The dense solution: nodes (s), volumes at the nodes (m^3) and each step's
        dense-output coefficients.
    t_end : float
        End of the analysed interval, s.
    table : tuple
        The chain's compiled law table (``ChainODE.kernel.compiled_table``).
    inv_v0 : ndarray
        Inverse stress-free volumes, 1/m^3.
    falling : tuple of ndarray
        :func:`falling_volumes` of the chain.

    Returns
    -------
    times : ndarray
        Sample times, s (nodes, step midpoints and ``t_end``).
    indicator : ndarray
        The indicator at each.
    bad : int
        First sample outside the physical domain, -1 when none.
    """
    ts, ss, bad = _kernels()[0](t, y, h1, h2, float(t_end), *table, inv_v0, *falling)
    return ts, ss, int(bad)


def stability_crossings(
    t: Array,
    y: Array,
    h1: Array,
    h2: Array,
    t_end: float,
    table: tuple[Any, ...],
    inv_v0: Array,
    falling: tuple[Array, Array, Array],
    ss: Array,
    xtol: float,
) -> tuple[Array, Array]:
    """Sign changes of the stability indicator on a RODAS dense solution, located.

    Parameters
    ----------
    t, y, h1, h2, t_end, table, inv_v0, falling
        As :func:`screened_samples`.
    ss : ndarray
        The indicator at the samples (:func:`screened_samples`).
    xtol : float
        Absolute time tolerance, s.

    Returns
    -------
    times : ndarray
        Crossing times, s, increasing.
    directions : ndarray of int
        +1 where the indicator rises through 0 (an unstable episode ends), -1 where it falls.
    """
    return _kernels()[1](t, y, h1, h2, float(t_end), *table, inv_v0, *falling, ss, float(xtol))
