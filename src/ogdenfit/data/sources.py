"""Where data came from: the files read, their hashes and their provenance comments."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["SourceInfo", "sources_from_meta"]


@dataclass(frozen=True)
class SourceInfo:
    """One source of a data object.

    Attributes
    ----------
    name : str
        File path as given (or ``"<DataFrame>"``, or ``"ogdenfit:<dataset>"`` for bundled data).
    sha256 : str or None
        SHA-256 hex digest of the file's bytes (None for a DataFrame).
    comments : tuple of str
        The file's provenance comment lines (``#`` lines above the header).
    """

    name: str
    sha256: str | None
    comments: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "sha256": self.sha256, "comments": list(self.comments)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SourceInfo:
        return cls(str(d.get("name", "")), d.get("sha256"), tuple(d.get("comments", ())))


def sources_from_meta(meta: Mapping[str, Any] | None) -> tuple[SourceInfo, ...]:
    """Sources recorded in an ``ogdenfit-meta`` block (the files the written data came from)."""
    if not meta:
        return ()
    items: Iterable[Mapping[str, Any]] = meta.get("sources", ()) or ()
    return tuple(SourceInfo.from_dict(d) for d in items if isinstance(d, Mapping))
