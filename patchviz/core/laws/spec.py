"""Declarative parameter specs and the registry of pressure and friction laws.

A law is a small frozen dataclass with a class attribute ``SPEC`` (a :class:`LawSpec`): its
registered name, family ("pressure" or "friction"), a one-line description and one
:class:`Param` per parameter (name, label, unit, valid range, default, step). The scenario
loader, the CLI's error messages, the docs and the explorer's controls all read the spec; the
law's constructor validates its parameters against it (:func:`check_params`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

FAMILIES = ("pressure", "friction")


@dataclass(frozen=True)
class Param:
    """One parameter of a law.

    name : key in the scenario table and keyword of the law's constructor.
    label : text for a control or a table.  unit : SI unit ("" if dimensionless).
    lo, hi : valid range; ``lo_open``/``hi_open`` make an end exclusive; ``hi = inf`` is unbounded.
    default : value when omitted.  step : a sensible control step.
    allow_inf : ``inf`` is a valid value (e.g. μ = ∞, vanishing sliding).
    kind : "float" (default) or "path" (a file name, e.g. a measured pressure table).
    """

    name: str
    label: str
    unit: str = ""
    lo: float = -math.inf
    hi: float = math.inf
    default: Any = 0.0
    step: float = 0.01
    lo_open: bool = False
    hi_open: bool = False
    allow_inf: bool = False
    kind: str = "float"

    @property
    def valid(self) -> str:
        """The valid range as text, e.g. "> 0 and finite", "[0, 1)", "a CSV file"."""
        if self.kind == "path":
            return "a CSV file name (resolved relative to the scenario file)"
        if self.kind == "table":
            return "a list of finite numbers"
        lo_b = "(" if self.lo_open else "["
        hi_b = ")" if self.hi_open or math.isinf(self.hi) else "]"
        if math.isinf(self.hi) and not math.isinf(self.lo):
            rel = ">" if self.lo_open else ">="
            txt = f"{rel} {self.lo:g}"
            return txt + (" (inf allowed)" if self.allow_inf else " and finite")
        return f"{lo_b}{self.lo:g}, {self.hi:g}{hi_b}"

    def check(self, value: Any, prefix: str = "") -> float:
        """``value`` as a float; ValueError naming ``prefix + name``, the value and the range."""
        key = f"{prefix}{self.name}"
        if isinstance(value, bool):
            raise ValueError(f"{key} = {value!r} is not a number; valid range: {self.valid}")
        if isinstance(value, str) and value.strip().lower() in ("inf", "+inf", "infinity"):
            value = math.inf
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{key} = {value!r} is not a number; valid range: {self.valid}") from None
        if math.isnan(v) or (math.isinf(v) and not self.allow_inf):
            raise ValueError(f"{key} = {value!r} is out of range; valid range: {self.valid}")
        if math.isinf(v) and v > 0 and self.allow_inf:
            return v
        bad = v < self.lo or v > self.hi or (self.lo_open and v == self.lo) or (self.hi_open and v == self.hi)
        if bad:
            unit = f" {self.unit}" if self.unit else ""
            raise ValueError(f"{key} = {value!r}{unit} is out of range; valid range: {self.valid}")
        return v

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "label": self.label, "unit": self.unit, "lo": self.lo, "hi": self.hi,
            "lo_open": self.lo_open, "hi_open": self.hi_open, "default": self.default, "step": self.step,
            "allow_inf": self.allow_inf, "kind": self.kind, "valid": self.valid,
        }  # fmt: skip


@dataclass(frozen=True)
class LawSpec:
    """What a law is: ``name`` (scenario ``law = "..."``), ``family``, ``description``, ``params``,
    and for pressure laws whether the distribution is concave along every row (the condition of
    the book's Assumption 3.1.2, under which the lemmata of Sect. 3.2 hold)."""

    name: str
    family: str
    description: str
    params: tuple[Param, ...] = ()
    concave: bool = True

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "family": self.family, "description": self.description,
            "concave": self.concave, "params": [p.to_dict() for p in self.params],
        }  # fmt: skip


_REGISTRY: dict[str, dict[str, type]] = {f: {} for f in FAMILIES}


def register(cls: type) -> type:
    """Register a law class (decorator). The class needs a ``SPEC`` (:class:`LawSpec`); a second
    law of the same family and name replaces the first (a test may re-register its toy law)."""
    spec = getattr(cls, "SPEC", None)
    if not isinstance(spec, LawSpec):
        raise ValueError(f"{cls.__name__} has no SPEC (a LawSpec); a law needs one to be registered")
    if spec.family not in FAMILIES:
        raise ValueError(f"{cls.__name__}.SPEC.family = {spec.family!r}; valid values: {', '.join(FAMILIES)}")
    _REGISTRY[spec.family][spec.name] = cls
    return cls


def unregister(family: str, name: str) -> None:
    """Remove a registered law (tests that register a toy law clean up with this)."""
    _REGISTRY[family].pop(name, None)


def law_class(family: str, name: Any, key: str = "") -> type:
    """The registered class of ``name``; ValueError naming ``key`` and the valid names."""
    reg = _REGISTRY[family]
    if not isinstance(name, str) or name not in reg:
        shown = repr(name) if len(repr(name)) <= 60 else repr(name)[:57] + "..."
        raise ValueError(f"{key or family + '.law'} = {shown} is not a known {family} law; valid values: "
                         f"{', '.join(sorted(reg))}")  # fmt: skip
    return reg[name]


def list_laws(family: str | None = None) -> dict[str, dict[str, LawSpec]]:
    """The registered laws and their specs: {family: {name: LawSpec}} (one family if given)."""
    fams = FAMILIES if family is None else (family,)
    return {f: {n: c.SPEC for n, c in sorted(_REGISTRY[f].items())} for f in fams}


def check_params(obj: Any) -> None:
    """Validate (and coerce to float) the float parameters of a law dataclass against its SPEC;
    called from the law's ``__post_init__``. The key in messages is ``tyre.<family>.<name>``."""
    spec: LawSpec = obj.SPEC
    names = {f.name for f in fields(obj)}
    for p in spec.params:
        if p.kind != "float" or p.name not in names:
            continue
        v = p.check(getattr(obj, p.name), prefix=f"tyre.{spec.family}.")
        object.__setattr__(obj, p.name, v)


def law_params(obj: Any) -> dict[str, Any]:
    """The parameters of a law as a scenario table (``law`` first)."""
    d: dict[str, Any] = {"law": obj.SPEC.name}
    for p in obj.SPEC.params:
        d[p.name] = getattr(obj, p.name)
    return d


def build(family: str, table: Any, base_dir: Any = None) -> Any:
    """Build a law from a scenario table ``{"law": name, <params>}`` (missing params take their
    defaults; unknown keys are an error naming the key). ``base_dir`` resolves file names."""
    key = f"tyre.{family}"
    if not isinstance(table, dict):
        raise ValueError(
            f"{key} = {table!r} is not a table; valid: a table with law = ... and its parameters"
        )
    if "law" not in table:
        raise ValueError(f"{key}.law is missing; valid values: {', '.join(sorted(_REGISTRY[family]))}")
    cls = law_class(family, table["law"], f"{key}.law")
    spec: LawSpec = cls.SPEC
    allowed = {p.name for p in spec.params} | set(getattr(cls, "EXTRA_KEYS", ()))
    for k in table:
        if k != "law" and k not in allowed:
            raise ValueError(f"{key}.{k} is not a parameter of the {spec.name} law; valid keys: law"
                             + "".join(f", {n}" for n in sorted(allowed)))  # fmt: skip
    kw = {k: v for k, v in table.items() if k != "law"}
    from_table = getattr(cls, "from_table", None)
    if from_table is not None:
        return from_table(kw, base_dir)
    return cls(**kw)
