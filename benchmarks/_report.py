"""Small output helpers shared by the benchmark harnesses (atomic writes, markdown -> HTML)."""

from __future__ import annotations

import base64
import os
from pathlib import Path


def write_atomic(path: Path, data: bytes | str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(tmp, mode) as f:
        f.write(data)
    os.replace(tmp, path)


def html(md_text: str, png: bytes | None = None, title: str = "Report") -> str:
    """A self-contained HTML page from the simple markdown written here (tables, lists,
    headings, code blocks); ``png`` is embedded under the title when given."""
    import html as h

    body = []
    in_table = False
    in_pre = False
    for ln in md_text.splitlines():
        if ln.startswith("```"):
            body.append("</pre>" if in_pre else "<pre>")
            in_pre = not in_pre
            continue
        if in_pre:
            body.append(h.escape(ln))
            continue
        if ln.startswith("|"):
            cells = [c.strip() for c in ln.strip("|").split("|")]
            if all(set(c) <= set("-") for c in cells):
                continue
            if not in_table:
                body.append("<table>")
                in_table = True
                tag = "th"
            else:
                tag = "td"
            body.append(
                "<tr>" + "".join(f"<{tag}>{_inline(h.escape(c))}</{tag}>" for c in cells) + "</tr>"
            )
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if ln.startswith("#"):
            lvl = len(ln) - len(ln.lstrip("#"))
            body.append(f"<h{lvl}>{h.escape(ln.lstrip('#').strip())}</h{lvl}>")
            if lvl == 1 and png:
                b64 = base64.b64encode(png).decode()
                body.append(f'<img alt="plot" src="data:image/png;base64,{b64}">')
        elif ln.startswith("- "):
            body.append(f"<li>{_inline(h.escape(ln[2:]))}</li>")
        elif ln.strip():
            body.append(f"<p>{_inline(h.escape(ln))}</p>")
    if in_table:
        body.append("</table>")
    css = (
        "body{font-family:sans-serif;max-width:1400px;margin:auto;padding:1em}"
        "table{border-collapse:collapse;font-size:12px;margin:1em 0}"
        "td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}"
        "img{max-width:100%}pre{background:#f6f6f6;padding:1em;font-size:11px}"
    )
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{h.escape(title)}</title>"
        f"<style>{css}</style></head><body>" + "\n".join(body) + "</body></html>\n"
    )


def _inline(s: str) -> str:
    import re

    s = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", s)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", s)
