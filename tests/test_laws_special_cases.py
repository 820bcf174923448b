"""Special cases with independent, textbook answers."""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.laws import MODES

LAM = np.linspace(0.7, 5.0, 40)


def test_ogden_with_alpha_2_and_minus_2_is_mooney_rivlin():
    mu1, mu2 = 0.35e6, -0.04e6
    ogden = of.Ogden(mu=[mu1, mu2], alpha=[2.0, -2.0])
    mr = of.MooneyRivlin(c10=mu1 / 2, c01=-mu2 / 2)
    for mode in MODES:
        np.testing.assert_allclose(
            ogden.nominal_stress(LAM, mode), mr.nominal_stress(LAM, mode), rtol=1e-12
        )
        np.testing.assert_allclose(
            ogden.path_energy(LAM, mode), mr.path_energy(LAM, mode), rtol=1e-12, atol=1e-6
        )
    for order in (0, 1, 2):
        np.testing.assert_allclose(ogden.tension(LAM, order), mr.tension(LAM, order), rtol=1e-11)


def test_one_term_ogden_with_alpha_2_is_neo_hookean():
    ogden = of.Ogden(mu=[0.5e6], alpha=[2.0])
    nh = of.NeoHookean(mu=0.5e6)
    for mode in MODES:
        np.testing.assert_allclose(
            ogden.nominal_stress(LAM, mode), nh.nominal_stress(LAM, mode), rtol=1e-12
        )
    np.testing.assert_allclose(ogden.energy(LAM), nh.energy(LAM), rtol=1e-12, atol=1e-6)


def test_gent_tends_to_neo_hookean_as_jm_grows():
    nh = of.NeoHookean(mu=0.4e6)
    lam = np.linspace(1.1, 4.0, 20)
    x = 2 * lam**2 + lam**-4 - 3  # I1 - 3 in equibiaxial stretch
    errors = []
    for jm in (1e2, 1e3, 1e4, 1e5, 1e6):
        gent = of.Gent(mu=0.4e6, jm=jm)
        rel = gent.tension(lam) / nh.tension(lam) - 1.0
        # Gent's W'(I1) is mu/2 / (1 - x/jm): the ratio to neo-Hookean is exactly 1/(1 - x/jm)
        np.testing.assert_allclose(rel, x / (jm - x), rtol=1e-8)
        errors.append(np.max(np.abs(rel)))
    # so the largest difference vanishes like max(x)/jm
    np.testing.assert_allclose(
        np.array(errors) * np.array([1e2, 1e3, 1e4, 1e5, 1e6])[:],
        [x.max() / (1 - x.max() / jm) for jm in (1e2, 1e3, 1e4, 1e5, 1e6)],
        rtol=1e-6,
    )
    assert errors[-1] < 1e-4


@pytest.mark.parametrize(
    ("mode", "expected"),
    [
        ("uniaxial", lambda mu, lam: mu * (lam - lam**-2)),
        ("equibiaxial", lambda mu, lam: mu * (lam - lam**-5)),
        ("planar", lambda mu, lam: mu * (lam - lam**-3)),
    ],
)
def test_neo_hookean_nominal_stress_textbook(mode, expected):
    mu = 0.3e6
    np.testing.assert_allclose(
        of.NeoHookean(mu).nominal_stress(LAM, mode), expected(mu, LAM), rtol=1e-12
    )


def test_mooney_rivlin_uniaxial_textbook():
    c10, c01 = 0.2e6, 0.05e6
    expected = 2 * (LAM - LAM**-2) * (c10 + c01 / LAM)
    np.testing.assert_allclose(
        of.MooneyRivlin(c10, c01).nominal_stress(LAM, "uniaxial"), expected, rtol=1e-12
    )


def test_ogden_uniaxial_and_sphere_pressure_textbook():
    mu, alpha = np.array([0.63e6, 0.0012e6, -0.01e6]), np.array([1.3, 5.0, -2.0])
    law = of.Ogden(mu=mu, alpha=alpha)
    lam = LAM[:, None]
    uniaxial = np.sum(mu * (lam ** (alpha - 1) - lam ** (-alpha / 2 - 1)), axis=1)
    np.testing.assert_allclose(law.nominal_stress(LAM, "uniaxial"), uniaxial, rtol=1e-12)
    # the paper's eq. (2): p = 2 (d0/r0) sum mu_k (lam^(alpha_k - 3) - lam^(-2 alpha_k - 3))
    r0, d0 = 0.01, 3e-4
    paper = 2 * d0 / r0 * np.sum(mu * (lam ** (alpha - 3) - lam ** (-2 * alpha - 3)), axis=1)
    np.testing.assert_allclose(of.Chamber(law, r0=r0, d0=d0).pressure(LAM), paper, rtol=1e-12)


def test_neo_hookean_sphere_maximum_is_at_seventh_root():
    lp = of.Chamber(of.NeoHookean(mu=0.4e6), r0=0.02, d0=1e-3).limit_points()
    assert lp is not None and not lp.is_bistable
    assert lp.lam_a == pytest.approx(7 ** (1 / 6), rel=1e-13)
    # p_A = 2 mu (d0/r0)(lam^-1 - lam^-7) at lam = 7^(1/6)
    lam = 7 ** (1 / 6)
    assert lp.p_a == pytest.approx(2 * 0.4e6 * 0.05 * (lam**-1 - lam**-7), rel=1e-13)


@pytest.mark.parametrize(
    ("law", "mu0"),
    [
        (
            of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0]),
            0.5 * (0.63e6 * 1.3 + 0.0012e6 * 5 + 0.02e6),
        ),
        (of.MooneyRivlin(0.2e6, 0.05e6), 0.5e6),
        (of.NeoHookean(0.3e6), 0.3e6),
        (of.Gent(0.3e6, 40.0), 0.3e6),
        (of.Yeoh(0.2e6, -1e3, 50.0), 0.4e6),
    ],
)
def test_small_strain_moduli(law, mu0):
    """Textbook small-strain shear modulus; slopes E = 3 mu0, planar 4 mu0, biaxial 6 mu0."""
    assert law.shear_modulus == pytest.approx(mu0, rel=1e-12)
    h = 1e-6
    for mode, factor in (("uniaxial", 3.0), ("planar", 4.0), ("equibiaxial", 6.0)):
        slope = (law.nominal_stress(1 + h, mode) - law.nominal_stress(1 - h, mode)) / (2 * h)
        assert slope == pytest.approx(factor * mu0, rel=1e-6)
