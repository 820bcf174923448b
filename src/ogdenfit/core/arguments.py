"""Argument checks shared by the science modules: clear errors that name the argument."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def as_stretch(lam: ArrayLike, name: str = "lam") -> NDArray[np.float64]:
    """Return ``lam`` as a float array, checking that every stretch is finite and positive.

    Parameters
    ----------
    lam : array_like
        Stretch(es), dimensionless.
    name : str
        Argument name used in the error message.

    Raises
    ------
    ValueError
        If any value is NaN, infinite or not strictly positive; the message names the
        argument, the first offending value and its index.
    """
    arr = np.asarray(lam, dtype=float)
    bad = ~np.isfinite(arr) | (arr <= 0.0)
    if np.any(bad):
        idx = np.unravel_index(int(np.argmax(bad)), arr.shape) if arr.ndim else ()
        value = float(arr[idx])
        where = f" at index {idx[0] if len(idx) == 1 else idx}" if arr.ndim else ""
        raise ValueError(f"{name} must be finite and > 0 (a stretch); got {value!r}{where}")
    return arr


def positive_scalar(value: float, name: str, unit: str = "") -> float:
    """Check that ``value`` is a finite, strictly positive real number and return it as float."""
    v = _as_float(value, name, unit, "a positive number")
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be finite and > 0{_u(unit)}; got {shown(value)}")
    return v


def finite_scalar(value: float, name: str, unit: str = "") -> float:
    """Check that ``value`` is a finite real number and return it as float."""
    v = _as_float(value, name, unit, "a finite number")
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite{_u(unit)}; got {shown(value)}")
    return v


def shown(value: Any) -> str:
    """``value`` as an error message shows it: numpy scalars as plain Python numbers."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value)


def _as_float(value: Any, name: str, unit: str, what: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {what}{_u(unit)}; got {shown(value)}") from None


def _u(unit: str) -> str:
    return f" (in {unit})" if unit else ""
