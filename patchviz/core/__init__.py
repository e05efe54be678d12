"""patchviz physics core: pure numpy/scipy/numba, one module per part of the book.

Never imports viser (a test enforces it).
"""

from .grid import PatchGrid, make_grid
from .params import TyreParams, table_6_1
from .result import Edge, Fields, SteadyResult

__all__ = ["PatchGrid", "make_grid", "TyreParams", "table_6_1", "Edge", "Fields", "SteadyResult"]
