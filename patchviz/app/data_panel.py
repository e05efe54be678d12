"""The Data tab of one explorer client: a real tyre beside the brush model, and the fit.

Load a measurement CSV or a Magic Formula ``.tir`` (the upload control; at most 1 MB, like every
file; or ``patchviz serve --data FILE`` for every tab), choose the sign convention of the file,
and the overlay plots show the data (points, or the Magic Formula's curves) beside the brush
tyre of the current state at its load Fz: Fy(α), Mz(α), Fx(κ), the Gough plot and, with combined
data, the friction circle (:func:`patchviz.tyres.overlay.overlay`), with the residuals (RMS and
max, N and % of the peak). "Fit" fits the brush parameters to the data
(:func:`patchviz.tyres.fit.fit_brush`) on its own thread, with a progress bar, without blocking
this tab or another; the fitted tyre becomes the tab's state.

Ownership: the loaded data and the last overlay belong to this panel; the overlay is computed by
the session's render worker (:meth:`DataPanel.render`), the fit on the panel's fit thread, and
the fitted state is handed to the session through its lock.
"""

from __future__ import annotations

import html
import logging
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from ..tyres.fit import fit_brush
from ..tyres.sources import TyreData, overlay_channels, tyre_data_from_text
from ..viz.plots import LEGEND, PlotData, overlay_plot_data
from .background import BackgroundJob

if TYPE_CHECKING:
    from .session import ClientSession

log = logging.getLogger(__name__)

CONVENTIONS = ("book", "iso", "sae")

OVERLAY_PLOTS = ("Fy_alpha", "Mz_alpha", "Fx_kappa", "gough", "friction_circle")


class DataPanel:
    """GUI and state of the Data tab of one client."""

    def __init__(self, session: ClientSession, container: Any, data: TyreData | None = None):
        self.session = session
        gui = session.client.gui
        self.data: TyreData | None = data
        self._raw: tuple[bytes, str] | None = None
        self._overlay_key: Any = None
        self._sig: dict[str, Any] = {}
        self.last_fit: Any = None
        self.last_error: str | None = None
        self.h: dict[str, Any] = {}
        with container:
            self.intro = gui.add_markdown(
                "A real tyre beside the brush model: a CSV of measurements (a header with units in "
                "brackets, e.g. `alpha [deg], Fz [N], Fy [N], Mz [N m]`) or a Magic Formula `.tir` "
                "file, at most 1 MB."
            )
            self.h["upload"] = gui.add_upload_button("Load CSV or .tir", icon=viser.Icon.UPLOAD)
            self.h["convention"] = gui.add_dropdown(
                "Sign convention of the file", CONVENTIONS, initial_value="book"
            )
            self.h["fit"] = gui.add_button("Fit the brush tyre to the data", icon=viser.Icon.CHART_DOTS,
                                           disabled=data is None)  # fmt: skip
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status = gui.add_markdown(self._describe())
            empty = (np.array([0.0, 1.0]), np.array([0.0, 0.0]))
            scales = {"x": {"time": False, "auto": False, "range": (0.0, 1.0)},
                      "y": {"auto": False, "range": (-1.0, 1.0)}}  # fmt: skip
            self.plots = {
                k: gui.add_uplot(data=empty, series=({"label": "x"}, {"label": "y"}), aspect=1.6,
                                 scales=scales, legend=LEGEND, visible=False)
                for k in OVERLAY_PLOTS
            }  # fmt: skip
        self.job = BackgroundJob(self.progress, self.status, prefix="fitting… ", quiet=lambda: session.closed)
        self.h["upload"].on_upload(self._uploaded)
        self.h["convention"].on_update(self._convention)
        self.h["fit"].on_click(lambda _e: self.start_fit())

    # ------------------------------------------------------------------ loading
    def _describe(self) -> str:
        d = self.data
        if d is None:
            return "No data loaded."
        loads = ", ".join(f"{f:.0f}" for f in d.loads)
        kind = "Magic Formula file" if d.mf is not None else "measurements"
        parts = [f"**{html.escape(d.source)}**: {kind}, {d.n_points} points, channels "
                 f"{', '.join(d.channels)}, loads {loads} N."]  # fmt: skip
        parts += [f"*{html.escape(n)}*" for n in d.notes]
        return "\n\n".join(parts)

    def load(self, content: bytes, name: str) -> None:
        """Read ``content`` (the file ``name``) with the chosen convention; on a bad file the
        previous data stay and the user reads why."""
        s = self.session
        try:
            data = tyre_data_from_text(
                content, name, convention=self.h["convention"].value, channels=overlay_channels(name)
            )
        except ValueError as exc:
            s.notify_error("Data not loaded", exc)
            return
        self.data, self._raw, self._overlay_key = data, (bytes(content), name), None
        self.h["fit"].disabled = False
        self.status.content = self._describe()
        s.submit(False)

    def _uploaded(self, event: viser.GuiEvent) -> None:
        f = self.h["upload"].value
        if f is None or self.session.closed:
            return
        self.load(f.content, str(f.name))

    def _convention(self, event: viser.GuiEvent) -> None:
        if self._raw is not None and not self.session.in_sync:
            self.load(*self._raw)

    # ------------------------------------------------------------------ the overlay (render worker)
    def render(self, scenario: Any) -> None:
        """Draw the overlay of the data beside ``scenario``'s brush tyre (skipped while neither
        changed)."""
        d = self.data
        if d is None:
            return
        key = (id(d), scenario.tyre, scenario.solve.theory, getattr(scenario, "load", None))
        if key == self._overlay_key:
            return
        from ..tyres.overlay import overlay

        try:
            ov = overlay(scenario.replace(transient=None), d)
        except ValueError as exc:
            self.status.content = self._describe() + f"\n\n*Overlay not drawn: {html.escape(str(exc))}*"
            self._overlay_key = key
            return
        from .session import write_uplot

        for name, handle in self.plots.items():
            try:
                pd: PlotData | None = overlay_plot_data(ov.plot(name))
            except KeyError:
                pd = None
            if pd is None:
                handle.visible = False
                continue
            write_uplot(handle, pd, self._sig, name, highlight=False)
        rows = "".join(
            f"| {c} | {rms:.4g} {u} | {mx:.4g} {u} | {rp:.2f} % | {mp:.2f} % | {n} |\n"
            for c, u, rms, mx, rp, mp, n in ov.residual_rows()
        )
        table = "| | RMS | max | RMS/peak | max/peak | points |\n|---|---|---|---|---|---|\n" + rows
        self.status.content = self._describe() + f"\n\nResiduals at Fz = {ov.Fz:.0f} N:\n\n" + table
        self._overlay_key = key

    # ------------------------------------------------------------------ the fit (own thread)
    @property
    def busy(self) -> bool:
        return self.job.busy

    def start_fit(self) -> bool:
        s = self.session
        if self.data is None or self.busy:
            return False
        state, _ = s.current()
        self.h["fit"].disabled = True
        self.progress.value = 0.0
        self.progress.visible = True
        self.job.start(self._fit, (self.data, state.scenario), f"patchviz-fit-{s.client.client_id}")
        return True

    def wait(self, timeout: float = 120.0) -> bool:
        return self.job.wait(timeout)

    def _report(self, fraction: float, message: str) -> None:
        self.job.report(fraction, html.escape(message))

    def _fit(self, data: TyreData, base: Any) -> None:
        s = self.session
        self.last_error = None
        try:
            base = base.replace(transient=None)
            res = fit_brush(data.datasets, base, reference=data.mf, progress=self._report)
            self.last_fit = res
            if s.closed:
                return
            with s.lock:
                scn = res.scenario.with_meta(title=f"{base.title[:60]} fitted to {data.source[:40]}")
                s.set_state(s.state.with_scenario(scn))
                s.submit(False)
            lines = [f"{n} = {res.values[n]:.5g} {res.units[n]}" for n in res.names]
            s.client.add_notification(
                "Fit done", "; ".join(lines)[:300], color="green", auto_close_seconds=8.0
            )
            self._overlay_key = None
        except Exception as exc:  # every failure reaches the user; the state stays
            self.last_error = str(exc) or type(exc).__name__
            log.exception("fit failed")
            if not s.closed:
                s.notify_error("Fit failed", exc)
        finally:
            if not s.closed:
                self.h["fit"].disabled = self.data is None
                self.progress.visible = False
                if self.last_error is None and self.last_fit is not None:
                    fitted = ", ".join(f"{n} = {self.last_fit.values[n]:.4g} {self.last_fit.units[n]}"
                                       for n in self.last_fit.names)  # fmt: skip
                    self.status.content = self._describe() + f"\n\n**Fitted:** {html.escape(fitted)}"

    def close(self) -> None:
        self.data = None
