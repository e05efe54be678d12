"""The Export tab of one explorer client: what to include, the size of the 3-D view, an Export
button and a progress bar.

An export runs on its own thread (one at a time per client), so neither the client's render
worker nor any other client waits for it. It takes a snapshot of the tab's state when the
button is pressed (the scenario, with its [transient] section in the transient mode, the display
options, the camera), renders the 3-D view in the browser (``client.get_render``, the client's
own camera; mplot3d when the browser cannot render), draws the visible plots with matplotlib,
writes the files of :mod:`patchviz.export` into one zip, sends it to the browser
(``send_file_download``) and writes it to the user's export folder
(:func:`patchviz.export.export_dir`).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import viser

from ..export import bundle, playback
from ..export.common import export_stem, png_bytes, write_to_export_dir
from .background import BackgroundJob

if TYPE_CHECKING:
    from .session import ClientSession

log = logging.getLogger(__name__)

CHOICES = (
    ("view", "3D view (PNG, your camera)", True, ("view_png",)),
    ("plots", "Plots (PNG + SVG)", True, ("plots_png", "plots_svg")),
    ("glb", "Scene (GLB)", True, ("glb",)),
    ("scenario", "Scenario file (TOML + JSON)", True, ("scenario_toml", "scenario_json")),
    ("csv", "Data (CSV: fields and curves)", True, ("csv", "result_json")),
    ("html", "Offline HTML page (transient: playback)", False, ("html",)),
    ("gif", "Transient as GIF", False, ("gif",)),
    ("mp4", "Transient as MP4 (needs ffmpeg)", False, ("mp4",)),
)
RENDER_TIMEOUT = 30.0  # s for the browser's render


class ExportPanel:
    """GUI and worker thread of the export of one client."""

    def __init__(self, session: ClientSession, tab: Any):
        self.session = session
        gui = session.client.gui
        self.h: dict[str, Any] = {}
        self._closed = False
        self.last_zip: bytes | None = None
        self.last_path: Any = None
        self.last_error: str | None = None
        mp4 = playback.ffmpeg_available()
        with tab:
            gui.add_markdown(
                "One zip with what you tick, downloaded by the browser and also written to your "
                "export folder (`exports` in `$PATCHVIZ_HOME`, or `~/.local/share/patchviz`)."
            )
            for key, label, default, _ in CHOICES:
                self.h[key] = gui.add_checkbox(
                    label if key != "mp4" or mp4 else "Transient as MP4 (ffmpeg not installed)",
                    default and (key != "mp4" or mp4),
                    disabled=key == "mp4" and not mp4,
                )
            self.h["width"] = gui.add_number(
                "3D view width (px)", 1280, min=bundle.MIN_SIZE, max=bundle.MAX_SIZE, step=1
            )
            self.h["height"] = gui.add_number(
                "3D view height (px)", 800, min=bundle.MIN_SIZE, max=bundle.MAX_SIZE, step=1
            )
            self.h["export"] = gui.add_button("Export", icon=viser.Icon.DOWNLOAD)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status = gui.add_markdown("")
        self.job = BackgroundJob(self.progress, self.status, quiet=lambda: self._closed)
        self.h["export"].on_click(lambda _e: self.start())

    # ------------------------------------------------------------------ state
    @property
    def busy(self) -> bool:
        return self.job.busy

    def items(self) -> tuple[str, ...]:
        out: list[str] = []
        for key, _, _, items in CHOICES:
            if self.h[key].value:
                out += [i for i in items if i not in out]
        return tuple(out)

    def close(self) -> None:
        """Forget the client: a running export finishes without touching its GUI."""
        self._closed = True

    def start(self) -> bool:
        """Start an export in the background (False when one is already running)."""
        s = self.session
        if self.busy:
            s.client.add_notification("Export running", "wait for the current export to finish",
                                      color="yellow", auto_close_seconds=4.0)  # fmt: skip
            return False
        items = self.items()
        if not items:
            s.client.add_notification("Nothing to export", "tick at least one item", color="yellow",
                                      auto_close_seconds=4.0)  # fmt: skip
            return False
        state, tr = s.current()
        snap = {
            "scenario": state.scenario,
            "display": state.display,
            "transient": tr,
            "camera": (tuple(s.client.camera.position), tuple(s.client.camera.look_at)),
            "size": (int(self.h["width"].value), int(self.h["height"].value)),
            "items": items,
        }
        self.h["export"].disabled = True
        self.progress.value = 0.0
        self.progress.visible = True
        self.status.content = "exporting…"
        self.job.start(self._run, (snap,), f"patchviz-export-{s.client.client_id}")
        return True

    def wait(self, timeout: float = 120.0) -> bool:
        return self.job.wait(timeout)

    def _report(self, fraction: float, message: str) -> None:
        self.job.report(fraction, message)

    def state(self, snap: dict[str, Any]) -> bundle.ExportState:
        """The export state of a snapshot of the tab (solved on the full grid): exactly what the
        tab shows, from the same view plan (a transient reuses the tab's run)."""
        tr = snap["transient"]
        if tr is not None and tr.on:
            run, _ = self.session.transient.ensure_run(tr.scenario)
            return bundle.export_state(tr.scenario, snap["display"], snap["camera"], run, tr.s_bar)
        return bundle.export_state(snap["scenario"], snap["display"], snap["camera"])

    def _view_png(self, snap: dict[str, Any], state: bundle.ExportState) -> bytes | None:
        w, h = snap["size"]
        try:
            img = self.session.client.get_render(
                height=h, width=w, transport_format="png", timeout=RENDER_TIMEOUT
            )
        except Exception as exc:  # no WebGL, a timeout, or the client left: draw it with mplot3d
            state.notes.append(f"view.png drawn with matplotlib: the browser did not render ({exc})")
            return None
        return png_bytes(img)

    def _run(self, snap: dict[str, Any]) -> None:
        s = self.session
        self.last_error = None
        try:
            self._report(0.0, "solving…")
            state = self.state(snap)
            w, h = bundle.check_size(*snap["size"])
            view = self._view_png(snap, state) if "view_png" in snap["items"] else None
            files = bundle.export_files(
                state, snap["items"], view_png=view, size=(w, h), progress=self._report
            )
            data = bundle.zip_bytes(files)
            name = export_stem(state.scenario.title) + ".zip"
            path = write_to_export_dir(name, data)
            self.last_zip, self.last_path = data, path
            if not self._closed:
                s.client.send_file_download(path.name, data, save_immediately=True)
                s.client.add_notification("Export written", str(path), color="green", auto_close_seconds=8.0)
                self._report(1.0, f"written: `{path.name}` ({len(data) / 1e6:.2f} MB)")
        except Exception as exc:  # report every failure to the user, keep the session alive
            self.last_error = str(exc) or type(exc).__name__
            log.exception("export failed")
            if not self._closed:
                s.notify_error("Export failed", exc)
                self.status.content = f"export failed: {self.last_error}"
        finally:
            if not self._closed:
                self.h["export"].disabled = False
                self.progress.visible = False
