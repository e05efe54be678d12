"""A lecturer who leads a class: the lecturer's tab drives every student tab that follows it.

``patchviz serve --host 0.0.0.0`` (or ``--lecturer``) makes a random lecturer token
(:func:`new_token`) and prints two addresses: the students' (``http://host:port/``, with
``?code=CODE`` under ``--join-code CODE``) and the lecturer's (``http://host:port/?lead=TOKEN``).

Who is who (:class:`ClassAccess`). viser serves the page and the websocket on one port and
drops the query string before it looks at a request, so the explorer looks at every request
first (websockets' ``process_request`` hook, installed by the server): the lecturer's page
request ``/?lead=TOKEN`` is answered with a redirect to ``/`` that stores the token in an
HTTP-only cookie (so the token leaves the address bar, which a projector would show); the
browser sends that cookie with the websocket handshake of the page, and the server reads it
from the handshake of the tab's connection. A wrong token gets a refusal page. With a join
code, every request (page, assets, websocket) without the code, either ``?code=CODE`` or its
cookie (or the lecturer's cookie), is refused at once with a short HTML page that says how to
get in; ``?code=CODE`` is redirected to ``/`` with the code in a cookie. The same check runs in
every explorer process, whether one process serves the class or several (the shared port or the
proxy front passes each connection to a process unchanged), so the behaviour is the same.

Following (:class:`FollowHub`, :class:`FollowPanel`). A lecturer tab publishes its state after
every change (the session's ``on_submit`` hook): the explorer state (scenario, display
options, the control-only values), the lesson and its step, and the transient timeline's s̄
when the tab is in the transient mode (:class:`Lead`). Each process has one hub: it keeps the
newest lead and, on its own thread, applies it to every tab of the process that follows
(:meth:`~patchviz.app.session.ClientSession.set_state` and ``submit``, so a follower renders as
if its own controls had moved; the lesson box shows the same step). A student tab follows by
default as soon as a lecturer has published; any input of its own (a slider, a preset, a lesson
step, Reset) makes it explore on its own, and "Rejoin the lecturer" brings it back to the
newest lead at once. A student tab never publishes: it has no lead controls, a lead control's
id sent from it names no control of its GUI and is dropped by the input guard, and its own
changes stay in its session. The presenter mode (text size, line width) stays each tab's own.

Across processes (``--processes N``) the pool's parent runs a :class:`Relay`: a loopback TCP
server whose address and key the explorer processes get from their environment; each process
connects with the key and sends the leads its lecturer tabs publish, one JSON line each; the
relay passes every line at once to the other processes (and the newest one to a process that
connects later), whose hubs apply it. A line costs well under a millisecond to relay, so a
follower in another process sees the lead as quickly as one in the lecturer's process.
"""

from __future__ import annotations

import dataclasses
import hmac
import html
import json
import logging
import math
import os
import re
import secrets
import socket
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from http.cookies import CookieError, SimpleCookie
from typing import TYPE_CHECKING, Any
from urllib.parse import parse_qs, urlsplit

from ..lessons import list_lessons, load_lesson
from ..scenario import dumps_scenario, scenario_from_dict
from ..viz.controls import ExplorerState
from ..viz.scene import DisplayOptions
from ..viz.viewplan import FrameCache, SweepCache
from .lessons_panel import NO_LESSON

if TYPE_CHECKING:
    from .session import ClientSession

log = logging.getLogger(__name__)

LEAD_PARAM = "lead"  # ?lead=TOKEN: the lecturer's address
CODE_PARAM = "code"  # ?code=CODE: the students' address under --join-code
LEAD_COOKIE = "patchviz_lead"
JOIN_COOKIE = "patchviz_join"
# the class settings of a pool's explorer processes (serve --class-env)
ENV_TOKEN = "PATCHVIZ_CLASS_LEAD"
ENV_CODE = "PATCHVIZ_CLASS_CODE"
ENV_RELAY = "PATCHVIZ_CLASS_RELAY"
JOIN_CODE_RE = re.compile(r"[A-Za-z0-9_-]{1,64}")
TOKEN_BYTES = 24  # secrets.token_urlsafe(24): 32 characters, 192 random bits
MAX_LINE = 1 << 20  # bytes of one relayed lead at most (a scenario file is at most 1 MB)
RECONNECT = 0.5  # s between two attempts of a process to reach the relay
WIRE_VERSION = 1


def new_token() -> str:
    """A fresh random lecturer token (URL-safe)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def check_join_code(code: Any) -> str:
    """``code`` if it is a valid join code (1-64 letters, digits, '-' or '_'); else ValueError."""
    if not isinstance(code, str) or not JOIN_CODE_RE.fullmatch(code):
        shown = repr(code) if len(repr(code)) <= 80 else repr(code)[:77] + "..."
        raise ValueError(
            f"join_code = {shown} is not valid; valid: 1 to 64 characters, letters, digits, '-' or '_'"
        )
    return code


def _same(a: str | None, b: str | None) -> bool:
    return a is not None and b is not None and hmac.compare_digest(a.encode(), b.encode())


# ------------------------------------------------------------------------------ access
@dataclass(frozen=True)
class Answer:
    """An HTTP answer to a request the explorer does not pass on to viser."""

    status: int
    reason: str
    headers: tuple[tuple[str, str], ...]
    body: bytes


def _page(title: str, text: str) -> bytes:
    e = html.escape
    return (
        '<!doctype html><html lang="en"><head><meta charset="utf-8"><meta name="viewport" '
        f'content="width=device-width"><title>{e(title)}</title></head>'
        '<body style="font-family:sans-serif;max-width:36em;margin:4em auto;padding:0 1em;line-height:1.5">'
        f"<h1>{e(title)}</h1><p>{text}</p></body></html>"
    ).encode()


def _refuse(title: str, text: str) -> Answer:
    body = _page(title, text)
    headers = (
        ("Content-Type", "text/html; charset=utf-8"),
        ("Content-Length", str(len(body))),
        ("Cache-Control", "no-store"),
        ("Connection", "close"),
    )
    return Answer(403, "Forbidden", headers, body)


def _redirect(cookie: str, value: str) -> Answer:
    headers = (
        ("Location", "/"),
        ("Set-Cookie", f"{cookie}={value}; Path=/; HttpOnly; SameSite=Lax"),
        ("Content-Length", "0"),
        ("Cache-Control", "no-store"),
    )
    return Answer(303, "See Other", headers, b"")


def cookies_of(header_values: list[str]) -> dict[str, str]:
    """The cookies of a request's ``Cookie`` headers (malformed ones are skipped)."""
    out: dict[str, str] = {}
    for value in header_values:
        jar = SimpleCookie()
        try:
            jar.load(value)
        except CookieError:
            continue
        out.update({k: m.value for k, m in jar.items()})
    return out


@dataclass(frozen=True)
class ClassAccess:
    """Who may open the explorer and who leads: the lecturer's token (None: nobody leads) and
    the class's join code (None: anyone who reaches the port may open the page)."""

    lead_token: str | None = None
    join_code: str | None = None

    def __post_init__(self) -> None:
        if self.lead_token is not None and (
            not isinstance(self.lead_token, str) or not 16 <= len(self.lead_token) <= 200
        ):
            raise ValueError("lead_token is not valid; valid: a string of 16 to 200 characters")
        if self.join_code is not None:
            check_join_code(self.join_code)

    @property
    def active(self) -> bool:
        return self.lead_token is not None or self.join_code is not None

    def is_lecturer(self, cookies: Mapping[str, str]) -> bool:
        return _same(cookies.get(LEAD_COOKIE), self.lead_token)

    def admitted(self, cookies: Mapping[str, str]) -> bool:
        return (
            self.join_code is None
            or self.is_lecturer(cookies)
            or _same(cookies.get(JOIN_COOKIE), self.join_code)
        )

    def decide(self, target: str, cookies: Mapping[str, str], websocket: bool) -> Answer | None:
        """The answer to a request for ``target`` (path and query) with ``cookies``, or None
        to pass it on to viser (the page, its assets, the websocket)."""
        query = parse_qs(urlsplit(target).query, keep_blank_values=True)
        if not websocket and self.lead_token is not None and LEAD_PARAM in query:
            if _same(query[LEAD_PARAM][-1], self.lead_token):
                return _redirect(LEAD_COOKIE, self.lead_token)
            return _refuse(
                "Not the lecturer's address",
                "This lecturer key is not the one of this explorer. Open the lecturer's address "
                "that <code>patchviz serve</code> printed, or the students' address.",
            )
        if not websocket and self.join_code is not None and CODE_PARAM in query:
            if _same(query[CODE_PARAM][-1], self.join_code):
                return _redirect(JOIN_COOKIE, self.join_code)
            return _refuse(
                "Wrong join code",
                "This is not the join code of this class. Check the address your lecturer gave "
                "you: it ends in <code>?code=</code> and the class's code.",
            )
        if self.admitted(cookies):
            return None
        if websocket:
            return Answer(403, "Forbidden", (("Content-Length", "0"), ("Connection", "close")), b"")
        return _refuse(
            "This class needs a join code",
            "Open the address your lecturer gave you: this explorer's address followed by "
            "<code>?code=</code> and the class's code, e.g. <code>http://host:port/?code=…</code>.",
        )

    def env(self) -> dict[str, str]:
        """The environment that hands these settings to a pool's explorer processes."""
        out: dict[str, str] = {}
        if self.lead_token is not None:
            out[ENV_TOKEN] = self.lead_token
        if self.join_code is not None:
            out[ENV_CODE] = self.join_code
        return out

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> ClassAccess:
        e = os.environ if environ is None else environ
        return cls(e.get(ENV_TOKEN) or None, e.get(ENV_CODE) or None)


def process_request_gate(access: ClassAccess, inner: Callable[..., Any] | None) -> Callable[..., Any]:
    """A websockets ``process_request`` that answers with :meth:`ClassAccess.decide` and passes
    every other request on to ``inner`` (viser's page server)."""
    from websockets.datastructures import Headers
    from websockets.http11 import Response

    def gate(connection: Any, request: Any) -> Any:
        headers = request.headers
        websocket = str(headers.get("Upgrade", "")).lower() == "websocket"
        answer = access.decide(str(request.path), cookies_of(headers.get_all("Cookie")), websocket)
        if answer is not None:
            return Response(answer.status, answer.reason, Headers(list(answer.headers)), answer.body)
        return inner(connection, request) if inner is not None else None

    return gate


def connection_cookies(viser_server: Any, client_id: int) -> dict[str, str]:
    """The cookies of the websocket handshake of ``client_id`` (empty when it cannot be found:
    such a tab is a student)."""
    try:
        conn = viser_server._websock_server._live_connections[client_id]
        return cookies_of(conn.request.headers.get_all("Cookie"))
    except (AttributeError, KeyError, TypeError):
        return {}


# ------------------------------------------------------------------------------ the lead
_STATE_FIELDS = ("chi_gamma", "mu_finite", "stiffness_as_C", "carcass")
_LESSONS = dict(list_lessons())


@dataclass(frozen=True)
class Lead:
    """What a lecturer tab shows and its followers take over: the explorer state, the lesson
    (file stem, None outside a lesson) and its step ``step`` of ``steps``, the transient
    timeline's s̄ (None outside the transient mode; then the scenario holds the run's
    [transient] section) and whether it comes from a moving slider (``interactive``: the
    followers render coarse frames until it rests)."""

    state: ExplorerState
    lesson: str | None = None
    step: int = 0
    steps: int = 0
    s_bar: float | None = None
    interactive: bool = False

    def to_json(self) -> str:
        st = self.state
        d = {
            "v": WIRE_VERSION,
            "scenario": json.loads(dumps_scenario(st.scenario, "json")),  # inf as "inf"
            "display": {f.name: getattr(st.display, f.name) for f in dataclasses.fields(DisplayOptions)},
            **{k: getattr(st, k) for k in _STATE_FIELDS},
            "lesson": self.lesson,
            "step": self.step,
            "steps": self.steps,
            "s_bar": self.s_bar,
            "interactive": self.interactive,
        }
        return json.dumps(d, allow_nan=False, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str | bytes) -> Lead:
        """The lead of one relayed line; ValueError for anything that is not one."""
        try:
            d = json.loads(text)
        except (ValueError, UnicodeDecodeError) as exc:
            raise ValueError(f"lead is not JSON: {exc}") from None
        if not isinstance(d, dict) or d.get("v") != WIRE_VERSION:
            raise ValueError(f"lead is not a version {WIRE_VERSION} lead; valid: a JSON object with v = 1")
        try:
            scn = scenario_from_dict(d["scenario"])
            disp = dict(d["display"])
            if isinstance(disp.get("highlight"), list):
                disp["highlight"] = tuple(disp["highlight"])
            names = {f.name for f in dataclasses.fields(DisplayOptions)}
            display = DisplayOptions(**{k: v for k, v in disp.items() if k in names})
            carcass = tuple(float(x) for x in d["carcass"])
            if len(carcass) != 2 or not all(math.isfinite(x) for x in carcass):
                raise ValueError(f"carcass = {d['carcass']!r}; valid: two finite numbers")
            state = ExplorerState(
                scn,
                display,
                chi_gamma=_finite("chi_gamma", d["chi_gamma"]),
                mu_finite=_finite("mu_finite", d["mu_finite"]),
                stiffness_as_C=bool(d["stiffness_as_C"]),
                carcass=carcass,  # type: ignore[arg-type]
            )
            lesson = d.get("lesson")
            if lesson is not None and lesson not in _LESSONS:
                raise ValueError(f"lesson = {lesson!r} is not a lesson; valid: one of {', '.join(_LESSONS)}")
            step, steps = int(d.get("step", 0)), int(d.get("steps", 0))
            s_bar = d.get("s_bar")
            s_bar = None if s_bar is None else _finite("s_bar", s_bar)
        except (KeyError, TypeError) as exc:
            raise ValueError(f"lead is incomplete: {exc!r}") from None
        except ValueError as exc:
            raise ValueError(f"lead is not valid: {exc}") from None
        return cls(state, lesson, step, steps, s_bar, bool(d.get("interactive", False)))


def _finite(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{name} = {v!r} is not a finite number")
    return float(v)


def lead_of(session: ClientSession, interactive: bool = False) -> Lead:
    """The lead of a lecturer's tab as it is now."""
    try:
        state, tr = session.current()
    except ValueError:  # an invalid transient input: the steady state
        with session.lock:
            state, tr = session.state, None
    s_bar = None
    if tr is not None and tr.on and tr.scenario is not None:
        state = replace(state, scenario=tr.scenario)
        s_bar = float(tr.s_bar)
    lp = session.lessons
    lesson = getattr(lp.lesson, "name", None)
    steps = len(lp.lesson) if lp.lesson is not None else 0
    return Lead(state, lesson, int(lp.n) if lesson else 0, steps, s_bar, bool(interactive))


# ------------------------------------------------------------------------------ the hub
class FollowHub:
    """One per explorer process: the newest lead, the tabs that follow, the relay link.

    :meth:`publish` (a lecturer tab) and a line from the relay replace the newest lead; the
    hub's thread sends a published lead to the relay first, then applies the newest lead to
    every following tab that has not got it (a burst of leads collapses to the newest)."""

    def __init__(self, relay: str | None = None):
        self._cv = threading.Condition()
        self.latest: Lead | None = None
        self.serial = 0  # of the newest lead
        self._panels: set[FollowPanel] = set()
        self._due: set[FollowPanel] = set()
        # the plot sweeps of the followers: they show one state, so one follower's sweeps serve
        # all (their renders take turns at the process's render gate)
        self.sweeps = SweepCache()
        self.frames = FrameCache()  # and their frames (solve and scene)
        self._lessons: dict[str, Any] = {}
        self._outbox: str | None = None
        self._stopped = False
        self._sock: socket.socket | None = None
        self.relayed_in = 0
        self.relayed_out = 0
        self._thread = threading.Thread(target=self._run, name="patchviz-follow", daemon=True)
        self._thread.start()
        self._relay_thread = None
        if relay is not None:
            host, port, key = parse_relay(relay)
            self._relay_thread = threading.Thread(
                target=self._relay_loop, args=(host, port, key), name="patchviz-follow-relay", daemon=True
            )
            self._relay_thread.start()

    # -------------------------------------------------------------- tabs
    def attach(self, panel: FollowPanel) -> None:
        with self._cv:
            self._panels.add(panel)
            if panel.following and self.latest is not None:
                self._due.add(panel)
                self._cv.notify_all()

    def detach(self, panel: FollowPanel) -> None:
        with self._cv:
            self._panels.discard(panel)
            self._due.discard(panel)

    def request(self, panel: FollowPanel) -> None:
        """Apply the newest lead to ``panel`` (it rejoins)."""
        with self._cv:
            if self.latest is not None and panel in self._panels:
                self._due.add(panel)
                self._cv.notify_all()

    def lesson(self, name: str) -> Any:
        """The lesson ``name``, read once per process (None when it cannot be read)."""
        with self._cv:
            if name in self._lessons:
                return self._lessons[name]
        try:
            lesson = load_lesson(name)
        except (ValueError, OSError) as exc:
            log.warning("lesson %s not loaded: %s", name, exc)
            lesson = None
        with self._cv:
            self._lessons[name] = lesson
        return lesson

    def followers(self) -> int:
        with self._cv:
            return sum(1 for p in self._panels if not p.lead and p.following)

    # -------------------------------------------------------------- leads
    def publish(self, lead: Lead, relay: bool = True) -> None:
        """A lecturer tab of this process leads: ``lead`` becomes the newest."""
        line = None
        if relay and self._relay_thread is not None:
            try:
                line = lead.to_json()
            except ValueError:  # a value JSON cannot carry: this process only
                log.warning("lead not relayed: not JSON-serialisable", exc_info=True)
        self._take(lead, line)

    def _take(self, lead: Lead, line: str | None) -> None:
        with self._cv:
            self.latest = lead
            self.serial += 1
            if line is not None:
                self._outbox = line
            self._due = {p for p in self._panels if not p.lead}
            self._cv.notify_all()

    def received(self, line: str | bytes) -> None:
        """A lead from another process (one relay line); malformed lines are dropped."""
        try:
            lead = Lead.from_json(line)
        except ValueError as exc:
            log.warning("relayed lead dropped: %s", exc)
            return
        self.relayed_in += 1
        self._take(lead, None)

    def _run(self) -> None:
        for name in _LESSONS:  # read every lesson once, before the first lead needs one
            self.lesson(name)
        while True:
            with self._cv:
                while not self._stopped and not self._due and self._outbox is None:
                    self._cv.wait()
                if self._stopped:
                    return
                line, self._outbox = self._outbox, None
                due, self._due = self._due, set()
                lead, serial = self.latest, self.serial
            if line is not None:
                self._send(line)
            if lead is None:
                continue
            for panel in due:
                try:
                    panel.apply(lead, serial)
                except Exception:
                    if panel.session.closed:  # a tab that is closing
                        log.debug("lead not applied", exc_info=True)
                    else:  # the tab keeps its last state until the next lead: say why
                        log.exception("lead not applied to client %s", panel.session.client.client_id)

    # -------------------------------------------------------------- relay link
    def _send(self, line: str) -> None:
        sock = self._sock
        if sock is None:
            return
        try:
            sock.sendall(line.encode() + b"\n")
            self.relayed_out += 1
        except OSError:
            log.warning("lead not relayed: the relay is gone")

    def _relay_loop(self, host: str, port: int, key: str) -> None:
        while not self._stopped:
            try:
                sock = socket.create_connection((host, port), timeout=5.0)
            except OSError:
                if self._wait(RECONNECT):
                    return
                continue
            sock.settimeout(None)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            try:
                sock.sendall(key.encode() + b"\n")
                self._sock = sock
                for line in _lines(sock):
                    self.received(line)
            except OSError:
                pass
            finally:
                self._sock = None
                sock.close()
            if self._wait(RECONNECT):
                return

    def _wait(self, seconds: float) -> bool:
        with self._cv:
            self._cv.wait_for(lambda: self._stopped, seconds)
            return self._stopped

    def close(self) -> None:
        with self._cv:
            self._stopped = True
            self._panels.clear()
            self._due.clear()
            self._cv.notify_all()
        sock = self._sock
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        self._thread.join(5.0)


def _lines(sock: socket.socket) -> Any:
    """The newline-terminated lines of ``sock`` until it closes (a line longer than
    :data:`MAX_LINE` ends the connection)."""
    buf = b""
    while True:
        data = sock.recv(1 << 16)
        if not data:
            return
        buf += data
        while b"\n" in buf:
            line, buf = buf.split(b"\n", 1)
            yield line
        if len(buf) > MAX_LINE:
            raise OSError("relay line too long")


def parse_relay(text: str) -> tuple[str, int, str]:
    """``host:port:key`` of the relay (the pool hands it to its processes)."""
    host, _, rest = text.partition(":")
    port, _, key = rest.partition(":")
    if not host or not port.isdigit() or not key:
        raise ValueError(f"relay = {text[:40]!r} is not valid; valid: host:port:key")
    return host, int(port), key


# ------------------------------------------------------------------------------ the relay
class Relay:
    """The pool parent's relay: a loopback TCP server that passes each lead line of one
    explorer process to all the others (see the module docstring). ``address`` (host:port:key)
    goes into the processes' environment (:data:`ENV_RELAY`)."""

    def __init__(self, host: str = "127.0.0.1"):
        self.key = secrets.token_urlsafe(TOKEN_BYTES)
        self._server = socket.create_server((host, 0))
        self.host = host
        self.port = int(self._server.getsockname()[1])
        self._lock = threading.Lock()
        self._peers: list[socket.socket] = []
        self._latest: bytes | None = None
        self.lines = 0
        self.refused = 0
        self._stopped = False
        self._thread = threading.Thread(target=self._accept, name="patchviz-relay", daemon=True)
        self._thread.start()

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}:{self.key}"

    def _accept(self) -> None:
        while not self._stopped:
            try:
                conn, _ = self._server.accept()
            except OSError:
                return
            threading.Thread(target=self._peer, args=(conn,), daemon=True, name="patchviz-relay-peer").start()

    def _peer(self, conn: socket.socket) -> None:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        lines = None
        try:
            conn.settimeout(5.0)
            lines = _lines(conn)
            key = next(lines, b"")
            if not hmac.compare_digest(key, self.key.encode()):
                self.refused += 1
                conn.close()
                return
            conn.settimeout(None)
            with self._lock:
                self._peers.append(conn)
                if self._latest is not None:  # a process that joins late gets the newest lead
                    conn.sendall(self._latest)
            for line in lines:
                out = line + b"\n"
                with self._lock:
                    self._latest = out
                    self.lines += 1
                    for peer in self._peers:
                        if peer is not conn:
                            try:
                                peer.sendall(out)
                            except OSError:
                                pass
        except (OSError, StopIteration):
            pass
        finally:
            with self._lock:
                if conn in self._peers:
                    self._peers.remove(conn)
            conn.close()

    def stop(self) -> None:
        self._stopped = True
        self._server.close()
        with self._lock:
            for peer in self._peers:
                try:
                    peer.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass


# ------------------------------------------------------------------------------ one tab
FOLLOWING_STYLE = "background:#e6f4ea;border:1px solid #34a853"
EXPLORING_STYLE = "background:#fff4e5;border:1px solid #f29900"
LEADING_STYLE = "background:#e8f0fe;border:1px solid #1a73e8"


def _banner(style: str, text: str) -> str:
    return (
        f'<div role="status" style="{style};border-radius:6px;padding:6px 10px;font-size:0.95em">{text}</div>'
    )


class FollowPanel:
    """The follow banner and its buttons in one tab, and the tab's part in leading.

    ``lead=True`` (the tab came with the lecturer's token): the banner says the tab leads,
    "Lead the class" switches leading on and off, and every change of the tab is published.
    ``lead=False`` (a student): the banner, shown once a lecturer has published, says
    "Following the lecturer — step n of m" or "Exploring on your own" with a button to switch."""

    def __init__(self, session: ClientSession, hub: FollowHub, lead: bool):
        self.session = session
        self.hub = hub
        self.lead = bool(lead)
        self.following = not self.lead
        self._own_cache = session.cache
        self.applied = 0  # serial of the last lead applied
        self.last: Lead | None = None
        self._local = threading.local()
        gui = session.client.gui
        self.h: dict[str, Any] = {}
        # at the top of the control panel, above the title
        if self.lead:
            self.banner = gui.add_html(self._leading_html(), order=-3.0)
            self.h["lead"] = gui.add_checkbox("Lead the class", True, order=-2.0)
            self.h["lead"].on_update(self._lead_toggled)
            session.lessons.h["lesson"].on_update(self._lesson_picked)
        else:
            self.banner = gui.add_html("", order=-3.0, visible=False)
            self.h["explore"] = gui.add_button("Explore on my own", order=-2.0, visible=False)
            self.h["rejoin"] = gui.add_button("Rejoin the lecturer", order=-1.0, visible=False)
            self.h["explore"].on_click(lambda _e: self.explore())
            self.h["rejoin"].on_click(lambda _e: self.rejoin())
        session.on_submit = self._submitted
        self._share_sweeps()
        hub.attach(self)
        if self.lead:
            self._publish(False)

    # -------------------------------------------------------------- lecturer
    def _leading_html(self) -> str:
        on = self.h["lead"].value if "lead" in self.h else True
        text = (
            "<b>You lead the class</b>: every student tab that follows shows this tab's state and "
            "lesson step."
            if on
            else "<b>Leading paused</b>: the students who follow keep your last state; tick "
            "<i>Lead the class</i> to lead again."
        )
        return _banner(LEADING_STYLE if on else EXPLORING_STYLE, text)

    def _lead_toggled(self, _event: Any) -> None:
        self.banner.content = self._leading_html()
        self._share_sweeps()
        if self.h["lead"].value:
            self.last = None  # the followers may have rejoined meanwhile: lead again at once
            self._publish(False)

    def _lesson_picked(self, _event: Any) -> None:
        """Leaving the lesson changes no state (no submit): the followers leave it too. (A
        lesson picked shows its first step, which is published like any change.)"""
        if self.session.lessons.h["lesson"].value == NO_LESSON:
            self._publish(False, no_lesson=True)

    def _publish(self, interactive: bool, no_lesson: bool = False) -> None:
        if not self.lead or self.session.closed or not self.h["lead"].value:
            return
        lead = lead_of(self.session, interactive)
        if no_lesson:  # the lesson box's own callback may not have closed it yet
            lead = replace(lead, lesson=None, step=0, steps=0)
        if lead == self.last:  # nothing new (e.g. the lesson box's two callbacks of one pick)
            return
        self.last = lead
        self.hub.publish(lead)

    # -------------------------------------------------------------- every tab
    def _submitted(self, session: ClientSession, interactive: bool) -> None:
        """The session's ``on_submit`` hook: its state changed. (Never raises: the tab's own
        frame is already on its way.)"""
        try:
            if self.lead:
                self._publish(interactive)
            elif not getattr(self._local, "applying", False) and self.following:
                self.explore()  # an input of the student's own
        except Exception:
            log.exception("follow: the change of client %s not handled", self.session.client.client_id)

    # -------------------------------------------------------------- student
    def explore(self) -> None:
        """Stop following (the tab keeps its state)."""
        self.following = False
        self._share_sweeps()
        self._show()

    def rejoin(self) -> None:
        """Follow again: the newest lead is applied at once."""
        self.following = True
        self.applied = 0
        self._share_sweeps()
        self._show()
        self.hub.request(self)

    def _share_sweeps(self) -> None:
        """The plots of a tab that leads or follows come from the hub's sweeps (in the
        lecturer's process the lecturer's frame computes them for its followers), those of a
        tab that explores on its own from its own."""
        shared = self.following or (self.lead and "lead" in self.h and bool(self.h["lead"].value))
        self.session.cache = self.hub.sweeps if shared else self._own_cache
        self.session.frames = self.hub.frames if shared else None

    def apply(self, lead: Lead, serial: int) -> None:
        """Show ``lead`` in this tab (the hub's thread), unless the tab explores on its own."""
        s = self.session
        if self.lead or s.closed:
            return
        if not self.following:
            if not self.banner.visible:  # the first lead: the banner offers to rejoin
                self._show()
            return
        if serial <= self.applied:
            return
        self._local.applying = True
        try:
            with s.lock:
                if not self.following:
                    return
                lp = s.lessons
                stepped = False
                if lead.lesson is not None and (
                    lead.lesson != getattr(lp.lesson, "name", None) or lead.step != lp.n
                ):
                    stepped = self._show_step(lead)
                elif lead.lesson is None and lp.lesson is not None:
                    lp.h["lesson"].value = NO_LESSON  # the box's own callback closes the lesson
                own = s.state
                state = replace(
                    lead.state,
                    presenter=own.presenter,
                    display=replace(lead.state.display, line_scale=own.display.line_scale),
                )
                tp = s.transient
                synced = False
                if lead.s_bar is not None or tp.on:
                    if self.last is None or self.last.state.scenario != lead.state.scenario or not tp.on:
                        tp.sync_from(lead.state.scenario)
                        synced = True
                if stepped and not synced and lead.s_bar is None and s.state == state:
                    pass  # the lesson box has shown and submitted the step's state: the lead's
                else:
                    s.set_state(state)
                    if lead.s_bar is not None and tp.on:
                        tp.set_s_bar(lead.s_bar)  # renders
                    else:
                        s.submit(lead.interactive)
                self.applied = serial
                self.last = lead
        finally:
            self._local.applying = False
        self._show()

    def _show_step(self, lead: Lead) -> bool:
        """The lesson box at the lead's step: its text, the step's state, camera framing and
        plots (:meth:`~patchviz.app.lessons_panel.LessonPanel.go`); the lesson is read once
        per process. False when the step cannot be shown."""
        lp = self.session.lessons
        title = lp.lessons.get(lead.lesson)
        lesson = self.hub.lesson(lead.lesson) if lead.lesson is not None else None
        if title is None or lesson is None or not 1 <= lead.step <= len(lesson):
            return False
        if getattr(lp.lesson, "name", None) != lead.lesson:
            with self.session.syncing():  # the box's callback would read the lesson again
                lp.h["lesson"].value = title
            lp.lesson = lesson
        lp.go(lead.step)
        return True

    def banner_text(self) -> str:
        """The banner's words (for a student tab)."""
        if self.following:
            last = self.last or self.hub.latest
            where = (
                f" — step {last.step} of {last.steps}"
                if last is not None and last.lesson is not None and last.steps
                else ""
            )
            return f"Following the lecturer{where}"
        return "Exploring on your own — Rejoin"

    def _show(self) -> None:
        if self.lead or self.session.closed:
            return
        text = self.banner_text()
        if self.following:
            body = _banner(FOLLOWING_STYLE, f"<b>{html.escape(text)}</b>")
        else:
            body = _banner(
                EXPLORING_STYLE,
                "<b>Exploring on your own</b> — <i>Rejoin the lecturer</i> brings back the lecturer's state.",
            )
        visible = self.hub.latest is not None
        with self.session.syncing():
            if self.banner.content != body:
                self.banner.content = body
            if self.banner.visible != visible:
                self.banner.visible = visible
            for key, vis in (
                ("explore", visible and self.following),
                ("rejoin", visible and not self.following),
            ):
                if self.h[key].visible != vis:
                    self.h[key].visible = vis

    def close(self) -> None:
        self.hub.detach(self)
        self.following = False
        self.session.cache = self._own_cache  # the session clears its own cache when it closes, not the hub's
