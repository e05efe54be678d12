"""The explorer's Lessons panel, headless: a lesson steps through (step n of m, previous/next at
the ends), each step makes its scenario the tab's state and its frame is drawn, the look-at hints
reach the scene (thicker edges, the surface quantity), the camera and the plot order."""

from __future__ import annotations

import pytest
from support.explorer import connect_session, control, explorer_app, settle

from patchviz.lessons import list_lessons, load_lesson
from patchviz.viz.scene import EDGE_THICKNESS, HIGHLIGHT_GAIN

TIMEOUT = 90.0
app = explorer_app


def _step_text(c) -> str:
    texts = (str(g.props.get("_markdown", "")) for g in c.gui_components())
    return next((t for t in texts if t.startswith("**Step")), "")


@pytest.mark.parametrize("name", [n for n, _ in list_lessons()])
def test_a_lesson_steps_through_and_sets_the_state(app, name):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        lesson = load_lesson(name)
        title = dict(list_lessons())[name]
        prev, nxt = control(c, "◀ Previous step"), control(c, "Next step ▶")
        assert nxt.props.get("disabled") is True  # no lesson yet
        c.set_gui_value(control(c, "Lesson").uuid, title)
        for n in range(1, len(lesson) + 1):
            step = lesson.step(n)
            assert c.wait_for(lambda n=n: session.lessons.n == n, TIMEOUT)
            assert c.wait_for(lambda: session.last_rendered_serial == session._serial, TIMEOUT)
            settle(c, session)
            assert session.scenario.tyre == step.scenario.tyre and session.scenario.slip == step.scenario.slip
            assert f"**Step {n} of {len(lesson)}" in _step_text(c)
            look = step.look
            if look is not None and look.quantity:
                assert session.display.quantity == look.quantity
            edges = [h[: -len("_edge")] for h in (look.highlight if look else ()) if h.endswith("_edge")]
            for kind in edges:
                node = c.scene_node(f"/patch/edges/{kind}")
                if node is not None:  # an edge the state has
                    assert node.props["thickness"] == pytest.approx(EDGE_THICKNESS * HIGHLIGHT_GAIN)
            if look is not None and look.plots:
                first = next((k for k in look.plots if k in session._plots), None)
                if first is not None:  # a steady plot: first in the plot panel
                    assert session._plot_order[0] == first
            assert control(c, "◀ Previous step").props.get("disabled") is (n == 1)
            assert control(c, "Next step ▶").props.get("disabled") is (n == len(lesson))
            if n < len(lesson):
                c.click_button(nxt.uuid)
        c.click_button(prev.uuid)
        assert c.wait_for(lambda: session.lessons.n == len(lesson) - 1, TIMEOUT)
    finally:
        c.close()
