"""Stage ``provenance``: versions, seeds, data hashes and run times (runs in every scene).

It reads no table and comes last, so it can list what every earlier stage used. Versions
are read from the installed distributions' metadata, so listing a dependency never imports
it; the "imported" column tells which ones this run actually loaded.
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import json
import platform
import sys
from dataclasses import dataclass
from typing import Any

from ogdenfit.core.formatting import fmt
from ogdenfit.pipeline.scene import SceneInfo
from ogdenfit.pipeline.scene_reader import TableReader
from ogdenfit.pipeline.stage import Stage, StageContext
from ogdenfit.report.sections import Section, Table

__all__ = ["STAGE", "DEPENDENCIES"]

#: distribution name -> import name
DEPENDENCIES: dict[str, str] = {
    "numpy": "numpy",
    "scipy": "scipy",
    "pandas": "pandas",
    "lmfit": "lmfit",
    "emcee": "emcee",
    "matplotlib": "matplotlib",
    "jinja2": "jinja2",
    "tqdm": "tqdm",
    "pint": "pint",
}


@dataclass(frozen=True)
class ProvenanceConfig:
    """The provenance stage has no options."""


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def _show(value: Any) -> str:
    if isinstance(value, str):
        return value
    try:
        return json.dumps(value, sort_keys=True, default=str)
    except TypeError:
        return repr(value)


class ProvenanceStage(Stage):
    """Package and dependency versions, seeds, data hashes and run times."""

    name = "provenance"
    table = None
    title = "Provenance"
    description = "versions, seeds, data hashes and run times (always)"

    def configure(self, reader: TableReader | None, info: SceneInfo) -> ProvenanceConfig:
        return ProvenanceConfig()

    def run(self, ctx: StageContext) -> Section:
        import ogdenfit

        scene = ctx.scene
        now = _dt.datetime.now(_dt.UTC).replace(microsecond=0)
        facts = [
            ("scene", str(scene.source) if scene.source else scene.name),
            ("scene SHA-256", scene.source_sha256 or "–"),
            ("seed", str(scene.seed)),
            (
                "overrides",
                ", ".join(f"{k} = {_show(v)}" for k, v in scene.overrides.items()) or "none",
            ),
            ("quick budgets (--quick)", "yes" if scene.quick else "no"),
            ("ogdenfit", ogdenfit.__version__),
            ("Python", f"{platform.python_version()} ({platform.python_implementation()})"),
            ("platform", platform.platform(terse=True)),
            ("generated", now.isoformat().replace("+00:00", " UTC")),
        ]
        deps = Table(
            "versions",
            "Dependencies",
            ("package", "version", "imported by the stages"),
            [
                (dist, _version(dist), "yes" if mod in sys.modules else "no")
                for dist, mod in DEPENDENCIES.items()
            ],
            note="'no': no stage of this scene needed it (stages import only what they use; "
            "jinja2 renders the report after them).",
        )
        stage_rows = []
        detail_rows = []
        for name, section in ctx.results.items():
            stage_rows.append((name, fmt(section.elapsed, 3, style="report", unit="s")))
            for key, value in section.provenance.items():
                detail_rows.append((name, key, _show(value)))
        timing = Table("timing", "Run time of each stage", ("stage", "wall time"), stage_rows)
        tables = [deps, timing]
        if detail_rows:
            tables.append(
                Table(
                    "inputs",
                    "Seeds, settings and data hashes",
                    ("stage", "item", "value"),
                    detail_rows,
                )
            )
        return self.section(
            summary="What produced this report, so that it can be reproduced.",
            facts=facts,
            tables=tables,
            value={"generated": now.isoformat()},
        )


STAGE = ProvenanceStage()
