"""Benchmark: a Treloar (1944) Ogden-3 fit with the analytic Jacobian vs lmfit's finite differences.

Both runs are the same lmfit ``least_squares`` (TRF) call on the same residual, internal
coordinates, bounds, tolerances and start (the data-rescaled default Ogden-3 start, the one
:func:`ogdenfit.fit` polishes from); only ``jac`` differs: the analytic Jacobian chained
through the stability parametrisation, or lmfit's default ``'2-point'`` differences. A second
pair times the whole :func:`ogdenfit.fit` (multi-start of 10 local fits) against the same
thing with every local fit on finite differences.

Also timed: the residual of a batch of 64 parameter vectors (emcee walkers) in one vectorised
call against a loop over them -- what the sampling stage gains.

Usage::

    python benchmarks/bench_fit_jacobian.py [--repeat 15]

Prints a Markdown table; the figures are recorded in benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path
from unittest import mock

import lmfit
import numpy as np
import scipy

import ogdenfit as of
from ogdenfit.fitting import least_squares as fitting
from ogdenfit.fitting import starts as fitting_starts
from ogdenfit.fitting.problem import Problem

DATA = Path(__file__).resolve().parents[1] / "data" / "treloar1944.csv"


def _minimizer(problem: Problem, u0: np.ndarray, analytic: bool) -> lmfit.minimizer.MinimizerResult:
    lo, hi = problem.internal_bounds(u0)
    params = lmfit.Parameters()
    keys = [f"u{i}" for i in range(u0.size)]
    for k, v, a, b in zip(keys, u0, lo, hi, strict=True):
        params.add(k, value=float(v), min=float(a), max=float(b))

    def vec(p):
        return np.array([p[k].value for k in keys])

    def residual(p):
        return problem.residual(problem.from_internal(vec(p)))

    def jac(p):
        u = vec(p)
        return problem.jacobian(problem.from_internal(u)) @ problem.internal_jacobian(u)

    kws = {"x_scale": "jac", "ftol": 1e-10, "xtol": 1e-10, "gtol": 1e-10}
    if analytic:
        kws["jac"] = jac
    mini = lmfit.Minimizer(residual, params, nan_policy="propagate")
    return mini.minimize(method="least_squares", **kws)


def _median_time(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _fd_local_fit(problem, u0, *, max_nfev=None, tol=1e-10):
    """fitting_starts.local_fit with scipy's 2-point differences instead of the Jacobian."""
    from scipy.optimize import least_squares

    u0 = problem.clip_internal(u0)
    lo, hi = problem.internal_bounds(u0)

    def fun(u):
        theta = problem.from_internal(u)
        if not problem.in_support(theta):
            return np.full(problem.n_data, 1e150)
        return problem.residual(theta)

    with np.errstate(over="ignore", invalid="ignore"):
        res = least_squares(
            fun,
            u0,
            jac="2-point",
            bounds=(lo, hi),
            method="trf",
            x_scale="jac",
            ftol=tol,
            xtol=tol,
            gtol=tol,
            max_nfev=max_nfev,
        )
    cost = float(res.cost) if np.all(np.isfinite(res.fun)) else np.inf
    return fitting_starts.LocalRun(
        np.asarray(res.x), cost, int(res.status), int(res.nfev), str(res.message)
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    data = of.load_calibration(DATA)
    problem = Problem("ogden3", data)
    u0 = problem.to_internal(fitting_starts.prepare(problem, problem.x0))

    t_an, r_an = _median_time(lambda: _minimizer(problem, u0, True), args.repeat)
    t_fd, r_fd = _median_time(lambda: _minimizer(problem, u0, False), args.repeat)

    n_fit = max(3, args.repeat // 3)
    t_fit_an, f_an = _median_time(lambda: of.fit("ogden3", data), n_fit)
    fd_polish = lambda pr, u, **kw: (  # noqa: E731
        _minimizer(pr, pr.clip_internal(u), False),
        None,
    )
    with (
        mock.patch.object(fitting_starts, "local_fit", _fd_local_fit),
        mock.patch.object(fitting, "_lmfit_polish", fd_polish),
    ):
        t_fit_fd, f_fd = _median_time(lambda: of.fit("ogden3", data), n_fit)

    theta = np.tile(problem.x0, (64, 1)) * np.exp(
        np.random.default_rng(0).normal(0, 0.01, (64, problem.n_params))
    )
    t_batch, _ = _median_time(lambda: problem.residual(theta), 200)
    t_loop, _ = _median_time(lambda: [problem.residual(t) for t in theta], 20)

    print(
        f"python {platform.python_version()}, numpy {np.__version__}, scipy "
        f"{scipy.__version__}, lmfit {lmfit.__version__}; {platform.machine()}"
    )
    print(
        f"Treloar 1944, {problem.n_data} points, ogden3 (6 parameters); median of "
        f"{args.repeat} runs (whole fits: {n_fit})\n"
    )
    print("| run | Jacobian | wall | nfev | chi2 |")
    print("|---|---|---:|---:|---:|")
    for label, t, r in (
        ("lmfit least_squares from the default start", "analytic", r_an),
        ("", "lmfit 2-point", r_fd),
    ):
        tt = t_an if r is r_an else t_fd
        print(f"| {label} | {t} | {tt * 1e3:.1f} ms | {r.nfev} | {r.chisqr:.6g} |")
    print(
        f"| whole of.fit (10 starts) | analytic | {t_fit_an * 1e3:.0f} ms | - | {f_an.chi2:.6g} |"
    )
    print(f"| | 2-point | {t_fit_fd * 1e3:.0f} ms | - | {f_fd.chi2:.6g} |")
    print(
        f"\nratio (2-point / analytic), one local fit: {t_fd / t_an:.2f}x; whole fit: "
        f"{t_fit_fd / t_fit_an:.2f}x"
    )
    print(
        f"residual of 64 parameter vectors: batched {t_batch * 1e6:.0f} us, loop "
        f"{t_loop * 1e6:.0f} us, {t_loop / t_batch:.1f}x"
    )


if __name__ == "__main__":
    main()
