"""Lessons: guided tours through the presets, one step at a time (``presets/lessons/*.toml``).

A lesson file (TOML, at most 1 MB, schema version 1) holds a title, the book chapter it belongs
to, a one-paragraph summary and an ordered list of steps::

    schema_version = 1
    title = "Slips: theoretical, practical and geometrical"
    chapter = 1                          # 1..6, the book chapter
    summary = "What the lesson is about (shown when it is picked)."

    [[steps]]
    title = "Pure lateral slip"          # short, shown as "step n of m: <title>"
    preset = "default"                   # a shipped preset (file name without .toml)
    explanation = "What happens and why, with the book's symbols and units."
    question = "A question for the students."
    [steps.set]                          # optional: scenario keys changed from the preset,
    slip.sigma_y = 0.2                   #   dotted "section.key" as in `patchviz solve --set`
    [steps.look]                         # optional: what to look at
    highlight = ["adhesion_zone", "sliding_edge"]   # of HIGHLIGHTS
    camera = "side"                      # of CAMERA_VIEWS
    plots = ["lateral_Fy", "gough"]      # plot keys (STEADY_PLOTS; TRANSIENT_PLOTS for a transient)
    quantity = "qy"                      # the surface: "qt", "qx" or "qy"
    s_bar = 0.333                        # transient: the timeline at s̄ = s/2a
    [steps.checks]                       # the numbers the explanation quotes, as printed
    Fy = "2111 N"                        # each string must occur in the explanation or question
    "classic.Fy" = "2410 N"              # steady quantity of the other theory (Ch. 5)
    "full_contact_patch.Fy@1/3" = "420 N"   # transient: model.Fx|Fy|Mz@s̄

``[steps.set]`` keys follow :meth:`patchviz.scenario.Scenario.with_overrides` (setting one of
alternative keys replaces the others; ``slip.definition`` drops keys the new definition lacks).
The tests solve every step and compare each check with the solver, to half a unit in the last
printed digit. The check quantities are CHECK_QUANTITIES (steady result, tyre and slip values)
and model.Fx / Fy / Mz at s̄ for a transient.

Every problem is a one-line ValueError naming the lesson file, the step number (1-based) and the
key, with the offending value and what is valid. This module sits beside :mod:`patchviz.presets`:
it uses the scenario machinery only and never imports the solvers, the viewer or the app.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from .presets import shipped_preset_dir
from .scenario import (
    ALL_SLIP_KEYS,
    META_KEYS,
    SECTIONS,
    TRANSIENT_KEYS,
    TYRE_KEYS,
    Scenario,
    load_scenario,
    read_scenario_dict,
    scenario_from_dict,
    summary_of_file,
)

LESSON_SCHEMA_VERSION = 1
MAX_STEPS = 20
MAX_TEXT = 2000  # characters of one explanation, question or summary
MAX_TITLE = 120
CHAPTERS = (1, 2, 3, 4, 5, 6)
LESSON_KEYS = ("schema_version", "title", "chapter", "summary", "steps")
STEP_KEYS = ("title", "preset", "set", "explanation", "question", "look", "checks")
LOOK_KEYS = ("highlight", "camera", "plots", "quantity", "s_bar")
# the edge kinds of the patch scene ("/patch/edges/<kind>" of patchviz.viz.scene)
EDGE_KINDS = ("leading", "trailing", "sliding", "adhesion", "travelling")
REGIONS = (
    "adhesion_zone",
    "sliding_zone",
    "domain_P1",
    "domain_P2",
    "domain_P3",
    "trajectories",
    "camber_centre",
    "bristles",
    "force",
    "moment",
    "wheel",
)
HIGHLIGHTS = tuple(f"{k}_edge" for k in EDGE_KINDS) + REGIONS
# camera framings: the whole patch; from above; from the side (along y, the stress profile
# along x); from the front (along x); close on the leading / trailing edge; the wheel schematic
CAMERA_VIEWS = ("patch", "top", "side", "front", "leading_edge", "trailing_edge", "wheel")
STEADY_PLOTS = (
    "friction_circle",
    "lateral_Fy",
    "lateral_Mz",
    "gough",
    "longitudinal_Fx",
    "longitudinal_Mz",
    "spin_Fy",
    "spin_Mz",
)
TRANSIENT_PLOTS = ("transient_Fx", "transient_Fy", "transient_Mz")
SURFACE_QUANTITIES = ("qt", "qx", "qy")
_SET_KEYS = {
    "tyre": TYRE_KEYS,
    "slip": ("definition", *ALL_SLIP_KEYS),
    "solve": ("theory", "method", "grid"),
    "transient": TRANSIENT_KEYS,
}
# check quantity -> the units it may be printed in (SI factor of each)
_FORCE = {"N": 1.0}
_SHARE = {"%": 0.01, "": 1.0}
_LENGTH = {"mm": 1e-3, "m": 1.0}
_PLAIN = {"": 1.0}
_CURV = {"1/m": 1.0}
_DEG = {"°": 1.0}
CHECK_QUANTITIES: dict[str, dict[str, float]] = {
    "Fx": _FORCE,
    "Fy": _FORCE,
    "Mz": {"N·m": 1.0},
    "Ft": _FORCE,
    "Ft_over_muFz": _SHARE,
    "adhesion_fraction": _SHARE,
    "adhesion_length": _LENGTH,  # on the centre line, m
    "trail": _LENGTH,  # pneumatic trail −Mz/Fy, m
    "sigma_cr": _PLAIN,
    "phi_cr": _CURV,
    "C_sigma": _FORCE,
    "C_phi": {"N·m": 1.0},  # spin stiffness Cϕ (3.36a)
    "sigma_x": _PLAIN,  # the theoretical slips the scenario resolves to
    "sigma_y": _PLAIN,
    "phi": _CURV,
    "phi_gamma": _CURV,
    "phi_psi": _CURV,
    "chi_gamma": _PLAIN,  # ϕγ/ϕ (1.8)
    "kappa_x": _PLAIN,  # practical slips of the resolved σ (1.9)
    "kappa_y": _PLAIN,
    "alpha_deg": _DEG,  # slip angle arctan κy (1.11), deg
    "gamma_deg": _DEG,  # camber angle arcsin(ϕγ Rr/(1 − εγ)) (1.12b), deg
}
TRANSIENT_CHECK_QUANTITIES: dict[str, dict[str, float]] = {"Fx": _FORCE, "Fy": _FORCE, "Mz": {"N·m": 1.0}}
THEORIES = ("classic", "exact")
_NAME_RE = re.compile(r"[a-z0-9_]{1,64}")
_STEADY_KEY = re.compile(r"(?:(classic|exact)\.)?([A-Za-z_]+)")
_TRANSIENT_KEY = re.compile(r"([a-z_]+)\.(Fx|Fy|Mz)@([0-9./]+)")
_PRINTED = re.compile(r"([−-]?)(\d+(?:\.(\d+))?)(?: ?(N·m|N|mm|m|1/m|%|°))?")


def _show(v: Any, limit: int = 60) -> str:
    r = repr(v)
    return r if len(r) <= limit else r[: limit - 4] + " ..."


# ---------------------------------------------------------------------------------------------
# the model
@dataclass(frozen=True)
class LookAt:
    """What a step asks the students to look at (all optional).

    highlight : names of HIGHLIGHTS ("<kind>_edge" for an edge of EDGE_KINDS, or a region).
    camera : one of CAMERA_VIEWS, or None (leave the camera).
    plots : plot keys to open, first the most important (STEADY_PLOTS, TRANSIENT_PLOTS).
    quantity : the surface to show ("qt", "qx", "qy"), or None (leave it).
    s_bar : transient steps: the timeline position s̄ = s/2a, or None (the end of the run).
    """

    highlight: tuple[str, ...] = ()
    camera: str | None = None
    plots: tuple[str, ...] = ()
    quantity: str | None = None
    s_bar: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "highlight", tuple(self.highlight))
        object.__setattr__(self, "plots", tuple(self.plots))
        for h in self.highlight:
            if h not in HIGHLIGHTS:
                raise ValueError(f"look.highlight = {_show(h)} is not valid; valid: {', '.join(HIGHLIGHTS)}")
        if self.camera is not None and self.camera not in CAMERA_VIEWS:
            raise ValueError(
                f"look.camera = {_show(self.camera)} is not valid; valid: {', '.join(CAMERA_VIEWS)}"
            )
        for p in self.plots:
            if p not in STEADY_PLOTS + TRANSIENT_PLOTS:
                raise ValueError(
                    f"look.plots = {_show(p)} is not a plot key; valid: "
                    f"{', '.join(STEADY_PLOTS + TRANSIENT_PLOTS)}"
                )
        if self.quantity is not None and self.quantity not in SURFACE_QUANTITIES:
            raise ValueError(
                f"look.quantity = {_show(self.quantity)} is not valid; valid: {', '.join(SURFACE_QUANTITIES)}"
            )
        if self.s_bar is not None:
            ok = isinstance(self.s_bar, (int, float)) and not isinstance(self.s_bar, bool)
            if not ok or not math.isfinite(self.s_bar) or self.s_bar < 0:
                raise ValueError(f"look.s_bar = {_show(self.s_bar)} is not valid; valid range: s̄ >= 0")
            object.__setattr__(self, "s_bar", float(self.s_bar))

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {}
        if self.highlight:
            d["highlight"] = list(self.highlight)
        if self.camera is not None:
            d["camera"] = self.camera
        if self.plots:
            d["plots"] = list(self.plots)
        if self.quantity is not None:
            d["quantity"] = self.quantity
        if self.s_bar is not None:
            d["s_bar"] = self.s_bar
        return d


@dataclass(frozen=True)
class Check:
    """A number a step quotes: ``key`` (e.g. "Fy", "classic.Fy", "two_regime.Fy@1") and
    ``printed`` as in the text ("2111 N", "−22.2 N·m", "70.4 %"). ``value`` and ``tolerance``
    are SI (degrees for *_deg; a share for %): half a unit in the last printed digit.
    ``theory`` is None for the step's own theory; ``model`` and ``s_bar`` are set for a
    transient check."""

    key: str
    printed: str
    quantity: str
    value: float
    tolerance: float
    theory: str | None = None
    model: str | None = None
    s_bar: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"key": self.key, "printed": self.printed, "value": self.value, "tolerance": self.tolerance}


@dataclass(frozen=True)
class LessonStep:
    """One step: ``number`` (1-based), ``title``, ``explanation``, ``question``, the ``preset``
    name and the ``changes`` ((section, key, value), as in the file) that make its scenario, what
    to ``look`` at, the quoted numbers (``checks``) and the resolved ``scenario``."""

    number: int
    title: str
    preset: str
    explanation: str
    question: str
    changes: tuple[tuple[str, str, Any], ...] = ()
    look: LookAt = field(default_factory=LookAt)
    checks: tuple[Check, ...] = ()
    scenario: Scenario | None = field(default=None, compare=False, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The step as in the lesson file."""
        d: dict[str, Any] = {"title": self.title, "preset": self.preset}
        if self.changes:
            d["set"] = {f"{s}.{k}": v for s, k, v in self.changes}
        d.update(explanation=self.explanation, question=self.question)
        look = self.look.to_dict()
        if look:
            d["look"] = look
        if self.checks:
            d["checks"] = {c.key: c.printed for c in self.checks}
        return d


@dataclass(frozen=True)
class Lesson:
    """A lesson: ``name`` (file stem), ``title``, ``chapter`` (1..6), ``summary`` and its
    ``steps`` in order; ``path`` is the file it came from (None when built from a dict)."""

    name: str
    title: str
    chapter: int
    summary: str
    steps: tuple[LessonStep, ...]
    path: Path | None = field(default=None, compare=False)

    def __len__(self) -> int:
        return len(self.steps)

    def step(self, number: int) -> LessonStep:
        """Step ``number`` (1-based); ValueError outside 1..len(self)."""
        if isinstance(number, bool) or not isinstance(number, int) or not 1 <= number <= len(self.steps):
            raise ValueError(
                f"lesson {self.name!r}: step {_show(number)} does not exist; "
                f"valid range: 1..{len(self.steps)}"
            )
        return self.steps[number - 1]

    def to_dict(self) -> dict[str, Any]:
        """The lesson file's content (schema version 1)."""
        return {
            "schema_version": LESSON_SCHEMA_VERSION,
            "title": self.title,
            "chapter": self.chapter,
            "summary": self.summary,
            "steps": [s.to_dict() for s in self.steps],
        }


# ---------------------------------------------------------------------------------------------
# presets and scenarios
def shipped_lesson_dir() -> Path:
    """Folder of the shipped lessons: ``lessons/`` inside the shipped presets."""
    return shipped_preset_dir() / "lessons"


def shipped_preset_names() -> tuple[str, ...]:
    """Names of the shipped presets a lesson step may start from (file stems)."""
    return tuple(sorted(p.stem for p in shipped_preset_dir().glob("*.toml")))


def _preset_scenario(name: str, cache: dict[str, Scenario] | None = None) -> Scenario:
    names = shipped_preset_names()
    if not isinstance(name, str) or name not in names:
        raise ValueError(f"preset = {_show(name)} is not a shipped preset; valid: {', '.join(names)}")
    if cache is not None and name in cache:
        return cache[name]
    scn = load_scenario(shipped_preset_dir() / f"{name}.toml")
    if cache is not None:
        cache[name] = scn
    return scn


def _flatten_set(table: Any) -> list[tuple[str, str, Any]]:
    """The (section, key, value) of a [steps.set] table: dotted keys, quoted ("slip.sigma_y") or
    nested (slip.sigma_y, i.e. {"slip": {"sigma_y": ...}})."""
    if not isinstance(table, Mapping):
        raise ValueError(f"set = {_show(table)} is not a table; valid: a table of section.key = value")
    out: list[tuple[str, str, Any]] = []
    for k, v in table.items():
        if isinstance(v, Mapping) and "." not in k:
            out += [(k, k2, v2) for k2, v2 in v.items()]
        else:
            parts = str(k).split(".")
            if len(parts) != 2:
                raise ValueError(f"set.{k} is not of the form section.key (e.g. slip.sigma_y)")
            out.append((parts[0], parts[1], v))
    for section, key, _ in out:
        if section not in _SET_KEYS:
            valid = ", ".join(s for s in SECTIONS if s in _SET_KEYS)
            raise ValueError(f"set.{section}.{key}: unknown section {section!r}; valid sections: {valid}")
        if key not in _SET_KEYS[section]:
            raise ValueError(
                f"set.{section}.{key} is not a known key; "
                f"valid keys in {section}: {', '.join(_SET_KEYS[section])}"
            )
    return out


def step_scenario(
    preset: str,
    changes: tuple[tuple[str, str, Any], ...] | list[tuple[str, str, Any]] = (),
    meta: Mapping[str, str] | None = None,
    _cache: dict[str, Scenario] | None = None,
) -> Scenario:
    """The scenario of a step: the shipped ``preset`` with ``changes`` ((section, key, value))
    applied as :meth:`Scenario.with_overrides` does, then ``meta`` (title, description,
    reference, note) replacing the preset's."""
    scn = _preset_scenario(preset, _cache)
    if changes:
        scn = scn.with_overrides([tuple(c) for c in changes])
    if meta is not None:
        d = scn.to_dict()
        d["meta"] = {k: v for k, v in meta.items() if k in META_KEYS}
        scn = scenario_from_dict(d)
    return scn


def _fmt_change(section: str, key: str, value: Any) -> str:
    return f"{section}.{key} = {value!r}" if isinstance(value, str) else f"{section}.{key} = {value}"


# ---------------------------------------------------------------------------------------------
# checks
def _fraction(text: str) -> float:
    try:
        return float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        raise ValueError(f"s̄ = {text!r} is not a number or a fraction like 1/3") from None


def parse_check(key: str, printed: Any, transient: bool) -> Check:
    """A :class:`Check` from a [steps.checks] entry; ValueError naming ``checks.<key>``."""
    name = f"checks.{key}"
    if not isinstance(printed, str):
        raise ValueError(
            f"{name} = {_show(printed)} is not a string; valid: the number as printed, e.g. '2111 N'"
        )
    m = _PRINTED.fullmatch(printed.strip())
    if m is None:
        raise ValueError(
            f"{name} = {printed!r} is not a number with a unit; valid: e.g. '2111 N', '−22.2 N·m', '70.4 %', "
            "'0.0909', '4 1/m', '64.2°'"
        )
    sign, digits, decimals, unit = m.group(1), m.group(2), m.group(3) or "", m.group(4) or ""
    number = float(digits) * (-1.0 if sign else 1.0)
    half = 0.5 * 10.0 ** (-len(decimals))
    tm = _TRANSIENT_KEY.fullmatch(key)
    if tm is not None:
        from .scenario import TRANSIENT_MODELS

        model, quantity, sb = tm.group(1), tm.group(2), tm.group(3)
        if not transient:
            raise ValueError(f"{name}: a transient check on a step without a [transient] section")
        if model not in TRANSIENT_MODELS:
            raise ValueError(f"{name}: model {model!r} is not valid; valid: {', '.join(TRANSIENT_MODELS)}")
        units, theory, s_bar = TRANSIENT_CHECK_QUANTITIES[quantity], None, _fraction(sb)
    else:
        sm = _STEADY_KEY.fullmatch(key)
        if sm is None or sm.group(2) not in CHECK_QUANTITIES:
            raise ValueError(
                f"{name} is not a known check; valid: [classic.|exact.]<quantity> with quantity of "
                f"{', '.join(CHECK_QUANTITIES)}, or <model>.Fx|Fy|Mz@<s̄> for a transient"
            )
        theory, quantity, model, s_bar = sm.group(1), sm.group(2), None, None
        units = CHECK_QUANTITIES[quantity]
    if unit not in units:
        shown = ", ".join(repr(u) if u else "no unit" for u in units)
        raise ValueError(f"{name} = {printed!r}: the unit {unit or 'none'!r} is not valid; valid: {shown}")
    f = units[unit]
    return Check(key, printed.strip(), quantity, number * f, half * f, theory, model, s_bar)


# ---------------------------------------------------------------------------------------------
# loading
def _text(where: str, key: str, value: Any, limit: int, required: bool = True) -> str:
    if value is None and not required:
        return ""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{where}{key} = {_show(value)} is not valid; valid: a non-empty string")
    if len(value) > limit:
        raise ValueError(f"{where}{key} has {len(value)} characters; valid: at most {limit}")
    return " ".join(value.split())


def _unknown(where: str, table: Mapping[str, Any], valid: tuple[str, ...]) -> None:
    for k in table:
        if k not in valid:
            shown = k if isinstance(k, str) and len(k) <= 40 and k.isprintable() else _show(k, 40)
            raise ValueError(f"{where}{shown} is not a known key; valid keys: {', '.join(valid)}")


def _look_from(table: Any, scn: Scenario) -> LookAt:
    if table is None:
        return LookAt()
    if not isinstance(table, Mapping):
        raise ValueError(f"look = {_show(table)} is not a table; valid keys: {', '.join(LOOK_KEYS)}")
    _unknown("look.", table, LOOK_KEYS)
    for k in ("highlight", "plots"):
        v = table.get(k, [])
        if isinstance(v, str) or not isinstance(v, list):
            raise ValueError(f"look.{k} = {_show(v)} is not a list of names")
    look = LookAt(
        highlight=table.get("highlight", ()),
        camera=table.get("camera"),
        plots=table.get("plots", ()),
        quantity=table.get("quantity"),
        s_bar=table.get("s_bar"),
    )
    tr = scn.transient
    if tr is None:
        bad = [p for p in look.plots if p in TRANSIENT_PLOTS]
        if bad:
            raise ValueError(
                f"look.plots = {bad[0]!r} is a transient plot but the step has no [transient] run"
            )
        if look.s_bar is not None:
            raise ValueError(f"look.s_bar = {look.s_bar} but the step has no [transient] run")
    elif look.s_bar is not None:
        end = tr.distance / (2.0 * scn.tyre.a)
        if look.s_bar > end * (1 + 1e-12):
            raise ValueError(f"look.s_bar = {look.s_bar} is beyond the run; valid range: 0..{end:.6g}")
    return look


def lesson_from_dict(d: Any, name: str = "<lesson>", path: Path | None = None) -> Lesson:
    """Validate a lesson dict (as read from TOML) and resolve every step's scenario. Every
    problem is a one-line ValueError starting with ``name`` (the file), then the step number."""
    where = str(path) if path is not None else name
    try:
        if not isinstance(d, Mapping):
            raise ValueError(f"a lesson must be a table, got {type(d).__name__}")
        _unknown("", d, LESSON_KEYS)
        v = d.get("schema_version")
        if isinstance(v, bool) or v != LESSON_SCHEMA_VERSION:
            raise ValueError(f"schema_version = {_show(v)} is not supported; supported version: 1")
        title = _text("", "title", d.get("title"), MAX_TITLE)
        chapter = d.get("chapter")
        if isinstance(chapter, bool) or chapter not in CHAPTERS:
            raise ValueError(
                f"chapter = {_show(chapter)} is not valid; valid: an integer 1..6 (the book chapter)"
            )
        summary = _text("", "summary", d.get("summary"), MAX_TEXT)
        raw = d.get("steps")
        if not isinstance(raw, list) or not raw or not all(isinstance(s, Mapping) for s in raw):
            raise ValueError("steps is missing or not a list of [[steps]] tables; valid: 1 or more steps")
        if len(raw) > MAX_STEPS:
            raise ValueError(f"steps has {len(raw)} entries; valid: at most {MAX_STEPS}")
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
    cache: dict[str, Scenario] = {}
    steps = []
    for i, s in enumerate(raw, start=1):
        try:
            steps.append(_step_from(i, s, title, len(raw), cache))
        except ValueError as e:
            raise ValueError(f"{where}: step {i}: {e}") from None
    return Lesson(name, title, int(chapter), summary, tuple(steps), path)


def _step_from(
    i: int, s: Mapping[str, Any], lesson_title: str, n: int, cache: dict[str, Scenario]
) -> LessonStep:
    _unknown("", s, STEP_KEYS)
    title = _text("", "title", s.get("title"), MAX_TITLE)
    explanation = _text("", "explanation", s.get("explanation"), MAX_TEXT)
    question = _text("", "question", s.get("question"), MAX_TEXT)
    if "preset" not in s:
        raise ValueError(f"preset is missing; valid: {', '.join(shipped_preset_names())}")
    preset = s["preset"]
    base = _preset_scenario(preset, cache)
    changes = tuple(_flatten_set(s.get("set", {})))
    meta = {
        "title": f"{lesson_title}: step {i} of {n}, {title}",
        "description": base.meta.get("title", preset)
        + ("" if not changes else "; changed: " + ", ".join(_fmt_change(*c) for c in changes)),
        "note": explanation,
    }
    if base.meta.get("reference"):
        meta["reference"] = base.meta["reference"]
    try:
        scn = step_scenario(preset, changes, meta, cache)
    except ValueError as e:
        keys = ", ".join(f"set.{a}.{b}" for a, b, _ in changes) or "preset"
        raise ValueError(f"{keys}: {e}") from None
    look = _look_from(s.get("look"), scn)
    raw_checks = s.get("checks", {})
    if not isinstance(raw_checks, Mapping):
        raise ValueError(f"checks = {_show(raw_checks)} is not a table of quantity = 'printed value'")
    flat: dict[str, Any] = {}
    for k, v in raw_checks.items():  # "classic.Fy" may arrive nested as classic = {Fy = ...}
        if isinstance(v, Mapping):
            flat.update({f"{k}.{k2}": v2 for k2, v2 in v.items()})
        else:
            flat[k] = v
    checks = tuple(parse_check(k, v, scn.transient is not None) for k, v in flat.items())
    text = f"{explanation} {question}"
    for c in checks:
        if c.printed not in text:
            raise ValueError(
                f"checks.{c.key} = {c.printed!r} does not occur in the explanation or the question; "
                "valid: a number quoted exactly as printed there"
            )
    return LessonStep(i, title, preset, explanation, question, changes, look, checks, scn)


def load_lesson(source: str | Path) -> Lesson:
    """A lesson by shipped name ("ch1_slips") or from a ``.toml`` path (at most 1 MB)."""
    if isinstance(source, str) and _NAME_RE.fullmatch(source):
        path = shipped_lesson_dir() / f"{source}.toml"
        if not path.is_file():
            names = ", ".join(n for n, _ in list_lessons())
            raise ValueError(f"lesson {source!r} is not a shipped lesson; valid: {names}")
    else:
        path = Path(source)
        if path.suffix.lower() != ".toml":
            raise ValueError(f"{path}: a lesson file must be .toml")
    d = read_scenario_dict(path, kind="lesson")
    return lesson_from_dict(d, path.stem, path)


def list_lessons() -> list[tuple[str, str]]:
    """(name, title) of every shipped lesson, by chapter then name. A file that cannot be read
    is listed under its name."""
    rows = []
    folder = shipped_lesson_dir()
    for p in sorted(folder.glob("*.toml")) if folder.is_dir() else []:
        try:
            title, chapter = summary_of_file(p, _title_and_chapter, kind="lesson")
        except ValueError:
            title, chapter = None, 99
        title = title if title is not None else p.stem
        rows.append((chapter, p.stem, " ".join(str(title).split())[:MAX_TITLE]))
    return [(name, title) for _, name, title in sorted(rows)]


def _title_and_chapter(d: dict[str, Any]) -> tuple[str | None, int]:
    title = d.get("title") if isinstance(d.get("title"), str) else None
    return title, d.get("chapter") if isinstance(d.get("chapter"), int) else 99


__all__ = [
    "CAMERA_VIEWS",
    "CHECK_QUANTITIES",
    "EDGE_KINDS",
    "HIGHLIGHTS",
    "STEADY_PLOTS",
    "TRANSIENT_PLOTS",
    "Check",
    "Lesson",
    "LessonStep",
    "LookAt",
    "lesson_from_dict",
    "list_lessons",
    "load_lesson",
    "parse_check",
    "shipped_lesson_dir",
    "step_scenario",
]
