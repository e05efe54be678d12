"""Accuracy of the exact theory's march along the circles about Cγ with limited friction where the
sliding direction rotates (camber and turn spin): the BDF2 friction step along the arcs
(:func:`patchviz.core.exact_march.bdf2_step`) makes it second order, as the classic march along
its rows (tests/test_accuracy.py), and the forces are integrated on the march's own samples
(:func:`patchviz.core.exact_march.sample_weights`), not across the rows of the grid. Observed
order of convergence and the error at the default grid 100 × 40 against converged references
(fine grids + Richardson at the fitted order).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from patchviz.core import exact, table_6_1
from patchviz.core.grid import make_grid

# (σx, σy, ϕγ, ϕψ (1/m)): camber and turn spin, pure camber spin, pure turn spin, large spins
CASES = [(0.05, 0.1, 3.0, 0.333), (0.0, 0.05, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0), (-0.2, 0.1, 5.0, -2.0)]
SHAPES = ["rectangular", "elliptical"]


def _params(shape):
    return table_6_1(shape).replace(mu=1.0)


def _forces(p, case, **kw):
    r = exact.solve_exact_numerical(p, *case, fields=False, **kw)
    return np.array([float(r.Fx), float(r.Fy), float(r.Mz)])


def _scale(p):
    """μFz (N); Fz in vanishing sliding."""
    return p.Fz * (1.0 if math.isinf(p.mu) else p.mu)


def _norm(p, d):
    """|ΔFx| + |ΔFy| in μFz plus |ΔMz| in μFz·a."""
    s = _scale(p)
    return (abs(d[0]) + abs(d[1])) / s + abs(d[2]) / (s * p.a)


def _extrapolate(p, f1, f2, f3):
    """Richardson of the last two of three results at halved steps, at the order fitted to
    the three (clipped to [1, 3])."""
    order = math.log2(_norm(p, f2 - f1) / _norm(p, f3 - f2))
    order = min(max(order, 1.0), 3.0)
    return f3 + (f3 - f2) / (2.0**order - 1.0)


def _observed_order(ns, errors):
    slope, _ = np.polyfit(np.log(np.asarray(ns, dtype=float)), np.log(np.asarray(errors)), 1)
    return -slope


def _within_targets(p, d):
    s = _scale(p)
    return max(abs(d[0]), abs(d[1])) < 1e-3 * s and abs(d[2]) < 2e-3 * s * p.a


@pytest.mark.parametrize("shape", SHAPES)
def test_march_along_the_circles_is_second_order_with_spin(shape):
    """On the nodes of the 100 × 40 grid, the step along the circles (and with it their
    spacing and the samples that carry the forces) refined from the grid's h to h/32: observed
    order >= 1.8 over h/2...h/8 against the Richardson extrapolation of h/16 and h/32, for the
    cases with spin (the plain return mapping was first order here: about 1 % of the error
    halved per halved step). Measured: 1.90, 1.83, 1.94 on the rectangle and 1.88, 1.82, 1.98
    on the ellipse for the three cases (1.77 on the rectangle for (0.05, 0.1, 3, 0.333) while
    the forces were summed over the nodes, whose rows do not resolve the jump on C3)."""
    p = _params(shape)
    g = make_grid(p, 100, 40)
    h = exact.grid_step(g)
    ks = [2, 4, 8]
    for case in (CASES[0], CASES[2], CASES[3]):
        fs = {k: _forces(p, case, grid=g, step=h / k) for k in ks + [16, 32]}
        ref = _extrapolate(p, fs[8], fs[16], fs[32])
        errs = [_norm(p, fs[k] - ref) for k in ks]
        assert _observed_order(ks, errs) >= 1.8, (shape, case, errs)
        d = _forces(p, case, grid=g) - ref  # the default step on the same nodes
        assert _within_targets(p, d), (shape, case, d)


@pytest.mark.parametrize("shape", SHAPES)
def test_default_grid_against_references_converged_along_the_rows(shape):
    """At 100 × 40 against references on 40 rows converged in ξ (1600 and 3200 cells per row,
    Richardson at the order fitted over 800, 1600, 3200), as the classic march's accuracy test:
    forces within 0.1 % of μFz, Mz within 0.2 % of μFz·a for every case (they were 0.1-0.3 % of
    μFz off in Fy with the plain return mapping). The forces are integrated on the samples of
    the circles, whose spacing follows the step along the rows: these references are refined
    across the patch as well (see the next test)."""
    p = _params(shape)
    for case in CASES:
        f1, f2, f3 = (_forces(p, case, n_xi=n, n_eta=40) for n in (800, 1600, 3200))
        ref = _extrapolate(p, f1, f2, f3)
        d = _forces(p, case, n_xi=100, n_eta=40) - ref
        assert _within_targets(p, d), (shape, case, d)


@pytest.mark.parametrize("mu", [1.0, math.inf], ids=["mu1", "mu_inf"])
@pytest.mark.parametrize("shape", SHAPES)
def test_default_grid_against_references_converged_in_both_directions(shape, mu):
    """At 100 × 40 against references refined in ξ and η together (400 × 160, 800 × 320,
    1600 × 640, Richardson at the fitted order): within the targets for every case, and the
    observed order over 100 × 40 ... 400 × 160 >= 1.75 with both spins. Measured at 100 × 40,
    μ = 1: within 0.015 % of μFz and 0.022 % of μFz·a on both shapes (μ = ∞: 0.009 % of Fz,
    0.008 % of Fz·a). While the forces were summed over the nodes (trapezoid rule along the
    rows, midpoint rule across the 40 rows), the rectangle kept 0.12 % and 0.13 % of μFz in
    Fy for (0.05, 0.1, 3, 0.333) and (0, 0.05, 1, 0) (μ = ∞: 0.10 % and 0.11 % of Fz): the row
    integral has a square root where the jump on C3 (5.31c) meets the far side y = −b sgn ϕγ
    and steep terms where the circles touch the near side, so the midpoint rule across the
    rows converged with order about 1.5 there; the samples of the circles keep both on the
    edges of their bands (:func:`patchviz.core.exact_march.sample_weights`)."""
    p = table_6_1(shape).replace(mu=mu)
    ns = [100, 200, 400]
    for case in CASES:
        fs = {n: _forces(p, case, n_xi=n, n_eta=2 * n // 5) for n in ns + [800, 1600]}
        ref = _extrapolate(p, fs[400], fs[800], fs[1600])
        assert _within_targets(p, fs[100] - ref), (case, fs[100] - ref)
        if case[2] != 0.0 and case[3] != 0.0:
            errs = [_norm(p, fs[n] - ref) for n in ns]
            assert _observed_order(ns, errs) >= 1.75, (case, errs)


def _transient(p, case, n_xi, n_eta=24):
    r = exact.solve_exact_transient(p, [0.0], *case, 0.2, n_out=5, grid=make_grid(p, n_xi, n_eta),
                                    fields=False, route="march")  # fmt: skip
    return np.column_stack([r.Fx, r.Fy, r.Mz])


@pytest.mark.parametrize("shape", SHAPES)
def test_transient_march_with_the_same_friction_step(shape):
    """The transient along the circles (a step input from the undeformed tyre, 5 outputs over
    0.2 m = 2 × 2a) takes the same BDF2 step with each bristle's correction carried from sample
    to sample: at n_xi = 100 forces within 0.1 % of μFz, Mz within 0.2 % of μFz·a of the
    converged transient (24 rows; 200, 400, 800 cells per row and Richardson at the fitted
    order) at every output (0.15-0.3 % of μFz off with the plain return mapping); observed
    order over 100, 200, 400 cells per row >= 1.8 on both shapes (1.0 before). Measured, with
    the forces on the samples of the circles: at 100 cells within 0.014 % of μFz and 0.021 % of
    μFz·a; order 1.82 and 1.96 on the ellipse, 1.85 and 1.93 on the rectangle (over 50, 100,
    200: 1.75, 1.89, 1.81, 1.88, the ellipse's error at 50 cells having fallen the most, from
    1.4e-3 to 7.5e-4; summed over the nodes the rectangle gave about 1.7)."""
    p = _params(shape)
    s = p.mu * p.Fz

    def nrm(d):
        return np.max((np.abs(d[:, 0]) + np.abs(d[:, 1])) / s + np.abs(d[:, 2]) / (s * p.a))

    for case in (CASES[0], CASES[3]):
        f = {n: _transient(p, case, n) for n in (100, 200, 400, 800)}
        order = min(max(math.log2(nrm(f[400] - f[200]) / nrm(f[800] - f[400])), 1.0), 3.0)
        ref = f[800] + (f[800] - f[400]) / (2.0**order - 1.0)
        d = f[100] - ref
        assert np.abs(d[:, :2]).max() < 1e-3 * s and np.abs(d[:, 2]).max() < 2e-3 * s * p.a, (case, d)
        errs = [nrm(f[n] - ref) for n in (100, 200, 400)]
        assert _observed_order([100, 200, 400], errs) >= 1.8, (case, errs)
