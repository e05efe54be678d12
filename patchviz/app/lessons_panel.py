"""The Lessons tab of one explorer client: a guided lesson beside the 3-D view.

A lesson (:mod:`patchviz.lessons`, files in ``presets/lessons/``) is an ordered list of steps;
each step is a scenario (a preset plus changed keys), a title, an explanation, a question for the
students and what to look at. The panel picks a lesson, steps through it (previous / next,
"step n of m") and applies each step to the tab: its scenario (through the session's one
:meth:`~patchviz.app.session.ClientSession.set_state`, so every control shows it), the surface
quantity, the highlighted edges (drawn thicker), the camera framing, the plots the step is
about (moved to the top of the plot panel) and, for a transient, the timeline's s̄.
"""

from __future__ import annotations

import html
import logging
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import viser

from ..lessons import list_lessons, load_lesson
from ..viz.scene import HIGHLIGHT_EDGES

if TYPE_CHECKING:
    from .session import ClientSession

log = logging.getLogger(__name__)

NO_LESSON = "(no lesson)"
# regions of the hints -> the display option that shows them
REGION_SHOWS = {
    "domain_P1": "show_domains", "domain_P2": "show_domains", "domain_P3": "show_domains",
    "trajectories": "show_trajectories", "camber_centre": "show_trajectories",
    "bristles": "show_bristles", "force": "show_vectors", "moment": "show_vectors", "wheel": "show_wheel",
}  # fmt: skip


class LessonPanel:
    """GUI and state of the guided lessons of one client."""

    def __init__(self, session: ClientSession, container: Any):
        self.session = session
        gui = session.client.gui
        self.lessons = dict(list_lessons())  # name -> title
        self._by_title = {t: n for n, t in self.lessons.items()}
        self.lesson: Any = None
        self.n = 0
        self.h: dict[str, Any] = {}
        with container:
            self.h["lesson"] = gui.add_dropdown(
                "Lesson", (NO_LESSON, *self.lessons.values()), initial_value=NO_LESSON
            )
            # shown once a lesson is picked (a closed lesson box takes one line)
            self.h["prev"] = gui.add_button("◀ Previous step", disabled=True, visible=False)
            self.h["next"] = gui.add_button("Next step ▶", disabled=True, visible=False)
            self.text = gui.add_markdown("", visible=False)
        self.h["lesson"].on_update(self._picked)
        self.h["prev"].on_click(lambda _e: self.go(self.n - 1))
        self.h["next"].on_click(lambda _e: self.go(self.n + 1))

    # ------------------------------------------------------------------ events
    def _picked(self, event: viser.GuiEvent) -> None:
        s = self.session
        if s.in_sync or s.closed:
            return
        title = self.h["lesson"].value
        if title == NO_LESSON:
            self.lesson, self.n = None, 0
            self._update_buttons()
            return
        try:
            self.lesson = load_lesson(self._by_title[title])
        except (ValueError, OSError, KeyError) as exc:
            s.notify_error("Lesson not loaded", exc)
            return
        self.go(1)

    def go(self, n: int) -> None:
        """Show step ``n`` (1-based) of the current lesson."""
        s = self.session
        if self.lesson is None or not 1 <= n <= len(self.lesson):
            return
        step = self.lesson.step(n)
        look = step.look
        with s.lock:
            state = s.state.with_scenario(step.scenario)
            disp = state.display
            if look is not None:
                changes: dict[str, Any] = {}
                if look.quantity:
                    changes["quantity"] = look.quantity
                edges = tuple(h[: -len("_edge")] for h in look.highlight if h.endswith("_edge"))
                changes["highlight"] = tuple(e for e in edges if e in HIGHLIGHT_EDGES)
                if edges:
                    changes["show_edges"] = True
                for region in look.highlight:
                    if region in REGION_SHOWS:
                        changes[REGION_SHOWS[region]] = True
                disp = replace(disp, **changes)
            s.set_state(replace(state, display=disp))
            s.transient.sync_from(step.scenario)
            if look is not None and look.s_bar is not None and s.transient.on:
                s.transient.set_s_bar(float(look.s_bar))
            s.plot_priority = tuple(look.plots) if look is not None else ()
            self._frame(look.camera if look is not None else None)
            self.n = n
            s.submit(False)
        self._update_buttons()
        self.text.content = self._step_md(step)

    def _frame(self, camera: str | None) -> None:
        """Frame the step's view (one of :data:`patchviz.lessons.CAMERA_VIEWS`, checked when the
        lesson was read): the camera is fitted to the patch and its labels with the step's first
        frame."""
        if camera is not None:
            self.session.frame_view(camera)

    def _update_buttons(self) -> None:
        m = len(self.lesson) if self.lesson is not None else 0
        on = self.lesson is not None
        for w in (self.h["prev"], self.h["next"], self.text):
            if w.visible != on:
                w.visible = on
        self.h["prev"].disabled = not (self.lesson is not None and self.n > 1)
        self.h["next"].disabled = not (self.lesson is not None and self.n < m)

    def _step_md(self, step: Any) -> str:
        m = len(self.lesson)
        e = html.escape
        parts = [f"**Step {self.n} of {m}: {e(step.title)}**", e(step.explanation)]
        if step.question:
            parts.append(f"**Question:** {e(step.question)}")
        look = step.look
        if look is not None and (look.highlight or look.plots):
            what = [h.replace("_", " ") for h in look.highlight] + [p.replace("_", " ") for p in look.plots]
            parts.append("*Look at:* " + ", ".join(what))
        return "\n\n".join(parts)

    def close(self) -> None:
        self.lesson = None
