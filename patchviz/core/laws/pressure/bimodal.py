"""Bimodal ("M") pressure of a low-inflation tyre: two humps along each row.

Profile r²(1 − u²)(β + u²), u = x/xL, 0 < β < 1: the pressure at the centre is β times that of
a parabola of the same row load shape, the humps sit at u = ±√((1 − β)/2) and the centre/peak
ratio is 4β/(1 + β)². The profile is not concave (f''(0) = 2(1 − β) > 0), so the book's
Assumption 3.1.2 and the lemmata built on it (one adhesion zone followed by one sliding zone on
every row, Sect. 3.2) do not hold: sliding zones split and re-adhesion occurs without spin.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, Param, check_params, register
from .base import PressureLaw
from .compiled import BIMODAL


@register
@dataclass(frozen=True)
class Bimodal(PressureLaw):
    beta: float = 0.2

    SPEC = LawSpec(
        "bimodal", "pressure", "two humps: qz ∝ (1 − u²)(β + u²), not concave",
        (Param("beta", "centre weight β", "", 0.0, 1.0, 0.2, 0.01, lo_open=True, hi_open=True),),
        concave=False,
    )  # fmt: skip
    KIND = BIMODAL

    def __post_init__(self) -> None:
        check_params(self)

    def profile(self, u, v, r):
        u = np.asarray(u, dtype=float)
        return np.asarray(r, dtype=float) ** 2 * (1.0 - u * u) * (self.beta + u * u)

    def row_integral(self, v, r):
        return (4.0 * self.beta / 3.0 + 4.0 / 15.0) * np.asarray(r, dtype=float) ** 2 + 0.0 * np.asarray(v)

    def row_moment(self, v, r):
        return np.zeros(np.broadcast(v, r).shape)

    def compiled(self, geo: Any) -> tuple[int, np.ndarray]:
        return BIMODAL, np.array([self.scale(geo), self.beta])
