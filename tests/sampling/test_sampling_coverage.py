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
from ogdenfit.sampling.sampler import ConvergenceWarning, sample

TRUTH = of.Gent(mu=4e5, jm=40.0)


#: coverage checks reject at two-sided binomial probability below this (3 normal standard
#: deviations); with the fixed seeds each check either passes or fails deterministically
ALPHA = 0.0027


def _binomial_ok(hits: int, n: int, p: float) -> tuple[bool, str]:
    """Exact two-sided binomial test of ``hits`` of ``n`` against rate ``p``."""
    pval = stats.binomtest(hits, n, p).pvalue
    return pval >= ALPHA, f"{hits}/{n} = {hits / n:.3f}, expected {p} (binomial p = {pval:.2g})"


def test_credible_intervals_cover_the_truth_over_seeds():
    """150 small Gent data sets (30 uniaxial points plus the stress-free reference point,
    Gaussian noise of 1 % of the largest stress, its level unknown and sampled), each from its
    own truth (mu log-uniform in 2e5-6e5 Pa, jm in 25-80) that neither the fit (it starts
    from an unrelated law) nor the sampler sees: the 68 % and 95 % intervals of mu, jm and
    the noise level contain the truth at the nominal rate (exact binomial test, two-sided,
    p >= 0.0027 each), and the truth's posterior quantile (its rank among the draws) is
    uniform (Kolmogorov-Smirnov p >= 0.001).

    The checks can fail: 50 % intervals of the same draws are rejected as 68 % ones (the test
    resolves an error of 18 points of coverage at 68 %). Short chains but many walkers (the
    cost of a step hardly depends on them): ~500 effective draws per data set."""
    n_sets = 150
    lam = np.concatenate([[1.0], np.linspace(1.2, 4.0, 30)])
    rng = np.random.default_rng(20240917)
    start = of.Gent(mu=1e5, jm=300.0)
    names = ("mu", "jm", "noise")
    levels = (0.68, 0.95)
    hits = {(name, lev): 0 for name in names for lev in (0.5, *levels)}
    ranks = {name: [] for name in names}
    for i in range(n_sets):
        truth = {"mu": math.exp(rng.uniform(math.log(2e5), math.log(6e5))), "jm": 0.0}
        truth["jm"] = math.exp(rng.uniform(math.log(25.0), math.log(80.0)))
        y = of.Gent(mu=truth["mu"], jm=truth["jm"]).nominal_stress(lam, "uniaxial")
        truth["noise"] = 0.01 * y.max()  # absolute weighting: the noise level in Pa
        data = (lam, np.where(lam == 1.0, 0.0, y + truth["noise"] * rng.standard_normal(lam.size)))
        res = of.fit(start, data, kind="uniaxial", starts=1, limit_points=False)
        assert res.success and res.n_reference == 1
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
        assert post.names == names
        x = post.draws()
        for j, name in enumerate(names):
            for lev in hits:
                if lev[0] == name:
                    lo, hi = np.quantile(x[:, j], [0.5 - lev[1] / 2, 0.5 + lev[1] / 2])
                    hits[lev] += int(lo <= truth[name] <= hi)
            ranks[name].append(float(np.mean(x[:, j] < truth[name])))
    for name in names:
        for lev in levels:
            ok, text = _binomial_ok(hits[(name, lev)], n_sets, lev)
            assert ok, f"{name} {lev:.0%} interval coverage {text}"
        ks = stats.kstest(ranks[name], "uniform")
        assert ks.pvalue >= 1e-3, f"{name}: posterior quantile of the truth not uniform ({ks})"
        ok, text = _binomial_ok(hits[(name, 0.5)], n_sets, 0.68)
        assert not ok, f"{name}: 50 % intervals pass as 68 % ones ({text}): the test is too weak"


def test_posterior_agrees_with_least_squares_on_a_well_determined_problem():
    """Gent on 60 points in two modes with known sigma: the posterior is nearly Gaussian, so
    its median is the least-squares optimum and its spread the (unscaled) standard error; the
    limit point of the tension agrees with the fit's delta-method estimate."""
    rng = np.random.default_rng(7)
    from ogdenfit.fitting.observations import as_observations, combine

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
    res = of.fit(of.Gent(mu=1e5, jm=300.0), combine(parts), starts=1)  # not from the truth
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
        # Monte Carlo errors at ESS ~4000: 0.02 se for the median, 1.1 % for the sd
        assert abs(s.loc[name, "median"] - res.params[name]) < 0.1 * se, name
        assert s.loc[name, "sd"] == pytest.approx(se, rel=0.05), name
    lp = res.limit_points[0]
    d = post.derived_summary(max_draws=600)
    assert abs(d.loc["lam_A", "median"] - lp.lam_a) < 0.3 * lp.lam_a_err
    assert d.loc["lam_A", "sd"] == pytest.approx(lp.lam_a_err, rel=0.12)  # 600 draws
    assert abs(d.loc["T_A", "median"] - lp.p_a) < 0.3 * lp.p_a_err


def test_asymmetry_factors_and_limit_points_of_synthetic_balloons():
    """Four chambers of one Ogden-2 law with asymmetry c = 0, 0.1, 0.3, -0.15: the posterior
    intervals (99.7%) contain the true c of every chamber and its true limit pressures."""
    data = of.datasets.load("synthetic_balloons")
    truth = of.datasets.truth("synthetic_balloons")
    # the registry's ogden2 has the true exponents: start from an unrelated law
    res = of.fit(of.Ogden(mu=[1e5, 1e3], alpha=[2.5, 8.0]), data, starts=4)
    true_theta = [truth["law"]["params"][n] for n in ("mu_1", "mu_2", "alpha_1", "alpha_2")]
    true_theta += [truth["chambers"][c]["c"] for c in ("B", "C", "D")]
    assert res.chi2 <= res.problem.chi2(np.array(true_theta))  # the optimum, not the start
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
