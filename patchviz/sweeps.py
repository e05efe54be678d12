"""Curves for the Gough plots and force surfaces (book Sects. 3.3-3.5, Figs. 3.2-3.7).

Each builder makes one batched :func:`patchviz.api.sweep` call and returns a
:class:`CurveFamily` of labelled curves (units in the labels), ready for a plot or a CSV.
Slip definitions: "theoretical" (σ, (1.6)), "practical" (κ, (1.9)) or "geometrical"
(κx, α, (1.12)); angles are swept in degrees.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .api import sweep
from .scenario import Scenario, load_scenario

DEFINITIONS = ("theoretical", "practical", "geometrical")

_LABELS = {
    "sigma_x": ("σx", "-"),
    "sigma_y": ("σy", "-"),
    "kappa_x": ("κx", "-"),
    "kappa_y": ("κy", "-"),
    "alpha_deg": ("α", "deg"),
    "phi": ("ϕ", "1/m"),
    "Fx": ("Fx", "N"),
    "Fy": ("Fy", "N"),
    "Mz": ("Mz", "N·m"),
}


@dataclass(frozen=True)
class Curve:
    """One curve: ``x`` and ``y`` arrays with labels and units; ``at`` the fixed parameters."""

    x_key: str
    y_key: str
    x: np.ndarray
    y: np.ndarray
    at: dict[str, float] = field(default_factory=dict)

    @property
    def x_label(self) -> str:
        n, u = _LABELS.get(self.x_key, (self.x_key, ""))
        return f"{n} ({u})" if u else n

    @property
    def y_label(self) -> str:
        n, u = _LABELS.get(self.y_key, (self.y_key, ""))
        return f"{n} ({u})" if u else n

    @property
    def label(self) -> str:
        """The legend label: the fixed parameters rounded to 3 digits, with units
        ("α = 5.71 deg", "σx = 0.1")."""
        parts = []
        for k, v in self.at.items():
            n, u = _LABELS.get(k, (k, ""))
            parts.append(f"{n} = {v:.3g}" + (f" {u}" if u and u != "-" else ""))
        return ", ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        return {
            "x_key": self.x_key,
            "y_key": self.y_key,
            "x": self.x.tolist(),
            "y": self.y.tolist(),
            "at": self.at,
        }


@dataclass(frozen=True)
class CurveFamily:
    """Curves sharing axes: e.g. the friction circle for several σy."""

    name: str
    title: str
    reference: str
    curves: tuple[Curve, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "title": self.title, "reference": self.reference,
                "curves": [c.to_dict() for c in self.curves]}  # fmt: skip


def _scn(scenario: Scenario | str | os.PathLike | Mapping) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def _check_def(definition: str) -> None:
    if definition not in DEFINITIONS:
        raise ValueError(f"definition = {definition!r} is not valid; valid values: {', '.join(DEFINITIONS)}")


def _long_key(definition: str) -> str:
    return "sigma_x" if definition == "theoretical" else "kappa_x"


def _lat_key(definition: str) -> str:
    return {"theoretical": "sigma_y", "practical": "kappa_y", "geometrical": "alpha_deg"}[definition]


def _range(scn: Scenario, factor: float, n: int) -> np.ndarray:
    s = scn.tyre.sigma_cr if np.isfinite(scn.tyre.sigma_cr) else 0.3
    return np.linspace(-factor * s, factor * s, n)


def friction_circle(
    scenario: Scenario | str | os.PathLike | Mapping,
    lateral: Sequence[float] = (0.03, 0.06, 0.1, 0.15, 0.2, 0.3),
    definition: str = "theoretical",
    n: int = 121,
    long_range: float = 0.9,
) -> CurveFamily:
    """Fy against Fx at constant lateral slip, the longitudinal slip swept over ±long_range
    (Fig. 3.4). ``lateral`` holds σy, κy or α (deg) values by ``definition``."""
    _check_def(definition)
    scn = _scn(scenario)
    lk, yk = _long_key(definition), _lat_key(definition)
    xs = np.linspace(-long_range, long_range, n)
    r = sweep(scn, **{yk: np.asarray(lateral, dtype=float), lk: xs})
    curves = tuple(Curve("Fx", "Fy", r.Fx[i], r.Fy[i], {yk: float(v)}) for i, v in enumerate(lateral))
    return CurveFamily("friction_circle", "Friction circle: Fy against Fx", "Fig. 3.4", curves)


def lateral_curves(
    scenario: Scenario | str | os.PathLike | Mapping,
    longitudinal: Sequence[float] = (0.0, 0.05, 0.1, 0.2),
    definition: str = "theoretical",
    n: int = 121,
    lat_max: float | None = None,
) -> tuple[CurveFamily, CurveFamily, CurveFamily]:
    """Fy and Mz against the lateral slip (σy, κy or α in deg) at constant longitudinal slip,
    and the Gough plot Mz against Fy (Fig. 3.3). One batched call for all three."""
    _check_def(definition)
    scn = _scn(scenario)
    lk, yk = _long_key(definition), _lat_key(definition)
    if lat_max is None:
        lat_max = 2.0 * scn.tyre.sigma_cr if np.isfinite(scn.tyre.sigma_cr) else 0.6
        if definition == "geometrical":
            lat_max = float(np.rad2deg(np.arctan(lat_max)))
    ys = np.linspace(-lat_max, lat_max, n)
    r = sweep(scn, **{lk: np.asarray(longitudinal, dtype=float), yk: ys})
    fy = tuple(Curve(yk, "Fy", ys, r.Fy[i], {lk: float(v)}) for i, v in enumerate(longitudinal))
    mz = tuple(Curve(yk, "Mz", ys, r.Mz[i], {lk: float(v)}) for i, v in enumerate(longitudinal))
    gough = tuple(Curve("Fy", "Mz", r.Fy[i], r.Mz[i], {lk: float(v)}) for i, v in enumerate(longitudinal))
    return (
        CurveFamily("Fy_lateral", "Lateral force against lateral slip", "Fig. 3.3a", fy),
        CurveFamily("Mz_lateral", "Self-aligning moment against lateral slip", "Fig. 3.3b", mz),
        CurveFamily("gough", "Gough plot: Mz against Fy", "Sect. 3.3", gough),
    )


def longitudinal_families(
    scenario: Scenario | str | os.PathLike | Mapping,
    lateral: Sequence[float] = (0.0, 0.05, 0.1, 0.2),
    definition: str = "theoretical",
    n: int = 121,
    long_max: float = 0.9,
) -> tuple[CurveFamily, CurveFamily]:
    """Fx and Mz against σx or κx at constant lateral slip, in one batched sweep: the
    longitudinal curves (Fig. 3.2) and the Mz-σx plot of Figs. 5.3b, 5.4b."""
    _check_def(definition)
    scn = _scn(scenario)
    lk, yk = _long_key(definition), _lat_key(definition)
    xs = np.linspace(-long_max, long_max, n)
    r = sweep(scn, **{yk: np.asarray(lateral, dtype=float), lk: xs})
    fx = tuple(Curve(lk, "Fx", xs, r.Fx[i], {yk: float(v)}) for i, v in enumerate(lateral))
    mz = tuple(Curve(lk, "Mz", xs, r.Mz[i], {yk: float(v)}) for i, v in enumerate(lateral))
    return (
        CurveFamily("Fx_longitudinal", "Longitudinal force against longitudinal slip", "Fig. 3.2", fx),
        CurveFamily(
            "Mz_longitudinal", "Self-aligning moment against longitudinal slip", "Figs. 5.3b, 5.4b", mz
        ),
    )


def longitudinal_curves(
    scenario: Scenario | str | os.PathLike | Mapping,
    lateral: Sequence[float] = (0.0, 0.05, 0.1, 0.2),
    definition: str = "theoretical",
    n: int = 121,
    long_max: float = 0.9,
) -> CurveFamily:
    """Fx against σx or κx at constant lateral slip (the first family of
    :func:`longitudinal_families`)."""
    return longitudinal_families(scenario, lateral, definition, n, long_max)[0]


def spin_curves(
    scenario: Scenario | str | os.PathLike | Mapping,
    phi_max: float | None = None,
    n: int = 201,
) -> tuple[CurveFamily, CurveFamily]:
    """Pure-spin Fy(ϕ) and Mz(ϕ) (Fig. 3.6); the other slips keep the scenario's values. With the
    exact theory a swept ϕ keeps the scenario's camber ratio and its range stops short of the
    spin that would put the cambering centre inside the patch."""
    scn = _scn(scenario)
    if phi_max is None:
        phi_max = 10.0 * scn.tyre.phi_cr if np.isfinite(scn.tyre.phi_cr) else 40.0
    spec = scn.slip
    total = spec.phi_gamma + spec.phi_psi
    if scn.solve.theory == "exact" and spec.definition != "geometrical" and total != 0.0 and spec.phi_gamma:
        # a swept ϕ keeps χγ = ϕγ/ϕ; the cambering centre must stay outside the patch, |ϕγ| b < 1 (5.27)
        phi_max = min(phi_max, 0.95 / (scn.tyre.b * abs(spec.phi_gamma / total)))
    ph = np.linspace(-phi_max, phi_max, n)
    r = sweep(scn, phi=ph) if spec.definition != "geometrical" else sweep(scn, phi_psi=ph)
    key = "phi" if spec.definition != "geometrical" else "phi_psi"
    return (
        CurveFamily("Fy_spin", "Lateral force against spin", "Fig. 3.6a", (Curve(key, "Fy", ph, r.Fy),)),
        CurveFamily(
            "Mz_spin", "Self-aligning moment against spin", "Fig. 3.6b", (Curve(key, "Mz", ph, r.Mz),)
        ),
    )


@dataclass(frozen=True)
class ForceSurface:
    """Forces over a (σx, σy) grid (Fig. 3.2): arrays (n_x, n_y) in N and N·m."""

    x_key: str
    y_key: str
    x: np.ndarray
    y: np.ndarray
    Fx: np.ndarray
    Fy: np.ndarray
    Mz: np.ndarray

    @property
    def Ft(self) -> np.ndarray:
        return np.hypot(self.Fx, self.Fy)


def force_surface(
    scenario: Scenario | str | os.PathLike | Mapping,
    definition: str = "theoretical",
    n: int = 41,
    extent: float | None = None,
) -> ForceSurface:
    """Fx, Fy, Ft and Mz over the translational slips (Fig. 3.2), one batched call."""
    _check_def(definition)
    scn = _scn(scenario)
    lk, yk = _long_key(definition), _lat_key(definition)
    if extent is None:
        extent = 2.0 * scn.tyre.sigma_cr if np.isfinite(scn.tyre.sigma_cr) else 0.6
    xs = np.linspace(-extent, extent, n)
    ys = xs if definition != "geometrical" else np.rad2deg(np.arctan(xs))
    r = sweep(scn, **{lk: xs, yk: ys})
    return ForceSurface(lk, yk, xs, ys, r.Fx, r.Fy, r.Mz)
