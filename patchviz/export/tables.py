"""CSV files of the export: the fields on the patch, every plotted curve, a transient run.

Every file starts with one header row naming each column and its unit in brackets; values are
written with full precision (``repr`` of the float); a NaN or infinite value is an error
(ValueError naming the item), never written.
"""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from ..viz.plots import PlotData
from .common import check_finite, csv_unit_label

FIELD_COLUMNS = (
    ("x", "x [m]"),
    ("y", "y [m]"),
    ("xi", "xi [m]"),
    ("eta", "eta [m]"),
    ("qz", "qz [Pa]"),
    ("ux", "ux [m]"),
    ("uy", "uy [m]"),
    ("qx", "qx [Pa]"),
    ("qy", "qy [Pa]"),
    ("adhesion", "adhesion [1 = adhesion, 0 = sliding]"),
)


def _write(rows: list[list[Any]], header: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _num(v: float) -> str:
    return repr(float(v))


def fields_csv(result: Any) -> str:
    """The node fields of a single operating point: one row per node (x, y book coordinates,
    ξ from the leading edge, η = y, the pressure qz, the deflections ux, uy, the shear stresses
    qx, qy and the adhesion flag); only the real nodes of a transient grid (not its padding)."""
    f = result.fields
    if f is None:
        raise ValueError("export of the fields CSV: the result has no fields (solve one point with fields)")
    shape = np.shape(f.qx)
    if len(shape) != 2:
        raise ValueError(f"export of the fields CSV: fields of shape {shape}; valid: one operating point")
    cols = {}
    for key, _ in FIELD_COLUMNS:
        v = getattr(f, key)
        arr = np.broadcast_to(np.asarray(v, dtype=float if key != "adhesion" else bool), shape)
        cols[key] = arr
    valid = np.ones(shape, dtype=bool)
    grid = result.grid
    if grid is not None and hasattr(grid, "valid"):
        valid = np.broadcast_to(np.asarray(grid.valid, dtype=bool), shape)
    flat = {k: v[valid].ravel() for k, v in cols.items()}
    for key, _ in FIELD_COLUMNS:
        if key != "adhesion":
            check_finite(f"field {key}", flat[key])
    n = flat["x"].size
    rows = [
        [*(_num(flat[k][i]) for k, _ in FIELD_COLUMNS[:-1]), "1" if flat["adhesion"][i] else "0"]
        for i in range(n)
    ]
    return _write(rows, [h for _, h in FIELD_COLUMNS])


def plot_csv(pd: PlotData) -> str:
    """One plot as a long table: series label, x, y (only the points of each series' own x range;
    the marker series is the operating point)."""
    check_finite(f"plot {pd.title!r} x", pd.x)
    rows: list[list[Any]] = []
    x = np.asarray(pd.x, dtype=float)
    for i, label in enumerate(pd.labels):
        y = np.asarray(pd.ys[i], dtype=float)
        if np.any(np.isinf(y)):
            raise ValueError(f"export of plot {pd.title!r}, series {label!r}: infinite values")
        ok = np.isfinite(y)  # NaN = outside the curve's own x range (aligned plot data)
        rows += [[label, _num(xv), _num(yv)] for xv, yv in zip(x[ok], y[ok])]
    return _write(rows, ["series", csv_unit_label(pd.x_label), csv_unit_label(pd.y_label)])


def transient_csv(run: Any) -> str:
    """A transient run on its common s grid: s [m], s̄ = s/2a [-], then Fx [N], Fy [N], Mz [N m]
    of every model, and the transient slips σ′ and the carcass deflection δ of the full contact
    patch when it ran."""
    s = check_finite("transient s", run.s)
    a2 = 2.0 * run.scenario.tyre.a
    header = ["s [m]", "s_bar [-]"]
    cols = [s, s / a2]
    for name, out in run.models.items():
        for k, unit in (("Fx", "N"), ("Fy", "N"), ("Mz", "N m")):
            header.append(f"{name} {k} [{unit}]")
            cols.append(check_finite(f"transient {name} {k}", out[k]))
    d = run.to_dict()
    if "sigma_prime" in d:
        sp, de = np.asarray(d["sigma_prime"], dtype=float), np.asarray(d["delta"], dtype=float)
        for j, ax in enumerate("xy"):
            header.append(f"sigma_prime_{ax} [-]")
            cols.append(check_finite(f"transient sigma_prime_{ax}", sp[:, j]))
        for j, ax in enumerate("xy"):
            header.append(f"delta_{ax} [m]")
            cols.append(check_finite(f"transient delta_{ax}", de[:, j]))
    rows = [[_num(c[i]) for c in cols] for i in range(s.size)]
    return _write(rows, header)
