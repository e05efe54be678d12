"""The [transient] section of scenario files (schema version 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from patchviz.scenario import load_scenario, save_scenario, scenario_from_dict

BASE = {
    "schema_version": 1,
    "meta": {"title": "transient", "reference": "Fig. 4.1"},
    "tyre": {"shape": "rectangular", "a": 0.075, "b": 0.05, "Fz": 3000.0, "mu": 1.0, "C_sigma": 3.0e4},
    "slip": {"sigma_y": 0.1},
}


def scen(**transient):
    d = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    d["transient"] = transient
    return d


def test_defaults_and_step_program():
    s = scenario_from_dict(scen(distance=0.45))
    tr = s.transient
    assert tr.models == ("full_contact_patch",) and tr.initial == "undeformed" and tr.n_out == 301
    s_, sx, sy, ph = s.transient_program()
    np.testing.assert_allclose(s_, [0.0, 0.45])
    np.testing.assert_allclose(sy, [0.1, 0.1])
    assert np.all(sx == 0) and np.all(ph == 0)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip_with_initial_slip_and_input(tmp_path, suffix):
    d = scen(
        distance=0.3,
        models=["full_contact_patch", "two_regime", "scp_linear"],
        initial="steady",
        initial_slip={"sigma_y": -0.1},
        input={"s": [0.0, 0.1, 0.3], "sigma_y": [0.0, 0.1, 0.1], "phi": [0.0, 0.0, 2.0]},
        n_out=101,
    )
    s = scenario_from_dict(d)
    path = save_scenario(s, tmp_path / f"t{suffix}")
    back = load_scenario(path)
    assert back == s
    assert back.to_dict() == s.to_dict()
    assert back.transient.initial_slip.sigma_y == -0.1
    s_, sx, sy, ph = back.transient_program()
    np.testing.assert_allclose(sy, [0.0, 0.1, 0.1])
    np.testing.assert_allclose(ph, [0.0, 0.0, 2.0])


def test_practical_input_rows_are_converted():
    d = scen(distance=0.3, input={"s": [0.0, 0.3], "alpha_deg": [0.0, 5.0]})
    d["slip"] = {"definition": "practical", "kappa_x": 0.1, "alpha_deg": 2.0}
    s = scenario_from_dict(d)
    s_, sx, sy, ph = s.transient_program()
    np.testing.assert_allclose(sx, [0.1 / 1.1, 0.1 / 1.1])
    np.testing.assert_allclose(sy, [0.0, math.tan(math.radians(5.0)) / 1.1])


@pytest.mark.parametrize(
    "transient, parts",
    [
        ({}, ["transient.distance", "missing"]),
        ({"distance": -1.0}, ["transient.distance", "-1", "0 < distance"]),
        ({"distance": "far"}, ["transient.distance", "not a number"]),
        ({"distance": 1.0, "models": ["scp_full", "bogus"]}, ["transient.models", "bogus", "two_regime"]),
        ({"distance": 1.0, "models": []}, ["transient.models", "non-empty"]),
        ({"distance": 1.0, "models": ["scp_full", "scp_full"]}, ["repeats"]),
        ({"distance": 1.0, "initial": "steady"}, ["initial_slip"]),
        ({"distance": 1.0, "initial": "warm"}, ["transient.initial", "warm", "undeformed"]),
        ({"distance": 1.0, "colour": 1}, ["transient.colour"]),
        ({"distance": 1.0, "n_out": 1}, ["transient.n_out", "2.."]),
        ({"distance": 1.0, "input": {"sigma_y": [0.0, 1.0]}}, ["transient.input.s", "missing"]),
        ({"distance": 1.0, "input": {"s": [0.0, 0.0], "sigma_y": [0.0, 1.0]}}, ["ascending"]),
        ({"distance": 1.0, "input": {"s": [0.0, 1.0], "sigma_y": [0.0]}}, ["transient.input.sigma_y"]),
        ({"distance": 1.0, "input": {"s": [0.0, 1.0], "kappa_x": [0.0, 0.1]}}, ["transient.input.kappa_x"]),
        ({"distance": 1.0, "input": {"s": [0.0, 1.0]}}, ["at least one slip key"]),
        ({"distance": 1.0, "initial": "steady", "initial_slip": {"gamma_deg": 95.0}}, ["initial_slip"]),
    ],
)
def test_errors_name_the_key(transient, parts):
    with pytest.raises(ValueError) as e:
        scenario_from_dict(scen(**transient))
    for p in parts:
        assert p in str(e.value), (p, str(e.value))


def test_override_distance():
    s = scenario_from_dict(scen(distance=0.3)).with_overrides(["transient.distance=0.6"])
    assert s.transient.distance == 0.6
