"""A power-sum chain's compiled table built from its TensionKernel is ``law_table``'s, bit
for bit (codes, pair-form coefficients and exponents, parameters)."""

from __future__ import annotations

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.simulation.chain_ode import TensionKernel
from ogdenfit.simulation.law_kernels import law_table

OGDEN3 = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
OGDEN2 = of.Ogden(mu=[0.5e6, -0.02e6], alpha=[1.5, -2.5])
MR = of.MooneyRivlin(c10=0.2e6, c01=0.02e6)  # its c01 pair is listed partner first
NH = of.NeoHookean(mu=0.3e6)


def _chambers(laws, cs):
    return tuple(
        of.Chamber(law, r0=0.01 * (1 + 0.1 * i), d0=3e-4, c=c)
        for i, (law, c) in enumerate(zip(laws, cs, strict=True))
    )


@pytest.mark.parametrize(
    "laws",
    [
        [OGDEN3],
        [OGDEN3, OGDEN3],
        [MR, MR, MR],
        [NH, OGDEN2],
        [OGDEN3, OGDEN2, MR, NH],  # padding of the shorter sums, pairs of every kind
        [OGDEN3] * 200,
    ],
    ids=["ogden3", "two", "mooney-rivlin", "nh+ogden2", "mixed", "n200"],
)
def test_the_same_table_as_law_table(laws):
    rng = np.random.default_rng(len(laws))
    chambers = _chambers(laws, rng.uniform(-0.2, 0.3, len(laws)))
    got = TensionKernel(chambers).compiled_table
    ref = law_table(chambers)
    assert got is not None and ref is not None
    for a, b in zip(got, ref, strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert np.array_equal(a, b)
        assert a.flags.c_contiguous


def test_other_laws_still_go_through_law_table():
    chambers = _chambers([OGDEN3, of.Gent(mu=0.3e6, jm=60.0)], [0.0, 0.1])
    got = TensionKernel(chambers).compiled_table
    ref = law_table(chambers)
    for a, b in zip(got, ref, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("laws", [[OGDEN3, OGDEN3], [MR, OGDEN2], [NH]], ids=str)
def test_a_chain_of_the_same_laws_again_gets_law_tables_arrays_too(laws):
    # the second kernel finds its exponents known to be in pair form (MR's are not)
    for c in (0.0, 0.05, 0.2):
        chambers = _chambers(laws, [c] * len(laws))
        got = TensionKernel(chambers).compiled_table
        for a, b in zip(got, law_table(chambers), strict=True):
            assert np.array_equal(a, b)
