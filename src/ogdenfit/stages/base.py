"""The stage interface and the section results stages hand to the report.

A stage is a small object with a ``name``, the scene ``table`` it reads, ``configure``
(validate that table into a frozen config, before anything runs) and ``run(context)``
returning a :class:`Section`: the figures, tables and text of its report section plus the
scientific ``value`` later stages may use (a fit result, a trajectory, ...).

This module is light: it imports neither matplotlib nor any science beyond numpy.
"""

from __future__ import annotations

import contextlib
import math
import warnings
import zlib
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from ogdenfit.scene import Scene, SceneInfo, TableReader

__all__ = [
    "Figure",
    "Section",
    "Stage",
    "StageContext",
    "StageError",
    "Table",
    "fmt",
    "fmt_pm",
    "recorded_warnings",
]


class StageError(RuntimeError):
    """A stage failed while running; ``stage`` names it."""

    def __init__(self, stage: str, message: str) -> None:
        super().__init__(f"stage {stage!r} failed: {message}")
        self.stage = stage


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


# ---------------------------------------------------------------------------- context
@dataclass(frozen=True)
class StageContext:
    """What a running stage sees: the scene, its config and the earlier sections.

    Attributes
    ----------
    scene : Scene
        The validated scene.
    stage : str
        Name of the running stage.
    config : object
        This stage's validated configuration.
    results : mapping
        Sections of the stages that ran before, by stage name.
    progress : bool
        Whether progress bars may be shown.
    """

    scene: Scene
    stage: str
    config: Any
    results: Mapping[str, Section]
    progress: bool = False

    def rng(self, purpose: str = "") -> np.random.Generator:
        """A generator seeded from the scene seed, this stage's name and ``purpose``.

        The stream of a stage does not depend on which other stages run.
        """
        tag = zlib.crc32(f"{self.stage}/{purpose}".encode())
        return np.random.default_rng([self.scene.seed, tag])

    def seed_for(self, purpose: str = "") -> int:
        """An integer seed derived like :meth:`rng` (for APIs that take an int)."""
        return int(self.rng(purpose).integers(0, 2**31 - 1))

    def value(self, stage: str) -> Any:
        """The ``value`` of an earlier stage.

        Raises
        ------
        StageError
            When that stage did not run before this one (a bug in the stage's ``needs``).
        """
        try:
            return self.results[stage].value
        except KeyError:
            raise StageError(self.stage, f"needs the result of stage {stage!r}") from None

    def has(self, stage: str) -> bool:
        """Whether ``stage`` ran before this one."""
        return stage in self.results

    def embed(self, fig: Any, key: str, caption: str, alt: str | None = None) -> Figure:
        """Encode a matplotlib figure for the report (PNG or SVG, as the scene says)."""
        from ogdenfit.report.figures import embed

        return embed(
            fig,
            key=key,
            caption=caption,
            alt=alt or caption,
            fmt=self.scene.figure_format,
            dpi=self.scene.dpi,
        )

    def bar(self, iterable: Iterable[Any], desc: str, total: int | None = None) -> Iterable[Any]:
        """A tqdm progress bar over ``iterable`` when progress is on, else the iterable."""
        if not self.progress:
            return iterable
        from tqdm.auto import tqdm

        return tqdm(iterable, desc=f"{self.stage}: {desc}", total=total, leave=False)


# ---------------------------------------------------------------------------- stage
class Stage(ABC):
    """A step of a scene run, with its own scene table and report section.

    Subclasses set :attr:`name`, :attr:`table` and :attr:`title`, and implement
    :meth:`configure` and :meth:`run`. Heavy imports belong inside :meth:`run`.
    """

    #: unique name; also the template partial ``sections/<name>.html.j2``
    name: ClassVar[str]
    #: the scene table it reads (None: the stage runs in every scene)
    table: ClassVar[str | None]
    #: section heading
    title: ClassVar[str]
    #: one line for ``ogdenfit run --list``
    description: ClassVar[str] = ""
    #: stages that must run before this one (what the default :meth:`needs` returns)
    requires: ClassVar[tuple[str, ...]] = ()
    #: why, appended to the error when one is missing (the default :meth:`need_reason`)
    requires_reason: ClassVar[str] = ""

    @abstractmethod
    def configure(self, reader: TableReader | None, info: SceneInfo) -> Any:
        """Validate this stage's table into a frozen config (raise ``SceneError``)."""

    def needs(self, config: Any) -> tuple[str, ...]:
        """Stages that must run before this one, given its config (default: :attr:`requires`)."""
        return self.requires

    def need_reason(self, config: Any, need: str) -> str:
        """Why this stage needs ``need`` (appended to the error when it is missing)."""
        return self.requires_reason

    def inputs(self, config: Any) -> tuple[Path, ...]:
        """Files this stage reads (the report must never overwrite them)."""
        return ()

    @abstractmethod
    def run(self, ctx: StageContext) -> Section:
        """Do the work and return the report section."""

    def section(self, **fields: Any) -> Section:
        """This stage's :class:`Section` (its ``stage`` and ``title`` filled in)."""
        return Section(stage=self.name, title=self.title, **fields)

    def __repr__(self) -> str:
        return f"<stage {self.name!r} reads [{self.table}]>"


@contextlib.contextmanager
def recorded_warnings() -> Iterator[list[str]]:
    """Collect the messages of every warning raised inside the block, for a section's notes.

    The list is filled when the block ends (also when it raises)::

        with recorded_warnings() as caught:
            result = fit(...)
        notes = list(caught)
    """
    messages: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield messages
        finally:
            messages.extend(str(w.message) for w in caught)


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
