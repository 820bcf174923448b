"""Errors and warnings raised by the loaders, and how they name rows."""

from __future__ import annotations

from collections.abc import Sequence

from ogdenfit.core.warn import warn_caller

__all__ = ["DataError", "DataWarning", "warn", "list_rows"]


class DataError(ValueError):
    """Bad input data. The message names the source, the row(s), the column and the value."""


class DataWarning(UserWarning):
    """Rows were dropped or data reinterpreted; the message says which rows and why."""


def warn(message: str) -> None:
    """Emit a :class:`DataWarning` attributed to the user's call site."""
    warn_caller(message, DataWarning)


def list_rows(labels: Sequence[str], limit: int = 5) -> str:
    """Human-readable list of row labels: ``"line 4, line 9 and 3 more"``."""
    labels = list(labels)
    shown = ", ".join(labels[:limit])
    if len(labels) > limit:
        shown += f" and {len(labels) - limit} more"
    return shown
