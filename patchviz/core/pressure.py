"""Vertical pressure distributions (book Sect. 3.1, Example 3.1.3).

The parabolic distribution (3.9) qz(ξ, η) = (qz*/a²) ξ (ξT(η) − ξ), with ξT = 2a on the
rectangle (3.7), (3.22) and ξT = 2a√(1 − η²/b²) on the ellipse (3.8). It is normalised so that
∫∫ qz dA = Fz: qz* = 3Fz/(8ab) (rectangle), qz* = 2Fz/(πab) (ellipse). Units: Pa.
"""

from __future__ import annotations

import numpy as np

from .params import TyreParams


def leading_edge(params: TyreParams, eta: np.ndarray) -> np.ndarray:
    """xL(η), m: a (3.3a) or a√(1 − η²/b²) (3.4a)."""
    eta = np.asarray(eta, dtype=float)
    if params.shape == "rectangular" or params.thin:
        return np.full_like(eta, params.a)
    return params.a * np.sqrt(np.clip(1.0 - (eta / params.b) ** 2, 0.0, None))


def trailing_xi(params: TyreParams, eta: np.ndarray) -> np.ndarray:
    """ξT(η), m: 2a (3.7) or 2a√(1 − η²/b²) (3.8)."""
    return 2.0 * leading_edge(params, eta)


def qz(params: TyreParams, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Parabolic pressure (3.9), Pa, at local coordinates (ξ, η) (3.5); zero outside the patch."""
    xi = np.asarray(xi, dtype=float)
    xiT = trailing_xi(params, np.asarray(eta, dtype=float))
    q = params.qz_star / params.a**2 * xi * (xiT - xi)
    return np.where((xi >= 0.0) & (xi <= xiT), q, 0.0)


def qz_line(params: TyreParams, xi: np.ndarray) -> np.ndarray:
    """Thin-tyre line pressure (3.22), Pa: (qz*/a²) ξ (2a − ξ) with qz* = 3Fz/(8ab).

    Integrated over 0 ≤ ξ ≤ 2a and the width 2b it gives Fz (Sects. 3.4, 3.5).
    """
    xi = np.asarray(xi, dtype=float)
    qs = 3.0 * params.Fz / (8.0 * params.a * params.b)
    q = qs / params.a**2 * xi * (2.0 * params.a - xi)
    return np.where((xi >= 0.0) & (xi <= 2.0 * params.a), q, 0.0)


def dqz_dxi_leading(params: TyreParams, eta: np.ndarray) -> np.ndarray:
    """Slope ∂qz/∂ξ at the leading edge ξ = 0, Pa/m (enters σ* of (3.20))."""
    return params.qz_star / params.a**2 * trailing_xi(params, eta)
