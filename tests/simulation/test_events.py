"""State labels from threshold crossings (ogdenfit.simulation.events)."""

import numpy as np


def _labels_reference(a, b, lam):
    """The labelling rule written independently, with numpy masks (the form it had before the
    one-pass version): 0 below lam_A, 1 at or above lam_B, in the window the nearer one."""
    with np.errstate(invalid="ignore"):
        inside = np.isfinite(a) & (lam > a) & (~np.isfinite(b) | (lam < b))
        out = np.isfinite(a) & (lam > a) & (~np.isfinite(b) | (lam >= b))
    for j in np.nonzero(inside & np.isfinite(b))[0]:
        out[j] = np.log(lam[j] / a[j]) < np.log(b[j] / lam[j])
    return [int(x) for x in out], [bool(x) for x in inside]


def test_start_labels_follow_the_rule():
    # random chains with monotone chambers (nan lam_a), lam_A only (nan lam_b) and full
    # windows, stretches below, inside, above and exactly at the thresholds
    from ogdenfit.simulation.events import Thresholds

    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 8))
        a = rng.uniform(1.2, 1.6, n)
        b = a + rng.uniform(0.5, 3.0, n)
        a[rng.random(n) < 0.2] = np.nan
        b[rng.random(n) < 0.2] = np.nan
        lam = rng.uniform(1.0, 5.0, n)
        pick = rng.random(n)
        lam = np.where(pick < 0.1, a, np.where(pick < 0.2, b, lam))
        lam = np.where(np.isnan(lam), 1.3, lam)
        th = Thresholds(a, b)
        labels, inside = th.start(lam)
        assert (labels, inside) == _labels_reference(a, b, lam)
        assert th.initial_labels(lam) == labels
        assert th.inside(lam).tolist() == inside


def test_start_labels_by_hand():
    from ogdenfit.simulation.events import Thresholds

    a = np.array([1.4, 1.4, 1.4, 1.4, np.nan, 1.4])
    th = Thresholds(a, np.array([4.0, 4.0, 4.0, 4.0, 4.0, np.nan]))
    # below lam_A; in the window near lam_A; near lam_B; above lam_B; monotone; lam_A only
    labels, inside = th.start(np.array([1.2, 1.5, 3.9, 4.5, 3.0, 2.0]))
    assert labels == [0, 1, 0, 1, 0, 1]
    assert inside == [False, True, True, False, False, True]
