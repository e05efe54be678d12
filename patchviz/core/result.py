"""Result objects of the steady-state solvers (book Sects. 2.5, 3.2-3.5).

A :class:`SteadyResult` carries labelled arrays: the slip inputs, the forces Fx, Fy (N) and the
self-aligning moment Mz (N·m, about O, (2.24b) on the undeformed configuration), the adhesion
fraction, and for a single operating point the fields on the (ξ, η) grid and the edges as
polylines. Batched results (a Gough curve) hold arrays with the batch shape.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .grid import PatchGrid
from .params import TyreParams

try:  # numba is a runtime dependency; the guard only keeps import errors readable
    from numba import njit
except ImportError as exc:  # pragma: no cover
    raise ImportError("patchviz needs numba: pip install numba") from exc

EDGE_KINDS = ("leading", "trailing", "sliding", "adhesion")


@dataclass(frozen=True)
class Edge:
    """A polyline in the road plane: ``points`` is (N, 2) of (x, y) in m."""

    kind: str
    points: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "points": self.points.tolist()}


@dataclass(frozen=True)
class Fields:
    """Fields on the grid nodes, each (n_eta, n_xi + 1) (or batch + that).

    xi, eta, x, y : coordinates, m (3.5).  qz : pressure, Pa (3.9).
    ux, uy : bristle deflection, m.  qx, qy : shear stress q_t = K_t u_t, Pa (2.5).
    vs : magnitude of the nondimensional micro-sliding velocity |v̄s| (2.3), (3.10); times Vr
        gives m/s.  adhesion : True where the bristle adheres (2.4a).
    """

    xi: np.ndarray
    eta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    qz: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    qx: np.ndarray
    qy: np.ndarray
    vs: np.ndarray
    adhesion: np.ndarray

    @property
    def qt(self) -> np.ndarray:
        """|q_t|, Pa."""
        return np.hypot(self.qx, self.qy)

    def to_dict(self) -> dict[str, Any]:
        return {k: np.asarray(getattr(self, k)).tolist() for k in FIELD_NAMES}


FIELD_NAMES = ("xi", "eta", "x", "y", "qz", "ux", "uy", "qx", "qy", "vs", "adhesion")


@dataclass(frozen=True)
class SteadyResult:
    """Steady-state solution for one operating point or a batch of them.

    ``method`` is the route actually used ("closed_form" or "numerical"); ``model`` names the
    closed form or the numerical scheme; ``equations`` lists the book's equation numbers that
    apply to this solution.
    """

    params: TyreParams
    sigma_x: np.ndarray
    sigma_y: np.ndarray
    phi: np.ndarray
    Fx: np.ndarray
    Fy: np.ndarray
    Mz: np.ndarray
    adhesion_fraction: np.ndarray
    method: str
    model: str
    equations: tuple[str, ...] = ()
    grid: PatchGrid | None = None
    fields: Fields | None = None
    edges: tuple[Edge, ...] = field(default_factory=tuple)
    centre_adhesion_length: np.ndarray | None = None
    theory: str = "classic"
    phi_gamma: np.ndarray | None = None  # exact theory (Ch. 5): camber spin ϕγ, 1/m
    phi_psi: np.ndarray | None = None  # exact theory: turn spin ϕψ, 1/m
    domains: np.ndarray | None = None  # exact theory: node domain 1, 2, 3 (P1, P2, P3 of (5.31))
    travel: np.ndarray | None = None  # exact theory: Σ, distance travelled since entry (5.17a), m
    notes: tuple[str, ...] = ()  # what the solver had to decide (e.g. a closed form not applicable)
    My: float = 0.0  # rolling-resistance moment Fz·x_p of the pressure's centre of pressure, N·m
    trail_limit: float | None = None  # −Mz/Fy as Fy → 0 at a point where Fy = Mz = 0 (m; None: not known)

    @property
    def Ft(self) -> np.ndarray:
        """|F_t|, N."""
        return np.hypot(self.Fx, self.Fy)

    @property
    def Ft_over_muFz(self) -> np.ndarray:
        """|F_t| / (μFz); 0 for vanishing sliding (μ = ∞)."""
        mu = self.params.mu
        return self.Ft / (mu * self.params.Fz) if np.isfinite(mu) else np.zeros_like(self.Ft)

    @property
    def trail(self) -> np.ndarray:
        """Pneumatic trail tp = −Mz/Fy, m (3.17). Where Fy = 0 it is the limit ``trail_limit``
        when the solver has it (at zero lateral slip: C_Mσy/Cσy, a/3 on the rectangle (3.18)),
        else 0 (a sweep, or full sliding)."""
        fy = np.asarray(self.Fy, dtype=float)
        zero = 0.0 if self.trail_limit is None else float(self.trail_limit)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(np.abs(fy) > 1e-12 * self.params.Fz, -np.asarray(self.Mz) / fy, zero)
        return t

    def adhesion_length(self) -> np.ndarray:
        """Adhesion length on the centre line (η = 0, or the row nearest it), m: the total length
        of the adhesion zones there (λad of (3.28) in pure translational slip)."""
        if self.centre_adhesion_length is None:
            return np.full(np.shape(self.Fx), np.nan)
        return np.asarray(self.centre_adhesion_length, dtype=float)

    def to_dict(self, fields: bool = False) -> dict[str, Any]:
        """Plain-Python dict: the keys of ``patchviz solve --json`` (SI units)."""

        def conv(v: Any) -> Any:
            a = np.asarray(v, dtype=float)
            return float(a) if a.ndim == 0 else a.tolist()

        p = self.params
        d: dict[str, Any] = {
            "Fx": conv(self.Fx),
            "Fy": conv(self.Fy),
            "Mz": conv(self.Mz),
            "Ft": conv(self.Ft),
            "Ft_over_muFz": conv(self.Ft_over_muFz),
            "trail": conv(self.trail),
            "adhesion_fraction": conv(self.adhesion_fraction),
            "sigma_x": conv(self.sigma_x),
            "sigma_y": conv(self.sigma_y),
            "phi": conv(self.phi),
            "sigma_cr": p.sigma_cr,
            "phi_cr": p.phi_cr,
            "C_sigma": p.C_sigma,
            "method": self.method,
            "model": self.model,
            "equations": list(self.equations),
            "theory": self.theory,
        }
        if self.notes:
            d["notes"] = list(self.notes)
        if self.My:
            d["My"] = float(self.My)
        if not p.book_laws:
            d["laws"] = {"pressure": p.pressure.to_dict(), "friction": p.friction.to_dict()}
        if self.phi_gamma is not None and self.phi_psi is not None:
            d["phi_gamma"] = conv(self.phi_gamma)
            d["phi_psi"] = conv(self.phi_psi)
        if self.centre_adhesion_length is not None:
            d["adhesion_length"] = conv(self.adhesion_length())
        if self.edges:
            d["edges"] = [e.to_dict() for e in self.edges]
        if fields and self.fields is not None:
            d["fields"] = self.fields.to_dict()
        return d


# ---------------------------------------------------------------------- helpers used by solvers
def outline_edges(params: TyreParams, n: int = 64) -> tuple[Edge, Edge]:
    """Leading and trailing edges (3.3), (3.4) as polylines, m."""
    if params.shape == "rectangular" or params.thin:
        y = np.array([-params.b, params.b])
        xl = np.full(2, params.a)
    else:
        y = params.b * np.cos(np.linspace(np.pi, 0.0, n))
        xl = params.a * np.sqrt(np.clip(1.0 - (y / params.b) ** 2, 0.0, None))
    return (
        Edge("leading", np.column_stack([xl, y])),
        Edge("trailing", np.column_stack([-xl, y])),
    )


def edges_from_excess(grid: PatchGrid, excess: np.ndarray, tol: float = 0.0) -> list[Edge]:
    """Sliding and adhesion edges from the trial excess e = |q_trial| − μqz on the nodes.

    e <= tol means adhesion (2.2a). A sliding edge (2.22) is where e crosses 0 upwards along ξ,
    an adhesion edge where it crosses downwards; the crossing is located by linear interpolation
    between nodes. The k-th crossing of a kind in adjacent rows is joined into one polyline
    (as :func:`row_polylines`), all in one compiled pass over the nodes.
    """
    e = np.ascontiguousarray(excess, dtype=float)
    if e.ndim != 2 or e.shape != grid.shape:
        raise ValueError(f"excess has shape {e.shape}; valid: the grid's node shape {grid.shape}")
    pts, starts, kinds = _crossing_lines(e, float(tol), grid.xi, grid.h, grid.xL, grid.eta)
    return [Edge(_LINE_KINDS[kinds[i]], pts[starts[i] : starts[i + 1]]) for i in range(kinds.size)]


_LINE_KINDS = ("sliding", "adhesion")


@njit(cache=True, nogil=True)
def _crossing_lines(e, tol, xi, h, xL, eta):  # pragma: no cover - compiled
    """Polylines of the sign changes of e − tol along each row: (points (N, 2) of (x, y) in m,
    line starts (M + 1,), line kinds (M,), 0 sliding / 1 adhesion), ordered by kind, then the
    rank of the crossing within its row, then the row; a line breaks where a row lacks it."""
    n_eta, n = e.shape
    cx = np.empty((2, n_eta, n))
    cnt = np.zeros((2, n_eta), dtype=np.int64)
    for r in range(n_eta):
        for j in range(n - 1):
            e0 = e[r, j] - tol
            e1 = e[r, j + 1] - tol
            s0 = e0 > 0.0
            s1 = e1 > 0.0
            if s0 == s1:
                continue
            k = 0 if s1 else 1  # sliding starts (upwards) / adhesion starts (downwards)
            t = e0 / (e0 - e1) if e0 != e1 else 0.5
            t = min(max(t, 0.0), 1.0)
            cx[k, r, cnt[k, r]] = xL[r] - (xi[r, j] + t * h[r])
            cnt[k, r] += 1
    total = 0
    for k in range(2):
        for r in range(n_eta):
            total += cnt[k, r]
    pts = np.empty((total, 2))
    starts = np.zeros(total + 1, dtype=np.int64)
    kinds = np.zeros(total, dtype=np.int64)
    m = 0
    p = 0
    for k in range(2):
        top = 0
        for r in range(n_eta):
            top = max(top, cnt[k, r])
        for rank in range(top):
            prev = -2
            for r in range(n_eta):
                if cnt[k, r] <= rank:
                    continue
                if r != prev + 1:  # a new line
                    starts[m] = p
                    kinds[m] = k
                    m += 1
                pts[p, 0] = cx[k, r, rank]
                pts[p, 1] = eta[r]
                p += 1
                prev = r
    starts[m] = p
    return pts, starts[: m + 1], kinds[:m]


def row_polylines(kind: str, rows: np.ndarray, x: np.ndarray, y: np.ndarray) -> list[Edge]:
    """Join crossings found row by row (``rows`` ascending, several per row allowed) into
    polylines: the k-th crossing of each row belongs to the k-th line, broken where the rows are
    not contiguous."""
    out: list[Edge] = []
    if rows.size == 0:
        return out
    first = np.searchsorted(rows, rows, side="left")
    rank = np.arange(rows.size) - first  # rank of each crossing within its row
    for k in range(int(rank.max()) + 1):
        sel = rank == k
        pts = np.column_stack([x[sel], y[sel]])
        for seg in np.split(pts, np.nonzero(np.diff(rows[sel]) > 1)[0] + 1):
            out.append(Edge(kind, seg))
    return out


def adhesion_fraction_from_excess(grid: PatchGrid, excess: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Share of the patch area in adhesion (2.4a), second-order accurate.

    ``excess`` is (..., n_eta, n_xi + 1). In each cell the adhesion share is 1 or 0 when both
    nodes agree and the linearly interpolated share where e changes sign.
    """
    e = np.asarray(excess, dtype=float)
    if e.shape[-2:] != grid.shape:
        raise ValueError(f"excess has shape {e.shape}; valid: (..., {grid.shape[0]}, {grid.shape[1]})")
    lead = e.shape[:-2]
    e3 = np.ascontiguousarray(e.reshape((-1,) + grid.shape))
    row_area = np.ascontiguousarray(grid.xiT * grid.width)
    out = _adhesion_share(e3, float(tol), row_area)
    return out.reshape(lead) if lead else np.asarray(out[0])


@njit(cache=True, nogil=True)
def _adhesion_share(e, tol, row_area):  # pragma: no cover - compiled
    nb, n_eta, n = e.shape
    out = np.empty(nb)
    total = 0.0
    for r in range(n_eta):
        total += row_area[r]
    for b in range(nb):
        acc = 0.0
        for r in range(n_eta):
            share = 0.0
            for j in range(n - 1):
                e0 = e[b, r, j] - tol
                e1 = e[b, r, j + 1] - tol
                a0 = e0 <= 0.0
                a1 = e1 <= 0.0
                if a0 and a1:
                    share += 1.0
                elif a0 or a1:
                    t = e0 / (e0 - e1) if e0 != e1 else 0.5
                    t = min(max(t, 0.0), 1.0)
                    share += t if a0 else 1.0 - t
            acc += share / (n - 1) * row_area[r]
        out[b] = acc / total
    return out
