"""Two installations of ogdenfit, timed side by side: did a change make anything slower?

Runs the same probes under two Python interpreters (each with its own ogdenfit installed, e.g.
the previous main in one virtual environment and the working tree in another), alternating
baseline and candidate in every round so that both see the same machine load, and reports
medians and their ratio. Only the public API is used (``of.simulate``, ``of.fit``,
``of.sample``, ``Trajectory.solver``), so any two versions that keep it can be compared.

Probes (each runs in a fresh process, warms up once - numba compilation, caches - and then
times several calls in a loop, returning the median):

* ``simulate N=2/20/200``: the paper's chambers (Ogden-3, r0 = 10 mm, d0 = 0.3 mm) in a chain
  of N joined by 0.4 m x 1.5 mm tubes of glycerol, under DESIGN.md's protocol
  ``steps([(1e-8, 6e5), (0, 2e4), (-1e-8, 6e5)])`` (a fixed protocol, so the step count is
  the same for both versions when the method is); the figure compared is the wall time of one
  whole ``simulate()`` call per accepted step (``traj.solver.n_steps``), and the step counts of
  both sides are printed (a ratio of times per step means little if they differ);
* ``fit``: ``of.fit("ogden3", of.datasets.load("treloar1944"))`` with the defaults;
* ``posterior``: ``of.sample(fit, seed=1)`` until converged (the defaults).

Usage::

    python benchmarks/bench_versions.py --baseline /path/to/old-venv/bin/python \\
        [--candidate python] [--rounds 7] [--out reports/versions.md]
    python benchmarks/bench_versions.py --tiny      # one quick round of N = 2 (smoke test)
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import subprocess
import sys
from pathlib import Path

logger = logging.getLogger("bench_versions")

PROBE = r"""
import json, sys, time, statistics, warnings
warnings.simplefilter("ignore")
import ogdenfit as of

case, inner = sys.argv[1], int(sys.argv[2])

def chain(n):
    law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    ch = of.Chamber(law, r0=0.01, d0=3e-4)
    return of.Chain([ch] * n, tubes=of.Tube(length=0.4, radius=1.5e-3),
                    fluid=of.Fluid(viscosity=1.2, density=1260.0))

def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out

out = {"case": case, "version": of.__version__, "module": of.__file__}
if case.startswith("simulate"):
    n = int(case.split("N=")[1])
    c = chain(n)
    proto = of.Protocol.steps([(1e-8, 6e5), (0.0, 2e4), (-1e-8, 6e5)])
    of.simulate(c, proto)  # warm-up: numba compilation or its cache, ODE caches
    times, steps = [], []
    for _ in range(inner):
        dt, tr = timed(lambda: of.simulate(c, proto))
        times.append(dt)
        steps.append(int(tr.solver.n_steps))
    out.update(seconds=statistics.median(times), steps=steps[0],
               per_step=statistics.median(times) / steps[0],
               method=tr.solver.method, states=tr.states())
elif case in ("fit", "posterior"):
    data = of.datasets.load("treloar1944")
    res = of.fit("ogden3", data)  # warm-up (imports, lmfit)
    if case == "fit":
        times = [timed(lambda: of.fit("ogden3", data))[0] for _ in range(inner)]
        out.update(seconds=statistics.median(times), chi2=float(res.chi2))
    else:
        of.sample(res, seed=1, max_steps=200, min_steps=100)  # warm-up (emcee)
        times = []
        for _ in range(inner):
            dt, post = timed(lambda: of.sample(res, seed=1))
            times.append(dt)
        out.update(seconds=statistics.median(times), steps=int(post.chain.shape[0]))
else:
    raise SystemExit(f"unknown case {case!r}")
print("RESULT " + json.dumps(out))
"""

CASES = {
    "simulate N=2": 15,
    "simulate N=20": 9,
    "simulate N=200": 5,
    "fit": 5,
    "posterior": 1,
}


def run_probe(python: str, case: str, inner: int) -> dict:
    """Run one probe in a fresh interpreter; returns its RESULT record."""
    proc = subprocess.run(
        [python, "-c", PROBE, case, str(inner)], capture_output=True, text=True, timeout=1800
    )
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT ") :])
    raise RuntimeError(f"{python} {case!r} failed:\n{proc.stderr[-2000:]}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="python of the baseline installation")
    parser.add_argument("--candidate", default=sys.executable, help="python of the candidate")
    parser.add_argument("--rounds", type=int, default=7, help="alternating rounds per case")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated cases")
    parser.add_argument("--out", help="write the table (Markdown) here")
    parser.add_argument("--tiny", action="store_true", help="one round of N = 2, one side")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")

    if args.tiny:  # a smoke run: the probe works with this installation
        rec = run_probe(args.candidate, "simulate N=2", 1)
        logger.info("simulate N=2: %d steps, %.3g s per step", rec["steps"], rec["per_step"])
        return 0 if rec["states"][0] == "00" else 1
    if not args.baseline:
        parser.error("--baseline is required (the python of the installation to compare with)")
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1; got {args.rounds}")

    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        parser.error(f"unknown cases {unknown}; known: {list(CASES)}")
    rows = []
    for case in cases:
        base, cand = [], []
        for r in range(args.rounds):
            order = (("base", args.baseline), ("cand", args.candidate))
            for side, python in order if r % 2 == 0 else order[::-1]:
                rec = run_probe(python, case, CASES[case])
                (base if side == "base" else cand).append(rec)
        key = "per_step" if case.startswith("simulate") else "seconds"
        b = statistics.median(x[key] for x in base)
        c = statistics.median(x[key] for x in cand)
        steps = (base[0].get("steps"), cand[0].get("steps"))
        rows.append((case, key, b, c, c / b, steps))
        logger.info(
            "%-16s %-9s base %.4g  cand %.4g  ratio %.3f  steps %s", case, key, b, c, c / b, steps
        )
    lines = [
        "| probe | measure | baseline (median) | candidate (median) | candidate / baseline |"
        " steps (base, cand) |",
        "|---|---|---|---|---|---|",
    ]
    for case, key, b, c, ratio, steps in rows:
        unit = "s per step" if key == "per_step" else "s"
        lines.append(f"| {case} | {unit} | {b:.4g} | {c:.4g} | {ratio:.3f} | {steps} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        from ogdenfit.core.atomic import write_text_atomic

        write_text_atomic(Path(args.out), text, mkdir=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
