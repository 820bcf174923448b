"""numba, when it is installed: the compiler of the integrators' kernels.

:data:`AVAILABLE` says whether numba imported; without it :func:`njit` is a no-op decorator,
so a kernel module still imports (its functions then run as plain Python) and the callers take
their numpy paths. :func:`enabled` is the switch the automatic choices read: numba installed
and the environment variable ``OGDENFIT_JIT`` not set to ``0``.
"""

from __future__ import annotations

import os

try:  # pragma: no cover - exercised when numba is installed
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

    def njit(*args, **kwargs):  # type: ignore[no-redef]
        """A no-op stand-in for ``numba.njit`` (numba not installed)."""

        def wrap(f):
            return f

        return wrap if not args or not callable(args[0]) else args[0]


def enabled() -> bool:
    """Whether compiled kernels run by default (numba installed, ``OGDENFIT_JIT`` not 0)."""
    return AVAILABLE and os.environ.get("OGDENFIT_JIT") != "0"


__all__ = ["AVAILABLE", "enabled", "njit"]
