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
from ogdenfit.simulation.law_kernels import LAW_GENT as _LAW_GENT
from ogdenfit.simulation.law_kernels import LAW_POWER as _LAW_POWER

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


#: relative step at which the compiled limit-point search's bisections and Newton steps stop
#: (as :mod:`ogdenfit.laws.extrema`: Brent's rtol = 4 eps)
_SEARCH_RTOL = 4.0 * 2.220446049250313e-16
_SEARCH_MAX_ITER = 100
#: grid points between exact evaluations of a power sum's powers in the compiled scan
_RESEED = 32


@jitable
def _tension_derivs(lam, code, C, E, P):  # pragma: no cover - compiled
    """``(T, dT/dlam, d2T/dlam2)`` of a one-chamber law table (scale 1: the law's tension)
    at stretch ``lam``: a power sum term by term, an ``I1`` law from the first three
    derivatives of ``f`` along the equibiaxial path (``law_kernels``' codes and
    parameters)."""
    c = code[0]
    if c == _LAW_POWER:
        loglam = math.log(lam)
        t0 = 0.0
        t1 = 0.0
        t2 = 0.0
        for k in range(C.shape[0]):
            ck = C[k, 0]
            if ck == 0.0:
                continue
            e = E[k, 0]
            w = math.exp(e * loglam)  # lam**e
            t0 += ck * w
            t1 += ck * e * w / lam
            t2 += ck * e * (e - 1.0) * w / (lam * lam)
        return t0, t1, t2
    il = 1.0 / lam
    il2 = il * il
    il4 = il2 * il2
    il5 = il4 * il
    il6 = il4 * il2
    il7 = il6 * il
    xi = 2.0 * lam * lam + il4 - 3.0
    d1 = 4.0 * (lam - il5)  # dI1/dlam
    d2 = 4.0 + 20.0 * il6  # d2I1/dlam2
    g0 = 4.0 * (il - il7)  # g = lam**-2 dI1/dlam
    g1 = 4.0 * (7.0 * il7 * il - il2)
    g2 = 4.0 * (2.0 * il2 * il - 56.0 * il7 * il2)
    if c == _LAW_GENT:
        gap = P[1, 0] - xi
        if not gap > 0.0:
            return math.nan, math.nan, math.nan
        f1 = P[0, 0] / gap
        f2 = f1 / gap
        f3 = 2.0 * f2 / gap
    else:  # a polynomial f'(x) = sum_j P[1 + j] (x + P[0])**j, with two derivatives
        z = xi + P[0, 0]
        f1 = 0.0
        f2 = 0.0
        f3 = 0.0
        for j in range(P.shape[0] - 1, 0, -1):
            f3 = f3 * z + 2.0 * f2
            f2 = f2 * z + f1
            f1 = f1 * z + P[j, 0]
    t0 = f1 * g0
    t1 = f2 * d1 * g0 + f1 * g1
    t2 = f3 * d1 * d1 * g0 + f2 * (d2 * g0 + 2.0 * d1 * g1) + f1 * g2
    return t0, t1, t2


@jitable
def _one_sign(a, m, b):  # pragma: no cover - compiled
    """Finite values, the middle one non-zero, all of its sign (``extrema._one_sign``)."""
    if not (math.isfinite(a) and math.isfinite(m) and math.isfinite(b)) or m == 0.0:
        return False
    neg = m < 0.0
    return ((a < 0.0) == neg) and ((b < 0.0) == neg)


@jitable
def _grad_sign(lam, code, C, E, P):  # pragma: no cover - compiled
    """``4 T' + lam T''``: the sign of the lam-derivative of the grid's ``lam**4 T'``."""
    _, t1, t2 = _tension_derivs(lam, code, C, E, P)
    return 4.0 * t1 + lam * t2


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

    def limit_search(grid, code, C, E, P):  # pragma: no cover - compiled
        """Every extremum of one law's tension on ``grid``: ``(lam, T, is_max, status)``,
        status 0, or 1 when the numpy search must decide (a grid value zero or not finite,
        more extrema or candidates than the buffers hold)."""
        n = grid.size
        empty = np.zeros(0)
        flags = np.zeros(0, dtype=np.bool_)
        s = np.empty(n)
        if code[0] == _LAW_POWER:  # sum_j C_j E_j lam**(E_j + 3), the powers by recurrence
            nt = C.shape[0]
            ce = np.empty(nt)
            a = np.empty(nt)
            q = np.empty(nt)
            u = np.empty(nt)
            h = math.log(grid[n - 1]) / (n - 1)  # the grid's step in log(lam)
            for j in range(nt):
                ce[j] = C[j, 0] * E[j, 0]
                a[j] = E[j, 0] + 3.0
                q[j] = math.exp(a[j] * h)
            for k in range(n):
                if k % _RESEED == 0:  # exact powers again (the recurrence's error stays
                    lg = math.log(grid[k])  # below _RESEED units in the last place)
                    for j in range(nt):
                        u[j] = math.exp(a[j] * lg)
                else:
                    for j in range(nt):
                        u[j] *= q[j]
                v = 0.0
                for j in range(nt):
                    v += ce[j] * u[j]
                s[k] = v
        else:  # an I1 law: lam**4 (f'' I1' g + f' g'), written out (a call per point costs
            gent = code[0] == _LAW_GENT  # more than the arithmetic)
            p0 = P[0, 0]
            p1 = P[1, 0]
            nr = P.shape[0]
            for k in range(n):
                lam = grid[k]
                il = 1.0 / lam
                il2 = il * il
                il4 = il2 * il2
                il7 = il4 * il2 * il
                xi = 2.0 * lam * lam + il4 - 3.0
                d1 = 4.0 * (lam - il4 * il)
                g0 = 4.0 * (il - il7)
                g1 = 4.0 * (7.0 * il7 * il - il2)
                if gent:
                    gap = p1 - xi
                    if not gap > 0.0:
                        s[k] = math.nan
                        continue
                    f1 = p0 / gap
                    f2 = f1 / gap
                else:
                    z = xi + p0
                    f1 = 0.0
                    f2 = 0.0
                    for j in range(nr - 1, 0, -1):
                        f2 = f2 * z + f1
                        f1 = f1 * z + P[j, 0]
                l2 = lam * lam
                s[k] = l2 * l2 * (f2 * d1 * g0 + f1 * g1)
        for k in range(n):
            if not math.isfinite(s[k]) or s[k] == 0.0 or fingerprint < 0:
                return empty, empty, flags, 1
        cap = 16
        lo = np.empty(cap)
        hi = np.empty(cap)
        flo = np.empty(cap)
        fhi = np.empty(cap)
        nb = 0
        for c in range(n - 1):  # sign changes between neighbours
            if (s[c] < 0.0) != (s[c + 1] < 0.0):
                if nb == cap:
                    return empty, empty, flags, 1
                lo[nb] = grid[c]
                hi[nb] = grid[c + 1]
                flo[nb] = s[c]
                fhi[nb] = s[c + 1]
                nb += 1
        # candidates of a pair hidden between grid points: |s| at a local minimum between
        # neighbours of its sign, and in the range's first and last intervals
        ccap = 16
        cx = np.empty((ccap, 3))
        cf = np.empty((ccap, 3))
        nc = 0
        for c in range(n - 2):
            a1 = abs(s[c + 1])
            if a1 < abs(s[c]) and a1 <= abs(s[c + 2]) and _one_sign(s[c], s[c + 1], s[c + 2]):
                if nc == ccap:
                    return empty, empty, flags, 1
                cx[nc, 0], cx[nc, 1], cx[nc, 2] = grid[c], grid[c + 1], grid[c + 2]
                cf[nc, 0], cf[nc, 1], cf[nc, 2] = s[c], s[c + 1], s[c + 2]
                nc += 1
        if _one_sign(s[1], s[0], s[1]) and abs(s[0]) < abs(s[1]):
            if nc == ccap:
                return empty, empty, flags, 1
            cx[nc, 0], cx[nc, 1], cx[nc, 2] = grid[0], grid[0], grid[1]
            cf[nc, 0], cf[nc, 1], cf[nc, 2] = s[0], s[0], s[1]
            nc += 1
        if _one_sign(s[n - 2], s[n - 1], s[n - 2]) and abs(s[n - 1]) < abs(s[n - 2]):
            if nc == ccap:
                return empty, empty, flags, 1
            cx[nc, 0], cx[nc, 1], cx[nc, 2] = grid[n - 2], grid[n - 1], grid[n - 1]
            cf[nc, 0], cf[nc, 1], cf[nc, 2] = s[n - 2], s[n - 1], s[n - 1]
            nc += 1
        # the slope's extremum next to each candidate, by bisection on the sign of its
        # derivative (every candidate until the last has converged, as the numpy search)
        keep = np.zeros(nc, dtype=np.bool_)
        negs = np.zeros(nc, dtype=np.bool_)
        left = np.empty(nc)
        right = np.empty(nc)
        fleft = np.empty(nc)
        fright = np.empty(nc)
        blo = np.empty(nc)
        bhi = np.empty(nc)
        for q in range(nc):
            neg = cf[q, 1] < 0.0
            d_l = _grad_sign(cx[q, 0], code, C, E, P)
            d_m = _grad_sign(cx[q, 1], code, C, E, P)
            d_r = _grad_sign(cx[q, 2], code, C, E, P)
            falls_l = (d_l < 0.0) != neg  # |s| falls where d's sign differs from s's
            rises_m = ((d_m < 0.0) == neg) and d_m != 0.0
            rises_r = (d_r < 0.0) == neg
            first = falls_l and rises_m
            second = (not rises_m) and d_m != 0.0 and rises_r
            fin = math.isfinite(d_l) and math.isfinite(d_m) and math.isfinite(d_r)
            if (first or second) and fin:
                keep[q] = True
                negs[q] = neg
                j = 0 if first else 1
                left[q] = cx[q, j]
                right[q] = cx[q, j + 1]
                fleft[q] = cf[q, j]
                fright[q] = cf[q, j + 1]
                blo[q] = left[q]
                bhi[q] = right[q]
        if np.any(keep):
            for _ in range(_SEARCH_MAX_ITER):
                done = True
                for q in range(nc):
                    if not keep[q]:
                        continue
                    mid = 0.5 * (blo[q] + bhi[q])
                    if (_grad_sign(mid, code, C, E, P) < 0.0) != negs[q]:
                        blo[q] = mid  # |s| still falling
                    else:
                        bhi[q] = mid
                    if not (bhi[q] - blo[q] <= _SEARCH_RTOL * bhi[q]):
                        done = False
                if done:
                    break
            for q in range(nc):
                if not keep[q]:
                    continue
                x = 0.5 * (blo[q] + bhi[q])
                _, s_x, _ = _tension_derivs(x, code, C, E, P)
                if ((s_x < 0.0) != negs[q]) and s_x != 0.0:  # two roots either side of x
                    if nb + 2 > cap:
                        return empty, empty, flags, 1
                    lo[nb], hi[nb], flo[nb], fhi[nb] = left[q], x, fleft[q], s_x
                    lo[nb + 1], hi[nb + 1] = x, right[q]
                    flo[nb + 1], fhi[nb + 1] = s_x, fright[q]
                    nb += 2
        order = np.argsort(lo[:nb], kind="mergesort")
        lam_out = np.empty(nb)
        t_out = np.empty(nb)
        is_max = np.empty(nb, dtype=np.bool_)
        for r in range(nb):
            b = order[r]
            a_lo = lo[b]
            a_hi = hi[b]
            f_lo = flo[b]
            # Newton's step where it stays inside the bracket and shrinks fast enough, else
            # bisection (rtsafe, as extrema._refine), to a relative step of 4 eps
            if f_lo < 0.0:
                xl, xh = a_lo, a_hi
            else:
                xl, xh = a_hi, a_lo
            x = 0.5 * (a_lo + a_hi)
            dx_old = abs(a_hi - a_lo)
            dx = dx_old
            _, f, df = _tension_derivs(x, code, C, E, P)
            if f != 0.0:
                for _ in range(_SEARCH_MAX_ITER):
                    outside = ((x - xh) * df - f) * ((x - xl) * df - f) > 0.0
                    slow = abs(2.0 * f) > abs(dx_old * df)
                    if outside or slow or not math.isfinite(df) or df == 0.0:
                        step = 0.5 * (xh - xl)
                        new = xl + step
                    else:
                        step = f / df
                        new = x - step
                    dx_old = dx
                    dx = step
                    x = new
                    if abs(step) <= _SEARCH_RTOL * abs(new):
                        break
                    _, f, df = _tension_derivs(x, code, C, E, P)
                    if f < 0.0:
                        xl = x
                    else:
                        xh = x
                    if f == 0.0:
                        break
            t0, _, _ = _tension_derivs(x, code, C, E, P)
            lam_out[r] = x
            t_out[r] = t0
            is_max[r] = f_lo > 0.0
        return lam_out, t_out, is_max, 0

    return (
        njit(cache=True, name=f"{__name__}.screened_samples")(screened_samples),
        njit(cache=True, name=f"{__name__}.stability_crossings")(stability_crossings),
        njit(cache=True, name=f"{__name__}.limit_search")(limit_search),
    )


_KERNELS: Any = None


def _kernels() -> Any:
    global _KERNELS
    if _KERNELS is None:
        _KERNELS = _build(source_fingerprint(*KERNEL_SOURCES))
    return _KERNELS


#: stretch grids of the compiled limit-point search, by their upper end (the default range's
#: is the same for every law without lock-up)
_GRIDS: dict[float, Array] = {}
#: grids kept (one per Gent lock-up a fit tries would grow without bound)
GRIDS_KEPT = 64


#: the parameters (none) of a power-sum law and the terms (none) of an I1 law, as the
#: compiled search takes them (read only)
_NO_PARAMS = np.zeros((6, 1))
_NO_TERMS = np.zeros((1, 1))
#: one-chamber code arrays, by code
_CODES: dict[int, NDArray[np.int64]] = {}
_BUILTIN: tuple[tuple[type, ...], tuple[type, ...]] | None = None


def _builtin_classes() -> tuple[tuple[type, ...], tuple[type, ...]]:
    """The exact built-in classes with a compiled form: those whose tension is a power sum
    (Ogden, Mooney-Rivlin, neo-Hookean) and the others (Gent, Yeoh, Arruda-Boyce); not a
    Mullins law, not a subclass."""
    global _BUILTIN
    if _BUILTIN is None:
        from ogdenfit.laws import ArrudaBoyce, Gent, MooneyRivlin, NeoHookean, Ogden, Yeoh

        _BUILTIN = ((MooneyRivlin, NeoHookean, Ogden), (ArrudaBoyce, Gent, Yeoh))
    return _BUILTIN


def _exact_builtin(law: Any) -> bool:
    """An exact built-in class with a compiled form (not a Mullins law, not a subclass)."""
    power, other = _builtin_classes()
    return type(law) in power or type(law) in other


_EXTREMA_DEPS: tuple[Any, ...] | None = None


def law_extrema(
    law: Any, lam_max: float | None = None
) -> tuple[tuple[float, float, bool], ...] | None:
    """Every extremum of a built-in law's tension on ``1 <= lam <= lam_max``, compiled.

    The search of :func:`ogdenfit.laws.extrema.tension_extrema` for one law (the same
    logarithmic grid of :data:`~ogdenfit.laws.extrema.GRID_POINTS` points up to the same
    upper end, its sign changes, the pairs hidden between two grid points, the same
    safeguarded Newton refinement to a relative step of 4 eps) in one compiled pass, with
    ``T``, ``T'`` and ``T''`` from the law's compiled form
    (:func:`~ogdenfit.simulation.law_kernels.law_code`): ~15 us against ~0.8 ms. The roots
    agree with the numpy search's to ~1e-15 relative (both converge to machine precision;
    ``tests/simulation/test_stability_roots.py`` checks them against it).

    Parameters
    ----------
    law : HyperelasticLaw
        The law.
    lam_max : float, optional
        Upper end of the search (default :data:`~ogdenfit.laws.extrema.DEFAULT_SEARCH_STRETCH`;
        just below lock-up when that comes first, as the numpy search).

    Returns
    -------
    tuple of (float, float, bool) or None
        ``(lam, T, is_max)`` of every extremum in order of stretch (``T`` in Pa), as
        :func:`ogdenfit.chamber._law_extrema`; None where the compiled search does not
        apply (a law that is not an exact built-in class, a Mullins law, numba off) or
        cannot decide alone (a grid value exactly zero or not finite): the numpy search
        then runs.
    """
    global _EXTREMA_DEPS
    if _EXTREMA_DEPS is None:  # imported once (a fit searches a new law at every call)
        from ogdenfit.integrate import jit
        from ogdenfit.laws.extrema import DEFAULT_SEARCH_STRETCH, GRID_POINTS
        from ogdenfit.simulation.chain_ode import lock_stretch
        from ogdenfit.simulation.law_kernels import LAW_POWER, law_code

        _EXTREMA_DEPS = (
            jit,
            DEFAULT_SEARCH_STRETCH,
            GRID_POINTS,
            lock_stretch,
            LAW_POWER,
            law_code,
        )
    jit, DEFAULT_SEARCH_STRETCH, GRID_POINTS, lock_stretch, LAW_POWER, law_code = _EXTREMA_DEPS
    power_law, other_law = _builtin_classes()
    kind = type(law)
    if not (kind in power_law or kind in other_law) or not jit.enabled():
        return None
    top = DEFAULT_SEARCH_STRETCH if lam_max is None else float(lam_max)
    if kind in power_law:  # its terms as the law gives them (no pairs needed here)
        coef, exps = law.tension_power_terms()
        C = np.array(coef, dtype=float).reshape(-1, 1)
        E = np.array(exps, dtype=float).reshape(-1, 1)
        code, P = LAW_POWER, _NO_PARAMS
        upper = top  # no lock-up
    else:
        form = law_code(law)
        if form is None:
            return None
        code, params, _ = form
        C = E = _NO_TERMS
        P = np.ascontiguousarray(params, dtype=float).reshape(-1, 1)
        lock = lock_stretch(law)  # law.max_stretch("equibiaxial"), kept per law
        upper = min(top, 1.0 + (lock - 1.0) * (1.0 - 1e-9)) if math.isfinite(lock) else top
    if not (math.isfinite(upper) and upper > 1.0):
        return None
    grid = _GRIDS.get(upper)
    if grid is None:
        grid = np.geomspace(1.0, upper, GRID_POINTS)
        if len(_GRIDS) >= GRIDS_KEPT:
            _GRIDS.clear()
        _GRIDS[upper] = grid
    codes = _CODES.get(code)
    if codes is None:
        codes = _CODES[code] = np.array([code], dtype=np.int64)
    lam, t, is_max, status = _kernels()[2](grid, codes, C, E, P)
    if status != 0:
        return None
    return tuple(
        (float(a), float(b), bool(c))
        for a, b, c in zip(lam.tolist(), t.tolist(), is_max.tolist(), strict=True)
    )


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
    if n <= 16:  # the same arrays from Python lists (a short chain: numpy's indexing costs)
        lo_rows: list[list[float]] = [[]] * n
        hi_rows: list[list[float]] = [[]] * n
        pad = [math.nan] * w
        for rows, own in per_group:
            a_row = [a for a, _ in own] + pad[len(own) :]
            b_row = [b for _, b in own] + pad[len(own) :]
            for r in rows:
                lo_rows[r] = a_row
                hi_rows[r] = b_row
        lo = np.array(lo_rows, dtype=float)
        hi = np.array(hi_rows, dtype=float)
    else:
        lo = np.full((n, w), np.nan)
        hi = np.full((n, w), np.nan)
        for rows, own in per_group:
            for j, (a, b) in enumerate(own):
                lo[rows, j] = a
                hi[rows, j] = b
    cube = v0[:, None]  # > 0: inf stays inf, NaN padding stays NaN (no invalid operation)
    vlo = cube * lo**3
    vhi = cube * hi**3
    vcap = np.minimum(v0 * DEFAULT_SEARCH_STRETCH**3, np.asarray(ode.volume_max, dtype=float))
    if mullins:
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
