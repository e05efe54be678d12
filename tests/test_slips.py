"""Tests of patchviz.core.slips (book Chapter 1: slips, conversions, generalised stiffnesses)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from patchviz.core import slips as sl

EPS = np.finfo(float).eps
FAST = settings(max_examples=40, deadline=None)

# ---------------------------------------------------------------------------------------------
# a smooth nonlinear analytic test model in theoretical slips, with spin coupling
# ---------------------------------------------------------------------------------------------

L = 0.1  # m, spin length scale of the test model
A, B, D, E, G, H, K = 3e4, 2e3, 7.5e3, 8e2, 7.5e2, 2.5e2, 2e2
F_SCALE = 3.5e4  # bound on |Fx|, |Fy|, |Mz| of the test model over the sampled ranges


def model(sx, sy, pg, pp):
    u = sy + 0.5 * sx * sy
    Fx = A * np.tanh(sx) + B * L * sy * (pg + pp) + E * L**2 * pp**2
    Fy = A * np.tanh(u) + D * np.sin(L * pg) + E * L * pp
    Mz = -G * sy * np.exp(-(sx**2)) + H * np.tanh(L * pg) + K * L * pp * (1.0 + sx)
    return Fx, Fy, Mz


def model_jacobian(sx, sy, pg, pp):
    """Analytic signed Jacobian ∂(Fx, Fy, Mz)/∂(σx, σy, ϕγ, ϕψ), shape (..., 3, 4)."""
    sx, sy, pg, pp = np.broadcast_arrays(*(np.asarray(v, float) for v in (sx, sy, pg, pp)))
    u = sy + 0.5 * sx * sy
    su = 1.0 / np.cosh(u) ** 2
    J = np.zeros(sx.shape + (3, 4))
    J[..., 0, 0] = A / np.cosh(sx) ** 2
    J[..., 0, 1] = B * L * (pg + pp)
    J[..., 0, 2] = B * L * sy
    J[..., 0, 3] = B * L * sy + 2.0 * E * L**2 * pp
    J[..., 1, 0] = A * su * 0.5 * sy
    J[..., 1, 1] = A * su * (1.0 + 0.5 * sx)
    J[..., 1, 2] = D * L * np.cos(L * pg)
    J[..., 1, 3] = E * L
    J[..., 2, 0] = 2.0 * G * sx * sy * np.exp(-(sx**2)) + K * L * pp
    J[..., 2, 1] = -G * np.exp(-(sx**2))
    J[..., 2, 2] = H * L / np.cosh(L * pg) ** 2
    J[..., 2, 3] = K * L * (1.0 + sx)
    return J


def book_blocks(J):
    """(C̃, C̃ϕ, C̃M, C̃Mϕ) in the book's signs from a signed Jacobian (1.26)."""
    return J[..., 0:2, 0:2], J[..., 0:2, 2:4], -J[..., 2:3, 0:2], J[..., 2:3, 2:4]


def fd_jacobian(f, x, h=1e-5):
    """Independent plain central differences of a scalar-point function f(*x) -> 3 outputs."""
    x = [float(v) for v in x]
    J = np.zeros((3, len(x)))
    for j in range(len(x)):
        xp, xm = list(x), list(x)
        xp[j] += h
        xm[j] -= h
        J[:, j] = (np.array(f(*xp), float) - np.array(f(*xm), float)) / (2.0 * h)
    return J


def fd_tol(h, x_scale=1.0):
    """Error bound of a central difference with step h on the test model (units of F per unit x).

    Rounding: eps*|F|/h (two values of size <= F_SCALE, divided by 2h); truncation: h^2/6*|F'''|
    with |F'''| <= 10*F_SCALE/x_scale^3 (x_scale = 1 for slips, 1/L for spins). A safety
    factor 100 covers the rounding of the perturbed arguments and of the composed conversions.
    """
    return 100.0 * (EPS * F_SCALE / h + h**2 / 6.0 * 10.0 * F_SCALE / x_scale**3)


# ---------------------------------------------------------------------------------------------
# wheel motion -> slips (1.1)-(1.8)
# ---------------------------------------------------------------------------------------------


def test_pure_rolling_gives_zero_slips():
    Rr = 0.3
    V = np.array([5.0, 20.0, 40.0])
    s = sl.slips_from_contact_velocity(V, 0.0, V / Rr, 0.0, 0.0, Rr, 0.1)
    for v in (s.sigma_x, s.sigma_y, s.phi_gamma, s.phi_psi, s.phi):
        np.testing.assert_array_equal(v, 0.0)
    p = s.to_practical()
    np.testing.assert_array_equal(p.kappa_x, 0.0)
    assert s.chi_gamma is None and s.chi_psi is None  # ϕ = 0: ratios (1.8) undefined


def test_braking_example_by_hand():
    # Vr = Ω Rr = 8 m/s, VCx = 10 m/s: σx = −(10 − 8)/8 = −0.25 (1.6a), κx = −2/10 = −0.2 (1.9)
    s = sl.slips_from_contact_velocity(10.0, 0.0, 8.0 / 0.25, 0.0, 0.0, 0.25)
    assert s.sigma_x == pytest.approx(-0.25)
    assert s.to_practical().kappa_x == pytest.approx(-0.2)
    assert sl.sliding_velocity(10.0, 0.0, 32.0, 0.25) == pytest.approx((2.0, 0.0))


def test_pure_slip_angle():
    alpha, V, Rr = 0.08, 25.0, 0.31
    VCx, VCy = V * math.cos(alpha), -V * math.sin(alpha)  # tan α = −Vsy/VCx (1.12a)
    s = sl.slips_from_contact_velocity(VCx, VCy, VCx / Rr, 0.0, 0.0, Rr)
    assert s.sigma_x == pytest.approx(0.0, abs=1e-15)
    assert s.sigma_y == pytest.approx(math.tan(alpha))
    g = s.to_geometrical(Rr)
    assert g.alpha == pytest.approx(alpha) and g.kappa_x == pytest.approx(0.0, abs=1e-15)
    assert g.gamma == 0.0 and g.phi_psi == 0.0


def test_camber_and_turn_spin_by_hand():
    gamma, Rr, eps, Omega, psi_dot = 0.1, 0.3, 0.2, 50.0, 0.6
    s = sl.slips_from_contact_velocity(15.0, 0.0, Omega, psi_dot, gamma, Rr, eps)
    Vr = Omega * Rr
    assert s.phi_gamma == pytest.approx(0.8 * math.sin(0.1) / 0.3)  # (1.7)
    assert s.phi_psi == pytest.approx(-0.6 / Vr)  # (1.7)
    assert s.phi == pytest.approx(s.phi_gamma + s.phi_psi)
    # (1.6b): ϕ = −(ωz + εγ Ω sin γ)/Vr with ωz = ψ̇ − Ω sin γ (1.2)
    _, wy, wz = sl.wheel_angular_velocity(Omega, psi_dot, gamma)
    assert wy == pytest.approx(-Omega * math.cos(gamma))
    assert s.phi == pytest.approx(-(wz + eps * Omega * math.sin(gamma)) / Vr)
    assert s.chi_gamma + s.chi_psi == pytest.approx(1.0)
    assert s.chi_gamma == pytest.approx(s.phi_gamma / s.phi)
    assert s.to_geometrical(Rr, eps).gamma == pytest.approx(gamma)
    assert sl.TheoreticalSlips(**s.to_dict()) == s


def test_hub_velocity_variant():
    Rr, Omega = 0.3, 60.0
    # no camber: hub and contact point have the same velocity
    a = sl.slips_from_hub_velocity(18.0, -0.5, Omega, 0.4, 0.0, Rr)
    b = sl.slips_from_contact_velocity(18.0, -0.5, Omega, 0.4, 0.0, Rr)
    assert a == b
    # γψ̇ ≠ 0: VCx = Vx + ψ̇ Rr sin γ;  γ̇ ≠ 0: VCy = Vy − γ̇ Rr cos γ
    VCx, VCy = sl.contact_point_velocity(18.0, -0.5, 0.4, 0.2, Rr, gamma_dot=0.3)
    assert VCx == pytest.approx(18.0 + 0.4 * Rr * math.sin(0.2))
    assert VCy == pytest.approx(-0.5 - 0.3 * Rr * math.cos(0.2))
    s = sl.slips_from_hub_velocity(18.0, -0.5, Omega, 0.4, 0.2, Rr, 0.1, gamma_dot=0.3)
    assert s.sigma_x == pytest.approx((Omega * Rr - VCx) / (Omega * Rr))
    assert s.sigma_y == pytest.approx(-VCy / (Omega * Rr))


def test_spin_ratios_zero_spin_handling():
    with pytest.raises(ValueError, match="phi = 0.0"):
        sl.spin_ratios(0.5, -0.5)
    cg, cp = sl.spin_ratios(np.array([1.0, 0.5, 2.0]), np.array([1.0, -0.5, 0.0]), on_zero="nan")
    np.testing.assert_allclose(cg, [0.5, np.nan, 1.0])
    np.testing.assert_allclose(cp, [0.5, np.nan, 0.0])
    assert sl.TheoreticalSlips(0.0, 0.0, 0.5, -0.5).chi_gamma is None


def test_vectorised_wheel_motion_broadcasts():
    s = sl.slips_from_contact_velocity(
        np.array([[9.0], [10.0]]), np.array([0.0, 0.1, 0.2]), 40.0, 0.0, 0.05, 0.25
    )
    assert np.shape(s.sigma_x) == np.shape(s.phi_gamma) == (2, 3)


# ---------------------------------------------------------------------------------------------
# conversions: round trips (hypothesis)
# ---------------------------------------------------------------------------------------------

sig_x = st.floats(-3.0, 0.95)
sig_y = st.floats(-2.0, 2.0)
kap_x = st.floats(-0.95, 20.0)
ang = st.floats(-1.5, 1.5)
spin = st.floats(-20.0, 20.0)
radius = st.floats(0.1, 1.0)
epsg = st.floats(0.0, 0.9)


def close(a, b):
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


@FAST
@given(sig_x, sig_y)
def test_roundtrip_theoretical_practical(sx, sy):
    kx, ky = sl.theoretical_to_practical(sx, sy)
    close(sl.practical_to_theoretical(kx, ky), (sx, sy))
    t = sl.TheoreticalSlips(sx, sy, 0.1, -0.2)
    assert sl.TheoreticalSlips(**t.to_practical().to_theoretical().to_dict()).to_dict() == pytest.approx(
        t.to_dict(), rel=1e-10, abs=1e-12
    )


@FAST
@given(kap_x, sig_y)
def test_roundtrip_practical_theoretical(kx, ky):
    close(sl.theoretical_to_practical(*sl.practical_to_theoretical(kx, ky)), (kx, ky))


@FAST
@given(kap_x, ang, ang, spin, radius, epsg)
def test_roundtrip_geometrical(kx, alpha, gamma, pp, Rr, eps):
    th = sl.geometrical_to_theoretical(kx, alpha, gamma, pp, Rr, eps)
    close(sl.theoretical_to_geometrical(*th, Rr, eps), (kx, alpha, gamma, pp))
    pr = sl.geometrical_to_practical(kx, alpha, gamma, pp, Rr, eps)
    close(sl.practical_to_geometrical(*pr, Rr, eps), (kx, alpha, gamma, pp))
    g = sl.GeometricalSlips(kx, alpha, gamma, pp)
    close(list(g.to_theoretical(Rr, eps).to_geometrical(Rr, eps).to_dict().values()), [kx, alpha, gamma, pp])
    close(list(g.to_practical(Rr, eps).to_geometrical(Rr, eps).to_dict().values()), [kx, alpha, gamma, pp])
    # the practical and theoretical images agree (1.9), (1.10)
    close(sl.practical_to_theoretical(pr[0], pr[1]), th[:2])


@FAST
@given(ang, radius, epsg)
def test_roundtrip_camber_spin(gamma, Rr, eps):
    pg = sl.camber_spin(gamma, Rr, eps)
    assert abs(pg) <= sl.max_camber_spin(Rr, eps)
    close(sl.camber_from_spin(pg, Rr, eps), gamma)


def test_conversions_vectorised():
    sx = np.linspace(-0.5, 0.5, 7)
    sy = np.linspace(-0.3, 0.3, 7)[:, None]
    kx, ky = sl.theoretical_to_practical(sx, sy)
    assert np.shape(kx) == np.shape(ky) == (7, 7)
    out = sl.theoretical_to_geometrical(sx, sy, 0.2, np.zeros(7), 0.3, 0.1)
    assert all(np.shape(v) == (7, 7) for v in out)
    close(sl.geometrical_to_theoretical(*out, 0.3, 0.1)[0], np.broadcast_to(sx, (7, 7)))


# ---------------------------------------------------------------------------------------------
# validation errors name the parameter, its value and the valid range
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "name", "value"),
    [
        (lambda: sl.theoretical_to_practical(1.2, 0.0), "sigma_x", "1.2"),
        (lambda: sl.theoretical_to_geometrical(1.0, 0.0, 0.0, 0.0, 0.3, 0.0), "sigma_x", "1.0"),
        (lambda: sl.practical_to_theoretical(-1.0, 0.0), "kappa_x", "-1.0"),
        (lambda: sl.PracticalSlips(-1.5, 0.0, 0.0, 0.0), "kappa_x", "-1.5"),
        (lambda: sl.geometrical_to_theoretical(0.0, math.pi / 2, 0.0, 0.0, 0.3, 0.0), "alpha", "1.57"),
        (lambda: sl.GeometricalSlips(0.0, 0.0, -2.0, 0.0), "gamma", "-2.0"),
        (lambda: sl.camber_spin(math.pi / 2, 0.3, 0.0), "gamma", "1.57"),
        (lambda: sl.camber_from_spin(4.0, 0.3, 0.1), "phi_gamma", "4.0"),
        (lambda: sl.camber_from_spin(1.0, 0.5, 0.5), "phi_gamma", "1.0"),  # |ϕγRr/(1−εγ)| = 1
        (lambda: sl.camber_spin(0.1, 0.3, 1.0), "eps_gamma", "1.0"),
        (lambda: sl.camber_spin(0.1, 0.3, -0.1), "eps_gamma", "-0.1"),
        (lambda: sl.camber_spin(0.1, 0.0, 0.0), "Rr", "0.0"),
        (lambda: sl.slips_from_contact_velocity(10.0, 0.0, 0.0, 0.0, 0.0, 0.3), "Omega", "0.0"),
        (lambda: sl.slips_from_contact_velocity(10.0, 0.0, -3.0, 0.0, 0.0, 0.3), "Omega", "-3.0"),
        (lambda: sl.transient_theoretical_slips(0.1, 0.0, 0.0, 0.0, 0.0), "Vr", "0.0"),
        (lambda: sl.transient_practical_slips(0.1, 0.0, 0.0, 0.0, -1.0), "VCx", "-1.0"),
    ],
)
def test_validation_messages(call, name, value):
    with pytest.raises(ValueError, match=rf"^{name} = {value}.*out of range; valid range: "):
        call()


def test_validation_message_format_and_arrays():
    with pytest.raises(ValueError) as err:
        sl.theoretical_to_practical(1.2, 0.0)
    assert (
        str(err.value) == "sigma_x = 1.2 is out of range; valid range: < 1 (practical slips need sigma_x < 1)"
    )
    with pytest.raises(ValueError, match=r"sigma_x = 1.5 \(first of 2 offending values\)"):
        sl.theoretical_to_practical(np.array([0.1, 1.5, 2.0]), 0.0)
    # NaN is not a definite violation: it propagates
    kx, _ = sl.theoretical_to_practical(np.array([0.1, np.nan]), 0.0)
    assert np.isnan(kx[1])


# ---------------------------------------------------------------------------------------------
# transient slips (1.13)-(1.15)
# ---------------------------------------------------------------------------------------------


def test_transient_slips():
    Vr, VCx, dx, dy = 20.0, 18.0, 0.4, -0.6
    sx, sy = 0.1, 0.05
    tx, ty = sl.transient_theoretical_slips(sx, sy, dx, dy, Vr)
    assert (tx, ty) == pytest.approx((0.1 - 0.02, 0.05 + 0.03))  # (1.13)
    kx, ky = sl.theoretical_to_practical(sx, sy)
    px, py = sl.transient_practical_slips(kx, ky, dx, dy, VCx)
    assert (px, py) == pytest.approx((kx - dx / VCx, ky - dy / VCx))  # (1.14)
    # both are −V′s divided by Vr and VCx respectively, with V′s = Vs + δ̇t (1.5)
    assert (px, py) == pytest.approx((tx * Vr / VCx, ty * Vr / VCx))
    a = sl.transient_slip_angle(math.atan(ky), dy, VCx)
    assert math.tan(a) == pytest.approx(py)  # (1.15)


# ---------------------------------------------------------------------------------------------
# stiffness conversions (1.36)-(1.44) against finite differences of the composed test model
# ---------------------------------------------------------------------------------------------

point_t = st.tuples(st.floats(-0.5, 0.6), st.floats(-0.6, 0.6), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))


def model_practical(kx, ky, pg, pp):
    return model(*sl.practical_to_theoretical(kx, ky), pg, pp)


def model_geometrical(Rr, eps):
    def f(kx, alpha, gamma, pp):
        return model(*sl.geometrical_to_theoretical(kx, alpha, gamma, pp, Rr, eps))

    return f


@FAST
@given(point_t)
def test_theoretical_to_practical_stiffness_vs_fd(pt):
    sx, sy, pg, pp = pt
    C, Cphi, CM, CMphi = book_blocks(model_jacobian(sx, sy, pg, pp))
    Ck, CMk = sl.theoretical_to_practical_stiffness(C, CM, sx, sy)  # (1.36)
    kx, ky = sl.theoretical_to_practical(sx, sy)
    Jfd = fd_jacobian(model_practical, (kx, ky, pg, pp))
    tol = fd_tol(1e-5) * (1.0 + abs(ky))
    np.testing.assert_allclose(Ck, Jfd[0:2, 0:2], rtol=1e-7, atol=tol)
    np.testing.assert_allclose(CMk, -Jfd[2:3, 0:2], rtol=1e-7, atol=tol)
    # spin stiffnesses are the same in both sets (Sect. 1.4.1.2)
    np.testing.assert_allclose(Cphi, Jfd[0:2, 2:4], rtol=1e-6, atol=fd_tol(1e-5))
    # and back (1.37)
    Cs, CMs = sl.practical_to_theoretical_stiffness(Ck, CMk, kx, ky)
    np.testing.assert_allclose(Cs, C, rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(CMs, CM, rtol=1e-10, atol=1e-8)


def test_book_1_37a_sign_misprint():
    """The extracted (1.37a) has −σy/(1 − σx)²; only +σy inverts (1.36) and matches FD."""
    sx, sy = 0.3, 0.4
    C, _, CM, _ = book_blocks(model_jacobian(sx, sy, 0.5, 0.0))
    Ck, CMk = sl.theoretical_to_practical_stiffness(C, CM, sx, sy)
    kx, ky = sl.theoretical_to_practical(sx, sy)
    Cs, _ = sl.practical_to_theoretical_stiffness(Ck, CMk, kx, ky)
    np.testing.assert_allclose(Cs, C, rtol=1e-12)
    wrong = np.array([[1 / (1 - sx) ** 2, 0.0], [-sy / (1 - sx) ** 2, 1 / (1 - sx)]])
    assert not np.allclose(Ck @ wrong, C, rtol=1e-3)
    Jfd = fd_jacobian(model, (sx, sy, 0.5, 0.0))
    np.testing.assert_allclose(Cs, Jfd[0:2, 0:2], rtol=1e-7, atol=fd_tol(1e-5))


def test_stiffness_row_shapes():
    C = np.eye(2) * 3e4
    Ck, CMk = sl.theoretical_to_practical_stiffness(C, np.array([0.0, 750.0]), 0.2, 0.1)
    assert Ck.shape == (2, 2) and CMk.shape == (2,)
    Ck, CMk = sl.theoretical_to_practical_stiffness(C, np.array([[0.0, 750.0]]), 0.2, 0.1)
    assert CMk.shape == (1, 2)
    with pytest.raises(ValueError, match="C_Msigma has shape"):
        sl.theoretical_to_practical_stiffness(C, np.zeros((3, 2)), 0.2, 0.1)
    # batched: (n, 2, 2) with (n,) points
    n = 4
    sx = np.linspace(-0.2, 0.4, n)
    Ck, CMk = sl.theoretical_to_practical_stiffness(
        np.broadcast_to(C, (n, 2, 2)), np.ones((n, 1, 2)), sx, 0.1
    )
    assert Ck.shape == (n, 2, 2) and CMk.shape == (n, 1, 2)


@FAST
@given(st.floats(-0.4, 1.0), st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-3.0, 3.0), epsg)
def test_practical_geometrical_stiffness_vs_fd(kx, alpha, gamma, pp, eps):
    Rr = 0.3
    kx_, ky, pg, pp_ = sl.geometrical_to_practical(kx, alpha, gamma, pp, Rr, eps)
    sx, sy = sl.practical_to_theoretical(kx_, ky)
    C, Cphi, CM, CMphi = book_blocks(model_jacobian(sx, sy, pg, pp))
    Ck, CMk = sl.theoretical_to_practical_stiffness(C, CM, sx, sy)
    Jfd = fd_jacobian(model_geometrical(Rr, eps), (kx, alpha, gamma, pp))
    tol = fd_tol(1e-5) * (1.0 + ky**2) ** 2
    # cornering (1.39a-c): Cα = Cκy / cos²α, with the aligning sign kept (−∂Mz/∂α)
    np.testing.assert_allclose(sl.cornering_from_practical_stiffness(Ck[:, 1], alpha), Jfd[0:2, 1], 1e-7, tol)
    np.testing.assert_allclose(sl.cornering_from_practical_stiffness(CMk[0, 1], alpha), -Jfd[2, 1], 1e-7, tol)
    # camber (1.40a-c): Cγ = (1 − εγ) cos γ / Rr · Cϕγ, with C̃Mγ = +∂Mz/∂γ
    np.testing.assert_allclose(
        sl.camber_from_spin_stiffness(Cphi[:, 0], gamma, Rr, eps), Jfd[0:2, 2], 1e-7, tol
    )
    np.testing.assert_allclose(
        sl.camber_from_spin_stiffness(CMphi[0, 0], gamma, Rr, eps), Jfd[2, 2], 1e-7, tol
    )
    # inverses (1.41), (1.42)
    np.testing.assert_allclose(sl.practical_from_cornering_stiffness(Jfd[0:2, 1], ky), Ck[:, 1], 1e-7, tol)
    np.testing.assert_allclose(sl.spin_from_camber_stiffness(Jfd[2, 2], pg, Rr, eps), CMphi[0, 0], 1e-6, tol)
    # the dataclass route (1.39)-(1.42) round trip
    t = sl.TheoreticalStiffness(sx, sy, pg, pp, C, Cphi, CM, CMphi, 0.0, 0.0, 0.0)
    g = t.to_practical().to_geometrical(Rr, eps)
    np.testing.assert_allclose(g.jacobian(), Jfd, rtol=1e-7, atol=tol)
    back = g.to_practical().to_theoretical()
    np.testing.assert_allclose(back.jacobian(), t.jacobian(), rtol=1e-9, atol=1e-7)


# ---------------------------------------------------------------------------------------------
# numerical generalised stiffness matrices (1.26), (1.31), (1.34)
# ---------------------------------------------------------------------------------------------


class CountingModel:
    def __init__(self, f):
        self.f, self.calls, self.sizes = f, 0, []

    def __call__(self, *args):
        self.calls += 1
        self.sizes.append(np.shape(args[0]))
        return self.f(*args)


def jac_tol(h):
    """Tolerance of the numerical Jacobian: per column, rounding over the actual step plus truncation.

    Slip columns step h (σ ≤ 1), spin columns h/L = 1e-5 1/m: ε·F/h ≈ 7e-6 N (slips) and
    7e-7 N·m (spins); truncation h²|F'''|/6 is far smaller. Factor 100 for safety.
    """
    return np.array([fd_tol(h), fd_tol(h), fd_tol(h / L, 1 / L), fd_tol(h / L, 1 / L)])


def test_numerical_jacobian_matches_analytic_single_batched_call():
    rng = np.random.default_rng(1)
    n = 25
    sx, sy = rng.uniform(-0.5, 0.6, n), rng.uniform(-0.6, 0.6, n)
    pg, pp = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
    m = CountingModel(model)
    st_ = sl.theoretical_stiffness(m, sx, sy, pg, pp)
    assert m.calls == 1 and m.sizes == [(9 * n,)]  # base point + 8 perturbed points, one call
    Ja = model_jacobian(sx, sy, pg, pp)
    err = np.abs(st_.jacobian() - Ja)
    assert np.all(err <= jac_tol(1e-6)), err.max(axis=(0, 1))  # per column (sx, sy, pg, pp)
    C, Cphi, CM, CMphi = book_blocks(Ja)
    tj = jac_tol(1e-6)
    np.testing.assert_allclose(st_.C_sigma, C, rtol=0, atol=tj[0])  # (1.26a)
    np.testing.assert_allclose(st_.C_phi, Cphi, rtol=0, atol=tj[2])  # (1.26b)
    np.testing.assert_allclose(st_.C_Msigma, CM, rtol=0, atol=tj[0])  # −∂Mz/∂σ (1.26c)
    np.testing.assert_allclose(st_.C_Mphi, CMphi, rtol=0, atol=tj[2])  # +∂Mz/∂ϕ (1.26d)
    np.testing.assert_allclose(np.stack(model(sx, sy, pg, pp), -1), np.stack([st_.Fx, st_.Fy, st_.Mz], -1))
    # total spin (1.28) along (χγ, 1 − χγ)
    st2 = sl.theoretical_stiffness(model, sx, sy, pg, pp, chi_gamma=0.25)
    w = np.array([0.25, 0.75])
    np.testing.assert_allclose(st2.C_phi_total[..., 0], Cphi @ w, rtol=0, atol=tj[2])
    np.testing.assert_allclose(st2.C_Mphi_total[..., 0, 0], CMphi[..., 0, :] @ w, rtol=0, atol=tj[2])


def test_numerical_stiffness_broadcast_shapes():
    st_ = sl.theoretical_stiffness(model, np.linspace(0, 0.3, 3), np.array([[0.0], [0.1]]), 0.5, 0.0)
    assert st_.C_sigma.shape == (2, 3, 2, 2) and st_.C_Msigma.shape == (2, 3, 1, 2)
    assert st_.matrix().shape == (2, 3, 3, 3) and np.shape(sl.det_theoretical(st_)) == (2, 3)
    scalar = sl.theoretical_stiffness(model, 0.1, 0.2, 0.3, 0.4)
    assert scalar.C_sigma.shape == (2, 2) and isinstance(scalar.Fx, float)


@FAST
@given(point_t)
def test_numerical_practical_and_geometrical_stiffness(pt):
    sx, sy, pg, pp = pt
    kx, ky = sl.theoretical_to_practical(sx, sy)
    C, Cphi, CM, CMphi = book_blocks(model_jacobian(sx, sy, pg, pp))
    Ck, CMk = sl.theoretical_to_practical_stiffness(C, CM, sx, sy)
    m = CountingModel(model)
    p = sl.practical_stiffness(m, kx, ky, pg, pp)
    assert m.calls == 1
    tol = jac_tol(1e-6).max() * (1.0 + abs(kx)) * (1 + abs(ky))
    np.testing.assert_allclose(p.C_kappa, Ck, rtol=1e-7, atol=tol)
    np.testing.assert_allclose(p.C_Mkappa, CMk, rtol=1e-7, atol=tol)
    np.testing.assert_allclose(p.C_phi, Cphi, rtol=1e-7, atol=tol)
    Rr, eps = 0.3, 0.15
    pg_ok = float(np.clip(pg, -2.5, 2.5))  # keep |ϕγ Rr/(1 − εγ)| < 1
    p2 = sl.practical_stiffness(model, kx, ky, pg_ok, pp)
    g_conv = p2.to_geometrical(Rr, eps)
    gamma = sl.camber_from_spin(pg_ok, Rr, eps)
    g = sl.geometrical_stiffness(m, kx, math.atan(ky), gamma, pp, Rr, eps)
    assert m.calls == 2
    scale = (1.0 + ky**2) * (1.0 + abs(kx))
    np.testing.assert_allclose(g.jacobian(), g_conv.jacobian(), rtol=1e-6, atol=tol * scale)


# ---------------------------------------------------------------------------------------------
# invertibility (1.48)-(1.52)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("convention", ["jacobian", "book"])
def test_determinant_identities(convention):
    rng = np.random.default_rng(7)
    n = 20
    sx, sy = rng.uniform(-0.5, 0.6, n), rng.uniform(-0.6, 0.6, n)
    pg, pp = rng.uniform(-2.5, 2.5, n), rng.uniform(-3, 3, n)
    Rr, eps = 0.3, 0.15
    t = sl.theoretical_stiffness(model, sx, sy, pg, pp)  # total spin along ϕγ (chi_gamma = 1)
    kx, ky = sl.theoretical_to_practical(sx, sy)
    p = sl.practical_stiffness(model, kx, ky, pg, pp)
    dt, dp = sl.det_theoretical(t, convention), sl.det_practical(p, convention)
    # (1.49): det_theoretical = det_practical / (1 − σx)³
    np.testing.assert_allclose(dt, sl.det_theoretical_from_practical(dp, sx), rtol=1e-6)
    # analytic cross-check of (1.49) with the analytic Jacobian
    Ja = model_jacobian(sx, sy, pg, pp)[..., :, :3]
    if convention == "book":
        Ja[..., 2, 0:2] *= -1.0
    np.testing.assert_allclose(dt, np.linalg.det(Ja), rtol=1e-6)
    # (1.51): det_practical = det_geometrical / [(1 + κy²)(1 − εγ) cos γ / Rr]
    alpha, gamma = np.arctan(ky), sl.camber_from_spin(pg, Rr, eps)
    g = sl.geometrical_stiffness(model, kx, alpha, gamma, pp, Rr, eps)
    dg = sl.det_geometrical(g, convention)
    np.testing.assert_allclose(dp, sl.det_practical_from_geometrical(dg, alpha, gamma, Rr, eps), rtol=1e-6)
    # the garbled printed factor (1 + κy²) alone is wrong
    assert not np.allclose(dp, dg / (1.0 + ky**2), rtol=1e-3)
    # (1.50), (1.52): the three tests agree
    inv = sl.is_locally_invertible(t)
    np.testing.assert_array_equal(inv, sl.is_locally_invertible(p))
    np.testing.assert_array_equal(inv, sl.is_locally_invertible(g))


def test_is_locally_invertible_detects_singularity():
    # Fy and Mz depend on σy and ϕ only through σy + Lϕ: the Jacobian is singular everywhere
    def degenerate(sx, sy, pg, pp):
        w = sy + L * (pg + pp)
        return 3e4 * np.tanh(sx), 3e4 * np.tanh(w), -500.0 * np.sin(w)

    t = sl.theoretical_stiffness(degenerate, 0.1, 0.05, 0.2, 0.0)
    assert not sl.is_locally_invertible(t)
    assert not sl.is_locally_invertible(t.to_practical())
    assert sl.is_locally_invertible(sl.theoretical_stiffness(model, 0.1, 0.05, 0.2, 0.0))


# ---------------------------------------------------------------------------------------------
# linear brush law (3.14)-(3.15)
# ---------------------------------------------------------------------------------------------

C_SIGMA, A_HALF, B_HALF = 3e4, 0.075, 0.05


def linear_brush(a=A_HALF, b=B_HALF):
    Cphi = CMsy = a * C_SIGMA / 3.0
    CMphi = b**2 * C_SIGMA / 3.0

    def f(sx, sy, pg, pp):
        phi = pg + pp
        return C_SIGMA * sx, C_SIGMA * sy + Cphi * phi, -CMsy * sy + CMphi * phi

    return f, Cphi, CMsy, CMphi


def test_linear_brush_conventional_stiffnesses():
    f, Cphi, CMsy, CMphi = linear_brush()
    Rr, eps = 0.3, 0.2
    c = sl.conventional_stiffnesses(f, Rr, eps)
    assert c["C_x_sigma_x"] == pytest.approx(C_SIGMA) and c["C_y_sigma_y"] == pytest.approx(C_SIGMA)
    assert c["C_x_sigma_y"] == pytest.approx(0.0, abs=1e-6)
    assert c["C_y_phi"] == pytest.approx(Cphi) and c["C_y_phi_psi"] == pytest.approx(Cphi)
    assert c["C_M_sigma_y"] == pytest.approx(CMsy)  # C_Mσy = −∂Mz/∂σy > 0
    assert c["C_M_phi"] == pytest.approx(CMphi)
    assert c["C_y_alpha"] == pytest.approx(C_SIGMA) and c["C_M_alpha"] == pytest.approx(CMsy)  # (1.43)
    assert c["C_y_gamma"] == pytest.approx((1 - eps) / Rr * Cphi)  # (1.44)
    assert c["C_M_gamma"] == pytest.approx((1 - eps) / Rr * CMphi)  # (1.44)
    assert sl.conventional_camber_stiffness(Cphi, Rr, eps) == pytest.approx((1 - eps) / Rr * Cphi)


def test_linear_brush_practical_equals_theoretical_at_origin_and_geometrical_camber():
    f, Cphi, CMsy, CMphi = linear_brush()
    Rr, eps = 0.32, 0.1
    t = sl.theoretical_stiffness(f, 0.0, 0.0, 0.0, 0.0)
    p = sl.practical_stiffness(f, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(p.C_kappa, t.C_sigma, rtol=1e-9, atol=1e-5)  # (1.38a)
    np.testing.assert_allclose(p.C_Mkappa, t.C_Msigma, rtol=1e-9, atol=1e-5)  # (1.38b)
    np.testing.assert_allclose(t.C_sigma, C_SIGMA * np.eye(2), rtol=1e-9, atol=1e-5)
    np.testing.assert_allclose(t.C_Msigma, [[0.0, CMsy]], rtol=1e-9, atol=1e-6)
    g = sl.geometrical_stiffness(f, 0.0, 0.0, 0.0, 0.0, Rr, eps)
    assert g.C_y_alpha == pytest.approx(p.C_kappa[1, 1], rel=1e-9)  # (1.43)
    assert g.C_M_alpha == pytest.approx(p.C_Mkappa[0, 1], rel=1e-9)
    assert g.C_y_gamma == pytest.approx((1 - eps) / Rr * t.C_phi[1, 0], rel=1e-8)  # (1.44)
    assert g.C_M_gamma == pytest.approx((1 - eps) / Rr * t.C_Mphi[0, 0], rel=1e-8)  # (1.44)
    # away from the origin the practical stiffness is not the theoretical one: C̃xκx = Cσ/(1+κx)²
    p2 = sl.practical_stiffness(f, 0.25, 0.1, 0.0, 0.0)
    assert p2.C_kappa[0, 0] == pytest.approx(C_SIGMA / 1.25**2, rel=1e-8)
    assert p2.C_kappa[1, 0] == pytest.approx(-C_SIGMA * 0.1 / 1.25**2, rel=1e-8)


def test_book_literal_determinant_is_not_the_invertibility_test():
    # literal (1.48a) at the origin: Cσ³(b²/3 − a²/9) -> 0 for b = a/√3; Jacobian: Cσ³(b²/3 + a²/9)
    a = A_HALF
    b = a / math.sqrt(3.0)
    f, *_ = linear_brush(a, b)
    t = sl.theoretical_stiffness(f, 0.0, 0.0, 0.0, 0.0)
    assert sl.det_theoretical(t, "book") == pytest.approx(0.0, abs=1e-8 * C_SIGMA**3 * a**2)
    assert sl.det_theoretical(t) == pytest.approx(C_SIGMA**3 * (b**2 / 3 + a**2 / 9), rel=1e-8)
    assert sl.is_locally_invertible(t)
