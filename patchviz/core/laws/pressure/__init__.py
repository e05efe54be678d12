"""Pressure laws: one module per law, each registered by name (see :mod:`..spec`)."""

from .asymmetric import Asymmetric
from .base import PressureLaw, leading_edge
from .bimodal import Bimodal
from .compiled import qz_at
from .parabolic import Parabolic, qz_star
from .power import Power
from .table import Table, read_table_file
from .uniform import Uniform

__all__ = ["PressureLaw", "Parabolic", "Uniform", "Power", "Asymmetric", "Bimodal", "Table", "qz_at",
           "leading_edge", "qz_star", "read_table_file"]  # fmt: skip
