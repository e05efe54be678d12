"""Publication plots with matplotlib (Agg) from the explorer's plot data, and that plot data
for a scenario without a browser.

:func:`draw_plot` draws one :class:`~patchviz.viz.plots.PlotData` (the data behind a uPlot of
the explorer) on a matplotlib Axes: every series with its colour and label, the operating point
as a marker, axis labels with units in the book's notation (σx, σy, ϕ, Fx [N], Mz [N m]) and a
legend. :func:`steady_plot_data` builds the explorer's steady plots (friction circle, Fy and Mz
against the lateral slip, the Gough plot, Fx against the longitudinal slip, pure-spin curves)
with the same :mod:`patchviz.sweeps` builders; :func:`transient_plot_data` the curves Fx, Fy,
Mz against s̄ = s/2a of a transient run.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from .. import sweeps
from ..scenario import Scenario
from ..sweeps import Curve, CurveFamily
from ..viz.plots import MODEL_LABELS, PlotData, make_plot_data, reference_values
from .common import axis_label, check_finite, figure_bytes, new_figure

PLOT_N = 81
# the lateral family (Fy, Mz against the lateral slip, and the Gough plot Mz against Fy, whose
# points crowd where Fy saturates) is sampled 4 times finer, and no point of it is thinned out,
# so that the exported curves are smooth (on the default tyre every chord stays within 1/1000 of the
# axis range of the true curve, against 1/200 with PLOT_N points)
LATERAL_N = 4 * (PLOT_N - 1) + 1
PLOT_GRID = (60, 16)


def _series_points(pd: PlotData, i: int) -> tuple[np.ndarray, np.ndarray]:
    """The finite points of series ``i`` (NaN marks x outside the curve's own range); an
    infinite value is an error."""
    x, y = np.asarray(pd.x, dtype=float), np.asarray(pd.ys[i], dtype=float)
    if np.any(np.isinf(x)) or np.any(np.isinf(y)):
        raise ValueError(f"export of plot {pd.title!r}, series {pd.labels[i]!r}: infinite values")
    ok = np.isfinite(y)
    return x[ok], y[ok]


def draw_plot(ax: Any, pd: PlotData, highlight_first: bool = True) -> None:
    """Draw ``pd`` on ``ax``: curves, operating-point marker, labels with units, legend, grid."""
    n_lines = 0
    for i, (label, color) in enumerate(zip(pd.labels, pd.colors)):
        x, y = _series_points(pd, i)
        if x.size == 0:
            continue
        if i == pd.marker_series_index:
            ax.plot(x, y, "o", color=color, ms=7, label=label, zorder=5)
            continue
        lw = 2.4 if (highlight_first and n_lines == 0 and pd.marker_series_index is not None) else 1.5
        # a curve split into monotone branches draws each branch; label only the first one
        base = label.split(" [branch ")[0]
        shown = label if " [branch " not in label else (base if label.endswith("[branch 1]") else "_" + base)
        ax.plot(x, y, "-", color=color, lw=lw, label=shown)
        n_lines += 1
    ax.set_xlabel(axis_label(pd.x_label))
    ax.set_ylabel(axis_label(pd.y_label))
    ax.set_title(pd.title, fontsize=10)
    ax.set_xlim(*pd.x_range)
    ax.set_ylim(*pd.y_range)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=0)
    ax.legend(fontsize=7, loc="best", framealpha=0.85)


def plot_figure_bytes(pd: PlotData, fmt: str, width_px: int = 800, height_px: int = 560) -> bytes:
    """One plot as a PNG or SVG file."""
    for i in range(len(pd.ys)):
        _series_points(pd, i)
    check_finite(f"plot {pd.title!r} x", pd.x)
    fig = new_figure(width_px, height_px)
    ax = fig.add_subplot(1, 1, 1)
    draw_plot(ax, pd)
    fig.tight_layout()
    return figure_bytes(fig, fmt)


# ---------------------------------------------------------------------------- data (headless)
def steady_plot_data(
    scn: Scenario, result: Any, grid: tuple[int, int] = PLOT_GRID, notes: list[str] | None = None
) -> dict[str, PlotData]:
    """The explorer's steady plots of ``scn`` at the operating point of ``result`` (keys as in
    the explorer: friction_circle, lateral_Fy, lateral_Mz, gough, longitudinal_Fx, and spin_Fy,
    spin_Mz when spin is active or the tyre is thin). A family whose sweep leaves the valid
    range of the scenario (e.g. a spin sweep of the exact theory beyond ϕγ = 1/b) is left out,
    with the reason appended to ``notes``."""
    n_xi, n_eta = scn.solve.grid
    pscn = scn.with_solve(grid=[min(n_xi, grid[0]), min(n_eta, grid[1])])
    s = scn.slip
    vals = dict(s.values)
    pdef = "theoretical" if s.definition == "theoretical" else "geometrical"
    if pdef == "theoretical":
        lon, lat = s.sigma_x, s.sigma_y
    else:
        lon = vals.get("kappa_x", 0.0)
        lat = vals.get("alpha_deg", math.degrees(vals.get("alpha", math.atan(vals.get("kappa_y", 0.0)))))
    Fx, Fy, Mz = float(result.Fx), float(result.Fy), float(result.Mz)
    lats = (lat, *reference_values(lat, (0.05, 0.1, 0.2) if pdef == "theoretical" else (3.0, 6.0, 12.0)))
    lons = (lon, *reference_values(lon, (0.0, 0.1, 0.2)))
    out: dict[str, PlotData] = {}

    def family(keys: str, build: Any) -> None:
        try:
            build()
        except ValueError as exc:
            if notes is not None:
                notes.append(f"plots {keys}: left out ({' '.join(str(exc).split())})")

    def fc() -> None:
        fam = sweeps.friction_circle(pscn, lateral=lats, definition=pdef, n=PLOT_N)
        out["friction_circle"] = make_plot_data(fam, marker=(Fx, Fy))

    def lateral() -> None:
        fy, mz, gough = sweeps.lateral_curves(pscn, longitudinal=lons, definition=pdef, n=LATERAL_N)
        every = len(lons) * LATERAL_N + 2  # keep every sampled point (and the marker)
        out["lateral_Fy"] = make_plot_data(fy, marker=(lat, Fy), max_points=every)
        out["lateral_Mz"] = make_plot_data(mz, marker=(lat, Mz), max_points=every)
        out["gough"] = make_plot_data(gough, marker=(Fy, Mz), max_points=every)

    def longitudinal() -> None:
        fx = sweeps.longitudinal_curves(pscn, lateral=lats[:3], definition=pdef, n=PLOT_N)
        out["longitudinal_Fx"] = make_plot_data(fx, marker=(lon, Fx))

    def spin() -> None:
        sfy, smz = sweeps.spin_curves(pscn, n=2 * PLOT_N + 1)
        key_val = vals.get("phi_psi", s.phi) if s.definition == "geometrical" else s.phi
        out["spin_Fy"] = make_plot_data(sfy, marker=(key_val, Fy))
        out["spin_Mz"] = make_plot_data(smz, marker=(key_val, Mz))

    family("friction_circle", fc)
    family("lateral_Fy, lateral_Mz, gough", lateral)
    family("longitudinal_Fx", longitudinal)
    if abs(s.phi) > 0.0 or scn.tyre.thin:
        family("spin_Fy, spin_Mz", spin)
    return out


def transient_plot_data(run: Any, s_bar: float) -> dict[str, PlotData]:
    """Fx, Fy and Mz against s̄ = s/2a for every model of ``run``, the cursor at ``s_bar`` on
    the first model (keys "transient_Fx", "transient_Fy", "transient_Mz")."""
    a2 = 2.0 * run.scenario.tyre.a
    x = np.asarray(run.s, dtype=float) / a2
    out = {}
    for k, unit in (("Fx", "N"), ("Fy", "N"), ("Mz", "N·m")):
        curves = tuple(Curve("s_bar", k, x, np.asarray(v[k], dtype=float), {}) for v in run.models.values())
        fam = CurveFamily(f"transient_{k}", f"{k} ({unit}) against s̄ = s/2a", "", curves)
        first = next(iter(run.models.values()))
        pd = make_plot_data(fam, marker=(s_bar, float(np.interp(s_bar, x, first[k]))))
        out[f"transient_{k}"] = relabel_transient(pd, list(run.models))
    return out


def relabel_transient(pd: PlotData, models: list[str]) -> PlotData:
    """Name the series of a transient plot after their models, the axis s̄ = s/2a (-)."""
    labels = list(pd.labels)
    for i, m in enumerate(models):
        if i < len(labels) and i != pd.marker_series_index:
            labels[i] = MODEL_LABELS.get(m, m)
    if pd.marker_series_index is not None:
        labels[pd.marker_series_index] = "current s̄"
    return replace(pd, labels=tuple(labels), x_label="s̄ = s/2a (-)")
