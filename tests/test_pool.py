"""``patchviz serve --processes N``: one address, N explorer processes on loopback behind a TCP
front that passes each connection to the least busy process."""

from __future__ import annotations

import http.client
import os
import sys
import time
from pathlib import Path

import pytest

from patchviz.app import pool as pool_mod
from patchviz.app.pool import AUTO_MAX, ServerPool, auto_processes
from patchviz.app.server import SHARED_PORT_SUPPORTED
from patchviz.cli import build_parser, main

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import classroom  # noqa: E402


def _get(port: int) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.request("GET", "/")
        r = conn.getresponse()
        return r.status, r.read()
    finally:
        conn.close()


def _wait(cond, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return cond()


def _established(pid: int, port: int) -> int:
    """Established TCP connections of process ``pid`` on local port ``port`` (Linux /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    n = 0
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if int(f[1].rsplit(":", 1)[1], 16) == port and f[3] == "01" and f[9] in inodes:
                n += 1
    return n


FRONTS = ["proxy"] + (["shared"] if SHARED_PORT_SUPPORTED else [])


@pytest.mark.parametrize("front", FRONTS)
def test_one_address_many_processes_isolated_and_stopped(front, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    pool = ServerPool("default", host="127.0.0.1", port=0, processes=2, timeout=180, front=front)
    try:
        assert pool.front == front
        if front == "proxy":  # the processes listen on loopback ports of their own
            assert len(set(pool.ports)) == 2 and pool.port not in pool.ports
            for p in pool.children:
                args = list(p.args)
                assert args[args.index("--host") + 1] == "127.0.0.1"
        else:  # all on the one address
            assert pool.ports == [pool.port, pool.port]
        # the address serves the explorer page itself (no redirect, one port to open)
        status, body = _get(pool.port)
        assert status == 200 and b"<html" in body.lower()
        if front == "proxy":
            assert _wait(lambda: pool.active == [0, 0])  # closed connections are released
        # students through the one address: isolated, each in its own correct final state,
        # spread over both processes (each tab keeps one websocket open)
        clients = 4 if front == "proxy" else 12
        seen: list[list[int]] = []

        def spread() -> None:
            if front == "shared":
                seen.append([_established(pid, pool.port) for pid in pool.pids()])

        res = classroom.run_classroom(
            pool.port, pool.pids(), clients, 2.0, 10.0, quiet=0.5, settle=(0.2, 0.5), during=spread
        )
        assert res["foreign"] == 0 and res["unshown_moves"] == 0
        assert res["verdicts"]["correct"] == clients, res["errors"]
        if front == "proxy":
            assert min(pool.served) >= 2  # the least busy process gets the next tab
            assert _wait(lambda: pool.active == [0, 0])
        else:  # the kernel spreads them (all 12 on one process: probability 2**-11)
            assert seen and sum(seen[0]) == clients and min(seen[0]) >= 1, seen
        # a dead process is skipped
        pool.children[0].terminate()
        pool.children[0].wait(30)
        if front == "proxy":
            before = list(pool.served)
        for _ in range(4):
            assert _get(pool.port)[0] == 200
        if front == "proxy":
            assert pool.served[0] == before[0] and pool.served[1] == before[1] + 4
    finally:
        pool.stop()
    assert all(c.poll() is not None for c in pool.children)


def test_least_busy_then_in_turn() -> None:
    class Alive:
        def __init__(self, alive: bool = True) -> None:
            self.alive = alive

        def poll(self):
            return None if self.alive else 0

    p = ServerPool.__new__(ServerPool)
    import threading

    p._lock = threading.Lock()
    p.children = [Alive(), Alive(), Alive()]
    p.active, p.served, p._turn = [0, 0, 0], [0, 0, 0], 0
    assert [p.pick() for _ in range(3)] == [0, 1, 2]  # in turn among equals
    p._release(1)
    assert p.pick() == 1  # the least busy
    p.children[0].alive = False
    p.active = [0, 5, 5]
    assert p.pick() in (1, 2)  # a dead process is skipped whatever its count
    p.children = [Alive(False)]
    p.active, p.served = [0], [0]
    assert p.pick() is None


def test_auto_processes() -> None:
    assert auto_processes("127.0.0.1", cpus=16) == 1  # one user on loopback
    assert auto_processes("localhost", cpus=16) == 1
    assert auto_processes("0.0.0.0", cpus=2) == 2  # a class: one per core
    assert auto_processes("0.0.0.0", cpus=64) == AUTO_MAX
    assert auto_processes("192.168.1.10", cpus=1) == 1
    assert 1 <= auto_processes("0.0.0.0") <= AUTO_MAX


def test_processes_default_is_auto() -> None:
    args = build_parser().parse_args(["serve"])
    assert args.processes == "auto"
    assert build_parser().parse_args(["serve", "--processes", "3"]).processes == 3


def test_auto_on_an_exposed_host_starts_a_pool(monkeypatch) -> None:
    seen = {}

    def fake_pool(preset, host, port, processes, front, child_args=(), access=None):
        seen.update(preset=preset, host=host, port=port, processes=processes, front=front)
        seen.update(lecturer=access.lead_token is not None, code=access.join_code)
        return 0

    monkeypatch.setattr(pool_mod, "serve_pool", fake_pool)
    monkeypatch.setattr(pool_mod, "auto_processes", lambda host: 3 if host == "0.0.0.0" else 1)
    assert main(["serve", "--host", "0.0.0.0", "--port", "9999", "--join-code", "abc"]) == 0
    assert seen == {
        "preset": "default", "host": "0.0.0.0", "port": 9999, "processes": 3, "front": "auto",
        "lecturer": True, "code": "abc",
    }  # fmt: skip


@pytest.mark.parametrize("value", ["0", "65", "two"])
def test_processes_out_of_range_is_exit_2(value, capsys) -> None:
    assert main(["serve", "--processes", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--processes" in err[0] and "valid range: auto or 1..64" in err[0]


def test_pool_rejects_a_bad_count_and_an_unknown_front() -> None:
    with pytest.raises(ValueError, match=r"processes = 0 is out of range; valid range: integer in \[1, 64\]"):
        ServerPool("default", port=0, processes=0)
    with pytest.raises(ValueError, match=r"front = 'redirect' is not available; valid: "):
        ServerPool("default", port=0, processes=2, front="redirect")


@pytest.mark.parametrize("front", FRONTS)
def test_a_busy_port_moves_the_front_to_the_next_free_one(front, tmp_path, monkeypatch) -> None:
    import socket

    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        pool = ServerPool("default", host="127.0.0.1", port=busy, processes=1, timeout=180, front=front)
        try:
            assert busy < pool.port < busy + pool_mod.PORT_TRIES
            assert _get(pool.port)[0] == 200
        finally:
            pool.stop()


@pytest.mark.parametrize("front", FRONTS)
def test_an_unavailable_address_is_an_error_and_leaves_nothing_running(front, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    started = []
    real = pool_mod.subprocess.Popen

    def spy(*a, **k):
        started.append(real(*a, **k))
        return started[-1]

    monkeypatch.setattr(pool_mod.subprocess, "Popen", spy)
    with pytest.raises(OSError):  # not an address of this machine
        ServerPool("default", host="192.0.2.1", port=8080, processes=1, timeout=180, front=front)
    # the proxy front binds after its processes started (they are stopped); the shared port is
    # reserved before any starts
    assert all(p.poll() is not None for p in started)
    assert bool(started) == (front == "proxy")


def test_shared_port_is_refused_where_unsupported(monkeypatch) -> None:
    from patchviz.app import server

    monkeypatch.setattr(server, "SHARED_PORT_SUPPORTED", False)
    with pytest.raises(ValueError, match=r"shared_port = True is not supported here; valid: Linux"):
        server.ExplorerServer(port=8080, shared_port=True)
    msg = r"front = 'shared' is not available; valid: proxy, shared \(Linux\)"
    with pytest.raises(ValueError, match=msg):
        ServerPool("default", port=0, processes=2, front="shared")


@pytest.mark.skipif(not SHARED_PORT_SUPPORTED, reason="SO_REUSEPORT (Linux)")
def test_a_shared_port_taken_by_another_program_is_an_error(tmp_path, monkeypatch) -> None:
    import socket

    from patchviz.app.server import ExplorerServer

    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    with socket.socket() as s:  # a listener without SO_REUSEPORT: nobody can join it
        s.bind(("127.0.0.1", 0))
        s.listen()
        with pytest.raises(OSError, match=r"cannot listen on 127\.0\.0\.1:\d+ together with"):
            ExplorerServer(port=s.getsockname()[1], shared_port=True)


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "0.0.0.0", "::", "", "192.168.1.5", "fe80::1"])
def test_the_port_is_read_from_the_address_line_for_every_host(host) -> None:
    from patchviz.app.server import address_line

    for extra in ("Ctrl-C to stop", "2 processes; Ctrl-C to stop"):
        m = pool_mod.PORT_RE.search(address_line(host, 8095, extra) + "\n")
        assert m and int(m.group(1)) == 8095, address_line(host, 8095, extra)
