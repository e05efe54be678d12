"""One browser tab of the explorer: its own state, GUI, scene, plots and worker.

GUI callbacks only edit the state and hand it to the client's latest-value worker; the worker
solves (:mod:`patchviz.api`), builds the scene and plot data with the pure builders of
:mod:`patchviz.viz`, and writes them inside ``client.atomic()``.
"""

from __future__ import annotations

import contextlib
import copy
import html
import json
import logging
import math
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import trimesh
import viser

from .. import api, sweeps
from ..core import exact, slips
from ..core.params import area_factor
from ..equations import equation_images
from ..presets import PresetEntry, list_presets, load_preset, save_user_preset
from ..scenario import Scenario, scenario_from_dict
from ..sweeps import Curve, CurveFamily
from ..viz.plots import make_overlay_plot_data, make_plot_data, reference_values, uplot_kwargs
from ..viz.scene import DisplayOptions, SceneData, build_patch_scene, build_static_scene, wheel_pose
from .export_panel import ExportPanel
from .transient_panel import TransientPanel, TransientRequest
from .worker import BUSY_WAITING, LatestValueWorker, gate_released, render_load

if TYPE_CHECKING:
    from .server import ExplorerServer

log = logging.getLogger(__name__)

DEFINITION_LABELS = {
    "theoretical": "theoretical (σ, ϕ)",
    "practical": "practical (κx, α, ϕ)",
    "geometrical": "geometrical (κx, α, γ, ϕψ)",
}
LABEL_TO_DEFINITION = {v: k for k, v in DEFINITION_LABELS.items()}
QUANTITY_LABELS = {"qt": "|qt| total shear stress", "qx": "qx longitudinal", "qy": "qy lateral"}
LABEL_TO_QUANTITY = {v: k for k, v in QUANTITY_LABELS.items()}
METHOD_LABELS = {"auto": "auto", "closed_form": "closed form", "numerical": "numerical"}
THEORY_LABELS = {"classic": "classic", "exact": "exact (Ch. 5)"}
SLIP_CONTROLS = ("sigma_x", "sigma_y", "kappa_x", "alpha_deg", "phi", "phi_gamma", "gamma_deg", "phi_psi")
LABEL_TO_THEORY = {v: k for k, v in THEORY_LABELS.items()}
GAMMA_MAX_DEG = 75.0  # range of the camber slider (deg)
LABEL_TO_METHOD = {v: k for k, v in METHOD_LABELS.items()}
STIFFNESS_LABELS = ("Cσ (N)", "k (N/m³)")
COARSE_GRID = (50, 16)
BUSY_GRID = (24, 8)  # the interactive grid while many clients wait for the render gate
PLOT_GRID_INTERACTIVE = (30, 8)
PLOT_GRID_REST = (60, 16)
PLOT_INTERVAL = 0.1  # s: plots refresh at most ~10 times a second while a slider moves
PLOT_N = 81
# the exact theory (Ch. 5) sweeps trajectories node by node: coarser plot grids and fewer points
PLOT_GRID_EXACT_INTERACTIVE = (30, 12)
PLOT_GRID_EXACT_REST = (50, 16)
PLOT_N_EXACT = 41
PLOT_N_EXACT_REST = 61
TRANSLATIONAL_KEYS = frozenset({"sigma_x", "sigma_y", "kappa_x", "kappa_y", "alpha", "alpha_deg"})
SPIN_KEYS = frozenset({"phi", "phi_gamma", "phi_psi"})
EQUATION_DIR = Path(__file__).resolve().parents[1] / "static" / "equations"


@dataclass(frozen=True)
class Request:
    """What the worker renders: a validated scenario and the display options."""

    scenario: Scenario
    display: DisplayOptions
    serial: int
    transient: TransientRequest = TransientRequest(False, None, 0.0)


def _camber(scn: Scenario) -> float:
    """The scenario's camber angle γ = arcsin(ϕγ Rr/(1 − εγ)) (1.12b), rad (γ as given for
    geometrical slips); NaN when no camber angle gives its camber spin."""
    g = wheel_pose(scn.tyre, scn.slip.sigma_x, scn.slip.sigma_y, scn.slip.phi_gamma).gamma
    return math.nan if g is None else g


def _longitudinal_families(
    scn: Scenario, lateral: tuple[float, ...], definition: str, n: int, long_max: float = 0.9
) -> tuple[CurveFamily, CurveFamily]:
    """Fx and Mz against σx (or κx) at constant lateral slip, one batched sweep: the longitudinal
    curves and the Mz-σx plot of Figs. 5.3b, 5.4b."""
    lk = "sigma_x" if definition == "theoretical" else "kappa_x"
    yk = {"theoretical": "sigma_y", "practical": "kappa_y", "geometrical": "alpha_deg"}[definition]
    xs = np.linspace(-long_max, long_max, n)
    r = api.sweep(scn, **{yk: np.asarray(lateral, dtype=float), lk: xs})
    fx = tuple(Curve(lk, "Fx", xs, np.asarray(r.Fx[i]), {yk: float(v)}) for i, v in enumerate(lateral))
    mz = tuple(Curve(lk, "Mz", xs, np.asarray(r.Mz[i]), {yk: float(v)}) for i, v in enumerate(lateral))
    return (
        CurveFamily("Fx_longitudinal", "Longitudinal force against longitudinal slip", "Fig. 3.2", fx),
        CurveFamily(
            "Mz_longitudinal", "Self-aligning moment against longitudinal slip", "Figs. 5.3b, 5.4b", mz
        ),
    )


def _fmt(v: float, unit: str = "", digits: int = 4) -> str:
    if math.isnan(v):
        return "–"
    if not math.isfinite(v):
        return "∞" if v > 0 else "−∞"
    s = f"{v:.{digits}g}"
    return f"{s} {unit}".strip()


class ClientSession:
    """Per-client explorer state, GUI, scene nodes and plots."""

    def __init__(self, app: ExplorerServer, client: viser.ClientHandle, scenario: Scenario):
        self.app = app
        self.client = client
        self.initial = scenario
        self.scenario = scenario
        self.display = DisplayOptions()
        self._lock = threading.RLock()
        # Controls set by the code run their callbacks at once, in the setting thread: a
        # per-thread depth tells those apart, so that a student's input handled on another
        # thread meanwhile is never taken for one (and dropped).
        self._sync_local = threading.local()
        self._serial = 0
        self._closed = False
        self._last_plot_time = 0.0
        self._last_static_key: Any = None
        self._last_equations: Any = None
        self._last_colorbar: Any = None
        self._last_legend: Any = None
        self._nodes: dict[str, tuple[Any, str, Any]] = {}
        self._sent: dict[str, Any] = {}  # the last values sent per node, to skip unchanged ones
        self._plots: dict[str, Any] = {}
        self._sweep_cache: dict[str, tuple[Any, Any]] = {}
        self._presets: list[PresetEntry] = []
        self._chi_gamma = 0.0  # camber ratio ϕγ/ϕ kept while the classic controls set the total ϕ
        self.renders = 0
        self.last_result: Any = None
        self.last_run: Any = None
        self.last_rendered_serial = -1
        self._build_gui()
        self._set_camera()
        self.worker = LatestValueWorker(self._render, name=f"patchviz-client-{client.client_id}")
        self._submit(interactive=False)

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Stop the worker and drop references (the client's GUI and scene go with it)."""
        self._closed = True
        self.transient.close()
        self.export.close()
        self.worker.stop()
        self._nodes.clear()
        self._sent.clear()
        self._plots.clear()
        self._sweep_cache.clear()
        self.h = {}

    def _set_camera(self) -> None:
        a = self.scenario.tyre.a
        # from the right of the tyre (book +y), a little behind and above: the direction of
        # motion x runs to the right of the screen; far enough to take in the wheel outline
        # (drawn with radius min(Rr, 1.2 a), up to 2.4 a tall) above the patch
        self.client.camera.position = (-1.3 * a, -3.6 * a, 2.9 * a)
        self.client.camera.look_at = (0.0, 0.0, 0.45 * a)

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.client.gui
        self.h: dict[str, Any] = {}
        h = self.h
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        self._title = gui.add_markdown(self._title_md())
        self._readout = gui.add_html(self._readout_html(None))
        self._legend = gui.add_html("")
        self._colorbar = gui.add_image(np.zeros((24, 256, 4), dtype=np.uint8))
        self._colorbar_ticks = gui.add_markdown("")
        self._factors = gui.add_markdown("")
        tabs = gui.add_tab_group()

        with tabs.add_tab("Explore", viser.Icon.ADJUSTMENTS):
            h["theory"] = gui.add_dropdown(
                "Theory", tuple(THEORY_LABELS.values()), initial_value=THEORY_LABELS["classic"]
            )
            with gui.add_folder("Slip"):
                h["definition"] = gui.add_dropdown(
                    "Slip definition",
                    tuple(DEFINITION_LABELS.values()),
                    initial_value=DEFINITION_LABELS["theoretical"],
                )
                h["sigma_x"] = gui.add_slider("σx longitudinal (-)", -0.9, 0.9, 0.005, 0.0)
                h["sigma_y"] = gui.add_slider("σy lateral (-)", -0.9, 0.9, 0.005, 0.0)
                h["kappa_x"] = gui.add_slider("κx longitudinal (-)", -0.9, 0.9, 0.005, 0.0)
                h["alpha_deg"] = gui.add_slider("α slip angle (deg)", -45.0, 45.0, 0.1, 0.0)
                h["phi"] = gui.add_slider("ϕ spin (1/m)", -40.0, 40.0, 0.1, 0.0)
                h["phi_gamma"] = gui.add_slider("ϕγ camber spin (1/m)", -40.0, 40.0, 0.01, 0.0)
                h["gamma_deg"] = gui.add_slider("γ camber (deg)", -GAMMA_MAX_DEG, GAMMA_MAX_DEG, 0.5, 0.0)
                h["phi_psi"] = gui.add_slider("ϕψ turn spin (1/m)", -40.0, 40.0, 0.01, 0.0)
            with gui.add_folder("Friction and load"):
                h["mu"] = gui.add_slider("μ friction (-)", 0.1, 2.0, 0.01, 1.0)
                h["mu_inf"] = gui.add_checkbox("μ = ∞ (vanishing sliding)", False)
                h["Fz"] = gui.add_slider("Fz load (N)", 500.0, 10000.0, 50.0, 3000.0)
            self._plot_folder = gui.add_folder("Plots")
            with self._plot_folder:
                self._build_plots()
            h["reset"] = gui.add_button("Reset", icon=viser.Icon.REFRESH)

        with tabs.add_tab("Tyre", viser.Icon.CIRCLE):
            with gui.add_folder("Contact patch"):
                h["shape"] = gui.add_dropdown(
                    "Shape", ("rectangular", "elliptical"), initial_value="rectangular"
                )
                h["thin"] = gui.add_checkbox("Thin tyre (line model, Sect. 3.4)", False)
                h["a"] = gui.add_slider("a half-length (m)", 0.02, 0.2, 0.001, 0.075)
                h["b"] = gui.add_slider("b half-width (m)", 0.01, 0.2, 0.001, 0.05)
            with gui.add_folder("Tread"):
                h["stiff_mode"] = gui.add_dropdown(
                    "Stiffness given as", STIFFNESS_LABELS, initial_value=STIFFNESS_LABELS[0]
                )
                h["C_sigma"] = gui.add_number(
                    "Cσ slip stiffness (N)", 3.0e4, min=1.0e2, max=1.0e7, step=100.0
                )
                h["k"] = gui.add_number("k tread stiffness (N/m³)", 2.67e7, min=1.0e4, max=1.0e11, step=1.0e5)
                h["aniso"] = gui.add_slider("ky/kx anisotropy (-)", 0.25, 4.0, 0.05, 1.0)
            with gui.add_folder("Carcass (transients)"):
                h["compliant"] = gui.add_checkbox("Compliant carcass", False)
                h["Cx"] = gui.add_number("C′x longitudinal (N/m)", 6.0e5, min=1.0e3, max=1.0e8, step=1.0e4)
                h["Cy"] = gui.add_number("C′y lateral (N/m)", 2.4e5, min=1.0e3, max=1.0e8, step=1.0e4)
            with gui.add_folder("Wheel (camber)"):
                h["Rr"] = gui.add_number("Rr rolling radius (m)", 0.3, min=0.05, max=2.0, step=0.01)
                h["eps_gamma"] = gui.add_slider("εγ camber reduction (-)", 0.0, 0.95, 0.01, 0.0)
            with gui.add_folder("Solver"):
                h["method"] = gui.add_dropdown("Method", tuple(METHOD_LABELS.values()), initial_value="auto")
                h["n_xi"] = gui.add_slider("grid n_ξ (cells per row)", 10, 400, 10, 100)
                h["n_eta"] = gui.add_slider("grid n_η (rows)", 2, 160, 2, 40)

        with tabs.add_tab("Display", viser.Icon.EYE):
            h["quantity"] = gui.add_dropdown(
                "Surface", tuple(QUANTITY_LABELS.values()), initial_value=QUANTITY_LABELS["qt"]
            )
            h["show_bound"] = gui.add_checkbox("Friction bound μqz", True)
            h["show_pressure"] = gui.add_checkbox("Pressure qz", False)
            h["show_bristles"] = gui.add_checkbox("Bristles (root → tip)", True)
            h["magnification"] = gui.add_slider("Bristle magnification (0 = auto)", 0.0, 500.0, 1.0, 0.0)
            h["show_edges"] = gui.add_checkbox("Edges", True)
            h["show_vectors"] = gui.add_checkbox("Force Ft and moment Mz", True)
            h["show_trajectories"] = gui.add_checkbox("Trajectories and Cγ (exact theory)", True)
            h["show_domains"] = gui.add_checkbox("Domains P1, P2, P3 (exact theory)", True)
            h["show_wheel"] = gui.add_checkbox("Wheel outline (tilted by γ, turned by α)", True)
            h["opacity"] = gui.add_slider("Surface opacity", 0.2, 1.0, 0.05, 1.0)

        self.transient = TransientPanel(self, tabs.add_tab("Transient", viser.Icon.PLAYER_PLAY))
        self.export = ExportPanel(self, tabs.add_tab("Export", viser.Icon.DOWNLOAD))

        with tabs.add_tab("Presets", viser.Icon.FOLDER):
            self._presets = list_presets(self.app.preset_dirs)
            labels = tuple(p.label for p in self._presets) or ("default",)
            h["preset"] = gui.add_dropdown("Preset", labels, initial_value=labels[0])
            self._note = gui.add_markdown(self._note_md())
            h["preset_name"] = gui.add_text("Name for saving", "my_scenario")
            h["save"] = gui.add_button("Save preset", icon=viser.Icon.DEVICE_FLOPPY)

        with tabs.add_tab("Equations", viser.Icon.MATH):
            self._equations = gui.add_markdown("", image_root=EQUATION_DIR)

        for name in (
            "sigma_x", "sigma_y", "kappa_x", "alpha_deg", "phi", "phi_gamma", "gamma_deg", "phi_psi", "mu",
            "Fz", "a", "b", "aniso", "eps_gamma", "n_xi", "n_eta", "magnification", "opacity",
        ):  # fmt: skip
            h[name].on_update(self._callback(name, interactive=True))
        for name in (
            "theory", "definition", "mu_inf", "shape", "thin", "stiff_mode", "C_sigma", "k", "Rr", "method",
            "quantity", "compliant", "Cx", "Cy",
            "show_bound", "show_pressure", "show_bristles", "show_edges", "show_vectors",
            "show_trajectories", "show_domains", "show_wheel",
        ):  # fmt: skip
            h[name].on_update(self._callback(name, interactive=False))
        h["preset"].on_update(self._on_preset)
        h["save"].on_click(self._on_save)
        h["reset"].on_click(self._on_reset)
        self._sync_controls()

    def _build_plots(self) -> None:
        gui = self.client.gui
        empty = (np.array([0.0, 1.0]), np.array([0.0, 0.0]))
        for key in (
            "friction_circle",
            "lateral_Fy",
            "lateral_Mz",
            "longitudinal_Fx",
            "longitudinal_Mz",
            "gough",
            "spin_Fy",
            "spin_Mz",
        ):
            scales = {
                "x": {"time": False, "auto": False, "range": (0.0, 1.0)},
                "y": {"auto": False, "range": (-1.0, 1.0)},
            }
            self._plots[key] = gui.add_uplot(
                data=empty, series=({"label": "x"}, {"label": "y"}), aspect=1.3, scales=scales,
                visible=not key.startswith("spin"),
            )  # fmt: skip
        self._plot_series_count: dict[str, int] = {}

    def _callback(self, name: str, interactive: bool):
        def cb(event: viser.GuiEvent) -> None:
            if self._syncing or self._closed:
                return
            self._on_control(name, interactive)

        return cb

    # ------------------------------------------------------------------ state <-> controls
    def _definition(self) -> str:
        return LABEL_TO_DEFINITION.get(self.h["definition"].value, "theoretical")

    def _theory(self) -> str:
        return LABEL_TO_THEORY.get(self.h["theory"].value, "classic")

    def _spin_values(self, changed: str) -> dict[str, float]:
        """The spin keys of theoretical or practical slips from the controls: camber spin ϕγ and
        turn spin ϕψ (1.7) with the exact theory; the total ϕ with the classic one, split with
        the last camber ratio χγ = ϕγ/ϕ (1.8). A switch of theory keeps the current spins."""
        h = self.h
        if changed == "theory":
            s = self.scenario.slip
            return {"phi": s.phi} if s.phi_gamma == 0.0 else {"phi_gamma": s.phi_gamma, "phi_psi": s.phi_psi}
        if self._theory() == "exact":
            return {"phi_gamma": h["phi_gamma"].value, "phi_psi": h["phi_psi"].value}
        phi = float(h["phi"].value)
        if self._chi_gamma == 0.0:
            return {"phi": phi}
        return {"phi_gamma": self._chi_gamma * phi, "phi_psi": (1.0 - self._chi_gamma) * phi}

    def _controls_to_dict(self, changed: str) -> dict[str, Any]:
        """The scenario dict the controls describe (not yet validated)."""
        h = self.h
        d = copy.deepcopy(self.scenario.to_dict())
        definition = self._definition()
        if changed == "definition":
            slip = self._convert_slip(definition)
        elif definition == "theoretical":
            slip = {"sigma_x": h["sigma_x"].value, "sigma_y": h["sigma_y"].value}
            slip.update(self._spin_values(changed))
        elif definition == "practical":
            slip = {"kappa_x": h["kappa_x"].value, "alpha_deg": h["alpha_deg"].value}
            slip.update(self._spin_values(changed))
        else:
            slip = {
                "kappa_x": h["kappa_x"].value, "alpha_deg": h["alpha_deg"].value,
                "gamma_deg": h["gamma_deg"].value, "phi_psi": h["phi_psi"].value,
            }  # fmt: skip
        d["slip"] = {"definition": definition, **{k: float(v) for k, v in slip.items()}}
        shape = h["shape"].value
        a, b = float(h["a"].value), float(h["b"].value)
        thin = bool(h["thin"].value)
        tyre: dict[str, Any] = {
            "shape": shape, "a": a, "b": b, "Fz": float(h["Fz"].value),
            "mu": math.inf if h["mu_inf"].value else float(h["mu"].value),
            "Rr": float(h["Rr"].value), "eps_gamma": float(h["eps_gamma"].value), "thin": thin,
        }  # fmt: skip
        ratio = float(h["aniso"].value)
        by_cs = h["stiff_mode"].value == STIFFNESS_LABELS[0]
        if abs(ratio - 1.0) < 1e-12:
            if by_cs:
                tyre["C_sigma"] = float(h["C_sigma"].value)
            else:
                tyre["k"] = float(h["k"].value)
        else:
            kx = (
                float(h["C_sigma"].value) / (area_factor(shape, thin) * a * a * b)
                if by_cs
                else float(h["k"].value)
            )
            tyre["kx"], tyre["ky"] = kx, kx * ratio
        if h["compliant"].value:
            tyre["Cx"], tyre["Cy"] = float(h["Cx"].value), float(h["Cy"].value)
        d["tyre"] = tyre
        d["solve"] = {
            "theory": self._theory(),
            "method": LABEL_TO_METHOD.get(h["method"].value, "auto"),
            "grid": [int(h["n_xi"].value), int(h["n_eta"].value)],
        }
        return d

    def _convert_slip(self, definition: str) -> dict[str, float]:
        """The current operating point expressed in another slip definition (1.9)-(1.12)."""
        s, t = self.scenario.slip, self.scenario.tyre
        spin = {"phi": s.phi} if s.phi_gamma == 0.0 else {"phi_gamma": s.phi_gamma, "phi_psi": s.phi_psi}
        if definition == "theoretical":
            return {"sigma_x": s.sigma_x, "sigma_y": s.sigma_y, **spin}
        sx = min(s.sigma_x, 0.95)
        kx, ky = slips.theoretical_to_practical(sx, s.sigma_y)
        alpha = math.degrees(math.atan(float(ky)))
        if definition == "practical":
            return {"kappa_x": float(kx), "alpha_deg": alpha, **spin}
        limit = (1.0 - t.eps_gamma) / t.Rr * math.sin(math.radians(GAMMA_MAX_DEG))
        pg = max(-limit, min(limit, s.phi_gamma))
        gamma = math.degrees(float(slips.camber_from_spin(pg, t.Rr, t.eps_gamma)))
        return {"kappa_x": float(kx), "alpha_deg": alpha, "gamma_deg": gamma, "phi_psi": s.phi - pg}

    def _display_from_controls(self) -> DisplayOptions:
        h = self.h
        mag = float(h["magnification"].value)
        return replace(
            self.display,
            quantity=LABEL_TO_QUANTITY.get(h["quantity"].value, "qt"),
            show_bound=bool(h["show_bound"].value),
            show_pressure=bool(h["show_pressure"].value),
            show_bristles=bool(h["show_bristles"].value),
            bristle_magnification=None if mag <= 0.0 else mag,
            show_edges=bool(h["show_edges"].value),
            show_vectors=bool(h["show_vectors"].value),
            show_trajectories=bool(h["show_trajectories"].value),
            show_domains=bool(h["show_domains"].value),
            show_wheel=bool(h["show_wheel"].value),
            surface_opacity=float(h["opacity"].value),
        )

    def _sync_controls(self, since: float | None = None) -> None:
        """Set every control from the current state (callbacks are ignored meanwhile). With
        ``since`` (a ``time.time()``), a control the student changed after that moment keeps the
        student's value: its own callback, queued behind this one, applies it."""
        h, scn = self.h, self.scenario
        self._sync_local.since = since
        self._sync_local.depth = getattr(self._sync_local, "depth", 0) + 1
        try:
            s, t = scn.slip, scn.tyre
            vals = dict(s.values)
            self._put(h["definition"], DEFINITION_LABELS[s.definition])
            self._put(h["theory"], THEORY_LABELS.get(scn.solve.theory, THEORY_LABELS["classic"]))
            if s.phi != 0.0:
                self._chi_gamma = s.phi_gamma / s.phi
            elif s.phi_gamma == 0.0:
                self._chi_gamma = 0.0
            th = {"sigma_x": s.sigma_x, "sigma_y": s.sigma_y, "phi": s.phi, "phi_gamma": s.phi_gamma,
                  "phi_psi": s.phi_psi}  # fmt: skip
            conv = self._convert_slip("geometrical") if s.definition != "geometrical" else {}
            for key in SLIP_CONTROLS:
                if key in vals:
                    v = vals[key]
                elif key == "alpha_deg" and "alpha" in vals:
                    v = math.degrees(vals["alpha"])
                elif key == "alpha_deg" and "kappa_y" in vals:
                    v = math.degrees(math.atan(vals["kappa_y"]))
                elif key == "gamma_deg" and "gamma" in vals:
                    v = math.degrees(vals["gamma"])
                elif key in th:
                    v = th[key]
                else:
                    v = conv.get(key, 0.0)
                self._set_clamped(h[key], v)
            self._set_clamped(h["mu"], t.mu if math.isfinite(t.mu) else 1.0)
            self._put(h["mu_inf"], not math.isfinite(t.mu))
            self._set_clamped(h["Fz"], t.Fz)
            self._put(h["shape"], t.shape)
            self._put(h["thin"], t.thin)
            self._set_clamped(h["a"], t.a)
            self._set_clamped(h["b"], t.b)
            spec = scn.tyre_spec
            if "k" in spec:
                self._put(h["stiff_mode"], STIFFNESS_LABELS[1])
            elif "C_sigma" in spec:
                self._put(h["stiff_mode"], STIFFNESS_LABELS[0])
            self._put(h["C_sigma"], float(t.C_sigma_x))
            self._put(h["k"], float(t.kx))
            self._set_clamped(h["aniso"], t.ky / t.kx)
            self._put(h["compliant"], not t.rigid_carcass)
            if not t.rigid_carcass:
                self._put(h["Cx"], float(t.Cx))
                self._put(h["Cy"], float(t.Cy))
            self._put(h["Rr"], float(t.Rr))
            self._set_clamped(h["eps_gamma"], t.eps_gamma)
            self._put(h["method"], METHOD_LABELS.get(scn.solve.method, "auto"))
            self._set_clamped(h["n_xi"], scn.solve.grid[0])
            self._set_clamped(h["n_eta"], scn.solve.grid[1])
            self._update_visibility()
            self._title.content = self._title_md()
            if hasattr(self, "_note"):
                self._note.content = self._note_md()
        finally:
            self._sync_local.depth -= 1
            self._sync_local.since = None

    @property
    def _syncing(self) -> bool:
        """True while this thread sets controls from the code (their callbacks are ignored)."""
        return getattr(self._sync_local, "depth", 0) > 0

    @contextlib.contextmanager
    def syncing(self):  # noqa: ANN201 - a context manager
        """Set controls from the code: their callbacks, which run in this thread, are ignored.
        Input from the browser handled meanwhile on other threads is not."""
        self._sync_local.depth = getattr(self._sync_local, "depth", 0) + 1
        try:
            yield
        finally:
            self._sync_local.depth -= 1

    def _put(self, handle: Any, value: Any) -> None:
        """``handle.value = value``, unless the student changed the control after the state
        being shown was read (see :meth:`_sync_controls`)."""
        since = getattr(self._sync_local, "since", None)
        if since is not None and handle.update_timestamp > since and handle.value != value:
            return
        handle.value = value

    def _set_clamped(self, handle: Any, value: float) -> None:
        lo, hi = getattr(handle, "min", None), getattr(handle, "max", None)
        v = float(value)
        if lo is not None and hi is not None:
            v = min(max(v, lo), hi)
        if isinstance(handle.value, int) and not isinstance(handle.value, bool):
            v = int(round(v))
        self._put(handle, v)

    def _update_visibility(self) -> None:
        h = self.h
        d = self._definition()
        h["sigma_x"].visible = h["sigma_y"].visible = d == "theoretical"
        h["kappa_x"].visible = h["alpha_deg"].visible = d != "theoretical"
        ex = self._theory() == "exact"
        h["phi"].visible = d != "geometrical" and not ex
        h["phi_gamma"].visible = d != "geometrical" and ex
        h["gamma_deg"].visible = d == "geometrical"
        h["phi_psi"].visible = d == "geometrical" or ex
        cs = h["stiff_mode"].value == STIFFNESS_LABELS[0]
        h["C_sigma"].visible = cs
        h["k"].visible = not cs
        h["mu"].disabled = bool(h["mu_inf"].value)
        h["Cx"].visible = h["Cy"].visible = bool(h["compliant"].value)
        h["b"].disabled = False

    # ------------------------------------------------------------------ events
    def _notify_error(self, title: str, exc: Exception) -> None:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        self.client.add_notification(title, msg, color="red", auto_close_seconds=8.0)

    def _on_control(self, name: str, interactive: bool) -> None:
        with self._lock:
            read_at = time.time()  # the controls are read now (viser stamps updates with time.time)
            try:
                if name in ("quantity", "show_bound", "show_pressure", "show_bristles", "magnification",
                            "show_edges", "show_vectors", "opacity", "show_trajectories", "show_domains",
                            "show_wheel"):  # fmt: skip
                    self.display = self._display_from_controls()
                    self._submit(interactive)
                    return
                d = self._controls_to_dict(name)
                scn = scenario_from_dict(d)
                if scn.solve.theory == "exact":  # thin tyre, or Cγ inside the patch (5.27)
                    exact.check_admissible(scn.tyre, scn.slip.phi_gamma)
            except ValueError as exc:
                self._notify_error("Invalid input", exc)
                self._sync_controls(since=read_at)  # the last valid state stays on screen
                return
            self.scenario = scn
            if name in ("definition", "stiff_mode", "mu_inf", "shape", "thin", "theory"):
                self._sync_controls(since=read_at)
            self._submit(interactive)

    def _on_preset(self, event: viser.GuiEvent) -> None:
        if self._syncing or self._closed:
            return
        label = self.h["preset"].value
        entry = next((p for p in self._presets if p.label == label), None)
        with self._lock:
            try:
                if entry is None:
                    raise ValueError(f"preset {label!r} is not available")
                scn = load_preset(entry)
            except (ValueError, OSError) as exc:
                self._notify_error("Preset not loaded", exc)
                return
            self.scenario = scn
            self._sync_controls()
            self.transient.sync_from(scn)
            self._set_camera()
            self._submit(False)

    def _on_save(self, event: viser.GuiEvent) -> None:
        name = str(self.h["preset_name"].value)
        try:
            scn = self.scenario.with_meta(title=name, description="Saved from the patchviz explorer.")
            path = save_user_preset(scn, name)
        except (ValueError, OSError) as exc:
            self._notify_error("Preset not saved", exc)
            return
        self._presets = list_presets(self.app.preset_dirs)
        with self.syncing():
            self.h["preset"].options = tuple(p.label for p in self._presets)
        self.client.add_notification("Preset saved", str(path), color="green", auto_close_seconds=5.0)

    def _on_reset(self, event: viser.GuiEvent) -> None:
        with self._lock:
            self.scenario = self.initial
            self.display = DisplayOptions()
            with self.syncing():
                h = self.h
                h["quantity"].value = QUANTITY_LABELS["qt"]
                h["show_bound"].value, h["show_pressure"].value, h["show_bristles"].value = True, False, True
                h["show_edges"].value, h["show_vectors"].value = True, True
                for k in ("show_trajectories", "show_domains", "show_wheel"):
                    h[k].value = True
                h["magnification"].value, h["opacity"].value = 0.0, 1.0
            self._sync_controls()
            self._set_camera()
            self._submit(False)

    def _submit(self, interactive: bool) -> None:
        self._serial += 1
        try:
            tr = self.transient.request(self.scenario)
        except ValueError as exc:
            self._notify_error("Transient not run", exc)
            tr = TransientRequest(False, None, 0.0)
        self.worker.submit(Request(self.scenario, self.display, self._serial, tr), interactive=interactive)

    # ------------------------------------------------------------------ rendering (worker thread)
    def _render(self, req: Request, coarse: bool) -> None:
        if self._closed:
            return
        if req.transient.on:
            self._render_transient(req, coarse)
            return
        scn = req.scenario
        n_xi, n_eta = scn.solve.grid
        load = render_load()  # other clients waiting to render: frames get cheaper while they queue
        cg = BUSY_GRID if load >= BUSY_WAITING else COARSE_GRID
        if coarse and (n_xi > cg[0] or n_eta > cg[1]):
            scn = scn.with_solve(grid=[min(n_xi, cg[0]), min(n_eta, cg[1])])
        try:
            result = api.solve(scn)
            scene = build_patch_scene(result, req.display, camber=_camber(scn))
        except ValueError as exc:
            self._notify_error("Cannot solve", exc)
            return
        static_key = (scn.tyre, req.display)
        static = build_static_scene(scn.tyre, req.display) if static_key != self._last_static_key else None
        now = time.monotonic()
        do_plots = (not coarse) or (now - self._last_plot_time >= PLOT_INTERVAL * (1 + load))
        plots = None
        if do_plots:
            try:
                # the exact theory's sweeps take a while: let other clients render meanwhile
                long = req.scenario.solve.theory == "exact"
                with gate_released() if long else contextlib.nullcontext():
                    plots = self._plot_data(req.scenario, result, coarse)
            except ValueError as exc:  # a sweep the theory does not admit: keep the old plots
                log.info("plots not updated: %s", exc)
        eq_key = (result.model, scn.tyre.shape, scn.tyre.thin)
        with self.client.atomic():
            if static is not None:
                self._write_scene(static, prefix="/road")
                self._last_static_key = static_key
            self._write_scene(scene, prefix="/patch")
            self._readout.content = self._readout_html(result, scn)
            self._write_legend(scene)
            if plots is not None:
                self._write_plots(plots)
                self._last_plot_time = now
            if eq_key != self._last_equations:
                self._equations.content = self._equations_md(result)
                self._last_equations = eq_key
        self.client.flush()
        self.last_result = result
        self.last_rendered_serial = req.serial
        self.renders += 1

    def _render_transient(self, req: Request, coarse: bool) -> None:
        """Transient mode: the run (recomputed only when an input changed) and its state at s̄."""
        tscn = req.transient.scenario
        n_xi, n_eta = tscn.solve.grid
        if coarse and (n_xi > COARSE_GRID[0] or n_eta > COARSE_GRID[1]):
            tscn = tscn.with_solve(grid=[min(n_xi, COARSE_GRID[0]), min(n_eta, COARSE_GRID[1])])
        panel = self.transient
        try:
            with gate_released():  # a new run may take a while: let other clients render
                run, new = panel.ensure_run(tscn)
            snap = panel.snapshot(run, req.transient.s_bar)
            if snap is None:  # no full contact patch: show the steady state of the slips
                snap = api.solve(tscn)
            scene = build_patch_scene(snap, req.display, camber=_camber(tscn))
            plots = panel.plot_updates(run, req.transient.s_bar)
        except ValueError as exc:
            self._notify_error("Cannot run the transient", exc)
            return
        static_key = (tscn.tyre, req.display)
        static = build_static_scene(tscn.tyre, req.display) if static_key != self._last_static_key else None
        with self.client.atomic():
            if static is not None:
                self._write_scene(static, prefix="/road")
                self._last_static_key = static_key
            self._write_scene(scene, prefix="/patch")
            self._readout.content = self._readout_html(snap, tscn)
            self._write_legend(scene)
            panel.write_plots(plots)
            panel.readout.content = panel.readout_md(run, req.transient.s_bar)
        self.client.flush()
        self.last_result = snap
        self.last_run = run
        self.last_rendered_serial = req.serial
        self.renders += 1

    def _write_scene(self, scene: SceneData, prefix: str) -> None:
        api_ = self.client.scene
        seen = set()
        for name, m in scene.meshes.items():
            seen.add(name)
            old = self._nodes.get(name)
            if m.vertex_colors is not None:
                tm = trimesh.Trimesh(m.vertices, m.faces, vertex_colors=m.vertex_colors, process=False)
                if old is not None:
                    old[0].remove()
                handle = api_.add_mesh_trimesh(name, tm, cast_shadow=False, receive_shadow=False)
                self._nodes[name] = (handle, "trimesh", None)
            else:
                sig = (m.faces.shape, m.color, round(m.opacity, 4))
                if old is not None and old[1] == "simple" and old[2] == sig:
                    old[0].vertices = m.vertices
                else:
                    if old is not None:
                        old[0].remove()
                    handle = api_.add_mesh_simple(
                        name, m.vertices, m.faces, color=tuple(int(c) for c in m.color), opacity=m.opacity,
                        side="double" if m.double_sided else "front", flat_shading=False,
                        cast_shadow=False, receive_shadow=False,
                    )  # fmt: skip
                    self._nodes[name] = (handle, "simple", sig)
        for name, ln in scene.lines.items():
            seen.add(name)
            old = self._nodes.get(name)
            if old is not None and old[1] == "lines":  # update in place: no new handle
                handle = old[0]
                last = self._sent.get(name)  # skip unchanged arrays (most edges do not move)
                if last is None or not np.array_equal(last[0], ln.points):
                    handle.points = ln.points
                if last is None or not np.array_equal(last[1], ln.colors):
                    handle.colors = ln.colors
                self._sent[name] = (ln.points, ln.colors)
                if old[2] != ln.thickness:
                    handle.thickness = ln.thickness
                self._nodes[name] = (handle, "lines", ln.thickness)
                continue
            if old is not None:
                old[0].remove()
            handle = api_.add_line_segments(
                name, ln.points, ln.colors, thickness=ln.thickness, thickness_units="screen"
            )
            self._nodes[name] = (handle, "lines", ln.thickness)
            self._sent[name] = (ln.points, ln.colors)
        for name, lb in scene.labels.items():
            seen.add(name)
            old = self._nodes.get(name)
            pos = tuple(float(c) for c in lb.position)
            if old is not None and old[1] == "label":
                if old[2] != lb.text:
                    old[0].text = lb.text
                if self._sent.get(name) != pos:
                    old[0].position = pos
                    self._sent[name] = pos
                self._nodes[name] = (old[0], "label", lb.text)
                continue
            if old is not None:
                old[0].remove()
            handle = api_.add_label(name, lb.text, position=pos)
            self._nodes[name] = (handle, "label", lb.text)
            self._sent[name] = pos
        for name in [n for n in self._nodes if n.startswith(prefix) and n not in seen]:
            self._nodes.pop(name)[0].remove()
            self._sent.pop(name, None)

    def _write_legend(self, scene: SceneData) -> None:
        items = "".join(
            f'<span style="white-space:nowrap;margin-right:0.8em"><span style="display:inline-block;'
            f"width:0.9em;height:0.9em;background:{html.escape(c)};margin-right:0.3em;"
            f'vertical-align:middle;border-radius:2px"></span>{html.escape(t)}</span> '
            for t, c in scene.legend
        )
        legend = f'<div style="font-size:0.85em;line-height:1.8">{items}</div>'
        if legend != self._last_legend:
            self._legend.content = legend
            self._last_legend = legend
        cb = scene.colorbar
        if cb is not None:
            ticks = " · ".join(lbl for _, lbl in cb.ticks)
            key = (cb.image.shape, hash(cb.image.tobytes()), cb.title, cb.unit, ticks)
            if key != self._last_colorbar:  # re-encode the PNG only when it changes
                self._colorbar.image = cb.image
                self._colorbar_ticks.content = f"**{cb.title}** ({cb.unit}): {ticks}"
                self._last_colorbar = key
        info = scene.info
        parts = []
        if "magnification" in info:
            parts.append(f"bristles ×{info['magnification']:.0f}")
        if "height_scale" in info:
            parts.append(f"stress height {info['height_scale'] * 1e6:.3g} mm/MPa")
        self._factors.content = ", ".join(parts)

    # ------------------------------------------------------------------ plots
    def _plot_data(self, scn: Scenario, result: Any, coarse: bool) -> dict[str, Any]:
        """Plot data from the cached sweeps. With the exact theory (Ch. 5) the sweeps run on a
        coarser grid with fewer points (they trace every node's trajectory), and the friction
        circle and the Mz-σx plot overlay the classic theory's curves (dashed), as in Figs. 5.3
        and 5.4; each family is cached per tyre, theory and spin (the swept keys excluded)."""
        ex = scn.solve.theory == "exact"
        n_xi, n_eta = scn.solve.grid
        if ex:
            grid = PLOT_GRID_EXACT_INTERACTIVE if coarse else PLOT_GRID_EXACT_REST
            n_pts = PLOT_N_EXACT if coarse else PLOT_N_EXACT_REST
        else:
            grid, n_pts = (PLOT_GRID_INTERACTIVE if coarse else PLOT_GRID_REST), PLOT_N
        pscn = scn.with_solve(grid=[min(n_xi, grid[0]), min(n_eta, grid[1])])
        cgrid = PLOT_GRID_INTERACTIVE if coarse else PLOT_GRID_REST
        cscn = scn.with_solve(theory="classic", grid=[min(n_xi, cgrid[0]), min(n_eta, cgrid[1])])
        d = scn.slip.definition
        pdef = "theoretical" if d == "theoretical" else "geometrical"
        vals = dict(scn.slip.values)
        s = scn.slip
        if pdef == "theoretical":
            lon, lat = s.sigma_x, s.sigma_y
            lat_marker = lat
        else:
            lon = vals.get("kappa_x", 0.0)
            lat = vals.get("alpha_deg", math.degrees(vals.get("alpha", math.atan(vals.get("kappa_y", 0.0)))))
            lat_marker = lat
        Fx, Fy, Mz = float(result.Fx), float(result.Fy), float(result.Mz)
        ref_lat = reference_values(lat, (0.05, 0.1, 0.2) if pdef == "theoretical" else (3.0, 6.0, 12.0))
        ref_lon = reference_values(lon, (0.0, 0.1, 0.2))
        out: dict[str, Any] = {}
        lats, lons = (lat, *ref_lat), (lon, *ref_lon)
        fc = self._sweep_cached(
            "fc", pscn, TRANSLATIONAL_KEYS, (pdef, lats, n_pts),
            lambda: sweeps.friction_circle(pscn, lateral=lats, definition=pdef, n=n_pts),
        )  # fmt: skip
        if ex:
            fc_c = self._sweep_cached(
                "fc_classic", cscn, TRANSLATIONAL_KEYS, (pdef, lats),
                lambda: sweeps.friction_circle(cscn, lateral=lats, definition=pdef, n=PLOT_N),
            )  # fmt: skip
            out["friction_circle"] = make_overlay_plot_data(fc, fc_c, marker=(Fx, Fy))
        else:
            out["friction_circle"] = make_plot_data(fc, marker=(Fx, Fy))
        fy, mz, gough = self._sweep_cached(
            "lat", pscn, TRANSLATIONAL_KEYS, (pdef, lons, n_pts),
            lambda: sweeps.lateral_curves(pscn, longitudinal=lons, definition=pdef, n=n_pts),
        )  # fmt: skip
        out["lateral_Fy"] = make_plot_data(fy, marker=(lat_marker, Fy))
        out["lateral_Mz"] = make_plot_data(mz, marker=(lat_marker, Mz))
        out["gough"] = make_plot_data(gough, marker=(Fy, Mz))
        fx, mzx = self._sweep_cached(
            "lon", pscn, TRANSLATIONAL_KEYS, (pdef, lats[:3], n_pts),
            lambda: _longitudinal_families(pscn, lats[:3], pdef, n_pts),
        )  # fmt: skip
        out["longitudinal_Fx"] = make_plot_data(fx, marker=(lon, Fx))
        if ex:
            _, mzx_c = self._sweep_cached(
                "lon_classic", cscn, TRANSLATIONAL_KEYS, (pdef, lats[:3]),
                lambda: _longitudinal_families(cscn, lats[:3], pdef, PLOT_N),
            )  # fmt: skip
            out["longitudinal_Mz"] = make_overlay_plot_data(mzx, mzx_c, marker=(lon, Mz))
        else:
            out["longitudinal_Mz"] = make_plot_data(mzx, marker=(lon, Mz))
        spin_active = abs(s.phi) > 0.0 or scn.tyre.thin
        if spin_active:
            phi_max = None
            if ex and d != "geometrical" and s.phi != 0.0 and s.phi_gamma != 0.0:
                # a swept total ϕ keeps χγ = ϕγ/ϕ: stay within |ϕγ| b < 1 (5.27)
                lim = 0.95 / (abs(s.phi_gamma / s.phi) * scn.tyre.b)
                top = 10.0 * scn.tyre.phi_cr if math.isfinite(scn.tyre.phi_cr) else 40.0
                phi_max = min(top, lim, max(abs(s.phi), 1e-9) * 1e3)
            n_spin = 2 * n_pts + 1
            sfy, smz = self._sweep_cached(
                "spin", pscn, SPIN_KEYS, (phi_max, n_spin),
                lambda: sweeps.spin_curves(pscn, phi_max=phi_max, n=n_spin),
            )  # fmt: skip
            key_val = vals.get("phi_psi", s.phi) if d == "geometrical" else s.phi
            out["spin_Fy"] = make_plot_data(sfy, marker=(key_val, Fy))
            out["spin_Mz"] = make_plot_data(smz, marker=(key_val, Mz))
        return out

    def _sweep_cached(
        self, name: str, scn: Scenario, swept: frozenset[str], params: tuple, compute: Any
    ) -> Any:
        """The curves of ``compute()``, reused while nothing they depend on has changed: the
        scenario without its swept slip keys (whose values are in ``params``) and without meta.
        Dragging σy then re-sweeps only the curves that depend on σy."""
        d = scn.to_dict()
        d.pop("meta", None)
        d["slip"] = {k: v for k, v in d["slip"].items() if k not in swept}
        key = (json.dumps(d, sort_keys=True, default=str), repr(params))
        hit = self._sweep_cache.get(name)
        if hit is not None and hit[0] == key:
            return hit[1]
        value = compute()
        self._sweep_cache[name] = (key, value)
        return value

    def _write_plots(self, plots: dict[str, Any]) -> None:
        for key, handle in self._plots.items():
            pd = plots.get(key)
            if pd is None:
                if handle.visible:
                    handle.visible = False
                continue
            kw = uplot_kwargs(pd)
            series = [dict(x) for x in kw["series"]]
            if len(series) > 1 and pd.marker_series_index != 0:
                series[1]["width"] = 3.5  # the curve through the current operating point
                series[1]["label"] = f"{series[1]['label']} (current)"
            data = tuple(np.asarray(a, dtype=np.float64) for a in kw["data"])
            sig = (
                tuple(x.get("label") for x in series),
                tuple(a.get("label") for a in kw["axes"]),
                kw["title"],
            )
            if self._plot_series_count.get(key) != sig:
                handle.series = tuple(series)
                handle.axes = tuple(kw["axes"])
                handle.title = kw["title"]
                self._plot_series_count[key] = sig
            handle.data = data
            handle.scales = kw["scales"]
            if not handle.visible:
                handle.visible = True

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
        if r is None:
            return "<div>solving…</div>"
        p = r.params
        rows = [
            ("Fx", _fmt(float(r.Fx), "N")), ("Fy", _fmt(float(r.Fy), "N")), ("Mz", _fmt(float(r.Mz), "N·m")),
            ("Ft/μFz", _fmt(float(r.Ft_over_muFz), "", 3)),
            ("adhesion", f"{100 * float(r.adhesion_fraction):.1f} % of area"),
            ("λad (centre)", _fmt(float(r.adhesion_length()) * 1000.0, "mm", 3)),
            ("trail tp", _fmt(float(r.trail) * 1000.0, "mm", 3)),
            ("σcr", _fmt(p.sigma_cr, "", 3)), ("ϕcr", _fmt(p.phi_cr, "1/m", 3)),
            ("route", f"{html.escape(r.method.replace('_', ' '))} ({html.escape(r.model)})"),
        ]  # fmt: skip
        if scn is not None:
            s = scn.slip
            gamma = _camber(scn)
            rows[-1:-1] = [
                ("theory", html.escape(THEORY_LABELS.get(scn.solve.theory, scn.solve.theory))),
                ("ϕγ camber spin", _fmt(s.phi_gamma, "1/m")), ("ϕψ turn spin", _fmt(s.phi_psi, "1/m")),
                ("γ camber", _fmt(math.degrees(gamma), "°", 3)),
            ]  # fmt: skip
            c = exact.cambering_centre(s.phi_gamma)
            if scn.solve.theory == "exact" and c is not None:
                rows.insert(-1, ("Cγ at y", _fmt(float(c[1]), "m", 3)))
        cells = "".join(
            f'<tr><td style="padding:1px 8px 1px 0;color:#555">{k}</td><td style="text-align:right;'
            f'font-variant-numeric:tabular-nums"><b>{v}</b></td></tr>'
            for k, v in rows
        )
        notes = "".join(  # what the solver decided, e.g. the ellipse condition of Sect. 5.1.3.2
            f'<div style="font-size:0.8em;color:#8a4b00">{html.escape(n)}</div>'
            for n in getattr(r, "notes", ())
        )
        return f'<table style="font-size:0.9em;width:100%">{cells}</table>{notes}'

    def _equations_md(self, r: Any) -> str:
        p = r.params
        model = r.model  # the exact theory's models have their own images
        if getattr(r, "theory", "classic") != "exact" and r.method == "numerical":
            model = "numerical"
        try:
            paths = equation_images(model, p.shape, p.thin)
        except (ValueError, KeyError, OSError):
            paths = []
        eqs = ", ".join(f"({e})" for e in r.equations)
        lines = [f"Route: **{r.method.replace('_', ' ')}** ({r.model}).", "", f"Equations used: {eqs}", ""]
        for path in paths:
            lines += [f"![{path.stem}]({path.name})", ""]
        return "\n".join(lines)
