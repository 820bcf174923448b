"""Build the simulator's ahead-of-time kernels (:mod:`ogdenfit.integrate.aot`).

:func:`build` runs a set of simulations with numba's just-in-time kernels (:func:`exercise`:
the paper's Ogden chain with RODAS4 and RODAS5, a chain of mixed laws, the dense output and
the event location of each), so that every kernel is compiled for the argument types a
simulation gives it; then compiles each of these typed kernels once more with numba's
ahead-of-time compiler (``numba.pycc``, for this CPU) into one extension module in a staging
folder; runs the same simulations in a new process that loads only that module and checks
that every number comes out the same, bit for bit, and that numba was not imported; and only
then moves the module into :func:`~ogdenfit.integrate.aot.cache_dir` (the file first, its
manifest last, each by renaming, so a reader finds either nothing or the whole module).

Run it as ``ogdenfit compile`` (in the foreground) or ``python -m
ogdenfit.integrate.aot_build --background`` (what the first process that compiles a kernel
with numba starts: lowest priority, one at a time through a lock file).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ogdenfit.integrate import aot, jit

logger = logging.getLogger(__name__)


class BuildError(RuntimeError):
    """The ahead-of-time module could not be built or did not pass its check."""


@dataclasses.dataclass(frozen=True)
class BuildReport:
    """What :func:`build` did.

    Attributes
    ----------
    path : Path
        The installed extension module.
    kernels : dict
        Kernel name -> the number of typed forms built.
    seconds : float
        Wall time of the whole build, s.
    compile_seconds : float
        Of which numba's ahead-of-time compilation, s.
    skipped : list of str
        Kernels (or typed forms) left to numba, with why.
    """

    path: Path
    kernels: dict[str, int]
    seconds: float
    compile_seconds: float
    skipped: list[str]


# ---------------------------------------------------------------------------- the workload
def exercise() -> str:
    """Run the simulations whose kernels are built; returns a digest of every number they
    produced (volumes on a grid, transition times, step counts).

    The same digest from the just-in-time and the ahead-of-time kernels means the same
    numbers, bit for bit.
    """
    import ogdenfit as of

    quiet = logging.getLogger("ogdenfit.simulation")
    level = quiet.level
    quiet.setLevel(logging.ERROR)  # the workload's burst-scale notes are not news
    try:
        return _exercise(of)
    finally:
        quiet.setLevel(level)


def _exercise(of: Any) -> str:
    paper = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    tubes, fluid = of.Tube(0.4, 1.5e-3), of.Fluid(1.2, 1260.0)
    design = of.Protocol.steps([(1e-8, 6e5), (0.0, 2e4), (-1e-8, 5.99e5)])
    mixed_laws = [
        of.Gent(mu=0.3e6, jm=60.0),
        of.Yeoh(c10=0.12e6, c20=-1.2e3, c30=30.0),
        of.MooneyRivlin(c10=0.1e6, c01=0.01e6),
    ]
    runs = []
    chain2 = of.Chain([of.Chamber(paper, 0.01, 3e-4)] * 2, tubes=tubes, fluid=fluid)
    for method in ("rodas4", "rodas5"):
        runs.append(of.simulate(chain2, design, method=method))
    asymmetry = (0.0, 0.05, -0.05)
    mixed = of.Chain(
        [of.Chamber(law, 0.01, 3e-4, c=c) for law, c in zip(mixed_laws, asymmetry, strict=True)],
        tubes=tubes,
        fluid=fluid,
    )
    rate = of.Protocol.steps([(2e-8, 1.2e6), (-2e-8, 1.1e6)])
    runs.append(of.simulate(mixed, rate))
    digest = hashlib.sha256()
    for tr in runs:
        grid = np.linspace(0.0, tr.t_end, 257)
        for arr in (tr.volumes_at(grid), np.asarray(tr.volumes_at(grid[::64]))):
            digest.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        for ev in tr.transition_events:
            digest.update(repr(ev).encode())
        digest.update(repr((tr.solver.n_steps, tr.t_end)).encode())
    return digest.hexdigest()


# ---------------------------------------------------------------------------- typed forms
def describe(numba_type: Any) -> str | None:
    """The descriptor :func:`ogdenfit.integrate.aot.make_checker` reads for a numba argument
    type, or None for a type the ahead-of-time path does not route (then numba serves it)."""
    from numba.core import types

    scalars = {types.float64: "f8", types.int64: "i8", types.boolean: "b1"}
    if numba_type in scalars:
        return scalars[numba_type]
    if (
        isinstance(numba_type, types.Array)
        and type(numba_type) is types.Array
        and numba_type.dtype in scalars
        and numba_type.mutable
        and numba_type.aligned
        and numba_type.layout in ("C", "F", "A")
    ):
        return f"{scalars[numba_type.dtype]}[{numba_type.layout}{numba_type.ndim}]"
    return None


def _typed_forms() -> tuple[list[tuple[str, str, Any, Any, list[str]]], list[str]]:
    """Every compiled (kernel, signature) of this process: ``(name, symbol, py_func,
    signature, descriptors)``, and what is left out."""
    forms, skipped = [], []
    for name in sorted(jit.REGISTRY):
        kernel = jit.REGISTRY[name]
        disp = kernel._dispatcher
        if disp is None or not disp.overloads:
            skipped.append(f"{name}: not called by the workload")
            continue
        for argtypes, cres in disp.overloads.items():
            descs = [describe(t) for t in argtypes]
            if any(d is None for d in descs):
                skipped.append(f"{name}{tuple(argtypes)}: argument types not routed")
                continue
            forms.append((name, f"k{len(forms)}", kernel.py_func, cres.signature, descs))
    return forms, skipped


# ---------------------------------------------------------------------------- the lock
class _Lock:
    """The build lock (:func:`ogdenfit.integrate.aot.lock_path`): created exclusively, with
    this process's id; a lock of a dead or long-gone builder is taken over."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.held = False

    def acquire(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                if aot.lock_is_live(self.path):
                    return False
                self.path.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{os.getpid()} {time.time():.0f}\n")
            self.held = True
            return True
        return False

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False


# ---------------------------------------------------------------------------- build
def _verify(staging_root: Path, expected: str) -> None:
    """Run :func:`exercise` in a new process on the staged module; raise on any difference."""
    env = {k: v for k, v in os.environ.items() if k != aot.ENV}
    env["OGDENFIT_CACHE_DIR"] = str(staging_root)
    out = subprocess.run(
        [sys.executable, "-m", "ogdenfit.integrate.aot_build", "--verify"],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        check=False,
    )
    if out.returncode != 0:
        raise BuildError(f"the check of the built kernels failed:\n{out.stderr[-2000:]}")
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if not result["loaded"]:
        raise BuildError("the built module did not load in a new process")
    if result["digest"] != expected:
        raise BuildError(
            "the ahead-of-time kernels did not reproduce the just-in-time kernels' numbers "
            "bit for bit; not installed"
        )
    if result["numba"]:
        raise BuildError(
            "the check still imported numba (a kernel call not covered by the module: "
            f"{', '.join(result['fallbacks']) or 'unknown'}); not installed"
        )


def build(*, force: bool = False, verify: bool = True, wait: float = 0.0) -> BuildReport | None:
    """Build and install this installation's ahead-of-time module.

    Parameters
    ----------
    force : bool
        Build even when a module for this installation is already there.
    verify : bool
        Check the module against the just-in-time kernels in a new process before
        installing it (on by default; off only for tests of the build itself).
    wait : float
        When another process is building it, wait up to this long for that build (s), then
        report its module (or build, when it failed).

    Returns
    -------
    BuildReport or None
        None when another process holds the build lock beyond ``wait``.

    Raises
    ------
    BuildError
        Off, no compiler, no cache folder, the compilation failed, or the check found a
        difference. A failure is recorded (:func:`ogdenfit.integrate.aot.failure_path`), so
        that processes do not start the same failing build in the background again for a
        day; ``ogdenfit compile`` always tries.
    """
    if not aot.enabled():
        raise BuildError(
            f"ahead-of-time kernels are off ({aot.ENV}={os.environ.get(aot.ENV)}); unset it "
            "to build"
        )
    if not jit.enabled():
        raise BuildError("numba's kernels are off (OGDENFIT_JIT=0): there is nothing to build")
    problem = aot.compiler_problem()
    if problem is not None:
        raise BuildError(f"cannot build the ahead-of-time kernels here: {problem}")
    try:
        folder = aot.cache_dir()
    except aot.NoCacheFolder as exc:
        raise BuildError(str(exc)) from exc
    if aot.is_built() and not force:
        logger.info("ahead-of-time kernels already built: %s", aot.module_path())
        return BuildReport(aot.module_path(), {}, 0.0, 0.0, [])
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = _Lock(aot.lock_path())
        held = lock.acquire()
        deadline = time.monotonic() + wait
        while not held and time.monotonic() < deadline:
            holder = aot.lock_holder()
            logger.info("waiting for the build of process %s", holder)
            time.sleep(1.0)
            if aot.is_built() and not force:
                logger.info("built by process %s: %s", holder, aot.module_path())
                return BuildReport(aot.module_path(), {}, 0.0, 0.0, [])
            held = lock.acquire()
    except OSError as exc:
        raise BuildError(f"cannot write the cache folder {folder}: {exc}") from exc
    if not held:
        logger.info("process %s is building the ahead-of-time kernels", aot.lock_holder())
        return None
    try:
        report = _build_locked(folder, verify)
    except BuildError as exc:
        _record_failure(exc)
        raise
    except Exception as exc:  # noqa: BLE001 - the compiler, the disk, numba: say it plainly
        _record_failure(exc)
        raise BuildError(f"the build failed: {type(exc).__name__}: {exc}") from exc
    finally:
        lock.release()
    aot.failure_path().unlink(missing_ok=True)
    return report


def _record_failure(exc: BaseException) -> None:
    """Leave the failure's message where background builds look before they start."""
    try:
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        aot.failure_path().write_text(f"{stamp}: {type(exc).__name__}: {exc}\n", encoding="utf-8")
    except OSError:  # pragma: no cover - the folder went away
        pass


def _clean_staging(folder: Path) -> None:
    """Remove staging folders of builds killed more than an hour ago."""
    for old in folder.glob(".staging-*"):
        try:
            if time.time() - old.stat().st_mtime > 3600.0:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass


def _build_locked(folder: Path, verify: bool) -> BuildReport:
    """:func:`build` with the lock held."""
    t0 = time.perf_counter()
    _clean_staging(folder)
    aot._LOADED = {}  # this process runs numba's kernels, never a module it may find
    for kernel in jit.REGISTRY.values():
        kernel._aot = ()
    aot._REQUESTED = True  # and starts no other build
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=folder))
    (staging / "aot").mkdir()
    try:
        logger.info("running the simulations with numba's kernels (compiling what is not cached)")
        expected = exercise()
        forms, skipped = _typed_forms()
        if not forms:
            raise BuildError("no kernel was compiled by the workload")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numba.pycc's deprecation notice
            from numba.pycc import CC

            logger.info("compiling %d typed kernels ahead of time", len(forms))
            t1 = time.perf_counter()
            try:
                cc = CC(aot.module_name())  # probes the C compiler
                cc.output_dir = str(staging / "aot")
                cc.target_cpu = "host"
                cc.verbose = False
                for _name, symbol, py_func, signature, _descs in forms:
                    cc.export(symbol, signature)(py_func)
                cc.compile()
            except Exception as exc:  # noqa: BLE001 - a compiler failure of any kind
                raise BuildError(f"numba's ahead-of-time compilation failed: {exc}") from exc
            compile_seconds = time.perf_counter() - t1
        kernels: dict[str, list[list[Any]]] = {}
        for name, symbol, _f, _s, descs in forms:
            kernels.setdefault(name, []).append([symbol, descs])
        manifest = {
            "key": aot.key(),
            "module": aot.module_name(),
            "built_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "build_seconds": None,
            "compile_seconds": round(compile_seconds, 2),
            "kernels": kernels,
            "skipped": skipped,
            "python": sys.executable,
        }
        staged_module = staging / "aot" / aot.module_path().name
        if not staged_module.is_file():
            raise BuildError(f"the compiler wrote no {staged_module.name}")
        manifest["sha256"] = aot.file_digest(staged_module)
        _write_atomic(staging / "aot" / aot.manifest_path().name, manifest)
        if verify:
            logger.info("checking the module against numba's kernels in a new process")
            _verify(staging, expected)
        manifest["build_seconds"] = round(time.perf_counter() - t0, 2)
        os.replace(staged_module, aot.module_path())
        _write_atomic(aot.manifest_path(), manifest)
        seconds = time.perf_counter() - t0
        logger.info(
            "ahead-of-time kernels built in %.0f s (%.0f s compiling): %s",
            seconds,
            compile_seconds,
            aot.module_path(),
        )
        return BuildReport(
            aot.module_path(),
            {k: len(v) for k, v in kernels.items()},
            seconds,
            compile_seconds,
            skipped,
        )
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _write_atomic(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1), encoding="utf-8")
    os.replace(tmp, path)


# ---------------------------------------------------------------------------- entry point
def _verify_main() -> int:
    """In the checking process: the workload on the staged module only."""
    aot._REQUESTED = True  # a kernel that falls back to numba must not start a build
    fallbacks: list[str] = []
    original = jit.Kernel.dispatcher.fget

    def watched(self: jit.Kernel) -> Any:
        if self.cache and self.name not in fallbacks:
            fallbacks.append(self.name)
        return original(self)

    jit.Kernel.dispatcher = property(watched)  # type: ignore[assignment]
    digest = exercise()
    sys.stdout.write(
        json.dumps(
            {
                "digest": digest,
                "loaded": aot.loaded(),
                "numba": "numba" in sys.modules,
                "fallbacks": fallbacks,
            }
        )
        + "\n"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m ogdenfit.integrate.aot_build [--background | --verify] [--force]``."""
    parser = argparse.ArgumentParser(prog="python -m ogdenfit.integrate.aot_build")
    parser.add_argument("--background", action="store_true", help="lowest priority, quiet")
    parser.add_argument("--verify", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--force", action="store_true", help="rebuild")
    args = parser.parse_args(argv)
    if args.verify:
        return _verify_main()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    if args.background and hasattr(os, "nice"):
        try:
            os.nice(19)
        except OSError:  # pragma: no cover
            pass
    try:
        build(force=args.force)
    except BuildError as exc:
        logger.error("%s", exc)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
