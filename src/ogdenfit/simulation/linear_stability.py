"""Linear stability of any state of a closed chain: the closed form for general N, and the
eigenvalues of the volume Jacobian.

Public as :func:`ogdenfit.stability` (``of.stability(chain, stretches)`` or ``volumes=``),
returning a :class:`Stability`.

With the pump stopped (``q_0 = 0``) the chain's volume ODE near a state has the Jacobian
(:mod:`ogdenfit.simulation.chain_ode`)::

    J = -L K,      L = D^T G D,      K = diag(k),      k_i = dF_i/dV_i  (Pa/m^3)

``D`` the (N-1) x N difference matrix (``(D x)_i = x_i - x_(i+1)``), ``G = diag(1/R_i)`` the
tube conductances. Mind the variable: ``k_i`` is the slope of the pressure against the
chamber's *volume*, ``dp_i/dlam_i / (4 pi r0_i**3 lam_i**2)``, as in the paper's eqs. 7-8;
it has the sign of ``dp/dlam`` (negative on the falling branch ``lam_A < lam < lam_B``).

Eigenvalues. The non-zero eigenvalues of ``J = -D^T (G D K)`` are those of
``-(G D K) D^T = -G M`` with ``M = D K D^T`` (``AB`` and ``BA`` share them), and ``G M`` is
similar to the symmetric tridiagonal ``G^(1/2) M G^(1/2)``. So the N - 1 modes that exchange
volume are real, computed here from an (N-1) x (N-1) symmetric tridiagonal matrix, and the
zero mode of the conserved total volume is left out exactly (not by discarding the eigenvalue
nearest zero).

Closed form. By Sylvester's law of inertia ``G^(1/2) M G^(1/2)`` has the inertia of
``M = D K D^T``, the form ``x^T K x`` on volume exchanges (``sum x_i = 0``, ``x = D^T y``),
whatever the (positive) tube conductances: **the tube resistances do not decide stability,
only how fast a mode grows or decays**. The chain is (strictly, linearly) stable iff ``K`` is
positive definite on ``sum x_i = 0``. The bordered-Hessian test (Debreu 1952; the bordered
matrix of ``K`` and the constraint on the first r variables has determinant
``-e_(r-1)(k_1..k_r)``) gives the paper's form for general N::

    e_(r-1)(k_1, ..., k_r) > 0     for r = 2, ..., N

with ``e_j`` the elementary symmetric polynomials: ``r = 2`` is the paper's eq. 7
(``k_1 + k_2 > 0``), ``r = 3`` its eq. 8 (``k_1 k_2 + k_1 k_3 + k_2 k_3 > 0``), and the last
one, ``e_(N-1)(k) = (prod k) (sum 1/k)``, is the determinant of the exchange form. The same
verdict, counted: stable iff at most one ``k_i`` is negative, and then ``sum_i 1/k_i < 0``
(none may then be zero); with none negative, at most one may be zero. Why: two negative
``k_i, k_j`` give ``x = e_i - e_j`` with ``x^T K x = k_i + k_j < 0``; with one, ``k_m < 0``,
the least of ``x^T K x`` over ``x_m = -1``, ``sum_(i != m) x_i = 1`` is
``k_m + 1 / sum_(i != m) 1/k_i`` (at ``x_i`` proportional to ``1/k_i``), positive iff
``sum_i 1/k_i < 0``. That counted form is the sign of the simulator's own indicator
(:func:`ogdenfit.simulation.chain_ode.stability_indicator`), which :attr:`Stability.stable`
reuses; the nested conditions are reported beside it. Both forms are checked against the
eigenvalues of the simulator's Jacobian in ``tests/simulation/test_linear_stability.py``
(Ogden, Mooney-Rivlin and Gent chambers, N = 2 to 6, equal and random tubes).

The nested polynomials are computed by the recursion ``e_(r-1)(k_1..k_r) = k_r
e_(r-2)(k_1..k_(r-1)) + e_(r-1)(k_1..k_(r-1))`` on the pair ``(prod, e_(r-1))``, rescaled by a
positive factor at every step so that long chains neither overflow nor underflow (a common
positive factor leaves every sign unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit.simulation.chain import Chain
from ogdenfit.simulation.chain_ode import stability_indicator

Array = NDArray[np.float64]

__all__ = [
    "Stability",
    "closed_form_stable",
    "exchange_eigenvalues",
    "leading_conditions",
    "stability",
    "stability_arrays",
    "stable_from_stiffness",
    "stiffness",
]


@dataclass(frozen=True)
class Stability:
    """Linear stability of one state of the closed chain (pump stopped).

    Attributes
    ----------
    stable : bool
        The closed-form verdict (strict linear stability): no chamber with ``k_i < 0``, or
        exactly one and ``sum_i 1/k_i < 0`` (:func:`stable_from_stiffness`, the sign of the
        simulator's stability indicator). Equals :attr:`stable_by_conditions` and
        :attr:`stable_by_eigenvalues` off the measure-zero boundary (tested).
    stiffness : ndarray, shape (N,)
        ``k_i = dF_i/dV_i`` of each chamber, Pa/m^3 (negative on the falling branch).
    conditions : ndarray of bool, shape (N-1,)
        ``e_(r-1)(k_1, ..., k_r) > 0`` for ``r = 2 .. N`` (entry 0 is the paper's eq. 7,
        entry 1 its eq. 8).
    eigenvalues : ndarray, shape (N-1,)
        The volume Jacobian's eigenvalues without the zero mode of the conserved total
        volume, ascending, 1/s (negative: the mode decays).
    """

    stable: bool
    stiffness: Array
    conditions: NDArray[np.bool_]
    eigenvalues: Array

    @property
    def n_falling(self) -> int:
        """Number of chambers with ``dF/dV < 0`` (on the falling branch of p(lam))."""
        return int(np.count_nonzero(self.stiffness < 0))

    @property
    def growth_rate(self) -> float:
        """Largest growth rate of a volume-exchange mode, 1/s (0 when none grows)."""
        if self.eigenvalues.size == 0:
            return 0.0
        return float(max(self.eigenvalues[-1], 0.0))

    @property
    def stable_by_conditions(self) -> bool:
        """Every leading condition ``e_(r-1)(k_1..k_r) > 0`` holds (the paper's eqs. 7-8 form)."""
        return bool(np.all(self.conditions))

    @property
    def stable_by_eigenvalues(self) -> bool:
        """Every exchange mode decays (largest eigenvalue < 0), from the eigenvalues alone."""
        return bool(self.eigenvalues.size == 0 or self.eigenvalues[-1] < 0.0)

    def __repr__(self) -> str:
        verdict = "stable" if self.stable else "unstable"
        return (
            f"Stability({verdict}, n_falling={self.n_falling}, "
            f"growth_rate={self.growth_rate:.6g} 1/s)"
        )


# ---------------------------------------------------------------------------- closed form
def leading_conditions(k: ArrayLike) -> NDArray[np.bool_]:
    """The leading conditions ``e_(r-1)(k_1, ..., k_r) > 0`` for ``r = 2 .. N``.

    Parameters
    ----------
    k : array_like, shape (..., N)
        ``dF_i/dV_i`` of each chamber, Pa/m^3 (any common positive unit: only signs matter).

    Returns
    -------
    ndarray of bool, shape (..., N-1)
    """
    k = np.asarray(k, dtype=float)
    if k.ndim == 0 or k.shape[-1] < 1:
        raise ValueError(f"k must have a last dimension N >= 1; got shape {k.shape}")
    if not np.all(np.isfinite(k)):
        raise ValueError("k must be finite (Pa/m^3)")
    n = k.shape[-1]
    out = np.zeros(k.shape[:-1] + (max(n - 1, 0),), dtype=bool)
    prod = k[..., 0].copy()  # e_r(k_1..k_r), rescaled
    esym = np.ones_like(prod)  # e_(r-1)(k_1..k_r), rescaled by the same factor
    for r in range(1, n):
        kr = k[..., r]
        esym = esym * kr + prod
        prod = prod * kr
        out[..., r - 1] = esym > 0.0
        scale = np.maximum(np.abs(esym), np.abs(prod))
        scale = np.where(scale > 0, scale, 1.0)
        esym = esym / scale
        prod = prod / scale
    return out


def closed_form_stable(k: ArrayLike) -> NDArray[np.bool_]:
    """The closed-form verdict: all :func:`leading_conditions` hold.

    Parameters
    ----------
    k : array_like, shape (..., N)
        ``dF_i/dV_i`` of each chamber, Pa/m^3.

    Returns
    -------
    ndarray of bool, shape (...)
        True where the closed chain is (strictly, linearly) stable. A single chamber
        (``N = 1``) is always stable: its volume is fixed.
    """
    return np.all(leading_conditions(k), axis=-1)


# ---------------------------------------------------------------------------- eigenvalues
def exchange_eigenvalues(k: ArrayLike, conductances: ArrayLike) -> Array:
    """Eigenvalues (1/s, ascending) of the volume Jacobian without its zero mode.

    Parameters
    ----------
    k : array_like, shape (..., N)
        ``dF_i/dV_i`` of each chamber, Pa/m^3.
    conductances : array_like, shape (N-1,)
        ``1 / R_i`` of the tubes, m^3/(Pa s).

    Returns
    -------
    ndarray, shape (..., N-1)
        The eigenvalues of ``-G^(1/2) D K D^T G^(1/2)`` (the module docstring), which are
        the eigenvalues of ``J = -D^T G D K`` other than the zero of the conserved volume.
    """
    kk = np.asarray(k, dtype=float)
    g = np.asarray(conductances, dtype=float).ravel()
    if kk.ndim == 0 or g.size != kk.shape[-1] - 1:
        raise ValueError(
            f"conductances must have N - 1 = {kk.shape[-1] - 1 if kk.ndim else 0} entries; "
            f"got {g.size}"
        )
    if g.size == 0:
        return np.zeros(kk.shape[:-1] + (0,))
    if np.any(~np.isfinite(g) | (g <= 0)):
        raise ValueError("conductances must be finite and > 0 (m^3/(Pa s))")
    if not np.all(np.isfinite(kk)):
        raise ValueError("k must be finite (Pa/m^3)")
    m = g.size
    a = np.zeros(kk.shape[:-1] + (m, m))
    idx = np.arange(m)
    a[..., idx, idx] = g * (kk[..., :-1] + kk[..., 1:])
    if m > 1:
        off = -np.sqrt(g[:-1] * g[1:]) * kk[..., 1:-1]
        a[..., idx[:-1], idx[1:]] = off
        a[..., idx[1:], idx[:-1]] = off
    ev = np.linalg.eigvalsh(a)  # ascending
    return -ev[..., ::-1]


# ---------------------------------------------------------------------------- a state
def stiffness(chain: Chain, stretches: ArrayLike) -> Array:
    """``k_i = dF_i/dV_i`` (Pa/m^3) of every chamber at ``stretches`` (shape (..., N))."""
    lam = np.asarray(stretches, dtype=float)
    if lam.shape[-1:] != (chain.n,):
        raise ValueError(f"stretches must have last dimension N = {chain.n}; got shape {lam.shape}")
    if np.any(~np.isfinite(lam) | (lam <= 0)):
        raise ValueError("stretches must be finite and > 0")
    out = np.empty_like(lam)
    for group in chain.identical_groups:
        idx = list(group)
        out[..., idx] = chain.chambers[idx[0]].dpressure_dvolume(lam[..., idx])
    return out


def stable_from_stiffness(k: ArrayLike) -> NDArray[np.bool_]:
    """The counted closed form: stable iff no ``k_i < 0``, or one and ``sum 1/k_i < 0``.

    The sign of :func:`ogdenfit.simulation.chain_ode.stability_indicator` (the indicator
    the simulator labels snaps with), > 0. ``k`` of shape (..., N), Pa/m^3; returns shape
    (...). Agrees with :func:`closed_form_stable` off the measure-zero boundary.
    """
    return np.asarray(stability_indicator(np.asarray(k, dtype=float)) > 0.0)


def stability_arrays(chain: Chain, stretches: ArrayLike) -> tuple[Array, Array, Array]:
    """Stiffnesses (Pa/m^3), leading conditions and exchange eigenvalues (1/s) of many states.

    Parameters
    ----------
    chain : Chain
    stretches : array_like, shape (M, N)

    Returns
    -------
    k : ndarray, shape (M, N)
    conditions : ndarray of bool, shape (M, N-1)
    eigenvalues : ndarray, shape (M, N-1), ascending
    """
    lam = np.asarray(stretches, dtype=float)
    k = stiffness(chain, lam)
    cond = leading_conditions(k)
    if chain.n > 1:
        ev = exchange_eigenvalues(k, 1.0 / chain.resistances)
    else:
        ev = np.zeros(lam.shape[:-1] + (0,))
    return k, cond, ev


def stability(
    chain: Chain, stretches: ArrayLike | None = None, *, volumes: ArrayLike | None = None
) -> Stability:
    """Linear stability of the closed chain (pump stopped) at one state.

    The state need not be an equilibrium: the verdict and the eigenvalues are those of the
    volume Jacobian there (at an equilibrium they decide whether it is stable; along a
    trajectory, whether the chain has a growing mode, as ``Trajectory.unstable_intervals``).

    Parameters
    ----------
    chain : Chain
    stretches : array_like, shape (N,), optional
        Stretch of each chamber (chamber 1 first).
    volumes : array_like, shape (N,), optional
        Or the chamber volumes, m^3 (give exactly one of the two).

    Returns
    -------
    Stability

    Examples
    --------
    >>> import ogdenfit as of
    >>> law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    >>> ch = of.Chamber(law, r0=0.01, d0=3e-4)
    >>> chain = of.Chain([ch, ch], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260))
    >>> of.stability(chain, [1.2, 1.2]).stable          # both on the small branch
    True
    >>> of.stability(chain, [2.0, 2.0]).stable          # both on the falling branch
    False
    """
    if (stretches is None) == (volumes is None):
        raise ValueError("give exactly one of stretches and volumes")
    if stretches is None:
        lam = chain.stretch(volumes)
    else:
        lam = np.asarray(stretches, dtype=float)
    if lam.shape != (chain.n,):
        name = "stretches" if stretches is not None else "volumes"
        raise ValueError(f"{name} must have shape (N,) = ({chain.n},); got {lam.shape}")
    k, cond, ev = stability_arrays(chain, lam)
    for a in (k, cond, ev):
        a.setflags(write=False)
    return Stability(
        stable=bool(stable_from_stiffness(k)), stiffness=k, conditions=cond, eigenvalues=ev
    )
