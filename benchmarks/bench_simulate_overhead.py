"""What a simulate() call costs besides the physics (issue 17's overhead floors).

Four measurements, each a ratio against a baseline taken in the same run:

1. N = 2, the whole call with the chain built inside it: ``Chain([...])`` + ``simulate()``
   on DESIGN.md's protocol (deflation stopped 1e3 s early, as ``_cases``' ``N2-design``),
   against the integration time of the same calls (``Trajectory.solver.wall_time``).
   Interleaved per repeat; medians. Three cases: the same chain built again at every call
   (equal chains share their derived facts), a new ``c`` at every call (a fit over ``c``: a
   new chain the simulator has not seen, the law's limit points known) and a new law at
   every call (a fit over the law's parameters: the limit-point search runs every time).
   Floor: 1.5x.
2. N = 200, everything that is not integration (set-up, event location, checks, building the
   Trajectory: the call's time less ``solver.wall_time``) as a share of the whole call (the
   median of the per-call shares), on DESIGN.md's protocol, on a slower one and on a short
   one (an inflation to the first snap). Floor: 20 %.
3. A first ``simulate()`` in a new process (numba's on-disk cache warm): ``import ogdenfit``,
   the first call and a second call in the same process, in fresh interpreters (medians);
   beside it the same for a trivial cached numba function (numba's own import and first
   load: the part of a first call no ogdenfit change can remove). Floor: 0.3 s for the
   first call.
4. ``ogdenfit simulate --n 3`` end to end (a fresh process, the console script), against the
   solve time it prints. Floor: 2 s.

Run: ``python benchmarks/bench_simulate_overhead.py`` (about a minute on 2 cores);
``--tiny``: every part once at a small size (N = 20 in part 2, one process per probe, no
warm-up processes: a stale kernel cache is then compiled inside the measurement).
Only public API is used.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
import warnings
from pathlib import Path

import ogdenfit as of

PAPER = dict(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
DESIGN = [(1e-8, 6e5), (0.0, 2e4), (-1e-8, 5.99e5)]
#: slower inflation (a fifth of the rate): a smaller lag, more steps
SLOW = [(2e-9, 2.4e6), (0.0, 2e4), (-2e-9, 2.0e6)]
#: a short run: DESIGN.md's inflation until just past the first snap
SHORT = [(1e-8, 3e5)]


def med(xs: list[float]) -> float:
    return statistics.median(xs)


def build(n: int, law: of.Ogden | None = None, c: float = 0.0) -> of.Chain:
    ch = of.Chamber(of.Ogden(**PAPER) if law is None else law, r0=0.01, d0=3e-4, c=c)
    return of.Chain([ch] * n, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))


# ---------------------------------------------------------------------------- part 1
def part1(repeats: int) -> dict[str, float]:
    proto = of.Protocol.steps(DESIGN)
    of.simulate(build(2), proto)  # load the kernels
    tot, integ, tot_new, integ_new, tot_c, integ_c = [], [], [], [], [], []
    for i in range(repeats):
        t0 = time.perf_counter()
        tr = of.simulate(build(2), proto)
        tot.append(time.perf_counter() - t0)
        integ.append(tr.solver.wall_time)
        t0 = time.perf_counter()
        tr = of.simulate(build(2, c=1e-9 * (i + 1)), proto)
        tot_c.append(time.perf_counter() - t0)
        integ_c.append(tr.solver.wall_time)
        law = of.Ogden(mu=[0.63e6 * (1 + 1e-9 * (i + 1)), 0.0012e6, -0.01e6], alpha=[1.3, 5, -2])
        t0 = time.perf_counter()
        tr = of.simulate(build(2, law), proto)
        tot_new.append(time.perf_counter() - t0)
        integ_new.append(tr.solver.wall_time)
    out = {
        "total_ms": med(tot) * 1e3,
        "integration_ms": med(integ) * 1e3,
        "total_new_law_ms": med(tot_new) * 1e3,
        "integration_new_law_ms": med(integ_new) * 1e3,
        "total_new_c_ms": med(tot_c) * 1e3,
        "integration_new_c_ms": med(integ_c) * 1e3,
        "steps": tr.solver.n_steps,
    }
    out["ratio"] = out["total_ms"] / out["integration_ms"]
    k = tot.index(min(tot))
    out["ratio_fastest_call"] = tot[k] / integ[k]
    out["ratio_new_law"] = out["total_new_law_ms"] / out["integration_new_law_ms"]
    out["ratio_new_c"] = out["total_new_c_ms"] / out["integration_new_c_ms"]
    print(
        f"\n1. N = 2, chain built in the call, DESIGN.md protocol ({out['steps']} steps), "
        f"median of {repeats} interleaved\n"
        "| case | whole call | integration | ratio (floor 1.5x) |\n|---|---:|---:|---:|\n"
        f"| the same chain every call | {out['total_ms']:.3f} ms | "
        f"{out['integration_ms']:.3f} ms | {out['ratio']:.2f}x (fastest call: "
        f"{out['ratio_fastest_call']:.2f}x) |\n"
        f"| a new c every call (a fit over c, viscosity, ...) | {out['total_new_c_ms']:.3f} ms | "
        f"{out['integration_new_c_ms']:.3f} ms | {out['ratio_new_c']:.2f}x |\n"
        f"| a new law every call (a fit over the law) | {out['total_new_law_ms']:.3f} ms | "
        f"{out['integration_new_law_ms']:.3f} ms | {out['ratio_new_law']:.2f}x |"
    )
    return out


# ---------------------------------------------------------------------------- part 2
def part2(n: int, repeats: int) -> dict[str, float]:
    chain = build(n)
    rows = []
    res: dict[str, float] = {}
    for name, steps in (("DESIGN.md", DESIGN), ("slower inflation", SLOW), ("short", SHORT)):
        proto = of.Protocol.steps(steps)
        tr = of.simulate(chain, proto)
        tot, integ = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            tr = of.simulate(chain, proto)
            tot.append(time.perf_counter() - t0)
            integ.append(tr.solver.wall_time)
        t, w = med(tot), med(integ)
        shares = [(a - b) / a for a, b in zip(tot, integ, strict=True)]  # per call
        share = med(shares)
        res[name] = share
        res[name + " (least disturbed call)"] = shares[tot.index(min(tot))]
        rows.append(
            f"| {name} | {tr.solver.n_steps} | {len(tr.transition_events)} | {t * 1e3:.2f} ms | "
            f"{w * 1e3:.2f} ms | {share:.1%} | {shares[tot.index(min(tot))]:.1%} |"
        )
    print(
        f"\n2. N = {n}: everything but integration as a share of the call, median of {repeats}\n"
        "| protocol | steps | transitions | whole call | integration | "
        "not integration, median per call (floor 20 %) | in the fastest call |\n"
        "|---|---:|---:|---:|---:|---:|---:|\n" + "\n".join(rows)
    )
    return res


# ---------------------------------------------------------------------------- part 3
FIRST = """
import json, time, warnings
t0 = time.perf_counter()
import ogdenfit as of
t1 = time.perf_counter()
ch = of.Chamber(of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0]), 0.01, 3e-4)
chain = of.Chain([ch, ch], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
proto = of.Protocol.steps([(1e-8, 6e5), (0.0, 2e4), (-1e-8, 5.99e5)])
t2 = time.perf_counter()
tr = of.simulate(chain, proto)
t3 = time.perf_counter()
of.simulate(chain, proto)
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first": t3 - t2, "second": t4 - t3}))
"""

NUMBA_MOD = """
from numba import njit

@njit(cache=True)
def twice(x):
    return 2.0 * x
"""

NUMBA_PROBE = """
import json, sys, time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
sys.path.insert(0, {path!r})
import probe_twice
probe_twice.twice(1.0)
t2 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "first": t2 - t1}}))
"""


def fresh(code: str) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def part3(processes: int, warm: bool = True) -> dict[str, float]:
    if warm:
        fresh(FIRST)  # make sure the kernels are compiled and cached on disk
    with tempfile.TemporaryDirectory() as tmp:
        Path(tmp, "probe_twice.py").write_text(textwrap.dedent(NUMBA_MOD))
        probe = NUMBA_PROBE.format(path=tmp)
        fresh(probe)  # compile and cache it
        runs, nb = [], []
        for _ in range(processes):
            runs.append(fresh(FIRST))
            nb.append(fresh(probe))
    imp = med([r["import"] for r in runs])
    first = med([r["first"] for r in runs])
    second = med([r["second"] for r in runs])
    nb_imp = med([r["import"] for r in nb])
    nb_first = med([r["first"] for r in nb])
    print(
        f"\n3. A first simulate() in a new process (warm on-disk cache), median of "
        f"{processes} fresh processes\n"
        "| what | time |\n|---|---:|\n"
        f"| import ogdenfit | {imp * 1e3:.0f} ms |\n"
        f"| first simulate() (N = 2, DESIGN.md protocol; floor 0.3 s) | {first * 1e3:.0f} ms |\n"
        f"| second simulate() in the same process | {second * 1e3:.2f} ms |\n"
        f"| first / second | {first / second:.0f}x |\n"
        f"| numba alone: import numba | {nb_imp * 1e3:.0f} ms |\n"
        f"| numba alone: first call of a cached trivial function | {nb_first * 1e3:.0f} ms |\n"
        f"| first simulate() less numba's import and first load | "
        f"{(first - nb_imp - nb_first) * 1e3:.0f} ms |"
    )
    return {"import": imp, "first": first, "second": second, "numba": nb_imp + nb_first}


# ---------------------------------------------------------------------------- part 4
def part4(processes: int, n: int, warm: bool = True) -> dict[str, float]:
    exe = shutil.which("ogdenfit")
    cmd = [exe] if exe else [sys.executable, "-c", "from ogdenfit.cli import main; main()"]
    cmd += ["simulate", "--n", str(n)]
    if warm:
        subprocess.run(cmd, capture_output=True, check=True, timeout=600)  # warm the caches
    walls, solves = [], []
    for _ in range(processes):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=600)
        walls.append(time.perf_counter() - t0)
        m = re.search(r"solver: .*?, (\d+) steps, ([0-9.e+]+) ms", out.stdout)
        solves.append(float(m.group(2)) / 1e3 if m else float("nan"))
    w, s = med(walls), med(solves)
    print(
        f"\n4. `ogdenfit simulate --n {n}` end to end (a fresh process), median of {processes}\n"
        "| what | time |\n|---|---:|\n"
        f"| whole command (floor 2 s) | {w:.2f} s |\n"
        f"| its solve (the printed solver time, first call: numba's load included) | {s:.2f} s |\n"
        f"| whole / solve | {w / s:.1f}x |"
    )
    return {"wall": w, "solve": s}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="every part once at a small size")
    ap.add_argument("--part", type=int, choices=(1, 2, 3, 4), action="append")
    args = ap.parse_args(argv)
    parts = set(args.part or (1, 2, 3, 4))
    warnings.simplefilter("ignore", RuntimeWarning)  # the DESIGN.md run stops at the floor
    print(f"ogdenfit {of.__version__}; load average {os.getloadavg()[0]:.1f}")
    res: dict[str, object] = {}
    if 1 in parts:
        res["n2"] = part1(20 if args.tiny else 301)
    if 2 in parts:
        res["n200"] = part2(20 if args.tiny else 200, 2 if args.tiny else 21)
    if 3 in parts:
        res["first"] = part3(1 if args.tiny else 7, warm=not args.tiny)
    if 4 in parts:
        res["cli"] = part4(1 if args.tiny else 5, 2 if args.tiny else 3, warm=not args.tiny)
    print("\noverhead floors measured: " + json.dumps(res, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
