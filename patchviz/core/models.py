"""Transient tyre models of Chapter 6: single contact point and two-regime, as ODEs in s.

All models share ONE right-hand-side signature, ``rhs(s, state, program) -> dstate/ds``, with the
travelled distance s of (2.1) (ds = Vr dt, m) as the independent variable, so that the response
depends on the slip inputs only (Sect. 6.3). The input is a :class:`SlipProgram`, the theoretical
slips (σx, σy, ϕ) as functions of s; programs written in practical (1.9) or geometrical (1.12)
slips are converted with :mod:`patchviz.core.slips`.

Models (book Sect. 6.1 and 6.2):

* :class:`SingleContactPointFull` — full-nonlinear single contact point (6.4)-(6.10): the state is
  the transient slip σ′ (1.13), relaxed by the generalised relaxation lengths Λ̃σ(σ′, ϕ) = S C̃σ
  (6.7) of a steady model (default: the brush closed form (3.31) with the analytic stiffnesses
  (6.10)); forces and moment are the steady model at σ′ (6.1).
* :class:`SingleContactPointSemi` — semi-nonlinear (6.11)-(6.13): conventional, constant Λσ = S Cσ.
* :class:`SingleContactPointLinear` — linear (6.14): constant Λσ and the linear law (3.14) at σ′.
* :class:`TwoRegime` — the two-regime model (6.47): the state is the force (and moment), driven by
  the enhanced stiffnesses (6.48) from the sliding functions (6.38)-(6.41) towards the slip
  functions (6.32); Example 6.2.1 ((6.51)-(6.55), slip function (6.52)) and Example 6.2.2
  ((6.56)-(6.58), linear, with the moment) are the options ``slip_function="translational"`` and
  ``"linear"``; ``"inverse"`` inverts any steady model numerically (general (6.32)).

Each model takes ``slips="theoretical" | "practical" | "geometrical"``: the formulations of
Sects. 6.1.1.1-6.1.1.3 ((6.6), (6.16), (6.20)) and 6.2.2.1-6.2.2.3 ((6.47), (6.59), (6.63)).
The book writes the practical and geometrical forms in time with the speed VCx; in s of (2.1)
they carry VCx/Vr = 1 − σx = 1/(1 + κx) (from (1.6a), (1.9)), so all formulations share one s.

Use :func:`simulate` to integrate a model with :func:`scipy.integrate.solve_ivp`.

Units: SI throughout. Slips dimensionless, spin ϕ in 1/m, s in m, forces in N, moment in N·m,
stiffnesses Cσ in N, Cϕ and C_Mσy in N·m, C_Mϕ in N·m², carcass stiffness C′ in N/m, relaxation
lengths in m.

Book discrepancies and derivations (the extracted text is garbled; each was re-derived):

* (6.20) relaxes (κ′x, α′) towards (κx, α); differentiating (6.3a) with (1.15) as in (6.19)
  gives tan α − tan α′ on the right-hand side (the printed (6.19) also has the difference
  reversed). The exact form is implemented; it makes the geometrical formulation identical to
  the practical one.
* (6.25b) prints 1/(1 + κy); the chain rule (1.39)/(1.41) gives λ̃α = (1 + κy²) λ̃κy.
* (6.42) calls the practical sliding functions "theoretical" and cites (6.43) for itself.
* (6.53), (6.55), (6.57) are the rectangle. From (6.38)-(6.41) with A_P = ∫∫dA: in general
  C′σ = A_P k C′/(C′ + A_P k) and λ′ = Cσ/C′ + Cσ/(A_P k); Cσ/(A_P k) = a on the rectangle
  (6.55) but 8a/(3π) on the ellipse. C′Mϕ = ky ∫∫x² dA + kx ∫∫y² dA, i.e. Cϕ + C_Mϕ/a (6.57,
  PHYSICS.md) on the rectangle, Cϕ + 15π C_Mϕ/(32a) on the ellipse, Cϕ on the thin tyre.
* χλ below (6.55) is the ratio of the ENHANCED relaxation lengths (6.55): Table 6.1 gives
  χλ = 0.125/0.2 = 0.625 and σχ = χλσcr = 0.1875 > 0.17, as stated for Fig. 6.4 (the conventional
  ratio 0.4 would give 0.12 < 0.17).
* The bound σ < χλσcr of Example 6.2.1 is sufficient, not sharp: the friction circle repels the
  flow of (6.51) everywhere iff σ < 2√χλ/(1 + χλ) σcr (:func:`transient_critical_slip`).
* Fig. 6.2: the steady force at σ = χλσcr is μFz[1 − (1 − χλ)³] by (3.31): 70.4 % and 98.44 %
  for χλ = 1/3 and 3/4; χλ = 0.57 gives 92.05 %, the printed 92.1 % matches χλ = 4/7 = 0.571.

Numerics outside the book's domain (inactive inside it):

* Full-nonlinear SCP: in full sliding (|σ′| ≥ σcr) the brush stiffness C̃σ is singular in the
  radial direction, so (6.6) degenerates into a differential-algebraic system. ``stiffness_floor``
  (relative to Cσ, default 1e-4) adds floor·Cσ·I to C̃σ: a singular perturbation whose fast
  radial mode enforces the algebraic constraint (the carcass force stays on the friction circle).
  The fast mode is stiff: use an implicit method (LSODA, the default, BDF, Radau) for inputs
  beyond σcr; RK45 is correct but slow there.
* Two-regime with (6.52): the slip function exists only inside the friction circle |F| < μFz.
  On the circle the inverse of (3.31)-(3.32) is set-valued: every σ̂ = ρ F/|F| with ρ >= σcr
  gives the full-sliding force. A trajectory driven onto the circle (possible for σ above the
  bound of Example 6.2.1) therefore slides along it with the multiplier ρ >= σcr that cancels the
  outward radial part of dF/ds (ρ = F̂ᵀC′σ/(F̂ᵀC′F̂) in theoretical slips, a scalar root in the
  others); its equilibrium is the brush steady state F = μFz σ/|σ| (3.32a). Full sliding ends
  (event "release") when the partial-sliding flow turns inwards at ``TwoRegime.RELEASE_GAP`` =
  1e-6 inside the circle: (6.52) has an infinite slope on the circle, so the exact release is a
  grazing, infinitely stiff boundary layer; restarting 1e-6 μFz inside removes it.
* Switches: the arrival on the friction circle and the release (two-regime) are terminal events
  of solve_ivp, where the integration is restarted in the other mode; kinks and jumps of the
  input are program breakpoints; the onset of full sliding in the full-nonlinear SCP (|σ′| = σcr,
  where its rhs stays continuous) is only recorded. The default max_step, half the shortest
  relaxation length, keeps a step from spanning two switches.

Other findings: in Example 6.2.2 the moment couples into the lateral dynamics, so the linear
two-regime Fy(s) relaxes with two modes (0.178 m and 0.045 m for Table 6.1), not with
λ′σy = 0.2 m of (6.55); Fx is exactly exponential with λ′σx.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from . import closed
from . import slips as sl
from . import steady as steady_mod
from .params import TyreParams, check_finite

__all__ = [
    "MODEL_NAMES",
    "SLIP_SETS",
    "METHODS",
    "SlipProgram",
    "ModelResult",
    "TransientModel",
    "SingleContactPointFull",
    "SingleContactPointSemi",
    "SingleContactPointLinear",
    "TwoRegime",
    "make_model",
    "simulate",
    "steady_state",
    "relaxation_lengths",
    "translational_stiffness",
    "generalised_relaxation_lengths",
    "sliding_compliance",
    "enhanced_stiffness",
    "enhanced_slip_stiffness",
    "enhanced_relaxation_lengths",
    "enhanced_translational_relaxation_lengths",
    "chi_lambda",
    "transient_critical_slip",
    "sliding_functions",
    "translational_slip_function",
    "linear_slip_function",
    "slip_functions",
]

MODEL_NAMES = ("scp_full", "scp_semi", "scp_linear", "two_regime")
SLIP_SETS = ("theoretical", "practical", "geometrical")
METHODS = ("LSODA", "RK45", "BDF", "Radau")
STEADY_CHOICES = ("auto", "translational", "linear", "numerical")
SLIP_FUNCTIONS = ("translational", "linear", "inverse")

Channel = Callable[[np.ndarray], Any]


# =============================================================================================
# validation helpers
# =============================================================================================
def _check_choice(name: str, value: Any, valid: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in valid:
        raise ValueError(f"{name} = {value!r} is not valid; valid values: {', '.join(map(repr, valid))}")
    return value


def _check_positive(name: str, value: Any, unit: str = "", allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number; valid range: > 0 {unit}".rstrip()) from None
    if math.isnan(v) or v <= 0.0 or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} = {value!r} is out of range; valid range: > 0 {unit} and finite".rstrip())
    return v


def _check_params(params: Any) -> TyreParams:
    if not isinstance(params, TyreParams):
        raise ValueError(f"params = {params!r} is not valid; valid values: a TyreParams instance")
    return params


def _require_compliant(params: TyreParams, what: str) -> None:
    """The single contact point models need C′ (2.7): their relaxation lengths S Cσ (6.13) vanish
    for a rigid carcass, where (6.6) degenerates into the steady model σ′ = σ (no transient)."""
    if params.rigid_carcass:
        raise ValueError(
            f"Cx = {params.Cx!r}, Cy = {params.Cy!r}: {what} needs a compliant carcass, the relaxation "
            "lengths lambda = C_sigma/C' (6.13) vanish for a rigid one (sigma' = sigma, no transient); "
            "valid range: Cx > 0 and Cy > 0 N/m (the two-regime model also allows a rigid carcass)"
        )


def _require_isotropic(params: TyreParams, what: str) -> None:
    if not params.isotropic:
        raise ValueError(
            f"kx = {params.kx:g}, ky = {params.ky:g} N/m^3: {what} (3.31), (6.52) needs an isotropic "
            "tread; valid: kx == ky (or use steady='numerical' / slip_function='inverse')"
        )


def _carcass(params: TyreParams) -> tuple[np.ndarray, np.ndarray]:
    """C′ = diag(Cx, Cy) (2.8) and S = C′⁻¹ (2.7), N/m and m/N; S = 0 for a rigid carcass."""
    if params.rigid_carcass:
        return np.diag([np.inf, np.inf]), np.zeros((2, 2))
    return np.diag([params.Cx, params.Cy]), np.diag([1.0 / params.Cx, 1.0 / params.Cy])


def _conventional_sigma(params: TyreParams) -> np.ndarray:
    """Cσ = diag(Cσx, Cσy), N (3.14), (3.15)/(3.16)."""
    return np.diag([params.C_sigma_x, params.C_sigma_y])


# =============================================================================================
# input programs
# =============================================================================================
def _constant(value: float) -> Channel:
    v = float(value)

    def f(s: np.ndarray) -> np.ndarray:
        return np.full(np.shape(s), v)

    return f


def _channel(name: str, value: Any) -> Channel:
    """A number (constant) or a callable s -> value (vectorised over numpy arrays of s)."""
    if callable(value):
        return value
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} = {value!r} is not valid; valid values: a finite number or a callable"
        ) from None
    if not math.isfinite(v):
        raise ValueError(f"{name} = {value!r} is not finite; valid range: finite real numbers")
    return _constant(v)


def _finite_number(name: str, value: Any) -> float:
    return check_finite(name, value)


@dataclass(frozen=True)
class SlipProgram:
    """Theoretical slip inputs (σx(s), σy(s), ϕ(s)) over the travelled distance s (2.1), m.

    sigma_x, sigma_y : callables s -> σ (dimensionless), vectorised over numpy arrays.
    phi : callable s -> ϕ = ϕγ + ϕψ, 1/m (1.6b), (1.7).
    breakpoints : distances (m) where the input has a kink or a jump; :func:`simulate` restarts
        the integrator there. label : free text.

    Build with :meth:`step`, :meth:`table`, :meth:`ramp`, :meth:`sine`, :meth:`from_functions`;
    programs written in practical or geometrical slips with :meth:`from_practical`,
    :meth:`from_geometrical`. :meth:`at` evaluates (vectorised); :meth:`practical_at` and
    :meth:`geometrical_at` give the same input in the other slip sets.
    """

    sigma_x: Channel
    sigma_y: Channel
    phi: Channel
    breakpoints: tuple[float, ...] = ()
    label: str = ""

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_input(cls, program: Any) -> SlipProgram:
        """The same input as a :class:`~patchviz.core.transient.TransientInput` of the full contact
        patch (step, ramp, sine, table, wheel series): channels evaluated by its ``at`` (2.1),
        its breakpoints kept, so that both kinds of model see one program."""

        def channel(i: int) -> Channel:
            return lambda s: program.at(s)[i]

        bps = tuple(float(b) for b in program.breakpoints())
        return cls(channel(0), channel(1), channel(2), bps, label=f"{program.kind} input")

    @classmethod
    def from_functions(
        cls,
        sigma_x: Any = 0.0,
        sigma_y: Any = 0.0,
        phi: Any = 0.0,
        breakpoints: Sequence[float] = (),
        label: str = "functions",
    ) -> SlipProgram:
        """Each channel a number or a callable of s (m); breakpoints in m."""
        bps = tuple(sorted({_finite_number("breakpoints", b) for b in breakpoints}))
        return cls(
            _channel("sigma_x", sigma_x), _channel("sigma_y", sigma_y), _channel("phi", phi), bps, label
        )

    @classmethod
    def step(
        cls, sigma_x: float = 0.0, sigma_y: float = 0.0, phi: float = 0.0, start: float = 0.0
    ) -> SlipProgram:
        """Step input: 0 for s < start, (σx, σy, ϕ) for s >= start (m); constant for s > 0 by default."""
        vals = [_finite_number(n, v) for n, v in (("sigma_x", sigma_x), ("sigma_y", sigma_y), ("phi", phi))]
        s0 = _finite_number("start", start)

        def make(v: float) -> Channel:
            return lambda s: np.where(np.asarray(s, dtype=float) >= s0, v, 0.0)

        return cls(*(make(v) for v in vals), breakpoints=(s0,), label=f"step{tuple(vals)}")

    @classmethod
    def table(
        cls,
        s: Sequence[float],
        sigma_x: Sequence[float] | None = None,
        sigma_y: Sequence[float] | None = None,
        phi: Sequence[float] | None = None,
    ) -> SlipProgram:
        """Tabulated input, linear interpolation between the knots s (m, strictly increasing),
        constant beyond the ends; an omitted channel is 0. The knots are the breakpoints."""
        knots = np.asarray(s, dtype=float)
        if knots.ndim != 1 or knots.size < 2:
            raise ValueError(f"s has shape {knots.shape}; valid: a 1-D sequence of at least 2 distances (m)")
        if not np.all(np.isfinite(knots)) or np.any(np.diff(knots) <= 0.0):
            raise ValueError(
                f"s = {knots.tolist()!r} is not valid; valid: finite and strictly increasing (m)"
            )
        chans = []
        for name, vals in (("sigma_x", sigma_x), ("sigma_y", sigma_y), ("phi", phi)):
            if vals is None:
                chans.append(_constant(0.0))
                continue
            v = np.asarray(vals, dtype=float)
            if v.shape != knots.shape:
                raise ValueError(f"{name} has shape {v.shape}; valid: the shape of s, {knots.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name} = {v.tolist()!r} is not finite; valid range: finite real numbers")
            chans.append(lambda x, v=v: np.interp(np.asarray(x, dtype=float), knots, v))
        return cls(*chans, breakpoints=tuple(knots.tolist()), label="table")

    @classmethod
    def ramp(
        cls,
        sigma_x: float = 0.0,
        sigma_y: float = 0.0,
        phi: float = 0.0,
        length: float = 0.1,
        start: float = 0.0,
    ) -> SlipProgram:
        """Linear ramp from 0 at s = start to (σx, σy, ϕ) at s = start + length (m), constant after."""
        L = _check_positive("length", length, "m")
        s0 = _finite_number("start", start)
        return cls.table([s0, s0 + L], [0.0, sigma_x], [0.0, sigma_y], [0.0, phi])

    @classmethod
    def sine(
        cls,
        wavelength: float,
        sigma_x: float = 0.0,
        sigma_y: float = 0.0,
        phi: float = 0.0,
        offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
        phase: float = 0.0,
        start: float = 0.0,
    ) -> SlipProgram:
        """Harmonic input offset + amplitude·sin(2π(s − start)/wavelength + phase) for s >= start
        (0 before); amplitudes σx, σy (dimensionless), ϕ (1/m), wavelength in m, phase in rad."""
        lam = _check_positive("wavelength", wavelength, "m")
        amps = [_finite_number(n, v) for n, v in (("sigma_x", sigma_x), ("sigma_y", sigma_y), ("phi", phi))]
        if len(offset) != 3:
            raise ValueError(f"offset = {offset!r} is not valid; valid: a tuple (sigma_x, sigma_y, phi)")
        offs = [_finite_number("offset", v) for v in offset]
        ph0 = _finite_number("phase", phase)
        s0 = _finite_number("start", start)

        def make(amp: float, off: float) -> Channel:
            def f(s: np.ndarray) -> np.ndarray:
                x = np.asarray(s, dtype=float)
                return np.where(x >= s0, off + amp * np.sin(2.0 * np.pi * (x - s0) / lam + ph0), 0.0)

            return f

        return cls(*(make(a, o) for a, o in zip(amps, offs)), breakpoints=(s0,), label="sine")

    @classmethod
    def from_practical(cls, program: SlipProgram) -> SlipProgram:
        """Reinterpret ``program``'s channels as practical slips (κx, κy, ϕ) (1.9) and convert to
        theoretical ones with σ = κ/(1 + κx) (1.10) (:func:`slips.practical_to_theoretical`)."""
        if not isinstance(program, SlipProgram):
            raise ValueError(f"program = {program!r} is not valid; valid values: a SlipProgram")

        def sx(s: np.ndarray) -> np.ndarray:
            return np.asarray(sl.practical_to_theoretical(program.sigma_x(s), program.sigma_y(s))[0])

        def sy(s: np.ndarray) -> np.ndarray:
            return np.asarray(sl.practical_to_theoretical(program.sigma_x(s), program.sigma_y(s))[1])

        return cls(sx, sy, program.phi, program.breakpoints, f"practical({program.label})")

    @classmethod
    def from_geometrical(
        cls, program: SlipProgram, Rr: float, eps_gamma: float = 0.0, phi_psi: Any = 0.0
    ) -> SlipProgram:
        """Reinterpret ``program``'s channels as geometrical slips (κx, α, γ) (1.12), α and γ in rad,
        with the turn spin ϕψ (1/m, number or callable), and convert with (1.10)-(1.12)
        (:func:`slips.geometrical_to_theoretical`); ϕ = (1 − εγ) sin γ / Rr + ϕψ (1.7). Rr in m."""
        if not isinstance(program, SlipProgram):
            raise ValueError(f"program = {program!r} is not valid; valid values: a SlipProgram")
        r = _check_positive("Rr", Rr, "m")
        e = float(eps_gamma)
        if not (0.0 <= e < 1.0):
            raise ValueError(f"eps_gamma = {eps_gamma!r} is out of range; valid range: [0, 1)")
        pp = _channel("phi_psi", phi_psi)

        def conv(s: np.ndarray) -> tuple[Any, Any, Any, Any]:
            return sl.geometrical_to_theoretical(
                program.sigma_x(s), program.sigma_y(s), program.phi(s), pp(s), r, e
            )

        def sx(s: np.ndarray) -> np.ndarray:
            return np.asarray(conv(s)[0])

        def sy(s: np.ndarray) -> np.ndarray:
            return np.asarray(conv(s)[1])

        def ph(s: np.ndarray) -> np.ndarray:
            c = conv(s)
            return np.asarray(c[2]) + np.asarray(c[3])

        return cls(sx, sy, ph, program.breakpoints, f"geometrical({program.label})")

    # ------------------------------------------------------------------ evaluation
    def at(self, s: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(σx, σy, ϕ) at the distances s (m), arrays of the shape of s (0-d for a scalar)."""
        x = np.asarray(s, dtype=float)
        out = []
        for name, f in (("sigma_x", self.sigma_x), ("sigma_y", self.sigma_y), ("phi", self.phi)):
            v = np.array(np.broadcast_to(np.asarray(f(x), dtype=float), x.shape), dtype=float)
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name}(s) is not finite at s = {x[~np.isfinite(v)] if x.ndim else x!r} m")
            out.append(v)
        return out[0], out[1], out[2]

    def practical_at(self, s: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(κx, κy, ϕ) at s: κ = σ/(1 − σx) (1.9); needs σx < 1."""
        sx, sy, ph = self.at(s)
        kx, ky = sl.theoretical_to_practical(sx, sy)  # (1.9)
        return np.asarray(kx), np.asarray(ky), ph

    def geometrical_at(
        self, s: Any, Rr: float, eps_gamma: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(κx, α, γ) at s, rad, with all the spin read as camber spin (turn spin neglected, as in
        Sect. 6.2.1.3): α = arctan κy (1.12a), γ = arcsin(ϕRr/(1 − εγ)) (1.12b)."""
        sx, sy, ph = self.at(s)
        kx, alpha, gamma, _ = sl.theoretical_to_geometrical(sx, sy, ph, 0.0, Rr, eps_gamma)
        return np.asarray(kx), np.asarray(alpha), np.asarray(gamma)


def _check_program(program: Any) -> SlipProgram:
    """A :class:`SlipProgram`; the full contact patch's :class:`~patchviz.core.transient.TransientInput`
    is accepted as well (one input program drives every model)."""
    from .transient import TransientInput

    if isinstance(program, TransientInput):
        return SlipProgram.from_input(program)
    if not isinstance(program, SlipProgram):
        raise ValueError(
            f"program = {program!r} is not valid; valid values: a SlipProgram or a TransientInput"
        )
    return program


# =============================================================================================
# steady-state ingredients: stiffnesses, relaxation lengths
# =============================================================================================
def relaxation_lengths(params: TyreParams) -> np.ndarray:
    """Conventional relaxation lengths Λσ = S Cσ = diag(Cσx/C′x, Cσy/C′y), m (6.11), (6.13).

    Also the practical and geometrical ones at the origin, (6.18), (6.22), (6.24), (6.26).
    """
    _check_params(params)
    _require_compliant(params, "relaxation_lengths")
    _, S = _carcass(params)
    return S @ _conventional_sigma(params)  # (6.11), (6.13)


def translational_stiffness(params: TyreParams, sigma_x: Any, sigma_y: Any) -> np.ndarray:
    """Generalised slip stiffness C̃σ(σ) = ∇σFtᵀ of the brush model in pure translational slip,
    N, shape (..., 2, 2) (1.26a).

    Rectangle (and thin tyre), θ = σ/σcr < 1: (6.10a)-(6.10c); full sliding θ >= 1:
    μFz (I − σ̂σ̂ᵀ)/σ from (3.32a). Ellipse: Ft = f(σ) σ̂ with f from the closed form
    (:func:`closed.translational`), C̃σ = f′ σ̂σ̂ᵀ + (f/σ)(I − σ̂σ̂ᵀ), f′ by central differences.
    μ = ∞: Cσ I (3.14). Isotropic tread only.
    """
    _require_isotropic(params, "translational_stiffness")
    sx, sy = np.broadcast_arrays(np.asarray(sigma_x, dtype=float), np.asarray(sigma_y, dtype=float))
    Cs = params.C_sigma
    C = np.zeros(sx.shape + (2, 2))
    if math.isinf(params.mu):
        C[..., 0, 0] = C[..., 1, 1] = Cs  # (3.14)
        return C
    sig = np.hypot(sx, sy)
    scr = params.sigma_cr
    theta = sig / scr
    safe = np.where(sig > 0.0, sig, 1.0)
    hx, hy = np.where(sig > 0.0, sx / safe, 0.0), np.where(sig > 0.0, sy / safe, 0.0)
    if params.shape == "rectangular" or params.thin:
        Cxx = Cs * (
            1.0 - (2 * sx**2 + sy**2) / (scr * safe) + (sx / scr) ** 2 + (sy / scr) ** 2 / 3.0
        )  # (6.10a)
        Cyy = Cs * (
            1.0 - (2 * sy**2 + sx**2) / (scr * safe) + (sy / scr) ** 2 + (sx / scr) ** 2 / 3.0
        )  # (6.10b)
        Cxy = -Cs * sx * sy / scr * (1.0 / safe - 2.0 / (3.0 * scr))  # (6.10c)
        Cxx = np.where(sig > 0.0, Cxx, Cs)
        Cyy = np.where(sig > 0.0, Cyy, Cs)
        Cxy = np.where(sig > 0.0, Cxy, 0.0)
        full = theta >= 1.0
        g = params.mu * params.Fz / safe  # (3.32a) differentiated: μFz (I − σ̂σ̂ᵀ)/σ
        C[..., 0, 0] = np.where(full, g * (1.0 - hx**2), Cxx)
        C[..., 1, 1] = np.where(full, g * (1.0 - hy**2), Cyy)
        C[..., 0, 1] = C[..., 1, 0] = np.where(full, -g * hx * hy, Cxy)
        return C
    # ellipse: radial/tangential decomposition of Ft = f(σ) σ̂
    h = 1e-6 * scr
    m = sig.reshape(-1)
    Fx = np.asarray(closed.translational(params, np.concatenate([m + h, m - h, m]), 0.0).Fx)  # one call
    fp = ((Fx[: m.size] - Fx[m.size : 2 * m.size]) / (2.0 * h)).reshape(sig.shape)
    f = Fx[2 * m.size :].reshape(sig.shape)
    t = np.where(sig > 1e-9 * scr, f / safe, Cs)  # f(σ)/σ -> Cσ at the origin
    C[..., 0, 0] = fp * hx**2 + t * (1.0 - hx**2)
    C[..., 1, 1] = fp * hy**2 + t * (1.0 - hy**2)
    C[..., 0, 1] = C[..., 1, 0] = (fp - t) * hx * hy
    zero = sig == 0.0
    C[..., 0, 0] = np.where(zero, fp, C[..., 0, 0])
    C[..., 1, 1] = np.where(zero, fp, C[..., 1, 1])
    return C


# ------------------------------------------------------------------------------ steady models
class _Steady(ABC):
    """A steady-state model (Ft, Mz)(σ, ϕ) with its generalised slip stiffness C̃σ (1.26a)."""

    name = ""

    def __init__(self, params: TyreParams) -> None:
        self.params = params

    @abstractmethod
    def forces(self, sx: Any, sy: Any, ph: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Fx, Fy, Mz) in N, N, N·m at (σx, σy, ϕ), vectorised."""

    def stiffness(self, sx: Any, sy: Any, ph: Any) -> np.ndarray:
        """C̃σ(σ, ϕ), N, (..., 2, 2): by slips.theoretical_stiffness (central differences) (1.26a)."""

        def model(a: np.ndarray, b: np.ndarray, pg: np.ndarray, pp: np.ndarray) -> tuple[Any, Any, Any]:
            return self.forces(a, b, np.asarray(pg) + np.asarray(pp))

        st = sl.theoretical_stiffness(model, sx, sy, ph, 0.0, length_scale=self.params.a)
        return np.asarray(st.C_sigma)


class _TranslationalSteady(_Steady):
    """Brush model in pure translational slip, closed form (3.31)-(3.33) (ellipse row by row)."""

    name = "translational"

    def __init__(self, params: TyreParams) -> None:
        super().__init__(params)
        _require_isotropic(params, "the translational closed form")

    def forces(self, sx: Any, sy: Any, ph: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = np.asarray(ph, dtype=float)
        if np.any(p != 0.0):
            raise ValueError(
                f"phi = {p[p != 0.0].ravel()[0]!r} 1/m: the translational closed form (3.31) needs phi = 0; "
                "valid: phi = 0, or steady='numerical'"
            )
        r = closed.translational(self.params, sx, sy)  # (3.31)
        return np.asarray(r.Fx), np.asarray(r.Fy), np.asarray(r.Mz)

    def stiffness(self, sx: Any, sy: Any, ph: Any) -> np.ndarray:
        return translational_stiffness(self.params, sx, sy)  # (6.10)


class _LinearSteady(_Steady):
    """The linear (vanishing-sliding) law (3.14): Ft = Cσσ + Cϕϕ ey, Mz = −C_Mσy σy + C_Mϕ ϕ."""

    name = "linear"

    def forces(self, sx: Any, sy: Any, ph: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = self.params
        sx, sy, ph = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (sx, sy, ph)))
        return (
            p.C_sigma_x * sx,  # (3.14a)
            p.C_sigma_y * sy + p.C_phi * ph,  # (3.14a)
            -p.C_M_sigma_y * sy + p.C_M_phi * ph,  # (3.14b)
        )

    def stiffness(self, sx: Any, sy: Any, ph: Any) -> np.ndarray:
        shape = np.broadcast(np.asarray(sx), np.asarray(sy), np.asarray(ph)).shape
        return np.broadcast_to(_conventional_sigma(self.params), shape + (2, 2)).copy()


class _NumericalSteady(_Steady):
    """The general numerical brush solver (:func:`steady.solve_numerical`), any slips and spin."""

    name = "numerical"

    def __init__(self, params: TyreParams, n_xi: int = 60, n_eta: int = 20) -> None:
        super().__init__(params)
        self.n_xi, self.n_eta = int(n_xi), int(n_eta)

    def forces(self, sx: Any, sy: Any, ph: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = steady_mod.solve_numerical(
            self.params, sx, sy, ph, n_xi=self.n_xi, n_eta=self.n_eta, fields=False
        )
        return np.asarray(r.Fx), np.asarray(r.Fy), np.asarray(r.Mz)


class _CallableSteady(_Steady):
    """A user model ``f(sigma_x, sigma_y, phi) -> (Fx, Fy, Mz)`` (N, N, N·m), vectorised."""

    name = "callable"

    def __init__(self, params: TyreParams, fn: Callable[..., Any]) -> None:
        super().__init__(params)
        self.fn = fn

    def forces(self, sx: Any, sy: Any, ph: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        Fx, Fy, Mz = self.fn(sx, sy, ph)
        shape = np.broadcast(np.asarray(sx), np.asarray(sy), np.asarray(ph)).shape
        return tuple(np.broadcast_to(np.asarray(v, dtype=float), shape) for v in (Fx, Fy, Mz))  # type: ignore[return-value]


def _make_steady(params: TyreParams, steady: Any, n_xi: int = 60, n_eta: int = 20) -> _Steady:
    """Resolve the ``steady`` option: "auto" (translational closed form for an isotropic tread with
    finite μ, the linear law for μ = ∞, else numerical), "translational", "linear", "numerical"
    or a callable (σx, σy, ϕ) -> (Fx, Fy, Mz)."""
    if callable(steady):
        return _CallableSteady(params, steady)
    _check_choice("steady", steady, STEADY_CHOICES)
    if steady == "auto":
        if math.isinf(params.mu):
            steady = "linear"
        else:
            steady = "translational" if params.isotropic else "numerical"
    if steady == "translational":
        return _TranslationalSteady(params)
    if steady == "linear":
        return _LinearSteady(params)
    return _NumericalSteady(params, n_xi, n_eta)


def generalised_relaxation_lengths(
    params: TyreParams,
    slip_1: Any,
    slip_2: Any,
    phi: Any = 0.0,
    slips: str = "theoretical",
    steady: Any = "auto",
) -> np.ndarray:
    """Generalised relaxation lengths, m, (..., 2, 2), of a steady model at a point.

    theoretical (slip_1, slip_2) = (σx, σy): Λ̃σ = S C̃σ(σ, ϕ) (6.7), (6.9);
    practical (κx, κy): Λ̃κ = S C̃κ (6.17) = Λ̃σ ∇κσᵀ (6.23a), C̃κ by (1.36);
    geometrical (κx, α), α in rad: columns [λ̃xκx, λ̃yκx] and [λ̃xα, λ̃yα] (6.21), with
    λ̃α = λ̃κy/cos²α (6.25a), C̃α by (1.39).
    ``steady`` as in :class:`SingleContactPointFull`. At the origin all three equal Λσ (6.11),
    (6.24), (6.26).
    """
    _check_params(params)
    _require_compliant(params, "generalised_relaxation_lengths")
    _check_choice("slips", slips, SLIP_SETS)
    model = _make_steady(params, steady)
    _, S = _carcass(params)
    a, b = np.broadcast_arrays(np.asarray(slip_1, dtype=float), np.asarray(slip_2, dtype=float))
    if slips == "theoretical":
        return S @ model.stiffness(a, b, phi)  # (6.7)
    kx, ky = (a, b) if slips == "practical" else (a, np.tan(sl._check_angle("alpha", b)))
    sx, sy = (np.asarray(v) for v in sl.practical_to_theoretical(kx, ky))  # (1.10)
    Ck = _practical_stiffness(model.stiffness(sx, sy, phi), sx, sy)  # (1.36)
    if slips == "practical":
        return S @ Ck  # (6.17), (6.23a)
    return S @ _geometrical_columns(Ck, b)  # (6.21), (6.25a)


def _practical_stiffness(C_sigma: np.ndarray, sx: Any, sy: Any) -> np.ndarray:
    """C̃κ = C̃σ ∇κσᵀ at κ = σ/(1 − σx) (1.36) via :func:`slips.theoretical_to_practical_stiffness`."""
    zero_row = np.zeros(np.shape(C_sigma)[:-2] + (1, 2))
    Ck, _ = sl.theoretical_to_practical_stiffness(C_sigma, zero_row, sx, sy)
    return np.asarray(Ck)


def _geometrical_columns(C_kappa: np.ndarray, alpha: Any) -> np.ndarray:
    """[[C̃xκx, C̃xα], [C̃yκx, C̃yα]] with C̃α = C̃κy/cos²α (1.39), (6.19), (6.21)."""
    Cg = np.array(C_kappa, dtype=float, copy=True)
    a = np.asarray(alpha, dtype=float)
    Cg[..., 0, 1] = sl.cornering_from_practical_stiffness(C_kappa[..., 0, 1], a)  # (1.39)
    Cg[..., 1, 1] = sl.cornering_from_practical_stiffness(C_kappa[..., 1, 1], a)  # (1.39)
    return Cg


# ------------------------------------------------------------------------- two-regime matrices
def _patch_moments(params: TyreParams) -> dict[str, float]:
    """Area A_P (m²), first moments ∫∫x dA, ∫∫y dA (m³, zero: P symmetric about O) and second
    moments ∫∫x² dA, ∫∫y² dA (m⁴) of the patch (6.39). The thin tyre is one row of width 2b at
    η = 0 (its lever y is dropped, as in C_Mϕ = 0)."""
    a, b = params.a, params.b
    if params.shape == "rectangular" or params.thin:
        return {
            "A": 4.0 * a * b,
            "Sx": 0.0,
            "Sy": 0.0,
            "Ixx": 4.0 * a**3 * b / 3.0,
            "Iyy": 0.0 if params.thin else 4.0 * a * b**3 / 3.0,
        }
    return {
        "A": math.pi * a * b,
        "Sx": 0.0,
        "Sy": 0.0,
        "Ixx": math.pi * a**3 * b / 4.0,
        "Iyy": math.pi * a * b**3 / 4.0,
    }


def _sliding_matrices(params: TyreParams) -> tuple[np.ndarray, np.ndarray]:
    """The two matrices of (6.38): L [σ; ϕ] = (1/Vr) R [Ḟt; Ṁz].

    From (6.28) without ∂u/∂x and with vanishing sliding on the whole patch, ∂u/∂t = Vr(σ′ + Aϕx),
    σ′ = σ − S Ḟt/Vr (1.13), (2.7), integrated per (6.27):
      L = [[A_P K_t, K_t (−∫y, ∫x)ᵀ], [Iσ, Iϕ]],  R = [[I + A_P K_t S, 0], [Iσ S, 1]],
    Iσ = (−kx∫y, ky∫x) (6.39c), Iϕ = ky∫x² + kx∫y² (6.39d), A_P (6.39a), first moments (6.39b).
    """
    m = _patch_moments(params)
    _, S = _carcass(params)
    K = np.diag([params.kx, params.ky])  # (2.6)
    I_sigma = np.array([-params.kx * m["Sy"], params.ky * m["Sx"]])  # (6.39c)
    I_phi = params.ky * m["Ixx"] + params.kx * m["Iyy"]  # (6.39d)
    L = np.zeros((3, 3))
    L[:2, :2] = m["A"] * K  # (6.39a)
    L[:2, 2] = K @ np.array([-m["Sy"], m["Sx"]])  # (6.39b)
    L[2, :2] = I_sigma
    L[2, 2] = I_phi
    R = np.eye(3)
    R[:2, :2] = np.eye(2) + m["A"] * K @ S
    R[2, :2] = I_sigma @ S
    return L, R


def sliding_compliance(params: TyreParams) -> np.ndarray:
    """Matrix of generalised compliances [[S_F, S_M], [S_ϕF, S_ϕM]] (6.41), 3×3, over
    (Ḟx, Ḟy, Ṁz) -> (σ̌x, σ̌y, ϕ̌): units 1/N and 1/(N·m) (rows σ), 1/(N·m) and 1/(N·m²) (row ϕ).
    A rigid carcass is allowed (S = 0 in (6.38))."""
    _check_params(params)
    L, R = _sliding_matrices(params)
    return np.linalg.solve(L, R)  # (6.41)


def enhanced_stiffness(params: TyreParams) -> np.ndarray:
    """Enhanced slip and spin stiffnesses [[C′σ, C′ϕ], [C′Mσ, C′Mϕ]] = (6.41)⁻¹ (6.48), 3×3.

    For the symmetric patches it is diag(C′σx, C′σy, C′Mϕ): C′σ = A_P k C′/(C′ + A_P k), i.e.
    C′Cσ/(aC′ + Cσ) on the rectangle (6.53); C′Mϕ = ky∫x²dA + kx∫y²dA, i.e. Cϕ + C_Mϕ/a on the
    rectangle (6.57). Rigid carcass: C′σ = A_P K_t (Cσ/a on the rectangle). Units N (σ block),
    N·m (ϕ column and moment row), N·m (C′Mϕ multiplies ϕ in 1/m to give N·m per m).
    """
    _check_params(params)
    L, R = _sliding_matrices(params)
    return np.linalg.solve(R, L)  # (6.48)


def enhanced_slip_stiffness(params: TyreParams) -> np.ndarray:
    """The 2×2 translational block C′σ of (6.48), N; (6.53) on the rectangle."""
    return enhanced_stiffness(params)[:2, :2]


def _linear_jacobian(params: TyreParams) -> np.ndarray:
    """Signed Jacobian ∂(Fx, Fy, Mz)/∂(σx, σy, ϕ) of the linear law (3.14)."""
    p = params
    return np.array([[p.C_sigma_x, 0.0, 0.0], [0.0, p.C_sigma_y, p.C_phi], [0.0, -p.C_M_sigma_y, p.C_M_phi]])


def enhanced_relaxation_lengths(params: TyreParams) -> np.ndarray:
    """Enhanced relaxation lengths [[Λ′σ, Λ′ϕ], [Λ′Mσ, λ′Mϕ]] = C C′⁻¹ (6.50), 3×3.

    C is the signed Jacobian of the linear law (3.14) (the book's C_Mσ carries −∂Mz/∂σ (1.26c);
    (6.49) needs the Jacobian, so that C(σ − σ̂) ≈ F_lin(σ) − F). Entries in m (σ block and λ′Mϕ),
    dimensionless or m² elsewhere. The σ block is (6.55) for the rectangle.
    """
    return _linear_jacobian(params) @ np.linalg.inv(enhanced_stiffness(params))  # (6.50)


def enhanced_translational_relaxation_lengths(params: TyreParams) -> np.ndarray:
    """Λ′σ = Cσ C′σ⁻¹ = diag(a + Cσ/C′x, a + Cσ/C′y) on the rectangle, m (6.55)."""
    return _conventional_sigma(params) @ np.linalg.inv(enhanced_slip_stiffness(params))  # (6.55)


def chi_lambda(params: TyreParams) -> float:
    """Relaxation ratio χλ = smallest/largest enhanced relaxation length (6.55), dimensionless."""
    lam = np.diag(enhanced_translational_relaxation_lengths(params))
    return float(lam.min() / lam.max())


def transient_critical_slip(params: TyreParams, sharp: bool = False) -> float:
    """Transient critical slip of Example 6.2.1 (rectangle, isotropic), dimensionless.

    ``sharp=False``: the book's σχ = χλ σcr (below (6.55)): any constant σ < σχ keeps Ft(s) inside
    the friction circle. ``sharp=True``: 2√χλ/(1 + χλ) σcr, the largest |σ| for which the flow
    of (6.51) points into the circle at every point of it (minimise over the circle
    (cos²t + χ sin²t)/√(cos²t + χ² sin²t), attained at sin²t = 1/(1 + χ)); χλ <= that bound.
    """
    chi = chi_lambda(params)
    return (2.0 * math.sqrt(chi) / (1.0 + chi) if sharp else chi) * params.sigma_cr


def sliding_functions(
    params: TyreParams, dFx: Any, dFy: Any, dMz: Any = 0.0, slips: str = "theoretical"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sliding functions of the low-speed regime, linear in the force rates per unit Vr.

    theoretical (6.40): (σ̌x, σ̌y, ϕ̌) = (6.41)·(Ḟx, Ḟy, Ṁz);
    practical (6.42), (6.43): κ̌ = σ̌ (formally identical), ϕ̌;
    geometrical (6.44)-(6.46): (κ̌x, tan α̌ = κ̌y, sin γ̌ = Rr ϕ̌/(1 − εγ)), turn spin neglected.
    The rates are per unit speed (N/m, N·m/m); divide the result by Vr or VCx as in (6.29)-(6.31).
    """
    _check_choice("slips", slips, SLIP_SETS)
    S = sliding_compliance(params)
    F = np.stack(np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (dFx, dFy, dMz))), axis=-1)
    x = F @ S.T  # (6.40)
    a, b, c = x[..., 0], x[..., 1], x[..., 2]
    if slips == "geometrical":
        c = params.Rr * c / (1.0 - params.eps_gamma)  # (6.45)
    return a, b, c  # κ̌ = σ̌ (6.42), tan α̌ = κ̌y (6.44a)


# ------------------------------------------------------------------------------ slip functions
_ELLIPSE_TABLES: dict[TyreParams, PchipInterpolator] = {}


def _ellipse_inverse(params: TyreParams) -> PchipInterpolator:
    """θ as a function of w = (1 − |Ft|/μFz)^(1/3) for the ellipse's closed form, tabulated once."""
    key = params.replace(Cx=None, Cy=None)
    if key not in _ELLIPSE_TABLES:
        t = np.linspace(0.0, 1.0, 1601)
        theta = 1.0 - (1.0 - t) ** 2  # nodes clustered at θ = 1, where |Ft| saturates
        f = np.asarray(closed.translational(key, theta * key.sigma_cr, 0.0).Fx) / (key.mu * key.Fz)
        w = np.cbrt(np.clip(1.0 - f, 0.0, 1.0))
        order = np.argsort(w)
        w, theta = w[order], theta[order]
        keep = np.concatenate([[True], np.diff(w) > 0.0])
        _ELLIPSE_TABLES[key] = PchipInterpolator(w[keep], theta[keep])
    return _ELLIPSE_TABLES[key]


def translational_slip_function(
    params: TyreParams, Fx: Any, Fy: Any, clip: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Slip function σ̂(Ft) of pure translational slip, the inverse of (3.31) (6.52).

    Rectangle: σ̂ = σcr [1 − (1 − Ft/μFz)^(1/3)] Ft/Ft (6.52). Ellipse: the inverse of the
    row-by-row closed form, tabulated (monotone cubic in w = (1 − Ft/μFz)^(1/3)). μ = ∞:
    σ̂ = Ft/Cσ. Defined for Ft < μFz (ValueError beyond); ``clip=True`` returns σcr Ft/Ft on and
    beyond the friction circle (full sliding, θ = 1). Forces in N, result dimensionless.
    """
    _require_isotropic(params, "the translational slip function")
    fx, fy = np.broadcast_arrays(np.asarray(Fx, dtype=float), np.asarray(Fy, dtype=float))
    if math.isinf(params.mu):
        return fx / params.C_sigma, fy / params.C_sigma
    Ft = np.hypot(fx, fy)
    r = Ft / (params.mu * params.Fz)
    if not clip and np.any(r >= 1.0):
        raise ValueError(
            f"Ft = {float(np.max(Ft)):g} N: the slip function (6.52) is defined inside the friction circle; "
            f"valid range: Ft < mu*Fz = {params.mu * params.Fz:g} N"
        )
    rc = np.clip(r, 0.0, 1.0)
    if params.shape == "rectangular" or params.thin:
        theta = 1.0 - np.cbrt(1.0 - rc)  # (6.52)
    else:
        theta = np.asarray(_ellipse_inverse(params)(np.cbrt(1.0 - rc)))
    safe = np.where(Ft > 0.0, Ft, 1.0)
    mag = params.sigma_cr * theta / safe
    return np.where(Ft > 0.0, mag * fx, 0.0), np.where(Ft > 0.0, mag * fy, 0.0)  # (6.52)


def linear_slip_function(
    params: TyreParams, Fx: Any, Fy: Any, Mz: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slip and spin functions of the linear law (6.58): (σ̂x, σ̂y, ϕ̂)(Fx, Fy, Mz), the inverse of
    (3.14): σ̂x = Fx/Cσx, σ̂y = (C_Mϕ Fy − Cϕ Mz)/D, ϕ̂ = (C_Mσy Fy + Cσy Mz)/D with
    D = C_Mσy Cϕ + C_Mϕ Cσy. N, N·m in; dimensionless and 1/m out."""
    p = params
    fx, fy, mz = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (Fx, Fy, Mz)))
    D = p.C_M_sigma_y * p.C_phi + p.C_M_phi * p.C_sigma_y  # (6.58)
    return (
        fx / p.C_sigma_x,  # (6.58), first row
        (p.C_M_phi * fy - p.C_phi * mz) / D,  # (6.58), second row
        (p.C_M_sigma_y * fy + p.C_sigma_y * mz) / D,  # (6.58), third row
    )


def slip_functions(
    params: TyreParams,
    Fx: Any,
    Fy: Any,
    Mz: Any = 0.0,
    kind: str = "translational",
    slips: str = "theoretical",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slip functions of the high-speed regime in the three slip sets (6.32)-(6.34).

    kind "translational" (6.52) (ϕ̂ = 0) or "linear" (6.58). theoretical: (σ̂x, σ̂y, ϕ̂) (6.32);
    practical: (κ̂x, κ̂y, ϕ̂) with κ̂ = σ̂/(1 − σ̂x) (1.9), (6.33); geometrical: (κ̂x, α̂, γ̂) in rad,
    α̂ = arctan κ̂y, γ̂ = arcsin(ϕ̂Rr/(1 − εγ)) (1.12), (6.34), turn spin neglected.
    """
    _check_choice("kind", kind, ("translational", "linear"))
    _check_choice("slips", slips, SLIP_SETS)
    if kind == "translational":
        a, b = translational_slip_function(params, Fx, Fy)
        c = np.zeros_like(a)
    else:
        a, b, c = linear_slip_function(params, Fx, Fy, Mz)
    if slips == "theoretical":
        return a, b, c
    kx, ky = (np.asarray(v) for v in sl.theoretical_to_practical(a, b))  # (1.9)
    if slips == "practical":
        return kx, ky, c
    _, al, ga, _ = sl.practical_to_geometrical(kx, ky, c, 0.0, params.Rr, params.eps_gamma)  # (1.12)
    return kx, np.asarray(al), np.asarray(ga)


# =============================================================================================
# models
# =============================================================================================
class TransientModel(ABC):
    """Common interface of the Chapter 6 models.

    ``rhs(s, state, program)`` is dstate/ds (s in m, (2.1)); ``outputs(s, state, program)`` gives
    (Fx, Fy, Mz) in N, N, N·m, vectorised over states of shape (n_state, N) and s of shape (N,);
    ``initial_state()`` the undeformed state; ``equilibrium`` the steady state vector for constant
    inputs and ``steady_state`` its outputs.
    """

    name = ""
    equations: tuple[str, ...] = ()

    def __init__(self, params: TyreParams, slips: str = "theoretical") -> None:
        self.params = _check_params(params)
        self.slips = _check_choice("slips", slips, SLIP_SETS)

    # ------------------------------------------------------------------ interface
    @property
    @abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of the state components."""

    @property
    def n_state(self) -> int:
        return len(self.state_names)

    @abstractmethod
    def state_scale(self) -> np.ndarray:
        """Typical magnitude of each state component (for the absolute tolerances)."""

    @abstractmethod
    def length_scale(self) -> float:
        """Shortest relaxation length of the model, m (sets the default max_step of simulate)."""

    @abstractmethod
    def rhs(self, s: float, state: np.ndarray, program: SlipProgram) -> np.ndarray:
        """dstate/ds at s (m)."""

    @abstractmethod
    def outputs(self, s: Any, state: np.ndarray, program: SlipProgram) -> tuple[np.ndarray, ...]:
        """(Fx, Fy, Mz), N, N, N·m."""

    @abstractmethod
    def equilibrium(self, sigma_x: Any, sigma_y: Any, phi: Any = 0.0) -> np.ndarray:
        """Steady state vector for constant theoretical inputs, shape (n_state, ...)."""

    @abstractmethod
    def initial_state(
        self, program: SlipProgram | None = None, forces: Sequence[float] | None = None
    ) -> np.ndarray:
        """Undeformed initial state (forces None), or the state carrying the given (Fx, Fy, Mz)."""

    #: Hybrid mode of the model (e.g. "full_sliding"), set by :func:`simulate` through
    #: :meth:`start` and :meth:`on_switch`; None lets ``rhs`` decide from the state alone.
    mode: str | None = None
    #: Names of the events the model may report.
    event_names: tuple[str, ...] = ()

    def events(
        self, program: SlipProgram
    ) -> list[tuple[str, Callable[[float, np.ndarray], float], float, bool]]:
        """Events (name, g(s, state), direction, terminal) of the current mode: a terminal event is
        a non-smooth switch of the rhs (simulate restarts there), the others are only recorded."""
        return []

    def start(self, s: float, state: np.ndarray, program: SlipProgram) -> None:
        """Set the hybrid mode for an integration starting from (s, state)."""
        self.mode = None

    def on_switch(self, name: str, s: float, state: np.ndarray, program: SlipProgram) -> np.ndarray:
        """Update the mode after the terminal event ``name`` at s (m); the state to restart from."""
        return state

    def check_program(self, program: SlipProgram, s: np.ndarray) -> None:
        """Validate the inputs on the distances s (m) for this model (raises ValueError)."""
        sx, sy, ph = program.at(s)
        if self.slips != "theoretical" and np.any(sx >= 1.0):
            raise ValueError(
                f"sigma_x = {float(np.max(sx))!r}: the {self.slips} formulation needs sigma_x < 1 "
                "(kappa = sigma/(1 - sigma_x), (1.9)); valid range: sigma_x < 1"
            )
        if self.slips == "geometrical":
            lim = (1.0 - self.params.eps_gamma) / self.params.Rr
            if np.any(np.abs(ph) >= lim):
                raise ValueError(
                    f"phi = {float(ph[np.argmax(np.abs(ph))])!r} 1/m: the geometrical formulation reads the "
                    f"spin as camber, gamma = arcsin(phi*Rr/(1 - eps_gamma)) (1.12b); valid range: "
                    f"|phi| < {lim:g} 1/m"
                )

    def steady_state(self, sigma_x: Any, sigma_y: Any, phi: Any = 0.0) -> tuple[np.ndarray, ...]:
        """(Fx, Fy, Mz) at the equilibrium for constant inputs (N, N, N·m), vectorised."""
        sx, sy, ph = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (sigma_x, sigma_y, phi)))
        prog = SlipProgram.step(0.0, 0.0, 0.0)
        y = self.equilibrium(sx, sy, ph)
        return self._outputs_from(y, sx, sy, ph, prog)

    @abstractmethod
    def _outputs_from(
        self, state: np.ndarray, sx: np.ndarray, sy: np.ndarray, ph: np.ndarray, program: SlipProgram
    ) -> tuple[np.ndarray, ...]:
        """Outputs from the state and the input values at the same points."""


# ------------------------------------------------------------------------ single contact point
class _SingleContactPoint(TransientModel):
    """Shared machinery of the single contact point models (Sect. 6.1).

    The state is the transient slip of the chosen formulation: σ′ (1.13) (theoretical), κ′ (1.14)
    (practical) or (κ′x, α′) (1.14), (1.15) (geometrical). From (2.7) and (1.13)/(1.14) the carcass
    force obeys dFt/ds = C′(σ − σ′) = C′(κ − κ′)/(1 + κx) (the latter from VCx/Vr = 1/(1 + κx));
    with Ft = Ft(σ′, ϕ) (6.1) and the ϕ̇ terms dropped (6.5), M dσ′/ds = C′(σ − σ′), M the slip
    stiffness of the variant, i.e. Λ dσ′/ds + σ′ = σ with Λ = S M (6.6), (6.16), (6.20).
    """

    variant = ""

    def __init__(
        self,
        params: TyreParams,
        slips: str = "theoretical",
        steady: Any = "auto",
        stiffness_floor: float = 1e-4,
        n_xi: int = 60,
        n_eta: int = 20,
    ) -> None:
        super().__init__(params, slips)
        _require_compliant(params, f"the single contact point model ({self.name})")
        self.Cc, self.S = _carcass(params)
        self.C0 = _conventional_sigma(params)
        self.Lambda = self.S @ self.C0  # (6.11), (6.13), (6.18), (6.22)
        self.stiffness_floor = float(stiffness_floor)
        if not (self.stiffness_floor >= 0.0 and math.isfinite(self.stiffness_floor)):
            raise ValueError(
                f"stiffness_floor = {stiffness_floor!r} is out of range; valid range: >= 0, finite"
            )
        self.steady = _make_steady(params, "linear" if self.variant == "linear" else steady, n_xi, n_eta)

    @property
    def state_names(self) -> tuple[str, ...]:
        return {
            "theoretical": ("sigma_x_t", "sigma_y_t"),
            "practical": ("kappa_x_t", "kappa_y_t"),
            "geometrical": ("kappa_x_t", "alpha_t"),
        }[self.slips]

    def state_scale(self) -> np.ndarray:
        s = self.params.sigma_cr if math.isfinite(self.params.sigma_cr) else 0.1
        return np.array([s, s])

    def length_scale(self) -> float:
        """min(λσx, λσy) of (6.13), m."""
        return float(np.min(np.diag(self.Lambda)))

    def check_program(self, program: SlipProgram, s: np.ndarray) -> None:
        super().check_program(program, s)
        if isinstance(self.steady, _TranslationalSteady):
            ph = program.at(s)[2]
            if np.any(ph != 0.0):
                raise ValueError(
                    f"phi = {float(ph[ph != 0.0][0])!r} 1/m: steady='translational' (3.31), (6.8) needs "
                    "phi = 0; valid: phi = 0, or steady='numerical' / 'linear' / a callable"
                )

    # ------------------------------------------------------------------ slips of the state
    def _theoretical(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """σ′ from the state: itself, κ′/(1 + κ′x) (1.10), or with κ′y = tan α′ (1.11)."""
        a, b = np.asarray(state[0], dtype=float), np.asarray(state[1], dtype=float)
        if self.slips == "theoretical":
            return a, b
        ky = b if self.slips == "practical" else np.tan(b)
        sx, sy = sl.practical_to_theoretical(a, ky)  # (1.10)
        return np.asarray(sx), np.asarray(sy)

    def _drive(self, s: float, state: np.ndarray, program: SlipProgram) -> tuple[np.ndarray, float]:
        """The right-hand side C′·(input − state)·VCx/Vr of (6.4), (6.15), (6.19) in s, and ϕ."""
        sx, sy, ph = (float(v) for v in program.at(s))
        if self.slips == "theoretical":
            diff = np.array([sx - state[0], sy - state[1]])  # (6.4)
        else:
            kx, ky = (float(v) for v in sl.theoretical_to_practical(sx, sy))  # (1.9)
            ratio = 1.0 / (1.0 + kx)  # VCx/Vr = 1 − σx
            if self.slips == "practical":
                diff = ratio * np.array([kx - state[0], ky - state[1]])  # (6.15), (6.16)
            else:
                diff = ratio * np.array([kx - state[0], ky - math.tan(state[1])])  # (6.19)
        return self.Cc @ diff, ph

    def _matrix(self, state: np.ndarray, ph: float) -> np.ndarray:
        """Slip stiffness M of the variant in the formulation's slips, N."""
        return self.C0  # (6.11)-(6.13), (6.18), (6.22): conventional, the same in all formulations

    def rhs(self, s: float, state: np.ndarray, program: SlipProgram) -> np.ndarray:
        """dσ′/ds = M⁻¹ C′(σ − σ′) (6.6), (6.12a); dκ′/ds (6.16); d(κ′x, α′)/ds (6.20) in s."""
        y = np.asarray(state, dtype=float)
        b, ph = self._drive(s, y, program)
        return np.linalg.solve(self._matrix(y, ph), b)

    def outputs(self, s: Any, state: np.ndarray, program: SlipProgram) -> tuple[np.ndarray, ...]:
        sx, sy, ph = program.at(s)
        return self._outputs_from(np.asarray(state, dtype=float), sx, sy, ph, program)

    def _outputs_from(
        self, state: np.ndarray, sx: np.ndarray, sy: np.ndarray, ph: np.ndarray, program: SlipProgram
    ) -> tuple[np.ndarray, ...]:
        a, b = self._theoretical(state)
        return self.steady.forces(a, b, np.broadcast_to(ph, np.shape(a)))  # (6.1), (6.2), (6.3), (6.8b,c)

    def equilibrium(self, sigma_x: Any, sigma_y: Any, phi: Any = 0.0) -> np.ndarray:
        """σ′ = σ (6.6), κ′ = κ (6.16) or (κ′x, α′) = (κx, α) (6.20) at equilibrium."""
        sx, sy = np.broadcast_arrays(np.asarray(sigma_x, dtype=float), np.asarray(sigma_y, dtype=float))
        if self.slips == "theoretical":
            return np.stack([sx, sy])
        kx, ky = (np.asarray(v) for v in sl.theoretical_to_practical(sx, sy))  # (1.9)
        return np.stack([kx, ky if self.slips == "practical" else np.arctan(ky)])  # (1.12a)

    def initial_state(
        self, program: SlipProgram | None = None, forces: Sequence[float] | None = None
    ) -> np.ndarray:
        """Zero transient slip (undeformed carcass) or the σ′ carrying the forces (Fx, Fy[, Mz]) (N):
        σ′ = σ̂(Ft) by (6.52) for the translational steady model, by (3.14) inverted for the
        linear one (with ϕ = program's ϕ(0))."""
        if forces is None:
            return np.zeros(2)
        f = [float(v) for v in forces]
        if len(f) < 2:
            raise ValueError(f"forces = {forces!r} is not valid; valid: (Fx, Fy) or (Fx, Fy, Mz) in N, N·m")
        if isinstance(self.steady, _TranslationalSteady):
            a, b = translational_slip_function(self.params, f[0], f[1])  # (6.52)
        elif isinstance(self.steady, _LinearSteady):
            ph = float(program.at(0.0)[2]) if program is not None else 0.0
            a = f[0] / self.params.C_sigma_x  # (3.14a) inverted
            b = (f[1] - self.params.C_phi * ph) / self.params.C_sigma_y
        else:
            raise ValueError(
                f"forces = {forces!r}: initial forces need steady='translational' or 'linear' (an explicit "
                "inverse); pass the transient slips as the initial state instead"
            )
        return np.asarray(self.equilibrium(a, b), dtype=float).reshape(2)


class SingleContactPointFull(_SingleContactPoint):
    """Full-nonlinear single contact point model (6.4)-(6.10), Example 6.1.1.

    Λ̃σ(σ′, ϕ) dσ′/ds + σ′ = σ with Λ̃σ = S C̃σ(σ′, ϕ) (6.6), (6.7); Ft = Ft(σ′, ϕ),
    Mz = Mz(σ′, ϕ) (6.1). Practical (6.16), (6.17) and geometrical (6.20), (6.21) formulations via
    ``slips``; C̃κ by (1.36) (i.e. (6.23a)), C̃α by (1.39) (i.e. (6.25a)).

    Parameters
    ----------
    params : TyreParams with a compliant carcass (Cx, Cy in N/m).
    slips : "theoretical" | "practical" | "geometrical".
    steady : the steady model behind Ft(σ′, ϕ) and C̃σ: "auto" (the translational closed form
        (3.31) with the analytic (6.10) for an isotropic tread, else numerical), "translational",
        "numerical" (:func:`steady.solve_numerical` on an n_xi × n_eta grid, stiffnesses by
        :func:`slips.theoretical_stiffness`), "linear" or a callable (σx, σy, ϕ) -> (Fx, Fy, Mz).
    stiffness_floor : floor·Cσ·I added to C̃σ (dimensionless, default 1e-4; see the module notes).
    """

    name = "scp_full"
    variant = "full"
    equations = (
        "6.1a",
        "6.1b",
        "6.4",
        "6.5",
        "6.6",
        "6.7",
        "6.8a",
        "6.8b",
        "6.8c",
        "6.9",
        "6.10a",
        "6.10b",
        "6.10c",
    )

    def _matrix(self, state: np.ndarray, ph: float) -> np.ndarray:
        """C̃σ(σ′, ϕ) (6.7), C̃κ (6.17), (1.36) or the geometrical columns (6.21), (1.39), + floor."""
        a, b = self._theoretical(state)
        C = self.steady.stiffness(a, b, ph)  # (1.26a), (6.10)
        if self.slips != "theoretical":
            C = _practical_stiffness(C, a, b)  # (1.36), (6.23a)
            if self.slips == "geometrical":
                C = _geometrical_columns(C, state[1])  # (1.39), (6.25a)
        return np.asarray(C, dtype=float).reshape(2, 2) + self.stiffness_floor * self.params.C_sigma * np.eye(
            2
        )

    @property
    def event_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return ("full_sliding",) if self._translational else ()

    @property
    def _translational(self) -> bool:
        return isinstance(self.steady, _TranslationalSteady) and math.isfinite(self.params.mu)

    def events(
        self, program: SlipProgram
    ) -> list[tuple[str, Callable[[float, np.ndarray], float], float, bool]]:
        """|σ′| = σcr, onset of full sliding of the brush model (3.32) (recorded, the rhs is
        continuous there)."""
        if not self._translational:
            return []

        def full_sliding(s: float, y: np.ndarray) -> float:
            a, b = self._theoretical(y)
            return float(np.hypot(a, b)) / self.params.sigma_cr - 1.0

        return [("full_sliding", full_sliding, 1.0, False)]


class SingleContactPointSemi(_SingleContactPoint):
    """Semi-nonlinear single contact point model (6.11)-(6.13), Example 6.1.2.

    Λσ dσ′/ds + σ′ = σ with the conventional Λσ = S Cσ = diag(λσx, λσy) (6.11), (6.13) (also in the
    practical (6.18), (6.24) and geometrical (6.22), (6.26) formulations); Ft = Ft(σ′, ϕ),
    Mz = Mz(σ′, ϕ) from the steady model (6.8b), (6.8c). Options as in :class:`SingleContactPointFull`.
    """

    name = "scp_semi"
    variant = "semi"
    equations = ("6.1a", "6.1b", "6.8b", "6.8c", "6.11", "6.12a", "6.13")


class SingleContactPointLinear(_SingleContactPoint):
    """Linear single contact point model (6.14), Example 6.1.3.

    Λσ dσ′/ds + σ′ = σ (6.12a), (6.13) and the linear law at the transient slip:
    Ft = Cσσ′ + Cϕϕ ey, Mz = −C_Mσy σ′y + C_Mϕ ϕ ((6.14), with the spin terms of (3.14)).
    Practical: the same law in κ′ (Cκ = Cσ, C_Mκ = C_Mσ (1.38)); geometrical: Fx = Cσx κ′x,
    Fy = Cσy α′ + Cγ γ, Mz = −C_Mσy α′ + C_Mγ γ (Cα = Cκy (1.43), Cγ = (1 − εγ)Cϕ/Rr (1.44)).
    Each converges to its own linear law, e.g. Cσσ in theoretical slips (compare like with like).
    """

    name = "scp_linear"
    variant = "linear"
    equations = ("6.12a", "6.13", "6.14a", "6.14b", "3.14a", "3.14b")

    def _outputs_from(
        self, state: np.ndarray, sx: np.ndarray, sy: np.ndarray, ph: np.ndarray, program: SlipProgram
    ) -> tuple[np.ndarray, ...]:
        p = self.params
        a, b = np.asarray(state[0], dtype=float), np.asarray(state[1], dtype=float)
        ph = np.broadcast_to(np.asarray(ph, dtype=float), np.shape(a))
        if self.slips == "geometrical":
            cg = (1.0 - p.eps_gamma) / p.Rr  # (1.44)
            gamma = np.asarray(sl.camber_from_spin(ph, p.Rr, p.eps_gamma))  # (1.12b)
            return (
                p.C_sigma_x * a,
                p.C_sigma_y * b + cg * p.C_phi * gamma,
                -p.C_M_sigma_y * b + cg * p.C_M_phi * gamma,
            )
        return (
            p.C_sigma_x * a,  # (6.14a)
            p.C_sigma_y * b + p.C_phi * ph,  # (6.14a), (3.14a)
            -p.C_M_sigma_y * b + p.C_M_phi * ph,  # (6.14b), (3.14b)
        )

    def initial_state(
        self, program: SlipProgram | None = None, forces: Sequence[float] | None = None
    ) -> np.ndarray:
        """Zero, or the transient slips carrying the forces (Fx, Fy[, Mz]) (N) by the linear law."""
        if forces is None:
            return np.zeros(2)
        f = [float(v) for v in forces]
        if len(f) < 2:
            raise ValueError(f"forces = {forces!r} is not valid; valid: (Fx, Fy) or (Fx, Fy, Mz) in N, N·m")
        p = self.params
        ph = float(program.at(0.0)[2]) if program is not None else 0.0
        spin = p.C_phi * ph  # (3.14a)
        if self.slips == "geometrical":
            spin = (1.0 - p.eps_gamma) / p.Rr * p.C_phi * float(sl.camber_from_spin(ph, p.Rr, p.eps_gamma))
        return np.array([f[0] / p.C_sigma_x, (f[1] - spin) / p.C_sigma_y])  # the linear law inverted


# ---------------------------------------------------------------------------------- two-regime
class TwoRegime(TransientModel):
    """Two-regime model (6.47): dF/ds = C′ (x − x̂(F)), F = (Fx, Fy, Mz), x = (σx, σy, ϕ).

    C′ is the enhanced stiffness matrix (6.48) from the sliding functions (6.38)-(6.41) (a rigid
    carcass is allowed: S = 0, C′σ = A_P K_t); x̂ are the slip functions (6.32), the inverse of a
    steady model. In s (2.1) the speeds of (6.47) cancel. Equivalently Λ′ dF/ds = C(x − x̂) (6.49).

    Parameters
    ----------
    params : TyreParams (C′ may be rigid).
    slip_function :
        "translational" — Example 6.2.1 (6.51)-(6.55): state (Fx, Fy), σ̂ from (6.52), ϕ = 0 only,
        isotropic tread; Mz is output quasi-statically as the steady Mz(σ̂(Ft)) (3.31b), since the
        model has no moment dynamics (remark after Example 6.2.1).
        "linear" — Example 6.2.2 (6.56)-(6.58): state (Fx, Fy, Mz), slip functions of the linear law.
        "inverse" — general (6.32): x̂(F) by Newton's method on the steady model ``steady``
        ("numerical" brush solver by default, or a callable (σx, σy, ϕ) -> (Fx, Fy, Mz)).
    slips : "theoretical" (6.47), "practical" (6.59) with κ̂ = σ̂/(1 − σ̂x) and C′κ ≡ C′σ (6.60),
        "geometrical" (6.63) with tan α̂ = κ̂y, sin γ̂ = Rr ϕ̂/(1 − εγ), C′γ = (1 − εγ)C′ϕ/Rr (6.64),
        (6.65). In s the VCx-terms carry VCx/Vr = 1/(1 + κx).
    """

    name = "two_regime"
    equations = (
        "6.27a", "6.27b", "6.28", "6.32a", "6.35a", "6.38", "6.39a", "6.39b", "6.39c", "6.39d", "6.40",
        "6.41", "6.47", "6.48", "6.49", "6.50",
    )  # fmt: skip

    def __init__(
        self,
        params: TyreParams,
        slip_function: Any = "translational",
        slips: str = "theoretical",
        steady: Any = "numerical",
        n_xi: int = 60,
        n_eta: int = 20,
    ) -> None:
        super().__init__(params, slips)
        self.kind = _check_choice("slip_function", slip_function, SLIP_FUNCTIONS)
        C3 = enhanced_stiffness(params)  # (6.48)
        if self.kind == "translational":
            _require_isotropic(params, "slip_function='translational'")
            self.C = C3[:2, :2].copy()  # (6.53)
            self.equations = self.equations + ("6.51", "6.52", "6.53", "6.54", "6.55")
            self._steady: _Steady = _TranslationalSteady(params)
        else:
            self.C = C3.copy()
            if self.kind == "linear":
                self._steady = _LinearSteady(params)
            else:
                if isinstance(steady, str) and steady == "auto":  # the inverse needs ϕ: no closed form
                    steady = "linear" if math.isinf(params.mu) else "numerical"
                self._steady = _make_steady(params, steady, n_xi, n_eta)
            if self.kind == "linear":
                self.equations = self.equations + ("6.56", "6.57", "6.58")
        if slips == "practical":
            self.equations = self.equations + (
                "6.33a",
                "6.36a",
                "6.42",
                "6.43",
                "6.59",
                "6.60",
                "6.61",
                "6.62",
            )
        elif slips == "geometrical":
            self.equations = self.equations + (
                "6.34a",
                "6.37a",
                "6.44a",
                "6.45",
                "6.46",
                "6.63",
                "6.64",
                "6.65",
            )
        self._last_inverse: np.ndarray | None = None

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("Fx", "Fy") if self.kind == "translational" else ("Fx", "Fy", "Mz")

    def length_scale(self) -> float:
        """The shortest enhanced relaxation length (6.50), (6.55), m."""
        lam = np.diag(enhanced_relaxation_lengths(self.params))
        return float(np.min(lam[: self.n_state]))

    def state_scale(self) -> np.ndarray:
        F = self.params.mu * self.params.Fz if math.isfinite(self.params.mu) else self.params.Fz
        return np.array([F, F]) if self.kind == "translational" else np.array([F, F, F * self.params.a])

    def check_program(self, program: SlipProgram, s: np.ndarray) -> None:
        super().check_program(program, s)
        if self.kind == "translational":
            ph = program.at(s)[2]
            if np.any(ph != 0.0):
                raise ValueError(
                    f"phi = {float(ph[ph != 0.0][0])!r} 1/m: slip_function='translational' (Example 6.2.1, "
                    "(6.52)) has no spin; valid: phi = 0, or slip_function='linear' / 'inverse'"
                )

    # ------------------------------------------------------------------ slip functions
    def _slip(self, F: np.ndarray) -> np.ndarray:
        """x̂(F) in theoretical slips, shape (3, ...) (ϕ̂ = 0 for the translational kind)."""
        F = np.asarray(F, dtype=float)
        if self.kind == "translational":
            a, b = translational_slip_function(self.params, F[0], F[1], clip=True)  # (6.52)
            return np.stack([a, b, np.zeros_like(a)])
        if self.kind == "linear":
            return np.stack(linear_slip_function(self.params, F[0], F[1], F[2]))  # (6.58)
        if F.ndim == 1:
            return self._invert(F)
        cols = [self._invert(F[:, i]) for i in range(F.shape[1])]
        return np.stack(cols, axis=1)

    def _invert(self, F: np.ndarray) -> np.ndarray:
        """Newton's method for steady(x) = F (the slip functions (6.32), local inverse (1.48))."""
        p = self.params
        x = (
            self._last_inverse.copy()
            if self._last_inverse is not None
            else np.stack(linear_slip_function(p, F[0], F[1], F[2]))
        )
        scale = self.state_scale()
        steps = np.array([1e-7, 1e-7, 1e-7 / p.a])
        for _ in range(60):
            pts = np.tile(x[:, None], (1, 7))
            for j in range(3):
                pts[j, 1 + 2 * j] += steps[j]
                pts[j, 2 + 2 * j] -= steps[j]
            out = np.stack(self._steady.forces(pts[0], pts[1], pts[2]))
            r = out[:, 0] - F
            if np.all(np.abs(r) <= 1e-9 * scale):
                self._last_inverse = x.copy()
                return x
            J = np.stack(
                [(out[:, 1 + 2 * j] - out[:, 2 + 2 * j]) / (2.0 * steps[j]) for j in range(3)], axis=1
            )
            try:
                dx = np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                break
            x = x - dx
        raise ValueError(
            f"F = {F.tolist()!r}: the slip functions (6.32) could not invert the steady model here "
            "(outside its invertibility domain (1.48), e.g. at the friction limit)"
        )

    def _drive(
        self, s: float, F: np.ndarray, program: SlipProgram, xh: np.ndarray | None = None
    ) -> np.ndarray:
        """Slip differences of (6.47), (6.59) or (6.63) in s (x̂ = ``xh`` if given)."""
        sx, sy, ph = (float(v) for v in program.at(s))
        xh = self._slip(F) if xh is None else xh
        n = self.n_state
        if self.slips == "theoretical":
            return np.array([sx - xh[0], sy - xh[1], ph - xh[2]])[:n]  # (6.47)
        kx, ky = (float(v) for v in sl.theoretical_to_practical(sx, sy))  # (1.9)
        khx, khy = (float(v) for v in sl.theoretical_to_practical(xh[0], xh[1]))  # (6.33a)
        ratio = 1.0 / (1.0 + kx)  # VCx/Vr
        if self.slips == "practical":
            return np.array([ratio * (kx - khx), ratio * (ky - khy), ph - xh[2]])[:n]  # (6.59)
        alpha, alpha_h = math.atan(ky), math.atan(khy)  # (1.12a), (6.34b)
        c = self.params.Rr / (1.0 - self.params.eps_gamma)
        d = [ratio * (kx - khx), ratio * (math.tan(alpha) - math.tan(alpha_h))]  # (6.63)
        if n == 3:
            d.append(c * ph - c * xh[2])  # sin γ − sin γ̂ (1.12b), (6.45)
        return np.array(d)

    def _matrix(self) -> np.ndarray:
        if self.slips == "geometrical" and self.n_state == 3:
            c = (1.0 - self.params.eps_gamma) / self.params.Rr
            return self.C @ np.diag([1.0, 1.0, c])  # (6.64), (6.65)
        return self.C  # (6.48), (6.60)

    def rhs(self, s: float, state: np.ndarray, program: SlipProgram) -> np.ndarray:
        """dF/ds = C′(x − x̂(F)) (6.47), (6.51), (6.56), (6.59), (6.63); in full sliding (translational
        kind, mode "full_sliding" while the flow at the release point is outward, or on/beyond the
        circle with an outward flow otherwise) with σ̂ = ρ F/|F|, ρ >= σcr the multiplier of
        |F| = μFz (see the module notes)."""
        F = np.asarray(state, dtype=float)
        M = self._matrix()
        v = M @ self._drive(s, F, program)
        if self.kind == "translational" and math.isfinite(self.params.mu):
            Ft = math.hypot(F[0], F[1])
            if self.mode == "full_sliding":  # until the flow at the release point turns inwards
                sliding = Ft > 0.0 and self._outward_rate(s, F, program) > 0.0
            else:  # on or beyond the circle (a missed event) with an outward flow
                sliding = Ft >= self.params.mu * self.params.Fz and float(F[:2] @ v) > 0.0
            if sliding:
                n = F[:2] / Ft
                rho = self._multiplier(s, F, program, n, M)
                v = M @ self._drive(s, F, program, np.array([rho * n[0], rho * n[1], 0.0]))
        return v

    #: Relative gap 1 − |F|/μFz at which full sliding is released (the flow there turns inwards);
    #: the slip function (6.52) has an infinite slope on the circle, so that the exact release is a
    #: grazing, infinitely stiff boundary layer. Releasing 1e-6 inside moves F by 1e-6 μFz.
    RELEASE_GAP = 1e-6

    def _release_point(self, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Direction n = F/|F| and the state (1 − gap) μFz n where full sliding is released."""
        Ft = math.hypot(F[0], F[1])
        n = F[:2] / Ft if Ft > 0.0 else np.array([1.0, 0.0])
        inner = np.asarray(F, dtype=float).copy()
        inner[:2] = (1.0 - self.RELEASE_GAP) * self.params.mu * self.params.Fz * n
        return n, inner

    def _outward_rate(self, s: float, F: np.ndarray, program: SlipProgram) -> float:
        """n·dF/ds (N/m) of the partial-sliding flow at the release point of the direction of F:
        > 0 keeps full sliding."""
        n, inner = self._release_point(F)
        return float(n @ self._matrix() @ self._drive(s, inner, program))

    @property
    def event_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return ("friction_limit", "release") if self._limited else ()

    @property
    def _limited(self) -> bool:
        return self.kind == "translational" and math.isfinite(self.params.mu)

    def start(self, s: float, state: np.ndarray, program: SlipProgram) -> None:
        """Mode "full_sliding" if the state is on the friction circle with an outward flow, else
        "partial_sliding" (translational kind; None otherwise)."""
        if not self._limited:
            self.mode = None
            return
        F = np.asarray(state, dtype=float)
        on = math.hypot(F[0], F[1]) >= (1.0 - 1e-9) * self.params.mu * self.params.Fz
        self.mode = "full_sliding" if on and self._outward_rate(s, F, program) > 0.0 else "partial_sliding"

    def events(
        self, program: SlipProgram
    ) -> list[tuple[str, Callable[[float, np.ndarray], float], float, bool]]:
        """ "friction_limit": |Ft| reaches μFz, where (6.52) ends (partial -> full sliding);
        "release": the flow at the circle turns inwards (full -> partial sliding)."""
        if not self._limited:
            return []
        muFz = self.params.mu * self.params.Fz
        if self.mode == "full_sliding":
            scale = float(np.max(np.diag(self._matrix()))) * self.params.sigma_cr

            def release(s: float, y: np.ndarray) -> float:
                return -self._outward_rate(s, y, program) / scale

            return [("release", release, 1.0, True)]

        def friction_limit(s: float, y: np.ndarray) -> float:
            return float(math.hypot(y[0], y[1])) / muFz - 1.0

        return [("friction_limit", friction_limit, 1.0, True)]

    def _multiplier(
        self, s: float, F: np.ndarray, program: SlipProgram, n: np.ndarray, M: np.ndarray
    ) -> float:
        """ρ with n·dF/ds = −(|F| − μFz) Cmax/Cσ for σ̂ = ρ n (the full-sliding branch of the slip
        function, ρ >= σcr): zero radial rate on the circle, plus a gentle pull over the shortest
        enhanced relaxation length against the integrator's drift off it. ρ is kept >= the slip of
        the release point (slightly below σcr) until the release event."""
        scr = self.params.sigma_cr
        muFz = self.params.mu * self.params.Fz
        pull = (math.hypot(F[0], F[1]) - muFz) * float(np.max(np.diag(M))) / self.params.C_sigma
        lo = float(np.hypot(*self._slip(self._release_point(F)[1])[:2]))  # |σ̂| at the release point
        if self.slips == "theoretical":
            sx, sy, _ = (float(v) for v in program.at(s))
            return max((float(n @ M @ np.array([sx, sy])) + pull) / float(n @ M @ n), lo)  # n·C′(σ − ρn)

        def f(rho: float) -> float:
            return float(n @ M @ self._drive(s, F, program, np.array([rho * n[0], rho * n[1], 0.0]))) + pull

        if f(lo) <= 0.0:
            return lo
        hi_cap = (1.0 - 1e-12) / n[0] if n[0] > 0.0 else math.inf  # σ̂x < 1 for κ̂ (1.9)
        hi = min(2.0 * scr, 0.5 * (scr + hi_cap))
        while f(hi) > 0.0:  # f decreases with ρ (κ̂ grows along n)
            lo, hi = hi, min(2.0 * hi, 0.5 * (hi + hi_cap))
        return float(brentq(f, lo, hi, xtol=1e-15, rtol=1e-13))

    def on_switch(self, name: str, s: float, state: np.ndarray, program: SlipProgram) -> np.ndarray:
        """Arrival on the friction circle: mode "full_sliding", the state put exactly on the circle;
        release: mode "partial_sliding" from the release point (``RELEASE_GAP`` inside)."""
        F = np.asarray(state, dtype=float).copy()
        if name == "friction_limit":
            F[:2] *= self.params.mu * self.params.Fz / math.hypot(F[0], F[1])
            self.mode = "full_sliding"
        elif name == "release":
            F = self._release_point(F)[1]
            self.mode = "partial_sliding"
        return F

    def outputs(self, s: Any, state: np.ndarray, program: SlipProgram) -> tuple[np.ndarray, ...]:
        sx, sy, ph = program.at(s)
        return self._outputs_from(np.asarray(state, dtype=float), sx, sy, ph, program)

    def _outputs_from(
        self, state: np.ndarray, sx: np.ndarray, sy: np.ndarray, ph: np.ndarray, program: SlipProgram
    ) -> tuple[np.ndarray, ...]:
        F = np.asarray(state, dtype=float)
        if self.kind != "translational":
            return F[0], F[1], F[2]
        a, b = translational_slip_function(self.params, F[0], F[1], clip=True)
        Mz = np.asarray(closed.translational(self.params, a, b).Mz)
        return F[0], F[1], Mz  # Mz quasi-static, (3.31b) at σ̂(Ft)

    def equilibrium(self, sigma_x: Any, sigma_y: Any, phi: Any = 0.0) -> np.ndarray:
        """F at x̂(F) = x: the steady model at the inputs (slip functions invert it exactly)."""
        sx, sy, ph = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (sigma_x, sigma_y, phi)))
        Fx, Fy, Mz = self._steady.forces(sx, sy, ph)
        return np.stack([Fx, Fy] if self.kind == "translational" else [Fx, Fy, Mz])

    def initial_state(
        self, program: SlipProgram | None = None, forces: Sequence[float] | None = None
    ) -> np.ndarray:
        """Zero forces, or the given (Fx, Fy[, Mz]) in N, N·m (the state is the force itself)."""
        if forces is None:
            return np.zeros(self.n_state)
        f = np.asarray([float(v) for v in forces])
        if f.size < self.n_state:
            raise ValueError(f"forces = {forces!r} is not valid; valid: {self.state_names} in N, N·m")
        return f[: self.n_state]


_MODEL_CLASSES: dict[str, type[TransientModel]] = {
    "scp_full": SingleContactPointFull,
    "scp_semi": SingleContactPointSemi,
    "scp_linear": SingleContactPointLinear,
    "two_regime": TwoRegime,
}


def make_model(model_name: str, params: TyreParams, **options: Any) -> TransientModel:
    """The model ``model_name`` (one of MODEL_NAMES) with its options (see the classes)."""
    _check_choice("model_name", model_name, MODEL_NAMES)
    _check_params(params)
    cls = _MODEL_CLASSES[model_name]
    try:
        return cls(params, **options)  # type: ignore[call-arg]
    except TypeError as exc:
        raise ValueError(
            f"options {sorted(options)!r} are not valid for model_name = {model_name!r}: {exc}"
        ) from None


def steady_state(
    model_name: str, params: TyreParams, sigma_x: Any, sigma_y: Any, phi: Any = 0.0, **options: Any
) -> tuple[np.ndarray, ...]:
    """Steady (Fx, Fy, Mz) of a model for constant inputs (N, N, N·m), vectorised."""
    return make_model(model_name, params, **options).steady_state(sigma_x, sigma_y, phi)


# =============================================================================================
# simulation
# =============================================================================================
@dataclass(frozen=True)
class ModelResult:
    """Output of :func:`simulate` on the grid s = linspace(0, distance, n_out).

    s : m. Fx, Fy : N. Mz : N·m. state : (n_out, n_state) state vectors (see ``state_names``).
    model : the model name. sigma_x, sigma_y, phi : the inputs on the grid. events : distances (m)
    of the non-smooth switches met (e.g. "friction_limit", "full_sliding"). options : the options.
    """

    s: np.ndarray
    Fx: np.ndarray
    Fy: np.ndarray
    Mz: np.ndarray
    state: np.ndarray
    model: str
    state_names: tuple[str, ...] = ()
    sigma_x: np.ndarray | None = None
    sigma_y: np.ndarray | None = None
    phi: np.ndarray | None = None
    events: dict[str, np.ndarray] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def Ft(self) -> np.ndarray:
        """|Ft|, N."""
        return np.hypot(self.Fx, self.Fy)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python (JSON-serialisable) dict, SI units."""

        def lst(v: Any) -> Any:
            return None if v is None else np.asarray(v, dtype=float).tolist()

        return {
            "model": self.model,
            "s": lst(self.s),
            "Fx": lst(self.Fx),
            "Fy": lst(self.Fy),
            "Mz": lst(self.Mz),
            "state": lst(self.state),
            "state_names": list(self.state_names),
            "sigma_x": lst(self.sigma_x),
            "sigma_y": lst(self.sigma_y),
            "phi": lst(self.phi),
            "events": {k: lst(v) for k, v in self.events.items()},
            "options": {
                k: (v if isinstance(v, (str, int, float, bool, type(None))) else repr(v))
                for k, v in self.options.items()
            },
        }


def _initial_vector(model: TransientModel, program: SlipProgram, initial: Any) -> np.ndarray:
    if initial is None:
        return model.initial_state(program)
    if isinstance(initial, str):
        if initial != "steady":
            raise ValueError(
                f"initial = {initial!r} is not valid; valid values: None, 'steady', a state vector, a dict"
            )
        sx, sy, ph = program.at(0.0)
        return np.asarray(model.equilibrium(sx, sy, ph), dtype=float).reshape(model.n_state)
    if isinstance(initial, dict):
        keys = set(initial)
        if not keys <= {"Fx", "Fy", "Mz"} or not {"Fx", "Fy"} <= keys:
            raise ValueError(
                f"initial = {initial!r} is not valid; valid dict keys: 'Fx', 'Fy' (N), optional 'Mz' (N·m)"
            )
        return model.initial_state(program, (initial["Fx"], initial["Fy"], initial.get("Mz", 0.0)))
    y = np.asarray(initial, dtype=float)
    if y.shape != (model.n_state,) or not np.all(np.isfinite(y)):
        raise ValueError(
            f"initial = {initial!r} is not valid; valid: a finite state vector of shape ({model.n_state},) "
            f"{model.state_names}, 'steady', a dict of forces or None"
        )
    return y


def simulate(
    model_name: str,
    params: TyreParams,
    program: SlipProgram,
    distance: float,
    n_out: int = 501,
    initial: Any = None,
    method: str = "LSODA",
    rtol: float = 1e-8,
    atol: float | Sequence[float] | None = None,
    max_step: float | None = None,
    **options: Any,
) -> ModelResult:
    """Integrate a Chapter 6 model over 0 <= s <= distance with :func:`scipy.integrate.solve_ivp`.

    Parameters
    ----------
    model_name : "scp_full", "scp_semi", "scp_linear" or "two_regime".
    params : TyreParams (a compliant carcass for the single contact point models).
    program : the :class:`SlipProgram` input.
    distance : travelled distance (2.1), m (> 0).  n_out : output points (>= 2) on
        np.linspace(0, distance, n_out).
    initial : None (undeformed), "steady" (equilibrium for the inputs at s = 0), a state vector,
        or a dict {"Fx", "Fy"[, "Mz"]} of initial forces (N, N·m).
    method : "LSODA" (default), "RK45", "BDF" or "Radau".  rtol : relative tolerance (> 0).
    atol : absolute tolerance (scalar or per state); default 1e-3·rtol times the state scale
        (σcr for slips, μFz for forces, μFz·a for the moment).  max_step : m (> 0); default half
        the model's shortest relaxation length, so that no step spans two switch events.
    options : model options (``slips``, ``steady``, ``slip_function``, ``stiffness_floor``,
        ``n_xi``, ``n_eta``); ``steady="auto"`` picks the translational closed
        form only if the program has ϕ = 0 on the output grid and its breakpoints.

    The integration is split at the program's breakpoints and restarted at the model's switch
    events (terminal events of solve_ivp), each piece with dense output.
    """
    _check_choice("model_name", model_name, MODEL_NAMES)
    params = _check_params(params)
    if not params.book_laws:
        raise ValueError(
            f"transient.models = {model_name!r}: the Ch. 6 models are built on the book's parabolic pressure "
            "(3.9) with Coulomb friction (their steady characteristics and relaxation lengths come from "
            f"(3.31)-(3.43)); the tyre has pressure law {params.pressure.name!r} and friction law "
            f"{params.friction.name!r}; valid: tyre.pressure.law = 'parabolic' with tyre.mu, or the model "
            "'full_contact_patch'"
        )
    program = _check_program(program)
    dist = _check_positive("distance", distance, "m")
    if isinstance(n_out, bool) or not isinstance(n_out, (int, np.integer)) or n_out < 2:
        raise ValueError(f"n_out = {n_out!r} is not valid; valid range: an integer >= 2")
    _check_choice("method", method, METHODS)
    rt = _check_positive("rtol", rtol)
    s_out = np.linspace(0.0, dist, int(n_out))
    bps = np.array([b for b in program.breakpoints if 0.0 < b < dist])
    s_check = np.unique(np.concatenate([s_out, bps, np.nextafter(bps, np.inf)]))
    opts = dict(options)
    if model_name in ("scp_full", "scp_semi") and isinstance(opts.get("steady", "auto"), str):
        if opts.get("steady", "auto") == "auto" and params.isotropic and math.isfinite(params.mu):
            if np.any(program.at(s_check)[2] != 0.0):
                opts["steady"] = "numerical"  # spin: the translational closed form does not apply
    model = make_model(model_name, params, **opts)
    ms = 0.5 * model.length_scale() if max_step is None else _check_positive("max_step", max_step, "m", True)
    model.check_program(program, s_check)
    y0 = _initial_vector(model, program, initial)
    scale = model.state_scale()
    if atol is None:
        at = 1e-3 * rt * scale
    else:
        at = np.broadcast_to(np.asarray(atol, dtype=float), scale.shape).copy()
        if np.any(~np.isfinite(at)) or np.any(at <= 0.0):
            raise ValueError(f"atol = {atol!r} is out of range; valid range: > 0 (scalar or one per state)")

    def fun(s: float, y: np.ndarray) -> np.ndarray:
        return model.rhs(s, y, program)

    hits: dict[str, list[float]] = {n: [] for n in model.event_names}
    pieces: list[tuple[float, float, Any]] = []
    nodes = np.concatenate([[0.0], bps, [dist]])
    y = np.asarray(y0, dtype=float)
    tiny = 1e-12 * dist
    model.start(0.0, y, program)
    for a, b in zip(nodes[:-1], nodes[1:]):
        s0 = float(a)
        stalls = 0
        for _ in range(100_000):
            if s0 >= b - tiny:
                break
            evlist = model.events(program) if stalls < 5 else []
            evs = []
            for _, g, direction, terminal in evlist:

                def ev(s: float, yy: np.ndarray, g: Callable[[float, np.ndarray], float] = g) -> float:
                    return g(s, yy)

                ev.direction = direction  # type: ignore[attr-defined]
                ev.terminal = terminal  # type: ignore[attr-defined]
                evs.append(ev)
            sol = solve_ivp(
                fun, (s0, float(b)), y, method=method, dense_output=True, events=evs or None,
                rtol=rt, atol=at, max_step=ms,
            )  # fmt: skip
            if not sol.success:
                raise RuntimeError(f"{model_name}: solve_ivp failed at s = {sol.t[-1]:.6g} m: {sol.message}")
            pieces.append((s0, float(sol.t[-1]), sol.sol))
            for k, (name, _, _, terminal) in enumerate(evlist):
                if not terminal:
                    hits.setdefault(name, []).extend(float(v) for v in sol.t_events[k])
            if sol.status == 1:
                s_e, k = min(
                    (float(sol.t_events[k][0]), k)
                    for k, e in enumerate(evlist)
                    if e[3] and sol.t_events[k].size
                )
                name = evlist[k][0]
                hits.setdefault(name, []).append(s_e)
                y = np.asarray(
                    model.on_switch(name, s_e, np.asarray(sol.y_events[k][0], dtype=float), program)
                )
                stalls = stalls + 1 if s_e - s0 <= 1e-9 * dist else 0
                if stalls >= 5:  # a switch chattering in place: continue with the state-based rhs
                    model.mode = None
                s0 = s_e
            else:
                y = np.asarray(sol.y[:, -1], dtype=float)
                s0 = float(b)
        else:  # pragma: no cover - guard against an endless sequence of events
            raise RuntimeError(f"{model_name}: too many switch events before s = {b:g} m")
    Y = np.empty((model.n_state, s_out.size))
    filled = np.zeros(s_out.size, dtype=bool)
    for t0, t1, dense in pieces:
        if t1 <= t0:
            continue
        m = (~filled) & (s_out >= t0 - tiny) & (s_out <= t1 + tiny)
        if np.any(m):
            Y[:, m] = dense(np.clip(s_out[m], t0, t1))
            filled |= m
    Y[:, ~filled] = y0[:, None] if not pieces else y[:, None]
    Fx, Fy, Mz = model.outputs(s_out, Y, program)
    sx, sy, ph = program.at(s_out)
    init = initial if isinstance(initial, (str, type(None))) else "given"
    return ModelResult(
        s=s_out,
        Fx=np.asarray(Fx, dtype=float),
        Fy=np.asarray(Fy, dtype=float),
        Mz=np.asarray(Mz, dtype=float),
        state=Y.T.copy(),
        model=model_name,
        state_names=model.state_names,
        sigma_x=sx,
        sigma_y=sy,
        phi=ph,
        events={k: np.asarray(v) for k, v in hits.items()},
        options={"method": method, "rtol": rt, "initial": init, **opts},
    )
