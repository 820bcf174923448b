"""Safe file writes: a reader never sees half a file, a failed write leaves the old one, and
an output never replaces an input.

:func:`write_text_atomic` and :func:`write_bytes_atomic` write through a temporary file in the
target's directory, ``fsync`` it and ``os.replace`` it over the target; the file gets the
usual mode (``0666 & ~umask``). :func:`overwritten_input` says which input an output path
would replace (the callers refuse it in their own words).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any


def overwritten_input(
    path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str] | None]
) -> Path | None:
    """The first of ``inputs`` that is the file ``path`` names, or None.

    Paths are compared resolved (``./m.json`` and ``m.json`` are one file; ``~`` is
    expanded); ``None`` entries and inputs that cannot be resolved are skipped.
    """
    target = Path(path).expanduser().resolve()
    for p in inputs:
        if p is None:
            continue
        try:
            if Path(p).expanduser().resolve() == target:
                return Path(p)
        except OSError:  # e.g. a symlink loop: not the target
            continue
    return None


def current_umask() -> int:
    """The process's file-creation mask (read without changing it for good)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_atomic(
    path: str | os.PathLike[str], mode: str, content: Any, mkdir: bool, **kw: Any
) -> Path:
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if mkdir:
        directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, mode, **kw) as fh:
            fh.write(content)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes, *, mkdir: bool = False) -> Path:
    """Write ``data`` to ``path`` like :func:`write_text_atomic` (binary files, e.g. ``.npz``)."""
    return _write_atomic(path, "wb", data, mkdir)


def write_text_atomic(
    path: str | os.PathLike[str], text: str, *, newline: str | None = None, mkdir: bool = False
) -> Path:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file in the same folder + ``os.replace``.

    Parameters
    ----------
    path : path
        Target file.
    text : str
        Content.
    newline : str, optional
        As for :func:`open` (``""`` writes line endings unchanged).
    mkdir : bool
        Create missing parent folders first.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    return _write_atomic(path, "w", text, mkdir, encoding="utf-8", newline=newline)
