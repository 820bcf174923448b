"""The limit-point search runs once per distinct law, however many chambers and chains use it.

A fit or a sweep builds a new chain for every evaluation; the chambers' limit points (the
default tolerance and the state thresholds of every run) depend only on the law and the
search range, so the scan must not run again for a new chain, a new geometry or a new ``c``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit import chamber as chamber_module
from ogdenfit.laws.extrema import tension_extrema
from ogdenfit.simulation import stability_roots

compiled_search = stability_roots.law_extrema

PAPER = dict(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])


@pytest.fixture
def scans(monkeypatch):
    """Count the calls of the scans behind Chamber.limit_points (cache emptied first): the
    numpy search, and the compiled one a simulation runs first (a search it hands over to
    the numpy one is counted once)."""
    calls: list[object] = []

    def counting(law, *args, **kwargs):
        calls.append(law)
        return tension_extrema(law, *args, **kwargs)

    def counting_compiled(law, *args, **kwargs):
        out = compiled_search(law, *args, **kwargs)
        if out is not None:
            calls.append(law)
        return out

    monkeypatch.setattr(chamber_module, "tension_extrema", counting)
    monkeypatch.setattr(stability_roots, "law_extrema", counting_compiled)
    monkeypatch.setattr(chamber_module, "_EXTREMA_CACHE", type(chamber_module._EXTREMA_CACHE)())
    return calls


def test_one_scan_per_law_across_a_fits_simulations(scans):
    law = of.Ogden(**PAPER)
    proto = of.Protocol.steps([(1e-8, 2e4), (0.0, 2e3), (-1e-8, 1e4)])
    rng = np.random.default_rng(17)
    seqs = set()
    for c2, eta in zip(rng.uniform(0.0, 0.05, 6), rng.uniform(1.0, 1.4, 6), strict=True):
        # what a trajectory fit over c and viscosity builds at every evaluation
        chain = of.Chain(
            [of.Chamber(of.Ogden(**PAPER), r0=0.01, d0=3e-4), of.Chamber(law, 0.01, 3e-4, c=c2)],
            tubes=of.Tube(0.4, 1.5e-3),
            fluid=of.Fluid(eta, 1260.0),
        )
        seqs.add(len(of.simulate(chain, proto).transitions()))
    assert len(scans) == 1
    assert min(seqs) >= 1  # every run found its snap with the cached thresholds


def test_distinct_laws_and_ranges_each_scan_once(scans):
    a = of.Chamber(of.Ogden(**PAPER), r0=0.01, d0=3e-4)
    b = of.Chamber(of.MooneyRivlin(c10=0.2e6, c01=0.02e6), r0=0.01, d0=3e-4)
    for ch in (a, b, a, b, dataclasses.replace(a, r0=0.02), dataclasses.replace(b, c=0.3)):
        ch.limit_points()
    assert len(scans) == 2
    a.limit_points(lam_max=20.0)
    a.limit_points(lam_max=20.0)
    assert len(scans) == 3


def test_cached_limit_points_equal_a_fresh_search_scaled_by_the_geometry(scans):
    law = of.Ogden(**PAPER)
    first = of.Chamber(law, r0=0.01, d0=3e-4).limit_points()
    other = of.Chamber(law, r0=0.02, d0=1e-3, c=0.2).limit_points()
    assert len(scans) == 1
    found = tension_extrema(law)
    k = 1.2 * 1e-3 / 0.02
    assert other.lam_a == first.lam_a == found.lam[0]
    assert other.p_a == pytest.approx(k * found.tension[0], rel=1e-15)
    assert other.lam_b == first.lam_b == found.lam[1]
    assert other.p_b == pytest.approx(k * found.tension[1], rel=1e-15)


def test_the_cache_is_bounded(scans, monkeypatch):
    monkeypatch.setattr(chamber_module, "EXTREMA_CACHE_SIZE", 3)
    for mu in (1e5, 2e5, 3e5, 4e5, 5e5):
        of.Chamber(of.Gent(mu=mu, jm=60.0), r0=0.01, d0=1e-3).limit_points()
    assert len(chamber_module._EXTREMA_CACHE) == 3
    of.Chamber(of.Gent(mu=1e5, jm=60.0), r0=0.01, d0=1e-3).limit_points()  # dropped: again
    assert len(scans) == 6


def test_a_registered_law_is_searched_every_time(scans):
    """A registered name may be registered again with another energy: no stale extrema."""
    params = {"mu": (0.4e6, (0.0, 1e9)), "alpha": (1.3, (-30.0, 30.0), "1")}

    def energy(scale):
        def w(l1, l2, l3, mu, alpha):
            return scale * mu / alpha * (l1**alpha + l2**alpha + l3**alpha - 3.0)

        return w

    fam = of.register_law("test-cache-ogden1", energy(1.0), params, replace=True)
    law = fam.from_vector([0.4e6, 1.3])
    p1 = of.Chamber(law, 0.01, 3e-4).limit_points()
    fam2 = of.register_law("test-cache-ogden1", energy(2.0), params, replace=True)
    law2 = fam2.from_vector([0.4e6, 1.3])
    p2 = of.Chamber(law2, 0.01, 3e-4).limit_points()
    assert len(scans) == 2
    assert p2.p_a == pytest.approx(2.0 * p1.p_a, rel=1e-9)
    assert chamber_module._cacheable(of.Mullins(base=of.Ogden(**PAPER)))
    assert not chamber_module._cacheable(law)
