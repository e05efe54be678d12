"""Transient classic brush theory (patchviz.core.transient, book Ch. 4) against the closed forms of
Chapter 4, written out here independently where possible: the vanishing-sliding transient (4.5),
(4.11), (4.12) and the travelling edge (4.9), (4.16); the pure-lateral sliding edge (4.28)-(4.31)
and its forces from (4.17)-(4.19) (scipy quadrature); the pure-spin sliding edge (4.39)-(4.41);
the Lemmata 4.A.2, 4.A.4, 4.A.7 on the stored fields; the compliant carcass (4.45)-(4.49).
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from patchviz.core import make_grid, table_6_1
from patchviz.core.steady import adhesion_tolerance, friction_face, solve_numerical
from patchviz.core.transient import (
    InitialField,
    TransientInput,
    TransientResult,
    _pass,
    _steady_state,
    lateral_closed_forces,
    make_transient_grid,
    sliding_edge_lateral,
    sliding_edge_lateral_velocity,
    sliding_edge_spin,
    sliding_edge_spin_velocity,
    solve_transient,
    steady_field,
    travelling_edge_velocity,
    vanishing_sliding_field,
)

RECT = table_6_1("rectangular")
ELL = table_6_1("elliptical")
THIN = table_6_1("rectangular", thin=True)
RECT_C = table_6_1("rectangular", compliant=True)
ELL_C = table_6_1("elliptical", compliant=True)
A = RECT.a
MUFZ = RECT.mu * RECT.Fz
FAST = settings(max_examples=20, deadline=None)


def interior(g):
    """Valid nodes except the trailing node of rows with a partial cell (ellipse)."""
    m = g.valid.copy()
    m[np.arange(g.n_eta), g.row_nodes - 1] &= g.partial == 0.0
    return m


# ============================================================================ inputs
def test_programs_evaluate_and_integrate_exactly():
    st_ = TransientInput.step(0.1, -0.2, 3.0)
    sx, sy, ph = st_.at(np.array([[0.0, 0.5], [1.0, 2.0]]))
    assert sx.shape == (2, 2) and np.all(sx == 0.1) and np.all(sy == -0.2) and np.all(ph == 3.0)
    r = TransientInput.ramp(sigma_y=0.2, length=0.1, s0=0.05)
    assert np.allclose(r.at([0.0, 0.05, 0.1, 0.15, 1.0])[1], [0.0, 0.0, 0.1, 0.2, 0.2])
    sn = TransientInput.sine(phi=2.0, wavelength=0.4, mean=(0.0, 0.0, 1.0))
    assert np.isclose(sn.at(0.1)[2], 3.0)
    tb = TransientInput.table([0.0, 0.1, 0.3], sigma_x=[0.0, 0.2, -0.1], sigma_y=0.05, phi=[1.0, 0.0, 2.0])
    assert np.allclose(tb.at([-1.0, 0.05, 0.2, 9.0])[0], [0.0, 0.1, 0.05, -0.1])
    # step integrals exact for piecewise-linear inputs whose knots fall inside the steps
    edges = np.linspace(0.0, 0.4, 9)
    ix, iy, j0, j1 = tb.step_integrals(edges)

    def f(s, c):
        return tb.at(s)[c]

    pts = [0.1, 0.3]
    for k in range(8):
        lo, hi = edges[k], edges[k + 1]
        assert ix[k] == pytest.approx(quad(f, lo, hi, args=(0,), points=pts, limit=200)[0], abs=1e-15)
        assert iy[k] == pytest.approx(0.05 * (hi - lo), rel=1e-13)
        assert j0[k] == pytest.approx(quad(f, lo, hi, args=(2,), points=pts)[0], abs=1e-15)
        j1q = quad(lambda s, lo=lo: f(s, 2) * (s - lo), lo, hi, points=pts)[0]
        assert j1[k] == pytest.approx(j1q, abs=1e-16)


def test_from_wheel_maps_time_to_distance():
    t = np.linspace(0.0, 2.0, 201)
    Vr = 10.0 + 2.0 * t  # s = 10 t + t² (2.1), exact with the trapezoid rule for linear Vr
    sy = 0.1 * np.sin(t)
    p = TransientInput.from_wheel(t, Vr, sigma_y=sy)
    assert np.allclose(p.s_knots, 10.0 * t + t**2, rtol=1e-13, atol=1e-13)
    assert np.allclose(p.at(10.0 * t + t**2)[1], sy)
    assert np.allclose(p.time_at(10.0 * 1.3 + 1.3**2), 1.3)
    # velocities via (1.3), (1.6), (1.7)
    Om, Rr = 30.0 + 0 * t, 0.3
    q = TransientInput.from_wheel(t, VCx=8.5, VCy=-0.4, Omega=Om, psi_dot=0.2, gamma=0.05, Rr=Rr)
    Vr = 9.0
    s = Vr * t
    sx, sy_, ph = q.at(s)
    assert np.allclose(sx, -(8.5 - Vr) / Vr) and np.allclose(sy_, 0.4 / Vr)
    assert np.allclose(ph, math.sin(0.05) / Rr - 0.2 / Vr)
    with pytest.raises(ValueError, match="Vr"):
        TransientInput.from_wheel(t, -1.0)
    with pytest.raises(ValueError, match=r"t\[1\]"):
        TransientInput.from_wheel([0.0, 0.0], 1.0)


@pytest.mark.parametrize(
    "call, parts",
    [
        (lambda: TransientInput.ramp(sigma_y=0.1, length=-1.0), ["length", "-1", "> 0"]),
        (lambda: TransientInput.sine(phi=1.0), ["wavelength", "None"]),
        (lambda: TransientInput.table([0.0, 0.1, 0.1], sigma_y=0.1), ["s[2]", "strictly increasing"]),
        (lambda: TransientInput.table([0.0, 0.1], sigma_y=[0.1]), ["sigma_y", "shape"]),
        (lambda: TransientInput.step(float("nan")), ["step[0]", "nan"]),
        (lambda: solve_transient(RECT, TransientInput.step(), -1.0), ["distance", "-1", "> 0"]),
        (lambda: solve_transient(RECT, TransientInput.step(), 0.1, n_xi=1), ["n_xi", "1", ">= 2"]),
        (lambda: solve_transient(RECT, TransientInput.step(), 0.1, initial="hot"), ["initial", "hot"]),
        (lambda: solve_transient(RECT, TransientInput.step(), 0.1, store=0), ["store", "0"]),
        (lambda: solve_transient(RECT, TransientInput.step(), 0.1, store="some"), ["store", "some"]),
        (lambda: solve_transient(RECT, (0.1, 0.0, 0.0), 0.1), ["program", "TransientInput"]),
        (
            lambda: solve_transient(RECT, TransientInput.step(), 0.1, grid=make_transient_grid(ELL, 20, 4)),
            ["grid", "elliptical"],
        ),
        (lambda: sliding_edge_lateral(RECT, 0.2, 0.01), ["sigma_y", "0.2", "sigma_cr/2"]),
        (lambda: sliding_edge_spin(THIN, 5.0, 0.01), ["phi", "5", "phi_cr"]),
    ],
)
def test_errors_name_parameter_value_and_range(call, parts):
    with pytest.raises(ValueError) as e:
        call()
    for part in parts:
        assert part in str(e.value), (part, str(e.value))


def test_initial_field_must_respect_friction():
    g = make_transient_grid(RECT, 20, 2)
    bad = InitialField(np.full(g.shape, 1e-2), np.zeros(g.shape))
    with pytest.raises(ValueError, match=r"exceeds the friction bound.*\(4\.21\)"):
        solve_transient(RECT, TransientInput.step(), 0.05, grid=g, initial=bad)
    with pytest.raises(ValueError, match="shape"):
        solve_transient(
            RECT,
            TransientInput.step(),
            0.05,
            grid=g,
            initial=InitialField(np.zeros((2, 3)), np.zeros((2, 3))),
        )


# ============================================================================ grid
def test_transient_grid():
    g = make_transient_grid(RECT, 50, 10)
    sg = make_grid(RECT, 50, 10)
    assert np.array_equal(g.xi, sg.xi) and np.array_equal(g.qz_march, sg.qz_march)
    ge = make_transient_grid(ELL, 50, 20)
    assert np.all(np.diff(ge.xi, axis=1)[ge.valid[:, 1:]] <= ge.h * (1 + 1e-12))
    assert np.allclose(ge.xi[np.arange(ge.n_eta), ge.row_nodes - 1], ge.xiT)
    assert np.all(ge.partial < ge.h)
    for gg, p in ((g, RECT), (ge, ELL)):
        assert (gg.weights * gg.qz_march).sum() == pytest.approx(p.Fz, rel=1e-13)


# ============================================================================ vanishing sliding
def u0_fun(xi, eta):
    """A smooth initial field with u0(0) = 0, m."""
    return 1e-3 * np.sin(np.pi * xi / 0.15) ** 2 * (1.0 + eta / 0.05), -2e-3 * xi * (0.15 - xi) / A**2


@pytest.mark.parametrize("params", [RECT, ELL], ids=["rectangle", "ellipse"])
def test_vanishing_sliding_transient_is_exact(params):
    """(4.5), (4.11): exact transport along the characteristics, any initial condition."""
    p = params.replace(mu=math.inf)
    g = make_transient_grid(p, 40, 12)
    sl = (0.05, -0.08, 2.0)
    r = solve_transient(
        p, TransientInput.step(*sl), 2.2 * A, grid=g, initial=InitialField.from_function(g, u0_fun)
    )
    inner = interior(g)
    a_, b_ = p.a, p.b
    for k in range(0, r.s.size, 5):
        s = r.s[k]
        f = r.fields_at(s)
        ux, uy = vanishing_sliding_field(p, g, sl, s, u0_fun)
        assert np.abs(f.ux - ux)[inner].max() < 1e-15 and np.abs(f.uy - uy)[inner].max() < 1e-15
        # (4.12), written in the original variables x, y, independently of the ξ form
        x, y = g.x, g.y
        xl = a_ if p.shape == "rectangular" else a_ * np.sqrt(1.0 - (y / b_) ** 2)
        plus = g.xi >= s
        ux0, uy0 = u0_fun(np.clip(xl - x - s, 0.0, None), y)
        ux_x = np.where(plus, sl[0] * s - sl[2] * y * s + ux0, sl[0] * (xl - x) - sl[2] * y * (xl - x))
        uy_x = np.where(plus, sl[1] * s + sl[2] * s * (x + s / 2) + uy0,
                        sl[1] * (xl - x) + sl[2] * (xl - x) * (xl + x) / 2)  # fmt: skip
        assert np.abs(f.ux - ux_x)[inner].max() < 1e-14 and np.abs(f.uy - uy_x)[inner].max() < 1e-14
        # the trailing node of an ellipse row (partial cell): second-order interpolation
        assert np.abs(f.uy - uy)[g.valid].max() < 0.05 * abs(sl[1]) * g.h


def test_partial_cell_error_is_second_order():
    p = ELL.replace(mu=math.inf)
    errs = []
    for n in (20, 40, 80):
        g = make_transient_grid(p, n, 8)
        r = solve_transient(
            p, TransientInput.step(0.0, 0.1, 3.0), 2 * A, grid=g, initial=("steady", (0.0, -0.1, -2.0))
        )
        xl = g.xL[:, None]

        def u0(xi, eta, xl=xl):  # steady state (4.11a) of the initial input
            return 2.0 * eta * xi, -0.1 * xi - 2.0 * xi * (xl - 0.5 * xi)

        e = 0.0
        for k in range(r.s.size):
            ux, uy = vanishing_sliding_field(p, g, (0.0, 0.1, 3.0), r.s[k], u0)
            assert np.abs(r.uy[k] - uy)[interior(g)].max() < 1e-15
            e = max(e, np.abs(r.uy[k] - uy)[g.valid].max())
        errs.append(e)
    order = np.polyfit(np.log([20, 40, 80]), np.log(errs), 1)[0]
    assert order < -1.7, errs


def test_travelling_edge():
    """(4.6)-(4.10): the initial field is swept out behind ξ = s; rows with ξT(η) <= s (|y| >
    b√(1 − (s/2a)²) on the ellipse) are already stationary; normal velocity (4.15), (4.16)."""
    for p in (RECT, ELL):
        pv = p.replace(mu=math.inf)
        g = make_transient_grid(pv, 60, 30)
        r = solve_transient(
            pv, TransientInput.step(0.0, 0.1, 0.0), 2 * A, grid=g, initial=("steady", (0.0, -0.1, 0.0))
        )
        uy_st = steady_field(pv, g, 0.0, 0.1, 0.0)[1]
        for k in (10, 30, 50):
            s = r.s[k]
            same = np.isclose(r.uy[k], uy_st, rtol=0, atol=1e-15)
            swept = g.xi < s - 1e-12
            assert np.all(same[swept & g.valid])
            assert not np.any(same[(g.xi > s + 1e-12) & g.valid])  # u⁺ ≠ u⁻, continuous at ξ = s
            stationary_rows = np.all(same | ~g.valid, axis=1)
            assert np.array_equal(stationary_rows, g.xiT < s + 1e-12)
            if p.shape == "elliptical":
                assert np.array_equal(
                    stationary_rows, np.abs(g.eta) > p.b * math.sqrt(1.0 - (s / (2 * A)) ** 2)
                )
            tr = [e for e in r.edges_at(s) if e.kind == "travelling"]
            assert len(tr) == 1
            xs, ys = tr[0].points.T
            xl = A if p.shape == "rectangular" else A * np.sqrt(np.clip(1 - (ys / p.b) ** 2, 0, None))
            assert np.allclose(xs, xl - s)
            if p.shape == "elliptical":
                assert np.isclose(np.abs(ys).max(), p.b * math.sqrt(1.0 - (s / (2 * A)) ** 2))
        assert not [e for e in r.edges_at(2 * A) if e.kind == "travelling"]
        v = r.edge_velocity("travelling")
        k = 20
        ok = np.isfinite(v[k, :, 0]) & (np.abs(g.eta) < 0.75 * p.b)
        ye = g.eta[ok]
        if p.shape == "rectangular":
            vx_book, vy_book = -np.ones_like(ye), np.zeros_like(ye)
        else:  # (4.16), written out
            f = 1.0 / (1.0 + A**2 * ye**2 / (p.b**2 * (p.b**2 - ye**2)))
            vx_book, vy_book = -f, -f * A * ye / (p.b * np.sqrt(p.b**2 - ye**2))
        assert np.allclose(travelling_edge_velocity(p, ye), np.column_stack([vx_book, vy_book]))
        assert np.allclose(v[k][ok], np.column_stack([vx_book, vy_book]), atol=1e-2)


# ============================================================================ limited friction
def test_lateral_sliding_edge_and_speed():
    """Example 4.2.1: ξS (4.28), xS (4.29), speed from (4.23) (sign of the printed (4.31) reversed)."""
    sy = 0.1
    th = sy / RECT.sigma_cr
    g = make_transient_grid(RECT, 160, 2)
    r = solve_transient(RECT, TransientInput.step(0.0, sy, 0.0), 2 * A, grid=g)
    lad = 2 * A * (1 - th)
    s = r.s
    sel = (s > 0.1 * A) & (s < lad - 0.05 * A)
    xi_book = A * (1 + np.sqrt(1 - 2 * sy * s[sel] / (A * RECT.sigma_cr)))  # (4.28)
    x_book = -A * np.sqrt(1 - 2 * sy * s[sel] / (A * RECT.sigma_cr))  # (4.29)
    xi_num = r.edge_positions("sliding")[sel, 0]
    # O(h²): the solver's bound is the parabola scaled by 1 + O(h²) (row-normalised load)
    assert np.allclose(xi_num, xi_book, atol=0.01 * g.h)
    assert np.allclose(sliding_edge_lateral(RECT, sy, s[sel]), xi_book)
    assert np.allclose(A - xi_num, x_book, atol=0.01 * g.h)
    # (4.23) with γS = k|σy|s − μqz*(1 − x²/a²) (4.27): v̄ = −a|σy|/(σcr x) ê_x, > 0
    v_book = -A * sy / (RECT.sigma_cr * x_book)
    assert np.all(v_book > 0)
    assert np.allclose(sliding_edge_lateral_velocity(RECT, sy, s[sel]), v_book)
    assert np.allclose(r.edge_velocity("sliding")[sel, 0, 0], v_book, atol=2e-3)
    assert np.allclose(r.edge_velocity("sliding")[sel, 0, 1], 0.0)
    # after λad the sliding edge is the steady one (3.28)
    late = s > lad + 2 * g.h
    assert np.allclose(r.edge_positions("sliding")[late, 0], lad, atol=0.01 * g.h)


def test_lateral_transient_forces_against_quadrature():
    """Fy(s), Mz(s) from qy = sgn σy min(k|σy| min(ξ, s), μqz(ξ)) (4.17)-(4.19), scipy quadrature."""
    for sy in (0.07, -0.21, 0.4):
        s_vals = np.array([0.2, 0.7, 1.3, 2.0]) * A
        g = make_transient_grid(RECT, 120, 2)
        r = solve_transient(RECT, TransientInput.step(0.0, sy, 0.0), 2 * A, grid=g)
        qs = RECT.qz_star / A**2
        for s in s_vals:

            def q(xi, s=s, sy=sy, qs=qs):
                return min(RECT.ky * abs(sy) * min(xi, s), RECT.mu * qs * xi * (2 * A - xi))

            fy = 2 * RECT.b * quad(q, 0, 2 * A, points=[s], limit=200, epsabs=1e-10)[0] * np.sign(sy)
            mzq = quad(lambda xi, q=q: (A - xi) * q(xi), 0, 2 * A, points=[s], limit=200, epsabs=1e-10)[0]
            mz = 2 * RECT.b * mzq * np.sign(sy)
            fc, mc = lateral_closed_forces(RECT, sy, s)
            assert fc == pytest.approx(fy, rel=1e-9) and mc == pytest.approx(mz, rel=1e-9, abs=1e-7)
            k = int(round(s / g.h))
            assert abs(r.Fy[k] - fy) < 2e-5 * MUFZ and abs(r.Mz[k] - mz) < 2e-5 * MUFZ * A


def test_pure_spin_sliding_edge():
    """Example 4.2.2, thin tyre: ξS (4.39), xS (4.40), speed (4.38)/(4.41); steady (full
    adhesion, Fy = μFz ϕ/ϕcr) is reached exactly at s = 2a."""
    g = make_transient_grid(THIN, 200, 1)
    for phi in (2.0, -3.0):
        r = solve_transient(THIN, TransientInput.step(0.0, 0.0, phi), 2.4 * A, grid=g)
        rr = abs(phi) / THIN.phi_cr
        s = r.s
        sel = (s > 0.05 * A) & (s < 1.7 * A)
        root = np.sqrt(A**2 + rr * (1 + rr) * s[sel] ** 2)
        xi_book = A - rr * s[sel] + root  # (4.39)
        x_book = rr * s[sel] - root  # (4.40)
        v_book = rr - rr * (1 + rr) * s[sel] / root  # ∂xS/∂s (4.38)
        xi_num = r.edge_positions("sliding")[sel, 0]
        assert np.all(xi_num > A)  # Lemma 4.A.5: no sliding in the front half
        assert np.allclose(xi_num, xi_book, atol=2e-3 * g.h)
        assert np.allclose(A - xi_num, x_book, atol=2e-3 * g.h)
        assert np.allclose(sliding_edge_spin(THIN, phi, s[sel]), xi_book)
        assert np.allclose(sliding_edge_spin_velocity(THIN, phi, s[sel]), v_book)
        assert np.allclose(r.edge_velocity("sliding")[sel, 0, 0], v_book, atol=5e-3)
        # the analytic speed, via (4.35) on (4.36): −(∂γ/∂s)/(∂γ/∂x) with u0 = 0
        xs = x_book
        q = THIN.qz_star / A**2
        gs = RECT.ky * abs(phi) * (xs + s[sel]) * -1.0  # ∂|k u⁺|/∂s, u⁺ < 0 beyond a + s/2 for ϕ > 0
        gx = -RECT.ky * abs(phi) * s[sel] + 2 * THIN.mu * q * xs  # ∂/∂x of |k u⁺| − μqz
        assert np.allclose(-gs / gx, v_book, rtol=1e-10)
        after = s > 2 * A + 1e-9
        assert np.all(np.isnan(r.edge_positions("sliding")[after, 0]))
        st_ = solve_numerical(THIN, 0.0, 0.0, phi, grid=make_grid(THIN, 200, 1))
        assert np.allclose(r.Fy[after], st_.Fy, rtol=1e-12)
        assert np.allclose(st_.Fy, THIN.mu * THIN.Fz * phi / THIN.phi_cr, rtol=1e-3)


@pytest.mark.parametrize("params", [RECT, ELL, THIN], ids=["rectangle", "ellipse", "thin"])
def test_constant_input_transient_ends_at_2a(params):
    """(4.11): with constant inputs the rigid-carcass transient is over at s = 2a, where it equals
    the steady solver's result; afterwards nothing changes."""
    sl = (0.06, 0.11, 1.5)
    g = make_transient_grid(params, 60, 12)
    r = solve_transient(
        params, TransientInput.step(*sl), 3 * A, grid=g, initial=("steady", (-0.05, -0.2, -2.0))
    )
    k2a = int(round(2 * A / g.h))
    assert r.s[k2a] == pytest.approx(2 * A)
    ux, uy, F = steady_field(params, g, *sl)
    assert np.abs(r.ux[k2a] - ux).max() < 1e-15 and np.abs(r.uy[k2a] - uy).max() < 1e-15
    for k in range(k2a, r.s.size):
        assert np.allclose([r.Fx[k], r.Fy[k], r.Mz[k]], F, rtol=1e-11, atol=1e-9)
    # one step earlier only the bristle next to the trailing edge is left from the initial field
    # (the trailing node itself carries u = 0 under limited friction, qz = 0 there)
    assert np.abs(r.uy[k2a - 2] - uy).max() > 1e-9
    assert not np.allclose([r.Fx[k2a - 2], r.Fy[k2a - 2]], F[:2], rtol=1e-9)
    if params.shape == "rectangular":
        st_ = solve_numerical(params, *sl, grid=make_grid(params, 60, 12))
        assert np.allclose([r.Fx[k2a], r.Fy[k2a], r.Mz[k2a]], [st_.Fx, st_.Fy, st_.Mz], rtol=1e-11)
        assert np.abs(r.fields_at(2 * A).uy - st_.fields.uy).max() < 1e-15
        assert r.adhesion_fraction[k2a] == pytest.approx(float(st_.adhesion_fraction), abs=1e-12)


# ============================================================================ Lemmata
def assert_sliding_keeps_sliding(r, xi_min=0.0):
    """Lemmata 4.A.2, 4.A.4, 4.A.7: a bristle sliding at (ξ, s) slides at (ξ + h, s + h)."""
    g = r.grid
    adh = r.excess <= 0.0
    k_ok = (np.diff(r.stored_steps) == 1) & (r.stored_steps[:-1] >= 1)  # s > 0: step 0 is the IC
    slide_now = ~adh[:-1][k_ok][:, :, :-1]
    slide_next = ~adh[1:][k_ok][:, :, 1:]
    inside = (
        g.valid[:, 1:] & (g.xi[:, :-1] > xi_min) & (np.arange(g.shape[1] - 1) + 1 < g.row_nodes[:, None] - 1)
    )
    bad = slide_now & ~slide_next & inside[None]
    assert not bad.any(), np.argwhere(bad)[:5]


@FAST
@given(sy=st.floats(-0.5, 0.5), sy0=st.floats(-0.5, 0.5), cattaneo=st.booleans())
def test_sliding_bristle_keeps_sliding_lateral(sy, sy0, cattaneo):
    g = make_transient_grid(RECT, 40, 2)
    ini = InitialField.cattaneo(RECT, g, c=0.6, direction=(0.0, -1.0 if sy0 < 0 else 1.0)) if cattaneo else (
        ("steady", (0.0, sy0, 0.0)))  # fmt: skip
    r = solve_transient(RECT, TransientInput.step(0.0, sy, 0.0), 2.5 * A, grid=g, initial=ini)
    assert_sliding_keeps_sliding(r)
    # Proposition 4.A.1: for |σy| >= σcr the sliding solution is concordant with σy
    if abs(sy) >= RECT.sigma_cr:
        f = r.fields_at(r.s[-1])
        assert np.all(f.uy[~f.adhesion] * np.sign(sy) >= 0.0)


@FAST
@given(phi=st.floats(-0.95, 0.95), phi0=st.floats(-0.95, 0.95))
def test_sliding_bristle_keeps_sliding_spin(phi, phi0):
    """Lemma 4.A.7 (and 4.A.5: no sliding for ξ <= a), thin tyre, |ϕ| < ϕcr, Fig. 4.3 set-up."""
    g = make_transient_grid(THIN, 60, 1)
    r = solve_transient(THIN, TransientInput.step(0.0, 0.0, phi * THIN.phi_cr), 2.2 * A, grid=g,
                        initial=("steady", (0.0, 0.0, phi0 * THIN.phi_cr)))  # fmt: skip
    assert_sliding_keeps_sliding(r, xi_min=A)
    front = g.xi <= A
    assert np.all((r.excess <= 0.0)[:, front])


# ============================================================================ compliant carcass
def test_kernel_jacobian_is_exact():
    """The Newton solve of (4.45)-(4.49) uses the exact derivative of the discrete Ft w.r.t. δ."""
    cases = (
        (RECT, (0.0, -0.1, 0.0)),
        (ELL, (0.0, -0.1, 0.0)),
        (RECT.replace(kx=2e7, ky=3e7), (0.1, -0.1, 0.0)),
        (ELL.replace(kx=3e7, ky=5e7), (0.1, -0.1, 0.0)),
    )
    for (p, ini), bdf in itertools.product(cases, (False, True)):
        g = make_transient_grid(p, 60, 8)
        # the steady state of ini and its return corrections, which the BDF2 step reads
        ux, uy, _, _, _, _, c = _steady_state(p, g, *ini)
        assert np.abs(c).max() > 0.0
        bx, by, dm, res = np.empty_like(ux), np.empty_like(uy), np.empty((1, 1, 1)), np.zeros(8)
        sl = (0.08, 0.12, 2.0)
        ints = (sl[0] * g.h, sl[1] * g.h, sl[2] * g.h, 0.5 * sl[2] * g.h**2)

        def F(ex, ey, p=p, g=g, ux=ux, uy=uy, c=c, bx=bx, by=by, dm=dm, res=res, ints=ints, bdf=bdf):
            grid_args = (g.h, g.xL, g.eta, g.width, g.xi, g.n_full, g.partial, g.qz_march)
            tread = (p.kx, p.ky, *friction_face(p), adhesion_tolerance(p))
            st = np.zeros_like(ux)
            _pass(ux, uy, bx, by, st, st.copy(), c, np.empty_like(c), bdf, *tread, *grid_args, *ints, ex, ey,
                  True, -1, False, dm, dm, dm, dm, dm, np.zeros((1, 1)), False, res)  # fmt: skip
            return res.copy()

        e0, eps = (3e-5, -2e-5), 1e-9
        J = F(*e0)[4:].reshape(2, 2)
        dfx = (F(e0[0] + eps, e0[1])[:2] - F(e0[0] - eps, e0[1])[:2]) / (2 * eps)
        dfy = (F(e0[0], e0[1] + eps)[:2] - F(e0[0], e0[1] - eps)[:2]) / (2 * eps)
        Jn = np.column_stack([dfx, dfy])
        assert np.abs(J - Jn).max() < 1e-7 * np.abs(Jn).max()


@pytest.mark.parametrize("pc", [RECT_C, ELL_C], ids=["rectangle", "ellipse"])
def test_compliant_steady_state_equals_rigid(pc):
    """σ′ → σ and the field of the nonlinear full contact patch → the rigid steady state."""
    sl = (0.05, 0.1, 1.0)
    g = make_transient_grid(pc, 40, 8)
    r = solve_transient(pc, TransientInput.step(*sl), 60 * A, grid=g, store=[0.0, 60 * A])
    ux, uy, F = steady_field(pc.replace(Cx=None, Cy=None), g, *sl)
    assert np.allclose([r.Fx[-1], r.Fy[-1], r.Mz[-1]], F, rtol=1e-9)
    assert np.abs(r.uy[-1] - uy).max() < 1e-10 * np.abs(uy).max()
    assert np.allclose(r.sigma_prime[-1], sl[:2], atol=1e-10)
    assert np.allclose(r.delta, np.column_stack([r.Fx / pc.Cx, r.Fy / pc.Cy]), rtol=1e-9, atol=1e-14)  # (2.9)
    assert r.newton_iterations[1:].max() <= 6


def test_compliant_transient_slip_obeys_4_49():
    """Example 4.3.1, rectangle, pure slip: σ′ = (C′σ + 2bk u(ξS))/(C′ + 2bkξS) (4.49); at s = 0⁺
    (undeformed, ξS = 2a, u = 0) σ′ = C′σ/(C′ + 4abk); the stiffer carcass relaxes faster (Fig. 4.4)."""
    p = RECT_C
    errs = {}
    for c, C in ((0, p.Cx), (1, p.Cy)):
        sl = [0.0, 0.0, 0.0]
        sl[c] = 0.14
        for n in (50, 100):
            g = make_transient_grid(p, n, 2)
            r = solve_transient(p, TransientInput.step(*sl), 6 * A, grid=g)
            xiS = r.edge_positions("sliding")[:, 0]
            xiS = np.where(np.isnan(xiS), 2 * A, xiS)
            u = r.ux if c == 0 else r.uy
            uS = np.array([np.interp(xiS[j], g.xi[0], u[j][0]) for j in range(r.s.size)])
            pred = (C * 0.14 + 2 * p.b * p.kx * uS) / (C + 2 * p.b * p.kx * xiS)  # (4.49)
            sp = 0.14 - np.diff(r.delta[:, c]) / g.h  # σ′ over each step
            errs[(c, n)] = np.abs(sp - 0.5 * (pred[1:] + pred[:-1]))[2:].max()
            assert sp[0] == pytest.approx(C * 0.14 / (C + 4 * A * p.b * p.kx), abs=2e-3)
        assert errs[(c, 100)] < 1e-3 and errs[(c, 100)] < 0.7 * errs[(c, 50)]
    rx = solve_transient(p, TransientInput.step(0.14, 0, 0), 3 * A, n_xi=40, n_eta=2, store="none")
    ry = solve_transient(p, TransientInput.step(0, 0.14, 0), 3 * A, n_xi=40, n_eta=2, store="none")
    assert np.all(rx.Fx[1:] > ry.Fy[1:])  # C′x > C′y: the longitudinal force builds up faster


def test_compliant_newton_robust_anisotropic_and_varying_input():
    for p in (RECT_C.replace(kx=1.6e7, ky=3.5e7), ELL_C.replace(kx=3e7, ky=6e7)):
        prog = TransientInput.sine(0.3, 0.5, 8.0, wavelength=0.07, mean=(0.0, 0.05, 0.0))
        r = solve_transient(
            p, prog, 0.4, n_xi=40, n_eta=8, initial=("steady", (0.1, -0.2, 3.0)), store="none"
        )
        assert r.newton_iterations[1:].max() <= 8
        assert np.all(np.isfinite(r.Fx)) and np.all(r.Ft <= p.mu * p.Fz * (1 + 1e-9))
    # a given initial field (Cattaneo-like, Fig. 4.2) starts with the carcass in equilibrium (2.9)
    g = make_transient_grid(RECT_C, 30, 4)
    ini = InitialField.cattaneo(RECT_C, g, c=0.5)
    r = solve_transient(RECT_C, TransientInput.step(0.0, 0.1, 0.0), 0.1, grid=g, initial=ini)
    assert r.Fy[0] > 0.0 and np.allclose(r.delta, np.column_stack([r.Fx / RECT_C.Cx, r.Fy / RECT_C.Cy]))


# ============================================================================ numerics
def test_grid_convergence_fitted_order():
    """Transient forces converge at second order while the sliding direction is fixed (pure
    lateral slip: rigid against (4.17)-(4.19), compliant by self-convergence) and at first
    order when it rotates (spin), as the steady solver's return mapping does (PHYSICS.md)."""
    ns = np.array([20, 40, 80, 160])
    errs = []
    for n in ns:
        g = make_transient_grid(RECT, int(n), 2)
        r = solve_transient(RECT, TransientInput.step(0.0, 0.12, 0.0), 2 * A, grid=g, store="none")
        fy, _ = lateral_closed_forces(RECT, 0.12, r.s)
        errs.append(np.abs(r.Fy - fy).max())
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert order > 1.8, (order, errs)

    def self_order(sl, ns):
        vals = []
        for n in ns:
            r = solve_transient(RECT_C, TransientInput.step(*sl), 0.3, n_xi=n, n_eta=4, store="none")
            vals.append(r.Fy[-1])
        d = np.abs(np.diff(vals))
        return -np.polyfit(np.log(ns[1:]), np.log(d), 1)[0]

    assert self_order((0.0, 0.1, 0.0), [20, 40, 80, 160]) > 1.8
    assert self_order((0.05, 0.1, 1.0), [80, 160, 320, 640]) > 0.8


@FAST
@given(
    sx=st.floats(-0.8, 0.8), sy=st.floats(-0.8, 0.8), phi=st.floats(-30.0, 30.0),
    shape=st.sampled_from(["rectangular", "elliptical"]), compliant=st.booleans(),
)  # fmt: skip
def test_friction_bound_always_holds(sx, sy, phi, shape, compliant):
    p = table_6_1(shape, compliant=compliant)
    prog = TransientInput.table(
        [0.0, 0.05, 0.15], sigma_x=[0.0, sx, -sx], sigma_y=[0.0, sy, sy], phi=[0.0, phi, 0.0]
    )
    r = solve_transient(p, prog, 0.2, n_xi=30, n_eta=6, store="none")
    assert np.all(r.Ft <= p.mu * p.Fz * (1.0 + 1e-9))


def test_full_sliding_reaches_the_bound():
    r = solve_transient(RECT, TransientInput.step(0.6, 0.8, 0.0), 2.5 * A, n_xi=40, n_eta=4, store="none")
    assert r.Ft[-1] == pytest.approx(MUFZ, rel=1e-9)
    assert np.all(r.Ft <= MUFZ * (1 + 1e-9))


@FAST
@given(
    sl=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-20.0, 20.0)),
    sl0=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-20.0, 20.0)),
    shape=st.sampled_from(["rectangular", "elliptical", "thin"]),
)
def test_transient_reaches_steady_state(sl, sl0, shape):
    p = THIN if shape == "thin" else table_6_1(shape)
    g = make_transient_grid(p, 30, 6)
    r = solve_transient(p, TransientInput.step(*sl), 2.2 * A, grid=g, initial=("steady", sl0))
    ux, uy, F = steady_field(p, g, *sl)
    scale = max(np.abs(ux).max(), np.abs(uy).max(), 1e-12)
    assert np.abs(r.ux[-1] - ux).max() <= 1e-12 * scale and np.abs(r.uy[-1] - uy).max() <= 1e-12 * scale
    assert np.allclose([r.Fx[-1], r.Fy[-1], r.Mz[-1]], F, rtol=1e-10, atol=1e-8)


# ============================================================================ result object
def test_result_fields_edges_and_export():
    g = make_transient_grid(ELL, 40, 10)
    r = solve_transient(ELL, TransientInput.ramp(0.0, 0.15, 2.0, length=0.05), 0.2, grid=g,
                        initial=("steady", (0.0, -0.1, 0.0)), store=4)  # fmt: skip
    assert isinstance(r, TransientResult)
    assert r.stored_steps[0] == 0 and r.stored_steps[-1] == r.s.size - 1
    assert np.all(np.diff(r.stored_steps)[:-1] == 4)
    f = r.fields_at(r.stored_s[3])
    assert f.ux.shape == g.shape and f.adhesion.dtype == bool
    assert np.allclose(f.qy, ELL.ky * f.uy)
    with pytest.raises(ValueError, match="not a stored distance"):
        r.fields_at(r.s[1])
    kinds = {e.kind for e in r.edges_at(r.stored_s[3])}
    assert {"leading", "trailing", "travelling", "sliding"} <= kinds
    # fields at s = 0: the steady state of the initial slip, with its sliding zone
    f0 = r.fields_at(0.0)
    assert (~f0.adhesion).any()
    d = r.to_dict(fields=[float(r.stored_s[2])])
    json.dumps(d)
    assert len(d["s"]) == r.s.size and d["fields"][0]["s"] == pytest.approx(r.stored_s[2])
    assert np.allclose(d["sigma_prime"], np.column_stack([r.sigma[:, 0], r.sigma[:, 1]]))
    # vs and the excess are regenerated from the previous step: identical for any storage
    full = solve_transient(ELL, TransientInput.ramp(0.0, 0.15, 2.0, length=0.05), 0.2, grid=g,
                           initial=("steady", (0.0, -0.1, 0.0)))  # fmt: skip
    for k, step in enumerate(r.stored_steps):
        for a_, b_ in zip(r.step_fields(step), full.step_fields(step)):
            assert np.array_equal(a_, b_)
        assert np.array_equal(r.excess[k], full.excess[step]) and np.array_equal(r.ux[k], full.ux[step])
    # the regenerated excess gives the kernel's adhesion share (second-order split as in steady)
    w = np.where(g.valid, g.weights, 0.0)
    share = np.array([(w * (full.excess[k] <= 0)).sum() / w.sum() for k in range(full.s.size)])
    assert np.abs(share - full.adhesion_fraction).max() < 0.05
    none = solve_transient(ELL, TransientInput.step(0, 0.1, 0), 0.05, grid=g, store="none")
    with pytest.raises(ValueError, match="no fields were stored"):
        none.fields_at(0.0)
    assert np.allclose(none.Fy, solve_transient(ELL, TransientInput.step(0, 0.1, 0), 0.05, grid=g).Fy)
    # the run ends at the first multiple of h >= distance
    assert none.s[-1] == pytest.approx(math.ceil(0.05 / g.h - 1e-9) * g.h)
