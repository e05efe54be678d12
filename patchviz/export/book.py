"""The numbers the book prints for its figures, and how patchviz computes each from the figure's
preset (:mod:`patchviz.export.figures` sets them side by side in the index).

``BOOK["3.1"]`` is a tuple of :class:`BookValue`. ``printed`` is the text as the book gives it
(with PHYSICS.md's correction where the printed number is off); ``expected``/``tol`` the number
the computed value is checked against (None: the book prints no number there, the value is
shown for reference only); ``compute(scenario)`` evaluates it on the preset (its grid already
set by the caller). Figures without an entry print no numbers of their own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import api
from ..core import models
from ..scenario import Scenario


@dataclass(frozen=True)
class BookValue:
    label: str
    printed: str
    unit: str
    compute: Callable[[Scenario], float]
    expected: float | None = None
    tol: float = 0.0
    bound: str = "approx"  # "approx": |computed − expected| <= tol; "max": computed <= expected + tol

    def check(self, value: float) -> bool | None:
        """True/False when the value agrees with the book, None when the book prints no number."""
        if self.expected is None:
            return None
        if self.bound == "max":
            return bool(value <= self.expected + self.tol)
        return bool(abs(value - self.expected) <= self.tol)


# ------------------------------------------------------------------------------ helpers
def _unit_slip(scn: Scenario) -> tuple[float, float]:
    s = scn.slip
    m = math.hypot(s.sigma_x, s.sigma_y)
    return (s.sigma_x / m, s.sigma_y / m) if m > 0 else (0.0, 1.0)


def ft_percent_along(sigma: float) -> Callable[[Scenario], float]:
    """Ft/μFz in % at total slip ``sigma`` along the preset's slip direction."""

    def f(scn: Scenario) -> float:
        ex, ey = _unit_slip(scn)
        r = api.solve(scn.replace_slip(sigma_x=sigma * ex, sigma_y=sigma * ey), fields=False)
        return 100.0 * float(r.Ft_over_muFz)

    return f


def fy_percent_at_spin(phi: float) -> Callable[[Scenario], float]:
    def f(scn: Scenario) -> float:
        r = api.solve(scn.replace_slip(sigma_x=0.0, sigma_y=0.0, phi=phi), fields=False)
        return 100.0 * float(r.Fy) / (scn.tyre.mu * scn.tyre.Fz)

    return f


def _ft_full_sliding(scn: Scenario) -> float:
    r = api.sweep(scn, sigma_x=np.linspace(-0.6, 0.6, 25), sigma_y=np.linspace(-0.6, 0.6, 25))
    sx, sy = np.meshgrid(np.linspace(-0.6, 0.6, 25), np.linspace(-0.6, 0.6, 25), indexing="ij")
    outside = np.hypot(sx, sy) >= scn.tyre.sigma_cr
    return float(np.min(np.asarray(r.Ft)[outside]))


def _mz_peak(scn: Scenario) -> tuple[float, float]:
    sy = np.linspace(-0.6, 0.6, 4801)
    r = api.sweep(scn.replace_slip(sigma_x=0.0), sigma_y=sy)
    i = int(np.argmax(np.abs(r.Mz)))
    return float(abs(r.Mz[i])), float(abs(sy[i]))


def _circle_line(scn: Scenario) -> float:
    sx = np.linspace(-0.9, 0.9, 121)
    r = api.sweep(scn, sigma_x=sx, sigma_y=np.array([scn.tyre.sigma_cr]))
    return float(np.min(np.asarray(r.Ft)))


def _spin_peak(scn: Scenario) -> tuple[float, float]:
    ph = np.linspace(0.0, 40.0, 4001)
    r = api.sweep(scn.replace_slip(sigma_x=0.0, sigma_y=0.0), phi=ph)
    i = int(np.argmax(r.Fy))
    return float(r.Fy[i]), float(ph[i])


def _spin_asymptote(scn: Scenario) -> float:
    r = api.sweep(scn.replace_slip(sigma_x=0.0, sigma_y=0.0), phi=np.array([4.0e5]))
    return float(r.Mz[0])


def _tilde_sigma_cr(scn: Scenario) -> float:
    sy = np.linspace(0.0, 0.6, 6001)
    r = api.sweep(scn, sigma_y=sy)
    sat = np.asarray(r.Fy) >= scn.tyre.mu * scn.tyre.Fz * (1.0 - 1e-12)
    return float(sy[np.argmax(sat)]) if sat.any() else math.nan


def _fy_at_zero_lateral(scn: Scenario) -> float:
    return float(api.solve(scn.replace_slip(sigma_x=0.0, sigma_y=0.0), fields=False).Fy)


def settled_s_bar(key: str, model: str = "full_contact_patch", tol_share: float = 2e-3) -> Callable:
    """s̄ = s/2a from which the ``key`` force of ``model`` stays within tol_share·μFz of its final value."""

    def f(scn: Scenario) -> float:
        run = api.solve_transient(scn)
        y = np.asarray(run.models[model][key], dtype=float)
        ref = scn.tyre.mu * scn.tyre.Fz if math.isfinite(scn.tyre.mu) else scn.tyre.Fz
        off = np.abs(y - y[-1]) > tol_share * ref
        last = int(np.nonzero(off)[0].max()) + 1 if off.any() else 0
        return float(run.s[min(last, len(run.s) - 1)] / (2.0 * scn.tyre.a))

    return f


def final_force(key: str, model: str) -> Callable[[Scenario], float]:
    def f(scn: Scenario) -> float:
        run = api.solve_transient(scn)
        return float(np.asarray(run.models[model][key])[-1])

    return f


def steady_force(key: str, **slip: float) -> Callable[[Scenario], float]:
    def f(scn: Scenario) -> float:
        s = scn.replace_slip(**slip) if slip else scn
        return float(getattr(api.solve(s, fields=False), key))

    return f


def chi_force_percent(chi: float) -> Callable[[Scenario], float]:
    """Ft/μFz in % of the steady state at |σ| = χλσcr (Fig. 6.2, Example 6.2.1)."""

    def f(scn: Scenario) -> float:
        sig = chi * scn.tyre.sigma_cr
        r = api.solve(
            scn.replace_slip(sigma_x=sig / math.sqrt(2.0), sigma_y=sig / math.sqrt(2.0)), fields=False
        )
        return 100.0 * float(r.Ft_over_muFz)

    return f


def _slip_function_at_circle(scn: Scenario) -> float:
    F = scn.tyre.mu * scn.tyre.Fz * (1.0 - 1e-12)
    sx, sy = models.translational_slip_function(scn.tyre, F, 0.0)
    return float(np.hypot(sx, sy))


def _chi_lambda(scn: Scenario) -> float:
    return models.chi_lambda(scn.tyre)


# ------------------------------------------------------------------------------ the table
_PCT = "%"


# ------------------------------------------------------------------------------ Ch. 5
def _phi_cr(scn: Scenario) -> float:
    return float(scn.tyre.phi_cr)


def _k(scn: Scenario) -> float:
    return float(scn.tyre.kx)


def _phi(scn: Scenario) -> float:
    return float(scn.slip.phi)


def _chi_gamma(scn: Scenario) -> float:
    return float(scn.slip.phi_gamma / scn.slip.phi)


def _domain_share(d: int) -> Callable[[Scenario], float]:
    """Share (%) of the patch area in domain Pd (5.31) of the exact steady solution."""

    def f(scn: Scenario) -> float:
        r = api.solve(scn)
        w = r.grid.trapezoid_weights()
        return 100.0 * float((w * (r.domains == d)).sum() / w.sum())

    return f


def _exact_gap(key: str, sigma_y: float) -> Callable[[Scenario], float]:
    """max |F_exact − F_classic| / μFz in % along σx in [−0.5, 0.5] at constant σy (Figs. 5.3, 5.4)."""

    def f(scn: Scenario) -> float:
        sl = scn.slip
        s = scn.replace_slip(sigma_x=0.0, sigma_y=sigma_y, phi_gamma=sl.phi_gamma, phi_psi=sl.phi_psi)
        sx = np.linspace(-0.5, 0.5, 41)
        e = api.sweep(s, sigma_x=sx)
        c = api.sweep(s.with_solve(theory="classic"), sigma_x=sx)
        return 100.0 * float(np.abs(getattr(e, key) - getattr(c, key)).max()) / (scn.tyre.mu * scn.tyre.Fz)

    return f


BOOK: dict[str, tuple[BookValue, ...]] = {
    "3.1": (
        BookValue("Ft/μFz at σ = 0.07", "≈ 55 %", _PCT, ft_percent_along(0.07), 55.0, 0.5),
        BookValue("Ft/μFz at σ = 0.14", "≈ 85 %", _PCT, ft_percent_along(0.14), 85.0, 0.5),
        BookValue("Ft/μFz at σ = 0.21", "≈ 97 %", _PCT, ft_percent_along(0.21), 97.0, 0.5),
    ),
    "3.2": (
        BookValue(
            "Ft in full sliding, |σ| ≥ σcr (3.32a)", "μFz = 3000 N", "N", _ft_full_sliding, 3000.0, 1e-6
        ),
    ),
    "3.3": (
        BookValue(
            "peak |Mz| in pure lateral slip",
            "(27/256) μFz a = 23.73 N m",
            "N m",
            lambda s: _mz_peak(s)[0],
            27.0 / 256.0 * 3000.0 * 0.075,
            0.01,
        ),
        BookValue("|σy| at the peak", "σcr/4 = 0.075", "-", lambda s: _mz_peak(s)[1], 0.075, 1.5e-4),
    ),  # fmt: skip
    "3.4": (
        BookValue("Ft on the line σy = σcr", "μFz = 3000 N (the circle)", "N", _circle_line, 3000.0, 1e-6),
    ),
    "3.5": (
        BookValue("Fy/μFz at ϕ = 3 1/m", "≈ 75 %", _PCT, fy_percent_at_spin(3.0), 75.0, 0.05),
        BookValue(
            "Fy/μFz at ϕ = 15 1/m", "≈ 66 % (64.9 % by (3.43a))", _PCT, fy_percent_at_spin(15.0), 64.9, 0.05
        ),
        BookValue(
            "Fy/μFz at ϕ = 30 1/m", "≈ 49 % (48.5 % by (3.43a))", _PCT, fy_percent_at_spin(30.0), 48.5, 0.05
        ),
    ),  # fmt: skip
    "3.6": (
        BookValue("peak Fy", "μFz = 3000 N", "N", lambda s: _spin_peak(s)[0], 3000.0, 1e-6),
        BookValue("ϕ at the peak", "ϕcr = 4 1/m", "1/m", lambda s: _spin_peak(s)[1], 4.0, 0.01),
        BookValue("Mz for ϕ → ∞", "(3/8) μFz a = 84.38 N m", "N m", _spin_asymptote, 84.375, 0.01),
    ),
    "3.7": (
        BookValue("σ̃cr = σcr − a|ϕ| for ϕ = 2 1/m (3.45)", "0.15", "-", _tilde_sigma_cr, 0.15, 2e-4),
        BookValue("Fy at σy = 0: Cϕϕ", "1500 N", "N", _fy_at_zero_lateral, 1500.0, 1e-6),
    ),
    "4.1": (
        BookValue("transient over by s̄ (4.11)", "≤ 1", "-", settled_s_bar("Fy"), 1.0, 0.05, "max"),
        BookValue("final Fy (steady, (3.31))", "not printed", "N", final_force("Fy", "full_contact_patch")),
    ),
    "4.2": (
        BookValue("transient over by s̄ (4.11)", "≤ 1", "-", settled_s_bar("Fy"), 1.0, 0.05, "max"),
        BookValue("final Fy (steady, (3.31))", "not printed", "N", final_force("Fy", "full_contact_patch")),
    ),
    "4.3": (
        BookValue("transient over by s̄ (4.11)", "≤ 1", "-", settled_s_bar("Fy"), 1.0, 0.05, "max"),
        BookValue("final Fy = Cϕϕ", "not printed", "N", final_force("Fy", "full_contact_patch")),
    ),
    "4.4": (
        BookValue(
            "final Fy (rigid steady state)", "not printed", "N", final_force("Fy", "full_contact_patch")
        ),
    ),
    "4.5": (
        BookValue(
            "final Fy (rigid steady state)", "not printed", "N", final_force("Fy", "full_contact_patch")
        ),
    ),
    "5.2": (
        BookValue("area of P1 (entered at x = a)", "not printed", _PCT, _domain_share(1)),
        BookValue("area of P2 (entered at y = b sgn ϕγ)", "not printed", _PCT, _domain_share(2)),
        BookValue("area of P3 (entered at y = −b sgn ϕγ)", "not printed", _PCT, _domain_share(3)),
    ),
    "5.3": (
        BookValue("total spin ϕ", "ϕ = 3.33 1/m", "1/m", _phi, 3.33, 0.005),
        BookValue("camber ratio χγ", "χγ = 0.9", "-", _chi_gamma, 0.9, 0.001),
        BookValue("critical spin ϕcr", "ϕcr = 4.00 1/m", "1/m", _phi_cr, 4.0, 0.005),
        BookValue("bristle stiffness k", "2.67·10⁷ N/m³", "N/m³", _k, 2.67e7, 0.005e7),
        BookValue(
            "max |ΔFy|/μFz exact − classic, σy = 0.02", "light discrepancy", _PCT, _exact_gap("Fy", 0.02)
        ),
        BookValue(
            "max |ΔFy|/μFz exact − classic, σy = 0.3", "smaller at larger slip", _PCT, _exact_gap("Fy", 0.3)
        ),
    ),
    "5.4": (
        BookValue("bristle stiffness k", "4.52·10⁷ N/m³", "N/m³", _k, 4.52e7, 0.01e7),
        BookValue(
            "max |ΔFy|/μFz exact − classic, σy = 0.02",
            "better agreement than Fig. 5.3",
            _PCT,
            _exact_gap("Fy", 0.02),
        ),
    ),
    "6.1": (BookValue("σ̂ at Ft = μFz (6.52)", "σcr = 0.3", "-", _slip_function_at_circle, 0.3, 1e-3),),
    "6.2": (
        BookValue("χλ of the Table 6.1 carcass (6.55)", "not printed", "-", _chi_lambda),
        BookValue("Ft/μFz at σ = χλσcr, χλ = 1/3", "70.4 %", _PCT, chi_force_percent(1.0 / 3.0), 70.4, 0.05),
        BookValue("Ft/μFz at σ = χλσcr, χλ = 0.57", "92.1 %", _PCT, chi_force_percent(0.57), 92.1, 0.06),
        BookValue("Ft/μFz at σ = χλσcr, χλ = 0.75", "98.44 %", _PCT, chi_force_percent(0.75), 98.44, 0.005),
    ),
    "6.3": (
        BookValue("steady Fy at σy = 0.07 (all nonlinear models)", "not printed", "N", steady_force("Fy")),
    ),
    "6.4": (BookValue("steady Fx = Fy at (0.12, 0.12)", "not printed", "N", steady_force("Fx")),),
    "6.5": (
        BookValue(
            "final Fx, linear single contact point",
            "Cσσx = 450 N",
            "N",
            final_force("Fx", "scp_linear"),
            450.0,
            0.5,
        ),
        BookValue("final Fx, two-regime", "Cσσx = 450 N", "N", final_force("Fx", "two_regime"), 450.0, 0.5),
    ),  # fmt: skip
}
