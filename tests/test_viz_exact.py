"""Pure scene and plot builders for the exact theory (Ch. 5) and the wheel outline: trajectories,
cambering centre, domains P1, P2, P3, the wheel tilted by γ and turned by α, the classic/exact
overlay of the Gough plots. No server."""

from __future__ import annotations

import math

import numpy as np
import pytest

from patchviz import api
from patchviz.core import exact
from patchviz.scenario import scenario_from_dict
from patchviz.sweeps import Curve, CurveFamily
from patchviz.viz import colors
from patchviz.viz.plots import make_overlay_plot_data, make_plot_data, uplot_kwargs
from patchviz.viz.scene import (
    CAMBER_CENTRE_NEAR_FRAC,
    DisplayOptions,
    build_patch_scene,
    camber_given,
    camber_readout,
    scene_to_trimesh,
    wheel_frame,
)

A, B = 0.075, 0.05


def _scn(shape="rectangular", theory="exact", mu="inf", grid=(40, 16), **slip):
    slip = slip or {"sigma_x": 0.05, "sigma_y": 0.05, "phi_gamma": 3.0, "phi_psi": 0.333}
    return scenario_from_dict(
        {
            "schema_version": 1,
            "tyre": {"shape": shape, "a": A, "b": B, "Fz": 3000.0, "mu": mu, "C_sigma": 3.0e4},
            "slip": slip,
            "solve": {"theory": theory, "grid": list(grid)},
        }
    )


@pytest.fixture(scope="module")
def res():
    return {
        "rect": api.solve(_scn()),
        "ellipse": api.solve(_scn("elliptical")),
        "classic": api.solve(_scn(theory="classic")),
        "near": api.solve(_scn(sigma_x=0.0, sigma_y=0.05, phi_gamma=10.0, phi_psi=0.0)),
        "straight": api.solve(_scn(sigma_x=0.0, sigma_y=0.05, phi_gamma=0.0, phi_psi=2.0)),
        "limited": api.solve(_scn(mu=1.0, grid=(30, 10))),
    }


def _book(points: np.ndarray) -> np.ndarray:
    """Scene (X, Y, Z) → book (x, y, z) = (X, −Y, −Z)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return p * np.array([1.0, -1.0, -1.0])


def _all_finite(scene) -> None:
    for m in scene.meshes.values():
        assert np.all(np.isfinite(m.vertices))
    for ln in scene.lines.values():
        assert np.all(np.isfinite(ln.points))
    for lb in scene.labels.values():
        assert np.all(np.isfinite(lb.position))
    for k, v in scene.info.items():
        if isinstance(v, float):
            assert math.isfinite(v), k


def test_trajectories_inside_the_patch_on_circles_about_the_cambering_centre(res):
    r = res["rect"]
    s = build_patch_scene(r)
    _all_finite(s)
    tl = s.lines["/patch/trajectories"]
    pts = _book(tl.points)
    assert np.all(np.abs(pts[:, 0]) <= A * (1 + 1e-6)) and np.all(np.abs(pts[:, 1]) <= B * (1 + 1e-6))
    # circles about Cγ = (0, 1/ϕγ) (5.10), (5.15a): each polyline keeps its radius
    c = exact.cambering_centre(3.0)
    rad = np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]).reshape(-1, 2)
    assert np.allclose(rad[:, 0], rad[:, 1], rtol=1e-6)  # every segment: both ends on one circle
    assert np.ptp(rad) > 0.5 * B  # several circles across the patch
    assert ("bristle trajectories (5.15a)", colors.TRAJECTORY_HEX) in s.legend
    # lifted above the stress surface (not hidden by it), like the edges
    assert np.all(tl.points[..., 2] >= 0.0)
    # ϕγ = 0: straight trajectories along x
    st = _book(build_patch_scene(res["straight"]).lines["/patch/trajectories"].points)
    assert np.allclose(st[:, 1].reshape(-1, 2)[:, 0], st[:, 1].reshape(-1, 2)[:, 1])


def test_domains_only_for_the_exact_theory(res):
    s = build_patch_scene(res["rect"])
    names = {n for n in s.meshes if n.startswith("/patch/domains/")}
    assert names == {"/patch/domains/P1", "/patch/domains/P2", "/patch/domains/P3"}
    okabe = set(colors.OKABE_ITO.values())
    for k, n in enumerate(sorted(names), start=1):
        m = s.meshes[n]
        assert m.color == colors.DOMAINS[k] and m.color in okabe
        assert 0.0 < m.opacity < 1.0 and len(m.faces) > 0
    legend = dict(s.legend)
    for k in (1, 2, 3):
        assert any(t.startswith(f"domain P{k}") and c == colors.DOMAINS_HEX[k] for t, c in legend.items())
    # the labels sit at the domains: P2 along the side y = b sgn ϕγ (the band between C1 and C2,
    # symmetric in x: in through the front half of the side, out through its rear half), P3 by
    # the other side in the rear half (5.30b), (5.30c), (5.31b), (5.31c); P1 holds most of the patch
    lab = {k: _book(s.labels[f"/patch/labels/domains/P{k}"].position)[0] for k in (1, 2, 3)}
    assert s.labels["/patch/labels/domains/P2"].text == "P2"
    assert abs(lab[2][0]) < 0.2 * A and lab[2][1] > 0.5 * B
    assert lab[3][0] < 0 and lab[3][1] < -0.5 * B
    assert abs(lab[1][1]) < 0.5 * B
    area = {k: len(s.meshes[f"/patch/domains/P{k}"].faces) for k in (1, 2, 3)}
    assert area[1] > area[2] and area[1] > area[3]
    # the ellipse is one domain (5.39)-(5.43); the classic theory has none
    se = build_patch_scene(res["ellipse"])
    assert {n for n in se.meshes if n.startswith("/patch/domains/")} == {"/patch/domains/P1"}
    sc = build_patch_scene(res["classic"])
    assert not any(n.startswith("/patch/domains/") for n in sc.meshes)
    assert "/patch/trajectories" not in sc.lines and "/patch/camber_centre" not in sc.lines
    assert not any(t.startswith("domain") for t, _ in sc.legend)
    # limited friction (numerical route) keeps the domains
    sl = build_patch_scene(res["limited"])
    assert "/patch/domains/P2" in sl.meshes
    _all_finite(sl)


def test_cambering_centre_marker_near_arrow_far(res):
    far = build_patch_scene(res["rect"])  # 1/ϕγ = 0.333 m > 4 max(a, b): an arrow towards it
    assert 1 / 3.0 > CAMBER_CENTRE_NEAR_FRAC * max(A, B)
    assert far.labels["/patch/labels/camber_centre"].text == "Cγ at y = 0.333 m"
    arrow = _book(far.lines["/patch/camber_centre"].points)
    assert np.all(np.abs(arrow[:, 1]) > B) and np.all(arrow[:, 1] > 0)  # on the +y side, outside
    assert np.all(np.abs(arrow[:, 1]) < 1 / 3.0)
    near = build_patch_scene(res["near"])  # 1/ϕγ = 0.1 m: a marker at Cγ
    assert near.labels["/patch/labels/camber_centre"].text.startswith("Cγ (cambering centre")
    mk = _book(near.lines["/patch/camber_centre"].points)
    assert np.any(np.hypot(mk[:, 0], mk[:, 1] - 0.1) < 1e-3 * A + 0.08 * A)
    assert "/patch/camber_centre" not in build_patch_scene(res["straight"]).lines  # ϕγ = 0
    _all_finite(near)


@pytest.mark.parametrize("gamma, alpha_sy", [(0.0, 0.0), (0.3, 0.1), (-0.5, -0.2), (1.1, 0.05)])
def test_wheel_tilted_by_gamma_and_turned_by_alpha(res, gamma, alpha_sy):
    r = api.solve(_scn(theory="classic", sigma_x=0.0, sigma_y=alpha_sy, phi=0.0))
    s = build_patch_scene(r, camber=gamma)
    _all_finite(s)
    alpha = math.atan(alpha_sy)  # κy = σy/(1 − σx) = tan α (1.9), (1.12a)
    info = s.info
    assert info["wheel_gamma"] == pytest.approx(gamma) and info["wheel_alpha"] == pytest.approx(alpha)
    n = np.array(info["wheel_normal"])
    # the wheel plane's normal, book axes: (−sin α cos γ, cos α cos γ, sin γ); tilt from the
    # horizontal = γ, horizontal part turned by α
    expect_book = np.array(
        [-math.sin(alpha) * math.cos(gamma), math.cos(alpha) * math.cos(gamma), math.sin(gamma)]
    )
    assert np.allclose(_book(n)[0], expect_book, atol=1e-12)
    assert math.asin(abs(n[2])) == pytest.approx(abs(gamma), abs=1e-12)
    rim = s.lines["/patch/wheel/rim"].points.reshape(-1, 3).astype(float)
    centre = np.array(info["wheel_centre"])
    R = 0.3 * info["wheel_scale"]
    assert R == pytest.approx(min(0.3, 1.2 * A))
    assert np.allclose((rim - centre) @ n, 0.0, atol=1e-6)  # the rim lies in the wheel plane
    assert np.allclose(np.linalg.norm(rim - centre, axis=1), R, rtol=1e-5)
    assert rim[:, 2].min() == pytest.approx(0.0, abs=1e-6)  # it touches the road at O
    assert np.allclose(rim[np.argmin(rim[:, 2]), :2], 0.0, atol=1e-3 * A)
    axis = s.lines["/patch/wheel/axis"].points.reshape(-1, 3).astype(float)
    d = axis[1] - axis[0]
    assert np.allclose(np.cross(d, n), 0.0, atol=1e-6)  # the hub axis along the normal
    # the top of the wheel leans towards +y (where Cγ is) for γ > 0
    top = rim[np.argmax(rim[:, 2])]
    if gamma > 0:
        assert _book(top)[0][1] > 0
    h, u, nn = wheel_frame(gamma, alpha)
    assert np.allclose(np.cross(h, u), nn)


def test_wheel_camber_from_the_exact_result_and_unreachable_camber(res):
    s = build_patch_scene(res["rect"])  # exact: γ = arcsin(ϕγ Rr/(1 − εγ)) (1.12b)
    assert s.info["wheel_gamma"] == pytest.approx(math.asin(3.0 * 0.3))
    # the spins alone do not fix γ: the label gives the camber ratio χγ = ϕγ/ϕ (1.8)
    assert "/patch/labels/wheel" in s.labels and "χγ = 0.9," in s.labels["/patch/labels/wheel"].text
    assert "γ =" not in s.labels["/patch/labels/wheel"].text.replace("χγ =", "")
    assert s.info["wheel_gamma_shown"] is False
    # ϕγ = 10 1/m with Rr = 0.3 m: |ϕγ Rr| > 1, no wheel can give it: no wheel drawn
    near = build_patch_scene(res["near"])
    assert "/patch/wheel/rim" not in near.lines and near.info["wheel"].startswith("not drawn")
    nan = build_patch_scene(res["classic"], camber=math.nan)
    assert "/patch/wheel/rim" not in nan.lines
    # classic result without camber: an upright wheel
    up = build_patch_scene(res["classic"])
    assert up.info["wheel_gamma"] == 0.0


def test_toggles_switch_the_items_off(res):
    off = DisplayOptions(show_trajectories=False, show_domains=False, show_wheel=False)
    s = build_patch_scene(res["rect"], off)
    assert not any(n.startswith(("/patch/domains", "/patch/trajectories", "/patch/camber", "/patch/wheel"))
                   for n in (*s.meshes, *s.lines))  # fmt: skip
    assert not any(n.startswith(("/patch/labels/domains", "/patch/labels/wheel", "/patch/labels/camber"))
                   for n in s.labels)  # fmt: skip
    with pytest.raises(ValueError, match="show_domains"):
        DisplayOptions(show_domains=1)


def test_export_keeps_the_new_items(res):
    ts = scene_to_trimesh(build_patch_scene(res["rect"]))
    for n in ("/patch/domains/P2", "/patch/trajectories", "/patch/wheel/rim"):
        assert n in ts.geometry
    assert "/patch/labels/domains/P3" in ts.metadata["labels"]


def test_overlay_plot_data_exact_against_classic():
    x = np.linspace(-0.5, 0.5, 21)
    fam = lambda k: CurveFamily(  # noqa: E731
        "f", "Friction circle", "Fig. 5.3",
        tuple(Curve("Fx", "Fy", x, k * (1 + i) * x, {"sigma_y": 0.05 * (i + 1)}) for i in range(3)),
    )  # fmt: skip
    pd = make_overlay_plot_data(fam(1.0), fam(0.9), marker=(0.1, 0.1))
    assert len(pd.ys) == 7 and pd.marker_series_index == 6
    assert pd.labels[0] == "σy = 0.05 (exact)" and pd.labels[3] == "σy = 0.05 (classic)"
    assert pd.styles == ("solid",) * 3 + ("dashed",) * 3 + ("solid",)
    # the same hue, lighter: exact and classic curves and their legend swatches differ
    assert pd.colors[3] == colors.lighter(pd.colors[0]) and pd.colors[0] != pd.colors[3]
    kw = uplot_kwargs(pd)
    dashed = [s for s in kw["series"] if "dash" in s]
    assert len(dashed) == 3 and all("(classic)" in s["label"] for s in dashed)
    assert all(np.all(np.isfinite(a) | np.isnan(a)) for a in kw["data"])
    assert make_plot_data(fam(1.0)).styles == ("solid",) * 3


# ---------------------------------------------------------------------- γ only where the scenario fixes it
def _fig_5_3(**tyre):
    import pathlib

    from patchviz.scenario import load_scenario

    scn = load_scenario(pathlib.Path(__file__).resolve().parents[1] / "presets" / "fig_5_3.toml")
    return scn.with_tyre(**tyre) if tyre else scn


def _wheel_label(scene) -> str:
    return scene.labels["/patch/labels/wheel"].text


def test_fig_5_3_shows_the_camber_ratio_not_a_camber_angle():
    scn = _fig_5_3().with_solve(grid=[30, 10])  # the book gives ϕγ = 3, ϕψ = 0.333 1/m, χγ = 0.9
    assert not camber_given(scn)
    r = api.solve(scn)
    text = _wheel_label(build_patch_scene(r, scenario=scn))
    assert "χγ = 0.9," in text and "64.2" not in text and "α = 3.01°" in text
    rows = camber_readout(scn)
    labels = [k for k, _, _ in rows]
    assert labels == ["ϕγ camber spin", "ϕψ turn spin", "χγ camber ratio"]
    assert rows[2][1] == pytest.approx(3.0 / 3.333) and rows[2][2] == ""
    # a classic solve of the same scenario keeps only the total spin; the scenario still knows χγ
    c = api.solve(scn.with_solve(theory="classic"))
    assert "χγ = 0.9," in _wheel_label(build_patch_scene(c, scenario=scn.with_solve(theory="classic")))


@pytest.mark.parametrize("tyre, shown", [({"Rr": 0.3}, False), ({"eps_gamma": 0.0}, False),
                                         ({"Rr": 0.3, "eps_gamma": 0.0}, True),
                                         ({"Rr": 0.2, "eps_gamma": 0.2}, True)])  # fmt: skip
def test_camber_angle_shown_when_rr_and_eps_gamma_are_given(tyre, shown):
    scn = _fig_5_3(**tyre).with_solve(grid=[30, 10])
    assert camber_given(scn) is shown
    gamma = math.degrees(math.asin(3.0 * scn.tyre.Rr / (1.0 - scn.tyre.eps_gamma)))  # (1.12b)
    s = build_patch_scene(api.solve(scn), scenario=scn)
    assert s.info["wheel_gamma_shown"] is shown
    assert s.info["wheel_gamma"] == pytest.approx(math.radians(gamma))
    rows = {k: v for k, v, _ in camber_readout(scn)}
    if shown:
        assert f"γ = {gamma:.3g}°" in _wheel_label(s) and "χγ" not in _wheel_label(s)
        assert rows["γ camber"] == pytest.approx(gamma)
    else:
        assert "χγ = 0.9," in _wheel_label(s) and "γ camber" not in rows


def test_geometrical_slips_give_the_camber_angle_itself():
    scn = scenario_from_dict(
        {
            "schema_version": 1,
            "tyre": {"shape": "rectangular", "a": A, "b": B, "Fz": 3000.0, "mu": 1.0, "C_sigma": 3.0e4},
            "slip": {"kappa_x": 0.0, "alpha_deg": 2.0, "gamma_deg": 4.0},
            "solve": {"grid": [30, 10]},
        }
    )
    assert camber_given(scn)
    s = build_patch_scene(api.solve(scn), scenario=scn)
    assert "γ = 4°" in _wheel_label(s) and "α = 2°" in _wheel_label(s)
    rows = {k: v for k, v, _ in camber_readout(scn)}
    assert rows["γ camber"] == pytest.approx(4.0) and rows["χγ camber ratio"] == pytest.approx(1.0)
    # without camber spin there is no camber ratio; γ = 0 is still a given geometrical slip
    flat = scn.with_slip("geometrical", kappa_x=0.0, alpha_deg=2.0)
    assert [k for k, _, _ in camber_readout(flat)] == ["ϕγ camber spin", "ϕψ turn spin", "γ camber"]


def test_an_explicit_camber_is_shown_as_before(res):
    s = build_patch_scene(res["classic"], camber=0.3)
    assert s.info["wheel_gamma_shown"] is True and f"γ = {math.degrees(0.3):.3g}°" in _wheel_label(s)
