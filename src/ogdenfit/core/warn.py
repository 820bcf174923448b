"""Warnings attributed to the user's code, not to ogdenfit's internals."""

from __future__ import annotations

import sys
import warnings


def warn_caller(message: str, category: type[Warning] = RuntimeWarning) -> None:
    """``warnings.warn(message, category)`` attributed to the first frame outside ogdenfit.

    However deep inside the package the warning arises (a simulation's analysis, a stage), the
    warning points at the line of the user's code that called into ogdenfit.
    """
    level = 2
    frame = sys._getframe(1)
    while frame is not None and str(frame.f_globals.get("__name__", "")).startswith("ogdenfit."):
        frame = frame.f_back
        level += 1
    warnings.warn(message, category, stacklevel=level)
