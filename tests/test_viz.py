"""The pure scene and plot builders of patchviz.viz (no viser)."""

from __future__ import annotations

import ast
import io
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from patchviz.core import closed
from patchviz.core.grid import make_grid
from patchviz.core.params import table_6_1
from patchviz.core.steady import solve_numerical
from patchviz.sweeps import Curve, CurveFamily
from patchviz.viz import (
    DisplayOptions,
    LinesItem,
    MeshItem,
    auto_height_scale,
    auto_magnification,
    build_patch_scene,
    build_static_scene,
    colors,
    make_plot_data,
    scene_to_trimesh,
    uplot_kwargs,
)

VIZ = pathlib.Path(__file__).resolve().parents[1] / "patchviz" / "viz"
N_XI, N_ETA = 30, 8


def _closed(params, sx, sy, ph):
    return closed.closed_form(params, sx, sy, ph, grid=make_grid(params, N_XI, N_ETA))


@pytest.fixture(scope="module")
def results():
    return {
        "rectangle": _closed(table_6_1(), 0.0, 0.1, 0.0),
        "ellipse": _closed(table_6_1("elliptical"), 0.05, 0.1, 0.0),
        "thin": solve_numerical(table_6_1(thin=True), 0.0, 0.1, 0.0, n_xi=N_XI, n_eta=N_ETA),
        "mu_inf": _closed(table_6_1(mu=math.inf), 0.05, 0.1, 0.0),
        "full_sliding": _closed(table_6_1(), 0.3, 0.6, 0.0),
        "pure_spin": solve_numerical(table_6_1(), 0.0, 0.0, 8.0, n_xi=N_XI, n_eta=N_ETA),
        "thin_spin": _closed(table_6_1(thin=True), 0.0, 0.0, 8.0),
        "combined": solve_numerical(table_6_1(), 0.05, 0.1, 2.0, n_xi=N_XI, n_eta=N_ETA),
    }


ALL = ("rectangle", "ellipse", "thin", "mu_inf", "full_sliding", "pure_spin", "thin_spin", "combined")


def _check_scene_arrays(scene):
    for name, m in scene.meshes.items():
        assert m.vertices.dtype == np.float32 and m.vertices.shape[1] == 3, name
        assert m.faces.dtype == np.uint32 and m.faces.shape[1] == 3, name
        assert np.all(np.isfinite(m.vertices)), name
        assert m.faces.size == 0 or int(m.faces.max()) < len(m.vertices), name
        if m.vertex_colors is not None:
            assert m.vertex_colors.dtype == np.uint8 and m.vertex_colors.shape == (len(m.vertices), 4)
        else:
            assert m.color is not None and len(m.color) == 3
        assert 0.0 <= m.opacity <= 1.0
    for name, ln in scene.lines.items():
        assert ln.points.dtype == np.float32 and ln.points.ndim == 3 and ln.points.shape[1:] == (2, 3), name
        assert ln.colors.dtype == np.uint8 and ln.colors.shape == ln.points.shape, name
        assert len(ln.points) > 0 and np.all(np.isfinite(ln.points)), name
        assert ln.thickness > 0
    for name, lab in scene.labels.items():
        assert lab.position.shape == (3,) and np.all(np.isfinite(lab.position)), name
        assert isinstance(lab.text, str) and lab.text
    for v in scene.info.values():
        if isinstance(v, float):
            assert math.isfinite(v)
    for label, hexc in scene.legend:
        assert isinstance(label, str) and len(hexc) == 7 and hexc.startswith("#")


# ---------------------------------------------------------------------- patch scene
@pytest.mark.parametrize("case", ALL)
@pytest.mark.parametrize("quantity", ["qt", "qx", "qy"])
def test_patch_scene_counts_dtypes_and_finiteness(results, case, quantity):
    r = results[case]
    scene = build_patch_scene(r, DisplayOptions(quantity=quantity, show_pressure=True))
    _check_scene_arrays(scene)
    n_rows, n = r.fields.x.shape
    for name in ("/patch/surface", "/patch/pressure") + (
        ("/patch/bound",) if math.isfinite(r.params.mu) else ()
    ):
        m = scene.meshes[name]
        assert m.vertices.shape == ((n_rows + 2) * n, 3)
        assert m.faces.shape == (2 * (n_rows + 1) * (n - 1), 3)
    assert ("/patch/bound" in scene.meshes) == math.isfinite(r.params.mu)
    cb = scene.colorbar
    assert cb.image.dtype == np.uint8 and cb.image.ndim == 3 and cb.image.shape[2] == 4
    assert math.isfinite(cb.vmin) and math.isfinite(cb.vmax) and cb.vmin < cb.vmax
    assert all(cb.vmin - 1e-9 <= t <= cb.vmax + 1e-9 for t, _ in cb.ticks)
    if quantity != "qt":
        assert cb.vmin == -cb.vmax


def test_surface_normals_point_up(results):
    m = build_patch_scene(results["rectangle"]).meshes["/patch/surface"]
    v = m.vertices.astype(float)
    v[:, 2] = 0.0
    f = m.faces
    nz = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])[:, 2]
    assert np.all(nz > 0)


@pytest.mark.parametrize("case", ["rectangle", "ellipse", "thin", "pure_spin", "mu_inf"])
@pytest.mark.parametrize("quantity", ["qt", "qx", "qy"])
def test_surface_height_is_value_times_height_scale_and_xy_mapped(results, case, quantity):
    r = results[case]
    opts = DisplayOptions(quantity=quantity)
    scene = build_patch_scene(r, opts)
    hs = scene.info["height_scale"]
    f = r.fields
    val = {"qt": f.qt, "qx": f.qx, "qy": f.qy}[quantity]
    assert hs == pytest.approx(auto_height_scale(r.params, opts, float(np.abs(val).max())))
    if case == "mu_inf":  # no bound: the tallest stress stands at 0.6 a at most
        assert float(np.abs(val).max()) * hs <= 0.6 * r.params.a * (1 + 1e-9)
    n_rows, n = f.x.shape
    v = scene.meshes["/patch/surface"].vertices.reshape(n_rows + 2, n, 3).astype(float)
    inner = v[1:-1]
    np.testing.assert_allclose(inner[..., 2], val * hs, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(inner[..., 0], f.x, atol=1e-7)
    np.testing.assert_allclose(inner[..., 1], -f.y, atol=1e-7)  # scene Y = −y


def test_explicit_height_scale_is_used(results):
    r = results["rectangle"]
    scene = build_patch_scene(r, DisplayOptions(height_scale=2e-7))
    assert scene.info["height_scale"] == 2e-7
    z = scene.meshes["/patch/surface"].vertices[1:-1].astype(float)
    assert z[:, 2].max() == pytest.approx(float(r.fields.qt.max()) * 2e-7, rel=1e-5)


def test_auto_height_scale_maps_reference_to_0p6a():
    p = table_6_1()
    assert auto_height_scale(p, DisplayOptions(show_bound=False)) * p.mu * p.qz_star == pytest.approx(
        0.6 * p.a
    )
    assert auto_height_scale(p, DisplayOptions(show_bound=True)) * 1.5 * p.mu * p.qz_star == pytest.approx(
        0.6 * p.a
    )
    pinf = table_6_1(mu=math.inf)
    assert math.isfinite(auto_height_scale(pinf, DisplayOptions()))


@pytest.mark.parametrize("case", ["rectangle", "ellipse", "thin"])
def test_padding_rows_reach_the_outline(results, case):
    r = results[case]
    p = r.params
    scene = build_patch_scene(r, DisplayOptions(quantity="qt"))
    n_rows, n = r.fields.x.shape
    v = scene.meshes["/patch/surface"].vertices.reshape(n_rows + 2, n, 3).astype(float)
    np.testing.assert_allclose(v[0, :, 1], p.b, atol=1e-7)  # η = −b ↦ Y = +b
    np.testing.assert_allclose(v[-1, :, 1], -p.b, atol=1e-7)
    hs = scene.info["height_scale"]
    if p.shape == "elliptical":
        np.testing.assert_allclose(v[[0, -1], :, 0], 0.0, atol=1e-7)
        np.testing.assert_allclose(v[[0, -1], :, 2], 0.0, atol=1e-9)
    else:  # copies of the nearest row (thin tyre: the single row extruded across the width)
        np.testing.assert_allclose(v[0, :, 0], r.fields.x[0], atol=1e-7)
        np.testing.assert_allclose(v[-1, :, 0], r.fields.x[-1], atol=1e-7)
        np.testing.assert_allclose(v[0, :, 2], r.fields.qt[0] * hs, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(v[-1, :, 2], r.fields.qt[-1] * hs, rtol=1e-5, atol=1e-7)
    if p.thin:
        assert n_rows == 1 and v.shape[0] == 3


@pytest.mark.parametrize("case", ["rectangle", "ellipse", "pure_spin", "combined"])
@pytest.mark.parametrize("quantity", ["qt", "qx", "qy"])
def test_vertex_colours_separate_adhesion_and_sliding(results, case, quantity):
    r = results[case]
    scene = build_patch_scene(r, DisplayOptions(quantity=quantity))
    n_rows, n = r.fields.x.shape
    vc = scene.meshes["/patch/surface"].vertex_colors.reshape(n_rows + 2, n, 4)[1:-1].astype(int)
    adh = r.fields.adhesion
    assert adh.any() and (~adh).any()
    # adhesion: blue hue (B > R); sliding: orange hue (R > B), at every value
    assert np.all(vc[adh][:, 2] > vc[adh][:, 0])
    assert np.all(vc[~adh][:, 0] > vc[~adh][:, 2])
    colours_adh = {tuple(c) for c in vc[adh]}
    colours_sl = {tuple(c) for c in vc[~adh]}
    assert not colours_adh & colours_sl


def test_bristle_tips_are_root_plus_m_u_with_y_flipped(results):
    r = results["combined"]
    for stride in (1, 2, 3):
        scene = build_patch_scene(r, DisplayOptions(bristle_stride=stride))
        m = scene.info["magnification"]
        assert m == pytest.approx(auto_magnification(r))
        f = r.fields
        sl = (slice(None, None, stride), slice(None, None, stride))
        seg = scene.lines["/patch/bristles"].points.astype(float)
        assert len(seg) == f.x[sl].size
        root, tip = seg[:, 0], seg[:, 1]
        np.testing.assert_allclose(root[:, 0], f.x[sl].ravel(), atol=1e-7)
        np.testing.assert_allclose(root[:, 1], -f.y[sl].ravel(), atol=1e-7)
        np.testing.assert_allclose(tip[:, 0] - root[:, 0], m * f.ux[sl].ravel(), atol=1e-6)
        np.testing.assert_allclose(tip[:, 1] - root[:, 1], -m * f.uy[sl].ravel(), atol=1e-6)
        assert np.all(root[:, 2] > 0) and np.allclose(tip[:, 2], root[:, 2])
        cols = scene.lines["/patch/bristles"].colors[:, 0]
        adh = f.adhesion[sl].ravel()
        assert np.all(cols[adh] == colors.ADHESION_EDGE) and np.all(cols[~adh] == colors.SLIDING_EDGE)


def test_auto_magnification_draws_largest_deflection_as_quarter_a(results):
    r = results["rectangle"]
    m = auto_magnification(r)
    assert m * float(np.hypot(r.fields.ux, r.fields.uy).max()) == pytest.approx(0.25 * r.params.a)
    scene = build_patch_scene(r, DisplayOptions(bristle_magnification=120.0))
    assert scene.info["magnification"] == 120.0


@pytest.mark.parametrize("case", ALL)
def test_edges_lie_on_the_result_polylines(results, case):
    r = results[case]
    scene = build_patch_scene(r)
    kinds = {e.kind for e in r.edges}
    for kind in ("sliding", "adhesion", "leading", "trailing"):
        name = f"/patch/edges/{kind}"
        assert (name in scene.lines) == (kind in kinds), name
        if name not in scene.lines:
            continue
        pts = np.concatenate([e.points for e in r.edges if e.kind == kind])
        seg = scene.lines[name].points.reshape(-1, 3).astype(float)
        book = np.column_stack([seg[:, 0], -seg[:, 1]])
        single = all(len(e.points) == 1 for e in r.edges if e.kind == kind)
        for q in book:
            d = np.abs(pts - q)
            if single:  # a one-row edge drawn across its strip: x on the polyline
                assert d[:, 0].min() < 1e-6
            else:
                assert np.min(d.max(axis=1)) < 1e-6
        assert np.all(seg[:, 2] > -1.0)  # finite, drawn at the surface


def test_force_arrow_points_along_fx_minus_fy(results):
    for case in ("rectangle", "combined", "ellipse", "full_sliding"):
        r = results[case]
        scene = build_patch_scene(r)
        shaft = scene.lines["/patch/force"].points[0].astype(float)
        np.testing.assert_allclose(shaft[0, :2], 0.0, atol=1e-9)
        d = shaft[1, :2] - shaft[0, :2]
        Fx, Fy = float(r.Fx), float(r.Fy)
        want = np.array([Fx, -Fy])
        assert np.dot(d, want) / (np.linalg.norm(d) * np.linalg.norm(want)) == pytest.approx(1.0, abs=1e-6)
        p = r.params
        assert np.linalg.norm(d) == pytest.approx(1.2 * p.a * math.hypot(Fx, Fy) / (p.mu * p.Fz), rel=1e-5)
        assert "/patch/labels/force" in scene.labels and "N" in scene.labels["/patch/labels/force"].text


def _arc_turn(scene):
    pts = scene.lines["/patch/moment"].points.astype(float)
    n_arc = len(pts) - 2  # the last two segments are the arrowhead
    arc = pts[:n_arc]
    return float(np.sum(arc[:, 0, 0] * arc[:, 1, 1] - arc[:, 0, 1] * arc[:, 1, 0]))  # z of Σ p_i × p_i+1


def test_moment_sense_flips_with_the_sign_of_mz():
    p = table_6_1()
    neg = _closed(p, 0.0, 0.1, 0.0)  # Mz < 0
    pos = _closed(p, 0.0, -0.1, 0.0)  # Mz > 0
    assert float(neg.Mz) < 0 < float(pos.Mz)
    s_neg, s_pos = build_patch_scene(neg), build_patch_scene(pos)
    # Mz > 0 turns x towards y about z down: clockwise seen from above (scene +Z)
    assert _arc_turn(s_pos) < 0 and s_pos.info["moment_sense"] == "clockwise"
    assert _arc_turn(s_neg) > 0 and s_neg.info["moment_sense"] == "counterclockwise"
    assert "N·m" in s_pos.labels["/patch/labels/moment"].text


def test_moment_extent_grows_with_mz():
    p = table_6_1()
    small = build_patch_scene(_closed(p, 0.0, 0.02, 0.0))
    big = build_patch_scene(_closed(p, 0.0, 0.1, 0.0))

    def extent(scene):
        arc = scene.lines["/patch/moment"].points[:-2].astype(float)
        a0, a1 = np.arctan2(arc[0, 0, 1], arc[0, 0, 0]), np.arctan2(arc[-1, 1, 1], arc[-1, 1, 0])
        return abs(a1 - a0)

    r_small, r_big = small.info, big.info
    assert r_small["moment_scale"] == r_big["moment_scale"]
    mz_small = float(_closed(p, 0.0, 0.02, 0.0).Mz)
    mz_big = float(_closed(p, 0.0, 0.1, 0.0).Mz)
    assert extent(small) / extent(big) == pytest.approx(abs(mz_small / mz_big), rel=1e-4)


def test_items_switched_off_or_empty_are_omitted(results):
    r = results["rectangle"]
    s = build_patch_scene(
        r,
        DisplayOptions(
            show_bound=False, show_bristles=False, show_edges=False, show_vectors=False, show_wheel=False
        ),
    )
    assert set(s.meshes) == {"/patch/surface"}
    assert s.lines == {} and s.labels == {}
    assert s.info["moment_sense"] == "counterclockwise"  # the physics, drawn or not (Mz < 0)
    assert "/patch/bound" not in build_patch_scene(results["mu_inf"]).meshes
    assert "/patch/pressure" not in build_patch_scene(r).meshes
    assert "/patch/pressure" in build_patch_scene(r, DisplayOptions(show_pressure=True)).meshes
    full = build_patch_scene(results["full_sliding"])  # Mz = 0 there
    assert "/patch/moment" not in full.lines and "/patch/labels/moment" not in full.labels
    assert full.info["moment_sense"] == "none"
    pure_x = build_patch_scene(_closed(table_6_1(), 0.0, 0.0, 0.0))  # no slip: nothing to point
    assert "/patch/force" not in pure_x.lines and "/patch/moment" not in pure_x.lines


def test_patch_scene_rejects_batches_and_fieldless_results():
    p = table_6_1()
    batch = solve_numerical(p, 0.0, np.array([0.05, 0.1]), 0.0, n_xi=10, n_eta=4, fields=True)
    with pytest.raises(ValueError, match="one operating point"):
        build_patch_scene(batch)
    with pytest.raises(ValueError, match="no fields"):
        build_patch_scene(closed.closed_form(p, 0.0, 0.1, 0.0))


@pytest.mark.parametrize(
    "field, value",
    [
        ("quantity", "qz"),
        ("show_bound", 1),
        ("show_edges", "yes"),
        ("bristle_magnification", 0.0),
        ("bristle_magnification", math.inf),
        ("bristle_stride", 0),
        ("bristle_stride", 1.5),
        ("height_scale", -1.0),
        ("height_scale", math.nan),
        ("surface_opacity", 0.0),
        ("surface_opacity", 1.5),
    ],
)
def test_display_options_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field) as exc:
        DisplayOptions(**{field: value})
    assert "valid" in str(exc.value)


def test_items_reject_non_finite_arrays():
    with pytest.raises(ValueError, match="non-finite"):
        MeshItem(np.array([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]), color=(1, 2, 3))
    with pytest.raises(ValueError, match="index"):
        MeshItem(np.zeros((3, 3)), np.array([[0, 1, 3]]), color=(1, 2, 3))
    with pytest.raises(ValueError, match="non-finite"):
        LinesItem(np.full((1, 2, 3), np.inf), np.zeros((1, 2, 3)))


# ---------------------------------------------------------------------- static scene
@pytest.mark.parametrize(
    "shape, thin", [("rectangular", False), ("elliptical", False), ("rectangular", True)]
)
def test_static_scene(shape, thin):
    p = table_6_1(shape, thin=thin) if thin else table_6_1(shape)
    s = build_static_scene(p, DisplayOptions())
    _check_scene_arrays(s)
    plane = s.meshes["/road/plane"]
    assert plane.vertices.shape == (4, 3) and plane.faces.shape == (2, 3)
    assert np.all(plane.vertices[:, 2] < 0)
    assert plane.vertices[:, 0].max() > p.a and plane.vertices[:, 1].max() > p.b
    v = plane.vertices.astype(float)
    nz = np.cross(v[plane.faces[:, 1]] - v[plane.faces[:, 0]], v[plane.faces[:, 2]] - v[plane.faces[:, 0]])[
        :, 2
    ]
    assert np.all(nz > 0)
    out = s.lines["/road/outline"].points.reshape(-1, 3).astype(float)
    if shape == "elliptical":
        np.testing.assert_allclose((out[:, 0] / p.a) ** 2 + (out[:, 1] / p.b) ** 2, 1.0, atol=1e-5)
    else:
        assert np.all(
            np.isclose(np.abs(out[:, 0]), p.a, atol=1e-7) | np.isclose(np.abs(out[:, 1]), p.b, atol=1e-7)
        )
    # axes: x forward ↦ +X, y right ↦ −Y, z down ↦ −Z (first segment of each arrow is its shaft)
    ax = s.lines["/road/axes"]
    shafts = {}
    for col, key in ((colors.AXIS_X, "x"), (colors.AXIS_Y, "y"), (colors.AXIS_Z, "z")):
        sel = np.all(ax.colors[:, 0] == col, axis=1)
        seg = ax.points[sel][0].astype(float)
        shafts[key] = (seg[1] - seg[0]) / np.linalg.norm(seg[1] - seg[0])
    np.testing.assert_allclose(shafts["x"], [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(shafts["y"], [0, -1, 0], atol=1e-6)
    np.testing.assert_allclose(shafts["z"], [0, 0, -1], atol=1e-6)
    assert {s.labels[f"/road/labels/{k}"].text for k in "xyz"} == {"x", "y", "z"}
    # scale bar: 0.05 m with ticks every 0.01 m for a = 0.075 m
    assert s.labels["/road/labels/scale"].text == "0.05 m"
    sb = s.lines["/road/scale"].points.astype(float)
    assert np.ptp(sb[0, :, 0]) == pytest.approx(0.05, abs=1e-7)
    ticks = np.sort(sb[1:, 0, 0])
    np.testing.assert_allclose(np.diff(ticks), 0.01, atol=1e-7)
    assert s.info["scale_tick"] == pytest.approx(0.01)


def test_scale_bar_length_rules():
    from patchviz.viz.scene import scale_bar_length

    assert scale_bar_length(0.075) == (0.05, 0.01)
    assert scale_bar_length(0.12) == (0.1, 0.02)
    assert scale_bar_length(0.03) == (0.02, 0.005)


# ---------------------------------------------------------------------- colours
@pytest.mark.parametrize("name", colors.SEQUENTIAL_INCREASING + colors.SEQUENTIAL_DECREASING)
def test_sequential_maps_are_monotone_in_lightness(name):
    rgb = colors.cmap(name, np.linspace(0, 1, 101))
    assert rgb.dtype == np.uint8 and rgb.shape == (101, 3)
    d = np.diff(colors.lightness(rgb))
    if name in colors.SEQUENTIAL_INCREASING:
        assert np.all(d >= -1e-9) and colors.lightness(rgb)[-1] > colors.lightness(rgb)[0] + 40
    else:
        assert np.all(d <= 1e-9) and colors.lightness(rgb)[0] > colors.lightness(rgb)[-1] + 40


@pytest.mark.parametrize("name", colors.DIVERGING)
def test_diverging_maps_are_monotone_on_each_half(name):
    t = np.linspace(0, 1, 101)
    L = colors.lightness(colors.cmap(name, t))
    lo, hi = np.diff(L[:51]), np.diff(L[50:])
    if name == "signed":  # light in the middle
        assert np.all(lo >= -1e-9) and np.all(hi <= 1e-9)
    else:  # mirrored region maps: light in the middle as well
        assert np.all(lo >= -1e-9) and np.all(hi <= 1e-9)


def test_cmap_clips_and_rejects_unknown_names():
    assert np.array_equal(colors.cmap("viridis", -1.0), colors.cmap("viridis", 0.0))
    assert np.array_equal(colors.cmap("viridis", np.nan), colors.cmap("viridis", 0.0))
    assert colors.cmap("sliding", np.zeros((2, 3))).shape == (2, 3, 3)
    with pytest.raises(ValueError, match="colour map"):
        colors.cmap("jet", 0.5)


def test_region_colors():
    v = np.linspace(0, 3e5, 50)
    a = colors.region_colors(v, True, 0.0, 3e5)
    s = colors.region_colors(v, False, 0.0, 3e5)
    assert a.dtype == np.uint8 and a.shape == (50, 4) and np.all(a[:, 3] == 255)
    assert np.all(np.any(a[:, :3] != s[:, :3], axis=1))
    # colour-blind safety: the two regions differ clearly (blue vs orange) at every value
    assert np.all(a[:, 2].astype(int) - a[:, 0] > 20) and np.all(s[:, 0].astype(int) - s[:, 2] > 20)
    sg = colors.region_colors(np.array([-1e5, 1e5, 0.0]), True, -3e5, 3e5, signed=True)
    assert np.array_equal(sg[0], sg[1])  # |v| in lightness, the sign by the height
    assert colors.lightness(sg[2, :3]) > colors.lightness(sg[0, :3])
    assert colors.region_colors([np.nan], [True], 0.0, 1.0).shape == (1, 4)


def test_colorbar_image():
    img = colors.colorbar_image(["adhesion", "sliding"], width=64, height=24)
    assert img.shape == (24, 64, 4) and img.dtype == np.uint8
    assert np.array_equal(img[0, :, :3], colors.cmap("adhesion", np.linspace(0, 1, 64)))
    assert np.array_equal(img[-1, :, :3], colors.cmap("sliding", np.linspace(0, 1, 64)))
    with pytest.raises(ValueError):
        colors.colorbar_image([], 64, 24)


def test_nice_ticks():
    assert colors.nice_ticks(0.0, 3e5) == [0.0, 1e5, 2e5, 3e5]
    assert colors.nice_ticks(0.0, 1.0, 5) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert colors.nice_ticks(-3e5, 3e5, 5) == [-2e5, 0.0, 2e5]
    for lo, hi in ((-3.3, 7.1), (0.001, 0.0047), (12.0, 12.5), (5.0, -5.0)):
        t = colors.nice_ticks(lo, hi, 5)
        assert len(t) >= 2
        assert all(min(lo, hi) - 1e-12 <= v <= max(lo, hi) + 1e-12 for v in t)
        assert np.allclose(np.diff(t), t[1] - t[0])
    assert colors.nice_ticks(2.0, 2.0) == [2.0]
    with pytest.raises(ValueError):
        colors.nice_ticks(0.0, math.inf)


def test_format_stress():
    assert colors.format_stress(123456.0) == "123 kPa"
    assert colors.format_stress(0.0) == "0 Pa"
    assert colors.format_stress(12.0) == "12 Pa"
    assert colors.format_stress(1.5e6) == "1.5 MPa"
    assert colors.format_stress(999_999.0) == "1 MPa"
    assert colors.format_stress(-2500.0) == "-2.5 kPa"
    assert colors.format_stress(0.0, unit="kPa") == "0 kPa"
    assert colors.format_stress(50_000.0, unit="kPa") == "50 kPa"


def test_palette_constants():
    for name in ("SLIDING_EDGE", "ADHESION_EDGE", "LEADING_EDGE", "TRAILING_EDGE", "FORCE", "MOMENT"):
        rgb = getattr(colors, name)
        assert len(rgb) == 3 and all(0 <= v <= 255 for v in rgb)
        assert getattr(colors, name + "_HEX") == "#{:02x}{:02x}{:02x}".format(*rgb)
    assert colors.SLIDING_EDGE != colors.ADHESION_EDGE


# ---------------------------------------------------------------------- plots
def _family(*curves, name="t"):
    return CurveFamily(name, "Test", "Fig. 0", tuple(curves))


def _series_of(pd, label):
    return pd.ys[pd.labels.index(label)]


def test_make_plot_data_union_exact_points_gaps_and_marker():
    # c1 runs with decreasing x: sorted ascending, still one series
    c1 = Curve(
        "sigma_y", "Fy", np.array([0.3, 0.1, 0.0, -0.2]), np.array([3.0, 1.0, 0.0, -2.0]), {"sigma_x": 0.0}
    )
    c2 = Curve("sigma_y", "Fy", np.linspace(-0.1, 0.5, 7), np.linspace(-0.1, 0.5, 7) ** 2, {"sigma_x": 0.1})
    pd = make_plot_data(_family(c1, c2), marker=(0.123, 1.5))
    assert np.all(np.diff(pd.x) > 0)
    assert set(np.round(np.concatenate([c1.x, c2.x]), 12)) <= set(np.round(pd.x, 12))
    assert 0.123 in pd.x
    assert pd.labels == ("σx = 0", "σx = 0.1", "operating point")
    assert pd.marker_series_index == 2 and pd.colors[2] == colors.MARKER_HEX
    for c, y in zip((c1, c2), pd.ys[:2]):
        assert y.shape == pd.x.shape
        for xv, yv in zip(c.x, c.y):
            assert y[np.searchsorted(pd.x, xv)] == yv  # exact
        inside = (pd.x >= c.x.min()) & (pd.x <= c.x.max())
        assert np.all(np.isfinite(y[inside])) and np.all(np.isnan(y[~inside]))
    m = pd.ys[2]
    assert np.sum(np.isfinite(m)) == 1 and m[np.searchsorted(pd.x, 0.123)] == 1.5
    lo, hi = pd.x_range
    assert lo < pd.x.min() and hi > pd.x.max()
    fin = np.concatenate([y[np.isfinite(y)] for y in pd.ys])
    assert pd.y_range[0] < fin.min() and pd.y_range[1] > fin.max()
    assert all(math.isfinite(v) for v in pd.x_range + pd.y_range)
    assert pd.x_label == "σy (-)" and pd.y_label == "Fy (N)"


def test_make_plot_data_thins_but_keeps_end_points_and_marker():
    x = np.linspace(0.0, 1.0, 1001)
    c1 = Curve("sigma_x", "Fx", x, np.sin(x), {"sigma_y": 0.0})
    c2 = Curve(
        "sigma_x", "Fx", np.linspace(0.2, 0.7, 333), np.cos(np.linspace(0.2, 0.7, 333)), {"sigma_y": 0.1}
    )
    mx = float(x[517]) + 1e-7
    pd = make_plot_data(_family(c1, c2), marker=(mx, 0.5), max_points=100)
    assert len(pd.x) <= 100 + 5 and np.all(np.diff(pd.x) > 0)
    for v in (0.0, 1.0, 0.2, 0.7, mx):
        assert v in pd.x
    y2 = pd.ys[1]
    assert (
        np.isfinite(y2[pd.x == 0.2]).all()
        and np.isnan(y2[pd.x < 0.2]).all()
        and np.isnan(y2[pd.x > 0.7]).all()
    )
    assert np.sum(np.isfinite(pd.ys[-1])) == 1


def test_make_plot_data_splits_curves_not_single_valued_in_x():
    t = np.linspace(0, 2 * np.pi, 41)
    circle = Curve("Fx", "Fy", np.cos(t), np.sin(t), {"sigma_y": 0.1})
    pd = make_plot_data(_family(circle))
    assert pd.marker_series_index is None
    assert len(pd.ys) >= 2 and all("branch" in lab for lab in pd.labels)
    assert all(c == pd.colors[0] for c in pd.colors)
    # every original point is on one of the branches
    for xv, yv in zip(circle.x, circle.y):
        k = np.searchsorted(pd.x, xv)
        assert any(y[k] == yv for y in pd.ys)
    # plateau with repeated x (e.g. full sliding Fy = μFz, Mz = 0) stays one series
    x = np.array([0.0, 1.0, 2.0, 3.0, 3.0, 3.0])
    plateau = Curve("Fy", "Mz", x, np.array([0.0, -1.0, -0.5, 0.0, 0.0, 0.0]), {"sigma_x": 0.0})
    pd2 = make_plot_data(_family(plateau))
    assert len(pd2.ys) == 1 and pd2.labels == ("σx = 0",)


def test_make_plot_data_on_real_families():
    from patchviz import sweeps
    from patchviz.scenario import default_scenario

    scn = default_scenario()
    fams = [sweeps.friction_circle(scn, n=31), *sweeps.lateral_curves(scn, n=31)]
    for fam in fams:
        c = fam.curves[2]
        marker = (float(c.x[10]), float(c.y[10]))
        pd = make_plot_data(fam, marker=marker)
        assert np.all(np.diff(pd.x) > 0)
        assert pd.marker_series_index == len(pd.ys) - 1
        for y in pd.ys:
            assert y.dtype == np.float64 and y.shape == pd.x.shape


def test_make_plot_data_validation():
    c = Curve("sigma_x", "Fx", np.array([0.0, 1.0]), np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="marker"):
        make_plot_data(_family(c), marker=(np.nan, 0.0))
    with pytest.raises(ValueError, match="max_points"):
        make_plot_data(_family(c), max_points=1)
    with pytest.raises(ValueError, match="no curves"):
        make_plot_data(_family())


def _plain(obj):
    if isinstance(obj, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in obj.items())
    if isinstance(obj, (list, tuple)):
        return all(_plain(v) for v in obj)
    return isinstance(obj, (str, int, float, bool)) or obj is None


def test_uplot_kwargs_structure():
    c1 = Curve("sigma_y", "Fy", np.array([-0.1, 0.0, 0.1]), np.array([-1.0, 0.0, 1.0]), {"sigma_x": 0.0})
    pd = make_plot_data(_family(c1), marker=(0.05, 0.5))
    kw = uplot_kwargs(pd)
    assert set(kw) == {"data", "series", "scales", "axes", "title", "legend", "aspect", "padding"}
    assert kw["padding"][0] >= 8  # room above the top tick label (uPlot centres it on the tick)
    assert isinstance(kw["data"], tuple) and len(kw["data"]) == len(kw["series"]) == 3
    assert all(isinstance(a, np.ndarray) and a.dtype == np.float64 and a.ndim == 1 for a in kw["data"])
    assert kw["series"][0] == {"label": "σy (-)"}
    assert kw["series"][1] == {"label": "σx = 0", "stroke": pd.colors[0], "width": 2}
    mk = kw["series"][2]
    assert mk["label"] == "operating point" and mk["width"] == 0
    assert mk["points"]["show"] is True and mk["points"]["size"] == 9 and "fill" in mk["points"]
    sx, sy = kw["scales"]["x"], kw["scales"]["y"]
    assert sx["time"] is False and sx["auto"] is False and sy["auto"] is False
    assert sx["range"] == list(pd.x_range) and sy["range"] == list(pd.y_range)
    assert [a["label"] for a in kw["axes"]] == ["σy (-)", "Fy (N)"]
    assert (
        kw["legend"] == {"show": True, "live": False}
        and kw["aspect"] == 1.3
        and kw["title"] == "Test (Fig. 0)"
    )
    assert _plain({k: v for k, v in kw.items() if k != "data"})


# ---------------------------------------------------------------------- export and architecture
def test_scene_to_trimesh_round_trip(results):
    import trimesh

    scene = build_patch_scene(results["combined"], DisplayOptions(show_pressure=True))
    static = build_static_scene(results["combined"].params)
    for sd in (scene, static):
        ts = scene_to_trimesh(sd)
        assert set(ts.geometry) == set(sd.meshes) | set(sd.lines)
        for name, m in sd.meshes.items():
            g = ts.geometry[name]
            assert len(g.vertices) == len(m.vertices) and len(g.faces) == len(m.faces)
            vc = np.asarray(g.visual.vertex_colors)
            if m.vertex_colors is not None:
                assert np.array_equal(vc[:, :3], m.vertex_colors[:, :3])
            else:
                assert np.all(vc[:, :3] == m.color)
            assert np.all(vc[:, 3] == round(255 * m.opacity))
        for name, ln in sd.lines.items():
            g = ts.geometry[name]
            assert len(g.entities) == len(ln.points)
            assert np.array_equal(np.asarray(g.colors)[:, :3], ln.colors[:, 0])
        assert set(ts.metadata["labels"]) == set(sd.labels)
        glb = ts.export(file_type="glb")
        back = trimesh.load(io.BytesIO(glb), file_type="glb")
        for name, m in sd.meshes.items():
            assert len(back.geometry[name].vertices) == len(m.vertices)


def test_viz_never_imports_viser_and_trimesh_only_in_scene_to_trimesh():
    # trimesh: only inside scene_to_trimesh (or an `if TYPE_CHECKING:` block, never executed)
    for path in VIZ.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        allowed: set[int] = set()
        for node in ast.walk(tree):
            type_only = isinstance(node, ast.If) and ast.unparse(node.test) in (
                "TYPE_CHECKING",
                "typing.TYPE_CHECKING",
            )
            if (isinstance(node, ast.FunctionDef) and node.name == "scene_to_trimesh") or type_only:
                allowed |= {id(n) for n in ast.walk(node)}
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for n in names:
                assert not (n == "viser" or n.startswith("viser.")), f"{path.name} imports {n}"
                if n == "trimesh" or n.startswith("trimesh."):
                    assert id(node) in allowed, f"{path.name} imports {n} outside scene_to_trimesh"


def test_importing_viz_loads_neither_viser_nor_trimesh():
    code = (
        "import sys, patchviz.viz, patchviz.viz.scene, patchviz.viz.plots, patchviz.viz.colors; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('viser', 'trimesh')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
