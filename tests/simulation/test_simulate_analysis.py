"""The compiled event location (``_analysis_jit``) against the numpy + brentq path.

Both analyse the same RODAS4 dense output; they must find the same threshold crossings
(chamber, threshold, direction; times to the root finder's tolerance), the same samples and
the same stability indicator on them. The crossing times are also checked independently:
the dense stretch at each located time equals the threshold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.integrate.dense_output import RosenbrockDense
from ogdenfit.integrate.rodas4 import IntegrationError
from ogdenfit.simulation import trajectory_analysis as analysis
from ogdenfit.simulation.driver import FLOOR_SLACK
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW
from testkit.paper import TUBE as PAPER_TUBE

pytest.importorskip("numba")

from ogdenfit.integrate import dense_compiled  # noqa: E402
from ogdenfit.simulation import event_kernels as aj  # noqa: E402

LAW = PAPER_LAW
CH = PAPER_CHAMBER
GLY = GLYCEROL
TUBE = PAPER_TUBE


def _run_dense(chain, protocol, **kw):
    """A trajectory and the arguments its analysis received."""
    tr = of.simulate(chain, protocol, **kw)
    return tr, tr._dense, tr._ode


def _thresholds(chain):
    lps = chain.limit_points
    lam_a = np.array([lp.lam_a if lp is not None else np.nan for lp in lps])
    lam_b = np.array(
        [lp.lam_b if (lp is not None and lp.lam_b is not None) else np.nan for lp in lps]
    )
    return lam_a, lam_b


def _both(tr, dense, ode):
    lam_a, lam_b = _thresholds(tr.chain)
    t_end = tr.t_end
    xtol = 1e-10 * max(t_end, 1.0)
    inv_v0 = 1.0 / tr.chain.volume0

    def lam_scalar(t, j):
        return math.cbrt(dense.scalar(t, j) * inv_v0[j])

    num = analysis._events_numpy(ode, dense, t_end, lam_a, lam_b, xtol, lam_scalar)
    com = analysis._events_compiled(ode, dense, t_end, lam_a, lam_b, xtol)
    return num, com, xtol, lam_a, lam_b


CASES = {
    "paper N=2": lambda: (
        of.Chain.uniform(CH, 2, TUBE, GLY),
        of.Protocol.inflate_hold_deflate(of.Chain.uniform(CH, 2, TUBE, GLY), rate=3e-9),
        {},
    ),
    "asymmetric N=3": lambda: (
        of.Chain([CH, of.Chamber(LAW, r0=0.01, d0=3e-4, c=0.3), CH], TUBE, GLY),
        of.Protocol.steps([(1e-8, 1.2e5), (0.0, 2e4), (-1e-8, 1.1e5)]),
        {},
    ),
    # Gent: not a power sum (the stability indicator then goes through numpy)
    "gent N=2": lambda: (
        of.Chain.uniform(of.Chamber(of.Gent(3e5, 40.0), r0=0.01, d0=3e-4), 2, TUBE, GLY),
        of.Protocol.steps([(1e-8, 4e4), (0.0, 1e4), (-1e-8, 3e4)]),
        {},
    ),
    # deflation to the floor: t_end falls inside the last step (a partial step)
    "stopped at the floor": lambda: (
        of.Chain.uniform(CH, 2, TUBE, GLY),
        of.Protocol.steps([(1e-8, 2e5), (-1e-8, 4e5)]),
        {"min_stretch": 1.2, "initial_stretch": 1.3},
    ),
    "ramp N=2": lambda: (
        of.Chain.uniform(CH, 2, TUBE, GLY),
        of.Protocol.ramp(0.0, 2e-8, 1.5e5),
        {},
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_events_match_numpy(name, recwarn):
    chain, protocol, kw = CASES[name]()
    tr, dense, ode = _run_dense(chain, protocol, **kw)
    if name == "stopped at the floor":
        assert tr.stopped is not None and tr.t_end < dense.t[-1]
    (t_n, s_n, lam_n, c_n), (t_c, s_c, lam_c, c_c), xtol, lam_a, lam_b = _both(tr, dense, ode)
    np.testing.assert_array_equal(t_c, t_n)
    np.testing.assert_allclose(s_c, s_n, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(lam_c, lam_n)
    assert len(c_c) == len(c_n) > 0
    # both list the lam_a crossings, then the lam_b ones; the labelling sorts them by time
    c_n = sorted(c_n, key=lambda c: (c.t, c.chamber))
    c_c = sorted(c_c, key=lambda c: (c.t, c.chamber))
    for a, b in zip(c_c, c_n, strict=True):
        assert (a.chamber, a.threshold, a.direction) == (b.chamber, b.threshold, b.direction)
        assert abs(a.t - b.t) <= 4 * xtol
    # independently: the stretch at each located crossing is the threshold
    for c in c_c:
        th = (lam_a if c.threshold == "lam_a" else lam_b)[c.chamber]
        lam_t = float(np.cbrt(dense(np.array([c.t]))[0, c.chamber] / chain.volume0[c.chamber]))
        # |dlam/dt| times the time tolerance bounds the residual
        h = 1e-3 * max(xtol, 1e-6 * c.t)
        rate = (
            abs(
                float(np.cbrt(dense(np.array([c.t + h]))[0, c.chamber] / chain.volume0[c.chamber]))
                - lam_t
            )
            / h
        )
        assert abs(lam_t - th) <= 4 * xtol * rate + 1e-12 * th


def test_root_finder_on_a_known_cubic():
    # dense polynomial with y0 = 0, y1 = 1, h1 = a1, h2 = a2: roots of p(th) = target
    y0, y1, a1, a2 = 0.0, 1.0, 0.3, -0.8
    for target in (0.05, 0.25, 0.5, 0.8, 0.95):
        ga = dense_compiled.dense_step(y0, y1, a1, a2, 0.0) - target
        gb = dense_compiled.dense_step(y0, y1, a1, a2, 1.0) - target
        th = aj._root(y0, y1, a1, a2, target, 0.0, 1.0, ga, gb, 1e-14)
        poly = np.polynomial.Polynomial([y0 - target, y1 - y0 + a1, a2 - a1, -a2])
        real = [r.real for r in poly.roots() if abs(r.imag) < 1e-12 and 0 <= r.real <= 1]
        assert len(real) == 1
        assert abs(th - real[0]) < 1e-13


def test_samples_are_nodes_midpoints_and_the_end():
    t = np.array([0.0, 1.0, 3.0, 4.0])
    y = np.ones((4, 2))
    z = np.zeros((3, 2))
    ts, ys = aj.fine_samples(t, y, z, z, 3.5)
    # nodes 0, 1, 3; midpoints 0.5, 2 (3.5 is not < t_end); and t_end = 3.5
    np.testing.assert_array_equal(ts, [0.0, 0.5, 1.0, 2.0, 3.0, 3.5])
    ts, _ = aj.fine_samples(t, y, z, z, 4.0)
    np.testing.assert_array_equal(ts, [0.0, 0.5, 1.0, 2.0, 3.0, 3.5, 4.0])


def test_out_of_domain_sample_raises_with_its_time():
    chain = of.Chain.uniform(CH, 2, TUBE, GLY)
    tr = of.simulate(chain, of.Protocol.steps([(1e-8, 1e4)]))
    dense = tr._dense
    bad = RosenbrockDense(dense.t, dense.y.copy(), dense.h1.copy(), dense.h2.copy())
    k = dense.t.size // 2
    bad.h1[k, 1] = -1e3 * float(dense.y[k, 1])  # the midpoint of step k goes negative
    lam_a, lam_b = _thresholds(chain)
    with pytest.raises(IntegrationError, match="left the physical domain at t = "):
        analysis._events_compiled(tr._ode, bad, tr.t_end, lam_a, lam_b, 1e-6)


def test_floor_stop_on_a_long_chain_is_the_first_crossing_of_the_floor():
    # 30 chambers, inflated evenly then deflated fast: many chambers end below the detection
    # slack in the same step; the stop is the earliest crossing of the floor itself
    n = 30
    chain = of.Chain.uniform(CH, n, of.Tube(0.4, 1.5e-2), GLY)
    floor = 1.1
    v_in = n * CH.volume0 * (1.2**3 - floor**3)
    proto = of.Protocol.steps([(1e-8, v_in / 1e-8), (0.0, 1e3), (-1e-7, 2 * v_in / 1e-7)])
    with pytest.warns(RuntimeWarning, match="reached min_stretch"):
        tr = of.simulate(chain, proto, min_stretch=floor, initial_stretch=floor)
    stop = tr.stopped
    assert stop is not None
    v_floor = CH.volume0 * floor**3 * (1.0 - FLOOR_SLACK)
    v_stop = tr._dense(np.array([stop.time]))[0]
    assert v_stop[stop.chamber - 1] == pytest.approx(v_floor, rel=1e-9)
    lam = tr.frame[[f"stretch_{i + 1}" for i in range(n)]].to_numpy()
    assert lam.min() >= floor * (1.0 - 1e-9)


def test_compiled_dense_output_equals_the_numpy_polynomial():
    chain = of.Chain.uniform(CH, 3, TUBE, GLY)
    tr = of.simulate(chain, of.Protocol.steps([(1e-8, 1.5e5), (0.0, 1e4)]))
    d = tr._dense
    rng = np.random.default_rng(3)
    times = np.concatenate([rng.uniform(-10.0, tr.t_end + 10.0, 500), d.t[::7]])
    k = np.clip(np.searchsorted(d.t, times, side="right") - 1, 0, d.t.size - 2)
    th = ((times - d.t[k]) / (d.t[k + 1] - d.t[k]))[:, None]
    want = (1 - th) * d.y[k] + th * d.y[k + 1] + th * (1 - th) * (d.h1[k] + th * d.h2[k])
    np.testing.assert_allclose(
        dense_compiled.dense_at(d.t, d.y, d.h1, d.h2, times), want, rtol=1e-14
    )
    np.testing.assert_allclose(d(times), want, rtol=1e-14)  # the path simulate uses
    np.testing.assert_array_equal(d(d.t[::7]), d.y[::7])  # nodes exactly
