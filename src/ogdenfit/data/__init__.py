"""Loaders: calibration data and recorded trajectories, validated and converted to tidy SI.

``load_calibration`` and ``load_recording`` read CSV/TSV (Excel where an engine is installed)
or pandas DataFrames, map columns by name, read units from headers (``pressure [kPa]``,
``radius_mm``) with pint, check every row, and return immutable :class:`CalibrationData` /
:class:`Recording` objects wrapping a tidy SI frame that round-trips to CSV.

Bad input raises :class:`DataError` (a ``ValueError``) naming the file, row (1-based line
in the file) and column; rows dropped on request (``drop_invalid=True``) or duplicated rows
are announced with a :class:`DataWarning`. Nothing is dropped silently.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ogdenfit.data.errors import DataError, DataWarning
from ogdenfit.data.sources import SourceInfo
from ogdenfit.data.vocab import BRANCHES, KINDS, MODES

if TYPE_CHECKING:  # the loaders import pandas: loaded on first use (a scene's units do not)
    from ogdenfit.data.calibration import (
        CALIBRATION_COLUMNS,
        CalibrationData,
        ChamberInfo,
        load_calibration,
    )
    from ogdenfit.data.recording import INFLOW_SOURCES, Recording, load_recording

#: names loaded from their module on first access (PEP 562)
_LAZY = {
    "CALIBRATION_COLUMNS": "ogdenfit.data.calibration",
    "CalibrationData": "ogdenfit.data.calibration",
    "ChamberInfo": "ogdenfit.data.calibration",
    "load_calibration": "ogdenfit.data.calibration",
    "INFLOW_SOURCES": "ogdenfit.data.recording",
    "Recording": "ogdenfit.data.recording",
    "load_recording": "ogdenfit.data.recording",
}

__all__ = [
    "BRANCHES",
    "CALIBRATION_COLUMNS",
    "INFLOW_SOURCES",
    "KINDS",
    "MODES",
    "CalibrationData",
    "ChamberInfo",
    "DataError",
    "DataWarning",
    "Recording",
    "SourceInfo",
    "load_calibration",
    "load_recording",
]


def __getattr__(name: str) -> Any:
    module_name = _LAZY.get(name)
    if module_name is None:
        raise AttributeError(f"module 'ogdenfit.data' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
