"""RODAS4: order of the solution and of the dense output, guards, compiled vs numpy kernel."""

import math
import warnings

import numpy as np
import pytest
from scipy.linalg import expm

import ogdenfit as of
from ogdenfit._ode import IntegrationError, OutOfDomain, StepLog, dense_eval, rodas4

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
    rodas4(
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
        res = rodas4(Linear(), 0.0, 3.0, y0, rtol=rtol, atol=np.full(3, rtol * 1e-3), log=log)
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
        rodas4(Wall(), 0.0, 2.0, np.array([1.0]), rtol=1e-6, atol=np.array([1e-9]), log=log)
    err = info.value
    assert err.t < 0.8 + 1e-9 and err.y[0] > 0.2  # never an accepted state past the wall
    assert all(y[0] > 0.2 for y in log.y)
    assert "step size" in err.solver_message
    assert log.n_domain_rejected > 0


def paper_chain(n):
    law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    ch = of.Chamber(law, r0=0.01, d0=3e-4)
    return of.Chain([ch] * n, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))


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
    from ogdenfit import _ode_jit

    real = _ode_jit.run_piece

    def tiny_budget(*args):  # the 8th argument is the step budget
        return real(*args[:7], 20, *args[8:])

    monkeypatch.setattr(_ode_jit, "run_piece", tiny_budget)
    chain = paper_chain(2)
    with pytest.raises(IntegrationError, match=r"rodas4 failed at t = .* s .*stretches") as info:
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
    law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    ch = of.Chamber(law, r0=0.01, d0=3e-4)
    v0 = float(ch.volume(1.0))
    tube = of.Tube(length=0.4, radius=1.5e-3 * 1e-8**-0.25)
    q = 1e-9
    steps = [(q, 3 * v0 * (1.15**3 - 1) / q), (0.0, 1e13)]
    chain = of.Chain([ch] * 3, tubes=tube, fluid=of.Fluid(1.2, 1260.0))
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
