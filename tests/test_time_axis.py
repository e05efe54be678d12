"""Time, not only distance: a transient's timeline and plots against s̄ = s/2a, s or t = s/Vr
(the view plan shared by the explorer and the exports), the time in the offline playback, and
the compliant carcass's relaxation as a time constant that changes with the rolling speed."""

from __future__ import annotations

import numpy as np
import pytest
from support.explorer import connect_session, control, explorer_app, settle

from patchviz import api
from patchviz.export import bundle, playback
from patchviz.scenario import load_scenario
from patchviz.viz.controls import BY_KEY, ExplorerState, time_axis_of
from patchviz.viz.scene import DisplayOptions
from patchviz.viz.viewplan import (
    REST,
    default_time_axis,
    make_time_axis,
    plan_view,
    plot_data,
    transient_plot_data,
)

app = explorer_app
TIMEOUT = 60.0
TIMED = "presets/beyond_transient_time.toml"


def _small(path: str, grid=(20, 4), **slip):
    scn = load_scenario(path).with_solve(grid=list(grid))
    return scn.with_overrides([("slip", k, v) for k, v in slip.items()]) if slip else scn


@pytest.fixture(scope="module")
def timed_run():
    return api.solve_transient(_small(TIMED))


def test_the_axes_convert_the_distance(timed_run):
    scn = timed_run.scenario  # Vr = 10 m/s, 2a = 0.15 m, a run of 0.6 m = 60 ms
    sb, s, t = (make_time_axis(scn, k) for k in ("s_bar", "s", "t"))
    assert (sb.label, s.label, t.label) == ("s̄ = s/2a (-)", "s (m)", "t (ms)")
    assert sb.of_s(0.3) == pytest.approx(2.0) and s.of_s(0.3) == pytest.approx(0.3)
    assert t.of_s(0.3) == pytest.approx(30.0) and t.Vr == 10.0
    assert t.of_s_bar(1.0) == pytest.approx(15.0) and t.to_s_bar(15.0) == pytest.approx(1.0)
    long = scn.with_overrides([("transient", "distance", 20.0)])  # 2 s: seconds, not ms
    assert make_time_axis(long, "t").label == "t (s)"
    with pytest.raises(ValueError, match=r"time_axis = 'x'.*s_bar, s, t"):
        make_time_axis(scn, "x")
    with pytest.raises(ValueError, match="time_axis"):
        DisplayOptions(time_axis="hours")


def test_a_run_in_time_opens_with_t_and_a_book_run_with_s_bar():
    assert default_time_axis(load_scenario(TIMED)) == "t"
    assert default_time_axis(load_scenario("presets/fig_4_1.toml")) == "s_bar"
    st = ExplorerState.of(load_scenario(TIMED))
    assert time_axis_of(st) == "t" and BY_KEY["time_axis"].get(st) == "time t = s/Vr"
    st = BY_KEY["time_axis"].set(st, "distance s (m)")
    assert st.display.time_axis == "s" and time_axis_of(st) == "s"


@pytest.mark.parametrize(("axis", "label", "end"), [("s_bar", "s̄ = s/2a (-)", 4.0), ("s", "s (m)", 0.6),
                                                    ("t", "t (ms)", 60.0)])  # fmt: skip
def test_the_transient_plots_follow_the_axis(timed_run, axis, label, end):
    steady = timed_run.scenario.replace(transient=None)
    plan = plan_view(steady, api.solve(steady), run=timed_run, s_bar=1.0, time_axis=axis)
    pd = plot_data(plan, REST)["transient_Fy"]
    assert pd.x_label == label and pd.x[-1] == pytest.approx(end)
    cursor = float(pd.x[np.nonzero(np.isfinite(pd.ys[pd.marker_series_index]))[0][0]])
    assert cursor == pytest.approx(make_time_axis(timed_run.scenario, axis).of_s_bar(1.0))
    fy = timed_run.models["full_contact_patch"]["Fy"]
    assert float(pd.ys[pd.marker_series_index][pd.x == cursor][0]) == pytest.approx(
        float(np.interp(0.15, timed_run.s, fy))
    )
    if axis == "t":
        assert "Vr = 10 m/s" in pd.title and pd.labels[pd.marker_series_index] == "current t"


def test_relaxation_is_a_time_constant_that_changes_with_speed():
    """The carcass relaxes over a distance (6.55): against t = s/Vr (the API's t axis) the time
    to 63 % of the steady Fy halves when Vr doubles, while against s it stays nearly the same
    (only the input ramp, fixed in time, differs)."""
    base = _small(TIMED, (40, 4))
    steady = float(api.solve(base.replace(transient=None), fields=False).Fy)
    t63, s63 = {}, {}
    for vr in (10.0, 20.0):
        run = api.solve_transient(base.with_overrides([("slip", "Vr", vr)]))
        assert run.t is not None
        np.testing.assert_allclose(run.t, run.s / vr)
        fy = run.models["full_contact_patch"]["Fy"]
        assert fy[-1] == pytest.approx(steady, rel=0.01)  # relaxed
        i = int(np.nonzero(fy >= 0.63 * steady)[0][0])
        t63[vr] = float(np.interp(0.63 * steady, fy[i - 1 : i + 1], run.t[i - 1 : i + 1]))
        s63[vr] = t63[vr] * vr
        # the view plan's t axis is the API's t
        pd = transient_plot_data(run, 0.0, "t")["transient_Fy"]
        assert pd.x[-1] == pytest.approx(1e3 * run.t[-1])
    assert 5e-3 < t63[20.0] < t63[10.0] < 20e-3
    assert t63[20.0] / t63[10.0] == pytest.approx(0.5, abs=0.06)  # a time constant ∝ 1/Vr
    assert s63[20.0] / s63[10.0] == pytest.approx(1.0, abs=0.12)  # a relaxation length


def test_playback_frames_carry_s_s_bar_and_t(timed_run):
    fr = playback.frames(timed_run, DisplayOptions(), max_frames=5)
    assert len(fr) == 5
    for s, _, scene in fr:
        cap = scene.labels["/patch/labels/caption"].text
        assert cap == playback.frame_caption(timed_run, s)
        assert f"s = {s:.4f} m" in cap and f"s̄ = s/2a = {s / 0.15:.3f}" in cap
        assert f"t = s/Vr = {1e3 * s / 10.0:.4g} ms (Vr = 10 m/s)" in cap
    assert "t = s/Vr = 60 ms" in fr[-1][2].labels["/patch/labels/caption"].text


def test_the_export_follows_the_chosen_axis(timed_run):
    scn = timed_run.scenario
    st = bundle.export_state(scn, DisplayOptions(), run=timed_run, s_bar=1.0)  # the preset's own: t
    assert st.plots["transient_Fy"].x_label == "t (ms)"
    st = bundle.export_state(scn, DisplayOptions(time_axis="s"), run=timed_run, s_bar=1.0)
    assert st.plots["transient_Fy"].x_label == "s (m)"
    files = bundle.export_files(st, ["csv", "html"])
    header = files["data/plots/transient_Fy.csv"].decode().splitlines()[0]
    assert "s [m]" in header
    html = files["playback.html"].decode("utf-8", errors="replace")
    assert len(html) > 1000


def test_gif_frames_are_titled_with_the_time(timed_run, monkeypatch):
    titles = []
    from matplotlib.figure import Figure

    orig = Figure.suptitle
    monkeypatch.setattr(Figure, "suptitle", lambda self, t, **kw: (titles.append(t), orig(self, t, **kw))[1])
    static = playback.static_scene(timed_run.snapshot(0.0), DisplayOptions())
    fr = playback.frames(timed_run, DisplayOptions(), max_frames=3)
    data = playback.animation_bytes(static, fr, "gif", 160, 120)
    assert data[:6] in (b"GIF87a", b"GIF89a")
    assert len(titles) == 3 and all("t = s/Vr = " in t and "ms" in t for t in titles)
    assert "t = s/Vr = 60 ms" in titles[-1]


def test_explorer_timeline_in_time(app):
    """The explorer: a preset in time opens with the t axis (slider, readout, plots); the axis
    control switches to s̄; scrubbing in ms shows the state at s = Vr·t."""
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        c.set_gui_value(control(c, "Preset").uuid, session.preset_title("beyond_transient_time"))
        assert c.wait_for(lambda: session.scenario.slip.Vr == 10.0, timeout=TIMEOUT)
        assert c.wait_for(lambda: session.last_run is not None, timeout=TIMEOUT)
        settle(c, session)
        assert c.gui_by_label("t (ms)") is not None  # the timeline slider in ms
        assert c.gui_value(control(c, "Timeline and plots against").uuid) == "time t = s/Vr"
        titles = [str(p.props.get("title", "")) for p in c.uplots()]
        assert sum("against t = s/Vr" in t for t in titles) == 3
        slider = control(c, "t (ms)")
        assert slider.props["max"] == pytest.approx(60.0)
        c.set_gui_value(slider.uuid, 15.0)  # 15 ms at 10 m/s: s = 0.15 m, s̄ = 1
        assert c.wait_for(lambda: abs(session.transient.s_bar - 1.0) < 1e-9, timeout=TIMEOUT)
        settle(c, session)
        run = session.last_run
        assert float(session.last_result.Fy) == pytest.approx(float(np.interp(0.15, run.full.s, run.full.Fy)))
        assert any("t = 15 ms (Vr = 10 m/s)" in m for m in c.markdown_texts())
        c.set_gui_value(control(c, "Timeline and plots against").uuid, "s̄ = s/2a (-)")
        assert c.wait_for(lambda: c.gui_by_label("s̄ = s/2a (-)") is not None, timeout=TIMEOUT)
        settle(c, session)
        assert c.gui_value(control(c, "s̄ = s/2a (-)").uuid) == pytest.approx(1.0)  # the same position
        titles = [str(p.props.get("title", "")) for p in c.uplots()]
        assert sum("against s̄ = s/2a" in t for t in titles) == 3
    finally:
        c.close()
