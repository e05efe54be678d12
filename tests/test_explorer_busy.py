"""A frame that takes long says so ("computing…" after 0.3 s, cleared by the frame), and presets
chosen in quick succession end in the last one's state and readout, never a stale one."""

from __future__ import annotations

import time

import pytest
from support.explorer import connect_session, control, explorer_app, settle

import patchviz.app.session as session_module
from patchviz import api
from patchviz.app.session import BUSY_TEXT
from patchviz.scenario import load_scenario

TIMEOUT = 90.0
app = explorer_app


def _busy(c) -> str:
    return next(
        (
            str(g.props["_markdown"])
            for g in c.gui_components()
            if "computing" in str(g.props.get("_markdown", ""))
        ),
        "",
    )  # noqa: E501


def test_a_slow_frame_shows_computing_until_it_arrives(app, monkeypatch):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        real = session_module.api

        class Slow:
            def __getattr__(self, name):
                return getattr(real, name)

            @staticmethod
            def solve(*a, **k):
                time.sleep(0.8)
                return real.solve(*a, **k)

        monkeypatch.setattr(session_module, "api", Slow())
        c.set_gui_value(control(c, "σy lateral (-)").uuid, 0.2)
        assert c.wait_for(lambda: _busy(c) == BUSY_TEXT, TIMEOUT)  # shown while it computes
        monkeypatch.setattr(session_module, "api", real)
        assert c.wait_for(lambda: _busy(c) == "" and session.last_rendered_serial == session._serial, TIMEOUT)
        assert float(session.last_result.sigma_y) == pytest.approx(0.2)
    finally:
        c.close()


def test_presets_in_quick_succession_end_in_the_last_state(app):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        names = ["fig_3_5", "fig_5_3", "fig_3_1", "fig_3_6", "default"]
        uuid = control(c, "Preset").uuid
        for n in names:
            c.set_gui_value(uuid, session.preset_title(n))
            time.sleep(0.05)
        last = (
            load_scenario("default") if names[-1] == "default" else load_scenario(f"presets/{names[-1]}.toml")
        )
        assert c.wait_for(lambda: session.scenario.title == last.title, TIMEOUT)
        assert c.wait_for(lambda: session.last_rendered_serial == session._serial, TIMEOUT)
        settle(c, session)
        want = api.solve(session.scenario)
        assert float(session.last_result.Fy) == pytest.approx(float(want.Fy), rel=1e-9)
        html = next(
            str(g.props["content"])
            for g in c.gui_components()
            if g.kind == "html" and "route" in str(g.props.get("content", ""))
        )  # noqa: E501
        assert f"{float(want.Fy):.4g} N" in html and _busy(c) == ""
    finally:
        c.close()
