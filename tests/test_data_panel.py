"""The explorer's Data tab, headless: a real tyre (a Magic Formula file given to the server, or a
CSV loaded into one tab) is overlaid on the Gough plots at the tab's load with the residuals; a
bad file keeps the previous data and says why; the fit runs beside the session and makes the
fitted tyre the tab's state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.explorer import connect_session, settle

from patchviz.app.server import ExplorerServer
from patchviz.scenario import default_scenario
from patchviz.tyres.sources import load_tyre_data

TIMEOUT = 90.0
TIR = Path(__file__).resolve().parent / "data" / "passenger_205_60R15.tir"


@pytest.fixture()
def app(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    server = ExplorerServer(
        default_scenario().with_solve(grid=[30, 8]),
        port=0,
        data=load_tyre_data(TIR, channels=("Fx", "Fy", "Mz")),
    )
    yield server
    server.stop()


def _synthetic_csv(fz: float = 3000.0) -> bytes:
    """Fy(α), Mz(α) of the default brush tyre at ``fz``, as a test rig would write them (book axes)."""
    from patchviz import api

    alpha = np.linspace(-10.0, 10.0, 21)
    r = api.sweep(default_scenario().with_tyre(Fz=fz), alpha_deg=alpha)
    rows = ["alpha [deg], kappa [-], Fz [N], Fy [N], Mz [N m]"]
    rows += [f"{a:.3f}, 0, {fz:.1f}, {fy:.4f}, {mz:.5f}" for a, fy, mz in zip(alpha, r.Fy, r.Mz)]
    return ("\n".join(rows) + "\n").encode()


def test_the_servers_tyre_is_overlaid_with_residuals(app):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        settle(c, session)
        assert session.data.data is not None and session.data.data.mf is not None
        shown = {k for k, h in session.data.plots.items() if h.visible}
        assert {"Fy_alpha", "Mz_alpha", "Fx_kappa", "gough"} <= shown
        status = session.data.status.content
        assert "Residuals at Fz = 3000 N" in status and "RMS" in status and "%" in status
    finally:
        c.close()


def test_a_csv_loads_a_bad_file_keeps_it_and_the_fit_sets_the_state(app):
    c, session, _ = connect_session(app, TIMEOUT)
    try:
        panel = session.data
        panel.load(_synthetic_csv(), "rig.csv")
        assert panel.data.source.endswith("rig.csv") and panel.data.mf is None
        settle(c, session)
        assert "rig.csv" in panel.status.content and "Residuals" in panel.status.content
        # the brush tyre of the tab made the data: the residuals are round-off
        assert max(r.rms_percent for r in _overlay_residuals(session)) < 1e-3
        kept = panel.data
        panel.load(b"alpha, Fy\n1, 2\n", "broken.csv")  # no units
        assert c.wait_for(lambda: any("broken.csv" in n.body for n in c.notifications()), TIMEOUT)
        assert panel.data is kept
        # fit a tyre that differs from the data's: the fit finds the data's tyre again
        with session.lock:
            session.set_state(
                session.state.with_scenario(session.scenario.with_tyre(C_sigma=45000.0, mu=0.8))
            )
        assert panel.start_fit() and panel.wait(TIMEOUT) and panel.last_error is None
        assert c.wait_for(lambda: session.scenario.title.endswith("rig.csv"), TIMEOUT)
        t = session.scenario.tyre
        assert t.C_sigma_x == pytest.approx(3.0e4, rel=1e-4) and t.mu == pytest.approx(1.0, rel=1e-4)
    finally:
        c.close()


def _overlay_residuals(session):
    from patchviz.tyres.overlay import overlay

    return overlay(session.scenario, session.data.data).residuals.values()
