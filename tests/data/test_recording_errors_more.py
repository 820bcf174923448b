"""load_recording on broken camera-style files: every error names the file, the file line and
the column (or the option to pass), and every dropped row is reported, never silent.

tests/data/test_data_errors.py covers the generic cases (non-numeric cells, swapped rows, a
pressure column with NaN); these are the frame-level cases of a tracked camera recording.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.data import DataError, DataWarning

HEADER = "time [s],inflow [m^3/s],radius_1 [mm],radius_2 [mm]"
ROWS = [
    "0.0,3e-09,10.10,10.00",
    "2.5,3e-09,10.40,10.05",
    "5.1,3e-09,10.90,10.10",
    "7.4,3e-09,11.30,10.20",
    "9.8,0,11.50,10.30",
]
FIRST = 3  # file line of the first data row: one comment line, then the header


def _write(tmp_path: Path, rows: list[str], name: str = "cam.csv") -> Path:
    path = tmp_path / name
    path.write_text("# camera test file\n" + HEADER + "\n" + "\n".join(rows) + "\n", "utf-8")
    return path


def _with_cell(row: int, col: int, value: str) -> list[str]:
    rows = [r.split(",") for r in ROWS]
    rows[row][col] = value
    return [",".join(r) for r in rows]


def test_the_clean_file_reads(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = of.load_recording(_write(tmp_path, ROWS), r0="10 mm")
    np.testing.assert_allclose(rec.stretch[:, 0], [1.01, 1.04, 1.09, 1.13, 1.15], rtol=1e-14)


@pytest.mark.parametrize("drop", [False, True])
def test_time_not_increasing_names_file_column_and_both_lines(tmp_path: Path, drop: bool) -> None:
    # a frame stamped before the one above it (file line 6 after line 5)
    path = _write(tmp_path, _with_cell(3, 0, "4.0"))
    with pytest.raises(DataError) as exc:
        of.load_recording(path, r0=0.01, drop_invalid=drop)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: column 'time [s]': time must increase strictly")
    assert "line 6 (t = 4 s) after line 5 (t = 5.1 s)" in msg
    # not silently repaired: drop_invalid does not apply, and the message says so
    assert "drop_invalid=True drops only" in msg


def test_a_repeated_time_stamp_with_other_values_is_an_error(tmp_path: Path) -> None:
    path = _write(tmp_path, _with_cell(2, 0, "2.5"))
    with pytest.raises(DataError, match=r"line 5 \(t = 2.5 s\) after line 4 \(t = 2.5 s\)"):
        of.load_recording(path, r0=0.01)


@pytest.mark.parametrize(
    ("col", "cell", "header"),
    [
        (2, "nan", "radius_1 [mm]"),
        (3, "", "radius_2 [mm]"),
        (1, "NaN", "inflow [m^3/s]"),
    ],
)
def test_nan_cells_name_file_line_column_and_cell(
    tmp_path: Path, col: int, cell: str, header: str
) -> None:
    path = _write(tmp_path, _with_cell(2, col, cell))
    line = FIRST + 2
    with pytest.raises(DataError) as exc:
        of.load_recording(path, r0=0.01)
    assert str(exc.value).startswith(
        f"{path}: empty or NaN cell in column {header!r} at line {line} ({cell!r})"
    )
    assert "pass drop_invalid=True" in str(exc.value)
    # dropping is reported: how many, which line, which column
    with pytest.warns(DataWarning) as rec_w:
        rec = of.load_recording(path, r0=0.01, drop_invalid=True)
    (w,) = [w for w in rec_w if issubclass(w.category, DataWarning)]
    assert re.search(
        rf"dropped 1 of 5 rows: empty or NaN cell in column {re.escape(repr(header))} "
        rf"at line {line}\b",
        str(w.message),
    )
    assert len(rec) == 4 and 5.1 not in rec.time


def test_a_stretch_column_with_nan_is_named_too(tmp_path: Path) -> None:
    path = tmp_path / "lam.csv"
    path.write_text(
        "time [s],inflow [m^3/s],stretch_1\n0,1e-9,1.0\n1,1e-9,nan\n2,1e-9,1.2\n", "utf-8"
    )
    with pytest.raises(DataError, match=r"column 'stretch_1' at line 3 \('nan'\)"):
        of.load_recording(path)


def test_non_positive_radius_is_named(tmp_path: Path) -> None:
    path = _write(tmp_path, _with_cell(1, 2, "-0.5"))
    with pytest.raises(DataError, match=r"value <= 0 in column 'radius_1 \[mm\]' at line 4"):
        of.load_recording(path, r0=0.01)


def test_a_radius_file_without_r0_names_the_column_the_chamber_and_r0(tmp_path: Path) -> None:
    path = _write(tmp_path, ROWS)
    with pytest.raises(DataError) as exc:
        of.load_recording(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: column 'radius_1 [mm]' is a radius")
    assert "needs r0 of chamber 1" in msg and "pass r0='10 mm'" in msg
    # r0 for chamber 1 only: the error moves on to chamber 2
    with pytest.raises(DataError, match=r"'radius_2 \[mm\]' .* needs r0 of chamber 2"):
        of.load_recording(path, r0={1: "10 mm"})
