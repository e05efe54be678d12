"""The book's equations as images, for the explorer's panels (viser's markdown renders no LaTeX).

The PNGs live in ``patchviz/static/equations/`` (installed with the package), one per equation set,
rendered once by ``docs/render_equations.py`` and committed. ``index.json`` there maps each model
of the solver (``SteadyResult.model``: "vanishing_sliding", "translational", "pure_spin",
"lateral_spin", and "numerical" for the march; the exact theory of Ch. 5: "exact_closed_form" and
"exact_trajectories", which the solver calls "exact-closed-form" and "exact-trajectories" or
"exact-march") and each patch ("rectangular", "elliptical", or "thin" for the rectangular line
model of Sects. 3.4-3.5; the exact theory has no thin variant) to the images that apply, e.g. the
translational closed form on the ellipse → translational.png, translational_ellipse.png,
critical.png, pressure.png, stiffness_ellipse.png, friction.png, trail.png.

The explorer shows them with :func:`equations_html`: in the panel each image is scaled to the
panel's width (never beyond its own size), and "Enlarge" shows them at their own size, where the
text is as high as it was rendered (:data:`FONT_PX`).

Pure standard library: no viser, no image decoding (the size is read from the PNG header).
"""

from __future__ import annotations

import base64
import html
import json
import struct
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "equations_dir",
    "equation_index",
    "equation_images",
    "equations_html",
    "images_for_result",
    "png_size",
    "FONT_PX",
    "MODELS",
    "SHAPES",
]

FONT_PX = 22.0  # px: the font size the images are rendered with (docs/render_equations.py)

MODELS = (
    "vanishing_sliding",
    "translational",
    "pure_spin",
    "lateral_spin",
    "numerical",
    "translational_uniform",
    "translational_static_kinetic",
    "exact_closed_form",
    "exact_trajectories",
)
EXACT_MODELS = ("exact_closed_form", "exact_trajectories")  # Ch. 5: no thin tyre
SHAPES = ("rectangular", "elliptical")


def equations_dir() -> Path:
    """The installed folder of the equation images (``patchviz/static/equations``)."""
    root = resources.files("patchviz").joinpath("static").joinpath("equations")
    if not isinstance(root, Path):  # e.g. a zipped install: the explorer needs real files
        raise RuntimeError(f"patchviz's equation images are not on the file system ({root!r})")
    return root


@lru_cache(maxsize=1)
def _load_index() -> dict[str, Any]:
    path = equations_dir() / "index.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise RuntimeError(f"cannot read the equation index {path}: {e}") from None


def equation_index() -> dict[str, Any]:
    """The parsed ``index.json`` (a copy): ``images`` (file → title, equation numbers), ``models``
    (model → patch → files), ``aliases`` (other model names → an indexed one)."""
    return json.loads(json.dumps(_load_index()))


def _variant(shape: str, thin: bool) -> str:
    if shape not in SHAPES:
        raise ValueError(
            f"shape = {shape!r} is not valid; valid values: {', '.join(repr(s) for s in SHAPES)}"
        )
    if not isinstance(thin, bool):
        raise ValueError(f"thin = {thin!r} is not a boolean; valid values: True, False")
    if thin and shape != "rectangular":
        raise ValueError(f"thin = True with shape = {shape!r}: the thin-tyre line model is rectangular")
    return "thin" if thin else shape


def equation_images(model: str, shape: str, thin: bool) -> list[Path]:
    """The equation images (absolute paths, in display order) for a solver ``model`` on a patch.

    ``model`` is a name of :data:`MODELS` or ``SteadyResult.model`` as the solver sets it ("march"
    and "march-richardson" mean "numerical", "exact-closed-form", "exact-trajectories" and "exact-march" the
    exact theory's models); ``shape`` is "rectangular" or "elliptical"; ``thin``
    selects the thin-tyre line model (rectangular only). A ValueError names the valid values, e.g.
    for "pure_spin" on a patch of finite width, which the closed forms never produce.
    """
    index = _load_index()
    name = index.get("aliases", {}).get(model, model)
    models = index["models"]
    if name not in models:
        valid = ", ".join(repr(m) for m in (*models, *index.get("aliases", {})))
        raise ValueError(f"model = {model!r} is not known; valid values: {valid}")
    variant = _variant(shape, thin)
    table = models[name]
    if variant not in table:
        raise ValueError(
            f"model {model!r} does not apply to the {variant} patch; it applies to: {', '.join(table)}"
        )
    root = equations_dir()
    return [root / f for f in table[variant]]


def images_for_result(result: Any) -> list[Path]:
    """:func:`equation_images` for a :class:`~patchviz.core.result.SteadyResult`."""
    p = result.params
    return equation_images(result.model, p.shape, bool(p.thin))


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) in px of the PNG at ``path``, from its IHDR chunk (PNG spec, Sect. 11.2.2)."""
    with open(path, "rb") as fh:
        head = fh.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise ValueError(f"{path} is not a PNG file")
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


@lru_cache(maxsize=64)
def _data_url(path: Path) -> tuple[str, int, int]:
    w, h = png_size(path)
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii"), w, h


def equations_html(paths: list[Path], *, full_size: bool = False) -> str:
    """The equation images ``paths`` as HTML ``<img>`` elements with embedded data (one block
    each, the image's title from the index as alt text and tooltip, ``data-natural-width`` its
    width in px).

    ``full_size=False`` (the panel): each image as wide as its container but never wider than
    its own width, so the text is ``FONT_PX`` × shown width / image width high.
    ``full_size=True`` (the enlarged view): each image at its own size, the text ``FONT_PX``
    high; only a container narrower than the image scales it down."""
    images = _load_index().get("images", {})
    out = []
    for path in paths:
        url, w, h = _data_url(Path(path))
        title = html.escape(str(images.get(Path(path).name, {}).get("title", Path(path).stem)), quote=True)
        size = f"width:{w}px;max-width:100%" if full_size else f"width:100%;max-width:{w}px"
        out.append(
            f'<img src="{url}" alt="{title}" title="{title}" data-eq="{html.escape(Path(path).stem)}" '
            f'data-natural-width="{w}" width="{w}" height="{h}" '
            f'style="display:block;{size};height:auto;margin:6px auto">'
        )
    return "".join(out)
