"""Protocol.from_recording's merge of frame intervals: exact for constant rates, within the
tolerance for a varying inflow, volume kept at every breakpoint, same simulation."""

import json
from pathlib import Path

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation.inflow_merge import ROUNDOFF, merge_ramps
from ogdenfit.simulation.protocol import pumped_volume
from testkit.paper import GLYCEROL, PAPER_CHAMBER, TUBE

RECORDINGS = Path(__file__).resolve().parents[2] / "data" / "recordings"


def frames(n, seed, span=1.0):
    """Irregular frame times from 0 to ``span`` (Gamma gaps, as the bundled recordings)."""
    rng = np.random.default_rng(seed)
    t = np.concatenate(([0.0], np.cumsum(rng.gamma(4.0, 1.0, n - 1))))
    return t * (span / t[-1])


def interpolant_and_volume(t, q):
    """The samples' linear interpolant and its exact integral (trapezoids, then the partial
    interval), as functions of time since t[0]."""
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))))

    def inflow(tt):
        return np.interp(tt + t[0], t, q)

    def volume(tt):
        x = tt + t[0]
        i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.size - 2)
        dt = x - t[i]
        slope = (q[i + 1] - q[i]) / (t[i + 1] - t[i])
        return cum[i] + q[i] * dt + 0.5 * slope * dt**2

    return inflow, volume


def fine_grid(pieces, per_piece=40):
    """Every breakpoint and ``per_piece`` points inside each piece."""
    return np.unique(
        np.concatenate([np.linspace(p.t0, p.t1, per_piece) for p in pieces] + [[pieces[-1].t1]])
    )


def piece_inflow(pieces, tt):
    starts = np.array([p.t0 for p in pieces])
    k = np.clip(np.searchsorted(starts, tt, side="right") - 1, 0, len(pieces) - 1)
    out = np.empty(tt.size)
    for j in np.unique(k):
        out[k == j] = pieces[j].inflow(tt[k == j])
    return out


# ------------------------------------------------------------------ exact merges
def test_constant_rates_merge_into_runs_and_the_straddling_intervals():
    t = frames(4000, 1, span=3e6)
    rates = [3e-9, 0.0, -3e-9, 1e-9]
    change = [0.9e6, 1.0e6, 2.2e6]  # between frames (irregular gaps: never on one)
    q = np.select([t < change[0], t < change[1], t < change[2]], rates[:3], rates[3])
    proto = of.Protocol.from_recording(t, q)
    assert len(proto) == 2 * len(rates) - 1
    segs = proto.segments
    for k, r in enumerate(rates):
        assert segs[2 * k].rate == pytest.approx(r, abs=1e-24)
        assert segs[2 * k].end_rate == pytest.approx(r, abs=1e-24)
    for k in range(len(change)):  # the frame gap that straddles each change, as sampled
        i = int(np.searchsorted(t, change[k]))
        assert segs[2 * k + 1].duration == pytest.approx(t[i] - t[i - 1], rel=1e-12)
        assert (segs[2 * k + 1].rate, segs[2 * k + 1].end_rate) == (rates[k], rates[k + 1])
    # ... with a tolerance of 0 too (equal samples are one line to round-off)
    assert len(of.Protocol.from_recording(t, q, tolerance=0.0)) == len(proto)
    pieces = proto.resolve(GLYCEROL, 1e-5)
    assert pieces[-1].t1 == pytest.approx(t[-1], rel=1e-12)
    assert float(pumped_volume(pieces, np.array([t[-1]]))[0]) == (
        pytest.approx(np.trapezoid(q, t), rel=1e-12)
    )


def test_a_commanded_linear_ramp_is_one_segment():
    t = frames(500, 2, span=1e4) + 50.0
    q = 1e-9 + 3e-13 * (t - 50.0)  # exactly linear in time
    (seg,) = of.Protocol.from_recording(t, q).segments
    assert seg.rate == pytest.approx(q[0], rel=1e-12)
    assert seg.end_rate == pytest.approx(q[-1], rel=1e-12)
    assert seg.duration == pytest.approx(t[-1] - t[0], rel=1e-14)


def test_a_noisy_inflow_keeps_every_frame_and_merge_false_is_the_old_protocol():
    rng = np.random.default_rng(3)
    t = frames(300, 3, span=1e4)
    q = 2e-9 + rng.normal(0.0, 1e-11, t.size)
    merged = of.Protocol.from_recording(t, q)
    plain = of.Protocol.from_recording(t, q, merge=False)
    assert len(plain) == t.size - 1
    want = [(float(q[i]), float(q[i + 1]), float(t[i + 1] - t[i])) for i in range(t.size - 1)]
    assert [(s.rate, s.end_rate, s.duration) for s in plain.segments] == want
    assert merged == plain  # nothing is one line at 1e-9 of max|q|: the same segments


def test_an_all_zero_inflow_is_one_hold():
    t = frames(50, 4, span=100.0)
    (seg,) = of.Protocol.from_recording(t, np.zeros(t.size)).segments
    assert (seg.rate, seg.end_rate) == (0.0, 0.0)
    assert seg.duration == pytest.approx(100.0)


# ------------------------------------------------------------------ within the tolerance
@pytest.mark.parametrize("tolerance", [1e-4, 1e-3, 3e-2])
def test_a_sine_is_simplified_within_the_tolerance_with_its_volume(tolerance):
    t = frames(3000, 5, span=2e6) + 1e5
    q = 3e-9 * np.sin(2 * np.pi * 1.5 * (t - t[0]) / 2e6) + 5e-10
    proto = of.Protocol.from_recording(t, q, tolerance=tolerance)
    eps = tolerance * np.max(np.abs(q))
    # a run of length h of a curve with curvature q'' is off its volume-shifted chord by
    # up to (2/3) |q''| h^2 / 8, so the fewest runs are about the integral of
    # sqrt(|q''| / (12 eps)) dt; the Douglas-Peucker split may need up to twice as many
    tt = np.linspace(t[0], t[-1], 20001)
    curv = 3e-9 * (2 * np.pi * 1.5 / 2e6) ** 2 * np.abs(np.sin(2 * np.pi * 1.5 * (tt - t[0]) / 2e6))
    fewest = np.trapezoid(np.sqrt(curv / (12 * tolerance * np.max(np.abs(q)))), tt)
    assert len(proto) <= 2 * fewest + 10
    assert len(proto) < t.size / 8
    pieces = proto.resolve(GLYCEROL, 1e-5)
    inflow, volume = interpolant_and_volume(t, q)
    tt = np.unique(np.concatenate([fine_grid(pieces), t - t[0]]))
    tt = tt[tt <= t[-1] - t[0]]
    dev = np.abs(piece_inflow(pieces, tt) - inflow(tt))
    assert dev.max() <= eps * (1 + 1e-9) + ROUNDOFF * np.max(np.abs(q))
    assert dev.max() > 0.2 * eps  # the bound is used, not a much smaller one
    # the pumped volume: the trapezoid rule at every kept breakpoint, within eps * run / 2
    # inside a run
    pumped = pumped_volume(pieces, tt)
    scale = np.max(np.abs(q)) * (t[-1] - t[0])
    breaks = np.array([p.t0 for p in pieces] + [pieces[-1].t1])
    np.testing.assert_allclose(pumped_volume(pieces, breaks), volume(breaks), atol=1e-12 * scale)
    starts = np.array([p.t0 for p in pieces])
    k = np.clip(np.searchsorted(starts, tt, side="right") - 1, 0, len(pieces) - 1)
    inside = np.minimum(tt - starts[k], np.array([pieces[j].t1 for j in k]) - tt)
    assert np.all(np.abs(pumped - volume(tt)) <= eps * inside + 1e-12 * scale)


def test_random_walks_stay_within_the_tolerance():
    # no structure to exploit: the guarantee holds for any inflow, forced breakpoints too
    rng = np.random.default_rng(6)
    for trial in range(30):
        n = int(rng.integers(3, 400))
        t = np.cumsum(rng.uniform(0.1, 5.0, n))
        q = np.cumsum(rng.normal(0.0, 1.0, n)) * (rng.random(n) < 0.7)
        tol = float(10 ** rng.uniform(-3, -0.5))
        kept, start, end = merge_ramps(t, q, tol * np.max(np.abs(q)))
        assert kept[0] == 0 and kept[-1] == n - 1 and np.all(np.diff(kept) > 0)
        for j, (a, b) in enumerate(zip(kept[:-1], kept[1:], strict=True)):
            line = start[j] + (end[j] - start[j]) * (t[a : b + 1] - t[a]) / (t[b] - t[a])
            err = np.max(np.abs(line - q[a : b + 1]))
            assert err <= tol * np.max(np.abs(q)) * (1 + 1e-9) + 1e-12, (trial, j)
            vol = 0.5 * (start[j] + end[j]) * (t[b] - t[a])
            assert vol == pytest.approx(np.trapezoid(q[a : b + 1], t[a : b + 1]), abs=1e-9)


def test_from_recording_checks_tolerance_and_names_the_time_of_a_bad_inflow():
    with pytest.raises(ValueError, match="tolerance must be >= 0"):
        of.Protocol.from_recording([0.0, 1.0], [0.0, 1.0], tolerance=-1e-3)
    with pytest.raises(ValueError, match="tolerance must be finite"):
        of.Protocol.from_recording([0.0, 1.0], [0.0, 1.0], tolerance=float("nan"))
    with pytest.raises(ValueError, match=r"index 2 \(time 7.5 s\)"):
        of.Protocol.from_recording([0.0, 1.0, 7.5], [0.0, 1.0, np.nan])


# ------------------------------------------------------------------ the same simulation
def test_merged_and_frame_by_frame_recordings_simulate_alike():
    # chain3_asym's inflow merges exactly: the two runs differ by integration error only
    truth = json.loads((RECORDINGS / "chain3_asym_truth.json").read_text(encoding="utf-8"))
    law = of.laws.from_dict(truth["law"])
    chain = of.Chain(
        [of.Chamber(law, r0=c["r0_m"], d0=c["d0_m"], c=c["c"]) for c in truth["chambers"]],
        tubes=[of.Tube(t["length_m"], t["radius_m"]) for t in truth["tubes"]],
        fluid=of.Fluid(truth["fluid"]["viscosity_Pa_s"], truth["fluid"]["density_kg_m3"]),
    )
    rec = of.load_recording(RECORDINGS / "chain3_asym.csv")
    a = of.simulate(chain, of.Protocol.from_recording(rec), rtol=1e-8)
    b = of.simulate(chain, of.Protocol.from_recording(rec, merge=False), rtol=1e-8)
    assert a.states() == b.states() == truth["states"]
    ta, tb = a.transitions().time.to_numpy(), b.transitions().time.to_numpy()
    np.testing.assert_allclose(ta, tb, rtol=1e-7)
    grid = np.linspace(0.0, a.t_end, 400)
    np.testing.assert_allclose(a.volumes_at(grid), b.volumes_at(grid), rtol=1e-6)
    assert a.solver.n_steps < b.solver.n_steps / 1.5


def test_a_simplified_sine_moves_the_transitions_by_its_volume_bound():
    chain = of.Chain([PAPER_CHAMBER] * 2, tubes=TUBE, fluid=GLYCEROL)
    t = frames(2400, 7, span=6e6)
    q = 5e-9 * (np.cos(np.pi * t / 6e6) + 0.1)
    tol = 1e-3
    ref = of.simulate(chain, of.Protocol.from_recording(t, q, merge=False), rtol=1e-8)
    proto = of.Protocol.from_recording(t, q, tolerance=tol)
    assert len(proto) < 100
    tr = of.simulate(chain, proto, rtol=1e-8)
    assert tr.states() == ref.states() == ["00", "01", "11"]
    # a slow chain follows its pumped volume: a volume error dV moves a transition by about
    # dV / q; dV is at most eps * (longest run) / 2
    pieces = proto.resolve(GLYCEROL, 1e-5)
    dv = tol * np.max(np.abs(q)) * max(p.t1 - p.t0 for p in pieces) / 2
    t_ref = ref.transitions().time.to_numpy()
    shift = np.abs(tr.transitions().time.to_numpy() - t_ref)
    assert np.all(shift <= dv / np.interp(t_ref, t, q) + 1e-6 * t_ref)
    grid = np.linspace(0.0, ref.t_end, 300)
    total = tr.volumes_at(grid).sum(axis=1) - ref.volumes_at(grid).sum(axis=1)
    assert np.max(np.abs(total)) <= dv * (1 + 1e-6) + 1e-9 * np.sum(chain.volume0)
