"""The bundled recordings' truth files, and the chain and programmed pump each describes.

Every bundled recording (``data/recordings/<name>.csv``) has ``<name>_truth.json`` beside it,
written by ``scripts/make_synthetic_recordings.py`` from an independent solver (scipy's
Radau): the law, the chambers, tubes and fluid, the programmed protocol, the states and
transitions. The tests compare ogdenfit's results on the recording with these.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import ogdenfit as of

#: the bundled recordings and their truth files
RECORDINGS = Path(__file__).resolve().parents[2] / "data" / "recordings"


def truth_of(name: str) -> dict[str, Any]:
    """The truth file of the bundled recording ``name``."""
    return json.loads((RECORDINGS / f"{name}_truth.json").read_text(encoding="utf-8"))


def truth_chain(truth: dict[str, Any]) -> of.Chain:
    """The chain the truth file describes (its law, chambers with their c, tubes, fluid)."""
    law = of.laws.from_dict(truth["law"])
    chambers = [of.Chamber(law, r0=c["r0_m"], d0=c["d0_m"], c=c["c"]) for c in truth["chambers"]]
    tubes = [of.Tube(t["length_m"], t["radius_m"]) for t in truth["tubes"]]
    fluid = of.Fluid(truth["fluid"]["viscosity_Pa_s"], truth["fluid"]["density_kg_m3"])
    return of.Chain(chambers, tubes=tubes, fluid=fluid)


def truth_protocol(truth: dict[str, Any]) -> of.Protocol:
    """The programmed pump of the truth file (piecewise-constant steps, pump time)."""
    return of.Protocol.steps([(p["inflow_m3_s"], p["t1_s"] - p["t0_s"]) for p in truth["protocol"]])
