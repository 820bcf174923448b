"""Power terms of the tension (Ogden, Mooney-Rivlin, neo-Hookean) against the law's tension."""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of


def _random_laws(seed: int, n: int = 12):
    rng = np.random.default_rng(seed)
    laws = []
    for _ in range(n):
        k = int(rng.integers(1, 6))
        alpha = rng.uniform(0.3, 9.0, k) * rng.choice([-1.0, 1.0], k)
        mu = rng.uniform(1e2, 1e6, k) * rng.choice([-1.0, 1.0], k)  # stable or not
        laws.append(of.Ogden(mu=mu, alpha=alpha))
        laws.append(of.MooneyRivlin(c10=rng.uniform(-1e5, 1e6), c01=rng.uniform(-1e5, 1e6)))
        laws.append(of.NeoHookean(mu=rng.uniform(1e3, 1e6)))
    return laws


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_power_terms_are_the_tension_and_its_derivatives(seed):
    lam = np.geomspace(0.3, 30.0, 61)
    for law in _random_laws(seed):
        terms = law.tension_power_terms()
        c = np.asarray(terms.coef)[:, None]
        e = np.asarray(terms.exps)[:, None]
        assert c.shape == e.shape
        power = lam[None, :] ** e
        for order, coef in enumerate((c, c * e, c * e * (e - 1))):
            got = np.sum(coef * power / lam[None, :] ** order, axis=0)
            want = law.tension(lam, order)
            scale = np.max(np.abs(want))
            np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-13 * scale, err_msg=repr(law))


def test_power_terms_come_in_pairs_of_the_compiled_form():
    """Each pair of terms is ``(e, -2 e - 9)`` in one order or the other, the form whose second
    power the compiled chain kernel derives from the first (an Ogden term's
    ``(alpha - 3, -2 alpha - 3)``)."""
    for law in _random_laws(3, n=4):
        e = np.asarray(law.tension_power_terms().exps)
        a, b = e[0::2], e[1::2]
        assert e.size % 2 == 0
        assert np.all(np.isclose(b, -2 * a - 9, rtol=1e-14) | np.isclose(a, -2 * b - 9, rtol=1e-14))


@pytest.mark.parametrize("law", [of.Gent(mu=3e5, jm=40.0), of.Yeoh(2e5, -1e3, 40.0)])
def test_laws_that_are_no_power_sum_have_none(law):
    assert law.tension_power_terms() is None
