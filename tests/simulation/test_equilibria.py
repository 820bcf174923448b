"""Equilibria of a closed chain at a given total volume.

Checked against facts independent of the branch search: a brute-force grid over the
stretches of N - 1 chambers (the last fixed by the volume), with sign changes of the pressure
differences refined by root finding (N = 2 and 3); the paper's eq. 7 for N = 2; the rest
state; equal pressures and the volume balance from ``Chamber.pressure`` itself.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

import ogdenfit as of
from ogdenfit.simulation.linear_stability import stiffness
from testkit.paper import GLYCEROL, PAPER_CHAMBER, PAPER_LAW, TUBE

MR = of.MooneyRivlin(c10=2e5, c01=1e4)
GENT = of.Gent(mu=4e5, jm=90.0)


def chamber(law=PAPER_LAW, c=0.0, r0=0.01):
    return of.Chamber(law, r0=r0, d0=3e-4, c=c)


def chain_of(chambers):
    return of.Chain(chambers, tubes=TUBE, fluid=GLYCEROL)


CHAINS2 = {
    "paper": [chamber(), chamber()],
    "c03": [chamber(), chamber(c=0.3)],
    "mooney_rivlin": [chamber(MR), chamber(MR, c=0.1)],
    "gent_ogden": [chamber(GENT, r0=0.011), chamber(c=0.2)],
}
CHAINS3 = {
    "paper": [chamber()] * 3,
    "asym": [chamber(), chamber(c=0.3), chamber(c=0.15)],
    "mixed": [chamber(GENT), chamber(MR, r0=0.0105), chamber(c=0.1)],
}


# ---------------------------------------------------------------------------- brute force
def brute_force_2(chain, v_tot, m=40001):
    """Roots of p1(l1) - p2(l2(l1)) on a fine grid of l1, l2 from the volume."""
    c1, c2 = chain.chambers
    v01, v02 = chain.volume0

    def l2(l1):
        return np.cbrt((v_tot - v01 * l1**3) / v02)

    top = np.cbrt((v_tot - v02) / v01)
    x = np.linspace(1.0, top, m)
    f = c1.pressure(x) - c2.pressure(l2(x))
    out = []
    for j in np.flatnonzero(np.signbit(f[:-1]) != np.signbit(f[1:])):
        r = brentq(lambda s: float(c1.pressure(s) - c2.pressure(l2(s))), x[j], x[j + 1], xtol=1e-14)
        out.append((r, float(l2(r))))
    return np.array(out).reshape(-1, 2)


def brute_force_3(chain, v_tot, m=1001):
    """Roots of equal pressures over fine grids of two stretches, the third from the volume.

    Each chamber in turn is the one fixed by the volume (a root where that chamber is close
    to its stress-free size sits by the grid's edge; another elimination resolves it). Grid
    cells where both pressure differences change sign are refined by a vectorised 2-D
    Newton iteration on ``Chamber.pressure``; the union is deduplicated.
    """
    found = []
    for last in range(3):
        i, j = [x for x in range(3) if x != last]
        for pt in _brute_force_3(chain, v_tot, i, j, last, m):
            if not any(np.all(np.abs(pt - q) < 1e-7 * q) for q in found):
                found.append(pt)
    return np.array(found).reshape(-1, 3)


def _brute_force_3(chain, v_tot, i, j, last, m):
    ci, cj, ck = (chain.chambers[x] for x in (i, j, last))
    vi, vj, vk = (float(chain.volume0[x]) for x in (i, j, last))

    def third(a, b):
        rest = v_tot - vi * a**3 - vj * b**3
        return np.cbrt(np.where(rest >= vk, rest, np.nan) / vk)

    def safe_p(ch, x):
        ok = np.isfinite(x) & (x >= 1.0) & (x < top_lock(ch))
        return np.where(ok, ch.pressure(np.where(ok, x, 1.0)), np.nan), ok

    xa = np.linspace(1.0, np.cbrt((v_tot - vj - vk) / vi), m)
    xb = np.linspace(1.0, np.cbrt((v_tot - vi - vk) / vj), m)
    a, b = np.meshgrid(xa, xb, indexing="ij")
    pk, _ = safe_p(ck, third(a, b))
    f1 = safe_p(ci, a)[0] - pk
    f2 = safe_p(cj, b)[0] - pk

    def changes(f):
        corners = np.stack([f[:-1, :-1], f[1:, :-1], f[:-1, 1:], f[1:, 1:]])
        fin = np.all(np.isfinite(corners), axis=0)
        return fin & np.any(corners > 0, axis=0) & np.any(corners <= 0, axis=0)

    cells = np.argwhere(changes(f1) & changes(f2))
    assert len(cells) < 5000  # only near the crossings of the two zero curves
    ha, hb = xa[1] - xa[0], xb[1] - xb[0]
    a0 = 0.5 * (xa[cells[:, 0]] + xa[cells[:, 0] + 1])
    b0 = 0.5 * (xb[cells[:, 1]] + xb[cells[:, 1] + 1])
    x, y = a0.copy(), b0.copy()
    for _ in range(40):
        z = third(x, y)
        pi_, oki = safe_p(ci, x)
        pj_, okj = safe_p(cj, y)
        pk_, okk = safe_p(ck, z)
        ok = oki & okj & okk
        xs, ys, zs = (np.where(ok, u, 1.0) for u in (x, y, z))
        di, dj, dk = ci.dpressure(xs), cj.dpressure(ys), ck.dpressure(zs)
        dza = -vi * xs**2 / (vk * zs**2)
        dzb = -vj * ys**2 / (vk * zs**2)
        r1, r2 = pi_ - pk_, pj_ - pk_
        j11, j12 = di - dk * dza, -dk * dzb
        j21, j22 = -dk * dza, dj - dk * dzb
        det = j11 * j22 - j12 * j21
        with np.errstate(all="ignore"):
            dx = (r1 * j22 - r2 * j12) / det
            dy = (j11 * r2 - j21 * r1) / det
        x = np.where(ok, x - dx, np.nan)
        y = np.where(ok, y - dy, np.nan)
    z = third(x, y)
    out = []
    for xx, yy, zz, sa, sb in zip(x, y, z, a0, b0, strict=True):
        if not (np.isfinite(xx) and np.isfinite(yy) and np.isfinite(zz)):
            continue
        if abs(xx - sa) > 2 * ha or abs(yy - sb) > 2 * hb or min(xx, yy, zz) < 1.0:
            continue
        p = float(ck.pressure(zz))
        if max(abs(float(ci.pressure(xx)) - p), abs(float(cj.pressure(yy)) - p)) > 1e-9 * p:
            continue
        pt = np.empty(3)
        pt[[i, j, last]] = xx, yy, zz
        out.append(pt)
    return out


def top_lock(ch):
    fn = getattr(ch.law, "max_stretch", None)
    return np.inf if fn is None else 0.999 * float(fn("equibiaxial"))


def same_sets(found, ref, rtol=1e-6):
    """Every row of ``found`` matches one of ``ref`` and vice versa."""

    def covered(a, b):
        return all(np.any(np.all(np.abs(b - x) <= rtol * x, axis=1)) for x in a)

    return len(found) == len(ref) and covered(found, ref) and covered(ref, found)


def check_equilibrium(chain, e, v_tot):
    p = np.array([ch.pressure(x) for ch, x in zip(chain.chambers, e.stretches, strict=True)])
    np.testing.assert_allclose(p, e.pressure, rtol=1e-10)
    assert np.sum(chain.volume(e.stretches)) == pytest.approx(v_tot, rel=1e-11)
    # the closed form and the eigenvalues agree
    assert e.stable == e.stability.stable_by_eigenvalues == e.stability.stable_by_conditions


# ---------------------------------------------------------------------------- tests
@pytest.mark.parametrize("name", sorted(CHAINS2))
@pytest.mark.parametrize("ratio", [1.3, 4.0, 17.0, 27.0, 45.0, 90.0, 160.0])
def test_n2_equilibria_are_the_brute_force_roots(name, ratio):
    chain = chain_of(CHAINS2[name])
    v_tot = ratio * float(np.sum(chain.volume0))
    eqs = of.equilibria(chain, v_tot)
    ref = brute_force_2(chain, v_tot)
    got = np.array([e.stretches for e in eqs]).reshape(-1, 2)
    assert len(ref) >= 1 and same_sets(got, ref), (got, ref)
    for e in eqs:
        check_equilibrium(chain, e, v_tot)


@pytest.mark.parametrize("name", sorted(CHAINS3))
@pytest.mark.parametrize("ratio", [3.0, 18.0, 40.0, 75.0])
def test_n3_equilibria_are_the_brute_force_roots(name, ratio):
    chain = chain_of(CHAINS3[name])
    v_tot = ratio * float(np.sum(chain.volume0))
    eqs = of.equilibria(chain, v_tot)
    ref = brute_force_3(chain, v_tot)
    got = np.array([e.stretches for e in eqs]).reshape(-1, 3)
    assert len(ref) >= 1 and same_sets(got, ref), (got, ref)
    for e in eqs:
        check_equilibrium(chain, e, v_tot)


@pytest.mark.parametrize("lam_sym", [1.2, 1.5, 2.5, 3.0, 4.0, 4.5, 5.5])
def test_n2_identical_chambers_eq7(lam_sym):
    # two identical chambers: the symmetric state is always an equilibrium, stable iff
    # dF/dV > 0 there (eq. 7 with k1 = k2); every other one comes with its mirror image and
    # is stable iff k1 + k2 > 0 (eq. 7)
    ch = PAPER_CHAMBER
    chain = chain_of([ch, ch])
    v_tot = 2.0 * float(ch.volume(lam_sym))
    eqs = of.equilibria(chain, v_tot)
    sym = [e for e in eqs if abs(e.stretches[0] - e.stretches[1]) < 1e-9]
    assert len(sym) == 1
    np.testing.assert_allclose(sym[0].stretches, lam_sym, rtol=1e-12)
    lp = ch.limit_points()
    assert sym[0].stable == (not lp.lam_a < lam_sym < lp.lam_b)
    pairs = {tuple(np.round(e.stretches, 9)) for e in eqs}
    for e in eqs:
        k = ch.dpressure_dvolume(e.stretches)
        assert e.stable == bool(k[0] + k[1] > 0)
        assert tuple(np.round(e.stretches[::-1], 9)) in pairs


def test_rest_volume_has_one_equilibrium_all_at_stretch_one():
    for chambers in (*CHAINS2.values(), *CHAINS3.values()):
        chain = chain_of(chambers)
        rest = float(np.sum(chain.volume0))
        eqs = of.equilibria(chain, rest)
        assert len(eqs) == 1
        (e,) = eqs
        np.testing.assert_allclose(e.stretches, 1.0)
        assert e.stable and e.state == "0" * chain.n and e.pressure == pytest.approx(0.0, abs=1e-6)
        # just above it: still a single, stable, all-small state
        eqs = of.equilibria(chain, rest * 1.01)
        assert len(eqs) == 1 and eqs[0].stable and eqs[0].branches == ("small",) * chain.n


def test_labels_follow_the_simulator():
    ch = PAPER_CHAMBER
    chain = chain_of([ch, ch])
    # one chamber big beyond lam_B, the other small: '01' or '10' (chamber 1 rightmost)
    v_tot = float(ch.volume(1.1) + ch.volume(5.0))
    eqs = of.equilibria(chain, v_tot)
    states = {e.state: e for e in eqs if e.stable}
    for e in states.values():
        if e.branches == ("big", "small"):
            assert e.state == "01"
        if e.branches == ("small", "big"):
            assert e.state == "10"
    # a chamber on the middle branch is 1 (past its maximum), and listed in in_window
    for e in eqs:
        for i, b in enumerate(e.branches):
            bit = int(e.state[::-1][i])
            if b == "middle":
                assert i + 1 in e.in_window and bit == 1
            else:
                assert bit == int(b == "big")


def test_result_is_frozen_and_sorted():
    chain = chain_of(CHAINS3["asym"])
    eqs = of.equilibria(chain, 40.0 * float(np.sum(chain.volume0)))
    assert isinstance(eqs, tuple) and len(eqs) > 3
    assert [e.pressure for e in eqs] == sorted(e.pressure for e in eqs)
    with pytest.raises(ValueError):
        eqs[0].stretches[0] = 2.0
    k = stiffness(chain, eqs[0].stretches)
    np.testing.assert_allclose(eqs[0].stability.stiffness, k)
    assert "Equilibrium(" in repr(eqs[0])


def test_below_rest_volume_is_an_error():
    chain = chain_of(CHAINS2["paper"])
    with pytest.raises(ValueError, match="stress-free"):
        of.equilibria(chain, 0.5 * float(np.sum(chain.volume0)))
    with pytest.raises(ValueError):
        of.equilibria(chain, -1.0)


def test_labels_outside_the_window_are_the_simulators():
    from ogdenfit.simulation.equilibrium_search import equilibrium_labels, thresholds_of

    chain = chain_of([chamber(), chamber(MR, c=0.2), chamber(GENT), chamber(of.NeoHookean(4e5))])
    thr = thresholds_of(chain)
    rng = np.random.default_rng(11)
    lam = np.exp(rng.uniform(0.0, np.log(6.0), size=(3000, chain.n)))
    bits, inside = equilibrium_labels(thr, lam)
    for x, bb, ins in zip(lam, bits, inside, strict=True):
        sim = thr.initial_labels(x)
        assert ins.tolist() == [thr.in_window(float(v), i) for i, v in enumerate(x)]
        assert [b for b, w in zip(bb, ins, strict=True) if not w] == [
            s for s, w in zip(sim, ins, strict=True) if not w
        ]
        assert all(bb[ins] == 1)


@pytest.mark.parametrize(
    "plan",
    [
        [(1.0, 20.0)],  # the first snap: chamber 1 rests inside its window
        [(1.0, 60.0)],
        [(1.0, 150.0), (-1.0, 80.0)],  # inflated, then deflated
        [(1.0, 250.0), (-1.0, 200.0)],
    ],
)
def test_a_simulated_chain_comes_to_rest_at_a_stable_equilibrium(plan):
    # the simulator is an independent witness: pump (rate sign, volume / sum V0), then hold
    # 2e5 s; the chain ends at one of the stable equilibria of its total volume
    chain = chain_of(CHAINS3["asym"])
    rest = float(np.sum(chain.volume0))
    q = 3e-9
    steps = [(sign * q, x * rest / q) for sign, x in plan] + [(0.0, 2e5)]
    tr = of.simulate(chain, of.Protocol.steps(steps))
    assert tr.plausible and not tr.warnings
    v_end = tr.volumes_at([tr.t_end])[0]
    lam = chain.stretch(v_end)
    stable = [e for e in of.equilibria(chain, float(np.sum(v_end))) if e.stable]
    gap = [float(np.max(np.abs(e.stretches - lam) / lam)) for e in stable]
    match = stable[int(np.argmin(gap))]
    assert min(gap) < 1e-6
    if plan[-1][0] > 0:  # after inflation the simulator's label is the equilibrium's
        assert tr.states()[-1] == match.state
