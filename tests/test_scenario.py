"""Scenario files (patchviz.scenario): schema, validation, conversions, round trips, overrides."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path

import pytest

from patchviz.core.params import TyreParams, table_6_1
from patchviz.scenario import (
    MAX_FILE_BYTES,
    Scenario,
    SlipSpec,
    SolveOptions,
    default_scenario,
    dumps_scenario,
    load_scenario,
    parse_override,
    save_scenario,
    scenario_from_dict,
)

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]

TYRE = {"shape": "rectangular", "a": 0.075, "b": 0.05, "Fz": 3000.0, "mu": 1.0, "C_sigma": 3.0e4}


def base(**sections):
    d = {"schema_version": 1, "tyre": dict(TYRE), "slip": {"sigma_y": 0.1}}
    d.update(sections)
    return d


# ------------------------------------------------------------------------------ default scenario
def test_default_scenario_is_table_6_1_pure_lateral_slip():
    s = default_scenario()
    assert s.tyre == table_6_1()
    assert s.tyre.rigid_carcass and s.tyre.shape == "rectangular"
    assert s.tyre.C_sigma == pytest.approx(3.0e4, rel=1e-12)
    assert s.tyre.sigma_cr == pytest.approx(0.3) and s.tyre.phi_cr == pytest.approx(4.0)
    assert s.tyre_spec["C_sigma"] == 3.0e4 and "k" not in s.tyre_spec
    assert (s.slip.definition, s.slip.sigma_x, s.slip.sigma_y, s.slip.phi) == ("theoretical", 0.0, 0.1, 0.0)
    assert s.meta["title"] == "Default: Table 6.1 tyre, pure lateral slip"
    assert s.meta["reference"] == "Table 6.1" and s.meta["note"]
    assert s.solve == SolveOptions("classic", "auto", (100, 40))
    assert load_scenario("default") == s


def test_preset_equals_embedded_default():
    embedded = (REPO / "patchviz" / "data" / "default.toml").read_bytes()
    assert (REPO / "presets" / "default.toml").read_bytes() == embedded
    assert load_scenario(REPO / "presets" / "default.toml") == default_scenario()


# ------------------------------------------------------------------------------ round trips
SLIPS = {
    "theoretical_phi": {"sigma_x": 0.1 + 0.2, "sigma_y": -1 / 3, "phi": 2.5},
    "theoretical_split": {"definition": "theoretical", "sigma_y": 0.07, "phi_gamma": 1e-300, "phi_psi": -3.3},
    "theoretical_empty": {},
    "practical_kappa": {"kappa_x": 0.25, "kappa_y": 0.5, "phi": 0.7},
    "practical_alpha": {"definition": "practical", "kappa_x": -0.2, "alpha": 0.1},
    "practical_alpha_deg": {"kappa_x": 0.05, "alpha_deg": -4.5, "phi_gamma": 0.3, "phi_psi": 0.1},
    "geometrical_rad": {"kappa_x": 0.1, "alpha": 0.05, "gamma": 0.02, "phi_psi": -0.4},
    "geometrical_deg": {"definition": "geometrical", "alpha_deg": 3.0, "gamma_deg": -10.0},
}
STIFFNESS = {
    "k": {"k": 2.6666666666666668e7},
    "kx_ky": {"kx": 3.1e7, "ky": 2.2e7},
    "C_sigma": {"C_sigma": 3.0e4},
}
EXTRAS = {
    "plain": {},
    "everything": {
        "shape": "rectangular",
        "mu": math.inf,
        "Cx": 6.0e5,
        "Cy": 2.4e5,
        "Rr": 0.31,
        "eps_gamma": 0.15,
        "thin": True,
    },
    "ellipse": {"shape": "elliptical", "mu": 0.85, "Fz": 4000},
}
META = {
    "title": 'Quotes " and \\ backslash',
    "description": "line 1\nline 2\ttab \x01 ctrl \x7f del, unicode σϕμ ✓",
    "reference": "Fig. 3.1",
    "note": "",
}


def _dict(slip, stiff, extra):
    tyre = {k: v for k, v in TYRE.items() if k != "C_sigma"}
    tyre.update(STIFFNESS[stiff])
    tyre.update(EXTRAS[extra])
    return {
        "schema_version": 1,
        "meta": META,
        "tyre": tyre,
        "slip": copy.deepcopy(SLIPS[slip]),
        "solve": {"theory": "classic", "method": "numerical", "grid": [64, 9]},
    }


@pytest.mark.parametrize("fmt", ["toml", "json"])
@pytest.mark.parametrize("extra", sorted(EXTRAS))
@pytest.mark.parametrize("stiff", sorted(STIFFNESS))
@pytest.mark.parametrize("slip", sorted(SLIPS))
def test_round_trip_is_exact(tmp_path, slip, stiff, extra, fmt):
    s = scenario_from_dict(_dict(slip, stiff, extra))
    path = save_scenario(s, tmp_path / f"scn.{fmt}")
    back = load_scenario(path)
    assert back == s
    assert back.to_dict() == s.to_dict()
    assert back.tyre == s.tyre and back.slip == s.slip
    # the stiffness form is kept
    assert set(back.tyre_spec) & {"k", "kx", "ky", "C_sigma"} == set(STIFFNESS[stiff])
    # the user's slip keys are kept, and saving again gives the same text
    given = {k: v for k, v in SLIPS[slip].items() if k != "definition"}
    assert back.slip.values == pytest.approx(given) and set(back.slip.values) == set(given)
    assert dumps_scenario(back, fmt) == path.read_text(encoding="utf-8")


def test_round_trip_floats_bit_exact(tmp_path):
    awkward = [0.1 + 0.2, 1 / 3, 1e-300, 5e-324, 1e22, 123456789.12345679, -0.0]
    for fmt in ("toml", "json"):
        for x in awkward:
            s = scenario_from_dict(base(slip={"sigma_x": x, "sigma_y": -x}))
            back = load_scenario(save_scenario(s, tmp_path / f"f.{fmt}"))
            assert back.slip.values["sigma_x"].hex() == float(x).hex()
            assert back.slip.sigma_y.hex() == float(-x).hex()


def test_toml_output_is_plain_toml_and_json_is_standard(tmp_path):
    s = scenario_from_dict(_dict("geometrical_deg", "kx_ky", "everything"))
    t = dumps_scenario(s, "toml")
    assert "mu = inf" in t and "thin = true" in t and "grid = [64, 9]" in t
    assert tomllib.loads(t)["tyre"]["mu"] == math.inf

    def no_constants(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    j = json.loads(dumps_scenario(s, "json"), parse_constant=no_constants)
    assert j["tyre"]["mu"] == "inf"
    assert scenario_from_dict(j) == s


def test_integers_and_inf_spellings_are_normalised():
    s = scenario_from_dict(base(tyre={**TYRE, "Fz": 3000, "mu": "inf"}, slip={"sigma_y": 0}))
    assert isinstance(s.tyre_spec["Fz"], float) and s.tyre.mu == math.inf
    assert isinstance(s.slip.values["sigma_y"], float)
    assert scenario_from_dict(base(tyre={**TYRE, "mu": float("inf")})).tyre.mu == math.inf


def test_toml_inf_accepted(tmp_path):
    p = tmp_path / "inf.toml"
    p.write_text(
        'schema_version = 1\n[tyre]\nshape = "rectangular"\n'
        "a = 0.075\nb = 0.05\nFz = 3000\nmu = inf\nk = 2e7\n",
        encoding="utf-8",
    )
    s = load_scenario(p)
    assert s.tyre.mu == math.inf and s.tyre.kx == 2e7
    assert s.slip.sigma_x == s.slip.sigma_y == s.slip.phi == 0.0
    assert s.solve.grid == (100, 40) and s.solve.method == "auto" and s.meta == {}


# ------------------------------------------------------------------------------ slip conversions
def test_practical_slips_hand_computed():
    # σ = κ/(1 + κx) (1.10): κ = (0.25, 0.5) -> σ = (0.2, 0.4)
    s = scenario_from_dict(base(slip={"kappa_x": 0.25, "kappa_y": 0.5, "phi": 0.7}))
    assert s.slip.definition == "practical"
    assert (s.slip.sigma_x, s.slip.sigma_y) == pytest.approx((0.2, 0.4), rel=1e-14)
    assert s.slip.phi == pytest.approx(0.7)
    # κy = tan α (1.11): α = 45°, κx = −0.2 -> σ = (−0.25, 1.25)
    s = scenario_from_dict(base(slip={"kappa_x": -0.2, "alpha_deg": 45.0}))
    assert (s.slip.sigma_x, s.slip.sigma_y) == pytest.approx((-0.25, 1.25), rel=1e-14)
    assert s.slip.phi == 0.0


def test_geometrical_slips_hand_computed():
    # κx = 0.25, α = 45°, γ = 30°, Rr = 0.25, εγ = 0.2:
    # σx = 0.25/1.25 = 0.2, σy = 1/1.25 = 0.8, ϕγ = (1 − 0.2) sin 30°/0.25 = 1.6 (1.7)
    tyre = {**TYRE, "Rr": 0.25, "eps_gamma": 0.2}
    s = scenario_from_dict(
        base(tyre=tyre, slip={"kappa_x": 0.25, "alpha_deg": 45.0, "gamma_deg": 30.0, "phi_psi": -0.5})
    )
    sl = s.slip
    assert sl.definition == "geometrical"
    assert (sl.sigma_x, sl.sigma_y, sl.phi_gamma, sl.phi_psi) == pytest.approx(
        (0.2, 0.8, 1.6, -0.5), rel=1e-12
    )
    assert sl.phi == pytest.approx(1.1, rel=1e-12)
    # radians: α = atan 0.5, γ = asin 0.3, Rr = 0.3, εγ = 0 -> σy = 0.5, ϕγ = 1
    s = scenario_from_dict(base(slip={"alpha": math.atan(0.5), "gamma": math.asin(0.3)}))
    assert (s.slip.sigma_x, s.slip.sigma_y, s.slip.phi) == pytest.approx((0.0, 0.5, 1.0), rel=1e-12)


def test_degrees_equal_radians():
    a = scenario_from_dict(base(slip={"kappa_x": 0.1, "alpha_deg": 5.0, "gamma_deg": 2.0}))
    b = scenario_from_dict(
        base(slip={"kappa_x": 0.1, "alpha": math.radians(5.0), "gamma": math.radians(2.0)})
    )
    assert a.slip.theoretical_values == pytest.approx(b.slip.theoretical_values, rel=1e-15)
    assert a.slip.values == {"kappa_x": 0.1, "alpha_deg": 5.0, "gamma_deg": 2.0}
    c = scenario_from_dict(base(slip={"alpha_deg": -3.0}))
    assert c.slip.definition == "practical"
    assert c.slip.sigma_y == pytest.approx(math.tan(math.radians(-3.0)), rel=1e-14)


def test_theoretical_spin_forms():
    s = scenario_from_dict(base(slip={"sigma_y": 0.1, "phi": 2.0})).slip
    assert (s.phi_gamma, s.phi_psi, s.phi) == (0.0, 2.0, 2.0)
    s = scenario_from_dict(base(slip={"phi_gamma": 1.5, "phi_psi": 0.5})).slip
    assert (s.definition, s.phi_gamma, s.phi_psi, s.phi) == ("theoretical", 1.5, 0.5, 2.0)
    assert SlipSpec.theoretical(0.1, 0.2, 3.0).theoretical_values == {
        "sigma_x": 0.1,
        "sigma_y": 0.2,
        "phi_gamma": 0.0,
        "phi_psi": 3.0,
    }


@pytest.mark.parametrize(
    "slip, definition",
    [
        ({}, "theoretical"),
        ({"phi_psi": 1.0}, "theoretical"),
        ({"sigma_x": 0.1}, "theoretical"),
        ({"kappa_x": 0.1}, "practical"),
        ({"kappa_x": 0.1, "phi_gamma": 0.2}, "practical"),
        ({"alpha": 0.1, "phi_psi": 0.2}, "practical"),
        ({"gamma_deg": 1.0}, "geometrical"),
        ({"kappa_x": 0.1, "gamma": 0.01, "phi_psi": 0.2}, "geometrical"),
    ],
)
def test_definition_inferred(slip, definition):
    assert scenario_from_dict(base(slip=slip)).slip.definition == definition


def test_geometrical_slip_follows_the_tyre():
    s = scenario_from_dict(base(slip={"gamma_deg": 30.0}))
    assert s.slip.phi_gamma == pytest.approx(0.5 / 0.3)
    t = dataclasses.replace(s, tyre=s.tyre.replace(Rr=0.5))
    assert t.slip.phi_gamma == pytest.approx(0.5 / 0.5)
    assert t.tyre_spec["Rr"] == 0.5  # the stale spec was rebuilt from the tyre
    assert t.tyre_spec.get("k") == s.tyre.kx


def test_scenario_built_from_objects():
    s = Scenario(meta={"title": "x"}, tyre=table_6_1(), slip=SlipSpec.theoretical(sigma_y=0.05))
    assert s.tyre_spec["k"] == table_6_1().kx and s.solve.grid == (100, 40)
    assert scenario_from_dict(s.to_dict()) == s


# ------------------------------------------------------------------------------ errors
def _set(path, value):
    def f(d):
        *sec, key = path.split(".")
        t = d
        for s in sec:
            t = t.setdefault(s, {})
        if value is _DEL:
            t.pop(key)
        else:
            t[key] = value
        return d

    return f


_DEL = object()


def _replace_slip(slip):
    def f(d):
        d["slip"] = slip
        return d

    return f


ERRORS = [
    # (mutation, substrings that must be in the message)
    (_set("extra", {}), ["extra", "schema_version", "[tyre]"]),
    (_set("tyre.colour", "red"), ["tyre.colour", "valid keys"]),
    (_set("meta.author", "me"), ["meta.author", "title"]),
    (_set("solve.tolerance", 1e-9), ["solve.tolerance", "grid"]),
    (_set("tyre.mu", "abc"), ["tyre.mu", "'abc'", "> 0"]),
    (_set("tyre.a", True), ["tyre.a", "True", "> 0"]),
    (_set("tyre.Fz", [3000]), ["tyre.Fz", "[3000]", "> 0"]),
    (_set("tyre.mu", -1), ["tyre.mu", "-1", "> 0"]),
    (_set("tyre.mu", 0.0), ["tyre.mu", "0.0", "> 0"]),
    (_set("tyre.mu", math.nan), ["tyre.mu", "nan", "> 0"]),
    (_set("tyre.b", math.inf), ["tyre.b", "inf", "finite"]),
    (_set("tyre.C_sigma", -3.0e4), ["tyre.C_sigma", "-30000.0", "> 0"]),
    (_set("tyre.Rr", 0), ["tyre.Rr", "0", "> 0"]),
    (_set("tyre.eps_gamma", 1.0), ["tyre.eps_gamma", "1.0", "[0, 1)"]),
    (_set("tyre.shape", "square"), ["tyre.shape", "'square'", "'rectangular'", "'elliptical'"]),
    (_set("tyre.shape", _DEL), ["tyre.shape", "missing"]),
    (_set("tyre.a", _DEL), ["tyre.a", "missing", "> 0"]),
    (_set("tyre.thin", 1), ["tyre.thin", "1", "true, false"]),
    (_set("tyre.thin", True), []),  # valid on the rectangle; see the ellipse case below
    (lambda d: _set("tyre.thin", True)(_set("tyre.shape", "elliptical")(d)), ["tyre.thin", "rectangular"]),
    (_set("tyre.k", 2e7), ["tread stiffness", "tyre.k", "C_sigma", "got k, C_sigma"]),
    (_set("tyre.C_sigma", _DEL), ["tread stiffness", "got none"]),
    (lambda d: _set("tyre.kx", 2e7)(_set("tyre.C_sigma", _DEL)(d)), ["tyre.ky", "missing"]),
    (_set("tyre.Cx", 6e5), ["tyre.Cy", "missing", "both or neither"]),
    (_set("tyre.Cy", "stiff"), ["tyre.Cy", "'stiff'", "> 0"]),
    (_set("slip.definition", "exact"), ["slip.definition", "'exact'", "'theoretical'", "'geometrical'"]),
    (
        _replace_slip({"sigma_y": 0.1, "kappa_x": 0.1}),
        ["slip.kappa_x", "slip.sigma_y", "mixed", "definition"],
    ),
    (_replace_slip({"gamma": 0.1, "kappa_y": 0.1}), ["slip.kappa_y", "slip.gamma", "mixed"]),
    (_replace_slip({"definition": "theoretical", "alpha": 0.1}), ["slip.alpha", "theoretical", "sigma_x"]),
    (_replace_slip({"definition": "geometrical", "phi": 0.1}), ["slip.phi", "geometrical", "phi_psi"]),
    (_replace_slip({"phi": 1.0, "phi_gamma": 0.5}), ["slip.phi", "slip.phi_gamma", "at most one"]),
    (_replace_slip({"alpha": 0.1, "alpha_deg": 5.0}), ["slip.alpha", "slip.alpha_deg", "at most one"]),
    (_replace_slip({"kappa_y": 0.1, "alpha": 0.1}), ["slip.kappa_y", "slip.alpha", "at most one"]),
    (_replace_slip({"gamma": 0.1, "gamma_deg": 5.0}), ["slip.gamma", "slip.gamma_deg", "at most one"]),
    (_replace_slip({"alpha_deg": 90.0}), ["slip.alpha_deg", "90.0", "< 90"]),
    (_replace_slip({"gamma_deg": -95}), ["slip.gamma_deg", "-95", "< 90"]),
    (_replace_slip({"alpha": 1.6}), ["slip.alpha", "1.6", "pi/2"]),
    (_replace_slip({"kappa_x": -1.0}), ["slip.kappa_x", "-1.0", "> -1"]),
    (_replace_slip({"sigma_y": math.inf}), ["slip.sigma_y", "inf", "finite"]),
    (_replace_slip({"sigma_y": "0.1"}), ["slip.sigma_y", "'0.1'", "not a number"]),
    (_replace_slip({"phi": False}), ["slip.phi", "False", "not a number"]),
    (_replace_slip({"spin": 1.0}), ["slip.spin", "valid keys"]),
    (_replace_slip([0.1, 0.2]), ["slip", "not a table"]),
    (_set("solve.theory", "kalker"), ["solve.theory", "'kalker'", "'classic'", "'exact'"]),
    (_set("solve.method", "fast"), ["solve.method", "'fast'", "'closed_form'"]),
    (_set("solve.grid", [1, 40]), ["solve.grid", "n_xi", "1", ">= 2"]),
    (_set("solve.grid", [100, 0]), ["solve.grid", "n_eta", ">= 1"]),
    (_set("solve.grid", [100.0, 40]), ["solve.grid", "100.0", "integer"]),
    (_set("solve.grid", [100, True]), ["solve.grid", "True", "integer"]),
    (_set("solve.grid", [100]), ["solve.grid", "[100]", "two entries"]),
    (_set("solve.grid", "100x40"), ["solve.grid", "'100x40'", "[n_xi, n_eta]"]),
    (_set("solve.grid", [5000, 5000]), ["solve.grid", "at most", "4000000"]),
    (_set("schema_version", 2), ["schema_version", "2", "supported version: 1"]),
    (_set("schema_version", "1"), ["schema_version", "'1'", "supported version: 1"]),
    (_set("schema_version", True), ["schema_version", "True", "supported version: 1"]),
    (_set("schema_version", _DEL), ["schema_version", "missing", "1"]),
    (_set("meta.title", 3), ["meta.title", "3", "string"]),
    (_set("meta", "hello"), ["meta", "'hello'", "table"]),
    (_set("tyre", _DEL), ["tyre", "missing"]),
    (_set("tyre", 3.0), ["tyre", "3.0", "table"]),
]


@pytest.mark.parametrize("mutate, expected", ERRORS, ids=[f"e{i}" for i in range(len(ERRORS))])
def test_errors_name_key_value_and_range(mutate, expected):
    d = mutate(base())
    if not expected:
        scenario_from_dict(d)
        return
    with pytest.raises(ValueError) as ei:
        scenario_from_dict(d)
    msg = str(ei.value)
    assert "\n" not in msg
    for part in expected:
        if part == "mixed":
            assert "mix" in msg
        else:
            assert part in msg, f"{part!r} not in {msg!r}"


def test_out_of_range_slip_values_from_conversions():
    # κx <= −1 is caught by the schema before the conversion (σ = κ/(1 + κx) (1.10) is singular)
    with pytest.raises(ValueError, match=r"slip\.kappa_x = -2"):
        scenario_from_dict(base(slip={"definition": "geometrical", "kappa_x": -2}))
    with pytest.raises(ValueError, match=r"slip\.gamma = -1\.5708"):
        scenario_from_dict(base(slip={"gamma": -1.5708}))


# ------------------------------------------------------------------------------ file errors
def _write(tmp_path, name, text):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize(
    "name, content, expected",
    [
        ("bad.toml", "schema_version = 1\n[tyre\na = 1\n", ["bad.toml", "malformed TOML"]),
        ("bad.toml", "schema_version = 1\nschema_version = 1\n", ["bad.toml", "malformed TOML"]),
        ("bad.json", '{"schema_version": 1,', ["bad.json", "malformed JSON"]),
        ("list.json", "[1, 2]", ["list.json", "JSON object"]),
        ("binary.toml", b"schema_version = 1\n# \xff\xfe\n", ["binary.toml", "UTF-8"]),
        ("scn.yaml", "schema_version: 1", ["scn.yaml", "'.yaml'", ".toml, .json"]),
        ("noext", "x", ["noext", "no suffix"]),
        (
            "big.toml",
            "schema_version = 1\n#" + "x" * MAX_FILE_BYTES + "\n",
            ["big.toml", "too large", "1 MB"],
        ),
        (
            "range.toml",
            'schema_version = 1\n[tyre]\nshape = "rectangular"\n'
            "a = 0.075\nb = 0.05\nFz = 3000\nmu = -0.5\nk = 2e7\n",
            ["range.toml", "tyre.mu", "-0.5", "> 0"],
        ),
        ("version.json", '{"schema_version": 7, "tyre": {}}', ["version.json", "schema_version", "7", "1"]),
    ],
)
def test_file_errors_are_one_clear_line(tmp_path, name, content, expected):
    p = _write(tmp_path, name, content)
    with pytest.raises(ValueError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert "\n" not in msg
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.toml: cannot read scenario file"):
        load_scenario(tmp_path / "nope.toml")
    d = tmp_path / "dir.json"
    d.mkdir()
    with pytest.raises(ValueError, match=r"dir\.json: cannot read scenario file"):
        load_scenario(d)


def test_file_at_the_size_limit_is_read(tmp_path):
    text = dumps_scenario(default_scenario(), "toml")
    text += "#" + "x" * (MAX_FILE_BYTES - len(text.encode()) - 2) + "\n"
    assert len(text.encode()) == MAX_FILE_BYTES
    assert load_scenario(_write(tmp_path, "limit.toml", text)) == default_scenario()


def test_bad_sources():
    with pytest.raises(TypeError):
        load_scenario(42)
    with pytest.raises(ValueError, match="table"):
        scenario_from_dict([1, 2])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"\.txt"):
        save_scenario(default_scenario(), "scenario.txt")


# ------------------------------------------------------------------------------ overrides
@pytest.mark.parametrize(
    "text, expected",
    [
        ("tyre.mu=0.8", ("tyre", "mu", 0.8)),
        (" slip.sigma_y = -0.2 ", ("slip", "sigma_y", -0.2)),
        ("tyre.Fz=3000", ("tyre", "Fz", 3000)),
        ("tyre.mu=inf", ("tyre", "mu", math.inf)),
        ("tyre.C_sigma=3e4", ("tyre", "C_sigma", 3e4)),
        ("tyre.thin=true", ("tyre", "thin", True)),
        ("tyre.shape=elliptical", ("tyre", "shape", "elliptical")),
        ('tyre.shape="elliptical"', ("tyre", "shape", "elliptical")),
        ("meta.title=Hello, world = 1", ("meta", "title", "Hello, world = 1")),
        ("solve.grid=[200, 80]", ("solve", "grid", [200, 80])),
        ("meta.note=", ("meta", "note", "")),
    ],
)
def test_parse_override(text, expected):
    assert parse_override(text) == expected


@pytest.mark.parametrize(
    "text, part",
    [("tyre.mu", "section.key=value"), ("mu=1", "section.key=value"), ("foo.bar=1", "unknown section 'foo'")],
)
def test_parse_override_errors(text, part):
    with pytest.raises(ValueError, match=part.replace(".", r"\.")):
        parse_override(text)


def test_overrides_apply_and_revalidate():
    s = default_scenario()
    t = s.with_overrides(["tyre.mu=0.5", "slip.sigma_y=0.2", "solve.grid=[50, 10]", "meta.title=Changed"])
    assert t.tyre.mu == 0.5 and t.slip.sigma_y == 0.2 and t.solve.grid == (50, 10) and t.title == "Changed"
    assert t.tyre.sigma_cr == pytest.approx(0.15)
    assert s == default_scenario()  # the original is untouched
    assert s.with_overrides([]) == s
    with pytest.raises(ValueError, match=r"tyre\.mu = -1 is out of range; valid range: > 0"):
        s.with_overrides(["tyre.mu=-1"])
    with pytest.raises(ValueError, match=r"tyre\.mu = 'fast'"):
        s.with_overrides(["tyre.mu=fast"])
    with pytest.raises(ValueError, match=r"tyre\.colour is not a known key"):
        s.with_overrides(["tyre.colour=1"])
    with pytest.raises(ValueError, match=r"solve\.theory = 'kalker'"):
        s.with_overrides(["solve.theory=kalker"])
    with pytest.raises(ValueError, match="unknown section"):
        s.with_overrides([("wheel", "mu", 1.0)])


def test_override_stiffness_form_replaces_the_others():
    s = default_scenario()
    t = s.with_overrides(["tyre.k=2e7"])
    assert "C_sigma" not in t.tyre_spec and t.tyre.kx == t.tyre.ky == 2e7
    u = s.with_overrides(["tyre.kx=3e7"])
    assert u.tyre.kx == 3e7 and u.tyre.ky == s.tyre.ky
    assert {"kx", "ky"} <= set(u.tyre_spec) and "C_sigma" not in u.tyre_spec
    v = u.with_overrides(["tyre.C_sigma=2e4"])
    assert set(v.tyre_spec) & {"k", "kx", "ky", "C_sigma"} == {"C_sigma"}
    assert v.tyre.C_sigma == pytest.approx(2e4)
    w = s.with_overrides(["tyre.Cx=6e5", "tyre.Cy=2.4e5"])
    assert (w.tyre.Cx, w.tyre.Cy) == (6e5, 2.4e5)
    assert w.with_tyre(Cy=1e5).tyre.Cx == 6e5


def test_override_slip_keys():
    s = default_scenario()
    with pytest.raises(ValueError, match=r"slip\.alpha_deg is not a theoretical slip.*slip\.definition"):
        s.with_overrides(["slip.alpha_deg=3"])
    p = s.with_overrides(["slip.alpha_deg=3", "slip.definition=practical"])
    assert p.slip.definition == "practical" and p.slip.values == {"alpha_deg": 3.0, "phi": 0.0}
    assert p.slip.sigma_y == pytest.approx(math.tan(math.radians(3.0)))
    q = p.with_overrides(["slip.alpha=0.1"])
    assert q.slip.values == {"alpha": 0.1, "phi": 0.0}
    r = s.with_overrides(["slip.phi_gamma=1.0"])
    assert "phi" not in r.slip.values and r.slip.phi == 1.0
    assert r.with_overrides(["slip.phi=2"]).slip.values == {"sigma_x": 0.0, "sigma_y": 0.1, "phi": 2.0}


def test_replace_and_with_slip():
    s = default_scenario()
    t = s.replace_slip(sigma_x=0.05)
    assert (t.slip.sigma_x, t.slip.sigma_y, t.slip.phi) == (0.05, 0.1, 0.0)
    assert t.slip.definition == "theoretical"
    g = s.with_slip("geometrical", kappa_x=0.25, gamma_deg=30.0)
    assert g.slip.sigma_x == pytest.approx(0.2) and g.slip.phi_gamma == pytest.approx(0.5 / 0.3)
    h = g.replace_slip(sigma_y=0.3)  # the resolved values are kept, spin split too
    assert (h.slip.sigma_x, h.slip.sigma_y) == pytest.approx((0.2, 0.3))
    assert h.slip.phi_gamma == pytest.approx(g.slip.phi_gamma)
    assert s.replace_slip(phi=1.0).slip.values == {"sigma_x": 0.0, "sigma_y": 0.1, "phi": 1.0}
    with pytest.raises(ValueError, match=r"slip\.kappa_x"):
        s.replace_slip(kappa_x=0.1)
    assert s.with_solve(method="numerical").solve.method == "numerical"
    assert s.with_meta(title="T").title == "T"


def test_tyre_params_from_scenario_match_create():
    s = scenario_from_dict(
        base(tyre={**{k: v for k, v in TYRE.items() if k != "C_sigma"}, "kx": 3e7, "ky": 2e7})
    )
    assert s.tyre == TyreParams.create(
        shape="rectangular", a=0.075, b=0.05, Fz=3000.0, mu=1.0, kx=3e7, ky=2e7
    )
