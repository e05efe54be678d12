"""Closed forms of Chapter 3 (patchviz.core.closed) against the book's printed values and against
independent brute-force routes written here: scipy quadrature of the local Coulomb fields over the
patch per (2.24) (both shapes), and a 1D return-mapping march for the thin tyre.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, quad_vec
from scipy.optimize import brentq

from patchviz.core import closed, make_grid, table_6_1
from patchviz.core.result import SteadyResult

RECT = table_6_1("rectangular")
ELL = table_6_1("elliptical")
THIN = table_6_1("rectangular", thin=True)
MUFZ = 3000.0
A = 0.075
MUFZA = MUFZ * A

G_RECT = make_grid(RECT, 40, 4)
G_ELL = make_grid(ELL, 40, 16)
G_THIN = make_grid(THIN, 120, 1)

SLOW = settings(max_examples=40, deadline=None)
slip = st.floats(-0.6, 0.6, allow_nan=False)


# ------------------------------------------------------------------------ brute-force routes
def patch_integral(params, q_fun, xi_kinks=None, eta_kinks=()):
    """(Fx, Fy, Mz) = ∫∫ (qx, qy, x qy − y qx) dA (2.24) by nested adaptive quadrature.

    ``q_fun(xi, eta)`` -> (qx, qy) in Pa, ``xi_kinks(eta)`` -> breakpoints along the row; rows are
    parametrised by η = b sin u on the ellipse (removes the √ at η = ±b).
    """
    a, b = params.a, params.b
    ell = params.shape == "elliptical"

    def row(eta):
        xL = a * math.sqrt(max(1.0 - (eta / b) ** 2, 0.0)) if ell else a
        pts = [p for p in (xi_kinks(eta) if xi_kinks else []) if 0.0 < p < 2.0 * xL]

        def f(xi):
            qx, qy = q_fun(xi, eta)
            return np.array([qx, qy, (xL - xi) * qy - eta * qx])

        if xL == 0.0:
            return np.zeros(3)
        return quad_vec(f, 0.0, 2.0 * xL, epsabs=0.0, epsrel=1e-13, points=pts or None)[0]

    if ell:
        upts = sorted(math.asin(min(abs(e) / b, 1.0)) * s for e in eta_kinks for s in (-1.0, 1.0))
        res = quad_vec(
            lambda u: row(b * math.sin(u)) * b * math.cos(u),
            -math.pi / 2,
            math.pi / 2,
            epsabs=0.0,
            epsrel=1e-12,
            points=upts or None,
        )[0]
    else:
        pts = sorted(e * s for e in eta_kinks for s in (-1.0, 1.0))
        res = quad_vec(row, -b, b, epsabs=0.0, epsrel=1e-12, points=pts or None)[0]
    return res


def qz_of(params, xi, eta):
    a, b = params.a, params.b
    xT = 2.0 * a * (math.sqrt(max(1.0 - (eta / b) ** 2, 0.0)) if params.shape == "elliptical" else 1.0)
    return params.qz_star / a**2 * xi * (xT - xi)


def brute_translational(params, sx, sy):
    """Local Coulomb field q = min(kσξ, μqz) σ̂ (adhesion grows linearly, the bound is concave)."""
    k, mu = params.k, params.mu
    s = math.hypot(sx, sy)
    hx, hy = sx / s, sy / s

    def q(xi, eta):
        m = min(k * s * xi, mu * qz_of(params, xi, eta))
        return m * hx, m * hy

    def kink(eta):
        g = lambda xi: k * s * xi - mu * qz_of(params, xi, eta)  # noqa: E731
        xT = (
            2.0 * params.a * (math.sqrt(1.0 - (eta / params.b) ** 2) if params.shape == "elliptical" else 1.0)
        )
        lo = xT * 1e-12
        return [brentq(g, lo, xT, xtol=1e-16, rtol=1e-15)] if g(lo) < 0.0 else []

    eta_k = []
    if params.shape == "elliptical":
        # rows in full sliding where the adhesion slope kσ exceeds the pressure slope at ξ = 0
        slope = lambda eta: k * s - mu * qz_of(params, 1e-9, eta) / 1e-9  # noqa: E731
        if slope(0.0) < 0.0:
            eta_k = [brentq(slope, 0.0, params.b * (1 - 1e-15), xtol=1e-16)]
    return patch_integral(params, q, kink, eta_k)


def march_1d(params, sy, phi, n=20000):
    """Thin tyre: exact-return-mapping march of (3.10)-(3.11) along ξ (η = 0), trapezoid (2.24)."""
    a, k, mu = params.a, params.k, params.mu
    xi = np.linspace(0.0, 2.0 * a, n + 1)
    h = xi[1] - xi[0]
    lim = mu * params.qz_star / a**2 * xi * (2.0 * a - xi) / k
    u = np.zeros(n + 1)
    ui = 0.0
    for i in range(n):
        ui = ui + sy * h + phi * h * (a - 0.5 * (xi[i] + xi[i + 1]))  # (3.11), exact over the cell
        ui = min(max(ui, -lim[i + 1]), lim[i + 1])  # Coulomb return mapping (2.2)
        u[i + 1] = ui
    w = np.full(n + 1, h)
    w[0] = w[-1] = h / 2
    q = k * u * 2.0 * params.b
    return float((q * w).sum()), float(((a - xi) * q * w).sum())


def brute_thin(params, sy, phi):
    """Thin tyre by quadrature: adhesion (3.13) from the leading edge until |k u| first reaches μqz
    (located by brentq), the friction bound with the trial's sign after that; re-adhesion where the
    adhesion slope ϕ(a − ξ) returns inside the bound's slope (pure spin)."""
    a, k, mu = params.a, params.k, params.mu
    L = lambda xi: mu * params.qz_star / a**2 * xi * (2.0 * a - xi) / k  # noqa: E731
    dL = lambda xi: mu * params.qz_star / a**2 * (2.0 * a - 2.0 * xi) / k  # noqa: E731
    # piece list of (start, end, function)
    pieces = []
    trial = lambda xi: sy * xi + 0.5 * phi * xi * (2.0 * a - xi)  # noqa: E731
    xs = np.linspace(0.0, 2.0 * a, 4001)[1:-1]
    over = np.abs(trial(xs)) > L(xs) * (1 + 1e-12)
    if not over.any():
        pieces.append((0.0, 2.0 * a, trial))
    elif over[0]:
        # sliding from the leading edge with the sign of the initial trial slope sy + ϕa
        sgn = math.copysign(1.0, sy + phi * a)
        # re-adhesion where the adhesion slope sy + ϕ(a − ξ) equals the bound slope (same sign)
        g = lambda xi: sgn * (sy + phi * (a - xi)) - dL(xi)  # noqa: E731
        if g(2.0 * a * (1 - 1e-12)) >= 0.0:
            pieces.append((0.0, 2.0 * a, lambda xi, s=sgn: s * L(xi)))
        else:
            xa = brentq(g, 0.0, 2.0 * a * (1 - 1e-12), xtol=1e-16)
            ua = sgn * L(xa)
            adh = lambda xi, xa=xa, ua=ua: ua + sy * (xi - xa) + phi * ((a - xa) ** 2 - (a - xi) ** 2) / 2  # noqa: E731
            h2 = lambda xi: abs(adh(xi)) - L(xi)  # noqa: E731
            grid = np.linspace(xa, 2.0 * a, 20001)[1:-1]
            vals = np.array([h2(x) for x in grid])
            j = np.flatnonzero(vals > 0.0)
            if j.size == 0:
                pieces += [(0.0, xa, lambda xi, s=sgn: s * L(xi)), (xa, 2.0 * a, adh)]
            else:
                xb = brentq(h2, grid[j[0] - 1], grid[j[0]], xtol=1e-16)
                s2 = math.copysign(1.0, adh(xb))
                pieces += [
                    (0.0, xa, lambda xi, s=sgn: s * L(xi)),
                    (xa, xb, adh),
                    (xb, 2.0 * a, lambda xi, s=s2: s * L(xi)),
                ]
    else:
        j = np.flatnonzero(over)[0]
        h1 = lambda xi: abs(trial(xi)) - L(xi)  # noqa: E731
        xb = brentq(h1, xs[j - 1], xs[j], xtol=1e-16)
        s2 = math.copysign(1.0, trial(xb))
        pieces += [(0.0, xb, trial), (xb, 2.0 * a, lambda xi, s=s2: s * L(xi))]
    F = M = 0.0
    for lo, hi, fun in pieces:
        v = quad_vec(lambda xi, f=fun: np.array([f(xi), (a - xi) * f(xi)]), lo, hi, epsabs=0, epsrel=1e-13)[0]
        F += 2.0 * params.b * k * v[0]
        M += 2.0 * params.b * k * v[1]
    return F, M


def field_integrals(res: SteadyResult):
    g, f = res.grid, res.fields
    w = g.trapezoid_weights()
    return (f.qx * w).sum(), (f.qy * w).sum(), ((f.x * f.qy - f.y * f.qx) * w).sum()


# ------------------------------------------------------------------------- parameters, book values
def test_table_6_1_derived_values():
    assert RECT.k == pytest.approx(2.67e7, rel=2e-3)
    assert ELL.k == pytest.approx(4.52e7, rel=2e-3)
    assert RECT.sigma_cr == pytest.approx(0.3, rel=1e-12)
    assert ELL.sigma_cr == pytest.approx(0.3, rel=1e-12)
    assert RECT.phi_cr == pytest.approx(4.0, rel=1e-12)
    assert THIN.phi_cr == pytest.approx(4.0, rel=1e-12)
    assert THIN.C_phi == pytest.approx(MUFZ / 4.0, rel=1e-12)


@pytest.mark.parametrize("sigma, pct", [(0.07, 55), (0.14, 85), (0.21, 97)])
def test_fig_3_1_force_fractions(sigma, pct):
    r = closed.translational(RECT, sigma, 0.0)
    theta = sigma / 0.3
    assert float(r.Ft_over_muFz) == pytest.approx(1.0 - (1.0 - theta) ** 3, rel=1e-13)
    assert round(100 * float(r.Ft_over_muFz)) == pct
    assert float(r.adhesion_fraction) == pytest.approx(1.0 - theta, rel=1e-13)  # λad/2a (3.28)
    # same along any direction (isotropic, (3.31a) along σ̂)
    r2 = closed.translational(RECT, sigma * 0.6, -sigma * 0.8)
    assert float(r2.Ft) == pytest.approx(float(r.Ft), rel=1e-13)


@pytest.mark.parametrize("phi, pct", [(3.0, 75.0), (15.0, 64.9), (30.0, 48.5)])
def test_fig_3_5_spin_force_fractions(phi, pct):
    r = closed.pure_spin(THIN, phi)
    assert round(100 * float(r.Fy) / MUFZ, 1) == pct
    assert float(closed.pure_spin(THIN, -phi).Fy) == -float(r.Fy)


def test_aligning_moment_peak_27_256_at_quarter_critical_slip():
    sy = np.linspace(-0.3, 0.3, 600001)
    r = closed.translational(RECT, 0.0, sy)
    i = int(np.argmax(r.Mz))
    assert float(r.Mz[i]) == pytest.approx(27.0 / 256.0 * MUFZA, rel=1e-9)
    assert sy[i] == pytest.approx(-0.3 / 4, abs=2e-6)  # maximum at σy = −σcr/4
    j = int(np.argmin(r.Mz))
    assert sy[j] == pytest.approx(0.3 / 4, abs=2e-6)
    assert float(r.Mz[j]) == pytest.approx(-27.0 / 256.0 * MUFZA, rel=1e-9)
    exact = closed.translational(RECT, 0.0, 0.075)
    assert float(exact.Mz) == pytest.approx(-27.0 / 256.0 * MUFZA, rel=1e-13)


def test_pure_spin_moment_asymptote_and_monotonicity():
    phi = np.geomspace(4.0, 4e7, 400)
    r = closed.pure_spin(THIN, phi)
    assert np.all(np.diff(r.Mz) > 0.0)
    assert float(r.Mz[-1]) == pytest.approx(0.375 * MUFZA, rel=1e-6)
    assert np.all(r.Mz < 0.375 * MUFZA)
    assert float(closed.pure_spin(THIN, -4e7).Mz) == pytest.approx(-0.375 * MUFZA, rel=1e-6)
    assert np.all(np.diff(r.Fy) < 0.0) and float(r.Fy[-1]) < 1e-2 * MUFZ


def test_pneumatic_trails():
    # (3.18) rectangle
    for sy, phi in [(0.01, 0.0), (0.02, 0.3), (-0.01, 0.5)]:
        r = closed.vanishing_sliding(RECT, 0.0, sy, phi)
        tp = (A * sy - 0.05**2 * phi) / (3 * sy + A * phi)
        assert float(r.trail) == pytest.approx(tp, rel=1e-12)
        assert float(closed.linear_trail(RECT, sy, phi)) == pytest.approx(tp, rel=1e-12)
    # (3.33): tp = a (1 − θ)³ / (3 − 3θ + θ²) for θ < 1, 0 beyond
    for sy in (0.03, 0.1, 0.25):
        th = sy / 0.3
        assert float(closed.translational(RECT, 0.0, sy).trail) == pytest.approx(
            A * (1 - th) ** 3 / (3 - 3 * th + th**2), rel=1e-12
        )
    assert float(closed.translational(RECT, 0.0, 0.35).trail) == 0.0


# --------------------------------------------------------------- closed forms vs brute force
@pytest.mark.parametrize("params", [RECT, ELL], ids=["rect", "ellipse"])
@pytest.mark.parametrize(
    "sx, sy", [(0.05, 0.1), (-0.12, 0.03), (0.0, -0.2), (0.02, 0.0), (0.2, 0.15), (0.3, -0.2)]
)
def test_translational_against_quadrature(params, sx, sy):
    r = closed.translational(params, sx, sy)
    fx, fy, mz = brute_translational(params, sx, sy)
    assert float(r.Fx) == pytest.approx(fx, rel=1e-10, abs=1e-9)
    assert float(r.Fy) == pytest.approx(fy, rel=1e-10, abs=1e-9)
    assert float(r.Mz) == pytest.approx(mz, rel=1e-9, abs=1e-10)


def test_ellipse_adhesion_fraction_exact():
    for sigma in (0.02, 0.1, 0.2, 0.29):
        th = sigma / 0.3

        def xs(eta, th=th):  # adhesion length of row η: kσξ = μqz (3.29), 0 in full sliding
            return max(2 * A * (math.sqrt(1 - (eta / 0.05) ** 2) - th), 0.0)

        area = quad(xs, -0.05, 0.05, points=[-0.05 * math.sqrt(1 - th**2), 0.05 * math.sqrt(1 - th**2)])[0]
        frac = area / (math.pi * A * 0.05)
        assert float(closed.translational(ELL, sigma, 0.0).adhesion_fraction) == pytest.approx(frac, rel=1e-9)


@pytest.mark.parametrize("params", [RECT, ELL, THIN], ids=["rect", "ellipse", "thin"])
@pytest.mark.parametrize("aniso", [1.0, 0.5])
def test_vanishing_sliding_against_quadrature(params, aniso):
    p = params.replace(mu=math.inf, kx=params.kx * aniso)
    sx, sy, phi = 0.01, -0.02, 0.5
    r = closed.vanishing_sliding(p, sx, sy, phi)

    def q(xi, eta):
        xL = p.a * math.sqrt(max(1 - (eta / p.b) ** 2, 0.0)) if p.shape == "elliptical" else p.a
        ux = sx * xi - phi * eta * xi  # (3.13)
        uy = sy * xi + phi * (xL - xi / 2) * xi
        return p.kx * ux, p.ky * uy

    if p.thin:  # line model: one row at η = 0, width 2b, no y lever
        v = quad_vec(
            lambda xi: np.array([*q(xi, 0.0), (p.a - xi) * q(xi, 0.0)[1]]),
            0.0,
            2 * p.a,
            epsabs=0,
            epsrel=1e-13,
        )[0]
        fx, fy, mz = 2 * p.b * v
    else:
        fx, fy, mz = patch_integral(p, q)
    assert float(r.Fx) == pytest.approx(fx, rel=1e-11)
    assert float(r.Fy) == pytest.approx(fy, rel=1e-11)
    assert float(r.Mz) == pytest.approx(mz, rel=1e-10)
    assert float(r.adhesion_fraction) == 1.0
    assert r.model == "vanishing_sliding"


@pytest.mark.parametrize("phi", [1.0, 3.0, 4.0, 4.5, 8.0, 15.0, 30.0, -15.0, -2.0])
def test_pure_spin_against_brute_force(phi):
    r = closed.pure_spin(THIN, phi)
    fy, mz = brute_thin(THIN, 0.0, phi)
    assert float(r.Fy) == pytest.approx(fy, rel=1e-9, abs=1e-9)
    assert float(r.Mz) == pytest.approx(mz, rel=1e-8, abs=1e-8)
    fy2, mz2 = march_1d(THIN, 0.0, phi)
    assert float(r.Fy) == pytest.approx(fy2, abs=1e-5 * MUFZ)
    assert float(r.Mz) == pytest.approx(mz2, abs=1e-5 * MUFZA)
    assert float(r.Fx) == 0.0


@pytest.mark.parametrize(
    "sy, phi",
    [(0.05, 1.5), (0.1, -2.0), (-0.12, 1.0), (0.2, 3.0), (-0.3, -3.5), (0.4, -3.0), (0.08, 3.9), (0.5, 2.0)],
)
def test_lateral_spin_against_brute_force_and_printed_351(sy, phi):
    r = closed.lateral_spin(THIN, sy, phi)
    fy, mz = brute_thin(THIN, sy, phi)
    assert float(r.Fy) == pytest.approx(fy, rel=1e-9, abs=1e-9)
    assert float(r.Mz) == pytest.approx(mz, rel=1e-8, abs=1e-8)
    fy2, mz2 = march_1d(THIN, sy, phi)
    assert float(r.Fy) == pytest.approx(fy2, abs=1e-5 * MUFZ)
    assert float(r.Mz) == pytest.approx(mz2, abs=1e-5 * MUFZA)
    # the printed (3.51a), (3.51b), (3.52) with σ̃cr (3.45)
    st_cr = 0.3 - A * abs(phi) * np.sign(sy * phi)
    t = abs(sy) / st_cr
    C_s, C_p = THIN.C_sigma, THIN.C_phi
    if t < 1:
        assert float(r.Fy) == pytest.approx(C_s * sy * (1 - t + t**2 / 3) + C_p * phi, rel=1e-12)
        assert float(r.Mz) == pytest.approx(-C_p * sy * (1 - 3 * t + 3 * t**2 - t**3), rel=1e-10)
        assert float(r.adhesion_fraction) == pytest.approx(1 - t, rel=1e-12)
    else:
        assert float(r.Fy) == pytest.approx(MUFZ * np.sign(sy), rel=1e-14)
        assert float(r.Mz) == 0.0


@pytest.mark.parametrize(
    "res",
    [
        closed.translational(RECT, 0.1, -0.12, make_grid(RECT, 800, 2)),
        closed.translational(ELL, 0.05, 0.1, make_grid(ELL, 400, 200)),
        closed.pure_spin(THIN, 15.0, make_grid(THIN, 2000, 1)),
        closed.lateral_spin(THIN, 0.1, -2.0, make_grid(THIN, 2000, 1)),
        closed.vanishing_sliding(ELL, 0.01, 0.02, 0.4, make_grid(ELL, 400, 200)),
    ],
    ids=["rect", "ellipse", "spin", "lateral_spin", "vanishing"],
)
def test_fields_integrate_to_the_forces(res):
    fx, fy, mz = field_integrals(res)
    assert fx == pytest.approx(float(res.Fx), abs=2e-4 * MUFZ)
    assert fy == pytest.approx(float(res.Fy), abs=2e-4 * MUFZ)
    assert mz == pytest.approx(float(res.Mz), abs=5e-4 * MUFZA)
    assert res.fields.ux.shape == (res.grid.n_eta, res.grid.n_xi + 1)


# ------------------------------------------------------------------------------- continuity
def test_continuity_at_the_critical_values():
    eps = 1e-9
    # rectangle σcr, both sides
    lo, hi = (
        closed.translational(RECT, 0.0, 0.3 * (1 - eps)),
        closed.translational(RECT, 0.0, 0.3 * (1 + eps)),
    )
    assert float(lo.Fy) == pytest.approx(MUFZ, rel=1e-12) and float(hi.Fy) == MUFZ
    assert abs(float(lo.Mz)) < 1e-12 * MUFZA and float(hi.Mz) == 0.0
    # ellipse σcr
    lo, hi = closed.translational(ELL, 0.3 * (1 - eps), 0.0), closed.translational(ELL, 0.3 * (1 + eps), 0.0)
    assert float(lo.Fx) == pytest.approx(MUFZ, rel=1e-10) and float(hi.Fx) == pytest.approx(MUFZ, rel=1e-14)
    lo = closed.translational(ELL, 0.0, 0.3 * (1 - 1e-4))
    assert abs(float(lo.Mz)) < 1e-6 * MUFZA
    # pure spin ϕcr
    lo, hi = closed.pure_spin(THIN, 4.0 * (1 - eps)), closed.pure_spin(THIN, 4.0 * (1 + eps))
    assert float(lo.Fy) == pytest.approx(float(hi.Fy), rel=1e-8)
    assert float(hi.Fy) == pytest.approx(MUFZ, rel=1e-8)
    assert abs(float(hi.Mz)) < 1e-8 * MUFZA and float(lo.Mz) == 0.0
    # lateral slip with spin at σ̃cr (both signs of σyϕ) and at σy = 0
    for phi in (2.0, -2.0, 3.9, -3.9):
        st_cr = 0.3 - A * phi  # σy > 0
        lo, hi = (
            closed.lateral_spin(THIN, st_cr * (1 - eps), phi),
            closed.lateral_spin(THIN, st_cr * (1 + eps), phi),
        )
        assert float(lo.Fy) == pytest.approx(MUFZ, rel=1e-8) and float(hi.Fy) == MUFZ
        assert abs(float(lo.Mz)) < 1e-12 * MUFZA and float(hi.Mz) == 0.0
        z = closed.lateral_spin(THIN, 1e-12, phi)
        s = closed.pure_spin(THIN, phi)
        assert float(z.Fy) == pytest.approx(float(s.Fy), abs=1e-6)
        assert float(z.Mz) == pytest.approx(float(s.Mz), abs=1e-6)


def test_large_friction_tends_to_the_linear_law():
    for params, args in ((RECT, (0.05, -0.1)), (ELL, (0.05, -0.1))):
        big = params.replace(mu=1e6)
        r = closed.translational(big, *args)
        lin = closed.vanishing_sliding(big, *args, 0.0)
        for f in ("Fx", "Fy", "Mz"):
            assert float(getattr(r, f)) == pytest.approx(float(getattr(lin, f)), rel=1e-5)
    big = THIN.replace(mu=1e6)
    r = closed.pure_spin(big, 20.0)
    assert float(r.Fy) == pytest.approx(float(closed.vanishing_sliding(big, 0, 0, 20.0).Fy), rel=1e-14)
    r = closed.lateral_spin(big, 0.1, 20.0)
    lin = closed.vanishing_sliding(big, 0.0, 0.1, 20.0)
    assert float(r.Fy) == pytest.approx(float(lin.Fy), rel=1e-5)
    assert float(r.Mz) == pytest.approx(float(lin.Mz), rel=1e-5)
    # μ = ∞ exactly: every closed form is the vanishing-sliding law
    inf = THIN.replace(mu=math.inf)
    assert closed.pure_spin(inf, 50.0).model == "vanishing_sliding"
    assert float(closed.translational(RECT.replace(mu=math.inf), 0.5, 0.0).Fx) == pytest.approx(
        RECT.C_sigma * 0.5
    )


# ------------------------------------------------------------------------------ properties
@SLOW
@given(sx=slip, sy=slip, shape=st.sampled_from([RECT, ELL]))
def test_force_bounded_and_symmetric(sx, sy, shape):
    r = closed.translational(shape, sx, sy)
    assert float(r.Ft) <= MUFZ * (1 + 1e-12)
    m = closed.translational(shape, sx, -sy)
    assert float(m.Fy) == pytest.approx(-float(r.Fy), rel=1e-12, abs=1e-9)
    assert float(m.Mz) == pytest.approx(-float(r.Mz), rel=1e-12, abs=1e-12)
    assert float(m.Fx) == pytest.approx(float(r.Fx), rel=1e-12, abs=1e-9)
    n = closed.translational(shape, -sx, sy)
    assert float(n.Fx) == pytest.approx(-float(r.Fx), rel=1e-12, abs=1e-9)
    assert float(n.Fy) == pytest.approx(float(r.Fy), rel=1e-12, abs=1e-9)


@SLOW
@given(sy=slip, phi=st.floats(-3.999, 3.999), phi_s=st.floats(-60.0, 60.0))
def test_thin_bounded_and_odd(sy, phi, phi_s):
    r = closed.lateral_spin(THIN, sy, phi)
    assert abs(float(r.Fy)) <= MUFZ * (1 + 1e-12)
    m = closed.lateral_spin(THIN, -sy, -phi)
    assert float(m.Fy) == pytest.approx(-float(r.Fy), rel=1e-12, abs=1e-9)
    assert float(m.Mz) == pytest.approx(-float(r.Mz), rel=1e-12, abs=1e-12)
    s = closed.pure_spin(THIN, phi_s)
    assert abs(float(s.Fy)) <= MUFZ * (1 + 1e-12)
    s2 = closed.pure_spin(THIN, -phi_s)
    assert float(s2.Fy) == -float(s.Fy) and float(s2.Mz) == -float(s.Mz)


def check_fields(res: SteadyResult):
    f, p = res.fields, res.params
    lim = p.mu * f.qz
    atol = 1e-12 * p.mu * p.qz_star
    qt = f.qt
    adh = f.adhesion
    assert np.all(qt[adh] <= lim[adh] * (1 + 1e-9) + atol)  # (2.2a)
    assert np.all(np.abs(qt[~adh] - lim[~adh]) <= lim[~adh] * 1e-9 + atol)  # (2.2b)
    assert np.all(f.vs[adh] == 0.0) and np.all(f.vs >= 0.0)
    assert np.all(np.isfinite(f.ux)) and np.all(np.isfinite(f.uy))


@SLOW
@given(sx=slip, sy=slip, which=st.sampled_from(["rect", "ellipse"]))
def test_translational_fields_obey_coulomb(sx, sy, which):
    params, grid = (RECT, G_RECT) if which == "rect" else (ELL, G_ELL)
    r = closed.translational(params, sx, sy, grid)
    check_fields(r)
    f = r.fields
    # independent criterion: the adhesion stress kσξ below / above the friction bound μqz
    trial = params.k * math.hypot(sx, sy) * f.xi
    lim = params.mu * f.qz
    assert np.all(f.adhesion[trial < lim * (1 - 1e-9)])
    assert not np.any(f.adhesion[trial > lim * (1 + 1e-9)])
    # sliding along σ̂ (3.27) and the moving speed positive inside the sliding zone
    if math.hypot(sx, sy) > 0:
        inner = ~f.adhesion & (f.qz > 0)
        assert np.all(f.vs[inner] > 0.0)


@SLOW
@given(sy=slip, phi=st.floats(-3.999, 3.999), phi_s=st.floats(-60.0, 60.0))
def test_thin_fields_obey_coulomb(sy, phi, phi_s):
    r = closed.lateral_spin(THIN, sy, phi, G_THIN)
    check_fields(r)
    s = closed.pure_spin(THIN, phi_s, G_THIN)
    check_fields(s)
    if abs(phi_s) > 4.0:
        f = s.fields
        assert not np.any(f.adhesion & (f.xi < A)) and np.all(f.adhesion[np.abs(f.xi - A) < 1e-12])


@SLOW
@given(sigma=st.floats(0.0, 0.8), d=st.floats(-1e-4, 1e-4), ang=st.floats(0.0, 2 * math.pi))
def test_ellipse_force_continuous_and_saturated(sigma, d, ang):
    c, s = math.cos(ang), math.sin(ang)
    r1 = closed.translational(ELL, sigma * c, sigma * s)
    s2 = max(sigma + d, 0.0)
    r2 = closed.translational(ELL, s2 * c, s2 * s)
    # |dFt/dσ| <= Cσ (slope at the origin): Lipschitz continuity
    assert abs(float(r2.Ft) - float(r1.Ft)) <= ELL.C_sigma * abs(s2 - sigma) * (1 + 1e-9) + 1e-9
    if sigma >= 0.3:
        assert float(r1.Ft) == pytest.approx(MUFZ, rel=1e-14)
        assert float(r1.Mz) == 0.0 and float(r1.adhesion_fraction) == 0.0
    else:
        assert float(r1.Ft) < MUFZ


# -------------------------------------------------------------------------------- edges
def test_edges():
    a, b = A, 0.05
    r = closed.translational(RECT, 0.0, 0.1, G_RECT)
    (sl,) = [e for e in r.edges if e.kind == "sliding"]
    assert np.allclose(sl.points[:, 0], a - 2 * a * (1 - 0.1 / 0.3))  # (3.28)
    assert {e.kind for e in r.edges} == {"leading", "trailing", "sliding"}
    # ellipse: the sliding edge lies on kσξ = μqz inside |y| < η*, on the leading edge beyond
    sigma = 0.15
    r = closed.translational(ELL, sigma, 0.0, G_ELL)
    (sl,) = [e for e in r.edges if e.kind == "sliding"]
    x, y = sl.points.T
    xL = a * np.sqrt(np.clip(1 - (y / b) ** 2, 0, None))
    xi = xL - x
    qz = ELL.qz_star / a**2 * xi * (2 * xL - xi)
    inside = np.abs(y) < b * math.sqrt(1 - 0.5**2) * (1 - 1e-9)
    assert np.allclose(ELL.k * sigma * xi[inside], ELL.mu * qz[inside], rtol=1e-9)
    assert np.allclose(xi[~inside], 0.0, atol=1e-15)
    # pure spin: two sliding edges and one adhesion edge
    r = closed.pure_spin(THIN, 15.0, G_THIN)
    xs2 = a * (1 + math.sqrt(2 / (1 + 15 / 4)))
    kinds = sorted(
        (e.kind, round(float(e.points[0, 0]), 12)) for e in r.edges if e.kind in ("sliding", "adhesion")
    )
    assert kinds == [("adhesion", 0.0), ("sliding", round(a - xs2, 12)), ("sliding", a)]
    assert [e.kind for e in closed.pure_spin(THIN, 3.0, G_THIN).edges] == ["leading", "trailing"]
    r = closed.lateral_spin(THIN, 0.1, 2.0, G_THIN)
    (sl,) = [e for e in r.edges if e.kind == "sliding"]
    assert sl.points[0, 0] == pytest.approx(a - 2 * a * (1 - 0.1 / (0.3 - a * 2.0)), rel=1e-12)  # (3.48)
    assert closed.vanishing_sliding(RECT, 0.1, 0, 0, G_RECT).edges[0].kind == "leading"


# ---------------------------------------------------------------------- dispatcher, metadata
def test_applicable():
    assert closed.applicable(RECT.replace(mu=math.inf), 0.1, 0.2, 3.0) == "vanishing_sliding"
    assert closed.applicable(RECT, 0.1, 0.2, 0.0) == "translational"
    assert closed.applicable(ELL, 0.1, 0.2, 0.0) == "translational"
    assert closed.applicable(THIN, 0.0, 0.0, 12.0) == "pure_spin"
    assert closed.applicable(THIN, 0.0, 0.1, 2.0) == "lateral_spin"
    assert closed.applicable(THIN, 0.0, 0.1, 5.0) is None
    assert closed.applicable(THIN, 0.1, 0.1, 1.0) is None
    assert closed.applicable(RECT, 0.0, 0.0, 1.0) is None
    assert closed.applicable(ELL, 0.0, 0.1, 1.0) is None
    aniso = RECT.replace(kx=RECT.kx * 2)
    assert closed.applicable(aniso, 0.1, 0.0, 0.0) is None
    assert closed.applicable(aniso, 0.0, 0.0, 0.0) == "vanishing_sliding"


def test_closed_form_errors_and_batches():
    with pytest.raises(
        ValueError, match=r"no closed form for phi = 2.0 1/m on a rectangular patch of finite width"
    ):
        closed.closed_form(RECT, 0.0, 0.1, 2.0)
    with pytest.raises(ValueError, match="elliptical"):
        closed.closed_form(ELL, 0.0, 0.0, 2.0)
    with pytest.raises(ValueError, match="anisotropic"):
        closed.closed_form(RECT.replace(ky=RECT.kx * 2), 0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match="supercritical"):
        closed.closed_form(THIN, 0.0, 0.1, 6.0)
    with pytest.raises(ValueError, match="supercritical"):
        closed.lateral_spin(THIN, [0.0, 0.1], 6.0)
    with pytest.raises(ValueError, match="sigma_x"):
        closed.closed_form(THIN, 0.1, 0.0, 1.0)
    with pytest.raises(ValueError, match="single closed form"):
        closed.closed_form(THIN, [0.1, 0.0], 0.0, [0.0, 8.0])
    with pytest.raises(ValueError, match="thin"):
        closed.pure_spin(RECT, 1.0)
    with pytest.raises(ValueError, match="finite"):
        closed.translational(RECT, np.nan, 0.0)
    with pytest.raises(ValueError, match="grid"):
        closed.translational(ELL, 0.1, 0.0, G_RECT)
    # pure-spin sweep through 0; σy sweep at constant subcritical ϕ through 0 and full sliding
    phi = np.linspace(-30, 30, 13)
    r = closed.closed_form(THIN, 0.0, 0.0, phi)
    assert r.model == "pure_spin" and r.Fy.shape == (13,)
    assert np.allclose(r.Fy, closed.pure_spin(THIN, phi).Fy, rtol=0, atol=0)
    sy = np.linspace(-0.5, 0.5, 11)
    sy[5] = 0.0
    r = closed.closed_form(THIN, 0.0, sy, 2.0)
    assert r.model == "lateral_spin"
    assert float(r.Fy[5]) == pytest.approx(THIN.C_phi * 2.0) and float(r.Mz[5]) == 0.0
    assert np.all(r.Fy[sy >= 0.3 - A * 2] == MUFZ) and np.all(r.Fy[sy <= -(0.3 + A * 2)] == -MUFZ)
    # σy = 0 with supercritical spin inside a lateral_spin array takes the pure-spin values
    r = closed.lateral_spin(THIN, [0.0, 0.0], [8.0, 2.0])
    assert float(r.Fy[0]) == pytest.approx(float(closed.pure_spin(THIN, 8.0).Fy), rel=1e-14)
    assert "3.43a" in r.equations
    assert closed.lateral_spin(THIN, 0.0, 8.0).model == "pure_spin"
    # ϕ = 0 is the pure lateral problem of Sect. 3.3 on the thin tyre
    sy = np.linspace(-0.4, 0.4, 17)
    a, b = closed.lateral_spin(THIN, sy, 0.0), closed.translational(THIN, 0.0, sy)
    assert np.allclose(a.Fy, b.Fy, rtol=1e-13) and np.allclose(a.Mz, b.Mz, rtol=1e-13, atol=1e-12)
    # translational sweep, 2D broadcast
    r = closed.closed_form(RECT, np.array([[0.0], [0.1]]), np.array([0.0, 0.1, 0.2]), 0.0)
    assert r.model == "translational" and r.Fx.shape == (2, 3) and r.sigma_y.shape == (2, 3)
    assert r.fields is None and r.edges == ()


def test_result_metadata():
    r = closed.closed_form(ELL, 0.1, 0.05, 0.0, grid=G_ELL)
    assert isinstance(r, SteadyResult)
    assert r.method == "closed_form" and r.model == "translational"
    assert {"3.29", "3.30", "3.24a"} <= set(r.equations)
    assert all(isinstance(e, str) for e in r.equations)
    assert r.Fx.shape == () and r.adhesion_fraction.shape == () and r.phi.shape == ()
    assert r.fields.qx.shape == G_ELL.shape and r.fields.eta.shape == G_ELL.shape
    # the fields carry the exact parabola (3.9) at the nodes
    xi, xiT = G_ELL.xi, G_ELL.xiT[:, None]
    assert np.allclose(r.fields.qz, ELL.qz_star / A**2 * xi * (xiT - xi), rtol=1e-13, atol=1e-9)
    assert r.grid is G_ELL
    assert "3.31a" in closed.translational(RECT, 0.1, 0.0).equations
    assert "3.51b" in closed.lateral_spin(THIN, 0.1, 1.0).equations
    assert "3.43b" in closed.pure_spin(THIN, 10.0).equations
    assert "3.15" in closed.vanishing_sliding(RECT, 0.1, 0, 0).equations
    assert "3.16" in closed.vanishing_sliding(ELL, 0.1, 0, 0).equations
    d = closed.pure_spin(THIN, 10.0, G_THIN).to_dict(fields=True)
    assert d["model"] == "pure_spin" and len(d["edges"]) == 5
    # row adhesion fraction from the mask agrees with the exact value (thin, pure spin)
    assert float(closed.pure_spin(THIN, 10.0, make_grid(THIN, 2000, 1)).adhesion_length()) == pytest.approx(
        A * math.sqrt(2 / (1 + 2.5)), rel=1e-3
    )
