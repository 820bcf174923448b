"""Quick speed checks of ogdenfit.simulate (the simulator developer's own; not the
work-precision harness).

1. N = 2, DESIGN.md's protocol ``steps([(1e-8, 6e5), (0, 2e4), (-1e-8, 6e5)])`` and the slow
   paper protocol (``Protocol.inflate_hold_deflate(rate=1e-9)``): wall time (median of
   repeats, whole ``simulate()`` call) and the error of the state at a time grid against
   Radau at rtol 1e-12, for rodas4 (numba and numpy), LSODA with the banded Jacobian and
   RK45 without a Jacobian (the naive baseline).
2. Cost against N (2 ... 200) on the slow paper protocol family and per step.
3. The compiled kernel's first call: in a fresh process with an empty numba cache (it
   compiles), then in a second fresh process (``cache=True``: it loads the cached code).
4. Per-step cost of the compiled kernel on the ``_cases`` paper-protocol family (N = 2, 20,
   50, 200; ``tr.solver.wall_time``, the integration alone): ns per chamber per step,
   medians of repeats. To compare two installations (e.g. the previous main in another
   virtual environment), ``--part 4 --baseline /path/to/old-venv/bin/python`` runs the
   ``kernel N=...`` probes of ``bench_versions.py``: both interleaved, through the public API.
5. Tubes of tiny resistance (1e-6 .. 1e-12 x the paper's) on the N = 2 paper protocol:
   completes?, state sequence, volume invariant, integration time, nodes and steps merged
   below the ulp of t.

Run: ``python benchmarks/bench_simulate_speed.py`` (parts 1-3, about a minute on 2 cores;
``--part 4`` takes ~40 s, ~2 min with a baseline; ``--part 5`` a few seconds).
``--tiny`` runs all five parts once at a small size (a short protocol, a reference at rtol
1e-8, N <= 5, one repeat, part 3 loading the existing kernel cache instead of an empty one):
a smoke run of a few seconds. Exits 1 when the default solver's state sequence differs from
the reference's in part 1 or a part-3 process fails. Only public API is used.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import ogdenfit as of
from ogdenfit.integrate.rodas4 import IntegrationError

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _cases import chain_for, make_case, paper_protocol  # noqa: E402

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
CH = of.Chamber(LAW, r0=0.01, d0=3e-4)
TUBE = of.Tube(0.4, 1.5e-3)
GLY = of.Fluid(1.2, 1260.0)
#: the protocols of part 1 (``--tiny``: a short one, chamber 1 snapping once)
DESIGN = [(1e-8, 6e5), (0.0, 2e4), (-1e-8, 6e5)]
SHORT = [(1e-8, 2e4), (0.0, 2e3), (-1e-8, 1e4)]
#: part 4's cases and their repeats
KERNEL_CASES = (("N2-mild", 21), ("N20-mild", 7), ("N50-mild", 5), ("N200-mild", 1))


def chain(n: int) -> of.Chain:
    return of.Chain([CH] * n, tubes=TUBE, fluid=GLY)


def timed(fn, repeats: int) -> tuple[float, object]:
    out = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def grid_error(tr, ref, t) -> float:
    a = tr.volumes_at(t)
    b = ref.volumes_at(t)
    return float(np.max(np.abs(a - b) / b))


def part1(tiny: bool) -> list[str]:
    """Part 1; returns the problems found (the default's sequence against the reference)."""
    if tiny:
        protos = {"short 1e-8": of.Protocol.steps(SHORT)}
        ref_rtol = 1e-8
    else:
        protos = {
            "DESIGN 1e-8": of.Protocol.steps(DESIGN),
            "paper slow 1e-9": of.Protocol.inflate_hold_deflate(chain(2), rate=1e-9),
        }
        ref_rtol = 1e-12
    runs = [
        ("rodas4 numba (default)", {}, 20),
        ("rodas4 numpy", {"jit": False}, 5),
        ("LSODA banded J, rtol 1e-6", {"method": "LSODA", "rtol": 1e-6}, 3),
        ("RK45 no J, rtol 1e-3", {"method": "RK45", "rtol": 1e-3, "jacobian": False}, 2),
    ]
    problems = []
    c2 = chain(2)  # built once: the Chain's limit points are set-up, not simulation
    for pname, proto in protos.items():
        ref = of.simulate(c2, proto, method="Radau", rtol=ref_rtol)
        t = np.linspace(0, ref.t_end * 0.999, 2000)
        print(f"\n{pname}: reference Radau rtol {ref_rtol:g}, states {' '.join(ref.states())}")
        base = None
        rows = []
        for label, kw, rep in runs:
            wall, tr = timed(lambda kw=kw, p=proto: of.simulate(c2, p, **kw), 1 if tiny else rep)
            err = grid_error(tr, ref, t)
            rows.append((label, wall, err, tr.states() == ref.states(), tr.solver.n_steps, tr))
            if label.startswith("RK45"):
                base = wall
            if not kw and tr.states() != ref.states():
                problems.append(f"part 1, {pname}: the default's sequence {tr.states()}")
        for label, wall, err, ok, steps, tr in rows:
            print(
                f"  {label:28s} {wall * 1e3:9.2f} ms  x{base / wall:7.1f}  grid err {err:8.2e}"
                f"  steps {steps:6d}  sequence {'ok' if ok else 'WRONG'}"
                f"  rtol {tr.tolerance.rtol:.2g}"
            )
    return problems


def part2(tiny: bool) -> list[str]:
    ns = (2, 5) if tiny else (2, 5, 10, 20, 50, 100, 200)
    print("\ncost against N, fixed protocol: steps (1e-8 m^3/s, 2e4 s), hold 2e4 s, (-1e-8, 1e4 s)")
    for n in ns:
        c = chain(n)
        proto = of.Protocol.steps([(1e-8, 2e4), (0.0, 2e4), (-1e-8, 1e4)])
        wall, tr = timed(lambda c=c, proto=proto: of.simulate(c, proto), 1 if tiny else 5)
        print(
            f"  N = {n:3d}: {wall * 1e3:9.2f} ms, {tr.solver.n_steps:6d} steps, "
            f"{wall / tr.solver.n_steps * 1e6:7.2f} us/step"
        )
    print("\ncost against N, paper protocol family at rate 3e-9 (2N transitions when slow enough)")
    for n in ns:
        c = chain(n)
        proto = of.Protocol.inflate_hold_deflate(c, rate=3e-9)
        reps = 1 if tiny or n > 50 else 3
        wall, tr = timed(lambda c=c, proto=proto: of.simulate(c, proto), reps)
        print(
            f"  N = {n:3d}: {wall * 1e3:9.1f} ms, {tr.solver.n_steps:6d} steps, "
            f"{wall / tr.solver.n_steps * 1e6:7.2f} us/step, "
            f"{len(tr.transitions()):4d} transitions,"
            f" {'ok' if len(tr.states()) == 2 * n + 1 else 'SEQUENCE?'}"
        )
    return []


FIRST_CALL = """
import time
t0 = time.perf_counter()
import ogdenfit as of
import ogdenfit.simulation.chain_kernel
t1 = time.perf_counter()
ch = of.Chamber(of.laws.get("ogden3"), r0=0.01, d0=3e-4)
chain = of.Chain([ch, ch], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
proto = of.Protocol.inflate_hold_deflate(chain, rate=3e-9)
t2 = time.perf_counter()
tr = of.simulate(chain, proto)
t3 = time.perf_counter()
of.simulate(chain, proto)
t4 = time.perf_counter()
print(f"{t1 - t0:.3f} {t3 - t2:.3f} {t4 - t3:.4f} {tr.solver.method}")
"""


def _first_call(label: str, env: dict[str, str]) -> bool:
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL], env=env, capture_output=True, text=True
    )
    if out.returncode != 0:
        print(f"  {label:26s} FAILED (exit {out.returncode}): {out.stderr.strip()[-400:]}")
        return False
    imp, first, second, method = out.stdout.split(maxsplit=3)
    print(
        f"  {label:26s} import {float(imp):6.2f} s, first simulate {float(first):6.2f} s,"
        f" next {float(second) * 1e3:6.2f} ms ({method.strip()})"
    )
    return True


def part3(tiny: bool) -> list[str]:
    print("\nfirst call of the compiled kernel (fresh processes, N = 2 paper protocol family)")
    if tiny:  # compiling takes seconds: one process with the cache as it is
        ok = _first_call("process (existing cache)", dict(os.environ))
        return [] if ok else ["part 3: the fresh process failed"]
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        labels = ("empty cache (compiles)", "second process (cached)", "third process")
        failed = [label for label in labels if not _first_call(label, env)]
    return [f"part 3: {label} failed" for label in failed]


def part4(tiny: bool) -> list[str]:
    cases = KERNEL_CASES[:1] if tiny else KERNEL_CASES
    print("\nper-step cost of the compiled kernel, paper protocol family (integration time)")
    for name, reps in cases:
        c = make_case(name, n_grid=11)
        of.simulate(c.chain, c.protocol, min_stretch=0.5)  # warm-up (compiled kernel loaded)
        walls = []
        for _ in range(1 if tiny else reps):
            tr = of.simulate(c.chain, c.protocol, min_stretch=0.5)
            walls.append(tr.solver.wall_time)
        med = statistics.median(walls)
        steps = tr.solver.n_steps
        print(
            f"  {name:10s} ({len(walls):2d} repeats) {med * 1e3:9.2f} ms {steps:6d} steps "
            f"{med / steps / c.n * 1e9:6.0f} ns/chamber/step"
        )
    return []


def part4_versions(baseline: str) -> int:
    """Part 4 between two installations: ``bench_versions.py``'s kernel probes."""
    import bench_versions

    cases = ",".join(f"kernel N={name[1:].split('-')[0]}" for name, _ in KERNEL_CASES)
    return bench_versions.main(["--baseline", baseline, "--cases", cases])


def part5(tiny: bool) -> list[str]:
    print("\nN = 2 paper protocol through tubes of tiny resistance (rodas4 numba, default tol)")
    of.simulate(chain(2), of.Protocol.steps([(1e-8, 1e3)]))  # load the compiled kernel
    factors = (1.0, 1e-8) if tiny else (1.0, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-12)
    for factor in factors:
        tiny_r = chain_for(2, "mild", radius=1.5e-3 * factor**-0.25)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                tr = of.simulate(tiny_r, paper_protocol(tiny_r))
            except IntegrationError as err:
                print(f"  R x {factor:7.0e}: FAILED ({err.solver_message} at t = {err.t:.6g} s)")
                continue
        s = tr.solver
        merged = s.n_jac - len(tr.pieces) - s.n_steps
        print(
            f"  R x {factor:7.0e}: {' '.join(tr.states()):26s} invariant {tr.volume_error:8.1e}"
            f"  {s.wall_time * 1e3:7.1f} ms  {s.n_steps:6d} nodes  {merged:5d} merged"
            f"  rtol {tr.tolerance.rtol:.2g}  {len(caught)} warning(s)"
        )
    return []


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--part", type=int, choices=(1, 2, 3, 4, 5), help="run only this part")
    parser.add_argument(
        "--baseline",
        help="part 4: the python of another installation to compare with (bench_versions.py)",
    )
    parser.add_argument("--tiny", action="store_true", help="all parts once, small (smoke run)")
    args = parser.parse_args(argv)
    if args.baseline:
        if args.part != 4:
            parser.error("--baseline belongs to --part 4")
        if args.baseline.endswith(".py"):
            parser.error(
                "--baseline is now the python of another installation (a copied kernel source "
                "is no longer loaded): e.g. /path/to/old-venv/bin/python"
            )
        return part4_versions(args.baseline)
    warnings.simplefilter("ignore", RuntimeWarning)
    parts = ((1, part1), (2, part2), (3, part3), (4, part4), (5, part5))
    problems = []
    for k, fn in parts:
        if args.part == k or (args.part is None and (k <= 3 or args.tiny)):
            problems += fn(args.tiny)
    for msg in problems:
        print(f"FAILED: {msg}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
