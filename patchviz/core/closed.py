"""Steady-state closed forms of the classic brush theory (book Ch. 3, Sects. 3.2-3.5).

Four exact solutions of the steady problem (3.10) with the BC (3.12) and the friction law (3.19):

* :func:`vanishing_sliding` — μ → ∞ or the linear law, any tread, both shapes (3.11)-(3.18);
* :func:`translational` — pure translational slip, isotropic tread, limited friction: rectangle
  in closed form (3.25)-(3.28), (3.31)-(3.33); ellipse row by row (3.24), (3.29), (3.30), each row
  integrated analytically and the rows by Gauss-Legendre quadrature;
* :func:`pure_spin` — thin tyre, pure spin (3.34)-(3.43);
* :func:`lateral_spin` — thin tyre, lateral slip with subcritical spin (3.44)-(3.52);

plus the dispatcher :func:`applicable` / :func:`closed_form`.

Conventions (PHYSICS.md): x forward, y right, z down; ξ = xL(η) − x, η = y (3.5); spin tensor
Aϕ = [[0, −ϕ], [ϕ, 0]] (2.13a); Mz = ∫∫ (x qy − y qx) dA about O on the undeformed configuration
(2.24b). The thin tyre (``params.thin``) is one row at η = 0 of width 2b with the rectangle's
pressure (3.22) and no lever y in Mz. Units: SI throughout (N, N·m, m, Pa, 1/m).

Forces are vectorised over the slips by numpy broadcasting (0-d arrays for scalar slips). Fields
(on the nodes of a :class:`~patchviz.core.grid.PatchGrid`) and edges are filled only when the
slips are scalars and a grid is passed; they sample the exact solution, with ``Fields.qz`` the
exact pressure (3.9) at the nodes (the grid's own ``qz`` is load-normalised for the solver).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import pressure
from .grid import PatchGrid
from .params import TyreParams
from .result import Edge, Fields, SteadyResult, outline_edges

__all__ = [
    "CLOSED_FORMS",
    "vanishing_sliding",
    "linear_trail",
    "translational",
    "pure_spin",
    "lateral_spin",
    "applicable",
    "closed_form",
    "translational_uniform",
    "translational_static_kinetic",
    "LAWS",
    "holds_for",
]

CLOSED_FORMS = ("vanishing_sliding", "translational", "pure_spin", "lateral_spin", "translational_uniform",
                "translational_static_kinetic")  # fmt: skip

# Gauss-Legendre rule used across η on the ellipse (the row integrands are trigonometric
# polynomials of degree <= 5 in u, η = b sin u: 24 nodes per piece give round-off accuracy).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)
_EDGE_POINTS = 129

_EQ_VANISHING = ("3.10", "3.11", "3.12", "3.13", "2.24a", "2.24b", "3.14a", "3.14b", "3.17")
_EQ_TRANS_RECT = (
    "3.19", "3.20", "3.21", "3.22", "3.23", "3.25", "3.26", "3.27", "3.28",
    "3.31a", "3.31b", "3.32a", "3.32b", "3.33",
)  # fmt: skip
_EQ_TRANS_ELL = (
    "3.8", "3.9", "3.19", "3.20", "3.21", "3.24a", "3.24b", "3.25", "3.26", "3.27", "3.29", "3.30",
    "2.24a", "2.24b",
)  # fmt: skip
_EQ_SPIN = (
    "3.22", "3.34", "3.35", "3.36a", "3.36b", "3.37a", "3.37b", "3.38", "3.39", "3.40", "3.41",
    "3.42", "3.43a", "3.43b",
)  # fmt: skip
_EQ_LATERAL = (
    "3.22", "3.34", "3.44", "3.45", "3.46", "3.47", "3.48", "3.49", "3.50", "3.51a", "3.51b",
    "3.52a", "3.52b",
)  # fmt: skip


# ---------------------------------------------------------------------------------------- helpers
def _slips(*values: Any) -> tuple[np.ndarray, ...]:
    """Broadcast the slip inputs to float arrays (copies); reject non-finite values."""
    if all(type(v) is float or type(v) is int for v in values):  # one point: no broadcasting
        if not all(math.isfinite(v) for v in values):
            bad = next(v for v in values if not math.isfinite(v))
            raise ValueError(f"slip inputs must be finite real numbers; got {np.asarray(bad, dtype=float)!r}")
        return tuple(np.array(float(v)) for v in values)
    arrs = [np.asarray(v, dtype=float) for v in values]
    for a in arrs:
        if not np.all(np.isfinite(a)):
            raise ValueError(f"slip inputs must be finite real numbers; got {a!r}")
    return tuple(np.array(a, dtype=float) for a in np.broadcast_arrays(*arrs))


_CHECKED: dict[tuple[TyreParams, int], tuple[PatchGrid, np.ndarray | None]] = {}
"""(params, id(grid)) -> (grid, node pressure or None): grids already checked against their
params, and their exact node pressure (read-only). A slider that moves a slip meets the same
params and the same (cached) grid every frame; the grid is kept so that its id stays its own."""


def _remember(params: TyreParams, grid: PatchGrid, qz: np.ndarray | None) -> None:
    if len(_CHECKED) >= 64:
        _CHECKED.clear()
    _CHECKED[(params, id(grid))] = (grid, qz)


def _check_grid(params: TyreParams, grid: PatchGrid | None) -> PatchGrid | None:
    """The grid must cover ``params``' patch (shape, a, b; a single row for the thin tyre)."""
    if grid is None:
        return None
    hit = _CHECKED.get((params, id(grid)))
    if hit is not None and hit[0] is grid:
        return grid
    if not isinstance(grid, PatchGrid):
        raise ValueError(f"grid = {grid!r} is not a PatchGrid (build it with make_grid(params, n_xi, n_eta))")
    if params.thin and grid.n_eta != 1:
        raise ValueError(f"the thin-tyre model needs a single-row grid; got n_eta = {grid.n_eta}")
    if not (
        np.allclose(grid.xL, pressure.leading_edge(params, grid.eta), rtol=1e-12, atol=1e-15)
        and np.allclose(grid.xiT, pressure.trailing_xi(params, grid.eta), rtol=1e-12, atol=1e-15)
        and np.all(np.abs(grid.eta) <= params.b)
        and math.isclose(float(grid.width.sum()), 2.0 * params.b, rel_tol=1e-12)
    ):
        raise ValueError("grid does not match params (patch shape, a or b): build it with make_grid(params)")
    _remember(params, grid, None)
    return grid


def _node_pressure(params: TyreParams, grid: PatchGrid) -> np.ndarray:
    """Exact pressure (3.9) / (3.22) at the grid nodes, Pa.

    The closed-form fields use the exact parabola, not the grid's load-normalised node pressure
    (``grid.qz``, scaled by 1 + O(h²) for the numerical solver), so that they satisfy the friction
    law (2.2) and the continuity at the sliding edges exactly.
    """
    hit = _CHECKED.get((params, id(grid)))
    if hit is not None and hit[0] is grid and hit[1] is not None:
        return hit[1]
    if params.thin:
        qz = pressure.qz_line(params, grid.xi)
    else:
        qz = pressure.qz(params, grid.xi, grid.eta[:, None])
    qz = np.array(qz, dtype=float)
    qz.flags.writeable = False  # shared by every result on this grid
    _check_grid(params, grid)
    _remember(params, grid, qz)
    return qz


def _wants_fields(grid: PatchGrid | None, *slips: np.ndarray) -> bool:
    return grid is not None and all(np.ndim(s) == 0 for s in slips)


def _node_array(v: Any, shape: tuple[int, int], dtype: type = float) -> np.ndarray:
    """``v`` as an array of the node shape: an array of that shape and type computed for this
    result is taken as it is, anything else (a scalar, a row or column) is broadcast and copied."""
    if isinstance(v, np.ndarray) and v.shape == shape and v.dtype == dtype and v.base is None:
        return v
    return np.broadcast_to(np.asarray(v, dtype=dtype), shape).copy()


def _fields(grid: PatchGrid, params: TyreParams, qz: np.ndarray, ux, uy, vs, adhesion) -> Fields:
    ux = _node_array(ux, grid.shape)
    uy = _node_array(uy, grid.shape)
    return Fields(
        xi=grid.xi,
        eta=grid.y,
        x=grid.x,
        y=grid.y,
        qz=qz,
        ux=ux,
        uy=uy,
        qx=params.kx * ux,  # (2.5), (2.6) with a diagonal K_t
        qy=params.ky * uy,
        vs=_node_array(vs, grid.shape),
        adhesion=_node_array(adhesion, grid.shape, bool),
    )


def _cross_edge(params: TyreParams, kind: str, x: float) -> Edge:
    """A straight edge x = const across the width of the rectangle / thin tyre, m."""
    return Edge(kind, np.array([[x, -params.b], [x, params.b]], dtype=float))


def _result(
    params: TyreParams,
    sx: np.ndarray,
    sy: np.ndarray,
    ph: np.ndarray,
    Fx: Any,
    Fy: Any,
    Mz: Any,
    adh: Any,
    model: str,
    equations: tuple[str, ...],
    grid: PatchGrid | None,
    fields: Fields | None = None,
    edges: tuple[Edge, ...] = (),
    centre_adhesion: Any = None,
) -> SteadyResult:
    """Assemble the result; ``centre_adhesion`` is the adhesion length on η = 0 in m (default:
    adhesion fraction × 2a, exact for the rectangle and the thin tyre whose rows are alike)."""
    shape = np.shape(sx)

    def arr(v: Any) -> np.ndarray:
        if not shape:  # one point
            return np.array(float(v))
        return np.array(np.broadcast_to(np.asarray(v, dtype=float), shape), dtype=float)

    return SteadyResult(
        params=params,
        sigma_x=sx,
        sigma_y=sy,
        phi=ph,
        Fx=arr(Fx),
        Fy=arr(Fy),
        Mz=arr(Mz),
        adhesion_fraction=arr(adh),
        method="closed_form",
        model=model,
        equations=tuple(equations),
        grid=grid,
        fields=fields,
        edges=tuple(edges),
        centre_adhesion_length=arr(
            2.0 * params.a * np.asarray(adh) if centre_adhesion is None else centre_adhesion
        ),
    )


def _require_isotropic(params: TyreParams, name: str) -> None:
    if not params.isotropic:
        raise ValueError(
            f"{name}: no closed form for an anisotropic tread (kx = {params.kx:g}, ky = {params.ky:g} N/m^3) "
            "with limited friction: the sliding direction is not constant (Sect. 3.3, footnote 4); "
            "use method = 'numerical' or mu = inf"
        )


def _require_laws(params: TyreParams, name: str) -> None:
    if not holds_for(name, params):
        raise ValueError(_law_reason(params, name))


def _require_thin(params: TyreParams, name: str) -> None:
    if not params.thin:
        raise ValueError(
            f"{name}: the closed form of Sects. 3.4-3.5 is the thin-tyre line model (thin = true, "
            f"rectangular patch); got shape = {params.shape!r}, thin = false: use method = 'numerical'"
        )


# ------------------------------------------------------------------------- 1. vanishing sliding
def vanishing_sliding(
    params: TyreParams, sigma_x: Any, sigma_y: Any, phi: Any, grid: PatchGrid | None = None
) -> SteadyResult:
    """Vanishing sliding (Sect. 3.2): the whole patch adheres, (3.11)-(3.18).

    The deflection (3.13) is ux = σx ξ − ϕ η ξ, uy = σy ξ + ϕ (xL − ξ/2) ξ (m), with q_t = K_t u_t
    (2.5), K_t = diag(kx, ky) (2.6). Integrating per (2.24) gives the linear law (3.14)

        Fx = Cσx σx,  Fy = Cσy σy + Cϕ ϕ  (N),   Mz = −C_Mσy σy + C_Mϕ ϕ  (N·m),

    with the stiffnesses (3.15) (rectangle) or (3.16) (ellipse; C_Mϕ = b²Cσx/5, not printed) taken
    from ``params`` (Cσx, C_Mϕ carry kx; Cσy, Cϕ = C_Mσy carry ky; C_Mϕ = 0 on the thin tyre). The
    pneumatic trail tp = −Mz/Fy (3.17), (3.18) is ``result.trail`` (see also :func:`linear_trail`).

    Exact for μ = ∞ (any slips) and the small-slip limit of every closed form with finite μ.
    Slips: σx, σy dimensionless, ϕ in 1/m. The adhesion fraction is 1.
    """
    sx, sy, ph = _slips(sigma_x, sigma_y, phi)
    grid = _check_grid(params, grid)
    Fx = params.C_sigma_x * sx  # (3.14a)
    Fy = params.C_sigma_y * sy + params.C_phi * ph  # (3.14a)
    Mz = -params.C_M_sigma_y * sy + params.C_M_phi * ph  # (3.14b)
    eqs = _EQ_VANISHING + (("3.15", "3.18") if params.shape == "rectangular" or params.thin else ("3.16",))
    if not params.isotropic:
        eqs = ("2.6",) + eqs
    fields = None
    edges: tuple[Edge, ...] = ()
    if _wants_fields(grid, sx, sy, ph):
        xi, eta, xL, qz = grid.xi, grid.y, grid.xL[:, None], _node_pressure(params, grid)
        ux = float(sx) * xi - float(ph) * eta * xi  # (3.13), x-component
        uy = float(sy) * xi + float(ph) * (xL - 0.5 * xi) * xi  # (3.13), y-component
        fields = _fields(grid, params, qz, ux, uy, 0.0, True)
        edges = outline_edges(params)
    return _result(params, sx, sy, ph, Fx, Fy, Mz, 1.0, "vanishing_sliding", eqs, grid, fields, edges)


def linear_trail(params: TyreParams, sigma_y: Any, phi: Any) -> np.ndarray:
    """Pneumatic trail of the linear law, tp = −Mz/Fy (3.17), m.

    tp = (C_Mσy σy − C_Mϕ ϕ)/(Cσy σy + Cϕ ϕ); on the rectangle (3.18): (aσy − b²ϕ)/(3σy + aϕ).
    NaN where Fy = 0.
    """
    sy, ph = _slips(sigma_y, phi)
    num = params.C_M_sigma_y * sy - params.C_M_phi * ph
    den = params.C_sigma_y * sy + params.C_phi * ph
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den != 0.0, num / np.where(den != 0.0, den, 1.0), np.nan)


# ---------------------------------------------------------------------- 2. translational slip
def _ellipse_translational(params: TyreParams, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|Ft| (N) and the moment magnitude M (N·m, Mz = M σy/σ) on the ellipse, 0 <= θ = σ/σcr <= 1.

    Row η (3.8), c = xL(η) = a s, s = √(1 − η²/b²), ξT = 2c; adhesion q = kσξ on [0, ξS] with
    ξS = 2a(s − θ) (3.29) for |η| < η* = b√(1 − θ²) (3.30); sliding q = μqz (3.27) elsewhere.
    Per unit width, with K = μqz*/a² = kσcr/(2a) (3.24b):
      f = kσ ξS²/2 + K [4c³/3 − c ξS² + ξS³/3]                      (force, ∫ q dξ)
      m = kσ (c ξS²/2 − ξS³/3) − K (c² ξS² − c ξS³ + ξS⁴/4)          (moment, ∫ (c − ξ) q dξ)
    (the sliding x-moment over the whole row vanishes, so only −∫₀^ξS remains). Rows beyond η* are
    in full sliding: f = 4Kc³/3, m = 0. Across η: η = b sin u, Gauss-Legendre on [0, u*] and
    [u*, π/2] with u* = arccos θ, doubled for the symmetric half −b < η < 0 (the y qx term of
    (2.24b) vanishes by this symmetry).
    """
    a, b, k = params.a, params.b, params.k
    sigma = theta * params.sigma_cr
    K = params.mu * params.qz_star / a**2
    th = theta[..., None]
    sg = sigma[..., None]
    u_star = np.arccos(th)
    # piece 1: partial sliding rows, 0 <= u <= u*
    u1 = 0.5 * u_star * (_GL_X + 1.0)
    w1 = 0.5 * u_star * _GL_W * b * np.cos(u1)  # dη = b cos u du
    c1 = a * np.cos(u1)
    xs = 2.0 * (c1 - a * th)  # (3.29)
    f1 = k * sg * xs**2 / 2.0 + K * (4.0 * c1**3 / 3.0 - c1 * xs**2 + xs**3 / 3.0)
    m1 = k * sg * (c1 * xs**2 / 2.0 - xs**3 / 3.0) - K * (c1**2 * xs**2 - c1 * xs**3 + xs**4 / 4.0)
    # piece 2: full sliding rows, u* <= u <= π/2 (3.27) with ξS = 0
    u2 = u_star + 0.5 * (0.5 * np.pi - u_star) * (_GL_X + 1.0)
    w2 = 0.5 * (0.5 * np.pi - u_star) * _GL_W * b * np.cos(u2)
    f2 = K * 4.0 * (a * np.cos(u2)) ** 3 / 3.0
    Ft = 2.0 * ((f1 * w1).sum(-1) + (f2 * w2).sum(-1))  # (2.24a)
    M = 2.0 * (m1 * w1).sum(-1)  # (2.24b)
    return Ft, M


def translational(
    params: TyreParams, sigma_x: Any, sigma_y: Any, grid: PatchGrid | None = None
) -> SteadyResult:
    """Pure translational slip (ϕ = 0) with limited friction, isotropic tread (Sect. 3.3).

    Slips σx, σy dimensionless; σ = |σ|, θ = σ/σcr with σcr from (3.23) (rectangle) or (3.24b)
    (ellipse). The deflection (3.25) is u = σξ in adhesion (3.26) and (μqz/k) σ̂ in sliding (3.27),
    the sliding direction σ̂ = σ/σ being constant; the sliding edge is where kσξ = μqz.

    Rectangle (and thin tyre), exact: ξS = 2a(1 − θ) (3.28);
        F_t = Cσ σ (1 − θ + θ²/3) = μFz [1 − (1 − θ)³] σ̂ (3.31a),
        Mz = −C_Mσy σy (1 − θ)³ (3.31b), tp = a (1 − θ)³/(3 − 3θ + θ²) (3.33),
    and F_t = μFz σ̂, Mz = 0 for θ >= 1 (3.32). Adhesion fraction 1 − θ.

    Ellipse (not printed in the book): each row η is the 1D problem with ξT(η) (3.8) and local
    critical slip σ*(η) = σcr√(1 − η²/b²) (3.24a), sliding edge (3.29) on |η| < η* (3.30); rows are
    integrated analytically and η by Gauss-Legendre (relative accuracy ~1e-14). F_t is along σ̂ and
    Mz = M(θ) σy/σ. Adhesion fraction (exact): (2/π)(arccos θ − θ√(1 − θ²)). Full sliding
    (F_t = μFz σ̂, Mz = 0) for θ >= 1.

    Fields (scalar slips with a grid): u as above (m), q = k u (Pa), the micro-sliding speed
    |v̄s| = |σ − (μ/k) ∂qz/∂ξ| in sliding and 0 in adhesion (from (3.10) with ∂u/∂ξ of (3.27)), and
    the adhesion mask (nodes with ξ <= ξS(η), none on rows in full sliding). Edges: the outline and
    one "sliding" edge x = xL(η) − max(ξS(η), 0) across the width (it follows the leading edge on
    the rows in full sliding), absent for σ = 0.

    μ = ∞ gives the vanishing-sliding law (:func:`vanishing_sliding`).
    """
    sx, sy, ph = _slips(sigma_x, sigma_y, 0.0)
    if math.isinf(params.mu):
        return vanishing_sliding(params, sx, sy, ph, grid)
    _require_laws(params, "translational")
    _require_isotropic(params, "translational")
    grid = _check_grid(params, grid)
    mu, Fz, a = params.mu, params.Fz, params.a
    sig = np.hypot(sx, sy)
    theta = sig / params.sigma_cr
    full = theta >= 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        hat_x = np.where(sig > 0.0, sx / np.where(sig > 0.0, sig, 1.0), 0.0)
        hat_y = np.where(sig > 0.0, sy / np.where(sig > 0.0, sig, 1.0), 0.0)
    rect = params.shape == "rectangular" or params.thin
    if rect:
        g = 1.0 - theta + theta**2 / 3.0
        Fx = np.where(full, mu * Fz * hat_x, params.C_sigma * sx * g)  # (3.31a), (3.32a)
        Fy = np.where(full, mu * Fz * hat_y, params.C_sigma * sy * g)  # (3.31a), (3.32a)
        Mz = np.where(full, 0.0, -params.C_M_sigma_y * sy * (1.0 - theta) ** 3)  # (3.31b), (3.32b)
        adh = np.clip(1.0 - theta, 0.0, 1.0)  # λad/2a (3.28)
        eqs = _EQ_TRANS_RECT
    else:
        tc = np.clip(theta, 0.0, 1.0)
        Ft, M = _ellipse_translational(params, tc)
        Ft = np.where(full, mu * Fz, Ft)
        M = np.where(full, 0.0, M)
        Fx, Fy, Mz = Ft * hat_x, Ft * hat_y, M * hat_y
        adh = 2.0 / np.pi * (np.arccos(tc) - tc * np.sqrt(1.0 - tc**2))  # ∫ ξS dη / (πab)
        eqs = _EQ_TRANS_ELL
    fields = None
    edges: tuple[Edge, ...] = ()
    if _wants_fields(grid, sx, sy):
        s, th = float(sig), float(theta)
        hx, hy = float(hat_x), float(hat_y)
        xi, xiT, qz = grid.xi, grid.xiT[:, None], _node_pressure(params, grid)
        xs = xiT - 2.0 * a * th  # kσξ = μqz: (3.28) / (3.29)
        if s > 0.0:  # P(a): ξ <= ξS(η) with kσξ <= μqz (2.2a); no adhesion on rows in full sliding
            adhesion = (xs > 0.0) & (xi <= xs) & (params.k * s * xi <= mu * qz)
        else:
            adhesion = np.ones(grid.shape, dtype=bool)
        mag = np.where(adhesion, s * xi, mu * qz / params.k)  # (3.26), (3.27)
        dqz = params.qz_star / a**2 * (xiT - 2.0 * xi)  # ∂qz/∂ξ of (3.9)
        vs = np.where(adhesion, 0.0, np.abs(s - mu / params.k * dqz))  # (3.10) in P(s)
        fields = _fields(grid, params, qz, mag * hx, mag * hy, vs, adhesion)
        edges = outline_edges(params)
        if s > 0.0:
            if rect:
                edges = edges + (_cross_edge(params, "sliding", a - max(2.0 * a * (1.0 - th), 0.0)),)
            else:
                y = params.b * np.cos(np.linspace(np.pi, 0.0, _EDGE_POINTS))
                if th < 1.0:
                    y_star = params.b * math.sqrt(1.0 - th**2)  # (3.30)
                    y = np.unique(np.concatenate([y, [-y_star, y_star]]))
                xl = pressure.leading_edge(params, y)
                x = xl - np.clip(2.0 * (xl - a * th), 0.0, None)  # (3.29)
                edges = edges + (Edge("sliding", np.column_stack([x, y])),)
    lam = 2.0 * a * np.clip(1.0 - theta, 0.0, 1.0)  # λad on the centre line (3.28), (3.29)
    return _result(params, sx, sy, ph, Fx, Fy, Mz, adh, "translational", eqs, grid, fields, edges, lam)


# ------------------------------------------------------ 2b. translational slip beyond the book
def _translational_1d(
    params: TyreParams, sx: np.ndarray, sy: np.ndarray, grid: PatchGrid | None, kind: str
) -> SteadyResult:
    """Pure translational slip on the rectangle (or thin tyre), isotropic tread, for the laws
    the book does not treat (derivations in docs/LAWS.md). ``kind``:

    "uniform" — qz = q0 = Fz/(4ab), Coulomb μ: adhesion u = σξ up to ξS = μq0/(kσ); with
    σu = μFz/(2Cσ): F_t = Cσσ σ̂ for σ <= σu, else F_t = μFz(1 − σu/(2σ)) σ̂ (never μFz: the
    leading bristles always adhere), Mz = −(μFz/(2a)) ξS (a/2 − ξS/6) σy/σ (−aCσσy/3 for σ <= σu).

    "static_kinetic" — parabola (3.9), adhesion up to μs qz, sliding at μk qz: θ = σ/σcr,s with
    σcr,s = 3μsFz/Cσ, ξS = 2a(1 − θ), t = 1 − θ:
    F_t = [Cσσ t² + μk Fz θ²(3 − 2θ)] σ̂, Mz = [Cσ a σ t²(1 − 4t/3) − 3aμkFz t²(1 − t)²] σy/σ
    for θ < 1; F_t = μkFz σ̂, Mz = 0 for θ >= 1. μk = μs gives (3.31).
    """
    if params.shape != "rectangular" and not params.thin:
        raise ValueError(
            f"the {kind} closed form of pure translational slip is derived for the rectangular patch "
            f"(and the thin tyre); shape = {params.shape!r}: use method = 'numerical'"
        )
    _require_isotropic(params, f"translational ({kind})")
    grid = _check_grid(params, grid)
    a, Fz, k, Cs = params.a, params.Fz, params.k, params.C_sigma
    sig = np.hypot(sx, sy)
    with np.errstate(divide="ignore", invalid="ignore"):
        hat_x = np.where(sig > 0.0, sx / np.where(sig > 0.0, sig, 1.0), 0.0)
        hat_y = np.where(sig > 0.0, sy / np.where(sig > 0.0, sig, 1.0), 0.0)
        safe = np.where(sig > 0.0, sig, 1.0)
        if kind == "uniform":
            mu = params.friction.mu
            su = mu * Fz / (2.0 * Cs)
            lin = sig <= su
            xs = np.where(lin, 2.0 * a, 2.0 * a * su / safe)
            Ft = np.where(lin, Cs * sig, mu * Fz * (1.0 - su / (2.0 * safe)))
            M = np.where(lin, -a * Cs * sig / 3.0, -(mu * Fz / (2.0 * a)) * xs * (0.5 * a - xs / 6.0))
            mus = muk = mu
        else:
            mus, muk = params.friction.mu_s, params.friction.mu_k
            th = sig / (3.0 * mus * Fz / Cs)
            full = th >= 1.0
            t = np.clip(1.0 - th, 0.0, 1.0)
            xs = 2.0 * a * t
            Ft = np.where(full, muk * Fz, Cs * sig * t**2 + muk * Fz * th**2 * (3.0 - 2.0 * th))
            M = np.where(
                full,
                0.0,
                Cs * a * sig * t**2 * (1.0 - 4.0 * t / 3.0) - 3.0 * a * muk * Fz * t**2 * (1.0 - t) ** 2,
            )
    Fx, Fy, Mz = Ft * hat_x, Ft * hat_y, M * hat_y
    adh = np.where(sig > 0.0, xs / (2.0 * a), 1.0)
    fields = None
    edges: tuple[Edge, ...] = ()
    if _wants_fields(grid, sx, sy):
        sv, hx, hy, x_s = float(sig), float(hat_x), float(hat_y), float(xs)
        xi, qz = grid.xi, _node_pressure(params, grid)
        adhesion = (xi <= x_s) if sv > 0.0 else np.ones(grid.shape, dtype=bool)
        mag = np.where(adhesion, sv * xi, muk * qz / k)
        dq = np.gradient(qz, axis=-1) / grid.h[:, None]
        vs = np.where(adhesion, 0.0, np.abs(sv - muk / k * dq))
        fields = _fields(grid, params, qz, mag * hx, mag * hy, vs, adhesion)
        edges = outline_edges(params)
        if sv > 0.0:
            edges = edges + (_cross_edge(params, "sliding", a - x_s),)
    eqs = ("2.2a", "2.2b", "2.24a", "2.24b", "3.10", "3.12", "3.26")
    _ = mus
    return _result(params, sx, sy, 0.0 * sx, Fx, Fy, Mz, adh, f"translational_{kind}", eqs, grid, fields,
                   edges, xs)  # fmt: skip


def translational_uniform(
    params: TyreParams, sigma_x: Any, sigma_y: Any, grid: PatchGrid | None = None
) -> SteadyResult:
    """Pure translational slip with the uniform pressure and Coulomb friction (docs/LAWS.md)."""
    sx, sy, _ = _slips(sigma_x, sigma_y, 0.0)
    if params.pressure.name != "uniform" or params.friction.name != "coulomb":
        raise ValueError(_law_reason(params, "translational_uniform"))
    if math.isinf(params.mu):
        return vanishing_sliding(params, sx, sy, 0.0 * sx, grid)
    return _translational_1d(params, sx, sy, grid, "uniform")


def translational_static_kinetic(
    params: TyreParams, sigma_x: Any, sigma_y: Any, grid: PatchGrid | None = None
) -> SteadyResult:
    """Pure translational slip with the parabola (3.9) and static/kinetic friction (docs/LAWS.md)."""
    sx, sy, _ = _slips(sigma_x, sigma_y, 0.0)
    if params.pressure.name != "parabolic" or params.friction.name != "static_kinetic":
        raise ValueError(_law_reason(params, "translational_static_kinetic"))
    return _translational_1d(params, sx, sy, grid, "static_kinetic")


#: the laws each closed form holds for: (pressure laws, friction laws); "any" = every law.
#: vanishing sliding (μ = ∞) does not involve the pressure; the book's forms of Sects. 3.3-3.5
#: integrate the parabola (3.9) with Coulomb's law.
LAWS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "vanishing_sliding": (("any",), ("coulomb",)),
    "translational": (("parabolic",), ("coulomb",)),
    "pure_spin": (("parabolic",), ("coulomb",)),
    "lateral_spin": (("parabolic",), ("coulomb",)),
    "translational_uniform": (("uniform",), ("coulomb",)),
    "translational_static_kinetic": (("parabolic",), ("static_kinetic",)),
}


def holds_for(name: str, params: TyreParams) -> bool:
    """True when the closed form ``name`` holds for the tyre's pressure and friction laws."""
    pl, fl = LAWS[name]
    return ("any" in pl or params.pressure.name in pl) and ("any" in fl or params.friction.name in fl)


def _law_reason(params: TyreParams, name: str | None = None) -> str:
    names = [name] if name else [n for n in LAWS]
    held = "; ".join(f"{n}: pressure {'/'.join(LAWS[n][0])}, friction {'/'.join(LAWS[n][1])}" for n in names)
    return (
        f"no closed form for pressure law {params.pressure.name!r} with friction law "
        f"{params.friction.name!r} here: the closed forms hold for ({held}); use method = 'numerical'"
    )


# ------------------------------------------------------------------------------- 3. pure spin
def _spin_values(params: TyreParams, ph: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fy (N), Mz (N·m), adhesion fraction for pure spin on the thin tyre."""
    mu, Fz, a = params.mu, params.Fz, params.a
    r = np.abs(ph) / params.phi_cr
    sub = r <= 1.0
    sgn = np.sign(ph)
    root = np.sqrt(2.0 / (1.0 + r))  # (ξS2 − a)/a, (3.40)
    Fy = np.where(sub, params.C_phi * ph, mu * Fz * root * sgn)  # (3.36a), (3.43a)
    Mz = np.where(sub, 0.0, 0.375 * mu * Fz * a * (r - 1.0) / (r + 1.0) * sgn)  # (3.36b), (3.43b)
    adh = np.where(sub, 1.0, 0.5 * root)  # (ξS2 − ξA)/2a
    return Fy, Mz, adh


def pure_spin(params: TyreParams, phi: Any, grid: PatchGrid | None = None) -> SteadyResult:
    """Pure spin ϕ (1/m) on the thin tyre, isotropic tread (Sect. 3.4), (3.34)-(3.43).

    Critical spin ϕcr = σcr/a = μFz/Cϕ (3.34), r = |ϕ|/ϕcr. The thin tyre keeps the width 2b, so
    Cϕ = aCσ/3 = (4/3)ka³b is the full (3.15) value; the footnote of Sect. 3.4 ("reduce by 2b")
    refers to stiffnesses per unit width, which give forces per unit width.

    |ϕ| <= ϕcr: full adhesion, uy = ϕ ξ(2a − ξ)/2 (3.35); Fy = Cϕ ϕ = μFz ϕ/ϕcr (3.36a), Mz = 0
    (3.36b).

    |ϕ| > ϕcr: sliding from the leading edge (sliding edge S1, ξ = 0) to the adhesion edge ξA = a,
    uy = (μ/k) qz sgn ϕ (3.37a); adhesion uy = −ϕ(a − ξ)²/2 + ϕcr a² sgn ϕ/2 (3.39) up to the
    second sliding edge ξS2 = a(1 + √(2/(1 + r))) (3.40, PHYSICS.md); sliding uy = −(μ/k) qz sgn ϕ
    beyond (3.37b). Integration (2.24) gives (PHYSICS.md's corrected (3.43)):
        Fy = μFz √(2/(1 + r)) sgn ϕ,   Mz = (3/8) μFz a (r − 1)/(r + 1) sgn ϕ.
    Adhesion fraction (ξS2 − a)/(2a) = √(2/(1 + r))/2; it jumps from 1 to 1/2 at ϕcr, where the
    whole row is at the friction limit with zero sliding speed (Fy, Mz are continuous there).

    Fields: |v̄s| = (|ϕ| − ϕcr)(a − ξ) in the leading sliding zone and (|ϕ| + ϕcr)(ξ − a) in the
    trailing one, from (3.10). Edges (supercritical): "sliding" at x = a and x = a − ξS2,
    "adhesion" at x = 0, each across the width. Needs ``params.thin``; μ = ∞ gives the
    vanishing-sliding law.
    """
    sx, sy, ph = _slips(0.0, 0.0, phi)
    if math.isinf(params.mu):
        return vanishing_sliding(params, sx, sy, ph, grid)
    _require_laws(params, "pure_spin")
    _require_thin(params, "pure_spin")
    _require_isotropic(params, "pure_spin")
    grid = _check_grid(params, grid)
    Fy, Mz, adh = _spin_values(params, ph)
    fields = None
    edges: tuple[Edge, ...] = ()
    if _wants_fields(grid, ph):
        a, phcr = params.a, params.phi_cr
        p = float(ph)
        sg = math.copysign(1.0, p)
        xi, qz = grid.xi, _node_pressure(params, grid)
        edges = outline_edges(params)
        if abs(p) <= phcr:
            uy = 0.5 * p * xi * (2.0 * a - xi)  # (3.35)
            fields = _fields(grid, params, qz, 0.0, uy, 0.0, True)
        else:
            xs2 = a * (1.0 + math.sqrt(2.0 / (1.0 + abs(p) / phcr)))  # (3.40)
            lead = xi < a  # P1(s), (3.37a)
            trail = xi > xs2  # P2(s), (3.37b)
            adhesion = ~lead & ~trail
            slide_u = params.mu * qz / params.k * sg
            uy = np.where(
                lead, slide_u, np.where(trail, -slide_u, -0.5 * p * (a - xi) ** 2 + 0.5 * phcr * a**2 * sg)
            )
            vs = np.where(lead, (abs(p) - phcr) * (a - xi), np.where(trail, (abs(p) + phcr) * (xi - a), 0.0))
            fields = _fields(grid, params, qz, 0.0, uy, vs, adhesion)  # (3.41), (3.42)
            edges = edges + (
                _cross_edge(params, "sliding", a),  # S1: ξ = 0
                _cross_edge(params, "adhesion", 0.0),  # A: ξ = a
                _cross_edge(params, "sliding", a - xs2),  # S2: ξ = ξS2
            )
    return _result(params, sx, sy, ph, 0.0, Fy, Mz, adh, "pure_spin", _EQ_SPIN, grid, fields, edges)


# ---------------------------------------------------------------------- 4. lateral slip + spin
def lateral_spin(params: TyreParams, sigma_y: Any, phi: Any, grid: PatchGrid | None = None) -> SteadyResult:
    """Lateral slip σy with subcritical spin |ϕ| <= ϕcr (1/m) on the thin tyre (Sect. 3.5).

    Equivalent friction μ̃ = μ(1 − (|ϕ|/ϕcr) sgn(σyϕ)) (3.44) and critical slip
    σ̃cr = σcr − a|ϕ| sgn(σyϕ) = a(ϕcr − ϕ sgn σy) (3.45), (3.46). For |σy| < σ̃cr the bristles adhere
    from the leading edge, uy = σy ξ + ϕ ξ(2a − ξ)/2 (3.47), up to ξS = 2a(1 − |σy|/σ̃cr) (3.48) and
    slide beyond with uy = (μ/k) qz sgn σy (3.49), (3.50); for |σy| >= σ̃cr the whole row slides.

    Re-derivation. Write the field as the full-row spin parabola ϕ ξ(2a − ξ)/2 plus a remainder:
    the remainder is σy ξ in adhesion and (μ̃/k) qz sgn σy in sliding, i.e. exactly the pure
    lateral problem of Sect. 3.3 with μ → μ̃ (σcr → σ̃cr). The parabola gives Cϕϕ to Fy and, being
    symmetric about x = 0, nothing to Mz (and the thin tyre has no y-lever term, C_Mϕ = 0). Hence
        Fy = Cσ σy (1 − |σy|/σ̃cr + (σy/σ̃cr)²/3) + Cϕ ϕ    (3.51a, as printed),
        Mz = −C_Mσy σy (1 − |σy|/σ̃cr)³                    (3.51b, as printed),
    and Fy = μFz sgn σy, Mz = 0 for |σy| >= σ̃cr (3.52); this was checked symbolically for both signs
    of σyϕ. So the printed (3.51b) does not miss a spin term in this model: the spin's own
    contribution to Mz vanishes identically; only on a patch of finite width would the lever y add
    a term (C_Mϕϕ = b²Cσϕ/3 in the linear law), and the line model drops it by construction.
    Fy and Mz are continuous at σ̃cr (Fy = μFz there since
    Cσσ̃cr/3 + Cϕϕ sgn σy = Cϕϕcr = μFz), and at σy = 0 they equal pure spin (Cϕϕ, 0).
    Adhesion fraction 1 − |σy|/σ̃cr.

    σy = 0 is pure spin: a scalar σy = 0 delegates to :func:`pure_spin` (any ϕ); in arrays the
    points with σy = 0 take the pure-spin values (also supercritical). Points with σy ≠ 0 and
    |ϕ| > ϕcr have no closed form in the book (Sect. 3.5 refers to Pacejka): ValueError. The
    bound |ϕ| = ϕcr is included (σ̃cr = 0 or 2σcr; the solution stays valid).

    Fields: |v̄s| = |−σy − ϕ(a − ξ) + ϕcr (a − ξ) sgn σy| in sliding (3.10); edge "sliding" at
    x = a − ξS (at the leading edge in full sliding). μ = ∞ gives the vanishing-sliding law.
    """
    sx, sy, ph = _slips(0.0, sigma_y, phi)
    if math.isinf(params.mu):
        return vanishing_sliding(params, sx, sy, ph, grid)
    _require_laws(params, "lateral_spin")
    _require_thin(params, "lateral_spin")
    _require_isotropic(params, "lateral_spin")
    a, mu, Fz, phcr = params.a, params.mu, params.Fz, params.phi_cr
    bad = (sy != 0.0) & (np.abs(ph) > phcr)
    if np.any(bad):
        i = np.flatnonzero(bad.ravel())[0]
        raise ValueError(
            f"no closed form for lateral slip sigma_y = {sy.ravel()[i]:g} with supercritical spin "
            f"|phi| = {abs(ph.ravel()[i]):g} > phi_cr = {phcr:g} 1/m (Sect. 3.5 covers |phi| <= phi_cr): "
            "use method = 'numerical'"
        )
    if np.ndim(sy) == 0 and float(sy) == 0.0:
        return pure_spin(params, ph, grid)
    grid = _check_grid(params, grid)
    sg = np.sign(sy)
    st = a * (phcr - ph * sg)  # σ̃cr (3.45)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(st > 0.0, np.abs(sy) / np.where(st > 0.0, st, 1.0), np.inf)
    partial = np.abs(sy) < st
    tp = np.where(partial, t, 0.0)
    Fy = np.where(  # (3.51a), (3.52a)
        partial, params.C_sigma * sy * (1.0 - tp + tp**2 / 3.0) + params.C_phi * ph, mu * Fz * sg
    )
    Mz = np.where(partial, -params.C_M_sigma_y * sy * (1.0 - tp) ** 3, 0.0)  # (3.51b), (3.52b)
    adh = np.where(partial, 1.0 - tp, 0.0)  # ξS/2a (3.48)
    eqs = _EQ_LATERAL
    zero = sy == 0.0
    if np.any(zero & (np.abs(ph) > phcr)):
        Fs, Ms, As = _spin_values(params, ph)
        Fy, Mz, adh = np.where(zero, Fs, Fy), np.where(zero, Ms, Mz), np.where(zero, As, adh)
        eqs = eqs + tuple(e for e in _EQ_SPIN if e not in eqs)
    fields = None
    edges: tuple[Edge, ...] = ()
    if _wants_fields(grid, sy, ph):
        s, p, g = float(sy), float(ph), float(sg)
        xi, qz = grid.xi, _node_pressure(params, grid)
        xs = 2.0 * a * (1.0 - float(tp)) if bool(partial) else 0.0  # (3.48)
        ua = s * xi + 0.5 * p * xi * (2.0 * a - xi)  # (3.47)
        if bool(partial):  # P(a) = [0, ξS] where |k u| <= μqz (2.2a)
            adhesion = (xi <= xs) & (params.k * np.abs(ua) <= mu * qz)
        else:
            adhesion = np.zeros(grid.shape, dtype=bool)
        uy = np.where(adhesion, ua, mu * qz / params.k * g)  # (3.47), (3.49)
        vs = np.where(adhesion, 0.0, np.abs(-s - p * (a - xi) + phcr * (a - xi) * g))  # (3.10)
        fields = _fields(grid, params, qz, 0.0, uy, vs, adhesion)
        edges = outline_edges(params) + (_cross_edge(params, "sliding", a - xs),)
    return _result(params, sx, sy, ph, 0.0, Fy, Mz, adh, "lateral_spin", eqs, grid, fields, edges)


# ------------------------------------------------------------------------------ 5. dispatcher
def _masks(params: TyreParams, sx: np.ndarray, sy: np.ndarray, ph: np.ndarray) -> dict[str, np.ndarray]:
    """Where each closed form applies exactly, in priority order."""
    iso = params.isotropic
    thin = params.thin
    zero = (sx == 0.0) & (sy == 0.0) & (ph == 0.0)
    return {
        "translational": (ph == 0.0) & iso,
        "pure_spin": (sx == 0.0) & (sy == 0.0) & iso & thin,
        "lateral_spin": (sx == 0.0) & ((np.abs(ph) <= params.phi_cr) | (sy == 0.0)) & iso & thin,
        "vanishing_sliding": zero,  # no slip, no deflection: exact for any tread
    }


def _reason(params: TyreParams, sx: float, sy: float, ph: float) -> str:
    """Why no closed form applies at one point (for the ValueError)."""
    if not params.isotropic:
        return (
            f"no closed form for an anisotropic tread (kx = {params.kx:g}, ky = {params.ky:g} N/m^3) with "
            "limited friction: the sliding direction is not constant (Sect. 3.3, footnote 4); "
            "use method = 'numerical' or mu = inf"
        )
    if not params.thin:
        if params.shape == "rectangular":
            return (
                f"no closed form for phi = {ph} 1/m on a rectangular patch of finite width: "
                "use method = 'numerical' or the thin-tyre model"
            )
        return f"no closed form for phi = {ph} 1/m on an elliptical patch: use method = 'numerical'"
    if sx != 0.0:
        return (
            f"no closed form for longitudinal slip sigma_x = {sx:g} combined with spin phi = {ph:g} 1/m "
            "on the thin tyre (Sects. 3.4-3.5 treat sigma_x = 0 only): use method = 'numerical'"
        )
    return (
        f"no closed form for lateral slip sigma_y = {sy:g} with supercritical spin |phi| = {abs(ph):g} > "
        f"phi_cr = {params.phi_cr:g} 1/m (Sect. 3.5 covers |phi| <= phi_cr): use method = 'numerical'"
    )


def applicable(params: TyreParams, sigma_x: float, sigma_y: float, phi: float) -> str | None:
    """Name of the closed form that solves the scalar slips exactly, or None.

    "vanishing_sliding" if μ = ∞ (or all slips are zero); "translational" if ϕ = 0 and the tread
    is isotropic; "pure_spin" on the isotropic thin tyre with σ = 0; "lateral_spin" on the
    isotropic thin tyre with σx = 0 and |ϕ| <= ϕcr; otherwise None (e.g. spin on a patch of finite
    width, combined σx and spin, an anisotropic tread with limited friction).
    """
    sx, sy, ph = _slips(sigma_x, sigma_y, phi)
    if sx.ndim != 0:
        raise ValueError("applicable() takes scalar slips; closed_form() handles arrays")
    if math.isinf(params.mu):
        return "vanishing_sliding"
    if not params.book_laws:
        if bool((sx == 0.0) & (sy == 0.0) & (ph == 0.0)):
            return "vanishing_sliding"
        name = _beyond_book(params)
        if (
            name is not None
            and bool(ph == 0.0)
            and params.isotropic
            and (params.shape == "rectangular" or params.thin)
        ):
            return name
        return None
    for name, ok in _masks(params, sx, sy, ph).items():
        if bool(ok):
            return name
    return None


def _beyond_book(params: TyreParams) -> str | None:
    """The closed form beyond the book that holds for the tyre's laws, if any."""
    for name in ("translational_uniform", "translational_static_kinetic"):
        if holds_for(name, params):
            return name
    return None


_DISPATCH = {
    "vanishing_sliding": lambda p, sx, sy, ph, g: vanishing_sliding(p, sx, sy, ph, g),
    "translational": lambda p, sx, sy, ph, g: translational(p, sx, sy, g),
    "pure_spin": lambda p, sx, sy, ph, g: pure_spin(p, ph, g),
    "lateral_spin": lambda p, sx, sy, ph, g: lateral_spin(p, sy, ph, g),
}


def closed_form(
    params: TyreParams, sigma_x: Any, sigma_y: Any, phi: Any, grid: PatchGrid | None = None
) -> SteadyResult:
    """The exact closed-form steady state of (σx, σy, ϕ) (scalars or broadcastable arrays).

    One closed form must cover every point (a pure-spin sweep, a translational sweep, a σy sweep at
    constant subcritical ϕ on the thin tyre, which includes σy = 0 and the full-sliding range
    |σy| >= σ̃cr (3.52)); otherwise ValueError says why (use the numerical solver instead). Fields and
    edges are filled for scalar slips with a ``grid``.
    """
    sx, sy, ph = _slips(sigma_x, sigma_y, phi)
    if math.isinf(params.mu):
        return vanishing_sliding(params, sx, sy, ph, grid)
    if not params.book_laws:
        if np.all((sx == 0.0) & (sy == 0.0) & (ph == 0.0)):
            return vanishing_sliding(params, sx, sy, ph, grid)
        name = _beyond_book(params)
        if name is None:
            raise ValueError(_law_reason(params))
        if np.any(ph != 0.0):
            bad = float(ph.ravel()[np.flatnonzero(ph.ravel())[0]])
            raise ValueError(
                f"{name}: no closed form with spin (phi = {bad:g} 1/m) for pressure law "
                f"{params.pressure.name!r} with friction law {params.friction.name!r}: "
                "use method = 'numerical'"
            )
        return translational_uniform(params, sx, sy, grid) if name == "translational_uniform" else \
            translational_static_kinetic(params, sx, sy, grid)  # fmt: skip
    masks = _masks(params, sx, sy, ph)
    for name, ok in masks.items():
        if np.all(ok):
            return _DISPATCH[name](params, sx, sy, ph, grid)
    covered = np.zeros(sx.shape, dtype=bool)
    for ok in masks.values():
        covered |= ok
    if not np.all(covered):
        i = np.flatnonzero(~covered.ravel())[0]
        msg = _reason(params, float(sx.ravel()[i]), float(sy.ravel()[i]), float(ph.ravel()[i]))
        if sx.ndim:
            msg += f" (point {i} of the batch)"
        raise ValueError(msg)
    kinds = sorted({next(n for n, ok in masks.items() if ok.ravel()[j]) for j in range(sx.size)})
    raise ValueError(
        f"no single closed form covers all points of the batch (it mixes {', '.join(kinds)}): "
        "split the sweep or use method = 'numerical'"
    )
