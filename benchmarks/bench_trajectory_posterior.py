"""Benchmark: the emcee posterior of a trajectory fit (``TrajectoryFit.sample``).

1. Simulations per second of the fit's residual (``fit.model.residual``: one simulation of
   the chain under the recording's pump, compiled simulator, plus the residual at the
   frames), serially in this process and over a ``multiprocessing`` pool of 2 workers, on the
   same batch of parameter vectors, in interleaved rounds: the median of each and the median
   of the per-round paired ratios. The same end to end: ``fit.sample(16, n_steps,
   processes=1)`` against ``processes=2`` (the chains are checked to be identical).
2. One converged posterior of the bundled 3-chamber recording ``chain3_asym`` (c2, c3 and
   the viscosity free, plus the pump-switch volume the fit adds as a nuisance parameter),
   run until it is longer than 50 tau with tau stable to 5 %, on 2 processes: wall time,
   tau, ESS, acceptance, split R-hat, medians against the truth (c2 = 0.3, c3 = 0,
   1.2 Pa s).

Only public API (``of.fit_trajectory``, ``of.datasets.load``, ``TrajectoryFit.sample`` and
``.model.residual``, ``of.simulate``, ``of.Recording``). Usage::

    python benchmarks/bench_trajectory_posterior.py             # ~3-5 minutes on 2 cores
    python benchmarks/bench_trajectory_posterior.py --tiny      # seconds: a synthetic
                                                                # N = 2 recording, short runs

Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

import ogdenfit as of

ROOT = Path(__file__).resolve().parents[1]
MU = {
    "mu_1": 0.63e6,
    "mu_2": 0.0012e6,
    "mu_3": -0.01e6,
    "alpha_1": 1.3,
    "alpha_2": 5.0,
    "alpha_3": -2.0,
}


def chain_of(truth: dict) -> of.Chain:
    law = of.laws.from_dict(truth["law"])
    chambers = [of.Chamber(law, r0=c["r0_m"], d0=c["d0_m"], c=c["c"]) for c in truth["chambers"]]
    tubes = [of.Tube(t["length_m"], t["radius_m"]) for t in truth["tubes"]]
    fluid = of.Fluid(truth["fluid"]["viscosity_Pa_s"], truth["fluid"]["density_kg_m3"])
    return of.Chain(chambers, tubes=tubes, fluid=fluid)


def synthetic_case(seed: int = 7, n_frames: int = 200):
    """An N = 2 chain (c = 0, 0.1; 1.2 Pa s) and a noisy recording of it (sd 0.005)."""
    law = of.laws.from_dict({"law": "ogden3", "params": MU})
    chain = of.Chain(
        [of.Chamber(law, r0=0.01, d0=3e-4, c=c) for c in (0.0, 0.1)],
        tubes=[of.Tube(0.4, 1.5e-3)],
        fluid=of.Fluid(1.2, 1260.0),
    )
    rng = np.random.default_rng(seed)
    proto = of.Protocol.inflate_hold_deflate(chain, rate=3e-9, hold=2e4, overshoot=1.3)
    traj = of.simulate(chain, proto)
    t = np.concatenate([[0.0], np.cumsum(rng.gamma(4.0, 1.0, n_frames - 1))]) * 1.0
    t *= traj.t_end / t[-1]
    sw = np.array([p.t0 for p in traj.pieces[1:]])
    t = np.unique(np.concatenate([t, sw - 1.0, sw + 1.0]))
    df = traj.at(t)
    cols = {"time_s": t, "inflow_m3_s": df["inflow"].to_numpy()}
    for i in range(chain.n):
        cols[f"stretch_{i + 1}"] = df[f"stretch_{i + 1}"].to_numpy() + 0.005 * rng.standard_normal(
            t.size
        )
    rec = of.Recording(pd.DataFrame(cols), name="synthetic")
    return chain, rec, {"c2": 0.1, "viscosity": 1.2}


# ---- pool workers (module level: they pickle by reference)
_MODEL = None


def _init(model) -> None:
    global _MODEL
    _MODEL = model


def _residual_norm(theta) -> float:
    return float(np.sum(_MODEL.residual(theta) ** 2))


def throughput(fit, n_batch: int, rounds: int, n_steps: int) -> list[str]:
    model = fit.model
    rng = np.random.default_rng(0)
    chol = np.linalg.cholesky(fit.theta_covariance)
    batch = [fit.theta + chol @ rng.standard_normal(fit.theta.size) for _ in range(n_batch)]
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    serial, pooled, ratios = [], [], []
    with ctx.Pool(2, initializer=_init, initargs=(model,)) as pool:
        pool.map(_residual_norm, batch[:2])  # warm the workers
        for r in range(rounds):
            order = ("serial", "pool") if r % 2 == 0 else ("pool", "serial")
            got = {}
            for which in order:
                t0 = time.perf_counter()
                if which == "serial":
                    a = [float(np.sum(model.residual(x) ** 2)) for x in batch]
                else:
                    b = pool.map(_residual_norm, batch)
                got[which] = n_batch / (time.perf_counter() - t0)
            if a != b:
                raise SystemExit("pool and serial residuals differ")
            serial.append(got["serial"])
            pooled.append(got["pool"])
            ratios.append(got["pool"] / got["serial"])
    rows = [
        "| measurement | 1 process | 2 processes | ratio (median of paired) |",
        "|---|---|---|---|",
        f"| residual evaluations / s ({n_batch} per round, {rounds} rounds) | "
        f"{statistics.median(serial):.1f} | {statistics.median(pooled):.1f} | "
        f"{statistics.median(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f}) |",
    ]
    # end to end: the sampler with processes=1 and 2 (pool start-up included)
    e1, e2, er = [], [], []
    for r in range(rounds):
        order = (1, 2) if r % 2 == 0 else (2, 1)
        got = {}
        for procs in order:
            t0 = time.perf_counter()
            post = fit.sample(16, n_steps, seed=r, processes=procs, n_derived=0)
            dt = time.perf_counter() - t0
            got[procs] = (post.convergence.n_evaluations / dt, post.chain)
        if not np.array_equal(got[1][1], got[2][1]):
            raise SystemExit("processes=1 and processes=2 gave different chains")
        e1.append(got[1][0])
        e2.append(got[2][0])
        er.append(got[2][0] / got[1][0])
    rows.append(
        f"| fit.sample(16 walkers x {n_steps} steps): simulations / s | "
        f"{statistics.median(e1):.1f} | {statistics.median(e2):.1f} | "
        f"{statistics.median(er):.2f} (range {min(er):.2f}-{max(er):.2f}); chains identical |"
    )
    return rows


def converged_run(
    fit,
    truth: dict,
    max_steps: int,
    check_every: int,
    n_derived: int = 200,
    walkers: int = 16,
    rtol: float | None = None,
) -> tuple[list[str], bool]:
    t0 = time.perf_counter()
    post = fit.sample(
        walkers,
        None,
        seed=1,
        processes=2,
        max_steps=max_steps,
        check_every=check_every,
        n_derived=n_derived,
        simulate_kwargs=None if rtol is None else {"rtol": rtol},
    )
    wall = time.perf_counter() - t0
    conv = post.convergence
    rows = [
        f"posterior: {conv.n_walkers} walkers x {conv.n_steps} steps, "
        f"{conv.n_evaluations} simulations + {post.n_derived} re-simulated draws, "
        f"wall {wall:.1f} s on 2 processes (simulation rtol "
        f"{fit.model.simulate_kwargs.get('rtol') if rtol is None else rtol:g}); "
        f"converged = {post.converged} "
        f"(50 max(tau) = {50 * conv.max_tau:.0f} steps); mean acceptance "
        f"{conv.mean_acceptance:.3f}; burn {conv.burn}, thin {conv.thin}",
        "",
        "| parameter | truth | fit +- stderr | posterior median [95 % CI] | tau (steps) | ESS "
        "| split R-hat |",
        "|---|---|---|---|---|---|---|",
    ]
    for j, k in enumerate(post.names):
        lo, hi = post.intervals[k]
        tr = truth.get(k)
        rows.append(
            f"| {k} | {'' if tr is None else f'{tr:g}'} | {fit.params[k]:.6g} +- "
            f"{fit.stderr[k]:.2g} | {post.medians[k]:.6g} [{lo:.6g}, {hi:.6g}] | "
            f"{conv.tau[j]:.1f} | {conv.ess[j]:.0f} | {post.r_hat[j]:.3f} |"
        )
    if post.transitions:
        rows += ["", "| transition | posterior median [95 % CI] (s) |", "|---|---|"]
        rows += [
            f"| chamber {t.chamber} {t.before} -> {t.after} | {t.median:.6g} "
            f"[{t.low:.6g}, {t.high:.6g}] |"
            for t in post.transitions
        ]
    if post.warnings:
        rows += [""] + [f"- {w}" for w in post.warnings]
    return rows, post.converged


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="seconds: synthetic N = 2, short runs")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--part", choices=("all", "throughput", "posterior"), default="all")
    ap.add_argument("--walkers", type=int, default=16, help="walkers of the converged run")
    ap.add_argument("--rtol", type=float, default=None, help="simulation rtol while sampling")
    args = ap.parse_args(argv)
    print(
        f"# trajectory posterior benchmark ({platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}, ogdenfit "
        f"{of.__version__}); load average at start {os.getloadavg()[0]:.2f} (other jobs on "
        "the machine slow both timings and the 2-process ratio)\n"
    )
    if args.tiny:
        chain, rec, truth = synthetic_case()
        fit = of.fit_trajectory(chain, rec, free=["c", "viscosity"], start="chain", noise=0.005)
        rows = throughput(fit, n_batch=8, rounds=2, n_steps=3)
        print("\n".join(rows) + "\n")
        rows, _ = converged_run(fit, truth, max_steps=20, check_every=10, n_derived=20)
        print("\n".join(rows))
        return 0
    truth_json = json.loads((ROOT / "data/recordings/chain3_asym_truth.json").read_text())
    rec = of.datasets.load("chain3_asym")
    t0 = time.perf_counter()
    fit = of.fit_trajectory(chain_of(truth_json), rec, free=["c", "viscosity"])
    print(f"fit_trajectory (data start): {time.perf_counter() - t0:.1f} s, {fit!r}\n")
    ok = True
    if args.part in ("all", "throughput"):
        print("\n".join(throughput(fit, n_batch=64, rounds=args.rounds, n_steps=10)) + "\n")
    if args.part in ("all", "posterior"):
        truth = {"c2": 0.3, "c3": 0.0, "viscosity": 1.2}
        rows, ok = converged_run(fit, truth, 3000, 100, walkers=args.walkers, rtol=args.rtol)
        print("\n".join(rows))
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
