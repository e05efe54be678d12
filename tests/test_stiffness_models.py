"""Generalised stiffness matrices of the brush models (1.26), (1.31), (1.34) against (3.15),
(3.16) and the derivatives of the closed forms (3.31); invertibility (1.48)-(1.52)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from patchviz.api import brush_model, stiffness
from patchviz.core import closed, slips, table_6_1


def scenario(shape="rectangular", method="numerical", **slip):
    s = {"sigma_x": 0.0, "sigma_y": 0.0, "phi": 0.0}
    s.update(slip)
    return {
        "schema_version": 1,
        "meta": {"title": "stiffness", "description": "", "reference": ""},
        "tyre": {"shape": shape, "a": 0.075, "b": 0.05, "Fz": 3000.0, "mu": 1.0, "C_sigma": 3.0e4},
        "slip": s,
        "solve": {"theory": "classic", "method": method, "grid": [200, 40]},
    }


@pytest.mark.parametrize("shape", ["rectangular", "elliptical"])
def test_conventional_stiffnesses_of_the_numerical_model(shape):
    """At the origin the numerical solver's Jacobian is (3.15)/(3.16) (C_Mϕ = b²Cσ/5 on the ellipse)."""
    st = stiffness(scenario(shape))
    from patchviz.core.params import TyreParams

    tp = TyreParams.create(shape=shape, a=0.075, b=0.05, Fz=3000.0, mu=1.0, C_sigma=3.0e4)
    Cs = st.C_sigma
    assert Cs[0, 0] == pytest.approx(tp.C_sigma, rel=2e-3)
    assert Cs[1, 1] == pytest.approx(tp.C_sigma, rel=2e-3)
    assert abs(Cs[0, 1]) < 1e-6 * tp.C_sigma and abs(Cs[1, 0]) < 1e-6 * tp.C_sigma
    assert st.C_phi_total[1] == pytest.approx(tp.C_phi, rel=3e-3)
    assert st.C_Msigma[0, 1] == pytest.approx(tp.C_M_sigma_y, rel=3e-3)
    assert st.C_Mphi_total == pytest.approx(tp.C_M_phi, rel=3e-3)


def test_generalised_lateral_stiffness_matches_derivative_of_331():
    sr = 0.3
    params = table_6_1()

    def closed_model(sx, sy, pg, pp):  # (3.31)/(3.32): spin-free closed form
        r = closed.translational(params, sx, sy)
        return r.Fx, r.Fy, r.Mz

    for sy in (0.05, 0.1, 0.2):
        st = slips.theoretical_stiffness(closed_model, 0.0, sy, 0.0, 0.0)
        th = sy / sr
        assert st.C_sigma[1, 1] == pytest.approx(3 * 3000 * (1 - th) ** 2 / sr, rel=1e-6)
        # aligning lateral stiffness −∂Mz/∂σy of Mz = −μFz a θ(1−θ)³ (3.31b)
        dmz = 3000 * 0.075 * ((1 - th) ** 3 - 3 * th * (1 - th) ** 2) / sr
        assert st.C_Msigma[0, 1] == pytest.approx(dmz, rel=1e-5)
        num = stiffness(scenario(method="numerical", sigma_y=sy))
        assert num.C_sigma[1, 1] == pytest.approx(st.C_sigma[1, 1], rel=1e-2)


def test_practical_and_geometrical_stiffness_relations_on_the_brush_model():
    scn = scenario(method="numerical", sigma_x=0.05, sigma_y=0.08, phi=0.5)
    th = stiffness(scn)
    pr = stiffness(scn, definition="practical")
    # (1.37a): C̃σ = C̃κ ∇σκ, evaluated on the brush model itself
    back = slips.practical_to_theoretical_stiffness(pr.C_kappa, pr.C_Mkappa, pr.kappa_x, pr.kappa_y)
    np.testing.assert_allclose(back[0], th.C_sigma, rtol=1e-4, atol=1e-3 * th.C_sigma[0, 0])
    ge = stiffness(scn, definition="geometrical")
    kx, al, ga, pp = slips.theoretical_to_geometrical(0.05, 0.08, 0.0, 0.5, 0.3, 0.0)
    assert ge.C_y_alpha == pytest.approx(pr.C_kappa[1, 1] / math.cos(al) ** 2, rel=1e-4)


def test_invertibility_of_the_brush_model():
    model = brush_model(scenario(method="numerical"))
    st = slips.theoretical_stiffness(model, 0.05, 0.1, 0.0, 0.5)
    assert slips.is_locally_invertible(st)
    # deep in full sliding the forces saturate: the Jacobian is singular
    st2 = slips.theoretical_stiffness(model, 0.8, 0.8, 0.0, 0.0)
    assert not slips.is_locally_invertible(st2)
