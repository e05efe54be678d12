"""Brush parameters fitted to a real tyre by bounded nonlinear least squares.

:func:`fit_brush` adjusts some parameters of a base scenario (the others fixed) so that the
steady-state brush model (Ch. 3; evaluated by :func:`patchviz.api.brush_model`, one vectorised
call per load) matches measurements (:mod:`patchviz.tyres.measurements`) or a Magic Formula's
curves (:func:`patchviz.tyres.magic_formula.sample_magic_formula`), with
:func:`scipy.optimize.least_squares` (bounds; loss "linear", "soft_l1", "huber", "cauchy" or
"arctan").

The residual of a point is (model − data)/peak for each measured channel (Fx, Fy, Mz), the peak
being max |data| of that channel in its set, so forces and moments weigh alike. The slips of a
point are converted to the book's theoretical slips by (1.10)-(1.12) (with camber: the spin
ϕγ = (1 − εγ) sin γ/Rr of (1.7)); a load group of the data is solved at its mean load.

The fittable parameters form a registry (:data:`REGISTRY`, :func:`register`): a name, a unit,
the scenario key the value is written to, bounds, and whether it is fitted on a log scale. A
load-law parameter (a_exponent, mu_slope, C_sigma_exponent) writes the scenario's [load]
section (:class:`patchviz.scenario.LoadLaws`, reference load Fz_ref), which makes the fitted tyre
follow a change of Fz; it needs data at two loads or more.

Uncertainty: the covariance s²(JᵀJ)⁻¹ of the fitted (transformed) parameters, J the Jacobian
of the residuals at the solution and s² = Σr²/(m − n); the 95 % interval is θ ± 1.96σ on the
fitted scale (exp of it for a log-scaled parameter). Directions of J with a singular value below
1e-7 of the largest are not identifiable from the data: the parameters they involve get no
interval and a warning, as does every pair with |correlation| > 0.95.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from .. import api
from ..core import slips
from ..core.laws.spec import law_class
from ..core.params import area_factor
from ..scenario import Scenario, default_scenario, scenario_from_dict
from .magic_formula import MagicFormula
from .measurements import CHANNELS, Measurements

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
WEIGHTS = ("uniform", "slope")
SLOPE_ALPHA_DEG = 2.0  # --weight slope: the stiffness is fitted to |alpha| <= 2 deg first
SLOPE_KAPPA = 0.02  # ... and |kappa| <= 0.02
Z95 = 1.959963984540054
CORRELATION_WARNING = 0.95
RANK_TOLERANCE = 1e-7
STIFFNESS = ("C_sigma", "k", "kx", "ky", "C_sigma_exponent")
_UNITS = {"Fx": "N", "Fy": "N", "Mz": "N m"}


@dataclass(frozen=True)
class FitParameter:
    """One fittable parameter: ``name`` (as in --params), ``unit``, the scenario ``key``
    ("section.key") it is written to, ``bounds`` (lower, upper) in its unit, ``log`` (fitted as
    log(value): positive quantities spanning decades) and ``load_law`` (needs several loads)."""

    name: str
    unit: str
    key: str
    bounds: tuple[float, float]
    log: bool = False
    load_law: bool = False
    description: str = ""

    def __post_init__(self) -> None:
        lo, hi = (float(x) for x in self.bounds)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) or (self.log and lo <= 0.0):
            raise ValueError(f"fit parameter {self.name}: bounds {self.bounds!r} are not valid")
        if "." not in self.key:
            raise ValueError(f"fit parameter {self.name}: key {self.key!r} is not 'section.key'")
        object.__setattr__(self, "bounds", (lo, hi))

    def encode(self, v: float) -> float:
        return math.log(v) if self.log else float(v)

    def decode(self, t: float) -> float:
        return math.exp(t) if self.log else float(t)


REGISTRY: dict[str, FitParameter] = {}


def register(p: FitParameter) -> FitParameter:
    """Add a fittable parameter (e.g. of a pressure or friction law) to :data:`REGISTRY`."""
    if not isinstance(p, FitParameter):
        raise ValueError(f"{p!r} is not a FitParameter")
    if p.name in REGISTRY:
        raise ValueError(f"fit parameter {p.name!r} is already registered")
    REGISTRY[p.name] = p
    return p


for _p in (
    FitParameter("C_sigma", "N", "tyre.C_sigma", (1e2, 1e7), log=True, description="slip stiffness (3.15)"),
    FitParameter("k", "N/m^3", "tyre.k", (1e4, 1e12), log=True, description="tread stiffness (2.6)"),
    FitParameter("kx", "N/m^3", "tyre.kx", (1e4, 1e12), log=True, description="longitudinal tread stiffness"),
    FitParameter("ky", "N/m^3", "tyre.ky", (1e4, 1e12), log=True, description="lateral tread stiffness"),
    FitParameter("mu", "-", "tyre.mu", (0.05, 5.0), log=True, description="friction coefficient"),
    FitParameter("a", "m", "tyre.a", (0.005, 0.5), log=True, description="patch half-length"),
    FitParameter("b", "m", "tyre.b", (0.005, 0.5), log=True, description="patch half-width"),
    FitParameter("a_exponent", "-", "load.a_exponent", (-1.0, 2.0), load_law=True,
                 description="a = a (Fz/Fz_ref)^a_exponent"),
    FitParameter("mu_slope", "-", "load.mu_slope", (-2.0, 2.0), load_law=True,
                 description="mu = mu + mu_slope (Fz/Fz_ref - 1)"),
    FitParameter("C_sigma_exponent", "-", "load.C_sigma_exponent", (-1.0, 3.0), load_law=True,
                 description="C_sigma = C_sigma (Fz/Fz_ref)^C_sigma_exponent"),
):  # fmt: skip
    register(_p)
_LAW_REF = {"a_exponent": "a", "mu_slope": "mu", "C_sigma_exponent": "C_sigma"}


def _register_law_params() -> None:
    """Every float parameter of the registered pressure and friction laws as a fittable
    parameter named as in the scenario (n, shift, beta; mu_s, mu_k, v_S, delta), written to
    ``tyre.pressure.<name>`` or ``tyre.friction.<name>``; its bounds are the law spec's valid
    range (open ends moved in by one step, an infinite end to ten times the default). It fits
    the scenario's own law (a base scenario without that law is an error naming it)."""
    from ..core.laws.spec import list_laws

    for family, specs in list_laws().items():
        for law, spec in specs.items():
            if family == "friction" and law == "coulomb":
                continue  # tyre.mu is the Coulomb shorthand
            for p in spec.params:
                if p.kind != "float" or p.name in REGISTRY:
                    continue
                lo = p.lo + (p.step if p.lo_open else 0.0) if math.isfinite(p.lo) else -10.0
                hi = (
                    p.hi - (p.step if p.hi_open else 0.0)
                    if math.isfinite(p.hi)
                    else max(10.0 * abs(p.default), 1.0)
                )
                register(FitParameter(p.name, p.unit or "-", f"tyre.{family}.{p.name}", (lo, hi),
                                      description=f"{p.label} ({family} law {law})"))  # fmt: skip


_register_law_params()


# ---------------------------------------------------------------------------------------------
# results
@dataclass(frozen=True)
class ChannelResidual:
    """Residuals of one channel: RMS and max |model − data| (N or N·m) and as % of the peak."""

    channel: str
    unit: str
    rms: float
    max: float
    peak: float
    n: int

    @property
    def rms_percent(self) -> float:
        return 100.0 * self.rms / self.peak

    @property
    def max_percent(self) -> float:
        return 100.0 * self.max / self.peak

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.rms, "unit": self.unit, "percent_of_peak": self.rms_percent, "max": self.max,
                "max_percent_of_peak": self.max_percent, "peak": self.peak, "n": self.n}  # fmt: skip


@dataclass(frozen=True)
class LoadComparison:
    """At one load: the fitted brush tyre's cornering stiffness Cσ (N/rad, the slope of Fy(α)
    at 0, (1.10), (1.11), (3.14)) and peak μFz (N), beside the Magic Formula's Kyα and Dy (book
    axes) when the data came from one. For longitudinal data only (``channel`` "Fx") the fields
    ``Kya`` and ``Dy`` hold the MF's Kxκ and Dx, and ``C_sigma`` is Cσx."""

    Fz: float
    C_sigma: float
    mu_Fz: float
    Kya: float | None = None
    Dy: float | None = None
    channel: str = "Fy"

    @property
    def mf_names(self) -> tuple[str, str]:
        """The MF quantities beside C_sigma and mu Fz: ("Kya", "Dy"), or ("Kx", "Dx") for Fx data."""
        return ("Kya", "Dy") if self.channel == "Fy" else ("Kx", "Dx")

    def to_dict(self) -> dict[str, Any]:
        k, d = self.mf_names
        return {"Fz": self.Fz, "C_sigma": self.C_sigma, "mu_Fz": self.mu_Fz, k: self.Kya, d: self.Dy,
                "channel": self.channel}  # fmt: skip


def _ci_list(ci: tuple[float, float] | None) -> list[float] | None:
    return None if ci is None else [float(ci[0]), float(ci[1])]


@dataclass(frozen=True)
class FitResult:
    """The fit: parameter ``values`` with ``ci95`` (None: not identifiable) and ``units``, the
    ``correlation`` matrix (order of ``names``), the ``residuals`` per channel, the fitted
    ``scenario`` and the ``warnings``; ``comparison`` per load and ``favours`` (a sentence) set
    the brush tyre beside a Magic Formula."""

    names: tuple[str, ...]
    values: dict[str, float]
    ci95: dict[str, tuple[float, float] | None]
    units: dict[str, str]
    correlation: np.ndarray
    residuals: dict[str, ChannelResidual]
    n_points: int
    scenario: Scenario
    warnings: tuple[str, ...] = ()
    comparison: tuple[LoadComparison, ...] = ()
    favours: str = ""
    loss: str = "linear"
    weight: str = "uniform"
    nfev: int = 0
    Fz_ref: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "params": {n: {"value": self.values[n], "ci95": _ci_list(self.ci95[n]), "unit": self.units[n]}
                       for n in self.names},
            "correlation": {"names": list(self.names), "matrix": self.correlation.tolist()},
            "residuals": {c: r.to_dict() for c, r in self.residuals.items()},
            "n_points": self.n_points,
            "Fz_ref": self.Fz_ref,
            "comparison": [c.to_dict() for c in self.comparison],
            "favours": self.favours,
            "warnings": list(self.warnings),
            "loss": self.loss,
            "weight": self.weight,
            "nfev": self.nfev,
        }  # fmt: skip

    def summary(self, scenario_path: str | None) -> dict[str, Any]:
        """The ``patchviz fit --json`` object: {"params": {name: {"value", "ci95", "unit"}},
        "rms": {channel: {"value", "unit", "percent_of_peak"}}, "n_points", "scenario"}."""
        d = self.to_dict()
        return {
            "params": d["params"],
            "rms": {
                c: {k: r[k] for k in ("value", "unit", "percent_of_peak")} for c, r in d["residuals"].items()
            },
            "n_points": self.n_points,
            "scenario": scenario_path,
        }


# ---------------------------------------------------------------------------------------------
# the problem
@dataclass
class _Group:
    Fz: float
    sx: np.ndarray
    sy: np.ndarray
    pg: np.ndarray
    targets: dict[str, np.ndarray]
    scales: dict[str, float]
    small: np.ndarray  # |alpha| <= 2 deg and |kappa| <= 0.02


def _groups(datasets: Sequence[Measurements], base: Scenario) -> list[_Group]:
    t = base.tyre
    out = []
    for d in datasets:
        scales = {c: d.peak(c) for c in d.channels}
        for fz, idx in d.load_groups():
            sx, sy, pg, _ = slips.geometrical_to_theoretical(
                d.kappa[idx], d.alpha[idx], d.gamma[idx], 0.0, t.Rr, t.eps_gamma
            )  # (1.10)-(1.12), (1.7)
            small = (np.abs(d.alpha[idx]) <= math.radians(SLOPE_ALPHA_DEG)) & (
                np.abs(d.kappa[idx]) <= SLOPE_KAPPA
            )
            out.append(_Group(fz, *(np.atleast_1d(np.asarray(v, dtype=float)) for v in (sx, sy, pg)),
                              {c: getattr(d, c)[idx] for c in d.channels}, scales, small))  # fmt: skip
    return out


def _slope(x: np.ndarray, y: np.ndarray) -> float | None:
    """The slope at 0 of an odd cubic y = c1 x + c3 x³ fitted to the points (None: too few)."""
    if np.count_nonzero(x) < 2:
        return None
    A = np.column_stack([x, x**3])
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(c[0]) if math.isfinite(c[0]) and c[0] > 0 else None


def _initial(
    name: str, groups: list[_Group], base: Scenario, Fz_ref: float, current: dict[str, float]
) -> float:
    """A data-driven starting value of parameter ``name``."""
    t = base.tyre
    ref = min(groups, key=lambda g: abs(g.Fz - Fz_ref))

    def stiffness(ch: str, g: _Group) -> float | None:
        if ch not in g.targets:
            return None
        x = g.sy if ch == "Fy" else g.sx
        other = g.sx if ch == "Fy" else g.sy
        near = (np.abs(x) <= math.radians(4.0)) & (np.abs(other) <= 1e-9)
        return _slope(x[near], g.targets[ch][near]) if np.any(near) else None

    def mu_of(g: _Group) -> float | None:
        peaks = [float(np.max(np.hypot(g.targets.get("Fx", 0.0 * g.sx), g.targets.get("Fy", 0.0 * g.sy))))]
        v = max(peaks) / g.Fz
        return v if v > 0 else None

    C = stiffness("Fy", ref) or stiffness("Fx", ref)
    mu = current.get("mu") or mu_of(ref) or t.mu
    if name == "C_sigma":
        return C or t.C_sigma
    if name in ("k", "kx", "ky"):
        Cs = (stiffness("Fx", ref) if name == "kx" else stiffness("Fy", ref) if name == "ky" else None) or C
        a = current.get("a", t.a)
        if Cs:
            return Cs / (area_factor(t.shape, t.thin) * a**2 * t.b)  # (3.15)/(3.16)
        return t.kx if name == "kx" else t.ky
    if name == "mu":
        return mu if math.isfinite(mu) else 1.0
    if name == "a":
        if "Mz" in ref.targets:
            peak = float(np.max(np.abs(ref.targets["Mz"])))
            return 256.0 * peak / (27.0 * mu * ref.Fz)  # |Mz| peaks at 27/256 mu Fz a (3.31)
        return t.a
    if name == "b":
        return t.b
    if name == "C_sigma_exponent":
        pts = [(g.Fz, stiffness("Fy", g) or stiffness("Fx", g)) for g in groups]
        pts = [(f, c) for f, c in pts if c]
        if len({round(f) for f, _ in pts}) >= 2:
            f, c = np.log(np.array(pts)).T
            return float(np.polyfit(f, c, 1)[0])
        return 0.7
    if name == "mu_slope":
        pts = [(g.Fz / Fz_ref - 1.0, mu_of(g)) for g in groups]
        pts = [(x, m) for x, m in pts if m]
        if len({round(x, 6) for x, _ in pts}) >= 2:
            x, m = np.array(pts).T
            return float(np.polyfit(x, m, 1)[0])
        return 0.0
    if name == "a_exponent":
        return 0.5
    v: Any = base.to_dict()
    for part in REGISTRY[name].key.split("."):  # "tyre.friction.mu_k": nested tables
        v = v.get(part) if isinstance(v, dict) else None
    return float(v) if isinstance(v, (int, float)) else 0.5 * sum(REGISTRY[name].bounds)


def _law_table(tyre: Mapping[str, Any], family: str, key: str) -> dict[str, Any]:
    """The [tyre.<family>] table of a [tyre] table whose law has the parameter ``key``; a
    ValueError naming the parameter otherwise."""
    table = tyre.get(family)
    names = (
        {q.name for q in law_class(family, table.get("law")).SPEC.params}
        if isinstance(table, dict)
        else set()
    )
    if key not in names:
        raise ValueError(
            f"--params {key}: the base scenario's {family} law has no parameter {key}; valid: a "
            f"[tyre.{family}] law with {key}"
        )
    return dict(table)


class _Problem:
    """The residual function of a fit: parameters -> (model − data)/peak, one vectorised brush
    solve per load group."""

    def __init__(self, base: Scenario, groups: list[_Group], names: Sequence[str], fixed: Mapping[str, float],
                 Fz_ref: float, laws: bool, mask: str = "all") -> None:  # fmt: skip
        self.base, self.groups, self.names = base, groups, tuple(names)
        self.fixed = dict(fixed)
        self.Fz_ref, self.laws, self.mask = Fz_ref, laws, mask
        self.params = [REGISTRY[n] for n in self.names]
        for p in self.params:  # a law's parameter needs that law in the base scenario
            key = p.key.split(".", 1)[1]
            if "." in key:
                _law_table(base.tyre_spec or {}, *key.split(".", 1))

    def values(self, theta: np.ndarray) -> dict[str, float]:
        v = dict(self.fixed)
        v.update({p.name: p.decode(t) for p, t in zip(self.params, theta)})
        return v

    def scenario(self, v: Mapping[str, float]) -> Scenario:
        """The base scenario with the values ``v`` (and the load laws at Fz_ref)."""
        over: list[tuple[str, str, Any]] = []
        nested: list[tuple[str, str, Any]] = []
        for name, x in v.items():
            sec, key = REGISTRY[name].key.split(".", 1)
            if "." in key:  # a law's parameter: tyre.<pressure|friction>.<name>
                nested.append((*key.split(".", 1), x))
            elif sec != "load":  # [load] is assembled below; any other section by its key
                over.append((sec, key, x))
        scn = self.base.with_overrides(over) if over else self.base
        if nested:
            tyre = dict(scn.tyre_spec or {})
            for family, key, x in nested:
                tyre[family] = {**_law_table(tyre, family, key), key: x}
            scn = scn.replace(tyre=tyre)
        if not self.laws:
            return scn
        t = scn.tyre
        load: dict[str, Any] = {"Fz_ref": self.Fz_ref}
        for law, ref in _LAW_REF.items():
            if law in v:
                load[law] = v[law]
                load[ref] = v.get(ref, getattr(t, ref))
        d = scn.to_dict()
        d["tyre"]["Fz"] = self.Fz_ref
        d["load"] = load
        return scenario_from_dict(d)

    def residuals(self, theta: np.ndarray, with_model: bool = False) -> Any:
        try:
            scn = self.scenario(self.values(theta))
        except ValueError:
            return None if with_model else np.full(self.size, 1e3)
        out, models = [], []
        for g in self.groups:
            use = g.small if self.mask == "small" else slice(None)
            try:
                at = scn.with_tyre(Fz=g.Fz)
                zero = np.zeros_like(g.sx[use])
                Fx, Fy, Mz = api.brush_model(at)(g.sx[use], g.sy[use], g.pg[use], zero)
            except ValueError:
                if with_model:
                    return None
                out.append(np.full(sum(np.size(v[use]) for v in g.targets.values()), 1e3))
                continue
            m = {"Fx": Fx, "Fy": Fy, "Mz": Mz}
            models.append(m)
            for c in CHANNELS:
                if c in g.targets:
                    out.append((np.asarray(m[c], dtype=float) - g.targets[c][use]) / g.scales[c])
        r = np.concatenate(out) if out else np.zeros(0)
        r = np.where(np.isfinite(r), r, 1e3)
        return (r, models, scn) if with_model else r

    @property
    def size(self) -> int:
        n = 0
        for g in self.groups:
            use = g.small if self.mask == "small" else slice(None)
            n += sum(int(np.size(v[use])) for v in g.targets.values())
        return n


def _slope_at_zero(x: np.ndarray, y: np.ndarray) -> tuple[float, float] | None:
    """(slope at 0, its standard error) of y(x) from a least-squares fit of c1 x + c2 x|x| + c3 x³
    (c2: the brush's |σ|σ term of (3.31); c3: an odd curve such as the Magic Formula's); fewer
    terms for fewer points. None for fewer than two points."""
    nz = np.abs(x) > 0
    x, y = x[nz], y[nz]
    m = x.size
    if m < 2:
        return None
    cols = [x, x * np.abs(x), x**3][: 3 if m >= 6 else 2 if m >= 4 else 1]
    A = np.column_stack(cols)
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    dof = m - A.shape[1]
    rss = float(np.sum((A @ c - y) ** 2))
    cov = np.linalg.pinv(A.T @ A) * (rss / dof if dof > 0 else 0.0)
    se = math.sqrt(max(float(cov[0, 0]), 0.0))
    c1 = float(c[0])
    if not math.isfinite(c1) or c1 <= 0:
        return None
    return c1, max(se, 1e-9 * c1)


class _SlopeProblem(_Problem):
    """--weight slope, first stage: the stiffness parameters such that the brush tyre's slip
    stiffness (Cσy for Fy, Cσx for Fx, (3.15)/(3.16)) at each load equals the data's slope at 0
    over |α| <= 2°, |κ| <= 0.02; residuals weighted by the slope's standard error."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.targets: list[tuple[float, str, float, float]] = []
        for g in self.groups:
            for ch, x, other in (("Fy", g.sy, g.sx), ("Fx", g.sx, g.sy)):
                if ch not in g.targets:
                    continue
                use = g.small & (np.abs(other) <= 1e-12)
                got = _slope_at_zero(x[use], g.targets[ch][use])
                if got is not None:
                    self.targets.append((g.Fz, ch, *got))
                    break
        if not self.targets:
            raise ValueError(
                f"--weight slope: too few points with |alpha| <= {SLOPE_ALPHA_DEG:g} deg (|kappa| <= 0.02) "
                "to find the slope at 0; valid: two or more per load"
            )

    def residuals(self, theta: np.ndarray, with_model: bool = False) -> Any:
        try:
            scn = self.scenario(self.values(theta))
            out = []
            for fz, ch, c1, se in self.targets:
                t = scn.with_tyre(Fz=fz).tyre
                out.append(((t.C_sigma_y if ch == "Fy" else t.C_sigma_x) - c1) / se)
            return np.asarray(out, dtype=float)
        except ValueError:
            return np.full(len(self.targets), 1e6)

    @property
    def size(self) -> int:
        return len(self.targets)


def _solve(prob: _Problem, x0: np.ndarray, loss: str, f_scale: float) -> Any:
    lo = np.array([p.encode(p.bounds[0]) for p in prob.params])
    hi = np.array([p.encode(p.bounds[1]) for p in prob.params])
    x0 = np.clip(x0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    return least_squares(
        prob.residuals, x0, bounds=(lo, hi), loss=loss, f_scale=f_scale, jac="3-point", x_scale="jac",
        xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * (len(x0) + 1),
    )  # fmt: skip


def _covariance(
    J: np.ndarray, r: np.ndarray, weighted: bool = False
) -> tuple[np.ndarray, np.ndarray, list[tuple[int, ...]]]:
    """(covariance of the fitted parameters, bool array: identifiable, the parameters involved in
    each direction the data do not fix) from the Jacobian; with ``weighted`` the residuals are
    already divided by their standard errors (s² = 1)."""
    m, n = J.shape
    if m == 0 or n == 0:
        return np.zeros((n, n)), np.zeros(n, dtype=bool), [tuple(range(n))] if n else []
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    s2 = 1.0 if weighted else float(r @ r) / max(m - n, 1)
    ok = S > RANK_TOLERANCE * (S[0] if S.size and S[0] > 0 else 1.0)
    ident = np.ones(n, dtype=bool)
    free: list[tuple[int, ...]] = []
    for k in np.nonzero(~ok)[0]:
        involved = np.abs(Vt[k]) > 0.3
        ident &= ~involved
        free.append(tuple(int(i) for i in np.nonzero(involved)[0]))
    inv = np.where(ok, 1.0 / np.where(ok, S, 1.0) ** 2, 0.0)
    cov = (Vt.T * inv) @ Vt * s2
    return cov, ident, free


# ---------------------------------------------------------------------------------------------
def default_params(datasets: Sequence[Measurements]) -> tuple[str, ...]:
    """The parameters fitted by default: C_sigma and mu, a when Mz was measured; with data at
    several loads also their load laws."""
    channels = {c for d in datasets for c in d.channels}
    loads = {round(f) for d in datasets for f, _ in d.load_groups()}
    names = ["C_sigma", "mu"] + (["a"] if "Mz" in channels else [])
    if len(loads) >= 2:
        names += ["C_sigma_exponent", "mu_slope"] + (["a_exponent"] if "Mz" in channels else [])
    return tuple(names)


def _check_params(names: Sequence[str], n_loads: int, has: set[str]) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(n.strip() for n in names if n.strip()))
    if not names:
        raise ValueError(f"--params is empty; valid names: {', '.join(REGISTRY)}")
    for n in names:
        if n not in REGISTRY:
            raise ValueError(
                f"--params: {n!r} is not a fittable parameter; valid names: {', '.join(REGISTRY)}"
            )
    forms = [f for f in (("C_sigma",), ("k",), ("kx", "ky")) if any(x in names for x in f)]
    if len(forms) > 1:
        raise ValueError("--params: give one tread stiffness form: C_sigma, k, or kx and ky")
    for n in names:
        if REGISTRY[n].load_law and n_loads < 2:
            raise ValueError(
                f"--params: {n} is a load law; it needs data at two loads or more (the data have one)"
            )
    if "C_sigma_exponent" in names and ("k" in names or "kx" in names or "ky" in names):
        raise ValueError("--params: C_sigma_exponent needs the stiffness as C_sigma (not k, kx, ky)")
    if "kx" in names and "Fx" not in has:
        raise ValueError("--params: kx needs Fx data")
    if "ky" in names and not has & {"Fy", "Mz"}:
        raise ValueError("--params: ky needs Fy or Mz data")
    return names


def fit_brush(
    data: Measurements | Sequence[Measurements],
    base: Scenario | None = None,
    params: Sequence[str] | None = None,
    *,
    loss: str = "linear",
    weight: str = "uniform",
    f_scale: float = 0.05,
    Fz_ref: float | None = None,
    reference: MagicFormula | None = None,
    progress: Callable[[float, str], None] | None = None,
) -> FitResult:
    """Fit the brush parameters ``params`` (names of :data:`REGISTRY`; default
    :func:`default_params`) of ``base`` (default: the embedded default scenario) to ``data``.

    ``loss`` is the robust loss of :func:`scipy.optimize.least_squares` with ``f_scale`` (in
    fractions of the channel peaks); ``weight`` "uniform" weighs every point alike, "slope" fits
    the stiffness parameters to |α| <= 2° (and |κ| <= 0.02) first, then the others to all points.
    ``Fz_ref`` is the reference load of the load laws and of the fitted scenario (default: the
    middle load of the data); ``reference`` a Magic Formula to compare with (Kyα, Dy).
    """
    datasets = (data,) if isinstance(data, Measurements) else tuple(data)
    if not datasets or not all(isinstance(d, Measurements) for d in datasets):
        raise ValueError("fit_brush needs Measurements (one set or a sequence of them)")
    if loss not in LOSSES:
        raise ValueError(f"loss = {loss!r} is not valid; valid values: {', '.join(LOSSES)}")
    if weight not in WEIGHTS:
        raise ValueError(f"--weight {weight!r} is not valid; valid values: {', '.join(WEIGHTS)}")
    if not (isinstance(f_scale, (int, float)) and math.isfinite(f_scale) and f_scale > 0):
        raise ValueError(f"f_scale = {f_scale!r} is out of range; valid range: > 0")
    base = default_scenario() if base is None else base
    if not isinstance(base, Scenario):
        raise ValueError(f"base = {base!r} is not a Scenario")
    # a fresh scenario: the base's tyre (its [load] laws applied), slip and solver options
    base = Scenario(meta={}, tyre=base.tyre, slip=base.slip, solve=base.solve, tyre_spec=base.tyre_spec)
    groups = _groups(datasets, base)
    loads = sorted({g.Fz for g in groups})
    merged = [f for f in loads if not any(abs(f / x - 1) <= 0.03 for x in loads if x < f)]
    has = {c for d in datasets for c in d.channels}
    names = _check_params(params if params is not None else default_params(datasets), len(merged), has)
    if Fz_ref is None:
        Fz_ref = float(merged[(len(merged) - 1) // 2]) if len(merged) % 2 else float(np.median(merged))
    if not (math.isfinite(Fz_ref) and Fz_ref > 0):
        raise ValueError(f"Fz_ref = {Fz_ref!r} is out of range; valid range: > 0 N")
    laws = any(REGISTRY[n].load_law for n in names)
    if weight == "slope" and not any(n in STIFFNESS for n in names):
        raise ValueError("--weight slope needs a stiffness parameter among --params (C_sigma, k, kx, ky)")
    report = progress or (lambda f, m: None)
    base = base.with_tyre(Fz=Fz_ref)
    init: dict[str, float] = {}
    for n in sorted(names, key=lambda n: ("mu", "a").index(n) if n in ("mu", "a") else 2):
        lo, hi = REGISTRY[n].bounds
        v = _initial(n, groups, base, Fz_ref, init)
        init[n] = min(max(v, lo), hi) if math.isfinite(v) else 0.5 * (lo + hi)  # inside the bounds
    report(0.05, "fitting")
    warnings: list[str] = []
    stages: list[tuple[tuple[str, ...], str]]
    if weight == "slope":
        first = tuple(n for n in names if n in STIFFNESS)
        rest = tuple(n for n in names if n not in STIFFNESS)
        stages = [(first, "small")] + ([(rest, "all")] if rest else [])
        if not any(np.any(g.small) for g in groups):
            raise ValueError(
                f"--weight slope: no points with |alpha| <= {SLOPE_ALPHA_DEG:g} deg and |kappa| <= 0.02"
            )
    else:
        stages = [(names, "all")]
    values = dict(init)
    cov = np.zeros((len(names), len(names)))
    ident = np.ones(len(names), dtype=bool)
    nfev = 0
    free_sets: list[tuple[str, ...]] = []
    for i, (stage, mask) in enumerate(stages):
        fixed = {n: values[n] for n in names if n not in stage}
        cls = _SlopeProblem if mask == "small" else _Problem
        prob = cls(base, groups, stage, fixed, Fz_ref, laws, mask)
        x0 = np.array([REGISTRY[n].encode(values[n]) for n in stage])
        sol = _solve(prob, x0, "linear" if mask == "small" else loss, f_scale)
        nfev += int(sol.nfev)
        values.update(prob.values(sol.x))
        c, ok, free = _covariance(
            np.asarray(sol.jac), np.asarray(prob.residuals(sol.x)), weighted=mask == "small"
        )
        free_sets += [tuple(stage[i] for i in f) for f in free if f]
        pos = [names.index(n) for n in stage]
        cov[np.ix_(pos, pos)] = c
        ident[pos] = ok
        report(0.1 + 0.8 * (i + 1) / len(stages), f"stage {i + 1} of {len(stages)}: {', '.join(stage)}")
        if not sol.success:
            warnings.append(f"the least-squares solver stopped: {sol.message}")
    if weight == "slope":
        warnings.append(
            f"weight 'slope': {', '.join(stages[0][0])} fitted to the slope at 0 of the points with "
            f"|alpha| <= {SLOPE_ALPHA_DEG:g} deg and |kappa| <= 0.02 first, the others to all points"
        )
    final = _Problem(base, groups, names, {}, Fz_ref, laws)
    theta = np.array([REGISTRY[n].encode(values[n]) for n in names])
    got = final.residuals(theta, with_model=True)
    if got is None:
        raise ValueError("the fitted parameters give no valid brush tyre at every load of the data")
    _, models, scn = got
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    ci: dict[str, tuple[float, float] | None] = {}
    for j, n in enumerate(names):
        p = REGISTRY[n]
        if not ident[j] or not math.isfinite(sd[j]):
            ci[n] = None
            continue
        t = p.encode(values[n])
        lo, hi = p.decode(t - Z95 * sd[j]), p.decode(t + Z95 * sd[j])
        ci[n] = (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    for f in dict.fromkeys(free_sets):
        if len(f) == 1:
            n = f[0]
            hint = " (e.g. a from Fy(alpha) alone: add Mz data)" if n in ("a", "a_exponent", "b") else ""
            warnings.append(
                f"{n} is not identifiable from these data: it does not affect them{hint}; "
                "its value is the starting guess"
            )
        else:
            warnings.append(
                f"{', '.join(f)} are not identifiable one by one from these data: a combination of them is "
                "free (fix one of them or add data); no intervals for them"
            )
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if ident[i] and ident[j] and abs(corr[i, j]) > CORRELATION_WARNING:
                warnings.append(
                    f"{names[i]} and {names[j]} are strongly correlated (r = {corr[i, j]:+.3f}): "
                    "not separately identifiable from these data"
                )
    residuals = _channel_residuals(groups, models)
    comparison, favours = _compare(scn, merged, reference, "Fy" if has & {"Fy", "Mz"} else "Fx")
    meta = {"title": f"brush tyre fitted to {datasets[0].source}"[:200],
            "description": f"patchviz fit of {', '.join(names)} ({loss} loss, {weight} weight) to "
                           f"{sum(d.n_points for d in datasets)} points; reference load {Fz_ref:g} N",
            "note": "; ".join(f"{c} RMS {r.rms:.4g} {r.unit} ({r.rms_percent:.2f} % of peak)"
                              for c, r in residuals.items())}  # fmt: skip
    scn = scn.with_meta(**meta)
    report(1.0, "done")
    return FitResult(
        names=names, values={n: float(values[n]) for n in names}, ci95=ci,
        units={n: REGISTRY[n].unit for n in names}, correlation=corr, residuals=residuals,
        n_points=sum(d.n_points for d in datasets), scenario=scn, warnings=tuple(warnings),
        comparison=comparison, favours=favours, loss=loss, weight=weight, nfev=nfev, Fz_ref=float(Fz_ref),
    )  # fmt: skip


def _channel_residuals(
    groups: list[_Group], models: list[dict[str, np.ndarray]]
) -> dict[str, ChannelResidual]:
    out = {}
    for c in CHANNELS:
        diffs = [
            np.asarray(m[c], dtype=float) - g.targets[c] for g, m in zip(groups, models) if c in g.targets
        ]
        if not diffs:
            continue
        d = np.concatenate(diffs)
        peak = max(float(np.max(np.abs(g.targets[c]))) for g in groups if c in g.targets)
        out[c] = ChannelResidual(c, _UNITS[c], float(np.sqrt(np.mean(d**2))), float(np.max(np.abs(d))),
                                 max(peak, 1e-9), int(d.size))  # fmt: skip
    return out


def _compare(
    scn: Scenario, loads: list[float], mf: MagicFormula | None, channel: str = "Fy"
) -> tuple[tuple[LoadComparison, ...], str]:
    """Per load: the brush tyre's slip stiffness and μFz beside the MF's: Kyα and Dy for lateral
    data (``channel`` "Fy"), Kxκ and Dx for longitudinal data only ("Fx")."""
    lateral = channel != "Fx"
    rows = []
    for fz in loads:
        t = scn.with_tyre(Fz=fz).tyre
        k = d = None
        if mf is not None:
            ch = mf.book_characteristics(fz)
            if lateral:
                k, d = float(ch["Kya"]), float(ch["Dy"])
            elif "Kx" in ch:
                k, d = float(ch["Kx"]), float(ch["Dx"])
        C = float(t.C_sigma_y if lateral else t.C_sigma_x)
        rows.append(LoadComparison(float(fz), C, float(t.mu * fz), k, d, "Fy" if lateral else "Fx"))
    if mf is None or rows[0].Kya is None:
        return tuple(rows), ""
    ks, ds = ("Kya", "Dy") if lateral else ("Kx", "Dx")
    slope = max(abs(r.C_sigma / r.Kya - 1.0) for r in rows)
    peak = max(abs(r.mu_Fz / r.Dy - 1.0) for r in rows)
    small = "|alpha| <= 2 deg" if lateral else "|kappa| <= 0.02"
    if slope <= peak:
        text = (f"the fit favours the slope: C_sigma within {100 * slope:.1f} % of the MF's {ks}, "
                f"mu Fz within {100 * peak:.1f} % of its {ds}")  # fmt: skip
    else:
        text = (f"the fit favours the peak: mu Fz within {100 * peak:.1f} % of the MF's {ds}, C_sigma "
                f"{100 * slope:.1f} % from its {ks} (a brush curve cannot match both the MF's slope and "
                f"shape; --weight slope fits {small} first)")  # fmt: skip
    return tuple(rows), text


def synthetic_data(
    scenario: Scenario,
    alpha_deg: Any,
    loads: Sequence[float] | None = None,
    channels: tuple[str, ...] = ("Fy", "Mz"),
    noise: float = 0.0,
    seed: int = 0,
) -> Measurements:
    """Brush-model measurements of ``scenario`` (book axes) over the slip angles ``alpha_deg``
    (κ = 0) at ``loads`` (default the scenario's Fz; a [load] section is followed), with Gaussian
    noise of ``noise`` times each channel's peak."""
    rng = np.random.default_rng(seed)
    a = np.deg2rad(np.asarray(alpha_deg, dtype=float))
    loads = [scenario.tyre.Fz] if loads is None else list(loads)
    rows: dict[str, list[np.ndarray]] = {c: [] for c in ("alpha", "Fz", *channels)}
    for fz in loads:
        r = api.sweep(scenario.with_tyre(Fz=fz), alpha=a)
        rows["alpha"].append(a)
        rows["Fz"].append(np.full_like(a, fz))
        for c in channels:
            rows[c].append(np.asarray(getattr(r, c), dtype=float))
    al, fzs = np.concatenate(rows["alpha"]), np.concatenate(rows["Fz"])
    out = {c: np.concatenate(rows[c]) for c in channels}
    for c in channels:
        if noise > 0:
            out[c] = out[c] + rng.normal(0.0, noise * float(np.max(np.abs(out[c]))), out[c].size)
    zero = np.zeros_like(al)
    return Measurements("synthetic", "book", zero, al, zero, fzs, **out)


def brush_residuals(
    scenario: Scenario, data: Measurements | Sequence[Measurements]
) -> tuple[dict[str, ChannelResidual], list[dict[str, np.ndarray]]]:
    """The residuals of ``scenario``'s brush tyre against ``data`` (each load group solved at its
    mean load, a [load] section followed): per channel, and the model values at the points of
    each dataset (dicts of Fx, Fy, Mz arrays in the datasets' point order)."""
    datasets = (data,) if isinstance(data, Measurements) else tuple(data)
    base = Scenario(meta={}, tyre=scenario.tyre, slip=scenario.slip, solve=scenario.solve, load=scenario.load)
    groups = _groups(datasets, base)
    models: list[dict[str, np.ndarray]] = []
    for g in groups:
        Fx, Fy, Mz = api.brush_model(base.with_tyre(Fz=g.Fz))(g.sx, g.sy, g.pg, np.zeros_like(g.sx))
        models.append({"Fx": np.asarray(Fx, dtype=float), "Fy": np.asarray(Fy, dtype=float),
                       "Mz": np.asarray(Mz, dtype=float)})  # fmt: skip
    per_point: list[dict[str, np.ndarray]] = []
    k = 0
    for d in datasets:
        out = {c: np.zeros(d.n_points) for c in CHANNELS}
        for _, idx in d.load_groups():
            for c in CHANNELS:
                out[c][idx] = models[k][c]
            k += 1
        per_point.append(out)
    return _channel_residuals(groups, models), per_point
