"""Tests of patchviz.core.models: the Chapter 6 transient models (single contact point (6.4)-(6.26)
and two-regime (6.28)-(6.67)) behind one rhs signature, integrated with scipy.

Reference values are computed here independently (closed forms of Chapter 3, matrix exponentials,
finite differences, curve fits); the only literal numbers are the book's (Table 6.1, Fig. 6.2).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.optimize import curve_fit

from patchviz.core import closed, table_6_1
from patchviz.core import models as mdl
from patchviz.core import slips as sl

P = table_6_1("rectangular", compliant=True)  # Table 6.1
E = table_6_1("elliptical", compliant=True)
RIGID = table_6_1("rectangular")
MUFZ = P.mu * P.Fz
A = P.a
FAST = settings(max_examples=25, deadline=None)


def step(*sig):
    return mdl.SlipProgram.step(*sig)


def brush(params, sx, sy):
    """Brush steady state in pure translational slip, (3.31)/(3.32) (closed form)."""
    r = closed.translational(params, sx, sy)
    return float(r.Fx), float(r.Fy), float(r.Mz)


def params_with_chi(chi, base=P):
    """Table 6.1 with C'y chosen so that the enhanced relaxation ratio (6.55) is chi (C'x kept)."""
    lam_x = base.a + base.C_sigma / base.Cx  # (6.55)
    return base.replace(Cy=base.C_sigma / (lam_x / chi - base.a))


# ============================================================================ relaxation lengths
def test_table_6_1_relaxation_lengths_conventional_and_enhanced():
    lam = mdl.relaxation_lengths(P)  # (6.13): Cσ/C'
    assert np.allclose(np.diag(lam), [0.05, 0.125], rtol=1e-12)  # Table 6.1: λσx, λσy
    lam_e = mdl.enhanced_translational_relaxation_lengths(P)  # (6.55): a + Cσ/C'
    assert np.allclose(lam_e, np.diag([0.125, 0.2]), rtol=1e-12, atol=1e-15)
    assert np.allclose(np.diag(lam_e), P.a + np.diag(lam), rtol=1e-12)
    # χλ from the enhanced lengths: σχ = χλσcr = 0.1875 exceeds the 0.17 of Fig. 6.4, as the text says
    assert mdl.chi_lambda(P) == pytest.approx(0.625, rel=1e-12)
    assert mdl.transient_critical_slip(P) == pytest.approx(0.1875, rel=1e-12)
    assert mdl.transient_critical_slip(P) > math.hypot(0.12, 0.12) > 0.4 * P.sigma_cr


def test_enhanced_stiffness_rectangle_formulae():
    C = mdl.enhanced_stiffness(P)  # (6.48) from the sliding functions (6.38)-(6.41)
    Cs = P.C_sigma
    assert C[0, 0] == pytest.approx(P.Cx * Cs / (P.a * P.Cx + Cs), rel=1e-12)  # (6.53)
    assert C[1, 1] == pytest.approx(P.Cy * Cs / (P.a * P.Cy + Cs), rel=1e-12)  # (6.53)
    assert C[2, 2] == pytest.approx(P.C_phi + P.C_M_phi / P.a, rel=1e-12)  # (6.57), PHYSICS.md
    assert np.allclose(C - np.diag(np.diag(C)), 0.0, atol=1e-9)  # symmetric patch: diagonal (6.56)
    assert np.allclose(mdl.sliding_compliance(P) @ C, np.eye(3), atol=1e-12)  # (6.41) = (6.48)⁻¹
    # rigid carcass (S = 0): C'σ = A_P k = Cσ/a, λ' = a (the limit of (6.55))
    assert np.allclose(mdl.enhanced_slip_stiffness(RIGID), np.eye(2) * Cs / A, rtol=1e-12)
    assert np.allclose(np.diag(mdl.enhanced_translational_relaxation_lengths(RIGID)), A, rtol=1e-12)


def test_enhanced_stiffness_ellipse_and_thin_tyre():
    lam = np.diag(mdl.enhanced_translational_relaxation_lengths(E))
    assert np.allclose(lam, E.C_sigma / np.array([E.Cx, E.Cy]) + 8.0 * E.a / (3.0 * math.pi), rtol=1e-12)
    C = mdl.enhanced_stiffness(E)
    assert C[2, 2] == pytest.approx(E.C_phi + 15.0 * math.pi * E.C_M_phi / (32.0 * E.a), rel=1e-12)
    thin = table_6_1("rectangular", compliant=True, thin=True)
    assert mdl.enhanced_stiffness(thin)[2, 2] == pytest.approx(thin.C_phi, rel=1e-12)  # no lever y


def test_enhanced_relaxation_matrix_6_50():
    L = mdl.enhanced_relaxation_lengths(P)  # Λ' = C C'⁻¹ with C the Jacobian of (3.14)
    assert np.allclose(L[:2, :2], mdl.enhanced_translational_relaxation_lengths(P), rtol=1e-12)
    assert L[2, 2] == pytest.approx(P.C_M_phi / mdl.enhanced_stiffness(P)[2, 2], rel=1e-12)
    assert L[2, 2] == pytest.approx(P.a * P.b**2 / (P.a**2 + P.b**2), rel=1e-12)  # rectangle


def test_sliding_functions_theoretical_practical_geometrical():
    rates = (1.0e4, -2.0e4, 30.0)  # N/m, N/m, N·m/m
    s_t = mdl.sliding_functions(P, *rates)
    S = mdl.sliding_compliance(P)
    assert np.allclose(s_t, S @ np.array(rates), rtol=1e-12)  # (6.40)
    assert np.allclose(mdl.enhanced_stiffness(P) @ np.array(s_t), rates, rtol=1e-10)
    s_p = mdl.sliding_functions(P, *rates, slips="practical")
    assert np.allclose(s_p, s_t, rtol=1e-14)  # κ̌ = σ̌ (6.42)
    s_g = mdl.sliding_functions(P, *rates, slips="geometrical")
    assert np.allclose(s_g[:2], s_t[:2]) and s_g[2] == pytest.approx(
        P.Rr * s_t[2] / (1 - P.eps_gamma)
    )  # (6.45)


# ============================================================== generalised stiffnesses (6.7)-(6.26)
@pytest.mark.parametrize("params", [P, E], ids=["rectangle", "ellipse"])
def test_translational_stiffness_6_10_matches_finite_differences(params):
    pts = [(0.0, 0.0), (0.05, 0.0), (0.08, -0.11), (-0.2, 0.15), (0.25, 0.25), (0.4, -0.1)]
    h = 1e-6
    for sx, sy in pts:
        C = mdl.translational_stiffness(params, sx, sy)
        fd = np.zeros((2, 2))
        for j, d in enumerate(((h, 0.0), (0.0, h))):
            up = brush(params, sx + d[0], sy + d[1])
            dn = brush(params, sx - d[0], sy - d[1])
            fd[:, j] = (np.array(up[:2]) - np.array(dn[:2])) / (2 * h)
        assert np.allclose(C, fd, rtol=2e-5, atol=1e-4 * params.C_sigma), (sx, sy)
        assert np.allclose(C, C.T)  # conservative (6.10c)


def test_generalised_relaxation_lengths_relations():
    lam0 = mdl.relaxation_lengths(P)
    for slips in mdl.SLIP_SETS:  # (6.11), (6.24), (6.26): all equal the conventional matrix at the origin
        assert np.allclose(mdl.generalised_relaxation_lengths(P, 0.0, 0.0, slips=slips), lam0, rtol=1e-12)
    kx, ky = 0.06, 0.1
    sx, sy = sl.practical_to_theoretical(kx, ky)
    lam_s = mdl.generalised_relaxation_lengths(P, sx, sy)  # (6.7), (6.9)
    _, S = np.diag([P.Cx, P.Cy]), np.diag([1 / P.Cx, 1 / P.Cy])
    assert np.allclose(lam_s, S @ mdl.translational_stiffness(P, sx, sy), rtol=1e-12)
    lam_k = mdl.generalised_relaxation_lengths(P, kx, ky, slips="practical")
    grad = np.array([[1 / (1 + kx) ** 2, 0.0], [-ky / (1 + kx) ** 2, 1 / (1 + kx)]])  # ∇κσ (6.23a)
    assert np.allclose(lam_k, lam_s @ grad, rtol=1e-12)
    alpha = math.atan(ky)
    lam_g = mdl.generalised_relaxation_lengths(P, kx, alpha, slips="geometrical")
    assert np.allclose(lam_g[:, 0], lam_k[:, 0], rtol=1e-12)
    assert np.allclose(lam_g[:, 1], lam_k[:, 1] / math.cos(alpha) ** 2, rtol=1e-12)  # (6.25a)
    assert np.allclose(lam_g[:, 1], lam_k[:, 1] * (1 + ky**2), rtol=1e-12)  # (6.25b), κy squared


def test_generalised_relaxation_lengths_numerical_steady_model():
    """(6.7) from the general numerical brush solver and slips.theoretical_stiffness."""
    lam_num = mdl.generalised_relaxation_lengths(P, 0.06, 0.04, steady="numerical")
    lam_cf = mdl.generalised_relaxation_lengths(P, 0.06, 0.04)
    assert np.allclose(lam_num, lam_cf, rtol=0.0, atol=2e-3 * lam_cf.max())


# ================================================================================ slip functions
@pytest.mark.parametrize("params", [P, E], ids=["rectangle", "ellipse"])
def test_translational_slip_function_inverts_the_steady_state(params):
    theta = np.linspace(0.0, 0.999, 400)
    beta = np.linspace(-3.0, 3.0, 400)
    sx, sy = theta * params.sigma_cr * np.cos(beta), theta * params.sigma_cr * np.sin(beta)
    r = closed.translational(params, sx, sy)
    a, b = mdl.translational_slip_function(params, r.Fx, r.Fy)  # (6.52)
    assert np.allclose(a, sx, atol=1e-8) and np.allclose(b, sy, atol=1e-8)
    if params.shape == "rectangular":  # (6.52) literally
        Ft = np.hypot(r.Fx, r.Fy)
        mag = params.sigma_cr * (1 - (1 - Ft / MUFZ) ** (1 / 3))
        assert np.allclose(np.hypot(a, b), mag, atol=1e-12)
    with pytest.raises(ValueError, match="Ft"):
        mdl.translational_slip_function(params, 3000.0, 10.0)


def test_linear_slip_function_6_58_inverts_3_14():
    sx, sy, ph = 0.01, -0.02, 0.7
    r = closed.vanishing_sliding(P, sx, sy, ph)
    assert np.allclose(mdl.linear_slip_function(P, r.Fx, r.Fy, r.Mz), (sx, sy, ph), rtol=1e-12)
    kx, ky, phh = mdl.slip_functions(P, r.Fx, r.Fy, r.Mz, kind="linear", slips="practical")
    assert np.allclose((kx, ky), sl.theoretical_to_practical(sx, sy)) and phh == pytest.approx(ph)  # (6.33)
    kx, al, ga = mdl.slip_functions(P, r.Fx, r.Fy, r.Mz, kind="linear", slips="geometrical")
    assert al == pytest.approx(math.atan(ky)) and ga == pytest.approx(sl.camber_from_spin(ph, P.Rr))  # (6.34)


# =============================================================== steady states of step inputs
NONLINEAR = [("scp_full", {}), ("scp_semi", {}), ("two_regime", {})]
SIGMAS = [(0.07, 0.0), (0.21, 0.0), (0.0, 0.07), (0.0, 0.21), (0.12, 0.12), (0.085, 0.14), (0.14, 0.085)]


@pytest.mark.parametrize("name,opts", NONLINEAR, ids=[n for n, _ in NONLINEAR])
def test_nonlinear_models_converge_to_the_brush_steady_state(name, opts):
    """Figs. 6.3, 6.4: every nonlinear model tends to (3.31) for a step in pure translational slip."""
    for sig in SIGMAS:
        r = mdl.simulate(name, P, step(*sig), 4.0, n_out=201, **opts)
        ref = brush(P, *sig)
        assert np.allclose([r.Fx[-1], r.Fy[-1]], ref[:2], rtol=0.0, atol=1e-5 * MUFZ), sig
        assert r.Mz[-1] == pytest.approx(ref[2], abs=1e-5 * MUFZ * A)
        assert np.allclose(mdl.steady_state(name, P, *sig, **opts), ref, atol=1e-9 * MUFZ)
        assert r.Fx[0] == 0.0 and r.Fy[0] == 0.0  # undeformed start, F(0) = 0 (Sect. 6.3)


@pytest.mark.parametrize("name", ["scp_full", "two_regime"])
def test_beyond_the_critical_slip_the_models_reach_full_sliding(name):
    for sig in [(0.35, 0.0), (0.3, 0.2)]:
        r = mdl.simulate(name, P, step(*sig), 2.0, n_out=201)
        ref = brush(P, *sig)  # full sliding (3.32a): μFz along σ
        assert np.allclose([r.Fx[-1], r.Fy[-1]], ref[:2], atol=1e-5 * MUFZ)
        assert r.Ft.max() <= MUFZ * (1 + 1e-7)
        key = "full_sliding" if name == "scp_full" else "friction_limit"
        assert r.events[key].size >= 1 and 0.0 < r.events[key][0] < 0.1


def test_linear_models_converge_to_the_linear_law():
    """Fig. 6.5: the linear SCP (6.14) and linear two-regime (6.56)-(6.58) tend to Cσσ (3.14), not
    to (3.31): compare like with like."""
    for sig in [(0.015, 0.0), (0.03, 0.0), (0.0, 0.015), (0.0, 0.03), (0.02, -0.01, 0.4)]:
        ref = closed.vanishing_sliding(P, *(sig + (0.0,) * (3 - len(sig))))
        for name, opts in [("scp_linear", {}), ("two_regime", {"slip_function": "linear"})]:
            r = mdl.simulate(name, P, step(*sig), 6.0, n_out=101, **opts)
            got = (r.Fx[-1], r.Fy[-1], r.Mz[-1])
            assert np.allclose(got, (ref.Fx, ref.Fy, ref.Mz), rtol=1e-6, atol=1e-6), (name, sig)
    nonlin = brush(P, 0.03, 0.0)[0]
    assert abs(P.C_sigma * 0.03 - nonlin) > 1e-2 * nonlin  # the two laws differ visibly already


# ===================================================================== relaxation behaviour
def fit_length(s, F, F_inf):
    popt, _ = curve_fit(lambda x, lam: F_inf * (1.0 - np.exp(-x / lam)), s, F, p0=[0.1])
    return float(popt[0])


def test_linear_models_relax_exponentially_with_the_right_length():
    s_end, sig = 1.0, 0.01
    r = mdl.simulate("scp_linear", P, step(sig, 0.0), s_end, n_out=400)
    assert fit_length(r.s, r.Fx, P.C_sigma * sig) == pytest.approx(0.05, rel=1e-6)  # λσx (6.13)
    assert np.allclose(r.Fx, P.C_sigma * sig * (1 - np.exp(-r.s / 0.05)), atol=1e-6 * P.C_sigma * sig)
    r = mdl.simulate("scp_linear", P, step(0.0, sig), s_end, n_out=400)
    assert fit_length(r.s, r.Fy, P.C_sigma * sig) == pytest.approx(0.125, rel=1e-6)  # λσy (6.13)
    r = mdl.simulate("two_regime", P, step(sig, 0.0), s_end, n_out=400, slip_function="linear")
    assert fit_length(r.s, r.Fx, P.C_sigma * sig) == pytest.approx(0.125, rel=1e-6)  # λ'σx (6.55)
    # Example 6.2.1 with a small step is nearly linear: λ'σx = 0.125 m, λ'σy = 0.2 m (6.55)
    sig = 1e-4  # the nonlinearity of (6.52) shifts the fit by O(σ/σcr)
    r = mdl.simulate("two_regime", P, step(sig, 0.0), s_end, n_out=400)
    assert fit_length(r.s, r.Fx, brush(P, sig, 0)[0]) == pytest.approx(0.125, rel=1e-3)
    r = mdl.simulate("two_regime", P, step(0.0, sig), 2 * s_end, n_out=400)
    assert fit_length(r.s, r.Fy, brush(P, 0, sig)[1]) == pytest.approx(0.2, rel=1e-3)
    # rigid carcass: the two-regime transient is the bristles' alone, λ' = a
    r = mdl.simulate("two_regime", RIGID, step(sig, 0.0), 0.5, n_out=400, slip_function="linear")
    assert fit_length(r.s, r.Fx, P.C_sigma * sig) == pytest.approx(A, rel=1e-6)


def test_linear_two_regime_lateral_dynamics_is_the_matrix_exponential_of_6_56():
    sig = 0.02
    r = mdl.simulate("two_regime", P, step(0.0, sig), 1.0, n_out=81, slip_function="linear")
    C = mdl.enhanced_stiffness(P)
    p = P
    D = p.C_M_sigma_y * p.C_phi + p.C_M_phi * p.C_sigma_y
    Sinv = np.array([[p.C_M_phi, -p.C_phi], [p.C_M_sigma_y, p.C_sigma_y]]) / D  # (6.58)
    Amat = -np.diag([C[1, 1], C[2, 2]]) @ Sinv
    b = np.array([C[1, 1] * sig, 0.0])
    y_inf = -np.linalg.solve(Amat, b)
    for s, fy, mz in zip(r.s, r.Fy, r.Mz):
        y = y_inf + expm(Amat * s) @ (-y_inf)
        assert fy == pytest.approx(y[0], abs=1e-6 * abs(y_inf[0]))
        assert mz == pytest.approx(y[1], abs=1e-6 * abs(y_inf[1]))
    # the moment couples in: the slow lateral mode is shorter than λ'σy = 0.2 m of (6.55)
    slow = 1.0 / np.min(np.abs(np.linalg.eigvals(Amat)))
    assert 0.15 < slow < 0.2


# ========================================================================= Fig. 6.2, Example 6.2.1
@pytest.mark.parametrize("chi,book", [(1 / 3, 0.704), (0.57, 0.921), (0.75, 0.9844)])
def test_fig_6_2_force_at_the_transient_critical_slip(chi, book):
    """Fig. 6.2: for |σ| = σχ = χλσcr in any direction the steady force is 1 − (1 − χλ)³ of μFz
    (70.4, 92.1, 98.44 %), and the transient from rest stays inside the friction circle."""
    params = params_with_chi(chi)
    assert mdl.chi_lambda(params) == pytest.approx(chi, rel=1e-12)
    mag = mdl.transient_critical_slip(params)
    assert mag == pytest.approx(chi * params.sigma_cr)
    for beta in np.linspace(0.0, 2.0 * np.pi, 9)[:-1]:
        r = mdl.simulate(
            "two_regime", params, step(mag * math.cos(beta), mag * math.sin(beta)), 5.0, n_out=501
        )
        frac = r.Ft[-1] / MUFZ
        assert frac == pytest.approx(1.0 - (1.0 - chi) ** 3, abs=1e-7)
        assert frac == pytest.approx(book, abs=6e-4)  # the book's rounding (92.05 % printed as 92.1 %)
        assert r.Ft.max() < MUFZ and r.events["friction_limit"].size == 0


@FAST
@given(
    cx=st.floats(1e5, 2e6),
    cy=st.floats(5e4, 2e6),
    frac=st.floats(0.0, 0.98),
    beta=st.floats(-math.pi, math.pi),
    r0=st.floats(0.0, 0.999),
    phi0=st.floats(-math.pi, math.pi),
)
def test_friction_circle_interior_is_invariant(cx, cy, frac, beta, r0, phi0):
    """Footnote to Example 6.2.1: for σ below the bound, any state inside the friction circle stays
    inside (tested up to the sharp bound 2√χλ/(1 + χλ) σcr, which contains the book's χλσcr)."""
    params = P.replace(Cx=cx, Cy=cy)
    mag = frac * mdl.transient_critical_slip(params, sharp=True)
    F0 = {"Fx": r0 * MUFZ * math.cos(phi0), "Fy": r0 * MUFZ * math.sin(phi0)}
    r = mdl.simulate(
        "two_regime", params, step(mag * math.cos(beta), mag * math.sin(beta)), 1.0, n_out=101, initial=F0
    )
    assert r.Ft.max() < MUFZ
    assert r.events["friction_limit"].size == 0


def test_book_bound_is_not_sharp_and_the_sharp_bound_is():
    """PHYSICS.md: σ < χλσcr is sufficient; the flow of (6.51) points into the circle everywhere iff
    σ < 2√χλ/(1 + χλ) σcr."""
    for chi in (1 / 3, 0.625):
        params = params_with_chi(chi)
        book = mdl.transient_critical_slip(params)
        sharp = mdl.transient_critical_slip(params, sharp=True)
        assert sharp == pytest.approx(2 * math.sqrt(chi) / (1 + chi) * params.sigma_cr) and book < sharp
        model = mdl.TwoRegime(params)
        tw = math.asin(math.sqrt(1.0 / (1.0 + chi)))  # the worst point on the circle, sin²t = 1/(1 + χ)
        d = np.array([math.cos(tw), chi * math.sin(tw)])  # and the worst direction of σ, along C'·n
        d /= np.linalg.norm(d)
        t = np.concatenate([np.linspace(0.0, 2 * np.pi, 181), [tw]])
        directions = [d] + [np.array([math.cos(b), math.sin(b)]) for b in np.linspace(0, 2 * np.pi, 13)[:-1]]
        worst = {}
        for frac in (0.995, 1.005):
            rates = []
            for u in directions:
                prog = step(*(frac * sharp * u))
                for tt in t:
                    n = np.array([math.cos(tt), math.sin(tt)])
                    v = model.rhs(0.0, (1.0 - 1e-13) * MUFZ * n, prog)  # the interior flow at the circle
                    rates.append(float(n @ v))
            worst[frac] = max(rates)
        assert worst[0.995] < 0.0 < worst[1.005]
        F0 = {"Fx": 0.9999 * MUFZ * math.cos(tw), "Fy": 0.9999 * MUFZ * math.sin(tw)}
        below = mdl.simulate("two_regime", params, step(*(0.99 * sharp * d)), 0.5, initial=F0)
        above = mdl.simulate("two_regime", params, step(*(1.01 * sharp * d)), 0.5, initial=F0)
        assert below.Ft.max() < MUFZ and below.events["friction_limit"].size == 0
        assert above.events["friction_limit"].size >= 1  # reaches the friction limit although σ < σcr
        assert 1.01 * sharp < params.sigma_cr


# ======================================================== practical / geometrical inputs and forms
def test_practical_and_geometrical_programs_equal_the_theoretical_one():
    kx, ky = 0.08, 0.12
    sx, sy = sl.practical_to_theoretical(kx, ky)  # (1.10)
    theo = step(float(sx), float(sy))
    prac = mdl.SlipProgram.from_practical(step(kx, ky))
    alpha = math.atan(ky)
    geom = mdl.SlipProgram.from_geometrical(step(kx, alpha, 0.0), Rr=P.Rr)
    s = np.linspace(0, 1, 11)
    for prog in (prac, geom):
        assert np.allclose(np.array(prog.at(s)), np.array(theo.at(s)), rtol=1e-14, atol=1e-16)
    assert np.allclose(theo.practical_at(0.5)[:2], (kx, ky))
    assert np.allclose(theo.geometrical_at(0.5, P.Rr)[:2], (kx, alpha))
    for name in mdl.MODEL_NAMES:
        ref = mdl.simulate(name, P, theo, 1.0, n_out=51)
        for prog in (prac, geom):
            r = mdl.simulate(name, P, prog, 1.0, n_out=51)
            assert np.allclose(r.Fx, ref.Fx, rtol=1e-9, atol=1e-6) and np.allclose(
                r.Fy, ref.Fy, rtol=1e-9, atol=1e-6
            )
    # camber: γ and ϕψ give ϕ = (1 − εγ) sin γ / Rr + ϕψ (1.7)
    g = mdl.SlipProgram.from_geometrical(step(0.0, 0.0, 0.05), Rr=0.3, eps_gamma=0.2, phi_psi=0.1)
    assert float(g.at(1.0)[2]) == pytest.approx(0.8 * math.sin(0.05) / 0.3 + 0.1)


@pytest.mark.parametrize("name", ["scp_full", "scp_semi", "scp_linear", "two_regime"])
def test_formulations_agree_in_pure_lateral_slip_and_at_steady_state(name):
    """With σx = 0, VCx = Vr and κ = σ: (6.16) ≡ (6.6) and (6.59) ≡ (6.47); (6.20) with tan α′ is
    (6.16) in α′ = arctan κ′y; for combined slip all forms share the steady state."""
    res = {f: mdl.simulate(name, P, step(0.0, 0.14), 1.5, n_out=151, slips=f) for f in mdl.SLIP_SETS}
    for f in ("practical", "geometrical"):
        if name in ("scp_semi", "scp_linear") and f == "geometrical":
            continue  # constant Λ applied to α′ rather than κ′y: a different (book) model
        assert np.allclose(res[f].Fy, res["theoretical"].Fy, rtol=1e-6, atol=1e-4)
    for f in mdl.SLIP_SETS:
        r = mdl.simulate(name, P, step(0.1, 0.12), 6.0, n_out=11, slips=f)
        m = mdl.make_model(name, P, slips=f)
        ref = m.steady_state(0.1, 0.12)
        assert np.allclose((r.Fx[-1], r.Fy[-1]), (float(ref[0]), float(ref[1])), rtol=1e-6), f
        if name != "scp_linear":
            assert np.allclose(ref[:2], brush(P, 0.1, 0.12)[:2], rtol=1e-12)


def test_geometrical_formulation_equals_practical_for_the_full_nonlinear_scp():
    a = mdl.simulate("scp_full", P, step(0.1, 0.12), 1.0, n_out=101, slips="practical")
    b = mdl.simulate("scp_full", P, step(0.1, 0.12), 1.0, n_out=101, slips="geometrical")
    assert np.allclose(a.Fx, b.Fx, rtol=1e-6, atol=1e-4) and np.allclose(a.Fy, b.Fy, rtol=1e-6, atol=1e-4)
    assert np.allclose(np.tan(b.state[:, 1]), a.state[:, 1], rtol=1e-6, atol=1e-10)  # κ′y = tan α′


# ===================================================================== general behaviour
def test_same_grid_dense_output_and_methods_agree():
    prog = mdl.SlipProgram.table(
        [0.0, 0.3, 0.6, 2.0], sigma_x=[0.0, 0.1, 0.1, -0.05], sigma_y=[0.0, 0.0, 0.15, 0.15]
    )
    for name in mdl.MODEL_NAMES:
        a = mdl.simulate(name, P, prog, 2.0, n_out=301, method="LSODA")
        b = mdl.simulate(name, P, prog, 2.0, n_out=301, method="RK45")
        assert a.s.shape == a.Fx.shape == a.Fy.shape == a.Mz.shape == (301,) and a.state.shape[0] == 301
        assert np.array_equal(a.s, np.linspace(0.0, 2.0, 301))
        assert np.allclose(a.Fx, b.Fx, atol=1e-4) and np.allclose(a.Fy, b.Fy, atol=1e-4), name
        assert np.allclose(a.sigma_x, prog.at(a.s)[0])
        d = a.to_dict()
        json.dumps(d)
        assert d["model"] == name and len(d["Fy"]) == 301 and len(d["state"][0]) == len(d["state_names"])


def test_initial_steady_stays_put_and_initial_forces():
    for name in mdl.MODEL_NAMES:
        r = mdl.simulate(name, P, step(0.05, 0.1), 0.5, n_out=21, initial="steady")
        ref = mdl.steady_state(name, P, 0.05, 0.1)
        assert np.allclose(r.Fx, ref[0], rtol=1e-9) and np.allclose(r.Fy, ref[1], rtol=1e-9)
    # initial forces: the SCP starts from σ′ = σ̂(F0) (6.52), the two-regime from F0 itself
    for name in ("scp_full", "scp_semi", "two_regime", "scp_linear"):
        r = mdl.simulate(name, P, step(0.0, 0.1), 0.5, n_out=21, initial={"Fx": 500.0, "Fy": -800.0})
        assert r.Fx[0] == pytest.approx(500.0, rel=1e-9) and r.Fy[0] == pytest.approx(-800.0, rel=1e-9)


def test_slip_program_constructors():
    s = np.array([-0.1, 0.0, 0.05, 0.1, 0.2, 1.0])
    assert np.allclose(mdl.SlipProgram.step(0.1, 0.2, 0.3).at(s)[1], [0, 0.2, 0.2, 0.2, 0.2, 0.2])
    late = mdl.SlipProgram.step(0.1, start=0.1)
    assert np.allclose(late.at(s)[0], [0, 0, 0, 0.1, 0.1, 0.1]) and late.breakpoints == (0.1,)
    ramp = mdl.SlipProgram.ramp(sigma_y=0.2, length=0.1)
    assert np.allclose(ramp.at(s)[1], [0, 0, 0.1, 0.2, 0.2, 0.2]) and ramp.breakpoints == (0.0, 0.1)
    tab = mdl.SlipProgram.table([0.0, 1.0], phi=[0.0, 2.0])
    assert np.allclose(tab.at(s)[2], np.clip(2 * s, 0, 2)) and np.allclose(tab.at(s)[0], 0.0)
    sine = mdl.SlipProgram.sine(0.4, sigma_y=0.05, offset=(0.01, 0.0, 0.0))
    assert np.allclose(sine.at(s)[1], np.where(s >= 0, 0.05 * np.sin(2 * np.pi * s / 0.4), 0.0))
    assert np.allclose(sine.at(s)[0], np.where(s >= 0, 0.01, 0.0))
    fun = mdl.SlipProgram.from_functions(sigma_x=lambda x: 0.1 * np.asarray(x), phi=1.0)
    out = fun.at(s.reshape(2, 3))
    assert out[0].shape == (2, 3) and np.allclose(out[2], 1.0)
    assert fun.at(0.5)[0].shape == () and float(fun.at(0.5)[0]) == pytest.approx(0.05)


def test_late_step_and_sine_inputs():
    r = mdl.simulate("scp_semi", P, mdl.SlipProgram.step(0.0, 0.1, start=0.5), 1.0, n_out=101)
    assert np.all(r.Fy[r.s < 0.5] == 0.0) and r.Fy[-1] > 0.9 * brush(P, 0, 0.1)[1] * (1 - math.exp(-4))
    # a slow harmonic input: the linear SCP is the first-order filter of (6.12a)
    lam, wl, amp = 0.125, 2.0, 0.01
    r = mdl.simulate("scp_linear", P, mdl.SlipProgram.sine(wl, sigma_y=amp), 8.0, n_out=801)
    w = 2 * np.pi / wl
    gain, lag = 1 / math.sqrt(1 + (w * lam) ** 2), math.atan(w * lam)
    tail = r.s > 6.0
    expected = P.C_sigma * amp * gain * np.sin(w * r.s[tail] - lag)
    assert np.allclose(r.Fy[tail], expected, atol=1e-6 * P.C_sigma * amp)


def test_two_regime_enters_and_leaves_full_sliding_under_a_harmonic_input():
    """σy = 0.4 sin(2πs/0.5) drives Ft onto the friction circle and off it twice per period; the
    switches are located by events (arrival, release) and the explicit and implicit integrators
    agree; the force never leaves the circle."""
    prog = mdl.SlipProgram.sine(0.5, sigma_x=0.2, sigma_y=0.4)
    a = mdl.simulate("two_regime", P, prog, 1.0, n_out=401, method="LSODA")
    b = mdl.simulate("two_regime", P, prog, 1.0, n_out=401, method="RK45")
    for r in (a, b):
        arrive, release = r.events["friction_limit"], r.events["release"]
        assert arrive.size == 4 and release.size == 4
        assert np.all(arrive < release) and np.all(release[:-1] < arrive[1:])  # alternating
        assert r.Ft.max() <= MUFZ * (1 + 1e-8)
        on = (r.s > arrive[0] + 1e-3) & (r.s < release[0] - 1e-3)
        assert np.allclose(r.Ft[on], MUFZ, rtol=1e-8)  # full sliding: the whole patch slides
    assert np.allclose(a.events["release"], b.events["release"], atol=1e-6)
    assert np.allclose(a.Fx, b.Fx, atol=1e-3 * MUFZ) and np.allclose(a.Fy, b.Fy, atol=1e-3 * MUFZ)


def test_two_regime_inverse_slip_function_matches_the_linear_example():
    lin = mdl._LinearSteady(P)
    prog = step(0.02, 0.03, 0.5)
    a = mdl.simulate("two_regime", P, prog, 0.6, n_out=31, slip_function="inverse", steady=lin.forces)
    b = mdl.simulate("two_regime", P, prog, 0.6, n_out=31, slip_function="linear")
    assert np.allclose(a.Fy, b.Fy, atol=1e-3) and np.allclose(a.Mz, b.Mz, atol=1e-4)


def test_scp_with_spin_uses_the_general_steady_model():
    """ϕ ≠ 0 with steady="auto": the numerical brush solver; here a callable linear law, which makes
    the full-nonlinear SCP the linear one."""
    lin = mdl._LinearSteady(P)
    prog = step(0.01, 0.02, 0.8)
    a = mdl.simulate("scp_full", P, prog, 1.0, n_out=51, steady=lin.forces, stiffness_floor=0.0)
    b = mdl.simulate("scp_linear", P, prog, 1.0, n_out=51)
    assert np.allclose(a.Fy, b.Fy, rtol=1e-6, atol=1e-4) and np.allclose(a.Mz, b.Mz, rtol=1e-6, atol=1e-5)
    assert mdl.make_model("scp_full", P).steady.name == "translational"


# ========================================================================== bad inputs
def test_bad_inputs_raise_value_errors_naming_the_parameter():
    prog = step(0.1, 0.0)
    cases = [
        (dict(model_name="magic"), "model_name"),
        (dict(distance=0.0), "distance"),
        (dict(distance=float("nan")), "distance"),
        (dict(n_out=1), "n_out"),
        (dict(n_out=2.5), "n_out"),
        (dict(method="Euler"), "method"),
        (dict(rtol=-1.0), "rtol"),
        (dict(atol=0.0), "atol"),
        (dict(max_step=0.0), "max_step"),
        (dict(program="step"), "program"),
        (dict(params=None), "params"),
        (dict(initial=[0.0]), "initial"),
        (dict(initial="rest"), "initial"),
        (dict(initial={"Fz": 1.0}), "initial"),
        (dict(slips="polar"), "slips"),
        (dict(model_name="two_regime", slip_function="cubic"), "slip_function"),
        (dict(steady="exact"), "steady"),
        (dict(model_name="scp_full", params=RIGID), "Cx"),
        (dict(model_name="scp_semi", params=RIGID), "Cx"),
        (dict(model_name="scp_linear", params=RIGID), "Cx"),
        (dict(model_name="two_regime", program=step(0.1, 0.0, 0.5)), "phi"),
        (dict(model_name="two_regime", params=P.replace(kx=2e7)), "kx"),
        (dict(model_name="scp_full", steady="translational", program=step(0.1, 0.0, 0.5)), "phi"),
        (dict(slips="practical", program=step(1.2, 0.0)), "sigma_x"),
        (dict(slips="geometrical", program=step(0.1, 0.0, 5.0)), "phi"),
        (dict(stiffness_floor=-1.0), "stiffness_floor"),
        (dict(bogus=1), "bogus"),
    ]
    for over, word in cases:
        kw = dict(model_name="scp_full", params=P, program=prog, distance=1.0)
        kw.update(over)
        with pytest.raises(ValueError, match=word):
            mdl.simulate(**kw)
    with pytest.raises(ValueError, match="s"):
        mdl.SlipProgram.table([0.0, 0.0], sigma_x=[0.0, 1.0])
    with pytest.raises(ValueError, match="sigma_y"):
        mdl.SlipProgram.table([0.0, 1.0], sigma_y=[0.0])
    with pytest.raises(ValueError, match="wavelength"):
        mdl.SlipProgram.sine(-1.0)
    with pytest.raises(ValueError, match="sigma_x"):
        mdl.SlipProgram.step(float("inf"))
    with pytest.raises(ValueError, match="sigma_x"):
        mdl.SlipProgram.from_functions(sigma_x=lambda s: np.full(np.shape(s), np.nan)).at(0.1)
    with pytest.raises(ValueError, match="kappa_x"):
        mdl.SlipProgram.from_practical(step(-1.5, 0.0)).at(1.0)
    # the two-regime model allows a rigid carcass (λ' = a); the SCP does not
    assert mdl.simulate("two_regime", RIGID, prog, 0.5, n_out=11).Fx[-1] == pytest.approx(
        brush(P, 0.1, 0)[0], rel=1e-4
    )


@pytest.mark.parametrize(
    "pair",
    [
        ("step", dict(sigma_x=0.05, sigma_y=0.1)),
        ("ramp", dict(sigma_y=0.1, length=0.1)),
        ("sine", dict(sigma_y=0.05, wavelength=0.3)),
    ],
)
def test_one_program_drives_both_kinds_of_model(pair) -> None:
    """SlipProgram.from_input: the full contact patch's TransientInput as the Ch. 6 models' input,
    the same as the SlipProgram built directly (and simulate takes either)."""
    from patchviz.core.transient import TransientInput

    kind, kw = pair
    inp = getattr(TransientInput, kind)(**kw)
    direct = getattr(mdl.SlipProgram, kind)(**kw)
    conv = mdl.SlipProgram.from_input(inp)
    s = np.linspace(0.0, 0.6, 61)
    for a, b in zip(conv.at(s), direct.at(s)):
        np.testing.assert_allclose(a, b, atol=1e-15)
    p = table_6_1("rectangular", compliant=True)
    r1 = mdl.simulate("scp_linear", p, inp, 0.6, n_out=31)
    r2 = mdl.simulate("scp_linear", p, direct, 0.6, n_out=31)
    np.testing.assert_allclose(r1.Fy, r2.Fy, rtol=1e-6, atol=1e-6)
