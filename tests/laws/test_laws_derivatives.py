"""Analytic derivatives of every law against finite differences, over wide parameter ranges."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ogdenfit as of
from ogdenfit.laws import MODES
from ogdenfit.laws.base import power_sum_derivative

MODE_NAMES = sorted(MODES)

positive_mod = st.floats(1e4, 2e6)


@st.composite
def ogden_laws(draw):
    k = draw(st.integers(1, 4))
    alpha = [draw(st.floats(0.5, 8.0)) * draw(st.sampled_from([-1.0, 1.0])) for _ in range(k)]
    # keep every term stable: mu_k alpha_k > 0
    mu = [draw(st.floats(1e3, 1e6)) * np.sign(a) for a in alpha]
    return of.Ogden(mu=mu, alpha=alpha)


@st.composite
def any_law(draw):
    which = draw(st.sampled_from(["ogden", "mr", "nh", "gent", "yeoh"]))
    if which == "ogden":
        return draw(ogden_laws())
    if which == "mr":
        return of.MooneyRivlin(c10=draw(positive_mod), c01=draw(st.floats(0.0, 1e6)))
    if which == "nh":
        return of.NeoHookean(mu=draw(positive_mod))
    if which == "gent":
        return of.Gent(mu=draw(positive_mod), jm=draw(st.floats(5.0, 500.0)))
    return of.Yeoh(
        c10=draw(positive_mod), c20=draw(st.floats(-1e3, 1e4)), c30=draw(st.floats(0, 1e3))
    )


def _stretches(law, mode: str) -> np.ndarray:
    """Stretches from compression to 6, kept well inside Gent's lock-up on both sides."""
    lam = np.linspace(0.6, 6.0, 12)
    if isinstance(law, of.Gent):
        x = power_sum_derivative(lam, 2.0 * np.array(MODES[mode]), 0) - 3.0
        lam = lam[x < 0.8 * law.jm]
    return lam


def _central(f, x, h):
    """Five-point central difference (truncation error O(h^4))."""
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12.0 * h)


@given(law=any_law(), mode=st.sampled_from(MODE_NAMES))
def test_path_derivatives_match_finite_differences(law, mode):
    lam = _stretches(law, mode)
    h = 1e-6 * lam
    for order in (1, 2, 3):
        analytic = law.path_energy(lam, mode, order)
        numeric = _central(lambda x, o=order: law.path_energy(x, mode, o - 1), lam, h)
        scale = np.max(np.abs(analytic)) + np.max(np.abs(law.path_energy(lam, mode, order - 1)))
        np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-6 * scale)


@given(law=any_law())
def test_tension_derivatives_match_finite_differences(law):
    lam = _stretches(law, "equibiaxial")
    h = 1e-6 * lam
    for order in (1, 2):
        analytic = law.tension(lam, order)
        numeric = _central(lambda x, o=order: law.tension(x, o - 1), lam, h)
        scale = np.max(np.abs(analytic)) + np.max(np.abs(law.tension(lam, order - 1)))
        np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-6 * scale)


@given(law=any_law(), mode=st.sampled_from(MODE_NAMES))
def test_parameter_gradients_match_finite_differences(law, mode):
    lam = _stretches(law, mode)
    lam_t = _stretches(law, "equibiaxial")
    x0 = law.to_vector()
    grad_s = law.nominal_stress_gradient(lam, mode)
    grad_t = law.tension_gradient(lam_t)
    assert grad_s.shape == (x0.size, lam.size)
    assert grad_t.shape == (x0.size, lam_t.size)
    for j in range(x0.size):
        h = 1e-4 * max(abs(x0[j]), 1.0)

        def moved(step, j=j):
            x = x0.copy()
            x[j] += step
            return law.from_vector(x)

        num_s = _central(lambda t: moved(t).nominal_stress(lam, mode), 0.0, h)
        num_t = _central(lambda t: moved(t).tension(lam_t), 0.0, h)
        for analytic, numeric, value in (
            (grad_s[j], num_s, law.nominal_stress(lam, mode)),
            (grad_t[j], num_t, law.tension(lam_t)),
        ):
            # the difference quotient carries a round-off error of about eps |f| / h
            roundoff = 1e3 * np.finfo(float).eps * np.max(np.abs(value)) / h
            atol = roundoff + 1e-6 * np.max(np.abs(numeric))
            np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=atol)


@pytest.mark.parametrize("name", of.laws.names())
def test_energy_is_zero_and_stationary_in_the_reference_state(name):
    law = of.laws.get(name)
    for mode in MODE_NAMES:
        assert law.path_energy(1.0, mode) == pytest.approx(0.0, abs=1e-6)
        assert law.nominal_stress(1.0, mode) == pytest.approx(0.0, abs=1e-6)
