"""``chain_ode.lock_stretch``: the law's own ``max_stretch``, kept per built-in law."""

from __future__ import annotations

import math

import pytest

import ogdenfit as of
from ogdenfit.simulation import chain_ode
from ogdenfit.simulation.chain_ode import lock_stretch


def test_the_laws_own_lock_up_kept_per_law(monkeypatch):
    monkeypatch.setattr(chain_ode, "_LOCKS", type(chain_ode._LOCKS)())
    gent = of.Gent(mu=0.3e6, jm=60.0)
    assert lock_stretch(gent) == gent.max_stretch("equibiaxial")
    # I1 - 3 = jm at lock-up on the equibiaxial path: 2 lam**2 + lam**-4 - 3
    lam = lock_stretch(gent)
    assert 2 * lam**2 + lam**-4 - 3 == pytest.approx(60.0, rel=1e-14)
    assert (gent, lam) in chain_ode._LOCKS.items()
    assert lock_stretch(of.Gent(mu=0.3e6, jm=60.0)) == lam  # an equal law: the kept value
    assert math.isinf(lock_stretch(of.Ogden(mu=[0.6e6], alpha=[1.3])))


def test_kept_for_a_bounded_number_of_laws(monkeypatch):
    monkeypatch.setattr(chain_ode, "_LOCKS", type(chain_ode._LOCKS)())
    monkeypatch.setattr(chain_ode, "LOCKS_KEPT", 3)
    for jm in (10.0, 20.0, 30.0, 40.0):
        lock_stretch(of.Gent(mu=0.3e6, jm=jm))
    assert len(chain_ode._LOCKS) == 3
