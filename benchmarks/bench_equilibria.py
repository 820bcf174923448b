"""Benchmark: every equilibrium of a closed chain at a total volume (issue 13: N = 8 < 1 s).

:func:`ogdenfit.equilibria` searches all ``3**N`` branch combinations (small, middle, big
per chamber) for equal pressures at the given total volume. Timed here, with the median of
``--repeats`` calls per case (the chain's branch tables are built once per chain and cached,
so the first call is timed separately as "cold"):

1. ``uniform``: N identical paper chambers (three-term Ogden, r0 10 mm, d0 0.3 mm; tubes
   0.4 m x 1.5 mm; glycerol). Permutations of identical chambers are solved once
   (45 of the 6561 combinations for N = 8);
2. ``unequal``: the same law with asymmetries c spread over 0 .. 0.35 and unequal tubes, so
   that every combination is its own problem (the search's worst case).

Total volumes: ``V_tot = x * sum(V0)`` for x in a sweep from just above rest (one state) to
far beyond every chamber's minimum (thousands of equilibria for N = 8). The baseline measured
in the same run is N = 2 of the same chain at the same x; the table gives the ratio.

Only public API (``of.equilibria``, ``of.Chain``, ``of.Chamber``, ...). Usage::

    python benchmarks/bench_equilibria.py [--repeats 7] [--n 2 4 6 8]
    python benchmarks/bench_equilibria.py --tiny     # N = 2, 4; three volumes; 2 repeats

Prints a Markdown table. Exits 1 when an equilibrium's closed-form stability disagrees with
its eigenvalues, or when N = 8's slowest median is above 1 s (not in --tiny).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

import numpy as np

import ogdenfit as of

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
VOLUME_RATIOS = (1.5, 4.0, 30.0, 100.0, 300.0, 500.0, 1000.0, 3000.0)
TINY_RATIOS = (4.0, 100.0, 1000.0)


def make_chain(kind: str, n: int) -> of.Chain:
    """A ``uniform`` or ``unequal`` chain of ``n`` paper-law chambers."""
    fluid = of.Fluid(1.2, 1260.0)
    if kind == "uniform":
        ch = of.Chamber(LAW, r0=0.01, d0=3e-4)
        return of.Chain([ch] * n, tubes=of.Tube(0.4, 1.5e-3), fluid=fluid)
    cs = np.linspace(0.0, 0.35, n)
    chambers = [of.Chamber(LAW, r0=0.01, d0=3e-4, c=float(c)) for c in cs]
    tubes = [of.Tube(0.4, 1.5e-3 * (1.0 + 0.1 * i)) for i in range(n - 1)]
    return of.Chain(chambers, tubes=tubes, fluid=fluid)


def timed(chain: of.Chain, v_tot: float, repeats: int) -> tuple[float, float, tuple]:
    """Cold time, median warm time (s) and the last result."""
    t0 = time.perf_counter()
    eqs = of.equilibria(chain, v_tot)
    cold = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        eqs = of.equilibria(chain, v_tot)
        times.append(time.perf_counter() - t0)
    return cold, statistics.median(times), eqs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--n", type=int, nargs="+", default=[2, 4, 6, 8])
    ap.add_argument("--tiny", action="store_true", help="N = 2, 4, three volumes, 2 repeats")
    args = ap.parse_args(argv)
    ns = [2, 4] if args.tiny else sorted(set(args.n) | {2})
    ratios = TINY_RATIOS if args.tiny else VOLUME_RATIOS
    repeats = 2 if args.tiny else args.repeats
    print(
        f"# of.equilibria, median of {repeats} calls; ogdenfit {of.__version__}, "
        f"python {platform.python_version()}, {platform.machine()}"
    )
    print()
    print(
        "| chain | N | V_tot / sum V0 | equilibria | stable | cold (ms) | median (ms) "
        "| ratio to N = 2 |"
    )
    print("|---|---|---|---|---|---|---|---|")
    ok = True
    worst: dict[tuple[str, int], float] = {}
    for kind in ("uniform", "unequal"):
        base: dict[float, float] = {}
        for n in ns:
            chain = make_chain(kind, n)
            rest = float(np.sum(chain.volume0))
            for x in ratios:
                cold, med, eqs = timed(chain, x * rest, repeats)
                if n == 2:
                    base[x] = med
                agree = all(
                    e.stable
                    == e.stability.stable_by_eigenvalues
                    == e.stability.stable_by_conditions
                    for e in eqs
                )
                ok &= agree
                worst[(kind, n)] = max(worst.get((kind, n), 0.0), med)
                print(
                    f"| {kind} | {n} | {x:g} | {len(eqs)} | {sum(e.stable for e in eqs)} "
                    f"| {1e3 * cold:.3g} | {1e3 * med:.3g} | {med / base[x]:.3g} |"
                )
    print()
    for (kind, n), t in sorted(worst.items()):
        print(f"- {kind} N = {n}: slowest median {1e3 * t:.3g} ms")
    if not ok:
        print("closed-form stability disagrees with the eigenvalues", file=sys.stderr)
        return 1
    slow = [k for k, t in worst.items() if k[1] == 8 and t > 1.0]
    if slow and not args.tiny:
        print(f"N = 8 above 1 s: {slow}", file=sys.stderr)
        return 1
    print("stability checks ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
