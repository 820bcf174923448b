"""Atomic writes: the mode a plain open() gives, and nothing lost when a write fails."""

from __future__ import annotations

import os
import stat

import pytest

from ogdenfit import _format


def test_atomic_write_gives_the_usual_file_mode(tmp_path):
    target = tmp_path / "out.csv"
    _format.write_text_atomic(target, "a,b\n")
    expected = 0o666 & ~_format.current_umask()
    assert stat.S_IMODE(os.stat(target).st_mode) == expected
    assert target.read_text() == "a,b\n"


def test_failed_atomic_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "model.json"
    target.write_text("old")

    def refuse(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(_format.os, "replace", refuse)
    with pytest.raises(OSError, match="disk full"):
        _format.write_bytes_atomic(target, b"new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["model.json"]
