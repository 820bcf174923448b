"""Special cases with independent, textbook answers."""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.laws import MODES
from testkit.paper import PAPER_ALPHA, PAPER_LAW, PAPER_MU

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
    mu, alpha = np.array(PAPER_MU), np.array(PAPER_ALPHA)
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
            PAPER_LAW,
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


# ---------------------------------------------------------------------------- textbook stresses
# Principal stretches of each incompressible mode, and the nominal stress of an invariant
# law W(I1, I2) along the loaded direction in terms of W1 = dW/dI1 and W2 = dW/dI2
# (e.g. Ogden, Non-linear elastic deformations, ch. 7): written here from the textbook,
# independently of the power-path machinery in ogdenfit.laws.base.
def _principal(lam, mode):
    return {
        "uniaxial": (lam, lam**-0.5, lam**-0.5),
        "equibiaxial": (lam, lam, lam**-2),
        "planar": (lam, np.ones_like(lam), lam**-1),
    }[mode]


def _invariants(lam, mode):
    l1, l2, l3 = _principal(lam, mode)
    return l1**2 + l2**2 + l3**2, l1**-2 + l2**-2 + l3**-2


def _invariant_stress(lam, mode, w1, w2):
    return {
        "uniaxial": 2 * (lam - lam**-2) * (w1 + w2 / lam),
        "equibiaxial": 2 * (lam - lam**-5) * (w1 + lam**2 * w2),
        "planar": 2 * (lam - lam**-3) * (w1 + w2),
    }[mode]


GENT = (0.3e6, 40.0)
YEOH = (0.2e6, -1.2e3, 40.0)
STRETCH = {  # inside Gent's lock-up (Jm = 40) in every mode
    "uniaxial": np.linspace(0.4, 6.0, 30),
    "equibiaxial": np.linspace(0.6, 4.0, 30),
    "planar": np.linspace(0.4, 5.0, 30),
}


def _gent_textbook(lam, mode):
    mu, jm = GENT
    x = _invariants(lam, mode)[0] - 3
    energy = -0.5 * mu * jm * np.log(1 - x / jm)
    return energy, _invariant_stress(lam, mode, 0.5 * mu / (1 - x / jm), 0.0)


def _yeoh_textbook(lam, mode):
    c1, c2, c3 = YEOH
    x = _invariants(lam, mode)[0] - 3
    energy = c1 * x + c2 * x**2 + c3 * x**3
    return energy, _invariant_stress(lam, mode, c1 + 2 * c2 * x + 3 * c3 * x**2, 0.0)


def _mooney_textbook(lam, mode, c10=0.2e6, c01=0.05e6):
    i1, i2 = _invariants(lam, mode)
    return c10 * (i1 - 3) + c01 * (i2 - 3), _invariant_stress(lam, mode, c10, c01)


def _ogden_textbook(lam, mode, mu=PAPER_MU, alpha=PAPER_ALPHA):
    stretches = _principal(lam, mode)
    energy = sum(m / a * (sum(s**a for s in stretches) - 3) for m, a in zip(mu, alpha, strict=True))
    # P = dW/dlam1 - (lam3/lam1) dW/dlam3 (lam3 the free, traction-free direction)
    l1, _, l3 = stretches
    stress = sum(m * (l1 ** (a - 1) - l3**a / l1) for m, a in zip(mu, alpha, strict=True))
    return energy, stress


@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize(
    ("law", "textbook"),
    [
        (of.Gent(*GENT), _gent_textbook),
        (of.Yeoh(*YEOH), _yeoh_textbook),
        (of.MooneyRivlin(0.2e6, 0.05e6), _mooney_textbook),
        (PAPER_LAW, _ogden_textbook),
    ],
    ids=["gent", "yeoh", "mooney-rivlin", "ogden3"],
)
def test_energy_and_nominal_stress_match_the_textbook_in_every_mode(law, textbook, mode):
    lam = STRETCH[mode]
    energy, stress = textbook(lam, mode)
    scale = np.max(np.abs(stress))
    np.testing.assert_allclose(
        law.nominal_stress(lam, mode), stress, rtol=1e-11, atol=1e-12 * scale
    )
    np.testing.assert_allclose(
        law.path_energy(lam, mode), energy, rtol=1e-11, atol=1e-12 * np.max(np.abs(energy))
    )


def test_gent_balloon_pressure_textbook():
    """Gent's inflated thin sphere: p = 2 mu (d0/r0)(lam^-1 - lam^-7) / (1 - x/Jm)."""
    mu, jm = GENT
    lam = STRETCH["equibiaxial"][STRETCH["equibiaxial"] >= 1.0]
    x = 2 * lam**2 + lam**-4 - 3
    expected = 2 * mu * 0.03 * (lam**-1 - lam**-7) / (1 - x / jm)
    pressure = of.Chamber(of.Gent(mu, jm), r0=0.01, d0=3e-4).pressure(lam)
    np.testing.assert_allclose(pressure, expected, rtol=1e-12)
