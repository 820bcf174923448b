"""Chains of chambers driven by one pump: what they are and how they move.

:mod:`~ogdenfit.simulation.chain` (:class:`~ogdenfit.Chain`, :class:`~ogdenfit.Tube`,
:class:`~ogdenfit.Fluid`) and :mod:`~ogdenfit.simulation.protocol` (:class:`~ogdenfit.Protocol`)
describe a run; :mod:`~ogdenfit.simulation.chain_ode` is the chain's volume ODE and Jacobian;
:mod:`~ogdenfit.simulation.tolerance` derives the tolerance; :mod:`~ogdenfit.simulation.driver`
(:func:`~ogdenfit.simulate`) integrates it; :mod:`~ogdenfit.simulation.trajectory_analysis` and
:mod:`~ogdenfit.simulation.events` turn the solution into a :class:`~ogdenfit.Trajectory`
(:mod:`~ogdenfit.simulation.trajectory`) with states, transitions and checks.
"""
