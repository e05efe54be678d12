"""patchviz.solve / patchviz.sweep and the plot sweeps (book Sects. 3.3-3.5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import patchviz
from patchviz import sweeps
from patchviz.core import closed, slips, table_6_1
from patchviz.scenario import default_scenario

BASE = {
    "schema_version": 1,
    "meta": {"title": "t", "description": "", "reference": "Table 6.1"},
    "tyre": {"shape": "rectangular", "a": 0.075, "b": 0.05, "Fz": 3000.0, "mu": 1.0, "C_sigma": 3.0e4},
    "slip": {"sigma_x": 0.0, "sigma_y": 0.1, "phi": 0.0},
    "solve": {"theory": "classic", "method": "auto", "grid": [100, 40]},
}


def scen(**changes):
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for key, val in changes.items():
        sec, k = key.split("__")
        if val is None:
            d[sec].pop(k, None)
        else:
            d[sec][k] = val
    return d


def test_solve_default_uses_closed_form_and_matches_331():
    r = patchviz.solve(default_scenario())
    assert r.method == "closed_form"
    th = 0.1 / 0.3
    assert float(r.Fy) == pytest.approx(3000 * (1 - (1 - th) ** 3), rel=1e-12)
    assert float(r.Mz) == pytest.approx(-3000 * 0.075 * th * (1 - th) ** 3, rel=1e-12)
    d = r.to_dict()
    for k in ("Fx", "Fy", "Mz", "adhesion_fraction", "sigma_cr", "phi_cr", "C_sigma", "method"):
        assert k in d
    assert d["sigma_cr"] == pytest.approx(0.3)
    assert d["phi_cr"] == pytest.approx(4.0)
    assert d["C_sigma"] == pytest.approx(3.0e4)


def test_auto_closed_form_and_numerical_agree_on_the_same_scenario():
    s = scen()
    a = patchviz.solve(s, method="closed_form")
    b = patchviz.solve(s, method="numerical")
    assert b.method == "numerical"
    assert float(b.Fy) == pytest.approx(float(a.Fy), abs=0.005 * 3000)
    assert float(b.Mz) == pytest.approx(float(a.Mz), abs=0.01 * 3000 * 0.075)
    assert float(b.adhesion_fraction) == pytest.approx(float(a.adhesion_fraction), abs=5e-3)


def test_auto_falls_back_to_numerical_for_combined_spin_on_a_wide_patch():
    r = patchviz.solve(scen(slip__phi=2.0, slip__sigma_x=0.05))
    assert r.method == "numerical"
    with pytest.raises(ValueError, match="closed form"):
        patchviz.solve(scen(slip__phi=2.0, slip__sigma_x=0.05), method="closed_form")


def test_sweep_one_key_is_one_batched_call_matching_the_closed_form():
    sy = np.linspace(-0.6, 0.6, 61)
    r = patchviz.sweep(scen(), sigma_y=sy)
    assert r.shape == (61,)
    ex = closed.translational(table_6_1(), 0.0, sy)
    np.testing.assert_allclose(r.Fy, ex.Fy, rtol=1e-12, atol=1e-9)
    n = patchviz.sweep(scen(), sigma_y=sy, method="numerical")
    assert np.max(np.abs(n.Fy - ex.Fy)) < 0.005 * 3000
    assert np.max(np.abs(n.Mz - ex.Mz)) < 0.01 * 3000 * 0.075
    d = r.to_dict()
    assert len(d["Fy"]) == 61 and len(d["sigma_y"]) == 61


def test_sweep_two_keys_is_a_grid():
    r = patchviz.sweep(scen(), sigma_x=np.linspace(-0.5, 0.5, 5), sigma_y=np.linspace(-0.4, 0.4, 7))
    assert r.shape == (5, 7)
    np.testing.assert_allclose(r.inputs["sigma_x"][:, 0], np.linspace(-0.5, 0.5, 5))
    assert np.all(np.hypot(r.Fx, r.Fy) <= 3000 * (1 + 1e-12))


def test_sweep_in_practical_and_geometrical_slips():
    al = np.linspace(-10, 10, 11)
    r = patchviz.sweep(scen(), alpha_deg=al)
    assert r.definition == "practical"
    sx, sy = slips.practical_to_theoretical(0.0, np.tan(np.deg2rad(al)))
    np.testing.assert_allclose(r.sigma_y, sy)
    g = patchviz.sweep(scen(), kappa_x=np.array([0.0, 0.1]), gamma_deg=np.array([0.0, 5.0]))
    assert g.definition == "geometrical"
    pg = (1 - 0.0) * math.sin(math.radians(5.0)) / 0.3
    assert g.phi[0, 1] == pytest.approx(pg)


def test_sweep_errors_name_the_key():
    with pytest.raises(ValueError, match="bogus"):
        patchviz.sweep(scen(), bogus=[1, 2])
    with pytest.raises(ValueError, match="one or two"):
        patchviz.sweep(scen())
    with pytest.raises(ValueError, match="sigma_y"):
        patchviz.sweep(scen(), sigma_y=[0.1, float("nan")])


def test_plot_sweeps_shapes_and_book_facts():
    s = scen()
    fc = sweeps.friction_circle(s, lateral=(0.05, 0.1), n=41)
    assert len(fc.curves) == 2
    for c in fc.curves:
        assert np.all(np.hypot(c.x, c.y) <= 3000 * (1 + 1e-12))
    fy, mz, gough = sweeps.lateral_curves(s, longitudinal=(0.0, 0.1), n=201)
    c0 = mz.curves[0]
    # |Mz| peak 27/256 μFz a at σy = σcr/4 (Sect. 3.3)
    assert np.max(np.abs(c0.y)) == pytest.approx(27 / 256 * 3000 * 0.075, rel=2e-3)
    assert np.max(np.abs(mz.curves[1].y)) < np.max(np.abs(c0.y))
    assert gough.curves[0].x_label == "Fy (N)" and gough.curves[0].y_label == "Mz (N·m)"
    fx = sweeps.longitudinal_curves(s, lateral=(0.0,), n=21)
    assert fx.curves[0].x_key == "sigma_x"
    fyp, mzp = sweeps.spin_curves(scen(tyre__thin=True, slip__sigma_y=0.0), n=81)
    assert np.max(mzp.curves[0].y) == pytest.approx(3 / 8 * 3000 * 0.075 * (10 - 1) / (10 + 1), rel=1e-9)
    surf = sweeps.force_surface(s, n=9)
    assert surf.Fx.shape == (9, 9)
    np.testing.assert_allclose(surf.Ft, np.hypot(surf.Fx, surf.Fy))
    pr = sweeps.friction_circle(s, lateral=(0.1,), definition="practical", n=21)
    assert pr.curves[0].at == {"kappa_y": 0.1}


def test_the_zero_slip_trail_is_its_limit_not_zero():
    """At σy = 0 the trail −Mz/Fy (3.17) is 0/0: the solve reports its limit, a/3 on the
    rectangle ((3.18) with ϕ = 0) and C_Mσy/Cσy on the ellipse (3.16), never 0."""
    from patchviz.scenario import default_scenario

    s = default_scenario().replace_slip(sigma_y=0.0)
    r = patchviz.solve(s)
    assert float(r.Fy) == 0.0 and float(r.trail) == pytest.approx(s.tyre.a / 3.0, rel=1e-7)
    assert r.to_dict()["trail"] == pytest.approx(s.tyre.a / 3.0, rel=1e-7)
    e = s.with_tyre(shape="elliptical")
    assert float(patchviz.solve(e).trail) == pytest.approx(e.tyre.C_M_sigma_y / e.tyre.C_sigma_y, rel=1e-6)
    n = s.with_solve(method="numerical")  # the numerical route gives the same limit
    assert float(patchviz.solve(n).trail) == pytest.approx(s.tyre.a / 3.0, rel=1e-3)
