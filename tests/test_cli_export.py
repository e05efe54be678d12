"""``patchviz export``: the files of an export without a browser, a text progress bar on stderr,
and one line with status 2 on bad input."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import pytest

from patchviz.cli import main
from patchviz.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def small(tmp_path):
    """The default scenario on a coarse grid, as a file."""
    p = tmp_path / "small.toml"
    src = load_scenario(ROOT / "presets" / "default.toml").with_solve(grid=[20, 4])
    from patchviz.scenario import save_scenario

    save_scenario(src, p)
    return p, src


def test_export_writes_the_files_with_a_progress_bar(tmp_path, small, capsys):
    path, src = small
    out = tmp_path / "out"
    args = [
        "export",
        str(path),
        "--out",
        str(out),
        "--formats",
        "png,csv,toml,json,glb",
        "--size",
        "400",
        "300",
    ]
    assert main(args) == 0
    cap = capsys.readouterr()
    assert "100 %" in cap.err and "[" in cap.err and "#" in cap.err
    assert "wrote" in cap.out
    names = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert {"view.png", "plots/lateral_Fy.png", "data/fields.csv", "scenario.toml", "scenario.json",
            "result.json", "scene.glb", "manifest.json"} <= names  # fmt: skip
    assert not any(n.endswith(".svg") or n.endswith(".html") for n in names)
    assert load_scenario(out / "scenario.toml") == src
    assert json.loads((out / "result.json").read_text())["Fy"] == pytest.approx(2111.0, abs=1.0)
    assert (out / "data/fields.csv").read_text().splitlines()[0].startswith("x [m],y [m],xi [m]")


def test_export_zip(tmp_path, small, capsys):
    path, _ = small
    assert main(["export", str(path), "--out", str(tmp_path), "--formats", "toml,csv", "--zip"]) == 0
    z = zipfile.ZipFile(io.BytesIO((tmp_path / "small.zip").read_bytes()))
    assert {"scenario.toml", "data/fields.csv", "manifest.json"} <= set(z.namelist())


@pytest.mark.parametrize(
    "args, message",
    [
        (["export", "missing.toml", "--out", "{tmp}"], "cannot read scenario file"),
        (["export", "default", "--out", "{tmp}", "--formats", "png,jpeg"], "format 'jpeg' is not known"),
        (["export", "default", "--out", "{tmp}/file.txt"], "not a folder"),
        (["export", "default", "--out", "{tmp}", "--size", "10", "10"], "out of range"),
        (["export", "default"], "--out"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, args, message):
    (tmp_path / "file.txt").write_text("x")
    code = main([a.replace("{tmp}", str(tmp_path)) for a in args])
    err = capsys.readouterr().err
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[")]
    assert len(lines) == 1 and message in lines[0], err
