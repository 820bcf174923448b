"""Sampling benchmark: vectorised log-probability, and a converged Ogden-3 posterior.

Treloar (1944), all three modes (56 points), Ogden-3 fitted by least squares (``of.fit``,
default multi-start), then:

1. **Log-probability throughput**, vectorised vs per walker, in one run: the same
   :class:`ogdenfit.sampling.target.Target` called once on a batch of walkers (what emcee
   does with ``vectorize=True``) against one call per walker (emcee's default interface);
   batches of 18 and 36 walkers (emcee calls it with half the ensemble at a time). Also the
   same ratio for whole emcee runs (``vectorize=True`` vs ``False``, 36 walkers, 300 steps).
2. **Converged posterior**: ``of.sample(res)`` with its defaults (DE moves, one noise level,
   run until longer than 50 tau and tau stable to 1%) for several seeds: wall time, steps,
   max tau, min ESS and ESS per second; the same with the stretch move for comparison.

Run: ``python benchmarks/bench_sampling.py [--seeds 3]`` (a few minutes on 2 cores).
Results are printed as markdown rows for benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

import ogdenfit as of
from ogdenfit.sampling.sampler import ConvergenceWarning, sample
from ogdenfit.sampling.target import Target, noise_model


def _timeit(fn, repeat: int, number: int) -> float:
    """Median over ``repeat`` of the mean time of ``number`` calls, s."""
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t) / number)
    return statistics.median(out)


def throughput(res) -> list[str]:
    problem = res.problem
    target = Target(problem, res.x, noise_model(problem, "fit", "chamber"))
    rng = np.random.default_rng(0)
    k0 = np.sqrt(res.redchi)
    centre = target.to_coords(res.x[None, :], np.array([[np.log(k0)]]))[0]
    rows = []
    for m in (18, 36):
        x = centre + 1e-3 * rng.standard_normal((m, centre.size))
        assert np.allclose(target(x), [target.scalar(r) for r in x], rtol=1e-12)
        vec = _timeit(lambda x=x: target(x), repeat=7, number=200)
        per = _timeit(lambda x=x: [target.scalar(r) for r in x], repeat=7, number=20)
        rows.append(
            f"| log-probability, batch of {m} walkers | {vec * 1e6:.0f} us | {per * 1e6:.0f} us "
            f"| {per / vec:.1f}x | {m / vec:.3g} / {m / per:.3g} |"
        )
    import emcee

    walls = {}
    for vectorize in (True, False):
        t_runs = []
        for rep in range(3):
            fn = target if vectorize else target.scalar
            x0 = centre + 1e-4 * np.random.default_rng(rep).standard_normal((36, centre.size))
            sampler = emcee.EnsembleSampler(36, centre.size, fn, vectorize=vectorize)
            t = time.perf_counter()
            sampler.run_mcmc(x0, 300, progress=False)
            t_runs.append(time.perf_counter() - t)
        walls[vectorize] = statistics.median(t_runs)
    rows.append(
        f"| emcee run, 36 walkers x 300 steps | {walls[True]:.2f} s | {walls[False]:.2f} s | "
        f"{walls[False] / walls[True]:.1f}x | {36 * 300 / walls[True]:.3g} / "
        f"{36 * 300 / walls[False]:.3g} |"
    )
    return rows


def converged(res, seeds: int, moves: str) -> tuple[list[str], str]:
    rows = []
    walls, esss, rates, steps, taus = [], [], [], [], []
    for seed in range(seeds):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            t = time.perf_counter()
            post = sample(res, seed=seed, moves=moves, progress=False)
            wall = time.perf_counter() - t
        c = post.convergence
        flag = "yes" if post.converged else f"NO ({len(caught)} warning)"
        rows.append(
            f"| {moves} | {seed} | {wall:.1f} s | {c.n_steps} | {c.max_tau:.0f} | "
            f"{c.min_ess:.0f} | {c.min_ess / wall:.0f} | {c.mean_acceptance:.2f} | {flag} |"
        )
        walls.append(wall)
        esss.append(c.min_ess)
        rates.append(c.min_ess / wall)
        steps.append(c.n_steps)
        taus.append(c.max_tau)
    med = (
        f"| **{moves}, median** | | **{statistics.median(walls):.1f} s** | "
        f"{statistics.median(steps):.0f} | {statistics.median(taus):.0f} | "
        f"{statistics.median(esss):.0f} | **{statistics.median(rates):.0f}** | | |"
    )
    return rows, med


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="converged runs per move (default 3)")
    args = ap.parse_args()
    data = of.datasets.load("treloar1944")
    t = time.perf_counter()
    res = of.fit("ogden3", data)
    print(f"least squares: {time.perf_counter() - t:.2f} s, rmse {res.rmse:.4g} Pa")
    print("\n| what | vectorised | per walker | ratio | walkers per s (vec / per) |")
    print("|---|---:|---:|---:|---:|")
    for row in throughput(res):
        print(row)
    print("\n| moves | seed | wall | steps | max tau | min ESS | ESS/s | acceptance | converged |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    meds = []
    for moves in ("de", "stretch"):
        rows, med = converged(res, args.seeds, moves)
        for row in rows:
            print(row)
        meds.append(med)
    for med in meds:
        print(med)


if __name__ == "__main__":
    main()
