"""Colour-blind-safe palette and colour maps for the contact-patch scene and the plots.

Pure numpy: the maps are embedded as sRGB control points (no matplotlib) and interpolated
linearly in sRGB; every sequential map is monotone in CIE L* lightness, so it stays readable in
grey scale and for colour-blind viewers.

Region convention, used everywhere in patchviz: **adhesion is blue, sliding is orange /
vermillion** (the Okabe–Ito blue–orange pair, distinct for protan, deutan and tritan vision).
The magnitude of a stress is carried by lightness (light = small, dark = large).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

RGB = tuple[int, int, int]


def lighter(hex_color: str, f: float = 0.45) -> str:
    """``hex_color`` mixed with white by ``f`` in [0, 1] (the classic theory's curves beside the
    exact theory's in the same hue, told apart in the legend's swatches too)."""
    h = hex_color.lstrip("#")
    rgb = [int(h[i : i + 2], 16) for i in (0, 2, 4)]
    return rgb_to_hex(tuple(round(c + (255 - c) * f) for c in rgb))


def rgb_to_hex(rgb: Sequence[int]) -> str:
    """(r, g, b) in 0-255 → "#rrggbb"."""
    r, g, b = (int(v) for v in rgb[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


# ------------------------------------------------------------------ Okabe–Ito palette (0-255 sRGB)
OKABE_ITO: dict[str, RGB] = {
    "black": (0, 0, 0),
    "orange": (230, 159, 0),
    "sky_blue": (86, 180, 233),
    "bluish_green": (0, 158, 115),
    "yellow": (240, 228, 66),
    "blue": (0, 114, 178),
    "vermillion": (213, 94, 0),
    "reddish_purple": (204, 121, 167),
}

SLIDING_EDGE: RGB = OKABE_ITO["vermillion"]
ADHESION_EDGE: RGB = OKABE_ITO["blue"]
LEADING_EDGE: RGB = OKABE_ITO["bluish_green"]
TRAILING_EDGE: RGB = OKABE_ITO["sky_blue"]
FORCE: RGB = OKABE_ITO["black"]
MOMENT: RGB = OKABE_ITO["reddish_purple"]
TRAVELLING_EDGE: RGB = (40, 40, 40)  # transient: where the initial field has been swept out (4.9)
BOUND: RGB = (110, 110, 110)  # friction bound μqz (translucent grey)
BOUND_KINETIC: RGB = (150, 110, 170)  # the kinetic bound μk qz of a static/kinetic law (violet grey)
PRESSURE: RGB = OKABE_ITO["yellow"]  # pressure qz (translucent)
ROAD: RGB = (218, 218, 218)
OUTLINE: RGB = (70, 70, 70)
SCALE_BAR: RGB = (50, 50, 50)
AXIS_X: RGB = OKABE_ITO["vermillion"]  # red-ish
AXIS_Y: RGB = OKABE_ITO["bluish_green"]  # green-ish
AXIS_Z: RGB = OKABE_ITO["blue"]
# exact theory (Ch. 5): domains P1, P2, P3 of the rectangle (5.31), trajectories (5.15a), wheel
DOMAINS: dict[int, RGB] = {
    1: OKABE_ITO["yellow"],  # P1: entered through the front edge x = a (5.30a)
    2: OKABE_ITO["reddish_purple"],  # P2: entered through the side y = b sgn ϕγ (5.30b)
    3: OKABE_ITO["bluish_green"],  # P3: entered through the side y = −b sgn ϕγ (5.30c)
}
TRAJECTORY: RGB = (45, 45, 45)
CAMBER_CENTRE: RGB = OKABE_ITO["black"]
WHEEL: RGB = (80, 80, 80)
WHEEL_AXIS: RGB = OKABE_ITO["blue"]

SLIDING_EDGE_HEX = rgb_to_hex(SLIDING_EDGE)
ADHESION_EDGE_HEX = rgb_to_hex(ADHESION_EDGE)
LEADING_EDGE_HEX = rgb_to_hex(LEADING_EDGE)
TRAILING_EDGE_HEX = rgb_to_hex(TRAILING_EDGE)
FORCE_HEX = rgb_to_hex(FORCE)
MOMENT_HEX = rgb_to_hex(MOMENT)
TRAVELLING_EDGE_HEX = rgb_to_hex(TRAVELLING_EDGE)
BOUND_HEX = rgb_to_hex(BOUND)
BOUND_KINETIC_HEX = rgb_to_hex(BOUND_KINETIC)
PRESSURE_HEX = rgb_to_hex(PRESSURE)
OUTLINE_HEX = rgb_to_hex(OUTLINE)
AXIS_X_HEX = rgb_to_hex(AXIS_X)
AXIS_Y_HEX = rgb_to_hex(AXIS_Y)
AXIS_Z_HEX = rgb_to_hex(AXIS_Z)
DOMAINS_HEX: dict[int, str] = {k: rgb_to_hex(v) for k, v in DOMAINS.items()}
TRAJECTORY_HEX = rgb_to_hex(TRAJECTORY)
CAMBER_CENTRE_HEX = rgb_to_hex(CAMBER_CENTRE)
WHEEL_HEX = rgb_to_hex(WHEEL)

#: Line colours of the plot series, in order (Okabe–Ito without black, which marks the
#: operating point; yellow last because it is faint on white).
PLOT_COLORS: tuple[str, ...] = tuple(
    rgb_to_hex(OKABE_ITO[k])
    for k in ("blue", "vermillion", "bluish_green", "reddish_purple", "orange", "sky_blue", "yellow")
)
MARKER_HEX = FORCE_HEX


def _hexlist(*codes: str) -> np.ndarray:
    return np.array([[int(c[i : i + 2], 16) for i in (1, 3, 5)] for c in codes], dtype=float)


# ------------------------------------------------------------------ colour maps (control points)
_BLUES = _hexlist("#c6dbef", "#9ecae1", "#6baed6", "#4292c6", "#2171b5", "#08519c", "#08306b")
_ORANGES = _hexlist("#fdd0a2", "#fdae6b", "#fd8d3c", "#f16913", "#d94801", "#a63603", "#7f2704")
_MAPS: dict[str, np.ndarray] = {
    # light → dark blue (ColorBrewer Blues without its near-white end)
    "adhesion": _BLUES,
    # light → dark orange / vermillion (ColorBrewer Oranges without its near-white end)
    "sliding": _ORANGES,
    "viridis": _hexlist(
        "#440154",
        "#482878",
        "#3e4a89",
        "#31688e",
        "#26828e",
        "#1f9e89",
        "#35b779",
        "#6dcd59",
        "#b4de2c",
        "#fde725",
    ),
    "cividis": _hexlist(
        "#00204c",
        "#00336f",
        "#39486b",
        "#575c6d",
        "#707173",
        "#8a8779",
        "#a69d75",
        "#c4b56c",
        "#e4cf5b",
        "#ffea46",
    ),
    # diverging blue – white – orange for a signed quantity (t = 0.5 is zero)
    "signed": _hexlist(
        "#08306b", "#2171b5", "#6baed6", "#c6dbef", "#f7f7f7", "#fdd0a2", "#fd8d3c", "#d94801", "#7f2704"
    ),
    # mirrored region maps for signed stresses: dark at both ends, light at zero (t = 0.5);
    # the hue keeps the region, the sign is shown by the height of the surface
    "adhesion_signed": np.concatenate([_BLUES[::-1], _BLUES[1:]]),
    "sliding_signed": np.concatenate([_ORANGES[::-1], _ORANGES[1:]]),
}
MAP_NAMES: tuple[str, ...] = tuple(_MAPS)
SEQUENTIAL_INCREASING = ("viridis", "cividis")  # lightness grows with t
SEQUENTIAL_DECREASING = ("adhesion", "sliding")  # lightness falls with t
DIVERGING = ("signed", "adhesion_signed", "sliding_signed")  # lightness peaks (signed) or dips at 0.5


def cmap(name: str, t: object) -> np.ndarray:
    """Sample colour map ``name`` at ``t`` in [0, 1] (clipped; NaN → 0).

    Returns uint8 RGB of shape ``t.shape + (3,)``. Names: "adhesion" (light → dark blue),
    "sliding" (light → dark orange), "viridis", "cividis", "signed" (diverging blue – white –
    orange, 0.5 = zero), "adhesion_signed", "sliding_signed" (mirrored region maps, light at 0.5).
    """
    if name not in _MAPS:
        raise ValueError(f"colour map name = {name!r} is not valid; valid values: {', '.join(MAP_NAMES)}")
    tt = np.nan_to_num(np.asarray(t, dtype=float), nan=0.0, posinf=1.0, neginf=0.0)
    idx = np.rint(np.clip(tt, 0.0, 1.0) * (_LUT_SIZE - 1)).astype(np.intp)
    return _lut(name)[idx]


_LUT_SIZE = 4096  # table of each map: an index step of 1/4095 moves a channel by < 0.1 of a level


@functools.cache
def _lut(name: str) -> np.ndarray:
    """The map sampled at 4096 equally spaced t (linear between its control points), uint8 RGB;
    a table lookup is several times cheaper than interpolating every frame's nodes."""
    cp = _MAPS[name]
    s = np.linspace(0.0, 1.0, len(cp))
    tt = np.linspace(0.0, 1.0, _LUT_SIZE)
    out = np.stack([np.interp(tt, s, cp[:, c]) for c in range(3)], axis=-1)
    lut = np.clip(np.rint(out), 0, 255).astype(np.uint8)
    lut.setflags(write=False)
    return lut


@functools.cache
def _region_lut(sliding: str, adhesion: str, alpha: int) -> np.ndarray:
    """The tables of ``sliding`` and ``adhesion`` stacked, RGBA with ``alpha``, read-only."""
    rgb = np.concatenate([_lut(sliding), _lut(adhesion)])
    out = np.concatenate([rgb, np.full((rgb.shape[0], 1), alpha, dtype=np.uint8)], axis=1)
    out.setflags(write=False)
    return out


def lightness(rgb: object) -> np.ndarray:
    """CIE L* (0-100) of uint8 sRGB colours (..., 3)."""
    c = np.asarray(rgb, dtype=float)[..., :3] / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    y = lin @ np.array([0.2126, 0.7152, 0.0722])
    f = np.where(y > (6 / 29) ** 3, np.cbrt(y), y / (3 * (6 / 29) ** 2) + 4 / 29)
    return 116.0 * f - 16.0


def region_colors(
    values: object,
    adhesion_mask: object,
    vmin: float,
    vmax: float,
    signed: bool = False,
    alpha: int = 255,
) -> np.ndarray:
    """Per-node colours: adhesion nodes on the "adhesion" (blue) map, sliding nodes on the
    "sliding" (orange) map, so the two regions differ in hue at every value.

    ``values`` in Pa, ``adhesion_mask`` True where the bristle adheres (broadcast to ``values``).
    Unsigned: t = (v − vmin)/(vmax − vmin). Signed (qx, qy): t = 0.5 + 0.5 v/M with
    M = max(|vmin|, |vmax|) on the mirrored maps "adhesion_signed" / "sliding_signed": lightness
    shows |v| and hue the region; the sign is read from the surface height (and the colour bar's
    ticks run from −M to M). Non-finite values are coloured as t = 0 (unsigned) / zero (signed).
    Returns uint8 RGBA (..., 4) with the given ``alpha``.
    """
    v = np.asarray(values, dtype=float)
    adh = np.asarray(adhesion_mask, dtype=bool)
    scalar = v.ndim == 0
    if scalar:
        v, adh = v.reshape(1), adh.reshape(-1)
    if adh.shape != v.shape:
        adh = np.broadcast_to(adh, v.shape)
    lo, hi = float(vmin), float(vmax)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"vmin, vmax = {vmin!r}, {vmax!r} are not finite; valid range: finite reals")
    # the steps in place on one array (a frame's surface: every call is per frame)
    if signed:
        m = max(abs(lo), abs(hi))
        fill = 0.5
        if m > 0:
            t = 0.5 * v
            t /= m
            t += 0.5
        else:
            t = np.full(v.shape, 0.5)
        names = ("adhesion_signed", "sliding_signed")
    else:
        fill = 0.0
        if hi > lo:
            t = v - lo
            t /= hi - lo
        else:
            t = np.zeros(v.shape)
        names = ("adhesion", "sliding")
    if t.size and not math.isfinite(np.add.reduce(t, axis=None)):  # NaN -> fill, ±inf -> the ends
        t = np.nan_to_num(t, nan=fill)
    # one lookup in the two maps' tables stacked (sliding first, then adhesion), as cmap samples
    np.maximum(t, 0.0, out=t)
    np.minimum(t, 1.0, out=t)
    t *= _LUT_SIZE - 1
    np.rint(t, out=t)
    idx = t.astype(np.intp)
    np.add(idx, _LUT_SIZE, out=idx, where=adh)
    lut = _region_lut(names[1], names[0], int(min(max(alpha, 0), 255)))
    out = lut.take(idx, axis=0)
    return out[0] if scalar else out


def colorbar_image(map_names: Sequence[str], width: int = 256, height: int = 24) -> np.ndarray:
    """A colour-bar image, uint8 RGBA (height, width, 4): one horizontal stripe per map, stacked
    top to bottom in the order given, sharing the ``height`` rows (t = 0 at the left). The
    array is read-only and shared between calls with the same arguments."""
    names = (map_names,) if isinstance(map_names, str) else tuple(map_names)
    return _colorbar_image(names, int(width), int(height))


@functools.lru_cache(maxsize=32)
def _colorbar_image(names: tuple[str, ...], width: int, height: int) -> np.ndarray:
    if not names:
        raise ValueError("map_names is empty; valid: one or more colour map names")
    if int(width) < 2 or int(height) < len(names):
        raise ValueError(
            f"width, height = {width!r}, {height!r} are out of range; valid range: width >= 2, "
            f"height >= number of maps ({len(names)})"
        )
    t = np.linspace(0.0, 1.0, int(width))
    img = np.empty((int(height), int(width), 4), dtype=np.uint8)
    img[..., 3] = 255
    for name, rows in zip(names, np.array_split(np.arange(int(height)), len(names))):
        img[rows, :, :3] = cmap(name, t)[None, :, :]
    img.setflags(write=False)
    return img


def nice_ticks(vmin: float, vmax: float, n: int = 5) -> list[float]:
    """About ``n`` round tick values (steps 1, 2, 2.5, 5 × 10^k) inside [vmin, vmax]."""
    lo, hi = float(vmin), float(vmax)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"vmin, vmax = {vmin!r}, {vmax!r} are not finite; valid range: finite reals")
    if int(n) < 1:
        raise ValueError(f"n = {n!r} is out of range; valid range: integer >= 1")
    lo, hi = min(lo, hi), max(lo, hi)
    if hi == lo:
        return [lo + 0.0]
    raw = (hi - lo) / max(int(n) - 1, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw * (1 - 1e-12))
    eps = 1e-9 * step
    k0 = math.ceil((lo - eps) / step)
    k1 = math.floor((hi + eps) / step)
    out = []
    for k in range(k0, k1 + 1):
        v = float(f"{k * step:.12g}")
        out.append(0.0 if v == 0 else v)
    return out


_STRESS_UNITS = {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9}


def stress_unit(v: float) -> str:
    """The unit format_stress would pick for |v| (Pa, kPa, MPa or GPa)."""
    a = abs(float(f"{float(v):.3g}")) if math.isfinite(float(v)) else 0.0
    return "GPa" if a >= 1e9 else "MPa" if a >= 1e6 else "kPa" if a >= 1e3 else "Pa"


def format_stress(v: float, unit: str | None = None) -> str:
    """A stress in Pa as text with 3 significant figures: 1.234e5 → "123 kPa", 0 → "0 Pa".

    ``unit`` forces one of "Pa", "kPa", "MPa", "GPa" (e.g. a colour bar's common unit)."""
    x = float(v)
    if not math.isfinite(x):
        return f"{x} Pa"
    u = stress_unit(x) if unit is None else unit
    if u not in _STRESS_UNITS:
        raise ValueError(f"unit = {unit!r} is not valid; valid values: {', '.join(_STRESS_UNITS)}")
    s = f"{x / _STRESS_UNITS[u]:.3g}"
    if "e" in s:  # only for forced small units; fall back to plain notation
        s = f"{x / _STRESS_UNITS[u]:.0f}"
    if s in ("-0", "-0.0"):
        s = "0"
    return f"{s} {u}"
