"""The view plan: one pure decision of what a state shows, used by the explorer and every export.

Unit tests of :func:`patchviz.viz.viewplan.plan_view` and :func:`plot_data` (keys, order,
markers, overlays, the sweep cache), and the end-to-end check the plan exists for: for the same
state, the explorer's tab and its export hold exactly the same plots (classic, exact theory,
spin, transient), and the headless export of a scenario file too.
"""

from __future__ import annotations

import io
import zipfile

import pytest
from support.explorer import connect_session, control, settle

from patchviz import api, sweeps
from patchviz.app.server import ExplorerServer
from patchviz.export.bundle import export_files, headless_state
from patchviz.scenario import load_scenario
from patchviz.viz import viewplan
from patchviz.viz.viewplan import DRAG, REST, STEADY_KEYS, TRANSIENT_KEYS, SweepCache, plan_view, plot_data

TIMEOUT = 90.0
BASE = ("friction_circle", "lateral_Fy", "lateral_Mz", "longitudinal_Fx", "longitudinal_Mz", "gough")


def _small(name: str, grid=(30, 8)):
    return load_scenario(name).with_solve(grid=list(grid))


def test_plan_of_the_default_state():
    scn = _small("default")
    r = api.solve(scn)
    plan = plan_view(scn, r)
    assert plan.keys == BASE
    assert plan.definition == "theoretical" and plan.lats[0] == scn.slip.sigma_y
    assert len(plan.lats) == len(plan.lons) == 4  # the current curve and three references
    by = {p.key: p for p in plan.plots}
    assert by["lateral_Fy"].marker == (scn.slip.sigma_y, float(r.Fy))
    assert by["gough"].marker == (float(r.Fy), float(r.Mz))
    assert not any(p.overlay for p in plan.plots)
    pd = plot_data(plan, DRAG)
    assert tuple(pd) == BASE
    assert pd["lateral_Fy"].marker_series_index is not None


def test_pure_spin_puts_the_spin_plots_first_and_geometrical_slips_use_turn_spin():
    scn = _small("presets/fig_3_6.toml")
    plan = plan_view(scn, api.solve(scn))
    assert plan.keys[:2] == ("spin_Fy", "spin_Mz") and set(plan.keys) == set(STEADY_KEYS)
    assert plan.spin_x == scn.slip.phi
    g = scn.with_slip("geometrical", kappa_x=0.0, alpha_deg=2.0, gamma_deg=0.0, phi_psi=4.0)
    gp = plan_view(g, api.solve(g))
    assert gp.definition == "geometrical" and gp.spin_x == 4.0 and gp.keys[-2:] == ("spin_Fy", "spin_Mz")


def test_exact_theory_overlays_the_classic_curves():
    scn = _small("presets/fig_5_3.toml", (20, 8))
    plan = plan_view(scn, api.solve(scn))
    assert {p.key for p in plan.plots if p.overlay} == {"friction_circle", "longitudinal_Mz"}
    pd = plot_data(plan, DRAG)
    fc = pd["friction_circle"]
    assert "dashed" in fc.styles and any(lab.endswith("(classic)") for lab in fc.labels)


def test_transient_plan_adds_the_curves_against_s_bar():
    scn = _small("presets/fig_4_1.toml", (20, 6))
    run = api.solve_transient(scn)
    steady = scn.replace(transient=None)
    plan = plan_view(steady, api.solve(steady), run=run, s_bar=1.0)
    assert plan.keys[-3:] == TRANSIENT_KEYS and plan.scenario.transient is None
    pd = plot_data(plan, REST)
    assert set(TRANSIENT_KEYS) <= set(pd)
    fy = pd["transient_Fy"]
    assert fy.x_label == "s̄ = s/2a (-)" and fy.labels[fy.marker_series_index] == "current s̄"


def test_the_cache_resweeps_only_what_a_slider_changes(monkeypatch):
    calls: dict[str, int] = {}
    for name in ("friction_circle", "lateral_curves", "longitudinal_families"):
        real = getattr(sweeps, name)

        def counted(*a, _real=real, _name=name, **k):
            calls[_name] = calls.get(_name, 0) + 1
            return _real(*a, **k)

        monkeypatch.setattr(sweeps, name, counted)
    cache = SweepCache()
    scn = _small("default")
    plot_data(plan_view(scn, api.solve(scn)), DRAG, cache)
    assert calls == {"friction_circle": 1, "lateral_curves": 1, "longitudinal_families": 1}
    plot_data(plan_view(scn, api.solve(scn)), DRAG, cache)  # nothing changed: no sweep
    assert calls == {"friction_circle": 1, "lateral_curves": 1, "longitudinal_families": 1}
    moved = scn.replace_slip(sigma_y=0.2)  # σy: the curves of constant σx stay
    plot_data(plan_view(moved, api.solve(moved)), DRAG, cache)
    assert calls == {"friction_circle": 2, "lateral_curves": 1, "longitudinal_families": 2}
    other = moved.with_tyre(Fz=2000.0)  # the tyre changed: every family again
    plot_data(plan_view(other, api.solve(other)), DRAG, cache)
    assert calls == {"friction_circle": 3, "lateral_curves": 2, "longitudinal_families": 3}


def test_a_family_the_scenario_does_not_admit_is_left_out_with_a_note(monkeypatch):
    def refuse(*a, **k):
        raise ValueError("spin sweep out of range")

    monkeypatch.setattr(viewplan.sweeps, "spin_curves", refuse)
    scn = _small("presets/fig_3_6.toml")
    notes: list[str] = []
    pd = plot_data(plan_view(scn, api.solve(scn)), DRAG, notes=notes)
    assert set(pd) == set(BASE) and len(notes) == 1 and "spin_Fy, spin_Mz" in notes[0]


@pytest.mark.parametrize("preset", ["default", "fig_3_6", "fig_5_3", "fig_4_1"])
def test_headless_export_holds_the_plan_plots(preset):
    scn = _small(preset if preset == "default" else f"presets/{preset}.toml", (20, 8))
    state = headless_state(scn)
    files = export_files(state, ["plots_png"])
    got = {n[len("plots/") : -len(".png")] for n in files if n.startswith("plots/")}
    if scn.transient is None:
        plan = plan_view(scn, state.result)
    else:
        steady = scn.replace(transient=None)
        plan = plan_view(steady, api.solve(steady), run=state.run, s_bar=state.s_bar)
    assert got == set(plan.keys)


@pytest.fixture()
def app(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    server = ExplorerServer(load_scenario("default").with_solve(grid=[30, 8]), port=0)
    yield server
    server.stop()


def _export_plot_names(c, session) -> set[str]:
    for label in ("3D view (PNG, your camera)", "Scene (GLB)", "Scenario file (TOML + JSON)",
                  "Data (CSV: fields and curves)"):  # fmt: skip
        c.set_gui_value(control(c, label).uuid, False)
    assert c.wait_for(
        lambda: not session.export.h["view"].value and not session.export.h["csv"].value, TIMEOUT
    )
    session.export.last_path = None
    c.click_button(control(c, "Export").uuid)
    assert c.wait_for(lambda: session.export.last_path is not None and not session.export.busy, TIMEOUT)
    assert session.export.last_error is None
    names = zipfile.ZipFile(io.BytesIO(session.export.last_zip)).namelist()
    return {n[len("plots/") : -len(".png")] for n in names if n.startswith("plots/") and n.endswith(".png")}


@pytest.mark.parametrize("preset", ["fig_3_6", "fig_5_3", "fig_4_1"])
def test_the_export_of_a_tab_holds_exactly_the_plots_the_tab_shows(app, preset):
    c, session, _ = connect_session(app, TIMEOUT, scene=False)
    try:
        entry = next(p for p in session._presets if p.path.stem == preset)
        before = session.renders
        c.set_gui_value(control(c, "Preset").uuid, session.preset_title(entry.label))
        title = load_scenario(entry.path).title
        assert c.wait_for(lambda: session.scenario.title == title, TIMEOUT)
        assert c.wait_for(
            lambda: session.renders > before and session.last_rendered_serial == session._serial,
            TIMEOUT,
        )  # the preset's own frame (at rest) has been drawn
        settle(c, session)
        shown = set(session.plot_keys)
        visible = {k for k, h in session._plots.items() if h.visible}
        assert visible == shown - set(TRANSIENT_KEYS)
        if preset == "fig_4_1":
            assert set(TRANSIENT_KEYS) <= shown  # the transient mode shows its curves too
        if preset == "fig_3_6":
            assert {"spin_Fy", "spin_Mz"} <= shown
        assert _export_plot_names(c, session) == shown
    finally:
        c.close()


def test_frame_cache_computes_a_run_once_for_the_tabs_that_wait_for_it():
    import threading
    import time as _time
    from pathlib import Path

    from patchviz.scenario import load_scenario
    from patchviz.viz.viewplan import FrameCache

    ROOT = Path(__file__).resolve().parents[1]
    cache = FrameCache()
    scn = load_scenario(ROOT / "presets" / "fig_4_1.toml")
    twins = [load_scenario(ROOT / "presets" / "fig_4_1.toml") for _ in range(6)]  # equal, not the same
    assert all(t == scn and t is not scn for t in twins)
    builds = []

    def build():
        builds.append(1)
        _time.sleep(0.2)
        return object()

    got = []
    threads = [threading.Thread(target=lambda t=t: got.append(cache.run(t, build))) for t in twins]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(builds) == 1 and len(got) == 6 and all(g is got[0] for g in got)
    assert cache.run(scn, build) is got[0] and len(builds) == 1
    # a failed run: the next tab computes it itself
    other = scn.with_overrides(["slip.sigma_y=0.05"])

    def fail():
        raise ValueError("no")

    with pytest.raises(ValueError):
        cache.run(other, fail)
    assert cache.run(other, build) is not got[0] and len(builds) == 2
    # frames: the same scenario object, grid and display
    f1 = cache.get(scn, (10, 4), "d", lambda: ("r", "s"))
    assert cache.get(scn, [10, 4], "d", lambda: ("x", "y")) is f1
    assert cache.get(twins[0], (10, 4), "d", lambda: ("x", "y")) == ("x", "y")  # another object
