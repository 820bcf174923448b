"""Benchmark: ``ogdenfit.fit_trajectory`` on the bundled recordings from a rough start.

Each case loads a bundled synthetic recording (``of.datasets.load``; truth from scipy Radau
at rtol 1e-10, read from ``data/recordings/<name>_truth.json``), builds the truth's chain
with every asymmetry factor ``c = 0`` and the viscosity doubled (the rough start: the
truth's c2 = 0.3 and 1.2 Pa s are 100 % off), and fits it with the default data-driven
start. Reported per case: the median wall time over the rounds, the simulations run (fit,
Jacobians, starts, checks), redchi, and whether every truth value lies inside its 95 %
interval. The baseline, measured in the same process, is one replay of the recording with
the truth's chain (``of.replay``): the ratio says how many replays a fit costs.

Cases:

1. ``chain3_asym`` (N = 3, free c2, c3, viscosity; plus the pump-switch nuisance volume),
   ``--rounds`` times: the timed acceptance case (< 20 s on 2 cores).
2. once each: ``chain2_slow``, ``chain5_slow`` (N = 5, 6 free), ``chain3_camera`` (camera
   radii, no pressure, clock offset free), and ``chain3_asym`` from ``start="chain"`` (the
   rough chain's own values: a wrong basin, after which the fit restarts from the data).
3. coverage: ``--coverage`` synthetic recordings of the chain3_asym chain (programmed
   protocol simulated at rtol 1e-10, new frames and noise each, as the bundled files are
   made), each fitted from the rough start; how often the truth lies inside the 95 %
   intervals (should be about 95 %) and the mean and sd of ``(fit - truth) / stderr``
   (about 0 and 1 when the errors are honest).

Only public API. Usage::

    python benchmarks/bench_trajectory_fit.py [--rounds 5] [--coverage 20] [--frames 1500]
    python benchmarks/bench_trajectory_fit.py --tiny     # chain2_slow, one round, 1 synthetic

Prints a Markdown table. Exits 1 when a truth value lies outside its 95 % interval.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

import ogdenfit as of

RECORDINGS = Path(__file__).resolve().parents[1] / "data" / "recordings"


def truth_of(name: str) -> dict:
    return json.loads((RECORDINGS / f"{name}_truth.json").read_text(encoding="utf-8"))


def chain_of(truth: dict) -> of.Chain:
    law = of.laws.from_dict(truth["law"])
    chambers = [of.Chamber(law, r0=c["r0_m"], d0=c["d0_m"], c=c["c"]) for c in truth["chambers"]]
    tubes = [of.Tube(t["length_m"], t["radius_m"]) for t in truth["tubes"]]
    fluid = of.Fluid(truth["fluid"]["viscosity_Pa_s"], truth["fluid"]["density_kg_m3"])
    return of.Chain(chambers, tubes=tubes, fluid=fluid)


def rough(chain: of.Chain) -> of.Chain:
    chambers = [of.Chamber(ch.law, r0=ch.r0, d0=ch.d0, c=0.0) for ch in chain.chambers]
    return of.Chain(
        chambers, tubes=chain.tubes, fluid=of.Fluid(2 * chain.fluid.viscosity, chain.fluid.density)
    )


def truth_values(truth: dict) -> dict[str, float]:
    want = {f"c{i + 1}": ch["c"] for i, ch in enumerate(truth["chambers"])}
    want["viscosity"] = truth["fluid"]["viscosity_Pa_s"]
    want["offset"] = truth.get("clock_offset_s", 0.0)
    return want


def run_case(name: str, free: list[str], rounds: int, start: str | None = None) -> dict:
    truth = truth_of(name)
    rec = of.datasets.load(name)
    chain = chain_of(truth)
    bad = rough(chain)
    of.replay(chain, rec)  # warm-up (compiles the kernel on a cold cache)
    base = []
    for _ in range(max(rounds, 3)):
        t0 = time.perf_counter()
        of.replay(chain, rec, rtol=1e-8)
        base.append(time.perf_counter() - t0)
    times, fit = [], None
    for _ in range(rounds):
        t0 = time.perf_counter()
        fit = of.fit_trajectory(bad, rec, free=free, start=start)
        times.append(time.perf_counter() - t0)
    want = truth_values(truth)
    inside = all(
        fit.intervals[k][0] <= want[k] <= fit.intervals[k][1] for k in fit.names if k in want
    )
    worst = max(
        (abs(fit.params[k] - want[k]) / fit.stderr[k] for k in fit.names if k in want),
        default=0.0,
    )
    return {
        "name": name + ("" if start is None else f" (start={start!r})"),
        "n": chain.n,
        "free": ", ".join(fit.names),
        "median": statistics.median(times),
        "range": (min(times), max(times)),
        "rounds": rounds,
        "replay": statistics.median(base),
        "nfev": fit.nfev,
        "redchi": fit.redchi,
        "inside": inside,
        "worst": worst,
        "flags": len(fit.identifiability),
        "notes": fit.notes,
        "fit": fit,
    }


def synthetic(chain: of.Chain, n_frames: int, rng: np.random.Generator) -> of.Recording:
    """A recording like the bundled ones: the chain under the paper's programmed protocol
    (3e-9 m^3/s, hold 2e4 s), Gamma(4) frame gaps (the pump switches inside gaps), stretch
    sd sqrt(0.005^2 + (0.005 lam)^2), pressure sd sqrt((50 Pa)^2 + (0.01 p)^2)."""
    proto = of.Protocol.inflate_hold_deflate(chain, rate=3e-9, hold=2e4)
    truth = of.simulate(chain, proto, rtol=1e-10)
    t = np.concatenate(([0.0], np.cumsum(rng.gamma(4.0, 1.0, n_frames - 1))))
    t = t * (truth.t_end / t[-1])
    pieces = proto.resolve(chain.fluid, float(np.sum(chain.volume0)))
    edges = np.array([p.t0 for p in pieces])
    q = np.array([pieces[k].q0 for k in np.searchsorted(edges, t, side="right") - 1])
    lam = chain.stretch(truth.volumes_at(t))
    p = np.column_stack([ch.pressure(lam[:, j]) for j, ch in enumerate(chain.chambers)])
    lam = lam + np.sqrt(0.005**2 + (0.005 * lam) ** 2) * rng.standard_normal(lam.shape)
    p = p + np.sqrt(50.0**2 + (0.01 * p) ** 2) * rng.standard_normal(p.shape)
    cols = {"time [s]": t, "inflow [m^3/s]": q}
    cols.update({f"stretch_{i + 1}": lam[:, i] for i in range(chain.n)})
    cols.update({f"pressure_{i + 1} [Pa]": p[:, i] for i in range(chain.n)})
    return of.load_recording(pd.DataFrame(cols), name="synthetic")


def coverage(k: int, n_frames: int, seed: int) -> dict:
    """Fits of ``k`` synthetic chain3_asym recordings (new noise and frames each) from the
    rough start: how often each truth value lies inside its 95 % interval."""
    truth = truth_of("chain3_asym")
    chain = chain_of(truth)
    want = truth_values(truth)
    rng = np.random.default_rng(seed)
    hits: dict[str, int] = {}
    z: dict[str, list[float]] = {}
    times = []
    for _ in range(k):
        rec = synthetic(chain, n_frames, rng)
        t0 = time.perf_counter()
        fit = of.fit_trajectory(rough(chain), rec, free=["c", "viscosity"])
        times.append(time.perf_counter() - t0)
        for name in fit.names:
            if name not in want:
                continue
            lo, hi = fit.intervals[name]
            hits[name] = hits.get(name, 0) + int(lo <= want[name] <= hi)
            z.setdefault(name, []).append((fit.params[name] - want[name]) / fit.stderr[name])
    return {"k": k, "hits": hits, "z": z, "median": statistics.median(times)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=5, help="rounds of the timed case")
    ap.add_argument("--tiny", action="store_true", help="chain2_slow, one round (smoke run)")
    ap.add_argument(
        "--coverage", type=int, default=20, help="synthetic recordings of the coverage study"
    )
    ap.add_argument("--frames", type=int, default=1500, help="frames of a synthetic recording")
    args = ap.parse_args(argv)
    if args.tiny:
        args.coverage, args.frames = 1, 600
    if args.tiny:
        cases = [("chain2_slow", ["c", "viscosity"], 1, None)]
    else:
        cases = [
            ("chain3_asym", ["c", "viscosity"], args.rounds, None),
            ("chain2_slow", ["c", "viscosity"], 1, None),
            ("chain5_slow", ["c", "viscosity"], 1, None),
            ("chain3_camera", ["c", "viscosity", "offset"], 1, None),
            ("chain3_asym", ["c", "viscosity"], 1, "chain"),
        ]
    print(
        f"# fit_trajectory, rough start (c = 0, viscosity x2); {platform.python_version()}, "
        f"{os.cpu_count()} cores, ogdenfit {of.__version__}\n"
    )
    print(
        "| recording | N | free | fit median s (range, rounds) | simulations | one replay s "
        "| fit / replay | redchi | truth in 95 % | worst |dev|/sd | flags |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ok = True
    for name, free, rounds, start in cases:
        r = run_case(name, free, rounds, start)
        ok &= r["inside"]
        lo, hi = r["range"]
        print(
            f"| {r['name']} | {r['n']} | {r['free']} | {r['median']:.2f} ({lo:.2f}-{hi:.2f}, "
            f"{r['rounds']}) | {r['nfev']} | {r['replay']:.4f} | {r['median'] / r['replay']:.0f} "
            f"| {r['redchi']:.3f} | {'yes' if r['inside'] else 'NO'} | {r['worst']:.2f} "
            f"| {r['flags']} |",
            flush=True,
        )
        for note in r["notes"]:
            if "restarted" in note:
                print(f"|  | | note: {note} | | | | | | | | |")
    if args.coverage > 0:
        cov = coverage(args.coverage, args.frames, seed=20261223)
        print(
            f"\ncoverage of the 95 % intervals: {cov['k']} synthetic chain3_asym recordings "
            f"({args.frames} frames, own noise and frame times each), rough start; median fit "
            f"{cov['median']:.2f} s\n"
        )
        print("| parameter | truth inside | mean z | sd of z |")
        print("|---|---|---|---|")
        for name, n_in in cov["hits"].items():
            zz = np.array(cov["z"][name])
            print(
                f"| {name} | {n_in} of {cov['k']} | {zz.mean():+.2f} | "
                f"{zz.std(ddof=1) if zz.size > 1 else float('nan'):.2f} |"
            )
    if not ok:
        print("a truth value lies outside its 95 % interval", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
