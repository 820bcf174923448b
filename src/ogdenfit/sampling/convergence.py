"""Convergence diagnostics of an ensemble chain: autocorrelation time, ESS, acceptance.

The integrated autocorrelation time of a parameter is

    ``tau = 1 + 2 sum_{t >= 1} rho(t)``

with ``rho`` the normalised autocorrelation function of the chain. As in emcee (Goodman &
Weare 2010; Sokal 1997) ``rho`` is estimated per walker by FFT, averaged over the walkers,
and the sum is cut at the smallest window ``M`` with ``M >= c tau(M)`` (``c = 5``). The
effective sample size of ``N`` retained steps of ``W`` walkers is ``W N / tau``.

:func:`check` applies the stopping rule of :func:`ogdenfit.sample`: the chain is longer than
``factor * max(tau)`` steps and every ``tau`` changed by less than ``rtol`` (relative) since
the previous check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.fft import next_fast_len

Array = NDArray[np.float64]

#: Sokal's window constant
WINDOW_C = 5.0


def autocorrelation(x: ArrayLike) -> Array:
    """Normalised autocorrelation function of one series (n,) by FFT (zero-padded)."""
    x = np.asarray(x, dtype=float)
    n = x.size
    size = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(x - x.mean(), n=size)
    acf = np.fft.irfft(f * np.conjugate(f), n=size)[:n]
    return acf / acf[0] if acf[0] > 0 else np.zeros(n)


def integrated_time(chain: ArrayLike, c: float = WINDOW_C) -> Array:
    """Integrated autocorrelation time of every parameter of an ensemble chain.

    Parameters
    ----------
    chain : array_like, shape (n_steps, n_walkers, n_params) or (n_steps,)
        The chain (a 1-D series is one walker with one parameter).
    c : float
        Window constant.

    Returns
    -------
    ndarray, shape (n_params,)
        ``tau`` in steps (NaN for a parameter that never moves).
    """
    x = np.asarray(chain, dtype=float)
    if x.ndim == 1:
        x = x[:, None, None]
    if x.ndim != 3:
        raise ValueError(f"chain must have shape (n_steps, n_walkers, n_params); got {x.shape}")
    n, w, p = x.shape
    if n < 2:
        return np.full(p, np.nan)
    size = next_fast_len(2 * n - 1, real=True)
    # one contiguous row per (walker, parameter) series: FFT along the last axis
    series = np.ascontiguousarray(np.moveaxis(x, 0, -1)).reshape(w * p, n)
    series = series - series.mean(axis=1, keepdims=True)
    f = np.fft.rfft(series, n=size, axis=1)
    acov = np.fft.irfft(f * np.conjugate(f), n=size, axis=1)[:, :n].reshape(w, p, n)
    var0 = acov[:, :, 0]
    moving = var0 > 0  # (w, p)
    out = np.full(p, np.nan)
    steps = np.arange(n)
    for j in range(p):
        ok = moving[:, j]
        if not ok.any():
            continue
        r = np.mean(acov[ok, j, :] / var0[ok, j, None], axis=0)
        taus = 2.0 * np.cumsum(r) - 1.0
        win = np.flatnonzero(steps >= c * taus)
        k = int(win[0]) if win.size else n - 1
        out[j] = float(taus[k])
    return out


def effective_sample_size(n_steps: int, n_walkers: int, tau: ArrayLike) -> Array:
    """``n_walkers * n_steps / tau`` (per parameter)."""
    t = np.asarray(tau, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return n_walkers * n_steps / np.maximum(t, 1.0)


def burn_and_thin(tau: ArrayLike, n_steps: int) -> tuple[int, int, float, list[str]]:
    """Default burn-in and thinning of an ensemble chain from its autocorrelation times.

    Burn-in ``ceil(2 max(tau))`` steps, capped at half the chain (with a message saying the
    chain is too short); thinning ``max(1, int(min(tau) / 2))``. Non-finite tau (too short a
    chain to estimate) count as ``n_steps`` for the burn-in and 1 for the thinning.

    Returns
    -------
    burn, thin : int
        Steps to drop, and the stride of the draws kept.
    tau_max : float
        ``max(tau)`` over the finite entries (``n_steps`` when none is finite), steps.
    messages : list of str
        The cap's message, when it applied.
    """
    t = np.asarray(tau, dtype=float)
    finite = np.isfinite(t)
    tmax = float(np.max(t[finite])) if finite.any() else float(n_steps)
    tmin = float(np.min(t[finite])) if finite.any() else 1.0
    messages: list[str] = []
    burn = int(np.ceil(2.0 * tmax))
    if burn > n_steps // 2:
        burn = n_steps // 2
        messages.append(
            f"burn-in capped at half the chain ({burn} steps) although 2 max(tau) = "
            f"{2 * tmax:.0f} steps: the chain is too short"
        )
    return burn, max(1, int(tmin / 2)), tmax, messages


@dataclass(frozen=True)
class Check:
    """Outcome of one convergence check."""

    steps: int
    tau: Array
    long_enough: bool  # steps > factor * max(tau)
    stable: bool  # every tau changed < rtol since the previous check
    max_change: float  # largest relative change of tau (inf at the first check)

    @property
    def converged(self) -> bool:
        return self.long_enough and self.stable


def check(
    chain: ArrayLike,
    previous_tau: ArrayLike | None,
    *,
    factor: float,
    rtol: float,
    thin: int = 1,
) -> Check:
    """Apply the stopping rule to a chain (n_steps, n_walkers, n_params).

    With ``thin > 1`` ``tau`` is estimated from every ``thin``-th step (times ``thin``): for
    ``thin`` well below ``tau`` this matches the full estimate to second order in
    ``thin / tau`` (for an exponential autocorrelation the first-order terms cancel
    exactly) at a fraction of the cost; :func:`ogdenfit.sample` uses ``thin <= min(tau)/8``
    between checks and the full chain for its final figures.
    """
    x = np.asarray(chain, dtype=float)
    t = max(1, int(thin))
    tau = t * integrated_time(x[::t])
    steps = x.shape[0]
    finite = np.isfinite(tau)
    tmax = float(np.max(tau[finite])) if finite.any() else np.inf
    long_enough = bool(finite.any() and steps > factor * tmax)
    if previous_tau is None:
        change = np.inf
    else:
        prev = np.asarray(previous_tau, dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = np.abs(prev - tau) / tau
        rel = rel[finite & np.isfinite(prev)]
        change = float(np.max(rel)) if rel.size else np.inf
    return Check(steps, tau, long_enough, bool(change < rtol), change)
