"""The bundled camera-only recording chain3_camera: radius in mm, late camera clock, no pressure.

The data come from scripts/make_synthetic_recordings.py (scipy Radau, not ogdenfit); these tests
check that the file reads as documented and scatters around its truth as its noise model says.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.data import DataError
from testkit.recordings import RECORDINGS, truth_chain, truth_of, truth_protocol

CSV = RECORDINGS / "chain3_camera.csv"


@pytest.fixture(scope="module")
def truth() -> dict:
    return truth_of("chain3_camera")


def test_loads_with_r0_as_a_camera_only_recording(truth) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = of.load_recording(CSV, r0=0.01)
    assert rec.n_chambers == 3 and rec.r0 == (0.01, 0.01, 0.01)
    assert rec.pressure is None and rec.pressure_chambers == ()
    assert len(rec) == truth["sampling"]["rows"]
    assert 2900 <= len(rec) <= 3100
    # camera time: the file starts at 0, the pump had run clock_offset_s by then
    assert rec.time[0] == 0.0 and truth["clock_offset_s"] == 120.0
    t_end = truth["protocol"][-1]["t1_s"] - truth["clock_offset_s"]
    assert rec.time[-1] < t_end
    # radius in mm / r0: the first row is the file's cells divided by 10 mm
    first = np.loadtxt(CSV, delimiter=",", comments="#", skiprows=7, max_rows=1)
    np.testing.assert_allclose(rec.stretch[0], first[2:] / 10.0, rtol=1e-15)
    # the same through the registry, which passes r0 itself
    bundled = of.datasets.load("chain3_camera")
    np.testing.assert_array_equal(bundled.stretch, rec.stretch)


def test_without_r0_the_error_names_the_file_the_column_and_r0() -> None:
    with pytest.raises(DataError, match=r"chain3_camera\.csv.*'radius_1 \[mm\]'.*needs r0"):
        of.load_recording(CSV)


def test_inflow_is_the_commanded_flow_at_the_frames_pump_time(truth) -> None:
    rec = of.load_recording(CSV, r0="10 mm")
    t_pump = rec.time + truth["clock_offset_s"]
    want = np.zeros_like(t_pump)
    for piece in truth["protocol"]:
        want[(t_pump >= piece["t0_s"]) & (t_pump < piece["t1_s"])] = piece["inflow_m3_s"]
    np.testing.assert_array_equal(rec.inflow, want)


def test_truth_is_the_chain3_asym_chain_in_pump_time(truth) -> None:
    asym = json.loads((RECORDINGS / "chain3_asym_truth.json").read_text(encoding="utf-8"))
    for key in ("law", "chambers", "tubes", "fluid", "limit_points", "protocol", "states"):
        assert truth[key] == asym[key], key
    # same solver, same chain: transition times in pump time agree with chain3_asym's
    for mine, theirs in zip(truth["transitions"], asym["transitions"], strict=True):
        assert mine["time_s"] == pytest.approx(theirs["time_s"], rel=1e-9)
        assert mine["camera_time_s"] == mine["time_s"] - truth["clock_offset_s"]
    # near rest at the camera's first frame: the pump had added 120 s x 3e-9 m^3/s
    start = truth["state_at_clock_start"]
    v0 = 4 / 3 * np.pi * 0.01**3
    assert sum(start["volume_m3"]) - 3 * v0 == pytest.approx(120 * 3e-9, rel=1e-8)
    assert all(1.0 < lam < 1.02 for lam in start["stretch"])


def test_radii_scatter_around_the_truth_by_the_stated_1_5_percent(truth) -> None:
    tr = of.simulate(truth_chain(truth), truth_protocol(truth))
    assert tr.states() == truth["states"]
    rec = of.load_recording(CSV, r0=0.01)
    sim = tr.at(rec.time + truth["clock_offset_s"])
    rel = truth["noise"]["radius_rel_sd"]
    assert rel == 0.015
    for i in range(1, 4):
        lam = sim[f"stretch_{i}"].to_numpy()
        z = (rec.stretch[:, i - 1] - lam) / (rel * lam)
        # independent N(0, 1) over ~3000 frames: mean within ~4/sqrt(n), sd within a few %
        assert abs(z.mean()) < 0.1 and 0.93 < z.std() < 1.07, (i, z.mean(), z.std())
