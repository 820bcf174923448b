"""Work-precision benchmark of the chamber-chain ODE: error against run time, per solver.

For N = 2, 5, 20 chambers and mild / stiff tubes (``_cases.py``) on the paper's protocol
family (slow inflation, hold, slow deflation):

* a reference solution at very tight tolerance (solve_ivp Radau with the analytic Jacobian,
  rtol = 1e-12), cross-checked by an independent method (ogdenfit's RODAS4 at rtol = 1e-12);
  their difference is the floor below which errors are not measurable;
* every method of ``_solvers.METHODS`` for rtol = 1e-3 .. 1e-10 (atol = 1e-3 rtol V0_i, the
  rule ogdenfit uses), and ogdenfit's default (its lag-derived tolerance);
* per run: the outcome (ok, wrong_sequence, nan, negative_stretch, failed, timeout), the error
  of the final state and the maximum over the time grid (relative, in stretch), the volume
  invariant, and the median wall time over repeats.

Then the speed floors (ratios within this run), a scaling study in N (2..200) and a profile
of the default. Writes reports/work_precision.{csv,md,png,html}.

Usage::

    python benchmarks/work_precision.py                 # everything (~30-60 min on 2 cores)
    python benchmarks/work_precision.py --cases N2-mild --rtols 1e-4,1e-6 --no-scaling
    python benchmarks/work_precision.py --tiny          # a smoke run of every part

Requirements beyond ogdenfit: benchmarks/requirements.txt; a solver whose package is not
installed (numbalsoda, scikit-sundae) is skipped with a message saying so.

``--tiny`` runs every part once at a small size: the short case ``N2-short`` against a
reference at rtol 1e-8, one rtol (1e-5), one repeat, a 201-point grid, one scaling point (N = 2,
mild, the default) and a profile of 2 calls, writing the report into a temporary directory.
It exits 1 when a case has no reference or the default is not correct on it. Only public
API of ogdenfit is used.
"""

from __future__ import annotations

import argparse
import cProfile
import csv
import io
import logging
import math
import os
import pstats
import statistics
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _cases import Case, make_case, sequence  # noqa: E402
from _report import html, write_atomic  # noqa: E402
from _solvers import (  # noqa: E402
    BY_KEY,
    METHODS,
    Context,
    Method,
    Raw,
    make_context,
    missing,
    run_ogdenfit,
)

logger = logging.getLogger("work_precision")

REPORTS = HERE.parent / "reports"
ALL_CASES = ("N2-design", "N2-mild", "N2-stiff", "N5-mild", "N5-stiff", "N20-mild", "N20-stiff")
RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
REF_RTOL = 1e-12
#: a run whose stretch goes below this has left the physical domain (the reference never
#: goes below the protocol's end stretch of ~1.2; the floor of a real chamber is ~1)
DOMAIN_STRETCH = 0.5
#: repeat a run only when it took less than this (s)
REPEAT_BELOW = 2.0
OUTCOMES = ("ok", "wrong_sequence", "nan", "negative_stretch", "failed", "timeout", "skipped")


@dataclass(frozen=True)
class Sizes:
    """What the command line does not set: the normal run's and ``--tiny``'s."""

    ref_rtol: float = REF_RTOL
    scaling_regimes: tuple[str, ...] = ("mild", "stiff")
    scaling_methods: tuple[str, ...] | None = None  # None: SCALING_METHODS
    profile_calls: int = 20
    confirm_reps: int = 5


#: ``--tiny``: the command-line settings it implies, and its :class:`Sizes`
TINY_ARGS = dict(cases="N2-short", rtols="1e-5", repeats=1, grid=201, scaling_ns="2", cache="")
TINY = Sizes(
    ref_rtol=1e-8,
    scaling_regimes=("mild",),
    scaling_methods=("default",),
    profile_calls=2,
    confirm_reps=1,
)


@dataclass
class Reference:
    lam: np.ndarray  # (M, N) stretch on the grid
    seq: tuple[str, ...]
    floor_grid: float  # difference to the independent check (grid)
    floor_final: float
    time: float
    check_time: float
    event_seq: tuple[str, ...]  # ogdenfit's event-based sequence of the check run
    check: str = "rodas4 1e-12"  # which independent check was used
    rtol: float = REF_RTOL  # of the Radau+J reference


# ---------------------------------------------------------------------------- evaluation
def stretch(case: Case, y: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        return np.cbrt(y / case.v0)


def evaluate(case: Case, raw: Raw, ref: Reference | None) -> dict[str, Any]:
    """Outcome and errors of one run against the reference."""
    lam = stretch(case, raw.y)
    finite = np.isfinite(lam)
    min_lam = float(np.nanmin(lam)) if np.any(finite) else math.nan
    row: dict[str, Any] = {
        "min_stretch": min_lam,
        "err_final": math.nan,
        "err_grid": math.nan,
        "seq_ok": "",
        "n_states": "",
        "volume_error": math.nan,
    }
    if raw.status == "timeout":
        row["outcome"] = "timeout"
    elif raw.status == "failed":
        row["outcome"] = "failed"
        if np.any(finite) and min_lam <= DOMAIN_STRETCH:
            raw.message += f" (stretch {min_lam:.3g} before failing)"
    elif not np.all(finite):
        row["outcome"] = "nan"
    elif min_lam <= DOMAIN_STRETCH:
        row["outcome"] = "negative_stretch"
    else:
        row["outcome"] = "ok"
    if np.all(finite) and raw.status == "done":
        tot = np.sum(raw.y, axis=1)
        expected = float(case.v0.sum()) + case.pumped(case.grid)
        row["volume_error"] = float(np.max(np.abs(tot - expected)) / case.v0.sum())
        if ref is not None:
            rel = np.abs(lam - ref.lam) / ref.lam
            row["err_grid"] = float(np.max(rel))
            row["err_final"] = float(np.max(rel[-1]))
            seq = sequence(lam, case.lam_a, case.lam_b)
            row["seq_ok"] = seq == ref.seq
            row["n_states"] = len(seq)
            if row["outcome"] == "ok" and not row["seq_ok"]:
                row["outcome"] = "wrong_sequence"
    return row


def timed(
    method: Method, ctx: Context, rtol: float | None, budget: float, repeats: int
) -> tuple[Raw, list[float]]:
    atol = None if rtol is None else 1e-3 * rtol * ctx.case.v0
    times = []
    raw = None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        raw = method.run(ctx, rtol, atol, budget)
        times.append(time.perf_counter() - t0)
        if raw.status != "done" or times[0] > REPEAT_BELOW:
            break
    assert raw is not None
    return raw, times


def reference(ctx: Context, ref_rtol: float = REF_RTOL) -> Reference:
    case = ctx.case
    atol = 1e-3 * ref_rtol * case.v0
    t0 = time.perf_counter()
    raw = BY_KEY["Radau+J"].run(ctx, ref_rtol, atol, 3600.0)
    t_ref = time.perf_counter() - t0
    if raw.status != "done" or not np.all(np.isfinite(raw.y)):
        raise RuntimeError(f"{case.name}: reference run failed: {raw.status} {raw.message}")
    # the independent check: ogdenfit's RODAS4 at 1e-12; where it cannot (its step budget),
    # at 1e-11, then CVODE at 1e-12 (when installed)
    chk = None
    check_label = ""
    for key, r in (("rodas4", ref_rtol), ("rodas4", 10 * ref_rtol), ("CVODE+J", ref_rtol)):
        if missing(BY_KEY[key]):
            continue
        t0 = time.perf_counter()
        chk = BY_KEY[key].run(ctx, r, 1e-3 * r * case.v0, 3600.0)
        t_chk = time.perf_counter() - t0
        check_label = f"{key} {r:g}"
        if chk.status == "done" and np.all(np.isfinite(chk.y)):
            break
        logger.warning(
            "%s: reference check %s failed: %s", case.name, check_label, chk.message[:200]
        )
    else:
        raise RuntimeError(f"{case.name}: every reference check failed")
    lam = stretch(case, raw.y)
    lc = stretch(case, chk.y)
    rel = np.abs(lc - lam) / lam
    seq = sequence(lam, case.lam_a, case.lam_b)
    if sequence(lc, case.lam_a, case.lam_b) != seq:
        raise RuntimeError(f"{case.name}: the two reference solutions disagree on the sequence")
    ev = tuple(chk.info.get("event_states", ()))
    if ev and ev != seq:
        logger.warning(
            "%s: grid sequence %s differs from the event sequence %s", case.name, seq, ev
        )
    return Reference(
        lam, seq, float(rel.max()), float(rel[-1].max()), t_ref, t_chk, ev, check_label, ref_rtol
    )


def warm_up(ctx: Context) -> None:
    """Compile / load every JIT path once (not timed)."""
    for key in ("numbalsoda", "CVODE", "CVODE+J", "rodas4", "default"):
        m = BY_KEY[key]
        if not missing(m):
            m.run(ctx, 1e-3 if m.sweep else None, 1e-6 * ctx.case.v0, 60.0)


# ---------------------------------------------------------------------------- the sweep
def sweep(
    case: Case,
    ctx: Context,
    ref: Reference,
    methods: list[Method],
    rtols: tuple,
    budget: float,
    repeats: int,
) -> list[dict[str, Any]]:
    rows = []
    for m in methods:
        stop_reason = missing(m)
        for rtol in rtols if m.sweep else (None,):
            base = {
                "study": "sweep",
                "case": case.name,
                "n": case.n,
                "regime": case.regime,
                "method": m.key,
                "label": m.label,
                "family": m.family,
                "jac": m.jac,
                "rtol": rtol if rtol is not None else math.nan,
            }
            if stop_reason:
                rows.append(
                    {
                        **base,
                        "outcome": "skipped",
                        "message": stop_reason,
                        "t_median": math.nan,
                        "n_repeats": 0,
                    }
                )
                continue
            raw, times = timed(m, ctx, rtol, budget, repeats)
            ev = evaluate(case, raw, ref)
            row = {
                **base,
                **ev,
                "message": raw.message[:200],
                "t_median": statistics.median(times),
                "t_min": min(times),
                "n_repeats": len(times),
                "t_integrate": raw.integ_time,
                "nfev": raw.nfev,
                "njev": raw.njev,
                "nsteps": raw.nsteps,
            }
            if m.family == "ogdenfit" and raw.info:
                row["event_seq_ok"] = tuple(raw.info.get("event_states", ())) == ref.seq
                row["plausible"] = raw.info.get("plausible", "")
            if rtol is None:
                row["rtol"] = raw.info.get("rtol_used", math.nan)
            rows.append(row)
            logger.info(
                "%-9s %-10s rtol=%-7s %-16s t=%.4g s err_grid=%.3g %s",
                case.name,
                m.key,
                f"{row['rtol']:.0e}",
                row["outcome"],
                row["t_median"],
                row.get("err_grid", math.nan),
                row["message"][:60],
            )
            if raw.status == "timeout":
                stop_reason = f"timed out at rtol = {rtol:g}; tighter tolerances not run"
    return rows


# ---------------------------------------------------------------------------- floors
def _good(r: dict[str, Any]) -> bool:
    return r.get("outcome") == "ok"


def floors(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The issue's speed floors, each from ratios of rows measured in this run."""
    out = []
    by_case: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        if r["study"] == "sweep":
            by_case.setdefault(r["case"], []).append(r)
    for case, rs in by_case.items():
        d = [r for r in rs if r["method"] == "default"]
        if not d:
            continue
        d = d[0]
        regime = d["regime"]
        if not _good(d):
            out.append(
                {
                    "case": case,
                    "floor": "default correct",
                    "met": False,
                    "detail": f"default outcome {d['outcome']}: {d.get('message', '')}",
                }
            )
            continue
        e_d, t_d = d["err_grid"], d["t_median"]

        def best(keys: tuple[str, ...], rs=rs, e_d=e_d) -> dict[str, Any] | None:
            cand = [r for r in rs if r["method"] in keys and _good(r) and r["err_grid"] <= e_d]
            return min(cand, key=lambda r: r["t_median"]) if cand else None

        if case in ("N2-mild", "N2-design", "N2-short"):
            b = best(("RK45",))
            rk = [r for r in rs if r["method"] == "RK45"]
            if b is not None:
                ratio = b["t_median"] / t_d
                out.append(
                    {
                        "case": case,
                        "floor": ">= 200x faster than RK45 (no jac)",
                        "met": ratio >= 200,
                        "ratio": ratio,
                        "other": (b["method"], b["rtol"]),
                        "want": ("other/default", 200.0),
                        "detail": f"RK45 at rtol {b['rtol']:.0e}: {b['t_median']:.4g} s, "
                        f"err {b['err_grid']:.2g}; default {t_d:.4g} s, "
                        f"err {e_d:.2g}",
                    }
                )
            else:
                tmax = max(
                    (r["t_median"] for r in rk if np.isfinite(r.get("t_median", np.nan))),
                    default=math.nan,
                )
                out.append(
                    {
                        "case": case,
                        "floor": ">= 200x faster than RK45 (no jac)",
                        "met": tmax / t_d >= 200,
                        "ratio": tmax / t_d,
                        "detail": f"RK45 never reached the default's grid error {e_d:.2g} "
                        f"with the right sequence; ratio is a lower bound "
                        f"(slowest RK45 run {tmax:.4g} s)",
                    }
                )
        compiled = ("numbalsoda", "CVODE", "CVODE+J")
        b = best(compiled)
        ok_c = [r for r in rs if r["method"] in compiled and _good(r)]
        if regime in ("mild", "design", "short"):
            if b is not None:
                ratio = t_d / b["t_median"]
                out.append(
                    {
                        "case": case,
                        "floor": "within 3x of fastest compiled stiff solver",
                        "met": ratio <= 3,
                        "ratio": ratio,
                        "other": (b["method"], b["rtol"]),
                        "want": ("default/other", 3.0),
                        "detail": f"{b['method']} at rtol {b['rtol']:.0e}: "
                        f"{b['t_median']:.4g} s, err {b['err_grid']:.2g}; "
                        f"default {t_d:.4g} s (integration "
                        f"{d.get('t_integrate', math.nan):.3g} s), err {e_d:.2g}",
                    }
                )
            elif all(r["outcome"] == "skipped" for r in rs if r["method"] in compiled):
                out.append(
                    {
                        "case": case,
                        "floor": "within 3x of fastest compiled stiff solver",
                        "met": None,
                        "ratio": math.nan,
                        "detail": "no compiled solver ran (not installed?)",
                    }
                )
            else:
                emin = min((r["err_grid"] for r in ok_c), default=math.nan)
                out.append(
                    {
                        "case": case,
                        "floor": "within 3x of fastest compiled stiff solver",
                        "met": True,
                        "ratio": math.nan,
                        "detail": f"no compiled run reached the default's error {e_d:.2g} "
                        f"with the right sequence (best {emin:.2g})",
                    }
                )
        else:
            bad = [
                f"{r['method']}@{r['rtol']:.0e}:{r['outcome']}"
                for r in rs
                if r["method"] in compiled and r["outcome"] not in ("ok", "skipped")
            ]
            out.append(
                {
                    "case": case,
                    "floor": "correct where compiled solvers fail (stiff)",
                    "met": True,
                    "ratio": (t_d / b["t_median"]) if b is not None else math.nan,
                    "detail": f"default ok (err {e_d:.2g}, {t_d:.4g} s); compiled failures: "
                    + (", ".join(bad) if bad else "none"),
                }
            )
    return out


def confirm_floors(
    fl: list[dict[str, Any]], contexts: dict[str, Context], budget: float, reps: int = 5
) -> None:
    """Re-time each floor's two contenders interleaved (A B A B ...), to cancel load drift.

    The sweep measures methods minutes apart on a machine shared with other work; here the
    default and its contender alternate, and the medians give ``ratio_confirmed``, which
    decides ``met``.
    """
    for f in fl:
        if "other" not in f or f["case"] not in contexts:
            continue
        ctx = contexts[f["case"]]
        key, rtol = f["other"]
        td, to = [], []
        for _ in range(reps):
            _, t = timed(BY_KEY["default"], ctx, None, budget, 1)
            td.append(t[0])
            _, t = timed(BY_KEY[key], ctx, rtol, budget, 1)
            to.append(t[0])
            if to[-1] > 10.0 and len(to) >= 3:
                break
        a, b = statistics.median(td), statistics.median(to)
        kind, limit = f["want"]
        ratio = b / a if kind == "other/default" else a / b
        f["ratio_confirmed"] = ratio
        f["met"] = ratio >= limit if kind == "other/default" else ratio <= limit
        f["detail"] += f"; interleaved x{len(td)}: default {a:.4g} s, {key} {b:.4g} s"
        logger.info("confirm %s %s: %.3g", f["case"], f["floor"], ratio)


def matched_ratios(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """For every correct compiled run: cheapest correct rodas4 run at equal or better error."""
    out = []
    for case in sorted({r["case"] for r in rows if r["study"] == "sweep"}):
        rs = [r for r in rows if r["case"] == case and r["study"] == "sweep"]
        rod = [r for r in rs if r["method"] == "rodas4" and _good(r)]
        for c in rs:
            if c["method"] not in ("numbalsoda", "CVODE", "CVODE+J") or not _good(c):
                continue
            cand = [r for r in rod if r["err_grid"] <= c["err_grid"]]
            if not cand:
                continue
            b = min(cand, key=lambda r: r["t_median"])
            out.append(
                {
                    "case": case,
                    "compiled": c["method"],
                    "rtol_c": c["rtol"],
                    "err_c": c["err_grid"],
                    "t_c": c["t_median"],
                    "rtol_r": b["rtol"],
                    "err_r": b["err_grid"],
                    "t_r": b["t_median"],
                    "ratio": b["t_median"] / c["t_median"],
                }
            )
    return out


# ---------------------------------------------------------------------------- scaling
SCALING_METHODS = ("default", "default-np", "numbalsoda", "CVODE+J")
#: limits of one scaling point (it runs in its own process)
SCALING_TIMEOUT = 150.0
SCALING_MEMORY = 8 * 1024**3  # bytes of address space


def scaling_point(
    n: int, regime: str, key: str, rtol: float | None, repeats: int, budget: float
) -> dict[str, Any]:
    """One point of the scaling study (run inside a child process).

    The default runs with ``min_stretch=0.5`` here: from N ~ 50 the lag along the chain
    (q R N / 2 > 0.4 p_A) lets chamber 1 reach the stress-free floor during the deflation,
    where simulate() stops as documented; the scaling study wants the whole protocol, as the
    other solvers integrate it (the Ogden law is defined below lam = 1).
    """
    case = make_case(f"N{n}-{regime}", n_grid=2001)
    ctx = make_context(case, with_numba=BY_KEY[key].family == "compiled")
    m = BY_KEY[key]
    if key in ("default", "default-np"):
        jit = None if key == "default" else False
        m = Method(
            key,
            m.label + " (floor 0.5)",
            m.family,
            m.jac,
            lambda c, r, a, b, jit=jit: run_ogdenfit(c, None, jit, b, min_stretch=0.5),
            sweep=False,
        )
    m.run(ctx, 1e-3 if m.sweep else None, 1e-6 * case.v0, 60.0)  # JIT warm-up
    raw, times = timed(m, ctx, rtol, budget, repeats)
    ev = evaluate(case, raw, None)
    return {
        "study": "scaling",
        "case": case.name,
        "n": n,
        "regime": regime,
        "method": key,
        "label": m.label,
        "family": m.family,
        "jac": m.jac,
        "rtol": raw.info.get("rtol_used", rtol if rtol else math.nan),
        **ev,
        "message": raw.message[:200],
        "t_median": statistics.median(times),
        "t_min": min(times),
        "n_repeats": len(times),
        "t_integrate": raw.integ_time,
        "nfev": raw.nfev,
        "njev": raw.njev,
        "nsteps": raw.nsteps,
        "n_states_events": len(raw.info.get("event_states", ())) or "",
        "plausible": raw.info.get("plausible", ""),
    }


def _limit_memory() -> None:  # pragma: no cover - runs in the child
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (SCALING_MEMORY, SCALING_MEMORY))


def scaling(
    ns: tuple[int, ...],
    regimes: tuple[str, ...],
    repeats: int,
    budget: float,
    methods: tuple[str, ...] = SCALING_METHODS,
) -> list[dict[str, Any]]:
    """Cost against N; each point in a child process with a time and memory limit."""
    import json
    import subprocess

    rows = []
    for regime in regimes:
        dead = {k: missing(BY_KEY[k]) for k in methods if missing(BY_KEY[k])}
        for n in ns:
            default_rtol = None
            for key in methods:
                base = {
                    "study": "scaling",
                    "case": f"N{n}-{regime}",
                    "n": n,
                    "regime": regime,
                    "method": key,
                    "label": BY_KEY[key].label,
                    "family": BY_KEY[key].family,
                    "jac": BY_KEY[key].jac,
                    "rtol": math.nan,
                    "t_median": math.nan,
                }
                if key in dead:
                    rows.append({**base, "outcome": "skipped", "message": dead[key]})
                    continue
                if key in ("numbalsoda", "CVODE+J") and default_rtol is None:
                    # the default failed: give the others its lag-derived tolerance anyway
                    from ogdenfit.simulation.tolerance import default_tolerance

                    c = make_case(f"N{n}-{regime}", n_grid=3)
                    default_rtol = default_tolerance(c.chain, c.protocol).rtol
                rtol = default_rtol if key in ("numbalsoda", "CVODE+J") else None
                arg = f"{n},{regime},{key},{'' if rtol is None else repr(rtol)}"
                cmd = [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    "--scaling-point",
                    arg,
                    "--repeats",
                    str(repeats),
                    "--budget",
                    str(budget),
                ]
                t0 = time.perf_counter()
                try:
                    cp = subprocess.run(
                        cmd,
                        capture_output=True,
                        text=True,
                        timeout=SCALING_TIMEOUT,
                        preexec_fn=_limit_memory,
                    )
                    lines = [ln for ln in cp.stdout.splitlines() if ln.startswith("{")]
                    if cp.returncode == 0 and lines:
                        row = json.loads(lines[-1])
                    else:
                        tail = (cp.stderr.strip().splitlines() or ["?"])[-1][:160]
                        row = {
                            **base,
                            "outcome": "failed",
                            "message": f"exit {cp.returncode}: {tail}",
                            "t_median": time.perf_counter() - t0,
                        }
                except subprocess.TimeoutExpired:
                    row = {
                        **base,
                        "outcome": "timeout",
                        "t_median": SCALING_TIMEOUT,
                        "message": f"over {SCALING_TIMEOUT:g} s (incl. JIT warm-up)",
                    }
                if row["outcome"] in ("timeout", "failed"):
                    dead[key] = f"N = {n}: {row['outcome']}; larger N not run"
                if key == "default" and np.isfinite(row.get("rtol", math.nan)):
                    default_rtol = float(row["rtol"])
                rows.append(row)
                logger.info(
                    "scaling %-10s %-10s %-8s t=%.4g s steps=%s %s",
                    row["case"],
                    key,
                    row["outcome"],
                    row.get("t_median", math.nan),
                    row.get("nsteps", ""),
                    row.get("message", "")[:80],
                )
    return rows


def slope(ns: list[int], ts: list[float]) -> float:
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(ts, float))
    ok = np.isfinite(y)
    return float(np.polyfit(x[ok], y[ok], 1)[0]) if ok.sum() >= 2 else math.nan


# ---------------------------------------------------------------------------- profile
def profile_default(n: int = 2, regime: str = "mild", reps: int = 20) -> str:
    from ogdenfit import simulate

    case = make_case(f"N{n}-{regime}")
    simulate(case.chain, case.protocol)  # warm
    pr = cProfile.Profile()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pr.enable()
        for _ in range(reps):
            simulate(case.chain, case.protocol)
        pr.disable()
    buf = io.StringIO()
    st = pstats.Stats(pr, stream=buf)
    st.sort_stats("tottime").print_stats(18)
    text = buf.getvalue()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("ncalls"))
    head = [ln for ln in lines[:start] if "function calls" in ln]
    return "\n".join(head + lines[start:]).replace(str(HERE.parent) + "/", "")


# ---------------------------------------------------------------------------- outputs
FIELDS = [
    "study",
    "case",
    "n",
    "regime",
    "method",
    "label",
    "family",
    "jac",
    "rtol",
    "outcome",
    "seq_ok",
    "n_states",
    "err_final",
    "err_grid",
    "volume_error",
    "min_stretch",
    "t_median",
    "t_min",
    "n_repeats",
    "t_integrate",
    "nfev",
    "njev",
    "nsteps",
    "event_seq_ok",
    "plausible",
    "n_states_events",
    "message",
]


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _fmt_csv(r.get(k, "")) for k in FIELDS})
    return buf.getvalue()


def _fmt_csv(v: Any) -> Any:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return v


FLAG = {
    "ok": "",
    "wrong_sequence": "WRONG SEQ",
    "nan": "NaN",
    "negative_stretch": "lam<=0.5",
    "failed": "FAILED",
    "timeout": "timeout",
    "skipped": "-",
}


def _cell(r: dict[str, Any]) -> str:
    o = r["outcome"]
    if o == "skipped":
        return "-"
    if o in ("timeout",):
        return f"timeout (>{r['t_median']:.0f} s)"
    if o == "failed":
        return f"FAILED {r['t_median'] * 1e3:.3g} ms"
    t = f"{r['t_median'] * 1e3:.3g} ms"
    e = r.get("err_grid", math.nan)
    es = "" if (e is None or (isinstance(e, float) and math.isnan(e))) else f"{e:.1e} · "
    flag = FLAG[o]
    return f"{es}{t}" + (f" **{flag}**" if flag else "")


def ordered_cases(rows: list[dict[str, Any]]) -> list[str]:
    """The cases of ``rows``: those of :data:`ALL_CASES` in its order, then the others."""
    names = {r["case"] for r in rows}
    rank = {c: i for i, c in enumerate(ALL_CASES)}
    return sorted(names, key=lambda c: (rank.get(c, len(rank)), c))


def _met(met: bool | None) -> str:
    return "n/a" if met is None else ("yes" if met else "**no**")


def markdown(
    rows: list[dict[str, Any]],
    refs: dict[str, Reference],
    fl: list[dict[str, Any]],
    matched: list[dict[str, Any]],
    prof: str,
    meta: dict[str, Any],
) -> str:
    md = ["# Work-precision of the chamber-chain ODE", ""]
    md += [
        f"Generated by `benchmarks/work_precision.py` on {meta['date']} ({meta['machine']}). "
        "All times are medians of up to "
        f"{meta['repeats']} repeats (runs over {REPEAT_BELOW:g} s: one), measured in this one "
        "run on a shared 2-core machine: compare them as ratios, not as absolute figures. "
        "Error = max over chambers of |lam - lam_ref| / lam_ref, on the grid "
        "(`err_grid`, the maximum over the time grid, which includes any shift of a snap) "
        "and at the end (`err_final`). Each cell: grid error · median time; flags: "
        "**WRONG SEQ** (state sequence differs from the reference), **NaN** (non-finite "
        "output while the solver reported success), **lam<=0.5** (left the physical "
        "domain), **FAILED** (the solver said so), timeout (over the per-run budget "
        f"of {meta['budget']:g} s; tighter tolerances then skipped, '-').",
        "",
    ]
    md += [
        "## References",
        "",
        "| case | reference sequence | Radau+J | independent check | "
        "grid difference (floor) | final difference |",
        "|---|---|---|---|---|---|",
    ]
    for name, ref in refs.items():
        md.append(
            f"| {name} | {' → '.join(ref.seq)} | rtol {ref.rtol:g}: {ref.time:.3g} s | "
            f"{ref.check}: {ref.check_time:.3g} s | {ref.floor_grid:.1e} | {ref.floor_final:.1e} |"
        )
    md += [
        "",
        "## Speed floors (ratios within this run)",
        "",
        "| case | floor | met | ratio (sweep) | ratio (interleaved) | detail |",
        "|---|---|---|---|---|---|",
    ]
    for f in fl:
        ratio = f.get("ratio", math.nan)
        rs = "" if ratio is None or math.isnan(ratio) else f"{ratio:.3g}"
        rc = f.get("ratio_confirmed", math.nan)
        rcs = "" if math.isnan(rc) else f"{rc:.3g}"
        md.append(
            f"| {f['case']} | {f['floor']} | {_met(f['met'])} | {rs} | {rcs} | {f['detail']} |"
        )
    if matched:
        md += [
            "",
            "### ogdenfit rodas4 against each correct compiled run at matched error",
            "",
            "For every correct run of a compiled solver: the cheapest correct rodas4 run "
            "(ogdenfit's integrator at a given rtol) with equal or smaller grid error.",
            "",
            "| case | compiled run | its err · time | rodas4 run | err · time | "
            "rodas4 / compiled |",
            "|---|---|---|---|---|---|",
        ]
        for m in matched:
            md.append(
                f"| {m['case']} | {m['compiled']} @ {m['rtol_c']:.0e} | "
                f"{m['err_c']:.1e} · {m['t_c'] * 1e3:.3g} ms | rodas4 @ {m['rtol_r']:.0e} "
                f"| {m['err_r']:.1e} · {m['t_r'] * 1e3:.3g} ms | {m['ratio']:.2f} |"
            )
    sw = [r for r in rows if r["study"] == "sweep"]
    for case in ordered_cases(sw):
        rs = [r for r in sw if r["case"] == case]
        rt = sorted(
            {r["rtol"] for r in rs if r["method"] != "default" and r["method"] != "default-np"},
            reverse=True,
        )
        md += ["", f"## {case}", ""]
        d = [r for r in rs if r["method"] == "default"]
        if d:
            d = d[0]
            md.append(
                f"ogdenfit default: rtol {d['rtol']:.3g} (lag-derived), outcome "
                f"{d['outcome']}, grid error {d['err_grid']:.2g}, final error "
                f"{d['err_final']:.2g}, {d['t_median'] * 1e3:.3g} ms "
                f"(integration alone {d['t_integrate'] * 1e3:.3g} ms), "
                f"{d['nsteps']} steps; event-detected sequence matches the reference: "
                f"{d.get('event_seq_ok', '')}."
            )
            md.append("")
        md.append("| method | " + " | ".join(f"rtol {x:.0e}" for x in rt) + " |")
        md.append("|---|" + "---|" * len(rt))
        for m in METHODS:
            if not m.sweep:
                continue
            mr = {r["rtol"]: r for r in rs if r["method"] == m.key}
            if not mr:
                continue
            md.append(
                f"| {m.label} | " + " | ".join(_cell(mr[x]) if x in mr else "" for x in rt) + " |"
            )
        msgs = sorted(
            {
                f"{r['method']}: {r['message']}"
                for r in rs
                if r["outcome"] in ("failed",) and r.get("message")
            }
        )
        if msgs:
            md += ["", "Failure messages: " + "; ".join(m[:160] for m in msgs[:8])]
    sc = [r for r in rows if r["study"] == "scaling"]
    if sc:
        md += [
            "",
            "## Cost against N (paper protocol family, default tolerance)",
            "",
            "numbalsoda and CVODE+J run at the default's rtol; no reference here, the "
            "outcome is the run's own physics check (finite, stretch > 0.5).",
            "",
            "| regime | N | method | outcome | rtol | time | integration | steps | "
            "time / step | states (events) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in sc:
            ts = r["t_median"]
            steps = r.get("nsteps") or 0
            tint = r.get("t_integrate", math.nan)
            per = f"{tint / steps * 1e6:.3g} us" if steps and np.isfinite(tint) else ""
            md.append(
                f"| {r['regime']} | {r['n']} | {r['method']} | {r['outcome']} | "
                f"{r['rtol']:.2g} | {ts * 1e3:.4g} ms | "
                f"{'' if not np.isfinite(tint) else f'{tint * 1e3:.4g} ms'} | "
                f"{steps or ''} | {per} | {r.get('n_states_events', '')} |"
            )
        md += ["", "Log-log slope of time against N (1 = linear):", ""]
        for regime in sorted({r["regime"] for r in sc}):
            for key in ("default", "numbalsoda", "CVODE+J"):
                rr = [
                    r
                    for r in sc
                    if r["regime"] == regime and r["method"] == key and r["outcome"] == "ok"
                ]
                if len(rr) >= 2:
                    s = slope([r["n"] for r in rr], [r["t_median"] for r in rr])
                    line = f"- {regime}, {key}: time ~ N^{s:.2f}"
                    if key == "default":
                        s2 = slope(
                            [r["n"] for r in rr],
                            [r["t_integrate"] / max(r["nsteps"], 1) for r in rr],
                        )
                        s3 = slope([r["n"] for r in rr], [r["nsteps"] for r in rr])
                        line += f" (steps ~ N^{s3:.2f}, integration time per step ~ N^{s2:.2f})"
                    md.append(line)
    if prof:
        md += [
            "",
            f"## Where the default's time goes (cProfile, N2-mild, {meta['profile_calls']} calls)",
            "",
            "```",
            prof,
            "```",
        ]
    return "\n".join(md) + "\n"


def plot(rows: list[dict[str, Any]], refs: dict[str, Reference], path: Path) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sw = [r for r in rows if r["study"] == "sweep"]
    cases = ordered_cases(sw)
    if not cases:
        return b""
    ncol = 2
    nrow = math.ceil(len(cases) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(13, 4.6 * nrow), squeeze=False)
    styles = {}
    cmap = plt.get_cmap("tab20")
    for i, m in enumerate(METHODS):
        styles[m.key] = cmap(i % 20)
    for ax, case in zip(axes.flat, cases, strict=False):
        rs = [r for r in sw if r["case"] == case]
        floor = refs[case].floor_grid if case in refs else None
        for m in METHODS:
            mr = sorted(
                [
                    r
                    for r in rs
                    if r["method"] == m.key
                    and r["outcome"] != "skipped"
                    and np.isfinite(r.get("err_grid", np.nan))
                ],
                key=lambda r: -r["rtol"],
            )
            if not mr:
                continue
            e = np.array([max(r["err_grid"], 1e-16) for r in mr])
            t = np.array([r["t_median"] for r in mr])
            okm = np.array([r["outcome"] == "ok" for r in mr])
            c = styles[m.key]
            if m.sweep:
                ls = {"scipy": "-", "compiled": "--", "ogdenfit": "-"}[m.family]
                lw = 2.4 if m.family == "ogdenfit" else 1.2
                ax.plot(e, t, ls, color=c, lw=lw, label=m.label)
                ax.plot(e[okm], t[okm], "o", color=c, ms=4)
                ax.plot(e[~okm], t[~okm], "x", color=c, ms=8, mew=2)
            else:
                ax.plot(
                    e,
                    t,
                    "*",
                    color="k" if m.key == "default" else "0.5",
                    ms=16,
                    label=m.label,
                    zorder=5,
                )
        if floor:
            ax.axvline(floor, color="0.6", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{case}  (x: wrong sequence / NaN / out of domain)")
        ax.set_xlabel("max grid error in stretch (relative)")
        ax.set_ylabel("median wall time, s")
        ax.grid(True, which="major", alpha=0.3)
    for ax in list(axes.flat)[len(cases) :]:
        ax.axis("off")
    handles, labels_ = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels_, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    data = buf.getvalue()
    write_atomic(path, data)
    return data


def _save_cache(
    cache: Path | None, name: str, ref: Reference | None, rows: list[dict[str, Any]]
) -> None:
    if cache is None:
        return
    import pickle

    cache.mkdir(parents=True, exist_ok=True)
    tmp = cache / f"{name}.pkl.tmp"
    with open(tmp, "wb") as f:
        pickle.dump((ref, rows), f)
    os.replace(tmp, cache / f"{name}.pkl")


def _load_cache(cache: Path | None, name: str) -> tuple[Any, list[dict[str, Any]]] | None:
    if cache is None or not (cache / f"{name}.pkl").exists():
        return None
    import pickle

    with open(cache / f"{name}.pkl", "rb") as f:
        return pickle.load(f)


# ---------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=",".join(ALL_CASES))
    ap.add_argument("--rtols", default=",".join(f"{r:g}" for r in RTOLS))
    ap.add_argument("--methods", default=",".join(m.key for m in METHODS))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--budget", type=float, default=20.0, help="per-run wall-time budget, s")
    ap.add_argument("--grid", type=int, default=5001, help="uniform evaluation points")
    ap.add_argument("--scaling-ns", default="2,5,10,20,50,100,200")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--out", default=str(REPORTS / "work_precision"))
    ap.add_argument("--scaling-point", default="", help=argparse.SUPPRESS)
    ap.add_argument(
        "--cache",
        default="",
        help="directory: save each case's rows there and "
        "reuse them on the next run (a crash or a split run loses nothing)",
    )
    ap.add_argument("--tiny", action="store_true", help="every part once, small, temp output")
    args = ap.parse_args(argv)
    if args.scaling_point:
        import json

        warnings.simplefilter("ignore")
        n_s, regime, key, rtol_s = args.scaling_point.split(",")
        row = scaling_point(
            int(n_s), regime, key, float(rtol_s) if rtol_s else None, args.repeats, args.budget
        )
        print(
            json.dumps(
                {k: (v if not isinstance(v, np.generic) else v.item()) for k, v in row.items()}
            )
        )
        return 0
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    warnings.simplefilter("ignore")
    if not args.tiny:
        run(args, Sizes())
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        for key, value in TINY_ARGS.items():
            setattr(args, key, value)
        args.out = str(Path(tmp) / "work_precision")
        refs, rows = run(args, TINY)
    problems = [f"{c}: no reference" for c in args.cases.split(",") if c not in refs]
    problems += [
        f"{r['case']}: the default's outcome is {r['outcome']} ({r.get('message', '')})"
        for r in rows
        if r["study"] == "sweep" and r["method"] == "default" and r["outcome"] != "ok"
    ]
    for msg in problems:
        logger.error("%s", msg)
    return 1 if problems else 0


def run(
    args: argparse.Namespace, sizes: Sizes
) -> tuple[dict[str, Reference], list[dict[str, Any]]]:
    """The sweep, scaling, profile and floors of ``args``; writes the report; refs and rows."""
    rtols = tuple(float(x) for x in args.rtols.split(","))
    methods = [BY_KEY[k] for k in args.methods.split(",")]
    for m in methods:
        if missing(m):
            logger.warning("%s", missing(m))
    rows: list[dict[str, Any]] = []
    refs: dict[str, Reference] = {}
    contexts: dict[str, Context] = {}
    t_start = time.perf_counter()
    cache = Path(args.cache) if args.cache else None
    for name in [c for c in args.cases.split(",") if c]:
        case = make_case(name, n_grid=args.grid)
        ctx = make_context(
            case, with_numba=any(m.family == "compiled" and not missing(m) for m in methods)
        )
        contexts[name] = ctx
        hit = _load_cache(cache, name)
        if hit is not None:
            refs[name], case_rows = hit
            rows += case_rows
            logger.info("%s: %d rows from the cache %s", name, len(case_rows), cache)
            continue
        warm_up(ctx)
        try:
            ref = reference(ctx, sizes.ref_rtol)
        except Exception as err:  # noqa: BLE001 - one case must not sink the others
            logger.error("%s: no reference, case skipped: %s", name, err)
            continue
        refs[name] = ref
        logger.info(
            "%s reference: %s (%.3g s; floor %.2g)",
            name,
            " ".join(ref.seq),
            ref.time,
            ref.floor_grid,
        )
        case_rows = sweep(case, ctx, ref, methods, rtols, args.budget, args.repeats)
        rows += case_rows
        _save_cache(cache, name, ref, case_rows)
    if not args.no_scaling:
        hit = _load_cache(cache, "scaling")
        if hit is not None:
            rows += hit[1]
        else:
            ns = tuple(int(x) for x in args.scaling_ns.split(","))
            methods_sc = sizes.scaling_methods or SCALING_METHODS
            sc = scaling(ns, sizes.scaling_regimes, args.repeats, args.budget, methods_sc)
            rows += sc
            _save_cache(cache, "scaling", None, sc)
    prof = "" if args.no_profile else profile_default(reps=sizes.profile_calls)
    fl = floors(rows)
    confirm_floors(fl, contexts, args.budget, sizes.confirm_reps)
    matched = matched_ratios(rows)
    out = Path(args.out)
    import datetime
    import platform

    meta = {
        "date": datetime.date.today().isoformat(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}",
        "repeats": args.repeats,
        "budget": args.budget,
        "profile_calls": sizes.profile_calls,
    }
    write_atomic(out.with_suffix(".csv"), to_csv(rows))
    md_text = markdown(rows, refs, fl, matched, prof, meta)
    write_atomic(out.with_suffix(".md"), md_text)
    png = plot(rows, refs, out.with_suffix(".png"))
    write_atomic(out.with_suffix(".html"), html(md_text, png, "Work-precision"))
    logger.info("done in %.0f s; wrote %s.{csv,md,png,html}", time.perf_counter() - t_start, out)
    for f in fl:
        logger.info(
            "floor %s %s: %s (%s)",
            f["case"],
            f["floor"],
            "not measured" if f["met"] is None else ("met" if f["met"] else "MISSED"),
            f["detail"],
        )
    return refs, rows


if __name__ == "__main__":
    raise SystemExit(main())
