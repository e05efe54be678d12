"""Security of the explorer and of the user folder: names, paths, uploads, hostile GUI messages,
the number of clients and the address the server listens on."""

from __future__ import annotations

import hashlib
import math
import os
import time
import uuid as uuidlib

import pytest
from support.explorer import connect_session, control
from support.viser_client import ViserTestClient

import patchviz.app.server as server_module
from patchviz import presets
from patchviz.app.server import MAX_TEXT, ExplorerServer, exposure_warning
from patchviz.scenario import MAX_FILE_BYTES, default_scenario, dumps_scenario, load_scenario, loads_scenario

TIMEOUT = 30.0


# ------------------------------------------------------------------------------ names and paths
@pytest.mark.parametrize(
    "name, stem",
    [
        ("my scenario", "my_scenario"),
        ("../../etc/passwd", "etc_passwd"),
        ("..\\..\\windows\\system32", "windows_system32"),
        ("/absolute/path.toml", "absolute_path_toml"),
        ("  .hidden  ", "hidden"),
        ("CON", "CON_"),
        ("nul", "nul_"),
        ("Fig 3.1 — μ = 0.8", "Fig_3_1_0_8"),
        ("x" * 500, "x" * presets.MAX_NAME),
        ("a\x00b", "a_b"),
    ],
)
def test_sanitise_name(name, stem):
    got = presets.sanitise_name(name)
    assert got == stem
    assert len(got) <= presets.MAX_NAME and "/" not in got and "\\" not in got and ".." not in got


@pytest.mark.parametrize("name", ["", "   ", "../..", "///", "...", "—μ—", "\x00"])
def test_unusable_names_are_refused(name):
    with pytest.raises(ValueError, match=r"name = .* is not usable; valid: 1-64 letters"):
        presets.sanitise_name(name)


@pytest.fixture()
def home(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    return tmp_path / "home"


def _digest(folder) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*.toml"))}


def test_save_stays_in_the_user_folder_and_never_touches_shipped_presets(home):
    shipped = presets.shipped_preset_dir()
    before = _digest(shipped)
    scn = default_scenario().with_slip(sigma_y=0.2)
    for name in ("default", "../default", "../../presets/default", str(shipped / "default")):
        path = presets.save_user_preset(scn, name)
        assert path.parent == (home / "presets").resolve()
        assert load_scenario(path) == scn
    assert _digest(shipped) == before
    names = sorted(p.name for p in (home / "presets").iterdir())
    # The absolute path's stem depends on where the package is installed.
    third = presets.sanitise_name(str(shipped / "default")) + ".toml"
    assert names == sorted({"default.toml", "presets_default.toml", third})


def test_a_user_folder_that_is_the_shipped_folder_is_refused(tmp_path, monkeypatch):
    fake_shipped = tmp_path / "pkg" / "presets"
    fake_shipped.mkdir(parents=True)
    (fake_shipped / "default.toml").write_text(dumps_scenario(default_scenario()), encoding="utf-8")
    before = _digest(fake_shipped)
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "pkg"))  # <home>/presets is the shipped folder
    monkeypatch.setattr(presets, "shipped_preset_dir", lambda: fake_shipped)
    with pytest.raises(ValueError, match="shipped presets"):
        presets.save_user_preset(default_scenario().with_slip(sigma_y=0.3), "default")
    assert _digest(fake_shipped) == before


def test_a_symlink_out_of_the_user_folder_is_not_followed(home, tmp_path):
    outside = tmp_path / "outside.toml"
    outside.write_text("precious", encoding="utf-8")
    (home / "presets").mkdir(parents=True)
    os.symlink(outside, home / "presets" / "evil.toml")
    with pytest.raises(ValueError, match="outside the user folder"):
        presets.save_user_preset(default_scenario(), "evil")
    assert outside.read_text(encoding="utf-8") == "precious"


def test_a_failed_save_loses_nothing(home, monkeypatch):
    path = presets.save_user_preset(default_scenario(), "mine")
    old = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(presets.os, "replace", broken_replace)
    with pytest.raises(OSError):
        presets.save_user_preset(default_scenario().with_slip(sigma_y=0.3), "mine")
    assert path.read_bytes() == old
    assert sorted(p.name for p in path.parent.iterdir()) == ["mine.toml"]  # no temporary left


def test_the_number_of_user_presets_is_bounded(home, monkeypatch):
    monkeypatch.setattr(presets, "MAX_USER_PRESETS", 3)
    for i in range(3):
        presets.save_user_preset(default_scenario(), f"p{i}")
    presets.save_user_preset(default_scenario().with_slip(sigma_y=0.2), "p1")  # overwriting is fine
    with pytest.raises(ValueError, match=r"3 user presets already; valid: at most 3"):
        presets.save_user_preset(default_scenario(), "p3")
    assert len(list((home / "presets").glob("*.toml"))) == 3


@pytest.mark.parametrize(
    "subfolder, suffix, match",
    [("../x", ".toml", "subfolder"), ("presets", "toml", "suffix"), ("presets", "./../x", "suffix")],
)
def test_user_file_path_arguments(home, subfolder, suffix, match):
    with pytest.raises(ValueError, match=match):
        presets.user_file_path(subfolder, "name", suffix)


# ------------------------------------------------------------------------------ uploads (content)
def test_uploaded_content_is_size_limited_and_validated():
    text = dumps_scenario(default_scenario(), "toml")
    assert loads_scenario(text, "toml", "upload.toml") == default_scenario()
    assert loads_scenario(text.encode(), "toml") == default_scenario()
    big = text + "#" + "x" * MAX_FILE_BYTES
    for data in (big, big.encode()):
        with pytest.raises(ValueError, match=r"upload\.toml: too large .*at most 1 MB"):
            loads_scenario(data, "toml", "upload.toml")
    with pytest.raises(ValueError, match=r"upload: content of type int is not text"):
        loads_scenario(12, "json", "upload")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"format = 'yaml' is not valid"):
        loads_scenario(text, "yaml")
    with pytest.raises(ValueError, match=r"u\.json: tyre\.mu = -1"):
        loads_scenario(text.replace("mu = 1.0", "mu = -1.0"), "toml", "u.json")


# ------------------------------------------------------------------------------ network
def test_exposure_warning():
    for host in ("127.0.0.1", "localhost", "::1"):
        assert exposure_warning(host) is None
    for host in ("0.0.0.0", "::", ""):
        w = exposure_warning(host)
        assert w is not None and "all network interfaces" in w and "--host 127.0.0.1" in w
    assert "192.168.1.5" in exposure_warning("192.168.1.5")


@pytest.mark.parametrize("host, warned", [("127.0.0.1", False), ("0.0.0.0", True)])
def test_serve_prints_the_url_and_warns_when_exposed(monkeypatch, capsys, host, warned):
    class FakeApp:
        port = 8123

        def __init__(self, *a, **kw):
            self.kw = kw

        def stop(self):
            pass

    def interrupt(_):
        raise KeyboardInterrupt

    settled = []
    monkeypatch.setattr(server_module, "ExplorerServer", FakeApp)
    monkeypatch.setattr(server_module.time, "sleep", interrupt)
    monkeypatch.setattr(server_module, "settle_heap", lambda: settled.append(True))
    assert server_module.serve(None, host=host, port=8123) == 0
    assert settled == [True]  # a serving process freezes its start-up heap (not this test's)
    out, err = capsys.readouterr()
    assert ":8123" in out
    assert ("warning" in err) is warned
    if not warned:
        assert "http://localhost:8123" in out


def test_server_listens_on_loopback_by_default():
    app = ExplorerServer(port=0)
    try:
        assert app.host == "127.0.0.1"
    finally:
        app.stop()


# ------------------------------------------------------------------------------ hostile clients
@pytest.fixture()
def app(home):
    server = ExplorerServer(port=0)
    yield server
    server.stop()


def connect(app: ExplorerServer):
    return connect_session(app, TIMEOUT, quiet=False)


def refused(c: ViserTestClient, *parts: str) -> bool:
    return any(n.title == "Input refused" and all(p in n.body for p in parts) for n in c.notifications())


def test_hostile_gui_messages_are_refused_and_the_state_kept(app):
    a, sa, cid = connect(app)
    b, sb, _ = connect(app)
    guard = app.guards[cid]
    try:
        before, fy_b = sa.scenario, float(sb.last_result.Fy)
        renders = sa.renders
        cases = [
            ("σy lateral (-)", "abc", ["σy lateral (-)", "'abc'", "not a number"]),
            ("σy lateral (-)", math.nan, ["σy lateral (-)", "nan", "not finite"]),
            ("μ friction (-)", math.inf, ["μ friction (-)", "inf", "not finite"]),
            ("grid n_ξ (cells per row)", 1_000_000, ["grid n_ξ", "1000000", "out of range", "10 to 400"]),
            ("grid n_η (rows)", -5, ["grid n_η", "-5", "out of range", "2 to 160"]),
            ("Cσ slip stiffness (N)", {"x": 1}, ["Cσ slip stiffness", "not a number"]),
            ("Shape", "hexagonal", ["Shape", "'hexagonal'", "not an option"]),
            ("Thin tyre (line model, Sect. 3.4)", "yes", ["Thin tyre", "not a boolean"]),
            ("Name for saving", "n" * (MAX_TEXT + 1), ["Name for saving", f"{MAX_TEXT + 1} characters"]),
        ]
        for label, value, parts in cases:
            g = control(a, label)
            n0 = guard.refused
            a.send({"type": "GuiUpdateMessage", "uuid": g.uuid, "updates": {"value": value}})
            assert a.wait_for(lambda n0=n0: guard.refused > n0, timeout=TIMEOUT), label
            guard._last_notice = -math.inf  # let the next notification through at once
            assert a.wait_for(lambda parts=parts: refused(a, *parts), timeout=TIMEOUT), (label, parts)
        # a prop other than the value
        g = control(a, "σy lateral (-)")
        a.send({"type": "GuiUpdateMessage", "uuid": g.uuid, "updates": {"max": 1e9}})
        assert a.wait_for(lambda: refused(a, "only its value"), timeout=TIMEOUT)
        assert sa.worker.wait_idle(TIMEOUT)
        assert sa.scenario == before and sa.renders == renders
        # a refused value that a browser cannot send is set back on the client's screen
        assert a.wait_for(lambda: a.gui_value(control(a, "Shape").uuid) == "rectangular", timeout=TIMEOUT)
        assert a.wait_for(lambda: a.gui_value(control(a, "σy lateral (-)").uuid) == 0.1, timeout=TIMEOUT)
        # the other client is untouched and both still work
        assert float(sb.last_result.Fy) == fy_b and not b.notifications()
        a.set_gui_value(control(a, "σy lateral (-)").uuid, 0.2)
        assert a.wait_for(lambda: sa.scenario.slip.sigma_y == pytest.approx(0.2), timeout=TIMEOUT)
        b.set_gui_value(control(b, "μ friction (-)").uuid, 0.5)
        assert b.wait_for(lambda: sb.scenario.tyre.mu == pytest.approx(0.5), timeout=TIMEOUT)
        assert sb.worker.wait_idle(TIMEOUT)
        assert float(sb.last_result.Fy) == pytest.approx(1500 * (1 - (1 - 3e4 * 0.1 / 4500) ** 3), rel=1e-9)
    finally:
        a.close()
        b.close()


def test_uploads_are_refused_and_nothing_is_buffered(app):
    a, sa, cid = connect(app)
    guard = app.guards[cid]
    gui_api = sa.client.gui
    try:
        slider = control(a, "σy lateral (-)").uuid
        for size, parts in ((10_000_000_000, 100_000), (1000, 1)):
            tid = str(uuidlib.uuid4())
            n0 = guard.refused
            a.send({"type": "FileTransferStartUpload", "source_component_uuid": slider, "transfer_uuid": tid,
                    "filename": "x.toml", "mime_type": "text/plain", "part_count": parts,
                    "size_bytes": size})  # fmt: skip
            for i in range(3):
                a.send({"type": "FileTransferPart", "source_component_uuid": slider, "transfer_uuid": tid,
                        "part_index": i, "content": b"\0" * 100_000})  # fmt: skip
            assert a.wait_for(lambda n0=n0: guard.refused > n0, timeout=TIMEOUT)
        a.wait_quiet(0.3, TIMEOUT)
        assert gui_api._current_file_upload_states == {}
        assert refused(a, "upload refused")
        assert sa.worker.wait_idle(TIMEOUT) and sa.scenario == default_scenario()
    finally:
        a.close()


def test_a_flooding_client_is_throttled_and_others_are_served(app):
    a, sa, cid = connect(app)
    b, sb, _ = connect(app)
    guard = app.guards[cid]
    try:
        u = control(a, "σy lateral (-)").uuid
        for i in range(1500):
            a.send({"type": "GuiUpdateMessage", "uuid": u, "updates": {"value": 0.05 + 0.0001 * (i % 100)}})
        t0 = time.perf_counter()
        b.set_gui_value(control(b, "σy lateral (-)").uuid, 0.25)
        assert b.wait_for(lambda: sb.scenario.slip.sigma_y == pytest.approx(0.25), timeout=TIMEOUT)
        assert time.perf_counter() - t0 < 10.0
        assert a.wait_for(lambda: guard.dropped > 0, timeout=TIMEOUT)
        assert a.wait_for(lambda: refused(a, "too many inputs"), timeout=TIMEOUT)
        # once the flood is over the client is served again
        time.sleep(2.5)
        a.set_gui_value(u, 0.3)
        assert a.wait_for(lambda: sa.scenario.slip.sigma_y == pytest.approx(0.3), timeout=TIMEOUT)
    finally:
        a.close()
        b.close()


def test_at_most_max_clients_get_a_session(home):
    app = ExplorerServer(port=0, max_clients=1)
    try:
        a, sa, _ = connect(app)
        c = ViserTestClient(app.port, timeout=TIMEOUT)
        try:
            assert c.wait_for(lambda: any("explorer is full" in m for m in c.markdown_texts()), TIMEOUT)
            assert len(app.sessions) == 1 and app.refused_full == 1
            assert c.gui_by_label("σy lateral (-)") is None
        finally:
            c.close()
        a.close()
        assert a.wait_for(lambda: not app.sessions, timeout=TIMEOUT)
        d, sd, _ = connect(app)  # a place is free again
        d.close()
    finally:
        app.stop()
    with pytest.raises(ValueError, match=r"max_clients = 0 is out of range"):
        ExplorerServer(port=0, max_clients=0)
