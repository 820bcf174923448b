"""Warnings of a fit: vanishing Ogden terms, unidentifiable combinations, residual patterns."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.fitting.diagnostics import runs_test
from testkit.synthetic import ogden_stress, stress_data


@pytest.fixture(scope="module")
def two_term_data():
    """Three nominal-stress modes of a two-term Ogden law, 2 kPa noise."""
    return stress_data(
        lambda lam, m: ogden_stress(lam, (4e5, -1e4), (1.5, -2.0), m),
        np.random.default_rng(0),
        sd=2e3,
    )


def test_too_many_ogden_terms_are_reported_as_vanishing(two_term_data):
    right = of.fit("ogden2", two_term_data)
    assert not any("vanishes" in w for w in right.warnings)
    assert not any(b.systematic for b in right.blocks)
    over = of.fit("ogden4", two_term_data)
    assert over.success
    assert any("vanishes" in w and "fewer terms" in w for w in over.warnings)
    assert over.chi2 <= right.chi2 * (1 + 1e-6)  # more terms never fit worse


def test_exactly_degenerate_parameters_are_unidentifiable(two_term_data):
    """Two terms with the same exponent: only mu_1 + mu_2 is determined."""
    res = of.fit("ogden2", two_term_data, fixed={"alpha_1": 2.0, "alpha_2": 2.0}, starts=2)
    assert any(
        w.startswith("unidentifiable parameter combination") and "mu_1" in w and "mu_2" in w
        for w in res.warnings
    )
    assert math.isinf(res.stderr["mu_1"]) and math.isinf(res.stderr["mu_2"])
    assert res.stderr["alpha_1"] == 0.0  # fixed
    # and the wrong law (a neo-Hookean shape) shows systematic residuals in every mode
    assert all(b.systematic for b in res.blocks)


def test_correlation_threshold_is_an_option(two_term_data):
    res = of.fit("ogden2", two_term_data, correlation_threshold=0.9)
    pairs = [w for w in res.warnings if w.startswith("strongly correlated")]
    corr = res.correl.to_numpy()
    strongest = np.max(np.abs(corr - np.eye(len(corr))))
    assert bool(pairs) == (strongest >= 0.9)
    quiet = of.fit("ogden2", two_term_data, correlation_threshold=1.0)
    assert not any(w.startswith("strongly correlated") for w in quiet.warnings)


def test_runs_test_on_known_sequences():
    n = 20
    alternating = np.array([1, -1] * (n // 2))
    runs, expected, p = runs_test(alternating)
    assert runs == n and expected == pytest.approx(11.0) and p > 0.99
    split = np.array([1] * 10 + [-1] * 10)
    runs, _, p = runs_test(split)
    assert runs == 2 and p < 1e-4
    runs, _, p = runs_test(np.ones(n))
    assert runs == 1 and p == pytest.approx(0.5 ** (n - 1))
    assert math.isnan(runs_test(np.array([1, -1, 1]))[2])  # too short to judge
    # random signs: p is roughly uniform, so "systematic" (p < 0.01) is rare
    rng = np.random.default_rng(0)
    ps = [runs_test(rng.choice([-1, 1], 30))[2] for _ in range(400)]
    assert np.mean(np.array(ps) < 0.01) < 0.03
