"""The viser server of the explorer: one :class:`ClientSession` per browser tab.

The shared scene (``server.scene``) holds only what every client sees alike (the up direction
and the light); everything that depends on a client's inputs lives in ``client.scene`` and
``client.gui`` and is released when the client disconnects.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from pathlib import Path

import viser

from ..scenario import Scenario, default_scenario
from .session import ClientSession

log = logging.getLogger(__name__)


def _warm_up() -> None:
    """Load the compiled march once (from numba's cache) so the first client does not wait."""
    from ..core import table_6_1
    from ..core.steady import solve_numerical

    solve_numerical(table_6_1(), 0.05, 0.1, 1.0, n_xi=4, n_eta=2, fields=True)


class ExplorerServer:
    """A running explorer. ``port=0`` picks a free port (see :attr:`port`)."""

    def __init__(
        self,
        scenario: Scenario | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        preset_dirs: tuple[Path, ...] = (),
    ):
        self.scenario = scenario if scenario is not None else default_scenario()
        _warm_up()
        self.preset_dirs = tuple(Path(p) for p in preset_dirs)
        self.server = viser.ViserServer(host=host, port=port, label="patchviz", verbose=False)
        self.server.scene.set_up_direction("+z")
        self.server.gui.configure_theme(control_width="large", show_logo=False)
        self._lock = threading.Lock()
        self.sessions: dict[int, ClientSession] = {}
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    @property
    def host(self) -> str:
        return str(self.server.get_host())

    def _on_connect(self, client: viser.ClientHandle) -> None:
        session = ClientSession(self, client, self.scenario)
        with self._lock:
            self.sessions[client.client_id] = session

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.get(client.client_id)
        if session is not None:
            session.close()  # stop its worker and drop its handles before forgetting it
        with self._lock:
            self.sessions.pop(client.client_id, None)

    def stop(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for s in sessions:
            s.close()
        self.server.stop()


def serve(scenario: Scenario | None = None, host: str = "127.0.0.1", port: int = 8080) -> int:
    """Run the explorer until Ctrl-C; prints the URL. Returns the exit status."""
    app = ExplorerServer(scenario, host=host, port=port)
    shown = "localhost" if host in ("127.0.0.1", "localhost", "::1") else host
    print(f"patchviz explorer: http://{shown}:{app.port}  (Ctrl-C to stop)", flush=True)
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"warning: the explorer listens on {host}, reachable from other machines; "
            "use --host 127.0.0.1 to keep it local",
            file=sys.stderr,
            flush=True,
        )
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("stopping", flush=True)
    finally:
        app.stop()
    return 0
