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
   medians of repeats. With ``--baseline FILE`` (a copy of an older ``_ode_jit.py``, e.g.
   ``git show REV:src/ogdenfit/_ode_jit.py > /tmp/old_ode_jit.py``) both kernels run
   interleaved in the same process and the ratio old/new is printed.
5. Tubes of tiny resistance (1e-6 .. 1e-12 x the paper's) on the N = 2 paper protocol:
   completes?, state sequence, volume invariant, integration time, nodes and steps merged
   below the ulp of t.

Run: ``python benchmarks/bench_simulate_speed.py`` (parts 1-3, about a minute on 2 cores;
``--part 4`` takes ~40 s, ~1 min with a baseline; ``--part 5`` a few seconds).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

import ogdenfit as of

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
CH = of.Chamber(LAW, r0=0.01, d0=3e-4)
TUBE = of.Tube(0.4, 1.5e-3)
GLY = of.Fluid(1.2, 1260.0)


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


def part1() -> None:
    protos = {
        "DESIGN 1e-8": of.Protocol.steps([(1e-8, 6e5), (0.0, 2e4), (-1e-8, 6e5)]),
        "paper slow 1e-9": of.Protocol.inflate_hold_deflate(chain(2), rate=1e-9),
    }
    runs = [
        ("rodas4 numba (default)", {}, 20),
        ("rodas4 numpy", {"jit": False}, 5),
        ("LSODA banded J, rtol 1e-6", {"method": "LSODA", "rtol": 1e-6}, 3),
        ("RK45 no J, rtol 1e-3", {"method": "RK45", "rtol": 1e-3, "jacobian": False}, 2),
    ]
    c2 = chain(2)  # built once: the Chain's limit points are set-up, not simulation
    for pname, proto in protos.items():
        ref = of.simulate(c2, proto, method="Radau", rtol=1e-12)
        t = np.linspace(0, ref.t_end * 0.999, 2000)
        print(f"\n{pname}: reference Radau rtol 1e-12, states {' '.join(ref.states())}")
        base = None
        rows = []
        for label, kw, rep in runs:
            wall, tr = timed(lambda kw=kw, p=proto: of.simulate(c2, p, **kw), rep)
            err = grid_error(tr, ref, t)
            rows.append((label, wall, err, tr.states() == ref.states(), tr.solver.n_steps, tr))
            if label.startswith("RK45"):
                base = wall
        for label, wall, err, ok, steps, tr in rows:
            print(
                f"  {label:28s} {wall * 1e3:9.2f} ms  x{base / wall:7.1f}  grid err {err:8.2e}"
                f"  steps {steps:6d}  sequence {'ok' if ok else 'WRONG'}"
                f"  rtol {tr.tolerance.rtol:.2g}"
            )


def part2() -> None:
    print("\ncost against N, fixed protocol: steps (1e-8 m^3/s, 2e4 s), hold 2e4 s, (-1e-8, 1e4 s)")
    for n in (2, 5, 10, 20, 50, 100, 200):
        c = chain(n)
        proto = of.Protocol.steps([(1e-8, 2e4), (0.0, 2e4), (-1e-8, 1e4)])
        wall, tr = timed(lambda c=c, proto=proto: of.simulate(c, proto), 5)
        print(
            f"  N = {n:3d}: {wall * 1e3:9.2f} ms, {tr.solver.n_steps:6d} steps, "
            f"{wall / tr.solver.n_steps * 1e6:7.2f} us/step"
        )
    print("\ncost against N, paper protocol family at rate 3e-9 (2N transitions when slow enough)")
    for n in (2, 5, 10, 20, 50, 100, 200):
        c = chain(n)
        proto = of.Protocol.inflate_hold_deflate(c, rate=3e-9)
        wall, tr = timed(lambda c=c, proto=proto: of.simulate(c, proto), 3 if n <= 50 else 1)
        print(
            f"  N = {n:3d}: {wall * 1e3:9.1f} ms, {tr.solver.n_steps:6d} steps, "
            f"{wall / tr.solver.n_steps * 1e6:7.2f} us/step, "
            f"{len(tr.transitions()):4d} transitions,"
            f" {'ok' if len(tr.states()) == 2 * n + 1 else 'SEQUENCE?'}"
        )


FIRST_CALL = """
import time
t0 = time.perf_counter()
import ogdenfit as of
from ogdenfit.integrate import rodas4_compiled as _ode_jit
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


def part3() -> None:
    print("\nfirst call of the compiled kernel (fresh processes, N = 2 paper protocol family)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("empty cache (compiles)", "second process (cached)", "third process"):
            out = subprocess.run(
                [sys.executable, "-c", FIRST_CALL], env=env, capture_output=True, text=True
            )
            imp, first, second, method = out.stdout.split(maxsplit=3)
            print(
                f"  {label:26s} import {float(imp):6.2f} s, first simulate {float(first):6.2f} s,"
                f" next {float(second) * 1e3:6.2f} ms ({method.strip()})"
            )


def _load_kernel(path: str):
    spec = importlib.util.spec_from_file_location("baseline_ode_jit", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def part4(baseline: str | None) -> None:
    from ogdenfit.integrate import rodas4_compiled as _ode_jit

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from _cases import make_case

    kernels = {"new": _ode_jit.run_piece}
    if baseline:
        kernels = {"old": _load_kernel(baseline).run_piece, **kernels}
    print("\nper-step cost of the compiled kernel, paper protocol family (integration time)")
    try:
        for name, reps in (("N2-mild", 21), ("N20-mild", 7), ("N50-mild", 5), ("N200-mild", 1)):
            c = make_case(name, n_grid=11)
            walls: dict[str, list[float]] = {k: [] for k in kernels}
            steps = {}
            for fn in kernels.values():  # warm-up (compiles an uncached baseline)
                _ode_jit.run_piece = fn
                of.simulate(c.chain, c.protocol, min_stretch=0.5)
            for _ in range(reps):
                for k, fn in kernels.items():  # interleaved: the same machine load for both
                    _ode_jit.run_piece = fn
                    tr = of.simulate(c.chain, c.protocol, min_stretch=0.5)
                    walls[k].append(tr.solver.wall_time)
                    steps[k] = tr.solver.n_steps
            med = {k: statistics.median(v) for k, v in walls.items()}
            cells = [
                f"{k} {med[k] * 1e3:9.2f} ms {steps[k]:6d} steps "
                f"{med[k] / steps[k] / c.n * 1e9:6.0f} ns/chamber/step"
                for k in kernels
            ]
            ratio = f"  old/new {med['old'] / med['new']:.2f}" if baseline else ""
            print(f"  {name:10s} ({reps:2d} repeats) " + " | ".join(cells) + ratio)
    finally:
        _ode_jit.run_piece = kernels["new"]


def part5() -> None:
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from _cases import chain_for, paper_protocol

    from ogdenfit.integrate.rodas4 import IntegrationError

    print("\nN = 2 paper protocol through tubes of tiny resistance (rodas4 numba, default tol)")
    of.simulate(chain(2), of.Protocol.steps([(1e-8, 1e3)]))  # load the compiled kernel
    for factor in (1.0, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-12):
        tiny = chain_for(2, "mild", radius=1.5e-3 * factor**-0.25)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                tr = of.simulate(tiny, paper_protocol(tiny))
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


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--part", type=int, choices=(1, 2, 3, 4, 5), help="run only this part")
    parser.add_argument("--baseline", help="part 4: an older _ode_jit.py to compare against")
    args = parser.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)
    parts = ((1, part1), (2, part2), (3, part3), (4, lambda: part4(args.baseline)), (5, part5))
    for k, fn in parts:
        if args.part == k or (args.part is None and k <= 3):
            fn()
