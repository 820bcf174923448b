"""Atomic writes: the mode a plain open() gives, and nothing lost when a write fails."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from ogdenfit.core import atomic


def test_atomic_write_gives_the_usual_file_mode(tmp_path):
    target = tmp_path / "out.csv"
    atomic.write_text_atomic(target, "a,b\n")
    expected = 0o666 & ~atomic.current_umask()
    assert stat.S_IMODE(os.stat(target).st_mode) == expected
    assert target.read_text() == "a,b\n"


def test_failed_atomic_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "model.json"
    target.write_text("old")

    def refuse(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", refuse)
    with pytest.raises(OSError, match="disk full"):
        atomic.write_bytes_atomic(target, b"new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["model.json"]


def test_overwritten_input_compares_resolved_paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    data = tmp_path / "data.csv"
    data.write_text("x\n")
    assert atomic.overwritten_input("data.csv", [None, tmp_path / "other.csv", data]) == data
    assert atomic.overwritten_input("sub/../data.csv", ["./data.csv"]) == Path("./data.csv")
    assert atomic.overwritten_input("out.csv", [data, None]) is None
    assert atomic.overwritten_input("data.csv", []) is None
