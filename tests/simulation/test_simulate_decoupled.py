"""Narrow tubes (nearly decoupled chambers) change the N = 2 sequence: physics, not numerics.

Each case is run twice: by ``of.simulate`` and by an independent reference written here with
scipy's Radau at rtol 1e-10 (its own Ogden pressure, Jacobian, threshold events and labels;
nothing of ogdenfit's integrator, ODE or event code). Both must give the same sequence, at
ogdenfit's default tolerance and at a tight one, and the physical mechanism of each regime is
checked on the trajectory.
"""

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

import ogdenfit as of
from testkit.paper import D0, PAPER_ALPHA, PAPER_CHAMBER, PAPER_MU, R0

# the independent reference below writes the paper's law out from its parameters
MU = np.array(PAPER_MU)
ALPHA = np.array(PAPER_ALPHA)
ETA, RHO, LENGTH = 1.2, 1260.0, 0.4
V0 = 4.0 / 3.0 * math.pi * R0**3
CH = PAPER_CHAMBER


def pressure(lam):
    lam = np.asarray(lam, dtype=float)[..., None]
    return 2 * D0 / R0 * np.sum(MU * (lam ** (ALPHA - 3) - lam ** (-2 * ALPHA - 3)), axis=-1)


def dpressure(lam):
    lam = np.asarray(lam, dtype=float)[..., None]
    terms = (ALPHA - 3) * lam ** (ALPHA - 4) + (2 * ALPHA + 3) * lam ** (-2 * ALPHA - 4)
    return 2 * D0 / R0 * np.sum(MU * terms, axis=-1)


LAM_A = brentq(dpressure, 1.05, 2.5)
LAM_B = brentq(dpressure, 2.5, 10.0)
P_A = float(pressure(LAM_A))


def family_pieces(rate=1e-9, hold=2e4):
    """The paper's protocol family (Protocol.inflate_hold_deflate), from its definition: 1.1
    times the largest total volume with chamber 2 not yet big, at the fold just past its
    limit point (chamber 1 big at the pressure of chamber 2)."""

    def total(lam2):
        lam1 = brentq(lambda x: pressure(x) - pressure(lam2), LAM_B, 50.0, xtol=1e-14)
        return V0 * (lam1**3 + lam2**3)

    fold = minimize_scalar(
        lambda x: -total(x), bounds=(LAM_A, LAM_A + 0.1), method="bounded", options={"xatol": 1e-10}
    )
    v_hi = 1.1 * max(-fold.fun, total(LAM_A))
    t1 = (v_hi - 2 * V0) / rate
    t2 = t1 + hold
    return [(0.0, t1, rate), (t1, t2, 0.0), (t2, t2 + (v_hi - 2 * V0 * 1.25**3) / rate, -rate)]


def reference(resistance, pieces):
    """Radau at rtol 1e-10: (states, [(time, chamber)], stop time or None)."""
    g = 1.0 / resistance

    def rhs(t, v, q):
        p = pressure(np.cbrt(v / V0))
        flow = (p[0] - p[1]) * g
        return np.array([q - flow, flow])

    def jac(t, v, q):
        lam = np.cbrt(v / V0)
        k = dpressure(lam) * lam / (3 * v)
        return g * np.array([[-k[0], k[1]], [k[0], -k[1]]])

    events = []
    for j in range(2):
        for th in (LAM_A, LAM_B):
            events.append(lambda t, v, q, j=j, th=th: np.cbrt(v[j] / V0) - th)

    def floor(t, v, q):
        return np.min(v) / V0 - 1.0

    floor.terminal, floor.direction = True, -1
    v, bits, states, trans = np.full(2, V0 * (1 + 1e-12)), [0, 0], ["00"], []
    for t0, t1, q in pieces:
        sol = solve_ivp(
            rhs, (t0, t1), v, "Radau", rtol=1e-10, atol=1e-16, jac=jac, args=(q,),
            events=[*events, floor],
        )  # fmt: skip
        assert sol.status >= 0, sol.message
        hits = sorted(
            (float(te), k // 2, 1 if rhs(te, ye, q)[k // 2] > 0 else 0)
            for k in range(4)
            for te, ye in zip(sol.t_events[k], sol.y_events[k], strict=True)
        )
        for te, j, bit in hits:
            if bits[j] != bit:
                bits[j] = bit
                trans.append((te, j + 1))
                states.append(f"{bits[1]}{bits[0]}")
        v = sol.y[:, -1]
        if sol.status == 1:
            return states, trans, float(sol.t_events[-1][0])
    return states, trans, None


def radius_for(resistance):
    return (8 * ETA * LENGTH / (math.pi * resistance)) ** 0.25


# (R in Pa s/m^3, protocol, expected sequence, does chamber 1 reach its floor)
CASES = {
    "deflation outruns the tube": (10**13.3, "family", ["00", "01", "11", "10"], True),
    "aborted second snap": (10**14.2, "family", ["00", "01", "11", "01", "00"], False),
    "chamber 2 never snaps": (10**14.7, "family", ["00", "01", "00"], False),
    "DESIGN protocol, a = 0.5 mm": (None, "design", ["00", "01", "00"], True),
}


@pytest.mark.parametrize("name", list(CASES))
def test_decoupled_sequences_are_the_physics(name):
    resistance, kind, expected, stops = CASES[name]
    radius = 0.5e-3 if resistance is None else radius_for(resistance)
    chain = of.Chain([CH, CH], tubes=of.Tube(LENGTH, radius), fluid=of.Fluid(ETA, RHO))
    r = float(chain.resistances[0])
    if kind == "family":
        pieces = family_pieces()
        proto = of.Protocol.inflate_hold_deflate(chain)
    else:
        steps = [(1e-8, 6e5), (0.0, 2e4), (-1e-8, 6e5)]
        proto = of.Protocol.steps(steps)
        ends = np.cumsum([d for _, d in steps])
        pieces = [(e - d, e, q) for (q, d), e in zip(steps, ends, strict=True)]
    ref_states, ref_trans, ref_stop = reference(r, pieces)
    assert ref_states == expected
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "simulation stopped", RuntimeWarning)
        default = of.simulate(chain, proto)
        tight = of.simulate(chain, proto, rtol=1e-8)
    for tr in (default, tight):
        assert tr.states() == expected and tr.plausible
        assert tr.transitions().chamber.tolist() == [c for _, c in ref_trans]
        assert (tr.stopped is not None) == stops == (ref_stop is not None)
    np.testing.assert_allclose(tight.transitions().time, [t for t, _ in ref_trans], rtol=1e-7)
    if stops:
        assert tight.stopped.chamber == 1
        assert tight.t_end == pytest.approx(ref_stop, rel=1e-7)

    # the mechanisms, on the trajectory
    f = tight.frame
    trans = tight.transitions()
    q_pump = abs(pieces[-1][2])
    if "11" not in expected:
        # chamber 2 never leaves its small branch: chamber 1, alone under volume control,
        # crosses its bistable window quasi-statically (no snap) and comes back
        assert f.stretch_2.max() < LAM_A
        assert trans.kind.tolist() == ["continuous", "continuous"]
        gain = f.volume_2.max() - V0
        assert gain <= f.pressure_1.max() * tight.t_end / r
    if stops:
        # the tube can return at most p_2 / R to chamber 1, less than the pump withdraws
        last = f.iloc[-1]
        assert last.pressure_2 / r < q_pump and last.stretch_1 == pytest.approx(1.0, abs=1e-9)
    if name == "aborted second snap":
        # chamber 2 began to snap (rose past lam_A) but fell back below lam_A before reaching
        # lam_B: the snap needs fluid through the tube, and the deflation came first
        c2 = trans[trans.chamber == 2]
        assert c2.crossing.tolist() == ["rose past lam_a", "fell below lam_a"]
        between = f[(f.time > c2.time.iloc[0]) & (f.time < c2.time.iloc[1])]
        assert between.stretch_2.max() < LAM_B
