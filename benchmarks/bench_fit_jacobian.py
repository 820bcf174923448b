"""Benchmark: a Treloar (1944) Ogden-3 fit with the analytic Jacobian vs lmfit's finite differences.

Both runs are the same lmfit ``least_squares`` (TRF) call on the same residual, internal
coordinates, bounds, tolerances and start (the data-rescaled default Ogden-3 start, the one
:func:`ogdenfit.fit` polishes from); only ``jac`` differs: the analytic Jacobian chained
through the stability parametrisation, or lmfit's default ``'2-point'`` differences. A second
pair times the whole :func:`ogdenfit.fit` (multi-start of 10 local fits and the polish)
against the same fit with :meth:`Problem.jacobian <ogdenfit.fitting.problem.Problem.jacobian>`
replaced by forward differences of :meth:`Problem.residual` (one residual per parameter, the
step of scipy's ``'2-point'``): every local fit, the polish, the start's modulus rescaling and
the covariance then use finite differences.

Also timed: the residual of a batch of 64 parameter vectors (emcee walkers) in one vectorised
call against a loop over them -- what the sampling stage gains.

Only public API: ``ogdenfit.fit``, the dataset loader, :class:`ogdenfit.fitting.problem.Problem`
and :func:`ogdenfit.fitting.starts.prepare`.

Usage::

    python benchmarks/bench_fit_jacobian.py [--repeat 15]
    python benchmarks/bench_fit_jacobian.py --tiny     # every timing once (a smoke run)

Prints a Markdown table; the figures are recorded in benchmarks/README.md. Exits 1 when the
finite-difference and analytic fits disagree on the optimum (chi-square to 1e-6).
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
import time
from unittest import mock

import lmfit
import numpy as np
import scipy

import ogdenfit as of
from ogdenfit.fitting.problem import Problem
from ogdenfit.fitting.starts import prepare

#: forward-difference step of scipy's ``'2-point'``: sqrt(eps) * max(1, |x|)
FD_STEP = math.sqrt(np.finfo(float).eps)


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


def fd_jacobian(problem: Problem, theta) -> np.ndarray:
    """``d residual / d theta`` (n, p) by forward differences, one residual per parameter.

    The step is scipy's ``'2-point'`` one, ``sqrt(eps) max(1, |theta_i|)``, taken backwards
    where the forward point leaves the support. Stands in for :meth:`Problem.jacobian`.
    """
    t = np.asarray(theta, dtype=float)
    r0 = problem.residual(t)
    jac = np.empty((r0.size, t.size))
    for i in range(t.size):
        h = FD_STEP * max(1.0, abs(t[i]))
        tp = t.copy()
        tp[i] += h
        if not problem.in_support(tp):
            tp[i] = t[i] - h
            h = -h
        jac[:, i] = (problem.residual(tp) - r0) / h
    return jac


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--tiny", action="store_true", help="every timing once, 2-start fits")
    args = ap.parse_args(argv)
    repeat = 1 if args.tiny else args.repeat
    n_fit = 1 if args.tiny else max(3, repeat // 3)
    starts = 2 if args.tiny else 10
    data = of.datasets.load("treloar1944")
    problem = Problem("ogden3", data)
    u0 = problem.to_internal(prepare(problem, problem.x0))

    t_an, r_an = _median_time(lambda: _minimizer(problem, u0, True), repeat)
    t_fd, r_fd = _median_time(lambda: _minimizer(problem, u0, False), repeat)

    t_fit_an, f_an = _median_time(lambda: of.fit("ogden3", data, starts=starts), n_fit)
    with mock.patch.object(Problem, "jacobian", fd_jacobian):
        t_fit_fd, f_fd = _median_time(lambda: of.fit("ogden3", data, starts=starts), n_fit)

    theta = np.tile(problem.x0, (64, 1)) * np.exp(
        np.random.default_rng(0).normal(0, 0.01, (64, problem.n_params))
    )
    t_batch, _ = _median_time(lambda: problem.residual(theta), 1 if args.tiny else 200)
    t_loop, _ = _median_time(lambda: [problem.residual(t) for t in theta], 1 if args.tiny else 20)

    print(
        f"python {platform.python_version()}, numpy {np.__version__}, scipy "
        f"{scipy.__version__}, lmfit {lmfit.__version__}; {platform.machine()}"
    )
    print(
        f"Treloar 1944, {problem.n_data} points, ogden3 (6 parameters); median of "
        f"{repeat} runs (whole fits: {n_fit})\n"
    )
    print("| run | Jacobian | wall | nfev | chi2 |")
    print("|---|---|---:|---:|---:|")
    print(
        f"| lmfit least_squares from the default start | analytic | {t_an * 1e3:.1f} ms | "
        f"{r_an.nfev} | {r_an.chisqr:.6g} |"
    )
    print(f"| | lmfit 2-point | {t_fd * 1e3:.1f} ms | {r_fd.nfev} | {r_fd.chisqr:.6g} |")
    print(
        f"| whole of.fit ({starts} starts) | analytic | {t_fit_an * 1e3:.0f} ms | - | "
        f"{f_an.chi2:.6g} |"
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
    pairs = ((r_an.chisqr, r_fd.chisqr), (f_an.chi2, f_fd.chi2))
    if not all(math.isclose(a, b, rel_tol=1e-6) for a, b in pairs):
        print(f"FAILED: analytic and finite-difference optima differ: {pairs}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
