"""Noise level of a recorded signal, estimated from the recording itself (robust to snaps).

Each interior frame ``k`` is compared with the straight line through its two neighbours,
evaluated at its own time: ``e_k = y_k - (w y_{k-1} + (1 - w) y_{k+1})`` with
``w = (t_{k+1} - t_k) / (t_{k+1} - t_{k-1})``. For independent noise of sd ``s`` and a signal
that is locally straight, ``e_k`` has sd ``s sqrt(1 + w^2 + (1 - w)^2)``, so
``z_k = e_k / sqrt(1 + w^2 + (1 - w)^2)`` has sd ``s`` whatever the frame spacing. A snap
between two frames makes one or two ``z`` huge; a median does not see them. The local noise
sd at each frame is the MAD of ``z`` (``1.4826 median |z|``) over a window of
:data:`WINDOW` frames centred on it, which follows noise that grows with the signal (a
camera's error in a radius grows with the radius). The one number per chamber is the root
mean square of the local sd over the frames: the RMSE a perfect model would have.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MAD_TO_SD", "WINDOW", "local_noise", "rms_noise"]

Array = NDArray[np.float64]

#: frames in the moving window of the local MAD
WINDOW = 81
#: MAD of a normal variable times this is its sd
MAD_TO_SD = 1.482602218505602


def local_noise(time: ArrayLike, values: ArrayLike, window: int = WINDOW) -> Array:
    """Local noise sd of ``values`` at each frame (same units), NaN frames skipped.

    Parameters
    ----------
    time : array_like, shape (M,)
        Frame times, s, strictly increasing.
    values : array_like, shape (M,)
        The recorded signal; NaN marks a missing frame (its result is NaN too).
    window : int
        Frames in the moving window of the MAD (odd; at least 5).

    Returns
    -------
    ndarray, shape (M,)
        The local sd; NaN at missing frames, and everywhere when fewer than 5 frames are
        valid.
    """
    import pandas as pd

    t = np.asarray(time, dtype=float)
    y = np.asarray(values, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"time and values must be 1-d of one length; got {t.shape}, {y.shape}")
    if window < 5:
        raise ValueError(f"window must be at least 5 frames; got {window}")
    out = np.full(y.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(y))
    if ok.size < 5:
        return out
    tv, yv = t[ok], y[ok]
    w = (tv[2:] - tv[1:-1]) / (tv[2:] - tv[:-2])
    e = yv[1:-1] - (w * yv[:-2] + (1.0 - w) * yv[2:])
    z = np.abs(e) / np.sqrt(1.0 + w**2 + (1.0 - w) ** 2)
    win = min(window, z.size) | 1
    med = pd.Series(z).rolling(win, center=True, min_periods=(win + 1) // 2).median().to_numpy()
    sd = np.empty(ok.size)
    sd[1:-1] = MAD_TO_SD * med
    sd[0], sd[-1] = sd[1], sd[-2]
    out[ok] = sd
    return out


def rms_noise(local: ArrayLike) -> float:
    """Root mean square of a local noise sd over its finite frames (NaN when none)."""
    s = np.asarray(local, dtype=float)
    s = s[np.isfinite(s)]
    return float(np.sqrt(np.mean(s**2))) if s.size else float("nan")
