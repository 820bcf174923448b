"""A fitted model's residual, rebuilt: the :class:`~ogdenfit.fitting.problem.Problem` of
its fit.

A :class:`~ogdenfit.model.FittedModel` records how its fit was set up (weighting, branches,
relative floor, geometry, reference chamber, asymmetry, scale, fixed parameters, law slot);
:func:`model_problem` rebuilds that residual on data, so that sampling a saved model
(:func:`ogdenfit.sample`) samples exactly what least squares minimised.
"""

from __future__ import annotations

import warnings
from typing import Any

from ogdenfit.fitting.observations import as_observations
from ogdenfit.fitting.problem import Problem
from ogdenfit.model import FittedModel


def recorded_setting(model: FittedModel, key: str) -> Any:
    """A recorded fit setting, or what the fitted names imply (files without settings)."""
    if key in model.settings:
        return model.settings[key]
    names = tuple(model.names) + tuple(model.fixed)
    law_names = [n for n in names if not n.startswith("c[") and n != "scale"]
    suffixed = [n for n in law_names if n.endswith("]") and "[" in n]
    if key == "per_chamber_law":
        return bool(suffixed)
    if key == "slot":
        return suffixed[0].rsplit("[", 1)[1][:-1] if suffixed else "*"
    if key == "asymmetry":
        return any(n.startswith("c[") for n in names)
    if key == "fit_scale":
        return "scale" in names
    return {"branches": "both", "relative_floor": 0.01}[key]


def model_problem(model: FittedModel, data: Any, **overrides: Any) -> Problem:
    """The residual this model was fitted on, rebuilt on ``data``: a
    :class:`~ogdenfit.fitting.problem.Problem` whose :attr:`~Problem.names` are this
    model's :attr:`~ogdenfit.model.FittedModel.names` (so
    :attr:`~ogdenfit.model.FittedModel.values` is its least-squares optimum).

    The model's weighting, branches, relative floor, geometry, reference chamber,
    asymmetry factors, scale, fixed parameters and law slot are used
    (:attr:`~ogdenfit.model.FittedModel.settings`); for a model of one chamber of a
    per-chamber fit only that chamber's points are taken.

    Parameters
    ----------
    data : calibration data
        The data it was fitted to (anything :func:`ogdenfit.fit` takes: a file, a
        CalibrationData, ...).
    **overrides
        Keyword arguments of :class:`Problem` replacing the recorded ones (``kind`` for
        data without a kind column, ``branches``, ``weighting``, ...).

    Raises
    ------
    ValueError
        The data give a fit with other parameters than this model's (another law slot,
        chambers without data, ...).

    Warns
    -----
    UserWarning
        The data (after the branch selection and with the model's geometry) are not the
        points the model was fitted to (their SHA-256 differs): the model's values are
        then not the optimum of this problem.
    """
    opts = dict(overrides)
    kind = opts.pop("kind", None)
    branches = opts.pop("branches", recorded_setting(model, "branches"))
    per_chamber = bool(opts.pop("per_chamber_law", recorded_setting(model, "per_chamber_law")))
    obs = as_observations(data, kind=kind, branches=branches)
    missing = [c for c in model.geometry if c not in obs.chambers]
    if missing:
        raise ValueError(
            f"these data have no chamber {', '.join(map(repr, missing))} of the {model.name} "
            f"model (fitted chambers: {', '.join(map(repr, model.geometry))}; chambers in "
            f"the data: {', '.join(map(repr, obs.chambers))}): is this the data it was "
            "fitted to?"
        )
    if model.geometry:  # the geometry the fit used
        obs = as_observations(
            obs,
            r0={k: v[0] for k, v in model.geometry.items()},
            d0={k: v[1] for k, v in model.geometry.items()},
        )
    sha = model.provenance.get("data_sha256")
    if sha and sha != obs.sha256:
        unknown = (
            ""
            if model.settings
            else " (this model file does not record the fit's branches and relative floor;"
            " defaults assumed: pass branches=... if the fit used other ones)"
        )
        warnings.warn(
            f"these data differ from the data {model.name} was fitted to (sha256 "
            f"{obs.sha256[:12]} vs {str(sha)[:12]}): the model's values are not their "
            f"least-squares optimum (other data, branches or geometry?){unknown}",
            UserWarning,
            stacklevel=2,
        )
    if per_chamber:
        slot = str(recorded_setting(model, "slot"))
        if slot not in obs.chambers:
            raise ValueError(
                f"this {model.name} model is the law of chamber {slot!r} of a per-chamber "
                f"fit, but these data have no chamber {slot!r} (chambers: "
                f"{', '.join(map(repr, obs.chambers))})"
            )
        obs = obs.select(obs.chamber == slot)
    asym = bool(recorded_setting(model, "asymmetry"))
    kwargs: dict[str, Any] = {
        "weighting": model.fit.get("weighting", "auto"),
        "relative_floor": float(recorded_setting(model, "relative_floor")),
        "asymmetry": asym,
        "reference": model.reference if asym else None,
        "fit_scale": bool(recorded_setting(model, "fit_scale")),
        "per_chamber_law": per_chamber,
        "fixed": dict(model.fixed) or None,
    }
    kwargs.update(opts)
    problem = Problem(model.law, obs, **kwargs)
    if tuple(problem.names) != tuple(model.names):
        raise ValueError(
            f"the model's fitted parameters {list(model.names)} do not match the parameters "
            f"of a fit of {model.name} to these data {list(problem.names)}: is this the data "
            "the model was fitted to?"
        )
    return problem
