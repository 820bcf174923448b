"""Pairing recorded transitions with simulated ones, in order, by chamber and direction.

Transitions of one chamber in one direction (rising or falling) are paired in time order:
with equal counts the k-th with the k-th; otherwise the order-preserving pairing that makes
as many pairs as possible with the smallest total time difference (a small dynamic
programme), the rest left unpaired.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["pair_in_order"]


def _align(a: Sequence[float], b: Sequence[float]) -> list[tuple[int, int]]:
    """Order-preserving pairs (i, j) of ``a`` and ``b``: most pairs, then least sum |a_i - b_j|."""
    n, m = len(a), len(b)
    if n == m:
        return [(i, i) for i in range(n)]
    span = max([abs(x) for x in (*a, *b)] + [1.0])
    gap = 1e6 * span  # leaving one unpaired costs more than any time difference
    cost = np.zeros((n + 1, m + 1))
    cost[1:, 0] = gap * np.arange(1, n + 1)
    cost[0, 1:] = gap * np.arange(1, m + 1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            cost[i, j] = min(
                cost[i - 1, j - 1] + abs(a[i - 1] - b[j - 1]),
                cost[i - 1, j] + gap,
                cost[i, j - 1] + gap,
            )
    pairs = []
    i, j = n, m
    while i > 0 and j > 0:
        if np.isclose(cost[i, j], cost[i - 1, j - 1] + abs(a[i - 1] - b[j - 1]), rtol=1e-15):
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif np.isclose(cost[i, j], cost[i - 1, j] + gap, rtol=1e-15):
            i -= 1
        else:
            j -= 1
    return pairs[::-1]


def pair_in_order(
    simulated: Sequence[tuple[int, int, float]], recorded: Sequence[tuple[int, int, float]]
) -> list[tuple[int | None, int | None]]:
    """Pair two lists of ``(chamber, direction, time)`` transitions.

    Parameters
    ----------
    simulated, recorded : sequence of (int, int, float)
        Chamber (1-based), direction (+1 rising, -1 falling) and time (s, one clock for
        both).

    Returns
    -------
    list of (int or None, int or None)
        Index pairs ``(i_simulated, i_recorded)``, None for an unpaired side; sorted by the
        time of the simulated transition (an unpaired recorded one by its own time).
    """
    keys = sorted({(c, d) for c, d, _ in simulated} | {(c, d) for c, d, _ in recorded})
    out: list[tuple[int | None, int | None]] = []
    for key in keys:
        si = [i for i, s in enumerate(simulated) if (s[0], s[1]) == key]
        ri = [i for i, r in enumerate(recorded) if (r[0], r[1]) == key]
        pairs = _align([simulated[i][2] for i in si], [recorded[i][2] for i in ri])
        used_s = {p for p, _ in pairs}
        used_r = {q for _, q in pairs}
        out += [(si[p], ri[q]) for p, q in pairs]
        out += [(si[p], None) for p in range(len(si)) if p not in used_s]
        out += [(None, ri[q]) for q in range(len(ri)) if q not in used_r]

    def when(pair: tuple[int | None, int | None]) -> float:
        i, j = pair
        return simulated[i][2] if i is not None else recorded[j][2]  # type: ignore[index]

    return sorted(out, key=when)
