"""Stability suite (fast cases): the default solver on stiff and extreme chains.

Each case asserts physics checked independently of the simulator's own bookkeeping: the total
volume against the initial volume plus the integral of the inflow (computed here from the
protocol's rates), finite output, stretches above the deflation floor, equal pressures after
a long hold (with the equilibrium computed here by root finding), monotone decay of pressure
differences at zero inflow, expected end states and which chamber must snap first. The full
suite with more values and a report is ``benchmarks/stability_suite.py``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

import ogdenfit as of
from ogdenfit.integrate.rodas4 import IntegrationError
from ogdenfit.simulation.driver import ChamberEmptied, simulate
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW

LAW = PAPER_LAW
CH = PAPER_CHAMBER
LP = CH.limit_points()
V0 = CH.volume0
GLY = GLYCEROL
R_PAPER = 8 * 1.2 * 0.4 / (math.pi * 1.5e-3**4)


def tube_for(factor: float) -> of.Tube:
    """A 0.4 m tube whose resistance is ``factor`` times the paper's (R ~ a**-4)."""
    return of.Tube(length=0.4, radius=1.5e-3 * factor**-0.25)


def run(chain, proto, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(chain, proto, **kw)


def columns(frame, prefix: str, n: int) -> np.ndarray:
    return frame[[f"{prefix}_{i + 1}" for i in range(n)]].to_numpy()


def pumped(t: np.ndarray, steps: list[tuple[float, float]]) -> np.ndarray:
    """Integral of a piecewise-constant inflow ``[(rate, duration), ...]`` from 0 to t."""
    out = np.zeros_like(t, dtype=float)
    start = 0.0
    for rate, dur in steps:
        out += rate * np.clip(t - start, 0.0, dur)
        start += dur
    return out


def assert_physical(tr, v_init: float, expected_pumped, tol: float = 1e-10) -> dict:
    """Finite output, stretch > 0 (and above the floor), the volume invariant."""
    f = tr.frame
    n = tr.n
    v = columns(f, "volume", n)
    lam = columns(f, "stretch", n)
    p = columns(f, "pressure", n)
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(p)), "NaN/inf in the trajectory"
    assert np.all(v > 0) and np.all(lam > 0)
    assert lam.min() >= 1.0 - 1e-6, f"stretch {lam.min()} below the deflation floor"
    t = f.time.to_numpy()
    # relative to the largest total volume: round-off accumulates in proportion to it
    total = v.sum(axis=1)
    inv = np.abs(total - (v_init + expected_pumped(t))) / total.max()
    assert inv.max() < tol, f"volume invariant error {inv.max():.3g}"
    return {"t": t, "v": v, "lam": lam, "p": p}


def common_pressure(total_volume: float, n: int) -> float:
    """Pressure of n identical chambers on the small branch holding ``total_volume``."""

    def gap(ps):
        lam = brentq(lambda x: float(CH.pressure(x)) - ps, 1.0, LP.lam_a)
        return n * float(CH.volume(lam)) - total_volume

    return brentq(gap, 1e-9, LP.p_a * (1 - 1e-12))


# ------------------------------------------------------------------ tube resistance, 12 decades
@pytest.mark.parametrize("factor", [1e-6, 1e-4, 1e-2, 1.0, 1e2, 1e4, 1e6])
def test_tube_resistance_from_instant_equalisation_to_decoupled(factor):
    chain = of.Chain([CH, CH], tubes=tube_for(factor), fluid=GLY)
    r = chain.resistances[0]
    steps = [(1e-8, 6e5), (0.0, 2e5)]
    tr = run(chain, of.Protocol.steps(steps))
    d = assert_physical(tr, 2 * V0, lambda t: pumped(t, steps))
    t, v, p = d["t"], d["v"], d["p"]
    hold = t >= 6e5
    dp = np.abs(p[hold, 0] - p[hold, 1])
    k_hold = CH.dpressure_dvolume(d["lam"][hold])
    if np.all(k_hold > 0):
        # zero inflow, both chambers on rising branches throughout the hold:
        # d(p1 - p2)/dt = -(k1 + k2)(p1 - p2)/R, so |p1 - p2| never exceeds its value at
        # the start of the hold (checked on the dense
        # output, which in a step across the stiff transient carries errors of the
        # transient's own size, hence not step by step)
        assert dp.max() <= dp[0] * (1 + 1e-3) + 1e-9 * LP.p_a
    k = np.array([float(CH.dpressure_dvolume(x)) for x in d["lam"][-1]])
    tau = r / k.sum()
    if 30 * tau < 2e5:  # the hold is long enough to equalise
        assert dp[-1] < 1e-6 * LP.p_a
    # the chamber next to the pump snaps first: 00 -> 01
    assert tr.states()[:2] == ["00", "01"]
    if factor <= 1e-2:  # quasi-static: both end on the big branch with equal stretches
        assert tr.states() == ["00", "01", "11"]
        assert d["lam"][-1] == pytest.approx([d["lam"][-1].mean()] * 2, rel=1e-7)
    if factor >= 1e4:
        # nearly decoupled: chamber 2 gets at most the flow max(p1)/R for the whole run
        bound = float(p[:, 0].max()) * t[-1] / r
        assert v[-1, 1] - V0 <= bound * (1 + 1e-6)
        assert tr.states() == ["00", "01"]


# ------------------------------------------------------------------ N from 1 to 200
def test_single_chamber_follows_the_pump_exactly():
    steps = [(3e-8, 1e5), (0.0, 1e5), (-1e-8, 2e5)]
    tr = run(of.Chain([CH]), of.Protocol.steps(steps))
    d = assert_physical(tr, V0, lambda t: pumped(t, steps), tol=1e-12)
    np.testing.assert_allclose(d["v"][:, 0], V0 + pumped(d["t"], steps), rtol=1e-12)
    lam_end = (1.0 + 1e-3 / V0) ** (1 / 3)  # 3e-3 in, 2e-3 out: still on the big branch
    assert d["lam"][-1, 0] == pytest.approx(lam_end, rel=1e-12) and lam_end > LP.lam_b
    assert tr.states() == ["0", "1"]


@pytest.mark.parametrize("n", [2, 10, 50, 200])
def test_long_chain_fills_evenly_below_the_fold(n):
    # inflate to a mean stretch of 1.15 (p = 13 kPa < p_A: one stable equilibrium, all
    # equal), slowly enough that the lag along the chain, q R N / 2, stays ~0.1 kPa, then hold
    # for many equalisation times of the whole chain (diffusion time ~ N^2 R / k)
    lam_mean = 1.15
    vin = n * V0 * (lam_mean**3 - 1.0)
    q = 2e-10 / n
    k0 = float(CH.dpressure_dvolume(lam_mean))
    hold = 20 * n**2 * R_PAPER / k0
    steps = [(q, vin / q), (0.0, hold)]
    chain = of.Chain.uniform(CH, n, tube_for(1.0), GLY)
    tr = run(chain, of.Protocol.steps(steps))
    d = assert_physical(tr, n * V0, lambda t: pumped(t, steps))
    # the equilibrium to what the run's tolerance resolves: the last step of the hold passed
    # the local error test with a relative error up to ~rtol, which bounds the transient it
    # may leave (a relative stretch error rtol moves p by its elasticity d ln p / d ln lam)
    rtol = tr.tolerance.rtol
    np.testing.assert_allclose(d["lam"][-1], lam_mean, rtol=rtol)
    p_star = common_pressure(n * V0 * lam_mean**3, n)
    elasticity = float(CH.dpressure(lam_mean)) * lam_mean / p_star
    np.testing.assert_allclose(d["p"][-1], p_star, rtol=elasticity * rtol)
    assert set(tr.states()) == {"0" * n}
    if n == 2:  # and to 1e-7 when the user asks for rtol 1e-8
        tight = run(chain, of.Protocol.steps(steps), rtol=1e-8)
        lam_end = tight.frame.iloc[-1][["stretch_1", "stretch_2"]].to_numpy(dtype=float)
        np.testing.assert_allclose(lam_end, lam_mean, rtol=1e-7)


def test_n200_paper_protocol_stays_physical():
    chain = of.Chain.uniform(CH, 200, tube_for(1.0), GLY)
    # a few snaps: inflate until about 3 chambers are big, hold, deflate back
    lam_big = brentq(lambda x: float(CH.pressure(x)) - LP.p_a, LP.lam_b, 50.0)
    vin = 3 * V0 * lam_big**3 + 197 * V0 * LP.lam_a**3 - 200 * V0
    q = 2e-10
    steps = [(q, vin / q), (0.0, 1e6), (-q, 0.9 * vin / q)]
    tr = run(chain, of.Protocol.steps(steps))
    d = assert_physical(tr, 200 * V0, lambda t: pumped(t, steps))
    states = tr.states()
    assert len(states) >= 3
    # the chambers fill from the pump end: chamber 1 snaps first
    first = tr.transitions().iloc[0]
    assert first.chamber == 1 and first.to.endswith("1")
    assert d["lam"].max() < 1.2 * lam_big


# ------------------------------------------------------------------ stretches up to 20
def test_stretch_twenty_equilibrium():
    lam_t = 20.0
    vin = 2 * V0 * (lam_t**3 - 1.0)
    steps = [(1e-7, vin / 1e-7), (0.0, 5e6)]
    chain = of.Chain([CH, CH], tubes=tube_for(1e-2), fluid=GLY)
    tr = run(chain, of.Protocol.steps(steps))
    d = assert_physical(tr, 2 * V0, lambda t: pumped(t, steps))
    # beyond lam_B p(lam) rises: one equilibrium with both chambers at stretch 20
    np.testing.assert_allclose(d["lam"][-1], lam_t, rtol=1e-7)
    np.testing.assert_allclose(d["p"][-1], float(CH.pressure(lam_t)), rtol=1e-6)
    assert tr.states()[-1] == "11"


# ------------------------------------------------------------------ Gent near lock-up
@pytest.mark.parametrize("closeness", [0.99, 0.999])
def test_gent_chambers_near_lock_up(closeness):
    gent = of.Chamber(of.Gent(mu=4e5, jm=90.0), r0=0.01, d0=3e-4)
    lock = gent.law.max_stretch("equibiaxial")
    lam_t = closeness * lock
    vin = 2 * gent.volume0 * (lam_t**3 - 1.0)
    q = 1e-7
    steps = [(q, vin / q), (0.0, 1e5)]
    chain = of.Chain([gent, gent], tubes=tube_for(1e-2), fluid=GLY)
    tr = run(chain, of.Protocol.steps(steps))
    v_init = 2 * gent.volume0
    f = tr.frame
    v = columns(f, "volume", 2)
    lam = columns(f, "stretch", 2)
    assert np.all(np.isfinite(v)) and lam.max() < lock
    inv = np.abs(v.sum(axis=1) - v_init - pumped(f.time.to_numpy(), steps)) / v_init
    assert inv.max() < 1e-9
    np.testing.assert_allclose(lam[-1], lam_t, rtol=1e-6)


def test_gent_pushed_past_lock_up_fails_loudly():
    gent = of.Chamber(of.Gent(mu=4e5, jm=90.0), r0=0.01, d0=3e-4)
    lock = gent.law.max_stretch("equibiaxial")
    over = 2 * float(gent.volume(lock)) * 1.05
    chain = of.Chain([gent, gent], tubes=tube_for(1e-2), fluid=GLY)
    with pytest.raises(IntegrationError, match=r"t = ") as info:
        run(chain, of.Protocol.steps([(1e-7, over / 1e-7)]))
    y = info.value.y
    assert np.all(np.isfinite(y)) and np.all(y > 0) and np.all(y < gent.volume(lock))


# ------------------------------------------------------------------ long holds at zero inflow
def test_two_balloons_long_hold_reaches_a_stable_equilibrium():
    # the two-balloon experiment: a small, high-pressure chamber empties into a big one
    lam0 = np.array([1.3, 5.0])
    v_init = float(CH.volume(lam0).sum())
    hold = 1e10
    tr = run(
        of.Chain([CH, CH], tubes=tube_for(1.0), fluid=GLY),
        of.Protocol.hold(hold),
        initial_stretch=lam0,
    )
    d = assert_physical(tr, v_init, lambda t: np.zeros_like(t))
    p = d["p"]
    dp = np.abs(p[:, 0] - p[:, 1])
    assert dp.max() <= dp[0] * (1 + 1e-3) + 1e-9 * LP.p_a
    assert dp[-1] < 1e-8 * LP.p_a
    lam_end = d["lam"][-1]
    assert lam_end[0] < lam0[0] and lam_end[1] > lam0[1]  # the small one shrank
    # stable: dF/dV1 + dF/dV2 > 0 (the paper's eq. 7) at the end state
    k = [float(CH.dpressure_dvolume(x)) for x in lam_end]
    assert k[0] + k[1] > 0
    # and it stays there: the second half of the hold does not move it
    late = d["t"] > hold / 2
    assert np.ptp(d["v"][late], axis=0).max() < 1e-9 * v_init


def test_mixed_state_survives_a_hold_of_1e12_s():
    n = 3
    # '001' lasts from the first snap (total 3 V0 lam_A^3) to the second (chamber 1 big at
    # p_A, two small at lam_A); stop half-way
    lam_big = brentq(lambda x: float(CH.pressure(x)) - LP.p_a, LP.lam_b, 50.0)
    v_snap1 = 3 * V0 * LP.lam_a**3
    v_snap2 = V0 * lam_big**3 + 2 * V0 * LP.lam_a**3
    vin = 0.5 * (v_snap1 + v_snap2) - 3 * V0
    q = 1e-9
    steps = [(q, vin / q), (0.0, 1e12)]
    tr = run(of.Chain.uniform(CH, n, tube_for(1.0), GLY), of.Protocol.steps(steps))
    d = assert_physical(tr, n * V0, lambda t: pumped(t, steps))
    assert tr.states()[-1] == "001"
    assert np.ptp(d["p"][-1]) < 1e-8 * LP.p_a
    assert tr.solver.n_steps < 5000  # a long hold must not cost a step per time scale


# ------------------------------------------------------------------ deflation that empties
def test_deflating_one_chamber_below_its_size_stops_at_the_floor():
    lam0 = 1.3
    v_init = float(CH.volume(lam0))
    q = 1e-9
    steps = [(-q, 2 * (v_init - V0) / q)]  # twice what it holds above V0
    with pytest.warns(RuntimeWarning, match="min_stretch"):
        tr = simulate(of.Chain([CH]), of.Protocol.steps(steps), initial_stretch=lam0)
    assert tr.stopped is not None and tr.stopped.chamber == 1
    assert tr.t_end == pytest.approx((v_init - V0) / q, rel=1e-9)  # exact for N = 1
    d = assert_physical(tr, v_init, lambda t: pumped(t, steps))
    assert d["v"].min() >= V0 * (1 - 1e-9)


def test_deflating_a_chain_never_gives_negative_volumes():
    lam0 = np.array([1.2, 1.3, 4.8])
    v_init = float(CH.volume(lam0).sum())
    q = 5e-9
    steps = [(-q, v_init / q)]  # would remove the whole volume
    chain = of.Chain.uniform(CH, 3, tube_for(1.0), GLY)
    tr = run(chain, of.Protocol.steps(steps), initial_stretch=lam0)
    assert tr.stopped is not None and tr.stopped.chamber == 1  # the pump end empties first
    d = assert_physical(tr, v_init, lambda t: pumped(t, steps))
    assert d["lam"].min() >= 1.0 - 1e-9
    assert tr.t_end < (v_init - 3 * V0) / q
    with pytest.raises(ChamberEmptied) as info:
        run(chain, of.Protocol.steps(steps), initial_stretch=lam0, on_empty="raise")
    assert info.value.t == pytest.approx(tr.t_end, rel=1e-9)
    assert np.all(info.value.y > 0)


# ------------------------------------------------------------------ discontinuous inflow
def test_rapidly_switching_inflow_keeps_the_invariant():
    rng = np.random.default_rng(11)
    n_seg = 1500
    rates = rng.choice([3e-8, -1e-8, 0.0, 1e-7], size=n_seg)
    durs = rng.uniform(1.0, 200.0, size=n_seg)
    steps = [(float(r), float(d)) for r, d in zip(rates, durs, strict=True)]
    # start on the big branch (stable), far above the floor
    lam0 = np.array([5.0, 5.0, 5.0])
    v_init = float(CH.volume(lam0).sum())
    assert v_init + pumped(np.array([durs.sum()]), steps).min() > 3 * V0
    chain = of.Chain.uniform(CH, 3, tube_for(1e-2), GLY)
    tr = run(chain, of.Protocol.steps(steps), initial_stretch=lam0)
    if tr.stopped is None:
        assert tr.t_end == pytest.approx(durs.sum())
    assert_physical(tr, v_init, lambda t: pumped(t, steps))


def test_recorded_noisy_inflow_keeps_the_invariant():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(5.0, 50.0, size=3000))
    t -= t[0]
    q = 2e-8 * np.sign(np.sin(t / 2e3)) + rng.normal(0.0, 5e-9, size=t.size)
    chain = of.Chain.uniform(CH, 2, tube_for(1.0), GLY)
    lam0 = 5.0
    v_init = 2 * float(CH.volume(lam0))
    tr = run(chain, of.Protocol.from_recording(t, q), initial_stretch=lam0)

    def expected(tt):
        # exact integral of the linear interpolant (trapezoids), then the partial interval
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))])
        i = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, t.size - 2)
        dt = tt - t[i]
        slope = (q[i + 1] - q[i]) / (t[i + 1] - t[i])
        return cum[i] + q[i] * dt + 0.5 * slope * dt**2

    assert_physical(tr, v_init, expected)


# ------------------------------------------------------------------ strongly asymmetric
@pytest.mark.parametrize(
    ("chambers", "first"),
    [
        # chamber 1 twice as stiff (c = 1): chamber 2 has the lower p_A and snaps first
        ([of.Chamber(LAW, r0=0.01, d0=3e-4, c=1.0), CH], 2),
        # chamber 2 four times bigger (p_A ~ d0/r0 four times lower): it snaps first
        ([CH, of.Chamber(LAW, r0=0.04, d0=3e-4)], 2),
        # chamber 1 much softer (c = -0.7): it snaps first, the other never reaches its p_A
        ([of.Chamber(LAW, r0=0.01, d0=3e-4, c=-0.7), CH], 1),
    ],
)
def test_strongly_asymmetric_chambers(chambers, first):
    chain = of.Chain(chambers, tubes=tube_for(1.0), fluid=GLY)
    v0 = chain.volume0
    pa = [lp.p_a for lp in chain.limit_points]
    # inflate until the softer chamber must have snapped, then hold
    soft = int(np.argmin(pa))
    stiff = 1 - soft
    lam_s_big = brentq(
        lambda x: float(chambers[soft].pressure(x)) - min(pa) * 0.999,
        chain.limit_points[soft].lam_b,
        50.0,
    )
    lam_k = brentq(
        lambda x: float(chambers[stiff].pressure(x)) - min(pa) * 0.999,
        1.0,
        chain.limit_points[stiff].lam_a,
    )
    vin = 1.02 * (v0[soft] * lam_s_big**3 + v0[stiff] * lam_k**3) - v0.sum()
    q = 1e-9
    steps = [(q, vin / q), (0.0, 1e7)]
    tr = run(chain, of.Protocol.steps(steps))
    d = assert_physical(tr, float(v0.sum()), lambda t: pumped(t, steps))
    tt = tr.transitions()
    assert tt.iloc[0].chamber == first
    # equal pressures after the hold, to what the tolerance resolves: a relative stretch
    # error rtol moves chamber i's pressure by rtol * lam |dp_i/dlam|
    lam_end = d["lam"][-1]
    slope = max(abs(float(ch.dpressure(x))) * x for ch, x in zip(chambers, lam_end, strict=True))
    assert np.ptp(d["p"][-1]) < tr.tolerance.rtol * slope
    # and to 1e-6 p_A when the user asks for rtol 1e-8
    tight = run(chain, of.Protocol.steps(steps), rtol=1e-8)
    p_end = tight.frame.iloc[-1][["pressure_1", "pressure_2"]].to_numpy(dtype=float)
    assert np.ptp(p_end) < 1e-6 * max(pa)
    end = tr.states()[-1]
    assert end[2 - first] == "1" and end[first - 1] == "0"
