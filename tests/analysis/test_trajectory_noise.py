"""Noise levels of a trajectory fit: the neighbour-difference estimate recovers a known
floor-plus-relative sd on a smooth synthetic signal; given levels are checked."""

import numpy as np
import pytest

from ogdenfit.analysis.trajectory_noise import estimate_noise, noise_levels


class Rec:
    """The attributes of a Recording that the noise estimate reads."""

    def __init__(self, t, lam, p=None):
        self.time, self.stretch, self.pressure = t, lam, p
        self.n_chambers = lam.shape[1]

    def __len__(self):
        return self.time.size


def synthetic(a, b, m=4000, seed=1):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.gamma(4.0, 1.0, m))
    x = 1.0 + 11.0 * (t / t[-1]) ** 2  # stretch 1..12, smooth on the frame scale
    sd = np.sqrt(a**2 + (b * x) ** 2)
    return t, x + sd * rng.standard_normal(m), sd


def test_floor_and_relative_part_recovered():
    """sd = sqrt(0.005^2 + (0.005 x)^2), the bundled recordings' stretch noise: the
    estimate is within 10 % at stretch 1 (the floor matters) and at 12."""
    t, x, sd = synthetic(0.005, 0.005)
    lv = estimate_noise(Rec(t, x[:, None]))
    got = lv.stretch[:, 0]
    for k in (0, len(t) - 1):
        assert got[k] == pytest.approx(sd[k], rel=0.1)
    a, b = lv.model["stretch"][0]
    assert a == pytest.approx(0.005, rel=0.3)
    assert b == pytest.approx(0.005, rel=0.1)


def test_given_levels_and_their_errors():
    t, x, _ = synthetic(0.005, 0.005, m=200)
    rec = Rec(t, np.column_stack([x, x]))
    lv = noise_levels(rec, [0.01, 0.02])
    assert lv.stretch.shape == (200, 2)
    assert np.all(lv.stretch[:, 1] == 0.02)
    with pytest.raises(ValueError, match=r"noise\['stretch'\] must be finite and > 0"):
        noise_levels(rec, 0.0)
    with pytest.raises(ValueError, match=r"one per chamber \(2\)"):
        noise_levels(rec, [0.01, 0.01, 0.01])
    with pytest.raises(ValueError, match=r"noise keys must be"):
        noise_levels(rec, {"stretch": 0.01, "sd": 1})


def test_a_noise_free_recording_asks_for_noise():
    t = np.linspace(0.0, 100.0, 50)
    rec = Rec(t, np.column_stack([1.0 + 0.01 * t]))
    with pytest.raises(ValueError, match=r"looks noise-free; pass noise="):
        estimate_noise(rec)


def test_noise_from_fit_residuals_recovers_the_level_model():
    """Residuals (recorded minus a perfect fit) of sd sqrt(0.002^2 + (0.005 x)^2): the
    floor-plus-relative model is recovered, whatever the frame spacing."""
    from ogdenfit.analysis.trajectory_noise import residual_noise

    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0.0, 1e6, 300))
    x = 1.0 + 11.0 * rng.uniform(size=300)
    sd = np.sqrt(0.002**2 + (0.005 * x) ** 2)
    e = sd * rng.standard_normal(300)
    lv = residual_noise(Rec(t, (x + e)[:, None]), e[:, None])
    assert lv.source == "fit residuals" and "residuals of a first fit" in lv.describe()
    a, b = lv.model["stretch"][0]
    assert b == pytest.approx(0.005, rel=0.15)
    assert np.median(lv.stretch[:, 0] / sd) == pytest.approx(1.0, abs=0.15)
