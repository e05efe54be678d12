"""The explorer's presets (``presets/*.toml``): every file loads, validates and solves (closed form
and numerical), and each figure preset reproduces the numbers the book prints for its figure
(Figs. 3.1, 3.3-3.7; values as corrected in PHYSICS.md where the printed ones are off).
"""

from __future__ import annotations

import math
import pathlib
import re

import numpy as np
import pytest

import patchviz
from patchviz import sweeps
from patchviz.core import closed
from patchviz.scenario import load_scenario, scenario_from_dict

ROOT = pathlib.Path(__file__).resolve().parents[1]
PRESETS = sorted((ROOT / "presets").glob("*.toml"))
FIGURES = ("3.1", "3.3", "3.4", "3.5", "3.6", "3.7")

# The Table 6.1 tyre used by every figure preset.
MUFZ = 3000.0
A = 0.075
SIGMA_CR = 0.3
PHI_CR = 4.0
TOL_NUM = 2e-3  # numerical vs closed form, as a share of μFz (forces) or μFz·a (moment)


def _preset(fig: str):
    return load_scenario(ROOT / "presets" / f"fig_{fig.replace('.', '_')}.toml")


def _ids(paths):
    return [p.name for p in paths]


# ------------------------------------------------------------------------ every preset
def test_every_figure_has_a_preset():
    names = {p.name for p in PRESETS}
    for fig in FIGURES:
        assert f"fig_{fig.replace('.', '_')}.toml" in names
    assert "default.toml" in names


@pytest.mark.parametrize("path", PRESETS, ids=_ids(PRESETS))
def test_preset_validates_and_round_trips(path):
    scn = load_scenario(path)
    assert scenario_from_dict(scn.to_dict()) == scn
    for key in ("title", "description", "reference", "note"):
        assert isinstance(scn.meta.get(key), str) and scn.meta[key].strip(), f"{path.name}: meta.{key}"


@pytest.mark.parametrize("path", PRESETS, ids=_ids(PRESETS))
def test_preset_solves_closed_form_and_numerical(path):
    scn = load_scenario(path)
    t, s = scn.tyre, scn.slip
    res = {"auto": patchviz.solve(scn), "numerical": patchviz.solve(scn, method="numerical")}
    if closed.applicable(t, s.sigma_x, s.sigma_y, s.phi) is not None:
        assert res["auto"].method == "closed_form"
    assert res["numerical"].method == "numerical"
    for r in res.values():
        for name in ("Fx", "Fy", "Mz", "Ft", "adhesion_fraction"):
            assert np.all(np.isfinite(getattr(r, name))), name
        assert float(r.Ft) <= t.mu * t.Fz * (1.0 + 1e-9)
        assert 0.0 <= float(r.adhesion_fraction) <= 1.0
        assert r.fields is not None and np.all(np.isfinite(r.fields.qy))
    a, n = res["auto"], res["numerical"]
    scale = t.mu * t.Fz
    assert abs(float(a.Fx - n.Fx)) < TOL_NUM * scale
    assert abs(float(a.Fy - n.Fy)) < TOL_NUM * scale
    assert abs(float(a.Mz - n.Mz)) < TOL_NUM * scale * t.a


@pytest.mark.parametrize("path", PRESETS, ids=_ids(PRESETS))
def test_figure_presets_name_their_figure(path):
    scn = load_scenario(path)
    ref = scn.meta["reference"]
    m = re.fullmatch(r"fig_(\d+)_(\d+)\.toml", path.name)
    if m:
        assert ref == f"Fig. {m.group(1)}.{m.group(2)}"
    if ref.startswith("Fig."):
        assert ref in scn.meta["note"], f"{path.name}: the note must mention {ref}"


# the numbers the book prints (PHYSICS.md's corrected values) must be in the notes
NOTE_NUMBERS = {
    "3.1": ("0.07", "0.14", "0.21", "55 %", "85 %", "97 %"),
    "3.3": ("27/256", "σcr/4"),
    "3.4": ("κy", "μFz"),
    "3.5": ("ϕ = 3", "15", "30", "75 %", "64.9 %", "66 %", "48.5 %"),
    "3.6": ("(3/8) μFz a", "ϕcr = 4"),
    "3.7": ("σ̃cr", "Cϕϕ", "ϕ = 2"),
}


@pytest.mark.parametrize("fig", FIGURES)
def test_notes_quote_the_printed_numbers(fig):
    note = _preset(fig).meta["note"]
    for s in NOTE_NUMBERS[fig]:
        assert s in note, f"Fig. {fig}: the note should quote {s!r}"
    sentences = [x for x in re.split(r"(?<!Fig\.)(?<!Sect\.)(?<!e\.g\.)(?<=[.!?])\s+", note) if x.strip()]
    assert 2 <= len(sentences) <= 4, sentences


def test_presets_use_the_table_6_1_tyre():
    for fig in FIGURES:
        t = _preset(fig).tyre
        assert (t.C_sigma, t.Fz, t.a, t.b, t.mu) == (3.0e4, 3000.0, 0.075, 0.05, 1.0)
        assert math.isclose(t.sigma_cr, SIGMA_CR) and t.isotropic
        assert t.thin == (fig in ("3.5", "3.6", "3.7"))


# ------------------------------------------------------------------------ Fig. 3.1
def test_fig_3_1_force_fractions():
    scn = _preset("3.1")
    s = scn.slip
    sigma0 = math.hypot(s.sigma_x, s.sigma_y)
    assert math.isclose(sigma0, 0.14)
    ex, ey = s.sigma_x / sigma0, s.sigma_y / sigma0
    for sigma, printed in ((0.07, 0.55), (0.14, 0.85), (0.21, 0.97)):
        point = scn.replace_slip(sigma_x=sigma * ex, sigma_y=sigma * ey)
        r = patchviz.solve(point)
        theta = sigma / SIGMA_CR
        assert r.model == "translational"
        assert float(r.Ft_over_muFz) == pytest.approx(1.0 - (1.0 - theta) ** 3, rel=1e-12)  # (3.31a)
        assert abs(float(r.Ft_over_muFz) - printed) < 0.005  # the book rounds to whole percent
        assert float(r.adhesion_length()) == pytest.approx(2.0 * A * (1.0 - theta), rel=1e-12)  # (3.28)
        n = patchviz.solve(point, method="numerical")
        assert abs(float(n.Ft_over_muFz - r.Ft_over_muFz)) < TOL_NUM
        # the force is parallel to the slip (isotropic tread)
        assert float(r.Fx * ey - r.Fy * ex) == pytest.approx(0.0, abs=1e-9 * MUFZ)


# ------------------------------------------------------------------------ Fig. 3.3
def test_fig_3_3_moment_peaks():
    scn = _preset("3.3")
    assert (scn.slip.sigma_x, scn.slip.sigma_y) == (0.1, 0.1)
    sx = np.array([0.0, 0.05, scn.slip.sigma_x, 0.2])
    sy = np.linspace(-0.6, 0.6, 2401)
    r = patchviz.sweep(scn, sigma_x=sx, sigma_y=sy)
    assert r.shape == (sx.size, sy.size) and r.method == "closed_form"
    peaks = np.abs(r.Mz).max(axis=1)
    peak0 = 27.0 / 256.0 * MUFZ * A
    assert peaks[0] == pytest.approx(peak0, rel=1e-9)
    i = int(np.argmin(r.Mz[0]))  # Mz < 0 for σy > 0: minimum −27/256 μFz a at σy = +σcr/4
    assert sy[i] == pytest.approx(SIGMA_CR / 4.0, abs=1e-9)
    assert r.Mz[0, i] == pytest.approx(-peak0, rel=1e-9)
    assert r.Mz[0, int(np.argmax(r.Mz[0]))] == pytest.approx(peak0, rel=1e-9)  # at σy = −σcr/4
    assert np.all(np.diff(peaks) < 0.0)  # smaller peaks for σx > 0
    # combined slip lowers |Fy| and |Mz| at every σy; Fy saturates at μFz in pure lateral slip
    assert np.all(np.abs(r.Fy[1:]) <= np.abs(r.Fy[0]) + 1e-9)
    assert np.all(np.abs(r.Mz[1:]) <= np.abs(r.Mz[0]) + 1e-9)
    assert np.allclose(np.abs(r.Fy[0][np.abs(sy) >= SIGMA_CR]), MUFZ, rtol=1e-12)
    assert np.all(r.Mz[:, np.abs(sy) >= SIGMA_CR] == 0.0)
    # the same curves from the numerical march (coarser)
    syc = np.linspace(-0.6, 0.6, 49)
    c = patchviz.sweep(scn, sigma_x=sx, sigma_y=syc, method="closed_form")
    n = patchviz.sweep(scn, sigma_x=sx, sigma_y=syc, method="numerical")
    assert np.max(np.abs(n.Fy - c.Fy)) < TOL_NUM * MUFZ
    assert np.max(np.abs(n.Mz - c.Mz)) < TOL_NUM * MUFZ * A
    # the lateral_curves builder of the explorer holds the same family
    fy, mz, _ = sweeps.lateral_curves(scn, longitudinal=tuple(sx), n=121)
    assert [c.at["sigma_x"] for c in mz.curves] == list(sx)
    assert max(np.abs(c.y).max() for c in mz.curves) <= peak0 * (1.0 + 1e-9)


# ------------------------------------------------------------------------ Fig. 3.4
def test_fig_3_4_friction_circle():
    scn = _preset("3.4")
    lateral = (0.03, 0.06, 0.1, 0.15, 0.2, 0.3)
    theo = sweeps.friction_circle(scn, lateral=lateral, definition="theoretical", n=121)
    prac = sweeps.friction_circle(scn, lateral=lateral, definition="practical", n=121)
    for fam in (theo, prac):
        assert fam.reference == "Fig. 3.4"
        for c in fam.curves:
            assert np.all(np.isfinite(c.x)) and np.all(np.isfinite(c.y))
            assert np.all(np.hypot(c.x, c.y) <= MUFZ * (1.0 + 1e-12))  # inside the circle
    # the line σy = σcr is the circle itself (full sliding everywhere)
    c = theo.curves[-1]
    assert np.allclose(np.hypot(c.x, c.y), MUFZ, rtol=1e-12)
    for ct, cp in zip(theo.curves, prac.curves):
        # theoretical lines are symmetric in Fx; practical ones are not, though they share the
        # point κx = σx = 0 and the full-sliding points on the circle
        assert np.allclose(ct.x, -ct.x[::-1], atol=1e-9) and np.allclose(ct.y, ct.y[::-1], atol=1e-9)
        mid = len(ct.x) // 2
        assert ct.x[mid] == pytest.approx(cp.x[mid], abs=1e-9)
        assert ct.y[mid] == pytest.approx(cp.y[mid], rel=1e-12)
        if ct.at["sigma_y"] < SIGMA_CR:
            assert np.max(np.abs(cp.y - cp.y[::-1])) > 0.01 * MUFZ
            assert np.max(np.abs(cp.y - ct.y)) > 0.01 * MUFZ
    # the note's numbers: κy = 0.1 at κx = ∓0.1 against σy = 0.1 at σx = ∓0.1
    p = patchviz.sweep(scn, kappa_x=np.array([-0.1, 0.1]), kappa_y=np.array([0.1]))
    t = patchviz.sweep(scn, sigma_x=np.array([-0.1, 0.1]), sigma_y=np.array([0.1]))
    assert np.allclose(np.abs(p.Fy[:, 0]), [1892.2, 1725.5], atol=0.1)
    assert np.allclose(np.abs(t.Fy[:, 0]), [1808.0, 1808.0], atol=0.1)
    # the preset's operating point lies on its constant-σy line
    r = patchviz.solve(scn)
    line = sweeps.friction_circle(scn, lateral=(scn.slip.sigma_y,), n=121, long_range=0.9).curves[0]
    assert np.min(np.hypot(line.x - float(r.Fx), line.y - float(r.Fy))) < 1e-6 * MUFZ
    assert float(r.Ft_over_muFz) == pytest.approx(1.0 - (1.0 - math.hypot(0.15, 0.1) / SIGMA_CR) ** 3)


# ------------------------------------------------------------------------ Fig. 3.5
def test_fig_3_5_spin_force_fractions():
    scn = _preset("3.5")
    assert scn.slip.phi == 15.0 and scn.tyre.phi_cr == pytest.approx(PHI_CR)
    # the book prints 75, 66 and 49 %; (3.43a) gives 64.9 % for ϕ = 15 (PHYSICS.md)
    for phi, expected in ((3.0, 0.75), (15.0, 0.649), (30.0, 0.485)):
        point = scn.replace_slip(phi=phi)
        r = patchviz.solve(point)
        assert r.model == "pure_spin"
        assert abs(float(r.Ft_over_muFz) - expected) < 5e-4
        rr = phi / PHI_CR
        exact = rr if rr <= 1.0 else math.sqrt(2.0 / (1.0 + rr))
        assert float(r.Fy) / MUFZ == pytest.approx(exact, rel=1e-12)
        n = patchviz.solve(point, method="numerical")
        assert abs(float(n.Fy - r.Fy)) < TOL_NUM * MUFZ
        assert abs(float(n.Mz - r.Mz)) < TOL_NUM * MUFZ * A
    assert abs(0.649 - 0.66) > 0.01  # the printed 66 % is a rounding slip, not the model


# ------------------------------------------------------------------------ Fig. 3.6
def test_fig_3_6_spin_characteristics():
    scn = _preset("3.6")
    mz_inf = 3.0 / 8.0 * MUFZ * A
    # below ϕcr: linear force, no moment (3.36)
    phi = np.linspace(-PHI_CR, PHI_CR, 81)
    r = patchviz.sweep(scn, phi=phi)
    assert np.allclose(r.Fy, MUFZ * phi / PHI_CR, rtol=1e-12, atol=1e-9)
    assert np.allclose(r.Mz, 0.0, atol=1e-9)
    assert np.allclose(r.Fy, scn.tyre.C_phi * phi, rtol=1e-12, atol=1e-9)
    # above ϕcr: Mz → (3/8) μFz a, monotonically, odd in ϕ (3.43b)
    big = np.array([8.0, 40.0, 400.0, 4.0e3, 4.0e4, 4.0e5])
    r = patchviz.sweep(scn, phi=big)
    assert np.all(np.diff(r.Mz) > 0.0) and np.all(r.Mz < mz_inf)
    assert r.Mz[-1] == pytest.approx(mz_inf, rel=1e-4)
    rr = big / PHI_CR
    assert np.allclose(r.Mz, mz_inf * (rr - 1.0) / (rr + 1.0), rtol=1e-12)
    assert np.allclose(r.Fy, MUFZ * np.sqrt(2.0 / (1.0 + rr)), rtol=1e-12)
    neg = patchviz.sweep(scn, phi=-big)
    assert np.allclose(neg.Mz, -r.Mz, rtol=1e-12) and np.allclose(neg.Fy, -r.Fy, rtol=1e-12)
    # the explorer's curves: peak μFz at ϕcr, continuous there
    fy, mz = sweeps.spin_curves(scn)
    c = fy.curves[0]
    assert c.y.max() == pytest.approx(MUFZ, rel=1e-12)
    assert c.x[int(np.argmax(c.y))] == pytest.approx(PHI_CR, rel=1e-12)
    assert np.max(np.abs(mz.curves[0].y)) < mz_inf
    # numerical march agrees on the spin curves
    ph = np.linspace(-40.0, 40.0, 41)
    n = patchviz.sweep(scn, phi=ph, method="numerical")
    c = patchviz.sweep(scn, phi=ph)
    assert np.max(np.abs(n.Fy - c.Fy)) < TOL_NUM * MUFZ
    assert np.max(np.abs(n.Mz - c.Mz)) < TOL_NUM * MUFZ * A


# ------------------------------------------------------------------------ Fig. 3.7
@pytest.mark.parametrize("phi", [-3.0, -2.0, 1.0, 2.0, 3.0])
def test_fig_3_7_lateral_slip_with_subcritical_spin(phi):
    scn = _preset("3.7").replace_slip(phi=phi)
    t = scn.tyre
    sy = np.linspace(-0.6, 0.6, 4801)  # step 2.5e-4
    r = patchviz.sweep(scn, sigma_y=sy)
    assert r.method == "closed_form"
    # σy = 0: the pure (subcritical) spin force Cϕϕ = μFz ϕ/ϕcr, no moment
    i0 = int(np.argmin(np.abs(sy)))
    assert sy[i0] == 0.0
    assert r.Fy[i0] == pytest.approx(t.C_phi * phi, rel=1e-12)
    assert r.Fy[i0] == pytest.approx(MUFZ * phi / PHI_CR, rel=1e-12)
    assert r.Mz[i0] == pytest.approx(0.0, abs=1e-9)
    # saturation at μFz sgn σy from σ̃cr = σcr − a|ϕ| sgn(σyϕ) (3.45) on, not before
    for sign in (1.0, -1.0):
        st = SIGMA_CR - A * abs(phi) * np.sign(sign * phi)
        side = sign * sy > 0.0
        sat = side & (np.abs(sy) >= st)
        below = side & (np.abs(sy) < st - 1e-9)
        assert np.allclose(r.Fy[sat], sign * MUFZ, rtol=1e-12) and np.all(r.Mz[sat] == 0.0)
        assert np.all(np.abs(r.Fy[below]) < MUFZ)
        onset = np.abs(sy[side & (sign * r.Fy >= MUFZ * (1.0 - 1e-12))]).min()
        assert onset == pytest.approx(st, abs=3e-4)
        # (3.51a) inside
        s = np.abs(sy[below]) / st
        fy = t.C_sigma * sy[below] * (1.0 - s + s**2 / 3.0) + t.C_phi * phi
        assert np.allclose(r.Fy[below], fy, rtol=1e-12, atol=1e-9)
    # Fy rises monotonically from −μFz to μFz
    assert np.all(np.diff(r.Fy) >= -1e-9)
    # the numerical march agrees
    syc = np.linspace(-0.6, 0.6, 49)
    c = patchviz.sweep(scn, sigma_y=syc)
    n = patchviz.sweep(scn, sigma_y=syc, method="numerical")
    assert np.max(np.abs(n.Fy - c.Fy)) < TOL_NUM * MUFZ
    assert np.max(np.abs(n.Mz - c.Mz)) < TOL_NUM * MUFZ * A


def test_fig_3_7_operating_point():
    scn = _preset("3.7")
    assert (scn.slip.sigma_y, scn.slip.phi) == (0.1, 2.0) and abs(scn.slip.phi) < scn.tyre.phi_cr
    r = patchviz.solve(scn)
    assert r.model == "lateral_spin"
    assert float(r.Fy) == pytest.approx(2944.4, abs=0.1)
    assert float(r.Mz) == pytest.approx(-2.78, abs=0.01)
    assert float(r.adhesion_fraction) == pytest.approx(1.0 / 3.0, rel=1e-12)  # ξS/2a (3.48)


# ------------------------------------------------------------------------ titles for the preset menu
def test_preset_titles_are_the_meta_titles(monkeypatch, tmp_path):
    from patchviz.presets import list_presets, preset_titles

    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    pairs = preset_titles()
    assert [n for n, _ in pairs] == [e.label for e in list_presets()]
    assert pairs[0] == ("default", "Default: Table 6.1 tyre, pure lateral slip")
    for (name, title), entry in zip(pairs, list_presets()):
        assert title == load_scenario(entry.path).meta["title"]
        assert title != name and not re.fullmatch(r"[a-z0-9_]+", title)
    assert dict(pairs)["fig_3_5"].startswith("Fig. 3.5: ")
    assert len({t for _, t in pairs}) == len(pairs)


def test_preset_titles_of_user_presets(monkeypatch, tmp_path):
    from patchviz.presets import MAX_TITLE, preset_titles, save_user_preset, user_preset_dir

    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    scn = load_scenario(ROOT / "presets" / "fig_3_5.toml")
    save_user_preset(scn, "mine")
    save_user_preset(scn, "again")  # the same title twice: the second gets its name
    save_user_preset(scn.with_meta(title="  a\ntitle  " + "x" * 300), "long")
    (user_preset_dir() / "broken.toml").write_text("schema_version = [", encoding="utf-8")
    save_user_preset(scn.with_overrides(["meta.title="]), "untitled")
    titles = dict(preset_titles())
    assert titles["user: again"] == "user: " + scn.meta["title"]
    assert titles["user: mine"] == f"user: {scn.meta['title']} (user: mine)"
    assert titles["user: long"].startswith("user: a title xxx") and titles["user: long"].endswith("…")
    assert len(titles["user: long"]) == len("user: ") + MAX_TITLE
    assert titles["user: broken"] == "user: broken" and titles["user: untitled"] == "user: untitled"


# ------------------------------------------------------------------------ symbols, not ASCII names
# ASCII spellings of the book's symbols that a student should never read in a title, description
# or note: the Greek letters with their subscripts (σy, ϕγ, χγ, μFz), ∞, powers and units.
ASCII_SYMBOLS = re.compile(
    r"\b(?:sigma|phi|chi|mu|kappa|alpha|gamma|eps|epsilon|lambda|psi|delta|theta|xi|eta)(?:_\w+|x|y|cr)?\b"
    r"|\bmuFz\b|\bC_(?:sigma|phi|M\w*)\b|\bN m\b|N/m\^\d|\w\^\d|\b\d+(?:\.\d+)?e[+-]?\d+\b|<=|>="
    r"|=\s*-?inf\b|\(inf\)"
)


@pytest.mark.parametrize("path", PRESETS, ids=_ids(PRESETS))
def test_preset_texts_use_symbols_not_ascii_names(path):
    scn = load_scenario(path)
    for key in ("title", "description", "note"):
        text = scn.meta.get(key, "")
        hits = [m.group(0) for m in ASCII_SYMBOLS.finditer(text)]
        assert not hits, f"{path.name}: meta.{key} spells {hits} in ASCII; write σy, ϕγ, χγ, μFz, N·m, 10⁵, ∞"
        # a minus sign, not a hyphen, before a number (e.g. Mz = −22.2 N·m)
        assert not re.search(r"= -\d", text), f"{path.name}: meta.{key} has '= -<number>'; use '−'"


def test_ascii_symbol_scan_catches_the_old_spellings():
    for bad in ("sigma_y = 0.1", "mu Fz", "muFz", "chi_gamma = 0.9", "phi = 3", "52.6 N m", "3e4 N",
                "k = 2.67e7 N/m^3", "a^2 <= b", "mu = inf", "C_sigma", "sigmay", "phi_cr"):  # fmt: skip
        assert ASCII_SYMBOLS.search(bad), bad
    for good in ("σy = 0.1", "μFz", "χγ = 0.9", "ϕ = 3 1/m", "52.6 N·m", "3·10⁴ N", "a² ≤ b", "μ = ∞",
                 "Table 6.1", "Fig. 5.3", "much", "multiple", "etc.", "chief"):  # fmt: skip
        assert not ASCII_SYMBOLS.search(good), good


def test_preset_titles_are_read_once_while_the_file_is_unchanged(tmp_path, monkeypatch):
    """Every tab that connects lists the presets: a file is parsed once per process until it
    changes (size or modification time), and a changed file shows its new title."""
    import os

    from patchviz import scenario as scenario_module
    from patchviz.presets import PresetEntry, preset_title

    path = tmp_path / "mine.toml"
    path.write_text('[meta]\ntitle = "First title"\n')
    entry = PresetEntry("user: mine", path, user=True)
    reads = []
    real = scenario_module.read_scenario_dict

    def counted(p, kind="scenario"):
        reads.append(p)
        return real(p, kind)

    monkeypatch.setattr(scenario_module, "read_scenario_dict", counted)
    assert preset_title(entry) == "user: First title"
    assert preset_title(entry) == "user: First title"
    assert len(reads) == 1
    path.write_text('[meta]\ntitle = "A second, longer title"\n')
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert preset_title(entry) == "user: A second, longer title"
    assert len(reads) == 2
    path.write_text("not toml [")
    assert preset_title(entry) == "user: mine"  # a broken file is listed under its name
    path.unlink()
    assert preset_title(entry) == "user: mine"
