"""numba, when it is installed: the compiler of the integrators' kernels.

:data:`AVAILABLE` says whether numba imported. Without it :func:`njit` and :func:`jitable` are
no-op decorators, so a kernel module still imports (its functions then run as plain Python)
and the callers take their uncompiled paths. :func:`enabled` is the switch the automatic
choices read: numba installed and the environment variable ``OGDENFIT_JIT`` not set to ``0``.

Two ways to compile:

* :func:`njit` (``numba.njit``): a compiled function; its ``py_func`` is the Python source.
* :func:`jitable` (``numba.extending.register_jitable``): the function stays a plain Python
  function when Python calls it, and is compiled into any compiled function that calls it.
  This is how one source serves both paths: :func:`ogdenfit.integrate.rodas4.rodas4_steps`
  and the scalar step control are jitable, so the compiled chain kernel and the uncompiled
  reference run the same lines. ``jitable(inline="always")`` inlines a function at numba's
  IR level, which lets a caller pass other jitable functions to it as arguments (they are
  then called directly, not through pointers) and still be cached on disk.

:func:`source_fingerprint` ties a cached kernel to the source of the modules it compiles in:
numba's cache only notices edits in the file of the cached function itself.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from collections.abc import Callable
from typing import Any

try:  # pragma: no cover - exercised when numba is installed
    from numba import njit
    from numba.extending import register_jitable as jitable

    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

    def njit(*args: Any, **kwargs: Any) -> Any:  # type: ignore[no-redef]
        """A no-op stand-in for ``numba.njit`` (numba not installed)."""

        def wrap(f: Callable[..., Any]) -> Callable[..., Any]:
            return f

        return wrap if not args or not callable(args[0]) else args[0]

    jitable = njit  # type: ignore[assignment]


def enabled() -> bool:
    """Whether compiled kernels run by default (numba installed, ``OGDENFIT_JIT`` not 0)."""
    return AVAILABLE and os.environ.get("OGDENFIT_JIT") != "0"


def source_fingerprint(*modules: str) -> int:
    """A 63-bit hash of the source files of the named modules (dotted names).

    A kernel cached with ``njit(cache=True)`` is keyed by its own bytecode, its own file's
    time stamp and the values its closure captures, not by the functions it compiles in from
    other files. Capturing this fingerprint in the kernel's closure makes an edit in any of
    ``modules`` a cache miss (a recompilation) instead of a stale kernel.
    """
    digest = hashlib.sha256()
    for name in modules:
        spec = importlib.util.find_spec(name)
        origin = spec.origin if spec is not None else None
        if origin is None:
            raise ImportError(f"no source file for module {name!r}")
        with open(origin, "rb") as fh:
            digest.update(fh.read())
    return int.from_bytes(digest.digest()[:8], "little") >> 1


__all__ = ["AVAILABLE", "enabled", "jitable", "njit", "source_fingerprint"]
