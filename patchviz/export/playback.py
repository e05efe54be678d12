"""Playback of a transient run: frames built with the live scene builders, recorded into a
self-contained offline HTML page by viser's scene serializer, or drawn into a GIF (matplotlib's
PillowWriter) or an MP4 (only when ffmpeg is installed).

The recorder is a throwaway ``viser.ViserServer(port=0)`` on 127.0.0.1: the scene serializer
records only ``server.scene``, so each frame's nodes are written there (static road nodes once,
the patch nodes per frame, a sleep between frames) and :meth:`as_html` gives the page with a
play/pause/scrub bar. A steady scenario gives a one-frame page of the same scene.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..core.result import SteadyResult
from ..viz.scene import DisplayOptions, SceneData, build_patch_scene, build_static_scene
from .common import Progress, check_finite, new_figure, no_progress
from .view3d import check_scene, draw_scene

MAX_FRAMES = 60
FRAME_DT = 0.1  # s of playback per frame


def snapshot(run: Any, s: float) -> SteadyResult:
    """The full contact patch of ``run`` at the stored distance nearest ``s`` (m) as a result
    the scene builder draws (forces interpolated at s)."""
    full = run.full
    if full is None:
        raise ValueError("the transient run has no full contact patch model; its fields are not available")
    p = run.scenario.tyre
    s = min(max(float(s), float(full.s[0])), float(full.s[-1]))
    fields = full.fields_at(s)
    edges = full.edges_at(s)
    Fx, Fy, Mz = (float(np.interp(s, full.s, getattr(full, k))) for k in ("Fx", "Fy", "Mz"))
    frac = float(np.interp(s, full.s, np.asarray(full.adhesion_fraction, dtype=float)))
    sp = run.scenario.slip
    return SteadyResult(
        params=p, sigma_x=np.asarray(sp.sigma_x), sigma_y=np.asarray(sp.sigma_y), phi=np.asarray(sp.phi),
        Fx=np.asarray(Fx), Fy=np.asarray(Fy), Mz=np.asarray(Mz), adhesion_fraction=np.asarray(frac),
        method="transient", model="full_contact_patch", equations=tuple(full.equations),
        grid=full.grid, fields=fields, edges=tuple(edges),
    )  # fmt: skip


def frame_distances(run: Any, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Stored distances (m) of the frames: at most ``max_frames``, evenly picked, first and last kept."""
    ss = np.asarray(run.full.stored_s, dtype=float)
    if ss.size <= max_frames:
        return ss
    idx = np.unique(np.round(np.linspace(0, ss.size - 1, max_frames)).astype(int))
    return ss[idx]


def frames(
    run: Any, display: DisplayOptions, max_frames: int = MAX_FRAMES, progress: Progress = no_progress
) -> list[tuple[float, SteadyResult, SceneData]]:
    """(s, result, patch scene) per frame, the scenes built by :func:`build_patch_scene`."""
    out = []
    dist = frame_distances(run, max_frames)
    # one magnification and height for the whole run, so the frames are comparable
    snaps = [snapshot(run, s) for s in dist]
    umax = max(float(np.max(np.hypot(r.fields.ux, r.fields.uy))) for r in snaps)
    opts = display
    if display.bristle_magnification is None and umax > 0.0:
        from ..viz.scene import BRISTLE_TARGET_FRAC

        opts = _replace(display, bristle_magnification=BRISTLE_TARGET_FRAC * run.scenario.tyre.a / umax)
    for k, (s, r) in enumerate(zip(dist, snaps)):
        out.append((float(s), r, build_patch_scene(r, opts)))
        progress((k + 1) / len(dist), f"frame {k + 1}/{len(dist)}")
    return out


def _replace(opts: DisplayOptions, **kw: Any) -> DisplayOptions:
    from dataclasses import replace

    return replace(opts, **kw)


# ---------------------------------------------------------------------------- HTML (viser)
def _write_nodes(api: Any, scene: SceneData, handles: dict[str, tuple[Any, str]]) -> None:
    """Write ``scene``'s items as nodes of ``api`` (a server's scene), updating lines and labels
    in place and removing the "/patch" nodes the scene no longer has."""
    import trimesh

    seen = set()
    for name, m in scene.meshes.items():
        seen.add(name)
        old = handles.pop(name, None)
        if old is not None:
            old[0].remove()
        if m.vertex_colors is not None:
            tm = trimesh.Trimesh(m.vertices, m.faces, vertex_colors=m.vertex_colors, process=False)
            h = api.add_mesh_trimesh(name, tm, cast_shadow=False, receive_shadow=False)
        else:
            h = api.add_mesh_simple(
                name, m.vertices, m.faces, color=tuple(int(c) for c in m.color), opacity=m.opacity,
                side="double" if m.double_sided else "front", flat_shading=False,
                cast_shadow=False, receive_shadow=False,
            )  # fmt: skip
        handles[name] = (h, "mesh")
    for name, ln in scene.lines.items():
        seen.add(name)
        old = handles.get(name)
        if old is not None and old[1] == "lines":
            old[0].points = ln.points
            old[0].colors = ln.colors
            continue
        if old is not None:
            old[0].remove()
        h = api.add_line_segments(
            name, ln.points, ln.colors, thickness=ln.thickness, thickness_units="screen"
        )
        handles[name] = (h, "lines")
    for name, lb in scene.labels.items():
        seen.add(name)
        old = handles.get(name)
        pos = tuple(float(c) for c in lb.position)
        if old is not None and old[1] == "label":
            old[0].text = lb.text
            old[0].position = pos
            continue
        if old is not None:
            old[0].remove()
        handles[name] = (api.add_label(name, lb.text, position=pos), "label")
    for name in [n for n in handles if n.startswith("/patch") and n not in seen]:
        handles.pop(name)[0].remove()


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
        handles: dict[str, tuple[Any, str]] = {}
        _write_nodes(server.scene, static, handles)
        for k, sc in enumerate(patch_frames):
            _write_nodes(server.scene, sc, handles)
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
    ValueError when ffmpeg is missing). Each frame shows s̄ = s/2a and Fx, Fy, Mz."""
    from matplotlib import animation

    if fmt not in ("gif", "mp4"):
        raise ValueError(f"animation format = {fmt!r} is not valid; valid values: gif, mp4")
    if fmt == "mp4" and not ffmpeg_available():
        raise ValueError("MP4 export needs ffmpeg on the PATH; install ffmpeg or choose GIF")
    if not run_frames:
        raise ValueError("export of the animation: no frames")
    a2 = 2.0 * run_frames[0][1].params.a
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
                fig.suptitle(
                    f"{title}\ns̄ = s/2a = {s / a2:.3f}:  Fx = {float(forces[0]):.0f} N, "
                    f"Fy = {float(forces[1]):.0f} N, Mz = {float(forces[2]):.2f} N m",
                    fontsize=9,
                )
                writer.grab_frame()
                progress((k + 1) / len(run_frames), f"{fmt.upper()} frame {k + 1}/{len(run_frames)}")
        return path.read_bytes()


def static_scene(result: SteadyResult, display: DisplayOptions) -> SceneData:
    """The road scene of ``result``'s tyre (same builder as the live scene)."""
    return build_static_scene(result.params, display)
