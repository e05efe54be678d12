"""Latency and bandwidth of the browser explorer for one client, measured with the headless client.

Starts an :class:`~patchviz.app.server.ExplorerServer` on 127.0.0.1 (in this process, in a child
process, or both), connects one ``tests/support/viser_client.ViserTestClient`` (``keep_payloads=False``:
only its state model keeps the latest scene and plot data) and moves the "σy lateral (-)" slider
between two values, so that every update changes the state. Two paths are measured:

(a) interactive: one slider update, then wait for the coarse frame (the worker renders the coarse
    grid while a slider moves); the next update is sent ``--interval`` s after that frame arrived,
    which is well inside the 0.2 s rest timer, so no full-resolution render happens in between.
    Plots are refreshed at most every 0.1 s while a slider moves, so only some coarse frames
    carry them: "scene" is measured on every update, "scene + plots" on the updates whose coarse
    frame carried the plots.
(b) rest: one slider update, then wait for the full-resolution frame that the worker sends after
    the 0.2 s rest; the next update follows as soon as it arrived.

What "received" means: the time at which ``websocket.recv()`` returned, in the client's receiver
thread, the whole websocket message (one viser window of messages, before zstd/msgpack decoding)
that, once applied to the client's state model, made the condition true; the clock starts just
before the client sends the ``GuiUpdateMessage``. The conditions:

* scene received: the "/patch/surface" node has a new GLB (its ``glb_data``, which the session
  sends for every per-vertex-coloured mesh update) since the update was sent; for the rest
  path it is the second such message (the script warns unless its GLB has the full grid's
  (n_eta + 2)(n_xi + 1) vertices, and the coarse one the coarse grid's);
* plots received: every visible uPlot has received a ``GuiUpdateMessage`` with new ``data`` since
  the update was sent (rest path: since the coarse frame).

The session writes scene, readout and plots inside one ``client.atomic()`` and flushes, so they
arrive in one websocket message; the script checks that and reports it.

Bytes per update: everything received between one update being sent and the next one (the last
one: until the server has been quiet for 0.5 s). Server-side render time: the session's worker
calls ``ClientSession._render`` through ``worker._render``, which this script wraps with a timer
(and wraps the solve, scene build, plot sweeps and scene/plot writes inside it, to split it up).
"render thread CPU" is ``time.thread_time`` over the same render: the CPU the render itself
took, which other processes on the machine barely disturb (compare old and new code by it when
the machine is busy). The clocks of both processes are ``time.perf_counter``
(``CLOCK_MONOTONIC`` on Linux), so send -> render start, the render itself and server send ->
client receipt can be split even with the server in a child process. The browser additionally
throttles slider input to one message per 50 ms and needs its own time to draw a frame; neither
is included.

The phases are timed by the wall clock, or with ``--cpu-phases`` by the render thread's CPU
(``time.thread_time``: waits for the interpreter lock held by viser's event loop or by the
in-process client, e.g. in the flush, then count for nothing); "rest of render" is the render
less its timed phases, on the same clock.

Run:  python benchmarks/bench_explorer.py --updates 200 --interval 0.0 --grid 100 40
      [--mode inprocess|subprocess|both] [--phi 0] [--profile] [--cpu-phases]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import platform
import pstats
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from support.viser_client import ViserTestClient  # noqa: E402

SLIDER = "σy lateral (-)"
SURFACE = "/patch/surface"
TIMEOUT = 10.0  # s, per wait
CHILD_TAG = "@@bench "  # prefix of the child process's protocol lines (viser prints to stdout too)
PHASES = (
    "solve",
    "scene_build",
    "plot_sweeps",
    "glb_meshes",
    "other_nodes",
    "write_plots",
    "legend",
    "readout",
    "flush",
)


# ------------------------------------------------------------------------------- server-side probe
class RenderProbe:
    """Times ``ClientSession._render`` (through the worker's reference to it) and its parts.

    Wraps, on the one session: ``worker._render``; ``_plot_data`` (the plot sweeps),
    ``_write_plots``, ``_write_legend`` (legend, colour bar image, factors) and ``_readout_html``;
    the session's ``client.scene.add_mesh_trimesh`` (trimesh -> GLB export and queueing; the
    per-vertex-coloured surface), the other ``client.scene.add_*`` calls and ``client.flush``; and,
    in the session module, ``api.solve``, ``build_patch_scene`` and ``build_static_scene``. The
    wrappers only read ``time.perf_counter``."""

    def __init__(self, session: Any, profile: bool = False, cpu_phases: bool = False) -> None:
        import patchviz.app.session as session_module

        self.session = session
        self.records: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self._current: dict[str, Any] | None = None
        self.profilers = {True: cProfile.Profile(), False: cProfile.Profile()} if profile else None
        self.profiling = False

        worker = session.worker
        render = worker._render

        def timed_render(request: Any, coarse: bool) -> None:
            rec: dict[str, Any] = {"coarse": bool(coarse), "serial": int(request.serial)}
            rec.update(dict.fromkeys(PHASES, 0.0))
            self._current = rec
            prof = self.profilers[bool(coarse)] if self.profilers and self.profiling else None
            rec["t0"] = time.perf_counter()
            rec["cpu0"] = time.thread_time()
            try:
                if prof is not None:
                    prof.enable()
                try:
                    render(request, coarse)
                finally:
                    if prof is not None:
                        prof.disable()
            finally:
                rec["t1"] = time.perf_counter()
                rec["cpu1"] = time.thread_time()
                self._current = None
                with self._lock:
                    self.records.append(rec)

        worker._render = timed_render

        clock = time.thread_time if cpu_phases else time.perf_counter  # --cpu-phases: the thread's CPU

        def timer(phase: str, fn: Callable[..., Any]) -> Callable[..., Any]:
            def wrapped(*args: Any, **kwargs: Any) -> Any:
                rec = self._current
                if rec is None or threading.current_thread() is not worker._thread:
                    return fn(*args, **kwargs)
                t0 = clock()
                try:
                    return fn(*args, **kwargs)
                finally:
                    rec[phase] += clock() - t0

            return wrapped

        session._plot_data = timer("plot_sweeps", session._plot_data)
        session._write_plots = timer("write_plots", session._write_plots)
        session._write_legend = timer("legend", session._write_legend)
        session._readout_html = timer("readout", session._readout_html)
        scene = session.client.scene
        scene.add_mesh_trimesh = timer("glb_meshes", scene.add_mesh_trimesh)  # before the scene writer
        scene.add_glb = timer("glb_meshes", scene.add_glb)
        for name in ("add_mesh_simple", "add_line_segments", "add_label"):
            setattr(scene, name, timer("other_nodes", getattr(scene, name)))
        session.client.flush = timer("flush", session.client.flush)
        session_module.build_patch_scene = timer("scene_build", session_module.build_patch_scene)
        session_module.build_static_scene = timer("scene_build", session_module.build_static_scene)

        class _Api:  # the session module's view of patchviz.api, with a timed solve
            def __init__(self, real: Any) -> None:
                self._real = real
                self.solve = timer("solve", real.solve)

            def __getattr__(self, name: str) -> Any:
                return getattr(self._real, name)

        session_module.api = _Api(session_module.api)

    def reset(self) -> None:
        with self._lock:
            self.records.clear()

    def take(self) -> list[dict[str, Any]]:
        with self._lock:
            return [dict(r) for r in self.records]

    def profile_text(self, top: int = 18) -> str:
        sort = os.environ.get("BENCH_PROFILE_SORT", "cumulative")  # or "tottime"
        top = int(os.environ.get("BENCH_PROFILE_TOP", top))  # lines per profile
        out = io.StringIO()
        if not self.profilers:
            return ""
        for coarse, prof in self.profilers.items():
            out.write(f"\n--- cProfile of the {'coarse' if coarse else 'full'} renders ({sort}) ---\n")
            try:
                pstats.Stats(prof, stream=out).strip_dirs().sort_stats(sort).print_stats(top)
            except TypeError:  # no calls recorded
                out.write("(no renders)\n")
        return out.getvalue()


def make_scenario(grid: tuple[int, int], phi: float) -> Any:
    from patchviz.scenario import default_scenario

    scn = default_scenario().with_solve(grid=list(grid))
    if phi:
        s = scn.slip
        scn = scn.with_slip("theoretical", sigma_x=s.sigma_x, sigma_y=s.sigma_y, phi=phi)
    return scn


def wait_session(app: Any, timeout: float = TIMEOUT) -> Any:
    deadline = time.monotonic() + timeout
    while not app.sessions:
        if time.monotonic() > deadline:
            raise TimeoutError("no explorer session for the client")
        time.sleep(0.01)
    return next(iter(app.sessions.values()))


# ------------------------------------------------------------------------------- server handles
class LocalServer:
    """ExplorerServer in this process (server and client share the GIL)."""

    name = "in-process"

    def __init__(self, grid: tuple[int, int], phi: float, profile: bool, cpu_phases: bool = False) -> None:
        from patchviz.app.server import ExplorerServer

        self.app = ExplorerServer(scenario=make_scenario(grid, phi), host="127.0.0.1", port=0)
        self.port = self.app.port
        self.profile = profile
        self.cpu_phases = cpu_phases
        self.probe: RenderProbe | None = None

    def attach(self) -> dict[str, Any]:
        session = wait_session(self.app)
        if not session.worker.wait_idle(TIMEOUT):
            raise TimeoutError("first render did not finish")
        self.probe = RenderProbe(session, profile=self.profile, cpu_phases=self.cpu_phases)
        return {"rest": session.worker._rest, "grid": list(session.scenario.solve.grid)}

    def reset(self) -> None:
        self.probe.reset()

    def records(self) -> list[dict[str, Any]]:
        return self.probe.take()

    def set_profiling(self, on: bool) -> None:
        self.probe.profiling = on

    def profile_text(self) -> str:
        return self.probe.profile_text()

    def close(self) -> None:
        self.app.stop()


class ChildServer:
    """ExplorerServer in a child process (``--serve-child``), driven by lines on its stdin."""

    name = "subprocess"

    def __init__(self, grid: tuple[int, int], phi: float, profile: bool, cpu_phases: bool = False) -> None:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--serve-child", "--grid", *map(str, grid)]
        if cpu_phases:
            cmd.append("--cpu-phases")
        cmd += ["--phi", repr(phi)]
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, encoding="utf-8", env=env
        )
        self.port = int(self._reply()["port"])

    def _reply(self) -> dict[str, Any]:
        assert self.proc.stdout is not None
        while True:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError(f"benchmark child exited (status {self.proc.poll()})")
            if line.startswith(CHILD_TAG):
                return json.loads(line[len(CHILD_TAG) :])

    def _ask(self, command: str) -> dict[str, Any]:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return self._reply()

    def attach(self) -> dict[str, Any]:
        return self._ask("attach")

    def reset(self) -> None:
        self._ask("reset")

    def records(self) -> list[dict[str, Any]]:
        return self._ask("records")["records"]

    def set_profiling(self, on: bool) -> None:  # profiles are taken in-process only
        pass

    def profile_text(self) -> str:
        return ""

    def close(self) -> None:
        try:
            self._ask("quit")
        except (RuntimeError, BrokenPipeError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def serve_child(grid: tuple[int, int], phi: float, cpu_phases: bool = False) -> None:
    server = LocalServer(grid, phi, profile=False, cpu_phases=cpu_phases)

    def say(obj: dict[str, Any]) -> None:
        sys.stdout.write(CHILD_TAG + json.dumps(obj) + "\n")
        sys.stdout.flush()

    say({"port": server.port})
    try:
        for line in sys.stdin:
            cmd = line.strip()
            if cmd == "attach":
                say(server.attach())
            elif cmd == "reset":
                server.reset()
                say({"ok": True})
            elif cmd == "records":
                say({"records": server.records()})
            elif cmd == "quit":
                say({"ok": True})
                break
    finally:
        server.close()


# ------------------------------------------------------------------------------- client side
def glb_vertex_count(glb: bytes) -> int:
    """Vertices of all mesh primitives in a GLB (from the JSON chunk's POSITION accessors)."""
    magic, _version, _length = struct.unpack_from("<4sII", glb, 0)
    if magic != b"glTF":
        raise ValueError("not a GLB")
    chunk_len, chunk_type = struct.unpack_from("<I4s", glb, 12)
    if chunk_type != b"JSON":
        raise ValueError("GLB without a leading JSON chunk")
    doc = json.loads(bytes(glb[20 : 20 + chunk_len]))
    return sum(
        int(doc["accessors"][prim["attributes"]["POSITION"]]["count"])
        for mesh in doc.get("meshes", [])
        for prim in mesh["primitives"]
    )


class Probe:
    """Predicates on the client's state, evaluated in its receiver thread after each frame."""

    def __init__(self, client: ViserTestClient) -> None:
        self.c = client
        self.plot_uuids = [u.uuid for u in client.uplots() if u.props.get("visible", True)]
        if not self.plot_uuids:
            raise RuntimeError("no visible uPlot in the explorer")

    def surface_index(self) -> int:
        node = self.c.scene_node(SURFACE)
        return -1 if node is None else node.update_index

    def plot_data(self) -> list[Any]:
        return [self.c.gui(u).props.get("data") for u in self.plot_uuids]

    def plots_changed(self, since: list[Any]) -> bool:
        return all(now is not old for now, old in zip(self.plot_data(), since))

    def last_frame(self) -> Any:
        return self.c.frames[-1]


def percentile_row(name: str, xs: list[float], scale: float = 1e3, unit: str = "ms") -> str:
    if not xs:
        return f"{name:44s} {'n/a':>8s}"
    a = np.asarray(xs, dtype=float) * scale
    return (
        f"{name:44s} {a.size:5d} {np.percentile(a, 50):9.1f} {np.percentile(a, 95):9.1f} "
        f"{a.max():9.1f} {a.mean():9.1f}  {unit}"
    )


def run_mode(server: Any, args: argparse.Namespace) -> dict[str, Any]:
    n_xi, n_eta = args.grid
    full_vertices = (n_eta + 2) * (n_xi + 1)
    from patchviz.app.session import COARSE_GRID

    coarse_vertices = (min(n_eta, COARSE_GRID[1]) + 2) * (min(n_xi, COARSE_GRID[0]) + 1)
    c = ViserTestClient(server.port, timeout=30.0, keep_payloads=False)
    try:
        info = server.attach()
        rest = float(info["rest"])
        if args.interval >= 0.5 * rest:
            raise SystemExit(f"--interval must be below {0.5 * rest} s (half the worker's rest timer)")
        c.wait_quiet(0.5, TIMEOUT)
        slider = c.gui_by_label(SLIDER, "slider")
        if slider is None:
            raise RuntimeError(f"no slider {SLIDER!r}")
        probe = Probe(c)
        values = (args.sigma_y[0], args.sigma_y[1])
        if values[0] == values[1]:
            raise SystemExit("--sigma-y needs two different values")
        if math.isclose(float(slider.value), values[0]):  # viser ignores a "change" to the same value
            values = values[::-1]
        out: dict[str, Any] = {"mode": server.name, "rest": rest}

        def send_wait(value: float, pred: Callable[[], bool], hit: dict[str, Any]) -> tuple[float, float]:
            """Send, wait until ``pred`` (which stores the frame that made it true in ``hit["frame"]``);
            returns (t_send, latency), t_send on the perf_counter clock."""
            dt = c.send_and_time(slider.uuid, value, pred, TIMEOUT)
            return hit["frame"].t_recv - dt, dt

        # warm-up: JIT, caches, both paths once
        for i in range(6):
            hit: dict[str, Any] = {}
            s0 = probe.surface_index()

            def warm(s0: int = s0, hit: dict[str, Any] = hit) -> bool:
                if probe.surface_index() > s0:
                    hit["frame"] = probe.last_frame()
                    return True
                return False

            send_wait(values[i % 2], warm, hit)
        c.wait_quiet(2.5 * rest, TIMEOUT)

        # (a) interactive path
        server.reset()
        inter: list[dict[str, Any]] = []
        b_prev = c.bytes_received
        for i in range(args.updates):
            hit = {}
            s0 = probe.surface_index()
            plots0 = probe.plot_data()

            def coarse_pred(s0: int = s0, plots0: list[Any] = plots0, hit: dict[str, Any] = hit) -> bool:
                if probe.surface_index() <= s0:
                    return False
                hit["frame"] = probe.last_frame()
                hit["plots"] = probe.plots_changed(plots0)
                node = c.scene_node(SURFACE)
                hit["vertices"] = glb_vertex_count(node.props["glb_data"])
                return True

            b0 = c.bytes_received
            if inter:
                inter[-1]["bytes"] = b0 - b_prev
            b_prev = b0
            t_send, dt = send_wait(values[i % 2], coarse_pred, hit)
            inter.append(
                {
                    "t_send": t_send,
                    "latency": dt,
                    "plots": hit["plots"],
                    "vertices": hit["vertices"],
                    "frame_bytes": hit["frame"].nbytes,
                    "server_ts": hit["frame"].server_timestamp,
                    "t_recv": hit["frame"].t_recv,
                }
            )
            if args.interval > 0:
                time.sleep(args.interval)
        inter[-1]["bytes"] = None  # what follows the last update includes its full-resolution frame
        c.wait_quiet(0.5, TIMEOUT + 2 * rest)
        recs_inter = server.records()
        out["interactive"] = inter
        out["interactive_renders"] = recs_inter
        bad = [u["vertices"] for u in inter if u["vertices"] != coarse_vertices]
        if bad:
            print(f"warning: {len(bad)} interactive frames had {set(bad)} vertices, not {coarse_vertices}")

        # (b) rest path
        server.reset()
        rest_rows: list[dict[str, Any]] = []
        b_prev = c.bytes_received
        for i in range(args.rest_updates):
            hit = {}
            s0 = probe.surface_index()
            plots0 = probe.plot_data()
            stage: dict[str, Any] = {}

            def full_pred(
                s0: int = s0,
                plots0: list[Any] = plots0,
                hit: dict[str, Any] = hit,
                stage: dict[str, Any] = stage,
            ) -> bool:
                idx = probe.surface_index()
                if idx <= s0:
                    return False
                if "coarse" not in stage:
                    stage["coarse"] = probe.last_frame()
                    stage["coarse_idx"] = idx
                    stage["coarse_plots"] = probe.plot_data()
                    stage["coarse_has_plots"] = probe.plots_changed(plots0)
                    return False
                if idx == stage["coarse_idx"]:
                    return False
                if "full" not in stage:
                    stage["full"] = probe.last_frame()
                    stage["vertices"] = glb_vertex_count(c.scene_node(SURFACE).props["glb_data"])
                if not probe.plots_changed(stage["coarse_plots"]):
                    return False
                hit["frame"] = probe.last_frame()
                return True

            b0 = c.bytes_received
            if rest_rows:
                rest_rows[-1]["bytes"] = b0 - b_prev
            b_prev = b0
            t_send, dt = send_wait(values[i % 2], full_pred, hit)
            rest_rows.append(
                {
                    "t_send": t_send,
                    "latency": dt,
                    "scene_latency": stage["full"].t_recv - t_send,
                    "coarse_latency": stage["coarse"].t_recv - t_send,
                    "coarse_has_plots": stage["coarse_has_plots"],
                    "same_frame": stage["full"].index == hit["frame"].index,
                    "vertices": stage["vertices"],
                    "frame_bytes": hit["frame"].nbytes,
                    "coarse_bytes": stage["coarse"].nbytes,
                    "server_ts": hit["frame"].server_timestamp,
                    "t_recv": hit["frame"].t_recv,
                    "coarse_recv": stage["coarse"].t_recv,
                }
            )
        c.wait_quiet(0.5, TIMEOUT)
        rest_rows[-1]["bytes"] = c.bytes_received - b_prev
        out["rest_rows"] = rest_rows
        out["rest_renders"] = server.records()
        bad = [u["vertices"] for u in rest_rows if u["vertices"] != full_vertices]
        if bad:
            print(f"warning: {len(bad)} full frames had {set(bad)} vertices, not {full_vertices}")

        # optional: cProfile of extra (unmeasured) renders
        if args.profile:
            server.set_profiling(True)
            for i in range(min(args.updates, 60)):
                hit = {}
                s0 = probe.surface_index()

                def any_pred(s0: int = s0, hit: dict[str, Any] = hit) -> bool:
                    if probe.surface_index() > s0:
                        hit["frame"] = probe.last_frame()
                        return True
                    return False

                send_wait(values[i % 2], any_pred, hit)
                if i % 6 == 5:
                    c.wait_quiet(2.5 * rest, TIMEOUT)
            c.wait_quiet(2.5 * rest, TIMEOUT)
            server.set_profiling(False)
            out["profile"] = server.profile_text()
        if c.errors:
            print(f"warning: client decode errors: {c.errors[:3]}")
        return out
    finally:
        c.close()


def _first_after(recs: list[dict[str, Any]], t: float, coarse: bool | None) -> dict[str, Any] | None:
    for r in recs:
        if r["t0"] >= t and (coarse is None or r["coarse"] == coarse):
            return r
    return None


def report(res: dict[str, Any], cpu_phases: bool = False) -> str:
    lines = [
        f"== {res['mode']} server ==",
        f"{'':44s} {'n':>5s} {'p50':>9s} {'p95':>9s} {'max':>9s} {'mean':>9s}",
    ]
    inter, rest_rows = res["interactive"], res["rest_rows"]
    rest = res["rest"]
    lines.append("(a) interactive: send -> coarse frame received")
    lines.append(percentile_row("  scene (every update)", [u["latency"] for u in inter]))
    lines.append(
        percentile_row(
            "  scene + plots (frames that carried plots)", [u["latency"] for u in inter if u["plots"]]
        )
    )
    r_in = res["interactive_renders"]
    matched = [(u, _first_after(r_in, u["t_send"], True)) for u in inter]
    matched = [(u, r) for u, r in matched if r is not None]
    lines.append(percentile_row("  send -> render start", [r["t0"] - u["t_send"] for u, r in matched]))
    lines.append(
        percentile_row("  server render (coarse, all)", [r["t1"] - r["t0"] for r in r_in if r["coarse"]])
    )
    for plots in (False, True):
        sel = [r["t1"] - r["t0"] for u, r in matched if u["plots"] == plots]
        lines.append(percentile_row(f"    coarse render {'with' if plots else 'without'} plots", sel))
    lines.append(
        percentile_row(
            "  server window encode -> client receipt", [u["t_recv"] - u["server_ts"] for u in inter]
        )
    )
    lines.append(
        percentile_row(
            "  bytes per update", [u["bytes"] for u in inter if u["bytes"] is not None], 1e-3, "kB"
        )
    )
    lines.append(percentile_row("  bytes of the coarse frame", [u["frame_bytes"] for u in inter], 1e-3, "kB"))
    n_plots = sum(u["plots"] for u in inter)
    t_end = inter[-1]["t_recv"]
    n_full = sum(not r["coarse"] and r["t0"] < t_end for r in r_in)
    lines.append(f"  {n_plots} of {len(inter)} coarse frames carried plots; {n_full} full renders in between")

    lines.append(f"(b) rest: send -> full-resolution frame received (includes the {rest:g} s rest timer)")
    lines.append(percentile_row("  coarse frame (scene)", [u["coarse_latency"] for u in rest_rows]))
    lines.append(percentile_row("  full scene", [u["scene_latency"] for u in rest_rows]))
    lines.append(percentile_row("  full scene + plots", [u["latency"] for u in rest_rows]))
    lines.append(
        percentile_row(
            f"  full frame - coarse frame - {rest:g} s",
            [u["latency"] - u["coarse_latency"] - rest for u in rest_rows],
        )
    )
    r_re = res["rest_renders"]
    lines.append(percentile_row("  server render (coarse)", [r["t1"] - r["t0"] for r in r_re if r["coarse"]]))
    lines.append(
        percentile_row("  render thread CPU (coarse)", [r["cpu1"] - r["cpu0"] for r in r_in if r["coarse"]])
    )
    lines.append(
        percentile_row("  render thread CPU (full)", [r["cpu1"] - r["cpu0"] for r in r_re if not r["coarse"]])
    )
    lines.append(
        percentile_row("  server render (full)", [r["t1"] - r["t0"] for r in r_re if not r["coarse"]])
    )
    lines.append(
        percentile_row(
            "  server window encode -> client receipt", [u["t_recv"] - u["server_ts"] for u in rest_rows]
        )
    )
    lines.append(
        percentile_row("  bytes per update (coarse + full)", [u["bytes"] for u in rest_rows], 1e-3, "kB")
    )
    lines.append(
        percentile_row("  bytes of the coarse frame", [u["coarse_bytes"] for u in rest_rows], 1e-3, "kB")
    )
    lines.append(
        percentile_row("  bytes of the full frame", [u["frame_bytes"] for u in rest_rows], 1e-3, "kB")
    )
    same = sum(u["same_frame"] for u in rest_rows)
    lines.append(f"  full scene and plots in the same websocket message: {same} of {len(rest_rows)}")
    n_cp = sum(u["coarse_has_plots"] for u in rest_rows)
    lines.append(f"  coarse frames (before the rest) that carried plots: {n_cp} of {len(rest_rows)}")

    lines.append(f"server render phases, mean ms ({'render thread CPU' if cpu_phases else 'wall clock'}):")
    lines.append(f"  {'':14s} {'coarse':>8s} {'full':>8s}   (coarse renders of (a), full renders of (b))")
    for phase in PHASES:
        a = [r[phase] for r in r_in if r["coarse"]]
        b = [r[phase] for r in r_re if not r["coarse"]]
        lines.append(
            f"  {phase:14s} {1e3 * float(np.mean(a)) if a else math.nan:8.2f} {1e3 * float(np.mean(b)):8.2f}"
        )
    k0, k1 = ("cpu0", "cpu1") if cpu_phases else ("t0", "t1")
    a = [(r[k1] - r[k0]) - sum(r[p] for p in PHASES) for r in r_in if r["coarse"]]
    b = [(r[k1] - r[k0]) - sum(r[p] for p in PHASES) for r in r_re if not r["coarse"]]
    lines.append(f"  {'rest of render':14s} {1e3 * float(np.mean(a)):8.2f} {1e3 * float(np.mean(b)):8.2f}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--updates", type=int, default=200, help="slider updates on the interactive path")
    ap.add_argument(
        "--rest-updates", type=int, default=None, help="slider updates on the rest path (default: --updates)"
    )
    ap.add_argument(
        "--interval", type=float, default=0.0, help="s between a received frame and the next update"
    )
    ap.add_argument("--grid", type=int, nargs=2, default=(100, 40), metavar=("N_XI", "N_ETA"))
    ap.add_argument("--sigma-y", type=float, nargs=2, default=(0.08, 0.12), metavar=("A", "B"))
    ap.add_argument("--phi", type=float, default=0.0, help="spin ϕ (1/m); non-zero takes the numerical route")
    ap.add_argument("--mode", choices=("inprocess", "subprocess", "both"), default="both")
    ap.add_argument("--profile", action="store_true", help="cProfile extra renders (in-process only)")
    ap.add_argument(
        "--cpu-phases",
        action="store_true",
        help="time the phases by the render thread's CPU (time.thread_time), not the wall clock",
    )
    ap.add_argument("--serve-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    grid = (int(args.grid[0]), int(args.grid[1]))
    if args.serve_child:
        serve_child(grid, args.phi, args.cpu_phases)
        return
    if args.rest_updates is None:
        args.rest_updates = args.updates
    if args.updates < 2 or args.rest_updates < 2:
        ap.error("need at least 2 updates per path")
    import numba
    import viser

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, "
        f"numpy {np.__version__}, numba {numba.__version__}, viser {viser.__version__}"
    )
    print(
        f"grid {grid[0]}x{grid[1]}, σy alternating {args.sigma_y[0]:g}/{args.sigma_y[1]:g}, "
        f"ϕ = {args.phi:g} 1/m, {args.updates} interactive + {args.rest_updates} rest updates, "
        f"interval {args.interval:g} s"
    )
    modes = ("inprocess", "subprocess") if args.mode == "both" else (args.mode,)
    for mode in modes:
        cls = LocalServer if mode == "inprocess" else ChildServer
        server = cls(grid, args.phi, args.profile, args.cpu_phases)
        try:
            res = run_mode(server, args)
        finally:
            server.close()
        print(report(res, args.cpu_phases), flush=True)
        if res.get("profile"):
            print(res["profile"])


if __name__ == "__main__":
    main()
