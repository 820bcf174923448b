"""Cost of ``ogdenfit.simulate()`` against the chain length N, and where it goes.

Two protocol families, the paper's chamber and tubes (``_cases.py``), default tolerance:

* ``family``: the paper's protocol family ``Protocol.inflate_hold_deflate(chain, 1e-9)``:
  the protocol grows with the chain (inflate until every chamber has snapped, deflate), so
  every chamber snaps twice: 2N snaps;
* ``design``: one protocol for every N, DESIGN.md's ``steps([(1e-8, 6e5), (0, 2e4),
  (-1e-8, 5.99e5)])`` (6e-3 m^3 in and out at ten times the family's rate: mostly
  quasi-static, continuous transitions, few snaps);
* ``family4``: one protocol for every N with snaps in it: the family's protocol of the
  N = 4 chain (inflate at 1e-9 m^3/s until four chambers could have snapped, hold, deflate)
  applied to every chain, so the number of snaps stays about 8 while N grows.

For each N: the whole call (median of repeats), the integration alone
(``Trajectory.solver.wall_time``), the rest (tolerance, event location, checks), the steps,
the snaps, the time per step and chamber, and the time per snap and chamber. Log-log slopes
against N summarise the growth. Runs in one process (the compiled kernel's cache warm);
``--ns`` chooses the chain lengths.

    python benchmarks/bench_scaling.py            # ~2-4 min on the project's 2-core box
    python benchmarks/bench_scaling.py --tiny     # N = 2, 3, one repeat, report to a temp dir

Writes reports/scaling.{md,csv} (``--out``; with ``--tiny`` a temporary directory).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _cases import chain_for, paper_protocol  # noqa: E402

import ogdenfit as of  # noqa: E402
from ogdenfit.core.atomic import write_text_atomic  # noqa: E402

logger = logging.getLogger("bench_scaling")
REPORTS = Path(__file__).resolve().parents[1] / "reports"
FIXED = [(1e-8, 6e5), (0.0, 2e4), (-1e-8, 5.99e5)]


def protocol_for(chain: of.Chain, family: str) -> of.Protocol:
    if family == "family":
        return paper_protocol(chain, "mild")
    if family == "family4":
        return paper_protocol(chain_for(4, "mild"), "mild")
    return of.Protocol.steps(FIXED)


def measure(n: int, family: str, budget: float) -> dict:
    """Median of repeats (as many as fit in ``budget`` s, 1 to 7) of one N and family."""
    chain = chain_for(n, "mild")
    proto = protocol_for(chain, family)
    kw = {"min_stretch": 0.5}  # long chains reach lam = 1 during deflation: see the doc

    def once():
        t0 = time.perf_counter()
        tr = of.simulate(chain, proto, **kw)
        return time.perf_counter() - t0, tr

    wall, tr = once()  # the first call also warms the JIT for this N
    walls, integ = [], []
    spent = 0.0
    while len(walls) < 7 and (not walls or spent + wall < budget):
        w, tr = once()
        walls.append(w)
        integ.append(tr.solver.wall_time)
        spent += w
    tt = tr.transitions()
    snaps = int((tt.kind == "snap").sum()) if len(tt) else 0
    t_med = statistics.median(walls)
    i_med = statistics.median(integ)
    steps = tr.solver.n_steps
    return {
        "family": family,
        "n": n,
        "rtol": tr.tolerance.rtol,
        "repeats": len(walls),
        "time_s": t_med,
        "integration_s": i_med,
        "rest_s": t_med - i_med,
        "steps": steps,
        "snaps": snaps,
        "transitions": len(tt),
        "us_per_step_chamber": i_med / max(steps, 1) / n * 1e6,
        "ms_per_snap_chamber": t_med / max(snaps, 1) / n * 1e3,
        "volume_error": tr.volume_error,
        "plausible": tr.plausible,
        "stopped": "" if tr.stopped is None else f"t={tr.stopped.time:.4g}",
    }


def slope(xs, ys) -> float:
    x, y = np.log(np.asarray(xs, float)), np.log(np.asarray(ys, float))
    return float(np.polyfit(x, y, 1)[0]) if len(xs) >= 2 else math.nan


def markdown(rows: list[dict], header: str) -> str:
    md = [
        "# Cost of simulate() against N",
        "",
        header,
        "",
        "| protocol | N | rtol | time | integration | rest | steps | snaps | "
        "us / (step chamber) | ms / (snap chamber) | invariant |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        md.append(
            f"| {r['family']} | {r['n']} | {r['rtol']:.2g} | {r['time_s'] * 1e3:.4g} ms | "
            f"{r['integration_s'] * 1e3:.4g} ms | {r['rest_s'] * 1e3:.4g} ms | {r['steps']} | "
            f"{r['snaps']} | {r['us_per_step_chamber']:.3g} | {r['ms_per_snap_chamber']:.3g} | "
            f"{r['volume_error']:.1e} |"
        )
    md += ["", "Log-log slopes against N (1 = linear):", ""]
    for fam in dict.fromkeys(r["family"] for r in rows):
        rr = [r for r in rows if r["family"] == fam]
        ns = [r["n"] for r in rr]
        parts = [
            f"time ~ N^{slope(ns, [r['time_s'] for r in rr]):.2f}",
            f"steps ~ N^{slope(ns, [r['steps'] for r in rr]):.2f}",
            f"integration per step ~ N^"
            f"{slope(ns, [r['integration_s'] / r['steps'] for r in rr]):.2f}",
        ]
        if all(r["snaps"] for r in rr):
            parts.append(
                f"time per snap ~ N^{slope(ns, [r['time_s'] / r['snaps'] for r in rr]):.2f}"
            )
        big = [r for r in rr if r["n"] >= 20]
        if len(big) >= 2:
            s_big = slope([r["n"] for r in big], [r["time_s"] for r in big])
            parts.append(f"time for N >= 20 ~ N^{s_big:.2f}")
        md.append(f"- {fam}: " + ", ".join(parts))
    return "\n".join(md) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", default="2,5,10,20,50,100,200")
    ap.add_argument("--families", default="design,family4,family")
    ap.add_argument("--budget", type=float, default=3.0, help="repeat budget per point, s")
    ap.add_argument("--out", default=str(REPORTS / "scaling"))
    ap.add_argument("--tiny", action="store_true", help="N = 2, 3, one repeat; temp output")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.tiny:
        with tempfile.TemporaryDirectory() as tmp:
            return run("2,3", args.families, 0.0, Path(tmp) / "scaling")
    return run(args.ns, args.families, args.budget, Path(args.out))


def run(ns: str, families: str, budget: float, out: Path) -> int:
    """Measure every family and N, write ``out``.{md,csv} and print the table."""
    import numba

    rows = []
    for fam in families.split(","):
        for n in (int(x) for x in ns.split(",")):
            r = measure(n, fam, budget)
            rows.append(r)
            logger.info(
                "%-6s N=%-4d time %.4g s (integration %.4g s) steps %d snaps %d",
                fam,
                n,
                r["time_s"],
                r["integration_s"],
                r["steps"],
                r["snaps"],
            )
    load = os.getloadavg()[0]
    header = (
        f"`python benchmarks/bench_scaling.py` on {os.cpu_count()} cores (load average "
        f"{load:.1f} at the end), numpy {np.__version__}, numba {numba.__version__}, "
        f"ogdenfit {of.__version__}. Medians of up to 7 repeats (1 for runs over "
        f"{budget:g} s). `design`: DESIGN.md's protocol for every N; `family4`: the N = 4 "
        f"chain's protocol of the family for every N; `family`: the paper's protocol family at "
        f"1e-9 m^3/s (2N snaps). `rest` = tolerance, event location and "
        f"checks. min_stretch = 0.5 (long chains reach lam = 1 during the deflation)."
    )
    write_text_atomic(out.with_suffix(".md"), markdown(rows, header))
    keys = list(rows[0])
    csv = [",".join(keys)] + [",".join(str(r[k]) for k in keys) for r in rows]
    write_text_atomic(out.with_suffix(".csv"), "\n".join(csv) + "\n")
    print(markdown(rows, header))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
