"""The chain ODE: analytic tridiagonal Jacobian against finite differences, layouts, invariants."""

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation.chain_ode import ChainODE, growth_rate_bound, stability_indicator
from testkit.paper import GLYCEROL, PAPER_LAW
from testkit.paper import TUBE as PAPER_TUBE

LAW = PAPER_LAW
TUBE = PAPER_TUBE
GLY = GLYCEROL


def mixed_chain():
    """Power-sum laws (fast kernel) and laws evaluated through Chamber (Gent, Yeoh)."""
    return of.Chain(
        [
            of.Chamber(LAW, r0=0.01, d0=3e-4),
            of.Chamber(LAW, r0=0.012, d0=3.5e-4, c=0.3),
            of.Chamber(of.Gent(mu=4e5, jm=90.0), r0=0.01, d0=3e-4),
            of.Chamber(of.Yeoh(c10=2e5, c20=-1e3, c30=50.0), r0=0.009, d0=3e-4),
            of.Chamber(of.MooneyRivlin(c10=2e5, c01=1e4), r0=0.01, d0=2e-4),
        ],
        tubes=[of.Tube(0.4, 1.5e-3), of.Tube(0.3, 1e-3), of.Tube(0.5, 2e-3), TUBE],
        fluid=GLY,
    )


def test_pressures_match_the_chambers():
    chain = mixed_chain()
    ode = ChainODE(chain)
    assert not ode.kernel.all_power and ode.kernel.power_idx.tolist() == [0, 1, 4]
    lam = np.array([1.3, 2.5, 1.8, 1.2, 3.0])
    v = chain.volume(lam)
    ref = np.array([ch.pressure(x) for ch, x in zip(chain.chambers, lam, strict=True)])
    np.testing.assert_allclose(ode.pressures(v), ref, rtol=1e-12)
    lam2 = np.vstack([lam, lam * 1.1])
    np.testing.assert_allclose(
        ode.pressures(chain.volume(lam2))[1], ode.pressures(v * 1.331), rtol=1e-12
    )


def test_rhs_is_the_paper_balance():
    chain = mixed_chain()
    ode = ChainODE(chain)
    v = chain.volume(np.array([1.3, 2.5, 1.8, 1.2, 3.0]))
    p = [ch.pressure(x) for ch, x in zip(chain.chambers, ode.stretch(v), strict=True)]
    r = chain.resistances
    q = [1e-8] + [(p[i] - p[i + 1]) / r[i] for i in range(4)] + [0.0]
    expected = [q[i] - q[i + 1] for i in range(5)]
    np.testing.assert_allclose(ode.rhs(0.0, v, 1e-8), expected, rtol=1e-12, atol=1e-22)
    # dV/dt sums to the inflow
    assert np.sum(ode.rhs(0.0, v, 1e-8)) == pytest.approx(1e-8, rel=1e-9)


@pytest.mark.parametrize("lam", [[1.3, 2.5, 1.8, 1.2, 3.0], [1.05, 1.4, 4.0, 2.2, 1.1]])
def test_analytic_jacobian_matches_central_differences(lam):
    chain = mixed_chain()
    ode = ChainODE(chain)
    v = chain.volume(np.array(lam))
    jac = ode.jacobian(v)
    fd = np.zeros_like(jac)
    for j in range(v.size):
        e = np.zeros_like(v)
        e[j] = 1e-6 * v[j]
        fd[:, j] = (ode.rhs(0.0, v + e, 1e-8) - ode.rhs(0.0, v - e, 1e-8)) / (2 * e[j])
    scale = np.max(np.abs(jac))
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-7 * scale)
    # tridiagonal, and every column sums to zero (the pump does not depend on the state)
    assert np.all(np.triu(jac, 2) == 0) and np.all(np.tril(jac, -2) == 0)
    np.testing.assert_allclose(jac.sum(axis=0), 0.0, atol=1e-12 * scale)


def test_banded_and_sparse_layouts_agree_with_dense():
    from scipy.linalg import solve_banded

    chain = mixed_chain()
    ode = ChainODE(chain)
    v = chain.volume(np.array([1.3, 2.5, 1.8, 1.2, 3.0]))
    jac = ode.jacobian(v)
    ab = ode.jacobian_banded(v)
    for i in range(5):
        for j in range(max(0, i - 1), min(5, i + 2)):
            assert ab[1 + i - j, j] == jac[i, j]
    np.testing.assert_array_equal(ode.jacobian_sparse(v).toarray(), jac)
    # the layout solve_banded expects
    m = np.eye(5) * 1.0 - 10.0 * jac
    b = np.arange(1.0, 6.0)
    abm = -10.0 * ab
    abm[1] += 1.0
    np.testing.assert_allclose(solve_banded((1, 1), abm, b), np.linalg.solve(m, b), rtol=1e-10)


def test_stability_indicator_matches_jacobian_eigenvalues():
    # the sign of the indicator is the sign of -max(Re eig) off the zero mode, for random k
    rng = np.random.default_rng(7)
    g = np.array([1.0, 0.5, 2.0, 0.7])
    gsum = np.zeros(5)
    gsum[:-1] += g
    gsum[1:] += g
    for _ in range(300):
        k = np.abs(rng.normal(size=5)) * 10 ** rng.uniform(-1, 1, size=5)
        k[rng.random(5) < 0.3] *= -1.0  # 0, 1 or more chambers on a falling branch
        lap = np.diag(gsum) - np.diag(g, 1) - np.diag(g, -1)
        eig = np.linalg.eigvals(-lap @ np.diag(k))
        eig = eig[np.argsort(np.abs(eig))][1:]  # drop the conserved-volume mode
        growing = np.max(eig.real) > 1e-9 * np.max(np.abs(eig))
        s = float(stability_indicator(k))
        if abs(s) > 1e-9:
            assert (s < 0) == growing
        assert growth_rate_bound(k, gsum) >= np.max(eig.real) - 1e-9 * np.max(np.abs(eig))


def test_single_chamber_has_no_tubes():
    ch = of.Chamber(LAW, r0=0.01, d0=3e-4)
    ode = ChainODE(of.Chain([ch]))
    v = np.array([ch.volume(1.2)])
    assert ode.rhs(0.0, v, 3e-9).tolist() == [3e-9]
    assert ode.jacobian(v).tolist() == [[0.0]]


class _PowerLaw:
    """A law-like object from outside the package: T = 2 mu (lam^-1 - lam^-7), with the power
    terms it declares (right, or off by ``error`` in the second coefficient)."""

    def __init__(self, mu, error=0.0):
        self.mu, self.error = mu, error

    def tension(self, lam, order=0):
        lam = np.asarray(lam, dtype=float)
        return 2 * self.mu * [lam**-1 - lam**-7, -(lam**-2) + 7 * lam**-8][order]

    def max_stretch(self, mode="equibiaxial"):
        return np.inf

    def tension_power_terms(self):
        return (2 * self.mu, -2 * self.mu * (1 + self.error)), (-1.0, -7.0)


def test_power_terms_come_from_the_laws():
    chain = mixed_chain()
    kern = ChainODE(chain).kernel
    for j, i in enumerate(kern.power_idx):
        ch = chain.chambers[i]
        coef, exps = ch.law.tension_power_terms()
        k = len(coef)
        np.testing.assert_array_equal(kern._C1[:k, j], np.asarray(coef) * ch.scale)
        np.testing.assert_array_equal(kern._E1[:k, j], exps)
        assert np.all(kern._C1[k:, j] == 0.0)


def test_declared_power_terms_are_used_when_they_match_the_tension(caplog):
    right = of.Chamber(_PowerLaw(4e5), r0=0.01, d0=3e-4)
    wrong = of.Chamber(_PowerLaw(4e5, error=1e-6), r0=0.01, d0=3e-4)
    chain = of.Chain([right, wrong], tubes=[TUBE], fluid=GLY)
    with caplog.at_level("WARNING", logger="ogdenfit.simulation.chain_ode"):
        ode = ChainODE(chain)
    assert ode.kernel.power_idx.tolist() == [0] and not ode.kernel.all_power
    assert "do not match its tension" in caplog.text
    lam = np.array([1.4, 2.2])
    want = np.array([ch.pressure(x) for ch, x in zip(chain.chambers, lam, strict=True)])
    np.testing.assert_allclose(ode.pressures(chain.volume(lam)), want, rtol=1e-13)
