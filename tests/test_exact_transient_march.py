"""The exact theory's transient by the march along the circles about Cγ (Sect. 5.1.2, (5.22)-(5.26),
rigid carcass): against the traced reference route (every node retraced at every output), against
the closed forms in vanishing sliding with its order of convergence, and its steady state."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from patchviz.core import exact
from patchviz.core.grid import make_grid
from patchviz.core.params import table_6_1

RECT = table_6_1("rectangular")
ELL = table_6_1("elliptical")
PG, PP = 3.0, 0.333  # Figs. 5.3/5.4: ϕ = 3.33 1/m, χγ = 0.9


def fitted_order(h, err) -> float:
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def _scale(p):
    """μFz (N) and μFz·a (N·m); Fz and Fz·a in vanishing sliding."""
    f = p.Fz * (1.0 if math.isinf(p.mu) else p.mu)
    return f, f * p.a


@pytest.mark.parametrize("mu", [1.0, math.inf], ids=["mu1", "mu_inf"])
@pytest.mark.parametrize("shape", ["rectangular", "elliptical"])
def test_march_agrees_with_the_traced_route_at_100x40(shape, mu) -> None:
    """Step input with camber and turn spin (Figs. 5.3/5.4): forces within 0.1 % of μFz and Mz
    within 0.2 % of μFz·a of the traced reference on the same 100 x 40 grid, at every output."""
    p = replace(table_6_1(shape), mu=mu)
    g = make_grid(p, 100, 40)
    args = (p, [0.0], 0.05, 0.1, PG, PP, 0.3)
    m = exact.solve_exact_transient(*args, n_out=7, grid=g, fields=False)
    t = exact.solve_exact_transient_traced(*args, n_out=7, grid=g, fields=False)
    F, M = _scale(p)
    assert np.max(np.abs(m.Fx - t.Fx)) < 1e-3 * F
    assert np.max(np.abs(m.Fy - t.Fy)) < 1e-3 * F
    assert np.max(np.abs(m.Mz - t.Mz)) < 2e-3 * M
    assert np.max(np.abs(m.adhesion_fraction - t.adhesion_fraction)) < 0.02
    assert m.Fx[0] == 0.0 and m.Fy[0] == 0.0


def test_outputs_between_the_steps_and_a_steady_start_of_other_camber() -> None:
    """More outputs than steps (partial last steps) and an initial steady state of another ϕγ
    (other circles: each sample's own steady state), against the traced route; the node fields
    and the travelling edge (5.19) agree too."""
    p = RECT
    g = make_grid(p, 30, 12)
    args = (p, [0.0], 0.05, 0.1, PG, PP, 0.09)
    kw = dict(n_out=91, grid=g, initial=("steady", (0.0, -0.1, 1.0, 0.0)))
    m = exact.solve_exact_transient(*args, **kw)
    t = exact.solve_exact_transient_traced(*args, **kw)
    F, M = _scale(p)
    assert np.max(np.abs(m.Fy - t.Fy)) < 3e-3 * F and np.max(np.abs(m.Fx - t.Fx)) < 3e-3 * F
    assert np.max(np.abs(m.Mz - t.Mz)) < 5e-3 * M
    assert np.mean((m.age < 0) == (t.age < 0)) > 0.99
    err = np.hypot(m.ux - t.ux, m.uy - t.uy)
    assert np.quantile(err, 0.95) < 2e-2 * np.abs(t.uy).max()


def test_varying_camber_is_traced_and_the_march_refuses_it() -> None:
    p = RECT
    g = make_grid(p, 20, 8)
    knots = [0.0, 0.1]
    a = exact.solve_exact_transient(p, knots, 0.02, 0.05, [0.0, 3.0], 0.5, 0.1, n_out=5, grid=g)
    b = exact.solve_exact_transient_traced(p, knots, 0.02, 0.05, [0.0, 3.0], 0.5, 0.1, n_out=5, grid=g)
    assert np.array_equal(a.Fy, b.Fy) and np.array_equal(a.ux, b.ux)
    with pytest.raises(ValueError, match="route = 'march' needs a constant camber spin"):
        exact.solve_exact_transient(
            p, knots, 0.02, 0.05, [0.0, 3.0], 0.5, 0.1, n_out=5, grid=g, route="march"
        )
    with pytest.raises(ValueError, match="route = 'bogus' is not valid"):
        exact.solve_exact_transient(p, [0.0], 0.02, 0.05, 1.0, 0.5, 0.1, grid=g, route="bogus")


@pytest.mark.parametrize("p", [RECT, ELL], ids=["rectangle", "ellipse"])
def test_vanishing_sliding_converges_to_5_24_at_second_order(p) -> None:
    """μ = ∞, constant inputs from the undeformed tyre: the node fields and Fy against the closed
    forms (5.24)-(5.26) while the travelling edge crosses the patch, Fy with the closed form on
    the same quadrature (the samples of the circles about Cγ with their area weights,
    :func:`patchviz.core.exact.force_points` with the run's step H); fitted order >= 1.8
    (measured on 25 x 10 ... 200 x 80: 2.0 for the fields on both shapes, 2.0 and 1.9 for Fy on
    the rectangle and the ellipse)."""
    p = replace(p, mu=math.inf)
    hs, e_u, e_f = [], [], []
    for n, m in ((25, 10), (50, 20), (100, 40)):
        g = make_grid(p, n, m)
        r = exact.solve_exact_transient(p, [0.0], 0.05, 0.1, PG, PP, 0.15, n_out=6, grid=g)
        fx, fy, fw = exact.force_points(p, g, PG, step=r.step, uniform=True)
        eu, ef = [], []
        for k in (1, 2, 3, 4):
            cf = exact.transient_closed_form(p, 0.05, 0.1, PG, PP, g.x, g.y, float(r.s[k]))
            eu.append(np.quantile(np.hypot(cf["ux"] - r.ux[k], cf["uy"] - r.uy[k]), 0.99))
            cs = exact.transient_closed_form(p, 0.05, 0.1, PG, PP, fx, fy, float(r.s[k]))
            ef.append(abs(float((p.ky * cs["uy"] * fw).sum()) - r.Fy[k]))
        hs.append(exact.grid_step(g))
        e_u.append(max(eu))
        e_f.append(max(ef))
    assert fitted_order(hs, e_u) >= 1.8
    assert fitted_order(hs, e_f) >= 1.8
    assert e_u[-1] < 1e-6 and e_f[-1] < 5e-5 * p.Fz


@pytest.mark.parametrize("p", [RECT, ELL], ids=["rectangle", "ellipse"])
def test_march_reaches_the_steady_state_of_the_numerical_route(p) -> None:
    """Limited friction: beyond the longest path through the patch the transient is the steady
    state of :func:`solve_exact_numerical` on the same grid (the same circles and node map; the
    samples differ only by the equal steps along the arcs)."""
    g = make_grid(p, 60, 24)
    r = exact.solve_exact_transient(p, [0.0], 0.05, 0.1, PG, PP, 0.4, n_out=9, grid=g, fields=False)
    st = exact.solve_exact_numerical(p, 0.05, 0.1, PG, PP, grid=g, fields=False)
    tail = r.s >= 0.3
    F, M = _scale(p)
    assert np.all(np.abs(r.Fx[tail] - float(st.Fx)) < 5e-4 * F)
    assert np.all(np.abs(r.Fy[tail] - float(st.Fy)) < 5e-4 * F)
    assert np.all(np.abs(r.Mz[tail] - float(st.Mz)) < 1e-3 * M)
    assert np.ptp(r.Fy[tail]) < 1e-9 * F  # and it no longer changes
