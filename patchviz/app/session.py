"""One browser tab of the explorer: its own state, GUI, scene, plots and worker.

The flow of one frame::

    browser event -> control table (patchviz.viz.controls: Control.set, one typed replace)
      -> ExplorerState (scenario + display) -> Request -> latest-value worker
      -> api.solve -> view plan (patchviz.viz.viewplan: plots, markers, overlays)
      -> scene builders (patchviz.viz.scene) -> scene writer (patchviz.export.scene_writer)
      -> client.atomic() write + flush

GUI callbacks only replace the state and hand it to the client's latest-value worker; the worker
solves, builds the scene and plot data with the pure builders of :mod:`patchviz.viz`, and writes
them inside ``client.atomic()``.

Who owns what (threads: viser's pool runs the callbacks, the worker renders, the transient
panel's play thread moves the timeline, an export runs on its own thread):

- ``state`` and the request serial: guarded by ``lock`` (any thread reads or replaces them
  under it; :meth:`ClientSession.current` hands out a consistent copy);
- the scene writer, the sweep cache, the plot handles' last signatures and the "last sent"
  keys: the render worker's alone (only :meth:`ClientSession._render` touches them);
- the render gate: the server's, injected into the worker (``app.gate``);
- the start frames (``app.start_frames``, ``app.start_sweeps``): while a tab shows the server's
  start scenario (the object every tab opens with, and Reset), its frame and plot sweeps come
  from the server's caches, so a dozen tabs that connect together solve, build and sweep their
  first frame once; a :class:`~patchviz.viz.viewplan.FrameCache` is thread-safe, and the
  renders of the start state take turns at the gate;
- the widgets: :class:`~patchviz.app.gui.ControlWidgets` (set under ``lock`` or in syncing
  mode; viser serialises the messages).
"""

from __future__ import annotations

import contextlib
import html
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from .. import api
from ..core import exact
from ..export.scene_writer import SceneWriter
from ..presets import PresetEntry, list_presets, load_preset, preset_titles, save_user_preset
from ..scenario import Scenario
from ..viz.controls import BY_KEY, THEORY_LABELS, Control, ExplorerState
from ..viz.plots import LEGEND, PlotData, uplot_kwargs
from ..viz.scene import (
    DisplayOptions,
    SceneData,
    build_patch_scene,
    build_static_scene,
    camber_readout,
    round_off_to_zero,
)
from ..viz.viewplan import DRAG, REST, STEADY_KEYS, FrameCache, SweepCache, plan_view, plot_data
from .data_panel import DataPanel
from .equations_panel import EquationsPanel
from .export_panel import ExportPanel
from .framing import CameraFramer
from .gui import ControlWidgets
from .lessons_panel import LessonPanel
from .transient_panel import TransientPanel, TransientRequest
from .viser_patches import set_prop_fast, set_props_fast
from .worker import BUSY_WAITING, LatestValueWorker, gate_released

if TYPE_CHECKING:
    from .server import ExplorerServer

log = logging.getLogger(__name__)

COARSE_GRID = (50, 16)
MAIN_PANEL_WIDTH = 380  # px: the readouts and the controls, docked right
PLOT_PANEL_WIDTH = 380  # px: the plots and the legend, docked left of the 3-D view
PLOT_ASPECT = 1.6  # width/height of a plot: two fit one above the other in 720 px
BUSY_GRID = (24, 8)  # the interactive grid while many clients wait for the render gate
PLOT_INTERVAL = 0.1  # s: plots refresh at most ~10 times a second while a slider moves
BUSY_AFTER = 0.3  # s: a request not drawn by then shows "computing…" until its frame arrives
BUSY_TEXT = "⏳ *computing the new state…*"
VIEW_PX = (1280 - MAIN_PANEL_WIDTH - PLOT_PANEL_WIDTH, 720)  # the 3-D view until the browser says
_KEY_SCOPE_JS = (
    "if(!window.__pvKeys){window.__pvKeys=1;document.body.addEventListener('keydown',function(e){"
    "var t=e.target;if(e.key&&e.key.indexOf('Arrow')===0&&t&&t.closest&&"
    "t.closest('[role=slider],[role=combobox],[role=tab],input,textarea,select'))e.stopPropagation();});"
    # every slider handle and input is named after its label (screen readers; viser leaves them
    # unnamed): the label's for= names the control's box, whose parent holds its widgets
    "var pvLab=function(){var ls=document.querySelectorAll('label[for]');for(var i=0;i<ls.length;i++){"
    "var l=ls[i],el=document.getElementById(l.htmlFor),p=l.parentElement;"
    "var box=el?(el.parentElement||el):(p&&p.parentElement&&p.parentElement.parentElement);if(!box)continue;"
    "var w=box.querySelectorAll('[role=slider],input,textarea');var tx=(l.textContent||'').trim();"
    "for(var j=0;j<w.length;j++){if(w[j].getAttribute('aria-label')!==tx)w[j].setAttribute('aria-label',tx);"
    "if(!el&&j===0){if(w[j].id)l.htmlFor=w[j].id;else w[j].id=l.htmlFor;}}}};"
    "new MutationObserver(function(){clearTimeout(window.__pvT);window.__pvT=setTimeout(pvLab,150);})"
    ".observe(document.body,{childList:true,subtree:true,characterData:true});pvLab();}"
)
# the presenter mode: every text of the panels larger (Mantine sizes in rem follow the root font)
PRESENTER_CSS = "<style>html{font-size:18px}</style>"
KEY_SCOPE_HTML = (
    '<img alt="" style="display:none" src="data:image/gif;base64,R0lGODlhAQABAAAAACw=" '
    f'onerror="{_KEY_SCOPE_JS}" onload="{_KEY_SCOPE_JS}">'
)


@dataclass(frozen=True)
class Request:
    """What the worker renders: the tab's state and its transient part."""

    state: ExplorerState
    serial: int
    transient: TransientRequest = TransientRequest(False, None, 0.0)

    @property
    def scenario(self) -> Scenario:
        return self.state.scenario

    @property
    def display(self) -> DisplayOptions:
        return self.state.display


def _fmt(v: float, unit: str = "", digits: int = 4, ref: float = 0.0) -> str:
    """``digits`` significant figures and the unit; |v| <= 1e-9 ``ref`` (round-off of a force
    that vanishes, against Fz) and a negative zero are shown as 0."""
    if math.isnan(v):
        return "–"
    if not math.isfinite(v):
        return "∞" if v > 0 else "−∞"
    s = f"{round_off_to_zero(v, ref):.{digits}g}"  # a round-off or a negative zero: 0
    return f"{s} {unit}".strip()


def warm_up(scn: Scenario) -> float:
    """Run the frame pipeline once per grid and plot family a session uses, without a client,
    so that the first move of the first student costs what the hundredth does: numba's cached
    kernels are loaded (every route: closed form, numerical march with spin, the exact theory's
    integration), each batch signature of the plot sweeps is compiled, and the scene builders
    and the GLB writer have run. Returns the seconds it took."""
    t0 = time.perf_counter()
    display = DisplayOptions()
    spin = scn.replace_slip(phi=2.0) if scn.slip.definition == "theoretical" else scn
    for base in (scn, spin):
        for grid in (BUSY_GRID, COARSE_GRID, tuple(scn.solve.grid)):
            g = _coarse(base, grid)
            r = api.solve(g)
            build_patch_scene(r, display, scenario=g)
        for quality in (DRAG, REST):
            plot_data(plan_view(base, r), quality)
    ex = scn.replace(solve=replace(scn.solve, theory="exact", grid=(8, 4)))
    with contextlib.suppress(ValueError):  # a tyre the exact theory does not admit (thin)
        api.solve(ex.replace_slip(sigma_y=0.05, phi_gamma=1.0, phi_psi=0.0))
    static = build_static_scene(scn.tyre, display)
    SceneWriter(_NullScene()).write(static, prefix="/road")
    return time.perf_counter() - t0


class _NullScene:
    """A scene API that records nothing (the warm-up's scene writer)."""

    def __getattr__(self, name: str) -> Any:
        return lambda *a, **k: _NullHandle()


class _NullHandle:
    def remove(self) -> None:
        pass


def _trail(r: Any) -> str:
    """The pneumatic trail for the readout (3.17): its limit where Fy = 0, or "–" where it has
    none (no lateral force but a moment: the trail is not defined)."""
    fy = abs(float(np.asarray(r.Fy)))
    if fy <= 1e-12 * r.params.Fz and getattr(r, "trail_limit", None) is None:
        return "–"
    return _fmt(float(r.trail) * 1000.0, "mm", 3)


def _coarse(scn: Scenario, grid: tuple[int, int]) -> Scenario:
    n_xi, n_eta = scn.solve.grid
    if n_xi <= grid[0] and n_eta <= grid[1]:
        return scn
    return scn.replace(solve=replace(scn.solve, grid=(min(n_xi, grid[0]), min(n_eta, grid[1]))))


def _frame(scn: Scenario, display: DisplayOptions) -> tuple[Any, SceneData]:
    """The solve and the patch scene of one frame."""
    result = api.solve(scn)
    return result, build_patch_scene(result, display, scenario=scn)


class ClientSession:
    """Per-client explorer state, GUI, scene nodes and plots.

    The public face the panels (Transient, Export) use: :attr:`client`, :attr:`closed`,
    :meth:`current`, :meth:`set_state`, :meth:`submit`, :meth:`syncing`, :attr:`in_sync`,
    :meth:`notify_error`."""

    def __init__(self, app: ExplorerServer, client: viser.ClientHandle, scenario: Scenario):
        self.app = app
        self.client = client
        self.lock = threading.RLock()
        self.state = ExplorerState.of(scenario)
        if getattr(app, "presenter", False):  # patchviz serve --presenter
            self.state = BY_KEY["presenter"].set(self.state, True)
        self.initial = self.state
        self._serial = 0
        self._pending_since: float | None = None  # when the oldest request not yet drawn came
        self._busy_shown = False
        self._closed = False
        # called as on_submit(session, interactive) after every state handed to the worker
        # (the follow panel: a lecturer's tab publishes it, a student's own input stops following)
        self.on_submit: Callable[[ClientSession, bool], None] | None = None
        # the render worker's own (see the module docstring)
        self.writer = SceneWriter(client.scene, glb_in_place=True)
        self.cache = SweepCache()
        # a cache of results and scenes shared with the tabs that show the same state (a class
        # following its lecturer, set by the follow panel); None: the tab solves its own
        self.frames: FrameCache | None = None
        self._last_plot_time = 0.0
        self._last_static_key: Any = None
        self._last_colorbar: Any = None
        self._last_colorbar_obj: Any = None  # the ColorBar object last written (a cheap first test)
        self._last_legend: Any = None
        self._last_factors: Any = None
        self._last_readout: Any = None
        self._plot_sig: dict[str, Any] = {}
        self.plot_keys: tuple[str, ...] = ()  # the plots shown by the last frame that drew plots
        self.plot_priority: tuple[str, ...] = ()  # plots a lesson step is about: shown first
        self._plot_order: tuple[str, ...] = ()
        self._plots: dict[str, Any] = {}
        self._presets: list[PresetEntry] = []
        self._preset_by_title: dict[str, PresetEntry] = {}
        self.renders = 0
        self.last_result: Any = None
        self.last_run: Any = None
        self.last_rendered_serial = -1
        # not inside client.atomic(): the browser would get the whole GUI and the first frame
        # in one window, and headless Chromium then took 4-5 s longer to show the page
        self._build_gui()
        self.framer = CameraFramer(client, VIEW_PX)
        self._set_camera()
        self.worker = LatestValueWorker(
            self._render, name=f"patchviz-client-{client.client_id}", gate=getattr(app, "gate", None)
        )
        self.submit(interactive=False)

    # ------------------------------------------------------------------ public face
    @property
    def scenario(self) -> Scenario:
        return self.state.scenario

    @property
    def display(self) -> DisplayOptions:
        return self.state.display

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def in_sync(self) -> bool:
        """True while this thread sets controls from the code (their callbacks are ignored)."""
        return self.widgets.in_sync

    def syncing(self):  # noqa: ANN201 - a context manager
        """Set controls from the code: their callbacks, which run in this thread, are ignored.
        Input from the browser handled meanwhile on other threads is not."""
        return self.widgets.syncing()

    def current(self) -> tuple[ExplorerState, TransientRequest | None]:
        """A consistent copy of the tab's state and, in the transient mode, its transient
        request (for an export)."""
        with self.lock:
            tr = self.transient.request(self.state.scenario) if self.transient.on else None
            return self.state, tr

    def set_state(self, state: ExplorerState) -> None:
        """Make ``state`` the tab's state and show it on every control (a control whose browser
        change is still being handled keeps the browser's value)."""
        with self.lock:
            self.widgets.read_back(state)
            self.state = state
            css = PRESENTER_CSS if state.presenter else ""
            if self._style.content != css:
                self._style.content = css
            self._title.content = self._title_md()
            self._note.content = self._note_md()

    def notify_error(self, title: str, exc: Exception) -> None:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        self.client.add_notification(title, msg, color="red", auto_close_seconds=8.0)

    def submit(self, interactive: bool = False) -> None:
        """Hand the current state to the render worker (the newest request wins)."""
        with self.lock:
            self._serial += 1
            if self._pending_since is None:
                self._pending_since = time.monotonic()
            try:
                tr = self.transient.request(self.state.scenario)
            except ValueError as exc:
                self.notify_error("Transient not run", exc)
                tr = TransientRequest(False, None, 0.0)
            req = Request(self.state, self._serial, tr)
        self.worker.submit(req, interactive=interactive)
        hook = self.on_submit
        if hook is not None:
            hook(self, interactive)

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Stop the worker and drop references (the client's GUI and scene go with it)."""
        self._closed = True
        self.transient.close()
        self.export.close()
        self.lessons.close()
        self.equations.close()
        self.data.close()
        self.worker.stop()
        self.writer.clear()
        self._plots.clear()
        self.cache.clear()
        self.widgets.h.clear()

    @property
    def h(self) -> dict[str, Any]:
        """The widgets by control key (and the session's own buttons)."""
        return self.widgets.h

    def _set_camera(self) -> None:
        a = self.scenario.tyre.a
        # from the right of the tyre (book +y), a little behind and above: the direction of
        # motion x runs to the right of the screen; far enough to take in the wheel outline
        # (drawn with radius min(Rr, 1.2 a), up to 2.4 a tall) above the patch, until the next
        # frame fits the camera to the patch and its labels
        self.client.camera.position = (-1.3 * a, -3.6 * a, 2.9 * a)
        self.client.camera.look_at = (0.0, 0.0, 0.45 * a)
        self.frame_view("patch")

    def frame_view(self, view: str) -> None:
        """Fit the camera to the patch and its labels, looking from ``view`` (a name of
        :data:`~patchviz.viz.scene.CAMERA_DIRECTIONS`), with the next frame drawn of the tab's
        state (:func:`~patchviz.viz.scene.frame_scene`, in the 3-D view between the panels)."""
        with self.lock:
            self.framer.request(self._serial + 1, view)

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.client.gui
        self.widgets = ControlWidgets(gui, self._on_control)
        st = self.state
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        # the layout for a lecture hall: the plots and the legend in a panel docked left of the
        # 3-D view, the readouts and the controls in the main panel docked right
        with contextlib.suppress(Exception):  # a viser without dockable panels: one panel
            gui.main_panel.dock_right()
            gui.main_panel.set_width(MAIN_PANEL_WIDTH)
        self._view_panel = None
        with contextlib.suppress(Exception):
            self._view_panel = gui.add_panel()
        with (
            self._view_panel.add_tab("Plots", viser.Icon.CHART_LINE)
            if self._view_panel
            else contextlib.nullcontext()
        ):
            self.lessons = LessonPanel(self, gui.add_folder("Guided lesson", expand_by_default=True))
            self._legend = gui.add_html("")
            self._colorbar = gui.add_image(np.zeros((24, 256, 4), dtype=np.uint8))
            self._colorbar_ticks = gui.add_markdown("")
            self._factors = gui.add_markdown("")
            self._build_plots()
        if self._view_panel is not None:
            self.data = DataPanel(self, self._view_panel.add_tab("Data", viser.Icon.CHART_DOTS),
                                  getattr(self.app, "data", None))  # fmt: skip
        else:
            self.data = DataPanel(self, gui.add_folder("Data"), getattr(self.app, "data", None))
        if self._view_panel is not None:
            self._view_panel.dock_left()
            self._view_panel.set_width(PLOT_PANEL_WIDTH)
        # arrow keys on a focused slider move the slider, never the 3-D camera: viser's camera
        # listens on the document for arrow keys unless the target is an <input>, and a slider
        # thumb is a <div role="slider">; this stops those keys at <body>, after the slider
        # (React, inside <body>) has handled them and before the camera (on the document) does
        gui.add_html(KEY_SCOPE_HTML)
        self._style = gui.add_html(PRESENTER_CSS if self.state.presenter else "")
        self._title = gui.add_markdown(self._title_md())
        self._busy = gui.add_markdown("")  # "computing…" while a frame takes longer than BUSY_AFTER
        self._readout = gui.add_html(self._readout_html(None))
        tabs = gui.add_tab_group()
        h = self.widgets.h

        with tabs.add_tab("Explore", viser.Icon.ADJUSTMENTS):
            self.widgets.build("Explore", st)
            h["reset"] = gui.add_button("Reset", icon=viser.Icon.REFRESH)
        with tabs.add_tab("Tyre", viser.Icon.CIRCLE):
            self.widgets.build("Tyre", st)
        with tabs.add_tab("Display", viser.Icon.EYE):
            self.widgets.build("Display", st)

        self.transient = TransientPanel(self, tabs.add_tab("Transient", viser.Icon.PLAYER_PLAY))
        self.export = ExportPanel(self, tabs.add_tab("Export", viser.Icon.DOWNLOAD))

        with tabs.add_tab("Presets", viser.Icon.FOLDER):
            labels = self._load_preset_list()
            h["preset"] = gui.add_dropdown("Preset", labels, initial_value=labels[0])
            self._note = gui.add_markdown(self._note_md())
            h["preset_name"] = gui.add_text("Name for saving", "my_scenario")
            h["save"] = gui.add_button("Save preset", icon=viser.Icon.DEVICE_FLOPPY)

        with tabs.add_tab("Equations", viser.Icon.MATH):
            self.equations = EquationsPanel(self, contextlib.nullcontext())

        h["preset"].on_update(self._on_preset)
        h["save"].on_click(self._on_save)
        h["reset"].on_click(self._on_reset)
        self.widgets.read_back(st)

    def _build_plots(self) -> None:
        gui = self.client.gui
        self._plot_slots: list[float] = []
        empty = (np.array([0.0, 1.0]), np.array([0.0, 0.0]))
        for key in STEADY_KEYS:
            scales = {
                "x": {"time": False, "auto": False, "range": (0.0, 1.0)},
                "y": {"auto": False, "range": (-1.0, 1.0)},
            }
            self._plots[key] = gui.add_uplot(
                data=empty, series=({"label": "x"}, {"label": "y"}), aspect=PLOT_ASPECT, scales=scales,
                legend=LEGEND, visible=not key.startswith("spin"),
            )  # fmt: skip
            self._plot_slots.append(float(self._plots[key].order))

    # ------------------------------------------------------------------ events
    def _on_control(self, c: Control, handle: Any) -> None:
        """One browser event: the control's typed replace of the state, then a render."""
        if self._closed:
            return
        with self.lock:
            value = self.widgets.take(c.key)
            try:
                new = c.set(self.state, value)
                scn = new.scenario
                if scn.solve.theory == "exact" and scn is not self.state.scenario:
                    exact.check_admissible(scn.tyre, scn.slip.phi_gamma)  # thin tyre, Cγ in the patch (5.27)
            except ValueError as exc:
                self.notify_error("Invalid input", exc)
                self.set_state(self.state)  # the last valid state stays on screen
                return
            if c.resync:
                self.set_state(new)
            else:
                self.state = new
                if not c.interactive:
                    with self.widgets.syncing():
                        self.widgets.update_visibility(new)
            self.submit(c.interactive)

    def _on_preset(self, event: viser.GuiEvent) -> None:
        if self.in_sync or self._closed:
            return
        label = self.h["preset"].value
        entry = self._preset_by_title.get(label)
        with self.lock:
            try:
                if entry is None:
                    raise ValueError(f"preset {label!r} is not available")
                scn = load_preset(entry)
            except (ValueError, OSError) as exc:
                self.notify_error("Preset not loaded", exc)
                return
            st = self.state.with_scenario(scn)
            st = replace(st, display=replace(st.display, time_axis=None))  # the preset's own time axis
            self.transient.sync_from(scn)
            self._set_camera()
            self.set_state(st)
            self.submit(False)  # at once: whoever sees the new state sees its frame pending

    def _load_preset_list(self) -> tuple[str, ...]:
        """The preset menu: the presets' titles (the figure and what it shows), in the order of
        :func:`~patchviz.presets.list_presets`; user presets are marked "user: "."""
        self._presets = list_presets(self.app.preset_dirs)
        titles = dict(preset_titles(self.app.preset_dirs))
        self._preset_by_title = {titles.get(p.label, p.label): p for p in self._presets}
        return tuple(self._preset_by_title) or ("default",)

    def preset_title(self, name: str) -> str:
        """The menu entry of the preset ``name`` (its file stem, or "user: <stem>")."""
        return next((t for t, p in self._preset_by_title.items() if p.label == name), name)

    def _on_save(self, event: viser.GuiEvent) -> None:
        name = str(self.h["preset_name"].value)
        try:
            scn = self.scenario.with_meta(title=name, description="Saved from the patchviz explorer.")
            path = save_user_preset(scn, name)
        except (ValueError, OSError) as exc:
            self.notify_error("Preset not saved", exc)
            return
        labels = self._load_preset_list()
        with self.syncing():
            self.h["preset"].options = labels
        self.client.add_notification("Preset saved", str(path), color="green", auto_close_seconds=5.0)

    def _on_reset(self, event: viser.GuiEvent) -> None:
        with self.lock:
            self.set_state(self.initial)
            self._set_camera()
            self.submit(False)

    # ------------------------------------------------------------------ rendering (worker thread)
    def _render(self, req: Request, coarse: bool) -> None:
        if self._closed:
            return
        if req.transient.on:
            self._render_transient(req, coarse)
            return
        scn = req.scenario
        load = self.worker.load  # other clients waiting to render: frames get cheaper while they queue
        if coarse:
            scn = _coarse(scn, BUSY_GRID if load >= BUSY_WAITING else COARSE_GRID)
        frames, sweeps = self.frames, self.cache
        if frames is None and req.scenario is getattr(self.app, "scenario", None):
            frames = getattr(self.app, "start_frames", None)
            sweeps = getattr(self.app, "start_sweeps", None) or sweeps
        try:
            if frames is not None:
                result, scene = frames.get(
                    req.scenario, scn.solve.grid, req.display, lambda: _frame(scn, req.display)
                )
            else:
                result, scene = _frame(scn, req.display)
        except ValueError as exc:
            self.notify_error("Cannot solve", exc)
            return
        now = time.monotonic()
        plots = None
        if (not coarse) or (now - self._last_plot_time >= PLOT_INTERVAL * (1 + load)):
            plots = self._plot_data(req.scenario, result, coarse, cache=sweeps)
        self._write_frame(scn, req.display, scene, result, plots, now)
        self.framer.apply(req.serial, scene, scn.tyre, req.display)
        if not coarse:  # a real tyre beside the brush tyre (the Data tab), at rest only
            self.data.render(req.scenario)
        self.last_result = result
        self._drawn(req.serial)
        self.renders += 1

    def _plot_data(self, scn: Scenario, result: Any, coarse: bool, run: Any = None,
                   s_bar: float | None = None, time_axis: str | None = None,
                   cache: SweepCache | None = None) -> dict[str, PlotData]:  # fmt: skip
        """The view plan's plots (:mod:`patchviz.viz.viewplan`) from the session's sweep cache
        (or ``cache``); the exact theory's sweeps give the render gate back while they run."""
        plan = plan_view(scn, result, run=run, s_bar=s_bar, time_axis=time_axis)
        notes: list[str] = []
        cache = cache if cache is not None else self.cache
        out = plot_data(plan, DRAG if coarse else REST, cache, notes, around_sweeps=gate_released)
        for n in notes:
            log.info("%s", n)
        return out

    def _write_frame(self, scn: Scenario, display: DisplayOptions, scene: SceneData, result: Any,
                     plots: dict[str, PlotData] | None, now: float) -> None:  # fmt: skip
        static_key = (scn.tyre, display)
        static = build_static_scene(scn.tyre, display) if static_key != self._last_static_key else None
        with self.client.atomic():
            if static is not None:
                self.writer.write(static, prefix="/road")
                self._last_static_key = static_key
            self.writer.write(scene, prefix="/patch")
            readout = self._readout_html(result, scn)
            if readout != self._last_readout:
                set_prop_fast(self._readout, "content", readout)
                self._last_readout = readout
            self._write_legend(scene)
            if plots is not None:
                self._write_plots(plots)
                self._last_plot_time = now
            self.equations.show(result)
        self.client.flush()

    def check_busy(self, now: float) -> None:
        """Show "computing…" when the newest request has waited longer than BUSY_AFTER (the
        server's watchdog calls this; the next frame written clears it)."""
        since = self._pending_since
        if since is not None and not self._busy_shown and now - since > BUSY_AFTER and not self._closed:
            self._busy_shown = True
            self._busy.content = BUSY_TEXT

    def _drawn(self, serial: int) -> None:
        """A frame of request ``serial`` is on screen."""
        self.last_rendered_serial = serial
        with self.lock:
            if serial >= self._serial:
                self._pending_since = None
        if self._pending_since is None and self._busy_shown:
            self._busy.content = ""
            self._busy_shown = False

    def _render_transient(self, req: Request, coarse: bool) -> None:
        """Transient mode: the run (recomputed only when an input changed) and its state at s̄."""
        tscn = req.transient.scenario
        if coarse:
            tscn = _coarse(tscn, COARSE_GRID)
        panel = self.transient
        s_bar = req.transient.s_bar
        try:
            with gate_released():  # a new run may take a while: let other clients render
                run, _ = panel.ensure_run(tscn)
            steady_scn = tscn.replace(transient=None)
            if run.full is not None:
                snap = run.snapshot(s_bar * 2.0 * tscn.tyre.a)
            else:  # no full contact patch: show the steady state of the slips
                snap = api.solve(steady_scn)
            scene = build_patch_scene(snap, req.display, scenario=tscn)
        except ValueError as exc:
            self.notify_error("Cannot run the transient", exc)
            return
        now = time.monotonic()
        plots = None
        if (not coarse) or (now - self._last_plot_time >= PLOT_INTERVAL):
            steady = snap if run.full is None else api.solve(steady_scn, fields=False)
            plots = self._plot_data(req.scenario.replace(transient=None), steady, coarse, run, s_bar,
                                    req.transient.time_axis)  # fmt: skip
        self._write_frame(tscn, req.display, scene, snap, plots, now)
        self.framer.apply(req.serial, scene, tscn.tyre, req.display)
        with self.client.atomic():
            panel.readout.content = panel.readout_md(run, s_bar)
        self.last_result = snap
        self.last_run = run
        self._drawn(req.serial)
        self.renders += 1

    def _write_legend(self, scene: SceneData) -> None:
        entries = tuple(scene.legend)  # (text, colour) pairs: the HTML only when they change
        if entries != self._last_legend:
            set_prop_fast(self._legend, "content", _legend_html(entries))
            self._last_legend = entries
        cb = scene.colorbar
        if cb is not None and cb is not self._last_colorbar_obj:  # the builders share one per range
            ticks = " · ".join(lbl for _, lbl in cb.ticks)
            key = (cb.image.shape, hash(cb.image.tobytes()), cb.title, cb.unit, ticks)
            if key != self._last_colorbar:  # re-encode the PNG only when it changes
                self._colorbar.image = cb.image
                self._colorbar_ticks.content = f"**{cb.title}** ({cb.unit}): {ticks}"
                self._last_colorbar = key
            self._last_colorbar_obj = cb
        info = scene.info
        parts = []
        if "magnification" in info:
            parts.append(f"bristles ×{info['magnification']:.0f}")
        if "height_scale" in info:
            parts.append(f"stress height {info['height_scale'] * 1e6:.3g} mm/MPa")
        factors = ", ".join(parts)
        if factors != self._last_factors:
            self._factors.content = factors
            self._last_factors = factors

    # ------------------------------------------------------------------ plots
    def _write_plots(self, plots: dict[str, PlotData]) -> None:
        """Write the view plan's plots: the steady ones into the Explore tab, the transient ones
        into the Transient tab; a steady plot the plan does not show is hidden."""
        targets = dict(self._plots)
        targets.update({f"transient_{k}": h for k, h in self.transient.plots.items()})
        shown = []
        for key, handle in targets.items():
            pd = plots.get(key)
            if pd is None:
                if key in self._plots and handle.visible:
                    handle.visible = False
                continue
            write_uplot(handle, pd, self._plot_sig, key, highlight=key in self._plots)
            shown.append(key)
        self.plot_keys = tuple(k for k in plots if k in shown)
        # the plots that matter first: a lesson step's, then the view plan's order
        want = tuple(dict.fromkeys([k for k in self.plot_priority if k in self._plots] + list(plots)))
        want = tuple(k for k in want if k in self._plots) + tuple(k for k in self._plots if k not in want)
        if want != self._plot_order:
            for key, slot in zip(want, sorted(self._plot_slots)):
                self._plots[key].order = slot
            self._plot_order = want

    # ------------------------------------------------------------------ text
    def _title_md(self) -> str:
        m = self.scenario.meta
        ref = f" · {m.get('reference')}" if m.get("reference") else ""
        return f"**patchviz** · {html.escape(m.get('title', ''))}{ref}"

    def _note_md(self) -> str:
        m = self.scenario.meta
        parts = [f"**{m.get('title', '')}**"]
        if m.get("description"):
            parts.append(m["description"])
        if m.get("note"):
            parts.append(f"*What to look at:* {m['note']}")
        return "\n\n".join(parts)

    def _readout_html(self, r: Any, scn: Scenario | None = None) -> str:
        """The readouts, compact: the key five (forces, moment, Ft/μFz, adhesion) large in two
        columns, then the rest in two columns, then the route and the solver's notes."""
        if r is None:
            return "<div>solving…</div>"
        p = r.params
        fz = float(p.Fz)
        key = [
            ("Fx", _fmt(float(r.Fx), "N", ref=fz)), ("Fy", _fmt(float(r.Fy), "N", ref=fz)),
            ("Mz", _fmt(float(r.Mz), "N·m", ref=fz * p.a)),
            ("Ft/μFz", _fmt(float(r.Ft_over_muFz), "", 3)),
            ("adhesion", f"{100 * float(r.adhesion_fraction):.1f} % of area"),
            ("trail tp", _trail(r)),
        ]  # fmt: skip
        more = [
            ("λad (centre)", _fmt(float(r.adhesion_length()) * 1000.0, "mm", 3)),
            ("σcr", _fmt(p.sigma_cr, "", 3)), ("ϕcr", _fmt(p.phi_cr, "1/m", 3)),
        ]  # fmt: skip
        if scn is not None:
            s = scn.slip
            more.append(("theory", html.escape(THEORY_LABELS.get(scn.solve.theory, scn.solve.theory))))
            if scn.solve.theory == "exact" or s.phi_gamma != 0.0:  # ϕγ, ϕψ, χγ (1.8), γ where fixed (1.12b)
                more += [(k, _fmt(v, u, 3)) for k, v, u in camber_readout(scn)]
            c = exact.cambering_centre(s.phi_gamma)
            if scn.solve.theory == "exact" and c is not None:
                more.append(("Cγ at y", _fmt(float(c[1]), "m", 3)))
        route = f"{html.escape(r.method.replace('_', ' '))} ({html.escape(r.model)})"
        notes = "".join(  # what the solver decided, e.g. the ellipse condition of Sect. 5.1.3.2
            f'<div style="font-size:0.8em;color:#8a4b00">{html.escape(n)}</div>'
            for n in getattr(r, "notes", ())
        )
        return (
            _pairs(key, "1.0em")
            + _pairs(more, "0.82em")
            + f'<div style="font-size:0.8em;color:#555">route <b>{route}</b></div>{notes}'
        )


def _legend_html(entries: tuple[tuple[str, str], ...]) -> str:
    """The legend: a colour swatch and its text per (text, "#rrggbb") entry."""
    items = "".join(
        f'<span style="white-space:nowrap;margin-right:0.8em"><span style="display:inline-block;'
        f"width:0.9em;height:0.9em;background:{html.escape(c)};margin-right:0.3em;"
        f'vertical-align:middle;border-radius:2px"></span>{html.escape(t)}</span> '
        for t, c in entries
    )
    return f'<div style="font-size:0.85em;line-height:1.8">{items}</div>'


def _pairs(rows: list[tuple[str, str]], size: str) -> str:
    """(label, value) pairs as a table of two pairs per row (label grey, value bold, right)."""
    cells = [
        f'<td style="padding:0 4px 0 0;color:#555;white-space:nowrap">{k}</td><td style="text-align:right;'
        f'padding:0 10px 0 0;font-variant-numeric:tabular-nums;white-space:nowrap"><b>{v}</b></td>'
        for k, v in rows
    ]
    trs = "".join(f"<tr>{''.join(cells[i : i + 2])}</tr>" for i in range(0, len(cells), 2))
    return f'<table style="font-size:{size};width:100%;border-collapse:collapse">{trs}</table>'


def write_uplot(handle: Any, pd: PlotData, sigs: dict[str, Any], key: str, highlight: bool = True) -> None:
    """Write ``pd`` into a uPlot handle, sending series, axes and title only when they changed.
    ``highlight``: the curve through the operating point is drawn thicker and marked (current)."""
    kw = uplot_kwargs(pd)
    series = [dict(x) for x in kw["series"]]
    if highlight and len(series) > 1 and pd.marker_series_index != 0:
        series[1]["width"] = 3.5  # the curve through the current operating point
        series[1]["label"] = f"{series[1]['label']} (current)"
    sig = (tuple(x.get("label") for x in series), tuple(a.get("label") for a in kw["axes"]), kw["title"])
    last = sigs.get(key)
    updates: dict[str, Any] = {}  # sent as one message
    if last is None or last[0] != sig:  # plain dicts, str and ints: already the wire form
        updates["series"] = tuple(series)
        updates["axes"] = tuple(kw["axes"])
        if handle.title != kw["title"]:
            updates["title"] = kw["title"]
        padding = tuple(kw["padding"])
        if handle.padding != padding:
            updates["padding"] = padding
    updates["data"] = tuple(np.asarray(a, dtype=np.float64) for a in kw["data"])
    scales = repr(kw["scales"])
    if last is None or last[1] != scales:
        updates["scales"] = kw["scales"]
    if not handle.visible:
        updates["visible"] = True
    set_props_fast(handle, updates)
    sigs[key] = (sig, scales)
