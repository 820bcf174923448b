"""Write tidy frames as CSV with units in the headers and metadata in a comment line, atomically."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ogdenfit._version import __version__
from ogdenfit.core.atomic import overwritten_input, write_text_atomic
from ogdenfit.data.sources import SourceInfo
from ogdenfit.data.table import META_PREFIX

__all__ = ["write_csv", "refuse_overwrite"]


def refuse_overwrite(path: str | os.PathLike[str], sources: Sequence[SourceInfo]) -> None:
    """Raise ``ValueError`` if ``path`` is one of the files the data were read from."""
    hit = overwritten_input(path, [s.name for s in sources])
    if hit is not None:
        raise ValueError(f"refusing to overwrite the input file {str(hit)!r}")


def write_csv(
    path: str | os.PathLike[str],
    frame: pd.DataFrame,
    headers: Mapping[str, str],
    *,
    title: str,
    meta: Mapping[str, Any],
    sources: Sequence[SourceInfo] = (),
) -> Path:
    """Write ``frame`` to ``path`` (temp file + ``os.replace``), renaming columns to ``headers``.

    Floats are written with full (round-trip) precision. The first lines are ``#`` comments:
    a title, one ``source:`` line per source (name and SHA-256), and
    ``# ogdenfit-meta: {json}`` with ``meta``. A path that is one of the ``sources`` is refused
    (inputs are never overwritten).

    Returns
    -------
    pathlib.Path
        The written path.

    Raises
    ------
    ValueError
        If ``path`` is one of the sources.
    """
    refuse_overwrite(path, sources)
    comments = [f"source: {s.name} (sha256 {s.sha256})" for s in sources]
    path = Path(path)
    out = frame.rename(columns=dict(headers))
    lines = [f"# {title} (written by ogdenfit {__version__})"]
    lines += [f"# {c}" for c in comments]
    lines.append(f"# {META_PREFIX} {json.dumps(dict(meta), sort_keys=True)}")
    body = out.to_csv(index=False, lineterminator="\n")
    return write_text_atomic(path, "\n".join(lines) + "\n" + body, newline="")
