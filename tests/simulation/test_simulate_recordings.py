"""The simulator against the independently made synthetic recordings (scipy Radau, rtol 1e-10)."""

import numpy as np
import pytest

import ogdenfit as of
from testkit.recordings import RECORDINGS, truth_chain, truth_of, truth_protocol

NAMES = ["chain2_slow", "chain3_asym", "chain5_slow"]


@pytest.mark.parametrize("name", NAMES)
def test_simulation_reproduces_the_recorded_truth(name):
    truth = truth_of(name)
    chain, proto = truth_chain(truth), truth_protocol(truth)
    tr = of.simulate(chain, proto)
    assert tr.states() == truth["states"]
    got = tr.transitions()
    want = truth["transitions"]
    assert got.chamber.tolist() == [t["chamber"] for t in want]
    # transition times of the lag-derived default tolerance against Radau at rtol 1e-10
    np.testing.assert_allclose(got.time, [t["time_s"] for t in want], rtol=1e-4)
    # the recording scatters around the simulation as its noise model says
    rec = of.load_recording(RECORDINGS / f"{name}.csv")
    f = rec.frame
    sim = tr.at(np.clip(f.time_s.to_numpy(), 0, tr.t_end))
    for i in range(1, chain.n + 1):
        r = sim[f"stretch_{i}"].to_numpy() * 0.01
        sd = np.sqrt(5e-5**2 + (0.005 * r) ** 2) / 0.01
        z = (f[f"stretch_{i}"].to_numpy() - sim[f"stretch_{i}"].to_numpy()) / sd
        # snaps move fast: a frame time error is invisible, so the whole record is ~N(0, 1)
        assert abs(np.mean(z)) < 0.15 and 0.85 < np.std(z) < 1.15, (i, np.mean(z), np.std(z))


@pytest.mark.parametrize("merge", [True, False])
@pytest.mark.parametrize("name", NAMES)
def test_a_loaded_recording_drives_the_simulation(name, merge):
    # of.load_recording's output plugs straight into Protocol.from_recording
    truth = truth_of(name)
    chain = truth_chain(truth)
    rec = of.load_recording(RECORDINGS / f"{name}.csv")
    proto = of.Protocol.from_recording(rec, merge=merge)
    if merge:
        # the recorded inflow is the commanded one: the frames at each pump rate are one
        # segment, and each rate change is the one frame interval that straddles it
        rates = [p["inflow_m3_s"] for p in truth["protocol"]]
        assert len(proto) == 2 * len(rates) - 1
        runs = proto.segments[::2]
        assert [s.rate for s in runs] == pytest.approx(rates, rel=1e-12)
        assert [s.end_rate for s in runs] == pytest.approx(rates, rel=1e-12)
        edges = rec.time[0] + np.cumsum([s.duration for s in proto.segments])
        for k, p in enumerate(truth["protocol"][:-1]):
            assert edges[2 * k] <= p["t1_s"] <= edges[2 * k + 1]
            # ... and the breakpoints are frames
            gap = np.abs(rec.time[:, None] - edges[None, 2 * k : 2 * k + 2]).min(axis=0)
            assert np.all(gap <= 1e-12 * rec.time[-1])
    else:
        assert len(proto) == len(rec) - 1
    tr = of.simulate(chain, proto)
    assert tr.states() == truth["states"]
    assert tr.t_end == pytest.approx(rec.time[-1] - rec.time[0], rel=1e-12)
    # pumped volume: the trapezoid rule on the recorded samples
    assert tr.pumped_volume([tr.t_end])[0] == pytest.approx(
        np.trapezoid(rec.inflow, rec.time), rel=1e-12
    )
    # the interpolation spreads each pump step over the frame gap that straddles it, which
    # moves the pumped volume, hence every later transition, by at most half that gap
    t = rec.time
    gaps = [np.diff(t)[np.searchsorted(t, p["t1_s"]) - 1] for p in truth["protocol"][:-1]]
    shift = 0.5 * sum(gaps)
    want = np.array([x["time_s"] for x in truth["transitions"]])
    got = tr.transitions()
    assert got.chamber.tolist() == [x["chamber"] for x in truth["transitions"]]
    assert np.all(np.abs(got.time.to_numpy() - want) <= shift + 1e-4 * want)
