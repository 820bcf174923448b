"""Benchmark cases: the paper's chamber, tubes and the slow inflate / hold / deflate protocol.

Chamber: the paper's Ogden fit (mu = 0.63, 0.0012, -0.01 MPa; alpha = 1.3, 5, -2), r0 = 1 cm,
d0 = 0.3 mm (``ogdenfit`` DESIGN.md). Fluid: the paper's water-diluted glycerol
(eta = 1.2 Pa s, rho = 1260 kg/m^3).

Tube regimes (volume-flow resistance ``R = 8 eta l / (pi a^4)``):

* ``mild``: the paper's tubes, l = 0.4 m, a = 1.5 mm (R = 2.4e11 Pa s/m^3; equalisation time
  ``R / (2 dF/dV)`` about 10 s against a protocol of 1e6 s);
* ``stiff``: the same length with a = 15 mm (R / 1e4; equalisation in about 1 ms, a stiffness
  ratio near 1e9, and a pressure lag of ~0.1 Pa against p_A = 16.5 kPa).

Protocol family: the package's ``Protocol.inflate_hold_deflate`` at its default rate
(1e-9 m^3/s: a lag of 1.5 % of p_A per paper tube): slow inflation until every chamber has
snapped, a hold of 2e4 s, slow deflation to a mean stretch of 1.25. The lag accumulated along
the chain, ``q R N / 2``, is 15 % of p_A at N = 20 (the fill-from-the-pump sequence still
holds there; from N ~ 50 it no longer does, see the scaling study).
Case ``N2-design`` is DESIGN.md's faster example instead,
``steps([(1e-8, 6e5), (0, 2e4), (-1e-8, 5.99e5)])`` (deflation stopped 1e3 s early, at a mean
stretch of 1.4, so that no solver reaches the deflation floor). Case ``N2-short`` is a
smoke-test size of it for the harnesses' ``--tiny`` runs, ``steps([(1e-8, 2e4), (0, 2e3),
(-1e-8, 1e4)])`` (chamber 1 snaps once; seconds for every solver).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import ogdenfit as of
from ogdenfit import Chain, Protocol
from ogdenfit.simulation.protocol import Piece

PAPER_LAW = dict(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
R0 = 0.01
D0 = 3e-4
TUBE_LENGTH = 0.4
TUBE_RADIUS = {"mild": 1.5e-3, "stiff": 1.5e-2, "design": 1.5e-3, "short": 1.5e-3}
#: the fixed protocols of the ``design`` and ``short`` regimes: (rate m^3/s, duration s)
FIXED_STEPS = {
    "design": [(1e-8, 6e5), (0.0, 2e4), (-1e-8, 5.99e5)],
    "short": [(1e-8, 2e4), (0.0, 2e3), (-1e-8, 1e4)],
}
RATE = 1e-9


def paper_chamber(c: float = 0.0) -> of.Chamber:
    return of.Chamber(of.Ogden(**PAPER_LAW), r0=R0, d0=D0, c=c)


def paper_fluid() -> of.Fluid:
    return of.Fluid(viscosity=1.2, density=1260.0)


def chain_for(n: int, regime: str, radius: float | None = None) -> Chain:
    a = TUBE_RADIUS[regime] if radius is None else radius
    return Chain.uniform(paper_chamber(), n, of.Tube(TUBE_LENGTH, a), paper_fluid())


def rate_for(n: int) -> float:
    """Pump rate of the protocol family, m^3/s (the same for every N)."""
    return RATE


def paper_protocol(chain: Chain, regime: str = "mild") -> Protocol:
    if regime in FIXED_STEPS:
        return Protocol.steps(FIXED_STEPS[regime])
    return Protocol.inflate_hold_deflate(chain, rate=rate_for(chain.n))


@dataclass(frozen=True)
class Case:
    """One work-precision case with its evaluation grid."""

    name: str
    n: int
    regime: str
    chain: Chain
    protocol: Protocol
    pieces: tuple[Piece, ...]
    v0: np.ndarray
    grid: np.ndarray  # evaluation times, s (uniform + piece ends)
    lam_a: np.ndarray
    lam_b: np.ndarray

    @property
    def t_end(self) -> float:
        return self.pieces[-1].t1

    def piece_points(self) -> list[np.ndarray]:
        """Grid points of each piece: ``(t0, t1]`` (the first piece also holds t = 0)."""
        out = []
        for k, p in enumerate(self.pieces):
            lo = self.grid > p.t0 if k else self.grid >= p.t0
            sel = lo & (self.grid <= p.t1)
            out.append(self.grid[sel])
        return out

    def pumped(self, t: np.ndarray) -> np.ndarray:
        """Volume pumped in since t = 0 (m^3), exact."""
        out = np.zeros_like(t)
        before = 0.0
        for p in self.pieces:
            sel = (t >= p.t0) & (t <= p.t1)
            out[sel] = before + p.volume_in(t[sel])
            before += float(p.volume_in(p.t1))
        return out


def make_case(name: str, n_grid: int = 5001, radius: float | None = None) -> Case:
    """Case ``"N{n}-{regime}"``, regime "mild", "stiff", "design" or "short" (module doc)."""
    head, regime = name.split("-", 1)
    n = int(head[1:])
    chain = chain_for(n, regime, radius)
    proto = paper_protocol(chain, regime)
    v0 = chain.volume0.copy()
    pieces = proto.resolve(chain.fluid, float(v0.sum()))
    ends = np.array([p.t1 for p in pieces])
    grid = np.unique(np.concatenate([np.linspace(0.0, pieces[-1].t1, n_grid), ends]))
    lps = chain.limit_points
    lam_a = np.array([lp.lam_a for lp in lps])
    lam_b = np.array([lp.lam_b for lp in lps])
    return Case(name, n, regime, chain, proto, pieces, v0, grid, lam_a, lam_b)


def labels(lam: np.ndarray, lam_a: np.ndarray, lam_b: np.ndarray) -> np.ndarray:
    """Binary labels (M, N) on samples, by the simulator's documented rule.

    A chamber's bit is the direction of the last threshold (lam_A or lam_B) it crossed:
    rising makes it 1, falling makes it 0; it starts at 0 below lam_A.
    """
    region = (lam > lam_a).astype(int) + (lam > lam_b).astype(int)  # 0, 1 (window), 2
    m, n = lam.shape
    out = np.zeros((m, n), dtype=int)
    for j in range(n):
        r = region[:, j]
        d = np.diff(r)
        lab = np.empty(m, dtype=int)
        lab[0] = 1 if r[0] == 2 else 0
        idx = np.nonzero(d)[0] + 1
        if idx.size == 0:
            lab[:] = lab[0]
        else:
            vals = (d[idx - 1] > 0).astype(int)
            pos = np.searchsorted(idx, np.arange(m), side="right") - 1
            lab = np.where(pos >= 0, vals[np.clip(pos, 0, None)], lab[0])
        out[:, j] = lab
    return out


def sequence(lam: np.ndarray, lam_a: np.ndarray, lam_b: np.ndarray) -> tuple[str, ...]:
    """Distinct consecutive states (chamber 1 rightmost) visited on the samples."""
    lab = labels(lam, lam_a, lam_b)
    change = np.concatenate([[True], np.any(lab[1:] != lab[:-1], axis=1)])
    return tuple("".join(str(b) for b in row[::-1]) for row in lab[change])
