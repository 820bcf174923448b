"""The (lam1, lam2) plane of a two-chamber chain: the paper's Fig. 2a, and Fig. 2b with a run.

The equilibria at zero inflow are the points where both chambers hold one pressure,
``p_1(lam_1) = p_2(lam_2)``. For every pair of branches (small, middle, big) this is a curve;
:func:`equilibrium_plane` draws it solid where the equilibrium is stable and dashed where
it is not (the closed-form verdict,
:func:`~ogdenfit.simulation.linear_stability.stable_from_stiffness`), the curves of constant
total volume ``V01 lam1^3 + V02 lam2^3`` as thin lines, the limit points (a chamber's
``k_i`` changing sign: ``lam_i = lam_A`` or ``lam_B``, squares) and the folds of the total
volume along the curve (``sum 1/k_i = 0``, circles). ``trajectory=`` lays a simulated run's
(lam1, lam2) path over it with its transitions marked (Fig. 2b).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.simulation.chain import Chain
from ogdenfit.simulation.equilibrium_search import branches_of
from ogdenfit.simulation.linear_stability import stable_from_stiffness
from ogdenfit.simulation.trajectory import Trajectory

Array = NDArray[np.float64]


def equilibrium_curves(chain: Chain, lam_max: float = 7.0, points: int = 1500) -> list[dict]:
    """The curves of equilibria ``p_1(lam_1) = p_2(lam_2)`` of a two-chamber chain.

    Parameters
    ----------
    chain : Chain
        Two chambers (any ``c_i``).
    lam_max : float, default 7
        Largest stretch drawn.
    points : int
        Samples of ``lam_1`` per branch of chamber 1.

    Returns
    -------
    list of dict
        One per pair of branches with points: ``branches`` (b1, b2 indices), ``stretches``
        (M, 2), ``pressure`` (Pa), ``stable`` (bool, M), ``fold`` (bool, M-1: ``sum 1/k``
        changes sign between neighbours), ``volume`` (m^3).
    """
    if chain.n != 2:
        raise ValueError(f"the (lam1, lam2) plane needs two chambers; got {chain.n}")
    br = branches_of(chain)
    v0 = np.asarray(chain.volume0, dtype=float)
    out = []
    for b1 in range(int(br.n_branches[0])):
        lo, hi = br.lam_lo[0, b1], min(br.lam_hi[0, b1], lam_max)
        if not lo < hi:
            continue
        u = 0.5 * (1.0 - np.cos(np.pi * np.linspace(0.0, 1.0, points)))
        lam1 = lo + (hi - lo) * u
        p = np.asarray(chain.chambers[0].pressure(lam1), dtype=float)
        for b2 in range(int(br.n_branches[1])):
            combo = np.broadcast_to(np.array([b1, b2], dtype=np.intp), (points, 2))
            lam2 = br.stretch(combo, p)[:, 1]
            ok = np.isfinite(lam2) & (lam2 <= lam_max)
            if np.count_nonzero(ok) < 2:
                continue
            lam = np.column_stack([lam1, lam2])[ok]
            inv = br.inverse_stiffness(lam)
            with np.errstate(divide="ignore"):
                k = 1.0 / inv
            g = np.sum(inv, axis=1)
            # round-off at a flat extremum can give a slope of the wrong sign: no fold there
            want = np.where(br.rising[[0, 1], [b1, b2]], 1.0, -1.0)
            valid = np.all(np.sign(inv) == want, axis=1) & np.all(np.isfinite(inv), axis=1)
            out.append(
                {
                    "branches": (b1, b2),
                    "stretches": lam,
                    "pressure": p[ok],
                    "stable": np.asarray(stable_from_stiffness(k), dtype=bool),
                    "fold": (np.sign(g[1:]) * np.sign(g[:-1]) < 0) & valid[1:] & valid[:-1],
                    "volume": lam**3 @ v0,
                }
            )
    return out


def equilibrium_plane(
    chain: Chain,
    ax: Any = None,
    *,
    trajectory: Trajectory | None = None,
    volumes: ArrayLike | None = None,
    lam_max: float = 7.0,
) -> Any:
    """Draw the paper's Fig. 2a (and 2b with ``trajectory``) for a two-chamber chain.

    Parameters
    ----------
    chain : Chain
        Two chambers, equal or not (``c = (0, 0.3)``).
    ax : matplotlib Axes, optional
        Drawn into; a new figure when None.
    trajectory : Trajectory, optional
        A simulated run of ``chain``: its (lam1, lam2) path and its transitions (crosses).
    volumes : array_like, optional
        Total volumes (m^3) of the constant-volume curves; default 12 log-spaced levels
        from ``2 V0`` to the largest volume in the frame.
    lam_max : float, default 7
        Axis limit (stretch).

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 5.0))
    v0 = np.asarray(chain.volume0, dtype=float)
    g1 = np.linspace(1.0, lam_max, 300)
    l1, l2 = np.meshgrid(g1, g1)
    vt = v0[0] * l1**3 + v0[1] * l2**3
    if volumes is None:
        volumes = np.geomspace(1.2 * v0.sum(), 0.9 * float(vt.max()), 12)
    ax.contour(
        l1, l2, vt, levels=np.sort(np.asarray(volumes, dtype=float)), colors="0.75", linewidths=0.6
    )
    labelled = {"stable": False, "unstable": False}
    for cur in equilibrium_curves(chain, lam_max=lam_max):
        lam, st = cur["stretches"], cur["stable"]
        for flag, style, name in ((True, "-", "stable"), (False, "--", "unstable")):
            y = np.where(st == flag, lam[:, 1], np.nan)
            ax.plot(
                lam[:, 0],
                y,
                style,
                color="k" if flag else "tab:red",
                lw=1.6,
                label=None if labelled[name] else f"{name} equilibria",
            )
            labelled[name] = True
        f = np.flatnonzero(cur["fold"])
        if f.size:
            ax.plot(lam[f, 0], lam[f, 1], "o", mfc="none", mec="tab:blue", ms=7)
    for i, lp in enumerate(chain.limit_points):  # k_i changes sign: lam_A and lam_B
        if lp is None:
            continue
        for lam_i in (lp.lam_a, lp.lam_b):
            if lam_i is None or lam_i > lam_max:
                continue
            _mark_limit(ax, chain, i, float(lam_i), lam_max)
    if trajectory is not None:
        fr = trajectory.frame
        ax.plot(fr["stretch_1"], fr["stretch_2"], color="tab:green", lw=1.0, label="trajectory")
        t = trajectory.transitions()
        if len(t):
            at = trajectory.at(np.asarray(t["time"], dtype=float))
            ax.plot(
                at["stretch_1"],
                at["stretch_2"],
                "x",
                color="tab:green",
                ms=8,
                mew=2,
                label="transitions",
            )
    ax.set_xlim(1.0, lam_max)
    ax.set_ylim(1.0, lam_max)
    ax.set_xlabel("stretch $\\lambda_1$")
    ax.set_ylabel("stretch $\\lambda_2$")
    ax.legend(loc="upper left", fontsize=8)
    return ax


def _mark_limit(ax: Any, chain: Chain, i: int, lam_i: float, lam_max: float) -> None:
    """Squares where chamber ``i`` sits at its extremum ``lam_i`` on a curve of equilibria."""
    br = branches_of(chain)
    p = float(chain.chambers[i].pressure(lam_i))
    j = 1 - i
    for b in range(int(br.n_branches[j])):
        combo = np.array([[b, b]], dtype=np.intp)
        lam_j = br.stretch(combo, np.array([p]))[0, j]
        if np.isfinite(lam_j) and lam_j <= lam_max:
            xy = (lam_i, lam_j) if i == 0 else (lam_j, lam_i)
            ax.plot(*xy, "s", mfc="none", mec="tab:purple", ms=6)
