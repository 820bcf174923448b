"""A thin spherical rubber chamber: pressure, volume and the limit points of p(lam).

The chamber's stress-free radius is ``r0`` and its wall ``d0``; at stretch
``lam = r/r0`` it holds ``p = (1 + c) (d0/r0) T(lam)`` with ``T = lam**-2 dpsi/dlam`` the
law's thin-sphere tension and ``c`` an asymmetry factor (``c = 0`` for the reference chamber,
Ben-Haim et al.). Its volume is ``V = 4/3 pi r0**3 lam**3``.
"""

from __future__ import annotations

import logging
import math
import numbers
import warnings
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.core.arguments import as_stretch, finite_scalar, positive_scalar, shown
from ogdenfit.core.length_slips import radius_slip, wall_slip
from ogdenfit.laws.base import HyperelasticLaw, as_law
from ogdenfit.laws.extrema import DEFAULT_SEARCH_STRETCH, tension_extrema

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

__all__ = ["DEFAULT_SEARCH_STRETCH", "Chamber", "Extremum", "LimitPoints"]

#: extrema of the tension ``T`` of the laws searched lately, keyed by ``(law, lam_max)``:
#: the search depends on nothing else (r0, d0 and c only scale ``p = K T``), so every chamber
#: of a law, in every chain a fit or a sweep builds, shares one search
_EXTREMA_CACHE: OrderedDict[Any, tuple[tuple[float, float, bool], ...]] = OrderedDict()
#: laws kept (least recently used dropped first)
EXTREMA_CACHE_SIZE = 1024


@dataclass(frozen=True)
class Extremum:
    """One extremum of p(lam): stretch, pressure (Pa) and ``kind`` ("max" or "min")."""

    lam: float
    p: float
    kind: Literal["max", "min"]


@dataclass(frozen=True)
class LimitPoints:
    """The bistable window of a chamber's inflation curve.

    Attributes
    ----------
    lam_a, p_a : float
        Stretch and pressure (Pa) of the first local maximum (point A).
    lam_b, p_b : float or None
        Stretch and pressure (Pa) of the following local minimum (point B); ``None`` when
        the curve falls for ever after A (neo-Hookean), i.e. there is no second stable branch.
    extrema : tuple of Extremum
        Every extremum found in the search range, in order of stretch (laws may have more
        than two).
    """

    lam_a: float
    p_a: float
    lam_b: float | None
    p_b: float | None
    extrema: tuple[Extremum, ...] = ()

    @property
    def is_bistable(self) -> bool:
        """True when both a maximum and a following minimum exist."""
        return self.lam_b is not None

    def __repr__(self) -> str:
        b = (
            f"lam_b={self.lam_b:.10g}, p_b={self.p_b:.10g}"
            if self.lam_b is not None
            else "lam_b=None, p_b=None"
        )
        more = f", {len(self.extrema)} extrema" if len(self.extrema) > 2 else ""
        return f"LimitPoints(lam_a={self.lam_a:.10g}, p_a={self.p_a:.10g}, {b}{more})"


@dataclass(frozen=True)
class Chamber:
    """Thin spherical chamber made of a hyperelastic law.

    Parameters
    ----------
    law : HyperelasticLaw or FittedModel
        The wall's law; a fitted model stands for its law (:func:`ogdenfit.laws.as_law`),
        which is what the chamber keeps.
    r0 : float, str or pint.Quantity
        Stress-free radius: m, or a quantity such as ``"10 mm"`` (kept in m).
    d0 : float, str or pint.Quantity
        Stress-free wall thickness: m, or a quantity such as ``"0.3 mm"`` (kept in m).
        ``d0/r0`` must be a thin wall (below 0.5, above 1e-5): outside that, most likely a
        unit was forgotten, and the error says which one fits. A bare ``r0`` above 1 m
        warns for the same reason. ``r0 = d0 = 1`` is the unit chamber, whose pressure is
        the law's tension ``T(lam)``.
    c : float, default 0.0
        Asymmetry factor: ``p = (1 + c) (d0/r0) T(lam)``; must exceed -1.
    calibrated_stretch : (float, float) or None, optional
        Stretch range ``(min, max)`` over which the law was calibrated: by default that of a
        fitted model passed as ``law`` (:attr:`ogdenfit.FittedModel.calibrated_stretch`),
        None for a plain law. A simulation warns when the chamber goes beyond it
        (:attr:`ogdenfit.Trajectory.calibration_warnings`). It describes the law's data, not
        the chamber's physics: it takes no part in equality (two chambers of the same law,
        r0, d0 and c are identical) and copies made with :func:`dataclasses.replace` or
        :meth:`with_law` keep it.
    """

    law: HyperelasticLaw
    r0: float
    d0: float
    c: float = 0.0
    calibrated_stretch: tuple[float, float] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        r0, d0 = self.r0, self.d0
        bare = all(type(v) is float or isinstance(v, numbers.Real) for v in (r0, d0))  # no units
        # a finite positive float is positive_scalar's own result (a fit builds many chambers)
        if not (type(r0) is float and 0.0 < r0 < math.inf):
            object.__setattr__(self, "r0", positive_scalar(r0, "r0", "m"))
        if not (type(d0) is float and 0.0 < d0 < math.inf):
            object.__setattr__(self, "d0", positive_scalar(d0, "d0", "m"))
        unit = self.r0 == 1.0 and self.d0 == 1.0  # the unit chamber: its pressure is T(lam)
        wall = None if unit else wall_slip(self.r0, self.d0, suggest=bare)
        if wall is not None:  # a wall the thin-sphere pressure cannot describe
            raise ValueError(f"Chamber: {wall}")
        size = radius_slip(self.r0) if bare else None
        if size is not None:  # possible (a giant balloon), but most likely r0=10 meant as mm
            warnings.warn(f"Chamber: {size}", UserWarning, stacklevel=3)
        c = self.c
        if not (type(c) is float and math.isfinite(c)):
            c = finite_scalar(c, "c")
        if c <= -1.0:
            raise ValueError(
                f"c must be > -1 (the pressure factor 1 + c must be positive); got {c!r}"
            )
        object.__setattr__(self, "c", c)
        cal = self.calibrated_stretch
        if cal is None and not isinstance(self.law, HyperelasticLaw):
            cal = getattr(self.law, "calibrated_stretch", None)  # a FittedModel's range
        if cal is not None:
            try:
                if isinstance(cal, (str, bytes)):
                    raise TypeError
                lo, hi = (float(x) for x in cal)
            except (TypeError, ValueError):
                raise ValueError(
                    f"calibrated_stretch must be a pair (min, max) of stretches; got {cal!r}"
                ) from None
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
                raise ValueError(
                    f"calibrated_stretch must hold finite stretches 0 < min <= max; got {cal!r}"
                )
            cal = (lo, hi)
        object.__setattr__(self, "calibrated_stretch", cal)
        try:
            object.__setattr__(self, "law", as_law(self.law))
        except TypeError as exc:
            raise ValueError(str(exc)) from None

    # ------------------------------------------------------------------ scales
    @property
    def scale(self) -> float:
        """Pressure per unit tension, ``(1 + c) d0 / r0`` (dimensionless)."""
        return (1.0 + self.c) * self.d0 / self.r0

    @property
    def volume0(self) -> float:
        """Stress-free volume ``4/3 pi r0**3``, m^3."""
        return 4.0 / 3.0 * math.pi * self.r0**3

    def with_law(self, law: Any) -> Chamber:
        """The same geometry with another law."""
        return replace(self, law=law)

    # ------------------------------------------------------------------ p(lam)
    def pressure(self, lam: ArrayLike) -> Array:
        """Pressure at stretch ``lam``, Pa."""
        return self.scale * self.law.tension(lam, 0)

    def dpressure(self, lam: ArrayLike) -> Array:
        """dp/dlam, Pa per unit stretch."""
        return self.scale * self.law.tension(lam, 1)

    def d2pressure(self, lam: ArrayLike) -> Array:
        """d2p/dlam2, Pa per unit stretch squared."""
        return self.scale * self.law.tension(lam, 2)

    def pressure_gradient(self, lam: ArrayLike) -> Array:
        """dp/d(law parameters), shape (n_params, n), in the law's vector order."""
        return self.scale * self.law.tension_gradient(lam)

    # ------------------------------------------------------------------ volume
    def volume(self, lam: ArrayLike) -> Array:
        """Volume ``4/3 pi (r0 lam)**3``, m^3 (``lam`` finite and > 0)."""
        return self.volume0 * as_stretch(lam) ** 3

    def stretch_from_volume(self, volume: ArrayLike) -> Array:
        """Stretch of the chamber holding ``volume`` (m^3, > 0)."""
        v = np.asarray(volume, dtype=float)
        if np.any(~np.isfinite(v) | (v <= 0)):
            bad = v[~np.isfinite(v) | (v <= 0)].ravel()[0]
            raise ValueError(f"volume must be finite and > 0 (m^3); got {shown(bad)}")
        return np.cbrt(v / self.volume0)

    def dpressure_dvolume(self, lam: ArrayLike) -> Array:
        """dF/dV at stretch ``lam``: ``dp/dlam / (4 pi r0**3 lam**2)``, Pa/m^3."""
        lam_arr = as_stretch(lam)
        return self.dpressure(lam_arr) / (4.0 * math.pi * self.r0**3 * lam_arr**2)

    # ------------------------------------------------------------------ limit points
    def limit_points(self, lam_max: float | None = None) -> LimitPoints | None:
        """Extrema of p(lam) for ``1 <= lam <= lam_max``, by bracketed root finding.

        The extrema of the law's tension (:func:`ogdenfit.laws.extrema.tension_extrema`, the
        search shared with a batch of posterior draws): dp/dlam is sampled on a fine
        logarithmic grid only to bracket its sign changes; a window narrower than the grid
        (near the threshold of bistability) is found by locating the extremum of dp/dlam
        between grid points where ``|dp/dlam|`` dips, and checking its sign there; each root
        is then refined by a safeguarded Newton iteration to about machine precision
        (relative ~1e-15 in lam).

        Parameters
        ----------
        lam_max : float, optional
            Upper end of the search (default 50, or just below lock-up for Gent).

        Returns
        -------
        LimitPoints or None
            None when p(lam) is monotone on the range.

        Notes
        -----
        The search depends only on the law and ``lam_max`` (the geometry and ``c`` scale the
        pressure), so its result is kept per ``(law, lam_max)`` for the last
        :data:`EXTREMA_CACHE_SIZE` laws: the chambers of one law in every chain a fit or a
        sweep builds share one search (a law that is not hashable is searched every time).
        """
        k = self.scale
        extrema = tuple(
            Extremum(lam, float(k * t), "max" if is_max else "min")
            for lam, t, is_max in _law_extrema(self.law, lam_max)
        )
        maxima = [e for e in extrema if e.kind == "max"]
        if not maxima:
            return None
        a = maxima[0]
        b = next((e for e in extrema if e.kind == "min" and e.lam > a.lam), None)
        return LimitPoints(
            lam_a=a.lam,
            p_a=a.p,
            lam_b=None if b is None else b.lam,
            p_b=None if b is None else b.p,
            extrema=extrema,
        )


def _law_extrema(
    law: Any, lam_max: float | None, search: Any = None
) -> tuple[tuple[float, float, bool], ...]:
    """``(lam, T, is_max)`` of every extremum of the law's tension (cached per law).

    ``search(law, lam_max)``, when given, is tried first on a miss (the simulator's compiled
    search of a built-in law, which returns the same extrema to ~1e-12, or None where it does
    not apply); the numpy search otherwise.
    """
    if not _cacheable(law):
        return _search(law, lam_max)
    key = (law, lam_max)
    try:
        hit = _EXTREMA_CACHE.get(key)
    except TypeError:  # an unhashable law-like object: no cache
        return _search(law, lam_max)
    if hit is not None:
        _EXTREMA_CACHE.move_to_end(key)
        return hit
    out = search(law, lam_max) if search is not None else None
    if out is None:
        out = _search(law, lam_max)
    _EXTREMA_CACHE[key] = out
    if len(_EXTREMA_CACHE) > EXTREMA_CACHE_SIZE:
        _EXTREMA_CACHE.popitem(last=False)
    return out


def _first_window(law: Any) -> tuple[float, float, float | None] | None:
    """``(lam_a, T_a, lam_b)`` of the law's tension: its first maximum and the first minimum
    beyond it (None when there is none), exactly as :meth:`Chamber.limit_points` picks them
    from the same cached extrema; None when the tension is monotone. A chamber's ``p_a`` is
    ``float(chamber.scale * T_a)``, the value of its :class:`LimitPoints`."""
    ext = _law_extrema(law, None)
    for lam, t, is_max in ext:
        if is_max:
            lam_b = next((e[0] for e in ext if not e[2] and e[0] > lam), None)
            return lam, t, lam_b
    return None


def _cacheable(law: Any) -> bool:
    """Whether equal laws have equal tensions: a built-in law (or one wrapping only built-in
    laws). A registered law compares by name and values, and its name may be registered
    again with another energy, so its search is not kept."""
    while law is not None:
        if type(law).__module__ == "ogdenfit.laws.user_law":
            return False
        law = getattr(law, "base", None)
    return True


def _search(law: Any, lam_max: float | None) -> tuple[tuple[float, float, bool], ...]:
    found = tension_extrema(law, lam_max=lam_max)
    return tuple(
        (float(lam), float(t), bool(is_max))
        for lam, t, is_max in zip(
            found.lam.tolist(), found.tension.tolist(), found.is_max.tolist(), strict=True
        )
    )
