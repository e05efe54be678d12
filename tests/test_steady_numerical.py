"""The general numerical steady-state solver against the closed forms (book Ch. 3).

Closed form <> numerical for each closed form, with the observed order of convergence fitted over
a sequence of grids (scikit-fem style), plus the invariants as hypothesis properties.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from patchviz.core import closed, table_6_1
from patchviz.core.grid import make_grid
from patchviz.core.steady import adhesion_tolerance, march, solve_numerical

RECT = table_6_1("rectangular")
ELL = table_6_1("elliptical")
THIN = table_6_1("rectangular", thin=True)
MUFZ = 3000.0
MUFZA = 3000.0 * 0.075


def observed_order(ns, errors):
    """Least-squares slope of log(error) against log(h) = -log(n)."""
    h = 1.0 / np.asarray(ns, dtype=float)
    e = np.abs(np.asarray(errors, dtype=float))
    slope, _ = np.polyfit(np.log(h), np.log(e), 1)
    return slope


def _errors(params, sx, sy, phi, exact, ns, n_eta, richardson=False):
    errs = []
    for n in ns:
        r = solve_numerical(params, sx, sy, phi, n_xi=n, n_eta=n_eta, fields=False, richardson=richardson)
        errs.append([float(r.Fx) - exact.Fx, float(r.Fy) - exact.Fy, float(r.Mz) - exact.Mz])
    return np.array(errs)


@pytest.mark.parametrize("sx, sy", [(0.0, 0.1), (0.05, 0.12), (-0.1, 0.02), (0.0, -0.25)])
def test_translational_rectangle_second_order(sx, sy):
    ex = closed.translational(RECT, sx, sy)
    ns = [20, 40, 80, 160, 320]
    e = _errors(RECT, sx, sy, 0.0, ex, ns, n_eta=2)
    ft = np.hypot(e[:, 0], e[:, 1])
    p = observed_order(ns, ft)
    assert 1.8 < p < 2.3, p
    if abs(sy) > 0:
        assert 1.7 < observed_order(ns, e[:, 2]) < 2.4


def test_translational_ellipse_converges_second_order():
    sx, sy = 0.03, 0.1
    ex = closed.translational(ELL, sx, sy)
    ns = [10, 20, 40, 80, 160]
    errs = []
    for n in ns:
        r = solve_numerical(ELL, sx, sy, 0.0, n_xi=n, n_eta=n, fields=False)
        errs.append(math.hypot(float(r.Fx) - ex.Fx, float(r.Fy) - ex.Fy))
    p = observed_order(ns, errs)
    assert 1.6 < p < 2.6, p


def test_vanishing_sliding_linear_law_both_shapes():
    for params in (RECT, ELL):
        p = params.replace(mu=math.inf)
        ex = closed.vanishing_sliding(p, 0.01, -0.02, 0.5)
        ns = [10, 20, 40, 80]
        errs = []
        for n in ns:
            r = solve_numerical(p, 0.01, -0.02, 0.5, n_xi=n, n_eta=n, fields=False)
            errs.append(abs(float(r.Mz) - ex.Mz) + abs(float(r.Fy) - ex.Fy) * 0.075)
        assert 1.8 < observed_order(ns, errs) < 2.3
        assert float(r.adhesion_fraction) == pytest.approx(1.0)


@pytest.mark.parametrize("phi", [3.0, 8.0, 15.0, 30.0, -15.0])
def test_pure_spin_thin_tyre(phi):
    ex = closed.pure_spin(THIN, phi)
    ns = [50, 100, 200, 400, 800]
    e = _errors(THIN, 0.0, 0.0, phi, ex, ns, n_eta=1)
    if abs(phi) <= THIN.phi_cr:
        assert np.all(np.abs(e[:, 1]) < 1e-3 * MUFZ)
        return
    p = observed_order(ns, e[:, 1])
    assert 1.7 < p < 2.4, p
    assert abs(e[-1, 2]) < 1e-4 * MUFZA


@pytest.mark.parametrize("sy, phi", [(0.05, 1.5), (0.1, -2.0), (-0.12, 1.0), (0.05, 3.0), (-0.2, -3.5)])
def test_lateral_slip_with_subcritical_spin(sy, phi):
    ex = closed.lateral_spin(THIN, sy, phi)
    ns = [50, 100, 200, 400, 800]
    e = _errors(THIN, 0.0, sy, phi, ex, ns, n_eta=1)
    assert abs(e[-1, 1]) < 2e-4 * MUFZ
    assert abs(e[-1, 2]) < 2e-4 * MUFZA
    if abs(sy) < THIN.sigma_cr - THIN.a * abs(phi) * np.sign(sy * phi):  # partial sliding
        assert observed_order(ns, e[:, 1]) > 1.5
    else:  # full sliding (3.52): exact on every grid
        assert np.all(np.abs(e[:, 1]) < 1e-9 * MUFZ)


def test_combined_slip_with_spin_self_convergence_and_richardson():
    """No closed form: the march converges at second order although the sliding direction rotates
    (BDF2 friction step, docs/NUMERICS.md; the plain return mapping is first order) and Richardson
    extrapolation improves it further."""
    args = (THIN, 0.08, 0.1, 2.0)
    ref = solve_numerical(*args, n_xi=12800, n_eta=1, fields=False)
    ns = [50, 100, 200, 400]
    plain, rich = [], []
    for n in ns:
        a = solve_numerical(*args, n_xi=n, n_eta=1, fields=False)
        b = solve_numerical(*args, n_xi=n, n_eta=1, fields=False, richardson=True)
        plain.append(math.hypot(float(a.Fx - ref.Fx), float(a.Fy - ref.Fy)))
        rich.append(math.hypot(float(b.Fx - ref.Fx), float(b.Fy - ref.Fy)))
    assert observed_order(ns, plain) > 1.8
    assert rich[-1] < 0.5 * plain[-1]
    first = []
    for n in ns:
        g = make_grid(THIN, n, 1)
        c = march(THIN, 0.08, 0.1, 2.0, g, second_order=False)
        first.append(math.hypot(float(c["Fx"] - ref.Fx), float(c["Fy"] - ref.Fy)))
    assert 0.8 < observed_order(ns, first) < 1.3


def test_default_grid_accuracy_targets():
    """At 100 x 40: forces within 0.5 % of μFz and Mz within 1 % of μFz·a of the closed forms."""
    for params, pts in (
        (RECT, [(0.0, 0.1), (0.1, 0.1), (0.2, -0.05), (0.0, 0.35)]),
        (ELL, [(0.0, 0.1), (0.1, 0.15)]),
    ):
        for sx, sy in pts:
            ex = closed.translational(params, sx, sy)
            r = solve_numerical(params, sx, sy, 0.0, n_xi=100, n_eta=40, fields=False)
            assert abs(float(r.Fx) - ex.Fx) < 0.005 * MUFZ
            assert abs(float(r.Fy) - ex.Fy) < 0.005 * MUFZ
            assert abs(float(r.Mz) - ex.Mz) < 0.01 * MUFZA


def test_anisotropic_pure_longitudinal_equals_isotropic_with_kx():
    aniso = RECT.replace(kx=RECT.kx * 0.6, ky=RECT.kx * 1.5)
    iso = RECT.replace(kx=RECT.kx * 0.6, ky=RECT.kx * 0.6)
    a = solve_numerical(aniso, 0.1, 0.0, 0.0, fields=False)
    b = solve_numerical(iso, 0.1, 0.0, 0.0, fields=False)
    assert float(a.Fx) == pytest.approx(float(b.Fx), rel=1e-9)
    assert abs(float(a.Fy)) < 1e-9


def test_anisotropic_return_mapping_on_the_friction_limit():
    aniso = ELL.replace(kx=ELL.kx * 0.5, ky=ELL.kx * 2.0)
    r = solve_numerical(aniso, 0.15, 0.1, 0.0, n_xi=60, n_eta=12)
    f = r.fields
    slide = ~f.adhesion
    assert slide.any()
    np.testing.assert_allclose(f.qt[slide], aniso.mu * f.qz[slide], rtol=1e-9, atol=1e-6)
    # self-convergence of the anisotropic solution
    errs, ns = [], [20, 40, 80, 160]
    ref = solve_numerical(aniso, 0.15, 0.1, 0.0, n_xi=1280, n_eta=40, fields=False)
    for n in ns:
        s = solve_numerical(aniso, 0.15, 0.1, 0.0, n_xi=n, n_eta=40, fields=False)
        errs.append(math.hypot(float(s.Fx - ref.Fx), float(s.Fy - ref.Fy)))
    assert observed_order(ns, errs) > 0.9


def test_batch_equals_single_solves():
    sy = np.linspace(-0.4, 0.4, 9)
    r = solve_numerical(RECT, 0.05, sy, 1.0, fields=False)
    for i, v in enumerate(sy):
        s = solve_numerical(RECT, 0.05, v, 1.0)
        assert float(r.Fy[i]) == pytest.approx(float(s.Fy), rel=1e-12, abs=1e-9)
        assert float(r.Mz[i]) == pytest.approx(float(s.Mz), rel=1e-12, abs=1e-9)
        assert float(r.adhesion_fraction[i]) == pytest.approx(float(s.adhesion_fraction), abs=1e-12)


def test_spin_edges_and_readhesion():
    r = solve_numerical(THIN, 0.0, 0.0, 15.0, n_xi=400)
    kinds = [e.kind for e in r.edges]
    assert kinds.count("adhesion") == 1 and kinds.count("sliding") == 2
    adh_edge = next(e for e in r.edges if e.kind == "adhesion")
    # adhesion re-established at ξ = a, i.e. x = 0 (Sect. 3.4)
    assert abs(adh_edge.points[0, 0]) < 2 * THIN.a / 400
    slide2 = [e for e in r.edges if e.kind == "sliding"][-1]
    xi_s2 = THIN.a - slide2.points[0, 0]
    assert xi_s2 == pytest.approx(THIN.a * (1 + math.sqrt(2 / (1 + 15.0 / 4.0))), abs=2 * THIN.a / 400)


def test_sliding_edge_rectangle_matches_328():
    r = solve_numerical(RECT, 0.0, 0.1, 0.0)
    e = [e for e in r.edges if e.kind == "sliding"]
    assert len(e) == 1
    xi_s = RECT.a - e[0].points[:, 0]
    np.testing.assert_allclose(xi_s, 2 * RECT.a * (1 - 0.1 / 0.3), atol=1e-9)
    assert float(r.adhesion_fraction) == pytest.approx(1 - 0.1 / 0.3, abs=1e-9)


slip = st.floats(-0.8, 0.8, allow_nan=False)
spin = st.floats(-30.0, 30.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(sx=slip, sy=slip, phi=spin, shape=st.sampled_from(["rectangular", "elliptical"]))
def test_property_friction_bound_and_mask(sx, sy, phi, shape):
    params = RECT if shape == "rectangular" else ELL
    r = solve_numerical(params, sx, sy, phi, n_xi=40, n_eta=8)
    assert float(r.Ft) <= params.mu * params.Fz * (1 + 1e-9)
    f = r.fields
    tol = adhesion_tolerance(params)
    assert np.all(f.qt <= params.mu * f.qz * (1 + 1e-9) + 2 * tol)
    # the adhesion mask agrees with |q| <= μqz: sliding bristles sit on the limit
    slide = ~f.adhesion
    np.testing.assert_allclose(f.qt[slide], params.mu * f.qz[slide], rtol=1e-9, atol=1e-6)
    assert np.all(f.vs[f.adhesion] == 0.0)
    assert 0.0 <= float(r.adhesion_fraction) <= 1.0
    for v in (r.Fx, r.Fy, r.Mz):
        assert np.isfinite(v)


@settings(max_examples=40, deadline=None)
@given(sx=slip, sy=slip, phi=spin)
def test_property_symmetry(sx, sy, phi):
    """Odd in σy with ϕ → −ϕ (mirror y → −y): Fy, Mz odd, Fx even; and odd in (σx, σy, ϕ) jointly."""
    a = solve_numerical(RECT, sx, sy, phi, n_xi=30, n_eta=6, fields=False)
    b = solve_numerical(RECT, sx, -sy, -phi, n_xi=30, n_eta=6, fields=False)
    assert float(b.Fy) == pytest.approx(-float(a.Fy), abs=1e-8 * MUFZ)
    assert float(b.Mz) == pytest.approx(-float(a.Mz), abs=1e-8 * MUFZA)
    assert float(b.Fx) == pytest.approx(float(a.Fx), abs=1e-8 * MUFZ)
    if phi == 0.0:
        c = solve_numerical(RECT, sx, -sy, 0.0, n_xi=30, n_eta=6, fields=False)
        assert float(c.Fy) == pytest.approx(-float(a.Fy), abs=1e-8 * MUFZ)


@settings(max_examples=30, deadline=None)
@given(sx=st.floats(-0.3, 0.3), sy=st.floats(-0.3, 0.3), phi=st.floats(-3.0, 3.0))
def test_property_large_mu_gives_linear_law(sx, sy, phi):
    big = RECT.replace(mu=1e9)
    lin = closed.vanishing_sliding(RECT.replace(mu=math.inf), sx, sy, phi)
    r = solve_numerical(big, sx, sy, phi, n_xi=200, n_eta=20, fields=False)
    scale = RECT.C_sigma * 0.3
    assert abs(float(r.Fx) - lin.Fx) < 1e-3 * scale
    assert abs(float(r.Fy) - lin.Fy) < 1e-3 * scale
    assert abs(float(r.Mz) - lin.Mz) < 1e-3 * scale * RECT.a


def test_kernel_matches_python_reference():
    """The compiled kernel and its uncompiled Python source agree exactly on a small grid."""
    from patchviz.core import steady

    g = make_grid(RECT, 8, 3)
    sx = np.array([0.1, -0.2])
    sy = np.array([0.05, 0.3])
    ph = np.array([2.0, -5.0])
    outs = []
    for fn in (steady._march, steady._march.py_func):
        out = np.zeros((2, 4))
        rows = np.zeros((2, g.n_eta))
        f = [np.empty((2,) + g.shape) for _ in range(6)]
        fn(sx, sy, ph, RECT.kx, RECT.ky, *steady.friction_face(RECT), steady.adhesion_tolerance(RECT),
           g.xL, g.eta, g.h,
           g.width, np.ascontiguousarray(g.qz_march), True, *f, out, rows, True)  # fmt: skip
        outs.append((out, f + [rows]))
    np.testing.assert_allclose(outs[0][0], outs[1][0], rtol=1e-13)
    for a, b in zip(outs[0][1], outs[1][1]):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-18)
    r = march(RECT, sx, sy, ph, g)
    np.testing.assert_allclose(r["Fy"], outs[0][0][:, 1])


def test_edges_and_adhesion_share_from_a_known_excess():
    """The compiled edge finder and adhesion share on a hand-made excess field: crossings at
    known fractions of their cells, the k-th crossing of adjacent rows joined, lines broken
    where a row lacks one, and the area share of the adhering cells."""
    from patchviz.core.result import adhesion_fraction_from_excess, edges_from_excess

    p = table_6_1("rectangular")
    g = make_grid(p, 10, 6)
    e = -np.ones(g.shape)  # all adhering
    e[0:3, 4:] = 1.0  # rows 0-2: sliding from between nodes 3 and 4 (t = 0.5)
    e[4:6, 2:5] = 3.0  # rows 4-5: sliding between nodes 1|2 (t = 0.25), re-adhesion 4|5 (t = 0.75)
    e[4:6, 7:] = 1.0  # ... and a second sliding zone from 6|7 (t = 0.5)
    edges = edges_from_excess(g, e)
    kinds = [(ed.kind, ed.points.shape[0]) for ed in edges]
    assert kinds == [("sliding", 3), ("sliding", 2), ("sliding", 2), ("adhesion", 2)]
    h = g.h[0]
    xs = [ed.points[0, 0] for ed in edges]
    assert np.allclose(xs, p.a - h * np.array([3.5, 1.25, 6.5, 4.75]), rtol=0, atol=1e-15)
    assert np.allclose(edges[0].points[:, 1], g.eta[0:3]) and np.allclose(edges[1].points[:, 1], g.eta[4:6])
    # the adhering share: rows 0-2 adhere over 3.5 of 10 cells, row 3 over all, rows 4-5 over
    # 1 + 0.25 + 0.25 + 1 + 0.5 = 3 cells; every row has the same area here
    share = (3 * 3.5 + 10.0 + 2 * (1.25 + 0.25 + 1.5)) / (6 * 10.0)
    assert math.isclose(float(adhesion_fraction_from_excess(g, e)), share, rel_tol=1e-14)
    batch = adhesion_fraction_from_excess(g, np.stack([e, -np.ones(g.shape), np.ones(g.shape)]))
    assert np.allclose(batch, [share, 1.0, 0.0], rtol=1e-14)
    assert edges_from_excess(g, -np.ones(g.shape)) == []
