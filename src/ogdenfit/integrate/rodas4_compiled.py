"""Compiled RODAS4 for chains whose laws are power sums of the stretch (numba, optional).

The same method as the numpy implementation in :mod:`ogdenfit.integrate.rodas4` +
:class:`ogdenfit.simulation.driver._PieceProblem`: its coefficients, starting step and step-size
control (Gustafsson's predictive control) are that module's own, compiled here; the stages,
the domain guard, the unstable-mode step cap and the floor test are written as one loop that
numba compiles; the right-hand side ``p_i = sum_k C[k, i] lam_i**E[k, i]`` is the
:class:`ogdenfit.simulation.chain_ode.TensionKernel` power sum. It removes the per-step Python
overhead, which dominates on the short chains of the paper (a step costs microseconds instead of
~100 us). ``tests/test_simulate_integrator.py`` checks that both implementations give the
same trajectories.

Per-step cost (the arithmetic is the numpy path's up to round-off): the powers are
``exp(e * log(lam))`` with one logarithm per chamber and one exponential per Ogden pair of
terms, the pair's second power by division (:func:`pair_form`; a cube root and six ``pow``
calls per chamber before, which took ~80 % of a step); the stage matrix
``I / (h gamma) - J`` is factorised once per step and the six stages reuse the factors
(dgtsv's elimination split into factor and solve: the same numbers); a stage's value,
domain test and pressures are one loop over the chambers, its tube balance and right-hand
side another; the accepted state's buffers are swapped, not copied.

Imported only when numba is installed (:data:`AVAILABLE`); without it the numpy path runs.
"""

from __future__ import annotations

import math

import numpy as np

from ogdenfit.integrate import rodas4 as _ode
from ogdenfit.integrate.jit import AVAILABLE, njit  # noqa: F401 - AVAILABLE re-read by callers
from ogdenfit.integrate.rodas4 import _A, _C, _CT, _D, _GAMMA, _H1, _H2, ILL_CONDITIONED

# the step-size control and the starting step are the numpy integrator's own functions,
# compiled here (one definition for both kernels). numba's on-disk cache does not notice
# edits in another file: after changing them in _ode.py, touch this file (or delete
# __pycache__/*.nbi); tests/test_simulate_integrator.py compares the step counts of both
# kernels and fails on a stale cache. The same holds for constants imported from _ode
# (ILL_CONDITIONED; STEP_FLOOR* inside step_too_small): numba freezes globals at compile time.
_initial_step = njit(cache=True)(_ode.initial_step)
_reject_factor = njit(cache=True)(_ode.reject_factor)
_accept_factor = njit(cache=True)(_ode.accept_factor)
_advance_time = njit(cache=True)(_ode.advance_time)
_step_too_small = njit(cache=True)(_ode.step_too_small)
_cap_reference = njit(cache=True)(_ode.cap_reference)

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


#: relative tolerance on ``E[2j + 1] = -2 E[2j] - 9`` for the pairs of :func:`pair_form`
PAIR_RTOL = 1e-14


def pair_form(C, E):
    """The power sum ``sum_k C[k, i] lam**E[k, i]`` as pairs of terms ``(2j, 2j + 1)`` with
    ``E[2j + 1] = -2 E[2j] - 9``, the form :func:`_power_sum` evaluates.

    A power-sum law's tension comes in such pairs (``_chain_ode._power_sum``): Ogden's
    ``alpha`` gives ``lam**(alpha - 3)`` and ``lam**(-2 alpha - 3)`` (Mooney-Rivlin and
    neo-Hookean are Ogden pairs with alpha = +-2), and the second power is the first's
    ``1 / (w**2 lam**9)`` with ``lam**9 = (V / V0)**3``, which saves an exponential per pair.
    ``C``, ``E`` are returned as they are when their terms pair up: the exponents to
    ``PAIR_RTOL`` relative (a few units in the last place of the exponents as stored; the
    second power is then ``lam**E[2j + 1]`` to a relative ``PAIR_RTOL |log lam|``, round-off),
    or both coefficients zero (the padding of a chain whose laws have fewer terms); a pair
    listed partner first is swapped. Otherwise every term gets a partner of coefficient zero
    (twice the terms, the same sum).
    """
    C = np.ascontiguousarray(C, dtype=float)
    E = np.ascontiguousarray(E, dtype=float)
    nk = C.shape[0]
    if nk % 2 == 0:
        a, b = E[0::2], E[1::2]
        ca, cb = C[0::2], C[1::2]
        forward = np.abs(b - (-2.0 * a - 9.0)) <= PAIR_RTOL * (np.abs(b) + 9.0)
        forward |= (ca == 0.0) & (cb == 0.0)
        backward = np.abs(a - (-2.0 * b - 9.0)) <= PAIR_RTOL * (np.abs(a) + 9.0)
        if bool(np.all(forward | backward)):
            if not np.any(~forward):
                return C, E
            swap = ~forward  # a pair listed partner first (Mooney-Rivlin's c01 terms)
            C2, E2 = C.copy(), E.copy()
            C2[0::2] = np.where(swap, cb, ca)
            C2[1::2] = np.where(swap, ca, cb)
            E2[0::2] = np.where(swap, b, a)
            E2[1::2] = np.where(swap, a, b)
            return C2, E2
    C2 = np.zeros((2 * nk, C.shape[1]))
    E2 = np.empty((2 * nk, C.shape[1]))
    C2[0::2] = C
    E2[0::2] = E
    E2[1::2] = -2.0 * E - 9.0
    return C2, E2


@njit(cache=True)
def _power_sum(x, C, E, i):  # pragma: no cover - compiled
    """``p_i = sum_k C[k, i] lam**E[k, i]`` at ``x = lam**3 = V / V0`` (``x > 0``).

    ``C``, ``E`` in :func:`pair_form`. Per pair, ``w = exp(E[2j] log(lam))`` and its partner
    ``1 / (w**2 x**3)``: one logarithm per chamber and one exponential per pair, instead of
    a cube root and a ``pow`` per term. Both powers equal the numpy path's ``lam**e`` to
    round-off (a relative error of a few ``|e log lam|`` units in the last place, as a cube
    root followed by ``pow``).
    """
    loglam = math.log(x) / 3.0
    x3 = x * x * x
    s = 0.0
    for k in range(0, C.shape[0], 2):
        w = math.exp(E[k, i] * loglam)
        s += C[k, i] * w
        s += C[k + 1, i] / (w * w * x3)
    return s


@njit(cache=True)
def _power_sum_slope(x, C, E, i):  # pragma: no cover - compiled
    """``(p_i, lam dp_i/dlam)`` at ``x = V / V0``, evaluated as :func:`_power_sum`."""
    loglam = math.log(x) / 3.0
    x3 = x * x * x
    s = 0.0
    ds = 0.0
    for k in range(0, C.shape[0], 2):
        w = math.exp(E[k, i] * loglam)
        w2 = 1.0 / (w * w * x3)
        s += C[k, i] * w
        ds += C[k, i] * E[k, i] * w
        s += C[k + 1, i] * w2
        ds += C[k + 1, i] * E[k + 1, i] * w2
    return s, ds


@njit(cache=True)
def _rhs_jac(y, q, C, E, inv_v0, G, gsum, p, out, lo, di, up, kk):  # pragma: no cover
    """``f = dV/dt`` and the tridiagonal Jacobian at ``y`` (``y > 0``); False if not finite.

    Tube ``i`` carries ``G_i (p_i - p_(i+1))`` and the pump ``q``; ``kk_i = dp_i/dV_i``.
    """
    n = y.size
    ok = True
    for i in range(n):
        s, ds = _power_sum_slope(y[i] * inv_v0[i], C, E, i)
        p[i] = s
        kk[i] = ds / (3.0 * y[i])  # dp/dlam * lam / (3 V), with ds = lam dp/dlam
        if not (math.isfinite(s) and math.isfinite(ds)):
            ok = False
    q_in = q
    for i in range(n):
        q_out = (p[i] - p[i + 1]) * G[i] if i < n - 1 else 0.0
        out[i] = q_in - q_out
        q_in = q_out
        di[i] = -kk[i] * gsum[i]
        if i < n - 1:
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
def _scaled_norm(f, y, atol, rtol):  # pragma: no cover - compiled
    """``||f / (atol + rtol |y|)||``, RMS (as ``_ode._norm`` on the numpy path)."""
    acc = 0.0
    for i in range(f.size):
        v = f[i] / (atol[i] + rtol * abs(y[i]))
        acc += v * v
    return math.sqrt(acc / f.size)


@njit(cache=True)
def _sum_form(inv_hg, lo, up, dl, dd, du):  # pragma: no cover - compiled
    """The stage matrix ``I / (h gamma) - J`` in the partial sums of the volumes.

    The chain's Jacobian has zero column sums (a tube moves volume between neighbours), so
    the stages are solved for ``T k`` (``T`` the partial-sum matrix) with the right-hand side
    ``T b``: the same increments, and the total volume conserved to round-off at any step
    size (see :func:`ogdenfit.integrate.rodas4.sum_form`, which builds the same matrix for the numpy
    path, and why the volumes themselves lose it on long stiff steps).
    """
    n = dd.size
    for i in range(n - 1):
        dd[i] = inv_hg + (lo[i] + up[i])
        du[i] = -up[i]
        dl[i] = -lo[i + 1] if i < n - 2 else 0.0
    dd[n - 1] = inv_hg


@njit(cache=True)
def _gttrf(dl0, d0, du0, dl, d, du, fact, piv):  # pragma: no cover - compiled
    """LU factors of a tridiagonal matrix, eliminated exactly as LAPACK dgtsv does.

    Partial pivoting; ``d``, ``du`` and ``dl`` (the second super-diagonal fill-in of a
    pivoted row) receive U, ``fact`` the multipliers and ``piv`` the row swaps, for
    :func:`_gttrs`. Returns False if the matrix is singular. One factorisation serves the
    six stages of a step (their matrix ``I / (h gamma) - J`` is the same): the solves give
    the same numbers as six dgtsv calls.
    """
    n = d0.size
    for i in range(n):
        d[i] = d0[i]
    for i in range(n - 1):
        dl[i] = dl0[i]
        du[i] = du0[i]
    for i in range(n - 1):
        if abs(d[i]) >= abs(dl[i]):
            if d[i] == 0.0:
                return False
            f = dl[i] / d[i]
            d[i + 1] -= f * du[i]
            dl[i] = 0.0
            piv[i] = False
        else:
            f = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - f * temp
            if i < n - 2:
                dl[i] = du[i + 1]
                du[i + 1] = -f * dl[i]
            else:
                dl[i] = 0.0
            du[i] = temp
            piv[i] = True
        fact[i] = f
    return d[n - 1] != 0.0


@njit(cache=True)
def _gttrs(dl, d, du, fact, piv, b, x):  # pragma: no cover - compiled
    """Solve with the factors of :func:`_gttrf` (dgtsv's forward and back substitution)."""
    n = d.size
    for i in range(n):
        x[i] = b[i]
    for i in range(n - 1):
        if piv[i]:
            temp = x[i]
            x[i] = x[i + 1]
            x[i + 1] = temp - fact[i] * x[i + 1]
        else:
            x[i + 1] -= fact[i] * x[i]
    x[n - 1] /= d[n - 1]
    if n > 1:
        x[n - 2] = (x[n - 2] - du[n - 2] * x[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        x[i] = (x[i] - du[i] * x[i + 1] - dl[i] * x[i + 2]) / d[i]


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
    """One protocol piece; returns (ts, ys, h1s, h2s, status, h_next, t, y, counters)."""
    n = y0.size
    m = max(n - 1, 0)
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
    t = t0  # the time is t + t_lo (see _ode.advance_time); t is the time stamp
    t_lo = 0.0
    stamp = t0  # the last recorded time stamp (the caller's node at t0 before any)
    merged = False  # accepted steps since that node that did not advance the stamp
    span = t1 - t0
    p = np.empty(n)
    f0 = np.empty(n)
    lo = np.empty(m)
    di = np.empty(n)
    up = np.empty(m)
    kk = np.empty(n)
    dl = np.empty(m)
    dd = np.empty(n)
    du = np.empty(m)
    wl = np.empty(m)
    wd = np.empty(n)
    wu = np.empty(m)
    fact = np.empty(m)
    piv = np.zeros(m, dtype=np.bool_)
    K = np.empty((6, n))
    b = np.empty(n)
    ynew = np.empty(n)
    yemb = np.empty(n)
    f_n = np.empty(n)
    lo_n = np.empty(m)
    di_n = np.empty(n)
    up_n = np.empty(m)
    kk_n = np.empty(n)
    aco = np.empty(6)
    bw = np.empty(n)
    xw = np.empty(n)
    cco = np.empty(6)
    _rhs_jac(y, q0, C, E, inv_v0, G, gsum, p, f0, lo, di, up, kk)
    n_rhs += 1
    n_jac += 1
    hcap = _step_cap(kk, gsum, unstable_step)
    cap_ref = math.inf  # the step cap that last set a step below the floor (_ode.STEP_FLOOR)
    f_scaled = _scaled_norm(f0, y, atol, rtol)  # for the floor test
    h = h0 if h0 > 0 else _initial_step(f0, y, atol, rtol, span)
    h = min(h, max_step, span)
    prev_reject = False
    h_acc = 0.0
    err_acc = 1.0
    tries = 0
    status = STATUS_DONE
    while (t1 - t) - t_lo > 0.0:  # t + t_lo < t1 (t may round to t1 before the end)
        if tries >= max_steps:
            status = STATUS_BUDGET
            break
        h = min(h, max_step, hcap)
        last = False
        if 1.01 * h >= (t1 - t) - t_lo:
            h = (t1 - t) - t_lo
            last = True
        # steps below the ulp of t are fine when they move the state or follow the cap (_ode)
        cap_ref = _cap_reference(h, hcap, t, span, cap_ref)
        if _step_too_small(h, t, span, prev_reject, cap_ref, f_scaled):
            status = STATUS_UNDERFLOW
            break
        tries += 1
        tau = (t - t0) + t_lo  # time since the start of the piece
        inv_hg = 1.0 / (h * gamma)
        dmax = 0.0
        for i in range(n):
            dmax = max(dmax, abs(di[i]))
        # the stage matrix in the partial sums of the volumes (see _sum_form)
        _sum_form(inv_hg, lo, up, dl, dd, du)
        # numerically singular stage matrix (see _ode.ILL_CONDITIONED), or singular: a
        # rejected step, not an error (the matrix tends to I / (h gamma) as h shrinks)
        singular = inv_hg < ILL_CONDITIONED * dmax
        if not singular:
            singular = not _gttrf(dl, dd, du, wl, wd, wu, fact, piv)
        if singular:
            n_rej += 1
            h *= 0.25
            prev_reject = True
            continue
        ok = True
        for s in range(6):
            if s == 0:
                for i in range(n):
                    b[i] = f0[i]
            else:
                for j in range(s):
                    aco[j] = AM[s, j]
                    cco[j] = CM[s, j] / h
                # stage value, its domain and its pressures, chamber by chamber
                fine = True
                for i in range(n):
                    if s < 5:
                        v = y[i]
                        for j in range(s):
                            v += aco[j] * K[j, i]
                        if s == 4:
                            yemb[i] = v
                    else:
                        v = yemb[i]
                    if not (v > 0.0 and v < vmax[i]):
                        ok = False
                        break
                    pi = _power_sum(v * inv_v0[i], C, E, i)
                    p[i] = pi
                    if not math.isfinite(pi):
                        fine = False
                if not ok:
                    break
                n_rhs += 1
                if not fine:
                    ok = False
                    break
                # tube balance f(t + c_s h, y_s) and the stage's right-hand side
                q_in = q0 + slope * (tau + CT[s] * h)
                for i in range(n):
                    q_out = (p[i] - p[i + 1]) * G[i] if i < n - 1 else 0.0
                    acc = q_in - q_out
                    q_in = q_out
                    for j in range(s):
                        acc += cco[j] * K[j, i]
                    b[i] = acc
            if slope != 0.0 and DV[s] != 0.0:
                b[0] += h * DV[s] * slope
            acc = 0.0
            for i in range(n):
                acc += b[i]
                bw[i] = acc
            _gttrs(wl, wd, wu, fact, piv, bw, xw)
            K[s, 0] = xw[0]
            for i in range(1, n):
                K[s, i] = xw[i] - xw[i - 1]
            if s == 4:
                for i in range(n):
                    yemb[i] += K[4, i]
        err = 0.0
        if ok:
            for i in range(n):
                yn = yemb[i] + K[5, i]
                ynew[i] = yn
                if not (math.isfinite(yn) and yn > 0.0 and yn < vmax[i]):
                    ok = False
                sc = atol[i] + rtol * max(abs(y[i]), abs(yn))
                err += (K[5, i] / sc) ** 2
        if not ok:
            n_rej += 1
            n_dom += 1
            h *= 0.25
            prev_reject = True
            continue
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
        if last:
            t_new, lo_new = t1, 0.0
        else:
            t_new, lo_new = _advance_time(t, t_lo, h)
        q_new = q0 + slope * ((t_new - t0) + lo_new)
        fine = _rhs_jac(ynew, q_new, C, E, inv_v0, G, gsum, p, f_n, lo_n, di_n, up_n, kk_n)
        n_rhs += 1
        n_jac += 1
        if not fine:
            n_rej += 1
            n_dom += 1
            h *= 0.25
            prev_reject = True
            continue
        if t_new > stamp and count == cap:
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
        if t_new > stamp:
            # a new node; after merged steps its dense output is the chord (see _ode)
            ts[count] = t_new
            for i in range(n):
                ys[count, i] = ynew[i]
                a1 = 0.0
                a2 = 0.0
                if not merged:
                    for j in range(5):
                        a1 += H1[j] * K[j, i]
                        a2 += H2[j] * K[j, i]
                h1s[count, i] = a1
                h2s[count, i] = a2
            count += 1
            stamp = t_new
            merged = False
        else:
            merged = True  # the step ended within the ulp of the last node's stamp
        t = t_new
        t_lo = lo_new
        # the new state and its f, J become the current ones (buffers swapped, not copied)
        y, ynew = ynew, y
        f0, f_n = f_n, f0
        di, di_n = di_n, di
        kk, kk_n = kk_n, kk
        lo, lo_n = lo_n, lo
        up, up_n = up_n, up
        hcap = _step_cap(kk, gsum, unstable_step)
        f_scaled = _scaled_norm(f0, y, atol, rtol)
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
            if merged:
                # the stopping state must be a node: it replaces the last node of this call
                # (the chord from the one before), or one ulp later when there is none
                if count == 0:
                    ts[0] = np.nextafter(stamp, np.inf)
                    count = 1
                for i in range(n):
                    ys[count - 1, i] = y[i]
                    h1s[count - 1, i] = 0.0
                    h2s[count - 1, i] = 0.0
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
    t0,
    t1,
    y0,
    rtol,
    atol,
    h0,
    max_step,
    max_steps,
    kern,
    q0,
    slope,
    vmin,
    vmax,
    unstable_step,
    paired=False,
):
    """Call the compiled kernel with the module's RODAS4 coefficient tables.

    ``kern = (C, E, inv_v0, G, gsum)``: the power sum ``p_i = sum_k C[k, i] lam_i**E[k, i]``
    (put in :func:`pair_form` here, unless ``paired``: already in that form, e.g. once for
    all the pieces of a protocol), ``1 / V0``, the tube conductances and their sums per chamber.
    """
    C, E = (kern[0], kern[1]) if paired else pair_form(kern[0], kern[1])
    return rodas4_piece(
        float(t0),
        float(t1),
        np.ascontiguousarray(y0, dtype=float),
        float(rtol),
        np.ascontiguousarray(atol, dtype=float),
        float(h0),
        float(max_step),
        int(max_steps),
        C,
        E,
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
