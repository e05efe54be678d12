"""The Equations tab of one explorer client: the book's equations behind the current solution.

The images (:mod:`patchviz.equations`) are shown as wide as the panel, and "Enlarge equations"
opens them in a wide modal at their own size (the text as high as it was rendered, 22 px), for a
lecture hall; "Close" closes it. viser's markdown would show images at most 240 px wide (about 5
px of text), so the tab writes HTML.
"""

from __future__ import annotations

import html
import threading
from typing import TYPE_CHECKING, Any

import viser

from ..equations import equation_images, equations_html

if TYPE_CHECKING:
    from .session import ClientSession

ENLARGE_LABEL = "Enlarge equations"
CLOSE_LABEL = "Close"
# the modal as wide as the window allows (Mantine's default is 440 px); the rule exists only while
# the modal does, since it is part of the modal's content
MODAL_CSS = (
    "<style>.mantine-Modal-content{flex:0 0 min(96vw,1280px)!important;max-width:96vw!important}</style>"
)


def _route_html(r: Any) -> str:
    eqs = ", ".join(f"({e})" for e in r.equations)
    route = html.escape(r.method.replace("_", " "))
    return (
        f'<div style="font-size:0.875rem;line-height:1.5;padding:0 6px"><p style="margin:0 0 0.4em">Route: '
        f"<b>{route}</b> ({html.escape(r.model)}).</p>"
        f'<p style="margin:0 0 0.4em">Equations used: {html.escape(eqs)}</p></div>'
    )


def result_images(r: Any) -> list:
    """The equation images of a result (the march of the classic theory shows "numerical")."""
    p = r.params
    model = r.model  # the exact theory's models have their own images
    if getattr(r, "theory", "classic") != "exact" and r.method == "numerical":
        model = "numerical"
    try:
        return equation_images(model, p.shape, p.thin)
    except (ValueError, KeyError, OSError):
        return []


class EquationsPanel:
    """GUI of the Equations tab of one client: written by the render worker (:meth:`show`),
    clicked on viser's pool (:meth:`open`, :meth:`close_modal`). The panel's own lock guards
    only its modal fields; no GUI call is made under it (the worker writes inside
    ``client.atomic()``)."""

    def __init__(self, session: ClientSession, container: Any):
        self.session = session
        gui = session.client.gui
        with container:
            self.h: dict[str, Any] = {
                "enlarge": gui.add_button(ENLARGE_LABEL, icon=viser.Icon.ZOOM_IN),
                "html": gui.add_html(""),
            }
        self._key: Any = None
        self._route = ""
        self._paths: list = []
        self._modal: Any = None
        self._modal_html: Any = None
        self._opening = False
        self._lock = threading.Lock()
        self.h["enlarge"].on_click(lambda _e: self.open())

    def show(self, r: Any) -> None:
        """Show the equations of result ``r`` (only when its route or patch changed)."""
        key = (r.model, r.method, r.params.shape, r.params.thin, tuple(r.equations))
        if key == self._key:
            return
        self._key = key
        self._route = _route_html(r)
        self._paths = result_images(r)
        self.h["html"].content = self._route + equations_html(self._paths)
        modal_html = self._modal_html
        if modal_html is not None:
            modal_html.content = self._modal_content()

    def _modal_content(self) -> str:
        return MODAL_CSS + self._route + equations_html(self._paths, full_size=True)

    def open(self) -> None:
        """Open the enlarged view (the images at their own size) unless it is open."""
        s = self.session
        with self._lock:
            if self._modal is not None or self._opening or s.closed:
                return
            self._opening = True
        try:
            gui = s.client.gui
            modal = gui.add_modal("Equations")
            with modal:
                modal_html = gui.add_html(self._modal_content())
                close = gui.add_button(CLOSE_LABEL, icon=viser.Icon.X)
            close.on_click(lambda _e: self.close_modal())
            with self._lock:
                self._modal, self._modal_html = modal, modal_html
        finally:
            self._opening = False

    def close_modal(self) -> None:
        """Close the enlarged view."""
        with self._lock:
            modal, self._modal, self._modal_html = self._modal, None, None
        if modal is not None:
            modal.close()

    @property
    def enlarged(self) -> bool:
        """True while the enlarged view is open."""
        return self._modal is not None

    def close(self) -> None:
        self._modal = self._modal_html = None
