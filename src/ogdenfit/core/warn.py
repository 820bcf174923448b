"""Warnings: attributed to the user's code, and collected where a caller shows them itself.

* :func:`warn_caller` -- a warning that points at the user's line, not ogdenfit's internals;
* :func:`recorded_warnings` -- the messages of the warnings raised inside a block, for a
  report section's notes or a command's ``warning:`` lines.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from collections.abc import Iterator

__all__ = ["recorded_warnings", "warn_caller"]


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


@contextlib.contextmanager
def recorded_warnings(category: type[Warning] = Warning) -> Iterator[list[str]]:
    """Collect the messages of the ``category`` warnings raised inside the block.

    Every one is kept, repeats too. The list is filled when the block ends (also when it
    raises or returns early); warnings of other categories are passed on as they were
    raised, to be shown or filtered as the caller's filters say::

        with recorded_warnings() as caught:
            result = fit(...)
        notes = list(caught)

    Parameters
    ----------
    category : type of Warning
        What to collect (default: every warning).
    """
    messages: list[str] = []
    others: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", category)
            try:
                yield messages
            finally:
                for w in caught:
                    if issubclass(w.category, category):
                        messages.append(str(w.message))
                    else:
                        others.append(w)
    finally:  # after the caller's filters are back
        for w in others:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
