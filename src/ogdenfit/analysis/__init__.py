"""Analysis of simulated chains against recordings: replay, comparison, trajectory fits.

- :func:`~ogdenfit.analysis.recording_replay.replay`: simulate a chain under a recording's own pump,
  from the recording's first frame.
- :func:`~ogdenfit.analysis.comparison.compare`: a trajectory against a recording
  (:class:`~ogdenfit.analysis.comparison.Comparison`: per-chamber errors, state sequences,
  transition times, clock offset).
- :func:`~ogdenfit.analysis.trajectory_fit.fit_trajectory`: least squares with the simulator
  in the loop for what only a trajectory can tell (asymmetry factors, viscosity, tubes, clock).
- :func:`~ogdenfit.analysis.state_graph.transition_graph`: where slow inflation and slow
  deflation lead from every binary state of a chain, by simulation from rest.

The modules are imported on first use of their names.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY: dict[str, str] = {
    "replay": "ogdenfit.analysis.recording_replay",
    "compare": "ogdenfit.analysis.comparison",
    "Comparison": "ogdenfit.analysis.comparison",
    "fit_trajectory": "ogdenfit.analysis.trajectory_fit",
    "TrajectoryFit": "ogdenfit.analysis.trajectory_fit",
    "transition_graph": "ogdenfit.analysis.state_graph",
    "plan": "ogdenfit.analysis.input_planner",
    "Plan": "ogdenfit.analysis.input_planner",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    module_name = _LAZY.get(name)
    if module_name is None:
        raise AttributeError(f"module 'ogdenfit.analysis' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
