"""Around viser 1.1.1: fast paths that change nothing on the wire, and one thread-safety fix.

* :func:`set_prop_fast`, :func:`set_props_fast`: properties already in their wire form are
  stored and queued as viser does, without viser's per-element casting (several properties
  of one handle as one update message).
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
  buffer an event whose ``set()`` from another thread does not touch the waiters: viser wakes
  the loop right after with ``call_soon_threadsafe`` anyway (checked in its source when the
  patch is installed; where that cannot be verified, the set is handed to the loop instead).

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


def set_props_fast(handle: Any, props: dict[str, Any]) -> None:
    """:func:`set_prop_fast` for several properties of one handle, sent as one update message
    (viser's ``GuiUpdateMessage`` carries a mapping of properties); falls back to one
    assignment each when the handle does not look as expected."""
    impl = getattr(handle, "_impl", None)
    current = getattr(impl, "props", None)
    sock = getattr(getattr(impl, "gui_api", None), "_websock_interface", None)
    queue = getattr(sock, "queue_message", None)
    uuid = getattr(impl, "uuid", None)
    if (impl is None or queue is None or uuid is None or getattr(impl, "removed", True)
            or not all(hasattr(current, k) for k in props)):  # fmt: skip
        for k, v in props.items():
            set_prop_fast(handle, k, v)
        return
    from viser._messages import GuiUpdateMessage

    for k, v in props.items():
        setattr(current, k, v)
    queue(GuiUpdateMessage(uuid, dict(props)))
    hook = getattr(handle, "_on_prop_assigned", None)
    if hook is not None:
        for k in props:
            hook(k)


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
    """An ``asyncio.Event`` of the event loop ``loop`` that may be set from any thread. On the
    loop's thread ``set()`` is asyncio's. From another thread: with ``handover`` it is
    scheduled on the loop (one hand-over pending at a time; nothing when the loop is closed);
    without, it does nothing, for a caller that wakes the loop itself right after (viser's
    message buffer does: ``call_soon_threadsafe(message_event.set)``, or the same at the end
    of an atomic block), so that a message queued inside ``client.atomic()`` costs no wake-up
    of the loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop, handover: bool = True) -> None:
        super().__init__()
        self._owner = loop
        self._handover_on = bool(handover)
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
        if not self._handover_on:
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


def _wakes_the_loop_itself(cls: Any) -> bool:
    """True when the buffer's ``push`` and ``atomic_end`` wake the loop with
    ``call_soon_threadsafe(self.message_event.set)`` themselves (viser 1.1.1), so that a set
    from another thread may be dropped; False when that cannot be verified."""
    import inspect

    try:
        push, end = inspect.getsource(cls.push), inspect.getsource(cls.atomic_end)
    except (OSError, TypeError):
        return False
    wake = "call_soon_threadsafe(self.message_event.set)"
    return wake in push and wake in end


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
    handover = not _wakes_the_loop_itself(cls)

    @functools.wraps(init)
    def init_with_safe_event(self: Any, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        if type(self.message_event) is asyncio.Event and self.event_loop is not None:
            self.message_event = LoopSafeEvent(self.event_loop, handover=handover)

    cls.__init__ = init_with_safe_event
    _events_installed = True
    return True


def install() -> bool:
    """Apply every patch of this module (idempotent); True when all are in place."""
    return all([safe_message_events(), share_prop_hints()])
