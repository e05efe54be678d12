"""``patchviz figures``: every preset with a figure reference becomes a PNG, and index.md sets it
beside the numbers the book prints and the values computed (a reduced grid, as in CI). The
book's numbers themselves are checked, and so is the Fig. 3.2 preset this issue adds."""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import numpy as np
import pytest

import patchviz
from patchviz.cli import main
from patchviz.export import figures
from patchviz.export.book import BOOK
from patchviz.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
GRID = ("16", "4")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    code = main(["figures", "--out", str(out), "--grid", *GRID])
    return code, out


def _references() -> dict[str, Path]:
    out = {}
    for p in sorted((ROOT / "presets").glob("*.toml")):
        key = figures.figure_key(load_scenario(p).meta.get("reference", ""))
        if key:
            out[key] = p
    return out


def test_every_figure_preset_is_rendered(rendered):
    code, out = rendered
    assert code == 0
    refs = _references()
    assert {"3.1", "3.2", "3.3", "3.7", "4.1", "4.5", "6.1", "6.5"} <= set(refs)
    from matplotlib import image

    for fig in refs:
        png = out / f"fig_{fig.replace('.', '_')}.png"
        assert png.is_file(), fig
        img = image.imread(io.BytesIO(png.read_bytes()), format="png")
        assert img.shape[:2] == (figures.HEIGHT, figures.WIDTH)
        assert float(img[..., :3].std()) > 0.05, f"Fig. {fig} looks blank"


def test_index_sets_book_numbers_beside_computed_values(rendered):
    _, out = rendered
    text = (out / "index.md").read_text(encoding="utf-8")
    for fig in _references():
        assert f"![Fig. {fig}](fig_{fig.replace('.', '_')}.png)" in text
    assert "16 × 4" in text
    # Fig. 3.1: the book's ≈ 55 % against the computed 54.94 %
    sec = text.split("## Fig. 3.1")[1].split("## Fig.")[0]
    assert re.search(r"\| Ft/μFz at σ = 0\.07 \| ≈ 55 % \| 54\.94 \| % \| ✓ \|", sec)
    assert "*What to look at:*" in sec
    book_part, beyond_part = text.split("\n# Beyond the book\n")
    assert (
        "| ✗ |" not in book_part
    )  # every printed number agrees (the grid changes the numerical ones beyond)
    assert beyond_part.count("| quantity | the note | patchviz | unit | |") == 5


def test_the_presets_beyond_the_book_are_rendered(rendered):
    code, out = rendered
    assert code == 0
    from matplotlib import image

    stems = sorted(p.stem for p in (ROOT / "presets").glob("beyond_*.toml"))
    assert len(stems) == 5
    text = (out / "index.md").read_text(encoding="utf-8")
    for stem in stems:
        png = out / f"{stem}.png"
        img = image.imread(io.BytesIO(png.read_bytes()), format="png")
        assert img.shape[:2] == (figures.HEIGHT, figures.WIDTH)
        assert float(img[..., :3].std()) > 0.05, f"{stem} looks blank"
        assert f"![{stem}]({stem}.png)" in text.split("\n# Beyond the book\n")[1]
        assert f"Preset: `{stem}.toml`" in text


@pytest.mark.parametrize("fig", sorted(BOOK, key=lambda f: tuple(int(x) for x in f.split("."))))
def test_book_values_agree(fig):
    refs = _references()
    if fig not in refs:
        pytest.skip(f"no preset for Fig. {fig}")
    scn = figures.with_grid(load_scenario(refs[fig]), (40, 8))
    for bv, value in figures.book_values(fig, scn):
        assert math.isfinite(value), bv.label
        ok = bv.check(value)
        assert ok is not False, f"Fig. {fig}: {bv.label} = {value}, the book: {bv.printed}"


def test_a_new_figure_preset_is_picked_up(tmp_path):
    src = load_scenario(ROOT / "presets" / "default.toml").with_meta(
        reference="Fig. 9.9", note="Fig. 9.9: x."
    )
    from patchviz.scenario import save_scenario

    folder = tmp_path / "presets"
    folder.mkdir()
    save_scenario(src.with_solve(grid=[16, 4]), folder / "fig_9_9.toml")
    save_scenario(src.with_meta(reference="Table 6.1"), folder / "not_a_figure.toml")
    entries = figures.run_figures(tmp_path / "out", folder=folder)
    assert [e.figure for e in entries] == ["9.9"]
    assert (tmp_path / "out" / "fig_9_9.png").stat().st_size > 10_000
    assert "The book prints no numbers for this figure." in (tmp_path / "out" / "index.md").read_text()


def test_figures_bad_grid_exits_2(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--grid", "0", "4"]) == 2
    assert "out of range" in capsys.readouterr().err


# ---------------------------------------------------------------------- the Fig. 3.2 preset
def test_fig_3_2_preset_numbers():
    scn = load_scenario(ROOT / "presets" / "fig_3_2.toml")
    assert scn.meta["reference"] == "Fig. 3.2" and "Fig. 3.2" in scn.meta["note"]
    t = scn.tyre
    assert (t.C_sigma, t.Fz, t.a, t.b, t.mu, t.shape) == (3.0e4, 3000.0, 0.075, 0.05, 1.0, "rectangular")
    r = patchviz.solve(scn)
    theta = math.hypot(scn.slip.sigma_x, scn.slip.sigma_y) / t.sigma_cr
    assert theta == pytest.approx(2.0 / 3.0)
    assert float(r.Ft) == pytest.approx(3000.0 * (1.0 - (1.0 - theta) ** 3), rel=1e-12)  # (3.31a)
    note = scn.meta["note"]
    for v in (float(r.Ft), float(r.Fx), float(r.Fy)):
        assert f"{v:.0f} N" in note
    assert f"{float(r.Mz):.2f}".replace("-", "−") in note
    assert f"{1000 * float(r.adhesion_length()):.0f} mm" in note
    # the surfaces: Ft depends on |σ| only, with the plateau μFz beyond the critical circle (3.32a)
    sx = np.linspace(-0.6, 0.6, 41)
    sw = patchviz.sweep(scn, sigma_x=sx, sigma_y=sx)
    X, Y = np.meshgrid(sx, sx, indexing="ij")
    s = np.hypot(X, Y) / t.sigma_cr
    want = np.where(s < 1.0, 3000.0 * (1.0 - (1.0 - np.minimum(s, 1.0)) ** 3), 3000.0)
    assert np.allclose(sw.Ft, want, rtol=1e-12, atol=1e-9)
    n = patchviz.solve(scn, method="numerical")
    assert abs(float(n.Fy - r.Fy)) < 2e-3 * 3000.0
