"""One export: the state of a scenario (or of an explorer tab) written as files, and as one zip.

:class:`ExportState` holds what is exported: the scenario of the current state (with its
[transient] section in the transient mode), the display options, the operating point (for a
transient: the full contact patch at s̄), the plot data and the transient run.
:func:`headless_state` builds it from a scenario file without a browser; the explorer's export
panel builds it from a tab's state. :func:`export_files` turns it into named files:

=====================  =========================================================================
item                   files
=====================  =========================================================================
``view_png``           ``view.png``: the 3-D view (the browser's render, or mplot3d headless)
``plots_png``/``_svg`` ``plots/<plot>.png`` / ``.svg``: every plot, drawn with matplotlib
``glb``                ``scene.glb``: surfaces, edges and bristles with their colours
``csv``                ``data/fields.csv``, ``data/plots/<plot>.csv``, ``data/transient.csv``
``scenario_toml``      ``scenario.toml``: loads back to exactly the exported state
``scenario_json``      ``scenario.json``: the same as JSON
``result_json``        ``result.json``: the numbers of ``patchviz solve --json``
``html``               ``playback.html`` (transient) or ``scene.html``: offline page (viser)
``gif`` / ``mp4``      ``playback.gif`` / ``playback.mp4`` of a transient (MP4 needs ffmpeg)
=====================  =========================================================================

plus ``manifest.json`` (title, reference, files, anything skipped and why).
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from .. import __version__, api
from ..scenario import Scenario, dumps_scenario, load_scenario
from ..summary import summary, transient_summary
from ..viz.plots import PlotData
from ..viz.scene import (
    DisplayOptions,
    SceneData,
    build_patch_scene,
    build_static_scene,
    scene_to_trimesh,
)
from ..viz.viewplan import EXPORT, SweepCache, plan_view, plot_data
from . import playback
from .common import Progress, no_progress
from .plots import plot_figure_bytes
from .tables import fields_csv, plot_csv, transient_csv
from .view3d import check_scene, default_camera, merge_scenes, render_scene_png

ITEMS = (
    "view_png", "plots_png", "plots_svg", "glb", "csv", "scenario_toml", "scenario_json", "result_json",
    "html", "gif", "mp4",
)  # fmt: skip
FORMATS: dict[str, tuple[str, ...]] = {
    "png": ("view_png", "plots_png"),
    "svg": ("plots_svg",),
    "glb": ("glb",),
    "csv": ("csv",),
    "json": ("scenario_json", "result_json"),
    "toml": ("scenario_toml",),
    "html": ("html",),
    "gif": ("gif",),
    "mp4": ("mp4",),
}
DEFAULT_FORMATS = ("png", "svg", "glb", "csv", "json", "toml", "html")
MIN_SIZE, MAX_SIZE = 64, 4096


@dataclass
class ExportState:
    """What one export writes (see the module docstring)."""

    scenario: Scenario
    display: DisplayOptions
    result: Any
    plots: dict[str, PlotData]
    run: Any = None
    s_bar: float | None = None
    camera: Any = None
    notes: list[str] = field(default_factory=list)

    @property
    def transient(self) -> bool:
        return self.run is not None


def items_for_formats(formats: Iterable[str]) -> tuple[str, ...]:
    """The items of ``--formats`` names (ValueError naming an unknown one)."""
    out: list[str] = []
    for f in formats:
        f = f.strip().lower()
        if not f:
            continue
        if f not in FORMATS:
            raise ValueError(f"format {f!r} is not known; valid formats: {', '.join(FORMATS)}")
        out += [i for i in FORMATS[f] if i not in out]
    if not out:
        raise ValueError(f"no format given; valid formats: {', '.join(FORMATS)}")
    return tuple(out)


def check_size(width: Any, height: Any) -> tuple[int, int]:
    w, h = int(width), int(height)
    if not (MIN_SIZE <= w <= MAX_SIZE and MIN_SIZE <= h <= MAX_SIZE):
        raise ValueError(f"image size {w} x {h} is out of range; valid range: {MIN_SIZE}-{MAX_SIZE} pixels")
    return w, h


def export_state(
    scn: Scenario,
    display: DisplayOptions,
    camera: Any = None,
    run: Any = None,
    s_bar: float | None = None,
) -> ExportState:
    """The export state of one state of the explorer (or of a scenario file): its solution and
    exactly the plots the explorer shows for it (:func:`~patchviz.viz.viewplan.plan_view`,
    :data:`~patchviz.viz.viewplan.EXPORT` quality: the explorer's plots, finer sampled). A
    scenario with a [transient] section is a transient: ``run`` (computed when not given), the
    full contact patch at ``s_bar`` (default: the end of the run), the curves against s̄ and the
    steady plots of its slips."""
    notes: list[str] = []
    camera = camera if camera is not None else default_camera(scn.tyre.a)
    if scn.transient is None:
        result = api.solve(scn)
        plots = plot_data(plan_view(scn, result), EXPORT, SweepCache(), notes)
        return ExportState(scn, display, result, plots, camera=camera, notes=notes)
    run = run if run is not None else api.solve_transient(scn)
    top = scn.transient.distance / (2.0 * scn.tyre.a)
    sb = top if s_bar is None else min(max(float(s_bar), 0.0), top)
    steady_scn = scn.replace(transient=None)
    steady = api.solve(steady_scn)
    if run.full is not None:
        result = run.snapshot(sb * 2.0 * scn.tyre.a)
    else:
        result = steady
        notes.append("the run has no full contact patch model: the 3-D view is the steady state")
    plan = plan_view(steady_scn, steady, run=run, s_bar=sb, time_axis=display.time_axis)
    plots = plot_data(plan, EXPORT, SweepCache(), notes)
    return ExportState(scn, display, result, plots, run, sb, camera, notes)


def headless_state(
    scenario: Scenario | str, display: DisplayOptions | None = None, s_bar: float | None = None
) -> ExportState:
    """The export state of a scenario without a browser (:func:`export_state` with the
    default display options and camera)."""
    return export_state(load_scenario(scenario), display or DisplayOptions(), s_bar=s_bar)


def scenes(state: ExportState) -> tuple[SceneData, SceneData]:
    """(static road scene, patch scene) of the state, from the live scene builders."""
    return build_static_scene(state.result.params, state.display), build_patch_scene(
        state.result, state.display, scenario=state.scenario
    )


def scene_glb(scene: SceneData) -> bytes:
    """``scene`` as a binary glTF (via :func:`~patchviz.viz.scene.scene_to_trimesh`)."""
    check_scene(scene)
    return scene_to_trimesh(scene).export(file_type="glb")


def result_summary(state: ExportState) -> dict[str, Any]:
    d = summary(state.scenario, state.result)
    if state.run is None:
        return d
    return {"transient": transient_summary(state.scenario, state.run), "state_at_s_bar": d,
            "s_bar": state.s_bar}  # fmt: skip


def export_files(
    state: ExportState,
    items: Iterable[str],
    *,
    view_png: bytes | None = None,
    size: tuple[int, int] = (1280, 800),
    progress: Progress = no_progress,
) -> dict[str, bytes]:
    """The files of ``items`` (see the module docstring) as {zip path: bytes}. ``view_png`` is
    the browser's render of the 3-D view; without it the view is drawn with mplot3d. Items that
    do not apply (a GIF of a steady state, MP4 without ffmpeg) are skipped and named in
    ``manifest.json``. Raises ValueError naming the item when a value is not finite."""
    items = tuple(items)
    bad = [i for i in items if i not in ITEMS]
    if bad:
        raise ValueError(f"export item {bad[0]!r} is not known; valid items: {', '.join(ITEMS)}")
    w, h = check_size(*size)
    scn = state.scenario
    static, patch = scenes(state)
    scene = merge_scenes(static, patch)
    check_scene(scene)
    title = scn.title + (f" ({scn.meta['reference']})" if scn.meta.get("reference") else "")
    files: dict[str, bytes] = {}
    notes = list(state.notes)
    steps = [i for i in ITEMS if i in items]
    n = max(len(steps), 1)

    def sub(k: int) -> Progress:
        return lambda f, msg: progress((k + min(max(f, 0.0), 1.0)) / n, msg)

    for k, item in enumerate(steps):
        progress(k / n, f"exporting {item.replace('_', ' ')}")
        if item == "view_png":
            if view_png is not None:
                files["view.png"] = view_png
            else:
                files["view.png"] = render_scene_png(scene, w, h, state.camera, title)
        elif item in ("plots_png", "plots_svg"):
            fmt = item[-3:]
            for key, pd in state.plots.items():
                files[f"plots/{key}.{fmt}"] = plot_figure_bytes(pd, fmt)
        elif item == "glb":
            files["scene.glb"] = scene_glb(scene)
        elif item == "csv":
            files["data/fields.csv"] = fields_csv(state.result).encode("utf-8")
            for key, pd in state.plots.items():
                files[f"data/plots/{key}.csv"] = plot_csv(pd).encode("utf-8")
            if state.run is not None:
                files["data/transient.csv"] = transient_csv(state.run).encode("utf-8")
        elif item == "scenario_toml":
            files["scenario.toml"] = dumps_scenario(scn, "toml").encode("utf-8")
        elif item == "scenario_json":
            files["scenario.json"] = dumps_scenario(scn, "json").encode("utf-8")
        elif item == "result_json":
            files["result.json"] = (
                json.dumps(result_summary(state), indent=2, allow_nan=False) + "\n"
            ).encode()
        elif item == "html":
            if state.run is not None and state.run.full is not None:
                rep = sub(k)
                fr = playback.frames(state.run, state.display, progress=lambda f, m, rep=rep: rep(0.3 * f, m))
                html = playback.scene_html(
                    static,
                    [sc for _, _, sc in fr],
                    state.camera,
                    progress=lambda f, m, rep=rep: rep(0.3 + 0.7 * f, m),
                )
                files["playback.html"] = html.encode("utf-8")
            else:
                files["scene.html"] = playback.scene_html(static, [patch], state.camera).encode("utf-8")
        elif item in ("gif", "mp4"):
            if state.run is None or state.run.full is None:
                notes.append(
                    f"{item}: skipped, only a transient with the full contact patch model plays back"
                )
                continue
            if item == "mp4" and not playback.ffmpeg_available():
                notes.append("mp4: skipped, ffmpeg is not installed")
                continue
            fr = playback.frames(state.run, state.display, max_frames=40)
            files[f"playback.{item}"] = playback.animation_bytes(
                static, fr, item, min(w, 960), min(h, 720), state.camera, scn.title, progress=sub(k)
            )
    manifest = {
        "patchviz": __version__,
        "title": scn.title,
        "reference": scn.meta.get("reference", ""),
        "transient": state.run is not None,
        "s_bar": state.s_bar,
        "units": "SI: m, N, N m, Pa; slips dimensionless, spin 1/m",
        "files": sorted(files),
        "skipped": notes,
    }
    files["manifest.json"] = (json.dumps(manifest, indent=2, ensure_ascii=False) + "\n").encode("utf-8")
    progress(1.0, "done")
    return files


def zip_bytes(files: dict[str, bytes]) -> bytes:
    """The files as one zip (deflated)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(files):
            z.writestr(name, files[name])
    return buf.getvalue()
