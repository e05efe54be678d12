"""Input from the browser is never lost while the code sets controls on another thread.

viser runs the callbacks of browser input on a thread pool, and calls a control's callbacks at
once, in the setting thread, when the code sets its value. The session tells the two apart per
thread, and a state shown on the controls never overwrites a control the student changed after
that state was read."""

from __future__ import annotations

import threading
import time

import pytest
from support.explorer import connect_session, control, explorer_app, settle

TIMEOUT = 60.0
EXACT = "exact (Ch. 5)"

app = explorer_app  # the fixture of support.explorer


def test_input_while_another_thread_sets_controls_is_applied(app):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        held = threading.Event()
        release = threading.Event()

        def other_thread() -> None:  # e.g. the transient timeline's play thread moving s̄
            with session.syncing():
                held.set()
                release.wait(10.0)

        t = threading.Thread(target=other_thread)
        t.start()
        assert held.wait(10.0)
        try:
            c.set_gui_value(control(c, "σy lateral (-)").uuid, 0.123)
            assert c.wait_for(lambda: session.scenario.slip.sigma_y == pytest.approx(0.123), timeout=TIMEOUT)
        finally:
            release.set()
            t.join(10.0)
        settle(c, session)
        assert float(session.last_result.sigma_y) == pytest.approx(0.123)
    finally:
        c.close()


def test_a_change_during_a_slow_resync_is_kept(app, monkeypatch):
    """Shape is changed (its callback re-sets every control from the new state, slowly here);
    Theory is changed while that runs: both end up in the state and on the controls."""
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        inside = threading.Event()
        original = session.widgets.update_visibility

        def slow(state) -> None:
            if session.in_sync and not inside.is_set():
                inside.set()
                time.sleep(0.5)  # the Theory update arrives now
            original(state)

        monkeypatch.setattr(session.widgets, "update_visibility", slow)
        c.set_gui_value(control(c, "Shape").uuid, "elliptical")
        assert inside.wait(TIMEOUT)
        c.set_gui_value(control(c, "Theory").uuid, EXACT)
        assert c.wait_for(
            lambda: session.scenario.tyre.shape == "elliptical" and session.scenario.solve.theory == "exact",
            timeout=TIMEOUT,
        )
        settle(c, session)
        assert session.h["theory"].value == EXACT and session.h["shape"].value == "elliptical"
        assert control(c, "Theory").value == EXACT  # the browser shows it too
        assert session.last_result.theory == "exact"
    finally:
        c.close()


def test_rapid_changes_of_several_controls_all_land(app):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        for shape, theory, inf in (("elliptical", EXACT, True), ("rectangular", "classic", False)) * 3:
            c.set_gui_value(control(c, "Shape").uuid, shape)
            c.set_gui_value(control(c, "μ = ∞ (vanishing sliding)").uuid, inf)
            c.set_gui_value(control(c, "Theory").uuid, theory)
            want_theory = "exact" if theory == EXACT else "classic"
            assert c.wait_for(
                lambda shape=shape, want=want_theory, inf=inf: (
                    session.scenario.tyre.shape == shape
                    and session.scenario.solve.theory == want
                    and (session.scenario.tyre.mu == float("inf")) == inf
                ),
                timeout=TIMEOUT,
            ), (session.scenario.tyre.shape, session.scenario.solve.theory, session.scenario.tyre.mu)
        settle(c, session)
    finally:
        c.close()
