"""Carcass stiffnesses from transient data (patchviz.tyres.relaxation), relaxation lengths (6.55)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from patchviz import api, cli
from patchviz.scenario import default_scenario, load_scenario
from patchviz.tyres.relaxation import TransientData, fit_relaxation, is_transient_csv, parse_transient

BASE = default_scenario()  # Table 6.1: C_sigma = 3e4 N, a = 0.075 m


def _csv(s, F, col="Fy [N]", extra=""):
    return (
        extra
        + f"s [m], sigma_y [-], {col}\n"
        + "".join(f"{float(a)!r}, 0.01, {float(b)!r}\n" for a, b in zip(s, F))
    )


def test_exponential_build_up_gives_the_carcass_by_6_55():
    lam = 0.075 + 3.0e4 / 2.4e5  # (6.55): 0.2 m
    s = np.linspace(0.0, 1.2, 121)
    r = fit_relaxation(TransientData("x", "Fy", s, 300.0 * (1 - np.exp(-s / lam))), BASE)
    assert r.relaxation_length == pytest.approx(0.2, rel=1e-9)
    assert r.carcass == pytest.approx(2.4e5, rel=1e-6) and r.carcass_name == "Cy"
    assert r.scenario.tyre.Cy == pytest.approx(2.4e5, rel=1e-6)
    assert r.scenario.tyre.Cx == pytest.approx(2.4e5, rel=1e-6) and "rigid carcass" in r.warnings[0]
    compliant = BASE.with_tyre(Cx=6.0e5, Cy=1.0e5)
    r2 = fit_relaxation(TransientData("x", "Fy", s, 300.0 * (1 - np.exp(-s / lam))), compliant)
    assert r2.scenario.tyre.Cx == 6.0e5 and r2.warnings == ()


def test_patchviz_single_contact_point_transient_is_recovered():
    scn = BASE.with_tyre(Cx=6.0e5, Cy=2.4e5).with_slip("theoretical", sigma_y=0.01)
    scn = scn.with_overrides(["transient.distance=1.5", 'transient.models=["scp_linear"]'])
    run = api.solve_transient(scn)
    data = TransientData("scp", "Fy", run.s, run.models["scp_linear"]["Fy"])
    r = fit_relaxation(data, BASE, model="single_contact_point")
    assert r.relaxation_length == pytest.approx(3.0e4 / 2.4e5, rel=1e-6)  # (6.13): C_sigma/C'
    assert r.carcass == pytest.approx(2.4e5, rel=1e-5)


def test_noisy_data_interval_holds_the_truth():
    rng = np.random.default_rng(4)
    s = np.linspace(0.0, 1.0, 200)
    F = -250.0 * (1 - np.exp(-s / 0.1)) + rng.normal(0, 2.5, s.size)  # Fx, lambda = 0.1 m
    r = fit_relaxation(TransientData("x", "Fx", s, F), BASE)
    lo, hi = r.carcass_ci95
    assert lo <= 3.0e4 / (0.1 - 0.075) <= hi and r.carcass_name == "Cx"


def test_csv_time_speed_convention_and_errors():
    t = np.linspace(0.0, 0.1, 51)
    text = "# convention: iso\nt [s], V [m/s], Fy [kN]\n" + "".join(
        f"{float(x)!r}, 10.0, {float(-0.3 * (1 - np.exp(-10 * x / 0.2)))!r}\n" for x in t
    )
    assert is_transient_csv(text) and not is_transient_csv("alpha [deg], Fz [N], Fy [N]\n")
    d = parse_transient(text, "t.csv")
    assert d.s[-1] == pytest.approx(1.0) and d.F[-1] > 0  # iso Fy flipped to the book's
    assert fit_relaxation(d, BASE).carcass == pytest.approx(2.4e5, rel=1e-4)
    for bad, words in (
        ("s [m], Fx [N], Fy [N]\n0, 1, 1\n", "exactly one of Fx"),
        ("s [m], Fy [N]\n0, 1\n0.1, 2\n", "at least 4"),
        ("t [s], Fy [N]\n" + "".join(f"{i}, {i}\n" for i in range(5)), "speed column"),
        ("s [m], Fy [N]\n" + "".join(f"{1 - i}, {i}\n" for i in range(5)), "must increase"),
        ("s [km], Fy [N]\n0, 1\n", r"unit \[km\]"),
    ):
        with pytest.raises(ValueError, match=words):
            parse_transient(bad, "bad.csv")
    s = np.linspace(0, 0.5, 50)
    with pytest.raises(ValueError, match="not longer than the half-length"):
        fit_relaxation(TransientData("fast", "Fy", s, 100 * (1 - np.exp(-s / 0.05))), BASE)


def test_cli_fit_of_a_transient_csv(capsys, tmp_path):
    s = np.linspace(0.0, 1.2, 61)
    data = tmp_path / "step.csv"
    data.write_text(_csv(s, 300.0 * (1 - np.exp(-s / 0.2))))
    out = tmp_path / "carcass.toml"
    rc = cli.main(["fit", str(data), "--out", str(out), "--json"])
    text, err = capsys.readouterr()
    assert rc == 0, err
    d = json.loads(text)
    assert set(d) == {"params", "rms", "n_points", "scenario"} and set(d["params"]) == {"Cy", "lambda_y"}
    assert d["params"]["Cy"]["value"] == pytest.approx(2.4e5, rel=1e-6) and d["n_points"] == 61
    assert load_scenario(out).tyre.Cy == pytest.approx(2.4e5, rel=1e-6)
    rc = cli.main(["fit", str(data), "--out", str(out), "--transient-model", "single_contact_point"])
    text, err = capsys.readouterr()
    assert rc == 0 and "(6.11)" in text and load_scenario(out).tyre.Cy == pytest.approx(1.5e5, rel=1e-6)
