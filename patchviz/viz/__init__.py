"""Pure scene and plot builders for the patchviz explorer (no viser import anywhere here).

:mod:`.scene` turns a :class:`~patchviz.core.result.SteadyResult` into meshes, line segments and
labels keyed by scene-node name (book axes x fwd, y right, z down drawn as scene (x, −y, −z),
z-up); :mod:`.plots` turns a :class:`~patchviz.sweeps.CurveFamily` into uPlot "aligned" data;
:mod:`.colors` holds the colour-blind-safe palette and colour maps. The live app and the
exporters call these builders; trimesh is imported only inside :func:`scene_to_trimesh`.
"""

from .colors import cmap, colorbar_image, format_stress, nice_ticks, region_colors
from .plots import PlotData, make_plot_data, uplot_kwargs
from .scene import (
    ColorBar,
    DisplayOptions,
    LabelItem,
    LinesItem,
    MeshItem,
    SceneData,
    auto_height_scale,
    auto_magnification,
    book_to_scene,
    build_patch_scene,
    build_static_scene,
    scene_to_trimesh,
)

__all__ = [
    "ColorBar",
    "DisplayOptions",
    "LabelItem",
    "LinesItem",
    "MeshItem",
    "PlotData",
    "SceneData",
    "auto_height_scale",
    "auto_magnification",
    "book_to_scene",
    "build_patch_scene",
    "build_static_scene",
    "cmap",
    "colorbar_image",
    "format_stress",
    "make_plot_data",
    "nice_ticks",
    "region_colors",
    "scene_to_trimesh",
    "uplot_kwargs",
]
