"""The chain's right-hand side and tridiagonal Jacobian in numba (benchmark-only).

The compiled solvers of the benchmark (numbalsoda's LSODA, SUNDIALS CVODE through
scikit-sundae) need the chain's ODE as compiled code. This module rebuilds it from the
chambers' own parameters, independently of the package's kernels, and checks it against
:class:`ogdenfit.simulation.chain_ode.ChainODE` (the simulator's documented low-level RHS)
before use.

State: chamber volumes ``V_i`` (m^3); ``lam_i = (V_i / V0_i)**(1/3)``;
``p_i = sum_k C[k, i] lam_i**E[k, i]`` (Pa) for laws that are power sums of the stretch
(Ogden, Mooney-Rivlin, neo-Hookean); tube flows ``q_i = G_i (p_i - p_(i+1))``;
``dV_i/dt = q_(i-1) - q_i`` with ``q_0`` the pump inflow and ``q_N = 0``.

No domain check on purpose: a volume <= 0 gives a negative stretch and NaN pressures, as in
the package's numpy RHS, so that a solver stepping outside the physical domain shows it.

Not part of the package: numba, numbalsoda and scikit-sundae are benchmark requirements
(``benchmarks/requirements.txt``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import cfunc, njit
from numba import types as nbt

from ogdenfit.laws import MooneyRivlin, NeoHookean, Ogden
from ogdenfit.simulation.chain import Chain

# numbalsoda's right-hand-side signature: f(t, u, du, data)
LSODA_SIG = nbt.void(
    nbt.double, nbt.CPointer(nbt.double), nbt.CPointer(nbt.double), nbt.CPointer(nbt.double)
)

#: header of the flat parameter vector handed to the cfunc: n, K, q0, slope, t0
HEADER = 5


def power_sum(chamber) -> tuple[list[float], list[float]]:
    """Coefficients and exponents of ``p(lam) = sum_k c_k lam**e_k`` (Pa) of one chamber.

    Written from the laws' textbook forms (Ogden 1972; Mooney-Rivlin and neo-Hookean are
    Ogden laws with alpha = 2, -2), times the chamber's ``(1 + c) d0 / r0``.
    """
    law = chamber.law
    base = law if isinstance(law, Ogden | MooneyRivlin | NeoHookean) else getattr(law, "law", law)
    if isinstance(base, Ogden):
        coef, exps = [], []
        for mu, a in zip(base.mu, base.alpha, strict=True):
            coef += [2.0 * mu, -2.0 * mu]
            exps += [a - 3.0, -2.0 * a - 3.0]
    elif isinstance(base, MooneyRivlin):
        coef = [4 * base.c10, -4 * base.c10, 4 * base.c01, -4 * base.c01]
        exps = [-1.0, -7.0, 1.0, -5.0]
    elif isinstance(base, NeoHookean):
        coef, exps = [2 * base.mu, -2 * base.mu], [-1.0, -7.0]
    else:
        raise ValueError(f"numba chain RHS supports Ogden, Mooney-Rivlin, neo-Hookean; got {law!r}")
    scale = (1.0 + chamber.c) * chamber.d0 / chamber.r0
    return [scale * c for c in coef], exps


@njit(cache=True)
def rhs_into(y, q, C, E, inv_v0, G, out):  # pragma: no cover - compiled
    """``out[:] = dV/dt`` at volumes ``y`` with pump inflow ``q`` (no allocation)."""
    n = y.size
    p_prev = 0.0
    for i in range(n):
        lam = np.cbrt(y[i] * inv_v0[i])
        s = 0.0
        for k in range(C.shape[0]):
            s += C[k, i] * lam ** E[k, i]
        if i == 0:
            out[0] = q
        else:
            qi = (p_prev - s) * G[i - 1]
            out[i - 1] -= qi
            out[i] = qi
        p_prev = s


@njit(cache=True)
def jac_tridiag(y, C, E, inv_v0, G, lo, di, up):  # pragma: no cover - compiled
    """Sub-, main and super-diagonal of ``J = d(dV/dt)/dV`` (1/s)."""
    n = y.size
    k_prev = 0.0
    for i in range(n):
        lam = np.cbrt(y[i] * inv_v0[i])
        ds = 0.0
        for k in range(C.shape[0]):
            ds += C[k, i] * E[k, i] * lam ** E[k, i]
        ki = ds / (3.0 * y[i])  # dF/dV = dp/dlam * lam / (3 V)
        di[i] = 0.0
        if i > 0:
            di[i] -= ki * G[i - 1]
            lo[i - 1] = G[i - 1] * k_prev
            up[i - 1] = G[i - 1] * ki
            di[i - 1] -= k_prev * G[i - 1]
        k_prev = ki


@njit(cache=True)
def jac_dense_into(y, C, E, inv_v0, G, lo, di, up, JJ):  # pragma: no cover - compiled
    """Fill the (N, N) array ``JJ`` with the tridiagonal Jacobian (only the bands)."""
    jac_tridiag(y, C, E, inv_v0, G, lo, di, up)
    n = y.size
    for i in range(n):
        JJ[i, i] = di[i]
    for i in range(n - 1):
        JJ[i + 1, i] = lo[i]
        JJ[i, i + 1] = up[i]


@cfunc(LSODA_SIG, cache=True)
def lsoda_rhs(t, u, du, p):  # pragma: no cover - compiled
    """numbalsoda RHS; ``p = [n, K, q0, slope, t0, inv_v0 (n), G (n-1), C (K n), E (K n)]``."""
    n = int(p[0])
    kk = int(p[1])
    q = p[2] + p[3] * (t - p[4])
    o_iv = HEADER
    o_g = o_iv + n
    o_c = o_g + n - 1
    o_e = o_c + kk * n
    p_prev = 0.0
    for i in range(n):
        lam = np.cbrt(u[i] * p[o_iv + i])
        s = 0.0
        for k in range(kk):
            s += p[o_c + k * n + i] * lam ** p[o_e + k * n + i]
        if i == 0:
            du[0] = q
        else:
            qi = (p_prev - s) * p[o_g + i - 1]
            du[i - 1] -= qi
            du[i] = qi
        p_prev = s


class NumbaChain:
    """Compiled RHS / Jacobian of one chain, checked against the package's ``ChainODE``.

    Parameters
    ----------
    chain : Chain
        Chambers must have power-sum laws (Ogden, Mooney-Rivlin, neo-Hookean).
    """

    def __init__(self, chain: Chain):
        n = chain.n
        sums = [power_sum(ch) for ch in chain.chambers]
        kmax = max(len(c) for c, _ in sums)
        C = np.zeros((kmax, n))
        E = np.zeros((kmax, n))
        for i, (c, e) in enumerate(sums):
            C[: len(c), i] = c
            E[: len(e), i] = e
        self.n = n
        self.C = C
        self.E = E
        self.inv_v0 = 1.0 / chain.volume0
        self.G = 1.0 / chain.resistances if n > 1 else np.zeros(0)
        self._lo = np.empty(max(n - 1, 0))
        self._di = np.empty(n)
        self._up = np.empty(max(n - 1, 0))
        self.lsoda_address = lsoda_rhs.address
        self._check(chain)

    def data(self, q0: float, slope: float, t0: float) -> np.ndarray:
        """Flat parameter vector for :func:`lsoda_rhs` on one protocol piece."""
        head = np.array([self.n, self.C.shape[0], q0, slope, t0], dtype=float)
        return np.concatenate([head, self.inv_v0, self.G, self.C.ravel(), self.E.ravel()])

    def rhs(self, y: np.ndarray, q: float) -> np.ndarray:
        out = np.empty(self.n)
        rhs_into(
            np.ascontiguousarray(y, dtype=float), float(q), self.C, self.E, self.inv_v0, self.G, out
        )
        return out

    def jac_dense(self, y: np.ndarray) -> np.ndarray:
        JJ = np.zeros((self.n, self.n))
        jac_dense_into(
            np.ascontiguousarray(y, dtype=float),
            self.C,
            self.E,
            self.inv_v0,
            self.G,
            self._lo,
            self._di,
            self._up,
            JJ,
        )
        return JJ

    def _check(self, chain: Chain) -> None:
        """The compiled RHS and Jacobian must match the package's to round-off."""
        from ogdenfit.simulation.chain_ode import ChainODE

        ode = ChainODE(chain)
        rng = np.random.default_rng(0)
        for _ in range(5):
            lam = rng.uniform(1.0, 9.0, self.n)
            v = chain.volume0 * lam**3
            q = float(rng.uniform(-1e-8, 1e-8))
            ref = ode.rhs(0.0, v, q)
            got = self.rhs(v, q)
            scale = max(float(np.max(np.abs(ref))), abs(q), 1e-300)
            if not np.allclose(got, ref, rtol=0, atol=1e-9 * scale):
                raise AssertionError(f"numba RHS disagrees with ChainODE.rhs: {got} vs {ref}")
            jref = ode.jacobian(v)
            jgot = self.jac_dense(v)
            js = max(float(np.max(np.abs(jref))), 1e-300)
            if not np.allclose(jgot, jref, rtol=0, atol=1e-9 * js):
                raise AssertionError("numba Jacobian disagrees with ChainODE.jacobian")
        # the cfunc, through its data vector
        import ctypes

        lam = rng.uniform(1.0, 9.0, self.n)
        v = np.ascontiguousarray(chain.volume0 * lam**3)
        d = self.data(3e-9, 1e-14, 5.0)
        du = np.zeros(self.n)
        fn = ctypes.CFUNCTYPE(
            None, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p
        )(self.lsoda_address)
        fn(7.0, v.ctypes.data, du.ctypes.data, d.ctypes.data)
        ref = ode.rhs(7.0, v, 3e-9 + 1e-14 * 2.0)
        scale = max(float(np.max(np.abs(ref))), 3e-9)
        if not math.isclose(0.0, float(np.max(np.abs(du - ref))), abs_tol=1e-9 * scale):
            raise AssertionError(f"numbalsoda cfunc disagrees with ChainODE.rhs: {du} vs {ref}")
