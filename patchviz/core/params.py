"""Tyre and contact-patch parameters (book Sects. 2.2, 3.1-3.4).

All quantities are SI: lengths in m, forces in N, tread stiffness in N/m^3 (stress per unit
deflection), carcass stiffness in N/m, spin in 1/m.

The tread is linear elastic, q_t = K_t u_t (2.5), with a diagonal K_t = diag(kx, ky) (2.6);
``kx == ky`` is the isotropic tread of Chapter 3. The carcass obeys F_t = C' delta_t (2.7) with
C' = diag(Cx, Cy) (2.8); ``Cx = Cy = None`` is a rigid carcass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from .laws import Coulomb, FrictionLaw, Parabolic, PressureLaw

SHAPES = ("rectangular", "elliptical")


def check_finite(name: str, value: Any, valid: str = "finite real numbers") -> float:
    """``value`` as a float; ValueError naming ``name``, the value and ``valid`` when it is not a
    number or not finite. Shared by the input programs of the transient models."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number; valid range: {valid}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} = {value!r} is not finite; valid range: {valid}")
    return v


def _check_positive(name: str, value: float, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number; valid range: > 0") from None
    if math.isnan(v) or v <= 0.0 or (math.isinf(v) and not allow_inf):
        rng = "> 0 (inf allowed: vanishing sliding)" if allow_inf else "> 0 and finite"
        raise ValueError(f"{name} = {value!r} is out of range; valid range: {rng}")
    return v


@dataclass(frozen=True)
class TyreParams:
    """Brush-tyre parameters, validated at construction.

    Parameters
    ----------
    shape : "rectangular" (3.1) or "elliptical" (3.2).
    a, b : half-length and half-width of the contact patch, m.
    Fz : vertical load, N (> 0).
    mu : friction coefficient (> 0); ``math.inf`` means vanishing sliding (Sect. 3.2).
    kx, ky : tread stiffness per unit area, N/m^3 (2.6).
    Cx, Cy : carcass stiffnesses C'x, C'y, N/m (2.8); None for a rigid carcass.
    Rr : rolling radius, m (1.3).  eps_gamma : camber reduction factor in [0, 1) (1.6b).
    thin : the thin-tyre line model of Sects. 3.4-3.5 (b << a): a single row at eta = 0 of
        width 2b carrying the rectangle's pressure (3.22); the lever y in Mz is dropped.
    pressure : the vertical pressure law (:mod:`patchviz.core.laws.pressure`); None: the
        book's parabola (3.9)/(3.22).
    friction_law : the friction law (:mod:`patchviz.core.laws.friction`); None: Coulomb with
        ``mu`` (a Coulomb law given here is stored as its ``mu``). With another law ``mu`` is
        derived: its static coefficient μs (the adhesion limit). :attr:`friction` is the law.
    """

    shape: str
    a: float
    b: float
    Fz: float
    mu: float
    kx: float
    ky: float
    Cx: float | None = None
    Cy: float | None = None
    Rr: float = 0.3
    eps_gamma: float = 0.0
    thin: bool = False
    pressure: PressureLaw | None = None
    friction_law: FrictionLaw | None = None

    def __post_init__(self) -> None:
        if self.pressure is None:
            object.__setattr__(self, "pressure", PARABOLIC)
        elif not isinstance(self.pressure, PressureLaw):
            raise ValueError(f"pressure = {self.pressure!r} is not a pressure law; valid: a PressureLaw")
        law = self.friction_law
        if law is not None and not isinstance(law, FrictionLaw):
            raise ValueError(f"friction = {law!r} is not a friction law; valid: a FrictionLaw")
        if isinstance(law, Coulomb):
            object.__setattr__(self, "mu", law.mu)
            object.__setattr__(self, "friction_law", None)
        elif law is not None:
            object.__setattr__(self, "mu", law.mu_static)
        if self.shape not in SHAPES:
            raise ValueError(f"shape = {self.shape!r} is not valid; valid values: {', '.join(SHAPES)}")
        for name in ("a", "b", "Fz", "kx", "ky", "Rr"):
            object.__setattr__(self, name, _check_positive(name, getattr(self, name)))
        object.__setattr__(self, "mu", _check_positive("mu", self.mu, allow_inf=True))
        if (self.Cx is None) != (self.Cy is None):
            raise ValueError(
                f"Cx = {self.Cx!r}, Cy = {self.Cy!r}: give both carcass stiffnesses (> 0, N/m) or neither"
            )
        if self.Cx is not None:
            object.__setattr__(self, "Cx", _check_positive("Cx", self.Cx))
            object.__setattr__(self, "Cy", _check_positive("Cy", self.Cy))
        e = float(self.eps_gamma)
        if not (0.0 <= e < 1.0):
            raise ValueError(f"eps_gamma = {self.eps_gamma!r} is out of range; valid range: [0, 1)")
        object.__setattr__(self, "eps_gamma", e)
        if not isinstance(self.thin, bool):
            raise ValueError(f"thin = {self.thin!r} is not a boolean; valid values: true, false")
        if self.thin and self.shape != "rectangular":
            raise ValueError(
                f"thin = true with shape = {self.shape!r}: the thin-tyre line model (Sect. 3.4) "
                "is defined on the rectangular patch; valid: shape = 'rectangular'"
            )

    # ------------------------------------------------------------------ construction
    @classmethod
    def create(
        cls,
        shape: str = "rectangular",
        a: float = 0.075,
        b: float = 0.05,
        Fz: float = 3000.0,
        mu: float | None = None,
        k: float | None = None,
        kx: float | None = None,
        ky: float | None = None,
        C_sigma: float | None = None,
        Cx: float | None = None,
        Cy: float | None = None,
        Rr: float = 0.3,
        eps_gamma: float = 0.0,
        thin: bool = False,
        pressure: PressureLaw | None = None,
        friction: FrictionLaw | None = None,
    ) -> TyreParams:
        """Build from exactly one of ``k``, ``(kx, ky)`` or ``C_sigma`` (N). ``pressure`` and
        ``friction`` are laws (None: parabola, Coulomb with ``mu``); give ``mu`` or a friction
        law other than Coulomb's, not both.

        ``C_sigma`` is converted to an isotropic k with (3.15) (rectangle, Cσ = 4ka²b) or
        (3.16) (ellipse, Cσ = (8/3)ka²b).
        """
        given = [k is not None, kx is not None or ky is not None, C_sigma is not None]
        if sum(given) != 1:
            raise ValueError(
                f"tread stiffness: give exactly one of k, (kx, ky) or C_sigma; got k={k!r}, "
                f"kx={kx!r}, ky={ky!r}, C_sigma={C_sigma!r}"
            )
        if k is not None:
            kx = ky = _check_positive("k", k)
        elif C_sigma is not None:
            c = _check_positive("C_sigma", C_sigma)
            a_ = _check_positive("a", a)
            b_ = _check_positive("b", b)
            kx = ky = c / (area_factor(shape if shape in SHAPES else "rectangular", thin) * a_**2 * b_)
        else:
            if kx is None or ky is None:
                raise ValueError(
                    f"anisotropic tread: give both kx and ky (> 0, N/m^3); got kx={kx!r}, ky={ky!r}"
                )
        if mu is None:
            mu = 1.0 if friction is None else friction.mu_static
        return cls(
            shape=shape,
            a=a,
            b=b,
            Fz=Fz,
            mu=mu,
            kx=kx,
            ky=ky,
            Cx=Cx,
            Cy=Cy,
            Rr=Rr,
            eps_gamma=eps_gamma,
            thin=thin,
            pressure=pressure,
            friction_law=friction,
        )

    def replace(self, **changes: Any) -> TyreParams:
        """A copy with some fields changed (validated again). Changing ``mu`` alone keeps a Coulomb
        law (rebuilt with the new μ); changing ``friction`` alone sets ``mu`` from it."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        changes = dict(changes)
        if "friction" in changes:
            changes["friction_law"] = changes.pop("friction")
        if "mu" in changes and "friction_law" not in changes and self.friction_law is not None:
            raise ValueError(
                f"tyre.mu = {changes['mu']!r}: the friction law is {self.friction.name!r}; valid: change "
                "its parameters (tyre.friction) or set a Coulomb law"
            )
        d.update(changes)
        if d["friction_law"] is None and "mu" not in changes and "friction_law" in changes:
            d["mu"] = self.mu if self.friction_law is None else 1.0
        return TyreParams(**d)

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "friction_law"}
        d["pressure"] = self.pressure.to_dict()
        d["friction"] = self.friction.to_dict()
        return d

    @property
    def friction(self) -> FrictionLaw:
        """The friction law: ``friction_law``, or Coulomb with ``mu`` (the shorthand)."""
        law = self.__dict__.get("_friction")
        if law is None:
            law = Coulomb(self.mu) if self.friction_law is None else self.friction_law
            object.__setattr__(self, "_friction", law)  # a cache, not a field
        return law

    # ------------------------------------------------------------------ laws
    @property
    def book_laws(self) -> bool:
        """The book's parabolic pressure and Coulomb friction."""
        return self.pressure.name == "parabolic" and self.friction.name == "coulomb"

    @property
    def qz_peak(self) -> float:
        """Largest pressure of the law on the patch, Pa (qz* for the parabola)."""
        v = self.__dict__.get("_qz_peak")
        if v is None:
            v = self.pressure.peak(self)
            object.__setattr__(self, "_qz_peak", v)  # a cache, not a field
        return v

    @property
    def My(self) -> float:
        """Rolling-resistance moment My = Fz·x_p (N·m) of the pressure's centre of pressure x_p
        (> 0 when it lies ahead of O, x forward); 0 for the symmetric laws."""
        return self.Fz * self.pressure.centre_of_pressure(self)

    # ------------------------------------------------------------------ derived quantities
    @property
    def isotropic(self) -> bool:
        return self.kx == self.ky

    @property
    def rigid_carcass(self) -> bool:
        return self.Cx is None

    @property
    def k(self) -> float:
        """Isotropic tread stiffness, N/m^3 (only when kx == ky)."""
        if not self.isotropic:
            raise ValueError(f"k is undefined for an anisotropic tread (kx = {self.kx}, ky = {self.ky})")
        return self.kx

    @property
    def qz_star(self) -> float:
        """Pressure scale qz* of (3.9)/(3.22), Pa: 3Fz/(8ab) (rectangle), 2Fz/(πab) (ellipse)."""
        if self.shape == "rectangular":
            return 3.0 * self.Fz / (8.0 * self.a * self.b)
        return 2.0 * self.Fz / (math.pi * self.a * self.b)

    @property
    def C_sigma_x(self) -> float:
        """Longitudinal slip stiffness, N: 4kx a²b (3.15) or (8/3)kx a²b (3.16)."""
        return area_factor(self.shape, self.thin) * self.kx * self.a**2 * self.b

    @property
    def C_sigma_y(self) -> float:
        """Lateral slip stiffness, N (3.15)/(3.16) with ky."""
        return area_factor(self.shape, self.thin) * self.ky * self.a**2 * self.b

    @property
    def C_sigma(self) -> float:
        """Slip stiffness Cσ, N (3.15)/(3.16); the lateral one Cσy for an anisotropic tread."""
        return self.C_sigma_y

    @property
    def C_phi(self) -> float:
        """Spin stiffness Cϕ = C_Mσy, N·m: aCσ/3 (3.15) or 3πaCσ/32 (3.16)."""
        if self.shape == "rectangular":
            return self.a * self.C_sigma_y / 3.0
        return 3.0 * math.pi * self.a * self.C_sigma_y / 32.0

    @property
    def C_M_sigma_y(self) -> float:
        """Aligning lateral slip stiffness C_Mσy, N·m (3.15)/(3.16); equal to Cϕ."""
        return self.C_phi

    @property
    def C_M_phi(self) -> float:
        """Aligning spin stiffness C_Mϕ, N·m²: b²Cσx/3 (3.15); b²Cσx/5 on the ellipse.

        The ellipse value is not printed in the book; it follows from (2.24b) with (3.13):
        ∫∫ y² ξ dA = 8a²b³/15. The thin-tyre line model drops the lever y, so C_Mϕ = 0 there.
        """
        if self.thin:
            return 0.0
        if self.shape == "rectangular":
            return self.b**2 * self.C_sigma_x / 3.0
        return self.b**2 * self.C_sigma_x / 5.0

    @property
    def sigma_cr_x(self) -> float:
        """Critical longitudinal slip 2μqz*/(kx a) (3.23)/(3.24b)."""
        return 2.0 * self.mu * self.qz_star / (self.kx * self.a)

    @property
    def sigma_cr_y(self) -> float:
        """Critical lateral slip 2μqz*/(ky a) (3.23)/(3.24b)."""
        return 2.0 * self.mu * self.qz_star / (self.ky * self.a)

    @property
    def sigma_cr(self) -> float:
        """Critical slip σcr (3.23): 3μFz/Cσ (rectangle), 32μFz/(3πCσ) (ellipse centre line, 3.24b).

        For an anisotropic tread this is the lateral value σcr,y.
        """
        return self.sigma_cr_y

    @property
    def phi_cr(self) -> float:
        """Critical spin ϕcr = σcr/a = μFz/Cϕ, 1/m (3.34)."""
        return self.sigma_cr_y / self.a

    def sigma_star(self, eta: Any) -> Any:
        """Local critical slip σ*(η) (3.20): σcr on the rectangle, σcr√(1 − η²/b²) on the ellipse (3.24a)."""
        import numpy as np

        eta = np.asarray(eta, dtype=float)
        if self.shape == "rectangular" or self.thin:
            return np.full_like(eta, self.sigma_cr)
        return self.sigma_cr * np.sqrt(np.clip(1.0 - (eta / self.b) ** 2, 0.0, None))

    @property
    def area(self) -> float:
        """Contact area, m²: 4ab or πab."""
        return 4.0 * self.a * self.b if self.shape == "rectangular" else math.pi * self.a * self.b

    def derived(self) -> dict[str, float]:
        """The derived quantities as a plain dict (SI units)."""
        return {
            "qz_star": self.qz_star,
            "C_sigma": self.C_sigma,
            "C_sigma_x": self.C_sigma_x,
            "C_sigma_y": self.C_sigma_y,
            "C_phi": self.C_phi,
            "C_M_sigma_y": self.C_M_sigma_y,
            "C_M_phi": self.C_M_phi,
            "sigma_cr": self.sigma_cr,
            "sigma_cr_x": self.sigma_cr_x,
            "sigma_cr_y": self.sigma_cr_y,
            "phi_cr": self.phi_cr,
        }


PARABOLIC = Parabolic()


def area_factor(shape: str, thin: bool = False) -> float:
    """Cσ / (k a² b): 4 for the rectangle (3.15), 8/3 for the ellipse (3.16)."""
    if shape == "rectangular" or thin:
        return 4.0
    return 8.0 / 3.0


def table_6_1(shape: str = "rectangular", **changes: Any) -> TyreParams:
    """The book's Table 6.1 tyre: Cσ = 3·10⁴ N, Fz = 3000 N, a = 0.075 m, b = 0.05 m, μ = 1,
    C'x = 6·10⁵ N/m, C'y = 2.4·10⁵ N/m (carcass left rigid unless ``compliant=True``).

    Rectangle: k = 2.67·10⁷ N/m³, σcr = 0.3, ϕcr = 4 1/m. The elliptical counterpart keeps
    σcr = 0.3, hence k = 4.52·10⁷ N/m³ (Fig. 5.4).
    """
    compliant = changes.pop("compliant", False)
    a, b, Fz, mu = 0.075, 0.05, 3000.0, 1.0
    base = TyreParams.create(shape="rectangular", a=a, b=b, Fz=Fz, mu=mu, C_sigma=3.0e4)
    k = base.kx
    if shape == "elliptical":
        # same σcr = 2μqz*/(ka) = 0.3 with the ellipse's qz* = 2Fz/(πab)
        k = 2.0 * mu * (2.0 * Fz / (math.pi * a * b)) / (0.3 * a)
    kw: dict[str, Any] = dict(shape=shape, a=a, b=b, Fz=Fz, mu=mu, k=k)
    if changes.get("friction") is not None and "mu" not in changes:
        kw.pop("mu")
    if "friction_law" in changes:
        changes["friction"] = changes.pop("friction_law")
    if compliant:
        kw.update(Cx=6.0e5, Cy=2.4e5)
    kw.update(changes)
    return TyreParams.create(**kw)
