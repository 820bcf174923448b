"""Results of a calibration: :class:`FitResult`, :class:`FittedModel`, :func:`load_model`.

Both are immutable and self-describing. A :class:`FittedModel` is a law with its fitted
parameters, their covariance and provenance; it offers the whole law interface (``tension``,
``nominal_stress``, ``param_specs``, ...), so ``of.Chamber(model, r0, d0)`` works. It saves as
versioned JSON (data only, never pickled code) and :func:`load_model` reads it back.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import math
import os
import types
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ogdenfit._format import fmt as _fmt
from ogdenfit._format import json_number as _num
from ogdenfit._format import jsonable as _jsonable
from ogdenfit._format import readonly, write_text_atomic
from ogdenfit._version import __version__
from ogdenfit.chamber import Chamber
from ogdenfit.laws.base import HyperelasticLaw
from ogdenfit.laws.registry import from_dict as law_from_dict

Array = NDArray[np.float64]

#: identifies fitted-model files
SCHEMA = "ogdenfit.fitted-model"
#: version of the fitted-model JSON layout written by this ogdenfit. Additions that older
#: readers may ignore keep the version: ``"settings"`` (how the residual was set up, for
#: :meth:`FittedModel.problem`) is optional, and files without it load with the defaults.
SCHEMA_VERSION = 1


def _ro(arr: ArrayLike) -> Array:
    return readonly(arr, float)


# =========================================================================== limit points
@dataclass(frozen=True)
class LimitPointEstimate:
    """Limit points of one fitted chamber with standard errors (delta method).

    Attributes
    ----------
    chamber : str
        Chamber id (or a tension pseudo-chamber with ``d0/r0 = 1`` when there was no
        inflation data: its "pressures" are then the tension ``T``, Pa).
    r0, d0 : float
        Geometry used, m (``d0`` includes a fitted overall scale).
    c : float
        Asymmetry factor.
    lam_a, p_a, lam_b, p_b : float or None
        Stretch and pressure (Pa) of the maximum A and the following minimum B; None when
        absent (monotone curve, or no minimum after A).
    lam_a_err, p_a_err, lam_b_err, p_b_err : float
        One-standard-deviation errors propagated from the parameter covariance.
    names : tuple of str
        Order of the rows of :attr:`covariance` (the quantities present).
    covariance : tuple of tuples
        Covariance of the quantities in :attr:`names`.
    """

    chamber: str
    r0: float
    d0: float
    c: float
    lam_a: float | None
    p_a: float | None
    lam_b: float | None
    p_b: float | None
    lam_a_err: float = math.nan
    p_a_err: float = math.nan
    lam_b_err: float = math.nan
    p_b_err: float = math.nan
    names: tuple[str, ...] = ()
    covariance: tuple[tuple[float, ...], ...] = ()

    @property
    def shape(self) -> str:
        """``"bistable"``, ``"maximum only"`` or ``"monotone"``."""
        if self.lam_a is None:
            return "monotone"
        return "bistable" if self.lam_b is not None else "maximum only"

    def to_dict(self) -> dict[str, Any]:
        keys = ("lam_a", "p_a", "lam_b", "p_b")
        d: dict[str, Any] = {"chamber": self.chamber, "r0_m": self.r0, "d0_m": self.d0, "c": self.c}
        for k in keys:
            d[k] = _num(getattr(self, k))
            d[f"{k}_err"] = _num(getattr(self, f"{k}_err"))
        return d


# =========================================================================== fitted model
@dataclass(frozen=True, eq=False)
class FittedModel:
    """A fitted law with covariance and provenance; usable anywhere a law is.

    Attributes
    ----------
    law : HyperelasticLaw
        The law with its fitted parameters.
    names : tuple of str
        Names of the fitted (free) parameters: law parameters, asymmetry factors ``c[id]``,
        ``scale``.
    values : ndarray
        Their values (SI).
    covariance : ndarray
        Their covariance, (p, p) (read-only).
    asymmetry : mapping
        ``{chamber: c}`` of every inflation chamber (0 for the reference chamber).
    geometry : mapping
        ``{chamber: (r0, d0)}``, m, as given with the data (the scale is not folded in).
    scale : float
        Fitted overall geometry scale (1 when not fitted).
    reference : str or None
        Reference chamber (c = 0).
    fixed : mapping
        Parameters held fixed in the fit.
    fit : mapping
        Fit statistics (chi2, redchi, rmse_Pa, n_data, n_params, success, message, weighting,
        covariance_scaled).
    provenance : mapping
        ``data_sha256``, ``data_name``, ``sources``, ``ogdenfit_version``, ``created_utc``.
    settings : mapping
        How the fit's residual was set up, so that :meth:`problem` rebuilds it faithfully:
        ``branches``, ``relative_floor``, ``per_chamber_law``, ``slot`` (``"*"`` for a shared
        law, else the chamber of this model), ``asymmetry`` and ``fit_scale`` (bool). Empty
        for files written before ogdenfit recorded it (then :meth:`problem` assumes the
        defaults and says so when the data do not match).
    """

    law: HyperelasticLaw
    names: tuple[str, ...]
    values: Array
    covariance: Array
    asymmetry: Mapping[str, float] = field(default_factory=dict)
    geometry: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    scale: float = 1.0
    reference: str | None = None
    fixed: Mapping[str, float] = field(default_factory=dict)
    fit: Mapping[str, Any] = field(default_factory=dict)
    provenance: Mapping[str, Any] = field(default_factory=dict)
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _ro(self.values))
        object.__setattr__(self, "covariance", _ro(self.covariance))
        for name in ("asymmetry", "geometry", "fixed", "fit", "provenance", "settings"):
            object.__setattr__(self, name, types.MappingProxyType(dict(getattr(self, name))))

    def __getattr__(self, name: str) -> Any:
        """The law's own attributes (``mu``, ``alpha``, ``n_terms``, ``jm``, ``c10``, ...)."""
        if name.startswith("_") or name == "law":
            raise AttributeError(name)
        try:
            return getattr(self.law, name)
        except AttributeError:
            raise AttributeError(
                f"'FittedModel' of {self.law.name} has no attribute {name!r}"
            ) from None

    @property
    def converged(self) -> bool:
        """True when the fit that made this model converged (``fit["success"]``)."""
        return bool(self.fit.get("success", False))

    # ------------------------------------------------------------------ law interface
    @property
    def name(self) -> str:
        """Registry name of the law (``"ogden3"``, ...)."""
        return self.law.name

    @property
    def family(self) -> str:
        return self.law.family

    @property
    def param_specs(self) -> tuple:
        return self.law.param_specs

    @property
    def param_names(self) -> tuple[str, ...]:
        return self.law.param_names

    @property
    def params(self) -> dict[str, float]:
        """Law parameters ``{name: value}`` (SI)."""
        return self.law.params

    @property
    def shear_modulus(self) -> float:
        return self.law.shear_modulus

    def to_vector(self) -> Array:
        return self.law.to_vector()

    def from_vector(self, x: ArrayLike) -> HyperelasticLaw:
        """A plain law of the same family with parameters ``x``."""
        return self.law.from_vector(x)

    def energy(self, lam: ArrayLike) -> Array:
        return self.law.energy(lam)

    def path_energy(self, lam: ArrayLike, mode: str, order: int = 0) -> Array:
        return self.law.path_energy(lam, mode, order)

    def nominal_stress(self, lam: ArrayLike, mode: str) -> Array:
        return self.law.nominal_stress(lam, mode)

    def nominal_stress_gradient(self, lam: ArrayLike, mode: str) -> Array:
        return self.law.nominal_stress_gradient(lam, mode)

    def tension(self, lam: ArrayLike, order: int = 0) -> Array:
        return self.law.tension(lam, order)

    def tension_gradient(self, lam: ArrayLike) -> Array:
        return self.law.tension_gradient(lam)

    def max_stretch(self, mode: str = "equibiaxial") -> float:
        return self.law.max_stretch(mode)

    def stability_violations(self) -> list[str]:
        return self.law.stability_violations()

    def is_stable(self) -> bool:
        return self.law.is_stable()

    # ------------------------------------------------------------------ fitted extras
    @property
    def stderr(self) -> dict[str, float]:
        """Standard errors of the fitted parameters ``{name: value}``."""
        d = np.sqrt(np.clip(np.diag(self.covariance), 0, None))
        d = np.where(np.isfinite(np.diag(self.covariance)), d, np.nan)
        return dict(zip(self.names, d.tolist(), strict=True))

    def chamber(
        self, name: str | None = None, *, r0: float | None = None, d0: float | None = None
    ) -> Chamber:
        """A :class:`~ogdenfit.Chamber` of this model.

        Parameters
        ----------
        name : str, optional
            A fitted chamber (its r0, d0 times the fitted scale, and its asymmetry factor);
            default the reference chamber.
        r0, d0 : float, optional
            Geometry (m) of a new chamber with ``c = 0``; required when the fit had no
            inflation chambers.
        """
        if r0 is not None or d0 is not None:
            if r0 is None or d0 is None:
                raise ValueError("give both r0 and d0 (m) for a new chamber")
            return Chamber(self, r0=r0, d0=d0 * self.scale)
        if not self.geometry:
            raise ValueError(
                "this model was fitted without inflation chambers; give r0=..., d0=... (m)"
            )
        key = self.reference if name is None else str(name)
        if key not in self.geometry:
            raise ValueError(
                f"no fitted chamber {name!r}; fitted chambers: "
                f"{', '.join(map(repr, self.geometry))}"
            )
        r0_, d0_ = self.geometry[key]
        return Chamber(self, r0=r0_, d0=d0_ * self.scale, c=self.asymmetry.get(key, 0.0))

    def chambers(self) -> dict[str, Chamber]:
        """Every fitted chamber ``{id: Chamber}``."""
        return {c: self.chamber(c) for c in self.geometry}

    # ------------------------------------------------------------------ the fit's residual
    def _setting(self, key: str) -> Any:
        """A recorded fit setting, or what the fitted names imply (files without settings)."""
        if key in self.settings:
            return self.settings[key]
        names = tuple(self.names) + tuple(self.fixed)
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

    def problem(self, data: Any, **overrides: Any) -> Any:
        """The residual this model was fitted on, rebuilt on ``data``: a
        :class:`~ogdenfit.fitting_problem.Problem` whose :attr:`~Problem.names` are this
        model's :attr:`names` (so :attr:`values` is its least-squares optimum).

        The model's weighting, branches, relative floor, geometry, reference chamber,
        asymmetry factors, scale, fixed parameters and law slot are used (:attr:`settings`);
        for a model of one chamber of a per-chamber fit only that chamber's points are taken.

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
        from ogdenfit.fitting_data import as_observations
        from ogdenfit.fitting_problem import Problem

        opts = dict(overrides)
        kind = opts.pop("kind", None)
        branches = opts.pop("branches", self._setting("branches"))
        per_chamber = bool(opts.pop("per_chamber_law", self._setting("per_chamber_law")))
        obs = as_observations(data, kind=kind, branches=branches)
        missing = [c for c in self.geometry if c not in obs.chambers]
        if missing:
            raise ValueError(
                f"these data have no chamber {', '.join(map(repr, missing))} of the {self.name} "
                f"model (fitted chambers: {', '.join(map(repr, self.geometry))}; chambers in "
                f"the data: {', '.join(map(repr, obs.chambers))}): is this the data it was "
                "fitted to?"
            )
        if self.geometry:  # the geometry the fit used
            obs = as_observations(
                obs,
                r0={k: v[0] for k, v in self.geometry.items()},
                d0={k: v[1] for k, v in self.geometry.items()},
            )
        sha = self.provenance.get("data_sha256")
        if sha and sha != obs.sha256:
            unknown = (
                ""
                if self.settings
                else " (this model file does not record the fit's branches and relative floor;"
                " defaults assumed: pass branches=... if the fit used other ones)"
            )
            warnings.warn(
                f"these data differ from the data {self.name} was fitted to (sha256 "
                f"{obs.sha256[:12]} vs {str(sha)[:12]}): the model's values are not their "
                f"least-squares optimum (other data, branches or geometry?){unknown}",
                UserWarning,
                stacklevel=2,
            )
        if per_chamber:
            slot = str(self._setting("slot"))
            if slot not in obs.chambers:
                raise ValueError(
                    f"this {self.name} model is the law of chamber {slot!r} of a per-chamber "
                    f"fit, but these data have no chamber {slot!r} (chambers: "
                    f"{', '.join(map(repr, obs.chambers))})"
                )
            obs = obs.select(obs.chamber == slot)
        asym = bool(self._setting("asymmetry"))
        kwargs: dict[str, Any] = {
            "weighting": self.fit.get("weighting", "auto"),
            "relative_floor": float(self._setting("relative_floor")),
            "asymmetry": asym,
            "reference": self.reference if asym else None,
            "fit_scale": bool(self._setting("fit_scale")),
            "per_chamber_law": per_chamber,
            "fixed": dict(self.fixed) or None,
        }
        kwargs.update(opts)
        problem = Problem(self.law, obs, **kwargs)
        if tuple(problem.names) != tuple(self.names):
            raise ValueError(
                f"the model's fitted parameters {list(self.names)} do not match the parameters "
                f"of a fit of {self.name} to these data {list(problem.names)}: is this the data "
                "the model was fitted to?"
            )
        return problem

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data; ``"law"`` and ``"params"`` as in ``law.to_dict()``."""
        cov = [[_num(x) for x in row] for row in self.covariance.tolist()]
        return {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            **self.law.to_dict(),
            "fitted": {
                "names": list(self.names),
                "values": [float(v) for v in self.values],
                "stderr": {k: _num(v) for k, v in self.stderr.items()},
                "covariance": cov,
            },
            "asymmetry": {k: float(v) for k, v in self.asymmetry.items()},
            "reference_chamber": self.reference,
            "scale": float(self.scale),
            "geometry": {k: {"r0_m": v[0], "d0_m": v[1]} for k, v in self.geometry.items()},
            "fixed": {k: float(v) for k, v in self.fixed.items()},
            "fit": _jsonable(dict(self.fit)),
            "provenance": _jsonable(dict(self.provenance)),
            "settings": _jsonable(dict(self.settings)),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<dict>") -> FittedModel:
        """Rebuild from :meth:`to_dict` output (checks schema and version).

        Raises
        ------
        ValueError
            Not a fitted-model document, another schema version, or malformed content.
        """
        if not isinstance(data, Mapping) or data.get("schema") != SCHEMA:
            raise ValueError(
                f'{source} is not an ogdenfit fitted-model file (expected "schema": '
                f"{SCHEMA!r}; got {data.get('schema') if isinstance(data, Mapping) else data!r})"
            )
        version = data.get("schema_version")
        if version != SCHEMA_VERSION:
            raise ValueError(
                f"{source} has fitted-model schema version {version!r}, but ogdenfit "
                f"{__version__} reads version {SCHEMA_VERSION} only; load it with the ogdenfit "
                f"version that wrote it (written by ogdenfit "
                f"{data.get('provenance', {}).get('ogdenfit_version', '?')}) or refit"
            )
        try:
            law = law_from_dict(data)
            fitted = data["fitted"]
            names = tuple(fitted["names"])
            values = np.array(fitted["values"], dtype=float)
            cov = np.array(
                [[np.nan if x is None else x for x in row] for row in fitted["covariance"]],
                dtype=float,
            ).reshape(len(names), len(names))
            geometry = {
                k: (float(v["r0_m"]), float(v["d0_m"])) for k, v in data.get("geometry", {}).items()
            }
            return cls(
                law=law,
                names=names,
                values=values,
                covariance=cov,
                asymmetry={k: float(v) for k, v in data.get("asymmetry", {}).items()},
                geometry=geometry,
                scale=float(data.get("scale", 1.0)),
                reference=data.get("reference_chamber"),
                fixed={k: float(v) for k, v in data.get("fixed", {}).items()},
                fit=dict(data.get("fit", {})),
                provenance=dict(data.get("provenance", {})),
                settings=dict(data.get("settings", {})),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{source}: malformed fitted-model file: {exc}") from None

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model as JSON, atomically (temporary file + rename). Returns the path."""
        text = json.dumps(self.to_dict(), indent=2, allow_nan=False)
        return write_text_atomic(path, text + "\n", mkdir=True)

    def __repr__(self) -> str:
        ps = ", ".join(f"{k}={v:.6g}" for k, v in self.params.items())
        extra = f", asymmetry={dict(self.asymmetry)}" if len(self.asymmetry) > 1 else ""
        state = "" if self.converged else " NOT converged"
        return f"FittedModel({self.name}{state}: {ps}{extra})"


def load_model(path: str | os.PathLike[str]) -> FittedModel:
    """Read a :class:`FittedModel` saved with :meth:`FittedModel.save`.

    A model whose fit did not converge loads (it is what the file holds) with a
    ``UserWarning`` saying so; ``model.converged`` is then False.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not JSON, not a fitted-model file, or another schema version (the message says which).
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no fitted-model file {str(p)!r}")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p} is not valid JSON: {exc}") from None
    model = FittedModel.from_dict(data, source=str(p))
    if not model.converged:
        warnings.warn(
            f"{p}: this model comes from a fit that did NOT converge "
            f"({model.fit.get('message', 'no message')}); its parameters are not a solution",
            UserWarning,
            stacklevel=2,
        )
    return model


# =========================================================================== fit result
@dataclass(frozen=True, eq=False)
class FitResult:
    """Outcome of :func:`ogdenfit.fit` (immutable).

    Attributes
    ----------
    law_name : str
        Fitted law family.
    names : tuple of str
        Free parameters, in the order of :attr:`x` and :attr:`covariance`.
    x : ndarray
        Fitted free parameters (SI).
    covariance : ndarray
        Their covariance (scaled by the reduced chi-square when :attr:`covariance_scaled`).
    units : mapping
        Unit of every parameter.
    fixed : mapping
        Parameters held fixed.
    chi2, redchi, rmse, r2, aic, bic : float
        Weighted chi-square, chi2/dof, root-mean-square of ``model - data`` (Pa), coefficient
        of determination of the unweighted values, Akaike and Bayesian information criteria.
    n_data, n_params, dof : int
        Points, free parameters and degrees of freedom ``n_data - n_reference - n_params``.
    residuals : ndarray
        Weighted residuals ``(model - data)/sigma`` (what was minimised).
    fitted : ndarray
        Model values at the data points, Pa.
    success : bool
        The optimiser reported convergence (never True for a run stopped early).
    message : str
        The optimiser's message.
    weighting : str
    covariance_scaled : bool
    covariance_note : str
        Why the covariance is (or is not) scaled.
    warnings : tuple of str
    blocks : tuple of BlockStat
        RMSE and runs test per chamber/kind/branch.
    limit_points : tuple of LimitPointEstimate
    models : mapping
        ``{slot: FittedModel}`` (slot ``"*"`` for a shared law, else chamber ids).
    problem : Problem
        The residual that was minimised (for :func:`ogdenfit.sample`).
    n_reference : int
        Reference points (stretch 1, value 0: reproduced by every law, so no measurements),
        counted in ``n_data`` but not in ``dof``, AIC and BIC.
    """

    law_name: str
    names: tuple[str, ...]
    x: Array
    covariance: Array
    units: Mapping[str, str]
    fixed: Mapping[str, float]
    chi2: float
    redchi: float
    rmse: float
    r2: float
    aic: float
    bic: float
    n_data: int
    n_params: int
    dof: int
    residuals: Array
    fitted: Array
    success: bool
    message: str
    nfev: int
    weighting: str
    covariance_scaled: bool
    covariance_note: str
    aic_note: str
    warnings: tuple[str, ...]
    notes: tuple[str, ...]
    blocks: tuple[Any, ...]
    limit_points: tuple[LimitPointEstimate, ...]
    models: Mapping[str, FittedModel]
    problem: Any
    multistart: Mapping[str, Any]
    data_summary: str
    method: str
    elapsed: float
    n_reference: int = 0

    def __post_init__(self) -> None:
        for name in ("x", "covariance", "residuals", "fitted"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        for name in ("units", "fixed", "models", "multistart"):
            object.__setattr__(self, name, types.MappingProxyType(dict(getattr(self, name))))

    # ------------------------------------------------------------------ parameters
    @property
    def params(self) -> dict[str, float]:
        """Every parameter ``{name: value}``, free and fixed (SI)."""
        out = dict(zip(self.names, self.x.tolist(), strict=True))
        out.update(self.fixed)
        return out

    @property
    def stderr(self) -> dict[str, float]:
        """Standard errors ``{name: value}`` (0 for fixed parameters, NaN/inf when undetermined)."""
        diag = np.diag(self.covariance)
        err = np.where(np.isfinite(diag), np.sqrt(np.clip(diag, 0, None)), diag)
        out = dict(zip(self.names, err.tolist(), strict=True))
        out.update(dict.fromkeys(self.fixed, 0.0))
        return out

    @property
    def covar(self) -> Any:
        """Covariance as a pandas DataFrame labelled by parameter (a new copy each time)."""
        import pandas as pd

        return pd.DataFrame(np.array(self.covariance), index=self.names, columns=self.names)

    @property
    def correl(self) -> Any:
        """Correlation matrix as a labelled pandas DataFrame."""
        import pandas as pd

        from ogdenfit.fitting_diagnostics import correlation

        return pd.DataFrame(
            correlation(np.array(self.covariance)), index=self.names, columns=self.names
        )

    def interval(self, level: float = 0.95) -> dict[str, tuple[float, float]]:
        """Wald confidence intervals ``value -/+ q stderr`` at ``level`` (fixed parameters:
        zero width).

        ``q`` is the normal quantile when the covariance is not scaled (the sigma are the
        noise), and Student's t quantile with :attr:`dof` degrees of freedom when it is scaled
        by the reduced chi-square (the noise level was estimated from the residuals; exact for
        a model linear in its parameters, and it matters for small data sets: with 4 degrees
        of freedom a normal-quantile "95 %" interval covers only about 88 %).
        """
        from scipy.stats import norm, t

        if not 0 < level < 1:
            raise ValueError(f"level must be in (0, 1); got {level!r}")
        q = 0.5 + level / 2
        z = float(t.ppf(q, self.dof) if self.covariance_scaled else norm.ppf(q))
        err = self.stderr
        return {k: (v - z * err[k], v + z * err[k]) for k, v in self.params.items()}

    @property
    def model(self) -> FittedModel:
        """The fitted model (shared law). With one law per chamber use :attr:`models`."""
        if "*" not in self.models:
            raise ValueError(
                "this fit has one law per chamber; use result.models[chamber] "
                f"(chambers: {', '.join(self.models)})"
            )
        return self.models["*"]

    @property
    def law(self) -> HyperelasticLaw:
        """The fitted law (shared law)."""
        return self.model.law

    @property
    def asymmetry(self) -> dict[str, float]:
        """``{chamber: c}`` of the inflation chambers (0 for the reference)."""
        out: dict[str, float] = {}
        for m in self.models.values():
            out.update(m.asymmetry)
        return out

    # ------------------------------------------------------------------ tables
    def table(self) -> Any:
        """Every data point with its fitted value and residuals (pandas DataFrame)."""
        frame = self.problem.observations.to_frame()
        frame["fitted_Pa"] = np.array(self.fitted)
        frame["residual_Pa"] = np.array(self.fitted) - frame["value_Pa"].to_numpy()
        frame["weighted_residual"] = np.array(self.residuals)
        return frame

    def summary(self) -> dict[str, Any]:
        """One row of numbers (used by :func:`ogdenfit.compare_laws`)."""
        ref = next((m.reference for m in self.models.values() if m.reference), None)
        lp = next((e for e in self.limit_points if e.chamber == ref), None)
        lp = lp or (self.limit_points[0] if self.limit_points else None)
        return {
            "law": self.law_name,
            "n_params": self.n_params,
            "chi2": self.chi2,
            "redchi": self.redchi,
            "rmse_Pa": self.rmse,
            "r2": self.r2,
            "aic": self.aic,
            "bic": self.bic,
            "limit_chamber": lp.chamber if lp else None,
            "lam_a": lp.lam_a if lp else None,
            "lam_a_err": lp.lam_a_err if lp else None,
            "p_a_Pa": lp.p_a if lp else None,
            "p_a_err_Pa": lp.p_a_err if lp else None,
            "lam_b": lp.lam_b if lp else None,
            "p_b_Pa": lp.p_b if lp else None,
            "success": self.success,
            "n_warnings": len(self.warnings),
            "systematic_blocks": sum(1 for b in self.blocks if b.systematic),
        }

    # ------------------------------------------------------------------ report
    def _status_line(self) -> str:
        if self.success:
            return f"converged: {self.message}"
        return f"NOT CONVERGED -- do not use these parameters: {self.message}"

    def _param_rows(self) -> list[tuple[str, str, str, str, str, str]]:
        err = self.stderr
        flagged = {
            n for n in self.params if any(w.startswith(f"{n} is at the") for w in self.warnings)
        }
        rows = []
        for name, val in self.params.items():
            e = err[name]
            rel = abs(e / val) if val and np.isfinite(e) else math.nan
            if not rel < 1e3:  # a value at 0 (bound) or an undetermined one
                rel = math.nan
            note = "fixed" if name in self.fixed else ("at bound" if name in flagged else "")
            rows.append(
                (
                    name,
                    _fmt(val, ".6g"),
                    _fmt(e, ".3g"),
                    _fmt(rel, ".1%") if np.isfinite(rel) else "-",
                    self.units.get(name, ""),
                    note,
                )
            )
        return rows

    def report(self) -> str:
        """The fit as plain text: status, weighting and covariance policy, goodness of fit,
        per-block quality, parameters, correlations, limit points, warnings."""
        lines = [f"ogdenfit fit: {self.law_name}", "=" * (14 + len(self.law_name))]
        kv = [
            ("status", self._status_line()),
            ("method", self.method),
            ("data", self.data_summary),
            ("multi-start", self._multistart_line()),
            ("weighting", _WEIGHT_TEXT.get(self.weighting, self.weighting)),
            ("covariance", self.covariance_note),
            ("criteria", self.aic_note),
        ]
        for k, v in kv:
            lines.append(f"{k:<12} {v}")
        lines.append("")
        lines.append("goodness of fit")
        lines.append(
            f"  chi2 {self.chi2:.6g}   reduced chi2 {self.redchi:.6g}   RMSE {self.rmse:.6g} Pa   "
            f"R^2 {self.r2:.6f}"
        )
        lines.append(
            f"  AIC {self.aic:.6g}   BIC {self.bic:.6g}   n {self.n_data}   p {self.n_params}   "
            f"dof {self.dof}"
            + (
                f" ({self.n_reference} reference point(s) at stretch 1 with value 0 are no "
                "measurements: not counted)"
                if self.n_reference
                else ""
            )
        )
        lines.append("")
        lines.append("per block (chamber / kind / branch)")
        lines.append(
            f"  {'block':<38} {'n':>4} {'RMSE [Pa]':>11} {'RMSE/max':>9} {'runs':>5} "
            f"{'expected':>8} {'p(runs)':>8}"
        )
        for b in self.blocks:
            label = f"{b.chamber}/{b.kind}/{b.branch}"
            flag = "  systematic" if b.systematic else ""
            lines.append(
                f"  {label:<38} {b.n:>4} {b.rmse:>11.4g} {b.rel_rmse:>9.2%} {b.runs:>5} "
                f"{_fmt(b.expected_runs, '.1f'):>8} {_fmt(b.p_runs, '.2g'):>8}{flag}"
            )
        lines.append("")
        lines.append("parameters")
        lines.append(f"  {'name':<18} {'value':>14} {'stderr':>11} {'rel':>8}  {'unit':<4} note")
        for name, val, e, rel, unit, note in self._param_rows():
            lines.append(f"  {name:<18} {val:>14} {e:>11} {rel:>8}  {unit:<4} {note}")
        if len(self.names) > 1:
            corr = np.array(self.correl)
            lines.append("")
            lines.append("correlations")
            width = max(len(n) for n in self.names)
            for i, n in enumerate(self.names):
                cells = " ".join(_fmt(corr[i, j], "+.3f").rjust(7) for j in range(i + 1))
                lines.append(f"  {n:<{width}} {cells}")
        if self.limit_points:
            lines.append("")
            lines.append("limit points (1 standard error, delta method)")
            for lp in self.limit_points:
                if lp.lam_a is None:
                    lines.append(f"  {lp.chamber}: monotone p(lam) (no limit points)")
                    continue
                a = (
                    f"A: lam {lp.lam_a:.5g} +/- {lp.lam_a_err:.2g}, "
                    f"p {lp.p_a:.6g} +/- {lp.p_a_err:.2g} Pa"
                )
                b = (
                    f"B: lam {lp.lam_b:.5g} +/- {lp.lam_b_err:.2g}, "
                    f"p {lp.p_b:.6g} +/- {lp.p_b_err:.2g} Pa"
                    if lp.lam_b is not None
                    else "B: none (p falls for ever after A)"
                )
                refs = {m.reference for m in self.models.values()}
                if lp.chamber.startswith("tension"):
                    label = lp.chamber
                elif lp.chamber in refs:
                    label = f"{lp.chamber} (reference, c = 0)"
                else:
                    label = f"{lp.chamber} (c = {lp.c:+.4g})"
                lines.append(f"  {label}: {a}; {b}")
        lines.append("")
        if self.warnings:
            lines.append("warnings")
            lines += [f"  - {w}" for w in self.warnings]
        else:
            lines.append("warnings: none")
        if self.notes:
            lines.append("notes")
            lines += [f"  - {n}" for n in self.notes]
        return "\n".join(lines)

    def _multistart_line(self) -> str:
        ms = self.multistart
        if not ms:
            return "-"
        return (
            f"{ms['n_starts']} local fit(s) (seed {ms['seed']}, {ms['n_candidates']} random "
            f"candidates screened); {ms['n_at_best']} reached the best cost"
        )

    def _repr_html_(self) -> str:
        esc = html.escape
        status_colour = "#1a7f37" if self.success else "#cf222e"
        out = [
            "<div class='ogdenfit-fit'>",
            f"<h4>ogdenfit fit: {esc(self.law_name)}</h4>",
            f"<p><b style='color:{status_colour}'>{esc(self._status_line())}</b></p>",
            "<table>",
        ]
        for k, v in (
            ("data", self.data_summary),
            ("weighting", _WEIGHT_TEXT.get(self.weighting, self.weighting)),
            ("covariance", self.covariance_note),
            ("multi-start", self._multistart_line()),
            ("chi2 / reduced", f"{self.chi2:.6g} / {self.redchi:.6g}"),
            ("RMSE", f"{self.rmse:.6g} Pa"),
            ("R^2", f"{self.r2:.6f}"),
            ("AIC / BIC", f"{self.aic:.6g} / {self.bic:.6g}"),
        ):
            out.append(f"<tr><th style='text-align:left'>{esc(k)}</th><td>{esc(v)}</td></tr>")
        out.append(
            "</table><table><tr><th>parameter</th><th>value</th><th>stderr</th>"
            "<th>rel</th><th>unit</th><th></th></tr>"
        )
        for row in self._param_rows():
            out.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>")
        out.append("</table>")
        if self.limit_points:
            out.append(
                "<table><tr><th>chamber</th><th>lam_A</th><th>p_A [Pa]</th>"
                "<th>lam_B</th><th>p_B [Pa]</th></tr>"
            )
            for lp in self.limit_points:
                cells = [lp.chamber]
                for k in ("lam_a", "p_a", "lam_b", "p_b"):
                    v = getattr(lp, k)
                    cells.append("-" if v is None else f"{v:.5g} ± {getattr(lp, k + '_err'):.2g}")
                out.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in cells) + "</tr>")
            out.append("</table>")
        if self.warnings:
            out.append("<ul>" + "".join(f"<li>{esc(w)}</li>" for w in self.warnings) + "</ul>")
        out.append("</div>")
        return "\n".join(out)

    def __repr__(self) -> str:
        state = "converged" if self.success else "NOT converged"
        ps = ", ".join(f"{k}={v:.4g}" for k, v in self.params.items())
        return f"<FitResult {self.law_name} ({state}) rmse={self.rmse:.4g} Pa: {ps}>"


_WEIGHT_TEXT = {
    "absolute": "absolute: residual = model - data in Pa (sigma = 1 Pa for every point)",
    "relative": "relative: residual = (model - data) / max(|data|, floor * block max)",
    "sigma": "sigma: residual = (model - data) / sigma, the data's per-point uncertainty",
}


def created_utc() -> str:
    """Current UTC time as ISO 8601 (for provenance)."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
