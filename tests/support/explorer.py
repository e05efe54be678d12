"""Helpers shared by the headless explorer tests: connect a client and find its session, look up
a control by label, wait until the worker and the messages settle."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from patchviz.app.server import ExplorerServer

from .viser_client import ViserTestClient

TIMEOUT = 60.0


@pytest.fixture()
def explorer_app(tmp_path: Any, monkeypatch: Any) -> Iterator[ExplorerServer]:
    """An explorer on a free port with its own user folder (import it into a test module as
    ``app``)."""
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    server = ExplorerServer(port=0)
    yield server
    server.stop()


def connect_session(
    app: ExplorerServer, timeout: float = TIMEOUT, scene: bool = True, quiet: bool = True
) -> tuple[ViserTestClient, Any, str]:
    """A new client, its session and its id once the first frame is rendered (with ``scene``, once
    the stress surface has arrived; with ``quiet``, once the messages have stopped for 0.3 s)."""
    before = set(app.sessions)
    c = ViserTestClient(app.port, timeout=timeout)
    assert c.wait_for(lambda: len(set(app.sessions) - before) == 1, timeout=timeout)
    (cid,) = set(app.sessions) - before
    session = app.sessions[cid]
    assert session.worker.wait_idle(timeout)
    if scene:
        assert c.wait_for(lambda: c.scene_node("/patch/surface") is not None, timeout=timeout)
    if quiet:
        c.wait_quiet(0.3, timeout)
    return c, session, cid


def control(c: ViserTestClient, label: str) -> Any:
    """The GUI component with this label (the test fails when there is none)."""
    g = c.gui_by_label(label)
    assert g is not None, f"no control {label!r}"
    return g


def settle(c: ViserTestClient, session: Any, timeout: float = TIMEOUT) -> None:
    assert session.worker.wait_idle(timeout)
    c.wait_quiet(0.3, timeout)
