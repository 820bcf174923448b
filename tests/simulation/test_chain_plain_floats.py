"""Chamber, Tube and Fluid take a finite positive float as it is (the cheap path a fit
builds through), and anything else through the argument checks as before: the same
values, the same errors."""

import math

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.core.arguments import finite_scalar, positive_scalar

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])


@pytest.mark.parametrize("value", [0.01, np.float64(0.01), "10 mm", 1e-300])
def test_tube_fluid_chamber_values_are_positive_scalars(value):
    t = of.Tube(value, value)
    assert t.length == positive_scalar(value, "length", "m") and type(t.length) is float
    ch = of.Chamber(LAW, r0=value, d0=value * 0.03 if type(value) is float else "0.3 mm")
    assert ch.r0 == positive_scalar(value, "r0", "m") and type(ch.r0) is float
    f = of.Fluid(1.2 if type(value) is float else np.float64(1.2), 1260.0)
    assert f.viscosity == 1.2 and type(f.viscosity) is float


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, -math.inf])
def test_non_positive_or_non_finite_floats_still_refused(bad):
    for make in (
        lambda: of.Tube(bad, 1e-3),
        lambda: of.Tube(0.4, bad),
        lambda: of.Fluid(bad),
        lambda: of.Fluid(1.2, bad),
        lambda: of.Chamber(LAW, r0=bad, d0=3e-4),
        lambda: of.Chamber(LAW, r0=0.01, d0=bad),
    ):
        with pytest.raises(ValueError):
            make()


def test_chamber_c_as_before():
    assert of.Chamber(LAW, r0=0.01, d0=3e-4, c=0.1).c == finite_scalar(0.1, "c")
    assert type(of.Chamber(LAW, r0=0.01, d0=3e-4, c=np.float64(0.1)).c) is float
    assert of.Chamber(LAW, r0=0.01, d0=3e-4, c=1).c == 1.0
    for bad in (math.nan, math.inf, -1.0, -2.0):
        with pytest.raises(ValueError):
            of.Chamber(LAW, r0=0.01, d0=3e-4, c=bad)
