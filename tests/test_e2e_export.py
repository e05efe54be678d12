"""End to end in headless Chromium: the Export tab renders the 3-D view as this browser sees it
(``client.get_render``, software WebGL) into the zip, at the size asked for.

Skipped, with the reason, when Playwright for Python or ``/usr/bin/chromium`` is missing.
"""

from __future__ import annotations

import io
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from test_e2e_browser import CHROMIUM, CHROMIUM_ARGS, T_LOAD, T_STEP, VIEWPORT, _view_stats, decode_png

if not CHROMIUM.exists():
    pytest.skip(f"{CHROMIUM} not found (apt-get install chromium)", allow_module_level=True)
sync_api = pytest.importorskip(
    "playwright.sync_api", reason="Playwright for Python is not installed (pip install playwright)"
)

from patchviz.app.server import ExplorerServer  # noqa: E402  (after the skips)
from patchviz.scenario import load_scenario  # noqa: E402

W, H = 640, 400


def _wait(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def test_export_renders_the_clients_view(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    app = ExplorerServer(load_scenario("default").with_solve(grid=[40, 10]), host="127.0.0.1", port=0)
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport=VIEWPORT)
                page.goto(f"http://127.0.0.1:{app.port}/", timeout=T_LOAD * 1000)
                page.wait_for_selector("[role=slider]", timeout=T_LOAD * 1000)
                _wait(lambda: len(app.sessions) == 1, T_STEP, "the browser's session")
                session = next(iter(app.sessions.values()))
                assert session.worker.wait_idle(T_STEP)
                panel = session.export
                # only the view and the scenario, at W x H (set through the GUI handles)
                for key in ("plots", "glb", "csv"):
                    panel.h[key].value = False
                panel.h["width"].value, panel.h["height"].value = W, H
                page.get_by_role("tab", name="Export").click()
                page.get_by_role("button", name="Export").click()
                _wait(lambda: panel.last_zip is not None and not panel.busy, 60.0, "the export")
                assert panel.last_error is None, panel.last_error
                z = zipfile.ZipFile(io.BytesIO(panel.last_zip))
                manifest = z.read("manifest.json").decode()
                assert "drawn with matplotlib" not in manifest, manifest  # the browser rendered it
                img = decode_png(z.read("view.png"))
                assert img.shape[:2] == (H, W)
                s = _view_stats(img)
                assert s["distinct"] > 200 and s["foreground"] > 0.02, s
                (tmp_path / "view.png").write_bytes(z.read("view.png"))
                assert s["blue"] > 0.002 and s["orange"] > 0.002, s  # adhesion and sliding regions
                assert np.ptp(img[..., :3].astype(int)) > 100
                assert panel.last_path.read_bytes() == panel.last_zip
                assert {"view.png", "scenario.toml", "scenario.json"} <= set(z.namelist())
            finally:
                browser.close()
    finally:
        app.stop()
