"""The transient figure presets (``presets/fig_4_*.toml``, ``presets/fig_6_*.toml``): every file loads
and runs with :func:`patchviz.solve_transient`, and each reproduces what the book states for its
figure: the rigid-carcass transients of Ch. 4 end after a distance 2a (Figs. 4.1-4.3), the compliant
ones relax to the rigid steady state (Figs. 4.4, 4.5, 6.3, 6.4), the linear models tend to the
linear law (Fig. 6.5), and the two-regime maps of Example 6.2.1 (Figs. 6.1, 6.2).

The full contact patch runs on a coarse grid (``with_solve(grid=...)``) to keep the module fast.
"""

from __future__ import annotations

import functools
import json
import math
import pathlib
import re

import numpy as np
import pytest

import patchviz
from patchviz.cli import main
from patchviz.core import models
from patchviz.scenario import load_scenario, scenario_from_dict

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIGURES = ("4.1", "4.2", "4.3", "4.4", "4.5", "6.1", "6.2", "6.3", "6.4", "6.5")
RIGID = ("4.1", "4.2", "4.3")
COMPLIANT = ("4.4", "4.5", "6.3", "6.4")
NONLINEAR = ("full_contact_patch", "scp_full", "scp_semi", "two_regime")
ALL_MODELS = {"full_contact_patch", "scp_full", "scp_semi", "scp_linear", "two_regime"}

# Table 6.1
MUFZ = 3000.0
A = 0.075
SIGMA_CR = 0.3
C_SIGMA = 3.0e4
CX, CY = 6.0e5, 2.4e5
N_XI = 40  # coarse grid of the full contact patch: h = 2a/40


def _path(fig: str) -> pathlib.Path:
    return ROOT / "presets" / f"fig_{fig.replace('.', '_')}.toml"


@functools.cache
def _preset(fig: str):
    return load_scenario(_path(fig))


def _coarse(scn, n_xi: int = N_XI, n_eta: int = 8):
    return scn.with_solve(grid=[n_xi, 1 if scn.tyre.thin else n_eta])


@functools.cache
def _run(fig: str, n_xi: int = N_XI, n_eta: int = 8):
    return patchviz.solve_transient(_coarse(_preset(fig), n_xi, n_eta))


def _steady(scn, method: str = "auto"):
    """The rigid-carcass steady state of the scenario's [slip] (the carcass does not change it)."""
    return patchviz.solve(scn, method=method, fields=method == "numerical")


def _forces(obj) -> np.ndarray:
    return np.array([float(obj.Fx), float(obj.Fy), float(obj.Mz)])


SCALE = np.array([MUFZ, MUFZ, MUFZ * A])  # N, N, N·m


# ------------------------------------------------------------------------ every preset
def test_every_transient_figure_has_a_preset():
    for fig in FIGURES:
        assert _path(fig).is_file(), fig
        scn = _preset(fig)
        assert scn.transient is not None, f"Fig. {fig}: no [transient] section"
        assert scn.meta["reference"] == f"Fig. {fig}"
        for key in ("title", "description", "note"):
            assert scn.meta.get(key, "").strip(), f"Fig. {fig}: meta.{key}"


NOTE_TOKENS = {
    "4.1": ("s̄ = s/2a = 1/3", "travelling edge", "B and C", "2/3"),
    "4.2": ("Cattaneo", "s̄ = 1/3, 2/3 and 1", "supercritical", "sliding edge"),
    "4.3": ("ϕ = −3", "+3", "Lemma 4.A.5", "exactly at s̄ = 1", "75 %"),
    "4.4": ("σy = 0.14", "σx = 0.14", "Cx = 6·10⁵", "k = 2.67·10⁷", "relaxation"),
    "4.5": ("ϕ = +0.07", "ϕ = −0.07", "σy = 0.14", "sliding edge"),
    "6.1": ("(6.52)", "σcr = 0.3", "70.4 %"),
    "6.2": ("70.4 %", "92.1 %", "98.44 %", "χλ = 1/3, 0.57 and 0.75", "4/7", "0.625"),
    "6.3": ("σy = 0.07", "0.21", "σx", "1648 N", "2100 N"),
    "6.4": ("(0.12, 0.12)", "σ = 0.17", "σχ", "(0.085, 0.14)", "(0.14, 0.085)"),
    "6.5": ("σx = 0.015", "0.03", "μ = ∞", "450 N", "0.125 m"),
}


@pytest.mark.parametrize("fig", FIGURES)
def test_notes_name_the_figure_and_its_numbers(fig):
    note = _preset(fig).meta["note"]
    assert f"Fig. {fig}" in note
    assert "s̄" in note, f"Fig. {fig}: the note should refer to the timeline s̄ = s/2a"
    for token in NOTE_TOKENS[fig]:
        assert token in note, f"Fig. {fig}: the note should mention {token!r}"
    sentences = [x for x in re.split(r"(?<!Fig\.)(?<!Sect\.)(?<!e\.g\.)(?<=[.!?])\s+", note) if x.strip()]
    assert 2 <= len(sentences) <= 4, sentences


@pytest.mark.parametrize("fig", FIGURES)
def test_presets_use_the_table_6_1_tyre(fig):
    scn = _preset(fig)
    t = scn.tyre
    assert (t.C_sigma, t.Fz, t.a, t.b, t.shape) == (C_SIGMA, 3000.0, A, 0.05, "rectangular")
    assert t.isotropic
    assert t.thin == (fig in ("4.3", "4.5"))
    assert t.mu == (math.inf if fig == "6.5" else 1.0)
    if fig in RIGID:
        assert t.rigid_carcass
    else:
        assert (t.Cx, t.Cy) == (CX, CY)
    assert scenario_from_dict(scn.to_dict()) == scn


@pytest.mark.parametrize("fig", FIGURES)
def test_preset_runs_with_finite_bounded_outputs(fig):
    scn = _preset(fig)
    tr = scn.transient
    run = _run(fig)
    assert list(run.models) == list(tr.models)
    assert (run.full is not None) == ("full_contact_patch" in tr.models)
    np.testing.assert_allclose(run.s, np.linspace(0.0, tr.distance, tr.n_out))
    t = scn.tyre
    for name, out in run.models.items():
        for k in ("Fx", "Fy", "Mz"):
            assert out[k].shape == run.s.shape and np.all(np.isfinite(out[k])), (name, k)
        if name in NONLINEAR:
            assert np.all(np.hypot(out["Fx"], out["Fy"]) <= t.mu * t.Fz * (1.0 + 1e-6)), name
    if run.full is not None:
        assert np.all(np.isfinite(run.full.sigma_prime)) and np.all(np.isfinite(run.full.delta))
    # the initial condition: zero force from the undeformed tyre, else the initial slips' steady state
    if tr.initial == "undeformed":
        for name, out in run.models.items():
            for k in ("Fx", "Fy", "Mz"):
                assert out[k][0] == pytest.approx(0.0, abs=1e-9), (name, k)
    else:
        i0 = tr.initial_slip
        start = _coarse(scn).replace_slip(sigma_x=i0.sigma_x, sigma_y=i0.sigma_y, phi=i0.phi)
        f0 = _forces(_steady(start, "numerical"))
        for name, out in run.models.items():
            got = np.array([out[k][0] for k in ("Fx", "Fy", "Mz")])
            assert np.all(np.abs(got - f0) <= 1e-9 * SCALE), name


# ------------------------------------------------------------------------ rigid carcass (Ch. 4.2)
@pytest.mark.parametrize("fig", RIGID)
def test_rigid_transients_end_at_s_2a(fig):
    """Any rigid-carcass transient with constant inputs is over after a distance 2a (4.11)."""
    scn = _coarse(_preset(fig))
    full = _run(fig).full
    steady = _steady(scn, "numerical")
    target = _forces(steady)
    i2a = N_XI  # one cell per step: s = 2a after n_xi steps
    assert full.s[i2a] == pytest.approx(2.0 * A, rel=1e-12)
    for k in range(i2a, full.s.size):
        got = np.array([full.Fx[k], full.Fy[k], full.Mz[k]])
        assert np.all(np.abs(got - target) <= 1e-9 * SCALE), (k, got, target)
    # the whole stress field is the steady one (same grid as the steady march)
    f = full.fields_at(2.0 * A)
    assert np.max(np.abs(f.qy - steady.fields.qy)) <= 1e-9 * np.max(np.abs(steady.fields.qy))
    assert np.max(np.abs(f.qx - steady.fields.qx)) <= 1e-9 * np.max(np.abs(steady.fields.qy))
    # and close to the closed form of the steady state (coarse grid)
    exact = _forces(_steady(scn))
    assert np.all(np.abs(target - exact) <= 2e-3 * SCALE)
    # not steady at s̄ = 1/3 (the snapshot of Figs. 4.1 and 4.3, panel (b) of Fig. 4.2)
    k3 = int(np.argmin(np.abs(full.s - 2.0 * A / 3.0)))
    assert abs(full.Fy[k3] - target[1]) > 0.05 * MUFZ


@pytest.mark.parametrize("fig", ("4.1", "4.2"))
def test_lateral_transients_are_steady_from_the_adhesion_length_on(fig):
    """Pure lateral slip: the steady field is reached once the travelling edge has passed the
    adhesion length λad = 2a(1 − σy/σcr) (3.28), here s̄ = 2/3 < 1."""
    scn = _preset(fig)
    sy = scn.slip.sigma_y
    assert sy == 0.1 and scn.slip.sigma_x == 0.0 and scn.slip.phi == 0.0
    n_xi = 60  # λad = 2a·2/3 is exactly 40 cells
    run = _run(fig, n_xi, 4)
    full = run.full
    target = _forces(_steady(_coarse(scn, n_xi, 4), "numerical"))
    lad = 2.0 * A * (1.0 - sy / SIGMA_CR)
    k_ad = int(round(lad / full.grid.h))
    assert full.s[k_ad] == pytest.approx(lad, rel=1e-12)
    for k in range(k_ad + 1, full.s.size):  # one cell after λad the split sliding cell has left
        got = np.array([full.Fx[k], full.Fy[k], full.Mz[k]])
        assert np.all(np.abs(got - target) <= 1e-9 * SCALE), k
    assert abs(full.Fy[k_ad - 2] - target[1]) > 1e-3 * MUFZ
    # ahead of the travelling edge ξ = s the new bristles adhere with uy = σy ξ (4.19)
    s3 = 2.0 * A / 3.0
    f = full.fields_at(s3)
    new = f.xi < s3 - 1e-12
    np.testing.assert_allclose(f.uy[new], sy * f.xi[new], rtol=1e-12, atol=1e-15)
    assert np.all(f.adhesion[new])
    kinds = {e.kind for e in full.edges_at(s3)}
    assert {"travelling", "sliding"} <= kinds
    travelling = next(e for e in full.edges_at(s3) if e.kind == "travelling")
    np.testing.assert_allclose(travelling.points[:, 0], A - s3, atol=1e-12)  # x = a − s (4.9)
    if fig == "4.1":
        # opposite-sign initial field: the stress behind the travelling edge still ends on the
        # negative (discordant) friction parabola at s̄ = 1/3, as drawn in Fig. 4.1
        assert np.min(f.qy) < 0.0 < np.max(f.qy)
        sliding = ~f.adhesion & (f.qz > 0.0)
        assert np.any(sliding) and np.all(f.xi[sliding] > 2.0 * A * 2.0 / 3.0)  # near the trailing edge
        np.testing.assert_allclose(f.qy[sliding], -f.qz[sliding], rtol=1e-9)  # on −μqz, μ = 1
        assert run.models["full_contact_patch"]["Fy"][0] == pytest.approx(-target[1], rel=1e-12)
    else:
        # full-sliding (Cattaneo-like) start at μFz; the sliding edge ξS = a(1 − σy/σcr) + s/2
        assert full.Fy[0] == pytest.approx(MUFZ, rel=1e-9)
        xs = full.edge_positions("sliding")
        theta = sy / SIGMA_CR
        for k in range(1, k_ad):
            expected = A * (1.0 - theta) + 0.5 * full.stored_s[k]
            assert np.all(np.abs(xs[k] - expected) <= 0.5 * full.grid.h), (k, xs[k], expected)


def test_fig_4_3_spin_transient_is_steady_exactly_at_s_bar_1():
    scn = _preset("4.3")
    assert (scn.slip.phi, scn.transient.initial_slip.phi) == (3.0, -3.0)
    assert abs(scn.slip.phi) < scn.tyre.phi_cr == pytest.approx(4.0)
    full = _run("4.3").full
    steady = _steady(_coarse(scn), "numerical")
    # the steady state is all adhesion: Fy = Cϕϕ = 75 % of μFz, no moment (3.36)
    exact = _steady(scn)
    assert float(exact.Fy) == pytest.approx(scn.tyre.C_phi * 3.0, rel=1e-12)
    assert float(exact.Fy) == pytest.approx(0.75 * MUFZ, rel=1e-12)
    assert abs(float(steady.Fy) - float(exact.Fy)) < 2e-3 * MUFZ
    s_bar = full.s / (2.0 * A)
    dev = np.abs(full.Fy - float(steady.Fy))
    assert np.all(dev[s_bar >= 1.0 - 1e-9] <= 1e-9 * MUFZ)
    assert np.all(np.abs(full.Mz[s_bar >= 1.0 - 1e-9] - float(steady.Mz)) <= 1e-9 * MUFZ * A)
    assert np.all(dev[s_bar <= 0.9 + 1e-9] > 0.01 * MUFZ)  # still far off at s̄ = 0.9
    assert full.Fy[0] == pytest.approx(-float(steady.Fy), rel=1e-12)
    # sliding only in the rear half ξ > a, never ahead of the centre (Lemma 4.A.5)
    front = full.grid.xi[0] <= A * (1.0 + 1e-12)
    slid = False
    for s in full.stored_s:
        adh = full.fields_at(s).adhesion[0]
        assert np.all(adh[front]), s
        slid |= bool(np.any(~adh))
    assert slid
    assert np.all(full.fields_at(2.0 * A).adhesion)


# ------------------------------------------------------------------------ compliant carcass
@pytest.mark.parametrize("fig", COMPLIANT)
def test_compliant_transients_relax_to_the_rigid_steady_state(fig):
    scn = _preset(fig)
    run = _run(fig)
    p, sl = scn.tyre, scn.slip
    exact = _forces(_steady(scn))
    discrete = _forces(_steady(_coarse(scn), "numerical"))
    assert scn.transient.distance >= 8.0 * A  # several relaxation lengths
    for name, out in run.models.items():
        end = np.array([out[k][-1] for k in ("Fx", "Fy", "Mz")])
        if name == "full_contact_patch":
            assert np.all(np.abs(end - discrete) <= 1e-4 * SCALE), (name, end, discrete)
        elif name == "scp_linear":  # the linear law (3.14) at σ′ = σ
            lin = np.array([
                p.C_sigma_x * sl.sigma_x,
                p.C_sigma_y * sl.sigma_y + p.C_phi * sl.phi,
                -p.C_M_sigma_y * sl.sigma_y + p.C_M_phi * sl.phi,
            ])  # fmt: skip
            assert np.all(np.abs(end - lin) <= 1e-4 * SCALE), (name, end, lin)
        else:
            assert np.all(np.abs(end - exact) <= 2e-4 * SCALE), (name, end, exact)
    if run.full is not None:
        # the carcass delays the steady state well beyond s = 2a (unlike Figs. 4.1-4.3)
        full = run.full
        i2a = N_XI
        gap = math.hypot(full.Fx[i2a] - discrete[0], full.Fy[i2a] - discrete[1])
        assert gap > 0.05 * MUFZ, gap
        np.testing.assert_allclose(full.delta[-1], [full.Fx[-1] / p.Cx, full.Fy[-1] / p.Cy], rtol=1e-9)
        np.testing.assert_allclose(full.sigma_prime[-1], [sl.sigma_x, sl.sigma_y], atol=1e-5)


def test_fig_4_4_longitudinal_step_relaxes_faster():
    """Subfigure (a) σx = 0.14 against (b) σy = 0.14: same steady stress, faster along x (Cx > Cy)."""
    scn = _coarse(_preset("4.4"))
    assert (scn.slip.sigma_x, scn.slip.sigma_y) == (0.0, 0.14)
    lat = _run("4.4").full
    lon = patchviz.solve_transient(scn.replace_slip(sigma_x=0.14, sigma_y=0.0)).full
    assert lon.Fx[-1] == pytest.approx(lat.Fy[-1], rel=1e-6)
    assert lat.Fy[-1] / MUFZ == pytest.approx(1.0 - (1.0 - 0.14 / SIGMA_CR) ** 3, abs=2e-3)  # 85 %
    i2a = N_XI
    assert lon.Fx[i2a] / lon.Fx[-1] > 0.95 > 0.9 > lat.Fy[i2a] / lat.Fy[-1] > 0.8
    np.testing.assert_allclose(lat.Fx, 0.0, atol=1e-9)
    np.testing.assert_allclose(lon.Fy, 0.0, atol=1e-9)


def test_fig_4_5_concordant_spin_raises_the_force():
    scn = _coarse(_preset("4.5"))
    assert (scn.slip.sigma_y, scn.slip.phi) == (0.14, 0.07)
    plus = _run("4.5").full
    minus = patchviz.solve_transient(scn.replace_slip(phi=-0.07)).full
    st_plus, st_minus = _steady(_preset("4.5")), _steady(_preset("4.5").replace_slip(phi=-0.07))
    assert st_plus.model == st_minus.model == "lateral_spin"
    assert float(st_plus.Fy) > float(st_minus.Fy)
    for run, st in ((plus, st_plus), (minus, st_minus)):
        assert abs(run.Fy[-1] - float(st.Fy)) < 2e-3 * MUFZ
        assert abs(run.Mz[-1] - float(st.Mz)) < 2e-3 * MUFZ * A
    assert plus.Fy[-1] > minus.Fy[-1]
    # the sliding edge moves forward (ξS decreases) while the carcass relaxes
    xs = plus.edge_positions("sliding")[:, 0]
    k1, k2 = N_XI, 2 * N_XI
    assert xs[k1] > xs[k2] > xs[-1] - 1e-12


# ------------------------------------------------------------------------ Ch. 6 models
def test_fig_6_3_all_five_models_and_the_order_at_s_bar_1():
    run = _run("6.3")
    assert set(run.models) == ALL_MODELS
    k = int(np.argmin(np.abs(run.s - 2.0 * A)))
    fy = {m: out["Fy"][k] for m, out in run.models.items()}
    exact = fy["full_contact_patch"]
    # the two-regime model follows the full contact patch more closely than the single contact points
    assert abs(fy["two_regime"] - exact) < abs(fy["scp_semi"] - exact) < abs(fy["scp_full"] - exact)
    # the book's other lateral input, σy = 0.21 (97 % of μFz)
    assert _steady(_preset("6.3").replace_slip(sigma_y=0.21)).Ft_over_muFz == pytest.approx(
        1.0 - (1.0 - 0.7) ** 3, rel=1e-12
    )


def test_fig_6_4_stays_below_the_transient_critical_slip():
    scn = _preset("6.4")
    sigma = math.hypot(scn.slip.sigma_x, scn.slip.sigma_y)
    assert sigma == pytest.approx(0.17, abs=5e-4)
    chi = models.chi_lambda(scn.tyre)
    assert chi == pytest.approx(0.625, rel=1e-12)
    assert sigma < models.transient_critical_slip(scn.tyre) == pytest.approx(0.1875, rel=1e-12)
    run = _run("6.4")
    st = _steady(scn)
    for name, out in run.models.items():
        assert np.all(np.hypot(out["Fx"], out["Fy"]) < MUFZ), name
        assert out["Fx"].max() > 1.01 * float(st.Fx), name  # Fx overshoots while Fy lags
    assert set(run.models) == {"full_contact_patch", "scp_full", "scp_semi", "two_regime"}


def test_fig_6_5_linear_models_follow_the_linear_law():
    scn = _preset("6.5")
    p, sx = scn.tyre, scn.slip.sigma_x
    assert (sx, scn.slip.sigma_y, scn.slip.phi) == (0.015, 0.0, 0.0) and math.isinf(p.mu)
    run = _run("6.5")
    assert set(run.models) == {"full_contact_patch", "scp_linear", "two_regime"}
    lin = p.C_sigma * sx  # 450 N
    assert lin == pytest.approx(450.0)
    s = run.s
    # exponentials with the conventional (6.11) and the enhanced (6.55) relaxation lengths
    lam = models.relaxation_lengths(p)[0, 0]
    lam_e = models.enhanced_translational_relaxation_lengths(p)[0, 0]
    assert lam == pytest.approx(C_SIGMA / CX, rel=1e-12)
    assert lam_e == pytest.approx(A + C_SIGMA / CX, rel=1e-12)
    np.testing.assert_allclose(
        run.models["scp_linear"]["Fx"], lin * (1.0 - np.exp(-s / lam)), atol=1e-4 * lin
    )
    np.testing.assert_allclose(
        run.models["two_regime"]["Fx"], lin * (1.0 - np.exp(-s / lam_e)), atol=1e-4 * lin
    )
    for name, out in run.models.items():
        assert out["Fx"][-1] == pytest.approx(lin, rel=2e-4), name
        np.testing.assert_allclose(out["Fy"], 0.0, atol=1e-9)
        np.testing.assert_allclose(out["Mz"], 0.0, atol=1e-9)
        assert np.all(np.diff(out["Fx"]) >= -1e-6 * lin), name
    # the full contact patch never slides (vanishing sliding) and lies between the two models early on
    full = run.full
    np.testing.assert_allclose(full.adhesion_fraction, 1.0)
    k = int(np.argmin(np.abs(s - 2.0 * A)))
    fx = {m: out["Fx"][k] for m, out in run.models.items()}
    assert fx["two_regime"] < fx["full_contact_patch"] < fx["scp_linear"]
    # with μ = 1 the steady force would be 5 % lower: 427.9 N, as quoted in the note
    assert float(_steady(scn.with_tyre(mu=1.0)).Fx) == pytest.approx(427.875, rel=1e-12)


def test_fig_6_1_slip_functions_invert_the_steady_force():
    scn = _preset("6.1")
    p, sl = scn.tyre, scn.slip
    assert (sl.sigma_x, sl.sigma_y) == (0.06, 0.08)
    st = _steady(scn)
    assert float(st.Ft_over_muFz) == pytest.approx(1.0 - (2.0 / 3.0) ** 3, rel=1e-12)  # 70.4 %
    assert (round(float(st.Fx)), round(float(st.Fy)), round(float(st.Ft))) == (1267, 1689, 2111)
    # a point of the surfaces of Fig. 6.1: σ̂(F(σ)) = σ (6.52)
    sx, sy = models.translational_slip_function(p, float(st.Fx), float(st.Fy))
    assert (float(sx), float(sy)) == pytest.approx((0.06, 0.08), rel=1e-12)
    F = np.linspace(0.0, MUFZ * (1.0 - 1e-9), 201)
    tot, _ = models.translational_slip_function(p, F, 0.0 * F)
    np.testing.assert_allclose(tot, SIGMA_CR * (1.0 - np.cbrt(1.0 - F / MUFZ)), rtol=1e-12, atol=1e-15)
    assert np.all(np.diff(tot) > 0.0) and tot[-1] > 0.998 * SIGMA_CR  # σ̂ → σcr at the circle
    assert np.diff(tot)[-1] > 100.0 * np.diff(tot)[0]  # with an unbounded slope
    # the two-regime run approaches that point, inside the circle, Fx ahead of Fy (λ′x < λ′y)
    out = _run("6.1").models["two_regime"]
    resid = np.hypot(*(np.asarray(v) for v in models.translational_slip_function(p, out["Fx"], out["Fy"])))
    assert np.all(np.hypot(out["Fx"], out["Fy"]) < MUFZ)
    assert abs(out["Fx"][-1] - float(st.Fx)) < 0.01 * float(st.Fx)
    assert abs(out["Fy"][-1] - float(st.Fy)) < 0.01 * float(st.Fy)
    assert resid[-1] == pytest.approx(0.1, rel=1e-2)
    k = int(np.argmin(np.abs(_run("6.1").s - 2.0 * A)))
    assert out["Fx"][k] / float(st.Fx) > out["Fy"][k] / float(st.Fy)
    lam = np.diag(models.enhanced_translational_relaxation_lengths(p))
    np.testing.assert_allclose(lam, [0.125, 0.2], rtol=1e-12)


FIG_6_2 = ((1.0 / 3.0, 70.4, 1), (0.57, 92.1, 1), (0.75, 98.44, 2))


@pytest.mark.parametrize(("chi", "printed", "digits"), FIG_6_2)
def test_fig_6_2_maximum_steady_force_at_the_transient_critical_slip(chi, printed, digits):
    scn = _preset("6.2")
    # a carcass with the relaxation ratio χλ: λ′x = a + Cσ/Cx = 0.125 m, λ′y = λ′x/χλ (6.55)
    cy = C_SIGMA / (0.125 / chi - A)
    tyre = scn.with_tyre(Cy=cy)
    assert models.chi_lambda(tyre.tyre) == pytest.approx(chi, rel=1e-12)
    s_chi = models.transient_critical_slip(tyre.tyre)
    assert s_chi == pytest.approx(chi * SIGMA_CR, rel=1e-12)
    share = 1.0 - (1.0 - chi) ** 3  # (3.31a) at σ = χλσcr
    pt = tyre.replace_slip(sigma_x=s_chi / math.sqrt(2.0), sigma_y=s_chi / math.sqrt(2.0))
    st = _steady(pt)
    assert float(st.Ft_over_muFz) == pytest.approx(share, rel=1e-12)
    if chi == 0.57:  # 92.05 %: the printed 92.1 % is χλ = 4/7 = 0.571 (PHYSICS.md)
        assert abs(100.0 * share - printed) < 0.06
        assert round(100.0 * (1.0 - (3.0 / 7.0) ** 3), digits) == printed
    else:
        assert round(100.0 * share, digits) == printed
    # the two-regime force never leaves the friction circle: it grows to the steady force
    out = patchviz.solve_transient(pt).models["two_regime"]
    ft = np.hypot(out["Fx"], out["Fy"])
    assert np.all(ft <= float(st.Ft) * (1.0 + 1e-6)) and ft.max() < MUFZ
    assert np.all(np.diff(ft) >= -1e-6 * MUFZ)


def test_fig_6_2_preset_sits_on_the_transient_critical_slip():
    scn = _preset("6.2")
    p, sl = scn.tyre, scn.slip
    assert models.chi_lambda(p) == pytest.approx(0.625, rel=1e-12)
    assert sl.sigma_x == sl.sigma_y
    assert math.hypot(sl.sigma_x, sl.sigma_y) == pytest.approx(models.transient_critical_slip(p), rel=1e-12)
    assert models.transient_critical_slip(p, sharp=True) == pytest.approx(0.292, abs=5e-4)
    st = _steady(scn)
    assert round(100.0 * float(st.Ft_over_muFz), 1) == 94.7
    out = _run("6.2").models["two_regime"]
    ft = np.hypot(out["Fx"], out["Fy"])
    assert ft.max() < MUFZ and ft[-1] == pytest.approx(float(st.Ft), rel=1e-3)
    k = int(np.argmin(np.abs(_run("6.2").s - 2.0 * A)))
    assert out["Fx"][k] > out["Fy"][k]  # Fx runs ahead of Fy


# ------------------------------------------------------------------------ CLI
def test_cli_json_of_the_fig_6_3_preset(capsys):
    assert main(["solve", str(_path("6.3")), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    n = _preset("6.3").transient.n_out
    assert len(d["s"]) == n and d["s"][-1] == pytest.approx(1.2)
    assert set(d["models"]) == ALL_MODELS
    for out in d["models"].values():
        assert set(out) >= {"Fx", "Fy", "Mz"} and all(len(out[k]) == n for k in ("Fx", "Fy", "Mz"))
        assert all(math.isfinite(v) for v in out["Fy"])
