"""patchviz.solve_transient and `patchviz solve` on scenarios with a [transient] section."""

from __future__ import annotations

import json

import numpy as np
import pytest

import patchviz
from patchviz.cli import main

MODELS = ["full_contact_patch", "scp_full", "scp_semi", "scp_linear", "two_regime"]


def scenario(**transient):
    t = {"distance": 0.6, "models": MODELS, "n_out": 61}
    t.update(transient)
    return {
        "schema_version": 1,
        "meta": {"title": "transient", "reference": "Fig. 6.3"},
        "tyre": {
            "shape": "rectangular",
            "a": 0.075,
            "b": 0.05,
            "Fz": 3000.0,
            "mu": 1.0,
            "C_sigma": 3.0e4,
            "Cx": 6.0e5,
            "Cy": 2.4e5,
        },  # fmt: skip
        "slip": {"sigma_y": 0.07},
        "transient": t,
    }


def test_all_models_on_one_grid_reach_their_steady_states():
    run = patchviz.solve_transient(scenario(distance=1.5, n_out=151))
    assert set(run.models) == set(MODELS)
    np.testing.assert_allclose(run.s, np.linspace(0, 1.5, 151))
    th = 0.07 / 0.3
    fy_ss = 3000 * (1 - (1 - th) ** 3)  # (3.31a)
    for name, out in run.models.items():
        for k in ("Fx", "Fy", "Mz"):
            assert out[k].shape == run.s.shape and np.all(np.isfinite(out[k]))
        assert out["Fy"][0] == pytest.approx(0.0, abs=1e-9)
        target = 3.0e4 * 0.07 if name == "scp_linear" else fy_ss  # the linear model tends to Cσσ
        assert out["Fy"][-1] == pytest.approx(target, rel=5e-3), name
    d = run.to_dict()
    assert len(d["sigma_prime"]) == 151 and len(d["delta"]) == 151


def test_initial_steady_state_and_input_table():
    run = patchviz.solve_transient(
        scenario(
            models=["full_contact_patch", "two_regime"],
            initial="steady",
            initial_slip={"sigma_y": -0.07},
            input={"s": [0.0, 0.2], "sigma_y": [0.07, 0.07]},
        )  # fmt: skip
    )
    for out in run.models.values():
        assert out["Fy"][0] < -1000.0 and out["Fy"][-1] > 1000.0


def test_cli_json_for_a_transient_scenario(tmp_path, capsys):
    path = tmp_path / "t.json"
    path.write_text(json.dumps(scenario(n_out=21)), encoding="utf-8")
    assert main(["solve", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["s"]) == 21 and set(d["models"]) == set(MODELS)
    for out in d["models"].values():
        assert set(out) == {"Fx", "Fy", "Mz"} and all(len(v) == 21 for v in out.values())
    assert main(["solve", str(path)]) == 0
    assert "two_regime" in capsys.readouterr().out


def test_cli_rigid_carcass_with_a_single_contact_point_model_exits_2(tmp_path, capsys):
    d = scenario(models=["scp_full"])
    del d["tyre"]["Cx"], d["tyre"]["Cy"]
    path = tmp_path / "t.json"
    path.write_text(json.dumps(d), encoding="utf-8")
    assert main(["solve", str(path), "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Cx" in err[0]
