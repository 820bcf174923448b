"""Chain, Tube, Fluid and Protocol: physics formulas, resolution of protocols, bad input."""

import math

import numpy as np
import pandas as pd
import pytest

import ogdenfit as of
from ogdenfit.simulation.protocol import Piece
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW
from testkit.paper import TUBE as PAPER_TUBE

LAW = PAPER_LAW
CH = PAPER_CHAMBER
TUBE = PAPER_TUBE
GLY = GLYCEROL


def test_poiseuille_resistance_volume_and_mass():
    # R = 8 eta l / (pi a^4): independent arithmetic for the paper's tube and fluid
    r = TUBE.resistance(GLY)
    assert r == pytest.approx(8 * 1.2 * 0.4 / (math.pi * 1.5e-3**4), rel=1e-14)
    assert r == pytest.approx(2.4146e11, rel=1e-4)
    # the paper's mass-flow resistance: Q = rho q, so R_mass = R / rho
    assert TUBE.mass_resistance(GLY) * 1260.0 == pytest.approx(r, rel=1e-14)
    # halving the radius multiplies the resistance by 16
    assert of.Tube(0.4, 0.75e-3).resistance(GLY) == pytest.approx(16 * r, rel=1e-12)


def test_chain_broadcasts_a_single_tube_and_exposes_scales():
    chain = of.Chain([CH, CH, CH], tubes=TUBE, fluid=GLY)
    assert chain.n == 3 and len(chain.tubes) == 2
    np.testing.assert_allclose(chain.resistances, [TUBE.resistance(GLY)] * 2)
    np.testing.assert_allclose(chain.volume0, [4 / 3 * math.pi * 0.01**3] * 3)
    assert chain.identical_groups == ((0, 1, 2),)
    lam = np.array([1.2, 2.0, 5.0])
    np.testing.assert_allclose(chain.stretch(chain.volume(lam)), lam, rtol=1e-14)
    lp = chain.limit_points[0]
    assert lp is not None and lp.lam_a < lp.lam_b


def test_chain_groups_distinct_chambers():
    asym = of.Chamber(LAW, r0=0.01, d0=3e-4, c=0.3)
    chain = of.Chain([CH, asym, CH], tubes=TUBE, fluid=GLY)
    assert sorted(chain.identical_groups) == [(0, 2), (1,)]


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"chambers": [], "tubes": [], "fluid": GLY}, "chambers"),
        ({"chambers": [CH, "x"], "tubes": [TUBE], "fluid": GLY}, "chambers[1]"),
        ({"chambers": [CH, CH], "tubes": [TUBE, TUBE], "fluid": GLY}, "tubes"),
        ({"chambers": [CH, CH], "tubes": [TUBE], "fluid": None}, "fluid"),
        ({"chambers": [CH, CH], "tubes": [3.0], "fluid": GLY}, "tubes[0]"),
    ],
)
def test_chain_bad_input_names_argument(kwargs, word):
    with pytest.raises(ValueError, match=word.replace("[", r"\[").replace("]", r"\]")):
        of.Chain(**kwargs)


@pytest.mark.parametrize(
    ("factory", "word"),
    [
        (lambda: of.Tube(length=-1, radius=1e-3), "length"),
        (lambda: of.Tube(length=0.4, radius=0.0), "radius"),
        (lambda: of.Fluid(viscosity=float("nan")), "viscosity"),
        (lambda: of.Fluid(viscosity=1.0, density=-2), "density"),
    ],
)
def test_tube_fluid_bad_input(factory, word):
    with pytest.raises(ValueError, match=word):
        factory()


def test_steps_resolve_to_absolute_pieces_and_mass_basis():
    proto = of.Protocol.steps([(1e-8, 100.0), (0.0, 50.0)]) + of.Protocol.steps(
        [(-1.26e-5, 10.0)], basis="mass"
    )
    pieces = proto.resolve(GLY, 1e-5)
    assert [(p.t0, p.t1) for p in pieces] == [(0.0, 100.0), (100.0, 150.0), (150.0, 160.0)]
    assert pieces[0].q0 == 1e-8 and pieces[1].q0 == 0.0
    assert pieces[2].q0 == pytest.approx(-1e-8, rel=1e-14)  # kg/s / rho


def test_until_volume_length_follows_from_the_volume():
    proto = of.Protocol.steps([(2e-8, 100.0)]) + of.Protocol.until_volume(-1e-8, 1.5e-6)
    pieces = proto.resolve(GLY, 1e-6)
    # after the step: 1e-6 + 2e-6 = 3e-6; down to 1.5e-6 at 1e-8 takes 150 s
    assert pieces[1].t1 - pieces[1].t0 == pytest.approx(150.0, rel=1e-12)
    with pytest.raises(ValueError, match="segment 1"):
        (of.Protocol.steps([(2e-8, 100.0)]) + of.Protocol.until_volume(1e-8, 1e-6)).resolve(
            GLY, 1e-6
        )


def test_ramp_piece_integrates_exactly():
    piece = Piece(10.0, 20.0, 1.0, 3.0, 0)
    assert piece.slope == 0.2
    assert piece.inflow(15.0) == pytest.approx(2.0)
    assert piece.volume_in(20.0) == pytest.approx(20.0)  # trapezoid of 1..3 over 10 s


def test_from_recording_makes_one_ramp_per_interval():
    t = np.array([5.0, 6.0, 8.0, 8.5])
    q = np.array([0.0, 1e-8, 1e-8, 0.0])
    pieces = of.Protocol.from_recording(t, q).resolve(GLY, 1e-6)
    assert len(pieces) == 3
    assert pieces[-1].t1 == pytest.approx(3.5)
    assert sum(float(p.volume_in(p.t1)) for p in pieces) == pytest.approx(
        np.trapezoid(q, t), rel=1e-14
    )


def test_from_recording_takes_a_recording_object():
    frame = pd.DataFrame(
        {
            "time_s": [2.0, 3.0, 5.0],
            "inflow_m3_s": [1e-9, 2e-9, 0.0],
            "stretch_1": [1.0, 1.01, 1.02],
            "stretch_2": [1.0, 1.0, 1.01],
        }
    )
    rec = of.Recording(frame)
    a = of.Protocol.from_recording(rec)
    b = of.Protocol.from_recording(rec.time, rec.inflow)
    assert a == b and len(a) == 2
    assert a.resolve(GLY, 1e-6)[-1].t1 == pytest.approx(3.0)
    with pytest.raises(ValueError, match="inflow must not be given"):
        of.Protocol.from_recording(rec, rec.inflow)
    with pytest.raises(ValueError, match="basis must be 'volume'"):
        of.Protocol.from_recording(rec, basis="mass")
    with pytest.raises(ValueError, match="needs a Recording"):
        of.Protocol.from_recording([0.0, 1.0])


@pytest.mark.parametrize(
    ("factory", "word"),
    [
        (lambda: of.Protocol.steps([(1e-8, -5.0)]), "duration"),
        (lambda: of.Protocol.steps([(float("inf"), 5.0)]), "rate"),
        (lambda: of.Protocol.steps([(1e-8,)]), "steps"),
        (lambda: of.Protocol.steps([(1e-8, 1.0)], basis="litres"), "basis"),
        (lambda: of.Protocol.until_volume(0.0, 1e-3), "rate"),
        (lambda: of.Protocol.hold(0.0), "duration"),
        (lambda: of.Protocol.from_recording([0, 1, 1], [0, 0, 0]), "strictly increasing"),
        (lambda: of.Protocol.from_recording([0, 1], [0, np.nan]), "inflow"),
        (lambda: of.Protocol.from_recording([0, 1, 2], [0, 1]), "shape"),
    ],
)
def test_protocol_bad_input(factory, word):
    with pytest.raises(ValueError, match=word):
        factory()


def test_inflate_hold_deflate_targets_pass_the_last_snap():
    chain = of.Chain([CH, CH], tubes=TUBE, fluid=GLY)
    proto = of.Protocol.inflate_hold_deflate(chain, rate=1e-9)
    pieces = proto.resolve(GLY, float(np.sum(chain.volume0)))
    lp = CH.limit_points()
    v_peak = pieces[0].volume_in(pieces[0].t1) + np.sum(chain.volume0)
    # beyond one chamber at lam_A plus one on the big branch at p_A
    assert v_peak > CH.volume0 * (lp.lam_a**3 + 11.0**3)
    assert pieces[1].q0 == 0.0 and pieces[2].q0 == -1e-9
    with pytest.raises(ValueError, match="not bistable"):
        mono = of.Chamber(of.MooneyRivlin(c10=1e5, c01=1e5), r0=0.01, d0=3e-4)
        of.Protocol.inflate_hold_deflate(of.Chain([mono, mono], tubes=TUBE, fluid=GLY))


def test_inflate_hold_deflate_with_a_lock_up_law_stays_below_lock_up():
    # Gent's pressure diverges at lock-up (5.61 here) and the law is undefined beyond: the
    # big-branch stretch at p_A must be bracketed below it (it was searched at 2 lam_B = 6.5)
    gent = of.Chamber(of.Gent(mu=3e5, jm=60.0), r0=0.01, d0=3e-4)
    lock = gent.law.max_stretch()
    lp = gent.limit_points()
    assert lp.lam_b < lock < 2.0 * lp.lam_b  # the case that failed
    chain = of.Chain([gent] * 3, tubes=TUBE, fluid=GLY)
    proto = of.Protocol.inflate_hold_deflate(chain, rate=1e-9)
    pieces = proto.resolve(GLY, float(np.sum(chain.volume0)))
    v_peak = pieces[0].volume_in(pieces[0].t1) + np.sum(chain.volume0)
    # the stretch on the big branch where p = p_A, found independently on a fine grid
    lam = np.linspace(lp.lam_b, lock * (1 - 1e-9), 200001)
    lam_big = lam[np.argmax(gent.pressure(lam) >= lp.p_a)]
    # two chambers there, one at lam_A: the volume the protocol must pass before it holds
    v_last = gent.volume0 * (2 * lam_big**3 + lp.lam_a**3)
    assert v_last < v_peak < 3 * gent.volume0 * lock**3
    tr = of.simulate(chain, proto)
    assert tr.states()[:4] == ["000", "001", "011", "111"]
