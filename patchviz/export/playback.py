"""Playback of a transient run: frames built with the live scene builders, recorded into a
self-contained offline HTML page by viser's scene serializer, or drawn into a GIF (matplotlib's
PillowWriter) or an MP4 (only when ffmpeg is installed).

The recorder is a throwaway ``viser.ViserServer(port=0)`` on 127.0.0.1: the scene serializer
records only ``server.scene``, so each frame's nodes are written there (static road nodes once,
the patch nodes per frame, a sleep between frames) and :meth:`as_html` gives the page with a
play/pause/scrub bar. A steady scenario gives a one-frame page of the same scene. Every frame
of a run carries its caption (:func:`frame_caption`: s, s̄ = s/2a and t = s/Vr), a label in the
HTML page's scene and the title of a GIF or MP4 frame.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..core.result import SteadyResult
from ..viz.scene import (
    DisplayOptions,
    LabelItem,
    SceneData,
    book_to_scene,
    build_patch_scene,
    build_static_scene,
)
from ..viz.viewplan import make_time_axis
from .common import Progress, check_finite, new_figure, no_progress
from .scene_writer import SceneWriter
from .view3d import check_scene, draw_scene

MAX_FRAMES = 60
FRAME_DT = 0.1  # s of playback per frame
PLAYBACK_COLOUR_BANDS = 48  # one-colour meshes of a frame's stress surface at most


def frame_distances(run: Any, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Stored distances (m) of the frames: at most ``max_frames``, evenly picked, first and last kept."""
    ss = np.asarray(run.full.stored_s, dtype=float)
    if ss.size <= max_frames:
        return ss
    idx = np.unique(np.round(np.linspace(0, ss.size - 1, max_frames)).astype(int))
    return ss[idx]


def frame_caption(run: Any, s: float) -> str:
    """The caption of the frame at distance ``s`` (m): s, s̄ = s/2a and the time t = s/Vr at the
    run's rolling speed (slip.Vr, or the default of :attr:`~patchviz.scenario.SlipSpec.rolling_speed`)."""
    t = make_time_axis(run.scenario, "t")
    s_bar = float(s) / t.a2
    time = f"t = s/Vr = {t.of_s(s):.4g} {t.unit} (Vr = {t.Vr:g} m/s)"
    return f"s = {float(s):.4f} m · s̄ = s/2a = {s_bar:.3f} · {time}"


def _with_caption(scene: SceneData, text: str, a: float, b: float) -> SceneData:
    """``scene`` with the caption label beside the patch (left of it, above the road)."""
    pos = book_to_scene(0.0, -(b + 0.8 * a), -0.3 * a)
    return dataclasses.replace(scene, labels={**scene.labels, "/patch/labels/caption": LabelItem(text, pos)})


def frames(
    run: Any, display: DisplayOptions, max_frames: int = MAX_FRAMES, progress: Progress = no_progress
) -> list[tuple[float, SteadyResult, SceneData]]:
    """(s, result, patch scene) per frame, the scenes built by :func:`build_patch_scene`, each
    with its caption (:func:`frame_caption`) as a label."""
    out = []
    dist = frame_distances(run, max_frames)
    # one magnification and height for the whole run, so the frames are comparable
    snaps = [run.snapshot(s) for s in dist]
    umax = max(float(np.max(np.hypot(r.fields.ux, r.fields.uy))) for r in snaps)
    opts = display
    if display.bristle_magnification is None and umax > 0.0:
        from ..viz.scene import BRISTLE_TARGET_FRAC

        opts = _replace(display, bristle_magnification=BRISTLE_TARGET_FRAC * run.scenario.tyre.a / umax)
    p = run.scenario.tyre
    for k, (s, r) in enumerate(zip(dist, snaps)):
        scene = build_patch_scene(r, opts, scenario=run.scenario)
        out.append((float(s), r, _with_caption(scene, frame_caption(run, float(s)), p.a, p.b)))
        progress((k + 1) / len(dist), f"frame {k + 1}/{len(dist)}")
    return out


def _replace(opts: DisplayOptions, **kw: Any) -> DisplayOptions:
    from dataclasses import replace

    return replace(opts, **kw)


# ---------------------------------------------------------------------------- HTML (viser)
@contextlib.contextmanager
def recorder():  # noqa: ANN201 - a context manager
    """A throwaway viser server on a free local port (its start-up banner suppressed)."""
    import viser

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, label="patchviz export", verbose=False)
    try:
        server.scene.set_up_direction("+z")
        yield server
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def scene_html(
    static: SceneData,
    patch_frames: list[SceneData],
    camera: Any = None,
    dt: float = FRAME_DT,
    progress: Progress = no_progress,
) -> str:
    """A self-contained HTML page of the static scene and the patch frames (one frame: a still
    scene; several: playback with a scrub bar), serialized by viser."""
    if not patch_frames:
        raise ValueError("export of the HTML page: no frames")
    check_scene(static)
    for sc in patch_frames:
        check_scene(sc)
    with recorder() as server:
        if camera is not None:
            (px, py, pz), (lx, ly, lz) = camera
            server.initial_camera.position = (px, py, pz)
            server.initial_camera.look_at = (lx, ly, lz)
        ser = server.get_scene_serializer()
        # the live explorer's writer and nodes, the surface as one-colour bands: a GLB would be
        # hidden in the browser while it parses a frame's new surface (SceneWriter)
        writer = SceneWriter(server.scene, colour_bands=PLAYBACK_COLOUR_BANDS)
        writer.write(static, prefix="/road")
        for k, sc in enumerate(patch_frames):
            writer.write(sc, prefix="/patch")
            ser.insert_sleep(dt)
            progress((k + 1) / len(patch_frames), f"recording frame {k + 1}/{len(patch_frames)}")
        return ser.as_html()


# ---------------------------------------------------------------------------- GIF / MP4
def ffmpeg_available() -> bool:
    """True when matplotlib can write MP4 (an ffmpeg executable is on the PATH)."""
    if shutil.which("ffmpeg") is None:
        return False
    from matplotlib import animation

    return bool(animation.writers.is_available("ffmpeg"))


def animation_bytes(
    static: SceneData,
    run_frames: list[tuple[float, SteadyResult, SceneData]],
    fmt: str = "gif",
    width: int = 640,
    height: int = 480,
    camera: Any = None,
    title: str = "",
    fps: float = 1.0 / FRAME_DT,
    progress: Progress = no_progress,
) -> bytes:
    """The frames drawn with mplot3d into a GIF (PillowWriter) or an MP4 (FFMpegWriter; a
    ValueError when ffmpeg is missing). Each frame's title shows its caption (s, s̄ = s/2a,
    t = s/Vr: the label of the frame's scene) and Fx, Fy, Mz."""
    from matplotlib import animation

    if fmt not in ("gif", "mp4"):
        raise ValueError(f"animation format = {fmt!r} is not valid; valid values: gif, mp4")
    if fmt == "mp4" and not ffmpeg_available():
        raise ValueError("MP4 export needs ffmpeg on the PATH; install ffmpeg or choose GIF")
    if not run_frames:
        raise ValueError("export of the animation: no frames")
    fig = new_figure(width, height)
    writer = animation.PillowWriter(fps=fps) if fmt == "gif" else animation.FFMpegWriter(fps=fps)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"playback.{fmt}"
        with writer.saving(fig, str(path), dpi=100):
            for k, (s, r, sc) in enumerate(run_frames):
                fig.clf()
                ax = fig.add_axes((0.0, 0.0, 1.0, 0.88), projection="3d")
                from .view3d import merge_scenes

                draw_scene(ax, merge_scenes(static, sc), camera, labels=False)
                forces = [check_finite(f"frame {k} {n}", getattr(r, n)) for n in ("Fx", "Fy", "Mz")]
                cap = sc.labels.get("/patch/labels/caption")
                where = cap.text if cap is not None else f"s = {s:.4f} m"
                fig.suptitle(
                    f"{title}\n{where}\nFx = {float(forces[0]):.0f} N, "
                    f"Fy = {float(forces[1]):.0f} N, Mz = {float(forces[2]):.2f} N m",
                    fontsize=9,
                )
                writer.grab_frame()
                progress((k + 1) / len(run_frames), f"{fmt.upper()} frame {k + 1}/{len(run_frames)}")
        return path.read_bytes()


def static_scene(result: SteadyResult, display: DisplayOptions) -> SceneData:
    """The road scene of ``result``'s tyre (same builder as the live scene)."""
    return build_static_scene(result.params, display)
