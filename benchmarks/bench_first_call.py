"""A first simulate() in a new process: ahead-of-time kernels against numba's cache.

Builds the simulator's ahead-of-time module with ``ogdenfit compile`` into a temporary cache
folder (``OGDENFIT_CACHE_DIR``; the build time is reported), then runs, in fresh
interpreters and interleaved (one with the module, one with ``OGDENFIT_AOT=0``, ...):

* ``import ogdenfit``, the first ``simulate()`` (N = 2, DESIGN.md's protocol, the chain
  built before the clock starts) and a second one in the same process, and whether numba
  was imported;
* ``ogdenfit simulate --n 3`` end to end (the console script's process, wall time).

numba's own on-disk cache is warm in both (one run with ``OGDENFIT_AOT=0`` first), so the
comparison is the issue's "warm first simulate() in a new process". Medians; the ratio of
the two medians. Floor (issue 17): the first ``simulate()`` under 0.3 s.

Run: ``python benchmarks/bench_first_call.py`` (about a minute: the build ~20 s, then
2 x 7 processes); ``--processes 15``; ``--tiny``: the numba half only, one process (the
build is tested by ``tests/integrate/test_aot_build.py``). Only public API: the
``ogdenfit`` command and ``ogdenfit.simulate``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FIRST = """
import json, sys, time, warnings
warnings.simplefilter("ignore")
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
print(json.dumps({"import": t1 - t0, "first": t3 - t2, "second": t4 - t3,
                  "numba": "numba" in sys.modules,
                  "transitions": [(e.t, e.chamber) for e in tr.transition_events]}))
"""


def _env(cache: Path, aot: bool) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "OGDENFIT_AOT"}
    env["OGDENFIT_CACHE_DIR"] = str(cache)
    if not aot:
        env["OGDENFIT_AOT"] = "0"
    return env


def fresh(cache: Path, aot: bool) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", FIRST],
        capture_output=True,
        text=True,
        env=_env(cache, aot),
        check=True,
        timeout=900,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def cli_simulate(cache: Path, aot: bool) -> float:
    exe = shutil.which("ogdenfit")
    cmd = [exe] if exe else [sys.executable, "-c", "from ogdenfit.cli import main; main()"]
    t0 = time.perf_counter()
    subprocess.run(
        [*cmd, "-q", "simulate", "--n", "3"],
        capture_output=True,
        env=_env(cache, aot),
        check=True,
        timeout=900,
    )
    return time.perf_counter() - t0


def build(cache: Path) -> float:
    exe = shutil.which("ogdenfit")
    cmd = [exe] if exe else [sys.executable, "-c", "from ogdenfit.cli import main; main()"]
    t0 = time.perf_counter()
    out = subprocess.run(
        [*cmd, "compile"], capture_output=True, text=True, env=_env(cache, True), timeout=1800
    )
    if out.returncode != 0:
        raise SystemExit(f"ogdenfit compile failed:\n{out.stdout}\n{out.stderr}")
    print(out.stdout.strip())
    return time.perf_counter() - t0


def med(xs: list[float]) -> float:
    return statistics.median(xs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--processes", type=int, default=7, help="fresh processes per variant")
    ap.add_argument("--tiny", action="store_true", help="numba half only, one process")
    args = ap.parse_args()
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = float("nan")
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp)
        fresh(cache, aot=False)  # numba's on-disk cache warm (compiles if it is not)
        variants = (False,) if args.tiny else (True, False)
        n = 1 if args.tiny else args.processes
        build_s = None if args.tiny else build(cache)
        runs: dict[bool, list[dict]] = {v: [] for v in variants}
        cli: dict[bool, list[float]] = {v: [] for v in variants}
        for _ in range(n):
            for v in variants:
                runs[v].append(fresh(cache, v))
                cli[v].append(cli_simulate(cache, v))
    same = len({json.dumps(r["transitions"]) for v in variants for r in runs[v]}) == 1
    print(
        f"\nA first simulate() in a new process (numba's cache warm), median of {n} fresh "
        f"processes per variant, interleaved; load average {load:.1f} at the start"
        + ("" if build_s is None else f"; the module built in {build_s:.0f} s")
    )
    print("| what | ahead-of-time module | numba (OGDENFIT_AOT=0) | ratio |\n|---|---:|---:|---:|")

    def row(label: str, key: str | None, values: dict[bool, list[float]] | None = None) -> None:
        cells = []
        meds = {}
        for v in (True, False):
            if v not in runs:
                cells.append("-")
                continue
            xs = values[v] if values is not None else [r[key] for r in runs[v]]
            meds[v] = med(xs)
            cells.append(f"{meds[v] * 1e3:.1f} ms" if meds[v] < 10 else f"{meds[v]:.1f} s")
        ratio = f"{meds[False] / meds[True]:.1f}x" if len(meds) == 2 else "-"
        print(f"| {label} | {cells[0]} | {cells[1]} | {ratio} |")

    row("import ogdenfit", "import")
    row("first simulate() (floor 0.3 s)", "first")
    row("second simulate()", "second")
    row("`ogdenfit simulate --n 3`, whole process", None, cli)
    for v in variants:
        imported = sum(r["numba"] for r in runs[v])
        label = "module" if v else "numba"
        print(f"{label}: numba imported in {imported} of {len(runs[v])} processes")
    print(f"same transitions in every process: {'yes' if same else 'NO'}")
    if True in runs:
        first = med([r["first"] for r in runs[True]])
        print(f"floor (first simulate() < 0.3 s): {'met' if first < 0.3 else 'NOT met'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
