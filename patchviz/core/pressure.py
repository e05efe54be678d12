"""Vertical pressure distributions (book Sect. 3.1, Example 3.1.3) on the tyre's patch.

The law is ``params.pressure`` (:mod:`patchviz.core.laws.pressure`); the default is the
parabola (3.9) qz(ξ, η) = (qz*/a²) ξ (ξT(η) − ξ), with ξT = 2a on the rectangle (3.7), (3.22)
and ξT = 2a√(1 − η²/b²) on the ellipse (3.8), normalised so that ∫∫ qz dA = Fz:
qz* = 3Fz/(8ab) (rectangle), qz* = 2Fz/(πab) (ellipse). Units: Pa.
"""

from __future__ import annotations

import numpy as np

from .laws.pressure.base import leading_edge as _leading_edge
from .params import TyreParams


def leading_edge(params: TyreParams, eta: np.ndarray) -> np.ndarray:
    """xL(η), m: a (3.3a) or a√(1 − η²/b²) (3.4a)."""
    return _leading_edge(params, eta)


def trailing_xi(params: TyreParams, eta: np.ndarray) -> np.ndarray:
    """ξT(η), m: 2a (3.7) or 2a√(1 − η²/b²) (3.8)."""
    return 2.0 * leading_edge(params, eta)


def qz(params: TyreParams, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Pressure of ``params.pressure`` (the parabola (3.9) by default), Pa, at local
    coordinates (ξ, η) (3.5); zero outside the patch."""
    return params.pressure.qz(params, xi, eta)


def qz_line(params: TyreParams, xi: np.ndarray) -> np.ndarray:
    """Thin-tyre line pressure, Pa: (3.22) (qz*/a²) ξ (2a − ξ) with qz* = 3Fz/(8ab) by default.

    Integrated over 0 ≤ ξ ≤ 2a and the width 2b it gives Fz (Sects. 3.4, 3.5).
    """
    return params.pressure.qz_line(params, xi)


def strip_loads(params: TyreParams, eta: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Load (N) of each strip [η − w/2, η + w/2] under the pressure law."""
    return params.pressure.strip_loads(params, np.asarray(eta, dtype=float), np.asarray(width, dtype=float))


def dqz_dxi_leading(params: TyreParams, eta: np.ndarray) -> np.ndarray:
    """Slope ∂qz/∂ξ of the parabola (3.9) at the leading edge ξ = 0, Pa/m (enters σ* of (3.20))."""
    return params.qz_star / params.a**2 * trailing_xi(params, eta)
