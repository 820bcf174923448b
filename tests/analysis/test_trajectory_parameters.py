"""Free parameters of a trajectory fit: names, internal coordinates, the chain they build,
the (1 + c, viscosity) scale direction (checked against the simulator: the stretches of a
volume-driven chain do not change along it), the pump-volume nuisance, errors."""

import math

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.analysis.trajectory_parameters import parse_free
from ogdenfit.analysis.trajectory_pump import pump_switches


@pytest.fixture(scope="module")
def chain():
    law = of.laws.get("ogden3")
    chambers = [of.Chamber(law, r0=0.01, d0=3e-4, c=c) for c in (0.0, 0.3, 0.1)]
    return of.Chain(chambers, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))


def test_names_and_order(chain):
    pm = parse_free(chain, ["viscosity", "c", "offset"], reference=1, frame_interval=5000.0)
    assert pm.names == ("c2", "c3", "viscosity", "offset")
    pm = parse_free(chain, "c", reference=None, frame_interval=1.0)
    assert pm.names == ("c1", "c2", "c3")
    pm = parse_free(chain, ["radius_2", "c_3"], reference=1, frame_interval=1.0)
    assert pm.names == ("c3", "radius_2")


def test_internal_coordinates_round_trip(chain):
    pm = parse_free(
        chain,
        ["c", "resistance_1", "radius_2", "offset", "mu_1"],
        reference=1,
        frame_interval=5000.0,
    )
    x = np.array([0.3, -0.2, 1.7, 1.2e-3, 120.0, 6.0e5])
    u = pm.internal(x)
    assert u[0] == pytest.approx(math.log(1.3))
    assert u[4] == pytest.approx(120.0 / 5000.0)
    np.testing.assert_allclose(pm.natural(u), x, rtol=1e-14)
    h = 1e-7
    num = (pm.natural(u + h) - pm.natural(u - h)) / (2 * h)
    np.testing.assert_allclose(pm.jacobian(u), num, rtol=1e-6)
    with pytest.raises(ValueError, match=r"c2 must be > -1"):
        pm.internal([-1.0, 0, 1, 1e-3, 0, 6e5])


def test_build_applies_every_kind(chain):
    pm = parse_free(
        chain, ["c", "viscosity", "resistance_1", "offset"], reference=1, frame_interval=1.0
    )
    ch, offset, sw = pm.build(pm.internal([0.5, -0.1, 2.0, 3.0, 42.0]))
    assert [c.c for c in ch.chambers] == pytest.approx([0.0, 0.5, -0.1])
    assert ch.fluid.viscosity == pytest.approx(2.0)
    # resistance factor 3 on tube 1 (carried by its length); R = 8 eta l / (pi a^4)
    assert ch.resistances[0] / chain.resistances[0] == pytest.approx(3.0 * 2.0 / 1.2)
    assert ch.resistances[1] / chain.resistances[1] == pytest.approx(2.0 / 1.2)
    assert offset == 42.0 and sw is None
    np.testing.assert_allclose(pm.chain_values(ch, offset=42.0), [0.5, -0.1, 2.0, 3.0, 42.0])


def test_the_scale_direction_leaves_the_stretches_unchanged(chain):
    """Multiplying every (1 + c_i) and the viscosity by k: the pressures scale by k, the
    flows do not change, so neither do the stretches (simulated, not assumed)."""
    pm = parse_free(chain, ["c", "viscosity"], reference=None, frame_interval=1.0)
    d = pm.scale_direction()
    np.testing.assert_allclose(d, np.ones(4) / 2.0)
    u0 = pm.internal(pm.chain_values())
    a, _, _ = pm.build(u0)
    b, _, _ = pm.build(u0 + 2.0 * math.log(1.5) * d)  # k = 1.5
    assert b.fluid.viscosity == pytest.approx(1.8)
    proto = of.Protocol.steps([(3e-9, 2.5e6), (-3e-9, 2.0e6)])
    ta, tb = of.simulate(a, proto, rtol=1e-9), of.simulate(b, proto, rtol=1e-9)
    ts = np.linspace(0.0, min(ta.t_end, tb.t_end), 400)
    np.testing.assert_allclose(
        a.stretch(ta.volumes_at(ts)), b.stretch(tb.volumes_at(ts)), rtol=1e-5
    )
    assert ta.states() == tb.states()
    # with a reference chamber there is no such direction
    assert (
        parse_free(chain, ["c", "viscosity"], reference=1, frame_interval=1.0).scale_direction()
        is None
    )


def test_pump_volume_puts_every_switch_at_one_fraction_of_its_gap():
    rec = of.datasets.load("chain2_slow")
    sw = pump_switches(rec)
    truth_chain = of.Chain(
        [of.Chamber(of.laws.get("ogden3"), r0=0.01, d0=3e-4)] * 2,
        tubes=of.Tube(0.4, 1.5e-3),
        fluid=of.Fluid(1.2, 1260.0),
    )
    pm = parse_free(truth_chain, "viscosity", reference=1, frame_interval=1.0, switches=sw)
    assert pm.names == ("viscosity", "pump_volume")
    half = pm.params[1].scale
    assert half == pytest.approx(0.5 * sum((s.before - s.after) * (s.high - s.low) for s in sw))
    np.testing.assert_allclose(pm.switch_times(0.0), [0.5 * (s.low + s.high) for s in sw])
    np.testing.assert_allclose(pm.switch_times(half), [s.high for s in sw])
    np.testing.assert_allclose(pm.switch_times(-half), [s.low for s in sw])


def test_errors_name_the_argument(chain):
    with pytest.raises(ValueError, match=r"'visocsity'.*did you mean 'viscosity'"):
        parse_free(chain, ["visocsity"], reference=1, frame_interval=1.0)
    with pytest.raises(ValueError, match=r"'resistance_3', but the chain has tubes 1..2"):
        parse_free(chain, ["resistance_3"], reference=1, frame_interval=1.0)
    with pytest.raises(ValueError, match=r"reference chamber's asymmetry"):
        parse_free(chain, ["c1"], reference=1, frame_interval=1.0)
    with pytest.raises(ValueError, match=r"reference must be a chamber number 1..3"):
        parse_free(chain, ["c"], reference=0, frame_interval=1.0)
    with pytest.raises(ValueError, match=r"tube 1's resistance and radius cannot both"):
        parse_free(chain, ["resistance_1", "radius_1"], reference=1, frame_interval=1.0)
    with pytest.raises(ValueError, match=r"viscosity and every tube's resistance"):
        parse_free(chain, ["viscosity", "radius"], reference=1, frame_interval=1.0)
    mixed = of.Chain(
        [*chain.chambers[:2], of.Chamber(of.laws.get("neo_hookean"), r0=0.01, d0=3e-4)],
        tubes=chain.tubes,
        fluid=chain.fluid,
    )
    with pytest.raises(ValueError, match=r"one law shared by every chamber; chamber 3"):
        parse_free(mixed, ["law"], reference=1, frame_interval=1.0)
