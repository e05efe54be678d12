"""End to end in headless Chromium: a lecturer who leads, in two browser contexts (two browsers
as far as cookies go). The lecturer opens the lecturer's address (the token leaves the address
bar), a student first the bare address under a join code (a refusal page at once), then the
students' address; the student's tab follows the lecturer's σy, explores on its own when the
student moves a slider, and rejoins with one click.

Skipped, with the reason, when Playwright for Python or ``/usr/bin/chromium`` is missing.
"""

from __future__ import annotations

import math
import time

import pytest
from test_e2e_browser import CHROMIUM, CHROMIUM_ARGS, sync_api  # noqa: F401 - skips as that module does

from patchviz.app.follow import ClassAccess, new_token
from patchviz.app.server import ExplorerServer

SIGMA_Y_LABEL = "σy lateral (-)"
T_LOAD = 120_000  # ms, page load under software WebGL (a busy machine)
T_STEP = 15.0  # s


def _wait(pred, timeout: float = T_STEP) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.05)
    return bool(pred())


def _set_sigma_y(page, value: float) -> None:
    """Type σy into its number box (the way test_e2e_browser moves a slider)."""
    label = page.locator("label", has_text=SIGMA_Y_LABEL)
    row = page.locator(f'[id="{label.get_attribute("for")}"]').locator("xpath=..")
    number = row.locator("input.mantine-NumberInput-input")
    number.fill(f"{value:g}")
    number.press("Enter")


def _sigma_y_shown(page) -> float:
    label = page.locator("label", has_text=SIGMA_Y_LABEL)
    row = page.locator(f'[id="{label.get_attribute("for")}"]').locator("xpath=..")
    return float(row.locator("[role=slider]").get_attribute("aria-valuenow"))


def test_a_student_tab_follows_explores_and_rejoins_the_lecturer(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    token, code = new_token(), "room-7"
    app = ExplorerServer(port=0, access=ClassAccess(token, code))
    base = f"http://127.0.0.1:{app.port}"
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                lecturer = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
                student = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()

                # refused at once with a page that says why
                t0 = time.perf_counter()
                r = student.goto(f"{base}/", timeout=T_LOAD)
                assert r.status == 403 and time.perf_counter() - t0 < 5.0
                assert "This class needs a join code" in student.content()

                lecturer.goto(f"{base}/?lead={token}", timeout=T_LOAD)
                assert token not in lecturer.url  # redirected to / with the token in a cookie
                lecturer.wait_for_selector("[role=slider]", timeout=T_LOAD)
                assert _wait(lambda: any(pl.lead for pl in app.follow_panels.values()), 30.0)
                lecturer.get_by_text("You lead the class").wait_for(timeout=T_LOAD)

                student.goto(f"{base}/?code={code}", timeout=T_LOAD)
                assert code not in student.url
                student.wait_for_selector("[role=slider]", timeout=T_LOAD)
                assert _wait(lambda: len(app.follow_panels) == 2, 30.0)
                lead = next(pl for pl in app.follow_panels.values() if pl.lead)
                follower = next(pl for pl in app.follow_panels.values() if not pl.lead)
                student.get_by_text("Following the lecturer").wait_for(timeout=T_LOAD)
                assert student.get_by_text("Lead the class").count() == 0  # no lead control

                # the lecturer moves σy: the student's tab shows it
                _set_sigma_y(lecturer, 0.2)
                assert _wait(lambda: math.isclose(follower.session.scenario.slip.sigma_y, 0.2))
                assert _wait(lambda: _sigma_y_shown(student) == pytest.approx(0.2))

                # the student moves σy: exploring on its own; the lecturer keeps its state
                _set_sigma_y(student, 0.05)
                student.get_by_text("Exploring on your own").wait_for(timeout=T_STEP * 1000)
                assert _wait(lambda: math.isclose(follower.session.scenario.slip.sigma_y, 0.05))
                time.sleep(0.5)
                assert lead.session.scenario.slip.sigma_y == pytest.approx(0.2)
                _set_sigma_y(lecturer, 0.25)
                assert _wait(lambda: math.isclose(lead.session.scenario.slip.sigma_y, 0.25))
                time.sleep(0.5)
                assert follower.session.scenario.slip.sigma_y == pytest.approx(0.05)

                # rejoin: the lecturer's state at once
                student.get_by_role("button", name="Rejoin the lecturer").click()
                student.get_by_text("Following the lecturer").wait_for(timeout=T_STEP * 1000)
                assert _wait(lambda: _sigma_y_shown(student) == pytest.approx(0.25))
                assert follower.session.scenario == lead.session.scenario
            finally:
                browser.close()
    finally:
        app.stop()
