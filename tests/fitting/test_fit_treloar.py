"""Treloar (1944), all three modes together: the classic calibration benchmark."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

import ogdenfit as of

DATA = Path(__file__).resolve().parents[2] / "data" / "treloar1944.csv"
#: Ogden (1972), Proc. R. Soc. A 326:565, fit of Treloar's data
OGDEN_1972 = of.Ogden(mu=[0.618e6, 0.00118e6, -0.00981e6], alpha=[1.3, 5.0, -2.0])


@pytest.fixture(scope="module")
def treloar():
    return of.load_calibration(DATA)


@pytest.fixture(scope="module")
def fits(treloar):
    return {name: of.fit(name, treloar) for name in ("ogden3", "gent", "mooney-rivlin")}


def _rms(law, data):
    f = data.frame
    pred = np.empty(len(f))
    for mode in f["kind"].unique():
        sel = (f["kind"] == mode).to_numpy()
        pred[sel] = law.nominal_stress(f.loc[sel, "stretch"].to_numpy(), mode)
    return float(np.sqrt(np.mean((pred - f["value_Pa"].to_numpy()) ** 2)))


def _terms(law):
    """Ogden terms as (alpha, mu) sorted by alpha: terms are interchangeable."""
    return np.array(sorted(zip(law.alpha, law.mu, strict=True)))


def test_ogden3_beats_ogdens_own_parameters(fits, treloar):
    res = fits["ogden3"]
    assert res.success and res.law.stability_violations() == []
    assert res.rmse == pytest.approx(_rms(res.law, treloar), rel=1e-12)
    assert res.rmse < _rms(OGDEN_1972, treloar)
    # the registry's ogden3 (the default start) is Ogden's own law, so a descent from it can
    # only improve on it; from an unrelated start the fit reaches the same, better optimum
    assert of.laws.get("ogden3").to_vector() == pytest.approx(OGDEN_1972.to_vector(), rel=0.02)
    far = of.fit(of.Ogden(mu=[1e5, 1e5, -1e5], alpha=[1.0, 3.0, -1.0]), treloar)
    assert far.success and far.chi2 == pytest.approx(res.chi2, rel=1e-6)
    assert far.rmse < _rms(OGDEN_1972, treloar)
    assert res.n_data == 56 and {b.kind for b in res.blocks} == {
        "uniaxial",
        "equibiaxial",
        "planar",
    }


def test_ogden3_optimum_is_not_improved_by_a_free_local_fit(fits, treloar):
    """An unconstrained scipy fit from Ogden's parameters and from ours finds nothing better."""
    f = treloar.frame
    y = f["value_Pa"].to_numpy()

    def resid(x):
        law = of.Ogden(mu=x[:3], alpha=x[3:])
        return np.concatenate(
            [
                law.nominal_stress(f.loc[f["kind"] == m, "stretch"].to_numpy(), m)
                for m in f["kind"].unique()
            ]
        ) - np.concatenate([y[(f["kind"] == m).to_numpy()] for m in f["kind"].unique()])

    best = fits["ogden3"].chi2
    for x0 in (OGDEN_1972.to_vector(), fits["ogden3"].law.to_vector()):
        other = least_squares(resid, x0, x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12)
        assert 2 * other.cost >= best * (1 - 1e-7)


def test_gent_and_mooney_rivlin_are_stable_and_their_limits_visible(fits):
    og = fits["ogden3"]
    for name in ("gent", "mooney-rivlin"):
        res = fits[name]
        assert res.success and res.law.stability_violations() == []
        assert np.all(np.isfinite(res.x))
        # neither can follow all three modes: a much larger error, stated in the report
        assert res.rmse > 2 * og.rmse
        text = res.report()
        assert "systematic residuals" in text
        assert any(b.systematic for b in res.blocks)
        assert f"RMSE {res.rmse:.6g} Pa" in text


def test_mooney_rivlin_stability_bound_is_active_and_reported(fits, treloar):
    """Unconstrained linear least squares wants c01 < 0 (unstable); the fit stops at c01 = 0."""
    f = treloar.frame
    law = of.MooneyRivlin(1.0, 1.0)
    cols = []
    for m in f["kind"].unique():
        lam = f.loc[f["kind"] == m, "stretch"].to_numpy()
        cols.append(law.nominal_stress_gradient(lam, m).T)
    a = np.vstack(cols)
    y = np.concatenate([f.loc[f["kind"] == m, "value_Pa"].to_numpy() for m in f["kind"].unique()])
    c10, c01 = np.linalg.lstsq(a, y, rcond=None)[0]
    assert c01 < 0 < c10
    res = fits["mooney-rivlin"]
    assert res.params["c01"] == pytest.approx(0.0, abs=1e-6 * res.params["c10"])
    assert any("c01 is at the lower bound" in w and "c01 >= 0" in w for w in res.warnings)


def _ten_times_away(law, pattern):
    """Every parameter 10x or 0.1x its optimum, alternating (``pattern`` 0 or 1), so that no
    common rescaling of the moduli (which the fit's start-up does in closed form) undoes it; a
    modulus sitting at 0 (a stability bound) starts at the largest modulus instead."""
    x = law.to_vector()
    moduli = np.array([s.unit == "Pa" for s in law.param_specs])
    big = np.abs(x[moduli]).max()
    x = np.where(moduli & (np.abs(x) < 1e-3 * big), big, x)
    x = x * np.where((np.arange(x.size) + pattern) % 2 == 0, 10.0, 0.1)
    if law.family == "ogden":
        k = len(x) // 2
        x[k:] = np.clip(x[k:], -29.0, 29.0)  # alpha beyond the +-30 bound is no law
    return law.from_vector(x)


@pytest.mark.parametrize("name", ["ogden3", "gent", "mooney-rivlin", "yeoh", "neo-hookean"])
@pytest.mark.parametrize("pattern", [0, 1])
def test_start_ten_times_away_reaches_the_same_optimum(treloar, fits, name, pattern):
    ref = fits[name] if name in fits else of.fit(name, treloar)
    start = _ten_times_away(ref.law, pattern)
    moved = np.abs(np.log(np.abs(start.to_vector() / ref.law.to_vector())))
    clipped = np.abs(start.to_vector()) == 29.0
    assert np.all(moved[np.isfinite(moved) & ~clipped] >= np.log(10.0) - 1e-12)
    res = of.fit(start, treloar, starts=1)  # a single local fit: no multi-start help
    assert res.success
    assert res.chi2 == pytest.approx(ref.chi2, rel=1e-8)
    if name == "ogden3":
        np.testing.assert_allclose(_terms(res.law), _terms(ref.law), rtol=1e-4, atol=1e-3)
    else:
        np.testing.assert_allclose(
            res.law.to_vector(),
            ref.law.to_vector(),
            rtol=1e-6,
            atol=1e-6 * np.abs(ref.law.to_vector()).max(),
        )


@pytest.mark.parametrize("pattern", [0, 1])
def test_start_ten_times_away_on_the_balloon_set(pattern):
    """The same for inflation data with four chambers and asymmetry factors."""
    data = of.datasets.load("synthetic_balloons")
    ref = of.fit("ogden2", data)
    res = of.fit(_ten_times_away(ref.law, pattern), data, starts=1)
    assert res.success and res.chi2 == pytest.approx(ref.chi2, rel=1e-8)
    np.testing.assert_allclose(_terms(res.law), _terms(ref.law), rtol=1e-5)  # terms may swap
    np.testing.assert_allclose(res.x[4:], ref.x[4:], rtol=1e-5)  # c[B], c[C], c[D]


def test_multistart_escapes_a_bad_start(treloar):
    """A wrong sign pattern (mu_3, alpha_3 > 0) or two identical terms trap a single local fit;
    the seeded multi-start (the default) gets out and reaches the best optimum."""
    best = of.fit("ogden3", treloar).chi2
    for start in (
        of.Ogden(mu=[3e5, 1e3, 1e3], alpha=[2.0, 4.0, 6.0]),  # all exponents positive
        of.Ogden(mu=[2e5, 2e5, 2e5], alpha=[2.0, 2.0, 2.0]),  # three identical terms
    ):
        trapped = of.fit(start, treloar, starts=1)
        assert trapped.chi2 > 1.1 * best
        res = of.fit(start, treloar)
        assert res.success and res.chi2 == pytest.approx(best, rel=1e-6)


def test_multistart_is_seeded_and_reproducible(treloar, fits):
    a = of.fit("ogden3", treloar, seed=0)
    np.testing.assert_array_equal(a.x, fits["ogden3"].x)
    b = of.fit("ogden3", treloar, seed=np.random.default_rng(0))
    np.testing.assert_array_equal(b.x, a.x)
    assert a.multistart["n_starts"] == 10 and 1 <= a.multistart["n_at_best"] <= 10


def test_compare_laws_ranks_by_aic(treloar):
    table, results = of.compare_laws(
        treloar,
        laws=["neo-hookean", "mooney-rivlin", "gent", "ogden3"],
        starts=4,
        return_results=True,
    )
    assert list(table["aic"]) == sorted(table["aic"])
    assert table.loc[0, "law"] == "ogden3" and table.loc[0, "delta_aic"] == 0
    n_params = dict(zip(table["law"], table["n_params"], strict=True))
    assert n_params == {"ogden3": 6, "gent": 2, "mooney-rivlin": 2, "neo-hookean": 1}
    for col in ("rmse_Pa", "bic", "lam_a", "p_a_Pa", "lam_b"):
        assert col in table
    row = table.set_index("law").loc["gent"]
    assert row["rmse_Pa"] == pytest.approx(results["gent"].rmse)
    assert row["lam_a"] == pytest.approx(results["gent"].limit_points[0].lam_a)


def test_compare_laws_never_ranks_a_fit_that_did_not_converge(treloar, monkeypatch):
    """A non-converged fit with any chi-square is ranked after the converged ones, no delta."""
    import ogdenfit.fitting.least_squares as fitting

    real = fitting.fit

    def fit(law, data, **kw):  # the Ogden-3 fit is stopped after two evaluations
        return real(law, data, **({**kw, "max_nfev": 2} if law == "ogden3" else kw))

    monkeypatch.setattr(fitting, "fit", fit)
    table = of.compare_laws(treloar, laws=["ogden3", "neo-hookean", "gent"], starts=1)
    assert list(table["law"]) == ["gent", "neo-hookean", "ogden3"]
    assert list(table["success"]) == [True, True, False]
    assert table.loc[0, "delta_aic"] == 0 and np.isnan(table.loc[2, "delta_aic"])
    assert np.isnan(table.loc[2, "delta_bic"])


def test_relative_weighting_handles_the_zero_stress_point(treloar):
    res = of.fit("ogden3", treloar, weighting="relative", starts=4)
    assert res.success and np.all(np.isfinite(res.residuals))
    assert "relative" in res.report() and res.covariance_scaled
    # relative weights fit the small-strain points better than absolute ones
    f = treloar.frame
    small = (f["stretch"] > 1.0) & (f["stretch"] < 1.5)
    t_abs, t_rel = of.fit("ogden3", treloar, starts=4).table(), res.table()
    rel_err = lambda t: np.mean(np.abs(t.loc[small, "residual_Pa"] / t.loc[small, "value_Pa"]))  # noqa: E731
    assert rel_err(t_rel) < rel_err(t_abs)
