"""The overlay data for the explorer's Data tab and ``patchviz compare`` (patchviz.tyres.overlay)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from patchviz import api
from patchviz.scenario import default_scenario
from patchviz.tyres.measurements import Measurements, format_measurements_csv
from patchviz.tyres.overlay import overlay
from patchviz.tyres.sources import TyreData, tyre_data_from_text

TIR = Path(__file__).parent / "data" / "passenger_205_60R15.tir"


def test_magic_formula_curves_at_the_operating_load():
    data = tyre_data_from_text(TIR.read_text(), "car.tir", fz=[5000.0], channels=("Fy", "Mz"))
    scn = default_scenario().with_tyre(Fz=5000.0)
    ov = overlay(scn, data)
    assert [p.name for p in ov.plots] == ["Fy_alpha", "Mz_alpha", "gough"]
    brush, mf = ov.plot("Fy_alpha").series
    assert (brush.kind, mf.kind) == ("line", "dashed")
    expected = data.mf.book(0.0, np.deg2rad(mf.x), 5000.0)["Fy"]
    np.testing.assert_allclose(mf.y, expected)
    ref = api.sweep(scn.with_slip("practical", kappa_x=0.0, alpha=0.0), alpha_deg=brush.x)
    np.testing.assert_allclose(brush.y, ref.Fy)
    assert set(ov.residuals) == {"Fy", "Mz"} and ov.residuals["Fy"].n == 49
    json.dumps(ov.to_dict(), allow_nan=False)


def test_points_residuals_and_friction_circle_of_combined_data():
    scn = default_scenario()
    a = np.deg2rad(np.repeat([2.0, 5.0], 9))
    k = np.tile(np.linspace(-0.2, 0.2, 9), 2)
    model = api.brush_model(scn)
    sx, sy = k / (1 + k), np.tan(a) / (1 + k)
    Fx, Fy, Mz = model(sx, sy, 0 * sx, 0 * sx)
    fz = np.full_like(a, scn.tyre.Fz)
    m = Measurements("rig.csv", "book", k, a, 0 * a, fz, Fx=Fx, Fy=Fy, Mz=Mz)
    ov = overlay(scn, TyreData("rig.csv", (m,)))
    assert "friction_circle" in [p.name for p in ov.plots]
    pts = ov.plot("friction_circle").series[-1]
    assert pts.kind == "points" and pts.x.size == 18
    for r in ov.residuals.values():
        assert r.rms < 1e-9 * r.peak  # the data are this very tyre


def test_upload_text_round_trip_and_bad_input():
    m = Measurements("x", "book", np.zeros(3), np.deg2rad([-2.0, 1.0, 2.0]), np.zeros(3), np.full(3, 4e3),
                     Fy=np.array([-1500.0, 800.0, 1500.0]))  # fmt: skip
    d = tyre_data_from_text(format_measurements_csv(m, "sae"), "up.csv")
    np.testing.assert_allclose(d.datasets[0].Fy, m.Fy)
    with pytest.raises(ValueError, match="overlay needs a Scenario and TyreData"):
        overlay(default_scenario(), m)
    with pytest.raises(ValueError, match=r"up\.xlsx: unsupported tyre data file type"):
        tyre_data_from_text("", "up.xlsx")


def test_uploads_as_bytes_are_limited_to_1_mb():
    good = b"alpha [deg], Fz [N], Fy [N]\n1, 4000, 900\n2, 4000, 1700\n"
    assert tyre_data_from_text(good, "up.csv").n_points == 2
    with pytest.raises(ValueError, match=r"up\.csv: too large .*1 MB"):
        tyre_data_from_text(good + b"#" + b"x" * 1_000_001, "up.csv")
    with pytest.raises(ValueError, match="not UTF-8"):
        tyre_data_from_text(b"\xff\xfe alpha", "up.tir")


def test_friction_circle_of_a_tir_has_brush_and_mf_curves():
    data = tyre_data_from_text(TIR.read_text(), "car.tir", channels=("Fx", "Fy"))
    ov = overlay(default_scenario().with_tyre(Fz=4000.0), data)
    fc = ov.plot("friction_circle")
    kinds = [s.kind for s in fc.series]
    assert kinds == ["line", "dashed"] * 3
    mf = fc.series[1]
    fx, fy = data.mf.combined(mf_k := np.linspace(-0.25, 0.25, 121), np.deg2rad(2.0), 4000.0)
    np.testing.assert_allclose(mf.x, fx)
    np.testing.assert_allclose(mf.y, -fy)  # the book's Fy
    assert mf_k.size == mf.x.size
