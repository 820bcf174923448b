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

from ogdenfit.data.calibration import (
    CALIBRATION_COLUMNS,
    CalibrationData,
    ChamberInfo,
    load_calibration,
)
from ogdenfit.data.errors import DataError, DataWarning
from ogdenfit.data.recording import INFLOW_SOURCES, Recording, load_recording
from ogdenfit.data.sources import SourceInfo
from ogdenfit.data.vocab import BRANCHES, KINDS, MODES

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
