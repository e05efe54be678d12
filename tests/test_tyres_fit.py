"""The brush-parameter fit (patchviz.tyres.fit): recovery, intervals, identifiability, load laws,
Magic Formula data, the registry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from patchviz.scenario import default_scenario, scenario_from_dict
from patchviz.tyres import fit as fitmod
from patchviz.tyres.fit import FitParameter, fit_brush, register, synthetic_data
from patchviz.tyres.magic_formula import MagicFormula
from patchviz.tyres.sources import load_tyre_data
from patchviz.tyres.tir import read_tir

TIR = Path(__file__).parent / "data" / "passenger_205_60R15.tir"
ALPHA = np.linspace(-12.0, 12.0, 41)


def _truth(C=5.0e4, mu=0.95, a=0.07, Fz=4000.0):
    return default_scenario().with_tyre(C_sigma=C, mu=mu, a=a, Fz=Fz)


def test_noise_free_recovery_to_1e_6():
    truth = _truth()
    r = fit_brush(synthetic_data(truth, ALPHA), params=["C_sigma", "mu", "a"])
    for name, v in (("C_sigma", 5.0e4), ("mu", 0.95), ("a", 0.07)):
        assert r.values[name] == pytest.approx(v, rel=1e-6)
        lo, hi = r.ci95[name]
        assert lo <= r.values[name] <= hi
    assert r.residuals["Fy"].rms < 1e-6 * r.residuals["Fy"].peak
    assert r.warnings == ()
    assert r.scenario.tyre.C_sigma == pytest.approx(5.0e4, rel=1e-6)


@settings(max_examples=8, deadline=None, derandomize=True)
@given(
    C=st.floats(2.0e4, 1.0e5), mu=st.floats(0.6, 1.3), a=st.floats(0.05, 0.12), seed=st.integers(0, 10_000)
)
def test_noisy_recovery_within_the_intervals(C, mu, a, seed):
    truth = _truth(C, mu, a)
    r = fit_brush(synthetic_data(truth, ALPHA, noise=0.01, seed=seed), params=["C_sigma", "mu", "a"])
    for name, v in (("C_sigma", C), ("mu", mu), ("a", a)):
        lo, hi = r.ci95[name]
        # twice the 95 % half-width on the (log) fitted scale: 3.9 sigma
        c = np.log(r.values[name])
        assert c - 2 * (c - np.log(lo)) <= np.log(v) <= c + 2 * (np.log(hi) - c), (name, v, r.ci95[name])


def test_interval_coverage_is_near_95_percent():
    truth = _truth()
    hits = n = 0
    for seed in range(30):
        r = fit_brush(synthetic_data(truth, ALPHA, noise=0.02, seed=seed), params=["C_sigma", "mu", "a"])
        for name, v in (("C_sigma", 5.0e4), ("mu", 0.95), ("a", 0.07)):
            lo, hi = r.ci95[name]
            hits += lo <= v <= hi
            n += 1
    assert hits / n >= 0.85  # expected 0.95; binomial(90, 0.95) falls below 0.85 with p < 1e-3


def test_a_from_fy_alone_is_not_identifiable():
    r = fit_brush(synthetic_data(_truth(), ALPHA, channels=("Fy",)), params=["C_sigma", "mu", "a"])
    assert r.ci95["a"] is None and r.ci95["C_sigma"] is not None
    assert any("a is not identifiable" in w and "Mz" in w for w in r.warnings)
    assert r.values["C_sigma"] == pytest.approx(5.0e4, rel=1e-6)


def test_k_and_a_from_fy_alone_warn():
    r = fit_brush(synthetic_data(_truth(), ALPHA, channels=("Fy",)), params=["k", "mu", "a"])
    assert any(("not identifiable" in w) or ("strongly correlated" in w) for w in r.warnings)
    # k a^2 is what Fy fixes: C_sigma = 4 k a^2 b (3.15)
    assert r.scenario.tyre.C_sigma == pytest.approx(5.0e4, rel=1e-6)


def test_multi_load_laws_are_recovered_and_written_into_the_scenario():
    law = {"Fz_ref": 4000.0, "a": 0.07, "a_exponent": 0.5, "mu": 1.0, "mu_slope": -0.1,
           "C_sigma": 6.0e4, "C_sigma_exponent": 0.8}  # fmt: skip
    d = default_scenario().to_dict()
    d["load"] = law
    truth = scenario_from_dict(d)
    data = synthetic_data(truth, ALPHA, loads=[2500.0, 4000.0, 6000.0])
    names = ["C_sigma", "C_sigma_exponent", "mu", "mu_slope", "a", "a_exponent"]
    r = fit_brush(data, params=names, Fz_ref=4000.0)
    for n in names:
        assert r.values[n] == pytest.approx(law[n], rel=1e-6, abs=1e-8)
    scn = r.scenario
    assert scn.load is not None and scn.load.Fz_ref == 4000.0
    for fz in (3000.0, 5000.0):
        assert scn.with_tyre(Fz=fz).tyre.C_sigma == pytest.approx(
            truth.with_tyre(Fz=fz).tyre.C_sigma, rel=1e-6
        )
        assert scn.with_tyre(Fz=fz).tyre.a == pytest.approx(truth.with_tyre(Fz=fz).tyre.a, rel=1e-6)


def test_default_params_follow_the_data():
    one = synthetic_data(_truth(), ALPHA, channels=("Fy",))
    assert fitmod.default_params([one]) == ("C_sigma", "mu")
    many = synthetic_data(_truth(), ALPHA, loads=[3000.0, 5000.0])
    assert fitmod.default_params([many]) == (
        "C_sigma",
        "mu",
        "a",
        "C_sigma_exponent",
        "mu_slope",
        "a_exponent",
    )


def test_magic_formula_fy0_fit_within_3_percent_and_comparison():
    td = load_tyre_data(TIR, channels=("Fy",))
    r = fit_brush(td.datasets, reference=td.mf)
    assert r.residuals["Fy"].rms_percent <= 3.0
    mf = MagicFormula(read_tir(TIR))
    (row,) = r.comparison
    assert row.Kya == pytest.approx(-float(mf.characteristics(4000.0)["Kya"]))
    assert row.Dy == pytest.approx(float(mf.characteristics(4000.0)["Dy"]))
    assert row.C_sigma == pytest.approx(r.values["C_sigma"]) and row.mu_Fz == pytest.approx(
        4000.0 * r.values["mu"]
    )
    assert "favours the peak" in r.favours
    s = fit_brush(td.datasets, reference=td.mf, weight="slope")
    assert s.comparison[0].C_sigma == pytest.approx(row.Kya, rel=0.01)
    assert "favours the slope" in s.favours


def test_robust_loss_resists_outliers():
    data = synthetic_data(_truth(), ALPHA, channels=("Fy",), noise=0.002, seed=3)
    fy = data.Fy.copy()
    fy[[5, 17, 30]] += 1500.0
    bad = type(data)(data.source, "book", data.kappa, data.alpha, data.gamma, data.Fz, Fy=fy)
    plain = fit_brush(bad, params=["C_sigma", "mu"])
    robust = fit_brush(bad, params=["C_sigma", "mu"], loss="soft_l1", f_scale=0.02)
    err = lambda r: abs(r.values["C_sigma"] / 5e4 - 1) + abs(r.values["mu"] / 0.95 - 1)  # noqa: E731
    assert err(robust) < 0.5 * err(plain)


@pytest.mark.parametrize(
    "params, kw, words",
    [
        (["C_sigma", "nope"], {}, ["'nope' is not a fittable parameter"]),
        (["C_sigma", "mu_slope"], {}, ["mu_slope is a load law", "two loads"]),
        (["C_sigma", "k"], {}, ["one tread stiffness form"]),
        (["mu"], {"weight": "slope"}, ["--weight slope needs a stiffness"]),
        (["mu"], {"weight": "heavy"}, ["--weight 'heavy' is not valid"]),
        (["mu"], {"loss": "l2"}, ["loss = 'l2' is not valid"]),
        (["kx"], {}, ["kx needs Fx data"]),
    ],
)
def test_bad_requests(params, kw, words):
    data = synthetic_data(_truth(), ALPHA, channels=("Fy",))
    with pytest.raises(ValueError) as e:
        fit_brush(data, params=params, **kw)
    for w in words:
        assert w in str(e.value)


def test_registry_takes_new_parameters():
    with pytest.raises(ValueError, match="already registered"):
        register(FitParameter("mu", "-", "tyre.mu", (0.1, 2.0)))
    with pytest.raises(ValueError, match="bounds"):
        FitParameter("x", "-", "tyre.mu", (1.0, 0.5))
    p = register(FitParameter("mu_test", "-", "tyre.mu", (0.1, 3.0), log=True))
    try:
        r = fit_brush(synthetic_data(_truth(), ALPHA, channels=("Fy",)), params=["C_sigma", "mu_test"])
        assert r.values["mu_test"] == pytest.approx(0.95, rel=1e-6) and r.units["mu_test"] == "-"
    finally:
        del fitmod.REGISTRY[p.name]


def test_result_dicts_are_finite_json():
    import json

    r = fit_brush(synthetic_data(_truth(), ALPHA, channels=("Fy",)), params=["C_sigma", "mu", "a"])
    text = json.dumps(r.to_dict(), allow_nan=False)
    assert '"ci95": null' in text
    s = r.summary("out.toml")
    assert set(s) == {"params", "rms", "n_points", "scenario"}
    assert set(s["params"]["mu"]) == {"value", "ci95", "unit"} and s["n_points"] == 41
    assert set(s["rms"]["Fy"]) == {"value", "unit", "percent_of_peak"}


def test_mz_alone_leaves_a_combination_free():
    # Mz = -mu Fz a theta (1 - theta)^3, theta = sigma C_sigma/(3 mu Fz) (3.31): only mu a and C_sigma/mu
    r = fit_brush(synthetic_data(_truth(), ALPHA, channels=("Mz",)), params=["C_sigma", "mu", "a"])
    assert all(r.ci95[n] is None for n in ("C_sigma", "mu", "a"))
    assert any("C_sigma, mu, a are not identifiable one by one" in w for w in r.warnings)
    assert r.values["mu"] * r.values["a"] == pytest.approx(0.95 * 0.07, rel=1e-6)
    assert r.values["C_sigma"] / r.values["mu"] == pytest.approx(5.0e4 / 0.95, rel=1e-6)


def test_longitudinal_mf_data_compare_with_kx_and_dx():
    td = load_tyre_data(TIR, channels=("Fx",))
    r = fit_brush(td.datasets, reference=td.mf)
    (row,) = r.comparison
    c = MagicFormula(read_tir(TIR)).characteristics(4000.0)
    assert row.mf_names == ("Kx", "Dx") and row.Kya == pytest.approx(float(c["Kx"]))
    assert row.Dy == pytest.approx(float(c["Dx"])) and "MF's Dx" in r.favours
    s = fit_brush(td.datasets, reference=td.mf, weight="slope")
    # 49 samples over |kappa| <= 0.25 leave two points in |kappa| <= 0.02: a secant slope, 1.2 % low
    assert s.comparison[0].C_sigma == pytest.approx(float(c["Kx"]), rel=0.02)
    assert abs(s.comparison[0].C_sigma / float(c["Kx"]) - 1) < abs(row.C_sigma / float(c["Kx"]) - 1)


def test_the_laws_parameters_are_fitted_too():
    """The friction and pressure laws' parameters (registered from their specs) are fittable: a
    static/kinetic tyre and a power-law pressure are found again from noise-free data."""
    from patchviz.scenario import load_scenario
    from patchviz.tyres.fit import REGISTRY

    assert {"mu_s", "mu_k", "v_S", "delta", "n", "shift", "beta"} <= set(REGISTRY)
    assert REGISTRY["mu_k"].key == "tyre.friction.mu_k" and REGISTRY["n"].key == "tyre.pressure.n"
    truth = load_scenario("presets/beyond_static_kinetic.toml").replace(transient=None)
    data = synthetic_data(truth, ALPHA)
    start = truth.replace(
        tyre={**truth.tyre_spec, "friction": {"law": "static_kinetic", "mu_s": 1.3, "mu_k": 0.5}}
    )
    r = fit_brush(data, start.with_tyre(C_sigma=2.2e4), params=["C_sigma", "mu_s", "mu_k"])
    assert r.values["mu_s"] == pytest.approx(truth.tyre.friction.mu_s, rel=1e-6)
    assert r.values["mu_k"] == pytest.approx(truth.tyre.friction.mu_k, rel=1e-6)
    assert r.scenario.tyre.friction.mu_k == pytest.approx(
        truth.tyre.friction.mu_k, rel=1e-6
    )  # in the scenario
    power = truth.replace(tyre={**_truth().tyre_spec, "pressure": {"law": "power", "n": 2.0}})
    pdata = synthetic_data(power, ALPHA)
    rp = fit_brush(pdata, power.replace(tyre={**power.tyre_spec, "pressure": {"law": "power", "n": 1.2}}),
                   params=["C_sigma", "mu", "n"])  # fmt: skip
    assert rp.values["n"] == pytest.approx(2.0, rel=1e-5)
    with pytest.raises(ValueError, match="has no parameter n"):
        fit_brush(pdata, _truth(), params=["C_sigma", "n"])
