"""Vectorised law evaluation for many parameter vectors at once.

A law object evaluates one parameter set. Sampling (emcee walkers) and multi-start need the
same quantity for a whole matrix of parameter sets; :class:`PathKernel` gives

    ``dw/dlam`` along one deformation path, for ``Theta`` of shape (m, p) -> (m, n)

with the stretches fixed at construction (everything that depends only on the stretches --
logarithms, invariants -- is computed once). Nominal stress and tension follow from it
(:mod:`ogdenfit.laws.base`): ``P = dw/dlam / share`` and ``T = dw_equibiaxial/dlam / lam**2``.

The formulas are the laws' own (see each law's docstring); the tests check every kernel
against the law objects' ``nominal_stress`` and ``tension`` for random parameters. A family
without a kernel falls back to a loop over ``law.from_vector(theta)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ogdenfit.laws.base import HyperelasticLaw, mode_exponents, power_sum_derivative

Array = NDArray[np.float64]

#: number of loaded directions sharing dw/dlam (nominal stress = dw/dlam / share)
SHARE = {"uniaxial": 1.0, "equibiaxial": 2.0, "planar": 1.0}


class PathKernel:
    """``dw/dlam`` of one law family along one path at fixed stretches, for many parameters.

    Parameters
    ----------
    template : HyperelasticLaw
        A law of the family and size to evaluate (its parameter values are not used).
    lam : ndarray, shape (n,)
        Stretches (> 0).
    mode : {"uniaxial", "equibiaxial", "planar"}
        Path.
    """

    def __init__(self, template: HyperelasticLaw, lam: Array, mode: str) -> None:
        self.template = template
        self.family = getattr(template, "family", "")
        self.mode = mode
        self.lam = np.asarray(lam, dtype=float)
        exps = mode_exponents(mode)
        self._exps = exps
        if self.family == "ogden":
            nz = exps[exps != 0.0]
            vals, counts = np.unique(nz, return_counts=True)
            self._e = vals  # distinct non-zero exponents
            self._coef = vals * counts  # sum over directions of e_j
            self._loglam = np.log(self.lam)
            self._fast = None
            if vals.size == 2 and 1.0 in vals:
                j1 = int(np.flatnonzero(vals == 1.0)[0])
                self._fast = (float(self._coef[j1]), float(self._coef[1 - j1]), float(vals[1 - j1]))
        elif self.family in ("neo-hookean", "mooney-rivlin", "yeoh", "gent"):
            self._x1 = power_sum_derivative(self.lam, 2.0 * exps, 0) - 3.0
            self._d1 = power_sum_derivative(self.lam, 2.0 * exps, 1)
            self._d2 = power_sum_derivative(self.lam, -2.0 * exps, 1)

    @property
    def x_max(self) -> float:
        """Largest ``I1 - 3`` on these stretches."""
        return float(np.max(power_sum_derivative(self.lam, 2.0 * self._exps, 0) - 3.0))

    def __call__(self, theta: Array) -> Array:
        """``dw/dlam`` (Pa) for parameter rows ``theta`` (m, p) -> (m, n).

        Rows outside the law's domain (Gent at or beyond lock-up) give ``inf`` or NaN; callers
        screen parameters with their support check first.
        """
        t = np.atleast_2d(np.asarray(theta, dtype=float))
        f = self.family
        if f == "ogden":
            k = t.shape[1] // 2
            mu, alpha = t[:, :k], t[:, k:]
            # dw/dlam = sum_k mu_k sum_j c_j lam**(alpha_k e_j - 1). Every path has e = 1 and
            # one other exponent e2, so with P = lam**alpha_k one exp per term suffices:
            # lam**(alpha e2) = P**e2 (a reciprocal or square root for -1, -2, -1/2).
            if self._fast is not None:
                c1, c2, e2 = self._fast
                pw = np.exp(alpha[:, :, None] * self._loglam)  # (m, K, n)
                if e2 == -1.0:
                    other = 1.0 / pw
                elif e2 == -2.0:
                    other = 1.0 / (pw * pw)
                elif e2 == -0.5:
                    other = 1.0 / np.sqrt(pw)
                else:
                    other = pw**e2
                terms = c1 * pw + c2 * other
                return np.matmul(mu[:, None, :], terms)[:, 0] / self.lam
            powers = alpha[:, :, None] * self._e[None, None, :] - 1.0  # (m, K, J)
            terms = np.exp(powers[..., None] * self._loglam)  # (m, K, J, n)
            weights = mu[:, :, None] * self._coef[None, None, :]  # (m, K, J)
            m = t.shape[0]
            return np.matmul(weights.reshape(m, 1, -1), terms.reshape(m, -1, self.lam.size))[:, 0]
        if f == "neo-hookean":
            return 0.5 * t[:, :1] * self._d1[None, :]
        if f == "mooney-rivlin":
            return t[:, :1] * self._d1[None, :] + t[:, 1:2] * self._d2[None, :]
        if f == "yeoh":
            x = self._x1[None, :]
            f1 = t[:, :1] + 2.0 * t[:, 1:2] * x + 3.0 * t[:, 2:3] * x**2
            return f1 * self._d1[None, :]
        if f == "gent":
            mu, jm = t[:, :1], t[:, 1:2]
            with np.errstate(divide="ignore", invalid="ignore"):
                gap = jm - self._x1[None, :]
                out = 0.5 * mu * jm / gap * self._d1[None, :]
            return np.where(gap > 0, out, np.inf)
        out = np.empty((t.shape[0], self.lam.size))
        for i, row in enumerate(t):
            out[i] = self.template.from_vector(row).path_energy(self.lam, self.mode, 1)
        return out

    def gradient(self, law: HyperelasticLaw) -> Array:
        """Analytic parameter gradient of ``dw/dlam`` from the law, shape (p, n)."""
        return law.nominal_stress_gradient(self.lam, self.mode) * SHARE[self.mode]
