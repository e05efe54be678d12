"""Scenario files: one operating point of the brush tyre, as TOML or JSON (schema version 1).

A scenario holds the tyre (book Sects. 2.2, 3.1-3.4), the slips (Sect. 1.2: theoretical (1.6),
practical (1.9) or geometrical (1.12) slips) and the solver options. TOML and JSON share one
schema::

    schema_version = 1                  # required; 1 is the only supported version

    [meta]                              # optional strings
    title = "..."
    description = "..."
    reference = "Fig. 3.1"
    note = "what to look at"

    [tyre]
    shape = "rectangular"               # or "elliptical"
    a = 0.075                           # half-length, m
    b = 0.05                            # half-width, m
    Fz = 3000.0                         # vertical load, N
    mu = 1.0                            # > 0; inf (JSON: "inf") = vanishing sliding
    C_sigma = 3.0e4                     # exactly one of: k | kx and ky (N/m^3) | C_sigma (N)
    # Cx = 6.0e5                        # carcass stiffnesses, N/m: both or neither
    # Cy = 2.4e5
    # Rr = 0.3                          # rolling radius, m (default 0.3)
    # eps_gamma = 0.0                   # camber reduction factor in [0, 1) (default 0)
    # thin = false                      # thin-tyre line model (Sect. 3.4), rectangle only

    [slip]                              # optional; missing values are 0
    # definition = "theoretical"        # or "practical" / "geometrical"; inferred from the keys
    sigma_x = 0.0                       # theoretical: sigma_x, sigma_y, phi | phi_gamma, phi_psi (1/m)
    sigma_y = 0.1                       # practical: kappa_x, kappa_y | alpha | alpha_deg, spin as above
    phi = 0.0                           # geometrical: kappa_x, alpha | alpha_deg, gamma | gamma_deg, phi_psi

    [solve]                             # optional
    theory = "classic"                  # or "exact": large camber and turn spin (Ch. 5)
    method = "auto"                     # or "closed_form" / "numerical"
    grid = [100, 40]                    # [n_xi, n_eta]
    # richardson = "auto"               # true / false / "auto": Richardson on the grid and one of
                                        #   half the cells per row (numerical classic route, forces)

    [transient]                         # optional: a transient run (Ch. 4, Ch. 6)
    distance = 0.45                     # m travelled
    models = ["full_contact_patch", "two_regime"]  # of full_contact_patch, scp_full, scp_semi,
                                        #   scp_linear, two_regime
    initial = "undeformed"              # or "steady": the steady state of [transient.initial_slip]
    # n_out = 301                       # output points on s (default 301)
    # two_regime_slip = "auto"          # slip functions of the two-regime model (Sect. 6.2):
                                        #   "translational" (6.52), "linear" (6.58), "inverse" (6.32);
                                        #   auto: (6.52) without spin (isotropic tread, finite mu),
                                        #   (6.58) for mu = inf, the inverse otherwise
    [transient.initial_slip]            # same keys as [slip] (its own definition)
    sigma_y = -0.1
    [transient.input]                   # optional: slips against s, interpolated linearly
    s = [0.0, 0.1, 0.2]                 # m, ascending; by default [slip] is a step at s = 0
    sigma_y = [0.0, 0.1, 0.1]           # any [slip] key of the scenario's definition

    [load]                              # optional: load laws (a tyre fitted at several loads)
    Fz_ref = 4000.0                     # reference load, N
    a = 0.07                            # a at Fz_ref, m; a = a (Fz/Fz_ref)^a_exponent
    a_exponent = 0.5
    mu = 1.0                            # mu at Fz_ref; mu = mu + mu_slope (Fz/Fz_ref - 1)
    mu_slope = -0.08
    C_sigma = 6.0e4                     # C_sigma at Fz_ref, N; C_sigma (Fz/Fz_ref)^C_sigma_exponent
    C_sigma_exponent = 0.8

The carcass is compliant when [tyre] gives Cx and Cy, rigid otherwise. With [load], each law
whose reference value (a, mu, C_sigma) is given sets that [tyre] value at the scenario's Fz, so
changing tyre.Fz follows the tyre the laws describe (an exponent or slope missing is 0).

Angles are in radians unless the key ends in ``_deg``. A spin given as ``phi`` alone is taken as
pure turn spin (phi_gamma = 0, phi_psi = phi); the classic theory only uses the sum ϕ = ϕγ + ϕψ,
the exact theory (Ch. 5) treats camber spin ϕγ and turn spin ϕψ separately.
Practical and geometrical slips are converted with :mod:`patchviz.core.slips` ((1.10), (1.11),
(1.7)); the user's own keys are kept, so saving and loading a scenario gives it back exactly.

Every error is a :class:`ValueError` whose message names the key with its section
(``tyre.mu``), the offending value and the valid range.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
import re
import stat
import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from .core import laws, slips
from .core.grid import MAX_GRID_POINTS, validate_grid
from .core.params import SHAPES, TyreParams, area_factor

SCHEMA_VERSION = 1
MAX_FILE_BYTES = 1_000_000
SECTIONS = ("meta", "tyre", "slip", "solve", "transient", "load")
META_KEYS = ("title", "description", "reference", "note")
TYRE_KEYS = ("shape", "a", "b", "Fz", "mu", "k", "kx", "ky", "C_sigma", "Cx", "Cy", "Rr", "eps_gamma", "thin",
             "pressure", "friction")  # fmt: skip
STIFFNESS_KEYS = ("k", "kx", "ky", "C_sigma")
DEFINITIONS = ("theoretical", "practical", "geometrical")
SLIP_KEYS: dict[str, tuple[str, ...]] = {
    "theoretical": ("sigma_x", "sigma_y", "phi", "phi_gamma", "phi_psi"),
    "practical": ("kappa_x", "kappa_y", "alpha", "alpha_deg", "phi", "phi_gamma", "phi_psi"),
    "geometrical": ("kappa_x", "alpha", "alpha_deg", "gamma", "gamma_deg", "phi_psi"),
}
ALL_SLIP_KEYS = tuple(dict.fromkeys(k for keys in SLIP_KEYS.values() for k in keys))
# keys of one group are alternatives: at most one of them may be given
_SLIP_GROUPS = (
    ("phi", "phi_gamma"),
    ("phi", "phi_psi"),
    ("kappa_y", "alpha", "alpha_deg"),
    ("gamma", "gamma_deg"),
)
THEORIES = ("classic", "exact")
METHODS = ("auto", "closed_form", "numerical")
DEFAULT_GRID = (100, 40)
TRANSIENT_MODELS = ("full_contact_patch", "scp_full", "scp_semi", "scp_linear", "two_regime")
TRANSIENT_KEYS = ("distance", "models", "initial", "initial_slip", "input", "n_out", "two_regime_slip")
TWO_REGIME_SLIPS = ("auto", "translational", "linear", "inverse")
INITIAL_CONDITIONS = ("undeformed", "steady")
MAX_DISTANCE = 100.0  # m
MAX_INPUT_ROWS = 10_000
MAX_N_OUT = 20_001
MAX_VR = 1000.0  # m/s
_INF_STRINGS = ("inf", "+inf", "infinity", "+infinity")


# ---------------------------------------------------------------------------------------------
# value checks
def _show(v: Any, limit: int = 80) -> str:
    """``repr(v)``, shortened in the middle to at most ``limit`` characters (a value in an error
    message may come from a hostile file: a 100 000-element list must not make a 1 MB message)."""
    try:
        r = repr(v)
    except Exception:  # e.g. an int of too many digits for str()
        r = f"<{type(v).__name__}>"
    if len(r) <= limit:
        return r
    keep = (limit - 5) // 2
    return f"{r[:keep]} ... {r[-keep:]}"


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _num(name: str, value: Any, valid: str, ok: Any = math.isfinite, inf_string: bool = False) -> float:
    """``value`` as a float if it is a number (not a bool) with ``ok(v)``; else a ValueError."""
    if inf_string and isinstance(value, str) and value.strip().lower() in _INF_STRINGS:
        value = math.inf
    if not _is_number(value):
        raise ValueError(
            f"{name} = {_show(value)} is not a number ({type(value).__name__}); valid range: {valid}"
        )
    try:
        v = float(value)
    except (OverflowError, ValueError):
        raise ValueError(f"{name} = {_show(value)} is out of range; valid range: {valid}") from None
    if math.isnan(v) or not ok(v):
        raise ValueError(f"{name} = {_show(value)} is out of range; valid range: {valid}")
    return v


def _choice(name: str, value: Any, valid: Iterable[str]) -> str:
    valid = tuple(valid)
    if not isinstance(value, str) or value not in valid:
        raise ValueError(
            f"{name} = {_show(value)} is not valid; valid values: {', '.join(repr(v) for v in valid)}"
        )
    return value


def _text(name: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError(f"{name} = {_show(value)} is not a string ({type(value).__name__}); valid: a string")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise ValueError(
            f"{name} = {_show(value)} is not valid text; valid: a string without lone surrogates"
        ) from None
    return value


def _table(name: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(
            f"{name} = {_show(value)} is not a table; valid: a table [{name}] of key = value pairs"
        )
    for k in value:
        if not isinstance(k, str):
            raise ValueError(f"{name} has a key {_show(k)} that is not a string; valid: string keys")
    return value


def _unknown(section: str, table: Mapping[str, Any], valid: Iterable[str]) -> None:
    valid = tuple(valid)
    for k in table:
        if k not in valid:
            shown = k if len(k) <= 40 and k.isprintable() else _show(k, 40)
            raise ValueError(
                f"{section}.{shown} is not a known key; valid keys in [{section}]: {', '.join(valid)}"
            )


_POS = "> 0 and finite"


# ---------------------------------------------------------------------------------------------
# [tyre]
_TYRE_NUMBERS: dict[str, tuple[str, Any, str]] = {
    # key: (valid-range text, predicate, unit)
    "a": (_POS, lambda v: math.isfinite(v) and v > 0, "m"),
    "b": (_POS, lambda v: math.isfinite(v) and v > 0, "m"),
    "Fz": (_POS, lambda v: math.isfinite(v) and v > 0, "N"),
    "mu": ("> 0 (inf allowed: vanishing sliding)", lambda v: v > 0, ""),
    "k": (_POS, lambda v: math.isfinite(v) and v > 0, "N/m^3"),
    "kx": (_POS, lambda v: math.isfinite(v) and v > 0, "N/m^3"),
    "ky": (_POS, lambda v: math.isfinite(v) and v > 0, "N/m^3"),
    "C_sigma": (_POS, lambda v: math.isfinite(v) and v > 0, "N"),
    "Cx": (_POS, lambda v: math.isfinite(v) and v > 0, "N/m"),
    "Cy": (_POS, lambda v: math.isfinite(v) and v > 0, "N/m"),
    "Rr": (_POS, lambda v: math.isfinite(v) and v > 0, "m"),
    "eps_gamma": ("[0, 1)", lambda v: 0.0 <= v < 1.0, ""),
}


def _law_from_table(family: str, table: Any, base_dir: Any, known: Any) -> Any:
    """The [tyre.<family>] law; ``known`` (a law) is reused when its table is the same (a file
    named in it is then not read again)."""
    if known is not None and isinstance(table, Mapping) and dict(table) == known.to_dict():
        return known
    if not isinstance(table, Mapping):
        raise ValueError(
            f"tyre.{family} = {_show(table)} is not a table; valid: [tyre.{family}] with law = ... and its "
            f"parameters (laws: {', '.join(laws.list_laws(family)[family])})"
        )
    return laws.build(family, dict(table), base_dir)


def _tyre_from_table(
    table: Any, base_dir: Any = None, known: TyreParams | None = None
) -> tuple[TyreParams, dict[str, Any]]:
    """Validate a [tyre] table: the parameters and the normalised table (floats, given keys only).

    [tyre.pressure] and [tyre.friction] name a law and its parameters (:mod:`patchviz.core.laws`);
    a file of the pressure table is resolved relative to ``base_dir``. ``known`` (the tyre the
    table was made from) lets an unchanged law be reused."""
    t = _table("tyre", table)
    _unknown("tyre", t, TYRE_KEYS)
    spec: dict[str, Any] = {}
    if "mu" in t and "friction" in t:
        raise ValueError(
            f"tyre.mu = {_show(t['mu'])} and a [tyre.friction] table are both given; valid: tyre.mu (the "
            "Coulomb shorthand) or [tyre.friction] law = ..., not both"
        )
    for key in ("shape", "a", "b", "Fz", "mu"):
        if key == "mu" and "friction" in t:
            continue
        if key not in t:
            if key == "shape":
                raise ValueError("tyre.shape is missing; valid values: 'rectangular', 'elliptical'")
            rng, _, unit = _TYRE_NUMBERS[key]
            raise ValueError(f"tyre.{key} is missing; valid range: {rng}" + (f" ({unit})" if unit else ""))
    for key in TYRE_KEYS:
        if key not in t:
            continue
        v = t[key]
        if key in ("pressure", "friction"):
            law = _law_from_table(key, v, base_dir, getattr(known, key) if known is not None else None)
            spec[key] = law.to_dict()  # normalised: floats (inf from "inf"), every parameter
            spec.setdefault("_laws", {})[key] = law
        elif key == "shape":
            spec[key] = _choice("tyre.shape", v, SHAPES)
        elif key == "thin":
            if not isinstance(v, bool):
                raise ValueError(f"tyre.thin = {_show(v)} is not a boolean; valid values: true, false")
            spec[key] = v
        else:
            rng, ok, unit = _TYRE_NUMBERS[key]
            spec[key] = _num(
                f"tyre.{key}", v, rng + (f" ({unit})" if unit else ""), ok, inf_string=key == "mu"
            )
    forms = [keys for keys in (("k",), ("kx", "ky"), ("C_sigma",)) if any(x in spec for x in keys)]
    if len(forms) != 1:
        got = ", ".join(k for k in STIFFNESS_KEYS if k in spec) or "none"
        raise ValueError(
            "tyre: give exactly one tread stiffness: tyre.k (N/m^3), tyre.kx and tyre.ky (N/m^3) or "
            f"tyre.C_sigma (N); got {got}"
        )
    for x, y in (("kx", "ky"), ("ky", "kx")):
        if x in spec and y not in spec:
            raise ValueError(
                f"tyre.{y} is missing: an anisotropic tread needs tyre.kx and tyre.ky (> 0, N/m^3)"
            )
    for x, y in (("Cx", "Cy"), ("Cy", "Cx")):
        if x in spec and y not in spec:
            raise ValueError(
                f"tyre.{y} is missing: a compliant carcass needs tyre.Cx and tyre.Cy (> 0, N/m); "
                "give both or neither (rigid carcass)"
            )
    if spec.get("thin", False) and spec["shape"] != "rectangular":
        raise ValueError(
            f"tyre.thin = true with tyre.shape = {spec['shape']!r}: the thin-tyre line model (Sect. 3.4) "
            "is defined on the rectangular patch; valid: tyre.shape = 'rectangular' or tyre.thin = false"
        )
    kw = {k: v for k, v in spec.items() if k not in ("pressure", "friction", "_laws")}
    kw.update(spec.pop("_laws", {}))
    try:
        params = TyreParams.create(**kw)
        if params.pressure is not None:
            params.pressure.check_geometry(params)
    except ValueError as e:  # cross-field checks of TyreParams
        raise ValueError(f"tyre: {e}") from None
    return params, spec


def _tyre_table_of(params: TyreParams) -> dict[str, Any]:
    """A [tyre] table that rebuilds ``params`` exactly (k for an isotropic tread, else kx, ky)."""
    d: dict[str, Any] = {
        "shape": params.shape,
        "a": params.a,
        "b": params.b,
        "Fz": params.Fz,
        "mu": params.mu,
    }
    if params.isotropic:
        d["k"] = params.kx
    else:
        d["kx"], d["ky"] = params.kx, params.ky
    if params.Cx is not None:
        d["Cx"], d["Cy"] = params.Cx, params.Cy
    d.update(Rr=params.Rr, eps_gamma=params.eps_gamma, thin=params.thin)
    if params.pressure.name != "parabolic":
        d["pressure"] = params.pressure.to_dict()
    if params.friction_law is not None:
        del d["mu"]
        d["friction"] = params.friction.to_dict()
    return d


# ---------------------------------------------------------------------------------------------
# [slip]
_RIGHT = math.pi / 2.0


def _slip_value(key: str, v: Any) -> float:
    name = f"slip.{key}"
    if key == "kappa_x":
        return _num(name, v, "> -1 and finite", lambda x: math.isfinite(x) and x > -1.0)
    if key in ("alpha", "gamma"):
        return _num(name, v, "|x| < pi/2 rad (90 deg)", lambda x: abs(x) < _RIGHT)
    if key in ("alpha_deg", "gamma_deg"):
        return _num(name, v, "|x| < 90 deg", lambda x: abs(x) < 90.0)
    unit = " (1/m)" if key.startswith("phi") else ""
    return _num(name, v, "finite" + unit)


def _infer_definition(keys: Iterable[str]) -> str:
    candidates = set(DEFINITIONS)
    seen: list[str] = []
    for k in keys:
        defs = {d for d in DEFINITIONS if k in SLIP_KEYS[d]}
        if not candidates & defs:
            prev = ", ".join(f"slip.{s}" for s in seen)
            raise ValueError(
                f"slip.{k} ({'/'.join(d for d in DEFINITIONS if d in defs)} slips) "
                f"cannot be mixed with {prev}; "
                "use one slip definition: theoretical (sigma_x, sigma_y, phi | phi_gamma, phi_psi), "
                "practical (kappa_x, kappa_y | alpha | alpha_deg, phi | phi_gamma, phi_psi) or "
                "geometrical (kappa_x, alpha | alpha_deg, gamma | gamma_deg, phi_psi)"
            )
        candidates &= defs
        seen.append(k)
    return next(d for d in DEFINITIONS if d in candidates)


def _slip_from_table(table: Any, Rr: float = 0.3, eps_gamma: float = 0.0) -> SlipSpec:
    t = dict(_table("slip", table))
    _unknown("slip", t, ("definition", "Vr", *ALL_SLIP_KEYS))
    Vr = None
    if "Vr" in t:
        Vr = _num("slip.Vr", t.pop("Vr"), f"> 0 and <= {MAX_VR:g} (m/s)", lambda v: 0.0 < v <= MAX_VR)
    if "definition" in t:
        definition = _choice("slip.definition", t["definition"], DEFINITIONS)
        allowed = SLIP_KEYS[definition]
        for k in t:
            if k != "definition" and k not in allowed:
                raise ValueError(
                    f"slip.{k} is not a {definition} slip; valid keys for slip.definition = {definition!r}: "
                    f"{', '.join(allowed)} (change slip.definition to use {k})"
                )
    else:
        definition = _infer_definition(t)
    for group in _SLIP_GROUPS:
        given = [k for k in group if k in t]
        if len(given) > 1:
            raise ValueError(
                f"slip.{given[0]} and slip.{given[1]} are alternatives; valid: give at most one of "
                f"{' | '.join(group)}" + (" (phi = phi_gamma + phi_psi)" if group[0] == "phi" else "")
            )
    values = {k: _slip_value(k, t[k]) for k in SLIP_KEYS[definition] if k in t}
    spec = _resolve(definition, values, Rr, eps_gamma)
    return spec if Vr is None else SlipSpec(spec.definition, spec.values, spec.sigma_x, spec.sigma_y,
                                            spec.phi_gamma, spec.phi_psi, Vr)  # fmt: skip


def _angle(values: Mapping[str, float], name: str) -> float:
    if name + "_deg" in values:
        return math.radians(values[name + "_deg"])
    return values.get(name, 0.0)


def _resolve(definition: str, values: dict[str, float], Rr: float, eps_gamma: float) -> SlipSpec:
    g = values.get
    try:
        if definition == "theoretical":
            sx, sy = g("sigma_x", 0.0), g("sigma_y", 0.0)
            pg, pp = (0.0, g("phi")) if "phi" in values else (g("phi_gamma", 0.0), g("phi_psi", 0.0))
        elif definition == "practical":
            if "kappa_y" in values:
                ky = values["kappa_y"]
            else:
                ky = math.tan(_angle(values, "alpha"))
            sx, sy = slips.practical_to_theoretical(g("kappa_x", 0.0), ky)
            pg, pp = (0.0, g("phi")) if "phi" in values else (g("phi_gamma", 0.0), g("phi_psi", 0.0))
        else:
            sx, sy, pg, pp = slips.geometrical_to_theoretical(
                g("kappa_x", 0.0),
                _angle(values, "alpha"),
                _angle(values, "gamma"),
                g("phi_psi", 0.0),
                Rr,
                eps_gamma,
            )
    except ValueError as e:
        raise ValueError(f"slip ({definition}): {e}") from None
    out = tuple(float(x) for x in (sx, sy, pg, pp))
    for name, x in zip(("sigma_x", "sigma_y", "phi_gamma", "phi_psi"), out, strict=True):
        if not math.isfinite(x):
            raise ValueError(
                f"slip ({definition}): the theoretical slip {name} = {x!r} is not finite; "
                "valid: slips that convert to finite theoretical slips"
            )
    return SlipSpec(definition, values, *out)


@dataclass(frozen=True)
class SlipSpec:
    """The slips as the user gave them plus the resolved theoretical slips (1.6), (1.7).

    ``values`` holds the user's keys (floats, angles as given: rad, or deg for ``*_deg``);
    ``sigma_x``, ``sigma_y`` (dimensionless) and ``phi_gamma``, ``phi_psi`` (1/m) are the
    theoretical slips they convert to. Build one with :meth:`from_values` or :meth:`theoretical`;
    a :class:`Scenario` re-resolves its slip against its own tyre (Rr, eps_gamma).
    """

    definition: str
    values: dict
    sigma_x: float
    sigma_y: float
    phi_gamma: float
    phi_psi: float
    Vr: float | None = None  # rolling speed, m/s (None: the default of speed-dependent laws)

    def __post_init__(self) -> None:
        _choice("slip.definition", self.definition, DEFINITIONS)
        object.__setattr__(self, "values", dict(self.values))
        if self.Vr is not None:
            object.__setattr__(self, "Vr", _num("slip.Vr", self.Vr, f"> 0 and <= {MAX_VR:g} (m/s)",
                                                lambda v: 0.0 < v <= MAX_VR))  # fmt: skip

    @property
    def rolling_speed(self) -> float:
        """Vr, m/s: the given value or :data:`patchviz.core.laws.DEFAULT_VR`."""
        return laws.DEFAULT_VR if self.Vr is None else self.Vr

    @property
    def phi(self) -> float:
        """Total spin ϕ = ϕγ + ϕψ, 1/m (1.7)."""
        return self.phi_gamma + self.phi_psi

    @property
    def theoretical_values(self) -> dict[str, float]:
        return {
            "sigma_x": self.sigma_x,
            "sigma_y": self.sigma_y,
            "phi_gamma": self.phi_gamma,
            "phi_psi": self.phi_psi,
        }

    @classmethod
    def from_values(
        cls,
        values: Mapping[str, Any],
        definition: str | None = None,
        *,
        Rr: float = 0.3,
        eps_gamma: float = 0.0,
    ) -> SlipSpec:
        """Validate and resolve slip ``values`` (a [slip] table without ``definition``)."""
        t = dict(values)
        if definition is not None:
            t["definition"] = definition
        return _slip_from_table(t, Rr, eps_gamma)

    @classmethod
    def theoretical(
        cls,
        sigma_x: float = 0.0,
        sigma_y: float = 0.0,
        phi: float | None = None,
        *,
        phi_gamma: float | None = None,
        phi_psi: float | None = None,
    ) -> SlipSpec:
        """Theoretical slips: ``phi`` alone, or ``phi_gamma`` and/or ``phi_psi`` (1/m)."""
        v: dict[str, Any] = {"sigma_x": sigma_x, "sigma_y": sigma_y}
        if phi is not None:
            v["phi"] = phi
        if phi_gamma is not None:
            v["phi_gamma"] = phi_gamma
        if phi_psi is not None:
            v["phi_psi"] = phi_psi
        if phi is None and phi_gamma is None and phi_psi is None:
            v["phi"] = 0.0
        return cls.from_values(v, "theoretical")

    def to_dict(self) -> dict[str, Any]:
        """The [slip] table: ``definition``, the user's keys and ``Vr`` when given."""
        d = {"definition": self.definition, **self.values}
        if self.Vr is not None:
            d["Vr"] = self.Vr
        return d


def slip_in_definition(
    slip: SlipSpec, definition: str, tyre: TyreParams, gamma_max_deg: float | None = None
) -> dict[str, float]:
    """The operating point of ``slip`` expressed in another slip ``definition`` (a [slip] table
    without ``definition``): theoretical (σx, σy, ϕ or ϕγ, ϕψ), practical (κx, κy, ϕ or ϕγ, ϕψ)
    by (1.9), or geometrical (κx, α, γ, ϕψ) by (1.9), (1.12) with the tyre's Rr and εγ. The spin
    is ϕ alone when it is pure turn spin, else ϕγ and ϕψ (1.7). With ``gamma_max_deg`` (the
    explorer's camber slider) σx is kept below 0.95 and the camber spin within that camber, the
    remainder going to ϕψ, so that every slip has a geometrical equivalent."""
    _choice("definition", definition, DEFINITIONS)
    s = slip
    spin = {"phi": s.phi} if s.phi_gamma == 0.0 else {"phi_gamma": s.phi_gamma, "phi_psi": s.phi_psi}
    if definition == "theoretical":
        return {"sigma_x": s.sigma_x, "sigma_y": s.sigma_y, **spin}
    sx = min(s.sigma_x, 0.95) if gamma_max_deg is not None else s.sigma_x
    kx, ky = (float(x) for x in slips.theoretical_to_practical(sx, s.sigma_y))  # (1.9)
    if definition == "practical":
        return {"kappa_x": kx, "kappa_y": ky, **spin}
    pg = s.phi_gamma
    if gamma_max_deg is not None:
        limit = (1.0 - tyre.eps_gamma) / tyre.Rr * math.sin(math.radians(gamma_max_deg))
        pg = max(-limit, min(limit, pg))
    gamma = float(slips.camber_from_spin(pg, tyre.Rr, tyre.eps_gamma))  # (1.12b)
    return {"kappa_x": kx, "alpha": math.atan(ky), "gamma": gamma, "phi_psi": s.phi - pg}  # (1.12a)


# ---------------------------------------------------------------------------------------------
# [solve]
@dataclass(frozen=True)
class SolveOptions:
    """Solver options: ``theory`` ("classic" | "exact"), ``method`` ("auto" | "closed_form" |
    "numerical"), ``grid`` = (n_xi, n_eta) of :func:`patchviz.core.grid.make_grid`, and
    ``richardson`` (True | False | "auto"): Richardson extrapolation of the forces of the classic
    numerical march on the grid and one of half the cells per row (about 1.5 marches). "auto"
    (the default) leaves it off: the march is second order also where the sliding direction
    rotates and meets the accuracy targets at the default grid without it (docs/NUMERICS.md);
    True turns it on for a more accurate number (fields are the grid's)."""

    theory: str = "classic"
    method: str = "auto"
    grid: tuple[int, int] = DEFAULT_GRID
    richardson: bool | str = "auto"

    def __post_init__(self) -> None:
        if self.theory not in THEORIES:
            raise ValueError(
                f"solve.theory = {_show(self.theory)} is not available; valid values: "
                f"{', '.join(repr(t) for t in THEORIES)}"
            )
        _choice("solve.method", self.method, METHODS)
        g = self.grid
        valid = (
            "valid: [n_xi, n_eta], integers n_xi >= 2, n_eta >= 1, "
            f"at most {MAX_GRID_POINTS} nodes (n_xi + 1) * n_eta"
        )
        if isinstance(g, (str, bytes, Mapping)) or not isinstance(g, Iterable):
            raise ValueError(f"solve.grid = {_show(g)} is not a list; {valid}")
        g = list(g)
        if len(g) != 2:
            raise ValueError(f"solve.grid = {_show(g)} does not have two entries; {valid}")
        try:
            n = validate_grid(g[0], g[1])
        except ValueError as e:
            raise ValueError(f"solve.{e}") from None
        object.__setattr__(self, "grid", n)
        r = self.richardson
        if not (isinstance(r, bool) or (isinstance(r, str) and r == "auto")):
            raise ValueError(f"solve.richardson = {_show(r)} is not valid; valid values: true, false, 'auto'")

    @property
    def use_richardson(self) -> bool:
        """Whether the classic numerical route extrapolates (``richardson`` resolved: "auto" is
        off, see the class)."""
        return self.richardson is True

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"theory": self.theory, "method": self.method, "grid": list(self.grid)}
        if self.richardson != "auto":
            d["richardson"] = self.richardson
        return d


def _solve_from_table(table: Any) -> SolveOptions:
    t = _table("solve", table)
    _unknown("solve", t, ("theory", "method", "grid", "richardson"))
    return SolveOptions(
        theory=t.get("theory", "classic"),
        method=t.get("method", "auto"),
        grid=t.get("grid", DEFAULT_GRID),
        richardson=t.get("richardson", "auto"),
    )


def _meta_from_table(table: Any) -> dict[str, str]:
    t = _table("meta", table)
    _unknown("meta", t, META_KEYS)
    return {k: _text(f"meta.{k}", t[k]) for k in META_KEYS if k in t}


def _check_version(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral) or int(v) != SCHEMA_VERSION:
        raise ValueError(f"schema_version = {_show(v)} is not supported; supported version: {SCHEMA_VERSION}")
    return int(v)


# ---------------------------------------------------------------------------------------------
# [transient]
@dataclass(frozen=True)
class TransientSpec:
    """A transient run: ``distance`` (m), the ``models`` to run, the initial condition and the
    input program. ``initial_slip`` (a :class:`SlipSpec`) is required when ``initial`` is
    "steady"; ``input`` is None (the [slip] values as a step at s = 0) or a dict with ``s`` (m,
    ascending) and lists of slip values of the scenario's definition, as given."""

    distance: float
    models: tuple[str, ...] = ("full_contact_patch",)
    initial: str = "undeformed"
    initial_slip: SlipSpec | None = None
    input: dict | None = None
    n_out: int = 301
    two_regime_slip: str = "auto"

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"distance": self.distance, "models": list(self.models), "initial": self.initial}
        if self.n_out != 301:
            d["n_out"] = self.n_out
        if self.two_regime_slip != "auto":
            d["two_regime_slip"] = self.two_regime_slip
        if self.initial_slip is not None:
            d["initial_slip"] = self.initial_slip.to_dict()
        if self.input is not None:
            d["input"] = {k: list(v) for k, v in self.input.items()}
        return d


def _transient_from_table(table: Any, slip: SlipSpec, Rr: float, eps_gamma: float) -> TransientSpec:
    t = _table("transient", table)
    _unknown("transient", t, TRANSIENT_KEYS)
    if "distance" not in t:
        raise ValueError(f"transient.distance is missing; valid range: 0 < distance <= {MAX_DISTANCE:g} m")
    distance = _num("transient.distance", t["distance"], f"0 < distance <= {MAX_DISTANCE:g} m",
                    lambda v: 0.0 < v <= MAX_DISTANCE)  # fmt: skip
    models = t.get("models", ["full_contact_patch"])
    if isinstance(models, str) or not isinstance(models, (list, tuple)) or not models:
        raise ValueError(
            f"transient.models = {_show(models)} is not a non-empty list; "
            f"valid names: {', '.join(TRANSIENT_MODELS)}"
        )
    for m in models:
        _choice("transient.models", m, TRANSIENT_MODELS)
    if len(set(models)) != len(models):
        raise ValueError(
            f"transient.models = {_show(list(models))} repeats a model; valid: each name at most once"
        )
    initial = _choice("transient.initial", t.get("initial", "undeformed"), INITIAL_CONDITIONS)
    initial_slip = None
    if "initial_slip" in t:
        try:
            initial_slip = _slip_from_table(t["initial_slip"], Rr, eps_gamma)
        except ValueError as e:
            raise ValueError(str(e).replace("slip.", "transient.initial_slip.").replace(
                "slip (", "transient.initial_slip (")) from None  # fmt: skip
    if initial == "steady" and initial_slip is None:
        raise ValueError(
            "transient.initial = 'steady' needs a [transient.initial_slip] table (same keys as [slip])"
        )
    n_out = t.get("n_out", 301)
    if isinstance(n_out, bool) or not isinstance(n_out, numbers.Integral) or not 2 <= n_out <= MAX_N_OUT:
        raise ValueError(
            f"transient.n_out = {_show(n_out)} is out of range; valid range: integer 2..{MAX_N_OUT}"
        )
    inp = None
    if "input" in t:
        inp = _input_table(t["input"], slip.definition, distance)
    two = _choice("transient.two_regime_slip", t.get("two_regime_slip", "auto"), TWO_REGIME_SLIPS)
    return TransientSpec(distance, tuple(models), initial, initial_slip, inp, int(n_out), two)


def _input_table(table: Any, definition: str, distance: float) -> dict[str, list[float]]:
    t = _table("transient.input", table)
    allowed = SLIP_KEYS[definition]
    _unknown("transient.input", t, ("s", "t", *allowed))
    if "s" in t and "t" in t:
        raise ValueError(
            "transient.input.s and transient.input.t are alternatives; valid: distances s (m) or times t (s, "
            "with s = Vr t from slip.Vr)"
        )
    if "t" in t:
        t = {("s" if k == "t" else k): v for k, v in t.items()}
        try:
            out = _input_table(t, definition, distance)
        except ValueError as e:
            raise ValueError(str(e).replace("transient.input.s", "transient.input.t").replace(
                "distances, m", "times, s").replace("(m)", "(s)")) from None  # fmt: skip
        return {("t" if k == "s" else k): v for k, v in out.items()}
    if "s" not in t:
        raise ValueError(
            "transient.input.s is missing; valid: an ascending list of distances, m (or times t, s)"
        )
    out: dict[str, list[float]] = {}
    for k, v in t.items():
        name = f"transient.input.{k}"
        if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, (list, tuple)):
            raise ValueError(f"{name} = {_show(v)} is not a list of numbers")
        if not 2 <= len(v) <= MAX_INPUT_ROWS:
            raise ValueError(f"{name} has {len(v)} entries; valid: 2..{MAX_INPUT_ROWS}")
        out[k] = [_num(f"{name}[{i}]", x, "a finite number") for i, x in enumerate(v)]
    s_ = out["s"]
    if s_[0] < 0.0 or any(b <= a for a, b in zip(s_, s_[1:])):
        raise ValueError(
            f"transient.input.s = {_show(s_)} is not ascending from >= 0; valid: 0 <= s0 < s1 < ... (m)"
        )
    for k, v in out.items():
        if len(v) != len(s_):
            raise ValueError(
                f"transient.input.{k} has {len(v)} entries but transient.input.s has {len(s_)}; "
                "valid: equal lengths"
            )
    if len(out) == 1:
        raise ValueError(
            f"transient.input has only s; valid: s and at least one slip key of {', '.join(allowed)}"
        )
    for group in _SLIP_GROUPS:
        given = [k for k in group if k in out]
        if len(given) > 1:
            raise ValueError(f"transient.input.{given[0]} and .{given[1]} are alternatives; give one")
    return out


# ---------------------------------------------------------------------------------------------
# [load]: load laws of a fitted tyre
LOAD_KEYS = ("Fz_ref", "a", "a_exponent", "mu", "mu_slope", "C_sigma", "C_sigma_exponent")
_LOAD_NUMBERS: dict[str, tuple[str, Any]] = {
    "Fz_ref": ("> 0 and finite (N)", lambda v: math.isfinite(v) and v > 0),
    "a": ("> 0 and finite (m)", lambda v: math.isfinite(v) and v > 0),
    "a_exponent": ("[-5, 5]", lambda v: -5.0 <= v <= 5.0),
    "mu": ("> 0 and finite", lambda v: math.isfinite(v) and v > 0),
    "mu_slope": ("finite", math.isfinite),
    "C_sigma": ("> 0 and finite (N)", lambda v: math.isfinite(v) and v > 0),
    "C_sigma_exponent": ("[-5, 5]", lambda v: -5.0 <= v <= 5.0),
}


@dataclass(frozen=True)
class LoadLaws:
    """Load laws of the [load] section: a = a (Fz/Fz_ref)^a_exponent, μ = mu + mu_slope
    (Fz/Fz_ref − 1), Cσ = C_sigma (Fz/Fz_ref)^C_sigma_exponent (N, (3.15)/(3.16) give the tread
    stiffness). A law is active when its reference value (a, mu, C_sigma) is not None."""

    Fz_ref: float
    a: float | None = None
    a_exponent: float = 0.0
    mu: float | None = None
    mu_slope: float = 0.0
    C_sigma: float | None = None
    C_sigma_exponent: float = 0.0

    def __post_init__(self) -> None:
        for key in LOAD_KEYS:
            v = getattr(self, key)
            if v is None and key in ("a", "mu", "C_sigma"):
                continue
            rng, ok = _LOAD_NUMBERS[key]
            object.__setattr__(self, key, _num(f"load.{key}", v, rng, ok))
        if self.a is None and self.mu is None and self.C_sigma is None:
            raise ValueError("load: no law; valid: give at least one of load.a, load.mu, load.C_sigma")
        for ref, law in (("a", "a_exponent"), ("mu", "mu_slope"), ("C_sigma", "C_sigma_exponent")):
            if getattr(self, ref) is None and getattr(self, law) != 0.0:
                raise ValueError(f"load.{law} is given without load.{ref} (its value at Fz_ref)")

    def at(self, Fz: float) -> dict[str, float]:
        """The values the active laws give at load ``Fz`` (N): a (m), mu, C_sigma (N)."""
        r = float(Fz) / self.Fz_ref
        out: dict[str, float] = {}
        if self.a is not None:
            out["a"] = self.a * r**self.a_exponent
        if self.mu is not None:
            out["mu"] = self.mu + self.mu_slope * (r - 1.0)
        if self.C_sigma is not None:
            out["C_sigma"] = self.C_sigma * r**self.C_sigma_exponent
        for k, v in out.items():
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(
                    f"load: {k} at Fz = {float(Fz):g} N is {v:g}; valid: > 0 (check the [load] laws)"
                )
        return out

    def apply(self, params: TyreParams, spec: Mapping[str, Any] | None = None) -> tuple[TyreParams, Any]:
        """``params`` (and its [tyre] table ``spec``) with a, mu and the tread stiffness set by the
        laws at ``params.Fz``; an anisotropic tread keeps its ratio kx/ky."""
        v = self.at(params.Fz)
        ch: dict[str, Any] = {k: v[k] for k in ("a", "mu") if k in v}
        if "C_sigma" in v:
            a = ch.get("a", params.a)
            k = v["C_sigma"] / (area_factor(params.shape, params.thin) * a**2 * params.b)  # (3.15)/(3.16)
            ch.update(kx=k if params.isotropic else params.kx * k / params.ky, ky=k)
        new = params.replace(**ch) if ch else params
        if spec is None:
            return new, None
        sp = dict(spec)
        sp.update({k: v[k] for k in ("a", "mu") if k in v})
        if "C_sigma" in v:
            for k in STIFFNESS_KEYS:
                sp.pop(k, None)
            if new.isotropic:
                sp["C_sigma"] = v["C_sigma"]
            else:
                sp["kx"], sp["ky"] = new.kx, new.ky
        return new, sp

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in LOAD_KEYS if getattr(self, k) is not None}


def _load_from_table(table: Any) -> LoadLaws:
    t = _table("load", table)
    _unknown("load", t, LOAD_KEYS)
    if "Fz_ref" not in t:
        raise ValueError("load.Fz_ref is missing; valid range: > 0 and finite (N)")
    return LoadLaws(**{k: t[k] for k in LOAD_KEYS if k in t})


# ---------------------------------------------------------------------------------------------
# the scenario
@dataclass(frozen=True)
class Scenario:
    """One operating point: ``meta`` (strings), ``tyre``, ``slip``, ``solve``.

    ``tyre_spec`` is the [tyre] table as given (how the tread stiffness was specified: k,
    kx/ky or C_sigma); it is derived from ``tyre`` when omitted or when it no longer matches.
    The slip is re-resolved against ``tyre`` on construction.
    """

    meta: dict
    tyre: TyreParams
    slip: SlipSpec
    solve: SolveOptions = field(default_factory=SolveOptions)
    schema_version: int = SCHEMA_VERSION
    tyre_spec: dict | None = None
    transient: TransientSpec | None = None
    load: LoadLaws | None = None

    def __post_init__(self) -> None:
        _check_version(self.schema_version)
        object.__setattr__(self, "meta", _meta_from_table(self.meta))
        if not isinstance(self.tyre, TyreParams):
            raise ValueError(f"tyre = {self.tyre!r} is not a TyreParams")
        if not isinstance(self.slip, SlipSpec):
            raise ValueError(f"slip = {self.slip!r} is not a SlipSpec")
        if not isinstance(self.solve, SolveOptions):
            raise ValueError(f"solve = {self.solve!r} is not a SolveOptions")
        if self.load is not None:  # [load]: the laws set a, mu, C_sigma at tyre.Fz
            if not isinstance(self.load, LoadLaws):
                raise ValueError(f"load = {self.load!r} is not a LoadLaws")
            tyre, tspec = self.load.apply(self.tyre, self.tyre_spec)
            object.__setattr__(self, "tyre", tyre)
            object.__setattr__(self, "tyre_spec", tspec)
        spec = None
        if self.tyre_spec is not None:
            params, spec = _tyre_from_table(self.tyre_spec, known=self.tyre)
            if params != self.tyre:
                spec = None
        object.__setattr__(self, "tyre_spec", spec if spec is not None else _tyre_table_of(self.tyre))
        slip = _slip_from_table(self.slip.to_dict(), self.tyre.Rr, self.tyre.eps_gamma)
        if slip != self.slip:
            object.__setattr__(self, "slip", slip)

    @property
    def title(self) -> str:
        return self.meta.get("title") or "untitled scenario"

    def to_dict(self) -> dict[str, Any]:
        """The schema dict (round-trips through :func:`scenario_from_dict`)."""
        d = {
            "schema_version": self.schema_version,
            "meta": dict(self.meta),
            "tyre": dict(self.tyre_spec or {}),
            "slip": self.slip.to_dict(),
            "solve": self.solve.to_dict(),
        }
        if self.transient is not None:
            d["transient"] = self.transient.to_dict()
        if self.load is not None:
            d["load"] = self.load.to_dict()
        return d

    def transient_program(self, split_spin: bool = False) -> tuple[np.ndarray, ...]:
        """The transient input as theoretical slips against s: (s (m), σx, σy, ϕ (1/m)), or with
        ``split_spin`` (s, σx, σy, ϕγ, ϕψ) for the exact theory (Ch. 5).

        Without [transient.input] the [slip] values are a step at s = 0 (returned as the two
        points s = 0 and s = distance). Each row of the table is resolved like [slip], its keys
        overriding the [slip] values, by (1.10)-(1.12).
        """
        if self.transient is None:
            raise ValueError("the scenario has no [transient] section")
        tr, sl = self.transient, self.slip
        if tr.input is None:
            s_ = np.array([0.0, tr.distance])
            if split_spin:
                return s_, *(np.full(2, v) for v in (sl.sigma_x, sl.sigma_y, sl.phi_gamma, sl.phi_psi))
            return s_, np.full(2, sl.sigma_x), np.full(2, sl.sigma_y), np.full(2, sl.phi)
        table = tr.input
        s_ = (
            np.asarray(table["s"], dtype=float)
            if "s" in table
            else np.asarray(table["t"], dtype=float) * sl.rolling_speed
        )
        out = np.empty((4, s_.size))
        for i in range(s_.size):
            values = dict(sl.values)
            for k, col in table.items():
                if k in ("s", "t"):
                    continue
                for group in _SLIP_GROUPS:
                    if k in group:
                        for other in group:
                            if other != k:
                                values.pop(other, None)
                values[k] = col[i]
            try:
                r = _resolve(sl.definition, values, self.tyre.Rr, self.tyre.eps_gamma)
            except ValueError as e:
                raise ValueError(f"transient.input row {i} (s = {s_[i]:g} m): {e}") from None
            out[:, i] = (r.sigma_x, r.sigma_y, r.phi_gamma, r.phi_psi)
        if split_spin:
            return s_, out[0], out[1], out[2], out[3]
        return s_, out[0], out[1], out[2] + out[3]

    # -------------------------------------------------------------------- derived scenarios
    def with_overrides(self, overrides: Iterable[str | tuple[str, str, Any]]) -> Scenario:
        """A copy with ``"section.key=value"`` overrides applied (see :func:`parse_override`).

        Setting one tread stiffness form (k, kx/ky, C_sigma) replaces the others (a missing kx or
        ky keeps its current value); setting one of alternative slip keys (phi vs phi_gamma and
        phi_psi, kappa_y vs alpha vs alpha_deg, gamma vs gamma_deg) replaces the others; setting
        ``slip.definition`` drops the slip keys the new definition does not have. The result is
        validated again.
        """
        if isinstance(overrides, str):
            overrides = [overrides]
        parsed = [parse_override(o) if isinstance(o, str) else tuple(o) for o in overrides]
        d = self.to_dict()
        for section, key, value in parsed:
            if section not in SECTIONS:
                raise ValueError(
                    f"override {section}.{key}: unknown section {section!r}; valid sections: "
                    f"{', '.join(SECTIONS)}"
                )
            _apply(d, self, section, key, value)
        return scenario_from_dict(d, tyre=self.tyre)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with whole sections replaced, validating only what changes (the explorer's
        per-frame path: no dict round trip, no re-validation of unchanged sections).

        ``tyre``: a [tyre] table (validated as in a file; its stiffness form is kept) or a
        :class:`~patchviz.core.params.TyreParams`; ``slip``: a [slip] table or a
        :class:`SlipSpec`; ``solve``: a :class:`SolveOptions` (validated on construction) or a
        [solve] table; ``meta``: a [meta] table; ``transient``: a :class:`TransientSpec` or None.
        The slip is resolved again when it or the tyre's Rr, εγ change, the [transient] section
        when the tyre or the slip change. Raises ValueError naming the key, like a file would.
        """
        bad = [k for k in changes if k not in ("meta", "tyre", "slip", "solve", "transient")]
        if bad:
            raise ValueError(f"{bad[0]} is not a section; valid: meta, tyre, slip, solve, transient")
        new = object.__new__(Scenario)
        f = {fl.name: getattr(self, fl.name) for fl in dataclasses.fields(self)}
        if "meta" in changes:
            f["meta"] = _meta_from_table(changes["meta"])
        tyre_changed = "tyre" in changes
        if tyre_changed:
            t = changes["tyre"]
            if isinstance(t, TyreParams):
                f["tyre"], f["tyre_spec"] = t, _tyre_table_of(t)
            else:  # an unchanged law (e.g. a pressure table read from a file) is reused
                f["tyre"], f["tyre_spec"] = _tyre_from_table(t, known=self.tyre)
            if f["load"] is not None:  # [load]: the laws set a, mu, C_sigma at the new Fz
                f["tyre"], f["tyre_spec"] = f["load"].apply(f["tyre"], f["tyre_spec"])
        if "solve" in changes:
            o = changes["solve"]
            f["solve"] = o if isinstance(o, SolveOptions) else _solve_from_table(o)
        old_t, new_t = self.tyre, f["tyre"]
        rr_changed = tyre_changed and (old_t.Rr, old_t.eps_gamma) != (new_t.Rr, new_t.eps_gamma)
        slip_changed = "slip" in changes
        if slip_changed or rr_changed:
            sl = changes.get("slip", self.slip)
            table = sl.to_dict() if isinstance(sl, SlipSpec) else sl
            f["slip"] = _slip_from_table(table, new_t.Rr, new_t.eps_gamma)
        if "transient" in changes:
            f["transient"] = changes["transient"]
            if f["transient"] is not None and not isinstance(f["transient"], TransientSpec):
                raise ValueError(f"transient = {_show(f['transient'])} is not a TransientSpec")
        if f["transient"] is not None and (tyre_changed or slip_changed):
            f["transient"] = _transient_from_table(
                f["transient"].to_dict(), f["slip"], new_t.Rr, new_t.eps_gamma
            )
        for k, v in f.items():
            object.__setattr__(new, k, v)
        if f["transient"] is not None and f["transient"].input is not None and (tyre_changed or slip_changed):
            new.transient_program()  # every row must resolve
        return new

    def with_tyre(self, **changes: Any) -> Scenario:
        """A copy with [tyre] keys changed (same rules as :meth:`with_overrides`)."""
        return self.with_overrides([("tyre", k, v) for k, v in changes.items()])

    def with_solve(self, **changes: Any) -> Scenario:
        """A copy with [solve] keys changed (only the [solve] section is validated again)."""
        return self.replace(solve={**self.solve.to_dict(), **changes})

    def with_meta(self, **changes: Any) -> Scenario:
        return self.with_overrides([("meta", k, v) for k, v in changes.items()])

    def with_slip(self, definition: str | None = None, **values: Any) -> Scenario:
        """A copy with a new slip specification (the whole [slip] table; missing values are 0)."""
        d = self.to_dict()
        d["slip"] = dict(values) if definition is None else {"definition": definition, **values}
        return scenario_from_dict(d, tyre=self.tyre)

    def replace_slip(self, **theoretical: float) -> Scenario:
        """A copy with theoretical slips: the given keys (sigma_x, sigma_y, phi or phi_gamma,
        phi_psi) replace the current resolved values, the others are kept."""
        bad = [k for k in theoretical if k not in SLIP_KEYS["theoretical"]]
        if bad:
            raise ValueError(
                f"slip.{bad[0]} is not a theoretical slip; valid keys: {', '.join(SLIP_KEYS['theoretical'])}"
            )
        s = self.slip
        v: dict[str, Any] = {"sigma_x": s.sigma_x, "sigma_y": s.sigma_y}
        if "phi" in theoretical:
            if "phi_gamma" in theoretical or "phi_psi" in theoretical:
                raise ValueError(
                    "slip.phi and slip.phi_gamma/phi_psi are alternatives; valid: give at most one form"
                )
        elif "phi_gamma" in theoretical or "phi_psi" in theoretical or s.phi_gamma != 0.0:
            v.update(phi_gamma=s.phi_gamma, phi_psi=s.phi_psi)
        else:
            v["phi"] = s.phi
        v.update(theoretical)
        return self.with_slip("theoretical", **v)


def _apply(d: dict[str, Any], scn: Scenario, section: str, key: str, value: Any) -> None:
    table = d.setdefault(section, {})
    if section == "tyre" and key in ("mu", "friction"):
        table.pop("friction" if key == "mu" else "mu", None)  # alternatives: the new one replaces the other
    if section == "tyre" and key in STIFFNESS_KEYS:
        if key in ("kx", "ky"):
            had_pair = "kx" in table or "ky" in table
            for k in ("k", "C_sigma"):
                table.pop(k, None)
            if not had_pair:
                table["kx"], table["ky"] = scn.tyre.kx, scn.tyre.ky
        else:
            for k in STIFFNESS_KEYS:
                table.pop(k, None)
    elif section == "slip":
        if key == "definition":
            if isinstance(value, str) and value in SLIP_KEYS and value != table.get("definition"):
                for k in list(table):
                    if k != "definition" and k not in SLIP_KEYS[value]:
                        del table[k]
        else:
            for group in _SLIP_GROUPS:
                if key in group:
                    for k in group:
                        if k != key:
                            table.pop(k, None)
    table[key] = value


# ---------------------------------------------------------------------------------------------
# building, loading, saving
def scenario_from_dict(
    d: Mapping[str, Any], base_dir: str | os.PathLike | None = None, *, tyre: TyreParams | None = None
) -> Scenario:
    """Validate a schema dict (as read from TOML or JSON) and build the :class:`Scenario`.
    ``base_dir`` resolves file names in it (a pressure table); default the working directory.
    ``tyre``: the tyre the dict was made from; its laws are reused where their tables are
    unchanged (a pressure file is then not read again, e.g. by :meth:`Scenario.with_overrides`)."""
    if not isinstance(d, Mapping):
        raise ValueError(f"a scenario must be a table (TOML) or an object (JSON), got {type(d).__name__}")
    for k in d:
        if k not in ("schema_version", *SECTIONS):
            raise ValueError(
                f"{k} is not a known section or key; valid: schema_version, "
                + ", ".join(f"[{s}]" for s in SECTIONS)
            )
    if "schema_version" not in d:
        raise ValueError(
            f"schema_version is missing; supported version: {SCHEMA_VERSION} (schema_version = 1)"
        )
    version = _check_version(d["schema_version"])
    meta = _meta_from_table(d.get("meta", {}))
    if "tyre" not in d:
        raise ValueError(
            "tyre is missing; valid: a [tyre] table with shape, a, b, Fz, mu and a tread stiffness"
        )
    params, spec = _tyre_from_table(d["tyre"], base_dir, known=tyre)
    slip = _slip_from_table(d.get("slip", {}), params.Rr, params.eps_gamma)
    solve = _solve_from_table(d.get("solve", {}))
    transient = None
    if "transient" in d:
        transient = _transient_from_table(d["transient"], slip, params.Rr, params.eps_gamma)
    load = _load_from_table(d["load"]) if "load" in d else None
    scn = Scenario(meta=meta, tyre=params, slip=slip, solve=solve, schema_version=version, tyre_spec=spec,
                   transient=transient, load=load)  # fmt: skip
    if transient is not None and transient.input is not None:
        scn.transient_program()  # every row must resolve
    return scn


def _one_line(msg: str) -> str:
    return " ".join(str(msg).split())


def _format_of(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ValueError(
            f"{path}: unsupported scenario file type {suffix or '(no suffix)'!r}; valid: .toml, .json"
        )
    return suffix[1:]


MAX_KEY_DEPTH = 16  # dotted-key components in one TOML key (the schema needs at most 3)
# strings and comments of TOML text (their dots are not key separators), as unrolled loops so that
# neither a match nor a failed match (an unterminated string) costs more than linear time
_TOML_SKIP = re.compile(
    r'"""[^"\\]*(?:(?:\\[\s\S]|"(?!""))[^"\\]*)*""""{0,2}'  # up to two quotes may end the content
    r"|'''[^']*(?:'(?!'')[^']*)*''''{0,2}"
    r'|"[^"\\\n]*(?:\\.[^"\\\n]*)*"'
    r"|'[^'\n]*'"
    r"|#[^\n]*"
)
_TOML_NOT_KEY = re.compile(r"[^\w\-. \t]+")


def _check_toml_keys(text: str) -> None:
    """Refuse dotted keys nested deeper than MAX_KEY_DEPTH before parsing: tomllib needs memory
    quadratic in the depth of a dotted key (a 200 kB key would take tens of GB)."""
    if text.count(".") <= MAX_KEY_DEPTH:
        return
    bare = _TOML_SKIP.sub("s", text)  # a quoted key counts as one component, whatever it holds
    for seg in _TOML_NOT_KEY.split(bare):
        n = seg.count(".")
        if n > MAX_KEY_DEPTH:
            raise ValueError(
                f"a dotted key nested {n + 1} levels deep (or an unterminated string); "
                f"valid: keys of at most {MAX_KEY_DEPTH} levels (the schema needs 3)"
            )


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    d: dict[str, Any] = {}
    for k, v in pairs:
        if k in d:
            raise ValueError(f"duplicate key {_show(k)}; valid: each key once per object")
        d[k] = v
    return d


def parse_scenario_bytes(data: bytes | str, fmt: str, name: str = "<scenario>") -> dict[str, Any]:
    """The raw schema dict of TOML (``fmt="toml"``) or JSON (``"json"``) content, e.g. an upload:
    at most :data:`MAX_FILE_BYTES` bytes of UTF-8, not yet validated. Every problem is a one-line
    ValueError starting with ``name``."""
    if fmt not in ("toml", "json"):
        raise ValueError(f"{name}: format = {_show(fmt)} is not valid; valid values: 'toml', 'json'")
    text = decode_limited_text(data, name)
    if fmt == "toml":
        try:
            _check_toml_keys(text)
            return tomllib.loads(text)
        except RecursionError:
            raise ValueError(f"{name}: malformed TOML: nesting too deep") from None
        except ValueError as e:  # TOMLDecodeError, a too deep key, an integer of > 4300 digits
            raise ValueError(f"{name}: malformed TOML: {_one_line(e)}") from None
    try:
        obj = json.loads(text, object_pairs_hook=_no_duplicates)
    except RecursionError:
        raise ValueError(f"{name}: malformed JSON: nesting too deep") from None
    except ValueError as e:  # JSONDecodeError, a duplicate key, an integer of > 4300 digits
        raise ValueError(f"{name}: malformed JSON: {_one_line(e)}") from None
    if not isinstance(obj, dict):
        raise ValueError(
            f"{name}: malformed scenario: the top level must be a JSON object, got {type(obj).__name__}"
        )
    return obj


def read_limited_bytes(path: str | os.PathLike, what: str = "scenario file") -> bytes:
    """The bytes of a regular file of at most :data:`MAX_FILE_BYTES` (1 MB); every problem is a
    one-line ValueError starting with the path (``what`` names the kind of file). Shared by the
    scenario files and the tyre data files (:mod:`patchviz.tyres`)."""
    p = Path(path)
    try:
        st = p.stat()
    except (OSError, ValueError) as e:  # ValueError: a NUL character in the path
        raise ValueError(f"{p}: cannot read {what}: {getattr(e, 'strerror', None) or e}") from None
    if not stat.S_ISREG(st.st_mode):  # a directory, a FIFO (would block), a device
        raise ValueError(f"{p}: cannot read {what}: not a regular file")
    if st.st_size > MAX_FILE_BYTES:
        raise ValueError(
            f"{p}: file too large ({st.st_size} bytes); valid: at most 1 MB ({MAX_FILE_BYTES} bytes)"
        )
    try:
        with open(p, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise ValueError(f"{p}: cannot read {what}: {e.strerror or e}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"{p}: file too large (> {MAX_FILE_BYTES} bytes); valid: at most 1 MB")
    return data


def decode_limited_text(data: bytes | str, name: str, kind: str = "TOML or JSON") -> str:
    """UTF-8 text (BOM allowed) of at most :data:`MAX_FILE_BYTES` bytes without NUL characters;
    every problem is a one-line ValueError starting with ``name``."""
    if isinstance(data, str):
        if len(data) > MAX_FILE_BYTES:  # a str has at least as many UTF-8 bytes as characters
            raise ValueError(f"{name}: too large (> {MAX_FILE_BYTES} bytes); valid: at most 1 MB")
        try:
            data = data.encode("utf-8")
        except UnicodeEncodeError as e:
            raise ValueError(f"{name}: not valid text ({e.reason} at character {e.start})") from None
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"{name}: content of type {type(data).__name__} is not text; valid: bytes or str")
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(
            f"{name}: too large ({len(data)} bytes); valid: at most 1 MB ({MAX_FILE_BYTES} bytes)"
        )
    try:
        text = bytes(data).decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{name}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    if "\x00" in text:
        raise ValueError(f"{name}: not a text file (it holds NUL bytes); valid: UTF-8 {kind}")
    return text


def read_scenario_dict(path: str | os.PathLike, kind: str = "scenario") -> dict[str, Any]:
    """The raw schema dict of a TOML or JSON file of at most 1 MB (not yet validated); ``kind``
    names the file in error messages ("scenario", "lesson")."""
    p = Path(path)
    fmt = _format_of(p)
    return parse_scenario_bytes(read_limited_bytes(p, f"{kind} file"), fmt, str(p))


MAX_SUMMARIES = 1024  # file summaries kept by summary_of_file
_SUMMARIES: dict[tuple, Any] = {}
_SUMMARIES_LOCK = threading.Lock()


def summary_of_file(path: str | os.PathLike, summarise: Callable[[dict[str, Any]], Any],
                    kind: str = "scenario") -> Any:  # fmt: skip
    """``summarise(read_scenario_dict(path, kind))`` (e.g. a preset's title), computed once per
    process while the file keeps its size and modification time: the preset and lesson menus of
    every tab that connects list the same files. ``summarise`` returns an immutable value; a
    file that cannot be read raises ValueError as :func:`read_scenario_dict` does (not kept)."""
    p = Path(path)
    try:
        st = p.stat()
    except (OSError, ValueError):
        return summarise(read_scenario_dict(p, kind))  # the read names the problem
    key = (str(p), st.st_mtime_ns, st.st_size, st.st_ino, kind, summarise)
    with _SUMMARIES_LOCK:
        if key in _SUMMARIES:
            return _SUMMARIES[key]
    value = summarise(read_scenario_dict(p, kind))
    with _SUMMARIES_LOCK:
        if len(_SUMMARIES) >= MAX_SUMMARIES:
            _SUMMARIES.clear()
        _SUMMARIES[key] = value
    return value


def loads_scenario(data: bytes | str, fmt: str, name: str = "<scenario>") -> Scenario:
    """A validated scenario from TOML or JSON content (an upload, a string): at most 1 MB; every
    problem is a one-line ValueError starting with ``name``."""
    d = parse_scenario_bytes(data, fmt, name)
    try:
        return scenario_from_dict(d)
    except ValueError as e:
        raise ValueError(f"{name}: {e}") from None


def load_scenario(source: str | os.PathLike | Mapping | Scenario) -> Scenario:
    """A scenario from a ``.toml`` / ``.json`` file, a schema dict, or the word ``"default"``
    (the embedded :func:`default_scenario`). Every problem is a one-line ValueError."""
    if isinstance(source, Scenario):
        return source
    if isinstance(source, Mapping):
        return scenario_from_dict(source)
    if not isinstance(source, (str, os.PathLike)):
        raise TypeError(
            f"a scenario source must be a path, a mapping or a Scenario, got {type(source).__name__}"
        )
    if isinstance(source, str) and source == "default":
        return default_scenario()
    d = read_scenario_dict(source)
    try:
        return scenario_from_dict(d, base_dir=Path(source).parent)
    except ValueError as e:
        raise ValueError(f"{Path(source)}: {e}") from None


def default_scenario() -> Scenario:
    """The embedded default: Table 6.1 tyre, pure lateral slip σy = 0.1 (``patchviz/data/default.toml``)."""
    text = resources.files("patchviz").joinpath("data").joinpath("default.toml").read_text(encoding="utf-8")
    return scenario_from_dict(tomllib.loads(text))


# ---------------------------------------------------------------------------------------------
# writing
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _toml_str(s: str) -> str:
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_key(k: str) -> str:
    return k if _BARE_KEY.fullmatch(k) else _toml_str(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        x = float(v)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} ({type(v).__name__}) as a TOML value")


def dumps_toml(d: Mapping[str, Any], header: str = "") -> str:
    """TOML text of a dict: top-level scalars, then one ``[table]`` per nested dict (and
    ``[table.sub]`` for the dicts inside it, e.g. [transient.input])."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, Mapping)]

    def table(path: str, t: Mapping[str, Any]) -> None:
        lines.extend(["", f"[{path}]"])
        lines.extend(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in t.items() if not isinstance(v, Mapping))
        for k, v in t.items():
            if isinstance(v, Mapping):
                table(f"{path}.{_toml_key(k)}", v)

    for name, t in d.items():
        if isinstance(t, Mapping):
            table(_toml_key(name), t)
    return "\n".join(lines) + "\n"


def _json_ready(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _json_ready(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_ready(x) for x in v]
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def dumps_scenario(scenario: Scenario, fmt: str = "toml") -> str:
    """The scenario as TOML (``fmt="toml"``) or JSON (``"json"``, inf written as the string "inf")."""
    d = scenario.to_dict()
    if fmt == "toml":
        return dumps_toml(d, header=f"patchviz scenario (schema version {scenario.schema_version})")
    if fmt == "json":
        return json.dumps(_json_ready(d), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    raise ValueError(f"format = {fmt!r} is not valid; valid values: 'toml', 'json'")


def save_scenario(scenario: Scenario, path: str | os.PathLike) -> Path:
    """Write ``scenario`` to ``path``: TOML for ``.toml``, JSON for ``.json``. Returns the path."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"save_scenario needs a Scenario, got {type(scenario).__name__}")
    p = Path(path)
    text = dumps_scenario(scenario, _format_of(p))
    p.write_text(text, encoding="utf-8")
    return p


# ---------------------------------------------------------------------------------------------
# command-line overrides
_OVERRIDE = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z_][A-Za-z0-9_]*)\s*=(.*)", re.S)


def parse_override(text: str) -> tuple[str, str, Any]:
    """``"section.key=value"`` → (section, key, value); the value is read as a TOML value
    (number, inf, bool, string in quotes, list) when it parses as one, else kept as a string."""
    m = _OVERRIDE.fullmatch(text) if isinstance(text, str) else None
    if m is None:
        raise ValueError(f"override {text!r} is not of the form section.key=value (e.g. tyre.mu=0.8)")
    section, key, raw = m.group(1), m.group(2), m.group(3).strip()
    if section not in SECTIONS:
        raise ValueError(
            f"override {text!r}: unknown section {section!r}; valid sections: {', '.join(SECTIONS)}"
        )
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except (tomllib.TOMLDecodeError, KeyError):
        value = raw
    return section, key, value


__all__ = [
    "SCHEMA_VERSION",
    "MAX_FILE_BYTES",
    "Scenario",
    "LoadLaws",
    "SlipSpec",
    "SolveOptions",
    "load_scenario",
    "scenario_from_dict",
    "save_scenario",
    "default_scenario",
    "dumps_scenario",
    "dumps_toml",
    "read_scenario_dict",
    "summary_of_file",
    "read_limited_bytes",
    "decode_limited_text",
    "parse_scenario_bytes",
    "loads_scenario",
    "parse_override",
]
