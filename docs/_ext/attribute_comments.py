"""Griffe extension: ``#:`` comments above an attribute are its docstring.

The package documents its constants the Sphinx way, with ``#:`` comment lines right above the
assignment::

    #: the sphere has limit points iff c01/c10 < this (about 0.2144)
    BISTABILITY_RATIO = ...

griffe reads docstrings placed *below* an assignment only, so without this extension those
constants would have no docstring and stay off the API pages. An attribute that already has a
docstring keeps it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import griffe


def _objects(obj: griffe.Object):
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(member)


class AttributeComments(griffe.Extension):
    """Give each attribute without a docstring the ``#:`` lines above it."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        for obj in _objects(pkg):
            if not obj.is_attribute or obj.docstring is not None or not obj.lineno:
                continue
            path = obj.filepath
            if not isinstance(path, Path):
                continue
            try:
                lines = loader.lines_collection[path]
            except KeyError:
                lines = path.read_text(encoding="utf-8").splitlines()
            comment: list[str] = []
            i = obj.lineno - 2  # the line above the assignment, 0-based
            while i >= 0 and lines[i].lstrip().startswith("#:"):
                comment.insert(0, lines[i].lstrip()[2:].strip())
                i -= 1
            if comment:
                obj.docstring = griffe.Docstring(
                    "\n".join(comment),
                    lineno=i + 2,
                    endlineno=obj.lineno - 1,
                    parent=obj,
                    parser=loader.docstring_parser,
                    parser_options=loader.docstring_options,
                )
