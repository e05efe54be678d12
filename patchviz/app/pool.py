"""Several explorer processes behind one address: ``patchviz serve --processes N``.

One explorer process renders about a hundred frames a second however many cores the machine has
(a frame is CPU-bound Python and holds the interpreter lock), which is about three frames a
second for each of thirty students dragging sliders. On a machine with several cores a class is
therefore better served by N processes behind the one address the students open (host:port),
so only that port has to be reachable. Two ways, both keeping each student's session in one
process, as isolated as on a single process:

* ``front="shared"`` (Linux, the default there): the N explorer processes all listen on
  host:port (SO_REUSEPORT) and the kernel hands each new connection to one of them; nothing
  stands between a browser and its process. The pool holds the port (bound, not listening) so
  that it stays theirs. A process that dies simply stops receiving connections.
* ``front="proxy"`` (elsewhere): the processes listen on free loopback ports and a small TCP
  front on host:port passes every connection through, byte for byte, to the process with the
  fewest open connections (in turn among equals); a process that has died is skipped. One
  more hop per message, which costs latency when the cores are saturated.

A class (:mod:`patchviz.app.follow`): the lecturer's token and the join code go to every
process in its environment, each process checks them itself, and the pool runs the follow
relay that passes the lecturer's state from the lecturer's process to the others.

``patchviz serve`` picks the count itself by default (``--processes auto``): one process when
it listens on loopback only (one user), one per core up to :data:`AUTO_MAX` when it is exposed
to a network (a class).
"""

from __future__ import annotations

import asyncio
import errno
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from typing import Any

PORT_RE = re.compile(r"patchviz explorer: http://.*:(\d+)  \(")  # server.address_line
MAX_PROCESSES = 64
AUTO_MAX = 8  # processes chosen by "auto" at most (each needs about 200 MB)
MAX_CONNECTIONS = 2048  # open connections through the front at most (file descriptors)
CHUNK = 1 << 16
PORT_TRIES = 20  # a busy port: the next ones are tried
CHILD_HOST = "127.0.0.1"
FRONTS = ("shared", "proxy")
_BUSY = b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"


def auto_processes(host: str, cpus: int | None = None) -> int:
    """The process count of ``--processes auto``: 1 on loopback, else one per core (at most
    :data:`AUTO_MAX`)."""
    from .server import exposure_warning

    if exposure_warning(host) is None:
        return 1
    n = (
        cpus
        if cpus is not None
        else (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count())
    )
    return max(1, min(int(n or 1), AUTO_MAX))


def _free_port(host: str = CHILD_HOST) -> int:
    """A port free at this moment."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def _port_tries(port: int) -> list[int]:
    """The ports tried in turn: ``port`` and, while they are busy, the next ones (as a single
    explorer does; the printed address says which); port 0: one free port."""
    return [0] if port == 0 else list(range(port, min(port + PORT_TRIES, 65536)))


def _family(host: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in host else socket.AF_INET


def _someone_listens(host: str, port: int) -> bool:
    target = "127.0.0.1" if host in ("", "0.0.0.0") else ("::1" if host == "::" else host)
    with socket.socket(_family(target)) as probe:
        probe.settimeout(0.5)
        try:
            probe.connect((target, port))
        except OSError:
            return False
        return True


def _reserve_shared_port(host: str, port: int) -> socket.socket:
    """A socket bound (not listening) with SO_REUSEPORT on host:port, or on the next free port
    when that one is busy (port 0: a free one). Only sockets of this user with SO_REUSEPORT can
    join it: the explorer processes."""
    tries = _port_tries(port)
    last: OSError | None = None
    for p in tries:
        if p and _someone_listens(host, p):
            last = OSError(errno.EADDRINUSE, f"{host}:{p} is in use")
            continue
        sock = socket.socket(_family(host))
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            sock.bind((host, p))
        except OSError as exc:
            sock.close()
            last = exc
            if exc.errno != errno.EADDRINUSE:
                break
            continue
        return sock
    assert last is not None
    raise last


class ServerPool:
    """N ``patchviz serve`` child processes behind ``host:port``: all listening on it
    (``front="shared"``) or on loopback behind the TCP front on it (``front="proxy"``).

    ``preset`` is passed to the children as given (a preset name or a scenario file).
    ``port = 0`` picks a free port for the front (tests). Raises OSError or RuntimeError when a
    child does not start or the address is not available; nothing is left running then.
    """

    def __init__(
        self,
        preset: str,
        host: str = "127.0.0.1",
        port: int = 8080,
        processes: int = 2,
        timeout: float = 120.0,
        front: str = "auto",
        child_args: tuple[str, ...] = (),
        access: Any = None,
    ) -> None:
        from .follow import ENV_CODE, ENV_RELAY, ENV_TOKEN, ClassAccess, Relay
        from .server import SHARED_PORT_SUPPORTED

        ok = isinstance(processes, int) and not isinstance(processes, bool)
        if not (ok and 1 <= processes <= MAX_PROCESSES):
            raise ValueError(
                f"processes = {processes!r} is out of range; valid range: integer in [1, {MAX_PROCESSES}]"
            )
        if front == "auto":
            front = "shared" if SHARED_PORT_SUPPORTED else "proxy"
        if front not in FRONTS or (front == "shared" and not SHARED_PORT_SUPPORTED):
            valid = "proxy, shared (Linux)" if not SHARED_PORT_SUPPORTED else "auto, proxy, shared"
            raise ValueError(f"front = {front!r} is not available; valid: {valid}")
        self.host = host
        self.front = front
        self.children: list[subprocess.Popen] = []
        self.ports: list[int] = []
        self.active = [0] * processes  # open connections per process (proxy front)
        self.served = [0] * processes  # connections passed to each process so far (proxy front)
        self._turn = 0
        self._lock = threading.Lock()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: asyncio.base_events.Server | None = None
        self._thread: threading.Thread | None = None
        self._reserved: socket.socket | None = None
        self.access = access if access is not None else ClassAccess()
        self.relay: Relay | None = None
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        for key in (ENV_TOKEN, ENV_CODE, ENV_RELAY):  # only this pool's class reaches its processes
            env.pop(key, None)
        class_args: tuple[str, ...] = ()
        try:
            if self.access.active:  # the class's lecturer and code go to every process
                env.update(self.access.env())
                class_args = ("--class-env",)
                if self.access.lead_token is not None:  # the leads pass between the processes
                    self.relay = Relay()
                    env[ENV_RELAY] = self.relay.address
            if front == "shared":
                self._reserved = _reserve_shared_port(host, port)
                self.port = int(self._reserved.getsockname()[1])
            for _ in range(processes):
                if front == "shared":
                    where = ["--host", host, "--port", str(self.port), "--shared-port"]
                else:
                    where = ["--host", CHILD_HOST, "--port", str(_free_port())]
                cmd = [sys.executable, "-m", "patchviz", "serve", *where, "--processes", "1"]
                cmd += ["--preset", preset, *child_args, *class_args]
                self.children.append(
                    subprocess.Popen(
                        cmd,
                        stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT,
                        text=True,
                        encoding="utf-8",
                        env=env,
                    )
                )
            deadline = time.monotonic() + timeout
            for p in self.children:
                self.ports.append(self._wait_port(p, deadline))
                threading.Thread(target=self._drain, args=(p,), daemon=True).start()
            if front == "shared":
                if any(p != self.port for p in self.ports):
                    raise OSError(f"the explorer processes could not all listen on {host}:{self.port}")
            else:
                self._start_front(host, port)
        except BaseException:
            self.stop()
            raise

    # ------------------------------------------------------------------ children
    @staticmethod
    def _wait_port(p: subprocess.Popen, deadline: float) -> int:
        assert p.stdout is not None
        while time.monotonic() < deadline:
            line = p.stdout.readline()
            if not line:
                break
            m = PORT_RE.search(line)
            if m:
                return int(m.group(1))
        raise RuntimeError(f"an explorer process did not start (exit status {p.poll()})")

    @staticmethod
    def _drain(p: subprocess.Popen) -> None:
        assert p.stdout is not None
        in_traceback = False
        for line in p.stdout:  # keep the pipe flowing; show the children's warnings and errors
            if line.startswith("Traceback"):
                in_traceback = True  # the whole traceback, up to its exception line
            elif in_traceback and not line[:1].isspace():
                in_traceback = False
                print(f"patchviz[{p.pid}]: {line.rstrip()}", file=sys.stderr, flush=True)
                continue
            if in_traceback or "rror" in line:
                print(f"patchviz[{p.pid}]: {line.rstrip()}", file=sys.stderr, flush=True)

    def pick(self) -> int | None:
        """The live process with the fewest open connections (in turn among equals), None when
        none is alive. Counts the new connection."""
        with self._lock:
            n = len(self.children)
            live = [i for i in range(n) if self.children[i].poll() is None]
            if not live:
                return None
            order = sorted(live, key=lambda i: (self.active[i], (i - self._turn) % n))
            i = order[0]
            self._turn = (i + 1) % n
            self.active[i] += 1
            self.served[i] += 1
            return i

    def _release(self, i: int) -> None:
        with self._lock:
            self.active[i] -= 1

    # ------------------------------------------------------------------ the front
    def _start_front(self, host: str, port: int) -> None:
        ready = threading.Event()
        failure: list[BaseException] = []

        def run() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            asyncio.set_event_loop(loop)
            tries = _port_tries(port)
            for p in tries:
                try:
                    self._server = loop.run_until_complete(
                        asyncio.start_server(self._connection, host or None, p, reuse_address=True)
                    )
                    break
                except OSError as exc:
                    if exc.errno != errno.EADDRINUSE or p == tries[-1]:
                        failure.append(exc)
                        break
                except BaseException as exc:
                    failure.append(exc)
                    break
            if failure:  # the address is not available
                ready.set()
                loop.close()
                return
            ready.set()
            try:
                loop.run_forever()
            finally:
                loop.run_until_complete(loop.shutdown_asyncgens())
                loop.close()

        self._thread = threading.Thread(target=run, name="patchviz-front", daemon=True)
        self._thread.start()
        ready.wait()
        if failure:
            raise failure[0]
        assert self._server is not None
        self.port = int(self._server.sockets[0].getsockname()[1])

    async def _connection(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        with self._lock:
            busy = sum(self.active) >= MAX_CONNECTIONS
        i = None if busy else self.pick()
        if i is None:
            try:
                writer.write(_BUSY)
                await writer.drain()
            except OSError:
                pass
            writer.close()
            return
        try:
            try:
                up_reader, up_writer = await asyncio.open_connection(CHILD_HOST, self.ports[i])
            except OSError:
                writer.close()
                return
            try:
                await asyncio.gather(self._pump(reader, up_writer), self._pump(up_reader, writer))
            except asyncio.CancelledError:  # the front stops: end quietly (no "task cancelled" log)
                pass
            for w in (writer, up_writer):
                w.close()
        finally:
            self._release(i)

    @staticmethod
    async def _pump(src: asyncio.StreamReader, dst: asyncio.StreamWriter) -> None:
        """Bytes from src to dst until src ends; then half-close dst."""
        try:
            while True:
                data = await src.read(CHUNK)
                if not data:
                    break
                dst.write(data)
                await dst.drain()
        except (OSError, asyncio.IncompleteReadError):
            pass
        finally:
            try:
                if dst.can_write_eof():
                    dst.write_eof()
                else:
                    dst.close()
            except OSError:
                dst.close()

    def pids(self) -> list[int]:
        return [p.pid for p in self.children]

    def stop(self) -> None:
        """Stop the front and the processes (terminate, then kill after 10 s)."""
        loop, server = self._loop, self._server
        if loop is not None and server is not None and loop.is_running():

            async def close() -> None:
                server.close()
                for t in asyncio.all_tasks():
                    if t is not asyncio.current_task():
                        t.cancel()

            asyncio.run_coroutine_threadsafe(close(), loop).result(10)
            loop.call_soon_threadsafe(loop.stop)
        if self._thread is not None:
            self._thread.join(10)
        self._server = None
        for p in self.children:
            if p.poll() is None:
                p.terminate()
        for p in self.children:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        if self._reserved is not None:
            self._reserved.close()
            self._reserved = None
        if self.relay is not None:
            self.relay.stop()
            self.relay = None


def serve_pool(
    preset: str,
    host: str,
    port: int,
    processes: int,
    front: str = "auto",
    child_args: tuple[str, ...] = (),
    access: Any = None,
) -> int:
    """Run a :class:`ServerPool` until Ctrl-C; prints the address, the class's addresses
    (``access``, :class:`~patchviz.app.follow.ClassAccess`) and the processes."""
    from .server import address_line, class_lines, exposure_warning

    def on_term(signum: int, frame: Any) -> None:  # `kill` stops the processes as Ctrl-C does
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    pool = ServerPool(
        preset, host=host, port=port, processes=processes, front=front, child_args=child_args, access=access
    )
    warning = exposure_warning(host)
    print(address_line(host, pool.port, f"{processes} processes; Ctrl-C to stop"), flush=True)
    for line in class_lines(host, pool.port, pool.access):
        print(line, flush=True)
    for i, (pid, p) in enumerate(zip(pool.pids(), pool.ports)):
        where = "the same port (shared)" if pool.front == "shared" else f"loopback port {p}"
        print(f"  process {i + 1}: pid {pid}, {where}", flush=True)
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)
    try:
        while any(c.poll() is None for c in pool.children):
            time.sleep(1.0)
        print("patchviz: every explorer process has stopped", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("stopping", flush=True)
        return 0
    finally:
        pool.stop()
