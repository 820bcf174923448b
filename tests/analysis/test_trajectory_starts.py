"""Starting values of a trajectory fit read from the data: recorded snaps (one event per
snap however many frames it spans), the asymmetry factors from the pressures or, without
them, from the quasi-static balance, whatever the chain's own c."""

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.analysis.trajectory_noise import noise_levels
from ogdenfit.analysis.trajectory_parameters import parse_free
from ogdenfit.analysis.trajectory_starts import data_starts, recorded_snaps
from testkit.recordings import truth_of


def rough_chain(truth):
    law = of.laws.from_dict(truth["law"])
    chambers = [of.Chamber(law, r0=c["r0_m"], d0=c["d0_m"], c=0.0) for c in truth["chambers"]]
    tubes = [of.Tube(t["length_m"], t["radius_m"]) for t in truth["tubes"]]
    fluid = of.Fluid(2 * truth["fluid"]["viscosity_Pa_s"], truth["fluid"]["density_kg_m3"])
    return of.Chain(chambers, tubes=tubes, fluid=fluid)


def test_a_snap_over_several_frames_is_one_event():
    rng = np.random.default_rng(3)
    t = np.arange(200.0) * 10.0
    lam = np.ones((200, 2)) * 1.2
    lam[100:, 0] = 4.0  # chamber 1: one jump between frames 99 and 100
    lam[140:, 1] = 2.0  # chamber 2: a snap over three frames, largest jump 142 -> 143
    lam[141, 1], lam[142, 1] = 2.6, 3.0
    lam[143:, 1] = 4.5
    sd = np.full_like(lam, 0.01)
    lam = lam + sd * rng.standard_normal(lam.shape)
    snaps = recorded_snaps(t, lam, sd)
    assert [(c, s) for c, _, s in snaps] == [(1, 1), (2, 1)]
    assert snaps[0][1] == pytest.approx(995.0)
    assert snaps[1][1] == pytest.approx(1425.0)
    assert recorded_snaps(t, np.ones((200, 2)) + sd * rng.standard_normal((200, 2)), sd) == []


@pytest.mark.parametrize(("name", "tol"), [("chain3_asym", 0.005), ("chain3_camera", 0.03)])
def test_c_starts_come_from_the_data_not_the_chain(name, tol):
    """The chain says c = 0 everywhere; the starts find c2 = 0.3, c3 = 0 from the pressures
    (chain3_asym) or the stretches alone (chain3_camera)."""
    truth = truth_of(name)
    rec = of.datasets.load(name)
    chain = rough_chain(truth)
    pm = parse_free(chain, ["c", "viscosity"], reference=1, frame_interval=1.0)
    st = data_starts(pm, rec, noise_levels(rec, None))
    got = dict(zip(pm.names, st.values.tolist(), strict=True))
    assert got["c2"] == pytest.approx(0.3, abs=tol)
    assert got["c3"] == pytest.approx(0.0, abs=tol)
    assert got["viscosity"] > 0
    assert set(st.notes) == set(pm.names)
