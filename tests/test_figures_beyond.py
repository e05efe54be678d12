"""``patchviz figures`` beyond the book: every preset of the group gets a figure and an index
entry whose table sets the values its note quotes beside the values computed (at the preset's
own grid they agree); the figures draw the book's tyre dashed; ``--only beyond`` selects them."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from patchviz.cli import main
from patchviz.export import beyond, figures
from patchviz.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1] / "presets"
STEMS = sorted(p.stem for p in ROOT.glob("beyond_*.toml"))


def test_every_preset_beyond_the_book_is_a_figure_with_values():
    found = {k: p for k, p, _ in figures.figure_presets()}
    assert set(STEMS) <= set(found) and len(STEMS) == 5
    keys = [k for k, _, _ in figures.figure_presets()]
    assert keys[-5:] == STEMS  # after the book's figures
    assert set(beyond.NOTES) == set(STEMS) and set(STEMS) <= set(figures.RENDERERS)
    assert all(figures.is_beyond(s) for s in STEMS) and not figures.is_beyond("3.1")
    assert figures.png_name("beyond_static_kinetic") == "beyond_static_kinetic.png"
    assert figures.png_name("4.2") == "fig_4_2.png"


@pytest.mark.parametrize("stem", STEMS)
def test_the_quoted_values_are_in_the_note_and_agree_at_the_presets_grid(stem):
    scn = load_scenario(ROOT / f"{stem}.toml")
    note = scn.meta["note"]
    values = figures.book_values(stem, scn)
    assert values
    for bv, v in values:
        assert bv.printed in note, (stem, bv.printed)
        assert bv.check(v) is True, f"{stem}: {bv.label} = {v}, the note: {bv.printed}"
        # the expected number is the one quoted
        nums = [float(n.replace("−", "-")) for n in re.findall(r"−?\d+(?:\.\d+)?", bv.printed)]
        assert bv.expected in nums, (stem, bv.printed)


def test_a_wrong_value_is_marked(tmp_path):
    """A coarse grid moves the numerical values off the note's: the index marks them ✗."""
    scn = figures.with_grid(load_scenario(ROOT / "beyond_bimodal_pressure.toml"), (10, 2))
    (bv, v), *_ = [
        (b, x) for b, x in figures.book_values("beyond_bimodal_pressure", scn) if b.label.startswith("Fy, bi")
    ]
    assert bv.check(v) is False


def test_rise_time_interpolates_and_is_nan_when_never_reached():
    class Run:
        t = np.array([0.0, 1.0, 2.0])
        s = t * 10.0
        models = {"full_contact_patch": {"Fy": np.array([0.0, 100.0, 200.0])}}

    assert beyond.rise_time(Run(), 150.0) == pytest.approx(1.5)
    assert np.isnan(beyond.rise_time(Run(), 250.0))


def test_figures_only_beyond_renders_one_with_its_table(tmp_path, capsys):
    out = tmp_path / "fig"
    assert main(["figures", "--out", str(out), "--only", "beyond_uniform_pressure"]) == 0
    text = (out / "index.md").read_text(encoding="utf-8")
    assert "# Beyond the book" in text and "## Beyond the book: uniform pressure" in text
    assert re.search(
        r"\| Fy, uniform pressure \| σu = μFz/\(2Cσ\) = 0\.05 gives Fy = 2250 N \| 2250 \| N \| ✓ \|", text
    )
    assert "| ✗ |" not in text
    assert (out / "beyond_uniform_pressure.png").stat().st_size > 10_000
    assert "differs" not in capsys.readouterr().err
    assert main(["figures", "--out", str(out), "--only", "nothing"]) == 2
    assert "among nothing" in capsys.readouterr().err


def test_the_book_tyre_is_dashed_beside_a_law(monkeypatch):
    """The figure of a law draws the book's parabolic + Coulomb tyre dashed (the view plan's
    overlay, drawn by the shared plot drawer)."""
    from matplotlib.axes import Axes

    styles: list[str] = []
    orig = Axes.plot

    def spy(self, *args, **kw):
        styles.append(
            str(
                kw.get(
                    "ls", kw.get("linestyle", args[2] if len(args) > 2 and isinstance(args[2], str) else "-")
                )
            )
        )
        return orig(self, *args, **kw)

    monkeypatch.setattr(Axes, "plot", spy)
    scn = figures.with_grid(load_scenario(ROOT / "beyond_uniform_pressure.toml"), (16, 4))
    png = figures.render_figure("beyond_uniform_pressure", scn)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert styles.count("--") >= 9  # the book's row stress, and 4 dashed curves on each of Fy and Mz
