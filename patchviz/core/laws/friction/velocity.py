"""Speed-dependent (Stribeck-type) friction: μ(v_s) = μk + (μs − μk)·exp(−(|v_s|/v_S)^δ), v_s the
sliding speed (m/s) = Vr·|v̄s| with the rolling speed Vr (m/s) and the nondimensional
micro-sliding velocity v̄s (3.10). Adhesion holds up to μs·qz; the return mapping solves the
scalar equation |K u| = μ(Vr|u − u_t|/h)·qz per sliding bristle (see
:func:`patchviz.core.laws.friction.compiled.return_map`). v_S → ∞ gives Coulomb with μs,
μs = μk Coulomb with μk. Compiled: kind VELOCITY, p = [μs, μk, v_S, δ, Vr]; kind COULOMB,
p = [μ], when one coefficient is in effect."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, Param, register
from .base import FrictionLaw, TwoCoefficients
from .coulomb import COULOMB

VELOCITY = 2


@register
@dataclass(frozen=True)
class Velocity(TwoCoefficients, FrictionLaw):
    mu_s: float = 1.0
    mu_k: float = 0.7
    v_S: float = 3.0
    delta: float = 1.0

    SPEC = LawSpec(
        "velocity", "friction", "Stribeck: μ = μk + (μs − μk)exp(−(|v_s|/v_S)^δ)",
        (Param("mu_s", "static coefficient μs", "", 0.0, 10.0, 1.0, 0.01, lo_open=True),
         Param("mu_k", "kinetic coefficient μk (<= μs)", "", 0.0, 10.0, 0.7, 0.01, lo_open=True),
         Param("v_S", "Stribeck speed v_S", "m/s", 0.0, math.inf, 3.0, 0.1, lo_open=True, allow_inf=True),
         Param("delta", "Stribeck exponent δ", "", 0.0, 10.0, 1.0, 0.1, lo_open=True)),
    )  # fmt: skip
    KIND = VELOCITY
    SPEED = True

    @property
    def mu_min(self) -> float:
        return self.mu_s if math.isinf(self.v_S) else self.mu_k

    @property
    def is_coulomb(self) -> bool:
        return self.mu_s == self.mu_k or math.isinf(self.v_S)

    def mu_at(self, v_s: Any) -> np.ndarray:
        v = np.abs(np.asarray(v_s, dtype=float))
        if math.isinf(self.v_S):
            return np.full(v.shape, self.mu_s)
        return self.mu_k + (self.mu_s - self.mu_k) * np.exp(-((v / self.v_S) ** self.delta))

    def compiled(self, Vr: float) -> tuple[int, np.ndarray]:
        if self.is_coulomb:  # one coefficient in effect: Coulomb's kind (and its BDF2 step)
            return COULOMB, np.array([self.mu_min])
        return VELOCITY, np.array([self.mu_s, self.mu_k, self.v_S, self.delta, float(Vr)])
