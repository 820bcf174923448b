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
                "kernels": {"a": [], "b": []}}  # fmt: skip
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
    aot.manifest_path().write_text(json.dumps({"key": aot.key(), "kernels": {}}))
    if aot.compiler_problem() is not None:  # pragma: no cover
        pytest.skip(aot.compiler_problem())
    assert main(["compile"]) == 0
    assert "already built" in capsys.readouterr().out
