"""Transient classic brush theory (book Ch. 4; Sects. 1.2.4, 2.3-2.5).

The governing PDE (4.1) (the classic kinematics (2.15) in the local coordinates (3.5)) reads, in
the adhesion zone (4.2)/(4.45),

    ∂u/∂s + ∂u/∂ξ = σ′(s) + Aϕ(s) (xL(η) − ξ, η)ᵀ,

with the BC u = 0 at the leading edge (2.18)/(4.3), the IC u(ξ, 0) = u0(ξ) (4.4), and the
Coulomb law (2.2a)/(2.2b) with the sliding direction (2.3) in the sliding zone. Its
characteristics are ξ − s = const: a bristle travels one cell h along ξ while the tyre rolls h.

Scheme
------
* Grid (:class:`TransientGrid`): one uniform spacing h = 2a/n_xi for all rows (rows at the
  midpoints of n_eta strips, as in :mod:`patchviz.core.grid`). A row of length ξT(η) holds
  m = floor(ξT/h) full cells and, on the ellipse, one partial last cell of length
  d = ξT − m h < h ending on the trailing edge. On the rectangle (and the thin tyre) the grid is
  exactly the steady solver's grid ``make_grid(params, n_xi, n_eta)``.
* Step: Δs = h, so that every bristle moves by exactly one node: the value at node i at s + h is
  the update of the value at node i − 1 at s (exact transport along the characteristics, no
  interpolation, no numerical diffusion). The update is
  1. the adhesion update of (4.1)/(2.16), integrated exactly along the characteristic:
     Δux = ∫σ′x ds − η ∫ϕ ds,  Δuy = ∫σ′y ds + ∫ϕ(s′) (xL − ξ(s′)) ds′,
     where the integrals of the input program over the step are exact for piecewise-linear
     programs (Gauss-Legendre on the pieces) and ∫σ′ ds = ∫σ ds − (δ(s + h) − δ(s)) exactly;
  2. the exact return mapping of the Coulomb law (2.2)/(2.3), the same as the steady solver's
     (radial return for an isotropic tread, a scalar Newton solve for λ otherwise).
  New bristles enter at ξ = 0 with u = 0 (2.18). On an ellipse row the trailing node ξT is fed
  from node m along the characteristic over the remaining length d: its source value at
  s + h − d is interpolated linearly in s between the old and the new value of node m (exact in
  any steady state, O(h²) in a transient; the bristle then leaves the patch, so the error does
  not propagate).
* Forces and moment (2.24a)/(2.24b) on the undeformed configuration, about O: trapezoid rule
  along ξ split at the sliding edge (2.22) as in the steady solver, strip widths across η. The
  friction bound is the row-normalised pressure, so |Ft| <= μFz holds on every grid.
* Carcass: rigid (σ′ = σ), or compliant as the nonlinear full contact patch (4.45)-(4.49):
  σ′ = σ − dδ/ds (1.13) with δ = S Ft (2.7)-(2.9). Each step solves the two equations
  δ(s + h) = S Ft(δ(s + h)) (Ft depends on δ(s + h) through ∫σ′ ds) by Newton's method with the
  exact Jacobian of the discrete forces (adhesion, return-mapping tangent and the moving split
  of the sliding cell), from a quadratic extrapolation of δ, with step halving if the residual
  grows, in the compiled kernel (about two passes over the patch per step). With a law whose
  adhesion limit depends on the bristle's state (static/kinetic, velocity), Ft(δ) jumps where a
  bristle switches: the first passes go without step halving, and then the states are held
  fixed (an active set) until convergence, updated from the law and iterated on if they differ
  (:func:`_run`, docs/LAWS.md).
* Accuracy: second order in h while the sliding direction is fixed (pure slip), first order when
  it rotates (spin, or σ′ turning under an anisotropic carcass), as for the steady solver.
* Storage: ux, uy of the stored steps (and of the step before each); |v̄s| and the trial excess
  of a step are regenerated bitwise by re-running that step (:meth:`TransientResult.step_fields`).

Edges: the travelling edge (4.6)-(4.9) is ξ = s (where the initial field has been swept out),
on the ellipse the leading edge translated by −s (4.13); its normal velocity is (4.15)/(4.16).
Sliding and adhesion edges are located on every stored step from the trial excess
|K u_trial| − μqz (2.21)/(2.22) (zero of the polynomial through the nearest adhesion nodes),
and their normal velocities (4.23), (4.35), (4.85) are estimated by finite differences from
the stored edges (:meth:`TransientResult.edge_velocity`).

Closed forms used as checks (module functions): the vanishing-sliding transient (4.5), (4.11),
(4.12); the travelling-edge velocity (4.16); the pure-lateral sliding edge (4.28)-(4.31) and
forces from (4.17)-(4.19); the pure-spin sliding edge (4.39)-(4.41).

Book discrepancies found while re-deriving (see the functions' docstrings):
* (4.31) and (4.41) print the sliding-edge velocity with the wrong sign: (4.23)/(4.35) applied
  to (4.27)/(4.36) give v̄ = +∂xS/∂s ê_x = −∂ξS/∂s ê_x, which is also what (4.38) states; for pure
  lateral slip the edge moves forwards (towards the leading edge), v̄ = (|σy|/σcr)/√(1 − 2|σy|s/(aσcr)).
  (4.30) should read v̄ = −a|σy|/(σcr x) ê_x (the extracted text lost the factor −a).
* (4.39)-(4.41) are scrambled in the extracted text: with r = ϕ/ϕcr (0 < r <= 1) they read
  ξS = a − r s + √(a² + r(1 + r)s²), xS = r s − √(a² + r(1 + r)s²), and
  v̄ = ∂xS/∂s = r − r(1 + r)s/√(a² + r(1 + r)s²); the edge lies in (a, 2a] and returns to the
  trailing edge exactly at s = 2a. (4.37)/(4.36) are consistent with this (−∂γS/∂s/∂γS/∂x).
* The rest of Ch. 4 used here checks out: (4.11), (4.12) (in x and in ξ), (4.16) from (4.15)
  with γΣ = xL(y) − x − s (4.13), and (4.49), which follows from dFt/ds = 2bk(σ′ξS − u(ξS)).

Units: SI throughout (m, N, N·m, Pa, 1/m); slips are dimensionless.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from . import pressure
from .grid import PatchGrid, make_grid, strip_loads, validate_grid
from .laws.friction.compiled import VELOCITY, bdf2_trial, return_map2_s, slide_map2_s, unpack
from .params import TyreParams, check_finite
from .result import Edge, Fields, outline_edges
from .steady import adhesion_tolerance, friction_face, march

try:
    from numba import njit
except ImportError as exc:  # pragma: no cover
    raise ImportError("patchviz needs numba for its transient solver: pip install numba") from exc

__all__ = [
    "TransientInput",
    "TransientGrid",
    "InitialField",
    "TransientResult",
    "make_transient_grid",
    "steady_field",
    "solve_transient",
    "travelling_edge_velocity",
    "vanishing_sliding_field",
    "lateral_closed_forces",
    "sliding_edge_lateral",
    "sliding_edge_lateral_velocity",
    "sliding_edge_spin",
    "sliding_edge_spin_velocity",
]

EQUATIONS = (
    "1.13", "2.1", "2.2a", "2.2b", "2.3", "2.5", "2.7", "2.9", "2.16", "2.18", "2.24a", "2.24b",
    "4.1", "4.2", "4.3", "4.4", "4.5", "4.6", "4.9", "4.11", "4.15", "4.16", "4.23", "4.45", "4.46",
    "4.47", "4.49", "4.85", "4.87",
)  # fmt: skip

#: Largest number of node values stored (per field array) before ``store`` must be thinned.
MAX_STORED_NODES = 40_000_000
#: Largest number of steps of one run.
MAX_STEPS = 2_000_000
_GL_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])  # 3-point Gauss-Legendre, exact to degree 5
_GL_W = np.array([5.0, 8.0, 5.0]) / 9.0
_KINDS = ("step", "ramp", "sine", "table")


# ============================================================================ input programs
def _finite(name: str, v: Any, valid: str = "a finite real number") -> float:
    return check_finite(name, v, valid)


def _triple(name: str, v: Any) -> tuple[float, float, float]:
    try:
        vals = tuple(v)
    except TypeError:
        raise ValueError(f"{name} = {v!r} is not a (sigma_x, sigma_y, phi) triple") from None
    if len(vals) != 3:
        raise ValueError(f"{name} = {v!r} has {len(vals)} entries; valid: (sigma_x, sigma_y, phi)")
    return tuple(_finite(f"{name}[{i}]", x) for i, x in enumerate(vals))  # type: ignore[return-value]


def _series(name: str, v: Any, n: int) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} has shape {a.shape}; valid: a scalar or an array of {n} values")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} = {a[~np.isfinite(a)][0]!r} is not finite; valid range: finite numbers")
    return a


@dataclass(frozen=True)
class TransientInput:
    """A slip program σx(s), σy(s) (dimensionless) and ϕ(s) (1/m) over the travelled distance s (m).

    Build it with :meth:`step`, :meth:`ramp`, :meth:`sine`, :meth:`table` or :meth:`from_wheel`;
    :meth:`at` evaluates it (vectorised). The fields are the program's definition:

    kind : "step" | "ramp" | "sine" | "table".
    value : step value, ramp end value, or sine amplitude, (σx, σy, ϕ).
    start : value before the step / at the start of the ramp, or the sine's mean.
    s0 : onset of the step or ramp, m.  length : ramp length or sine wavelength, m.
    phase : sine phase, rad.  s_knots, knots : the table (m; (σx, σy, ϕ) per knot), linear
    between knots and held constant outside.  t_knots : the times (s) of the knots when built
    from a wheel time series (:meth:`from_wheel`), mapping t → s by (2.1).
    """

    kind: str
    value: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    s0: float = 0.0
    length: float = 0.0
    phase: float = 0.0
    s_knots: tuple[float, ...] = ()
    knots: tuple[tuple[float, float, float], ...] = ()
    t_knots: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(f"kind = {self.kind!r} is not valid; valid values: {', '.join(_KINDS)}")
        if self.kind in ("ramp", "sine") and not (self.length > 0.0 and math.isfinite(self.length)):
            name = "length" if self.kind == "ramp" else "wavelength"
            raise ValueError(f"{name} = {self.length!r} is out of range; valid range: > 0 m, finite")
        if self.kind == "table":
            s = np.asarray(self.s_knots, dtype=float)
            if s.size < 1 or len(self.knots) != s.size:
                raise ValueError(
                    f"s has {s.size} knots and the slips {len(self.knots)}; valid: >= 1 knot, same count"
                )
            if np.any(np.diff(s) <= 0.0) or not np.all(np.isfinite(s)):
                raise ValueError(f"s = {list(s)!r} is not strictly increasing; valid: s0 < s1 < ... (m)")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def step(
        cls,
        sigma_x: float = 0.0,
        sigma_y: float = 0.0,
        phi: float = 0.0,
        s0: float = 0.0,
        before: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> TransientInput:
        """Step to (σx, σy, ϕ) at s = s0 (m); ``before`` holds for s < s0. ϕ in 1/m."""
        v = _triple("step", (sigma_x, sigma_y, phi))
        return cls("step", value=v, start=_triple("before", before), s0=_finite("s0", s0))

    @classmethod
    def ramp(
        cls,
        sigma_x: float = 0.0,
        sigma_y: float = 0.0,
        phi: float = 0.0,
        length: float | None = None,
        s0: float = 0.0,
        start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> TransientInput:
        """Linear ramp from ``start`` at s0 to (σx, σy, ϕ) at s0 + length (m), constant outside."""
        if length is None:
            raise ValueError("length = None is out of range; valid range: > 0 m, finite")
        ln = _finite("length", length, "> 0 m, finite")
        if ln <= 0.0:
            raise ValueError(f"length = {length!r} is out of range; valid range: > 0 m, finite")
        v = _triple("ramp", (sigma_x, sigma_y, phi))
        return cls("ramp", value=v, start=_triple("start", start), s0=_finite("s0", s0), length=ln)

    @classmethod
    def sine(
        cls,
        sigma_x: float = 0.0,
        sigma_y: float = 0.0,
        phi: float = 0.0,
        wavelength: float | None = None,
        mean: tuple[float, float, float] = (0.0, 0.0, 0.0),
        phase: float = 0.0,
    ) -> TransientInput:
        """σ(s) = mean + amplitude · sin(2π s/wavelength + phase); amplitudes (σx, σy, ϕ), wavelength in m."""
        if wavelength is None:
            raise ValueError("wavelength = None is out of range; valid range: > 0 m, finite")
        wl = _finite("wavelength", wavelength, "> 0 m, finite")
        if wl <= 0.0:
            raise ValueError(f"wavelength = {wavelength!r} is out of range; valid range: > 0 m, finite")
        v = _triple("sine", (sigma_x, sigma_y, phi))
        return cls("sine", value=v, start=_triple("mean", mean), length=wl, phase=_finite("phase", phase))

    @classmethod
    def table(cls, s: Any, sigma_x: Any = 0.0, sigma_y: Any = 0.0, phi: Any = 0.0) -> TransientInput:
        """Piecewise-linear program through the knots ``s`` (m, strictly increasing); each slip is a
        scalar or one value per knot (ϕ in 1/m). Held constant before the first and after the last knot."""
        sa = np.asarray(s, dtype=float).reshape(-1)
        if sa.size < 1:
            raise ValueError("s = [] has no knots; valid: at least one knot (m)")
        if not np.all(np.isfinite(sa)):
            raise ValueError(f"s = {sa[~np.isfinite(sa)][0]!r} is not finite; valid range: finite (m)")
        if np.any(np.diff(sa) <= 0.0):
            i = int(np.nonzero(np.diff(sa) <= 0.0)[0][0])
            raise ValueError(
                f"s[{i + 1}] = {sa[i + 1]!r} is not above s[{i}] = {sa[i]!r}; valid: strictly increasing (m)"
            )
        n = sa.size
        cols = [_series(nm, v, n) for nm, v in (("sigma_x", sigma_x), ("sigma_y", sigma_y), ("phi", phi))]
        knots = tuple(tuple(float(c[i]) for c in cols) for i in range(n))
        return cls("table", s_knots=tuple(float(x) for x in sa), knots=knots)  # type: ignore[arg-type]

    @classmethod
    def from_wheel(
        cls,
        t: Any,
        Vr: Any = None,
        sigma_x: Any = 0.0,
        sigma_y: Any = 0.0,
        phi: Any = 0.0,
        *,
        VCx: Any = None,
        VCy: Any = None,
        Omega: Any = None,
        psi_dot: Any = 0.0,
        gamma: Any = 0.0,
        Rr: Any = None,
        eps_gamma: float = 0.0,
    ) -> TransientInput:
        """Program from a wheel-kinematics time series (t in s, strictly increasing).

        Either ``Vr`` (rolling speed, m/s, > 0) with the theoretical slips over t, or the
        velocities VCx, VCy (m/s), Omega (rad/s), psi_dot (rad/s), gamma (rad) and Rr (m) from
        which :func:`patchviz.core.slips.slips_from_contact_velocity` gives Vr = ΩRr (1.3),
        σ = −Vs/Vr (1.6) and ϕ = ϕγ + ϕψ (1.7). The time is mapped to the travelled distance by
        s = ∫ Vr dt (2.1) (trapezoid rule, s(t0) = 0); the program is linear in s between samples.
        """
        ta = np.asarray(t, dtype=float).reshape(-1)
        if ta.size < 1 or not np.all(np.isfinite(ta)):
            raise ValueError(f"t = {t!r} is not a finite time series; valid: >= 1 finite times (s)")
        if np.any(np.diff(ta) <= 0.0):
            i = int(np.nonzero(np.diff(ta) <= 0.0)[0][0])
            raise ValueError(
                f"t[{i + 1}] = {ta[i + 1]!r} is not above t[{i}] = {ta[i]!r}; valid: strictly increasing (s)"
            )
        n = ta.size
        velocities = any(v is not None for v in (VCx, VCy, Omega, Rr))
        if velocities:
            if Vr is not None:
                raise ValueError(
                    f"Vr = {Vr!r} given together with wheel velocities; valid: either Vr with slips, "
                    "or VCx, VCy, Omega, Rr (with psi_dot, gamma)"
                )
            missing = [
                nm for nm, v in (("VCx", VCx), ("VCy", VCy), ("Omega", Omega), ("Rr", Rr)) if v is None
            ]
            if missing:
                raise ValueError(
                    f"{missing[0]} = None is missing; valid: give VCx, VCy, Omega and Rr together"
                )
            from . import slips

            cols = [_series(nm, v, n) for nm, v in (("VCx", VCx), ("VCy", VCy), ("Omega", Omega))]
            pd, g = _series("psi_dot", psi_dot, n), _series("gamma", gamma, n)
            rr = _series("Rr", Rr, n)
            th = slips.slips_from_contact_velocity(cols[0], cols[1], cols[2], pd, g, rr, eps_gamma)
            vr = np.asarray(slips.rolling_speed(cols[2], rr), dtype=float).reshape(-1) * np.ones(n)  # (1.3)
            sx = np.asarray(th.sigma_x, dtype=float) * np.ones(n)
            sy = np.asarray(th.sigma_y, dtype=float) * np.ones(n)
            ph = np.asarray(th.phi, dtype=float) * np.ones(n)
        else:
            if Vr is None:
                raise ValueError("Vr = None is missing; valid: rolling speed > 0 m/s (scalar or per sample)")
            vr = _series("Vr", Vr, n)
            sx, sy, ph = (
                _series(nm, v, n) for nm, v in (("sigma_x", sigma_x), ("sigma_y", sigma_y), ("phi", phi))
            )
        if np.any(vr <= 0.0):
            bad = vr[vr <= 0.0][0]
            raise ValueError(f"Vr = {bad!r} is out of range; valid range: > 0 m/s (t → s must be one-to-one)")
        s = np.concatenate([[0.0], np.cumsum(0.5 * (vr[1:] + vr[:-1]) * np.diff(ta))])  # (2.1)
        tab = cls.table(s, sx, sy, ph)
        return cls("table", s_knots=tab.s_knots, knots=tab.knots, t_knots=tuple(float(x) for x in ta))

    # ------------------------------------------------------------------ evaluation
    @cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.s_knots, dtype=float), np.asarray(self.knots, dtype=float).reshape(-1, 3)

    def at(self, s: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(σx, σy, ϕ) at the travelled distances ``s`` (m), each with the shape of ``s``."""
        s = np.asarray(s, dtype=float)
        v = np.asarray(self.value)
        st = np.asarray(self.start)
        if self.kind == "step":
            out = np.where((s >= self.s0)[..., None], v, st)
        elif self.kind == "ramp":
            f = np.clip((s - self.s0) / self.length, 0.0, 1.0)[..., None]
            out = st + f * (v - st)
        elif self.kind == "sine":
            out = st + v * np.sin(2.0 * math.pi * s / self.length + self.phase)[..., None]
        else:
            sk, kn = self._arrays
            out = np.stack([np.interp(s, sk, kn[:, c]) for c in range(3)], axis=-1)
        out = np.broadcast_to(out, s.shape + (3,))
        return out[..., 0].copy(), out[..., 1].copy(), out[..., 2].copy()

    def breakpoints(self) -> np.ndarray:
        """Distances (m) where the program is not smooth (step, ramp ends, table knots)."""
        if self.kind == "step":
            return np.array([self.s0])
        if self.kind == "ramp":
            return np.array([self.s0, self.s0 + self.length])
        if self.kind == "table":
            return self._arrays[0]
        return np.zeros(0)

    def time_at(self, s: Any) -> np.ndarray:
        """Time t (s) at the travelled distance ``s`` (m) for a program built by :meth:`from_wheel`."""
        if not self.t_knots:
            raise ValueError("time_at: this program has no time base; valid: a program from from_wheel()")
        return np.interp(np.asarray(s, dtype=float), self._arrays[0], np.asarray(self.t_knots))

    def step_integrals(self, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Integrals over each step [s_k, s_k+1] of ``edges`` (m): ∫σx ds, ∫σy ds (m), ∫ϕ ds and
        ∫ϕ(s′)(s′ − s_k) ds′ (m), as needed by the exact adhesion update of (4.1)/(2.16).

        Exact for piecewise-linear programs (3-point Gauss-Legendre on the pieces between the
        step edges and the program's breakpoints); O(h⁷) per step for the sine.
        """
        e = np.asarray(edges, dtype=float)
        bp = self.breakpoints()
        bp = bp[(bp > e[0]) & (bp < e[-1])]
        pts = np.union1d(e, bp) if bp.size else e
        lo, hi = pts[:-1], pts[1:]
        k = np.clip(np.searchsorted(e, lo, side="right") - 1, 0, e.size - 2)
        mid, rad = 0.5 * (lo + hi), 0.5 * (hi - lo)
        x = mid[:, None] + rad[:, None] * _GL_X[None, :]
        sx, sy, ph = self.at(x)
        w = rad[:, None] * _GL_W[None, :]
        n = e.size - 1
        ix = np.bincount(k, (w * sx).sum(1), n)
        iy = np.bincount(k, (w * sy).sum(1), n)
        j0 = np.bincount(k, (w * ph).sum(1), n)
        j1 = np.bincount(k, (w * ph * (x - e[k][:, None])).sum(1), n)
        return ix, iy, j0, j1


# ============================================================================ grid
@dataclass(frozen=True, eq=False)
class TransientGrid:
    """Transient grid: uniform node spacing h (m) on every row; arrays (n_eta,) per row or
    (n_eta, n_nodes) per node, padded after each row's trailing node by copies of it.

    n_full : full cells of each row.  partial : length d (m) of the partial last cell (0 if none).
    row_nodes : nodes of each row (n_full + 1, + 1 with a partial cell).  xi, x, y : node
    coordinates (3.5), m.  qz : pressure (3.9), Pa.  qz_march : the row-normalised bound used by
    the solver (the row's discrete load equals its strip load).  weights : node area weights
    (trapezoid along ξ times the strip width), m².
    """

    params_key: tuple
    n_xi: int
    n_eta: int
    h: float
    eta: np.ndarray
    width: np.ndarray
    xL: np.ndarray
    xiT: np.ndarray
    n_full: np.ndarray
    partial: np.ndarray
    row_nodes: np.ndarray
    xi: np.ndarray
    x: np.ndarray
    y: np.ndarray
    qz: np.ndarray
    qz_march: np.ndarray
    weights: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.qz.shape  # type: ignore[return-value]

    @property
    def valid(self) -> np.ndarray:
        """True on the real nodes (False on the padding)."""
        return np.arange(self.shape[1])[None, :] < self.row_nodes[:, None]

    def steady_view(self) -> PatchGrid:
        """The rows as a :class:`PatchGrid` for the steady solver: spacing h on every row, nodes
        0..n_full (the bound is 0 beyond n_full, where the values are not used)."""
        nn = self.shape[1]
        q = np.where(np.arange(nn)[None, :] <= self.n_full[:, None], self.qz_march, 0.0)
        xi = np.arange(nn)[None, :] * self.h * np.ones((self.n_eta, 1))
        return PatchGrid(
            nn - 1, self.n_eta, self.eta, self.width, self.xL, self.xiT, np.full(self.n_eta, self.h),
            xi, self.xL[:, None] - xi, self.y, q, q,
        )  # fmt: skip


def _params_key(params: TyreParams) -> tuple:
    return (params.shape, params.a, params.b, params.Fz, params.thin, params.pressure)


def make_transient_grid(params: TyreParams, n_xi: int = 100, n_eta: int = 40) -> TransientGrid:
    """Build the transient grid: h = 2a/n_xi (m) on every row, n_eta rows (1 for the thin tyre).

    On the rectangle and the thin tyre every row has n_xi full cells and the grid is the steady
    solver's ``make_grid(params, n_xi, n_eta)``; on the ellipse a row holds floor(ξT/h) full cells
    and a partial last cell.
    """
    n_xi, n_eta = validate_grid(n_xi, n_eta)
    if params.shape == "rectangular" or params.thin:
        g = make_grid(params, n_xi, n_eta)
        R = g.n_eta
        h = float(g.h[0])
        n_full = np.full(R, n_xi)
        part = np.zeros(R)
        xi, q, qm = g.xi.copy(), g.qz.copy(), g.qz_march.copy()
        eta, width, xL, xiT = g.eta.copy(), g.width.copy(), g.xL.copy(), g.xiT.copy()
    else:
        d = 2.0 * params.b / n_eta
        eta = -params.b + (np.arange(n_eta) + 0.5) * d
        width = np.full(n_eta, d)
        xL = pressure.leading_edge(params, eta)
        xiT = 2.0 * xL
        h = 2.0 * params.a / n_xi
        R = n_eta
        n_full = np.floor(xiT / h + 1e-9).astype(np.int64)
        part = xiT - n_full * h
        part[part < 1e-9 * h] = 0.0
        nn = int((n_full + (part > 0.0)).max()) + 1
        i = np.arange(nn)[None, :]
        xi = np.where(i <= n_full[:, None], i * h, xiT[:, None])
        xi = np.minimum(xi, xiT[:, None])
        xi[np.arange(R), n_full] = np.where(part > 0.0, n_full * h, xiT)
        q = pressure.qz(params, xi, eta[:, None])
        q = np.where(xi >= xiT[:, None], 0.0, q)
        qm = None
    nn = xi.shape[1]
    row_nodes = n_full + 1 + (part > 0.0)
    idx = np.arange(nn)[None, :]
    # trapezoid weights along ξ: full cells of h, the partial cell of d
    wl = np.zeros((R, nn))
    for_cells = (idx >= 1) & (idx < row_nodes[:, None])
    cell = np.where(for_cells, np.diff(np.concatenate([xi[:, :1], xi], 1), axis=1), 0.0)
    wl += 0.5 * cell
    wl[:, :-1] += 0.5 * cell[:, 1:]
    weights = wl * width[:, None]
    if qm is None:
        strip = strip_loads(params, eta, width)
        disc = (q * weights).sum(1)
        scale = np.where(disc > 0.0, strip / np.where(disc > 0.0, disc, 1.0), 1.0)
        qm = q * scale[:, None]
    x = xL[:, None] - xi
    y = np.broadcast_to(eta[:, None], xi.shape).copy()
    arrs = (eta, width, xL, xiT, n_full, part, row_nodes, xi, x, y, q, qm, weights)
    for a in arrs:
        a.setflags(write=False)
    return TransientGrid(_params_key(params), n_xi, len(eta), h, *arrs)


def _resolve_grid(params: TyreParams, grid: Any, n_xi: int, n_eta: int) -> TransientGrid:
    if grid is None:
        return make_transient_grid(params, n_xi, n_eta)
    if isinstance(grid, TransientGrid):
        if grid.params_key != _params_key(params):
            raise ValueError(
                f"grid was built for (shape, a, b, Fz, thin) = {grid.params_key!r}, not for "
                f"{_params_key(params)!r}; valid: make_transient_grid(params, ...) with the same params"
            )
        return grid
    if isinstance(grid, PatchGrid):
        return make_transient_grid(params, grid.n_xi, grid.n_eta)
    raise ValueError(f"grid = {grid!r} is not valid; valid: None, a TransientGrid or a PatchGrid")


# ============================================================================ compiled kernel
@njit(cache=True, nogil=True)
def _pass(
    sx_, sy_, dx_, dy_, ss_, ds_, cs_, cd_, bdf, kx, ky, fkind, fp, tol, h, xL, eta, width, xi, nfull, dl,
    qz, ix, iy, j0, j1, ex, ey, jac, slot, full, ux_o, uy_o, vs_o, ex_o, st_o, fz, frz, res,
):  # fmt: skip  # pragma: no cover
    """One step of length h: node i of dst at s + h from node i − 1 of src at s (exact transport).

    (fkind, fp) is the friction law's compiled face (:func:`return_map2_s`); ss_, ds_ the sliding
    state (1: slid at its last step) of the bristles of src and dst (laws with memory); with
    slot >= 0 and st_o of more than one slot, the new state goes to st_o[slot]. cs_, cd_ (2, R, N)
    are the return corrections u − u_trial of src and dst, read by the BDF2 friction step when
    ``bdf`` (:func:`patchviz.core.laws.friction.compiled.bdf2_trial`).

    ix, iy, j0, j1: ∫σx, ∫σy, ∫ϕ, ∫ϕ(s′ − s) over the step; (ex, ey) = δ(s + h) − δ(s) (m), so
    that ∫σ′ ds = ∫σ ds − (ex, ey) (1.13). res = Fx, Fy, Mz, adhesion area, and, if ``jac``,
    dFt/dδ(s + h) (row-major 2×2). When slot >= 0 the new field goes to ux_o, uy_o[slot], and
    with ``full`` also |v̄s| and the trial excess to vs_o, ex_o[slot].

    ``frz`` (the active set of the compliant-carcass Newton, :func:`_run`): each bristle of dst
    keeps the state fz (R, N) (1: sliding, 0: adhering) whatever the adhesion test says, so
    that Ft(δ) is continuous within the iterations (the laws whose adhesion limit changes with
    the state make it jump where a bristle switches). ds_ then holds the state taken, marked
    2 (held sliding) or −1 (held adhering) where the law itself would switch, and res[8] counts
    those bristles; where there are none the pass equals the free one bitwise.
    """
    nr = qz.shape[0]
    nn = qz.shape[1]
    f0, f1, f2, f3, f4 = unpack(fp)
    unlimited = fkind == 0 and math.isinf(f0)
    speed = fkind == VELOCITY
    keep = st_o.shape[2] == nn  # a state array (not the (1, 1, 1) placeholder)
    fx = 0.0
    fy = 0.0
    mz = 0.0
    aad = 0.0
    nmis = 0
    gxx = 0.0
    gxy = 0.0
    gyx = 0.0
    gyy = 0.0
    rate = j0 / h
    for j in range(nr):
        m = nfull[j]
        d = dl[j]
        xl = xL[j]
        et = eta[j]
        dux = ix - et * j0 - ex  # (4.1)/(2.16) x: ∫σ′x ds − η∫ϕ ds
        duyb = iy - ey - j1 + j0 * xl  # (4.1)/(2.16) y: ∫σ′y ds + ∫ϕ (xL − ξ) ds, less the ξ part
        dst_last = m + 1 if d > 0.0 else m
        dx_[j, 0] = 0.0  # BC (2.18)/(4.3): new bristles enter undeformed
        dy_[j, 0] = 0.0
        ds_[j, 0] = 0.0
        cd_[0, j, 0] = 0.0
        cd_[1, j, 0] = 0.0
        if slot >= 0:
            ux_o[slot, j, 0] = 0.0
            uy_o[slot, j, 0] = 0.0
            if full:
                vs_o[slot, j, 0] = 0.0
                ex_o[slot, j, 0] = 0.0
        pqx = 0.0
        pqy = 0.0
        pe = 0.0
        px = xl
        # derivatives (w.r.t. δ(s + h)) carried from the previous node: dq (2×2), de (2)
        p_qxx = 0.0
        p_qxy = 0.0
        p_qyx = 0.0
        p_qyy = 0.0
        p_ex = 0.0
        p_ey = 0.0
        # du/dδ(s + h) of node m (0 for the leading node, whose value is fixed by (2.18))
        tm_xx = 0.0
        tm_xy = 0.0
        tm_yx = 0.0
        tm_yy = 0.0
        rfx = 0.0
        rfy = 0.0
        rmz = 0.0
        radh = 0.0
        rjxx = 0.0
        rjxy = 0.0
        rjyx = 0.0
        rjyy = 0.0
        for i in range(1, dst_last + 1):
            if i <= m:
                hc = h
                tx = sx_[j, i - 1] + dux
                ty = sy_[j, i - 1] + duyb - j0 * (i - 1) * h
                g_xx = -1.0
                g_xy = 0.0
                g_yx = 0.0
                g_yy = -1.0
                cpx = cs_[0, j, i - 1]
                cpy = cs_[1, j, i - 1]
                slp = ss_[j, i - 1] > 0.0
            else:  # partial last cell (ellipse): along the characteristic from node m over d
                hc = d
                f = d / h
                tx = f * sx_[j, m] + (1.0 - f) * dx_[j, m] + f * dux
                ty = (
                    f * sy_[j, m]
                    + (1.0 - f) * dy_[j, m]
                    + f * (iy - ey)
                    + rate * d * (xl - xi[j, m] - 0.5 * d)
                )
                g_xx = (1.0 - f) * tm_xx - f
                g_xy = (1.0 - f) * tm_xy
                g_yx = (1.0 - f) * tm_yx
                g_yy = (1.0 - f) * tm_yy - f
                cpx = 0.0  # the plain step in the partial cell (its node leaves the patch)
                cpy = 0.0
                slp = ss_[j, m] > 0.0
            qtx = kx * tx
            qty = ky * ty
            qn = math.sqrt(qtx * qtx + qty * qty)
            # adhesion (2.2a) or sliding (2.2b) with (2.3): the friction law's return mapping,
            # BDF2 where the bristle slid at its last step (second order, docs/NUMERICS.md)
            ux, uy, e, slg, t_xx, t_xy, t_yx, t_yy = return_map2_s(
                fkind, f0, f1, f2, f3, f4, tx, ty, cpx, cpy, qz[j, i], kx, ky, hc, tol, slp, jac, bdf
            )
            held = False
            if frz:
                fs = fz[j, i] > 0.0
                if fs != slg:
                    if fs:  # held sliding: the return mapping onto the sliding bound
                        sux, suy, ok, a_, b_, c_, d_ = slide_map2_s(
                            fkind, f0, f1, f2, f3, f4, tx, ty, cpx, cpy, qz[j, i], kx, ky, hc, jac, bdf
                        )
                        if ok:
                            ux, uy, t_xx, t_xy, t_yx, t_yy = sux, suy, a_, b_, c_, d_
                            e = 5e-324  # > 0: sliding in the quadrature (continuous in δ)
                            slg = True
                            held = True
                    else:  # held adhering
                        ux, uy, t_xx, t_xy, t_yx, t_yy = tx, ty, 1.0, 0.0, 0.0, 1.0
                        e = -0.0
                        slg = False
                        held = True
            if held:
                nmis += 1
                ds_[j, i] = 2.0 if slg else -1.0
            else:
                ds_[j, i] = 1.0 if slg else 0.0
            if not jac:
                t_xx = 1.0
                t_xy = 0.0
                t_yx = 0.0
                t_yy = 1.0
            vs = 0.0
            if full and slg:  # |v̄s| (2.3) of the step taken
                if bdf and (cpx != 0.0 or cpy != 0.0) and fkind != VELOCITY:
                    bx, by, hb = bdf2_trial(tx, ty, cpx, cpy, hc)
                    vs = math.sqrt((ux - bx) ** 2 + (uy - by) ** 2) / hb
                else:
                    vs = math.sqrt((ux - tx) ** 2 + (uy - ty) ** 2) / hc
            cd_[0, j, i] = ux - tx
            cd_[1, j, i] = uy - ty
            d_qxx = 0.0
            d_qxy = 0.0
            d_qyx = 0.0
            d_qyy = 0.0
            d_ex = 0.0
            d_ey = 0.0
            qx = kx * ux
            qy = ky * uy
            x = xl - xi[j, i]
            mq = x * qy - et * qx  # (2.24b) on the undeformed configuration
            pm = px * pqy - et * pqx
            a0 = pe <= 0.0
            a1 = e <= 0.0
            if jac:
                # dq = K T G, dqt = K G, de = (K qt/|qt|)ᵀ G
                d_qxx = kx * (t_xx * g_xx + t_xy * g_yx)
                d_qxy = kx * (t_xx * g_xy + t_xy * g_yy)
                d_qyx = ky * (t_yx * g_xx + t_yy * g_yx)
                d_qyy = ky * (t_yx * g_xy + t_yy * g_yy)
                if qn > 0.0 and not unlimited and not held and not (speed and e == 0.0 and not slg):
                    # (e is fixed where a state is held, and for a re-adhering bristle of the
                    # speed law, e = 0 whatever its trial)
                    cx = kx * qtx / qn
                    cy = ky * qty / qn
                else:
                    cx = 0.0
                    cy = 0.0
                d_ex = cx * g_xx + cy * g_yx
                d_ey = cx * g_xy + cy * g_yy
            # cell quadrature (2.24): trapezoid, split at a sliding edge (2.22) inside the cell
            if a0 and not a1:
                den_t = pe - e
                t = pe / den_t
                radh += t * hc
                kqx = pqx + t * (qtx - pqx)
                kqy = pqy + t * (qty - pqy)
                km = (px - t * hc) * kqy - et * kqx
                rfx += 0.5 * hc * (t * pqx + kqx + (1.0 - t) * qx)
                rfy += 0.5 * hc * (t * pqy + kqy + (1.0 - t) * qy)
                rmz += 0.5 * hc * (t * (pm + km) + (1.0 - t) * (km + mq))
                if jac:
                    # C = ½hc [t pq + kq + (1 − t) q], kq = pq + t (qt − pq), t = pe/(pe − e)
                    den2 = den_t * den_t
                    if den2 > 0.0:
                        dtx = (pe * d_ex - e * p_ex) / den2
                        dty = (pe * d_ey - e * p_ey) / den2
                    else:  # a held state at a node (e = ±0 or tiny there): t fixed at 0 or 1
                        dtx = 0.0
                        dty = 0.0
                    dtq_xx = kx * g_xx
                    dtq_xy = kx * g_xy
                    dtq_yx = ky * g_yx
                    dtq_yy = ky * g_yy
                    # d kq = (1 − t) dpq + t dqt + (qt − pq) dt
                    k_xx = (1.0 - t) * p_qxx + t * dtq_xx + (qtx - pqx) * dtx
                    k_xy = (1.0 - t) * p_qxy + t * dtq_xy + (qtx - pqx) * dty
                    k_yx = (1.0 - t) * p_qyx + t * dtq_yx + (qty - pqy) * dtx
                    k_yy = (1.0 - t) * p_qyy + t * dtq_yy + (qty - pqy) * dty
                    rjxx += 0.5 * hc * ((pqx - qx) * dtx + t * p_qxx + k_xx + (1.0 - t) * d_qxx)
                    rjxy += 0.5 * hc * ((pqx - qx) * dty + t * p_qxy + k_xy + (1.0 - t) * d_qxy)
                    rjyx += 0.5 * hc * ((pqy - qy) * dtx + t * p_qyx + k_yx + (1.0 - t) * d_qyx)
                    rjyy += 0.5 * hc * ((pqy - qy) * dty + t * p_qyy + k_yy + (1.0 - t) * d_qyy)
            else:  # no sliding edge inside the cell: plain trapezoid
                if a0:
                    radh += hc
                elif a1:
                    radh += (1.0 - pe / (pe - e)) * hc
                rfx += 0.5 * hc * (pqx + qx)
                rfy += 0.5 * hc * (pqy + qy)
                rmz += 0.5 * hc * (pm + mq)
                if jac:
                    rjxx += 0.5 * hc * (p_qxx + d_qxx)
                    rjxy += 0.5 * hc * (p_qxy + d_qxy)
                    rjyx += 0.5 * hc * (p_qyx + d_qyx)
                    rjyy += 0.5 * hc * (p_qyy + d_qyy)
            if jac:
                p_qxx = d_qxx
                p_qxy = d_qxy
                p_qyx = d_qyx
                p_qyy = d_qyy
                p_ex = d_ex
                p_ey = d_ey
                if i == m:  # du/dδ = T G
                    tm_xx = t_xx * g_xx + t_xy * g_yx
                    tm_xy = t_xx * g_xy + t_xy * g_yy
                    tm_yx = t_yx * g_xx + t_yy * g_yx
                    tm_yy = t_yx * g_xy + t_yy * g_yy
            pqx = qx
            pqy = qy
            pe = e
            px = x
            dx_[j, i] = ux
            dy_[j, i] = uy
            if slot >= 0:
                ux_o[slot, j, i] = ux
                uy_o[slot, j, i] = uy
                if keep:
                    st_o[slot, j, i] = 1.0 if slg else 0.0
                if full:
                    vs_o[slot, j, i] = vs
                    ex_o[slot, j, i] = e
        if slot >= 0:
            if keep:
                st_o[slot, j, 0] = 0.0
            for i in range(dst_last + 1, nn):  # padding: copies of the trailing node
                if keep:
                    st_o[slot, j, i] = st_o[slot, j, dst_last]
                ux_o[slot, j, i] = ux_o[slot, j, dst_last]
                uy_o[slot, j, i] = uy_o[slot, j, dst_last]
                if full:
                    vs_o[slot, j, i] = vs_o[slot, j, dst_last]
                    ex_o[slot, j, i] = ex_o[slot, j, dst_last]
        for i in range(dst_last + 1, nn):
            ds_[j, i] = ds_[j, dst_last]
            cd_[0, j, i] = cd_[0, j, dst_last]
            cd_[1, j, i] = cd_[1, j, dst_last]
        w = width[j]
        fx += rfx * w
        fy += rfy * w
        mz += rmz * w
        aad += radh * w
        gxx += rjxx * w
        gxy += rjxy * w
        gyx += rjyx * w
        gyy += rjyy * w
    res[0] = fx
    res[1] = fy
    res[2] = mz
    res[3] = aad
    res[4] = gxx
    res[5] = gxy
    res[6] = gyx
    res[7] = gyy
    if frz:
        res[8] = nmis


@njit(cache=True, nogil=True)
def _run(
    u0x, u0y, s0, c0, bdf, kx, ky, fkind, fp, tol, h, xL, eta, width, xi, nfull, dl, qz, IX, IY, J0, J1,
    compliant, sxc, syc, d0x, d0y, slots, ux_o, uy_o, st_o, out, iters, maxit, stick,
):  # fmt: skip  # pragma: no cover
    """March all steps. out[k] = Fx, Fy, Mz, adhesion area, δx, δy at s_k (k >= 1); iters[k] =
    Newton passes of step k. Compliant carcass (4.45)-(4.49): solve δ = S Ft(δ) each step.
    The fields of the steps with slots[k] >= 0 go to ux_o, uy_o (and the sliding state to st_o
    when it has slots; |v̄s| and the excess are regenerated on demand by :func:`_pass` from the
    previous steps' fields). c0 (2, R, N): the return corrections of the initial field (read by
    the BDF2 step when ``bdf``).

    ``stick``: the law's adhesion limit depends on the bristle's state (μs to break away, μk to
    keep sliding), so that Ft(δ) jumps where a bristle switches. The Newton then takes up to
    ``_FREE`` passes with the states the law gives (without backtracking, which a jump defeats),
    then holds the states of the last one fixed (an active set, :func:`_pass` with ``frz``), converges
    on the continuous problem and adopts the states the law gives there; it iterates on when
    they differ (at most ``_ROUNDS`` times, after which the held states stay and the step is
    still in equilibrium, δ = S Ft(δ))."""
    dm = np.empty((1, 1, 1))
    fz = s0.copy() if stick else np.empty((1, 1))
    ax = u0x.copy()
    ay = u0y.copy()
    bx = np.empty_like(ax)
    by = np.empty_like(ay)
    sa = s0.copy()
    sb = np.empty_like(sa)
    ca = c0.copy()
    cb = np.empty_like(ca)
    res = np.zeros(9)
    n = IX.shape[0]
    dx = d0x
    dy = d0y
    dx1 = d0x
    dy1 = d0y
    dx2 = d0x
    dy2 = d0y
    for k in range(n):
        slot = slots[k + 1]
        if not compliant:
            _pass(ax, ay, bx, by, sa, sb, ca, cb, bdf, kx, ky, fkind, fp, tol, h, xL, eta, width, xi, nfull,
                  dl, qz, IX[k], IY[k], J0[k], J1[k], 0.0, 0.0, False, slot, False, ux_o, uy_o, dm, dm, st_o,
                  fz, False, res)  # fmt: skip
            iters[k + 1] = 1
            Dx = 0.0
            Dy = 0.0
        else:
            # predictor: quadratic (then linear) extrapolation of δ
            if k >= 2:
                Dx = 3.0 * (dx - dx1) + dx2
                Dy = 3.0 * (dy - dy1) + dy2
            elif k == 1:
                Dx = 2.0 * dx - dx1
                Dy = 2.0 * dy - dy1
            else:
                Dx = dx
                Dy = dy
            tolD = 1e-11 * (abs(dx) + abs(dy) + h)
            rprev = math.inf
            px_ = Dx
            py_ = Dy
            sxp = 0.0
            syp = 0.0
            it = 0
            frz = False
            rounds = 0
            nbt = 0
            while True:
                _pass(ax, ay, bx, by, sa, sb, ca, cb, bdf, kx, ky, fkind, fp, tol, h, xL, eta, width, xi,
                      nfull, dl, qz, IX[k], IY[k], J0[k], J1[k], Dx - dx, Dy - dy, True, slot, False, ux_o,
                      uy_o, dm, dm, st_o, fz, frz, res)  # fmt: skip
                it += 1
                free = stick and not frz
                if free and it >= _FREE:  # hold the states of this pass from now on
                    fz[:, :] = sb
                    frz = True
                    res[8] = 0.0
                # residual of (2.9): R = δ − S Ft(δ); Jacobian I − S dFt/dδ
                rx = Dx - sxc * res[0]
                ry = Dy - syc * res[1]
                rn = abs(rx) + abs(ry)
                if rn > rprev * (1.0 + 1e-9) and it < maxit and not free and (not stick or nbt < _HALVINGS):
                    # residual grew: halve the last Newton step (backtracking)
                    nbt += 1
                    sxp *= 0.5
                    syp *= 0.5
                    Dx = px_ + sxp
                    Dy = py_ + syp
                    continue
                a11 = 1.0 - sxc * res[4]
                a12 = -sxc * res[5]
                a21 = -syc * res[6]
                a22 = 1.0 - syc * res[7]
                det = a11 * a22 - a12 * a21
                stx = -(a22 * rx - a12 * ry) / det
                sty = -(-a21 * rx + a11 * ry) / det
                stn = abs(stx) + abs(sty)
                if frz and res[8] > 0.0 and it < maxit and rounds < _ROUNDS and stn <= _NEAR * tolD:
                    # (nearly) converged with held states the law would switch: adopt the law's
                    # states at this δ and iterate on
                    rounds += 1
                    _adopt(sb, fz)
                    rprev = math.inf
                    sxp = 0.0
                    syp = 0.0
                    Dx += stx
                    Dy += sty
                    px_ = Dx
                    py_ = Dy
                    continue
                if stn <= tolD or it >= maxit:
                    if frz and res[8] > 0.0:
                        _settle(sb)  # the held states stay (marks cleared)
                    break
                rprev = rn
                px_ = Dx
                py_ = Dy
                sxp = stx
                syp = sty
                Dx += stx
                Dy += sty
            iters[k + 1] = it
            dx2 = dx1
            dy2 = dy1
            dx1 = dx
            dy1 = dy
            dx = Dx
            dy = Dy
        out[k + 1, 0] = res[0]
        out[k + 1, 1] = res[1]
        out[k + 1, 2] = res[2]
        out[k + 1, 3] = res[3]
        out[k + 1, 4] = Dx
        out[k + 1, 5] = Dy
        tx_ = ax
        ty_ = ay
        ax = bx
        ay = by
        bx = tx_
        by = ty_
        ts_ = sa
        sa = sb
        sb = ts_
        tc_ = ca
        ca = cb
        cb = tc_
    u0x[:, :] = ax
    u0y[:, :] = ay
    s0[:, :] = sa
    c0[:, :, :] = ca


# The compliant-carcass Newton with a law whose limit depends on the state (:func:`_run`): the
# free passes (the states the law gives) before the states are held, the active-set updates per
# step, the Newton step (in units of the tolerance) below which the states the law gives are
# adopted, and the step halvings per step (the law's own switches that no held state removes,
# such as the BDF2 step's re-adhesion test, can still make the residual jump).
_FREE = 4
_ROUNDS = 4
_NEAR = 1e4
_HALVINGS = 8


@njit(cache=True, nogil=True)
def _adopt(ds, fz):  # pragma: no cover
    """fz = the states the law gives (ds of a held pass: 2 / −1 where it would switch)."""
    for j in range(ds.shape[0]):
        for i in range(ds.shape[1]):
            v = ds[j, i]
            fz[j, i] = 0.0 if v == 2.0 else (1.0 if v == -1.0 else v)


@njit(cache=True, nogil=True)
def _settle(ds):  # pragma: no cover
    """ds = the states taken (1 sliding, 0 adhering), the marks of a held pass cleared."""
    for j in range(ds.shape[0]):
        for i in range(ds.shape[1]):
            v = ds[j, i]
            if v == 2.0:
                ds[j, i] = 1.0
            elif v == -1.0:
                ds[j, i] = 0.0


# ============================================================================ initial conditions
@dataclass(frozen=True, eq=False)
class InitialField:
    """A given initial deflection u_t0 (4.4) on the nodes of a :class:`TransientGrid`.

    ux, uy : (n_eta, n_nodes) arrays, m (padding ignored). It must satisfy |K u0| <= μqz (4.21)
    (hence u0 = 0 at the leading edge). A compliant carcass starts in equilibrium with it,
    δ(0) = S Ft(u0) (2.7)-(2.9).
    """

    ux: np.ndarray
    uy: np.ndarray

    @classmethod
    def from_function(cls, grid: TransientGrid, fun: Callable[[np.ndarray, np.ndarray], Any]) -> InitialField:
        """Sample ``fun(xi, eta) -> (ux, uy)`` (m) on the grid nodes (ξ, η in m)."""
        ux, uy = fun(grid.xi, grid.y)
        return cls(np.broadcast_to(np.asarray(ux, float), grid.shape).copy(),
                   np.broadcast_to(np.asarray(uy, float), grid.shape).copy())  # fmt: skip

    @classmethod
    def cattaneo(
        cls,
        params: TyreParams,
        grid: TransientGrid,
        c: float = 0.5,
        direction: tuple[float, float] = (0.0, 1.0),
    ) -> InitialField:
        """Cattaneo-like initial stress (Fig. 4.2) along ``direction``: q0 = μ(qz − qi), where qi is
        the parabola of the same curvature as the bound on the centred fraction ``c`` of each row
        (0 < c < 1). Hence q0 = μqz (limit friction) near both edges and a plateau
        μ(qz*/a²)(ξT/2)²(1 − c²) in the middle; it satisfies (4.21)."""
        c = _finite("c", c, "0 < c < 1")
        if not 0.0 < c < 1.0:
            raise ValueError(f"c = {c!r} is out of range; valid range: 0 < c < 1")
        dx, dy = (_finite(f"direction[{i}]", v) for i, v in enumerate(direction))
        nrm = math.hypot(dx, dy)
        if nrm == 0.0:
            raise ValueError("direction = (0, 0) is not valid; valid: a nonzero (x, y) vector")
        if math.isinf(params.mu):
            raise ValueError("mu = inf: Cattaneo-like initial conditions need a finite friction coefficient")
        half = 0.5 * grid.xiT[:, None]
        curv = grid.qz_march / np.where(grid.qz > 0.0, grid.qz, 1.0)  # row scale of the bound
        qs = params.qz_star / params.a**2 * curv
        qi = qs * np.clip((c * half) ** 2 - (grid.xi - half) ** 2, 0.0, None)
        q0 = params.mu * np.clip(grid.qz_march - qi, 0.0, None)
        q0[:, 0] = 0.0
        ux = q0 * dx / nrm / params.kx
        uy = q0 * dy / nrm / params.ky
        return cls(ux, uy)


def _trapezoid_forces(params: TyreParams, grid: TransientGrid, ux: np.ndarray, uy: np.ndarray) -> np.ndarray:
    """(Fx, Fy, Mz) of a field by the trapezoid rule (2.24a)/(2.24b), N and N·m."""
    w = np.where(grid.valid, grid.weights, 0.0)
    qx, qy = params.kx * ux, params.ky * uy
    return np.array([(w * qx).sum(), (w * qy).sum(), (w * (grid.x * qy - grid.y * qx)).sum()])


def _const_integrals(h: float, sx: float, sy: float, ph: float) -> tuple[float, float, float, float]:
    return sx * h, sy * h, ph * h, 0.5 * ph * h * h


_NO_STATE = np.zeros((1, 1, 1))
_NO_HELD = np.zeros((1, 1))


def _holds(fkind: int, fp: np.ndarray) -> bool:
    """The law's adhesion limit changes with the bristle's state (μs > μk): the compliant
    Newton holds the states during its iterations (:func:`_run`)."""
    if fkind == 1:
        return bool(fp[0] > fp[1])
    if fkind == VELOCITY:
        return bool(fp[0] > fp[1] and math.isfinite(fp[2]))
    return False


def _rotating(params: TyreParams, ph: np.ndarray, sig: np.ndarray | None = None) -> bool:
    """Whether the sliding direction can rotate (then the BDF2 friction step is used, as in
    :func:`patchviz.core.steady.march`): an anisotropic tread, spin, a compliant carcass, or a
    slip σ (rows of ``sig``, the program's step integrals) whose direction changes."""
    if params.kx != params.ky or np.any(np.asarray(ph) != 0.0) or not params.rigid_carcass:
        return True
    if sig is None or sig.shape[0] < 2:
        return False
    n = np.hypot(sig[:, 0], sig[:, 1])
    k = int(np.argmax(n))
    cross = sig[:, 0] * sig[k, 1] - sig[:, 1] * sig[k, 0]
    return bool(np.any(np.abs(cross) > 1e-12 * n * max(n[k], 1e-300)))


def _steady_state(
    params: TyreParams, grid: TransientGrid, sx: float, sy: float, ph: float, Vr: float | None = None
) -> tuple[np.ndarray, ...]:
    """(ux, uy, vs, excess) (K = 1 slot arrays squeezed), res (Fx, Fy, Mz, adhesion area) and the
    sliding state of the nodes."""
    r = march(params, sx, sy, ph, grid.steady_view(), store=True, Vr=Vr)
    ux = np.ascontiguousarray(r["ux"], dtype=float)
    uy = np.ascontiguousarray(r["uy"], dtype=float)
    bx, by = np.empty_like(ux), np.empty_like(uy)
    res = np.zeros(8)
    o = [np.empty((1,) + grid.shape) for _ in range(4)]
    st = (np.asarray(r["excess"]) > 0.0).astype(float)
    sb = np.empty_like(st)
    c = np.ascontiguousarray(np.stack([r["cx"], r["cy"]]), dtype=float)
    cb = np.empty_like(c)
    _pass(ux, uy, bx, by, st, sb, c, cb, _rotating(params, np.array([ph])), float(params.kx),
          float(params.ky), *friction_face(params, Vr), adhesion_tolerance(params), grid.h, grid.xL,
          grid.eta, grid.width, grid.xi, grid.n_full, grid.partial, grid.qz_march,
          *_const_integrals(grid.h, sx, sy, ph), 0.0, 0.0, False, 0, True, o[0], o[1], o[2], o[3],
          _NO_STATE, _NO_HELD, False, res)  # fmt: skip
    return o[0][0], o[1][0], o[2][0], o[3][0], res[:4].copy(), sb, cb


def steady_field(
    params: TyreParams,
    grid: TransientGrid,
    sigma_x: float,
    sigma_y: float,
    phi: float,
    Vr: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steady-state field (ux, uy) (m) of constant slips on the transient grid, and its
    (Fx, Fy, Mz) (N, N·m).

    The steady solver (:func:`patchviz.core.steady.march`) marches the rows on
    ``grid.steady_view()`` (on the rectangle: the steady solver's own grid); one transient step
    with the same constant slips then fills the partial last cells of the ellipse and gives the
    forces with the transient quadrature (the field is unchanged by it: it is steady).
    """
    sx, sy, ph = (_finite(n, v) for n, v in (("sigma_x", sigma_x), ("sigma_y", sigma_y), ("phi", phi)))
    ux, uy, _, _, res, _, _ = _steady_state(params, grid, sx, sy, ph, Vr)
    return ux, uy, res[:3].copy()


def _pad_rows(grid: TransientGrid, a: np.ndarray) -> None:
    last = grid.row_nodes - 1
    pad = ~grid.valid
    a[pad] = np.broadcast_to(a[np.arange(a.shape[0]), last][:, None], a.shape)[pad]


# ============================================================================ result
def _edge_crossings(
    grid: TransientGrid,
    excess: np.ndarray,
    kind: str,
    s: float = -1.0,
    u: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, ...]:
    """Rows, rank and ξ (m) of the sliding (e crosses 0 upwards along ξ) or adhesion (downwards)
    edge crossings (2.22) of the trial excess e = |K u_trial| − μqz on the nodes.

    On adhesion nodes e samples the adhesion solution's excess γS (2.21) exactly; on the sliding
    node next to the edge it does only if that bristle was adhering one step earlier, which fails
    when the edge moves backwards. The crossing is therefore the zero, inside the cell, of the
    polynomial through the (up to) three nearest adhesion nodes on the same side of the
    travelling edge ξ = s (where the adhesion solution has a kink (4.10)) and, given the field
    ``u``, with q in the same half-plane as at the nearest node (|q| has a kink where q = 0):
    exact for the parabolic pressure away from those kinks; with a single adhesion node, the
    linear interpolation across the cell.
    """
    valid = grid.valid
    e = np.where(valid, excess, -np.inf if kind == "sliding" else np.inf)
    slide = e > 0.0
    cross = (~slide[:, :-1] & slide[:, 1:]) if kind == "sliding" else (slide[:, :-1] & ~slide[:, 1:])
    cross &= valid[:, 1:]
    rows, cols = np.nonzero(cross)
    nn = e.shape[1]
    xi0, xi1 = grid.xi[rows, cols], grid.xi[rows, cols + 1]
    e0, e1 = e[rows, cols], e[rows, cols + 1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = np.where(np.isfinite(e0) & np.isfinite(e1) & (e0 != e1), e0 / (e0 - e1), 0.5)
        xi = xi0 + np.clip(t, 0.0, 1.0) * (xi1 - xi0)
        # adhesion-side nodes, nearest first
        step = -1 if kind == "sliding" else 1
        first = cols if kind == "sliding" else cols + 1
        idx = [first + step * q for q in range(3)]
        side0 = grid.xi[rows, first] >= s
        ok = np.ones(rows.size, dtype=bool)
        npts = np.zeros(rows.size, dtype=np.int64)
        for q in range(3):
            iq = idx[q]
            inside = (iq >= 0) & (iq < nn)
            ic = np.clip(iq, 0, nn - 1)
            ok &= inside & valid[rows, ic] & ~slide[rows, ic] & np.isfinite(e[rows, ic])
            ok &= (grid.xi[rows, ic] >= s) == side0
            if u is not None and q > 0:
                i0 = np.clip(idx[0], 0, nn - 1)
                ok &= u[0][rows, ic] * u[0][rows, i0] + u[1][rows, ic] * u[1][rows, i0] > 0.0
            if q > 0:
                ok &= grid.xi[rows, ic] != grid.xi[rows, np.clip(idx[q - 1], 0, nn - 1)]
            npts += ok
        xs = [grid.xi[rows, np.clip(i, 0, nn - 1)] for i in idx]
        es = [e[rows, np.clip(i, 0, nn - 1)] for i in idx]
        d01 = (es[1] - es[0]) / (xs[1] - xs[0])
        d12 = (es[2] - es[1]) / (xs[2] - xs[1])
        d012 = np.where(npts >= 3, (d12 - d01) / (xs[2] - xs[0]), 0.0)
        use = (npts >= 2) & np.isfinite(d01) & np.isfinite(d012)
        x = xi.copy()
        for _ in range(8):  # Newton on p(x) = e0 + d01 (x − x0) + d012 (x − x0)(x − x1)
            pv = es[0] + d01 * (x - xs[0]) + d012 * (x - xs[0]) * (x - xs[1])
            dp = d01 + d012 * (2.0 * x - xs[0] - xs[1])
            x = np.clip(np.where(dp != 0.0, x - pv / dp, x), xi0, xi1)
        xi = np.where(use & np.isfinite(x), x, xi)
    first_r = np.searchsorted(rows, rows, side="left")
    rank = np.arange(rows.size) - first_r
    return rows, rank, xi


def _travelling_polyline(params: TyreParams, s: float, n: int = 65) -> Edge | None:
    """Travelling edge (4.8), (4.9), (4.13): the leading edge translated by −s, inside the patch."""
    if s >= 2.0 * params.a:
        return None
    if params.shape == "rectangular" or params.thin:
        y = np.array([-params.b, params.b])
        x = np.full(2, params.a - s)
    else:
        ym = params.b * math.sqrt(max(0.0, 1.0 - (s / (2.0 * params.a)) ** 2))
        y = ym * np.cos(np.linspace(math.pi, 0.0, n))
        x = pressure.leading_edge(params, y) - s
    return Edge("travelling", np.column_stack([x, y]))


@dataclass(frozen=True, eq=False)
class TransientResult:
    """Result of :func:`solve_transient` (SI units).

    s : travelled distance of each step, m (n + 1,).  Fx, Fy : N.  Mz : N·m about O (2.24b).
    sigma : input slips (σx, σy) at s (n + 1, 2); phi : input spin, 1/m.
    sigma_prime : transient slips σ′ = σ − dδ/ds (1.13) at s (n + 1, 2) (dδ/ds by second-order
        finite differences; = σ for a rigid carcass).  delta : carcass deflection δ = S Ft (2.9), m.
    adhesion_fraction : share of the patch area in adhesion (2.4a).
    newton_iterations : passes over the patch per step (1 for a rigid carcass).
    stored_steps : indices of the steps whose node fields are stored (K,); the properties
        ux, uy (m), vs (|v̄s|) and excess (|K u_trial| − μqz, Pa; <= 0 in adhesion) are
        (K, n_eta, n_nodes) at those steps.

    Storage: the run keeps ux, uy of the stored steps and of the step before each of them
    (``field_slots`` maps a step to its row of ``field_ux``/``field_uy``, −1 if absent);
    vs and the excess of a step are regenerated exactly (bitwise) by re-running the compiled
    step from the previous field with the recorded inputs ``step_inputs`` (∫σx, ∫σy, ∫ϕ,
    ∫ϕ(s′ − s) per step) and carcass increments.
    """

    params: TyreParams
    program: TransientInput
    grid: TransientGrid
    initial: str
    s: np.ndarray
    Fx: np.ndarray
    Fy: np.ndarray
    Mz: np.ndarray
    sigma: np.ndarray
    phi: np.ndarray
    sigma_prime: np.ndarray
    delta: np.ndarray
    adhesion_fraction: np.ndarray
    newton_iterations: np.ndarray
    stored_steps: np.ndarray
    field_slots: np.ndarray
    field_ux: np.ndarray
    field_uy: np.ndarray
    step_inputs: np.ndarray
    initial_vs: np.ndarray
    initial_excess: np.ndarray
    equations: tuple[str, ...] = EQUATIONS
    field_state: np.ndarray = field(default_factory=lambda: np.empty((0, 1, 1)))
    Vr: float | None = None
    bdf: bool = False
    initial_correction: np.ndarray = field(default_factory=lambda: np.empty((2, 0, 0)))

    @property
    def t(self) -> np.ndarray | None:
        """Time t = s/Vr (s) of the steps when the rolling speed Vr (m/s) is given, else None."""
        return None if self.Vr is None else self.s / self.Vr

    # ------------------------------------------------------------------ stored fields
    def _rows(self) -> np.ndarray:
        return self.field_slots[self.stored_steps]

    def _view(self, a: np.ndarray) -> np.ndarray:
        rows = self._rows()
        if rows.size == a.shape[0] and np.array_equal(rows, np.arange(rows.size)):
            return a
        return a[rows]

    @property
    def ux(self) -> np.ndarray:
        """ux at the stored steps, m (K, n_eta, n_nodes)."""
        return self._view(self.field_ux)

    @property
    def uy(self) -> np.ndarray:
        """uy at the stored steps, m (K, n_eta, n_nodes)."""
        return self._view(self.field_uy)

    def step_fields(self, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ux, uy, vs, excess) of a stored step (index into ``s``)."""
        step = int(step)
        if not 0 <= step < self.s.size or self.field_slots[step] < 0:
            raise ValueError(f"step = {step} has no stored field; valid: one of stored_steps")
        ux = self.field_ux[self.field_slots[step]]
        uy = self.field_uy[self.field_slots[step]]
        if step == 0:
            return ux, uy, self.initial_vs, self.initial_excess
        p, g = self.params, self.grid
        src = self.field_slots[step - 1]
        o = [np.empty((1,) + g.shape) for _ in range(4)]
        bx, by = np.empty(g.shape), np.empty(g.shape)
        st = self.field_state[src] if self.field_state.shape[0] else np.zeros(g.shape)
        c = self._correction(step - 1)
        face = friction_face(p, self.Vr)
        # the states the run's Newton took (held states, :func:`_run`)
        held = self.compliant and self.field_state.shape[0] > 0 and _holds(*face)
        fz = self.field_state[self.field_slots[step]] if held else _NO_HELD
        _pass(self.field_ux[src], self.field_uy[src], bx, by, st, np.empty(g.shape), c, np.empty_like(c),
              self.bdf, float(p.kx), float(p.ky), *face, adhesion_tolerance(p), g.h, g.xL, g.eta, g.width,
              g.xi, g.n_full, g.partial, g.qz_march, *self._step_args(step), False, 0, True, o[0], o[1],
              o[2], o[3], _NO_STATE, fz, held, np.zeros(9))  # fmt: skip
        return ux, uy, o[2][0], o[3][0]

    def _step_args(self, step: int) -> tuple[float, ...]:
        """∫σx, ∫σy, ∫ϕ, ∫ϕ(s′ − s) and the carcass increment (δx, δy) of the step to ``step``."""
        d = self.delta[step] - self.delta[step - 1]
        ex, ey = (float(d[0]), float(d[1])) if self.compliant else (0.0, 0.0)
        return (*(float(v) for v in self.step_inputs[step - 1]), ex, ey)

    def _correction(self, step: int) -> np.ndarray:
        """The return corrections u − u_trial (2, n_eta, n_nodes) of a kept step, which the BDF2
        step after it reads: the one-step trials are regenerated from the field two steps back
        (kept for that when the run uses BDF2) and subtracted from the stored field."""
        g = self.grid
        if not self.bdf:
            return np.zeros((2,) + g.shape)
        if step == 0:
            return self.initial_correction
        p = self.params
        src, dst = self.field_slots[step - 1], self.field_slots[step]
        o = [np.empty((1,) + g.shape) for _ in range(4)]
        c = np.zeros((2,) + g.shape)
        cd = np.empty_like(c)
        st = self.field_state[src] if self.field_state.shape[0] else np.zeros(g.shape)
        _pass(self.field_ux[src], self.field_uy[src], np.empty(g.shape), np.empty(g.shape), st,
              np.empty(g.shape), c, cd, False, float(p.kx), float(p.ky), *friction_face(p, self.Vr),
              adhesion_tolerance(p), g.h, g.xL, g.eta, g.width, g.xi, g.n_full, g.partial, g.qz_march,
              *self._step_args(step), False, 0, False, o[0], o[1], o[2], o[3], _NO_STATE, _NO_HELD,
              False, np.zeros(9))  # fmt: skip
        # u − t = (u_pass − t) + (u_stored − u_pass): the trial does not depend on the correction
        cd[0] += self.field_ux[dst] - o[0][0]
        cd[1] += self.field_uy[dst] - o[1][0]
        return cd

    @cached_property
    def _vs_excess(self) -> tuple[np.ndarray, np.ndarray]:
        K = self.stored_steps.size
        vs = np.empty((K,) + self.grid.shape)
        ex = np.empty((K,) + self.grid.shape)
        for k, step in enumerate(self.stored_steps):
            _, _, vs[k], ex[k] = self.step_fields(step)
        return vs, ex

    @property
    def vs(self) -> np.ndarray:
        """|v̄s| (nondimensional micro-sliding speed (2.3)) at the stored steps (K, n_eta, n_nodes)."""
        return self._vs_excess[0]

    @property
    def excess(self) -> np.ndarray:
        """Trial excess |K u_trial| − μqz (Pa) at the stored steps; <= 0 in adhesion (2.2a)."""
        return self._vs_excess[1]

    # ------------------------------------------------------------------ scalars
    @property
    def Ft(self) -> np.ndarray:
        """|Ft|, N."""
        return np.hypot(self.Fx, self.Fy)

    @property
    def compliant(self) -> bool:
        return not self.params.rigid_carcass

    @property
    def stored_s(self) -> np.ndarray:
        """Travelled distances (m) with stored fields."""
        return self.s[self.stored_steps]

    def _slot(self, s: float) -> int:
        s = _finite("s", s, f"a stored distance in [0, {self.s[-1]:.6g}] m")
        if self.stored_steps.size == 0:
            raise ValueError(
                f"s = {s!r}: no fields were stored (store = 'none'); valid: run with store='all'"
            )
        ss = self.stored_s
        k = int(np.argmin(np.abs(ss - s)))
        if abs(ss[k] - s) > 0.5 * self.grid.h * (1.0 + 1e-9):
            raise ValueError(
                f"s = {s!r} m is not a stored distance; valid: within h/2 = {0.5 * self.grid.h:.3g} m of "
                f"one of the {ss.size} stored s in [{ss[0]:.6g}, {ss[-1]:.6g}] m (nearest {ss[k]:.6g})"
            )
        return k

    # ------------------------------------------------------------------ fields and edges
    def fields_at(self, s: float) -> Fields:
        """Node fields (:class:`Fields`) at the stored step nearest to ``s`` (m, within h/2)."""
        k = self._slot(s)
        g, p = self.grid, self.params
        ux, uy, vs, ex = self.step_fields(self.stored_steps[k])
        return Fields(
            xi=g.xi, eta=g.y, x=g.x, y=g.y, qz=g.qz_march, ux=ux, uy=uy, qx=p.kx * ux, qy=p.ky * uy,
            vs=vs, adhesion=ex <= 0.0,
        )  # fmt: skip

    def edges_at(self, s: float) -> tuple[Edge, ...]:
        """Leading and trailing edges (3.3)/(3.4), the travelling edge (4.9)/(4.13) while s < 2a,
        and the sliding and adhesion edges (2.22) as polylines (x, y) in m, at a stored s."""
        k = self._slot(s)
        sk = float(self.stored_s[k])
        ux, uy, _, excess = self.step_fields(self.stored_steps[k])
        out: list[Edge] = list(outline_edges(self.params))
        tr = _travelling_polyline(self.params, sk)
        if tr is not None:
            out.append(tr)
        g = self.grid
        for kind in ("sliding", "adhesion"):
            rows, rank, xi = _edge_crossings(g, excess, kind, sk, (ux, uy))
            if rows.size == 0:
                continue
            x = g.xL[rows] - xi
            y = g.eta[rows]
            for r_ in range(int(rank.max()) + 1):
                sel = rank == r_
                rr = rows[sel]
                pts = np.column_stack([x[sel], y[sel]])
                for seg in np.split(pts, np.nonzero(np.diff(rr) > 1)[0] + 1):
                    out.append(Edge(kind, seg))
        return tuple(out)

    def edge_positions(self, kind: str = "sliding", rank: int = 0) -> np.ndarray:
        """ξ (m) of an edge on each row at each stored step, (K, n_eta), NaN where there is none.

        kind : "travelling" (ξ = s (4.9), where s < ξT(η)), "sliding" or "adhesion" (the
        ``rank``-th crossing of that kind along ξ, counted from the leading edge).
        """
        g = self.grid
        K = self.stored_steps.size
        out = np.full((K, g.n_eta), np.nan)
        if kind == "travelling":
            ss = self.stored_s[:, None]
            return np.where(ss < g.xiT[None, :], ss + 0.0 * g.xiT[None, :], np.nan)
        if kind not in ("sliding", "adhesion"):
            raise ValueError(f"kind = {kind!r} is not valid; valid values: travelling, sliding, adhesion")
        ux, uy, excess = self.ux, self.uy, self.excess
        for k in range(K):
            rows, rk, xi = _edge_crossings(g, excess[k], kind, float(self.stored_s[k]), (ux[k], uy[k]))
            sel = rk == rank
            out[k, rows[sel]] = xi[sel]
        return out

    def edge_velocity(self, kind: str = "sliding", rank: int = 0) -> np.ndarray:
        """Normal velocity v̄(ν̂) of an edge (nondimensional, per unit s), (K, n_eta, 2) in (x, y),
        estimated by finite differences from the stored edges: with x = xE(y, s) the edge,
        γ = x − xE(y, s) and (4.85)/(4.87), v̄ = −∇γ ∂γ/∂s/|∇γ|² = ∂xE/∂s (1, −∂xE/∂y)/(1 + (∂xE/∂y)²);
        in one dimension this is (4.35)/(4.38), v̄ = ∂xS/∂s. NaN where the edge is absent."""
        if self.stored_steps.size < 2:
            raise ValueError("edge_velocity needs at least 2 stored steps; valid: store='all' or a stride")
        xE = self.grid.xL[None, :] - self.edge_positions(kind, rank)
        ss = self.stored_s
        dxs = np.gradient(xE, ss, axis=0)
        if self.grid.n_eta >= 2:
            dxy = np.gradient(xE, self.grid.eta, axis=1)
        else:
            dxy = np.zeros_like(xE)
        den = 1.0 + dxy * dxy
        return np.stack([dxs / den, -dxs * dxy / den], axis=-1)

    # ------------------------------------------------------------------ export
    def to_dict(self, fields: bool | Sequence[float] = False) -> dict[str, Any]:
        """Plain-Python dict (SI units). ``fields``: True for the fields and edges at every stored
        s, or a sequence of stored s (m)."""
        p = self.params
        d: dict[str, Any] = {
            "s": self.s.tolist(),
            "Fx": self.Fx.tolist(),
            "Fy": self.Fy.tolist(),
            "Mz": self.Mz.tolist(),
            "Ft": self.Ft.tolist(),
            "sigma_x": self.sigma[:, 0].tolist(),
            "sigma_y": self.sigma[:, 1].tolist(),
            "phi": self.phi.tolist(),
            "sigma_prime": self.sigma_prime.tolist(),
            "delta": self.delta.tolist(),
            "adhesion_fraction": self.adhesion_fraction.tolist(),
            "newton_iterations": self.newton_iterations.tolist(),
            "stored_s": self.stored_s.tolist(),
            "step": self.grid.h,
            "grid": [self.grid.n_xi, self.grid.n_eta],
            "compliant": self.compliant,
            "initial": self.initial,
            "sigma_cr": p.sigma_cr,
            "phi_cr": p.phi_cr,
            "C_sigma": p.C_sigma,
            "method": "numerical",
            "model": "transient-march",
            "equations": list(self.equations),
        }
        if fields is not False:
            sel = self.stored_s.tolist() if fields is True else [float(v) for v in fields]  # type: ignore[union-attr]
            d["fields"] = [
                {"s": float(self.stored_s[self._slot(v)]), "fields": self.fields_at(v).to_dict(),
                 "edges": [e.to_dict() for e in self.edges_at(v)]}
                for v in sel
            ]  # fmt: skip
        return d


# ============================================================================ solver
def _store_slots(
    store: Any, n: int, s: np.ndarray, nodes: int, back: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    if store is True or (isinstance(store, str) and store == "all"):
        steps = np.arange(n + 1)
    elif store is False or store is None or (isinstance(store, str) and store == "none"):
        steps = np.zeros(0, dtype=np.int64)
    elif isinstance(store, numbers.Integral):
        if store < 1:
            raise ValueError(
                f"store = {store!r} is out of range; valid: 'all', 'none', an integer stride >= 1 "
                "or a sequence of distances (m)"
            )
        steps = np.unique(np.concatenate([np.arange(0, n + 1, int(store)), [n]]))
    elif isinstance(store, str):
        raise ValueError(
            f"store = {store!r} is not valid; valid: 'all', 'none', an integer stride >= 1 "
            "or a sequence of distances (m)"
        )
    else:
        vals = np.asarray(store, dtype=float).reshape(-1)
        if not np.all(np.isfinite(vals)) or np.any(vals < 0.0) or np.any(vals > s[-1] + 0.5 * (s[1] - s[0])):
            raise ValueError(
                f"store = {list(vals)!r} has distances out of range; valid range: [0, {s[-1]:.6g}] m"
            )
        steps = np.unique(np.clip(np.rint(vals / (s[1] - s[0])).astype(np.int64), 0, n))
    # the ``back`` steps before each stored one are kept too: vs and the excess are regenerated
    # from the step before (and, with BDF2, its return corrections from the one before that)
    keep = steps
    for d in range(1, back + 1):
        keep = np.union1d(keep, steps[steps >= d] - d)
    keep = keep.astype(np.int64)
    if keep.size * nodes > MAX_STORED_NODES:
        raise ValueError(
            f"store = {store!r} keeps {keep.size} steps of {nodes} nodes ({keep.size * nodes} values per "
            f"field); valid: at most {MAX_STORED_NODES}: store a stride (an integer) or fewer distances"
        )
    slots = np.full(n + 1, -1, dtype=np.int64)
    slots[keep] = np.arange(keep.size)
    return slots, steps.astype(np.int64)


def _initial(
    params: TyreParams, grid: TransientGrid, initial: Any, Vr: float | None = None
) -> dict[str, Any]:
    """The initial condition (4.4): fields ux, uy, vs, excess at s = 0, forces (Fx, Fy, Mz),
    adhesion area, carcass deflection δ(0) (None: S Ft(u0), equilibrium (2.9)), the sliding state
    ``st`` (1 where the bristle slides) and a label."""
    shape = grid.shape
    tol = adhesion_tolerance(params)
    lim = np.full(shape, np.inf) if math.isinf(params.mu) else params.friction.mu_static * grid.qz_march
    w = np.where(grid.valid, grid.weights, 0.0)
    bad = ValueError(
        f"initial = {initial!r} is not valid; valid: 'undeformed', ('steady', (sigma_x, sigma_y, phi)) "
        "or an InitialField"
    )
    if isinstance(initial, str):
        if initial != "undeformed":
            raise bad
        z = np.zeros(shape)
        ex = np.full(shape, -np.inf) if math.isinf(params.mu) else -lim - tol
        return dict(ux=z, uy=z.copy(), vs=z.copy(), ex=ex, f=np.zeros(3), aad=float(w.sum()),
                    delta=(0.0, 0.0), label="undeformed", st=np.zeros(shape),
                    c=np.zeros((2,) + shape))  # fmt: skip
    if isinstance(initial, InitialField):
        ux = np.asarray(initial.ux, dtype=float)
        uy = np.asarray(initial.uy, dtype=float)
        for nm, arr in (("initial.ux", ux), ("initial.uy", uy)):
            if arr.shape != shape:
                raise ValueError(f"{nm} has shape {arr.shape}; valid: the grid's node shape {shape}")
        valid = grid.valid
        if not (np.all(np.isfinite(ux[valid])) and np.all(np.isfinite(uy[valid]))):
            raise ValueError("initial field has non-finite values; valid: finite deflections (m)")
        ux, uy = ux.copy(), uy.copy()
        _pad_rows(grid, ux)
        _pad_rows(grid, uy)
        qn = np.hypot(params.kx * ux, params.ky * uy)
        if math.isinf(params.mu):
            ex = np.full(shape, -np.inf)
        else:
            over = valid & (qn > lim * (1.0 + 1e-9) + 10.0 * tol)
            if np.any(over):
                j, i = map(int, np.argwhere(over)[0])
                raise ValueError(
                    f"initial field |K u0| = {qn[j, i]:.6g} Pa at node (row {j}, node {i}) exceeds the "
                    f"friction bound mu*qz = {lim[j, i]:.6g} Pa; valid: |K u0| <= mu*qz everywhere (4.21)"
                )
            ex = np.minimum(qn - lim - tol, 0.0)
        return dict(ux=ux, uy=uy, vs=np.zeros(shape), ex=ex, f=_trapezoid_forces(params, grid, ux, uy),
                    aad=float((w * (ex <= 0.0)).sum()), delta=None, label="field",
                    st=np.zeros(shape), c=np.zeros((2,) + shape))  # fmt: skip
    if isinstance(initial, (tuple, list)) and len(initial) == 2 and isinstance(initial[0], str):
        if initial[0] != "steady":
            raise bad
        sl = _triple("initial steady slips", initial[1])
        ux, uy, vs, ex, res, st, c = _steady_state(params, grid, *sl, Vr=Vr)
        return dict(ux=ux, uy=uy, vs=vs, ex=ex, f=res[:3].copy(), aad=float(res[3]), delta=None,
                    label=f"steady{sl}", st=st, c=c)  # fmt: skip
    raise bad


def solve_transient(
    params: TyreParams,
    program: TransientInput,
    distance: float,
    grid: TransientGrid | PatchGrid | None = None,
    n_xi: int = 100,
    n_eta: int = 40,
    initial: Any = "undeformed",
    store: Any = "all",
    Vr: float | None = None,
) -> TransientResult:
    """Transient classic brush model (Ch. 4) over a travelled distance ``distance`` (m).

    params : the tyre; a compliant carcass (``Cx``, ``Cy`` set) gives the nonlinear full contact
        patch (4.45)-(4.49), otherwise the carcass is rigid (σ′ = σ).
    program : the slip input σ(s), ϕ(s) (:class:`TransientInput`).
    grid : a :class:`TransientGrid` (or a PatchGrid, whose n_xi, n_eta are used); default
        ``make_transient_grid(params, n_xi, n_eta)``. The step is one cell, h = 2a/n_xi; the run
        has ceil(distance/h) steps (it ends at the first multiple of h >= distance).
    initial : "undeformed" (u0 = 0, δ(0) = 0); ("steady", (σx, σy, ϕ)): the steady state of that
        input on the same grid (:func:`steady_field`; a compliant carcass starts at δ = S Ft);
        or an :class:`InitialField` (e.g. Cattaneo-like, Fig. 4.2).
    store : which steps keep their node fields: "all" (default), "none", an integer stride (every
        n-th step, plus the first and last), or a sequence of distances (m).
    Vr : rolling speed, m/s (> 0): read by speed-dependent friction laws; when given the result
        carries the time t = s/Vr (2.1).

    Returns a :class:`TransientResult` (forces in N, Mz in N·m about O, s in m).
    """
    if not isinstance(params, TyreParams):
        raise ValueError(f"params = {params!r} is not valid; valid: a TyreParams")
    if not isinstance(program, TransientInput):
        raise ValueError(
            f"program = {program!r} is not valid; valid: a TransientInput (step, ramp, sine, table)"
        )
    g = _resolve_grid(params, grid, n_xi, n_eta)
    dist = _finite("distance", distance, "> 0 m, finite")
    if dist <= 0.0:
        raise ValueError(f"distance = {distance!r} is out of range; valid range: > 0 m, finite")
    h = g.h
    n = max(1, int(math.ceil(dist / h - 1e-9)))
    if n > MAX_STEPS:
        raise ValueError(
            f"distance = {distance!r} m needs {n} steps of h = {h:.3g} m; valid: at most {MAX_STEPS} steps"
        )
    s = np.arange(n + 1) * h
    IX, IY, J0, J1 = program.step_integrals(s)
    fkind, fp = friction_face(params, Vr)
    ini = _initial(params, g, initial, Vr)
    compliant = not params.rigid_carcass
    Sx = 1.0 / params.Cx if compliant else 0.0  # S = C′⁻¹ (2.9)
    Sy = 1.0 / params.Cy if compliant else 0.0
    f0 = ini["f"]
    if not compliant:
        d0 = (0.0, 0.0)
    elif ini["delta"] is None:
        d0 = (Sx * f0[0], Sy * f0[1])  # carcass in equilibrium with the initial tread field (2.9)
    else:
        d0 = ini["delta"]  # undeformed: δ(0) = 0
    bdf = _rotating(params, J0, np.column_stack([IX, IY]))
    slots, steps = _store_slots(store, n, s, int(np.prod(g.shape)), back=2 if bdf else 1)
    K2 = int((slots >= 0).sum())
    fshape = (max(K2, 1),) + g.shape
    uxs, uys = np.empty(fshape), np.empty(fshape)
    if slots[0] >= 0:
        uxs[0], uys[0] = ini["ux"], ini["uy"]
    out = np.zeros((n + 1, 6))
    out[0, :3] = f0
    out[0, 3] = ini["aad"]
    out[0, 4:] = d0
    iters = np.zeros(n + 1, dtype=np.int64)
    state_x = np.ascontiguousarray(ini["ux"], dtype=float).copy()
    state_y = np.ascontiguousarray(ini["uy"], dtype=float).copy()
    state_s = np.ascontiguousarray(ini["st"], dtype=float).copy()
    memory = fkind != 0
    sts = np.zeros(fshape) if memory else _NO_STATE
    if memory and slots[0] >= 0:
        sts[0] = ini["st"]
    state_c = np.ascontiguousarray(ini["c"], dtype=float).copy()
    _run(
        state_x, state_y, state_s, state_c, bdf, float(params.kx), float(params.ky), fkind, fp,
        adhesion_tolerance(params), h, g.xL, g.eta, g.width, g.xi, g.n_full, g.partial, g.qz_march,
        IX, IY, J0, J1, compliant, Sx, Sy, float(d0[0]), float(d0[1]), slots, uxs, uys, sts, out,
        iters, 50, compliant and _holds(fkind, fp),
    )  # fmt: skip
    area = float(np.where(g.valid, g.weights, 0.0).sum())
    sx_, sy_, ph_ = program.at(s)
    sig = np.column_stack([sx_, sy_])
    delta = out[:, 4:6].copy()
    if compliant and n >= 2:
        ddelta = np.gradient(delta, s, axis=0, edge_order=2)
    elif compliant:
        ddelta = np.repeat(np.diff(delta, axis=0) / h, 2, axis=0)
    else:
        ddelta = np.zeros_like(delta)
    sig_p = sig - ddelta  # (1.13): σ′ = σ − dδ/ds
    if K2 == 0:
        uxs = uys = np.empty((0,) + g.shape)
    field_state = sts if (memory and K2 > 0) else np.empty((0,) + g.shape)
    label = ini["label"]
    return TransientResult(
        params=params, program=program, grid=g, initial=label, s=s, Fx=out[:, 0].copy(),
        Fy=out[:, 1].copy(), Mz=out[:, 2].copy(), sigma=sig, phi=ph_, sigma_prime=sig_p, delta=delta,
        adhesion_fraction=out[:, 3] / area, newton_iterations=iters, stored_steps=steps, field_slots=slots,
        field_ux=uxs, field_uy=uys, step_inputs=np.column_stack([IX, IY, J0, J1]), initial_vs=ini["vs"],
        initial_excess=ini["ex"], field_state=field_state, Vr=None if Vr is None else float(Vr),
        bdf=bdf, initial_correction=np.ascontiguousarray(ini["c"], dtype=float),
    )  # fmt: skip


# ============================================================================ closed forms (checks)
def travelling_edge_velocity(params: TyreParams, y: Any) -> np.ndarray:
    """Normal velocity of the travelling edge (4.15), (nondimensional), (..., 2) in (x, y).

    Rectangle/thin tyre: −ê_x. Ellipse (4.16):
    v̄ = −(1 + a²y²/(b²(b² − y²)))⁻¹ (1, ay/(b√(b² − y²))), for |y| < b.
    """
    y = np.asarray(y, dtype=float)
    if params.shape == "rectangular" or params.thin:
        return np.stack([-np.ones_like(y), np.zeros_like(y)], axis=-1)
    a, b = params.a, params.b
    if np.any(np.abs(y) >= b):
        raise ValueError(f"y = {y[np.abs(y) >= b].flat[0]!r} is out of range; valid range: |y| < b = {b} m")
    r = np.sqrt(b * b - y * y)
    dxl = a * y / (b * r)  # −xL′(y)
    f = 1.0 / (1.0 + dxl * dxl)
    return np.stack([-f, -f * dxl], axis=-1)  # (4.16)


def vanishing_sliding_field(
    params: TyreParams,
    grid: TransientGrid,
    slips: tuple[float, float, float],
    s: float,
    u0: Callable[[np.ndarray, np.ndarray], Any] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact vanishing-sliding transient (4.11) (constant σ, ϕ; rigid carcass) on the grid nodes, m.

    ξ < s (P⁻, (4.7a)): u⁻ = σξ + Aϕ ξ (xL − ξ/2, η)ᵀ (4.11a);
    ξ >= s (P⁺, (4.7b)): u⁺ = σs + Aϕ s (xL − ξ + s/2, η)ᵀ + u0(ξ − s, η) (4.11b), which in the
    variables x is (4.12). ``u0(xi, eta) -> (ux, uy)``; None for zero initial conditions.
    """
    sx, sy, ph = _triple("slips", slips)
    xi, eta = grid.xi, grid.y
    xl = grid.xL[:, None]
    minus = xi < s
    ux = np.where(minus, sx * xi - ph * eta * xi, sx * s - ph * eta * s)
    uy = np.where(minus, sy * xi + ph * xi * (xl - 0.5 * xi), sy * s + ph * s * (xl - xi + 0.5 * s))
    if u0 is not None:
        a0x, a0y = u0(np.clip(xi - s, 0.0, None), eta)
        ux = ux + np.where(minus, 0.0, a0x)
        uy = uy + np.where(minus, 0.0, a0y)
    return ux, uy


def _check_lateral(params: TyreParams, name: str) -> None:
    if not (params.shape == "rectangular" or params.thin) or not params.isotropic or math.isinf(params.mu):
        raise ValueError(
            f"{name}: shape = {params.shape!r}, kx = {params.kx}, ky = {params.ky}, mu = {params.mu}; valid: "
            "a rectangular patch (or thin tyre), isotropic tread, finite mu (Example 4.2.1)"
        )


def lateral_closed_forces(params: TyreParams, sigma_y: float, s: Any) -> tuple[np.ndarray, np.ndarray]:
    """(Fy, Mz) (N, N·m) of the rigid-carcass transient under a lateral slip step σy from zero
    initial conditions, rectangle (Sect. 4.2.1, (4.17)-(4.19), Lemmata 4.A.1-4.A.4, Prop. 4.A.1):
    qy(ξ, s) = sgn σy · min(k|σy| min(ξ, s), μqz(ξ)). Integrated exactly (Gauss-Legendre on the
    polynomial pieces); s in m."""
    _check_lateral(params, "lateral_closed_forces")
    sy = _finite("sigma_y", sigma_y)
    s_arr = np.atleast_1d(np.asarray(s, dtype=float))
    a, b, k, mu = params.a, params.b, params.ky, params.mu
    qs = params.qz_star / a**2
    th = abs(sy) / params.sigma_cr
    fy, mz = np.zeros(s_arr.shape), np.zeros(s_arr.shape)
    for n, sv in enumerate(s_arr):
        sv = min(max(sv, 0.0), 2.0 * a)
        pts = [0.0, sv, 2.0 * a, 2.0 * a * (1.0 - th)]
        disc = a * a - 2.0 * a * th * sv
        if disc > 0.0:
            pts += [a - math.sqrt(disc), a + math.sqrt(disc)]
        pts = np.unique(np.clip(pts, 0.0, 2.0 * a))
        lo, hi = pts[:-1], pts[1:]
        x = 0.5 * (lo + hi)[:, None] + 0.5 * (hi - lo)[:, None] * _GL_X[None, :]
        w = 0.5 * (hi - lo)[:, None] * _GL_W[None, :]
        q = np.minimum(k * abs(sy) * np.minimum(x, sv), mu * qs * x * (2.0 * a - x))
        fy[n] = 2.0 * b * (w * q).sum() * np.sign(sy)
        mz[n] = 2.0 * b * (w * q * (a - x)).sum() * np.sign(sy)
    if np.ndim(s) == 0:
        return fy[0], mz[0]
    return fy, mz


def _lateral_theta(params: TyreParams, sigma_y: float) -> float:
    _check_lateral(params, "sliding_edge_lateral")
    th = abs(_finite("sigma_y", sigma_y)) / params.sigma_cr
    if not 0.0 < th < 0.5:
        raise ValueError(
            f"sigma_y = {sigma_y!r} is out of range; valid range: 0 < |sigma_y| < sigma_cr/2 = "
            f"{0.5 * params.sigma_cr:.6g} (one sliding edge, Example 4.2.1)"
        )
    return th


def sliding_edge_lateral(params: TyreParams, sigma_y: float, s: Any) -> np.ndarray:
    """Sliding edge ξS(s) (m), rectangle, zero initial conditions, 0 < |σy| < σcr/2 (4.28):
    ξS = a(1 + √(1 − 2|σy|s/(aσcr))) for s <= λad = 2a(1 − |σy|/σcr) (3.28), then ξS = λad."""
    th = _lateral_theta(params, sigma_y)
    a = params.a
    s = np.asarray(s, dtype=float)
    lad = 2.0 * a * (1.0 - th)
    return np.where(s <= lad, a * (1.0 + np.sqrt(np.clip(1.0 - 2.0 * th * s / a, 0.0, None))), lad)  # (4.28)


def sliding_edge_lateral_velocity(params: TyreParams, sigma_y: float, s: Any) -> np.ndarray:
    """Normal velocity v̄x of the sliding edge of (4.28) along ê_x (nondimensional):
    (4.23) with (4.27) gives v̄ = −a|σy|/(σcr xS) ê_x = ∂xS/∂s ê_x = (|σy|/σcr)/√(1 − 2|σy|s/(aσcr)) ê_x
    for s < λad (0 after). The printed (4.31) has the opposite sign (and (4.30) lost the factor −a):
    the edge moves towards the leading edge, xS = −a√(1 − 2|σy|s/(aσcr)) (4.29) increases."""
    th = _lateral_theta(params, sigma_y)
    a = params.a
    s = np.asarray(s, dtype=float)
    lad = 2.0 * a * (1.0 - th)
    root = np.sqrt(np.clip(1.0 - 2.0 * th * s / a, 1e-300, None))
    return np.where(s < lad, th / root, 0.0)


def _spin_ratio(params: TyreParams, phi: float) -> float:
    if not params.thin or not params.isotropic or math.isinf(params.mu):
        raise ValueError(
            f"sliding_edge_spin: thin = {params.thin}, kx = {params.kx}, ky = {params.ky}, mu = {params.mu}; "
            "valid: the thin-tyre model, isotropic tread, finite mu (Example 4.2.2)"
        )
    r = _finite("phi", phi) / params.phi_cr
    if not 0.0 < abs(r) <= 1.0:
        raise ValueError(
            f"phi = {phi!r} 1/m is out of range; valid range: 0 < |phi| <= phi_cr = {params.phi_cr:.6g} 1/m"
        )
    return abs(r)


def sliding_edge_spin(params: TyreParams, phi: float, s: Any) -> np.ndarray:
    """Sliding edge ξS(s) (m), thin tyre, pure spin 0 < |ϕ| <= ϕcr, zero initial conditions (4.39):
    with r = |ϕ|/ϕcr, ξS = a − r s + √(a² + r(1 + r)s²), s in [0, 2a] (xS = a − ξS (4.40))."""
    r = _spin_ratio(params, phi)
    a = params.a
    s = np.asarray(s, dtype=float)
    if np.any((s < 0.0) | (s > 2.0 * a)):
        raise ValueError(f"s is out of range; valid range: 0 <= s <= 2a = {2.0 * a:.6g} m (4.39)")
    return a - r * s + np.sqrt(a * a + r * (1.0 + r) * s * s)  # (4.39)


def sliding_edge_spin_velocity(params: TyreParams, phi: float, s: Any) -> np.ndarray:
    """Normal velocity v̄x of the pure-spin sliding edge (4.35), (4.38), (4.41) (nondimensional):
    v̄ = ∂xS/∂s = −∂ξS/∂s = r − r(1 + r)s/√(a² + r(1 + r)s²), r = |ϕ|/ϕcr, s in [0, 2a].
    (The extracted (4.41) prints ∂ξS/∂s, the opposite sign.)"""
    r = _spin_ratio(params, phi)
    a = params.a
    s = np.asarray(s, dtype=float)
    if np.any((s < 0.0) | (s > 2.0 * a)):
        raise ValueError(f"s is out of range; valid range: 0 <= s <= 2a = {2.0 * a:.6g} m (4.41)")
    return r - r * (1.0 + r) * s / np.sqrt(a * a + r * (1.0 + r) * s * s)
