"""Every built-in law's chamber pressure as compiled code: a law code and a parameter vector
per chamber, one kernel for chains of any (and mixed) laws.

The chain kernel (:mod:`ogdenfit.simulation.chain_kernel`) and the compiled event analysis
evaluate chamber ``i``'s pressure ``p_i`` and ``lam_i dp_i/dlam_i`` at ``x = lam_i**3 =
V_i / V0_i`` by :func:`chamber_slope` (and :func:`chamber_pressure`), which dispatch on the
chamber's law code ``code[i]``:

``LAW_POWER`` (0)
    a power sum of the stretch, ``p = sum_k C[k, i] lam**E[k, i]`` in
    :func:`~ogdenfit.simulation.power_sum_kernel.pair_form` (Ogden, Mooney-Rivlin,
    neo-Hookean: their ``tension_power_terms``), evaluated by
    :func:`~ogdenfit.simulation.power_sum_kernel.power_sum_slope`;
``LAW_I1_POLY`` (1)
    an energy ``W = f(I1 - 3)`` whose ``f'`` is a polynomial in ``I1 - 3 + s``:
    ``f'(x) = sum_j P[1 + j, i] (x + P[0, i])**j`` (Yeoh: ``s = 0``, ``(c10, 2 c20, 3
    c30)``; Arruda-Boyce's five-term series: ``s = 3``, the series in ``I1`` itself);
``LAW_GENT`` (2)
    Gent, ``f'(x) = P[0, i] / (P[1, i] - x)`` with ``P[0] = mu jm / 2``, ``P[1] = jm``.

Along the equibiaxial path ``I1 = 2 lam**2 + lam**-4`` and the thin-sphere tension of an
``I1`` law is ``T = f'(x) g(lam)`` with ``g = lam**-2 dI1/dlam = 4 (lam**-1 - lam**-7)``, so
``lam dT/dlam = f''(x) (lam dI1/dlam) g + f'(x) lam g'``. Every coefficient already carries
the chamber's ``(1 + c) d0 / r0`` (pressure, not tension). A Mullins law (Ogden-Roxburgh)
is its base law on the primary loading a chamber follows: it takes the base's code.

:func:`law_table` builds ``(code, C, E, P)`` for a chain's chambers, or None when a law has
no compiled form (a registered :class:`~ogdenfit.laws.user_law.UserLaw`, a law from outside
the package): the chain then runs on the numpy path. Codes go to the exact built-in classes
only (a subclass that changes a formula is not evaluated by its parent's code); the compiled
form of any other law that offers ``tension_power_terms`` is checked once against the law's
own ``tension`` (orders 0 and 1, relative 1e-9 on a stretch grid up to lock-up).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ogdenfit.integrate.jit import jitable, njit
from ogdenfit.simulation.chain import dict_key
from ogdenfit.simulation.power_sum_kernel import pair_form, power_sum, power_sum_slope

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: law codes of :func:`chamber_slope`
LAW_POWER = 0
LAW_I1_POLY = 1
LAW_GENT = 2
#: a registered law's own compiled tension (:func:`user_table`; not in the built-in kernel)
LAW_USER = 3

#: rows of the parameter array ``P`` (the shift and up to five coefficients of ``f'``)
N_PARAMS = 6

#: relative agreement the compiled form must show with the law's own tension (and slope)
CHECK_RTOL = 1e-9


# ------------------------------------------------------------------ compiled evaluation
@jitable
def _i1_terms(x: float) -> tuple[float, float, float, float, float]:
    """``(lam, I1 - 3, lam dI1/dlam, g, lam dg/dlam)`` on the equibiaxial path at ``x =
    lam**3``, with ``g = lam**-2 dI1/dlam = 4 (lam**-1 - lam**-7)``."""
    lam = math.exp(math.log(x) / 3.0)
    l2 = lam * lam
    il2 = 1.0 / l2
    il4 = il2 * il2
    il7 = il4 * il2 / lam
    xi = 2.0 * l2 + il4 - 3.0
    ldi1 = 4.0 * (l2 - il4)
    g = 4.0 * (1.0 / lam - il7)
    ldg = 4.0 * (7.0 * il7 - 1.0 / lam)
    return lam, xi, ldi1, g, ldg


@jitable
def _i1_derivs(code: int, xi: float, P: Array, i: int) -> tuple[float, float]:
    """``f'(x)``, ``f''(x)`` of an ``I1`` law (code ``LAW_I1_POLY`` or ``LAW_GENT``), Pa;
    NaN at or beyond Gent's lock-up."""
    if code == LAW_GENT:
        gap = P[1, i] - xi
        if not gap > 0.0:
            return math.nan, math.nan
        f1 = P[0, i] / gap
        return f1, f1 / gap
    z = xi + P[0, i]
    f1 = 0.0
    f2 = 0.0
    for j in range(P.shape[0] - 1, 0, -1):  # Horner, with the derivative alongside
        f2 = f2 * z + f1
        f1 = f1 * z + P[j, i]
    return f1, f2


@jitable
def chamber_pressure(x: float, code: Array, C: Array, E: Array, P: Array, i: int) -> float:
    """Pressure ``p_i`` (Pa) of chamber ``i`` at ``x = lam**3 = V / V0`` (``x > 0``)."""
    c = code[i]
    if c == LAW_POWER:
        return power_sum(x, C, E, i)
    lam, xi, ldi1, g, ldg = _i1_terms(x)
    f1, _ = _i1_derivs(c, xi, P, i)
    return f1 * g


@jitable
def chamber_slope(
    x: float, code: Array, C: Array, E: Array, P: Array, i: int
) -> tuple[float, float]:
    """``(p_i, lam dp_i/dlam)`` (Pa, Pa) of chamber ``i`` at ``x = V / V0``."""
    c = code[i]
    if c == LAW_POWER:
        return power_sum_slope(x, C, E, i)
    lam, xi, ldi1, g, ldg = _i1_terms(x)
    f1, f2 = _i1_derivs(c, xi, P, i)
    return f1 * g, f2 * ldi1 * g + f1 * ldg


# ------------------------------------------------------------------ law -> code
def _base_law(law: Any) -> Any:
    """The law a chamber follows: a Mullins law's base (primary loading), else the law."""
    from ogdenfit.laws.mullins import Mullins

    while isinstance(law, Mullins):
        law = law.base
    return law


def law_code(law: Any) -> tuple[int, Array, tuple[list[float], list[float]] | None] | None:
    """The compiled form of ``law``'s tension (scale 1), or None when it has none.

    Parameters
    ----------
    law : HyperelasticLaw
        Any law; a Mullins law stands for its base (a chamber follows primary loading).

    Returns
    -------
    (code, params, power) or None
        ``code`` one of :data:`LAW_POWER`, :data:`LAW_I1_POLY`, :data:`LAW_GENT`;
        ``params`` the column of ``P`` (shape ``(N_PARAMS,)``, Pa or dimensionless);
        ``power`` the power terms ``(coef, exps)`` of a ``LAW_POWER`` law (else None).
    """
    from ogdenfit.laws.arruda_boyce import SERIES, ArrudaBoyce
    from ogdenfit.laws.gent import Gent
    from ogdenfit.laws.yeoh import Yeoh

    base = _base_law(law)
    params = np.zeros(N_PARAMS)
    fn = getattr(base, "tension_power_terms", None)
    terms = fn() if fn is not None else None
    if terms is not None:
        coef = [float(c) for c in terms[0]]
        exps = [float(e) for e in terms[1]]
        return LAW_POWER, params, (coef, exps)
    kind = type(base)
    if kind is Gent:
        params[0] = 0.5 * base.mu * base.jm
        params[1] = base.jm
        return LAW_GENT, params, None
    if kind is Yeoh:
        params[1:4] = (base.c10, 2.0 * base.c20, 3.0 * base.c30)
        return LAW_I1_POLY, params, None
    if kind is ArrudaBoyce:
        beta = base.lam_m**-2.0
        params[0] = 3.0  # f' is the series in I1 = x + 3
        for j, c in enumerate(SERIES):
            params[1 + j] = base.mu * (j + 1) * c * beta**j
        return LAW_I1_POLY, params, None
    return None


def is_builtin_law(law: Any) -> bool:
    """An exact built-in class (not a subclass): its compiled form is tested against its
    ``tension`` in ``tests/simulation/test_compiled_laws.py`` and need not be checked again
    for every new parameter set (the check costs ~1 ms, about a whole simulation of a short
    chain, and a fit builds thousands of chains)."""
    from ogdenfit.laws import ArrudaBoyce, Gent, MooneyRivlin, NeoHookean, Ogden, Yeoh

    return type(_base_law(law)) in (ArrudaBoyce, Gent, MooneyRivlin, NeoHookean, Ogden, Yeoh)


def _check_grid(law: Any) -> Array:
    lam_max = math.inf
    fn = getattr(law, "max_stretch", None)
    if fn is not None:
        try:
            lam_max = float(fn("equibiaxial"))
        except TypeError:
            lam_max = float(fn())
    hi = min(20.0, 1.0 + 0.999 * (lam_max - 1.0)) if math.isfinite(lam_max) else 20.0
    return np.geomspace(0.6, hi, 17)


def _agrees(law: Any, code: int, params: Array, power: Any) -> bool:
    """The compiled form against the law's own ``tension`` (orders 0 and 1), relative
    :data:`CHECK_RTOL` of each order's largest value on the check grid."""
    lam = _check_grid(law)
    try:
        ref_t = np.asarray(law.tension(lam, 0), dtype=float)
        ref_dt = np.asarray(law.tension(lam, 1), dtype=float)
    except ValueError:  # outside the law's domain
        return False
    tab = _table([code], [params], [power], [1.0])
    if tab is None:
        return False
    t, dt = table_pressure_slope(tab, lam)
    scale_t = max(float(np.max(np.abs(ref_t))), 1e-300)
    scale_dt = max(float(np.max(np.abs(ref_dt))), 1e-300)
    return bool(
        np.all(np.abs(t - ref_t) <= CHECK_RTOL * scale_t)
        and np.all(np.abs(dt - ref_dt) <= CHECK_RTOL * scale_dt)
    )


def _table(
    codes: Sequence[int], params: Sequence[Array], powers: Sequence[Any], scales: Sequence[float]
) -> tuple[Array, Array, Array, Array] | None:
    n = len(codes)
    kmax = max((len(p[0]) for p in powers if p is not None), default=0)
    C = np.zeros((kmax, n))
    E = np.zeros((kmax, n))
    P = np.zeros((max([N_PARAMS] + [len(p) for p in params]), n))
    for i in range(n):
        if powers[i] is not None:
            c, e = powers[i]
            C[: len(c), i] = np.asarray(c) * scales[i]
            E[: len(e), i] = e
        P[: len(params[i]), i] = params[i]
        if codes[i] == LAW_GENT:
            P[0, i] *= scales[i]
        elif codes[i] == LAW_I1_POLY:
            P[1:, i] *= scales[i]
        elif codes[i] == LAW_USER:
            P[0, i] = scales[i]  # the registered law's parameters follow, unscaled
    if kmax == 0:
        C = np.zeros((2, n))
        E = np.zeros((2, n))
    C, E = pair_form(C, E)
    return np.asarray(codes, dtype=np.int64), C, E, P


def law_table(chambers: Sequence[Any]) -> tuple[Array, Array, Array, Array] | None:
    """``(code, C, E, P)`` of a chain's chambers for :func:`chamber_slope`, or None.

    Parameters
    ----------
    chambers : sequence of Chamber
        The chain's chambers (law and ``scale = (1 + c) d0 / r0`` each).

    Returns
    -------
    tuple or None
        ``code`` (N,) int64; ``C``, ``E`` (K, N) the power sums in pair form (zero columns
        for the chambers of other laws); ``P`` (N_PARAMS, N) the ``I1`` laws' parameters;
        all coefficients times the chamber's scale. None when a chamber's law has no
        compiled form, or its compiled form does not reproduce its ``tension`` (a warning).
    """
    codes: list[int] = []
    params: list[Array] = []
    powers: list[Any] = []
    seen: dict[Any, Any] = {}
    for ch in chambers:
        key = dict_key(ch.law)
        if key not in seen:
            form = law_code(ch.law)
            if form is not None and not is_builtin_law(ch.law) and not _agrees(ch.law, *form):
                logger.warning(
                    "%r: its compiled tension does not match its tension; using the numpy path",
                    ch.law,
                )
                form = None
            seen[key] = form
        form = seen[key]
        if form is None:
            return None
        codes.append(form[0])
        params.append(form[1])
        powers.append(form[2])
    return _table(codes, params, powers, [ch.scale for ch in chambers])


# ------------------------------------------------------------------ registered laws
def user_tension(law: Any) -> Any:
    """The compiled tension a registered law was given (``register_law(..., tension=)``),
    or None (a Mullins law of it: its base's)."""
    from ogdenfit.laws.user_law import UserLaw

    base = _base_law(law)
    if not isinstance(base, UserLaw):
        return None
    return getattr(base.definition, "tension", None)


def _user_agrees(law: Any, fn: Any) -> bool:
    """A registered law's compiled tension against its own ``tension`` (orders 0 and 1,
    relative :data:`CHECK_RTOL` of each order's largest value on the check grid)."""
    lam = _check_grid(law)
    theta = np.ascontiguousarray(_base_law(law).to_vector(), dtype=float)
    try:
        with np.errstate(all="ignore"):  # past an undeclared lock-up: NaN, left out below
            ref_t = np.asarray(law.tension(lam, 0), dtype=float)
            ref_dt = np.asarray(law.tension(lam, 1), dtype=float)
        got = np.array([fn(float(x), theta) for x in lam], dtype=float)
    except Exception:  # noqa: BLE001 - any failure of a user's function: the numpy path
        logger.warning("%r: its compiled tension failed; using the numpy path", law, exc_info=True)
        return False
    if got.shape != (lam.size, 2):
        return False
    # where the law's own tension is defined (a registered law declares no lock-up: past
    # one its energy is not real), at least the stretches 0.6 to 2
    live = np.isfinite(ref_t) & np.isfinite(ref_dt)
    if not np.all(live[lam <= 2.0]):
        return False
    ref_t, ref_dt, got = ref_t[live], ref_dt[live], got[live]
    scale_t = max(float(np.max(np.abs(ref_t))), 1e-300)
    scale_dt = max(float(np.max(np.abs(ref_dt))), 1e-300)
    return bool(
        np.all(np.abs(got[:, 0] - ref_t) <= CHECK_RTOL * scale_t)
        and np.all(np.abs(got[:, 1] - ref_dt) <= CHECK_RTOL * scale_dt)
    )


def user_table(chambers: Sequence[Any]) -> tuple[Array, Array, Array, Array, Any] | None:
    """``(code, C, E, P, tension)`` of a chain with registered laws that have a compiled
    tension, or None.

    The built-in laws' chambers as in :func:`law_table`; a registered law's chambers get
    :data:`LAW_USER` with ``P[0, i]`` the chamber's scale and ``P[1:, i]`` the law's
    parameters; ``tension`` is the (one) compiled function they share. None when the chain
    has no such chamber, a chamber has neither form, the chain has more than one distinct
    compiled tension, or one does not reproduce its law's ``tension`` (a warning).
    """
    codes: list[int] = []
    params: list[Array] = []
    powers: list[Any] = []
    fns: list[Any] = []
    seen: dict[Any, Any] = {}
    for ch in chambers:
        key = dict_key(ch.law)
        if key not in seen:
            fn = user_tension(ch.law)
            if fn is not None:
                if not _user_agrees(ch.law, fn):
                    logger.warning(
                        "%r: its compiled tension does not match its tension; using the numpy path",
                        ch.law,
                    )
                    seen[key] = None
                else:
                    vec = _base_law(ch.law).to_vector()
                    seen[key] = (LAW_USER, np.concatenate([[0.0], vec]), None, fn)
            else:
                form = law_code(ch.law)
                if form is not None and not is_builtin_law(ch.law) and not _agrees(ch.law, *form):
                    form = None
                seen[key] = None if form is None else (*form, None)
        form = seen[key]
        if form is None:
            return None
        codes.append(form[0])
        params.append(form[1])
        powers.append(form[2])
        if form[3] is not None and all(form[3] is not f for f in fns):
            fns.append(form[3])
    if len(fns) != 1:
        return None
    table = _table(codes, params, powers, [ch.scale for ch in chambers])
    assert table is not None
    return (*table, fns[0])


def user_pressures(tension: Any) -> tuple[Any, Any]:
    """``(slope, pressure)`` with the signatures of :func:`chamber_slope` and
    :func:`chamber_pressure`, evaluating :data:`LAW_USER` chambers by ``tension(lam,
    theta) -> (T, dT/dlam)`` (a numba-compiled function; Pa, Pa) and every other chamber as
    the built-in kernel does."""

    @jitable
    def slope(x, code, C, E, P, i):  # pragma: no cover - compiled
        if code[i] == LAW_USER:
            lam = math.exp(math.log(x) / 3.0)
            t, dt = tension(lam, P[1:, i])
            return P[0, i] * t, P[0, i] * lam * dt
        return chamber_slope(x, code, C, E, P, i)

    @jitable
    def pressure(x, code, C, E, P, i):  # pragma: no cover - compiled
        if code[i] == LAW_USER:
            lam = math.exp(math.log(x) / 3.0)
            t, _ = tension(lam, P[1:, i])
            return P[0, i] * t
        return chamber_pressure(x, code, C, E, P, i)

    return slope, pressure


@njit(cache=True)
def stretch_pressure_slope(lam, code, C, E, P, i):  # pragma: no cover - compiled
    """``p`` and ``dp/dlam`` (Pa) of chamber ``i`` of a law table at the stretches ``lam``
    (1-d), compiled: the kernel's own evaluation, for checks and tests."""
    p = np.empty(lam.size)
    dp = np.empty(lam.size)
    for r in range(lam.size):
        s, ds = chamber_slope(lam[r] ** 3, code, C, E, P, i)
        p[r] = s
        dp[r] = ds / lam[r]
    return p, dp


def table_pressure_slope(table: tuple[Array, Array, Array, Array], lam: Any) -> tuple[Array, Array]:
    """``p`` and ``dp/dlam`` (Pa) of a one-chamber table at stretches ``lam`` (any shape),
    by the same code the kernel compiles (run as Python here: for checks and tests)."""
    code, C, E, P = table
    lam = np.asarray(lam, dtype=float)
    p = np.empty(lam.shape)
    dp = np.empty(lam.shape)
    for idx, val in np.ndenumerate(lam):
        s, ds = chamber_slope(float(val) ** 3, code, C, E, P, 0)
        p[idx] = s
        dp[idx] = ds / val
    return p, dp


__all__ = [
    "LAW_GENT",
    "LAW_I1_POLY",
    "LAW_POWER",
    "LAW_USER",
    "N_PARAMS",
    "chamber_pressure",
    "chamber_slope",
    "is_builtin_law",
    "law_code",
    "law_table",
    "stretch_pressure_slope",
    "table_pressure_slope",
    "user_pressures",
    "user_table",
    "user_tension",
]
