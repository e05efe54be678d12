"""Laws beyond the book in what a state shows: every Gough plot draws the book's tyre (parabolic
pressure, Coulomb friction with μ = μs, same Fz) dashed beside the law's curves, and the 3-D view
draws the kinetic bound μk·qz where a static/kinetic law has one below μs·qz."""

from __future__ import annotations

import pytest

from patchviz import api
from patchviz.scenario import load_scenario
from patchviz.viz.scene import DisplayOptions, build_patch_scene
from patchviz.viz.viewplan import DRAG, book_baseline, plan_view, plot_data

LAW_PLOTS = {"friction_circle", "lateral_Fy", "lateral_Mz", "longitudinal_Fx", "longitudinal_Mz", "gough"}


def _small(name: str):
    return load_scenario(f"presets/{name}.toml").with_solve(grid=[30, 8])


@pytest.mark.parametrize(
    "name", ["beyond_uniform_pressure", "beyond_static_kinetic", "beyond_bimodal_pressure"]
)
def test_the_books_tyre_is_drawn_dashed_beside_a_law(name):
    scn = _small(name).replace(transient=None)
    plan = plan_view(scn, api.solve(scn))
    assert plan.baseline and {p.key for p in plan.plots if p.overlay} == LAW_PLOTS
    book = book_baseline(scn)
    assert book.tyre.pressure.SPEC.name == "parabolic" and book.tyre.friction.SPEC.name == "coulomb"
    assert book.tyre.mu == scn.tyre.mu and book.tyre.Fz == scn.tyre.Fz
    pd = plot_data(plan, DRAG)["lateral_Fy"]
    dashed = [lab for lab, st in zip(pd.labels, pd.styles) if st == "dashed"]
    assert dashed and all(lab.endswith("(book)") for lab in dashed)
    # the dashed curve is the book tyre's own curve: its value at the operating point
    assert any(lab.endswith("(this law)") for lab in pd.labels)


def test_the_book_state_has_no_baseline():
    scn = load_scenario("default").with_solve(grid=[30, 8])
    assert not plan_view(scn, api.solve(scn)).baseline


def test_kinetic_bound_is_drawn_where_it_differs():
    scn = _small("beyond_static_kinetic").replace(transient=None)
    sc = build_patch_scene(api.solve(scn), DisplayOptions())
    assert "/patch/bound_kinetic" in sc.meshes and "/patch/bound" in sc.meshes
    kin, stat = sc.meshes["/patch/bound_kinetic"].vertices[:, 2], sc.meshes["/patch/bound"].vertices[:, 2]
    mu_k = scn.tyre.friction.mu_k
    assert kin.max() == pytest.approx(stat.max() * mu_k / scn.tyre.mu, rel=1e-6)
    coul = build_patch_scene(api.solve(load_scenario("default").with_solve(grid=[30, 8])), DisplayOptions())
    assert "/patch/bound_kinetic" not in coul.meshes
