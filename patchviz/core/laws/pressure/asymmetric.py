"""Asymmetric pressure: the parabola skewed towards the leading edge, as on a rolling tyre.

Profile r²(1 − u²)(1 + c u) with c = 5·shift, u = x/xL: the centre of pressure of every row lies
at x = shift·xL(η) (∫u(1 − u²)(1 + cu)du / ∫(1 − u²)(1 + cu)du = c/5), so on the rectangle
x_p = shift·a and the rolling-resistance moment is My = Fz·x_p (README: sign and definition).
qz >= 0 needs |c| <= 1, i.e. |shift| <= 0.2; concave along the rows for |c| <= 1/3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, Param, check_params, register
from .base import PressureLaw
from .compiled import ASYMMETRIC


@register
@dataclass(frozen=True)
class Asymmetric(PressureLaw):
    shift: float = 0.1

    SPEC = LawSpec(
        "asymmetric", "pressure", "parabola skewed forward: centre of pressure at x = shift·xL",
        (Param("shift", "centre-of-pressure shift x_p/xL", "", -0.2, 0.2, 0.1, 0.01),), concave=True,
    )  # fmt: skip
    KIND = ASYMMETRIC

    def __post_init__(self) -> None:
        check_params(self)

    @property
    def c(self) -> float:
        return 5.0 * self.shift

    @property
    def concave(self) -> bool:
        return abs(self.c) <= 1.0 / 3.0

    def profile(self, u, v, r):
        u = np.asarray(u, dtype=float)
        return np.asarray(r, dtype=float) ** 2 * (1.0 - u * u) * (1.0 + self.c * u)

    def row_integral(self, v, r):
        return 4.0 / 3.0 * np.asarray(r, dtype=float) ** 2 + 0.0 * np.asarray(v, dtype=float)

    def row_moment(self, v, r):
        return 4.0 / 15.0 * self.c * np.asarray(r, dtype=float) ** 2 + 0.0 * np.asarray(v, dtype=float)

    def compiled(self, geo: Any) -> tuple[int, np.ndarray]:
        return ASYMMETRIC, np.array([self.scale(geo), self.c])
