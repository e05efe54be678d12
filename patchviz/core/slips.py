"""Slip kinematics, slip conversions and generalised slip stiffnesses (book Chapter 1).

Conventions (Pacejka's, as in the book): x forward along the wheel heading, z down into the road,
y so that (x, y, z) is right-handed. All quantities are SI: velocities in m/s, angular speeds in
rad/s, angles in rad, lengths in m, spins (curvatures) in 1/m, forces in N, moments in N·m.

Three equivalent sets of slip variables are used (Sect. 1.2):

* theoretical (σx, σy, ϕγ, ϕψ): σ = −Vs/Vr (1.6a), ϕγ = (1 − εγ) sin γ / Rr, ϕψ = −ψ̇/Vr (1.7);
* practical (κx, κy, ϕγ, ϕψ): κ = σ/(1 − σx) (1.9), σ = κ/(1 + κx) (1.10), κy = tan α (1.11);
* geometrical (κx, α, γ, ϕψ): α = arctan κy (1.12a), γ = arcsin(ϕγ Rr/(1 − εγ)) (1.12b).

Generalised stiffnesses (Sect. 1.4) keep the book's signs: the force entries are +∂F/∂(slip), the
aligning entries are C̃Mσ = −∂Mz/∂σ, C̃Mκ = −∂Mz/∂κ, C̃Mα = −∂Mz/∂α, but C̃Mϕ = +∂Mz/∂ϕ and
C̃Mγ = +∂Mz/∂γ (1.26)-(1.35). Aligning rows are stored as 1×2 row vectors, shape (..., 1, 2).

Steady-state models are callables ``model(sigma_x, sigma_y, phi_gamma, phi_psi) -> (Fx, Fy, Mz)``
in *theoretical* slips, vectorised over 1-D arrays; the practical and geometrical stiffnesses are
obtained by composing the same model with the slip conversions.

Book discrepancies (extracted text vs chain rule, see the docstrings for details):

* (1.37a) prints the (2, 1) entry of ∇σκ as −σy/(1 − σx)²; the chain rule gives +σy/(1 − σx)²,
  which is what (1.37b) prints (the Jacobian (1.36) of the inverse map, −κy/(1 + κx)², is right).
* (1.48) is only the Inverse Function Theorem condition if its blocks are read as the signed
  Jacobian of (Fx, Fy, Mz): literally, with C̃Mσ = −∂Mz/∂σ next to C̃Mϕ = +∂Mz/∂ϕ, the matrix is
  not a Jacobian and its determinant can vanish where the Jacobian's does not (linear brush model
  (3.14)-(3.15) on a rectangle with b = a/√3, at the origin). Both readings are available
  (``convention=``).
* (1.49) reads det_theoretical = det_practical · det ∇σκ = det_practical/(1 − σx)³.
* (1.51) is garbled; the chain rule gives
  det_geometrical = det_practical · (1 + κy²) · (1 − εγ) cos γ / Rr (the factor ∂ϕγ/∂γ is
  missing in the printed formula).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np

ArrayLike = float | np.ndarray
Model = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[Any, Any, Any]]
Convention = Literal["jacobian", "book"]

HALF_PI = 0.5 * np.pi
#: Default relative finite-difference step on the slips (dimensionless).
DEFAULT_H = 1e-6
#: Default length scale L (m) that makes spins comparable to slips: the spin step is h/L.
#: 0.1 m is a typical contact-patch half-length a, so ϕ·L is of the order of the slips.
DEFAULT_LENGTH_SCALE = 0.1

__all__ = [
    "TheoreticalSlips",
    "PracticalSlips",
    "GeometricalSlips",
    "TheoreticalStiffness",
    "PracticalStiffness",
    "GeometricalStiffness",
    "rolling_speed",
    "wheel_angular_velocity",
    "sliding_velocity",
    "contact_point_velocity",
    "slips_from_contact_velocity",
    "slips_from_hub_velocity",
    "spin_ratios",
    "camber_spin",
    "camber_from_spin",
    "max_camber_spin",
    "theoretical_to_practical",
    "practical_to_theoretical",
    "geometrical_to_theoretical",
    "theoretical_to_geometrical",
    "practical_to_geometrical",
    "geometrical_to_practical",
    "transient_theoretical_slips",
    "transient_practical_slips",
    "transient_slip_angle",
    "theoretical_to_practical_stiffness",
    "practical_to_theoretical_stiffness",
    "cornering_from_practical_stiffness",
    "practical_from_cornering_stiffness",
    "camber_from_spin_stiffness",
    "spin_from_camber_stiffness",
    "conventional_camber_stiffness",
    "conventional_stiffnesses",
    "theoretical_stiffness",
    "practical_stiffness",
    "geometrical_stiffness",
    "det_theoretical",
    "det_practical",
    "det_geometrical",
    "is_locally_invertible",
    "det_theoretical_from_practical",
    "det_practical_from_geometrical",
]


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _arr(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _out(x: np.ndarray) -> ArrayLike:
    """0-d arrays become Python floats, others stay arrays."""
    a = np.asarray(x, dtype=float)
    return float(a) if a.ndim == 0 else a


def _fail_if(name: str, value: ArrayLike, bad: np.ndarray, valid: str) -> None:
    """Raise ValueError naming ``name``, the first offending value and the valid range.

    ``bad`` marks definite violations, so NaN entries propagate instead of raising.
    """
    bad = np.asarray(bad, dtype=bool)
    if not np.any(bad):
        return
    v = np.broadcast_to(np.asarray(value, dtype=float), bad.shape)[bad]
    first = float(v.flat[0])
    extra = f" (first of {v.size} offending values)" if bad.ndim > 0 and bad.size > 1 else ""
    raise ValueError(f"{name} = {first!r}{extra} is out of range; valid range: {valid}")


def _check_Rr(Rr: ArrayLike) -> np.ndarray:
    r = _arr(Rr)
    _fail_if("Rr", r, ~(np.isfinite(r) & (r > 0.0)), "> 0 m (rolling radius)")
    return r


def _check_eps(eps_gamma: ArrayLike) -> np.ndarray:
    e = _arr(eps_gamma)
    _fail_if("eps_gamma", e, ~((e >= 0.0) & (e < 1.0)), "[0, 1) (camber reduction factor)")
    return e


def _check_sigma_x(sigma_x: ArrayLike) -> np.ndarray:
    s = _arr(sigma_x)
    _fail_if("sigma_x", s, s >= 1.0, "< 1 (practical slips need sigma_x < 1)")
    return s


def _check_kappa_x(kappa_x: ArrayLike) -> np.ndarray:
    k = _arr(kappa_x)
    _fail_if("kappa_x", k, k <= -1.0, "> -1 (theoretical slips need kappa_x > -1)")
    return k


def _check_angle(name: str, x: ArrayLike) -> np.ndarray:
    a = _arr(x)
    _fail_if(name, a, np.abs(a) >= HALF_PI, "(-pi/2, pi/2) rad, strict")
    return a


def _check_positive_speed(name: str, x: ArrayLike, what: str) -> np.ndarray:
    v = _arr(x)
    _fail_if(name, v, v <= 0.0, f"> 0 ({what})")
    return v


# --------------------------------------------------------------------------------------------
# slip dataclasses
# --------------------------------------------------------------------------------------------


def _normalise_fields(obj: Any) -> None:
    for f in fields(obj):
        object.__setattr__(obj, f.name, _out(getattr(obj, f.name)))


def _to_dict(obj: Any) -> dict[str, ArrayLike]:
    return {f.name: getattr(obj, f.name) for f in fields(obj)}


@dataclass(frozen=True)
class TheoreticalSlips:
    """Theoretical slips (1.6), (1.7).

    sigma_x, sigma_y : translational slips σ = −Vs/Vr, dimensionless (1.6a).
    phi_gamma : camber spin ϕγ = (1 − εγ) sin γ / Rr, 1/m (1.7).
    phi_psi : turn spin ϕψ = −ψ̇/Vr, 1/m (1.7).

    Fields are Python floats for a single point or numpy arrays (broadcastable) for many.
    ``to_dict()`` returns the four fields, so ``TheoreticalSlips(**s.to_dict())`` round-trips.
    """

    sigma_x: ArrayLike
    sigma_y: ArrayLike
    phi_gamma: ArrayLike
    phi_psi: ArrayLike

    def __post_init__(self) -> None:
        _normalise_fields(self)

    @property
    def phi(self) -> ArrayLike:
        """Total spin ϕ = ϕγ + ϕψ, 1/m (1.6b), (1.7)."""
        return _out(_arr(self.phi_gamma) + _arr(self.phi_psi))

    @property
    def chi_gamma(self) -> ArrayLike | None:
        """Camber spin ratio χγ = ϕγ/ϕ (1.8); None if ϕ = 0 anywhere (ratio undefined).

        For arrays with some zero-spin entries use ``spin_ratios(..., on_zero="nan")``.
        """
        if np.any(_arr(self.phi) == 0.0):
            return None
        return spin_ratios(self.phi_gamma, self.phi_psi)[0]

    @property
    def chi_psi(self) -> ArrayLike | None:
        """Turn spin ratio χψ = ϕψ/ϕ (1.8); None if ϕ = 0 anywhere (ratio undefined)."""
        if np.any(_arr(self.phi) == 0.0):
            return None
        return spin_ratios(self.phi_gamma, self.phi_psi)[1]

    def to_dict(self) -> dict[str, ArrayLike]:
        return _to_dict(self)

    def to_practical(self) -> PracticalSlips:
        """Practical slips κ = σ/(1 − σx) (1.9); needs σx < 1."""
        kx, ky = theoretical_to_practical(self.sigma_x, self.sigma_y)
        return PracticalSlips(kx, ky, self.phi_gamma, self.phi_psi)

    def to_geometrical(self, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> GeometricalSlips:
        """Geometrical slips (1.9), (1.12); needs σx < 1 and |ϕγ Rr/(1 − εγ)| < 1."""
        return GeometricalSlips(
            *theoretical_to_geometrical(
                self.sigma_x, self.sigma_y, self.phi_gamma, self.phi_psi, Rr, eps_gamma
            )
        )


@dataclass(frozen=True)
class PracticalSlips:
    """Practical slips (1.9): κ = −Vs/VCx = σ/(1 − σx), dimensionless; spins ϕγ, ϕψ in 1/m (1.7).

    Validated at construction: κx > −1 (so that σ = κ/(1 + κx) (1.10) exists).
    """

    kappa_x: ArrayLike
    kappa_y: ArrayLike
    phi_gamma: ArrayLike
    phi_psi: ArrayLike

    def __post_init__(self) -> None:
        _normalise_fields(self)
        _check_kappa_x(self.kappa_x)

    @property
    def phi(self) -> ArrayLike:
        """Total spin ϕ = ϕγ + ϕψ, 1/m (1.7)."""
        return _out(_arr(self.phi_gamma) + _arr(self.phi_psi))

    def to_dict(self) -> dict[str, ArrayLike]:
        return _to_dict(self)

    def to_theoretical(self) -> TheoreticalSlips:
        """σ = κ/(1 + κx) (1.10)."""
        sx, sy = practical_to_theoretical(self.kappa_x, self.kappa_y)
        return TheoreticalSlips(sx, sy, self.phi_gamma, self.phi_psi)

    def to_geometrical(self, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> GeometricalSlips:
        """α = arctan κy (1.12a), γ = arcsin(ϕγ Rr/(1 − εγ)) (1.12b)."""
        return GeometricalSlips(
            *practical_to_geometrical(self.kappa_x, self.kappa_y, self.phi_gamma, self.phi_psi, Rr, eps_gamma)
        )


@dataclass(frozen=True)
class GeometricalSlips:
    """Geometrical slips (1.12): κx (dimensionless), slip angle α (rad), camber γ (rad), ϕψ (1/m).

    Validated at construction: κx > −1, |α| < π/2, |γ| < π/2.
    """

    kappa_x: ArrayLike
    alpha: ArrayLike
    gamma: ArrayLike
    phi_psi: ArrayLike

    def __post_init__(self) -> None:
        _normalise_fields(self)
        _check_kappa_x(self.kappa_x)
        _check_angle("alpha", self.alpha)
        _check_angle("gamma", self.gamma)

    def to_dict(self) -> dict[str, ArrayLike]:
        return _to_dict(self)

    def to_practical(self, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> PracticalSlips:
        """κy = tan α (1.11), ϕγ = (1 − εγ) sin γ / Rr (1.7)."""
        return PracticalSlips(
            *geometrical_to_practical(self.kappa_x, self.alpha, self.gamma, self.phi_psi, Rr, eps_gamma)
        )

    def to_theoretical(self, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> TheoreticalSlips:
        """(1.10)-(1.12) inverted."""
        return TheoreticalSlips(
            *geometrical_to_theoretical(self.kappa_x, self.alpha, self.gamma, self.phi_psi, Rr, eps_gamma)
        )


# --------------------------------------------------------------------------------------------
# wheel kinematics (Sect. 1.1) -> theoretical slips (Sect. 1.2.1)
# --------------------------------------------------------------------------------------------


def rolling_speed(Omega: ArrayLike, Rr: ArrayLike) -> ArrayLike:
    """Rolling speed Vr = Ω Rr, m/s (1.3); Ω (rad/s) > 0 and Rr (m) > 0 are required."""
    Om = _check_positive_speed("Omega", Omega, "rad/s; rolling speed Vr = Omega*Rr must be positive")
    return _out(Om * _check_Rr(Rr))  # (1.3)


def wheel_angular_velocity(
    Omega: ArrayLike, psi_dot: ArrayLike, gamma: ArrayLike, gamma_dot: ArrayLike = 0.0
) -> tuple[ArrayLike, ArrayLike, ArrayLike]:
    """Angular velocity ω = (γ̇, −Ω cos γ, ψ̇ − Ω sin γ) of the tyre-wheel system, rad/s (1.2)."""
    Om, pd, g, gd = np.broadcast_arrays(_arr(Omega), _arr(psi_dot), _arr(gamma), _arr(gamma_dot))
    return _out(gd), _out(-Om * np.cos(g)), _out(pd - Om * np.sin(g))  # (1.2)


def sliding_velocity(
    VCx: ArrayLike, VCy: ArrayLike, Omega: ArrayLike, Rr: ArrayLike
) -> tuple[ArrayLike, ArrayLike]:
    """Macro-sliding velocity Vs = VC − Vr ex = (VCx − Ω Rr, VCy), m/s (1.3)."""
    Vr = _arr(rolling_speed(Omega, Rr))
    Vsx, Vsy = np.broadcast_arrays(_arr(VCx) - Vr, _arr(VCy))
    return _out(Vsx), _out(Vsy)  # (1.3)


def contact_point_velocity(
    Vx: ArrayLike,
    Vy: ArrayLike,
    psi_dot: ArrayLike,
    gamma: ArrayLike,
    Rr: ArrayLike,
    gamma_dot: ArrayLike = 0.0,
) -> tuple[ArrayLike, ArrayLike]:
    """Velocity (VCx, VCy), m/s, of the contact point C from the hub velocity VA = (Vx, Vy) (1.1).

    Rigid-body kinematics of Sect. 1.1 (Figs. 1.2, 1.3). Assumptions: C is a geometric point fixed
    in the non-spinning wheel carrier, whose angular velocity is (γ̇, 0, ψ̇) (the part of ω (1.2)
    without the spin −Ω about the wheel axis); C lies in the wheel middle plane at distance Rr from
    the hub centre A straight "below" it, r_AC = Rr (0, −sin γ, cos γ) (the wheel axis is
    (0, cos γ, sin γ), consistent with ωz = ψ̇ − Ω sin γ in (1.2)); the offset cr(γ) between B and C
    (Fig. 1.3) is neglected (O = C = B). Then VC = VA + (γ̇, 0, ψ̇) × r_AC, whose road-plane part is

        VCx = Vx + ψ̇ Rr sin γ,    VCy = Vy − γ̇ Rr cos γ,

    so VA = VC when γψ̇ = 0 and γ̇ = 0, as stated below (1.2). Vx, Vy in m/s, ψ̇, γ̇ in rad/s,
    γ in rad (|γ| < π/2), Rr in m.
    """
    g = _check_angle("gamma", gamma)
    r = _check_Rr(Rr)
    VCx = _arr(Vx) + _arr(psi_dot) * r * np.sin(g)
    VCy = _arr(Vy) - _arr(gamma_dot) * r * np.cos(g)
    return _out(VCx), _out(VCy)


def slips_from_contact_velocity(
    VCx: ArrayLike,
    VCy: ArrayLike,
    Omega: ArrayLike,
    psi_dot: ArrayLike,
    gamma: ArrayLike,
    Rr: ArrayLike,
    eps_gamma: ArrayLike = 0.0,
) -> TheoreticalSlips:
    """Theoretical slips (1.6), (1.7) from the motion of the contact point C.

    Parameters
    ----------
    VCx, VCy : velocity of the contact point C, m/s (1.1b).
    Omega : wheel angular speed about its axis, rad/s (> 0) (1.2).
    psi_dot : yaw rate ψ̇, rad/s.   gamma : camber angle, rad (|γ| < π/2).
    Rr : rolling radius, m (> 0) (1.3).   eps_gamma : camber reduction factor εγ in [0, 1) (1.6b).

    Vr = Ω Rr (1.3), Vs = (VCx − Vr, VCy) (1.3), σ = −Vs/Vr (1.6a),
    ϕγ = (1 − εγ) sin γ / Rr and ϕψ = −ψ̇/Vr (1.7).
    """
    e = _check_eps(eps_gamma)
    g = _check_angle("gamma", gamma)
    Vr = _arr(rolling_speed(Omega, Rr))  # (1.3)
    Vsx = _arr(VCx) - Vr  # (1.3)
    Vsy = _arr(VCy)
    sigma_x = -Vsx / Vr + 0.0  # (1.6a); + 0.0 turns -0.0 into 0.0
    sigma_y = -Vsy / Vr + 0.0  # (1.6a)
    phi_gamma = (1.0 - e) * np.sin(g) / _arr(Rr)  # (1.7)
    phi_psi = -_arr(psi_dot) / Vr + 0.0  # (1.7)
    shape = np.broadcast_shapes(sigma_x.shape, sigma_y.shape, phi_gamma.shape, phi_psi.shape)
    return TheoreticalSlips(*(np.broadcast_to(v, shape) for v in (sigma_x, sigma_y, phi_gamma, phi_psi)))


def slips_from_hub_velocity(
    Vx: ArrayLike,
    Vy: ArrayLike,
    Omega: ArrayLike,
    psi_dot: ArrayLike,
    gamma: ArrayLike,
    Rr: ArrayLike,
    eps_gamma: ArrayLike = 0.0,
    gamma_dot: ArrayLike = 0.0,
) -> TheoreticalSlips:
    """Theoretical slips from the hub-centre velocity VA = (Vx, Vy), m/s (1.1a).

    VC is obtained with :func:`contact_point_velocity` (rigid carrier, lever arm Rr, see there),
    then :func:`slips_from_contact_velocity` applies (1.3), (1.6), (1.7).
    """
    VCx, VCy = contact_point_velocity(Vx, Vy, psi_dot, gamma, Rr, gamma_dot)
    return slips_from_contact_velocity(VCx, VCy, Omega, psi_dot, gamma, Rr, eps_gamma)


def spin_ratios(
    phi_gamma: ArrayLike, phi_psi: ArrayLike, on_zero: Literal["raise", "nan"] = "raise"
) -> tuple[ArrayLike, ArrayLike]:
    """Camber and turn spin ratios χγ = ϕγ/ϕ, χψ = ϕψ/ϕ (1.8), dimensionless; χγ + χψ = 1.

    The ratios are undefined for zero total spin ϕ = ϕγ + ϕψ: ``on_zero="raise"`` raises a
    ValueError naming phi, ``on_zero="nan"`` returns NaN at those entries.
    """
    pg, pp = _arr(phi_gamma), _arr(phi_psi)
    phi = pg + pp
    zero = phi == 0.0
    if on_zero == "raise":
        _fail_if("phi", phi, zero, "!= 0 1/m (spin ratios (1.8) are undefined for zero total spin)")
    elif on_zero != "nan":
        raise ValueError(f"on_zero = {on_zero!r} is not valid; valid values: 'raise', 'nan'")
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(zero, 1.0, phi)
        chi_g = np.where(zero, np.nan, pg / safe)  # (1.8)
        chi_p = np.where(zero, np.nan, pp / safe)  # (1.8)
    return _out(chi_g), _out(chi_p)


# --------------------------------------------------------------------------------------------
# conversions between slip sets (Sects. 1.2.2, 1.2.3)
# --------------------------------------------------------------------------------------------


def max_camber_spin(Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> ArrayLike:
    """Limit camber spin (1 − εγ)/Rr, 1/m, reached at γ = ±π/2 (remark below (1.44))."""
    return _out((1.0 - _check_eps(eps_gamma)) / _check_Rr(Rr))


def camber_spin(gamma: ArrayLike, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> ArrayLike:
    """Camber spin ϕγ = (1 − εγ) sin γ / Rr, 1/m (1.7); γ in rad, |γ| < π/2, Rr in m."""
    g = _check_angle("gamma", gamma)
    return _out((1.0 - _check_eps(eps_gamma)) * np.sin(g) / _check_Rr(Rr))  # (1.7)


def camber_from_spin(phi_gamma: ArrayLike, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> ArrayLike:
    """Camber angle γ = arcsin(ϕγ Rr/(1 − εγ)), rad (1.12b); needs |ϕγ Rr/(1 − εγ)| < 1 (strict)."""
    r, e = _check_Rr(Rr), _check_eps(eps_gamma)
    pg = _arr(phi_gamma)
    s = pg * r / (1.0 - e)
    lim = (1.0 - e) / r
    lim_txt = f"{float(np.min(lim)):.6g}" if np.ndim(lim) else f"{float(lim):.6g}"
    _fail_if(
        "phi_gamma",
        pg,
        np.abs(s) >= 1.0,
        f"|phi_gamma*Rr/(1 - eps_gamma)| < 1, i.e. |phi_gamma| < {lim_txt} 1/m (|gamma| < pi/2)",
    )
    return _out(np.arcsin(s))  # (1.12b)


def theoretical_to_practical(sigma_x: ArrayLike, sigma_y: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
    """Practical slips κ = σ/(1 − σx) (1.9), dimensionless; needs σx < 1."""
    sx = _check_sigma_x(sigma_x)
    sy = _arr(sigma_y)
    sx, sy = np.broadcast_arrays(sx, sy)
    d = 1.0 - sx
    return _out(sx / d), _out(sy / d)  # (1.9)


def practical_to_theoretical(kappa_x: ArrayLike, kappa_y: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
    """Theoretical slips σ = κ/(1 + κx) (1.10), dimensionless; needs κx > −1."""
    kx = _check_kappa_x(kappa_x)
    ky = _arr(kappa_y)
    kx, ky = np.broadcast_arrays(kx, ky)
    d = 1.0 + kx
    return _out(kx / d), _out(ky / d)  # (1.10)


def practical_to_geometrical(
    kappa_x: ArrayLike,
    kappa_y: ArrayLike,
    phi_gamma: ArrayLike,
    phi_psi: ArrayLike,
    Rr: ArrayLike,
    eps_gamma: ArrayLike = 0.0,
) -> tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]:
    """(κx, κy, ϕγ, ϕψ) → (κx, α, γ, ϕψ): α = arctan κy (1.12a), γ = arcsin(ϕγRr/(1 − εγ)) (1.12b)."""
    kx = _check_kappa_x(kappa_x)
    alpha = np.arctan(_arr(kappa_y))  # (1.12a)
    gamma = _arr(camber_from_spin(phi_gamma, Rr, eps_gamma))  # (1.12b)
    pp = _arr(phi_psi)
    shape = np.broadcast_shapes(kx.shape, alpha.shape, gamma.shape, pp.shape)
    return tuple(_out(np.broadcast_to(v, shape)) for v in (kx, alpha, gamma, pp))  # type: ignore[return-value]


def geometrical_to_practical(
    kappa_x: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    phi_psi: ArrayLike,
    Rr: ArrayLike,
    eps_gamma: ArrayLike = 0.0,
) -> tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]:
    """(κx, α, γ, ϕψ) → (κx, κy, ϕγ, ϕψ): κy = tan α (1.11), ϕγ = (1 − εγ) sin γ / Rr (1.7)."""
    kx = _check_kappa_x(kappa_x)
    ky = np.tan(_check_angle("alpha", alpha))  # (1.11)
    pg = _arr(camber_spin(gamma, Rr, eps_gamma))  # (1.7)
    pp = _arr(phi_psi)
    shape = np.broadcast_shapes(kx.shape, ky.shape, pg.shape, pp.shape)
    return tuple(_out(np.broadcast_to(v, shape)) for v in (kx, ky, pg, pp))  # type: ignore[return-value]


def geometrical_to_theoretical(
    kappa_x: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    phi_psi: ArrayLike,
    Rr: ArrayLike,
    eps_gamma: ArrayLike = 0.0,
) -> tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]:
    """(κx, α, γ, ϕψ) → (σx, σy, ϕγ, ϕψ): κy = tan α (1.11), σ = κ/(1 + κx) (1.10), ϕγ (1.7), (1.12b).

    Needs κx > −1, |α| < π/2, |γ| < π/2, Rr > 0 (m), εγ in [0, 1).
    """
    kx, ky, pg, pp = geometrical_to_practical(kappa_x, alpha, gamma, phi_psi, Rr, eps_gamma)
    sx, sy = practical_to_theoretical(kx, ky)  # (1.10)
    return sx, sy, pg, pp


def theoretical_to_geometrical(
    sigma_x: ArrayLike,
    sigma_y: ArrayLike,
    phi_gamma: ArrayLike,
    phi_psi: ArrayLike,
    Rr: ArrayLike,
    eps_gamma: ArrayLike = 0.0,
) -> tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]:
    """(σx, σy, ϕγ, ϕψ) → (κx, α, γ, ϕψ): κ = σ/(1 − σx) (1.9), α = arctan κy (1.12a), γ (1.12b).

    Needs σx < 1 and |ϕγ Rr/(1 − εγ)| < 1.
    """
    kx, ky = theoretical_to_practical(sigma_x, sigma_y)  # (1.9)
    return practical_to_geometrical(kx, ky, phi_gamma, phi_psi, Rr, eps_gamma)


# --------------------------------------------------------------------------------------------
# transient slips (Sect. 1.2.4)
# --------------------------------------------------------------------------------------------


def transient_theoretical_slips(
    sigma_x: ArrayLike, sigma_y: ArrayLike, ddelta_x: ArrayLike, ddelta_y: ArrayLike, Vr: ArrayLike
) -> tuple[ArrayLike, ArrayLike]:
    """Transient theoretical slips σ′ = −V′s/Vr = σ − δ̇t/Vr (1.5), (1.13).

    ddelta_x, ddelta_y : carcass deflection rates δ̇t, m/s (1.4). Vr : rolling speed, m/s (> 0).
    """
    v = _check_positive_speed("Vr", Vr, "m/s, rolling speed")
    return _out(_arr(sigma_x) - _arr(ddelta_x) / v), _out(_arr(sigma_y) - _arr(ddelta_y) / v)  # (1.13)


def transient_practical_slips(
    kappa_x: ArrayLike, kappa_y: ArrayLike, ddelta_x: ArrayLike, ddelta_y: ArrayLike, VCx: ArrayLike
) -> tuple[ArrayLike, ArrayLike]:
    """Transient practical slips κ′ = −V′s/VCx = κ − δ̇t/VCx (1.14); δ̇t in m/s, VCx in m/s (> 0)."""
    v = _check_positive_speed("VCx", VCx, "m/s, longitudinal speed of the contact point")
    return _out(_arr(kappa_x) - _arr(ddelta_x) / v), _out(_arr(kappa_y) - _arr(ddelta_y) / v)  # (1.14)


def transient_slip_angle(alpha: ArrayLike, ddelta_y: ArrayLike, VCx: ArrayLike) -> ArrayLike:
    """Transient slip angle α′, rad: tan α′ = −V′sy/VCx = tan α − δ̇y/VCx (1.15).

    The extracted (1.15) drops the minus sign of −V′sy/VCx; the form with δ̇y is unaffected.
    """
    a = _check_angle("alpha", alpha)
    v = _check_positive_speed("VCx", VCx, "m/s, longitudinal speed of the contact point")
    return _out(np.arctan(np.tan(a) - _arr(ddelta_y) / v))  # (1.15)


# --------------------------------------------------------------------------------------------
# stiffness conversions (Sect. 1.4.2)
# --------------------------------------------------------------------------------------------


def _as_row(name: str, C: ArrayLike) -> tuple[np.ndarray, bool]:
    """Aligning stiffness row: (..., 1, 2), or a plain (2,) vector (flag for squeezing back)."""
    a = _arr(C)
    if a.shape == (2,):
        return a[None, :], True
    if a.ndim >= 2 and a.shape[-2:] == (1, 2):
        return a, False
    raise ValueError(f"{name} has shape {a.shape}; valid shapes: (2,) or (..., 1, 2) (a 1x2 row vector)")


def _as_mat(name: str, C: ArrayLike) -> np.ndarray:
    a = _arr(C)
    if a.ndim < 2 or a.shape[-2:] != (2, 2):
        raise ValueError(f"{name} has shape {a.shape}; valid shapes: (..., 2, 2)")
    return a


def _grad_sigma_of_kappa(kappa_x: np.ndarray, kappa_y: np.ndarray) -> np.ndarray:
    """∇κσᵀ = ∂(σx, σy)/∂(κx, κy) = [[1/(1+κx)², 0], [−κy/(1+κx)², 1/(1+κx)]] (1.36)."""
    kx, ky = np.broadcast_arrays(kappa_x, kappa_y)
    d = 1.0 + kx
    J = np.zeros(kx.shape + (2, 2))
    J[..., 0, 0] = 1.0 / d**2  # (1.36)
    J[..., 1, 0] = -ky / d**2  # (1.36)
    J[..., 1, 1] = 1.0 / d  # (1.36)
    return J


def _grad_kappa_of_sigma(sigma_x: np.ndarray, sigma_y: np.ndarray) -> np.ndarray:
    """∇σκᵀ = ∂(κx, κy)/∂(σx, σy) = [[1/(1−σx)², 0], [+σy/(1−σx)², 1/(1−σx)]] (1.37).

    The extracted (1.37a) prints −σy/(1 − σx)² in the (2, 1) entry; differentiating
    κy = σy/(1 − σx) gives +σy/(1 − σx)², as printed in (1.37b), and only the + sign makes this
    matrix the inverse of (1.36) at corresponding points.
    """
    sx, sy = np.broadcast_arrays(sigma_x, sigma_y)
    d = 1.0 - sx
    J = np.zeros(sx.shape + (2, 2))
    J[..., 0, 0] = 1.0 / d**2  # (1.37)
    J[..., 1, 0] = sy / d**2  # (1.37b), chain rule
    J[..., 1, 1] = 1.0 / d  # (1.37)
    return J


def theoretical_to_practical_stiffness(
    C_sigma: ArrayLike, C_Msigma: ArrayLike, sigma_x: ArrayLike, sigma_y: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Practical stiffnesses from theoretical ones (1.36): C̃κ = C̃σ ∇κσᵀ, C̃Mκ = C̃Mσ ∇κσᵀ.

    Parameters
    ----------
    C_sigma : C̃σ = ∇σFtᵀ, N, shape (..., 2, 2) (1.26a), at the point (σx, σy).
    C_Msigma : C̃Mσ = −∇σMzᵀ, N·m, shape (..., 1, 2) or (2,) (1.26c).
    sigma_x, sigma_y : the theoretical point (σx < 1); the result holds at κ = σ/(1 − σx) (1.9).

    Returns (C̃κ (..., 2, 2) in N, C̃Mκ with the shape of C_Msigma in N·m). The spin stiffnesses
    need no conversion (the spins are the same variables in both sets, Sect. 1.4.1.2).
    """
    kx, ky = theoretical_to_practical(sigma_x, sigma_y)  # (1.9)
    J = _grad_sigma_of_kappa(_arr(kx), _arr(ky))
    Cs = _as_mat("C_sigma", C_sigma)
    CM, squeeze = _as_row("C_Msigma", C_Msigma)
    C_kappa = Cs @ J  # (1.36a)
    C_Mkappa = CM @ J  # (1.36b)
    return C_kappa, (C_Mkappa[..., 0, :] if squeeze and C_Mkappa.ndim == 2 else C_Mkappa)


def practical_to_theoretical_stiffness(
    C_kappa: ArrayLike, C_Mkappa: ArrayLike, kappa_x: ArrayLike, kappa_y: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Theoretical stiffnesses from practical ones (1.37): C̃σ = C̃κ ∇σκᵀ, C̃Mσ = C̃Mκ ∇σκᵀ.

    C_kappa : C̃κ, N, (..., 2, 2) (1.31a); C_Mkappa : C̃Mκ = −∇κMzᵀ, N·m, (..., 1, 2) or (2,)
    (1.31b), both at the practical point (κx > −1, κy); the result holds at σ = κ/(1 + κx).
    ∇σκᵀ = [[1/(1−σx)², 0], [σy/(1−σx)², 1/(1−σx)]], with +σy (see :func:`_grad_kappa_of_sigma`
    for the sign misprint in the extracted (1.37a)).
    """
    sx, sy = practical_to_theoretical(kappa_x, kappa_y)  # (1.10)
    J = _grad_kappa_of_sigma(_arr(sx), _arr(sy))
    Ck = _as_mat("C_kappa", C_kappa)
    CM, squeeze = _as_row("C_Mkappa", C_Mkappa)
    C_sigma = Ck @ J  # (1.37a)
    C_Msigma = CM @ J  # (1.37b)
    return C_sigma, (C_Msigma[..., 0, :] if squeeze and C_Msigma.ndim == 2 else C_Msigma)


def cornering_from_practical_stiffness(C_kappa_y: ArrayLike, alpha: ArrayLike) -> ArrayLike:
    """Cornering stiffness C̃α = C̃κy / cos² α (1.39a-c), with α = arctan κy in rad (|α| < π/2).

    Applies entrywise to C̃xκy, C̃yκy (N) and to C̃Mκy (N·m): both C̃Mκy and C̃Mα carry the minus
    sign of the aligning stiffnesses, so no sign change occurs.
    """
    a = _check_angle("alpha", alpha)
    return _out(_arr(C_kappa_y) / np.cos(a) ** 2)  # (1.39)


def practical_from_cornering_stiffness(C_alpha: ArrayLike, kappa_y: ArrayLike) -> ArrayLike:
    """Practical lateral stiffness C̃κy = C̃α / (1 + κy²) (1.41a-c) (N, or N·m for C̃Mα)."""
    return _out(_arr(C_alpha) / (1.0 + _arr(kappa_y) ** 2))  # (1.41)


def camber_from_spin_stiffness(
    C_phi_gamma: ArrayLike, gamma: ArrayLike, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0
) -> ArrayLike:
    """Camber stiffness C̃γ = (1 − εγ) cos γ / Rr · C̃ϕγ (1.40a-c).

    C_phi_gamma : C̃xϕγ, C̃yϕγ (N·m) or C̃Mϕγ (N·m²); result in N (or N·m) per rad. Both C̃Mϕγ and
    C̃Mγ are +∂Mz, so no sign change occurs. γ in rad, |γ| < π/2.
    """
    g = _check_angle("gamma", gamma)
    return _out((1.0 - _check_eps(eps_gamma)) * np.cos(g) / _check_Rr(Rr) * _arr(C_phi_gamma))  # (1.40)


def spin_from_camber_stiffness(
    C_gamma: ArrayLike, phi_gamma: ArrayLike, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0
) -> ArrayLike:
    """Camber spin stiffness C̃ϕγ = Rr / √((1 − εγ)² − ϕγ² Rr²) · C̃γ (1.42a-c).

    This is ∂γ/∂ϕγ of (1.12b); needs |ϕγ Rr/(1 − εγ)| < 1 (strict).
    """
    camber_from_spin(phi_gamma, Rr, eps_gamma)  # validates the range
    r, e, pg = _arr(Rr), _arr(eps_gamma), _arr(phi_gamma)
    return _out(r / np.sqrt((1.0 - e) ** 2 - pg**2 * r**2) * _arr(C_gamma))  # (1.42)


def conventional_camber_stiffness(
    C_phi_gamma: ArrayLike, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0
) -> ArrayLike:
    """Conventional camber stiffness Cγ = (1 − εγ)/Rr · Cϕγ at the origin (1.44)."""
    return _out((1.0 - _check_eps(eps_gamma)) / _check_Rr(Rr) * _arr(C_phi_gamma))  # (1.44)


# --------------------------------------------------------------------------------------------
# numerical generalised stiffnesses (Sect. 1.4.1)
# --------------------------------------------------------------------------------------------


def _central_jacobian(
    fun: Callable[..., tuple[Any, Any, Any]],
    x0: Sequence[ArrayLike],
    steps: Sequence[np.ndarray],
    passive: Sequence[ArrayLike] = (),
) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """Central-difference Jacobian of (Fx, Fy, Mz) = fun(*x) with ONE batched call.

    The 1 + 2n evaluation points (base point, then x_j ± h_j) for every point of the broadcast
    batch shape S are stacked and flattened to 1-D arrays. The divisor is the representable
    difference (x_j + h_j) − (x_j − h_j), which removes the rounding of the step itself.
    ``passive`` arguments (e.g. Rr, eps_gamma) are broadcast and stacked but not perturbed; they
    are passed after the perturbed ones. Returns F0 (S + (3,)), J (S + (3, n)) and S.
    """
    n = len(x0)
    base = [_arr(v) for v in x0]
    hs = [_arr(h) for h in steps]
    pas = [_arr(p) for p in passive]
    S = np.broadcast_shapes(*(b.shape for b in base), *(h.shape for h in hs), *(p.shape for p in pas))
    npts = 1 + 2 * n
    stacked = [np.empty((npts,) + S) for _ in range(n)]
    for i in range(n):
        stacked[i][...] = np.broadcast_to(base[i], S)
    denom = []
    for j in range(n):
        h = np.broadcast_to(hs[j], S)
        stacked[j][1 + 2 * j] = stacked[j][0] + h
        stacked[j][2 + 2 * j] = stacked[j][0] - h
        denom.append(stacked[j][1 + 2 * j] - stacked[j][2 + 2 * j])
    m = npts * int(np.prod(S, dtype=int))
    extra = [np.broadcast_to(p, (npts,) + S).reshape(m) for p in pas]
    raw = fun(*(s.reshape(m) for s in stacked), *extra)
    if len(raw) != 3:
        raise ValueError(f"model returned {len(raw)} outputs; expected 3: (Fx, Fy, Mz)")
    out = [np.broadcast_to(_arr(o), (m,)).reshape((npts,) + S) for o in raw]
    F0 = np.stack([o[0] for o in out], axis=-1)
    J = np.empty(S + (3, n))
    for k in range(3):
        for j in range(n):
            J[..., k, j] = (out[k][1 + 2 * j] - out[k][2 + 2 * j]) / denom[j]  # (1.26) by central differences
    return F0, J, S


def _steps(values: Sequence[ArrayLike], scales: Sequence[float], h: float) -> list[np.ndarray]:
    """Step h·max(s, |x|) per variable: absolute h·s near zero, relative h·|x| for large |x|."""
    if not (np.isfinite(h) and h > 0.0):
        raise ValueError(f"h = {h!r} is out of range; valid range: > 0 (typically 1e-6)")
    return [h * np.maximum(s, np.abs(_arr(v))) for v, s in zip(values, scales, strict=True)]


def _check_length_scale(L: float) -> float:
    if not (np.isfinite(L) and L > 0.0):
        raise ValueError(f"length_scale = {L!r} is out of range; valid range: > 0 m")
    return float(L)


def _total_spin_columns(
    C_phi: np.ndarray, C_Mphi: np.ndarray, chi_gamma: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Directional spin derivative along (dϕγ, dϕψ) = (χγ, 1 − χγ) dϕ (1.28)."""
    chi = _arr(chi_gamma)[..., None, None]
    w = np.concatenate([np.broadcast_to(chi, chi.shape), np.broadcast_to(1.0 - chi, chi.shape)], axis=-2)
    return C_phi @ w, C_Mphi @ w  # (1.28a), (1.28b)


def _book_or_jacobian_3x3(
    A: np.ndarray, b: np.ndarray, m: np.ndarray, d: np.ndarray, convention: Convention
) -> np.ndarray:
    """Block matrix [[A, b], [m, d]] (book, (1.48)) or [[A, b], [−m, d]] (the Jacobian)."""
    if convention == "book":
        row = np.concatenate([m, d], axis=-1)
    elif convention == "jacobian":
        row = np.concatenate([-m, d], axis=-1)
    else:
        raise ValueError(f"convention = {convention!r} is not valid; valid values: 'jacobian', 'book'")
    top = np.concatenate([A, b], axis=-1)
    return np.concatenate([top, row], axis=-2)


class _SpinStiffnessMixin:
    """Shared by the theoretical and practical stiffnesses: the translational block
    (``_C_trans``: C̃σ or C̃κ, ``_C_Mtrans``: C̃Mσ or C̃Mκ) next to the same spin block."""

    C_phi: np.ndarray
    C_Mphi: np.ndarray
    chi_gamma: ArrayLike

    @property
    def C_phi_total(self) -> np.ndarray:
        """C̃ϕ = ∂Ft/∂ϕ for the total spin, N·m, (..., 2, 1) (1.28a)."""
        return _total_spin_columns(self.C_phi, self.C_Mphi, self.chi_gamma)[0]

    @property
    def C_Mphi_total(self) -> np.ndarray:
        """C̃Mϕ = ∂Mz/∂ϕ for the total spin, N·m², (..., 1, 1) (1.28b)."""
        return _total_spin_columns(self.C_phi, self.C_Mphi, self.chi_gamma)[1]

    def matrix(self, convention: Convention = "jacobian") -> np.ndarray:
        """3×3 matrix over (σx, σy, ϕ) of (1.48a) or (κx, κy, ϕ) of (1.48b); "jacobian" flips the
        sign of the aligning translational row."""
        return _book_or_jacobian_3x3(
            self._C_trans, self.C_phi_total, self._C_Mtrans, self.C_Mphi_total, convention
        )

    def jacobian(self) -> np.ndarray:
        """Signed Jacobian ∂(Fx, Fy, Mz)/∂(slip x, slip y, ϕγ, ϕψ), (..., 3, 4)."""
        top = np.concatenate([self._C_trans, self.C_phi], axis=-1)
        row = np.concatenate([-self._C_Mtrans, self.C_Mphi], axis=-1)
        return np.concatenate([top, row], axis=-2)


@dataclass(frozen=True)
class TheoreticalStiffness(_SpinStiffnessMixin):
    """Generalised theoretical stiffnesses at (σx, σy, ϕγ, ϕψ) (1.26), (1.28).

    C_sigma : C̃σ = ∇σFtᵀ, N, (..., 2, 2) (1.26a).
    C_phi : C̃ϕ = ∇ϕFtᵀ over (ϕγ, ϕψ), N·m, (..., 2, 2) (1.26b).
    C_Msigma : C̃Mσ = −∇σMzᵀ, N·m, (..., 1, 2) (1.26c).
    C_Mphi : C̃Mϕ = +∇ϕMzᵀ over (ϕγ, ϕψ), N·m², (..., 1, 2) (1.26d).
    chi_gamma : direction (χγ, 1 − χγ) along which the total-spin stiffnesses (1.28) are taken.
    Fx, Fy, Mz : the model's output at the point, N, N, N·m.
    """

    sigma_x: ArrayLike
    sigma_y: ArrayLike
    phi_gamma: ArrayLike
    phi_psi: ArrayLike
    C_sigma: np.ndarray
    C_phi: np.ndarray
    C_Msigma: np.ndarray
    C_Mphi: np.ndarray
    Fx: ArrayLike
    Fy: ArrayLike
    Mz: ArrayLike
    chi_gamma: ArrayLike = 1.0

    @property
    def _C_trans(self) -> np.ndarray:
        return self.C_sigma

    @property
    def _C_Mtrans(self) -> np.ndarray:
        return self.C_Msigma

    def to_practical(self) -> PracticalStiffness:
        """Practical stiffnesses at κ = σ/(1 − σx) by (1.36); spin stiffnesses unchanged."""
        kx, ky = theoretical_to_practical(self.sigma_x, self.sigma_y)
        Ck, CMk = theoretical_to_practical_stiffness(self.C_sigma, self.C_Msigma, self.sigma_x, self.sigma_y)
        return PracticalStiffness(
            kx,
            ky,
            self.phi_gamma,
            self.phi_psi,
            Ck,
            self.C_phi,
            CMk,
            self.C_Mphi,
            self.Fx,
            self.Fy,
            self.Mz,
            self.chi_gamma,
        )


@dataclass(frozen=True)
class PracticalStiffness(_SpinStiffnessMixin):
    """Generalised practical stiffnesses at (κx, κy, ϕγ, ϕψ) (1.31).

    C_kappa : C̃κ = ∇κFtᵀ, N, (..., 2, 2) (1.31a).   C_Mkappa : C̃Mκ = −∇κMzᵀ, N·m, (..., 1, 2)
    (1.31b).   C_phi, C_Mphi : spin stiffnesses as in :class:`TheoreticalStiffness` (the same
    variables, Sect. 1.4.1.2).   Fx, Fy, Mz : model output at the point.
    """

    kappa_x: ArrayLike
    kappa_y: ArrayLike
    phi_gamma: ArrayLike
    phi_psi: ArrayLike
    C_kappa: np.ndarray
    C_phi: np.ndarray
    C_Mkappa: np.ndarray
    C_Mphi: np.ndarray
    Fx: ArrayLike
    Fy: ArrayLike
    Mz: ArrayLike
    chi_gamma: ArrayLike = 1.0

    @property
    def _C_trans(self) -> np.ndarray:
        return self.C_kappa

    @property
    def _C_Mtrans(self) -> np.ndarray:
        return self.C_Mkappa

    def to_theoretical(self) -> TheoreticalStiffness:
        """Theoretical stiffnesses at σ = κ/(1 + κx) by (1.37)."""
        sx, sy = practical_to_theoretical(self.kappa_x, self.kappa_y)
        Cs, CMs = practical_to_theoretical_stiffness(self.C_kappa, self.C_Mkappa, self.kappa_x, self.kappa_y)
        return TheoreticalStiffness(
            sx,
            sy,
            self.phi_gamma,
            self.phi_psi,
            Cs,
            self.C_phi,
            CMs,
            self.C_Mphi,
            self.Fx,
            self.Fy,
            self.Mz,
            self.chi_gamma,
        )

    def to_geometrical(self, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0) -> GeometricalStiffness:
        """Geometrical stiffnesses at (κx, arctan κy, γ(ϕγ), ϕψ) by (1.39), (1.40)."""
        kx, alpha, gamma, pp = practical_to_geometrical(
            self.kappa_x, self.kappa_y, self.phi_gamma, self.phi_psi, Rr, eps_gamma
        )
        a, g = _arr(alpha), _arr(gamma)
        cy = cornering_from_practical_stiffness  # (1.39)
        cg = camber_from_spin_stiffness  # (1.40)
        Ck, CMk, Cp, CMp = self.C_kappa, self.C_Mkappa, self.C_phi, self.C_Mphi
        return GeometricalStiffness(
            kx,
            alpha,
            gamma,
            pp,
            _out(Rr),
            _out(eps_gamma),
            C_x_kappa_x=_out(Ck[..., 0, 0]),
            C_y_kappa_x=_out(Ck[..., 1, 0]),
            C_M_kappa_x=_out(CMk[..., 0, 0]),
            C_x_alpha=cy(Ck[..., 0, 1], a),
            C_y_alpha=cy(Ck[..., 1, 1], a),
            C_M_alpha=cy(CMk[..., 0, 1], a),
            C_x_gamma=cg(Cp[..., 0, 0], g, Rr, eps_gamma),
            C_y_gamma=cg(Cp[..., 1, 0], g, Rr, eps_gamma),
            C_M_gamma=cg(CMp[..., 0, 0], g, Rr, eps_gamma),
            C_x_phi_psi=_out(Cp[..., 0, 1]),
            C_y_phi_psi=_out(Cp[..., 1, 1]),
            C_M_phi_psi=_out(CMp[..., 0, 1]),
            Fx=self.Fx,
            Fy=self.Fy,
            Mz=self.Mz,
        )


@dataclass(frozen=True)
class GeometricalStiffness:
    """Generalised geometrical stiffnesses at (κx, α, γ, ϕψ) (1.34).

    Longitudinal (as practical): C_x_kappa_x, C_y_kappa_x in N, C_M_kappa_x = −∂Mz/∂κx in N·m.
    Cornering (1.34a, c): C_x_alpha, C_y_alpha in N/rad, C_M_alpha = −∂Mz/∂α in N·m/rad.
    Camber (1.34b, d): C_x_gamma, C_y_gamma in N/rad, C_M_gamma = +∂Mz/∂γ in N·m/rad.
    Turn spin: C_x_phi_psi, C_y_phi_psi in N·m, C_M_phi_psi = +∂Mz/∂ϕψ in N·m².
    Rr (m) and eps_gamma define ϕγ(γ) (1.7). Fx, Fy, Mz : model output at the point.
    """

    kappa_x: ArrayLike
    alpha: ArrayLike
    gamma: ArrayLike
    phi_psi: ArrayLike
    Rr: ArrayLike
    eps_gamma: ArrayLike
    C_x_kappa_x: ArrayLike
    C_y_kappa_x: ArrayLike
    C_M_kappa_x: ArrayLike
    C_x_alpha: ArrayLike
    C_y_alpha: ArrayLike
    C_M_alpha: ArrayLike
    C_x_gamma: ArrayLike
    C_y_gamma: ArrayLike
    C_M_gamma: ArrayLike
    C_x_phi_psi: ArrayLike
    C_y_phi_psi: ArrayLike
    C_M_phi_psi: ArrayLike
    Fx: ArrayLike
    Fy: ArrayLike
    Mz: ArrayLike

    def matrix(self, convention: Convention = "jacobian") -> np.ndarray:
        """3×3 matrix over (κx, α, γ) of (1.48c); "jacobian" flips C̃Mκx and C̃Mα (not C̃Mγ)."""
        m = np.stack(
            [
                np.stack(np.broadcast_arrays(self.C_x_kappa_x, self.C_x_alpha, self.C_x_gamma), axis=-1),
                np.stack(np.broadcast_arrays(self.C_y_kappa_x, self.C_y_alpha, self.C_y_gamma), axis=-1),
                np.stack(np.broadcast_arrays(self.C_M_kappa_x, self.C_M_alpha, self.C_M_gamma), axis=-1),
            ],
            axis=-2,
        )
        if convention == "jacobian":
            m[..., 2, 0:2] *= -1.0
        elif convention != "book":
            raise ValueError(f"convention = {convention!r} is not valid; valid values: 'jacobian', 'book'")
        return m

    def jacobian(self) -> np.ndarray:
        """Signed Jacobian ∂(Fx, Fy, Mz)/∂(κx, α, γ, ϕψ), (..., 3, 4)."""
        m = self.matrix("jacobian")
        col = np.stack(np.broadcast_arrays(self.C_x_phi_psi, self.C_y_phi_psi, self.C_M_phi_psi), axis=-1)
        return np.concatenate([m, col[..., None]], axis=-1)

    def to_practical(self) -> PracticalStiffness:
        """Practical stiffnesses at (κx, tan α, ϕγ(γ), ϕψ) by (1.41), (1.42)."""
        kx, ky, pg, pp = geometrical_to_practical(
            self.kappa_x, self.alpha, self.gamma, self.phi_psi, self.Rr, self.eps_gamma
        )
        pa = practical_from_cornering_stiffness  # (1.41)
        ps = spin_from_camber_stiffness  # (1.42)
        Rr, e = self.Rr, self.eps_gamma
        b = np.broadcast_arrays
        C_kappa = np.stack(
            [
                np.stack(b(self.C_x_kappa_x, pa(self.C_x_alpha, ky)), axis=-1),
                np.stack(b(self.C_y_kappa_x, pa(self.C_y_alpha, ky)), axis=-1),
            ],
            axis=-2,
        )
        C_Mkappa = np.stack(b(self.C_M_kappa_x, pa(self.C_M_alpha, ky)), axis=-1)[..., None, :]
        C_phi = np.stack(
            [
                np.stack(b(ps(self.C_x_gamma, pg, Rr, e), self.C_x_phi_psi), axis=-1),
                np.stack(b(ps(self.C_y_gamma, pg, Rr, e), self.C_y_phi_psi), axis=-1),
            ],
            axis=-2,
        )
        C_Mphi = np.stack(b(ps(self.C_M_gamma, pg, Rr, e), self.C_M_phi_psi), axis=-1)[..., None, :]
        return PracticalStiffness(
            kx, ky, pg, pp, C_kappa, C_phi, C_Mkappa, C_Mphi, self.Fx, self.Fy, self.Mz, 1.0
        )


def _split(F0: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, ...]:
    """Book blocks from the signed Jacobian over (s1, s2, ϕγ, ϕψ) (1.26)/(1.31)."""
    C_t = J[..., 0:2, 0:2].copy()
    C_phi = J[..., 0:2, 2:4].copy()
    C_M = -J[..., 2:3, 0:2] + 0.0  # C̃Mσ = −∇σMzᵀ (1.26c), C̃Mκ = −∇κMzᵀ (1.31b)
    C_Mphi = J[..., 2:3, 2:4].copy()  # C̃Mϕ = +∇ϕMzᵀ (1.26d)
    return C_t, C_phi, C_M, C_Mphi, F0[..., 0], F0[..., 1], F0[..., 2]


def theoretical_stiffness(
    model: Model,
    sigma_x: ArrayLike,
    sigma_y: ArrayLike,
    phi_gamma: ArrayLike,
    phi_psi: ArrayLike,
    h: float = DEFAULT_H,
    length_scale: float = DEFAULT_LENGTH_SCALE,
    chi_gamma: ArrayLike = 1.0,
) -> TheoreticalStiffness:
    """Generalised theoretical stiffnesses (1.26), (1.28) of ``model`` by central differences.

    Parameters
    ----------
    model : ``model(sigma_x, sigma_y, phi_gamma, phi_psi) -> (Fx, Fy, Mz)``, vectorised over
        1-D arrays (N, N, N·m). It is called ONCE, with the base point and the 8 perturbed points
        of every point of the batch stacked into 1-D arrays.
    sigma_x, sigma_y : theoretical slips (dimensionless); phi_gamma, phi_psi : spins, 1/m.
        Broadcastable arrays: the result has their broadcast batch shape.
    h : step on the slips, dimensionless: h·max(1, |σ|). The default 1e-6 balances the
        truncation error ~ h²|F'''|/6 against the rounding error ~ ε|F|/h (ε ≈ 2.2e-16), giving
        about 1e-9 relative accuracy for smooth characteristics of unit slip scale.
    length_scale : L, m; the spin step is h·max(1/L, |ϕ|), i.e. h/L = 1e-5 1/m by default
        (L = 0.1 m ≈ a, so ϕL is of the order of the slips).
    chi_gamma : direction (dϕγ, dϕψ) = (χγ, 1 − χγ) dϕ of the total-spin stiffnesses (1.28).
        The default 1 puts the increment on the camber spin, as the geometrical slips
        (κx, α, γ) do (Sect. 1.4.3); pass ϕγ/ϕ to keep the split of the point. Models depending
        on ϕγ + ϕψ only give the same result for any χγ.
    """
    L = _check_length_scale(length_scale)
    x0 = (sigma_x, sigma_y, phi_gamma, phi_psi)
    steps = _steps(x0, (1.0, 1.0, 1.0 / L, 1.0 / L), h)
    F0, J, S = _central_jacobian(model, x0, steps)
    parts = _split(F0, J)
    point = [_out(np.broadcast_to(_arr(v), S)) for v in x0]
    return TheoreticalStiffness(*point, *parts[:4], *(_out(p) for p in parts[4:]), _out(chi_gamma))


def practical_stiffness(
    model: Model,
    kappa_x: ArrayLike,
    kappa_y: ArrayLike,
    phi_gamma: ArrayLike,
    phi_psi: ArrayLike,
    h: float = DEFAULT_H,
    length_scale: float = DEFAULT_LENGTH_SCALE,
    chi_gamma: ArrayLike = 1.0,
) -> PracticalStiffness:
    """Generalised practical stiffnesses (1.31) of a model written in theoretical slips.

    The model is composed with σ = κ/(1 + κx) (1.10) and differentiated numerically in
    (κx, κy, ϕγ, ϕψ) with one batched call; κx > −1 is required (also at κx − step).
    h, length_scale and chi_gamma as in :func:`theoretical_stiffness`.
    """
    L = _check_length_scale(length_scale)
    _check_kappa_x(kappa_x)

    def fun(kx: np.ndarray, ky: np.ndarray, pg: np.ndarray, pp: np.ndarray) -> tuple[Any, Any, Any]:
        sx, sy = practical_to_theoretical(kx, ky)  # (1.10)
        return model(_arr(sx), _arr(sy), pg, pp)

    x0 = (kappa_x, kappa_y, phi_gamma, phi_psi)
    steps = _steps(x0, (1.0, 1.0, 1.0 / L, 1.0 / L), h)
    F0, J, S = _central_jacobian(fun, x0, steps)
    parts = _split(F0, J)
    point = [_out(np.broadcast_to(_arr(v), S)) for v in x0]
    return PracticalStiffness(*point, *parts[:4], *(_out(p) for p in parts[4:]), _out(chi_gamma))


def geometrical_stiffness(
    model: Model,
    kappa_x: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    phi_psi: ArrayLike,
    Rr: ArrayLike,
    eps_gamma: ArrayLike = 0.0,
    h: float = DEFAULT_H,
    length_scale: float = DEFAULT_LENGTH_SCALE,
) -> GeometricalStiffness:
    """Generalised geometrical stiffnesses (1.34) of a model written in theoretical slips.

    The model is composed with (1.10)-(1.12) (κy = tan α, ϕγ = (1 − εγ) sin γ / Rr) and
    differentiated numerically in (κx, α, γ, ϕψ) with one batched call. Steps: h·max(1, |x|)
    on κx, α, γ (dimensionless, rad) and h·max(1/L, |ϕψ|) on ϕψ (see :func:`theoretical_stiffness`).
    Needs κx > −1, |α| < π/2, |γ| < π/2 (also at the perturbed points), Rr > 0 m, εγ in [0, 1).
    """
    L = _check_length_scale(length_scale)
    _check_Rr(Rr)
    _check_eps(eps_gamma)
    _check_kappa_x(kappa_x)
    _check_angle("alpha", alpha)
    _check_angle("gamma", gamma)

    def fun(
        kx: np.ndarray, a: np.ndarray, g: np.ndarray, pp: np.ndarray, r: np.ndarray, e: np.ndarray
    ) -> tuple[Any, Any, Any]:
        sx, sy, pg, pp2 = geometrical_to_theoretical(kx, a, g, pp, r, e)  # (1.10)-(1.12)
        return model(_arr(sx), _arr(sy), _arr(pg), _arr(pp2))

    x0 = (kappa_x, alpha, gamma, phi_psi)
    steps = _steps(x0, (1.0, 1.0, 1.0, 1.0 / L), h)
    F0, J, S = _central_jacobian(fun, x0, steps, passive=(Rr, eps_gamma))
    kx, a, g, pp, r, e = (_out(np.broadcast_to(_arr(v), S)) for v in (*x0, Rr, eps_gamma))
    o = _out
    return GeometricalStiffness(
        kx,
        a,
        g,
        pp,
        r,
        e,
        C_x_kappa_x=o(J[..., 0, 0]),
        C_y_kappa_x=o(J[..., 1, 0]),
        C_M_kappa_x=o(-J[..., 2, 0]),  # (1.31)
        C_x_alpha=o(J[..., 0, 1]),
        C_y_alpha=o(J[..., 1, 1]),
        C_M_alpha=o(-J[..., 2, 1]),  # (1.34a), (1.34c)
        C_x_gamma=o(J[..., 0, 2]),
        C_y_gamma=o(J[..., 1, 2]),
        C_M_gamma=o(J[..., 2, 2]),  # (1.34b), (1.34d)
        C_x_phi_psi=o(J[..., 0, 3]),
        C_y_phi_psi=o(J[..., 1, 3]),
        C_M_phi_psi=o(J[..., 2, 3]),
        Fx=o(F0[..., 0]),
        Fy=o(F0[..., 1]),
        Mz=o(F0[..., 2]),
    )


def conventional_stiffnesses(
    model: Model,
    Rr: float,
    eps_gamma: float = 0.0,
    h: float = DEFAULT_H,
    length_scale: float = DEFAULT_LENGTH_SCALE,
) -> dict[str, float]:
    """Conventional stiffnesses at the origin (1.27), (1.29), (1.32), (1.35) from one Jacobian.

    Computes the theoretical stiffnesses at σ = 0, ϕ = 0 and derives the others by the
    relations at the origin: Cκ = Cσ, CMκ = CMσ (1.38); Cα = Cκy (1.43);
    Cγ = (1 − εγ)/Rr · Cϕγ (1.44). Keys follow the book's subscripts, e.g. "C_x_sigma_x",
    "C_M_sigma_y", "C_y_phi_gamma", "C_y_alpha", "C_M_gamma"; "C_y_phi"/"C_M_phi" are the
    total-spin ones (1.29) taken along ϕγ.
    """
    st = theoretical_stiffness(model, 0.0, 0.0, 0.0, 0.0, h=h, length_scale=length_scale)
    Cs, Cp, CMs, CMp = st.C_sigma, st.C_phi, st.C_Msigma, st.C_Mphi
    out: dict[str, float] = {}
    for i, c in enumerate("xy"):
        for j, s in enumerate(("sigma_x", "sigma_y")):
            out[f"C_{c}_{s}"] = float(Cs[i, j])
            out[f"C_{c}_{s.replace('sigma', 'kappa')}"] = float(Cs[i, j])  # (1.38a)
        out[f"C_{c}_phi_gamma"] = float(Cp[i, 0])
        out[f"C_{c}_phi_psi"] = float(Cp[i, 1])
        out[f"C_{c}_phi"] = float(st.C_phi_total[i, 0])  # (1.29a)
        out[f"C_{c}_alpha"] = float(Cs[i, 1])  # (1.43)
        out[f"C_{c}_gamma"] = float(conventional_camber_stiffness(Cp[i, 0], Rr, eps_gamma))  # (1.44)
    for j, s in enumerate(("sigma_x", "sigma_y")):
        out[f"C_M_{s}"] = float(CMs[0, j])
        out[f"C_M_{s.replace('sigma', 'kappa')}"] = float(CMs[0, j])  # (1.38b)
    out["C_M_phi_gamma"] = float(CMp[0, 0])
    out["C_M_phi_psi"] = float(CMp[0, 1])
    out["C_M_phi"] = float(st.C_Mphi_total[0, 0])  # (1.29b)
    out["C_M_alpha"] = float(CMs[0, 1])  # (1.43)
    out["C_M_gamma"] = float(conventional_camber_stiffness(CMp[0, 0], Rr, eps_gamma))  # (1.44)
    return out


# --------------------------------------------------------------------------------------------
# local invertibility (Sect. 1.4.3)
# --------------------------------------------------------------------------------------------


def det_theoretical(stiffness: TheoreticalStiffness, convention: Convention = "jacobian") -> ArrayLike:
    """Determinant (1.48a) over (σx, σy, ϕ) (total spin along χγ), units N²·N·m².

    ``convention="jacobian"`` (default) is the determinant of ∂(Fx, Fy, Mz)/∂(σx, σy, ϕ), the
    Inverse Function Theorem condition. ``"book"`` takes the blocks of (1.48a) literally,
    [[C̃σ, C̃ϕ], [C̃Mσ, C̃Mϕ]] with C̃Mσ = −∂Mz/∂σ: this is not a Jacobian and its vanishing
    says nothing about invertibility: for the linear brush model (3.14)-(3.15) at the origin it
    is Cσ³(b²/3 − a²/9), zero for b = a/√3, while the Jacobian's Cσ³(b²/3 + a²/9) never vanishes.
    """
    return _out(np.linalg.det(stiffness.matrix(convention)))


def det_practical(stiffness: PracticalStiffness, convention: Convention = "jacobian") -> ArrayLike:
    """Determinant (1.48b) over (κx, κy, ϕ); conventions as in :func:`det_theoretical`."""
    return _out(np.linalg.det(stiffness.matrix(convention)))


def det_geometrical(stiffness: GeometricalStiffness, convention: Convention = "jacobian") -> ArrayLike:
    """Determinant (1.48c) over (κx, α, γ); "jacobian" negates C̃Mκx and C̃Mα (−∂Mz) only."""
    return _out(np.linalg.det(stiffness.matrix(convention)))


def is_locally_invertible(
    stiffness: TheoreticalStiffness | PracticalStiffness | GeometricalStiffness, rtol: float = 1e-8
) -> bool | np.ndarray:
    """Whether (Ft, Mz) is locally invertible at the point (1.48a-c), Inverse Function Theorem.

    Uses the signed Jacobian (``convention="jacobian"``). To make the test independent of units
    and scales, rows and then columns are normalised to unit Euclidean norm (a diagonal
    scaling, which does not change whether det = 0); by Hadamard's inequality the scaled
    determinant lies in [0, 1] in magnitude and the map is declared invertible if it exceeds
    ``rtol`` (the default 1e-8 is well above the ~1e-9 finite-difference noise of h = 1e-6).
    By (1.50), (1.52) the answer is the same for the three slip sets when σx < 1, |α|, |γ| < π/2.
    """
    m = stiffness.matrix("jacobian")
    rn = np.linalg.norm(m, axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        ms = np.where(rn > 0.0, m / np.where(rn > 0.0, rn, 1.0), 0.0)
        cn = np.linalg.norm(ms, axis=-2, keepdims=True)
        ms = np.where(cn > 0.0, ms / np.where(cn > 0.0, cn, 1.0), 0.0)
    ok = np.abs(np.linalg.det(ms)) > rtol
    return bool(ok) if np.ndim(ok) == 0 else ok


def det_theoretical_from_practical(det_prac: ArrayLike, sigma_x: ArrayLike) -> ArrayLike:
    """(1.49): det_theoretical = det_practical · det ∇σκᵀ = det_practical / (1 − σx)³.

    Holds for both conventions, with the same total-spin direction in both determinants; the
    theoretical determinant is at σ, the practical one at κ = σ/(1 − σx) (σx < 1).
    """
    sx = _check_sigma_x(sigma_x)
    return _out(_arr(det_prac) / (1.0 - sx) ** 3)  # (1.49)


def det_practical_from_geometrical(
    det_geom: ArrayLike, alpha: ArrayLike, gamma: ArrayLike, Rr: ArrayLike, eps_gamma: ArrayLike = 0.0
) -> ArrayLike:
    """(1.51), re-derived: det_practical = det_geometrical / [(1 + κy²) (1 − εγ) cos γ / Rr].

    ∂(κx, κy, ϕγ)/∂(κx, α, γ) = diag(1, 1 + κy², (1 − εγ) cos γ / Rr) with κy = tan α, so
    det_geometrical = det_practical · (1 + κy²)(1 − εγ) cos γ / Rr; the extracted (1.51) lacks the
    camber factor ∂ϕγ/∂γ. The practical determinant must take its spin column along ϕγ
    (chi_gamma = 1), since the geometrical slips (κx, α, γ) neglect ϕψ in the total spin
    (Sect. 1.4.3). Valid for both conventions; |α|, |γ| < π/2.
    """
    a = _check_angle("alpha", alpha)
    g = _check_angle("gamma", gamma)
    factor = (1.0 + np.tan(a) ** 2) * (1.0 - _check_eps(eps_gamma)) * np.cos(g) / _check_Rr(Rr)
    return _out(_arr(det_geom) / factor)  # (1.51)
