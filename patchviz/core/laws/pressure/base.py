"""The pressure-law base class: the Python face (qz, strip loads, line pressure, peak, centre of
pressure) from one row profile, and the default compiled face (a sampled table).

Coordinates: along a row η the law sees u = x/xL(η) in [−1, 1] (u = 1 at the leading edge,
x = xL − ξ by (3.5)), v = η/b and r = xL(η)/a (1 on the rectangle and the thin tyre,
√(1 − η²/b²) on the ellipse). A law gives the unnormalised ``profile(u, v, r)`` (>= 0); the
pressure is qz = Q·profile with the scale Q fixed by ∫∫ qz dA = Fz (on the thin-tyre line:
∫ qz dξ · 2b = Fz). Units: Pa, m, N.

``geo`` is anything with ``shape``, ``a``, ``b``, ``Fz`` and ``thin`` (a TyreParams).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from ..spec import LawSpec

_GL_U = np.polynomial.legendre.leggauss(64)
_GL_S = np.polynomial.legendre.leggauss(12)
_GL_T = np.polynomial.legendre.leggauss(96)
#: samples of the compiled table face of a law without a compiled kind of its own
SAMPLE_XI, SAMPLE_ETA = 513, 129


def _geo_key(geo: Any) -> tuple:
    return (geo.shape, float(geo.a), float(geo.b), float(geo.Fz), bool(geo.thin))


def leading_edge(geo: Any, eta: Any) -> np.ndarray:
    """xL(η), m: a (3.3a) or a√(1 − η²/b²) (3.4a)."""
    eta = np.asarray(eta, dtype=float)
    if geo.shape == "rectangular" or geo.thin:
        return np.full_like(eta, geo.a)
    return geo.a * np.sqrt(np.clip(1.0 - (eta / geo.b) ** 2, 0.0, None))


class PressureLaw:
    """Base class of the pressure laws (subclasses are frozen dataclasses with a ``SPEC``).

    Subclasses define :meth:`profile`; they may override :meth:`row_integral` (exact row load
    per unit Q and per unit xL) and :meth:`compiled` (their own kind of :func:`qz_at`)."""

    SPEC: LawSpec
    #: the kind of :func:`patchviz.core.laws.pressure.compiled.qz_at`; None: sampled table (kind TABLE)
    KIND: int | None = None

    # ------------------------------------------------------------------ to override
    def profile(self, u: np.ndarray, v: np.ndarray, r: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def row_integral(self, v: np.ndarray, r: np.ndarray) -> np.ndarray:
        """∫_{−1}^{1} profile(u, v, r) du for each (v, r) (u = sin t substitution, Gauss-Legendre)."""
        t, w = _GL_U
        t = 0.5 * math.pi * t
        w = 0.5 * math.pi * w
        v = np.asarray(v, dtype=float)[..., None]
        r = np.asarray(r, dtype=float)[..., None]
        return (self.profile(np.sin(t), v, r) * np.cos(t) * w).sum(-1)

    def row_moment(self, v: np.ndarray, r: np.ndarray) -> np.ndarray:
        """∫_{−1}^{1} u profile(u, v, r) du (centre of pressure of a row, per unit xL)."""
        t, w = _GL_U
        t = 0.5 * math.pi * t
        w = 0.5 * math.pi * w
        v = np.asarray(v, dtype=float)[..., None]
        r = np.asarray(r, dtype=float)[..., None]
        return (np.sin(t) * self.profile(np.sin(t), v, r) * np.cos(t) * w).sum(-1)

    # ------------------------------------------------------------------ derived
    @property
    def name(self) -> str:
        return self.SPEC.name

    @property
    def concave(self) -> bool:
        """Concave along every row (Assumption 3.1.2 of the book)."""
        return self.SPEC.concave

    def to_dict(self) -> dict[str, Any]:
        from ..spec import law_params

        return law_params(self)

    def _integral(self, geo: Any, weight: str = "load") -> float:
        """∫∫ profile dA (``load``) or ∫∫ x profile dA (``moment``) over the patch, by the row
        integrals and Gauss-Legendre across η (θ-substitution η = b sin θ on the ellipse)."""
        row = self.row_integral if weight == "load" else self.row_moment
        a, b = float(geo.a), float(geo.b)
        lever = 1.0 if weight == "load" else a
        if geo.thin:
            return float(2.0 * b * a * lever * row(np.zeros(1), np.ones(1))[0])
        if geo.shape == "rectangular":
            t, w = _GL_T
            return float(a * b * lever * (row(t, np.ones_like(t)) * w).sum())
        t, w = _GL_T
        th = 0.5 * math.pi * t
        c = np.cos(th)
        p = 2.0 if weight == "load" else 3.0  # xL dη = ab cos²θ dθ; the lever x = u xL adds cos θ
        return float(a * b * lever * (0.5 * math.pi * w * c**p * row(np.sin(th), c)).sum())

    def scale(self, geo: Any) -> float:
        """Q (Pa) with ∫∫ Q profile dA = Fz."""
        return _scale(self, _geo_key(geo))

    def qz(self, geo: Any, xi: Any, eta: Any) -> np.ndarray:
        """Pressure (Pa) at local coordinates (ξ, η) (3.5); zero outside the patch."""
        xi = np.asarray(xi, dtype=float)
        eta = np.asarray(eta, dtype=float)
        xL = leading_edge(geo, eta)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(xL > 0.0, 1.0 - xi / np.where(xL > 0.0, xL, 1.0), 0.0)
        v = np.zeros_like(eta) if geo.thin else eta / geo.b
        r = xL / geo.a
        inside = (xi >= 0.0) & (xi <= 2.0 * xL) & (xL > 0.0)
        q = self.scale(geo) * self.profile(np.clip(u, -1.0, 1.0), v + 0 * u, r + 0 * u)
        return np.where(inside, q, 0.0)

    def qz_line(self, geo: Any, xi: Any) -> np.ndarray:
        """Thin-tyre line pressure (Pa) at ξ (the single row η = 0 of width 2b)."""
        return self.qz(geo, xi, np.zeros_like(np.asarray(xi, dtype=float)))

    def strip_loads(self, geo: Any, eta: Any, width: Any) -> np.ndarray:
        """Load (N) of each strip [η − w/2, η + w/2]; they sum to Fz over a tiling of the width."""
        eta = np.asarray(eta, dtype=float)
        width = np.asarray(width, dtype=float)
        if geo.thin:
            return np.full(eta.shape, float(geo.Fz))
        a, b = float(geo.a), float(geo.b)
        Q = self.scale(geo)
        t, w = _GL_S
        lo = np.clip(eta - 0.5 * width, -b, b)
        hi = np.clip(eta + 0.5 * width, -b, b)
        if geo.shape == "rectangular":
            y = 0.5 * (lo + hi)[:, None] + 0.5 * (hi - lo)[:, None] * t[None, :]
            f = self.row_integral(y / b, np.ones_like(y))
            out = Q * a * (0.5 * (hi - lo)[:, None] * w[None, :] * f).sum(-1)
        else:
            t0, t1 = np.arcsin(lo / b), np.arcsin(hi / b)
            th = 0.5 * (t0 + t1)[:, None] + 0.5 * (t1 - t0)[:, None] * t[None, :]
            c = np.cos(th)
            f = self.row_integral(np.sin(th), c)
            out = Q * a * b * (0.5 * (t1 - t0)[:, None] * w[None, :] * c * c * f).sum(-1)
        total = out.sum()
        if abs(float(width.sum()) - 2.0 * b) <= 1e-12 * b and total > 0.0:
            out = out * (float(geo.Fz) / total)  # a tiling of the width carries Fz exactly
        return out

    def peak(self, geo: Any) -> float:
        """Largest pressure on the patch, Pa (sampled)."""
        return _peak(self, _geo_key(geo))

    def centre_of_pressure(self, geo: Any) -> float:
        """x_p = ∫∫ x qz dA / Fz, m (> 0: ahead of the centre O)."""
        return self.scale(geo) * self._integral(geo, "moment") / float(geo.Fz)

    def compiled(self, geo: Any) -> tuple[int, np.ndarray]:
        """(kind, p) for :func:`~patchviz.core.laws.pressure.compiled.qz_at`. Default: the profile
        sampled on SAMPLE_XI × SAMPLE_ETA points of (ξ/ξT, η/b), bilinear (kind TABLE)."""
        return _sampled(self, _geo_key(geo))

    def check_geometry(self, geo: Any) -> None:
        """ValueError when the law does not fit the patch (default: always fits)."""


class _Geo:
    def __init__(self, key: tuple) -> None:
        self.shape, self.a, self.b, self.Fz, self.thin = key


@functools.lru_cache(maxsize=256)
def _scale(law: PressureLaw, key: tuple) -> float:
    geo = _Geo(key)
    return float(geo.Fz) / law._integral(geo)


@functools.lru_cache(maxsize=256)
def _peak(law: PressureLaw, key: tuple) -> float:
    geo = _Geo(key)
    eta = np.array([0.0]) if geo.thin else np.linspace(-geo.b, geo.b, 201)
    s = np.linspace(0.0, 1.0, 1001)
    xL = leading_edge(geo, eta)
    q = law.qz(geo, 2.0 * xL[:, None] * s[None, :], eta[:, None])
    return float(q.max())


@functools.lru_cache(maxsize=64)
def _sampled(law: PressureLaw, key: tuple) -> tuple[int, np.ndarray]:
    from .compiled import TABLE, table_params

    geo = _Geo(key)
    s = np.linspace(0.0, 1.0, SAMPLE_XI)
    v = np.array([0.0]) if geo.thin else np.linspace(-1.0, 1.0, SAMPLE_ETA)
    eta = v * geo.b
    xL = leading_edge(geo, eta)
    q = law.qz(geo, 2.0 * xL[:, None] * s[None, :], eta[:, None])
    # rows of zero length (the ellipse's tips) take the limit of the profile
    q = np.where(xL[:, None] > 0.0, q, 0.0)
    p = table_params(1.0, s, v, q.T)
    p.setflags(write=False)
    return TABLE, p
