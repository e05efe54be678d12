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
    """μ(w) of the VELOCITY law at the sliding speed w >= 0 (m/s)."""
    if w <= 0.0 or p[2] == math.inf:
        return p[0]
    return p[1] + (p[0] - p[1]) * math.exp(-((w / p[2]) ** p[3]))


@njit(cache=True, nogil=True)
def _stribeck_slope(p, w):  # pragma: no cover
    if w <= 0.0 or p[2] == math.inf or p[0] == p[1]:
        return 0.0
    z = (w / p[2]) ** p[3]
    return -(p[0] - p[1]) * math.exp(-z) * p[3] * z / w


@njit(cache=True, nogil=True)
def _sliding_speed(p, A, c):  # pragma: no cover
    """Largest root w > 0 of G(w) = A − c w − μ(w); −1 if there is none.

    From w0 = A/c (u = 0, where G = −μ < 0) the map T(w) = (A − μ(w))/c, increasing in w,
    decreases monotonically to the largest fixed point and never passes it; a Newton step on G
    replaces it when it stays above the root (G < 0). The iterate falling to w <= 0 means there is
    no positive root."""
    w = A / c
    eps = 8e-16 * (A + p[0])
    for _ in range(200):
        m = (A - stribeck(p, w)) / c
        if m <= 0.0:
            return -1.0
        g = A - c * m - stribeck(p, m)
        d = -c - _stribeck_slope(p, m)
        if g < -eps and d < 0.0:
            nw = m - g / d
            if 0.0 < nw < m:
                gn = A - c * nw - stribeck(p, nw)
                if gn <= eps:
                    m = nw
                    g = gn
        done = abs(m - w) <= 1e-15 * m or abs(g) <= eps
        w = m
        if done:
            return w
    return w


@njit(cache=True, nogil=True)
def return_map(kind, p, tx, ty, q, kx, ky, h, tol, sl_prev, jac):  # pragma: no cover
    """(ux, uy, excess, sliding, Txx, Txy, Tyx, Tyy) of the law (kind, p); see the module."""
    qtx = kx * tx
    qty = ky * ty
    qn = math.sqrt(qtx * qtx + qty * qty)
    if kind == COULOMB:
        mu = p[0]
        lim = math.inf if mu == math.inf else mu * q
        e = qn - lim - tol
        if e <= 0.0:
            return tx, ty, e, False, 1.0, 0.0, 0.0, 1.0
        ux, uy, a, b, c, d = _project(tx, ty, qn, lim, kx, ky, jac)
        return ux, uy, e, True, a, b, c, d
    if kind == STATIC_KINETIC:
        lim = (p[1] if sl_prev else p[0]) * q
        e = qn - lim - tol
        if e <= 0.0:
            return tx, ty, e, False, 1.0, 0.0, 0.0, 1.0
        ux, uy, a, b, c, d = _project(tx, ty, qn, p[1] * q, kx, ky, jac)
        return ux, uy, e, True, a, b, c, d
    # VELOCITY (isotropic tread)
    mu_k = p[0] if p[2] == math.inf else p[1]
    lim = (mu_k if sl_prev else p[0]) * q
    e = qn - lim - tol
    if e <= 0.0 or q <= 0.0:
        if q <= 0.0 and e > 0.0:
            return 0.0, 0.0, e, True, 0.0, 0.0, 0.0, 0.0
        return tx, ty, e, False, 1.0, 0.0, 0.0, 1.0
    A = qn / q
    c = kx * h / (q * p[4])
    w = _sliding_speed(p, A, c)
    if w < 0.0:  # no sliding solution: the bristle re-adheres
        return tx, ty, -0.0, False, 1.0, 0.0, 0.0, 1.0
    L = q * stribeck(p, w)
    ux, uy, a, b, cc, d = _project(tx, ty, qn, L, kx, ky, jac)
    if jac:
        g = q * _stribeck_slope(p, w) * p[4] / h  # dL/dr = g k/(k + g), r = |u_t|
        den = kx + g
        dl = g * kx / den if den != 0.0 else 0.0
        nx_ = qtx / qn
        ny_ = qty / qn
        s = dl / kx
        a += s * nx_ * nx_
        b += s * nx_ * ny_
        cc += s * nx_ * ny_
        d += s * ny_ * ny_
    return ux, uy, e, True, a, b, cc, d
