"""Errors and warnings raised by the loaders, and how they name rows."""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Sequence

__all__ = ["DataError", "DataWarning", "warn", "list_rows"]


class DataError(ValueError):
    """Bad input data. The message names the source, the row(s), the column and the value."""


class DataWarning(UserWarning):
    """Rows were dropped or data reinterpreted; the message says which rows and why."""


_PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _stacklevel() -> int:
    """Stack level of the first frame outside the ogdenfit package (the caller's line)."""
    level = 1
    frame = sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(_PACKAGE_DIR):
        frame = frame.f_back
        level += 1
    return level


def warn(message: str) -> None:
    """Emit a :class:`DataWarning` attributed to the user's call site."""
    warnings.warn(message, DataWarning, stacklevel=_stacklevel())


def list_rows(labels: Sequence[str], limit: int = 5) -> str:
    """Human-readable list of row labels: ``"line 4, line 9 and 3 more"``."""
    labels = list(labels)
    shown = ", ".join(labels[:limit])
    if len(labels) > limit:
        shown += f" and {len(labels) - limit} more"
    return shown
