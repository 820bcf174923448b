"""TensionKernel from a kept template of the same laws (chain_ode._TEMPLATES): the same
arrays, bit for bit, as the full construction, for another c, r0 or d0; never another law's
or another order's terms."""

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation import chain_ode
from ogdenfit.simulation.chain_ode import TensionKernel

PAPER = dict(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
FIELDS = ("_C", "_E", "_CE", "_C1", "_E1", "_CE1", "power_idx", "lam_max")


def _chambers(laws, cs, r0=0.01, d0=3e-4):
    return tuple(of.Chamber(law, r0=r0, d0=d0, c=c) for law, c in zip(laws, cs, strict=True))


def _equal(a, b):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name
    assert a.all_power == b.all_power and a._builtin_power == b._builtin_power
    assert a.generic == b.generic == []
    ta, tb = a.compiled_table, b.compiled_table
    for x, y in zip(ta, tb, strict=True):
        assert x.tobytes() == y.tobytes()


OG = of.Ogden(**PAPER)
MR = of.MooneyRivlin(c10=0.2e6, c01=0.02e6)
NH = of.NeoHookean(mu=0.3e6)


@pytest.mark.parametrize(
    "laws, cs, geometry",
    [
        ((OG, OG), (0.1, 0.3), {}),
        ((OG, MR, NH), (0.0, 0.05, -0.2), {}),
        ((OG, MR, NH), (0.0, 0.0, 0.0), dict(r0=0.012, d0=2e-4)),
        ((NH, MR, OG), (0.0, 0.0, 0.0), {}),  # another order: its own template
        ((of.Ogden(mu=[0.64e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0]), OG), (0, 0), {}),
    ],
)
def test_template_gives_the_full_constructions_arrays(laws, cs, geometry):
    chain_ode._TEMPLATES.clear()
    TensionKernel(_chambers((OG, OG), (0.0, 0.0)))  # templates of these two chains kept
    TensionKernel(_chambers((OG, MR, NH), (0.0, 0.0, 0.0)))
    hit = tuple(laws) in chain_ode._TEMPLATES
    warm = TensionKernel(_chambers(laws, cs, **geometry))
    chain_ode._TEMPLATES.clear()
    chain_ode.TEMPLATE_CHAMBERS, keep = 0, chain_ode.TEMPLATE_CHAMBERS
    try:
        full = TensionKernel(_chambers(laws, cs, **geometry))  # the original construction
    finally:
        chain_ode.TEMPLATE_CHAMBERS = keep
    _equal(warm, full)
    assert hit == (laws in ((OG, OG), (OG, MR, NH)))


def test_templates_only_for_short_builtin_power_chains():
    chain_ode._TEMPLATES.clear()
    TensionKernel(_chambers((of.Gent(mu=0.3e6, jm=60.0), OG), (0.0, 0.0)))
    TensionKernel(_chambers((OG,) * (chain_ode.TEMPLATE_CHAMBERS + 1), (0.0,) * 17))
    assert not chain_ode._TEMPLATES
    k = TensionKernel(_chambers((OG,), (0.2,)))
    assert list(chain_ode._TEMPLATES) == [(OG,)]
    np.testing.assert_array_equal(
        k.pressure(np.array([1.7])), _chambers((OG,), (0.2,))[0].pressure(np.array([1.7]))
    )


def test_lock_stretch_of_the_power_laws_is_their_max_stretch():
    from ogdenfit.simulation.chain_ode import lock_stretch

    for law in (OG, MR, NH):
        assert lock_stretch(law) == law.max_stretch("equibiaxial") == np.inf

    class Capped(of.Ogden):  # a subclass with a lock-up of its own is asked for it
        def max_stretch(self, mode="equibiaxial"):
            return 4.0

    assert lock_stretch(Capped(**PAPER)) == 4.0
    assert lock_stretch(of.Gent(mu=0.3e6, jm=60.0)) == of.Gent(mu=0.3e6, jm=60.0).max_stretch()


def test_short_chain_sums_and_lock_volumes_equal_numpys():
    """ChainODE of N <= 16: the conductance sums and lock-up volumes in Python floats are
    numpy's arrays byte for byte (random radii, tubes, laws with and without lock-up)."""
    from ogdenfit.simulation.chain_ode import ChainODE

    rng = np.random.default_rng(3)
    laws = (OG, of.Gent(mu=0.3e6, jm=60.0), NH)
    for n in (1, 2, 3, 7, 16, 17):
        chs = [
            of.Chamber(laws[rng.integers(3)], r0=float(rng.uniform(0.005, 0.02)), d0=3e-4)
            for _ in range(n)
        ]
        tubes = [
            of.Tube(float(rng.uniform(0.1, 1)), float(rng.uniform(5e-4, 3e-3)))
            for _ in range(n - 1)
        ]
        chain = of.Chain(chs, tubes=tubes, fluid=of.Fluid(1.2, 1260.0))
        ode = ChainODE(chain)
        g = 1.0 / chain.resistances
        gsum = np.zeros(n)
        gsum[:-1] += g
        gsum[1:] += g
        assert ode._gsum.tobytes() == gsum.tobytes()
        vmax = np.where(np.isfinite(ode.lam_max), ode.volume0 * ode.lam_max**3, np.inf)
        assert ode.volume_max.tobytes() == vmax.tobytes()
