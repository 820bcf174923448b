"""Ogden's law with any number of terms (Ogden 1972).

``W = sum_k mu_k / alpha_k (lam1**alpha_k + lam2**alpha_k + lam3**alpha_k - 3)``.
The paper's ``s_k`` are these ``mu_k``; its sphere pressure is
``p = 2 (d0/r0) sum_k mu_k (lam**(alpha_k-3) - lam**(-2 alpha_k-3))``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ogdenfit.laws.base import Array, HyperelasticLaw, ParamSpec, falling_factorial

MU_BOUND = 1e9  # Pa: a fit never needs a term modulus beyond 1 GPa for rubber
ALPHA_BOUND = 30.0


@dataclass(frozen=True, repr=False)
class Ogden(HyperelasticLaw):
    """Ogden law, ``W = sum_k mu_k/alpha_k (sum_i lam_i**alpha_k - 3)``.

    Parameters
    ----------
    mu : sequence of float
        Term moduli mu_k, Pa.
    alpha : sequence of float
        Term exponents alpha_k (dimensionless, non-zero), same length as ``mu``.

    Notes
    -----
    Small-strain shear modulus ``mu0 = (1/2) sum_k mu_k alpha_k``. Material stability
    (Ogden's sufficient condition for a stable stored energy): ``mu_k alpha_k > 0`` for
    every term.
    """

    mu: tuple[float, ...]
    alpha: tuple[float, ...]
    family = "ogden"

    def __init__(self, mu: Sequence[float] | ArrayLike, alpha: Sequence[float] | ArrayLike):
        mu_t = _as_terms(mu, "mu")
        alpha_t = _as_terms(alpha, "alpha")
        if len(mu_t) != len(alpha_t):
            raise ValueError(
                f"mu and alpha must have the same number of terms; got {len(mu_t)} mu "
                f"{list(mu_t)} and {len(alpha_t)} alpha {list(alpha_t)}"
            )
        for k, a in enumerate(alpha_t):
            if a == 0.0:
                raise ValueError(f"alpha[{k}] must be non-zero (W divides by alpha); got 0.0")
        object.__setattr__(self, "mu", mu_t)
        object.__setattr__(self, "alpha", alpha_t)

    @property
    def n_terms(self) -> int:
        """Number of Ogden terms K."""
        return len(self.mu)

    @property
    def name(self) -> str:
        return f"ogden{self.n_terms}"

    @property
    def param_specs(self) -> tuple[ParamSpec, ...]:
        k = range(1, self.n_terms + 1)
        mus = tuple(
            ParamSpec(f"mu_{i}", "Pa", -MU_BOUND, MU_BOUND, f"modulus of Ogden term {i}") for i in k
        )
        alphas = tuple(
            ParamSpec(f"alpha_{i}", "1", -ALPHA_BOUND, ALPHA_BOUND, f"exponent of Ogden term {i}")
            for i in k
        )
        return mus + alphas

    def to_vector(self) -> Array:
        return np.array(self.mu + self.alpha, dtype=float)

    def from_vector(self, x: ArrayLike) -> Ogden:
        vec = self._vector_check(x)
        return Ogden(mu=vec[: self.n_terms], alpha=vec[self.n_terms :])

    @property
    def shear_modulus(self) -> float:
        return 0.5 * float(np.dot(self.mu, self.alpha))

    def stability_violations(self) -> list[str]:
        out = [
            f"mu_{k + 1} * alpha_{k + 1} = {m * a:.6g} Pa must be > 0"
            for k, (m, a) in enumerate(zip(self.mu, self.alpha, strict=True))
            if not m * a > 0.0
        ]
        return out

    def _path_w(self, lam: Array, exps: Array, order: int) -> Array:
        mu = np.asarray(self.mu)[:, None]
        alpha = np.asarray(self.alpha)[:, None]
        m = alpha * exps[None, :]  # (K, 3) powers of lam
        coef = falling_factorial(m, order) * (mu / alpha)  # (K, 3)
        terms = lam[None, None, :] ** (m[:, :, None] - order)  # (K, 3, n)
        total = np.einsum("kj,kjn->n", coef, terms)
        if order == 0:
            total = total - 3.0 * float(np.sum(np.asarray(self.mu) / np.asarray(self.alpha)))
        return total

    def _path_dw_grad(self, lam: Array, exps: Array) -> Array:
        alpha = np.asarray(self.alpha)[:, None]
        mu = np.asarray(self.mu)[:, None]
        m = alpha * exps[None, :]
        terms = lam[None, None, :] ** (m[:, :, None] - 1.0)  # (K, 3, n)
        # dw/dlam = sum_k mu_k sum_i e_i lam**(alpha_k e_i - 1)
        d_mu = np.einsum("j,kjn->kn", exps, terms)
        d_alpha = mu * np.einsum("j,kjn->kn", exps**2, terms) * np.log(lam)[None, :]
        return np.vstack([d_mu, d_alpha])


def _as_terms(values: Sequence[float] | ArrayLike, name: str) -> tuple[float, ...]:
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty list of numbers; got {values!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got {arr.tolist()}")
    return tuple(float(v) for v in arr)
