"""The transition graph, built from simulation, against facts that do not come from it.

* the paper's rule for identical chambers (Fig. 3e and the text: at slow rates inflation turns
  the small chamber nearest the pump big, deflation the big chamber nearest the pump small),
  written here and nowhere in the package;
* snap or continuous against the quasi-static path: the equilibria with the switching chamber
  on its falling branch and the others on their branches at the same pressure, stable iff
  ``sum 1/k_i < 0`` (one negative ``k = dF/dV``; the paper's eqs. 7-8 and the SI);
* the switch volume tends to the quasi-static fold volume as the rate goes to zero;
* every edge reproduced by a plain ``of.simulate`` from another rest state of its source;
* the c = 0.3 rate threshold: bracketed by plain simulations, and above the rate whose lag
  ``q R`` can make up the chambers' difference of p_B at all.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor

import networkx as nx
import numpy as np
import pytest
from scipy.optimize import brentq

import ogdenfit as of
from ogdenfit.analysis.state_graph import (
    find_edge,
    rate_threshold,
    reachable,
    rest_stretches,
    transition_graph,
)
from ogdenfit.simulation.chain_ode import ChainODE
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW, TUBE, paper_chain

LP = PAPER_CHAMBER.limit_points()
RATE = 1e-9


def paper_rule(state: str, direction: str) -> str | None:
    """Fig. 3e's rule: flip the chamber nearest the pump (rightmost) that can flip."""
    bits = list(reversed(state))  # chamber 1 first
    want, new = ("0", "1") if direction == "inflate" else ("1", "0")
    for i, b in enumerate(bits):
        if b == want:
            bits[i] = new
            return "".join(reversed(bits))
    return None


def branch(ch, p, big):
    lp = ch.limit_points()
    if big:
        return brentq(lambda x: float(ch.pressure(x)) - p, lp.lam_b, 50.0, xtol=1e-14)
    return brentq(lambda x: float(ch.pressure(x)) - p, 1.0, lp.lam_a, xtol=1e-14)


def rest_at(chain, state, fraction):
    """The test's own rest state: every chamber on its branch at one pressure."""
    bits = [int(b) for b in reversed(state)]
    lps = chain.limit_points
    lo = max([lps[i].p_b for i in range(chain.n) if bits[i]] + [0.0])
    small = [lps[i].p_a for i in range(chain.n) if not bits[i]]
    hi = min(small) if small else max(lp.p_a for lp in lps)
    p = lo + fraction * (hi - lo)
    return np.array([branch(ch, p, b) for ch, b in zip(chain.chambers, bits, strict=True)])


@pytest.fixture(scope="module")
def graphs():
    return {n: transition_graph(paper_chain(n), RATE) for n in (2, 3)}


# ------------------------------------------------------------------ the paper's Fig. 3e
@pytest.mark.parametrize("n", [2, 3])
def test_identical_chambers_give_the_papers_graph(graphs, n):
    G = graphs[n]
    states = [format(k, f"0{n}b") for k in range(2**n)]
    assert sorted(G.nodes) == states
    expected = set()
    for s in states:
        for d in ("inflate", "deflate"):
            t = paper_rule(s, d)
            assert G.nodes[s][d] == t, (s, d)
            if t is not None:
                expected.add((s, t))
                e = G.edges[s, t]
                assert e["direction"] == d and e["path"] == (s, t)  # nothing in between
            else:
                assert (s, d) in G.graph["no_edge"]
    assert set(G.edges) == expected
    assert len(expected) == 2 * (2**n - 1)
    assert reachable(G) == set(states)  # the paper: any state from rest
    assert G.graph["rate"] == RATE and G.graph["n"] == n


def _quasi_static_kind(chain, state, direction, chamber):
    """Snap or continuous from the equilibria, by the closed form (the paper's eqs. 7-8 and
    the SI: with one negative k = dF/dV among the chambers, the chain is stable iff
    sum 1/k_i < 0): the switching chamber (0-based) across its falling branch, the others on
    their branches at its pressure."""
    bits = [int(b) for b in reversed(state)]
    lp = chain.limit_points[chamber]
    for lam in np.linspace(lp.lam_a, lp.lam_b, 401)[1:-1]:
        p = float(chain.chambers[chamber].pressure(lam))
        inv = 1.0 / float(chain.chambers[chamber].dpressure_dvolume(lam))
        for i, ch in enumerate(chain.chambers):
            if i != chamber:
                lpi = chain.limit_points[i]
                if not (p > lpi.p_b if bits[i] else p < lpi.p_a):
                    return "snap"  # that chamber's branch ends first: it cannot be followed
                inv += 1.0 / float(ch.dpressure_dvolume(branch(ch, p, bits[i])))
        if inv > 0:
            return "snap"
    return "continuous"


#: where the simulator's kind at 1e-9 m^3/s differs from the zero-rate limit: changes that
#: begin or end next to identical chambers at the same lam_A, where the chain's exchange
#: eigenvalue vanishes and a finite rate lags off the equilibria
RATE_DEPENDENT = {
    ("00", "01"): ("snap", "continuous"),
    ("001", "000"): ("continuous", "snap"),
    ("010", "000"): ("continuous", "snap"),
    ("100", "000"): ("continuous", "snap"),
}


@pytest.mark.parametrize("n", [2, 3])
def test_snaps_are_where_the_quasi_static_path_loses_stability(graphs, n):
    G = graphs[n]
    chain = paper_chain(n)
    for s, t, e in G.edges(data=True):
        qs = _quasi_static_kind(chain, s, e["direction"], e["chamber"] - 1)
        assert e["quasi_static"] == qs, (s, t)
        assert (e["kind"], qs) == RATE_DEPENDENT.get((s, t), (qs, qs)), (s, t)
        if (s, t) in RATE_DEPENDENT and n == 3:
            # a slower pump reaches the limit: the growing mode near lam_A appears
            slow = find_edge(chain, s, e["direction"], 1e-11)
            assert slow.target == t and slow.kind == qs == slow.quasi_static, (s, t)
    # N = 2, zero rate: the second chamber's snap on inflation (01 -> 11, a fold; 10 -> 11)
    # and the symmetric start of deflation (11 -> 10) lose stability (the paper's points b
    # and c); the first chamber leaving 00 is a supercritical pitchfork at lam_1 = lam_2 = lam_A
    if n == 2:
        snaps = {(s, t) for s, t, e in G.edges(data=True) if e["quasi_static"] == "snap"}
        assert snaps == {("01", "11"), ("11", "10"), ("10", "11")}


def test_the_pitchfork_episode_closes_in_on_lam_a_as_the_rate_falls():
    """00 -> 01 for two paper chambers: the equilibria the change passes are stable (the
    exchange eigenvalue of the Jacobian, negative at every point of the quasi-static path,
    vanishes only at lam_1 = lam_2 = lam_A; it is second order in lam_1 - lam_A, so the chain
    follows it slowly), so the simulator's growing mode is a finite-rate effect: its end moves
    towards lam_A as the rate falls (measured lam_1 - lam_A at its end: 0.082, 0.059, 0.035,
    0.020 at 1e-9 ... 1e-12 m^3/s)."""
    chain = paper_chain(2)
    ode = ChainODE(chain)
    for f in np.linspace(0.001, 0.999, 50):
        l1 = LP.lam_a + f * (LP.lam_b - LP.lam_a)
        l2 = branch(PAPER_CHAMBER, float(PAPER_CHAMBER.pressure(l1)), False)
        ev = np.sort(np.linalg.eigvals(ode.jacobian(chain.volume(np.array([l1, l2])))).real)
        assert ev[0] < 0 and abs(ev[1]) < 1e-12 * abs(ev[0])
    ends = []
    for r in (1e-9, 1e-10, 1e-11):
        e = find_edge(chain, "00", "inflate", r)
        tr = of.simulate(chain, e.protocol(), initial_stretch=np.array(e.source_stretch))
        ((_, b),) = tr.unstable_intervals
        ends.append(float(chain.stretch(tr.volumes_at([b]))[0, 0]) - LP.lam_a)
    assert ends[0] > 1.3 * ends[1] > 1.3**2 * ends[2] > 0, ends


def test_switch_volume_tends_to_the_fold_as_the_rate_goes_to_zero():
    chain = paper_chain(2)
    v_a, v_b = float(PAPER_CHAMBER.volume(LP.lam_a)), float(PAPER_CHAMBER.volume(LP.lam_b))
    folds = {("00", "inflate"): 2 * v_a, ("11", "deflate"): 2 * v_b}
    for (s, d), v_fold in folds.items():
        dev = [
            abs(find_edge(chain, s, d, r).switch_volume / v_fold - 1) for r in (1e-9, 1e-10, 1e-11)
        ]
        # the lag delays a fold at a pressure extremum by ~ sqrt(rate): a factor ~3 a decade
        assert dev[0] > 2 * dev[1] > 4 * dev[2], (s, d, dev)
        assert dev[2] < 0.02


# ------------------------------------------------------------------ reproduced by simulate
def _reproduce(chain, G):
    for s, t, e in G.edges(data=True):
        lam = rest_at(chain, s, 0.3)  # not the graph's rest state (it uses 0.5)
        q = G.graph["rate"] if e["direction"] == "inflate" else -G.graph["rate"]
        proto = of.Protocol.until_volume(q, e["stop_volume"]) + of.Protocol.hold(e["hold"])
        tr = of.simulate(chain, proto, initial_stretch=lam)
        assert tr.states()[0] == s and tr.states()[-1] == t, (s, t, tr.states())
        assert tuple(tr.states()) == e["path"]
        assert tr.stopped is None


@pytest.mark.parametrize("n", [2, 3])
def test_every_edge_is_reproduced_from_another_rest_state(graphs, n):
    _reproduce(paper_chain(n), graphs[n])


@pytest.mark.slow
@pytest.mark.parametrize("n", [4, 5])
def test_every_edge_is_reproduced_for_longer_chains(n):
    chain = paper_chain(n)
    G = transition_graph(chain, RATE, workers=1)
    for s in G.nodes:
        for d in ("inflate", "deflate"):
            assert G.nodes[s][d] == paper_rule(s, d), (s, d)
    _reproduce(chain, G)


def test_edges_end_at_rest(graphs):
    for *_, e in graphs[3].edges(data=True):
        assert e["rest_spread"] < 1e-5 * LP.p_a  # the hold leaves no lag behind
        assert e["pumped_volume"] > 0 and e["hold"] > 0
        v0 = graphs[3].graph["volume0"]
        assert e["direction"] != "inflate" or e["stop_volume"] > e["switch_volume"] > v0


# ------------------------------------------------------------------ rest states
def test_rest_stretches_are_stable_equilibria_with_their_label():
    chain = paper_chain(3)
    for k in range(8):
        s = format(k, "03b")
        lam = rest_stretches(chain, s)
        p = PAPER_CHAMBER.pressure(lam)
        assert np.ptp(p) < 1e-9 * LP.p_a
        assert LP.p_b < p[0] < LP.p_a if "1" in s else 0 < p[0] < LP.p_a
        assert np.all(PAPER_CHAMBER.dpressure(lam) > 0)  # no chamber on the falling branch
        bits = [int(b) for b in reversed(s)]
        assert all((x > LP.lam_b) if b else (x < LP.lam_a) for x, b in zip(lam, bits, strict=True))
        np.testing.assert_allclose(lam, rest_at(chain, s, 0.5), rtol=1e-12)


def test_a_combination_without_rest_state_has_no_edge():
    # chamber 2 five times stiffer: its p_B lies above chamber 1's p_A, so "10" (chamber 2 big,
    # chamber 1 small) cannot rest with both chambers on their stable branches
    stiff = of.Chamber(PAPER_LAW, 0.01, 3e-4, c=4.0)
    chain = of.Chain([PAPER_CHAMBER, stiff], TUBE, GLYCEROL)
    assert stiff.limit_points().p_b > LP.p_a
    assert rest_stretches(chain, "10") is None
    e = find_edge(chain, "10", "inflate")
    assert e.target is None and "no rest state" in e.reason


# ------------------------------------------------------------------ rate dependence
def test_the_c03_deflation_rate_threshold():
    """Two paper chambers, chamber 2 with c = 0.3: deflating 11 slowly, chamber 2 (the larger
    p_B) leaves its big branch first (01); fast enough, the lag makes chamber 1 go first (10)."""
    asym = of.Chamber(PAPER_LAW, 0.01, 3e-4, c=0.3)
    chain = of.Chain([PAPER_CHAMBER, asym], TUBE, GLYCEROL)
    p_b1, p_b2 = LP.p_b, asym.limit_points().p_b
    assert p_b2 == pytest.approx(1.3 * p_b1, rel=1e-9)
    th = rate_threshold(chain, "11", "deflate", lo=1e-9, hi=1e-7, rtol=0.01)
    assert (th.target_below, th.target_above) == ("01", "10")
    assert th.below < th.rate < th.above and th.above / th.below <= 1.01
    # chamber 1 goes first only if p_2 - p_1 >= p_B2 - p_B1 when p_1 = p_B1; from rest the
    # pressure difference never exceeds q R (the flow out of chamber 2 is at most q)
    assert th.rate > (p_b2 - p_b1) / chain.resistances[0]
    # plain simulations on either side, from the test's own rest state
    lam = rest_at(chain, "11", 0.3)
    v_end = float(np.sum(chain.volume0)) * 1.2**3
    for rate, first in ((th.below / 1.05, "01"), (th.above * 1.05, "10")):
        tr = of.simulate(chain, of.Protocol.until_volume(-rate, v_end), initial_stretch=lam)
        assert tr.states()[:3] == ["11", first, "00"], rate
    # the state at rest after the hold changes at a higher rate: in between, the chain passes
    # 10 and 00 and settles in 01 during the hold
    th2 = rate_threshold(chain, "11", "deflate", lo=th.above, hi=1e-7, rtol=0.01, on="target")
    assert (th2.target_below, th2.target_above) == ("01", "10")
    mid = find_edge(chain, "11", "deflate", math.sqrt(th.above * th2.below))
    assert mid.path == ("11", "10", "00", "01")
    assert th.rate == pytest.approx(1.975e-8, rel=0.02)  # the values found here (record)
    assert th2.rate == pytest.approx(2.22e-8, rel=0.02)


def test_the_c03_graph_changes_with_the_rate():
    """The paper's point: with c = 0.3, the deflation rate decides between 01 and 10 -- so 10
    is reachable from rest only at a fast pump; every other edge stays."""
    asym = of.Chamber(PAPER_LAW, 0.01, 3e-4, c=0.3)
    chain = of.Chain([PAPER_CHAMBER, asym], TUBE, GLYCEROL)
    slow, fast = transition_graph(chain, 1e-9), transition_graph(chain, 3e-8)
    assert slow.nodes["11"]["deflate"] == "01" and fast.nodes["11"]["deflate"] == "10"
    assert reachable(slow) == {"00", "01", "11"}
    assert reachable(fast) == {"00", "01", "10", "11"}
    for s in ("00", "01", "10"):
        for d in ("inflate", "deflate"):
            assert slow.nodes[s][d] == fast.nodes[s][d], (s, d)
    _reproduce(chain, slow)
    _reproduce(chain, fast)


# (0, 0.3, 0): the identical chambers 1 and 3 share their window for ~2000 s in one edge
# (the simulator's plausibility note); the edge is reproduced all the same
@pytest.mark.filterwarnings("ignore:identical chambers")
@pytest.mark.parametrize("cs", [(0.0, 0.3, 0.0), (0.2, 0.0, 0.1)])
def test_unequal_chambers_snap_as_their_equilibria_say(cs):
    """No two neighbours meet at one limit point, so the simulator's kind at 1e-9 m^3/s is
    the zero-rate verdict of the closed form at every edge; every edge is reproduced."""
    chain = of.Chain([of.Chamber(PAPER_LAW, 0.01, 3e-4, c=c) for c in cs], TUBE, GLYCEROL)
    G = transition_graph(chain, RATE)
    assert G.number_of_edges() == 14
    for s, t, e in G.edges(data=True):
        qs = _quasi_static_kind(chain, s, e["direction"], e["chamber"] - 1)
        assert e["kind"] == e["quasi_static"] == qs, (s, t)
    _reproduce(chain, G)


def test_no_threshold_when_the_target_never_changes():
    assert rate_threshold(paper_chain(2), "01", "inflate", lo=1e-10, hi=1e-9, n_scan=3) is None


# ------------------------------------------------------------------ workers, arguments
def test_workers_give_the_same_graph(graphs):
    G1 = graphs[3]
    with ProcessPoolExecutor(max_workers=2) as pool:
        G2 = transition_graph(paper_chain(3), RATE, executor=pool)
    assert nx.utils.graphs_equal(G1, G2)
    for s, t, e in G1.edges(data=True):
        assert G2.edges[s, t] == e


def test_spawned_workers_give_the_same_graph(graphs):
    G2 = transition_graph(paper_chain(3), RATE, workers=2, mp_context="spawn")
    assert nx.utils.graphs_equal(graphs[3], G2)
    for s, t, e in graphs[3].edges(data=True):
        assert G2.edges[s, t] == e


def test_the_figure_is_laid_out_in_rows_of_big_chambers(graphs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ogdenfit.analysis.state_graph import draw_transition_graph, graph_layout

    G = graphs[3]
    pos = graph_layout(G)
    assert all(pos[s][1] == s.count("1") for s in G.nodes)
    ax = draw_transition_graph(G)
    arrows = [p for p in ax.patches if type(p).__name__ == "FancyArrowPatch"]
    assert len(arrows) == G.number_of_edges()
    dashed = sum(a.get_linestyle() not in ("-", "solid") for a in arrows)
    assert dashed == sum(e["kind"] == "snap" for *_, e in G.edges(data=True))
    plt.close(ax.figure)


def test_states_selects_the_sources():
    G = transition_graph(paper_chain(3), RATE, states=["011"])
    assert len(G.nodes) == 8
    assert set(G.edges) == {("011", "111"), ("011", "010")}


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda c: transition_graph(c, -1e-9), "rate"),
        (lambda c: transition_graph(c, states=["0101"]), "chamber 1 rightmost"),
        (lambda c: find_edge(c, "01", "up"), "direction"),
        (lambda c: find_edge(c, "01", "inflate", margin=1.0), "margin"),
        (lambda c: rate_threshold(c, "11", "deflate", lo=1e-8, hi=1e-9), "hi must be above lo"),
    ],
)
def test_bad_arguments_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call(paper_chain(2))


def test_a_monotone_chamber_is_refused():
    mono = of.Chamber(of.MooneyRivlin(0.2e6, 0.1e6), 0.01, 3e-4)
    assert mono.limit_points() is None
    with pytest.raises(ValueError, match="chamber 2 is not bistable"):
        transition_graph(of.Chain([PAPER_CHAMBER, mono], TUBE, GLYCEROL))


def test_no_edge_reasons():
    G = transition_graph(paper_chain(2), RATE)
    assert "every chamber is big" in G.graph["no_edge"][("11", "inflate")]
    assert "every chamber is small" in G.graph["no_edge"][("00", "deflate")]
    # a fast deflation empties chamber 1 (it lags) before the far chamber leaves its branch
    fast = find_edge(paper_chain(3), "100", "deflate", 3e-8)
    assert fast.target is None and "deflation floor" in fast.reason
    assert math.isnan(fast.stop_volume)
