"""Row checks shared by the loaders: collect bad rows, then raise or drop them with a warning."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ogdenfit.data.errors import DataError, list_rows, warn
from ogdenfit.data.table import RawTable

__all__ = ["RowProblems", "find_duplicates", "unique_rows", "DuplicatePolicy"]

DuplicatePolicy = Literal["drop", "keep", "raise"]


@dataclass
class RowProblems:
    """Bad rows found so far, each with a reason (collected, then :meth:`resolve` d)."""

    table: RawTable
    reasons: list[tuple[str, NDArray[np.bool_], str | None]] = field(default_factory=list)

    def add(self, mask: NDArray[np.bool_], reason: str, header: str | None = None) -> None:
        """Record that the rows in ``mask`` are bad because of ``reason``.

        With ``header`` the message shows each row's cell of that column as read.
        """
        mask = np.asarray(mask, dtype=bool)
        if mask.any():
            self.reasons.append((reason, mask, header))

    def check_values(
        self, values: NDArray[np.float64], header: str, *, positive: bool = False
    ) -> None:
        """Flag missing (NaN), infinite and, if ``positive``, non-positive values of a column."""
        self.add(np.isnan(values), f"empty or NaN cell in column {header!r}", header)
        self.add(np.isinf(values), f"infinite value in column {header!r}", header)
        if positive:
            with np.errstate(invalid="ignore"):
                self.add(
                    np.isfinite(values) & (values <= 0), f"value <= 0 in column {header!r}", header
                )

    def resolve(self, drop_invalid: bool) -> NDArray[np.bool_]:
        """Raise a :class:`DataError` listing every problem, or drop the rows with a warning.

        Returns
        -------
        ndarray of bool
            Rows to keep.
        """
        n = len(self.table)
        keep = np.ones(n, dtype=bool)
        if not self.reasons:
            return keep
        parts = []
        for reason, mask, header in self.reasons:
            labels = self.table.where(mask, header)
            parts.append(f"{reason} at {list_rows(labels)}")
            keep &= ~mask
        text = "; ".join(parts)
        if not drop_invalid:
            raise DataError(
                f"{self.table.name}: {text} {self.table.row_note}. Fix the "
                "file, or pass drop_invalid=True to drop these rows with a warning"
            )
        dropped = int(n - keep.sum())
        if not keep.any():
            raise DataError(f"{self.table.name}: every row is invalid: {text}")
        warn(f"{self.table.name}: dropped {dropped} of {n} rows: {text}")
        return keep


def find_duplicates(
    columns: Sequence[NDArray[np.generic]],
) -> tuple[NDArray[np.bool_], NDArray[np.intp]]:
    """Rows equal (in every given column) to an earlier row.

    Returns
    -------
    dup : ndarray of bool
        True for a row that repeats an earlier one.
    first : ndarray of int
        For each row, the index of the first row equal to it.
    """
    n = len(columns[0]) if columns else 0
    if n == 0:
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=np.intp)
    frame = pd.DataFrame({i: np.asarray(c) for i, c in enumerate(columns)})
    dup = frame.duplicated(keep="first").to_numpy()  # NaN equals NaN here
    first = np.arange(n)
    if dup.any():
        group = frame.groupby(list(frame.columns), dropna=False, sort=False).ngroup().to_numpy()
        _, first_of_group = np.unique(group, return_index=True)
        first = first_of_group[group]
    return dup, first


def unique_rows(
    table: RawTable,
    keep: NDArray[np.bool_],
    columns: Sequence[NDArray[np.generic]],
    policy: DuplicatePolicy,
) -> NDArray[np.intp]:
    """Rows (among ``keep``) that do not repeat an earlier kept row in every given column.

    Repeats are dropped with a :class:`DataWarning` naming both rows (``"drop"``), kept
    (``"keep"``) or refused with a :class:`DataError` (``"raise"``).

    Parameters
    ----------
    table : RawTable
        The source (for its name and row labels).
    keep : ndarray of bool
        Rows still in play (after invalid rows were dropped).
    columns : sequence of ndarray
        Full-length columns compared (SI values and ids).
    policy : {"drop", "keep", "raise"}

    Returns
    -------
    ndarray of int
        Indices of the rows kept, in order.
    """
    if policy not in ("drop", "keep", "raise"):
        raise ValueError(f"duplicates must be 'drop', 'keep' or 'raise'; got {policy!r}")
    idx = np.flatnonzero(keep)
    dup, first = find_duplicates([np.asarray(c)[idx] for c in columns])
    if not dup.any() or policy == "keep":
        return idx
    labels = table.labels[idx]
    pairs = [f"{labels[i]} repeats {labels[first[i]]}" for i in np.flatnonzero(dup)]
    text = list_rows(pairs)
    if policy == "raise":
        raise DataError(f"{table.name}: duplicated rows: {text}")
    warn(
        f"{table.name}: dropped {int(dup.sum())} duplicated row(s) (identical to an earlier "
        f"row in every column): {text}; pass duplicates='keep' to keep them"
    )
    return idx[~dup]
