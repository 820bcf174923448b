"""Evaluate a posterior's draws without the fit's Problem: layout, curves, limit points.

A :class:`~ogdenfit.sampling.posterior.Posterior` stores only data (it must load from a file), so it
carries a :class:`Layout` -- the law family, which parameters are free, the fixed values,
the law slots, the chambers' geometry, asymmetry factors and scale -- enough to rebuild, for
any draw, the laws and chambers the Problem would build.

* :func:`curves` evaluates the model (pressure ``s (1 + c) (d0/r0) T(lam)`` of a chamber, or
  the nominal stress of a mode) for all draws at once through the law's batched evaluation
  (:meth:`~ogdenfit.laws.base.HyperelasticLaw.batch_tension`, ``batch_nominal_stress``);
* :func:`derived` gives the shear modulus and ``lam_A, T_A, lam_B, T_B`` of every draw, by
  the limit-point search that :meth:`ogdenfit.Chamber.limit_points` uses
  (:func:`~ogdenfit.laws.extrema.tension_extrema`, all draws in one pass).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ogdenfit.laws.base import HyperelasticLaw
from ogdenfit.laws.extrema import tension_extrema
from ogdenfit.laws.kinematics import SHARE
from ogdenfit.laws.registry import from_dict as law_from_dict

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Layout:
    """How free parameter vectors map to laws, asymmetry factors and the scale.

    Attributes
    ----------
    law : mapping
        ``law.to_dict()`` of the template law (family and size; values unused).
    slots : tuple of str
        Law slots: ``("*",)`` for one shared law, else chamber ids.
    full_names, full_values : tuple
        Every parameter of the fit (free and fixed) and the fixed values (free entries: the
        least-squares optimum, unused).
    free : tuple of bool
    inflation_chambers : tuple of str
    asymmetry_chambers : tuple of str
    reference : str or None
    fit_scale : bool
    geometry : mapping
        ``{chamber: (r0, d0)}``, m.
    """

    law: Mapping[str, Any]
    slots: tuple[str, ...]
    full_names: tuple[str, ...]
    full_values: tuple[float, ...]
    free: tuple[bool, ...]
    inflation_chambers: tuple[str, ...]
    asymmetry_chambers: tuple[str, ...]
    reference: str | None
    fit_scale: bool
    geometry: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def template(self) -> HyperelasticLaw:
        return law_from_dict(dict(self.law))

    @property
    def p_law(self) -> int:
        return len(self.template().param_names)

    @property
    def free_names(self) -> tuple[str, ...]:
        return tuple(n for n, f in zip(self.full_names, self.free, strict=True) if f)

    def full(self, theta: Array) -> Array:
        """Full parameter matrix (m, F) of free parameters ``theta`` (m, p)."""
        t = np.atleast_2d(np.asarray(theta, dtype=float))
        out = np.tile(np.asarray(self.full_values, dtype=float), (t.shape[0], 1))
        out[:, np.asarray(self.free, dtype=bool)] = t
        return out

    def law_params(self, full: Array, slot: int) -> Array:
        p = self.p_law
        return full[:, slot * p : (slot + 1) * p]

    def asymmetry(self, full: Array, chamber: str) -> Array:
        """``c`` of a chamber for every row (0 for the reference or when not fitted)."""
        name = f"c[{chamber}]"
        if name in self.full_names:
            return full[:, self.full_names.index(name)]
        return np.zeros(full.shape[0])

    def scale(self, full: Array) -> Array:
        if self.fit_scale:
            return full[:, self.full_names.index("scale")]
        return np.ones(full.shape[0])

    def slot_of(self, chamber: str | None) -> int:
        if len(self.slots) == 1:
            return 0
        if chamber is None or str(chamber) not in self.slots:
            raise ValueError(
                f"one law per chamber: name the chamber (one of {', '.join(self.slots)})"
            )
        return self.slots.index(str(chamber))

    def to_dict(self) -> dict[str, Any]:
        return {
            "law": dict(self.law),
            "slots": list(self.slots),
            "full_names": list(self.full_names),
            "full_values": [float(v) for v in self.full_values],
            "free": [bool(f) for f in self.free],
            "inflation_chambers": list(self.inflation_chambers),
            "asymmetry_chambers": list(self.asymmetry_chambers),
            "reference": self.reference,
            "fit_scale": bool(self.fit_scale),
            "geometry": {k: [float(v[0]), float(v[1])] for k, v in self.geometry.items()},
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Layout:
        return cls(
            law=dict(d["law"]),
            slots=tuple(d["slots"]),
            full_names=tuple(d["full_names"]),
            full_values=tuple(float(v) for v in d["full_values"]),
            free=tuple(bool(f) for f in d["free"]),
            inflation_chambers=tuple(d["inflation_chambers"]),
            asymmetry_chambers=tuple(d["asymmetry_chambers"]),
            reference=d.get("reference"),
            fit_scale=bool(d["fit_scale"]),
            geometry={k: (float(v[0]), float(v[1])) for k, v in d.get("geometry", {}).items()},
        )


def build_layout(problem: Any) -> Layout:
    """The :class:`Layout` of a :class:`~ogdenfit.fitting.problem.Problem`."""
    fixed = dict(problem.fixed)
    full_values = problem.fixed_vector()
    geometry = {
        c: (float(problem.observations.geometry[c][0]), float(problem.observations.geometry[c][1]))
        for c in problem.inflation_chambers
    }
    return Layout(
        law=problem.template.to_dict(),
        slots=tuple(problem.slots),
        full_names=tuple(problem.full_names),
        full_values=tuple(float(v) for v in full_values),
        free=tuple(n not in fixed for n in problem.full_names),
        inflation_chambers=tuple(problem.inflation_chambers),
        asymmetry_chambers=tuple(problem.asymmetry_chambers),
        reference=problem.reference,
        fit_scale=bool(problem.fit_scale),
        geometry=geometry,
    )


# =========================================================================== curves
def curves(layout: Layout, theta: Array, lam: Array, *, kind: str, chamber: str | None) -> Array:
    """Model values (Pa) for every row of ``theta`` (m, p) at stretches ``lam`` (n,): (m, n).

    ``kind="inflation"``: pressure of ``chamber`` (``s (1 + c) (d0/r0) T``); otherwise the
    nominal stress of that mode (of the chamber's law slot when there is one law per chamber).
    """
    lam = np.asarray(lam, dtype=float)
    full = layout.full(theta)
    template = layout.template()
    if kind == "inflation":
        if chamber is None:
            if not layout.inflation_chambers:
                raise ValueError("these data have no inflation chamber: choose a mode")
            chamber = layout.reference or layout.inflation_chambers[0]
        chamber = str(chamber)
        if chamber not in layout.geometry:
            raise ValueError(
                f"no inflation chamber {chamber!r}; chambers: "
                f"{', '.join(layout.inflation_chambers) or '(none)'}"
            )
        r0, d0 = layout.geometry[chamber]
        slot = layout.slot_of(chamber)
        terms = template.path_terms(lam, "equibiaxial")
        mult = layout.scale(full) * (1.0 + layout.asymmetry(full, chamber)) * d0 / r0
        with np.errstate(over="ignore", invalid="ignore"):
            t = template.batch_tension(terms, layout.law_params(full, slot), (0,))[0]
            return t * mult[:, None]
    if kind not in SHARE:
        raise ValueError(f"kind must be 'inflation' or one of {tuple(SHARE)}; got {kind!r}")
    slot = layout.slot_of(chamber)
    terms = template.path_terms(lam, kind)
    with np.errstate(over="ignore", invalid="ignore"):
        return template.batch_nominal_stress(terms, layout.law_params(full, slot))


def derived(layout: Layout, theta: Array) -> dict[str, Array]:
    """Derived quantities of every draw ``theta`` (m, p).

    Returns ``{name: (m,)}``: ``shear_modulus`` (Pa; per law slot), and per inflation chamber
    ``lam_A``, ``p_A`` (Pa), ``lam_B``, ``p_B`` (Pa) of its pressure curve (names carry
    ``[chamber]`` when there are several); without inflation data the limit points of the
    tension, ``lam_A``, ``T_A``, ``lam_B``, ``T_B`` (``T`` in Pa: ``p = (d0/r0) T`` for any
    chamber of this material).
    """
    full = layout.full(theta)
    template = layout.template()
    out: dict[str, Array] = {}
    multi_slot = len(layout.slots) > 1
    several = len(layout.inflation_chambers) > 1
    for s_i, slot in enumerate(layout.slots):
        params = layout.law_params(full, s_i)
        sfx = f"[{slot}]" if multi_slot else ""
        out[f"shear_modulus{sfx}"] = template.batch_shear_modulus(params)
        lp = tension_extrema(template, params).first_window()
        chambers = [c for c in layout.inflation_chambers if slot == "*" or c == slot]
        if not chambers:
            out[f"lam_A{sfx}"] = lp[:, 0]
            out[f"T_A{sfx}"] = lp[:, 1]
            out[f"lam_B{sfx}"] = lp[:, 2]
            out[f"T_B{sfx}"] = lp[:, 3]
            continue
        for c in chambers:
            r0, d0 = layout.geometry[c]
            mult = layout.scale(full) * (1.0 + layout.asymmetry(full, c)) * d0 / r0
            csfx = f"[{c}]" if several else ""
            out[f"lam_A{csfx}"] = lp[:, 0]
            out[f"p_A{csfx}"] = lp[:, 1] * mult
            out[f"lam_B{csfx}"] = lp[:, 2]
            out[f"p_B{csfx}"] = lp[:, 3] * mult
    return out


DERIVED_UNITS = {
    "shear_modulus": "Pa",
    "lam_A": "1",
    "lam_B": "1",
    "p_A": "Pa",
    "p_B": "Pa",
    "T_A": "Pa",
    "T_B": "Pa",
}
