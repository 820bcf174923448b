"""The simulator's per-chain scratch (``chain_memo``): by identity, dropped with the chain,
not part of its pickle or its equality; equal chains give the same results through it."""

from __future__ import annotations

import gc
import pickle

import pytest

import ogdenfit as of
from ogdenfit.simulation import chain as chain_module
from ogdenfit.simulation.chain import chain_memo

PAPER = dict(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])


def _chain(cal=None):
    ch = of.Chamber(of.Ogden(**PAPER), r0=0.01, d0=3e-4, calibrated_stretch=cal)
    return of.Chain([ch, ch], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))


def test_by_identity_and_dropped_with_the_chain():
    a, b = _chain(), _chain()
    assert a == b
    memo = chain_memo(a)
    memo["x"] = 1
    assert chain_memo(a) is memo
    assert "x" not in chain_memo(b)  # an equal chain has its own
    key = id(a)
    del a, memo
    gc.collect()
    assert key not in chain_module._MEMO


def test_not_pickled_and_equal_chains_keep_their_own_calibrated_ranges():
    proto = of.Protocol.steps([(1e-8, 3e5)])
    plain, claimed = _chain(), _chain(cal=(1.0, 2.0))
    assert plain == claimed  # calibrated_stretch takes no part in equality
    assert of.simulate(plain, proto).calibration_warnings == ()
    with pytest.warns(RuntimeWarning, match="calibrated"):
        assert len(of.simulate(claimed, proto).calibration_warnings) == 1  # chamber 1 snapped
    assert of.simulate(plain, proto).calibration_warnings == ()  # its own again
    back = pickle.loads(pickle.dumps(claimed))
    assert chain_memo(back) == {}
    with pytest.warns(RuntimeWarning, match="calibrated"):
        assert len(of.simulate(back, proto).calibration_warnings) == 1
