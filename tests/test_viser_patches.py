"""The fast paths around viser (patchviz.app.viser_patches) change nothing a client sees."""

from __future__ import annotations

import typing

import numpy as np
import viser

from patchviz.app.viser_patches import set_prop_fast, share_prop_hints


def test_shared_property_hints_are_the_hints_of_each_handle_class():
    assert share_prop_hints() and share_prop_hints()  # installed, idempotent
    server = viser.ViserServer(port=0, verbose=False)
    try:
        handles = [
            server.gui.add_slider("s", 0.0, 1.0, 0.1, 0.5),
            server.gui.add_html("<b>x</b>"),
            server.gui.add_markdown("y"),
            server.scene.add_label("/l", "z"),
            server.scene.add_line_segments("/ls", np.zeros((1, 2, 3)), (255, 0, 0)),
        ]
        for h in handles:
            assert h._prop_hints == typing.get_type_hints(type(h._impl.props))
        # assignment still casts and queues as viser does
        handles[0].value = 0.25
        assert handles[0].value == 0.25
        handles[1].content = "<i>new</i>"
        assert handles[1].content == "<i>new</i>"
        handles[4].points = np.ones((2, 2, 3))
        assert handles[4].points.dtype == np.float32 and handles[4].points.shape == (2, 2, 3)
        set_prop_fast(handles[2], "content", "fast")
        assert handles[2].content == "fast"
    finally:
        server.stop()


def test_a_message_event_set_from_another_thread_is_set_on_its_loop(monkeypatch):
    """asyncio.Event is not thread-safe: the patched event hands a set() from another thread
    to its loop (one hand-over pending at a time) and wakes the waiter there."""
    import asyncio
    import threading

    from patchviz.app.viser_patches import LoopSafeEvent

    threads: list[int] = []
    real_set = asyncio.Event.set

    def recorded(self):
        threads.append(threading.get_ident())
        real_set(self)

    monkeypatch.setattr(asyncio.Event, "set", recorded)
    loop = asyncio.new_event_loop()
    try:
        ev = LoopSafeEvent(loop)
        woke: list[bool] = []

        async def wait() -> None:
            await asyncio.wait_for(ev.wait(), 5.0)
            woke.append(True)

        def other_thread() -> None:
            for _ in range(1000):
                ev.set()

        async def main() -> None:
            task = asyncio.ensure_future(wait())
            await asyncio.sleep(0.01)
            th = threading.Thread(target=other_thread)
            th.start()
            await loop.run_in_executor(None, th.join)
            await task

        loop_thread = threading.get_ident()
        loop.run_until_complete(main())
        assert woke == [True] and ev.is_set()
        assert threads and set(threads) == {loop_thread}  # asyncio's set() ran on the loop only
        assert len(threads) <= 1000 and not ev._pending
    finally:
        loop.close()
    ev2 = LoopSafeEvent(loop)
    ev2.set()  # a closed loop: nothing to wake, no error
    assert not ev2.is_set() and not ev2._pending
    ev3 = LoopSafeEvent(loop, handover=False)  # for a caller that wakes the loop itself
    ev3.set()
    assert not ev3.is_set() and not ev3._pending


def test_a_message_queued_from_a_worker_thread_reaches_the_client():
    """With the patched buffers, messages queued from other threads (inside and outside an
    atomic block) still reach a client at once."""
    import threading
    import time

    from support.viser_client import ViserTestClient

    assert share_prop_hints()
    from patchviz.app.viser_patches import install

    assert install()
    server = viser.ViserServer(port=0, verbose=False)
    handles: dict = {}
    server.on_client_connect(lambda client: handles.setdefault("md", client.gui.add_markdown("start")))
    c = ViserTestClient(server.get_port(), timeout=30)
    try:
        assert c.wait_for(lambda: "md" in handles and c.markdown_texts(), timeout=30)
        client = next(iter(server.get_clients().values()))
        for i, atomic in enumerate((False, True, False, True)):

            def write(i=i, atomic=atomic):
                if atomic:
                    with client.atomic():
                        handles["md"].content = f"text {i}"
                else:
                    handles["md"].content = f"text {i}"

            t0 = time.perf_counter()
            th = threading.Thread(target=write)
            th.start()
            th.join()
            assert c.wait_for(lambda i=i: f"text {i}" in c.markdown_texts(), timeout=5)
            assert time.perf_counter() - t0 < 2.0
    finally:
        c.close()
        server.stop()


def test_the_explorer_server_gives_each_client_buffer_the_loop_safe_event(tmp_path, monkeypatch):
    from support.viser_client import ViserTestClient

    from patchviz.app.server import ExplorerServer
    from patchviz.app.viser_patches import LoopSafeEvent

    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    app = ExplorerServer(port=0)
    c = ViserTestClient(app.port, timeout=30)
    try:
        assert c.wait_for(lambda: len(app.sessions) == 1, timeout=30)
        (session,) = app.sessions.values()
        buffer = session.client._websock_connection.get_message_buffer()
        assert isinstance(buffer.message_event, LoopSafeEvent)
        assert not buffer.message_event._handover_on  # viser 1.1.1 wakes its loop itself
        assert session.worker.wait_idle(30)
    finally:
        c.close()
        app.stop()


def test_settling_the_heap_freezes_what_is_alive(monkeypatch):
    """settle_heap collects, then freezes (gc.freeze) what is still alive."""
    import gc

    from patchviz.app import server as server_module

    calls: list[str] = []
    monkeypatch.setattr(gc, "collect", lambda *a: calls.append("collect") or 0)
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    server_module.settle_heap()
    assert calls == ["collect", "freeze"]
