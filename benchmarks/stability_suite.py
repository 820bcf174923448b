"""Stability suite, full version: ogdenfit's default solver on stiff and extreme chains.

Every case runs ``ogdenfit.simulate`` with its defaults (unless the case is about an
option, e.g. ``on_empty="raise"``) and is judged by physics computed here, independently of the
simulator's bookkeeping:

* the volume invariant: total volume against the initial volume plus the integral of the
  inflow computed from the case's own rates (max over the output frame, relative);
* finite output, every stretch > 0 and not below the deflation floor;
* case checks: equal pressures after a long hold (against an equilibrium found here by root
  finding where there is one), the expected sequence or end state, which chamber snaps first,
  the analytic stop time of a deflation, a loud failure where no solution exists.

Categories: tube resistance over 14 decades; N from 1 to 200; stretches up to 20; Gent
chambers near lock-up; long holds at zero inflow; deflation that would empty a chamber;
discontinuous and rapidly switching inflow; strongly asymmetric chambers.

Writes reports/stability_suite.{csv,md,html}. The fast subset is
tests/simulation/test_stability_suite.py. Exits 1 when a case fails.

Usage::

    python benchmarks/stability_suite.py            # all cases (~15 s on 2 cores)
    python benchmarks/stability_suite.py --only gent,holds
    python benchmarks/stability_suite.py --tiny     # a few cases, the report in a temp dir

``--tiny`` runs, of each category, its first case of each expected outcome (a normal run, a
stop at the floor, a raise): every check and outcome path once. Only public API is used.
"""

from __future__ import annotations

import argparse
import csv
import io
import logging
import math
import os
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

import ogdenfit as of
from ogdenfit.integrate.rodas4 import IntegrationError
from ogdenfit.simulation.driver import ChamberEmptied, simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import html, write_atomic  # noqa: E402

logger = logging.getLogger("stability_suite")

HERE = Path(__file__).resolve().parent
REPORTS = HERE.parent / "reports"

LAW = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
CH = of.Chamber(LAW, r0=0.01, d0=3e-4)
LP = CH.limit_points()
V0 = CH.volume0
GLY = of.Fluid(viscosity=1.2, density=1260.0)
R_PAPER = 8 * 1.2 * 0.4 / (math.pi * 1.5e-3**4)
#: the volume invariant's limit, relative to the largest total volume of the run (round-off
#: accumulates over the steps in proportion to the volume held, ~1e-16 per step)
INVARIANT_LIMIT = 1e-10
LAM_BIG = brentq(lambda x: float(CH.pressure(x)) - LP.p_a, LP.lam_b, 50.0)


def tube_for(factor: float) -> of.Tube:
    """0.4 m tube with ``factor`` times the paper's resistance (R ~ a**-4)."""
    return of.Tube(length=0.4, radius=1.5e-3 * factor**-0.25)


# ---------------------------------------------------------------------------- case model
@dataclass
class Case:
    name: str
    category: str
    description: str
    chain: of.Chain
    protocol: of.Protocol
    v_init: float
    pumped: Callable[[np.ndarray], np.ndarray]
    kwargs: dict[str, Any] = field(default_factory=dict)
    checks: list[Callable[[Any, dict], tuple[str, bool, str]]] = field(default_factory=list)
    expect: str = "ok"  # "ok" | "stop" | "raise:<ExceptionName>"


def steps_pumped(steps: list[tuple[float, float]]) -> Callable[[np.ndarray], np.ndarray]:
    def f(t: np.ndarray) -> np.ndarray:
        out = np.zeros_like(t, dtype=float)
        start = 0.0
        for rate, dur in steps:
            out += rate * np.clip(t - start, 0.0, dur)
            start += dur
        return out

    return f


def pieces_pumped(chain: of.Chain, proto: of.Protocol, v_init: float):
    """Integral of a protocol's inflow from its resolved pieces (until_volume segments)."""
    pieces = proto.resolve(chain.fluid, v_init)

    def f(t: np.ndarray) -> np.ndarray:
        out = np.zeros_like(t, dtype=float)
        for p in pieces:
            dt = np.clip(t - p.t0, 0.0, p.t1 - p.t0)
            out += p.q0 * dt + 0.5 * (p.q1 - p.q0) / (p.t1 - p.t0) * dt**2
        return out

    return f


def cols(frame, prefix: str, n: int) -> np.ndarray:
    return frame[[f"{prefix}_{i + 1}" for i in range(n)]].to_numpy()


def fill_sequence(n: int) -> list[str]:
    """Fill from the pump end, then empty from the pump end (the paper's family)."""
    seq = ["0" * n]
    seq += ["0" * (n - k) + "1" * k for k in range(1, n + 1)]
    seq += ["1" * (n - k) + "0" * k for k in range(1, n + 1)]
    return seq


# ---------------------------------------------------------------------------- checks
# End-of-hold equilibria are checked to ``rel`` or to what the run's own tolerance resolves,
# whichever is looser: the last step of a hold passes the local error test with a relative
# error up to ~rtol, and a relative stretch error rtol moves chamber i's pressure by
# rtol * lam |dp_i/dlam| (its elasticity times rtol, relative).
def _tolerance_spread(tr, lam: np.ndarray) -> float:
    """Pressure spread (Pa) a relative stretch error of rtol allows at stretches ``lam``."""
    slope = max(
        abs(float(ch.dpressure(x))) * float(x) for ch, x in zip(tr.chain.chambers, lam, strict=True)
    )
    return tr.tolerance.rtol * slope


def chk_equal_pressures(rel: float = 1e-6):
    def c(tr, d):
        spread = float(np.ptp(d["p"][-1]))
        limit = max(rel * LP.p_a, _tolerance_spread(tr, d["lam"][-1]))
        return (
            "equal pressures at the end",
            spread <= limit,
            f"spread {spread:.3g} Pa (limit {limit:.3g}: {rel:g} p_A or rtol x lam |dp/dlam|)",
        )

    return c


def chk_states(expected: list[str]):
    def c(tr, d):
        s = tr.states()
        short = " → ".join(s) if len(s) <= 12 else f"{len(s)} states"
        return ("sequence", s == expected, short)

    return c


def chk_end_state(expected: str):
    def c(tr, d):
        return ("end state", tr.states()[-1] == expected, tr.states()[-1])

    return c


def chk_first_snap(chamber: int):
    def c(tr, d):
        tt = tr.transitions()
        got = int(tt.iloc[0].chamber) if len(tt) else -1
        return ("first chamber to change", got == chamber, f"chamber {got}")

    return c


def chk_stretch_end(value: float, rel: float = 1e-6, hold: bool = False):
    """The end stretches equal ``value`` to ``rel`` (after a hold: or to the run's rtol)."""

    def c(tr, d):
        lam = d["lam"][-1]
        err = float(np.max(np.abs(lam / value - 1)))
        limit = max(rel, tr.tolerance.rtol) if hold else rel
        return (
            f"end stretch = {value:.6g}",
            err <= limit,
            f"max rel. deviation {err:.2g} (limit {limit:.2g})",
        )

    return c


def chk_below(limit: float, what: str = "stretch below lock-up"):
    def c(tr, d):
        m = float(d["lam"].max())
        return (what, m < limit, f"max {m:.8g} < {limit:.8g}")

    return c


def chk_decoupled(chamber_index: int = 1):
    def c(tr, d):
        r = float(tr.chain.resistances[0])
        bound = float(d["p"][:, 0].max()) * float(d["t"][-1]) / r
        gain = float(d["v"][-1, chamber_index] - tr.chain.volume0[chamber_index])
        return (
            "far chamber gains <= max(p1) t / R",
            gain <= bound * (1 + 1e-6),
            f"gain {gain:.3g} m^3, bound {bound:.3g}",
        )

    return c


def chk_stop_time(t_expected: float, rel: float = 1e-8):
    def c(tr, d):
        err = abs(tr.t_end / t_expected - 1)
        return ("stop time (analytic)", err <= rel, f"{tr.t_end:.9g} s vs {t_expected:.9g} s")

    return c


def chk_t_end_below(limit: float):
    def c(tr, d):
        return ("stops at once", tr.t_end < limit, f"t_end {tr.t_end:.3g} s")

    return c


def chk_stopped(chamber: int):
    def c(tr, d):
        got = tr.stopped.chamber if tr.stopped is not None else None
        return ("stopped at the floor", got == chamber, f"chamber {got}")

    return c


def chk_still(late_fraction: float = 0.5, rel: float = 1e-9):
    def c(tr, d):
        late = d["t"] >= d["t"][-1] * late_fraction
        mv = float(np.ptp(d["v"][late], axis=0).max() / d["v"].sum(axis=1).max())
        return ("no drift in the late hold", mv <= rel, f"volume change {mv:.2g}")

    return c


def chk_stable_end():
    def c(tr, d):
        k = np.array(
            [
                float(ch.dpressure_dvolume(x))
                for ch, x in zip(tr.chain.chambers, d["lam"][-1], strict=True)
            ]
        )
        neg = k < 0
        if not neg.any():
            ok = True
        elif neg.sum() == 1:
            ok = 1.0 - abs(k[neg][0]) * float(np.sum(1.0 / k[~neg])) > 0
        else:
            ok = False
        ks = np.array2string(k, precision=3)
        return ("stable end state (dF/dV test)", bool(ok), f"dF/dV {ks}")

    return c


def chk_common_pressure(n: int, total: float, rel: float = 1e-6):
    """n identical chambers on the small branch holding ``total``: the common pressure."""

    def gap(ps):
        lam = brentq(lambda x: float(CH.pressure(x)) - ps, 1.0, LP.lam_a)
        return n * float(CH.volume(lam)) - total

    p_star = brentq(gap, 1e-9, LP.p_a * (1 - 1e-12))

    def c(tr, d):
        err = float(np.max(np.abs(d["p"][-1] / p_star - 1)))
        lam = d["lam"][-1]
        limit = max(rel, _tolerance_spread(tr, lam) / p_star)
        return (
            "common pressure (root finding)",
            err <= limit,
            f"rel. dev. {err:.2g} (limit {limit:.2g})",
        )

    return c


# ---------------------------------------------------------------------------- cases
def cases_resistance() -> list[Case]:
    out = []
    for k in range(-8, 7):
        f = 10.0**k
        chain = of.Chain([CH, CH], tubes=tube_for(f), fluid=GLY)
        proto = of.Protocol.inflate_hold_deflate(chain)
        v = 2 * V0
        lag = 1e-9 * float(chain.resistances[0]) / LP.p_a
        checks = [chk_first_snap(1)]
        expect = "ok"
        if lag < 0.1:
            checks.append(chk_states(fill_sequence(2)))
        else:  # not quasi-static: chamber 1 may reach the floor before chamber 2 empties
            checks.append(chk_decoupled())
            expect = "ok|stop"
        out.append(
            Case(
                f"R x 1e{k:+d}",
                "tube resistance",
                f"N = 2, R = {float(chain.resistances[0]):.2g} Pa s/m^3, paper "
                f"protocol family (lag/p_A = {lag:.2g})",
                chain,
                proto,
                v,
                pieces_pumped(chain, proto, v),
                checks=checks,
                expect=expect,
            )
        )
    for k in (-8, -4, 0, 4):  # a hold long after the inflation: equalisation
        f = 10.0**k
        chain = of.Chain([CH, CH, CH], tubes=tube_for(f), fluid=GLY)
        steps = [(1e-9, 3 * V0 * (1.15**3 - 1) / 1e-9), (0.0, 1e13)]
        out.append(
            Case(
                f"R x 1e{k:+d}, hold 1e13 s",
                "tube resistance",
                "N = 3 inflated to stretch 1.15, then a hold of 1e13 s",
                chain,
                of.Protocol.steps(steps),
                3 * V0,
                steps_pumped(steps),
                checks=[chk_equal_pressures(1e-8), chk_common_pressure(3, 3 * V0 * 1.15**3)],
            )
        )
    return out


def cases_length() -> list[Case]:
    out = []
    steps = [(3e-8, 1e5), (0.0, 1e5), (-1e-8, 2e5)]
    out.append(
        Case(
            "N = 1",
            "chain length",
            "single chamber: volume = V0 + integral of q",
            of.Chain([CH]),
            of.Protocol.steps(steps),
            V0,
            steps_pumped(steps),
            checks=[chk_stretch_end((1 + 1e-3 / V0) ** (1 / 3), 1e-12)],
        )
    )
    for n in (2, 3, 5, 10, 20, 50, 100, 200):
        chain = of.Chain.uniform(CH, n, tube_for(1.0), GLY)
        lam_mean = 1.15
        q = 2e-10 / n
        k0 = float(CH.dpressure_dvolume(lam_mean))
        steps = [(q, n * V0 * (lam_mean**3 - 1) / q), (0.0, 20 * n**2 * R_PAPER / k0)]
        out.append(
            Case(
                f"N = {n}, fill below the fold",
                "chain length",
                f"inflate to mean stretch 1.15 (lag q R N / 2 ~ 0.1 kPa), hold {steps[1][1]:.2g} s",
                chain,
                of.Protocol.steps(steps),
                n * V0,
                steps_pumped(steps),
                checks=[
                    chk_stretch_end(lam_mean, 1e-7, hold=True),
                    chk_common_pressure(n, n * V0 * lam_mean**3),
                ],
            )
        )
    for n in (2, 3, 5, 10, 20):
        chain = of.Chain.uniform(CH, n, tube_for(1.0), GLY)
        proto = of.Protocol.inflate_hold_deflate(chain)
        out.append(
            Case(
                f"N = {n}, paper protocol",
                "chain length",
                "inflate_hold_deflate at 1e-9 m^3/s: fill and empty from the pump end",
                chain,
                proto,
                n * V0,
                pieces_pumped(chain, proto, n * V0),
                checks=[chk_states(fill_sequence(n))],
            )
        )
    for n in (50, 100, 200):
        chain = of.Chain.uniform(CH, n, tube_for(1.0), GLY)
        vin = 3 * V0 * LAM_BIG**3 + (n - 3) * V0 * LP.lam_a**3 - n * V0
        q = 1e-9
        steps = [(q, vin / q), (0.0, 1e6), (-q, 0.9 * vin / q)]
        out.append(
            Case(
                f"N = {n}, three snaps",
                "chain length",
                "inflate until ~3 chambers snapped, hold, deflate 90 %",
                chain,
                of.Protocol.steps(steps),
                n * V0,
                steps_pumped(steps),
                checks=[chk_first_snap(1)],
            )
        )
    return out


def cases_stretch() -> list[Case]:
    out = []
    for lam_t in (10.0, 15.0, 20.0):
        chain = of.Chain([CH, CH], tubes=tube_for(1e-2), fluid=GLY)
        steps = [(1e-7, 2 * V0 * (lam_t**3 - 1) / 1e-7), (0.0, 5e6)]
        out.append(
            Case(
                f"stretch {lam_t:g}",
                "large stretch",
                f"N = 2 inflated to stretch {lam_t:g}, hold",
                chain,
                of.Protocol.steps(steps),
                2 * V0,
                steps_pumped(steps),
                checks=[
                    chk_stretch_end(lam_t, 1e-7, hold=True),
                    chk_equal_pressures(),
                    chk_end_state("11"),
                ],
            )
        )
    chain = of.Chain([CH], fluid=GLY)
    steps = [(1e-6, V0 * (20.0**3 - 1) / 1e-6), (-1e-6, V0 * (20.0**3 - 1.5**3) / 1e-6)]
    out.append(
        Case(
            "single chamber to 20 and back",
            "large stretch",
            "fast up and down",
            chain,
            of.Protocol.steps(steps),
            V0,
            steps_pumped(steps),
            checks=[chk_stretch_end(1.5, 1e-10), chk_end_state("0")],
        )
    )
    return out


def cases_gent() -> list[Case]:
    out = []
    for jm in (30.0, 90.0):
        gent = of.Chamber(of.Gent(mu=4e5, jm=jm), r0=0.01, d0=3e-4)
        lock = gent.law.max_stretch("equibiaxial")
        for close in (0.99, 0.999, 0.9999):
            lam_t = close * lock
            chain = of.Chain([gent, gent], tubes=tube_for(1e-2), fluid=GLY)
            steps = [(1e-7, 2 * gent.volume0 * (lam_t**3 - 1) / 1e-7), (0.0, 1e5)]
            out.append(
                Case(
                    f"Gent jm {jm:g} at {close:g} lock-up",
                    "Gent lock-up",
                    f"N = 2 to stretch {lam_t:.6g} (lock-up {lock:.6g})",
                    chain,
                    of.Protocol.steps(steps),
                    2 * gent.volume0,
                    steps_pumped(steps),
                    checks=[chk_below(lock), chk_stretch_end(lam_t, 1e-6)],
                )
            )
        chain = of.Chain([gent, gent], tubes=tube_for(1e-2), fluid=GLY)
        over = 2 * float(gent.volume(lock)) * 1.05
        steps = [(1e-7, over / 1e-7)]
        out.append(
            Case(
                f"Gent jm {jm:g} pushed past lock-up",
                "Gent lock-up",
                "more volume than the chain can hold: must fail loudly",
                chain,
                of.Protocol.steps(steps),
                2 * gent.volume0,
                steps_pumped(steps),
                expect="raise:IntegrationError",
            )
        )
    return out


def cases_holds() -> list[Case]:
    out = []
    for lam0 in ((1.3, 5.0), (1.1, 1.35), (1.2, 9.0), (1.36, 1.37)):
        chain = of.Chain([CH, CH], tubes=tube_for(1.0), fluid=GLY)
        v = float(CH.volume(np.array(lam0)).sum())
        for hold in (1e6, 1e12):
            out.append(
                Case(
                    f"two balloons {lam0}, hold {hold:.0e} s",
                    "long hold",
                    "zero inflow from unequal stretches",
                    chain,
                    of.Protocol.hold(hold),
                    v,
                    lambda t: np.zeros_like(t),
                    kwargs={"initial_stretch": lam0},
                    checks=[chk_equal_pressures(1e-8), chk_stable_end(), chk_still(0.5, 1e-9)],
                )
            )
    v_snap1 = 3 * V0 * LP.lam_a**3
    v_snap2 = V0 * LAM_BIG**3 + 2 * V0 * LP.lam_a**3
    vin = 0.5 * (v_snap1 + v_snap2) - 3 * V0
    for hold in (1e4, 1e8, 1e12, 1e15):
        steps = [(1e-9, vin / 1e-9), (0.0, hold)]
        chain = of.Chain.uniform(CH, 3, tube_for(1.0), GLY)
        out.append(
            Case(
                f"mixed state 001, hold {hold:.0e} s",
                "long hold",
                "N = 3 with chamber 1 big, long hold",
                chain,
                of.Protocol.steps(steps),
                3 * V0,
                steps_pumped(steps),
                checks=[chk_end_state("001"), chk_stable_end()]
                + ([chk_equal_pressures(1e-8)] if hold >= 1e8 else []),
            )
        )
    return out


def cases_empty() -> list[Case]:
    out = []
    lam0 = 1.3
    v = float(CH.volume(lam0))
    steps = [(-1e-9, 2 * (v - V0) / 1e-9)]
    out.append(
        Case(
            "N = 1 deflated past V0",
            "deflation empties",
            "stop at the floor",
            of.Chain([CH]),
            of.Protocol.steps(steps),
            v,
            steps_pumped(steps),
            kwargs={"initial_stretch": lam0},
            expect="stop",
            checks=[chk_stopped(1), chk_stop_time((v - V0) / 1e-9)],
        )
    )
    lam3 = (1.2, 1.3, 4.8)
    v3 = float(CH.volume(np.array(lam3)).sum())
    chain = of.Chain.uniform(CH, 3, tube_for(1.0), GLY)
    for rate in (1e-10, 5e-9, 1e-6):
        steps = [(-rate, v3 / rate)]
        out.append(
            Case(
                f"N = 3 deflated at {rate:g} m^3/s",
                "deflation empties",
                "the pump would remove the whole volume",
                chain,
                of.Protocol.steps(steps),
                v3,
                steps_pumped(steps),
                kwargs={"initial_stretch": lam3},
                expect="stop",
                checks=[chk_stopped(1)],
            )
        )
    steps = [(-5e-9, v3 / 5e-9)]
    out.append(
        Case(
            "N = 3 deflated, on_empty='raise'",
            "deflation empties",
            "ChamberEmptied with time and state",
            chain,
            of.Protocol.steps(steps),
            v3,
            steps_pumped(steps),
            kwargs={"initial_stretch": lam3, "on_empty": "raise"},
            expect="raise:ChamberEmptied",
        )
    )
    steps = [(-1e-9, 1e4)]
    out.append(
        Case(
            "deflation from the stress-free state",
            "deflation empties",
            "N = 2 at rest at the floor, pump pulls",
            of.Chain([CH, CH], tube_for(1.0), GLY),
            of.Protocol.steps(steps),
            2 * V0,
            steps_pumped(steps),
            expect="stop",
            checks=[chk_stopped(1), chk_t_end_below(1e-3)],
        )
    )
    return out


def cases_switching() -> list[Case]:
    out = []
    for n_seg, dmax in ((1000, 200.0), (10000, 20.0), (3000, 2.0)):
        rng = np.random.default_rng(n_seg)
        rates = rng.choice([3e-8, -1e-8, 0.0, 1e-7, -5e-8], size=n_seg)
        durs = rng.uniform(0.1 * dmax, dmax, size=n_seg)
        steps = [(float(r), float(d)) for r, d in zip(rates, durs, strict=True)]
        lam0 = (5.0, 5.0, 5.0)  # on the big branch (stable), far from the floor
        chain = of.Chain.uniform(CH, 3, tube_for(1e-2), GLY)
        out.append(
            Case(
                f"{n_seg} random steps (<= {dmax:g} s)",
                "switching inflow",
                "piecewise-constant inflow jumping between 5 rates",
                chain,
                of.Protocol.steps(steps),
                float(CH.volume(np.array(lam0)).sum()),
                steps_pumped(steps),
                kwargs={"initial_stretch": lam0},
            )
        )
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(5.0, 50.0, size=10000))
    t -= t[0]
    q = 2e-8 * np.sign(np.sin(t / 2e3)) + rng.normal(0.0, 5e-9, size=t.size)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))])

    def rec(tt, t=t, q=q, cum=cum):
        i = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, t.size - 2)
        dt = tt - t[i]
        return cum[i] + q[i] * dt + 0.5 * (q[i + 1] - q[i]) / (t[i + 1] - t[i]) * dt**2

    chain = of.Chain.uniform(CH, 2, tube_for(1.0), GLY)
    out.append(
        Case(
            "recorded noisy inflow, 1e4 samples",
            "switching inflow",
            "square wave + noise, linear between samples",
            chain,
            of.Protocol.from_recording(t, q),
            2 * float(CH.volume(5.0)),
            rec,
            kwargs={"initial_stretch": 5.0},
        )
    )
    steps = [(1e-7, 50.0), (-1e-7, 50.0)] * 400
    chain = of.Chain.uniform(CH, 5, tube_for(1e-4), GLY)
    out.append(
        Case(
            "square wave +-1e-7, 800 switches, stiff tubes",
            "switching inflow",
            "N = 5, R x 1e-4",
            chain,
            of.Protocol.steps(steps),
            5 * float(CH.volume(1.5)),
            steps_pumped(steps),
            kwargs={"initial_stretch": 1.5},
        )
    )
    return out


def cases_asymmetric() -> list[Case]:
    out = []
    variants = [
        ("c = (1, 0)", [of.Chamber(LAW, 0.01, 3e-4, c=1.0), CH], 2),
        ("c = (3, 0)", [of.Chamber(LAW, 0.01, 3e-4, c=3.0), CH], 2),
        ("c = (-0.9, 0)", [of.Chamber(LAW, 0.01, 3e-4, c=-0.9), CH], 1),
        ("c = (0, 0.3)", [CH, of.Chamber(LAW, 0.01, 3e-4, c=0.3)], 1),
        ("r0 = (1, 4) cm", [CH, of.Chamber(LAW, 0.04, 3e-4)], 2),
        ("r0 = (4, 1) cm", [of.Chamber(LAW, 0.04, 3e-4), CH], 1),
        ("d0 = (0.3, 0.03) mm", [CH, of.Chamber(LAW, 0.01, 3e-5)], 2),
    ]
    for name, chambers, first in variants:
        chain = of.Chain(chambers, tubes=tube_for(1.0), fluid=GLY)
        v0 = chain.volume0
        pa = [lp.p_a for lp in chain.limit_points]
        soft = int(np.argmin(pa))
        stiff = 1 - soft
        lp_s, lp_k = chain.limit_points[soft], chain.limit_points[stiff]
        p_soft = min(pa)
        lam_s = brentq(
            lambda x, c=chambers[soft], p=p_soft: float(c.pressure(x)) - 0.999 * p, lp_s.lam_b, 50.0
        )
        lam_k = brentq(
            lambda x, c=chambers[stiff], p=p_soft: float(c.pressure(x)) - 0.999 * p, 1.0, lp_k.lam_a
        )
        vin = 1.02 * (v0[soft] * lam_s**3 + v0[stiff] * lam_k**3) - v0.sum()
        steps = [(1e-9, vin / 1e-9), (0.0, 1e8)]
        end = ["0", "0"]
        end[2 - first] = "1"
        out.append(
            Case(
                f"asymmetric {name}",
                "asymmetric",
                "inflate until the softer chamber snapped, hold",
                chain,
                of.Protocol.steps(steps),
                float(v0.sum()),
                steps_pumped(steps),
                checks=[
                    chk_first_snap(first),
                    chk_end_state("".join(end)),
                    chk_equal_pressures(1e-6),
                ],
            )
        )
    chambers = [CH, CH, of.Chamber(LAW, 0.01, 3e-4, c=0.3), CH, CH]
    chain = of.Chain(chambers, tubes=tube_for(1.0), fluid=GLY)
    proto = of.Protocol.inflate_hold_deflate(chain)
    out.append(
        Case(
            "N = 5, stiff middle chamber (c = 0.3)",
            "asymmetric",
            "paper protocol family",
            chain,
            proto,
            float(chain.volume0.sum()),
            pieces_pumped(chain, proto, float(chain.volume0.sum())),
            checks=[chk_end_state("00000"), chk_first_snap(1)],
        )
    )
    return out


CATEGORIES = {
    "resistance": cases_resistance,
    "length": cases_length,
    "stretch": cases_stretch,
    "gent": cases_gent,
    "holds": cases_holds,
    "empty": cases_empty,
    "switching": cases_switching,
    "asymmetric": cases_asymmetric,
}


# ---------------------------------------------------------------------------- running
def run_case(case: Case) -> dict[str, Any]:
    row: dict[str, Any] = {
        "category": case.category,
        "case": case.name,
        "description": case.description,
        "n": case.chain.n,
        "expect": case.expect,
    }
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tr = simulate(case.chain, case.protocol, **case.kwargs)
        row["time"] = time.perf_counter() - t0
    except (IntegrationError, ValueError, MemoryError) as err:
        row["time"] = time.perf_counter() - t0
        name = type(err).__name__
        want = case.expect.startswith("raise:") and isinstance(
            err,
            {"IntegrationError": IntegrationError, "ChamberEmptied": ChamberEmptied}.get(
                case.expect[6:], ()
            ),
        )
        y = getattr(err, "y", None)
        physical = y is None or bool(np.all(np.isfinite(y)) and np.all(np.asarray(y) > 0))
        row["outcome"] = f"raised {name}"
        row["passed"] = bool(want and physical)
        expected = case.expect[6:] if case.expect.startswith("raise:") else "a normal run"
        row["checks"] = (
            f"expected {expected}: {'yes' if want else 'NO'}; "
            f"state at failure finite and > 0: {physical}; "
            f"message: {str(err)[:160]}"
        )
        return row
    except Exception as err:  # noqa: BLE001 - any other crash is a failed case
        row["time"] = time.perf_counter() - t0
        row["outcome"] = f"crashed {type(err).__name__}"
        row["passed"] = False
        row["checks"] = traceback.format_exc(limit=2).splitlines()[-1][:200]
        return row
    f = tr.frame
    n = tr.n
    v, lam, p = cols(f, "volume", n), cols(f, "stretch", n), cols(f, "pressure", n)
    t = f.time.to_numpy()
    d = {"t": t, "v": v, "lam": lam, "p": p}
    finite = bool(np.all(np.isfinite(v)) and np.all(np.isfinite(p)))
    if finite:
        gap = np.abs(v.sum(axis=1) - case.v_init - case.pumped(t))
        inv = float(np.max(gap) / np.max(v.sum(axis=1)))
        inv0 = float(np.max(gap) / case.v_init)
    else:
        inv = inv0 = math.nan
    results = []
    results.append(("finite", finite, ""))
    results.append(
        (
            "stretch > 0 and >= floor",
            bool(finite and lam.min() >= 1 - 1e-6),
            f"min {np.nanmin(lam):.6g}",
        )
    )
    results.append(
        (f"volume invariant < {INVARIANT_LIMIT:g}", bool(inv < INVARIANT_LIMIT), f"{inv:.2g}")
    )
    if case.expect == "ok|stop":
        pass  # both are right here: the run either ends or stops at the documented floor
    elif case.expect == "stop":
        results.append(
            (
                "stopped at the floor (expected)",
                tr.stopped is not None,
                str(tr.stopped.reason if tr.stopped else "not stopped"),
            )
        )
    elif case.expect.startswith("raise:"):
        results.append((f"raises {case.expect[6:]}", False, "returned normally"))
    elif tr.stopped is not None:
        results.append(("ran to the end", False, f"stopped at t = {tr.stopped.time:.4g} s"))
    for chk in case.checks:
        try:
            results.append(chk(tr, d))
        except Exception as err:  # noqa: BLE001
            results.append((getattr(chk, "__name__", "check"), False, f"error: {err}"))
    row.update(
        {
            "outcome": "stopped at floor" if tr.stopped is not None else "ok",
            "passed": all(ok for _, ok, _ in results),
            "invariant": inv,
            "invariant_v0": inv0,
            "sim_volume_error": tr.volume_error,
            "steps": tr.solver.n_steps,
            "rejected": tr.solver.n_rejected,
            "rtol": tr.tolerance.rtol,
            "t_end": tr.t_end,
            "min_stretch": float(np.nanmin(lam)),
            "max_stretch": float(np.nanmax(lam)),
            "n_states": len(tr.states()),
            "warnings": len(tr.warnings),
            "checks": "; ".join(
                f"{name}: {'ok' if ok else 'FAIL'}" + (f" ({val})" if val else "")
                for name, ok, val in results
            ),
            "solver": tr.solver.method,
        }
    )
    del caught
    return row


FIELDS = [
    "category",
    "case",
    "n",
    "description",
    "expect",
    "outcome",
    "passed",
    "invariant",
    "invariant_v0",
    "sim_volume_error",
    "time",
    "steps",
    "rejected",
    "rtol",
    "t_end",
    "min_stretch",
    "max_stretch",
    "n_states",
    "warnings",
    "solver",
    "checks",
]


def _f(v: Any, fmt: str = ".3g") -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else format(v, fmt)
    return "" if v is None else str(v)


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _f(r.get(k, ""), ".6g") for k in FIELDS})
    return buf.getvalue()


def markdown(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    n_pass = sum(bool(r.get("passed")) for r in rows)
    md = [
        "# Stability suite: ogdenfit's default solver on stiff and extreme chains",
        "",
        f"Generated by `benchmarks/stability_suite.py` on {meta['date']} ({meta['machine']}); "
        f"solver: {meta['solver']}. **{n_pass} of {len(rows)} cases pass.** Times are single "
        "runs of `ogdenfit.simulate` (setup, integration, event location, checks) on a "
        "shared 2-core machine. *Invariant* is computed here: max over the output frame of "
        "|sum V - (V(0) + integral of the inflow)|, divided by the largest total volume of "
        "the run (the CSV also has it divided by V(0)), the integral taken from the case's "
        f"own rates; limit {INVARIANT_LIMIT:g}. Every case also checks finite output and "
        "stretch >= the floor.",
        "",
    ]
    for cat in dict.fromkeys(r["category"] for r in rows):
        md += [
            f"## {cat}",
            "",
            "| case | outcome | pass | invariant | time | steps | rtol | checks |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            if r["category"] != cat:
                continue
            md.append(
                f"| {r['case']} | {r['outcome']} | {'yes' if r.get('passed') else '**NO**'}"
                f" | {_f(r.get('invariant', math.nan), '.1e')} | "
                f"{_f(r.get('time', math.nan), '.3g')} s | {_f(r.get('steps', ''))} | "
                f"{_f(r.get('rtol', math.nan), '.2g')} | "
                f"{str(r.get('checks', '')).replace('|', '/')} |"
            )
        md.append("")
    return "\n".join(md) + "\n"


def tiny_subset(cases: list[Case]) -> list[Case]:
    """The first case of each expected outcome, in order (``--tiny``)."""
    first: dict[str, Case] = {}
    for case in cases:
        first.setdefault(case.expect, case)
    return [c for c in cases if first[c.expect] is c]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--only", default="", help="comma-separated categories: " + ",".join(CATEGORIES)
    )
    ap.add_argument("--out", default=str(REPORTS / "stability_suite"))
    ap.add_argument("--tiny", action="store_true", help="a few cases per category, temp output")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    cats = [c for c in (args.only.split(",") if args.only else CATEGORIES) if c]
    if args.tiny:
        with tempfile.TemporaryDirectory() as tmp:
            return run(cats, Path(tmp) / "stability_suite", tiny=True)
    return run(cats, Path(args.out))


def run(cats: list[str], out: Path, tiny: bool = False) -> int:
    """Run the categories' cases (``tiny``: :func:`tiny_subset`), write ``out``.{csv,md,html}."""
    rows = []
    t_start = time.perf_counter()
    warm = simulate(of.Chain([CH, CH], tube_for(1.0), GLY), of.Protocol.steps([(1e-9, 1e3)]))
    for cat in cats:
        cases = CATEGORIES[cat]()
        for case in tiny_subset(cases) if tiny else cases:
            row = run_case(case)
            rows.append(row)
            logger.info(
                "%-12s %-45s %-18s pass=%-5s inv=%-8s t=%.3g s",
                cat,
                case.name,
                row["outcome"],
                row["passed"],
                _f(row.get("invariant", math.nan), ".1e"),
                row.get("time", math.nan),
            )
    import datetime
    import platform

    meta = {
        "date": datetime.date.today().isoformat(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}",
        "solver": warm.solver.method,  # the default's on a chain of power-sum laws
    }
    write_atomic(out.with_suffix(".csv"), to_csv(rows))
    md_text = markdown(rows, meta)
    write_atomic(out.with_suffix(".md"), md_text)
    write_atomic(out.with_suffix(".html"), html(md_text, None, "Stability suite"))
    n_pass = sum(bool(r.get("passed")) for r in rows)
    logger.info(
        "%d of %d cases pass; %.0f s; wrote %s.{csv,md,html}",
        n_pass,
        len(rows),
        time.perf_counter() - t_start,
        out,
    )
    return 0 if n_pass == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
