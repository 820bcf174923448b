"""Stiff time integration, knowing nothing of chambers: the RODAS4 Rosenbrock method, its step
control and tridiagonal linear algebra, and its dense output (compiled by numba when it is
installed, see :mod:`~ogdenfit.integrate.jit`). The chain's right-hand side is
:mod:`ogdenfit.simulation`'s.
"""
