"""One background job of a panel at a time (an export, a fit), on its own thread, with a
throttled progress bar: the job never blocks its tab's render worker or another tab.

Ownership: the job's thread is the panel's; the progress bar and status text are written from
that thread (viser queues the messages) at most every PROGRESS_INTERVAL seconds.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

PROGRESS_INTERVAL = 0.1  # s between progress-bar updates


class BackgroundJob:
    """A job on its own thread and its progress (``progress``: a progress bar handle, ``status``:
    a markdown handle; ``prefix`` goes before each message; ``quiet()`` True stops the reports,
    e.g. once the tab has gone)."""

    def __init__(
        self, progress: Any, status: Any, prefix: str = "", quiet: Callable[[], bool] = lambda: False
    ):
        self.progress, self.status, self.prefix, self.quiet = progress, status, prefix, quiet
        self._thread: threading.Thread | None = None
        self._last = 0.0

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, target: Callable[..., None], args: tuple, name: str) -> None:
        self._thread = threading.Thread(target=target, args=args, daemon=True, name=name)
        self._thread.start()

    def wait(self, timeout: float = 120.0) -> bool:
        """Wait for the job; True when it has finished."""
        t = self._thread
        if t is not None:
            t.join(timeout)
        return not self.busy

    def report(self, fraction: float, message: str) -> None:
        """The job's progress (throttled; the last report, fraction 1, always shows)."""
        if self.quiet():
            return
        now = time.monotonic()
        if now - self._last < PROGRESS_INTERVAL and fraction < 1.0:
            return
        self._last = now
        self.progress.value = round(100.0 * min(max(float(fraction), 0.0), 1.0), 1)
        self.status.content = f"{self.prefix}{message}"
