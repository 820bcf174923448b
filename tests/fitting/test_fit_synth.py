"""The synthetic-data generators of :mod:`testkit.synthetic` agree with the library's laws."""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of
from testkit.synthetic import (
    CHAMBERS,
    balloon_data,
    gent_stress,
    gent_tension,
    ogden_stress,
    ogden_tension,
)


# ------------------------------------------------------------------ the formulas are right
@pytest.mark.parametrize("mode", ["uniaxial", "equibiaxial", "planar"])
def test_ogden_closed_forms_match_the_library(mode):
    mu, alpha = (4e5, 7e3, -9e3), (1.3, 5.0, -2.0)
    law = of.Ogden(mu=mu, alpha=alpha)
    lam = np.linspace(1.01, 5.0, 17)
    np.testing.assert_allclose(
        ogden_stress(lam, mu, alpha, mode), law.nominal_stress(lam, mode), rtol=1e-12
    )
    np.testing.assert_allclose(ogden_tension(lam, mu, alpha), law.tension(lam), rtol=1e-12)


@pytest.mark.parametrize("mode", ["uniaxial", "equibiaxial", "planar"])
def test_gent_closed_forms_match_the_library(mode):
    law = of.Gent(mu=3e5, jm=60.0)
    lam = np.linspace(1.01, 3.5, 13)
    np.testing.assert_allclose(
        gent_stress(lam, 3e5, 60.0, mode), law.nominal_stress(lam, mode), rtol=1e-12
    )
    np.testing.assert_allclose(gent_tension(lam, 3e5, 60.0), law.tension(lam), rtol=1e-12)


def test_balloon_generator_follows_the_chamber_model():
    rng = np.random.default_rng(0)
    data = balloon_data(
        lambda lam: ogden_tension(lam, (4e5, 7e3), (1.3, 5.0)), rng, rel=0.0, sigma0=1e-9
    )
    law = of.Ogden(mu=[4e5, 7e3], alpha=[1.3, 5.0])
    f = data.frame
    for cid, (r0, d0, c) in CHAMBERS.items():
        sel = f["chamber"] == cid
        expect = of.Chamber(law, r0=r0, d0=d0, c=c).pressure(f.loc[sel, "stretch"].to_numpy())
        np.testing.assert_allclose(f.loc[sel, "value_Pa"], expect, rtol=1e-9, atol=1e-6)
