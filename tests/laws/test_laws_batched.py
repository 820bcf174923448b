"""Laws batched over parameter sets: rows against the textbook, shapes, gradients, fallback."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.laws.base import HyperelasticLaw, ParamSpec
from ogdenfit.laws.kinematics import MODES, SHARE, power_sum_derivative

MODE_NAMES = sorted(MODES)


# --------------------------------------------------------------------------- textbook
# Principal stretches and the nominal stress of every family written from the textbook
# (Ogden, Non-linear elastic deformations, ch. 7), independently of the path machinery.
def _principal(lam, mode):
    return {
        "uniaxial": (lam, lam**-0.5, lam**-0.5),
        "equibiaxial": (lam, lam, lam**-2),
        "planar": (lam, np.ones_like(lam), lam**-1),
    }[mode]


def _invariant_stress(lam, mode, w1, w2):
    return {
        "uniaxial": 2 * (lam - lam**-2) * (w1 + w2 / lam),
        "equibiaxial": 2 * (lam - lam**-5) * (w1 + lam**2 * w2),
        "planar": 2 * (lam - lam**-3) * (w1 + w2),
    }[mode]


def _textbook(name, row, lam, mode):
    """(energy, nominal stress) of family ``name`` with parameters ``row``."""
    l1, l2, l3 = _principal(lam, mode)
    i1 = l1**2 + l2**2 + l3**2
    i2 = l1**-2 + l2**-2 + l3**-2
    x = i1 - 3
    if name.startswith("ogden"):
        k = row.size // 2
        mu, alpha = row[:k], row[k:]
        energy = sum(m / a * (l1**a + l2**a + l3**a - 3) for m, a in zip(mu, alpha, strict=True))
        stress = sum(m * (l1 ** (a - 1) - l3**a / l1) for m, a in zip(mu, alpha, strict=True))
        return energy, stress
    if name == "mooney-rivlin":
        c10, c01 = row
        return c10 * x + c01 * (i2 - 3), _invariant_stress(lam, mode, c10, c01)
    if name == "neo-hookean":
        (mu,) = row
        return 0.5 * mu * x, _invariant_stress(lam, mode, 0.5 * mu, 0.0)
    if name == "gent":
        mu, jm = row
        energy = -0.5 * mu * jm * np.log(1 - x / jm)
        return energy, _invariant_stress(lam, mode, 0.5 * mu / (1 - x / jm), 0.0)
    c1, c2, c3 = row
    energy = c1 * x + c2 * x**2 + c3 * x**3
    return energy, _invariant_stress(lam, mode, c1 + 2 * c2 * x + 3 * c3 * x**2, 0.0)


FAMILIES = ["ogden1", "ogden2", "ogden3", "ogden4", "mooney-rivlin", "neo-hookean", "gent", "yeoh"]
STRETCH = {  # inside the lock-up of every Gent row below (jm >= 60) in every mode
    "uniaxial": np.linspace(0.4, 6.0, 23),
    "equibiaxial": np.linspace(0.6, 4.5, 23),
    "planar": np.linspace(0.4, 6.0, 23),
}


def _rows(name, m, seed):
    """``m`` parameter rows around the registry default (signs kept, magnitudes spread)."""
    x0 = of.laws.get(name).to_vector()
    rng = np.random.default_rng(seed)
    rows = x0 * np.exp(rng.normal(0.0, 0.3, (m, x0.size)))
    if name == "gent":
        rows[:, 1] = np.maximum(rows[:, 1], 60.0)
    return rows


@pytest.mark.parametrize("mode", MODE_NAMES)
@pytest.mark.parametrize("name", FAMILIES)
def test_every_row_of_a_batch_is_the_textbook_law(name, mode):
    law = of.laws.get(name)
    lam = STRETCH[mode]
    rows = _rows(name, 6, seed=3)
    terms = law.path_terms(lam, mode)
    energy = law.batch_path_derivatives(terms, rows, (0,))[0]
    stress = law.batch_nominal_stress(terms, rows)
    assert energy.shape == stress.shape == (6, lam.size)
    for i, row in enumerate(rows):
        e_ref, s_ref = _textbook(name, row, lam, mode)
        scale = np.max(np.abs(s_ref))
        np.testing.assert_allclose(stress[i], s_ref, rtol=1e-11, atol=1e-12 * scale)
        np.testing.assert_allclose(energy[i], e_ref, rtol=1e-11, atol=1e-12 * np.max(np.abs(e_ref)))


@pytest.mark.parametrize("name", FAMILIES)
def test_single_set_methods_are_one_row_of_the_batch(name):
    law = of.laws.get(name).from_vector(_rows(name, 1, seed=4)[0])
    lam = np.linspace(1.0, 3.0, 9)
    row = law.to_vector()[None, :]
    for mode in MODE_NAMES:
        terms = law.path_terms(lam, mode)
        assert np.array_equal(
            law.nominal_stress(lam, mode), law.batch_nominal_stress(terms, row)[0]
        )
        for order in range(4):
            got = law.path_energy(lam, mode, order)
            assert np.array_equal(got, law.batch_path_derivatives(terms, row, (order,))[0][0])
        grad = law.batch_path_gradient(terms, row)[0] / SHARE[mode]
        assert np.array_equal(law.nominal_stress_gradient(lam, mode), grad)
    terms = law.path_terms(lam, "equibiaxial")
    for order in range(3):
        assert np.array_equal(
            law.tension(lam, order), law.batch_tension(terms, row, (order,))[0][0]
        )
    assert law.shear_modulus == law.batch_shear_modulus(row)[0]


@pytest.mark.parametrize("name", FAMILIES)
def test_paired_and_per_row_stretches_broadcast_against_the_rows(name):
    """``lam`` (m, 1): row i at its own stretch; (m, n): row i on its own stretches."""
    law = of.laws.get(name)
    rows = _rows(name, 5, seed=5)
    lam = np.linspace(0.7, 3.5, 5)
    grid = law.path_terms(lam, "uniaxial")
    paired = law.path_terms(lam[:, None], "uniaxial")
    own = np.geomspace(0.8, 3.0, 5 * 7).reshape(5, 7)
    per_row = law.path_terms(own, "uniaxial")
    orders = (0, 1, 2, 3)
    full = law.batch_path_derivatives(grid, rows, orders)
    pair = law.batch_path_derivatives(paired, rows, orders)
    each = law.batch_path_derivatives(per_row, rows, orders)
    for k in range(4):
        assert pair[k].shape == (5, 1) and each[k].shape == (5, 7)
        np.testing.assert_allclose(pair[k][:, 0], np.diagonal(full[k]), rtol=1e-14, atol=1e-6)
        for i in range(5):
            one = law.path_terms(own[i], "uniaxial")
            ref = law.batch_path_derivatives(one, rows[i : i + 1], (k,))[0][0]
            np.testing.assert_allclose(each[k][i], ref, rtol=1e-14, atol=1e-6)
    g_full = law.batch_path_gradient(grid, rows)
    g_pair = law.batch_path_gradient(paired, rows)
    assert g_full.shape == (5, rows.shape[1], 5) and g_pair.shape == (5, rows.shape[1], 1)
    for i in range(5):
        np.testing.assert_allclose(g_pair[i, :, 0], g_full[i, :, i], rtol=1e-14, atol=1e-9)


@pytest.mark.parametrize("name", FAMILIES)
def test_batched_gradient_and_tension_derivatives_match_finite_differences(name):
    law = of.laws.get(name)
    rows = _rows(name, 4, seed=6)
    lam = np.linspace(1.05, 3.0, 8)
    for mode in MODE_NAMES:
        terms = law.path_terms(lam, mode)
        grad = law.batch_path_gradient(terms, rows)
        for j in range(rows.shape[1]):
            h = 1e-6 * np.abs(rows[:, j])
            up, dn = rows.copy(), rows.copy()
            up[:, j] += h
            dn[:, j] -= h
            fd = (
                law.batch_path_derivatives(terms, up)[0] - law.batch_path_derivatives(terms, dn)[0]
            ) / (2 * h[:, None])
            scale = np.max(np.abs(fd), axis=1, keepdims=True) + 1e-300
            assert np.all(np.abs(grad[:, j] - fd) <= 1e-6 * scale), (mode, j)
    h = 1e-5
    slope, curv = law.batch_tension(law.path_terms(lam, "equibiaxial"), rows, (1, 2))
    tp = law.batch_tension(law.path_terms(lam * (1 + h), "equibiaxial"), rows, (0, 1))
    tm = law.batch_tension(law.path_terms(lam * (1 - h), "equibiaxial"), rows, (0, 1))
    for analytic, k in ((slope, 0), (curv, 1)):
        fd = (tp[k] - tm[k]) / (2 * lam * h)
        # central differences at h = 1e-5: truncation ~h^2, round-off ~eps / h, both < 1e-9
        np.testing.assert_allclose(analytic, fd, rtol=1e-7, atol=1e-8 * np.max(np.abs(fd)))


@pytest.mark.parametrize("name", FAMILIES)
def test_batched_shear_modulus_is_the_small_strain_slope(name):
    """Uniaxial nominal stress P ~ 3 mu0 (lam - 1) near the reference state."""
    law = of.laws.get(name)
    rows = _rows(name, 5, seed=7)
    h = 1e-6
    terms = law.path_terms(np.array([1 - h, 1 + h]), "uniaxial")
    p = law.batch_nominal_stress(terms, rows)
    np.testing.assert_allclose(
        law.batch_shear_modulus(rows),
        (p[:, 1] - p[:, 0]) / (6 * h),
        rtol=1e-8,  # eps / h ~ 2e-10
    )


def test_batched_lock_up_stretch():
    gent = of.Gent(mu=3e5, jm=50.0)
    rows = np.array([[3e5, 20.0], [1e5, 50.0], [4e5, 400.0]])
    for mode in MODE_NAMES:
        lock = gent.batch_max_stretch(rows, mode)
        for row, got in zip(rows, lock, strict=True):
            x = np.sum(np.array(_principal(np.array([got]), mode)) ** 2) - 3
            assert x == pytest.approx(row[1], rel=1e-12)
    assert np.all(of.laws.get("ogden3").batch_max_stretch(_rows("ogden3", 3, 1)) == math.inf)


def test_rows_beyond_gent_lock_up_are_infinite_not_an_error():
    gent = of.Gent(mu=3e5, jm=50.0)
    lam = np.array([1.5, 4.0, 6.0])  # x = 2 lam^2 + lam^-4 - 3 is 71 at lam = 6
    out = gent.batch_tension(gent.path_terms(lam, "equibiaxial"), [[3e5, 50.0], [3e5, 80.0]])[0]
    assert np.all(np.isfinite(out[:, :2])) and out[0, 2] == np.inf and np.isfinite(out[1, 2])


def test_the_tension_needs_equibiaxial_terms():
    law = of.laws.get("gent")
    with pytest.raises(ValueError, match="equibiaxial terms"):
        law.batch_tension(law.path_terms([1.2], "uniaxial"), law.to_vector()[None, :])
    with pytest.raises(ValueError, match="order must be 0, 1 or 2"):
        law.batch_tension(law.path_terms([1.2], "equibiaxial"), law.to_vector()[None, :], (3,))


# --------------------------------------------------------------------------- the fallback
@dataclass(frozen=True, repr=False)
class _SingleSetNeoHookean(HyperelasticLaw):
    """A law written per parameter set only (the old protocol): batched by the row loop."""

    mu: float
    family = "single-set-neo-hookean"

    @property
    def param_specs(self):
        return (ParamSpec("mu", "Pa", 0.0, 1e10, "shear modulus"),)

    def to_vector(self):
        return np.array([self.mu])

    def from_vector(self, x):
        return _SingleSetNeoHookean(float(np.asarray(x).ravel()[0]))

    def stability_violations(self):
        return []

    def _path_w(self, lam, exps, order):
        # w = mu/2 (sum_i lam**(2 e_i) - 3), differentiated term by term
        out = np.zeros_like(lam)
        for e in exps:
            p = 2.0 * e
            coef = 1.0
            for j in range(order):
                coef *= p - j
            out = out + coef * lam ** (p - order)
        return 0.5 * self.mu * (out - (3.0 if order == 0 else 0.0))

    def _path_dw_grad(self, lam, exps):
        return (self._path_w(lam, exps, 1) / self.mu)[None, :]


def test_a_law_without_native_batching_gets_the_row_loop():
    slow = _SingleSetNeoHookean(4e5)
    fast = of.NeoHookean(4e5)
    rows = np.array([[3e5], [4e5], [7e5]])
    lam = np.linspace(0.8, 4.0, 13)
    for mode in MODE_NAMES:
        ts, tf = slow.path_terms(lam, mode), fast.path_terms(lam, mode)
        for a, b in zip(
            slow.batch_path_derivatives(ts, rows, (0, 1, 2, 3)),
            fast.batch_path_derivatives(tf, rows, (0, 1, 2, 3)),
            strict=True,
        ):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(
            slow.batch_path_gradient(ts, rows), fast.batch_path_gradient(tf, rows), rtol=1e-12
        )
        paired = slow.batch_path_derivatives(slow.path_terms(lam[:3, None], mode), rows)[0]
        np.testing.assert_allclose(
            paired[:, 0], np.diagonal(fast.batch_path_derivatives(tf, rows)[0][:, :3]), rtol=1e-12
        )
        np.testing.assert_allclose(slow.nominal_stress(lam, mode), fast.nominal_stress(lam, mode))
    np.testing.assert_allclose(slow.tension(lam, 2), fast.tension(lam, 2), rtol=1e-12)
    np.testing.assert_array_equal(slow.batch_shear_modulus(rows), rows[:, 0])
    assert slow.shear_modulus == 4e5
    assert np.all(slow.batch_max_stretch(rows) == math.inf)
    lp = of.Chamber(slow, r0=0.01, d0=1e-3).limit_points()
    assert lp.lam_a == pytest.approx(7 ** (1 / 6), rel=1e-14)


def test_a_law_with_neither_form_says_what_to_implement():
    @dataclass(frozen=True)
    class Empty(HyperelasticLaw):
        param_specs = ()

        def to_vector(self):
            return np.zeros(0)

        def from_vector(self, x):
            return self

        def stability_violations(self):
            return []

    for call in (lambda: Empty().tension(1.5), lambda: Empty().shear_modulus):
        with pytest.raises(NotImplementedError, match="neither batch_path_derivatives nor _path_w"):
            call()


@dataclass(frozen=True, repr=False)
class _BatchedOnlyNeoHookean(HyperelasticLaw):
    """A law that implements one method, the batched path derivatives, and nothing else of
    the evaluation: w = mu/2 (I1 - 3) with I1 a power sum along the path."""

    mu: float
    family = "batched-only-neo-hookean"

    @property
    def param_specs(self):
        return (ParamSpec("mu", "Pa", 1.0, 1e10, "shear modulus"),)

    def to_vector(self):
        return np.array([self.mu])

    def from_vector(self, x):
        return _BatchedOnlyNeoHookean(float(np.asarray(x).ravel()[0]))

    def stability_violations(self):
        return [] if self.mu > 0 else ["mu must be > 0"]

    def batch_path_derivatives(self, terms, theta, orders=(1,)):
        mu = np.atleast_2d(np.asarray(theta, dtype=float))[:, :1]
        out = []
        for n in orders:
            i1 = power_sum_derivative(terms.lam, 2.0 * terms.exps, n) - (3.0 if n == 0 else 0.0)
            out.append(np.broadcast_to(0.5 * mu * i1, terms.result_shape(mu.shape[0])).copy())
        return out


def test_a_law_that_implements_only_the_batched_path_derivatives_gets_everything_else():
    one = _BatchedOnlyNeoHookean(4e5)
    ref = of.NeoHookean(4e5)
    rows = np.array([[3e5], [4e5], [7e5]])
    lam = np.linspace(0.8, 4.0, 13)
    for mode in MODE_NAMES:
        got = one.batch_path_gradient(one.path_terms(lam, mode), rows)  # central differences
        want = ref.batch_path_gradient(ref.path_terms(lam, mode), rows)
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-12 * np.max(np.abs(want)))
        np.testing.assert_allclose(one.nominal_stress(lam, mode), ref.nominal_stress(lam, mode))
    np.testing.assert_allclose(one.batch_shear_modulus(rows), rows[:, 0], rtol=1e-14)
    np.testing.assert_allclose(one.tension(lam, 2), ref.tension(lam, 2), rtol=1e-12)
    lp = of.Chamber(one, r0=0.01, d0=1e-3).limit_points()
    assert lp.lam_a == pytest.approx(7 ** (1 / 6), rel=1e-14)
    # and it fits: its residual, Jacobian (central differences) and start are the generic ones
    y = ref.nominal_stress(lam, "uniaxial")
    res = of.fit(_BatchedOnlyNeoHookean(1e5), (lam, y), kind="uniaxial", starts=1)
    assert res.params["mu"] == pytest.approx(4e5, rel=1e-8)
