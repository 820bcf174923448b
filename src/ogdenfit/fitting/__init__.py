"""Least-squares calibration on lmfit: from observations to a :class:`~ogdenfit.FitResult`.

The flow: :mod:`~ogdenfit.fitting.observations` (any input to tidy arrays) ->
:mod:`~ogdenfit.fitting.problem` (the one weighted residual and its analytic Jacobian, which
sampling reuses) with :mod:`~ogdenfit.fitting.parametrisation` (stable coordinates) ->
:mod:`~ogdenfit.fitting.starts` (seeded multi-start) -> :mod:`~ogdenfit.fitting.least_squares`
(:func:`~ogdenfit.fitting.least_squares.fit`, ``compare_laws``) ->
:mod:`~ogdenfit.fitting.diagnostics`, :mod:`~ogdenfit.fitting.limit_estimates` ->
:mod:`~ogdenfit.fitting.result`. :mod:`~ogdenfit.fitting.model_problem` rebuilds the residual
of a saved :class:`~ogdenfit.FittedModel`.
"""
