"""Reader of Magic Formula tyre property files (``.tir``).

A ``.tir`` file is a list of sections (``[MODEL]``, ``[DIMENSION]``, ``[VERTICAL]``,
``[SCALING_COEFFICIENTS]``, ``[LONGITUDINAL_COEFFICIENTS]``, ``[LATERAL_COEFFICIENTS]``,
``[ALIGNING_COEFFICIENTS]``, ...) of ``KEY = value`` lines; ``$`` and ``!`` start a comment
(outside quotes); strings are in single quotes. ``[MODEL] PROPERTY_FILE_FORMAT`` names the
format: ``PAC2002`` or ``MF_05`` (MF-Tyre 5.2) — one set of equations, "MF 5.2" — and
``MF_61`` / ``MF_62`` (or ``USER`` with ``FITTYP = 61`` / ``62``) — "MF 6.1", which MF 6.2 shares
for the force and moment equations evaluated here (:mod:`patchviz.tyres.magic_formula`).

Units: SI only ([UNITS] LENGTH 'meter', FORCE 'newton', ANGLE 'radian(s)', PRESSURE 'pascal').
A coefficient missing from the file takes the format's default (:data:`DEFAULTS`): 1 for the
scaling factors (``L...``), 0 for the others — a missing coefficient does not contribute — with
``PKY4 = 2`` for MF 6.1, which makes its cornering stiffness (Pacejka 2012, (4.E25)) the MF 5.2
form. ``FNOMIN`` and ``UNLOADED_RADIUS`` are required. Every problem is a one-line ValueError
naming the file, the line and the key.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..scenario import decode_limited_text, read_limited_bytes

FORMATS = {
    "PAC2002": ("PAC2002", "5.2"),
    "MF_05": ("MF 5.2", "5.2"),
    "MF05": ("MF 5.2", "5.2"),
    "MF_52": ("MF 5.2", "5.2"),
    "MF52": ("MF 5.2", "5.2"),
    "MF_61": ("MF 6.1", "6.1"),
    "MF61": ("MF 6.1", "6.1"),
    "MF_62": ("MF 6.2", "6.1"),
    "MF62": ("MF 6.2", "6.1"),
}
FITTYP = {61: ("MF 6.1", "6.1"), 62: ("MF 6.2", "6.1")}
# sections parsed strictly: every line is KEY = value
STRICT_SECTIONS = (
    "MDI_HEADER",
    "UNITS",
    "MODEL",
    "DIMENSION",
    "OPERATING_CONDITIONS",
    "INERTIA",
    "VERTICAL",
    "STRUCTURAL",
    "CONTACT_PATCH",
    "INFLATION_PRESSURE_RANGE",
    "VERTICAL_FORCE_RANGE",
    "LONG_SLIP_RANGE",
    "SLIP_ANGLE_RANGE",
    "INCLINATION_ANGLE_RANGE",
    "SCALING_COEFFICIENTS",
    "LONGITUDINAL_COEFFICIENTS",
    "OVERTURNING_COEFFICIENTS",
    "LATERAL_COEFFICIENTS",
    "ROLLING_COEFFICIENTS",
    "ALIGNING_COEFFICIENTS",
    "TURNSLIP_COEFFICIENTS",
)
SI_UNITS = {
    "LENGTH": ("meter", "metre", "m"),
    "FORCE": ("newton", "n"),
    "ANGLE": ("radian", "radians", "rad"),
    "PRESSURE": ("pascal", "pa"),
    "MASS": ("kg", "kilogram"),
    "TIME": ("second", "s", "sec"),
}
SCALING = (
    "LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX", "LGAX", "LCY", "LMUY", "LEY", "LKY", "LKYC",
    "LKZC", "LHY", "LVY", "LGAY", "LTR", "LRES", "LGAZ", "LXAL", "LYKA", "LVYKA", "LS", "LSGKP",
    "LSGAL", "LGYR", "LMX", "LVMX", "LMY", "LMP",
)  # fmt: skip
COEFFICIENTS = (
    # longitudinal, pure (4.E9)-(4.E18) and combined (4.E50)-(4.E57)
    "PCX1", "PDX1", "PDX2", "PDX3", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3",
    "PHX1", "PHX2", "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4",
    "RBX1", "RBX2", "RBX3", "RCX1", "REX1", "REX2", "RHX1",
    # lateral, pure (4.E19)-(4.E30) and combined (4.E58)-(4.E67)
    "PCY1", "PDY1", "PDY2", "PDY3", "PEY1", "PEY2", "PEY3", "PEY4", "PEY5", "PKY1", "PKY2", "PKY3",
    "PKY4", "PKY5", "PKY6", "PKY7", "PHY1", "PHY2", "PHY3", "PVY1", "PVY2", "PVY3", "PVY4",
    "PPY1", "PPY2", "PPY3", "PPY4", "PPY5",
    "RBY1", "RBY2", "RBY3", "RBY4", "RCY1", "REY1", "REY2", "RHY1", "RHY2",
    "RVY1", "RVY2", "RVY3", "RVY4", "RVY5", "RVY6",
    # aligning, pure (4.E31)-(4.E49)
    "QBZ1", "QBZ2", "QBZ3", "QBZ4", "QBZ5", "QBZ6", "QBZ9", "QBZ10", "QCZ1", "QDZ1", "QDZ2",
    "QDZ3", "QDZ4", "QDZ6", "QDZ7", "QDZ8", "QDZ9", "QDZ10", "QDZ11", "QEZ1", "QEZ2", "QEZ3",
    "QEZ4", "QEZ5", "QHZ1", "QHZ2", "QHZ3", "QHZ4", "PPZ1", "PPZ2",
)  # fmt: skip
DEFAULTS: dict[str, dict[str, float]] = {
    "5.2": {**{k: 1.0 for k in SCALING}, **{k: 0.0 for k in COEFFICIENTS}},
    "6.1": {**{k: 1.0 for k in SCALING}, **{k: 0.0 for k in COEFFICIENTS}, "PKY4": 2.0},
}
REQUIRED = ("FNOMIN", "UNLOADED_RADIUS")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][+-]?\d+)?")


def _strip_comment(line: str) -> str:
    """``line`` without a ``$`` or ``!`` comment (outside single quotes)."""
    quoted = False
    for i, ch in enumerate(line):
        if ch == "'":
            quoted = not quoted
        elif ch in "$!" and not quoted:
            return line[:i]
    return line


@dataclass(frozen=True)
class TirFile:
    """A parsed ``.tir`` file: ``format`` ("PAC2002", "MF 5.2", "MF 6.1", "MF 6.2"), ``family``
    ("5.2" or "6.1": the set of equations), the numeric ``values`` and quoted ``strings`` by key,
    and the ``lines`` where each key was given."""

    source: str
    format: str
    family: str
    values: Mapping[str, float]
    strings: Mapping[str, str] = field(default_factory=dict)
    lines: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("values", "strings", "lines"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    def __getitem__(self, key: str) -> float:
        """The coefficient ``key``: the file's value, else the format's default."""
        if key in self.values:
            return self.values[key]
        try:
            return DEFAULTS[self.family][key]
        except KeyError:
            raise KeyError(f"{self.source}: no coefficient {key!r} and no default for it") from None

    def given(self, key: str) -> bool:
        return key in self.values

    def with_values(self, **changes: float) -> TirFile:
        """A copy with some coefficients changed (e.g. the scaling factors)."""
        v = dict(self.values)
        for k, x in changes.items():
            if not isinstance(x, (int, float)) or isinstance(x, bool) or not math.isfinite(x):
                raise ValueError(f"{k} = {x!r} is not a finite number")
            v[k] = float(x)
        return TirFile(self.source, self.format, self.family, v, self.strings, self.lines)

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "format": self.format, "family": self.family,
                "values": dict(self.values), "strings": dict(self.strings)}  # fmt: skip


def parse_tir(text: str, name: str = "<tir>") -> TirFile:
    """A :class:`TirFile` of ``.tir`` text (see the module docstring)."""
    section: str | None = None
    values: dict[str, float] = {}
    strings: dict[str, str] = {}
    where: dict[str, int] = {}
    sections: dict[str, str] = {}
    for ln, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).strip()
        if not line:
            continue
        if line.startswith("["):
            if not line.endswith("]") or not _KEY.fullmatch(line[1:-1].strip()):
                raise ValueError(
                    f"{name}: line {ln}: {line!r} is not a section header; valid: [SECTION_NAME]"
                )
            section = line[1:-1].strip().upper()
            continue
        strict = section in STRICT_SECTIONS
        if "=" not in line:
            if strict:
                raise ValueError(
                    f"{name}: line {ln}: {line[:60]!r} in [{section}] is not KEY = value; "
                    "valid: e.g. PCY1 = 1.3"
                )
            continue  # a table row of a section read by no equation here ([SHAPE], ...)
        key, _, val = line.partition("=")
        key, val = key.strip(), val.strip()
        if not _KEY.fullmatch(key):
            if strict:
                raise ValueError(
                    f"{name}: line {ln}: {key[:40]!r} is not a valid key; valid: letters, digits, _"
                )
            continue
        if section is None:
            raise ValueError(f"{name}: line {ln}: {key} appears before any [SECTION]")
        if not strict:
            continue
        key = key.upper()
        if key in where:
            raise ValueError(
                f"{name}: line {ln}: {key} given twice (first on line {where[key]}); valid: once"
            )
        if len(val) >= 2 and val[0] == "'" and val[-1] == "'":
            strings[key] = val[1:-1].strip()
        elif _NUMBER.fullmatch(val):
            x = float(val.replace("d", "e").replace("D", "E"))
            if not math.isfinite(x):
                raise ValueError(f"{name}: line {ln}: {key} = {val!r} is not a finite number")
            values[key] = x
        else:
            raise ValueError(
                f"{name}: line {ln}: [{section}] {key} = {val[:40]!r} is not a number "
                "(nor a string in single quotes)"
            )
        where[key] = ln
        sections[key] = section
    if not where:
        raise ValueError(f"{name}: no KEY = value lines; valid: a Magic Formula property file (.tir)")
    for key, allowed in SI_UNITS.items():
        if key in strings and strings[key].lower() not in allowed:
            raise ValueError(
                f"{name}: line {where[key]}: [UNITS] {key} = {strings[key]!r} is not supported; "
                f"valid: {allowed[0]!r} (SI units)"
            )
    fmt = _format(name, values, strings, where)
    for key in REQUIRED:
        if key not in values:
            what = "in [VERTICAL]" if key == "FNOMIN" else "in [DIMENSION]"
            if key in strings:
                raise ValueError(f"{name}: line {where[key]}: {key} = {strings[key]!r} is not a number")
            raise ValueError(f"{name}: {key} is missing ({what}); valid: a number > 0")
        if values[key] <= 0.0:
            raise ValueError(
                f"{name}: line {where[key]}: {key} = {values[key]:g} is out of range; valid: > 0"
            )
    for key in (*COEFFICIENTS, *SCALING, "NOMPRES", "INFLPRES"):
        if key in strings:
            raise ValueError(f"{name}: line {where[key]}: {key} = {strings[key]!r} is not a number")
    return TirFile(name, fmt[0], fmt[1], values, strings, where)


def _format(name: str, values: dict, strings: dict, where: dict) -> tuple[str, str]:
    key = "PROPERTY_FILE_FORMAT"
    valid = "PAC2002, MF_05 (MF 5.2), MF_61, MF_62, or USER with FITTYP = 61 or 62"
    if key not in strings:
        if key in values:
            raise ValueError(
                f"{name}: line {where[key]}: [MODEL] {key} must be a quoted name; valid: {valid}"
            )
        raise ValueError(f"{name}: [MODEL] {key} is missing; valid: {valid}")
    f = strings[key].strip().upper().replace(" ", "_").replace(".", "")
    if f in FORMATS:
        return FORMATS[f]
    if f == "USER" and int(values.get("FITTYP", -1)) in FITTYP:
        return FITTYP[int(values["FITTYP"])]
    raise ValueError(
        f"{name}: line {where[key]}: [MODEL] {key} = {strings[key]!r} is not supported; valid: {valid}"
    )


def read_tir(path: str | os.PathLike) -> TirFile:
    """A :class:`TirFile` from a ``.tir`` file of at most 1 MB."""
    p = Path(path)
    return parse_tir(decode_limited_text(read_limited_bytes(p, "tyre property file"), str(p), ".tir"), str(p))
