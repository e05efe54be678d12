"""Uniform pressure: qz = Fz/A on the whole patch (A = 4ab, πab; the thin-tyre line carries
Fz/(4ab)). The classic textbook contrast to the parabola; its closed form for pure
translational slip is derived in docs/LAWS.md and implemented in
:func:`patchviz.core.closed.translational_uniform`. Concave (constant). No parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, register
from .base import PressureLaw
from .compiled import UNIFORM


@register
@dataclass(frozen=True)
class Uniform(PressureLaw):
    SPEC = LawSpec("uniform", "pressure", "constant pressure Fz/A", (), concave=True)
    KIND = UNIFORM

    def profile(self, u, v, r):
        return np.ones(np.broadcast(u, v, r).shape)

    def row_integral(self, v, r):
        return np.full(np.broadcast(v, r).shape, 2.0)

    def row_moment(self, v, r):
        return np.zeros(np.broadcast(v, r).shape)

    def peak(self, geo: Any) -> float:
        return self.scale(geo)

    def compiled(self, geo: Any) -> tuple[int, np.ndarray]:
        return UNIFORM, np.array([self.scale(geo)])
