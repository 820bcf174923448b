"""Self-contained HTML reports: Jinja2 templates, inline CSS, embedded figures.

:func:`~ogdenfit.report.builder.render` turns a scene run into one HTML string;
:func:`~ogdenfit.report.builder.write_report` writes it atomically. Jinja2 and matplotlib are
imported only when a report is built.
"""

from __future__ import annotations

__all__ = ["render", "write_report"]


def __getattr__(name: str):  # noqa: ANN202 - lazy re-export
    if name in __all__:
        from ogdenfit.report import builder

        return getattr(builder, name)
    raise AttributeError(f"module 'ogdenfit.report' has no attribute {name!r}")
