"""Pressure and friction laws (patchviz.core.laws): registry and specs, the compiled faces, the
reductions to the book's laws, mass balance, the closed forms beyond the book, non-concave
pressure, bad input, scenario round trips, and a toy law registered from this file only."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from patchviz import api, cli
from patchviz.core import closed, laws, table_6_1
from patchviz.core.exact import solve_exact_numerical, solve_exact_traced, solve_exact_transient
from patchviz.core.grid import make_grid
from patchviz.core.laws import Asymmetric, Bimodal, Power, StaticKinetic, Table, Uniform, Velocity
from patchviz.core.laws.friction.compiled import COULOMB, return_map
from patchviz.core.laws.pressure.base import PressureLaw
from patchviz.core.laws.pressure.compiled import qz_at
from patchviz.core.laws.spec import LawSpec, Param
from patchviz.core.steady import solve_numerical
from patchviz.core.transient import TransientInput, make_transient_grid, solve_transient
from patchviz.scenario import dumps_scenario, load_scenario, loads_scenario, scenario_from_dict

RECT = table_6_1("rectangular")
ELL = table_6_1("elliptical")
THIN = table_6_1("rectangular", thin=True)
MUFZ = RECT.mu * RECT.Fz
TYRE = {"shape": "rectangular", "a": 0.075, "b": 0.05, "Fz": 3000.0, "C_sigma": 3.0e4}
PRESSURES = [laws.Parabolic(), Uniform(), Power(2.5), Power(0.5), Asymmetric(0.15), Bimodal(0.2),
             Table(s=(0.0, 0.3, 0.6, 1.0), q=(0.0, 2.0, 1.5, 0.0))]  # fmt: skip


def scn(tyre=None, slip=None, **sections):
    d = {"schema_version": 1, "tyre": dict(TYRE, **(tyre or {})), "slip": slip or {"sigma_y": 0.1}}
    if "mu" not in d["tyre"] and "friction" not in d["tyre"]:
        d["tyre"]["mu"] = 1.0
    d.update(sections)
    return d


# ============================================================================ registry and specs
def test_every_law_is_listed_with_a_complete_spec():
    listed = laws.list_laws()
    assert set(listed["pressure"]) >= {"parabolic", "uniform", "power", "asymmetric", "bimodal", "table"}
    assert set(listed["friction"]) >= {"coulomb", "static_kinetic", "velocity"}
    for fam, specs in listed.items():
        for name, spec in specs.items():
            assert spec.name == name and spec.family == fam and spec.description
            for p in spec.params:
                d = p.to_dict()
                assert d["name"] and d["label"] and d["valid"]
                if p.kind == "float":
                    assert p.check(p.default) == float(p.default)  # the default is valid
                    assert p.step > 0.0
    assert laws.list_laws("friction").keys() == {"friction"}


def test_param_check_names_key_value_and_range():
    p = laws.Power.SPEC.param("n")
    with pytest.raises(ValueError, match=r"tyre\.pressure\.n = -1.*valid range: \(0, 20\]"):
        p.check(-1, prefix="tyre.pressure.")
    with pytest.raises(ValueError, match="is not a number"):
        p.check("x", prefix="tyre.pressure.")


# ============================================================================ mass balance
@settings(max_examples=25, deadline=None)
@given(
    law=st.sampled_from(range(len(PRESSURES))),
    shape=st.sampled_from(["rectangular", "elliptical", "thin"]),
    n_xi=st.integers(4, 60),
    n_eta=st.integers(1, 12),
    Fz=st.floats(100.0, 8000.0),
)
def test_pressure_carries_Fz_on_every_grid(law, shape, n_xi, n_eta, Fz):
    thin = shape == "thin"
    p = table_6_1("rectangular" if thin else shape, thin=thin, Fz=Fz, pressure=PRESSURES[law])
    g = make_grid(p, n_xi, n_eta)
    w = np.ones(g.shape)
    w[:, 0] = w[:, -1] = 0.5
    discrete = float((g.qz_march * w * g.h[:, None] * g.width[:, None]).sum())
    assert discrete == pytest.approx(Fz, rel=1e-12)
    assert np.all(g.qz_march >= 0.0) and np.all(np.isfinite(g.qz_march))
    # the law itself integrates to Fz (fine quadrature of qz, independent of the grid's scaling)
    eta = np.array([0.0]) if thin else np.linspace(-p.b, p.b, 801)[1:-1:2]
    widths = np.full(eta.shape, 2.0 * p.b) if thin else np.full(eta.shape, 2.0 * p.b / eta.size)
    xiT = 2.0 * laws.pressure.leading_edge(p, eta)
    s = np.linspace(0.0, 1.0, 2001)
    q = p.pressure.qz(p, xiT[:, None] * s[None, :], eta[:, None])
    total = (np.trapezoid(q, s, axis=1) * xiT * widths).sum()
    assert total == pytest.approx(Fz, rel=2e-3 if shape == "elliptical" else 1e-4)


@pytest.mark.parametrize("law", PRESSURES, ids=lambda law: law.name)
@pytest.mark.parametrize("shape", ["rectangular", "elliptical"])
def test_compiled_pressure_equals_python_face(law, shape):
    p = table_6_1(shape, pressure=law)
    kind, pp = law.compiled(p)
    rng = np.random.default_rng(3)
    x = rng.uniform(-p.a, p.a, 300)
    y = rng.uniform(-p.b, p.b, 300)
    from patchviz.core.pressure import leading_edge

    xl = leading_edge(p, y)
    ok = np.abs(x) <= xl
    ref = law.qz(p, xl - x, y)
    got = np.array([qz_at(kind, pp, xi, yi, p.a, p.b, shape == "rectangular") for xi, yi in zip(x, y)])
    np.testing.assert_allclose(got[ok], ref[ok], rtol=1e-11, atol=1e-9 * law.peak(p))


# ============================================================================ reductions
@pytest.mark.parametrize("params", [RECT, ELL, THIN], ids=["rect", "ellipse", "thin"])
def test_power_one_is_the_parabola(params):
    p = params.replace(pressure=Power(1.0))
    sy = np.linspace(-0.5, 0.5, 11)
    a = solve_numerical(params, 0.05, sy, 1.5, n_xi=40, n_eta=8, fields=False)
    b = solve_numerical(p, 0.05, sy, 1.5, n_xi=40, n_eta=8, fields=False)
    for k in ("Fx", "Fy", "Mz"):
        assert np.abs(getattr(a, k) - getattr(b, k)).max() < 1e-12 * MUFZ * (params.a if k == "Mz" else 1.0)


@pytest.mark.parametrize(
    "law",
    [StaticKinetic(1.0, 1.0), Velocity(1.0, 0.6, math.inf, 1.0), Velocity(1.0, 1.0, 2.0, 1.5)],
    ids=["mus=muk", "vS=inf", "velocity mus=muk"],
)
def test_friction_laws_reduce_to_coulomb(law):
    p = RECT.replace(friction=law)
    assert p.mu == 1.0
    sy = np.linspace(-0.6, 0.6, 13)
    a = solve_numerical(RECT, 0.05, sy, 2.0, n_xi=40, n_eta=6, fields=False)
    b = solve_numerical(p, 0.05, sy, 2.0, n_xi=40, n_eta=6, fields=False, Vr=7.0)
    for k in ("Fx", "Fy", "Mz"):
        assert np.abs(getattr(a, k) - getattr(b, k)).max() <= 1e-12 * MUFZ
    prog = TransientInput.step(0.05, 0.1, 2.0)
    comp = table_6_1(compliant=True)
    ta = solve_transient(comp, prog, 0.3, n_xi=30, n_eta=4, store="none")
    tb = solve_transient(comp.replace(friction=law), prog, 0.3, n_xi=30, n_eta=4, store="none", Vr=7.0)
    assert np.abs(ta.Fy - tb.Fy).max() <= 1e-9 * MUFZ
    ea = solve_exact_numerical(RECT, 0.05, 0.1, 1.0, 0.5, n_xi=20, n_eta=6)
    eb = solve_exact_numerical(p, 0.05, 0.1, 1.0, 0.5, n_xi=20, n_eta=6, Vr=7.0)
    assert abs(float(ea.Fy) - float(eb.Fy)) <= 1e-12 * MUFZ


def test_static_and_velocity_kernels_match_coulomb_kernel():
    """return_map's Coulomb kind (used by the exact theory and the non-inline paths) equals the
    static/kinetic kind with mu_s = mu_k, bitwise."""
    tr = np.random.default_rng(1).normal(size=(200, 2)) * 1e-3
    for tx, ty in tr:
        c = return_map(COULOMB, np.array([0.8]), tx, ty, 3e4, 2.6e7, 2.6e7, 1e-3, 1e-6, False, True)
        s = return_map(1, np.array([0.8, 0.8]), tx, ty, 3e4, 2.6e7, 2.6e7, 1e-3, 1e-6, True, True)
        assert c == s


# ============================================================================ bound and speed
@settings(max_examples=20, deadline=None)
@given(
    mus=st.floats(0.3, 2.0),
    ratio=st.floats(0.2, 1.0),
    sy=st.floats(-1.5, 1.5),
    sx=st.floats(-0.8, 0.8),
    vS=st.floats(0.05, 50.0),
    Vr=st.floats(0.5, 60.0),
)
def test_tangential_force_bounded_by_mu_s_Fz(mus, ratio, sy, sx, vS, Vr):
    for law in (StaticKinetic(mus, mus * ratio), Velocity(mus, mus * ratio, vS, 1.0)):
        r = solve_numerical(RECT.replace(friction=law), sx, sy, 0.0, n_xi=30, n_eta=4, fields=False, Vr=Vr)
        assert float(r.Ft) <= mus * RECT.Fz * (1.0 + 1e-12)
        assert float(r.Ft) >= 0.0


def test_velocity_law_force_depends_on_speed():
    law = Velocity(1.0, 0.6, 2.0, 1.0)
    p = RECT.replace(friction=law)
    sy = 0.25
    F = [
        float(solve_numerical(p, 0.0, sy, 0.0, n_xi=100, n_eta=4, fields=False, Vr=v).Fy) for v in (1, 5, 25)
    ]
    assert F[0] > F[1] > F[2]
    # full sliding at speed w = Vr*sigma: the force tends to mu(w) Fz
    big = float(solve_numerical(p, 0.0, 3.0, 0.0, n_xi=200, n_eta=2, fields=False, Vr=10.0).Fy)
    mu_w = float(law.mu_at(10.0 * 3.0))
    assert big == pytest.approx(mu_w * RECT.Fz, rel=2e-2)


def test_velocity_tangent_is_exact_for_the_compliant_newton():
    """The return-mapping tangent of the velocity law (the Newton of (4.45)-(4.49)) against
    central differences."""
    p = np.array([1.0, 0.6, 2.0, 1.3, 8.0])
    k, q, h = 2.6e7, 4e4, 1.5e-3
    for tx, ty in ((2.5e-3, 1e-3), (-1.8e-3, 2.2e-3)):
        r = return_map(2, p, tx, ty, q, k, k, h, 0.0, True, True)
        assert r[3]
        T = np.array(r[4:]).reshape(2, 2)
        eps = 1e-10
        num = np.empty((2, 2))
        for j, (dx, dy) in enumerate(((eps, 0.0), (0.0, eps))):
            up = return_map(2, p, tx + dx, ty + dy, q, k, k, h, 0.0, True, False)
            dn = return_map(2, p, tx - dx, ty - dy, q, k, k, h, 0.0, True, False)
            num[:, j] = [(up[0] - dn[0]) / (2 * eps), (up[1] - dn[1]) / (2 * eps)]
        np.testing.assert_allclose(T, num, rtol=1e-5, atol=1e-7)


# ============================================================================ closed forms beyond the book
def _order(errs, ns):
    return -np.polyfit(np.log(ns), np.log(errs), 1)[0]


@pytest.mark.parametrize("sy", [0.02, 0.1, 0.3])
def test_uniform_closed_form_against_solver(sy):
    p = RECT.replace(pressure=Uniform())
    ex = closed.closed_form(p, 0.0, sy, 0.0)
    assert ex.model == "translational_uniform"
    ns = np.array([25, 50, 100, 200])
    eF, eM = [], []
    for n in ns:
        r = solve_numerical(p, 0.0, sy, 0.0, n_xi=int(n), n_eta=2, fields=False)
        eF.append(abs(float(r.Fy) - float(ex.Fy)) + 1e-16 * MUFZ)
        eM.append(abs(float(r.Mz) - float(ex.Mz)) + 1e-16 * MUFZ * p.a)
    assert max(eF) < 1e-3 * MUFZ and max(eM) < 1e-3 * MUFZ * p.a
    if max(eM) > 1e-12 * MUFZ * p.a:
        assert _order(eM, ns) > 0.9
    if max(eF) > 1e-10 * MUFZ:
        assert _order(eF, ns) > 0.9


def test_uniform_closed_form_shape():
    p = RECT.replace(pressure=Uniform())
    su = p.mu * p.Fz / (2.0 * p.C_sigma)
    lin = closed.closed_form(p, 0.0, 0.5 * su, 0.0)
    assert float(lin.Fy) == pytest.approx(p.C_sigma * 0.5 * su, rel=1e-14)
    far = closed.closed_form(p, 0.0, 100.0 * su, 0.0)
    assert float(far.Fy) == pytest.approx(p.mu * p.Fz * (1 - 1 / 200), rel=1e-14)  # never mu Fz


@pytest.mark.parametrize("sy", [0.03, 0.12, 0.25])
def test_static_kinetic_closed_form_against_solver(sy):
    p = RECT.replace(friction=StaticKinetic(1.0, 0.7))
    ex = closed.closed_form(p, 0.0, sy, 0.0)
    assert ex.model == "translational_static_kinetic"
    ns = np.array([25, 50, 100, 200, 400])
    errs = []
    for n in ns:
        r = solve_numerical(p, 0.0, sy, 0.0, n_xi=int(n), n_eta=2, fields=False)
        errs.append(abs(float(r.Fy) - float(ex.Fy)))
    assert errs[-1] < 2e-3 * MUFZ
    assert _order(errs[1:], ns[1:]) > 0.8
    # transient route: the steady state it reaches
    tr = solve_transient(p, TransientInput.step(0.0, sy, 0.0), 4.5 * p.a, n_xi=200, n_eta=2, store="none")
    assert abs(tr.Fy[-1] - float(ex.Fy)) < 2e-3 * MUFZ


def test_static_kinetic_mu_equal_is_book_closed_form():
    p = RECT.replace(friction=StaticKinetic(1.0, 1.0))
    for sx, sy in ((0.0, 0.1), (0.05, -0.2), (0.2, 0.4)):
        a, b = closed.closed_form(p, sx, sy, 0.0), closed.translational(RECT, sx, sy)
        for k in ("Fx", "Fy", "Mz"):
            assert abs(float(getattr(a, k)) - float(getattr(b, k))) < 1e-12 * MUFZ


def test_static_kinetic_stress_drops_at_break_away():
    p = RECT.replace(friction=StaticKinetic(1.0, 0.6))
    r = solve_numerical(p, 0.0, 0.1, 0.0, n_xi=200, n_eta=2)
    row = r.fields.qy[0]
    qz = r.fields.qz[0]
    i = int(np.argmax(np.abs(row)))
    assert abs(row[i]) == pytest.approx(1.0 * qz[i], rel=2e-2)  # the peak is at mu_s qz
    assert abs(row[i + 1]) < 0.7 * qz[i + 1]  # the next node slides at mu_k qz


def test_closed_form_method_refuses_uncovered_laws_and_auto_says_so():
    d = scn({"pressure": {"law": "bimodal", "beta": 0.2}}, solve={"method": "closed_form"})
    with pytest.raises(ValueError, match="no closed form for pressure law 'bimodal'"):
        api.solve(d)
    d["solve"]["method"] = "auto"
    r = api.solve(d)
    assert r.method == "numerical"
    assert any("numerical route" in n for n in r.notes)
    assert any("Assumption 3.1.2" in n for n in r.notes)
    with pytest.raises(ValueError, match="parabolic"):
        closed.translational(RECT.replace(pressure=Power(2.0)), 0.0, 0.1)


def test_book_closed_forms_still_chosen_by_auto():
    r = api.solve(scn())
    assert r.method == "closed_form" and not r.notes


def test_ch6_models_refuse_other_laws():
    d = scn({"friction": {"law": "static_kinetic", "mu_s": 1.0, "mu_k": 0.8}},
            transient={"distance": 0.2, "models": ["scp_linear"]}, )  # fmt: skip
    d["tyre"].update(Cx=6e5, Cy=2.4e5)
    with pytest.raises(ValueError, match="Ch. 6 models are built on the book's parabolic pressure"):
        api.solve_transient(d)


# ============================================================================ non-concave pressure
def _sliding_zones(excess_row):
    s = excess_row > 0.0
    return int(np.sum(s[1:] & ~s[:-1]) + s[0])


def test_bimodal_pressure_splits_the_sliding_zone():
    sy = 0.12
    par = solve_numerical(RECT, 0.0, sy, 0.0, n_xi=200, n_eta=2)
    bim = solve_numerical(RECT.replace(pressure=Bimodal(0.15)), 0.0, sy, 0.0, n_xi=200, n_eta=2)
    adh_p = par.fields.adhesion[0]
    adh_b = bim.fields.adhesion[0]
    assert _sliding_zones(~adh_p) == 1
    assert _sliding_zones(~adh_b) >= 2
    kinds = [e.kind for e in bim.edges]
    assert kinds.count("adhesion") >= 1  # re-adhesion without spin


# ============================================================================ asymmetric pressure
def test_asymmetric_centre_of_pressure_and_My():
    law = Asymmetric(0.1)
    p = RECT.replace(pressure=law)
    assert law.centre_of_pressure(p) == pytest.approx(0.1 * p.a, rel=1e-12)
    r = api.solve(scn({"pressure": {"law": "asymmetric", "shift": 0.1}}))
    assert r.My == pytest.approx(p.Fz * 0.1 * p.a, rel=1e-12)
    assert r.to_dict()["My"] == pytest.approx(r.My)
    pe = ELL.replace(pressure=law)
    # centre of pressure from the node pressures of a fine grid
    g = make_grid(pe, 400, 80)
    w = np.ones(g.shape)
    w[:, 0] = w[:, -1] = 0.5
    wts = w * g.h[:, None] * g.width[:, None]
    xp = float((g.qz_march * g.x * wts).sum() / (g.qz_march * wts).sum())
    assert law.centre_of_pressure(pe) == pytest.approx(xp, rel=1e-3)


# ============================================================================ table pressure
def test_table_file_is_resolved_relative_to_the_scenario(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "p.csv").write_text("s, q\n0, 0\n0.25, 1.8\n0.5, 1.2\n0.75, 1.8\n1, 0\n")
    d = scn({"pressure": {"law": "table", "file": "p.csv"}})
    f = tmp_path / "sub" / "s.json"
    f.write_text(json.dumps(d))
    s = load_scenario(f)
    assert s.tyre.pressure.s == (0.0, 0.25, 0.5, 0.75, 1.0)
    assert not s.tyre.pressure.concave
    assert s.to_dict()["tyre"]["pressure"] == {"law": "table", "file": "p.csv"}
    r = api.solve(s)
    assert any("Assumption 3.1.2" in n for n in r.notes)
    # over xi and eta
    (tmp_path / "sub" / "p2.csv").write_text("s\\v, -1, 0, 1\n0, 0, 0, 0\n0.5, 1, 2, 1\n1, 0, 0, 0\n")
    d2 = scn({"pressure": {"law": "table", "file": "p2.csv"}})
    f2 = tmp_path / "sub" / "s2.json"
    f2.write_text(json.dumps(d2))
    s2 = load_scenario(f2)
    g = make_grid(s2.tyre, 20, 10)
    assert g.qz_march[5].max() > g.qz_march[0].max()  # the middle rows carry more


@pytest.mark.parametrize(
    "content, parts",
    [
        ("0, 0\n0.5, -1\n1, 0\n", ["tyre.pressure.file", ">= 0"]),
        ("0, 0\n0.5, nan\n1, 0\n", ["tyre.pressure.file", "finite"]),
        ("0, 0\n0.5, 1\n0.9, 0\n", ["tyre.pressure.file", "from 0 to 1"]),
        ("0, 0\n0.5, x\n1, 0\n", ["tyre.pressure.file", "numbers only"]),
    ],
)
def test_bad_tables(tmp_path, content, parts):
    (tmp_path / "p.csv").write_text(content)
    f = tmp_path / "s.json"
    f.write_text(json.dumps(scn({"pressure": {"law": "table", "file": "p.csv"}})))
    with pytest.raises(ValueError) as e:
        load_scenario(f)
    for part in parts:
        assert part in str(e.value)


def test_table_file_missing_and_too_large(tmp_path):
    f = tmp_path / "s.json"
    f.write_text(json.dumps(scn({"pressure": {"law": "table", "file": "none.csv"}})))
    with pytest.raises(ValueError, match="tyre.pressure.file = 'none.csv'"):
        load_scenario(f)
    (tmp_path / "big.csv").write_text("0, 0\n" + "0.5, 1\n" * 200_000)
    f.write_text(json.dumps(scn({"pressure": {"law": "table", "file": "big.csv"}})))
    with pytest.raises(ValueError, match="at most 1000000 bytes"):
        load_scenario(f)


# ============================================================================ scenario keys, errors, CLI
@pytest.mark.parametrize(
    "tyre, slip, parts",
    [
        ({"pressure": {"law": "power", "n": -1.0}}, None, ["tyre.pressure.n = -1", "valid range"]),
        (
            {"pressure": {"law": "asymmetric", "shift": 0.3}},
            None,
            ["tyre.pressure.shift = 0.3", "[-0.2, 0.2]"],
        ),
        ({"pressure": {"law": "bimodal", "beta": 1.5}}, None, ["tyre.pressure.beta", "(0, 1)"]),
        ({"pressure": {"law": "oval"}}, None, ["tyre.pressure.law = 'oval'", "parabolic"]),
        ({"pressure": {"law": "power", "m": 2}}, None, ["tyre.pressure.m", "valid keys"]),
        (
            {"mu": None, "friction": {"law": "static_kinetic", "mu_s": 0.8, "mu_k": 0.9}},
            None,
            ["tyre.friction.mu_k = 0.9", "mu_s = 0.8"],
        ),
        (
            {"mu": 1.0, "friction": {"law": "coulomb", "mu": 0.9}},
            None,
            ["tyre.mu", "[tyre.friction]", "not both"],
        ),
        (None, {"sigma_y": 0.1, "Vr": 0.0}, ["slip.Vr = 0", "> 0"]),
        (None, {"sigma_y": 0.1, "Vr": -3}, ["slip.Vr = -3", "> 0"]),
        ({"mu": None, "friction": {"law": "velocity", "v_S": 0}}, None, ["tyre.friction.v_S = 0", "> 0"]),
    ],
)
def test_bad_law_input_is_one_line_naming_key_and_range(tyre, slip, parts, tmp_path, capsys):
    d = scn(tyre, slip)
    if d["tyre"].get("mu", 1) is None:
        del d["tyre"]["mu"]
    with pytest.raises(ValueError) as e:
        scenario_from_dict(d)
    msg = str(e.value)
    assert "\n" not in msg
    for p in parts:
        assert p in msg
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    rc = cli.main(["solve", str(f)])
    out, err = capsys.readouterr()
    assert rc == 2 and len(err.strip().splitlines()) == 1


def _law_scenarios():
    return [
        scn({"pressure": {"law": "power", "n": 2.0}, "friction": {"law": "velocity", "mu_s": 1.1, "mu_k": 0.7,
                                                                   "v_S": 4.0, "delta": 1.2}},
            {"sigma_y": 0.1, "Vr": 12.5}),
        scn({"pressure": {"law": "table", "xi": [0.0, 0.4, 1.0], "qz": [0.0, 1.0, 0.0]},
             "friction": {"law": "velocity", "mu_s": 1.0, "mu_k": 0.7, "v_S": math.inf, "delta": 1.0}}),
        scn({"pressure": {"law": "asymmetric", "shift": -0.05}}, transient={"distance": 0.2,
            "input": {"t": [0.0, 0.01, 0.02], "sigma_y": [0.0, 0.1, 0.1]}}),
    ]  # fmt: skip


@pytest.mark.parametrize("i", range(3))
def test_scenarios_carry_the_laws_round_trip_exact(i):
    for d in _law_scenarios()[i : i + 1]:
        d["tyre"].pop("mu", None) if "friction" in d["tyre"] else None
        s = scenario_from_dict(d)
        assert scenario_from_dict(s.to_dict()) == s
        for fmt in ("toml", "json"):
            back = loads_scenario(dumps_scenario(s, fmt), fmt)
            assert back == s and back.to_dict() == s.to_dict()
        assert s.to_dict()["tyre"] == d["tyre"]


def test_derived_tyre_table_carries_laws():
    from patchviz.scenario import Scenario, SlipSpec

    t = table_6_1(pressure=Bimodal(0.3), friction=StaticKinetic(1.2, 0.9))
    s = Scenario(meta={}, tyre=t, slip=SlipSpec.theoretical(0.0, 0.1))
    assert s.tyre_spec["pressure"] == {"law": "bimodal", "beta": 0.3} and "mu" not in s.tyre_spec
    assert scenario_from_dict(s.to_dict()).tyre == t


def test_overriding_mu_replaces_the_friction_table():
    d = scn({"friction": {"law": "static_kinetic", "mu_s": 1.0, "mu_k": 0.8}})
    s = scenario_from_dict(d).with_tyre(mu=0.7)
    assert s.tyre.friction.name == "coulomb" and s.tyre.mu == 0.7


# ============================================================================ time, transients with laws
def test_transient_input_in_time_uses_Vr():
    d = scn({}, {"sigma_y": 0.0, "Vr": 5.0},
            transient={"distance": 0.3,
                       "input": {"t": [0.0, 0.02, 0.06], "sigma_y": [0.0, 0.1, 0.1]}})  # fmt: skip
    s = scenario_from_dict(d)
    knots, _, sy, _ = s.transient_program()
    np.testing.assert_allclose(knots, [0.0, 0.1, 0.3])
    run = api.solve_transient(s)
    np.testing.assert_allclose(run.t, run.s / 5.0)
    assert run.to_dict()["Vr"] == 5.0


@pytest.mark.parametrize(
    "tyre",
    [RECT.replace(friction=StaticKinetic(1.0, 0.7)), RECT.replace(friction=Velocity(1.0, 0.7, 2.0, 1.0)),
     ELL.replace(pressure=Bimodal(0.2)), table_6_1(compliant=True, friction=Velocity(1.0, 0.7, 2.0, 1.0),
                                                   pressure=Power(2.0))],
    ids=["static_kinetic", "velocity", "bimodal-ellipse", "compliant-velocity-power"],
)  # fmt: skip
def test_transient_with_any_law_reaches_its_own_steady_state(tyre):
    sl = (0.05, 0.12, 1.0)
    g = make_transient_grid(tyre, 40, 6)
    r = solve_transient(tyre, TransientInput.step(*sl), 40 * tyre.a, grid=g, store=[0.0, 40 * tyre.a], Vr=8.0)
    st_ = solve_numerical(tyre.replace(Cx=None, Cy=None), *sl, grid=g.steady_view(), fields=False, Vr=8.0)
    if tyre.shape == "rectangular":
        assert abs(r.Fy[-1] - float(st_.Fy)) < 1e-8 * MUFZ
        assert abs(r.Mz[-1] - float(st_.Mz)) < 1e-8 * MUFZ * tyre.a
    else:  # the ellipse's partial cells: the transient quadrature differs at O(h)
        assert abs(r.Fy[-1] - float(st_.Fy)) < 2e-2 * MUFZ
    assert np.all(np.isfinite(r.excess))
    ux, uy, vs, ex = r.step_fields(r.stored_steps[-1])
    assert np.array_equal(ex, r.excess[-1])


def test_exact_transient_with_a_law_reaches_its_steady_state():
    """The per-node routes step alike (one step per cell along the same trajectory), so the
    transient ends on the steady state; the marches along the circles sample the arcs
    differently (steps of H from the entry, or spread evenly), and with the stress drop of
    the static/kinetic law their difference is of the order of the discretisation error:
    1.6e-3 μFz at 20 × 6, 5e-4 at 40 × 12, 9e-5 at 80 × 24 (measured)."""
    p = RECT.replace(friction=StaticKinetic(1.0, 0.7), pressure=Uniform())
    st_ = solve_exact_traced(p, 0.05, 0.1, 0.5, 0.5, grid=make_grid(p, 20, 6), fields=False)
    tr = solve_exact_transient(
        p, [0.0], 0.05, 0.1, 0.5, 0.5, 6 * p.a, n_out=4, n_xi=20, n_eta=6, fields=False, route="traced"
    )
    assert abs(tr.Fy[-1] - float(st_.Fy)) < 2e-4 * MUFZ
    for n, tol in (((20, 6), 2.5e-3), ((40, 12), 1e-3)):
        st_ = solve_exact_numerical(p, 0.05, 0.1, 0.5, 0.5, grid=make_grid(p, *n), fields=False)
        tr = solve_exact_transient(
            p, [0.0], 0.05, 0.1, 0.5, 0.5, 6 * p.a, n_out=4, grid=make_grid(p, *n), fields=False
        )
        assert abs(tr.Fy[-1] - float(st_.Fy)) < tol * MUFZ, n


# ============================================================================ a toy law from this file
@dataclass(frozen=True)
class Cosine(PressureLaw):
    """qz ∝ r² cos(πu/2): a pressure law registered by this test only (no compiled kind: the
    compiled face is the sampled table)."""

    sharpness: float = 1.0
    SPEC = LawSpec("toy_cosine", "pressure", "cosine bump (test)",
                   (Param("sharpness", "exponent", "", 0.0, 5.0, 1.0, 0.1, lo_open=True),),
                   concave=True)  # fmt: skip

    def __post_init__(self) -> None:
        laws.spec.check_params(self)

    def profile(self, u, v, r):
        return np.asarray(r) ** 2 * np.cos(0.5 * np.pi * np.clip(u, -1.0, 1.0)) ** self.sharpness


@dataclass(frozen=True)
class Wet:
    """A friction law registered by this test: Coulomb's law with μ = grip·(1 − film)."""

    grip: float = 1.0
    film: float = 0.2
    SPEC = LawSpec("toy_wet", "friction", "wet road (test)",
                   (Param("grip", "dry coefficient", "", 0.0, 3.0, 1.0, 0.01, lo_open=True),
                    Param("film", "water film share", "", 0.0, 1.0, 0.2, 0.01, hi_open=True)))  # fmt: skip


class WetLaw(laws.FrictionLaw, Wet):
    def __post_init__(self) -> None:
        laws.spec.check_params(self)

    @property
    def mu_static(self) -> float:
        return self.grip * (1.0 - self.film)

    def mu_at(self, v_s):
        return np.full(np.shape(v_s), self.mu_static)

    def compiled(self, Vr):
        return COULOMB, np.array([self.mu_static])


WetLaw = dataclass(frozen=True)(WetLaw)


@pytest.fixture
def toy_laws():
    laws.register(Cosine)
    laws.register(WetLaw)
    yield
    laws.unregister("pressure", "toy_cosine")
    laws.unregister("friction", "toy_wet")


def test_toy_law_runs_everywhere(toy_laws, tmp_path):
    assert "toy_cosine" in laws.list_laws()["pressure"] and "toy_wet" in laws.list_laws()["friction"]
    spec = laws.list_laws()["pressure"]["toy_cosine"]
    assert [p.name for p in spec.params] == ["sharpness"]  # enough for a generated control
    text = (
        'schema_version = 1\n[tyre]\nshape = "rectangular"\na = 0.075\nb = 0.05\nFz = 3000.0\n'
        "C_sigma = 3.0e4\n"
        '[tyre.pressure]\nlaw = "toy_cosine"\nsharpness = 1.5\n[tyre.friction]\nlaw = "toy_wet"\ngrip = 1.2\n'
        "[slip]\nsigma_y = 0.1\n[transient]\ndistance = 0.3\n"
    )
    f = tmp_path / "toy.toml"
    f.write_text(text)
    s = load_scenario(f)
    assert s.tyre.pressure == Cosine(1.5) and s.tyre.mu == pytest.approx(1.2 * 0.8)
    r = api.solve(s)
    assert r.method == "numerical" and np.isfinite(r.Fy)
    sw = api.sweep(s, sigma_y=np.linspace(-1.0, 1.0, 9))
    assert abs(sw.Fy[-1]) <= s.tyre.mu * s.tyre.Fz * (1 + 1e-12)
    assert abs(sw.Fy[-1]) == pytest.approx(s.tyre.mu * s.tyre.Fz, rel=2e-2)
    run = api.solve_transient(s)
    assert np.isfinite(run.models["full_contact_patch"]["Fy"]).all()
    ex = api.solve(s.with_solve(theory="exact", method="numerical"))
    assert abs(float(ex.Fy) - float(r.Fy)) < 2e-2 * s.tyre.mu * s.tyre.Fz
    assert scenario_from_dict(s.to_dict()) == s
    # the explorer's control builder: a selector entry and one control per parameter, from the spec
    from patchviz.viz.controls import ExplorerState, law_controls

    by = {c.key: c for c in law_controls()}
    assert "toy_cosine" in by["pressure_law"].options and "toy_wet" in by["friction_law"].options
    sharp, grip = by["pressure.toy_cosine.sharpness"], by["friction.toy_wet.grip"]
    assert (sharp.min, sharp.max, sharp.initial, sharp.step) == (0.1, 5.0, 1.0, 0.1)  # lo is open
    st = ExplorerState.of(s.replace(transient=None))
    assert sharp.visible(st) and grip.visible(st) and sharp.get(st) == 1.5 and grip.get(st) == 1.2
    st = grip.set(sharp.set(st, 2.5), 1.5)
    assert st.scenario.tyre.pressure == Cosine(2.5) and st.scenario.tyre.mu == pytest.approx(1.5 * 0.8)
    back = by["pressure_law"].set(st, "parabolic")
    assert back.scenario.tyre.pressure.SPEC.name == "parabolic" and not sharp.visible(back)


def test_velocity_law_converges_with_the_grid():
    p = RECT.replace(friction=Velocity(1.0, 0.6, 2.0, 1.0))
    for sy in (0.1, 0.2, 0.5):
        F = [
            float(solve_numerical(p, 0.0, sy, 0.0, n_xi=n, n_eta=2, fields=False, Vr=10.0).Fy)
            for n in (400, 1600)
        ]
        assert abs(F[0] - F[1]) < 2e-3 * MUFZ


def test_readme_lists_every_law_and_parameter():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    assert "How to add a law" in text
    for specs in laws.list_laws().values():
        for name, spec in specs.items():
            assert f"`{name}`" in text, name
            for p in spec.params:
                assert f"`{p.name}`" in text, (name, p.name)


def test_exact_closed_form_holds_for_any_pressure_and_refuses_friction_laws():
    from patchviz.core.exact import solve_exact

    inf = RECT.replace(mu=math.inf)
    g = make_grid(inf, 20, 6)
    a = solve_exact(inf, 0.05, 0.1, 1.0, 0.5, grid=g, method="closed_form")
    b = solve_exact(inf.replace(pressure=Bimodal(0.3)), 0.05, 0.1, 1.0, 0.5, grid=g, method="closed_form")
    assert float(a.Fy) == float(b.Fy)  # vanishing sliding does not involve the pressure
    with pytest.raises(ValueError, match="tyre.friction.law = 'static_kinetic'"):
        solve_exact(RECT.replace(friction=StaticKinetic(1.0, 0.7)), 0.05, 0.1, 1.0, 0.5, grid=g,
                    method="closed_form")  # fmt: skip


def test_overrides_keep_a_table_file_law(tmp_path, monkeypatch):
    (tmp_path / "p.csv").write_text("0, 0\n0.3, 1\n1, 0\n")
    f = tmp_path / "s.json"
    f.write_text(json.dumps(scn({"pressure": {"law": "table", "file": "p.csv"}})))
    s = load_scenario(f)
    monkeypatch.chdir(Path(__file__).resolve().parent)  # the file is not next to the working directory
    s2 = s.with_overrides(["slip.sigma_y=0.2"]).with_slip(sigma_y=0.3)
    assert s2.tyre.pressure == s.tyre.pressure and s2.slip.sigma_y == 0.3
