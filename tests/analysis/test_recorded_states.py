"""Reading states from recorded stretches: the simulator's rule, with a confirmation band."""

import numpy as np
import pytest

from ogdenfit.analysis.recorded_states import read_states
from ogdenfit.analysis.transition_match import pair_in_order
from ogdenfit.chamber import LimitPoints

LP = LimitPoints(lam_a=1.4, p_a=1.0, lam_b=4.0, p_b=0.5)
T = np.arange(12.0) * 10.0


def one(y, sd=0.01, margin=3.0, limit=LP):
    return read_states(T[: len(y)], np.asarray(y, float)[:, None], [limit], sd, margin)


def test_a_snap_up_and_down_is_read_with_its_brackets():
    y = [1.0, 1.2, 1.35, 5.0, 6.0, 6.0, 4.5, 1.3, 1.2, 1.1]
    s = one(y)
    assert s.states() == ["0", "1", "0"]
    up, down = s.transitions
    assert (up.direction, up.threshold, up.before, up.after) == (1, "lam_a", 20.0, 30.0)
    # the crossing of lam_A interpolated between 1.35 (t = 20) and 5.0 (t = 30)
    assert up.estimate == pytest.approx(20 + 10 * (1.4 - 1.35) / (5.0 - 1.35))
    assert (down.direction, down.threshold, down.before, down.after) == (-1, "lam_b", 60.0, 70.0)
    assert down.gap == 10.0
    assert s.labels[:, 0].tolist() == [0, 0, 0, 1, 1, 1, 1, 0, 0, 0]


def test_noise_about_a_threshold_does_not_flicker():
    # +-2 sd around lam_A, inside the 3-sd band: no transition
    y = 1.4 + 0.02 * np.array([-1, 1, -1, 1, -1, 1, -1, 1, -1, 1])
    assert one(y).transitions == ()
    # with no margin every raw crossing above counts, and the rule flips the bit up once
    # (falling below lam_A sets it back to 0)
    assert len(one(y, margin=0.0).transitions) == 9


def test_a_frame_inside_the_band_widens_the_bracket():
    # 1.41 is above lam_A but inside the band: the bracket starts at the last frame below it
    y = [1.0, 1.2, 1.41, 5.0, 6.0]
    (up,) = one(y).transitions
    assert (up.before, up.after) == (10.0, 30.0)
    assert 10.0 <= up.estimate <= 20.0  # the last raw crossing is between 1.2 and 1.41


def test_a_continuous_passage_through_the_window():
    # rising past lam_A -> 1, on past lam_B (already 1), back below lam_B -> 0, below lam_A
    y = [1.0, 1.5, 2.5, 3.5, 4.5, 3.5, 2.5, 1.5, 1.0]
    s = one(y)
    assert [(t.direction, t.threshold) for t in s.transitions] == [(1, "lam_a"), (-1, "lam_b")]
    assert s.states() == ["0", "1", "0"]


def test_a_chamber_that_enters_the_window_and_returns():
    y = [1.0, 1.5, 1.6, 1.5, 1.0]  # rose past lam_A (1), fell below it again (0)
    assert [(t.direction, t.threshold) for t in one(y).transitions] == [
        (1, "lam_a"),
        (-1, "lam_a"),
    ]


def test_initial_labels_follow_the_simulator():
    # in the window, nearer lam_B in log-stretch: came from the big branch -> 0
    assert one([3.5, 3.5, 3.5]).initial == (0,)
    assert one([1.5, 1.5, 1.5]).initial == (1,)
    assert one([5.0, 5.0]).initial == (1,)


def test_monotone_and_no_minimum_chambers():
    assert one([1.0, 3.0, 9.0], limit=None).states() == ["0"]
    lp = LimitPoints(lam_a=1.4, p_a=1.0, lam_b=None, p_b=None)
    assert one([1.0, 3.0, 9.0], limit=lp).states() == ["0", "1"]


def test_nan_frames_are_skipped():
    y = [1.0, 1.2, np.nan, 5.0, 6.0]
    (up,) = one(y).transitions
    assert (up.before, up.after, up.frame_before, up.frame_after) == (10.0, 30.0, 1, 3)


def test_two_chambers_ordered_by_their_estimates():
    t = np.arange(6.0)
    lam = np.array([[1, 1], [1, 1.2], [5, 1.3], [5, 5], [5, 5], [5, 5]], float)
    s = read_states(t, lam, [LP, LP], 0.01)
    assert s.states() == ["00", "01", "11"]


def test_bad_arguments():
    with pytest.raises(ValueError, match="limit_points has 2 entries for 1 chambers"):
        read_states(T[:3], np.ones((3, 1)), [LP, LP], 0.01)
    with pytest.raises(ValueError, match="margin"):
        one([1.0, 1.0], margin=-1)


def test_pairing_in_order_by_chamber_and_direction():
    sim = [(1, 1, 10.0), (2, 1, 20.0), (1, -1, 30.0)]
    rec = [(2, 1, 21.0), (1, 1, 11.0)]
    assert pair_in_order(sim, rec) == [(0, 1), (1, 0), (2, None)]
    # an extra recorded rise of chamber 1 pairs with the nearer simulated one
    rec2 = [(1, 1, 2.0), (1, 1, 29.0)]
    sim2 = [(1, 1, 30.0)]
    assert pair_in_order(sim2, rec2) == [(None, 0), (0, 1)]
