"""Command line: ``patchviz fit`` and ``patchviz compare`` (real tyres), exit codes and files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from patchviz import cli
from patchviz.scenario import default_scenario, load_scenario, save_scenario, scenario_from_dict
from patchviz.tyres.fit import synthetic_data
from patchviz.tyres.measurements import format_measurements_csv

TIR = Path(__file__).parent / "data" / "passenger_205_60R15.tir"


def run(capsys, *argv):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_error_line(rc, out, err, *words):
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("patchviz: error:"), err
    for w in words:
        assert w in lines[0], lines[0]


@pytest.fixture(scope="module")
def truth():
    d = default_scenario().to_dict()
    d["load"] = {"Fz_ref": 4000.0, "mu": 1.0, "mu_slope": -0.1, "C_sigma": 6.0e4, "C_sigma_exponent": 0.8}
    return scenario_from_dict(d)


@pytest.fixture(scope="module")
def iso_csv(tmp_path_factory, truth):
    m = synthetic_data(truth, np.linspace(-10, 10, 21), loads=[3000.0, 4000.0, 5000.0], channels=("Fy",))
    p = tmp_path_factory.mktemp("csv") / "rig.csv"
    p.write_text(format_measurements_csv(m, "iso"))
    return p


def test_fit_tir_table_and_scenario_that_solve_loads(capsys, tmp_path):
    out = tmp_path / "fitted.toml"
    rc, text, err = run(capsys, "fit", TIR, "--out", out)
    assert rc == 0, err
    assert "C_sigma" in text and "MF Kya" in text and "favours the peak" in text and f"wrote {out}" in text
    scn = load_scenario(out)
    assert scn.tyre.Fz == 4000.0
    rc, text, err = run(capsys, "solve", out)
    assert rc == 0 and "Fy" in text


def test_fit_json_shape(capsys, tmp_path):
    out = tmp_path / "fitted.json"
    rc, text, err = run(capsys, "fit", TIR, "--out", out, "--json", "--weight", "slope")
    assert rc == 0, err
    d = json.loads(text)
    assert set(d) == {"params", "rms", "n_points", "scenario"}
    assert set(d["params"]) == {"C_sigma", "mu"} and d["n_points"] == 49 and d["scenario"] == str(out)
    for v in d["params"].values():
        assert set(v) == {"value", "ci95", "unit"} and v["ci95"][0] <= v["value"] <= v["ci95"][1]
    assert set(d["rms"]) == {"Fy"} and d["rms"]["Fy"]["unit"] == "N"
    assert "weight 'slope'" in err
    assert load_scenario(out).tyre.C_sigma == pytest.approx(d["params"]["C_sigma"]["value"])


def test_fit_multi_load_csv_recovers_the_laws(capsys, tmp_path, iso_csv):
    out = tmp_path / "fit.toml"
    rc, text, err = run(capsys, "fit", iso_csv, "--out", out, "--json", "--fz", "4000,3000,5000")
    assert rc == 0, err
    d = json.loads(text)
    assert set(d["params"]) == {"C_sigma", "mu", "C_sigma_exponent", "mu_slope"}
    for k, v in (("C_sigma", 6.0e4), ("mu", 1.0), ("C_sigma_exponent", 0.8), ("mu_slope", -0.1)):
        assert d["params"][k]["value"] == pytest.approx(v, rel=1e-6, abs=1e-8)
    scn = load_scenario(out)
    assert scn.load is not None and scn.load.Fz_ref == 4000.0
    assert scn.with_tyre(Fz=3000.0).tyre.C_sigma == pytest.approx(6.0e4 * 0.75**0.8, rel=1e-6)


def test_convention_flag_wins(capsys, tmp_path, iso_csv):
    out = tmp_path / "fit.toml"
    one_error_line(*run(capsys, "fit", iso_csv, "--out", out, "--convention", "book"), "opposite sign")
    assert not out.exists()


GOOD_CSV = "alpha [deg], Fz [N], Fy [N]\n1, 4000, 900\n2, 4000, 1700\n-1, 4000, -900\n"


@pytest.mark.parametrize(
    "name, content, words",
    [
        ("empty.csv", "", ["empty file"]),
        ("header.csv", "1, 2, 3\n4, 5, 6\n", ["line 1", "name [unit]"]),
        ("units.csv", "alpha, Fz [N], Fy [N]\n1, 4000, 900\n", ["has no unit"]),
        ("nan.csv", GOOD_CSV + "3, 4000, nan\n", ["line 5", "finite"]),
        ("mixed.csv", "# convention: iso\n# convention: sae\n" + GOOD_CSV, ["mixed conventions"]),
        ("big.csv", GOOD_CSV + "#" + "x" * 2_000_000 + "\n", ["file too large", "1 MB"]),
        (
            "broken.tir",
            TIR.read_text().replace("PCY1                     = 1.35", "PCY1 1.35"),
            ["line", "PCY1"],
        ),
        ("data.txt", GOOD_CSV, ["unsupported tyre data file type"]),
    ],
)
def test_bad_files_one_line_and_nothing_overwritten(capsys, tmp_path, name, content, words):
    data = tmp_path / name
    data.write_text(content)
    out = tmp_path / "fitted.toml"
    out.write_text("keep me\n")
    one_error_line(*run(capsys, "fit", data, "--out", out), name, *words)
    assert out.read_text() == "keep me\n"


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--params", "C_sigma,nope"], ["'nope' is not a fittable parameter"]),
        (["--fz", "4000,abc"], ["--fz", "'abc' is not a number"]),
        (["--fz", "9000"], ["no points at Fz = 9000 N"]),
        (["--params", "mu_slope"], ["load law", "two loads"]),
    ],
)
def test_bad_options(capsys, tmp_path, extra, words):
    data = tmp_path / "ok.csv"
    data.write_text(GOOD_CSV)
    one_error_line(*run(capsys, "fit", data, "--out", tmp_path / "f.toml", *extra), *words)
    assert not (tmp_path / "f.toml").exists()


def test_bad_out(capsys, tmp_path):
    data = tmp_path / "ok.csv"
    data.write_text(GOOD_CSV)
    one_error_line(*run(capsys, "fit", data, "--out", tmp_path / "f.txt"), "--out", ".toml, .json")
    one_error_line(
        *run(capsys, "fit", data, "--out", data.with_suffix(".toml").parent / "no" / "f.toml"), "folder"
    )


def test_compare_writes_plots_and_residuals(capsys, tmp_path, truth, iso_csv):
    scn_path = tmp_path / "truth.toml"
    save_scenario(truth.with_tyre(Fz=4000.0), scn_path)
    out = tmp_path / "cmp"
    rc, text, err = run(capsys, "compare", scn_path, iso_csv, "--out", out)
    assert rc == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["Fy_alpha.png", "Fy_alpha.svg", "residuals.csv", "residuals.md"]
    assert (out / "Fy_alpha.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = (out / "residuals.csv").read_text().splitlines()
    assert rows[0].startswith("channel") and rows[1].startswith("Fy, N, ")
    assert float(rows[1].split(",")[2]) < 1e-6  # the data came from this very tyre
    assert "| Fy |" in text
    rc, text, err = run(capsys, "compare", "default", TIR, "--out", tmp_path / "mf", "--formats", "svg")
    assert rc == 0, err
    expected = ["Fx_kappa.svg", "Fy_alpha.svg", "Mz_alpha.svg", "friction_circle.svg", "gough.svg"]
    expected += ["residuals.csv", "residuals.md"]
    assert sorted(p.name for p in (tmp_path / "mf").iterdir()) == expected


def test_compare_errors(capsys, tmp_path):
    one_error_line(*run(capsys, "compare", tmp_path / "none.toml", TIR, "--out", tmp_path / "x"), "none.toml")
    one_error_line(
        *run(capsys, "compare", "default", TIR, "--out", tmp_path / "y", "--formats", "gif"), "gif"
    )
    assert not (tmp_path / "y").exists()
