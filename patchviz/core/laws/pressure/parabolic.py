"""Parabolic pressure (book (3.9), (3.22)), the default.

qz(ξ, η) = (qz*/a²) ξ (ξT(η) − ξ), ξT = 2a (rectangle, (3.7)) or 2a√(1 − η²/b²) (ellipse,
(3.8)); qz* = 3Fz/(8ab) (rectangle, thin tyre) or 2Fz/(πab) (ellipse). In the law's coordinates
the profile is r²(1 − u²). Concave: Assumption 3.1.2 holds. No parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import LawSpec, register
from .base import PressureLaw, leading_edge
from .compiled import PARABOLIC


def qz_star(geo: Any) -> float:
    """qz* of (3.9)/(3.22), Pa: 3Fz/(8ab) (rectangle, thin tyre), 2Fz/(πab) (ellipse)."""
    if geo.shape == "rectangular" or geo.thin:
        return 3.0 * geo.Fz / (8.0 * geo.a * geo.b)
    return 2.0 * geo.Fz / (np.pi * geo.a * geo.b)


def _ellipse_cube_primitive(u: np.ndarray) -> np.ndarray:
    """∫ (1 − u²)^{3/2} du = [u(5 − 2u²)√(1 − u²) + 3 arcsin u] / 8."""
    u = np.clip(u, -1.0, 1.0)
    return (u * (5.0 - 2.0 * u * u) * np.sqrt(1.0 - u * u) + 3.0 * np.arcsin(u)) / 8.0


@register
@dataclass(frozen=True)
class Parabolic(PressureLaw):
    SPEC = LawSpec("parabolic", "pressure", "the book's parabola (3.9)/(3.22)", (), concave=True)
    KIND = PARABOLIC

    def profile(self, u, v, r):
        return r * r * (1.0 - u * u)

    def row_integral(self, v, r):
        return 4.0 / 3.0 * np.asarray(r, dtype=float) ** 2

    def row_moment(self, v, r):
        return np.zeros_like(np.asarray(r, dtype=float))

    def scale(self, geo: Any) -> float:
        return qz_star(geo)

    def qz(self, geo: Any, xi: Any, eta: Any) -> np.ndarray:
        """(3.9), Pa; zero outside the patch."""
        xi = np.asarray(xi, dtype=float)
        xiT = 2.0 * leading_edge(geo, np.asarray(eta, dtype=float))
        q = qz_star(geo) / geo.a**2 * xi * (xiT - xi)
        return np.where((xi >= 0.0) & (xi <= xiT), q, 0.0)

    def qz_line(self, geo: Any, xi: Any) -> np.ndarray:
        """(3.22), Pa: (qz*/a²) ξ (2a − ξ) with qz* = 3Fz/(8ab)."""
        xi = np.asarray(xi, dtype=float)
        qs = 3.0 * geo.Fz / (8.0 * geo.a * geo.b)
        q = qs / geo.a**2 * xi * (2.0 * geo.a - xi)
        return np.where((xi >= 0.0) & (xi <= 2.0 * geo.a), q, 0.0)

    def strip_loads(self, geo: Any, eta: Any, width: Any) -> np.ndarray:
        """Exact strip loads (N): per unit width a row carries (qz*/a²) ξT³/6."""
        eta = np.asarray(eta, dtype=float)
        width = np.asarray(width, dtype=float)
        if geo.thin:
            return np.full(eta.shape, float(geo.Fz))
        qs = qz_star(geo)
        if geo.shape == "rectangular":
            return qs / geo.a**2 * (2.0 * geo.a) ** 3 / 6.0 * width
        lo = (eta - 0.5 * width) / geo.b
        hi = (eta + 0.5 * width) / geo.b
        prim = _ellipse_cube_primitive(hi) - _ellipse_cube_primitive(lo)
        return qs / geo.a**2 * (2.0 * geo.a) ** 3 / 6.0 * geo.b * prim

    def peak(self, geo: Any) -> float:
        return qz_star(geo)

    def centre_of_pressure(self, geo: Any) -> float:
        return 0.0

    def compiled(self, geo: Any) -> tuple[int, np.ndarray]:
        return PARABOLIC, np.array([qz_star(geo)])
