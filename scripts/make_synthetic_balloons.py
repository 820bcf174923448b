#!/usr/bin/env python
"""Make the bundled synthetic balloon calibration set from a known truth (seeded, reproducible).

Truth: one latex-like two-term Ogden law, four chambers A-D with their own measured r0, d0 and
asymmetry factors c (A is the reference, c = 0), so that chamber i holds

    p_i(lam) = (1 + c_i) (d0_i / r0_i) 2 sum_k mu_k (lam^(alpha_k - 3) - lam^(-2 alpha_k - 3)).

Protocol: quasi-static, volume-controlled inflation in steps (every step waits for rest, so the
falling part of p(lam) between the limit points is recorded too): 41 loading points at target
stretches 1.000, 1.075, ..., 4.000 and 40 unloading points half a step in between
(3.9625, ..., 1.0375), every target but the first moved by a uniform jitter of +-0.01.

Sensors: a video tracker gives the diameter, written in mm rounded to 1 um (the truth pressure is
computed from the written diameter, so the stretch is exact); a pressure transducer gives the
gauge pressure with independent Gaussian noise of standard deviation
sigma = sqrt(sigma0^2 + (rel * p)^2), sigma0 = 50 Pa (0.125 % of a 40 kPa full scale) and
rel = 1 % of the reading (computed from the true pressure; written in the sigma column).
Pressures and sigmas are written in kPa rounded to 0.1 Pa.

Usage::

    python scripts/make_synthetic_balloons.py            # (re)write data/synthetic_balloons*
    python scripts/make_synthetic_balloons.py --check    # exit 1 if the committed files differ
    python scripts/make_synthetic_balloons.py --out DIR  # write into DIR instead of data/

Only numpy and scipy are used (not ogdenfit), so the data do not depend on the code they test.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

logger = logging.getLogger("make_synthetic_balloons")

SEED = 20240917
NAME = "synthetic_balloons"
MU = (4.0e5, 7.0e3)  # Pa
ALPHA = (1.3, 5.0)
#: id -> (r0 in mm, d0 in mm, asymmetry factor c)
CHAMBERS = {
    "A": (10.0, 0.30, 0.0),
    "B": (10.4, 0.31, 0.10),
    "C": (9.7, 0.29, 0.30),
    "D": (10.2, 0.30, -0.15),
}
LOADING = np.round(np.linspace(1.0, 4.0, 41), 10)
UNLOADING = np.round(np.linspace(3.9625, 1.0375, 40), 10)
JITTER = 0.01
SIGMA0_PA = 50.0
REL = 0.01
FULL_SCALE_PA = 40e3


def tension(lam: np.ndarray) -> np.ndarray:
    """T(lam) = 2 sum mu_k (lam^(a_k - 3) - lam^(-2 a_k - 3)), Pa (thin-sphere tension / d0*r0)."""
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


def limit_points(lam_max: float = 10.0) -> tuple[float, float]:
    """(lam_A, lam_B): the maximum and the following minimum of T(lam), by bracketing dT/dlam."""
    grid = np.linspace(1.0 + 1e-9, lam_max, 20001)
    d = np.array([dtension(x) for x in grid])
    roots = [
        brentq(dtension, grid[i], grid[i + 1], xtol=1e-14)
        for i in np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))
    ]
    if len(roots) < 2:
        raise RuntimeError(f"the truth law is not bistable below lam = {lam_max}: {roots}")
    return roots[0], roots[1]


def generate() -> tuple[str, str]:
    """CSV text and truth-JSON text of the data set."""
    rng = np.random.default_rng(SEED)
    lam_a, lam_b = limit_points()
    rows = []
    truth_chambers = {}
    for cid, (r0_mm, d0_mm, c) in CHAMBERS.items():
        scale = (1 + c) * d0_mm / r0_mm
        for branch, targets in (("loading", LOADING), ("unloading", UNLOADING)):
            jitter = rng.uniform(-JITTER, JITTER, size=len(targets))
            if branch == "loading":
                jitter[0] = 0.0  # the first point is the stress-free state
            lam_target = targets + jitter
            diameter_mm = np.round(2 * r0_mm * lam_target, 3)
            lam = diameter_mm / (2 * r0_mm)
            p_true = scale * tension(lam)
            sigma = np.sqrt(SIGMA0_PA**2 + (REL * p_true) ** 2)
            p_obs = p_true + sigma * rng.standard_normal(len(lam))
            for dmm, p, s in zip(diameter_mm, p_obs, sigma, strict=True):
                rows.append(
                    f"{cid},{branch},{r0_mm:.2f},{d0_mm:.3f},{dmm:.3f},{p / 1e3:.4f},{s / 1e3:.4f}"
                )
        truth_chambers[cid] = {
            "r0_m": r0_mm * 1e-3,
            "d0_m": d0_mm * 1e-3,
            "c": c,
            "lam_a": lam_a,
            "p_a_Pa": float(scale * tension(lam_a)),
            "lam_b": lam_b,
            "p_b_Pa": float(scale * tension(lam_b)),
        }
    header = [
        "# SYNTHETIC data (not measured): inflation of four latex-like chambers A-D, loading and",
        "# unloading, made by scripts/make_synthetic_balloons.py (seed "
        f"{SEED}) from the truth in {NAME}_truth.json:",
        f"# Ogden law mu = {list(MU)} Pa, alpha = {list(ALPHA)}; p = (1 + c) (d0/r0) T(lam), "
        "c = 0 (A), 0.10 (B), 0.30 (C), -0.15 (D).",
        f"# Bistable window: lam_A = {lam_a:.4f} (pressure maximum), lam_B = {lam_b:.4f} "
        "(minimum). Diameter exact to 1 um; pressure noise",
        "# Gaussian, sigma = sqrt((50 Pa)^2 + (1% of p)^2), given per point in the sigma column.",
    ]
    columns = "chamber,branch,r0 [mm],d0 [mm],diameter [mm],pressure [kPa],sigma [kPa]"
    csv_text = "\n".join([*header, columns, *rows]) + "\n"
    truth = {
        "dataset": NAME,
        "synthetic": True,
        "script": "scripts/make_synthetic_balloons.py",
        "seed": SEED,
        "law": {
            "law": f"ogden{len(MU)}",
            "params": {
                **{f"mu_{k + 1}": m for k, m in enumerate(MU)},
                **{f"alpha_{k + 1}": a for k, a in enumerate(ALPHA)},
            },
        },
        "mu_Pa": list(MU),
        "alpha": list(ALPHA),
        "reference_chamber": "A",
        "chambers": truth_chambers,
        "pressure_model": (
            "p = (1 + c) (d0/r0) * 2 sum_k mu_k (lam^(alpha_k-3) - lam^(-2 alpha_k-3))"
        ),
        "noise": {
            "pressure": "independent Gaussian, sd = sqrt(sigma0^2 + (rel * p_true)^2)",
            "sigma0_Pa": SIGMA0_PA,
            "rel": REL,
            "sensor_full_scale_Pa": FULL_SCALE_PA,
            "diameter": "none (written to 1 um; the truth pressure uses the written diameter)",
            "rounding": "pressure and sigma written in kPa to 4 decimals (0.1 Pa)",
        },
        "protocol": {
            "loading_targets": [float(LOADING[0]), float(LOADING[-1]), len(LOADING)],
            "unloading_targets": [float(UNLOADING[0]), float(UNLOADING[-1]), len(UNLOADING)],
            "jitter": JITTER,
            "description": "quasi-static volume-controlled steps; hysteresis-free truth",
        },
    }
    truth_text = json.dumps(truth, indent=2, sort_keys=False) + "\n"
    return csv_text, truth_text


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    root = Path(__file__).resolve().parents[1]
    parser.add_argument("--out", type=Path, default=root / "data", help="output folder")
    parser.add_argument("--check", action="store_true", help="compare with the files in --out")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    csv_text, truth_text = generate()
    files = {args.out / f"{NAME}.csv": csv_text, args.out / f"{NAME}_truth.json": truth_text}
    if args.check:
        stale = [p for p, t in files.items() if not p.exists() or p.read_text("utf-8") != t]
        for p in stale:
            logger.error("%s differs from what the script makes", p)
        return 1 if stale else 0
    args.out.mkdir(parents=True, exist_ok=True)
    for path, text in files.items():
        _write_atomic(path, text)
        logger.info("wrote %s", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
