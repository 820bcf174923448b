"""Scene files: one TOML file describes one study; it becomes a validated :class:`Scene`.

A scene is a set of tables. ``[scene]`` names the study (title, description, seed) and
``[report]`` sets how figures are embedded; every other table belongs to one *stage*
(``[data]``, ``[calibrate]``, ``[sample]``, ``[chamber]``, ``[simulate]``,
``[workprecision]``, ...; the list lives in :mod:`ogdenfit.stages`). A stage runs exactly when
its table is present, so a scene without ``[sample]`` never imports emcee and one without
``[simulate]`` never builds a chain.

Values are SI numbers, or strings with units read by pint (``r0 = "10 mm"``,
``viscosity = "1.2 Pa*s"``, ``inflow = "5 mL/min"``). Files are resolved relative to the scene
file. Everything is checked before any stage runs; a :class:`SceneError` names the file, the
table, the key and the value (and close matches for misspelt keys).

Example
-------
>>> scene = load_scene("my_study.toml", overrides={"sample.max_steps": 200})  # doctest: +SKIP
>>> [stage.name for stage in scene.stages()]                               # doctest: +SKIP
['data', 'calibrate', 'sample', 'chamber', 'provenance']
"""

from __future__ import annotations

import difflib
import functools
import hashlib
import importlib.resources
import math
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ogdenfit.stages.base import Stage

__all__ = [
    "SceneError",
    "Scene",
    "TableReader",
    "Where",
    "load_scene",
    "scene_from_dict",
    "bundled_scenes",
    "bundled_scene_path",
    "parse_overrides",
    "DEFAULT_SCENE",
    "UNIT_FAMILIES",
]

#: the scene ``ogdenfit run`` runs when none is given
DEFAULT_SCENE = "default"

#: tables every scene may hold besides the stages' own
SCENE_TABLE = "scene"
REPORT_TABLE = "report"

#: unit family -> (SI unit as written in messages, pint expression, examples)
UNIT_FAMILIES: dict[str, tuple[str, str, str]] = {
    "length": ("m", "meter", "m, cm, mm, um"),
    "pressure": ("Pa", "pascal", "Pa, kPa, MPa, bar, psi"),
    "time": ("s", "second", "s, min, h"),
    "volume": ("m^3", "meter**3", "m^3, L, mL, uL"),
    "volume_rate": ("m^3/s", "meter**3/second", "m^3/s, mL/min, uL/s"),
    "mass_rate": ("kg/s", "kilogram/second", "kg/s, g/min"),
    "viscosity": ("Pa*s", "pascal*second", "Pa*s, mPa*s, cP"),
    "density": ("kg/m^3", "kilogram/meter**3", "kg/m^3, g/cm^3, g/mL"),
    "dimensionless": ("1", "dimensionless", "a plain number"),
}

#: ParamSpec.unit -> unit family
_SPEC_UNIT_FAMILY = {"Pa": "pressure", "1": "dimensionless", "": "dimensionless"}


class SceneError(ValueError):
    """A scene file that cannot be run: the message names the file, table, key and value."""


_REQUIRED = object()


@functools.cache
def _ureg() -> Any:
    import pint

    return pint.UnitRegistry()


# ---------------------------------------------------------------------------- locations
@dataclass(frozen=True)
class Where:
    """Where a value sits in a scene: file name, table path and (optionally) key."""

    file: str
    table: str = ""
    key: str = ""

    def at(self, key: str) -> Where:
        """The location of ``key`` in this table."""
        return Where(self.file, self.table, key)

    def sub(self, key: str) -> Where:
        """The location of the sub-table ``key``."""
        return Where(self.file, f"{self.table}.{key}" if self.table else key)

    def __str__(self) -> str:
        out = self.file
        if self.table:
            out += f": [{self.table}]"
        if self.key:
            out += f" {self.key}"
        return out

    def error(self, message: str, value: Any = _REQUIRED) -> SceneError:
        """A :class:`SceneError` at this location (``key = value: message``)."""
        shown = "" if value is _REQUIRED else f" = {_show(value)}"
        return SceneError(f"{self}{shown}: {message}")


def _show(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    text = repr(value)
    return text if len(text) < 80 else text[:77] + "..."


def close_matches(word: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the close matches of ``word`` (empty when none)."""
    lowered: dict[str, str] = {}
    for c in candidates:
        lowered.setdefault(str(c).lower(), str(c))
    # short names differ by a larger fraction for one wrong letter ('jn' for 'jm')
    cutoff = 0.5 if len(str(word)) <= 4 else 0.6
    close = difflib.get_close_matches(str(word).lower(), list(lowered), n=3, cutoff=cutoff)
    return f"; did you mean {' or '.join(repr(lowered[c]) for c in close)}?" if close else ""


# ---------------------------------------------------------------------------- quantities
def to_si(value: Any, family: str, where: Where) -> float:
    """Read a number (already SI) or a quantity string such as ``"10 mm"`` in SI units.

    Parameters
    ----------
    value : float, int or str
        The scene value.
    family : str
        One of :data:`UNIT_FAMILIES` (``"length"``, ``"pressure"``, ...).
    where : Where
        Location for error messages.

    Raises
    ------
    SceneError
        For a value that is not a number, an unknown unit, a unit of the wrong kind or a
        non-finite result.
    """
    si, target, examples = UNIT_FAMILIES[family]
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise where.error(f"expected a number in {si} or a quantity string like '1 {si}'", value)
    if isinstance(value, str):
        ureg = _ureg()
        try:
            q = ureg.Quantity(value.strip().replace("µ", "u").replace("μ", "u"))
        except Exception:  # pint raises several error types (undefined unit, syntax, ...)
            raise where.error(
                f"not a quantity pint can read; write a number in {si} or e.g. '2.5 {si}' "
                f"(units for this key: {examples})",
                value,
            ) from None
        if not hasattr(q, "units"):
            number = float(q)
        else:
            try:
                number = float(q.to(target).magnitude)
            except Exception:
                example = "" if family == "dimensionless" else f" (e.g. {examples})"
                raise where.error(
                    f"is {_kind_of(q)}, but {_article(family)} is expected{example}", value
                ) from None
    else:
        number = float(value)
    if not math.isfinite(number):
        raise where.error("must be finite", value)
    return number


def _article(family: str) -> str:
    words = {
        "volume_rate": "a volume flow",
        "mass_rate": "a mass flow",
        "dimensionless": "a plain number",
    }
    return words.get(family, f"a {family}")


def _kind_of(q: Any) -> str:
    """What a pint quantity is, in words ("a pressure", or its dimensions)."""
    ureg = _ureg()
    for family, (_, target, _) in UNIT_FAMILIES.items():
        if q.dimensionality == ureg.Quantity(1.0, target).dimensionality:
            return _article(family)
    return f"a quantity of dimensions {q.dimensionality}"


# ---------------------------------------------------------------------------- table reader
class TableReader:
    """Read and check the keys of one scene table; :meth:`finish` rejects unknown keys.

    Each accessor names its key, so the set of known keys is the set asked for; a key the
    stage never reads is reported as unknown, with close matches. Accessors return plain
    Python values in SI units.

    Parameters
    ----------
    table : mapping
        The TOML table.
    where : Where
        Its location (file and table path).
    base_dir : Path
        Directory that relative file paths are resolved against (the scene file's).
    """

    def __init__(self, table: Mapping[str, Any], where: Where, base_dir: Path) -> None:
        if not isinstance(table, Mapping):
            raise SceneError(
                f"{where.file}: [{where.table}] = {_show(table)}: must be a table (key = value "
                f"lines under a [{where.table}] header)"
            )
        self._table = table
        self.where = where
        self.base_dir = base_dir
        self._known: list[str] = []

    # -- basics
    def __contains__(self, key: str) -> bool:
        self._declare(key)
        return key in self._table

    def _declare(self, key: str) -> None:
        if key not in self._known:
            self._known.append(key)

    def _get(self, key: str, default: Any) -> Any:
        self._declare(key)
        if key in self._table:
            return self._table[key]
        if default is _REQUIRED:
            raise self.missing(key)
        return default

    def missing(self, key: str, why: str = "") -> SceneError:
        """The error for a missing required ``key`` (pointing at a likely misspelling)."""
        others = [k for k in self._table if k not in self._known]
        close = difflib.get_close_matches(key, others, n=1, cutoff=0.6)
        hint = f" (is {close[0]!r} a misspelling of it?)" if close else ""
        return self.where.error(f"missing required key {key!r}{why}{hint}")

    def finish(self) -> None:
        """Raise :class:`SceneError` for keys no accessor asked for."""
        for key in self._table:
            if key not in self._known:
                raise self.where.error(
                    f"unknown key {key!r}{close_matches(key, self._known)} "
                    f"(known keys: {', '.join(self._known) or 'none'})"
                )

    def has(self, key: str) -> bool:
        """Whether ``key`` is present (declaring it known)."""
        return key in self

    # -- scalars
    def string(
        self, key: str, default: Any = _REQUIRED, choices: Sequence[str] | None = None
    ) -> Any:
        """A string; with ``choices``, one of them (close matches in the error)."""
        value = self._get(key, default)
        if value is default and key not in self._table:
            return value
        if not isinstance(value, str):
            raise self.where.at(key).error("expected a string", value)
        if choices is not None and value not in choices:
            raise self.where.at(key).error(
                f"must be one of {', '.join(repr(c) for c in choices)}"
                f"{close_matches(value, choices)}",
                value,
            )
        return value

    def boolean(self, key: str, default: Any = _REQUIRED) -> Any:
        """``true`` or ``false``."""
        value = self._get(key, default)
        if key in self._table and not isinstance(value, bool):
            raise self.where.at(key).error("expected true or false", value)
        return value

    def integer(
        self,
        key: str,
        default: Any = _REQUIRED,
        minimum: int | None = None,
        maximum: int | None = None,
    ) -> Any:
        """An integer within ``[minimum, maximum]``."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.where.at(key).error("expected an integer", value)
        self._check_range(key, value, minimum, maximum)
        return value

    def number(
        self,
        key: str,
        default: Any = _REQUIRED,
        unit: str = "dimensionless",
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
    ) -> Any:
        """A number in SI: a bare number, or a quantity string of the ``unit`` family."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        return self._quantity(key, value, unit, minimum, maximum, positive, self.where.at(key))

    def numbers(
        self,
        key: str,
        default: Any = _REQUIRED,
        unit: str = "dimensionless",
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
        length: int | None = None,
        min_length: int = 1,
    ) -> Any:
        """A list of numbers (SI) as a tuple; ``length`` fixes its size."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        where = self.where.at(key)
        if not isinstance(value, list):
            raise where.error("expected a list of numbers, e.g. [1, 2]", value)
        if length is not None and len(value) != length:
            raise where.error(f"expected {length} values, got {len(value)}", value)
        if len(value) < min_length:
            raise where.error(f"expected at least {min_length} value(s)", value)
        return tuple(
            self._quantity(
                key,
                v,
                unit,
                minimum,
                maximum,
                positive,
                Where(where.file, where.table, f"{key}[{i}]"),
            )
            for i, v in enumerate(value)
        )

    def strings(
        self,
        key: str,
        default: Any = _REQUIRED,
        choices: Sequence[str] | None = None,
        min_length: int = 1,
    ) -> Any:
        """A list of strings as a tuple (a single string is accepted as a one-item list)."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        where = self.where.at(key)
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise where.error('expected a list of strings, e.g. ["a", "b"]', value)
        if len(value) < min_length:
            raise where.error(f"expected at least {min_length} item(s)", value)
        if choices is not None:
            for v in value:
                if v not in choices:
                    raise where.error(
                        f"{v!r} is not one of {', '.join(repr(c) for c in choices)}"
                        f"{close_matches(v, choices)}",
                        value,
                    )
        if len(set(value)) != len(value):
            dup = next(v for v in value if value.count(v) > 1)
            raise where.error(f"{dup!r} is listed twice", value)
        return tuple(value)

    def raw(self, key: str, default: Any = _REQUIRED) -> Any:
        """The value as parsed by TOML, unchecked (the caller checks it)."""
        return self._get(key, default)

    # -- files and tables
    def path(self, key: str, default: Any = _REQUIRED, must_exist: bool = True) -> Any:
        """A file path resolved relative to the scene file; it must exist by default."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        where = self.where.at(key)
        if not isinstance(value, str) or not value.strip():
            raise where.error("expected a file path (a string)", value)
        path = Path(value).expanduser()
        if not path.is_absolute():
            path = self.base_dir / path
        path = path.resolve()
        if must_exist and not path.is_file():
            what = "is a directory, not a file" if path.is_dir() else "file not found"
            raise where.error(
                f"{what} (looked for {path}; relative paths start at the scene file's directory)",
                value,
            )
        return path

    def paths(self, key: str, default: Any = _REQUIRED, must_exist: bool = True) -> Any:
        """A list of file paths (each resolved and checked like :meth:`path`) as a tuple."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        if not isinstance(value, list) or not value:
            raise self.where.at(key).error("expected a list of file paths", value)
        out = []
        for i, item in enumerate(value):
            item_key = f"{key}[{i}]"
            sub = TableReader({item_key: item}, self.where, self.base_dir)
            out.append(sub.path(item_key, must_exist=must_exist))
        return tuple(out)

    def table(self, key: str, default: Any = _REQUIRED) -> Any:
        """A sub-table as a :class:`TableReader` (the caller must :meth:`finish` it)."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        if not isinstance(value, Mapping):
            raise self.where.at(key).error("expected a table, e.g. {key = value}", value)
        return TableReader(value, self.where.sub(key), self.base_dir)

    def tables(self, key: str, default: Any = _REQUIRED, min_length: int = 1) -> Any:
        """An array of tables as a list of :class:`TableReader`."""
        value = self._get(key, default)
        if key not in self._table:
            return value
        where = self.where.at(key)
        if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
            raise where.error("expected a list of tables, e.g. [{a = 1}, {a = 2}]", value)
        if len(value) < min_length:
            raise where.error(f"expected at least {min_length} item(s)", value)
        return [
            TableReader(v, Where(where.file, f"{self.where.table}.{key}[{i}]"), self.base_dir)
            for i, v in enumerate(value)
        ]

    # -- helpers
    def _check_range(
        self,
        key: str,
        value: float,
        minimum: float | None,
        maximum: float | None,
        shown: Any = _REQUIRED,
        where: Where | None = None,
    ) -> None:
        where = where or self.where.at(key)
        shown = value if shown is _REQUIRED else shown
        if minimum is not None and value < minimum:
            raise where.error(f"must be >= {_bound(minimum)}", shown)
        if maximum is not None and value > maximum:
            raise where.error(f"must be <= {_bound(maximum)}", shown)

    def _quantity(
        self,
        key: str,
        value: Any,
        unit: str,
        minimum: float | None,
        maximum: float | None,
        positive: bool,
        where: Where,
    ) -> float:
        number = to_si(value, unit, where)
        si = UNIT_FAMILIES[unit][0]
        suffix = "" if unit == "dimensionless" else f" {si}"
        if positive and number <= 0:
            raise where.error(f"must be > 0{' (in ' + si + ')' if suffix else ''}", value)
        if minimum is not None and number < minimum:
            raise where.error(f"must be >= {minimum:g}{suffix}", value)
        if maximum is not None and number > maximum:
            raise where.error(f"must be <= {maximum:g}{suffix}", value)
        return number


def _bound(limit: float) -> str:
    """A range limit as written in messages: integers in full, floats short."""
    return str(limit) if isinstance(limit, int) else f"{limit:g}"


def spec_unit_family(unit: str) -> str:
    """The unit family of a law parameter's ``ParamSpec.unit`` ("Pa" -> "pressure")."""
    return _SPEC_UNIT_FAMILY.get(unit, "dimensionless")


# ---------------------------------------------------------------------------- scene
@dataclass(frozen=True)
class Scene:
    """A validated scene: its header, report options and each present stage's config.

    Attributes
    ----------
    name : str
        Short name (the file's stem); the default report is ``reports/<name>.html``.
    title, description : str
        Shown at the top of the report.
    seed : int
        Root seed; each stage draws from its own generator derived from it.
    source : Path or None
        The scene file (None for a scene built from a dict).
    source_sha256 : str or None
        SHA-256 of the scene file's bytes.
    configs : mapping
        Stage name -> that stage's validated, frozen configuration, in run order.
    figure_format : {"png", "svg"}
        How figures are embedded in the report.
    dpi : int
        Resolution of PNG figures.
    overrides : mapping
        Values changed before validation (``[scene] quick`` budgets, then ``--set``);
        recorded in the provenance.
    quick : bool
        Whether the scene's quick budgets were applied.
    """

    name: str
    title: str
    description: str
    seed: int
    source: Path | None
    source_sha256: str | None
    configs: Mapping[str, Any]
    figure_format: str = "png"
    dpi: int = 110
    overrides: Mapping[str, Any] = field(default_factory=dict)
    quick: bool = False

    def stages(self) -> list[Stage]:
        """The stages this scene runs, in run order."""
        from ogdenfit.stages import get_stage

        return [get_stage(name) for name in self.configs]

    @property
    def stage_names(self) -> tuple[str, ...]:
        """Names of the stages this scene runs, in run order."""
        return tuple(self.configs)

    def inputs(self) -> tuple[Path, ...]:
        """Every file the scene reads (the scene file and data files): never overwritten."""
        out: list[Path] = [] if self.source is None else [self.source]
        for name, config in self.configs.items():
            from ogdenfit.stages import get_stage

            out.extend(get_stage(name).inputs(config))
        return tuple(dict.fromkeys(p.resolve() for p in out))


def bundled_scenes() -> list[str]:
    """Names of the scenes shipped with the package (``ogdenfit run NAME`` runs one)."""
    root = importlib.resources.files("ogdenfit") / "scenes"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def bundled_scene_path(name: str) -> Path:
    """Path of the bundled scene ``name`` (without ``.toml``).

    Raises
    ------
    SceneError
        For an unknown name, with the close matches.
    """
    names = bundled_scenes()
    stem = name[:-5] if name.endswith(".toml") else name
    if stem not in names:
        raise SceneError(
            f"no scene file {name!r} and no bundled scene of that name{close_matches(stem, names)}"
            f" (bundled scenes: {', '.join(names)})"
        )
    resource = importlib.resources.files("ogdenfit") / "scenes" / f"{stem}.toml"
    return Path(str(resource))


def resolve_scene_argument(arg: str | Path | None) -> Path:
    """A scene path from a command-line argument: a file, a bundled name, or the default."""
    if arg is None:
        return bundled_scene_path(DEFAULT_SCENE)
    path = Path(arg).expanduser()
    if path.is_file():
        return path.resolve()
    if path.suffix == "" and path.parent == Path("."):
        return bundled_scene_path(str(arg))
    if path.is_dir():
        raise SceneError(f"{arg}: is a directory, not a scene file")
    raise SceneError(f"{arg}: scene file not found{_bundled_hint(path.stem)}")


def _bundled_hint(stem: str) -> str:
    names = bundled_scenes()
    hint = close_matches(stem, names)
    return hint.replace("did you mean", "a bundled scene is") if hint else ""


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """``["sample.max_steps=200", "scene.seed=3"]`` -> ``{"sample.max_steps": 200, ...}``.

    Values are read as TOML values (numbers, booleans, ``"strings"``, ``[lists]``); anything
    TOML cannot read is taken as a plain string.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise SceneError(f"--set {item!r}: expected TABLE.KEY=VALUE, e.g. sample.max_steps=200")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out[key] = value
    return out


def _apply_overrides(
    data: dict[str, Any], overrides: Mapping[str, Any], file: str, origin: str = "--set"
) -> None:
    """Set ``{"table.key": value}`` in ``data``; the table must exist (or be [scene]/[report]):
    an override changes a value, it never adds a stage."""
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        if len(parts) < 2:
            raise SceneError(f"{file}: {origin} {dotted}: expected TABLE.KEY")
        if parts[0] not in data and parts[0] not in (SCENE_TABLE, REPORT_TABLE):
            raise SceneError(
                f"{file}: {origin} {dotted}: the scene has no [{parts[0]}] table "
                f"(overrides change values of tables in the scene; they do not add stages)"
            )
        node = data
        for part in parts[:-1]:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise SceneError(f"{file}: {origin} {dotted}: {part!r} is not a table")
            node = nxt
        node[parts[-1]] = value


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def _quick_overrides(tables: Mapping[str, Any], file: str) -> dict[str, Any]:
    head = tables.get(SCENE_TABLE, {})
    quick = head.get("quick", {}) if isinstance(head, Mapping) else {}
    if not isinstance(quick, Mapping):
        raise Where(file, SCENE_TABLE, "quick").error(
            "expected a table of smaller budgets, e.g. { sample = { max_steps = 200 } }", quick
        )
    flat = _flatten(quick)
    for dotted in flat:
        if len(dotted.split(".")) < 2:
            raise Where(file, SCENE_TABLE, "quick").error(
                f"{dotted!r} is not TABLE.KEY; write e.g. {{ sample = {{ max_steps = 200 }} }}",
                quick,
            )
    return flat


def load_scene(
    path: str | Path, overrides: Mapping[str, Any] | None = None, *, quick: bool = False
) -> Scene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The TOML file (relative file names inside it are resolved against its directory).
    overrides : mapping, optional
        ``{"table.key": value}`` applied before validation (``ogdenfit run --set``), e.g.
        ``{"sample.max_steps": 200}``. Only tables present in the scene (and [scene], [report])
        can be changed: an override never adds a stage.
    quick : bool
        Apply the scene's own smaller budgets, ``[scene] quick = {...}``, before
        ``overrides`` (``ogdenfit run --quick``; the tests run bundled scenes this way).

    Raises
    ------
    SceneError
        For a missing or unreadable file, invalid TOML (with line and column), or any
        invalid table, key or value.
    """
    p = Path(path).expanduser()
    try:
        raw_bytes = p.read_bytes()
    except FileNotFoundError:
        raise SceneError(f"{path}: scene file not found") from None
    except IsADirectoryError:
        raise SceneError(f"{path}: is a directory, not a scene file") from None
    try:
        data = tomllib.loads(raw_bytes.decode("utf-8"))
    except UnicodeDecodeError:
        raise SceneError(f"{p.name}: not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{p.name}: invalid TOML: {exc}") from None
    return scene_from_dict(
        data,
        name=p.stem,
        file=p.name,
        base_dir=p.resolve().parent,
        source=p.resolve(),
        source_sha256=hashlib.sha256(raw_bytes).hexdigest(),
        overrides=overrides,
        quick=quick,
    )


def scene_from_dict(
    data: Mapping[str, Any],
    *,
    name: str = "scene",
    file: str = "<scene>",
    base_dir: str | Path = ".",
    source: Path | None = None,
    source_sha256: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    quick: bool = False,
) -> Scene:
    """Validate a scene given as a dict (as TOML would parse it).

    Parameters
    ----------
    data : mapping
        Tables by name.
    name, file : str
        The scene's short name and how to call it in messages.
    base_dir : path
        Directory relative file names are resolved against.

    Raises
    ------
    SceneError
        As :func:`load_scene`.
    """
    from ogdenfit.stages import STAGE_NAMES, get_stage

    tables = _deepcopy(data)
    applied: dict[str, Any] = {}
    if quick:
        applied.update(_quick_overrides(tables, file))
        _apply_overrides(tables, applied, file, origin="[scene] quick:")
    overrides = dict(overrides or {})
    _apply_overrides(tables, overrides, file)
    applied.update(overrides)
    base = Path(base_dir).resolve()
    where = Where(file)

    stage_tables = {get_stage(n).table: n for n in STAGE_NAMES if get_stage(n).table}
    known = [SCENE_TABLE, REPORT_TABLE, *stage_tables]
    for key, value in tables.items():
        if key not in known:
            kind = "table" if isinstance(value, Mapping) else "top-level key"
            raise SceneError(
                f"{file}: unknown {kind} [{key}]{close_matches(key, known)} "
                f"(known tables: {', '.join(known)})"
            )

    head = TableReader(tables.get(SCENE_TABLE, {}), where.sub(SCENE_TABLE), base)
    title = head.string("title", default=name)
    description = head.string("description", default="")
    seed = head.integer("seed", default=0, minimum=0, maximum=2**63 - 1)
    head.raw("quick", default=None)  # checked by _quick_overrides
    head.finish()

    rep = TableReader(tables.get(REPORT_TABLE, {}), where.sub(REPORT_TABLE), base)
    figure_format = rep.string("figures", default="png", choices=("png", "svg"))
    dpi = rep.integer("dpi", default=110, minimum=30, maximum=600)
    rep.finish()

    present = [n for n in STAGE_NAMES if get_stage(n).table is None or get_stage(n).table in tables]
    configs: dict[str, Any] = {}
    for stage_name in present:
        stage = get_stage(stage_name)
        reader = None
        if stage.table is not None:
            reader = TableReader(tables[stage.table], where.sub(stage.table), base)
        config = stage.configure(reader, SceneInfo(file, base, present))
        if reader is not None:
            reader.finish()
        for need in stage.needs(config):
            if need not in STAGE_NAMES:
                raise SceneError(
                    f"{file}: [{stage.table}] needs the stage {need!r}, which this version of "
                    "ogdenfit does not have"
                )
            if need not in present:
                needed = get_stage(need).table
                raise SceneError(
                    f"{file}: [{stage.table}] needs a [{needed}] table"
                    f"{stage.need_reason(config, need)}"
                )
        configs[stage_name] = config
    return Scene(
        name=name,
        title=title,
        description=description,
        seed=seed,
        source=source,
        source_sha256=source_sha256,
        configs=MappingProxyType(configs),
        figure_format=figure_format,
        dpi=dpi,
        overrides=MappingProxyType(applied),
        quick=quick,
    )


@dataclass(frozen=True)
class SceneInfo:
    """What a stage may know about the scene while validating its table."""

    file: str
    base_dir: Path
    stages: Sequence[str]

    def has(self, stage: str) -> bool:
        """Whether ``stage`` runs in this scene."""
        return stage in self.stages


def _deepcopy(data: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, Mapping):
            out[k] = _deepcopy(v)
        elif isinstance(v, list):
            out[k] = [_deepcopy(x) if isinstance(x, Mapping) else x for x in v]
        else:
            out[k] = v
    return out
