"""Step-size control of the RODAS4 integrator: starting step, growth and shrink factors, the
smallest step, and the time carried as ``t + t_lo``.

Every function here is :func:`~ogdenfit.integrate.jit.jitable`: plain Python when Python
calls it, compiled into the compiled kernels that call it (one definition for both paths),
except :func:`scaled_norm_numpy`, the numpy twin of the per-step :func:`scaled_norm` (see
:mod:`ogdenfit.integrate.vector_ops`).

Time and the smallest step
--------------------------
Within a protocol piece the chain's right-hand side depends on time only through the inflow,
so a step shorter than a unit in the last place (ulp) of a large ``t`` can be meaningful for
the state: a snap through tubes of tiny resistance lives on ~1e-8 s at t = 1e7 s, where the
ulp of t is 1.9e-9 s. The integrator therefore carries the time as an unevaluated sum
``t + t_lo`` (:func:`advance_time`, exact to ~1e-32 relative) and steps by any ``h``; the
recorded time stamps are ``t``, rounded to double precision. Steps that end at the same stamp
as the last recorded node are merged into the next node that advances the stamp, whose dense
output is then the chord between the two nodes (within a few ulps of time nothing finer is
representable).

A step is too small ("step size too small", :func:`step_too_small`) when a rejection has cut
it below ``STEP_FLOOR_REL * max(|t|, interval)``: a stuck integration (a wall, a lock-up, a
singular right-hand side) ends there, unless the step is physics: one that moves the state
by more than its error scale (``h ||f / sc|| > 1``, ``sc = atol + rtol |y|``: a collapse
through tubes of tiny resistance), or one set by the problem's step cap (the chain's
unstable-mode cap: a snap), down to ``CAP_FRACTION`` of the cap that last limited a step,
until the steps are back above the floor. Steps that grow back after such a phase (no
rejection) are never too small. Any step must exceed ``STEP_FLOOR * |t|``, where even
``t + t_lo`` stops advancing.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ogdenfit.integrate.jit import jitable

Array = NDArray[np.float64]

SAFETY = 0.9
FAC_MIN = 0.2
FAC_MAX = 6.0
#: exponent of the step-size factors: the embedded error estimate is O(h^4)
ORDER_EXPONENT = 0.25

#: relative step floor after a rejection (see the module notes)
STEP_FLOOR_REL = 1e-13
#: absolute step floor relative to ``|t|``: below it ``t + t_lo`` no longer advances
STEP_FLOOR = 2.0**-100
#: steps set by the problem's step cap may go down to this fraction of the cap
CAP_FRACTION = 1e-3

#: A stage matrix ``I / (h gamma) - J`` with ``1 / (h gamma)`` below the unit round-off
#: times ``max |J_ii|`` has lost the shift to rounding: it is numerically ``-J``, singular
#: whenever ``J`` has a zero eigenvalue (the chain's conserved total volume). Such a step is
#: rejected and retried with a quarter of it, like an exactly singular stage matrix.
ILL_CONDITIONED = 2.0**-53


@jitable
def step_too_small(
    h: float, t: float, span: float, rejected: bool, cap_ref: float, f_scaled: float
) -> bool:
    """The floor test of the module notes.

    Parameters
    ----------
    h, t, span : float
        Trial step, time (its stamp) and length of the interval, s.
    rejected : bool
        ``h`` follows a rejection.
    cap_ref : float
        The step cap that last limited a step below the floor (:func:`cap_reference`),
        ``inf`` when none did since the steps were last above it, s.
    f_scaled : float
        ``||f / sc||`` (RMS) at the step's start, 1/s.
    """
    if not h > STEP_FLOOR * abs(t):
        return True
    if not rejected or h > STEP_FLOOR_REL * max(abs(t), span) or h * f_scaled > 1.0:
        return False
    return h <= CAP_FRACTION * cap_ref


@jitable
def cap_reference(h: float, hcap: float, t: float, span: float, cap_ref: float) -> float:
    """The ``cap_ref`` of :func:`step_too_small` for a trial step ``h = min(h, ..., hcap)``."""
    if h > STEP_FLOOR_REL * max(abs(t), span):
        return math.inf
    return hcap if h == hcap else cap_ref


@jitable
def advance_time(t: float, t_lo: float, h: float) -> tuple[float, float]:
    """``(t + t_lo) + h`` as a new pair ``(t', t_lo')``, ``t'`` the nearest double (TwoSum)."""
    s = t + h
    bb = s - t
    err = (t - (s - bb)) + (h - bb)
    lo = t_lo + err
    hi = s + lo
    return hi, lo - (hi - s)


@jitable
def initial_step(f0: Array, y0: Array, atol: Array, rtol: float, span: float) -> float:
    """Hairer's simple starting-step guess, ``0.01 ||y0|| / ||f0||``, capped by ``span``
    (RMS norms scaled by ``atol + rtol |y0|``)."""
    n = y0.size
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol[i] + rtol * abs(y0[i])
        u = y0[i] / sc
        v = f0[i] / sc
        d0 += u * u  # products, not **2: Python's pow may differ from them by an ulp
        d1 += v * v
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h = 1e-6 * span if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    return min(h, span)


@jitable
def reject_factor(err: float, prev_reject: bool) -> float:
    """Step-size factor after a step rejected with scaled error ``err > 1``."""
    fac = max(FAC_MIN, SAFETY * err**-ORDER_EXPONENT)
    return min(fac, 0.5) if prev_reject else fac


@jitable
def accept_factor(err: float, h: float, h_acc: float, err_acc: float, prev_reject: bool) -> float:
    """Step-size factor after an accepted step ``h`` with scaled error ``err``.

    Gustafsson's predictive control (as in Hairer's RODAS): with the previous accepted step
    ``h_acc`` and its error ``err_acc``, a shrinking error history shrinks the next step
    before it is rejected. No growth right after a rejection.
    """
    err_c = max(err, 1e-10)
    fac = SAFETY * err_c**-ORDER_EXPONENT
    if h_acc > 0.0:
        fac = min(fac, SAFETY * (h / h_acc) * (err_c * err_c / err_acc) ** -ORDER_EXPONENT)
    fac = min(FAC_MAX, max(FAC_MIN, fac))
    if prev_reject:
        fac = min(fac, 1.0)
    return fac


@jitable(inline="always")
def scaled_norm(f: Array, y: Array, atol: Array, rtol: float) -> float:
    """``||f / (atol + rtol |y|)||``, RMS."""
    acc = 0.0
    for i in range(f.size):
        v = f[i] / (atol[i] + rtol * abs(y[i]))
        acc += v * v
    return math.sqrt(acc / f.size)


def scaled_norm_numpy(f: Array, y: Array, atol: Array, rtol: float) -> float:
    """:func:`scaled_norm` in numpy (the squares summed in the same order)."""
    v = f / (atol + rtol * np.abs(y))
    v *= v
    return math.sqrt(float(np.cumsum(v)[-1]) / f.size)
