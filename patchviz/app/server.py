"""The viser server of the explorer: one :class:`ClientSession` per browser tab.

The shared scene (``server.scene``) holds only what every client sees alike (the up direction
and the light); everything that depends on a client's inputs lives in ``client.scene`` and
``client.gui`` and is released when the client disconnects.

One server may serve a whole class, so nothing a client sends may break it or another client's
session. Every GUI message of a client passes :class:`InputGuard` before viser applies it: values
a browser can never send (a wrong type, NaN or inf, an option that is not offered, a slider value
outside the slider, a text longer than MAX_TEXT) are refused with a notification that names the
control, the value and the valid range, and the control is set back; a client that floods the
server with messages has the excess dropped. File uploads are refused unless they come from an
upload control and are at most MAX_UPLOAD_BYTES. At most ``max_clients`` tabs get a session.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import logging
import math
import numbers
import socket
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import viser
import viser._messages as vmsg

from ..scenario import MAX_FILE_BYTES, Scenario, default_scenario
from ..viz.viewplan import FrameCache, SweepCache
from . import viser_patches
from .follow import (
    CODE_PARAM,
    LEAD_PARAM,
    ClassAccess,
    FollowHub,
    FollowPanel,
    connection_cookies,
    process_request_gate,
)
from .session import ClientSession, warm_up
from .worker import RenderGate

log = logging.getLogger(__name__)

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
MAX_CLIENTS = 64  # browser tabs with a session at one time; more get a "server full" page
MAX_TEXT = 200  # characters in a text control
MAX_UPLOAD_BYTES = MAX_FILE_BYTES  # an upload is a scenario file at most
RATE = 100.0  # GUI messages per second a client may send on average (a browser sends <= 20/s/control)
BURST = 200.0  # ... and in one burst
SWITCH_INTERVAL = 0.001  # s, the interpreter's thread switch interval in a server process
NOTIFY_INTERVAL = 2.0  # s between two "refused" notifications of one client
RELEASE_EVERY = 20  # disconnects between two release_memory() calls (and when the last one leaves)


def _is_real(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def check_gui_value(handle: Any, value: Any) -> tuple[str, bool] | None:
    """Why ``value`` cannot come from the browser for ``handle``: ``(message, restore)`` or None.

    ``restore`` is False for a finite slider value outside the slider (the slider's own number
    box sends those while the user types, e.g. "1" on the way to "100"; the box clamps on blur),
    True otherwise (the control is set back to the server's value)."""
    label = getattr(handle, "label", None) or "control"
    if isinstance(handle, viser.GuiButtonHandle):
        return None
    if isinstance(handle, (viser.GuiSliderHandle, viser.GuiNumberHandle)):
        if not _is_real(value):
            return f"{label} = {value!r} is not a number; valid: a finite number", True
        try:
            v = float(value)
        except OverflowError:
            v = math.nan
        lo, hi = handle.min, handle.max
        rng = f"{lo:g} to {hi:g}" if lo is not None and hi is not None else "finite"
        if not math.isfinite(v):
            return f"{label} = {value!r} is not finite; valid range: {rng}", True
        if isinstance(handle, viser.GuiSliderHandle) and not (
            lo - 1e-9 * max(1.0, abs(lo)) <= v <= hi + 1e-9 * max(1.0, abs(hi))
        ):
            return f"{label} = {value!r} is out of range; valid range: {rng}", False
        return None
    if isinstance(handle, viser.GuiCheckboxHandle):
        if not isinstance(value, bool):
            return f"{label} = {value!r} is not a boolean; valid values: true, false", True
        return None
    if isinstance(handle, viser.GuiDropdownHandle):
        options = tuple(handle.options)
        if not isinstance(value, str) or value not in options:
            shown = repr(value) if len(repr(value)) <= 80 else repr(value)[:77] + "..."
            return f"{label} = {shown} is not an option; valid: one of {len(options)} options", True
        return None
    if isinstance(handle, viser.GuiTextHandle):
        if not isinstance(value, str):
            return f"{label} = {value!r} is not text; valid: a string", True
        if len(value) > MAX_TEXT:
            return f"{label} has {len(value)} characters; valid: at most {MAX_TEXT}", True
        return None
    # other inputs (none in the explorer): the type the control holds
    current = getattr(handle, "value", None)
    if current is not None and not isinstance(value, (type(current), list, tuple)):
        return f"{label} = {value!r} has the wrong type; valid: {type(current).__name__}", True
    return None


class InputGuard:
    """Checks every GUI message and file upload of one client before viser handles it.

    It replaces viser's handlers for ``GuiUpdateMessage``, ``FileTransferStartUpload`` and
    ``FileTransferPart`` on the client's connection by wrappers that call the originals only for
    acceptable messages (viser's GuiApi keeps its handlers as bound methods, registered on the
    connection of ``client.gui``)."""

    def __init__(self, client: viser.ClientHandle, max_upload: int = MAX_UPLOAD_BYTES):
        self.client = client
        self.gui = client.gui
        self.max_upload = int(max_upload)
        self.refused = 0
        self.dropped = 0
        self._tokens = BURST
        self._t_tokens = time.monotonic()
        self._last_notice = -math.inf
        self._lock = threading.Lock()
        iface = self.gui._websock_interface
        self._iface = iface
        self._orig_update = self.gui._handle_gui_updates
        self._orig_start = self.gui._handle_file_transfer_start
        self._orig_part = self.gui._handle_file_transfer_part
        for cls, orig, new in (
            (vmsg.GuiUpdateMessage, self._orig_update, self._on_update),
            (vmsg.FileTransferStartUpload, self._orig_start, self._on_upload_start),
            (vmsg.FileTransferPart, self._orig_part, self._on_upload_part),
        ):
            iface.unregister_handler(cls, orig)
            iface.register_handler(cls, new)

    # ------------------------------------------------------------------ helpers
    def _take_token(self) -> bool:
        with self._lock:
            now = time.monotonic()
            self._tokens = min(BURST, self._tokens + (now - self._t_tokens) * RATE)
            self._t_tokens = now
            if self._tokens < 1.0:
                return False
            self._tokens -= 1.0
            return True

    def _notify(self, body: str) -> None:
        now = time.monotonic()
        if now - self._last_notice < NOTIFY_INTERVAL:
            return
        self._last_notice = now
        try:
            self.client.add_notification("Input refused", body, color="red", auto_close_seconds=6.0)
        except Exception:  # the client may be gone
            log.debug("notification failed", exc_info=True)

    def _restore(self, uuid: str, handle: Any) -> None:
        """Send the server's value of the control back (the browser applied the refused one)."""
        try:
            self._iface.queue_message(vmsg.GuiUpdateMessage(uuid, {"value": handle.value}))
        except Exception:
            log.debug("restore failed", exc_info=True)

    # ------------------------------------------------------------------ handlers
    async def _on_update(self, client_id: int, message: vmsg.GuiUpdateMessage) -> None:
        if not self._take_token():
            self.dropped += 1
            if self.dropped == 1 or self.dropped % 1000 == 0:
                log.warning("client %s sends too many GUI messages: %d dropped", client_id, self.dropped)
            self._notify(f"too many inputs; valid: at most {RATE:g} per second")
            return
        handle = self.gui._gui_input_handle_from_uuid.get(message.uuid)
        updates = message.updates
        if handle is None:
            return  # unknown or removed control: viser ignores it too
        if not isinstance(updates, dict) or set(updates) != {"value"}:
            self.refused += 1
            self._notify(f"{getattr(handle, 'label', 'control')}: only its value can be set")
            return
        problem = check_gui_value(handle, updates["value"])
        if problem is not None:
            self.refused += 1
            msg, restore = problem
            self._notify(msg + (f"; kept {handle.value!r}" if _is_real(handle.value) else ""))
            if restore:
                self._restore(message.uuid, handle)
            return
        await self._orig_update(client_id, message)

    def _on_upload_start(self, client_id: int, message: vmsg.FileTransferStartUpload) -> None:
        handle = self.gui._gui_input_handle_from_uuid.get(message.source_component_uuid)
        size, parts = message.size_bytes, message.part_count
        if not isinstance(handle, viser.GuiUploadButtonHandle):
            self.refused += 1
            self._notify("upload refused: this page has no upload control for it")
            return
        if not (_is_real(size) and _is_real(parts)) or not (
            0 <= size <= self.max_upload and 0 <= parts <= max(1, size)
        ):
            self.refused += 1
            self._notify(
                f"upload of {size!r} bytes in {parts!r} parts refused; valid: at most "
                f"{self.max_upload} bytes (1 MB)"
            )
            return
        self._orig_start(client_id, message)

    def _on_upload_part(self, client_id: int, message: vmsg.FileTransferPart) -> None:
        states = self.gui._current_file_upload_states
        state = states.get(message.transfer_uuid)
        if state is None:
            return
        content = message.content
        if not isinstance(content, (bytes, bytearray)) or (
            state["transferred_bytes"] + len(content) > min(self.max_upload, state["total_bytes"])
        ):
            states.pop(message.transfer_uuid, None)  # drop what was buffered
            self.refused += 1
            self._notify(f"upload refused: more than the declared size or {self.max_upload} bytes")
            return
        self._orig_part(client_id, message)


def settle_heap() -> None:
    """Once a server process has started (modules imported, kernels compiled, the warm-up
    run): collect, then move every object still alive into the interpreter's permanent
    generation (``gc.freeze``). The start-up heap (numpy, scipy, numba, viser and the warm
    caches) is then never scanned again, so a full collection while a class connects costs the
    tabs' objects only (measured in a join storm: full collections of 100-370 ms, which stall
    every tab's frames, before; at most 68 ms after). Only for a process that serves (``patchviz serve``): an
    object frozen here that later becomes cyclic garbage is not freed."""
    gc.collect()
    gc.freeze()


def release_memory() -> None:
    """Collect reference cycles and hand freed heap pages back to the system (glibc's
    ``malloc_trim``), so that the server's memory falls again after a class has left."""
    gc.collect()
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


def exposure_warning(host: str) -> str | None:
    """The warning printed when the explorer listens beyond this machine (None for loopback)."""
    if host in LOCAL_HOSTS:
        return None
    where = "all network interfaces" if host in ("", "0.0.0.0", "::") else host
    return (
        f"warning: the explorer listens on {where}: anyone who can reach this machine on the port "
        "can use it (no password). Use it only on a trusted network (e.g. a classroom behind a "
        "firewall); use --host 127.0.0.1 to keep it local."
    )


SHARED_PORT_SUPPORTED = sys.platform.startswith("linux") and hasattr(socket, "SO_REUSEPORT")
_SHARE_LOCK = threading.Lock()


@contextlib.contextmanager
def _serve_hooks(shared: bool = False, access: ClassAccess | None = None) -> Iterator[None]:
    """While a viser server binds inside this block, viser's ``websockets.asyncio.server.serve``
    call gets the explorer's hooks. ``shared``: the listening socket gets SO_REUSEPORT (the
    extra keyword goes to ``loop.create_server``), so several explorer processes listen on one
    address and the kernel (Linux) hands each new connection to one of them. ``access``: every
    request (page, assets, websocket handshake) passes :meth:`ClassAccess.decide` before
    viser's own ``process_request`` (the lecturer's and the join code's redirects and refusal
    pages, :mod:`patchviz.app.follow`)."""
    import websockets.asyncio.server as ws_server

    original = ws_server.serve

    def serve(*args: Any, **kwargs: Any) -> Any:
        if shared:
            kwargs.setdefault("reuse_port", True)
        if access is not None and access.active:
            kwargs["process_request"] = process_request_gate(access, kwargs.get("process_request"))
        return original(*args, **kwargs)

    with _SHARE_LOCK:
        ws_server.serve = serve  # type: ignore[misc, assignment]
        try:
            yield
        finally:
            ws_server.serve = original  # type: ignore[misc]


def _shown_host(host: str) -> str:
    """The host of the printed addresses."""
    if exposure_warning(host) is None:
        return "localhost"
    shown = "<this machine's address>" if host in ("", "0.0.0.0", "::") else host
    if ":" in shown and not shown.startswith("["):
        shown = f"[{shown}]"  # an IPv6 address in a URL
    return shown


def address_line(host: str, port: int, extra: str = "Ctrl-C to stop") -> str:
    """The line ``patchviz serve`` prints first: the address to open (``serve --processes N``
    reads the port of each of its processes from it, :data:`patchviz.app.pool.PORT_RE`)."""
    return f"patchviz explorer: http://{_shown_host(host)}:{port}  ({extra})"


def class_lines(host: str, port: int, access: ClassAccess) -> list[str]:
    """The lines ``patchviz serve`` prints after the address for a class: the students'
    address (with the join code) and the lecturer's (with the token; opened on the machine
    that runs the explorer, hence localhost when it listens on every interface)."""
    if not access.active:
        return []
    shown = _shown_host(host)
    code = f"?{CODE_PARAM}={access.join_code}" if access.join_code is not None else ""
    lines = [f"  students open:  http://{shown}:{port}/{code}"]
    if access.lead_token is not None:
        lead_host = "localhost" if host in ("", "0.0.0.0", "::") else shown
        lines.append(
            f"  lecturer opens: http://{lead_host}:{port}/?{LEAD_PARAM}={access.lead_token}"
            "  (keep it to yourself: it leads every student tab that follows)"
        )
    return lines


class ExplorerServer:
    """A running explorer. ``port=0`` picks a free port (see :attr:`port`).

    ``shared_port=True`` (Linux; ``patchviz serve --processes N``): listen on ``host:port``
    together with other explorer processes (SO_REUSEPORT; the kernel spreads the connections);
    raises OSError when that exact port cannot be had.
    """

    def __init__(
        self,
        scenario: Scenario | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        preset_dirs: tuple[Path, ...] = (),
        max_clients: int = MAX_CLIENTS,
        shared_port: bool = False,
        gate: RenderGate | None = None,
        data: Any = None,
        presenter: bool = False,
        access: ClassAccess | None = None,
        relay: str | None = None,
    ):
        if isinstance(max_clients, bool) or not isinstance(max_clients, int) or max_clients < 1:
            raise ValueError(f"max_clients = {max_clients!r} is out of range; valid range: integer >= 1")
        if shared_port and not SHARED_PORT_SUPPORTED:
            raise ValueError("shared_port = True is not supported here; valid: Linux (SO_REUSEPORT)")
        if shared_port and not 1 <= port <= 65535:
            raise ValueError(f"port = {port!r} is out of range with shared_port; valid range: 1-65535")
        self.scenario = scenario if scenario is not None else default_scenario()
        self.max_clients = max_clients
        # renders hold the GIL for milliseconds; a short switch interval lets viser's event loop
        # (inputs in, frames out) in between instead of every 5 ms, the default
        sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL))
        self.warm_up_seconds = warm_up(self.scenario)
        # the first frame of every tab (and of Reset): solved, built and swept once per process
        # for all the tabs that show the start scenario (see patchviz.app.session)
        self.start_frames = FrameCache()
        self.start_sweeps = SweepCache()
        self.preset_dirs = tuple(Path(p) for p in preset_dirs)
        self.gate = gate if gate is not None else RenderGate()
        self.data = data  # a real tyre for every tab's Data tab (patchviz serve --data)
        self.presenter = bool(presenter)  # every tab starts in the presenter mode (--presenter)
        self.access = access if access is not None else ClassAccess()
        # viser's fast paths and its thread-safe message wake-up, before its first buffer exists
        viser_patches.install()
        with _serve_hooks(shared_port, self.access):
            self.server = viser.ViserServer(host=host, port=port, label="patchviz", verbose=False)
        if shared_port and self.port != port:  # viser moved on to the next free port
            self.server.stop()
            raise OSError(f"cannot listen on {host}:{port} together with the other explorer processes")
        self.server.scene.set_up_direction("+z")
        self.server.gui.configure_theme(control_width="large", show_logo=False)
        self._lock = threading.Lock()
        self.sessions: dict[int, ClientSession] = {}
        self.guards: dict[int, InputGuard] = {}
        # a class with a lecturer: the process's follow hub and each tab's follow panel
        self.follow = FollowHub(relay) if self.access.lead_token is not None else None
        self.follow_panels: dict[int, FollowPanel] = {}
        self.refused_full = 0
        self._disconnects = 0
        self._build_lock = threading.Lock()  # held while a new tab's session and GUI are built
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watch_busy, daemon=True, name="patchviz-busy")
        self._watch.start()
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    @property
    def host(self) -> str:
        return str(self.server.get_host())

    def _on_connect(self, client: viser.ClientHandle) -> None:
        guard = InputGuard(client)  # before any control exists
        with self._lock:
            full = len(self.sessions) >= self.max_clients
            if full:
                self.refused_full += 1
            else:
                self.guards[client.client_id] = guard
        if full:
            client.gui.add_markdown(
                f"**The explorer is full** ({self.max_clients} tabs are open). "
                "Close another tab or try again later."
            )
            return
        try:
            # one tab's GUI is built at a time: a dozen tabs that connect together would
            # otherwise each take the interpreter in turn with the tabs already drawing, whose
            # frames then wait for all of them (a "join storm"); built one after the other, a
            # drawing tab shares the interpreter with one builder only
            # and it takes its turn at the render gate after the renders waiting now: the tabs
            # already drawing keep their pace (a build would otherwise share the interpreter
            # with their renders, each at half speed)
            with self._build_lock, self.gate.background():
                session = ClientSession(self, client, self.scenario)
        except Exception:
            with self._lock:
                self.guards.pop(client.client_id, None)
            log.exception("could not open a session for client %s", client.client_id)
            return
        panel = None
        if self.follow is not None:
            lecturer = self.access.is_lecturer(connection_cookies(self.server, client.client_id))
            try:
                panel = FollowPanel(session, self.follow, lead=lecturer)
            except Exception:
                log.exception("could not add the follow panel of client %s", client.client_id)
        with self._lock:
            if client.client_id in self.guards:  # not disconnected meanwhile
                self.sessions[client.client_id] = session
                if panel is not None:
                    self.follow_panels[client.client_id] = panel
                session = panel = None
        if panel is not None:
            panel.close()
        if session is not None:  # the client left while its session was built
            session.close()

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.get(client.client_id)
            self.guards.pop(client.client_id, None)
            panel = self.follow_panels.pop(client.client_id, None)
        if panel is not None:
            panel.close()
        if session is not None:
            session.close()  # stop its worker and drop its handles before forgetting it
        with self._lock:
            self.sessions.pop(client.client_id, None)
            self._disconnects += 1
            release = not self.sessions or self._disconnects % RELEASE_EVERY == 0
        if release:
            release_memory()

    def _watch_busy(self) -> None:
        """Every 0.1 s: each tab whose newest request waits for its frame longer than 0.3 s
        shows "computing…" (cheap: a comparison per tab)."""
        while not self._stop.wait(0.1):
            with self._lock:
                sessions = list(self.sessions.values())
            now = time.monotonic()
            for s in sessions:
                try:
                    s.check_busy(now)
                except Exception:  # a tab that is closing
                    log.debug("busy check failed", exc_info=True)

    def stop(self) -> None:
        self._stop.set()
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
            self.guards.clear()
            self.follow_panels.clear()
        if self.follow is not None:
            self.follow.close()
        for s in sessions:
            s.close()
        self.server.stop()


def serve(
    scenario: Scenario | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    max_clients: int = MAX_CLIENTS,
    shared_port: bool = False,
    data: Any = None,
    presenter: bool = False,
    access: ClassAccess | None = None,
    relay: str | None = None,
    print_class: bool = True,
) -> int:
    """Run the explorer until Ctrl-C; prints the URL. Returns the exit status. ``data``: a real
    tyre (:class:`~patchviz.tyres.sources.TyreData`) every tab's Data tab starts with.
    ``access``: the lecturer's token and the join code of a class (:mod:`patchviz.app.follow`;
    with ``print_class`` the students' and the lecturer's addresses are printed); ``relay``:
    the address of a pool's follow relay."""
    app = ExplorerServer(
        scenario,
        host=host,
        port=port,
        max_clients=max_clients,
        shared_port=shared_port,
        data=data,
        presenter=presenter,
        access=access,
        relay=relay,
    )
    settle_heap()
    warning = exposure_warning(host)
    print(address_line(host, app.port), flush=True)
    if print_class and access is not None:
        for line in class_lines(host, app.port, access):
            print(line, flush=True)
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("stopping", flush=True)
    finally:
        app.stop()
    return 0
