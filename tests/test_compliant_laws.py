"""The compliant-carcass transient (4.45)-(4.49) with the friction laws whose adhesion limit
depends on the bristle's state (static/kinetic, velocity): the Newton of δ = S Ft(δ) converges at
every step (residual within the solver's tolerance, no step at the pass limit), its solution is
the law's own (no held state left), its Jacobian is exact, the run reaches its own steady state,
and the reductions to Coulomb's law are bitwise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from patchviz.core import table_6_1
from patchviz.core.laws import Coulomb, StaticKinetic, Velocity
from patchviz.core.steady import adhesion_tolerance, friction_face, solve_numerical
from patchviz.core.transient import _NO_HELD, _NO_STATE, TransientInput, _pass, solve_transient

COMP = table_6_1("rectangular", compliant=True)
MUFZ = COMP.mu * COMP.Fz
PASS_LIMIT = 50  # the solver's limit of Newton passes per step
LAWS = [StaticKinetic(1.0, 0.7), Velocity(1.0, 0.7, 3.0, 1.0), Velocity(1.0, 0.6, 2.0, 1.5)]
IDS = ["static_kinetic", "velocity", "velocity-delta-1.5"]


def _residual_over_tolerance(r):
    """|δ − S Ft(δ)|₁ at every step over the solver's tolerance on the Newton step,
    1e-11 (|δ(s)|₁ + h)."""
    p = r.params
    d = r.delta
    res = np.abs(d[1:, 0] - r.Fx[1:] / p.Cx) + np.abs(d[1:, 1] - r.Fy[1:] / p.Cy)
    return res / (1e-11 * (np.abs(d[:-1]).sum(axis=1) + r.grid.h))


def _free_pass(r, step, delta, jac=False):
    """The law's own pass (no held state) of a stored step at the carcass deflection ``delta``:
    (dst ux, uy, states, res)."""
    p, g = r.params, r.grid
    src = r.field_slots[step - 1]
    ux = np.empty(g.shape)
    uy = np.empty(g.shape)
    st = np.empty(g.shape)
    c = r._correction(step - 1)
    res = np.zeros(9)
    d = np.asarray(delta) - r.delta[step - 1]
    _pass(r.field_ux[src], r.field_uy[src], ux, uy, r.field_state[src].copy(), st, c, np.empty_like(c), r.bdf,
          float(p.kx), float(p.ky), *friction_face(p, r.Vr), adhesion_tolerance(p), g.h, g.xL, g.eta, g.width,
          g.xi, g.n_full, g.partial, g.qz_march, *(float(v) for v in r.step_inputs[step - 1]), float(d[0]),
          float(d[1]), jac, -1, False, _NO_STATE, _NO_STATE, _NO_STATE, _NO_STATE, _NO_STATE, _NO_HELD, False,
          res)  # fmt: skip
    return ux, uy, st, res


@pytest.mark.parametrize("law", LAWS, ids=IDS)
@pytest.mark.parametrize(
    "prog, passes",
    [(TransientInput.step(0.05, 0.1, 1.0), 4.0), (TransientInput.step(0.0, 0.3, 0.0), 6.0)],
    ids=["combined", "lateral"],
)
def test_newton_converges_at_every_step(law, prog, passes):
    p = COMP.replace(friction=law)
    r = solve_transient(p, prog, 6 * p.a, store="none", Vr=10.0)  # 100 x 40, 300 steps
    it = r.newton_iterations[1:]
    assert it.max() < PASS_LIMIT
    # mean passes per step (Coulomb: about 2); the combined input is the benchmark's
    assert it.mean() <= passes
    assert _residual_over_tolerance(r).max() <= 4.0  # |I − S dFt/dδ| <= 4: the step's bound


@pytest.mark.parametrize("law", LAWS, ids=IDS)
def test_solution_is_the_laws_own_and_the_jacobian_exact(law):
    """At every stored step the law's own pass at the run's δ gives the run's states (the held
    states of the Newton were the law's at convergence), field and forces, and its Jacobian
    dFt/dδ matches central differences."""
    p = COMP.replace(friction=law)
    r = solve_transient(p, TransientInput.step(0.05, 0.1, 1.0), 3 * p.a, n_xi=60, n_eta=10, Vr=10.0)
    g = r.grid
    for step in range(1, r.s.size):
        k = r.field_slots[step]
        ux, uy, st, res = _free_pass(r, step, r.delta[step])
        assert np.array_equal(st[g.valid], r.field_state[k][g.valid])
        # (the BDF2 corrections are regenerated, to rounding)
        scale = np.abs(r.field_uy[k]).max() + np.abs(r.field_ux[k]).max()
        assert np.abs(ux - r.field_ux[k])[g.valid].max() <= 1e-13 * scale
        assert np.abs(uy - r.field_uy[k])[g.valid].max() <= 1e-13 * scale
        for a, b in ((res[0], r.Fx[step]), (res[1], r.Fy[step]), (res[2] / p.a, r.Mz[step] / p.a)):
            assert abs(a - b) <= 1e-12 * MUFZ
    ex = r.step_fields(r.s.size - 1)[3]
    assert np.array_equal(ex, r.excess[-1])
    for step in (30, 60, 85):
        d0 = r.delta[step]
        J = _free_pass(r, step, d0, jac=True)[3][4:8].reshape(2, 2)
        eps = 1e-9
        num = np.empty((2, 2))
        for col in range(2):
            e = np.zeros(2)
            e[col] = eps
            fp = _free_pass(r, step, d0 + e)[3]
            fm = _free_pass(r, step, d0 - e)[3]
            num[:, col] = (fp[:2] - fm[:2]) / (2 * eps)
        np.testing.assert_allclose(J, num, rtol=2e-5, atol=1e-4 * np.abs(num).max())


@pytest.mark.parametrize("law", LAWS[:2], ids=IDS[:2])
def test_compliant_run_reaches_its_own_steady_state(law):
    """(With δ = 1.5 the sliding speed can have several roots, and the compliant path may settle
    on another steady solution than the steady march's.)"""
    p = COMP.replace(friction=law)
    sl = (0.05, 0.12, 1.0)
    r = solve_transient(p, TransientInput.step(*sl), 40 * p.a, n_xi=40, n_eta=6, store="none", Vr=8.0)
    assert r.newton_iterations.max() < PASS_LIMIT
    assert _residual_over_tolerance(r).max() <= 4.0
    st = solve_numerical(p.replace(Cx=None, Cy=None), *sl, n_xi=40, n_eta=6, fields=False, Vr=8.0)
    assert abs(r.Fx[-1] - float(st.Fx)) < 1e-8 * MUFZ
    assert abs(r.Fy[-1] - float(st.Fy)) < 1e-8 * MUFZ
    assert abs(r.Mz[-1] - float(st.Mz)) < 1e-8 * MUFZ * p.a


@pytest.mark.parametrize(
    "law",
    [StaticKinetic(1.0, 1.0), Velocity(1.0, 0.6, math.inf, 1.0), Velocity(1.0, 1.0, 2.0, 1.5)],
    ids=["mus=muk", "vS=inf", "velocity mus=muk"],
)
def test_reductions_to_coulomb_are_bitwise(law):
    prog = TransientInput.step(0.05, 0.1, 1.0)
    a = solve_transient(
        COMP.replace(friction=Coulomb(1.0)), prog, 3 * COMP.a, n_xi=60, n_eta=10, store="none"
    )
    b = solve_transient(COMP.replace(friction=law), prog, 3 * COMP.a, n_xi=60, n_eta=10, store="none", Vr=7.0)
    for k in ("Fx", "Fy", "Mz", "delta", "newton_iterations"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
