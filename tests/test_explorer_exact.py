"""Headless tests of the explorer's exact theory (Ch. 5): the theory switch, camber and turn spin
as separate controls, the scene's trajectories, domains and wheel, the presets of Figs. 5.2-5.4,
the admissibility notifications and the classic/exact overlay of the Gough plots."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.explorer import connect_session, control, explorer_app, settle
from support.viser_client import ViserTestClient

from patchviz.app.server import ExplorerServer

TIMEOUT = 60.0
EXACT = "exact (Ch. 5)"


app = explorer_app  # the fixture of support.explorer


def connect(app: ExplorerServer) -> tuple[ViserTestClient, object]:
    c, session, _ = connect_session(app, TIMEOUT)
    return c, session


def visible(c: ViserTestClient, label: str) -> bool:
    return bool(control(c, label).props.get("visible", True))


def test_theory_switch_scene_controls_and_readout(app):
    c, session = connect(app)
    try:
        names = set(c.scene_names())
        assert "/patch/wheel/rim" in names and "/patch/trajectories" not in names  # classic
        assert visible(c, "ϕ spin (1/m)") and not visible(c, "ϕγ camber spin (1/m)")
        c.set_gui_value(control(c, "Theory").uuid, EXACT)
        assert c.wait_for(lambda: session.last_result.theory == "exact", timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario.solve.theory == "exact"
        names = set(c.scene_names())
        for n in ("/patch/trajectories", "/patch/domains/P1", "/patch/wheel/rim", "/patch/wheel/axis"):
            assert n in names, n
        assert not visible(c, "ϕ spin (1/m)")
        assert visible(c, "ϕγ camber spin (1/m)") and visible(c, "ϕψ turn spin (1/m)")
        # camber and turn spin separately: P2 and P3 appear with a large camber spin
        c.set_gui_value(control(c, "ϕγ camber spin (1/m)").uuid, 3.0)
        c.set_gui_value(control(c, "ϕψ turn spin (1/m)").uuid, 0.5)
        assert c.wait_for(
            lambda: (
                session.scenario.slip.phi_psi == pytest.approx(0.5)
                and float(session.last_result.phi_gamma) == pytest.approx(3.0)
            ),
            timeout=TIMEOUT,
        )
        settle(c, session)
        assert session.scenario.slip.phi_gamma == pytest.approx(3.0)
        names = set(c.scene_names())
        assert {"/patch/domains/P2", "/patch/domains/P3", "/patch/camber_centre"} <= names
        html = next(
            g.props["content"] for g in c.gui_components() if "route" in str(g.props.get("content", ""))
        )
        assert "ϕγ camber spin" in html and "3 1/m" in html
        # χγ = ϕγ/ϕ (1.8); no camber angle: the scenario gives no Rr, εγ of a wheel (1.12b)
        assert "χγ camber ratio" in html and "0.857" in html and "γ camber<" not in html
        # back to classic: the camber survives in the scenario (total ϕ, same split)
        c.set_gui_value(control(c, "Theory").uuid, "classic")
        assert c.wait_for(lambda: session.last_result.theory == "classic", timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario.slip.phi == pytest.approx(3.5)
        assert session.scenario.slip.phi_gamma == pytest.approx(3.0)
        assert c.gui_value(control(c, "ϕ spin (1/m)").uuid) == pytest.approx(3.5)
        assert "/patch/domains/P1" not in c.scene_names()
        for node in c.scene_nodes():
            for v in node.props.values():
                if isinstance(v, np.ndarray) and v.dtype.kind == "f":
                    assert np.all(np.isfinite(v)), node.name
    finally:
        c.close()


def test_fig_5_2_preset_domains_overlay_equations_and_saving(app, tmp_path):
    c, session = connect(app)
    try:
        c.set_gui_value(control(c, "Preset").uuid, session.preset_title("fig_5_2"))
        assert c.wait_for(lambda: session.last_result.theory == "exact", timeout=TIMEOUT)
        settle(c, session)
        assert c.gui_value(control(c, "Theory").uuid) == EXACT
        names = set(c.scene_names())
        for n in ("/patch/domains/P1", "/patch/domains/P2", "/patch/domains/P3", "/patch/trajectories",
                  "/patch/camber_centre", "/patch/labels/domains/P2", "/patch/wheel/rim"):  # fmt: skip
            assert n in names, n
        assert c.gui_value(control(c, "ϕγ camber spin (1/m)").uuid) == pytest.approx(3.0)
        htmls = [g.props.get("content", "") for g in c.find_gui(lambda g: g.type == "GuiHtmlMessage")]
        assert any('data-eq="exact_closed_form"' in m and "(5.16)" in m for m in htmls)
        # classic (dashed) against exact curves on the friction circle and the Mz-σx plot
        plots = {str(p.props.get("title", "")): p for p in c.uplots()}
        fc = next(p for t, p in plots.items() if t.startswith("Friction circle"))
        mzx = next(p for t, p in plots.items() if "against longitudinal slip" in t and "moment" in t)
        for p in (fc, mzx):
            labels = [s.get("label", "") for s in p.props["series"]]
            assert any(lab.endswith("(exact)") or "(exact)" in lab for lab in labels)
            assert any("(classic)" in lab for lab in labels)
            assert any("dash" in s for s in p.props["series"] if "(classic)" in s.get("label", ""))
            assert len(p.props["data"]) == len(p.props["series"])
        # saving keeps the theory
        c.set_gui_value(control(c, "Name for saving").uuid, "mine")
        c.click_button(control(c, "Save preset").uuid)
        assert c.wait_for(lambda: any(n.title == "Preset saved" for n in c.notifications()), timeout=TIMEOUT)
        from patchviz.scenario import load_scenario

        saved = load_scenario(tmp_path / "home" / "presets" / "mine.toml")
        assert saved.solve.theory == "exact" and saved.slip.phi_gamma == pytest.approx(3.0)
    finally:
        c.close()


def test_inadmissible_exact_inputs_notify_and_keep_the_state(app):
    c, session = connect(app)
    try:
        c.set_gui_value(control(c, "Thin tyre (line model, Sect. 3.4)").uuid, True)
        assert c.wait_for(lambda: session.scenario.tyre.thin, timeout=TIMEOUT)
        settle(c, session)
        before = session.scenario
        c.set_gui_value(control(c, "Theory").uuid, EXACT)
        assert c.wait_for(lambda: any("thin" in n.body for n in c.notifications()), timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario == before and session.last_result.theory == "classic"
        assert c.gui_value(control(c, "Theory").uuid) == "classic"
        # the cambering centre inside the patch, |ϕγ| b >= 1 (5.27)
        c.set_gui_value(control(c, "Thin tyre (line model, Sect. 3.4)").uuid, False)
        c.set_gui_value(control(c, "Theory").uuid, EXACT)
        assert c.wait_for(lambda: session.scenario.solve.theory == "exact", timeout=TIMEOUT)
        settle(c, session)
        before = session.scenario
        n0 = len(c.notifications())
        c.set_gui_value(control(c, "ϕγ camber spin (1/m)").uuid, 25.0)
        assert c.wait_for(
            lambda: any("phi_gamma" in n.body and "1/b" in n.body for n in c.notifications()[n0:]),
            timeout=TIMEOUT,
        )
        settle(c, session)
        assert session.scenario == before
        assert c.gui_value(control(c, "ϕγ camber spin (1/m)").uuid) == pytest.approx(0.0)
    finally:
        c.close()


def test_geometrical_camber_and_exact_transient(app):
    c, session = connect(app)
    try:
        c.set_gui_value(control(c, "Theory").uuid, EXACT)
        c.set_gui_value(control(c, "Slip definition").uuid, "geometrical (κx, α, γ, ϕψ)")
        assert c.wait_for(lambda: session.scenario.slip.definition == "geometrical", timeout=TIMEOUT)
        settle(c, session)
        c.set_gui_value(control(c, "γ camber (deg)").uuid, 20.0)
        # γ from Rr and εγ of the Tyre tab (1.7)
        expect = math.sin(math.radians(20.0)) / 0.3
        assert c.wait_for(lambda: session.scenario.slip.phi_gamma == pytest.approx(expect), timeout=TIMEOUT)
        c.set_gui_value(control(c, "εγ camber reduction (-)").uuid, 0.5)
        assert c.wait_for(
            lambda: session.scenario.slip.phi_gamma == pytest.approx(0.5 * expect), timeout=TIMEOUT
        )
        settle(c, session)
        assert float(session.last_result.phi_gamma) == pytest.approx(0.5 * expect)
        # the exact transient of the full contact patch, with its travelling edge
        c.set_gui_value(control(c, "grid n_ξ (cells per row)").uuid, 40)
        c.set_gui_value(control(c, "grid n_η (rows)").uuid, 12)
        c.set_gui_value(control(c, "two-regime model (6.28)").uuid, False)  # it has no spin (6.52)
        c.set_gui_value(control(c, "Transient mode").uuid, True)
        assert c.wait_for(lambda: session.last_run is not None, timeout=TIMEOUT)
        settle(c, session)
        assert session.last_run.full.theory == "exact"
        c.set_gui_value(control(c, "s̄ = s/2a (-)").uuid, 0.4)
        assert c.wait_for(lambda: "/patch/edges/travelling" in c.scene_names(), timeout=TIMEOUT)
        settle(c, session)
        assert session.last_result.theory == "exact" and "/patch/trajectories" in c.scene_names()
        # a compliant carcass does not go with the exact transient: a notification
        n0 = len(c.notifications())
        c.set_gui_value(control(c, "Compliant carcass").uuid, True)
        assert c.wait_for(
            lambda: any("rigid carcass" in n.body for n in c.notifications()[n0:]), timeout=TIMEOUT
        )
    finally:
        c.close()


def test_ellipse_beyond_its_condition_says_so_in_the_readout(app):
    """Vanishing sliding on the ellipse with a² > b(b + 1/|ϕγ|) (Sect. 5.1.3.2): the closed form
    (5.43) does not hold, the numerical route solves it and the readout says why."""
    c, session = connect(app)
    try:
        c.set_gui_value(control(c, "Shape").uuid, "elliptical")
        c.set_gui_value(control(c, "μ = ∞ (vanishing sliding)").uuid, True)
        c.set_gui_value(control(c, "Theory").uuid, EXACT)
        assert c.wait_for(lambda: session.scenario.solve.theory == "exact", timeout=TIMEOUT)
        c.set_gui_value(control(c, "ϕγ camber spin (1/m)").uuid, 18.0)  # limit b/(a² − b²) = 16 1/m
        assert c.wait_for(lambda: session.scenario.slip.phi_gamma == pytest.approx(18.0), timeout=TIMEOUT)
        settle(c, session)
        r = session.last_result
        assert r.method == "numerical" and r.notes and "a^2 <= b(b + 1/|phi_gamma|)" in r.notes[0]
        html = next(g.props["content"] for g in c.gui_components() if g.kind == "html" and "route" in
                    str(g.props.get("content", "")))  # fmt: skip
        assert "numerical route" in html and "a^2 &lt;= b(b + 1/|phi_gamma|)" in html
    finally:
        c.close()
