"""Quasi-static paths against slow simulations and the fold condition."""

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation.quasi_static_paths import fold_check, quasi_static_path

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])


def chain_of(cs, tubes=None):
    chambers = [of.Chamber(LAW, r0=0.01, d0=3e-4, c=c) for c in cs]
    return of.Chain(chambers, tubes=tubes or of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))


def slow_run(chain, path, rate):
    """Inflate from rest past the last inflation event, deflate back near rest."""
    v0 = float(np.sum(chain.volume0))
    vmax = 1.1 * max(e.loss_volume or e.switch_volume for e in path.events)
    vmin = 1.05 * v0
    prot = of.Protocol.steps([(rate, (vmax - v0) / rate), (-rate, (vmax - vmin) / rate)])
    tr = of.simulate(chain, prot)
    t = tr.transitions()
    vol = np.array([float(np.sum(tr.volumes_at([x])[0])) for x in t.time])
    return tr, vol


@pytest.mark.parametrize(
    ("cs", "states"),
    [
        ((0, 0), ["00", "01", "11", "10", "00"]),
        ((0, 0.3), ["00", "01", "11", "01", "00"]),
        ((0, 0, 0), ["000", "001", "011", "111", "110", "100", "000"]),
        ((0, 0.3, 0), ["000", "001", "101", "111", "101", "100", "000"]),
        ((0.2, 0, 0.1), ["000", "010", "110", "111", "110", "010", "000"]),
    ],
)
def test_states_equal_a_slow_simulation(cs, states):
    chain = chain_of(cs)
    path = quasi_static_path(chain)
    assert path.states == states
    tr, _ = slow_run(chain, path, 1e-9)
    assert tr.states() == states


@pytest.mark.parametrize("cs", [(0, 0), (0, 0.3), (0, 0, 0)])
def test_switch_volumes_converge_with_the_rate(cs):
    chain = chain_of(cs)
    path = quasi_static_path(chain)
    sw = np.array([e.switch_volume for e in path.events])
    err = {}
    for rate in (1e-8, 1e-9):
        _, vol = slow_run(chain, path, rate)
        assert vol.size == sw.size
        err[rate] = np.abs(vol / sw - 1.0)
    # the simulated switches close in on the quasi-static volumes as the rate falls
    assert np.all(err[1e-9] <= err[1e-8] + 1e-5)
    assert np.all(err[1e-9] < 0.5 * err[1e-8] + 1e-4)  # lag ~ rate^(1/2) or faster
    assert np.max(err[1e-9]) < 0.33


def test_snap_kinds_asymmetric_and_loss_volume():
    chain = chain_of((0, 0.3))
    path = quasi_static_path(chain)
    assert [e.kind for e in path.events] == ["continuous", "snap", "snap", "continuous"]
    v0 = float(np.sum(chain.volume0))
    (fold,) = [e for e in path.events if e.kind == "snap" and not e.at_entry]
    # the stable branch ends at an interior fold: sum 1/k = 0 and dV_tot/dp = 0 (FD)
    s, fd = fold_check(chain, fold)
    assert abs(s) < 1e-9 and abs(fd) < 1e-5
    # the simulated chain becomes unstable past that fold, later at the faster rate
    starts = []
    for rate in (1e-8, 1e-9):
        tr, _ = slow_run(chain, path, rate)
        t_down = [a for a, _ in tr.unstable_intervals if tr.inflow_at([a])[0] < 0]
        starts.append(float(np.sum(tr.volumes_at([t_down[0]])[0])))
    e8, e9 = (abs(x / fold.loss_volume - 1.0) for x in starts)
    assert e9 < 0.5 * e8 and e9 < 0.1
    assert fold.loss_volume / v0 == pytest.approx(211.66, rel=1e-3)


def test_pieces_are_stable_by_eigenvalues_and_tube_independent():
    chain = chain_of((0, 0, 0))
    path = quasi_static_path(chain)
    for piece in path.pieces:
        lam = piece.stretches[1:-1:25]
        for row in lam:
            if np.all(np.isfinite(row)):
                st = of.stability(chain, row)
                assert st.stable_by_eigenvalues or st.growth_rate < 1e-9 * abs(st.eigenvalues).max()
    other = chain_of((0, 0, 0), tubes=[of.Tube(0.2, 1.0e-3), of.Tube(0.9, 2.0e-3)])
    p2 = quasi_static_path(other)
    assert p2.states == path.states
    assert np.allclose([e.switch_volume for e in p2.events], [e.switch_volume for e in path.events])


@pytest.mark.parametrize("cs", [(0, 0), (0, 0.3), (0, 0, 0), (0, 0.3, 0), (0.2, 0, 0.1)])
def test_kinds_agree_with_the_graphs_zero_rate_verdict(cs):
    """quasi_static_kind samples the chain's Jacobian along the crossing: independent."""
    from ogdenfit.analysis.state_graph import quasi_static_kind

    chain = chain_of(cs)
    for e in quasi_static_path(chain).events:
        assert e.kind == quasi_static_kind(chain, e.before, e.direction, e.chamber)
