"""The per-element work of a RODAS4 step, in two interchangeable forms: loops to compile, numpy
to run as plain Python.

:func:`~ogdenfit.integrate.rodas4.rodas4_steps` holds the method's logic (step control,
stages, rejections, time, nodes, stop) once, and leaves every operation on whole vectors to
ten functions it calls by name, the fields of :class:`VectorOps`:

* :data:`LOOP_OPS`: the loops, per-element Python that numba compiles into the method
  (inlined, ``jitable(inline="always")``, except the workspace and the factorisation), the names
  :func:`~ogdenfit.integrate.rodas4.rodas4_steps` is written with;
* :data:`NUMPY_OPS`: the same arithmetic as numpy calls and LAPACK (``dgttrf``, ``dgttrs``),
  for plain Python, where a loop over the elements would cost Python's ~50 ns per element
  and operation. :func:`with_vector_ops` rebinds the method's names to them:
  :data:`~ogdenfit.integrate.rodas4.rodas4_steps_numpy`.

Both sets give the same numbers bit for bit: every element is computed by the same
operations in the same order (elementwise sums in the order of the loops; the reductions
that are sums, the error norms, as sequential cumulative sums; LAPACK's elimination is the
loops'), which the tests check. So the uncompiled and the compiled method take the same
steps, as far as the problem's own functions agree.

The functions, in the order of :class:`VectorOps` (``N`` the state's length, ``K`` the
``(6, N)`` stage increments ``k_1 .. k_6``):

``stage_workspace(n) -> lu``
    Room for the stage matrix's factors.
``scaled_norm(f, y, atol, rtol) -> float``
    ``||f / (atol + rtol |y|)||``, RMS (the floor test's ``h ||f / sc||``).
``zero_column_sums(lo, di, up) -> bool``
    Whether ``J`` has zero column sums (then the stages are solved in the partial sums).
``max_abs(x) -> float``
    ``max |x_i|`` (NaNs ignored; 0 for none), for the conditioning of the stage matrix.
``factor_stage_matrix(lo, di, up, inv_hg, partial_sums, lu) -> bool``
    Factor ``I / (h gamma) - J`` into ``lu``; False when it is singular.
``stage_value(y, K, s, yemb, ystage, coef) -> bool``
    Stage ``s``'s value into ``ystage``, for ``s = 1 .. 5``: ``y + sum_(j<s) A[s, j] k_j``
    (also into ``yemb`` at ``s = 4``: the fifth stage value ``y5``), and at ``s = 5`` the
    embedded solution ``y5 + k_5`` (into ``yemb`` and ``ystage``). False when an element is
    not finite. ``coef``: scratch of 6 (the loops' coefficients of the stage).
``stage_sum(b, src, K, s, h, slope_on, hd, dfdt, coef)``
    Stage ``s``'s right-hand side into ``b``: ``src + sum_(j<s) (C[s, j] / h) k_j``, plus
    ``hd * dfdt`` when ``slope_on`` (``src`` is ``f(y)`` at ``s = 0`` and ``b`` itself
    after, holding the stage's ``f``).
``solve_stage(lu, partial_sums, b, K, s)``
    ``k_s`` into ``K[s]`` from the factors (``b`` is overwritten).
``new_state(yemb, K, y, ynew, atol, rtol) -> (finite, e2)``
    The solution ``yemb + k_6`` into ``ynew``, whether it is finite, and (when it is) the
    sum ``e2`` of the squared scaled error estimate ``k_6 / (atol + rtol max(|y|, |ynew|))``.
``record(ys, h1s, h2s, row, y, K, chord)``
    A node: ``y`` into ``ys[row]`` and the dense-output coefficients ``sum_j H1[j] k_j``,
    ``sum_j H2[j] k_j`` into ``h1s[row]``, ``h2s[row]`` (zero for a ``chord``).
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ogdenfit.integrate.jit import jitable
from ogdenfit.integrate.rodas4_tableau import A_ROWS, C_ROWS, H1, H2, A, C
from ogdenfit.integrate.step_control import scaled_norm, scaled_norm_numpy
from ogdenfit.integrate.tridiagonal import (
    factor_stage_matrix,
    lapack_factor_stage_matrix,
    lapack_solve_stage,
    lapack_workspace,
    solve_stage,
    stage_workspace,
    zero_column_sums,
    zero_column_sums_numpy,
)

Array = NDArray[np.float64]


class VectorOps(NamedTuple):
    """The vector operations of a RODAS4 step (see the module notes for each)."""

    stage_workspace: Callable[..., Any]
    scaled_norm: Callable[..., float]
    zero_column_sums: Callable[..., bool]
    max_abs: Callable[..., float]
    factor_stage_matrix: Callable[..., bool]
    stage_value: Callable[..., bool]
    stage_sum: Callable[..., None]
    solve_stage: Callable[..., None]
    new_state: Callable[..., tuple[bool, float]]
    record: Callable[..., None]


# ------------------------------------------------------------------ loops (compiled)
@jitable(inline="always")
def max_abs(x: Array) -> float:
    """``max |x_i|``, NaNs ignored, 0 for an empty ``x``."""
    m = 0.0
    for i in range(x.size):
        v = abs(x[i])
        if v > m:
            m = v
    return m


@jitable(inline="always")
def stage_value(y: Array, K: Array, s: int, yemb: Array, ystage: Array, coef: Array) -> bool:
    """Stage ``s``'s value (``s = 1 .. 5``) into ``ystage`` (see the module notes)."""
    n = y.size
    ok = True
    for j in range(s):
        coef[j] = A[s, j]
    for i in range(n):
        if s < 5:
            v = y[i]
            for j in range(s):
                v += coef[j] * K[j, i]
            if s == 4:
                yemb[i] = v
        else:
            v = yemb[i] + K[4, i]  # the embedded solution y5 + k5
            yemb[i] = v
        ystage[i] = v
        if not math.isfinite(v):
            ok = False
    return ok


@jitable(inline="always")
def stage_sum(
    b: Array,
    src: Array,
    K: Array,
    s: int,
    h: float,
    slope_on: bool,
    hd: float,
    dfdt: Array,
    coef: Array,
) -> None:
    """Stage ``s``'s right-hand side into ``b`` (see the module notes)."""
    n = b.size
    for j in range(s):
        coef[j] = C[s, j] / h
    for i in range(n):
        acc = src[i]
        for j in range(s):
            acc += coef[j] * K[j, i]
        if slope_on:
            acc += hd * dfdt[i]
        b[i] = acc


@jitable(inline="always")
def new_state(
    yemb: Array, K: Array, y: Array, ynew: Array, atol: Array, rtol: float
) -> tuple[bool, float]:
    """The new state into ``ynew``, its finiteness and squared scaled error sum."""
    ok = True
    err = 0.0
    for i in range(y.size):
        yn = yemb[i] + K[5, i]
        ynew[i] = yn
        if not math.isfinite(yn):
            ok = False
        e = K[5, i] / (atol[i] + rtol * max(abs(y[i]), abs(yn)))
        err += e * e  # not e**2: Python's pow may differ from the product by an ulp
    return ok, err


@jitable(inline="always")
def record(ys: Array, h1s: Array, h2s: Array, row: int, y: Array, K: Array, chord: bool) -> None:
    """A node into row ``row`` of ``ys``, ``h1s``, ``h2s`` (see the module notes)."""
    for i in range(y.size):
        ys[row, i] = y[i]
        a1 = 0.0
        a2 = 0.0
        if not chord:
            for j in range(5):
                a1 += H1[j] * K[j, i]
                a2 += H2[j] * K[j, i]
        h1s[row, i] = a1
        h2s[row, i] = a2


#: the loop form: what :func:`~ogdenfit.integrate.rodas4.rodas4_steps` calls, compiled or
#: as plain Python (the reference the numpy form is tested against)
LOOP_OPS = VectorOps(
    stage_workspace,
    scaled_norm,
    zero_column_sums,
    max_abs,
    factor_stage_matrix,
    stage_value,
    stage_sum,
    solve_stage,
    new_state,
    record,
)


# ------------------------------------------------------------------ numpy (plain Python)
_H1 = tuple(float(x) for x in H1)
_H2 = tuple(float(x) for x in H2)


def max_abs_numpy(x: Array) -> float:
    """:func:`max_abs` in numpy."""
    return float(np.fmax.reduce(np.abs(x), initial=0.0))


def stage_value_numpy(y: Array, K: Array, s: int, yemb: Array, ystage: Array, coef: Array) -> bool:
    """:func:`stage_value` in numpy (the terms added in the same order)."""
    if s < 5:
        tmp = np.empty_like(y)
        np.copyto(ystage, y)
        for j, a in enumerate(A_ROWS[s]):
            np.multiply(K[j], a, out=tmp)
            ystage += tmp
        if s == 4:
            np.copyto(yemb, ystage)
    else:
        yemb += K[4]
        np.copyto(ystage, yemb)
    return bool(np.isfinite(ystage).all())


def stage_sum_numpy(
    b: Array,
    src: Array,
    K: Array,
    s: int,
    h: float,
    slope_on: bool,
    hd: float,
    dfdt: Array,
    coef: Array,
) -> None:
    """:func:`stage_sum` in numpy (the terms added in the same order)."""
    if b is not src:
        np.copyto(b, src)
    if s or slope_on:
        tmp = np.empty_like(b)
        for j, c in enumerate(C_ROWS[s]):
            np.multiply(K[j], c / h, out=tmp)
            b += tmp
        if slope_on:
            np.multiply(dfdt, hd, out=tmp)
            b += tmp


def new_state_numpy(
    yemb: Array, K: Array, y: Array, ynew: Array, atol: Array, rtol: float
) -> tuple[bool, float]:
    """:func:`new_state` in numpy (the squares summed in the same order; ``e2`` is 0 when
    the state is not finite, and then unused)."""
    np.add(yemb, K[5], out=ynew)
    if not np.isfinite(ynew).all():
        return False, 0.0
    sc = np.maximum(np.abs(y), np.abs(ynew))
    sc *= rtol
    sc += atol
    e = K[5] / sc
    e *= e
    return True, float(np.cumsum(e)[-1])


def record_numpy(
    ys: Array, h1s: Array, h2s: Array, row: int, y: Array, K: Array, chord: bool
) -> None:
    """:func:`record` in numpy (the terms added in the same order)."""
    ys[row] = y
    r1 = h1s[row]
    r2 = h2s[row]
    if chord:
        r1[:] = 0.0
        r2[:] = 0.0
        return
    tmp = np.empty_like(y)
    np.multiply(K[0], _H1[0], out=r1)
    np.multiply(K[0], _H2[0], out=r2)
    for j in range(1, 5):
        np.multiply(K[j], _H1[j], out=tmp)
        r1 += tmp
        np.multiply(K[j], _H2[j], out=tmp)
        r2 += tmp


#: the numpy form, bound into :data:`~ogdenfit.integrate.rodas4.rodas4_steps_numpy`
NUMPY_OPS = VectorOps(
    lapack_workspace,
    scaled_norm_numpy,
    zero_column_sums_numpy,
    max_abs_numpy,
    lapack_factor_stage_matrix,
    stage_value_numpy,
    stage_sum_numpy,
    lapack_solve_stage,
    new_state_numpy,
    record_numpy,
)


def with_vector_ops(method: Callable[..., Any], ops: VectorOps) -> Callable[..., Any]:
    """``method`` (a function written with the names of :class:`VectorOps`) with those names
    bound to ``ops``: the same code object and defaults, new globals.

    For plain Python only (numba compiles ``method`` itself, with its own names). Raises
    ``NameError`` when ``method``'s module does not define one of the names, so that a
    renamed operation cannot be silently left in its loop form.
    """
    namespace = dict(method.__globals__)
    missing = [name for name in ops._fields if name not in namespace]
    if missing:
        raise NameError(f"{method.__qualname__} does not use {', '.join(missing)}")
    namespace.update(ops._asdict())
    bound = types.FunctionType(
        method.__code__, namespace, method.__name__, method.__defaults__, method.__closure__
    )
    bound.__doc__ = method.__doc__
    bound.__qualname__ = method.__qualname__
    bound.__kwdefaults__ = method.__kwdefaults__
    return bound


__all__ = ["LOOP_OPS", "NUMPY_OPS", "VectorOps", "with_vector_ops"]
