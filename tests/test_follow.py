"""A lecturer who leads (patchviz.app.follow): who may open the page and who leads, the lead on
the wire, the relay between processes, and following in one explorer process with headless
clients (the lecturer's tab, students who follow, explore and rejoin, a student who tries to
lead), and 30 followers of a lecturer through two processes."""

from __future__ import annotations

import http.client
import socket
import sys
import time
from pathlib import Path

import pytest

from patchviz.app.follow import (
    JOIN_COOKIE,
    LEAD_COOKIE,
    ClassAccess,
    FollowHub,
    Lead,
    Relay,
    check_join_code,
    cookies_of,
    new_token,
)
from patchviz.app.server import ExplorerServer, class_lines
from patchviz.cli import main
from patchviz.lessons import load_lesson
from patchviz.scenario import default_scenario, load_scenario
from patchviz.viz.controls import ExplorerState
from patchviz.viz.scene import DisplayOptions

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import classroom  # noqa: E402
import follow_class  # noqa: E402
from support.viser_client import ViserTestClient  # noqa: E402

TOKEN = new_token()
CODE = "mech-101"
SIGMA_Y = classroom.SIGMA_Y
MU = classroom.MU
TIMEOUT = 60.0


# ------------------------------------------------------------------------------ access
def test_join_code_is_checked():
    assert check_join_code("Room_12-b") == "Room_12-b"
    for bad in ("", "a b", "x" * 65, "é", None, 12):
        with pytest.raises(ValueError, match="join_code = .* valid: 1 to 64 characters"):
            check_join_code(bad)
    with pytest.raises(ValueError, match="lead_token"):
        ClassAccess(lead_token="short")


def test_access_without_a_class_passes_everything_to_viser():
    a = ClassAccess()
    assert not a.active
    for target in ("/", "/?lead=x", "/?code=y", "/assets/index.js"):
        assert a.decide(target, {}, websocket=False) is None
    assert a.decide("/", {}, websocket=True) is None


def test_join_code_refuses_with_a_page_and_admits_with_the_code():
    a = ClassAccess(join_code=CODE)
    page = a.decide("/", {}, websocket=False)
    assert page is not None and page.status == 403 and b"join code" in page.body
    assert dict(page.headers)["Content-Type"].startswith("text/html")
    assert a.decide("/assets/index.js", {}, websocket=False).status == 403
    assert a.decide("/", {}, websocket=True).status == 403  # the websocket too
    wrong = a.decide("/?code=other", {}, websocket=False)
    assert wrong.status == 403 and b"Wrong join code" in wrong.body
    ok = a.decide(f"/?code={CODE}", {}, websocket=False)
    assert ok.status == 303 and dict(ok.headers)["Location"] == "/"  # the code leaves the address bar
    assert dict(ok.headers)["Set-Cookie"].startswith(f"{JOIN_COOKIE}={CODE};")
    assert "HttpOnly" in dict(ok.headers)["Set-Cookie"]
    for ws in (False, True):
        assert a.decide("/", {JOIN_COOKIE: CODE}, websocket=ws) is None
        assert a.decide("/", {JOIN_COOKIE: "other"}, websocket=ws).status == 403


def test_only_the_lecturers_token_leads():
    a = ClassAccess(lead_token=TOKEN, join_code=CODE)
    ok = a.decide(f"/?lead={TOKEN}", {}, websocket=False)
    assert ok.status == 303 and dict(ok.headers)["Set-Cookie"].startswith(f"{LEAD_COOKIE}={TOKEN};")
    other = TOKEN[:-1] + ("y" if TOKEN.endswith("x") else "x")  # one character off
    bad = a.decide(f"/?lead={other}", {}, websocket=False)
    assert bad.status == 403 and b"Not the lecturer" in bad.body
    assert a.is_lecturer({LEAD_COOKIE: TOKEN})
    assert not a.is_lecturer({LEAD_COOKIE: other}) and not a.is_lecturer({})
    assert not ClassAccess(join_code=CODE).is_lecturer({LEAD_COOKIE: TOKEN})  # no lecturer at all
    assert a.decide("/", {LEAD_COOKIE: TOKEN}, websocket=True) is None  # the lecturer needs no code
    assert cookies_of(["a=1; patchviz_lead=xyz", 'broken="', "b=2"]) == {
        "a": "1",
        "patchviz_lead": "xyz",
        "b": "2",
    }


def test_class_lines_print_both_addresses():
    lines = class_lines("0.0.0.0", 8080, ClassAccess(TOKEN, CODE))
    assert lines[0].endswith(f"http://<this machine's address>:8080/?code={CODE}")
    assert f"http://localhost:8080/?lead={TOKEN}" in lines[1]
    assert class_lines("127.0.0.1", 8080, ClassAccess()) == []
    assert class_lines("127.0.0.1", 8080, ClassAccess(TOKEN))[0].endswith("http://localhost:8080/")


def test_cli_refuses_a_bad_join_code(capsys):
    assert main(["serve", "--join-code", "no spaces"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--join-code 'no spaces' is not valid" in err[0]


# ------------------------------------------------------------------------------ the lead on the wire
def _lead() -> Lead:
    scn = load_scenario(Path(__file__).resolve().parents[1] / "presets" / "fig_3_5.toml")
    disp = DisplayOptions(quantity="qy", highlight=("sliding",), show_pressure=True)
    st = ExplorerState.of(scn, disp)
    return Lead(st, "ch3_adhesion_sliding_spin", 2, len(load_lesson("ch3_adhesion_sliding_spin")), None, True)


def test_lead_round_trips_through_json():
    lead = _lead()
    back = Lead.from_json(lead.to_json())
    assert back == lead
    inf = Lead(ExplorerState.of(default_scenario().with_tyre(mu=float("inf"))))
    assert Lead.from_json(inf.to_json()) == inf


@pytest.mark.parametrize(
    "text, match",
    [
        ("not json", "not JSON"),
        ('{"v": 2}', "version"),
        ('{"v": 1, "scenario": {}}', "lead is not valid: schema_version is missing"),
        ('{"v": 1}', "lead is incomplete"),
    ],
)
def test_a_malformed_lead_is_refused(text, match):
    with pytest.raises(ValueError, match=match):
        Lead.from_json(text)


def test_a_lead_naming_no_lesson_or_a_nan_is_refused():
    good = _lead().to_json()
    with pytest.raises(ValueError, match="lesson = 'nope' is not a lesson"):
        Lead.from_json(good.replace('"ch3_adhesion_sliding_spin"', '"nope"'))
    with pytest.raises(ValueError):
        Lead.from_json(good.replace('"chi_gamma":0.0', '"chi_gamma":NaN'))


# ------------------------------------------------------------------------------ the relay
def _relay_client(relay: Relay, key: str) -> socket.socket:
    s = socket.create_connection((relay.host, relay.port), timeout=5.0)
    s.sendall(key.encode() + b"\n")
    return s


def _read_line(s: socket.socket) -> bytes:
    buf = b""
    while not buf.endswith(b"\n"):
        data = s.recv(65536)
        if not data:
            return buf
        buf += data
    return buf


def test_relay_passes_a_line_to_the_other_processes_only_with_the_key():
    relay = Relay()
    try:
        a, b = _relay_client(relay, relay.key), _relay_client(relay, relay.key)
        intruder = _relay_client(relay, "wrong key")
        time.sleep(0.2)
        a.sendall(b'{"x": 1}\n')
        assert _read_line(b) == b'{"x": 1}\n'
        intruder.settimeout(5.0)
        assert _read_line(intruder) == b""  # closed without a word
        assert relay.refused == 1
        late = _relay_client(relay, relay.key)
        late.settimeout(5.0)
        assert _read_line(late) == b'{"x": 1}\n'  # the newest lead for a process that joins late
        for s in (a, b, intruder, late):
            s.close()
    finally:
        relay.stop()


def test_two_hubs_pass_a_lead_through_the_relay():
    relay = Relay()
    hubs = [FollowHub(relay.address), FollowHub(relay.address)]
    try:
        assert _until(lambda: all(h._sock is not None for h in hubs), 10.0)
        lead = _lead()
        t0 = time.perf_counter()
        hubs[0].publish(lead)
        assert _until(lambda: hubs[1].latest is not None, 5.0)
        assert time.perf_counter() - t0 < 0.5
        assert hubs[1].latest == lead and hubs[1].relayed_in == 1
        hubs[1].received(b"garbage")  # dropped, the newest lead stays
        assert hubs[1].latest == lead
    finally:
        for h in hubs:
            h.close()
        relay.stop()


def _until(cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return bool(cond())


# ------------------------------------------------------------------------------ one process
@pytest.fixture(scope="module")
def klass(tmp_path_factory):
    home = tmp_path_factory.mktemp("home")
    mp = pytest.MonkeyPatch()
    mp.setenv("PATCHVIZ_HOME", str(home))
    app = ExplorerServer(port=0, access=ClassAccess(TOKEN, CODE))
    yield app
    app.stop()
    mp.undo()


def _join(app: ExplorerServer, cookie: str) -> tuple[ViserTestClient, object]:
    before = set(app.follow_panels)
    c = ViserTestClient(app.port, timeout=TIMEOUT, headers={"Cookie": cookie})
    assert c.wait_for(lambda: len(set(app.follow_panels) - before) == 1, timeout=TIMEOUT)
    (cid,) = set(app.follow_panels) - before
    panel = app.follow_panels[cid]
    assert panel.session.worker.wait_idle(TIMEOUT)
    return c, panel


_readout_key = follow_class.readout_key


def _banner(c: ViserTestClient) -> str:
    for g in c.gui_components():
        content = str(g.props.get("content", ""))
        if g.kind == "html" and 'role="status"' in content and g.props.get("visible", True):
            return content
    return ""


def _value(c: ViserTestClient, label: str):
    g = c.gui_by_label(label)
    assert g is not None, label
    return c.gui_value(g.uuid)


def _http(port: int, target: str, cookie: str | None = None) -> tuple[int, dict, bytes, float]:
    t0 = time.perf_counter()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", target, headers={"Cookie": cookie} if cookie else {})
        r = conn.getresponse()
        return r.status, dict(r.getheaders()), r.read(), time.perf_counter() - t0
    finally:
        conn.close()


def test_a_refused_connection_gets_the_page_at_once(klass):
    status, headers, body, dt = _http(klass.port, "/")
    assert status == 403 and b"This class needs a join code" in body and dt < 1.0
    status, headers, _, _ = _http(klass.port, f"/?code={CODE}")
    assert status == 303 and headers["Set-Cookie"].startswith(f"{JOIN_COOKIE}={CODE}")
    status, _, body, _ = _http(klass.port, "/", cookie=f"{JOIN_COOKIE}={CODE}")
    assert status == 200 and b"<html" in body.lower()  # the explorer's page
    t0 = time.perf_counter()
    with pytest.raises(Exception, match="403"):
        ViserTestClient(klass.port, timeout=10)  # the websocket without the code
    assert time.perf_counter() - t0 < 2.0
    assert _http(klass.port, f"/?lead={TOKEN}")[0] == 303
    assert _http(klass.port, "/?lead=guess")[0] == 403


def test_students_follow_the_lecturer_explore_and_rejoin(klass):
    expected = classroom.Expected()
    lect, lpanel = _join(klass, f"{LEAD_COOKIE}={TOKEN}")
    s1, p1 = _join(klass, f"{JOIN_COOKIE}={CODE}")
    s2, p2 = _join(klass, f"{JOIN_COOKIE}={CODE}; {LEAD_COOKIE}=forged-{TOKEN[:20]}")
    try:
        assert lpanel.lead and not p1.lead and not p2.lead  # a forged token is a student
        assert lect.gui_by_label("Lead the class") is not None
        for s in (s1, s2):
            assert s.gui_by_label("Lead the class") is None  # no lead control in a student's tab
            assert s.wait_for(lambda s=s: "Following the lecturer" in _banner(s), timeout=10)
        assert "You lead the class" in _banner(lect)

        # the lecturer moves σy and μ: both students show the lecturer's state within 1 s
        want = expected.key(0.8, 0.2)
        t0 = time.perf_counter()
        lect.set_gui_value(lect.gui_by_label(SIGMA_Y).uuid, 0.2)
        lect.set_gui_value(lect.gui_by_label(MU).uuid, 0.8)
        for s in (s1, s2):
            assert s.wait_for(lambda s=s: _readout_key(s) == want, timeout=10)
            assert time.perf_counter() - t0 < 1.0
            assert _value(s, SIGMA_Y) == pytest.approx(0.2) and _value(s, MU) == pytest.approx(0.8)
        # one state, one frame: the tabs of the class hold the same result (solved once)
        for p in (lpanel, p1, p2):
            assert p.session.worker.wait_idle(TIMEOUT)
        assert p1.session.frames is p2.session.frames is lpanel.session.frames is not None
        assert p1.session.last_result is p2.session.last_result is lpanel.session.last_result

        # a lesson step: the students' lesson box and banner show the same step
        lesson = load_lesson("ch3_adhesion_sliding_spin")
        lect.set_gui_value(lect.gui_by_label("Lesson").uuid, lesson.title)
        assert lect.wait_for(lambda: lpanel.session.lessons.n == 1, timeout=10)
        lect.click_button(lect.gui_by_label("Next step ▶").uuid)
        step2 = f"step 2 of {len(lesson)}"
        for s, p in ((s1, p1), (s2, p2)):
            assert s.wait_for(lambda s=s: step2 in _banner(s), timeout=10)
            assert p.session.lessons.n == 2 and p.session.lessons.lesson.name == lesson.name
            assert p.session.state.scenario == lpanel.session.state.scenario
            assert any(f"Step 2 of {len(lesson)}" in t for t in s.markdown_texts())

        # student 1 moves its own slider: it explores on its own; nobody else changes
        lecturer_scn = lpanel.session.state.scenario
        s1.set_gui_value(s1.gui_by_label(SIGMA_Y).uuid, 0.05)
        assert s1.wait_for(lambda: "Exploring on your own" in _banner(s1), timeout=10)
        assert not p1.following and p1.session.worker.wait_idle(TIMEOUT)
        assert p1.session.frames is None  # its own frames again
        assert p1.session.state.scenario.slip.sigma_y == pytest.approx(0.05)
        time.sleep(0.5)
        assert lpanel.session.state.scenario == lecturer_scn
        assert p2.session.state.scenario == lecturer_scn

        # the lecturer moves on: the explorer keeps its own state, the follower follows
        lect.set_gui_value(lect.gui_by_label(SIGMA_Y).uuid, 0.3)
        assert _until(lambda: p2.session.state.scenario.slip.sigma_y == pytest.approx(0.3), 5.0)
        assert p1.session.state.scenario.slip.sigma_y == pytest.approx(0.05)

        # rejoin: at once the lecturer's state and step again
        s1.click_button(s1.gui_by_label("Rejoin the lecturer").uuid)
        assert s1.wait_for(lambda: step2 in _banner(s1), timeout=10)
        assert _until(lambda: p1.session.state.scenario == lpanel.session.state.scenario, 5.0)

        # a student cannot lead: the lecturer's controls sent from a student's tab name nothing
        # of its GUI (dropped), its own changes stay in its session
        before = lpanel.session.state.scenario
        for uuid, value in (
            (lect.gui_by_label("Lead the class").uuid, False),
            (lect.gui_by_label(SIGMA_Y).uuid, 0.45),
            (lect.gui_by_label("Next step ▶").uuid, True),
        ):
            s2.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})
        time.sleep(0.5)
        assert lpanel.h["lead"].value is True
        assert lpanel.session.state.scenario == before
        assert p1.session.state.scenario == before and p2.session.state.scenario == before
        assert p2.following  # nothing of its own happened

        # leading paused: followers keep the last state
        lect.set_gui_value(lect.gui_by_label("Lead the class").uuid, False)
        assert lect.wait_for(lambda: "Leading paused" in _banner(lect), timeout=10)
        lect.set_gui_value(lect.gui_by_label(SIGMA_Y).uuid, 0.1)
        assert _until(lambda: lpanel.session.state.scenario.slip.sigma_y == pytest.approx(0.1), 5.0)
        time.sleep(0.5)
        assert p2.session.state.scenario == before
    finally:
        for c in (lect, s1, s2):
            c.close()


def test_a_server_without_a_class_has_no_follow_panel(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    app = ExplorerServer(port=0)
    try:
        assert app.follow is None and not app.access.active
        assert _http(app.port, "/?lead=anything")[0] == 200  # served as before
        c = ViserTestClient(app.port, timeout=TIMEOUT)
        assert c.wait_for(lambda: len(app.sessions) == 1, timeout=TIMEOUT)
        assert not app.follow_panels and next(iter(app.sessions.values())).on_submit is None
        c.close()
    finally:
        app.stop()


# ------------------------------------------------------------------------------ 30 followers, 2 processes
FOLLOWERS = 30


def test_thirty_followers_through_two_processes_reach_the_lecturer_within_a_second(tmp_path, monkeypatch):
    from patchviz.app.pool import ServerPool

    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    pool = ServerPool("default", port=0, processes=2, front="proxy", access=ClassAccess(TOKEN, CODE))
    followers: list = []
    lect = None
    try:
        assert pool.relay is not None
        status, _, body, dt = _http(pool.port, "/")  # through the front: refused at once
        assert status == 403 and b"join code" in body and dt < 1.0
        lect = classroom.FrameClient(pool.port, timeout=TIMEOUT, headers={"Cookie": f"{LEAD_COOKIE}={TOKEN}"})
        assert lect.wait_for(lambda: lect.gui_by_label("Lead the class") is not None, timeout=TIMEOUT)
        followers = follow_class.connect_followers(pool.port, f"{JOIN_COOKIE}={CODE}", FOLLOWERS)
        assert min(pool.served) >= FOLLOWERS // 2  # the tabs are spread over both processes
        for f in followers:
            c = f.client
            assert c.wait_for(lambda c=c: "Following the lecturer" in _banner(c), timeout=TIMEOUT)
            assert c.wait_for(lambda f=f: f.key() is not None, timeout=TIMEOUT)
            assert c.gui_by_label("Lead the class") is None
        time.sleep(1.0)  # every session has rendered its first frame

        plan = follow_class.moves(lect, mu=0.8, sigma_y=0.2)
        lat = follow_class.run_moves(followers, plan)
        worst = {k: round(max(v), 3) for k, v in lat.items()}
        print(f"slowest follower per move (s): {worst}")
        assert len(lat) == 5 and all(len(v) == FOLLOWERS for v in lat.values())
        assert all(v < 1.0 for v in worst.values()), worst

        # a student without the token cannot lead: the lecturer's controls from its tab and its
        # own moves reach nobody else
        rogue, others = followers[0], followers[1:]
        state = follow_class.readout_key(lect)
        assert all(f.key() == state for f in followers)
        for uuid, value in (
            (lect.gui_by_label("Lead the class").uuid, False),
            (lect.gui_by_label(SIGMA_Y).uuid, 0.45),
            (lect.gui_by_label("Lesson").uuid, load_lesson("ch1_slips").title),
        ):
            rogue.client.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})
        rogue.client.set_gui_value(rogue.client.gui_by_label(SIGMA_Y).uuid, 0.05)
        assert rogue.client.wait_for(lambda: "Exploring on your own" in _banner(rogue.client), timeout=10)
        assert rogue.client.wait_for(lambda: rogue.key() != state, timeout=10)
        time.sleep(1.0)
        assert follow_class.readout_key(lect) == state
        assert all(f.key() == state for f in others)
    finally:
        for f in followers:
            f.client.close()
        if lect is not None:
            lect.close()
        pool.stop()


def test_followers_take_the_transient_mode_and_its_timeline(klass):
    lect, lpanel = _join(klass, f"{LEAD_COOKIE}={TOKEN}")
    st, panel = _join(klass, f"{JOIN_COOKIE}={CODE}")
    try:
        tp = panel.session.transient
        assert _until(lambda: panel.last is not None, 10.0) and not tp.on
        lect.set_gui_value(lect.gui_by_label("Transient mode").uuid, True)
        assert _until(lambda: tp.on, 10.0)
        sbar = next(g for g in lect.gui_components() if (g.label or "").startswith("s̄ = s/2a"))
        lect.set_gui_value(sbar.uuid, 1.0)
        assert _until(lambda: tp.h["s_bar"].value == pytest.approx(1.0), 10.0)
        assert panel.following and panel.last.s_bar == pytest.approx(1.0)
        assert panel.session.scenario.transient == lpanel.session.current()[1].scenario.transient
        lect.set_gui_value(lect.gui_by_label("Transient mode").uuid, False)
        assert _until(lambda: not tp.on, 10.0) and panel.following
    finally:
        for c in (lect, st):
            c.close()
