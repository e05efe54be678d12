"""Carcass stiffnesses from transient data through the relaxation lengths (book Sect. 6.2).

A step of a small slip applied to a rolling, undeformed tyre builds the force up as a first-order
lag in the travelled distance s: the linear two-regime model (6.47), (6.58) reads
λ′ dF/ds + F = Cσσ, whence F(s) = F∞(1 − exp(−(s − s0)/λ′)) for s ≥ s0, with the enhanced
relaxation length λ′ = a + Cσ/C′ (6.55) (λσx with C′x for Fx, λσy with C′y for Fy). Fitting F∞
and λ′ by least squares and solving (6.55) for the carcass stiffness gives C′ = Cσ/(λ′ − a),
with Cσ and a of a base scenario (e.g. one fitted to the steady-state data). The response is first
order for slips well below σcr (|σ| ≲ σcr/3); larger steps saturate the brush and shorten λ′.
For the single-contact-point models (Sect. 6.1) the relaxation length is the conventional
λ = Cσ/C′ ((6.11), (6.13)) instead: ``model="single_contact_point"``.

CSV format (as :mod:`patchviz.tyres.measurements`): a column ``s [m]`` (or ``t [s]`` with a speed
column ``V [m/s]``, s = ∫V dt by the trapezoidal rule), one force column ``Fx [N]`` or ``Fy [N]``
(the book's axes after the ``# convention:``); other columns (slips, Fz) are ignored. ``s0`` is
the first sample (the step).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..scenario import Scenario, decode_limited_text, read_limited_bytes
from .conventions import check_convention, to_book
from .fit import Z95, ChannelResidual, _covariance
from .measurements import _CONVENTION_LINE, _HEADER_CELL, cell_number

_TRANSIENT_UNITS = {"s": {"m": 1.0}, "t": {"s": 1.0}, "v": {"m/s": 1.0, "km/h": 1 / 3.6},
                    "fx": {"n": 1.0, "kn": 1e3}, "fy": {"n": 1.0, "kn": 1e3}}  # fmt: skip


def is_transient_csv(text: str) -> bool:
    """Whether the header of CSV ``text`` names a distance ``s`` or time ``t`` column."""
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        delim = ";" if ";" in line and "," not in line else ("\t" if "\t" in line else ",")
        names = []
        for cell in next(csv.reader([line], delimiter=delim)):
            m = _HEADER_CELL.fullmatch(cell)
            names.append(m.group(1).lower() if m else "")
        return "s" in names or "t" in names
    return False


@dataclass(frozen=True)
class TransientData:
    """A force against the travelled distance after a slip step: ``s`` (m), ``F`` (N, book axes)
    of ``channel`` ("Fx" or "Fy")."""

    source: str
    channel: str
    s: np.ndarray
    F: np.ndarray
    convention: str = "book"

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "channel": self.channel, "s": self.s.tolist(), "F": self.F.tolist()}


def parse_transient(text: str, name: str = "<csv>", convention: str | None = None) -> TransientData:
    """:class:`TransientData` of CSV ``text``; one-line ValueErrors naming ``name`` and the line."""
    conv = None if convention is None else check_convention(convention, "--convention")
    header: list[tuple[str, float | None]] | None = None
    rows: list[list[float]] = []
    file_conv = None
    delim = ","
    for ln, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = _CONVENTION_LINE.fullmatch(line)
            if m:
                c = check_convention(m.group(1), f"{name}: line {ln}: convention")
                if file_conv is not None and file_conv != c:
                    raise ValueError(f"{name}: mixed conventions ({file_conv!r} and {c!r}, line {ln})")
                file_conv = c
            continue
        if header is None:
            delim = ";" if ";" in line and "," not in line else ("\t" if "\t" in line else ",")
            header = []
            for cell in next(csv.reader([line], delimiter=delim)):
                m = _HEADER_CELL.fullmatch(cell)
                if m is None:
                    raise ValueError(f"{name}: line {ln}: header cell {cell.strip()!r} is not 'name [unit]'")
                col, unit = m.group(1).lower(), m.group(2)
                if col in _TRANSIENT_UNITS:
                    if unit is None:
                        raise ValueError(f"{name}: line {ln}: column {m.group(1)!r} has no unit")
                    f = _TRANSIENT_UNITS[col].get(unit.strip().lower())
                    if f is None:
                        valid = ", ".join(_TRANSIENT_UNITS[col])
                        raise ValueError(
                            f"{name}: line {ln}: column {m.group(1)!r}: unit [{unit}]; valid: {valid}"
                        )
                    header.append((col, f))
                else:
                    header.append((col, None))  # slips, Fz: not used by the relaxation fit
            hline = ln
            continue
        cells = next(csv.reader([line], delimiter=delim))
        if len(cells) != len(header):
            raise ValueError(
                f"{name}: line {ln}: {len(cells)} values, the header (line {hline}) has {len(header)}"
            )
        row = []
        for (col, f), cell in zip(header, cells):
            if f is None:
                row.append(0.0)
                continue
            row.append(cell_number(name, ln, col, cell) * f)
        rows.append(row)
    if header is None:
        raise ValueError(f"{name}: empty file")
    cols = [c for c, _ in header]
    forces = [c for c in ("fx", "fy") if c in cols]
    if len(forces) != 1:
        raise ValueError(f"{name}: a transient file needs exactly one of Fx [N], Fy [N]; got {len(forces)}")
    if len(rows) < 4:
        raise ValueError(f"{name}: {len(rows)} data rows; valid: at least 4 samples of the force against s")
    arr = np.asarray(rows)
    if "s" in cols:
        s = arr[:, cols.index("s")]
    elif "v" in cols:
        t, v = arr[:, cols.index("t")], arr[:, cols.index("v")]
        s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    else:
        raise ValueError(f"{name}: a time column t [s] needs a speed column V [m/s] (s = integral of V dt)")
    if np.any(np.diff(s) <= 0):
        raise ValueError(f"{name}: the travelled distance s must increase from row to row")
    ch = "Fx" if forces[0] == "fx" else "Fy"
    F = arr[:, cols.index(forces[0])]
    c = conv or file_conv or "book"
    if ch == "Fy":
        _, F, _ = to_book(c, None, F, None)
    return TransientData(name, ch, s - s[0], np.asarray(F, dtype=float), c)


def load_transient(path: str | os.PathLike, convention: str | None = None) -> TransientData:
    p = Path(path)
    return parse_transient(
        decode_limited_text(read_limited_bytes(p, "data file"), str(p), "CSV"), str(p), convention
    )


@dataclass(frozen=True)
class RelaxationFit:
    """The relaxation fit: λ′ (m) and F∞ (N) with 95 % intervals, the carcass stiffness C′ (N/m,
    (6.55)) with its interval (None when λ′ − a may reach 0), the residual and the scenario."""

    channel: str
    relaxation_length: float
    relaxation_ci95: tuple[float, float]
    F_inf: float
    F_inf_ci95: tuple[float, float]
    carcass: float
    carcass_ci95: tuple[float, float] | None
    residual: ChannelResidual
    n_points: int
    scenario: Scenario
    warnings: tuple[str, ...] = ()

    @property
    def carcass_name(self) -> str:
        return "Cx" if self.channel == "Fx" else "Cy"

    def summary(self, scenario_path: str | None) -> dict[str, Any]:
        """The ``patchviz fit --json`` object (same shape as the steady fit's)."""
        lam = "lambda_x" if self.channel == "Fx" else "lambda_y"
        ci = None if self.carcass_ci95 is None else list(self.carcass_ci95)
        return {
            "params": {
                self.carcass_name: {"value": self.carcass, "ci95": ci, "unit": "N/m"},
                lam: {"value": self.relaxation_length, "ci95": list(self.relaxation_ci95), "unit": "m"},
            },
            "rms": {self.channel: {"value": self.residual.rms, "unit": "N",
                                   "percent_of_peak": self.residual.rms_percent}},
            "n_points": self.n_points,
            "scenario": scenario_path,
        }  # fmt: skip


MODELS = ("two_regime", "single_contact_point")


def fit_relaxation(data: TransientData, base: Scenario, model: str = "two_regime") -> RelaxationFit:
    """Fit F(s) = F∞(1 − exp(−s/λ)) to ``data`` and return the carcass stiffness of ``model``:
    "two_regime", C′ = Cσ/(λ′ − a) from the enhanced relaxation length (6.55); or
    "single_contact_point", C′ = Cσ/λ from the conventional one, λ = Cσ/C′ ((6.11), (6.13)).
    Cσ and a are those of ``base``; the other carcass stiffness is kept from ``base`` or, for a
    rigid base, set equal (with a warning). The fitted scenario is ``base`` with the carcass."""
    if model not in MODELS:
        raise ValueError(f"model = {model!r} is not valid; valid values: {', '.join(MODELS)}")
    s, F = data.s, data.F
    scale = max(float(np.max(np.abs(F))), 1e-9)
    t = base.tyre
    Cs = t.C_sigma_x if data.channel == "Fx" else t.C_sigma_y

    def res(p: np.ndarray) -> np.ndarray:
        f_inf, log_lam = p
        return (f_inf * (1.0 - np.exp(-s / math.exp(log_lam))) - F) / scale

    f0 = float(np.mean(F[-max(1, len(F) // 10) :]))
    frac = np.abs(F) >= 0.632 * abs(f0)
    lam0 = (
        float(s[np.argmax(frac)]) if np.any(frac) and s[np.argmax(frac)] > 0 else max(float(s[-1]) / 5, 1e-3)
    )
    bounds = ([-np.inf, math.log(1e-5)], [np.inf, math.log(1e3)])
    x0 = [f0, math.log(max(lam0, 1e-4))]
    sol = least_squares(res, x0, bounds=bounds, jac="3-point", xtol=1e-12, ftol=1e-12, gtol=1e-12)
    cov, ok, _ = _covariance(np.asarray(sol.jac), np.asarray(sol.fun))
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    f_inf, lam = float(sol.x[0]), math.exp(float(sol.x[1]))
    if not ok.all():
        raise ValueError(f"{data.source}: the force does not determine a relaxation length (no build-up)")
    lam_ci = (math.exp(sol.x[1] - Z95 * sd[1]), math.exp(sol.x[1] + Z95 * sd[1]))
    f_ci = (f_inf - Z95 * sd[0], f_inf + Z95 * sd[0])
    a = t.a if model == "two_regime" else 0.0
    if lam <= a:
        raise ValueError(
            f"{data.source}: the relaxation length {lam:.4g} m is not longer than the half-length "
            f"a = {t.a:g} m of the base tyre; (6.55) needs lambda > a (check a or the data)"
        )
    C = Cs / (lam - a)  # (6.55); (6.11) with a = 0
    C_ci = (Cs / (lam_ci[1] - a), Cs / (lam_ci[0] - a)) if lam_ci[0] > a else None
    warnings = []
    other = "Cy" if data.channel == "Fx" else "Cx"
    if t.Cx is None:
        warnings.append(f"the base tyre has a rigid carcass: {other} set equal to the fitted value")
        Cx = Cy = C
    else:
        Cx, Cy = (C, t.Cy) if data.channel == "Fx" else (t.Cx, C)
    scn = base.with_tyre(Cx=Cx, Cy=Cy)
    d = F - f_inf * (1.0 - np.exp(-s / lam))
    r = ChannelResidual(
        data.channel, "N", float(np.sqrt(np.mean(d**2))), float(np.max(np.abs(d))), scale, int(d.size)
    )
    name = "Cx" if data.channel == "Fx" else "Cy"
    eq = "(6.55)" if model == "two_regime" else "(6.11)"
    meta = {
        "title": f"carcass fitted to {Path(data.source).name}"[:200],
        "note": f"{data.channel} relaxation length {lam:.4g} m; {name} = {C:.4g} N/m by {eq}",
    }
    scn = scn.with_meta(**meta)
    return RelaxationFit(
        data.channel, lam, lam_ci, f_inf, f_ci, C, C_ci, r, int(s.size), scn, tuple(warnings)
    )
