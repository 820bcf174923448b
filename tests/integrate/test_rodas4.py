"""RODAS4: order of the solution and of the dense output, guards, compiled vs numpy kernel."""

import math
import warnings

import numpy as np
import pytest
from scipy.linalg import expm

import ogdenfit as of
from ogdenfit.integrate.dense_output import dense_eval
from ogdenfit.integrate.ivp import StepLog, rodas4_solve
from ogdenfit.integrate.rodas4 import IntegrationError, OutOfDomain
from testkit.paper import GLYCEROL, PAPER_LAW
from testkit.paper import TUBE as PAPER_TUBE

A = np.diag([-1.0, -20.0, -0.5]) + np.diag([0.3, 2.0], 1) + np.diag([1.0, -0.7], -1)


class Linear:
    """y' = A y with tridiagonal A: exact solution expm(A t) y0."""

    def rhs(self, t, y):
        return A @ y

    def rhs_jac(self, t, y):
        return A @ y, np.diag(A, -1).copy(), np.diag(A).copy(), np.diag(A, 1).copy(), math.inf

    def dfdt(self, t):
        return None


class Ramp:
    """y' = -y + t (non-autonomous): y = t - 1 + 2 exp(-t) for y0 = 1."""

    def rhs(self, t, y):
        return -y + t

    def rhs_jac(self, t, y):
        return -y + t, np.zeros(0), np.array([-1.0]), np.zeros(0), math.inf

    def dfdt(self, t):
        return np.array([1.0])


def fixed_steps(problem, y0, t1, n):
    log = StepLog(t=[0.0], y=[np.array(y0, float)])
    big = np.full(len(y0), 1e30)
    rodas4_solve(
        problem,
        0.0,
        t1,
        np.array(y0, float),
        rtol=1e30,
        atol=big,
        log=log,
        h0=t1 / n,
        max_step=t1 / n,
    )
    return log


def test_global_order_four_on_a_stiff_linear_system():
    y0 = np.array([1.0, 0.5, -0.2])
    exact = expm(A * 3.0) @ y0
    errs = [np.max(np.abs(fixed_steps(Linear(), y0, 3.0, n).y[-1] - exact)) for n in (20, 40, 80)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7), orders


def test_non_autonomous_term_keeps_order_four():
    errs = []
    for n in (10, 20, 40):
        y = fixed_steps(Ramp(), [1.0], 2.0, n).y[-1][0]
        errs.append(abs(y - (2.0 - 1.0 + 2.0 * math.exp(-2.0))))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7), orders


def test_dense_output_is_third_order():
    # local error of the continuous extension at theta = 0.3, 0.7 shrinks like h^4
    errs = []
    for h in (0.2, 0.1, 0.05):
        log = fixed_steps(Ramp(), [1.0], h, 1)
        e = 0.0
        for th in (0.3, 0.7):
            t = th * h
            y = dense_eval(log.y[0], log.y[1], log.h1[0], log.h2[0], th)[0]
            e = max(e, abs(y - (t - 1.0 + 2.0 * math.exp(-t))))
        errs.append(e)
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.5), orders


def test_adaptive_error_follows_the_tolerance():
    y0 = np.array([1.0, 0.5, -0.2])
    exact = expm(A * 3.0) @ y0
    errs = []
    for rtol in (1e-4, 1e-7):
        log = StepLog(t=[0.0], y=[y0])
        res = rodas4_solve(Linear(), 0.0, 3.0, y0, rtol=rtol, atol=np.full(3, rtol * 1e-3), log=log)
        errs.append(np.max(np.abs(res.y_end - exact)))
    assert errs[0] < 1e-3 and errs[1] < 1e-6 and errs[1] < errs[0] / 30


class Wall:
    """y' = -1 (reaches 0 at t = 1); the domain is y > 0.2: stage values below are refused."""

    def rhs(self, t, y):
        if y[0] <= 0.2:
            raise OutOfDomain("below the wall")
        return np.array([-1.0])

    def rhs_jac(self, t, y):
        return self.rhs(t, y), np.zeros(0), np.array([0.0]), np.zeros(0), math.inf

    def dfdt(self, t):
        return None


def test_domain_guard_rejects_and_then_reports_failure():
    log = StepLog(t=[0.0], y=[np.array([1.0])])
    with pytest.raises(IntegrationError) as info:
        rodas4_solve(Wall(), 0.0, 2.0, np.array([1.0]), rtol=1e-6, atol=np.array([1e-9]), log=log)
    err = info.value
    assert err.t < 0.8 + 1e-9 and err.y[0] > 0.2  # never an accepted state past the wall
    assert all(y[0] > 0.2 for y in log.y)
    assert "step size" in err.solver_message
    assert log.n_domain_rejected > 0


def test_a_start_outside_the_domain_is_an_integration_error():
    log = StepLog(t=[0.0], y=[np.array([0.1])])
    with pytest.raises(IntegrationError, match="initial state") as info:
        rodas4_solve(Wall(), 0.0, 1.0, np.array([0.1]), rtol=1e-6, atol=np.array([1e-9]), log=log)
    assert info.value.solver_message == "initial state outside the domain"
    assert info.value.t == 0.0 and info.value.y[0] == 0.1 and len(log.t) == 1


def paper_chain(n):
    law = PAPER_LAW
    ch = of.Chamber(law, r0=0.01, d0=3e-4)
    return of.Chain([ch] * n, tubes=PAPER_TUBE, fluid=GLYCEROL)


def test_compiled_and_numpy_kernels_agree():
    pytest.importorskip("numba")
    chain = paper_chain(3)
    proto = of.Protocol.inflate_hold_deflate(chain, rate=3e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = of.simulate(chain, proto, jit=True)
        b = of.simulate(chain, proto, jit=False)
    assert a.solver.method == "rodas4 (numba)" and b.solver.method == "rodas4 (numpy)"
    assert a.solver.n_steps == b.solver.n_steps
    # same arithmetic in a different order: round-off (1e-16) is amplified by the unstable
    # modes of the snaps (e^(~15)), so agreement is ~1e-9, far below rtol = 2e-5 here
    np.testing.assert_allclose(a._dense.y, b._dense.y, rtol=1e-7)
    assert a.states() == b.states()
    np.testing.assert_allclose(a.transitions().time, b.transitions().time, rtol=1e-9)


def test_environment_variable_turns_the_compiled_kernel_off(monkeypatch):
    pytest.importorskip("numba")
    chain = paper_chain(2)
    proto = of.Protocol.steps([(3e-9, 1e4)])
    monkeypatch.setenv("OGDENFIT_JIT", "0")
    off = of.simulate(chain, proto)
    assert off.solver.method == "rodas4 (numpy)"
    assert of.simulate(chain, proto, jit=True).solver.method == "rodas4 (numba)"
    monkeypatch.delenv("OGDENFIT_JIT")
    on = of.simulate(chain, proto)
    assert on.solver.method == "rodas4 (numba)"
    assert on.solver.n_steps == off.solver.n_steps
    # same steps; round-off of the two kernels differs and the snap amplifies it (see above)
    np.testing.assert_allclose(on._dense.y, off._dense.y, rtol=1e-7)


def test_compiled_kernel_failure_raises_with_time_state_and_message(monkeypatch):
    pytest.importorskip("numba")
    from ogdenfit.simulation import chain_kernel

    real = chain_kernel.run_compiled_piece

    def tiny_budget(*args, **kwargs):  # the 8th argument is the step budget
        return real(*args[:7], 20, *args[8:], **kwargs)

    monkeypatch.setattr(chain_kernel, "run_compiled_piece", tiny_budget)
    chain = paper_chain(2)
    with pytest.raises(
        IntegrationError, match=r"rodas4 failed at t = .* (s|min|h) .*stretches"
    ) as info:
        of.simulate(chain, of.Protocol.inflate_hold_deflate(chain, rate=1e-9), jit=True)
    err = info.value
    assert err.solver_message == "step budget exhausted"
    assert 0 < err.t < 1e5 and err.y.shape == (2,) and np.all(err.y > chain.volume0 * 0.999)


@pytest.mark.parametrize("jit", [False, True])
def test_huge_steps_on_a_conserved_volume_reject_instead_of_failing(jit):
    # R = 1e-8 x the paper's tube, then a hold of 1e13 s: h grows to ~1e9 s where
    # I / (h gamma) - J is (numerically) the singular -J (zero eigenvalue of the conserved
    # total volume); such steps are rejected and retried smaller instead of raising
    if jit:
        pytest.importorskip("numba")
    law = PAPER_LAW
    ch = of.Chamber(law, r0=0.01, d0=3e-4)
    v0 = float(ch.volume(1.0))
    tube = of.Tube(length=0.4, radius=1.5e-3 * 1e-8**-0.25)
    q = 1e-9
    steps = [(q, 3 * v0 * (1.15**3 - 1) / q), (0.0, 1e13)]
    chain = of.Chain([ch] * 3, tubes=tube, fluid=GLYCEROL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tr = of.simulate(chain, of.Protocol.steps(steps), jit=jit)
    assert tr.stopped is None and tr.t_end == pytest.approx(steps[0][1] + 1e13, rel=1e-12)
    f = tr.frame
    v = f[["volume_1", "volume_2", "volume_3"]].to_numpy()
    p = f[["pressure_1", "pressure_2", "pressure_3"]].to_numpy()
    pumped = q * np.minimum(f.time.to_numpy(), steps[0][1])
    assert np.max(np.abs(v.sum(axis=1) - 3 * v0 - pumped)) < 1e-10 * v.sum(axis=1).max()
    assert tr.volume_error < 1e-10
    # equal pressures at the end, on the common small-branch stretch 1.15
    p_a = ch.limit_points().p_a
    assert np.ptp(p[-1]) < 1e-8 * p_a
    np.testing.assert_allclose(f[["stretch_1", "stretch_2", "stretch_3"]].iloc[-1], 1.15, rtol=1e-9)


def _mixed_chain():
    """Ogden-3, neo-Hookean and Mooney-Rivlin chambers (zero-padded, c01 pair listed reversed)."""
    fluid = GLYCEROL
    laws = [
        PAPER_LAW,
        of.NeoHookean(3e5),
        of.MooneyRivlin(2e5, 3e4),
    ]
    chambers = [of.Chamber(law, r0=0.01, d0=3e-4) for law in laws]
    return of.Chain(chambers, tubes=PAPER_TUBE, fluid=fluid)


def test_compiled_power_sum_is_the_power_sum_to_round_off():
    # the kernel evaluates lam**e as exp(e log lam) and an Ogden pair's second power as
    # 1 / (w**2 lam**9); against numpy's lam**e term by term, relative to sum |terms|,
    # compiled and as plain Python (the same source)
    pytest.importorskip("numba")
    from ogdenfit.integrate.jit import activate

    njit = activate().njit  # numba, with ogdenfit's jitable functions registered

    from ogdenfit.simulation import power_sum_kernel as psk
    from ogdenfit.simulation.driver import _ode_for

    compiled_sum = njit(lambda x, c, e, i: psk.power_sum(x, c, e, i))
    compiled_slope = njit(lambda x, c, e, i: psk.power_sum_slope(x, c, e, i))
    kern = _ode_for(_mixed_chain()).kernel
    C, E = kern._C1, kern._E1
    generic = (np.vstack([C, np.ones((1, 3))]), np.vstack([E, np.full((1, 3), 0.37)]))
    lam = np.geomspace(0.5, 20.0, 301)
    for c0, e0 in [(C, E), generic]:
        c, e = psk.pair_form(c0, e0)
        # the Ogden and neo-Hookean terms pair up as they are, the extra term gets a partner
        assert c.shape[0] == (c0.shape[0] if c0 is C else 2 * c0.shape[0])
        for i in range(3):
            terms = c0[:, i, None] * lam ** e0[:, i, None]
            dterms = e0[:, i, None] * terms
            scale = np.abs(terms).sum(axis=0)
            dscale = np.abs(dterms).sum(axis=0)
            for p_sum, p_slope in [
                (compiled_sum, compiled_slope),
                (psk.power_sum, psk.power_sum_slope),
            ]:
                got = np.array([p_sum(x, c, e, i) for x in lam**3])
                both = np.array([p_slope(x, c, e, i) for x in lam**3])
                assert np.max(np.abs(got - terms.sum(axis=0)) / scale) < 1e-14
                assert np.max(np.abs(both[:, 0] - terms.sum(axis=0)) / scale) < 1e-14
                assert np.max(np.abs(both[:, 1] - dterms.sum(axis=0)) / dscale) < 1e-14


def test_compiled_factor_and_solve_match_lapack_dgtsv():
    # one factorisation, several right-hand sides, rows with and without pivoting; the
    # compiled functions and the same source as plain Python
    pytest.importorskip("numba")
    from ogdenfit.integrate.jit import activate

    njit = activate().njit  # numba, with ogdenfit's jitable functions registered
    from scipy.linalg.lapack import dgtsv

    from ogdenfit.integrate import tridiagonal as tri

    compiled = (
        njit(lambda dl, d, du, fact, piv: tri.lu_factor(dl, d, du, fact, piv)),
        njit(lambda dl, d, du, fact, piv, x: tri.lu_solve(dl, d, du, fact, piv, x)),
    )
    rng = np.random.default_rng(7)
    for factor, solve in (compiled, (tri.lu_factor, tri.lu_solve)):
        for n in (1, 2, 3, 8, 40):
            dl0, du0 = rng.normal(size=n - 1), rng.normal(size=n - 1)
            d0 = rng.normal(size=n) * rng.choice([0.1, 3.0], size=n)  # |dl| > |d| in some rows
            wl, wd, wu, fact = dl0.copy(), d0.copy(), du0.copy(), np.empty(n - 1)
            piv = np.zeros(n - 1, dtype=bool)
            assert factor(wl, wd, wu, fact, piv)
            assert n < 8 or piv.any() and not piv.all()
            for _ in range(3):
                b = rng.normal(size=n)
                x = b.copy()
                solve(wl, wd, wu, fact, piv, x)
                ref = b / d0 if n == 1 else dgtsv(dl0, d0, du0, b)[3]
                np.testing.assert_allclose(x, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        # a singular matrix is reported
        assert not factor(np.zeros(1), np.zeros(2), np.zeros(1), np.empty(1), piv[:1])


def test_compiled_and_numpy_kernels_agree_on_a_mixed_chain():
    # Ogden-3, neo-Hookean and Mooney-Rivlin chambers: the zero-padded and swapped pairs
    pytest.importorskip("numba")
    chain = _mixed_chain()
    proto = of.Protocol.steps([(1e-8, 3e5), (0.0, 1e4)])  # the neo-Hookean chamber snaps
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = of.simulate(chain, proto, jit=True)
        b = of.simulate(chain, proto, jit=False)
    assert a.solver.method == "rodas4 (numba)" and b.solver.method == "rodas4 (numpy)"
    assert a.solver.n_steps == b.solver.n_steps
    assert a.states() == b.states() == ["000", "010"]
    np.testing.assert_allclose(a._dense.y, b._dense.y, rtol=1e-9)


def test_partial_sum_stage_solve_conserves_the_sum_at_any_step():
    # J with zero column sums (a chain of tubes): the stage solve in the partial sums gives
    # the solution of (I / (h gamma) - J) k = b, and sum(k) = h gamma sum(b) to round-off
    # even at h |J| = 1e12, where the shift 1 / (h gamma) is lost against J in the volumes
    from scipy.linalg.lapack import dgtsv

    from ogdenfit.integrate.rodas4_tableau import GAMMA
    from ogdenfit.integrate.tridiagonal import (
        factor_stage_matrix,
        solve_stage,
        stage_workspace,
        zero_column_sums,
    )

    rng = np.random.default_rng(3)
    n = 6
    g = rng.uniform(0.5, 2.0, n - 1)  # tube conductances
    k = rng.uniform(0.5, 2.0, n) * 1e8  # chamber stiffnesses
    lo, up = g * k[:-1], g * k[1:]
    di = np.zeros(n)
    di[:-1] -= lo
    di[1:] -= up
    assert zero_column_sums(lo, di, up)
    assert not zero_column_sums(lo, di * (1 + 1e-9), up)
    b = rng.normal(size=n)
    for h in (1e-9, 1e-3, 1e4):
        inv_hg = 1.0 / (h * GAMMA)
        dense = np.diag(inv_hg - di) - np.diag(up, 1) - np.diag(lo, -1)
        lu = stage_workspace(n)
        assert factor_stage_matrix(lo, di, up, inv_hg, True, lu)  # in the partial sums
        ks = np.empty((1, n))
        solve_stage(lu, True, b.copy(), ks, 0)
        ks = ks[0]
        kv = dgtsv(-lo, inv_hg - di, -up, b)[3]
        ref = np.linalg.solve(dense, b) if h * 1e8 < 1e6 else None
        if ref is not None:
            np.testing.assert_allclose(ks, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
        target = h * GAMMA * b.sum()
        assert abs(ks.sum() - target) <= 1e-13 * np.abs(ks).max()
        if h == 1e4:  # the volumes' own solve has lost the conservation to eps h |J|
            assert abs(kv.sum() - target) > 1e3 * abs(ks.sum() - target)
