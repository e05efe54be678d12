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


def test_two_regime_slip_functions_are_chosen_and_round_trip() -> None:
    """[transient] two_regime_slip picks the two-regime model's slip functions (Sect. 6.2): auto
    is (6.52) without spin, (6.58) for μ = ∞ (with Mz dynamics), the inverse (6.32) with spin."""
    import numpy as np

    from patchviz import api
    from patchviz.api import _two_regime_slip
    from patchviz.core.params import table_6_1
    from patchviz.scenario import dumps_scenario, load_scenario, scenario_from_dict

    p = table_6_1("rectangular", compliant=True)
    assert _two_regime_slip("auto", p, np.zeros(2)) == "translational"
    assert _two_regime_slip("auto", p, np.array([0.0, 1.0])) == "inverse"
    p_inf = p.__class__(**{**p.__dict__, "mu": float("inf")})
    assert _two_regime_slip("auto", p_inf, np.zeros(2)) == "linear"
    assert _two_regime_slip("inverse", p, np.zeros(2)) == "inverse"
    d = load_scenario("default").to_dict()
    d["tyre"].update(Cx=6e5, Cy=2.4e5, mu="inf")
    d["slip"] = {"sigma_y": 0.015}
    d["transient"] = {"distance": 0.3, "models": ["two_regime"], "n_out": 31, "two_regime_slip": "linear"}
    scn = scenario_from_dict(d)
    assert scn.transient.two_regime_slip == "linear"
    assert load_scenario(scn.to_dict()) == scn and "two_regime_slip" in dumps_scenario(scn)
    run = api.solve_transient(scn)
    mz = run.models["two_regime"]["Mz"]
    assert mz[0] == 0.0 and -11.25 < mz[-1] < -5.0 and np.all(np.diff(mz) <= 1e-12)  # a transient of Mz
    d["transient"]["two_regime_slip"] = "cubic"
    with pytest.raises(ValueError, match=r"transient\.two_regime_slip = 'cubic'.*'translational'"):
        scenario_from_dict(d)
