"""``threshold_crossings_pair`` gives what two calls of ``threshold_crossings`` give, bit for
bit: the same times, chambers and directions, lam_A's crossings first."""

from __future__ import annotations

import numpy as np
import pytest

from ogdenfit.integrate import jit
from ogdenfit.simulation import event_kernels as aj

pytestmark = pytest.mark.skipif(not jit.enabled(), reason="numba not installed or OGDENFIT_JIT=0")


def _dense(rng, steps, n):
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 2.0, steps))])
    y = 1.0 + np.cumsum(rng.normal(0.0, 0.3, (steps + 1, n)), axis=0) ** 2
    h1 = rng.normal(0.0, 0.2, (steps, n))
    h2 = rng.normal(0.0, 0.2, (steps, n))
    return t, y, h1, h2


@pytest.mark.parametrize("seed", range(6))
def test_the_same_crossings_as_two_calls(seed):
    rng = np.random.default_rng(seed)
    n = 1 + seed * 3
    t, y, h1, h2 = _dense(rng, 60 + 20 * seed, n)  # many crossings: the buffers grow
    va = rng.uniform(1.0, 3.0, n)
    vb = va + rng.uniform(0.1, 1.0, n)
    va[rng.random(n) < 0.2] = np.nan  # chambers without one threshold or the other
    vb[rng.random(n) < 0.3] = np.nan
    t_end = float(t[-1]) * (0.8 if seed % 2 else 1.0)  # cut inside a step too
    xtol = 1e-10 * t_end
    got_t, got_c, got_d, na = aj.threshold_crossings_pair(t, y, h1, h2, t_end, va, vb, xtol)
    ref = [aj.threshold_crossings(t, y, h1, h2, t_end, v, xtol) for v in (va, vb)]
    assert int(na) == ref[0][0].size
    if seed >= 2:
        assert got_t.size > 16  # more than one buffer's worth
    for got, k in ((got_t, 0), (got_c, 1), (got_d, 2)):
        assert np.array_equal(got, np.concatenate([ref[0][k], ref[1][k]]))
