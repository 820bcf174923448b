"""RODAS5 (Rodas5P): its tableau's order conditions, L-stability and stiff accuracy, the
convergence order of the method, its dense output, and the paper's chain against RODAS4."""

import itertools
import math

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.integrate import rodas4_tableau as T4
from ogdenfit.integrate import rodas5_tableau as T5
from ogdenfit.integrate.dense_output import RosenbrockDense
from ogdenfit.integrate.ivp import StepLog, rodas4_solve, rodas5_solve
from ogdenfit.integrate.rodas4 import rodas4_steps
from ogdenfit.integrate.rodas5 import rodas5_steps, rodas5_steps_numpy
from testkit.paper import paper_chain


# ------------------------------------------------------------------ the tableau
def _trees(order):
    """Rooted trees with ``order`` vertices, each a sorted tuple of its subtrees."""
    if order == 1:
        return [()]

    def parts(n, largest):
        if n == 0:
            yield []
            return
        for k in range(min(n, largest), 0, -1):
            for rest in parts(n - k, k):
                yield [k, *rest]

    out = set()
    for p in parts(order - 1, order - 1):
        for children in itertools.product(*[_trees(k) for k in p]):
            out.add(tuple(sorted(children)))
    return sorted(out)


def _density(t):
    size = lambda u: 1 + sum(size(c) for c in u)  # noqa: E731
    return size(t) * math.prod(_density(c) for c in t)


def _size(t):
    return 1 + sum(_size(c) for c in t)


def _method(tab, n):
    """alpha, Gamma (lower triangular, gamma on the diagonal) and the solution weights ``m``
    of the transformed stages, from the tableau's A, C (Hairer & Wanner IV.7:
    C = diag(1/gamma) - Gamma^-1, A = alpha Gamma^-1, m = b Gamma^-1)."""
    A = np.zeros((n, n))
    C = np.zeros((n, n))
    for i, row in enumerate(tab.A_ROWS):
        A[i, : len(row)] = row
    for i, row in enumerate(tab.C_ROWS):
        C[i, : len(row)] = row
    if n == 6:  # RODAS4's sixth stage is at y5 + k5 (not in its A_ROWS)
        A[5, :5] = A[4, :5]
        A[5, 4] = 1.0
    gamma = np.linalg.inv(np.eye(n) / tab.GAMMA - C)
    m = np.zeros(n)  # the solution: the last stage's value plus its increment
    m[: n - 1] = A[n - 1, : n - 1]
    m[n - 1] = 1.0
    return A, C, gamma, A @ gamma, m


def _phi(t, alpha, beta):
    """Elementary weights of tree ``t``: a vertex with one child couples through the full
    beta = alpha + Gamma (the Jacobian terms), one with several through alpha."""
    if not t:
        return np.ones(alpha.shape[0])
    if len(t) == 1:
        return beta @ _phi(t[0], alpha, beta)
    return np.prod([alpha @ _phi(c, alpha, beta) for c in t], axis=0)


def _residuals(b, alpha, beta, orders, theta=1.0):
    return [
        b @ _phi(t, alpha, beta) - theta ** _size(t) / _density(t)
        for order in orders
        for t in _trees(order)
    ]


A5, C5, G5, ALPHA5, M5 = _method(T5, 8)
BETA5 = ALPHA5 + G5


def test_order_conditions_hold_to_rounding():
    assert [len(_trees(k)) for k in range(1, 6)] == [1, 1, 2, 4, 9]
    b = M5 @ G5
    embedded = (M5 - np.eye(8)[7]) @ G5  # the stage-8 value, y6 + k6 + k7
    assert np.max(np.abs(_residuals(b, ALPHA5, BETA5, range(1, 6)))) < 1e-13  # order 5
    assert np.max(np.abs(_residuals(embedded, ALPHA5, BETA5, range(1, 5)))) < 1e-13  # 4
    # ... and no more: order 6 and (embedded) 5 fail by O(1e-3)
    assert np.max(np.abs(_residuals(b, ALPHA5, BETA5, [6]))) > 1e-4
    assert np.max(np.abs(_residuals(embedded, ALPHA5, BETA5, [5]))) > 1e-4
    # stage times and the weights of df/dt are the row sums of alpha and Gamma
    np.testing.assert_allclose(ALPHA5.sum(axis=1), T5.CT, atol=1e-13)
    np.testing.assert_allclose(G5.sum(axis=1), T5.D, atol=1e-13)
    # the same construction recovers RODAS4's known orders (a check of the check)
    A4, _, G4, alpha4, m4 = _method(T4, 6)
    assert np.max(np.abs(_residuals(m4 @ G4, alpha4, alpha4 + G4, range(1, 5)))) < 1e-12
    assert np.max(np.abs(_residuals(m4 @ G4, alpha4, alpha4 + G4, [5]))) > 1e-4


def test_stiffly_accurate_solution_and_embedded_solution():
    b = M5 @ G5
    # the solution's weights are the last row of beta, the embedded one's the row before
    np.testing.assert_allclose(b, BETA5[7], atol=1e-12)
    np.testing.assert_allclose((M5 - np.eye(8)[7]) @ G5, BETA5[6], atol=1e-12)
    assert T5.CT[5:].tolist() == [1.0, 1.0, 1.0]
    # so on y' = lam (y - cos t) - sin t with lam -> -inf one step lands on cos(t1)
    lam = -1e12

    class Stiff:
        def rhs(self, t, y):
            return lam * (y - np.cos(t)) - np.sin(t)

        def rhs_jac(self, t, y):
            return self.rhs(t, y), np.zeros(0), np.array([lam]), np.zeros(0), math.inf

        def dfdt(self, t):
            return np.array([lam * np.sin(t) - np.cos(t)])

    log = _fixed(rodas5_solve, Stiff(), 0.5, 1, y0=2.0)  # far off the limit manifold
    assert abs(log.y[-1][0] - math.cos(0.5)) < 1e-10


def _stability(z, n=8, tab=T5):
    """R(z) and the embedded method's, for y' = lam y, z = h lam."""
    A, C, _, _, m = _method(tab, n)
    u = np.linalg.solve((1.0 / tab.GAMMA - z) * np.eye(n) - z * A - C, z * np.ones(n))
    return 1.0 + m @ u, 1.0 + (m - np.eye(n)[n - 1]) @ u


def test_l_stable():
    for z in (-1e4, -1e8, -1e12):
        assert abs(_stability(z)[0]) < 20.0 / abs(z)  # R(z) -> 0 like 1/z
    ys = np.logspace(-3, 6, 400)
    assert max(abs(_stability(1j * y)[0]) for y in ys) <= 1.0 + 1e-12  # A-stable on iR
    rng = np.random.default_rng(5)
    zs = -rng.exponential(10.0, 300) + 1j * rng.normal(0.0, 30.0, 300)
    assert max(abs(_stability(z)[0]) for z in zs) <= 1.0 + 1e-12  # and inside C-
    # accurate near 0: R(z) - exp(z) = O(z^6)
    assert abs(_stability(0.01)[0] - math.exp(0.01)) < 1e-13


# ------------------------------------------------------------------ the method
class Linear:
    """y' = lam (y - cos t) - sin t: y = cos t from y(0) = 1 (Prothero-Robinson type)."""

    def __init__(self, lam):
        self.lam = lam

    def rhs(self, t, y):
        return self.lam * (y - np.cos(t)) - np.sin(t)

    def rhs_jac(self, t, y):
        return self.rhs(t, y), np.zeros(0), np.array([self.lam]), np.zeros(0), math.inf

    def dfdt(self, t):
        return np.array([self.lam * np.sin(t) - np.cos(t)])


def _fixed(solve, problem, t1, n, y0=1.0):
    log = StepLog(t=[0.0], y=[np.array([y0])])
    solve(
        problem,
        0.0,
        t1,
        np.array([y0]),
        rtol=1e30,
        atol=np.array([1e30]),
        log=log,
        h0=t1 / n,
        max_step=t1 / n,
    )
    return log


def _errors(solve, lam, ns=(8, 16, 32, 64)):
    end, mid = [], []
    for n in ns:
        log = _fixed(solve, Linear(lam), 1.0, n)
        assert len(log.t) == n + 1
        end.append(abs(log.y[-1][0] - math.cos(1.0)))
        tm, ym = RosenbrockDense.from_log(log).midpoints()
        mid.append(np.max(np.abs(ym[:, 0] - np.cos(tm))))
    order = lambda e: np.log2(np.array(e[:-1]) / np.array(e[1:]))  # noqa: E731
    return np.array(end), order(end), order(mid)


def test_convergence_order_five_and_dense_output_order_three():
    err, order, dense_order = _errors(rodas5_solve, -1.0)
    assert np.all(order > 4.8) and np.all(order < 5.4)
    assert err[-1] < 1e-13
    # the dense output is of order 3 (its error O(h^4)), as RODAS4's
    assert np.all(dense_order > 3.8) and np.all(dense_order < 4.3)
    err4, order4, _ = _errors(rodas4_solve, -1.0)
    assert np.all(order4 < 4.2) and np.all(err < err4 / 30)


def test_stiff_prothero_robinson_keeps_order_three_where_rodas4_stalls():
    # h |lam| from 1250 down to 156: the stiff regime, where RODAS4's error stalls near 4e-8
    err, order, _ = _errors(rodas5_solve, -1e4)
    err4, order4, _ = _errors(rodas4_solve, -1e4)
    assert np.all(order > 2.8)
    assert np.all(order4 < 1.2)
    assert err[-1] < 2e-12 and np.all(err < err4 / 50)


def test_quartic_and_folded_cubic_dense_output_conditions():
    for theta in (0.2, 0.5, 0.9):
        quartic = theta * M5 + theta * (1 - theta) * (
            T5.HQ[0] + theta * T5.HQ[1] + theta**2 * T5.HQ[2]
        )
        cubic = theta * M5 + theta * (1 - theta) * (T5.H1 + theta * T5.H2)
        assert np.max(np.abs(_residuals(quartic @ G5, ALPHA5, BETA5, range(1, 5), theta))) < 1e-13
        assert np.max(np.abs(_residuals(cubic @ G5, ALPHA5, BETA5, range(1, 4), theta))) < 1e-13


def test_the_method_is_rodas4s_code_with_its_names_rebound():
    assert rodas5_steps.__code__ is rodas4_steps.__code__
    assert rodas5_steps_numpy.__code__ is rodas4_steps.__code__
    assert rodas5_steps.__globals__["NSTAGES"] == 8
    assert rodas4_steps.__globals__["NSTAGES"] == 6
    # the error estimate counts 10x on a growing mode for RODAS5 only (RODAS4 unchanged)
    assert rodas5_steps.__globals__["GROWTH_ERROR_FACTOR"] == 10.0
    assert rodas4_steps.__globals__["GROWTH_ERROR_FACTOR"] == 1.0


# ------------------------------------------------------------------ the paper's chain
@pytest.fixture(scope="module")
def paper_runs():
    chain = paper_chain(2)
    proto = of.Protocol.inflate_hold_deflate(chain, rate=1e-9)
    return {
        m: of.simulate(chain, proto, method=m, rtol=1e-9, n_grid=2) for m in ("rodas4", "rodas5")
    }


def test_paper_chain_same_sequence_and_switching_times_fewer_steps(paper_runs):
    r4, r5 = paper_runs["rodas4"], paper_runs["rodas5"]
    assert r5.solver.method.startswith("rodas5")
    assert r4.states() == r5.states()
    t4 = r4.transitions()
    t5 = r5.transitions()
    assert len(t4) == len(t5) >= 3
    assert list(t4["to"]) == list(t5["to"]) and list(t4["chamber"]) == list(t5["chamber"])
    # switching times agree to 1e-7 of the protocol's length (13e6 s)
    assert np.max(np.abs(t4["time"].to_numpy() - t5["time"].to_numpy())) < 1e-7 * r4.t_end
    # the volumes agree to the accuracy of the two runs (measured: ~3e-7 relative)
    grid = np.linspace(0.0, r4.t_end, 2001)
    v4, v5 = r4.volumes_at(grid), r5.volumes_at(grid)
    assert np.max(np.abs(v4 - v5) / v4) < 3e-6
    # far fewer steps at rtol 1e-9 (measured 8397 against 2726)
    assert r5.solver.n_steps * 3 < r4.solver.n_steps
    # RODAS4 does not see the near-limit flag (its growth factor is 1): its steps are those
    # measured before the flag existed
    assert r4.solver.n_steps == 8397 and r4.solver.n_rejected == 14


def test_compiled_and_numpy_rodas5_take_the_same_steps():
    pytest.importorskip("numba")
    chain = paper_chain(2)
    proto = of.Protocol.steps([(1e-8, 2e4), (0.0, 2e3), (-1e-8, 1e4)])
    on = of.simulate(chain, proto, method="rodas5", rtol=1e-8, jit=True, n_grid=2)
    off = of.simulate(chain, proto, method="rodas5", rtol=1e-8, jit=False, n_grid=2)
    assert on.solver.method == "rodas5 (numba)" and off.solver.method == "rodas5 (numpy)"
    assert on.solver.n_steps == off.solver.n_steps
    assert on.states() == off.states()
    # the same steps, up to round-off: the two kernels' round-off differs (the compiled
    # chain's pressures are their own code) and the step-size control passes it on (node
    # times differ by ~3e-7 relative from the first step, so nodes are not compared). On a
    # common grid the two solutions differ far less than either differs from the exact one
    # (a reference at rtol 1e-12); measured 1.1e-12 apart against an error of 9.4e-8
    ref = of.simulate(chain, proto, method="rodas5", rtol=1e-12, n_grid=2)
    grid = np.linspace(0.0, on.t_end, 4001)
    v_on, v_off, v_ref = on.volumes_at(grid), off.volumes_at(grid), ref.volumes_at(grid)
    apart = np.max(np.abs(v_on - v_off) / v_ref)
    error = min(np.max(np.abs(v_on - v_ref) / v_ref), np.max(np.abs(v_off - v_ref) / v_ref))
    assert apart < error / 100


def test_a_chamber_near_its_limit_point_flags_a_cap_that_limits_no_step():
    # (V / p) dp/dV in (0, NEAR_LIMIT): the chain kernel reports NEAR_LIMIT_CAP (finite, so
    # that RODAS5 counts its error estimate x10, too large to limit a step); both forms agree
    from ogdenfit.simulation import chain_kernel as ck
    from ogdenfit.simulation.chain_ode import ChainODE

    chain = paper_chain(2)
    ode = ChainODE(chain)
    lam_a = chain.chambers[0].limit_points().lam_a
    code, c, e, pars = ode.kernel.compiled_table
    n = ode.n

    def caps(lam1):
        y = ode.volume0 * np.array([lam1, 1.2]) ** 3
        args = (code, c, e, pars, ode._inv_v0, ode.conductances, ode._gsum, 1e-9, 0.0, 0.0,
                np.zeros(n), ode.volume_max, 1.0, np.empty(n), np.empty(n))  # fmt: skip
        jac = [np.empty(n), np.empty(n - 1), np.empty(n), np.empty(n - 1)]
        _, compiled = ck._rhs_jac(args, 0.0, 0.0, y, jac[0], jac[1], jac[2], jac[3])
        args = (ode, 1e-9, 0.0, 0.0, np.zeros(n), ode.volume_max, False, 1.0)
        _, numpy_form = ck._np_rhs_jac(args, 0.0, 0.0, y, jac[0], jac[1], jac[2], jac[3])
        return compiled, numpy_form

    for lam1 in (0.999 * lam_a, 0.99 * lam_a):  # just below the pressure maximum
        assert caps(lam1) == (ck.NEAR_LIMIT_CAP, ck.NEAR_LIMIT_CAP)
    for lam1 in (1.05, 0.5 * (1.0 + lam_a)):  # far below it: a stable chain, no cap
        assert caps(lam1) == (math.inf, math.inf)
    assert ck.NEAR_LIMIT_CAP > 1e290  # no step of any protocol comes near it
