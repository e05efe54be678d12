"""Lessons (patchviz.lessons, presets/lessons/*.toml): the shipped lessons load, cover the book's
chapters, quote numbers the solver gives, and bad lesson files fail with a message naming the
file, the step and the key."""

from __future__ import annotations

import math
import pathlib
import re
import sys

import numpy as np
import pytest

import patchviz
from patchviz import lessons
from patchviz.core import slips
from patchviz.lessons import (
    CHECK_QUANTITIES,
    EDGE_KINDS,
    STEADY_PLOTS,
    TRANSIENT_PLOTS,
    lesson_from_dict,
    list_lessons,
    load_lesson,
    step_scenario,
)
from patchviz.scenario import MAX_FILE_BYTES, load_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]
LESSON_DIR = ROOT / "presets" / "lessons"
FILES = sorted(LESSON_DIR.glob("*.toml"))
NAMES = [p.stem for p in FILES]


def _step_count(name: str) -> int:
    return len(tomllib.loads((LESSON_DIR / f"{name}.toml").read_text(encoding="utf-8"))["steps"])


STEPS = [(name, i) for name in NAMES for i in range(1, _step_count(name) + 1)]


# ------------------------------------------------------------------------ the shipped lessons
def test_shipped_lessons_cover_the_chapters():
    assert FILES, "no lessons in presets/lessons"
    # the installed lessons are the source tree's (an editable or a regular install)
    shipped = {p.name: p.read_bytes() for p in lessons.shipped_lesson_dir().glob("*.toml")}
    assert shipped == {p.name: p.read_bytes() for p in LESSON_DIR.glob("*.toml")}
    listed = list_lessons()
    assert [n for n, _ in listed] == sorted(NAMES, key=lambda n: (load_lesson(n).chapter, n))
    chapters = {}
    for name, title in listed:
        lesson = load_lesson(name)
        assert title == lesson.title and title.startswith(f"Ch. {lesson.chapter}: ")
        assert 5 <= len(lesson) <= 8, f"{name}: {len(lesson)} steps"
        chapters.setdefault(lesson.chapter, []).append(name)
    assert {1, 3, 4, 5, 6} <= set(chapters), chapters


@pytest.mark.parametrize("name", NAMES)
def test_lesson_round_trips_and_resolves_every_step(name):
    lesson = load_lesson(name)
    again = lesson_from_dict(lesson.to_dict(), name)
    assert again == lesson
    for n, step in enumerate(lesson.steps, start=1):
        assert step.number == n and lesson.step(n) is step
        scn = step.scenario
        base = load_scenario(ROOT / "presets" / f"{step.preset}.toml")
        want = base.with_overrides(list(step.changes)) if step.changes else base
        # the same physics as the preset with the changed keys; the step's own texts as meta
        assert scn.tyre == want.tyre and scn.slip == want.slip and scn.solve == want.solve
        assert scn.transient == want.transient
        assert scn.meta["note"] == step.explanation
        assert scn.meta["title"] == f"{lesson.title}: step {n} of {len(lesson)}, {step.title}"
        assert scn.meta.get("reference") == base.meta.get("reference")
        assert step_scenario(step.preset, step.changes) == want
        assert step.checks, f"{name} step {n}: quotes no checked number"
        if step.look.s_bar is not None or any(p in TRANSIENT_PLOTS for p in step.look.plots):
            assert scn.transient is not None
    with pytest.raises(ValueError, match=rf"step 0 does not exist; valid range: 1..{len(lesson)}"):
        lesson.step(0)


_RUNS: dict[tuple[str, int], object] = {}


def _actual(name: str, number: int, check: lessons.Check) -> float:
    """What patchviz computes for ``check`` on step ``number`` of lesson ``name`` (SI; degrees
    for *_deg; a share for percentages)."""
    scn = load_lesson(name).step(number).scenario
    if check.model is not None:
        if (name, number) not in _RUNS:
            _RUNS[(name, number)] = patchviz.solve_transient(scn)
        run = _RUNS[(name, number)]
        x = np.asarray(run.s) / (2.0 * scn.tyre.a)
        assert check.model in run.models, f"{check.key}: the step does not run {check.model}"
        assert x[0] <= check.s_bar <= x[-1]
        return float(np.interp(check.s_bar, x, np.asarray(run.models[check.model][check.quantity])))
    s = scn if check.theory is None else scn.with_solve(theory=check.theory)
    t, sl = s.tyre, s.slip
    q = check.quantity
    kx, ky = (float(v) for v in slips.theoretical_to_practical(sl.sigma_x, sl.sigma_y))
    direct = {
        "sigma_cr": lambda: t.sigma_cr,
        "phi_cr": lambda: t.phi_cr,
        "C_sigma": lambda: t.C_sigma,
        "C_phi": lambda: t.C_phi,
        "sigma_x": lambda: sl.sigma_x,
        "sigma_y": lambda: sl.sigma_y,
        "phi": lambda: sl.phi,
        "phi_gamma": lambda: sl.phi_gamma,
        "phi_psi": lambda: sl.phi_psi,
        "chi_gamma": lambda: sl.phi_gamma / sl.phi,
        "kappa_x": lambda: kx,
        "kappa_y": lambda: ky,
        "alpha_deg": lambda: math.degrees(math.atan(ky)),
        "gamma_deg": lambda: math.degrees(float(slips.camber_from_spin(sl.phi_gamma, t.Rr, t.eps_gamma))),
    }
    if q in direct:
        return float(direct[q]())
    r = patchviz.solve(s)
    if q == "adhesion_length":
        return float(r.adhesion_length())
    return float(getattr(r, q))


@pytest.mark.parametrize("name, number", STEPS, ids=[f"{n}-{i}" for n, i in STEPS])
def test_quoted_numbers_are_what_the_solver_gives(name, number):
    step = load_lesson(name).step(number)
    for check in step.checks:
        got = _actual(name, number, check)
        # half a unit in the last printed digit, plus a hair for the binary representation
        tol = check.tolerance * (1.0 + 1e-9) + 1e-12
        assert abs(got - check.value) <= tol, (
            f"{name} step {number}: {check.key} quoted as {check.printed}, patchviz gives {got:.6g}"
        )
        assert check.printed in step.explanation + " " + step.question


# ASCII spellings of the book's symbols (as in tests/test_presets.py)
ASCII_SYMBOLS = re.compile(
    r"\b(?:sigma|phi|chi|mu|kappa|alpha|gamma|eps|epsilon|lambda|psi|delta|theta|xi|eta)(?:_\w+|x|y|cr)?\b"
    r"|\bmuFz\b|\bC_(?:sigma|phi|M\w*)\b|\bN m\b|N/m\^\d|\w\^\d|\b\d+(?:\.\d+)?e[+-]?\d+\b|<=|>="
    r"|=\s*-?inf\b|\(inf\)|= -\d"
)


@pytest.mark.parametrize("name", NAMES)
def test_lesson_texts_use_the_books_symbols(name):
    lesson = load_lesson(name)
    texts = [("title", lesson.title), ("summary", lesson.summary)]
    for s in lesson.steps:
        texts += [(f"step {s.number} {k}", getattr(s, k)) for k in ("title", "explanation", "question")]
    for where, text in texts:
        hits = [m.group(0) for m in ASCII_SYMBOLS.finditer(text)]
        assert not hits, f"{name} {where}: ASCII spellings {hits}"
        assert len(text) <= lessons.MAX_TEXT


def test_lessons_are_packaged():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    data = meta["tool"]["setuptools"]["package-data"]["patchviz.preset_files"]
    assert "lessons/*.toml" in data and "*.toml" in data
    assert meta["tool"]["setuptools"]["package-dir"]["patchviz.preset_files"] == "presets"


def test_vocabulary_matches_the_scene_and_the_plots():
    scene = (ROOT / "patchviz" / "viz" / "scene.py").read_text(encoding="utf-8")
    kinds = re.search(r'"/patch/edges/\{([a-z]+(?:,[a-z]+)+)\}"', scene).group(1).split(",")  # the node list
    assert set(EDGE_KINDS) == set(kinds)
    from patchviz.viz.viewplan import STEADY_KEYS, transient_plot_data

    assert set(STEADY_PLOTS) == set(STEADY_KEYS)  # the view plan's plots

    run = patchviz.solve_transient(load_lesson("ch4_transients").step(2).scenario)
    assert set(TRANSIENT_PLOTS) == set(transient_plot_data(run, 0.5))


# ------------------------------------------------------------------------ bad lesson files
def _lesson(**step_changes) -> dict:
    step = {
        "title": "Pure lateral slip",
        "preset": "default",
        "explanation": "Here Fy = 2111 N.",
        "question": "Why?",
        "checks": {"Fy": "2111 N"},
    }
    step.update(step_changes)
    step = {k: v for k, v in step.items() if v is not None}
    return {"schema_version": 1, "title": "Ch. 3: test", "chapter": 3, "summary": "A test.", "steps": [step]}


def _write(tmp_path, d) -> pathlib.Path:
    from patchviz.scenario import dumps_toml

    top = {k: v for k, v in d.items() if k != "steps"}
    text = dumps_toml(top)
    for s in d["steps"]:
        text += "\n[[steps]]\n" + "\n".join(
            f"{k} = {_toml(v)}" for k, v in s.items() if not isinstance(v, dict)
        )
        for k, v in s.items():
            if isinstance(v, dict):
                text += f"\n[steps.{k}]\n" + "\n".join(f'"{kk}" = {_toml(vv)}' for kk, vv in v.items())
        text += "\n"
    p = tmp_path / "my_lesson.toml"
    p.write_text(text, encoding="utf-8")
    return p


def _toml(v) -> str:
    from patchviz.scenario import _toml_value

    return _toml_value(v)


def test_a_minimal_lesson_file_loads(tmp_path):
    p = _write(tmp_path, _lesson(set={"slip.sigma_y": 0.1}, look={"camera": "top", "plots": ["gough"]}))
    lesson = load_lesson(p)
    assert lesson.name == "my_lesson" and len(lesson) == 1 and lesson.path == p
    step = lesson.step(1)
    assert step.changes == (("slip", "sigma_y", 0.1),) and step.look.camera == "top"
    assert step.checks[0].value == 2111.0 and step.checks[0].tolerance == 0.5


BAD = [
    (dict(preset="fig_9_9"), ["step 1", "preset = 'fig_9_9'", "not a shipped preset", "fig_3_5"]),
    (dict(preset="../default"), ["step 1", "not a shipped preset"]),
    (dict(set={"slip.sigma_z": 0.1}), ["step 1", "set.slip.sigma_z is not a known key", "sigma_y"]),
    (dict(set={"wheel.mu": 0.1}), ["step 1", "set.wheel.mu", "unknown section", "tyre"]),
    (dict(set={"meta.title": "x"}), ["step 1", "set.meta.title", "unknown section"]),
    (dict(set={"tyre.mu": -1.0}), ["step 1", "set.tyre.mu", "tyre.mu = -1.0", "valid range"]),
    (dict(set={"slip.sigma_y": "a lot"}), ["step 1", "set.slip.sigma_y", "not a number"]),
    (dict(set={"sigma_y": 0.1}), ["step 1", "set.sigma_y is not of the form section.key"]),
    (dict(look={"camera": "behind"}), ["step 1", "look.camera = 'behind'", "top"]),
    (dict(look={"highlight": ["sliding"]}), ["step 1", "look.highlight = 'sliding'", "sliding_edge"]),
    (dict(look={"plots": ["bode"]}), ["step 1", "look.plots = 'bode' is not a plot key", "gough"]),
    (dict(look={"plots": ["transient_Fy"]}), ["step 1", "transient plot", "no [transient]"]),
    (dict(look={"s_bar": 0.5}), ["step 1", "look.s_bar", "no [transient]"]),
    (dict(look={"zoom": 2}), ["step 1", "look.zoom is not a known key"]),
    (dict(look={"quantity": "qz"}), ["step 1", "look.quantity = 'qz'", "qy"]),
    (dict(explanation=None), ["step 1", "explanation = None", "non-empty string"]),
    (dict(question=""), ["step 1", "question = ''"]),
    (dict(colour="red"), ["step 1", "colour is not a known key", "explanation"]),
    (dict(checks={"Fy": "2112 N"}), ["step 1", "checks.Fy = '2112 N' does not occur"]),
    (dict(checks={"Fy": "2111 N·m"}), ["step 1", "checks.Fy", "unit 'N·m'", "'N'"]),
    (dict(checks={"Fw": "2111 N"}), ["step 1", "checks.Fw is not a known check"]),
    (dict(checks={"Fy": 2111}), ["step 1", "checks.Fy = 2111 is not a string"]),
    (
        dict(checks={"full_contact_patch.Fy@1": "2111 N"}),
        ["step 1", "transient check", "without a [transient]"],
    ),
]


@pytest.mark.parametrize("changes, parts", BAD, ids=[str(c) for c, _ in BAD])
def test_bad_steps_name_the_file_the_step_and_the_key(tmp_path, changes, parts):
    p = _write(tmp_path, _lesson(**changes))
    with pytest.raises(ValueError) as e:
        load_lesson(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: ") and "\n" not in msg
    for part in parts:
        assert part in msg, f"{part!r} not in {msg!r}"


def test_the_failing_step_is_numbered(tmp_path):
    d = _lesson()
    d["steps"] = [dict(d["steps"][0]) for _ in range(3)]
    d["steps"][2]["set"] = {"slip.kappa_q": 1.0}
    with pytest.raises(ValueError, match=r"my_lesson\.toml: step 3: set\.slip\.kappa_q is not a known key"):
        load_lesson(_write(tmp_path, d))


@pytest.mark.parametrize(
    "top, parts",
    [
        ({"schema_version": 2}, ["schema_version = 2", "supported version: 1"]),
        ({"chapter": 7}, ["chapter = 7", "1..6"]),
        ({"title": 3}, ["title = 3", "non-empty string"]),
        ({"author": "me"}, ["author is not a known key"]),
        ({"steps": []}, ["steps is missing or not a list"]),
    ],
)
def test_bad_lesson_tables(tmp_path, top, parts):
    d = _lesson()
    d.update(top)
    with pytest.raises(ValueError) as e:
        lesson_from_dict(d, "my_lesson", tmp_path / "my_lesson.toml")
    assert str(e.value).startswith(f"{tmp_path / 'my_lesson.toml'}: ")
    for part in parts:
        assert part in str(e.value)


def test_files_are_size_limited_and_named(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * MAX_FILE_BYTES + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"big\.toml: file too large .*at most 1 MB"):
        load_lesson(big)
    with pytest.raises(ValueError, match=r"missing\.toml: cannot read lesson file"):
        load_lesson(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match=r"not a shipped lesson; valid: ch1_slips"):
        load_lesson("ch9_nothing")
    with pytest.raises(ValueError, match=r"must be \.toml"):
        load_lesson(tmp_path / "lesson.json")
    bad = tmp_path / "broken.toml"
    bad.write_text("title = [", encoding="utf-8")
    with pytest.raises(ValueError, match=r"broken\.toml: malformed TOML"):
        load_lesson(bad)


@pytest.mark.parametrize(
    "printed, value, tol",
    [
        ("2111 N", 2111.0, 0.5),
        ("−22.2 N·m", -22.2, 0.05),
        ("70.4 %", 0.704, 0.0005),
        ("100 mm", 0.1, 0.0005),
        ("0.0909", 0.0909, 0.00005),
        ("64.2°", 64.2, 0.05),
    ],
)
def test_printed_values(printed, value, tol):
    quantity = {"N": "Fy", "N·m": "Mz", "%": "Ft_over_muFz", "mm": "trail", "°": "gamma_deg"}
    unit = next((u for u in ("N·m", "N", "%", "mm", "°") if printed.endswith(u)), "")
    c = lessons.parse_check(quantity.get(unit, "sigma_x"), printed, transient=False)
    assert c.value == pytest.approx(value, rel=1e-12) and c.tolerance == pytest.approx(tol, rel=1e-12)
    assert set(CHECK_QUANTITIES) >= {"Fx", "Fy", "Mz", "gamma_deg", "chi_gamma"}
    t = lessons.parse_check("two_regime.Fy@1/3", "420 N", transient=True)
    assert (t.model, t.quantity, t.s_bar) == ("two_regime", "Fy", pytest.approx(1.0 / 3.0))
