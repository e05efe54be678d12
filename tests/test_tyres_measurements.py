"""CSV measurements (patchviz.tyres.measurements): units, slip forms, conventions, bad files."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from patchviz.tyres.conventions import CONVENTIONS, to_book
from patchviz.tyres.measurements import format_measurements_csv, load_measurements, parse_measurements

GOOD = """# a rig file
alpha [deg], kappa [-], Fz [kN], gamma [deg], Fy [N], Mz [N m]
-2.0, 0, 4.0, 0, -2000, 40
-1.0, 0, 4.0, 0, -1000, 20
1.0, 0, 4.0, 0, 1000, -20
2.0, 0, 4.0, 0, 2000, -40
1.0, 0, 6.1, 0, 1300, -30
2.0, 0, 6.0, 0, 2600, -60
"""


def test_units_are_converted_to_si_and_loads_grouped():
    m = parse_measurements(GOOD, "rig.csv")
    assert m.n_points == 6 and m.channels == ("Fy", "Mz") and m.convention == "book"
    assert m.alpha[0] == pytest.approx(math.radians(-2.0))
    assert m.Fz[0] == pytest.approx(4000.0)
    groups = m.load_groups()
    assert [round(fz) for fz, _ in groups] == [4000, 6050]
    assert [list(idx) for _, idx in groups] == [[0, 1, 2, 3], [4, 5]]
    assert m.peak("Fy") == 2600.0


def test_rad_percent_and_kilonewton_metre():
    text = "alpha [rad]; kappa [%]; Fz [N]; Fx [kN]; Mz [kN m]\n0.01; 5; 3000; 1.5; -0.02\n"
    m = parse_measurements(text, "x.csv")
    assert m.alpha[0] == 0.01 and m.kappa[0] == pytest.approx(0.05)
    assert m.Fx[0] == 1500.0 and m.Mz[0] == pytest.approx(-20.0)


def test_sigma_columns_convert_by_1_9():
    # sigma_x = 0.2 -> kappa = 0.2/0.8 = 0.25 (1.9); sigma_y = 0.1 -> kappa_y = 0.1/0.8 = 0.125
    m = parse_measurements("sigma_x [-], sigma_y [-], Fz [N], Fy [N]\n0.2, 0.1, 3000, 100\n", "s.csv")
    assert m.kappa[0] == pytest.approx(0.25)
    assert m.kappa_y[0] == pytest.approx(0.125)
    assert m.sigma_x[0] == pytest.approx(0.2) and m.sigma_y[0] == pytest.approx(0.1)
    assert m.slip_form == "sigma"


def test_iso_header_flips_fy_and_mz_and_the_flag_wins():
    lines = GOOD.splitlines()
    flipped = [lines[0].replace("# a rig file", "# convention: iso"), lines[1]]
    for row in lines[2:]:
        a, k, fz, g, fy, mz = row.split(",")
        flipped.append(",".join([a, k, fz, g, str(-float(fy)), str(-float(mz))]))
    iso = "\n".join(flipped) + "\n"
    m = parse_measurements(iso, "iso.csv")
    ref = parse_measurements(GOOD, "rig.csv")
    assert m.convention == "iso"
    np.testing.assert_allclose(m.Fy, ref.Fy)
    np.testing.assert_allclose(m.Mz, ref.Mz)
    with pytest.raises(ValueError, match="opposite sign of the book"):
        parse_measurements(iso, "iso.csv", convention="book")


def test_sae_flips_alpha():
    lines = GOOD.splitlines()
    out = ["# convention: sae", lines[1]]
    for row in lines[2:]:
        a, rest = row.split(",", 1)
        out.append(f"{-float(a)},{rest}")
    m = parse_measurements("\n".join(out), "sae.csv")
    np.testing.assert_allclose(m.alpha, parse_measurements(GOOD).alpha)


def test_opposite_sign_without_convention_names_the_likely_ones():
    bad = GOOD.replace(", -2000,", ", 2000,").replace(", -1000,", ", 1000,")
    bad = bad.replace(", 1000, -20", ", -1000, -20").replace(", 2000, -40", ", -2000, -40")
    bad = bad.replace(", 1300,", ", -1300,").replace(", 2600,", ", -2600,")
    with pytest.raises(ValueError) as e:
        parse_measurements(bad, "bad.csv")
    msg = str(e.value)
    assert "bad.csv" in msg and "opposite sign" in msg and "iso or sae" in msg and "\n" not in msg


@pytest.mark.parametrize(
    "text, words",
    [
        ("", ["empty file"]),
        ("# only a comment\n\n", ["empty file"]),
        ("1.0, 2.0, 3.0\n4, 5, 6\n", ["line 1", "not 'name [unit]'"]),
        ("slip [deg], Fz [N], Fy [N]\n1, 2, 3\n", ["line 1", "unknown column 'slip'"]),
        ("alpha, Fz [N], Fy [N]\n1, 3000, 3\n", ["line 1", "'alpha' has no unit"]),
        ("alpha [deg], Fz [lbf], Fy [N]\n1, 3000, 3\n", ["line 1", "unit [lbf]", "N, kN"]),
        ("alpha [deg], Fz [N], Fy [N]\n", ["no data rows"]),
        ("alpha [deg], Fz [N], Fy [N]\n1, 3000, 10\n2, 3000, nan\n", ["line 3", "Fy = 'nan'", "finite"]),
        ("alpha [deg], Fz [N], Fy [N]\n1, 3000, 10\n2, 3000,\n", ["line 3", "Fy = ''", "not a number"]),
        ("alpha [deg], Fz [N], Fy [N]\n1, 3000\n", ["line 2", "2 values", "3 columns"]),
        ("alpha [deg], Fy [N]\n1, 3\n", ["no Fz column"]),
        ("alpha [deg], Fz [N]\n1, 3000\n", ["no force or moment"]),
        ("alpha [deg], sigma_x [-], Fz [N], Fy [N]\n1, 0, 3000, 3\n", ["one form per file"]),
        ("alpha [deg], Fz [N], Fy [N]\n1, -3000, 3\n", ["Fz is out of range"]),
        ("alpha [deg], Fz [N], Fy [N]\n95, 3000, 3\n", ["alpha is out of range"]),
        (
            "# convention: iso\n# convention: sae\nalpha [deg], Fz [N], Fy [N]\n1, 3000, -3\n",
            ["mixed conventions", "line 1", "line 2"],
        ),
        (
            "# convention: left\nalpha [deg], Fz [N], Fy [N]\n1, 3000, 3\n",
            ["line 1", "'left'", "book, iso, sae"],
        ),
        (
            "alpha [deg], Fz [N], Fy [N]\n1, 3000, 300\n2, 3000, 600\n1, 5000, -400\n2, 5000, -800\n",
            ["mixed conventions", "3000", "5000"],
        ),
    ],
)
def test_bad_files_give_one_line(text, words):
    with pytest.raises(ValueError) as e:
        parse_measurements(text, "f.csv")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("f.csv")
    for w in words:
        assert w in msg, msg


def test_two_megabyte_file_and_missing_file(tmp_path):
    big = tmp_path / "big.csv"
    big.write_text(GOOD + "#" + "x" * 2_000_000 + "\n")
    with pytest.raises(ValueError, match=r"big\.csv: file too large .*1 MB"):
        load_measurements(big)
    with pytest.raises(ValueError, match=r"nope\.csv: cannot read data file"):
        load_measurements(tmp_path / "nope.csv")
    nul = tmp_path / "nul.csv"
    nul.write_bytes(b"alpha [deg]\x00")
    with pytest.raises(ValueError, match="NUL"):
        load_measurements(nul)


@settings(max_examples=40, deadline=None)
@given(
    conv=st.sampled_from(CONVENTIONS),
    alphas=st.lists(st.floats(0.2, 10.0), min_size=2, max_size=8),
    c=st.floats(500.0, 5e4),
)
def test_round_trip_through_every_convention(conv, alphas, c):
    a = np.deg2rad(np.concatenate([alphas, -np.asarray(alphas)]))
    n = a.size
    from patchviz.tyres.measurements import Measurements

    m = Measurements("m", "book", np.zeros(n), a, np.zeros(n), np.full(n, 4000.0), Fy=c * a, Mz=-0.02 * c * a)
    back = parse_measurements(format_measurements_csv(m, conv), "rt.csv")
    assert back.convention == conv
    np.testing.assert_allclose(back.alpha, m.alpha, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(back.Fy, m.Fy, rtol=1e-12)
    np.testing.assert_allclose(back.Mz, m.Mz, rtol=1e-12)


def test_conventions_are_involutions():
    for c in CONVENTIONS:
        a, fy, mz = to_book(c, *to_book(c, 0.1, 200.0, -3.0))
        assert (float(a), float(fy), float(mz)) == (0.1, 200.0, -3.0)
