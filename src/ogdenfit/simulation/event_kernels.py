"""Compiled event location on RODAS4 dense output (numba, optional).

The analysis after an integration (:func:`ogdenfit.simulation.trajectory_analysis.analyse`)
looks for sign changes of event functions at the step nodes *and* at the middle of every
step, then locates each bracketed crossing on the dense output. On the RODAS4 dense output
the per-step polynomial is known in closed form, so both jobs are done here in one compiled
pass over the steps instead of building (samples x chambers) arrays and calling a Python
root finder per crossing:

* :func:`threshold_crossings` - the crossings of a volume threshold by every chamber
  (``lam_A``, ``lam_B`` expressed as volumes), located by a bracketing Illinois iteration on
  the step's polynomial to the analysis' time tolerance;
* :func:`stability_samples` - the chain's stability indicator
  (:func:`ogdenfit.simulation.chain_ode.stability_indicator`) at every sample, for chains whose laws
  have a compiled form (:mod:`ogdenfit.simulation.law_kernels`, the same evaluation the
  integrator compiles), plus the index of the first sample outside the physical domain;
  :func:`stability_at` the same at one state;
* :func:`fine_samples` - the sample times and volumes themselves (for the laws without a
  compiled form, whose stability is then evaluated by numpy).

The sample set is exactly that of the numpy path: every node up to ``t_end``, every step's
midpoint before ``t_end`` and ``t_end`` itself. ``tests/test_simulate_analysis.py`` checks
that both paths find the same events.

Imported only when numba is installed (:data:`AVAILABLE`); without it the numpy path runs.
"""

from __future__ import annotations

import math

import numpy as np

from ogdenfit.integrate.dense_compiled import dense_step as _dense
from ogdenfit.integrate.jit import AVAILABLE, jitable, njit, source_fingerprint  # noqa: F401
from ogdenfit.simulation.law_kernels import LAW_POWER, chamber_slope


@jitable
def _step_thetas(t, k, t_end, out):  # pragma: no cover - compiled
    """Sample fractions of step ``k`` (its start, middle, end, cut at ``t_end``) in ``out``;
    returns how many (0 when the step starts at or after ``t_end``)."""
    ta = t[k]
    tb = t[k + 1]
    if ta >= t_end:
        return 0
    out[0] = 0.0
    m = 1
    if 0.5 * (ta + tb) < t_end:
        out[m] = 0.5
        m += 1
    out[m] = 1.0 if tb <= t_end else (t_end - ta) / (tb - ta)
    return m + 1


@jitable
def _sample_time(t, k, th, t_end):  # pragma: no cover - compiled
    """Time of the sample at fraction ``th`` of step ``k``, as the numpy path forms it."""
    if th == 1.0:
        return t[k + 1]
    if th == 0.5:
        return 0.5 * (t[k] + t[k + 1])
    return t_end


@jitable
def _root(y0, y1, a1, a2, target, tha, thb, ga, gb, tol):  # pragma: no cover - compiled
    """Fraction in ``[tha, thb]`` where the step's polynomial equals ``target``.

    ``ga = g(tha)`` and ``gb = g(thb)`` have opposite signs (``g = dense - target``);
    Illinois-modified regula falsi, with a bisection whenever the bracket fails to halve in
    three iterations, until the bracket is narrower than ``tol``.
    """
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
        g = _dense(y0, y1, a1, a2, th) - target
        if g == 0.0:
            return th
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
    # the secant estimate inside the final bracket (narrower than tol, or 400 iterations)
    return (tha * gb - thb * ga) / (gb - ga) if gb != ga else 0.5 * (tha + thb)


@njit(cache=True)
def threshold_crossings(t, y, h1, h2, t_end, vth, xtol):  # pragma: no cover - compiled
    """Crossings of ``vth[j]`` (m^3; NaN: none) by chamber ``j``'s volume up to ``t_end``.

    Parameters
    ----------
    t : ndarray, shape (S + 1,)
        Step nodes, s.
    y : ndarray, shape (S + 1, N)
        Volumes at the nodes, m^3.
    h1, h2 : ndarray, shape (S, N)
        Dense-output coefficients of each step.
    t_end : float
        End of the analysed interval, s.
    vth : ndarray, shape (N,)
        Threshold volume of each chamber, m^3 (NaN where there is none).
    xtol : float
        Absolute time tolerance, s.

    Returns
    -------
    times : ndarray
        Crossing times, s (in the order found: by step, then chamber).
    chambers : ndarray of int
        0-based chamber of each crossing.
    directions : ndarray of int
        +1 rising, -1 falling.
    """
    n_steps = t.size - 1
    n = y.shape[1]
    cap = 16
    times = np.empty(cap)
    chambers = np.empty(cap, dtype=np.int64)
    directions = np.empty(cap, dtype=np.int64)
    count = 0
    th = np.empty(3)
    g = np.empty(3)
    for k in range(n_steps):
        m = _step_thetas(t, k, t_end, th)
        if m == 0:
            break
        ta = t[k]
        dt = t[k + 1] - ta
        tol = max(xtol / dt, 4e-16)
        for j in range(n):
            v = vth[j]
            if not math.isfinite(v):
                continue
            y0 = y[k, j]
            y1 = y[k + 1, j]
            a1 = h1[k, j]
            a2 = h2[k, j]
            for s in range(m):
                g[s] = _dense(y0, y1, a1, a2, th[s]) - v
            for s in range(m - 1):
                ga = g[s]
                gb = g[s + 1]
                if not (math.isfinite(ga) and math.isfinite(gb)):
                    continue
                if (ga > 0.0) == (gb > 0.0):
                    continue
                if ga == 0.0:
                    tc = ta if th[s] == 0.0 else _sample_time(t, k, th[s], t_end)
                elif gb == 0.0:
                    tc = _sample_time(t, k, th[s + 1], t_end)
                else:
                    tc = ta + _root(y0, y1, a1, a2, v, th[s], th[s + 1], ga, gb, tol) * dt
                if count == cap:
                    cap *= 2
                    t2 = np.empty(cap)
                    c2 = np.empty(cap, dtype=np.int64)
                    d2 = np.empty(cap, dtype=np.int64)
                    for r in range(count):  # (a slice copy compiles numba's error texts)
                        t2[r] = times[r]
                        c2[r] = chambers[r]
                        d2[r] = directions[r]
                    times, chambers, directions = t2, c2, d2
                times[count] = tc
                chambers[count] = j
                directions[count] = 1 if gb > ga else -1
                count += 1
    return times[:count].copy(), chambers[:count].copy(), directions[:count].copy()


@jitable
def _n_samples(t, t_end):  # pragma: no cover - compiled
    th = np.empty(3)
    total = 1
    for k in range(t.size - 1):
        m = _step_thetas(t, k, t_end, th)
        if m == 0:
            break
        total += m - 1
    return total


@jitable
def _samples(t, t_end):  # pragma: no cover - compiled
    """Every sample as (step, fraction of it, time): t[0], then each step's midpoint and end
    (cut at ``t_end``), in time order."""
    total = _n_samples(t, t_end)
    ks = np.zeros(total, dtype=np.int64)
    ths = np.zeros(total)
    ts = np.empty(total)
    ts[0] = t[0]
    th = np.empty(3)
    c = 1
    for k in range(t.size - 1):
        m = _step_thetas(t, k, t_end, th)
        if m == 0:
            break
        for s in range(1, m):
            ks[c] = k
            ths[c] = th[s]
            ts[c] = _sample_time(t, k, th[s], t_end)
            c += 1
    return ks, ths, ts


@jitable
def _fill(y, h1, h2, k, th, out):  # pragma: no cover - compiled
    """The volumes at fraction ``th`` of step ``k`` into ``out`` (the node itself at 0)."""
    for i in range(y.shape[1]):
        out[i] = y[k, i] if th == 0.0 else _dense(y[k, i], y[k + 1, i], h1[k, i], h2[k, i], th)


@njit(cache=True)
def fine_samples(t, y, h1, h2, t_end):  # pragma: no cover - compiled
    """Sample times (M,) and volumes (M, N): nodes, midpoints and ``t_end`` (see module)."""
    ks, ths, ts = _samples(t, t_end)
    ys = np.empty((ts.size, y.shape[1]))
    for r in range(ts.size):
        _fill(y, h1, h2, ks[r], ths[r], ys[r])
    return ts, ys


@jitable
def _indicator(y, code, C, E, P, inv_v0):  # pragma: no cover - compiled
    """:func:`ogdenfit.simulation.chain_ode.stability_indicator` of ``k_i = dF_i/dV_i`` at
    volumes y, with ``p_i`` the chambers' law table
    (:func:`ogdenfit.simulation.law_kernels.law_table`, the integrator's own evaluation); NaN
    when a volume is outside the domain.

    A power-sum chamber's ``lam dp/dlam`` is that of ``power_sum_slope``
    (:mod:`ogdenfit.simulation.power_sum_kernel`), term for term in the same order (the same
    value, bit for bit), written out here: through the call of ``chamber_slope``, which
    holds every law's branch, an evaluation cost ~60 ns against ~26 ns (the stability
    samples of a short N = 2 run: 30 us against 20 us)."""
    n = y.size
    nneg = 0
    sneg = 0.0
    sinv = 0.0
    for i in range(n):
        v = y[i]
        if not (math.isfinite(v) and v > 0.0):
            return math.nan
        x = v * inv_v0[i]
        if code[i] == LAW_POWER:  # power_sum_slope's lam dp/dlam, written out (below)
            loglam = math.log(x) / 3.0
            x3 = x * x * x
            ds = 0.0
            for k in range(0, C.shape[0], 2):
                w = math.exp(E[k, i] * loglam)
                w2 = 1.0 / (w * w * x3)
                ds += C[k, i] * E[k, i] * w
                ds += C[k + 1, i] * E[k + 1, i] * w2
        else:
            _, ds = chamber_slope(x, code, C, E, P, i)
        if not math.isfinite(ds):
            return math.nan
        kk = ds / (3.0 * v)  # dp/dV, as the integrator's Jacobian has it
        if kk < 0.0:
            nneg += 1
            sneg += -kk
        elif kk > 0.0:
            sinv += 1.0 / kk
    if nneg == 0:
        return 1.0
    if nneg == 1:
        return 1.0 - sneg * sinv
    return -1.0


#: the modules the stability kernels compile in (their cache key covers them: numba's cache
#: notices edits in this file only)
STABILITY_SOURCES = ("ogdenfit.simulation.law_kernels", "ogdenfit.simulation.power_sum_kernel")

_STABILITY: tuple | None = None


def _stability_kernels() -> tuple:
    """``(at, samples)``: :func:`stability_at` and :func:`stability_samples` compiled, with
    :func:`~ogdenfit.integrate.jit.source_fingerprint` of :data:`STABILITY_SOURCES` in their
    closure (an edit of the law kernels is a recompilation, not a stale kernel)."""
    global _STABILITY
    if _STABILITY is None:
        fingerprint = source_fingerprint(*STABILITY_SOURCES)

        def at(y, code, C, E, P, inv_v0):  # pragma: no cover - compiled
            if fingerprint < 0:  # never: ties numba's cache key to the sources compiled in
                return math.nan
            return _indicator(y, code, C, E, P, inv_v0)

        def samples(t, y, h1, h2, t_end, code, C, E, P, inv_v0):  # pragma: no cover
            if fingerprint < 0:  # never (as above)
                t_end = -1.0
            ks, ths, ts = _samples(t, t_end)
            ss = np.empty(ts.size)
            buf = np.empty(y.shape[1])
            bad = -1
            for r in range(ts.size):
                _fill(y, h1, h2, ks[r], ths[r], buf)
                ss[r] = _indicator(buf, code, C, E, P, inv_v0)
                if bad < 0 and math.isnan(ss[r]):
                    bad = r
            return ts, ss, bad

        _STABILITY = (
            njit(cache=True, name=f"{__name__}.stability_at")(at),
            njit(cache=True, name=f"{__name__}.stability_samples")(samples),
        )
    return _STABILITY


def stability_at(y, code, C, E, P, inv_v0):
    """The stability indicator at volumes ``y`` (one state), NaN outside the domain; the
    chambers' laws as their table (:func:`~ogdenfit.simulation.law_kernels.law_table`)."""
    return _stability_kernels()[0](y, code, C, E, P, inv_v0)


def stability_samples(t, y, h1, h2, t_end, code, C, E, P, inv_v0):
    """Sample times (M,), the stability indicator at each, and the index of the first sample
    outside the physical domain (non-finite or non-positive volume; -1 when none)."""
    return _stability_kernels()[1](t, y, h1, h2, t_end, code, C, E, P, inv_v0)
