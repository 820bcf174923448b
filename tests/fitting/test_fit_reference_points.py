"""Reference points (stretch 1, value 0) in a least-squares fit: they add nothing to chi2 for
any parameters, so they are no degrees of freedom. The noise estimate chi2 / dof is unbiased
only when dof counts the measured points; a scaled covariance, Student's t intervals and
AIC/BIC follow from it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

import ogdenfit as of

MU, SD = 3.0e5, 2.0e4
LAM = np.array([1.0, 1.2, 1.65, 2.1, 2.55, 3.0])  # the reference state and 5 measurements


def _data(rng):
    y = MU * (LAM - LAM**-2) + SD * rng.standard_normal(LAM.size)  # neo-Hookean uniaxial
    y[0] = 0.0  # the stress-free state, as data files give it
    return LAM, y


def test_reference_points_are_no_degrees_of_freedom():
    """One modulus (neo-Hookean: linear in mu), noise level estimated from the residuals.

    For a model linear in its parameters sum(chi2) / SD**2 over independent data sets is
    exactly chi-square with sum(n_measured - p) = 4 per set degrees of freedom: the test
    checks that distribution two-sidedly (p > 1e-3), and that the count with the reference
    point (5 per set) is rejected by the same test. The reduced chi-square averages SD**2, and
    the Student-t 95 % intervals cover at the nominal rate (3 binomial standard deviations)."""
    n_sets = 300
    total = 0.0
    hits = 0
    for seed in range(n_sets):
        res = of.fit(
            "neo-hookean",
            _data(np.random.default_rng(seed)),
            kind="uniaxial",
            starts=1,
            limit_points=False,
        )
        assert res.success and res.covariance_scaled
        assert res.n_data == 6 and res.n_reference == 1 and res.dof == 4
        assert res.residuals[0] == 0.0
        assert res.redchi == pytest.approx(res.chi2 / 4, rel=1e-12)
        total += res.chi2 / SD**2
        lo, hi = res.interval(0.95)["mu"]
        hits += int(lo <= MU <= hi)

    def two_sided(dof):
        return 2 * min(stats.chi2.cdf(total, dof), stats.chi2.sf(total, dof))

    assert two_sided(4 * n_sets) > 1e-3, total
    assert two_sided(5 * n_sets) < 1e-3, total  # the test tells the two counts apart
    sd = math.sqrt(0.95 * 0.05 / n_sets)
    assert abs(hits / n_sets - 0.95) <= 3 * sd, f"{hits}/{n_sets}"


def test_report_and_criteria_say_what_was_counted():
    res = of.fit(
        "neo-hookean",
        _data(np.random.default_rng(1)),
        kind="uniaxial",
        starts=1,
        limit_points=False,
    )
    n_eff = 5
    assert res.aic == pytest.approx(n_eff * math.log(res.chi2 / n_eff) + 2)
    assert res.bic == pytest.approx(n_eff * math.log(res.chi2 / n_eff) + math.log(n_eff))
    text = res.report()
    assert "n 6   p 1   dof 4 (1 reference point(s)" in text
    assert res.model.fit["n_reference"] == 1 and res.model.fit["n_data"] == 6
    # a value measured at stretch 1 is a measurement: it counts
    lam, y = _data(np.random.default_rng(1))
    y = y.copy()
    y[0] = 1.5e3
    other = of.fit("neo-hookean", (lam, y), kind="uniaxial", starts=1, limit_points=False)
    assert other.n_reference == 0 and other.dof == 5 and "reference point" not in other.report()
