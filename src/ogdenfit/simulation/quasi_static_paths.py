"""Quasi-static paths: the stable branches of equilibria a chain follows under slow pumping.

At zero pump rate a chain stays on a branch of equilibria: every chamber on one branch of
its p(lam) (small, middle = falling, big) at one common pressure p, the total volume
``V_tot(p) = sum_i V_i(p)`` set by the pump. Along such a branch ``dV_tot/dp = sum_i 1/k_i``
(``k_i = dF_i/dV_i``, Pa/m^3). A branch with no chamber on its falling part is stable
(``dV_tot/dp > 0``); one with exactly one such chamber is stable while ``sum_i 1/k_i < 0``
(:func:`~ogdenfit.simulation.linear_stability.closed_form_stable`). Stability does not
depend on the tubes, so neither does the path.

:func:`quasi_static_path` follows the chain from rest, inflating until every chamber is big,
then deflating back to rest. Each time a chamber's branch ends (``k_i`` changes sign: a
small chamber at its maximum p_A, a big one at its minimum p_B) the path continues on the
branch with that chamber in its window -- this is where :func:`ogdenfit.simulate` changes the
chamber's bit. The crossing is **continuous** when the chamber leaves the window at its other
end while the branch is still stable, a **snap** when the branch first reaches a fold
(``sum_i 1/k_i = 0``): the stable branch ends and the chain must jump, at that total volume,
to another stable equilibrium. The landing point is the stable equilibrium at that volume
(:func:`~ogdenfit.simulation.equilibrium_search.equilibria`) whose branches differ least from
"the snapping chamber on its far branch, the others unchanged" (ties: nearest in stretch).
When several chambers reach their limit at one pressure (identical chambers), the one nearest
the pump (lowest index) goes first, as a slow pump selects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ogdenfit.simulation.chain import Chain
from ogdenfit.simulation.equilibrium_search import Equilibrium, branches_of, equilibria
from ogdenfit.simulation.pressure_branches import BRANCH_NAMES, ChainBranches

Array = NDArray[np.float64]
Direction = Literal["inflate", "deflate"]

#: pressure samples per branch piece (clustered at both ends, where the folds sit)
PATH_POINTS = 600

SMALL, MIDDLE, BIG = 0, 1, 2


@dataclass(frozen=True)
class PathEvent:
    """One chamber crossing its window along a quasi-static path.

    Attributes
    ----------
    direction : {"inflate", "deflate"}
    chamber : int
        The crossing chamber, 1-based.
    before, after : str
        The chain's state (chamber 1 rightmost) before and after its bit changes.
    switch_volume : float
        Total volume (m^3) where the chamber enters its window (its ``k_i`` changes sign):
        where the simulator changes its bit.
    kind : {"snap", "continuous"}
        Snap: the stable branch ends at a fold before the chamber leaves its window.
    loss_volume : float or None
        Total volume (m^3) at the fold, where the branch loses stability (snap only).
    loss_pressure : float or None
        Pressure (Pa) at the fold.
    loss_stretches : ndarray or None
        Stretches at the fold.
    landed : str
        State after the crossing is complete (after the jump, for a snap).
    at_entry : bool
        The branch is unstable from the chamber's entry into its window on (the loss of
        stability is where its ``k_i`` changes sign, not a fold with ``sum 1/k_i = 0``).
    """

    direction: Direction
    chamber: int
    before: str
    after: str
    switch_volume: float
    kind: str
    loss_volume: float | None
    loss_pressure: float | None
    loss_stretches: Array | None
    landed: str
    at_entry: bool


@dataclass(frozen=True)
class PathPiece:
    """One stable piece of a path: fixed branches, the pressure moving one way.

    Attributes
    ----------
    direction : {"inflate", "deflate"}
    branches : tuple of str
    pressure : ndarray
        Pa, in path order.
    stretches : ndarray, shape (M, N)
    volume : ndarray
        Total volume, m^3.
    """

    direction: Direction
    branches: tuple[str, ...]
    pressure: Array
    stretches: Array
    volume: Array


@dataclass(frozen=True)
class QuasiStaticPath:
    """The stable branches a chain follows under slow inflation, then slow deflation.

    Attributes
    ----------
    events : tuple of PathEvent
        Every window crossing, in path order.
    pieces : tuple of PathPiece
        The stable pieces followed, in path order.
    """

    events: tuple[PathEvent, ...]
    pieces: tuple[PathPiece, ...]

    @property
    def states(self) -> list[str]:
        """The distinct states visited, from rest (as ``Trajectory.states``)."""
        out = [self.events[0].before] if self.events else []
        for e in self.events:
            if e.after != out[-1]:
                out.append(e.after)
        return out


def _state(bits: list[int]) -> str:
    return "".join(str(b) for b in reversed(bits))


def quasi_static_path(chain: Chain, *, points: int = PATH_POINTS) -> QuasiStaticPath:
    """Follow the stable equilibria from rest: inflate until all chambers are big, deflate.

    Parameters
    ----------
    chain : Chain
        Chambers with a maximum and a minimum of p(lam) (bistable); chambers may differ.
    points : int, default PATH_POINTS
        Pressure samples per branch piece; folds are refined by root finding.

    Returns
    -------
    QuasiStaticPath
    """
    br = branches_of(chain)
    n = chain.n
    if np.any(br.n_branches < 3):
        raise ValueError("every chamber needs a maximum and a minimum of p(lam)")
    v0 = np.asarray(chain.volume0, dtype=float)
    combo = [SMALL] * n
    bits = [0] * n
    p_cur = 0.0
    events: list[PathEvent] = []
    pieces: list[PathPiece] = []
    for direction in ("inflate", "deflate"):
        d = 1 if direction == "inflate" else -1
        pending: dict[int, tuple[str, float]] = {}  # chamber in window -> (before, V_switch)
        snapped: dict[int, tuple[float, float, Array, bool]] = {}  # jumped, still in window
        for _ in range(8 * n + 8):
            c = np.array(combo, dtype=np.intp)
            n_mid = int(np.sum(c == MIDDLE))
            s_p = d if n_mid == 0 else -d
            rows = np.arange(n)
            lo = float(np.max(br.p_min[rows, c]))
            hi = float(np.min(br.p_max[rows, c]))
            if d > 0 and n_mid == 0 and np.all(c == BIG):
                p_end = max(p_cur, float(np.max(br.p_max[:, SMALL]))) * 1.05
            else:
                p_end = hi if s_p > 0 else lo
            u = 0.5 * (1.0 - np.cos(np.pi * np.linspace(0.0, 1.0, points)))
            p = p_cur + (p_end - p_cur) * u
            eps = 1e-11 * (p_end - p_cur)  # the branch ends themselves: just inside
            p[0], p[-1] = p[0] + eps, p[-1] - eps
            lam = br.stretch(np.broadcast_to(c, (p.size, n)), p)
            g = np.nansum(br.inverse_stiffness(lam[1:-1]), axis=1)
            wrong = np.flatnonzero(g * s_p * d <= 0) if n_mid else np.array([], dtype=int)
            if n_mid == 1 and wrong.size:
                j = int(wrong[0]) + 1  # index into p
                at_entry = j <= 1
                if not at_entry:

                    def gf(q: float, c: NDArray[np.intp] = c) -> float:
                        la = br.stretch(c[None, :], np.array([q]))
                        return float(np.sum(br.inverse_stiffness(la)))

                    p_f = brentq(gf, p[j - 1], p[j], xtol=1e-12 * abs(p[j]) + 1e-12)
                else:  # lost at once: the chamber's k changed sign on an unstable branch
                    p_f = float(p[0])
                lam_f = br.stretch(c[None, :], np.array([p_f]))[0]
                keep = (p - p_f) * s_p < 0
                pieces.append(_piece(direction, c, p[keep], lam[keep], v0))
                v_f = float(np.sum(v0 * lam_f**3))
                m = int(np.flatnonzero(c == MIDDLE)[0])
                target = combo.copy()
                target[m] = BIG if d > 0 else SMALL
                land = _land(chain, v_f, d, target, lam_f, m)
                new = [BRANCH_NAMES.index(b) for b in land.branches]
                for i in range(n):
                    if new[i] != combo[i]:
                        if new[i] == SMALL:
                            bits[i] = 0
                        elif new[i] == BIG:
                            bits[i] = 1
                        else:
                            bits[i] = 1 if combo[i] == SMALL else 0
                if new[m] == MIDDLE:  # landed inside its window: the crossing goes on
                    snapped[m] = (v_f, float(p_f), lam_f, at_entry)
                else:
                    before, v_sw = pending.pop(m, (_state(bits), v_f))
                    events.append(
                        PathEvent(
                            direction,
                            m + 1,
                            before,
                            _state_after(before, m, d),
                            v_sw,
                            "snap",
                            v_f,
                            float(p_f),
                            lam_f,
                            _state(bits),
                            at_entry,
                        )
                    )
                combo, p_cur = new, float(land.pressure)
                if d < 0 and all(b == SMALL for b in combo):
                    pieces.append(_rest_piece(br, combo, p_cur, points, v0))
                    break
                continue
            pieces.append(_piece(direction, c, p, lam, v0))
            if d > 0 and np.all(c == BIG):
                p_cur = p_end
                break
            if d < 0 and np.all(c == SMALL) and s_p < 0:
                break  # back at rest
            # the branch of some chamber ends at p_end: the one nearest the pump goes first
            ends = np.flatnonzero(
                np.isclose(
                    br.p_max[rows, c] if s_p > 0 else br.p_min[rows, c], p_end, rtol=1e-12, atol=0.0
                )
            )
            mid = [int(i) for i in ends if c[i] == MIDDLE]
            m = mid[0] if mid else int(ends[0])  # a chamber leaving its window first
            v_here = float(np.sum(v0 * lam[-1] ** 3))
            if c[m] == MIDDLE:  # leaves its window while stable: continuous
                combo[m] = BIG if d > 0 else SMALL
                before, v_sw = pending.pop(m)
                bits[m] = 1 if d > 0 else 0
                if m in snapped:  # it jumped on the way
                    v_f, p_f, lam_f, at_entry = snapped.pop(m)
                    events.append(
                        PathEvent(
                            direction,
                            m + 1,
                            before,
                            _state(bits),
                            v_sw,
                            "snap",
                            v_f,
                            p_f,
                            lam_f,
                            _state(bits),
                            at_entry,
                        )
                    )
                else:
                    events.append(
                        PathEvent(
                            direction,
                            m + 1,
                            before,
                            _state(bits),
                            v_sw,
                            "continuous",
                            None,
                            None,
                            None,
                            _state(bits),
                            False,
                        )
                    )
            else:  # enters its window: the simulator's bit changes here
                before = _state(bits)
                combo[m] = MIDDLE
                bits[m] = 1 if d > 0 else 0
                pending[m] = (before, v_here)
            p_cur = p_end
        else:
            raise RuntimeError(f"the {direction} path did not end after {8 * n + 8} pieces")
    return QuasiStaticPath(tuple(events), tuple(pieces))


def _rest_piece(
    br: ChainBranches, combo: list[int], p_cur: float, points: int, v0: Array
) -> PathPiece:
    c = np.array(combo, dtype=np.intp)
    p = np.linspace(p_cur, 0.0, points)
    lam = br.stretch(np.broadcast_to(c, (points, c.size)), p)
    return _piece("deflate", c, p, lam, v0)


def _state_after(before: str, m: int, d: int) -> str:
    bits = [int(ch) for ch in reversed(before)]
    bits[m] = 1 if d > 0 else 0
    return _state(bits)


def _piece(direction: str, c: NDArray[np.intp], p: Array, lam: Array, v0: Array) -> PathPiece:
    lam = np.asarray(lam, dtype=float)
    return PathPiece(
        direction,  # type: ignore[arg-type]
        tuple(BRANCH_NAMES[int(b)] for b in c),
        np.asarray(p, dtype=float),
        lam,
        np.sum(v0 * lam**3, axis=1) if lam.size else np.zeros(0),
    )


def _land(
    chain: Chain, v_fold: float, d: int, target: list[int], lam_f: Array, m: int
) -> Equilibrium:
    """The stable equilibrium a snap at ``v_fold`` lands in (see the module docstring).

    Only equilibria where the snapping chamber ``m`` has moved on (grown on inflation,
    shrunk on deflation, by more than 0.1 % in stretch) are candidates.
    """
    eqs = [
        e
        for e in equilibria(chain, v_fold * (1.0 + d * 1e-9))
        if e.stable and d * np.log(e.stretches[m] / lam_f[m]) > 1e-3
    ]
    if not eqs:
        raise RuntimeError(f"no stable equilibrium at the fold volume {v_fold:.6g} m^3")

    def score(e: Equilibrium) -> tuple[int, float]:
        b = [BRANCH_NAMES.index(x) for x in e.branches]
        diff = sum(int(bi != ti) for bi, ti in zip(b, target, strict=True))
        dist = float(np.linalg.norm(np.log(e.stretches / lam_f)))
        return diff, dist

    return min(eqs, key=score)


def fold_check(chain: Chain, event: PathEvent, rel: float = 1e-5) -> tuple[float, float]:
    """At a snap's fold: ``sum_i 1/k_i`` and ``dV_tot/dp`` by central differences.

    Parameters
    ----------
    chain : Chain
    event : PathEvent
        A snap.
    rel : float
        Relative pressure step.

    Returns
    -------
    (float, float)
        ``sum 1/k_i`` at the fold and the finite-difference ``dV_tot/dp`` (m^3/Pa), each
        divided by ``sum |1/k_i|`` (dimensionless; both ~0 at a fold).
    """
    if event.loss_stretches is None or event.loss_pressure is None:
        raise ValueError("not a snap")
    br = branches_of(chain)
    lam = event.loss_stretches
    p, dp = br.pressures_slopes(lam[None, :])
    slope = dp[0]
    c = np.where(slope < 0, MIDDLE, np.where(lam < br.lam_hi[:, SMALL], SMALL, BIG))
    inv = br.inverse_stiffness(lam[None, :])[0]
    scale = float(np.sum(np.abs(inv)))
    h = rel * event.loss_pressure
    q = np.array([event.loss_pressure - h, event.loss_pressure + h])
    la = br.stretch(np.broadcast_to(c, (2, chain.n)), q)
    v = np.sum(np.asarray(chain.volume0) * la**3, axis=1)
    return float(np.sum(inv)) / scale, float((v[1] - v[0]) / (2 * h)) / scale
