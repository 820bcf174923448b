"""``ogdenfit compile``: status, refusal when off, and the build's report (the build itself
is tests/integrate/test_aot_build.py)."""

import json

import pytest

from ogdenfit.cli import main
from ogdenfit.integrate import aot


@pytest.fixture
def cache(monkeypatch, tmp_path):
    monkeypatch.setenv("OGDENFIT_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("OGDENFIT_AOT", raising=False)
    monkeypatch.setattr(aot, "_LOADED", None)
    monkeypatch.setattr(aot, "_MODULE", None)
    return tmp_path / "aot"


def test_status_says_not_built_and_where_it_would_be(cache, capsys):
    assert main(["compile", "--status"]) == 0
    out = capsys.readouterr().out
    assert "ahead-of-time kernels: not built" in out
    assert str(cache) in out and aot.module_name() in out
    assert "can build here:" in out


def test_status_as_json(cache, capsys):
    assert main(["compile", "--status", "--json"]) == 0
    status = json.loads(capsys.readouterr().out)
    assert status["built"] is False and status["key"] == aot.key()
    assert status["folder"] == str(cache)


def test_status_reports_a_built_module(cache, capsys):
    cache.mkdir(parents=True)
    aot.module_path().write_bytes(b"x")
    manifest = {"key": aot.key(), "built_at": "2026-12-24T04:00:00", "build_seconds": 21.5,
                "kernels": {"a": [], "b": []},
                "sha256": aot.file_digest(aot.module_path())}  # fmt: skip
    aot.manifest_path().write_text(json.dumps(manifest))
    assert main(["compile", "--status"]) == 0
    out = capsys.readouterr().out
    assert "ahead-of-time kernels: built" in out and "in 21.5 s" in out and "kernels: 2" in out


def test_compile_refuses_when_turned_off(cache, monkeypatch, capsys):
    monkeypatch.setenv("OGDENFIT_AOT", "0")
    assert main(["compile"]) == 1
    out = capsys.readouterr().out
    assert "OGDENFIT_AOT=0" in out and "unset it" in out
    assert not cache.exists()  # nothing written


def test_compile_says_why_it_cannot_build(cache, monkeypatch, capsys):
    monkeypatch.setattr(aot, "compiler_problem", lambda: "no C compiler (cc not found)")
    assert main(["compile"]) == 1
    assert "no C compiler (cc not found)" in capsys.readouterr().out


def test_compile_of_a_built_module_says_so(cache, capsys):
    cache.mkdir(parents=True)
    aot.module_path().write_bytes(b"x")
    sha = aot.file_digest(aot.module_path())
    aot.manifest_path().write_text(json.dumps({"key": aot.key(), "kernels": {}, "sha256": sha}))
    if aot.compiler_problem() is not None:  # pragma: no cover
        pytest.skip(aot.compiler_problem())
    assert main(["compile"]) == 0
    assert "already built" in capsys.readouterr().out


def test_status_calls_a_module_that_does_not_match_its_manifest_damaged(cache, capsys):
    cache.mkdir(parents=True)
    aot.module_path().write_bytes(b"x")
    manifest = {"key": aot.key(), "kernels": {"a": []}, "sha256": "0" * 64}
    aot.manifest_path().write_text(json.dumps(manifest))
    assert not aot.is_built()  # so compile builds it again, and a background build may start
    assert main(["compile", "--status"]) == 0
    out = capsys.readouterr().out
    assert "ahead-of-time kernels: damaged" in out and "builds it again" in out


def test_status_names_a_recent_failure_and_a_running_build(cache, capsys):
    import os

    cache.mkdir(parents=True)
    aot.failure_path().write_text("2026-12-24T05:00:00: BuildError: the compiler exploded")
    aot.lock_path().write_text(f"{os.getpid()} 0\n")
    assert main(["compile", "--status"]) == 0
    out = capsys.readouterr().out
    assert "the last build failed: 2026-12-24T05:00:00: BuildError: the compiler exploded" in out
    assert f"being built now by process {os.getpid()}" in out


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["compile", "--json"], "--json goes with --status"),
        (["compile", "--status", "--force"], "give one of them"),
    ],
)
def test_options_that_do_nothing_together_are_refused(cache, capsys, argv, said):
    assert main(argv) == 2
    assert said in capsys.readouterr().err


def test_compile_refuses_when_numba_kernels_are_off(cache, monkeypatch, capsys):
    monkeypatch.setenv("OGDENFIT_JIT", "0")
    assert main(["compile"]) == 1
    assert "OGDENFIT_JIT=0" in capsys.readouterr().out


def test_a_cache_folder_that_is_a_file_is_named(monkeypatch, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("OGDENFIT_CACHE_DIR", str(blocker))
    monkeypatch.delenv("OGDENFIT_AOT", raising=False)
    if aot.compiler_problem() is not None:  # pragma: no cover
        pytest.skip(aot.compiler_problem())
    assert main(["compile"]) == 1
    out = capsys.readouterr().out
    assert "cannot write the cache folder" in out and str(blocker) in out
