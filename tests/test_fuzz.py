"""Hypothesis fuzzing of the public API and of the scenario loader over the whole parameter space,
hostile values included (negative, zero, NaN, inf, huge, wrong types, strings, nested tables,
unknown keys, wrong schema versions).

The contract: the only exception that escapes is the documented ValueError, with a message on one
line; whatever is returned is finite (the critical slips σcr and ϕcr of a tyre with μ = inf are
infinite by definition and are the one documented exception), and so is the 3D scene built from it.
Grids are small and transient runs short so that the whole file runs in a few seconds; the
examples are derandomised (the same in every CI run). ``PATCHVIZ_FUZZ_SCALE=50 pytest
tests/test_fuzz.py`` runs 50 times as many random examples, for a longer campaign.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from patchviz import api
from patchviz.scenario import (
    ALL_SLIP_KEYS,
    DEFINITIONS,
    METHODS,
    SCHEMA_VERSION,
    SECTIONS,
    THEORIES,
    TRANSIENT_MODELS,
    dumps_toml,
    load_scenario,
    scenario_from_dict,
)
from patchviz.viz.scene import DisplayOptions, build_patch_scene

SCALE = max(1, int(os.environ.get("PATCHVIZ_FUZZ_SCALE", "1")))
FUZZ = settings(
    max_examples=120 * SCALE,
    deadline=None,
    derandomize=SCALE == 1,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)

# ------------------------------------------------------------------------------ hostile values
BAD_NUMBERS = st.sampled_from(
    [0, 0.0, -0.0, -1.0, -1e-300, 5e-324, 1e-300, 1e300, -1e300, 1.7e308, 10**30, -(10**30), 10**400]
)
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=6),
    st.sampled_from(["inf", "-inf", "nan", "1.0", "Infinity", "", "rectangular"]),
    st.binary(max_size=4),
    st.lists(st.integers(-5, 5), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.just({"nested": {"deeper": [1, {"x": 2}]}}),
)
HOSTILE = st.one_of(BAD_NUMBERS, NON_FINITE, JUNK)


def fl(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def maybe_hostile(good: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """Mostly ``good`` (so that many examples get through validation into the solvers)."""
    return st.one_of(good, good, good, good, HOSTILE)


UNKNOWN = st.dictionaries(st.sampled_from(["bogus", "Mu", "sigma", "µ", "", "schema"]), HOSTILE, max_size=1)

TYRE_VALUES: dict[str, st.SearchStrategy[Any]] = {
    "a": fl(0.005, 0.3),
    "b": fl(0.005, 0.3),
    "Fz": fl(10.0, 2e4),
    "mu": st.one_of(fl(0.05, 3.0), st.just(math.inf), st.just("inf")),
    "k": fl(1e5, 1e9),
    "kx": fl(1e5, 1e9),
    "ky": fl(1e5, 1e9),
    "C_sigma": fl(1e3, 1e6),
    "Cx": fl(1e4, 1e7),
    "Cy": fl(1e4, 1e7),
    "Rr": fl(0.05, 1.0),
    "eps_gamma": fl(0.0, 0.99),
}
SLIP_VALUES: dict[str, st.SearchStrategy[Any]] = {
    "sigma_x": fl(-1.5, 1.5),
    "sigma_y": fl(-1.5, 1.5),
    "kappa_x": fl(-0.99, 3.0),
    "kappa_y": fl(-3.0, 3.0),
    "alpha": fl(-1.55, 1.55),
    "alpha_deg": fl(-89.0, 89.0),
    "gamma": fl(-1.55, 1.55),
    "gamma_deg": fl(-89.0, 89.0),
    "phi": fl(-80.0, 80.0),
    "phi_gamma": fl(-80.0, 80.0),
    "phi_psi": fl(-80.0, 80.0),
}
STIFFNESS_FORMS = (("k",), ("kx", "ky"), ("C_sigma",), (), ("k", "C_sigma"), ("kx",))


_GROUPS = (
    ("phi", "phi_gamma"),
    ("phi", "phi_psi"),
    ("kappa_y", "alpha", "alpha_deg"),
    ("gamma", "gamma_deg"),
)
SLIP_KEYS_OF = {
    "theoretical": ("sigma_x", "sigma_y", "phi", "phi_gamma", "phi_psi"),
    "practical": ("kappa_x", "kappa_y", "alpha", "alpha_deg", "phi", "phi_gamma", "phi_psi"),
    "geometrical": ("kappa_x", "alpha", "alpha_deg", "gamma", "gamma_deg", "phi_psi"),
}


def value_of(draw: st.DrawFn, good: st.SearchStrategy[Any], clean: bool) -> Any:
    """A good value when ``clean``; otherwise mostly good (so that many examples still get
    through validation into the solvers), now and then hostile."""
    return draw(good if clean else maybe_hostile(good))


def rare(draw: st.DrawFn, clean: bool, n: int) -> bool:
    """True with probability 1/n for a hostile example, never for a clean one."""
    return not clean and draw(st.integers(0, n - 1)) == 0


@st.composite
def tyre_tables(draw: st.DrawFn, clean: bool) -> Any:
    if rare(draw, clean, 30):
        return draw(HOSTILE)  # [tyre] is not a table at all
    t: dict[str, Any] = {"shape": value_of(draw, st.sampled_from(["rectangular", "elliptical"]), clean)}
    for key in ("a", "b", "Fz", "mu"):
        if not rare(draw, clean, 25):  # now and then a required key is missing
            t[key] = value_of(draw, TYRE_VALUES[key], clean)
    forms = STIFFNESS_FORMS[:3] if clean else STIFFNESS_FORMS
    for key in draw(st.sampled_from(forms)):
        t[key] = value_of(draw, TYRE_VALUES[key], clean)
    if draw(st.booleans()):
        for key in ("Cx", "Cy")[: 2 if clean else draw(st.sampled_from([1, 2, 2, 2]))]:
            t[key] = value_of(draw, TYRE_VALUES[key], clean)
    for key in ("Rr", "eps_gamma"):
        if draw(st.booleans()):
            t[key] = value_of(draw, TYRE_VALUES[key], clean)
    if draw(st.integers(0, 4)) == 0:
        thin = value_of(draw, st.booleans(), clean)
        if not (clean and thin and t["shape"] != "rectangular"):
            t["thin"] = thin
    if rare(draw, clean, 15):
        t.update(draw(UNKNOWN))
    return t


@st.composite
def slip_tables(draw: st.DrawFn, clean: bool) -> Any:
    if rare(draw, clean, 30):
        return draw(HOSTILE)
    if clean:
        definition = draw(st.sampled_from(DEFINITIONS))
        keys = draw(st.lists(st.sampled_from(SLIP_KEYS_OF[definition]), max_size=4, unique=True))
        for group in _GROUPS:  # alternatives: keep the first given
            given_ = [k for k in keys if k in group]
            keys = [k for k in keys if k not in given_[1:]]
    else:
        definition = draw(st.sampled_from(DEFINITIONS))
        keys = draw(st.lists(st.sampled_from(ALL_SLIP_KEYS), max_size=4, unique=True))
    t: dict[str, Any] = {k: value_of(draw, SLIP_VALUES[k], clean) for k in keys}
    if draw(st.integers(0, 2)) == 0:
        t["definition"] = value_of(draw, st.just(definition), clean)
    if rare(draw, clean, 15):
        t.update(draw(UNKNOWN))
    return t


SMALL_GRIDS = st.tuples(st.integers(2, 12), st.integers(1, 6)).map(list)
GRIDS = st.one_of(
    SMALL_GRIDS,
    st.sampled_from([[1, 1], [0, 5], [-3, 2], [10**9, 10**9], [2000, 2000], [10, 0], [2.5, 3], [True, 2]]),
    st.lists(st.integers(2, 12), max_size=3),
    JUNK,
)


@st.composite
def solve_tables(draw: st.DrawFn, clean: bool) -> Any:
    if rare(draw, clean, 30):
        return draw(HOSTILE)
    t: dict[str, Any] = {"grid": draw(SMALL_GRIDS if clean else st.one_of(SMALL_GRIDS, GRIDS))}
    if draw(st.booleans()):
        t["theory"] = value_of(draw, st.sampled_from(THEORIES), clean)
    if draw(st.booleans()):
        t["method"] = value_of(draw, st.sampled_from(METHODS), clean)
    if rare(draw, clean, 15):
        t.update(draw(UNKNOWN))
    return t


@st.composite
def scenario_dicts(draw: st.DrawFn, transient: bool = False) -> dict[str, Any]:
    clean = draw(st.booleans())  # half of the examples are valid scenarios (or nearly)
    d: dict[str, Any] = {"schema_version": SCHEMA_VERSION if not rare(draw, clean, 8) else draw(HOSTILE)}
    if not rare(draw, clean, 40):
        d["tyre"] = draw(tyre_tables(clean))
    if not rare(draw, clean, 5):
        d["slip"] = draw(slip_tables(clean))
    d["solve"] = draw(solve_tables(clean))
    if draw(st.integers(0, 4)) == 0:
        meta = st.fixed_dictionaries(
            {}, optional={"title": st.text(max_size=20), "note": st.text(max_size=5)}
        )
        d["meta"] = draw(meta if clean else st.one_of(meta, JUNK))
    if transient:
        d["transient"] = draw(transient_tables(d.get("tyre"), clean))
    if rare(draw, clean, 20):
        d.update(draw(st.dictionaries(st.sampled_from(["bogus", "Tyre", "version", "transients"]), HOSTILE)))
    return d


@st.composite
def transient_tables(draw: st.DrawFn, tyre: Any, clean: bool) -> Any:
    if rare(draw, clean, 30):
        return draw(HOSTILE)
    a = tyre.get("a") if isinstance(tyre, dict) else None
    a = a if isinstance(a, float) and 0.0 < a < 1.0 else 0.05
    # short runs (a few patch lengths) keep the full-contact-patch march cheap
    t: dict[str, Any] = {"distance": value_of(draw, fl(0.05, 3.0).map(lambda f: f * 2.0 * a), clean)}
    models = draw(st.lists(st.sampled_from(TRANSIENT_MODELS), min_size=1, max_size=3, unique=True))
    t["models"] = models if clean else draw(st.one_of(st.just(models), st.just(models), JUNK))
    if draw(st.booleans()):
        t["initial"] = value_of(draw, st.sampled_from(["undeformed", "steady"]), clean)
    if t.get("initial") == "steady" or draw(st.booleans()):
        t["initial_slip"] = draw(slip_tables(clean))
    t["n_out"] = value_of(draw, st.integers(2, 40), clean)
    if draw(st.integers(0, 3)) == 0:
        n = draw(st.integers(2, 4))
        s0 = sorted(draw(st.lists(fl(0.0, 0.3), min_size=n, max_size=n, unique=True)))
        key = draw(st.sampled_from(["sigma_y", "sigma_x", "phi", "kappa_x", "alpha_deg"]))
        col = st.lists(fl(-0.5, 0.5), min_size=n, max_size=n)
        t["input"] = {"s": s0 if clean else draw(st.one_of(st.just(s0), JUNK)),
                      key: draw(col if clean else st.one_of(col, JUNK))}  # fmt: skip
    if rare(draw, clean, 15):
        t.update(draw(UNKNOWN))
    return t


# ------------------------------------------------------------------------------ checks
def one_line_value_error(e: ValueError, record: bool = True) -> None:
    msg = str(e)
    if record:
        event("ValueError")
    assert msg and "\n" not in msg, repr(msg)


def assert_finite_tree(obj: Any, where: str = "", allow_inf: frozenset[str] = frozenset()) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k in allow_inf and isinstance(v, float) and math.isinf(v):
                continue
            assert_finite_tree(v, f"{where}.{k}", allow_inf)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            assert_finite_tree(v, f"{where}[{i}]", allow_inf)
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc":
            assert np.all(np.isfinite(obj)), where
    elif isinstance(obj, float):
        assert math.isfinite(obj), f"{where} = {obj!r}"


def check_steady(res: Any) -> None:
    allow = frozenset({"sigma_cr", "phi_cr"}) if math.isinf(res.params.mu) else frozenset()
    assert_finite_tree(res.to_dict(fields=True), "result", allow)
    scene = build_patch_scene(res, DisplayOptions())
    for name, m in scene.meshes.items():
        assert_finite_tree(m.vertices, name)
    for name, ln in scene.lines.items():
        assert_finite_tree(ln.points, name)
    for name, lb in scene.labels.items():
        assert_finite_tree(np.asarray(lb.position, dtype=float), name)


# ------------------------------------------------------------------------------ the fuzzers
@FUZZ
@given(d=scenario_dicts())
def test_scenario_from_dict(d):
    try:
        scn = scenario_from_dict(d)
    except ValueError as e:
        one_line_value_error(e)
        return
    event("valid")
    # a valid scenario round-trips and holds finite theoretical slips
    assert scenario_from_dict(scn.to_dict()) == scn
    s = scn.slip
    assert all(math.isfinite(x) for x in (s.sigma_x, s.sigma_y, s.phi_gamma, s.phi_psi))


@FUZZ
@given(d=scenario_dicts(), method=st.one_of(st.none(), st.sampled_from(METHODS), JUNK))
def test_solve(d, method):
    try:
        res = api.solve(d, method=method)
    except ValueError as e:
        one_line_value_error(e)
        return
    event(f"solved: {res.method}")
    check_steady(res)


SWEEP_ARRAYS = st.one_of(
    st.lists(fl(-0.8, 0.8), min_size=1, max_size=6),
    st.lists(st.one_of(fl(-80.0, 80.0), NON_FINITE, BAD_NUMBERS), min_size=0, max_size=4),
    JUNK,
    st.just([[0.1, 0.2], [0.3, 0.4]]),
)
HOSTILE_ARRAYS = st.dictionaries(
    st.one_of(st.sampled_from(api.SWEEP_KEYS), st.sampled_from(["bogus", "mu", "definition"])),
    SWEEP_ARRAYS,
    max_size=3,
)


@st.composite
def clean_arrays(draw: st.DrawFn) -> dict[str, list[float]]:
    """One or two slip keys of one definition, as arrays of values inside their ranges."""
    definition = draw(st.sampled_from(DEFINITIONS))
    keys = draw(st.lists(st.sampled_from(SLIP_KEYS_OF[definition]), min_size=1, max_size=2, unique=True))
    return {k: draw(st.lists(SLIP_VALUES[k], min_size=1, max_size=5)) for k in keys}


@settings(FUZZ, max_examples=100 * SCALE)
@given(d=scenario_dicts(), arrays=st.one_of(clean_arrays(), clean_arrays(), HOSTILE_ARRAYS))
def test_sweep(d, arrays):
    try:
        res = api.sweep(d, **arrays)
    except ValueError as e:
        one_line_value_error(e)
        return
    event(f"swept: {res.result.method}")
    allow = frozenset({"sigma_cr", "phi_cr"}) if math.isinf(res.result.params.mu) else frozenset()
    assert_finite_tree(res.to_dict(), "sweep", allow)


@settings(FUZZ, max_examples=40 * SCALE)
@given(d=scenario_dicts(transient=True))
def test_solve_transient(d):
    try:
        run = api.solve_transient(d)
    except ValueError as e:
        one_line_value_error(e)
        return
    event("ran: " + ", ".join(run.models))
    assert np.all(np.isfinite(run.s))
    assert_finite_tree(run.to_dict(), "run")
    if run.full is not None:
        assert_finite_tree([np.asarray(run.full.Fx), np.asarray(run.full.Fy)], "full")


def _write(folder: Path, d: Any, fmt: str, raw: bytes | None) -> Path:
    p = folder / f"scenario.{fmt}"
    if raw is not None:
        p.write_bytes(raw)
    elif fmt == "json":
        p.write_text(json.dumps(d, default=repr), encoding="utf-8")
    else:
        try:
            p.write_text(dumps_toml(d), encoding="utf-8")
        except TypeError:  # a value TOML cannot hold (None, bytes): write it as text
            p.write_text(repr(d), encoding="utf-8")
    return p


@settings(FUZZ, max_examples=80 * SCALE)
@given(
    d=scenario_dicts(),
    fmt=st.sampled_from(["toml", "json"]),
    raw=st.one_of(st.none(), st.none(), st.binary(max_size=64), st.text(max_size=64).map(str.encode)),
)
def test_load_scenario_file(d, fmt, raw):
    if not isinstance(d.get("tyre"), dict) or any(not isinstance(d.get(s, {}), dict) for s in SECTIONS):
        raw = raw if raw is not None else json.dumps(d, default=repr).encode()
    with tempfile.TemporaryDirectory() as tmp:
        p = _write(Path(tmp), d, fmt, raw)
        before = p.read_bytes()
        try:
            scn = load_scenario(p)
        except ValueError as e:
            one_line_value_error(e)
            assert str(p) in str(e)
        else:
            event("loaded")
            assert scn == scenario_from_dict(scn.to_dict())
        assert p.read_bytes() == before  # reading never changes the file


# ------------------------------------------------------------------------------ found by fuzzing
def test_a_subnormal_spin_draws_a_finite_scene():
    """ϕ = 1.1e-308 1/m gave bristle deflections so small that the auto magnification overflowed
    to inf and the bristle tips became NaN (the scene builder then refused the frame)."""
    d = {
        "schema_version": 1,
        "tyre": {"shape": "rectangular", "a": 0.25, "b": 0.25, "Fz": 10.0, "mu": 1.0, "k": 1e5},
        "slip": {"phi": 1.1125369292536007e-308},
        "solve": {"grid": [2, 1]},
    }
    check_steady(api.solve(d))


def test_a_sweep_array_that_is_not_numbers_is_a_value_error():
    for bad in ({}, {"a": 1}, "abc", [[1, 2], [3]], [None]):
        try:
            api.sweep("default", sigma_x=bad)
        except ValueError as e:
            one_line_value_error(e, record=False)
            assert "sigma_x" in str(e)
        else:
            raise AssertionError(f"sweep(sigma_x={bad!r}) did not raise")
