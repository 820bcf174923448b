"""Tubes of tiny resistance: snaps on ~1e-8 s at t ~ 1e7 s, steps below the ulp of the time.

With tubes 1e-6 .. 1e-9 times the paper's resistance the two chambers of the paper's chain
stay at one pressure except during a snap, which lasts far less than a second. The integrator
must then take steps below 1e-13 of the time (the old floor) and even below the unit in the
last place of ``t`` (it carries the time as ``t + t_lo`` and merges steps that share a time
stamp into one node).
"""

import math
import warnings

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.integrate.ivp import StepLog, rodas4_solve
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW

LAW = PAPER_LAW
CH = PAPER_CHAMBER
FLUID = GLYCEROL
LP = CH.limit_points()


def tiny_chain(factor, n=2):
    """The paper's chain with tubes of ``factor`` times the paper's resistance."""
    return of.Chain.uniform(CH, n, of.Tube(0.4, 1.5e-3 * factor**-0.25), FLUID)


def branch_bits(lam):
    """1 on the large branch (beyond lam_B), 0 on the small one (below lam_A), else None."""
    if lam > LP.lam_b:
        return 1
    if lam < LP.lam_a:
        return 0
    return None


@pytest.mark.parametrize(
    ("factor", "rtol"),
    [(1e-6, None), (1e-8, 1e-12), (1e-9, 1e-12)],  # 1e-12 resolves the lag (7.5e-11 of p_A)
)
def test_paper_protocol_through_tiny_tubes(factor, rtol):
    pytest.importorskip("numba")
    chain = tiny_chain(factor)
    proto = of.Protocol.inflate_hold_deflate(chain, rate=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tr = of.simulate(chain, proto, jit=True, rtol=rtol)
    assert tr.stopped is None
    assert tr.states() == ["00", "01", "11", "10", "00"]
    assert tr.volume_error < 1e-10
    t = tr._dense.t
    assert np.all(np.diff(t) > 0)
    # the snaps needed steps below the old floor of 1e-13 of the time
    assert np.min(np.diff(t) / t[1:]) < 1e-13
    # equal pressures wherever the chain is stable: the tube's lag q R is 2.4e-4 Pa or less
    # (1.5e-8 of p_A; relaxations after a snap a few times that), far below the 1.5 % of p_A
    # (240 Pa) through the paper's tube
    times = np.linspace(0.0, tr.t_end, 4001)
    unstable = tr.unstable_intervals
    keep = np.array([not any(a - 1.0 <= x <= b + 1.0 for a, b in unstable) for x in times])
    frame = tr.at(times[keep])
    lam = frame[["stretch_1", "stretch_2"]].to_numpy()
    p = np.column_stack([CH.pressure(lam[:, 0]), CH.pressure(lam[:, 1])])  # the law's own
    assert np.max(np.abs(p[:, 0] - p[:, 1])) < 1e-6 * LP.p_a
    # and the states are the branches the chambers are on, at one pressure
    labels = frame.state.to_numpy()
    checked = 0
    for row, (l1, l2) in enumerate(lam):
        b1, b2 = branch_bits(l1), branch_bits(l2)
        if b1 is not None and b2 is not None:
            assert labels[row] == f"{b2}{b1}"
            checked += 1
    assert checked > 0.9 * len(lam)
    # each unstable episode (a snap) is short: the chain is unstable for a tiny fraction
    # of the protocol (at the paper's resistance the episodes last 3e2 .. 1e5 s)
    assert sum(b - a for a, b in unstable) < 1e-4 * tr.t_end


def test_steps_below_the_ulp_of_the_time_are_merged_into_nodes():
    # the paper protocol at R x 1e-9: the snaps need steps below the ulp of t ~ 6e6 s
    pytest.importorskip("numba")
    chain = tiny_chain(1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tr = of.simulate(chain, of.Protocol.inflate_hold_deflate(chain, rate=1e-9), jit=True)
    s = tr.solver
    merged = s.n_jac - len(tr.pieces) - s.n_steps  # accepted steps that made no node
    assert merged > 0
    d = tr._dense
    assert np.all(np.diff(d.t) > 0)
    chords = np.all(d.h1 == 0.0, axis=1) & np.all(d.h2 == 0.0, axis=1)
    moving = np.any(d.y[1:] != d.y[:-1], axis=1)
    assert np.count_nonzero(chords & moving) > 0  # merged nodes are chords
    assert tr.states() == ["00", "01", "11", "10", "00"]
    assert tr.volume_error < 1e-10


class Growth:
    """y' = a y (a = 1e6 / s): 20 e-folds in 2e-5 s, steps ~1e-8 s."""

    a = 1e6

    def rhs(self, t, y):
        return self.a * y

    def rhs_jac(self, t, y):
        return self.a * y, np.zeros(0), np.array([self.a]), np.zeros(0), math.inf

    def dfdt(self, t):
        return None


@pytest.mark.parametrize("t0", [0.0, 1e10])
def test_numpy_rodas4_steps_below_the_ulp_of_t_reach_the_exact_solution(t0):
    # at t0 = 1e10 s the ulp of t is 1.9e-6 s, the whole interval ~10 ulps: the state must
    # still follow exp(a (t - t0)), as it does from t0 = 0
    span = 2e-5
    t1 = t0 + span
    exact = math.exp(Growth.a * (t1 - t0))  # t1 - t0 is exact (Sterbenz)
    log = StepLog(t=[t0], y=[np.array([1.0])])
    res = rodas4_solve(
        Growth(), t0, t1, np.array([1.0]), rtol=1e-10, atol=np.array([1e-12]), log=log
    )
    assert res.t_end == t1
    assert abs(res.y_end[0] / exact - 1.0) < 1e-8
    t = np.array(log.t)
    assert np.all(np.diff(t) > 0) and t[-1] == t1
    n_accepted = log.n_jac - 1
    if t0 == 0.0:
        assert n_accepted == len(log.t) - 1 > 100  # one node per step
    else:
        assert n_accepted > 10 * (len(log.t) - 1)  # most steps merged
        h1 = np.array(log.h1)
        assert np.all(h1[1:] == 0.0)  # nodes after merged steps: chords


def test_both_kernels_agree_on_a_snap_at_a_large_time():
    # a hold of 1e12 s at rest (the ulp of t is 1.2e-4 s there), then the first snap through
    # tubes of R x 1e-6, whose steps (~1e-2 s) are below the old floor of 1e-13 t = 0.1 s
    pytest.importorskip("numba")
    chain = tiny_chain(1e-6)
    hold, q = 1e12, 1e-9
    proto = of.Protocol.steps([(0.0, hold), (q, 2.5e4), (0.0, 1e3)])
    runs = {}
    for jit in (True, False):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            runs[jit] = of.simulate(chain, proto, jit=jit)
    a, b = runs[True], runs[False]
    assert a.solver.method == "rodas4 (numba)" and b.solver.method == "rodas4 (numpy)"
    assert a.states() == b.states() == ["00", "01"]
    # the same dynamics as without the hold (time-translation invariance): the same snap and
    # end state; a time lost or gained at the ulp of t would pump 1e-13 m^3 (2e-8) more or less
    near = of.simulate(chain, of.Protocol.steps([(q, 2.5e4), (0.0, 1e3)]), jit=True)
    t_near = float(near.transitions().time.iloc[0])
    for tr in (a, b):
        t = tr._dense.t
        assert np.all(np.diff(t) > 0)
        assert np.min(np.diff(t) / t[1:]) < 1e-13  # below the old floor
        # the volume invariant at the nodes: round-off, plus the pump's volume over half an
        # ulp of t (the time stamps are t + t_lo rounded)
        stamp_error = q * np.spacing(tr.t_end) / float(np.sum(chain.volume0))
        assert tr.volume_error < 1e-10 + stamp_error
        t_far = float(tr.transitions().time.iloc[0]) - hold
        assert abs(t_far - t_near) < 2.0  # event location resolves 1e-12 of t (1 s here)
        np.testing.assert_allclose(tr._dense.y[-1], near._dense.y[-1], rtol=1e-9)
