"""Griffe extension: reST simple tables in docstrings become Markdown tables.

Some numpydoc docstrings hold reST *simple tables* (columns under runs of ``=``)::

    =====  =========
    mode   exponents
    =====  =========
    a      (1, 2)
    =====  =========

Markdown does not know them, so they would render as a paragraph of ``=`` signs. This
extension rewrites each one, before the docstring is parsed, into a Markdown table with the
same cells; a row whose first cell is empty continues the row above it, as in reST.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

BORDER = re.compile(r"^(?P<indent>[ \t]*)=+(?:[ \t]+=+)+[ \t]*$")


def _objects(obj: griffe.Object):
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(member)


def _spans(border: str) -> list[tuple[int, int]]:
    return [m.span() for m in re.finditer(r"=+", border)]


def _cells(line: str, spans: list[tuple[int, int]]) -> list[str]:
    cells = []
    for i, (start, _) in enumerate(spans):
        stop = spans[i + 1][0] if i + 1 < len(spans) else len(line)
        cells.append(line[start:stop].strip())
    return cells


CODE = re.compile(r"(``.+?``|`[^`]+`)")


def _escape(cell: str) -> str:
    # a pipe separates cells, except inside a code span (the Markdown table reader skips those)
    parts = CODE.split(cell)
    return "".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(_escape(c) for c in cells) + " |"


def convert(text: str) -> str:
    """``text`` with every reST simple table replaced by a Markdown table."""
    lines = text.split("\n")
    out: list[str] = []
    i = 0
    while i < len(lines):
        match = BORDER.match(lines[i])
        if not match:
            out.append(lines[i])
            i += 1
            continue
        indent, spans = match["indent"], _spans(lines[i])
        borders = [i]
        j = i + 1
        while j < len(lines) and lines[j].strip():
            if BORDER.match(lines[j]) and _spans(lines[j]) == spans:
                borders.append(j)
            j += 1
        if len(borders) < 2 or borders[-1] != j - 1:
            out.append(lines[i])  # not a table after all
            i += 1
            continue
        rows: list[list[str]] = []
        header_end = borders[1] if len(borders) >= 3 else None
        header: list[str] | None = None
        for k in range(i + 1, j - 1):
            if k in borders:
                continue
            cells = _cells(lines[k], spans)
            if rows and not cells[0] and (header_end is None or k > header_end):
                rows[-1] = [f"{a} {b}".strip() for a, b in zip(rows[-1], cells, strict=True)]
            else:
                rows.append(cells)
            if header_end is not None and k < header_end:
                header = rows.pop()
        if header is None and rows:
            header = rows.pop(0)
        if header is None:
            out.append(lines[i])
            i += 1
            continue
        if out and out[-1].strip():
            out.append("")
        out.append(indent + _row(header))
        out.append(indent + "|" + "---|" * len(spans))
        out += [indent + _row(r) for r in rows]
        i = j
    return "\n".join(out)


class RstTables(griffe.Extension):
    """Rewrite reST simple tables in every docstring of a loaded package."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        for obj in _objects(pkg):
            if obj.docstring is not None and "==" in obj.docstring.value:
                obj.docstring.value = convert(obj.docstring.value)
