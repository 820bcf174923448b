"""Numbers and data for output: text and report tables, JSON, read-only arrays, timestamps.

* :func:`fmt` -- a number for a text or HTML table (``None`` -> ``"-"``);
* :func:`json_number`, :func:`jsonable` -- JSON-safe data (NaN and infinities -> ``None``);
* :func:`readonly` -- a read-only copy of an array (for immutable results);
* :func:`utc_timestamp` -- the current time for provenance records.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["fmt", "json_number", "jsonable", "readonly", "utc_timestamp"]


def fmt(x: float | None, spec: str = ".6g", *, nonfinite: str | None = None) -> str:
    """``format(x, spec)``; ``None`` -> ``"-"``.

    NaN is written ``"nan"`` and infinities ``"inf"``/``"-inf"`` unless ``nonfinite`` is
    given, which then replaces every non-finite value (e.g. ``nonfinite="-"``).
    """
    if x is None:
        return "-"
    if nonfinite is not None and not math.isfinite(float(x)):
        return nonfinite
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return format(x, spec)


def json_number(x: Any) -> float | None:
    """A float for JSON: NaN and infinities (and ``None``) become ``None``."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def jsonable(obj: Any) -> Any:
    """Plain JSON data of nested mappings, sequences and numpy scalars (others -> ``str``)."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (bool, str)) or obj is None:
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return json_number(obj)
    return str(obj)


def readonly(arr: ArrayLike, dtype: Any = None) -> NDArray[Any]:
    """A read-only copy of ``arr`` (as ``dtype`` when given)."""
    out = np.array(arr, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


def utc_timestamp() -> str:
    """The current UTC time as ISO 8601 to the second (for provenance records)."""
    import datetime

    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
