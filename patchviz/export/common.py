"""Shared helpers of the exporters: finiteness checks, progress reporting, the export folder and
matplotlib figures on the Agg canvas (never a display backend)."""

from __future__ import annotations

import io
import math
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..presets import sanitise_name, user_data_dir

Progress = Callable[[float, str], None]
"""``progress(fraction in [0, 1], message)``, called as an export advances."""

DPI = 100


def no_progress(fraction: float, message: str) -> None:
    """A :data:`Progress` that ignores every report."""


def check_finite(name: str, values: Any) -> np.ndarray:
    """``values`` as a float array; ValueError naming ``name`` when an entry is NaN or infinite."""
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise ValueError(f"export of {name}: {bad} non-finite value(s) (NaN or inf); nothing was written")
    return a


def check_finite_number(name: str, value: Any) -> float:
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"export of {name}: the value {x!r} is not finite; nothing was written")
    return x


# ---------------------------------------------------------------------------- export folder
def export_dir() -> Path:
    """The user's export folder, ``<data>/exports`` next to the user presets (not created here)."""
    return user_data_dir() / "exports"


def export_stem(title: str) -> str:
    """A safe file stem from a scenario title plus a time stamp, e.g. ``Fig_3_1_20250101-120000``."""
    try:
        base = re.sub(r"_+", "_", sanitise_name(re.sub(r"[.:]", "_", title)))[:40].strip("_-") or "patchviz"
    except ValueError:
        base = "patchviz"
    return f"{base}_{time.strftime('%Y%m%d-%H%M%S')}"


def write_to_export_dir(name: str, data: bytes) -> Path:
    """Write ``data`` as ``<export folder>/<sanitised name>.zip`` (never outside that folder) and
    return the path; an existing file of that name gets a numeric suffix."""
    stem = sanitise_name(Path(str(name)).stem)
    folder = export_dir()
    folder.mkdir(parents=True, exist_ok=True)
    root = folder.resolve()
    path = (folder / f"{stem}.zip").resolve()
    k = 1
    while path.exists():
        path = (folder / f"{stem}-{k}.zip").resolve()
        k += 1
    if path.parent != root:
        raise ValueError(f"export name = {name!r} would write outside the export folder")
    path.write_bytes(data)
    return path


# ---------------------------------------------------------------------------- matplotlib (Agg)
def new_figure(width_px: int, height_px: int) -> Any:
    """A matplotlib Figure of ``width_px`` × ``height_px`` pixels on an explicit Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def figure_bytes(fig: Any, fmt: str) -> bytes:
    """The figure as PNG or SVG bytes."""
    if fmt not in ("png", "svg"):
        raise ValueError(f"figure format = {fmt!r} is not valid; valid values: png, svg")
    buf = io.BytesIO()
    meta = {"Software": "patchviz"} if fmt == "png" else {"Creator": "patchviz"}
    fig.savefig(buf, format=fmt, dpi=DPI, metadata=meta)
    return buf.getvalue()


WHITE = (255, 255, 255)


def png_bytes(image: np.ndarray, background: tuple[int, int, int] | None = WHITE) -> bytes:
    """An (H, W, 3|4) uint8 image as PNG bytes (matplotlib's writer).

    An RGBA image (the browser's render has a transparent background, black in many viewers)
    is laid over the opaque ``background`` colour (r, g, b in 0..255, white by default) and
    written as RGB; ``background=None`` keeps the alpha channel."""
    from matplotlib import image as mpimg

    img = np.ascontiguousarray(image)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or img.dtype != np.uint8:
        raise ValueError(f"image shape {img.shape}, dtype {img.dtype}; valid: (H, W, 3|4) uint8")
    if background is not None:
        bg = np.asarray(background)
        ints = all(isinstance(c, (int, np.integer)) and 0 <= c <= 255 for c in background)
        if bg.shape != (3,) or not ints:
            raise ValueError(f"background = {background!r} is not valid; valid: (r, g, b), integers 0..255")
        if img.shape[2] == 4:
            alpha = img[..., 3:4].astype(np.float64) / 255.0
            rgb = img[..., :3].astype(np.float64) * alpha + bg.astype(np.float64) * (1.0 - alpha)
            img = np.ascontiguousarray(np.clip(np.rint(rgb), 0, 255).astype(np.uint8))
    buf = io.BytesIO()
    mpimg.imsave(buf, img, format="png")
    return buf.getvalue()


_UNIT = re.compile(r"\s*\(([^()]*)\)\s*$")


def axis_label(label: str) -> str:
    """A plot label in the book's notation with the unit in brackets: "Mz (N·m)" → "Mz [N m]",
    "σy (-)" → "σy [-]"."""
    m = _UNIT.search(label)
    if not m:
        return label
    unit = m.group(1).replace("·", " ")
    return f"{label[: m.start()]} [{unit}]"


def csv_unit_label(label: str) -> str:
    """Column header "name [unit]" from a plot label (same as :func:`axis_label`)."""
    return axis_label(label)
