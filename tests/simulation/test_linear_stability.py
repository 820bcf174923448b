"""Linear stability of a closed chain: the closed forms against the Jacobian's eigenvalues.

The reference is independent of the module under test: the eigenvalues of the dense volume
Jacobian that the simulator integrates (``ChainODE.jacobian``, numpy's general ``eigvals``),
with the zero mode of the conserved volume removed as the eigenvalue nearest zero.
"""

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation.chain_ode import ChainODE
from ogdenfit.simulation.linear_stability import (
    closed_form_stable,
    exchange_eigenvalues,
    leading_conditions,
    stable_from_stiffness,
    stiffness,
)
from testkit.paper import GLYCEROL, PAPER_LAW, TUBE

LAWS = {
    "ogden": PAPER_LAW,
    "mooney_rivlin": of.MooneyRivlin(c10=2e5, c01=1e4),
    "gent": of.Gent(mu=4e5, jm=90.0),
}


def chain_of(law, n, rng, *, unequal_tubes, unequal_chambers=True):
    """``n`` chambers of one law (c and r0 varied when unequal) and equal or random tubes."""
    if unequal_chambers:
        cs = rng.uniform(0.0, 0.4, n)
        r0s = rng.uniform(0.009, 0.011, n)
    else:
        cs, r0s = np.zeros(n), np.full(n, 0.01)
    chambers = [of.Chamber(law, r0=r, d0=3e-4, c=c) for r, c in zip(r0s, cs, strict=True)]
    if unequal_tubes:
        tubes = [of.Tube(rng.uniform(0.1, 1.0), rng.uniform(0.7e-3, 2.5e-3)) for _ in range(n - 1)]
    else:
        tubes = TUBE
    return of.Chain(chambers, tubes=tubes, fluid=GLYCEROL)


def random_stretches(chain, rng, m):
    """States with each chamber on its small, falling or big branch about equally often."""
    lam = np.empty((m, chain.n))
    for i, lp in enumerate(chain.limit_points):
        a, b = lp.lam_a, lp.lam_b
        pick = rng.integers(0, 3, m)
        lo = np.choose(pick, [1.0, a, b])
        hi = np.choose(pick, [a, b, 1.3 * b])
        lam[:, i] = lo + (hi - lo) * rng.random(m)
    return lam


def eig_reference(chain, lam):
    """Eigenvalues of the simulator's dense Jacobian without the zero mode, shape (M, N-1)."""
    ode = ChainODE(chain)
    vols = chain.volume(lam)
    jac = np.stack([ode.jacobian(v) for v in vols])
    ev = np.linalg.eigvals(jac)
    order = np.argsort(np.abs(ev), axis=1)
    ev = np.take_along_axis(ev, order, axis=1)[:, 1:]
    return ev


@pytest.mark.parametrize("law_name", sorted(LAWS))
@pytest.mark.parametrize("unequal_tubes", [False, True])
def test_closed_forms_agree_with_eigenvalues(law_name, unequal_tubes):
    rng = np.random.default_rng([sorted(LAWS).index(law_name), int(unequal_tubes), 13])
    law = LAWS[law_name]
    seen = {"stable1": 0, "unstable1": 0}
    total = 0
    for n in range(2, 7):
        chain = chain_of(law, n, rng, unequal_tubes=unequal_tubes)
        lam = random_stretches(chain, rng, 400)
        k = stiffness(chain, lam)
        ev = eig_reference(chain, lam)
        # the Jacobian's non-zero eigenvalues are real (similar to a symmetric matrix)
        scale = np.max(np.abs(ev), axis=1)
        assert np.all(np.abs(ev.imag) <= 1e-8 * scale[:, None])
        top = np.max(ev.real, axis=1)
        clear = np.abs(top) > 1e-7 * scale  # leave out states at the boundary itself
        by_eig = top < 0
        counted = stable_from_stiffness(k)
        nested = closed_form_stable(k)
        assert np.array_equal(counted[clear], by_eig[clear])
        assert np.array_equal(nested[clear], by_eig[clear])
        # the module's own (symmetric tridiagonal) eigenvalues are the reference's
        mine = exchange_eigenvalues(k, 1.0 / chain.resistances)
        ref = np.sort(ev.real, axis=1)
        np.testing.assert_allclose(mine, ref, rtol=1e-7, atol=1e-9 * scale.max())
        one = np.count_nonzero(k < 0, axis=1) == 1
        seen["stable1"] += int(np.sum(one & by_eig & clear))
        seen["unstable1"] += int(np.sum(one & ~by_eig & clear))
        total += int(np.sum(clear))
    assert total > 1900
    # the interesting case (exactly one chamber falling) is sampled both ways
    assert seen["stable1"] > 50 and seen["unstable1"] > 50, seen


def test_stability_does_not_depend_on_the_tubes():
    rng = np.random.default_rng(20261223)
    for n in range(2, 7):
        base = chain_of(PAPER_LAW, n, rng, unequal_tubes=False)
        lam = random_stretches(base, rng, 300)
        ref = np.max(eig_reference(base, lam).real, axis=1) < 0
        for _ in range(3):
            other = of.Chain(
                base.chambers,
                tubes=[
                    of.Tube(rng.uniform(0.05, 2.0), rng.uniform(0.5e-3, 3e-3)) for _ in range(n - 1)
                ],
                fluid=of.Fluid(rng.uniform(0.01, 5.0), 1260.0),
            )
            ev = eig_reference(other, lam)
            top = np.max(ev.real, axis=1)
            clear = np.abs(top) > 1e-7 * np.max(np.abs(ev), axis=1)
            assert np.array_equal((top < 0)[clear], ref[clear])
            # but the rates do depend on them
            assert not np.allclose(ev.real, eig_reference(base, lam).real)


def test_leading_conditions_are_the_papers_eqs_7_and_8():
    rng = np.random.default_rng(3)
    k = rng.normal(size=(2000, 3)) * 10 ** rng.uniform(-2, 2, size=(2000, 3))
    cond = leading_conditions(k)
    np.testing.assert_array_equal(cond[:, 0], k[:, 0] + k[:, 1] > 0)  # eq. 7
    e2 = k[:, 0] * k[:, 1] + k[:, 0] * k[:, 2] + k[:, 1] * k[:, 2]
    np.testing.assert_array_equal(cond[:, 1], e2 > 0)  # eq. 8


def test_counted_form_by_hand():
    # no chamber falling: stable; two falling: unstable whatever the rest
    assert stable_from_stiffness([1.0, 2.0, 3.0])
    assert not stable_from_stiffness([-1.0, -2.0, 30.0])
    # one falling: stable iff sum 1/k < 0
    assert stable_from_stiffness([-1.0, 3.0, 3.0])  # -1 + 2/3 < 0
    assert not stable_from_stiffness([-1.0, 1.5, 1.5])  # -1 + 4/3 > 0
    assert closed_form_stable([-1.0, 3.0, 3.0]) and not closed_form_stable([-1.0, 1.5, 1.5])


def test_public_stability():
    chain = of.Chain([of.Chamber(PAPER_LAW, r0=0.01, d0=3e-4)] * 3, tubes=TUBE, fluid=GLYCEROL)
    st = of.stability(chain, [1.2, 1.2, 1.2])
    assert st.stable and st.stable_by_eigenvalues and st.stable_by_conditions
    assert st.n_falling == 0 and st.growth_rate == 0.0 and st.eigenvalues.shape == (2,)
    bad = of.stability(chain, volumes=chain.volume([2.0, 2.0, 1.1]))
    assert not bad.stable and not bad.stable_by_eigenvalues and bad.growth_rate > 0
    assert bad.n_falling == 2
    with pytest.raises(ValueError, match="exactly one"):
        of.stability(chain)
    with pytest.raises(ValueError, match="shape"):
        of.stability(chain, [1.2, 1.2])
    with pytest.raises(ValueError, match="finite"):
        of.stability(chain, [1.2, np.nan, 1.2])
