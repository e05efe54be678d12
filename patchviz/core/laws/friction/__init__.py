"""Friction laws: one module per law, each registered by name (see :mod:`..spec`)."""

from .base import FrictionLaw
from .compiled import aniso_return_lambda, return_map
from .coulomb import Coulomb
from .static_kinetic import StaticKinetic
from .velocity import Velocity

__all__ = ["FrictionLaw", "Coulomb", "StaticKinetic", "Velocity", "return_map", "aniso_return_lambda"]
