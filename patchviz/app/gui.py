"""Viser widgets built from the declarative control table (:mod:`patchviz.viz.controls`).

:class:`ControlWidgets` adds one widget per :class:`~patchviz.viz.controls.Control` of a tab
(grouped in the control's folders, in table order), attaches one callback per widget that hands
(control, widget) to the session, reads every widget back from an
:class:`~patchviz.viz.controls.ExplorerState`, and sets visibility and disabled flags from the
table's rules. It owns no state of its own besides the handles.

Setting a widget from the code runs its callbacks at once, in the setting thread: a per-thread
depth (:meth:`ControlWidgets.syncing`) tells those apart from the browser's input, which viser
handles on its thread pool, so a student's input that arrives meanwhile is never dropped. And
reading the state back never overwrites a widget whose browser change has not been applied yet
(its callback is still queued): each widget remembers the update time of the value the session
last took into account.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from typing import Any

import viser

from ..viz.controls import Control, ExplorerState, all_controls, shown


def add_widget(gui: Any, c: Control, value: Any = None, visible: bool = True, disabled: bool = False) -> Any:
    """One viser widget for ``c`` (its label, range, step and options from the table), created
    with its visibility and disabled state (no update message right after)."""
    v = c.initial if value is None else value
    kw = {"visible": bool(visible), "disabled": bool(disabled)}
    if c.kind == "slider":
        return gui.add_slider(c.label, c.min, c.max, c.step, c.clamp(v), **kw)
    if c.kind == "number":
        return gui.add_number(c.label, c.clamp(v), min=c.min, max=c.max, step=c.step, **kw)
    if c.kind == "checkbox":
        return gui.add_checkbox(c.label, bool(v), **kw)
    if c.kind == "dropdown":
        return gui.add_dropdown(c.label, c.options, initial_value=v if v in c.options else c.options[0], **kw)
    raise ValueError(
        f"control {c.key!r}: kind {c.kind!r} is not known; valid: slider, number, checkbox, dropdown"
    )


def _disabled(c: Control, state: ExplorerState) -> bool:
    """Whether the widget of ``c`` is disabled in ``state`` (never, without a rule)."""
    return bool(c.disabled(state)) if c.disabled is not None else False


class ControlWidgets:
    """The widgets of the table's controls for one client."""

    def __init__(
        self,
        gui: Any,
        on_change: Callable[[Control, Any], None],  # (control, widget handle)
        controls: tuple[Control, ...] | None = None,
    ):
        self.gui = gui
        self.controls = controls if controls is not None else all_controls()
        self.by_key = {c.key: c for c in self.controls}
        self.h: dict[str, Any] = {}
        self._on_change = on_change
        self._local = threading.local()
        self._seen: dict[str, float] = {}  # key -> update timestamp of the value last taken into account
        self._seen_lock = threading.Lock()

    # ---------------------------------------------------------------- building
    def build(self, tab: str, state: ExplorerState) -> None:
        """Add the widgets of ``tab`` in the current GUI context, each table folder as a viser
        folder."""
        current: str | None = None
        ctx: Any = contextlib.nullcontext()
        ctx.__enter__()
        try:
            for c in self.controls:
                if c.tab != tab:
                    continue
                if c.folder != current:
                    ctx.__exit__(None, None, None)
                    ctx = self.gui.add_folder(c.folder) if c.folder else contextlib.nullcontext()
                    ctx.__enter__()
                    current = c.folder
                handle = add_widget(
                    self.gui, c, c.get(state), visible=shown(c, state), disabled=_disabled(c, state)
                )
                handle.on_update(self._callback(c))
                self.h[c.key] = handle
                with self._seen_lock:  # the value it was built with is taken into account
                    self._seen[c.key] = handle.update_timestamp
        finally:
            ctx.__exit__(None, None, None)

    def _callback(self, c: Control) -> Callable[[viser.GuiEvent], None]:
        def cb(event: viser.GuiEvent) -> None:
            if self.in_sync:
                return
            self._on_change(c, event.target)

        return cb

    def take(self, key: str) -> Any:
        """The widget's value, marked as taken into account (call it under the session's lock,
        just before applying the value)."""
        handle = self.h[key]
        with self._seen_lock:
            self._seen[key] = max(self._seen.get(key, 0.0), handle.update_timestamp)
        return handle.value

    # ---------------------------------------------------------------- reading back
    @property
    def in_sync(self) -> bool:
        """True while this thread sets widgets from the code (their callbacks are ignored)."""
        return getattr(self._local, "depth", 0) > 0

    @contextlib.contextmanager
    def syncing(self) -> Iterator[None]:
        """Set widgets from the code: their callbacks, which viser runs at once in this thread,
        are ignored. Input from the browser handled meanwhile on other threads is not."""
        loc = self._local
        loc.depth = getattr(loc, "depth", 0) + 1
        try:
            yield
        finally:
            loc.depth -= 1

    def pending(self, key: str) -> bool:
        """True when the browser changed the widget after the session last took its value into
        account (its callback, queued on viser's thread pool, has not run yet)."""
        handle = self.h[key]
        with self._seen_lock:
            return handle.update_timestamp > self._seen.get(key, 0.0)

    def put(self, key: str, value: Any) -> None:
        """Set one widget (clamped into its range), unless the browser changed it and its own
        callback, still queued, is about to apply the browser's value."""
        handle = self.h[key]
        c = self.by_key.get(key)
        v = c.clamp(value) if c is not None else value
        if handle.value == v:
            return
        if self.pending(key):
            return
        with self.syncing():
            handle.value = v
        with self._seen_lock:
            self._seen[key] = handle.update_timestamp

    def read_back(self, state: ExplorerState) -> None:
        """Set every widget from ``state`` and update visibility."""
        with self.syncing():
            for key, c in self.by_key.items():
                if key in self.h:
                    self.put(key, c.get(state))
            self.update_visibility(state)

    def update_visibility(self, state: ExplorerState) -> None:
        for key, c in self.by_key.items():
            handle = self.h.get(key)
            if handle is None:
                continue
            vis = shown(c, state)
            if handle.visible != vis:
                handle.visible = vis
            if c.disabled is not None:
                dis = _disabled(c, state)
                if handle.disabled != dis:
                    handle.disabled = dis
