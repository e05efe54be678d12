"""The explorer's Export tab, headless (a websocket client speaking viser's protocol, no browser):
the zip is downloaded to the client and written to the export folder, its scenario is the tab's
state, and a running export blocks neither the tab's own render worker nor another client."""

from __future__ import annotations

import io
import json
import threading
import zipfile

import pytest
from support.explorer import connect_session, control
from support.viser_client import ViserTestClient

from patchviz.app import export_panel
from patchviz.app.server import ExplorerServer
from patchviz.scenario import load_scenario, scenario_from_dict

TIMEOUT = 30.0


@pytest.fixture()
def app(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    base = load_scenario("default").with_solve(grid=[30, 6])
    server = ExplorerServer(base, port=0)
    yield server
    server.stop()


def connect(app: ExplorerServer):
    c, session, _ = connect_session(app, TIMEOUT, scene=False)
    return c, session


def _download(c: ViserTestClient, mark: int) -> tuple[str, bytes]:
    start = c.wait_for_message("FileTransferStartDownload", since=mark, timeout=TIMEOUT)
    assert start is not None, "no download was sent"
    uuid, n = start.data["transfer_uuid"], start.data["part_count"]
    assert c.wait_for(
        lambda: (
            len([m for m in c.messages_since(mark, "FileTransferPart") if m.data["transfer_uuid"] == uuid])
            == n
        ),
        timeout=TIMEOUT,
    )
    parts = sorted(
        (m.data["part_index"], m.data["content"])
        for m in c.messages_since(mark, "FileTransferPart")
        if m.data["transfer_uuid"] == uuid
    )
    data = b"".join(bytes(p) for _, p in parts)
    assert len(data) == start.data["size_bytes"]
    return start.data["filename"], data


def test_export_tab_downloads_and_writes_the_zip(app, tmp_path):
    c, session = connect(app)
    try:
        for _, label, _, _ in export_panel.CHOICES[:5]:
            control(c, label)
        button = control(c, "Export")
        # no WebGL in this client: leave out the browser's render; add the offline page
        c.set_gui_value(control(c, "3D view (PNG, your camera)").uuid, False)
        c.set_gui_value(control(c, "Offline HTML page (transient: playback)").uuid, True)
        c.set_gui_value(control(c, "σy lateral (-)").uuid, 0.15)
        assert c.wait_for(
            lambda: session.export.h["html"].value and not session.export.h["view"].value, TIMEOUT
        )
        assert c.wait_for(lambda: session.scenario.slip.sigma_y == 0.15, TIMEOUT)
        mark = c.mark()
        c.click_button(button.uuid)
        assert c.wait_for(lambda: session.export.last_path is not None and not session.export.busy, TIMEOUT)
        assert session.export.last_error is None
        name, data = _download(c, mark)
        assert name.endswith(".zip") and data == session.export.last_zip
        path = session.export.last_path
        assert path.parent == (tmp_path / "home" / "exports").resolve() and path.read_bytes() == data
        z = zipfile.ZipFile(io.BytesIO(data))
        names = set(z.namelist())
        assert "view.png" not in names
        want = {"scene.glb", "scenario.toml", "scenario.json", "data/fields.csv", "result.json", "scene.html"}
        want |= {"plots/lateral_Fy.png", "plots/lateral_Fy.svg", "data/plots/friction_circle.csv"}
        assert want <= names
        assert scenario_from_dict(json.loads(z.read("scenario.json"))) == session.scenario
        (tmp_path / "s.toml").write_bytes(z.read("scenario.toml"))
        assert load_scenario(tmp_path / "s.toml") == session.scenario
        assert json.loads(z.read("result.json"))["Fy"] == pytest.approx(
            2625.0, abs=1.0
        )  # σy = σcr/2: 87.5 % of μFz
    finally:
        c.close()


def test_a_running_export_blocks_neither_the_tab_nor_other_clients(app, monkeypatch):
    release = threading.Event()
    entered = threading.Event()
    real = export_panel.bundle.export_files

    def slow(*args, **kwargs):
        entered.set()
        assert release.wait(TIMEOUT)
        return real(*args, **kwargs)

    monkeypatch.setattr(export_panel.bundle, "export_files", slow)
    c, session = connect(app)
    try:
        c.set_gui_value(control(c, "3D view (PNG, your camera)").uuid, False)
        assert c.wait_for(lambda: not session.export.h["view"].value, TIMEOUT)
        c.click_button(control(c, "Export").uuid)
        assert entered.wait(TIMEOUT) and session.export.busy
        # the tab still renders: move σy, the worker solves the new state while the export waits
        served = session.renders
        c.set_gui_value(control(c, "σy lateral (-)").uuid, 0.2)
        assert c.wait_for(lambda: session.renders > served and session.last_result is not None
                          and float(session.last_result.sigma_y) == 0.2, TIMEOUT)  # fmt: skip
        # a second export of the same tab is refused while one runs
        assert session.export.start() is False
        # another client connects and gets its scene meanwhile
        c2, s2 = connect(app)
        try:
            assert c2.wait_for(lambda: c2.scene_node("/patch/surface") is not None, TIMEOUT)
        finally:
            c2.close()
        assert session.export.busy
        release.set()
        assert session.export.wait(TIMEOUT) and session.export.last_error is None
        z = zipfile.ZipFile(io.BytesIO(session.export.last_zip))
        # the export holds the state of the moment the button was pressed (σy = 0), not σy = 0.2
        assert json.loads(z.read("scenario.json"))["slip"]["sigma_y"] == 0.1
    finally:
        release.set()
        c.close()
