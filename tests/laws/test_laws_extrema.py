"""The one limit-point search: a batch of parameter rows against one row at a time and against
independent root finding; law-likes; bad arguments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import ogdenfit as of
from ogdenfit.laws.extrema import DEFAULT_SEARCH_STRETCH, tension_extrema


def _draws(name, m, seed, spread=0.15):
    x0 = of.laws.get(name).to_vector()
    rng = np.random.default_rng(seed)
    return x0 * np.exp(rng.normal(0.0, spread, (m, x0.size)))


@pytest.mark.parametrize("name", ["ogden3", "gent", "mooney-rivlin", "yeoh", "neo-hookean"])
def test_a_batch_finds_what_each_row_finds_alone(name):
    law = of.laws.get(name)
    rows = _draws(name, 9, seed=1)
    if name == "gent":  # lock-ups from below 4 to beyond the search range
        rows[:, 1] = np.geomspace(12.0, 5000.0, rows.shape[0])
    batch = tension_extrema(law, rows)
    assert batch.n_rows == rows.shape[0]
    for i, row in enumerate(rows):
        one = tension_extrema(law.from_vector(row))
        mine = batch.row == i
        np.testing.assert_allclose(batch.lam[mine], one.lam, rtol=4e-16)
        np.testing.assert_allclose(batch.tension[mine], one.tension, rtol=1e-15)
        np.testing.assert_array_equal(batch.is_max[mine], one.is_max)
        assert batch.upper[i] == one.upper[0]


@pytest.mark.parametrize("name", ["ogden3", "gent", "mooney-rivlin"])
def test_every_root_is_a_zero_of_the_slope_to_machine_precision(name):
    law = of.laws.get(name)
    rows = _draws(name, 6, seed=2)
    found = tension_extrema(law, rows)
    assert found.lam.size >= 6
    for i, lam, t, is_max in zip(found.row, found.lam, found.tension, found.is_max, strict=True):
        row_law = law.from_vector(rows[i])
        h = 1e-3 * lam
        ref = brentq(
            lambda x, r=row_law: float(r.tension(x, 1)), lam - h, lam + h, xtol=1e-15, rtol=1e-15
        )
        assert lam == pytest.approx(ref, rel=1e-13)
        assert t == pytest.approx(float(row_law.tension(lam)), rel=1e-14)
        side = float(row_law.tension(lam * (1 - 1e-4))), float(row_law.tension(lam * (1 + 1e-4)))
        assert (t > max(side)) if is_max else (t < min(side))


def test_first_window_is_the_first_maximum_and_the_minimum_after_it():
    wiggly = of.Ogden(mu=[1e5, 3.4e3, -30.0, 1e-3], alpha=[2.0, 5.0, 7.0, 9.0])
    rows = np.vstack(
        [
            wiggly.to_vector(),
            of.laws.get("ogden4").to_vector(),
            [3e5, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0],  # neo-Hookean-like: a maximum only
            [-3e5, 1.0, 1.0, 1.0, -2.0, 2.0, 2.0, 2.0],  # rises for ever: none
        ]
    )
    found = tension_extrema(wiggly, rows, lam_max=30.0)
    window = found.first_window()
    first = found.row == 0
    kinds = found.is_max[first]
    assert kinds.tolist() == [True, False, True]  # alternating, as the chamber reports them
    chamber = of.Chamber(wiggly, r0=1.0, d0=1.0).limit_points(lam_max=30.0)
    assert found.lam[first].tolist() == [e.lam for e in chamber.extrema]
    assert window[0].tolist() == [
        found.lam[first][0],
        found.tension[first][0],
        found.lam[first][1],
        found.tension[first][1],
    ]
    lp = of.Chamber(of.laws.get("ogden4"), r0=1.0, d0=1.0).limit_points(lam_max=30.0)
    assert window[1, 0] == lp.lam_a and window[1, 2] == lp.lam_b and window[1, 3] == lp.p_b
    assert np.isfinite(window[2, :2]).all() and np.isnan(window[2, 2:]).all()
    assert np.isnan(window[3]).all()


def test_rows_that_lock_up_are_searched_up_to_their_own_end():
    """A Gent row whose tension still falls at its lock-up end has no extremum there; the end
    point is the row's own (just below lock-up), not a grid point."""
    gent = of.Gent(mu=3e5, jm=30.0)
    rows = np.array([[3e5, 30.0], [3e5, 1e5]])
    found = tension_extrema(gent, rows)
    lock = gent.batch_max_stretch(rows)
    assert found.upper[0] == pytest.approx(1 + (lock[0] - 1) * (1 - 1e-9), rel=1e-15)
    assert found.upper[1] == DEFAULT_SEARCH_STRETCH
    assert np.all(found.lam[found.row == 0] < found.upper[0])


class _Cubic:
    """A law-like with T' = -(lam - a)(lam - b): a minimum at a, a maximum at b."""

    def __init__(self, a, b):
        self.a, self.b = a, b

    def tension(self, lam, order=0):
        lam = np.asarray(lam, dtype=float)
        a, b = self.a, self.b
        if order == 0:
            return -(lam**3) / 3 + (a + b) * lam**2 / 2 - a * b * lam
        if order == 1:
            return -(lam - a) * (lam - b)
        return -2 * lam + a + b

    def max_stretch(self, mode="equibiaxial"):
        return math.inf


def test_a_law_like_object_is_one_row():
    found = tension_extrema(_Cubic(2.0, 3.5))
    assert found.lam.tolist() == pytest.approx([2.0, 3.5], rel=1e-15)
    assert found.is_max.tolist() == [False, True]
    with pytest.raises(TypeError, match="parameter rows need a HyperelasticLaw"):
        tension_extrema(_Cubic(2.0, 3.5), [[1.0]])


def test_bad_arguments():
    law = of.laws.get("ogden3")
    with pytest.raises(ValueError, match=r"lam_max must be > 1; got 1.0"):
        tension_extrema(law, lam_max=1.0)
    with pytest.raises(ValueError, match="lam_max must be finite and > 0"):
        tension_extrema(law, lam_max=-2.0)
    with pytest.raises(ValueError, match=r"theta must have 6 columns"):
        tension_extrema(law, np.ones((3, 4)))
