"""The thresholds and falling volumes shared by chains of the same laws, r0 and d0
(trajectory_analysis._shape_facts): a chain differing in c reuses them, one differing in r0,
d0, a law or the order of its chambers does not; the values are those computed afresh."""

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation import driver
from ogdenfit.simulation import trajectory_analysis as ta
from ogdenfit.simulation.chain_ode import ChainODE
from ogdenfit.simulation.stability_roots import falling_volumes

PAPER = dict(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])


def _chain(law=None, cs=(0.0, 0.0), r0=0.01, d0=3e-4, r_last=None, tube=1.5e-3):
    law = of.Ogden(**PAPER) if law is None else law
    n = len(cs)
    chs = [
        of.Chamber(law, r0=r_last if (r_last and i == n - 1) else r0, d0=d0, c=c)
        for i, c in enumerate(cs)
    ]
    return of.Chain(chs, tubes=of.Tube(0.4, tube), fluid=of.Fluid(1.2, 1260.0))


def _fresh(chain):
    """Thresholds and falling volumes computed without any cache."""
    ode = ChainODE(chain)
    lps = [ch.limit_points() for ch in chain.chambers]
    lam_a = np.array([lp.lam_a if lp is not None else np.nan for lp in lps])
    lam_b = np.array(
        [lp.lam_b if lp is not None and lp.lam_b is not None else np.nan for lp in lps]
    )
    return (
        lam_a,
        lam_b,
        ta._threshold_volumes(ode, lam_a, lam_b),
        falling_volumes(ode, chain.chambers),
    )


def _cached(chain):
    ode = ChainODE(chain)
    lam_a, lam_b, v_th = ta._thresholds(chain, ode)
    shape = ta._shape_facts(chain)
    if shape is not None and "falling" not in shape:
        shape["falling"] = falling_volumes(ode, chain.chambers, chain.identical_groups)
    return lam_a, lam_b, v_th, (shape or {}).get("falling")


def _same(a, b):
    for x, y in zip(a[:2], b[:2], strict=True):
        np.testing.assert_array_equal(x, y)
    for x, y in zip(a[2], b[2], strict=True):
        assert (x is None) == (y is None)
        if x is not None:
            np.testing.assert_array_equal(x, y)
    if a[3] is not None and b[3] is not None:
        for x, y in zip(a[3], b[3], strict=True):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize(
    "other",
    [
        dict(cs=(0.1, 0.2)),  # another c: shares
        dict(r0=0.012),
        dict(d0=2e-4),
        dict(r_last=0.011),  # the last chamber's radius only
        dict(cs=(0.0, 0.0, 0.0)),  # another length
        dict(law=of.Ogden(mu=[0.64e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])),
        dict(law=of.Gent(mu=0.3e6, jm=60.0)),
        dict(law=of.NeoHookean(mu=0.3e6)),
        dict(tube=1.0e-3),  # tubes do not enter these values
    ],
)
def test_shape_facts_match_a_fresh_computation(other):
    ta._SHAPE_CACHE.clear()
    first = _chain()
    _cached(first)  # fills the cache with the first chain's values
    chain = _chain(**other)
    _same(_cached(chain), _fresh(chain))
    shares = set(other) <= {"cs", "tube"} and len(other.get("cs", (0, 0))) == 2
    assert (ta._shape_facts(chain) is ta._shape_facts(first)) == shares


def test_chambers_order_is_part_of_the_key():
    ta._SHAPE_CACHE.clear()
    a = of.Chamber(of.Ogden(**PAPER), r0=0.01, d0=3e-4)
    b = of.Chamber(of.Ogden(**PAPER), r0=0.013, d0=3e-4)
    chain_ab = of.Chain([a, b], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
    chain_ba = of.Chain([b, a], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
    _cached(chain_ab)
    _same(_cached(chain_ba), _fresh(chain_ba))
    assert ta._shape_facts(chain_ba) is not ta._shape_facts(chain_ab)


def test_cache_bounded_and_long_chains_not_kept():
    ta._SHAPE_CACHE.clear()
    for k in range(ta.SHAPE_CACHE_SIZE + 5):
        ta._shape_facts(_chain(r0=0.01 * (1 + 1e-3 * k)))
    assert len(ta._SHAPE_CACHE) <= ta.SHAPE_CACHE_SIZE
    long = _chain(cs=(0.0,) * (ta.SHAPE_CACHE_CHAMBERS + 1))
    assert ta._shape_facts(long) is None


def test_simulate_new_c_equal_with_and_without_the_cache():
    proto = of.Protocol.steps([(1e-8, 1.0e5), (0.0, 1e4), (-1e-8, 0.99e5)])
    of.simulate(_chain(cs=(0.0, 0.0)), proto)  # the c = 0 chain's shape is now kept
    warm = of.simulate(_chain(cs=(0.03, 0.01)), proto)
    ta._SHAPE_CACHE.clear()
    driver._ODE_CACHE.clear()  # no ChainODE of the equal chain either
    cold = of.simulate(_chain(cs=(0.03, 0.01)), proto)
    assert warm.transition_events == cold.transition_events
    assert warm.unstable_intervals == cold.unstable_intervals
    assert warm.window_intervals == cold.window_intervals
    assert warm.tolerance == cold.tolerance
    assert warm.frame.equals(cold.frame)


@pytest.mark.parametrize(
    "law",
    [
        of.Ogden(**PAPER),
        of.NeoHookean(mu=0.3e6),
        of.MooneyRivlin(c10=0.2e6, c01=0.02e6),
        of.Gent(mu=0.3e6, jm=60.0),
        of.Yeoh(c10=0.1e6, c20=-0.003e6, c30=0.00005e6),
    ],
)
def test_first_window_and_peak_pressure_are_the_limit_points(law):
    from ogdenfit.chamber import _first_window
    from ogdenfit.simulation.tolerance import _peak_pressure

    chain = _chain(law=law, cs=(0.0, 0.2, 0.2))
    lps = [ch.limit_points() for ch in chain.chambers]
    w = _first_window(law)
    if lps[0] is None:
        assert w is None
    else:
        assert (w[0], w[2]) == (lps[0].lam_a, lps[0].lam_b)
        assert [float(ch.scale * w[1]) for ch in chain.chambers] == [lp.p_a for lp in lps]
    assert (
        _peak_pressure(_chain(law=law, cs=(0.0, 0.2, 0.2)))
        == _peak_pressure(chain)
        == (
            max(lp.p_a for lp in chain.limit_points)
            if lps[0] is not None
            else max(abs(float(ch.pressure(np.array([2.0]))[0])) for ch in chain.chambers)
        )
    )


def test_falling_volumes_short_chain_path_equals_the_array_path():
    """N <= 16 builds the intervals from Python lists, longer chains by numpy indexing:
    the same rows for the same chambers."""
    rng = np.random.default_rng(7)
    laws = [
        of.Ogden(**PAPER),
        of.NeoHookean(mu=0.3e6),
        of.MooneyRivlin(c10=0.2e6, c01=0.02e6),
        of.Gent(mu=0.3e6, jm=60.0),
        of.Yeoh(c10=0.1e6, c20=-0.003e6, c30=0.00005e6),
    ]
    for _ in range(5):
        chs = [
            of.Chamber(
                laws[rng.integers(len(laws))],
                r0=float(rng.choice([0.01, 0.012])),
                d0=3e-4,
                c=float(rng.choice([0.0, 0.1])),
            )
            for _ in range(20)
        ]
        long = of.Chain(chs, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
        short = of.Chain(chs[:16], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
        a = falling_volumes(ChainODE(long), long.chambers, long.identical_groups)
        b = falling_volumes(ChainODE(short), short.chambers, short.identical_groups)
        w = b[0].shape[1]
        for x, y in zip(a[:2], b[:2], strict=True):
            assert x[:16, :w].tobytes() == y.tobytes()
            assert np.isnan(x[:16, w:]).all()
        assert a[2][:16].tobytes() == b[2].tobytes()
