"""The chain's ODE in chamber volumes: right-hand side and analytic tridiagonal Jacobian.

State: the chamber volumes ``V = (V_1 .. V_N)`` in m^3. With ``lam_i = (V_i / V0_i)**(1/3)``,
``p_i = F_i(V_i)`` the chamber pressure and ``G_i = 1 / R_i`` the tube conductances::

    q_i    = G_i (p_i - p_(i+1)),          i = 1 .. N-1   (tube flows, m^3/s)
    dV_i/dt = q_(i-1) - q_i,               q_0 = pump inflow, q_N = 0

The Jacobian is tridiagonal. With ``k_i = dF_i/dV_i = p_i'(lam_i) lam_i / (3 V_i)`` (Pa/m^3)::

    J[i, i]   = -k_i (G_(i-1) + G_i)        (G_0 = G_N = 0)
    J[i, i+1] =  G_i k_(i+1)
    J[i+1, i] =  G_i k_i

Its columns sum to zero (the pump does not depend on the state), so every method that is
exact for linear invariants keeps the total volume equal to the initial volume plus the
integrated inflow.

Why volumes and not log-stretches: the total volume is then a *linear* invariant that the
integrator conserves to round-off, and positivity is guarded separately (a stage value with
``V_i <= 0`` or beyond a Gent lock-up is rejected, see :mod:`ogdenfit.integrate.rodas4`).

This module is the documented low-level entry point for other solvers (benchmarks): build a
:class:`ChainODE` from a :class:`~ogdenfit.simulation.chain.Chain` and call :meth:`ChainODE.rhs`,
:meth:`ChainODE.jacobian_banded` (the ``(3, N)`` layout of ``scipy.linalg.solve_banded``, of
``solve_ivp(method="LSODA", lband=1, uband=1)`` and of ``odeint(ml=1, mu=1)``), or
:meth:`ChainODE.jacobian` (dense).
"""

from __future__ import annotations

import logging
import math
from collections import OrderedDict
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.chamber import Chamber
from ogdenfit.simulation.chain import Chain, dict_key

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: relative agreement a law's power terms must show with its own tension (see _power_terms)
_CHECK_RTOL = 1e-9
_CHECK_STRETCH = np.geomspace(0.6, 20.0, 17)


def _power_terms(law: Any) -> tuple[list[float], list[float]] | None:
    """The law's tension as power terms ``T = sum_k c_k lam**e_k``, or None.

    From the law itself (:meth:`~ogdenfit.laws.base.HyperelasticLaw.tension_power_terms`;
    Ogden, Mooney-Rivlin and neo-Hookean give them, tested against their ``tension`` for
    random parameters). Terms that disagree with the law's own ``tension`` or its slope
    (beyond round-off, on ``0.6 <= lam <= 20``) are not used, with a warning: this cheap check
    (one evaluation per distinct law) guards against a law from outside the package whose
    declared terms do not match its tension; the chamber then takes the generic path. The
    exact built-in classes are not checked again (their terms are tested; the check would
    cost every new parameter set of a fit ~0.3 ms).
    """
    fn = getattr(law, "tension_power_terms", None)
    terms = fn() if fn is not None else None
    if terms is None:
        return None
    coef, exps = [float(c) for c in terms[0]], [float(e) for e in terms[1]]
    if type(law) in _builtin_power_classes():  # is_builtin_law, without its imports
        return coef, exps
    from ogdenfit.simulation.law_kernels import is_builtin_law

    if not is_builtin_law(law) and not _matches_tension(law, coef, exps):
        logger.warning(
            "%r: its tension_power_terms() do not match its tension; using the tension", law
        )
        return None
    return coef, exps


def _matches_tension(law: Any, coef: list[float], exps: list[float]) -> bool:
    lam = _CHECK_STRETCH
    c = np.asarray(coef)[:, None]
    e = np.asarray(exps)[:, None]
    if c.shape != e.shape or c.size == 0:
        return False
    P = lam[None, :] ** e
    t = np.sum(c * P, axis=0)
    dt = np.sum(c * e * P, axis=0) / lam
    try:
        ref_t = np.asarray(law.tension(lam, 0), dtype=float)
        ref_dt = np.asarray(law.tension(lam, 1), dtype=float)
    except ValueError:  # outside the law's domain: not a power sum for every stretch
        return False
    scale_t = max(float(np.max(np.abs(ref_t))), 1e-300)
    scale_dt = max(float(np.max(np.abs(ref_dt))), 1e-300)
    return bool(
        np.all(np.abs(t - ref_t) <= _CHECK_RTOL * scale_t)
        and np.all(np.abs(dt - ref_dt) <= _CHECK_RTOL * scale_dt)
    )


#: whether power sums of these exponents and zero coefficients are in pair form as they
#: are (``pair_form`` returns them unchanged; it looks at nothing else), by their bytes
_AS_PAIRED: dict[tuple[Any, ...], bool] = {}
AS_PAIRED_KEPT = 256


def _paired(kernel: TensionKernel) -> tuple[Array, Array]:
    """:func:`~ogdenfit.simulation.power_sum_kernel.pair_form` of the kernel's power sums,
    without its ~15 us of array tests when sums of the same exponents and zero pattern were
    found in pair form already (a fit builds the same laws' chain again at every call)."""
    from ogdenfit.simulation.power_sum_kernel import paired_power_sums

    C, E = kernel._C1, kernel._E1
    key = (E.shape, E.tobytes(), (C == 0.0).tobytes())
    if _AS_PAIRED.get(key):
        return C, E
    out = paired_power_sums(kernel)
    if len(_AS_PAIRED) >= AS_PAIRED_KEPT:
        _AS_PAIRED.clear()
    _AS_PAIRED[key] = out[0] is C and out[1] is E
    return out


_POWER_CLASSES: tuple[type, ...] | None = None


#: chains of at most this many chambers build their TensionKernel from a kept template of
#: the same laws (a fit over ``c`` or the geometry builds one per call)
TEMPLATE_CHAMBERS = 16
#: templates kept (cleared when full)
TEMPLATES_KEPT = 256
_TEMPLATES: dict[tuple[Any, ...], tuple[Array, Array, Array]] = {}


def _builtin_power_classes() -> tuple[type, ...]:
    """The exact built-in classes whose tension is a power sum (their compiled table needs
    no check: :func:`~ogdenfit.simulation.law_kernels.is_builtin_law`)."""
    global _POWER_CLASSES
    if _POWER_CLASSES is None:
        from ogdenfit.laws import MooneyRivlin, NeoHookean, Ogden

        _POWER_CLASSES = (MooneyRivlin, NeoHookean, Ogden)
    return _POWER_CLASSES


_NO_LOCK: tuple[type, ...] | None = None


def _no_lock_classes() -> tuple[type, ...]:
    """The exact power-sum classes (Ogden, Mooney-Rivlin, neo-Hookean) that keep the base
    class's ``max_stretch`` (``inf`` for every mode that exists)."""
    global _NO_LOCK
    if _NO_LOCK is None:
        from ogdenfit.laws.base import HyperelasticLaw

        base = HyperelasticLaw.max_stretch
        _NO_LOCK = tuple(k for k in _builtin_power_classes() if k.max_stretch is base)
    return _NO_LOCK


def _lock_stretch(ch: Chamber) -> float:
    return lock_stretch(ch.law)


#: lock-up stretches of the laws seen lately (Gent's is a Newton iteration, ~50 us, and a
#: fit builds a new chain of the same law at every call)
_LOCKS: OrderedDict[Any, float] = OrderedDict()
LOCKS_KEPT = 1024


def lock_stretch(law: Any) -> float:
    """The law's equibiaxial lock-up stretch (``max_stretch``; inf without), kept per law
    for the built-in laws (:func:`ogdenfit.chamber._cacheable`: a registered law's name may
    be registered again with another energy)."""
    if type(law) in _no_lock_classes():  # the base class's max_stretch: no lock-up
        return math.inf
    from ogdenfit.chamber import _cacheable

    keep = _cacheable(law)
    if keep:
        try:
            hit = _LOCKS.get(law)
        except TypeError:  # unhashable
            keep, hit = False, None
        if hit is not None:
            return hit
    fn = getattr(law, "max_stretch", None)
    if fn is None:
        out = math.inf
    else:
        try:
            out = float(fn("equibiaxial"))
        except TypeError:
            out = float(fn())
    if keep:
        _LOCKS[law] = out
        if len(_LOCKS) > LOCKS_KEPT:
            _LOCKS.popitem(last=False)
    return out


class TensionKernel:
    """Pressures ``p_i(lam_i)`` and slopes ``dp_i/dlam_i`` of all chambers at once.

    Chambers whose law gives its tension as power terms (``tension_power_terms``: Ogden,
    Mooney-Rivlin, neo-Hookean) are evaluated together as ``sum_k C[k, i] lam_i**E[k, i]``
    (one array power for the whole chain; ``C`` includes the chamber's ``(1 + c) d0/r0``);
    any other law (Gent, Yeoh, a registered law, anything with a ``tension`` method) through
    its own ``tension``, one vectorised call per distinct law for all its chambers (the
    tension and its slope from one evaluation of the law's path terms). This is the numpy
    path; the compiled kernel evaluates :attr:`compiled_table` instead.

    Attributes
    ----------
    all_power : bool
        Every chamber is a power sum (the compiled kernel applies).
    power_idx : ndarray of int
        Chambers evaluated as power sums.
    _C1, _E1 : ndarray, shape (K, len(power_idx))
        Coefficients (Pa, times the chamber's scale) and exponents of each power chamber's
        terms, in the law's order, zero-padded to the longest.
    lam_max : ndarray, shape (N,)
        Largest admissible stretch of each chamber (``inf`` without lock-up).
    """

    def __init__(self, chambers: tuple[Chamber, ...]):
        n = len(chambers)
        self.n = n
        if 0 < n <= TEMPLATE_CHAMBERS and self._from_template(chambers):
            return
        power: list[int] = []
        sums: dict[int, tuple[list[float], list[float]]] = {}
        generic: dict[Any, list[int]] = {}  # the other chambers, grouped by law
        generic_law: dict[Any, Any] = {}
        law_terms: dict[Any, tuple[list[float], list[float]] | None] = {}
        locks: dict[Any, float] = {}  # one lock-up search per distinct law
        keys = []
        builtin = _builtin_power_classes()
        self._builtin_power = True  # every law an exact Ogden, Mooney-Rivlin, neo-Hookean
        for i, ch in enumerate(chambers):
            law_key = dict_key(ch.law)
            keys.append(law_key)
            if law_key not in law_terms:
                law_terms[law_key] = _power_terms(ch.law)
                locks[law_key] = _lock_stretch(ch)
                if type(ch.law) not in builtin:
                    self._builtin_power = False
            ps = law_terms[law_key]
            if ps is not None:
                power.append(i)
                sums[i] = ps
                continue
            generic.setdefault(law_key, []).append(i)
            generic_law[law_key] = ch.law
        self.power_idx = np.array(power, dtype=int)
        self.all_power = len(power) == n
        kmax = max((len(sums[i][0]) for i in power), default=0)
        C = np.zeros((kmax, len(power)))
        E = np.zeros((kmax, len(power)))
        keep = 0 < n <= TEMPLATE_CHAMBERS and self._builtin_power and self.all_power
        if keep:  # the terms, then times each chamber's scale: the same products
            for j in range(n):
                c, e = sums[j]
                C[: len(c), j] = c
                E[: len(e), j] = e
            Cu = C
            C = Cu * np.array([ch.scale for ch in chambers])
        else:
            for j, i in enumerate(power):
                c, e = sums[i]
                C[: len(c), j] = np.asarray(c) * chambers[i].scale
                E[: len(e), j] = e
        self._C = C[:, None, :] if len(power) else C  # broadcast over a leading sample axis
        self._E = E[:, None, :] if len(power) else E
        self._CE = self._C * self._E
        self._C1 = C
        self._E1 = E
        self._CE1 = C * E
        self.generic = [
            (np.array(idx, dtype=int), generic_law[k], np.array([chambers[i].scale for i in idx]))
            for k, idx in generic.items()
        ]
        self.lam_max = np.array([locks[k] for k in keys], dtype=float)
        self._chambers = tuple(chambers)
        self._table: Any = _UNSET
        self._user: Any = _UNSET
        key = self.__dict__.pop("_template_key", None)
        if keep and key is not None:
            if len(_TEMPLATES) >= TEMPLATES_KEPT:
                _TEMPLATES.clear()
            _TEMPLATES[key] = (Cu, E, self.lam_max.copy())

    def _from_template(self, chambers: tuple[Chamber, ...]) -> bool:
        """This kernel from an earlier one of the same laws in the same order (a chain of
        exact Ogden, Mooney-Rivlin or neo-Hookean laws): their terms, zero padded, times
        each chamber's own scale (the same products as the full construction); False when
        none is kept."""
        key = tuple(ch.law for ch in chambers)
        try:
            tpl = _TEMPLATES.get(key)
        except TypeError:  # a law that is not hashable
            return False
        if tpl is None:
            self._template_key = key  # kept under it once built
            return False
        Cu, E, lam_max = tpl
        E = E.copy()
        n = self.n
        C = Cu * np.array([ch.scale for ch in chambers])  # c_k * scale_i, 0 * scale = 0
        self.power_idx = np.arange(n)
        self.all_power = True
        self._builtin_power = True
        self._C = C[:, None, :]
        self._E = E[:, None, :]
        self._CE = self._C * self._E
        self._C1 = C
        self._E1 = E
        self._CE1 = C * E
        self.generic = []
        self.lam_max = lam_max.copy()
        self._chambers = tuple(chambers)
        self._table = _UNSET
        self._user = _UNSET
        return True

    @property
    def compiled_table(self) -> tuple[Array, Array, Array, Array] | None:
        """``(code, C, E, P)``: every chamber's law as the compiled kernel evaluates it
        (:func:`~ogdenfit.simulation.law_kernels.law_table`, built on first use), or None
        when a chamber's law has no compiled form (the numpy path then runs)."""
        if self._table is _UNSET:
            if self.all_power and self._builtin_power and self.n:
                # law_table's own arithmetic from this kernel's power sums: its C, E are the
                # laws' terms times each chamber's scale, zero padded, in pair form (the
                # same arrays, bit for bit; tests/simulation/test_chain_ode_table.py)
                from ogdenfit.simulation.law_kernels import LAW_POWER, N_PARAMS

                C, E = _paired(self)
                code = np.full(self.n, LAW_POWER, dtype=np.int64)
                self._table = (code, C, E, np.zeros((N_PARAMS, self.n)))
            else:
                from ogdenfit.simulation.law_kernels import law_table

                self._table = law_table(self._chambers)
        return self._table  # type: ignore[no-any-return]

    @property
    def user_table(self) -> tuple[Array, Array, Array, Array, Any] | None:
        """``(code, C, E, P, tension)`` of a chain with registered laws that bring a compiled
        tension (:func:`~ogdenfit.simulation.law_kernels.user_table`, built on first use),
        or None."""
        if self._user is _UNSET:
            from ogdenfit.simulation.law_kernels import user_table

            self._user = user_table(self._chambers)
        return self._user  # type: ignore[no-any-return]

    @property
    def compiled(self) -> bool:
        """Every chamber's law has a compiled form (the compiled kernel applies)."""
        return self.compiled_table is not None

    def pressure(self, lam: Array) -> Array:
        """Pressures (Pa) for stretches ``lam`` of shape ``(N,)`` or ``(M, N)``."""
        if self.all_power:
            if lam.ndim == 1:
                return np.einsum("kn,kn->n", self._C1, lam**self._E1)
            return np.sum(self._C * lam[None] ** self._E, axis=0)
        out = np.empty_like(lam)
        if self.power_idx.size:
            sub = lam[..., self.power_idx]
            C, E = (self._C1, self._E1) if lam.ndim == 1 else (self._C, self._E)
            out[..., self.power_idx] = np.sum(C * sub[None] ** E, axis=0)
        for idx, law, scale in self.generic:
            out[..., idx] = scale * law.tension(lam[..., idx], 0)
        return out

    def pressure_slope(self, lam: Array) -> tuple[Array, Array]:
        """Pressures (Pa) and ``dp/dlam`` (Pa) for stretches of shape ``(N,)`` or ``(M, N)``."""
        if self.all_power and lam.ndim == 1:
            P = lam**self._E1
            p = np.einsum("kn,kn->n", self._C1, P)
            dp = np.einsum("kn,kn->n", self._CE1, P) / lam
            return p, dp
        p = np.empty_like(lam)
        dp = np.empty_like(lam)
        if self.power_idx.size:
            sub = lam[..., self.power_idx]
            if lam.ndim == 1:
                C, E, CE = self._C1, self._E1, self._CE1
            else:
                C, E, CE = self._C, self._E, self._CE
            P = sub[None] ** E
            p[..., self.power_idx] = np.sum(C * P, axis=0)
            dp[..., self.power_idx] = np.sum(CE * P, axis=0) / sub
        for idx, law, scale in self.generic:
            t, dt = _tension_slope(law, lam[..., idx])
            p[..., idx] = scale * t
            dp[..., idx] = scale * dt
        return p, dp


_UNSET = object()


def _tension_slope(law: Any, lam: Array) -> tuple[Array, Array]:
    """``T`` and ``dT/dlam`` (Pa) of ``law`` at stretches ``lam`` (any shape) in one
    evaluation of the law's path terms (validated as ``law.tension`` validates them; a law
    that is not a :class:`~ogdenfit.laws.base.HyperelasticLaw` through its ``tension``)."""
    from ogdenfit.laws.base import HyperelasticLaw

    if not isinstance(law, HyperelasticLaw):
        return np.asarray(law.tension(lam, 0)), np.asarray(law.tension(lam, 1))
    terms, shape = law._prepare(lam, "equibiaxial")
    t, dt = law.batch_tension(terms, law._row(), (0, 1))
    return t[0].reshape(shape), dt[0].reshape(shape)


class ChainODE:
    """Right-hand side and analytic tridiagonal Jacobian of a chain, in chamber volumes.

    Parameters
    ----------
    chain : Chain

    Attributes
    ----------
    n : int
        Number of chambers N.
    volume0 : ndarray, shape (N,)
        Stress-free volumes, m^3.
    resistances : ndarray, shape (N-1,)
        Tube resistances (volume flow), Pa s/m^3.
    conductances : ndarray, shape (N-1,)
        ``1 / resistances``, m^3/(Pa s).
    lam_max : ndarray, shape (N,)
        Largest admissible stretch of each chamber (Gent lock-up; ``inf`` otherwise).

    Examples
    --------
    Use it with any solver (here ``solve_ivp`` with LSODA and the banded Jacobian)::

        ode = ChainODE(chain)
        sol = solve_ivp(lambda t, v: ode.rhs(t, v, 1e-8), (0, 1e5), v0, method="LSODA",
                        jac=lambda t, v: ode.jacobian_banded(v), lband=1, uband=1)
    """

    def __init__(self, chain: Chain):
        if not isinstance(chain, Chain):
            raise ValueError(f"chain must be a Chain; got {chain!r}")
        self.chain = chain
        self.n = chain.n
        self.volume0 = chain.volume0.copy()
        self._inv_v0 = 1.0 / self.volume0
        self.resistances = chain.resistances.copy()
        self.conductances = 1.0 / self.resistances
        g = self.conductances
        n = self.n
        if n <= 16:  # g_i + g_(i-1) in Python floats (numpy's (0 + g_i) + g_(i-1): the same)
            gl = g.tolist()
            self._gsum = np.array(
                [(gl[i] if i < n - 1 else 0.0) + (gl[i - 1] if i else 0.0) for i in range(n)]
            )
        else:
            gsum = np.zeros(n)
            gsum[:-1] += g
            gsum[1:] += g
            self._gsum = gsum
        self.kernel = TensionKernel(chain.chambers)
        self.lam_max = self.kernel.lam_max
        if n <= 16 and not any(map(math.isfinite, self.lam_max.tolist())):
            self.volume_max = np.full(n, np.inf)  # no lock-up anywhere
        else:
            self.volume_max = np.where(
                np.isfinite(self.lam_max), self.volume0 * self.lam_max**3, np.inf
            )
        #: the chambers' falling intervals as volumes, once per chain (the stability screen:
        #: :func:`~ogdenfit.simulation.stability_roots.falling_volumes`)
        self.falling: tuple[Array, Array, Array] | None = None
        #: ``(lam_A, lam_B, (V_A, V_B))`` of the chambers, once per chain (the analysis)
        self.thresholds: tuple[Any, ...] | None = None
        #: the largest p_A of the chambers (the default tolerance), once per chain
        self.peak_pressure: float | None = None
        #: the laws' extrema were searched by the simulator's compiled search (equal chains
        #: share the ChainODE and what it keeps of them: thresholds, falling volumes, p_A)
        self.extrema_searched = False

    # ------------------------------------------------------------------ state -> physics
    def stretch(self, volumes: ArrayLike) -> Array:
        """Stretches ``(V / V0)**(1/3)`` for volumes (m^3) of shape ``(N,)`` or ``(M, N)``."""
        return np.cbrt(np.asarray(volumes, dtype=float) * self._inv_v0)

    def pressures(self, volumes: ArrayLike) -> Array:
        """Chamber pressures (Pa)."""
        return self.kernel.pressure(self.stretch(volumes))

    def tube_flows(self, volumes: ArrayLike) -> Array:
        """Volume flow in each tube, ``q_i = (p_i - p_(i+1)) / R_i`` (m^3/s), shape (..., N-1)."""
        p = self.pressures(volumes)
        return (p[..., :-1] - p[..., 1:]) * self.conductances

    def stiffness(self, volumes: ArrayLike) -> Array:
        """``k_i = dF_i/dV_i`` (Pa/m^3): negative on the falling branch of p(lam)."""
        v = np.asarray(volumes, dtype=float)
        lam = self.stretch(v)
        _, dp = self.kernel.pressure_slope(lam)
        return dp * lam / (3.0 * v)

    # ------------------------------------------------------------------ the ODE
    def rhs(self, t: float, volumes: Array, inflow: float) -> Array:
        """``dV/dt`` (m^3/s) at volumes ``V`` (m^3, shape (N,)) with pump inflow ``inflow``.

        Parameters
        ----------
        t : float
            Time, s (unused: the chain is autonomous; kept for solver signatures).
        volumes : ndarray, shape (N,)
            Chamber volumes, m^3.
        inflow : float
            Pump inflow ``q_0`` into chamber 1 at ``t``, m^3/s.

        Notes
        -----
        No domain check (speed): a volume <= 0 gives NaN (power-sum laws) or raises
        ``ValueError`` (laws that validate their stretch).
        """
        lam = np.cbrt(volumes * self._inv_v0)
        p = self.kernel.pressure(lam)
        out = np.zeros(self.n)
        if self.n > 1:
            q = (p[:-1] - p[1:]) * self.conductances
            out[:-1] -= q
            out[1:] += q
        out[0] += inflow
        return out

    def rhs_jacobian(
        self, t: float, volumes: Array, inflow: float
    ) -> tuple[Array, Array, Array, Array, Array]:
        """``dV/dt``, the Jacobian's sub-, main and super-diagonal, and ``k = dF/dV``.

        One pressure evaluation serves both (the integrator's first stage).
        """
        lam = np.cbrt(volumes * self._inv_v0)
        p, dp = self.kernel.pressure_slope(lam)
        k = dp * lam / (3.0 * volumes)
        out = np.zeros(self.n)
        g = self.conductances
        if self.n > 1:
            q = (p[:-1] - p[1:]) * g
            out[:-1] -= q
            out[1:] += q
            lower = g * k[:-1]
            upper = g * k[1:]
        else:
            lower = upper = np.zeros(0)
        out[0] += inflow
        diag = -k * self._gsum
        return out, lower, diag, upper, k

    def jacobian_tridiagonal(self, volumes: Array) -> tuple[Array, Array, Array]:
        """``(lower, diag, upper)`` of ``J = d(dV/dt)/dV`` (1/s), shapes (N-1,), (N,), (N-1,)."""
        v = np.asarray(volumes, dtype=float)
        _, lo, di, up, _ = self.rhs_jacobian(0.0, v, 0.0)
        return lo, di, up

    def jacobian_banded(self, volumes: Array) -> Array:
        """Jacobian in banded storage ``ab[1 + i - j, j] = J[i, j]``, shape (3, N).

        The layout of ``scipy.linalg.solve_banded((1, 1), ab, b)``, of ``solve_ivp``'s LSODA
        with ``lband=1, uband=1`` and of ``odeint(..., ml=1, mu=1)``.
        """
        lo, di, up = self.jacobian_tridiagonal(volumes)
        ab = np.zeros((3, self.n))
        ab[0, 1:] = up
        ab[1] = di
        ab[2, :-1] = lo
        return ab

    def jacobian(self, volumes: Array) -> Array:
        """Dense Jacobian ``J[i, j] = d(dV_i/dt)/dV_j``, shape (N, N), 1/s."""
        lo, di, up = self.jacobian_tridiagonal(volumes)
        return np.diag(di) + np.diag(up, 1) + np.diag(lo, -1)

    def jacobian_sparse(self, volumes: Array) -> Any:
        """The Jacobian as a ``scipy.sparse`` CSC matrix (for BDF/Radau on long chains)."""
        from scipy.sparse import diags

        lo, di, up = self.jacobian_tridiagonal(volumes)
        if self.n == 1:
            return diags([di], [0], format="csc")
        return diags([lo, di, up], [-1, 0, 1], format="csc")


def stability_indicator(k: Array) -> Array:
    """Sign of the chain's stability at given ``k = dF/dV`` (shape (..., N)).

    The Jacobian is ``-L diag(k)`` with ``L`` the tubes' weighted graph Laplacian, so its
    non-zero eigenvalues are real and it has a growing mode exactly when ``diag(k)``
    restricted to volume exchanges (``sum dV_i = 0``) is not positive definite (the paper's
    eqs. 7-8 and their N-chamber extension; the tube resistances do not enter). That form
    is positive definite iff no ``k_i`` is negative, or exactly one is (``k_m``) and
    ``sum_i 1/k_i < 0``. Returned: ``1`` when all ``k_i >= 0``; ``1 - |k_m| sum_(i != m)
    1/k_i`` with one negative (positive iff stable, continuous through ``k_m = 0``);
    ``-1`` with two or more.
    """
    k = np.asarray(k, dtype=float)
    neg = k < 0
    nneg = np.count_nonzero(neg, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_pos = np.where(neg, 0.0, 1.0 / np.where(k == 0, np.inf, k))
        s1 = 1.0 - np.sum(np.where(neg, -k, 0.0), axis=-1) * np.sum(inv_pos, axis=-1)
    out = np.where(nneg == 0, 1.0, np.where(nneg == 1, s1, -1.0))
    return out


def growth_rate_bound(k: Array, gsum: Array) -> float:
    """Upper bound (1/s) on the largest growth rate of the chain's Jacobian at ``k``.

    Column Gershgorin discs of ``J``: column ``j`` has centre ``-k_j g_j`` and radius
    ``|k_j| g_j`` (``g_j`` the conductance sum at chamber ``j``), so every eigenvalue is at
    most ``max_j 2 |k_j| g_j`` over the chambers with ``k_j < 0`` (0 when there is none).
    """
    neg = k < 0
    if not neg.any():
        return 0.0
    return float(np.max(-2.0 * k[neg] * gsum[neg]))


def growth_rate(lower: Array, diag: Array, upper: Array) -> float:
    """Largest growth rate (1/s) of the chain's tridiagonal Jacobian, 0 when stable.

    The eigenvalues of ``J = -L diag(k)`` are real (those of the symmetric
    ``-L^(1/2) diag(k) L^(1/2)``); one is the zero of the conserved total volume, which is
    left out. Dense eigenvalues, O(N^3): for checks, not for the integrator.
    """
    n = diag.size
    if n < 2:
        return 0.0
    jac = np.diag(diag) + np.diag(upper, 1) + np.diag(lower, -1)
    ev = np.linalg.eigvals(jac).real
    ev = np.delete(ev, int(np.argmin(np.abs(ev))))
    return float(max(np.max(ev), 0.0))
