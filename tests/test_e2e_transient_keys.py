"""End to end in headless Chromium: the transient mode's keyboard (space plays and pauses, the
arrow keys step), through viser's command hotkeys."""

from __future__ import annotations

import time

import pytest
from test_e2e_browser import CHROMIUM, CHROMIUM_ARGS, sync_api  # noqa: F401 - skips as that module does

from patchviz.app.server import ExplorerServer


def _wait(pred, timeout=30.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_space_plays_and_arrows_step_in_transient_mode():
    app = ExplorerServer(port=0)
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1280, "height": 900})
                page.goto(f"http://127.0.0.1:{app.port}")
                page.wait_for_selector("[role=slider]", timeout=60_000)
                assert _wait(lambda: len(app.sessions) == 1)
                s = next(iter(app.sessions.values()))
                assert s.worker.wait_idle(30)
                page.get_by_text("Transient", exact=True).click()
                page.get_by_text("Transient mode", exact=True).click()
                assert _wait(lambda: s.last_run is not None)
                assert s.worker.wait_idle(30)
                page.mouse.click(300, 450)  # focus the 3D view, not a control
                s_bar = s.transient.h["s_bar"]
                page.keyboard.press("ArrowRight")
                assert _wait(lambda: s_bar.value > 0.0, 10)
                step = s_bar.value
                page.keyboard.press("ArrowLeft")
                assert _wait(lambda: s_bar.value < step, 10)
                page.keyboard.press("Space")
                assert _wait(lambda: s_bar.value > 0.1, 15)
                page.keyboard.press("Space")
                assert _wait(lambda: not s.transient._playing, 5)
                held = s_bar.value
                time.sleep(0.5)
                assert s_bar.value == pytest.approx(held)
            finally:
                browser.close()
    finally:
        app.stop()
