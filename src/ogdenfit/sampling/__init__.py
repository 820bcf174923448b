"""Bayesian posteriors with emcee on the fit's own residual.

:mod:`~ogdenfit.sampling.sampler` runs emcee (:func:`~ogdenfit.sampling.sampler.sample`) on the
log-probability of :mod:`~ogdenfit.sampling.target` with the priors of
:mod:`~ogdenfit.sampling.priors` and the moves of :mod:`~ogdenfit.sampling.moves`, stops by
:mod:`~ogdenfit.sampling.convergence`, and returns a :class:`~ogdenfit.Posterior`
(:mod:`~ogdenfit.sampling.posterior`; parameter layout and per-draw derived quantities in
:mod:`~ogdenfit.sampling.layout`).
"""
