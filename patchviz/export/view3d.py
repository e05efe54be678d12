"""The 3-D contact-patch view drawn with matplotlib's mplot3d from the same
:class:`~patchviz.viz.scene.SceneData` as the live scene (headless export, GIF frames).

Meshes become ``Poly3DCollection`` faces coloured by the mean of their vertex colours (alpha ×
opacity), line items ``Line3DCollection`` segments with their colours, labels text. The camera
is given like viser's: a position and a look-at point in scene coordinates (z up); the default
is the explorer's initial view, from the right of the tyre, a little behind and above.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..viz.scene import SceneData
from .common import check_finite, figure_bytes, new_figure


def default_camera(a: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position, look_at) of the explorer's initial camera for a patch of half-length ``a``."""
    return (-0.9 * a, -2.6 * a, 2.1 * a), (0.0, 0.0, 0.1 * a)


def merge_scenes(*scenes: SceneData) -> SceneData:
    """One SceneData holding the items of all ``scenes`` (later names win); the colour bar, the
    legend and the info of the last scene that has them."""
    meshes, lines, labels, legend, info = {}, {}, {}, [], {}
    colorbar = None
    for s in scenes:
        meshes.update(s.meshes)
        lines.update(s.lines)
        labels.update(s.labels)
        if s.colorbar is not None:
            colorbar = s.colorbar
        if s.legend:
            legend = list(s.legend)
        info.update(s.info)
    return SceneData(meshes, lines, labels, colorbar, legend, info)


def check_scene(scene: SceneData) -> None:
    """ValueError naming the item when any array of ``scene`` is not finite."""
    for name, m in scene.meshes.items():
        check_finite(f"scene mesh {name} vertices", m.vertices)
    for name, ln in scene.lines.items():
        check_finite(f"scene lines {name}", ln.points)
    for name, lb in scene.labels.items():
        check_finite(f"scene label {name}", lb.position)


ON_ROAD_LINES = ("/patch/bristles", "/road/outline", "/road/scale")


def _polys(m: Any, zorder: int) -> Any:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris = m.vertices[m.faces.astype(np.int64)]
    return Poly3DCollection(
        tris, facecolors=_face_colors(m), edgecolors="none", linewidths=0.0, zorder=zorder
    )


def _face_colors(m: Any) -> np.ndarray:
    if m.vertex_colors is not None:
        vc = m.vertex_colors.astype(float) / 255.0
        fc = vc[m.faces.astype(np.int64)].mean(axis=1)
    else:
        fc = np.empty((len(m.faces), 4))
        fc[:, :3] = np.asarray(m.color, dtype=float) / 255.0
        fc[:, 3] = 1.0
    fc[:, 3] *= m.opacity
    return np.clip(fc, 0.0, 1.0)


def draw_scene(ax: Any, scene: SceneData, camera: Any = None, labels: bool = True) -> None:
    """Draw ``scene`` on a 3-D Axes with the view of ``camera`` = (position, look_at)."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    check_scene(scene)
    pts = [m.vertices for m in scene.meshes.values()] + [
        ln.points.reshape(-1, 3) for ln in scene.lines.values()
    ]
    allp = np.concatenate(pts) if pts else np.zeros((1, 3))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    # Painter's order, fixed (mplot3d sorts only inside a collection): the road plane, the items
    # on the road (bristles, outline, scale bar), the patch surfaces in one depth-sorted
    # collection, then the lines on or above the surfaces, then the labels.
    ax.computed_zorder = False
    road = {k: m for k, m in scene.meshes.items() if k.startswith("/road")}
    patch = {k: m for k, m in scene.meshes.items() if not k.startswith("/road")}
    for m in road.values():
        ax.add_collection3d(_polys(m, zorder=0))
    if patch:
        tris = np.concatenate([m.vertices[m.faces.astype(np.int64)] for m in patch.values()])
        fcs = np.concatenate([_face_colors(m) for m in patch.values()])
        ax.add_collection3d(
            Poly3DCollection(tris, facecolors=fcs, edgecolors="none", linewidths=0.0, zorder=2)
        )
    for name, ln in scene.lines.items():
        cols = ln.colors[:, 0, :].astype(float) / 255.0
        low = name in ON_ROAD_LINES
        lc = Line3DCollection(
            ln.points, colors=cols, linewidths=max(0.5, 0.5 * ln.thickness), zorder=1 if low else 3
        )
        ax.add_collection3d(lc)
    if labels:
        for lb in scene.labels.values():
            ax.text(*lb.position, lb.text, fontsize=7, color="0.1", zorder=4)
    span = np.maximum(hi - lo, 1e-9)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(span / span.max()))
    if camera is not None:
        (px, py, pz), (lx, ly, lz) = camera
        d = np.array([px - lx, py - ly, pz - lz], dtype=float)
        if np.linalg.norm(d) > 0:
            elev = math.degrees(math.asin(d[2] / np.linalg.norm(d)))
            azim = math.degrees(math.atan2(d[1], d[0]))
            ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()


def render_scene_png(
    scene: SceneData,
    width: int = 1280,
    height: int = 800,
    camera: Any = None,
    title: str = "",
    fmt: str = "png",
) -> bytes:
    """The 3-D view as a PNG (or SVG) of ``width`` × ``height`` pixels with a legend."""
    from matplotlib.patches import Patch

    fig = new_figure(width, height)
    ax = fig.add_axes((0.0, 0.0, 1.0, 0.93 if title else 1.0), projection="3d")
    draw_scene(ax, scene, camera)
    if title:
        fig.suptitle(title, fontsize=11)
    if scene.legend:
        handles = [Patch(color=c, label=t) for t, c in scene.legend]
        fig.legend(handles=handles, loc="lower left", fontsize=7, framealpha=0.85)
    return figure_bytes(fig, fmt)
