"""The unstable intervals of a run begin and end where the chain's own Jacobian changes sign.

Checked independently of the stability indicator the analysis uses: the non-zero eigenvalues
of ``J = -L diag(k)`` are computed on the range of the tube Laplacian ``L`` (which removes
the conserved total volume's zero mode exactly, however close to zero the marginal
eigenvalue is), at the dense output's volumes.
"""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW, paper_chain


def _largest_nonzero_eigenvalue(ode, volumes):
    """Largest eigenvalue (1/s) of ``J = -L diag(k)`` without its zero mode.

    ``J`` is similar to ``-L^(1/2) K L^(1/2)``; on the range of ``L`` (eigenvectors ``U``,
    eigenvalues ``w > 0``) that is the symmetric ``-W U^T K U W`` with ``W = diag(sqrt w)``.
    """
    g = np.asarray(ode.conductances, dtype=float)
    n = g.size + 1
    lap = np.zeros((n, n))
    for i, gi in enumerate(g):
        lap[i, i] += gi
        lap[i + 1, i + 1] += gi
        lap[i, i + 1] -= gi
        lap[i + 1, i] -= gi
    w, u = np.linalg.eigh(lap)
    u, w = u[:, 1:], w[1:]  # w[0] = 0: the uniform vector
    k = ode.stiffness(volumes)
    half = np.sqrt(w)
    m = -(half[:, None] * (u.T * k) @ u * half[None, :])
    return float(np.max(np.linalg.eigvalsh(m))), float(np.max(np.abs(k)) * np.max(w))


def _chains():
    stiff = of.Chamber(PAPER_LAW, r0=PAPER_CHAMBER.r0, d0=PAPER_CHAMBER.d0, c=0.3)
    tube = of.Tube(0.4, 1.5e-3)
    return {
        "paper N=2": paper_chain(2),
        "paper N=3": paper_chain(3),
        "c = (0, 0.3, 0)": of.Chain([PAPER_CHAMBER, stiff, PAPER_CHAMBER], tube, GLYCEROL),
    }


@pytest.mark.parametrize("name", list(_chains()))
@pytest.mark.parametrize("jit", [False, True])
def test_unstable_intervals_begin_and_end_where_the_jacobian_changes_sign(name, jit):
    """At each reported start the largest non-zero eigenvalue is zero to the root finder's
    tolerance; the chain is stable just before and unstable just after (ends: the reverse).

    Tolerance: the analysis locates the times to ``xtol = 1e-10 t_end`` (brentq), so the
    eigenvalue there is at most ``|d mu/dt| xtol`` off zero; ``|d mu/dt|`` is measured by a
    central difference over +-20 xtol, and 1e-12 of the Jacobian's scale covers round-off.
    "Just before/after" is 20 xtol away (0.03-0.09 s, at most 5e-5 of the shortest
    interval, 504 s).
    """
    if jit:
        pytest.importorskip("numba")
    chain = _chains()[name]
    proto = of.Protocol.inflate_hold_deflate(chain, rate=1e-9)
    tr = of.simulate(chain, proto, jit=jit)
    ode = tr._ode
    xtol = 1e-10 * max(tr.t_end, 1.0)
    intervals = tr.unstable_intervals
    assert len(intervals) >= 2
    for a, b in intervals:
        assert b - a > 1e4 * xtol
        for t_c, sign in ((a, 1.0), (b, -1.0)):
            if t_c in (0.0, tr.t_end):
                continue
            h = 20.0 * xtol
            v = tr.volumes_at(np.array([t_c - h, t_c, t_c + h]))
            (mu_b, scale), (mu_c, _), (mu_a, _) = (_largest_nonzero_eigenvalue(ode, x) for x in v)
            rate = abs(mu_a - mu_b) / (2 * h)
            assert abs(mu_c) <= rate * xtol + 1e-12 * scale, (name, t_c, mu_c, rate * xtol)
            assert sign * mu_b < 0 < sign * mu_a, (name, t_c, mu_b, mu_a)
