"""Limit points of fitted chambers with propagated uncertainty (delta method).

At a limit point ``dp/dlam = 0``. With ``p = K T(lam; theta)`` (``K = s (1 + c) d0/r0``),
implicit differentiation of ``T'(lam*(theta); theta) = 0`` gives

    ``d lam* / d theta = -(d T' / d theta) / T''``          (at ``lam*``)
    ``d p* / d theta   = K dT/d theta``  (the ``T'`` term vanishes) ,
    ``d p* / d c = s (d0/r0) T``,   ``d p* / d s = (1 + c)(d0/r0) T``

``dT/dtheta`` is the law's analytic ``tension_gradient``; ``dT'/dtheta`` is its central
difference in ``lam`` (relative step 1e-5: truncation ~1e-10, well below any standard error).
The covariance of ``(lam_A, p_A, lam_B, p_B)`` is ``G C G^T``. The extrema themselves come from
:meth:`ogdenfit.Chamber.limit_points` (bracketed root finding).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ogdenfit.chamber import Chamber
from ogdenfit.core.formatting import json_number as _num
from ogdenfit.fitting.problem import Problem

Array = NDArray[np.float64]

_H = 1e-5

#: label of the pseudo-chamber used when a slot has no inflation data (p is then T itself)
TENSION = "tension (d0/r0 = 1)"


@dataclass(frozen=True)
class LimitPointEstimate:
    """Limit points of one fitted chamber with standard errors (delta method).

    Attributes
    ----------
    chamber : str
        Chamber id (or a tension pseudo-chamber with ``d0/r0 = 1`` when there was no
        inflation data: its "pressures" are then the tension ``T``, Pa).
    r0, d0 : float
        Geometry used, m (``d0`` includes a fitted overall scale).
    c : float
        Asymmetry factor.
    lam_a, p_a, lam_b, p_b : float or None
        Stretch and pressure (Pa) of the maximum A and the following minimum B; None when
        absent (monotone curve, or no minimum after A).
    lam_a_err, p_a_err, lam_b_err, p_b_err : float
        One-standard-deviation errors propagated from the parameter covariance.
    names : tuple of str
        Order of the rows of :attr:`covariance` (the quantities present).
    covariance : tuple of tuples
        Covariance of the quantities in :attr:`names`.
    """

    chamber: str
    r0: float
    d0: float
    c: float
    lam_a: float | None
    p_a: float | None
    lam_b: float | None
    p_b: float | None
    lam_a_err: float = math.nan
    p_a_err: float = math.nan
    lam_b_err: float = math.nan
    p_b_err: float = math.nan
    names: tuple[str, ...] = ()
    covariance: tuple[tuple[float, ...], ...] = ()

    @property
    def shape(self) -> str:
        """``"bistable"``, ``"maximum only"`` or ``"monotone"``."""
        if self.lam_a is None:
            return "monotone"
        return "bistable" if self.lam_b is not None else "maximum only"

    def to_dict(self) -> dict[str, Any]:
        keys = ("lam_a", "p_a", "lam_b", "p_b")
        d: dict[str, Any] = {"chamber": self.chamber, "r0_m": self.r0, "d0_m": self.d0, "c": self.c}
        for k in keys:
            d[k] = _num(getattr(self, k))
            d[f"{k}_err"] = _num(getattr(self, f"{k}_err"))
        return d


def _law_gradients(problem: Problem, slot: int, law, lam: float) -> tuple[Array, Array]:
    """``dT/dtheta_law`` and ``dT'/dtheta_law`` at ``lam`` restricted to free law parameters."""
    g0 = law.tension_gradient(np.array([lam]))[:, 0]
    gp = law.tension_gradient(np.array([lam * (1 + _H)]))[:, 0]
    gm = law.tension_gradient(np.array([lam * (1 - _H)]))[:, 0]
    dg = (gp - gm) / (2 * lam * _H)
    free = problem._free[problem._law_cols(slot)]
    return g0[free], dg[free]


def limit_point_estimates(
    problem: Problem, theta: Array, cov: Array
) -> tuple[LimitPointEstimate, ...]:
    """Limit points of every inflation chamber (or of the tension when there is none).

    Parameters
    ----------
    problem : Problem
    theta : ndarray
        Fitted free parameters.
    cov : ndarray
        Their covariance (p, p).
    """
    un = problem.unpack(theta)
    obs = problem.observations
    p = problem.n_params
    out = []
    for slot_i, slot in enumerate(problem.slots):
        law = un.laws[slot]
        chambers = [c for c in problem.inflation_chambers if slot == "*" or c == slot] or [TENSION]
        lp_t = Chamber(law, r0=1.0, d0=1.0).limit_points()
        cols = problem.slot_columns(slot_i)
        pts: list[tuple[str, float, Array, float, Array]] = []  # name, lam, dlam, T, dT
        if lp_t is not None:
            for name, lam in (("a", lp_t.lam_a), ("b", lp_t.lam_b)):
                if lam is None:
                    continue
                g_t, g_tp = _law_gradients(problem, slot_i, law, lam)
                t2 = float(law.tension(lam, 2))
                dlam = np.zeros(p)
                dtt = np.zeros(p)
                dlam[cols] = -g_tp / t2 if t2 != 0 else np.nan
                dtt[cols] = g_t
                pts.append((name, lam, dlam, float(law.tension(lam)), dtt))
        for c in chambers:
            if c == TENSION:
                r0, d0, asym, k_geo = 1.0, 1.0, 0.0, 1.0
            else:
                r0, d0 = obs.geometry[c]
                asym = un.asymmetry.get(c, 0.0)
                k_geo = d0 / r0
            mult = un.scale * (1.0 + asym) * k_geo
            vals: dict[str, float | None] = dict.fromkeys(("lam_a", "p_a", "lam_b", "p_b"))
            grads = []
            ccol = problem.asymmetry_column(c) if c != TENSION else None
            scol = problem.scale_column() if c != TENSION else None
            for name, lam, dlam, tval, dtt in pts:
                dp = mult * dtt
                if ccol is not None:
                    dp[ccol] = un.scale * k_geo * tval
                if scol is not None:
                    dp[scol] = (1.0 + asym) * k_geo * tval
                vals[f"lam_{name}"] = float(lam)
                vals[f"p_{name}"] = float(mult * tval)
                grads += [dlam, dp]
            g = np.array(grads) if grads else np.zeros((0, p))
            with np.errstate(invalid="ignore"):
                c4 = (
                    g @ np.where(np.isfinite(cov), cov, np.nan) @ g.T if grads else np.zeros((0, 0))
                )
            err = np.sqrt(np.clip(np.diag(c4), 0, None)) if grads else np.zeros(0)
            keys = [k for k in ("lam_a", "p_a", "lam_b", "p_b") if vals[k] is not None]
            errs = dict(zip(keys, err.tolist(), strict=True))
            out.append(
                LimitPointEstimate(
                    chamber=c if slot == "*" or c != TENSION else f"{TENSION} of {slot}",
                    r0=r0,
                    d0=d0 * un.scale if c != TENSION else d0,
                    c=asym,
                    lam_a=vals["lam_a"],
                    p_a=vals["p_a"],
                    lam_b=vals["lam_b"],
                    p_b=vals["p_b"],
                    lam_a_err=errs.get("lam_a", math.nan),
                    p_a_err=errs.get("p_a", math.nan),
                    lam_b_err=errs.get("lam_b", math.nan),
                    p_b_err=errs.get("p_b", math.nan),
                    names=tuple(keys),
                    covariance=tuple(tuple(float(x) for x in row) for row in c4),
                )
            )
    return tuple(out)
