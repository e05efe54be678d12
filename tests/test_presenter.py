"""The presenter mode (a projector): larger text (a style for the page), lines twice as thick,
only the key controls; on and off from the Display tab, or for every tab with --presenter."""

from __future__ import annotations

import pytest
from support.explorer import connect_session, control, settle

from patchviz.app.server import ExplorerServer
from patchviz.viz.controls import PRESENTER_KEYS, PRESENTER_LINE_SCALE
from patchviz.viz.scene import EDGE_THICKNESS

TIMEOUT = 90.0
LABEL = "Presenter mode (projector: larger text and lines, fewer controls)"


@pytest.fixture()
def app(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    server = ExplorerServer(port=0)
    yield server
    server.stop()


def _visible(c, label: str) -> bool:
    return bool(control(c, label).props.get("visible", True))


def test_presenter_mode_on_and_off(app):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        assert _visible(c, "a half-length (m)") and _visible(c, "grid n_η (rows)")
        c.set_gui_value(control(c, LABEL).uuid, True)
        assert c.wait_for(lambda: session.state.presenter, TIMEOUT)
        settle(c, session)
        assert not _visible(c, "a half-length (m)") and not _visible(c, "grid n_η (rows)")
        assert _visible(c, "σy lateral (-)") and _visible(c, "Fz load (N)") and _visible(c, LABEL)
        assert "font-size" in session._style.content
        edge = c.scene_node("/patch/edges/sliding")
        assert edge.props["thickness"] == pytest.approx(EDGE_THICKNESS * PRESENTER_LINE_SCALE)
        hidden = {k for k, h in session.h.items() if k in session.widgets.by_key and not h.visible}
        assert not (hidden & {"sigma_y", "mu", "Fz"})
        assert set(session.widgets.by_key) - PRESENTER_KEYS <= hidden
        c.set_gui_value(control(c, LABEL).uuid, False)
        assert c.wait_for(lambda: not session.state.presenter and _visible(c, "a half-length (m)"), TIMEOUT)
        settle(c, session)
        assert session._style.content == ""
        assert c.scene_node("/patch/edges/sliding").props["thickness"] == pytest.approx(EDGE_THICKNESS)
    finally:
        c.close()


def test_every_tab_starts_in_presenter_mode_with_the_flag(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    server = ExplorerServer(port=0, presenter=True)
    try:
        c, session, _ = connect_session(server, TIMEOUT)
        try:
            assert session.state.presenter and not _visible(c, "a half-length (m)")
            assert c.gui_value(control(c, LABEL).uuid) is True
        finally:
            c.close()
    finally:
        server.stop()
