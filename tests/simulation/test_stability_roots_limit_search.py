"""The compiled limit-point search (``stability_roots.law_extrema``) finds the extrema the
numpy search (``ogdenfit.laws.extrema.tension_extrema``) finds, and its ``T`` derivatives are
the law's own.

Independent facts: the numpy search (a different evaluation of the law, batched through the
law's path terms), finite differences of the law's own ``tension`` and the closed-form
neo-Hookean maximum ``lam_A = 7**(1/6)``.
"""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.chamber import _search
from ogdenfit.integrate import jit
from ogdenfit.laws.mooney_rivlin import BISTABILITY_RATIO
from ogdenfit.simulation import stability_roots
from ogdenfit.simulation.stability_roots import law_extrema

pytestmark = pytest.mark.skipif(not jit.enabled(), reason="numba not installed or OGDENFIT_JIT=0")

PAPER = dict(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])


def _laws() -> list[object]:
    rng = np.random.default_rng(20261224)
    laws: list[object] = [
        of.Ogden(**PAPER),
        of.NeoHookean(mu=0.3e6),
        of.MooneyRivlin(c10=0.2e6, c01=0.02e6),
        of.Gent(mu=0.3e6, jm=60.0),
        of.Gent(mu=0.3e6, jm=5.0),  # locks up inside the default range
        of.Yeoh(c10=0.1e6, c20=-0.003e6, c30=0.00005e6),
        of.ArrudaBoyce(mu=0.3e6, lam_m=3.0),
    ]
    for _ in range(12):  # posterior-like Ogden-3 laws
        laws.append(
            of.Ogden(
                mu=[rng.uniform(0.3e6, 1e6), rng.uniform(1e2, 1e4), -rng.uniform(1e3, 3e4)],
                alpha=[rng.uniform(1.0, 2.0), rng.uniform(3.0, 6.0), -rng.uniform(1.0, 3.0)],
            )
        )
    for _ in range(4):
        laws.append(of.Gent(mu=rng.uniform(1e5, 1e6), jm=rng.uniform(3.0, 200.0)))
        laws.append(
            of.Yeoh(
                c10=rng.uniform(5e4, 2e5), c20=-rng.uniform(1e2, 5e3), c30=rng.uniform(1.0, 100.0)
            )
        )
    return laws


@pytest.mark.parametrize("law", _laws(), ids=lambda law: type(law).__name__)
def test_the_same_extrema_as_the_numpy_search(law):
    ref = _search(law, None)
    got = law_extrema(law)
    assert got is not None
    assert [e[2] for e in got] == [e[2] for e in ref]  # the same maxima and minima, in order
    for (lam, t, _), (lam_ref, t_ref, _) in zip(got, ref, strict=True):
        assert lam == pytest.approx(lam_ref, rel=1e-13, abs=0)
        assert t == pytest.approx(t_ref, rel=1e-13, abs=0)


@pytest.mark.parametrize("delta", [1e-3, 1e-6, 1e-9])
def test_a_window_narrower_than_the_grid_is_found(delta):
    # Mooney-Rivlin just below its bistability threshold: a maximum and a minimum closer
    # together than the grid's spacing (4.5e-5 in lam at delta = 1e-9), found by the hidden
    # pair search; the numpy search agrees to its own accuracy (1e-12 against 40 digits)
    law = of.MooneyRivlin(c10=1e5, c01=1e5 * BISTABILITY_RATIO * (1.0 - delta))
    ref = _search(law, None)
    got = law_extrema(law)
    assert got is not None and len(got) == len(ref) == 2
    assert [e[2] for e in got] == [True, False]
    for (lam, _, _), (lam_ref, _, _) in zip(got, ref, strict=True):
        assert lam == pytest.approx(lam_ref, rel=2e-12, abs=0)
    above = of.MooneyRivlin(c10=1e5, c01=1e5 * BISTABILITY_RATIO * (1.0 + delta))
    assert law_extrema(above) == () == _search(above, None)


def test_neo_hookean_maximum_in_closed_form():
    # T = 2 mu (lam**-1 - lam**-7): dT/dlam = 0 at lam**6 = 7, no minimum after it
    mu = 0.4e6
    (lam, t, is_max), *rest = law_extrema(of.NeoHookean(mu=mu))
    assert rest == [] and is_max
    assert lam == pytest.approx(7.0 ** (1 / 6), rel=1e-15)
    assert t == pytest.approx(2 * mu * (lam**-1 - lam**-7), rel=1e-14)


@pytest.mark.parametrize("law", _laws()[:7], ids=lambda law: type(law).__name__)
def test_its_tension_derivatives_are_the_laws(law):
    # the compiled T, T', T'' against the law's tension and central differences of it
    from ogdenfit.simulation.law_kernels import law_code

    code, params, power = law_code(law)
    if power is not None:
        C = np.array(power[0], dtype=float).reshape(-1, 1)
        E = np.array(power[1], dtype=float).reshape(-1, 1)
    else:
        C = E = np.zeros((1, 1))
    P = np.ascontiguousarray(params, dtype=float).reshape(-1, 1)
    codes = np.array([code], dtype=np.int64)
    top = min(3.1, 1.0 + 0.9 * (float(law.max_stretch("equibiaxial")) - 1.0))
    for lam in np.linspace(1.05, top, 5):
        lam = float(lam)
        t0, t1, t2 = stability_roots._tension_derivs(lam, codes, C, E, P)
        assert t0 == pytest.approx(float(law.tension(lam, 0)), rel=1e-12)
        assert t1 == pytest.approx(float(law.tension(lam, 1)), rel=1e-11, abs=1e-9 * abs(t0))
        h = 1e-5 * lam
        fd = (float(law.tension(lam + h, 1)) - float(law.tension(lam - h, 1))) / (2 * h)
        assert t2 == pytest.approx(fd, rel=1e-6, abs=1e-7 * abs(t0))


def test_laws_without_a_compiled_search_are_left_to_numpy():
    base = of.Ogden(**PAPER)
    assert law_extrema(of.Mullins(base, r=1.5, m=2e4, beta=0.1)) is None
    assert law_extrema(of.Ogden(**PAPER), lam_max=1.0) is None  # an empty range: numpy says why


def test_a_simulation_fills_the_limit_point_cache_with_the_compiled_search(monkeypatch):
    from ogdenfit import chamber as chamber_module

    monkeypatch.setattr(chamber_module, "_EXTREMA_CACHE", type(chamber_module._EXTREMA_CACHE)())
    law = of.Ogden(mu=[0.62e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    chain = of.Chain(
        [of.Chamber(law, r0=0.01, d0=3e-4)] * 2, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2)
    )
    of.simulate(chain, of.Protocol.steps([(1e-8, 2e4)]))
    assert chamber_module._EXTREMA_CACHE[(law, None)] == law_extrema(law)
    lp = chain.limit_points[0]
    ref = _search(law, None)
    assert lp.lam_a == pytest.approx(ref[0][0], rel=1e-13)
    assert lp.p_a == pytest.approx(chain.chambers[0].scale * ref[0][1], rel=1e-13)
