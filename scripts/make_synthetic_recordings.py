#!/usr/bin/env python
"""Make the bundled synthetic chain recordings (N = 2, 3, 5) from a known truth (seeded).

Truth: the paper's chain (Ben-Haim, Salem, Or & Gat). Every chamber is a thin latex sphere with
the paper's 3-term Ogden law (mu = 0.63, 0.0012, -0.01 MPa; alpha = 1.3, 5, -2), r0 = 10 mm,
d0 = 0.3 mm, so that chamber i holds

    p_i(lam) = (1 + c_i) (d0 / r0) 2 sum_k mu_k (lam^(alpha_k - 3) - lam^(-2 alpha_k - 3));

tubes 0.4 m long, 1.5 mm radius, filled with water-diluted glycerol (1.2 Pa s, 1260 kg/m^3),
Poiseuille resistance R = 8 eta l / (pi a^4) per volume flow. The chain starts at rest
(lam = 1) and the pump runs the paper's protocol family: inflate at 3e-9 m^3/s until the total
volume is 1.1 times the volume at which the last chamber snaps, hold 2e4 s, deflate at
-3e-9 m^3/s until the total volume is N V0 1.25^3. The 3-chamber chain has an asymmetric middle
chamber, c_2 = 0.3 (the paper's fitted asymmetry); the others have c = 0.

Integration: scipy's Radau at rtol 1e-10 (atol 1e-16 m^3) on the volume ODE
dV_i/dt = q_(i-1) - q_i, q_i = (p_i - p_(i+1))/R, q_N = 0, restarted at every protocol
breakpoint, with the stretch thresholds (lam_A, lam_B of each chamber) located as solve_ivp
events. State labels: a chamber's bit is the direction of the last threshold it crossed
(rising past lam_A or lam_B -> 1, falling below either -> 0), chamber 1 rightmost.

Sensors: frames at irregular times (gaps drawn from a Gamma distribution of shape 4, i.e. a
coefficient of variation of 0.5, then 2 % of the frames dropped); a video tracker gives each
chamber's radius with Gaussian noise of sd sqrt((0.05 mm)^2 + (0.5 % of r)^2), written as stretch
r / r0 to 6 decimals; a transducer per chamber gives the pressure with Gaussian noise of sd
sqrt((50 Pa)^2 + (1 % of p)^2), written in Pa to 0.1 Pa; the inflow column is the pump's commanded
flow at that time (exact). Truth, protocol, noise model, the noise-free state sequence and the
transition times are stored in ``<name>_truth.json`` beside each CSV.

chain3_camera: the 3-chamber chain of chain3_asym (c = 0, 0.3, 0) seen by a time-lapse camera
only (no pressure transducers), from its own seeded generator (so adding it left the other files
unchanged). The camera started late: its first frame is at pump time t_cam = 120 s, and the
file's time column is camera time, t_file = t_pump - t_cam (the truth's ``clock_offset_s`` is
t_cam; protocol, states and transitions in the truth are in pump time, each transition also
with its camera time). Frames at irregular camera times (Gamma(4) gaps, 4 % dropped:
~3000 rows); each chamber's radius is tracked with Gaussian noise of sd 1.5 % of r (a tracked
outline, independent from frame to frame and between chambers) and written in mm to 3 decimals
(column ``radius_i [mm]``: reading it needs r0 = 10 mm); the inflow column is the pump's
commanded flow at the frame's pump time (exact).

Usage::

    python scripts/make_synthetic_recordings.py            # write the stale/missing files
    python scripts/make_synthetic_recordings.py --force    # rewrite every file
    python scripts/make_synthetic_recordings.py --check    # exit 1 if the committed files differ
                                                           # (CSV byte for byte; truth JSON equal
                                                           # but for floats within 1e-9 relative)
    python scripts/make_synthetic_recordings.py --out DIR  # write into DIR instead

The camera recording uses its own generator (seed CAMERA_SEED), so each file depends only on
its own case.

The data are computed with numpy and scipy only (ogdenfit merely writes the files,
atomically), so they do not depend on the simulator they are meant to test.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ogdenfit.core.atomic import write_text_atomic

logger = logging.getLogger("make_synthetic_recordings")

SEED = 20261213
MU = (0.63e6, 0.0012e6, -0.01e6)  # Pa
ALPHA = (1.3, 5.0, -2.0)
R0 = 0.01  # m
D0 = 3e-4  # m
TUBE_LENGTH = 0.4  # m
TUBE_RADIUS = 1.5e-3  # m
VISCOSITY = 1.2  # Pa s
DENSITY = 1260.0  # kg/m^3
RATE = 3e-9  # m^3/s
HOLD = 2e4  # s
OVERSHOOT = 1.1
FLOOR_STRETCH = 1.25
SIGMA_R0 = 5e-5  # m
SIGMA_R_REL = 0.005
SIGMA_P0 = 50.0  # Pa
SIGMA_P_REL = 0.01
GAMMA_SHAPE = 4.0
DROP = 0.02
#: name -> (asymmetry factors c_i, number of frames before dropping)
CASES = {
    "chain2_slow": ((0.0, 0.0), 2000),
    "chain3_asym": ((0.0, 0.3, 0.0), 3000),
    "chain5_slow": ((0.0, 0.0, 0.0, 0.0, 0.0), 4000),
}
#: the camera-only recording: its own seed, clock offset, noise and sampling
CAMERA_NAME = "chain3_camera"
CAMERA_SEED = 20261214
CAMERA_C = (0.0, 0.3, 0.0)
CAMERA_T0 = 120.0  # s, pump time of the camera's first frame (the file's time 0)
CAMERA_FRAMES = 3125  # frames before dropping
CAMERA_DROP = 0.04
CAMERA_SIGMA_R_REL = 0.015
V0 = 4.0 / 3.0 * math.pi * R0**3
RES = 8.0 * VISCOSITY * TUBE_LENGTH / (math.pi * TUBE_RADIUS**4)


def tension(lam: np.ndarray | float) -> np.ndarray:
    """T(lam) = 2 sum mu_k (lam^(a_k - 3) - lam^(-2 a_k - 3)), Pa."""
    lam = np.asarray(lam, dtype=float)
    return sum(
        2 * m * (lam ** (a - 3) - lam ** (-2 * a - 3)) for m, a in zip(MU, ALPHA, strict=True)
    )


def dtension(lam: float) -> float:
    return float(
        sum(
            2 * m * ((a - 3) * lam ** (a - 4) + (2 * a + 3) * lam ** (-2 * a - 4))
            for m, a in zip(MU, ALPHA, strict=True)
        )
    )


def limit_points() -> tuple[float, float]:
    """lam_A (maximum of T) and lam_B (the following minimum), by bracketed root finding."""
    grid = np.geomspace(1.0001, 50.0, 4000)
    slope = np.array([dtension(x) for x in grid])
    roots = [
        brentq(dtension, grid[i], grid[i + 1], xtol=1e-15)
        for i in np.nonzero(np.sign(slope[:-1]) != np.sign(slope[1:]))[0]
    ]
    return float(roots[0]), float(roots[1])


def protocol(c: tuple[float, ...], lam_a: float, lam_b: float) -> list[tuple[float, float, float]]:
    """Pieces (t0, t1, q): inflate, hold, deflate, with the targets described in the doc."""
    n = len(c)
    scale = D0 / R0
    p_a = max((1 + ci) * scale * float(tension(lam_a)) for ci in c)
    base = (1 + min(c)) * scale
    lam_big = brentq(lambda x: base * float(tension(x)) - p_a, lam_b, 100.0)
    v_hi = OVERSHOOT * ((n - 1) * V0 * lam_big**3 + V0 * lam_a**3)
    v_lo = n * V0 * FLOOR_STRETCH**3
    v_start = n * V0
    t1 = (v_hi - v_start) / RATE
    t2 = t1 + HOLD
    t3 = t2 + (v_hi - v_lo) / RATE
    return [(0.0, t1, RATE), (t1, t2, 0.0), (t2, t3, -RATE)]


def simulate(c: tuple[float, ...], pieces, lam_a: float, lam_b: float):
    """Volume ODE with Radau at rtol 1e-10; returns dense solutions and threshold crossings."""
    n = len(c)
    scale = np.array([(1 + ci) * D0 / R0 for ci in c])

    def pressures(v):
        return scale * tension(np.cbrt(v / V0))

    def make_rhs(q0):
        def rhs(t, v):
            p = pressures(v)
            flow = np.zeros(n + 1)
            flow[0] = q0
            flow[1:n] = (p[:-1] - p[1:]) / RES
            return flow[:-1] - flow[1:]

        return rhs

    events = []
    for j in range(n):
        for thr, name in ((lam_a, "lam_a"), (lam_b, "lam_b")):

            def ev(t, v, j=j, thr=thr):
                return math.cbrt(v[j] / V0) - thr

            ev.meta = (j, name)  # type: ignore[attr-defined]
            events.append(ev)
    v = np.full(n, V0)
    sols = []
    crossings = []
    for t0, t1, q in pieces:
        sol = solve_ivp(
            make_rhs(q),
            (t0, t1),
            v,
            method="Radau",
            rtol=1e-10,
            atol=1e-16,
            dense_output=True,
            events=events,
        )
        if sol.status != 0:
            raise RuntimeError(f"Radau failed on piece {t0}-{t1}: {sol.message}")
        for ev, times, states in zip(events, sol.t_events, sol.y_events, strict=True):
            j, name = ev.meta
            for te, ye in zip(times, states, strict=True):
                slope = make_rhs(q)(te, ye)[j]
                crossings.append((float(te), j, name, 1 if slope > 0 else -1))
        sols.append((t0, t1, sol.sol))
        v = sol.y[:, -1]
    crossings.sort()
    return sols, crossings, pressures


def label(n: int, crossings) -> tuple[list[str], list[dict]]:
    bits = [0] * n
    states = ["".join(map(str, bits[::-1]))]
    trans = []
    for t, j, name, d in crossings:
        new = 1 if d > 0 else 0
        if new == bits[j]:
            continue
        before = "".join(map(str, bits[::-1]))
        bits[j] = new
        after = "".join(map(str, bits[::-1]))
        trans.append(
            {
                "time_s": t,
                "chamber": j + 1,
                "from": before,
                "to": after,
                "threshold": name,
                "direction": "rising" if d > 0 else "falling",
            }
        )
        states.append(after)
    return states, trans


def generate(name: str, c: tuple[float, ...], frames: int, rng: np.random.Generator):
    n = len(c)
    lam_a, lam_b = limit_points()
    pieces = protocol(c, lam_a, lam_b)
    sols, crossings, pressures = simulate(c, pieces, lam_a, lam_b)
    t_end = pieces[-1][1]
    gaps = rng.gamma(GAMMA_SHAPE, 1.0 / GAMMA_SHAPE, size=frames)
    t = np.concatenate(([0.0], np.cumsum(gaps)))
    t = t[t < t[-1]] * (t_end / t[-1])
    keep = rng.random(t.size) >= DROP
    keep[0] = True
    t = t[keep]
    starts = np.array([p[0] for p in pieces])
    which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(pieces) - 1)
    v = np.empty((t.size, n))
    for k in range(len(pieces)):
        sel = which == k
        if sel.any():
            v[sel] = sols[k][2](t[sel]).T
    inflow = np.array([pieces[k][2] for k in which])
    lam = np.cbrt(v / V0)
    p = np.array([pressures(row) for row in v])
    r = lam * R0
    sd_r = np.sqrt(SIGMA_R0**2 + (SIGMA_R_REL * r) ** 2)
    lam_meas = (r + rng.normal(size=r.shape) * sd_r) / R0
    sd_p = np.sqrt(SIGMA_P0**2 + (SIGMA_P_REL * p) ** 2)
    p_meas = p + rng.normal(size=p.shape) * sd_p
    states, trans = label(n, crossings)

    header = [
        f"# {name}: SYNTHETIC recording of a chain of {n} chambers, made by "
        "scripts/make_synthetic_recordings.py",
        f"# (seed {SEED}); truth in {name}_truth.json. Paper chain (Ben-Haim et al.): 3-term Ogden",
        "# law mu = 0.63/0.0012/-0.01 MPa, alpha = 1.3/5/-2; r0 = 10 mm, d0 = 0.3 mm; "
        f"asymmetry c = {list(c)};",
        "# tubes 0.4 m x 1.5 mm radius; glycerol 1.2 Pa s, 1260 kg/m^3. Protocol: inflate at "
        "3e-9 m^3/s, hold 2e4 s, deflate.",
        "# Irregular frames; stretch from a tracked radius (sd 0.05 mm + 0.5 %), pressure sd "
        "50 Pa + 1 %; inflow = commanded pump flow.",
    ]
    cols = ["time [s]", "inflow [m^3/s]"]
    cols += [f"stretch_{i + 1}" for i in range(n)]
    cols += [f"pressure_{i + 1} [Pa]" for i in range(n)]
    lines = header + [",".join(cols)]
    for k in range(t.size):
        row = [f"{t[k]:.3f}", f"{inflow[k]:.6g}"]
        row += [f"{x:.6f}" for x in lam_meas[k]]
        row += [f"{x:.1f}" for x in p_meas[k]]
        lines.append(",".join(row))
    csv_text = "\n".join(lines) + "\n"

    truth = {
        "name": name,
        "synthetic": True,
        "script": "scripts/make_synthetic_recordings.py",
        "seed": SEED,
        "law": {
            "law": "ogden3",
            "params": {
                "mu_1": MU[0],
                "mu_2": MU[1],
                "mu_3": MU[2],
                "alpha_1": ALPHA[0],
                "alpha_2": ALPHA[1],
                "alpha_3": ALPHA[2],
            },
        },
        "chambers": [{"r0_m": R0, "d0_m": D0, "c": ci} for ci in c],
        "tubes": [{"length_m": TUBE_LENGTH, "radius_m": TUBE_RADIUS}] * (n - 1),
        "fluid": {"viscosity_Pa_s": VISCOSITY, "density_kg_m3": DENSITY},
        "initial_stretch": [1.0] * n,
        "limit_points": {"lam_a": lam_a, "lam_b": lam_b},
        "protocol": [{"t0_s": a, "t1_s": b, "inflow_m3_s": q} for a, b, q in pieces],
        "protocol_rule": (
            f"inflate at {RATE:g} m^3/s until the total volume is {OVERSHOOT} x the volume at "
            f"which the last chamber snaps; hold {HOLD:g} s; deflate at {-RATE:g} m^3/s until "
            f"N V0 {FLOOR_STRETCH}^3"
        ),
        "solver": {"method": "scipy Radau", "rtol": 1e-10, "atol_m3": 1e-16},
        "sampling": {
            "frames_before_drop": frames,
            "gap_distribution": f"Gamma(shape={GAMMA_SHAPE})",
            "dropped_fraction": DROP,
            "rows": int(t.size),
        },
        "noise": {
            "stretch": "radius + N(0, sqrt((0.05 mm)^2 + (0.005 r)^2)), divided by r0",
            "pressure": "p + N(0, sqrt((50 Pa)^2 + (0.01 p)^2))",
            "inflow": "exact (commanded)",
        },
        "labelling": (
            "bit = direction of the last threshold crossed (rising past lam_A or lam_B -> 1, "
            "falling below either -> 0); chamber 1 rightmost"
        ),
        "states": states,
        "transitions": trans,
    }
    truth_text = json.dumps(truth, indent=2) + "\n"
    return csv_text, truth_text


def generate_camera(rng: np.random.Generator) -> tuple[str, str]:
    """The camera-only recording chain3_camera (see the module docstring): CSV and truth text."""
    name, c = CAMERA_NAME, CAMERA_C
    n = len(c)
    lam_a, lam_b = limit_points()
    pieces = protocol(c, lam_a, lam_b)
    sols, crossings, _ = simulate(c, pieces, lam_a, lam_b)
    t_end = pieces[-1][1]
    span = t_end - CAMERA_T0
    gaps = rng.gamma(GAMMA_SHAPE, 1.0 / GAMMA_SHAPE, size=CAMERA_FRAMES)
    tc = np.concatenate(([0.0], np.cumsum(gaps)))
    tc = tc[tc < tc[-1]] * (span / tc[-1])  # camera time, s; the last frame before t_end
    keep = rng.random(tc.size) >= CAMERA_DROP
    keep[0] = True  # the first frame defines the file's time 0
    tc = tc[keep]
    t = tc + CAMERA_T0  # pump time
    starts = np.array([p[0] for p in pieces])
    which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(pieces) - 1)
    v = np.empty((t.size, n))
    for k in range(len(pieces)):
        sel = which == k
        if sel.any():
            v[sel] = sols[k][2](t[sel]).T
    inflow = np.array([pieces[k][2] for k in which])
    lam = np.cbrt(v / V0)
    r = lam * R0
    r_meas = r + rng.normal(size=r.shape) * (CAMERA_SIGMA_R_REL * r)
    states, trans = label(n, crossings)
    for tr in trans:
        tr["camera_time_s"] = tr["time_s"] - CAMERA_T0
    v_start = sols[0][2](CAMERA_T0)

    header = [
        f"# {name}: SYNTHETIC camera-only recording of a chain of {n} chambers, made by "
        "scripts/make_synthetic_recordings.py",
        f"# (seed {CAMERA_SEED}); truth in {name}_truth.json. Paper chain (Ben-Haim et al.): "
        "3-term Ogden law mu = 0.63/0.0012/-0.01 MPa,",
        f"# alpha = 1.3/5/-2; r0 = 10 mm (needed to read the radii), d0 = 0.3 mm; asymmetry "
        f"c = {list(c)}; tubes 0.4 m x 1.5 mm radius;",
        "# glycerol 1.2 Pa s, 1260 kg/m^3. Protocol: inflate at 3e-9 m^3/s, hold 2e4 s, deflate "
        "(as chain3_asym).",
        f"# CAMERA CLOCK: time is camera time; the camera's first frame (time 0) is at pump time "
        f"{CAMERA_T0:g} s.",
        "# Irregular frames; tracked radius in mm with sd 1.5 % of r; no pressure; "
        "inflow = commanded pump flow at the frame's pump time.",
    ]
    cols = ["time [s]", "inflow [m^3/s]"] + [f"radius_{i + 1} [mm]" for i in range(n)]
    lines = header + [",".join(cols)]
    for k in range(tc.size):
        row = [f"{tc[k]:.3f}", f"{inflow[k]:.6g}"]
        row += [f"{x * 1e3:.3f}" for x in r_meas[k]]
        lines.append(",".join(row))
    csv_text = "\n".join(lines) + "\n"

    truth = {
        "name": name,
        "synthetic": True,
        "script": "scripts/make_synthetic_recordings.py",
        "seed": CAMERA_SEED,
        "same_chain_as": "chain3_asym",
        "clock_offset_s": CAMERA_T0,
        "clock": (
            "the file's time column is camera time; pump time = camera time + clock_offset_s. "
            "protocol, states and transitions (time_s) are in pump time; each transition also "
            "gives camera_time_s"
        ),
        "law": {
            "law": "ogden3",
            "params": {
                "mu_1": MU[0],
                "mu_2": MU[1],
                "mu_3": MU[2],
                "alpha_1": ALPHA[0],
                "alpha_2": ALPHA[1],
                "alpha_3": ALPHA[2],
            },
        },
        "chambers": [{"r0_m": R0, "d0_m": D0, "c": ci} for ci in c],
        "tubes": [{"length_m": TUBE_LENGTH, "radius_m": TUBE_RADIUS}] * (n - 1),
        "fluid": {"viscosity_Pa_s": VISCOSITY, "density_kg_m3": DENSITY},
        "initial_stretch": [1.0] * n,
        "state_at_clock_start": {
            "pump_time_s": CAMERA_T0,
            "stretch": [float(x) for x in np.cbrt(v_start / V0)],
            "volume_m3": [float(x) for x in v_start],
        },
        "limit_points": {"lam_a": lam_a, "lam_b": lam_b},
        "protocol": [{"t0_s": a, "t1_s": b, "inflow_m3_s": q} for a, b, q in pieces],
        "protocol_rule": (
            f"inflate at {RATE:g} m^3/s until the total volume is {OVERSHOOT} x the volume at "
            f"which the last chamber snaps; hold {HOLD:g} s; deflate at {-RATE:g} m^3/s until "
            f"N V0 {FLOOR_STRETCH}^3 (pump time)"
        ),
        "solver": {"method": "scipy Radau", "rtol": 1e-10, "atol_m3": 1e-16},
        "sampling": {
            "frames_before_drop": CAMERA_FRAMES,
            "gap_distribution": f"Gamma(shape={GAMMA_SHAPE})",
            "dropped_fraction": CAMERA_DROP,
            "first_frame_pump_time_s": CAMERA_T0,
            "rows": int(tc.size),
        },
        "noise": {
            "radius": (
                "r + N(0, (0.015 r)^2), independent per frame and chamber; written in mm "
                "to 3 decimals (stretch = radius / r0, r0 = 10 mm)"
            ),
            "radius_rel_sd": CAMERA_SIGMA_R_REL,
            "pressure": "not recorded (camera only)",
            "inflow": "exact (commanded flow at the frame's pump time)",
        },
        "labelling": (
            "bit = direction of the last threshold crossed (rising past lam_A or lam_B -> 1, "
            "falling below either -> 0); chamber 1 rightmost"
        ),
        "states": states,
        "transitions": trans,
    }
    truth_text = json.dumps(truth, indent=2) + "\n"
    return csv_text, truth_text


#: --check: relative tolerance on the truth files' floats. Event times located by Radau differ
#: in their last digits between numpy/scipy builds (seen: 2.5e-15 relative); the CSVs, rounded
#: far above that, are compared byte for byte.
CHECK_RTOL = 1e-9


def same_truth(a: object, b: object, where: str = "") -> str | None:
    """None if two parsed truth files agree (floats within CHECK_RTOL), else where they differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            return f"{where}: keys {list(a)} != {list(b)}"
        for k in a:
            if (d := same_truth(a[k], b[k], f"{where}/{k}")) is not None:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: {len(a)} != {len(b)} entries"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if (d := same_truth(x, y, f"{where}[{i}]")) is not None:
                return d
        return None
    if isinstance(a, float) and isinstance(b, float):
        return (
            None
            if math.isclose(a, b, rel_tol=CHECK_RTOL, abs_tol=0.0)
            else f"{where}: {a!r} != {b!r}"
        )
    return None if (type(a) is type(b) and a == b) else f"{where}: {a!r} != {b!r}"


def up_to_date(path: Path, text: str) -> str | None:
    """None if the committed file matches the generated text (see CHECK_RTOL), else why not."""
    if not path.exists():
        return "missing"
    old = path.read_text("utf-8")
    if path.suffix != ".json":
        return None if old == text else "differs"
    return same_truth(json.loads(old), json.loads(text))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    root = Path(__file__).resolve().parents[1]
    parser.add_argument("--out", type=Path, default=root / "data" / "recordings")
    parser.add_argument("--check", action="store_true", help="compare with the files in --out")
    parser.add_argument(
        "--force", action="store_true", help="rewrite files that --check would accept too"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    rng = np.random.default_rng(SEED)
    files: dict[Path, str] = {}
    for name, (c, frames) in CASES.items():
        csv_text, truth_text = generate(name, c, frames, rng)
        files[args.out / f"{name}.csv"] = csv_text
        files[args.out / f"{name}_truth.json"] = truth_text
        logger.info("%s: %s", name, " -> ".join(json.loads(truth_text)["states"]))
    csv_text, truth_text = generate_camera(np.random.default_rng(CAMERA_SEED))
    files[args.out / f"{CAMERA_NAME}.csv"] = csv_text
    files[args.out / f"{CAMERA_NAME}_truth.json"] = truth_text
    logger.info("%s: %s", CAMERA_NAME, " -> ".join(json.loads(truth_text)["states"]))
    if args.check:
        stale = {p: why for p, t in files.items() if (why := up_to_date(p, t)) is not None}
        for p, why in stale.items():
            logger.error("stale or missing: %s (%s)", p, why)
        return 1 if stale else 0
    args.out.mkdir(parents=True, exist_ok=True)
    for p, t in files.items():
        if not args.force and up_to_date(p, t) is None:
            logger.info("up to date, left as it is: %s", p)  # keeps committed bytes
            continue
        write_text_atomic(p, t, newline="").chmod(0o644)  # mkstemp makes it 0600
        logger.info("wrote %s", p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
