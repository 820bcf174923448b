"""How much tolerance does the state sequence really need? The margin of the default rtol rule.

``ogdenfit.simulate`` derives its default relative tolerance from the pressure lag the
viscous flow builds (``rtol = LAG_FRACTION * lag / p_A``, ``lag = q min_i R_i (N - i) / N``,
clipped to ``[RTOL_MIN, RTOL_MAX]``). This harness measures, case by case:

* the right state sequence: from a reference run (rodas4 at the tighter of 1e-10 and the
  default rule's rtol), checked against a second reference a factor sqrt(10) tighter (looser
  when the first took longer than ``SLOW_REF`` s);
* a sweep ``rtol = 1e-2, 3.2e-3, 1e-3, ...`` (factors of sqrt(10)) down to the default rtol,
  each run ``simulate(chain, protocol, rtol=r, min_stretch=0.5)`` (the floor 0.5 keeps long
  chains from stopping at the deflation floor); ``rtol_ok`` is the loosest rtol from which every
  tighter run (sweep, default and references) gives the reference's ``tr.states()``, and any
  wrong run looser than the loosest right one is a non-monotone miss;
* ``margin = rtol_ok / (lag / p_A)`` (the rule's ratio) and ``safety = rtol_ok / rtol_default``;
* in the reference run, the pressure lag that really decides each snap: when the snapping
  chamber reaches its fold, the *headroom* of its closest competitor (a chamber with the same
  bit: ``p_A,c - p_c`` when inflating, ``p_c - p_B,c`` when deflating) and the same difference
  a little earlier, against the formula's lag ``q R_j (N - j) / N``;
* candidate rules (the current formula, the formula divided by N, and the first tube's share
  ``q R_1 (N-1)/N``): the largest ``LAG_FRACTION`` that keeps ``rtol <= rtol_ok / 10`` on every
  case (with the current clip ``RTOL_MAX``), each rule's rtol checked by a run on every case,
  and the speed-up it buys on N2-design, N2-mild, N20-mild and N50-mild (interleaved repeats,
  medians);
* how the earlier work-precision sweep's judgement (labels on a 5001-point grid) compares with
  ``tr.states()`` on a few stiff runs.

A case whose reference run takes longer than ``SKIP_REF`` (60 s) is not swept (the reference
has been run by then).

Every case's runs are cached as JSON (``--cache``, default /tmp/lag_margin_cache), so a rerun
only redoes what is missing. Writes reports/lag_margin.{md,csv} (atomically).

Usage::

    python benchmarks/lag_margin.py                       # everything (~7 min, 1 core)
    python benchmarks/lag_margin.py --cases N2-mild,N5-stiff --no-timing
    python benchmarks/lag_margin.py --tiny    # TINY_CASES, one timing round, temporary files

``--tiny`` is a smoke run of every part (references, sweeps, rules, timing, the grid check) on
:data:`TINY_CASES`, with the cache and the report in a temporary directory; it exits 1 when a
case has no usable reference or its two references disagree. Only public API is used
(``of.simulate``, ``Trajectory``, :mod:`ogdenfit.simulation.tolerance`).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import logging
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _cases import (  # noqa: E402
    D0,
    PAPER_LAW,
    R0,
    TUBE_LENGTH,
    TUBE_RADIUS,
    chain_for,
    make_case,
    paper_fluid,
    paper_protocol,
)
from _report import write_atomic  # noqa: E402

import ogdenfit as of  # noqa: E402
from ogdenfit.simulation import tolerance as sim_mod  # noqa: E402
from ogdenfit.simulation.chain import Chain  # noqa: E402
from ogdenfit.simulation.protocol import Protocol  # noqa: E402

logger = logging.getLogger("lag_margin")

REPORTS = HERE.parent / "reports"
CACHE_VERSION = 4
#: version of the snap-lag measurement (recomputed from the reference when it changes)
SNAPS_VERSION = 2
SWEEP_TOP = 1e-2
SWEEP_STEP = 10**0.5
REF_RTOL = 1e-10
#: the rule studied: LAG_FRACTION = 1e-3 (the package's value when this harness was written);
#: the sweep goes down to its rtol and the speed-ups are against it, whatever the package's
#: LAG_FRACTION is now (its own default is run and reported as "default" too)
BASE_FRACTION = 1e-3
#: a reference slower than this (s) gets its second reference looser instead of tighter
SLOW_REF = 20.0
#: cases whose reference takes longer than this (s) are skipped
SKIP_REF = 60.0
MIN_STRETCH = 0.5
#: required safety factor: the rule's rtol must be at most rtol_ok / TARGET
TARGET = 10.0
SPEED_CASES = ("N2-design", "N2-mild", "N20-mild", "N50-mild")
#: the cases of ``--tiny``: two of the speed cases and one of the grid check's, each a second
TINY_CASES = ("N2-mild", "N2-design", "N2-stiff")
#: the mid tube: R / 1e2 of the paper's (radius x 10^(1/2))
MID_RADIUS = TUBE_RADIUS["mild"] * 10**0.5
RADIUS = {"mild": TUBE_RADIUS["mild"], "mid": MID_RADIUS, "stiff": TUBE_RADIUS["stiff"]}
R_FACTOR = {"mild": 1.0, "mid": 1e-2, "stiff": 1e-4}


# ---------------------------------------------------------------------------- cases
@dataclass(frozen=True)
class Spec:
    """One case: N chambers, a tube regime, a rate (None: DESIGN.md's protocol), chambers."""

    name: str
    group: str
    n: int
    regime: str  # mild | mid | stiff | design
    rate: float | None
    c: tuple[float, ...] | None = None
    r0: tuple[float, ...] | None = None
    note: str = ""

    def build(self) -> tuple[Chain, Protocol]:
        if self.regime == "design":
            case = make_case("N2-design", n_grid=2)
            return case.chain, case.protocol
        radius = RADIUS[self.regime]
        if self.c is None and self.r0 is None:
            chain = chain_for(self.n, "mild", radius=radius)
        else:
            cs = self.c or (0.0,) * self.n
            rs = self.r0 or (R0,) * self.n
            chambers = [
                of.Chamber(of.Ogden(**PAPER_LAW), r0=r, d0=D0, c=c)
                for c, r in zip(cs, rs, strict=True)
            ]
            chain = Chain(chambers, tubes=of.Tube(TUBE_LENGTH, radius), fluid=paper_fluid())
        if self.rate == 1e-9:
            proto = paper_protocol(chain)
        else:
            proto = Protocol.inflate_hold_deflate(chain, rate=self.rate)
        return chain, proto


def all_specs() -> list[Spec]:
    out: list[Spec] = []
    for regime in ("mild", "mid", "stiff"):
        for n in (2, 3, 5, 10, 20, 50):
            out.append(Spec(f"N{n}-{regime}", "N scan", n, regime, 1e-9))
    for regime in ("mild", "stiff"):
        for n in (2, 5):
            for rate, tag in ((3e-10, "3e-10"), (3e-9, "3e-9")):
                out.append(Spec(f"N{n}-{regime}-q{tag}", "rate", n, regime, rate))
    out.append(Spec("N2-design", "design", 2, "design", None, note="DESIGN.md's fast protocol"))
    for regime in ("mild", "stiff"):
        out.append(
            Spec(
                f"N3-{regime}-c2+0.3",
                "asymmetric",
                3,
                regime,
                1e-9,
                c=(0.0, 0.3, 0.0),
                note="c = 0.3 on chamber 2 (stiffer)",
            )
        )
        out.append(
            Spec(
                f"N3-{regime}-c3-0.1",
                "asymmetric",
                3,
                regime,
                1e-9,
                c=(0.0, 0.0, -0.1),
                note="c = -0.1 on the last chamber (softer)",
            )
        )
        out.append(
            Spec(
                f"N5-{regime}-c5-0.1",
                "asymmetric",
                5,
                regime,
                1e-9,
                c=(0.0, 0.0, 0.0, 0.0, -0.1),
                note="c = -0.1 on the last chamber (softer)",
            )
        )
        out.append(
            Spec(
                f"N3-{regime}-r0",
                "asymmetric",
                3,
                regime,
                1e-9,
                r0=(0.010, 0.011, 0.009),
                note="r0 = 10, 11, 9 mm",
            )
        )
        out.append(
            Spec(
                f"N5-{regime}-r0grad",
                "asymmetric",
                5,
                regime,
                1e-9,
                r0=(0.0100, 0.0101, 0.0102, 0.0103, 0.0104),
                note="r0 = 10.0 .. 10.4 mm (1 % steps: p_A falls ~1 % per chamber downstream)",
            )
        )
    return out


# ---------------------------------------------------------------------------- runs
@dataclass
class Run:
    """One ``simulate()`` call."""

    role: str  # sweep | default | ref | ref2 | rule:<name>
    rtol: float
    outcome: str  # right | wrong | error | stopped (set once the reference is known)
    states: list[str] | None
    steps: int = 0
    rejected: int = 0
    wall: float = 0.0  # whole simulate() call, s
    wall_solver: float = 0.0  # integration only, s
    n_warnings: int = 0
    message: str = ""
    transitions: list[list[Any]] | None = None  # [time, chamber, rising, kind]


def run_once(chain: Chain, proto: Protocol, rtol: float | None, role: str) -> tuple[Run, Any]:
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            tr = of.simulate(chain, proto, rtol=rtol, min_stretch=MIN_STRETCH)
        except Exception as exc:  # a loose tolerance may fail: that is an outcome to record
            wall = time.perf_counter() - t0
            msg = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:240]
            return Run(role, float(rtol or math.nan), "error", None, wall=wall, message=msg), None
    wall = time.perf_counter() - t0
    outcome = "stopped" if tr.stopped is not None else "pending"
    run = Run(
        role,
        float(tr.tolerance.rtol),
        outcome,
        list(tr.states()),
        int(tr.solver.n_steps),
        int(tr.solver.n_rejected),
        wall,
        float(tr.solver.wall_time),
        len(tr.warnings),
        "" if tr.stopped is None else f"stopped at t = {tr.stopped.time:.4g} s",
        [
            [float(x["time"]), int(x["chamber"]), "rose" in x["crossing"], x["kind"]]
            for x in tr.transitions().to_dict("records")
        ],
    )
    return run, tr


def base_rtol(ratio: float) -> float:
    """The studied rule's rtol: ``BASE_FRACTION * ratio`` with the package's clip."""
    return float(min(sim_mod.RTOL_MAX, max(sim_mod.RTOL_MIN, BASE_FRACTION * ratio)))


def sweep_rtols(rtol_bottom: float) -> list[float]:
    out = []
    k = 0
    while True:
        r = SWEEP_TOP / SWEEP_STEP**k
        if r < rtol_bottom * (1 + 1e-9):
            break
        out.append(float(f"{r:.3g}"))
        k += 1
    return out


# ---------------------------------------------------------------------------- snap lags
def snap_lags(tr: Any) -> list[dict[str, Any]]:
    """The deciding lag of every snap in a (reference) trajectory (one record per transition;
    continuous ones, crossings that are not at a fold and snaps without a competitor have
    ``competitor = None``).

    For a snap of chamber j (its fold reached at ``t_s``), the competitors are the chambers
    with j's bit just before; the closest one (smallest headroom ``p_A,c - p_c`` when rising,
    ``p_c - p_B,c`` when falling) is recorded with that headroom at ``t_s`` (``dp_fold``, Pa),
    the difference of the two headrooms at ``t_s - 1e-3 (t_s - t_prev)`` (``dp_before``), its
    relative stretch headroom at ``t_s`` (``dlam_fold``) and the formula's lag for the tube
    after j, ``|q| R_j (N - j) / N`` (``formula``, Pa; ``nan`` for j = N).
    """
    chain = tr.chain
    n = chain.n
    lps = chain.limit_points
    p_a = np.array([lp.p_a for lp in lps])
    p_b = np.array([lp.p_b for lp in lps])
    lam_a = np.array([lp.lam_a for lp in lps])
    lam_b = np.array([lp.lam_b for lp in lps])
    res = chain.resistances
    trans = tr.transitions()
    out = []
    t_prev = 0.0
    for row in trans.to_dict("records"):
        t_s = float(row["time"])
        j = int(row["chamber"]) - 1
        before = row["from"]
        bits = [int(before[n - 1 - i]) for i in range(n)]
        cand = [i for i in range(n) if i != j and bits[i] == bits[j]]
        rising = "rose" in row["crossing"]
        rec: dict[str, Any] = {
            "time": t_s,
            "chamber": j + 1,
            "rising": rising,
            "kind": row["kind"],
            "crossing": row["crossing"],
            "q": float(abs(tr.inflow_at([t_s])[0])),
        }
        # a snap over a fold: up past lam_A or down below lam_B (a chamber falling back below
        # lam_A, or rising past lam_B, is no competition at a fold)
        at_fold = ("lam_a" in row["crossing"]) == rising
        if not cand or row["kind"] != "snap" or not at_fold:
            rec["competitor"] = None
            out.append(rec)
            t_prev = t_s
            continue
        t_q = t_s - 1e-3 * (t_s - t_prev)
        f = tr.at(np.array([t_q, t_s]))
        p = f[[f"pressure_{i + 1}" for i in range(n)]].to_numpy()
        lam = f[[f"stretch_{i + 1}" for i in range(n)]].to_numpy()
        head = (p_a - p) if rising else (p - p_b)
        c = min(cand, key=lambda i: head[1, i])
        lam_f = lam_a if rising else lam_b
        rec.update(
            competitor=c + 1,
            dp_fold=float(head[1, c] - head[1, j]),
            dp_before=float(head[0, c] - head[0, j]),
            dlam_fold=float(abs(lam_f[c] - lam[1, c]) / lam_f[c]),
            p_fold=float(p_a[j] if rising else p_b[j]),
            formula=float(rec["q"] * res[j] * (n - 1 - j) / n) if j < n - 1 else math.nan,
            qr=float(rec["q"] * res[min(j, n - 2)]),
        )
        out.append(rec)
        t_prev = t_s
    return out


# ---------------------------------------------------------------------------- per case
@dataclass
class CaseResult:
    spec: dict[str, Any]
    git: str
    lag: float = math.nan
    p_ref: float = math.nan
    ratio: float = math.nan
    rtol_default: float = math.nan
    rtol_base: float = math.nan
    lag_fraction: float = math.nan
    skipped: str = ""
    runs: list[dict[str, Any]] = field(default_factory=list)
    snaps: list[dict[str, Any]] = field(default_factory=list)
    ref_states: list[str] | None = None
    refs_agree: bool | None = None
    ref_role: str = "ref"
    snaps_version: int = 0


def src_dirty() -> str:
    """' (src/ modified in the working tree)' when git sees uncommitted changes under src/."""
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--", "src"],
            cwd=HERE.parent,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""
    return " (src/ had uncommitted changes)" if out else ""


def lf_note(results: dict[str, CaseResult]) -> str:
    vals = sorted({r.lag_fraction for r in results.values() if math.isfinite(r.lag_fraction)})
    return (
        "every case at " + ", ".join(f"{v:g}" for v in vals)
        if len(vals) <= 1
        else ("MIXED: " + ", ".join(f"{v:g}" for v in vals))
    )


def git_rev() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=HERE,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


class Cache:
    def __init__(self, root: Path):
        self.root = root
        root.mkdir(parents=True, exist_ok=True)

    def path(self, name: str) -> Path:
        return self.root / f"{name}.json"

    def load(self, spec: Spec) -> CaseResult | None:
        p = self.path(spec.name)
        if not p.exists():
            return None
        d = json.loads(p.read_text())
        if d.get("version") != CACHE_VERSION or d["result"]["spec"] != _spec_dict(spec):
            return None
        return CaseResult(**d["result"])

    def save(self, res: CaseResult) -> None:
        data = json.dumps({"version": CACHE_VERSION, "result": asdict(res)}, indent=1)
        write_atomic(self.path(res.spec["name"]), data)


def _spec_dict(spec: Spec) -> dict[str, Any]:
    return json.loads(json.dumps(asdict(spec)))


def _find(res: CaseResult, role: str, rtol: float | None = None) -> dict[str, Any] | None:
    for r in res.runs:
        if r["role"] == role and (rtol is None or math.isclose(r["rtol"], rtol, rel_tol=1e-6)):
            return r
    return None


def measure_case(spec: Spec, cache: Cache) -> CaseResult:
    res = cache.load(spec)
    if res is not None and (
        res.skipped or (res.refs_agree is not None and res.snaps_version == SNAPS_VERSION)
    ):
        return res
    chain, proto = spec.build()
    tol = sim_mod.default_tolerance(chain, proto)
    if res is None:
        res = CaseResult(_spec_dict(spec), git_rev())
    res.lag, res.p_ref = float(tol.lag), float(tol.peak_pressure)
    res.ratio, res.rtol_default = res.lag / res.p_ref, float(tol.rtol)
    res.rtol_base = base_rtol(res.ratio)
    res.lag_fraction = float(sim_mod.LAG_FRACTION)

    def ensure(role: str, rtol: float | None) -> tuple[dict[str, Any], Any]:
        got = _find(res, role, rtol)
        if got is not None:
            return got, None
        run, tr = run_once(chain, proto, rtol, role)
        d = asdict(run)
        res.runs.append(d)
        cache.save(res)
        logger.info(
            "%s %s rtol %.3g: %s, %d steps, %.3g s",
            spec.name,
            role,
            run.rtol,
            run.outcome,
            run.steps,
            run.wall,
        )
        return d, tr

    # reference: the tighter of REF_RTOL and the default rule's rtol (then: the default run)
    ref_rtol = float(f"{min(REF_RTOL, res.rtol_base):.3g}")
    ref_role = "ref"
    ref, tr = ensure(ref_role, None if ref_role == "default" else ref_rtol)
    if ref["states"] is None or ref["outcome"] == "stopped":
        res.skipped = f"reference failed: {ref['message']}"
        cache.save(res)
        return res
    if ref["wall"] > SKIP_REF:
        res.skipped = f"reference took {ref['wall']:.0f} s (> {SKIP_REF:.0f} s)"
        cache.save(res)
        return res
    if not res.snaps or res.snaps_version != SNAPS_VERSION:
        if tr is None:  # cached reference without its trajectory: rerun it
            _, tr = run_once(chain, proto, ref_rtol, ref_role)
        res.snaps = snap_lags(tr)
        res.snaps_version = SNAPS_VERSION
        cache.save(res)
    del tr
    res.ref_states = ref["states"]
    res.ref_role = ref_role
    ref2_rtol = ref_rtol * SWEEP_STEP if ref["wall"] > SLOW_REF else ref_rtol / SWEEP_STEP
    ref2, _ = ensure("ref2", float(f"{ref2_rtol:.3g}"))
    ensure("default", None)
    for r in sweep_rtols(res.rtol_base):
        ensure("sweep", r)
    for d in res.runs:
        d["outcome"] = _judge(d, res.ref_states)
    res.refs_agree = ref2["states"] == res.ref_states
    cache.save(res)
    return res


def deviation(run: dict[str, Any], ref: dict[str, Any], snaps: list[dict]) -> dict | None:
    """Where a run first leaves the reference, and the reference snap that was decided wrong.

    ``kind``: ``extra`` (the reference's state sequence is a subsequence of the run's:
    spurious excursions on top of it) or ``different``. The first transition that does not
    match the reference's (same chamber and direction, time within half the gap to the
    reference's neighbouring transitions) happens at ``t_dev`` (the earlier of the two); the
    deciding snap is the reference's last snap with a competitor up to ``t_dev`` (plus that
    slack): ``index`` into ``snaps``, its ``chamber`` and direction.
    """
    states, ref_states = run["states"], ref["states"]
    if states is None or states == ref_states:
        return None
    it = iter(states)
    kind = "extra" if all(x in it for x in ref_states) else "different"
    rt, tt = ref["transitions"], run["transitions"]
    times = [x[0] for x in rt]
    t_dev, slack = math.inf, 0.0
    for k in range(max(len(rt), len(tt))):
        gaps = (
            [abs(times[k] - times[m]) for m in (k - 1, k + 1) if 0 <= m < len(rt)]
            if k < len(rt)
            else []
        )
        tol = 0.5 * min(gaps) if gaps else math.inf
        if k >= len(rt) or k >= len(tt):
            t_dev = (tt if k < len(tt) else rt)[k][0]
            slack = tol if math.isfinite(tol) else 0.0
            break
        a, b = rt[k], tt[k]
        if a[1] != b[1] or a[2] != b[2] or abs(a[0] - b[0]) > tol:
            t_dev, slack = min(a[0], b[0]), tol
            break
    idx = None
    for m, x in enumerate(snaps):
        if x.get("competitor") and x["time"] <= t_dev + slack:
            idx = m
    out = {"kind": kind, "t_dev": t_dev, "index": idx, "chamber": None, "rising": None}
    if idx is not None:
        out.update(chamber=snaps[idx]["chamber"], rising=snaps[idx]["rising"])
    return out


def _judge(run: dict[str, Any], ref_states: list[str] | None) -> str:
    if run["states"] is None:
        return "error"
    if run["message"].startswith("stopped"):
        return "stopped"
    return "right" if run["states"] == ref_states else "wrong"


# ---------------------------------------------------------------------------- analysis
@dataclass
class Summary:
    name: str
    group: str
    n: int
    regime: str
    rate: str
    note: str
    ratio: float
    rtol_default: float
    rtol_ok: float
    ok_is_bound: bool  # every run right up to the sweep's top
    wrong: list[float]
    nonmonotone: list[float]
    margin: float
    safety: float
    steps_default: int
    wall_default: float
    steps_ok: int
    wall_ok: float
    refs_agree: bool
    n_states: int
    real_min: float  # smallest deciding headroom over the snaps, Pa
    real_min_in: float
    real_min_out: float
    real_ratio: float  # real_min / p_A
    real_over_formula: float  # real_min / lag (the rule's)
    dlam_min: float
    skipped: str = ""
    #: the tightest wrong run: kind of miss, warned or silent, the reference snap it got wrong
    miss: str = ""
    #: deciding headroom of that snap / p_A, and rtol_ok against it
    miss_ratio: float = math.nan
    margin_real: float = math.nan
    #: wrong runs without any plausibility warning
    n_silent: int = 0


def summarise(res: CaseResult) -> Summary:
    s = res.spec
    rate = "design" if s["rate"] is None else f"{s['rate']:.0e}"
    base = dict(
        name=s["name"],
        group=s["group"],
        n=s["n"],
        regime=s["regime"],
        rate=rate,
        note=s["note"],
        ratio=res.ratio,
        rtol_default=res.rtol_default,
    )
    if res.skipped:
        nan = math.nan
        return Summary(
            **base,
            rtol_ok=nan,
            ok_is_bound=False,
            wrong=[],
            nonmonotone=[],
            margin=nan,
            safety=nan,
            steps_default=0,
            wall_default=nan,
            steps_ok=0,
            wall_ok=nan,
            refs_agree=False,
            n_states=0,
            real_min=nan,
            real_min_in=nan,
            real_min_out=nan,
            real_ratio=nan,
            real_over_formula=nan,
            dlam_min=nan,
            skipped=res.skipped,
        )
    runs = sorted(
        (r for r in res.runs if r["role"] in ("sweep", "default", "ref", "ref2")),
        key=lambda r: r["rtol"],
    )
    rtol_ok = math.nan
    ok_run = None
    for r in runs:  # tightest first
        if r["outcome"] != "right":
            break
        rtol_ok, ok_run = r["rtol"], r
    wrong = sorted({r["rtol"] for r in runs if r["outcome"] != "right"}, reverse=True)
    loosest_right = max((r["rtol"] for r in runs if r["outcome"] == "right"), default=math.nan)
    nonmono = [w for w in wrong if w < loosest_right]
    default = _find(res, "default")
    snaps = [x for x in res.snaps if x.get("competitor")]
    dps = [x["dp_fold"] for x in snaps]
    dps_in = [x["dp_fold"] for x in snaps if x["rising"]]
    dps_out = [x["dp_fold"] for x in snaps if not x["rising"]]
    real_min = min(dps, default=math.nan)
    if any(d <= 0 for d in dps):
        logger.warning("%s: a competitor with negative headroom at a fold", s["name"])
    bad = [r for r in runs if r["outcome"] != "right"]
    n_silent = sum(1 for r in bad if r["states"] is not None and r["n_warnings"] == 0)
    miss, miss_ratio = "", math.nan
    if bad:
        tight = min(bad, key=lambda r: r["rtol"])
        ref_run = _find(res, res.ref_role)
        warned = "warned" if tight["n_warnings"] else "silent"
        dev = deviation(tight, ref_run, res.snaps) if tight["states"] is not None else None
        if tight["outcome"] in ("error", "stopped"):
            miss = f"{tight['outcome']}"
        elif dev is None or dev["index"] is None:
            miss = f"{dev['kind'] if dev else '?'}, {warned}"
        else:
            x = res.snaps[dev["index"]]
            arrow = "up" if x["rising"] else "down"
            miss = f"{dev['kind']}, {warned}, snap {x['chamber']} {arrow} vs {x['competitor']}"
            miss_ratio = x["dp_fold"] / res.p_ref
    return Summary(
        **base,
        miss=miss,
        miss_ratio=miss_ratio,
        margin_real=rtol_ok / miss_ratio,
        n_silent=n_silent,
        rtol_ok=rtol_ok,
        ok_is_bound=bool(ok_run is not None and rtol_ok >= SWEEP_TOP * (1 - 1e-9)),
        wrong=wrong,
        nonmonotone=nonmono,
        margin=rtol_ok / res.ratio,
        safety=rtol_ok / res.rtol_default,
        steps_default=default["steps"],
        wall_default=default["wall"],
        steps_ok=ok_run["steps"] if ok_run else 0,
        wall_ok=ok_run["wall"] if ok_run else math.nan,
        refs_agree=bool(res.refs_agree),
        n_states=len(res.ref_states or []),
        real_min=real_min,
        real_min_in=min(dps_in, default=math.nan),
        real_min_out=min(dps_out, default=math.nan),
        real_ratio=real_min / res.p_ref,
        real_over_formula=real_min / res.lag,
        dlam_min=min((x["dlam_fold"] for x in snaps), default=math.nan),
    )


@dataclass(frozen=True)
class Rule:
    """A default-rtol rule: ``clip(fraction * ratio_rule)``, ``ratio_rule`` a lag / p_A.

    ``scale`` turns the current formula's ratio into the rule's: ``"1"`` (the current
    ``q min R_i (N-i)/N``), ``"1/N"`` (that divided by N) or ``"N-1"`` (for identical tubes,
    as in every case here, ``q R_1 (N-1)/N``: the first tube's share, which carries the
    competition of the first snap when all chambers inflate together).
    """

    name: str
    label: str
    scale: str

    def ratio(self, s: Summary) -> float:
        factor = {"1": 1.0, "1/N": 1.0 / s.n, "N-1": float(s.n - 1)}[self.scale]
        return s.ratio * factor

    def rtol(self, s: Summary, fraction: float) -> float:
        raw = fraction * self.ratio(s)
        return float(min(sim_mod.RTOL_MAX, max(sim_mod.RTOL_MIN, raw)))

    def fraction_max(self, sums: list[Summary]) -> tuple[float, str]:
        """Largest fraction with ``rtol <= rtol_ok / TARGET`` on every case (with the clip)."""
        best, who = math.inf, ""
        for s in sums:
            if s.skipped or not math.isfinite(s.rtol_ok):
                continue
            cap = s.rtol_ok / TARGET
            if cap >= sim_mod.RTOL_MAX:
                continue  # the clip already keeps this case safe
            f = cap / self.ratio(s)
            if f < best:
                best, who = f, s.name
        return best, who


RULES = (
    Rule("current", "q min R_i (N-i)/N (current formula)", "1"),
    Rule("over_n", "q min R_i (N-i)/N / N (formula / N)", "1/N"),
    Rule("first_tube", "q R_1 (N-1)/N (first tube's share)", "N-1"),
)


def nice_floor(x: float) -> float:
    """Largest of 1, 2, 5 x 10^k not above x."""
    if not math.isfinite(x):
        return 1.0
    k = math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * 10**k <= x * (1 + 1e-12):
            return float(m * 10**k)
    return float(10 ** (k - 1) * 5)


def validate_rule(spec: Spec, res: CaseResult, rtol: float, cache: Cache, tag: str) -> dict:
    role = f"rule:{tag}"
    got = _find(res, role, rtol)
    if got is None:
        chain, proto = spec.build()
        run, _ = run_once(chain, proto, rtol, role)
        got = asdict(run)
        got["outcome"] = _judge(got, res.ref_states)
        res.runs.append(got)
        cache.save(res)
        logger.info(
            "%s %s rtol %.3g: %s, %d steps", spec.name, role, rtol, got["outcome"], got["steps"]
        )
    return got


def time_interleaved(spec: Spec, rtols: list[float | None], repeats: int) -> list[dict]:
    """Whole simulate() calls, alternating between the rtols, ``repeats`` rounds; medians."""
    chain, proto = spec.build()
    walls: list[list[float]] = [[] for _ in rtols]
    steps = [0] * len(rtols)
    states: list[list[str] | None] = [None] * len(rtols)
    for k, r in enumerate(rtols):  # warm-up (compiled kernel loaded) and counters
        run, _ = run_once(chain, proto, r, "timing")
        steps[k], states[k] = run.steps, run.states
    for _ in range(repeats):
        for k, r in enumerate(rtols):
            run, _ = run_once(chain, proto, r, "timing")
            walls[k].append(run.wall)
    return [
        {
            "rtol": r,
            "steps": steps[k],
            "wall": statistics.median(walls[k]),
            "wall_min": min(walls[k]),
            "states": states[k],
        }
        for k, r in enumerate(rtols)
    ]


# ---------------------------------------------------------------------------- report
def _g(x: float, fmt: str = ".2g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, fmt)


def _ms(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x * 1e3:.3g} ms" if x < 1 else f"{x:.3g} s"


CSV_FIELDS = (
    "name",
    "group",
    "n",
    "regime",
    "rate",
    "note",
    "ratio",
    "rtol_default",
    "rtol_ok",
    "ok_is_bound",
    "margin",
    "safety",
    "wrong",
    "nonmonotone",
    "steps_default",
    "wall_default",
    "steps_ok",
    "wall_ok",
    "refs_agree",
    "n_states",
    "real_min",
    "real_min_in",
    "real_min_out",
    "real_ratio",
    "real_over_formula",
    "dlam_min",
    "miss",
    "miss_ratio",
    "margin_real",
    "n_silent",
    "skipped",
)


def write_csv(sums: list[Summary], path: Path) -> None:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(CSV_FIELDS)
    for s in sums:
        d = asdict(s)
        row = []
        for k in CSV_FIELDS:
            v = d[k]
            if isinstance(v, list):
                v = ";".join(f"{x:.3g}" for x in v)
            elif isinstance(v, float):
                v = f"{v:.6g}"
            row.append(v)
        w.writerow(row)
    write_atomic(path, buf.getvalue())


def scaling_fit(sums: list[Summary], results: dict[str, CaseResult], regime: str) -> dict:
    """log-log slope in N of the smallest deciding inflation headroom / (q R)."""
    xs, ys, rows = [], [], []
    for s in sums:
        if s.group != "N scan" or s.regime != regime or s.skipped:
            continue
        snaps = [x for x in results[s.name].snaps if x.get("competitor") and x["rising"]]
        if not snaps:
            continue
        share = min(x["dp_fold"] / x["qr"] for x in snaps)
        last = [x for x in snaps if x["chamber"] == s.n - 1]
        last_share = last[0]["dp_fold"] / last[0]["qr"] if last else math.nan
        early = min(x["dp_before"] / x["qr"] for x in snaps)
        xs.append(math.log(s.n))
        ys.append(math.log(share))
        rows.append((s.n, share, last_share, early, share * s.n))
    slope = float(np.polyfit(xs, ys, 1)[0]) if len(xs) >= 2 else math.nan
    big = [(x, y) for x, y in zip(xs, ys, strict=True) if x >= math.log(5)]
    slope5 = float(np.polyfit(*zip(*big, strict=True), 1)[0]) if len(big) >= 2 else math.nan
    return {"rows": rows, "slope": slope, "slope5": slope5}


GRID_CHECK = (("N2-stiff", (1e-4, 1e-5)), ("N5-stiff", (1e-4, 1e-5)), ("N20-stiff", (1e-5,)))


def grid_check(results: dict[str, CaseResult]) -> list[dict[str, Any]]:
    """The earlier work-precision sweep judged a run by labels on a 5001-point time grid
    (``_cases.sequence``); ``tr.states()`` comes from event location. Both on a few runs."""
    from _cases import sequence

    rows = []
    for name, rtols in GRID_CHECK:
        if name not in results or results[name].ref_states is None:
            continue
        case = make_case(name)
        for r in rtols:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                tr = of.simulate(case.chain, case.protocol, rtol=r, min_stretch=MIN_STRETCH)
            grid = case.grid[case.grid <= tr.t_end]
            lam = case.chain.stretch(tr.volumes_at(grid))
            gs = list(sequence(lam, case.lam_a, case.lam_b))
            ref = results[name].ref_states
            rows.append(
                dict(
                    case=name,
                    rtol=r,
                    grid_right=gs == ref,
                    grid_n=len(gs),
                    events_right=list(tr.states()) == ref,
                    events_n=len(tr.states()),
                    ref_n=len(ref),
                )
            )
    return rows


def wrong_totals(results: dict[str, CaseResult]) -> dict[str, Any]:
    """Every wrong run of the sweeps (incl. default and references): kinds, warned or not,
    and where the tightest miss of each case happened (first inflation snap or later)."""
    tot = {
        "runs": 0,
        "wrong": 0,
        "extra": 0,
        "different": 0,
        "error": 0,
        "stopped": 0,
        "silent": [],
        "first_snap": [],
        "later_snap": [],
        "deflation": [],
    }
    for name, res in results.items():
        if res.skipped:
            continue
        ref = _find(res, res.ref_role)
        runs = [r for r in res.runs if r["role"] in ("sweep", "default", "ref", "ref2")]
        tot["runs"] += len(runs)
        bad = [r for r in runs if r["outcome"] != "right"]
        for r in bad:
            tot["wrong"] += 1
            if r["outcome"] in ("error", "stopped"):
                tot[r["outcome"]] += 1
                continue
            dev = deviation(r, ref, res.snaps)
            tot[dev["kind"]] += 1
            if r["n_warnings"] == 0:
                tot["silent"].append(f"{name} at {r['rtol']:.2g} ({dev['kind']})")
        if bad:
            tight = min(bad, key=lambda r: r["rtol"])
            dev = deviation(tight, ref, res.snaps) if tight["states"] else None
            if dev and dev["index"] is not None:
                x = res.snaps[dev["index"]]
                first_up = next(
                    (m for m, y in enumerate(res.snaps) if y.get("competitor") and y["rising"]),
                    None,
                )
                key = (
                    ("first_snap" if dev["index"] == first_up else "later_snap")
                    if x["rising"]
                    else "deflation"
                )
                tot[key].append(name)
    return tot


def findings(sums: list[Summary], results: dict[str, CaseResult], rules: list[dict]) -> list[str]:
    """Factual summary lines computed from the measurements."""
    lines = []
    ok = [s for s in sums if not s.skipped and math.isfinite(s.rtol_ok)]
    exact = [s for s in ok if not s.ok_is_bound]
    for regime in ("mild", "mid", "stiff"):
        row = [s for s in ok if s.group == "N scan" and s.regime == regime]
        if row:
            lines.append(
                f"Margin rtol_ok / ratio of the current rule, {regime} tubes, N = "
                + ", ".join(str(s.n) for s in row)
                + ": "
                + ", ".join(("≥" if s.ok_is_bound else "") + f"{s.margin:.3g}" for s in row)
                + "; rtol_ok: "
                + ", ".join(("≥" if s.ok_is_bound else "") + f"{s.rtol_ok:.2g}" for s in row)
                + "."
            )
    elig = [s for s in exact if s.rtol_ok / TARGET < sim_mod.RTOL_MAX]
    if exact:
        lo = min(exact, key=lambda s: s.margin)
        lo_e = min(elig, key=lambda s: s.margin) if elig else None
        n_def = sum(1 for s in ok if _find(results[s.name], "default")["outcome"] == "right")
        lines.append(
            f"Smallest margin of the current rule: {lo.margin:.3g} ({lo.name}; rtol_ok "
            f"{lo.rtol_ok:.2g} against ratio {lo.ratio:.2g}); "
            f"{sum(1 for s in exact if s.margin < TARGET)} of {len(exact)} cases with a measured "
            f"rtol_ok have a margin below {TARGET:g}, but only those whose rtol_ok / {TARGET:g} "
            f"is below the clip {sim_mod.RTOL_MAX:g} can be put at risk by f ({len(elig)} "
            "cases; smallest margin among them "
            + (f"{lo_e.margin:.3g}, {lo_e.name}" if lo_e else "-")
            + f"). The package's default (LAG_FRACTION = {sim_mod.LAG_FRACTION:g}) was right on "
            f"{n_def} of {len(ok)} cases; smallest safety rtol_ok / default: "
            f"{min(s.safety for s in exact):.3g}."
        )
    for r in rules:
        rule = Rule(r["name"], "", _scale_of(r["name"]))
        ratios = [s.rtol_ok / rule.ratio(s) for s in elig]
        rs = [s.rtol_ok / rule.ratio(s) for s in elig if s.group != "asymmetric"]
        sym = f"{min(rs):.3g} .. {max(rs):.3g}, {max(rs) / min(rs):.3g}x" if rs else "-"
        if ratios:
            lines.append(
                f"rtol_ok / (rule's lag / p_A) for '{r['label']}' over the {len(elig)} cases "
                f"whose rtol_ok / {TARGET:g} is below the clip {sim_mod.RTOL_MAX:g} (the only "
                f"ones a rule can get wrong): {min(ratios):.3g} .. {max(ratios):.3g} (spread "
                f"{max(ratios) / min(ratios):.3g}x; identical chambers only: {sym}); largest f "
                f"with safety >= {TARGET:g}: {r['f_max']:.3g} (binding: {r['binding']})."
            )
    return lines


def _scale_of(name: str) -> str:
    return next(r.scale for r in RULES if r.name == name)


def report(
    sums: list[Summary],
    results: dict[str, CaseResult],
    rules: list[dict[str, Any]],
    timing: list[dict[str, Any]],
    elapsed: float,
    grid_rows: list[dict[str, Any]] | None = None,
) -> str:
    out: list[str] = []
    a = out.append
    tot = wrong_totals(results)
    a("# Tolerance margin of the default rtol rule (`benchmarks/lag_margin.py`)")
    a("")
    a(
        f"Generated on {time.strftime('%Y-%m-%d')} at commit {git_rev()}{src_dirty()} "
        f"(ogdenfit `LAG_FRACTION = {sim_mod.LAG_FRACTION:g}` when the cases were run: "
        f"{lf_note(results)}; clip [{sim_mod.RTOL_MIN:g}, {sim_mod.RTOL_MAX:g}]); "
        f"{len(sums)} cases; this run took {elapsed / 60:.1f} min (cached cases cost nothing). "
        f"The sweep and the speed-ups are against the rule at f = {BASE_FRACTION:g} "
        "whatever the package's value; 'default' is the package's own default run. Machine: 2 "
        "shared cores; the single-run walls in the table are noisy (compare steps); the "
        "speed-up table uses interleaved medians."
    )
    a("")
    a(
        "Every run: `ogdenfit.simulate(chain, protocol, rtol=r, min_stretch=0.5)` (rodas4, "
        "compiled kernel). **ratio** = the rule's `lag / p_A` (lag = q min R_i (N-i)/N); "
        "**default** = the package's default rtol (`rtol=None`, LAG_FRACTION = "
        f"{sim_mod.LAG_FRACTION:g}); **rtol_ok** = the loosest rtol from which every tighter "
        f"run (sweep 1e-2, 3.2e-3, ... down to the rule's rtol at f = {BASE_FRACTION:g}, the "
        "default and both references: rodas4 at the tighter of 1e-10 and that rtol, and a "
        "factor sqrt(10) tighter, or looser when the first took over "
        f"{SLOW_REF:g} s) gives the reference's state sequence ('>=' : right already at the "
        "sweep's top 1e-2); "
        "**margin** = rtol_ok / ratio; **safety** = rtol_ok / default; **wrong** = rtols whose "
        "run gave another sequence, failed or stopped (non-monotone ones, looser than a right "
        "run, in bold); **real** = the smallest deciding headroom over the reference's snaps "
        "(see below), as a fraction of the rule's lag."
    )
    a("")
    a(
        "| case | N | ratio | default | rtol_ok | margin | safety | wrong rtols | steps default"
        " / ok | wall default / ok | real / lag | first miss (tightest wrong run) | "
        "margin vs real | refs |"
    )
    a("|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---|---:|---|")
    for s in sums:
        if s.skipped:
            a(
                f"| {s.name} | {s.n} | {_g(s.ratio)} | {_g(s.rtol_default)} | skipped: "
                f"{s.skipped} | | | | | | | | | |"
            )
            continue
        ge = ">= " if s.ok_is_bound else ""
        wr = (
            ", ".join((f"**{w:.2g}**" if w in s.nonmonotone else f"{w:.2g}") for w in s.wrong)
            or "none"
        )
        a(
            f"| {s.name} | {s.n} | {_g(s.ratio)} | {_g(s.rtol_default)} | {ge}{_g(s.rtol_ok)} "
            f"| {ge}{_g(s.margin, '.3g')} | {ge}{_g(s.safety, '.3g')} | {wr} | "
            f"{s.steps_default} / {s.steps_ok} | {_ms(s.wall_default)} / {_ms(s.wall_ok)} | "
            f"{_g(s.real_over_formula)} | {s.miss or '-'} | {_g(s.margin_real, '.3g')} | "
            f"{'agree' if s.refs_agree else '**DIFFER**'} |"
        )
    a("")
    notes = [s for s in sums if s.note]
    if notes:
        a(
            "Cases: " + "; ".join(f"{s.name}: {s.note}" for s in notes) + ". Mid tubes: radius "
            f"{MID_RADIUS * 1e3:.3f} mm (R / 1e2 of the paper's); stiff: R / 1e4."
        )
        a("")

    a(
        f"Wrong runs: {tot['wrong']} of {tot['runs']} sweep/default/reference runs "
        f"({tot['extra']} 'extra': the reference's sequence plus spurious excursions, typically "
        "the competitor crossing its fold together with the snapping chamber and falling back; "
        f"{tot['different']} 'different': another order or a missing transition; "
        f"{tot['error']} errors, {tot['stopped']} stopped at the floor). Without any "
        f"plausibility warning: {len(tot['silent'])}"
        + (" (" + "; ".join(tot["silent"]) + ")" if tot["silent"] else "")
        + ". Where the tightest wrong run of each case first left the reference: the first "
        f"inflation snap in {len(tot['first_snap'])} cases ({', '.join(tot['first_snap'])}), a "
        f"later inflation snap in {len(tot['later_snap'])} ({', '.join(tot['later_snap'])}), a "
        f"deflation snap in {len(tot['deflation'])} ({', '.join(tot['deflation'])})."
    )
    a("")
    if grid_rows:
        a(
            "**Event-located states against grid labels.** The earlier work-precision sweep "
            "judged a run by its labels on a 5001-point time grid; `tr.states()` uses the "
            "located transitions. The same runs judged both ways (R right, W wrong; number of "
            "states, the reference's in brackets):"
        )
        a("")
        a("| case | rtol | grid labels | tr.states() |")
        a("|---|---:|---|---|")
        for g in grid_rows:
            a(
                f"| {g['case']} | {g['rtol']:.0e} | {'R' if g['grid_right'] else 'W'} "
                f"({g['grid_n']} [{g['ref_n']}]) | {'R' if g['events_right'] else 'W'} "
                f"({g['events_n']} [{g['ref_n']}]) |"
            )
        a("")

    a("## Findings (computed)")
    a("")
    for ln in findings(sums, results, rules):
        a(f"- {ln}")
    a("")

    # ---- the deciding lag
    a("## The lag that decides a snap")
    a("")
    a(
        "In the reference run, at the instant a chamber j reaches its fold (the transition's "
        "time), the chambers that could have snapped instead are those with j's bit; the "
        "closest is the one with the smallest headroom `p_A,c - p_c` (inflation) or "
        "`p_c - p_B,c` (deflation). That headroom is the pressure margin by which j won "
        "(`dp_fold`); `share = dp_fold / (q R)` is the effective fraction of the pump flow that "
        "built it (the formula's share for tube j is (N - j)/N). The last chamber to snap in "
        "each direction has no competitor."
    )
    a("")
    a(
        "| case | min dp_fold inflation (Pa) | min dp_fold deflation (Pa) | rule's lag (Pa) | "
        "real / lag | min rel. stretch headroom |"
    )
    a("|---|---:|---:|---:|---:|---:|")
    for s in sums:
        if s.skipped:
            continue
        a(
            f"| {s.name} | {_g(s.real_min_in, '.3g')} | {_g(s.real_min_out, '.3g')} | "
            f"{_g(results[s.name].lag, '.3g')} | {_g(s.real_over_formula)} | {_g(s.dlam_min)} |"
        )
    a("")
    for regime in ("mild", "mid", "stiff"):
        fit = scaling_fit(sums, results, regime)
        if not fit["rows"]:
            continue
        a(
            f"**{regime} tubes, inflation, against N** (share = dp/(qR); 'early' = the headroom "
            "difference 1e-3 of the interval before the fold):"
        )
        a("")
        a(
            "| N | min share at the fold | share of the chamber N-1 snap | min share early | "
            "min share x N |"
        )
        a("|---:|---:|---:|---:|---:|")
        for n, share, last, early, sn in fit["rows"]:
            a(f"| {n} | {share:.3g} | {_g(last, '.3g')} | {early:.3g} | {sn:.3g} |")
        a("")
        a(
            f"log-log slope of the min share against N: {fit['slope']:.2f} over all N, "
            f"{_g(fit['slope5'], '.2f')} over N >= 5 (the formula's share 1/N has slope -1; "
            "1/N^2 would be -2)."
        )
        a("")

    # ---- rules
    a("## Rules: largest LAG_FRACTION with safety >= 10 on every case")
    a("")
    a(
        f"For a rule `rtol = clip(f * ratio_rule)` (clip [{sim_mod.RTOL_MIN:g}, "
        f"{sim_mod.RTOL_MAX:g}] as now), f_max is the largest f with rtol <= rtol_ok / "
        f"{TARGET:g} on every measured case (a case whose rtol_ok / {TARGET:g} is above the clip "
        "cannot bind); 'chosen' is f_max rounded down to 1, 2, 5 x 10^k. 'checked' = runs of "
        "every case at the chosen rule's rtol, and how many gave the reference's sequence."
    )
    a("")
    a(
        "| rule | f_max | binding case | chosen f | checked | rtol on N2-design / N2-mild / "
        "N20-mild / N50-mild |"
    )
    a("|---|---:|---|---:|---|---|")
    for r in rules:
        a(
            f"| {r['label']} | {_g(r['f_max'], '.3g')} | {r['binding']} | {r['chosen']:g} | "
            f"{r['n_right']} / {r['n_checked']} right{r['bad']} | "
            + " / ".join(_g(r["rtols"].get(c, math.nan)) for c in SPEED_CASES)
            + " |"
        )
    a("")
    a(
        "Every case at each chosen rule (rtol, steps of that run, safety = rtol_ok / rtol, "
        "'>=' where rtol_ok is only a lower bound; **W** marks a run whose sequence was not "
        "the reference's):"
    )
    a("")
    a(
        "| case | default rtol, steps | "
        + " | ".join(f"{r['name']} (f = {r['chosen']:g})" for r in rules)
        + " |"
    )
    a("|---|---:|" + "---:|" * len(rules))
    for s in sums:
        if s.skipped:
            continue
        cells = []
        for r in rules:
            c = r["checks"].get(s.name)
            if c is None:
                cells.append("-")
                continue
            w = "" if c["outcome"] == "right" else " **W**"
            ge = ">=" if c["bound"] else ""
            cells.append(f"{c['rtol']:.2g}, {c['steps']}, {ge}{c['safety']:.3g}{w}")
        a(f"| {s.name} | {s.rtol_default:.2g}, {s.steps_default} | " + " | ".join(cells) + " |")
    a("")
    if timing:
        a("## Speed-up of the chosen rules (interleaved repeats of whole `simulate()` calls)")
        a("")
        a(
            "Each case: one warm-up call per rtol, then rounds alternating between the rtols "
            f"({timing[0]['reps']} rounds for the first case); wall = median and minimum over the "
            "rounds. The machine is shared: the minimum is the steadier figure, the step count "
            "the exact one."
        )
        a("")
        a(
            f"| case | rule | rtol | steps | wall median / min | vs f = {BASE_FRACTION:g}: steps,"
            " wall median, wall min | sequence |"
        )
        a("|---|---|---:|---:|---:|---|---|")
        for t in timing:
            a(
                f"| {t['case']} | {t['rule']} | {_g(t['rtol'])} | {t['steps']} | "
                f"{_ms(t['wall'])} / {_ms(t['wall_min'])} | {t['x_steps']:.2f}x, "
                f"{t['x_wall']:.2f}x, {t['x_wall_min']:.2f}x | {t['seq']} |"
            )
        a("")
    a("## Sweeps (R right, W wrong sequence, E error, S stopped at the floor)")
    a("")
    for s in sums:
        if s.skipped:
            continue
        res = results[s.name]
        runs = sorted(
            (r for r in res.runs if r["role"] in ("sweep", "default", "ref", "ref2")),
            key=lambda r: -r["rtol"],
        )
        tag = {"right": "R", "wrong": "W", "error": "E", "stopped": "S"}
        line = ", ".join(
            f"{r['rtol']:.2g}{'(' + r['role'] + ')' if r['role'] != 'sweep' else ''} "
            f"{tag.get(r['outcome'], '?')}"
            for r in runs
        )
        a(f"- {s.name}: {line}")
        for r in runs:
            if r["outcome"] == "error":
                a(f"  - rtol {r['rtol']:.2g}: {r['message']}")
    a("")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    ap.add_argument("--cache", default="/tmp/lag_margin_cache", help="per-case JSON cache dir")
    ap.add_argument("--no-timing", action="store_true", help="skip the speed-up timing")
    ap.add_argument("--repeats", type=int, default=5, help="timing rounds (3 for slow cases)")
    ap.add_argument("--out", default=str(REPORTS / "lag_margin"), help="report path stem")
    ap.add_argument("--tiny", action="store_true", help="TINY_CASES, 1 round, temporary files")
    args = ap.parse_args(argv)
    if args.tiny:
        with tempfile.TemporaryDirectory() as tmp:
            args.cases, args.repeats = ",".join(TINY_CASES), 1
            args.cache, args.out = str(Path(tmp) / "cache"), str(Path(tmp) / "lag_margin")
            results = run(args)
        bad = [n for n, r in results.items() if r.skipped or not r.refs_agree]
        for name in bad:
            logger.error("%s: %s", name, results[name].skipped or "the references disagree")
        return 1 if bad else 0
    run(args)
    return 0


def run(args: argparse.Namespace) -> dict[str, CaseResult]:
    """Measure the cases of ``args``, write the report; the per-case results."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    logging.getLogger("ogdenfit").setLevel(logging.ERROR)  # its warnings are in tr.warnings
    t0 = time.perf_counter()
    specs = all_specs()
    if args.cases:
        want = set(args.cases.split(","))
        unknown = want - {s.name for s in specs}
        if unknown:
            raise SystemExit(f"unknown case(s): {sorted(unknown)}")
        specs = [s for s in specs if s.name in want]
    cache = Cache(Path(args.cache))
    results: dict[str, CaseResult] = {}
    for spec in specs:
        results[spec.name] = measure_case(spec, cache)
    sums = [summarise(results[s.name]) for s in specs]

    rules_out = []
    chosen: dict[str, float] = {}
    for rule in RULES:
        f_max, who = rule.fraction_max(sums)
        f = nice_floor(f_max)
        chosen[rule.name] = f
        n_right = n_checked = 0
        bad = []
        rtols = {}
        checks = {}
        for spec, s in zip(specs, sums, strict=True):
            if s.skipped:
                continue
            r = rule.rtol(s, f)
            rtols[s.name] = r
            got = validate_rule(spec, results[s.name], r, cache, f"{rule.name}:{f:g}")
            checks[s.name] = dict(
                rtol=r,
                steps=got["steps"],
                outcome=got["outcome"],
                safety=s.rtol_ok / r,
                bound=s.ok_is_bound,
            )
            n_checked += 1
            if got["outcome"] == "right":
                n_right += 1
            else:
                bad.append(f"{s.name} {got['outcome']}")
        rules_out.append(
            dict(
                label=rule.label,
                f_max=f_max,
                binding=who,
                chosen=f,
                n_right=n_right,
                n_checked=n_checked,
                bad=(" (" + ", ".join(bad) + ")") if bad else "",
                rtols=rtols,
                checks=checks,
                name=rule.name,
            )
        )

    timing = []
    if not args.no_timing:
        by_name = {s.name: s for s in specs}
        sum_by = {s.name: s for s in sums}
        for name in SPEED_CASES:
            if name not in by_name or sum_by[name].skipped:
                continue
            s = sum_by[name]
            rtols: list[float | None] = [results[name].rtol_base, None] + [
                rule.rtol(s, chosen[rule.name]) for rule in RULES
            ]
            reps = args.repeats if s.wall_default < 2.0 else 3
            logger.info("timing %s: %s", name, rtols)
            got = time_interleaved(by_name[name], rtols, reps)
            base = got[0]
            ref_states = results[name].ref_states
            labels = [f"current, f = {BASE_FRACTION:g} (before)", "package default"] + [
                f"{r.name}, f = {chosen[r.name]:g}" for r in RULES
            ]
            for label, g in zip(labels, got, strict=True):
                timing.append(
                    dict(
                        case=name,
                        rule=label,
                        rtol=s.rtol_default if g["rtol"] is None else g["rtol"],
                        steps=g["steps"],
                        wall=g["wall"],
                        wall_min=g["wall_min"],
                        x_steps=base["steps"] / g["steps"],
                        x_wall=base["wall"] / g["wall"],
                        x_wall_min=base["wall_min"] / g["wall_min"],
                        reps=reps,
                        seq="right" if g["states"] == ref_states else "**WRONG**",
                    )
                )
    grid_rows = grid_check(results)
    elapsed = time.perf_counter() - t0
    stem = Path(args.out)
    write_csv(sums, stem.with_suffix(".csv"))
    write_atomic(
        stem.with_suffix(".md"), report(sums, results, rules_out, timing, elapsed, grid_rows)
    )
    logger.info("wrote %s.{md,csv} in %.1f min", stem, elapsed / 60)
    return results


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    raise SystemExit(main())
