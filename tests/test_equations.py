"""The equation images of the explorer (``patchviz/static/equations``) and their index: every
model/patch combination the solver produces maps to existing, valid, non-blank PNGs with a
transparent background and dark text, and the index agrees with the solver's model names.

The PNGs are checked with the standard library only (chunk CRCs, IHDR, zlib-inflated scanlines,
the filters of the first rows undone here), since no image library is a test dependency.
"""

from __future__ import annotations

import ast
import pathlib
import re
import struct
import sys
import zlib

import pytest

import patchviz
from patchviz import equations
from patchviz.core import closed

ROOT = pathlib.Path(__file__).resolve().parents[1]
DIR = ROOT / "patchviz" / "static" / "equations"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# (model, shape, thin) the solver produces: SteadyResult.model on each patch
ON_ANY_PATCH = ("vanishing_sliding", "translational", "numerical")
PRODUCED = [
    *[(m, s, False) for m in ON_ANY_PATCH for s in ("rectangular", "elliptical")],
    *[(m, "rectangular", True) for m in (*ON_ANY_PATCH, "pure_spin", "lateral_spin")],
]
PRODUCED += [(m, s, False) for m in equations.EXACT_MODELS for s in ("rectangular", "elliptical")]
# beyond the book (docs/LAWS.md): pure translational slip on the rectangle and the thin tyre
PRODUCED += [
    (m, "rectangular", t)
    for m in ("translational_uniform", "translational_static_kinetic")
    for t in (False, True)
]
ALL_COMBOS = [(m, s, t) for m in equations.MODELS for s in equations.SHAPES for t in (False, True)]

# equation numbers each image must show (the sets the explorer promises)
REQUIRED = {
    "vanishing_sliding.png": ("3.13", "3.14a", "3.14b"),
    "stiffness_rect.png": ("3.15",),
    "stiffness_ellipse.png": ("3.16",),
    "critical.png": ("3.23", "3.24b", "3.34"),
    "pressure.png": ("3.9",),
    "translational.png": ("3.28", "3.31a", "3.31b", "3.32"),
    "translational_ellipse.png": ("3.29", "3.30"),
    "pure_spin.png": ("3.39", "3.40", "3.43a", "3.43b"),
    "lateral_spin.png": ("3.44", "3.45", "3.48", "3.51a", "3.51b"),
    "friction.png": ("2.2a", "2.2b", "2.3", "3.19"),
    "numerical.png": ("3.11", "2.2b"),
    "trail.png": ("3.17", "3.18"),
    "exact_kinematics.png": ("2.12", "2.13b", "5.10", "5.15a"),
    "exact_trajectories.png": ("5.4c", "5.2"),
    "exact_closed_form.png": ("5.14", "5.16", "5.17a", "5.17b"),
    "exact_rect.png": ("5.30a", "5.31b", "5.32", "5.33", "5.37a"),
    "exact_ellipse.png": ("5.40a", "5.43"),
}


# ------------------------------------------------------------------------ a minimal PNG reader
def _chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    assert data[:8] == PNG_SIGNATURE, "not a PNG (bad signature)"
    out, pos = [], 8
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n : pos + 12 + n])
        assert zlib.crc32(kind + body) & 0xFFFFFFFF == crc, f"bad CRC in chunk {kind!r}"
        out.append((kind, body))
        pos += 12 + n
        if kind == b"IEND":
            break
    assert pos == len(data) and out[0][0] == b"IHDR" and out[-1][0] == b"IEND"
    return out


def _unfilter(ftype: int, line: bytearray, prior: bytes, bpp: int) -> bytearray:
    """Undo one scanline's PNG filter (types 0-4) in place."""
    if ftype == 0:
        return line
    n = len(line)
    if ftype == 2:
        for i in range(n):
            line[i] = (line[i] + prior[i]) & 0xFF
        return line
    for i in range(n):
        a = line[i - bpp] if i >= bpp else 0
        if ftype == 1:
            p = a
        elif ftype == 3:
            p = (a + prior[i]) >> 1
        elif ftype == 4:
            b, c = prior[i], prior[i - bpp] if i >= bpp else 0
            pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
            p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
        else:
            raise AssertionError(f"unknown PNG filter type {ftype}")
        line[i] = (line[i] + p) & 0xFF
    return line


def read_png(path: pathlib.Path, rows: int) -> dict:
    """Header, inflated data and the first ``rows`` decoded RGBA scanlines of an 8-bit RGBA PNG."""
    data = path.read_bytes()
    chunks = _chunks(data)
    w, h, depth, ctype, comp, filt, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    info = {"size": len(data), "width": w, "height": h, "depth": depth, "ctype": ctype, "raw": raw}
    assert (comp, filt, interlace) == (0, 0, 0)
    if (depth, ctype) != (8, 6):
        return info
    stride = 4 * w
    assert len(raw) == h * (1 + stride), "inflated size does not match IHDR"
    decoded, prior = [], bytes(stride)
    for r in range(h):
        ftype = raw[r * (1 + stride)]
        assert ftype <= 4
        if r < rows:
            line = _unfilter(ftype, bytearray(raw[r * (1 + stride) + 1 : (r + 1) * (1 + stride)]), prior, 4)
            decoded.append(bytes(line))
            prior = bytes(line)
    info["rows"] = decoded
    return info


# ------------------------------------------------------------------------ the index
def test_index_matches_the_solver_models():
    index = equations.equation_index()
    assert index["version"] == 1
    assert tuple(index["models"]) == equations.MODELS
    assert set(equations.MODELS) == set(closed.CLOSED_FORMS) | {"numerical"} | set(equations.EXACT_MODELS)
    assert index["aliases"] == {
        "march": "numerical",
        "march-richardson": "numerical",
        "exact-closed-form": "exact_closed_form",
        "exact-trajectories": "exact_trajectories",
        "exact-march": "exact_trajectories",
    }
    assert set(index["shapes"]) == {"rectangular", "elliptical", "thin"}
    for model, table in index["models"].items():
        assert set(table) <= set(index["shapes"]), model
        for variant, files in table.items():
            assert files and len(files) == len(set(files)), (model, variant)
            assert files[0] == f"{model}.png", "each list starts with the model's own equations"
            for f in files:
                assert f in index["images"], f"{model}/{variant}: {f} is not in images"


def test_index_and_folder_agree():
    index = equations.equation_index()
    on_disk = {p.name for p in DIR.glob("*.png")}
    assert on_disk == set(index["images"]), "every PNG is indexed and every indexed PNG exists"
    used = {f for table in index["models"].values() for files in table.values() for f in files}
    assert used == set(index["images"]), "no image is unused"
    # the installed images (an editable or a regular install) are the ones in the source tree
    installed = equations.equations_dir()
    assert {p.name for p in installed.glob("*.png")} == on_disk
    for name in on_disk:
        assert (installed / name).read_bytes() == (DIR / name).read_bytes(), name


def test_index_lists_the_equation_numbers():
    images = equations.equation_index()["images"]
    assert set(REQUIRED) <= set(images)
    for name, meta in images.items():
        assert meta["title"].strip()
        for n in meta["equations"]:
            assert re.fullmatch(r"\d\.\d{1,2}[a-z]?", n), (name, n)
        for n in REQUIRED.get(name, ()):
            assert n in meta["equations"], f"{name} should show ({n})"


def test_translational_ellipse_set():
    files = [p.name for p in equations.equation_images("translational", "elliptical", False)]
    for f in ("translational.png", "translational_ellipse.png", "critical.png", "pressure.png",
              "stiffness_ellipse.png", "friction.png"):  # fmt: skip
        assert f in files
    assert "stiffness_rect.png" not in files
    rect = [p.name for p in equations.equation_images("translational", "rectangular", False)]
    assert "translational_ellipse.png" not in rect and "stiffness_rect.png" in rect


# ------------------------------------------------------------------------ every combination
@pytest.mark.parametrize("model, shape, thin", ALL_COMBOS)
def test_every_combination_maps_to_pngs_or_says_why(model, shape, thin):
    if thin and shape != "rectangular":
        with pytest.raises(ValueError, match="thin"):
            equations.equation_images(model, shape, thin)
        return
    if (model, shape, thin) not in PRODUCED:
        with pytest.raises(ValueError, match="does not apply"):
            equations.equation_images(model, shape, thin)
        return
    paths = equations.equation_images(model, shape, thin)
    assert paths and all(isinstance(p, pathlib.Path) and p.is_absolute() for p in paths)
    for p in paths:
        assert p.is_file() and p.stat().st_size > 500, p
        assert p.read_bytes()[:8] == PNG_SIGNATURE, p


def test_solver_names_and_bad_inputs():
    assert equations.equation_images("march", "elliptical", False) == equations.equation_images(
        "numerical", "elliptical", False
    )
    assert equations.equation_images("march-richardson", "rectangular", True)[0].name == "numerical.png"
    with pytest.raises(ValueError, match="not known"):
        equations.equation_images("magic_formula", "rectangular", False)
    with pytest.raises(ValueError, match="shape"):
        equations.equation_images("translational", "circle", False)
    with pytest.raises(ValueError, match="boolean"):
        equations.equation_images("translational", "rectangular", 1)


@pytest.mark.parametrize("preset", sorted((ROOT / "presets").glob("*.toml")), ids=lambda p: p.name)
def test_images_for_solved_presets(preset):
    for method in ("auto", "numerical"):
        r = patchviz.solve(preset, method=method)
        paths = equations.images_for_result(r)
        if r.theory == "exact":  # Ch. 5: the exact theory's own sets, by the solver's model name
            expected = {
                "exact-closed-form": "exact_closed_form.png",
                "exact-trajectories": "exact_trajectories.png",
                "exact-march": "exact_trajectories.png",
            }[r.model]
        else:
            expected = "numerical.png" if r.method == "numerical" else f"{r.model}.png"
        assert paths[0].name == expected and all(p.is_file() for p in paths)


# ------------------------------------------------------------------------ the images
@pytest.mark.parametrize("name", sorted(REQUIRED))
def test_png_is_valid_transparent_and_not_blank(name):
    info = read_png(DIR / name, rows=48)
    assert info["size"] > 500
    assert (info["depth"], info["ctype"]) == (8, 6), "8-bit RGBA (transparent background)"
    w, h = info["width"], info["height"]
    assert 200 <= w <= 2000 and 40 <= h <= 1000 and w > h, (w, h)
    # not blank: the inflated scanlines carry plenty of non-zero bytes
    raw = info["raw"]
    assert sum(1 for x in raw[:: max(1, len(raw) // 20000)] if x) > 50
    rows = info["rows"]
    alpha = [row[3::4] for row in rows]
    assert not any(alpha[0]), "the first row is the transparent margin (tight crop with a pad)"
    inked = [
        (row[4 * i], row[4 * i + 1], row[4 * i + 2])
        for row in rows
        for i, a in enumerate(row[3::4])
        if a > 200
    ]
    assert len(inked) > 20, "the first line of text starts within the top rows (tight crop)"
    assert sum(sum(c) for c in inked) / (3 * len(inked)) < 80, "dark text"
    transparent = sum(1 for al in alpha for a in al if a == 0)
    assert transparent > 0.5 * sum(len(al) for al in alpha), "mostly transparent background"


def test_equations_module_is_pure_stdlib():
    tree = ast.parse((ROOT / "patchviz" / "equations.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        for n in names:
            assert n.split(".")[0] in sys.stdlib_module_names or n == "__future__", n
