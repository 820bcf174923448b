"""A small adaptive Rosenbrock integrator (RODAS4) for tridiagonal stiff systems.

Written for the chamber chain, whose Jacobian is tridiagonal and whose state dimension is
small (2-5 chambers in the paper, up to a few hundred in the stability suite): there the cost
of a step in ``scipy.integrate.solve_ivp`` is mostly Python overhead, not arithmetic. One
RODAS4 step here is one Jacobian, six right-hand sides and six tridiagonal solves
(LAPACK ``dgtsv``, O(N) each), with no Newton iteration to converge and nothing else.

Method
------
RODAS4 of Hairer & Wanner (*Solving ODEs II*, 2nd ed., Sec. IV.7, 1996): six stages, order 4,
an embedded order-3 solution for the error estimate, L-stable and stiffly accurate, with a
continuous extension of order 3 used for dense output (events, output grids). The stage
equations, in the form of the book's code ``RODAS``, are::

    (I/(h gamma) - J) k_i = f(t + c_i h, y + sum_j a_ij k_j) + sum_j (C_ij / h) k_j
                            + h d_i df/dt,           i = 1..6
    y_new = y + sum_{j<=5} a_6j k_j + k_6 ... (the last two stages are the solution updates)

The coefficients are the published RODAS4 set (also used by OrdinaryDiffEq.jl's
``Rodas4``); their order is checked in ``tests/test_simulate_integrator.py`` by
convergence on problems with known solutions (local order 5 / global order 4 for the
solution, order 3 for the dense output).

Guards
------
A problem may refuse a stage value by raising :class:`OutOfDomain` from ``rhs``; the step is
then rejected and retried with a quarter of the step, so that an accepted state is always in
the physical domain. Non-finite stage values, and a singular or numerically singular stage
matrix (huge steps on a problem with a conserved quantity), are treated the same way. A
problem can also cap the step size (``rhs_jac`` returns ``h_cap``): the chain uses it to
resolve the growth of an unstable mode instead of letting the L-stable method damp it.

Nothing here knows about chambers: the chain's right-hand side lives in
:mod:`ogdenfit.simulation.driver`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgtsv

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

# ---------------------------------------------------------------- RODAS4 coefficients
# Hairer & Wanner (1996), Solving ODEs II, RODAS4 (gamma = 1/4); C_ij here are the book's
# c_ij (divided by h in the stage equations), d_i the time-derivative weights gamma_i.
_GAMMA = 0.25
_A = (
    (),
    (1.544,),
    (0.9466785280815826, 0.2557011698983284),
    (3.314825187068521, 2.896124015972201, 0.9986419139977817),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950),
)
_C = (
    (),
    (-5.6688,),
    (-2.430093356833875, -0.2063599157091915),
    (-0.1073529058151375, -9.594562251023355, -20.47028614809616),
    (7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160),
    (
        8.083246795921522,
        -7.981132988064893,
        -31.52159432874371,
        16.31930543123136,
        -6.058818238834054,
    ),
)
_CT = (0.0, 0.386, 0.21, 0.63, 1.0, 1.0)  # stage times c_i
_D = (0.25, -0.1043, 0.1035, -0.03620000000000023, 0.0, 0.0)  # gamma_i (df/dt weights)
# dense output: y(theta) = (1-theta) y0 + theta y1 + theta (1-theta) (H1 + theta H2)
_H1 = (
    10.12623508344586,
    -7.487995877610167,
    -34.80091861555747,
    -7.992771707568823,
    1.025137723295662,
)
_H2 = (
    -0.6762803392801253,
    6.087714651680015,
    16.43084320892478,
    24.76722511418386,
    -6.594389125716872,
)

_SAFETY = 0.9
_FAC_MIN = 0.2
_FAC_MAX = 6.0
_ORDER_EXPONENT = 0.25  # the error estimate is O(h^4)


# Time and the smallest step. Within a piece the right-hand side depends on time only
# through the inflow, so a step shorter than a unit in the last place (ulp) of a large ``t``
# can be meaningful for the state: a snap through tubes of tiny resistance lives on ~1e-8 s
# at t = 1e7 s, where the ulp of t is 1.9e-9 s. The integrators therefore carry the time as
# an unevaluated sum ``t + t_lo`` (:func:`advance_time`, exact to ~1e-32 relative) and step
# by any ``h``; the recorded time stamps are ``t``, rounded to double precision. Steps that
# end at the same stamp as the last recorded node are merged into the next node that
# advances the stamp, whose dense output is then the chord between the two nodes (within a
# few ulps of time nothing finer is representable).
# A step is too small ("step size too small") when a rejection has cut it below
# ``STEP_FLOOR_REL * max(|t|, interval)``: a stuck integration (a wall, a lock-up, a singular
# right-hand side) ends there as before, unless the step is physics: one that moves the
# state by more than its error scale (``h ||f / sc|| > 1``, ``sc = atol + rtol |y|``: a
# collapse through tubes of tiny resistance), or one set by the problem's step cap (the
# chain's unstable-mode cap: a snap), down to ``CAP_FRACTION`` of the cap that last limited a
# step, until the steps are back above the floor. Steps that grow back after such a phase
# (no rejection) are never too small. Any step must exceed ``STEP_FLOOR * |t|``, where even
# ``t + t_lo`` stops advancing.
STEP_FLOOR_REL = 1e-13
STEP_FLOOR = 2.0**-100
CAP_FRACTION = 1e-3


def step_too_small(
    h: float, t: float, span: float, rejected: bool, cap_ref: float, f_scaled: float
) -> bool:
    """The floor test above (``rejected``: ``h`` follows a rejection; ``cap_ref``: the cap
    that last limited a step below the floor, ``inf`` when none did since the steps were
    last above it; ``f_scaled = ||f / sc||``, RMS, at the step's start).

    Scalar arithmetic only: :mod:`ogdenfit.integrate.rodas4_compiled` compiles this same function.
    """
    if not h > STEP_FLOOR * abs(t):
        return True
    if not rejected or h > STEP_FLOOR_REL * max(abs(t), span) or h * f_scaled > 1.0:
        return False
    return h <= CAP_FRACTION * cap_ref


def cap_reference(h: float, hcap: float, t: float, span: float, cap_ref: float) -> float:
    """The ``cap_ref`` of :func:`step_too_small` for a trial step ``h = min(h, ..., hcap)``.

    Scalar arithmetic only: :mod:`ogdenfit.integrate.rodas4_compiled` compiles this same function.
    """
    if h > STEP_FLOOR_REL * max(abs(t), span):
        return math.inf
    return hcap if h == hcap else cap_ref


def advance_time(t: float, t_lo: float, h: float) -> tuple[float, float]:
    """``(t + t_lo) + h`` as a new pair ``(t', t_lo')``, ``t'`` the nearest double (TwoSum).

    Scalar arithmetic only: :mod:`ogdenfit.integrate.rodas4_compiled` compiles this same function.
    """
    s = t + h
    bb = s - t
    err = (t - (s - bb)) + (h - bb)
    lo = t_lo + err
    hi = s + lo
    return hi, lo - (hi - s)


# A stage matrix ``I / (h gamma) - J`` with ``1 / (h gamma)`` below the unit round-off
# times ``max |J_ii|`` has lost the shift to rounding: it is numerically ``-J``, singular
# whenever ``J`` has a zero eigenvalue (the chain's conserved total volume). Such a step is
# rejected and retried with a quarter of it, like an exactly singular solve (dgtsv info != 0).
ILL_CONDITIONED = 2.0**-53


class _SingularStage(Exception):
    """The stage matrix of a step is singular or numerically singular (step rejected)."""


class OutOfDomain(Exception):
    """Raised by a problem's ``rhs`` for a stage value outside the physical domain."""


class IntegrationError(RuntimeError):
    """The integration failed; carries the time, the state and the solver's message.

    Attributes
    ----------
    t : float
        Time reached, s.
    y : ndarray
        State at ``t`` (the last accepted one).
    solver_message : str
        What the integrator said.
    """

    def __init__(self, message: str, t: float, y: Array, solver_message: str):
        super().__init__(message)
        self.t = float(t)
        self.y = np.array(y, dtype=float)
        self.solver_message = solver_message


class TridiagonalProblem(Protocol):
    """What :func:`rodas4` needs from a problem ``dy/dt = f(t, y)`` with a tridiagonal J."""

    def rhs(self, t: float, y: Array) -> Array:
        """f(t, y); raise :class:`OutOfDomain` for a state outside the domain."""
        ...

    def rhs_jac(self, t: float, y: Array) -> tuple[Array, Array, Array, Array, float]:
        """f, the sub-, main and super-diagonal of J = df/dy, and a step cap (``inf``)."""
        ...

    def dfdt(self, t: float) -> Array | None:
        """Partial derivative of f in t (None when f does not depend on t explicitly)."""
        ...


@dataclass
class StepLog:
    """The accepted steps of one integration, kept for dense output and events.

    ``t`` has one more entry than the per-step arrays: step ``i`` goes from ``t[i]`` to
    ``t[i+1]``, from ``y[i]`` to ``y[i+1]``, with dense-output coefficients ``h1[i]``,
    ``h2[i]``. The times are strictly increasing: steps that end within the ulp of the
    previous node's time stamp are merged into the next node, whose ``h1``, ``h2`` are then
    zero (the chord; see :data:`STEP_FLOOR`).
    """

    t: list[float] = field(default_factory=list)
    y: list[Array] = field(default_factory=list)
    h1: list[Array] = field(default_factory=list)
    h2: list[Array] = field(default_factory=list)
    n_rejected: int = 0
    n_domain_rejected: int = 0
    n_rhs: int = 0
    n_jac: int = 0


@dataclass(frozen=True)
class SegmentResult:
    """Outcome of :func:`rodas4` on one interval."""

    t_end: float
    y_end: Array
    h_next: float
    stopped: bool  # the ``stop`` test fired on the last accepted step


def _norm(x: Array) -> float:
    return math.sqrt(float(np.dot(x, x)) / x.size)


def initial_step(f0: Array, y0: Array, atol: Array, rtol: float, span: float) -> float:
    """Hairer's simple starting-step guess, ``0.01 ||y0|| / ||f0||``, capped by ``span``.

    Plain numpy on 1-D arrays, so that :mod:`ogdenfit.integrate.rodas4_compiled` compiles this
    same function.
    """
    sc = atol + rtol * np.abs(y0)
    d0 = math.sqrt(np.sum((y0 / sc) ** 2) / y0.size)
    d1 = math.sqrt(np.sum((f0 / sc) ** 2) / y0.size)
    h = 1e-6 * span if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    return min(h, span)


def reject_factor(err: float, prev_reject: bool) -> float:
    """Step-size factor after a step rejected with scaled error ``err > 1``.

    Scalar arithmetic only: :mod:`ogdenfit.integrate.rodas4_compiled` compiles this same function.
    """
    fac = max(_FAC_MIN, _SAFETY * err**-_ORDER_EXPONENT)
    return min(fac, 0.5) if prev_reject else fac


def accept_factor(err: float, h: float, h_acc: float, err_acc: float, prev_reject: bool) -> float:
    """Step-size factor after an accepted step ``h`` with scaled error ``err``.

    Gustafsson's predictive control (as in Hairer's RODAS): with the previous accepted step
    ``h_acc`` and its error ``err_acc``, a shrinking error history shrinks the next step
    before it is rejected. No growth right after a rejection. Scalar arithmetic only:
    :mod:`ogdenfit.integrate.rodas4_compiled` compiles this same function.
    """
    err_c = max(err, 1e-10)
    fac = _SAFETY * err_c**-_ORDER_EXPONENT
    if h_acc > 0.0:
        fac = min(fac, _SAFETY * (h / h_acc) * (err_c * err_c / err_acc) ** -_ORDER_EXPONENT)
    fac = min(_FAC_MAX, max(_FAC_MIN, fac))
    if prev_reject:
        fac = min(fac, 1.0)
    return fac


def rodas4(
    problem: TridiagonalProblem,
    t0: float,
    t1: float,
    y0: Array,
    *,
    rtol: float,
    atol: Array,
    log: StepLog,
    h0: float | None = None,
    max_step: float = math.inf,
    max_steps: int = 1_000_000,
    stop: object = None,
) -> SegmentResult:
    """Integrate ``problem`` from ``t0`` to ``t1`` with adaptive RODAS4 steps.

    Parameters
    ----------
    problem : TridiagonalProblem
        Right-hand side, tridiagonal Jacobian and time derivative.
    t0, t1 : float
        Interval, ``t1 > t0``.
    y0 : ndarray
        Initial state.
    rtol : float
        Relative tolerance of the local error (embedded order-3 estimate).
    atol : ndarray
        Absolute tolerance per component.
    log : StepLog
        Accepted steps are appended here (``log.t``/``log.y`` must already end with
        ``t0``/``y0``).
    h0 : float, optional
        First trial step (default: a guess from ``f(t0, y0)``).
    max_step : float
        Upper bound on the step.
    max_steps : int
        Hard limit on accepted + rejected steps.
    stop : callable, optional
        ``stop(y) -> bool`` evaluated on each accepted state; when true, the integration
        ends after that step with ``stopped=True`` (the caller locates the crossing on the
        dense output).

    Returns
    -------
    SegmentResult

    Raises
    ------
    IntegrationError
        When the step size underflows (:func:`step_too_small`: below 1e-13 of the time
        without moving the state or following the step cap, or no longer advancing the
        time) or the step budget is exhausted; the error carries the last accepted time and
        state. A singular (or numerically singular, see :data:`ILL_CONDITIONED`) stage
        matrix rejects the step and retries a quarter of it.
    """
    t = float(t0)  # the time is t + t_lo (see advance_time); t is the time stamp
    t_lo = 0.0
    stamp = t  # the last recorded time stamp (log.t[-1])
    merged = False  # accepted steps since that node that did not advance the stamp
    n_nodes = 0  # nodes appended by this call
    y = np.array(y0, dtype=float)
    span = t1 - t0
    scalar = y.size == 1  # LAPACK's dgtsv wrapper rejects n = 1
    a_rows = _A
    c_rows = _C
    n_tries = 0

    f0, lo, di, up, hcap = problem.rhs_jac(t, y)
    log.n_rhs += 1
    log.n_jac += 1
    cap_ref = math.inf  # the step cap that last set a step below the floor (STEP_FLOOR)
    f_scaled = _norm(f0 / (atol + rtol * np.abs(y)))  # for the floor test
    conserving = zero_column_sums(lo, di, up)
    h = initial_step(f0, y, atol, rtol, span) if h0 is None else float(h0)
    h = min(h, max_step, span)
    fac_prev_reject = False
    h_acc = 0.0  # last accepted step and its error (predictive control)
    err_acc = 1.0

    while (t1 - t) - t_lo > 0.0:  # t + t_lo < t1 (t may round to t1 before the end)
        if n_tries >= max_steps:
            raise IntegrationError(
                f"RODAS4 stopped at t = {t:.9g} s after {max_steps} step attempts",
                t,
                y,
                "step budget exhausted",
            )
        h = min(h, max_step, hcap)
        last = False
        if 1.01 * h >= (t1 - t) - t_lo:
            h = (t1 - t) - t_lo
            last = True
        cap_ref = cap_reference(h, hcap, t, span, cap_ref)
        if step_too_small(h, t, span, fac_prev_reject, cap_ref, f_scaled):  # STEP_FLOOR
            raise IntegrationError(
                f"RODAS4 step size underflow at t = {t:.9g} s (h = {h:.3g} s)",
                t,
                y,
                "step size too small",
            )
        n_tries += 1
        inv_hg = 1.0 / (h * _GAMMA)
        if conserving:  # the stage matrix in the partial sums of y (see sum_form)
            dl, dd, du = sum_form(inv_hg, lo, up)
        else:
            dl = -lo
            dd = inv_hg - di
            du = -up
        dfdt = problem.dfdt(t)
        ks: list[Array] = []
        y5 = y_emb = y
        ok = True
        try:
            if inv_hg < ILL_CONDITIONED * float(np.max(np.abs(di))):
                raise _SingularStage  # I / (h gamma) - J rounds to -J (singular)
            for i in range(6):
                if i == 0:
                    b = f0.copy()
                else:
                    if i < 5:
                        yi = y.copy()
                        for aij, kj in zip(a_rows[i], ks, strict=False):
                            yi += aij * kj
                    else:
                        yi = y_emb
                    if not np.all(np.isfinite(yi)):
                        raise OutOfDomain("non-finite stage value")
                    b = problem.rhs(t + _CT[i] * h, yi)
                    log.n_rhs += 1
                    if i == 4:
                        y5 = yi
                    for cij, kj in zip(c_rows[i], ks, strict=False):
                        b += (cij / h) * kj
                if dfdt is not None and _D[i] != 0.0:
                    b += (h * _D[i]) * dfdt
                if scalar:
                    ki = b / dd
                    info = 0 if dd[0] != 0.0 else 1
                elif conserving:  # solve for the partial sums of k, then difference them
                    _, _, _, kw, info = dgtsv(dl, dd, du, np.cumsum(b))
                    ki = np.diff(kw, prepend=0.0)
                else:
                    _, _, _, ki, info = dgtsv(dl, dd, du, b)
                if info != 0:
                    raise _SingularStage
                ks.append(ki)
                if i == 4:
                    y_emb = y5 + ki
        except OutOfDomain:
            ok = False
            log.n_domain_rejected += 1
        except _SingularStage:
            ok = False  # a rejected step: shrink h (the matrix tends to I / (h gamma))
        if ok:
            k6 = ks[5]
            y_new = y_emb + k6
            if not np.all(np.isfinite(y_new)):
                ok = False
                log.n_domain_rejected += 1
        if not ok:
            log.n_rejected += 1
            h *= 0.25
            fac_prev_reject = True
            continue
        sc = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
        err = _norm(k6 / sc)
        if err > 1.0:
            log.n_rejected += 1
            h *= reject_factor(err, fac_prev_reject)
            fac_prev_reject = True
            continue
        # accept: validate the new state with the problem (domain) before committing
        t_new, lo_new = (t1, 0.0) if last else advance_time(t, t_lo, h)
        try:
            f_new, lo_n, di_n, up_n, hcap_n = problem.rhs_jac(t_new + lo_new, y_new)
        except OutOfDomain:
            log.n_rejected += 1
            log.n_domain_rejected += 1
            h *= 0.25
            fac_prev_reject = True
            continue
        log.n_rhs += 1
        log.n_jac += 1
        t, t_lo = t_new, lo_new
        y = y_new
        if t > stamp:  # a new node; after merged steps its dense output is the chord
            if merged:
                h1 = h2 = np.zeros_like(y)
            else:
                k1, k2, k3, k4, k5 = ks[0], ks[1], ks[2], ks[3], ks[4]
                h1 = _H1[0] * k1 + _H1[1] * k2 + _H1[2] * k3 + _H1[3] * k4 + _H1[4] * k5
                h2 = _H2[0] * k1 + _H2[1] * k2 + _H2[2] * k3 + _H2[3] * k4 + _H2[4] * k5
            log.t.append(t)
            log.y.append(y)
            log.h1.append(h1)
            log.h2.append(h2)
            stamp = t
            merged = False
            n_nodes += 1
        else:
            merged = True  # the step ended within the ulp of the last node's stamp
        f0, lo, di, up, hcap = f_new, lo_n, di_n, up_n, hcap_n
        f_scaled = _norm(f0 / (atol + rtol * np.abs(y)))
        conserving = zero_column_sums(lo, di, up)
        h_next = h * accept_factor(err, h, h_acc, err_acc, fac_prev_reject)
        fac_prev_reject = False
        h_acc = h
        err_acc = max(1e-2, err)
        if stop is not None and stop(y):
            if merged:
                # the stopping state must be a node: it replaces the last node of this call
                # (the chord from the one before), or one ulp later when there is none
                if n_nodes == 0:
                    log.t.append(math.nextafter(stamp, math.inf))
                    log.y.append(y)
                    log.h1.append(np.zeros_like(y))
                    log.h2.append(np.zeros_like(y))
                else:
                    log.y[-1] = y
                    log.h1[-1] = np.zeros_like(y)
                    log.h2[-1] = np.zeros_like(y)
            return SegmentResult(t, y, h_next, True)
        h = h_next
    return SegmentResult(t, y, h, False)


def zero_column_sums(lo: Array, di: Array, up: Array) -> bool:
    """Whether the tridiagonal Jacobian's columns sum to zero, to round-off.

    Then ``sum(y)`` changes at a rate independent of ``y`` (the chain: each tube moves volume
    between neighbours) and :func:`rodas4` solves its stages in the partial sums of ``y``
    (:func:`sum_form`), which conserve ``sum(y)`` to round-off at any step size.
    """
    col = di.copy()
    mag = np.abs(di)
    col[:-1] += lo
    col[1:] += up
    mag[:-1] += np.abs(lo)
    mag[1:] += np.abs(up)
    return bool(np.all(np.abs(col) <= 8 * 2.0**-52 * mag))


def sum_form(inv_hg: float, lo: Array, up: Array) -> tuple[Array, Array, Array]:
    """The stage matrix ``I / (h gamma) - J`` in the partial sums ``w_i = y_1 + ... + y_i``.

    For a tridiagonal ``J`` with zero column sums and ``T`` the partial-sum matrix,
    ``T J T^-1`` is tridiagonal with row ``i`` ``(lo_i, -(lo_i + up_i), up_i)`` (``lo_i =
    J[i+1, i]``, ``up_i = J[i, i+1]``) and a zero last row: ``w_N = sum(y)`` changes by a
    rate that does not depend on ``y``. Solving for ``T k`` with the right-hand side ``T b``
    gives the same stage increments ``k``, but the one of ``sum(y)`` comes from the exact last
    row ``(T k)_N / (h gamma) = sum(b)``. In ``y`` itself, ``1 / (h gamma)`` is lost to
    rounding against ``|J|`` on long stiff steps (``h |J|`` up to 1e12 in a hold through
    tubes of tiny resistance), and with it the conservation of ``sum(y)``, to a relative
    ``eps h |J|`` per step. Returns (sub-, main, super-diagonal); ``n >= 2``. The numba
    kernel (:mod:`ogdenfit.integrate.rodas4_compiled`) builds the same matrix.
    """
    n = lo.size + 1
    dd = np.empty(n)
    dd[:-1] = inv_hg + (lo + up)
    dd[-1] = inv_hg
    dl = np.zeros(n - 1)
    dl[:-1] = -lo[1:]
    return dl, dd, -up


def dense_eval(y0: Array, y1: Array, h1: Array, h2: Array, theta: Array | float) -> Array:
    """RODAS4 continuous extension at fractions ``theta`` of a step (broadcasting)."""
    th = np.asarray(theta, dtype=float)
    return (1.0 - th) * y0 + th * y1 + th * (1.0 - th) * (h1 + th * h2)
