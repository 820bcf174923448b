"""Small output helpers shared by result objects: numbers for text and JSON, read-only
arrays, atomic text files.

* :func:`fmt` -- a number for a text or HTML table (``None`` -> ``"-"``);
* :func:`json_number`, :func:`jsonable` -- JSON-safe data (NaN and infinities -> ``None``);
* :func:`readonly` -- a read-only copy of an array (for immutable results);
* :func:`write_text_atomic`, :func:`write_bytes_atomic` -- write a file through a temporary
  file and ``os.replace``, so that a reader never sees half a file and a failed write leaves
  the old one in place.

Used by :mod:`ogdenfit.results`, :mod:`ogdenfit.posterior` and the data writers.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["fmt", "json_number", "jsonable", "readonly", "write_bytes_atomic", "write_text_atomic"]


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


def current_umask() -> int:
    """The process's file-creation mask (read without changing it for good)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_atomic(
    path: str | os.PathLike[str], mode: str, content: Any, mkdir: bool, **kw: Any
) -> Path:
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if mkdir:
        directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, mode, **kw) as fh:
            fh.write(content)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes, *, mkdir: bool = False) -> Path:
    """Write ``data`` to ``path`` like :func:`write_text_atomic` (binary files, e.g. ``.npz``)."""
    return _write_atomic(path, "wb", data, mkdir)


def write_text_atomic(
    path: str | os.PathLike[str], text: str, *, newline: str | None = None, mkdir: bool = False
) -> Path:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file in the same folder + ``os.replace``.

    Parameters
    ----------
    path : path
        Target file.
    text : str
        Content.
    newline : str, optional
        As for :func:`open` (``""`` writes line endings unchanged).
    mkdir : bool
        Create missing parent folders first.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    return _write_atomic(path, "w", text, mkdir, encoding="utf-8", newline=newline)
