"""One latest-value worker per client.

GUI callbacks only store the newest request; the worker thread always works on the newest one,
so a burst of slider events can never let an old frame overwrite a newer one. Interactive
requests (a slider being dragged) are rendered coarse; when no new request has arrived for
``rest`` seconds, the last request is rendered again at full resolution.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class LatestValueWorker:
    """Runs ``render(request, coarse: bool)`` on a background thread for the latest request."""

    def __init__(self, render: Callable[[Any, bool], None], rest: float = 0.2, name: str = "patchviz-worker"):
        self._render = render
        self._rest = rest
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
                if self._has_pending:
                    request, interactive = self._pending, self._pending_interactive
                    self._has_pending = False
                    self._pending = None
                    coarse = interactive
                    self._needs_full = interactive
                    last = request
                else:
                    request, coarse = last, False
                    self._needs_full = False
                self._busy = True
            try:
                self._render(request, coarse)
            except Exception:  # a failed frame must not kill the session
                log.exception("render failed")
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()
