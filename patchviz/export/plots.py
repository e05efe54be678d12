"""Publication plots with matplotlib (Agg) from the explorer's plot data, and that plot data
for a scenario without a browser.

:func:`draw_plot` draws one :class:`~patchviz.viz.plots.PlotData` (the data behind a uPlot of
the explorer) on a matplotlib Axes: every series with its colour and label, the operating point
as a marker, axis labels with units in the book's notation (σx, σy, ϕ, Fx [N], Mz [N m]) and a
legend. Which plots a state has, and their data, come from the view plan
(:mod:`patchviz.viz.viewplan`), the same as the explorer's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..viz.plots import PlotData
from .common import axis_label, check_finite, figure_bytes, new_figure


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
        dashed = i < len(pd.styles) and pd.styles[i] == "dashed"  # e.g. the book's tyre beside a law
        ax.plot(x, y, "--" if dashed else "-", color=color, lw=lw, label=shown)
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
