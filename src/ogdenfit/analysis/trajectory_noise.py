"""Noise levels of a recording for a trajectory fit: estimated from the frames, or given.

The estimate needs no model of the chain. Each interior frame ``k`` is compared with the
cubic through its four neighbours ``k-2, k-1, k+1, k+2`` (Lagrange weights ``L_j`` at
``t_k``, irregular gaps allowed): ``e_k = x_k - sum_j L_j x_j``. For independent noise of sd
``s`` that difference has sd ``s sqrt(1 + sum_j L_j**2)``, and where the signal is smooth on
the scale of a few frame gaps the signal itself cancels (to its fourth derivative). The sd
is modelled per chamber as

    ``s(x)**2 = a**2 + (b x)**2``

(a floor plus a relative part, as a tracked radius or a transducer gives): the frames are
binned by ``|x|``, each bin's sd is the scaled median absolute difference (robust against the
few frames that straddle a snap), and ``a**2, b**2 >= 0`` are fitted to the bins by
non-negative least squares.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

__all__ = ["NoiseLevels", "estimate_noise", "noise_levels", "residual_noise"]

#: normal consistency factor of the median absolute deviation
MAD_SCALE = 1.482602218505602
#: frames per bin of the sd-versus-level fit (fewer frames: fewer bins)
FRAMES_PER_BIN = 150
MAX_BINS = 12
#: frames per bin when fitting residuals (independent deviates: smaller bins suffice)
RESIDUAL_FRAMES_PER_BIN = 50
#: an estimated sd below this fraction of the signal's largest value is round-off: the
#: recording is noise-free and needs noise= given
NOISE_FREE = 1e-9


@dataclass(frozen=True)
class NoiseLevels:
    """Per-frame noise sd of the recorded stretches and pressures.

    Attributes
    ----------
    stretch : ndarray, shape (M, N)
        sd of each recorded stretch (dimensionless).
    pressure : ndarray or None, shape (M, N)
        sd of each recorded pressure, Pa (NaN for chambers without a pressure column);
        None when the recording has none.
    source : str
        ``"estimated"`` or ``"given"``.
    model : dict
        The fitted ``(a, b)`` per chamber and observable (``s**2 = a**2 + (b x)**2``), or the
        given values described.
    """

    stretch: Array
    pressure: Array | None
    source: str
    model: Mapping[str, Any]

    def describe(self) -> str:
        """One line: where the noise levels came from."""
        if self.source == "given":
            return "noise levels given by the caller"
        head = (
            "noise estimated from the residuals of a first fit"
            if self.source == "fit residuals"
            else "noise estimated from the frames (neighbour differences)"
        )
        parts = []
        for key in ("stretch", "pressure"):
            for i, (a, b) in enumerate(self.model.get(key, ())):
                if a is None:
                    continue
                unit = " Pa" if key == "pressure" else ""
                parts.append(f"{key}_{i + 1}: sd^2 = ({a:.3g}{unit})^2 + ({b:.3g} x)^2")
        return head + ": " + "; ".join(parts)


def _level_fit(t: Array, x: Array) -> tuple[float, float]:
    """``(a, b)`` of ``sd(x)**2 = a**2 + (b x)**2`` from neighbour differences."""
    ok = np.isfinite(x)
    t, x = t[ok], x[ok]
    if x.size < 12:
        raise ValueError(f"too few finite frames ({x.size}) to estimate the noise")
    # Lagrange weights of the cubic through frames k-2, k-1, k+1, k+2, evaluated at t_k
    tk = t[2:-2]
    nb = np.stack([t[:-4], t[1:-3], t[3:-1], t[4:]])
    xs = np.stack([x[:-4], x[1:-3], x[3:-1], x[4:]])
    lw = np.ones_like(nb)
    for j in range(4):
        for m in range(4):
            if m != j:
                lw[j] *= (tk - nb[m]) / (nb[j] - nb[m])
    e = x[2:-2] - np.sum(lw * xs, axis=0)
    z = e / np.sqrt(1.0 + np.sum(lw**2, axis=0))
    return _binned_fit(np.abs(x[2:-2]), z)


def _binned_fit(
    level: Array, z: Array, frames_per_bin: int = FRAMES_PER_BIN
) -> tuple[float, float]:
    """``(a, b)`` of ``sd**2 = a**2 + (b level)**2`` from zero-mean deviates ``z``: binned
    by level, each bin's scaled MAD, relative non-negative least squares."""
    n_bins = int(np.clip(z.size // frames_per_bin, 1, MAX_BINS))
    order = np.argsort(level)
    rows, rhs = [], []
    for chunk in np.array_split(order, n_bins):
        if chunk.size < 5:
            continue
        s = MAD_SCALE * float(np.median(np.abs(z[chunk] - np.median(z[chunk]))))
        xm = float(np.median(level[chunk]))
        rows.append((1.0, xm**2))
        rhs.append(s**2)
    a_mat = np.array(rows)
    b_vec = np.array(rhs)
    if len(rows) == 1 or np.ptp(a_mat[:, 1]) <= 1e-12 * max(float(a_mat[:, 1].max()), 1e-300):
        return float(np.sqrt(np.mean(b_vec))), 0.0
    if not np.all(b_vec > 0):
        return float(np.sqrt(np.mean(b_vec))), 0.0
    # a bin's variance estimate has an sd proportional to the variance itself: weigh each
    # row by its inverse (relative least squares), or the high-level bins decide the floor
    w = 1.0 / b_vec
    a_mat = a_mat * w[:, None]
    b_vec = b_vec * w
    from scipy.optimize import nnls

    coef, _ = nnls(a_mat, b_vec)
    return float(np.sqrt(coef[0])), float(np.sqrt(coef[1]))


def estimate_noise(recording: Any) -> NoiseLevels:
    """Estimate the noise sd of every recorded stretch and pressure (see the module notes).

    Parameters
    ----------
    recording : Recording

    Returns
    -------
    NoiseLevels
    """
    t = np.asarray(recording.time, dtype=float)
    lam = np.asarray(recording.stretch, dtype=float)
    n = lam.shape[1]
    model: dict[str, Any] = {"stretch": [], "pressure": []}
    sd_l = np.empty_like(lam)
    for i in range(n):
        a, b = _level_fit(t, lam[:, i])
        model["stretch"].append((a, b))
        sd_l[:, i] = np.sqrt(a**2 + (b * lam[:, i]) ** 2)
    p = recording.pressure
    sd_p = None
    if p is not None:
        p = np.asarray(p, dtype=float)
        sd_p = np.full_like(p, np.nan)
        for i in range(n):
            if not np.isfinite(p[:, i]).any():
                model["pressure"].append((None, None))
                continue
            a, b = _level_fit(t, p[:, i])
            model["pressure"].append((a, b))
            sd_p[:, i] = np.sqrt(a**2 + (b * p[:, i]) ** 2)
    _floor(sd_l, "stretch", lam)
    if sd_p is not None:
        _floor(sd_p, "pressure", p)
    return NoiseLevels(sd_l, sd_p, "estimated", model)


def residual_noise(
    recording: Any, stretch_residual: Array, pressure_residual: Array | None = None
) -> NoiseLevels:
    """Noise levels from the residuals of a fit (recorded minus simulated).

    The same floor-plus-relative model per chamber as :func:`estimate_noise`, fitted to the
    residuals binned by the recorded level. Used by a trajectory fit when the neighbour
    differences cannot see the noise (frames sparse against the signal's curvature: the
    cubic through the neighbours no longer cancels it).

    Parameters
    ----------
    recording : Recording
    stretch_residual : ndarray, shape (M, N)
        Recorded minus simulated stretch.
    pressure_residual : ndarray, shape (M, N), optional
        Recorded minus simulated pressure, Pa (NaN where not recorded).
    """
    lam = np.asarray(recording.stretch, dtype=float)
    model: dict[str, Any] = {"stretch": [], "pressure": []}
    sd_l = np.empty_like(lam)
    for i in range(lam.shape[1]):
        ok = np.isfinite(stretch_residual[:, i]) & np.isfinite(lam[:, i])
        a, b = _binned_fit(np.abs(lam[ok, i]), stretch_residual[ok, i], RESIDUAL_FRAMES_PER_BIN)
        model["stretch"].append((a, b))
        sd_l[:, i] = np.sqrt(a**2 + (b * lam[:, i]) ** 2)
    sd_p = None
    if pressure_residual is not None and recording.pressure is not None:
        p = np.asarray(recording.pressure, dtype=float)
        sd_p = np.full_like(p, np.nan)
        for i in range(p.shape[1]):
            ok = np.isfinite(pressure_residual[:, i]) & np.isfinite(p[:, i])
            if ok.sum() < 12:
                model["pressure"].append((None, None))
                continue
            a, b = _binned_fit(np.abs(p[ok, i]), pressure_residual[ok, i], RESIDUAL_FRAMES_PER_BIN)
            model["pressure"].append((a, b))
            sd_p[:, i] = np.sqrt(a**2 + (b * p[:, i]) ** 2)
    _floor(sd_l, "stretch", lam)
    if sd_p is not None:
        _floor(sd_p, "pressure", np.asarray(recording.pressure, dtype=float))
    return NoiseLevels(sd_l, sd_p, "fit residuals", model)


def _floor(sd: Array, what: str, values: Array) -> None:
    # round-off of a noise-free signal leaves sd ~ 1e-16 x its size, not 0
    size = np.nanmax(np.abs(values), axis=0, initial=0.0)
    bad = np.isfinite(sd) & (sd <= NOISE_FREE * np.maximum(size, 1e-300))
    if np.any(bad):
        k, i = np.argwhere(bad)[0]
        raise ValueError(
            f"the estimated {what} noise of chamber {i + 1} is {sd[k, i]:.3g} (frame {k}), "
            "round-off of the signal: the recording looks noise-free; pass noise= explicitly"
        )


def _broadcast(value: Any, shape: tuple[int, int], what: str) -> Array:
    arr = np.asarray(value, dtype=float)
    try:
        out = np.broadcast_to(arr, shape).astype(float)
    except ValueError:
        raise ValueError(
            f"noise[{what!r}] must be a number, one per chamber ({shape[1]}) or one per frame "
            f"and chamber {shape}; got shape {arr.shape}"
        ) from None
    bad = ~(np.isfinite(out) & (out > 0))
    if np.any(bad):
        k, i = np.argwhere(bad)[0]
        raise ValueError(f"noise[{what!r}] must be finite and > 0; got {out[k, i]!r}")
    return out


def noise_levels(recording: Any, noise: Any) -> NoiseLevels:
    """The noise levels for ``noise=`` of a trajectory fit.

    Parameters
    ----------
    recording : Recording
    noise : None, float, array_like or mapping
        None: :func:`estimate_noise`. A number or array: the stretch sd (dimensionless; one
        value, one per chamber, or one per frame and chamber), the pressure sd then
        estimated. A mapping with ``"stretch"`` and/or ``"pressure"`` (Pa): each given one is
        used, a missing one estimated.
    """
    m = len(recording)
    n = recording.n_chambers
    if noise is None:
        return estimate_noise(recording)
    given = dict(noise) if isinstance(noise, Mapping) else {"stretch": noise}
    unknown = set(given) - {"stretch", "pressure"}
    if unknown:
        raise ValueError(f"noise keys must be 'stretch' and/or 'pressure'; got {sorted(unknown)!r}")
    est = None
    if "stretch" not in given or ("pressure" not in given and recording.pressure is not None):
        est = estimate_noise(recording)
    sd_l = (
        _broadcast(given["stretch"], (m, n), "stretch") if "stretch" in given else est.stretch  # type: ignore[union-attr]
    )
    sd_p = None
    if recording.pressure is not None:
        if "pressure" in given:
            sd_p = _broadcast(given["pressure"], (m, n), "pressure")
            sd_p[~np.isfinite(np.asarray(recording.pressure))] = np.nan
        else:
            sd_p = est.pressure  # type: ignore[union-attr]
    source = "given" if est is None else "given/estimated"
    model: dict[str, Any] = {"given": sorted(given)}
    if est is not None:
        model.update(est.model)
    return NoiseLevels(sd_l, sd_p, source, model)
