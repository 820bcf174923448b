"""ogdenfit: hyperelastic calibration and chain simulation for inflatable rubber chambers.

The public names are listed in ``__all__``. Light pieces (laws, chambers) are imported
eagerly; everything else is imported on first use, so that a run only pays for the
stages it needs (a scene without sampling never imports emcee).
"""

from __future__ import annotations

import importlib
from typing import Any

from ogdenfit._version import __version__
from ogdenfit.chamber import Chamber, LimitPoints
from ogdenfit.laws import Gent, MooneyRivlin, NeoHookean, Ogden, Yeoh

# public name -> module that defines it (imported lazily on first attribute access)
_LAZY: dict[str, str] = {
    "laws": "ogdenfit.laws",
    "datasets": "ogdenfit.datasets",
    "load_calibration": "ogdenfit.data",
    "load_calibration_or_dataset": "ogdenfit.fitting_data",
    "load_recording": "ogdenfit.data",
    "CalibrationData": "ogdenfit.data",
    "Recording": "ogdenfit.data",
    "fit": "ogdenfit.fitting",
    "compare_laws": "ogdenfit.fitting",
    "FitResult": "ogdenfit.results",
    "FittedModel": "ogdenfit.results",
    "Posterior": "ogdenfit.posterior",
    "load_posterior": "ogdenfit.posterior",
    "priors": "ogdenfit.priors",
    "load_model": "ogdenfit.results",
    "sample": "ogdenfit.sampling",
    "Chain": "ogdenfit.chain",
    "Tube": "ogdenfit.chain",
    "Fluid": "ogdenfit.chain",
    "Protocol": "ogdenfit.chain",
    "simulate": "ogdenfit.simulate",
    "Trajectory": "ogdenfit.simulate",
    "compare": "ogdenfit.compare",
}

#: public names that are submodules themselves (all others are attributes of their module)
_SUBMODULES = frozenset({"laws", "datasets"})

__all__ = [
    "__version__",
    "Chamber",
    "LimitPoints",
    "Gent",
    "MooneyRivlin",
    "NeoHookean",
    "Ogden",
    "Yeoh",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    module_name = _LAZY.get(name)
    if module_name is None:
        raise AttributeError(f"module 'ogdenfit' has no attribute {name!r}")
    module = importlib.import_module(module_name)
    value = module if name in _SUBMODULES else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
