"""The shared residual: batched evaluation, analytic Jacobian, stable parametrisations."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import ogdenfit as of
from ogdenfit.data import CalibrationData
from ogdenfit.fitting.problem import Problem
from testkit.synthetic import COLUMNS, balloon_data, ogden_stress, ogden_tension

MODES = ("uniaxial", "equibiaxial", "planar")


def _mixed_data(rng):
    """Four balloons plus a nominal-stress specimen in all three modes."""
    balloons = balloon_data(lambda lam: ogden_tension(lam, (4e5, 7e3), (1.3, 5.0)), rng, n_load=9)
    rows = []
    for mode in MODES:
        lam = np.linspace(1.1, 3.0, 6)
        val = ogden_stress(lam, (4e5, 7e3), (1.3, 5.0), mode) * (1 + 0.01 * rng.standard_normal(6))
        rows += [("spec", mode, a, b, "loading", 2e3) for a, b in zip(lam, val, strict=True)]
    stress = CalibrationData(pd.DataFrame(rows, columns=COLUMNS), name="stress")
    return CalibrationData.concat([balloons, stress])


def _random_theta(problem, rng, n):
    """Random points of the stable region: internal boxes mapped to physical parameters."""
    u0 = problem.to_internal(problem.x0)
    lo, hi = problem.internal_bounds(u0)
    lo = np.where(np.isfinite(lo), np.maximum(lo, u0 - 1.0), u0 - 1.0)
    hi = np.where(np.isfinite(hi), np.minimum(hi, u0 + 1.0), u0 + 1.0)
    return problem.from_internal(rng.uniform(lo, hi, (n, u0.size)))


@pytest.mark.parametrize(
    "name, kwargs",
    [
        ("ogden2", {}),
        ("ogden3", {"fit_scale": True}),
        ("gent", {"fit_scale": True}),
        ("yeoh", {}),
        ("mooney-rivlin", {"fixed": {"c01": 2e4}}),
        ("ogden2", {"per_chamber_law": True}),
    ],
)
def test_batch_residual_equals_single_and_jacobian_equals_finite_differences(name, kwargs):
    rng = np.random.default_rng(2)
    problem = Problem(name, _mixed_data(rng), **kwargs)
    thetas = _random_theta(problem, rng, 4)
    batch = problem.residual(thetas)
    for theta, row in zip(thetas, batch, strict=True):
        np.testing.assert_allclose(row, problem.residual(theta), rtol=1e-13, atol=1e-10)
        jac = problem.jacobian(theta)
        for j in range(theta.size):
            h = 1e-6 * max(abs(theta[j]), 1e-3)
            up, dn = theta.copy(), theta.copy()
            up[j] += h
            dn[j] -= h
            fd = (problem.residual(up) - problem.residual(dn)) / (2 * h)
            scale = np.max(np.abs(fd)) + 1e-30
            assert np.max(np.abs(jac[:, j] - fd)) <= 1e-6 * scale, problem.names[j]
    np.testing.assert_allclose(problem.chi2(thetas), np.sum(batch**2, axis=1), rtol=1e-13)


def test_model_has_the_asymmetry_structure():
    rng = np.random.default_rng(3)
    data = _mixed_data(rng)
    problem = Problem("ogden2", data)
    assert problem.names[-3:] == ("c[B]", "c[C]", "c[D]")
    theta = problem.x0.copy()
    theta[-3:] = [0.1, 0.3, -0.15]
    y = problem.model(theta)
    obs = problem.observations
    law = problem.unpack(theta).law
    for cid, c in (("A", 0.0), ("B", 0.1), ("C", 0.3), ("D", -0.15)):
        sel = obs.chamber == cid
        r0, d0 = obs.geometry[cid]
        np.testing.assert_allclose(
            y[sel], (1 + c) * d0 / r0 * law.tension(obs.stretch[sel]), rtol=1e-13
        )
    sel = obs.kind == "planar"
    np.testing.assert_allclose(y[sel], law.nominal_stress(obs.stretch[sel], "planar"), rtol=1e-13)


@pytest.mark.parametrize("name", ["ogden3", "gent", "yeoh", "mooney-rivlin", "neo-hookean"])
def test_every_point_of_the_internal_box_is_a_stable_law(name):
    rng = np.random.default_rng(4)
    problem = Problem(name, _mixed_data(rng), asymmetry=False)
    u0 = problem.to_internal(problem.x0)
    lo, hi = problem.internal_bounds(u0)
    span_lo = np.where(np.isfinite(lo), lo, u0 - 20)
    span_hi = np.where(np.isfinite(hi), np.minimum(hi, u0 + 5), u0 + 5)
    for u in rng.uniform(span_lo, span_hi, (200, u0.size)):
        theta = problem.from_internal(u)
        law = problem.unpack(theta).law
        assert law.stability_violations() == [], (u, theta)
        assert problem.in_support(theta)


def test_internal_jacobian_and_log_det_match_finite_differences():
    rng = np.random.default_rng(5)
    for name in ("ogden3", "yeoh", "gent"):
        problem = Problem(name, _mixed_data(rng), fit_scale=True)
        u = problem.to_internal(_random_theta(problem, rng, 1)[0])
        np.testing.assert_allclose(
            problem.to_internal(problem.from_internal(u)), u, rtol=1e-12, atol=1e-12
        )
        jac = problem.internal_jacobian(u)
        for j in range(u.size):
            e = np.zeros(u.size)
            e[j] = 1e-6
            fd = (problem.from_internal(u + e) - problem.from_internal(u - e)) / 2e-6
            np.testing.assert_allclose(jac[:, j], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
        _, logdet = np.linalg.slogdet(jac)
        assert problem.log_abs_det_jacobian(u) == pytest.approx(logdet, rel=1e-10, abs=1e-10)
        batch = problem.log_abs_det_jacobian(np.vstack([u, u]))
        np.testing.assert_allclose(batch, [logdet, logdet], rtol=1e-10)


def test_log_likelihood_is_gaussian_and_minus_inf_outside_support():
    rng = np.random.default_rng(6)
    problem = Problem("ogden2", _mixed_data(rng))
    theta = problem.x0
    r = problem.residual(theta)
    n = r.size
    k = 1.7
    want = (
        -0.5 * (r @ r) / k**2
        - n * np.log(k)
        - np.sum(np.log(problem.sigma))
        - 0.5 * n * np.log(2 * np.pi)
    )
    assert problem.log_likelihood(theta, k) == pytest.approx(want, rel=1e-12)
    unstable = theta.copy()
    unstable[0] = -abs(unstable[0])  # mu_1 alpha_1 < 0
    assert not problem.in_support(unstable)
    ll = problem.log_likelihood(np.vstack([theta, unstable]), k)
    assert ll[0] == pytest.approx(want, rel=1e-12) and ll[1] == -np.inf
    assert np.isnan(problem.residual(np.vstack([theta, unstable]))[1]).all()
    with pytest.raises(ValueError, match="not stable"):
        problem.residual(unstable)


def test_problem_names_fixed_and_bounds_from_specs():
    rng = np.random.default_rng(7)
    problem = Problem("ogden2", _mixed_data(rng), fixed={"alpha_2": 5.0}, reference="C")
    assert "alpha_2" not in problem.names and problem.fixed == {"alpha_2": 5.0}
    assert "c[C]" not in problem.names and "c[A]" in problem.names
    law = problem.unpack(problem.x0).law
    assert law.alpha[1] == 5.0
    lo, hi = problem.internal_bounds(problem.to_internal(problem.x0))
    spec_mu = of.laws.get("ogden2").param_specs[0]
    assert hi[0] == pytest.approx(np.log(spec_mu.upper))  # log|mu_1| <= log(MU_BOUND)
    assert 0 < lo[problem.names.index("alpha_1")] and hi[problem.names.index("alpha_1")] == 30.0
