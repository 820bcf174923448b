"""Routing to ahead-of-time kernels: argument checks against numba's own typing, the cache
folder, the module's key, loading failures, the build lock and when a build starts."""

import json
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

from ogdenfit.integrate import aot

numba = pytest.importorskip("numba")
from ogdenfit.integrate.aot_build import describe  # noqa: E402  (imports numba's types)

SRC = Path(aot.__file__).resolve().parents[1]


def _values():
    """Arguments of every kind a kernel may be handed (and some it must never get)."""
    base = np.arange(12.0).reshape(3, 4)
    ro = np.arange(3.0)
    ro.setflags(write=False)
    raw = np.zeros(8 * 5 + 1, dtype=np.uint8)
    misaligned = np.frombuffer(raw.data, dtype=np.float64, count=5, offset=1)
    return {
        "float": 1.5,
        "np.float64": np.float64(2.0),
        "np.float32": np.float32(2.0),
        "int": 3,
        "np.int64": np.int64(3),
        "np.int32": np.int32(3),
        "bool": True,
        "np.bool_": np.bool_(False),
        "str": "x",
        "None": None,
        "list": [1.0, 2.0],
        "f8 1-d": np.arange(4.0),
        "f8 2-d C": base,
        "f8 2-d F": np.asfortranarray(base),
        "f8 2-d strided": base[:, ::2],
        "f8 1-d strided": np.arange(8.0)[::2],
        "f8 0-d": np.array(1.0),
        "f4 1-d": np.arange(4, dtype=np.float32),
        "i8 1-d": np.arange(4),
        "i4 1-d": np.arange(4, dtype=np.int32),
        "b1 1-d": np.array([True, False]),
        "f8 read-only": ro,
        "f8 misaligned": misaligned,
        "f8 big-endian": np.arange(3.0).astype(">f8"),
        "f8 matrix": np.asmatrix(base),
    }


DESCRIPTORS = ["f8", "i8", "b1", "f8[C1]", "f8[C2]", "f8[F2]", "f8[A2]", "f8[A1]", "i8[C1]",
               "b1[C1]", "f8[C0]"]  # fmt: skip


@pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")  # np.asmatrix
@pytest.mark.parametrize("desc", DESCRIPTORS)
def test_checker_accepts_exactly_what_numba_types_as_the_descriptor(desc):
    # numba.typeof is the oracle: the ahead-of-time form may run only where numba's
    # dispatcher would pick the very signature it was built with, and runs wherever it would
    # (but for ndarray subclasses)
    accepts = aot.make_checker([desc])
    for label, value in _values().items():
        try:
            numba_says = describe(numba.typeof(value))
        except (ValueError, TypeError, numba.core.errors.NumbaError):  # numba cannot type it
            numba_says = None
        if accepts(value):  # never where numba would compile another specialisation
            assert numba_says == desc, (label, desc, numba_says)
        elif label != "f8 matrix":  # an ndarray subclass is left to numba's dispatcher
            assert numba_says != desc, (label, desc, numba_says)


def test_checker_counts_its_arguments_and_checks_each():
    accepts = aot.make_checker(["f8", "f8[C1]", "i8"])
    a = np.zeros(3)
    assert accepts(1.0, a, 2)
    assert not accepts(1.0, a)  # one missing
    assert not accepts(1.0, a, 2, 3)  # one too many
    assert not accepts(1, a, 2)  # an int where numba saw a float: numba would specialise
    assert not accepts(1.0, a.astype(np.float32), 2)
    with pytest.raises(ValueError, match="unknown argument descriptor"):
        aot.make_checker(["c16"])


def test_kernel_modules_are_every_module_that_compiles_kernels():
    # the module's key hashes these files: a kernel source left out could be edited without
    # the ahead-of-time module noticing
    users = set()
    for path in SRC.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        pattern = r"from ogdenfit\.integrate\.jit import|from ogdenfit\.integrate import jit"
        if re.search(pattern, text):
            rel = path.relative_to(SRC.parent).with_suffix("")
            users.add(".".join(rel.parts))
    users.discard("ogdenfit.integrate.aot_build")  # builds, compiles nothing of its own
    users.discard("ogdenfit.integrate.dense_output")  # reads jit.enabled() only
    users.discard("ogdenfit.simulation.driver")
    users.discard("ogdenfit.simulation.trajectory_analysis")
    assert users <= set(aot.KERNEL_MODULES), users - set(aot.KERNEL_MODULES)
    assert "ogdenfit.integrate.jit" in aot.KERNEL_MODULES


def test_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("OGDENFIT_CACHE_DIR", str(tmp_path / "mine"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert aot.cache_dir() == tmp_path / "mine" / "aot"
    monkeypatch.delenv("OGDENFIT_CACHE_DIR")
    assert aot.cache_dir() == tmp_path / "xdg" / "ogdenfit" / "aot"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert aot.cache_dir() == tmp_path / "home" / ".cache" / "ogdenfit" / "aot"


def test_key_is_stable_and_names_the_module():
    k = aot.key()
    assert re.fullmatch(r"[0-9a-f]{24}", k) and aot.key() == k
    assert aot.module_name() == f"ogdenfit_aot_{k}"
    assert aot.module_path().name.startswith(aot.module_name())


@pytest.fixture
def fresh_loader(monkeypatch, tmp_path):
    """aot's loader state reset, the cache in ``tmp_path``, loading on."""
    monkeypatch.setenv("OGDENFIT_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("OGDENFIT_AOT", raising=False)
    monkeypatch.setattr(aot, "_LOADED", None)
    monkeypatch.setattr(aot, "_MODULE", None)
    folder = tmp_path / "aot"
    folder.mkdir()
    return folder


def test_nothing_built_means_no_entries(fresh_loader):
    assert aot.entries("ogdenfit.integrate.dense_compiled.dense_at") == ()
    assert not aot.loaded() and not aot.is_built()


def test_off_means_no_entries_even_when_a_manifest_is_there(fresh_loader, monkeypatch):
    aot.manifest_path().write_text(json.dumps({"key": aot.key(), "kernels": {"x": []}}))
    monkeypatch.setenv("OGDENFIT_AOT", "0")
    assert aot.entries("x") == () and not aot.loaded()


def test_a_manifest_of_another_build_is_ignored(fresh_loader):
    aot.module_path().write_bytes(b"not a module")
    aot.manifest_path().write_text(json.dumps({"key": "0" * 24, "kernels": {"x": [["k0", []]]}}))
    assert aot.entries("x") == () and not aot.loaded()


def test_a_module_that_does_not_load_is_ignored_with_a_warning(fresh_loader, caplog):
    aot.module_path().write_bytes(b"\x7fELF truncated")
    digest = aot.file_digest(aot.module_path())  # as recorded: the file is what was built
    manifest = {"key": aot.key(), "sha256": digest, "kernels": {"x": [["k0", []]]}}
    aot.manifest_path().write_text(json.dumps(manifest))
    with caplog.at_level("WARNING", logger="ogdenfit.integrate.aot"):
        assert aot.entries("x") == ()
    assert "did not load" in caplog.text and str(aot.module_path()) in caplog.text


def test_an_unreadable_manifest_is_ignored_with_a_warning(fresh_loader, caplog):
    aot.manifest_path().write_text("{half a manifest")
    with caplog.at_level("WARNING", logger="ogdenfit.integrate.aot"):
        assert aot.entries("x") == ()
    assert "manifest" in caplog.text


def test_lock_is_live_only_for_a_running_recent_process(tmp_path):
    lock = tmp_path / "x.lock"
    assert not aot.lock_is_live(lock)  # no file
    lock.write_text(f"{os.getpid()} 0\n")
    assert aot.lock_is_live(lock)  # this process, just written
    old = time.time() - aot.STALE_LOCK - 10
    os.utime(lock, (old, old))
    assert not aot.lock_is_live(lock)  # left long ago
    lock.write_text("999999999 0\n")  # no such process
    assert not aot.lock_is_live(lock)
    lock.write_text("garbage")
    assert not aot.lock_is_live(lock)


@pytest.mark.parametrize(
    "situation",
    ["off", "built", "building", "failed recently", "no compiler", "start", "once per process"],
)
def test_when_the_first_jit_use_starts_a_background_build(fresh_loader, monkeypatch, situation):
    started = []
    monkeypatch.setattr(aot, "start_background_build", lambda: started.append(1))
    monkeypatch.setattr(aot, "_REQUESTED", False)
    monkeypatch.setattr(aot, "compiler_problem", lambda: None)
    if situation == "off":
        monkeypatch.setenv("OGDENFIT_AOT", "0")
    elif situation == "built":
        monkeypatch.setattr(aot, "is_built", lambda: True)
    elif situation == "building":
        aot.lock_path().write_text(f"{os.getpid()} 0\n")
    elif situation == "no compiler":
        monkeypatch.setattr(aot, "compiler_problem", lambda: "no C compiler")
    elif situation == "failed recently":
        aot.failure_path().write_text("BuildError: the compiler exploded")
    aot.jit_used("k")
    if situation == "once per process":
        aot.jit_used("k")
    assert started == ([1] if situation in ("start", "once per process") else [])


def test_compiler_problem_names_what_is_missing(monkeypatch, tmp_path):
    import shutil
    import sysconfig

    # a compiler is found (so that the check reaches the headers on any machine) ...
    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}")
    monkeypatch.delenv("CC", raising=False)
    # ... but no Python.h where the headers should be
    monkeypatch.setattr(sysconfig, "get_paths", lambda: {"include": str(tmp_path)})
    problem = aot.compiler_problem()
    assert problem is not None and "Python.h" in problem and str(tmp_path) in problem
    # and without any compiler that is what is named
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert "no C compiler" in aot.compiler_problem()


def test_compiler_problem_names_a_missing_setuptools(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec

    def find_spec(name, *args):
        return None if name == "setuptools" else real(name, *args)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    assert "setuptools" in aot.compiler_problem()


@pytest.mark.parametrize("value", ["0", "false", "No", " off "])
def test_the_usual_words_for_off_turn_it_off(monkeypatch, value):
    monkeypatch.setenv("OGDENFIT_AOT", value)
    assert not aot.enabled()
    monkeypatch.setenv("OGDENFIT_AOT", "1")
    assert aot.enabled()


def test_no_home_directory_means_no_module_and_no_crash(fresh_loader, monkeypatch):
    from pathlib import Path

    def no_home():
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.delenv("OGDENFIT_CACHE_DIR")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setattr(Path, "home", staticmethod(no_home))
    with pytest.raises(aot.NoCacheFolder, match="OGDENFIT_CACHE_DIR"):
        aot.cache_dir()
    assert aot.entries("ogdenfit.integrate.dense_compiled.dense_at") == ()
    status = aot.status()
    assert status["folder"] is None and "OGDENFIT_CACHE_DIR" in status["compiler"]
    aot.jit_used("k")  # no exception, no build


def test_a_failed_build_is_recorded_and_a_success_clears_it(fresh_loader, monkeypatch):
    from ogdenfit.integrate import aot_build

    monkeypatch.setattr(aot, "compiler_problem", lambda: None)

    def explode(folder, verify):
        raise OSError("disk full")

    monkeypatch.setattr(aot_build, "_build_locked", explode)
    with pytest.raises(aot_build.BuildError, match="the build failed: OSError: disk full"):
        aot_build.build()
    assert "disk full" in aot.recent_failure()
    assert not aot.lock_path().exists()  # the lock is released
    report = aot_build.BuildReport(aot.module_path(), {"k": 1}, 1.0, 1.0, [])
    monkeypatch.setattr(aot_build, "_build_locked", lambda folder, verify: report)
    assert aot_build.build() is report
    assert aot.recent_failure() is None


def test_build_waits_for_another_builder_and_reports_its_module(fresh_loader, monkeypatch):
    import threading

    from ogdenfit.integrate import aot_build

    monkeypatch.setattr(aot, "compiler_problem", lambda: None)
    aot.lock_path().write_text(f"{os.getpid()} 0\n")  # "another" builder: alive

    def finish():  # it installs the module and releases the lock 1.5 s later
        time.sleep(1.5)
        aot.module_path().write_bytes(b"built elsewhere")
        sha = aot.file_digest(aot.module_path())
        aot.manifest_path().write_text(json.dumps({"key": aot.key(), "sha256": sha}))
        aot.lock_path().unlink()

    threading.Thread(target=finish).start()
    report = aot_build.build(wait=30.0)
    assert report is not None and report.path == aot.module_path() and report.kernels == {}
    assert aot.is_built()


def test_staging_folders_of_killed_builds_are_removed(tmp_path):
    from ogdenfit.integrate.aot_build import _clean_staging

    old, new = tmp_path / ".staging-old", tmp_path / ".staging-new"
    for d in (old, new):
        (d / "aot").mkdir(parents=True)
    past = time.time() - 7200
    os.utime(old, (past, past))
    _clean_staging(tmp_path)
    assert not old.exists() and new.exists()  # a running build's folder is kept
