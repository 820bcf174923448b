"""Benchmark: the transition graph of a chain (issue 13: N = 5 < 1 min, N = 6 < 10 min, 2 cores).

:func:`ogdenfit.transition_graph` simulates, for every one of the 2^N binary states, slow
inflation and slow deflation from that state at rest, with a hold so that each target is
read at rest (two simulations per edge: a search run and the edge's own run, plus the
zero-rate verdict from the Jacobian along the equilibria). Timed here per chain length, with
the median of ``--repeats`` builds per mode:

1. ``serial``: ``workers=1`` (the in-run baseline of the ratio column);
2. ``fork``: ``workers=2, mp_context="fork"`` (a process pool over the source states);
3. ``spawn``: ``workers=2, mp_context="spawn"`` (fresh interpreters: import cost included).

Chains: N identical paper chambers (three-term Ogden, r0 10 mm, d0 0.3 mm; tubes
0.4 m x 1.5 mm; glycerol) at 1e-9 m^3/s, and one unequal chain (c spread over 0 .. 0.3).

``--check`` (on by default outside --tiny) checks the uniform graphs: every edge reproduced
by a plain ``of.simulate`` from another rest state of its source (every chamber on its branch
at 0.3 of the way through its pressure range, not the graph's 0.5), and the paper's rule
(inflation turns the small chamber nearest the pump big, deflation the big one nearest the
pump small) -- written here, not in the package. The three modes must give equal graphs.

Only public API plus ``Trajectory`` methods. Usage::

    python benchmarks/bench_transition_graph.py [--repeats 3] [--n 2 3 4 5 6]
    python benchmarks/bench_transition_graph.py --tiny     # N = 2, 3; one repeat

Prints a Markdown table. Exits 1 on a failed check, unequal graphs, or N = 5 slower than
60 s / N = 6 slower than 600 s in the fastest two-core mode (not in --tiny).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import networkx as nx
import numpy as np
from scipy.optimize import brentq

import ogdenfit as of

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
RATE = 1e-9
LIMITS = {5: 60.0, 6: 600.0}


def make_chain(kind: str, n: int) -> of.Chain:
    """``uniform`` (identical paper chambers) or ``unequal`` (c over 0 .. 0.3) chain."""
    fluid = of.Fluid(1.2, 1260.0)
    tube = of.Tube(0.4, 1.5e-3)
    if kind == "uniform":
        return of.Chain([of.Chamber(LAW, r0=0.01, d0=3e-4)] * n, tubes=tube, fluid=fluid)
    cs = np.linspace(0.0, 0.3, n)
    chambers = [of.Chamber(LAW, r0=0.01, d0=3e-4, c=float(c)) for c in cs]
    return of.Chain(chambers, tubes=tube, fluid=fluid)


def build(chain: of.Chain, mode: str) -> tuple[float, nx.DiGraph]:
    """Wall time (s) and the graph of one build in ``mode``."""
    kw = {"workers": 1} if mode == "serial" else {"workers": 2, "mp_context": mode}
    t0 = time.perf_counter()
    G = of.transition_graph(chain, RATE, **kw)
    return time.perf_counter() - t0, G


def paper_rule(state: str, direction: str) -> str | None:
    bits = list(reversed(state))
    want, new = ("0", "1") if direction == "inflate" else ("1", "0")
    for i, b in enumerate(bits):
        if b == want:
            bits[i] = new
            return "".join(reversed(bits))
    return None


def rest_at(chain: of.Chain, state: str, fraction: float) -> np.ndarray:
    """The benchmark's own rest state (every chamber on its branch at one pressure)."""
    bits = [int(b) for b in reversed(state)]
    lps = chain.limit_points
    lo = max([lps[i].p_b for i in range(chain.n) if bits[i]] + [0.0])
    small = [lps[i].p_a for i in range(chain.n) if not bits[i]]
    hi = min(small) if small else max(lp.p_a for lp in lps)
    p = lo + fraction * (hi - lo)
    out = []
    for ch, b, lp in zip(chain.chambers, bits, lps, strict=True):
        a, z = (lp.lam_b, 50.0) if b else (1.0, lp.lam_a)
        out.append(brentq(lambda x, ch=ch: float(ch.pressure(x)) - p, a, z, xtol=1e-14))
    return np.array(out)


def check(chain: of.Chain, G: nx.DiGraph) -> list[str]:
    """Failures of the paper's rule and of the independent reproduction of every edge."""
    bad = []
    for s in G.nodes:
        for d in ("inflate", "deflate"):
            if G.nodes[s][d] != paper_rule(s, d):
                bad.append(f"{s} {d}: graph {G.nodes[s][d]}, paper {paper_rule(s, d)}")
    for s, t, e in G.edges(data=True):
        q = RATE if e["direction"] == "inflate" else -RATE
        proto = of.Protocol.until_volume(q, e["stop_volume"]) + of.Protocol.hold(e["hold"])
        tr = of.simulate(chain, proto, initial_stretch=rest_at(chain, s, 0.3))
        if tuple(tr.states()) != e["path"] or tr.stopped is not None:
            bad.append(f"{s}->{t}: simulate gives {tr.states()}, graph {e['path']}")
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="N = 2, 3; one repeat (seconds)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--n", type=int, nargs="+", default=[2, 3, 4, 5, 6])
    ap.add_argument("--no-check", action="store_true", help="skip the edge reproduction")
    args = ap.parse_args(argv)
    ns = [2, 3] if args.tiny else args.n
    repeats = 1 if args.tiny else args.repeats
    modes = ("serial", "fork") if args.tiny else ("serial", "fork", "spawn")
    do_check = not args.no_check
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(
        f"# transition_graph ({platform.python_version()}, {os.cpu_count()} cores, "
        f"load {load:.1f}, rate {RATE:g} m^3/s, median of {repeats})\n"
    )
    print("| chain | N | edges | mode | median (s) | x serial | check |")
    print("|---|---|---|---|---|---|---|")
    failed = False
    of.transition_graph(make_chain("uniform", 2), RATE, workers=1)  # warm-up (imports, caches)
    cases = [("uniform", n) for n in ns] + [("unequal", max(ns))]
    for kind, n in cases:
        chain = make_chain(kind, n)
        graphs = {}
        med = {}
        for mode in modes:
            times = []
            for _ in range(repeats):
                dt, G = build(chain, mode)
                times.append(dt)
            med[mode] = statistics.median(times)
            graphs[mode] = G
        G = graphs["serial"]
        same = all(
            nx.utils.graphs_equal(G, g)
            and all(g.edges[s, t] == e for s, t, e in G.edges(data=True))
            for g in graphs.values()
        )
        note = "" if same else "GRAPHS DIFFER"
        if do_check and kind == "uniform":
            bad = check(chain, G)
            note += " ok" if not bad else f" {len(bad)} FAILED: {bad[:3]}"
            failed |= bool(bad)
        failed |= not same
        for mode in modes:
            print(
                f"| {kind} | {n} | {G.number_of_edges()} | {mode} | {med[mode]:.2f} | "
                f"{med[mode] / med['serial']:.2f} | {note.strip()} |"
            )
        two_core = min(med[m] for m in modes if m != "serial")
        if not args.tiny and kind == "uniform" and n in LIMITS and two_core > LIMITS[n]:
            print(f"\nN = {n}: {two_core:.1f} s, above the {LIMITS[n]:.0f} s target")
            failed = True
        sys.stdout.flush()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
