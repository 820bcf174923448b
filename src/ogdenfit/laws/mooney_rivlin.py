"""Mooney-Rivlin law, ``W = c10 (I1 - 3) + c01 (I2 - 3)``."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ogdenfit.core.arguments import finite_scalar
from ogdenfit.laws.base import Array, ParamSpec
from ogdenfit.laws.invariant import InvariantLaw

#: t* = 19 + sqrt(396) solves t**2 - 38 t - 35 = 0 (t = lam**6 at the threshold)
_T_STAR = 19.0 + math.sqrt(396.0)
#: the sphere has limit points iff c01/c10 < this (about 0.2144)
BISTABILITY_RATIO = (_T_STAR - 7.0) / (_T_STAR ** (1.0 / 3.0) * (_T_STAR + 5.0))


@dataclass(frozen=True, repr=False)
class MooneyRivlin(InvariantLaw):
    """Mooney-Rivlin law.

    Parameters
    ----------
    c10, c01 : float
        Moduli, Pa. Small-strain shear modulus ``2 (c10 + c01)``.

    Notes
    -----
    Stability: ``c10 + c01 > 0`` (positive shear modulus) and the Baker-Ericksen /
    strong-ellipticity conditions for all stretches, ``c10 >= 0`` and ``c01 >= 0``.

    Limit points of the inflated sphere: ``T(lam) = 4 c10 (lam**-1 - lam**-7)(1 + k lam**2)``
    with ``k = c01/c10``. ``dT/dlam = 0`` gives ``k = h(lam) = (lam**6 - 7)/(lam**8 + 5 lam**2)``;
    with ``s = lam**2``, ``h'(s) = 0`` reduces to ``t**2 - 38 t - 35 = 0`` for ``t = s**3``, so
    ``h`` peaks at ``t* = 19 + sqrt(396)`` (``lam = t***(1/6)`` about 1.841) with value
    ``k* = (t* - 7)/(t***(1/3) (t* + 5))`` about 0.2144 (:data:`BISTABILITY_RATIO`). The curve has a
    maximum and a minimum iff ``0 <= c01/c10 < k*`` and is monotone for larger ratios.
    """

    c10: float
    c01: float
    family = "mooney-rivlin"

    def __post_init__(self) -> None:
        object.__setattr__(self, "c10", finite_scalar(self.c10, "c10", "Pa"))
        object.__setattr__(self, "c01", finite_scalar(self.c01, "c01", "Pa"))

    @property
    def param_specs(self) -> tuple[ParamSpec, ...]:
        return (
            ParamSpec("c10", "Pa", -1e10, 1e10, "modulus of the I1 term"),
            ParamSpec("c01", "Pa", -1e10, 1e10, "modulus of the I2 term"),
        )

    def to_vector(self) -> Array:
        return np.array([self.c10, self.c01])

    def from_vector(self, x: ArrayLike) -> MooneyRivlin:
        c10, c01 = self._vector_check(x)
        return MooneyRivlin(c10=c10, c01=c01)

    @property
    def shear_modulus(self) -> float:
        return 2.0 * (self.c10 + self.c01)

    def stability_violations(self) -> list[str]:
        out = []
        if not self.c10 + self.c01 > 0:
            out.append(f"c10 + c01 = {self.c10 + self.c01:.6g} Pa must be > 0")
        if self.c10 < 0:
            out.append(f"c10 = {self.c10:.6g} Pa must be >= 0")
        if self.c01 < 0:
            out.append(f"c01 = {self.c01:.6g} Pa must be >= 0")
        return out

    def _f(self, x: Array, order: int) -> Array:
        return _linear(self.c10, x, order)

    def _g(self, y: Array, order: int) -> Array:
        return _linear(self.c01, y, order)

    def _f1_grad(self, x: Array) -> Array:
        return np.vstack([np.ones_like(x), np.zeros_like(x)])

    def _g1_grad(self, y: Array) -> Array:
        return np.vstack([np.zeros_like(y), np.ones_like(y)])


def _linear(c: float, x: Array, order: int) -> Array:
    if order == 0:
        return c * x
    if order == 1:
        return np.full_like(x, c)
    return np.zeros_like(x)
