"""A chain of chambers joined by viscous tubes, and the fluid in it.

Physics (Ben-Haim, Salem, Or & Gat): ``N`` chambers in series, tube ``i`` joins chamber ``i``
and ``i + 1`` and carries the volume flow ``q_i = (p_i - p_(i+1)) / R_i`` with the Poiseuille
resistance ``R_i = 8 eta l_i / (pi a_i**4)`` (Pa s/m^3). The far end is closed
(``q_N = 0``); the only input is the pump's flow ``q_0(t)`` into chamber 1. The paper writes
the balance in mass flow, ``Q = rho q`` with ``R_mass = R / rho``; both are supported here
(:meth:`Tube.resistance`, :meth:`Tube.mass_resistance`, ``basis="mass"`` in
:class:`~ogdenfit.simulation.protocol.Protocol`).

Everything here is a small frozen object; nothing integrates (that is
:mod:`ogdenfit.simulation.driver`).
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.chamber import Chamber, LimitPoints
from ogdenfit.core.arguments import positive_scalar

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]
Basis = Literal["volume", "mass"]


# ---------------------------------------------------------------------------- fluid, tube


def _plain_positive(value: Any) -> bool:
    """A finite float > 0: what positive_scalar returns unchanged (the common case, cheap)."""
    return type(value) is float and 0.0 < value < math.inf


@dataclass(frozen=True)
class Fluid:
    """Incompressible Newtonian fluid.

    Parameters
    ----------
    viscosity : float, str or pint.Quantity
        Dynamic viscosity eta: Pa s, or a quantity such as ``"1.2 Pa*s"`` or ``"1200 cP"``
        (the paper's water-diluted glycerol: about 1.2 Pa s).
    density : float, str or pint.Quantity, default 1000.0
        Density rho: kg/m^3, or a quantity such as ``"1.26 g/cm^3"`` (the paper's glycerol
        mix: about 1260 kg/m^3). Only needed to convert mass flow (kg/s) to volume flow
        (m^3/s).
    """

    viscosity: float
    density: float = 1000.0

    def __post_init__(self) -> None:
        if not _plain_positive(self.viscosity):
            object.__setattr__(
                self, "viscosity", positive_scalar(self.viscosity, "viscosity", "Pa s")
            )
        if not _plain_positive(self.density):
            object.__setattr__(self, "density", positive_scalar(self.density, "density", "kg/m^3"))

    @classmethod
    def glycerol(cls) -> Fluid:
        """The paper's water-diluted glycerol: eta = 1.2 Pa s, rho = 1260 kg/m^3."""
        return cls(viscosity=1.2, density=1260.0)

    def to_dict(self) -> dict[str, float]:
        """Plain JSON-able data (SI)."""
        return {"viscosity": self.viscosity, "density": self.density}


@dataclass(frozen=True)
class Tube:
    """Thin circular tube with fully developed Poiseuille flow.

    Parameters
    ----------
    length : float, str or pint.Quantity
        Length l: m, or a quantity such as ``"40 cm"`` (the paper: 0.4 m).
    radius : float, str or pint.Quantity
        Inner radius a: m, or a quantity such as ``"1.5 mm"`` (the paper: 1.5e-3 m).
    """

    length: float
    radius: float

    def __post_init__(self) -> None:
        if not _plain_positive(self.length):
            object.__setattr__(self, "length", positive_scalar(self.length, "length", "m"))
        if not _plain_positive(self.radius):
            object.__setattr__(self, "radius", positive_scalar(self.radius, "radius", "m"))

    def resistance(self, fluid: Fluid) -> float:
        """Volume-flow resistance ``R = 8 eta l / (pi a**4)``, Pa s/m^3 (``q = dp / R``)."""
        return 8.0 * fluid.viscosity * self.length / (math.pi * self.radius**4)

    def mass_resistance(self, fluid: Fluid) -> float:
        """Mass-flow resistance ``R / rho`` (the paper's R_i), Pa s/kg (``Q = dp / R_mass``)."""
        return self.resistance(fluid) / fluid.density

    def to_dict(self) -> dict[str, float]:
        """Plain JSON-able data (SI)."""
        return {"length": self.length, "radius": self.radius}


# ---------------------------------------------------------------------------- chain
@dataclass(frozen=True, init=False)
class Chain:
    """``N`` chambers in series, joined by ``N - 1`` tubes, filled with one fluid.

    Parameters
    ----------
    chambers : sequence of Chamber
        Chamber 1 (next to the pump) first. Each has its own law (or fitted model), r0, d0
        and asymmetry factor c.
    tubes : sequence of Tube or Tube
        ``N - 1`` tubes, tube ``i`` joining chamber ``i`` and ``i + 1``; a single Tube is
        used for every joint. May be omitted for ``N = 1``.
    fluid : Fluid
        The fluid filling the chain.

    Examples
    --------
    >>> import ogdenfit as of
    >>> law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    >>> ch = of.Chamber(law, r0=0.01, d0=3e-4)
    >>> chain = of.Chain([ch, ch], tubes=[of.Tube(0.4, 1.5e-3)], fluid=of.Fluid(1.2, 1260))
    >>> chain.n
    2
    """

    chambers: tuple[Chamber, ...]
    tubes: tuple[Tube, ...]
    fluid: Fluid

    def __init__(
        self,
        chambers: Sequence[Chamber],
        tubes: Sequence[Tube] | Tube | None = None,
        fluid: Fluid | None = None,
    ):
        if isinstance(chambers, Chamber):
            chambers = [chambers]
        try:
            chs = tuple(chambers)
        except TypeError:
            raise ValueError(f"chambers must be a sequence of Chamber; got {chambers!r}") from None
        if not chs:
            raise ValueError("chambers must hold at least one Chamber; got an empty sequence")
        for i, ch in enumerate(chs):
            if not isinstance(ch, Chamber):
                raise ValueError(f"chambers[{i}] must be a Chamber; got {ch!r}")
        n = len(chs)
        if tubes is None:
            tb: tuple[Tube, ...] = ()
        elif isinstance(tubes, Tube):
            tb = (tubes,) * (n - 1)
        else:
            tb = tuple(tubes)
        for i, t in enumerate(tb):
            if not isinstance(t, Tube):
                raise ValueError(f"tubes[{i}] must be a Tube; got {t!r}")
        if len(tb) != n - 1:
            raise ValueError(
                f"tubes must hold N - 1 = {n - 1} Tube(s) for {n} chambers; got {len(tb)}"
            )
        if fluid is None:
            if n > 1:
                raise ValueError("fluid is required for a chain of more than one chamber")
            fluid = Fluid(viscosity=1.0)
        if not isinstance(fluid, Fluid):
            raise ValueError(f"fluid must be a Fluid; got {fluid!r}")
        object.__setattr__(self, "chambers", chs)
        object.__setattr__(self, "tubes", tb)
        object.__setattr__(self, "fluid", fluid)

    @classmethod
    def uniform(cls, chamber: Chamber, n: int, tube: Tube, fluid: Fluid) -> Chain:
        """``n`` identical chambers joined by identical tubes."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer; got {n!r}")
        return cls([chamber] * int(n), tubes=tube, fluid=fluid)

    # ------------------------------------------------------------------ sizes, scales
    @property
    def n(self) -> int:
        """Number of chambers N."""
        return len(self.chambers)

    def __len__(self) -> int:
        return len(self.chambers)

    @cached_property
    def resistances(self) -> Array:
        """Volume-flow resistances of the tubes, shape (N-1,), Pa s/m^3."""
        return np.array([t.resistance(self.fluid) for t in self.tubes], dtype=float)

    @cached_property
    def volume0(self) -> Array:
        """Stress-free volumes of the chambers, shape (N,), m^3."""
        return np.array([ch.volume0 for ch in self.chambers], dtype=float)

    @cached_property
    def limit_points(self) -> tuple[LimitPoints | None, ...]:
        """Limit points of each chamber's p(lam) (None for a monotone chamber).

        Computed once per distinct chamber (identical chambers share the result).
        """
        cache: dict[Any, LimitPoints | None] = {}
        out = []
        for ch in self.chambers:
            key = dict_key(ch)
            if key not in cache:
                cache[key] = ch.limit_points()
            out.append(cache[key])
        return tuple(out)

    @cached_property
    def identical_groups(self) -> tuple[tuple[int, ...], ...]:
        """Indices (0-based) of chambers that are identical (same law, r0, d0 and c)."""
        groups: dict[Any, list[int]] = {}
        for i, ch in enumerate(self.chambers):
            groups.setdefault(dict_key(ch), []).append(i)
        return tuple(tuple(g) for g in groups.values())

    def stretch(self, volumes: ArrayLike) -> Array:
        """Stretch of each chamber for volumes ``(..., N)`` in m^3 (must be > 0)."""
        v = np.asarray(volumes, dtype=float)
        if v.shape[-1:] != (self.n,):
            raise ValueError(f"volumes must have last dimension N = {self.n}; got shape {v.shape}")
        if np.any(~np.isfinite(v) | (v <= 0)):
            raise ValueError("volumes must be finite and > 0 (m^3)")
        return np.cbrt(v / self.volume0)

    def volume(self, stretches: ArrayLike) -> Array:
        """Volumes (m^3) of the chambers at stretches ``(..., N)``."""
        lam = np.asarray(stretches, dtype=float)
        return self.volume0 * lam**3

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able description (laws as ``{"law": name, "params": {...}}``)."""
        return {
            "chambers": [
                {
                    "law": _law_dict(ch.law),
                    "r0": ch.r0,
                    "d0": ch.d0,
                    "c": ch.c,
                }
                for ch in self.chambers
            ],
            "tubes": [t.to_dict() for t in self.tubes],
            "fluid": self.fluid.to_dict(),
        }


def _law_dict(law: Any) -> Any:
    to_dict = getattr(law, "to_dict", None)
    return to_dict() if callable(to_dict) else repr(law)


def dict_key(obj: Any) -> Any:
    """A dictionary key for a chamber or law: itself when hashable, else its identity (a
    fitted model that is not hashable is equal only to itself)."""
    try:
        hash(obj)
    except TypeError:
        return ("id", id(obj))
    return obj


_MEMO: dict[int, tuple[weakref.ref[Chain], dict[str, Any]]] = {}


def chain_memo(chain: Chain) -> dict[str, Any]:
    """A scratch dict for this very chain object: what the simulator derives from it once
    (its ChainODE, its calibrated chambers), found by identity instead of by hashing every
    chamber (160 us at N = 200). Dropped with the chain, never pickled with it."""
    key = id(chain)
    hit = _MEMO.get(key)
    if hit is not None and hit[0]() is chain:
        return hit[1]
    scratch: dict[str, Any] = {}
    drop = _MEMO.pop  # bound now: the callback may run while the interpreter shuts down
    _MEMO[key] = (weakref.ref(chain, lambda _ref, key=key: drop(key, None)), scratch)
    return scratch
