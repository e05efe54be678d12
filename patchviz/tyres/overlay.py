"""A real tyre beside a scenario's brush tyre: the data behind the overlay plots and the residuals.

:func:`overlay` is a pure function (no plotting, no viser) for the explorer's Data tab and for
``patchviz compare``: at the operating load it returns, for each Gough plot — Fy(α), Mz(α),
Fx(κ), Mz(Fy) (the Gough plot, Sect. 3.3) and, for combined-slip data or a ``.tir`` sampled in
Fx and Fy, the friction circle Fy(Fx) (Fig. 3.4; the MF's combined slip (4.E50), (4.E58)) — the
measured points near that load (or the Magic Formula's curves), the brush curve
(one :func:`patchviz.api.sweep` call per plot) and, with a ``.tir``, the MF curve; plus the
residuals of every point (RMS and max, N and % of the peak).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import api
from ..scenario import Scenario
from .fit import ChannelResidual, brush_residuals
from .sources import TyreData

LOAD_MATCH = 0.05  # points within 5 % of the operating load are drawn
MF_CIRCLE_ALPHAS_DEG = (2.0, 4.0, 8.0)  # the friction circle of a .tir: Fy(Fx) at these slip angles


@dataclass(frozen=True)
class Series:
    """One line or point set of a plot: ``x``, ``y`` and a ``label`` for the legend."""

    label: str
    x: np.ndarray
    y: np.ndarray
    kind: str = "line"  # "line" (brush), "dashed" (Magic Formula), "points" (measurements)
    group: int = 0  # series of one group (e.g. one slip angle) share a colour

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "kind": self.kind, "group": self.group, "x": self.x.tolist(),
                "y": self.y.tolist()}  # fmt: skip


@dataclass(frozen=True)
class OverlayPlot:
    """One overlay plot: ``name`` (Fy_alpha, Mz_alpha, Fx_kappa, gough, friction_circle), axis
    labels with units, and its series."""

    name: str
    title: str
    x_label: str
    y_label: str
    series: tuple[Series, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "title": self.title, "x_label": self.x_label, "y_label": self.y_label,
                "series": [s.to_dict() for s in self.series]}  # fmt: skip


@dataclass(frozen=True)
class Overlay:
    """The overlay at load ``Fz`` (N): the plots and the residuals over all the data."""

    source: str
    Fz: float
    plots: tuple[OverlayPlot, ...]
    residuals: dict[str, ChannelResidual]

    def plot(self, name: str) -> OverlayPlot:
        for p in self.plots:
            if p.name == name:
                return p
        raise KeyError(f"no overlay plot {name!r}; plots: {', '.join(p.name for p in self.plots)}")

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "Fz": self.Fz, "plots": [p.to_dict() for p in self.plots],
                "residuals": {c: r.to_dict() for c, r in self.residuals.items()}}  # fmt: skip

    def residual_rows(self) -> list[tuple[str, str, float, float, float, float, int]]:
        """(channel, unit, RMS, max, RMS %, max %, n) for a table."""
        return [
            (c, r.unit, r.rms, r.max, r.rms_percent, r.max_percent, r.n) for c, r in self.residuals.items()
        ]


def _finite(*arrays: np.ndarray) -> None:
    for a in arrays:
        if not np.all(np.isfinite(a)):
            raise ValueError("overlay: non-finite values in a curve; check the scenario and the data")


def _brush_circle(scn: Scenario, alphas: np.ndarray, kappa: np.ndarray) -> list[Series]:
    """The brush tyre's friction circle (Fig. 3.4): Fy against Fx over κx at each slip angle α."""
    fc = api.sweep(scn, alpha_deg=alphas, kappa_x=kappa)
    return [
        Series(f"brush, α = {a:g} deg", np.asarray(fc.Fx[i], float), np.asarray(fc.Fy[i], float), "line", i)
        for i, a in enumerate(alphas)
    ]


def overlay(scenario: Scenario, data: TyreData, Fz: float | None = None, n: int = 121) -> Overlay:
    """The overlay data of ``data`` beside ``scenario`` at load ``Fz`` (default the scenario's;
    a [load] section is followed), curves of ``n`` points (see the module docstring)."""
    if not isinstance(scenario, Scenario) or not isinstance(data, TyreData):
        raise ValueError("overlay needs a Scenario and TyreData")
    fz = float(scenario.tyre.Fz if Fz is None else Fz)
    if not (np.isfinite(fz) and fz > 0):
        raise ValueError(f"Fz = {Fz!r} is out of range; valid range: > 0 N")
    scn = scenario.with_tyre(Fz=fz).with_slip("practical", kappa_x=0.0, alpha=0.0)
    residuals, _ = brush_residuals(scn, data.datasets)
    keys = ("alpha", "kappa", "Fx", "Fy", "Mz", "has_Fx", "has_Fy", "has_Mz")
    pts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    alpha_max, kappa_max = np.deg2rad(12.0), 0.25
    for d in data.datasets:
        near = np.abs(d.Fz / fz - 1.0) <= LOAD_MATCH
        alpha_max = max(alpha_max, float(np.max(np.abs(d.alpha))))
        kappa_max = max(kappa_max, float(np.max(np.abs(d.kappa))))
        pts["alpha"].append(d.alpha[near])
        pts["kappa"].append(d.kappa[near])
        for c in ("Fx", "Fy", "Mz"):
            v = getattr(d, c)
            pts[c].append(v[near] if v is not None else np.zeros(np.count_nonzero(near)))
            pts["has_" + c].append(np.full(np.count_nonzero(near), v is not None))
    P = {k: np.concatenate(v) if v else np.zeros(0) for k, v in pts.items()}
    pure_lat = (np.abs(P["kappa"]) <= 1e-9) if P["kappa"].size else np.zeros(0, bool)
    pure_long = (np.abs(P["alpha"]) <= 1e-9) if P["alpha"].size else np.zeros(0, bool)
    a_deg = np.linspace(-np.rad2deg(alpha_max), np.rad2deg(alpha_max), n)
    kap = np.linspace(-kappa_max, kappa_max, n)
    lat = api.sweep(scn, alpha_deg=a_deg)
    lon = api.sweep(scn, kappa_x=kap)
    blat_fy, blat_mz, blon_fx = (np.asarray(x, dtype=float) for x in (lat.Fy, lat.Mz, lon.Fx))
    _finite(blat_fy, blat_mz, blon_fx)
    mf = None
    if data.mf is not None:
        z = np.zeros_like(a_deg)
        ml = data.mf.book(z, np.deg2rad(a_deg), np.full_like(a_deg, fz))
        mk = data.mf.book(kap, np.zeros_like(kap), np.full_like(kap, fz))
        mf = {"Fy": ml["Fy"], "Mz": ml["Mz"], "Fx": mk["Fx"]}
    where = f" at Fz = {fz:g} N"
    brush = f"brush tyre ({scenario.title[:50]})"
    src = Path(data.source).name[:60]
    plots = []

    def add(name: str, title: str, xl: str, yl: str, x_pts: Any, y_pts: Any, xb: Any, yb: Any,
            xm: Any = None, ym: Any = None) -> None:  # fmt: skip
        series = [Series(brush, np.asarray(xb, float), np.asarray(yb, float), "line", 0)]
        if xm is not None:
            series.append(
                Series(f"Magic Formula ({src})", np.asarray(xm, float), np.asarray(ym, float), "dashed", 1)
            )
        if x_pts is not None and np.size(x_pts):
            series.append(
                Series(f"data ({src})", np.asarray(x_pts, float), np.asarray(y_pts, float), "points", 2)
            )
        if len(series) > 1 or name in ("Fy_alpha",):
            plots.append(OverlayPlot(name, title + where, xl, yl, tuple(series)))

    mf_only = data.mf is not None
    m = pure_lat & P["has_Fy"].astype(bool) if P["has_Fy"].size else np.zeros(0, bool)
    add("Fy_alpha", "Lateral force against slip angle", "α (deg)", "Fy (N)",
        None if mf_only else np.rad2deg(P["alpha"][m]), None if mf_only else P["Fy"][m], a_deg, blat_fy,
        a_deg if mf else None, mf["Fy"] if mf else None)  # fmt: skip
    m = pure_lat & P["has_Mz"].astype(bool) if P["has_Mz"].size else np.zeros(0, bool)
    if np.any(m) or (mf and "Mz" in data.channels):
        add("Mz_alpha", "Self-aligning moment against slip angle", "α (deg)", "Mz (N·m)",
            None if mf_only else np.rad2deg(P["alpha"][m]), None if mf_only else P["Mz"][m], a_deg, blat_mz,
            a_deg if mf else None, mf["Mz"] if mf else None)  # fmt: skip
    m = pure_long & P["has_Fx"].astype(bool) if P["has_Fx"].size else np.zeros(0, bool)
    if np.any(m) or (mf and "Fx" in data.channels):
        add("Fx_kappa", "Longitudinal force against longitudinal slip", "κx (-)", "Fx (N)",
            None if mf_only else P["kappa"][m], None if mf_only else P["Fx"][m], kap, blon_fx,
            kap if mf else None, mf["Fx"] if mf else None)  # fmt: skip
    both = pure_lat & P["has_Fy"].astype(bool) & P["has_Mz"].astype(bool) if P["has_Mz"].size else None
    if (both is not None and np.any(both)) or (mf and "Mz" in data.channels):
        add("gough", "Gough plot: Mz against Fy", "Fy (N)", "Mz (N·m)",
            None if mf_only or both is None else P["Fy"][both],
            None if mf_only or both is None else P["Mz"][both],
            blat_fy, blat_mz, mf["Fy"] if mf else None, mf["Mz"] if mf else None)  # fmt: skip
    comb = (~pure_lat & ~pure_long & P["has_Fx"].astype(bool) & P["has_Fy"].astype(bool)
            if P["has_Fx"].size else np.zeros(0, bool))  # fmt: skip
    if np.any(comb):
        comb = ~pure_long & P["has_Fx"].astype(bool) & P["has_Fy"].astype(bool)  # the α = const curves
        alphas = np.unique(np.round(np.rad2deg(P["alpha"][comb]), 3))[:6]
        series = _brush_circle(scn, alphas, kap)
        series.append(Series(f"data ({src})", P["Fx"][comb], P["Fy"][comb], "points", len(alphas)))
        title = "Friction circle: Fy against Fx" + where
        plots.append(OverlayPlot("friction_circle", title, "Fx (N)", "Fy (N)", tuple(series)))
    elif data.mf is not None and {"Fx", "Fy"} <= set(data.channels):
        alphas = np.array(MF_CIRCLE_ALPHAS_DEG)
        brush = _brush_circle(scn, alphas, kap)
        series = []
        for i, a in enumerate(alphas):  # each slip angle: the brush curve, then the MF's
            series.append(brush[i])
            m = data.mf.book(kap, np.full_like(kap, np.deg2rad(a)), np.full_like(kap, fz))
            series.append(Series(f"Magic Formula, α = {a:g} deg", m["Fx"], m["Fy"], "dashed", i))
        title = "Friction circle: Fy against Fx" + where
        plots.append(OverlayPlot("friction_circle", title, "Fx (N)", "Fy (N)", tuple(series)))
    for p in plots:
        for s in p.series:
            _finite(s.x, s.y)
    return Overlay(data.source, fz, tuple(plots), residuals)
