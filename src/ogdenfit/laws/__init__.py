"""Hyperelastic laws: small frozen objects with vectorised, analytic methods.

Names: ``Ogden`` (any number of terms), ``MooneyRivlin``, ``NeoHookean``, ``Gent``,
``Yeoh``; the registry :func:`get` / :func:`names` / :func:`from_dict`.
"""

from ogdenfit.laws.base import MODES, HyperelasticLaw, ParamSpec, as_law
from ogdenfit.laws.gent import Gent
from ogdenfit.laws.mooney_rivlin import MooneyRivlin
from ogdenfit.laws.neo_hookean import NeoHookean
from ogdenfit.laws.ogden import Ogden
from ogdenfit.laws.registry import from_dict, get, names
from ogdenfit.laws.yeoh import Yeoh

__all__ = [
    "MODES",
    "Gent",
    "HyperelasticLaw",
    "MooneyRivlin",
    "NeoHookean",
    "Ogden",
    "ParamSpec",
    "Yeoh",
    "as_law",
    "from_dict",
    "get",
    "names",
]
