"""Units: parse unit strings with pint and convert values to SI.

pint is imported on first use (building its registry takes a few tenths of a second), so
importing this module is cheap. Every conversion goes through pint; this module only knows
which SI unit each *family* of quantities is stored in.

Families and their SI units:

============== ========= =====================================================
family         SI unit   examples accepted
============== ========= =====================================================
pressure       Pa        Pa, kPa, MPa, bar, mbar, psi, mmHg, cmH2O, N/mm^2, kgf/cm^2
length         m         m, cm, mm, um, in
volume         m^3       m^3, L, mL, uL, cm^3, cc, mm^3
time           s         s, ms, min, h
volume_rate    m^3/s     m^3/s, L/min, mL/min, mL/s, uL/s, uL/min, cc/min
mass           kg        kg, g, mg
mass_rate      kg/s      kg/s, g/s, g/min, mg/s
density        kg/m^3    kg/m^3, g/cm^3, g/mL
dimensionless  1         (empty), -, 1, %, dimensionless
============== ========= =====================================================

Units are case-sensitive, as in pint (``mPa`` is milli-, ``MPa`` mega-pascal).
"""

from __future__ import annotations

import difflib
import functools
import re
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.data.errors import DataError

__all__ = [
    "EXAMPLE_UNIT",
    "FAMILIES",
    "convert",
    "family_of",
    "parse_unit",
    "quantity_to_si",
    "registry",
    "scale_to_si",
]

#: family -> (SI unit as written in output headers, pint expression of that unit)
FAMILIES: dict[str, tuple[str, str]] = {
    "pressure": ("Pa", "pascal"),
    "length": ("m", "meter"),
    "volume": ("m^3", "meter ** 3"),
    "time": ("s", "second"),
    "volume_rate": ("m^3/s", "meter ** 3 / second"),
    "mass": ("kg", "kilogram"),
    "mass_rate": ("kg/s", "kilogram / second"),
    "density": ("kg/m^3", "kilogram / meter ** 3"),
    "dimensionless": ("1", "dimensionless"),
}

_DESCRIPTION = {
    "pressure": "a pressure or stress (e.g. Pa, kPa, MPa, bar, mbar, psi, mmHg, cmH2O)",
    "length": "a length (e.g. m, cm, mm)",
    "volume": "a volume (e.g. m^3, L, mL, uL)",
    "time": "a time (e.g. s, ms, min)",
    "volume_rate": "a volume flow rate (e.g. m^3/s, mL/min, uL/s)",
    "mass": "a mass (e.g. kg, g)",
    "mass_rate": "a mass flow rate (e.g. kg/s, g/s)",
    "density": "a density (e.g. kg/m^3, g/cm^3)",
    "dimensionless": "dimensionless (e.g. '-', '1' or '%')",
}

#: a unit of each family to show in messages (``write it like 'radius [mm]'``)
EXAMPLE_UNIT: dict[str, str] = {
    "pressure": "kPa",
    "length": "mm",
    "volume": "mL",
    "time": "s",
    "volume_rate": "mL/min",
    "mass": "g",
    "mass_rate": "g/s",
    "density": "g/cm^3",
    "dimensionless": "-",
}

#: spellings offered as close matches when a unit is not recognised
_COMMON = (
    "Pa kPa MPa GPa hPa bar mbar psi mmHg cmH2O inH2O torr atm N/mm^2 kgf/cm^2 "
    "m cm mm um in m^3 L mL uL cm^3 mm^3 cc s ms min h "
    "m^3/s L/min L/h mL/min mL/s mL/h uL/s uL/min cc/min kg/s g/s g/min mg/s mg/min "
    "kg g mg kg/m^3 g/cm^3 g/mL % 1 -"
).split()

_DIMENSIONLESS_TOKENS = {"", "-", "1", "–", "dimensionless", "none", "unitless", "ratio"}


@functools.cache
def registry() -> Any:
    """The shared pint ``UnitRegistry`` (created on first call)."""
    import pint

    return pint.UnitRegistry()


def _close_units(text: str) -> list[str]:
    lowered = {u.lower(): u for u in _COMMON}
    hits = difflib.get_close_matches(text.lower(), list(lowered), n=3, cutoff=0.6)
    return [lowered[h] for h in hits]


@functools.lru_cache(maxsize=256)
def parse_unit(text: str) -> Any:
    """Parse a unit string into a pint Quantity (a scale factor times a unit).

    Parameters
    ----------
    text : str
        A unit as written in a header or argument, e.g. ``"kPa"``, ``"mL/min"``, ``"m3/s"``
        (``m3`` is read as ``m^3``), ``"10^3 Pa"`` or ``"-"`` (dimensionless).

    Returns
    -------
    pint.Quantity
        ``1 kPa``, ``1 mL/min``, ... (magnitude 1 unless the text carries a scale factor).

    Raises
    ------
    DataError
        If pint cannot read the unit; the message lists close spellings.
    """
    ureg = registry()
    stripped = text.strip()
    if stripped.lower() in _DIMENSIONLESS_TOKENS:
        return ureg.Quantity(1.0, "dimensionless")
    try:
        float(stripped)
    except ValueError:
        pass
    else:  # "1000" is a scale, not a unit: refuse rather than silently scale the column
        raise DataError(f"unit {text!r} is a bare number; write a unit such as 'kPa' or '-'")
    candidates = [stripped.replace("µ", "u").replace("μ", "u")]
    # "m3", "mm3/s": a digit glued to a unit name is an exponent (not for H2O, Hg, ...)
    candidates.append(re.sub(r"(?<=[A-Za-z])(\d+)", r"**\1", candidates[0]))
    for cand in candidates:
        try:
            q = ureg.parse_expression(cand)
        except Exception:  # pint raises several error types (undefined, syntax, ...)
            continue
        if not isinstance(q, ureg.Quantity):  # a bare number such as "1000" is not a unit
            raise DataError(f"unit {text!r} is a bare number; write a unit such as 'kPa' or '-'")
        if not np.isfinite(float(q.magnitude)) or float(q.magnitude) <= 0:
            continue
        return q
    close = _close_units(stripped)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    raise DataError(
        f"unknown unit {text!r}{hint} (units are read by pint and are case-sensitive: "
        "mPa is milli-, MPa mega-pascal)"
    )


def family_of(unit: Any) -> str | None:
    """The family (``"pressure"``, ``"length"``, ...) of a parsed unit, or None if none fits."""
    ureg = registry()
    dim = unit.dimensionality
    for fam, (_, target) in FAMILIES.items():
        if ureg.Quantity(1.0, target).dimensionality == dim:
            return fam
    return None


def scale_to_si(unit_text: str, family: str, *, what: str = "") -> float:
    """Factor that converts values in ``unit_text`` to the SI unit of ``family``.

    Parameters
    ----------
    unit_text : str
        Unit as written, e.g. ``"kPa"``.
    family : str
        One of :data:`FAMILIES`.
    what : str
        Description of where the unit came from (used in error messages), e.g.
        ``"column 'pressure [kPa]' of data.csv"``.

    Raises
    ------
    DataError
        If the unit is unknown or not of the expected family.
    """
    where = f" in {what}" if what else ""
    try:
        unit = parse_unit(unit_text)
    except DataError as exc:
        raise DataError(f"{exc}{where}") from None
    target = FAMILIES[family][1]
    fam = family_of(unit)
    if fam != family:
        got = _DESCRIPTION[fam] if fam else f"dimensions {unit.dimensionality}"
        raise DataError(
            f"unit {unit_text!r}{where} is {got.split(' (')[0]}; expected {_DESCRIPTION[family]}"
        )
    return float(unit.to(target).magnitude)


def convert(
    values: ArrayLike, unit_text: str | None, family: str, *, what: str = ""
) -> NDArray[np.float64]:
    """Convert ``values`` given in ``unit_text`` to SI (the unit of ``family``).

    A ``unit_text`` of None means the values are already SI (only allowed for the
    dimensionless family; callers decide for others).
    """
    arr = np.asarray(values, dtype=float)
    if unit_text is None:
        return arr.copy()
    return arr * scale_to_si(unit_text, family, what=what)


def quantity_to_si(value: Any, family: str, name: str) -> float:
    """Read an argument given as a number (already SI), a string ``"12 mm"`` or a pint Quantity.

    Parameters
    ----------
    value : float, str or pint.Quantity
        E.g. ``0.012``, ``"12 mm"``, ``"1.26 g/cm^3"``.
    family : str
        Expected family (``"length"``, ``"density"``, ...).
    name : str
        Argument name, used in error messages.

    Returns
    -------
    float
        The value in SI units.

    Raises
    ------
    ValueError
        If the value cannot be read, has the wrong dimensions, or is not finite.
    """
    si = FAMILIES[family][0]
    if isinstance(value, str):
        ureg = registry()
        try:
            q = ureg.Quantity(value.strip())
        except Exception:
            raise DataError(
                f"{name}={value!r} is not a quantity pint can read (e.g. '12 mm'); "
                f"or pass a number in {si}"
            ) from None
        value = q
    if hasattr(value, "dimensionality") and hasattr(value, "magnitude"):
        mag = value.magnitude
        unit_text = str(value.units)
        try:
            factor = scale_to_si(unit_text, family, what=f"argument {name}")
        except DataError:
            raise DataError(
                f"{name}={value!s} has the wrong dimensions; expected {_DESCRIPTION[family]}"
            ) from None
        out = float(mag) * factor
    else:
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise DataError(
                f"{name} must be a number (in {si}) or a quantity string; got {value!r}"
            ) from None
    if not np.isfinite(out):
        raise DataError(f"{name} must be finite; got {value!r}")
    return out


def as_length(value: Any, name: str) -> float | None:
    """A length in metres from a number (metres), ``"0.012"`` or a quantity ``"12 mm"``.

    ``None`` stays ``None``. Raises ``ValueError`` naming ``name`` for anything else or a
    length that is not > 0.
    """
    if value is None:
        return None
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = quantity_to_si(value, "length", name)
    if not out > 0 or not np.isfinite(out):
        raise ValueError(f"{name} must be a length > 0; got {value!r}")
    return out
