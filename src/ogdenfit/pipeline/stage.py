"""The stage interface: how a scene table becomes a validated config and a report section.

A stage is a small object with a ``name``, the scene ``table`` it reads, ``configure``
(validate that table into a frozen config, before anything runs) and ``run(context)``
returning a :class:`~ogdenfit.report.sections.Section`: the figures, tables and text of its
report section plus the scientific ``value`` later stages may use (a fit result, a trajectory, ...).

This module is light: it imports neither matplotlib nor any science beyond numpy.
"""

from __future__ import annotations

import contextlib
import zlib
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ogdenfit.pipeline.scene_reader import SceneError
from ogdenfit.report.sections import Figure, Section

if TYPE_CHECKING:
    from ogdenfit.pipeline.scene import Scene, SceneInfo
    from ogdenfit.pipeline.scene_reader import TableReader

__all__ = ["Stage", "StageContext", "StageError", "scene_errors"]


class StageError(RuntimeError):
    """A stage failed while running; ``stage`` names it."""

    def __init__(self, stage: str, message: str) -> None:
        super().__init__(f"stage {stage!r} failed: {message}")
        self.stage = stage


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
def scene_errors(prefix: str) -> Iterator[None]:
    """Re-raise a ``ValueError`` of the block as a :class:`SceneError` ``"{prefix}: ..."``.

    For the science a stage calls with the scene's values: a bad value found there is named
    by the table it came from (``[simulate] protocol: ...``). A :class:`SceneError` raised
    in the block already names its table and passes unchanged::

        with scene_errors("[sample]"):
            post = sample(res, **options)
    """
    try:
        yield
    except SceneError:
        raise
    except ValueError as exc:
        raise SceneError(f"{prefix}: {exc}") from None
