"""`[solve] theory = "exact"` through the scenario, the API, the CLI and the Ch. 5 presets."""

from __future__ import annotations

import json

import numpy as np
import pytest

from patchviz import api
from patchviz.cli import main
from patchviz.core import exact
from patchviz.scenario import default_scenario, dumps_scenario, load_scenario, scenario_from_dict

PRESETS = __import__("pathlib").Path(__file__).resolve().parents[1] / "presets"


def _exact(**slip: float):
    scn = default_scenario().with_solve(theory="exact", grid=[40, 16])
    return scn.replace_slip(**{"sigma_x": 0.0, "sigma_y": 0.0, "phi_gamma": 0.0, "phi_psi": 0.0, **slip})


def test_scenario_round_trip_keeps_the_theory() -> None:
    scn = _exact(sigma_y=0.1, phi_gamma=3.0, phi_psi=0.333)
    back = load_scenario(json.loads(json.dumps(scn.to_dict())))
    assert back.solve.theory == "exact"
    assert dumps_scenario(back) == dumps_scenario(scn)


def test_solve_routes_by_theory_and_keeps_the_spin_split() -> None:
    scn = _exact(sigma_x=0.05, sigma_y=0.1, phi_gamma=3.0, phi_psi=0.333)
    r = api.solve(scn)
    assert r.theory == "exact" and r.model == "exact-march"
    assert float(r.phi_gamma) == 3.0 and float(r.phi_psi) == pytest.approx(0.333)
    direct = exact.solve_exact_numerical(scn.tyre, 0.05, 0.1, 3.0, 0.333, n_xi=40, n_eta=16)
    assert float(r.Fy) == pytest.approx(float(direct.Fy), rel=1e-12)
    # the same total spin split differently gives another answer: the exact theory needs both
    r2 = api.solve(_exact(sigma_x=0.05, sigma_y=0.1, phi_gamma=0.333, phi_psi=3.0))
    assert abs(float(r2.Fy - r.Fy)) > 10.0
    c = api.solve(scn.with_solve(theory="classic"))
    c2 = api.solve(
        _exact(sigma_x=0.05, sigma_y=0.1, phi_gamma=0.333, phi_psi=3.0).with_solve(theory="classic")
    )
    assert float(c.Fy) == pytest.approx(float(c2.Fy), rel=1e-12)
    d = r.to_dict()
    assert d["theory"] == "exact" and d["phi_gamma"] == 3.0


def test_vanishing_sliding_uses_the_closed_form_and_method_choice() -> None:
    scn = _exact(sigma_y=0.1, phi_gamma=3.0).with_tyre(mu=float("inf"))
    assert api.solve(scn).method == "closed_form"
    assert api.solve(scn, method="numerical").method == "numerical"
    with pytest.raises(ValueError, match="vanishing sliding"):
        api.solve(_exact(sigma_y=0.1, phi_gamma=3.0), method="closed_form")


def test_sweep_keeps_the_camber_ratio_of_a_swept_total_spin() -> None:
    scn = _exact(sigma_y=0.05, phi_gamma=2.7, phi_psi=0.3)  # χγ = 0.9
    sw = api.sweep(scn, phi=np.array([1.0, 3.0]))
    np.testing.assert_allclose(sw.result.phi_gamma, [0.9, 2.7])
    np.testing.assert_allclose(sw.result.phi_psi, [0.1, 0.3])
    one = api.solve(scn)
    assert float(sw.Fy[1]) == pytest.approx(float(one.Fy), rel=1e-12)
    sx = api.sweep(scn, sigma_x=np.linspace(-0.2, 0.2, 5))
    assert sx.result.theory == "exact" and sx.shape == (5,)


def test_geometrical_slips_give_the_camber_spin_from_gamma() -> None:
    """ϕγ = (1 − εγ) sin γ / Rr (1.7) feeds the exact kinematics."""
    d = default_scenario().with_solve(theory="exact", grid=[30, 12]).to_dict()
    d["tyre"]["eps_gamma"] = 0.2
    d["slip"] = {
        "definition": "geometrical",
        "kappa_x": 0.0,
        "alpha_deg": 3.0,
        "gamma_deg": 40.0,
        "phi_psi": 0.0,
    }
    scn = scenario_from_dict(d)
    pg = 0.8 * np.sin(np.deg2rad(40.0)) / 0.3
    assert scn.slip.phi_gamma == pytest.approx(pg)
    r = api.solve(scn)
    assert float(r.phi_gamma) == pytest.approx(pg)


def test_inadmissible_combinations_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="tyre.thin = true"):
        api.solve(_exact(phi_gamma=1.0).with_tyre(thin=True))
    with pytest.raises(ValueError, match=r"phi_gamma = 25 .*valid range"):
        api.solve(_exact(phi_gamma=25.0))
    with pytest.raises(ValueError, match="theory"):
        scenario_from_dict({**default_scenario().to_dict(), "solve": {"theory": "kalker"}})


def test_cli_solve_json_and_errors(tmp_path, capsys) -> None:
    f = tmp_path / "e.toml"
    f.write_text(dumps_scenario(_exact(sigma_y=0.1, phi_gamma=3.0, phi_psi=0.333)))
    assert main(["solve", str(f), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["theory"] == "exact" and d["phi_gamma"] == 3.0 and np.isfinite(d["Fy"])
    assert main(["solve", str(f), "--set", "slip.phi_gamma=30"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "phi_gamma = 30" in err[0]


def test_exact_transient_through_the_api() -> None:
    d = _exact(sigma_y=0.1, phi_gamma=3.0, phi_psi=0.333).to_dict()
    d["transient"] = {"distance": 0.25, "models": ["full_contact_patch"], "n_out": 26}
    run = api.solve_transient(scenario_from_dict(d))
    full = run.full
    assert full.theory == "exact"
    st = api.solve(scenario_from_dict(d))
    assert abs(full.Fy[-1] - float(st.Fy)) < 2e-3 * abs(float(st.Fy))
    edges = full.edges_at(0.05)
    assert any(e.kind == "travelling" for e in edges)
    assert not any(e.kind == "travelling" for e in full.edges_at(0.25))
    d["tyre"]["Cx"], d["tyre"]["Cy"] = 6e5, 2.4e5
    with pytest.raises(ValueError, match="rigid carcass"):
        api.solve_transient(scenario_from_dict(d))


@pytest.mark.parametrize("name", ["fig_5_2", "fig_5_3", "fig_5_4"])
def test_chapter_5_presets(name: str) -> None:
    """Each Ch. 5 preset solves with the exact theory; the book's printed parameters hold
    (ϕ = 3.33 < ϕcr = 4.00 1/m, χγ = 0.9, k = 2.67e7 / 4.52e7 N/m³, Sect. 5.2)."""
    scn = load_scenario(PRESETS / f"{name}.toml").with_solve(grid=[50, 20])
    assert scn.solve.theory == "exact"
    assert scn.meta["reference"] == "Fig. " + name[4:].replace("_", ".")
    sl = scn.slip
    assert sl.phi == pytest.approx(3.333) and sl.phi_gamma / sl.phi == pytest.approx(0.9, abs=1e-3)
    if name == "fig_5_3":
        assert scn.tyre.phi_cr == pytest.approx(4.0)  # "ϕ = 3.33 < ϕcr = 4.00 m⁻¹"
    r = api.solve(scn)
    if name == "fig_5_2":
        assert r.method == "closed_form"
        assert set(np.unique(r.domains)) == {1, 2, 3}
    elif name == "fig_5_3":
        assert scn.tyre.kx == pytest.approx(2.67e7, rel=2e-3)
    else:
        assert scn.tyre.kx == pytest.approx(4.52e7, rel=2e-3)
        assert set(np.unique(r.domains)) == {1}
    assert float(r.Ft) <= scn.tyre.mu * scn.tyre.Fz


@pytest.mark.parametrize(
    "name, values",
    [
        ("fig_5_3", (561.0, 2379.0, 52.7, 664.0, 2405.0, 54.1)),
        ("fig_5_4", (703.0, 2534.0, 33.7, 800.0, 2514.0, 33.4)),
    ],
)
def test_chapter_5_preset_notes_quote_what_patchviz_computes(name: str, values: tuple[float, ...]) -> None:
    scn = load_scenario(PRESETS / f"{name}.toml")
    e, c = api.solve(scn), api.solve(scn.with_solve(theory="classic"))
    got = (float(e.Fx), float(e.Fy), float(e.Mz), float(c.Fx), float(c.Fy), float(c.Mz))
    for v, g in zip(values, got):
        assert g == pytest.approx(v, abs=0.6 if abs(v) > 100 else 0.06)
        assert (f"{v:.0f} N" if abs(v) > 100 else f"{v:.1f} N·m") in scn.meta["note"]
