"""One entry point for a real tyre: a CSV of measurements or a Magic Formula ``.tir`` file.

:func:`load_tyre_data` reads either, by the file's suffix, into a :class:`TyreData`: the
measurement sets in the book's axes (a ``.tir`` is sampled at the loads asked for, default
FNOMIN) and, for a ``.tir``, the :class:`~patchviz.tyres.magic_formula.MagicFormula` itself.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario import decode_limited_text
from .magic_formula import MagicFormula, sample_magic_formula
from .measurements import Measurements, load_measurements, parse_measurements
from .tir import parse_tir, read_tir

SUFFIXES = (".csv", ".tir")


@dataclass(frozen=True)
class TyreData:
    """Measurement sets in the book's axes (``datasets``), the Magic Formula when the source is
    a ``.tir`` (``mf``, else None), and the source's name."""

    source: str
    datasets: tuple[Measurements, ...]
    mf: MagicFormula | None = None

    @property
    def n_points(self) -> int:
        return sum(d.n_points for d in self.datasets)

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(c for c in ("Fx", "Fy", "Mz") if any(c in d.channels for d in self.datasets))

    @property
    def loads(self) -> list[float]:
        """The load groups (N) of every set, merged within 3 %."""
        fz = np.concatenate([d.Fz for d in self.datasets])
        m = Measurements("loads", "book", np.zeros_like(fz), np.zeros_like(fz), np.zeros_like(fz), fz, Fy=fz)
        return [f for f, _ in m.load_groups()]

    @property
    def notes(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(n for d in self.datasets for n in d.notes))

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "format": self.mf.tir.format if self.mf else "csv",
                "datasets": [d.to_dict() for d in self.datasets]}  # fmt: skip


def _suffix(name: str) -> str:
    s = Path(name).suffix.lower()
    if s not in SUFFIXES:
        raise ValueError(f"{name}: unsupported tyre data file type {s or '(no suffix)'!r}; valid: .csv, .tir")
    return s


def _loads(fz: Any) -> Any:
    if fz is None:
        return None
    arr = np.atleast_1d(np.asarray(fz, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f"--fz {fz!r}: valid: one or more loads > 0 N")
    return arr


def _select_loads(m: Measurements, fz: np.ndarray, tolerance: float = 0.05) -> Measurements:
    """The points of ``m`` within ``tolerance`` of one of the loads ``fz``."""
    keep = np.zeros(m.n_points, dtype=bool)
    for f in fz:
        hit = np.abs(m.Fz / f - 1.0) <= tolerance
        if not np.any(hit):
            have = ", ".join(f"{x:.0f}" for x, _ in m.load_groups())
            raise ValueError(
                f"{m.source}: no points at Fz = {f:g} N (within 5 %); the file has Fz = {have} N"
            )
        keep |= hit
    return m.select(keep)


def tyre_data_from_text(
    text: str | bytes,
    name: str,
    convention: str | None = None,
    fz: Any = None,
    channels: tuple[str, ...] | None = None,
) -> TyreData:
    """:class:`TyreData` of the content of a ``.csv`` or ``.tir`` file called ``name`` (e.g. an
    upload). ``fz``: the loads to keep (CSV, within 5 %) or to sample (``.tir``); ``channels``:
    the Magic Formula curves to sample (default Fy). Bytes (an upload) are decoded as UTF-8 text
    of at most 1 MB (:func:`patchviz.scenario.decode_limited_text`)."""
    _suffix(name)
    text = decode_limited_text(text, name, "CSV or .tir")
    loads = _loads(fz)
    if _suffix(name) == ".csv":
        m = parse_measurements(text, name, convention)
        if loads is not None:
            m = _select_loads(m, loads)
        return TyreData(name, (m,))
    mf = MagicFormula(parse_tir(text, name))
    sets = sample_magic_formula(mf, loads, channels=channels or ("Fy",), convention=convention or "iso")
    return TyreData(name, sets, mf)


def load_tyre_data(
    path: str | os.PathLike,
    convention: str | None = None,
    fz: Any = None,
    channels: tuple[str, ...] | None = None,
) -> TyreData:
    """:class:`TyreData` of a ``.csv`` or ``.tir`` file of at most 1 MB (see :func:`tyre_data_from_text`)."""
    p = Path(path)
    loads = _loads(fz)
    if _suffix(str(p)) == ".csv":
        m = load_measurements(p, convention)
        if loads is not None:
            m = _select_loads(m, loads)
        return TyreData(str(p), (m,))
    mf = MagicFormula(read_tir(p))
    sets = sample_magic_formula(mf, loads, channels=channels or ("Fy",), convention=convention or "iso")
    return TyreData(str(p), sets, mf)


def overlay_channels(name: str) -> tuple[str, ...] | None:
    """The channels to sample for an overlay: all three of a Magic Formula file (Fx0, Fy0, Mz0,
    so that every overlay plot has its curve); those a CSV gives (None)."""
    return ("Fx", "Fy", "Mz") if str(name).lower().endswith(".tir") else None
