"""The monotone branches of every chamber's p(lam), and their inverses lam(p), all at once.

A chamber's pressure rises to its maximum ``(lam_A, p_A)``, falls to its minimum
``(lam_B, p_B)`` and rises again: three branches, *small* (``1 <= lam <= lam_A``), *middle*
(``lam_A <= lam <= lam_B``, falling) and *big* (``lam >= lam_B``), each invertible. A
chamber whose p(lam) is monotone has one branch (named small); one with a maximum and no minimum
(neo-Hookean) two; a law with more extrema has more (named ``branch4``, ``branch5``, ...).
The branches end at the chamber's search limit (:data:`~ogdenfit.chamber.DEFAULT_SEARCH_STRETCH`,
or just below a Gent lock-up), as :meth:`~ogdenfit.chamber.Chamber.limit_points` does.

:class:`ChainBranches` inverts all chambers together: given a pressure and a branch for each
chamber it returns every chamber's stretch, to about machine precision (a table of each
branch brackets the root, a vectorised safeguarded Newton iteration refines it), with one
pressure evaluation of the whole chain per iteration
(:class:`~ogdenfit.simulation.chain_ode.TensionKernel`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ogdenfit.chamber import DEFAULT_SEARCH_STRETCH, Chamber
from ogdenfit.simulation.chain import Chain
from ogdenfit.simulation.chain_ode import TensionKernel

Array = NDArray[np.float64]

#: branch names in order of stretch (a law with more extrema gets "branch4", ...)
BRANCH_NAMES = ("small", "middle", "big")
#: nodes of each branch's bracketing table
TABLE_NODES = 257
_RTOL = 4.0 * np.finfo(float).eps
_MAX_ITER = 60
#: a residual below this times the pressure is round-off
_NOISE = 8.0 * np.finfo(float).eps


def branch_name(index: int) -> str:
    """Name of branch ``index`` (0-based, in order of stretch)."""
    return BRANCH_NAMES[index] if index < len(BRANCH_NAMES) else f"branch{index + 1}"


@dataclass(frozen=True)
class Branch:
    """One monotone piece of a chamber's p(lam).

    Attributes
    ----------
    index : int
        0 small, 1 middle, 2 big, ...
    lam_lo, lam_hi : float
        Stretch range.
    p_lo, p_hi : float
        Pressures (Pa) at ``lam_lo`` and ``lam_hi`` (``p_lo > p_hi`` on a falling branch).
    """

    index: int
    lam_lo: float
    lam_hi: float
    p_lo: float
    p_hi: float

    @property
    def name(self) -> str:
        """ "small", "middle", "big", ..."""
        return branch_name(self.index)

    @property
    def rising(self) -> bool:
        """True where p rises with lam."""
        return self.p_hi > self.p_lo


def search_stretch(chamber: Chamber) -> float:
    """Upper end of a chamber's stretch range: the limit-point search's (50, or just below
    a Gent lock-up)."""
    fn = getattr(chamber.law, "max_stretch", None)
    lock = math.inf if fn is None else float(fn("equibiaxial"))
    top = DEFAULT_SEARCH_STRETCH
    if math.isfinite(lock):
        top = min(top, 1.0 + (lock - 1.0) * (1.0 - 1e-9))
    return top


def chamber_branches(chamber: Chamber) -> tuple[Branch, ...]:
    """The monotone branches of ``chamber``'s p(lam) on ``1 <= lam <= search_stretch``."""
    top = search_stretch(chamber)
    lp = chamber.limit_points()
    ends = [1.0] + ([e.lam for e in lp.extrema if 1.0 < e.lam < top] if lp else []) + [top]
    p = [float(x) for x in chamber.pressure(np.array(ends))]
    return tuple(Branch(i, ends[i], ends[i + 1], p[i], p[i + 1]) for i in range(len(ends) - 1))


class ChainBranches:
    """Every chamber's branches, and lam(p) for any branch choice, vectorised.

    Parameters
    ----------
    chain : Chain

    Attributes
    ----------
    branches : tuple of tuple of Branch
        Per chamber, its branches in order of stretch.
    n_branches : ndarray of int, shape (N,)
    lam_lo, lam_hi, p_min, p_max : ndarray, shape (N, B)
        Stretch range and pressure range (Pa) of branch ``b`` of chamber ``i`` (NaN where
        chamber ``i`` has fewer branches); ``B`` the largest number of branches.
    rising : ndarray of bool, shape (N, B)
    """

    def __init__(self, chain: Chain):
        self.chain = chain
        self.n = chain.n
        cache: dict[int, tuple[Branch, ...]] = {}
        per: list[tuple[Branch, ...]] = []
        for group in chain.identical_groups:
            br = chamber_branches(chain.chambers[group[0]])
            for i in group:
                cache[i] = br
        per = [cache[i] for i in range(self.n)]
        self.branches = tuple(per)
        self.n_branches = np.array([len(b) for b in per], dtype=int)
        nb = int(self.n_branches.max())
        shape = (self.n, nb)
        self.lam_lo = np.full(shape, np.nan)
        self.lam_hi = np.full(shape, np.nan)
        self.p_min = np.full(shape, np.nan)
        self.p_max = np.full(shape, np.nan)
        self.rising = np.zeros(shape, dtype=bool)
        for i, brs in enumerate(per):
            for b in brs:
                self.lam_lo[i, b.index] = b.lam_lo
                self.lam_hi[i, b.index] = b.lam_hi
                self.p_min[i, b.index] = min(b.p_lo, b.p_hi)
                self.p_max[i, b.index] = max(b.p_lo, b.p_hi)
                self.rising[i, b.index] = b.rising
        self.kernel = TensionKernel(chain.chambers)
        self.volume0 = chain.volume0
        #: one positive stiffness scale (Pa/m^3): the chambers' mean dF/dV at lam = 1
        self.k_scale = float(
            np.mean([abs(float(ch.dpressure_dvolume(1.0))) for ch in chain.chambers]) or 1.0
        )
        self._tables = self._build_tables(chain)

    # ------------------------------------------------------------------ tables
    def _build_tables(self, chain: Chain) -> dict[tuple[int, int], tuple[Array, Array]]:
        """Per (chamber, branch): stretches and pressures at nodes, in increasing pressure."""
        s = np.linspace(0.0, 1.0, TABLE_NODES)
        u = 0.5 * (1.0 - np.cos(np.pi * s))  # clustered at both ends (the extrema)
        out: dict[tuple[int, int], tuple[Array, Array]] = {}
        shared: dict[tuple[int, int], tuple[Array, Array]] = {}
        for group in chain.identical_groups:
            ch = chain.chambers[group[0]]
            for b in self.branches[group[0]]:
                lam = b.lam_lo + (b.lam_hi - b.lam_lo) * u
                lam[0], lam[-1] = b.lam_lo, b.lam_hi
                p = np.asarray(ch.pressure(lam), dtype=float)
                if not b.rising:
                    lam, p = lam[::-1].copy(), p[::-1].copy()
                p = np.maximum.accumulate(p)  # round-off at the flat ends
                shared[(group[0], b.index)] = (lam, p)
            for i in group:
                for b in self.branches[i]:
                    out[(i, b.index)] = shared[(group[0], b.index)]
        return out

    # ------------------------------------------------------------------ inverse
    def contains(self, combos: NDArray[np.intp], p: Array) -> NDArray[np.bool_]:
        """Where pressure ``p`` (shape (Q,)) lies on every chamber's chosen branch
        (``combos`` shape (Q, N))."""
        rows = np.arange(self.n)[None, :]
        lo = self.p_min[rows, combos]
        hi = self.p_max[rows, combos]
        return np.all((p[:, None] >= lo) & (p[:, None] <= hi), axis=1)

    def stretch(self, combos: NDArray[np.intp], p: Array, guess: Array | None = None) -> Array:
        """Stretches (Q, N) at pressures ``p`` (Pa, shape (Q,)) on branches ``combos``.

        NaN where ``p`` is outside a chamber's chosen branch. Exact to about machine
        precision in lam (safeguarded Newton inside the table cell that brackets ``p``).
        ``guess`` (Q, N), e.g. the stretches at a nearby pressure, starts the Newton
        iteration where it lies inside that cell (a root finder's previous iterate).
        """
        combos = np.asarray(combos, dtype=np.intp)
        p = np.asarray(p, dtype=float)
        q = p.size
        xl = np.full((q, self.n), np.nan)  # end where p_i(lam) - p < 0
        xh = np.full((q, self.n), np.nan)  # end where it is > 0
        x = np.full((q, self.n), np.nan)
        exact = np.zeros((q, self.n), dtype=bool)
        for i in range(self.n):
            for b in range(int(self.n_branches[i])):
                sel = np.flatnonzero(combos[:, i] == b)
                if sel.size == 0:
                    continue
                lam_t, p_t = self._tables[(i, b)]
                pv = p[sel]
                ok = (pv >= p_t[0]) & (pv <= p_t[-1])
                sel, pv = sel[ok], pv[ok]
                j = np.clip(np.searchsorted(p_t, pv, side="right") - 1, 0, p_t.size - 2)
                pa, pb = p_t[j], p_t[j + 1]
                la, lb = lam_t[j], lam_t[j + 1]
                with np.errstate(invalid="ignore", divide="ignore"):
                    w = np.where(pb > pa, (pv - pa) / (pb - pa), 0.0)
                x[sel, i] = la + w * (lb - la)
                xl[sel, i] = la
                xh[sel, i] = lb
                exact[sel, i] = (pv == pa) | (pv == pb)
                x[sel[pv == pa], i] = la[pv == pa]
                x[sel[pv == pb], i] = lb[pv == pb]
        if guess is not None:
            with np.errstate(invalid="ignore"):
                use = (
                    np.isfinite(guess)
                    & ~exact
                    & (guess >= np.minimum(xl, xh))
                    & (guess <= np.maximum(xl, xh))
                )
            x = np.where(use, guess, x)
        target = np.broadcast_to(p[:, None], (q, self.n))
        rising = self.rising[np.arange(self.n)[None, :], combos]
        return self._newton(x, xl, xh, target, exact, rising)

    def _newton(
        self, x: Array, xl: Array, xh: Array, target: Array, exact: Array, rising: Array
    ) -> Array:
        """Safeguarded Newton (rtsafe) on ``p_i(lam) = target`` in ``[xl, xh]`` elementwise."""
        live = np.isfinite(x) & ~exact
        if not np.any(live):
            return x
        lo = np.minimum(xl, xh)
        hi = np.maximum(xl, xh)
        step_old = np.where(live, hi - lo, 0.0)
        fill = np.where(np.isfinite(x), x, 1.0)
        for _ in range(_MAX_ITER):
            p, dp = self.kernel.pressure_slope(np.where(live, x, fill))
            f = p - target
            # converged: the residual is at the round-off of the pressure itself
            live &= np.abs(f) > _NOISE * np.maximum(np.abs(p), np.abs(target))
            with np.errstate(all="ignore"):
                # on a rising branch f < 0 means lam is too small: lo moves up
                move_lo = live & ((f < 0) == rising)
                lo = np.where(move_lo, x, lo)
                hi = np.where(live & ~move_lo, x, hi)
                dx = f / dp
                newton = x - dx
                bad = ~np.isfinite(newton) | (newton < lo) | (newton > hi)
                slow = np.abs(2.0 * f) > np.abs(step_old * dp)
                bis = bad | slow
                new = np.where(bis, 0.5 * (lo + hi), newton)
            step = np.abs(new - x)
            step_old = np.where(live, step, step_old)
            x = np.where(live, new, x)
            live &= step > _RTOL * np.abs(x)
            if not np.any(live):
                break
        return x

    def pressures_slopes(self, lam: Array) -> tuple[Array, Array]:
        """``p_i`` (Pa) and ``dp_i/dlam_i`` (Pa) at stretches ``lam`` (Q, N)."""
        return self.kernel.pressure_slope(lam)

    def inverse_stiffness(self, lam: Array) -> Array:
        """``dV_i/dp_i = 1/k_i`` (m^3/Pa) at stretches (Q, N) (inf at an extremum)."""
        _, dp = self.kernel.pressure_slope(np.where(np.isfinite(lam), lam, 1.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            out = 3.0 * self.volume0 * lam**2 / dp
        return np.where(np.isfinite(lam), out, np.nan)
