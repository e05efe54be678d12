"""Command line (patchviz.cli): ``patchviz solve``, ``serve``, ``--version``, exit codes."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import patchviz
from patchviz import cli
from patchviz.scenario import default_scenario, save_scenario

REQUIRED_KEYS = (
    "Fx",
    "Fy",
    "Mz",
    "Ft",
    "Ft_over_muFz",
    "trail",
    "adhesion_fraction",
    "adhesion_length",
    "sigma_cr",
    "phi_cr",
    "C_sigma",
    "method",
    "model",
    "equations",
    "scenario",
    "grid",
)
# Table 6.1 tyre, σy = 0.1 = σcr/3 (3.31): Fy = μFz(1 − (2/3)³), Mz = −μFz a θ(1 − θ)³
FY_DEFAULT = 3000.0 * (1.0 - (2.0 / 3.0) ** 3)
MZ_DEFAULT = -3000.0 * 0.075 * (1.0 / 3.0) * (2.0 / 3.0) ** 3


ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def run_json(capsys, *argv):
    rc, out, err = run(capsys, "solve", *argv, "--json")
    assert rc == 0, err
    return json.loads(out, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


def assert_one_error_line(rc, out, err, *parts):
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for p in parts:
        assert p in lines[0], f"{p!r} not in {lines[0]!r}"


def test_solve_default_json_keys_finite(capsys):
    d = run_json(capsys, "default")
    for k in REQUIRED_KEYS:
        assert k in d, k
    assert "edges" not in d and "fields" not in d
    for k, v in d.items():
        if isinstance(v, float):
            assert math.isfinite(v), k
    assert d["scenario"] == "Default: Table 6.1 tyre, pure lateral slip"
    assert d["grid"] == [100, 40]
    assert d["Fy"] == pytest.approx(FY_DEFAULT, rel=1e-6)
    assert d["Mz"] == pytest.approx(MZ_DEFAULT, rel=1e-6)
    assert d["Fx"] == pytest.approx(0.0, abs=1e-9)
    assert d["sigma_cr"] == pytest.approx(0.3) and d["phi_cr"] == pytest.approx(4.0)
    assert d["C_sigma"] == pytest.approx(3.0e4)
    assert d["adhesion_fraction"] == pytest.approx(2.0 / 3.0, rel=1e-3)
    assert d["method"] in ("closed_form", "numerical")
    assert isinstance(d["equations"], list) and all(isinstance(e, str) for e in d["equations"])


def test_solve_table(capsys):
    rc, out, err = run(capsys, "solve", "default")
    assert rc == 0 and err == ""
    assert out.startswith("Default: Table 6.1 tyre, pure lateral slip")
    for label in ("Fx", "Fy", "Mz", "adhesion fraction", "adhesion length", "pneumatic trail", "method"):
        assert label in out
    lines = {ln.split()[0]: ln for ln in out.splitlines()[5:] if ln.strip()}
    fy = lines["Fy"].split()
    assert float(fy[1]) == pytest.approx(FY_DEFAULT, rel=1e-5) and fy[2] == "N"
    assert float(lines["Mz"].split()[1]) == pytest.approx(MZ_DEFAULT, rel=1e-5)
    assert "equations" in out and "(3." in out
    # the numbers are right-aligned in one column
    ends = {len(ln.rsplit(maxsplit=1)[0]) for ln in (lines["Fx"], lines["Fy"], lines["Mz"])}
    assert len(ends) == 1


def test_table_ascii_fallback():
    scn = default_scenario()
    d = {"Fx": 0.0, "Fy": 1.0, "Mz": -2.0, "sigma_cr": 0.3, "phi_cr": 4.0, "C_sigma": 3e4, "method": "m"}
    text = cli.format_table(scn, d, unicode=False)
    text.encode("ascii")
    assert "sigma_cr" in text and "N m" in text
    assert "σcr" in cli.format_table(scn, d, unicode=True)


def test_set_overrides(capsys):
    # μ = 0.5: σcr = 0.15, θ = 2/3, Fy = μFz(1 − (1/3)³) (3.31)
    d = run_json(capsys, "default", "--set", "tyre.mu=0.5")
    assert d["Fy"] == pytest.approx(1500.0 * (1.0 - (1.0 / 3.0) ** 3), rel=1e-6)
    assert d["sigma_cr"] == pytest.approx(0.15)
    # full sliding beyond σcr, and several --set at once
    d = run_json(capsys, "default", "--set", "slip.sigma_y=0.5", "--set", "solve.grid=[40, 8]")
    assert d["Fy"] == pytest.approx(3000.0, rel=1e-9) and d["grid"] == [40, 8]
    assert d["Mz"] == pytest.approx(0.0, abs=1e-9)
    d = run_json(capsys, "default", "--set", "meta.title=My run")
    assert d["scenario"] == "My run"


def test_vanishing_sliding_json_has_no_infinite_numbers(capsys):
    d = run_json(capsys, "default", "--set", "tyre.mu=inf")
    assert d["Fy"] == pytest.approx(3.0e4 * 0.1, rel=1e-9)  # linear law Cσ σy (3.17)
    assert d["sigma_cr"] == "inf" and d["phi_cr"] == "inf"


def test_solve_file_toml_and_json(tmp_path, capsys):
    scn = default_scenario().with_overrides(["slip.sigma_y=0.2"])
    for suffix in (".toml", ".json"):
        path = save_scenario(scn, tmp_path / f"scn{suffix}")
        d = run_json(capsys, str(path))
        assert d["Fy"] == pytest.approx(3000.0 * (1.0 - (1.0 / 3.0) ** 3), rel=1e-6)


@pytest.mark.parametrize(
    "argv, parts",
    [
        (["solve", "missing.toml"], ["missing.toml", "cannot read"]),
        (["solve", "default", "--set", "tyre.mu=-1"], ["tyre.mu", "-1", "> 0"]),
        (["solve", "default", "--set", "tyre.mu"], ["tyre.mu", "section.key=value"]),
        (["solve", "default", "--set", "wheel.mu=1"], ["unknown section 'wheel'"]),
        (["solve", "default", "--set", "tyre.colour=red"], ["tyre.colour"]),
        (["solve", "default", "--set", "solve.grid=[1, 1]"], ["solve.grid", "n_xi"]),
        (["solve", "default", "--bogus"], ["unrecognized arguments", "--bogus"]),
        (["solve"], ["SCENARIO"]),
        (["frobnicate"], ["invalid choice", "frobnicate"]),
        (["serve", "--port", "0"], ["--port", "1-65535"]),
        (["serve", "--preset", "missing.toml"], ["missing.toml"]),
    ],
)
def test_errors_exit_2_with_one_line(capsys, argv, parts):
    rc, out, err = run(capsys, *argv)
    assert_one_error_line(rc, out, err, *parts)


def test_bad_files_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 1\n[tyre\n", encoding="utf-8")
    assert_one_error_line(*run(capsys, "solve", str(bad)), "bad.toml", "malformed TOML")
    wrong = tmp_path / "v2.json"
    wrong.write_text('{"schema_version": 2}', encoding="utf-8")
    assert_one_error_line(*run(capsys, "solve", str(wrong), "--json"), "v2.json", "schema_version", "1")
    big = tmp_path / "big.toml"
    big.write_text("#" + "x" * 1_000_001, encoding="utf-8")
    assert_one_error_line(*run(capsys, "solve", str(big)), "big.toml", "too large")


def test_closed_form_refusal_is_a_usage_error(capsys):
    # spin on a finite-width rectangle has no closed form in the book
    rc, out, err = run(
        capsys, "solve", "default", "--set", "slip.phi=1.0", "--set", "solve.method=closed_form"
    )
    assert_one_error_line(rc, out, err, "closed form")


def test_non_finite_result_exits_2(capsys, monkeypatch):
    import patchviz.api

    class Result:
        def to_dict(self):
            return {"Fx": math.nan, "Fy": 1.0, "Mz": 0.0, "method": "numerical"}

    monkeypatch.setattr(patchviz.api, "solve", lambda scn: Result())
    rc, out, err = run(capsys, "solve", "default", "--json")
    assert_one_error_line(rc, out, err, "Fx", "not finite")
    rc, out, err = run(capsys, "solve", "default")
    assert_one_error_line(rc, out, err, "Fx", "not finite")


def test_no_arguments_serves_the_default_scenario(capsys, monkeypatch):
    import patchviz.explorer

    calls = []
    monkeypatch.setattr(
        patchviz.explorer, "serve", lambda scn, host, port, **kw: calls.append((scn, host, port)) or 0
    )  # an exposed host also passes the class's access (a lecturer)
    rc, out, err = run(capsys)
    assert rc == 0, err
    ((scn, host, port),) = calls
    assert host == "127.0.0.1" and port == 8080
    assert scn.title.startswith("Default: Table 6.1 tyre")
    rc, out, err = run(
        capsys,
        "serve",
        "--port",
        "8123",
        "--host",
        "0.0.0.0",
        "--preset",
        "presets/default.toml" if Path("presets/default.toml").exists() else "default",
        "--processes",
        "1",  # exposed, "auto" would start one process per core (tests/test_pool.py)
    )
    assert rc == 0 and calls[-1][1:] == ("0.0.0.0", 8123)


SERVE_ARGV = [
    ["--port", "8123"],
    ["--host", "0.0.0.0", "--port", "9000", "--processes", "2", "--front", "proxy"],
    ["--preset", "presets/fig_3_5.toml", "--processes", "auto"],
    ["--port=8124", "--shared-port"],
    ["--processes", "1", "--host", "::1"],
]


@pytest.mark.parametrize("argv", SERVE_ARGV, ids=[" ".join(a) for a in SERVE_ARGV])
def test_bare_patchviz_takes_every_serve_option(argv):
    parser = cli.build_parser()
    bare = parser.parse_args(cli.with_default_command(argv))
    served = parser.parse_args(["serve", *argv])
    assert bare.command == "serve" and bare.func is cli._cmd_serve
    assert vars(bare) == vars(served)


def test_every_serve_option_is_reachable_without_the_command():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    serve_flags = {f for a in sub.choices["serve"]._actions for f in a.option_strings} - {"-h", "--help"}
    assert serve_flags == {
        "--host", "--port", "--preset", "--processes", "--front", "--shared-port", "--data", "--convention",
        "--presenter", "--join-code", "--lecturer", "--class-env",
    }  # fmt: skip
    for flag in serve_flags:
        assert cli.with_default_command([flag])[:2] == ["serve", flag]
    # the top-level options and the commands are left alone
    for argv in (["--version"], ["--help"], ["-h"], ["solve", "default"], ["serve", "--port", "1"]):
        assert cli.with_default_command(argv) == argv
    assert cli.with_default_command([]) == ["serve"]


def test_bare_patchviz_with_serve_options_serves(capsys, monkeypatch):
    import patchviz.explorer

    calls = []
    monkeypatch.setattr(
        patchviz.explorer, "serve", lambda scn, host, port, **kw: calls.append((scn, host, port)) or 0
    )  # an exposed host also passes the class's access (a lecturer)
    rc, out, err = run(capsys, "--port", "8123")
    assert rc == 0, err
    ((scn, host, port),) = calls
    assert (host, port) == ("127.0.0.1", 8123) and scn.title.startswith("Default: Table 6.1 tyre")
    preset = "presets/fig_3_5.toml" if Path("presets/fig_3_5.toml").exists() else "default"
    rc, out, err = run(capsys, "--host", "0.0.0.0", "--port", "8125", "--processes", "1", "--preset", preset)
    assert rc == 0, err
    assert calls[-1][1:] == ("0.0.0.0", 8125)
    if preset != "default":
        assert calls[-1][0].meta["reference"] == "Fig. 3.5"


def test_bare_patchviz_passes_processes_to_the_pool(capsys, monkeypatch):
    import patchviz.app.pool as pool

    calls = []
    monkeypatch.setattr(pool, "serve_pool", lambda preset, **kw: calls.append((preset, kw)) or 0)
    rc, out, err = run(capsys, "--processes", "3", "--front", "proxy", "--port", "8126")
    assert rc == 0, err
    want = {"host": "127.0.0.1", "port": 8126, "processes": 3, "front": "proxy", "child_args": ()}
    assert calls == [("default", want)]
    tir = Path(__file__).resolve().parent / "data" / "passenger_205_60R15.tir"
    calls.clear()
    rc, out, err = run(capsys, "--processes", "2", "--data", str(tir), "--convention", "iso")
    assert rc == 0, err  # every process of the pool gets the real tyre
    assert calls[0][1]["child_args"] == ("--data", str(tir), "--convention", "iso")


@pytest.mark.parametrize(
    "argv, parts",
    [
        (["--port", "0"], ("--port", "out of range", "1-65535")),
        (["--processes", "many"], ("--processes", "auto")),
        (["--front", "pipe"], ("--front", "invalid choice")),
        (["--colour", "red"], ("unrecognized arguments", "--colour")),
    ],
)
def test_bare_patchviz_reports_bad_serve_options(capsys, argv, parts):
    rc, out, err = run(capsys, *argv)
    assert_one_error_line(rc, out, err, *parts)


def test_version(capsys):
    rc, out, err = run(capsys, "--version")
    assert rc == 0 and out.strip() == f"patchviz {patchviz.__version__}"


def test_help(capsys):
    rc, out, _ = run(capsys, "--help")
    assert rc == 0 and "solve" in out and "serve" in out
    rc, out, _ = run(capsys, "solve", "--help")
    assert rc == 0 and "--set" in out and "--json" in out


def _console_script() -> list[str]:
    here = Path(sys.executable).with_name("patchviz")
    if here.exists():
        return [str(here)]
    found = shutil.which("patchviz")
    return [found] if found else [sys.executable, "-m", "patchviz"]


def test_console_script_subprocess(tmp_path):
    exe = _console_script()
    ok = subprocess.run(
        [*exe, "solve", "default", "--json", "--set", "slip.sigma_y=0.05"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert ok.returncode == 0, ok.stderr
    d = json.loads(ok.stdout)
    # θ = 1/6: Fy = μFz(1 − (5/6)³) (3.31)
    assert d["Fy"] == pytest.approx(3000.0 * (1.0 - (5.0 / 6.0) ** 3), rel=1e-6)
    assert all(math.isfinite(d[k]) for k in ("Fx", "Fy", "Mz", "adhesion_fraction", "sigma_cr", "phi_cr"))
    bad = subprocess.run(
        [*exe, "solve", "default", "--set", "tyre.mu=-1"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert len(bad.stderr.strip().splitlines()) == 1 and "tyre.mu" in bad.stderr


def test_serve_data_bad_file_exits_2_with_one_line(capsys, tmp_path):
    bad = tmp_path / "rig.csv"
    bad.write_text("alpha, Fy\n1, 2\n", encoding="utf-8")  # no units in brackets
    rc, out, err = run(capsys, "serve", "--data", str(bad), "--port", "8127")
    assert rc == 2 and err.count("\n") == 1 and "rig.csv" in err
    rc, out, err = run(capsys, "serve", "--data", str(tmp_path / "missing.tir"))
    assert rc == 2 and "missing.tir" in err


def test_a_shipped_presets_name_stands_for_its_file(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no such file here: the shipped preset
    rc, out, err = run(capsys, "solve", "fig_3_5", "--json")
    assert rc == 0, err
    by_path = json.loads(out)
    rc, out, _ = run(capsys, "solve", str(ROOT / "presets" / "fig_3_5.toml"), "--json")
    assert json.loads(out) == by_path
    rc, out, _ = run(capsys, "solve", "fig_3_5.toml", "--json")
    assert rc == 0 and json.loads(out) == by_path
    (tmp_path / "fig_3_5.toml").write_text((ROOT / "presets" / "fig_3_6.toml").read_text(encoding="utf-8"))
    rc, out, _ = run(capsys, "solve", "fig_3_5.toml", "--json")  # a file of that name here wins
    assert rc == 0 and json.loads(out) != by_path
    rc, out, err = run(capsys, "solve", "fig_9_9")
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "'fig_9_9'" in err and "no shipped preset of that name" in err and "fig_3_5" in err


def test_no_negative_zero_in_the_readouts(capsys):
    """Full sliding gives Mz = 0 and the trail −Mz/Fy = −0.0: the table and the explorer's
    readout show 0, not "-0"; the explorer's forces show their round-off as 0."""
    from patchviz.app.session import _fmt

    assert cli.main(["solve", "default", "--set", "slip.sigma_y=0.5"]) == 0
    out = capsys.readouterr().out
    assert "pneumatic trail" in out and " -0 " not in out and " -0\n" not in out, out
    assert _fmt(-0.0, "mm") == "0 mm" and _fmt(-2.5e-3, "m") == "-0.0025 m"
    # the round-off of a vanishing force (pure lateral slip with spin: Fx ~ 1e-13 N) shows 0
    assert _fmt(8.5e-14, "N", ref=3000.0) == "0 N" and _fmt(-0.5, "N", ref=3000.0) == "-0.5 N"
    assert cli.main(["solve", "default", "--set", "slip.phi=6"]) == 0
    fx = next(ln for ln in capsys.readouterr().out.splitlines() if ln.split()[:1] == ["Fx"])
    assert fx.split()[1] == "0", fx
