"""The limit-point search: every extremum of the thin-sphere tension, for one or many laws.

A chamber's pressure is ``p = K T(lam)`` with ``K = (1 + c) d0/r0`` a positive constant, so
its limit points are the extrema of the law's tension ``T``. :func:`tension_extrema` finds
every extremum of ``T`` on ``1 <= lam <= lam_max`` for one law (a chamber) or for a matrix of
parameter rows (a batch of posterior draws) in one pass:

1. The sign of ``dT/dlam`` is evaluated for all rows on one logarithmic grid (as
   ``lam**4 dT/dlam``, batched over the rows by the law,
   :meth:`~ogdenfit.laws.base.HyperelasticLaw.batch_path_combinations`), only to bracket its
   sign changes. Brackets join neighbouring grid points where the slope is non-zero, so that
   a root lying exactly on a grid point is bracketed too, and a touching zero (no change of
   sign) is not. A row whose law locks up (Gent) is searched up to just below its lock-up
   stretch: the grid points beyond it are left out and the row's end point is added.
2. A window narrower than the grid's spacing (a maximum and a minimum close together: near
   the threshold of bistability, e.g. Mooney-Rivlin with ``c01/c10`` just below
   :data:`~ogdenfit.laws.mooney_rivlin.BISTABILITY_RATIO`) leaves no sign change on the grid.
   It is found by following the extrema of the slope instead: where ``|dT/dlam|`` has a
   local minimum on the grid between neighbours of its sign, the slope's extremum there
   (the inflection of ``T``) is located by bisection on the sign of its derivative (from
   the analytic ``T''``), and the slope's sign there decides: opposite to the grid's means
   two roots, bracketed on either side of it. So a window is found however narrow, as long as
   the inflection itself (a feature of ``T''``, broad where the window is narrow) is no
   narrower than the grid; a touching zero (no change of sign) gives none. A row that
   locks up has its own end point as the right neighbour of its last grid point.
3. Every root of every row is then refined at once by a safeguarded Newton iteration on
   the law's ``dT/dlam`` (:meth:`~ogdenfit.laws.base.HyperelasticLaw.batch_tension`, each
   row at its own stretch, ``T''`` analytic): a step that would leave the bracket or does not
   shrink fast enough is replaced by bisection (Numerical Recipes' ``rtsafe``), vectorised
   over all brackets, to a relative step of ``4 eps``: about machine precision, as Brent's
   method with ``rtol = 4 eps``.

A law-like object that is not a :class:`~ogdenfit.laws.base.HyperelasticLaw` (only
``tension(lam, order)`` and ``max_stretch(mode)``, e.g. a test's closed form) is searched as
one row through its own ``tension``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.core.arguments import positive_scalar, shown
from ogdenfit.laws.base import HyperelasticLaw
from ogdenfit.laws.batched import TENSION_WEIGHTS

Array = NDArray[np.float64]

#: default upper end of the search (a latex balloon bursts long before)
DEFAULT_SEARCH_STRETCH = 50.0
#: points of the logarithmic bracketing grid on 1 <= lam <= lam_max
GRID_POINTS = 4000
#: relative step at which the refinement stops (Brent's rtol = 4 eps)
_RTOL = 4.0 * np.finfo(float).eps
_MAX_ITER = 100
#: grid values held at once (rows per chunk = this // grid points): large temporaries cost
#: more to allocate than to fill
_CHUNK_VALUES = 50_000
#: ``lam**4 dT/dlam`` from the path: the sign of the slope without the division
SLOPE_WEIGHTS = TENSION_WEIGHTS[1]


@dataclass(frozen=True)
class TensionExtrema:
    """Every extremum of ``T(lam)`` of every parameter row, in order of row and stretch.

    Attributes
    ----------
    row : ndarray of int, shape (q,)
        Parameter row of each extremum.
    lam : ndarray, shape (q,)
        Its stretch.
    tension : ndarray, shape (q,)
        ``T`` there, Pa.
    is_max : ndarray of bool, shape (q,)
        True for a maximum (``dT/dlam`` changes from + to -), False for a minimum.
    upper : ndarray, shape (m,)
        Upper end of each row's search (``lam_max``, or just below lock-up).
    """

    row: NDArray[np.intp]
    lam: Array
    tension: Array
    is_max: NDArray[np.bool_]
    upper: Array

    @property
    def n_rows(self) -> int:
        """Number of parameter rows searched."""
        return int(self.upper.size)

    def first_window(self) -> Array:
        """``(lam_A, T_A, lam_B, T_B)`` of every row, shape (m, 4).

        A is the first maximum, B the first minimum after it (the bistable window); NaN
        where a point does not exist (monotone tension, or no minimum after A).
        """
        out = np.full((self.n_rows, 4), np.nan)
        first_max = _first_per_row(self.row, self.is_max)
        out[self.row[first_max], 0] = self.lam[first_max]
        out[self.row[first_max], 1] = self.tension[first_max]
        with np.errstate(invalid="ignore"):
            after = ~self.is_max & (self.lam > out[self.row, 0])
        first_min = _first_per_row(self.row, after)
        out[self.row[first_min], 2] = self.lam[first_min]
        out[self.row[first_min], 3] = self.tension[first_min]
        return out


def tension_extrema(
    law: Any,
    theta: ArrayLike | None = None,
    *,
    lam_max: float | None = None,
    grid_points: int = GRID_POINTS,
) -> TensionExtrema:
    """Every extremum of the tension ``T(lam)`` on ``1 <= lam <= lam_max``.

    Parameters
    ----------
    law : HyperelasticLaw or law-like
        The law (family and size; its own parameters when ``theta`` is None). A law-like
        object with only ``tension(lam, order)`` and ``max_stretch(mode)`` is one row.
    theta : array_like, shape (m, p) or (p,), optional
        Parameter rows in the law's vector order; default the law's own parameters.
    lam_max : float, optional
        Upper end of the search (default :data:`DEFAULT_SEARCH_STRETCH`); each row stops
        just below its lock-up stretch when that comes first (Gent).
    grid_points : int
        Points of the bracketing grid (its spacing bounds how close two extrema may lie and
        still both be found).

    Returns
    -------
    TensionExtrema

    Raises
    ------
    ValueError
        When the search range is empty (``lam_max <= 1``).
    """
    ev = _evaluator(law, theta)
    top = DEFAULT_SEARCH_STRETCH if lam_max is None else positive_scalar(lam_max, "lam_max")
    lock = ev.lock_stretches()
    upper = np.full(ev.m, top)
    finite = np.isfinite(lock)
    upper[finite] = np.minimum(top, 1.0 + (lock[finite] - 1.0) * (1.0 - 1e-9))
    if top <= 1.0 or np.any(~(upper > 1.0)):
        raise ValueError(f"lam_max must be > 1; got {shown(lam_max)}")
    rows, lo, hi, f_lo, f_hi = _brackets(ev, upper, int(grid_points))
    lam = _refine(ev, rows, lo, hi, f_lo, f_hi)
    tension = ev.paired(lam, rows, (0,))[0] if rows.size else np.zeros(0)
    return TensionExtrema(rows, lam, tension, f_lo > 0, upper)


# =========================================================================== evaluation
class _Batch:
    """``T`` and its lam-derivatives of parameter rows through the law's batched methods."""

    def __init__(self, law: HyperelasticLaw, theta: Array, own: bool) -> None:
        self.law = law
        self.theta = theta
        self.m = theta.shape[0]
        self._own = own
        self._grid: tuple[Array, Any] | None = None

    def lock_stretches(self) -> Array:
        if self._own:
            return np.array([float(self.law.max_stretch("equibiaxial"))])
        return np.asarray(self.law.batch_max_stretch(self.theta, "equibiaxial"), dtype=float)

    def grid_slope(self, grid: Array, rows: slice) -> Array:
        """Values with the sign of ``dT/dlam`` on the grid (``lam**4 dT/dlam``)."""
        if self._grid is None or self._grid[0] is not grid:
            self._grid = (grid, self.law.path_terms(grid, "equibiaxial"))
        terms = self._grid[1]
        with np.errstate(all="ignore"):
            return self.law.batch_path_combinations(terms, self.theta[rows], [SLOPE_WEIGHTS])[0]

    @staticmethod
    def grid_scale(lam: Array) -> Array:
        """Factor from ``dT/dlam`` to the grid's slope (``lam**4``)."""
        return lam**4

    def point_slope(self, lam: Array, rows: NDArray[np.intp]) -> tuple[Array, Array]:
        """``dT/dlam`` and a value with the sign of the lam-derivative of the grid's
        ``lam**4 dT/dlam`` (``4 T' + lam T''``), each row at its own stretch."""
        t1, t2 = self.paired(lam, rows, (1, 2))
        return t1, 4.0 * t1 + lam * t2

    def paired(self, lam: Array, rows: NDArray[np.intp], orders: tuple[int, ...]) -> list[Array]:
        terms = self.law.path_terms(lam[:, None], "equibiaxial")
        with np.errstate(all="ignore"):
            out = self.law.batch_tension(terms, self.theta[rows], orders)
        return [o[:, 0] for o in out]


class _LawLike:
    """One row of a law-like object through its own ``tension(lam, order)``."""

    m = 1

    def __init__(self, law: Any) -> None:
        self.law = law

    def lock_stretches(self) -> Array:
        fn = getattr(self.law, "max_stretch", None)
        return np.array([math.inf if fn is None else float(fn("equibiaxial"))])

    def grid_slope(self, grid: Array, rows: slice) -> Array:
        return np.asarray(self.law.tension(grid, 1), dtype=float)[None, :]

    @staticmethod
    def grid_scale(lam: Array) -> Array:
        """Factor from ``dT/dlam`` to the grid's slope (1: it is ``dT/dlam``)."""
        return np.ones_like(lam)

    def point_slope(self, lam: Array, rows: NDArray[np.intp]) -> tuple[Array, Array]:
        """``dT/dlam`` and ``d2T/dlam2`` (the grid's slope is ``dT/dlam`` itself)."""
        t1, t2 = self.paired(lam, rows, (1, 2))
        return t1, t2

    def paired(self, lam: Array, rows: NDArray[np.intp], orders: tuple[int, ...]) -> list[Array]:
        return [
            np.asarray(self.law.tension(lam, k), dtype=float).reshape(lam.shape) for k in orders
        ]


def _evaluator(law: Any, theta: ArrayLike | None) -> _Batch | _LawLike:
    if isinstance(law, HyperelasticLaw):
        if theta is None:
            return _Batch(law, law.to_vector()[None, :], own=True)
        t = np.atleast_2d(np.asarray(theta, dtype=float))
        if t.ndim != 2 or t.shape[1] != len(law.param_names):
            raise ValueError(
                f"theta must have {len(law.param_names)} columns {law.param_names}; "
                f"got shape {t.shape}"
            )
        return _Batch(law, t, own=False)
    if theta is not None:
        raise TypeError(f"parameter rows need a HyperelasticLaw; got {law!r}")
    return _LawLike(law)


# =========================================================================== brackets
def _brackets(
    ev: _Batch | _LawLike, upper: Array, grid_points: int
) -> tuple[NDArray[np.intp], Array, Array, Array, Array]:
    """Sign changes of ``dT/dlam`` of every row between neighbouring non-zero grid values,
    and the pairs of them hidden between two grid points (:func:`_hidden_pairs`).

    Returns the rows, the bracket ends (``lo < hi``) and values of the sign of ``dT/dlam``
    there, in order of row and stretch.
    """
    top = float(np.max(upper))
    grid = np.geomspace(1.0, top, grid_points)
    # last grid point of each row (the others stop before the grid's end: their own end point
    # ``upper`` is added after it)
    last = np.minimum(np.searchsorted(grid, upper, side="right") - 1, grid_points - 1)
    short = grid[last] < upper
    chunk = max(1, _CHUNK_VALUES // grid_points)
    cols = np.arange(grid_points)
    parts: list[tuple[Array, ...]] = []
    candidates: list[tuple[Array, ...]] = []
    for start in range(0, ev.m, chunk):
        stop = min(start + chunk, ev.m)
        rows = np.arange(start, stop)
        slope = ev.grid_slope(grid, slice(start, stop))
        inside = cols[None, :] <= last[rows, None]
        candidates.append(_pair_candidates(grid, rows, slope, inside))
        bad = (~np.isfinite(slope) | (slope == 0.0)) & inside
        end = np.full(rows.size, np.nan)
        cut = np.flatnonzero(short[rows])
        if cut.size:
            end[cut] = ev.paired(upper[rows[cut]], rows[cut], (1,))[0]
        scaled = end * ev.grid_scale(upper[rows])
        candidates.append(_tail_candidates(grid, rows, slope, last, upper, scaled))
        candidates.append(_end_candidates(grid, rows, slope, last, upper, scaled))
        irregular = np.any(bad, axis=1) | (short[rows] & ~(np.isfinite(end) & (end != 0.0)))
        regular = np.flatnonzero(~irregular)
        if regular.size:  # every value finite and non-zero: neighbours bracket
            sub = slope[regular] if regular.size < rows.size else slope
            neg = np.signbit(sub)
            change = (neg[:, 1:] != neg[:, :-1]) & inside[regular, 1:]
            r, c = np.nonzero(change)
            parts.append((rows[regular[r]], grid[c], grid[c + 1], sub[r, c], sub[r, c + 1]))
            tail = np.flatnonzero(short[rows[regular]])  # the last grid point to the end point
            if tail.size:
                rr = regular[tail]
                at = last[rows[rr]]
                s_last, s_end = slope[rr, at], end[rr]
                flip = np.signbit(s_last) != np.signbit(s_end)
                rr, at = rr[flip], at[flip]
                parts.append((rows[rr], grid[at], upper[rows[rr]], s_last[flip], s_end[flip]))
        odd = np.flatnonzero(irregular)
        if odd.size:
            parts.append(_irregular_brackets(grid, upper, last, rows[odd], slope[odd], end[odd]))
    parts.append(_hidden_pairs(ev, grid, candidates))
    rows_all = np.concatenate([p[0] for p in parts]).astype(np.intp)
    lo, hi, f_lo, f_hi = (np.concatenate([p[k] for p in parts]) for k in range(1, 5))
    order = np.lexsort((lo, rows_all))
    return rows_all[order], lo[order], hi[order], f_lo[order], f_hi[order]


def _pair_candidates(
    grid: Array, rows: NDArray[np.intp], slope: Array, inside: NDArray[np.bool_]
) -> tuple[Array, ...]:
    """Grid points where ``|slope|`` has a local minimum between neighbours of its sign.

    The points ``k`` (interior, inside the row's range) with finite, non-zero slopes of one
    sign at ``k - 1``, ``k`` and ``k + 1`` and ``|s[k-1]| > |s[k]| <= |s[k+1]|``: an
    extremum of the slope towards zero lies between ``k - 1`` and ``k + 1``, and a pair of
    roots may hide there. Returns the (global) rows, the stretches of the three points and
    the slopes there.
    """
    a = np.abs(slope)
    with np.errstate(invalid="ignore"):  # NaN compares False
        r, c = np.nonzero((a[:, 1:-1] < a[:, :-2]) & (a[:, 1:-1] <= a[:, 2:]) & inside[:, 2:])
    s_l, s_m, s_r = slope[r, c], slope[r, c + 1], slope[r, c + 2]
    keep = _one_sign(s_l, s_m, s_r)
    r, c = r[keep], c[keep]
    return rows[r], grid[c], grid[c + 1], grid[c + 2], s_l[keep], s_m[keep], s_r[keep]


def _tail_candidates(
    grid: Array,
    rows: NDArray[np.intp],
    slope: Array,
    last: NDArray[np.intp],
    upper: Array,
    end: Array,
) -> tuple[Array, ...]:
    """As :func:`_pair_candidates` at a row's last grid point, its right neighbour the row's
    own end point ``upper`` (rows that stop short of the grid's end: lock-up). ``end`` is
    the slope there on the grid's scale (NaN for rows that do not stop short)."""
    r = np.flatnonzero(np.isfinite(end) & (last[rows] >= 1))
    k = last[rows[r]]
    s_l, s_m, s_r = slope[r, k - 1], slope[r, k], end[r]
    with np.errstate(invalid="ignore"):
        dip = (np.abs(s_m) < np.abs(s_l)) & (np.abs(s_m) <= np.abs(s_r))
    keep = _one_sign(s_l, s_m, s_r) & dip
    r, k = r[keep], k[keep]
    g = rows[r]
    return g, grid[k - 1], grid[k], upper[g], s_l[keep], s_m[keep], s_r[keep]


def _end_candidates(
    grid: Array,
    rows: NDArray[np.intp],
    slope: Array,
    last: NDArray[np.intp],
    upper: Array,
    end: Array,
) -> tuple[Array, ...]:
    """``|slope|`` smallest at a row's first or last point (lower than at its neighbour, of
    the same sign): the slope's extremum may lie inside that first or last interval.

    Returned as :func:`_pair_candidates` with the end point repeated (``(x0, x0, x1)`` at
    the start, ``(x_(n-1), x_n, x_n)`` at the end), so that only the interval inside the
    range is searched. ``end`` as in :func:`_tail_candidates`.
    """
    s0, s1 = slope[:, 0], slope[:, 1]
    with np.errstate(invalid="ignore"):
        first = np.flatnonzero(_one_sign(s1, s0, s1) & (np.abs(s0) < np.abs(s1)))
    # the end: the row's own end point where it stops short, else its last grid point
    k = last[rows]
    short = np.isfinite(end)
    x_e = np.where(short, upper[rows], grid[k])
    x_p = np.where(short, grid[k], grid[np.maximum(k - 1, 0)])
    s_e = np.where(short, end, slope[np.arange(rows.size), k])
    s_p = np.where(short, slope[np.arange(rows.size), k], slope[np.arange(rows.size), k - 1])
    with np.errstate(invalid="ignore"):
        tail = np.flatnonzero(_one_sign(s_p, s_e, s_p) & (np.abs(s_e) < np.abs(s_p)) & (k >= 1))
    return (
        np.concatenate([rows[first], rows[tail]]),
        np.concatenate([np.full(first.size, grid[0]), x_p[tail]]),
        np.concatenate([np.full(first.size, grid[0]), x_e[tail]]),
        np.concatenate([np.full(first.size, grid[1]), x_e[tail]]),
        np.concatenate([s0[first], s_p[tail]]),
        np.concatenate([s0[first], s_e[tail]]),
        np.concatenate([s1[first], s_e[tail]]),
    )


def _one_sign(s_l: Array, s_m: Array, s_r: Array) -> NDArray[np.bool_]:
    """Finite values, the middle one non-zero, all of its sign."""
    neg = np.signbit(s_m)
    return (
        np.isfinite(s_l)
        & np.isfinite(s_m)
        & np.isfinite(s_r)
        & (s_m != 0.0)
        & (np.signbit(s_l) == neg)
        & (np.signbit(s_r) == neg)
    )


def _hidden_pairs(
    ev: _Batch | _LawLike,
    grid: Array,
    candidates: list[tuple[Array, ...]],
) -> tuple[Array, ...]:
    """Brackets of the root pairs hidden next to candidate grid points (:func:`_pair_candidates`).

    The derivative of the grid's slope (from the analytic ``T''``) is evaluated at the
    candidate and its neighbours; between the neighbour where ``|slope|`` falls and the one
    where it rises, the slope's extremum is located by bisection on the sign of that
    derivative (to a relative width of 4 eps). Where the slope there has the other sign
    than on the grid, two roots lie either side of it and are bracketed by the extremum and
    the two grid points. Returns the rows, bracket ends and slope values as
    :func:`_brackets`.
    """
    empty = np.zeros(0)
    none = (np.zeros(0, dtype=np.intp), empty, empty, empty, empty)
    row, x_l, x_m, x_r, f_l, f_m, f_r = (
        np.concatenate([p[j] for p in candidates]) for j in range(7)
    )
    if row.size == 0:
        return none
    row = row.astype(np.intp)
    neg = np.signbit(f_m)  # the slope's sign on the grid there
    # |s| falls where the derivative's sign differs from the slope's
    _, d_l = ev.point_slope(x_l, row)
    _, d_m = ev.point_slope(x_m, row)
    _, d_r = ev.point_slope(x_r, row)
    falls_l = np.signbit(d_l) != neg
    rises_m = (np.signbit(d_m) == neg) & (d_m != 0.0)
    rises_r = np.signbit(d_r) == neg
    # the extremum lies in [x_l, x_m] when |s| rises at x_m already, else in [x_m, x_r]
    first = falls_l & rises_m
    second = ~rises_m & (d_m != 0.0) & rises_r
    finite = np.isfinite(d_l) & np.isfinite(d_m) & np.isfinite(d_r)
    keep = np.flatnonzero((first | second) & finite)
    if keep.size == 0:
        return none
    row, neg, first = row[keep], neg[keep], first[keep]
    x_l, x_m, x_r = x_l[keep], x_m[keep], x_r[keep]
    f_l, f_m, f_r = f_l[keep], f_m[keep], f_r[keep]
    left_end = np.where(first, x_l, x_m)
    right_end = np.where(first, x_m, x_r)
    f_left = np.where(first, f_l, f_m)
    f_right = np.where(first, f_m, f_r)
    lo, hi = left_end.copy(), right_end.copy()
    for _ in range(_MAX_ITER):  # lo: |s| falling, hi: |s| rising
        mid = 0.5 * (lo + hi)
        _, d_mid = ev.point_slope(mid, row)
        falling = np.signbit(d_mid) != neg
        lo = np.where(falling, mid, lo)
        hi = np.where(falling, hi, mid)
        if np.all(hi - lo <= _RTOL * hi):
            break
    x = 0.5 * (lo + hi)
    s_x, _ = ev.point_slope(x, row)
    pair = np.flatnonzero((np.signbit(s_x) != neg) & (s_x != 0.0))
    if pair.size == 0:
        return none
    rp, xp, sp = row[pair], x[pair], s_x[pair]
    return (
        np.concatenate([rp, rp]),
        np.concatenate([left_end[pair], xp]),
        np.concatenate([xp, right_end[pair]]),
        np.concatenate([f_left[pair], sp]),
        np.concatenate([sp, f_right[pair]]),
    )


def _irregular_brackets(
    grid: Array,
    upper: Array,
    last: NDArray[np.intp],
    rows: NDArray[np.intp],
    slope: Array,
    end: Array,
) -> tuple[Array, ...]:
    """Brackets of rows with zero or non-finite values (or a zero or non-finite end value).

    Pairs of neighbouring valid (finite, non-zero) values with opposite signs bracket a
    root, so a root exactly on a grid point is bracketed by the points either side of it.
    """
    n = grid.size
    ext = np.full((rows.size, n + 1), np.nan)
    ext[:, :n] = np.where(np.arange(n)[None, :] <= last[rows, None], slope, np.nan)
    ext[:, n] = end
    valid = np.isfinite(ext) & (ext != 0.0)
    r, c = np.nonzero(valid)
    v = ext[r, c]
    pick = (r[1:] == r[:-1]) & (np.signbit(v[1:]) != np.signbit(v[:-1]))
    ra, ca, cb = r[:-1][pick], c[:-1][pick], c[1:][pick]
    lam_lo = grid[ca]
    lam_hi = np.where(cb == n, upper[rows[ra]], grid[np.minimum(cb, n - 1)])
    return rows[ra], lam_lo, lam_hi, v[:-1][pick], v[1:][pick]


# =========================================================================== refinement
def _refine(
    ev: _Batch | _LawLike,
    rows: NDArray[np.intp],
    lo: Array,
    hi: Array,
    f_lo: Array,
    f_hi: Array,
) -> Array:
    """Roots of ``dT/dlam`` in the brackets ``[lo, hi]`` (opposite signs at the ends), all at
    once: Newton's step where it stays inside the bracket and shrinks fast enough, else
    bisection; stops at a relative step of 4 eps or an exact zero."""
    if rows.size == 0:
        return np.zeros(0)
    neg_lo = f_lo < 0
    xl = np.where(neg_lo, lo, hi)  # the end where dT/dlam < 0
    xh = np.where(neg_lo, hi, lo)  # the end where dT/dlam > 0
    x = 0.5 * (lo + hi)
    dx_old = np.abs(hi - lo)
    dx = dx_old.copy()
    f, df = ev.paired(x, rows, (1, 2))
    active = np.flatnonzero(f != 0.0)
    for _ in range(_MAX_ITER):
        if active.size == 0:
            break
        xa, fa, dfa = x[active], f[active], df[active]
        la, ha = xl[active], xh[active]
        with np.errstate(all="ignore"):
            outside = ((xa - ha) * dfa - fa) * ((xa - la) * dfa - fa) > 0
            slow = np.abs(2.0 * fa) > np.abs(dx_old[active] * dfa)
            bisect = outside | slow | ~np.isfinite(dfa) | (dfa == 0.0)
            step = np.where(bisect, 0.5 * (ha - la), fa / dfa)
        new = np.where(bisect, la + step, xa - step)
        dx_old[active] = dx[active]
        dx[active] = step
        x[active] = new
        done = np.abs(step) <= _RTOL * np.abs(new)
        active = active[~done]
        if active.size == 0:
            break
        fa, dfa = ev.paired(x[active], rows[active], (1, 2))
        f[active] = fa
        df[active] = dfa
        below = fa < 0
        xl[active[below]] = x[active[below]]
        xh[active[~below]] = x[active[~below]]
        active = active[fa != 0.0]
    return x


def _first_per_row(row: NDArray[np.intp], mask: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Index of the first entry of each row where ``mask`` holds (entries sorted by row)."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return idx
    _, first = np.unique(row[idx], return_index=True)
    return idx[first]
