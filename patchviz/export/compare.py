"""``patchviz compare``: a real tyre's data beside a scenario's brush tyre, as files.

:func:`compare_files` draws every plot of :func:`patchviz.tyres.overlay.overlay` with
matplotlib (Agg) — the brush curve as a line, the Magic Formula's as a dashed line, the
measurements as points, a legend — as PNG and SVG, and writes the residual table as
``residuals.csv`` and ``residuals.md`` (RMS and max in N or N·m and in % of the peak). Nothing
is written by this module: it returns the files as bytes; the caller writes them.
"""

from __future__ import annotations

import io
from typing import Any

from ..scenario import Scenario
from ..tyres.overlay import Overlay, OverlayPlot, overlay
from ..tyres.sources import TyreData
from .common import Progress, axis_label, check_finite, figure_bytes, new_figure, no_progress

SIZE = (900, 600)
FORMATS = ("png", "svg")
_STYLE = {
    "line": dict(ls="-", lw=2.0),
    "dashed": dict(ls="--", lw=1.8),
    "points": dict(ls="none", marker="o", ms=4),
}


def draw_overlay_plot(ax: Any, plot: OverlayPlot) -> None:
    """Draw one overlay plot on a matplotlib Axes."""
    for s in plot.series:
        x = check_finite(f"{plot.name}: {s.label}", s.x)
        y = check_finite(f"{plot.name}: {s.label}", s.y)
        ax.plot(x, y, label=s.label, color=f"C{s.group % 10}", **_STYLE.get(s.kind, _STYLE["line"]))
    ax.set_xlabel(axis_label(plot.x_label))
    ax.set_ylabel(axis_label(plot.y_label))
    ax.set_title(plot.title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.axvline(0.0, color="0.6", lw=0.6)
    ax.legend(fontsize=8, loc="best")


def residual_table_csv(ov: Overlay) -> str:
    buf = io.StringIO()
    buf.write("channel, unit, rms, max, rms [% of peak], max [% of peak], n_points\n")
    for c, unit, rms, mx, rp, mp, n in ov.residual_rows():
        buf.write(f"{c}, {unit}, {rms:.6g}, {mx:.6g}, {rp:.4g}, {mp:.4g}, {n}\n")
    return buf.getvalue()


def residual_table_md(ov: Overlay, scenario: Scenario) -> str:
    lines = [
        f"# {scenario.title} against {ov.source}",
        "",
        f"Brush tyre at the loads of the data (overlay plots at Fz = {ov.Fz:g} N).",
        "",
        "| channel | RMS | max | RMS (% of peak) | max (% of peak) | points |",
        "|---|---|---|---|---|---|",
    ]
    for c, unit, rms, mx, rp, mp, n in ov.residual_rows():
        lines.append(f"| {c} | {rms:.4g} {unit} | {mx:.4g} {unit} | {rp:.2f} | {mp:.2f} | {n} |")
    return "\n".join(lines) + "\n"


def compare_files(
    scenario: Scenario,
    data: TyreData,
    Fz: float | None = None,
    formats: tuple[str, ...] = FORMATS,
    progress: Progress = no_progress,
) -> dict[str, bytes]:
    """The files of ``patchviz compare``: ``<plot>.png`` / ``.svg`` per overlay plot,
    ``residuals.csv`` and ``residuals.md``, by name."""
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ValueError(f"formats: {bad[0]!r} is not valid; valid values: {', '.join(FORMATS)}")
    ov = overlay(scenario, data, Fz)
    files: dict[str, bytes] = {}
    for i, plot in enumerate(ov.plots):
        fig = new_figure(*SIZE)
        ax = fig.add_subplot(1, 1, 1)
        draw_overlay_plot(ax, plot)
        fig.tight_layout()
        for fmt in formats:
            files[f"{plot.name}.{fmt}"] = figure_bytes(fig, fmt)
        progress((i + 1) / (len(ov.plots) + 1), f"plot {plot.name}")
    files["residuals.csv"] = residual_table_csv(ov).encode("utf-8")
    files["residuals.md"] = residual_table_md(ov, scenario).encode("utf-8")
    progress(1.0, "done")
    return files
