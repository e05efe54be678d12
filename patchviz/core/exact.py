"""Exact brush theory for large camber and turn spin (book Ch. 5; Sect. 2.3.1). Rigid carcass.

Kinematics. With camber, the roots of the bristles do not travel straight: their velocity in the
patch, per unit travelled distance, is (2.12)

    v̄t(x) = dx/ds = −(1, 0)ᵀ + Aϕγ x,    Aϕγ = [[0, ϕγ], [−ϕγ, 0]]  (2.13b),

so for a constant camber spin ϕγ the trajectories are circles about the cambering centre
Cγ = (0, 1/ϕγ) (5.10), (5.15a), travelled clockwise for ϕγ > 0 (x(ς) = Rϕγ(ς)(x0 − xCγ) + xCγ,
(5.8b), (5.9a)). Along a trajectory the deflection obeys (5.4c)

    dζ/dς = Aϕψ ζ + σ + Aϕ x(ς),    Aϕψ = χψ Aϕ = [[0, −ϕψ], [ϕψ, 0]],    ϕ = ϕγ + ϕψ (1.7),

with ζ = 0 where the bristle enters the patch (BC (5.2)) or ζ = u_t0 at s = 0 (IC (5.3)). Camber
spin acts only through the curved kinematics, turn spin through the rotation term Aϕψ ζ as well.

Two routes:

* closed forms (:func:`closed_form_fields`): the steady state (5.16) u = Rϕψ(Σ) Ψ + ũ(x) with
  ũ of (5.14), Σ of (5.17a) and Ψ = −ũ(x0) (5.17b), for the rectangle with its three leading
  edges and domains P1, P2, P3 (5.29)-(5.38) and for the ellipse (5.39)-(5.43) while
  a² <= b(b + 1/|ϕγ|); the transient (5.24)-(5.26) for constant inputs;
* the numerical route: in the reference routes (:func:`solve_exact_traced`,
  :func:`solve_exact_transient_traced`) each node is traced back along its trajectory (exact
  rotation steps about Cγ(s), bisection for the boundary crossing) to where it entered the
  patch or to s = 0, and (5.4c) is integrated forward along that path with the exponential
  trapezoid rule (second order). With limited friction every step ends with the exact return
  mapping of the Coulomb law (2.2), (2.3) (the friction projection of Sect. 5.2, along the
  trajectories instead of straight rows), so the sliding zone needs no simplification of the
  micro-sliding velocity. :func:`solve_exact_numerical` and, for a constant ϕγ,
  :func:`solve_exact_transient` take the same steps once along the circles about Cγ
  (:mod:`patchviz.core.exact_march`) and interpolate to the nodes: O(1) work per node (and
  step of the transient). Every route of a constant ϕγ integrates the forces (2.24a), (2.24b)
  on the samples of those circles with the area element of the polar coordinates about Cγ
  (:func:`force_points`), which keeps the jump on C3 (5.31c) off the quadrature's cells.

Admissibility: the cambering centre must lie outside the patch, |ϕγ| b < 1 ((5.27), always true
for a real wheel by (5.28)); the line model of the thin tyre has no width for the trajectories
to curve in and is rejected. Units: SI (m, N, Pa, 1/m); slips dimensionless.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from . import exact_march
from .exact_march import bdf2_step as _friction2
from .exact_march import rotates as _rotates
from .grid import PatchGrid, make_grid
from .laws.pressure.compiled import qz_at
from .params import TyreParams
from .result import (
    Edge,
    Fields,
    SteadyResult,
    adhesion_fraction_from_excess,
    edges_from_excess,
    outline_edges,
    row_polylines,
)
from .steady import adhesion_tolerance, friction_face

try:
    from numba import njit
except ImportError as exc:  # pragma: no cover
    raise ImportError("patchviz needs numba for its exact-theory solver: pip install numba") from exc

EQUATIONS = ("2.10", "2.12", "5.1", "5.2", "5.4a", "5.4b", "5.4c", "5.8b", "5.9a", "5.9b", "2.2a", "2.2b")
CLOSED_EQUATIONS = ("5.10", "5.11", "5.14", "5.15a", "5.15b", "5.16", "5.17a", "5.17b")
RECT_EQUATIONS = ("5.29", "5.30a", "5.30b", "5.30c", "5.31a", "5.31b", "5.31c", "5.32", "5.33",
                  "5.36a", "5.36b", "5.36c", "5.37a", "5.37b", "5.37c", "5.38a", "5.38f")  # fmt: skip
ELLIPSE_EQUATIONS = ("5.39", "5.40a", "5.41", "5.42a", "5.42b", "5.43")
TRANSIENT_EQUATIONS = ("5.3", "5.22", "5.23", "5.24", "5.25", "5.26")
DOMAIN_NAMES = {1: "P1", 2: "P2", 3: "P3"}
MAX_STORED_VALUES = 4_000_000  # node values per field of a transient (5 fields of 32 MB at most)
PHI_GAMMA_ZERO = 1e-12  # |ϕγ| below this (1/m): straight trajectories (the radius exceeds 1e12 m)


# ---------------------------------------------------------------------------------------------
# admissibility
def check_admissible(params: TyreParams, phi_gamma: Any) -> None:
    """ValueError unless the exact theory applies: a two-dimensional patch and the cambering
    centre outside it, |ϕγ| b < 1 ((5.27); real wheels satisfy it by (5.28))."""
    if params.thin:
        raise ValueError(
            "solve.theory = 'exact' needs a two-dimensional contact patch, but tyre.thin = true (the line "
            "model of Sect. 3.4 has no width for the trajectories to curve in); valid: thin = false"
        )
    pg = np.asarray(phi_gamma, dtype=float)
    if not np.all(np.isfinite(pg)):
        raise ValueError(f"phi_gamma = {pg[~np.isfinite(pg)].ravel()[0]!r} is not finite; valid: finite, 1/m")
    bad = np.abs(pg) * params.b >= 1.0
    if np.any(bad):
        v = float(pg[bad].ravel()[0]) if pg.ndim else float(pg)
        raise ValueError(
            f"phi_gamma = {v:.6g} 1/m puts the cambering centre Cγ inside the contact patch (5.27); "
            f"valid range: |phi_gamma| < 1/b = {1.0 / params.b:.6g} 1/m"
        )


def ellipse_condition(params: TyreParams, phi_gamma: float) -> bool:
    """True when the elliptical patch is D-convex along the trajectories, a² <= b(b + 1/|ϕγ|)
    (Sect. 5.1.3.2), so that the closed form (5.43) holds; always True for ϕγ = 0."""
    if abs(phi_gamma) < PHI_GAMMA_ZERO:
        return True
    return params.a**2 <= params.b * (params.b + 1.0 / abs(phi_gamma))


def ellipse_condition_message(params: TyreParams, phi_gamma: float) -> str:
    lim = params.b / max(params.a**2 - params.b**2, 1e-300)
    return (
        f"phi_gamma = {phi_gamma:.6g} 1/m: the elliptical closed form (5.43) needs "
        f"a^2 <= b(b + 1/|phi_gamma|), i.e. |phi_gamma| <= {lim:.6g} 1/m for a = {params.a:g} m, "
        f"b = {params.b:g} m; beyond it the "
        "steady solution has several leading edges and is discontinuous (use method = 'numerical')"
    )


# ---------------------------------------------------------------------------------------------
# kinematics (numpy, vectorised)
def cambering_centre(phi_gamma: float) -> np.ndarray | None:
    """xCγ = (0, 1/ϕγ), m (5.10); None for ϕγ = 0 (straight trajectories)."""
    if abs(phi_gamma) < PHI_GAMMA_ZERO:
        return None
    return np.array([0.0, 1.0 / phi_gamma])


def turning_centre(phi_psi: float) -> np.ndarray | None:
    """xCψ = (0, −1/ϕψ), m (5.12); None for ϕψ = 0."""
    if abs(phi_psi) < PHI_GAMMA_ZERO:
        return None
    return np.array([0.0, -1.0 / phi_psi])


def bristle_velocity(x: Any, y: Any, phi_gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Nondimensional velocity v̄t = −(1, 0)ᵀ + Aϕγ x of (2.12): (−1 + ϕγ y, −ϕγ x)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return -1.0 + phi_gamma * y, -phi_gamma * x


def _sinc_terms(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f1 = sin θ/θ, f2 = (1 − cos θ)/θ, evaluated without cancellation near θ = 0."""
    t = np.asarray(theta, dtype=float)
    small = np.abs(t) < 1e-4
    ts = np.where(small, 1.0, t)
    f1 = np.where(small, 1.0 - t * t / 6.0, np.sin(ts) / ts)
    f2 = np.where(small, t / 2.0 - t**3 / 24.0, (1.0 - np.cos(ts)) / ts)
    return f1, f2


def advance(x: Any, y: Any, phi_gamma: float, s: Any) -> tuple[np.ndarray, np.ndarray]:
    """Position after travelling ``s`` (m; negative = backwards) along (2.12) with constant ϕγ:
    x(s) = Rϕγ(s)(x0 − xCγ) + xCγ (5.8b), (5.9a), written as Rϕγ x0 + (I − Rϕγ) xCγ so that it
    stays exact as ϕγ → 0 (then x(s) = x0 − s)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    s = np.asarray(s, dtype=float)
    th = phi_gamma * s
    c, sn = np.cos(th), np.sin(th)
    f1, f2 = _sinc_terms(th)
    return c * x + sn * y - s * f1, -sn * x + c * y + s * f2


def inside(params: TyreParams, x: Any, y: Any, tol: float = 0.0) -> np.ndarray:
    """True inside the closed patch (5.29) / (5.39) (with a relative tolerance)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if params.shape == "rectangular":
        return (np.abs(x) <= params.a * (1 + tol)) & (np.abs(y) <= params.b * (1 + tol))
    return (x / params.a) ** 2 + (y / params.b) ** 2 <= (1.0 + tol) ** 2


def _inflow_seeds(params: TyreParams, phi_gamma: float, n: int) -> np.ndarray:
    """n points on the inflow part of the boundary (v̄t · n̂ < 0), equally spaced in arc length."""
    a, b = params.a, params.b
    if params.shape == "rectangular":
        m = 4000
        t = np.linspace(0.0, 1.0, m)
        # boundary loop: front edge, then the sides (clockwise is irrelevant: only inflow is kept)
        pts = np.concatenate(
            [
                np.column_stack([np.full(m, a), -b + 2 * b * t]),
                np.column_stack([a - 2 * a * t, np.full(m, b)]),
                np.column_stack([-a + 2 * a * t, np.full(m, -b)]),
            ]
        )
        normals = np.concatenate(
            [np.tile([1.0, 0.0], (m, 1)), np.tile([0.0, 1.0], (m, 1)), np.tile([0.0, -1.0], (m, 1))]
        )
    else:
        th = np.linspace(-np.pi / 2, np.pi / 2, 8000)
        pts = np.column_stack([a * np.cos(th), b * np.sin(th)])
        nn = np.column_stack([pts[:, 0] / a**2, pts[:, 1] / b**2])
        normals = nn / np.linalg.norm(nn, axis=1)[:, None]
    vx, vy = bristle_velocity(pts[:, 0], pts[:, 1], phi_gamma)
    flux = vx * normals[:, 0] + vy * normals[:, 1]
    keep = flux < -1e-9
    p = pts[keep]
    if p.shape[0] < 2:
        return p
    # order along the trajectories' transverse coordinate (the circle radius) so the seeds are
    # spread across the family of trajectories
    c = cambering_centre(phi_gamma)
    key = p[:, 1] if c is None else np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])
    p = p[np.argsort(key)]
    k = np.unique(key[np.argsort(key)])
    targets = np.linspace(k[0], k[-1], n + 2)[1:-1]
    sk = np.sort(key)
    idx = np.clip(np.searchsorted(sk, targets), 0, p.shape[0] - 1)
    return p[idx]


def trajectories(params: TyreParams, phi_gamma: float, n: int = 9, n_points: int = 80) -> list[np.ndarray]:
    """Bristle trajectories through the patch (5.15a): ``n`` polylines (k, 2) in m, each from the
    point where the bristle enters the patch to where it leaves it, equally spaced across the
    family of circles about Cγ (straight lines for ϕγ = 0). The geometry depends on the patch
    and ϕγ only, so recent results are cached (the arrays are read-only)."""
    check_admissible(params, phi_gamma)
    return list(_trajectories(params.shape, float(params.a), float(params.b), float(phi_gamma), int(n),
                              int(n_points)))  # fmt: skip


@functools.lru_cache(maxsize=64)
def _trajectories(
    shape: str, a: float, b: float, phi_gamma: float, n: int, n_points: int
) -> tuple[np.ndarray, ...]:
    params = TyreParams(shape=shape, a=a, b=b, Fz=1.0, mu=1.0, kx=1.0, ky=1.0)
    seeds = _inflow_seeds(params, phi_gamma, n)
    out: list[np.ndarray] = []
    L = 4.0 * (params.a + params.b)
    s = np.linspace(0.0, L, 4 * n_points + 1)
    for x0, y0 in seeds:
        xs, ys = advance(x0, y0, phi_gamma, s)
        ins = inside(params, xs, ys, tol=1e-9)
        ins[0] = True
        stop = np.argmin(ins) if not ins.all() else ins.size
        if stop < 2:
            continue
        s_exit = s[stop - 1]
        # refine the exit by bisection on the last interval
        lo, hi = s[stop - 1], s[min(stop, s.size - 1)]
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            xm, ym = advance(x0, y0, phi_gamma, mid)
            if inside(params, xm, ym, tol=1e-12):
                lo = mid
            else:
                hi = mid
        s_exit = lo
        ss = np.linspace(0.0, s_exit, n_points)
        xs, ys = advance(x0, y0, phi_gamma, ss)
        line = np.column_stack([xs, ys])
        line.setflags(write=False)
        out.append(line)
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# closed forms (numpy)
@dataclass(frozen=True)
class EntryPoints:
    """Where each bristle entered the patch: x0, y0 (m), travelled distance Σ (m, (5.17a)) and the
    domain 1, 2, 3 (P1, P2, P3 of (5.31); 1 on the ellipse)."""

    x0: np.ndarray
    y0: np.ndarray
    Sigma: np.ndarray
    domain: np.ndarray


def _Sigma(x, y, x0, y0, pg):
    """Σ of (5.15b)/(5.17a) as a rotation angle over ϕγ: θ = atan2(N, D) with N, D the cross and
    dot products of x − xCγ and x0 − xCγ, free of cancellation for small ϕγ."""
    c = 1.0 / pg
    N = y0 * x - x0 * y + c * (x0 - x)
    D = x0 * x + (y0 - c) * (y - c)
    return np.arctan2(N, D) / pg


def entry_points(params: TyreParams, phi_gamma: float, x: Any, y: Any) -> EntryPoints:
    """Closed-form entry points of the trajectories through (x, y): the leading edges (5.30) and
    domains (5.31)-(5.33) of the rectangle, (5.43) of the ellipse. ValueError on the ellipse when
    its condition fails."""
    check_admissible(params, phi_gamma)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    a, b = params.a, params.b
    pg = float(phi_gamma)
    if abs(pg) < PHI_GAMMA_ZERO:  # straight trajectories: x0 = xL(y) (3.3a)/(3.4a)
        if params.shape == "rectangular":
            x0 = np.full_like(x, a)
        else:
            x0 = a * np.sqrt(np.clip(1.0 - (y / b) ** 2, 0.0, None))
        return EntryPoints(x0, y.copy(), x0 - x, np.ones(x.shape, dtype=np.int8))
    c = 1.0 / pg
    sg = math.copysign(1.0, pg)
    if params.shape == "rectangular":
        # Γ − R² in factored form (5.32), (5.33): no cancellation when 1/ϕγ is large
        G1 = x * x + (y - b * sg) * (y + b * sg - 2.0 * c)  # Γ − R1²
        G3 = x * x + (y + b * sg) * (y - b * sg - 2.0 * c)  # Γ − R3²
        in2 = (G1 > 0.0) & (G1 - a * a < 0.0)  # (5.31b)
        in3 = (G3 > 0.0) & (G3 - a * a < 0.0) & (x < 0.0) & ~in2  # (5.31c)
        dom = np.where(in2, 2, np.where(in3, 3, 1)).astype(np.int8)
        # P1: entry on x = a (5.30a); the circle through (x, y) meets it at y0 with
        # (y0 − c)² = (y − c)² + x² − a², y0 − c of the sign of y − c
        r2 = (y - c) ** 2 + x * x - a * a
        root = -sg * np.sqrt(np.clip(r2, 0.0, None))
        with np.errstate(divide="ignore", invalid="ignore"):
            y01 = y + (x * x - a * a) / (root + (y - c))
        x0 = np.where(
            dom == 2, np.sqrt(np.clip(G1, 0.0, None)), np.where(dom == 3, -np.sqrt(np.clip(G3, 0.0, None)), a)
        )
        y0 = np.where(dom == 2, b * sg, np.where(dom == 3, -b * sg, y01))
    else:
        if not ellipse_condition(params, pg):
            raise ValueError(ellipse_condition_message(params, pg))
        A = 1.0 - a * a / (b * b)
        C = a * a - x * x - y * y + 2.0 * c * y  # a² + 1/ϕγ² − Γ (5.32)
        disc = np.clip(c * c - A * C, 0.0, None)
        y0 = C / (c + sg * np.sqrt(disc))  # (5.43), the root of the book in a stable form
        y0 = np.clip(y0, -b, b)
        x0 = a * np.sqrt(np.clip(1.0 - (y0 / b) ** 2, 0.0, None))  # x0 = xL(y0) (5.40a)
        dom = np.ones(x.shape, dtype=np.int8)
    Sig = _Sigma(x, y, x0, y0, pg)
    return EntryPoints(x0, y0, np.clip(Sig, 0.0, None), dom)


def steady_deflection(
    sigma_x: float, sigma_y: float, phi_psi: float, phi: float, x: Any, y: Any, x0: Any, y0: Any, Sigma: Any
) -> tuple[np.ndarray, np.ndarray]:
    """u = Rϕψ(Σ) Ψ + ũ(x) of (5.16) with ũ (5.14), Ψ = −ũ(x0) (5.17b), m.

    Written out, ũ(x) = −A⁻¹ϕψ σ − x + xCψ = d/ϕψ − x with d = (−σy, σx − 1) ((5.11), (5.12)),
    hence u = (I − Rϕψ(Σ)) d/ϕψ − x + Rϕψ(Σ) x0; (I − R(θ))/ϕψ = Σ [[f2, f1], [−f1, f2]] keeps it
    regular at ϕψ = 0 (pure camber spin). ``phi`` (the total spin) does not appear:
    camber spin acts through the entry point and Σ, turn spin through θ = ϕψ Σ.
    """
    x, y, x0, y0, S = (np.asarray(v, dtype=float) for v in (x, y, x0, y0, Sigma))
    th = phi_psi * S
    f1, f2 = _sinc_terms(th)
    c, s = np.cos(th), np.sin(th)
    dx, dy = -sigma_y, sigma_x - 1.0
    ux = S * (f2 * dx + f1 * dy) - x + (c * x0 - s * y0)
    uy = S * (-f1 * dx + f2 * dy) - y + (s * x0 + c * y0)
    return ux, uy


def closed_form_fields(
    params: TyreParams, sigma_x: float, sigma_y: float, phi_gamma: float, phi_psi: float, x: Any, y: Any
) -> dict[str, np.ndarray]:
    """Vanishing-sliding steady state of the exact theory at points (x, y): "ux", "uy" (m),
    "Sigma" (m), "x0", "y0" (m), "domain" (1, 2, 3). Rectangle (5.36)-(5.38), ellipse (5.43)."""
    e = entry_points(params, phi_gamma, x, y)
    ux, uy = steady_deflection(sigma_x, sigma_y, phi_psi, phi_gamma + phi_psi, x, y, e.x0, e.y0, e.Sigma)
    return {"ux": ux, "uy": uy, "Sigma": e.Sigma, "x0": e.x0, "y0": e.y0, "domain": e.domain}


def transient_closed_form(
    params: TyreParams,
    sigma_x: float,
    sigma_y: float,
    phi_gamma: float,
    phi_psi: float,
    x: Any,
    y: Any,
    s: float,
    u0: Any = None,
) -> dict[str, np.ndarray]:
    """Vanishing-sliding transient for constant inputs (5.24)-(5.26): in P⁺ (Σ(x) >= s) the
    bristle was inside at s = 0 at x0 = Rϕγ⁻¹(s)(x − xCγ) + xCγ (5.25) and
    u = Rϕψ(s)(u0(x0) − ũ(x0)) + ũ(x) (5.24); in P⁻ the steady state (5.16). ``u0`` is a callable
    (x, y) -> (ux, uy) (default: undeformed). Returns "ux", "uy", "transient" (P⁺ mask)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    st = closed_form_fields(params, sigma_x, sigma_y, phi_gamma, phi_psi, x, y)
    plus = st["Sigma"] >= s  # (5.26)
    xb, yb = advance(x, y, phi_gamma, -s)  # (5.25)
    if u0 is None:
        u0x = np.zeros_like(xb)
        u0y = np.zeros_like(yb)
    else:
        u0x, u0y = (np.asarray(v, dtype=float) for v in u0(xb, yb))
    # (5.24) = u0 rotated plus the steady-type expression with the start point x0 and Σ = s
    vx, vy = steady_deflection(
        sigma_x, sigma_y, phi_psi, phi_gamma + phi_psi, x, y, xb, yb, np.full_like(x, s)
    )
    th = phi_psi * s
    c, sn = math.cos(th), math.sin(th)
    tx = vx + c * u0x - sn * u0y
    ty = vy + sn * u0x + c * u0y
    return {"ux": np.where(plus, tx, st["ux"]), "uy": np.where(plus, ty, st["uy"]), "transient": plus}


# ---------------------------------------------------------------------------------------------
# numerical route (compiled)
@njit(cache=True, nogil=True)
def _inside(x, y, a, b, rect):  # pragma: no cover
    if rect:
        return abs(x) <= a * (1.0 + 1e-12) and abs(y) <= b * (1.0 + 1e-12)
    return (x / a) ** 2 + (y / b) ** 2 <= 1.0 + 1e-12


@njit(cache=True, nogil=True)
def _advance(x, y, pg, h):  # pragma: no cover
    """One exact kinematic step of length h (signed) with constant ϕγ (5.8b), (5.9a)."""
    c, s, hf1, hf2 = exact_march._step_terms(pg, h)
    return c * x + s * y - hf1, -s * x + c * y + hf2


@njit(cache=True, nogil=True)
def _integrate(
    zx, zy, X, Y, Sigma, n, sx, sy, pg, pp, kx, ky, fk, fw, tol, a, b, rect, pk, pw, qlim_end
):  # pragma: no cover
    """Integrate (5.4c) from (X, Y) with deflection (zx, zy) over Σ in n equal steps: exponential
    trapezoid rule ζ+ = Rϕψ(h)(ζ + h f/2) + h f+/2 with f = σ + Aϕ x, then the friction step
    (the BDF2 step of :func:`~patchviz.core.exact_march.bdf2_step` where the direction rotates).
    Returns (ux, uy, |v̄s|, excess) at the end point (whose friction bound is ``qlim_end``)."""
    ph = pg + pp
    hs = Sigma / n
    c = math.cos(pp * hs)
    s = math.sin(pp * hs)
    fx = sx - ph * Y
    fy = sy + ph * X
    vs = 0.0
    e = -1.0
    sl = False
    rot = _rotates(fk, pg, pp, kx, ky)
    cx = 0.0  # the previous step's return correction (the BDF2 step, exact_march.bdf2_step)
    cy = 0.0
    for j in range(n):
        Xn, Yn = _advance(X, Y, pg, hs)
        gx = sx - ph * Yn
        gy = sy + ph * Xn
        tx = zx + 0.5 * hs * fx
        ty = zy + 0.5 * hs * fy
        rx = c * tx - s * ty + 0.5 * hs * gx
        ry = s * tx + c * ty + 0.5 * hs * gy
        q = qlim_end if j == n - 1 else qz_at(pk, pw, Xn, Yn, a, b, rect)
        zx, zy, e, sl, vs = _friction2(fk, fw, rx, ry, cx, cy, hs, c, s, hs, q, kx, ky, tol, sl, rot, True)
        cx = zx - rx
        cy = zy - ry
        X, Y, fx, fy = Xn, Yn, gx, gy
    if n == 0 or Sigma <= 0.0:
        e = -1.0
    return zx, zy, vs, e


@njit(cache=True, nogil=True)
def _exit_distance(cx, cy, pg, step, a, b, rect):  # pragma: no cover
    """Distance back from (cx, cy) (inside) to the patch boundary, which lies within ``step``:
    bisection on the exact kinematic step, to round-off."""
    lo, hi = 0.0, step
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        mx, my = _advance(cx, cy, pg, -mid)
        if _inside(mx, my, a, b, rect):
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True)
def _trace_back(x, y, pg, a, b, rect, h, max_back):  # pragma: no cover
    """Follow the trajectory through (x, y) backwards until it leaves the patch or has gone back
    ``max_back``. Returns (x_start, y_start, Σ, entered): the start point, the distance travelled
    from it to (x, y), and whether the start is on the boundary (else s = 0 was reached)."""
    cx, cy = x, y
    back = 0.0
    while True:
        step = h if back + h <= max_back else max_back - back
        if step <= 0.0:
            return cx, cy, back, False
        nx, ny = _advance(cx, cy, pg, -step)
        if not _inside(nx, ny, a, b, rect):
            lo = _exit_distance(cx, cy, pg, step, a, b, rect)
            if back + lo <= 1e-9 * (a + b):  # on the inflow boundary itself (BC (5.2))
                return x, y, 0.0, True
            ex, ey = _advance(cx, cy, pg, -lo)
            return ex, ey, back + lo, True
        cx, cy = nx, ny
        back += step
        if back > 64.0 * (a + b):  # cannot happen with Cγ outside the patch; a guard only
            return cx, cy, back, True


@njit(cache=True, nogil=True)
def _domain_code(x0, y0, pg, a, b, rect):  # pragma: no cover
    if not rect or pg == 0.0:
        return 1
    if abs(x0) / a >= abs(y0) / b:
        return 1
    return 2 if y0 * pg > 0.0 else 3


@njit(cache=True, nogil=True)
def _steady_point(
    x, y, sx, sy, pg, pp, kx, ky, fk, fw, tol, a, b, rect, pk, pw, qlim_end, h
):  # pragma: no cover
    ex, ey, Sig, _ = _trace_back(x, y, pg, a, b, rect, h, 1e300)
    n = int(math.ceil(Sig / h - 1e-9))
    if n < 1:
        n = 1
    ux, uy, vs, e = _integrate(
        0.0, 0.0, ex, ey, Sig, n, sx, sy, pg, pp, kx, ky, fk, fw, tol, a, b, rect, pk, pw, qlim_end
    )
    return ux, uy, vs, e, Sig, _domain_code(ex, ey, pg, a, b, rect)


@njit(cache=True, nogil=True)
def _steady_samples(spx, spy, q, sx, sy, pg, pp, kx, ky, fk, fw, tol, a, b, rect, pk, pw, h, S,
                    vs):  # fmt: skip  # pragma: no cover
    """The steady state (5.16) of the slips (σx, σy, ϕγ, ϕψ) at the points (spx, spy), each
    traced back along its own trajectory: the initial state (IC (5.3)) of a transient whose
    circles are those of another ϕγ. Writes S[i] = (ux, uy, excess, |K u|/q and 1 where
    sliding, else 0 and 0) as :func:`~patchviz.core.exact_march.march_arcs` does."""
    for i in range(spx.shape[0]):
        ux, uy, v, e, _, _ = _steady_point(
            spx[i], spy[i], sx, sy, pg, pp, kx, ky, fk, fw, tol, a, b, rect, pk, pw, q[i], h
        )
        exact_march.store_sample(S, i, ux, uy, e, q[i], kx, ky, tol)
        vs[i] = v


@njit(cache=True, nogil=True)
def _steady_kernel(sx, sy, pg, pp, kx, ky, fk, fw, tol, a, b, rect, pk, pw, px, py, qlim, w, h, store,
                   ux_o, uy_o, vs_o, ex_o, sig_o, dom_o, out):  # fmt: skip  # pragma: no cover
    """Forces (and with ``store`` the node fields) for each slip point of the batch. The entry
    points and travelled distances depend on ϕγ only: they are traced once and reused while ϕγ
    stays the same along the batch (a Gough curve over σ)."""
    nb = sx.shape[0]
    nn = px.shape[0]
    ent_x = np.empty(nn)
    ent_y = np.empty(nn)
    ent_s = np.empty(nn)
    ent_d = np.empty(nn, dtype=np.int8)
    traced = math.nan
    for ib in range(nb):
        if not pg[ib] == traced:  # (NaN never equals: the first point always traces)
            for i in range(nn):
                ex, ey, Sig, _ = _trace_back(px[i], py[i], pg[ib], a, b, rect, h, 1e300)
                ent_x[i] = ex
                ent_y[i] = ey
                ent_s[i] = Sig
                ent_d[i] = _domain_code(ex, ey, pg[ib], a, b, rect)
            traced = pg[ib]
        fx = 0.0
        fy = 0.0
        mz = 0.0
        ad = 0.0
        for i in range(nn):
            Sig = ent_s[i]
            n = int(math.ceil(Sig / h - 1e-9))
            if n < 1:
                n = 1
            ux, uy, vs, e = _integrate(0.0, 0.0, ent_x[i], ent_y[i], Sig, n, sx[ib], sy[ib], pg[ib], pp[ib],
                                       kx, ky, fk, fw, tol, a, b, rect, pk, pw, qlim[i])  # fmt: skip
            qx = kx * ux
            qy = ky * uy
            fx += w[i] * qx
            fy += w[i] * qy
            mz += w[i] * (px[i] * qy - py[i] * qx)  # (2.24b)
            if e <= tol:
                ad += w[i]
            if store:
                ux_o[ib, i] = ux
                uy_o[ib, i] = uy
                vs_o[ib, i] = vs
                ex_o[ib, i] = e
                sig_o[ib, i] = Sig
                dom_o[ib, i] = ent_d[i]
        out[ib, 0] = fx
        out[ib, 1] = fy
        out[ib, 2] = mz
        out[ib, 3] = ad


def _batch(*vals: Any) -> tuple[tuple[int, ...], list[np.ndarray]]:
    arrs = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in vals])
    for name, a in zip(("sigma_x", "sigma_y", "phi_gamma", "phi_psi"), arrs):
        if not np.all(np.isfinite(a)):
            raise ValueError(
                f"{name} = {a[~np.isfinite(a)].ravel()[0]!r} is not finite; valid: finite numbers"
            )
    return arrs[0].shape, [np.ascontiguousarray(a.reshape(-1)) for a in arrs]


def pressure_face(params: TyreParams) -> tuple[int, np.ndarray]:
    """(kind, p) of the tyre's pressure law for :func:`~patchviz.core.laws.pressure.compiled.qz_at`."""
    kind, p = params.pressure.compiled(params)
    return int(kind), np.ascontiguousarray(p, dtype=float)


def grid_step(grid: PatchGrid) -> float:
    """Integration step along the trajectories, m: the mean cell length of the grid rows."""
    return float(np.mean(grid.h))


def _steady_inputs(params, sigma_x, sigma_y, phi_gamma, phi_psi, grid, n_xi, n_eta, fields, step):
    """The checked inputs of a steady solve of the exact theory: the grid, the batch shape,
    whether fields are stored, the step along the trajectories (m), the slips as flat arrays
    and the nodes (x, y, m), their pressure (Pa) and quadrature weights (m²), flat."""
    check_admissible(params, phi_gamma)
    if grid is None:
        grid = make_grid(params, n_xi, n_eta)
    shape, slips = _batch(sigma_x, sigma_y, phi_gamma, phi_psi)
    if fields is None:
        fields = shape == ()
    h = float(step) if step is not None else grid_step(grid)
    if not (h > 0.0 and math.isfinite(h)):
        raise ValueError(f"step = {step!r} is not valid; valid range: a finite length > 0, m")
    nodes = tuple(
        np.ascontiguousarray(v.reshape(-1)) for v in (grid.x, grid.y, grid.qz_march, grid.trapezoid_weights())
    )
    return grid, shape, fields, h, slips, nodes


def solve_exact_traced(
    params: TyreParams,
    sigma_x: Any = 0.0,
    sigma_y: Any = 0.0,
    phi_gamma: Any = 0.0,
    phi_psi: Any = 0.0,
    grid: PatchGrid | None = None,
    n_xi: int = 100,
    n_eta: int = 40,
    fields: bool | None = None,
    step: float | None = None,
    Vr: float | None = None,
) -> SteadyResult:
    """Steady state of the exact theory with every node retracing its own trajectory: the
    reference route (O(n) steps per node) that :func:`solve_exact_numerical` is checked against.

    Scalars or broadcastable arrays of σx, σy (-), ϕγ, ϕψ (1/m). Fields live on the nodes of the
    (ξ, η) grid of :mod:`patchviz.core.grid`; ``step`` (m, default the mean cell length) is the
    integration step along the trajectories. Forces (2.24a), (2.24b) on the points of the march's
    circles about Cγ, each traced on its own, with their area weights (the quadrature of
    :func:`solve_exact_numerical`); limited friction by the return mapping (Sect. 5.2).
    """
    grid, shape, fields, h, (sx, sy, pg, pp), (px, py, qlim, w) = _steady_inputs(
        params, sigma_x, sigma_y, phi_gamma, phi_psi, grid, n_xi, n_eta, fields, step
    )
    nb = sx.size
    out = np.zeros((nb, 4))
    if fields:
        ux, uy, vs, ex, sig = (np.empty((nb, px.size)) for _ in range(5))
        dom = np.empty((nb, px.size), dtype=np.int8)
    else:
        ux = uy = vs = ex = sig = np.empty((1, 1))
        dom = np.empty((1, 1), dtype=np.int8)
    law = (float(params.kx), float(params.ky), *friction_face(params, Vr), adhesion_tolerance(params),
           float(params.a), float(params.b), params.shape == "rectangular",
           *pressure_face(params))  # fmt: skip
    if fields:  # the node fields (their forces are not used)
        _steady_kernel(sx, sy, pg, pp, *law, px, py, qlim, w, h, True, ux, uy, vs, ex, sig, dom,
                       np.zeros((nb, 4)))  # fmt: skip
    area = float(w.sum())
    for g in np.unique(pg):  # forces on the samples of the march's circles, with their weights
        sel = np.nonzero(pg == g)[0]
        fam = _family(params, grid, float(g), h)
        q = exact_march.sample_pressure(fam, *pressure_face(params), float(params.a), float(params.b),
                                        params.shape == "rectangular")  # fmt: skip
        o = np.zeros((sel.size, 4))
        e1 = np.empty((1, 1))
        _steady_kernel(sx[sel], sy[sel], pg[sel], pp[sel], *law, fam.px, fam.py, q, fam.weights, h, False, e1,
                       e1, e1, e1, e1, np.empty((1, 1), dtype=np.int8), o)  # fmt: skip
        o[:, 3] *= area / float(fam.weights.sum())
        out[sel] = o
    return _result(params, grid, shape, sx, sy, pg, pp, out, fields, ux, uy, vs, ex, sig, dom, "numerical",
                   "exact-trajectories", EQUATIONS)  # fmt: skip


def march_spacing(grid: PatchGrid, step: float) -> float:
    """Target spacing (m) of the circles of the march: three times the step along the arcs
    (the interpolation across the circles is cubic, along them linear; measured in
    ``docs/NUMERICS.md``), so that the march is refined with the step (the grid's cell
    length by default)."""
    return 3.0 * float(step)


def _family(params: TyreParams, grid: PatchGrid, pg: float, h: float, uniform: bool = False):
    """The circle family of ϕγ = ``pg`` for the grid and the step h (m): that of the march,
    whose samples and area weights also carry the force integrals of the other routes."""
    pge = 0.0 if abs(pg) < PHI_GAMMA_ZERO else float(pg)
    return exact_march.circle_family(params.shape, float(params.a), float(params.b), pge, h,
                                     march_spacing(grid, h), uniform)  # fmt: skip


def force_points(
    params: TyreParams, grid: PatchGrid, phi_gamma: float, step: float | None = None, uniform: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, weights): the points (m) and area weights (m²) on which the exact routes integrate
    the forces (2.24a), (2.24b) for a constant ϕγ: the samples of the march's circles about Cγ
    (:func:`~patchviz.core.exact_march.sample_weights`) for the grid and the step along them
    (m, default the grid's :func:`grid_step`; ``uniform``: the transient's family). Read-only."""
    check_admissible(params, phi_gamma)
    fam = _family(params, grid, float(phi_gamma), grid_step(grid) if step is None else float(step), uniform)
    return fam.px, fam.py, fam.weights


def _node_geometry(params: TyreParams, grid: PatchGrid, pg: float, h: float, uniform: bool = False):
    """The circle family of ϕγ = ``pg`` and its interpolation to the grid nodes, with the
    travelled distance and domain of every node; cached per (patch, grid, ϕγ, step). With
    ``uniform`` the arcs are sampled at steps of exactly h from the entry (the transient)."""
    key = (params.shape, float(params.a), float(params.b), grid.n_xi, grid.n_eta, float(pg), h, uniform)
    hit = _NODE_CACHE.get(key)
    if hit is not None:
        return hit
    pge = 0.0 if abs(pg) < PHI_GAMMA_ZERO else float(pg)
    fam = _family(params, grid, pge, h, uniform)
    px, py = grid.x.reshape(-1), grid.y.reshape(-1)
    if params.shape == "rectangular" or ellipse_condition(params, pge):
        # exact Σ and domains (5.30)-(5.33), (5.43); the distance to the exit is the Σ of the
        # mirror image (−x, y): the circles about Cγ and the patch are symmetric in x
        ent = entry_points(params, pge, px, py)
        rem = entry_points(params, pge, -px, py).Sigma
        nm = exact_march.node_map(fam, px, py, travel=ent.Sigma, remaining=rem)
        dom = ent.domain
    else:  # several leading edges: Σ and the entry from the interpolated arcs
        nm = exact_march.node_map(fam, px, py)
        dom = domain_codes(params, pge, nm.x0, nm.y0)
    hit = (fam, nm, np.ascontiguousarray(dom, dtype=np.int8))
    if len(_NODE_CACHE) >= 32:
        _NODE_CACHE.pop(next(iter(_NODE_CACHE)))
    _NODE_CACHE[key] = hit
    return hit


_NODE_CACHE: dict[tuple, tuple] = {}


def domain_codes(params: TyreParams, phi_gamma: float, x0: Any, y0: Any) -> np.ndarray:
    """Domain (1, 2, 3: P1, P2, P3 of (5.31)) of the bristles that entered at (x0, y0), m:
    P1 through the front edge x = a, P2 through the side nearer to Cγ, P3 through the far side;
    1 on the ellipse and for ϕγ = 0."""
    x0 = np.asarray(x0, dtype=float)
    y0 = np.asarray(y0, dtype=float)
    if params.shape != "rectangular" or phi_gamma == 0.0:
        return np.ones(x0.shape, dtype=np.int8)
    front = np.abs(x0) / params.a >= np.abs(y0) / params.b
    return np.where(front, 1, np.where(y0 * phi_gamma > 0.0, 2, 3)).astype(np.int8)


def solve_exact_numerical(
    params: TyreParams,
    sigma_x: Any = 0.0,
    sigma_y: Any = 0.0,
    phi_gamma: Any = 0.0,
    phi_psi: Any = 0.0,
    grid: PatchGrid | None = None,
    n_xi: int = 100,
    n_eta: int = 40,
    fields: bool | None = None,
    step: float | None = None,
    Vr: float | None = None,
) -> SteadyResult:
    """Steady state of the exact theory by the march along the circles about Cγ (numerical
    route, :mod:`patchviz.core.exact_march`): each circle is marched once, by a step exact for
    constant slips plus the return mapping of the friction law, and interpolated to the nodes,
    O(1) work per node.

    Scalars or broadcastable arrays of σx, σy (-), ϕγ, ϕψ (1/m). Fields live on the nodes of the
    (ξ, η) grid of :mod:`patchviz.core.grid`; ``step`` (m, default the mean cell length) is the
    step along the circles. Forces (2.24a), (2.24b) on the march's own samples, with the area
    weights of the polar coordinates about Cγ (:func:`~patchviz.core.exact_march.sample_weights`:
    the trapezoid rule along the arcs and the end-corrected midpoint rule across the circles of
    each band), not on the nodes: the rows of the (ξ, η) grid would have to resolve the jump on
    C3 (5.31c) and the tangencies of the circles to the sides y = ±b, where the row integral has
    a square root and their midpoint rule is of order 1.5 (``docs/NUMERICS.md``). Limited
    friction by the return mapping (Sect. 5.2), of the BDF2 trial where the sliding direction
    rotates (second order, :func:`~patchviz.core.exact_march.bdf2_step`).
    """
    grid, shape, fields, h, (sx, sy, pg, pp), (px, py, qlim, w) = _steady_inputs(
        params, sigma_x, sigma_y, phi_gamma, phi_psi, grid, n_xi, n_eta, fields, step
    )
    nb = sx.size
    nn = grid.x.size
    out = np.zeros((nb, 4))
    if fields:
        ux, uy, vs, ex, sig = (np.empty((nb, nn)) for _ in range(5))
        dom = np.empty((nb, nn), dtype=np.int8)
    else:
        ux = uy = vs = ex = sig = np.empty((1, 1))
        dom = np.empty((1, 1), dtype=np.int8)
    fk, fw = friction_face(params, Vr)
    tol = adhesion_tolerance(params)
    mu_s = float(params.friction.mu_static)
    mu_inf = fk == 0 and math.isinf(float(fw[0]))
    pk, pw = pressure_face(params)
    rect = params.shape == "rectangular"
    a, b = float(params.a), float(params.b)
    area = float(w.sum())
    no_map = (np.empty((1, 1), dtype=np.int64), np.empty((1, 1)), np.empty(1))
    for g in np.unique(pg):
        sel = np.ascontiguousarray(np.nonzero(pg == g)[0])
        if fields:  # the nodes' map too
            fam, nm, dcode = _node_geometry(params, grid, float(g), h)
            nmap = (nm.idx, nm.wt, nm.curv)
        else:  # the forces need the samples only
            fam, nmap = _family(params, grid, float(g), h), no_map
        q = exact_march.sample_pressure(fam, pk, pw, a, b, rect)
        exact_march.steady_batch(
            sel, sx, sy, pg, pp, fam.smp_first, fam.s_in, fam.s_out, fam.arc_h, fam.px, fam.py, q,
            fam.weights, float(params.kx), float(params.ky), fk, fw, tol, mu_inf, mu_s, *nmap, qlim, w, px,
            py, bool(fields), ux, uy, vs, ex, out,
        )  # fmt: skip
        out[sel, 3] *= area / float(fam.weights.sum())  # the adhering share of the samples' area
        if fields:
            sig[sel] = nm.travel
            dom[sel] = dcode
    return _result(params, grid, shape, sx, sy, pg, pp, out, fields, ux, uy, vs, ex, sig, dom, "numerical",
                   "exact-march", EQUATIONS)  # fmt: skip


def _result(params, grid, shape, sx, sy, pg, pp, out, fields, ux, uy, vs, ex, sig, dom, method, model, eqs):
    tol = adhesion_tolerance(params)
    area = float(grid.trapezoid_weights().sum())
    fld = None
    edges: tuple[Edge, ...] = tuple(outline_edges(params))
    gs = grid.shape
    domains = travel = None
    if fields:
        bshape = shape + gs
        uxr, uyr = ux.reshape(bshape), uy.reshape(bshape)
        exr = ex.reshape(bshape)
        fld = Fields(
            xi=np.broadcast_to(grid.xi, bshape), eta=np.broadcast_to(grid.y, bshape),
            x=np.broadcast_to(grid.x, bshape), y=np.broadcast_to(grid.y, bshape),
            qz=np.broadcast_to(grid.qz_march, bshape), ux=uxr, uy=uyr, qx=params.kx * uxr, qy=params.ky * uyr,
            vs=vs.reshape(bshape), adhesion=exr <= tol,
        )  # fmt: skip
        domains = dom.reshape(bshape)
        travel = sig.reshape(bshape)
        if shape == ():
            edges = edges + tuple(edges_from_excess(grid, exr, tol))
            adh = np.asarray(adhesion_fraction_from_excess(grid, exr, tol))
        else:
            adh = out[:, 3].reshape(shape) / area
    else:
        adh = out[:, 3].reshape(shape) / area
    cl = None
    if fields:
        j = int(np.argmin(np.abs(grid.eta)))
        a_row = (exr[..., j, :] <= tol).astype(float)
        cl = (0.5 * (a_row[..., 1:] + a_row[..., :-1])).sum(-1) * grid.h[j]
    return SteadyResult(
        params=params, sigma_x=sx.reshape(shape), sigma_y=sy.reshape(shape), phi=(pg + pp).reshape(shape),
        Fx=out[:, 0].reshape(shape), Fy=out[:, 1].reshape(shape), Mz=out[:, 2].reshape(shape),
        adhesion_fraction=np.asarray(adh, dtype=float), method=method, model=model, equations=eqs,
        grid=grid, fields=fld, edges=edges, centre_adhesion_length=cl, theory="exact",
        phi_gamma=pg.reshape(shape), phi_psi=pp.reshape(shape), domains=domains, travel=travel,
    )  # fmt: skip


def solve_exact_closed_form(
    params: TyreParams,
    sigma_x: Any = 0.0,
    sigma_y: Any = 0.0,
    phi_gamma: Any = 0.0,
    phi_psi: Any = 0.0,
    grid: PatchGrid | None = None,
    n_xi: int = 100,
    n_eta: int = 40,
    fields: bool | None = None,
) -> SteadyResult:
    """Vanishing-sliding steady state from the closed forms (5.16)-(5.17), (5.29)-(5.43) on the
    grid nodes, forces by the same quadrature as the numerical route (on the samples of its
    circles about Cγ, :func:`~patchviz.core.exact_march.sample_weights`). Needs μ = ∞ (the book gives
    no closed form with limited friction) and, on the ellipse, a² <= b(b + 1/|ϕγ|)."""
    if params.friction_law is not None:
        raise ValueError(
            f"tyre.friction.law = {params.friction.name!r}: the exact theory has closed forms only in "
            "vanishing sliding (Coulomb with mu = inf, Sect. 5.1), where no friction law acts; use "
            "method = 'numerical' (Sect. 5.2), which takes every law"
        )
    if not math.isinf(params.mu):
        raise ValueError(
            f"tyre.mu = {params.mu:g}: the exact theory has closed forms only in vanishing sliding "
            "(mu = inf, Sect. 5.1); with limited friction use method = 'numerical' (Sect. 5.2)"
        )
    check_admissible(params, phi_gamma)
    if grid is None:
        grid = make_grid(params, n_xi, n_eta)
    shape, (sx, sy, pg, pp) = _batch(sigma_x, sigma_y, phi_gamma, phi_psi)
    if fields is None:
        fields = shape == ()
    w = grid.trapezoid_weights().reshape(-1)
    px, py = grid.x.reshape(-1), grid.y.reshape(-1)
    nb = sx.size
    out = np.zeros((nb, 4))
    ux = np.empty((nb, px.size))
    uy = np.empty((nb, px.size))
    sig = np.empty((nb, px.size))
    dom = np.empty((nb, px.size), dtype=np.int8)
    cache: dict[float, tuple] = {}
    h = grid_step(grid)
    for i in range(nb):
        c = cache.get(float(pg[i]))
        if c is None:  # the nodes (fields) and the samples of the circle family (forces)
            fam = _family(params, grid, float(pg[i]), h)
            c = cache[float(pg[i])] = (entry_points(params, float(pg[i]), px, py), fam,
                                       entry_points(params, float(pg[i]), fam.px, fam.py))  # fmt: skip
        e, fam, es = c
        ux[i], uy[i] = steady_deflection(sx[i], sy[i], pp[i], pg[i] + pp[i], px, py, e.x0, e.y0, e.Sigma)
        sig[i], dom[i] = e.Sigma, e.domain
        # forces on the samples with their area weights (sample_weights), as the numerical route
        vx, vy = steady_deflection(sx[i], sy[i], pp[i], pg[i] + pp[i], fam.px, fam.py, es.x0, es.y0, es.Sigma)
        qx, qy = params.kx * vx, params.ky * vy
        sw = fam.weights
        out[i, :3] = qx @ sw, qy @ sw, (fam.px * qy - fam.py * qx) @ sw
    out[:, 3] = w.sum()
    vs = np.zeros_like(ux)
    ex = np.full_like(ux, -1.0)
    eqs = CLOSED_EQUATIONS + (RECT_EQUATIONS if params.shape == "rectangular" else ELLIPSE_EQUATIONS)
    return _result(params, grid, shape, sx, sy, pg, pp, out, fields, ux, uy, vs, ex, sig, dom, "closed_form",
                   "exact-closed-form", eqs)  # fmt: skip


def solve_exact(
    params: TyreParams,
    sigma_x: Any = 0.0,
    sigma_y: Any = 0.0,
    phi_gamma: Any = 0.0,
    phi_psi: Any = 0.0,
    grid: PatchGrid | None = None,
    method: str = "auto",
    fields: bool | None = None,
    Vr: float | None = None,
) -> SteadyResult:
    """Steady state of the exact theory. ``method``: "closed_form" (vanishing sliding only, and on
    the ellipse only within its condition), "numerical", or "auto" (the closed form where it
    applies, the numerical route otherwise)."""
    if method == "closed_form":
        return solve_exact_closed_form(params, sigma_x, sigma_y, phi_gamma, phi_psi, grid=grid, fields=fields)
    notes: tuple[str, ...] = ()
    if method == "auto" and math.isinf(params.mu):
        pgs = np.unique(np.asarray(phi_gamma, dtype=float))
        bad = [float(v) for v in pgs if not ellipse_condition(params, float(v))]
        if params.shape == "rectangular" or not bad:
            return solve_exact_closed_form(
                params, sigma_x, sigma_y, phi_gamma, phi_psi, grid=grid, fields=fields
            )
        notes = (ellipse_condition_message(params, bad[0]).replace(" (use method = 'numerical')", "")
                 + "; solved by the numerical route",)  # fmt: skip
    if method not in ("auto", "numerical", "closed_form"):
        raise ValueError(
            f"solve.method = {method!r} is not valid; valid values: auto, closed_form, numerical"
        )
    r = solve_exact_numerical(params, sigma_x, sigma_y, phi_gamma, phi_psi, grid=grid, fields=fields, Vr=Vr)
    return replace(r, notes=notes) if notes else r


# ---------------------------------------------------------------------------------------------
# transient (numerical route with limited friction; (5.22)-(5.26) in vanishing sliding)
@njit(cache=True, nogil=True)
def _traced_node(S, x, y, ql, H, sxk, syk, pgk, ppk, init_mode, i_sx, i_sy, i_pg, i_pp, kx, ky, fk, fw, tol,
                 a, b, rect, pk, pw):  # fmt: skip  # pragma: no cover
    """The node (x, y) (m) at the distance S (m): its bristle traced back through the
    time-varying velocity field (2.12) (piecewise-constant ϕγ over steps of length H of the
    sampled program) to its entry or to s = 0, then (5.4c) integrated forward (5.22), (5.23),
    with the friction step (``ql``: the node's friction bound, Pa; the BDF2 step of
    :func:`~patchviz.core.exact_march.bdf2_step` where the sliding direction rotates). The
    inputs are sampled at s_k = kH (σ linear, ϕγ, ϕψ piecewise constant per step). Returns (ux, uy (m), |v̄s|,
    excess (Pa), age (m since the entry, −1 if inside since s = 0))."""
    K = sxk.shape[0] - 1
    # --- backwards through the steps, from S to 0
    cx, cy = x, y
    sc = S
    entered = False
    while sc > 1e-15:
        k = int(math.floor(sc / H - 1e-9))
        if k > K - 1:
            k = K - 1
        if k < 0:
            k = 0
        sk = k * H
        dh = sc - sk
        if dh <= 0.0:
            dh = H
            sk = sc - H
        pgm = 0.5 * (pgk[k] + pgk[k + 1])
        nx, ny = _advance(cx, cy, pgm, -dh)
        if not _inside(nx, ny, a, b, rect):
            lo = _exit_distance(cx, cy, pgm, dh, a, b, rect)
            if lo <= 1e-9 * (a + b):  # on the inflow boundary itself (BC (5.2))
                lo = 0.0
            cx, cy = _advance(cx, cy, pgm, -lo)
            sc = sc - lo
            entered = True
            break
        cx, cy = nx, ny
        sc = sk
    if sc < 0.0:
        sc = 0.0
    # --- initial deflection at the start point
    zx = 0.0
    zy = 0.0
    if not entered and init_mode == 1:
        q0 = qz_at(pk, pw, cx, cy, a, b, rect)
        zx, zy, _, _, _, _ = _steady_point(
            cx, cy, i_sx, i_sy, i_pg, i_pp, kx, ky, fk, fw, tol, a, b, rect, pk, pw, q0, H
        )
    # --- forwards from sc to S
    X, Y = cx, cy
    vs = 0.0
    e = -1.0
    slid = False
    crx = 0.0  # the previous step's return correction and length (exact_march.bdf2_step)
    cry = 0.0
    hp = 0.0
    while S - sc > 1e-15:
        k = int(math.floor(sc / H + 1e-9))
        if k > K - 1:
            k = K - 1
        nxt = (k + 1) * H
        if nxt > S:
            nxt = S
        hs = nxt - sc
        if hs <= 1e-15:
            sc = nxt
            continue
        t0 = (sc - k * H) / H
        t1 = (nxt - k * H) / H
        pgm = 0.5 * (pgk[k] + pgk[k + 1])
        ppm = 0.5 * (ppk[k] + ppk[k + 1])
        sx0 = sxk[k] + t0 * (sxk[k + 1] - sxk[k])
        sy0 = syk[k] + t0 * (syk[k + 1] - syk[k])
        sx1 = sxk[k] + t1 * (sxk[k + 1] - sxk[k])
        sy1 = syk[k] + t1 * (syk[k + 1] - syk[k])
        ph = pgm + ppm
        Xn, Yn = _advance(X, Y, pgm, hs)
        c = math.cos(ppm * hs)
        s = math.sin(ppm * hs)
        tx = zx + 0.5 * hs * (sx0 - ph * Y)
        ty = zy + 0.5 * hs * (sy0 + ph * X)
        rx = c * tx - s * ty + 0.5 * hs * (sx1 - ph * Yn)
        ry = s * tx + c * ty + 0.5 * hs * (sy1 + ph * Xn)
        last = S - nxt <= 1e-15
        q = ql if last else qz_at(pk, pw, Xn, Yn, a, b, rect)
        rot = _rotates(fk, pgm, ppm, kx, ky)
        zx, zy, e, slid, vs = _friction2(
            fk, fw, rx, ry, crx, cry, hp, c, s, hs, q, kx, ky, tol, slid, rot, True
        )
        crx = zx - rx
        cry = zy - ry
        hp = hs
        X, Y = Xn, Yn
        sc = nxt
    if not entered and init_mode == 0 and S <= 1e-15:
        e = -1.0
    return zx, zy, vs, e, (S - sc if entered else -1.0)


@njit(cache=True, nogil=True)
def _transient_kernel(s_out, H, sxk, syk, pgk, ppk, init_mode, i_sx, i_sy, i_pg, i_pp, kx, ky, fk,
                      fw, tol, a, b, rect, pk, pw, px, py, qlim, w, store, ux_o, uy_o, vs_o, ex_o, sig_o,
                      out):  # fmt: skip  # pragma: no cover
    """For each output distance S and node: :func:`_traced_node` (the reference route)."""
    nn = px.shape[0]
    for m in range(s_out.shape[0]):
        S = s_out[m]
        acc = (0.0, 0.0, 0.0, 0.0)
        for i in range(nn):
            zx, zy, vs, e, age = _traced_node(
                S, px[i], py[i], qlim[i], H, sxk, syk, pgk, ppk, init_mode, i_sx, i_sy, i_pg, i_pp, kx, ky,
                fk, fw, tol, a, b, rect, pk, pw,
            )  # fmt: skip
            acc = exact_march.add_point(acc, w[i], px[i], py[i], zx, zy, kx, ky, e <= tol)
            if store:
                ux_o[m, i] = zx
                uy_o[m, i] = zy
                vs_o[m, i] = vs
                ex_o[m, i] = e
                sig_o[m, i] = age
        for k in range(4):
            out[m, k] = acc[k]


@njit(cache=True, nogil=True)
def _transient_march(
    s_out, H, sxk, syk, ppk, pg, smp_first, s_in, s_out_arc, spx, spy, q, kx, ky, fk, fw, tol, mu_inf, mu_s,
    first, nstep, arc_len, wc, travel, length, qlim, sw, area_s, px, py, S_init, vs_init, store, ux_o, uy_o,
    vs_o, ex_o, out, pgk, init_mode, i_sx, i_sy, i_pg, i_pp, a, b, rect, pk, pw, traced,
):  # fmt: skip  # pragma: no cover
    """The transient (5.22)-(5.26) with constant ϕγ on the arcs of a uniform family: the state
    of every sample marched once per step H (:func:`~patchviz.core.exact_march.arc_step`, O(1)
    per sample and step) from ``S_init``; an output distance between two steps gets a partial
    step from the one before. At every output the samples are interpolated to the nodes
    (:func:`~patchviz.core.exact_march.transient_weights`) and corrected by (I − J) δx for the
    offset δx of the interpolated sample positions from the node, with J as in
    :func:`~patchviz.core.exact_march.arc_step` (0 in the steady part, the rotation by
    ∫ϕψ ds − ϕγ s in the part inside since s = 0 when that started undeformed) and, as in
    :func:`~patchviz.core.exact_march.to_nodes`, a sliding node is put on its own friction
    limit; the few nodes whose stencil would reach beyond an exit (where the travelling edge
    (5.19) meets the trailing edge) are traced on their own (:func:`_traced_node`);
    ``traced[m]`` counts them. ``out[m]`` = (Fx, Fy, Mz, adhesion area) by (2.24a), (2.24b) on
    the samples with their area weights ``sw`` (:func:`~patchviz.core.exact_march.sample_forces`;
    ``area_s`` their sum); node fields with ``store``. At s = 0 the excess is reported as −1,
    as by the traced route."""
    ns = spx.shape[0]
    K = sxk.shape[0] - 1
    A = S_init.copy()
    B = np.empty_like(A)
    T = np.empty_like(A)
    vA = vs_init.copy()
    vB = np.empty(ns)
    vT = np.empty(ns)
    nn = first.shape[0]
    idx = np.empty((nn, 2 * first.shape[1]), dtype=np.int64)
    wt = np.empty((nn, 2 * first.shape[1]))
    offx = np.empty(nn)
    offy = np.empty(nn)
    ext = np.zeros(nn, dtype=np.bool_)
    k = 0
    psi = 0.0  # ∫ϕψ ds up to s_k
    for mo in range(s_out.shape[0]):
        S = s_out[mo]
        u = S / H
        kk = int(round(u))
        dh = 0.0
        if abs(u - kk) > 1e-7:
            kk = int(math.floor(u))
            dh = S - kk * H
        if kk >= K:
            kk = K
            dh = 0.0
        while k < kk:
            thp = psi - pg * k * H if init_mode == 0 else 0.0
            exact_march.arc_step(
                smp_first, s_in, s_out_arc, H, spx, spy, q, pg, 0.5 * (ppk[k] + ppk[k + 1]), sxk[k], syk[k],
                sxk[k + 1], syk[k + 1], H, kx, ky, fk, fw, tol, A, B, vB, k * H, thp,
            )  # fmt: skip
            A, B = B, A
            vA, vB = vB, vA
            psi += 0.5 * (ppk[k] + ppk[k + 1]) * H
            k += 1
        thp = psi - pg * k * H if init_mode == 0 else 0.0
        if dh > 0.0:
            exact_march.arc_step(
                smp_first, s_in, s_out_arc, H, spx, spy, q, pg, 0.5 * (ppk[k] + ppk[k + 1]), sxk[k], syk[k],
                sxk[k + 1], syk[k + 1], dh, kx, ky, fk, fw, tol, A, T, vT, k * H, thp,
            )  # fmt: skip
            St = T
            vt = vT
        else:
            St = A
            vt = vA
        # forces on the samples with their area weights (exact_march.sample_forces)
        fx, fy, mz, ad = exact_march.sample_forces(St, q, sw, spx, spy, kx, ky, tol, mu_inf, mu_s)
        if S <= 1e-15:  # as the nodes: reported in adhesion at s = 0
            ad = area_s
        nt = 0
        if store:  # the node fields
            exact_march.transient_weights(
                S, H, first, nstep, arc_len, wc, travel, length, spx, spy, px, py, idx, wt, offx, offy, ext
            )
            thn = thp + (0.5 * (ppk[k] + ppk[k + 1]) - pg) * dh if init_mode == 0 and k < K else thp
            cn = math.cos(thn)
            sn = math.sin(thn)
            for i in range(nn):
                if ext[i]:
                    zx, zy, v, e, _ = _traced_node(
                        S, px[i], py[i], qlim[i], H, sxk, syk, pgk, ppk, init_mode, i_sx, i_sy, i_pg, i_pp,
                        kx, ky, fk, fw, tol, a, b, rect, pk, pw,
                    )  # fmt: skip
                    nt += 1
                    ux_o[mo, i] = zx
                    uy_o[mo, i] = zy
                    ex_o[mo, i] = e
                    vs_o[mo, i] = v
                    continue
                zx = offx[i]
                zy = offy[i]
                if travel[i] >= S and init_mode == 0:  # inside since s = 0: ζ + x holds Rϕψ(s) x(0) (5.24)
                    zx -= cn * offx[i] - sn * offy[i]
                    zy -= sn * offx[i] + cn * offy[i]
                e = 0.0
                rs = 0.0
                rw = 0.0
                v = 0.0
                for c in range(idx.shape[1]):
                    j = idx[i, c]
                    cw = wt[i, c]
                    zx += cw * St[j, 0]
                    zy += cw * St[j, 1]
                    e += cw * St[j, 2]
                    rs += abs(cw) * St[j, 3]
                    rw += abs(cw) * St[j, 4]
                    v += cw * vt[j]
                if mu_inf:
                    e = -1.0
                else:
                    zx, zy = exact_march.on_own_limit(zx, zy, e, rs, rw, qlim[i], kx, ky, tol, mu_s)
                if S <= 1e-15:
                    e = -1.0
                    v = 0.0
                ux_o[mo, i] = zx
                uy_o[mo, i] = zy
                ex_o[mo, i] = e
                vs_o[mo, i] = v if v > 0.0 else 0.0
        out[mo, 0] = fx
        out[mo, 1] = fy
        out[mo, 2] = mz
        out[mo, 3] = ad
        traced[mo] = nt


@dataclass(frozen=True, eq=False)
class ExactTransientResult:
    """Transient of the exact theory (Sect. 5.1.2; rigid carcass), SI units.

    s : output distances, m (n,).  Fx, Fy (N), Mz (N·m) at s.  sigma : (σx, σy) inputs (n, 2);
    phi, phi_gamma, phi_psi : spins, 1/m.  sigma_prime = sigma and delta = 0 (rigid carcass).
    adhesion_fraction : share of the patch area in adhesion.  Node fields (n, n_eta, n_xi + 1):
    ux, uy (m), vs, excess (Pa, <= 0 in adhesion), age (m travelled since the bristle entered
    the patch; −1 while it is still one of those inside at s = 0, i.e. in P⁺ (5.26)).
    """

    params: TyreParams
    grid: PatchGrid
    initial: str
    s: np.ndarray
    Fx: np.ndarray
    Fy: np.ndarray
    Mz: np.ndarray
    sigma: np.ndarray
    phi: np.ndarray
    phi_gamma: np.ndarray
    phi_psi: np.ndarray
    adhesion_fraction: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    vs: np.ndarray
    excess: np.ndarray
    age: np.ndarray
    equations: tuple[str, ...] = EQUATIONS + TRANSIENT_EQUATIONS
    theory: str = "exact"
    step: float = math.nan  # the step H of the march (m): its samples carry the forces (force_points)

    @property
    def sigma_prime(self) -> np.ndarray:
        return self.sigma

    @property
    def delta(self) -> np.ndarray:
        return np.zeros_like(self.sigma)

    @property
    def Ft(self) -> np.ndarray:
        return np.hypot(self.Fx, self.Fy)

    @property
    def stored_s(self) -> np.ndarray:
        return self.s

    def _slot(self, s: float) -> int:
        return int(np.argmin(np.abs(self.s - float(s))))

    def fields_at(self, s: float) -> Fields:
        """Node fields at the output nearest to ``s`` (m)."""
        k = self._slot(s)
        g, p = self.grid, self.params
        ux, uy = self.ux[k], self.uy[k]
        return Fields(
            xi=g.xi, eta=g.y, x=g.x, y=g.y, qz=g.qz_march, ux=ux, uy=uy, qx=p.kx * ux, qy=p.ky * uy,
            vs=self.vs[k], adhesion=self.excess[k] <= adhesion_tolerance(p),
        )  # fmt: skip

    def edges_at(self, s: float) -> tuple[Edge, ...]:
        """Leading and trailing edges, the travelling edge γΣ = 0 (5.19) separating P⁺ and P⁻,
        and the sliding and adhesion edges, as polylines (x, y) in m."""
        k = self._slot(s)
        out: list[Edge] = list(outline_edges(self.params))
        out += travelling_edges(self.grid, self.age[k])
        out += edges_from_excess(self.grid, self.excess[k], adhesion_tolerance(self.params))
        return tuple(out)

    def to_dict(self, fields: bool = False) -> dict[str, Any]:
        d: dict[str, Any] = {
            "theory": "exact",
            "s": self.s.tolist(),
            "Fx": self.Fx.tolist(),
            "Fy": self.Fy.tolist(),
            "Mz": self.Mz.tolist(),
            "sigma": self.sigma.tolist(),
            "phi_gamma": self.phi_gamma.tolist(),
            "phi_psi": self.phi_psi.tolist(),
            "adhesion_fraction": self.adhesion_fraction.tolist(),
            "equations": list(self.equations),
        }
        if fields:
            d["ux"] = self.ux.tolist()
            d["uy"] = self.uy.tolist()
        return d


def travelling_edges(grid: PatchGrid, age: np.ndarray) -> list[Edge]:
    """The travelling edge (5.19): along each row, where the bristles that entered after s = 0
    (age >= 0) meet those inside since s = 0 (age = −1), located between the nodes."""
    new = np.asarray(age) >= 0.0
    rows, cols = np.nonzero(new[:, :-1] != new[:, 1:])
    x = grid.x[rows, cols] - 0.5 * grid.h[rows]
    return [e for e in row_polylines("travelling", rows, x, grid.eta[rows]) if e.points.shape[0] >= 2]


def solve_exact_transient(
    params: TyreParams,
    s_knots: Any,
    sigma_x: Any,
    sigma_y: Any,
    phi_gamma: Any,
    phi_psi: Any,
    distance: float,
    n_out: int = 121,
    grid: PatchGrid | None = None,
    n_xi: int = 60,
    n_eta: int = 24,
    initial: Any = "undeformed",
    fields: bool = True,
    Vr: float | None = None,
    route: str = "auto",
) -> ExactTransientResult:
    """Transient of the exact theory for slips given against s (linear between ``s_knots``, m;
    held after the last knot), from the undeformed tyre or, with ``initial = ("steady", (σx, σy,
    ϕγ, ϕψ))``, from the steady state of other slips. Rigid carcass (Ch. 5). Vanishing sliding
    reproduces (5.22)-(5.26); limited friction adds the return mapping at every step (of the
    BDF2 trial where the sliding direction rotates, :func:`~patchviz.core.exact_march.bdf2_step`).
    ``n_out`` output distances on [0, distance]; the program is sampled with the grid's step H
    (σ linear, ϕγ and ϕψ constant over each step). The march shortens H so that every output
    falls on a step while there are fewer outputs than steps (the travelling edge (5.19) then
    lies on its samples); beyond that an output takes a partial last step.

    ``route``: "march" carries the state along the circles about Cγ, which for a constant ϕγ
    are the characteristics (5.22), (5.23): every sample of the uniform circle family of
    :mod:`patchviz.core.exact_march` takes one step of (5.4c) per H from the sample behind it,
    O(1) work per sample and step, and the samples are interpolated to the nodes at the
    outputs; "traced" retraces every node to its entry or to s = 0 at every output (O(n) per
    node and output; :func:`solve_exact_transient_traced`, the reference); "auto" (default)
    marches when ϕγ is constant over the run and traces otherwise."""
    if grid is None:
        grid = make_grid(params, n_xi, n_eta)
    if params.Cx is not None:
        raise ValueError(
            "the exact theory (Ch. 5) assumes a rigid carcass: remove tyre.Cx and tyre.Cy, "
            "or use theory = 'classic'"
        )
    d = float(distance)
    if not (math.isfinite(d) and d > 0.0):
        raise ValueError(
            f"transient.distance = {distance!r} is not valid; valid range: a finite length > 0, m"
        )
    if not (isinstance(n_out, (int, np.integer)) and 2 <= n_out <= 20001):
        raise ValueError(f"transient.n_out = {n_out!r} is out of range; valid range: integer in [2, 20001]")
    knots = np.atleast_1d(np.asarray(s_knots, dtype=float))
    vals = [np.broadcast_to(np.atleast_1d(np.asarray(v, dtype=float)), knots.shape) for v in
            (sigma_x, sigma_y, phi_gamma, phi_psi)]  # fmt: skip
    if knots.size > 1 and np.any(np.diff(knots) < 0):
        raise ValueError("transient.input.s must be ascending")
    for name, v in zip(("sigma_x", "sigma_y", "phi_gamma", "phi_psi"), vals):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"transient input {name} holds non-finite values; valid: finite numbers")
    check_admissible(params, vals[2])
    H = grid_step(grid)
    K = max(1, int(math.ceil(d / H)))
    H = d / K
    sk = np.arange(K + 1) * H
    prog = [np.ascontiguousarray(np.interp(sk, knots, v)) for v in vals]
    init_mode, init = 0, (0.0, 0.0, 0.0, 0.0)
    name = "undeformed"
    if isinstance(initial, tuple) and len(initial) == 2 and initial[0] == "steady":
        init = tuple(float(v) for v in initial[1])
        if len(init) != 4:
            raise ValueError("initial = ('steady', (sigma_x, sigma_y, phi_gamma, phi_psi)) needs four slips")
        check_admissible(params, init[2])
        init_mode, name = 1, "steady"
    elif initial != "undeformed":
        raise ValueError(
            f"initial = {initial!r} is not valid; valid: 'undeformed' or ('steady', (σx, σy, ϕγ, ϕψ))"
        )
    if fields and int(n_out) * grid.x.size > MAX_STORED_VALUES:
        raise ValueError(
            f"transient.n_out = {n_out} with a grid of {grid.x.size} nodes would store "
            f"{int(n_out) * grid.x.size} node values per field; valid range: n_out * nodes <= "
            f"{MAX_STORED_VALUES} (n_out <= {MAX_STORED_VALUES // grid.x.size} on this grid)"
        )
    if route not in ("auto", "march", "traced"):
        raise ValueError(f"route = {route!r} is not valid; valid values: auto, march, traced")
    constant_pg = bool(np.all(prog[2] == prog[2][0]))
    if route == "march" and not constant_pg:
        raise ValueError(
            "route = 'march' needs a constant camber spin phi_gamma over the run (its circles are the "
            "characteristics); valid: a constant phi_gamma, or route = 'auto' / 'traced'"
        )
    s_out = np.linspace(0.0, d, int(n_out))
    px = np.ascontiguousarray(grid.x.reshape(-1))
    py = np.ascontiguousarray(grid.y.reshape(-1))
    qlim = np.ascontiguousarray(grid.qz_march.reshape(-1))
    w = np.ascontiguousarray(grid.trapezoid_weights().reshape(-1))
    n = s_out.size
    out = np.zeros((n, 4))
    if fields:
        ux, uy, vs, ex, sig = (np.empty((n, px.size)) for _ in range(5))
    else:
        ux = uy = vs = ex = sig = np.empty((1, 1))
    face = friction_face(params, Vr)
    tol = adhesion_tolerance(params)
    rect = params.shape == "rectangular"
    a, b = float(params.a), float(params.b)
    pk, pw = pressure_face(params)
    area = float(w.sum())
    if route == "traced" or not constant_pg:
        law = (init_mode, *init, float(params.kx), float(params.ky), *face, tol, a, b, rect, pk, pw)
        if constant_pg:  # forces on the points of the steady march's circles, each traced as by
            # the steady reference route (solve_exact_traced); the fields on the nodes
            fam = _family(params, grid, float(prog[2][0]), H)
            e1 = np.empty((1, 1))
            qs = exact_march.sample_pressure(fam, pk, pw, a, b, rect)
            _transient_kernel(s_out, H, *prog, *law, fam.px, fam.py, qs, fam.weights, False, e1, e1, e1, e1,
                              e1, out)  # fmt: skip
            out[:, 3] *= area / float(fam.weights.sum())
        if fields or not constant_pg:
            o = np.zeros_like(out) if constant_pg else out
            _transient_kernel(s_out, H, *prog, *law, px, py, qlim, w, bool(fields), ux, uy, vs, ex, sig, o)
    else:
        pg = float(prog[2][0])
        if int(n_out) - 1 <= K:  # steps that land on every output: the travelling edge Σ = s
            K = (int(n_out) - 1) * math.ceil(K / (int(n_out) - 1))  # (5.19) is then on the samples
            H = d / K
            sk = np.arange(K + 1) * H
            prog = [np.ascontiguousarray(np.interp(sk, knots, v)) for v in vals]
        fam, nm, _ = _node_geometry(params, grid, pg, H, uniform=True)
        pge = fam.pg
        q = exact_march.sample_pressure(fam, pk, pw, a, b, rect)
        ns = fam.n_samples
        S0 = np.zeros((ns, exact_march.NS))
        S0[:, 2] = -1.0
        v0 = np.zeros(ns)
        kx, ky = float(params.kx), float(params.ky)
        if init_mode == 1:
            if init[2] == pg:  # the same circles: the steady march along them
                exact_march.march_arcs(
                    fam.smp_first, fam.s_in, fam.s_out, fam.arc_h, fam.px, fam.py, q, init[0], init[1], pge,
                    init[3], kx, ky, *face, tol, S0, v0, True,
                )  # fmt: skip
            else:  # other circles: each sample's own steady state (traced once)
                _steady_samples(fam.px, fam.py, q, *init, kx, ky, *face, tol, a, b, rect, pk, pw, H, S0, v0)
        fk, fw = face
        mu_inf = fk == 0 and math.isinf(float(fw[0]))
        traced = np.zeros(n, dtype=np.int64)
        _transient_march(
            s_out, H, prog[0], prog[1], prog[3], pge, fam.smp_first, fam.s_in, fam.s_out, fam.px, fam.py, q,
            kx, ky, fk, fw, tol, mu_inf, float(params.friction.mu_static), nm.first, nm.nstep, nm.arc_len,
            nm.wc, np.ascontiguousarray(nm.travel, dtype=float), nm.length, qlim, fam.weights,
            float(fam.weights.sum()), px, py, S0, v0,
            bool(fields), ux, uy, vs, ex, out, prog[2], init_mode, *init, a, b, rect, pk, pw, traced,
        )  # fmt: skip
        out[:, 3] *= area / float(fam.weights.sum())  # the adhering share of the samples' area
        if fields:
            trav = np.asarray(nm.travel, dtype=float)[None, :]
            sig[:] = np.where(trav < s_out[:, None], trav, -1.0)
    gs = (n,) + grid.shape
    sx_o, sy_o, pg_o, pp_o = (np.interp(s_out, knots, v) for v in vals)
    res = ExactTransientResult(
        params=params, grid=grid, initial=name, s=s_out, Fx=out[:, 0].copy(), Fy=out[:, 1].copy(),
        Mz=out[:, 2].copy(), sigma=np.column_stack([sx_o, sy_o]), phi=pg_o + pp_o, phi_gamma=pg_o,
        phi_psi=pp_o,
        adhesion_fraction=out[:, 3] / area,
        ux=ux.reshape(gs) if fields else np.empty((0,) + grid.shape),
        uy=uy.reshape(gs) if fields else np.empty((0,) + grid.shape),
        vs=vs.reshape(gs) if fields else np.empty((0,) + grid.shape),
        excess=ex.reshape(gs) if fields else np.empty((0,) + grid.shape),
        age=sig.reshape(gs) if fields else np.empty((0,) + grid.shape), step=float(H),
    )  # fmt: skip
    for k in ("Fx", "Fy", "Mz"):
        if not np.all(np.isfinite(getattr(res, k))):
            raise ValueError(f"the exact transient gave non-finite {k}; check the inputs")
    return res


def solve_exact_transient_traced(
    params: TyreParams,
    s_knots: Any,
    sigma_x: Any,
    sigma_y: Any,
    phi_gamma: Any,
    phi_psi: Any,
    distance: float,
    **kwargs: Any,
) -> ExactTransientResult:
    """The transient of :func:`solve_exact_transient` with every node retraced through the
    time-varying velocity field (2.12) to its entry or to s = 0 at every output and (5.4c)
    integrated forward along that path (5.22), (5.23): the reference route, O(n) steps per node
    and output, which the march along the circles is checked against."""
    return solve_exact_transient(params, s_knots, sigma_x, sigma_y, phi_gamma, phi_psi, distance,
                                 route="traced", **kwargs)  # fmt: skip
