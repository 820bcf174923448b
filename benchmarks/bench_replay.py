"""Benchmark: replaying a recording with its frame intervals merged vs one segment per frame.

:func:`ogdenfit.replay` drives a chain with a recording's pump through
:meth:`ogdenfit.Protocol.from_recording`, which merges consecutive frame intervals whose
linear interpolant is one line within ``tolerance`` (relative to ``max|q|``); integration
restarts only at the kept breakpoints. ``merge=False`` is the former protocol, one ramp per
frame interval, and the baseline here. Both are timed in the same process, in interleaved
rounds (the order alternates), on

1. a 7,600-frame recording of the paper's 3-chamber chain (r0 10 mm, d0 0.3 mm, tubes
   0.4 m x 1.5 mm, glycerol) under the paper's protocol family at 3e-9 m^3/s (inflate past
   the last snap, hold 2e4 s, deflate): the pump runs at three constant rates, the recorded
   inflow is the commanded one, irregular frames (Gamma gaps), stretches from a simulation
   of the commanded protocol with noise sd 0.5 %;
2. the same frames with a smoothly varying inflow ``q = 5e-9 (cos(pi t / T) + 0.1)``, at
   several tolerances (1e-9, exact, keeps nearly every frame: a curve is never one line
   to round-off), with the largest transition-time difference against the frame-by-frame
   replay.

Only public API (``of.replay``, ``of.load_recording`` on a DataFrame, ``of.Protocol``,
``of.simulate``). Usage::

    python benchmarks/bench_replay.py [--rounds 9] [--frames 7600]
    python benchmarks/bench_replay.py --tiny     # 760 frames, 2 rounds (a smoke run)

Prints a Markdown table (median wall time of ``replay``, ratio of medians and the median of
per-round paired ratios). Exits 1 when a merged replay's state sequence differs from the
frame-by-frame one.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

import numpy as np
import pandas as pd

import ogdenfit as of


def paper_chain(n: int = 3) -> of.Chain:
    chamber = of.Chamber(of.laws.get("ogden3"), r0=0.01, d0=3e-4)
    return of.Chain([chamber] * n, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))


def frame_times(n: int, span: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` irregular frame times from 0 to ``span`` s (Gamma(4) gaps)."""
    t = np.concatenate(([0.0], np.cumsum(rng.gamma(4.0, 1.0, n - 1))))
    return t * (span / t[-1])


def recording(chain: of.Chain, t: np.ndarray, q: np.ndarray, truth: of.Trajectory, rng, name):
    """A recording as a loader would read it: inflow, noisy stretches from ``truth``."""
    lam = truth.at(np.clip(t - t[0], 0.0, truth.t_end)).filter(like="stretch_").to_numpy()
    lam = lam * (1.0 + 0.005 * rng.standard_normal(lam.shape))
    lam[0] = 1.0 + 0.002 * rng.standard_normal(chain.n)  # at rest, within noise
    cols = {"time [s]": t, "inflow [m^3/s]": q}
    cols.update({f"stretch_{i + 1}": lam[:, i] for i in range(chain.n)})
    return of.load_recording(pd.DataFrame(cols), name=name)


def constant_rates_case(chain: of.Chain, n_frames: int, rng) -> tuple[str, object]:
    proto = of.Protocol.inflate_hold_deflate(chain, rate=3e-9, hold=2e4)
    pieces = proto.resolve(chain.fluid, float(np.sum(chain.volume0)))
    t = frame_times(n_frames, pieces[-1].t1, rng)
    edges = np.array([p.t0 for p in pieces])
    q = np.array([pieces[k].q0 for k in np.searchsorted(edges, t, side="right") - 1])
    truth = of.simulate(chain, proto)
    return "three constant rates", recording(chain, t, q, truth, rng, "constant")


def sine_case(chain: of.Chain, n_frames: int, rng) -> tuple[str, object]:
    span = 1.2e7
    t = frame_times(n_frames, span, rng)
    q = 5e-9 * (np.cos(np.pi * t / span) + 0.1)
    truth = of.simulate(chain, of.Protocol.from_recording(t, q, merge=False))
    return "cos inflow", recording(chain, t, q, truth, rng, "sine")


def timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def compare(chain, rec, tolerance: float, rounds: int) -> dict:
    """Interleaved rounds of merged and frame-by-frame replays of ``rec``."""
    merged, plain = [], []
    a = b = None
    for r in range(rounds):
        runs = [("m", True), ("p", False)] if r % 2 == 0 else [("p", False), ("m", True)]
        for key, merge in runs:
            dt, tr = timed(
                lambda merge=merge: of.replay(chain, rec, tolerance=tolerance, merge=merge)
            )
            if key == "m":
                merged.append(dt)
                a = tr
            else:
                plain.append(dt)
                b = tr
    ta, tb = a.transitions().time.to_numpy(), b.transitions().time.to_numpy()
    shift = float(np.max(np.abs(ta - tb))) if ta.size == tb.size and ta.size else float("nan")
    return {
        "segments": len(a.protocol),
        "steps": (a.solver.n_steps, b.solver.n_steps),
        "merged": statistics.median(merged),
        "plain": statistics.median(plain),
        "paired": statistics.median(p / m for p, m in zip(plain, merged, strict=True)),
        "same_states": a.states() == b.states(),
        "shift": shift,
        "states": a.states(),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=9, help="interleaved rounds (9)")
    ap.add_argument("--frames", type=int, default=7600, help="frames per recording (7600)")
    ap.add_argument("--seed", type=int, default=20260101)
    ap.add_argument("--tiny", action="store_true", help="760 frames, 2 rounds (smoke run)")
    args = ap.parse_args(argv)
    frames = 760 if args.tiny else args.frames
    rounds = 2 if args.tiny else args.rounds
    rng = np.random.default_rng(args.seed)
    chain = paper_chain(3)
    of.simulate(chain, of.Protocol.steps([(1e-9, 1e3)]))  # compile/load the kernel first

    cases = [(*constant_rates_case(chain, frames, rng), 1e-9)]
    name, rec = sine_case(chain, frames, rng)
    cases += [(name, rec, tol) for tol in (1e-9, 1e-4, 1e-3)]

    print(f"# replay: merged vs frame-by-frame ({frames} frames, {rounds} interleaved rounds)")
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    print()
    print(
        "| case | tolerance | segments | steps merged / per frame | replay merged (ms) | "
        "per frame (ms) | ratio of medians | median paired ratio | states | max transition "
        "shift (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    ok = True
    for name, rec, tol in cases:
        r = compare(chain, rec, tol, rounds)
        ok &= r["same_states"]
        print(
            f"| {name} | {tol:g} | {r['segments']} (of {len(rec) - 1}) | {r['steps'][0]} / "
            f"{r['steps'][1]} | {r['merged'] * 1e3:.3g} | {r['plain'] * 1e3:.3g} | "
            f"{r['plain'] / r['merged']:.3g} | {r['paired']:.3g} | "
            f"{'same' if r['same_states'] else 'DIFFER'} ({' '.join(r['states'])}) | "
            f"{r['shift']:.3g} |"
        )
    if not ok:
        print("merged and frame-by-frame replays visit different states", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
