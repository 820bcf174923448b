"""The (lam1, lam2) plane of two chambers (Fig. 2a/2b) against independent checks."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import ogdenfit as of  # noqa: E402
from ogdenfit.analysis.equilibrium_plane import equilibrium_curves, equilibrium_plane  # noqa: E402

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])


def chain_of(cs):
    chambers = [of.Chamber(LAW, r0=0.01, d0=3e-4, c=c) for c in cs]
    return of.Chain(chambers, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))


@pytest.mark.parametrize("cs", [(0, 0), (0, 0.3)])
def test_curves_are_equal_pressure_with_eigenvalue_stability(cs):
    chain = chain_of(cs)
    curves = equilibrium_curves(chain, lam_max=10.0, points=400)
    assert len(curves) >= 5
    rng = np.random.default_rng(13)
    for cur in curves:
        lam = cur["stretches"]
        p1 = chain.chambers[0].pressure(lam[:, 0])
        p2 = chain.chambers[1].pressure(lam[:, 1])
        np.testing.assert_allclose(p1, p2, rtol=1e-9)
        for j in rng.choice(len(lam), size=min(8, len(lam)), replace=False):
            st = of.stability(chain, lam[j])
            ev = np.sort(np.real(st.eigenvalues))
            if abs(ev[-1]) < 1e-6 * abs(ev).max() and st.n_falling:  # marginal: skip
                continue
            assert bool(cur["stable"][j]) == bool(st.stable_by_eigenvalues)


@pytest.mark.parametrize(("cs", "min_folds"), [((0, 0), 1), ((0, 0.3), 2)])
def test_folds_are_extrema_of_the_total_volume(cs, min_folds):
    chain = chain_of(cs)
    n_folds = 0
    for cur in equilibrium_curves(chain, lam_max=10.0, points=2000):
        dv = np.diff(cur["volume"])
        for j in np.flatnonzero(cur["fold"]):
            # sum 1/k changes sign between samples j and j+1: V_tot turns there
            # (or V_tot is flat to 1e-9 there: the pitchfork of identical chambers at lam_A)
            w = dv[max(j - 2, 0) : j + 3]
            assert np.min(w) * np.max(w) < 0 or np.max(np.abs(w)) < 1e-9 * cur["volume"][j]
            n_folds += 1
    assert n_folds >= min_folds


@pytest.mark.parametrize("cs", [(0, 0), (0, 0.3)])
def test_every_equilibrium_lies_on_a_curve(cs):
    chain = chain_of(cs)
    curves = equilibrium_curves(chain, lam_max=12.0, points=3000)
    v0 = float(np.sum(chain.volume0))
    for v in (3.0 * v0, 100.0 * v0, 400.0 * v0):
        for e in of.equilibria(chain, v):
            d = [np.min(np.linalg.norm(c["stretches"] - e.stretches, axis=1)) for c in curves]
            k = int(np.argmin(d))
            assert d[k] < 0.05
            j = int(np.argmin(np.linalg.norm(curves[k]["stretches"] - e.stretches, axis=1)))
            assert bool(curves[k]["stable"][j]) == e.stable


def test_figure_with_a_trajectory():
    chain = chain_of((0, 0.3))
    v0 = float(np.sum(chain.volume0))
    vmax = 1300 * v0
    rate = 1e-8
    tr = of.simulate(
        chain, of.Protocol.steps([(rate, (vmax - v0) / rate), (-rate, (vmax - 1.05 * v0) / rate)])
    )
    ax = equilibrium_plane(chain, trajectory=tr, lam_max=12.0)
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert {"stable equilibria", "unstable equilibria", "trajectory", "transitions"} <= set(lines)
    np.testing.assert_allclose(lines["trajectory"].get_xdata(), tr.frame["stretch_1"])
    assert len(lines["transitions"].get_xdata()) == len(tr.transitions())
    plt.close(ax.figure)


def test_needs_two_chambers():
    with pytest.raises(ValueError, match="two chambers"):
        equilibrium_curves(chain_of((0, 0, 0)))
