"""Chambers: volume, pressure derivatives, limit points and their thresholds."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.optimize import brentq

import ogdenfit as of
from ogdenfit.laws.extrema import GRID_POINTS
from ogdenfit.laws.gent import BISTABILITY_JM
from ogdenfit.laws.mooney_rivlin import BISTABILITY_RATIO
from testkit.paper import PAPER_LAW


def test_volume_and_stretch_round_trip(paper_law):
    ch = of.Chamber(paper_law, r0=0.01, d0=3e-4)
    lam = np.linspace(0.5, 8, 30)
    v = ch.volume(lam)
    np.testing.assert_allclose(v, 4 / 3 * math.pi * (0.01 * lam) ** 3, rtol=1e-14)
    np.testing.assert_allclose(ch.stretch_from_volume(v), lam, rtol=1e-14)


def test_dpressure_dvolume_matches_finite_difference_in_volume(paper_law):
    ch = of.Chamber(paper_law, r0=0.012, d0=2e-4, c=0.2)
    lam = np.linspace(1.05, 5.0, 25)
    v = ch.volume(lam)
    h = 1e-6 * v
    numeric = (
        ch.pressure(ch.stretch_from_volume(v + h)) - ch.pressure(ch.stretch_from_volume(v - h))
    ) / (2 * h)
    np.testing.assert_allclose(ch.dpressure_dvolume(lam), numeric, rtol=1e-6)


@pytest.mark.parametrize(
    "law",
    [PAPER_LAW, of.Gent(mu=0.3e6, jm=40.0), of.MooneyRivlin(0.2e6, 0.02e6)],
    ids=["ogden3", "gent", "mooney-rivlin"],
)
def test_pressure_derivatives_match_finite_differences(law):
    ch = of.Chamber(law, r0=0.012, d0=2e-4, c=-0.2)
    lam = np.linspace(1.05, 4.0, 30)
    h = 1e-5
    for analytic, f in ((ch.dpressure, ch.pressure), (ch.d2pressure, ch.dpressure)):
        numeric = (f(lam + h) - f(lam - h)) / (2 * h)
        scale = np.max(np.abs(numeric))
        np.testing.assert_allclose(analytic(lam), numeric, rtol=1e-6, atol=1e-8 * scale)


def test_asymmetry_scales_the_pressure(paper_law):
    base = of.Chamber(paper_law, r0=0.01, d0=3e-4)
    lam = np.linspace(1, 5, 9)
    np.testing.assert_allclose(
        of.Chamber(paper_law, r0=0.01, d0=3e-4, c=0.3).pressure(lam),
        1.3 * base.pressure(lam),
        rtol=1e-14,
    )


def test_treloar_ogden_limit_points_are_roots_of_the_slope(paper_law):
    ch = of.Chamber(paper_law, r0=1.0, d0=1.0)
    lp = ch.limit_points()
    assert lp is not None and lp.is_bistable
    assert 1.0 < lp.lam_a < lp.lam_b
    assert lp.p_a > lp.p_b > 0
    # an independent bracketed solve on each side of the window agrees to ~1e-12
    for lam, lo, hi in ((lp.lam_a, 1.1, 2.0), (lp.lam_b, 3.0, 6.0)):
        ref = brentq(lambda x: float(ch.dpressure(x)), lo, hi, xtol=1e-15, rtol=1e-15)
        assert lam == pytest.approx(ref, rel=1e-12)
        assert float(ch.pressure(lam)) == pytest.approx(float(ch.pressure(ref)), rel=1e-14)
    # A is a maximum and B a minimum
    h = 1e-3
    assert ch.pressure(lp.lam_a) > max(ch.pressure(lp.lam_a - h), ch.pressure(lp.lam_a + h))
    assert ch.pressure(lp.lam_b) < min(ch.pressure(lp.lam_b - h), ch.pressure(lp.lam_b + h))


def test_limit_points_scale_with_wall_ratio_and_not_stretch(paper_law):
    a = of.Chamber(paper_law, r0=1.0, d0=1.0).limit_points()
    b = of.Chamber(paper_law, r0=0.01, d0=3e-4, c=0.1).limit_points()
    assert b.lam_a == pytest.approx(a.lam_a, rel=1e-12)
    assert b.p_a == pytest.approx(a.p_a * 0.03 * 1.1, rel=1e-12)


def test_monotone_curve_gives_none():
    assert of.Chamber(of.MooneyRivlin(0.1e6, 0.05e6), r0=0.01, d0=1e-3).limit_points() is None


@pytest.mark.parametrize("side", [-1, 1])
def test_mooney_rivlin_threshold_from_both_sides(side):
    """Bi-stable iff c01/c10 < k* = (t-7)/(t^(1/3)(t+5)), t = 19 + sqrt(396)."""
    t = 19 + math.sqrt(396)
    k_star = (t - 7) / (t ** (1 / 3) * (t + 5))
    assert BISTABILITY_RATIO == pytest.approx(k_star, rel=1e-15)
    ratio = k_star * (1 + side * 1e-3)
    lp = of.Chamber(of.MooneyRivlin(c10=0.2e6, c01=0.2e6 * ratio), r0=0.01, d0=1e-3).limit_points()
    if side < 0:
        assert lp is not None and lp.is_bistable
        # near the threshold both extrema close in on lam* = t^(1/6)
        assert lp.lam_a < t ** (1 / 6) < lp.lam_b
        assert lp.lam_b - lp.lam_a < 0.2
    else:
        assert lp is None


@pytest.mark.parametrize("side", [-1, 1])
def test_gent_threshold_from_both_sides(side):
    """Bi-stable iff jm > min over lam of g(lam) (derivation in the Gent docstring)."""
    jm = BISTABILITY_JM * (1 + side * 1e-3)
    lp = of.Chamber(of.Gent(mu=0.3e6, jm=jm), r0=0.01, d0=1e-3).limit_points()
    if side > 0:
        assert lp is not None and lp.is_bistable
        assert lp.lam_b - lp.lam_a < 0.2
    else:
        assert lp is None


def test_gent_threshold_value_by_bisection_on_the_generic_search():
    """The closed-form threshold agrees with bisection on 'has limit points'."""
    lo, hi = 10.0, 30.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        has = of.Chamber(of.Gent(mu=0.3e6, jm=mid), r0=0.01, d0=1e-3).limit_points() is not None
        lo, hi = (lo, mid) if has else (mid, hi)
    assert 0.5 * (lo + hi) == pytest.approx(BISTABILITY_JM, rel=1e-4)


def test_gent_pressure_grows_without_bound_towards_lock_up():
    gent = of.Gent(mu=0.3e6, jm=30.0)
    ch = of.Chamber(gent, r0=0.01, d0=1e-3)
    lock = gent.max_stretch()
    # 2 lam^2 + lam^-4 - 3 = jm at lock-up
    assert 2 * lock**2 + lock**-4 - 3 == pytest.approx(30.0, rel=1e-13)
    gaps = np.array([1e-2, 1e-4, 1e-6, 1e-8])
    p = ch.pressure(lock * (1 - gaps))
    assert np.all(np.isfinite(p)) and np.all(np.diff(p) > 0)
    # a simple pole: p ~ 1/(Jm - (I1 - 3)) ~ 1/gap, so each factor 100 closer is ~100x the
    # pressure (to within the slow factor lam^-1 - lam^-7 and the first-order gap)
    np.testing.assert_allclose(p[1:] / p[:-1], 100.0, rtol=2e-2)
    for beyond in (lock, lock * (1 + 1e-12), lock * 1.01, 40.0):
        with pytest.raises(ValueError, match=rf"lam = {re.escape(repr(beyond))} is at or beyond"):
            ch.pressure([1.5, beyond])
    # never a NaN: in compression too the law stops at its lock-up with an error
    with pytest.raises(ValueError, match="lock-up in equibiaxial"):
        gent.energy(0.3)


@pytest.mark.parametrize("mode", ["uniaxial", "equibiaxial", "planar"])
def test_gent_lock_up_stretch_of_each_mode(mode):
    """I1 - 3 = Jm at the lock-up stretch of the mode (I1 from the principal stretches)."""
    gent = of.Gent(mu=0.3e6, jm=25.0)
    lock = gent.max_stretch(mode)
    i1 = {
        "uniaxial": lock**2 + 2 / lock,
        "equibiaxial": 2 * lock**2 + lock**-4,
        "planar": lock**2 + 1 + lock**-2,
    }[mode]
    assert i1 - 3 == pytest.approx(25.0, rel=1e-12)
    assert np.isfinite(gent.nominal_stress(lock * (1 - 1e-9), mode))
    with pytest.raises(ValueError, match=rf"lock-up in {mode} tension"):
        gent.nominal_stress(lock * (1 + 1e-9), mode)
    # laws without lock-up
    assert of.NeoHookean(1e5).max_stretch(mode) == math.inf


class _Parabola:
    """A stand-in law with T'(lam) = g - lam exactly: one maximum, at lam = g."""

    def __init__(self, g):
        self.g = g

    def tension(self, lam, order=0):
        lam = np.asarray(lam, dtype=float)
        return [self.g * lam - lam**2 / 2, self.g - lam, -np.ones_like(lam)][order]

    def max_stretch(self, mode="equibiaxial"):
        return math.inf


def test_a_root_exactly_on_the_search_grid_is_found():
    from ogdenfit import chamber as chamber_module

    grid = np.geomspace(1.0, chamber_module.DEFAULT_SEARCH_STRETCH, GRID_POINTS)
    g = float(grid[1234])  # dp/dlam is exactly 0.0 at this grid point
    ch = of.Chamber(_Parabola(g), r0=1.0, d0=1.0)
    assert float(ch.dpressure(g)) == 0.0
    lp = ch.limit_points()
    assert lp is not None and lp.lam_a == g and lp.lam_b is None
    assert [e.kind for e in lp.extrema] == ["max"]


def test_every_extremum_is_reported_for_a_wiggly_law():
    """A 4-term Ogden law (unstable terms allowed here) with max, min, max and min."""
    law = of.Ogden(mu=[1e5, 3.4e3, -30.0, 1e-3], alpha=[2.0, 5.0, 7.0, 9.0])
    ch = of.Chamber(law, r0=1.0, d0=1.0)
    lp = ch.limit_points(lam_max=30.0)
    grid = np.geomspace(1.0, 30.0, 400001)
    s = np.sign(ch.dpressure(grid))
    n_changes = int(np.sum(s[:-1] * s[1:] < 0))
    assert n_changes >= 3
    assert len(lp.extrema) == n_changes
    kinds = [e.kind for e in lp.extrema]
    assert all(k1 != k2 for k1, k2 in zip(kinds, kinds[1:], strict=False))
