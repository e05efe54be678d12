"""Plot data for uPlot's "aligned" mode, built from :class:`patchviz.sweeps.CurveFamily` (no viser).

uPlot in aligned mode draws every series over ONE shared, ascending x array. :func:`make_plot_data`
builds the union of the curves' x values, interpolates each curve onto it (NaN outside the
curve's own x-range, so there are no interior gaps) and appends a series for the operating-point
marker; :func:`uplot_kwargs` turns that into the keyword arguments of viser's ``add_uplot`` as
plain dicts, lists and tuples.

Curves that are not single-valued in x. A curve is first cleaned (non-finite points dropped,
consecutive points with the same x — within 1e-9 of the family's x-span — merged when their y
agree within 1e-9 of the y-span). If its x then runs monotonically (either direction) it is one
series, sorted ascending. Otherwise the given order is taken as the path order (every
:mod:`patchviz.sweeps` curve is ordered by its swept slip) and the curve is split at every
reversal of the x direction (and at every vertical jump, equal x with different y) into
monotone branches, e.g. a friction-circle curve that folds back; each branch becomes its own
series, with the curve's colour and the label "<label> [branch k]". Consecutive branches share
their turning point, so the drawn polyline is the original one. (Unordered samples of a
function are therefore not re-sorted but split; pass curves in parameter order.)

Overlays. :func:`make_overlay_plot_data` draws two families on the same axes, e.g. the exact
theory (Ch. 5, solid) against the classic one (dashed, same colour per curve), as in the book's
Figs. 5.3 and 5.4; the series labels end in " (exact)" / " (classic)".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..sweeps import Curve, CurveFamily
from . import colors

PAD_FRACTION = 0.05
# the legend of a live plot: the series and their swatches, no values under the cursor (a
# legend of "--" per series says nothing)
LEGEND = {"show": True, "live": False}
# padding of a live plot around its axes, px (top, right, bottom, left). uPlot centres each y
# tick label on its tick; with viser's default top padding of 0 a tick at the top of the range
# has the upper half of its label cut off under the title. 12 px is more than half a label
# (12 px text at 1 rem, about 14 px in presenter mode); the right 24 px keep the last x label.
PLOT_PADDING = (12, 24, 0, 0)


@dataclass(frozen=True)
class PlotData:
    """Aligned plot data: ``x`` (float64, ascending, unique) shared by every series in ``ys``.

    labels and colors ("#rrggbb") are parallel to ``ys``; the marker series, if any, is the last
    one (index ``marker_series_index``, else None) and is NaN except at the marker's x. x_label
    and y_label carry the units; x_range, y_range are finite (lo, hi) with ~5 % padding.
    """

    x: np.ndarray
    ys: tuple[np.ndarray, ...]
    labels: tuple[str, ...]
    colors: tuple[str, ...]
    x_label: str
    y_label: str
    title: str
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    marker_series_index: int | None = None
    styles: tuple[str, ...] = ()  # per series in ys: "solid" (default when empty) or "dashed"


def _branches(x: np.ndarray, y: np.ndarray, xtol: float, ytol: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split one curve into branches that are strictly monotone in x (returned ascending)."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size == 0:
        return []
    if x.size > 1:  # the common case, at array speed: strictly monotone steps of more than xtol
        dx = np.diff(x)
        if bool(np.all(np.abs(dx) > xtol)):
            if bool(np.all(dx > 0)):
                return [(x, y)]
            if bool(np.all(dx < 0)):
                return [(x[::-1].copy(), y[::-1].copy())]
    # merge consecutive duplicates of x (keep the first) when y agrees; else break there
    pieces: list[list[int]] = [[0]]
    for i in range(1, x.size):
        last = pieces[-1][-1]
        if abs(x[i] - x[last]) <= xtol:
            if abs(y[i] - y[last]) <= ytol:
                continue
            pieces.append([i])  # vertical jump: new branch starting at this point
            continue
        cur = pieces[-1]
        if len(cur) >= 2:
            d_prev = x[cur[-1]] - x[cur[-2]]
            d_new = x[i] - x[cur[-1]]
            if d_prev * d_new < 0:  # reversal: the turning point starts the next branch too
                pieces.append([cur[-1], i])
                continue
        cur.append(i)
    out = []
    for idx in pieces:
        bx, by = x[idx], y[idx]
        order = np.argsort(bx, kind="stable")
        out.append((bx[order], by[order]))
    return out


def _thin(union: np.ndarray, must: np.ndarray, max_points: int) -> np.ndarray:
    """Keep ``must`` (a subset of ``union``) and fill up to ``max_points`` evenly from the rest."""
    if union.size <= max_points:
        return union
    keep = np.isin(union, must)
    budget = max_points - int(keep.sum())
    if budget > 0:
        rest = np.nonzero(~keep)[0]
        pick = rest[np.unique(np.round(np.linspace(0, rest.size - 1, budget)).astype(int))]
        keep[pick] = True
    return union[keep]


def _padded_range(vals: np.ndarray) -> tuple[float, float]:
    v = vals[np.isfinite(vals)]
    if v.size == 0:
        return (-1.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo
    pad = PAD_FRACTION * span if span > 0 else max(PAD_FRACTION * abs(lo), 1.0)
    return (lo - pad, hi + pad)


def make_plot_data(
    family: CurveFamily, marker: tuple[float, float] | None = None, max_points: int = 800
) -> PlotData:
    """Aligned plot data of ``family`` with an optional operating-point ``marker`` (x, y).

    The shared x is the sorted, deduplicated union of all curves' x values, thinned to
    ``max_points`` when longer (every branch's end points and the marker's x are always kept,
    even beyond ``max_points``). Each branch is interpolated linearly onto it (exactly its own
    values at its own x) and is NaN outside its own x-range. Units are those of the curves'
    labels (SI: N, N·m, 1/m; slips dimensionless, angles in deg).
    """
    curves = tuple(family.curves)
    if not curves:
        raise ValueError(f"family {family.name!r} has no curves")
    cols = [colors.PLOT_COLORS[k % len(colors.PLOT_COLORS)] for k in range(len(curves))]
    labels = [c.label or (c.y_label if len(curves) == 1 else f"curve {k + 1}") for k, c in enumerate(curves)]
    return with_marker(_aligned(family, curves, labels, cols, ["solid"] * len(curves), max_points), marker)


def plot_base(family: CurveFamily, max_points: int = 800) -> PlotData:
    """:func:`make_plot_data` without the marker (to be cached and given one by
    :func:`with_marker`)."""
    return make_plot_data(family, None, max_points)


def overlay_base(
    primary: CurveFamily,
    secondary: CurveFamily,
    max_points: int = 800,
    tags: tuple[str, str] = ("exact", "classic"),
) -> PlotData:
    """:func:`make_overlay_plot_data` without the marker."""
    return make_overlay_plot_data(primary, secondary, None, max_points, tags)


def make_overlay_plot_data(
    primary: CurveFamily,
    secondary: CurveFamily,
    marker: tuple[float, float] | None = None,
    max_points: int = 800,
    tags: tuple[str, str] = ("exact", "classic"),
) -> PlotData:
    """Aligned plot data of two families on the same axes: ``primary`` solid, ``secondary``
    dashed, curve k of both in the same colour, labels "<curve label> (<tag>)". The primary's
    curves come first (the first series is the primary's first curve), the marker last; title
    and axis labels are the primary's. E.g. the exact against the classic theory (Figs. 5.3, 5.4).
    """
    pc, sc = tuple(primary.curves), tuple(secondary.curves)
    if not pc or not sc:
        raise ValueError(f"families {primary.name!r}, {secondary.name!r}: both need curves")
    curves = pc + sc
    cols = [colors.PLOT_COLORS[k % len(colors.PLOT_COLORS)] for k in range(len(pc))]
    cols += [colors.lighter(colors.PLOT_COLORS[k % len(colors.PLOT_COLORS)]) for k in range(len(sc))]
    labels = [f"{c.label or c.y_label} ({tags[0]})" for c in pc]
    labels += [f"{c.label or c.y_label} ({tags[1]})" for c in sc]
    styles = ["solid"] * len(pc) + ["dashed"] * len(sc)
    return with_marker(_aligned(primary, curves, labels, cols, styles, max_points), marker)


def _aligned(
    family: CurveFamily,
    curves: tuple,
    curve_labels: Sequence[str],
    curve_colors: Sequence[str],
    curve_styles: Sequence[str],
    max_points: int,
) -> PlotData:
    """The aligned data of the curves, without an operating point (the costly part: the
    branches, the union grid and the interpolation; :func:`with_marker` adds the point)."""
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or max_points < 2:
        raise ValueError(f"max_points = {max_points!r} is out of range; valid range: integer >= 2")
    xs = [np.asarray(c.x, dtype=float).ravel() for c in curves]
    ys = [np.asarray(c.y, dtype=float).ravel() for c in curves]
    for c, x, y in zip(curves, xs, ys):
        if x.shape != y.shape:
            raise ValueError(f"curve {c.label!r}: x has {x.size} points, y {y.size}; valid: equal lengths")
    allx = np.concatenate([x[np.isfinite(x)] for x in xs]) if xs else np.zeros(0)
    ally = np.concatenate([y[np.isfinite(y)] for y in ys]) if ys else np.zeros(0)
    xspan = float(np.ptp(allx)) if allx.size else 0.0
    yspan = float(np.ptp(ally)) if ally.size else 0.0
    xtol = 1e-9 * xspan
    ytol = 1e-9 * yspan

    series: list[tuple[np.ndarray, np.ndarray]] = []
    labels: list[str] = []
    cols: list[str] = []
    styles: list[str] = []
    for base, col, style, x, y in zip(curve_labels, curve_colors, curve_styles, xs, ys):
        br = _branches(x, y, xtol, ytol)
        for j, b in enumerate(br):
            series.append(b)
            labels.append(base if len(br) == 1 else f"{base} [branch {j + 1}]")
            cols.append(col)
            styles.append(style)

    must = [b[0][[0, -1]] for b in series]
    must_arr = np.unique(np.concatenate(must)) if must else np.zeros(0)
    union = np.unique(np.concatenate([b[0] for b in series] + [must_arr])) if series else must_arr
    grid = _thin(union, must_arr, int(max_points))
    if grid.size == 0:
        raise ValueError(f"family {family.name!r} has no finite points")

    out_ys: list[np.ndarray] = []
    for bx, by in series:
        v = np.full(grid.shape, np.nan)
        inside = (grid >= bx[0]) & (grid <= bx[-1])
        v[inside] = np.interp(grid[inside], bx, by)
        out_ys.append(v)
    yall = np.concatenate(out_ys) if out_ys else np.zeros(0)
    return PlotData(
        x=grid.astype(np.float64),
        ys=tuple(y.astype(np.float64) for y in out_ys),
        labels=tuple(labels),
        colors=tuple(cols),
        x_label=curves[0].x_label,
        y_label=curves[0].y_label,
        title=f"{family.title} ({family.reference})" if family.reference else family.title,
        x_range=_padded_range(grid),
        y_range=_padded_range(yall),
        marker_series_index=None,
        styles=tuple(styles),
    )


def with_marker(base: PlotData, marker: tuple[float, float] | None) -> PlotData:
    """``base`` (without a marker) with the operating-point ``marker`` (x, y): its x joins the
    shared grid (every series takes its linear interpolant there, NaN outside its own range)
    and a marker series, NaN except at that x, is appended. Cheap: a plot whose curves did not
    change keeps its base and only moves the marker."""
    if marker is None:
        return base
    if base.marker_series_index is not None:
        raise ValueError("the plot data has a marker already; valid: data built without one")
    mx, my = (float(v) for v in marker)
    if not (math.isfinite(mx) and math.isfinite(my)):
        raise ValueError(f"marker = {marker!r} is not finite; valid: (x, y) finite reals")
    x = base.x
    i = int(np.searchsorted(x, mx))
    if i < x.size and x[i] == mx:
        grid, ys = x, list(base.ys)
    else:
        grid = _inserted(x, i, mx)
        ys = []
        for y in base.ys:
            if 0 < i < x.size and math.isfinite(y[i - 1]) and math.isfinite(y[i]):
                t = (mx - x[i - 1]) / (x[i] - x[i - 1])
                v = y[i - 1] + t * (y[i] - y[i - 1])
            else:
                v = np.nan
            ys.append(_inserted(y, i, v))
    m = np.full(grid.shape, np.nan)
    m[i] = my
    ys.append(m)
    lo, hi = base.y_range
    y_range = base.y_range if lo <= my <= hi else _padded_range(np.concatenate([*base.ys, m]))
    return PlotData(
        x=grid,
        ys=tuple(ys),
        labels=(*base.labels, "operating point"),
        colors=(*base.colors, colors.MARKER_HEX),
        x_label=base.x_label,
        y_label=base.y_label,
        title=base.title,
        x_range=_padded_range(grid),
        y_range=y_range,
        marker_series_index=len(ys) - 1,
        styles=(*base.styles, "solid"),
    )


def _inserted(a: np.ndarray, i: int, v: float) -> np.ndarray:
    """``np.insert(a, i, v)`` for a 1-D float array and 0 <= i <= a.size."""
    out = np.empty(a.size + 1, dtype=a.dtype)
    out[:i] = a[:i]
    out[i] = v
    out[i + 1 :] = a[i:]
    return out


def uplot_kwargs(pd: PlotData) -> dict:
    """Keyword arguments for viser's ``gui.add_uplot(**kw)``: data (tuple of float64 1-D
    arrays, x first), series, scales (explicit ranges: the data hold NaN), axes, title, legend,
    aspect, padding (:data:`PLOT_PADDING`). Plain Python containers only."""
    series: list[dict] = [{"label": pd.x_label}]
    for i, (lab, col) in enumerate(zip(pd.labels, pd.colors)):
        if i == pd.marker_series_index:
            series.append(
                {
                    "label": lab,
                    "stroke": col,
                    "width": 0,
                    "points": {"show": True, "size": 9, "fill": col, "stroke": col},
                }
            )
        elif i < len(pd.styles) and pd.styles[i] == "dashed":
            series.append({"label": lab, "stroke": col, "width": 1.5, "dash": [6, 4]})
        elif i < len(pd.styles) and pd.styles[i] == "points":
            series.append(
                {
                    "label": lab,
                    "stroke": col,
                    "width": 0,
                    "points": {"show": True, "size": 5, "fill": col, "stroke": col},
                }
            )
        else:
            series.append({"label": lab, "stroke": col, "width": 2})
    return {
        "data": (np.asarray(pd.x, dtype=np.float64),) + tuple(np.asarray(y, dtype=np.float64) for y in pd.ys),
        "series": series,
        "scales": {
            "x": {"time": False, "auto": False, "range": [float(pd.x_range[0]), float(pd.x_range[1])]},
            "y": {"auto": False, "range": [float(pd.y_range[0]), float(pd.y_range[1])]},
        },
        "axes": [{"label": pd.x_label}, {"label": pd.y_label}],
        "title": pd.title,
        "legend": dict(LEGEND),
        "aspect": 1.3,
        "padding": list(PLOT_PADDING),
    }


# labels of the transient models (Ch. 4, Ch. 6), shared by the explorer and the exports
MODEL_LABELS = {
    "full_contact_patch": "nonlinear full contact patch (Ch. 4)",
    "scp_full": "single contact point, full-nonlinear (6.6)",
    "scp_semi": "single contact point, semi-nonlinear (6.11)",
    "scp_linear": "single contact point, linear (6.14)",
    "two_regime": "two-regime model (6.28)",
}


def overlay_plot_data(op: Any) -> PlotData:
    """Aligned plot data of one overlay plot of a real tyre (:class:`patchviz.tyres.overlay.
    OverlayPlot`): the brush curve solid, the Magic Formula dashed, measured points as points
    (sorted by x; one colour per group). No operating-point marker."""

    if not op.series:
        raise ValueError(f"overlay plot {op.name!r} has no series")
    curves, labels, cols, styles = [], [], [], []
    for s in op.series:
        x, y = np.asarray(s.x, dtype=float), np.asarray(s.y, dtype=float)
        if s.kind == "points":
            order = np.argsort(x, kind="stable")
            x, y = x[order], y[order]
        curves.append(Curve(op.x_label, op.y_label, x, y, {}))
        labels.append(s.label)
        cols.append(colors.PLOT_COLORS[int(s.group) % len(colors.PLOT_COLORS)])
        styles.append({"line": "solid", "dashed": "dashed", "points": "points"}.get(s.kind, "solid"))
    fam = CurveFamily(op.name, op.title, "", tuple(curves))
    pd = _aligned(fam, tuple(curves), labels, cols, styles, 4000)
    return replace(pd, x_label=op.x_label, y_label=op.y_label, title=op.title)


def reference_values(current: float, refs: tuple[float, ...], n: int = 3) -> tuple[float, ...]:
    """Reference values for the extra plot curves: ``refs`` without the current value, and one
    more value so that the count stays ``n`` (a fixed count keeps the plot series stable)."""
    out = [r for r in refs if abs(r - current) > 1e-9 * max(1.0, abs(r))][:n]
    extra = max(refs) * 1.5
    while len(out) < n:
        out.append(extra)
        extra *= 1.5
    return tuple(out)
