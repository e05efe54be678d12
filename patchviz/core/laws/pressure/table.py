"""Tabulated (measured) pressure: qz along ξ, optionally over ξ and η, from a CSV file or inline.

Knots: s = ξ/ξT(η) in [0, 1] along the row (0 the leading edge, 1 the trailing edge) and,
optionally, v = η/b in [−1, 1] across the patch; values are relative pressures (any unit,
>= 0, finite, not all 0), scaled so that ∫∫ qz dA = Fz. Linear between knots (bilinear over
(s, v)); every row has the profile of its v.

CSV formats (comma separated, '#' comments):
* along ξ: two columns ``s, q`` (an optional header line of text first);
* over ξ and η: a first line ``s\\v, v_1, ..., v_m`` (its first cell text) and then lines
  ``s_i, q(s_i, v_1), ..., q(s_i, v_m)``.
Scenario keys: ``[tyre.pressure] law = "table"`` with ``file = "..."`` (resolved relative to
the scenario file; at most MAX_TABLE_BYTES) or inline ``xi = [...]`` (the s knots) and
``qz = [...]``.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..spec import LawSpec, Param, register
from .base import PressureLaw
from .compiled import TABLE, table_params

MAX_TABLE_BYTES = 1_000_000
MAX_KNOTS = 4096


def _fail(key: str, value: Any, valid: str) -> ValueError:
    shown = repr(value) if len(repr(value)) <= 80 else repr(value)[:77] + "..."
    return ValueError(f"tyre.pressure.{key} = {shown}; valid: {valid}")


def read_table_file(
    path: str | os.PathLike, base_dir: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a pressure CSV: (s (nu,), v (nv,) or empty, q (nu, max(nv, 1)))."""
    p = Path(path)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    try:
        st = p.stat()
    except OSError:
        raise _fail("file", str(path), "an existing CSV file (relative to the scenario file)") from None
    if not stat.S_ISREG(st.st_mode):
        raise _fail("file", str(path), "a regular CSV file")
    if st.st_size > MAX_TABLE_BYTES:
        raise _fail("file", str(path), f"a CSV file of at most {MAX_TABLE_BYTES} bytes (it has {st.st_size})")
    with open(p, "rb") as fh:
        data = fh.read(MAX_TABLE_BYTES + 1)
    if len(data) > MAX_TABLE_BYTES:
        raise _fail("file", str(path), f"a CSV file of at most {MAX_TABLE_BYTES} bytes")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise _fail("file", str(path), "a UTF-8 text CSV file") from None
    rows = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            rows.append([c.strip() for c in line.split(",")])
    if not rows:
        raise _fail("file", str(path), "a CSV file with at least two rows of numbers")

    def num(c: str, where: str) -> float:
        try:
            return float(c)
        except ValueError:
            raise _fail("file", str(path), f"numbers only ({where}: {c[:40]!r})") from None

    def isnum(c: str) -> bool:
        try:
            float(c)
            return True
        except ValueError:
            return False

    first = rows[0]
    v = np.empty(0)
    if not isnum(first[0]) and len(first) >= 3 and all(isnum(c) for c in first[1:]):
        v = np.array([num(c, "line 1") for c in first[1:]])
        body = rows[1:]
    elif not all(isnum(c) for c in first):
        body = rows[1:]  # a header of text
    else:
        body = rows
    ncol = 2 if v.size == 0 else v.size + 1
    for r in body:
        if len(r) != ncol:
            raise _fail("file", str(path), f"{ncol} columns on every line (a line has {len(r)})")
    if len(body) > MAX_KNOTS:
        raise _fail("file", str(path), f"at most {MAX_KNOTS} knots along xi")
    arr = np.array([[num(c, f"data line {i + 1}") for c in r] for i, r in enumerate(body)]).reshape(-1, ncol)
    return arr[:, 0], v, arr[:, 1:]


@register
@dataclass(frozen=True)
class Table(PressureLaw):
    """``s`` knots (ξ/ξT), ``v`` knots (η/b; empty: the same profile on every row), ``q``
    (len(s) × max(len(v), 1), relative values). ``file`` is kept as given (for to_dict)."""

    s: tuple[float, ...] = (0.0, 0.5, 1.0)
    q: tuple[float, ...] = (0.0, 1.0, 0.0)
    v: tuple[float, ...] = ()
    file: str | None = field(default=None, compare=False)

    SPEC = LawSpec(
        "table", "pressure", "measured qz along ξ (optionally over ξ and η), linear between knots",
        (Param("file", "pressure table (CSV)", "", kind="path", default=""),
         Param("xi", "knots ξ/ξT in [0, 1]", "", kind="table", default=[0.0, 0.5, 1.0]),
         Param("qz", "relative pressure at the knots", "", kind="table", default=[0.0, 1.0, 0.0])),
        concave=True,
    )  # fmt: skip
    KIND = TABLE

    def __post_init__(self) -> None:
        s = np.asarray(self.s, dtype=float).reshape(-1)
        v = np.asarray(self.v, dtype=float).reshape(-1)
        q = np.asarray(self.q, dtype=float).reshape(-1)
        where = "file" if self.file is not None else "xi"
        if not (2 <= s.size <= MAX_KNOTS) or not np.all(np.isfinite(s)):
            raise _fail(where, list(s)[:8], f"2..{MAX_KNOTS} finite knots xi/xiT from 0 to 1")
        if np.any(np.diff(s) <= 0.0) or abs(s[0]) > 1e-12 or abs(s[-1] - 1.0) > 1e-12:
            raise _fail(where, list(s)[:8], "knots xi/xiT strictly increasing from 0 to 1")
        if v.size:
            if v.size < 2 or np.any(np.diff(v) <= 0.0) or abs(v[0] + 1.0) > 1e-12 or abs(v[-1] - 1.0) > 1e-12:
                raise _fail(where, list(v)[:8], "knots eta/b strictly increasing from -1 to 1")
        nv = max(v.size, 1)
        if q.size != s.size * nv:
            raise _fail("qz" if self.file is None else "file", f"{q.size} values",
                        f"one value per knot ({s.size} x {nv})")  # fmt: skip
        bad = ~np.isfinite(q) | (q < 0.0)
        if np.any(bad):
            raise _fail("qz" if self.file is None else "file", float(q[bad][0]), "finite values >= 0")
        if not np.any(q > 0.0):
            raise _fail("qz" if self.file is None else "file", "all zero", "at least one value > 0")
        for name, arr in (("s", s), ("v", v), ("q", q)):
            object.__setattr__(self, name, tuple(float(x) for x in arr))

    @classmethod
    def from_table(cls, kw: dict[str, Any], base_dir: Any = None) -> Table:
        if "file" in kw:
            if "xi" in kw or "qz" in kw:
                raise ValueError("tyre.pressure.file and tyre.pressure.xi/qz are alternatives; give one")
            f = kw["file"]
            if not isinstance(f, str) or not f:
                raise _fail("file", f, "a CSV file name (text)")
            s, v, q = read_table_file(f, base_dir)
            return cls(s=tuple(s), q=tuple(q.reshape(-1)), v=tuple(v), file=f)
        if "xi" not in kw or "qz" not in kw:
            raise ValueError(
                'tyre.pressure: the table law needs file = "..." or both xi = [...] and qz = [...]'
            )
        for k in ("xi", "qz"):
            if isinstance(kw[k], (str, bytes, dict)) or not isinstance(kw[k], (list, tuple)):
                raise _fail(k, kw[k], "a list of finite numbers")
            if len(kw[k]) > MAX_KNOTS:
                raise _fail(k, f"{len(kw[k])} entries", f"at most {MAX_KNOTS}")
            for x in kw[k]:
                if isinstance(x, bool) or not isinstance(x, (int, float)):
                    raise _fail(k, x, "numbers only")
        if len(kw["xi"]) != len(kw["qz"]):
            raise _fail("qz", f"{len(kw['qz'])} values", f"as many as xi ({len(kw['xi'])})")
        return cls(s=tuple(kw["xi"]), q=tuple(kw["qz"]))

    def to_dict(self) -> dict[str, Any]:
        if self.file is not None:
            return {"law": "table", "file": self.file}
        return {"law": "table", "xi": list(self.s), "qz": list(self.q)}

    @property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(self.s)
        v = np.asarray(self.v)
        return s, v, np.asarray(self.q).reshape(s.size, max(v.size, 1))

    @property
    def concave(self) -> bool:
        s, v, q = self._arrays
        slopes = np.diff(q, axis=0) / np.diff(s)[:, None]
        return bool(np.all(np.diff(slopes, axis=0) <= 1e-12 * max(float(q.max()), 1.0)))

    def _columns(self, v: np.ndarray) -> np.ndarray:
        """Row profiles at the given v: (..., nu) values at the s knots (linear in v)."""
        s, vk, q = self._arrays
        v = np.asarray(v, dtype=float)
        if vk.size == 0:
            return np.broadcast_to(q[:, 0], v.shape + (s.size,))
        idx = np.clip(np.searchsorted(vk, v, side="right") - 1, 0, vk.size - 2)
        t = np.clip((v - vk[idx]) / (vk[idx + 1] - vk[idx]), 0.0, 1.0)
        return (1.0 - t)[..., None] * q[:, idx].T.reshape(v.shape + (s.size,)) + t[..., None] * q[
            :, idx + 1
        ].T.reshape(v.shape + (s.size,))

    def profile(self, u, v, r):
        s_k = np.asarray(self.s)
        u, v, _ = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float), np.asarray(r, float))
        sv = 0.5 * (1.0 - u)
        cols = self._columns(v)  # (..., nu)
        i = np.clip(np.searchsorted(s_k, sv, side="right") - 1, 0, s_k.size - 2)
        t = np.clip((sv - s_k[i]) / (s_k[i + 1] - s_k[i]), 0.0, 1.0)
        q0 = np.take_along_axis(cols, i[..., None], -1)[..., 0]
        q1 = np.take_along_axis(cols, (i + 1)[..., None], -1)[..., 0]
        return q0 + t * (q1 - q0)

    def row_integral(self, v, r):
        s = np.asarray(self.s)
        v = np.asarray(v, dtype=float) + 0.0 * np.asarray(r, dtype=float)
        cols = self._columns(v)
        return 2.0 * (0.5 * (cols[..., 1:] + cols[..., :-1]) * np.diff(s)).sum(-1)  # exact: linear pieces

    def row_moment(self, v, r):
        s = np.asarray(self.s)
        v = np.asarray(v, dtype=float) + 0.0 * np.asarray(r, dtype=float)
        cols = self._columns(v)
        # ∫u f du with u = 1 − 2s, du = −2 ds: 2∫(1 − 2s) f ds, exact on linear pieces
        s0, s1 = s[:-1], s[1:]
        f0, f1 = cols[..., :-1], cols[..., 1:]
        d = s1 - s0
        m0 = d * (f0 + f1) / 2.0
        m1 = d * (f0 * (2 * s0 + s1) + f1 * (s0 + 2 * s1)) / 6.0
        return 2.0 * (m0 - 2.0 * m1).sum(-1)

    def compiled(self, geo: Any) -> tuple[int, np.ndarray]:
        s, v, q = self._arrays
        if v.size == 0:
            v = np.array([0.0])
        return TABLE, table_params(self.scale(geo), s, v, q)
