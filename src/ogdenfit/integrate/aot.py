"""Ahead-of-time compiled kernels: the simulator without numba at run time.

numba compiles the simulator's kernels on their first call and caches them on disk, but a
new process still pays for importing numba and setting up its compiler before it can load a
cached kernel: 0.3-0.4 s on a quiet 2-core machine, 1 s and more on a busy one, for a
simulation that then takes a millisecond. This module loads the same kernels from a Python
extension module that numba's ahead-of-time compiler (``numba.pycc``) built once from the
same source (:mod:`ogdenfit.integrate.aot_build`); calling them imports neither numba nor
llvmlite.

How a call is routed (:class:`ogdenfit.integrate.jit.Kernel`): the extension module holds each
kernel for the argument types it was built with (those of the builder's own calls). A call
whose arguments have exactly one of these type sets (the same check numba's dispatcher makes:
Python or numpy float64 / int64 / bool scalars, float64 / int64 / bool arrays, not
subclasses, of the same dimension, layout and writability) runs the ahead-of-time form; any
other call, and every call when no module is built, goes to numba's dispatcher. The
ahead-of-time forms are compiled by the same compiler from the same typed code for the same
CPU, and the builder checks that they return the same numbers, bit for bit, before it
installs them.

Where and when:

* the module lives in :func:`cache_dir` (``$OGDENFIT_CACHE_DIR/aot``, else
  ``$XDG_CACHE_HOME/ogdenfit/aot``, else ``~/.cache/ogdenfit/aot``), named after a hash
  (:func:`key`) of the kernels' source files, ogdenfit's, numba's, numpy's and Python's
  versions and the CPU (its model and instruction-set flags), so an edit, an upgrade or
  another machine sharing the folder never loads a module built for something else;
* ``ogdenfit compile`` builds it now (20-40 s); otherwise the first process that
  needs numba for a kernel starts the build in the background (one process, lowest
  priority, a lock so that only one runs), when a C compiler and Python's headers are found;
* ``OGDENFIT_AOT=0`` turns both the loading and the building off.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import logging
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

logger = logging.getLogger(__name__)

ENV = "OGDENFIT_AOT"
#: the modules whose source is compiled into the kernels (every module that imports
#: :mod:`ogdenfit.integrate.jit`; ``tests/integrate/test_aot.py`` checks the list)
KERNEL_MODULES = (
    "ogdenfit.integrate.jit",
    "ogdenfit.integrate.dense_compiled",
    "ogdenfit.integrate.rodas4",
    "ogdenfit.integrate.rodas4_tableau",
    "ogdenfit.integrate.rodas5",
    "ogdenfit.integrate.rodas5_tableau",
    "ogdenfit.integrate.step_control",
    "ogdenfit.integrate.tridiagonal",
    "ogdenfit.integrate.vector_ops",
    "ogdenfit.simulation.chain_kernel",
    "ogdenfit.simulation.event_kernels",
    "ogdenfit.simulation.law_kernels",
    "ogdenfit.simulation.power_sum_kernel",
    "ogdenfit.simulation.stability_roots",
)
#: a build lock older than this is taken to be left by a killed builder, s (a build takes
#: 20-60 s; a process id reused by another program blocks builds at most this long)
STALE_LOCK = 900.0

Entries = tuple[tuple[Callable[..., bool], Callable[..., Any]], ...]


#: values of :data:`ENV` that turn the modules off
OFF = ("0", "false", "no", "off")
#: a background build that failed is not tried again by other processes for this long, s
#: (``ogdenfit compile`` always tries)
RETRY_AFTER = 24 * 3600.0


class NoCacheFolder(OSError):
    """No folder for the modules: no home directory and no cache variable set."""


def enabled() -> bool:
    """Whether ahead-of-time kernels are loaded and built (``OGDENFIT_AOT`` not ``0``,
    ``false``, ``no`` or ``off``)."""
    return os.environ.get(ENV, "").strip().lower() not in OFF


def cache_dir() -> Path:
    """The folder of the ahead-of-time modules (see the module's docstring).

    Raises
    ------
    NoCacheFolder
        Neither ``OGDENFIT_CACHE_DIR`` nor ``XDG_CACHE_HOME`` is set and there is no home
        directory (then no module is loaded or built).
    """
    root = os.environ.get("OGDENFIT_CACHE_DIR")
    if root:
        return Path(root).expanduser() / "aot"
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return Path(xdg).expanduser() / "ogdenfit" / "aot"
    try:
        home = Path.home()
    except (RuntimeError, KeyError, OSError) as exc:
        raise NoCacheFolder(
            f"no home directory ({exc}); set OGDENFIT_CACHE_DIR to keep the ahead-of-time kernels"
        ) from exc
    return home / ".cache" / "ogdenfit" / "aot"


def _cpu_signature() -> str:
    """The CPU's model and instruction-set flags (Linux), else what ``platform`` says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            model = flags = ""
            for line in fh:
                if not model and line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                elif not flags and line.startswith(("flags", "Features")):
                    flags = line.split(":", 1)[1].strip()
                if model and flags:
                    break
        if model or flags:
            return f"{platform.machine()}|{model}|{flags}"
    except OSError:
        pass
    return f"{platform.machine()}|{platform.processor()}|{platform.platform()}"


def _numba_version_source() -> bytes:
    spec = importlib.util.find_spec("numba")
    if spec is None or not spec.submodule_search_locations:
        return b"no numba"
    path = Path(next(iter(spec.submodule_search_locations))) / "_version.py"
    try:
        return path.read_bytes()
    except OSError:  # pragma: no cover - an unusual installation
        return b"numba without _version.py"


_KEY: str | None = None


def key() -> str:
    """A hash of everything an ahead-of-time module depends on (24 hex digits)."""
    global _KEY
    if _KEY is None:
        from ogdenfit import __version__

        digest = hashlib.sha256()
        for name in KERNEL_MODULES:
            spec = importlib.util.find_spec(name)
            if spec is None or spec.origin is None:  # pragma: no cover - broken install
                raise ImportError(f"no source file for module {name!r}")
            digest.update(name.encode())
            digest.update(Path(spec.origin).read_bytes())
        digest.update(_numba_version_source())
        for part in (
            __version__,
            np.__version__,
            sys.version,
            sysconfig.get_config_var("EXT_SUFFIX") or "",
            _cpu_signature(),
        ):
            digest.update(str(part).encode())
        _KEY = digest.hexdigest()[:24]
    return _KEY


def module_name() -> str:
    """The Python name of this installation's ahead-of-time module."""
    return f"ogdenfit_aot_{key()}"


def manifest_path() -> Path:
    """The manifest of this installation's module (written last: its presence means built)."""
    return cache_dir() / f"{module_name()}.json"


def module_path() -> Path:
    """The extension module's file."""
    return cache_dir() / f"{module_name()}{sysconfig.get_config_var('EXT_SUFFIX') or '.so'}"


def read_manifest() -> dict[str, Any] | None:
    """This installation's manifest, or None when there is none, it does not parse or is
    another build's."""
    try:
        data = json.loads(manifest_path().read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("key") == key() else None


def is_built() -> bool:
    """Whether this installation's module is built and intact: its manifest parses, is this
    installation's, and records the module file's SHA-256 (a damaged or half-replaced module
    is not built: it is built again)."""
    data = read_manifest()
    if data is None:
        return False
    try:
        return file_digest(module_path()) == data.get("sha256")
    except OSError:
        return False


def failure_path() -> Path:
    """Where a failed build of this installation's module leaves its message."""
    return cache_dir() / f"{module_name()}.failed"


def recent_failure() -> str | None:
    """The message of a build of this module that failed less than :data:`RETRY_AFTER` ago."""
    try:
        path = failure_path()
        if time.time() - path.stat().st_mtime > RETRY_AFTER:
            return None
        return path.read_text(encoding="utf-8", errors="replace").strip() or "failed"
    except OSError:
        return None


def lock_holder() -> int | None:
    """The process id of a live builder of this module (:func:`lock_is_live`), or None."""
    try:
        path = lock_path()
        if not lock_is_live(path):
            return None
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


# ---------------------------------------------------------------------------- argument checks
_SCALAR_CHECKS = {
    "f8": "(type({a}) is float or type({a}) is _F8)",
    "i8": "(type({a}) is int or type({a}) is _I8)",
    "b1": "(type({a}) is bool or type({a}) is _B1)",
}
_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64), "b1": np.dtype(np.bool_)}
_LAYOUT_CHECKS = {
    "C": "{f}.c_contiguous",
    "F": "{f}.f_contiguous and not {f}.c_contiguous",
    "A": "not {f}.c_contiguous and not {f}.f_contiguous",
}


def _array_check(a: str, desc: str) -> str:
    """``desc`` like ``f8[C1]``: dtype, numba's layout letter, dimensions."""
    dt, rest = desc.split("[", 1)
    layout, ndim = rest[0], int(rest[1:-1])
    # as numba.typeof: the layout 'C' when C-contiguous (so any contiguous 0-d or 1-d
    # array), 'F' when only Fortran-contiguous, else 'A'; read-only arrays are another type;
    # alignment is not part of numba's array type. Subclasses (np.matrix, masked arrays) are
    # left to numba's dispatcher.
    f = f"{a}.flags"
    checks = [
        f"type({a}) is _ND",
        f"{a}.dtype == _DT_{dt}",
        f"{a}.ndim == {ndim}",
        f"{f}.writeable",
        _LAYOUT_CHECKS[layout].format(f=f),
    ]
    return "(" + " and ".join(checks) + ")"


def make_checker(descs: list[str]) -> Callable[..., bool]:
    """A function ``accepts(*args)``: True when the arguments have exactly the numba types
    the descriptors name (``f8``, ``i8``, ``b1`` scalars; ``f8[C2]`` a float64 2-d
    C-contiguous writable aligned array; layouts ``C``, ``F``, ``A``).

    numba's dispatcher would compile a new specialisation for any other types; the
    ahead-of-time form is only called for these.
    """
    names = [f"a{k}" for k in range(len(descs))]
    conds = []
    for a, d in zip(names, descs, strict=True):
        if d in _SCALAR_CHECKS:
            conds.append(_SCALAR_CHECKS[d].format(a=a))
        elif "[" in d and d.split("[", 1)[0] in _DTYPES:
            conds.append(_array_check(a, d))
        else:
            raise ValueError(f"unknown argument descriptor {d!r}")
    body = " and ".join(conds) if conds else "True"
    src = f"def accepts(*args):\n    if len(args) != {len(descs)}:\n        return False\n"
    if names:
        src += f"    {', '.join(names)}{',' if len(names) == 1 else ''} = args\n"
    src += f"    return {body}\n"
    scope: dict[str, Any] = {
        "_F8": np.float64,
        "_I8": np.int64,
        "_B1": np.bool_,
        "_ND": np.ndarray,
        **{f"_DT_{k}": v for k, v in _DTYPES.items()},
    }
    exec(compile(src, "<ogdenfit.integrate.aot checker>", "exec"), scope)  # noqa: S102
    return scope["accepts"]


# ---------------------------------------------------------------------------- loading
def file_digest(path: Path) -> str:
    """The SHA-256 of a file (hex), what the manifest records of the module it names."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


_LOADED: dict[str, Any] | None = None
_MODULE: Any = None


def _load() -> dict[str, Any]:
    """The manifest of the built module with the module loaded (``{}`` when none or off)."""
    global _LOADED, _MODULE
    if _LOADED is not None:
        return _LOADED
    _LOADED = {}
    if not enabled():
        return _LOADED
    try:
        manifest = manifest_path()
        path = module_path()
    except NoCacheFolder:
        return _LOADED
    try:
        data = json.loads(manifest.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return _LOADED
    except (OSError, ValueError) as exc:
        logger.warning("ignoring the ahead-of-time kernels' manifest %s: %s", manifest, exc)
        return _LOADED
    if data.get("key") != key() or not path.is_file():
        return _LOADED
    try:  # a damaged shared object can crash the process that loads it: check it first
        intact = file_digest(path) == data.get("sha256")
    except OSError as exc:
        logger.warning("ignoring the ahead-of-time kernels %s: %s", path, exc)
        return _LOADED
    if not intact:
        logger.warning(
            "ignoring the ahead-of-time kernels %s: the file does not match its manifest "
            "(damaged or replaced; 'ogdenfit compile --force' builds it again)",
            path,
        )
        return _LOADED
    try:
        loader = importlib.machinery.ExtensionFileLoader(module_name(), str(path))
        spec = importlib.util.spec_from_file_location(module_name(), path, loader=loader)
        assert spec is not None
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - any failure means: use numba instead
        logger.warning("ignoring the ahead-of-time kernels %s (they did not load: %s)", path, exc)
        return _LOADED
    _MODULE = module
    _LOADED = data
    logger.debug("ahead-of-time kernels loaded from %s", path)
    return _LOADED


def entries(name: str) -> Entries:
    """The ahead-of-time forms of kernel ``name``: ``(accepts, function)`` pairs (empty when
    none is built, it is off, or the module does not hold this kernel)."""
    data = _load()
    out = []
    for symbol, descs in data.get("kernels", {}).get(name, ()):
        fn = getattr(_MODULE, symbol, None)
        if fn is None:
            logger.warning("ahead-of-time module lacks %s; kernel %s runs on numba", symbol, name)
            continue
        try:
            out.append((make_checker(list(descs)), fn))
        except ValueError as exc:
            logger.warning("kernel %s: %s; it runs on numba", name, exc)
    return tuple(out)


def loaded() -> bool:
    """Whether this process loaded an ahead-of-time module."""
    return _MODULE is not None


def status() -> dict[str, Any]:
    """What is built and where: key, folder, module file, built or not, its manifest's
    build time, compile time and kernels, and whether this process loaded it."""
    out: dict[str, Any] = {"enabled": enabled(), "key": key()}
    try:
        out.update(folder=str(cache_dir()), module=str(module_path()))
    except NoCacheFolder as exc:
        out.update(folder=None, module=None, built=False, compiler=str(exc))
        return out
    out["built"] = is_built()
    out["compiler"] = compiler_problem() or "found"
    out["building"] = lock_holder()
    out["last_failure"] = None if out["built"] else recent_failure()
    data = read_manifest()
    if data is not None:
        out["damaged"] = not out["built"]
        out.update(
            built_at=data.get("built_at"),
            build_seconds=data.get("build_seconds"),
            kernels=sorted(data.get("kernels", {})),
        )
    return out


# ---------------------------------------------------------------------------- building
def compiler_problem() -> str | None:
    """Why the module cannot be built here (no C compiler, no Python headers, no numba), or
    None when it can."""
    if importlib.util.find_spec("numba") is None:
        return "numba is not installed"
    if importlib.util.find_spec("numba.pycc") is None:
        return "this numba has no ahead-of-time compiler (numba.pycc)"
    if importlib.util.find_spec("setuptools") is None:
        return "setuptools is not installed (numba's ahead-of-time compiler needs it)"
    cc = (sysconfig.get_config_var("CC") or "cc").split()
    if not cc or shutil.which(cc[0]) is None:
        if shutil.which("cc") is None and shutil.which("gcc") is None:
            return f"no C compiler ({cc[0] if cc else 'cc'} not found)"
    include = sysconfig.get_paths().get("include")
    if not include or not Path(include, "Python.h").is_file():
        return f"no Python headers (Python.h not in {include})"
    env_cc = os.environ.get("CC", "").split()  # the compiler numba's build would use
    if env_cc and shutil.which(env_cc[0]) is None:
        return f"CC={os.environ['CC']!r}: {env_cc[0]} not found"
    return None


def lock_path() -> Path:
    """The build lock of this installation's module."""
    return cache_dir() / f"{module_name()}.lock"


def lock_is_live(path: Path | None = None) -> bool:
    """Whether a builder holds the lock: the file exists, is younger than
    :data:`STALE_LOCK` and names a running process."""
    path = path or lock_path()
    try:
        age = time.time() - path.stat().st_mtime
        pid = int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return False
    if age > STALE_LOCK:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process
        return True
    return True


_REQUESTED = False


def jit_used(name: str) -> None:
    """Called when kernel ``name`` falls back to numba: starts the background build once per
    process when it is on, not built, not being built, and a compiler is found."""
    global _REQUESTED
    if _REQUESTED or not enabled():
        return
    _REQUESTED = True
    try:
        if is_built() or lock_is_live() or recent_failure() is not None:
            return
        problem = compiler_problem()
        if problem is not None:
            logger.debug("ahead-of-time kernels not built: %s", problem)
            return
        start_background_build()
    except Exception as exc:  # noqa: BLE001 - never fail a simulation for this
        logger.debug("could not start the ahead-of-time build: %s", exc)


def start_background_build() -> subprocess.Popen[bytes]:
    """Start ``python -m ogdenfit.integrate.aot_build --background`` detached from this
    process (its log: ``build.log`` in :func:`cache_dir`)."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    logfile = folder / "build.log"
    try:  # keep the log short: the last ~100 kB
        if logfile.stat().st_size > 1_000_000:
            tail = logfile.read_bytes()[-100_000:]
            logfile.write_bytes(tail)
    except OSError:
        pass
    log = open(logfile, "ab")  # noqa: SIM115 - handed to the child
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "ogdenfit.integrate.aot_build", "--background"],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            close_fds=True,
        )
    finally:
        log.close()
    logger.info(
        "building the simulator's ahead-of-time kernels in the background (pid %d, log %s)",
        proc.pid,
        folder / "build.log",
    )
    return proc


__all__ = [
    "ENV",
    "KERNEL_MODULES",
    "cache_dir",
    "compiler_problem",
    "enabled",
    "entries",
    "failure_path",
    "is_built",
    "lock_holder",
    "read_manifest",
    "recent_failure",
    "jit_used",
    "key",
    "loaded",
    "make_checker",
    "manifest_path",
    "module_name",
    "module_path",
    "start_background_build",
    "status",
]
