"""Compiled RODAS4 for chains whose laws are power sums of the stretch (numba, optional).

The same method as the numpy implementation in :mod:`ogdenfit._ode` +
:class:`ogdenfit.simulate._PieceProblem`: its coefficients, starting step and step-size
control (Gustafsson's predictive control) are that module's own, compiled here; the stages,
the domain guard, the unstable-mode step cap and the floor test are written as one loop that
numba compiles; the right-hand side ``p_i = sum_k C[k, i] lam_i**E[k, i]`` is the
:class:`ogdenfit._chain_ode.TensionKernel` power sum. It removes the per-step Python overhead,
which dominates on the short chains of the paper (a step costs microseconds instead of
~100 us). ``tests/test_simulate_integrator.py`` checks that both implementations give the
same trajectories.

Imported only when numba is installed (:data:`AVAILABLE`); without it the numpy path runs.
"""

from __future__ import annotations

import math

import numpy as np

try:  # pragma: no cover - exercised when numba is installed
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

    def njit(*args, **kwargs):  # type: ignore[no-redef]
        def wrap(f):
            return f

        return wrap if not args or not callable(args[0]) else args[0]


from ogdenfit import _ode
from ogdenfit._ode import _A, _C, _CT, _D, _GAMMA, _H1, _H2, ILL_CONDITIONED

# the step-size control and the starting step are the numpy integrator's own functions,
# compiled here (one definition for both kernels). numba's on-disk cache does not notice
# edits in another file: after changing them in _ode.py, touch this file (or delete
# __pycache__/*.nbi); tests/test_simulate_integrator.py compares the step counts of both
# kernels and fails on a stale cache. The same holds for constants imported from _ode
# (ILL_CONDITIONED): numba freezes globals at compile time.
_initial_step = njit(cache=True)(_ode.initial_step)
_reject_factor = njit(cache=True)(_ode.reject_factor)
_accept_factor = njit(cache=True)(_ode.accept_factor)

_AM = np.zeros((6, 6))
_CM = np.zeros((6, 6))
for _i, _row in enumerate(_A):
    _AM[_i, : len(_row)] = _row
for _i, _row in enumerate(_C):
    _CM[_i, : len(_row)] = _row
_CTV = np.array(_CT)
_DV = np.array(_D)
_H1V = np.array(_H1)
_H2V = np.array(_H2)

STATUS_DONE = 0
STATUS_STOPPED = 1
STATUS_UNDERFLOW = -1
STATUS_BUDGET = -2
STATUS_SINGULAR = -3  # no longer returned: a singular stage matrix rejects the step


@njit(cache=True)
def _pressure(y, C, E, inv_v0, p):  # pragma: no cover - compiled
    n = y.size
    ok = True
    for i in range(n):
        lam = np.cbrt(y[i] * inv_v0[i])
        s = 0.0
        for k in range(C.shape[0]):
            s += C[k, i] * lam ** E[k, i]
        p[i] = s
        if not math.isfinite(s):
            ok = False
    return ok


@njit(cache=True)
def _balance(p, G, q, out):  # pragma: no cover - compiled
    """``dV/dt`` from the pressures: tube ``i`` carries ``G_i (p_i - p_(i+1))``, pump ``q``."""
    n = p.size
    for i in range(n):
        out[i] = 0.0
    for i in range(n - 1):
        qi = (p[i] - p[i + 1]) * G[i]
        out[i] -= qi
        out[i + 1] += qi
    out[0] += q


@njit(cache=True)
def _rhs(y, q, C, E, inv_v0, G, p, out):  # pragma: no cover - compiled
    ok = _pressure(y, C, E, inv_v0, p)
    _balance(p, G, q, out)
    return ok


@njit(cache=True)
def _rhs_jac(y, q, C, E, inv_v0, G, gsum, p, out, lo, di, up, kk):  # pragma: no cover
    n = y.size
    ok = True
    for i in range(n):
        lam = np.cbrt(y[i] * inv_v0[i])
        s = 0.0
        ds = 0.0
        for k in range(C.shape[0]):
            pw = lam ** E[k, i]
            s += C[k, i] * pw
            ds += C[k, i] * E[k, i] * pw
        p[i] = s
        kk[i] = ds / (3.0 * y[i])  # dp/dlam * lam / (3 V), with ds = lam dp/dlam
        if not (math.isfinite(s) and math.isfinite(ds)):
            ok = False
    _balance(p, G, q, out)
    for i in range(n):
        di[i] = -kk[i] * gsum[i]
    for i in range(n - 1):
        lo[i] = G[i] * kk[i]
        up[i] = G[i] * kk[i + 1]
    return ok


@njit(cache=True)
def _step_cap(kk, gsum, unstable_step):  # pragma: no cover - compiled
    n = kk.size
    nneg = 0
    sneg = 0.0
    sinv = 0.0
    mu = 0.0
    for i in range(n):
        if kk[i] < 0:
            nneg += 1
            sneg += -kk[i]
            m = -2.0 * kk[i] * gsum[i]
            if m > mu:
                mu = m
        elif kk[i] > 0:
            sinv += 1.0 / kk[i]
        else:
            sinv = math.inf
    if nneg == 0:
        return math.inf
    unstable = nneg >= 2 or (1.0 - sneg * sinv) < 0.0
    if unstable and mu > 0.0:
        return unstable_step / mu
    return math.inf


@njit(cache=True)
def _gtsv(dl0, d0, du0, b, dl, d, du, x):  # pragma: no cover - compiled
    """LAPACK dgtsv (partial pivoting) for one right-hand side; returns False if singular."""
    n = d0.size
    for i in range(n):
        d[i] = d0[i]
        x[i] = b[i]
    for i in range(n - 1):
        dl[i] = dl0[i]
        du[i] = du0[i]
    for i in range(n - 1):
        if abs(d[i]) >= abs(dl[i]):
            if d[i] == 0.0:
                return False
            fact = dl[i] / d[i]
            d[i + 1] -= fact * du[i]
            x[i + 1] -= fact * x[i]
            dl[i] = 0.0
        else:
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if i < n - 2:
                dl[i] = du[i + 1]
                du[i + 1] = -fact * dl[i]
            else:
                dl[i] = 0.0
            du[i] = temp
            temp = x[i]
            x[i] = x[i + 1]
            x[i + 1] = temp - fact * x[i + 1]
    if d[n - 1] == 0.0:
        return False
    x[n - 1] /= d[n - 1]
    if n > 1:
        x[n - 2] = (x[n - 2] - du[n - 2] * x[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        x[i] = (x[i] - du[i] * x[i + 1] - dl[i] * x[i + 2]) / d[i]
    return True


@njit(cache=True)
def rodas4_piece(
    t0,
    t1,
    y0,
    rtol,
    atol,
    h0,
    max_step,
    max_steps,
    C,
    E,
    inv_v0,
    G,
    gsum,
    q0,
    slope,
    vmin,
    vmax,
    unstable_step,
    AM,
    CM,
    CT,
    DV,
    H1,
    H2,
    gamma,
):  # pragma: no cover - compiled
    """One protocol piece; returns (ts, ys, h1s, h2s, count, status, h_next, counters)."""
    n = y0.size
    cap = 64
    ts = np.empty(cap)
    ys = np.empty((cap, n))
    h1s = np.empty((cap, n))
    h2s = np.empty((cap, n))
    count = 0
    n_rej = 0
    n_dom = 0
    n_rhs = 0
    n_jac = 0
    y = y0.copy()
    t = t0
    span = t1 - t0
    p = np.empty(n)
    f0 = np.empty(n)
    lo = np.empty(max(n - 1, 0))
    di = np.empty(n)
    up = np.empty(max(n - 1, 0))
    kk = np.empty(n)
    dl = np.empty(max(n - 1, 0))
    dd = np.empty(n)
    du = np.empty(max(n - 1, 0))
    wl = np.empty(max(n - 1, 0))
    wd = np.empty(n)
    wu = np.empty(max(n - 1, 0))
    K = np.empty((6, n))
    yi = np.empty(n)
    fi = np.empty(n)
    b = np.empty(n)
    ynew = np.empty(n)
    yemb = np.empty(n)
    f_n = np.empty(n)
    lo_n = np.empty(max(n - 1, 0))
    di_n = np.empty(n)
    up_n = np.empty(max(n - 1, 0))
    kk_n = np.empty(n)
    q_t = q0
    _rhs_jac(y, q_t, C, E, inv_v0, G, gsum, p, f0, lo, di, up, kk)
    n_rhs += 1
    n_jac += 1
    hcap = _step_cap(kk, gsum, unstable_step)
    h = h0 if h0 > 0 else _initial_step(f0, y, atol, rtol, span)
    h = min(h, max_step, span)
    prev_reject = False
    h_acc = 0.0
    err_acc = 1.0
    tries = 0
    status = STATUS_DONE
    while t < t1:
        if tries >= max_steps:
            status = STATUS_BUDGET
            break
        h = min(h, max_step, hcap)
        last = False
        if t + 1.01 * h >= t1:
            h = t1 - t
            last = True
        if h <= 1e-13 * max(abs(t), span):
            status = STATUS_UNDERFLOW
            break
        tries += 1
        inv_hg = 1.0 / (h * gamma)
        dmax = 0.0
        for i in range(n):
            dd[i] = inv_hg - di[i]
            dmax = max(dmax, abs(di[i]))
        for i in range(n - 1):
            dl[i] = -lo[i]
            du[i] = -up[i]
        ok = True
        # numerically singular stage matrix (see _ode.ILL_CONDITIONED): rejected below
        singular = inv_hg < ILL_CONDITIONED * dmax
        for s in range(6):
            if singular:
                break
            if s == 0:
                for i in range(n):
                    b[i] = f0[i]
            else:
                if s < 5:
                    for i in range(n):
                        acc = y[i]
                        for j in range(s):
                            acc += AM[s, j] * K[j, i]
                        yi[i] = acc
                else:
                    for i in range(n):
                        yi[i] = yemb[i]
                for i in range(n):
                    if not (yi[i] > 0.0 and yi[i] < vmax[i]):
                        ok = False
                if not ok:
                    break
                fine = _rhs(yi, q0 + slope * (t + CT[s] * h - t0), C, E, inv_v0, G, p, fi)
                n_rhs += 1
                if not fine:
                    ok = False
                    break
                for i in range(n):
                    acc = fi[i]
                    for j in range(s):
                        acc += (CM[s, j] / h) * K[j, i]
                    b[i] = acc
                if s == 4:
                    for i in range(n):
                        yemb[i] = yi[i]
            if slope != 0.0 and DV[s] != 0.0:
                b[0] += h * DV[s] * slope
            if n == 1:
                if dd[0] == 0.0:
                    singular = True
                    break
                K[s, 0] = b[0] / dd[0]
            else:
                if not _gtsv(dl, dd, du, b, wl, wd, wu, fi):
                    singular = True
                    break
                for i in range(n):
                    K[s, i] = fi[i]
            if s == 4:
                for i in range(n):
                    yemb[i] += K[4, i]
        if singular:  # a rejected step, not an error: the matrix tends to I / (h gamma)
            n_rej += 1
            h *= 0.25
            prev_reject = True
            continue
        if ok:
            for i in range(n):
                ynew[i] = yemb[i] + K[5, i]
                if not (math.isfinite(ynew[i]) and ynew[i] > 0.0 and ynew[i] < vmax[i]):
                    ok = False
        if not ok:
            n_rej += 1
            n_dom += 1
            h *= 0.25
            prev_reject = True
            continue
        err = 0.0
        for i in range(n):
            sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
            err += (K[5, i] / sc) ** 2
        err = math.sqrt(err / n)
        if not math.isfinite(err):
            n_rej += 1
            n_dom += 1
            h *= 0.25
            prev_reject = True
            continue
        if err > 1.0:
            n_rej += 1
            h *= _reject_factor(err, prev_reject)
            prev_reject = True
            continue
        t_new = t1 if last else t + h
        fine = _rhs_jac(
            ynew, q0 + slope * (t_new - t0), C, E, inv_v0, G, gsum, p, f_n, lo_n, di_n, up_n, kk_n
        )
        n_rhs += 1
        n_jac += 1
        if not fine:
            n_rej += 1
            n_dom += 1
            h *= 0.25
            prev_reject = True
            continue
        if count == cap:
            cap2 = 2 * cap
            ts2 = np.empty(cap2)
            ys2 = np.empty((cap2, n))
            h12 = np.empty((cap2, n))
            h22 = np.empty((cap2, n))
            ts2[:cap] = ts
            ys2[:cap] = ys
            h12[:cap] = h1s
            h22[:cap] = h2s
            ts, ys, h1s, h2s, cap = ts2, ys2, h12, h22, cap2
        ts[count] = t_new
        for i in range(n):
            ys[count, i] = ynew[i]
            a1 = 0.0
            a2 = 0.0
            for j in range(5):
                a1 += H1[j] * K[j, i]
                a2 += H2[j] * K[j, i]
            h1s[count, i] = a1
            h2s[count, i] = a2
        count += 1
        t = t_new
        for i in range(n):
            y[i] = ynew[i]
            f0[i] = f_n[i]
            di[i] = di_n[i]
            kk[i] = kk_n[i]
        for i in range(n - 1):
            lo[i] = lo_n[i]
            up[i] = up_n[i]
        hcap = _step_cap(kk, gsum, unstable_step)
        fac = _accept_factor(err, h, h_acc, err_acc, prev_reject)
        prev_reject = False
        h_acc = h
        err_acc = max(1e-2, err)
        h = h * fac
        stop = False
        for i in range(n):
            if y[i] < vmin[i]:
                stop = True
        if stop:
            status = STATUS_STOPPED
            break
    counters = np.array([n_rej, n_dom, n_rhs, n_jac, tries])
    return (
        ts[:count].copy(),
        ys[:count].copy(),
        h1s[:count].copy(),
        h2s[:count].copy(),
        status,
        h,
        t,
        y,
        counters,
    )


def run_piece(
    t0, t1, y0, rtol, atol, h0, max_step, max_steps, kern, q0, slope, vmin, vmax, unstable_step
):
    """Call the compiled kernel with the module's RODAS4 coefficient tables."""
    return rodas4_piece(
        float(t0),
        float(t1),
        np.ascontiguousarray(y0, dtype=float),
        float(rtol),
        np.ascontiguousarray(atol, dtype=float),
        float(h0),
        float(max_step),
        int(max_steps),
        kern[0],
        kern[1],
        kern[2],
        kern[3],
        kern[4],
        float(q0),
        float(slope),
        np.ascontiguousarray(vmin, dtype=float),
        np.ascontiguousarray(vmax, dtype=float),
        float(unstable_step),
        _AM,
        _CM,
        _CTV,
        _DV,
        _H1V,
        _H2V,
        _GAMMA,
    )
