"""The "beyond the book" presets: each loads, uses the law it is about, and its note quotes
only numbers patchviz computes (recomputed here)."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from patchviz import api
from patchviz.core import closed
from patchviz.core.steady import solve_numerical
from patchviz.scenario import load_scenario

ROOT = pathlib.Path(__file__).resolve().parents[1] / "presets"


def _load(name: str):
    return load_scenario(ROOT / f"beyond_{name}.toml")


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


def test_every_beyond_preset_names_its_group():
    paths = sorted(ROOT.glob("beyond_*.toml"))
    assert len(paths) == 5
    for p in paths:
        assert load_scenario(p).meta["reference"].startswith("Beyond the book")


def test_uniform_pressure_note():
    s = _load("uniform_pressure")
    assert s.tyre.pressure.name == "uniform"
    r = api.solve(s)
    assert r.method == "closed_form"
    par = closed.translational(s.tyre.replace(pressure=None), 0.0, s.slip.sigma_y)
    muFz = s.tyre.mu * s.tyre.Fz
    su = s.tyre.mu * s.tyre.Fz / (2.0 * s.tyre.C_sigma)
    note = s.meta["note"]
    for text in (f"σu = μFz/(2Cσ) = {su:g}", f"Fy = {float(r.Fy):.0f} N ({_pct(float(r.Fy) / muFz)} of μFz)",
                 f"against {float(par.Fy):.0f} N ({_pct(float(par.Fy) / muFz)})",
                 f"Mz = {float(r.Mz):.1f} N·m against {float(par.Mz):.1f} N·m".replace("-", "−"),
                 f"ξS = {2e3 * s.tyre.a * su / s.slip.sigma_y:.0f} mm"):  # fmt: skip
        assert text in note, text


def test_bimodal_pressure_note():
    s = _load("bimodal_pressure")
    r = api.solve(s)
    assert any("Assumption 3.1.2" in n for n in r.notes)
    j = int(np.argmin(np.abs(r.grid.eta)))
    sl = ~r.fields.adhesion[j]
    zones = int(np.sum(sl[1:] & ~sl[:-1]) + sl[0])
    assert zones >= 2
    par = closed.translational(s.tyre.replace(pressure=None), 0.0, s.slip.sigma_y)
    muFz = s.tyre.mu * s.tyre.Fz
    note = s.meta["note"]
    for text in (f"{zones} sliding zones", f"Fy = {float(r.Fy):.0f} N ({_pct(float(r.Fy) / muFz)} of μFz)",
                 f"against {float(par.Fy):.0f} N for the parabola"):  # fmt: skip
        assert text in note, text


def test_static_kinetic_note():
    s = _load("static_kinetic")
    law = s.tyre.friction
    assert (law.name, law.mu_s, law.mu_k) == ("static_kinetic", 1.0, 0.7)
    note = s.meta["note"]
    sc = 3.0 * law.mu_s * s.tyre.Fz / s.tyre.C_sigma
    assert f"σcr,s = {sc:g}" in note
    assert f"= {2e3 * s.tyre.a * (1 - s.slip.sigma_y / sc):.0f} mm" in note
    for sy, fmt in ((0.1, "= {:.0f} N at σy = 0.1"), (0.2, "{:.0f} N at 0.2"), (0.3, "μkFz = {:.0f} N")):
        fy = float(closed.closed_form(s.tyre, 0.0, sy, 0.0).Fy)
        assert fmt.format(fy) in note, fmt.format(fy)
    assert api.solve(s).method == "closed_form"


def test_speed_dependence_note():
    s = _load("speed_dependence")
    assert s.tyre.friction.name == "velocity" and s.slip.Vr == 10.0
    note = s.meta["note"]
    for vr, fmt in (
        (2.0, "Fy = {:.0f} N at Vr = 2 m/s"),
        (10.0, "{:.0f} N at 10 m/s"),
        (30.0, "{:.0f} N at 30 m/s"),
    ):
        fy = float(
            solve_numerical(s.tyre, 0.0, s.slip.sigma_y, 0.0, n_xi=100, n_eta=40, fields=False, Vr=vr).Fy
        )
        assert fmt.format(fy) in note, fmt.format(fy)
    assert float(api.solve(s).Fy) == pytest.approx(
        float(solve_numerical(s.tyre, 0.0, 0.2, 0.0, fields=False, Vr=10.0).Fy), rel=1e-12
    )


def test_transient_in_time_note():
    s = _load("transient_time")
    note = s.meta["note"]
    fs = float(api.solve(s).Fy)
    assert f"steady {fs:.0f} N" in note
    for vr in (10.0, 20.0):
        sc = s.with_overrides([f"slip.Vr={vr}"])
        run = api.solve_transient(sc)
        fy, t = run.models["full_contact_patch"]["Fy"], run.t
        np.testing.assert_allclose(t, run.s / vr)
        i = int(np.nonzero(fy >= 0.63 * fs)[0][0])
        t63 = float(np.interp(0.63 * fs, [fy[i - 1], fy[i]], [t[i - 1], t[i]]))
        assert f"t = {t63 * 1e3:.1f} ms at Vr = {vr:.0f} m/s" in note
