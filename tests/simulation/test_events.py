"""State labels from threshold crossings (ogdenfit.simulation.events)."""

import numpy as np


def test_start_labels_equal_the_thresholds_own_methods():
    # the one-pass Python form against Thresholds.initial_labels / inside (numpy), on random
    # chains with monotone chambers (nan lam_a), lam_A only (nan lam_b) and full windows,
    # stretches below, inside, above and exactly at the thresholds
    from ogdenfit.simulation.events import Thresholds, _start_labels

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
        labels, inside = _start_labels(th, lam)
        assert labels == th.initial_labels(lam)
        assert inside == [bool(x) for x in th.inside(lam)]
