"""Static/kinetic friction: adhesion holds up to μs·qz; a sliding bristle carries μk·qz
(0 < μk <= μs) and keeps sliding while its trial stress exceeds μk·qz, so the stress drops from
μs·qz to μk·qz at the break-away point. μs = μk is Coulomb's law. The closed form for pure
translational slip (rectangle, parabolic pressure) is derived in docs/LAWS.md.
Compiled: kind STATIC_KINETIC, p = [μs, μk]."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, Param, register
from .base import FrictionLaw, TwoCoefficients

STATIC_KINETIC = 1


@register
@dataclass(frozen=True)
class StaticKinetic(TwoCoefficients, FrictionLaw):
    mu_s: float = 1.0
    mu_k: float = 0.8

    SPEC = LawSpec(
        "static_kinetic", "friction", "adhesion up to μs·qz, sliding at μk·qz (μk <= μs)",
        (Param("mu_s", "static coefficient μs", "", 0.0, 10.0, 1.0, 0.01, lo_open=True),
         Param("mu_k", "kinetic coefficient μk (<= μs)", "", 0.0, 10.0, 0.8, 0.01, lo_open=True)),
    )  # fmt: skip
    KIND = STATIC_KINETIC

    @property
    def mu_min(self) -> float:
        return self.mu_k

    @property
    def is_coulomb(self) -> bool:
        return self.mu_s == self.mu_k

    def mu_at(self, v_s: Any) -> np.ndarray:
        return np.full(np.shape(v_s), self.mu_k)

    def compiled(self, Vr: float) -> tuple[int, np.ndarray]:
        return STATIC_KINETIC, np.array([self.mu_s, self.mu_k])
