"""The paper's protocol fills chains of unequal chambers: every chamber snaps big, and back.

The inflation target is checked against simulation, not against its own formula: with it the
run visits the all-big state and deflates back to all-small, and with the target cut by the
stated factor the run does not reach all-big (so the target is within that factor of the
least volume that works; a bisection on simulations put the least volume at 0.97-1.0 of
:func:`last_snap_volume` for these chains, the target at 1.10-1.13 of it).
"""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation.protocol import last_snap_volume
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW

TUBE = of.Tube(0.4, 1.5e-3)
GENT = of.Gent(mu=3e5, jm=60.0)
#: the target is at most this factor above the least inflation volume that fills the chain
NOT_NEEDLESSLY_LARGE = 1.2


def _big_stretch(chamber, lam_b, p):
    """Stretch past ``lam_b`` where the chamber's pressure is ``p``: a fine grid, interpolated
    (the branch rises monotonically there)."""
    lam = np.linspace(lam_b, 40.0, 400001)
    return float(np.interp(p, chamber.pressure(lam), lam))


def _chain(cs, law=PAPER_LAW):
    chambers = [of.Chamber(law, r0=PAPER_CHAMBER.r0, d0=PAPER_CHAMBER.d0, c=c) for c in cs]
    return of.Chain(chambers, TUBE, GLYCEROL)


CASES = {
    "c = (0, 0.3)": ((0.0, 0.3), PAPER_LAW),
    "c = (0.3, 0)": ((0.3, 0.0), PAPER_LAW),
    "c = (0, 0.3, 0)": ((0.0, 0.3, 0.0), PAPER_LAW),
    "c = (0.2, 0, 0.1)": ((0.2, 0.0, 0.1), PAPER_LAW),
    "Gent, c = (0, 0.2, 0.1)": ((0.0, 0.2, 0.1), GENT),
}


@pytest.mark.parametrize("name", list(CASES))
def test_inflate_hold_deflate_snaps_every_chamber_big_and_back(name):
    cs, law = CASES[name]
    chain = _chain(cs, law)
    n = chain.n
    proto = of.Protocol.inflate_hold_deflate(chain, rate=1e-9)
    states = of.simulate(chain, proto).states()
    assert states[0] == "0" * n and states[-1] == "0" * n, states
    assert "1" * n in states, states
    # not needlessly large: the same protocol to target / factor does not fill the chain
    cut = of.Protocol.inflate_hold_deflate(chain, rate=1e-9, overshoot=1.1 / NOT_NEEDLESSLY_LARGE)
    assert "1" * n not in of.simulate(chain, cut).states()


def test_the_stiffest_chamber_sets_the_target():
    """c = (0, 0.3): chamber 2 snaps at 1.3 p_A with chamber 1 on its big branch at that
    pressure (found on a fine grid here), not at its own p_A."""
    chain = _chain((0.0, 0.3))
    soft, stiff = chain.chambers
    lp_soft, lp_stiff = chain.limit_points
    lam_big = _big_stretch(soft, lp_soft.lam_b, lp_stiff.p_a)
    at_limit = soft.volume0 * lam_big**3 + stiff.volume0 * lp_stiff.lam_a**3
    v = last_snap_volume(chain)
    # the fold of the total volume lies a little past chamber 2's limit point
    assert at_limit * (1 - 1e-5) <= v < 1.01 * at_limit
    own = soft.volume0 * _big_stretch(soft, lp_soft.lam_b, lp_soft.p_a) ** 3
    assert v > 1.5 * (own + stiff.volume0 * lp_stiff.lam_a**3)  # the old target's basis


def test_identical_chambers_keep_their_target():
    """N - 1 chambers big at p_A and one at lam_A, as before (the fold adds < 1e-5)."""
    lp = PAPER_CHAMBER.limit_points()
    lam_big = _big_stretch(PAPER_CHAMBER, lp.lam_b, lp.p_a)
    for n in (2, 3, 5):
        v = last_snap_volume(_chain((0.0,) * n))
        ref = PAPER_CHAMBER.volume0 * ((n - 1) * lam_big**3 + lp.lam_a**3)
        assert v == pytest.approx(ref, rel=1e-5)
