"""numba, when it is installed: the compiler of the integrators' kernels, imported only when a
kernel first needs it.

:data:`AVAILABLE` says whether numba is installed (found, not imported: importing numba and
setting up its compiler costs 0.3-0.4 s, which a process that runs only ahead-of-time
compiled kernels never pays, see :mod:`ogdenfit.integrate.aot`). :func:`enabled` is the
switch the automatic choices read: numba installed and the environment variable
``OGDENFIT_JIT`` not set to ``0``.

Two ways to compile:

* :func:`njit`: a compiled entry point called from Python, a :class:`Kernel`. Its first call
  runs the ahead-of-time compiled form when :mod:`ogdenfit.integrate.aot` has one for
  exactly these argument types, otherwise it imports numba (:func:`activate`) and calls the
  ``numba.njit`` dispatcher (compiled, or loaded from numba's on-disk cache with
  ``cache=True``). ``py_func`` is the Python source. A kernel that numba caches on disk has a
  stable ``name`` (its module and qualified name, or the ``name=`` given for a function
  built in a closure): the ahead-of-time module is keyed by it.
* :func:`jitable` (``numba.extending.register_jitable``): the function stays a plain Python
  function when Python calls it, and is compiled into any compiled function that calls it.
  This is how one source serves both paths: :func:`ogdenfit.integrate.rodas4.rodas4_steps`
  and the scalar step control are jitable, so the compiled chain kernel and the uncompiled
  reference run the same lines. ``jitable(inline="always")`` inlines a function at numba's
  IR level, which lets a caller pass other jitable functions to it as arguments (they are
  then called directly, not through pointers) and still be cached on disk. The registration
  with numba waits until numba is imported (:func:`activate`), so that defining kernels
  imports nothing. Code outside this module that compiles functions calling ogdenfit's
  jitable functions with ``numba.njit`` itself must call :func:`activate` first.

:func:`source_fingerprint` ties a cached kernel to the source of the modules it compiles in:
numba's cache only notices edits in the file of the cached function itself.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import threading
from collections.abc import Callable
from typing import Any

logger = logging.getLogger(__name__)


def _numba_installed() -> bool:
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # pragma: no cover - a broken installation
        return False


#: numba is installed (it is imported only when a kernel first needs it)
AVAILABLE = _numba_installed()

_numba: Any = None
#: jitable functions defined before numba was imported: ``(function, register_jitable options)``
_PENDING: list[tuple[Callable[..., Any], dict[str, Any]]] = []
#: every named kernel of this process, by name (what :mod:`ogdenfit.integrate.aot` builds)
REGISTRY: dict[str, Kernel] = {}
_LOCK = threading.RLock()


def enabled() -> bool:
    """Whether compiled kernels run by default (numba installed, ``OGDENFIT_JIT`` not 0)."""
    return AVAILABLE and os.environ.get("OGDENFIT_JIT") != "0"


def activate() -> Any:
    """Import numba (once per process) and register the jitable functions defined so far.

    Returns
    -------
    module
        ``numba``.

    Raises
    ------
    ImportError
        numba is not installed, or its import failed.
    """
    global _numba
    if _numba is not None:
        return _numba
    with _LOCK:
        if _numba is None:
            import numba
            from numba.extending import register_jitable

            for fn, options in _PENDING:
                _register(register_jitable, fn, options)
            _PENDING.clear()
            _numba = numba
            logger.debug("numba %s imported", numba.__version__)
    return _numba


def _register(register_jitable: Any, fn: Callable[..., Any], options: dict[str, Any]) -> Any:
    # numba's register_jitable(fn) and register_jitable(**options)(fn) differ
    return register_jitable(**options)(fn) if options else register_jitable(fn)


def is_active() -> bool:
    """Whether this process has imported numba through :func:`activate`."""
    return _numba is not None


def jitable(*args: Any, **options: Any) -> Any:
    """``numba.extending.register_jitable``, registered when numba is first imported.

    Used as ``@jitable`` or ``@jitable(inline="always")``; returns the function itself.
    """

    def wrap(fn: Callable[..., Any]) -> Callable[..., Any]:
        with _LOCK:
            if _numba is not None:
                from numba.extending import register_jitable

                return _register(register_jitable, fn, options)
            _PENDING.append((fn, dict(options)))
        return fn

    if args and callable(args[0]) and not options:
        return wrap(args[0])
    return wrap


class Kernel:
    """A compiled entry point: the ahead-of-time form when one fits the arguments, otherwise
    numba's dispatcher (created, and numba imported, on the first call that needs it).

    Parameters
    ----------
    py_func : callable
        The Python source (numba nopython-compatible).
    cache : bool
        numba's on-disk cache (``njit(cache=True)``); only cached kernels are built ahead of
        time.
    name : str, optional
        A name that is the same in every process (the ahead-of-time module's key); default
        the function's module and qualified name.
    """

    __slots__ = ("name", "py_func", "cache", "_dispatcher", "_aot")

    def __init__(self, py_func: Callable[..., Any], cache: bool, name: str | None = None) -> None:
        self.py_func = py_func
        self.cache = bool(cache)
        self.name = name or f"{py_func.__module__}.{py_func.__qualname__}"
        self._dispatcher: Any = None
        self._aot: tuple[tuple[Callable[..., bool], Callable[..., Any]], ...] | None = None
        if self.cache:
            if "<locals>" in self.name:
                raise ValueError(
                    f"a cached kernel built in a closure needs a stable name=; got {self.name!r}"
                )
            REGISTRY[self.name] = self

    @property
    def dispatcher(self) -> Any:
        """numba's dispatcher of :attr:`py_func` (imports numba on first use)."""
        if self._dispatcher is None:
            numba = activate()
            with _LOCK:
                if self._dispatcher is None:
                    self._dispatcher = numba.njit(cache=self.cache)(self.py_func)
            if self.cache:
                from ogdenfit.integrate import aot

                aot.jit_used(self.name)
        return self._dispatcher

    def ahead_of_time(self) -> tuple[tuple[Callable[..., bool], Callable[..., Any]], ...]:
        """The ahead-of-time forms of this kernel: ``(accepts(*args), function)`` pairs."""
        entries = self._aot
        if entries is None:
            if self.cache:
                from ogdenfit.integrate import aot

                entries = aot.entries(self.name)
            else:
                entries = ()
            self._aot = entries
        return entries

    def __call__(self, *args: Any) -> Any:
        entries = self._aot
        if entries is None:
            entries = self.ahead_of_time()
        for accepts, fn in entries:
            if accepts(*args):
                return fn(*args)
        return self.dispatcher(*args)

    def __repr__(self) -> str:
        return f"Kernel({self.name!r}, cache={self.cache})"


def njit(*args: Any, cache: bool = False, name: str | None = None) -> Any:
    """A :class:`Kernel` of the decorated function (``@njit``, ``@njit(cache=True)``, or
    ``njit(cache=True, name="...")(function)`` for a function built in a closure)."""
    if args and callable(args[0]):
        return Kernel(args[0], cache=cache, name=name)

    def wrap(fn: Callable[..., Any]) -> Kernel:
        return Kernel(fn, cache=cache, name=name)

    return wrap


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


__all__ = [
    "AVAILABLE",
    "Kernel",
    "REGISTRY",
    "activate",
    "enabled",
    "is_active",
    "jitable",
    "njit",
    "source_fingerprint",
]
