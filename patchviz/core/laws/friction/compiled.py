"""The compiled face of the friction laws: one numba function :func:`return_map` reads an integer
kind and a float parameter array ``p`` and applies the law to one bristle.

Given the trial deflection u_t = (tx, ty) (m, the adhesion update of the step), the pressure q
(Pa), the tread stiffness K = diag(kx, ky) (N/m³), the step length h (m), the adhesion tolerance
``tol`` (Pa) and whether the bristle slid at its previous step (``sl_prev``), it returns

    (ux, uy, e, sliding, Txx, Txy, Tyx, Tyy)

u the deflection after the friction step, e the trial excess |K u_t| − (limit) − tol (<= 0 in
adhesion (2.2a)), and, with ``jac``, the tangent T = ∂u/∂u_t that the compliant-carcass Newton of
:mod:`patchviz.core.transient` needs (identity in adhesion).

Sliding (2.2b) with the direction (2.3) is the exact return mapping u = (I + λK)⁻¹ u_t with
λ >= 0 fixing |K u| = L (radial return for an isotropic tread; a scalar Newton solve for λ
otherwise, :func:`aniso_return_lambda`). The laws differ in the limit of adhesion and in L:

* COULOMB 0, p = [μ]: adhesion while |K u_t| <= μq, L = μq (μ = ∞: always adhesion).
* STATIC_KINETIC 1, p = [μs, μk]: an adhering bristle breaks away when |K u_t| > μs q, a sliding
  one keeps sliding while |K u_t| > μk q; L = μk q.
* VELOCITY 2, p = [μs, μk, v_S, δ, Vr]: L = q μ(w) with w = Vr|u − u_t|/h the sliding speed (m/s)
  and μ(w) = μk + (μs − μk) exp(−(w/v_S)^δ). For an isotropic tread |u − u_t| = (|K u_t| − L)/k,
  so w solves the scalar equation G(w) = A − c w − μ(w) = 0 with A = |K u_t|/q, c = kh/(q Vr).
  The root taken is the largest (where G falls through zero, |μ′(w)| < c: the root that is
  stable under the march along ξ; the unique root when G is concave, e.g. δ <= 1): the
  monotone map w ← (A − μ(w))/c from w = A/c decreases to it without passing it, accelerated by
  Newton steps that stay above it (:func:`_sliding_speed`). An adhering bristle breaks away when
  A > μs; a sliding one keeps sliding while A > μk and a root exists, and re-adheres otherwise.
  Isotropic tread only (checked in Python).
"""

from __future__ import annotations

import math

from numba import njit

COULOMB, STATIC_KINETIC, VELOCITY = 0, 1, 2
_THIRD = 1.0 / 3.0  # a product, not a division, in the hot loops


@njit(cache=True, nogil=True)
def aniso_return_lambda(tx, ty, kx, ky, lim):  # pragma: no cover
    """λ >= 0 with |K (I + λK)⁻¹ u_trial| = lim: the exact return mapping (2.2b)/(2.3) for an
    anisotropic tread K = diag(kx, ky). Newton on F(λ) = 1/|K u(λ)| − 1/lim, which is linear
    in λ for an isotropic tread and nearly so otherwise."""
    lam = 0.0
    for _ in range(60):
        dx = 1.0 + lam * kx
        dy = 1.0 + lam * ky
        gx = kx * tx / dx
        gy = ky * ty / dy
        r = math.sqrt(gx * gx + gy * gy)
        dr = -(gx * gx * kx / dx + gy * gy * ky / dy) / r
        step = (1.0 / r - 1.0 / lim) / (-dr / (r * r))
        lam -= step
        if abs(step) <= 1e-14 * abs(lam):
            break
    return lam


@njit(cache=True, nogil=True, inline="always")
def _project(tx, ty, qn, lim, kx, ky, jac):  # pragma: no cover
    """Return mapping onto |K u| = lim (> 0 or 0) with its tangent (Coulomb: lim fixed)."""
    if lim <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if kx == ky:
        fr = lim / qn
        ux = tx * fr
        uy = ty * fr
        if jac:
            nx_ = kx * tx / qn
            ny_ = ky * ty / qn
            return ux, uy, fr * (1.0 - nx_ * nx_), -fr * nx_ * ny_, -fr * nx_ * ny_, fr * (1.0 - ny_ * ny_)
        return ux, uy, 1.0, 0.0, 0.0, 1.0
    lam = aniso_return_lambda(tx, ty, kx, ky, lim)
    mx = 1.0 / (1.0 + lam * kx)
    my = 1.0 / (1.0 + lam * ky)
    ux = tx * mx
    uy = ty * my
    if jac:
        # tangent of u = (I + λK)⁻¹ u_t on |K u| = lim: M − (MKu) wᵀ/((Ku)ᵀw), w = KMKu
        wx = kx * mx * kx * ux
        wy = ky * my * ky * uy
        den = kx * ux * wx + ky * uy * wy
        ax = mx * kx * ux
        ay = my * ky * uy
        return ux, uy, mx - ax * wx / den, -ax * wy / den, -ay * wx / den, my - ay * wy / den
    return ux, uy, 1.0, 0.0, 0.0, 1.0


@njit(cache=True, nogil=True)
def stribeck(p, w):  # pragma: no cover
    """μ(w) of the VELOCITY law (p = [μs, μk, v_S, δ, Vr]) at the sliding speed w >= 0 (m/s)."""
    return _stribeck(p[0], p[1], p[2], p[3], w)[0]


@njit(cache=True, nogil=True)
def _stribeck(mus, muk, vS, dl, w):  # pragma: no cover
    """(μ(w), dμ/dw) of the VELOCITY law."""
    if w <= 0.0 or vS == math.inf or mus == muk:
        return mus if w <= 0.0 or vS == math.inf else muk, 0.0
    z = w / vS if dl == 1.0 else (w / vS) ** dl
    ex = (mus - muk) * math.exp(-z)
    return muk + ex, -ex * dl * z / w


@njit(cache=True, nogil=True)
def _sliding_speed(mus, muk, vS, dl, A, c):  # pragma: no cover
    """(w, μ(w), μ′(w)) at the largest root w > 0 of G(w) = A − c w − μ(w); w = −1 if there is
    none.

    Since μ >= μk, the root lies below w0 = (A − μk)/c (G(w0) <= 0). The map
    T(w) = (A − μ(w))/c = w + G(w)/c is increasing, so from w0 its iterates decrease to the
    largest fixed point without passing it. A Newton step (which goes further than T where
    G′ < 0, and never passes the root when G is concave) replaces it; if it does pass it (G > 0),
    the iteration falls back to the last T iterate and continues with T only. w <= 0: no root."""
    mk = mus if vS == math.inf else muk
    w = (A - mk) / c
    if w <= 0.0:
        return -1.0, 0.0, 0.0
    eps = 8e-16 * (A + mus)
    safe = w
    newton = True
    mu = mk
    dmu = 0.0
    for _ in range(200):
        mu, dmu = _stribeck(mus, muk, vS, dl, w)
        g = A - c * w - mu
        if abs(g) <= eps:
            return w, mu, dmu
        if g > 0.0:  # a Newton step passed the root: back to the last safe iterate
            w = safe
            newton = False
            continue
        t = w + g / c  # T(w): root <= t < w
        if t <= 0.0:
            return -1.0, 0.0, 0.0
        safe = t
        dg = -c - dmu
        nw = w - g / dg if (newton and dg < 0.0) else t
        if nw <= 0.0:
            nw = t
        if abs(nw - w) <= 1e-15 * w:
            mu, dmu = _stribeck(mus, muk, vS, dl, nw)
            return nw, mu, dmu
        w = nw
    return w, mu, dmu


@njit(cache=True, nogil=True)
def return_map(kind, p, tx, ty, q, kx, ky, h, tol, sl_prev, jac):  # pragma: no cover
    """(ux, uy, excess, sliding, Txx, Txy, Tyx, Tyy) of the law (kind, p); see the module.
    The kernels unpack p once (:func:`unpack`) and call :func:`return_map_s`."""
    p0, p1, p2, p3, p4 = unpack(p)
    return return_map_s(kind, p0, p1, p2, p3, p4, tx, ty, q, kx, ky, h, tol, sl_prev, jac)


@njit(cache=True, nogil=True)
def unpack(p):  # pragma: no cover
    """The parameter array as five scalars (missing entries 0)."""
    n = p.shape[0]
    return (p[0], p[1] if n > 1 else 0.0, p[2] if n > 2 else 0.0, p[3] if n > 3 else 0.0,
            p[4] if n > 4 else 0.0)  # fmt: skip


@njit(cache=True, nogil=True)
def return_map_s(kind, p0, p1, p2, p3, p4, tx, ty, q, kx, ky, h, tol, sl_prev, jac):  # pragma: no cover
    """:func:`return_map` with the parameters as scalars (no array crosses the call)."""
    if kind != VELOCITY:
        return _rate_independent(kind, p0, p1, tx, ty, tx, ty, False, q, kx, ky, tol, sl_prev, jac)
    return _velocity(p0, p1, p2, p3, p4, tx, ty, q, kx, ky, h, tol, sl_prev, jac)


@njit(cache=True, nogil=True, inline="always")
def _rate_independent(kind, p0, p1, tx, ty, bx, by, use_b, q, kx, ky, tol, sl_prev, jac):  # pragma: no cover
    """COULOMB and STATIC_KINETIC: the adhesion test (2.2a) on the one-step trial t, then the
    return mapping onto |K u| = L of t, or of the BDF2 trial b when ``use_b`` and b lies
    outside the bound (:func:`return_map2_s`)."""
    qtx = kx * tx
    qty = ky * ty
    qn = math.sqrt(qtx * qtx + qty * qty)
    if kind == COULOMB:
        lim = math.inf if p0 == math.inf else p0 * q
        L = lim
    else:
        lim = (p1 if sl_prev else p0) * q
        L = p1 * q
    e = qn - lim - tol
    if e <= 0.0:
        return tx, ty, e, False, 1.0, 0.0, 0.0, 1.0
    if use_b:
        gx = kx * bx
        gy = ky * by
        bn = math.sqrt(gx * gx + gy * gy)
        if bn > L:  # else the step holds a re-adhesion point: the plain step
            ux, uy, a, b, c, d = _project(bx, by, bn, L, kx, ky, jac)
            return ux, uy, e, True, a, b, c, d
    ux, uy, a, b, c, d = _project(tx, ty, qn, L, kx, ky, jac)
    return ux, uy, e, True, a, b, c, d


@njit(cache=True, nogil=True, inline="always")
def _velocity(p0, p1, p2, p3, p4, tx, ty, q, kx, ky, h, tol, sl_prev, jac):  # pragma: no cover
    """VELOCITY (isotropic tread): p = μs, μk, v_S, δ, Vr; see the module."""
    qtx = kx * tx
    qty = ky * ty
    qn = math.sqrt(qtx * qtx + qty * qty)
    mu_k = p0 if p2 == math.inf else p1
    lim = (mu_k if sl_prev else p0) * q
    e = qn - lim - tol
    if e <= 0.0 or q <= 0.0:
        if q <= 0.0 and e > 0.0:
            return 0.0, 0.0, e, True, 0.0, 0.0, 0.0, 0.0
        return tx, ty, e, False, 1.0, 0.0, 0.0, 1.0
    ux, uy, ok, a, b, cc, d = _velocity_slide(p0, p1, p2, p3, p4, tx, ty, qtx, qty, qn, q, kx, ky, h, jac)
    if not ok:  # no sliding solution: the bristle re-adheres
        return tx, ty, -0.0, False, 1.0, 0.0, 0.0, 1.0
    return ux, uy, e, True, a, b, cc, d


@njit(cache=True, nogil=True, inline="always")
def _velocity_slide(p0, p1, p2, p3, p4, tx, ty, qtx, qty, qn, q, kx, ky, h, jac):  # pragma: no cover
    """The sliding branch of VELOCITY, whatever the adhesion test says: (ux, uy, ok, T) with
    ok False where G(w) = 0 has no root (the bristle cannot slide)."""
    A = qn / q
    c = kx * h / (q * p4)
    w, mu, dmu = _sliding_speed(p0, p1, p2, p3, A, c)
    if w < 0.0:
        return tx, ty, False, 1.0, 0.0, 0.0, 1.0
    L = q * mu
    ux, uy, a, b, cc, d = _project(tx, ty, qn, L, kx, ky, jac)
    if jac:
        g = q * dmu * p4 / h  # dL/dr = g k/(k + g), r = |u_t|
        den = kx + g
        dl = g * kx / den if den != 0.0 else 0.0
        nx_ = qtx / qn
        ny_ = qty / qn
        s = dl / kx
        a += s * nx_ * nx_
        b += s * nx_ * ny_
        cc += s * nx_ * ny_
        d += s * ny_ * ny_
    return ux, uy, True, a, b, cc, d


@njit(cache=True, nogil=True, inline="always")
def slide_map2_s(kind, p0, p1, p2, p3, p4, tx, ty, cx, cy, q, kx, ky, h, jac, bdf):  # pragma: no cover
    """The sliding branch of :func:`return_map2_s` whatever the adhesion test (2.2a) says: the
    return mapping onto the sliding bound L (μq for COULOMB, μk q for STATIC_KINETIC, μ(w) q for
    VELOCITY), with the same BDF2 rule. Returns (ux, uy, ok, Txx, Txy, Tyx, Tyy); ok is False
    where the bristle cannot slide (VELOCITY without a root of G, see :func:`_sliding_speed`).

    The compliant-carcass Newton of :mod:`patchviz.core.transient` holds each bristle's state
    fixed during the iterations of a step (an active set) and needs this branch for a bristle
    held sliding whose trial lies inside the adhesion limit."""
    qtx = kx * tx
    qty = ky * ty
    qn = math.sqrt(qtx * qtx + qty * qty)
    if kind == VELOCITY:
        if q <= 0.0:
            return 0.0, 0.0, True, 0.0, 0.0, 0.0, 0.0
        if qn <= 0.0:
            return tx, ty, False, 1.0, 0.0, 0.0, 1.0
        return _velocity_slide(p0, p1, p2, p3, p4, tx, ty, qtx, qty, qn, q, kx, ky, h, jac)
    L = (p0 if kind == COULOMB else p1) * q
    if bdf and (cx != 0.0 or cy != 0.0):
        bx, by, _ = bdf2_trial(tx, ty, cx, cy, h)
        gx = kx * bx
        gy = ky * by
        bn = math.sqrt(gx * gx + gy * gy)
        if bn > L:
            ux, uy, a, b, c, d = _project(bx, by, bn, L, kx, ky, jac)
            return ux, uy, True, a, b, c, d
    if qn <= 0.0:
        return tx, ty, False, 1.0, 0.0, 0.0, 1.0
    ux, uy, a, b, c, d = _project(tx, ty, qn, L, kx, ky, jac)
    return ux, uy, True, a, b, c, d


@njit(cache=True, nogil=True, inline="always")
def bdf2_trial(tx, ty, cx, cy, h):  # pragma: no cover
    """Trial deflection (m) and step length (m) of the second-order friction step
    (docs/NUMERICS.md): ``(tx + cx/3, ty + cy/3, 2h/3)``.

    The return mapping of :func:`return_map` applied to the one-step trial t_(i+1) = u_i + I_i
    (I_i = ∫ r dξ over the step, r the rigid slip velocity) is the implicit Euler step of the
    sliding flow u′ = r + v̄s, K u = −L v̄s/|v̄s| (2.2b)/(2.3): exact while the sliding direction
    is fixed, first order when it rotates (spin, anisotropy). The two-step backward
    differentiation formula BDF2, 3u_(i+1) − 4u_i + u_(i−1) = 2h (r_(i+1) + v̄s_(i+1)), keeps the
    closest-point structure: u_(i+1) = (I + λK)⁻¹ t_B with

        t_B = (4u_i − u_(i−1))/3 + (2h/3) r_(i+1) = t_(i+1) + (u_i − t_i)/3,

    the second form for r linear along the step (2h r_(i+1)/3 = I_i − I_(i−1)/3), which holds on
    the steady rows (3.11) and is used everywhere: it needs only the previous step's return
    correction c = u_i − t_i (0 after an adhering step, where t_B is the exact one-step trial).
    h_eff = 2h/3 is the step of the sliding speed |v̄s| = |u − t_B|/h_eff. Second order and
    L-stable (no oscillation where the bound falls to zero); one return mapping per step.

    (tx, ty): the one-step trial (m); (cx, cy): the previous step's correction (m); h: the step
    (m)."""
    return tx + cx * _THIRD, ty + cy * _THIRD, h * (2.0 / 3.0)


@njit(cache=True, nogil=True, inline="always")
def return_map2_s(
    kind, p0, p1, p2, p3, p4, tx, ty, cx, cy, q, kx, ky, h, tol, sl_prev, jac, bdf
):  # pragma: no cover
    """:func:`return_map_s` with the second-order (BDF2) friction step (docs/NUMERICS.md); the
    face the kernels call (inlined, so the hot loops pay no call).

    (tx, ty) is the one-step trial u_i + ∫r (m) and (cx, cy) the previous step's return
    correction u_i − t_i (m; 0 after an adhering step or at the first step). The adhesion test
    and the excess e use the one-step trial (2.2a), as in :func:`return_map_s`; when ``bdf`` and
    the bristle slides, the deflection is the return mapping of the BDF2 trial
    (:func:`bdf2_trial`) instead, for the rate-independent laws (COULOMB, STATIC_KINETIC), with
    its tangent for ``jac``. The speed-dependent law, a first sliding step (c = 0) and a BDF2
    trial inside the bound (re-adhesion within the step) keep the plain step. Returns the tuple
    of :func:`return_map_s`; the step's new correction is u − t."""
    if kind != VELOCITY:
        use_b = bdf and (cx != 0.0 or cy != 0.0)
        bx, by, _ = bdf2_trial(tx, ty, cx, cy, h)
        return _rate_independent(kind, p0, p1, tx, ty, bx, by, use_b, q, kx, ky, tol, sl_prev, jac)
    return _velocity(p0, p1, p2, p3, p4, tx, ty, q, kx, ky, h, tol, sl_prev, jac)
