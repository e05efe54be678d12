"""Pure builders of the 3-D contact-patch scene (no viser; trimesh only in :func:`scene_to_trimesh`).

Axes. The book's frame is x forward, y right, z **down** (Sect. 2.1). The scene is z-up, and a
book point (x, y, z) is drawn at scene (X, Y, Z) = (x, −y, −z): a rotation by π about x, so
handedness is kept. Stress surfaces rise upward, Z = value × height_scale (m of scene height per
Pa); everything else is in metres.

Moment sense. Mz is a moment about the book's z axis, which points down (scene −Z). By the
right-hand rule a positive Mz turns x towards y, i.e. it is **clockwise seen from above** (from
scene +Z looking down); a negative Mz is counter-clockwise seen from above. The "/patch/moment"
arc is drawn with that sense (arrowhead at the end of the arc) and ``info["moment_sense"]``
says "clockwise" / "counterclockwise" (seen from above) or "none".

The builders return plain data (:class:`SceneData`): meshes, line segments and labels keyed by
their scene-node names, a colour bar, a legend and the scale factors used. Every array is
finite (checked when the item is made).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.params import TyreParams
from ..core.result import SteadyResult
from . import colors

if TYPE_CHECKING:  # pragma: no cover
    import trimesh

    from ..scenario import Scenario

QUANTITIES = ("qt", "qx", "qy")
TIME_AXES = ("s_bar", "s", "t")  # a transient's timeline: s̄ = s/2a (-), s (m), t = s/Vr (s)
QUANTITY_TITLES = {"qt": "|qt|", "qx": "qx", "qy": "qy"}

# geometry constants, as fractions of the half-length a
ROAD_Z_FRAC = 0.004  # road plane at Z = −0.004 a
LIFT_FRAC = 0.003  # lines drawn this far above the road / the surface
VECTOR_LIFT_FRAC = 0.08  # force arrow and Mz arc float this far (× a) above the surfaces
BRISTLE_TARGET_FRAC = 0.25  # auto magnification: largest deflection ↦ 0.25 a
HEIGHT_TARGET_FRAC = 0.6  # auto height scale: reference stress ↦ 0.6 a
FORCE_TARGET_FRAC = 1.2  # μFz ↦ 1.2 a
MOMENT_RADIUS_FRAC = 0.3  # radius of the Mz arc
MOMENT_GAIN = 3.0 * math.pi  # arc extent (rad) per unit |Mz|/(μFz a)
MOMENT_MAX_EXTENT = 1.8 * math.pi
BOUND_OPACITY = 0.25
PRESSURE_OPACITY = 0.3

# line thicknesses, px
EDGE_THICKNESS = 3.0
BRISTLE_THICKNESS = 1.5
VECTOR_THICKNESS = 4.0
OUTLINE_THICKNESS = 2.0
AXES_THICKNESS = 3.0
SCALE_THICKNESS = 2.0
TRAJECTORY_THICKNESS = 1.0
CAMBER_THICKNESS = 2.0
WHEEL_THICKNESS = 2.0

# exact theory (Ch. 5) and the wheel
DOMAIN_OPACITY = {1: 0.22, 2: 0.55, 3: 0.55}  # light over the large P1: its stress colours stay readable
CAMBER_CENTRE_NEAR_FRAC = 4.0  # Cγ within 4 max(a, b) of O: a marker, else an arrow towards it
WHEEL_RADIUS_FRAC = 1.2  # drawn wheel radius min(Rr, 1.2 a)
DOMAIN_DESCRIPTIONS = {
    1: "entered at the front edge x = a (5.30a)",
    2: "entered at the side y = b sgn ϕγ (5.30b)",
    3: "entered at the side y = −b sgn ϕγ (5.30c)",
}


# ---------------------------------------------------------------------- options
def _is_pos_finite(v: object) -> bool:
    return (
        isinstance(v, (int, float, np.integer, np.floating))
        and not isinstance(v, bool)
        and math.isfinite(float(v))
        and float(v) > 0.0
    )


HIGHLIGHT_EDGES = ("leading", "trailing", "sliding", "adhesion", "travelling")
HIGHLIGHT_GAIN = 3.0  # a highlighted edge is drawn this many times thicker


@dataclass(frozen=True)
class DisplayOptions:
    """What the patch scene shows, and how.

    quantity : "qt" (|q_t|, Pa), "qx" or "qy" (signed shear stresses, Pa) drawn as the surface.
    show_bound : the friction bound μqz as a translucent surface (not drawn for μ = ∞).
    show_pressure : the pressure qz as a translucent surface.
    show_bristles : the bristle deflections as segments root → root + m·u in the road plane.
    bristle_magnification : m (dimensionless); None = auto, the largest |u| drawn as 0.25 a.
    bristle_stride : draw every n-th node along ξ and along η (integer >= 1).
    show_edges : leading, trailing, sliding and adhesion edges.
    show_vectors : the force arrow F_t and the Mz arc at O, with labels.
    show_trajectories : exact theory (Ch. 5): the bristle trajectories (5.15a) and the
        cambering centre Cγ (5.10).
    show_domains : exact theory: the domains P1, P2, P3 of the steady solution (5.31) shaded.
    show_wheel : a schematic wheel outline above the patch, tilted by γ and turned by α.
    height_scale : scene metres of height per Pa; None = auto (:func:`auto_height_scale`).
    surface_opacity : opacity of the stress surface, in (0, 1].
    highlight : edge kinds drawn three times thicker (a lesson's "look at" this edge).
    line_scale : every line (edges, bristles, vectors, outlines) this many times thicker (> 0;
        the presenter mode's projector lines).
    time_axis : the axis of a transient's timeline and plots: "s_bar" (s̄ = s/2a), "s" (m) or
        "t" (t = s/Vr); None: the scenario's own (t for a run in time, else s̄; see
        :func:`patchviz.viz.viewplan.default_time_axis`). The patch scene does not depend on it.
    """

    quantity: str = "qt"
    show_bound: bool = True
    show_pressure: bool = False
    show_bristles: bool = True
    bristle_magnification: float | None = None
    bristle_stride: int = 2
    show_edges: bool = True
    show_vectors: bool = True
    show_trajectories: bool = True
    show_domains: bool = True
    show_wheel: bool = True
    height_scale: float | None = None
    surface_opacity: float = 0.9
    highlight: tuple[str, ...] = ()
    line_scale: float = 1.0
    time_axis: str | None = None

    def __post_init__(self) -> None:
        if self.time_axis is not None and self.time_axis not in TIME_AXES:
            raise ValueError(
                f"time_axis = {self.time_axis!r} is not valid; valid values: {', '.join(TIME_AXES)} or None"
            )
        if not _is_pos_finite(self.line_scale) or float(self.line_scale) > 10.0:
            raise ValueError(f"line_scale = {self.line_scale!r} is out of range; valid range: (0, 10]")
        object.__setattr__(self, "line_scale", float(self.line_scale))
        hl = tuple(self.highlight)
        bad = [k for k in hl if k not in HIGHLIGHT_EDGES]
        if bad:
            raise ValueError(
                f"highlight = {bad[0]!r} is not an edge kind; valid: {', '.join(HIGHLIGHT_EDGES)}"
            )
        object.__setattr__(self, "highlight", hl)
        if self.quantity not in QUANTITIES:
            raise ValueError(
                f"quantity = {self.quantity!r} is not valid; valid values: {', '.join(QUANTITIES)}"
            )
        for name in ("show_bound", "show_pressure", "show_bristles", "show_edges", "show_vectors",
                     "show_trajectories", "show_domains", "show_wheel"):  # fmt: skip
            v = getattr(self, name)
            if not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"{name} = {v!r} is not a boolean; valid values: True, False")
            object.__setattr__(self, name, bool(v))
        for name in ("bristle_magnification", "height_scale"):
            v = getattr(self, name)
            if v is not None:
                if not _is_pos_finite(v):
                    raise ValueError(
                        f"{name} = {v!r} is out of range; valid range: None (auto) or finite > 0"
                    )
                object.__setattr__(self, name, float(v))
        s = self.bristle_stride
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 1:
            raise ValueError(f"bristle_stride = {s!r} is out of range; valid range: integer >= 1")
        object.__setattr__(self, "bristle_stride", int(s))
        o = self.surface_opacity
        if not _is_pos_finite(o) or float(o) > 1.0:
            raise ValueError(f"surface_opacity = {o!r} is out of range; valid range: (0, 1]")
        object.__setattr__(self, "surface_opacity", float(o))

    @property
    def signed(self) -> bool:
        """True for the signed quantities qx, qy."""
        return self.quantity != "qt"


# ---------------------------------------------------------------------- scene items
def _finite(name: str, arr: np.ndarray) -> None:
    # a finite sum means every entry is finite (a NaN or an infinity makes the sum NaN or
    # infinite); one reduction is cheaper than an isfinite mask, and an overflowing sum of
    # finite entries falls through to the exact test
    if arr.size and math.isfinite(np.add.reduce(arr, axis=None)):
        return
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite entries; scene arrays must be finite")


def _color3(name: str, c: object) -> tuple[int, int, int]:
    t = tuple(int(v) for v in c)  # type: ignore[union-attr]
    if len(t) != 3 or not all(0 <= v <= 255 for v in t):
        raise ValueError(f"{name} = {c!r} is not valid; valid: (r, g, b) with 0-255 integers")
    return t  # type: ignore[return-value]


@dataclass(frozen=True)
class MeshItem:
    """A triangle mesh in scene coordinates (m).

    vertices float32 (V, 3); faces uint32 (F, 3) indexing vertices; vertex_colors uint8 RGBA
    (V, 4) or None; color (r, g, b) 0-255 used when vertex_colors is None; opacity in [0, 1];
    double_sided: render both faces (the stress surfaces are seen from below too).
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_colors: np.ndarray | None = None
    color: tuple[int, int, int] | None = None
    opacity: float = 1.0
    double_sided: bool = True

    def __post_init__(self) -> None:
        v = np.ascontiguousarray(self.vertices, dtype=np.float32)
        f = np.ascontiguousarray(self.faces, dtype=np.uint32)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"mesh shapes vertices {v.shape}, faces {f.shape}; valid: (V, 3), (F, 3)")
        _finite("mesh vertices", v)
        if f.size and _max_index(f) >= v.shape[0]:
            raise ValueError(f"mesh faces index vertex {int(f.max())} of {v.shape[0]}")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        if self.vertex_colors is not None:
            vc = np.ascontiguousarray(self.vertex_colors, dtype=np.uint8)
            if vc.shape != (v.shape[0], 4):
                raise ValueError(f"vertex_colors shape {vc.shape}; valid: ({v.shape[0]}, 4)")
            object.__setattr__(self, "vertex_colors", vc)
        if self.color is not None:
            object.__setattr__(self, "color", _color3("color", self.color))
        if self.vertex_colors is None and self.color is None:
            raise ValueError("a mesh needs vertex_colors or color")
        o = float(self.opacity)
        if not (0.0 <= o <= 1.0):
            raise ValueError(f"opacity = {self.opacity!r} is out of range; valid range: [0, 1]")
        object.__setattr__(self, "opacity", o)


_FACES_MAX: dict[int, tuple[np.ndarray, int]] = {}  # id -> (read-only faces, largest index)


def _max_index(f: np.ndarray) -> int:
    """``int(f.max())``, kept for the read-only face arrays that own their data (the cached
    grid topologies, met by every frame of a surface)."""
    if f.flags.writeable or f.base is not None:
        return int(f.max())
    hit = _FACES_MAX.get(id(f))
    if hit is not None and hit[0] is f:
        return hit[1]
    m = int(f.max())
    if len(_FACES_MAX) >= 256:
        _FACES_MAX.clear()
    _FACES_MAX[id(f)] = (f, m)
    return m


@dataclass(frozen=True)
class LinesItem:
    """Line segments in scene coordinates (m): points float32 (N, 2, 3) (start, end), colors uint8
    (N, 2, 3) per endpoint, thickness in px."""

    points: np.ndarray
    colors: np.ndarray
    thickness: float = 2.0

    def __post_init__(self) -> None:
        p = np.ascontiguousarray(self.points, dtype=np.float32)
        if p.ndim != 3 or p.shape[1:] != (2, 3):
            raise ValueError(f"line points shape {p.shape}; valid: (N, 2, 3)")
        _finite("line points", p)
        c = np.asarray(self.colors)
        if c.shape == (3,):  # one colour: a shared read-only array per (colour, segments)
            c = _solid_colors(c.astype(np.uint8).tobytes(), p.shape[0])
        elif c.shape != p.shape or c.dtype != np.uint8 or not c.flags.c_contiguous:
            c = np.ascontiguousarray(np.broadcast_to(c, p.shape), dtype=np.uint8)
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "colors", c)
        object.__setattr__(self, "thickness", float(self.thickness))


@functools.lru_cache(maxsize=256)
def _solid_colors(rgb: bytes, n: int) -> np.ndarray:
    """uint8 (n, 2, 3) of the one colour ``rgb`` (3 bytes), read-only and shared (a line's
    colours stay the same object from one frame to the next while its colour and length do)."""
    c = np.empty((n, 2, 3), dtype=np.uint8)
    c[...] = np.frombuffer(rgb, dtype=np.uint8)
    c.flags.writeable = False
    return c


@dataclass(frozen=True)
class LabelItem:
    """A text label at ``position`` (float (3,), scene m)."""

    text: str
    position: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float).reshape(3)
        x, y, z = p.tolist()
        if not math.isfinite(x + y + z):  # a non-finite coordinate (or an overflowing sum)
            _finite(f"label {self.text!r} position", p)
        object.__setattr__(self, "position", p)


@dataclass(frozen=True)
class ColorBar:
    """Colour bar of the stress surface: image uint8 RGBA (H, W, 4) with one stripe per region
    map (adhesion on top, sliding below), the value range [vmin, vmax] in ``unit`` (Pa) mapped
    left → right, ticks as (value in Pa, label) and a title."""

    image: np.ndarray
    vmin: float
    vmax: float
    unit: str
    ticks: list[tuple[float, str]]
    title: str


@dataclass(frozen=True)
class SceneData:
    """Everything one scene needs, keyed by scene-node name.

    meshes, lines, labels : items by node name (items that would be empty are left out).
    colorbar : of the stress surface, or None.  legend : (label, "#rrggbb") pairs.
    info : the factors actually used (height_scale Pa → m, magnification, force_scale m/N,
        moment_scale rad/(N·m), moment_sense, …) for the GUI to display.
    """

    meshes: dict[str, MeshItem] = field(default_factory=dict)
    lines: dict[str, LinesItem] = field(default_factory=dict)
    labels: dict[str, LabelItem] = field(default_factory=dict)
    colorbar: ColorBar | None = None
    legend: list[tuple[str, str]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------------- coordinates
def book_to_scene(x: object, y: object, z: object = 0.0) -> np.ndarray:
    """Book (x fwd, y right, z down) → scene (X, Y, Z) = (x, −y, −z), stacked on the last axis."""
    xa, ya, za = (np.asarray(v, dtype=float) for v in (x, y, z))
    shape = np.broadcast_shapes(xa.shape, ya.shape, za.shape)
    out = np.empty((*shape, 3))
    out[..., 0] = xa
    np.negative(ya, out=out[..., 1])
    np.negative(za, out=out[..., 2])
    return out


def _rgb_hex(rgb: object) -> str:
    return colors.rgb_to_hex(tuple(int(v) for v in rgb))  # type: ignore[union-attr]


# ---------------------------------------------------------------------- scale factors
def reference_stress(params: TyreParams) -> float:
    """μqz* (Pa), or qz* for μ = ∞ (no friction bound: the pressure scale stands in)."""
    return params.mu * params.qz_star if math.isfinite(params.mu) else params.qz_star


def auto_height_scale(params: TyreParams, opts: DisplayOptions, q_max: float | None = None) -> float:
    """Height scale (m per Pa) mapping the reference stress to 0.6 a.

    The reference is μqz*·1.5 when the bound is shown (μ finite), μqz* otherwise; for μ = ∞ it
    is qz*, or the largest stress ``q_max`` of the solution when that is larger (there is no
    friction bound to keep the surface low). With the pressure surface shown it is at least qz*.
    """
    ref = reference_stress(params)
    if not math.isfinite(params.mu) and q_max is not None and math.isfinite(q_max):
        ref = max(ref, q_max)
    if opts.show_bound and math.isfinite(params.mu):
        ref *= 1.5
    if opts.show_pressure:
        ref = max(ref, params.qz_star)
    return HEIGHT_TARGET_FRAC * params.a / ref


def auto_magnification(result: SteadyResult) -> float:
    """Bristle magnification m drawing the largest deflection |u| as 0.25 a (1 if all u = 0)."""
    f = _single_fields(result)
    return _magnification(result.params.a, float(np.max(np.hypot(f.ux, f.uy))))


def _magnification(a: float, umax: float) -> float:
    """:func:`auto_magnification` for the largest deflection ``umax`` (m)."""
    if not math.isfinite(umax):
        raise ValueError("bristle deflections are not finite")
    m = BRISTLE_TARGET_FRAC * a / umax if umax > 0.0 else 1.0
    return m if math.isfinite(m) else 1.0  # a subnormal umax (e.g. ϕ = 1e-308) would overflow


def force_reference(params: TyreParams) -> float:
    """μFz (N), Fz for μ = ∞."""
    return params.mu * params.Fz if math.isfinite(params.mu) else params.Fz


# ---------------------------------------------------------------------- patch geometry
def _single_fields(result: SteadyResult):  # noqa: ANN202
    f = result.fields
    if f is None or result.grid is None:
        raise ValueError("result has no fields: solve a single operating point with fields=True")
    if np.ndim(f.qx) != 2:
        raise ValueError(
            f"result fields have shape {np.shape(f.qx)}; valid: one operating point (n_eta, n_xi+1)"
        )
    return f


@dataclass(frozen=True)
class _Padded:
    """The node grid with one row added at η = −b and one at η = +b (book coordinates)."""

    x: np.ndarray  # (R + 2, N)
    y: np.ndarray
    src: np.ndarray  # source row of each padded row
    zero: np.ndarray  # rows whose values are forced to 0 (ellipse tips)

    def values(self, v: np.ndarray) -> np.ndarray:
        out = np.asarray(v, dtype=float)[self.src]  # a new array (an index array takes a copy)
        out[self.zero] = 0.0
        return out

    def mask(self, m: np.ndarray) -> np.ndarray:
        return np.asarray(m, dtype=bool)[self.src]

    @functools.cached_property
    def base_vertices(self) -> np.ndarray:
        """The padded nodes in scene coordinates at Z = 0, (V, 3), read-only."""
        v = book_to_scene(self.x, self.y, 0.0).reshape(-1, 3)
        v.flags.writeable = False
        return v

    @functools.cached_property
    def base_vertices32(self) -> np.ndarray:
        """:attr:`base_vertices` as float32 (what a mesh stores), read-only."""
        v = self.base_vertices.astype(np.float32)
        v.flags.writeable = False
        return v

    @functools.cached_property
    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What :func:`_height_at` interpolates with: the rows' y, each row's ascending x shifted
        by r·L (L > any row's span) and concatenated, and the rows' x range and shift."""
        xr = self.x[:, ::-1]  # ascending x per row
        lo, hi = xr[:, 0].copy(), xr[:, -1].copy()
        L = float(np.max(hi - lo)) + 1.0
        shift = np.arange(xr.shape[0]) * L
        xs = (xr - lo[:, None] + shift[:, None]).ravel()
        return self.y[:, 0].copy(), xs, lo, hi, shift


_PADDED: dict[tuple[Any, ...], tuple[Any, _Padded]] = {}  # (id(grid), b, shape) -> (grid, pad)


def _padded(result: SteadyResult) -> _Padded:
    """The padded grid of ``result``, cached per patch grid (the grids are cached themselves, so
    a slider that moves a slip meets the same grid every frame)."""
    f = _single_fields(result)
    p = result.params
    grid = result.grid
    key = (id(grid), p.b, p.shape, p.thin, np.shape(f.x))
    hit = _PADDED.get(key)
    if hit is not None and hit[0] is grid:
        return hit[1]
    pad = _padded_uncached(result)
    if len(_PADDED) >= 32:
        _PADDED.clear()
    _PADDED[key] = (grid, pad)
    return pad


def _padded_uncached(result: SteadyResult) -> _Padded:
    f = _single_fields(result)
    p = result.params
    x = np.asarray(f.x, dtype=float)
    y = np.asarray(f.y, dtype=float)
    n_rows, n = x.shape
    src = np.concatenate([[0], np.arange(n_rows), [n_rows - 1]])
    xp = x[src].copy()
    yp = y[src].copy()
    yp[0] = -p.b
    yp[-1] = p.b
    zero = np.zeros(n_rows + 2, dtype=bool)
    if p.shape == "elliptical" and not p.thin:
        xp[0] = 0.0
        xp[-1] = 0.0
        zero[[0, -1]] = True
    return _Padded(xp, yp, src, zero)


@functools.lru_cache(maxsize=64)
def _grid_faces(n_rows: int, n: int) -> np.ndarray:
    """Two triangles per cell of an (n_rows, n) vertex grid, wound so normals point to scene +Z
    (rows ascending in book y = descending scene Y, columns descending in x). Cached per grid
    (the topology of a surface does not change while a slider moves); read-only."""
    faces = _grid_faces_uncached(n_rows, n)
    faces.flags.writeable = False
    return faces


def _grid_faces_uncached(n_rows: int, n: int) -> np.ndarray:
    r, i = np.meshgrid(np.arange(n_rows - 1), np.arange(n - 1), indexing="ij")
    v00 = (r * n + i).ravel()
    v01 = v00 + 1
    v10 = v00 + n
    v11 = v10 + 1
    return np.concatenate([np.stack([v00, v01, v10], 1), np.stack([v01, v11, v10], 1)]).astype(np.uint32)


def _surface_mesh(pad: _Padded, heights: np.ndarray, **kw: Any) -> MeshItem:
    verts = pad.base_vertices32.copy()
    verts[:, 2] = heights.ravel()
    if kw.get("vertex_colors") is not None:
        kw["vertex_colors"] = np.asarray(kw["vertex_colors"]).reshape(-1, 4)
    return MeshItem(verts, _grid_faces(*pad.x.shape), **kw)


def _height_at(pad: _Padded, heights: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Surface height at book points (x, y): linear in x along the padded rows, then in y."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    # every row at once: row r's ascending x shifted by r·L (L > any row's span), so one
    # np.interp over the concatenated rows interpolates each point along its own row
    rows_y, xs, lo, hi, shift = pad.rows
    j = np.searchsorted(rows_y, y)
    np.maximum(j, 1, out=j)
    np.minimum(j, len(rows_y) - 1, out=j)
    jm = j - 1
    rows = np.concatenate([jm, j])  # the rows below and above each point
    lo_r = lo[rows]
    q = np.concatenate([x, x])
    np.maximum(q, lo_r, out=q)
    np.minimum(q, hi[rows], out=q)
    q -= lo_r
    q += shift[rows]
    h = np.interp(q, xs, heights[:, ::-1].ravel())
    y0 = rows_y[jm]
    dy = rows_y[j] - y0
    flat = dy == 0.0
    w = y - y0
    w /= np.where(flat, 1.0, dy)
    np.maximum(w, 0.0, out=w)
    np.minimum(w, 1.0, out=w)
    w[flat] = 0.0
    n = x.size
    return (1.0 - w) * h[:n] + w * h[n:]


def _linspace(start: float, stop: float, num: int) -> np.ndarray:
    """``np.linspace(start, stop, num)`` for num >= 2 and a non-zero step, by the same steps,
    without its general-purpose overhead."""
    step = (stop - start) / (num - 1) if num >= 2 else 0.0
    if step == 0.0:
        return np.linspace(start, stop, num)
    y = np.arange(num, dtype=float)
    y *= step
    y += start
    y[-1] = stop
    return y


def _polyline_segments(pts: np.ndarray, dtype: Any = None) -> np.ndarray:
    """(N, 3) polyline → (N − 1, 2, 3) segments (of ``dtype``, default that of ``pts``)."""
    n = len(pts)
    out = np.empty((max(n - 1, 0), 2, 3), dtype=pts.dtype if dtype is None else dtype)
    out[:, 0] = pts[:-1]
    out[:, 1] = pts[1:]
    return out


_ARROW_ANGLE = math.radians(28)


def _arrow(tail: Any, tip: Any, head: float, angle: float = _ARROW_ANGLE) -> np.ndarray:
    """Shaft plus two barbs in the horizontal plane, (3, 2, 3)."""
    t0, t1, t2 = float(tail[0]), float(tail[1]), float(tail[2])
    p0, p1, p2 = float(tip[0]), float(tip[1]), float(tip[2])
    d0, d1 = p0 - t0, p1 - t1
    L = math.hypot(d0, d1)
    u0, u1 = (d0 / L, d1 / L) if L > 0 else (1.0, 0.0)
    ca, sn = math.cos(angle), math.sin(angle)
    segs = [[(t0, t1, t2), (p0, p1, p2)]]
    for s in (1.0, -1.0):
        sa = s * sn
        b0, b1 = -(u0 * ca - u1 * sa), -(u0 * sa + u1 * ca)
        segs.append([(p0, p1, p2), (p0 + head * b0, p1 + head * b1, p2)])
    return np.array(segs)


def round_off_to_zero(v: float, ref: float = 0.0) -> float:
    """``v`` as a readout shows it: 0.0 where |v| <= 1e-9 ``ref`` (the round-off of a force or
    moment that vanishes, against Fz or Fz·a) and for a negative zero."""
    v = float(v)
    return 0.0 if abs(v) <= 1e-9 * ref else v + 0.0


def _fmt(v: float, unit: str, ref: float = 0.0) -> str:
    """4 significant figures (no decimals from 1000 up); |v| <= 1e-9 ref shown as 0."""
    v = round_off_to_zero(v, ref)
    s = f"{v:.0f}" if abs(v) >= 1000 else f"{v:.4g}"
    return f"{s} {unit}"


@functools.lru_cache(maxsize=64)
def _colorbar(quantity: str, signed: bool, vmin: float, vmax: float) -> ColorBar:
    """The colour bar of the stress surface; one shared object per quantity and value range
    (the range depends on the tyre only, for a finite μ: a drag meets the same bar each frame)."""
    maps = ("adhesion_signed", "sliding_signed") if signed else ("adhesion", "sliding")
    ticks = colors.nice_ticks(vmin, vmax, 7 if signed else 5)
    unit = colors.stress_unit(max(abs(t) for t in ticks)) if ticks else "Pa"
    title = f"{QUANTITY_TITLES[quantity]} (top: adhesion, bottom: sliding)"
    if signed:
        title += "; sign = height (below the road: negative)"
    return ColorBar(
        image=colors.colorbar_image(maps, 256, 24),
        vmin=float(vmin),
        vmax=float(vmax),
        unit="Pa",
        ticks=[(float(t), colors.format_stress(t, unit)) for t in ticks],
        title=title,
    )


# ---------------------------------------------------------------------- exact theory and the wheel
def _exact_spins(result: SteadyResult) -> tuple[float, float] | None:
    """(ϕγ, ϕψ) of an exact-theory result (1/m), None for the classic theory."""
    if result.theory != "exact" or result.phi_gamma is None:
        return None
    pg = float(np.asarray(result.phi_gamma, dtype=float).reshape(-1)[0])
    pp = float(np.asarray(result.phi_psi, dtype=float).reshape(-1)[0]) if result.phi_psi is not None else 0.0
    return pg, pp


def _draped(
    pad: _Padded, heights: np.ndarray | None, x: np.ndarray, y: np.ndarray, lift: float
) -> np.ndarray:
    """Scene points of book (x, y) lifted ``lift`` above the stress surface (or the road)."""
    pts = book_to_scene(x, y, 0.0)
    z = _height_at(pad, heights, x, y) if heights is not None else np.zeros(len(x))
    pts[:, 2] = np.maximum(z, 0.0) + lift
    return pts


def trajectory_lines(
    result: SteadyResult, pad: _Padded | None = None, heights: np.ndarray | None = None, n: int = 11
) -> LinesItem | None:
    """The bristle trajectories of an exact-theory result as thin polylines, None otherwise.

    The roots of the bristles move with v̄t = −(1, 0)ᵀ + Aϕγ x (2.12), on circles about the
    cambering centre Cγ = (0, 1/ϕγ) (5.10), (5.15a) (straight lines for ϕγ = 0); ``n`` of them,
    from :func:`patchviz.core.exact.trajectories`, each from its entry point to its exit point.
    They lie on the road plane, lifted like the edges above the stress surface when ``pad`` and
    ``heights`` are given (so that the surface does not hide them)."""
    spins = _exact_spins(result)
    if spins is None:
        return None
    from ..core import exact

    lift = LIFT_FRAC * result.params.a
    segs = []
    for tr in exact.trajectories(result.params, spins[0], n=n, n_points=60):
        tr = np.asarray(tr, dtype=float)
        if tr.shape[0] < 2 or not np.all(np.isfinite(tr)):
            continue
        if pad is None:
            pts = book_to_scene(tr[:, 0], tr[:, 1], -lift)
        else:
            pts = _draped(pad, heights, tr[:, 0], tr[:, 1], 2.0 * lift)
        segs.append(_polyline_segments(pts))
    if not segs:
        return None
    return LinesItem(np.concatenate(segs), np.array(colors.TRAJECTORY, np.uint8), TRAJECTORY_THICKNESS)


def camber_centre_items(result: SteadyResult) -> tuple[dict[str, LinesItem], dict[str, LabelItem]]:
    """The cambering centre Cγ = (0, 1/ϕγ) (5.10) of an exact-theory result.

    Within CAMBER_CENTRE_NEAR_FRAC · max(a, b) of O (inside the default view) it is a marker
    (a cross in a small circle on the road) joined to the patch side by a thin line, labelled
    "Cγ (cambering centre)"; farther away an arrow at the patch side points towards it,
    labelled "Cγ at y = … m". Nothing for ϕγ = 0 or the classic theory."""
    spins = _exact_spins(result)
    if spins is None:
        return {}, {}
    from ..core import exact

    c = exact.cambering_centre(spins[0])
    if c is None:
        return {}, {}
    p = result.params
    a, b = p.a, p.b
    yc = float(c[1])
    sg = 1.0 if yc > 0 else -1.0
    z = LIFT_FRAC * a
    lines: dict[str, LinesItem] = {}
    labels: dict[str, LabelItem] = {}
    col = np.array(colors.CAMBER_CENTRE, np.uint8)
    if abs(yc) <= CAMBER_CENTRE_NEAR_FRAC * max(a, b):
        r = 0.08 * a
        t = np.linspace(0.0, 2.0 * math.pi, 33)
        circ = book_to_scene(r * np.cos(t), yc + r * np.sin(t), -z)
        cross = np.stack(
            [
                np.stack([book_to_scene(-r, yc, -z), book_to_scene(r, yc, -z)]),
                np.stack([book_to_scene(0.0, yc - r, -z), book_to_scene(0.0, yc + r, -z)]),
            ]
        )
        ray = _polyline_segments(book_to_scene(np.zeros(12), np.linspace(sg * b, yc, 12), -z))[::2]  # dashed
        lines["/patch/camber_centre"] = LinesItem(
            np.concatenate([_polyline_segments(circ), cross, ray]), col, CAMBER_THICKNESS
        )
        labels["/patch/labels/camber_centre"] = LabelItem(
            f"Cγ (cambering centre, y = {yc:.3g} m)", book_to_scene(0.0, yc + sg * 0.15 * a, -z - 0.1 * a)
        )
    else:
        y0 = sg * (b + 0.15 * a)
        y1 = sg * (b + 0.75 * a)
        tail, tip = book_to_scene(0.0, y0, -z), book_to_scene(0.0, y1, -z)
        lines["/patch/camber_centre"] = LinesItem(_arrow(tail, tip, 0.15 * a), col, CAMBER_THICKNESS)
        labels["/patch/labels/camber_centre"] = LabelItem(
            f"Cγ at y = {yc:.3g} m", book_to_scene(0.0, y1 + sg * 0.15 * a, -z - 0.05 * a)
        )
    return lines, labels


def _cell_domains(dom_nodes: np.ndarray) -> np.ndarray:
    """Domain of each grid cell: the most frequent of its four corner nodes (ties: the higher
    code, so that the narrow domains P2, P3 keep their boundary cells)."""
    d = np.asarray(dom_nodes, dtype=int)
    corners = np.stack([d[:-1, :-1], d[:-1, 1:], d[1:, :-1], d[1:, 1:]])
    counts = np.stack([(corners == k).sum(axis=0) for k in (1, 2, 3)])  # (3, R, C)
    best = 3 - np.argmax(counts[::-1], axis=0)  # ties → the higher code
    return best


def domain_items(
    result: SteadyResult, pad: _Padded, heights: np.ndarray
) -> tuple[dict[str, MeshItem], dict[str, LabelItem], list[tuple[str, str]]]:
    """The domains P1, P2, P3 of an exact-theory steady state (rectangle (5.31a)-(5.31c); the
    ellipse is one domain, (5.39)-(5.43)) as translucent meshes, one per domain present, made of
    the grid cells whose corners mostly lie in it ("/patch/domains/P1" …), lifted just above the
    stress surface like the edges; labels "P1", "P2", "P3" at the cells' area-weighted centroids
    and legend entries. Empty for the classic theory (``result.domains`` is None)."""
    if result.theory != "exact" or result.domains is None:
        return {}, {}, []
    dom = np.asarray(result.domains)
    if dom.shape != np.shape(result.fields.x):
        return {}, {}, []
    p = result.params
    a = p.a
    dom_p = dom[pad.src]
    cells = _cell_domains(dom_p)  # (R + 1, N − 1)
    verts = book_to_scene(pad.x, pad.y, 0.0).reshape(-1, 3)
    verts[:, 2] = heights.ravel() + 1.5 * LIFT_FRAC * a
    faces_all = _grid_faces(*pad.x.shape)
    ncell = cells.size
    # cell centres and areas (book), for the centroids
    xc = 0.25 * (pad.x[:-1, :-1] + pad.x[:-1, 1:] + pad.x[1:, :-1] + pad.x[1:, 1:])
    yc = 0.25 * (pad.y[:-1, :-1] + pad.y[:-1, 1:] + pad.y[1:, :-1] + pad.y[1:, 1:])
    area = np.abs(np.diff(pad.x, axis=1)[:-1] * np.diff(pad.y, axis=0)[:, :-1])
    meshes: dict[str, MeshItem] = {}
    labels: dict[str, LabelItem] = {}
    legend: list[tuple[str, str]] = []
    flat = cells.ravel()
    for k in (1, 2, 3):
        sel = np.nonzero(flat == k)[0]
        if sel.size == 0:
            continue
        f = np.concatenate([faces_all[sel], faces_all[sel + ncell]])
        used, inv = np.unique(f, return_inverse=True)
        name = exact_domain_name(k)
        meshes[f"/patch/domains/{name}"] = MeshItem(
            verts[used], inv.reshape(-1, 3), color=colors.DOMAINS[k], opacity=DOMAIN_OPACITY[k]
        )
        m = cells == k
        w = area[m]
        if w.sum() > 0:
            cx, cy = float((xc[m] * w).sum() / w.sum()), float((yc[m] * w).sum() / w.sum())
        else:
            cx, cy = float(xc[m].mean()), float(yc[m].mean())
        z = float(_height_at(pad, heights, np.array([cx]), np.array([cy]))[0])
        pos = book_to_scene(cx, cy, 0.0)
        pos[2] = max(z, 0.0) + 0.06 * a
        labels[f"/patch/labels/domains/{name}"] = LabelItem(name, pos)
        legend.append((f"domain {name}: {DOMAIN_DESCRIPTIONS[k]}", colors.DOMAINS_HEX[k]))
    return meshes, labels, legend


def exact_domain_name(code: int) -> str:
    """The name ("P1", "P2" or "P3") of domain code 1, 2 or 3 of (5.31)."""
    return f"P{int(code)}"


@dataclass(frozen=True)
class WheelPose:
    """Camber γ and slip angle α (rad) of the drawn wheel; ``gamma`` None when the camber spin
    cannot come from a wheel of radius Rr (|ϕγ Rr/(1 − εγ)| >= 1, (1.12b))."""

    gamma: float | None
    alpha: float


def wheel_pose(params: TyreParams, sigma_x: float, sigma_y: float, phi_gamma: float) -> WheelPose:
    """γ = arcsin(ϕγ Rr/(1 − εγ)) (1.12b) and α = arctan κy with κy = σy/(1 − σx) (1.9), (1.12a)
    (α = atan2(σy, 1 − σx), finite for every σx)."""
    alpha = math.atan2(float(sigma_y), 1.0 - float(sigma_x))
    return WheelPose(_camber_angle(float(phi_gamma), float(params.Rr), float(params.eps_gamma)), alpha)


@functools.lru_cache(maxsize=256)
def _camber_angle(phi_gamma: float, Rr: float, eps_gamma: float) -> float | None:
    """γ of (1.12b), None where no camber angle gives ϕγ (cached: the camber spin stays put
    while most sliders move)."""
    from ..core import slips

    try:
        return float(slips.camber_from_spin(phi_gamma, Rr, eps_gamma))
    except ValueError:
        return None


def camber_given(scn: Scenario) -> bool:
    """Whether the scenario fixes the camber angle γ: geometrical slips (γ is one of them, 0 when
    left out), or a [tyre] table that gives both Rr and εγ (eps_gamma), which turn the camber spin ϕγ into
    γ = arcsin(ϕγ Rr/(1 − εγ)) (1.12b). A scenario with only spins (the book's Figs. 5.2-5.4
    give ϕγ, ϕψ and χγ) leaves γ open: the default Rr = 0.3 m is no statement about the wheel."""
    if scn.slip.definition == "geometrical":
        return True
    spec = scn.tyre_spec or {}
    return "Rr" in spec and "eps_gamma" in spec


def camber_ratio(phi_gamma: float, phi_psi: float) -> float | None:
    """The camber ratio χγ = ϕγ/ϕ (1.8), None without spin (ϕ = ϕγ + ϕψ = 0) or camber spin."""
    phi = float(phi_gamma) + float(phi_psi)
    if phi == 0.0 or phi_gamma == 0.0 or not math.isfinite(phi):
        return None
    return float(phi_gamma) / phi


def camber_readout(scn: Scenario) -> list[tuple[str, float, str]]:
    """The spin rows of the readout as (label, value, unit): the camber spin ϕγ and the turn
    spin ϕψ (1/m), the camber ratio χγ = ϕγ/ϕ (1.8) when there is camber spin, and the camber
    angle γ (deg, (1.12b)) only when :func:`camber_given` (and some wheel can give ϕγ)."""
    s = scn.slip
    rows: list[tuple[str, float, str]] = [
        ("ϕγ camber spin", float(s.phi_gamma), "1/m"),
        ("ϕψ turn spin", float(s.phi_psi), "1/m"),
    ]
    chi = camber_ratio(s.phi_gamma, s.phi_psi)
    if chi is not None:
        rows.append(("χγ camber ratio", chi, ""))
    if camber_given(scn):
        g = wheel_pose(scn.tyre, s.sigma_x, s.sigma_y, s.phi_gamma).gamma
        if g is not None:
            rows.append(("γ camber", math.degrees(g), "°"))
    return rows


def wheel_frame(gamma: float, alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors of the wheel in book axes (x fwd, y right, z down): heading h (in the road
    plane, turned by α from x towards y), the wheel-plane "up" u (tilted by γ from −z towards
    the right of the heading) and the wheel plane's normal n = h × u, which for γ > 0 points
    down to the road on the side the wheel leans to: from the wheel centre Rr·u the axis meets
    the road at Rr/sin γ on that side, where the cambering centre Cγ lies for εγ = 0 ((1.7),
    (5.10))."""
    h, u, n = _wheel_axes(gamma, alpha)
    return np.array(h), np.array(u), np.array(n)


def _wheel_axes(gamma: float, alpha: float) -> tuple[tuple[float, float, float], ...]:
    """:func:`wheel_frame` as tuples of floats (the per-frame wheel, without small arrays)."""
    ca, sa, cg, sg = math.cos(alpha), math.sin(alpha), math.cos(gamma), math.sin(gamma)
    # u = sin γ r − cos γ down, n = cos γ r + sin γ down; r = (−sin α, cos α, 0) the right of
    # the heading, down = (0, 0, 1)
    u = (-sg * sa, sg * ca, -cg)
    n = (-cg * sa, cg * ca, sg)
    return (ca, sa, 0.0), u, n


_RIM_T = np.linspace(0.0, 2.0 * math.pi, 97)
_RIM_COS, _RIM_SIN = np.cos(_RIM_T), np.sin(_RIM_T)


def wheel_items(
    result: SteadyResult,
    gamma: float | None = None,
    *,
    gamma_shown: bool | None = None,
    chi_gamma: float | None = None,
) -> tuple[dict[str, LinesItem], dict[str, LabelItem], dict[str, Any]]:
    """A schematic wheel above the patch: "/patch/wheel/rim" (a circle in the wheel plane through
    O, i.e. touching the road at the patch centre) and "/patch/wheel/axis" (the hub axis through
    the wheel centre, along the wheel plane's normal), and the label "/patch/labels/wheel".

    Orientation: tilted by the camber γ (the top leans towards +y for γ > 0, where Cγ is) and
    turned by the slip angle α about the vertical (the heading (cos α, sin α) in book axes, the
    patch's x being the direction of motion). γ is ``gamma`` (rad) if given, else from the
    result's camber spin ϕγ by (1.12b) (exact theory; 0 for the classic one, whose result keeps
    only the total spin — pass ``gamma`` from the scenario); α from σ (1.9), (1.12a).

    Scale: the wheel is drawn with radius min(Rr, 1.2 a), not Rr (a real wheel is some 0.6 m
    tall against a 0.15 m patch; at true size the patch would be a speck in any view that shows
    the wheel). The angles are true; ``info["wheel_scale"]`` is the drawn radius over Rr. No
    wheel when ϕγ is beyond a wheel of radius Rr (|ϕγ Rr/(1 − εγ)| >= 1).

    Label: "wheel (×0.5): γ = 12°, α = 3.01°" when γ is known (``gamma_shown``; default: when
    ``gamma`` is given), else the camber ratio χγ = ϕγ/ϕ (``chi_gamma``, default from an exact
    result's spins) in its place, "wheel (×0.5): χγ = 0.9, α = 3.01°": a camber spin alone does
    not fix γ (that needs Rr and εγ, see :func:`camber_given`), so the drawn tilt is schematic
    for the tyre's Rr. ``info["wheel_gamma_shown"]`` says which."""
    p = result.params
    spins = _exact_spins(result)
    if gamma_shown is None:
        gamma_shown = gamma is not None
    if chi_gamma is None and spins is not None:
        chi_gamma = camber_ratio(*spins)
    sx = float(np.asarray(result.sigma_x, dtype=float).reshape(-1)[0])
    sy = float(np.asarray(result.sigma_y, dtype=float).reshape(-1)[0])
    if gamma is None:
        pose = wheel_pose(p, sx, sy, spins[0] if spins is not None else 0.0)
    else:
        pose = WheelPose(float(gamma), math.atan2(sy, 1.0 - sx))
    info: dict[str, Any] = {"wheel_alpha": float(pose.alpha)}
    if pose.gamma is None or not math.isfinite(pose.gamma) or abs(pose.gamma) >= 0.5 * math.pi:
        info["wheel"] = "not drawn: |ϕγ Rr/(1 − εγ)| >= 1 (no camber angle gives this camber spin)"
        return {}, {}, info
    key = (float(p.Rr), float(p.a), float(pose.gamma), float(pose.alpha), bool(gamma_shown), chi_gamma)
    hit = _LAST_WHEEL.get("last")
    if hit is None or hit[0] != key:
        hit = (key, *_wheel_geometry(*key))
        _LAST_WHEEL["last"] = hit
    _, lines, labels, winfo = hit
    info.update(winfo)
    info["wheel_normal"] = list(winfo["wheel_normal"])
    info["wheel_centre"] = list(winfo["wheel_centre"])
    return dict(lines), dict(labels), info


# the last wheel drawn (its items are shared: scene items are not modified once made), so that
# a slider that leaves the wheel pose alone (μ, Fz, a stiffness) does not rebuild it every frame
_LAST_WHEEL: dict[str, tuple[Any, ...]] = {}
_TO_SCENE = np.array([1.0, -1.0, -1.0])  # book (x, y, z) -> scene (x, -y, -z)
_WHEEL_RGB = np.array(colors.WHEEL, np.uint8)
_WHEEL_AXIS_RGB = np.array(colors.WHEEL_AXIS, np.uint8)


def _point_to_scene(v: Any) -> list[float]:
    """One book point (x, y, z) as the scene's [x, −y, −z] (plain floats; :func:`book_to_scene`
    for arrays)."""
    x, y, z = v
    return [x, -y, -z]


def _wheel_geometry(
    Rr: float, a: float, gamma: float, alpha: float, gamma_shown: bool, chi_gamma: float | None
) -> tuple[dict[str, LinesItem], dict[str, LabelItem], dict[str, Any]]:
    """The wheel's lines, label and info of :func:`wheel_items` for a drawable pose."""
    R = min(Rr, WHEEL_RADIUS_FRAC * a)
    h, u, n = _wheel_axes(gamma, alpha)
    centre = (R * u[0], R * u[1], R * u[2])  # the rim touches the road at O
    rim = _RIM_COS[:, None] * np.array(h)
    rim += _RIM_SIN[:, None] * np.array(u)
    rim *= R
    rim += centre
    rim *= _TO_SCENE
    k = 0.45 * R
    back = _point_to_scene(centre[i] - k * n[i] for i in range(3))
    front = _point_to_scene(centre[i] + k * n[i] for i in range(3))
    axis = np.array([[back, front]])
    lines = {
        "/patch/wheel/rim": LinesItem(_polyline_segments(rim, np.float32), _WHEEL_RGB, WHEEL_THICKNESS),
        "/patch/wheel/axis": LinesItem(axis, _WHEEL_AXIS_RGB, WHEEL_THICKNESS),
    }
    top = [centre[i] + R * u[i] for i in range(3)]
    if gamma_shown:
        camber_text = f"γ = {math.degrees(gamma):.3g}°, "
    elif chi_gamma is not None and math.isfinite(chi_gamma):
        camber_text = f"χγ = {chi_gamma:.3g}, "
    else:
        camber_text = ""
    labels = {
        "/patch/labels/wheel": LabelItem(
            f"wheel (×{R / Rr:.2g}): {camber_text}α = {math.degrees(alpha):.3g}°",
            _point_to_scene(top[i] + 0.1 * a * u[i] for i in range(3)),
        )
    }
    info = {
        "wheel_gamma_shown": bool(gamma_shown),
        "wheel_gamma": float(gamma),
        "wheel_scale": float(R / Rr),
        "wheel_normal": _point_to_scene(n),
        "wheel_centre": _point_to_scene(centre),
    }
    return lines, labels, info


# ---------------------------------------------------------------------- the patch scene
@functools.cache
def _region_legend() -> tuple[tuple[str, str], ...]:
    return (
        ("adhesion", _rgb_hex(colors.cmap("adhesion", 0.7))),
        ("sliding", _rgb_hex(colors.cmap("sliding", 0.7))),
    )


_EDGE_STYLE = {  # kind -> (colour, legend swatch, legend text)
    "sliding": (colors.SLIDING_EDGE, colors.SLIDING_EDGE_HEX, "sliding edge"),
    "adhesion": (colors.ADHESION_EDGE, colors.ADHESION_EDGE_HEX, "adhesion edge"),
    "leading": (colors.LEADING_EDGE, colors.LEADING_EDGE_HEX, "leading edge"),
    "trailing": (colors.TRAILING_EDGE, colors.TRAILING_EDGE_HEX, "trailing edge"),
    "travelling": (colors.TRAVELLING_EDGE, colors.TRAVELLING_EDGE_HEX, "travelling edge"),
}
_BRISTLE_COLORS = np.array([colors.SLIDING_EDGE, colors.ADHESION_EDGE], dtype=np.uint8)  # by adhesion
_BRISTLE_SEGMENT_COLORS = np.repeat(_BRISTLE_COLORS[:, None, :], 2, axis=1)  # (2, 2, 3): both ends
_EDGE_ORDER = {kind: k for k, kind in enumerate(_EDGE_STYLE)}
_EDGE_RGB = {kind: np.array(style[0], dtype=np.uint8) for kind, style in _EDGE_STYLE.items()}
_SEGMENT_ENDS = np.array([0, 1])  # a segment's points: i and i + 1

# the last translucent pressure-like surface of each kind (bound, kinetic bound, pressure): qz
# depends on the tyre only, so while a slip moves the same mesh serves every frame
_LAST_PRESSURE: dict[tuple[Any, ...], tuple[Any, ...]] = {}


def _pressure_mesh(
    pad: _Padded, qz: np.ndarray, factor: float | None, hs: float, color: tuple[int, int, int], opacity: float
) -> MeshItem:
    """The surface of ``factor`` · qz (qz itself for None) at height scale ``hs``, one-colour;
    the mesh of the last call with the same grid, qz, factor and scale is reused."""
    kind = (color, opacity)
    hit = _LAST_PRESSURE.get(kind)
    if (
        hit is not None
        and hit[0] is pad
        and hit[2] == factor
        and hit[3] == hs
        and hit[1].shape == qz.shape
        and np.array_equal(hit[1], qz)
    ):
        return hit[4]
    z = pad.values(qz if factor is None else factor * qz) * hs
    m = _surface_mesh(pad, z, color=color, opacity=opacity)
    m.vertices.flags.writeable = False
    _LAST_PRESSURE[kind] = (pad, np.array(qz, copy=True), factor, hs, m)
    return m


def _edge_lines(
    result: SteadyResult, pad: _Padded, heights: np.ndarray, lift: float, highlight: tuple[str, ...]
) -> tuple[dict[str, LinesItem], list[tuple[str, str]]]:
    """The edges of ``result`` drawn on the stress surface (lifted by ``lift``), one line node
    per kind; the heights of every edge point are interpolated in one pass."""
    grid = result.grid
    parts: list[tuple[int, str, np.ndarray]] = []
    for e in result.edges:
        order = _EDGE_ORDER.get(e.kind)
        if order is None:
            continue
        pts = np.asarray(e.points, dtype=float).reshape(-1, 2)
        if pts.shape[0] == 0:
            continue
        if pts.shape[0] == 1:  # one row: a segment across its strip
            j = int(np.argmin(np.abs(grid.eta - pts[0, 1])))
            w = 0.5 * float(grid.width[j])
            pts = np.array([[pts[0, 0], pts[0, 1] - w], [pts[0, 0], pts[0, 1] + w]])
        parts.append((order, e.kind, pts))
    if not parts:
        return {}, []
    # the polylines grouped by kind in a fixed order (the legend does not shuffle between
    # frames), each kind's in the order given; all their points in one array, scene
    # coordinates on the surface, and the segments gathered from it by index
    parts.sort(key=_first)
    allp = np.concatenate([q for _, _, q in parts]) if len(parts) > 1 else parts[0][2]
    _finite("edge points", allp)
    n = allp.shape[0]
    x, y = allp[:, 0], allp[:, 1]
    sc = np.empty((n, 3), dtype=np.float32)
    sc[:, 0] = x
    sc[:, 1] = -y
    sc[:, 2] = _height_at(pad, heights, x, y) + lift
    counts: dict[str, int] = {}
    ends: list[int] = []  # the last point of each polyline but the last: no segment from it
    m = 0
    for _, kind, q in parts:
        counts[kind] = counts.get(kind, 0) + len(q) - 1
        m += len(q)
        ends.append(m - 1)
    i0 = np.arange(n - 1)
    if len(parts) > 1:
        keep = np.ones(n - 1, dtype=bool)
        keep[ends[:-1]] = False
        i0 = i0[keep]
    segs = sc[i0[:, None] + _SEGMENT_ENDS]  # (segments, 2, 3)
    lines: dict[str, LinesItem] = {}
    legend: list[tuple[str, str]] = []
    start = 0
    for kind, k in counts.items():
        _, hexcol, text = _EDGE_STYLE[kind]
        thick = EDGE_THICKNESS * (HIGHLIGHT_GAIN if kind in highlight else 1.0)
        lines[f"/patch/edges/{kind}"] = LinesItem(segs[start : start + k], _EDGE_RGB[kind], thick)
        start += k
        legend.append((text, hexcol))
    return lines, legend


def _first(t: tuple[Any, ...]) -> Any:
    return t[0]


_CHECKED_FIELDS = ("x", "y", "qx", "qy", "qz", "ux", "uy")


def build_patch_scene(
    result: SteadyResult,
    opts: DisplayOptions | None = None,
    camber: float | None = None,
    scenario: Scenario | None = None,
) -> SceneData:
    """The operating-point scene of one :class:`SteadyResult` (single point, with fields).

    Nodes: "/patch/surface", "/patch/bound", "/patch/pressure", "/patch/bristles",
    "/patch/edges/{sliding,adhesion,leading,trailing,travelling}", "/patch/force",
    "/patch/moment", "/patch/labels/force", "/patch/labels/moment"; for the exact theory (Ch. 5)
    also "/patch/trajectories" (:func:`trajectory_lines`), "/patch/camber_centre" and its label
    (:func:`camber_centre_items`), "/patch/domains/P1" … with labels "/patch/labels/domains/P1"
    … (:func:`domain_items`); for both theories "/patch/wheel/rim", "/patch/wheel/axis" and
    "/patch/labels/wheel" (:func:`wheel_items`; ``camber`` = γ in rad, default from the
    result's ϕγ). With ``scenario`` (the scenario of ``result``) the wheel takes γ and the
    camber ratio χγ from it and its label shows γ only when the scenario fixes it
    (:func:`camber_given`), χγ otherwise; ``camber`` is then ignored. Absent when empty or
    switched off.

    The surfaces live on the node grid padded with a row at η = −b and one at η = +b (rectangle
    and thin tyre: copies of the nearest row, so the thin tyre's single row is extruded across
    the width; ellipse: rows collapsed to x = 0 with zero values), so they reach the outline:
    (n_eta + 2)(n_xi + 1) vertices and 2(n_eta + 1) n_xi triangles, vertex index
    row·(n_xi + 1) + node with rows ascending in book y.

    Colours: the surface by :func:`~patchviz.viz.colors.region_colors` over [0, μqz*] (qt) or
    [−μqz*, μqz*] (qx, qy); for μ = ∞ over the field's own max |value|. Edges are drawn on the
    stress surface (lifted 0.003 a); an edge that is a single point (one grid row, e.g. the
    thin tyre) becomes a segment across that row's strip. Bristles lie 0.003 a above the road
    plane (Z = 0 is the road surface level; the road plane itself is at −0.004 a). The force
    arrow (μFz ↦ 1.2 a; Fz for μ = ∞) and the Mz arc (radius 0.3 a, extent
    3π|Mz|/(μFz a) rad capped at 1.8π, centred on the forward direction) are drawn at O,
    lifted above the tallest surface (by 0.08 a) so that no surface hides them; see the module
    docstring for the sense.
    """
    opts = DisplayOptions() if opts is None else opts
    f = _single_fields(result)
    p = result.params
    a = p.a
    lift = LIFT_FRAC * a
    finite_mu = math.isfinite(p.mu)
    checked = [np.asarray(getattr(f, name), dtype=float) for name in _CHECKED_FIELDS]
    # all finite when the sum of their sums is (a NaN or infinity anywhere makes it non-finite)
    if not math.isfinite(sum(float(np.add.reduce(v, axis=None)) for v in checked)):
        for name, v in zip(_CHECKED_FIELDS, checked):
            _finite(f"fields.{name}", v)

    ux, uy = np.asarray(f.ux, dtype=float), np.asarray(f.uy, dtype=float)
    umax = float(np.max(np.hypot(ux, uy)))
    mag = opts.bristle_magnification if opts.bristle_magnification is not None else _magnification(a, umax)
    q = np.asarray(getattr(f, opts.quantity), dtype=float)  # qt, qx or qy
    q_max = float(np.max(np.abs(q))) if q.size else None
    hs = opts.height_scale if opts.height_scale is not None else auto_height_scale(p, opts, q_max)
    adh = np.asarray(f.adhesion, dtype=bool)
    signed = opts.signed

    pad = _padded(result)
    vals = pad.values(q)
    heights = vals * hs
    ref = reference_stress(p) if finite_mu else float(np.max(np.abs(q)))
    if not ref > 0:
        ref = p.qz_star
    vmin, vmax = (-ref, ref) if signed else (0.0, ref)

    meshes: dict[str, MeshItem] = {}
    lines: dict[str, LinesItem] = {}
    labels: dict[str, LabelItem] = {}
    legend: list[tuple[str, str]] = list(_region_legend())

    vc = colors.region_colors(vals, pad.mask(adh), vmin, vmax, signed=signed)
    meshes["/patch/surface"] = _surface_mesh(pad, heights, vertex_colors=vc, opacity=opts.surface_opacity)

    qz = np.asarray(f.qz, dtype=float)
    if opts.show_bound and finite_mu:
        meshes["/patch/bound"] = _pressure_mesh(pad, qz, p.mu, hs, colors.BOUND, BOUND_OPACITY)
        legend.append(("friction bound μqz", colors.BOUND_HEX))
        mu_k = getattr(p.friction, "mu_k", None)  # a law with a kinetic coefficient below μs
        if mu_k is not None and math.isfinite(float(mu_k)) and float(mu_k) < p.mu:
            meshes["/patch/bound_kinetic"] = _pressure_mesh(
                pad, qz, float(mu_k), hs, colors.BOUND_KINETIC, BOUND_OPACITY
            )
            legend.append(("kinetic bound μk qz", colors.BOUND_KINETIC_HEX))
    if opts.show_pressure:
        meshes["/patch/pressure"] = _pressure_mesh(pad, qz, None, hs, colors.PRESSURE, PRESSURE_OPACITY)
        legend.append(("pressure qz", colors.PRESSURE_HEX))

    # bristles: segments root -> root + m·u, 0.003 a above the road (book z = −lift)
    if opts.show_bristles:
        s = opts.bristle_stride
        sl = (slice(None, None, s), slice(None, None, s))
        x, y = np.asarray(f.x, dtype=float)[sl].ravel(), np.asarray(f.y, dtype=float)[sl].ravel()
        if x.size:
            pts = np.empty((x.size, 2, 3), dtype=np.float32)
            pts[:, 0, 0] = x
            np.negative(y, out=pts[:, 0, 1])
            pts[:, 1, 0] = x + mag * ux[sl].ravel()
            pts[:, 1, 1] = -(y + mag * uy[sl].ravel())
            pts[:, :, 2] = lift
            col = _BRISTLE_SEGMENT_COLORS.take(adh[sl].ravel().astype(np.intp), axis=0)
            lines["/patch/bristles"] = LinesItem(pts, col, BRISTLE_THICKNESS)

    # edges
    if opts.show_edges:
        el, eleg = _edge_lines(result, pad, heights, lift, opts.highlight)
        lines.update(el)
        legend.extend(eleg)

    # exact theory (Ch. 5): trajectories, cambering centre, domains
    if opts.show_trajectories:
        tl = trajectory_lines(result, pad, heights)
        if tl is not None:
            lines["/patch/trajectories"] = tl
            legend.append(("bristle trajectories (5.15a)", colors.TRAJECTORY_HEX))
        cl, clab = camber_centre_items(result)
        lines.update(cl)
        labels.update(clab)
        if cl:
            legend.append(("cambering centre Cγ (5.10)", colors.CAMBER_CENTRE_HEX))
    if opts.show_domains:
        dm, dlab, dleg = domain_items(result, pad, heights)
        meshes.update(dm)
        labels.update(dlab)
        legend.extend(dleg)

    # force and moment at O
    Fx, Fy, Mz = float(result.Fx), float(result.Fy), float(result.Mz)
    Fref = force_reference(p)
    force_scale = FORCE_TARGET_FRAC * a / Fref
    moment_scale = MOMENT_GAIN / (Fref * a)
    has_moment = abs(Mz) > 1e-6 * Fref * a
    sense = ("clockwise" if Mz > 0 else "counterclockwise") if has_moment else "none"
    if opts.show_vectors:
        # drawn above the tallest surface so the surfaces never hide them (O is straight below)
        zv = max((float(m.vertices[:, 2].max()) for m in meshes.values()), default=0.0) + VECTOR_LIFT_FRAC * a
        tip = (Fx * force_scale, -(Fy * force_scale), zv)  # the scene point of book (Fx, Fy)·scale
        L = float(math.hypot(Fx, Fy) * force_scale)
        if L > 1e-6 * a:
            head = min(0.3 * L, 0.12 * a)
            lines["/patch/force"] = LinesItem(
                _arrow((0.0, 0.0, zv), tip, head), np.array(colors.FORCE, np.uint8), VECTOR_THICKNESS
            )
            text = f"Ft = {_fmt(math.hypot(Fx, Fy), 'N', Fref)} "
            text += f"(Fx = {_fmt(Fx, 'N', Fref)}, Fy = {_fmt(Fy, 'N', Fref)})"
            # 0.1 a beyond the tip, along the arrow
            labels["/patch/labels/force"] = LabelItem(
                text, (tip[0] + 0.1 * a * (tip[0] / L), tip[1] + 0.1 * a * (tip[1] / L), zv)
            )
            legend.append(("force Ft", colors.FORCE_HEX))
        ext = min(moment_scale * abs(Mz), MOMENT_MAX_EXTENT)
        if has_moment:
            sg = 1.0 if Mz > 0 else -1.0  # +: clockwise seen from above = decreasing scene angle
            r = MOMENT_RADIUS_FRAC * a
            nseg = max(8, int(math.ceil(ext / (math.pi / 32))))
            th = _linspace(sg * ext / 2, -sg * ext / 2, nseg + 1)
            arc = np.empty((nseg + 1, 3))
            np.multiply(r, np.cos(th), out=arc[:, 0])
            np.multiply(r, np.sin(th), out=arc[:, 1])
            arc[:, 2] = zv
            end = arc[-1]
            t_end = float(th[-1])
            head = 0.1 * a
            tang0, tang1 = sg * math.sin(t_end), -sg * math.cos(t_end)
            tail = (end[0] - tang0 * head, end[1] - tang1 * head, end[2])
            barbs = _arrow(tail, end, head)[1:]
            segs = np.empty((nseg + 2, 2, 3), dtype=np.float32)
            segs[:nseg, 0] = arc[:-1]
            segs[:nseg, 1] = arc[1:]
            segs[nseg:] = barbs
            lines["/patch/moment"] = LinesItem(segs, np.array(colors.MOMENT, np.uint8), VECTOR_THICKNESS)
            mid = arc[len(arc) // 2]
            labels["/patch/labels/moment"] = LabelItem(
                f"Mz = {_fmt(Mz, 'N·m', Fref * a)}", np.array([mid[0] * 1.45, mid[1] * 1.45, zv])
            )
            legend.append(("moment Mz", colors.MOMENT_HEX))

    wheel_info: dict[str, Any] = {}
    if opts.show_wheel:
        if scenario is not None:
            sl = scenario.slip
            g = wheel_pose(scenario.tyre, sl.sigma_x, sl.sigma_y, sl.phi_gamma).gamma
            wl, wlab, wheel_info = wheel_items(
                result,
                math.nan if g is None else g,
                gamma_shown=camber_given(scenario),
                chi_gamma=camber_ratio(sl.phi_gamma, sl.phi_psi),
            )
        else:
            wl, wlab, wheel_info = wheel_items(result, camber)
        lines.update(wl)
        labels.update(wlab)
        if wl:
            legend.append(("wheel (schematic)", colors.WHEEL_HEX))

    info = {
        **wheel_info,
        "theory": result.theory,
        "quantity": opts.quantity,
        "height_scale": float(hs),
        "magnification": float(mag),
        "force_scale": float(force_scale),
        "moment_scale": float(moment_scale),
        "moment_sense": sense,
        "vmin": float(vmin),
        "vmax": float(vmax),
        "value_max": q_max if q_max is not None else float(np.max(np.abs(q))),
        "max_deflection": umax,
    }
    lines = _scaled(lines, opts.line_scale)
    return SceneData(meshes, lines, labels, _colorbar(opts.quantity, signed, vmin, vmax), legend, info)


def _scaled(lines: dict[str, LinesItem], k: float) -> dict[str, LinesItem]:
    """The lines ``k`` times thicker (unchanged for k = 1)."""
    if k == 1.0:
        return lines
    return {n: LinesItem(ln.points, ln.colors, ln.thickness * k) for n, ln in lines.items()}


# ---------------------------------------------------------------------- the static scene
def _outline(params: TyreParams, n: int = 96) -> np.ndarray:
    """Closed patch outline in book (x, y), (M, 2), first point repeated at the end."""
    a, b = params.a, params.b
    if params.shape == "rectangular" or params.thin:
        pts = np.array([[a, -b], [a, b], [-a, b], [-a, -b]])
    else:
        t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        pts = np.column_stack([a * np.cos(t), b * np.sin(t)])
    return np.vstack([pts, pts[:1]])


def scale_bar_length(a: float) -> tuple[float, float]:
    """(length, tick) of the scale bar, m: the largest 1, 2, 5 × 10^k not above a; ticks at
    length/5 (length/4 for a 2 × 10^k bar): 0.05 m with 0.01 m ticks for a = 0.075 m."""
    k = math.floor(math.log10(a))
    best = 10.0**k
    for m in (1.0, 2.0, 5.0):
        if m * 10.0**k <= a * (1 + 1e-12):
            best = m * 10.0**k
    mant = round(best / 10.0 ** math.floor(math.log10(best) + 1e-12))
    tick = best / 4.0 if mant == 2 else best / 5.0
    return float(f"{best:.12g}"), float(f"{tick:.12g}")


def build_static_scene(params: TyreParams, opts: DisplayOptions | None = None) -> SceneData:
    """The scene parts that depend on the tyre only.

    "/road/plane": a light-grey square of half-side 1.5 max(a, b) at Z = −0.004 a (opacity 0.6
    for the signed quantities so the part of a surface below the road shows, 1 otherwise);
    "/road/outline": the patch outline at Z = −0.002 a; "/road/axes": the book's x (forward,
    vermillion), y (right, green) and z (down, blue) as short arrows (length 0.4 a) from a
    point 0.4 a above the road at the rear-left corner, so the z arrow ends on the road;
    labels "/road/labels/x", "/road/labels/y", "/road/labels/z"; "/road/scale": a scale bar on
    the right of the patch (:func:`scale_bar_length`) with "/road/labels/scale".
    """
    opts = DisplayOptions() if opts is None else opts
    a, b = params.a, params.b
    h = 1.5 * max(a, b)
    zr = -ROAD_Z_FRAC * a
    verts = np.array([[h, h, zr], [h, -h, zr], [-h, -h, zr], [-h, h, zr]])
    # scene corners: (+X,+Y), (+X,−Y), (−X,−Y), (−X,+Y); normals +Z
    faces = np.array([[0, 3, 1], [1, 3, 2]])
    meshes = {
        "/road/plane": MeshItem(
            verts, faces, color=colors.ROAD, opacity=0.6 if opts.signed else 1.0, double_sided=True
        )
    }
    lines: dict[str, LinesItem] = {}
    labels: dict[str, LabelItem] = {}

    out = book_to_scene(*_outline(params).T, 0.5 * ROAD_Z_FRAC * a)
    lines["/road/outline"] = LinesItem(
        _polyline_segments(out), np.array(colors.OUTLINE, np.uint8), OUTLINE_THICKNESS
    )

    # axes triad
    La = 0.4 * a
    origin_book = np.array([-0.8 * h, -0.8 * h, -La])  # rear-left, La above the road
    segs, cols = [], []
    for axis, col, name in ((0, colors.AXIS_X, "x"), (1, colors.AXIS_Y, "y"), (2, colors.AXIS_Z, "z")):
        tip_book = origin_book.copy()
        tip_book[axis] += La
        o_s, t_s = book_to_scene(*origin_book), book_to_scene(*tip_book)
        if axis == 2:
            t_s[2] += 1e-4 * a  # end just on the road
            d = t_s - o_s
            side = np.array([0.12 * a, 0.0, 0.0])
            barbs = [np.stack([t_s, t_s - 0.3 * d + sd]) for sd in (side, -side)]
            arr = np.stack([np.stack([o_s, t_s]), *barbs])
        else:
            arr = _arrow(o_s, t_s, 0.12 * a)
        segs.append(arr)
        cols.append(np.broadcast_to(np.array(col, np.uint8), arr.shape))
        offset = (t_s - o_s) / La * 0.12 * a
        if axis == 2:
            offset = np.array([0.0, 0.1 * a, 0.0])
        labels[f"/road/labels/{name}"] = LabelItem(name, t_s + offset)
    lines["/road/axes"] = LinesItem(np.concatenate(segs), np.concatenate(cols), AXES_THICKNESS)

    # scale bar on the right side (book +y), centred in x
    L, tick = scale_bar_length(a)
    yb = b + 0.5 * (h - b)
    zs = 0.5 * ROAD_Z_FRAC * a
    bar = [np.stack([book_to_scene(-L / 2, yb, -zs), book_to_scene(L / 2, yb, -zs)])]
    nt = int(round(L / tick))
    for k in range(nt + 1):
        xk = -L / 2 + k * tick
        tl = (0.08 if k in (0, nt) else 0.04) * a
        bar.append(np.stack([book_to_scene(xk, yb - tl, -zs), book_to_scene(xk, yb + tl, -zs)]))
    lines["/road/scale"] = LinesItem(np.stack(bar), np.array(colors.SCALE_BAR, np.uint8), SCALE_THICKNESS)
    labels["/road/labels/scale"] = LabelItem(f"{L:g} m", book_to_scene(0.0, yb + 0.2 * a, -zs))

    legend = [
        ("x (forward)", colors.AXIS_X_HEX),
        ("y (right)", colors.AXIS_Y_HEX),
        ("z (down)", colors.AXIS_Z_HEX),
        ("patch outline", colors.OUTLINE_HEX),
    ]
    info = {
        "road_z": float(zr),
        "plane_half_size": float(h),
        "scale_length": L,
        "scale_tick": tick,
        "axes_length": float(La),
    }
    lines = _scaled(lines, opts.line_scale)
    return SceneData(meshes, lines, labels, None, legend, info)


# ---------------------------------------------------------------------- camera
# The explorer's views, as directions from the look-at point towards the camera in the scene's
# axes (X = book x forward, Y = −book y, Z up); :func:`fit_camera` finds the distance and the
# look-at point. "patch": from the right of the tyre (book +y), a little behind and above, so
# the direction of motion x runs to the right of the screen.
CAMERA_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "patch": (-1.3, -3.6, 2.45),
    "top": (0.0, -0.05, 4.6),
    "side": (0.0, -4.8, 0.65),
    "front": (4.8, -0.4, 0.75),
    "leading_edge": (1.8, -2.0, 1.4),
    "trailing_edge": (-1.8, -2.0, 1.4),
    "wheel": (-2.2, -5.2, 2.8),
}
CAMERA_FOV = math.radians(75.0)  # vertical field of view of viser's camera, rad
CAMERA_MARGIN_PX = 10.0  # free border kept inside the 3-D view, px
# viser's scene labels (screen-size mode): a 12 px em in a view 800 px tall, scaled with the
# view's height; the text's top-left corner at the label's position; an em per 0.62 characters
# of the label font (measured: "Ft = 2111 N (Fx = 0 N, Fy = 2111 N)", 34 characters, 192 px at
# a 10.8 px em), plus a little padding
LABEL_EM_PX = 12.0
LABEL_EM_REFERENCE_HEIGHT = 800.0
LABEL_CHAR_EM = 0.62
LABEL_PAD_EM = 0.5
LABEL_HEIGHT_EM = 1.5


@dataclass(frozen=True)
class CameraFrame:
    """A camera in scene coordinates (m): ``position``, ``look_at``; the view it was fitted to
    (``width_px`` × ``height_px``, vertical field of view ``fov`` in rad); ``distance`` from the
    camera to the look-at point (m)."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    fov: float
    width_px: float
    height_px: float
    distance: float


def label_size_px(text: str, view_height_px: float) -> tuple[float, float]:
    """(width, height) in px of a scene label of ``text`` in a 3-D view ``view_height_px`` tall
    (the label constants above)."""
    em = LABEL_EM_PX * float(view_height_px) / LABEL_EM_REFERENCE_HEIGHT
    return (len(text) * LABEL_CHAR_EM + LABEL_PAD_EM) * em, LABEL_HEIGHT_EM * em


def _bbox_corners(pts: np.ndarray) -> np.ndarray:
    p = np.asarray(pts, dtype=float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


# what a framing leaves out: the road plane (background), the axes triad and the scale bar with
# their labels (they may be cut at the border), and the wheel schematic (drawn larger than the
# patch; its label is kept)
# not framed: the road, the axes triad and the wheel schematic (they would shrink the patch);
# the scale bar and its label are, so that the view can be read off in metres
FRAMING_SKIPS = (
    "/road/plane",
    "/road/axes",
    "/road/labels/x",
    "/road/labels/y",
    "/road/labels/z",
    "/patch/wheel/",
)


def framing_items(*scenes: SceneData) -> tuple[np.ndarray, list[LabelItem]]:
    """What a view of ``scenes`` must show: the corners of the bounding box of every mesh and
    line item (the patch's surfaces, edges, bristles, force, moment, domains, Cγ and the patch
    outline) as (N, 3) scene points, and every label (force, moment, wheel, domains, Cγ), all
    but the items of :data:`FRAMING_SKIPS`."""
    pts, labels = [], []
    for sc in scenes:
        for name, item in [*sc.meshes.items(), *sc.lines.items()]:
            if name.startswith(FRAMING_SKIPS):
                continue
            arr = item.vertices if isinstance(item, MeshItem) else item.points
            if arr.size:
                pts.append(_bbox_corners(arr))
        labels += [lb for n, lb in sc.labels.items() if not n.startswith(FRAMING_SKIPS)]
    points = np.concatenate(pts) if pts else np.zeros((0, 3))
    return points, labels


def _view_basis(view: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(v, r, u): unit vector towards the camera, screen right and screen up, for a Z-up scene."""
    v = np.asarray(view, dtype=float)
    n = float(np.linalg.norm(v))
    if not (math.isfinite(n) and n > 0.0):
        raise ValueError(f"view = {tuple(view)!r} is not valid; valid: a finite, non-zero direction")
    v = v / n
    f = -v
    r = np.cross(f, np.array([0.0, 0.0, 1.0]))
    if float(np.linalg.norm(r)) < 1e-6:  # straight down: x forward is screen up
        r = np.array([0.0, -1.0, 0.0])
    r = r / np.linalg.norm(r)
    u = np.cross(r, f)
    return v, r, u


def fit_camera(
    points: np.ndarray,
    labels: list[LabelItem] | tuple[LabelItem, ...],
    view: tuple[float, float, float],
    width_px: float,
    height_px: float,
    fov: float = CAMERA_FOV,
    margin_px: float = CAMERA_MARGIN_PX,
) -> CameraFrame:
    """The nearest camera looking along ``−view`` (a direction towards the camera, scene axes)
    that shows every point of ``points`` (N, 3, m) and every label whole (its text box, of
    :func:`label_size_px`, to the right of and below its position) inside a 3-D view of
    ``width_px`` × ``height_px`` px with a vertical field of view ``fov`` (rad), ``margin_px``
    from its borders. The look-at point is moved in the screen plane to centre what is shown.

    Pinhole projection: a point at depth z (m along the view) and screen offsets (x, y) (m)
    from the look-at point is drawn at x / (z tan(fov/2) W/H), y / (z tan(fov/2)) of the
    half-width and half-height. For a distance D every point bounds the screen-plane shift of
    the look-at point to an interval; the smallest D whose intervals overlap (they widen with
    D) is found by bisection. A label too long for the view is fitted by its position only.
    """
    W, H = float(width_px), float(height_px)
    for name, v in (("width_px", W), ("height_px", H)):
        if not (math.isfinite(v) and 16.0 <= v <= 16384.0):
            raise ValueError(f"{name} = {v!r} is out of range; valid range: [16, 16384] px")
    if not (math.isfinite(fov) and 0.05 < fov < 3.0):
        raise ValueError(f"fov = {fov!r} is out of range; valid range: (0.05, 3) rad")
    if not (math.isfinite(margin_px) and 0.0 <= margin_px < 0.25 * min(W, H)):
        raise ValueError(f"margin_px = {margin_px!r} is out of range; valid range: [0, {0.25 * min(W, H):g})")
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    anchors = np.array([lb.position for lb in labels], dtype=float).reshape(-1, 3)
    sizes = np.array([label_size_px(lb.text, H) for lb in labels], dtype=float).reshape(-1, 2)
    too_wide = (sizes[:, 0] + 2 * margin_px >= W) | (sizes[:, 1] + 2 * margin_px >= H)
    sizes[too_wide] = 0.0
    allp = np.concatenate([pts, anchors])
    if allp.shape[0] == 0:
        raise ValueError("fit_camera needs at least one point or label")
    _finite("camera framing points", allp)
    # NDC bounds per point: x in [xlo, xhi], y (up) in [ylo, yhi]
    m = margin_px
    n_p = pts.shape[0]
    w = np.concatenate([np.zeros(n_p), sizes[:, 0]])
    h = np.concatenate([np.zeros(n_p), sizes[:, 1]])
    xlo, xhi = 2 * m / W - 1.0, 1.0 - 2 * (m + w) / W
    ylo, yhi = -1.0 + 2 * (m + h) / H, 1.0 - 2 * m / H
    v, r, u = _view_basis(np.asarray(view, dtype=float))
    centre = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
    rel = allp - centre
    x, y, depth = rel @ r, rel @ u, -(rel @ v)  # depth: along the view, from the centre
    ty_half = math.tan(0.5 * fov)
    tx_half = ty_half * W / H
    extent = float(np.max(np.linalg.norm(rel, axis=1))) or 1.0

    def shifts(D: float) -> tuple[float, float] | None:
        z = D + depth
        if np.any(z <= 1e-3 * extent):
            return None
        sx_lo = np.max(x - xhi * z * tx_half)
        sx_hi = np.min(x - xlo * z * tx_half)
        sy_lo = np.max(y - yhi * z * ty_half)
        sy_hi = np.min(y - ylo * z * ty_half)
        if sx_lo > sx_hi or sy_lo > sy_hi:
            return None
        return 0.5 * (sx_lo + sx_hi), 0.5 * (sy_lo + sy_hi)

    lo, hi = 0.0, 2.0 * extent
    while shifts(hi) is None:
        lo, hi = hi, 2.0 * hi
        if hi > 1e6 * extent:  # pragma: no cover - every bound widens with D
            raise ValueError("fit_camera found no distance that shows every point")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if shifts(mid) is None:
            lo = mid
        else:
            hi = mid
    sx, sy = shifts(hi)  # type: ignore[misc]
    target = centre + sx * r + sy * u
    pos = target + hi * v
    return CameraFrame(
        tuple(float(c) for c in pos), tuple(float(c) for c in target), float(fov), W, H, float(hi)
    )


def project_px(frame: CameraFrame, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2), x right and y down from the top-left corner of the view, of scene
    points (N, 3) seen by ``frame`` (the projection of :func:`fit_camera`)."""
    pos, at = np.asarray(frame.position), np.asarray(frame.look_at)
    v, r, u = _view_basis(pos - at)
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - pos
    z = -(rel @ v)
    ty_half = math.tan(0.5 * frame.fov)
    tx_half = ty_half * frame.width_px / frame.height_px
    ndc_x = (rel @ r) / (z * tx_half)
    ndc_y = (rel @ u) / (z * ty_half)
    return np.column_stack([(ndc_x + 1.0) * 0.5 * frame.width_px, (1.0 - ndc_y) * 0.5 * frame.height_px])


def frame_scene(
    view: str | tuple[float, float, float],
    width_px: float,
    height_px: float,
    *scenes: SceneData,
    fov: float = CAMERA_FOV,
) -> CameraFrame:
    """:func:`fit_camera` of :func:`framing_items` of ``scenes`` for a view of :data:`CAMERA_DIRECTIONS`
    (or a direction towards the camera)."""
    if isinstance(view, str):
        if view not in CAMERA_DIRECTIONS:
            raise ValueError(f"view = {view!r} is not valid; valid values: {', '.join(CAMERA_DIRECTIONS)}")
        view = CAMERA_DIRECTIONS[view]
    points, labels = framing_items(*scenes)
    return fit_camera(points, labels, view, width_px, height_px, fov=fov)


# ---------------------------------------------------------------------- export
def scene_to_trimesh(scene: SceneData) -> trimesh.Scene:
    """A :class:`trimesh.Scene` of ``scene`` (for the GLB export), node and geometry names equal
    to the scene-node names.

    Meshes become :class:`trimesh.Trimesh` (``process=False``: vertices and faces kept as they
    are) with per-vertex RGBA colours: the vertex colours, or ``color`` repeated, with alpha
    multiplied by the opacity; ``double_sided`` is kept in ``geometry.metadata``. Lines become
    :class:`trimesh.path.Path3D` with one Line entity per segment, coloured by the segment's
    start colour (glTF LINES keep per-vertex colours; the pixel thickness is not representable
    and is stored in ``metadata["thickness_px"]``). Labels, the legend and ``info`` go into
    ``scene.metadata`` (labels as {name: {"text", "position"}}).
    """
    import trimesh

    ts = trimesh.Scene()
    for name, m in scene.meshes.items():
        if m.vertex_colors is not None:
            vc = m.vertex_colors.copy()
        else:
            vc = np.empty((len(m.vertices), 4), dtype=np.uint8)
            vc[:, :3] = m.color
            vc[:, 3] = 255
        vc[:, 3] = np.rint(vc[:, 3].astype(float) * m.opacity).astype(np.uint8)
        tm = trimesh.Trimesh(
            vertices=m.vertices.astype(np.float64),
            faces=m.faces.astype(np.int64),
            vertex_colors=vc,
            process=False,
        )
        tm.metadata["double_sided"] = bool(m.double_sided)
        tm.metadata["name"] = name
        ts.add_geometry(tm, geom_name=name, node_name=name)
    for name, ln in scene.lines.items():
        n = len(ln.points)
        if n == 0:
            continue
        verts = ln.points.reshape(-1, 3).astype(np.float64)
        ents = [trimesh.path.entities.Line(np.array([2 * k, 2 * k + 1])) for k in range(n)]
        path = trimesh.path.Path3D(entities=ents, vertices=verts, process=False)
        col = np.empty((n, 4), dtype=np.uint8)
        col[:, :3] = ln.colors[:, 0, :]
        col[:, 3] = 255
        path.colors = col
        path.metadata["thickness_px"] = float(ln.thickness)
        path.metadata["name"] = name
        ts.add_geometry(path, geom_name=name, node_name=name)
    ts.metadata["labels"] = {
        k: {"text": v.text, "position": v.position.tolist()} for k, v in scene.labels.items()
    }
    ts.metadata["legend"] = [list(x) for x in scene.legend]
    ts.metadata["info"] = dict(scene.info)
    return ts
