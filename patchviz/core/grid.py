"""The (ξ, η) grid shared by the closed forms and the numerical solver (book (3.5)-(3.8)).

Rows sit at the midpoints of n_eta equal strips of the width 2b (midpoint rule in η); each row
carries n_xi equal cells from the leading edge ξ = 0 to the trailing edge ξT(η), so n_xi + 1
nodes. The thin-tyre line model has a single row at η = 0 of width 2b.

``qz`` is the tyre's pressure law (the parabola (3.9) by default) at the nodes. ``qz_march``,
which the numerical solver uses as its friction bound, is that pressure scaled on each row so
that the row's discrete load (the
trapezoid rule times the strip width) equals the exact load of its strip: the discrete pressure
then sums to Fz exactly, so full sliding gives |Ft| = μFz to round-off and |Ft| <= μFz holds
on every grid. The scale differs from 1 by O(h²).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from . import pressure
from .params import TyreParams

MAX_GRID_POINTS = 4_000_000


@dataclass(frozen=True)
class PatchGrid:
    """Grid nodes and weights. Arrays are (n_eta,) per row or (n_eta, n_xi + 1) per node; m, Pa."""

    n_xi: int
    n_eta: int
    eta: np.ndarray  # row coordinate η = y, m
    width: np.ndarray  # strip width of each row, m
    xL: np.ndarray  # leading edge x of each row, m
    xiT: np.ndarray  # trailing-edge ξ of each row, m
    h: np.ndarray  # cell length of each row, m
    xi: np.ndarray  # node ξ, m
    x: np.ndarray  # node x = xL − ξ, m
    y: np.ndarray  # node y = η, m
    qz: np.ndarray  # pressure (3.9), Pa
    qz_march: np.ndarray  # row-normalised pressure used by the numerical solver, Pa

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n_eta, self.n_xi + 1)

    def trapezoid_weights(self) -> np.ndarray:
        """Area weights (m²) of each node: trapezoid in ξ times the strip width."""
        w = np.ones(self.shape)
        w[:, 0] = w[:, -1] = 0.5
        return w * (self.h * self.width)[:, None]


def validate_grid(n_xi: int, n_eta: int) -> tuple[int, int]:
    for name, v, lo in (("n_xi", n_xi, 2), ("n_eta", n_eta, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"grid {name} = {v!r} is out of range; valid range: integer >= {lo}")
    if (n_xi + 1) * n_eta > MAX_GRID_POINTS:
        raise ValueError(
            f"grid = [{n_xi}, {n_eta}] has {(n_xi + 1) * n_eta} nodes; valid range: at most {MAX_GRID_POINTS}"
        )
    return int(n_xi), int(n_eta)


def strip_loads(params: TyreParams, eta: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Load (N) of each strip [η − w/2, η + w/2] under the tyre's pressure law; exact for the
    parabola (3.9) (per unit width a row carries (qz*/a²) ξT³/6, ξT = 2a√(1 − η²/b²) on the
    ellipse)."""
    return pressure.strip_loads(params, eta, width)


def make_grid(params: TyreParams, n_xi: int = 100, n_eta: int = 40) -> PatchGrid:
    """Build the grid of ``params``' patch with ``n_xi`` cells per row and ``n_eta`` rows.

    Grids are immutable (read-only arrays) and the last few are cached: the explorer asks for the
    same grid at every frame of a drag."""
    n_xi, n_eta = validate_grid(n_xi, n_eta)
    return _make_grid(params, n_xi, n_eta)


@functools.lru_cache(maxsize=16)
def _make_grid(params: TyreParams, n_xi: int, n_eta: int) -> PatchGrid:
    if params.thin:
        n_eta = 1
        eta = np.zeros(1)
        width = np.array([2.0 * params.b])
    else:
        d = 2.0 * params.b / n_eta
        eta = -params.b + (np.arange(n_eta) + 0.5) * d
        width = np.full(n_eta, d)
    xL = pressure.leading_edge(params, eta)
    xiT = 2.0 * xL
    h = xiT / n_xi
    s = np.linspace(0.0, 1.0, n_xi + 1)
    xi = xiT[:, None] * s[None, :]
    x = xL[:, None] - xi
    y = np.broadcast_to(eta[:, None], xi.shape).copy()
    if params.thin:
        q = pressure.qz_line(params, xi)
        strip_load = np.array([params.Fz])
    else:
        q = pressure.qz(params, xi, eta[:, None])
        strip_load = strip_loads(params, eta, width)
    wts = np.ones(n_xi + 1)
    wts[0] = wts[-1] = 0.5
    discrete = (q * wts).sum(-1) * h * width
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(discrete > 0.0, strip_load / discrete, 1.0)
    qm = q * scale[:, None]
    for arr in (eta, width, xL, xiT, h, xi, x, y, q, qm):
        arr.setflags(write=False)
    return PatchGrid(n_xi, n_eta, eta, width, xL, xiT, h, xi, x, y, q, qm)
