"""Forward simulation of a chamber chain driven by one pump.

:func:`simulate` integrates the chain's volume ODE (:mod:`ogdenfit.simulation.chain_ode`) over a
:class:`~ogdenfit.simulation.protocol.Protocol`, piece by piece (integration restarts at every
breakpoint), and returns a :class:`Trajectory`: a pandas frame of the solution, the chambers' binary
states and their transitions found by event location, the volume invariant, the tolerance
used and why, and a plausibility check.

Default solver: ``method="rodas4"``, a six-stage, order-4, L-stable Rosenbrock method with
the analytic tridiagonal Jacobian (:mod:`ogdenfit.integrate.rodas4`; the chain as its
problem: :mod:`ogdenfit.simulation.chain_kernel`, compiled by numba for every built-in law),
chosen by measurement (see ``benchmarks/README.md``). Any ``scipy.integrate.solve_ivp``
method ("RK45", "DOP853", "Radau", "BDF", "LSODA", ...) and ``"odeint"`` can be asked for
instead, with or without the analytic Jacobian (``jacobian=False``), e.g. for benchmarks.

Low-level access for other solvers: :class:`~ogdenfit.simulation.chain_ode.ChainODE` (``rhs``,
``jacobian_banded``, ...), :func:`~ogdenfit.simulation.tolerance.default_tolerance`; the
chain as RODAS4 callbacks: :mod:`ogdenfit.simulation.chain_kernel`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time as _time
import weakref
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.core.arguments import positive_scalar
from ogdenfit.core.formatting import fmt_duration
from ogdenfit.core.warn import warn_caller
from ogdenfit.integrate import jit as _jit
from ogdenfit.integrate.dense_output import RosenbrockDense
from ogdenfit.integrate.rodas4 import (
    STATUS_MESSAGES,
    STATUS_STOPPED,
    IntegrationError,
)
from ogdenfit.simulation import chain_kernel
from ogdenfit.simulation.chain import Chain, chain_memo
from ogdenfit.simulation.chain_ode import ChainODE
from ogdenfit.simulation.methods import (
    AUTO_RODAS5_TIGHTEN,
    METHODS,
    ROSENBROCK,
    rosenbrock_method,
)
from ogdenfit.simulation.protocol import Piece, Protocol
from ogdenfit.simulation.scipy_methods import failure_message, run_scipy
from ogdenfit.simulation.tolerance import Tolerance, resolve_tolerance
from ogdenfit.simulation.trajectory import SolverStats, StopInfo, Trajectory
from ogdenfit.simulation.trajectory_analysis import analyse

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

__all__ = ["ChamberEmptied", "METHODS", "simulate"]


#: smallest relative slack of the deflation floor (round-off at rest on the floor is not a
#: crossing); the slack in use is ``max(FLOOR_SLACK, FLOOR_SLACK_RTOL * rtol)`` so that the
#: integration error a chamber resting at the floor may carry (a few rtol) does not stop a run
FLOOR_SLACK = 1e-9
#: slack of the deflation floor per unit of the relative tolerance in use
FLOOR_SLACK_RTOL = 10.0
#: an unstable chain must not be stepped faster than this many e-folds of its growth bound
UNSTABLE_STEP = 1.0


class ChamberEmptied(IntegrationError):
    """A chamber was deflated below ``min_stretch`` (raised with ``on_empty="raise"``)."""


# ---------------------------------------------------------------------------- driver
_ODE_CACHE: weakref.WeakKeyDictionary[Chain, ChainODE] = weakref.WeakKeyDictionary()


#: facts of a chain computed once (``functools.cached_property``) that an equal chain shares
#: (immutable tuples; equal chains have equal chambers, so equal limit points and groups)
_SHARED_FACTS = ("limit_points", "identical_groups")


def _ode_for(chain: Chain) -> ChainODE:
    memo = chain_memo(chain)  # this very chain's (no hashing of every chamber)
    ode = memo.get("ode")
    if ode is None:
        ode = memo["ode"] = _equal_chains_ode(chain)
    return ode  # type: ignore[no-any-return]


def _equal_chains_ode(chain: Chain) -> ChainODE:
    try:
        ode = _ODE_CACHE.get(chain)
    except TypeError:  # unhashable chamber law
        return ChainODE(chain)
    if ode is None:
        ode = ChainODE(chain)
        try:
            _ODE_CACHE[chain] = ode
        except TypeError:
            pass
    elif ode.chain is not chain:  # an equal chain built again (a fit builds one per call)
        known, mine = ode.chain.__dict__, chain.__dict__
        for name in _SHARED_FACTS:
            if name in known and name not in mine:
                mine[name] = known[name]
    return ode


def _initial_volumes(chain: Chain, initial_stretch: Any, ode: ChainODE) -> Array:
    if initial_stretch is None:  # V0 * 1**3: the stress-free volumes themselves
        return chain.volume0.copy()
    else:
        lam = np.asarray(initial_stretch, dtype=float)
        if lam.ndim == 0:
            lam = np.full(chain.n, float(lam))
        if lam.shape != (chain.n,):
            raise ValueError(
                f"initial_stretch must be a number or {chain.n} numbers; got shape {lam.shape}"
            )
        bad = ~np.isfinite(lam) | (lam <= 0)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"initial_stretch must be finite and > 0; got {lam[i]!r} at index {i}")
        over = lam >= ode.lam_max
        if np.any(over):
            i = int(np.argmax(over))
            raise ValueError(
                f"initial_stretch[{i}] = {lam[i]!r} is at or beyond the lock-up stretch "
                f"{ode.lam_max[i]:.6g} of chamber {i + 1}"
            )
    return chain.volume0 * lam**3


def simulate(
    chain: Chain,
    protocol: Protocol,
    *,
    initial_stretch: ArrayLike | float | None = None,
    method: str = "rodas4",
    rtol: float | None = None,
    atol: float | ArrayLike | None = None,
    jacobian: bool = True,
    min_stretch: float = 1.0,
    on_empty: str = "stop",
    max_step: float | None = None,
    n_grid: int = 1001,
    jit: bool | None = None,
) -> Trajectory:
    """Simulate a chain of chambers under a pump protocol.

    Parameters
    ----------
    chain : Chain
        Chambers, tubes and fluid.
    protocol : Protocol
        The pump's inflow.
    initial_stretch : float or array_like, optional
        Stretch of each chamber at t = 0 (default 1, the stress-free state, p = 0).
    method : str, default "rodas4"
        ``"rodas4"`` (ogdenfit's integrator), ``"rodas5"`` (its fifth-order Rodas5P, fewer
        steps at tight tolerances, :mod:`ogdenfit.integrate.rodas5`), ``"auto"`` (RODAS5
        when ``rtol <= 1e-10``, RODAS4 otherwise:
        :func:`~ogdenfit.simulation.methods.rosenbrock_method`), a ``solve_ivp`` method (``"RK45"``,
        ``"RK23"``, ``"DOP853"``, ``"Radau"``, ``"BDF"``, ``"LSODA"``) or ``"odeint"``.
    rtol : float, optional
        Relative tolerance. Default: derived from the chain's pressure lag, see
        :func:`~ogdenfit.simulation.tolerance.default_tolerance`; the trajectory records
        which and why.
    atol : float or array_like, optional
        Absolute tolerance on the volumes, m^3 (scalar or one per chamber). Default
        ``1e-3 * rtol * V0_i``.
    jacobian : bool, default True
        Give the analytic Jacobian to the implicit solve_ivp/odeint methods (banded for
        LSODA/odeint, sparse for BDF/Radau on long chains). ``rodas4`` always uses it.
    min_stretch : float, default 1.0
        Deflation floor. Below its stress-free size a thin membrane would be in compression
        and buckle, outside this model; when a chamber reaches ``min_stretch`` (its volume
        less a relative 1e-9; ``rodas4`` detects it with a slack ``max(1e-9, 10 rtol)`` so
        that the integration error of a chamber at rest on the floor does not count, then
        locates the crossing of the floor itself) the run stops there
        (``on_empty="stop"``: a warning, ``Trajectory.stopped`` says when and which
        chamber) or raises :class:`ChamberEmptied` (``on_empty="raise"``). Volumes never
        become negative.
    on_empty : {"stop", "raise"}
    max_step : float, str or pint.Quantity, optional
        Largest step: s, or a quantity such as ``"10 min"``.
    n_grid : int, default 1001
        Uniform samples added to the step nodes in :attr:`Trajectory.frame`.
    jit : bool, optional
        ``rodas4`` only: run the numba-compiled kernel (``True``), the numpy one
        (``False``), or the compiled one whenever numba is installed and every chamber's
        law has a compiled form (every built-in law, Mullins laws and fitted models of
        them, mixed freely; a registered law given a compiled ``tension``) (``None``,
        default; the environment
        variable ``OGDENFIT_JIT=0`` turns the automatic choice off). Both implement the
        same method and agree to round-off; ``Trajectory.solver.method`` says which ran
        (``"rodas4 (numba)"`` or ``"rodas4 (numpy)"``).

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError
        Bad arguments (the message names the argument and value).
    IntegrationError
        The solver failed or returned a state outside the physical domain; carries the
        time, the state and the solver's message.
    """
    if not isinstance(chain, Chain):
        raise ValueError(f"chain must be a Chain; got {chain!r}")
    if not isinstance(protocol, Protocol):
        raise ValueError(f"protocol must be a Protocol; got {protocol!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    if on_empty not in ("stop", "raise"):
        raise ValueError(f"on_empty must be 'stop' or 'raise'; got {on_empty!r}")
    try:
        min_stretch = float(min_stretch)
    except (TypeError, ValueError):
        raise ValueError(f"min_stretch must be a number > 0; got {min_stretch!r}") from None
    if not (np.isfinite(min_stretch) and min_stretch > 0):
        raise ValueError(f"min_stretch must be finite and > 0; got {min_stretch!r}")
    if int(n_grid) != n_grid or n_grid < 2:
        raise ValueError(f"n_grid must be an integer >= 2; got {n_grid!r}")
    if max_step is not None:  # s, or a quantity such as "1 h"
        max_step = positive_scalar(max_step, "max_step", "s")

    ode = _ode_for(chain)
    v0 = _initial_volumes(chain, initial_stretch, ode)
    lam0 = ode.stretch(v0)
    low = lam0 < min_stretch * (1 - 1e-12)
    if low.any():
        i = int(np.argmax(low))
        raise ValueError(
            f"initial_stretch of chamber {i + 1} ({lam0[i]:.6g}) is below min_stretch "
            f"({min_stretch:g})"
        )
    use_jit = method in ROSENBROCK and _use_jit(jit, ode)
    if use_jit:  # the chambers' limit points (tolerance, thresholds) by the compiled search
        if not ode.extrema_searched:
            _search_limit_points(chain)
            ode.extrema_searched = True
    v_total0 = float(v0.sum())
    pieces = protocol.resolve(chain.fluid, v_total0)
    tol = resolve_tolerance(chain, protocol, v_total0, rtol, atol, pieces=pieces)
    # the floor, less a relative 1e-9: round-off must not stop a chamber that rests at it
    vmin = chain.volume0 * min_stretch**3 * (1.0 - FLOOR_SLACK)
    # rodas4 detects the floor with a slack scaled by rtol (the integration error of a
    # chamber at rest on the floor is not a crossing) and then locates the crossing of vmin
    slack = max(FLOOR_SLACK, FLOOR_SLACK_RTOL * tol.rtol)
    v_detect = chain.volume0 * min_stretch**3 * (1.0 - slack)

    t_start = _time.perf_counter()
    if method in ROSENBROCK:
        name = rosenbrock_method(method, tol.rtol)  # "auto": RODAS5 at tight tolerances
        if method == "auto" and name == "rodas5":  # as accurate as RODAS4 at the asked rtol
            tol = dataclasses.replace(
                tol,
                rtol=tol.rtol * AUTO_RODAS5_TIGHTEN,
                atol=tuple(a * AUTO_RODAS5_TIGHTEN for a in tol.atol),
                reason=f"{tol.reason}; method='auto' runs rodas5 at x{AUTO_RODAS5_TIGHTEN:.3g}",
            )
        dense, stats, stop = _run_rodas(
            ode, pieces, v0, tol, vmin, v_detect, max_step, use_jit, name
        )
    else:
        dense, stats, stop = run_scipy(ode, pieces, v0, tol, vmin, max_step, method, jacobian)
    wall = _time.perf_counter() - t_start
    stats = SolverStats(
        stats.method, stats.n_steps, stats.n_rejected, stats.n_rhs, stats.n_jac, wall, stats.message
    )
    t_end = pieces[-1].t1 if stop is None else stop.time
    if stop is not None:
        msg = (
            f"simulation stopped at t = {fmt_duration(stop.time, 6)}: chamber {stop.chamber} "
            "reached "
            f"min_stretch = {min_stretch:g} ({stop.reason}); the remaining "
            f"{fmt_duration(pieces[-1].t1 - stop.time, 3)} of the protocol (until t = "
            f"{fmt_duration(pieces[-1].t1, 6)}) was not simulated"
        )
        if on_empty == "raise":
            vs = dense(np.array([stop.time]))[0]
            raise ChamberEmptied(msg, stop.time, vs, "chamber reached min_stretch")
        warn_caller(msg)
        logger.info(msg)
    return analyse(chain, protocol, pieces, tol, stats, dense, ode, v0, t_end, stop, int(n_grid))


def _search_limit_points(chain: Chain) -> None:
    """The extrema of the chain's laws not searched yet, by the compiled search where a law
    has one (:func:`~ogdenfit.simulation.stability_roots.law_extrema`: ~30 us for an Ogden
    law against ~0.8 ms for the numpy search), into the cache behind
    :meth:`ogdenfit.Chamber.limit_points` (a fit over a law's parameters builds a new law at
    every call)."""
    if "limit_points" in chain.__dict__:  # this chain's are known already
        return
    from ogdenfit.chamber import _law_extrema
    from ogdenfit.simulation.stability_roots import law_extrema

    for group in chain.identical_groups:
        _law_extrema(chain.chambers[group[0]].law, None, law_extrema)


def _use_jit(jit: bool | None, ode: ChainODE) -> bool:
    if jit is False or (jit is None and not _jit.enabled()):
        return False
    ok = _jit.AVAILABLE and (ode.kernel.compiled or ode.kernel.user_table is not None)
    if jit and not ok:
        raise ValueError(
            "jit=True needs numba installed and a law with a compiled form in every chamber "
            "(the built-in laws: Ogden, Mooney-Rivlin, neo-Hookean, Gent, Yeoh, "
            "Arruda-Boyce, Mullins of these; a registered law only with its compiled "
            "register_law(..., tension=)); use jit=None or False"
        )
    return bool(ok)


def _rodas_failure(
    ode: ChainODE, piece: Piece, t: float, y: Array, why: str, name: str = "rodas4"
) -> IntegrationError:
    """The error of a failed rodas4/5 step: time, protocol segment, stretches, solver message."""
    return IntegrationError(
        failure_message(ode, name, t, piece.segment, y, why),
        t,
        y,
        why,
    )


def _locate_floor(dense: RosenbrockDense, vmin: Array, v_detect: Array) -> tuple[float, int]:
    """Time and chamber of the last fall below ``vmin`` of the chambers that ended below
    ``v_detect`` (the earliest of them): the floor's crossing, not the detection's."""
    from scipy.optimize import brentq

    best_t, best_j = math.inf, -1
    for j in np.nonzero(dense.y[-1] < v_detect)[0]:
        above = np.nonzero(dense.y[:, j] >= vmin[j])[0]
        if above.size == 0:
            tj = float(dense.t[0])
        else:
            i = int(above[-1])  # y[i] >= vmin > y[i + 1]: this chamber's own crossing
            ta, tb = float(dense.t[i]), float(dense.t[i + 1])
            tj = float(
                brentq(
                    lambda t, j=int(j): dense.scalar(t, j) - vmin[j],
                    ta,
                    tb,
                    xtol=1e-12 * max(1.0, tb),
                )
            )
        if tj < best_t:
            best_t, best_j = tj, int(j)
    return best_t, best_j


#: budget of step attempts per protocol piece
MAX_STEPS = 1_000_000


def _run_rodas(
    ode: ChainODE,
    pieces: tuple[Piece, ...],
    v0: Array,
    tol: Tolerance,
    vmin: Array,
    v_detect: Array,
    max_step: float | None,
    use_jit: bool,
    name: str = "rodas4",
) -> tuple[RosenbrockDense, SolverStats, StopInfo | None]:
    """RODAS4 or RODAS5 (``name``) over the protocol's pieces (restarting at each), compiled
    or as numpy; the dense solution, the solver's counters and the deflation floor's
    crossing."""
    atol = np.asarray(tol.atol, dtype=float)
    hmax = math.inf if max_step is None else float(max_step)
    if use_jit:
        table, kernel = ode.kernel.compiled_table, None  # once per chain
        if table is None:  # a registered law's compiled tension: its own kernel
            *table, fn = ode.kernel.user_table
            kernel = chain_kernel.user_kernel(fn, chain_kernel.STEPS[name][0])
        code, c_pair, e_pair, p_law = table
        kern = (code, c_pair, e_pair, p_law, ode._inv_v0, ode.conductances, ode._gsum)
    ts, ys, h1s, h2s = [np.array([0.0])], [v0[None, :].copy()], [], []
    y = v0.copy()
    h = 0.0
    counters = np.zeros(5, dtype=np.int64)
    for piece in pieces:
        if use_jit:
            out = chain_kernel.run_compiled_piece(
                piece.t0,
                piece.t1,
                y,
                tol.rtol,
                atol,
                h,
                hmax,
                MAX_STEPS,
                kern,
                piece.q0,
                piece.slope,
                v_detect,
                ode.volume_max,
                UNSTABLE_STEP,
                method=name,
                kernel=kernel,
            )
        else:
            out = chain_kernel.run_numpy_piece(
                ode, piece, y, tol.rtol, atol, h, hmax, MAX_STEPS, v_detect, UNSTABLE_STEP, name
            )
        t_s, y_s, a1, a2, status, h, t_reached, y_reached, cnt = out
        counters += cnt
        ts.append(t_s)
        ys.append(y_s)
        h1s.append(a1)
        h2s.append(a2)
        if status < 0:
            why = STATUS_MESSAGES[int(status)]
            raise _rodas_failure(ode, piece, float(t_reached), y_reached, why, name)
        y = np.array(y_reached, dtype=float)
        if status == STATUS_STOPPED:
            break
    dense = RosenbrockDense(
        np.concatenate(ts), np.concatenate(ys), np.concatenate(h1s), np.concatenate(h2s)
    )
    n_rej, _, n_rhs, n_jac, _ = (int(c) for c in counters)
    label = f"{name} (numba)" if use_jit else f"{name} (numpy)"
    stop_info = None
    if dense.t.size >= 2 and bool((dense.y[-1] < v_detect).any()):
        t_stop, j = _locate_floor(dense, vmin, v_detect)
        stop_info = StopInfo(t_stop, j + 1, "deflation would shrink it below its floor")
    stats = SolverStats(label, dense.t.size - 1, n_rej, n_rhs, n_jac, 0.0)
    return dense, stats, stop_info
