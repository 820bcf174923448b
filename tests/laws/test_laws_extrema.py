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


# --------------------------------------------------------------------- narrow windows
# Mooney-Rivlin's thin sphere: T' = 4 c10 [A(lam) + k B(lam)] with k = c01/c10,
# A = -lam**-2 + 7 lam**-8 and B = 1 + 5 lam**-6 > 0, so T' < 0 somewhere iff
# k < max h with h = -A/B. Evaluated here in 40-digit decimal arithmetic, independently of
# the law's code and of the closed form of its threshold.
def _mr_h(lam):
    return (lam**-2 - 7 * lam**-8) / (1 + 5 * lam**-6)


def _mr_slope(lam, k):
    return -(lam**-2) + 7 * lam**-8 + k * (1 + 5 * lam**-6)


def _decimal_threshold():
    """(lam*, k*) of the peak of h by golden-section search in 40 digits."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 40
        a, b = Decimal(1), Decimal(3)
        g = (Decimal(5).sqrt() - 1) / 2
        for _ in range(200):
            c, d = b - g * (b - a), a + g * (b - a)
            if _mr_h(c) > _mr_h(d):
                b = d
            else:
                a = c
        lam = (a + b) / 2
        return lam, _mr_h(lam)


def _decimal_root(k, lo, hi):
    from decimal import localcontext

    with localcontext() as ctx:
        ctx.prec = 40
        f_lo = _mr_slope(lo, k)
        for _ in range(150):
            mid = (lo + hi) / 2
            if (_mr_slope(mid, k) > 0) == (f_lo > 0):
                lo = mid
            else:
                hi = mid
        return (lo + hi) / 2


def test_the_mooney_rivlin_threshold_is_the_decimal_peak():
    from ogdenfit.laws.mooney_rivlin import BISTABILITY_RATIO

    lam_star, k_star = _decimal_threshold()
    assert float(k_star) == pytest.approx(BISTABILITY_RATIO, rel=1e-15)
    assert float(lam_star) == pytest.approx(1.841, abs=1e-3)


@pytest.mark.parametrize("delta", [1e-3, 1e-5, 1e-6, 3e-7, 1e-7, 1e-8, 1e-9])
def test_narrow_mooney_rivlin_windows_are_found_down_to_the_threshold(delta):
    """Below the threshold the window (narrower than the grid's spacing, 1e-3 of lam, from
    delta ~ 1e-6 on: its width is ~ sqrt(delta)) is found, its ends the decimal roots; a
    ratio the same distance above has none."""
    from decimal import Decimal, localcontext

    lam_star, k_star = _decimal_threshold()
    with localcontext() as ctx:
        ctx.prec = 40
        k = k_star * (1 - Decimal(delta))
        lam_a = _decimal_root(k, Decimal(1), lam_star)
        lam_b = _decimal_root(k, lam_star, Decimal(3))
    c10 = 2e5
    lp = of.Chamber(of.MooneyRivlin(c10=c10, c01=c10 * float(k)), r0=1.0, d0=1.0).limit_points()
    assert lp is not None, f"no window at k*(1 - {delta})"
    # a root's float error is ~ eps / |T''| at the root, and |T''| ~ sqrt(delta) there
    tol = 1e-14 / math.sqrt(delta)
    assert lp.lam_a == pytest.approx(float(lam_a), rel=tol)
    assert lp.lam_b == pytest.approx(float(lam_b), rel=tol)
    assert [e.kind for e in lp.extrema] == ["max", "min"]
    with localcontext() as ctx:
        ctx.prec = 40
        above = float(k_star * (1 + Decimal(delta)))
    assert (
        of.Chamber(of.MooneyRivlin(c10=c10, c01=c10 * above), r0=1.0, d0=1.0).limit_points() is None
    )


def test_narrow_windows_in_a_batch_of_rows():
    """The same search in one batch: rows either side of the threshold."""
    from ogdenfit.laws.mooney_rivlin import BISTABILITY_RATIO

    deltas = np.array([-1e-4, -1e-7, -1e-9, 1e-9, 1e-7, 1e-4])
    rows = np.column_stack([np.full(deltas.size, 1e5), 1e5 * BISTABILITY_RATIO * (1 + deltas)])
    found = tension_extrema(of.MooneyRivlin(c10=1e5, c01=1e4), rows)
    window = found.first_window()
    assert np.isfinite(window[:3]).all()
    assert np.isnan(window[3:]).all()
    assert np.all(window[:3, 0] < window[:3, 2])


class _Dip:
    """A law-like with T' = (lam - c)**2 - eps**2: a maximum at c - eps, a minimum at c + eps
    (a window of width 2 eps), and a lock-up stretch ``lock`` (inf: none)."""

    def __init__(self, c, eps, lock=math.inf):
        self.c, self.eps, self.lock = c, eps, lock

    def tension(self, lam, order=0):
        lam = np.asarray(lam, dtype=float)
        c, e = self.c, self.eps
        if order == 0:
            return (lam - c) ** 3 / 3 - e**2 * lam
        if order == 1:
            return (lam - c) ** 2 - e**2
        return 2 * (lam - c)

    def max_stretch(self, mode="equibiaxial"):
        return self.lock


def _grid(top=DEFAULT_SEARCH_STRETCH):
    from ogdenfit.laws.extrema import GRID_POINTS

    return np.geomspace(1.0, top, GRID_POINTS)


def _roots(dip, **kw):
    found = tension_extrema(dip, **kw)
    return found.lam.tolist(), found.is_max.tolist()


@pytest.mark.parametrize("eps", [1e-4, 1e-6])
def test_a_window_between_two_grid_points_is_found(eps):
    grid = _grid()
    k = int(np.searchsorted(grid, 2.5))
    c = grid[k] + 0.3 * (grid[k + 1] - grid[k])  # the whole window inside one grid interval
    lam, is_max = _roots(_Dip(c, eps))
    assert lam == pytest.approx([c - eps, c + eps], rel=1e-13, abs=0)
    assert is_max == [True, False]


def test_a_window_in_the_first_or_last_grid_interval_is_found():
    """|T'| smallest at the range's end point: the extremum inside the interval before it
    (or after the start) is searched too."""
    grid = _grid()
    c, eps = 1.0 + 0.4 * (grid[1] - 1.0), 1e-5
    assert 1.0 < c - eps and c + eps < grid[1]
    assert _roots(_Dip(c, eps))[0] == pytest.approx([c - eps, c + eps], rel=1e-13, abs=0)
    lock = 3.0  # one row: the grid ends at its own end point, just below lock-up
    upper = 1.0 + (lock - 1.0) * (1.0 - 1e-9)
    grid = _grid(upper)
    c = grid[-2] + 0.6 * (upper - grid[-2])
    assert grid[-2] < c - eps and c + eps < upper
    dip = _Dip(c, eps, lock)
    assert tension_extrema(dip).upper[0] == pytest.approx(upper, rel=1e-15)
    assert _roots(dip)[0] == pytest.approx([c - eps, c + eps], rel=1e-13, abs=0)


class _TwoRows:
    """The search's evaluator for two law-likes as one batch (rows that lock up at different
    stretches: the first row stops short of the grid's end)."""

    def __init__(self, dips):
        self.dips = dips
        self.m = len(dips)

    def lock_stretches(self):
        return np.array([d.lock for d in self.dips])

    def grid_slope(self, grid, rows):
        return np.vstack([d.tension(grid, 1) for d in self.dips[rows]])

    @staticmethod
    def grid_scale(lam):
        return np.ones_like(lam)

    def paired(self, lam, rows, orders):
        return [
            np.array([self.dips[r].tension(x, k) for x, r in zip(lam, rows, strict=True)])
            for k in orders
        ]

    def point_slope(self, lam, rows):
        return tuple(self.paired(lam, rows, (1, 2)))


def test_a_window_after_the_last_grid_point_of_a_row_that_stops_short_is_found():
    from ogdenfit.laws import extrema

    lock = 3.0
    upper = np.array([1.0 + (lock - 1.0) * (1.0 - 1e-9), 10.0])
    grid = _grid(10.0)
    last = grid[np.searchsorted(grid, upper[0], side="right") - 1]
    c, eps = last + 0.4 * (upper[0] - last), 1e-6  # |T'| dips at the last grid point
    assert last < c - eps and c + eps < upper[0]
    ev = _TwoRows([_Dip(c, eps, lock), _Dip(5.0, 0.1)])
    rows, lo, hi, f_lo, f_hi = extrema._brackets(ev, upper, extrema.GRID_POINTS)
    lam = extrema._refine(ev, rows, lo, hi, f_lo, f_hi)
    assert rows.tolist() == [0, 0, 1, 1]
    assert lam.tolist() == pytest.approx([c - eps, c + eps, 4.9, 5.1], rel=1e-13, abs=0)
