"""Common machinery of incompressible, isotropic hyperelastic laws.

Every homogeneous test used here follows a *power path* of principal stretches
``(lam**e1, lam**e2, lam**e3)`` with ``e1 + e2 + e3 = 0`` (incompressible):

=============  ==================  ==========================================
mode           exponents           nominal stress along the loading direction
=============  ==================  ==========================================
uniaxial       (1, -1/2, -1/2)     P = dw/dlam
equibiaxial    (1, 1, -2)          P = (1/2) dw/dlam (either in-plane direction)
planar         (1, 0, -1)          P = dw/dlam (pure shear, lateral stretch held at 1)
=============  ==================  ==========================================

with ``w(lam) = W(lam**e1, lam**e2, lam**e3)`` the strain energy along the path, because the
work done per undeformed volume is shared equally by the loaded directions. A law only has to
give ``w`` and its first three lam-derivatives along any power path, and the gradient of
``dw/dlam`` with respect to its parameters; everything else (nominal stress, the thin-sphere
tension and its derivatives) follows here, once for all laws.

The thin spherical chamber (radius r0, wall d0) holds the pressure
``p = (d0/r0) T(lam)`` with the *tension* ``T(lam) = lam**-2 dpsi/dlam`` and
``psi(lam) = w_equibiaxial(lam)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.core.arguments import as_stretch

Array = NDArray[np.float64]

#: principal-stretch exponents of each homogeneous mode
MODES: dict[str, tuple[float, float, float]] = {
    "uniaxial": (1.0, -0.5, -0.5),
    "equibiaxial": (1.0, 1.0, -2.0),
    "planar": (1.0, 0.0, -1.0),
}
#: number of loaded directions that share dw/dlam
_MODE_SHARE: dict[str, float] = {"uniaxial": 1.0, "equibiaxial": 2.0, "planar": 1.0}
_EQUIBIAXIAL = np.array(MODES["equibiaxial"])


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


def power_sum_derivative(lam: Array, powers: Array, order: int) -> Array:
    """``d^order/dlam^order  sum_i lam**powers_i`` for a 1-D array ``lam``.

    Parameters
    ----------
    lam : ndarray, shape (n,)
        Stretches.
    powers : ndarray, shape (k,)
        Exponents of the power terms.
    order : int
        Derivative order (0 gives the sum itself).
    """
    coef = falling_factorial(powers, order)[:, None]
    return np.sum(coef * lam[None, :] ** (powers[:, None] - order), axis=0)


@dataclass(frozen=True)
class ParamSpec:
    """Description of one law parameter.

    Attributes
    ----------
    name : str
        Parameter name as used in vectors, fits and JSON (e.g. ``"mu_1"``).
    unit : str
        Unit of the value (``"Pa"`` or ``"1"`` for dimensionless).
    lower, upper : float
        Bounds a fit may use (may be infinite).
    description : str
        One line for reports.
    """

    name: str
    unit: str
    lower: float
    upper: float
    description: str


class HyperelasticLaw(ABC):
    """Base class of the laws: frozen dataclasses with vectorised, pure methods.

    Subclasses implement :meth:`_path_w` (energy along a power path and its
    lam-derivatives), :meth:`_path_dw_grad` (parameter gradient of ``dw/dlam``),
    the parameter vector round trip and the material-stability conditions.
    """

    #: registry family name ("ogden" laws override :attr:`name`)
    family: ClassVar[str] = ""

    # ----------------------------------------------------------------- to implement
    @abstractmethod
    def _path_w(self, lam: Array, exps: Array, order: int) -> Array:
        """``d^order w / dlam^order`` along the power path ``exps`` (order 0..3), Pa."""

    @abstractmethod
    def _path_dw_grad(self, lam: Array, exps: Array) -> Array:
        """Gradient of ``dw/dlam`` with respect to the parameters, shape (n_params, n)."""

    @property
    @abstractmethod
    def param_specs(self) -> tuple[ParamSpec, ...]:
        """Specifications of the parameters, in vector order."""

    @abstractmethod
    def to_vector(self) -> Array:
        """Parameter values as a float vector in :attr:`param_names` order."""

    @abstractmethod
    def from_vector(self, x: ArrayLike) -> HyperelasticLaw:
        """A new law of the same family and size with parameters ``x``."""

    @property
    @abstractmethod
    def shear_modulus(self) -> float:
        """Small-strain shear modulus mu0, Pa."""

    @abstractmethod
    def stability_violations(self) -> list[str]:
        """Material-stability conditions this parameter set fails (empty when stable)."""

    # ----------------------------------------------------------------- hooks
    def _check_domain(self, lam: Array, exps: Array) -> None:  # noqa: B027 - optional hook
        """Raise ``ValueError`` for stretches outside the law's domain (Gent lock-up)."""

    def max_stretch(self, mode: str = "equibiaxial") -> float:
        """Largest admissible stretch in ``mode`` (lock-up); ``inf`` for laws without one."""
        mode_exponents(mode)
        return math.inf

    # ----------------------------------------------------------------- derived API
    @property
    def name(self) -> str:
        """Registry name of this law (e.g. ``"gent"``, ``"ogden3"``)."""
        return self.family

    @property
    def param_names(self) -> tuple[str, ...]:
        """Parameter names in vector order."""
        return tuple(s.name for s in self.param_specs)

    @property
    def params(self) -> dict[str, float]:
        """Parameters as an ordered ``{name: value}`` dict (SI units)."""
        return dict(zip(self.param_names, self.to_vector().tolist(), strict=True))

    def is_stable(self) -> bool:
        """True when no material-stability condition fails."""
        return not self.stability_violations()

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-able description: ``{"law": name, "params": {...}}``."""
        return {"law": self.name, "params": self.params}

    def _prepare(self, lam: ArrayLike, exps: Array, name: str = "lam") -> tuple[Array, tuple]:
        arr = as_stretch(lam, name)
        flat = np.atleast_1d(arr).ravel()
        self._check_domain(flat, exps)
        return flat, arr.shape

    def path_energy(self, lam: ArrayLike, mode: str, order: int = 0) -> Array:
        """Strain energy ``w`` along ``mode``'s path, or its ``order``-th lam-derivative.

        Parameters
        ----------
        lam : array_like
            Stretch in the loading direction (dimensionless, > 0).
        mode : {"uniaxial", "equibiaxial", "planar"}
            Homogeneous deformation.
        order : {0, 1, 2, 3}
            Derivative order.

        Returns
        -------
        ndarray
            Pa (per unit stretch**order), same shape as ``lam``.
        """
        if order not in (0, 1, 2, 3):
            raise ValueError(f"order must be 0, 1, 2 or 3; got {order!r}")
        exps = mode_exponents(mode)
        flat, shape = self._prepare(lam, exps)
        return self._path_w(flat, exps, order).reshape(shape)

    def energy(self, lam: ArrayLike) -> Array:
        """Strain energy density in equibiaxial stretch ``(lam, lam, lam**-2)``, Pa."""
        return self.path_energy(lam, "equibiaxial", 0)

    def nominal_stress(self, lam: ArrayLike, mode: str) -> Array:
        """Nominal (first Piola-Kirchhoff) stress along the loading direction, Pa.

        Force per undeformed area for incompressible uniaxial, equibiaxial (either
        in-plane direction) or planar (pure shear) tension at stretch ``lam``.
        """
        return self.path_energy(lam, mode, 1) / _MODE_SHARE[mode]

    def nominal_stress_gradient(self, lam: ArrayLike, mode: str) -> Array:
        """Derivatives of :meth:`nominal_stress` with respect to the parameters.

        Returns
        -------
        ndarray, shape (n_params, n)
            Pa per parameter unit, rows in :attr:`param_names` order, ``lam`` flattened.
        """
        exps = mode_exponents(mode)
        flat, _ = self._prepare(lam, exps)
        return self._path_dw_grad(flat, exps) / _MODE_SHARE[mode]

    def tension(self, lam: ArrayLike, order: int = 0) -> Array:
        """Thin-sphere tension ``T = lam**-2 dpsi/dlam`` (Pa), or its lam-derivatives.

        The pressure of a thin spherical chamber is ``p = (d0/r0) T(lam)``.

        Parameters
        ----------
        lam : array_like
            Stretch r/r0 (> 0).
        order : {0, 1, 2}
            0 for T, 1 for dT/dlam, 2 for d2T/dlam2.
        """
        if order not in (0, 1, 2):
            raise ValueError(f"order must be 0, 1 or 2; got {order!r}")
        flat, shape = self._prepare(lam, _EQUIBIAXIAL)
        d1 = self._path_w(flat, _EQUIBIAXIAL, 1)
        if order == 0:
            out = d1 / flat**2
        elif order == 1:
            d2 = self._path_w(flat, _EQUIBIAXIAL, 2)
            out = -2.0 * d1 / flat**3 + d2 / flat**2
        else:
            d2 = self._path_w(flat, _EQUIBIAXIAL, 2)
            d3 = self._path_w(flat, _EQUIBIAXIAL, 3)
            out = 6.0 * d1 / flat**4 - 4.0 * d2 / flat**3 + d3 / flat**2
        return out.reshape(shape)

    def tension_gradient(self, lam: ArrayLike) -> Array:
        """Derivatives of :meth:`tension` with respect to the parameters, (n_params, n)."""
        flat, _ = self._prepare(lam, _EQUIBIAXIAL)
        return self._path_dw_grad(flat, _EQUIBIAXIAL) / flat[None, :] ** 2

    def _vector_check(self, x: ArrayLike) -> Array:
        vec = np.asarray(x, dtype=float).ravel()
        n = len(self.param_specs)
        if vec.size != n:
            raise ValueError(
                f"x must hold {n} values {self.param_names} for {self.name}; got {vec.size}"
            )
        if not np.all(np.isfinite(vec)):
            raise ValueError(f"x must be finite; got {vec.tolist()}")
        return vec

    def __repr__(self) -> str:
        inner = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in fields(self))  # type: ignore[arg-type]
        return f"{type(self).__name__}({inner})"


def as_law(obj: Any, name: str = "law") -> HyperelasticLaw:
    """The hyperelastic law of ``obj``: a law itself, or the ``.law`` of what holds one.

    A fitted model (:class:`ogdenfit.model.FittedModel`) *has* a law; wherever a law is
    expected (a chamber, a fit's start, a plot) it may be passed instead and its law is used.
    An object that is not a :class:`HyperelasticLaw` but offers the law interface (``tension``
    and ``max_stretch``, e.g. a test's closed form) is taken as it is.

    Raises
    ------
    TypeError
        Neither a law nor something holding one (the message names ``name``).
    """
    if isinstance(obj, HyperelasticLaw):
        return obj
    inner = getattr(obj, "law", None)
    if inner is not None and hasattr(inner, "tension"):
        return inner
    if hasattr(obj, "tension") and hasattr(obj, "max_stretch"):
        return obj
    raise TypeError(f"{name} must be a hyperelastic law or a fitted model; got {obj!r}")
