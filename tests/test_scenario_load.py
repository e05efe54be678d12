"""The [load] section of a scenario: load laws a(Fz), mu(Fz), C_sigma(Fz) of a fitted tyre."""

from __future__ import annotations

import pytest

from patchviz import api
from patchviz.scenario import LoadLaws, dumps_scenario, loads_scenario, scenario_from_dict

BASE = {
    "schema_version": 1,
    "tyre": {"shape": "rectangular", "a": 0.08, "b": 0.05, "Fz": 6000.0, "mu": 0.9, "C_sigma": 5.0e4},
    "slip": {"sigma_y": 0.9},
    "load": {"Fz_ref": 4000.0, "a": 0.07, "a_exponent": 0.5, "mu": 1.0, "mu_slope": -0.1,
             "C_sigma": 6.0e4, "C_sigma_exponent": 0.8},
}  # fmt: skip


def test_laws_set_the_tyre_at_the_scenario_load():
    scn = scenario_from_dict(BASE)
    r = 6000.0 / 4000.0
    assert scn.tyre.a == pytest.approx(0.07 * r**0.5)
    assert scn.tyre.mu == pytest.approx(1.0 - 0.1 * (r - 1.0))
    assert scn.tyre.C_sigma == pytest.approx(6.0e4 * r**0.8)
    assert scn.tyre_spec["C_sigma"] == pytest.approx(6.0e4 * r**0.8)


def test_changing_fz_follows_the_laws_and_solve_honours_them():
    scn = scenario_from_dict(BASE).with_tyre(Fz=3000.0)
    r = 0.75
    assert scn.tyre.a == pytest.approx(0.07 * r**0.5)
    assert scn.tyre.C_sigma == pytest.approx(6.0e4 * r**0.8)
    # σy = 0.9 is beyond σcr = 3μFz/Cσ: full sliding, Fy = μ(Fz) Fz (3.31)
    mu = 1.0 - 0.1 * (r - 1.0)
    assert float(api.solve(scn, fields=False).Fy) == pytest.approx(mu * 3000.0, rel=1e-9)
    at_ref = scenario_from_dict(BASE).with_tyre(Fz=4000.0)
    assert (at_ref.tyre.a, at_ref.tyre.mu, at_ref.tyre.C_sigma) == pytest.approx((0.07, 1.0, 6.0e4))


def test_round_trip_through_toml():
    scn = scenario_from_dict(BASE)
    back = loads_scenario(dumps_scenario(scn), "toml")
    assert back.load == scn.load and back.tyre == scn.tyre
    assert back.to_dict() == scn.to_dict()


def test_a_partial_law_and_anisotropic_tread():
    d = {**BASE, "tyre": {**BASE["tyre"], "kx": 4e7, "ky": 2e7}, "load": {"Fz_ref": 4000.0, "C_sigma": 6e4}}
    d["tyre"].pop("C_sigma")
    scn = scenario_from_dict(d)
    assert scn.tyre.C_sigma_y == pytest.approx(6e4) and scn.tyre.kx / scn.tyre.ky == pytest.approx(2.0)
    assert scn.tyre.a == 0.08 and scn.tyre.mu == 0.9


@pytest.mark.parametrize(
    "load, words",
    [
        ({"a": 0.07}, ["load.Fz_ref is missing"]),
        ({"Fz_ref": 4000.0}, ["no law"]),
        ({"Fz_ref": 4000.0, "a_exponent": 0.5, "mu": 1.0}, ["load.a_exponent", "without load.a"]),
        ({"Fz_ref": -1.0, "mu": 1.0}, ["load.Fz_ref", "> 0"]),
        ({"Fz_ref": 4000.0, "mu": 1.0, "p": 1}, ["load.p is not a known key"]),
        ({"Fz_ref": 4000.0, "mu": 0.2, "mu_slope": -1.0}, ["load: mu at Fz = 6000 N", "> 0"]),
        ({"Fz_ref": 4000.0, "a": "x"}, ["load.a", "not a number"]),
    ],
)
def test_bad_load_sections(load, words):
    with pytest.raises(ValueError) as e:
        scenario_from_dict({**BASE, "load": load})
    for w in words:
        assert w in str(e.value), str(e.value)


def test_loadlaws_validates():
    with pytest.raises(ValueError, match="load.C_sigma_exponent"):
        LoadLaws(Fz_ref=4000.0, C_sigma=1e4, C_sigma_exponent=9.0)
