"""End to end in a real browser: the explorer in headless Chromium (Playwright, software WebGL).

One test: start an :class:`ExplorerServer` on a free port, load the page, check that the 3D view
shows the contact patch (a page screenshot of the three.js ``<canvas>``, decoded by the small PNG
decoder below), change σy through the GUI and check that the readout, the server session and the
picture all follow.

The slider is moved by typing into its number box, not with focus + ArrowRight: viser 1.1.1's
keyboard camera controls (``CameraControls.tsx``) listen on ``document`` and ignore only
``INPUT``/``TEXTAREA``/``SELECT`` targets, so arrow keys on a focused slider thumb (a ``div``) also
orbit the camera, and the "picture changed" check would then mostly measure the camera.

Skipped, with the reason, when Playwright for Python or ``/usr/bin/chromium`` is missing.
"""

from __future__ import annotations

import math
import re
import struct
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]  # Never --disable-software-rasterizer: it breaks software WebGL (SwiftShader).
VIEWPORT = {"width": 1280, "height": 800}
SIGMA_Y_LABEL = "σy lateral (-)"
SIGMA_Y_NEW = 0.15  # from the default 0.1; below σcr = 0.3, so Fy grows and the adhesion zone shrinks
T_LOAD = 30.0  # s, page load (the viser client bundle under software WebGL takes ~5 s here)
T_STEP = 15.0  # s, any other single wait

if not CHROMIUM.exists():
    pytest.skip(f"{CHROMIUM} not found (apt-get install chromium)", allow_module_level=True)
sync_api = pytest.importorskip(
    "playwright.sync_api", reason="Playwright for Python is not installed (pip install playwright)"
)

from patchviz.app.server import ExplorerServer  # noqa: E402  (after the skips)


# ---------------------------------------------------------------------------------------- PNG
def decode_png(data: bytes) -> np.ndarray:
    """Pixels of a non-interlaced 8-bit RGB or RGBA PNG (what Chromium's screenshots are) as an
    (H, W, 3|4) uint8 array. Implements the five scanline filters of the PNG spec (Sect. 9)."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    pos, idat, ihdr = 8, [], None
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + length]
        pos += 12 + length  # length, type, body, CRC
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if ihdr is None:
        raise ValueError("PNG without IHDR")
    width, height, depth, colour_type, _, _, interlace = ihdr
    if depth != 8 or colour_type not in (2, 6) or interlace != 0:
        raise ValueError(f"unsupported PNG (depth {depth}, colour type {colour_type}, interlace {interlace})")
    bpp = 3 if colour_type == 2 else 4
    stride = width * bpp
    raw = zlib.decompress(b"".join(idat))
    if len(raw) != height * (stride + 1):
        raise ValueError(f"PNG data is {len(raw)} bytes, expected {height * (stride + 1)}")
    out = np.empty((height, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.uint8)
    for r in range(height):
        start = r * (stride + 1)
        kind = raw[start]
        cur = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=start + 1)
        if kind == 0:  # None
            line = cur.copy()
        elif kind == 1:  # Sub: running sum per channel, mod 256
            line = (np.cumsum(cur.reshape(width, bpp), axis=0, dtype=np.uint32) & 0xFF).astype(np.uint8)
            line = line.ravel()
        elif kind == 2:  # Up
            line = cur + prev  # uint8 arithmetic wraps mod 256
        elif kind in (3, 4):  # Average, Paeth: sequential along the row
            buf, up = bytearray(cur.tobytes()), prev.tobytes()
            for i in range(stride):
                left = buf[i - bpp] if i >= bpp else 0
                if kind == 3:
                    buf[i] = (buf[i] + ((left + up[i]) >> 1)) & 0xFF
                    continue
                above, corner = up[i], (up[i - bpp] if i >= bpp else 0)
                p = left + above - corner
                pa, pb, pc = abs(p - left), abs(p - above), abs(p - corner)
                pred = left if pa <= pb and pa <= pc else (above if pb <= pc else corner)
                buf[i] = (buf[i] + pred) & 0xFF
            line = np.frombuffer(bytes(buf), dtype=np.uint8)
        else:
            raise ValueError(f"row {r}: unknown PNG filter type {kind}")
        out[r] = line
        prev = out[r]
    return out.reshape(height, width, bpp)


def test_decode_png_filters() -> None:
    """The decoder against a PNG built here with every filter type (checked by construction)."""
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, size=(5, 7, 3), dtype=np.uint8)
    bpp, stride = 3, 7 * 3
    rows, prev = [], np.zeros(stride, dtype=np.int64)
    for r, kind in enumerate((0, 1, 2, 3, 4)):
        x = img[r].ravel().astype(np.int64)
        left = np.concatenate([np.zeros(bpp, np.int64), x[:-bpp]])
        corner = np.concatenate([np.zeros(bpp, np.int64), prev[:-bpp]])
        if kind == 0:
            f = x
        elif kind == 1:
            f = x - left
        elif kind == 2:
            f = x - prev
        elif kind == 3:
            f = x - (left + prev) // 2
        else:
            p = left + prev - corner
            pa, pb, pc = np.abs(p - left), np.abs(p - prev), np.abs(p - corner)
            f = x - np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, prev, corner))
        rows.append(bytes([kind]) + (f % 256).astype(np.uint8).tobytes())
        prev = x

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", 7, 5, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(b"".join(rows)))
        + chunk(b"IEND", b"")
    )
    np.testing.assert_array_equal(decode_png(png), img)


# ---------------------------------------------------------------------------------------- helpers
def _wait(predicate, timeout: float, what: str, poll: float = 0.05) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll)


def _stable_screenshot(locator, timeout: float = T_STEP, pause: float = 0.4) -> bytes:
    """A screenshot of ``locator`` once two consecutive ones, ``pause`` s apart, are identical
    (software WebGL draws a few frames a second and may change its pixel ratio early on)."""
    deadline = time.monotonic() + timeout
    last = locator.screenshot()
    while True:
        time.sleep(pause)
        shot = locator.screenshot()
        if shot == last:
            return shot
        if time.monotonic() > deadline:
            raise AssertionError(f"the 3D view did not settle within {timeout} s")
        last = shot


def _parse_quantity(text: str) -> float:
    """'2111 N' / '-22.22 N·m' / '−1.5e+04 N' -> float."""
    m = re.match(r"\s*([-−+]?[0-9.]+(?:e[-+]?[0-9]+)?)", text)
    assert m, f"no number in readout text {text!r}"
    return float(m.group(1).replace("−", "-"))


def _view_stats(img: np.ndarray) -> dict[str, float]:
    """Colour statistics of an RGB(A) view: distinct colours, the share of pixels that differ
    from the most common (background) colour, and the shares of bluish (adhesion) and orange
    (sliding) pixels of the default colour maps."""
    rgb = img[..., :3].astype(np.int32)
    packed = (rgb[..., 0] << 16 | rgb[..., 1] << 8 | rgb[..., 2]).ravel()
    values, counts = np.unique(packed, return_counts=True)
    bg = values[np.argmax(counts)]
    bg_rgb = np.array([(bg >> 16) & 0xFF, (bg >> 8) & 0xFF, bg & 0xFF])
    far = np.abs(rgb - bg_rgb).max(axis=-1) > 24
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return {
        "distinct": float(values.size),
        "foreground": float(far.mean()),
        "blue": float(((b > r + 40) & (b > g + 10)).mean()),
        "orange": float(((r > b + 60) & (r > g + 20)).mean()),
    }


# ---------------------------------------------------------------------------------------- the test
def test_explorer_in_headless_chromium(tmp_path: Path) -> None:
    app = ExplorerServer(scenario=None, host="127.0.0.1", port=0)
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport=VIEWPORT)
                errors: list[str] = []
                page.on("pageerror", lambda exc: errors.append(str(exc)))
                page.goto(f"http://127.0.0.1:{app.port}/", timeout=T_LOAD * 1000)
                page.wait_for_selector("[role=slider]", timeout=T_LOAD * 1000)

                # The server has a session for this tab and has rendered it at full resolution.
                _wait(lambda: len(app.sessions) == 1, T_STEP, "the browser's session")
                session = next(iter(app.sessions.values()))
                _wait(lambda: session.renders >= 1, T_STEP, "the first render")
                assert session.worker.wait_idle(T_STEP), "the first full-resolution render did not finish"
                fy0 = float(session.last_result.Fy)
                serial0 = session.last_rendered_serial

                # Readout, as the page shows it.
                fy_cell = page.locator('td:text-is("Fy") + td')
                page.wait_for_function(
                    "el => el.innerText.trim().endsWith('N')",
                    arg=fy_cell.element_handle(),
                    timeout=T_STEP * 1000,
                )
                fy_text0 = fy_cell.inner_text().strip()
                assert math.isclose(_parse_quantity(fy_text0), fy0, rel_tol=1e-3), (fy_text0, fy0)

                # Dismiss the "Software WebGL rendering detected" toast, which covers the view.
                toast_close = page.locator(".mantine-Notification-root button")
                if toast_close.count():
                    toast_close.first.click()
                    page.wait_for_selector(
                        ".mantine-Notification-root", state="detached", timeout=T_STEP * 1000
                    )

                canvas = page.locator('canvas[data-engine^="three.js"]')
                assert canvas.count() == 1, f"{canvas.count()} three.js canvases"
                # The GUI panel floats over the right of the canvas: judge only the view left of it.
                box = canvas.bounding_box()
                panel_x = fy_cell.locator("xpath=ancestor::table").bounding_box()["x"]
                view_w = int(round(min(box["width"], panel_x - box["x"] - 16)))
                assert view_w > 0.4 * box["width"], (box, panel_x)

                before = _stable_screenshot(canvas)
                (tmp_path / "canvas_before.png").write_bytes(before)
                img0 = decode_png(before)
                view0 = img0[:, :view_w]
                s0 = _view_stats(view0)
                assert s0["distinct"] > 200, f"3D view looks blank: {s0}"
                assert s0["foreground"] > 0.02, f"3D view is mostly background: {s0}"  # ~0.065 here
                assert s0["blue"] > 0.005 and s0["orange"] > 0.005, f"adhesion/sliding colours missing: {s0}"

                # Move σy through its number box (see the module docstring for why not the arrow keys).
                camera0 = tuple(session.client.camera.position)
                label = page.locator("label", has_text=SIGMA_Y_LABEL)
                assert label.count() == 1, f"{label.count()} labels {SIGMA_Y_LABEL!r}"
                row = page.locator(f'[id="{label.get_attribute("for")}"]').locator("xpath=..")
                thumb = row.locator("[role=slider]")
                number = row.locator("input.mantine-NumberInput-input")
                assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(0.1)
                number.fill(f"{SIGMA_Y_NEW:g}")
                number.press("Enter")

                _wait(
                    lambda: math.isclose(session.scenario.slip.sigma_y, SIGMA_Y_NEW, abs_tol=1e-9),
                    T_STEP,
                    "the server to receive σy",
                )
                _wait(lambda: session.last_rendered_serial > serial0, T_STEP, "a render of the new σy")
                assert session.worker.wait_idle(T_STEP), "the full-resolution render did not finish"
                fy1 = float(session.last_result.Fy)
                assert fy1 > fy0 * 1.05, f"server Fy did not grow with σy: {fy0} -> {fy1}"
                assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(SIGMA_Y_NEW)

                page.wait_for_function(
                    "([el, old]) => el.innerText.trim() !== old",
                    arg=[fy_cell.element_handle(), fy_text0],
                    timeout=T_STEP * 1000,
                )
                fy_text1 = fy_cell.inner_text().strip()
                assert math.isclose(_parse_quantity(fy_text1), fy1, rel_tol=1e-3), (fy_text1, fy1)

                after = _stable_screenshot(canvas)
                (tmp_path / "canvas_after.png").write_bytes(after)
                img1 = decode_png(after)
                assert img1.shape == img0.shape
                view1 = img1[:, :view_w]
                s1 = _view_stats(view1)
                assert s1["distinct"] > 200 and s1["foreground"] > 0.02, (
                    f"3D view blank after the change: {s1}"
                )
                # the surface's new GLB replaced the old one in place: it is still drawn
                assert s1["blue"] > 0.005 and s1["orange"] > 0.005, (
                    f"stress surface missing after the change: {s1}"
                )
                changed = float((np.abs(view1.astype(np.int16) - view0).max(axis=-1) > 24).mean())
                assert changed > 0.005, f"only {changed:.2%} of the 3D view changed"  # ~3 % here
                # Typing into the number box must not have moved the camera.
                assert np.allclose(session.client.camera.position, camera0, atol=1e-6), "camera moved"
                assert not errors, f"page errors: {errors}"
            finally:
                browser.close()
    finally:
        app.stop()
