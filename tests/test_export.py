"""The exporters (:mod:`patchviz.export`) without a browser: the GLB loads back in trimesh with the
scene's vertex counts, bounds and colours; the scenario file round-trips exactly; the CSV files
name their units; the PNGs are not blank; the HTML page holds the serialized scene; nothing
non-finite is ever written. Reduced grids keep the module fast.
"""

from __future__ import annotations

import base64
import io
import json
import re
import struct
import zipfile
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
import trimesh

from patchviz.export import bundle, common, playback, tables
from patchviz.export.bundle import export_files, headless_state, items_for_formats, scene_glb, zip_bytes
from patchviz.export.scene_writer import colour_bands
from patchviz.export.view3d import merge_scenes
from patchviz.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ROOT / "presets"
GRID = [24, 6]


def _scn(name: str, grid=GRID):
    scn = load_scenario(PRESETS / name)
    return scn.with_solve(grid=[grid[0], 1 if scn.tyre.thin else grid[1]])


@pytest.fixture(scope="module")
def steady():
    return headless_state(_scn("default.toml"))


@pytest.fixture(scope="module")
def transient():
    return headless_state(_scn("fig_4_1.toml", [20, 4]), s_bar=1.0 / 3.0)


def _png(data: bytes) -> np.ndarray:
    from matplotlib import image

    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return image.imread(io.BytesIO(data), format="png")


def assert_not_blank(data: bytes, shape: tuple[int, int] | None = None) -> np.ndarray:
    img = _png(data)
    if shape is not None:
        assert img.shape[:2] == shape
    rgb = img[..., :3].reshape(-1, 3)
    colours = np.unique(np.round(rgb * 255).astype(np.uint8), axis=0)
    assert len(colours) > 20, "the image has almost no colours"
    assert float(rgb.std()) > 0.02
    return img


# ------------------------------------------------------------------------------ GLB
def _glb_accessors(data: bytes) -> tuple[dict, bytes]:
    magic, _version, _length = struct.unpack("<4sII", data[:12])
    assert magic == b"glTF"
    n = struct.unpack("<I", data[12:16])[0]
    js = json.loads(data[20 : 20 + n])
    rest = data[20 + n :]
    m = struct.unpack("<I", rest[:4])[0]
    return js, rest[8 : 8 + m]


def _accessor(js: dict, binary: bytes, idx: int) -> np.ndarray:
    acc = js["accessors"][idx]
    view = js["bufferViews"][acc["bufferView"]]
    dtype = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    arr = np.frombuffer(binary, dtype=dtype, count=acc["count"] * width, offset=start)
    return arr.reshape(acc["count"], width)


def test_glb_loads_back_with_counts_bounds_and_colours(steady):
    static, patch = bundle.scenes(steady)
    scene = merge_scenes(static, patch)
    data = scene_glb(scene)
    back = trimesh.load(io.BytesIO(data), file_type="glb")
    assert isinstance(back, trimesh.Scene)
    assert set(back.geometry) == set(scene.meshes) | set(scene.lines)
    lo = np.min([m.vertices.min(0) for m in scene.meshes.values()] + [ln.points.reshape(-1, 3).min(0)
                 for ln in scene.lines.values()], axis=0)  # fmt: skip
    hi = np.max([m.vertices.max(0) for m in scene.meshes.values()] + [ln.points.reshape(-1, 3).max(0)
                 for ln in scene.lines.values()], axis=0)  # fmt: skip
    assert np.allclose(back.bounds, [lo, hi], atol=1e-6)
    for name, m in scene.meshes.items():
        g = back.geometry[name]
        assert len(g.vertices) == len(m.vertices) and len(g.faces) == len(m.faces), name
        assert np.allclose(g.vertices, m.vertices, atol=1e-6)
        vc = g.visual.vertex_colors
        want = (
            m.vertex_colors.copy()
            if m.vertex_colors is not None
            else np.tile([*m.color, 255], (len(m.vertices), 1))
        )
        want = np.asarray(want, dtype=np.uint8)
        want[:, 3] = np.rint(want[:, 3] * m.opacity).astype(np.uint8)
        assert np.array_equal(vc, want), name
    # the stress surface carries both region maps (adhesion blue, sliding orange)
    surf = back.geometry["/patch/surface"].visual.vertex_colors[:, :3].astype(int)
    assert np.any(surf[:, 2] > surf[:, 0] + 30) and np.any(surf[:, 0] > surf[:, 2] + 30)
    # line colours are in the file (glTF LINES with COLOR_0); trimesh does not read them back
    js, binary = _glb_accessors(data)
    by_name = {m["name"]: m for m in js["meshes"]}
    for name, ln in scene.lines.items():
        prim = by_name[name]["primitives"][0]
        assert prim.get("mode") == 1, name  # LINES
        pos = _accessor(js, binary, prim["attributes"]["POSITION"])
        assert len(pos) == 2 * len(ln.points) == len(back.geometry[name].vertices)
        col = _accessor(js, binary, prim["attributes"]["COLOR_0"])
        col = col if col.dtype == np.uint8 else np.rint(col * 255).astype(np.uint8)
        assert np.array_equal(col[0::2, :3], ln.colors[:, 0, :]), name


# ------------------------------------------------------------------------------ scenario
@pytest.mark.parametrize("name", ["default.toml", "fig_4_2.toml", "fig_6_5.toml", "fig_3_7.toml"])
def test_scenario_file_round_trips_exactly(tmp_path, name):
    scn = load_scenario(PRESETS / name).with_slip(sigma_x=0.1 / 3.0, sigma_y=0.123456789012345, phi=1.0 / 7.0)
    state = bundle.ExportState(scn, None, None, {})
    files = export_files_only_scenario(state)
    for fname in ("scenario.toml", "scenario.json"):
        p = tmp_path / fname
        p.write_bytes(files[fname])
        back = load_scenario(p)
        assert back == scn and back.to_dict() == scn.to_dict()


def export_files_only_scenario(state):
    from patchviz.scenario import dumps_scenario

    # the same calls export_files makes for the scenario items (they need no solve)
    return {
        "scenario.toml": dumps_scenario(state.scenario, "toml").encode(),
        "scenario.json": dumps_scenario(state.scenario, "json").encode(),
    }


def test_zip_scenario_is_the_state(tmp_path, transient):
    files = export_files(transient, ("scenario_toml", "scenario_json", "result_json"))
    z = zipfile.ZipFile(io.BytesIO(zip_bytes(files)))
    assert {"scenario.toml", "scenario.json", "result.json", "manifest.json"} <= set(z.namelist())
    (tmp_path / "s.toml").write_bytes(z.read("scenario.toml"))
    assert load_scenario(tmp_path / "s.toml") == transient.scenario
    assert load_scenario(tmp_path / "s.toml").transient is not None
    res = json.loads(z.read("result.json"))
    assert res["s_bar"] == pytest.approx(1.0 / 3.0)
    assert set(res["transient"]["models"]) == {"full_contact_patch"}


# ------------------------------------------------------------------------------ CSV
def _csv(text: str):
    import csv

    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def test_fields_csv_columns_units_and_values(steady):
    header, rows = _csv(tables.fields_csv(steady.result))
    assert header[:9] == [
        "x [m]",
        "y [m]",
        "xi [m]",
        "eta [m]",
        "qz [Pa]",
        "ux [m]",
        "uy [m]",
        "qx [Pa]",
        "qy [Pa]",
    ]
    assert header[9].startswith("adhesion [")
    f = steady.result.fields
    assert len(rows) == f.qx.size
    arr = np.array([[float(v) for v in r] for r in rows])
    assert np.array_equal(arr[:, 8], np.asarray(f.qy, dtype=float).ravel())
    assert np.array_equal(arr[:, 9].astype(bool), np.asarray(f.adhesion).ravel())
    assert 0 < arr[:, 9].sum() < len(rows)  # both regions present (σy = σcr/3)


def test_transient_fields_csv_leaves_out_the_padding():
    state = headless_state(_scn("fig_4_1.toml", [20, 4]).with_tyre(shape="elliptical"), s_bar=0.5)
    header, rows = _csv(tables.fields_csv(state.result))
    assert len(rows) == int(np.asarray(state.result.grid.valid).sum()) < state.result.fields.qx.size
    assert all(np.isfinite(float(v)) for r in rows for v in r)


def test_plot_and_transient_csv(transient):
    header, rows = _csv(tables.plot_csv(transient.plots["transient_Fy"]))
    assert header == ["series", "s̄ = s/2a [-]", "Fy [N]"]
    assert {r[0] for r in rows} == {"nonlinear full contact patch (Ch. 4)", "current s̄"}
    header, rows = _csv(tables.plot_csv(transient.plots["lateral_Mz"]))
    assert header == ["series", "σy [-]", "Mz [N m]"]
    header, rows = _csv(tables.transient_csv(transient.run))
    assert header[:5] == ["s [m]", "s_bar [-]", "full_contact_patch Fx [N]", "full_contact_patch Fy [N]",
                          "full_contact_patch Mz [N m]"]  # fmt: skip
    assert "delta_y [m]" in header and len(rows) == len(transient.run.s)
    assert float(rows[0][3]) == pytest.approx(-float(rows[-1][3]), rel=0.02)  # Fy from −2111 to +2111 N


def test_non_finite_values_are_refused_and_named(steady):
    f = steady.result.fields
    bad = replace(steady.result, fields=replace(f, qx=np.where(f.adhesion, np.nan, f.qx)))
    with pytest.raises(ValueError, match="field qx"):
        tables.fields_csv(bad)
    pd = steady.plots["lateral_Fy"]
    inf = replace(pd, ys=(np.full_like(pd.ys[0], np.inf), *pd.ys[1:]))
    with pytest.raises(ValueError, match="infinite"):
        tables.plot_csv(inf)
    with pytest.raises(ValueError, match="non-finite"):
        common.check_finite("item Z", [1.0, np.inf])
    nan_state = replace(steady, result=bad)
    with pytest.raises(ValueError, match="qx"):
        export_files(nan_state, ("csv",))


# ------------------------------------------------------------------------------ images
def test_pngs_are_not_blank_and_svg_has_labels(steady):
    files = export_files(steady, ("view_png", "plots_png", "plots_svg"), size=(480, 320))
    assert_not_blank(files["view.png"], (320, 480))
    keys = set(steady.plots)
    assert {"friction_circle", "lateral_Fy", "lateral_Mz", "gough", "longitudinal_Fx"} <= keys
    for k in keys:
        assert_not_blank(files[f"plots/{k}.png"])
        svg = files[f"plots/{k}.svg"].decode()
        ElementTree.fromstring(svg)  # well-formed
    svg = files["plots/lateral_Fy.svg"].decode()
    assert "Fy [N]" in svg and "σy [-]" in svg and "operating point" in svg


# ------------------------------------------------------------------------------ HTML / GIF
def _decode_viser(html: str) -> dict:
    import msgspec
    import zstandard

    m = re.search(r'window\.__VISER_EMBED_DATA__="([A-Za-z0-9+/=]+)"', html)
    assert m, "no embedded scene"
    raw = base64.b64decode(m.group(1))
    inner = zstandard.ZstdDecompressor().decompress(
        raw[8:], max_output_size=int.from_bytes(raw[:8], "little")
    )
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8 : 8 + n])


def _names(payload: dict) -> list[str | None]:
    """The scene-node name of every recorded message (None for messages without one)."""
    out: list[str | None] = []
    for _t, msg in payload["messages"]:
        name = msg.get("name") or (msg.get("props") or {}).get("name")
        out.append(name if isinstance(name, str) else None)
    return out


def test_steady_html_holds_the_scene(steady):
    html = export_files(steady, ("html",))["scene.html"].decode()
    payload = _decode_viser(html)
    names = set(_names(payload))
    assert {"/patch/bound", "/road/plane", "/patch/edges/sliding"} <= names
    assert any(n and n.startswith("/patch/surface_") for n in names)  # the surface's colour bands


def test_transient_html_plays_back_every_frame(transient):
    """Every frame of the page shows its own surface: the one-colour bands of the frame's
    surface (a GLB would be hidden while the browser parses each new one), sent at the frame's
    time, and at no time a frame without a surface."""
    html = export_files(transient, ("html",))["playback.html"].decode()
    payload = _decode_viser(html)
    n = len(playback.frame_distances(transient.run))
    assert n > 10
    assert payload["durationSeconds"] == pytest.approx(n * playback.FRAME_DT)
    msgs = [(t, msg, name) for (t, msg), name in zip(payload["messages"], _names(payload))]
    band = [(t, msg, name) for t, msg, name in msgs if name and name.startswith("/patch/surface")]
    assert not [1 for _, msg, _ in band if msg["type"] == "GlbMessage"]
    scenes = [sc for _, _, sc in playback.frames(transient.run, transient.display)]
    most = playback.PLAYBACK_COLOUR_BANDS
    expected = [
        {nm for nm, _ in colour_bands("/patch/surface", sc.meshes["/patch/surface"], most)} for sc in scenes
    ]
    frame_t = np.arange(n) * playback.FRAME_DT
    live: set[str] = set()
    changed = 0
    for k in range(n):
        these = [(msg, name) for t, msg, name in band if abs(t - frame_t[k]) < 1e-9]
        for msg, name in these:
            if msg["type"] == "MeshMessage":
                live.add(name)
            elif msg["type"] == "RemoveSceneNodeMessage":
                live.discard(name)
        changed += bool(these)
        assert live == expected[k], f"frame {k}: the bands shown are not the frame's"
    assert changed > 10  # the surface changes along the run
    assert all(any(abs(t - ft) < 1e-9 for ft in frame_t) for t, _, _ in band)  # only at frame times


def test_gif_has_frames_and_mp4_skips_without_ffmpeg(transient, monkeypatch):
    from PIL import Image

    monkeypatch.setattr(playback.shutil, "which", lambda name: None)
    files = export_files(transient, ("gif", "mp4"), size=(320, 240))
    gif = Image.open(io.BytesIO(files["playback.gif"]))
    assert gif.format == "GIF" and gif.n_frames > 10 and gif.size == (320, 240)
    manifest = json.loads(files["manifest.json"])
    assert "playback.mp4" not in files and any("ffmpeg" in s for s in manifest["skipped"])


# ------------------------------------------------------------------------------ options, folder
def test_formats_and_sizes_are_checked():
    assert items_for_formats(["png", "json"]) == ("view_png", "plots_png", "scenario_json", "result_json")
    with pytest.raises(ValueError, match="format 'jpg' is not known"):
        items_for_formats(["png", "jpg"])
    with pytest.raises(ValueError, match="out of range"):
        bundle.check_size(10, 100)


def test_export_folder_is_next_to_the_presets_and_never_left(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    p = common.write_to_export_dir("../../etc/passwd", b"x")
    assert p.parent == (tmp_path / "home" / "exports").resolve() and p.read_bytes() == b"x"
    q = common.write_to_export_dir("../../etc/passwd", b"y")
    assert q != p and q.parent == p.parent  # no overwrite
    assert re.fullmatch(
        r"Fig_3_1_shear_stress[\w-]*_\d{8}-\d{6}", common.export_stem("Fig. 3.1: shear stress")
    )


def test_view_png_has_an_opaque_background():
    import io

    from matplotlib import image as mpimg

    img = np.zeros((4, 6, 4), dtype=np.uint8)  # a transparent render ...
    img[1:3, 2:4] = (200, 40, 10, 255)  # ... with an opaque patch
    img[0, 0] = (0, 0, 255, 128)  # and a half-transparent pixel

    def decode(data: bytes) -> np.ndarray:
        out = mpimg.imread(io.BytesIO(data), format="png")
        return np.rint(out * 255).astype(int)

    white = decode(common.png_bytes(img))
    assert np.all(white[..., 3] == 255) if white.shape[2] == 4 else True
    assert tuple(white[3, 5, :3]) == (255, 255, 255)  # transparent → white
    assert tuple(white[1, 2, :3]) == (200, 40, 10)  # opaque pixels unchanged
    assert tuple(white[0, 0, :3]) == (127, 127, 255)  # alpha 128/255 over white
    grey = decode(common.png_bytes(img, background=(30, 60, 90)))
    assert tuple(grey[3, 5, :3]) == (30, 60, 90)
    kept = decode(common.png_bytes(img, background=None))
    assert kept.shape[2] == 4 and kept[3, 5, 3] == 0 and kept[0, 0, 3] == 128
    rgb = decode(common.png_bytes(np.full((2, 2, 3), 7, dtype=np.uint8)))
    assert np.all(rgb[..., :3] == 7)
    for bad in ((256, 0, 0), (1, 2), (0.5, 0, 0)):
        with pytest.raises(ValueError, match="background"):
            common.png_bytes(img, background=bad)


def test_exported_gough_and_lateral_curves_are_smooth():
    """Between two exported points the drawn chord stays within 1/1000 of the axis range of the
    true curve (a much finer sweep): sub-pixel in the exported PNG, no visible polygon."""
    from patchviz import solve, sweeps
    from patchviz.export import plots as ep
    from patchviz.scenario import default_scenario
    from patchviz.viz.viewplan import EXPORT, plan_view, plot_data

    scn = default_scenario()
    data = plot_data(plan_view(scn, solve(scn)), EXPORT)
    pscn = scn.with_solve(grid=list(EXPORT.grid))
    for key in ("gough", "lateral_Mz", "lateral_Fy"):
        pd = data[key]
        series = [i for i in range(len(pd.ys)) if i != pd.marker_series_index]
        longitudinal = [float(pd.labels[i].split("=")[1]) for i in series]
        fine = dict(
            zip(("lateral_Fy", "lateral_Mz", "gough"), sweeps.lateral_curves(pscn, longitudinal, n=2561))
        )
        yr = pd.y_range[1] - pd.y_range[0]
        for i, c in zip(series, fine[key].curves):
            x, y = ep._series_points(pd, i)
            order = np.argsort(x)
            x, y = x[order], y[order]
            assert x.size >= 4 * 80, f"{key}: {pd.labels[i]} has only {x.size} points"
            fx, fy = np.asarray(c.x), np.asarray(c.y)
            inside = (fx >= x[0]) & (fx <= x[-1])
            err = np.abs(np.interp(fx[inside], x, y) - fy[inside]) / yr
            assert err.max() < 1e-3, f"{key}, {pd.labels[i]}: chord error {err.max():.2%} of the axis"
