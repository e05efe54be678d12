"""Accuracy of the classic numerical march and of the transient where the sliding direction
rotates (spin, an anisotropic tread): observed order of convergence and the error at the default
grid 100 × 40 against converged references (fine grid + Richardson, docs/NUMERICS.md), and the
``[solve] richardson`` key.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import patchviz
from patchviz import cli
from patchviz.core import table_6_1
from patchviz.core.grid import make_grid
from patchviz.core.steady import march
from patchviz.core.transient import TransientInput, solve_transient
from patchviz.scenario import default_scenario

NS = [200, 400, 800, 1600]  # cells per row of the convergence study (40 rows)
SPIN_RATIOS = [0.5, 2.0, 10.0, 100.0]  # ϕ/ϕcr
MUS = [0.05, 0.3, 1.0]


def forces(params, sx, sy, phi, n_xi, n_eta=40, second_order=True):
    r = march(params, sx, sy, phi, make_grid(params, n_xi, n_eta), second_order=second_order)
    return np.array([float(r["Fx"]), float(r["Fy"]), float(r["Mz"])])


def reference(params, sx, sy, phi, n_eta=40, n=3200):
    """Converged in ξ: Richardson of the (second-order) march on n/2 and n cells per row."""
    a = forces(params, sx, sy, phi, n // 2, n_eta)
    b = forces(params, sx, sy, phi, n, n_eta)
    return (4.0 * b - a) / 3.0


def norm(params, d):
    """|ΔFx| + |ΔFy| in μFz plus |ΔMz| in μFz·a."""
    s = params.friction.mu_static * params.Fz
    return (abs(d[0]) + abs(d[1])) / s + abs(d[2]) / (s * params.a)


def observed_order(ns, errors):
    slope, _ = np.polyfit(np.log(np.asarray(ns, dtype=float)), np.log(np.asarray(errors)), 1)
    return -slope


def study(params, sx, sy, phi, second_order=True):
    ref = reference(params, sx, sy, phi)
    errs = [norm(params, forces(params, sx, sy, phi, n, second_order=second_order) - ref) for n in NS]
    return observed_order(NS, errs), ref


@pytest.mark.parametrize("shape", ["rectangular", "elliptical"])
@pytest.mark.parametrize("mu", MUS)
def test_second_order_with_rotating_sliding_direction(shape, mu):
    """ϕ/ϕcr in [0.5, 100], μ in {0.05, 0.3, 1}, pure spin and combined slip with spin: observed
    order >= 1.8, and at 100 × 40 forces within 0.1 % of μFz, Mz within 0.2 % of μFz·a."""
    p = table_6_1(shape).replace(mu=mu)
    s = mu * p.Fz
    for ratio in SPIN_RATIOS:
        phi = ratio * p.phi_cr
        for sx, sy in ((0.0, 0.0), (0.02, 0.05)):
            order, ref = study(p, sx, sy, phi)
            assert order >= 1.8, (shape, mu, ratio, sx, sy, order)
            d = forces(p, sx, sy, phi, 100) - ref
            assert max(abs(d[0]), abs(d[1])) < 1e-3 * s, (shape, mu, ratio, sx, sy, d)
            assert abs(d[2]) < 2e-3 * s * p.a, (shape, mu, ratio, sx, sy, d)


@pytest.mark.parametrize("shape", ["rectangular", "elliptical"])
def test_anisotropic_tread_second_order(shape):
    base = table_6_1(shape)
    s = base.mu * base.Fz
    for kx, ky in ((0.6, 1.5), (2.0, 1.0)):
        p = base.replace(kx=base.kx * kx, ky=base.kx * ky)
        for ratio, sx, sy in ((0.0, 0.05, 0.1), (2.0, 0.0, 0.0), (10.0, 0.02, 0.05), (100.0, 0.0, 0.0)):
            phi = ratio * p.phi_cr
            order, ref = study(p, sx, sy, phi)
            assert order >= 1.8, (shape, kx, ky, ratio, order)
            d = forces(p, sx, sy, phi, 100) - ref
            assert max(abs(d[0]), abs(d[1])) < 1e-3 * s and abs(d[2]) < 2e-3 * s * p.a, d


def test_plain_return_mapping_is_first_order():
    """The study separates the orders: the plain return mapping (implicit Euler in the sliding
    direction) is first order with spin, and off by about 1 % of μFz at 100 × 40 at ϕ = 25ϕcr."""
    p = table_6_1("rectangular")
    order, ref = study(p, 0.0, 0.0, 25.0 * p.phi_cr, second_order=False)
    assert 0.8 < order < 1.3
    d = forces(p, 0.0, 0.0, 25.0 * p.phi_cr, 100, second_order=False) - ref
    assert abs(d[1]) > 5e-3 * p.mu * p.Fz


def test_default_grid_against_references_converged_in_both_directions():
    """At 100 × 40 against references converged in ξ and η (320 rows): pure spin and combined
    slip with spin on both shapes (the η error of the midpoint rule included)."""
    for shape in ("rectangular", "elliptical"):
        p = table_6_1(shape)
        s = p.mu * p.Fz
        for ratio, sx, sy in ((2.0, 0.0, 0.0), (100.0, 0.0, 0.0), (10.0, 0.05, 0.1)):
            phi = ratio * p.phi_cr
            ref = reference(p, sx, sy, phi, n_eta=320, n=3200)
            d = forces(p, sx, sy, phi, 100) - ref
            assert max(abs(d[0]), abs(d[1])) < 1e-3 * s, (shape, ratio, d)
            assert abs(d[2]) < 2e-3 * s * p.a, (shape, ratio, d)


def test_issue_case_pure_spin_100():
    """`patchviz solve default --set slip.sigma_y=0.0 --set slip.phi=100.0`: Fy within 0.1 % of
    μFz of the converged 281.0 N (it printed 312.2 N with the first-order march)."""
    scn = default_scenario().with_slip(sigma_x=0.0, sigma_y=0.0, phi=100.0)
    r = patchviz.solve(scn)
    assert r.method == "numerical"
    ref = reference(scn.tyre, 0.0, 0.0, 100.0, n_eta=320, n=3200)
    assert abs(float(r.Fy) - ref[1]) < 1e-3 * 3000.0
    assert abs(float(r.Fy) - 281.0) < 1.0


# ---------------------------------------------------------------------------- [solve] richardson
def test_richardson_key_values_and_errors():
    scn = default_scenario().with_slip(sigma_y=0.05, phi=20.0)
    assert scn.solve.richardson == "auto" and not scn.solve.use_richardson
    assert "richardson" not in scn.to_dict()["solve"]  # the default is not written
    on = scn.with_solve(richardson=True)
    assert on.to_dict()["solve"]["richardson"] is True
    a = patchviz.solve(scn, fields=False)
    b = patchviz.solve(on, fields=False)
    assert a.model == "march" and b.model == "march-richardson"
    assert float(a.Fy) != float(b.Fy) and abs(float(a.Fy) - float(b.Fy)) < 1e-3 * 3000.0
    sw = patchviz.sweep(on, sigma_y=np.array([0.05]))
    assert float(sw.Fy[0]) == pytest.approx(float(b.Fy), rel=1e-12)
    d = json.loads(json.dumps(on.to_dict()))
    assert patchviz.solve(d, fields=False).model == "march-richardson"
    for bad in (1, "yes", None, 0.5, "true"):
        with pytest.raises(ValueError, match=r"solve\.richardson = .* valid values: true, false, 'auto'"):
            scn.with_solve(richardson=bad)


def test_richardson_on_the_command_line(capsys):
    base = ["solve", "default", "--json", "--set", "slip.phi=20.0"]
    assert cli.main(base + ["--set", "solve.richardson=true"]) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "march-richardson"
    assert cli.main(base + ["--set", 'solve.richardson="auto"']) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "march"
    try:
        rc = cli.main(base + ["--set", "solve.richardson=2"])
    except SystemExit as e:  # argparse-style exit
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "solve.richardson = 2" in err


# ---------------------------------------------------------------------------- transient (Ch. 4)
def transient_forces(params, sl, n_xi, sbar=(0.5, 1.0), n_eta=8):
    """(Fx, Fy, Mz) at s = s̄·2a of a step input from the undeformed tyre (rows fixed)."""
    r = solve_transient(params, TransientInput.step(*sl), max(sbar) * 2 * params.a, n_xi=n_xi, n_eta=n_eta,
                        store="none")  # fmt: skip
    k = [int(round(sb * n_xi)) for sb in sbar]
    return np.column_stack([r.Fx[k], r.Fy[k], r.Mz[k]])


@pytest.mark.parametrize(
    "shape, compliant, ratio, sx, sy",
    [("rectangular", False, 100.0, 0.0, 0.0), ("elliptical", False, 10.0, 0.02, 0.05),
     ("rectangular", True, 2.0, 0.0, 0.0)],
    ids=["rect-spin-100", "ellipse-combined-10", "compliant-spin-2"],
)  # fmt: skip
def test_transient_second_order_with_spin(shape, compliant, ratio, sx, sy):
    """The transient marches with the same BDF2 friction step: observed order >= 1.8 in the
    cell (= step) size with spin, rigid and compliant carcass, and at n_xi = 100 forces within
    0.1 % of μFz, Mz within 0.2 % of μFz·a of the converged transient (the plain return mapping
    was first order here)."""
    p = table_6_1(shape, compliant=compliant)
    sl = (sx, sy, ratio * p.phi_cr)
    ref = (4.0 * transient_forces(p, sl, 1600) - transient_forces(p, sl, 800)) / 3.0
    ns = [100, 200, 400]
    s = p.mu * p.Fz
    errs = []
    for n in ns:
        d = transient_forces(p, sl, n) - ref
        errs.append(np.max((np.abs(d[:, 0]) + np.abs(d[:, 1])) / s + np.abs(d[:, 2]) / (s * p.a)))
        if n == 100:
            assert np.abs(d[:, :2]).max() < 1e-3 * s and np.abs(d[:, 2]).max() < 2e-3 * s * p.a, d
    assert observed_order(ns, errs) >= 1.8, errs
