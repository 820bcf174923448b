"""The names of the integration methods :func:`ogdenfit.simulate` accepts.

Kept apart from the driver so that validating a scene or a command line (which only checks
a name) does not import the integrators and numba.
"""

from __future__ import annotations

#: methods :func:`~ogdenfit.simulation.driver.simulate` accepts: the package's RODAS4, and
#: scipy's ``solve_ivp`` methods and ``odeint`` (LSODA through odepack)
METHODS = ("rodas4", "RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA", "odeint")

__all__ = ["METHODS"]
