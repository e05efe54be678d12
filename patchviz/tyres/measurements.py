"""Tyre measurements from a CSV file: one row per point, units in brackets in the header.

Format (comma, semicolon or tab separated; ``#`` starts a comment line)::

    # convention: iso
    alpha [deg], kappa [-], Fz [N], gamma [deg], Fx [N], Fy [N], Mz [N m]
    -12.0, 0.0, 4000, 0, 0, 4123.4, -35.2
    ...

Columns (names case-insensitive, every one with a unit in brackets):

- slip, one form per file: ``alpha`` [deg | rad] and/or ``kappa`` (alias ``kappa_x``) [- | %]
  (practical/geometrical slips (1.9), (1.12)); or ``kappa_y`` [- | %] with optional ``kappa``;
  or the book's theoretical slips ``sigma_x``, ``sigma_y`` [-] (1.6);
- ``Fz`` [N | kN], required, > 0; several loads in one file are grouped (:meth:`Measurements.load_groups`);
- ``gamma`` [deg | rad], optional camber;
- any non-empty subset of ``Fx``, ``Fy`` [N | kN] and ``Mz`` [N m | kN m].

The sign convention (``book``, ``iso``, ``sae``; :mod:`patchviz.tyres.conventions`) comes from
the ``convention`` argument, else from a ``# convention: NAME`` comment line, else ``book``; the
loader converts to the book's axes. A file whose Fy, after the conversion, falls with positive
slip (the opposite of the book's Fy > 0 for α > 0) is refused with a message naming the likely
convention, and so is a file whose loads disagree in that sign (mixed conventions).
"""

from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario import decode_limited_text, read_limited_bytes
from .conventions import CONVENTIONS, check_convention, to_book

SLIP_FORMS = ("alpha", "kappa_y", "sigma")
CHANNELS = ("Fx", "Fy", "Mz")
LOAD_TOLERANCE = 0.03  # relative: loads within 3 % of a group's lowest load belong to the group

_ALIASES = {
    "alpha": "alpha",
    "kappa": "kappa",
    "kappa_x": "kappa",
    "kappa_y": "kappa_y",
    "sigma_x": "sigma_x",
    "sigma_y": "sigma_y",
    "fz": "Fz",
    "gamma": "gamma",
    "fx": "Fx",
    "fy": "Fy",
    "mz": "Mz",
}
_ANGLE = {"deg": math.pi / 180.0, "°": math.pi / 180.0, "rad": 1.0}
_RATIO = {"-": 1.0, "1": 1.0, "%": 0.01}
_FORCE = {"n": 1.0, "kn": 1000.0}
_MOMENT = {"nm": 1.0, "knm": 1000.0}
_UNITS: dict[str, tuple[dict[str, float], str]] = {
    "alpha": (_ANGLE, "deg, rad"),
    "gamma": (_ANGLE, "deg, rad"),
    "kappa": (_RATIO, "-, %"),
    "kappa_y": (_RATIO, "-, %"),
    "sigma_x": ({"-": 1.0, "1": 1.0}, "-"),
    "sigma_y": ({"-": 1.0, "1": 1.0}, "-"),
    "Fz": (_FORCE, "N, kN"),
    "Fx": (_FORCE, "N, kN"),
    "Fy": (_FORCE, "N, kN"),
    "Mz": (_MOMENT, "N m, kN m"),
}
_HEADER_CELL = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[([^\]]*)\])?\s*")
_CONVENTION_LINE = re.compile(r"#\s*convention\s*[:=]\s*(\S*)\s*$", re.I)


def cell_number(name: str, ln: int, col: str, cell: str) -> float:
    """The finite number in one CSV cell; a ValueError naming the file, the line and the column."""
    try:
        v = float(cell)
    except ValueError:
        raise ValueError(f"{name}: line {ln}: {col} = {cell.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: line {ln}: {col} = {cell.strip()!r} is not a finite number")
    return v


def _unit_key(name: str, unit: str) -> str:
    u = unit.strip().lower()
    if name == "Mz":
        u = re.sub(r"[\s*.·⋅]", "", u)
    return u


@dataclass(frozen=True)
class Measurements:
    """Tyre measurements in the book's axes (forces on the tyre, SI units).

    ``kappa`` is the longitudinal practical slip κx (1.9), ``alpha`` the slip angle (rad,
    κy = tan α (1.11)), ``gamma`` the camber (rad), ``Fz`` the load (N); ``Fx``, ``Fy`` (N) and
    ``Mz`` (N·m) are None when not measured. ``convention`` is the convention the source was
    converted from, ``slip_form`` how the slip was given (alpha, kappa_y or sigma).
    """

    source: str
    convention: str
    kappa: np.ndarray
    alpha: np.ndarray
    gamma: np.ndarray
    Fz: np.ndarray
    Fx: np.ndarray | None = None
    Fy: np.ndarray | None = None
    Mz: np.ndarray | None = None
    slip_form: str = "alpha"
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        check_convention(self.convention)
        if self.slip_form not in SLIP_FORMS:
            raise ValueError(
                f"slip_form = {self.slip_form!r} is not valid; valid values: {', '.join(SLIP_FORMS)}"
            )
        n = None
        for name in ("kappa", "alpha", "gamma", "Fz", *CHANNELS):
            v = getattr(self, name)
            if v is None:
                if name not in CHANNELS:
                    raise ValueError(f"{self.source}: {name} is missing")
                continue
            a = np.array(v, dtype=float).ravel()
            a.setflags(write=False)
            if n is None:
                n = a.size
            if a.size != n:
                raise ValueError(
                    f"{self.source}: {name} has {a.size} values, kappa has {n}; valid: equal lengths"
                )
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{self.source}: {name} holds non-finite values; valid: finite numbers")
            object.__setattr__(self, name, a)
        if not n:
            raise ValueError(f"{self.source}: no data points")
        if all(getattr(self, c) is None for c in CHANNELS):
            raise ValueError(f"{self.source}: no force or moment; valid: at least one of Fx, Fy, Mz")
        if np.any(self.Fz <= 0.0):
            raise ValueError(f"{self.source}: Fz must be > 0 N")
        if np.any(self.kappa <= -1.0):
            raise ValueError(f"{self.source}: kappa must be > -1 (1.10)")
        if np.any(np.abs(self.alpha) >= math.pi / 2) or np.any(np.abs(self.gamma) >= math.pi / 2):
            raise ValueError(f"{self.source}: |alpha| and |gamma| must be < 90 deg")
        object.__setattr__(self, "notes", tuple(self.notes))

    # ------------------------------------------------------------------ derived
    @property
    def n_points(self) -> int:
        return int(self.Fz.size)

    @property
    def channels(self) -> tuple[str, ...]:
        """The measured channels, of Fx, Fy, Mz."""
        return tuple(c for c in CHANNELS if getattr(self, c) is not None)

    @property
    def kappa_y(self) -> np.ndarray:
        """Lateral practical slip κy = tan α (1.11)."""
        return np.tan(self.alpha)

    @property
    def sigma_x(self) -> np.ndarray:
        """Theoretical longitudinal slip σx = κx/(1 + κx) (1.10)."""
        return self.kappa / (1.0 + self.kappa)

    @property
    def sigma_y(self) -> np.ndarray:
        """Theoretical lateral slip σy = κy/(1 + κx) (1.10)."""
        return self.kappa_y / (1.0 + self.kappa)

    def load_groups(self, tolerance: float = LOAD_TOLERANCE) -> list[tuple[float, np.ndarray]]:
        """The loads of the file: [(mean Fz (N), indices of its points)], ascending. Sorted loads
        within ``tolerance`` (relative) of a group's lowest load belong to that group."""
        order = np.argsort(self.Fz, kind="stable")
        fz = self.Fz[order]
        groups: list[tuple[float, np.ndarray]] = []
        start = 0
        for i in range(1, fz.size + 1):
            if i == fz.size or fz[i] > fz[start] * (1.0 + tolerance):
                idx = np.sort(order[start:i])
                groups.append((float(np.mean(fz[start:i])), idx))
                start = i
        return groups

    def select(self, mask: np.ndarray) -> Measurements:
        """The points where ``mask`` (bool array or indices) holds."""
        m = np.asarray(mask)
        pick = {k: (None if getattr(self, k) is None else getattr(self, k)[m])
                for k in ("kappa", "alpha", "gamma", "Fz", *CHANNELS)}  # fmt: skip
        return Measurements(self.source, self.convention, slip_form=self.slip_form, notes=self.notes, **pick)

    def peak(self, channel: str) -> float:
        """max |channel| over the points (N or N·m), at least 1e-9."""
        v = getattr(self, channel)
        if v is None:
            raise ValueError(
                f"{self.source}: {channel} was not measured; measured: {', '.join(self.channels)}"
            )
        return max(float(np.max(np.abs(v))), 1e-9)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "source": self.source,
            "convention": self.convention,
            "slip_form": self.slip_form,
            "n_points": self.n_points,
            "kappa": self.kappa.tolist(),
            "alpha_deg": np.rad2deg(self.alpha).tolist(),
            "gamma_deg": np.rad2deg(self.gamma).tolist(),
            "Fz": self.Fz.tolist(),
            "units": {"kappa": "-", "alpha_deg": "deg", "gamma_deg": "deg", "Fz": "N", "Fx": "N", "Fy": "N",
                      "Mz": "N m"},
            "notes": list(self.notes),
        }  # fmt: skip
        for c in self.channels:
            d[c] = getattr(self, c).tolist()
        return d


# ---------------------------------------------------------------------------------------------
# the CSV reader
def _header(cells: list[str], name: str, line: int) -> list[tuple[str, float]]:
    """[(canonical column, factor to SI)] of a header row."""
    out: list[tuple[str, float]] = []
    valid = "alpha, kappa (kappa_x), kappa_y, sigma_x, sigma_y, Fz, gamma, Fx, Fy, Mz"
    for j, cell in enumerate(cells):
        m = _HEADER_CELL.fullmatch(cell)
        if m is None:
            raise ValueError(
                f"{name}: line {line}: header column {j + 1} {cell.strip()!r} is not 'name [unit]'; "
                f"valid names: {valid} (e.g. 'alpha [deg], Fz [N], Fy [N]')"
            )
        raw, unit = m.group(1), m.group(2)
        col = _ALIASES.get(raw.lower())
        if col is None:
            raise ValueError(f"{name}: line {line}: unknown column {raw!r}; valid names: {valid}")
        table, valid_units = _UNITS[col]
        if unit is None or not unit.strip():
            raise ValueError(
                f"{name}: line {line}: column {raw!r} has no unit; "
                f"valid: {raw} [{valid_units.split(',')[0]}] (units in brackets: {valid_units})"
            )
        factor = table.get(_unit_key(col, unit))
        if factor is None:
            raise ValueError(
                f"{name}: line {line}: column {raw!r}: unit [{unit}] is not valid; valid: {valid_units}"
            )
        if any(c == col for c, _ in out):
            raise ValueError(f"{name}: line {line}: column {raw!r} appears twice")
        out.append((col, factor))
    return out


def _check_columns(cols: set[str], name: str) -> str:
    if "Fz" not in cols:
        raise ValueError(f"{name}: no Fz column; valid: a column 'Fz [N]' (the vertical load of each point)")
    if not cols & set(CHANNELS):
        raise ValueError(
            f"{name}: no force or moment column; valid: at least one of Fx [N], Fy [N], Mz [N m]"
        )
    sigma = cols & {"sigma_x", "sigma_y"}
    practical = cols & {"alpha", "kappa", "kappa_y"}
    if sigma and practical:
        raise ValueError(
            f"{name}: slips given both as {', '.join(sorted(sigma))} and {', '.join(sorted(practical))}; "
            "valid: one form per file (alpha/kappa, kappa_y/kappa or sigma_x/sigma_y)"
        )
    if {"alpha", "kappa_y"} <= cols:
        raise ValueError(
            f"{name}: alpha and kappa_y are alternatives (kappa_y = tan alpha, (1.11)); give one"
        )
    if not sigma and not practical:
        raise ValueError(
            f"{name}: no slip column; valid: alpha [deg], kappa [-], kappa_y [-] or sigma_x, sigma_y [-]"
        )
    if sigma:
        return "sigma"
    return "kappa_y" if "kappa_y" in cols else "alpha"


def _fy_sign_check(data: dict[str, np.ndarray], name: str, convention: str, given: bool) -> None:
    """Refuse Fy falling with positive lateral slip (book: Fy > 0 for α > 0), per load group."""
    fy, al = data.get("Fy"), data["alpha"]
    if fy is None:
        return
    m = Measurements(name, convention, data["kappa"], al, data["gamma"], data["Fz"], Fy=fy)
    signs = []
    for fz, idx in m.load_groups():
        a = al[idx]
        small = np.abs(a) <= math.radians(4.0)
        use = small if np.count_nonzero(a[small]) >= 2 else np.ones_like(small)
        den = float(np.sum(a[use] ** 2))
        if den <= 0.0:
            continue
        slope = float(np.sum(fy[idx][use] * a[use])) / den
        if slope != 0.0:
            signs.append((fz, slope > 0.0))
    if not signs:
        return
    if len({s for _, s in signs}) > 1:
        up = ", ".join(f"{fz:.0f}" for fz, s in signs if s)
        down = ", ".join(f"{fz:.0f}" for fz, s in signs if not s)
        raise ValueError(
            f"{name}: mixed conventions: Fy rises with the slip at Fz = {up} N but falls at Fz = {down} N; "
            "valid: one sign convention for the whole file"
        )
    if not signs[0][1]:
        src = f"the {convention!r} convention" + ("" if given else " (the default; the file names none)")
        others = (
            [c for c in CONVENTIONS if c != convention and c != "book"] if convention == "book" else ["book"]
        )
        raise ValueError(
            f"{name}: Fy falls with positive slip after converting from {src}: the opposite sign of the "
            "book's (Fy > 0 for alpha > 0); valid: give the file's convention "
            f"({' or '.join(others)}: --convention or a '# convention: NAME' line)"
        )


def parse_measurements(text: str, name: str = "<csv>", convention: str | None = None) -> Measurements:
    """:class:`Measurements` of CSV ``text`` (see the module docstring); ``convention`` overrides
    the file's ``# convention:`` line. Every problem is a one-line ValueError naming ``name``,
    the line and the column."""
    if convention is not None:
        convention = check_convention(convention, "--convention")
    header: list[tuple[str, float]] | None = None
    file_conv: tuple[str, int] | None = None
    rows: list[list[float]] = []
    lines = text.splitlines()
    delimiter = ","
    for ln, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = _CONVENTION_LINE.fullmatch(line)
            if m:
                c = check_convention(m.group(1), f"{name}: line {ln}: convention")
                if file_conv is not None and file_conv[0] != c:
                    raise ValueError(
                        f"{name}: mixed conventions: line {file_conv[1]} says {file_conv[0]!r}, "
                        f"line {ln} says {c!r}; valid: one convention per file"
                    )
                file_conv = (c, ln)
            continue
        if header is None:
            delimiter = ";" if ";" in line and "," not in line else ("\t" if "\t" in line else ",")
            cells = next(csv.reader([line], delimiter=delimiter))
            header = _header(cells, name, ln)
            header_line = ln
            continue
        cells = next(csv.reader([line], delimiter=delimiter))
        if len(cells) != len(header):
            raise ValueError(
                f"{name}: line {ln}: {len(cells)} values, "
                f"the header (line {header_line}) has {len(header)} columns"
            )
        row = []
        for (col, factor), cell in zip(header, cells):
            row.append(cell_number(name, ln, col, cell) * factor)
        rows.append(row)
    if header is None:
        raise ValueError(f"{name}: empty file; valid: a header 'name [unit], ...' and one row per point")
    if not rows:
        raise ValueError(f"{name}: no data rows after the header (line {header_line})")
    cols = [c for c, _ in header]
    form = _check_columns(set(cols), name)
    arr = np.asarray(rows, dtype=float)
    data: dict[str, np.ndarray] = {c: arr[:, j] for j, c in enumerate(cols)}
    n = arr.shape[0]
    zero = np.zeros(n)
    # slips -> (κx, α)
    if form == "sigma":
        sx = data.get("sigma_x", zero)
        if np.any(sx >= 1.0):
            i = int(np.argmax(sx >= 1.0))
            raise ValueError(
                f"{name}: row {i + 1}: sigma_x = {sx[i]:g} is out of range; valid range: < 1 (1.9)"
            )
        kappa = sx / (1.0 - sx)  # (1.9)
        alpha = np.arctan(data.get("sigma_y", zero) / (1.0 - sx))  # (1.9), (1.12a)
    else:
        kappa = data.get("kappa", zero)
        alpha = np.arctan(data["kappa_y"]) if form == "kappa_y" else data.get("alpha", zero)
    checks = (
        ("kappa", kappa, lambda v: v > -1.0, "> -1"),
        ("alpha", alpha, lambda v: np.abs(v) < math.pi / 2, "|alpha| < 90 deg"),
        ("gamma", data.get("gamma", zero), lambda v: np.abs(v) < math.pi / 2, "|gamma| < 90 deg"),
        ("Fz", data["Fz"], lambda v: v > 0.0, "> 0 N"),
    )
    for col, v, ok, rng in checks:
        bad = ~ok(v)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"{name}: data row {i + 1}: {col} is out of range; valid range: {rng}")
    given = convention is not None or file_conv is not None
    conv = convention or (file_conv[0] if file_conv else "book")
    alpha_b, fy_b, mz_b = to_book(conv, alpha, data.get("Fy"), data.get("Mz"))
    book = {"kappa": kappa, "alpha": alpha_b, "gamma": data.get("gamma", zero), "Fz": data["Fz"]}
    if fy_b is not None:
        book["Fy"] = fy_b
    _fy_sign_check(book, name, conv, given)
    notes = []
    if convention is not None and file_conv is not None and file_conv[0] != convention:
        notes.append(
            f"the file says convention {file_conv[0]!r} (line {file_conv[1]}); {convention!r} was used"
        )
    return Measurements(
        source=name,
        convention=conv,
        kappa=kappa,
        alpha=alpha_b,
        gamma=book["gamma"],
        Fz=data["Fz"],
        Fx=data.get("Fx"),
        Fy=fy_b,
        Mz=mz_b,
        slip_form=form,
        notes=tuple(notes),
    )


def load_measurements(path: str | os.PathLike, convention: str | None = None) -> Measurements:
    """:class:`Measurements` of a CSV file of at most 1 MB (see :func:`parse_measurements`)."""
    p = Path(path)
    text = decode_limited_text(read_limited_bytes(p, "data file"), str(p), "CSV")
    return parse_measurements(text, str(p), convention)


def format_measurements_csv(m: Measurements, convention: str = "book") -> str:
    """CSV text of ``m`` in ``convention`` (the inverse of :func:`parse_measurements`)."""
    conv = check_convention(convention)
    alpha, fy, mz = to_book(conv, m.alpha, m.Fy, m.Mz)  # the maps are their own inverses
    cols = ["alpha [deg]", "kappa [-]", "Fz [N]", "gamma [deg]"]
    arrays = [np.rad2deg(alpha), m.kappa, m.Fz, np.rad2deg(m.gamma)]
    for c, v in (("Fx [N]", m.Fx), ("Fy [N]", fy), ("Mz [N m]", mz)):
        if v is not None:
            cols.append(c)
            arrays.append(v)
    lines = [f"# convention: {conv}", ", ".join(cols)]
    for row in np.column_stack(arrays):
        lines.append(", ".join(repr(float(x)) for x in row))
    return "\n".join(lines) + "\n"
