"""Two installations of ogdenfit, timed side by side: did a change make anything slower?

Runs the same probes under two Python interpreters (each with its own ogdenfit installed, e.g.
the previous main in one virtual environment and the working tree in another), alternating
baseline and candidate in every round so that both see the same machine load, and reports
medians and their ratio, and the median and range of the ratios paired within a round (the
steadier figure on a shared machine). Only the public API is used (``of.simulate``, ``of.fit``,
``of.sample``, ``Trajectory.solver``), so any two versions that keep it can be compared.

Probes (each runs in a fresh process, warms up once - numba compilation, caches - and then
times several calls in a loop, returning the median):

* ``simulate N=2/20/200``: the paper's chambers (Ogden-3, r0 = 10 mm, d0 = 0.3 mm) in a chain
  of N joined by 0.4 m x 1.5 mm tubes of glycerol, under DESIGN.md's protocol
  ``steps([(1e-8, 6e5), (0, 2e4), (-1e-8, 6e5)])`` (a fixed protocol, so the step count is
  the same for both versions when the method is); the figure compared is the wall time of one
  whole ``simulate()`` call per accepted step (``traj.solver.n_steps``), and the step counts of
  both sides are printed (a ratio of times per step means little if they differ);
* ``kernel N=2/20/50/200``: the per-step cost of the integrator alone on the paper's protocol
  family (``Protocol.inflate_hold_deflate(chain, rate=1e-9)``, ``min_stretch=0.5``: every
  chamber snaps twice), ``traj.solver.wall_time / n_steps / N`` in seconds per chamber and
  step (what ``bench_simulate_speed.py --part 4`` used to compare against a copied kernel
  source);
* ``fit``: ``of.fit("ogden3", of.datasets.load("treloar1944"))`` with the defaults;
* ``posterior``: ``of.sample(fit, seed=1)`` until converged (the defaults).

Usage::

    python benchmarks/bench_versions.py --baseline /path/to/old-venv/bin/python \\
        [--candidate python] [--rounds 7] [--cases "simulate N=2,fit"] [--out versions.md]
    python benchmarks/bench_versions.py --tiny      # a smoke run (see below)

``--tiny`` runs one probe of each kind once (``simulate N=2``, ``kernel N=2``, a 2-start
``fit`` and a posterior capped at 300 steps) in one process of the candidate, and of the
baseline only when ``--baseline`` is given (else the candidate's records stand on both
sides); it prints the table and writes nothing. The exit status is 1 when a probe fails or a
simulated chain does not start in the state 00.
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

#: the probe: ``python -c PROBE CASES INNER [tiny]``, CASES comma-separated; one ``RESULT``
#: line of JSON per case (the code runs under either installation: public API only)
PROBE = r"""
import json, sys, time, statistics, warnings
warnings.simplefilter("ignore")
import ogdenfit as of

cases, inner = sys.argv[1].split(","), int(sys.argv[2])
tiny = len(sys.argv) > 3 and sys.argv[3] == "tiny"

def chain(n):
    law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    ch = of.Chamber(law, r0=0.01, d0=3e-4)
    return of.Chain([ch] * n, tubes=of.Tube(length=0.4, radius=1.5e-3),
                    fluid=of.Fluid(viscosity=1.2, density=1260.0))

def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out

fits = {}

def fitted(data):
    if "res" not in fits:  # warm-up (imports, lmfit) and the posterior's start
        fits["res"] = of.fit("ogden3", data, starts=2 if tiny else 10)
    return fits["res"]

for case in cases:
    out = {"case": case, "version": of.__version__, "module": of.__file__}
    if case.startswith(("simulate", "kernel")):
        n = int(case.split("N=")[1])
        c = chain(n)
        if case.startswith("simulate"):
            proto = of.Protocol.steps([(1e-8, 6e5), (0.0, 2e4), (-1e-8, 6e5)])
            kw = {}
        else:
            proto = of.Protocol.inflate_hold_deflate(c, rate=1e-9)
            kw = {"min_stretch": 0.5}
        of.simulate(c, proto, **kw)  # warm-up: numba compilation or its cache, ODE caches
        times, solver, steps = [], [], []
        for _ in range(inner):
            dt, tr = timed(lambda: of.simulate(c, proto, **kw))
            times.append(dt)
            solver.append(tr.solver.wall_time)
            steps.append(int(tr.solver.n_steps))
        out.update(seconds=statistics.median(times), steps=steps[0],
                   per_step=statistics.median(times) / steps[0],
                   per_chamber_step=statistics.median(solver) / steps[0] / n,
                   method=tr.solver.method, states=tr.states())
    elif case in ("fit", "posterior"):
        data = of.datasets.load("treloar1944")
        res = fitted(data)
        if case == "fit":
            kw = {"starts": 2} if tiny else {}
            times = [timed(lambda: of.fit("ogden3", data, **kw))[0] for _ in range(inner)]
            out.update(seconds=statistics.median(times), chi2=float(res.chi2))
        else:
            kw = {"max_steps": 300, "min_steps": 100, "check_every": 100} if tiny else {}
            if not tiny:
                of.sample(res, seed=1, max_steps=200, min_steps=100)  # warm-up (emcee)
            times = []
            for _ in range(inner):
                dt, post = timed(lambda: of.sample(res, seed=1, **kw))
                times.append(dt)
            out.update(seconds=statistics.median(times), steps=int(post.chain.shape[0]))
    else:
        raise SystemExit(f"unknown case {case!r}")
    print("RESULT " + json.dumps(out), flush=True)
"""

#: every probe and its inner repeats (calls timed in one process)
CASES = {
    "simulate N=2": 15,
    "simulate N=20": 9,
    "simulate N=200": 5,
    "kernel N=2": 21,
    "kernel N=20": 7,
    "kernel N=50": 5,
    "kernel N=200": 1,
    "fit": 5,
    "posterior": 1,
}
#: the probes run by default (the issue's speed floor)
DEFAULT_CASES = ("simulate N=2", "simulate N=20", "simulate N=200", "fit", "posterior")
#: one probe of each kind, for ``--tiny``
TINY_CASES = ("simulate N=2", "kernel N=2", "fit", "posterior")
#: the figure each kind of probe compares, and its unit
MEASURES = {
    "simulate": ("per_step", "s per step"),
    "kernel": ("per_chamber_step", "s per chamber and step (integration)"),
    "fit": ("seconds", "s"),
    "posterior": ("seconds", "s"),
}


def measure_of(case: str) -> tuple[str, str]:
    """The record key compared for ``case`` and its unit."""
    return MEASURES[case.split()[0]]


def run_probe(python: str, cases: list[str], inner: int, tiny: bool = False) -> list[dict]:
    """Run the probes of ``cases`` in one fresh interpreter; their RESULT records, in order."""
    cmd = [python, "-c", PROBE, ",".join(cases), str(inner)] + (["tiny"] if tiny else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    recs = [
        json.loads(line[len("RESULT ") :])
        for line in proc.stdout.splitlines()
        if line.startswith("RESULT ")
    ]
    if proc.returncode != 0 or len(recs) != len(cases):
        raise RuntimeError(f"{python} {cases!r} failed:\n{proc.stderr[-2000:]}")
    return recs


def table(rows: list[tuple]) -> str:
    """Markdown table of (case, base records, candidate records)."""
    lines = [
        "| probe | measure | baseline (median) | candidate (median) | candidate / baseline |"
        " paired ratio: median [range] | steps (base, cand) |",
        "|---|---|---|---|---|---|---|",
    ]
    for case, base, cand in rows:
        key, unit = measure_of(case)
        b = statistics.median(x[key] for x in base)
        c = statistics.median(x[key] for x in cand)
        paired = paired_ratios(base, cand, key)
        spread = f"{statistics.median(paired):.3f} [{min(paired):.2f}, {max(paired):.2f}]"
        steps = (base[0].get("steps"), cand[0].get("steps"))
        lines.append(f"| {case} | {unit} | {b:.4g} | {c:.4g} | {c / b:.3f} | {spread} | {steps} |")
    return "\n".join(lines) + "\n"


def paired_ratios(base: list[dict], cand: list[dict], key: str) -> list[float]:
    """Candidate over baseline within each round (the two ran back to back, so a slow
    drift of the machine's load cancels in the ratio, as it does not in a ratio of
    medians)."""
    return [c[key] / b[key] for b, c in zip(base, cand, strict=True)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="python of the baseline installation")
    parser.add_argument("--candidate", default=sys.executable, help="python of the candidate")
    parser.add_argument("--rounds", type=int, default=7, help="alternating rounds per case")
    parser.add_argument(
        "--cases", default=",".join(DEFAULT_CASES), help=f"comma-separated, of {list(CASES)}"
    )
    parser.add_argument("--out", help="write the table (Markdown) here")
    parser.add_argument("--tiny", action="store_true", help="one small round (smoke run)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")

    if args.tiny:  # a smoke run: every kind of probe once, each side in one process
        cand = run_probe(args.candidate, list(TINY_CASES), 1, tiny=True)
        base = run_probe(args.baseline, list(TINY_CASES), 1, tiny=True) if args.baseline else cand
        print(table([(c, [b], [k]) for c, b, k in zip(TINY_CASES, base, cand, strict=True)]))
        starts = [r["states"][0] for r in base + cand if "states" in r]
        if any(s != "00" for s in starts):
            logger.error("a chain of two did not start in state 00: %s", starts)
            return 1
        return 0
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
                (rec,) = run_probe(python, [case], CASES[case])
                (base if side == "base" else cand).append(rec)
        key, _ = measure_of(case)
        b = statistics.median(x[key] for x in base)
        c = statistics.median(x[key] for x in cand)
        steps = (base[0].get("steps"), cand[0].get("steps"))
        rows.append((case, base, cand))
        paired = statistics.median(paired_ratios(base, cand, key))
        logger.info(
            "%-16s %-16s base %.4g  cand %.4g  ratio %.3f  paired %.3f  steps %s",
            case, key, b, c, c / b, paired, steps,
        )  # fmt: skip
    text = table(rows)
    print(text)
    if args.out:
        from ogdenfit.core.atomic import write_text_atomic

        write_text_atomic(Path(args.out), text, mkdir=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
