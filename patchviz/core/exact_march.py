"""The exact theory's march on its own curvilinear grid: every circle about the cambering centre
once (book Ch. 5; the method and its measured accuracy: ``docs/NUMERICS.md``).

With a constant camber spin ϕγ the bristle roots travel on circles about Cγ = (0, 1/ϕγ) (5.10),
(5.15a), and every bristle on one circle follows the same path: in the steady state the
deflection is a function of the circle and of the distance Σ travelled since the entry (5.17a)
only. So instead of retracing each node's circle (O(n) work per node), the route

1. labels each circle by the ordinate y* where it crosses x = 0 (y* = y for ϕγ = 0: the rows of
   the classic theory) and cuts the label range at the labels of the corners of the patch and of
   the points where a circle touches its boundary (the edges C1...C4 of (5.31)-(5.33) on the
   rectangle); within each band the circles cross the patch in the same number of arcs and
   their entries and exits move smoothly;
2. places circles at the cell centres of a coordinate τ in each band whose map to y* is
   quadratic at both ends (y* − y*edge ∝ τ², which makes the square-root behaviour of the arc
   ends at a tangency smooth in τ), and samples every arc from its entry at equal steps H of
   the travelled distance;
3. marches (5.4c) along every arc once, with a step that integrates it exactly for the
   constant slips of a steady state (:func:`_exact_step`; the per-node route of
   :mod:`patchviz.core.exact` uses the exponential trapezoid rule) and the friction law's return
   mapping at every step; where the sliding direction rotates (spin, an anisotropic tread) a
   sliding sample whose predecessor slid takes the return mapping of the BDF2 trial
   (:func:`bdf2_step`), as the classic march does along its rows: second order along the arcs;
   an exit where the pressure vanishes keeps the continuation of the inner solution
   (:func:`march_arcs`);
4. interpolates to the nodes of the (ξ, η) grid: cubic in τ over the four nearest circles of
   the node's band (never across a band edge, so the jump on C3 stays sharp) and linear along
   each arc at the node's fraction Σ/L of its arc length, corrected for the curvature ζ'' that
   (5.4c) gives at the node (:func:`node_map`); a sliding node is put back on its own friction
   limit (the limit ratio |K u|/qz interpolated from the sliding samples);
5. integrates the forces (2.24a), (2.24b) on the samples themselves, with the area element
   |1 − ϕγ y*| dΣ dy* of the polar coordinates about Cγ (:func:`sample_weights`,
   :func:`sample_forces`): the jump on C3 and the tangencies to the sides lie on band edges,
   where the rows of the (ξ, η) grid would cut through them.

The cost is one march step per sample (about as many samples as nodes), and for the node fields
eight samples per node (two on each of four circles); the geometry (circles, arcs, weights,
interpolation weights) depends on ϕγ and the grid only, so a Gough curve builds it once and,
without fields, needs no nodes at all. For a transient with a
constant ϕγ the same circles are the characteristics (5.22), (5.23): sampled at steps of exactly
H from the entry, the bristles on an arc shift by one sample per step H, so the state is carried
from sample to sample (O(1) per sample and step, :func:`arc_step`); at the outputs
:func:`transient_weights` maps the nodes so that the travelling edge (5.19), where the field has
a kink, lies on the samples of every circle. Units: SI (m, Pa, 1/m).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .laws.friction.compiled import VELOCITY, aniso_return_lambda, return_map2_s, return_map_s, unpack
from .laws.pressure.compiled import qz_at

MIN_CIRCLES = 4  # circles per band beyond those of the spacing, at least
MIN_STEPS = 4  # steps per arc at least
NARROW = 1.75  # circles in a band at least: NARROW·√(2a/H)
EXIT_NUDGE = 1e-10  # an exit's pressure is taken this fraction of the last step inside the patch
EXIT_ZERO = 1e-4  # an exit pressure below this fraction of the one a step before: it vanishes there
_THIRD = 1.0 / 3.0
_BISECT = 56  # bisection steps for an intersection of a circle with the boundary (to round-off)


# ---------------------------------------------------------------------------------------------
# labels and positions on the circles (numpy)
def label(x: np.ndarray, y: np.ndarray, pg: float) -> np.ndarray:
    """y* of the circle about Cγ through (x, y): where it crosses x = 0 on the patch side, m.

    y* = 1/ϕγ − sgn(ϕγ)|x − xCγ| in the form y − ϕγx²/(|1 − ϕγy| + √((ϕγx)² + (1 − ϕγy)²)),
    free of cancellation and equal to y for ϕγ = 0 (straight trajectories)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    d = 1.0 - pg * y
    return y - pg * x * x / (np.abs(d) + np.sqrt((pg * x) ** 2 + d * d))


def position(x: np.ndarray, y: np.ndarray, ystar: np.ndarray, pg: float) -> np.ndarray:
    """Signed distance s (m) travelled along the circle from its crossing (0, y*) to (x, y)
    (s < 0 before it): the rotation angle over ϕγ, as in (5.15b); −x for ϕγ = 0."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if pg == 0.0:
        return -x
    d = 1.0 - pg * y
    d0 = 1.0 - pg * np.asarray(ystar, dtype=float)
    # angle between (x0 − xCγ) and (x − xCγ), x0 = (0, y*), scaled by ϕγ² (signs as in (5.15b))
    return np.arctan2(-x * d0 * pg, d * d0) / pg


def _advance(x: np.ndarray, y: np.ndarray, pg: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(5.8b), (5.9a): the position after travelling s (m) along the circle about Cγ."""
    th = pg * s
    c, sn = np.cos(th), np.sin(th)
    small = np.abs(th) < 1e-4
    ts = np.where(small, 1.0, th)
    f1 = np.where(small, 1.0 - th * th / 6.0, np.sin(ts) / ts)
    f2 = np.where(small, th / 2.0 - th**3 / 24.0, (1.0 - np.cos(ts)) / ts)
    return c * x + sn * y - s * f1, -sn * x + c * y + s * f2


# ---------------------------------------------------------------------------------------------
# boundary pieces along which the label is monotone
def _pieces(shape: str, a: float, b: float, pg: float) -> list[tuple[str, float, float]]:
    """The patch boundary cut where the label has an extremum (tangency) or a corner: pieces
    ("x", y, ...) along a side y = const, ("y", x, ...) along x = const, ("t", θ0, θ1) of the
    ellipse (a cos θ, b sin θ). Each carries its parameter interval."""
    if shape == "rectangular":
        out: list[tuple] = []
        for yb in (b, -b):  # sides y = ±b: |x| from 0 to a (the label is even in x)
            out += [("x", yb, 0.0, a), ("x", yb, -a, 0.0)]
        out += [("y", a, -b, b), ("y", -a, -b, b)]
        return out
    th = np.linspace(-np.pi, np.pi, 4097)
    lab = label(a * np.cos(th), b * np.sin(th), pg)
    d = np.diff(lab)
    ext = [i for i in range(1, d.size) if d[i - 1] * d[i] < 0.0 or d[i] == 0.0 and d[i - 1] != 0.0]
    cuts = []
    for i in ext:  # golden-section refinement of the extremum between th[i-1] and th[i+1]
        lo, hi = th[i - 1], th[i + 1]
        sgn = 1.0 if d[i - 1] > 0 else -1.0  # maximum (+) or minimum (−)
        for _ in range(80):
            m1 = lo + (hi - lo) * 0.381966
            m2 = hi - (hi - lo) * 0.381966
            f1 = sgn * label(a * np.cos(m1), b * np.sin(m1), pg)
            f2 = sgn * label(a * np.cos(m2), b * np.sin(m2), pg)
            if f1 > f2:
                hi = m2
            else:
                lo = m1
        cuts.append(0.5 * (lo + hi))
    cuts = sorted(cuts)
    if len(cuts) < 2:  # cannot happen for a closed curve; a guard only
        cuts = [-np.pi / 2, np.pi / 2]
    return [("t", cuts[k], cuts[(k + 1) % len(cuts)] + (2 * np.pi if k == len(cuts) - 1 else 0.0))
            for k in range(len(cuts))]  # fmt: skip


def _piece_point(piece: tuple, t: np.ndarray, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    kind, c, *_ = piece
    if kind == "x":
        return t, np.full_like(t, c)
    if kind == "y":
        return np.full_like(t, c), t
    return a * np.cos(t), b * np.sin(t)


def _piece_range(piece: tuple) -> tuple[float, float]:
    return (piece[2], piece[3]) if piece[0] in "xy" else (piece[1], piece[2])


# ---------------------------------------------------------------------------------------------
# the band map τ -> y*
def ramp(tau: np.ndarray) -> np.ndarray:
    """g(τ) = 3τ² − 2τ³ on [0, 1]: quadratic at both ends (g′(0) = g′(1) = 0), smooth."""
    t = np.asarray(tau, dtype=float)
    return t * t * (3.0 - 2.0 * t)


def ramp_inverse(u: np.ndarray) -> np.ndarray:
    """τ with g(τ) = u, u in [0, 1] (the root of the cubic in [0, 1])."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return 0.5 - np.sin(np.arcsin(1.0 - 2.0 * u) / 3.0)


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CircleFamily:
    """The curvilinear grid of one ϕγ (1/m): bands of circles about Cγ, their arcs through the
    patch and the samples at equal steps H (m) along each arc.

    edges (nb + 1,): band edges in y* (m); band_first, band_n, band_arcs (nb,): first circle,
    number of circles and arcs per circle of each band; ystar (M,): circle labels; arc_first
    (M,): first arc of each circle; s_in, s_out (n_arcs,): the arc's entry and exit positions s
    (m, :func:`position`); smp_first (n_arcs + 1,): first sample of each arc (the last sample of
    an arc is its exit); arc_h (n_arcs,): the step along each arc (m; the last step is what is
    left to the exit); px, py (n_samples,): sample positions, m.
    """

    pg: float
    H: float
    edges: np.ndarray
    band_first: np.ndarray
    band_n: np.ndarray
    band_arcs: np.ndarray
    ystar: np.ndarray
    arc_first: np.ndarray
    s_in: np.ndarray
    s_out: np.ndarray
    smp_first: np.ndarray
    arc_h: np.ndarray
    px: np.ndarray
    py: np.ndarray
    weights: np.ndarray

    @property
    def n_samples(self) -> int:
        return int(self.px.size)


@njit(cache=True, nogil=True, inline="always")
def _label1(x, y, pg):  # pragma: no cover
    d = 1.0 - pg * y
    return y - pg * x * x / (abs(d) + math.sqrt((pg * x) ** 2 + d * d))


@njit(cache=True, nogil=True, inline="always")
def _piece_xy(kind, c, t, a, b):  # pragma: no cover
    if kind == 0:
        return t, c
    if kind == 1:
        return c, t
    return a * math.cos(t), b * math.sin(t)


@njit(cache=True, nogil=True)
def _crossings(ys, kinds, cst, t0, t1, a, b, pg, out, count):  # pragma: no cover
    """Positions s (m) where the circles of labels ``ys`` cross the boundary pieces (label
    monotone along each): bisection on the piece parameter, to round-off."""
    for i in range(ys.shape[0]):
        target = ys[i]
        count[i] = 0
        for k in range(kinds.shape[0]):
            x0, y0 = _piece_xy(kinds[k], cst[k], t0[k], a, b)
            x1, y1 = _piece_xy(kinds[k], cst[k], t1[k], a, b)
            l0 = _label1(x0, y0, pg)
            l1 = _label1(x1, y1, pg)
            if not (min(l0, l1) < target < max(l0, l1)):
                continue
            lo, hi = t0[k], t1[k]
            up = l1 > l0
            for _ in range(_BISECT):
                mid = 0.5 * (lo + hi)
                xm, ym = _piece_xy(kinds[k], cst[k], mid, a, b)
                if (_label1(xm, ym, pg) < target) == up:
                    lo = mid
                else:
                    hi = mid
            xm, ym = _piece_xy(kinds[k], cst[k], 0.5 * (lo + hi), a, b)
            if pg == 0.0:
                sp = -xm
            else:
                d = 1.0 - pg * ym
                d0 = 1.0 - pg * target
                sp = math.atan2(-xm * d0 * pg, d * d0) / pg
            if count[i] < out.shape[1]:
                out[i, count[i]] = sp
            count[i] += 1
        out[i, : min(count[i], out.shape[1])].sort()


def _circle_arcs(shape, a, b, pg, ys: np.ndarray, pieces) -> list[np.ndarray]:
    """For each label in ``ys``, the sorted positions s of its crossings of the boundary."""
    code = {"x": 0, "y": 1, "t": 2}
    kinds = np.array([code[pc[0]] for pc in pieces], dtype=np.int64)
    cst = np.array([pc[1] if pc[0] in "xy" else 0.0 for pc in pieces])
    rng = np.array([_piece_range(pc) for pc in pieces])
    out = np.empty((ys.size, 2 * len(pieces)))
    count = np.zeros(ys.size, dtype=np.int64)
    _crossings(np.ascontiguousarray(ys, dtype=float), kinds, cst, np.ascontiguousarray(rng[:, 0]),
               np.ascontiguousarray(rng[:, 1]), a, b, pg, out, count)  # fmt: skip
    return [out[i, : count[i]].copy() for i in range(ys.size)]


@functools.lru_cache(maxsize=32)
def circle_family(
    shape: str, a: float, b: float, pg: float, H: float, dc: float, uniform: bool = False
) -> CircleFamily:
    """Build (and cache) the circles of camber spin ``pg`` (1/m) for the patch (``shape``, a, b
    in m) with circles about ``dc`` (m) apart and samples along the arcs at equal steps of at
    most ``H`` (m) per arc, or, with ``uniform``, at steps of exactly H from the entry (the last
    one to the exit shorter)."""
    pieces = _pieces(shape, a, b, pg)
    ends = []
    for pc in pieces:
        t0, t1 = _piece_range(pc)
        xs, ys = _piece_point(pc, np.array([t0, t1]), a, b)
        ends += list(label(xs, ys, pg))
    ends = np.sort(np.array(ends))
    span = ends[-1] - ends[0]
    edges = [ends[0]]
    for e in ends[1:]:
        if e - edges[-1] > 1e-9 * span:
            edges.append(e)
    edges = np.array(edges)
    G = 1.5  # the largest slope of the band map
    # circles in a band at least: a narrow band (P2, P3 near a corner) still gets its error
    # (∝ n⁻⁴ of the cubic interpolation) down as h² when H is refined; n ∝ H^(-1/2) with no
    # constant offset, which would hold the observed order near 1.5 on practical grids
    extra = max(MIN_CIRCLES, int(math.ceil(NARROW * math.sqrt(2.0 * a / H))))
    band_first, band_n, band_arcs, ystar_all, arcs_all = [], [], [], [], []
    for k in range(edges.size - 1):
        w = edges[k + 1] - edges[k]
        n = max(extra, MIN_CIRCLES + int(math.ceil(G * w / dc)))
        ys = edges[k] + w * ramp((np.arange(n) + 0.5) / n)
        hits = _circle_arcs(shape, a, b, pg, ys, pieces)
        counts = {h.size for h in hits}
        if len(counts) != 1 or next(iter(counts)) % 2 or next(iter(counts)) == 0:
            raise RuntimeError(f"inconsistent arcs in a band of the exact march (counts {sorted(counts)})")
        band_first.append(len(ystar_all))
        band_n.append(n)
        band_arcs.append(next(iter(counts)) // 2)
        ystar_all += list(ys)
        arcs_all += hits
    arc_first, s_in, s_out, arc_label = [], [], [], []
    for ys, h in zip(ystar_all, arcs_all):
        arc_first.append(len(s_in))
        s_in += list(h[0::2])
        s_out += list(h[1::2])
        arc_label += [ys] * (h.size // 2)
    s_in_a, s_out_a, lab_a = np.array(s_in), np.array(s_out), np.array(arc_label)
    L = s_out_a - s_in_a
    if uniform:  # steps of H, the last one shorter (a transient shifts the bristles by H per step)
        nstep = np.maximum(1, np.ceil(L / H - 1e-9).astype(np.int64))
        arc_h = np.full(L.size, H)
    else:  # equal steps of at most H per arc, MIN_STEPS at least (short arcs near a tangency)
        nstep = np.maximum(MIN_STEPS, np.ceil(L / H - 1e-9).astype(np.int64))
        arc_h = L / nstep
    smp_first = np.concatenate([[0], np.cumsum(nstep + 1)])
    arc_of = np.repeat(np.arange(L.size), nstep + 1)
    k = np.arange(smp_first[-1]) - smp_first[arc_of]
    sig = np.where(k == nstep[arc_of], L[arc_of], k * arc_h[arc_of])
    xe, ye = _advance(np.zeros(L.size), lab_a, pg, s_in_a)
    pxs, pys = _advance(xe[arc_of], ye[arc_of], pg, sig)
    arr = [np.asarray(v, dtype=float) for v in (edges,)]
    band_n_a = np.array(band_n, dtype=np.int64)
    wts = sample_weights(pg, edges, band_n_a, np.array(ystar_all), np.array(arc_first, dtype=np.int64), nstep,
                         arc_h, L)  # fmt: skip
    fam = CircleFamily(
        pg=pg, H=H, edges=arr[0], band_first=np.array(band_first, dtype=np.int64),
        band_n=np.array(band_n, dtype=np.int64), band_arcs=np.array(band_arcs, dtype=np.int64),
        ystar=np.array(ystar_all), arc_first=np.array(arc_first, dtype=np.int64), s_in=s_in_a,
        s_out=s_out_a, smp_first=smp_first.astype(np.int64), arc_h=arc_h, px=pxs, py=pys, weights=wts,
    )  # fmt: skip
    for v in fam.__dict__.values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return fam


def sample_weights(
    pg: float,
    edges: np.ndarray,
    band_n: np.ndarray,
    ystar: np.ndarray,
    arc_first: np.ndarray,
    nstep: np.ndarray,
    arc_h: np.ndarray,
    L: np.ndarray,
) -> np.ndarray:
    """Area weights (m²) of the samples of a family for the force integrals (2.24a), (2.24b).

    In polar coordinates about Cγ the area element is R dθ dR, and a root travelling Σ turns by
    θ = ϕγ Σ ((5.8b), (5.9a)), so dA = |ϕγ| R dΣ dR = |1 − ϕγ y*| dΣ dy* with the circle's label
    y* (R = |1/ϕγ − y*|; dA = dΣ dy for ϕγ = 0, the rows). Along each arc: the trapezoid rule
    in Σ (its shorter last step included), exact at the entry and the exit. Across the circles
    of a band, y* = e0 + w g(τ) with the ramp g (:func:`ramp`) and the circles at the cell
    centres τ_c = (c + 1/2)/n: the integrand J(τ) = I(y*(τ)) w g′(τ) (I the arc integral times
    |1 − ϕγ y*|) is smooth in τ, also where an arc's length has a square root at a tangency,
    and its jumps (the edge C3, (5.31c)) lie on the band edges. The midpoint rule in τ errs by
    −(1/24n²)(J′(1) − J′(0)) + O(n⁻⁴) (Euler–Maclaurin), and g′(0) = g′(1) = 0 leaves
    J′(0) = 6w I(e0), J′(1) = −6w I(e1): the rule adds −(w/4n²)(I(e0) + I(e1)) with I at the
    band edges extrapolated linearly from the two nearest circles (O(n⁻⁴) overall). So no row
    of the (ξ, η) grid has to resolve the jump on C3 or the tangencies to the sides
    (``docs/NUMERICS.md``)."""
    W = np.empty(ystar.size)
    first = 0
    for k in range(band_n.size):
        n = int(band_n[k])
        w = float(edges[k + 1] - edges[k])
        t = (np.arange(n) + 0.5) / n
        wk = 6.0 * w * t * (1.0 - t) / n  # midpoint rule in τ, dy*/dτ = w g′(τ)
        c = w / (4.0 * n * n)  # the end correction, I(e) ≈ 1.5 I_0 − 0.5 I_1
        wk[0] -= 1.5 * c
        wk[1] += 0.5 * c
        wk[-1] -= 1.5 * c
        wk[-2] += 0.5 * c
        W[first : first + n] = wk
        first += n
    W *= np.abs(1.0 - pg * ystar)
    circle = np.repeat(np.arange(ystar.size), np.diff(np.append(arc_first, L.size)))
    last = L - (nstep - 1) * arc_h  # the last step of each arc
    smp_first = np.concatenate([[0], np.cumsum(nstep + 1)])
    arc_of = np.repeat(np.arange(L.size), nstep + 1)
    j = np.arange(smp_first[-1]) - smp_first[arc_of]
    n_a = nstep[arc_of]
    h_a = arc_h[arc_of]
    l_a = last[arc_of]
    tw = np.where(j == 0, 0.5 * h_a, h_a)
    tw = np.where(j == n_a - 1, np.where(n_a == 1, 0.5 * l_a, 0.5 * (h_a + l_a)), tw)
    tw = np.where(j == n_a, 0.5 * l_a, tw)
    return tw * W[circle[arc_of]]


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class NodeMap:
    """Interpolation of the samples of a :class:`CircleFamily` to points (the grid nodes): eight
    samples ``idx`` (n, 8) with weights ``wt`` (n, 8) per point, the curvature coefficient
    ``curv`` (n,), m², of the linear interpolation along the arcs, the distance travelled since
    the entry ``travel`` (m, (5.17a)) and, when the travel was not given, the entry point
    (x0, y0) (m)."""

    idx: np.ndarray
    wt: np.ndarray
    curv: np.ndarray
    travel: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    # the stencil itself, per point and circle (n, 4): first sample and number of steps of the
    # circle's arc, the arc's length (m) and the cubic weight in τ; the point's own arc length
    first: np.ndarray | None = None
    nstep: np.ndarray | None = None
    arc_len: np.ndarray | None = None
    wc: np.ndarray | None = None
    length: np.ndarray | None = None


def node_map(
    fam: CircleFamily,
    x: np.ndarray,
    y: np.ndarray,
    travel: np.ndarray | None = None,
    remaining: np.ndarray | None = None,
) -> NodeMap:
    """Weights that interpolate the family's samples to the points (x, y) (m, inside the patch):
    in the coordinates (τ, Σ/L) of the circle map: cubic in τ over the four circles of the
    point's band nearest to it (extrapolated beyond the first and the last circle) and, along
    each at the point's fraction Σ/L of its own arc, linear. Between two samples h apart the
    linear interpolant at the fraction f errs by −ζ''h²f(f − 1)/2 (up to h²|ζ''|/8, ζ'' of the
    order of ϕ: more than the march's own error); ``curv`` = Σ w_c h_c² f_c(f_c − 1)/2 over
    the point's circles lets :func:`to_nodes` add it back with ζ'' from (5.4c) at the point,
    which leaves O(h³) in adhesion; it is scaled by the adhering share of the point's samples
    (ζ'' of adhesion does not hold where the bristles slide, and there the linear interpolant,
    O(h²), is already better than the first-order march). ``travel`` and ``remaining``: the
    exact distances (m) from the entry to the point and from the point to the exit where a
    closed form gives them (else both from the interpolated arcs of the neighbours)."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    pg = fam.pg
    lab = label(x, y, pg)
    s = position(x, y, lab, pg)
    nb = fam.band_n.size
    band = np.clip(np.searchsorted(fam.edges, lab, side="right") - 1, 0, nb - 1)
    e0, e1 = fam.edges[band], fam.edges[band + 1]
    tau = ramp_inverse((lab - e0) / (e1 - e0))
    n = fam.band_n[band]
    kf = tau * n - 0.5
    j0 = np.clip(np.floor(kf).astype(np.int64), 0, n - 2)
    wtau = kf - j0
    c0 = fam.band_first[band] + j0
    c1 = c0 + 1
    narcs = fam.band_arcs[band]
    # the arc of the node: the one whose interpolated [s_in, s_out] holds s (else the nearest)
    best = np.zeros(x.size, dtype=np.int64)
    bestd = np.full(x.size, np.inf)
    for k in range(int(narcs.max())):
        ok = k < narcs
        kk = np.where(ok, k, 0)
        a0 = fam.arc_first[c0] + kk
        a1 = fam.arc_first[c1] + kk
        si = (1 - wtau) * fam.s_in[a0] + wtau * fam.s_in[a1]
        so = (1 - wtau) * fam.s_out[a0] + wtau * fam.s_out[a1]
        dist = np.maximum(np.maximum(si - s, s - so), 0.0)
        dist = np.where(ok, dist, np.inf)
        better = dist < bestd
        best = np.where(better, k, best)
        bestd = np.where(better, dist, bestd)
    a0 = fam.arc_first[c0] + best
    a1 = fam.arc_first[c1] + best
    si = (1 - wtau) * fam.s_in[a0] + wtau * fam.s_in[a1]
    so = (1 - wtau) * fam.s_out[a0] + wtau * fam.s_out[a1]
    if travel is None or remaining is None:  # the node's arc from those of its neighbours
        sig = np.clip(s - si, 0.0, None)
        Ln = so - si
    else:  # its own arc, exactly
        sig = np.asarray(travel, dtype=float).ravel()
        Ln = sig + np.asarray(remaining, dtype=float).ravel()
    frac = np.clip(sig / np.maximum(Ln, 1e-300), 0.0, 1.0)
    # cubic in τ over the four circles nearest to the node (Lagrange weights at −1, 0, 1, 2)
    j0 = np.clip(np.floor(kf).astype(np.int64), 1, n - 3)
    z = kf - j0
    cm = fam.band_first[band] + j0
    stencil = (
        (cm - 1, -z * (z - 1.0) * (z - 2.0) / 6.0),
        (cm, (z + 1.0) * (z - 1.0) * (z - 2.0) / 2.0),
        (cm + 1, -(z + 1.0) * z * (z - 2.0) / 2.0),
        (cm + 2, (z + 1.0) * z * (z - 1.0) / 6.0),
    )
    idx = np.empty((x.size, 2 * len(stencil)), dtype=np.int64)
    wt = np.empty((x.size, 2 * len(stencil)))
    cols = np.empty((4, len(stencil), x.size))
    curv = np.zeros(x.size)
    for col, (circ, wc) in enumerate(stencil):
        arc = fam.arc_first[circ] + best
        L = fam.s_out[arc] - fam.s_in[arc]
        first = fam.smp_first[arc]
        nstep = fam.smp_first[arc + 1] - first - 1
        pos = frac * L
        h = fam.arc_h[arc]
        m = np.clip(np.floor(pos / h).astype(np.int64), 0, nstep - 1)
        hm = np.where(m == nstep - 1, L - m * h, h)
        f = np.clip((pos - m * h) / np.maximum(hm, 1e-300), 0.0, 1.0)
        idx[:, 2 * col] = first + m
        idx[:, 2 * col + 1] = first + m + 1
        wt[:, 2 * col] = wc * (1.0 - f)
        wt[:, 2 * col + 1] = wc * f
        cols[:, col] = first, nstep, L, wc
        curv += wc * hm * hm * f * (f - 1.0) / 2.0
    if travel is None:  # the entry points (for the domains) from the interpolated arcs
        x0, y0 = _advance(np.zeros(x.size), lab, pg, si)
    else:  # known to the caller
        x0 = y0 = np.empty(0)
    st = [np.ascontiguousarray(c.T) for c in cols]
    return NodeMap(idx, wt, curv, sig, x0, y0, st[0].astype(np.int64), st[1].astype(np.int64), st[2], st[3],
                   np.ascontiguousarray(Ln, dtype=float))  # fmt: skip


def sample_pressure(fam: CircleFamily, pk: int, pw: np.ndarray, a: float, b: float, rect: bool) -> np.ndarray:
    """The pressure law (kind, p) at the samples of ``fam``, Pa; at an arc's exit the limit from
    inside (see :func:`_sample_pressure`)."""
    return _sample_pressure(fam.px, fam.py, fam.smp_first, pk, pw, a, b, rect)


@njit(cache=True, nogil=True)
def _sample_pressure(px, py, smp_first, pk, pw, a, b, rect):  # pragma: no cover
    """The pressure at the samples. An exit sample lies on the boundary only to round-off (it is
    reached by rotating the entry about Cγ), so the law is evaluated a fraction EXIT_NUDGE of the
    last step inside: a law that vanishes on the boundary (3.9) then gives a pressure of the
    order of EXIT_NUDGE times that of the sample before, whichever side round-off put the exit
    on, and one that does not (uniform) its value on the boundary, not the 0 of outside."""
    q = np.empty(px.shape[0])
    for i in range(px.shape[0]):
        q[i] = qz_at(pk, pw, px[i], py[i], a, b, rect)
    for k in range(smp_first.shape[0] - 1):
        i = smp_first[k + 1] - 1
        x = px[i] + EXIT_NUDGE * (px[i - 1] - px[i])
        y = py[i] + EXIT_NUDGE * (py[i - 1] - py[i])
        q[i] = qz_at(pk, pw, x, y, a, b, rect)
    return q


# ---------------------------------------------------------------------------------------------
# the compiled march
@njit(cache=True, nogil=True, inline="always")
def friction_step(fk, fw, tx, ty, q, kx, ky, h, tol, sl):  # pragma: no cover
    """The friction law (fk, fw) at one step (2.2), (2.3): (ux, uy, excess, sliding), with the
    excess |K u_t| − (limit of adhesion) (adhesion when <= tol) and the pressure q (Pa). The
    Coulomb kind is written out (exact return mapping); the others call :func:`return_map`.
    The plain (first-order) step: :func:`friction_step2` without its BDF2 trial."""
    return friction_step2(fk, fw, tx, ty, tx, ty, False, q, kx, ky, h, tol, sl)


@njit(cache=True, nogil=True, inline="always")
def friction_step2(fk, fw, tx, ty, bx, by, use_b, q, kx, ky, h, tol, sl):  # pragma: no cover
    """:func:`friction_step` with the second-order (BDF2) friction step: the adhesion test and
    the excess read the one-step trial t = (tx, ty) (m) as (2.2a) does; with ``use_b`` a sliding
    bristle is the return mapping of the BDF2 trial b = (bx, by) (m, :func:`bdf2_coefficients`)
    instead of t, unless b lies inside the sliding bound (re-adhesion within the step: the plain
    step), for the rate-independent laws (the speed-dependent one keeps the plain step, as the
    classic march does, :func:`patchviz.core.laws.friction.compiled.return_map2_s`)."""
    if fk == 0:
        mu = fw[0]
        if mu == math.inf:  # vanishing sliding: always adhesion (and no inf·0 at the trailing edge)
            return tx, ty, -1.0, False
        lim = mu * q
        e = math.sqrt((kx * tx) ** 2 + (ky * ty) ** 2) - lim
        if lim <= 0.0:  # no pressure (the trailing edge): no stress, however small the trial
            return 0.0, 0.0, e, e > tol
        if e <= tol:
            return tx, ty, e, False
        if use_b:
            bn = math.sqrt((kx * bx) ** 2 + (ky * by) ** 2)
            if bn > lim:
                if kx == ky:
                    r = lim / bn
                    return bx * r, by * r, e, True
                lam = aniso_return_lambda(bx, by, kx, ky, lim)
                return bx / (1.0 + lam * kx), by / (1.0 + lam * ky), e, True
        if kx == ky:
            r = lim / (e + lim)
            return tx * r, ty * r, e, True
        lam = aniso_return_lambda(tx, ty, kx, ky, lim)
        return tx / (1.0 + lam * kx), ty / (1.0 + lam * ky), e, True
    p0, p1, p2, p3, p4 = unpack(fw)
    if use_b and fk != VELOCITY:  # return_map2_s forms b = t + c/3: hand it c = 3 (b − t)
        cx = 3.0 * (bx - tx)
        cy = 3.0 * (by - ty)
        ux, uy, e, sl2, _, _, _, _ = return_map2_s(
            fk, p0, p1, p2, p3, p4, tx, ty, cx, cy, q, kx, ky, h, tol, sl, False, True
        )
        return ux, uy, e + tol, sl2
    ux, uy, e, sl2, _, _, _, _ = return_map_s(fk, p0, p1, p2, p3, p4, tx, ty, q, kx, ky, h, tol, sl, False)
    return ux, uy, e + tol, sl2


@njit(cache=True, nogil=True, inline="always")
def bdf2_coefficients(h, h_prev):  # pragma: no cover
    """(b, β) of the BDF2 step of length h (m) after a step of h_prev (m), variable step
    ω = h/h_prev: 3u+ − 4u + u− = 2h(...) for ω = 1, in general
    u+ − (1 + b) u + b u− = β h (r+ + v̄s+), b = ω²/(1 + 2ω), β = (1 + ω)/(1 + 2ω).

    In the closest-point form the trial is t_B = t + b R c, t the one-step trial of the
    exponential trapezoid rule, c = u − t the previous step's return correction and R = Rϕψ(h)
    the rotation of the step (the march of (5.4c) rotates the deflection: in the co-rotating
    frame the equation is that of a row of the classic theory), exact to second order for a slip
    velocity linear along the step; β h is the step of the sliding speed |v̄s| = |u − t_B|/(β h).
    b = 1/3, β = 2/3 for equal steps (:func:`patchviz.core.laws.friction.compiled.bdf2_trial`)."""
    if h_prev <= 0.0:
        return 0.0, 1.0
    w = h / h_prev
    d = 1.0 / (1.0 + 2.0 * w)
    return w * w * d, (1.0 + w) * d


@njit(cache=True, nogil=True, inline="always")
def _trapezoid_step(zx, zy, X0, Y0, X1, Y1, sx0, sy0, sx1, sy1, ph, c, s, hs):  # pragma: no cover
    """(5.4c) over one step hs by the exponential trapezoid rule ζ+ = Rϕψ(hs)(ζ + hs f/2) +
    hs f+/2, f = σ + Aϕ x (f at the start (X0, Y0) with σ0, f+ at the end with σ1)."""
    tx = zx + 0.5 * hs * (sx0 - ph * Y0)
    ty = zy + 0.5 * hs * (sy0 + ph * X0)
    return c * tx - s * ty + 0.5 * hs * (sx1 - ph * Y1), s * tx + c * ty + 0.5 * hs * (sy1 + ph * X1)


@njit(cache=True, nogil=True, inline="always")
def _exact_step(zx, zy, X0, Y0, X1, Y1, sx, sy, c, s, f1h, f2h):  # pragma: no cover
    """(5.4c) integrated exactly over one step h of the circle from (X0, Y0) to (X1, Y1) with
    constant σ, ϕγ, ϕψ: in complex notation (ζ, x → ζx + iζy, x + iy) the root moves as
    dx/dς = −1 − iϕγ x (2.12) and dζ/dς = iϕψ ζ + σ + iϕ x, so w = ζ + x obeys
    dw/dς = iϕψ w + σ − 1 whatever ϕγ, and w+ = e^{iϕψh} w + (σ − 1)(e^{iϕψh} − 1)/(iϕψ): the
    steady solution (5.16), step by step. c, s = cos, sin ϕψh; f1h, f2h = sin(ϕψh)/ϕψ,
    (1 − cos ϕψh)/ϕψ (h and 0 for ϕψ = 0). No truncation error: in adhesion the march is exact
    to round-off and the nodes carry only the interpolation's error."""
    wx = zx + X0
    wy = zy + Y0
    dx = sx - 1.0
    return (c * wx - s * wy - X1 + dx * f1h - sy * f2h, s * wx + c * wy - Y1 + dx * f2h + sy * f1h)


@njit(cache=True, nogil=True, inline="always")
def _step_terms(pp, hs):  # pragma: no cover
    """cos, sin ϕψh and sin(ϕψh)/ϕψ, (1 − cos ϕψh)/ϕψ without cancellation (h f1, h f2)."""
    th = pp * hs
    c = math.cos(th)
    s = math.sin(th)
    if abs(th) < 1e-4:
        f1 = 1.0 - th * th / 6.0
        f2 = th / 2.0 - th * th * th / 24.0
    else:
        f1 = s / th
        f2 = (1.0 - c) / th
    return c, s, hs * f1, hs * f2


# per sample: ux, uy (m), excess (Pa), limit ratio |K u|/q if sliding (else 0), 1 if sliding, and
# the return correction u − t (m, 0 in adhesion) of the step that led there with its length h (m):
# what the next BDF2 step of the bristle reads (:func:`bdf2_coefficients`)
NS = 8


@njit(cache=True, nogil=True, inline="always")
def rotates(fk, pg, pp, kx, ky):  # pragma: no cover
    """Whether the sliding direction can rotate along the arcs (spin or an anisotropic tread) and
    the law takes the BDF2 step there (not the speed-dependent one, as in the classic march)."""
    return fk != VELOCITY and (pg != 0.0 or pp != 0.0 or kx != ky)


@njit(cache=True, nogil=True, inline="always")
def bdf2_step(fk, fw, rx, ry, cx, cy, hp, c, s, hs, q, kx, ky, tol, sl, rot, want_v):  # pragma: no cover
    """The friction step after the exponential trapezoid trial (rx, ry) (m) of a step hs (m) with
    the rotation (c, s) = (cos, sin)(ϕψ hs): with ``rot`` and a previous sliding step of the
    bristle (correction (cx, cy) ≠ 0, of length hp), the BDF2 step (:func:`friction_step2`,
    :func:`bdf2_coefficients`), else the plain one. Returns (ux, uy, excess, sliding, |v̄s|),
    |v̄s| (m/m) only with ``want_v`` (else 0)."""
    v = 0.0
    if rot and (cx != 0.0 or cy != 0.0) and hp > 0.0:
        if hp == hs:  # equal steps (all but the last one of an arc)
            bb = _THIRD
            beta = 2.0 * _THIRD
        else:
            bb, beta = bdf2_coefficients(hs, hp)
        bx = rx + bb * (c * cx - s * cy)
        by = ry + bb * (s * cx + c * cy)
        zx, zy, e, sl = friction_step2(fk, fw, rx, ry, bx, by, True, q, kx, ky, hs, tol, sl)
        if want_v and sl and hs > 0.0:
            v = math.sqrt((zx - bx) ** 2 + (zy - by) ** 2) / (beta * hs)
        return zx, zy, e, sl, v
    zx, zy, e, sl = friction_step(fk, fw, rx, ry, q, kx, ky, hs, tol, sl)
    if want_v and hs > 0.0:
        v = math.sqrt((zx - rx) ** 2 + (zy - ry) ** 2) / hs
    return zx, zy, e, sl, v


@njit(cache=True, nogil=True, inline="always")
def store_sample(S, i, zx, zy, e, q, kx, ky, tol):  # pragma: no cover
    """Sample i's state S[i, :5]: ux, uy (m), excess e (Pa), and where it slides (e > tol on a
    loaded bristle, q > 0 Pa) its limit ratio |K u|/q and 1, else 0 and 0."""
    S[i, 0] = zx
    S[i, 1] = zy
    S[i, 2] = e
    if e > tol and q > 0.0:
        S[i, 3] = math.sqrt((kx * zx) ** 2 + (ky * zy) ** 2) / q
        S[i, 4] = 1.0
    else:
        S[i, 3] = 0.0
        S[i, 4] = 0.0


@njit(cache=True, nogil=True)
def march_arcs(
    smp_first, s_in, s_out, arc_h, px, py, q, sx, sy, pg, pp, kx, ky, fk, fw, tol, S, vs, store_vs
):  # pragma: no cover
    """Steady state along every arc of a family: ζ = 0 at the entry sample (BC (5.2)), then one
    step of (5.4c) (:func:`_exact_step`) and the friction law per sample. Writes S[i] = (ux, uy
    (m), excess (Pa), |K u|/q and 1 where sliding, else 0 and 0, the return correction u − t
    (m) and the step (m)) and, with ``store_vs``, |v̄s| to ``vs``. Where the sliding direction
    can rotate (:func:`rotates`) a sliding sample whose predecessor slid takes the BDF2 step,
    with variable step for a shorter last step to the exit (:func:`bdf2_step`): second order
    along the arcs, as the classic march along its rows.

    The exit sample stands for the limit from inside, which the nodes interpolate. Where the
    pressure vanishes at the exit (3.9: the trailing edge; the whole boundary of the ellipse)
    the friction law degenerates there (any finite μ makes an unloaded bristle slide to u = 0
    however small the trial), so such an exit keeps the trial deflection and the state of the
    step before: the continuation of the inner solution (a node on the edge itself gets u = 0
    from its own zero pressure). "Vanishes" is decided against the pressure a step before
    (EXIT_ZERO), never by the sign of a round-off residue."""
    rot = rotates(fk, pg, pp, kx, ky)
    for k in range(smp_first.shape[0] - 1):
        i0 = smp_first[k]
        i1 = smp_first[k + 1]
        zx = 0.0
        zy = 0.0
        cx = 0.0  # return correction u − t of the previous step (0 in adhesion)
        cy = 0.0
        hp = 0.0  # its step
        sl = False
        S[i0, 0] = 0.0
        S[i0, 1] = 0.0
        S[i0, 2] = -1.0
        for j in range(3, NS):
            S[i0, j] = 0.0
        if store_vs:
            vs[i0] = 0.0
        hs = arc_h[k]
        c, s, f1h, f2h = _step_terms(pp, hs)
        for i in range(i0 + 1, i1):
            if i == i1 - 1:  # the last step to the exit
                hs = (s_out[k] - s_in[k]) - (i1 - i0 - 2) * arc_h[k]
                c, s, f1h, f2h = _step_terms(pp, hs)
            rx, ry = _exact_step(zx, zy, px[i - 1], py[i - 1], px[i], py[i], sx, sy, c, s, f1h, f2h)
            if i == i1 - 1 and q[i] <= EXIT_ZERO * q[i - 1]:
                S[i, 0] = rx
                S[i, 1] = ry
                for j in range(2, NS):
                    S[i, j] = S[i - 1, j]
                if store_vs:
                    vs[i] = vs[i - 1]
                continue
            zx, zy, e, sl, v = bdf2_step(
                fk, fw, rx, ry, cx, cy, hp, c, s, hs, q[i], kx, ky, tol, sl, rot, store_vs
            )
            cx = zx - rx
            cy = zy - ry
            hp = hs
            store_sample(S, i, zx, zy, e, q[i], kx, ky, tol)
            S[i, 5] = cx
            S[i, 6] = cy
            S[i, 7] = hs
            if store_vs:
                vs[i] = v


@njit(cache=True, nogil=True, inline="always")
def add_point(acc, w, x, y, zx, zy, kx, ky, adheres):  # pragma: no cover
    """``acc`` = (Fx, Fy, Mz, adhesion area) plus one quadrature point of weight ``w`` (m²) at
    (x, y) (m) with the deflection (zx, zy) (m): q = K u (2.5), (2.24a), (2.24b); its area
    counts as adhering when ``adheres``."""
    qx = kx * zx
    qy = ky * zy
    return (acc[0] + w * qx, acc[1] + w * qy, acc[2] + w * (x * qy - y * qx),
            acc[3] + (w if adheres else 0.0))  # fmt: skip


@njit(cache=True, nogil=True, inline="always")
def on_own_limit(zx, zy, e, rs, rw, q, kx, ky, tol, mu_s):  # pragma: no cover
    """An interpolated node deflection (m) put on the node's own friction limit: a sliding node
    (excess e > tol) onto |K u| = ratio · q, the ratio |K u|/qz interpolated from the sliding
    samples (``rs``/``rw``; μs without any), an adhering one never beyond μs·q (2.2a); q the
    node's pressure, Pa."""
    n = math.sqrt((kx * zx) ** 2 + (ky * zy) ** 2)
    if e > tol:
        lim = (rs / rw if rw > 1e-12 else mu_s) * q
        if lim <= 0.0 or n == 0.0:
            return 0.0, 0.0
        return zx * lim / n, zy * lim / n
    if n > mu_s * q:
        f = mu_s * q / n if q > 0.0 else 0.0
        return zx * f, zy * f
    return zx, zy


@njit(cache=True, nogil=True)
def to_nodes(
    idx, wt, curv, S, vs_s, sx, sy, pg, pp, qlim, w, px, py, kx, ky, tol, mu_inf, mu_s, store, ux, uy, ex, vs
):  # pragma: no cover
    """Interpolate the samples to the nodes (linear along the arcs, with the curvature
    correction ``curv`` ζ'' of :func:`node_map` in the adhering share of the stencil), put the
    sliding nodes on their own friction limit (the interpolated limit ratio of the sliding
    samples times the node's pressure), and sum the forces (2.24a), (2.24b) with the node
    weights ``w``. Returns (Fx, Fy, Mz, adhesion area).

    ζ'' along the trajectory where the bristle adheres, from (5.4c) and (2.12) (complex
    notation, ϕ = ϕγ + ϕψ): ζ'' = iϕψ ζ' + iϕ x' = −ϕψ² ζ + iϕψ σ − iϕ + ϕ(ϕγ − ϕψ) x."""
    acc = (0.0, 0.0, 0.0, 0.0)
    ph = pg + pp
    p2 = pp * pp
    cx = ph * (pg - pp)
    ns = idx.shape[1]
    for i in range(idx.shape[0]):
        zx = 0.0
        zy = 0.0
        e = 0.0
        rs = 0.0
        rw = 0.0
        for k in range(ns):
            j = idx[i, k]
            c = wt[i, k]
            zx += c * S[j, 0]
            zy += c * S[j, 1]
            e += c * S[j, 2]
            rs += abs(c) * S[j, 3]  # |weights|: a mean of the sliding samples' ratios
            rw += abs(c) * S[j, 4]
        # the curvature correction g ζ'' (one multiply-add on the interpolated ζ), with ζ'' of
        # adhesion: in the share of the stencil that adheres (none where it all slides)
        g = curv[i] * max(0.0, 1.0 - rw)
        m = 1.0 - p2 * g
        zx = zx * m + g * (cx * px[i] - pp * sy)
        zy = zy * m + g * (cx * py[i] + pp * sx - ph)
        if mu_inf:
            e = -1.0
        else:
            zx, zy = on_own_limit(zx, zy, e, rs, rw, qlim[i], kx, ky, tol, mu_s)
        acc = add_point(acc, w[i], px[i], py[i], zx, zy, kx, ky, e <= tol)
        if store:
            v = 0.0
            for k in range(ns):
                v += wt[i, k] * vs_s[idx[i, k]]
            ux[i] = zx
            uy[i] = zy
            ex[i] = e
            vs[i] = v if v > 0.0 else 0.0
    return acc


@njit(cache=True, nogil=True)
def sample_forces(S, q, sw, spx, spy, kx, ky, tol, mu_inf, mu_s):  # pragma: no cover
    """(Fx, Fy, Mz, adhesion area) by (2.24a), (2.24b) on the samples of a family with their
    area weights ``sw`` (m², :func:`sample_weights`): the quadrature in the polar coordinates
    about Cγ, whose bands keep the jump on C3 and the tangencies to the sides on their edges.
    A sample is taken on its own friction limit as a node is (:func:`on_own_limit`): the
    identity inside the patch, where the march left it there, and at an exit whose pressure
    vanishes (3.9) the limit 0 of the stress, where the stored state is the continuation of
    the inner solution (:func:`march_arcs`)."""
    acc = (0.0, 0.0, 0.0, 0.0)
    for i in range(sw.shape[0]):
        zx = S[i, 0]
        zy = S[i, 1]
        e = S[i, 2]
        if mu_inf:
            e = -1.0
        else:
            zx, zy = on_own_limit(zx, zy, e, S[i, 3], S[i, 4], q[i], kx, ky, tol, mu_s)
        acc = add_point(acc, sw[i], spx[i], spy[i], zx, zy, kx, ky, e <= tol)
    return acc


@njit(cache=True, nogil=True)
def steady_batch(sel, sx, sy, pg, pp, smp_first, s_in, s_out, arc_h, spx, spy, q, sw, kx, ky, fk, fw, tol,
                 mu_inf, mu_s, idx, wt, curv, qlim, w, px, py, store, ux_o, uy_o, vs_o, ex_o,
                 out):  # fmt: skip  # pragma: no cover
    """The steady state of the batch points ``sel`` (all of one ϕγ): the march along the arcs,
    the forces on its samples (:func:`sample_forces`, weights ``sw``) and, with ``store``, the
    node fields (:func:`to_nodes`). ``out[ib]`` = (Fx, Fy, Mz, adhesion area)."""
    ns = spx.shape[0]
    S = np.empty((ns, NS))
    vs_s = np.empty(ns if store else 1)
    for t in range(sel.shape[0]):
        ib = sel[t]
        march_arcs(smp_first, s_in, s_out, arc_h, spx, spy, q, sx[ib], sy[ib], pg[ib], pp[ib], kx, ky, fk, fw,
                   tol, S, vs_s, store)  # fmt: skip
        fx, fy, mz, ad = sample_forces(S, q, sw, spx, spy, kx, ky, tol, mu_inf, mu_s)
        if store:
            to_nodes(idx, wt, curv, S, vs_s, sx[ib], sy[ib], pg[ib], pp[ib], qlim, w, px, py, kx, ky, tol,
                     mu_inf, mu_s, store, ux_o[ib], uy_o[ib], ex_o[ib], vs_o[ib])  # fmt: skip
        out[ib, 0] = fx
        out[ib, 1] = fy
        out[ib, 2] = mz
        out[ib, 3] = ad


# ---------------------------------------------------------------------------------------------
# the transient along the arcs (constant ϕγ: the circles are the characteristics (5.22), (5.23))
@njit(cache=True, nogil=True, inline="always")
def _back_coef(pg, h):  # pragma: no cover
    """Coefficients of the exact kinematic step of length −h (5.8b), (5.9a) with constant ϕγ:
    the point h back of (x, y) is (c x + s y + g1, −s x + c y + g2)."""
    c, s, hf1, hf2 = _step_terms(-pg, h)
    return c, s, hf1, -hf2


@njit(cache=True, nogil=True)
def arc_step(
    smp_first,
    s_in,
    s_out,
    H,
    px,
    py,
    q,
    pg,
    pp,
    sxa,
    sya,
    sxb,
    syb,
    dh,
    kx,
    ky,
    fk,
    fw,
    tol,
    S0,
    S1,
    vs,
    sk,
    th_plus,
):  # pragma: no cover
    """One step of the transient on the arcs of a uniform family (samples at s_in + jH and the
    exit), from the state ``S0`` at s_k to ``S1`` at s_k + dh (0 < dh <= H), σ linear from
    (sxa, sya) at s_k to (sxb, syb) at s_k + H, ϕψ constant over the step.

    The bristle at sample j at the end of the step was dh further back along its arc at s_k
    (the arcs are the characteristics (5.22), (5.23)): for dh = H that is sample j − 1 itself;
    otherwise its state is interpolated linearly along the arc and corrected by (I − J) δx for
    the offset δx of the interpolated position from the true one: ζ + x is smooth along an arc
    in the steady part (5.16) (J = 0), and in the part inside since s = 0 (beyond ``sk`` = s_k)
    it holds the start position rotated, ζ + x = ... + Rϕψ(s) x(0) (5.24), whence J = R(θ)
    with θ = ``th_plus`` (∫ϕψ ds − ϕγ s; 0 when the initial state is itself a steady state),
    so that the curvature of the path adds no error. A bristle that
    entered during the step starts from ζ = 0 at the entry (BC (5.2)). Then one step of (5.4c)
    by the exponential trapezoid rule and the friction law's return mapping, as in
    :func:`march_arcs` (also at a zero-pressure exit): where the sliding direction can rotate, a
    bristle that slid at its previous step takes the BDF2 step with that step's correction
    and length (carried in S, interpolated with the state; variable step for dh < H)."""
    ph = pg + pp
    t1 = dh / H
    sx1 = sxa + t1 * (sxb - sxa)
    sy1 = sya + t1 * (syb - sya)
    cr = math.cos(pp * dh)
    sr = math.sin(pp * dh)
    bc, bs, g1, g2 = _back_coef(pg, dh)
    full = dh == H
    rot = rotates(fk, pg, pp, kx, ky)
    for k in range(smp_first.shape[0] - 1):
        i0 = smp_first[k]
        i1 = smp_first[k + 1]
        n = i1 - i0 - 1
        L = s_out[k] - s_in[k]
        S1[i0, 0] = 0.0
        S1[i0, 1] = 0.0
        S1[i0, 2] = -1.0
        for m in range(3, NS):
            S1[i0, m] = 0.0
        vs[i0] = 0.0
        for i in range(i0 + 1, i1):
            j = i - i0
            p = j * H if j < n else L
            src = p - dh
            if src < 0.0:  # entered during the step: ζ = 0 at the entry (BC (5.2))
                hs = p
                t0 = (dh - p) / H
                sx0 = sxa + t0 * (sxb - sxa)
                sy0 = sya + t0 * (syb - sya)
                c2 = math.cos(pp * hs)
                s2 = math.sin(pp * hs)
                zx = 0.0
                zy = 0.0
                X0 = px[i0]
                Y0 = py[i0]
                sl = False
                cx = 0.0
                cy = 0.0
                hp = 0.0
            else:
                hs = dh
                c2 = cr
                s2 = sr
                sx0 = sxa
                sy0 = sya
                if full and j < n:  # exactly the sample behind
                    zx = S0[i - 1, 0]
                    zy = S0[i - 1, 1]
                    X0 = px[i - 1]
                    Y0 = py[i - 1]
                    sl = S0[i - 1, 4] > 0.5
                    cx = S0[i - 1, 5]
                    cy = S0[i - 1, 6]
                    hp = S0[i - 1, 7]
                else:
                    X0 = bc * px[i] + bs * py[i] + g1
                    Y0 = -bs * px[i] + bc * py[i] + g2
                    jj = int(math.floor(src / H))
                    if jj >= n - 1:
                        jj = n - 1
                        f = (src - jj * H) / max(L - jj * H, 1e-300)
                    else:
                        f = src / H - jj
                    f = min(max(f, 0.0), 1.0)
                    ia = i0 + jj
                    ib = ia + 1
                    dx = (1.0 - f) * px[ia] + f * px[ib] - X0
                    dy = (1.0 - f) * py[ia] + f * py[ib] - Y0
                    zx = (1.0 - f) * S0[ia, 0] + f * S0[ib, 0] + dx
                    zy = (1.0 - f) * S0[ia, 1] + f * S0[ib, 1] + dy
                    if src > sk:  # inside since s = 0
                        cj = math.cos(th_plus)
                        sj = math.sin(th_plus)
                        zx -= cj * dx - sj * dy
                        zy -= sj * dx + cj * dy
                    sl = S0[ia if f < 0.5 else ib, 4] > 0.5
                    cx = (1.0 - f) * S0[ia, 5] + f * S0[ib, 5]
                    cy = (1.0 - f) * S0[ia, 6] + f * S0[ib, 6]
                    hp = (1.0 - f) * S0[ia, 7] + f * S0[ib, 7]
            rx, ry = _trapezoid_step(zx, zy, X0, Y0, px[i], py[i], sx0, sy0, sx1, sy1, ph, c2, s2, hs)
            if j == n and q[i] <= 0.0:  # zero-pressure exit: the limit from inside (march_arcs)
                S1[i, 0] = rx
                S1[i, 1] = ry
                for m in range(2, NS):
                    S1[i, m] = S1[i - 1, m]
                vs[i] = vs[i - 1]
                continue
            zx, zy, e, sl, v = bdf2_step(
                fk, fw, rx, ry, cx, cy, hp, c2, s2, hs, q[i], kx, ky, tol, sl, rot, True
            )
            store_sample(S1, i, zx, zy, e, q[i], kx, ky, tol)
            S1[i, 5] = zx - rx
            S1[i, 6] = zy - ry
            S1[i, 7] = hs
            vs[i] = v


@njit(cache=True, nogil=True)
def transient_weights(S, H, first, nstep, arc_len, wc, travel, length, spx, spy, px, py, idx, wt, offx,
                      offy, ext):  # fmt: skip  # pragma: no cover
    """Node weights of the transient at the distance S (m). Along each circle of a node's
    stencil the node's travel Σ is mapped to pos = Σ + (Lc − Ln) β (Ln, Lc: the arc lengths of
    the node and of the circle), linear in Lc so that the map stays smooth across the circles:
    β = 0 up to the travelling edge Σ = S (5.19), which then lies on the samples of every circle
    (S is a multiple of H) and is never interpolated across, rising linearly to β = 1 at the
    exit (the exits fall on each other). Once S exceeds every arc of the stencil the map is the
    steady fraction Σ/L of :func:`node_map` (β = Σ/Ln); a node whose own arc is done while a
    neighbour's is not keeps β = 0 (extrapolated along the arc beyond a shorter circle's exit).
    Writes ``idx``, ``wt`` (n, 8), the offsets of the interpolated sample positions from the
    node (``offx``, ``offy``, m) and ``ext``: True where a circle of the stencil would be
    extrapolated beyond its exit (the travelling edge meets the exits there: the node is best
    traced on its own)."""
    for i in range(first.shape[0]):
        sg = travel[i]
        Ln = length[i]
        ox = -px[i]
        oy = -py[i]
        lmax = Ln
        for c in range(first.shape[1]):
            lmax = max(lmax, arc_len[i, c])
        if S >= lmax:
            beta = sg / Ln if Ln > 0.0 else 0.0
        elif S >= Ln:
            beta = 0.0
        else:
            beta = min(max((sg - S) / (Ln - S), 0.0), 1.0)
        ext[i] = False
        for c in range(first.shape[1]):
            Lc = arc_len[i, c]
            pos = sg + (Lc - Ln) * beta
            if pos > Lc + 1e-9 * H and wc[i, c] != 0.0:
                ext[i] = True
            ns = nstep[i, c]
            m = int(math.floor(pos / H))
            if m > ns - 1:
                m = ns - 1
            if m < 0:
                m = 0
            hm = Lc - m * H if m == ns - 1 else H
            f = (pos - m * H) / max(hm, 1e-300)
            f = max(f, 0.0) if m == ns - 1 else min(max(f, 0.0), 1.0)
            j = first[i, c] + m
            idx[i, 2 * c] = j
            idx[i, 2 * c + 1] = j + 1
            w0 = wc[i, c] * (1.0 - f)
            w1 = wc[i, c] * f
            wt[i, 2 * c] = w0
            wt[i, 2 * c + 1] = w1
            ox += w0 * spx[j] + w1 * spx[j + 1]
            oy += w0 * spy[j] + w1 * spy[j + 1]
        offx[i] = ox
        offy[i] = oy
