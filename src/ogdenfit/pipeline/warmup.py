"""Compile the simulator ahead, on the second core, during a scene's first run.

The chain simulator's kernels are compiled by numba on their first call and cached on disk
(``cache=True``): the first ``ogdenfit run`` after installing spends most of its ``simulate``
stage compiling (about 30 s on a 2-core machine, against 2 s once cached). When a scene has
a ``simulate`` stage after slower stages (``sample``), numba's cache holds no kernel yet and
the machine has a free second core, :func:`start` launches a second Python process that runs the
scene's ``data``, ``calibrate``, ``chamber`` and ``simulate`` stages alone, with the scene's
quick budgets (one least-squares start) -- the same code path, so the same kernels -- and
exits, filling the cache while the first process calibrates
and samples. The first process then loads the compiled kernels instead of compiling them
(numba writes each cache file whole, by renaming, so a kernel is either loaded or compiled
again, never half read). Nothing the second process computes is used; its output is
discarded. The simulate stage waits for it (:func:`wait`, at most :data:`WAIT` s) rather than
compile the same kernels a second time beside it, and :func:`stop` ends it (by its id) when
the run ends.

It starts only where the second core is free: the one-minute load average below
``cpu_count - 1`` (on a shared, busy machine the second process slowed the sampling more than
it saved: 65.9 s against 42.6 s without it, in one pair of first runs at load 6). Set
``OGDENFIT_WARMUP=0`` to turn it off, ``OGDENFIT_WARMUP=1`` to start it whatever the load.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import time
from pathlib import Path

from ogdenfit.pipeline.scene import Scene

__all__ = ["cache_is_cold", "core_is_free", "start", "stop", "wait", "STAGES"]

logger = logging.getLogger(__name__)

#: the stages the second process runs (the simulate stage and what it needs)
STAGES = ("data", "calibrate", "chamber", "simulate")
#: stages worth overlapping with (a warm-up only pays when they come before ``simulate``)
SLOW = ("sample",)
ENV = "OGDENFIT_WARMUP"
#: longest wait for the warm-up before the simulate stage, s
WAIT = 120.0


#: the second process: the scene's :data:`STAGES` only, output and results discarded
_CHILD = (
    "import dataclasses, json, logging, sys\n"
    "logging.disable(logging.CRITICAL)\n"
    "from ogdenfit.pipeline.runner import run_scene\n"
    "from ogdenfit.pipeline.scene_loader import load_scene\n"
    "scene = load_scene(sys.argv[1], json.loads(sys.argv[2]) or None, quick=True)\n"
    "keep = sys.argv[3].split(',')\n"
    "configs = {k: v for k, v in scene.configs.items() if k in keep}\n"
    "run_scene(dataclasses.replace(scene, configs=configs))\n"
)


def cache_is_cold() -> bool:
    """True when numba's cache holds no kernel of the simulator (a first run) and no
    ahead-of-time module is built (:mod:`ogdenfit.integrate.aot`)."""
    from ogdenfit.integrate import aot

    if aot.enabled() and aot.is_built():
        return False
    simulation = Path(__file__).resolve().parents[1] / "simulation"
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    if user_dir:  # numba then keeps every cache under it, in folders named after the sources
        root = Path(user_dir)
        return not root.is_dir() or not any(root.rglob("*.nbi"))
    return not any((simulation / "__pycache__").glob("*.nbi"))


def core_is_free() -> bool:
    """True when the one-minute load average leaves a core idle (always False on one core)."""
    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # pragma: no cover - no load average (Windows)
        return cores >= 2
    return cores >= 2 and load < cores - 1


def _wanted(scene: Scene) -> bool:
    names = list(scene.configs)
    setting = os.environ.get(ENV, "auto")
    if setting == "0" or "simulate" not in names:
        return False
    if scene.source is None or not any(s in names for s in SLOW):
        return False
    if names.index("simulate") < min(names.index(s) for s in SLOW if s in names):
        return False
    if setting != "1" and not core_is_free():
        return False
    return cache_is_cold()


def start(scene: Scene) -> subprocess.Popen[bytes] | None:
    """Start the warm-up process for ``scene`` when it pays (see the module); else None."""
    try:
        if not _wanted(scene):
            return None
        overrides = json.dumps(dict(scene.overrides))
    except (TypeError, ValueError, AttributeError):
        return None
    entry = _CHILD
    env = dict(os.environ, **{ENV: "0"})  # the warm-up never starts another
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", entry, str(scene.source), overrides, ",".join(STAGES)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
    except OSError:  # pragma: no cover - no second process: compile in this one
        return None
    logger.info("numba cache empty: compiling the simulator in process %d meanwhile", proc.pid)
    return proc


def wait(proc: subprocess.Popen[bytes] | None, timeout: float = WAIT) -> None:
    """Wait (at most ``timeout`` s) for the warm-up to finish: it is already compiling what
    the simulate stage would otherwise compile again, at the same time, on the same cores."""
    if proc is None or proc.poll() is not None:
        return
    t = time.perf_counter()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        return
    logger.info("waited %.1f s for the compiled simulator", time.perf_counter() - t)


def stop(proc: subprocess.Popen[bytes] | None) -> None:
    """End the warm-up process ``proc`` (if still running) and reap it."""
    if proc is None:
        return
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:  # pragma: no cover
            proc.kill()
            proc.wait()
