"""Synthetic calibration data for the tests, from formulas written out here.

The generators do not call the library's laws: the pressures and stresses are the textbook
closed forms (Ogden 1972; Gent 1996; thin sphere p = (1 + c)(d0/r0) T). The tests in
``fitting/test_fit_synth.py`` check that these closed forms agree with the library, so a fit
that recovers the truth recovers it from data made independently of the code under test.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ogdenfit.data import CalibrationData, ChamberInfo

COLUMNS = ["chamber", "kind", "stretch", "value_Pa", "branch", "sigma_Pa"]


def ogden_tension(lam, mu, alpha):
    """T = 2 sum mu_k (lam^(a_k - 3) - lam^(-2 a_k - 3)), Pa."""
    lam = np.asarray(lam, dtype=float)
    return sum(
        2 * m * (lam ** (a - 3) - lam ** (-2 * a - 3)) for m, a in zip(mu, alpha, strict=True)
    )


def ogden_stress(lam, mu, alpha, mode):
    """Nominal stress of incompressible Ogden material, Pa."""
    lam = np.asarray(lam, dtype=float)
    lateral = {"uniaxial": -0.5, "equibiaxial": -2.0, "planar": -1.0}[mode]
    return sum(
        m * (lam ** (a - 1) - lam ** (lateral * a - 1)) for m, a in zip(mu, alpha, strict=True)
    )


def gent_stress(lam, mu, jm, mode):
    """Nominal stress of Gent material: P = mu (lam - lam_3^2/lam) / (1 - x/jm) for the path."""
    lam = np.asarray(lam, dtype=float)
    if mode == "uniaxial":
        x = lam**2 + 2 / lam - 3
        return mu * (lam - lam**-2) / (1 - x / jm)
    if mode == "equibiaxial":
        x = 2 * lam**2 + lam**-4 - 3
        return mu * (lam - lam**-5) / (1 - x / jm)
    x = lam**2 + lam**-2 - 2
    return mu * (lam - lam**-3) / (1 - x / jm)


def gent_tension(lam, mu, jm):
    """T = 2 mu (lam^-1 - lam^-7) / (1 - x/jm), x = 2 lam^2 + lam^-4 - 3."""
    lam = np.asarray(lam, dtype=float)
    x = 2 * lam**2 + lam**-4 - 3
    return 2 * mu * (lam**-1 - lam**-7) / (1 - x / jm)


#: the bundled synthetic set's chambers: id -> (r0 m, d0 m, c)
CHAMBERS = {
    "A": (0.010, 3.0e-4, 0.0),
    "B": (0.0104, 3.1e-4, 0.10),
    "C": (0.0097, 2.9e-4, 0.30),
    "D": (0.0102, 3.0e-4, -0.15),
}


def balloon_data(tension, rng, chambers=CHAMBERS, lam_max=4.0, n_load=41, sigma0=50.0, rel=0.01):
    """Loading + unloading inflation of several chambers, noise sd sqrt(sigma0^2 + (rel p)^2)."""
    rows = []
    for cid, (r0, d0, c) in chambers.items():
        load = np.linspace(1.0, lam_max, n_load)
        unload = 0.5 * (load[1:] + load[:-1])[::-1]
        for branch, lam in (("loading", load), ("unloading", unload)):
            jitter = rng.uniform(-0.01, 0.01, lam.size)
            if branch == "loading":
                jitter[0] = 0.0
            lam = lam + jitter
            p = (1 + c) * d0 / r0 * tension(lam)
            sig = np.sqrt(sigma0**2 + (rel * p) ** 2)
            obs = p + sig * rng.standard_normal(lam.size)
            rows += [
                (cid, "inflation", a, b, branch, s) for a, b, s in zip(lam, obs, sig, strict=True)
            ]
    frame = pd.DataFrame(rows, columns=COLUMNS)
    infos = {cid: ChamberInfo(cid, r0, d0, "synthetic") for cid, (r0, d0, _) in chambers.items()}
    return CalibrationData(frame, infos, name="synthetic-balloons")


def stress_data(stress, rng, sd, modes=("uniaxial", "equibiaxial", "planar"), n=20, lam_max=None):
    """Nominal stress in several modes, homoscedastic noise of sd ``sd`` Pa (sigma not given)."""
    lam_max = lam_max or {"uniaxial": 6.0, "equibiaxial": 4.0, "planar": 4.5}
    rows = []
    for mode in modes:
        lam = np.linspace(1.05, lam_max[mode], n)
        val = stress(lam, mode) + sd * rng.standard_normal(n)
        rows += [("specimen", mode, a, b, "loading", np.nan) for a, b in zip(lam, val, strict=True)]
    return CalibrationData(pd.DataFrame(rows, columns=COLUMNS), name="synthetic-stress")
