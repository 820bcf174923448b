"""The paper's chamber, tube and fluid (Ben-Haim, Salem, Or & Gat): one definition for all tests.

The chambers are thin latex spheres of stress-free radius 10 mm and wall 0.3 mm with the
three-term Ogden law the paper fits (its ``s_k`` are the ``mu_k``); the tubes are 0.4 m long
with a 1.5 mm radius and carry glycerol. ``conftest.py`` offers them as fixtures.
"""

from __future__ import annotations

import ogdenfit as of

#: the paper's Ogden moduli (Pa) and exponents
PAPER_MU = (0.63e6, 0.0012e6, -0.01e6)
PAPER_ALPHA = (1.3, 5.0, -2.0)
PAPER_LAW = of.Ogden(mu=PAPER_MU, alpha=PAPER_ALPHA)

#: stress-free radius and wall thickness of a chamber, m
R0, D0 = 0.01, 3e-4
PAPER_CHAMBER = of.Chamber(PAPER_LAW, r0=R0, d0=D0)

TUBE = of.Tube(length=0.4, radius=1.5e-3)
GLYCEROL = of.Fluid(viscosity=1.2, density=1260.0)


def paper_chain(n, *, tube=TUBE, fluid=GLYCEROL, chamber=PAPER_CHAMBER):
    """``n`` identical paper chambers in series, joined by ``tube`` (one for every joint)."""
    return of.Chain([chamber] * n, tubes=tube, fluid=fluid)
