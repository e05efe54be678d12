"""The declarative control table (patchviz.viz.controls) and the typed scenario replace.

Every control is declared once; these tests check the declarations (keys, labels with units,
ranges, targets that exist in the scenario schema or the display options), that each control's
``set`` is the same edit as the scenario file's dotted key (the route of ``--set``), that reading
a state back and applying it again changes nothing, and that ``Scenario.replace`` equals the
dict round trip it replaces on the per-frame path.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from patchviz.scenario import ALL_SLIP_KEYS, TYRE_KEYS, default_scenario, load_scenario
from patchviz.viz.controls import BY_KEY, CONTROLS, ExplorerState
from patchviz.viz.scene import DisplayOptions

DISPLAY_FIELDS = {f.name for f in dataclasses.fields(DisplayOptions)}


def test_every_control_is_declared_once_with_label_unit_range_and_target():
    assert len({c.key for c in CONTROLS}) == len(CONTROLS)
    assert len({c.label for c in CONTROLS}) == len(CONTROLS)
    for c in CONTROLS:
        assert c.kind in ("slider", "number", "checkbox", "dropdown"), c.key
        assert c.tab in ("Explore", "Tyre", "Display", "Transient"), c.key
        if c.unit:
            assert c.label.endswith(f"({c.unit})"), c.label
        if c.kind in ("slider", "number"):
            assert c.min < c.max and c.step > 0 and c.min <= c.initial <= c.max, c.key
        if c.kind == "dropdown":
            assert c.initial in c.options and len(set(c.options)) == len(c.options), c.key
        for target in c.target.replace("|", ",").replace("/", ",").split(","):
            section, _, key = target.strip().partition(".")
            key = key.split("[")[0]
            known = {"slip": ALL_SLIP_KEYS + ("definition",), "tyre": TYRE_KEYS,
                     "solve": ("theory", "method", "grid"), "display": tuple(DISPLAY_FIELDS)}  # fmt: skip
            assert key in known[section], f"{c.key}: target {target!r} is not a scenario key"


def test_the_state_read_back_is_within_every_range():
    for name in ("default", "presets/fig_3_6.toml", "presets/fig_5_3.toml", "presets/fig_4_4.toml"):
        state = ExplorerState.of(load_scenario(name))
        for c in CONTROLS:
            v = c.get(state)
            if c.kind == "dropdown":
                assert v in c.options, (name, c.key, v)
            elif c.kind == "checkbox":
                assert isinstance(v, bool), (name, c.key)
            else:
                assert math.isfinite(float(v)), (name, c.key)


@pytest.mark.parametrize(
    ("key", "value", "dotted"),
    [
        ("sigma_y", 0.2, ("slip", "sigma_y", 0.2)),
        ("sigma_x", -0.1, ("slip", "sigma_x", -0.1)),
        ("phi", 3.0, ("slip", "phi", 3.0)),
        ("mu", 0.7, ("tyre", "mu", 0.7)),
        ("Fz", 4000.0, ("tyre", "Fz", 4000.0)),
        ("a", 0.09, ("tyre", "a", 0.09)),
        ("b", 0.06, ("tyre", "b", 0.06)),
        ("Rr", 0.35, ("tyre", "Rr", 0.35)),
        ("eps_gamma", 0.2, ("tyre", "eps_gamma", 0.2)),
        ("shape", "elliptical", ("tyre", "shape", "elliptical")),
        ("C_sigma", 4.0e4, ("tyre", "C_sigma", 4.0e4)),
        ("n_xi", 60, ("solve", "grid", [60, 40])),
        ("method", "numerical", ("solve", "method", "numerical")),
    ],
)
def test_a_control_edits_what_its_scenario_key_edits(key, value, dotted):
    base = default_scenario()
    state = ExplorerState.of(base)
    new = BY_KEY[key].set(state, value)
    assert new.scenario == base.with_overrides([dotted])
    if not isinstance(value, str):
        assert BY_KEY[key].get(new) == pytest.approx(value)


def test_composite_controls():
    st0 = ExplorerState.of(default_scenario())
    inf = BY_KEY["mu_inf"].set(BY_KEY["mu"].set(st0, 0.6), True)
    assert math.isinf(inf.scenario.tyre.mu) and BY_KEY["mu"].get(inf) == 0.6  # the slider keeps 0.6
    assert BY_KEY["mu"].disabled(inf)
    back = BY_KEY["mu_inf"].set(inf, False)
    assert back.scenario.tyre.mu == 0.6  # the finite μ comes back
    an = BY_KEY["aniso"].set(st0, 2.0)
    t = an.scenario.tyre
    assert t.ky == pytest.approx(2.0 * t.kx) and t.kx == pytest.approx(st0.scenario.tyre.kx)
    k = BY_KEY["stiff_mode"].set(st0, "k (N/m³)")
    assert "k" in k.scenario.tyre_spec and k.scenario.tyre == st0.scenario.tyre
    assert BY_KEY["k"].visible(k) and not BY_KEY["C_sigma"].visible(k)
    comp = BY_KEY["compliant"].set(BY_KEY["Cx"].set(st0, 7.0e5), True)
    assert (comp.scenario.tyre.Cx, comp.scenario.tyre.Cy) == (7.0e5, 2.4e5)
    # the classic spin slider keeps the camber ratio χγ = ϕγ/ϕ (1.8), also through ϕ = 0
    ex = BY_KEY["theory"].set(st0, "exact (Ch. 5)")
    ex = BY_KEY["phi_psi"].set(BY_KEY["phi_gamma"].set(ex, 2.7), 0.3)
    cl = BY_KEY["theory"].set(ex, "classic")
    assert cl.scenario.slip.phi == pytest.approx(3.0) and cl.chi_gamma == pytest.approx(0.9)
    z = BY_KEY["phi"].set(BY_KEY["phi"].set(cl, 0.0), 5.0)
    assert z.scenario.slip.phi_gamma == pytest.approx(4.5) and z.scenario.slip.phi_psi == pytest.approx(0.5)
    # a switch of slip definition keeps the operating point (1.9)-(1.12)
    g = BY_KEY["definition"].set(BY_KEY["sigma_x"].set(st0, 0.05), "geometrical (κx, α, γ, ϕψ)")
    s0, s1 = BY_KEY["sigma_x"].set(st0, 0.05).scenario.slip, g.scenario.slip
    assert (s1.sigma_x, s1.sigma_y) == pytest.approx((s0.sigma_x, s0.sigma_y))


def test_a_bad_value_is_a_clear_error_and_leaves_the_state():
    st0 = ExplorerState.of(default_scenario())
    thin = BY_KEY["thin"].set(st0, True)
    with pytest.raises(ValueError, match="thin"):
        BY_KEY["shape"].set(thin, "elliptical")
    with pytest.raises(ValueError, match="theory"):
        BY_KEY["theory"].set(st0, "quantum")
    assert st0.scenario == default_scenario()


VALUES = {
    c.key: (st.floats(c.min, c.max, allow_nan=False) if c.kind in ("slider", "number")
            else st.booleans() if c.kind == "checkbox" else st.sampled_from(c.options))
    for c in CONTROLS if c.key not in ("n_xi", "n_eta")
}  # fmt: skip


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.sampled_from(sorted(VALUES)).flatmap(lambda k: st.tuples(st.just(k), VALUES[k])), max_size=8)
)
def test_any_sequence_of_inputs_keeps_a_valid_state_and_reading_back_is_idempotent(moves):
    state = ExplorerState.of(default_scenario().with_solve(grid=[20, 4]))
    for key, value in moves:
        try:
            state = BY_KEY[key].set(state, value)
        except ValueError:
            continue  # refused with a message; the state stays
    # the state's controls, set again to the values they show, change nothing
    again = state
    for c in CONTROLS:
        vis = c.visible(again) if c.visible is not None else True
        dis = c.disabled(again) if c.disabled is not None else False
        if c.kind in ("slider", "number") and vis and not dis and c.min <= float(c.get(again)) <= c.max:
            again = c.set(again, c.get(again))
    a, b = state.scenario, again.scenario
    for k in ("sigma_x", "sigma_y", "phi_gamma", "phi_psi"):
        assert getattr(b.slip, k) == pytest.approx(getattr(a.slip, k), rel=1e-9, abs=1e-12)
    for k in ("a", "b", "Fz", "mu", "kx", "ky", "Rr", "eps_gamma"):
        assert getattr(b.tyre, k) == pytest.approx(getattr(a.tyre, k), rel=1e-9)
    assert b.solve == a.solve and b.tyre.shape == a.tyre.shape


@settings(max_examples=40, deadline=None)
@given(
    fz=st.floats(100.0, 1e4),
    a=st.floats(0.02, 0.2),
    rr=st.floats(0.1, 1.0),
    sy=st.floats(-0.5, 0.5),
    gamma=st.floats(-30.0, 30.0),
)
def test_typed_replace_equals_the_dict_round_trip(fz, a, rr, sy, gamma):
    base = default_scenario().with_slip(
        "geometrical", kappa_x=0.0, alpha_deg=3.0, gamma_deg=gamma, phi_psi=0.0
    )
    tyre = {**base.tyre_spec, "Fz": fz, "a": a, "Rr": rr}
    fast = base.replace(tyre=tyre)
    slow = base.with_overrides([("tyre", "Fz", fz), ("tyre", "a", a), ("tyre", "Rr", rr)])
    assert fast == slow  # the slip re-resolved against the new Rr (1.12b)
    s_fast = base.replace(
        slip={"definition": "geometrical", "kappa_x": 0.0, "alpha_deg": sy * 10, "gamma_deg": gamma}
    )
    s_slow = base.with_slip("geometrical", kappa_x=0.0, alpha_deg=sy * 10, gamma_deg=gamma)
    assert s_fast == s_slow
    with pytest.raises(ValueError, match="tyre.a"):
        base.replace(tyre={**base.tyre_spec, "a": -a})
