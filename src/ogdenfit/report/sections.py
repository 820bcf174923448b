"""What a stage hands to the report: sections of figures, tables and facts, and the
number formatting they are written with.

Light: numpy only (no matplotlib, no Jinja2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Figure:
    """One embedded figure.

    Attributes
    ----------
    key : str
        Identifier, unique within its section (used as the HTML id suffix).
    caption : str
        Text under the figure.
    alt : str
        Alternative text of the image.
    mime : str
        ``"image/png"`` (``payload`` is base64) or ``"image/svg+xml"`` (``payload`` is the
        SVG markup).
    payload : str
        The encoded image.
    width, height : int
        Size in CSS pixels.
    """

    key: str
    caption: str
    alt: str
    mime: str
    payload: str
    width: int
    height: int

    @property
    def data_uri(self) -> str:
        """``data:`` URI of a PNG figure (the report's ``<img src>``)."""
        return f"data:{self.mime};base64,{self.payload}"

    @property
    def is_svg(self) -> bool:
        """Whether the figure is inline SVG."""
        return self.mime == "image/svg+xml"


@dataclass(frozen=True)
class Table:
    """A table of already formatted cells.

    Attributes
    ----------
    key : str
        Identifier within its section.
    caption : str
        Shown above the table.
    columns : tuple of str
        Header cells.
    rows : tuple of tuple of str
        Body cells, one tuple per row.
    note : str
        Optional line under the table.
    """

    key: str
    caption: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "columns", tuple(str(c) for c in self.columns))
        object.__setattr__(self, "rows", tuple(tuple(str(c) for c in r) for r in self.rows))
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ValueError(
                    f"table {self.key!r}: row {i} has {len(row)} cells, expected "
                    f"{len(self.columns)}"
                )


@dataclass(frozen=True)
class Section:
    """What a stage contributes to the report (and to later stages).

    Attributes
    ----------
    stage : str
        The stage's name (also its template partial ``sections/<stage>.html.j2``).
    title : str
        Section heading.
    summary : str
        A short paragraph at the top of the section (plain text).
    figures, tables : tuple
        :class:`Figure` and :class:`Table` records, in display order.
    notes : tuple of str
        Warnings and caveats, shown in a highlighted box.
    facts : tuple of (str, str)
        Key/value lines shown as a definition list.
    extra : mapping
        Anything else the stage's template partial uses.
    value : object
        The scientific result handed to later stages (not rendered).
    provenance : mapping
        Seeds, settings and data hashes this stage used (shown in the provenance section).
    elapsed : float
        Wall time of the stage in seconds (set by the runner).
    """

    stage: str
    title: str
    summary: str = ""
    figures: tuple[Figure, ...] = ()
    tables: tuple[Table, ...] = ()
    notes: tuple[str, ...] = ()
    facts: tuple[tuple[str, str], ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)
    value: Any = None
    provenance: Mapping[str, Any] = field(default_factory=dict)
    elapsed: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "figures", tuple(self.figures))
        object.__setattr__(self, "tables", tuple(self.tables))
        object.__setattr__(self, "notes", tuple(self.notes))
        object.__setattr__(self, "facts", tuple((str(k), str(v)) for k, v in self.facts))
        object.__setattr__(self, "extra", MappingProxyType(dict(self.extra)))
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))

    @property
    def anchor(self) -> str:
        """HTML id of the section."""
        return f"section-{self.stage}"

    @property
    def template(self) -> str:
        """Template partial rendering this section."""
        return f"sections/{self.stage}.html.j2"


# ---------------------------------------------------------------------------- formatting
def fmt(value: float | None, digits: int = 4, unit: str = "") -> str:
    """A number with ``digits`` significant digits (``"–"`` for None/NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    v = float(value)
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    text = f"{v:.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}×10{_sup(int(exp))}"
    text = text.replace("-", "−")
    return f"{text} {unit}".rstrip()


def fmt_pm(value: float, err: float | None, unit: str = "", digits: int = 2) -> str:
    """``value ± err`` with ``err`` to ``digits`` significant digits and value to match."""
    if err is None or not math.isfinite(float(err)) or float(err) <= 0:
        return fmt(value, 5, unit)
    v, e = float(value), float(err)
    if v != 0 and e < 1e-6 * abs(v):  # an error far below the shown digits: both short
        return f"{fmt(v, 7)} ± {fmt(e, 1)} {unit}".rstrip()
    scale = 10 ** (math.floor(math.log10(abs(v))) if v != 0 else 0)
    if abs(scale) >= 1e4 or abs(scale) <= 1e-3:
        exp = int(math.log10(scale))
        v_s, e_s = v / 10**exp, e / 10**exp
        decimals = max(0, digits - 1 - math.floor(math.log10(e_s)))
        text = f"({v_s:.{decimals}f} ± {e_s:.{decimals}f})×10{_sup(exp)}"
    else:
        decimals = max(0, digits - 1 - math.floor(math.log10(e)))
        text = f"{v:.{decimals}f} ± {e:.{decimals}f}"
    return f"{text.replace('-', '−')} {unit}".rstrip()


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _sup(exponent: int) -> str:
    return str(exponent).translate(_SUPERSCRIPT)


def pairs(mapping: Mapping[str, Any] | Sequence[tuple[str, Any]]) -> tuple[tuple[str, str], ...]:
    """Facts from a mapping or pair list, values as strings."""
    items = mapping.items() if isinstance(mapping, Mapping) else mapping
    return tuple((str(k), str(v)) for k, v in items)
