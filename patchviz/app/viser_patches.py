"""Around viser 1.1.1: fast paths that change nothing on the wire, and one thread-safety fix.

* :func:`set_prop_fast`: a property already in its wire form is stored and queued as viser
  does, without viser's per-element casting.
* :func:`share_prop_hints`: viser looks up the type hints of a handle's properties once per
  handle (``typing.get_type_hints`` of the handle's props class, about 0.1 ms each); a tab's
  GUI and first scene create some 300 handles of a few dozen classes. The hints depend on the
  class only, so they are computed once per class.
* :func:`safe_message_events`: viser's message buffer wakes its sender with an
  ``asyncio.Event`` that it also sets directly from the thread that queues a message (every
  render worker, viser's callback pool). ``asyncio.Event`` is not thread-safe: its ``set()``
  walks the deque of waiters that the event loop appends to in ``wait()``, and now and then
  the walk meets the append and raises ``RuntimeError: deque mutated during iteration`` in
  the queuing thread. Seen in the explorer: a tab whose GUI was half built, and a following
  tab that missed its lecturer's move, because the queuing call raised. The fix gives each
  buffer an event whose ``set()`` from another thread is handed to the event loop
  (``call_soon_threadsafe``, at most one pending hand-over at a time), which is what viser
  does right after anyway.

:func:`install` applies the patches (the explorer server calls it before it starts viser);
each leaves viser as it is when its internals are not as expected.
"""

from __future__ import annotations

import asyncio
import functools
import threading
import typing
from typing import Any

_HINTS: dict[type, dict[str, Any]] = {}
_HINTS_LOCK = threading.Lock()
_installed = False
_events_installed = False


def set_prop_fast(handle: Any, name: str, value: Any) -> None:
    """``handle.<name> = value`` for a value already in its wire form (a tuple of float64 arrays
    that nobody mutates afterwards, plain dicts): stored and queued as viser does, without
    viser's per-element type casting (which costs about 0.2 ms per array). Falls back to the
    plain assignment when the handle does not look as expected."""
    impl = getattr(handle, "_impl", None)
    queue = getattr(handle, "_queue_update", None)
    props = getattr(impl, "props", None)
    if impl is None or queue is None or getattr(impl, "removed", True) or not hasattr(props, name):
        setattr(handle, name, value)
        return
    setattr(props, name, value)
    queue(name, value)
    hook = getattr(handle, "_on_prop_assigned", None)
    if hook is not None:
        hook(name)


def _class_hints(self: Any) -> dict[str, Any]:
    cls = type(self._impl.props)
    hints = _HINTS.get(cls)
    if hints is None:
        hints = typing.get_type_hints(cls)
        with _HINTS_LOCK:
            hints = _HINTS.setdefault(cls, hints)
    return hints  # read only: viser tests ``name in hints`` and reads ``hints[name]``


def share_prop_hints() -> bool:
    """Compute viser's property type hints once per props class instead of once per handle
    (idempotent). True when installed; False when this viser does not look as expected."""
    global _installed
    if _installed:
        return True
    try:
        from viser import _assignable_props_api as props_api
    except ImportError:
        return False
    base = getattr(props_api, "AssignablePropsBase", None)
    attr = getattr(base, "__dict__", {}).get("_prop_hints")
    if not isinstance(attr, functools.cached_property):
        return False
    shared = functools.cached_property(_class_hints)
    shared.__set_name__(base, "_prop_hints")
    base._prop_hints = shared
    _installed = True
    return True


class LoopSafeEvent(asyncio.Event):
    """An ``asyncio.Event`` of the event loop ``loop`` that may be set from any thread: on the
    loop's thread ``set()`` is asyncio's; from another thread it is scheduled on the loop
    (one hand-over pending at a time; nothing when the loop is closed)."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        self._owner = loop
        self._handover = threading.Lock()
        self._pending = False

    def set(self) -> None:
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is self._owner:
            super().set()
            return
        with self._handover:
            if self._pending:
                return
            self._pending = True
        try:
            self._owner.call_soon_threadsafe(self._set_on_loop)
        except RuntimeError:  # the loop is closed: nobody waits any more
            with self._handover:
                self._pending = False

    def _set_on_loop(self) -> None:
        with self._handover:
            self._pending = False
        super().set()


def safe_message_events() -> bool:
    """Give every viser message buffer created from now on a :class:`LoopSafeEvent` for its
    ``message_event`` (idempotent). True when installed; False when this viser does not look
    as expected."""
    global _events_installed
    if _events_installed:
        return True
    try:
        from viser.infra import _async_message_buffer as buffers
    except ImportError:
        return False
    cls = getattr(buffers, "AsyncMessageBuffer", None)
    fields = getattr(cls, "__dataclass_fields__", {})
    if cls is None or "message_event" not in fields or "event_loop" not in fields:
        return False
    init = cls.__init__

    @functools.wraps(init)
    def init_with_safe_event(self: Any, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        if type(self.message_event) is asyncio.Event and self.event_loop is not None:
            self.message_event = LoopSafeEvent(self.event_loop)

    cls.__init__ = init_with_safe_event
    _events_installed = True
    return True


def install() -> bool:
    """Apply every patch of this module (idempotent); True when all are in place."""
    return all([safe_message_events(), share_prop_hints()])
