"""The Magic Formula steady-state tyre model of a ``.tir`` file, vectorised with numpy.

Equations of H.B. Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (Butterworth-Heinemann 2012),
Sect. 4.3.2, numbered (4.E1)-(4.E67) there, in the PAC2002 / MF 5.2 form (camber taken as
γ·LGA*, the cornering stiffness with sin(2 arctan(...))) and the MF 6.1 form (camber γ* = sin γ,
(4.E4); pressure terms; cornering stiffness with PKY4..PKY7). Implemented: the pure-slip Fx0(κ),
Fy0(α), Mz0(α) and the combined-slip Fx, Fy with the weighting functions Gxα, Gyκ, at any Fz and
γ, with the scaling factors. Not implemented: turn slip (all ζ = 1), the speed dependence of
friction (LMUV), the combined-slip aligning moment and the overturning and rolling moments.
The derivation notes are in docs/MAGIC_FORMULA.md.

Axes: a property file is written in the ISO / TYDEX W-axis convention (x forward, y left,
z up; Fy < 0 for α > 0 with PKY1 < 0). The methods of :class:`MagicFormula` return forces in
the file's axes; :meth:`MagicFormula.book` maps them to the book's (Fy and Mz change sign, α
and κ are the same; :mod:`patchviz.tyres.conventions`). Inputs: κ (-), α and γ (rad), Fz (N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .conventions import check_convention, to_book
from .measurements import Measurements
from .tir import TirFile

_EPS = 1e-9  # the ε of (4.E16), (4.E26): no division by zero for a zero stiffness or peak


def _arr(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _mf(B: np.ndarray, C: Any, D: Any, E: Any, x: np.ndarray) -> np.ndarray:
    """D sin[C arctan{Bx − E(Bx − arctan Bx)}], the Magic Formula (4.E9), (4.E19)."""
    bx = B * x
    return D * np.sin(C * np.arctan(bx - E * (bx - np.arctan(bx))))


def _g(B: np.ndarray, C: Any, E: Any, x: np.ndarray) -> np.ndarray:
    """cos[C arctan{Bx − E(Bx − arctan Bx)}], the numerator and denominator of (4.E51), (4.E59)."""
    bx = B * x
    return np.cos(C * np.arctan(bx - E * (bx - np.arctan(bx))))


@dataclass(frozen=True)
class MagicFormula:
    """The Magic Formula of a :class:`~patchviz.tyres.tir.TirFile` (see the module docstring)."""

    tir: TirFile

    def __post_init__(self) -> None:
        if not isinstance(self.tir, TirFile):
            raise ValueError(f"tir = {self.tir!r} is not a TirFile")

    # ------------------------------------------------------------------ common quantities
    @property
    def family(self) -> str:
        return self.tir.family

    @property
    def Fz0(self) -> float:
        """The nominal load F′z0 = FNOMIN·LFZO, N (4.E1)."""
        return self.tir["FNOMIN"] * self.tir["LFZO"]

    @property
    def R0(self) -> float:
        return self.tir["UNLOADED_RADIUS"]

    def _dfz(self, Fz: Any) -> np.ndarray:
        """The normalised load change dfz = (Fz − F′z0)/F′z0 (4.E2a)."""
        return (_arr(Fz) - self.Fz0) / self.Fz0

    def _dpi(self) -> float:
        """The normalised pressure change dpi = (p − p0)/p0 (4.E2b), MF 6.1 only (0 when the file
        gives no pressures)."""
        t = self.tir
        if self.family != "6.1" or not t.given("NOMPRES") or t["NOMPRES"] <= 0.0:
            return 0.0
        p = t["INFLPRES"] if t.given("INFLPRES") else t["NOMPRES"]
        return (p - t["NOMPRES"]) / t["NOMPRES"]

    def _gamma(self, gamma: Any, scale: str) -> np.ndarray:
        """The camber of the equations: γ·LGA* (MF 5.2), γ* = sin γ (MF 6.1, (4.E4))."""
        g = _arr(gamma)
        return g * self.tir[scale] if self.family == "5.2" else np.sin(g)

    def _check(self, what: str, keys: tuple[str, ...]) -> None:
        missing = [k for k in keys if self.tir[k] == 0.0]
        if missing:
            raise ValueError(
                f"{self.tir.source}: {what} needs {', '.join(missing)} (non-zero); the file does not give "
                "them (a missing coefficient defaults to 0)"
            )

    # ------------------------------------------------------------------ longitudinal, pure slip
    def _fx0_parts(self, kappa: Any, Fz: Any, gamma: Any = 0.0) -> dict[str, np.ndarray]:
        self._check("Fx0", ("PCX1", "PDX1", "PKX1"))
        t = self.tir
        Fz = _arr(Fz)
        dfz, dpi = self._dfz(Fz), self._dpi()
        gx = self._gamma(gamma, "LGAX")
        SHx = (t["PHX1"] + t["PHX2"] * dfz) * t["LHX"]  # (4.E17)
        kx = _arr(kappa) + SHx  # (4.E10)
        Cx = t["PCX1"] * t["LCX"]  # (4.E11)
        mux = (t["PDX1"] + t["PDX2"] * dfz) * (1.0 + t["PPX3"] * dpi + t["PPX4"] * dpi**2)
        mux = mux * (1.0 - t["PDX3"] * gx**2) * t["LMUX"]  # (4.E13)
        Dx = mux * Fz  # (4.E12)
        Ex = (t["PEX1"] + t["PEX2"] * dfz + t["PEX3"] * dfz**2) * (1.0 - t["PEX4"] * np.sign(kx)) * t["LEX"]
        Ex = np.minimum(Ex, 1.0)  # (4.E14), Ex <= 1
        Kx = Fz * (t["PKX1"] + t["PKX2"] * dfz) * np.exp(t["PKX3"] * dfz)
        Kx = Kx * (1.0 + t["PPX1"] * dpi + t["PPX2"] * dpi**2) * t["LKX"]  # (4.E15)
        Bx = Kx / (Cx * Dx + _EPS)  # (4.E16)
        lmux = t["LMUX"] if self.family == "5.2" else 10.0 * t["LMUX"] / (1.0 + 9.0 * t["LMUX"])  # (4.E8)
        SVx = Fz * (t["PVX1"] + t["PVX2"] * dfz) * t["LVX"] * lmux  # (4.E18)
        Fx0 = _mf(Bx, Cx, Dx, Ex, kx) + SVx  # (4.E9)
        return {"Fx0": Fx0, "Kx": Kx, "Dx": Dx, "Bx": Bx, "Cx": np.asarray(Cx), "Ex": Ex, "SHx": SHx,
                "SVx": SVx}  # fmt: skip

    def fx0(self, kappa: Any, Fz: Any, gamma: Any = 0.0) -> np.ndarray:
        """Pure longitudinal force Fx0(κ), N (4.E9), in the file's axes."""
        return self._fx0_parts(kappa, Fz, gamma)["Fx0"]

    # ------------------------------------------------------------------ lateral, pure slip
    def _fy0_parts(self, alpha: Any, Fz: Any, gamma: Any = 0.0) -> dict[str, np.ndarray]:
        self._check("Fy0", ("PCY1", "PDY1", "PKY1"))
        t = self.tir
        Fz = _arr(Fz)
        dfz, dpi = self._dfz(Fz), self._dpi()
        gy = self._gamma(gamma, "LGAY")
        Fz0 = self.Fz0
        Cy = t["PCY1"] * t["LCY"]  # (4.E21)
        muy = (t["PDY1"] + t["PDY2"] * dfz) * (1.0 + t["PPY3"] * dpi + t["PPY4"] * dpi**2)
        muy = muy * (1.0 - t["PDY3"] * gy**2) * t["LMUY"]  # (4.E23)
        Dy = muy * Fz  # (4.E22)
        if self.family == "5.2":
            Kya0 = t["PKY1"] * Fz0 * np.sin(2.0 * np.arctan(Fz / (t["PKY2"] * Fz0))) * t["LKY"]
            Kya = Kya0 * (1.0 - t["PKY3"] * np.abs(gy))  # (4.E25), PAC2002 form
            SHy = (t["PHY1"] + t["PHY2"] * dfz) * t["LHY"] + t["PHY3"] * gy  # (4.E27), PAC2002 form
            SVy = (
                Fz
                * ((t["PVY1"] + t["PVY2"] * dfz) * t["LVY"] + (t["PVY3"] + t["PVY4"] * dfz) * gy)
                * t["LMUY"]
            )
            Kyg0 = np.zeros_like(Fz)
        else:
            lmuy_p = 10.0 * t["LMUY"] / (1.0 + 9.0 * t["LMUY"])  # λ′μy with Aμ = 10 (4.E8)
            den = (t["PKY2"] + t["PKY5"] * gy**2) * (1.0 + t["PPY2"] * dpi) * Fz0
            Kya = (t["PKY1"] * Fz0 * (1.0 + t["PPY1"] * dpi) * (1.0 - t["PKY3"] * np.abs(gy))
                   * np.sin(t["PKY4"] * np.arctan(Fz / den)) * t["LKY"])  # (4.E25)  # fmt: skip
            SVyg = Fz * (t["PVY3"] + t["PVY4"] * dfz) * gy * t["LKYC"] * lmuy_p  # (4.E28)
            SVy = Fz * (t["PVY1"] + t["PVY2"] * dfz) * t["LVY"] * lmuy_p + SVyg  # (4.E29)
            Kyg0 = Fz * (t["PKY6"] + t["PKY7"] * dfz) * (1.0 + t["PPY5"] * dpi) * t["LKYC"]  # (4.E30)
            SHy = (t["PHY1"] + t["PHY2"] * dfz) * t["LHY"] + (Kyg0 * gy - SVyg) / (Kya + _EPS)  # (4.E27)
        ay = _arr(alpha) + SHy  # (4.E20)
        Ey = (t["PEY1"] + t["PEY2"] * dfz) * t["LEY"]
        if self.family == "5.2":
            Ey = Ey * (1.0 - (t["PEY3"] + t["PEY4"] * gy) * np.sign(ay))
        else:
            Ey = Ey * (1.0 + t["PEY5"] * gy**2 - (t["PEY3"] + t["PEY4"] * gy) * np.sign(ay))
        Ey = np.minimum(Ey, 1.0)  # (4.E24), Ey <= 1
        By = Kya / (Cy * Dy + _EPS)  # (4.E26)
        Fy0 = _mf(By, Cy, Dy, Ey, ay) + SVy  # (4.E19)
        return {"Fy0": Fy0, "Kya": Kya, "Dy": Dy, "By": By, "Cy": np.asarray(Cy), "Ey": Ey, "SHy": SHy,
                "SVy": SVy, "muy": muy, "Kyg0": Kyg0}  # fmt: skip

    def fy0(self, alpha: Any, Fz: Any, gamma: Any = 0.0) -> np.ndarray:
        """Pure lateral force Fy0(α), N (4.E19), in the file's axes."""
        return self._fy0_parts(alpha, Fz, gamma)["Fy0"]

    def characteristics(self, Fz: Any, gamma: Any = 0.0) -> dict[str, np.ndarray]:
        """At load ``Fz`` and camber ``gamma``: the cornering stiffness Kyα (N/rad, (4.E25)), the
        lateral peak Dy (N, (4.E22)), the shifts SHy (rad) and SVy (N), the longitudinal slip
        stiffness Kxκ (N, (4.E15)) and peak Dx (N), in the file's axes (Kyα < 0 for PKY1 < 0)."""
        y = self._fy0_parts(0.0, Fz, gamma)
        d = {k: np.asarray(y[k]) for k in ("Kya", "Dy", "SHy", "SVy")}
        try:
            x = self._fx0_parts(0.0, Fz, gamma)
            d.update(Kx=np.asarray(x["Kx"]), Dx=np.asarray(x["Dx"]))
        except ValueError:  # a file without longitudinal coefficients
            pass
        return d

    # ------------------------------------------------------------------ aligning moment, pure slip
    def mz0(self, alpha: Any, Fz: Any, gamma: Any = 0.0) -> np.ndarray:
        """Pure aligning moment Mz0(α) = −t0·Fy0 + Mzr0, N·m (4.E31), in the file's axes; Fy0 is
        the pure lateral force at the same camber."""
        t = self.tir
        Fz = _arr(Fz)
        alpha = _arr(alpha)
        y = self._fy0_parts(alpha, Fz, gamma)
        dfz, dpi = self._dfz(Fz), self._dpi()
        gz = self._gamma(gamma, "LGAZ")
        Fz0, R0 = self.Fz0, self.R0
        cos_a = np.cos(alpha)  # cos′α = Vcx/Vc of (4.E32), (4.E35) for a free-rolling tyre
        SHt = t["QHZ1"] + t["QHZ2"] * dfz + (t["QHZ3"] + t["QHZ4"] * dfz) * gz  # (4.E35)
        at = alpha + SHt  # (4.E34)
        lky_mu = t["LKY"] / t["LMUY"]
        if self.family == "5.2":
            Bt = (t["QBZ1"] + t["QBZ2"] * dfz + t["QBZ3"] * dfz**2) * (
                1.0 + t["QBZ4"] * gz + t["QBZ5"] * np.abs(gz)
            )
            Dt = Fz * (t["QDZ1"] + t["QDZ2"] * dfz) * (1.0 + t["QDZ3"] * gz + t["QDZ4"] * gz**2) * (R0 / Fz0)
            Dr = Fz * ((t["QDZ6"] + t["QDZ7"] * dfz) * t["LRES"] + (t["QDZ8"] + t["QDZ9"] * dfz) * gz) * R0
        else:
            Bt = (t["QBZ1"] + t["QBZ2"] * dfz + t["QBZ3"] * dfz**2) * (
                1.0 + t["QBZ5"] * np.abs(gz) + t["QBZ6"] * gz**2
            )
            Dt = Fz * (R0 / Fz0) * (t["QDZ1"] + t["QDZ2"] * dfz) * (1.0 - t["PPZ1"] * dpi)
            Dt = Dt * (1.0 + t["QDZ3"] * np.abs(gz) + t["QDZ4"] * gz**2)  # (4.E42), (4.E43)
            Dr = Fz * R0 * ((t["QDZ6"] + t["QDZ7"] * dfz) * t["LRES"]
                            + ((t["QDZ8"] + t["QDZ9"] * dfz) * (1.0 + t["PPZ2"] * dpi)
                               + (t["QDZ10"] + t["QDZ11"] * dfz) * np.abs(gz)) * gz * t["LKZC"])  # fmt: skip
        Bt = Bt * lky_mu  # (4.E40)
        Ct = t["QCZ1"]  # (4.E41)
        Dt = Dt * t["LTR"]
        Et = (t["QEZ1"] + t["QEZ2"] * dfz + t["QEZ3"] * dfz**2) * (
            1.0 + (t["QEZ4"] + t["QEZ5"] * gz) * (2.0 / math.pi) * np.arctan(Bt * Ct * at)
        )
        Et = np.minimum(Et, 1.0)  # (4.E44), Et <= 1
        bt = Bt * at
        t0 = Dt * np.cos(Ct * np.arctan(bt - Et * (bt - np.arctan(bt)))) * cos_a  # (4.E33)
        SHf = y["SHy"] + y["SVy"] / (y["Kya"] + _EPS)  # (4.E38)
        ar = alpha + SHf  # (4.E37)
        Br = t["QBZ9"] * lky_mu + t["QBZ10"] * y["By"] * y["Cy"]  # (4.E45)
        Dr = Dr * t["LMUY"] * cos_a  # (4.E47)
        Mzr0 = Dr * np.cos(np.arctan(Br * ar))  # (4.E36), Cr = 1 (4.E46)
        return -t0 * y["Fy0"] + Mzr0  # (4.E31)

    # ------------------------------------------------------------------ combined slip
    def combined(self, kappa: Any, alpha: Any, Fz: Any, gamma: Any = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Combined-slip (Fx, Fy), N: Fx = Gxα·Fx0 (4.E50), Fy = Gyκ·Fy0 + SVyκ (4.E58), in the
        file's axes."""
        t = self.tir
        kappa, alpha, Fz = np.broadcast_arrays(_arr(kappa), _arr(alpha), _arr(Fz))
        dfz = self._dfz(Fz)
        x = self._fx0_parts(kappa, Fz, gamma)
        y = self._fy0_parts(alpha, Fz, gamma)
        gx = self._gamma(gamma, "LGAX")
        gy = self._gamma(gamma, "LGAY")
        # Fx: (4.E51)-(4.E57)
        Bxa = (t["RBX1"] + t["RBX3"] * gx**2) * np.cos(np.arctan(t["RBX2"] * kappa)) * t["LXAL"]  # (4.E54)
        Cxa = t["RCX1"]  # (4.E55)
        Exa = np.minimum(t["REX1"] + t["REX2"] * dfz, 1.0)  # (4.E56)
        SHxa = t["RHX1"]  # (4.E57)
        Gxa = _g(Bxa, Cxa, Exa, alpha + SHxa) / _g(Bxa, Cxa, Exa, np.full_like(alpha, SHxa))  # (4.E51)
        Fx = Gxa * x["Fx0"]  # (4.E50)
        # Fy: (4.E59)-(4.E67)
        Byk = (t["RBY1"] + t["RBY4"] * gy**2) * np.cos(np.arctan(t["RBY2"] * (alpha - t["RBY3"]))) * t["LYKA"]
        Cyk = t["RCY1"]  # (4.E63)
        Eyk = np.minimum(t["REY1"] + t["REY2"] * dfz, 1.0)  # (4.E64)
        SHyk = t["RHY1"] + t["RHY2"] * dfz  # (4.E65)
        DVyk = (
            y["muy"]
            * Fz
            * (t["RVY1"] + t["RVY2"] * dfz + t["RVY3"] * gy)
            * np.cos(np.arctan(t["RVY4"] * alpha))
        )
        SVyk = DVyk * np.sin(t["RVY5"] * np.arctan(t["RVY6"] * kappa)) * t["LVYKA"]  # (4.E66), (4.E67)
        Gyk = _g(Byk, Cyk, Eyk, kappa + SHyk) / _g(
            Byk, Cyk, Eyk, np.broadcast_to(SHyk, kappa.shape)
        )  # (4.E59)
        Fy = Gyk * y["Fy0"] + SVyk  # (4.E58)
        return Fx, Fy

    # ------------------------------------------------------------------ the book's axes
    def book(
        self,
        kappa: Any,
        alpha: Any,
        Fz: Any,
        gamma: Any = 0.0,
        convention: str = "iso",
    ) -> dict[str, np.ndarray]:
        """Fx, Fy (combined slip) and Mz (the pure-slip Mz0 at α) in the book's axes, with κ and the
        book's α (rad); the file is read in ``convention`` (default ``iso``, the MF files' own)."""
        conv = check_convention(convention)
        a_file, _, _ = to_book(conv, alpha)  # the maps are their own inverses
        Fx, Fy = self.combined(kappa, a_file, Fz, gamma)
        Mz = self.mz0(np.broadcast_to(a_file, np.shape(Fy)), Fz, gamma)
        _, fy_b, mz_b = to_book(conv, None, Fy, Mz)
        return {"Fx": np.asarray(Fx), "Fy": fy_b, "Mz": mz_b}

    def book_characteristics(
        self, Fz: Any, gamma: Any = 0.0, convention: str = "iso"
    ) -> dict[str, np.ndarray]:
        """:meth:`characteristics` in the book's axes: Kyα > 0 and Dy > 0 for a tyre in the
        file's convention (the book's Fy rises with α)."""
        d = self.characteristics(Fz, gamma)
        sa, sf, _ = (float(v) for v in to_book(convention, 1.0, 1.0, 1.0))
        out = dict(d)
        out["Kya"] = sa * sf * d["Kya"]
        out["Dy"] = np.abs(d["Dy"])
        out["SVy"] = sf * d["SVy"]
        out["SHy"] = sa * d["SHy"]
        if "Dx" in d:
            out["Dx"] = np.abs(d["Dx"])
        return out


def sample_magic_formula(
    mf: MagicFormula,
    Fz: Any = None,
    *,
    alpha_max_deg: float = 12.0,
    kappa_max: float = 0.25,
    n: int = 49,
    gamma: float = 0.0,
    channels: tuple[str, ...] = ("Fy", "Mz"),
    convention: str = "iso",
) -> tuple[Measurements, ...]:
    """The Magic Formula's pure-slip curves as measurements in the book's axes, at the loads
    ``Fz`` (N; default FNOMIN): Fy and/or Mz against α over ±``alpha_max_deg`` (κ = 0) and, when
    "Fx" is in ``channels``, Fx against κ over ±``kappa_max`` (α = 0); ``n`` points per curve.
    Refuses a file whose cornering stiffness has the wrong sign for ``convention``."""
    conv = check_convention(convention)
    bad = [c for c in channels if c not in ("Fx", "Fy", "Mz")]
    if bad or not channels:
        raise ValueError(f"channels = {channels!r}: valid: a non-empty subset of Fx, Fy, Mz")
    if not (isinstance(n, int) and 5 <= n <= 10_001):
        raise ValueError(f"n = {n!r} is out of range; valid range: integer 5..10001")
    if not (0.0 < alpha_max_deg < 89.0) or not (0.0 < kappa_max < 1.0):
        raise ValueError("alpha_max_deg must be in (0, 89) deg and kappa_max in (0, 1)")
    loads = np.atleast_1d(np.asarray(mf.tir["FNOMIN"] if Fz is None else Fz, dtype=float))
    if loads.ndim != 1 or not np.all(np.isfinite(loads)) or np.any(loads <= 0.0):
        raise ValueError(f"Fz = {Fz!r}: valid: loads > 0 N")
    src = f"{mf.tir.source} ({mf.tir.format})"
    c = mf.book_characteristics(loads, gamma, conv)
    if np.any(np.asarray(c["Kya"]) <= 0.0):
        raise ValueError(
            f"{mf.tir.source}: the cornering stiffness in the book's axes is not positive after reading "
            f"the file in the {conv!r} convention; "
            "valid: a file in the ISO/TYDEX axes of MF property files (PKY1 < 0)"
        )
    out = []
    lat = [ch for ch in channels if ch in ("Fy", "Mz")]
    if lat:
        a = np.deg2rad(np.linspace(-alpha_max_deg, alpha_max_deg, n))
        A, F = (x.ravel() for x in np.meshgrid(a, loads))
        b = mf.book(np.zeros_like(A), A, F, gamma, conv)
        zero = np.zeros_like(A)
        out.append(Measurements(src, conv, zero, A, np.full_like(A, gamma), F, **{ch: b[ch] for ch in lat}))
    if "Fx" in channels:
        k = np.linspace(-kappa_max, kappa_max, n)
        K, F = (x.ravel() for x in np.meshgrid(k, loads))
        b = mf.book(K, np.zeros_like(K), F, gamma, conv)
        out.append(Measurements(src, conv, K, np.zeros_like(K), np.full_like(K, gamma), F, Fx=b["Fx"]))
    return tuple(out)
