"""The latest-value worker and the process-wide render gate (one render at a time, first come,
first served), and ``gate_released`` for long computations inside a render."""

from __future__ import annotations

import threading
import time

import pytest

from patchviz.app.worker import LatestValueWorker, RenderGate, gate_released


def _pair(release: bool) -> tuple[dict[str, float], dict[str, float]]:
    gate = RenderGate(1)
    a_times: dict[str, float] = {}
    b_times: dict[str, float] = {}
    a_inside = threading.Event()

    def render_a(req: object, coarse: bool) -> None:
        a_times["start"] = time.monotonic()
        a_inside.set()
        if release:
            with gate_released():  # e.g. a plot sweep in a compiled kernel
                time.sleep(0.4)
        else:
            time.sleep(0.4)
        a_times["end"] = time.monotonic()

    def render_b(req: object, coarse: bool) -> None:
        b_times["at"] = time.monotonic()

    wa = LatestValueWorker(render_a, rest=10.0, gate=gate)
    wb = LatestValueWorker(render_b, rest=10.0, gate=gate)
    try:
        wa.submit("a")
        assert a_inside.wait(5.0)
        wb.submit("b")
        assert wa.wait_idle(5.0) and wb.wait_idle(5.0)
    finally:
        wa.stop()
        wb.stop()
    return a_times, b_times


def test_a_long_computation_inside_a_render_lets_other_clients_render() -> None:
    a, b = _pair(release=True)
    assert a["start"] < b["at"] < a["end"]  # B rendered while A computed


def test_without_release_renders_take_turns() -> None:
    a, b = _pair(release=False)
    assert b["at"] >= a["end"]


def test_a_background_turn_goes_after_the_waiting_renders_but_not_much_later() -> None:
    """A tab's GUI build takes the gate after the renders that wait (so the tabs drawing keep
    their pace), at once when the gate is free, and within LOW_WAIT_MAX of asking when renders
    keep coming."""
    from patchviz.app import worker as worker_module

    gate = RenderGate(1)
    with gate.background():  # a free gate: at once
        assert gate.waiting == 0
    order: list[str] = []
    gate.acquire()

    def build() -> None:
        with gate.background():
            order.append("build")

    def render(i: int) -> None:
        gate.acquire()
        order.append(f"render {i}")
        gate.release()

    tb = threading.Thread(target=build)
    tb.start()
    while not gate._low:
        time.sleep(0.005)
    threads = []
    for i in range(2):
        t = threading.Thread(target=render, args=(i,))
        t.start()
        threads.append(t)
        while gate.waiting < i + 1:
            time.sleep(0.005)
    gate.release()
    for t in [tb, *threads]:
        t.join(5.0)
    assert order == ["render 0", "render 1", "build"]  # the renders that waited go first

    # renders that keep coming: the build still gets its turn within LOW_WAIT_MAX
    stop = threading.Event()
    got: list[float] = []

    def busy() -> None:
        while not stop.is_set():
            gate.acquire()
            time.sleep(0.002)
            gate.release()

    workers = [threading.Thread(target=busy) for _ in range(3)]
    for t in workers:
        t.start()
    time.sleep(0.05)
    t0 = time.monotonic()
    with gate.background():
        got.append(time.monotonic() - t0)
    stop.set()
    for t in workers:
        t.join(5.0)
    assert got and got[0] < worker_module.LOW_WAIT_MAX + 0.5


def test_gate_is_first_come_first_served_and_validated() -> None:
    gate = RenderGate(1)
    order: list[int] = []
    gate.acquire()
    threads = []
    for i in range(4):
        t = threading.Thread(target=lambda i=i: (gate.acquire(), order.append(i), gate.release()))
        t.start()
        threads.append(t)
        while gate.waiting < i + 1:
            time.sleep(0.005)
    gate.release()
    for t in threads:
        t.join(5.0)
    assert order == [0, 1, 2, 3]
    with pytest.raises(ValueError, match="slots = 0 is out of range"):
        RenderGate(0)
    with gate_released():  # outside a render: nothing to give back
        pass
