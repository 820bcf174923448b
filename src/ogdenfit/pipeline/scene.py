"""A validated scene: one study's header, report options and each present stage's config.

A :class:`Scene` is plain, frozen data made by :mod:`ogdenfit.pipeline.scene_loader` (which
reads the TOML file and asks each stage of the registry to validate its table);
:class:`SceneInfo` is what a stage may know about the scene while it validates its own table.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Scene", "SceneInfo"]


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
    input_files : tuple of Path
        Every file the scene reads (resolved): the scene file and the stages' data files.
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
    input_files: tuple[Path, ...] = ()

    @property
    def stage_names(self) -> tuple[str, ...]:
        """Names of the stages this scene runs, in run order."""
        return tuple(self.configs)

    def inputs(self) -> tuple[Path, ...]:
        """Every file the scene reads (the scene file and data files): never overwritten."""
        return self.input_files


@dataclass(frozen=True)
class SceneInfo:
    """What a stage may know about the scene while validating its table."""

    file: str
    base_dir: Path
    stages: Sequence[str]

    def has(self, stage: str) -> bool:
        """Whether ``stage`` runs in this scene."""
        return stage in self.stages
