"""End to end in headless Chromium, for the lecture hall: the equations are readable (in the
panel as wide as the panel, enlarged at their own size), a guided lesson steps through in the
browser, and an export arrives as a browser download.

One explorer and one page for the module (a page load under software WebGL costs seconds).
Skipped, with the reason, when Playwright for Python or ``/usr/bin/chromium`` is missing.
"""

from __future__ import annotations

import io
import math
import re
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import tomllib
from test_e2e_browser import CHROMIUM, CHROMIUM_ARGS, T_LOAD, T_STEP, _parse_quantity, decode_png, sync_api

from patchviz import api
from patchviz.app.equations_panel import ENLARGE_LABEL
from patchviz.app.server import ExplorerServer
from patchviz.equations import FONT_PX
from patchviz.export.common import export_stem
from patchviz.lessons import list_lessons, load_lesson
from patchviz.scenario import load_scenario
from patchviz.viz.scene import (
    CameraFrame,
    build_patch_scene,
    build_static_scene,
    framing_items,
    label_size_px,
    project_px,
)

LESSON = "ch3_adhesion_sliding_spin"


def _wait(cond, timeout: float = T_STEP) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture(scope="module")
def home(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("home")


@pytest.fixture(scope="module")
def app(home):
    mp = pytest.MonkeyPatch()
    mp.setenv("PATCHVIZ_HOME", str(home))
    server = ExplorerServer(load_scenario("default").with_solve(grid=[40, 10]), port=0)
    yield server
    server.stop()
    mp.undo()


@pytest.fixture(scope="module")
def tab(app):
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 720}, accept_downloads=True)
        page.goto(f"http://127.0.0.1:{app.port}/", timeout=T_LOAD * 1000)
        page.wait_for_selector("[role=slider]", timeout=T_LOAD * 1000)
        assert _wait(lambda: len(app.sessions) == 1)
        session = next(iter(app.sessions.values()))
        assert _wait(lambda: session.renders >= 1) and session.worker.wait_idle(T_STEP)
        close = page.locator(".mantine-Notification-root button")  # the software-WebGL toast
        if close.count():
            close.first.click()
        yield page, session
        browser.close()


def _labels_in_canvas(page, session) -> list[str]:
    """The labels of the tab's scene whose text box, seen by the browser's camera, runs out of
    the 3-D view (the canvas between the docked panels)."""
    box = page.locator('canvas[data-engine^="three.js"]').bounding_box()
    cam = session.client.camera
    frame = CameraFrame(tuple(cam.position), tuple(cam.look_at), float(cam.fov), box["width"],
                        box["height"], 0.0)  # fmt: skip
    scn = session.scenario
    patch = build_patch_scene(session.last_result, session.display, scenario=scn)
    _, labels = framing_items(patch, build_static_scene(scn.tyre, session.display))
    out = []
    for lb, (x, y) in zip(labels, project_px(frame, np.array([lb.position for lb in labels]))):
        w, h = label_size_px(lb.text, box["height"])
        if not (0 <= x and x + w <= box["width"] and 0 <= y and y + h <= box["height"]):
            out.append(f"{lb.text!r} at ({x:.0f}, {y:.0f}) + ({w:.0f}, {h:.0f}) in {box}")
    return out


def test_the_camera_frames_the_patch_and_its_labels_between_the_panels(tab):
    """The first frame fits the camera to the 3-D view the browser reports; a new window size
    frames it again (the user has not moved the camera)."""
    page, session = tab
    assert _wait(lambda: session.framer.last_frame is not None)
    box = page.locator('canvas[data-engine^="three.js"]').bounding_box()
    assert box["x"] > 300 and box["x"] + box["width"] < 1280 - 300, box  # between the panels
    f = session.framer.last_frame
    assert f.width_px / f.height_px == pytest.approx(box["width"] / box["height"], rel=0.02)
    assert _wait(lambda: not _labels_in_canvas(page, session)), _labels_in_canvas(page, session)
    n = session.framer.framings
    page.set_viewport_size({"width": 1400, "height": 900})
    assert _wait(lambda: session.framer.framings > n)
    box = page.locator('canvas[data-engine^="three.js"]').bounding_box()
    f = session.framer.last_frame
    assert f.width_px / f.height_px == pytest.approx(box["width"] / box["height"], rel=0.02)
    assert _wait(lambda: not _labels_in_canvas(page, session)), _labels_in_canvas(page, session)


# (data-eq, natural width, shown width) of the equation images under ``root``
_IMAGES_JS = (
    "els => els.filter(e => e.offsetParent !== null).map(e => [e.dataset.eq, e.naturalWidth,"
    " e.getBoundingClientRect().width, e.parentElement.getBoundingClientRect().width])"
)


@pytest.mark.parametrize(("width", "height"), [(1280, 720), (1400, 900)])
def test_equations_fill_the_panel_and_enlarge_to_their_own_size(tab, width, height):
    """Text height = the rendered font (22 px) × shown width / image width: in the panel each
    image is as wide as the panel (more than 1.5 times the 240 px of a markdown image); enlarged
    every image is at its own size (22 px text) where the window is wide enough."""
    page, session = tab
    page.set_viewport_size({"width": width, "height": height})
    page.get_by_role("tab", name="Equations").click()
    assert _wait(lambda: len(page.eval_on_selector_all("img[data-eq]", _IMAGES_JS)) >= 3)
    shown = page.eval_on_selector_all("img[data-eq]", _IMAGES_JS)
    for name, natural, w, box in shown:
        assert natural > 0 and w == pytest.approx(min(natural, box), abs=1.5), (name, natural, w, box)
        assert w > 360, f"{name}: shown {w:.0f} px wide in the panel"
    assert min(FONT_PX * w / n for _, n, w, _ in shown) > 10.5  # px of text (was ~7 at 240 px)

    page.get_by_role("button", name=ENLARGE_LABEL).click()
    assert _wait(lambda: session.equations.enlarged)
    modal = ".mantine-Modal-content img[data-eq]"
    assert _wait(lambda: len(page.eval_on_selector_all(modal, _IMAGES_JS)) == len(shown))
    big = page.eval_on_selector_all(modal, _IMAGES_JS)
    assert [b[0] for b in big] == [s[0] for s in shown]
    for name, natural, w, box in big:
        assert w == pytest.approx(min(natural, box), abs=1.5), (name, natural, w, box)
        assert FONT_PX * w / natural > 0.95 * FONT_PX, f"{name}: {w:.0f} of {natural} px when enlarged"
    # the picture: dark text in the enlarged image (a screenshot of the first image)
    img = decode_png(page.locator(modal).first.screenshot())
    dark = (img[..., :3].astype(int).max(axis=-1) < 90).mean()
    assert 0.005 < dark < 0.4, dark
    page.get_by_role("button", name="Close").click()
    assert _wait(lambda: not session.equations.enlarged)
    assert _wait(lambda: page.locator(".mantine-Modal-content").count() == 0)
    page.get_by_role("tab", name="Explore").click()


def _lesson_text(page) -> str:
    box = page.locator("p", has_text=re.compile(r"^Step \d+ of \d+"))
    return box.first.inner_text() if box.count() else ""


def _readout_is_the_steps(page, session, step) -> None:
    """The tab shows the step's slips, and its Fy readout is the step's Fy solved here."""
    scn = step.scenario.with_solve(grid=list(session.scenario.solve.grid))
    want = float(api.solve(scn).Fy)
    assert _wait(lambda: session.scenario.slip == step.scenario.slip)
    assert session.worker.wait_idle(T_STEP)
    fy = page.locator('td:text-is("Fy") + td')
    ok = _wait(lambda: math.isclose(_parse_quantity(fy.inner_text()), want, rel_tol=2e-3))
    assert ok, (step.title, fy.inner_text(), want)


def test_a_lesson_steps_through_in_the_browser(tab):
    """Pick a lesson, then Next: the step counter, the explanation and the readout follow, and
    the readout is the solution of the step's state (solved here on its own)."""
    page, session = tab
    page.set_viewport_size({"width": 1400, "height": 900})
    page.get_by_role("tab", name="Plots").click()
    title = dict(list_lessons())[LESSON]
    lesson = load_lesson(LESSON)
    page.locator('input[aria-label="Lesson"]').click()  # opens the select
    page.get_by_role("option", name=title).click()
    assert _wait(lambda: session.lessons.n == 1)
    assert _wait(lambda: f"Step 1 of {len(lesson)}" in _lesson_text(page))
    text1 = page.locator("p", has_text=lesson.step(1).explanation[:40]).count()
    assert text1 == 1
    _readout_is_the_steps(page, session, lesson.step(1))
    page.get_by_role("button", name="Next step ▶").click()
    assert _wait(lambda: session.lessons.n == 2)
    assert _wait(lambda: f"Step 2 of {len(lesson)}" in _lesson_text(page))
    assert page.locator("p", has_text=lesson.step(2).explanation[:40]).count() == 1
    assert page.locator("p", has_text=lesson.step(1).explanation[:40]).count() == 0
    _readout_is_the_steps(page, session, lesson.step(2))
    sigma_y = page.get_by_role("slider", name="σy lateral (-)")
    want = lesson.step(2).scenario.slip.sigma_y
    assert float(sigma_y.get_attribute("aria-valuenow")) == pytest.approx(want)
    page.get_by_role("button", name="◀ Previous step").click()
    assert _wait(lambda: f"Step 1 of {len(lesson)}" in _lesson_text(page))


def test_an_export_arrives_as_a_download(tab, home):
    """The Export button: the browser receives the zip under its full name, and the zip opens
    and holds the files of the ticked items."""
    page, session = tab
    panel = session.export
    for key in ("plots", "glb"):  # the view, the scenario and the data: a quick export
        panel.h[key].value = False
    panel.h["width"].value, panel.h["height"].value = 480, 300
    page.get_by_role("tab", name="Export").click()
    with page.expect_download(timeout=90_000) as info:
        page.get_by_role("button", name="Export", exact=True).click()
    download = info.value
    assert panel.last_error is None, panel.last_error
    stem = export_stem(session.scenario.title).rsplit("_", 1)[0]  # without the time stamp
    want_name = panel.last_path.name
    assert re.fullmatch(re.escape(stem) + r"_\d{8}-\d{6}\.zip", want_name), want_name
    assert download.suggested_filename == want_name
    data = Path(download.path()).read_bytes()
    assert data == panel.last_zip
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        assert z.testzip() is None
        names = set(z.namelist())
        assert {"view.png", "scenario.toml", "scenario.json", "result.json", "data/fields.csv"} <= names
        assert not any(n.endswith((".glb", ".svg")) for n in names), names
        assert decode_png(z.read("view.png")).shape[:2] == (300, 480)
        assert load_scenario(tomllib.loads(z.read("scenario.toml").decode())).slip == session.scenario.slip
    assert (home / "exports" / want_name).read_bytes() == data
    page.get_by_role("tab", name="Explore").click()
