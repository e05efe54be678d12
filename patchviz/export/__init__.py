"""Exports of patchviz: snapshots of a state as files (PNG, SVG, GLB, CSV, TOML/JSON, HTML, GIF,
MP4) and the book's figures regenerated from the presets.

:mod:`.bundle` assembles one export (:func:`headless_state`, :func:`export_files`,
:func:`zip_bytes`); :mod:`.plots` draws the plot data with matplotlib (Agg); :mod:`.view3d`
draws the 3-D view with mplot3d; :mod:`.tables` writes the CSV files; :mod:`.playback` records a
transient into an offline HTML page (viser's scene serializer) or a GIF/MP4; :mod:`.figures`
renders every preset that reproduces a figure of the book (``patchviz figures``), with the
numbers the book prints kept in :mod:`.book`.
"""

from .bundle import (
    DEFAULT_FORMATS,
    FORMATS,
    ITEMS,
    ExportState,
    export_files,
    headless_state,
    items_for_formats,
    scene_glb,
    zip_bytes,
)
from .common import check_finite, export_dir, write_to_export_dir

__all__ = [
    "DEFAULT_FORMATS",
    "FORMATS",
    "ITEMS",
    "ExportState",
    "check_finite",
    "export_dir",
    "export_files",
    "headless_state",
    "items_for_formats",
    "scene_glb",
    "write_to_export_dir",
    "zip_bytes",
]
