"""Parametrisations: the coordinates the optimiser moves in, chosen so that every point it can
reach is a materially stable law inside the law's bounds (and, for Gent, inside its domain).

Each law family has a :class:`LawTransform` between its *physical* parameter vector (the
law's ``to_vector()`` order and units) and an *internal* vector ``u`` with box bounds:

============== ======================================================== =====================
family         internal coordinates                                      enforces
============== ======================================================== =====================
ogden (K)      ``log|mu_k|`` and ``alpha_k``; ``mu_k = sign(alpha_k)      ``mu_k alpha_k > 0``
               exp(log|mu_k|)``; the sign of each ``alpha_k`` is held
               by its box (its start's sign: the *sign pattern*)
neo-hookean    ``log mu``                                                ``mu > 0``
gent           ``log mu``, ``log jm`` with ``jm > max(I1 - 3)`` of data  ``mu > 0``, domain
mooney-rivlin  ``c10``, ``c01`` in ``[0, upper]``                        ``c10, c01 >= 0``
yeoh           ``log c10``, ``d = c20 + sqrt(3 c10 c30) >= 0``,          ``dW/dI1 > 0`` for
               ``q = sqrt(c30) >= 0``                                    all ``I1 >= 3``
other          the physical parameters, boxes from ``param_specs``       bounds only
============== ======================================================== =====================

Upper bounds come from the law's
:attr:`~ogdenfit.laws.base.HyperelasticLaw.param_specs`. All maps are vectorised: they take
``(p,)`` or ``(m, p)`` arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ogdenfit.laws.base import HyperelasticLaw

Array = NDArray[np.float64]

#: smallest |alpha_k| of an Ogden term (a term with alpha -> 0 carries no stress)
ALPHA_MIN = 1e-2
#: log-moduli never go below log(MODULUS_FLOOR * stress scale of the data)
MODULUS_FLOOR = 1e-12


@dataclass(frozen=True)
class LawTransform:
    """Map between physical law parameters ``theta`` and internal coordinates ``u``.

    Attributes
    ----------
    family : str
        Law family this transform handles.
    names : tuple of str
        Physical parameter names.
    internal_names : tuple of str
        Names of the internal coordinates (e.g. ``"log|mu_1|"``).
    elementwise : bool
        True when internal coordinate i depends only on physical parameter i (then single
        parameters may be held fixed).
    x_max : float
        Largest ``I1 - 3`` reached by the data (Gent's domain); 0 otherwise.
    stress_scale : float
        Typical magnitude of the data, Pa (sets the floor of log-moduli).
    """

    family: str
    names: tuple[str, ...]
    internal_names: tuple[str, ...]
    elementwise: bool
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    x_max: float = 0.0
    stress_scale: float = 1.0

    # ------------------------------------------------------------------ maps
    def to_internal(self, theta: Array) -> Array:
        """Internal coordinates of physical parameters ``theta`` ((p,) or (m, p))."""
        t = np.asarray(theta, dtype=float)
        f = self.family
        if f == "ogden":
            k = t.shape[-1] // 2
            with np.errstate(divide="ignore"):
                return np.concatenate([np.log(np.abs(t[..., :k])), t[..., k:]], axis=-1)
        if f in ("neo-hookean", "gent"):
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.log(t)
        if f == "yeoh":
            c10, c20, c30 = t[..., 0], t[..., 1], t[..., 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                q = np.sqrt(np.maximum(c30, 0.0))
                d = c20 + np.sqrt(3.0 * np.maximum(c10, 0.0)) * q
                return np.stack([np.log(c10), d, q], axis=-1)
        return t.copy()

    def from_internal(self, u: Array) -> Array:
        """Physical parameters of internal coordinates ``u`` ((p,) or (m, p))."""
        u = np.asarray(u, dtype=float)
        f = self.family
        if f == "ogden":
            k = u.shape[-1] // 2
            alpha = u[..., k:]
            return np.concatenate([np.sign(alpha) * np.exp(u[..., :k]), alpha], axis=-1)
        if f in ("neo-hookean", "gent"):
            return np.exp(u)
        if f == "yeoh":
            c10 = np.exp(u[..., 0])
            d, q = u[..., 1], u[..., 2]
            return np.stack([c10, d - np.sqrt(3.0 * c10) * q, q * q], axis=-1)
        return u.copy()

    def jacobian(self, u: Array) -> Array:
        """``d theta / d u`` at a single internal point, shape (p, p)."""
        u = np.asarray(u, dtype=float)
        theta = self.from_internal(u)
        f = self.family
        if f == "ogden":
            k = u.size // 2
            return np.diag(np.concatenate([theta[:k], np.ones(k)]))
        if f in ("neo-hookean", "gent"):
            return np.diag(theta)
        if f == "yeoh":
            c10 = theta[0]
            q = u[2]
            jac = np.zeros((3, 3))
            jac[0, 0] = c10
            jac[1, 0] = -0.5 * math.sqrt(3.0 * c10) * q
            jac[1, 1] = 1.0
            jac[1, 2] = -math.sqrt(3.0 * c10)
            jac[2, 2] = 2.0 * q
            return jac
        return np.eye(u.size)

    def log_abs_diag(self, u: Array) -> Array:
        """``log |d theta_i / d u_i|`` per coordinate of an elementwise transform ((m, p))."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        f = self.family
        if f == "ogden":
            k = u.shape[-1] // 2
            return np.concatenate([u[:, :k], np.zeros_like(u[:, k:])], axis=1)
        if f in ("neo-hookean", "gent"):
            return u.copy()
        if not self.elementwise:
            raise ValueError(f"the {f} transform is not elementwise")
        return np.zeros_like(u)

    def log_abs_det_jacobian(self, u: Array) -> Array:
        """``log |det d theta / d u|`` ((p,) -> scalar, (m, p) -> (m,)); for priors."""
        u = np.asarray(u, dtype=float)
        f = self.family
        if f == "ogden":
            k = u.shape[-1] // 2
            return np.sum(u[..., :k], axis=-1)
        if f in ("neo-hookean", "gent"):
            return np.sum(u, axis=-1)
        if f == "yeoh":
            with np.errstate(divide="ignore"):
                return u[..., 0] + np.log(2.0 * np.abs(u[..., 2]))
        return np.zeros(u.shape[:-1])

    # ------------------------------------------------------------------ boxes
    def internal_bounds(self, u_start: Array) -> tuple[Array, Array]:
        """Box bounds of the internal coordinates around a start (fixes the sign pattern)."""
        lo = np.array(self.lower, dtype=float)
        hi = np.array(self.upper, dtype=float)
        if self.family == "ogden":
            k = lo.size // 2
            a = np.asarray(u_start, dtype=float)[k:]
            neg = a < 0
            lo_a = np.where(neg, -hi[k:], ALPHA_MIN)
            hi_a = np.where(neg, -ALPHA_MIN, hi[k:])
            lo = np.concatenate([lo[:k], lo_a])
            hi = np.concatenate([hi[:k], hi_a])
        return lo, hi

    def clip_start(self, u: Array) -> Array:
        """Move a start strictly inside its box (a start on or beyond a bound is pulled in)."""
        lo, hi = self.internal_bounds(u)
        u = np.asarray(u, dtype=float).copy()
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        inner_lo = np.where(np.isfinite(lo), lo + 1e-6 * span, -np.inf)
        inner_hi = np.where(np.isfinite(hi), hi - 1e-6 * span, np.inf)
        u = np.where(np.isfinite(u), u, np.where(np.isfinite(inner_lo), inner_lo, 0.0))
        return np.clip(u, inner_lo, inner_hi)

    def in_support(self, theta: Array) -> NDArray[np.bool_]:
        """Physical parameter sets that are stable, inside bounds and inside the domain."""
        t = np.atleast_2d(np.asarray(theta, dtype=float))
        ok = np.all(np.isfinite(t), axis=-1)
        f = self.family
        if f == "ogden":
            k = t.shape[-1] // 2
            mu, alpha = t[:, :k], t[:, k:]
            a = np.abs(alpha)
            each = (mu * alpha > 0) & (a >= ALPHA_MIN) & (a <= self.upper[k])
            each &= np.abs(mu) <= math.exp(self.upper[0])
            ok &= np.all(each, axis=-1)
        elif f in ("neo-hookean", "gent"):
            with np.errstate(divide="ignore", invalid="ignore"):
                ok &= np.all(t > 0, axis=-1) & np.all(np.log(t) <= np.array(self.upper), axis=-1)
            if f == "gent":
                ok &= t[:, 1] > self.x_max
        elif f == "mooney-rivlin":
            ok &= np.all(t >= 0, axis=-1) & (t.sum(axis=-1) > 0)
            ok &= np.all(t <= np.array(self.upper), axis=-1)
        elif f == "yeoh":
            c10, c20, c30 = t[:, 0], t[:, 1], t[:, 2]
            ok &= (c10 > 0) & (c30 >= 0)
            with np.errstate(invalid="ignore"):
                ok &= c20 + np.sqrt(3.0 * np.maximum(c10, 0) * np.maximum(c30, 0)) >= 0
            ok &= (c20 >= 0) | (c30 > 0)
        else:
            ok &= np.all((t >= np.array(self.lower)) & (t <= np.array(self.upper)), axis=-1)
        return ok if np.ndim(theta) > 1 else ok[0]


def transform_for(
    law: HyperelasticLaw, *, x_max: float = 0.0, stress_scale: float = 1.0
) -> LawTransform:
    """The :class:`LawTransform` of ``law``'s family, with bounds from its ``param_specs``.

    Parameters
    ----------
    law : HyperelasticLaw
        Any law (its values are not used, only its family and specs).
    x_max : float
        Largest ``I1 - 3`` of the data (for Gent: ``jm`` must exceed it).
    stress_scale : float
        Typical magnitude of the data, Pa; log-moduli are bounded below at
        ``log(MODULUS_FLOOR * stress_scale)`` so that a vanishing term stays finite.
    """
    specs = law.param_specs
    names = tuple(s.name for s in specs)
    family = getattr(law, "family", "")
    floor = math.log(MODULUS_FLOOR * max(stress_scale, 1e-300))
    if family == "ogden":
        k = len(specs) // 2
        mu_hi = max(abs(s.upper) for s in specs[:k])
        a_hi = max(abs(s.upper) for s in specs[k:])
        return LawTransform(
            family,
            names,
            tuple(f"log|{n}|" for n in names[:k]) + names[k:],
            True,
            (floor,) * k + (-a_hi,) * k,
            (math.log(mu_hi),) * k + (a_hi,) * k,
            stress_scale=stress_scale,
        )
    if family == "neo-hookean":
        return LawTransform(
            family,
            names,
            ("log mu",),
            True,
            (floor,),
            (math.log(specs[0].upper),),
            stress_scale=stress_scale,
        )
    if family == "gent":
        jm_lo = max(specs[1].lower, x_max * (1.0 + 1e-9) + 1e-12)
        return LawTransform(
            family,
            names,
            ("log mu", "log jm"),
            True,
            (floor, math.log(jm_lo)),
            (math.log(specs[0].upper), math.log(specs[1].upper)),
            x_max=x_max,
            stress_scale=stress_scale,
        )
    if family == "mooney-rivlin":
        return LawTransform(
            family,
            names,
            names,
            True,
            (0.0, 0.0),
            (specs[0].upper, specs[1].upper),
            stress_scale=stress_scale,
        )
    if family == "yeoh":
        up = max(s.upper for s in specs)
        return LawTransform(
            family,
            names,
            ("log c10", "c20 + sqrt(3 c10 c30)", "sqrt(c30)"),
            False,
            (floor, 0.0, 0.0),
            (math.log(specs[0].upper), 2.0 * up, math.sqrt(specs[2].upper)),
            stress_scale=stress_scale,
        )
    return LawTransform(
        family,
        names,
        names,
        True,
        tuple(s.lower for s in specs),
        tuple(s.upper for s in specs),
        stress_scale=stress_scale,
    )
