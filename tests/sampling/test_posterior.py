"""Posterior: draws, summaries, derived limit points against Chamber, predictive bands
against direct evaluation, immutability, files (npz/JSON, no pickle), reports, arviz, plots."""

from __future__ import annotations

import dataclasses
import json
import sys
import warnings

import numpy as np
import pytest
from matplotlib.figure import Figure

import ogdenfit as of
from ogdenfit.fitting.observations import as_observations, combine
from ogdenfit.sampling.layout import curves
from ogdenfit.sampling.posterior import Posterior, load_posterior
from ogdenfit.sampling.sampler import ConvergenceWarning, sample

LAW = of.Gent(mu=3.5e5, jm=60.0)
GEOMETRY = {"A": (0.01, 3e-4), "B": (0.011, 3.2e-4)}
ASYM = {"A": 0.0, "B": 0.2}


@pytest.fixture(scope="module")
def fitted():
    """Two inflated chambers of one Gent law, chamber B 20% stiffer (c = 0.2), and the
    uniaxial test of the material: a fit with mu, jm and c[B]."""
    rng = np.random.default_rng(11)
    lam = np.linspace(1.0, 3.2, 24)
    parts = []
    for ch, (r0, d0) in GEOMETRY.items():
        p = (1 + ASYM[ch]) * of.Chamber(LAW, r0=r0, d0=d0).pressure(lam)
        p = np.where(lam == 1.0, 0.0, p + 60.0 * rng.standard_normal(lam.size))
        parts.append(as_observations((lam, p), kind="inflation", chamber=ch, r0=r0, d0=d0))
    lu = np.linspace(1.1, 3.0, 15)
    s = LAW.nominal_stress(lu, "uniaxial")
    parts.append(
        as_observations(
            (lu, s + 0.01 * s.max() * rng.standard_normal(lu.size)),
            kind="uniaxial",
            chamber="strip",
        )
    )
    res = of.fit("gent", combine(parts), starts=2, weighting="relative")
    assert res.names == ("mu", "jm", "c[B]")
    return res


@pytest.fixture(scope="module")
def post(fitted):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return sample(
            fitted,
            n_walkers=24,
            max_steps=400,
            min_steps=400,
            check_every=200,
            progress=False,
            seed=1,
        )


def test_draws_and_summary(post):
    assert post.names == ("mu", "jm", "c[B]", "noise[A]", "noise[B]", "noise[strip]")
    assert post.units[:3] == ("Pa", "1", "1")
    frame = post.samples
    assert list(frame.columns) == list(post.names) and len(frame) == post.n_draws
    x = post.draws()
    s = post.summary()
    q = np.quantile(x, [0.5, 0.16, 0.84, 0.025, 0.975], axis=0)
    np.testing.assert_allclose(s["median"], q[0])
    np.testing.assert_allclose(s["lower_68"], q[1])
    np.testing.assert_allclose(s["upper_95"], q[4])
    assert post.interval("jm", 0.95) == pytest.approx((q[3][1], q[4][1]))
    assert post.median()["c[B]"] == pytest.approx(q[0][2])
    assert abs(post.median()["c[B]"] - ASYM["B"]) < 0.05
    with pytest.raises(ValueError, match="no parameter"):
        post.draws(["alpha"])


def test_immutable(post):
    assert not post.chain.flags.writeable and not post.log_prob.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        post.names = ("x",)
    frame = post.samples
    frame.iloc[:, 0] = 0.0
    assert post.samples.iloc[0, 0] != 0.0


def test_curves_reproduce_the_problem_model(fitted, post):
    problem = fitted.problem
    theta = post.draws(post.parameter_names)[::97]
    full = problem.model(theta)
    obs = problem.observations
    for ch, kind, idx in obs.blocks():
        got = curves(
            post.layout,
            theta,
            np.asarray(obs.stretch)[idx],
            kind=kind,
            chamber=None if kind != "inflation" else ch,
        )
        np.testing.assert_allclose(got, full[:, idx], rtol=1e-12, atol=1e-9)


def test_derived_limit_points_match_chamber(post):
    d = post.derived(max_draws=40)
    theta = post._theta(40)
    for i in (0, 13, 39):
        law = of.Gent(mu=theta[i, 0], jm=theta[i, 1])
        assert d["shear_modulus"][i] == pytest.approx(law.shear_modulus, rel=1e-14)
        for ch, (r0, d0) in GEOMETRY.items():
            c = theta[i, 2] if ch == "B" else 0.0
            lp = of.Chamber(law, r0=r0, d0=d0, c=c).limit_points()
            assert d[f"lam_A[{ch}]"][i] == pytest.approx(lp.lam_a, rel=1e-8)
            assert d[f"p_A[{ch}]"][i] == pytest.approx(lp.p_a, rel=1e-12)
            assert d[f"lam_B[{ch}]"][i] == pytest.approx(lp.lam_b, rel=1e-8)
            assert d[f"p_B[{ch}]"][i] == pytest.approx(lp.p_b, rel=1e-12)
    ds = post.derived_summary(max_draws=40)
    assert ds.loc["p_A[B]", "unit"] == "Pa" and ds.loc["lam_A[A]", "fraction"] == 1.0


def test_predictive_band_matches_direct_evaluation(post):
    lam = np.array([1.2, 1.5, 2.5])
    band = post.predictive(lam, chamber="B", max_draws=60)
    theta = post._theta(60)
    r0, d0 = GEOMETRY["B"]
    direct = np.array(
        [of.Chamber(of.Gent(mu=t[0], jm=t[1]), r0=r0, d0=d0, c=t[2]).pressure(lam) for t in theta]
    )
    np.testing.assert_allclose(band["median_Pa"], np.median(direct, axis=0), rtol=1e-12)
    np.testing.assert_allclose(band["lower_95_Pa"], np.quantile(direct, 0.025, axis=0), rtol=1e-12)
    at_data = post.predictive(kind="inflation", chamber="A")
    assert (at_data["lower_68_Pa"] <= at_data["median_Pa"]).all()
    assert (at_data["median_Pa"] <= at_data["upper_68_Pa"]).all()
    noisy = post.predictive(kind="inflation", chamber="A", noise=True)
    inner = at_data["stretch"] > 1.0
    width = (at_data["upper_95_Pa"] - at_data["lower_95_Pa"])[inner]
    assert ((noisy["upper_95_Pa"] - noisy["lower_95_Pa"])[inner] > width).all()
    # new measurements fall in the 95% predictive band about 95% of the time
    inside = (noisy["lower_95_Pa"] <= noisy["data_Pa"]) & (noisy["data_Pa"] <= noisy["upper_95_Pa"])
    assert inside[inner].mean() > 0.8
    strip = post.predictive(kind="uniaxial")
    assert len(strip) == 15
    with pytest.raises(ValueError, match="noise=True needs the data points"):
        post.predictive(lam, noise=True)
    with pytest.raises(ValueError, match="no inflation chamber"):
        post.predictive(lam, kind="inflation", chamber="Z")
    with pytest.raises(ValueError, match="kind must be"):
        post.predictive(lam, kind="torsion")


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_save_and_load_round_trip(post, tmp_path, suffix):
    path = post.save(tmp_path / f"post{suffix}")
    back = load_posterior(path)
    assert isinstance(back, Posterior) and back.names == post.names
    np.testing.assert_array_equal(back.chain, post.chain)
    np.testing.assert_array_equal(back.log_prob, post.log_prob)
    assert back.convergence.to_dict() == post.convergence.to_dict()
    assert back.layout == post.layout and dict(back.priors) == dict(post.priors)
    np.testing.assert_allclose(back.derived(max_draws=20), post.derived(max_draws=20))
    assert back.report() == post.report()
    assert Posterior.load(path).n_draws == post.n_draws
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:  # plain arrays and a JSON header only
            assert json.loads(str(z["meta"]))["schema"] == "ogdenfit.sampling.posterior"


def test_bad_files(post, tmp_path):
    with pytest.raises(FileNotFoundError):
        load_posterior(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match=".npz or .json"):
        post.save(tmp_path / "post.pickle")
    d = post.to_dict()
    d["schema_version"] = 99
    (tmp_path / "v99.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match="schema version 99"):
        load_posterior(tmp_path / "v99.json")
    (tmp_path / "other.json").write_text(json.dumps({"schema": "ogdenfit.fitted-model"}))
    with pytest.raises(ValueError, match="not an ogdenfit posterior"):
        load_posterior(tmp_path / "other.json")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable posterior"):
        load_posterior(tmp_path / "junk.npz")


def test_report_and_html(post):
    text = post.report()
    for key in (
        "ogdenfit posterior: gent",
        "NOT CONVERGED",
        "acceptance",
        "ESS",
        "c[B]",
        "p_A[B]",
        "lam_B[A]",
        "priors",
        "not converged",
    ):
        assert key in text, key
    html = post._repr_html_()
    assert html.count("<table>") >= 3 and "p_A[B]" in html and "NOT CONVERGED" in html
    assert "Posterior gent" in repr(post)


def test_to_arviz(post):
    import arviz as az  # in the test extra: this test must run

    idata = post.to_arviz()
    assert isinstance(idata, az.InferenceData)
    ds = idata.posterior
    assert ds.sizes["chain"] == post.chain.shape[1] and ds.sizes["draw"] == post.chain.shape[0]
    np.testing.assert_array_equal(ds["jm"].values, post.chain[:, :, 1].T)


def test_to_arviz_without_arviz(post, monkeypatch):
    monkeypatch.setitem(sys.modules, "arviz", None)
    with pytest.raises(ImportError, match="pip install arviz"):
        post.to_arviz()


def test_plots(post):
    axes = post.plot_corner(Figure(figsize=(5, 5)))
    assert axes.shape == (3, 3)
    fig = Figure()
    ax = fig.add_subplot()
    assert post.plot_predictive(ax, chamber="B") is ax
    assert len(ax.collections) >= 2  # the 68% and 95% bands
    with pytest.raises(ValueError, match="truths"):
        post.plot_corner(Figure(), truths=3.0)


def test_save_is_atomic(post, tmp_path, monkeypatch):
    """A write that fails at the last moment leaves the previous file and no temporary one."""
    import os

    for suffix in (".npz", ".json"):
        path = post.save(tmp_path / f"post{suffix}")
        before = path.read_bytes()

        def fail(src, dst):
            raise OSError("disk full")

        with monkeypatch.context() as m:
            m.setattr(os, "replace", fail)
            with pytest.raises(OSError, match="disk full"):
                post.save(path)
        assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["post.json", "post.npz"]
