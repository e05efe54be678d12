"""One latest-value worker per client.

GUI callbacks only store the newest request; the worker thread always works on the newest one,
so a burst of slider events can never let an old frame overwrite a newer one. Interactive
requests (a slider being dragged) are rendered coarse; when no new request has arrived for
``rest`` seconds, the last request is rendered again at full resolution.

All workers of a process share one :class:`RenderGate`: at most ``slots`` renders run at a time
and waiting workers are admitted first come, first served. Rendering is CPU-bound Python (it holds
the GIL), so thirty clients rendering at once would only share one core thirty ways, slow every
frame thirty-fold and starve viser's event loop (which receives the inputs and sends the frames);
through the gate each frame is rendered at full speed, clients take turns, and a worker that
waited renders the newest request of its client, not the one that was pending when it started
waiting.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

log = logging.getLogger(__name__)


RENDER_SLOTS = 1  # renders at a time in one process (they hold the GIL)


LOW_WAIT_MAX = 0.25  # s a background turn (a tab's GUI build) waits at most behind renders


class RenderGate:
    """A first-come-first-served gate of ``slots`` concurrent renders (a fair semaphore), with
    background turns (:meth:`background`: a new tab's GUI build) that go after the waiting
    renders, but not later than :data:`LOW_WAIT_MAX` after they asked."""

    def __init__(self, slots: int = RENDER_SLOTS):
        if isinstance(slots, bool) or not isinstance(slots, int) or slots < 1:
            raise ValueError(f"slots = {slots!r} is out of range; valid range: integer >= 1")
        self.slots = slots
        self._lock = threading.Lock()
        self._busy = 0
        self._queue: list[threading.Event] = []
        self._low: list[tuple[float, threading.Event]] = []  # (when it asked, its event)
        self.waiting_peak = 0

    @property
    def waiting(self) -> int:
        """Renders waiting for a slot (background turns not counted)."""
        with self._lock:
            return len(self._queue)

    def acquire(self, first: bool = False) -> None:
        """Wait for a slot; ``first`` queues at the head (a render resuming after
        :func:`gate_released`, so that giving the gate back costs it no extra turn)."""
        with self._lock:
            if self._busy < self.slots and not self._queue and not self._low:
                self._busy += 1
                return
            ev = threading.Event()
            if first:
                self._queue.insert(0, ev)
            else:
                self._queue.append(ev)
            self.waiting_peak = max(self.waiting_peak, len(self._queue))
        ev.wait()  # release() hands its slot over: _busy already counts this worker

    def release(self) -> None:
        with self._lock:
            if self._low and (not self._queue or time.monotonic() - self._low[0][0] > LOW_WAIT_MAX):
                self._low.pop(0)[1].set()
            elif self._queue:
                self._queue.pop(0).set()
            else:
                self._busy -= 1

    @contextlib.contextmanager
    def background(self) -> Iterator[None]:
        """A slot for work that holds the interpreter like a render but is not a frame (a new
        tab's GUI build): taken after the renders waiting now, so that the tabs already
        drawing keep their pace while tabs connect (their renders and the build would otherwise
        share the interpreter, each at half speed)."""
        with self._lock:
            if self._busy < self.slots and not self._queue and not self._low:
                self._busy += 1
                ev = None
            else:
                ev = threading.Event()
                self._low.append((time.monotonic(), ev))
        if ev is not None:
            ev.wait()  # release() hands its slot over
        try:
            yield
        finally:
            self.release()

    def __enter__(self) -> RenderGate:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


DEFAULT_GATE = RenderGate()
_held = threading.local()  # the gate this thread's worker holds while it renders


@contextlib.contextmanager
def gate_released() -> Iterator[None]:
    """Within a render, give the gate back for a long computation that does not touch the
    client (a plot sweep, a transient run: compiled kernels that release the GIL), so that other
    clients' frames are rendered meanwhile; the gate is taken again afterwards, ahead of the
    waiting renders (the interrupted frame is finished next). Outside a gated render it does
    nothing."""
    gate = getattr(_held, "gate", None)
    if gate is None:
        yield
        return
    gate.release()
    _held.gate = None
    try:
        yield
    finally:
        gate.acquire(first=True)
        _held.gate = gate


class LatestValueWorker:
    """Runs ``render(request, coarse: bool)`` on a background thread for the latest request.

    ``gate`` (default: the process-wide :data:`DEFAULT_GATE`; None for no gate) admits the render.
    """

    def __init__(
        self,
        render: Callable[[Any, bool], None],
        rest: float = 0.2,
        name: str = "patchviz-worker",
        gate: RenderGate | None = DEFAULT_GATE,
    ):
        self._render = render
        self._rest = rest
        self._gate = gate
        self._cv = threading.Condition()
        self._pending: Any = None
        self._pending_interactive = False
        self._has_pending = False
        self._stopped = False
        self._busy = False
        self._needs_full = False
        self._generation = 0
        self._done_generation = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    @property
    def gate(self) -> RenderGate | None:
        return self._gate

    @property
    def load(self) -> int:
        """How many workers wait for this worker's gate (0 without a gate)."""
        return self._gate.waiting if self._gate is not None else 0

    def submit(self, request: Any, interactive: bool = False) -> int:
        """Queue ``request`` (replacing any unprocessed one); returns its generation number."""
        with self._cv:
            self._pending = request
            self._pending_interactive = interactive
            self._has_pending = True
            self._generation += 1
            self._cv.notify_all()
            return self._generation

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until every submitted request (and its full-resolution pass) is rendered."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while self._has_pending or self._busy or self._needs_full:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
            return True

    def stop(self) -> None:
        with self._cv:
            self._stopped = True
            self._cv.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        last: Any = None
        while True:
            with self._cv:
                while not self._has_pending and not self._stopped:
                    if self._needs_full:
                        if not self._cv.wait(self._rest) and not self._has_pending:
                            break  # rested: render the last request at full resolution
                    else:
                        self._cv.wait()
                if self._stopped:
                    return
                self._busy = True  # wait_idle() waits while the gate is awaited, too
            gate = self._gate
            if gate is not None:
                gate.acquire()  # outside the lock: submit() keeps replacing the pending request
            try:
                with self._cv:
                    if self._stopped:
                        return
                    if self._has_pending:  # the newest request, even if it came while waiting
                        request, interactive = self._pending, self._pending_interactive
                        self._has_pending = False
                        self._pending = None
                        coarse = interactive
                        self._needs_full = interactive
                        last = request
                    else:
                        request, coarse = last, False
                        self._needs_full = False
                _held.gate = gate
                try:
                    self._render(request, coarse)
                except Exception:  # a failed frame must not kill the session
                    log.exception("render failed")
                finally:
                    _held.gate = None
            finally:
                if gate is not None:
                    gate.release()
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()


BUSY_WAITING = 4  # workers waiting at the gate from which the server counts as busy


def render_load(gate: RenderGate | None = DEFAULT_GATE) -> int:
    """How many workers are waiting for ``gate`` (0 when renders do not queue)."""
    return gate.waiting if gate is not None else 0
