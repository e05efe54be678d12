"""Coulomb friction (2.2a)/(2.2b): one coefficient μ (> 0; μ = ∞ is vanishing sliding, Sect. 3.2).
Compiled: kind COULOMB, p = [μ]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, Param, check_params, register
from .base import FrictionLaw

COULOMB = 0


@register
@dataclass(frozen=True)
class Coulomb(FrictionLaw):
    mu: float = 1.0

    SPEC = LawSpec(
        "coulomb", "friction", "one friction coefficient μ (inf: vanishing sliding)",
        (Param("mu", "friction coefficient μ", "", 0.0, math.inf, 1.0, 0.01, lo_open=True, allow_inf=True),),
    )  # fmt: skip
    KIND = COULOMB

    def __post_init__(self) -> None:
        check_params(self)

    @property
    def mu_static(self) -> float:
        return self.mu

    def mu_at(self, v_s: Any) -> np.ndarray:
        return np.full(np.shape(v_s), self.mu)

    @property
    def is_coulomb(self) -> bool:
        return True

    def compiled(self, Vr: float) -> tuple[int, np.ndarray]:
        return COULOMB, np.array([self.mu])
