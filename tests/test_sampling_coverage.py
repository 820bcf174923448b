"""Statistics of the posterior against synthetic truth: interval coverage over many seeds,
agreement with least squares where the posterior is Gaussian, asymmetry factors and limit
points of the bundled synthetic balloons."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats

import ogdenfit as of
from ogdenfit.sampling import ConvergenceWarning, sample

TRUTH = of.Gent(mu=4e5, jm=40.0)


def _binomial_ok(hits: int, n: int, p: float) -> tuple[bool, str]:
    sd = math.sqrt(p * (1 - p) / n)
    frac = hits / n
    return abs(frac - p) <= 3 * sd, f"{hits}/{n} = {frac:.3f}, expected {p} +/- {3 * sd:.3f}"


def test_credible_intervals_cover_the_truth_over_seeds():
    """100 small Gent data sets (30 uniaxial points, Gaussian noise of 1% of the largest
    stress, its level unknown and sampled): the 68% and 95% intervals of mu and jm contain the
    truth about 68% / 95% of the time (within 3 binomial standard deviations).

    Short chains, but many walkers (the cost of a step hardly depends on them): about 400
    effective draws per data set, so the Monte Carlo error of the interval ends is small."""
    n_sets = 100
    lam = np.linspace(1.2, 4.0, 30)
    y = TRUTH.nominal_stress(lam, "uniaxial")
    sd = 0.01 * y.max()
    rng = np.random.default_rng(20240917)
    hits = {(name, lev): 0 for name in ("mu", "jm") for lev in (0.68, 0.95)}
    truth = {"mu": TRUTH.mu, "jm": TRUTH.jm}
    for i in range(n_sets):
        data = (lam, y + sd * rng.standard_normal(lam.size))
        res = of.fit("gent", data, kind="uniaxial", starts=1, limit_points=False)
        assert res.success
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)  # deliberately short chains
            post = sample(
                res,
                n_walkers=32,
                max_steps=150,
                min_steps=150,
                check_every=150,
                progress=False,
                seed=i,
            )
        assert post.names == ("mu", "jm", "noise")
        for name in ("mu", "jm"):
            for lev in (0.68, 0.95):
                lo, hi = post.interval(name, lev)
                hits[(name, lev)] += int(lo <= truth[name] <= hi)
    for (name, lev), h in hits.items():
        ok, text = _binomial_ok(h, n_sets, lev)
        assert ok, f"{name} {lev:.0%} interval coverage {text}"


def test_posterior_agrees_with_least_squares_on_a_well_determined_problem():
    """Gent on 60 points in two modes with known sigma: the posterior is nearly Gaussian, so
    its median is the least-squares optimum and its spread the (unscaled) standard error; the
    limit point of the tension agrees with the fit's delta-method estimate."""
    rng = np.random.default_rng(7)
    from ogdenfit.fitting_data import as_observations, combine

    parts = []
    for mode in ("uniaxial", "equibiaxial"):
        lam = np.linspace(1.1, 3.5, 30)
        y = TRUTH.nominal_stress(lam, mode)
        s = 0.01 * y.max()
        parts.append(
            as_observations(
                (lam, y + s * rng.standard_normal(lam.size), np.full(30, s)),
                kind=mode,
                chamber=mode,
            )
        )
    res = of.fit("gent", combine(parts), starts=1)
    assert res.weighting == "sigma" and not res.covariance_scaled
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)  # must converge by itself
        post = sample(res, progress=False, seed=3, n_walkers=16, tau_rtol=0.02)
    assert post.converged
    conv = post.convergence
    assert conv.n_steps > conv.tau_factor * conv.max_tau
    s = post.summary()
    for name in ("mu", "jm"):
        se = res.stderr[name]
        assert abs(s.loc[name, "median"] - res.params[name]) < 0.2 * se, name
        assert s.loc[name, "sd"] == pytest.approx(se, rel=0.15), name
    lp = res.limit_points[0]
    d = post.derived_summary(max_draws=600)
    assert abs(d.loc["lam_A", "median"] - lp.lam_a) < 0.3 * lp.lam_a_err
    assert d.loc["lam_A", "sd"] == pytest.approx(lp.lam_a_err, rel=0.25)
    assert abs(d.loc["T_A", "median"] - lp.p_a) < 0.3 * lp.p_a_err


def test_asymmetry_factors_and_limit_points_of_synthetic_balloons():
    """Four chambers of one Ogden-2 law with asymmetry c = 0, 0.1, 0.3, -0.15: the posterior
    intervals (99.7%) contain the true c of every chamber and its true limit pressures."""
    data = of.datasets.load("synthetic_balloons")
    truth = of.datasets.truth("synthetic_balloons")
    res = of.fit("ogden2", data, starts=4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        post = sample(res, max_steps=1500, min_steps=1500, check_every=500, progress=False)
    assert set(post.names) >= {"c[B]", "c[C]", "c[D]"}
    d = post.derived(max_draws=400)
    for ch, info in truth["chambers"].items():
        if ch != truth["reference_chamber"]:
            lo, hi = post.interval(f"c[{ch}]", 0.997)
            assert lo <= info["c"] <= hi, (ch, lo, hi, info["c"])
        pa = d[f"p_A[{ch}]"].to_numpy()
        lo, hi = np.quantile(pa, [0.0015, 0.9985])
        assert lo <= info["p_a_Pa"] <= hi, (ch, lo, hi, info["p_a_Pa"])
        # p_A of a chamber is (1 + c) (d0/r0) T_A: the same lam_A for every chamber
        np.testing.assert_allclose(d[f"lam_A[{ch}]"], d["lam_A[A]"])


def test_posterior_is_the_exact_student_t_of_a_linear_model():
    """Neo-Hookean uniaxial stress is linear in mu: with a flat prior on mu and the Jeffreys
    prior on the noise level k, the marginal posterior of mu is exactly Student's t with
    n - 1 degrees of freedom around the least-squares value, scaled by its (scaled) standard
    error, and chi2_min / k**2 is chi-square with n - 1 degrees of freedom. The draws' CDF at
    the 2.5/16/50/84/97.5 % quantiles of those laws is checked to 4 Monte Carlo standard
    deviations (from the run's effective sample size).

    This caught emcee 3.1.6's DESnookerMove (20 % of the default moves until then): with it
    the CDF at the 16 % quantile is about 8 standard deviations off (30 with that move
    alone), central intervals about 6 % too narrow. The check also rejects the same draws
    against a normal law (a t with 7 degrees of freedom is not one)."""
    lam = np.linspace(1.2, 4.0, 8)
    y = of.NeoHookean(mu=4e5).nominal_stress(lam, "uniaxial")
    noisy = y + 0.01 * y.max() * np.random.default_rng(3).standard_normal(lam.size)
    res = of.fit("neo-hookean", (lam, noisy), kind="uniaxial", starts=1, limit_points=False)
    assert res.dof == 7 and res.covariance_scaled
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)  # a fixed length: 2000 steps
        post = sample(res, n_walkers=128, max_steps=2000, min_steps=2000, progress=False)
    qs = np.array([0.025, 0.16, 0.5, 0.84, 0.975])
    z = (post.draws(["mu"])[:, 0] - res.params["mu"]) / res.stderr["mu"]
    k = post.draws(["noise"])[:, 0] / math.sqrt(res.redchi)
    laws = {
        "mu": (z, stats.t.ppf(qs, 7)),
        "noise": (k, np.sqrt(7 / stats.chi2.ppf(1 - qs, 7))),
    }
    ess = dict(zip(post.names, post.convergence.ess, strict=True))
    for name, (x, quantiles) in laws.items():
        assert ess[name] > 10_000, ess
        frac = np.array([np.mean(x < q) for q in quantiles])
        tol = 4 * np.sqrt(qs * (1 - qs) / ess[name])
        assert np.all(np.abs(frac - qs) <= tol), (name, frac, qs, tol)
    frac_normal = np.array([np.mean(z < q) for q in stats.norm.ppf(qs)])
    assert np.any(np.abs(frac_normal - qs) > 4 * np.sqrt(qs * (1 - qs) / ess["mu"]))
