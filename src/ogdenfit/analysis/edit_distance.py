"""The Levenshtein edit distance between two sequences (of state strings, or anything else)."""

from __future__ import annotations

from collections.abc import Hashable, Sequence

__all__ = ["levenshtein"]


def levenshtein(a: Sequence[Hashable], b: Sequence[Hashable]) -> int:
    """Fewest insertions, deletions and substitutions of one element that turn ``a`` into ``b``.

    Each element is one symbol (a state string such as ``"101"`` counts as one symbol, not
    three characters).

    Parameters
    ----------
    a, b : sequence
        The two sequences; elements are compared with ``==``.

    Returns
    -------
    int
        0 when the sequences are equal, at most ``max(len(a), len(b))``.

    Examples
    --------
    >>> levenshtein(["00", "01", "11"], ["00", "11"])
    1
    """
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, start=1):
        cur = [i] + [0] * len(b)
        for j, y in enumerate(b, start=1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y))
        prev = cur
    return prev[-1]
