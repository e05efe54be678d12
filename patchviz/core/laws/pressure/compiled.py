"""The compiled face of the pressure laws: one numba function :func:`qz_at` reads an integer
kind and a float parameter array ``p`` (``p[0]`` is the scale Q, Pa) and returns qz (Pa) at a
point (x, y) of the patch (m). Used where the pressure is needed off the grid nodes (the exact
theory's trajectories, Ch. 5); the grid-based solvers read the node pressures of the grid.

Kinds (the law modules document their profiles):
PARABOLIC 0 [Q] (3.9); UNIFORM 1 [Q]; POWER 2 [Q, n]; ASYMMETRIC 3 [Q, c]; BIMODAL 4 [Q, beta];
TABLE 5 [Q, nu, nv, s_1..s_nu, v_1..v_nv, q(s_i, v_j) row-major in s]: bilinear in
s = ξ/ξT = (1 − x/xL)/2 and v = η/b (nv = 1: the same profile on every row).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PARABOLIC, UNIFORM, POWER, ASYMMETRIC, BIMODAL, TABLE = 0, 1, 2, 3, 4, 5


def table_params(Q: float, s: np.ndarray, v: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The p array of kind TABLE: knots s (nu,), v (nv,), values q (nu, nv)."""
    s = np.asarray(s, dtype=float)
    v = np.asarray(v, dtype=float)
    q = np.asarray(q, dtype=float).reshape(s.size, v.size)
    return np.ascontiguousarray(np.concatenate([[Q, s.size, v.size], s, v, q.reshape(-1)]))


@njit(cache=True, nogil=True)
def _interval(knots_start, n, p, x):  # pragma: no cover
    """Index i (0..n−2) with p[start+i] <= x <= p[start+i+1] and the weight t in [0, 1]."""
    if n == 1:
        return 0, 0.0
    lo = p[knots_start]
    hi = p[knots_start + n - 1]
    if x <= lo:
        return 0, 0.0
    if x >= hi:
        return n - 2, 1.0
    i0 = 0
    i1 = n - 1
    while i1 - i0 > 1:
        m = (i0 + i1) // 2
        if p[knots_start + m] <= x:
            i0 = m
        else:
            i1 = m
    a = p[knots_start + i0]
    b = p[knots_start + i0 + 1]
    return i0, (x - a) / (b - a)


@njit(cache=True, nogil=True)
def table_value(p, s, v):  # pragma: no cover
    nu = int(p[1])
    nv = int(p[2])
    i, ti = _interval(3, nu, p, s)
    base = 3 + nu + nv
    if nv == 1:
        q0 = p[base + i]
        q1 = p[base + i + 1] if nu > 1 else q0
        return p[0] * (q0 + ti * (q1 - q0))
    j, tj = _interval(3 + nu, nv, p, v)
    q00 = p[base + i * nv + j]
    q01 = p[base + i * nv + j + 1]
    q10 = p[base + (i + 1) * nv + j]
    q11 = p[base + (i + 1) * nv + j + 1]
    return p[0] * ((1.0 - ti) * ((1.0 - tj) * q00 + tj * q01) + ti * ((1.0 - tj) * q10 + tj * q11))


@njit(cache=True, nogil=True, inline="always")
def qz_at(kind, p, x, y, a, b, rect):  # pragma: no cover
    """Pressure (Pa) of the law (kind, p) at (x, y) on the rectangle (``rect``) or the ellipse of
    half-axes a, b (m); 0 outside the patch."""
    if kind == PARABOLIC:  # (3.9): qz*(1 − x²/a²) or qz*(1 − x²/a² − y²/b²)
        r = 1.0 - (x / a) ** 2
        if not rect:
            r -= (y / b) ** 2
        return p[0] * r if r > 0.0 else 0.0
    if rect:
        xl = a
        rr = 1.0
        if abs(y) > b:
            return 0.0
    else:
        w = 1.0 - (y / b) ** 2
        if w <= 0.0:
            return 0.0
        rr = math.sqrt(w)
        xl = a * rr
    if abs(x) > xl:
        return 0.0
    u = x / xl
    if kind == UNIFORM:
        return p[0]
    if kind == POWER:
        g = rr * rr * (1.0 - u * u)
        return p[0] * g ** p[1] if g > 0.0 else 0.0
    if kind == ASYMMETRIC:
        return p[0] * rr * rr * (1.0 - u * u) * (1.0 + p[1] * u)
    if kind == BIMODAL:
        return p[0] * rr * rr * (1.0 - u * u) * (p[1] + u * u)
    return table_value(p, 0.5 * (1.0 - u), y / b)
