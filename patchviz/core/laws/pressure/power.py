"""Power-law pressure: qz ∝ (1 − x²/a²)^n along each row of the rectangle and the thin tyre,
(1 − x²/a² − y²/b²)^n on the ellipse, i.e. the profile (r²(1 − u²))^n. n = 1 is the parabola
(3.9); n → 0 tends to the uniform pressure, n > 1 peaks it. Concave along the rows for n <= 1.
Row integral ∫(1 − u²)^n du = √π Γ(n + 1)/Γ(n + 3/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, Param, check_params, register
from .base import PressureLaw
from .compiled import POWER


@register
@dataclass(frozen=True)
class Power(PressureLaw):
    n: float = 1.0

    SPEC = LawSpec(
        "power", "pressure", "qz ∝ (1 − (x/a)²)^n along each row",
        (Param("n", "exponent n", "", 0.0, 20.0, 1.0, 0.05, lo_open=True),), concave=True,
    )  # fmt: skip
    KIND = POWER

    def __post_init__(self) -> None:
        check_params(self)

    @property
    def concave(self) -> bool:
        return self.n <= 1.0

    def profile(self, u, v, r):
        g = np.clip(np.asarray(r, dtype=float) ** 2 * (1.0 - np.asarray(u, dtype=float) ** 2), 0.0, None)
        return g**self.n

    def row_integral(self, v, r):
        c = math.sqrt(math.pi) * math.exp(math.lgamma(self.n + 1.0) - math.lgamma(self.n + 1.5))
        return c * np.asarray(r, dtype=float) ** (2.0 * self.n) + 0.0 * np.asarray(v, dtype=float)

    def row_moment(self, v, r):
        return np.zeros(np.broadcast(v, r).shape)

    def peak(self, geo: Any) -> float:
        return self.scale(geo)

    def compiled(self, geo: Any) -> tuple[int, np.ndarray]:
        return POWER, np.array([self.scale(geo), self.n])
