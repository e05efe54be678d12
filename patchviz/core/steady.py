"""General numerical steady-state solver of the classic brush theory (book Sects. 2.1-2.5, 3.2).

Each row η of the patch is marched from the leading edge ξ = 0 (where u_t = 0, BC (3.12)/(2.18))
to the trailing edge ξT(η) on the grid of :mod:`patchviz.core.grid`. One step has two parts:

1. the adhesion update of (3.11), integrated exactly over the cell (its right-hand side is linear
   in ξ):  u_trial = u_i + ∫ (σ + Aϕ (xL − ξ, η)ᵀ) dξ, i.e.
   Δux = (σx − ϕη) h,   Δuy = σy h + ϕ h (xL − (ξi + ξi+1)/2);
2. the friction limit (2.2a)/(2.2b) with the sliding direction (2.3) and (3.19), applied as the
   exact return mapping of the Coulomb flow rule: if |K_t u_trial| <= μ qz the bristle adheres,
   otherwise u = u_trial + h v̄s with K_t u = −μ qz v̄s/|v̄s|, i.e. u = (I + λK_t)⁻¹ u_trial with
   λ >= 0 fixing |K_t u| = μ qz (radial return for an isotropic tread, a scalar Newton solve for
   an anisotropic one). This is the implicit Euler step of the sliding flow: exact while the
   sliding direction is fixed, first order when it rotates (spin, anisotropic tread). There, a
   sliding node whose predecessor slid is the same return mapping applied to the BDF2 trial
   (4u_i − u_(i−1))/3 + (2h/3) r_(i+1) = t_(i+1) + (u_i − t_i)/3, t the one-step trial
   (:func:`patchviz.core.laws.friction.compiled.bdf2_trial`), second order and L-stable
   (docs/NUMERICS.md); the adhesion test keeps the one-step trial.

Sliding therefore starts and stops by itself, and re-adhesion (the adhesion edges of pure spin,
Sect. 3.4) comes out without being imposed. Forces and moment follow from (2.5) and (2.24) with
the trapezoid rule along ξ and the midpoint rule across η.

The march is compiled with numba (one kernel for fields, the same kernel without storage for
batches), vectorised over rows and over batches of slip points: a whole Gough curve is one call.
"""

from __future__ import annotations

import math

import numpy as np

from .grid import PatchGrid, make_grid
from .laws import DEFAULT_VR
from .laws.friction.compiled import (  # noqa: F401
    VELOCITY,
    aniso_return_lambda,
    bdf2_trial,
    return_map,
    return_map2_s,
    return_map_s,
    unpack,
)
from .params import TyreParams
from .result import (
    Edge,
    Fields,
    SteadyResult,
    adhesion_fraction_from_excess,
    edges_from_excess,
    outline_edges,
)

try:  # numba is a runtime dependency; the guard only keeps import errors readable
    from numba import njit
except ImportError as exc:  # pragma: no cover
    raise ImportError("patchviz needs numba for its steady-state solver: pip install numba") from exc

EQUATIONS = ("2.2a", "2.2b", "2.3", "2.5", "2.24a", "2.24b", "3.10", "3.11", "3.12", "3.19")


@njit(cache=True, fastmath=False, nogil=True)
def _march(
    sx, sy, ph, kx, ky, fkind, fp, tol, xL, eta, h, width, qz, store, ux_o, uy_o, vs_o, ex_o, cx_o, cy_o,
    out, row_o, order2,
):  # fmt: skip  # pragma: no cover
    """Kernel: sx, sy, ph (B,); xL, eta, h, width (R,); qz (R, N+1) the node pressure (the bound of
    the friction law); (fkind, fp) the friction law's compiled face
    (:func:`patchviz.core.laws.friction.compiled.return_map`); out (B, 4) = Fx, Fy, Mz, A_adh;
    row_o (B, R) = adhesion length of each row (m). ``order2``: the second-order friction step
    (BDF2, :func:`patchviz.core.laws.friction.compiled.bdf2_trial`) at the sliding nodes whose
    predecessor slid, while the sliding direction can rotate (spin or an anisotropic tread);
    False keeps the plain first-order return mapping everywhere (for convergence studies).

    When ``store`` the node fields go to ux_o, uy_o, vs_o, ex_o, cx_o, cy_o (B, R, N+1) (ex =
    trial excess |K u_trial| − (limit of adhesion) − tol, <= 0 in adhesion; ``tol`` absorbs
    round-off where qz = 0; (cx, cy) = u − u_trial, the return correction that the next BDF2
    step reads, e.g. a transient started from this steady state).
    """
    nb = sx.shape[0]
    nr = qz.shape[0]
    nn = qz.shape[1]
    f0, f1, f2, f3, f4 = unpack(fp)
    iso = kx == ky
    for b in range(nb):
        fx = 0.0
        fy = 0.0
        mz = 0.0
        aad = 0.0
        sxb = sx[b]
        syb = sy[b]
        phb = ph[b]
        # the sliding direction can rotate (the speed-dependent law keeps the plain step: its
        # steady march does not converge under refinement with either, docs/NUMERICS.md)
        rot = order2 and fkind != VELOCITY and (phb != 0.0 or not iso)
        for j in range(nr):
            hj = h[j]
            wj = width[j]
            xl = xL[j]
            et = eta[j]
            dux = (sxb - phb * et) * hj  # (3.11) x-component, exact over the cell
            ux = 0.0
            uy = 0.0
            cx = 0.0  # return correction u − t of the previous node (0 in adhesion)
            cy = 0.0
            e_prev = 0.0
            if store:
                ux_o[b, j, 0] = 0.0
                uy_o[b, j, 0] = 0.0
                vs_o[b, j, 0] = 0.0
                ex_o[b, j, 0] = 0.0
                cx_o[b, j, 0] = 0.0
                cy_o[b, j, 0] = 0.0
            # trapezoid sums along the row (the node at ξ = 0 has u = 0): Σ u, Σ x uy, then
            # −½ × the last node; the cells split at a sliding edge add their difference
            sux = 0.0
            suy = 0.0
            sxy = 0.0
            dfx = 0.0  # split cells: their share − the plain trapezoid, stress units
            dfy = 0.0
            dmz = 0.0
            radh = 0.0
            sl = False
            x = xl
            for i in range(1, nn):
                xim = (i - 0.5) * hj
                px = ux
                py = uy
                tx = ux + dux
                ty = uy + syb * hj + phb * hj * (xl - xim)  # (3.11) y-component
                # adhesion (2.2a) or sliding (2.2b) by the friction law's return mapping; where
                # the previous node slid and the direction can rotate, a sliding node is the
                # return mapping of the BDF2 trial (second order, docs/NUMERICS.md)
                ux, uy, e, sl, _, _, _, _ = return_map2_s(
                    fkind, f0, f1, f2, f3, f4, tx, ty, cx, cy, qz[j, i], kx, ky, hj, tol, sl, False, rot
                )
                vs = 0.0
                if store and sl:  # |v̄s| (3.10) of the step taken
                    if rot and (cx != 0.0 or cy != 0.0):
                        bx, by, hb = bdf2_trial(tx, ty, cx, cy, hj)
                        vs = math.sqrt((ux - bx) ** 2 + (uy - by) ** 2) / hb
                    else:
                        vs = math.sqrt((ux - tx) ** 2 + (uy - ty) ** 2) / hj
                cx = ux - tx
                cy = uy - ty
                # cell quadrature: trapezoid, split at the sliding edge (2.22) when one lies in
                # the cell (the integrand has a kink there); adhesion share by linear
                # interpolation of the excess
                a0 = e_prev <= 0.0
                a1 = e <= 0.0
                xp = x
                x = xl - i * hj
                sux += ux
                suy += uy
                sxy += x * uy  # (2.24b) on the undeformed configuration: Σ (x qy − η qx)
                if a0 and not a1:
                    t = e_prev / (e_prev - e)
                    radh += t
                    qx = kx * ux
                    qy = ky * uy
                    pqx = kx * px
                    pqy = ky * py
                    mq = x * qy - et * qx
                    pm = xp * pqy - et * pqx
                    kqx = pqx + t * (kx * tx - pqx)
                    kqy = pqy + t * (ky * ty - pqy)
                    km = (xp - t * hj) * kqy - et * kqx
                    dfx += 0.5 * (kqx - (1.0 - t) * pqx - t * qx)
                    dfy += 0.5 * (kqy - (1.0 - t) * pqy - t * qy)
                    dmz += 0.5 * (km - (1.0 - t) * pm - t * mq)
                elif a0:
                    radh += 1.0
                elif a1:
                    radh += 1.0 - e_prev / (e_prev - e)
                e_prev = e
                if store:
                    ux_o[b, j, i] = ux
                    uy_o[b, j, i] = uy
                    vs_o[b, j, i] = vs
                    ex_o[b, j, i] = e
                    cx_o[b, j, i] = cx
                    cy_o[b, j, i] = cy
            tux = sux - 0.5 * ux  # trapezoid sums of ux, uy, x uy
            tuy = suy - 0.5 * uy
            rfx = kx * tux + dfx
            rfy = ky * tuy + dfy
            rmz = ky * (sxy - 0.5 * x * uy) - et * kx * tux + dmz
            aw = hj * wj
            row_o[b, j] = radh * hj
            fx += rfx * aw
            fy += rfy * aw
            mz += rmz * aw
            aad += radh * aw
        out[b, 0] = fx
        out[b, 1] = fy
        out[b, 2] = mz
        out[b, 3] = aad


def adhesion_tolerance(params: TyreParams) -> float:
    """Stress tolerance (Pa) of the adhesion test |K u_trial| <= μs qz: 1e-10 μs qz_peak (qz* for
    the parabola; 0 for μ = ∞).

    Without it round-off makes the bristle at the trailing edge (qz = 0, u = 0 exactly in
    theory) count as sliding.
    """
    mu = params.friction.mu_static
    return 0.0 if math.isinf(mu) else 1e-10 * mu * params.qz_peak


def friction_face(params: TyreParams, Vr: float | None = None) -> tuple[int, np.ndarray]:
    """(kind, p) of the tyre's friction law for the compiled kernels; ``Vr`` (m/s, > 0) is the
    rolling speed a speed-dependent law needs (default :data:`patchviz.core.laws.DEFAULT_VR`)."""
    law = params.friction
    v = DEFAULT_VR if Vr is None else float(Vr)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"slip.Vr = {Vr!r} m/s is out of range; valid range: > 0 and finite (m/s)")
    if law.SPEED and not law.is_coulomb and not params.isotropic:
        raise ValueError(
            f"tyre.friction.law = {law.name!r} with kx = {params.kx:g} != ky = {params.ky:g}: the "
            "speed-dependent "
            "return mapping is implemented for an isotropic tread; valid: kx = ky (or tyre.k)"
        )
    kind, p = law.compiled(v)
    return int(kind), np.ascontiguousarray(p, dtype=float)


def _as_batch(*vals: object) -> tuple[tuple[int, ...], list[np.ndarray]]:
    if all(type(v) is float or type(v) is int for v in vals):  # one point (a frame): no broadcasting
        for name, v in zip(("sigma_x", "sigma_y", "phi"), vals):
            if not math.isfinite(v):
                raise ValueError(f"{name} = {v!r} is not finite; valid range: finite real numbers")
        return (), [np.array([float(v)]) for v in vals]
    arrs = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in vals])
    shape = arrs[0].shape
    flat = [np.ascontiguousarray(a.reshape(-1)) for a in arrs]
    for name, a in zip(("sigma_x", "sigma_y", "phi"), flat):
        if not np.all(np.isfinite(a)):
            bad = a[~np.isfinite(a)][0]
            raise ValueError(f"{name} = {bad!r} is not finite; valid range: finite real numbers")
    return shape, flat


def march(
    params: TyreParams,
    sigma_x: object,
    sigma_y: object,
    phi: object,
    grid: PatchGrid,
    store: bool = False,
    Vr: float | None = None,
    second_order: bool = True,
) -> dict[str, np.ndarray]:
    """Run the compiled march; returns raw arrays (forces (B,), and node fields when ``store``).
    ``Vr`` (m/s): rolling speed, read by speed-dependent friction laws only. ``second_order``
    (default) uses the second-order (BDF2) friction step where the sliding direction can rotate;
    False the plain return mapping everywhere (first order with spin; for convergence studies)."""
    shape, (sx, sy, ph) = _as_batch(sigma_x, sigma_y, phi)
    nb = sx.size
    out = np.zeros((nb, 4))
    rows = np.zeros((nb, grid.n_eta))
    if store:
        fshape = (nb,) + grid.shape
        ux, uy, vs, ex, cx, cy = (np.empty(fshape) for _ in range(6))
    else:
        ux = uy = vs = ex = cx = cy = np.empty((1, 1, 1))
    fkind, fp = friction_face(params, Vr)
    _march(
        sx, sy, ph, float(params.kx), float(params.ky), fkind, fp, adhesion_tolerance(params),
        np.ascontiguousarray(grid.xL), np.ascontiguousarray(grid.eta), np.ascontiguousarray(grid.h),
        np.ascontiguousarray(grid.width), np.ascontiguousarray(grid.qz_march), store,
        ux, uy, vs, ex, cx, cy, out, rows, bool(second_order),
    )  # fmt: skip
    res = {
        "shape": np.array(shape, dtype=int),
        "Fx": out[:, 0].reshape(shape),
        "Fy": out[:, 1].reshape(shape),
        "Mz": out[:, 2].reshape(shape),
        "adhesion_area": out[:, 3].reshape(shape),
        "row_adhesion": rows.reshape(shape + (grid.n_eta,)),
    }
    if store:
        res.update(ux=ux.reshape(shape + grid.shape), uy=uy.reshape(shape + grid.shape),
                   vs=vs.reshape(shape + grid.shape), excess=ex.reshape(shape + grid.shape),
                   cx=cx.reshape(shape + grid.shape), cy=cy.reshape(shape + grid.shape))  # fmt: skip
    return res


def solve_numerical(
    params: TyreParams,
    sigma_x: object = 0.0,
    sigma_y: object = 0.0,
    phi: object = 0.0,
    grid: PatchGrid | None = None,
    n_xi: int = 100,
    n_eta: int = 40,
    fields: bool | None = None,
    richardson: bool = False,
    Vr: float | None = None,
) -> SteadyResult:
    """Solve the steady state numerically for scalar or array slips (σx, σy, ϕ).

    Parameters are SI: slips dimensionless, ϕ in 1/m. ``fields`` (default: True for a single
    point) stores the node fields and edges. ``richardson`` combines the grid with one of half
    the cells per row, F = (4F_h − F_2h)/3 (the march is second order, docs/NUMERICS.md), which
    removes most of the remaining error in ξ; it affects forces only (the fields are the fine
    grid's), and costs about 1.5 marches.
    ``Vr`` (m/s) is the rolling speed (speed-dependent friction laws only).
    Returns a :class:`SteadyResult` with method "numerical".
    """
    if grid is None:
        grid = make_grid(params, n_xi, n_eta)
    shape = np.broadcast(np.asarray(sigma_x), np.asarray(sigma_y), np.asarray(phi)).shape
    if fields is None:
        fields = shape == ()
    r = march(params, sigma_x, sigma_y, phi, grid, store=fields, Vr=Vr)
    Fx, Fy, Mz = r["Fx"], r["Fy"], r["Mz"]
    if richardson:
        coarse = make_grid(params, max(2, grid.n_xi // 2), grid.n_eta)
        rc = march(params, sigma_x, sigma_y, phi, coarse, store=False, Vr=Vr)
        r2 = (grid.n_xi / coarse.n_xi) ** 2
        Fx, Fy, Mz = (
            (r2 * f - fc) / (r2 - 1.0) for f, fc in ((Fx, rc["Fx"]), (Fy, rc["Fy"]), (Mz, rc["Mz"]))
        )
    row_area = float((grid.xiT * grid.width).sum())
    fld = None
    edges: tuple[Edge, ...] = tuple(outline_edges(params))
    if fields:
        ux, uy = r["ux"], r["uy"]
        ex = r["excess"]
        adh = ex <= 0.0
        bshape = ux.shape

        def node(a: np.ndarray) -> np.ndarray:
            return a if a.shape == bshape else np.broadcast_to(a, bshape)

        fld = Fields(
            xi=node(grid.xi), eta=node(grid.y), x=node(grid.x), y=node(grid.y), qz=node(grid.qz_march),
            ux=ux, uy=uy, qx=params.kx * ux, qy=params.ky * uy, vs=r["vs"], adhesion=adh,
        )  # fmt: skip
        if shape == ():
            edges = edges + tuple(edges_from_excess(grid, ex))
            adh_frac = adhesion_fraction_from_excess(grid, ex)
        else:
            adh_frac = r["adhesion_area"] / row_area
    else:
        adh_frac = r["adhesion_area"] / row_area
    sxa, sya, pha = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (sigma_x, sigma_y, phi)))
    return SteadyResult(
        params=params, sigma_x=sxa, sigma_y=sya, phi=pha,
        Fx=np.asarray(Fx), Fy=np.asarray(Fy), Mz=np.asarray(Mz),
        adhesion_fraction=np.asarray(adh_frac, dtype=float),
        method="numerical", model="march-richardson" if richardson else "march",
        equations=EQUATIONS, grid=grid, fields=fld, edges=edges,
        centre_adhesion_length=r["row_adhesion"][..., int(np.argmin(np.abs(grid.eta)))],
    )  # fmt: skip
