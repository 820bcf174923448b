"""Kinematics of the homogeneous tests: power paths of principal stretches and their invariants.

Every homogeneous test used here follows a *power path* of principal stretches
``(lam**e1, lam**e2, lam**e3)`` with ``e1 + e2 + e3 = 0`` (incompressible):

=============  ==================  ==========================================
mode           exponents           nominal stress along the loading direction
=============  ==================  ==========================================
uniaxial       (1, -1/2, -1/2)     P = dw/dlam
equibiaxial    (1, 1, -2)          P = (1/2) dw/dlam (either in-plane direction)
planar         (1, 0, -1)          P = dw/dlam (pure shear, lateral stretch held at 1)
=============  ==================  ==========================================

with ``w(lam) = W(lam**e1, lam**e2, lam**e3)`` the strain energy along the path: the work done
per undeformed volume is shared equally by the loaded directions (:data:`SHARE`). Along a
power path the invariants are power sums, ``I1 = sum_i lam**(2 e_i)`` and (incompressible)
``I2 = sum_i lam**(-2 e_i)``. Nothing here depends on a law.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: principal-stretch exponents of each homogeneous mode
MODES: dict[str, tuple[float, float, float]] = {
    "uniaxial": (1.0, -0.5, -0.5),
    "equibiaxial": (1.0, 1.0, -2.0),
    "planar": (1.0, 0.0, -1.0),
}
#: number of loaded directions that share dw/dlam (nominal stress = dw/dlam / share)
SHARE: dict[str, float] = {"uniaxial": 1.0, "equibiaxial": 2.0, "planar": 1.0}


def mode_exponents(mode: str) -> Array:
    """Return the principal-stretch exponents of a deformation ``mode``.

    Raises
    ------
    ValueError
        For an unknown mode, listing the valid ones.
    """
    try:
        return np.array(MODES[mode], dtype=float)
    except (KeyError, TypeError):
        raise ValueError(f"mode must be one of {sorted(MODES)}; got {mode!r}") from None


def falling_factorial(m: ArrayLike, n: int) -> Array:
    """``m (m-1) ... (m-n+1)``: the n-th derivative coefficient of ``lam**m``."""
    m = np.asarray(m, dtype=float)
    out = np.ones_like(m)
    for j in range(n):
        out = out * (m - j)
    return out


def power_sum_derivative(lam: ArrayLike, powers: ArrayLike, order: int) -> Array:
    """``d^order/dlam^order  sum_i lam**powers_i`` for stretches ``lam`` of any shape.

    Parameters
    ----------
    lam : array_like
        Stretches (> 0), any shape.
    powers : array_like, shape (k,)
        Exponents of the power terms.
    order : int
        Derivative order (0 gives the sum itself).

    Returns
    -------
    ndarray
        Same shape as ``lam``.
    """
    lam = np.asarray(lam, dtype=float)
    powers = np.asarray(powers, dtype=float)
    coef = falling_factorial(powers, order)
    out = np.zeros_like(lam)
    for c, p in zip(coef.tolist(), powers.tolist(), strict=True):
        if c != 0.0:
            out = out + c * lam ** (p - order)
    return out


def first_invariant(lam: ArrayLike, mode: str) -> Array:
    """``I1 = sum_i lam_i**2`` along ``mode``'s path at stretches ``lam`` (any shape)."""
    return power_sum_derivative(lam, 2.0 * mode_exponents(mode), 0)
