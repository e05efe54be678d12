"""The explorer's layout for a lecture hall, in headless Chromium at a projector's 1280 x 720 and at
1400 x 900: the five key readouts, the σy, μ and Fz controls and at least one plot are on screen
without scrolling, and arrow keys on a focused slider move the slider but never the 3-D camera.

Skipped, with the reason, when Playwright for Python or ``/usr/bin/chromium`` is missing.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"]
T_LOAD = 30.0
KEY_READOUTS = ("Fx", "Fy", "Mz", "Ft/μFz", "adhesion")
KEY_CONTROLS = ("σy lateral (-)", "μ friction (-)", "Fz load (N)")

if not CHROMIUM.exists():
    pytest.skip(f"{CHROMIUM} not found (apt-get install chromium)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright for Python is not installed")

from patchviz.app.server import ExplorerServer  # noqa: E402


@pytest.fixture(scope="module")
def app():
    server = ExplorerServer(port=0)
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


def _wait(cond, timeout: float = 15.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return False


def _open(app, browser, width: int, height: int):
    before = set(app.sessions)
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(f"http://127.0.0.1:{app.port}/", timeout=T_LOAD * 1000)
    page.wait_for_selector("[role=slider]", timeout=T_LOAD * 1000)
    assert _wait(lambda: len(set(app.sessions) - before) == 1)
    (cid,) = set(app.sessions) - before
    session = app.sessions[cid]
    assert _wait(lambda: session.renders >= 1) and session.worker.wait_idle(15.0)
    page.wait_for_selector('td:text-is("Fy") + td', timeout=T_LOAD * 1000)
    return page, session


def _on_screen(page, locator, width: int, height: int) -> bool:
    box = locator.bounding_box()
    return (
        box is not None
        and box["x"] >= 0
        and box["y"] >= 0
        and box["x"] + box["width"] <= width + 1
        and (box["y"] + box["height"] <= height + 1)
    )


@pytest.fixture(scope="module")
def tab(app, browser):
    """One page of the explorer (its viewport resized per test: one page load for all)."""
    page, session = _open(app, browser, 1400, 900)
    yield page, session
    page.close()


@pytest.mark.parametrize(("width", "height"), [(1280, 720), (1400, 900)])
def test_key_readouts_controls_and_a_plot_fit_one_screen(tab, width, height):
    page, _ = tab
    page.set_viewport_size({"width": width, "height": height})
    time.sleep(1.0)  # the docked panels lay themselves out again
    for name in KEY_READOUTS:
        cell = page.locator(f'td:text-is("{name}") + td').first
        assert _on_screen(page, cell, width, height), f"readout {name} is off screen at {width}x{height}"
        assert cell.inner_text().strip(), name
    for label in KEY_CONTROLS:
        lab = page.locator("label", has_text=label).first
        assert _on_screen(page, lab, width, height), f"control {label!r} is off screen at {width}x{height}"
    plots = page.locator(".uplot")
    assert _wait(lambda: plots.count() > 0)
    assert any(_on_screen(page, plots.nth(i), width, height) for i in range(plots.count())), (
        f"no plot fully on screen at {width}x{height}"
    )


def test_arrow_keys_on_a_focused_slider_leave_the_camera(tab):
    page, session = tab
    page.set_viewport_size({"width": 1400, "height": 900})
    time.sleep(1.0)  # the browser's camera messages after the resize have arrived
    cam0 = tuple(round(v, 6) for v in session.client.camera.position)
    label = page.locator("label", has_text="σy lateral (-)")
    row = page.locator(f'[id="{label.get_attribute("for")}"]').locator("xpath=..")
    thumb = row.locator("[role=slider]")
    before = float(thumb.get_attribute("aria-valuenow"))
    thumb.focus()
    for _ in range(6):
        page.keyboard.down("ArrowRight")
        time.sleep(0.08)
        page.keyboard.up("ArrowRight")
    assert _wait(lambda: float(thumb.get_attribute("aria-valuenow")) > before)
    assert _wait(lambda: session.scenario.slip.sigma_y > before + 1e-9)
    time.sleep(1.0)
    cam1 = tuple(round(v, 6) for v in session.client.camera.position)
    assert cam1 == cam0, f"the camera moved: {cam0} -> {cam1}"


def test_every_slider_and_input_is_named(tab):
    """Slider handles and text inputs carry their control's label (aria-label), e.g. for a
    screen reader; "Name for saving" is linked to its input."""
    page, _ = tab
    assert _wait(lambda: page.locator("[role=slider]:not([aria-label])").count() == 0, 10.0)
    names = page.eval_on_selector_all("[role=slider]", "els => els.map(e => e.getAttribute('aria-label'))")
    assert names and all(n and n.strip() for n in names), names
    assert "σy lateral (-)" in names and "μ friction (-)" in names
    page.get_by_role("tab", name="Presets").click()
    assert _wait(lambda: page.locator('input[aria-label="Name for saving"]').count() == 1, 10.0)
    label = page.locator("label", has_text="Name for saving").first
    assert page.locator(f'[id="{label.get_attribute("for")}"]').evaluate("e => e.tagName") == "INPUT"
    page.get_by_role("tab", name="Explore").click()
