"""The chain's power-sum pressures, evaluated as compiled code does: pairs of powers, one
exponential per pair.

:class:`~ogdenfit.simulation.chain_ode.TensionKernel` writes the pressure of a chamber whose
law is a power sum of the stretch (Ogden, Mooney-Rivlin, neo-Hookean) as
``p_i = sum_k C[k, i] lam_i**E[k, i]``. :func:`pair_form` puts ``C``, ``E`` in pairs of terms
whose second power follows from the first by a division; :func:`power_sum` and
:func:`power_sum_slope` evaluate the sum at ``x = lam**3 = V / V0``. Both are
:func:`~ogdenfit.integrate.jit.jitable`: compiled into the chain's RODAS4 kernel
(:mod:`ogdenfit.simulation.chain_kernel`) and into the compiled event analysis
(:mod:`ogdenfit.simulation.event_kernels`), plain Python when Python calls them.

Cost: ``exp(e * log(lam))`` with one logarithm per chamber and one exponential per pair, the
pair's second power by division (a cube root and six ``pow`` calls per chamber before, which
took ~80 % of a compiled step).
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.integrate.jit import jitable

Array = NDArray[np.float64]

#: relative tolerance on ``E[2j + 1] = -2 E[2j] - 9`` for the pairs of :func:`pair_form`
PAIR_RTOL = 1e-14


def pair_form(C: ArrayLike, E: ArrayLike) -> tuple[Array, Array]:
    """The power sum ``sum_k C[k, i] lam**E[k, i]`` as pairs of terms ``(2j, 2j + 1)`` with
    ``E[2j + 1] = -2 E[2j] - 9``, the form :func:`power_sum` evaluates.

    A power-sum law's tension comes in such pairs: Ogden's ``alpha`` gives
    ``lam**(alpha - 3)`` and ``lam**(-2 alpha - 3)`` (Mooney-Rivlin and neo-Hookean are Ogden
    pairs with alpha = +-2), and the second power is the first's ``1 / (w**2 lam**9)`` with
    ``lam**9 = (V / V0)**3``, which saves an exponential per pair. ``C``, ``E`` are returned
    as they are when their terms pair up: the exponents to ``PAIR_RTOL`` relative (a few
    units in the last place of the exponents as stored; the second power is then
    ``lam**E[2j + 1]`` to a relative ``PAIR_RTOL |log lam|``, round-off), or both
    coefficients zero (the padding of a chain whose laws have fewer terms); a pair listed
    partner first is swapped. Otherwise every term gets a partner of coefficient zero (twice
    the terms, the same sum).

    Parameters
    ----------
    C : array_like, shape (K, N)
        Coefficients of chamber ``i``'s terms, Pa.
    E : array_like, shape (K, N)
        Their exponents of the stretch.

    Returns
    -------
    C, E : ndarray, shape (K', N)
        The same sum in pairs (``K' = K`` or ``2 K``), C-contiguous.
    """
    C = np.ascontiguousarray(C, dtype=float)
    E = np.ascontiguousarray(E, dtype=float)
    nk = C.shape[0]
    if nk % 2 == 0:
        a, b = E[0::2], E[1::2]
        ca, cb = C[0::2], C[1::2]
        forward = np.abs(b - (-2.0 * a - 9.0)) <= PAIR_RTOL * (np.abs(b) + 9.0)
        forward |= (ca == 0.0) & (cb == 0.0)
        backward = np.abs(a - (-2.0 * b - 9.0)) <= PAIR_RTOL * (np.abs(a) + 9.0)
        if bool(np.all(forward | backward)):
            if not np.any(~forward):
                return C, E
            swap = ~forward  # a pair listed partner first (Mooney-Rivlin's c01 terms)
            C2, E2 = C.copy(), E.copy()
            C2[0::2] = np.where(swap, cb, ca)
            C2[1::2] = np.where(swap, ca, cb)
            E2[0::2] = np.where(swap, b, a)
            E2[1::2] = np.where(swap, a, b)
            return C2, E2
    C2 = np.zeros((2 * nk, C.shape[1]))
    E2 = np.empty((2 * nk, C.shape[1]))
    C2[0::2] = C
    E2[0::2] = E
    E2[1::2] = -2.0 * E - 9.0
    return C2, E2


_PAIRED: weakref.WeakKeyDictionary[Any, tuple[Array, Array]] = weakref.WeakKeyDictionary()


def paired_power_sums(kernel: Any) -> tuple[Array, Array]:
    """:func:`pair_form` of a :class:`~ogdenfit.simulation.chain_ode.TensionKernel`'s power
    sums (``kernel._C1``, ``kernel._E1``), computed once per kernel (the integrator and the
    event analysis of every run on the same chain share it)."""
    try:
        cached = _PAIRED.get(kernel)
    except TypeError:  # not weakly referenceable or not hashable: no cache
        return pair_form(kernel._C1, kernel._E1)
    if cached is None:
        cached = pair_form(kernel._C1, kernel._E1)
        _PAIRED[kernel] = cached
    return cached


@jitable
def power_sum(x: float, C: Array, E: Array, i: int) -> float:
    """``p_i = sum_k C[k, i] lam**E[k, i]`` at ``x = lam**3 = V / V0`` (``x > 0``), Pa.

    ``C``, ``E`` in :func:`pair_form`. Per pair, ``w = exp(E[2j] log(lam))`` and its partner
    ``1 / (w**2 x**3)``. Both powers equal ``lam**e`` to round-off (a relative error of a few
    ``|e log lam|`` units in the last place, as a cube root followed by ``pow``).
    """
    loglam = math.log(x) / 3.0
    x3 = x * x * x
    s = 0.0
    for k in range(0, C.shape[0], 2):
        w = math.exp(E[k, i] * loglam)
        s += C[k, i] * w
        s += C[k + 1, i] / (w * w * x3)
    return s


@jitable
def power_sum_slope(x: float, C: Array, E: Array, i: int) -> tuple[float, float]:
    """``(p_i, lam dp_i/dlam)`` at ``x = V / V0`` (Pa, Pa), evaluated as :func:`power_sum`."""
    loglam = math.log(x) / 3.0
    x3 = x * x * x
    s = 0.0
    ds = 0.0
    for k in range(0, C.shape[0], 2):
        w = math.exp(E[k, i] * loglam)
        w2 = 1.0 / (w * w * x3)
        s += C[k, i] * w
        ds += C[k, i] * E[k, i] * w
        s += C[k + 1, i] * w2
        ds += C[k + 1, i] * E[k + 1, i] * w2
    return s, ds
