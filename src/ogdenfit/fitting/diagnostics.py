"""What a fit's numbers mean: covariance, identifiability, bounds, vanishing terms, residual
patterns. Pure functions of a :class:`~ogdenfit.fitting.problem.Problem` and a solution.

* :func:`covariance` -- ``(J^T J)^-1`` of the weighted residual's Jacobian in the physical
  parameters, computed by an SVD of the column-scaled Jacobian (so that Pa and dimensionless
  parameters are treated alike); optionally scaled by the reduced chi-square.
* :func:`bound_warnings`, :func:`correlation_warnings`, :func:`identifiability_warnings`,
  :func:`vanishing_term_warnings` -- one sentence per problem found.
* :func:`block_statistics` -- RMSE per chamber/kind/branch block and a Wald-Wolfowitz runs test
  of the residual signs along the stretch: too few runs means the residuals are systematic,
  i.e. the law cannot follow the shape of these data (model error, not noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.stats import norm

from ogdenfit.fitting.problem import Problem

Array = NDArray[np.float64]

#: |correlation| above which a pair is reported
CORRELATION_THRESHOLD = 0.95
#: singular value ratio (of the column-scaled Jacobian) below which a direction is unidentifiable
RANK_TOLERANCE = 1e-9
#: ... and below which it is called poorly identified
ILL_CONDITIONED = 1e-6
#: an Ogden term contributing less than this fraction of the weighted response "vanishes"
VANISHING_TERM = 1e-3
#: runs-test p-value below which residuals are called systematic
RUNS_P = 0.01


@dataclass(frozen=True)
class CovarianceInfo:
    """Covariance of the free physical parameters and how it was obtained."""

    matrix: Array
    singular_values: Array  # of the column-scaled weighted Jacobian, descending
    vt: Array  # right singular vectors (rows), in column-scaled coordinates
    rank: int
    scaled: bool
    factor: float  # the multiplier applied (reduced chi-square, or 1)


def covariance(jac: Array, *, scale: bool, redchi: float) -> CovarianceInfo:
    """Covariance ``factor * (J^T J)^+`` from the weighted Jacobian ``jac`` (n, p).

    Rank-deficient directions (singular value below ``RANK_TOLERANCE`` times the largest, after
    scaling each column to unit norm) are dropped from the pseudo-inverse; their variance is
    reported as infinite on the parameters they involve.
    """
    norms = np.linalg.norm(jac, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    u, s, vt = np.linalg.svd(jac / norms, full_matrices=False)
    keep = s > RANK_TOLERANCE * (s[0] if s.size else 1.0)
    rank = int(keep.sum())
    inv = (vt[keep].T / s[keep] ** 2) @ vt[keep]
    cov = inv / np.outer(norms, norms)
    if rank < s.size:
        null = np.abs(vt[~keep]).max(axis=0) > 1e-3
        cov[null, :] = np.nan
        cov[:, null] = np.nan
        cov[np.ix_(null, null)] = np.where(np.eye(int(null.sum())) > 0, np.inf, np.nan)
    factor = float(redchi) if scale else 1.0
    return CovarianceInfo(cov * factor, s, vt, rank, bool(scale), factor)


def correlation(cov: Array) -> Array:
    """Correlation matrix of a covariance (NaN where a variance is not finite)."""
    d = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(d, d)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, 1.0)
    return corr


def bound_warnings(problem: Problem, u: Array, active: Array | None) -> list[str]:
    """Free parameters whose internal coordinate sits on its box (stability or spec bound)."""
    lo, hi = problem.internal_bounds(u)
    out = []
    for i, name in enumerate(problem.names):
        at_lo = np.isfinite(lo[i]) and u[i] - lo[i] <= 1e-7 * (1.0 + abs(lo[i]))
        at_hi = np.isfinite(hi[i]) and hi[i] - u[i] <= 1e-7 * (1.0 + abs(hi[i]))
        if active is not None and i < len(active):
            at_lo = at_lo or active[i] < 0
            at_hi = at_hi or active[i] > 0
        if not (at_lo or at_hi):
            continue
        iname = problem.internal_names[i]
        side = "lower" if at_lo else "upper"
        bound = lo[i] if at_lo else hi[i]
        why = _bound_reason(problem, name, iname, side)
        out.append(
            f"{name} is at the {side} bound of its fit coordinate ({iname} = {bound:.6g}){why}; "
            "its standard error is not meaningful"
        )
    return out


def _bound_reason(problem: Problem, name: str, iname: str, side: str) -> str:
    base = name.split("[")[0]
    fam = problem.family
    if fam == "mooney-rivlin" and side == "lower":
        return f": the stability condition {base} >= 0 is active (the data would prefer {base} < 0)"
    if fam == "yeoh" and side == "lower" and base in ("c20", "c30"):
        return ": a stability condition of the Yeoh law is active"
    if fam == "ogden" and base.startswith("mu_") and side == "lower":
        return ": the term's modulus shrank to the floor (the term vanishes)"
    if fam == "ogden" and base.startswith("alpha_"):
        return ": the exponent reached its limit"
    if fam == "gent" and base == "jm" and side == "lower":
        return ": jm is pressed against the data's largest I1 - 3 (lock-up)"
    return ""


def correlation_warnings(names: tuple[str, ...], corr: Array, threshold: float) -> list[str]:
    """Pairs of parameters with ``|correlation| >= threshold`` (strongest first, at most 6)."""
    pairs = []
    p = len(names)
    for i in range(p):
        for j in range(i + 1, p):
            r = corr[i, j]
            if np.isfinite(r) and abs(r) >= threshold:
                pairs.append((abs(r), names[i], names[j], r))
    pairs.sort(reverse=True)
    if not pairs:
        return []
    shown = ", ".join(f"{a}/{b} {r:+.4f}" for _, a, b, r in pairs[:6])
    more = f" and {len(pairs) - 6} more" if len(pairs) > 6 else ""
    return [
        f"strongly correlated parameters (|r| >= {threshold}): {shown}{more}; the data "
        "constrain combinations of them better than each one"
    ]


def identifiability_warnings(names: tuple[str, ...], info: CovarianceInfo) -> list[str]:
    """Directions of parameter space the data do not (or barely) determine."""
    s = info.singular_values
    if s.size == 0:
        return []
    out = []
    for k in range(s.size):
        ratio = s[k] / s[0]
        if ratio >= ILL_CONDITIONED:
            continue
        vec = info.vt[k]
        top = np.argsort(-np.abs(vec))[:3]
        combo = " ".join(f"{vec[i]:+.2f}*{names[i]}" for i in top if abs(vec[i]) > 0.05)
        kind = "unidentifiable" if ratio < RANK_TOLERANCE else "poorly identified"
        out.append(
            f"{kind} parameter combination ({combo}, in units of each parameter's sensitivity; "
            f"singular value ratio {ratio:.2g}): the data cannot separate these parameters"
        )
    return out


def vanishing_term_warnings(problem: Problem, theta: Array, jac: Array) -> list[str]:
    """Ogden terms whose share of the weighted response is below ``VANISHING_TERM``."""
    if problem.family != "ogden":
        return []
    total = np.linalg.norm(problem.model(theta) / problem.sigma)
    if total == 0:
        return []
    out = []
    for i, name in enumerate(problem.names):
        base = name.split("[")[0]
        if not base.startswith("mu_"):
            continue
        share = float(np.linalg.norm(jac[:, i] * theta[i]) / total)
        if share < VANISHING_TERM:
            k = base.split("_")[1]
            where = name[len(base) :]
            out.append(
                f"Ogden term {k}{where} vanishes: it carries {share:.2%} of the fitted response "
                f"(mu_{k} = {theta[i]:.4g} Pa); a law with fewer terms fits as well"
            )
    return out


@dataclass(frozen=True)
class BlockStat:
    """Fit quality of one chamber/kind/branch block."""

    chamber: str
    kind: str
    branch: str
    n: int
    rmse: float  # Pa
    rel_rmse: float  # RMSE / max|value|
    runs: int
    expected_runs: float
    p_runs: float  # one-sided: probability of this few runs by chance (NaN when too few points)

    @property
    def systematic(self) -> bool:
        return bool(np.isfinite(self.p_runs) and self.p_runs < RUNS_P)


def runs_test(signs: Array) -> tuple[int, float, float]:
    """Wald-Wolfowitz runs test of a sequence of +1/-1 (zeros removed).

    Returns the number of runs, its expectation under randomness and the one-sided p-value of
    so few runs (normal approximation with continuity correction; NaN below 8 signs).
    """
    s = np.asarray(signs)
    s = s[s != 0]
    n = s.size
    if n == 0:
        return 0, math.nan, math.nan
    runs = 1 + int(np.sum(s[1:] != s[:-1]))
    n1 = int(np.sum(s > 0))
    n2 = n - n1
    if n < 8:
        return runs, 2.0 * n1 * n2 / n + 1.0, math.nan
    if n1 == 0 or n2 == 0:
        # one sign throughout: as unlikely as n fair coins all alike
        return runs, 1.0 + (n - 1) / 2.0, float(0.5 ** (n - 1))
    mu = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    z = (runs + 0.5 - mu) / math.sqrt(var)
    return runs, mu, float(norm.cdf(z))


def block_statistics(problem: Problem, theta: Array) -> tuple[BlockStat, ...]:
    """RMSE and runs test of every chamber/kind/branch block."""
    obs = problem.observations
    raw = problem.model(theta) - problem.data
    out = []
    keys = dict.fromkeys(
        zip(obs.chamber.tolist(), obs.kind.tolist(), obs.branch.tolist(), strict=True)
    )
    for c, k, b in keys:
        idx = np.flatnonzero((obs.chamber == c) & (obs.kind == k) & (obs.branch == b))
        order = idx[np.argsort(obs.stretch[idx], kind="stable")]
        r = raw[order]
        scale = float(np.max(np.abs(problem.data[idx])))
        tiny = 1e-9 * scale
        signs = np.where(r > tiny, 1, np.where(r < -tiny, -1, 0))
        runs, expected, p = runs_test(signs)
        rmse = float(np.sqrt(np.mean(r * r)))
        out.append(
            BlockStat(
                c, k, b, int(idx.size), rmse, rmse / scale if scale else math.nan, runs, expected, p
            )
        )
    return tuple(out)


def systematic_warnings(blocks: tuple[BlockStat, ...]) -> list[str]:
    """One warning naming the blocks whose residuals follow a pattern."""
    bad = [b for b in blocks if b.systematic]
    if not bad:
        return []
    items = "; ".join(
        f"{b.chamber}/{b.kind}/{b.branch}: {b.runs} runs of signs in {b.n} points "
        f"(about {b.expected_runs:.1f} expected, p = {b.p_runs:.2g}), RMSE {b.rel_rmse:.1%} of "
        "the largest value"
        for b in bad
    )
    return [
        f"systematic residuals (runs test p < {RUNS_P}) in {items}: the law does not follow "
        "the shape of these data; the standard errors describe noise, not this model error"
    ]
