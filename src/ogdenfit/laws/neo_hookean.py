"""Neo-Hookean law, ``W = mu/2 (I1 - 3)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ogdenfit.core.arguments import finite_scalar
from ogdenfit.laws.base import Array, ParamSpec
from ogdenfit.laws.invariant import InvariantLaw


@dataclass(frozen=True, repr=False)
class NeoHookean(InvariantLaw):
    """Neo-Hookean law.

    Parameters
    ----------
    mu : float
        Shear modulus, Pa. Stable when ``mu > 0``.

    Notes
    -----
    The inflated sphere's pressure ``p = 2 mu (d0/r0)(lam**-1 - lam**-7)`` has a single
    maximum at ``lam = 7**(1/6)`` and then falls towards zero: no minimum, no second stable
    branch.
    """

    mu: float
    family = "neo-hookean"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", finite_scalar(self.mu, "mu", "Pa"))

    @property
    def param_specs(self) -> tuple[ParamSpec, ...]:
        return (ParamSpec("mu", "Pa", 0.0, 1e10, "shear modulus"),)

    def to_vector(self) -> Array:
        return np.array([self.mu])

    def from_vector(self, x: ArrayLike) -> NeoHookean:
        (mu,) = self._vector_check(x)
        return NeoHookean(mu=mu)

    @property
    def shear_modulus(self) -> float:
        return self.mu

    def stability_violations(self) -> list[str]:
        return [] if self.mu > 0 else [f"mu = {self.mu:.6g} Pa must be > 0"]

    def _f(self, x: Array, order: int) -> Array:
        if order == 0:
            return 0.5 * self.mu * x
        if order == 1:
            return np.full_like(x, 0.5 * self.mu)
        return np.zeros_like(x)

    def _f1_grad(self, x: Array) -> Array:
        return np.full((1, x.size), 0.5)
