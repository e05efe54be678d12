"""Headless tests of the explorer: a websocket client speaking viser's protocol, no browser."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from support.explorer import connect_session, control, explorer_app, settle
from support.viser_client import ViserTestClient

from patchviz.app.server import ExplorerServer

TIMEOUT = 30.0


app = explorer_app  # the fixture of support.explorer


def connect(app: ExplorerServer) -> tuple[ViserTestClient, object]:
    c, session, _ = connect_session(app, TIMEOUT)
    return c, session


slider = control


def readout(c: ViserTestClient) -> str:
    htmls = [g.props.get("content", "") for g in c.gui_components() if g.kind == "html"]
    return next((h for h in htmls if "Fy" in h and "route" in h), "")


def test_controls_plots_and_scene_exist(app):
    c, session = connect(app)
    try:
        labels = {g.label for g in c.gui_components() if g.label}
        expected = (
            "Slip definition|σx longitudinal (-)|σy lateral (-)|κx longitudinal (-)|α slip angle (deg)|"
            "ϕ spin (1/m)|γ camber (deg)|ϕψ turn spin (1/m)|μ friction (-)|Fz load (N)|Shape|"
            "a half-length (m)|b half-width (m)|Cσ slip stiffness (N)|k tread stiffness (N/m³)|"
            "ky/kx anisotropy (-)|Method|grid n_ξ (cells per row)|grid n_η (rows)|Surface|"
            "Friction bound μqz|Pressure qz|Bristles (root → tip)|Edges|Reset|Preset|Save preset"
        ).split("|")
        for lab in expected:
            assert lab in labels, lab
        assert len(c.uplots()) >= 7
        names = set(c.scene_names())
        nodes = "surface bound bristles edges/sliding edges/leading force".split()
        for n in [f"/patch/{x}" for x in nodes] + ["/road/plane", "/road/outline", "/road/axes"]:
            assert n in names, n
        html = readout(c)
        assert "2111 N" in html and "closed form" in html
        # nothing non-finite was sent: every float array of every scene node is finite
        for node in c.scene_nodes():
            for v in node.props.values():
                if isinstance(v, np.ndarray) and v.dtype.kind == "f":
                    assert np.all(np.isfinite(v)), node.name
    finally:
        c.close()


def test_changing_a_control_changes_scene_plots_and_readout(app):
    c, session = connect(app)
    try:
        glb0 = bytes(c.scene_node("/patch/surface").props.get("glb_data", b""))
        plots0 = [np.array(p.props["data"][1], copy=True) for p in c.uplots()]
        fy0 = float(session.last_result.Fy)
        mark = c.mark()
        c.set_gui_value(slider(c, "σy lateral (-)").uuid, 0.2)
        assert c.wait_for(lambda: abs(float(session.last_result.Fy) - fy0) > 1.0, timeout=TIMEOUT)
        settle(c, session)
        # the full-resolution frame follows the coarse one after the rest
        assert session.last_result.grid.n_xi == 100 and session.last_result.grid.n_eta == 40
        th = 0.2 / 0.3
        assert float(session.last_result.Fy) == pytest.approx(3000 * (1 - (1 - th) ** 3), rel=1e-9)
        assert bytes(c.scene_node("/patch/surface").props.get("glb_data", b"")) != glb0
        plots1 = [np.array(p.props["data"][1], copy=True) for p in c.uplots()]
        assert any(
            a.shape != b.shape or not np.allclose(a, b, equal_nan=True) for a, b in zip(plots0, plots1)
        )
        assert "2889 N" in readout(c)
        types = {m.type for m in c.messages_since(mark)}
        assert "GuiUpdateMessage" in types
    finally:
        c.close()


def test_two_clients_are_independent(app):
    a, sa = connect(app)
    b, sb = connect(app)
    try:
        assert sa is not sb
        fy_b = float(sb.last_result.Fy)
        html_b = readout(b)
        a.set_gui_value(slider(a, "σy lateral (-)").uuid, -0.15)
        a.set_gui_value(slider(a, "μ friction (-)").uuid, 0.6)
        assert a.wait_for(lambda: float(sa.last_result.Fy) < 0, timeout=TIMEOUT)
        settle(a, sa)
        settle(b, sb)
        assert float(sb.last_result.Fy) == fy_b
        assert sb.scenario.slip.sigma_y == pytest.approx(0.1)
        assert sb.scenario.tyre.mu == 1.0
        assert readout(b) == html_b
        assert sa.scenario.tyre.mu == pytest.approx(0.6)
        assert b.gui_value(slider(b, "σy lateral (-)").uuid) == pytest.approx(0.1)
    finally:
        a.close()
        b.close()


def test_tabs_that_open_on_the_start_scenario_share_its_first_frame(app):
    """The first frame of every tab (and Reset) is solved, built and swept once per process;
    a tab that moves on solves its own, and coming back by Reset takes the shared frame again."""
    a, sa = connect(app)
    b, sb = connect(app)
    try:
        settle(a, sa)
        settle(b, sb)
        assert sa.scenario is app.scenario and sb.scenario is app.scenario
        assert sa.last_result is sb.last_result  # one solve for both tabs
        assert readout(a) == readout(b)
        plots_a = {k: h.data for k, h in sa._plots.items() if h.visible}
        plots_b = {k: h.data for k, h in sb._plots.items() if h.visible}
        assert plots_a.keys() == plots_b.keys() and plots_a
        for k in plots_a:
            assert all(np.array_equal(x, y, equal_nan=True) for x, y in zip(plots_a[k], plots_b[k])), k
        a.set_gui_value(slider(a, "μ friction (-)").uuid, 0.6)
        assert a.wait_for(lambda: sa.scenario.tyre.mu == pytest.approx(0.6), timeout=TIMEOUT)
        settle(a, sa)
        assert sa.last_result is not sb.last_result
        assert float(sa.last_result.Fy) != float(sb.last_result.Fy)
        a.click_button(a.gui_by_label("Reset").uuid)
        assert a.wait_for(lambda: sa.scenario is app.scenario, timeout=TIMEOUT)
        settle(a, sa)
        assert sa.last_result is sb.last_result
        assert readout(a) == readout(b)
    finally:
        a.close()
        b.close()


def test_disconnect_frees_the_session(app):
    c, session = connect(app)
    worker_thread = session.worker._thread
    c.close()
    deadline = time.monotonic() + TIMEOUT
    while app.sessions and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not app.sessions
    worker_thread.join(5.0)
    assert not worker_thread.is_alive()
    assert session.writer.names == () and session._plots == {}


def test_bad_input_notifies_and_keeps_the_state(app):
    c, session = connect(app)
    try:
        before = session.scenario
        c.set_gui_value(slider(c, "Cσ slip stiffness (N)").uuid, -5.0)
        assert c.wait_for(lambda: any("C_sigma" in n.body for n in c.notifications()), timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario == before
        assert c.gui_value(slider(c, "Cσ slip stiffness (N)").uuid) == pytest.approx(3.0e4)
        # a combination the theory does not admit: the thin-tyre model on an ellipse
        c.set_gui_value(slider(c, "Thin tyre (line model, Sect. 3.4)").uuid, True)
        assert c.wait_for(lambda: session.scenario.tyre.thin, timeout=TIMEOUT)
        settle(c, session)
        c.set_gui_value(slider(c, "Shape").uuid, "elliptical")
        assert c.wait_for(lambda: any("thin" in n.body for n in c.notifications()), timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario.tyre.shape == "rectangular"
        assert c.gui_value(slider(c, "Shape").uuid) == "rectangular"
        assert math.isfinite(float(session.last_result.Fy))
    finally:
        c.close()


def test_presets_load_and_bad_preset_keeps_state(app, tmp_path):
    udir = tmp_path / "home" / "presets"
    udir.mkdir(parents=True)
    (udir / "broken.toml").write_text("schema_version = 1\n[tyre\n", encoding="utf-8")
    c, session = connect(app)
    try:
        preset = slider(c, "Preset")
        options = preset.props["options"]
        titles = {session.preset_title(n) for n in ("default", "fig_3_5", "user: broken")}
        assert titles <= set(options) and "fig_3_5" not in options  # titles, not file names
        assert session.preset_title("fig_3_5").startswith("Fig. 3.5")
        c.set_gui_value(preset.uuid, session.preset_title("fig_3_5"))
        assert c.wait_for(lambda: session.scenario.tyre.thin, timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario.slip.phi == pytest.approx(15.0)
        assert float(session.last_result.Fy) == pytest.approx(3000 * math.sqrt(2 / (1 + 15 / 4)), rel=1e-9)
        assert c.gui_value(slider(c, "ϕ spin (1/m)").uuid) == pytest.approx(15.0)
        assert c.gui_value(slider(c, "Thin tyre (line model, Sect. 3.4)").uuid) is True
        before = session.scenario
        c.set_gui_value(preset.uuid, session.preset_title("user: broken"))
        assert c.wait_for(lambda: any("broken.toml" in n.body for n in c.notifications()), timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario == before
    finally:
        c.close()


def test_save_preset_stays_in_the_user_folder(app, tmp_path):
    c, session = connect(app)
    try:
        c.set_gui_value(slider(c, "σy lateral (-)").uuid, 0.17)
        assert c.wait_for(lambda: session.scenario.slip.sigma_y == pytest.approx(0.17), timeout=TIMEOUT)
        c.set_gui_value(slider(c, "Name for saving").uuid, "../../evil name")
        c.click_button(slider(c, "Save preset").uuid)
        assert c.wait_for(lambda: any(n.title == "Preset saved" for n in c.notifications()), timeout=TIMEOUT)
        saved = list((tmp_path / "home" / "presets").glob("*.toml"))
        assert [p.name for p in saved] == ["evil_name.toml"]
        from patchviz.scenario import load_scenario

        assert load_scenario(saved[0]).slip.sigma_y == pytest.approx(0.17)
        assert c.wait_for(
            lambda: any(o.startswith("user: ") for o in slider(c, "Preset").props["options"]), timeout=TIMEOUT
        )
    finally:
        c.close()


def test_slip_definition_switch_keeps_the_operating_point(app):
    c, session = connect(app)
    try:
        c.set_gui_value(slider(c, "σx longitudinal (-)").uuid, 0.1)
        assert c.wait_for(lambda: session.scenario.slip.sigma_x == pytest.approx(0.1), timeout=TIMEOUT)
        settle(c, session)
        fy = float(session.last_result.Fy)
        c.set_gui_value(slider(c, "Slip definition").uuid, "practical (κx, α, ϕ)")
        assert c.wait_for(lambda: session.scenario.slip.definition == "practical", timeout=TIMEOUT)
        settle(c, session)
        assert session.scenario.slip.sigma_x == pytest.approx(0.1, rel=1e-9)
        assert session.scenario.slip.sigma_y == pytest.approx(0.1, rel=1e-9)
        assert float(session.last_result.Fy) == pytest.approx(fy, rel=1e-9)
        assert c.gui_value(slider(c, "κx longitudinal (-)").uuid) == pytest.approx(0.1 / 0.9, rel=1e-6)
    finally:
        c.close()


def test_transient_mode_scrub_step_play_and_recompute_only_on_input(app):
    c, session = connect(app)
    try:
        c.set_gui_value(slider(c, "Compliant carcass").uuid, True)
        assert c.wait_for(lambda: not session.scenario.tyre.rigid_carcass, timeout=TIMEOUT)
        settle(c, session)
        c.set_gui_value(slider(c, "Transient mode").uuid, True)
        assert c.wait_for(lambda: session.last_run is not None, timeout=TIMEOUT)
        settle(c, session)
        run = session.last_run
        assert set(run.models) == {"full_contact_patch", "two_regime"}
        assert session.last_result.method == "transient"
        s_uuid = slider(c, "s̄ = s/2a (-)").uuid
        a2 = 2 * session.scenario.tyre.a
        c.set_gui_value(s_uuid, 0.4)
        assert c.wait_for(lambda: session.last_rendered_serial > 0, TIMEOUT)
        settle(c, session)
        assert session.last_run is run  # scrubbing shows stored results
        expect = float(np.interp(0.4 * a2, run.full.s, run.full.Fy))
        assert float(session.last_result.Fy) == pytest.approx(expect, rel=1e-9)
        assert "/patch/edges/travelling" in c.scene_names()  # 0 < s < 2a
        assert any("σ′" in m for m in c.markdown_texts())
        transient_plots = [p for p in c.uplots() if "against s̄" in str(p.props.get("title", ""))]
        assert len(transient_plots) == 3
        c.click_button(slider(c, "Step forward (→)").uuid)
        assert c.wait_for(lambda: c.gui_value(s_uuid) > 0.4, TIMEOUT)
        settle(c, session)
        assert session.last_run is run
        # play from 0: the timeline advances by itself
        c.set_gui_value(s_uuid, 0.0)
        settle(c, session)
        c.click_button(slider(c, "Play / pause (space)").uuid)
        assert c.wait_for(lambda: c.gui_value(s_uuid) > 0.05, TIMEOUT)
        c.click_button(slider(c, "Play / pause (space)").uuid)
        settle(c, session)
        # changing an input recomputes the run
        c.set_gui_value(slider(c, "run length s/2a (-)").uuid, 2.0)
        assert c.wait_for(lambda: session.last_run is not run, TIMEOUT)
        settle(c, session)
        assert session.last_run.scenario.transient.distance == pytest.approx(2.0 * a2)
    finally:
        c.close()


def test_transient_input_programs_ramp_and_sine(app):
    c, session = connect(app)
    try:
        c.set_gui_value(slider(c, "Transient mode").uuid, True)
        assert c.wait_for(lambda: session.last_run is not None, timeout=TIMEOUT)
        c.set_gui_value(slider(c, "Input program").uuid, "ramp")
        assert c.wait_for(lambda: session.last_run.scenario.transient.input is not None, timeout=TIMEOUT)
        settle(c, session)
        inp = session.last_run.scenario.transient.input
        assert inp["s"] == [0.0, pytest.approx(2 * session.scenario.tyre.a)] and inp["sigma_y"] == [0.0, 0.1]
        c.set_gui_value(slider(c, "Input program").uuid, "sine")
        assert c.wait_for(lambda: len(session.last_run.scenario.transient.input["s"]) > 2, timeout=TIMEOUT)
        settle(c, session)
        fy = session.last_run.models["full_contact_patch"]["Fy"]
        assert fy.min() < -100.0 and fy.max() > 100.0  # the force follows the sine both ways
    finally:
        c.close()
