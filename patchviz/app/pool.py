"""Several explorer processes behind one address: ``patchviz serve --processes N``.

One explorer process renders about a hundred frames a second however many cores the machine has
(a frame is CPU-bound Python and holds the interpreter lock), which is about three frames a
second for each of thirty students dragging sliders. On a machine with several cores a class is
therefore better served by N processes: the address the students open (host:port) is a small
HTTP front that sends each new browser tab, in turn, to one of N ordinary explorer processes
(an HTTP 302 to the same host name on port + 1 + i). Each process keeps its own sessions, so
students stay as isolated as on one process; a process that has died is skipped. Open the ports
port .. port + N in the firewall.
"""

from __future__ import annotations

import itertools
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """Linux: the child gets SIGTERM when the pool process dies, however it dies."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _free_port(host: str) -> int:
    """A port free at this moment (for ``port = 0``: tests and benchmarks)."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as sock:
        sock.bind((host if host not in ("", "0.0.0.0") else "127.0.0.1", 0))
        return int(sock.getsockname()[1])


PORT_RE = re.compile(r"patchviz explorer: http://\S+:(\d+)")
_HOST_RE = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.\-]+)(:\d+)?$")
MAX_PROCESSES = 64


def _url_host(host_header: str | None, fallback: str) -> str:
    """The host name of the front as the browser used it (so the redirect stays on the same
    name), or ``fallback`` when the header is missing or not a plain host name."""
    m = _HOST_RE.match((host_header or "").strip())
    return m.group(1) if m else fallback


class ServerPool:
    """N ``patchviz serve`` child processes and the redirecting front on ``host:port``.

    ``preset`` is passed to the children as given (a preset name or a scenario file).
    ``port = 0`` picks free ports for the front and the children (tests). Raises OSError or
    RuntimeError when a child does not start; nothing is left running then.
    """

    def __init__(
        self,
        preset: str,
        host: str = "127.0.0.1",
        port: int = 8080,
        processes: int = 2,
        timeout: float = 120.0,
    ) -> None:
        if not (isinstance(processes, int) and 1 <= processes <= MAX_PROCESSES):
            raise ValueError(
                f"processes = {processes!r} is out of range; valid range: integer in [1, {MAX_PROCESSES}]"
            )
        self.host = host
        self.children: list[subprocess.Popen] = []
        self.ports: list[int] = []
        self._front: ThreadingHTTPServer | None = None
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        try:
            for i in range(processes):
                child_port = port + 1 + i if port else _free_port(host)
                cmd = [sys.executable, "-m", "patchviz", "serve", "--host", host, "--port", str(child_port),
                       "--preset", preset]  # fmt: skip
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
            self._front = ThreadingHTTPServer((host, port), self._handler())
        except BaseException:
            self.stop()
            raise
        self.port = int(self._front.server_address[1])
        self._cycle = itertools.cycle(range(processes))
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._front.serve_forever, name="patchviz-front", daemon=True)
        self._thread.start()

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
        for line in p.stdout:  # keep the pipe flowing; show the children's warnings and errors
            if "Traceback" in line or "rror" in line:
                print(f"patchviz[{p.pid}]: {line.rstrip()}", file=sys.stderr, flush=True)

    def next_port(self) -> int | None:
        """The port of the next live process (round robin), None when none is alive."""
        with self._lock:
            for _ in range(len(self.children)):
                i = next(self._cycle)
                if self.children[i].poll() is None:
                    return self.ports[i]
        return None

    def _handler(self) -> type[BaseHTTPRequestHandler]:
        pool = self

        class Redirect(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (http.server's name)
                port = pool.next_port()
                if port is None:
                    self.send_error(503, "no explorer process is running")
                    return
                fallback = "localhost" if pool.host in ("", "0.0.0.0", "::") else pool.host
                host = _url_host(self.headers.get("Host"), fallback)
                path = self.path if self.path.startswith("/") else "/"
                self.send_response(302)
                self.send_header("Location", f"http://{host}:{port}{path}")
                self.send_header("Cache-Control", "no-store")
                self.send_header("Content-Length", "0")
                self.end_headers()

            do_HEAD = do_GET

            def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
                pass

        return Redirect

    def pids(self) -> list[int]:
        return [p.pid for p in self.children]

    def stop(self) -> None:
        """Stop the front and the processes (terminate, then kill after 10 s)."""
        if self._front is not None:
            self._front.shutdown()
            self._front.server_close()
            self._front = None
        for p in self.children:
            if p.poll() is None:
                p.terminate()
        for p in self.children:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def serve_pool(preset: str, host: str, port: int, processes: int) -> int:
    """Run a :class:`ServerPool` until Ctrl-C; prints the address and the processes."""
    from .server import exposure_warning

    def on_term(signum: int, frame: Any) -> None:  # `kill` stops the processes as Ctrl-C does
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    pool = ServerPool(preset, host=host, port=port, processes=processes)
    warning = exposure_warning(host)
    shown = (
        "localhost"
        if warning is None
        else ("<this machine's address>" if host in ("", "0.0.0.0", "::") else host)
    )
    print(
        f"patchviz explorer: http://{shown}:{pool.port}  ({processes} processes; Ctrl-C to stop)", flush=True
    )
    for i, (pid, p) in enumerate(zip(pool.pids(), pool.ports)):
        print(f"  process {i + 1}: pid {pid}, port {p}", flush=True)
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
