"""Which chain parameters a trajectory fit frees, and how a parameter vector becomes a Chain.

A trajectory fit works in internal coordinates ``theta`` in which every parameter is
unbounded and of order one:

=================  ============================  =====================  ==================
name               natural value                 internal coordinate    applied to
=================  ============================  =====================  ==================
``c<i>``           asymmetry factor of chamber i ``log(1 + c_i)``       ``Chamber.c``
``viscosity``      fluid viscosity, Pa s          ``log(eta)``           ``Fluid.viscosity``
``resistance_<i>`` factor on tube i's resistance ``log(f_i)``           ``Tube.length`` x f
``radius_<i>``     inner radius of tube i, m      ``log(a_i)``           ``Tube.radius``
``offset``         clock offset, s               ``offset / dt``        frame times
law parameter      e.g. ``mu_1`` (SI)             ``value / |value0|``   every chamber's law
``pump_volume``    pumped volume after the pump  ``volume / half``      switch times
                   switches minus the frame
                   interpolation's, m^3
=================  ============================  =====================  ==================

(``dt`` is the recording's median frame interval; ``half`` is half the volume range that
the switches' frame gaps allow, :func:`switch_volume_range`. ``pump_volume`` is added by
the fit, not named in ``free``: see :mod:`ogdenfit.analysis.trajectory_pump`.) A resistance
factor is carried by the tube's length (``R = 8 eta l / (pi a**4)`` is proportional to
``l``), so the fitted chain holds it. The log coordinates make the physical degeneracy of a
volume-driven chain linear: multiplying every ``(1 + c_i)`` and the viscosity by ``k``
moves ``theta`` along the direction ``(1, ..., 1, 1)`` by ``log k``
(:meth:`ParameterMap.scale_direction`).

:func:`parse_free` turns the user's ``free`` names (``"c"``, ``"c2"``, ``"viscosity"``,
``"resistance"``, ``"radius_1"``, ``"offset"``, ``"law"``, ``"mu_1"``...) into a
:class:`ParameterMap`; unknown names raise with the closest valid ones.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.simulation.chain import Chain

Array = NDArray[np.float64]

__all__ = ["FreeParameter", "ParameterMap", "parse_free", "GROUP_NAMES"]

#: names that free a group of parameters
GROUP_NAMES = ("c", "viscosity", "resistance", "radius", "offset", "law")

_KINDS = ("c", "viscosity", "resistance", "radius", "offset", "law", "switch")


@dataclass(frozen=True)
class FreeParameter:
    """One free parameter of a trajectory fit.

    Attributes
    ----------
    name : str
        Public name (``"c2"``, ``"viscosity"``, ``"resistance_1"``, ``"radius_1"``,
        ``"offset"``, or a law parameter's name such as ``"mu_1"``).
    kind : str
        One of ``"c"``, ``"viscosity"``, ``"resistance"``, ``"radius"``, ``"offset"``,
        ``"law"``.
    index : int
        0-based chamber (``c``), tube (``resistance``, ``radius``) or law-vector index.
    transform : {"log1p", "log", "linear", "logit"}
        Internal coordinate: ``log(1 + x)``, ``log(x)``, ``x / scale`` or
        ``logit((x - low) / scale)`` (a value inside ``[low, low + scale]``; no parameter
        of :func:`parse_free` uses it now, the pump volume is linear).
    scale : float
        Scale of a linear coordinate (natural units per internal unit), the gap of a switch;
        1 otherwise.
    unit : str
        Unit of the natural value.
    """

    name: str
    kind: str
    index: int
    transform: str
    scale: float
    unit: str
    low: float = 0.0

    def to_internal(self, x: float) -> float:
        """Natural value -> internal coordinate."""
        if self.transform == "log1p":
            if x <= -1:
                raise ValueError(f"{self.name} must be > -1; got {x!r}")
            return math.log1p(x)
        if self.transform == "log":
            if x <= 0:
                raise ValueError(f"{self.name} must be > 0 ({self.unit}); got {x!r}")
            return math.log(x)
        if self.transform == "logit":
            f = (x - self.low) / self.scale
            if not 0 < f < 1:
                raise ValueError(
                    f"{self.name} must lie inside its frame gap ({self.low:.6g}, "
                    f"{self.low + self.scale:.6g}) s; got {x!r}"
                )
            return math.log(f / (1 - f))
        return x / self.scale

    def to_natural(self, u: float) -> float:
        """Internal coordinate -> natural value."""
        if self.transform == "log1p":
            return math.expm1(u)
        if self.transform == "log":
            return math.exp(u)
        if self.transform == "logit":
            return self.low + self.scale * _expit(u)
        return u * self.scale

    def derivative(self, u: float) -> float:
        """d(natural)/d(internal) at ``u``."""
        if self.transform == "log1p":
            return math.exp(u)
        if self.transform == "log":
            return math.exp(u)
        if self.transform == "logit":
            f = _expit(u)
            return self.scale * f * (1 - f)
        return self.scale


def _expit(u: float) -> float:
    return 1.0 / (1.0 + math.exp(-u)) if u >= 0 else math.exp(u) / (1.0 + math.exp(u))


@dataclass(frozen=True, eq=False)
class ParameterMap:
    """The free parameters of a trajectory fit and the chain they act on.

    Attributes
    ----------
    chain : Chain
        The chain the fit starts from; parameters that are not free keep its values.
    params : tuple of FreeParameter
        The free parameters, in vector order.
    reference : int or None
        1-based chamber whose ``c`` is held at the chain's value (None: every ``c`` may be
        free).
    """

    chain: Chain
    params: tuple[FreeParameter, ...]
    reference: int | None
    switches: tuple[Any, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Public names in vector order."""
        return tuple(p.name for p in self.params)

    @property
    def size(self) -> int:
        return len(self.params)

    def has(self, kind: str) -> bool:
        """True when a parameter of ``kind`` is free."""
        return any(p.kind == kind for p in self.params)

    def of_kind(self, kind: str) -> tuple[FreeParameter, ...]:
        return tuple(p for p in self.params if p.kind == kind)

    # ------------------------------------------------------------------ values
    def chain_values(self, chain: Chain | None = None, offset: float = 0.0) -> Array:
        """Natural values of the free parameters in ``chain`` (default: the base chain)."""
        ch = self.chain if chain is None else chain
        out = []
        base_len = [t.length for t in self.chain.tubes]
        law_vec = ch.chambers[0].law.to_vector()
        for p in self.params:
            if p.kind == "c":
                out.append(ch.chambers[p.index].c)
            elif p.kind == "viscosity":
                out.append(ch.fluid.viscosity)
            elif p.kind == "resistance":
                out.append(ch.tubes[p.index].length / base_len[p.index])
            elif p.kind == "radius":
                out.append(ch.tubes[p.index].radius)
            elif p.kind == "offset":
                out.append(offset)
            elif p.kind == "switch":
                out.append(0.0)
            else:
                out.append(float(law_vec[p.index]))
        return np.array(out, dtype=float)

    def internal(self, values: ArrayLike) -> Array:
        """Natural values -> internal coordinates."""
        v = np.asarray(values, dtype=float)
        return np.array([p.to_internal(float(x)) for p, x in zip(self.params, v, strict=True)])

    def natural(self, theta: ArrayLike) -> Array:
        """Internal coordinates -> natural values."""
        u = np.asarray(theta, dtype=float)
        return np.array([p.to_natural(float(x)) for p, x in zip(self.params, u, strict=True)])

    def jacobian(self, theta: ArrayLike) -> Array:
        """Diagonal of d(natural)/d(internal) at ``theta``."""
        u = np.asarray(theta, dtype=float)
        return np.array([p.derivative(float(x)) for p, x in zip(self.params, u, strict=True)])

    def values_dict(self, values: ArrayLike) -> dict[str, float]:
        return dict(zip(self.names, np.asarray(values, dtype=float).tolist(), strict=True))

    def as_values(self, given: Mapping[str, float], default: ArrayLike) -> Array:
        """``default`` with the entries named in ``given`` replaced (names checked)."""
        out = np.array(default, dtype=float)
        for key, val in given.items():
            if key not in self.names:
                raise ValueError(
                    f"start names {key!r}, which is not a free parameter; free: "
                    f"{list(self.names)}{_close(key, self.names)}"
                )
            try:
                out[self.names.index(key)] = float(val)
            except (TypeError, ValueError):
                raise ValueError(f"start[{key!r}] must be a number; got {val!r}") from None
        return out

    # ------------------------------------------------------------------ chain
    def build(self, theta: ArrayLike) -> tuple[Chain, float, Array | None]:
        """The chain at internal coordinates ``theta``, the clock offset (s) and the pump's
        switch times (s from the first frame; None when none is free)."""
        vals = self.natural(theta)
        base = self.chain
        chambers = list(base.chambers)
        tubes = list(base.tubes)
        fluid = base.fluid
        offset = 0.0
        law_vec = None
        sw = None
        for p, x in zip(self.params, vals.tolist(), strict=True):
            if p.kind == "c":
                chambers[p.index] = replace(chambers[p.index], c=x)
            elif p.kind == "viscosity":
                fluid = replace(fluid, viscosity=x)
            elif p.kind == "resistance":
                t0 = base.tubes[p.index]
                tubes[p.index] = replace(tubes[p.index], length=t0.length * x)
            elif p.kind == "radius":
                tubes[p.index] = replace(tubes[p.index], radius=x)
            elif p.kind == "offset":
                offset = x
            elif p.kind == "switch":
                sw = self.switch_times(x)
            else:
                if law_vec is None:
                    law_vec = base.chambers[0].law.to_vector().astype(float)
                law_vec[p.index] = x
        if law_vec is not None:
            law = base.chambers[0].law.from_vector(law_vec)
            chambers = [replace(ch, law=law) for ch in chambers]
        return Chain(chambers, tubes=tubes, fluid=fluid), offset, sw

    def switch_times(self, volume: float) -> Array:
        """Pump switch times (s from the first frame) for a pumped-volume shift (m^3).

        Every switch sits at the same fraction ``f`` of its frame gap, ``f`` chosen so that
        the volume pumped by the end of the last gap exceeds the frame interpolation's
        (switches at mid-gap) by ``volume``: ``volume = (f - 1/2) sum_j dq_j gap_j`` with
        ``dq_j`` the inflow before minus after switch ``j``. ``f`` outside ``[0, 1]``
        (a volume the gaps cannot explain) moves the switches beyond their gaps, into the
        constant runs around them (up to half a run), so the residual keeps its slope;
        the fit flags such a result.
        """
        total = switch_volume_range(self.switches)
        f = 0.5 + volume / total
        return np.array([s.low + f * (s.high - s.low) for s in self.switches], dtype=float)

    def scale_direction(self) -> Array | None:
        """Internal direction of the (1 + c_i, viscosity) scale degeneracy, or None.

        Multiplying every ``(1 + c_i)`` and every tube resistance by ``k`` leaves every stretch
        of a volume-driven chain unchanged. The direction exists when every chamber's ``c`` is
        free and the resistances can follow (viscosity free, or every tube's resistance or
        radius free); in internal coordinates it is ``+1`` on each ``log(1 + c_i)`` and on
        ``log eta`` (or each ``log f_i``), ``-1/4`` on each ``log a_i``.
        """
        n = self.chain.n
        cs = {p.index for p in self.of_kind("c")}
        if len(cs) != n or n < 2:
            return None
        res = {p.index for p in self.of_kind("resistance")}
        rad = {p.index for p in self.of_kind("radius")}
        tubes_follow = len(res | rad) == n - 1
        if not (self.has("viscosity") or tubes_follow):
            return None
        d = np.zeros(self.size)
        for j, p in enumerate(self.params):
            if p.kind == "c":
                d[j] = 1.0
            elif p.kind == "viscosity":
                d[j] = 1.0
        if not self.has("viscosity"):
            for j, p in enumerate(self.params):
                if p.kind == "resistance":
                    d[j] = 1.0
                elif p.kind == "radius":
                    d[j] = -0.25
        return d / np.linalg.norm(d)


# ---------------------------------------------------------------------------- parsing
def _close(name: str, valid: Iterable[str]) -> str:
    hits = difflib.get_close_matches(name, list(valid), n=3, cutoff=0.5)
    return f" (did you mean {', '.join(repr(h) for h in hits)}?)" if hits else ""


def _valid_names(chain: Chain, law_names: Sequence[str]) -> list[str]:
    names = list(GROUP_NAMES)
    names += [f"c{i}" for i in range(1, chain.n + 1)]
    names += [f"resistance_{i}" for i in range(1, chain.n)]
    names += [f"radius_{i}" for i in range(1, chain.n)]
    names += list(law_names)
    return names


def parse_free(
    chain: Chain,
    free: str | Iterable[str],
    *,
    reference: int | None,
    frame_interval: float,
    switches: Sequence[Any] = (),
) -> ParameterMap:
    """Resolve the ``free`` names of :func:`~ogdenfit.analysis.trajectory_fit.fit_trajectory`.

    Parameters
    ----------
    chain : Chain
        The chain whose parameters are freed.
    free : str or iterable of str
        ``"c"`` (every chamber's c except the reference's), ``"c<i>"`` (chamber i),
        ``"viscosity"``, ``"resistance"`` / ``"resistance_<i>"`` (factor on tube i's
        resistance), ``"radius"`` / ``"radius_<i>"`` (tube i's radius, m), ``"offset"``
        (clock offset, s), ``"law"`` (every parameter of the chambers' common law) or one
        law parameter by name.
    reference : int or None
        1-based chamber whose ``c`` stays at the chain's value; None frees every ``c``.
    frame_interval : float
        Median frame interval of the recording, s (the offset's internal scale).
    switches : sequence of PumpSwitch
        Pump switches inside frame gaps (:func:`~ogdenfit.analysis.trajectory_pump.pump_switches`):
        with any, one nuisance parameter ``pump_volume`` (m^3) places them all
        (:meth:`ParameterMap.switch_times`).

    Raises
    ------
    ValueError
        Unknown names (with the closest valid ones), nothing free, a reference outside the
        chain, a freed reference chamber, viscosity together with every tube's resistance,
        law parameters of chambers that do not share one law.
    """
    n = chain.n
    if reference is not None:
        if isinstance(reference, bool) or int(reference) != reference or not 1 <= reference <= n:
            raise ValueError(
                f"reference must be a chamber number 1..{n} (1-based) or None; got {reference!r}"
            )
        reference = int(reference)
    items = [free] if isinstance(free, str) else list(free)
    law0 = chain.chambers[0].law
    law_names = tuple(law0.param_names)
    valid = _valid_names(chain, law_names)
    selected: dict[tuple[str, int], FreeParameter] = {}

    def add(kind: str, index: int, name: str) -> None:
        if kind == "c":
            p = FreeParameter(name, "c", index, "log1p", 1.0, "")
        elif kind == "viscosity":
            p = FreeParameter(name, "viscosity", 0, "log", 1.0, "Pa s")
        elif kind == "resistance":
            p = FreeParameter(name, "resistance", index, "log", 1.0, "")
        elif kind == "radius":
            p = FreeParameter(name, "radius", index, "log", 1.0, "m")
        elif kind == "offset":
            p = FreeParameter(name, "offset", 0, "linear", float(frame_interval), "s")
        else:
            v0 = float(law0.to_vector()[index])
            spec = law0.param_specs[index]
            p = FreeParameter(
                name, "law", index, "linear", abs(v0) if v0 != 0 else 1.0, spec_unit(spec)
            )
        selected.setdefault((kind, index), p)

    for item in items:
        if not isinstance(item, str):
            raise ValueError(f"free must hold parameter names (str); got {item!r}")
        name = item.strip()
        if name == "c":
            for i in range(n):
                if reference is None or i != reference - 1:
                    add("c", i, f"c{i + 1}")
            continue
        if name in ("viscosity", "offset"):
            add(name, 0, name)
            continue
        if name in ("resistance", "radius"):
            for i in range(n - 1):
                add(name, i, f"{name}_{i + 1}")
            continue
        if name == "law":
            for k, ln in enumerate(law_names):
                add("law", k, ln)
            continue
        m = re.fullmatch(r"c_?(\d+)", name)
        if m:
            i = int(m.group(1))
            if not 1 <= i <= n:
                raise ValueError(f"free names {name!r}, but the chain has chambers 1..{n}")
            if reference == i:
                raise ValueError(
                    f"free names {name!r}, the reference chamber's asymmetry (held at its "
                    f"chain value c = {chain.chambers[i - 1].c:g}); pass reference=None or "
                    "another reference chamber to free it"
                )
            add("c", i - 1, f"c{i}")
            continue
        m = re.fullmatch(r"(resistance|radius)_?(\d+)", name)
        if m:
            i = int(m.group(2))
            if not 1 <= i <= n - 1:
                raise ValueError(f"free names {name!r}, but the chain has tubes 1..{n - 1}")
            add(m.group(1), i - 1, f"{m.group(1)}_{i}")
            continue
        if name in law_names:
            add("law", law_names.index(name), name)
            continue
        raise ValueError(
            f"free names {item!r}, which is not a trajectory-fit parameter{_close(name, valid)}; "
            f"valid: {', '.join(GROUP_NAMES)}, c1..c{n}, resistance_i/radius_i (tubes "
            f"1..{n - 1}), law parameters {', '.join(law_names)}"
        )
    if not selected:
        raise ValueError(
            f"free must name at least one parameter; got {free!r}"
            + (" ('c' with one chamber and its reference frees nothing)" if n == 1 else "")
        )
    kinds = {k for k, _ in selected}
    if "law" in kinds:
        for i, ch in enumerate(chain.chambers[1:], start=2):
            if ch.law != law0:
                raise ValueError(
                    f"freeing law parameters needs one law shared by every chamber; chamber {i} "
                    f"has {ch.law!r}, chamber 1 {law0!r}"
                )
    tubes = {i for k, i in selected if k in ("resistance", "radius")}
    if "viscosity" in kinds and n > 1 and len(tubes) == n - 1:
        raise ValueError(
            "viscosity and every tube's resistance (or radius) cannot be told apart: the "
            "stretches depend on their product only; free one of them"
        )
    if any(k == "resistance" for k, _ in selected) and any(k == "radius" for k, _ in selected):
        both = {i for k, i in selected if k == "resistance"} & {
            i for k, i in selected if k == "radius"
        }
        if both:
            i = min(both) + 1
            raise ValueError(
                f"tube {i}'s resistance and radius cannot both be free (R is a function of "
                "the radius): free one"
            )
    switches = tuple(switches)
    if switches:
        total = switch_volume_range(switches)
        if total != 0:
            selected[("switch", 0)] = FreeParameter(
                "pump_volume", "switch", 0, "linear", 0.5 * abs(total), "m^3"
            )
        else:
            switches = ()
    order = {k: j for j, k in enumerate(_KINDS)}
    params = tuple(
        p for (_, _), p in sorted(selected.items(), key=lambda kv: (order[kv[0][0]], kv[0][1]))
    )
    return ParameterMap(chain, params, reference, switches)


def switch_volume_range(switches: Sequence[Any]) -> float:
    """``sum_j (q_before_j - q_after_j) gap_j`` (m^3): the pumped volume's range over the
    switches' frame gaps (a switch at the gap's start pumps the after-rate over the gap)."""
    return float(sum((s.before - s.after) * (s.high - s.low) for s in switches))


def spec_unit(spec: Any) -> str:
    """Unit of a law parameter spec (empty when it has none)."""
    return str(getattr(spec, "unit", "") or "")
