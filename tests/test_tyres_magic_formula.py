"""The .tir reader (patchviz.tyres.tir) and the Magic Formula (patchviz.tyres.magic_formula).

The hand values below are the published formulas (Pacejka 2012, Sect. 4.3.2, PAC2002 form)
written out again with the test file's coefficients as literal numbers, one line per factor,
independently of the evaluator's code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from patchviz.tyres.magic_formula import MagicFormula
from patchviz.tyres.tir import parse_tir, read_tir

TIR = Path(__file__).parent / "data" / "passenger_205_60R15.tir"
TEXT = TIR.read_text()


@pytest.fixture(scope="module")
def mf() -> MagicFormula:
    return MagicFormula(read_tir(TIR))


def _hand_fy0(alpha: float, Fz: float, gamma: float) -> float:
    """PAC2002 Fy0 of the test file: Fz0 = 4000 N, all scaling factors 1."""
    Fz0 = 4000.0
    dfz = (Fz - Fz0) / Fz0
    g = gamma  # γy = γ·LGAY
    SHy = 0.0015 + 0.0005 * dfz + 0.03 * g  # PHY1 + PHY2 dfz + PHY3 γ
    SVy = Fz * ((0.01 - 0.005 * dfz) + (-0.2 + 0.0 * dfz) * g)  # PVY1.. PVY4
    ay = alpha + SHy
    Cy = 1.35
    muy = (1.0 - 0.08 * dfz) * (1.0 - 0.5 * g**2)  # PDY1, PDY2, PDY3
    Dy = muy * Fz
    Ey = min((-0.6 - 0.15 * dfz) * (1.0 - 0.0 * math.copysign(1.0, ay)), 1.0)  # PEY1..PEY4
    Kya = -18.0 * Fz0 * math.sin(2.0 * math.atan(Fz / (1.8 * Fz0))) * (1.0 - 0.5 * abs(g))  # PKY1..3
    By = Kya / (Cy * Dy)
    x = By * ay
    return Dy * math.sin(Cy * math.atan(x - Ey * (x - math.atan(x)))) + SVy


def _hand_fx0(kappa: float, Fz: float) -> float:
    Fz0 = 4000.0
    dfz = (Fz - Fz0) / Fz0
    Cx = 1.65
    Dx = (1.15 - 0.09 * dfz) * Fz
    Ex = min((0.35 + 0.12 * dfz) * (1.0 - 0.05 * math.copysign(1.0, kappa)), 1.0)
    Kx = Fz * 21.0 * math.exp(-0.2 * dfz)
    Bx = Kx / (Cx * Dx)
    x = Bx * kappa
    return Dx * math.sin(Cx * math.atan(x - Ex * (x - math.atan(x))))


@pytest.mark.parametrize(
    "alpha, Fz, gamma", [(0.05, 4000.0, 0.0), (-0.12, 6000.0, 0.02), (0.2, 2500.0, -0.03)]
)
def test_fy0_against_the_formula_by_hand(mf, alpha, Fz, gamma):
    assert float(mf.fy0(alpha, Fz, gamma)) == pytest.approx(_hand_fy0(alpha, Fz, gamma), rel=1e-12)


@pytest.mark.parametrize("kappa, Fz", [(0.02, 4000.0), (-0.15, 5500.0), (0.4, 3000.0)])
def test_fx0_against_the_formula_by_hand(mf, kappa, Fz):
    assert float(mf.fx0(kappa, Fz)) == pytest.approx(_hand_fx0(kappa, Fz), rel=1e-12)


def test_fy0_literal_value(mf):
    # step by step with a calculator at α = 0.05 rad, Fz = Fz0, γ = 0 (dfz = 0):
    # Kya = -18*4000*sin(2 atan(1/1.8)) = -61132.08 N/rad, By = Kya/(1.35*4000) = -11.32075,
    # αy = 0.05 + 0.0015, x = By αy = -0.583019, atan x = -0.527840,
    # x - E(x - atan x) with E = -0.6: -0.616126, atan of it: -0.552193, times Cy = 1.35: -0.745460,
    # sin: -0.678310; Fy0 = 4000 (-0.678310) + SVy (0.01*4000 = 40) = -2673.24 N
    assert float(mf.fy0(0.05, 4000.0)) == pytest.approx(-2673.24, abs=0.01)


def test_mz0_against_the_formula_by_hand(mf):
    alpha, Fz = 0.06, 5000.0
    Fz0, R0 = 4000.0, 0.3135
    dfz = (Fz - Fz0) / Fz0
    fy0 = _hand_fy0(alpha, Fz, 0.0)
    SHt = 0.002
    at = alpha + SHt
    Bt = 10.0 - 1.5 * dfz
    Ct = 1.2
    Dt = Fz * (0.09 - 0.002 * dfz) * R0 / Fz0
    Et = min((-1.5 + 0.3 * dfz) * (1.0 + 0.3 * (2.0 / math.pi) * math.atan(Bt * Ct * at)), 1.0)
    x = Bt * at
    t0 = Dt * math.cos(Ct * math.atan(x - Et * (x - math.atan(x)))) * math.cos(alpha)
    Kya = -18.0 * Fz0 * math.sin(2.0 * math.atan(Fz / (1.8 * Fz0)))
    SHy, SVy = 0.0015 + 0.0005 * dfz, Fz * (0.01 - 0.005 * dfz)
    By = Kya / (1.35 * (1.0 - 0.08 * dfz) * Fz)
    Br = 10.0 + 0.0 * By * 1.35
    Dr = Fz * 0.002 * R0 * math.cos(alpha)
    Mzr = Dr * math.cos(math.atan(Br * (alpha + SHy + SVy / Kya)))
    assert float(mf.mz0(alpha, Fz)) == pytest.approx(-t0 * fy0 + Mzr, rel=1e-12)


def test_combined_against_the_weighting_functions_by_hand(mf):
    kappa, alpha, Fz = 0.05, 0.07, 4000.0
    Bxa = 12.0 * math.cos(math.atan(10.0 * kappa))
    Gxa = math.cos(1.05 * math.atan(Bxa * alpha)) / math.cos(0.0)
    Byk = 7.0 * math.cos(math.atan(2.5 * alpha))
    Gyk = math.cos(1.0 * math.atan(Byk * kappa))
    SVyk = 0.0  # RVY1..RVY4 = 0
    fx, fy = mf.combined(kappa, alpha, Fz)
    assert float(fx) == pytest.approx(Gxa * _hand_fx0(kappa, Fz), rel=1e-12)
    assert float(fy) == pytest.approx(Gyk * _hand_fy0(alpha, Fz, 0.0) + SVyk, rel=1e-12)


def test_limits_shift_slope_and_peak(mf):
    for Fz, gamma in ((4000.0, 0.0), (6500.0, 0.03), (2000.0, -0.02)):
        c = mf.characteristics(Fz, gamma)
        a0 = -float(c["SHy"])
        # Fy0 at αy = 0 is the vertical shift SVy
        assert float(mf.fy0(a0, Fz, gamma)) == pytest.approx(float(c["SVy"]), rel=1e-12)
        # the slope there is Kya (central difference, h = 1e-6 rad)
        h = 1e-6
        slope = (float(mf.fy0(a0 + h, Fz, gamma)) - float(mf.fy0(a0 - h, Fz, gamma))) / (2 * h)
        assert slope == pytest.approx(float(c["Kya"]), rel=1e-6)
        # the peak of |Fy0 - SVy| is Dy
        a = np.linspace(-0.5, 0.5, 200001)
        peak = np.max(np.abs(mf.fy0(a, Fz, gamma) - c["SVy"]))
        assert peak == pytest.approx(float(c["Dy"]), rel=1e-6)


def test_scaling_factors(mf):
    half = MagicFormula(mf.tir.with_values(LMUY=0.5))
    assert float(half.characteristics(4000.0)["Dy"]) == pytest.approx(2000.0)
    stiff = MagicFormula(mf.tir.with_values(LKY=2.0))
    assert float(stiff.characteristics(5000.0)["Kya"]) == pytest.approx(
        2 * float(mf.characteristics(5000.0)["Kya"])
    )
    # LFZO scales the nominal load: Fz0' = 2000 N
    assert MagicFormula(mf.tir.with_values(LFZO=0.5)).Fz0 == 2000.0


def test_book_axes_flip_fy_and_mz(mf):
    a = np.deg2rad(np.array([-6.0, 3.0, 8.0]))
    b = mf.book(0.0, a, 4000.0)
    np.testing.assert_array_equal(b["Fy"], -mf.combined(0.0, a, 4000.0)[1])
    np.testing.assert_array_equal(b["Mz"], -mf.mz0(a, 4000.0))
    assert np.all(b["Fy"][1:] > 0)  # the book's Fy rises with α
    c = mf.book_characteristics(4000.0)
    assert float(c["Kya"]) > 0 and float(c["Dy"]) == pytest.approx(4000.0)


@settings(max_examples=60, deadline=None)
@given(
    Fz=st.floats(500.0, 9000.0),
    gamma=st.floats(-0.08, 0.08),
    alpha=st.floats(-0.6, 0.6),
    kappa=st.floats(-0.9, 0.9),
)
def test_invariants(mf, Fz, gamma, alpha, kappa):
    c = mf.characteristics(Fz, gamma)
    fy0 = float(mf.fy0(alpha, Fz, gamma))
    assert abs(fy0 - float(c["SVy"])) <= abs(float(c["Dy"])) * (1 + 1e-12)
    # combined slip reduces to pure slip: Gyκ(0) = 1 and SVyκ(0) = 0; Gxα(0) = 1
    fx, fy = mf.combined(0.0, alpha, Fz, gamma)
    assert float(fy) == pytest.approx(fy0, rel=1e-12, abs=1e-9)
    fx, fy = mf.combined(kappa, 0.0, Fz, gamma)
    assert float(fx) == pytest.approx(float(mf.fx0(kappa, Fz, gamma)), rel=1e-12, abs=1e-9)
    # combined slip never exceeds the pure-slip magnitude here (|G| <= 1 for this file)
    fx, fy = mf.combined(kappa, alpha, Fz, gamma)
    assert abs(float(fx)) <= abs(float(mf.fx0(kappa, Fz, gamma))) + 1e-9


def test_mf61_equals_pac2002_at_zero_camber_and_pressure_terms_by_hand(mf):
    text = TEXT.replace("'PAC2002'", "'MF_61'")
    m61 = MagicFormula(parse_tir(text, "m61.tir"))
    assert m61.tir.format == "MF 6.1" and m61.family == "6.1"
    a = np.deg2rad(np.linspace(-10, 10, 11))
    np.testing.assert_allclose(m61.fy0(a, 5000.0), mf.fy0(a, 5000.0), rtol=1e-12)
    # pressure: Kya = PKY1 Fz0 (1 + PPY1 dpi) sin(PKY4 atan(Fz/(PKY2 (1 + PPY2 dpi) Fz0)))
    extra = "NOMPRES = 2.2e5\nINFLPRES = 2.64e5\n"  # dpi = 0.2
    text2 = text.replace("[VERTICAL]\n", "[VERTICAL]\n" + extra).replace(
        "PKY3                     = 0.5", "PKY3 = 0.5\nPKY4 = 1.9\nPPY1 = 0.3\nPPY2 = 0.5"
    )
    m = MagicFormula(parse_tir(text2, "p.tir"))
    hand = -18.0 * 4000.0 * (1 + 0.3 * 0.2) * math.sin(1.9 * math.atan(5000.0 / (1.8 * 1.1 * 4000.0)))
    assert float(m.characteristics(5000.0)["Kya"]) == pytest.approx(hand, rel=1e-12)


def test_reader_sections_comments_and_defaults(mf):
    t = mf.tir
    assert t.format == "PAC2002" and t["FNOMIN"] == 4000.0 and t.strings["TYRESIDE"] == "LEFT"
    assert t["QBZ6"] == 0.0 and t["LKYC"] == 1.0  # not in the file: the defaults
    assert (
        t.lines["PCY1"]
        == TEXT.splitlines().index(next(x for x in TEXT.splitlines() if x.startswith("PCY1"))) + 1
    )
    for fmt, name in (("'MF_05'", "MF 5.2"), ("'MF_62'", "MF 6.2"), ("'MF 6.1'", "MF 6.1")):
        assert parse_tir(TEXT.replace("'PAC2002'", fmt)).format == name
    user = TEXT.replace("'PAC2002'", "'USER'").replace("[MODEL]\n", "[MODEL]\nFITTYP = 62\n")
    assert parse_tir(user).format == "MF 6.2"


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            lambda s: s.replace("PCY1                     = 1.35", "PCY1 1.35"),
            ["line", "PCY1 1.35", "KEY = value"],
        ),
        (lambda s: s.replace("= 1.35 ", "= abc "), ["line", "PCY1", "'abc'", "not a number"]),
        (
            lambda s: s.replace("'PAC2002'", "'PAC89'"),
            ["line", "PROPERTY_FILE_FORMAT", "'PAC89'", "not supported"],
        ),
        (
            lambda s: s.replace("PROPERTY_FILE_FORMAT     = 'PAC2002'", ""),
            ["PROPERTY_FILE_FORMAT is missing"],
        ),
        (lambda s: s.replace("FNOMIN                   = 4000.0", ""), ["FNOMIN is missing"]),
        (lambda s: s.replace("FNOMIN                   = 4000.0", "FNOMIN = -4000"), ["FNOMIN", "> 0"]),
        (lambda s: s.replace("PDY2 ", "PDY1 "), ["PDY1 given twice"]),
        (lambda s: s.replace("'newton'", "'pound_force'"), ["FORCE", "'pound_force'", "not supported"]),
        (lambda s: s.replace("[UNITS]", "[UNITS"), ["not a section header"]),
        (lambda s: "", ["no KEY = value lines"]),
        (lambda s: s.replace("PCX1                     = 1.65", "PCX1 = '1.65'"), ["PCX1", "not a number"]),
    ],
)
def test_bad_tir_files_one_line_with_file_line_and_key(edit, words):
    with pytest.raises(ValueError) as e:
        parse_tir(edit(TEXT), "bad.tir")
    msg = str(e.value)
    assert msg.startswith("bad.tir") and "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_big_tir_and_missing_coefficients(tmp_path):
    big = tmp_path / "big.tir"
    big.write_text(TEXT + "$" + "x" * 2_000_000 + "\n")
    with pytest.raises(ValueError, match=r"big\.tir: file too large"):
        read_tir(big)
    bare = parse_tir("[MODEL]\nPROPERTY_FILE_FORMAT = 'PAC2002'\n[VERTICAL]\nFNOMIN = 4000\n"
                     "[DIMENSION]\nUNLOADED_RADIUS = 0.3\n", "bare.tir")  # fmt: skip
    with pytest.raises(ValueError, match="bare.tir: Fy0 needs PCY1, PDY1, PKY1"):
        MagicFormula(bare).fy0(0.1, 4000.0)


def test_mf61_degressive_friction_scaling_of_the_vertical_shift():
    # MF 6.1: SVy = Fz (PVY1 + PVY2 dfz) LVY λ′μy with λ′μy = 10 LMUY/(1 + 9 LMUY) (4.E8), (4.E29);
    # LMUY = 0.5 gives λ′μy = 5/5.5 = 0.909091; at Fz = Fz0, γ = 0: SVy = 4000 * 0.01 * 0.909091
    m = MagicFormula(parse_tir(TEXT.replace("'PAC2002'", "'MF_61'"), "m.tir").with_values(LMUY=0.5))
    assert float(m.characteristics(4000.0)["SVy"]) == pytest.approx(4000.0 * 0.01 * 5.0 / 5.5, rel=1e-12)
    # PAC2002 scales it with LMUY itself: 4000 * 0.01 * 0.5
    p = MagicFormula(parse_tir(TEXT, "p.tir").with_values(LMUY=0.5))
    assert float(p.characteristics(4000.0)["SVy"]) == pytest.approx(20.0, rel=1e-12)
