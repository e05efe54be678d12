"""The transient mode of the explorer (book Ch. 4 and Ch. 6).

The panel defines the input (a step from the initial condition to the slips of the Explore tab),
the initial condition (undeformed, or the steady state of other slips), the run length and the
models; it shows a timeline with play/pause, single steps, a speed and scrubbing, against the
axis the "Timeline and plots against" control chooses (declared in the control table,
:mod:`patchviz.viz.controls`): s̄ = s/2a, the distance s (m) or the time t = s/Vr. The slider
and its readout are in that axis's unit; the panel keeps the position as s̄ internally. Only
changing an input recomputes the run; stepping and scrubbing show stored results.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from .. import api
from ..scenario import Scenario, scenario_from_dict
from ..viz.controls import time_axis_of
from ..viz.plots import LEGEND, MODEL_LABELS
from ..viz.viewplan import TimeAxis, make_time_axis

if TYPE_CHECKING:
    from .session import ClientSession

NEEDS_COMPLIANT = ("scp_full", "scp_semi", "scp_linear")
INITIAL_LABELS = ("undeformed", "steady state of the initial slips")
PROGRAM_LABELS = ("step at s = 0", "ramp", "sine")
SINE_SAMPLES = 241
PLAY_DT = 0.05  # s between playback frames
S_BAR_STEP = 0.005  # the timeline's step in s̄ (converted to the axis shown)


def _nice_step(x: float) -> float:
    """The power of ten at or below ``x`` (> 0): a slider step in the axis's unit."""
    return 10.0 ** math.floor(math.log10(x)) if x > 0 and math.isfinite(x) else S_BAR_STEP


@dataclass(frozen=True)
class TransientRequest:
    """The transient part of a render request."""

    on: bool
    scenario: Scenario | None  # the scenario with its [transient] section, None when off
    s_bar: float  # current s/2a
    time_axis: str = "s_bar"  # the axis of the timeline and the transient plots ("s_bar", "s", "t")


class TransientPanel:
    """GUI, state and rendering helpers of the transient mode for one client."""

    def __init__(self, session: ClientSession, tab: Any):
        self.session = session
        gui = session.client.gui
        h = self.h = {}
        self._playing = False
        self._play_thread: threading.Thread | None = None
        self._run: Any = None
        self._run_key: Any = None
        self._lock = threading.Lock()
        self._axis: TimeAxis = make_time_axis(session.scenario, "s_bar")  # the axis the timeline shows
        self._length = 3.0  # run length, s̄
        with tab:
            h["on"] = gui.add_checkbox("Transient mode", False)
            with gui.add_folder("Input and initial condition"):
                self._input_note = gui.add_markdown(
                    "Input: the slips of the *Explore* tab as a step at s = 0, a ramp from 0, or a sine of "
                    "that amplitude (a preset may bring its own input table)."
                )
                h["program"] = gui.add_dropdown(
                    "Input program", PROGRAM_LABELS, initial_value=PROGRAM_LABELS[0]
                )
                h["scale"] = gui.add_slider("ramp length or wavelength s/2a (-)", 0.1, 4.0, 0.05, 1.0)
                h["initial"] = gui.add_dropdown(
                    "Initial condition", INITIAL_LABELS, initial_value=INITIAL_LABELS[0]
                )
                h["sx0"] = gui.add_slider("initial σx (-)", -0.9, 0.9, 0.005, 0.0)
                h["sy0"] = gui.add_slider("initial σy (-)", -0.9, 0.9, 0.005, -0.1)
                h["phi0"] = gui.add_slider("initial ϕ (1/m)", -40.0, 40.0, 0.1, 0.0)
                h["length"] = gui.add_slider("run length s/2a (-)", 0.5, 8.0, 0.5, 3.0)
            with gui.add_folder("Models"):
                for name, label in MODEL_LABELS.items():
                    h[f"m_{name}"] = gui.add_checkbox(label, name in ("full_contact_patch", "two_regime"))
            with gui.add_folder("Timeline"):
                self.hint = gui.add_markdown("")
                session.widgets.build("Transient", session.state)  # the time axis (control table)
                h["s_bar"] = gui.add_slider(self._axis.label, 0.0, 3.0, S_BAR_STEP, 0.0)
                h["play"] = gui.add_button("Play / pause (space)", icon=viser.Icon.PLAYER_PLAY)
                h["back"] = gui.add_button("Step back (←)", icon=viser.Icon.PLAYER_TRACK_PREV)
                h["fwd"] = gui.add_button("Step forward (→)", icon=viser.Icon.PLAYER_TRACK_NEXT)
                h["speed"] = gui.add_slider("speed (s̄ per second)", 0.05, 2.0, 0.05, 0.25)
                self.readout = gui.add_markdown("")
            empty = (np.array([0.0, 1.0]), np.array([0.0, 0.0]))
            scales = {
                "x": {"time": False, "auto": False, "range": (0.0, 1.0)},
                "y": {"auto": False, "range": (-1.0, 1.0)},
            }
            self.plots = {
                k: gui.add_uplot(data=empty, series=({"label": "s"}, {"label": k}), aspect=1.6, scales=scales,
                                 legend=LEGEND)
                for k in ("Fx", "Fy", "Mz")
            }  # fmt: skip
            self._plot_sig: dict[str, Any] = {}
        for name in ("on", "program", "scale", "initial", "sx0", "sy0", "phi0", "length",
                     *(f"m_{m}" for m in MODEL_LABELS)):  # fmt: skip
            h[name].on_update(self._changed)
        h["s_bar"].on_update(self._scrubbed)
        h["play"].on_click(lambda _: self.toggle_play())
        h["back"].on_click(lambda _: self.step(-1))
        h["fwd"].on_click(lambda _: self.step(+1))
        self._commands = []
        for key, label, fn in (
            ("space", "Play / pause the transient", self.toggle_play),
            ("arrowright", "Step the transient forward", lambda: self.step(+1)),
            ("arrowleft", "Step the transient back", lambda: self.step(-1)),
        ):
            try:
                cmd = gui.add_command(label, hotkey=key)
                cmd.on_trigger(lambda _e, fn=fn: fn() if self.h["on"].value else None)
                self._commands.append(cmd)
            except Exception:  # the command palette is experimental in viser 1.1
                pass
        self._update_visibility()

    # ------------------------------------------------------------------ state
    @property
    def on(self) -> bool:
        return bool(self.h["on"].value)

    def models(self) -> list[str]:
        return [m for m in MODEL_LABELS if self.h[f"m_{m}"].value]

    @property
    def s_bar(self) -> float:
        """The timeline's position as s̄ = s/2a (the slider shows it in the axis's unit)."""
        return self._axis.to_s_bar(float(self.h["s_bar"].value))

    @property
    def axis(self) -> TimeAxis:
        """The axis the timeline shows."""
        return self._axis

    def _put_s_bar(self, v: float) -> None:
        """Set the slider to s̄ = ``v`` (clamped to the run), in the axis's unit (syncing mode)."""
        v = min(max(float(v), 0.0), self._length)
        with self.session.syncing():
            self.h["s_bar"].value = min(self._axis.of_s_bar(v), float(self.h["s_bar"].max))

    def _show_axis(self, axis: TimeAxis, length: float) -> None:
        """Show the timeline against ``axis`` over a run of ``length`` (s̄), keeping its position
        (call it under the session's lock)."""
        if axis == self._axis and length == self._length:
            return
        sb = min(self.s_bar, length)
        sl = self.h["s_bar"]
        with self.session.syncing():
            if sl.label != axis.label:
                sl.label = axis.label
            step = S_BAR_STEP if axis.key == "s_bar" else _nice_step(axis.of_s_bar(S_BAR_STEP))
            sl.step = step
            sl.precision = max(0, -int(math.floor(math.log10(step))))
            sl.max = axis.of_s_bar(length)
            self._axis, self._length = axis, float(length)
            sl.value = min(axis.of_s_bar(sb), float(sl.max))

    def transient_scenario(self, base: Scenario) -> Scenario:
        """``base`` with a [transient] section from the controls (validated)."""
        h = self.h
        models = self.models()
        if base.solve.theory == "exact" and not base.tyre.rigid_carcass and "full_contact_patch" in models:
            raise ValueError(
                "the exact theory's full contact patch transient (Sect. 5.1.2) assumes a rigid carcass, but "
                "the Tyre tab sets a compliant one (C′x, C′y); valid: untick 'Compliant carcass' or use the "
                "classic theory"
            )
        if base.tyre.rigid_carcass:
            models = [m for m in models if m not in NEEDS_COMPLIANT]
        if not models:
            raise ValueError(
                "no transient model to run: tick a model (the single contact point models need a "
                "compliant carcass, set in the Tyre tab)"
            )
        d = base.to_dict()
        t: dict[str, Any] = {
            "distance": float(h["length"].value) * 2.0 * base.tyre.a,
            "models": models,
            "n_out": 301,
        }
        if h["initial"].value == INITIAL_LABELS[1]:
            t["initial"] = "steady"
            t["initial_slip"] = {"sigma_x": float(h["sx0"].value), "sigma_y": float(h["sy0"].value),
                                 "phi": float(h["phi0"].value)}  # fmt: skip
        program = h["program"].value
        if program != PROGRAM_LABELS[0]:
            t["input"] = self._program_table(
                base, program, float(h["scale"].value) * 2.0 * base.tyre.a, t["distance"]
            )
        elif base.transient is not None and base.transient.input is not None:
            t["input"] = base.transient.input  # a preset's input program stays
        d["transient"] = t
        return scenario_from_dict(d)

    @staticmethod
    def _program_table(
        base: Scenario, program: str, length: float, distance: float
    ) -> dict[str, list[float]]:
        """[transient.input] for a ramp (0 at s = 0 to the slips at s = length) or a sine
        (amplitude = the slips, wavelength = length), in the keys of the scenario's slips."""
        values = dict(base.slip.values) or {"sigma_y": 0.0}
        if program == PROGRAM_LABELS[1]:
            return {"s": [0.0, length], **{k: [0.0, float(v)] for k, v in values.items()}}
        s_ = np.linspace(0.0, max(length, distance), SINE_SAMPLES)
        w = np.sin(2.0 * np.pi * s_ / length)
        return {"s": s_.tolist(), **{k: (float(v) * w).tolist() for k, v in values.items()}}

    def request(self, base: Scenario) -> TransientRequest:
        """The transient part of a render request (under the session's lock); the timeline is
        shown against the state's time axis first (its unit follows the axis and Vr)."""
        if not self.on:
            return TransientRequest(False, None, 0.0)
        tscn = self.transient_scenario(base)
        self._show_axis(make_time_axis(tscn, time_axis_of(self.session.state)), self._length)
        return TransientRequest(True, tscn, self.s_bar, self._axis.key)

    def sync_from(self, scn: Scenario) -> None:
        """Set the transient controls from a scenario's [transient] section (e.g. a preset);
        without one, the transient mode is switched off."""
        h, tr = self.h, scn.transient
        with self.session.syncing():
            h["on"].value = tr is not None
            if tr is not None:
                length = min(max(tr.distance / (2.0 * scn.tyre.a), 0.5), 8.0)
                h["length"].value = length
                self._show_axis(make_time_axis(scn, None), length)  # a preset opens with its own axis
                self._put_s_bar(0.0)
                for m in MODEL_LABELS:
                    h[f"m_{m}"].value = m in tr.models
                steady = tr.initial == "steady" and tr.initial_slip is not None
                h["initial"].value = INITIAL_LABELS[1] if steady else INITIAL_LABELS[0]
                if steady:
                    i0 = tr.initial_slip
                    for key, v in (("sx0", i0.sigma_x), ("sy0", i0.sigma_y), ("phi0", i0.phi)):
                        lo, hi = h[key].min, h[key].max
                        h[key].value = min(max(float(v), lo), hi)
        self._update_visibility()

    def _update_visibility(self) -> None:
        steady = self.h["initial"].value == INITIAL_LABELS[1]
        for k in ("sx0", "sy0", "phi0"):
            self.h[k].visible = steady
        self.h["scale"].visible = self.h["program"].value != PROGRAM_LABELS[0]
        on = self.on
        for k in ("s_bar", "play", "back", "fwd", "speed"):  # the timeline works in transient mode only
            if self.h[k].disabled == on:
                self.h[k].disabled = not on
        hint = "" if on else "*Tick the transient checkbox above to run the input and use the timeline.*"
        if self.hint.content != hint:
            self.hint.content = hint
        for p in self.plots.values():
            p.visible = on

    # ------------------------------------------------------------------ events
    def _changed(self, event: viser.GuiEvent) -> None:
        s = self.session
        if s.in_sync or s.closed:
            return
        self._update_visibility()
        with s.lock:
            self._show_axis(self._axis, float(self.h["length"].value))
        try:
            if self.on:
                self.transient_scenario(s.scenario)  # validate now: the user sees errors at once
        except ValueError as exc:
            s.notify_error("Invalid transient input", exc)
            return
        s.submit(False)

    def _scrubbed(self, event: viser.GuiEvent) -> None:
        s = self.session
        if s.in_sync or s.closed or not self.on:
            return
        s.submit(False)

    def step(self, direction: int) -> None:
        """Move the timeline by one stored step of the full contact patch run (or 1/100 of 2a)."""
        s = self.session
        run = self._run
        n_xi = s.scenario.solve.grid[0]
        d = 1.0 / n_xi if run is None else float(np.median(np.diff(run.s))) / (2.0 * s.scenario.tyre.a)
        self._set_s_bar(self.s_bar + direction * d)

    def set_s_bar(self, v: float) -> None:
        """Move the timeline to s̄ = v (clamped to the run) and render."""
        self._set_s_bar(v)

    def _set_s_bar(self, v: float) -> None:
        s = self.session
        with s.lock:
            self._put_s_bar(v)
        s.submit(False)

    def toggle_play(self) -> None:
        if not self.on:
            return
        self._playing = not self._playing
        if not self._playing:
            t = self._play_thread
            if t is not None and t is not threading.current_thread():
                t.join(timeout=1.0)  # the timeline stops before this returns
            return
        if self._play_thread is None or not self._play_thread.is_alive():
            if self.s_bar >= self._length - 1e-9:
                self._set_s_bar(0.0)
            self._play_thread = threading.Thread(target=self._play_loop, daemon=True, name="patchviz-play")
            self._play_thread.start()

    def _play_loop(self) -> None:
        last = time.monotonic()
        while self._playing and not self.session.closed:
            time.sleep(PLAY_DT)
            if not self._playing:  # paused while asleep: leave the timeline where it is
                break
            now = time.monotonic()
            v = self.s_bar + float(self.h["speed"].value) * (now - last)
            last = now
            top = self._length
            if v >= top:
                self._set_s_bar(top)
                self._playing = False
                break
            self._set_s_bar(v)

    def close(self) -> None:
        self._playing = False
        self._run = None

    # ------------------------------------------------------------------ rendering (worker thread)
    def ensure_run(self, scn: Scenario) -> tuple[Any, bool]:
        """The run for ``scn`` (computed only when an input changed); True when it is new.
        Called by the render worker and by an export (the lock guards the stored run)."""
        with self._lock:
            if self._run is not None and scn == self._run_key:
                return self._run, False
        frames = self.session.frames  # shared by the tabs of a class (FrameCache)
        run = (
            api.solve_transient(scn) if frames is None else frames.run(scn, lambda: api.solve_transient(scn))
        )
        with self._lock:
            self._run, self._run_key = run, scn
        return run, True

    def readout_md(self, run: Any, s_bar: float) -> str:
        full = run.full
        parts = [f"s̄ = {s_bar:.3f}, s = {s_bar * 2 * run.scenario.tyre.a * 1000:.1f} mm"]
        if run.t is not None or self._axis.key == "t":  # t = s/Vr
            t_axis = make_time_axis(run.scenario, "t")
            parts[0] += f", t = {t_axis.of_s_bar(s_bar):.4g} {t_axis.unit} (Vr = {t_axis.Vr:g} m/s)"
        if full is not None:
            s = s_bar * 2.0 * run.scenario.tyre.a
            sp = np.asarray(full.sigma_prime)
            de = np.asarray(full.delta)
            spx, spy = (float(np.interp(s, full.s, sp[:, j])) for j in range(2))
            dx, dy = (float(np.interp(s, full.s, de[:, j])) for j in range(2))
            parts.append(f"σ′ = ({spx:.4f}, {spy:.4f})")
            parts.append(f"δ = ({dx * 1000:.3f}, {dy * 1000:.3f}) mm")
            if getattr(full, "theory", "classic") == "exact":
                parts.append("exact theory (Sect. 5.1.2): travelling edge γΣ = 0 (5.19)")
        missing = [m for m in self.models() if m not in run.models]
        if missing:
            parts.append("not run (need a compliant carcass): " + ", ".join(missing))
        return " · ".join(parts) if math.isfinite(s_bar) else ""
