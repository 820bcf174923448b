"""The trajectory fit's pump: the recorded inflow as replay builds it, switch times inside
frame gaps, the clock offset; pumped volumes against hand integrals of the recorded rates."""

import numpy as np
import pandas as pd
import pytest

import ogdenfit as of
from ogdenfit.analysis.trajectory_pump import pump_protocol, pump_switches


def pumped(protocol, t):
    """Volume pumped by time ``t`` (exact integral of the ramps)."""
    v, t0 = 0.0, 0.0
    for seg in protocol.segments:
        d = float(seg.duration)
        if t <= t0 + d:
            x = t - t0
            return v + seg.rate * x + 0.5 * (seg.end_rate - seg.rate) * x * x / d
        v += 0.5 * (seg.rate + seg.end_rate) * d
        t0 += d
    return v


@pytest.fixture(scope="module")
def rec():
    return of.datasets.load("chain2_slow")


def test_without_switch_times_the_pump_is_replays(rec):
    # the bundled recording (constant rates) and a smoothly varying inflow, which replay's
    # tolerance merges too: the fit's pump is the protocol replay simulates
    t = np.linspace(0.0, 1e6, 400)
    q = 5e-9 * (np.cos(np.pi * t / t[-1]) + 0.1)
    frame = {"time [s]": t, "inflow [m^3/s]": q, "stretch_1": 1.0, "stretch_2": 1.0}
    cos = of.load_recording(pd.DataFrame(frame), name="cos")
    chamber = of.Chamber(of.laws.get("ogden3"), r0=0.01, d0=3e-4)
    chain = of.Chain([chamber] * 2, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
    for r in (rec, cos):
        assert pump_protocol(r).segments == of.replay(chain, r).protocol.segments
    assert len(pump_protocol(cos)) < len(of.Protocol.from_recording(cos))  # exact: per frame


def test_the_switches_are_the_two_isolated_steps(rec):
    sw = pump_switches(rec)
    t = rec.time - rec.time[0]
    assert [(s.before, s.after) for s in sw] == [(3e-9, 0.0), (0.0, -3e-9)]
    for s in sw:
        assert t[s.frame] == s.low and t[s.frame + 1] == s.high
        assert s.region[0] < s.low < s.high < s.region[1]
    assert sw[0].region[1] == sw[1].region[0]  # the hold run is shared half and half


def test_switch_times_move_exactly_the_volume_they_should(rec):
    sw = pump_switches(rec)
    t = rec.time - rec.time[0]
    base = of.Protocol.from_recording(rec)
    mid = pump_protocol(rec, np.array([0.5 * (s.low + s.high) for s in sw]))
    early = pump_protocol(rec, np.array([s.low for s in sw]))
    assert len(mid) == 3  # inflate, hold, deflate
    for k in (10, sw[0].frame, sw[1].frame + 1, len(t) - 1):
        want = pumped(base, t[k])  # the trapezoid rule on the frames
        assert pumped(mid, t[k]) == pytest.approx(want, rel=1e-12, abs=1e-18)
    # both switches at the start of their gaps: the after-rates over the whole gaps
    shift = sum((s.after - s.before) * 0.5 * (s.high - s.low) for s in sw)
    assert pumped(early, t[-1]) == pytest.approx(pumped(base, t[-1]) + shift, rel=1e-12)


def test_a_clock_offset_shifts_the_pump(rec):
    base = of.Protocol.from_recording(rec)
    q0 = rec.inflow[0]
    late = pump_protocol(rec, offset=120.0)  # the pump ran 120 s before the first frame
    for t in (0.0, 5e4, 3e6):
        assert pumped(late, t + 120.0) == pytest.approx(pumped(base, t) + 120.0 * q0, rel=1e-12)
    early = pump_protocol(rec, offset=-5000.0)  # at rest until 5000 s after the first frame
    for t in (0.0, 5e4, 3e6):
        want = pumped(base, t + 5000.0) - pumped(base, 5000.0)
        assert pumped(early, t) == pytest.approx(want, rel=1e-12)


def test_switch_times_of_the_wrong_shape(rec):
    with pytest.raises(ValueError, match=r"switch_times must hold 2 times"):
        pump_protocol(rec, np.array([1.0]))
