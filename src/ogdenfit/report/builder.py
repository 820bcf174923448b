"""Render a scene run into one self-contained HTML file and write it atomically."""

from __future__ import annotations

import datetime
import html.parser
import logging
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Protocol

from ogdenfit._version import __version__
from ogdenfit.core.atomic import overwritten_input, write_text_atomic
from ogdenfit.report.sections import Section

__all__ = [
    "render",
    "write_report",
    "check_output",
    "environment",
    "external_references",
    "OutputError",
]

logger = logging.getLogger(__name__)


class OutputError(ValueError):
    """The report cannot be written where asked (it would overwrite an input, ...)."""


def environment() -> Any:
    """The Jinja2 environment of the report templates (strict: undefined names fail)."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("ogdenfit.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["seconds"] = _seconds
    return env


def _seconds(value: float) -> str:
    v = float(value)
    if v < 1.0:
        return f"{v * 1e3:.0f} ms"
    if v < 120:
        return f"{v:.1f} s"
    return f"{v / 60:.1f} min"


class Run(Protocol):
    """What a report is rendered from; a :class:`ogdenfit.pipeline.runner.RunResult` is one.

    ``scene`` has the scene's ``title``, ``description`` and provenance fields the templates
    show; ``sections`` are the stages' sections in run order.
    """

    scene: Any
    sections: Sequence[Section]
    started: datetime.datetime
    elapsed: float


def render(run: Run) -> str:
    """The report of ``run`` as one HTML document (figures embedded, styles inline, no
    scripts, no external URLs)."""
    env = environment()
    css = env.loader.get_source(env, "style.css")[0]
    template = env.get_template("base.html.j2")
    scene = run.scene
    document = template.render(
        scene=scene,
        sections=run.sections,
        run=run,
        css=css,
        version=__version__,
        started=run.started.replace(microsecond=0).isoformat().replace("+00:00", " UTC"),
    )
    problems = external_references(document)
    if problems:  # a template or figure bug: never hand out a report that phones home
        raise RuntimeError(f"the report is not self-contained: {'; '.join(problems[:5])}")
    return document


#: attributes whose value a browser fetches (or, for ``action``, sends to)
_URL_ATTRIBUTES = frozenset(
    {
        "src",
        "href",
        "xlink:href",
        "srcset",
        "data",
        "action",
        "formaction",
        "poster",
        "background",
        "manifest",
        "ping",
        "cite",
    }
)
#: elements that run code or embed other documents
_ACTIVE_TAGS = frozenset({"script", "iframe", "frame", "object", "embed", "applet", "base"})
_CSS_URL = re.compile(r"url\(\s*(?!['\"]?(?:data:|#))", re.IGNORECASE)


class _References(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.found: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag in _ACTIVE_TAGS:
            self.found.append(f"<{tag}> element")
        self._in_style = tag == "style"
        for key, value in attrs:
            value = (value or "").strip()
            if key.startswith("on"):
                self.found.append(f"<{tag} {key}=...> event handler (JavaScript)")
            elif key in _URL_ATTRIBUTES and value and not value.startswith(("data:", "#")):
                self.found.append(f"<{tag} {key}={value[:80]!r}>")
            elif key == "style":
                self._css(value, f"<{tag} style>")
            elif key == "http-equiv" and value.lower() == "refresh":
                self.found.append(f"<{tag} http-equiv=refresh>")

    def handle_endtag(self, tag: str) -> None:
        if tag == "style":
            self._in_style = False

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self._css(data, "<style>")

    def _css(self, css: str, where: str) -> None:
        if _CSS_URL.search(css):
            self.found.append(f"{where}: url() that is not a data: URI")
        if "@import" in css.lower():
            self.found.append(f"{where}: @import")


def external_references(document: str) -> list[str]:
    """What in an HTML ``document`` would make a browser fetch or run something.

    Scripts, frames and objects, event-handler attributes, URLs that are not ``data:`` URIs
    or ``#fragments`` (in ``src``, ``href``, ``srcset``, ...: stylesheet links too), CSS
    ``url()`` and ``@import``, and meta refreshes. A self-contained report gives ``[]``.
    """
    parser = _References()
    parser.feed(document)
    parser.close()
    return parser.found


def check_output(path: str | Path, protect: Iterable[Path] = ()) -> Path:
    """The resolved report path, checked before any work is done.

    Raises
    ------
    OutputError
        When ``path`` is one of the ``protect`` files (the scene's inputs), an existing
        directory, or lies below a file.
    """
    resolved = Path(path).expanduser().resolve()
    if overwritten_input(resolved, protect) is not None:
        raise OutputError(f"--out {path}: refusing to overwrite an input of the scene")
    if resolved.is_dir():
        raise OutputError(f"--out {path}: is a directory; give a file name such as report.html")
    blocking = next((p for p in resolved.parents if p.exists() and not p.is_dir()), None)
    if blocking is not None:
        raise OutputError(f"--out {path}: {blocking} is a file, not a folder")
    return resolved


def write_report(html: str, path: str | Path, protect: Iterable[Path] = ()) -> Path:
    """Write ``html`` to ``path`` atomically (temporary file + ``os.replace``).

    The parent directory is created. The report never replaces one of the ``protect`` files
    (the scene's inputs).

    Raises
    ------
    OutputError
        When ``path`` is one of the protected inputs, an existing directory, or a place
        that cannot be written (its folder cannot be made, no permission).
    """
    resolved = check_output(path, protect)
    try:
        write_text_atomic(resolved, html, newline="\n", mkdir=True)
    except OSError as exc:  # a file where a folder should be, no permission, ...
        raise OutputError(f"--out {path}: cannot write there: {exc.strerror or exc}") from None
    logger.info("report written to %s (%d kB)", resolved, len(html.encode()) // 1024)
    return resolved
