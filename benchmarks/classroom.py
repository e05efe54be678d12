"""Classroom load: N headless clients on one explorer server, each dragging sliders.

Starts ``python -m patchviz serve`` in a child process on 127.0.0.1 (``--inprocess``: an
:class:`~patchviz.app.server.ExplorerServer` in this process instead), connects ``--clients``
``tests/support/viser_client.ViserTestClient`` websocket clients on loopback and lets each one
"drag" for ``--duration`` s at ``--rate`` Hz (open loop, like a hand on a slider): mostly the
σy slider along a triangle wave, every tenth move the μ slider between two values. Every client has
its own values (client c uses μ = 0.60 + 0.02 c or 0.61 + 0.02 c), so what it shows identifies
whose state it is.

Measured:

* update latency: from sending a slider value to receiving the frame whose readout shows it or a
  later value of the same client (the worker renders only the latest request, so a value that was
  overtaken counts as shown by the first frame of a later one); p50/p95/max over all moves;
* isolation: a readout that matches none of the client's own states (foreign) is counted;
* final state: after the drag every client sends a last σy, waits for the server to fall quiet and
  compares its whole readout (and its σy and μ controls) with the readout of
  ``patchviz.api.solve`` of the scenario it asked for; "stale" = an older state of its own, "lost"
  = no frame after the last move;
* bytes sent by the server (received by all clients), server CPU (utime + stime of the server
  process from /proc/<pid>/stat, in cores) and memory (VmRSS, threads from /proc/<pid>/status)
  before the clients connect, during the drag, after all disconnected;
* ``--cycles`` connect/disconnect cycles of one client each, with the RSS sampled along the way
  (growth = least-squares slope over the second half, and last minus first sample after warm-up).

Targets (issue 7): p95 <= 300 ms, every client's final state correct, memory back within 150 MB
of the start after all disconnect, no growth over 1000 connect/disconnect cycles.

The server is ``patchviz serve --processes N`` with N = ``--processes`` (default ``auto``: the
count ``patchviz serve --host 0.0.0.0`` picks on this machine for a class, one per core) and
``--front`` (how several processes share the address).

Run:  python benchmarks/classroom.py --clients 30 --duration 60 --rate 10 --cycles 1000
      [--processes auto|N] [--front auto|shared|proxy] [--port 0] [--inprocess] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from support.viser_client import ViserTestClient  # noqa: E402

MAX_CLIENTS = 200  # bounds of the command line (the run is bounded in count and time)
MAX_DURATION = 600.0
MAX_RATE = 20.0
MAX_CYCLES = 5000
SIGMA_Y = "σy lateral (-)"
MU = "μ friction (-)"
TIMEOUT = 60.0
_FY = re.compile(r">Fy</td><td[^>]*><b>([^<]*)</b>")
_SCR = re.compile(r">σcr</td><td[^>]*><b>([^<]*)</b>")


# ------------------------------------------------------------------------------- expectations
def client_mus(c: int) -> tuple[float, float]:
    """The two μ values of client ``c`` (disjoint between clients, on the slider's 0.01 step)."""
    base = 0.60 + 0.02 * (c % 60)
    return round(base, 2), round(base + 0.01, 2)


def sigma_path(n: int, phase: int) -> list[float]:
    """A triangle wave of σy on the slider's 0.005 step, 0.005..0.15 (below σcr for μ >= 0.6)."""
    up = [round(0.005 * k, 3) for k in range(1, 31)]
    wave = up + up[-2:0:-1]
    return [wave[(phase + i) % len(wave)] for i in range(n)]


class Expected:
    """Readouts of the explorer for (μ, σy) on the default scenario, from patchviz.api.solve."""

    def __init__(self) -> None:
        from patchviz import api
        from patchviz.app.session import ClientSession, _fmt
        from patchviz.scenario import default_scenario

        self._api, self._fmt, self._html = api, _fmt, ClientSession._readout_html
        self._base = default_scenario()
        self._cache: dict[tuple[float, float], tuple[str, str]] = {}
        self._lock = threading.Lock()

    def scenario(self, mu: float, sigma_y: float) -> Any:
        return self._base.with_tyre(mu=mu).replace_slip(sigma_y=sigma_y)

    def key(self, mu: float, sigma_y: float) -> tuple[str, str]:
        """(Fy, σcr) as the readout prints them: unique per (μ, σy) of one client."""
        with self._lock:
            hit = self._cache.get((mu, sigma_y))
        if hit is None:
            r = self._api.solve(self.scenario(mu, sigma_y), fields=False)
            hit = (self._fmt(float(r.Fy), "N"), self._fmt(r.params.sigma_cr, "", 3))
            with self._lock:
                self._cache[(mu, sigma_y)] = hit
        return hit

    def readout(self, mu: float, sigma_y: float) -> str:
        """The whole readout HTML of the full-resolution frame (the session's own formatter)."""
        scn = self.scenario(mu, sigma_y)
        r = self._api.solve(scn)
        try:
            return self._html(None, r, scn)
        except TypeError:  # a formatter that takes the result only
            return self._html(None, r)


def readout_key(html: str) -> tuple[str, str] | None:
    a, b = _FY.search(html), _SCR.search(html)
    return (a.group(1), b.group(1)) if a and b else None


# ------------------------------------------------------------------------------- server side
def proc_sample(pid: int | list[int]) -> dict[str, float]:
    """CPU seconds (utime + stime), RSS (MB) and threads of a process (or the sum over several:
    the front and the processes of ``serve --processes N``), from /proc."""
    pids = [pid] if isinstance(pid, int) else list(pid)
    tick = os.sysconf("SC_CLK_TCK")
    cpu = rss = threads = 0.0
    for p in pids:
        with open(f"/proc/{p}/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        cpu += (int(fields[11]) + int(fields[12])) / tick
        with open(f"/proc/{p}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    rss += int(line.split()[1]) / 1024.0
                elif line.startswith("Threads:"):
                    threads += float(line.split()[1])
    return {"t": time.perf_counter(), "cpu": cpu, "rss": rss, "threads": threads}


class Sampler:
    """Samples a process every ``dt`` s in a thread; phases are marked by name."""

    def __init__(self, pid: int | list[int], dt: float = 0.5) -> None:
        self.pid, self.dt = pid, dt
        self.samples: list[dict[str, float]] = []
        self.marks: dict[str, int] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.sample()
            self._stop.wait(self.dt)

    def sample(self) -> dict[str, float]:
        s = proc_sample(self.pid)
        self.samples.append(s)
        return s

    def mark(self, name: str) -> dict[str, float]:
        s = self.sample()
        self.marks[name] = len(self.samples) - 1
        return s

    def between(self, a: str, b: str) -> list[dict[str, float]]:
        return self.samples[self.marks[a] : self.marks[b] + 1]

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ChildServer:
    """``python -m patchviz serve`` in a child process; ``port`` is the one it printed."""

    def __init__(self, port: int, home: str, processes: int = 1, front: str = "auto") -> None:
        env = dict(os.environ, PYTHONUNBUFFERED="1", PATCHVIZ_HOME=home)
        cmd = [sys.executable, "-m", "patchviz", "serve", "--host", "127.0.0.1", "--port", str(port)]
        cmd += ["--processes", str(processes), "--front", front]
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, encoding="utf-8", env=env
        )
        self.pids = [self.proc.pid]
        deadline = time.monotonic() + 4 * TIMEOUT
        assert self.proc.stdout is not None
        while True:
            line = self.proc.stdout.readline()
            m = re.search(r"http://[^:]+:(\d+)", line)
            if m:
                self.port = int(m.group(1))
                break
            if not line or time.monotonic() > deadline:
                raise RuntimeError(f"the server did not start (status {self.proc.poll()}): {line!r}")
        while len(self.pids) < processes + (processes > 1):  # "  process i: pid P, port Q"
            m = re.search(r"process \d+: pid (\d+)", self.proc.stdout.readline())
            if m:
                self.pids.append(int(m.group(1)))
        self.pid = self.pids if processes > 1 else self.proc.pid
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        assert self.proc.stdout is not None
        for _ in self.proc.stdout:
            pass

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


class LocalServer:
    """An ExplorerServer in this process (the CI test uses it to look at the sessions)."""

    def __init__(self, port: int = 0) -> None:
        from patchviz.app.server import ExplorerServer

        self.app = ExplorerServer(port=port)
        self.port = self.app.port
        self.pid = os.getpid()

    def close(self) -> None:
        self.app.stop()


# ------------------------------------------------------------------------------- client side
class FrameClient(ViserTestClient):
    """A test client that calls ``on_frame(t_recv)`` after each frame has been applied."""

    def __init__(self, *args: Any, on_frame: Callable[[float], None] | None = None, **kw: Any) -> None:
        self.on_frame = on_frame
        super().__init__(*args, **kw)

    def _ingest(self, frame: Any, t_recv: float, messages: Any, server_ts: Any) -> None:
        super()._ingest(frame, t_recv, messages, server_ts)
        with self._lock:  # the message log is not needed here: a long run must not grow it
            if len(self._messages) > 2000:  # (millions of records would bring GC pauses that
                self._messages.clear()  # delay the receive times measured in this process)
                self._frames.clear()
        cb = self.on_frame
        if cb is not None:
            cb(t_recv)


@dataclass
class Student:
    """One client: its moves, what it has seen and its verdict."""

    index: int
    expected: Expected
    client: FrameClient | None = None
    readout_uuid: str | None = None
    sends: list[tuple[float, tuple[str, str]]] = field(default_factory=list)  # (t_send, key)
    latencies: list[float] = field(default_factory=list)
    satisfied: int = 0  # sends[:satisfied] have been shown
    foreign: int = 0
    foreign_examples: list[str] = field(default_factory=list)
    last_html: str = ""
    own_keys: set[tuple[str, str]] = field(default_factory=set)
    lock: threading.Lock = field(default_factory=threading.Lock)
    final: tuple[float, float] | None = None
    verdict: str = "not run"
    errors: list[str] = field(default_factory=list)

    def readout(self) -> str:
        c = self.client
        if c is None or self.readout_uuid is None:
            return ""
        g = c.gui(self.readout_uuid)
        return str(g.props.get("content", "")) if g is not None else ""

    def on_frame(self, t_recv: float) -> None:
        html = self.readout()
        if html == self.last_html:
            return
        self.last_html = html
        key = readout_key(html)
        if key is None:
            return
        with self.lock:
            if key not in self.own_keys:
                self.foreign += 1
                if len(self.foreign_examples) < 3:
                    self.foreign_examples.append(f"{key}")
                return
            for j in range(len(self.sends) - 1, self.satisfied - 1, -1):
                if self.sends[j][1] == key:
                    for i in range(self.satisfied, j + 1):
                        self.latencies.append(t_recv - self.sends[i][0])
                    self.satisfied = j + 1
                    break

    def connect(self, port: int) -> None:
        self.own_keys.add(self.expected.key(1.0, 0.1))  # the initial state (default scenario)
        self.client = FrameClient(port, timeout=TIMEOUT, keep_payloads=False, on_frame=self.on_frame)
        c = self.client

        def ready() -> bool:
            for g in c.gui_components():
                if g.kind == "html" and readout_key(str(g.props.get("content", ""))):
                    self.readout_uuid = g.uuid
                    return True
            return False

        if not c.wait_for(ready, timeout=TIMEOUT):
            raise RuntimeError(f"client {self.index}: no readout within {TIMEOUT} s")

    def move(self, label: str, value: float, mu: float, sigma_y: float) -> None:
        c = self.client
        assert c is not None
        g = c.gui_by_label(label)
        key = self.expected.key(mu, sigma_y)
        with self.lock:
            self.own_keys.add(key)
            self.sends.append((time.perf_counter(), key))
        c.set_gui_value(g.uuid, value)

    def drag(self, duration: float, rate: float, t_start: float) -> None:
        """Open-loop moves at ``rate`` Hz from ``t_start`` for ``duration`` s (bounded count)."""
        n = max(1, int(round(duration * rate)))
        mus = client_mus(self.index)
        sig = sigma_path(n + 1, phase=7 * self.index)
        mu, sy = mus[0], 0.1
        self.move(MU, mu, mu, sy)
        for k in range(n):
            t_next = t_start + (k + 1) / rate
            time.sleep(max(0.0, t_next - time.perf_counter()))
            if k % 10 == 9:
                mu = mus[1] if mu == mus[0] else mus[0]
                self.move(MU, mu, mu, sy)
            else:
                sy = sig[k]
                self.move(SIGMA_Y, sy, mu, sy)
        final = round(0.005 * (1 + (self.index * 7) % 29), 3)  # a last move of its own
        if final == sy:
            final = round(final + 0.005, 3) if final < 0.145 else round(final - 0.005, 3)
        self.move(SIGMA_Y, final, mu, final)
        self.final = (mu, final)

    def check_final(self, quiet: float, timeout: float) -> None:
        c = self.client
        assert c is not None and self.final is not None
        mu, sy = self.final
        want_key = self.expected.key(mu, sy)
        ok = c.wait_for(lambda: readout_key(self.readout()) == want_key, timeout=timeout)
        c.wait_quiet(quiet, timeout)
        html = self.readout()
        want = self.expected.readout(mu, sy)
        controls = (c.gui_value(c.gui_by_label(MU).uuid), c.gui_value(c.gui_by_label(SIGMA_Y).uuid))
        if html == want and controls == (mu, sy) and self.foreign == 0:
            self.verdict = "correct"
        elif readout_key(html) in self.own_keys and readout_key(html) != want_key:
            self.verdict = "stale"
        elif not ok:
            self.verdict = "lost"
        else:
            self.verdict = "wrong"
            diff = next(
                (f"{x!r} != {y!r}" for x, y in zip(html.split("<tr>"), want.split("<tr>")) if x != y), ""
            )
            self.errors.append(
                f"client {self.index}: readout {readout_key(html)} controls {controls}, want {want_key} "
                f"{(mu, sy)}; foreign {self.foreign}; first difference {diff[:160]}"
            )


def percentiles(xs: list[float]) -> dict[str, float]:
    if not xs:
        return {"n": 0, "p50": math.nan, "p95": math.nan, "max": math.nan, "mean": math.nan}
    s = sorted(xs)

    def q(p: float) -> float:
        return s[min(len(s) - 1, max(0, math.ceil(p * len(s)) - 1))]

    return {"n": len(s), "p50": q(0.50), "p95": q(0.95), "max": s[-1], "mean": sum(s) / len(s)}


# ------------------------------------------------------------------------------- the runs
def run_classroom(
    port: int,
    pid: int | list[int],
    clients: int,
    duration: float,
    rate: float,
    quiet: float = 1.0,
    settle: tuple[float, float] = (1.0, 3.0),
    during: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Connect ``clients`` students, drag, check the final states, disconnect; returns the figures.
    ``during`` is called once while all are connected (after the drag)."""
    expected = Expected()
    sampler = Sampler(pid)
    res: dict[str, Any] = {"clients": clients, "duration": duration, "rate": rate}
    time.sleep(settle[0])
    res["before"] = sampler.mark("before")
    students = [Student(i, expected) for i in range(clients)]
    t0 = time.perf_counter()
    try:
        for s in students:
            s.connect(port)
        res["connect_s"] = time.perf_counter() - t0
        for s in students:  # warm the expectation cache outside the timed part
            for mu in client_mus(s.index):
                for sy in sorted(set(sigma_path(60, 0))) + [0.1]:
                    expected.key(mu, sy)
        bytes0 = sum(s.client.bytes_received for s in students if s.client)
        sampler.mark("drag_start")
        t_start = time.perf_counter() + 0.2
        threads = [
            threading.Thread(target=s.drag, args=(duration, rate, t_start + i / (rate * clients)))
            for i, s in enumerate(students)
        ]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        res["drag"] = sampler.mark("drag_end")
        for s in students:
            s.check_final(quiet, TIMEOUT)
        sampler.mark("settled")
        res["bytes"] = sum(s.client.bytes_received for s in students if s.client) - bytes0
        if during is not None:
            during()
    finally:
        for s in students:
            if s.client is not None:
                s.client.close()
    time.sleep(settle[1])  # the server closes the sessions and releases memory
    res["after"] = sampler.mark("after")
    sampler.stop()
    drag = sampler.between("drag_start", "drag_end")
    dt = drag[-1]["t"] - drag[0]["t"]
    res["cpu_drag_cores"] = (drag[-1]["cpu"] - drag[0]["cpu"]) / dt if dt > 0 else math.nan
    res["rss_peak"] = max(x["rss"] for x in sampler.samples)
    res["threads_peak"] = max(x["threads"] for x in sampler.samples)
    lat = [x for s in students for x in s.latencies]
    res["latency"] = percentiles(lat)
    res["moves"] = sum(len(s.sends) for s in students)
    res["unshown_moves"] = sum(len(s.sends) - s.satisfied for s in students)
    res["foreign"] = sum(s.foreign for s in students)
    res["foreign_examples"] = [e for s in students for e in s.foreign_examples][:5]
    res["verdicts"] = {
        v: sum(1 for s in students if s.verdict == v) for v in ("correct", "stale", "lost", "wrong")
    }
    res["errors"] = [e for s in students for e in s.errors][:5]
    res["per_client_p95"] = [percentiles(s.latencies)["p95"] for s in students]
    res["students"] = students
    return res


def join_cost(port: int, pid: int | list[int], n: int, expected: Expected) -> float:
    """The server's CPU seconds per tab when ``n`` tabs connect at once to an idle server,
    from the first connect to the last tab's first readout (the tabs close afterwards): the
    cost of a join, which the machine's other load barely disturbs, unlike the latencies."""
    tabs = [Student(1000 + i, expected) for i in range(n)]
    time.sleep(0.5)
    c0 = proc_sample(pid)["cpu"]
    threads = [threading.Thread(target=st.connect, args=(port,)) for st in tabs]
    try:
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        c1 = proc_sample(pid)["cpu"]
    finally:
        for st in tabs:
            if st.client is not None:
                st.client.close()
    time.sleep(1.0)  # the sessions close (and the server releases their memory)
    return (c1 - c0) / n


def run_join_storm(
    port: int, pid: int | list[int], draggers: int, joiners: int, duration: float, rate: float
) -> dict[str, Any]:
    """``draggers`` students drag (as in :func:`run_classroom`); one third into the drag,
    ``joiners`` more tabs connect at once. The latencies of the draggers' moves sent while the
    tabs join (from the first connect to the last tab's first readout) against those before it:
    connecting must cost the others no frame over 500 ms."""
    expected = Expected()
    sampler = Sampler(pid)
    students = [Student(i, expected) for i in range(draggers)]
    late = [Student(draggers + i, expected) for i in range(joiners)]
    res: dict[str, Any] = {"draggers": draggers, "joiners": joiners, "duration": duration, "rate": rate}
    res["join_cpu"] = join_cost(port, pid, joiners, expected)
    try:
        for st in students:
            st.connect(port)
        for st in students:
            for mu in client_mus(st.index):
                for sy in sorted(set(sigma_path(60, 0))) + [0.1]:
                    expected.key(mu, sy)
        t_start = time.perf_counter() + 0.2
        threads = [
            threading.Thread(target=st.drag, args=(duration, rate, t_start + i / (rate * draggers)))
            for i, st in enumerate(students)
        ]
        for th in threads:
            th.start()
        time.sleep(max(0.0, t_start + duration / 3.0 - time.perf_counter()))
        storm: dict[str, float] = {"start": time.perf_counter()}
        joins: list[float] = []
        lock = threading.Lock()

        def join(st: Student) -> None:
            t0 = time.perf_counter()
            st.connect(port)
            with lock:
                joins.append(time.perf_counter() - t0)

        jt = [threading.Thread(target=join, args=(st,)) for st in late]
        for th in jt:
            th.start()
        for th in jt:
            th.join()
        storm["end"] = time.perf_counter()
        for th in threads:
            th.join()
        for st in students:
            st.check_final(1.0, TIMEOUT)
    finally:
        for st in students + late:
            if st.client is not None:
                st.client.close()
    sampler.stop()
    during, before = [], []
    for st in students:
        with st.lock:
            pairs = list(zip((t for t, _ in st.sends), st.latencies))
        for t_send, lat in pairs:
            if storm["start"] <= t_send <= storm["end"]:
                during.append(lat)
            elif t_send < storm["start"]:
                before.append(lat)
    res["storm_seconds"] = storm["end"] - storm["start"]
    res["join_seconds"] = percentiles(joins)
    res["latency_during"] = percentiles(during)
    res["latency_before"] = percentiles(before)
    res["verdicts"] = {
        v: sum(1 for st in students if st.verdict == v) for v in ("correct", "stale", "lost", "wrong")
    }
    res["foreign"] = sum(st.foreign for st in students)
    return res


def run_cycles(port: int, pid: int | list[int], cycles: int, every: int = 50) -> dict[str, Any]:
    """``cycles`` connect/disconnect cycles of one client (each waits for its first readout)."""
    sampler = Sampler(pid, dt=5.0)
    rss: list[tuple[int, float, float]] = [(0, sampler.mark("c0")["rss"], 0.0)]
    t0 = time.perf_counter()
    expected = Expected()
    for i in range(1, cycles + 1):
        s = Student(i, expected)
        s.connect(port)
        s.client.close()
        if i % every == 0 or i == cycles:
            time.sleep(0.3)
            smp = sampler.sample()
            rss.append((i, smp["rss"], smp["threads"]))
    time.sleep(3.0)
    end = sampler.sample()
    sampler.stop()
    half = [r for r in rss if r[0] >= cycles // 2]
    slope = math.nan
    if len(half) >= 2:
        xs, ys = [r[0] for r in half], [r[1] for r in half]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        den = sum((x - mx) ** 2 for x in xs)
        slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / den if den else math.nan
    warm = next((r for r in rss if r[0] >= min(100, cycles)), rss[0])
    return {
        "cycles": cycles,
        "seconds": time.perf_counter() - t0,
        "rss": rss,
        "rss_end": end["rss"],
        "threads_end": end["threads"],
        "growth_after_warmup_mb": end["rss"] - warm[1],
        "slope_kb_per_cycle": slope * 1024.0,
    }


# ------------------------------------------------------------------------------- report
def machine() -> str:
    model = "?"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            model = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "?")
        with open("/proc/meminfo", encoding="utf-8") as f:
            mem = int(next(ln for ln in f if ln.startswith("MemTotal")).split()[1]) / 1024**2
    except (OSError, StopIteration):
        mem = math.nan
    import viser

    return (
        f"machine: {platform.machine()}, {os.cpu_count()} cores ({model}), {mem:.1f} GiB RAM, "
        f"python {platform.python_version()}, viser {viser.__version__}"
    )


def report(res: dict[str, Any], cyc: dict[str, Any] | None) -> str:
    lat = res["latency"]
    b, d, a = res["before"], res["drag"], res["after"]
    v = res["verdicts"]
    lines = [
        machine(),
        f"{res['clients']} clients x {res['duration']:g} s at {res['rate']:g} Hz "
        f"({res['moves']} moves), connected in {res['connect_s']:.1f} s",
        f"update latency (send -> frame showing it or a later move), ms: n={lat['n']} "
        f"p50={lat['p50'] * 1e3:.0f} p95={lat['p95'] * 1e3:.0f} max={lat['max'] * 1e3:.0f} "
        f"mean={lat['mean'] * 1e3:.0f}; worst client p95={max(res['per_client_p95']) * 1e3:.0f}",
        f"moves never shown: {res['unshown_moves']}; foreign readouts (isolation): {res['foreign']}",
        f"final states: correct {v['correct']}, stale {v['stale']}, lost {v['lost']}, wrong {v['wrong']}",
        f"bytes sent by the server during the drag: {res['bytes'] / 1e6:.1f} MB "
        f"({res['bytes'] / max(res['moves'], 1) / 1e3:.1f} kB per move)",
        f"server CPU during the drag: {res['cpu_drag_cores']:.2f} cores",
        f"server RSS (MB): before {b['rss']:.0f}, end of drag {d['rss']:.0f}, peak {res['rss_peak']:.0f}, "
        f"after all disconnected {a['rss']:.0f} (delta {a['rss'] - b['rss']:+.0f})",
        f"server threads: before {b['threads']:.0f}, peak {res['threads_peak']:.0f}, "
        f"after {a['threads']:.0f}",
    ]
    if res["errors"]:
        lines.append(f"errors: {res['errors']}")
    if res["foreign_examples"]:
        lines.append(f"foreign examples: {res['foreign_examples']}")
    if cyc is not None:
        pts = ", ".join(f"{i}: {r:.0f}" for i, r, _ in cyc["rss"][:: max(1, len(cyc["rss"]) // 10)])
        lines += [
            f"{cyc['cycles']} connect/disconnect cycles in {cyc['seconds']:.0f} s; RSS (MB) by cycle: {pts}; "
            f"end {cyc['rss_end']:.0f}",
            f"  growth after warm-up (cycle 100 -> end): {cyc['growth_after_warmup_mb']:+.1f} MB, slope over "
            f"the second half {cyc['slope_kb_per_cycle']:+.1f} kB/cycle, threads at the end "
            f"{cyc['threads_end']:.0f}",
        ]
    ok = (
        lat["p95"] <= 0.300
        and v["correct"] == res["clients"]
        and res["foreign"] == 0
        and a["rss"] - b["rss"] <= 150.0
        and (cyc is None or cyc["growth_after_warmup_mb"] <= 50.0)
    )
    lines.append(
        f"targets (p95 <= 300 ms, all final states correct, isolation, memory): {'met' if ok else 'MISSED'}"
    )
    return "\n".join(lines)


def _bounded(kind: type, lo: float, hi: float) -> Callable[[str], Any]:
    def parse(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a {kind.__name__}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is out of range; valid range: {lo:g}..{hi:g}")
        return v

    return parse


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=_bounded(int, 1, MAX_CLIENTS), default=30)
    ap.add_argument("--duration", type=_bounded(float, 0.5, MAX_DURATION), default=60.0, help="s")
    ap.add_argument("--rate", type=_bounded(float, 0.5, MAX_RATE), default=10.0, help="moves per second")
    ap.add_argument("--cycles", type=_bounded(int, 0, MAX_CYCLES), default=1000)
    ap.add_argument("--port", type=_bounded(int, 0, 65535), default=0, help="0: a free port")
    ap.add_argument("--inprocess", action="store_true", help="run the server in this process")
    ap.add_argument(
        "--processes",
        type=lambda t: "auto" if t == "auto" else _bounded(int, 1, 64)(t),
        default="auto",
        help="serve --processes N (one address); auto (default): the count `patchviz serve --host "
        "0.0.0.0` picks on this machine for a class (one per core, at most 8)",
    )
    ap.add_argument(
        "--front", choices=("auto", "shared", "proxy"), default="auto", help="serve --front (processes > 1)"
    )
    ap.add_argument(
        "--join-storm",
        type=_bounded(int, 1, MAX_CLIENTS),
        metavar="N",
        help="instead: N tabs drag while N more connect at once (latency of the draggers meanwhile)",
    )
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = ap.parse_args(argv)
    if args.processes == "auto":
        from patchviz.app.pool import auto_processes

        args.processes = auto_processes("0.0.0.0")
    import tempfile

    with tempfile.TemporaryDirectory() as home:
        os.environ.setdefault("PATCHVIZ_HOME", home)
        port = args.port or free_port()
        server = LocalServer(port) if args.inprocess else ChildServer(port, home, args.processes, args.front)
        if args.join_storm:
            try:
                storm = run_join_storm(
                    server.port, server.pid, args.join_storm, args.join_storm, args.duration, args.rate
                )
            finally:
                server.close()
            print(
                f"command: python benchmarks/classroom.py {' '.join(sys.argv[1:] if argv is None else argv)}"
            )
            print(f"server: processes {args.processes}, front {args.front}; {machine()}")
            for k in ("latency_before", "latency_during", "join_seconds"):
                p = storm[k]
                scale = 1.0 if k == "join_seconds" else 1000.0
                unit = "s" if k == "join_seconds" else "ms"
                print(f"  {k:16s} n {p['n']:5d}  p50 {p['p50'] * scale:8.1f}  p95 {p['p95'] * scale:8.1f}  "
                      f"max {p['max'] * scale:8.1f} {unit}")  # fmt: skip
            print(f"  storm {storm['storm_seconds']:.2f} s; final states {storm['verdicts']}; "
                  f"foreign readouts {storm['foreign']}")  # fmt: skip
            print(f"  server CPU per tab of {args.join_storm} joining an idle server at once: "
                  f"{storm['join_cpu'] * 1e3:.0f} ms (until its first readout)")  # fmt: skip
            return 0
        try:
            res = run_classroom(server.port, server.pid, args.clients, args.duration, args.rate)
            cyc = run_cycles(server.port, server.pid, args.cycles) if args.cycles else None
        finally:
            server.close()
    text = report(res, cyc)
    print(f"command: python benchmarks/classroom.py {' '.join(sys.argv[1:] if argv is None else argv)}")
    where = "in this process" if args.inprocess else "patchviz serve"
    print(f"server: {where}, processes {args.processes}, front {args.front}")
    print(text)
    if args.json:
        res = {k: v for k, v in res.items() if k != "students"}
        Path(args.json).write_text(json.dumps({"classroom": res, "cycles": cyc}, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
