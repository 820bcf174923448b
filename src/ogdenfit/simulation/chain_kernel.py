"""The chain on one protocol piece as a RODAS4 problem: the callbacks of
:func:`ogdenfit.integrate.rodas4.rodas4_steps`, compiled or not.

The state is the chamber volumes ``V``; tube ``i`` carries ``G_i (p_i - p_(i+1))``, the pump
``q(t) = q0 + slope (t - t0)`` flows into chamber 1 (:mod:`ogdenfit.simulation.chain_ode`).
The domain is ``0 < V_i < V_max,i`` (``V_max`` the Gent lock-up, ``inf`` otherwise); the run
stops when a chamber falls below its floor ``V_stop``; the step is capped at ``unstable_step
/ mu`` while the chain is unstable, ``mu`` the Gershgorin bound on its growth rate
(:func:`step_cap`), so that RODAS4 resolves the growth of an unstable mode (a snap) instead of
damping it.

Two forms of the same problem:

* compiled (:func:`run_compiled_piece`), for chains whose laws all have a compiled form
  (every built-in law: Ogden, Mooney-Rivlin, neo-Hookean, Gent, Yeoh, Arruda-Boyce, and a
  Mullins law of any of them, mixed freely): the pressures are
  :func:`~ogdenfit.simulation.law_kernels.chamber_slope` of each chamber's law code and
  parameters (:func:`~ogdenfit.simulation.law_kernels.law_table`), the tube balance and
  the Jacobian written out per chamber; numba compiles the method with these callbacks into
  one kernel for every law, cached on disk (its cache key covers the source of the method's
  modules, :func:`~ogdenfit.integrate.jit.source_fingerprint`);
* numpy (:func:`run_numpy_piece`), for any law: the right-hand side and Jacobian of
  :class:`~ogdenfit.simulation.chain_ode.ChainODE` (the law's own ``tension`` for laws
  that are not power sums), with the method run as plain Python. It is also the reference
  the compiled kernel is tested against (the same method, the chain's physics evaluated
  independently).

Both return what :func:`~ogdenfit.integrate.rodas4.rodas4_steps` returns.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ogdenfit.integrate.jit import jitable, njit, source_fingerprint
from ogdenfit.integrate.rodas4 import rodas4_steps, rodas4_steps_numpy
from ogdenfit.integrate.rodas5 import rodas5_steps, rodas5_steps_numpy
from ogdenfit.simulation.chain_ode import ChainODE, growth_rate_bound, stability_indicator
from ogdenfit.simulation.law_kernels import chamber_pressure, chamber_slope
from ogdenfit.simulation.protocol import Piece

Array = NDArray[np.float64]


#: a chamber whose relative stiffness ``(V / p) dp/dV`` lies in ``(0, NEAR_LIMIT)`` is close
#: to its limit point on its rising branch: the chain's restoring rate through it vanishes,
#: errors made there are neither damped nor (the chain still stable) capped, and the
#: instability that follows amplifies them. Measured on the paper's N = 2 protocol
#: (``benchmarks/README.md``, "RODAS5 at tight tolerances"): two thirds of RODAS5's largest
#: error came from the ~3e4 s of that approach
NEAR_LIMIT = 0.1
#: the step cap the chain's ``rhs_jac`` callback reports from such a state while the chain is
#: stable: finite,
#: so that the method counts its error estimate ``x GROWTH_ERROR_FACTOR`` there as on a
#: growing mode (RODAS5: 10; RODAS4: 1, so RODAS4 is unchanged bit for bit), and far too large
#: to limit a step
NEAR_LIMIT_CAP = 1e300


@jitable(inline="always")
def step_cap(kk: Array, gsum: Array, unstable_step: float) -> float:
    """The largest step while the chain is unstable, ``unstable_step / mu``; ``inf`` when it
    is stable.

    ``kk = dF/dV`` per chamber (Pa/m^3), ``gsum`` the conductance sum at each chamber. The
    chain is unstable when two or more ``kk`` are negative, or one is and ``1 - |k_m|
    sum_(i != m) 1 / k_i < 0`` (a zero ``kk`` counts as ``1 / k = inf``), see
    :func:`~ogdenfit.simulation.chain_ode.stability_indicator`; ``mu = max(-2 kk_i
    gsum_i)`` over the negative ``kk_i`` bounds its growth rate (column Gershgorin discs,
    :func:`~ogdenfit.simulation.chain_ode.growth_rate_bound`).
    """
    n = kk.size
    nneg = 0
    sneg = 0.0
    sinv = 0.0
    mu = 0.0
    for i in range(n):
        if kk[i] < 0:
            nneg += 1
            sneg += -kk[i]
            m = -2.0 * kk[i] * gsum[i]
            if m > mu:
                mu = m
        elif kk[i] > 0:
            sinv += 1.0 / kk[i]
        else:
            sinv = math.inf
    if nneg == 0:
        return math.inf
    unstable = nneg >= 2 or (1.0 - sneg * sinv) < 0.0
    if unstable and mu > 0.0:
        return unstable_step / mu
    return math.inf


# ------------------------------------------------------------------ compiled form
# args = (code, C, E, P, inv_v0, G, gsum, q0, slope, t0, vstop, vmax, unstable_step, p, kk):
# the chambers' law codes, pair-form power sums and I1-law parameters
# (:func:`~ogdenfit.simulation.law_kernels.law_table`), 1 / V0, the tube conductances and
# their sums per chamber, the piece's pump, the floor and lock-up volumes, the cap's e-folds
# per step, scratch arrays


def _chain_callbacks(slope_fn: Any, pressure_fn: Any) -> tuple[Any, Any]:
    """``(rhs_jac, stage_rhs)``: the chain's right-hand side with its Jacobian, and a stage's
    right-hand side, with the chambers' pressures from ``slope_fn`` / ``pressure_fn`` (the
    signatures of :func:`~ogdenfit.simulation.law_kernels.chamber_slope` and
    :func:`~ogdenfit.simulation.law_kernels.chamber_pressure`). One source for the built-in
    kernel and for the kernels of laws users compile (:func:`user_kernel`)."""

    @jitable
    def rhs_jac(args, t, dt, y, f, lo, di, up):  # pragma: no cover - compiled
        code, C, E, P, inv_v0, G, gsum, q0, slope, t0, vstop, vmax, unstable_step, p, kk = args
        n = y.size
        ok = True
        near = False  # a chamber close to its limit point (NEAR_LIMIT)
        for i in range(n):
            s, ds = slope_fn(y[i] * inv_v0[i], code, C, E, P, i)
            p[i] = s
            kk[i] = ds / (3.0 * y[i])  # dp/dlam * lam / (3 V), with ds = lam dp/dlam
            if not (math.isfinite(s) and math.isfinite(ds)):
                ok = False
            if 0.0 < ds and ds < 3.0 * NEAR_LIMIT * s:  # (V / p) dp/dV = ds / (3 p)
                near = True
        q_in = q0 + slope * ((t - t0) + dt)
        for i in range(n):
            q_out = (p[i] - p[i + 1]) * G[i] if i < n - 1 else 0.0
            f[i] = q_in - q_out
            q_in = q_out
            di[i] = -kk[i] * gsum[i]
            if i < n - 1:
                lo[i] = G[i] * kk[i]
                up[i] = G[i] * kk[i + 1]
        cap = step_cap(kk, gsum, unstable_step)
        if near and cap == math.inf:
            cap = NEAR_LIMIT_CAP
        return ok, cap

    @jitable(inline="always")
    def stage_rhs(args, t, dt, y, f):  # pragma: no cover - compiled
        code, C, E, P, inv_v0, G, gsum, q0, slope, t0, vstop, vmax, unstable_step, p, kk = args
        n = y.size
        fine = True
        for i in range(n):  # the domain and the pressures, chamber by chamber
            v = y[i]
            if not (v > 0.0 and v < vmax[i]):
                return False
            pi = pressure_fn(v * inv_v0[i], code, C, E, P, i)
            p[i] = pi
            if not math.isfinite(pi):
                fine = False
        if not fine:
            return False
        q_in = q0 + slope * ((t - t0) + dt)
        for i in range(n):  # the tube balance
            q_out = (p[i] - p[i + 1]) * G[i] if i < n - 1 else 0.0
            f[i] = q_in - q_out
            q_in = q_out
        return True

    return rhs_jac, stage_rhs


_rhs_jac, _stage_rhs = _chain_callbacks(chamber_slope, chamber_pressure)


@jitable(inline="always")
def _time_slope(args, t, dt, out):  # pragma: no cover - compiled
    slope = args[8]
    if slope == 0.0:
        return False
    for i in range(out.size):
        out[i] = 0.0
    out[0] = slope
    return True


@jitable(inline="always")
def _in_domain(args, y):  # pragma: no cover - compiled
    vmax = args[11]
    for i in range(y.size):
        if not (y[i] > 0.0 and y[i] < vmax[i]):
            return False
    return True


@jitable(inline="always")
def _stop(args, y):  # pragma: no cover - compiled
    vstop = args[10]
    for i in range(y.size):
        if y[i] < vstop[i]:
            return True
    return False


#: the compiled form's callbacks (plain Python when Python calls them)
COMPILED_CALLBACKS = (_rhs_jac, _stage_rhs, _time_slope, _in_domain, _stop)

#: the modules compiled into the kernel besides this one (its cache key covers them)
KERNEL_SOURCES = (
    "ogdenfit.integrate.rodas4",
    "ogdenfit.integrate.rodas4_tableau",
    "ogdenfit.integrate.rodas5",
    "ogdenfit.integrate.rodas5_tableau",
    "ogdenfit.integrate.step_control",
    "ogdenfit.integrate.tridiagonal",
    "ogdenfit.integrate.vector_ops",
    "ogdenfit.simulation.power_sum_kernel",
    "ogdenfit.simulation.law_kernels",
)


def _build_kernel(fingerprint: int, steps: Any = rodas4_steps, method: str = "rodas4") -> Any:
    def chain_piece_kernel(
        t0, t1, y0, rtol, atol, h0, max_step, max_steps,
        code, C, E, P, inv_v0, G, gsum, q0, slope, vstop, vmax, unstable_step,
    ):  # fmt: skip  # pragma: no cover - compiled
        if fingerprint < 0:  # never: ties numba's cache key to the sources compiled in
            h0 = -1.0
        n = y0.size
        args = (code, C, E, P, inv_v0, G, gsum, q0, slope, t0, vstop, vmax, unstable_step,
                np.empty(n), np.empty(n))  # fmt: skip
        problem = (_rhs_jac, _stage_rhs, _time_slope, _in_domain, _stop)
        return steps(problem, args, t0, t1, y0, rtol, atol, h0, max_step, max_steps)

    return njit(cache=True, name=f"{__name__}.chain_piece_kernel.{method}")(chain_piece_kernel)


#: the integration methods of the chain kernel: the compiled method, the same as plain Python
STEPS = {
    "rodas4": (rodas4_steps, rodas4_steps_numpy),
    "rodas5": (rodas5_steps, rodas5_steps_numpy),
}

_KERNELS: dict[str, Any] = {}


def compiled_kernel(method: str = "rodas4") -> Any:
    """The compiled chain kernel of ``method`` (a key of :data:`STEPS`; built on first use;
    numba compiles it on its first call, or loads it from its on-disk cache)."""
    kernel = _KERNELS.get(method)
    if kernel is None:
        kernel = _build_kernel(source_fingerprint(*KERNEL_SOURCES), STEPS[method][0], method)
        _KERNELS[method] = kernel
    return kernel


def _build_user_kernel(rhs_jac: Any, stage_rhs: Any, steps: Any) -> Any:
    def chain_piece_kernel(
        t0, t1, y0, rtol, atol, h0, max_step, max_steps,
        code, C, E, P, inv_v0, G, gsum, q0, slope, vstop, vmax, unstable_step,
    ):  # fmt: skip  # pragma: no cover - compiled
        n = y0.size
        args = (code, C, E, P, inv_v0, G, gsum, q0, slope, t0, vstop, vmax, unstable_step,
                np.empty(n), np.empty(n))  # fmt: skip
        problem = (rhs_jac, stage_rhs, _time_slope, _in_domain, _stop)
        return steps(problem, args, t0, t1, y0, rtol, atol, h0, max_step, max_steps)

    return njit(cache=False)(chain_piece_kernel)


_USER_KERNELS: dict[Any, Any] = {}


def user_kernel(tension: Any, steps: Any = rodas4_steps) -> Any:
    """The chain kernel with a registered law's compiled ``tension`` in it
    (:func:`~ogdenfit.simulation.law_kernels.user_pressures`; the other chambers as the
    built-in kernel evaluates them) and the method ``steps`` (RODAS4 by default), built once
    per function and process; numba compiles it on its first call (not cached on disk: the
    function is the user's)."""
    kern = _USER_KERNELS.get((tension, steps))
    if kern is None:
        from ogdenfit.simulation.law_kernels import user_pressures

        kern = _build_user_kernel(*_chain_callbacks(*user_pressures(tension)), steps)
        _USER_KERNELS[(tension, steps)] = kern
    return kern


def run_compiled_piece(
    t0: float,
    t1: float,
    y0: Array,
    rtol: float,
    atol: Array,
    h0: float,
    max_step: float,
    max_steps: int,
    kern: tuple[Array, Array, Array, Array, Array, Array, Array],
    q0: float,
    slope: float,
    vstop: Array,
    vmax: Array,
    unstable_step: float,
    method: str = "rodas4",
    kernel: Any = None,
) -> tuple[Any, ...]:
    """One protocol piece through the compiled kernel.

    Parameters
    ----------
    t0, t1 : float
        The piece, s.
    y0 : ndarray, shape (N,)
        Volumes at ``t0``, m^3.
    rtol, atol : float, ndarray
        Tolerances (``atol`` per chamber, m^3).
    h0, max_step : float
        First trial step (``<= 0``: a guess) and the largest step, s.
    max_steps : int
        Budget of step attempts.
    kern : tuple
        ``(code, C, E, P, inv_v0, G, gsum)``: the chambers' law codes, power sums in pair
        form and ``I1``-law parameters (:func:`~ogdenfit.simulation.law_kernels.law_table`),
        ``1 / V0``, the tube conductances and their sums per chamber.
    q0, slope : float
        The pump's inflow at ``t0`` (m^3/s) and its rate of change (m^3/s^2).
    vstop, vmax : ndarray, shape (N,)
        Stop below ``vstop``; the domain ends at ``vmax`` (m^3).
    unstable_step : float
        e-folds of the growth bound allowed per step while the chain is unstable.
    method : str
        ``"rodas4"`` or ``"rodas5"`` (:data:`STEPS`).
    kernel : callable, optional
        The compiled kernel to run instead of :func:`compiled_kernel`'s: a
        :func:`user_kernel`.

    Returns
    -------
    tuple
        What :func:`~ogdenfit.integrate.rodas4.rodas4_steps` returns.
    """
    return (compiled_kernel(method) if kernel is None else kernel)(
        float(t0),
        float(t1),
        np.ascontiguousarray(y0, dtype=float),
        float(rtol),
        np.ascontiguousarray(atol, dtype=float),
        float(h0),
        float(max_step),
        int(max_steps),
        kern[0],
        kern[1],
        kern[2],
        kern[3],
        kern[4],
        kern[5],
        kern[6],
        float(q0),
        float(slope),
        np.ascontiguousarray(vstop, dtype=float),
        np.ascontiguousarray(vmax, dtype=float),
        float(unstable_step),
    )


# ------------------------------------------------------------------ numpy form
# args = (ode, q0, slope, t0, vstop, vmax, bounded, unstable_step)


def _np_rhs_jac(args, t, dt, y, f, lo, di, up):
    ode, q0, slope, t0, vstop, vmax, bounded, unstable_step = args
    f_, lo_, di_, up_, k = ode.rhs_jacobian(t, y, q0 + slope * ((t - t0) + dt))
    if not (np.isfinite(f_).all() and np.isfinite(k).all()):
        return False, math.inf
    f[:] = f_
    lo[:] = lo_
    di[:] = di_
    up[:] = up_
    if (k < 0).any() and float(stability_indicator(k)) < 0:  # a growing mode: cap the step
        mu = growth_rate_bound(k, ode._gsum)
        if mu > 0:
            return True, unstable_step / mu
    ky = k * y  # (V / p) dp/dV < NEAR_LIMIT: a chamber close to its limit point
    if ((ky > 0.0) & (ky < NEAR_LIMIT * ode.pressures(y))).any():
        return True, NEAR_LIMIT_CAP
    return True, math.inf


def _np_in_domain(args, y):
    vmax, bounded = args[5], args[6]
    return bool((y > 0.0).all() and (not bounded or (y < vmax).all()))


def _np_stage_rhs(args, t, dt, y, f):
    if not _np_in_domain(args, y):
        return False
    ode, q0, slope, t0 = args[0], args[1], args[2], args[3]
    f[:] = ode.rhs(t, y, q0 + slope * ((t - t0) + dt))
    return bool(np.isfinite(f).all())


def _np_time_slope(args, t, dt, out):
    slope = args[2]
    if slope == 0.0:
        return False
    out[:] = 0.0
    out[0] = slope
    return True


def _np_stop(args, y):
    return bool((y < args[4]).any())


#: the numpy form's callbacks
NUMPY_CALLBACKS = (_np_rhs_jac, _np_stage_rhs, _np_time_slope, _np_in_domain, _np_stop)


def run_numpy_piece(
    ode: ChainODE,
    piece: Piece,
    y0: Array,
    rtol: float,
    atol: Array,
    h0: float,
    max_step: float,
    max_steps: int,
    vstop: Array,
    unstable_step: float,
    method: str = "rodas4",
) -> tuple[Any, ...]:
    """One protocol piece of ``ode``'s chain, any law, with the method run as plain Python
    (arguments as :func:`run_compiled_piece`; the lock-up volumes are ``ode.volume_max``)."""
    vmax = ode.volume_max
    args = (
        ode,
        float(piece.q0),
        float(piece.slope),
        float(piece.t0),
        np.asarray(vstop, dtype=float),
        vmax,
        bool(np.any(np.isfinite(vmax))),
        float(unstable_step),
    )
    return STEPS[method][1](
        NUMPY_CALLBACKS,
        args,
        float(piece.t0),
        float(piece.t1),
        np.array(y0, dtype=float),
        float(rtol),
        np.ascontiguousarray(atol, dtype=float),
        float(h0),
        float(max_step),
        int(max_steps),
    )
