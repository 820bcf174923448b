"""Laws written in the invariants: ``W = f(I1 - 3) + g(I2 - 3)``.

Along a power path ``lam_i = lam**e_i`` the invariants are power sums,
``I1 = sum_i lam**(2 e_i)`` and (incompressible) ``I2 = sum_i lam**(-2 e_i)``, so the
lam-derivatives of ``w`` follow from Faa di Bruno's formula up to third order.
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from ogdenfit.laws.base import Array, HyperelasticLaw, power_sum_derivative


class InvariantLaw(HyperelasticLaw):
    """Base of separable invariant laws; subclasses give ``f`` and optionally ``g``."""

    @abstractmethod
    def _f(self, x: Array, order: int) -> Array:
        """``d^order f / dx^order`` at ``x = I1 - 3`` (order 0..3), Pa."""

    @abstractmethod
    def _f1_grad(self, x: Array) -> Array:
        """Gradient of ``f'(x)`` with respect to the parameters, (n_params, n)."""

    def _g(self, y: Array, order: int) -> Array:
        """``d^order g / dy^order`` at ``y = I2 - 3``; zero unless the law uses I2."""
        return np.zeros_like(y)

    def _g1_grad(self, y: Array) -> Array:
        """Gradient of ``g'(y)`` with respect to the parameters, (n_params, n)."""
        return np.zeros((len(self.param_specs), y.size))

    @staticmethod
    def _invariant_derivs(lam: Array, powers: Array) -> list[Array]:
        return [power_sum_derivative(lam, powers, n) for n in range(4)]

    def _x(self, lam: Array, exps: Array) -> Array:
        return power_sum_derivative(lam, 2.0 * exps, 0) - 3.0

    def _path_w(self, lam: Array, exps: Array, order: int) -> Array:
        return _compose(self._f, self._invariant_derivs(lam, 2.0 * exps), order) + _compose(
            self._g, self._invariant_derivs(lam, -2.0 * exps), order
        )

    def _path_dw_grad(self, lam: Array, exps: Array) -> Array:
        i1 = self._invariant_derivs(lam, 2.0 * exps)
        i2 = self._invariant_derivs(lam, -2.0 * exps)
        return (
            self._f1_grad(i1[0] - 3.0) * i1[1][None, :]
            + self._g1_grad(i2[0] - 3.0) * i2[1][None, :]
        )


def _compose(func, inv: list[Array], order: int) -> Array:
    """n-th lam-derivative of ``func(I(lam) - 3)`` given ``I`` and its derivatives."""
    x = inv[0] - 3.0
    if order == 0:
        return func(x, 0)
    d1, d2, d3 = inv[1], inv[2], inv[3]
    f1 = func(x, 1)
    if order == 1:
        return f1 * d1
    f2 = func(x, 2)
    if order == 2:
        return f2 * d1**2 + f1 * d2
    f3 = func(x, 3)
    return f3 * d1**3 + 3.0 * f2 * d1 * d2 + f1 * d3
