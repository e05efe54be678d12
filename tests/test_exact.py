"""Exact theory for large camber and turn spin (Ch. 5): closed forms against the numerical route,
the structure of the rectangle's solution (P1, P2, P3, continuity on C2, jump on C3), the ellipse
condition, the classic limit, transients (5.22)-(5.26) and limited friction (Sect. 5.2)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from patchviz.core import exact
from patchviz.core.closed import vanishing_sliding
from patchviz.core.grid import make_grid
from patchviz.core.params import table_6_1
from patchviz.core.steady import solve_numerical

RECT = table_6_1("rectangular")
ELL = table_6_1("elliptical")
RECT_INF = replace(RECT, mu=math.inf)
ELL_INF = replace(ELL, mu=math.inf)
PG, PP = 3.0, 0.333  # Figs. 5.3/5.4: ϕ = 3.33 1/m, χγ = 0.9


def fitted_order(h: np.ndarray, err: np.ndarray) -> float:
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


# ------------------------------------------------------------------------------- kinematics
def test_trajectories_are_circles_about_the_cambering_centre() -> None:
    """(2.12) integrated is a circle about Cγ = (0, 1/ϕγ) (5.10), (5.15a): the numerical step
    keeps Γ(x) = x² + (y − 1/ϕγ)² and moves at v̄t."""
    x0, y0 = 0.07, 0.02
    s = np.linspace(0.0, 0.15, 31)
    x, y = exact.advance(x0, y0, PG, s)
    c = exact.cambering_centre(PG)
    r = np.hypot(x - c[0], y - c[1])
    assert np.ptp(r) < 1e-14
    # velocity by central differences = (2.12)
    ds = 1e-6
    xp, yp = exact.advance(x0, y0, PG, ds)
    xm, ym = exact.advance(x0, y0, PG, -ds)
    vx, vy = exact.bristle_velocity(x0, y0, PG)
    assert np.isclose((xp - xm) / (2 * ds), vx, rtol=1e-8)
    assert np.isclose((yp - ym) / (2 * ds), vy, rtol=1e-8)
    # ϕγ = 0: straight, x0 − s
    xs, ys = exact.advance(x0, y0, 0.0, s)
    np.testing.assert_allclose(xs, x0 - s, atol=1e-16)
    np.testing.assert_allclose(ys, y0, atol=1e-16)


def test_trajectory_polylines_lie_in_the_patch() -> None:
    for p in (RECT, ELL):
        lines = exact.trajectories(p, PG, n=9)
        assert len(lines) >= 7
        for ln in lines:
            assert np.all(np.isfinite(ln))
            assert np.all(exact.inside(p, ln[:, 0], ln[:, 1], tol=1e-6))
            c = exact.cambering_centre(PG)
            assert np.ptp(np.hypot(ln[:, 0] - c[0], ln[:, 1] - c[1])) < 1e-12


# ------------------------------------------------------------------------------- admissibility
def test_admissibility_errors_name_the_parameter() -> None:
    with pytest.raises(ValueError, match="thin"):
        exact.check_admissible(replace(RECT, thin=True), 1.0)
    with pytest.raises(ValueError, match=r"phi_gamma = 25 .*\|phi_gamma\| < 1/b = 20"):
        exact.check_admissible(RECT, 25.0)
    with pytest.raises(ValueError, match="mu = inf"):
        exact.solve_exact_closed_form(RECT, 0.1, 0.0, PG, PP)


def test_ellipse_condition() -> None:
    """a² <= b(b + 1/|ϕγ|) (Sect. 5.1.3.2): here |ϕγ| <= b/(a² − b²) = 16 1/m."""
    lim = ELL.b / (ELL.a**2 - ELL.b**2)
    assert exact.ellipse_condition(ELL, 0.99 * lim)
    assert exact.ellipse_condition(ELL, -0.99 * lim)
    assert not exact.ellipse_condition(ELL, 1.01 * lim)
    assert exact.ellipse_condition(ELL, 0.0)
    with pytest.raises(ValueError, match=r"a\^2 <= b\(b \+ 1/\|phi_gamma\|\)"):
        exact.solve_exact_closed_form(ELL_INF, 0.0, 0.1, 1.05 * lim, 0.0, n_xi=20, n_eta=8)
    # auto falls back to the numerical route, which still solves it
    r = exact.solve_exact(ELL_INF, 0.0, 0.1, 1.05 * lim, 0.0, grid=make_grid(ELL_INF, 30, 12), method="auto")
    assert r.method == "numerical" and np.isfinite(r.Fy)
    assert r.notes and "numerical route" in r.notes[0] and "a^2 <= b(b + 1/|phi_gamma|)" in r.notes[0]
    # inside the condition the ellipse is a single domain
    r = exact.solve_exact(
        ELL_INF, 0.0, 0.1, 0.9 * lim, 0.0, grid=make_grid(ELL_INF, 30, 12), method="numerical"
    )
    assert np.all(r.domains == 1)


# ------------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("p", [RECT_INF, ELL_INF], ids=["rectangle", "ellipse"])
@pytest.mark.parametrize("pg, pp", [(PG, PP), (-PG, PP), (5.0, 0.0), (0.0, 2.0), (2.0, -1.5)])
def test_numerical_route_converges_to_the_closed_form_at_second_order(p, pg, pp) -> None:
    """The march along the circles against (5.16)-(5.43) on the same nodes: its step integrates
    (5.4c) exactly, so the field error is the interpolation's to the nodes, which falls at
    least as h² (round-off where the nodes lie on the samples: straight rows of the rectangle),
    and so does the force difference."""
    hs, errs, ferr = [], [], []
    for n in (24, 48, 96):
        g = make_grid(p, n, 16)
        rn = exact.solve_exact_numerical(p, 0.05, 0.08, pg, pp, grid=g)
        rc = exact.solve_exact_closed_form(p, 0.05, 0.08, pg, pp, grid=g)
        same = rn.domains == rc.domains
        assert same.mean() > 0.99  # a step may graze a corner circle near C3: O(h²) nodes
        e = np.hypot(rn.fields.ux - rc.fields.ux, rn.fields.uy - rc.fields.uy)[same]
        hs.append(exact.grid_step(g))
        errs.append(np.quantile(e, 0.99))
        ferr.append(abs(float(rn.Fy - rc.Fy)) + abs(float(rn.Fx - rc.Fx)))
    assert max(errs) < 1e-13 or fitted_order(np.array(hs), np.array(errs)) > 1.8
    assert ferr[-1] < 1e-2 or fitted_order(np.array(hs), np.array(ferr)) > 1.7


def test_closed_form_solves_the_pde_and_the_boundary_condition() -> None:
    """Du/Ds = σ + Aϕ x + Aϕψ u (5.1) along v̄t (2.12), checked by a directional difference; u = 0
    where the bristles enter (5.2)."""
    sx, sy = 0.04, -0.07
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.06, 0.06, 400)
    y = rng.uniform(-0.04, 0.04, 400)
    d = 1e-6
    c0 = exact.closed_form_fields(RECT_INF, sx, sy, PG, PP, x, y)
    xf, yf = exact.advance(x, y, PG, d)
    xb, yb = exact.advance(x, y, PG, -d)
    cf = exact.closed_form_fields(RECT_INF, sx, sy, PG, PP, xf, yf)
    cb = exact.closed_form_fields(RECT_INF, sx, sy, PG, PP, xb, yb)
    ok = (cf["domain"] == c0["domain"]) & (cb["domain"] == c0["domain"])
    dux = (cf["ux"] - cb["ux"]) / (2 * d)
    duy = (cf["uy"] - cb["uy"]) / (2 * d)
    ph = PG + PP
    rhs_x = sx - ph * y - PP * c0["uy"]
    rhs_y = sy + ph * x + PP * c0["ux"]
    assert ok.mean() > 0.95
    np.testing.assert_allclose(dux[ok], rhs_x[ok], atol=1e-6)
    np.testing.assert_allclose(duy[ok], rhs_y[ok], atol=1e-6)
    # BC: at the entry points Σ = 0 and u = 0
    e = exact.entry_points(RECT_INF, PG, x, y)
    at = exact.closed_form_fields(RECT_INF, sx, sy, PG, PP, e.x0, e.y0)
    assert np.abs(at["Sigma"]).max() < 1e-12
    assert np.abs(at["ux"]).max() < 1e-12 and np.abs(at["uy"]).max() < 1e-12


def test_rectangle_domains_continuity_on_C2_and_jump_on_C3() -> None:
    """(5.31)-(5.34): P2 lies between C1 and C2, P3 between C3 and C4 (x < 0); the deflection is
    continuous across C2 (P1-P2) and discontinuous across C3 (Fig. 5.2)."""
    p, pg = RECT_INF, PG
    a, b, c = p.a, p.b, 1.0 / pg
    R1 = b - c
    R2 = math.hypot(R1, a)
    R3 = b + c

    # points on C2 and C3 at given x, just inside/outside
    def on_circle(R: float, x: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
        r = abs(R) + np.array([-eps, eps])
        return np.full(2, x), c - np.sqrt(r**2 - x**2)

    x2, y2 = on_circle(R2, 0.02, 1e-9)
    f2 = exact.closed_form_fields(p, 0.03, 0.05, pg, PP, x2, y2)
    assert set(f2["domain"].tolist()) == {1, 2}
    assert abs(f2["ux"][0] - f2["ux"][1]) < 1e-7 and abs(f2["uy"][0] - f2["uy"][1]) < 1e-7
    x3, y3 = on_circle(R3, -0.03, 1e-9)
    f3 = exact.closed_form_fields(p, 0.03, 0.05, pg, PP, x3, y3)
    assert f3["domain"].tolist() == [1, 3]
    jump = math.hypot(f3["ux"][0] - f3["ux"][1], f3["uy"][0] - f3["uy"][1])
    assert jump > 1e-3  # a bristle that crossed the patch against one that just entered
    assert f3["Sigma"][0] - f3["Sigma"][1] > 0.05  # entered at x = a against near (0, −b)
    # negative camber mirrors the domains: P2 at y = −b
    fm = exact.closed_form_fields(p, 0.0, 0.0, -pg, 0.0, x2, -y2)
    assert set(fm["domain"].tolist()) == {1, 2}


def test_domains_of_the_numerical_route_match_the_closed_form_partition() -> None:
    g = make_grid(RECT_INF, 80, 32)
    rn = exact.solve_exact_numerical(RECT_INF, 0.0, 0.0, PG, PP, grid=g)
    cf = exact.entry_points(RECT_INF, PG, g.x, g.y)
    assert (rn.domains == cf.domain).mean() > 0.995
    for d in (1, 2, 3):
        assert np.any(cf.domain == d)
    np.testing.assert_allclose(
        rn.travel[cf.domain == rn.domains], cf.Sigma[cf.domain == rn.domains], atol=1e-9
    )


# ------------------------------------------------------------------------------- classic limit
def test_exact_tends_to_classic_as_the_spins_vanish() -> None:
    """ϕγ, ϕψ → 0 (PHYSICS.md): the exact theory's difference from the classic one vanishes
    faster than the spin effect itself; exactly at ϕγ = ϕψ = 0 they coincide. With pure camber
    spin the relative difference is of first order in ϕγ: the domain P3 (5.31c) behind the
    jump on C3, a sliver ϕγx²/2 wide along the far side at the rear, starts again from ζ = 0
    (measured 0.93, 0.47, 0.24 % at ϕγ = 0.6, 0.3, 0.15 1/m, on the forces' quadrature along the
    circles about Cγ; the midpoint rule over 20 rows, whose first row lies 2.5 mm from the
    side, did not see the sliver and gave a second-order difference)."""
    g = make_grid(RECT_INF, 60, 20)
    diffs, eps = [], np.array([0.2, 0.1, 0.05])
    for e in eps:
        pg, pp = 3.0 * e, 0.0
        rx = exact.solve_exact_closed_form(RECT_INF, 0.0, 0.0, pg, pp, grid=g, fields=False)
        rc = solve_numerical(RECT_INF, 0.0, 0.0, pg + pp, grid=g, fields=False)
        diffs.append(abs(float(rx.Fy - rc.Fy)) / abs(float(rc.Fy)))
    assert fitted_order(eps, np.array(diffs)) > 0.9  # relative difference O(ϕγ): absolute O(ϕγ²)
    assert diffs[-1] < 3e-3
    # with translational slip and turn spin the rotation term χψAϕu keeps a first-order difference
    diffs = []
    for e in eps:
        rx = exact.solve_exact_closed_form(RECT_INF, 0.05, 0.1, 3.0 * e, 0.333 * e, grid=g, fields=False)
        rc = exact.solve_exact_closed_form(RECT_INF, 0.05, 0.1, 0.0, 0.0, grid=g, fields=False)
        ref = solve_numerical(RECT_INF, 0.05, 0.1, 3.333 * e, grid=g, fields=False)
        diffs.append(abs(float(rx.Fy - ref.Fy)))
        lin = vanishing_sliding(RECT_INF, np.asarray(0.05), np.asarray(0.1), np.asarray(0.0))
        assert abs(float(rc.Fy - lin.Fy)) < 1e-9 * RECT.C_sigma  # (3.17) at zero spin
    assert fitted_order(eps, np.array(diffs)) > 0.9
    # limited friction, zero spin: the exact numerical route equals the classic march's steady state
    for p in (RECT, ELL):
        gg = make_grid(p, 100, 20)
        rx = exact.solve_exact_numerical(p, 0.1, 0.05, 0.0, 0.0, grid=gg, fields=False)
        rc = solve_numerical(p, 0.1, 0.05, 0.0, grid=gg, fields=False)
        assert abs(float(rx.Fx - rc.Fx)) < 2e-3 * p.Fz and abs(float(rx.Fy - rc.Fy)) < 2e-3 * p.Fz


# ------------------------------------------------------------------------------- transient
@pytest.mark.parametrize("p", [RECT_INF, ELL_INF], ids=["rectangle", "ellipse"])
def test_transient_matches_5_24_and_reaches_the_steady_state(p) -> None:
    g = make_grid(p, 40, 16)
    r = exact.solve_exact_transient(p, [0.0], 0.05, 0.1, PG, PP, 0.3, n_out=31, grid=g)
    for k in (3, 8, 15):
        cf = exact.transient_closed_form(p, 0.05, 0.1, PG, PP, g.x, g.y, float(r.s[k]))
        assert np.mean(cf["transient"] == (r.age[k] < 0)) > 0.99
        err = np.hypot(cf["ux"] - r.ux[k], cf["uy"] - r.uy[k])
        assert np.quantile(err, 0.99) < 5e-6
    st = exact.solve_exact_closed_form(p, 0.05, 0.1, PG, PP, grid=g)
    longest = float(np.max(st.travel))
    done = r.s > longest + 1e-9
    assert done.any()
    np.testing.assert_allclose(r.Fy[done], float(st.Fy), rtol=1e-3)  # O(h²) of the integration
    np.testing.assert_allclose(r.Fx[done], float(st.Fx), rtol=1e-3)
    assert np.ptp(r.Fy[done]) < 1e-4 * abs(float(st.Fy))  # and it no longer changes
    assert r.Fy[0] == 0.0


def test_transient_from_the_steady_state_of_other_slips() -> None:
    """(5.24) with u_t0 = the steady state of (σ, ϕγ, ϕψ)⁰ (IC (5.3))."""
    p = RECT_INF
    g = make_grid(p, 40, 16)
    i0 = (0.0, -0.1, PG, PP)
    r = exact.solve_exact_transient(
        p, [0.0], 0.05, 0.1, PG, PP, 0.3, n_out=31, grid=g, initial=("steady", i0)
    )

    def u0(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = exact.closed_form_fields(p, *i0, x, y)
        return c["ux"], c["uy"]

    for k in (0, 4, 10):
        cf = exact.transient_closed_form(p, 0.05, 0.1, PG, PP, g.x, g.y, float(r.s[k]), u0=u0)
        err = np.hypot(cf["ux"] - r.ux[k], cf["uy"] - r.uy[k])
        assert np.quantile(err, 0.99) < 1e-5
    st0 = exact.solve_exact_closed_form(p, *i0, grid=g)
    assert abs(r.Fy[0] - float(st0.Fy)) < 1e-3 * abs(float(st0.Fy))


def _characteristic_solution(x, y, S, program):
    """(5.22), (5.23) for varying inputs by a second route: scipy integrates the trajectory ODE
    (2.12) backwards from (x, S) to its entry (or s = 0), then (5.4c) forwards."""
    sxf, syf, pgf, ppf = program

    def back(s, z):
        return [-(-1.0 + pgf(s) * z[1]), -(-pgf(s) * z[0])]

    def out_event(s, z):
        return 1.0 - max(abs(z[0]) / RECT.a, abs(z[1]) / RECT.b)

    out_event.terminal = True
    # integrate in τ = S − s (backwards in s)
    sol = solve_ivp(lambda t, z: back(S - t, z), (0.0, S), [x, y], events=out_event, rtol=1e-11, atol=1e-13)
    t_end = sol.t_events[0][0] if sol.t_events[0].size else S
    start = sol.y_events[0][0] if sol.t_events[0].size else sol.y[:, -1]
    s0 = S - t_end

    def fwd(s, z):
        X, Y, zx, zy = z
        pg, pp = pgf(s), ppf(s)
        ph = pg + pp
        return [-1.0 + pg * Y, -pg * X, -pp * zy + sxf(s) - ph * Y, pp * zx + syf(s) + ph * X]

    sol2 = solve_ivp(fwd, (s0, S), [start[0], start[1], 0.0, 0.0], rtol=1e-11, atol=1e-14)
    return sol2.y[2, -1], sol2.y[3, -1]


def test_transient_with_varying_camber_and_slip_against_the_characteristics() -> None:
    """Varying inputs (5.22), (5.23): a camber ramp with a sine lateral slip, against scipy."""
    p = RECT_INF
    knots = np.linspace(0.0, 0.2, 41)
    pg = np.interp(knots, [0.0, 0.1, 0.2], [0.0, 4.0, 4.0])
    sy = 0.05 * np.sin(2 * np.pi * knots / 0.1)
    sx = np.full_like(knots, 0.02)
    pp = np.full_like(knots, 0.5)

    def f(v):
        return lambda s: float(np.interp(s, knots, v))

    prog = (f(sx), f(sy), f(pg), f(pp))
    rng = np.random.default_rng(3)
    g0 = make_grid(p, 20, 10)
    pick = [(int(j), int(i)) for j, i in zip(rng.integers(0, 10, 10), rng.integers(0, 21, 10))]
    ref = {(k, j, i): _characteristic_solution(g0.x[j, i], g0.y[j, i], 0.1 * k / 2, prog)
           for k in (2, 4) for j, i in pick}  # fmt: skip
    hs, errs = [], []
    for m in (1, 2, 4):
        g = make_grid(p, 20 * m, 10)
        r = exact.solve_exact_transient(p, knots, sx, sy, pg, pp, 0.2, n_out=5, grid=g)
        e = [
            math.hypot(ux - r.ux[k][j, i * m], uy - r.uy[k][j, i * m]) for (k, j, i), (ux, uy) in ref.items()
        ]
        hs.append(1.0 / m)
        errs.append(max(e))
    # the kernel samples the program with its step (σ linear, ϕ piecewise constant): second order
    assert fitted_order(np.array(hs), np.array(errs)) > 1.7
    assert errs[-1] < 3e-6


def test_exact_transient_rejects_a_compliant_carcass_and_a_run_too_big_to_store() -> None:
    with pytest.raises(ValueError, match="rigid carcass"):
        exact.solve_exact_transient(table_6_1("rectangular", compliant=True), [0.0], 0.0, 0.1, 1.0, 0.0, 0.1)
    with pytest.raises(
        ValueError, match=r"transient\.n_out = 20001 .*valid range: n_out \* nodes <= 4000000"
    ):
        exact.solve_exact_transient(RECT, [0.0], 0.0, 0.1, 1.0, 0.0, 0.1, n_out=20001, n_xi=100, n_eta=40)


# ------------------------------------------------------------------------------- limited friction
def test_limited_friction_tends_to_vanishing_sliding() -> None:
    g = make_grid(RECT, 60, 20)
    big = replace(RECT, mu=1e6)
    rn = exact.solve_exact_numerical(big, 0.05, 0.1, PG, PP, grid=g)
    rc = exact.solve_exact_closed_form(RECT_INF, 0.05, 0.1, PG, PP, grid=g)
    # the trailing-edge nodes carry no pressure (3.9), so any finite μ lets them slide to u = 0
    inner = np.s_[:, :-1]
    np.testing.assert_allclose(rn.fields.ux[inner], rc.fields.ux[inner], atol=1e-6)
    np.testing.assert_allclose(rn.fields.uy[inner], rc.fields.uy[inner], atol=1e-6)
    assert np.all(rn.fields.adhesion[inner])


def test_limited_friction_converges_with_the_grid() -> None:
    """Sect. 5.2 by the friction projection along the trajectories: forces converge (observed
    order about 1, the cost of sliding edges and the jump on C3 in the quadrature)."""
    ref = exact.solve_exact_numerical(RECT, 0.05, 0.05, PG, PP, grid=make_grid(RECT, 320, 64), fields=False)
    hs, errs = [], []
    for n in (20, 40, 80):
        g = make_grid(RECT, n, 64)
        r = exact.solve_exact_numerical(RECT, 0.05, 0.05, PG, PP, grid=g, fields=False)
        hs.append(1.0 / n)
        errs.append(math.hypot(float(r.Fx - ref.Fx), float(r.Fy - ref.Fy)))
    assert fitted_order(np.array(hs), np.array(errs)) > 0.8
    assert errs[-1] < 5e-3 * RECT.Fz


@pytest.mark.parametrize("p", [RECT, ELL], ids=["rectangle", "ellipse"])
@pytest.mark.parametrize(
    "sx, sy, pg, pp",
    [(0.02, 0.03, PG, PP), (0.1, -0.05, -12.0, 1.0), (0.03, 0.02, 18.0, 0.0)],
    ids=["fig-5.3", "negative-camber", "large-camber"],
)
def test_march_node_fields_agree_with_the_traced_route(p, sx, sy, pg, pp) -> None:
    """Limited friction (μ = 1): the march's node fields (what the explorer draws) against the
    route that retraces every node's circle. Both are first order where the bristles slide
    (the return mapping with a rotating sliding direction, Sect. 5.2), so they may differ by
    O(h) there: the RMS difference is held below one cell's share h/2a = 1/n_ξ of the field,
    90 % of the nodes to a fifth of that, the adhesion masks differ on at most 2 % of the
    nodes (sliding edges shift by less than a cell) and the forces by less than 1e-3 μFz (a
    tenth of what either route's forces still miss at 40 × 16, about 1e-2 μFz)."""
    for n, m in ((40, 16), (80, 32)):
        g = make_grid(p, n, m)
        a = exact.solve_exact_numerical(p, sx, sy, pg, pp, grid=g)
        b = exact.solve_exact_traced(p, sx, sy, pg, pp, grid=g)
        d = np.hypot(a.fields.ux - b.fields.ux, a.fields.uy - b.fields.uy)
        u = np.hypot(b.fields.ux, b.fields.uy)
        assert math.sqrt(np.mean(d**2) / np.mean(u**2)) < 1.0 / n
        assert np.quantile(d, 0.9) < 0.2 / n * u.max()
        assert np.mean(a.fields.adhesion != b.fields.adhesion) <= 0.02
        assert np.array_equal(a.domains, b.domains)
        for f in ("Fx", "Fy"):
            assert abs(float(getattr(a, f) - getattr(b, f))) < 1e-3 * p.mu * p.Fz
        assert abs(float(a.Mz - b.Mz)) < 1e-3 * p.mu * p.Fz * p.a


def test_figs_5_3_and_5_4_classic_against_exact() -> None:
    """Sect. 5.2: at ϕ = 3.33 < ϕcr = 4 1/m and χγ = 0.9 the two theories differ lightly, more at
    low translational slip, and agree better on the ellipse than on the rectangle."""
    assert RECT.phi_cr == pytest.approx(4.0)
    assert RECT.kx == pytest.approx(2.67e7, rel=2e-3) and ELL.kx == pytest.approx(4.52e7, rel=2e-3)
    sxs = np.linspace(-0.5, 0.5, 21)
    out = {}
    for p in (RECT, ELL):
        g = make_grid(p, 48, 16)
        dev = []
        for sy in (0.02, 0.3):
            e = exact.solve_exact_numerical(p, sxs, sy, PG, PP, grid=g)
            c = solve_numerical(p, sxs, sy, PG + PP, grid=g)
            dev.append(max(np.abs(e.Fx - c.Fx).max(), np.abs(e.Fy - c.Fy).max()) / p.Fz)
            assert np.all(np.hypot(e.Fx, e.Fy) <= p.mu * p.Fz * (1 + 1e-12))
        assert 0.002 < dev[0] < 0.08  # light, but visible
        assert dev[1] < dev[0]  # larger at the lower translational slip
        e = exact.solve_exact_numerical(p, sxs, 0.02, PG, PP, grid=g)
        c = solve_numerical(p, sxs, 0.02, PG + PP, grid=g)
        out[p.shape] = (np.abs(e.Fy - c.Fy).max(), np.abs(e.Mz - c.Mz).max())
    assert out["elliptical"][0] < out["rectangular"][0]
    assert out["elliptical"][1] < out["rectangular"][1]


_slip = st.floats(-0.8, 0.8, allow_nan=False)
_pg = st.floats(-12.0, 12.0, allow_nan=False)
_pp = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=25, deadline=None)
@given(sx=_slip, sy=_slip, pg=_pg, pp=_pp, ell=st.booleans())
@example(sx=0.0, sy=2.443326592459649e-12, pg=0.0, pp=0.0, ell=False)  # a trial below the tolerance at qz = 0
def test_friction_bound_symmetry_and_adhesion_mask(sx, sy, pg, pp, ell) -> None:
    """|Ft| <= μFz; mirror symmetry y → −y (σy, ϕγ, ϕψ → −σy, −ϕγ, −ϕψ: Fx even, Fy and Mz odd);
    the adhesion mask is |K u| <= μqz and sliding bristles sit on the friction limit."""
    p = ELL if ell else RECT
    g = make_grid(p, 24, 10)
    r = exact.solve_exact_numerical(p, sx, sy, pg, pp, grid=g)
    m = exact.solve_exact_numerical(p, sx, -sy, -pg, -pp, grid=g)
    assert float(r.Ft) <= p.mu * p.Fz * (1 + 1e-9)
    tol = 1e-7 * p.Fz
    assert (
        abs(float(r.Fx - m.Fx)) < tol
        and abs(float(r.Fy + m.Fy)) < tol
        and abs(float(r.Mz + m.Mz)) < tol * 0.1
    )
    q = np.hypot(r.fields.qx, r.fields.qy)
    lim = p.mu * g.qz_march
    assert np.all(q <= lim * (1 + 1e-9) + 1e-6)
    slide = ~r.fields.adhesion
    np.testing.assert_allclose(q[slide], lim[slide], rtol=1e-9, atol=1e-6)
    for a in (r.Fx, r.Fy, r.Mz, r.fields.ux, r.fields.uy, r.fields.vs):
        assert np.all(np.isfinite(a))


@settings(max_examples=12, deadline=None)
@given(sx=st.floats(-0.3, 0.3), sy=st.floats(-0.3, 0.3), pg=st.floats(-8.0, 8.0), pp=st.floats(-4.0, 4.0))
def test_transient_reaches_the_steady_state(sx, sy, pg, pp) -> None:
    """Constant inputs with limited friction: once every bristle has been replaced (s beyond the
    longest path through the patch) the transient equals the steady state of the same route."""
    p = RECT
    g = make_grid(p, 20, 8)
    r = exact.solve_exact_transient(p, [0.0], sx, sy, pg, pp, 0.4, n_out=9, grid=g)
    s_ = exact.solve_exact_numerical(
        p, sx, sy, pg, pp, grid=g, step=r.s[1] / math.ceil(r.s[1] / exact.grid_step(g))
    )
    assert np.all(np.hypot(r.Fx, r.Fy) <= p.mu * p.Fz * (1 + 1e-9))
    tail = r.s >= 0.3
    tol = 5e-3 * p.mu * p.Fz  # coarse 20x8 grid: with spin the return mapping is first order in the step
    assert np.all(np.abs(r.Fx[tail] - float(s_.Fx)) < tol) and np.all(np.abs(r.Fy[tail] - float(s_.Fy)) < tol)


def test_a_batch_reuses_the_traced_paths_without_changing_a_bit() -> None:
    """The kernel traces the entry points once per ϕγ and reuses them along a batch; every batch
    point equals its own solve exactly, also where ϕγ changes along the batch."""
    g = make_grid(RECT, 20, 8)
    sx = np.array([-0.2, 0.0, 0.1, 0.3, 0.05])
    pg = np.array([3.0, 3.0, 1.0, 1.0, 3.0])
    batch = exact.solve_exact_numerical(RECT, sx, 0.05, pg, 0.333, grid=g, fields=True)
    for i in range(sx.size):
        one = exact.solve_exact_numerical(RECT, sx[i], 0.05, pg[i], 0.333, grid=g)
        assert (float(one.Fx), float(one.Fy), float(one.Mz)) == (batch.Fx[i], batch.Fy[i], batch.Mz[i])
        assert np.array_equal(one.domains, batch.domains[i]) and np.array_equal(
            one.fields.uy, batch.fields.uy[i]
        )
