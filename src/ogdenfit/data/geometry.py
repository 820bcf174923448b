"""Geometry columns of a thin spherical chamber and their conversion to stretch.

A chamber's size may be recorded as a stretch ``lam``, an engineering strain ``lam - 1``
(calibration files only), or a radius ``r``, diameter ``2 r``, circumference ``2 pi r`` or
volume ``4/3 pi r^3``; with the stress-free radius ``r0`` the stretch is ``lam = r / r0``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["GEOMETRY_FAMILY", "NEEDS_R0", "stretch_from_geometry"]

#: geometry quantity -> unit family of its values (see :mod:`ogdenfit.data.units`)
GEOMETRY_FAMILY: dict[str, str] = {
    "stretch": "dimensionless",
    "strain": "dimensionless",
    "radius": "length",
    "diameter": "length",
    "circumference": "length",
    "volume": "volume",
}
#: geometry quantities that need r0 to become a stretch
NEEDS_R0: tuple[str, ...] = ("radius", "diameter", "circumference", "volume")


def stretch_from_geometry(
    key: str, values: NDArray[np.float64], r0: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Stretch of a thin sphere from a geometry column in SI units.

    Parameters
    ----------
    key : str
        One of :data:`GEOMETRY_FAMILY`.
    values : ndarray
        The column in SI units (m for lengths, m^3 for a volume, 1 for stretch and strain).
    r0 : float or ndarray, optional
        Stress-free radius, m (one value, or one per row); required for :data:`NEEDS_R0`.

    Returns
    -------
    ndarray
        ``lam``: the values themselves, ``1 + strain``, or ``r / r0`` with ``r`` the radius,
        ``diameter / 2``, ``circumference / (2 pi)`` or ``cbrt(3 V / (4 pi))``.
    """
    values = np.asarray(values, dtype=float)
    if key == "stretch":
        return values
    if key == "strain":
        return 1.0 + values
    if key not in NEEDS_R0:
        raise ValueError(f"unknown geometry quantity {key!r}; known: {list(GEOMETRY_FAMILY)}")
    if r0 is None:
        raise ValueError(f"a {key} needs the stress-free radius r0 to give a stretch")
    r0 = np.asarray(r0, dtype=float)
    if key == "volume":
        return np.cbrt(values / (4.0 / 3.0 * math.pi * r0**3))
    per_radius = {"radius": 1.0, "diameter": 2.0, "circumference": 2.0 * math.pi}[key]
    return values / (per_radius * r0)
