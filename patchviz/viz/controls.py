"""The explorer's controls, each declared once (no viser here).

A :class:`Control` names its label and unit, its kind and range, the tab and folder it sits in,
the scenario key it edits, when it is visible, and two pure functions: ``get`` reads its value
from an :class:`ExplorerState`, ``set`` returns the state with the control's new value applied.
From :data:`CONTROLS` the explorer builds its GUI (:mod:`patchviz.app.gui`), reads every control
back from the state after a preset, a reset or a switch of definition, and applies one browser
event as one typed replace of the section it edits (:meth:`~patchviz.scenario.Scenario.replace`:
only that section is validated again). The input guard takes the ranges from the widgets built
here, so the table is also the one statement of what a browser may send.

The state holds, beside the scenario and the display options, the few things a control shows
that a scenario does not determine: the camber ratio χγ = ϕγ/ϕ (1.8) kept while the classic
theory's single spin slider moves (through ϕ = 0, too), the last finite μ while μ = ∞ is ticked,
whether the tread stiffness is entered as Cσ or k when it is anisotropic, and the carcass
stiffnesses while the carcass is rigid.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from ..core.params import area_factor
from ..scenario import _SLIP_GROUPS, Scenario, SolveOptions, slip_in_definition
from .scene import DisplayOptions
from .viewplan import default_time_axis

DEFINITION_LABELS = {
    "theoretical": "theoretical (σ, ϕ)",
    "practical": "practical (κx, α, ϕ)",
    "geometrical": "geometrical (κx, α, γ, ϕψ)",
}
THEORY_LABELS = {"classic": "classic", "exact": "exact (Ch. 5)"}
METHOD_LABELS = {"auto": "auto", "closed_form": "closed form", "numerical": "numerical"}
QUANTITY_LABELS = {"qt": "|qt| total shear stress", "qx": "qx longitudinal", "qy": "qy lateral"}
STIFFNESS_LABELS = ("Cσ (N)", "k (N/m³)")
SHAPES = ("rectangular", "elliptical")
GAMMA_MAX_DEG = 75.0  # range of the camber slider (deg)
DEFAULT_CARCASS = (6.0e5, 2.4e5)  # C′x, C′y shown while the carcass is rigid (N/m)


@dataclass(frozen=True)
class ExplorerState:
    """What one browser tab shows: the scenario, the display options and the control-only
    values (see the module docstring)."""

    scenario: Scenario
    display: DisplayOptions = DisplayOptions()
    chi_gamma: float = 0.0  # camber ratio ϕγ/ϕ (1.8) of the classic spin slider
    mu_finite: float = 1.0  # the μ slider's value while μ = ∞
    stiffness_as_C: bool = True  # an anisotropic tread entered as Cσ (True) or k (False)
    carcass: tuple[float, float] = DEFAULT_CARCASS  # C′x, C′y (N/m) while the carcass is rigid
    presenter: bool = False  # presenter mode: larger text and lines, only PRESENTER_KEYS shown

    @classmethod
    def of(cls, scn: Scenario, display: DisplayOptions | None = None, like: ExplorerState | None = None):
        """The state of ``scn``; the control-only values follow the scenario where it
        determines them and are kept from ``like`` otherwise."""
        base = like if like is not None else cls(scn)
        s, t = scn.slip, scn.tyre
        chi = s.phi_gamma / s.phi if s.phi != 0.0 else (0.0 if s.phi_gamma == 0.0 else base.chi_gamma)
        spec = scn.tyre_spec or {}
        as_c = True if "C_sigma" in spec else False if "k" in spec else base.stiffness_as_C
        return cls(
            scenario=scn,
            display=display if display is not None else base.display,
            chi_gamma=float(chi),
            mu_finite=float(t.mu) if math.isfinite(t.mu) else base.mu_finite,
            stiffness_as_C=as_c,
            carcass=(float(t.Cx), float(t.Cy)) if not t.rigid_carcass else base.carcass,
            presenter=base.presenter,
        )

    # ---------------------------------------------------------------- derived
    @property
    def definition(self) -> str:
        return self.scenario.slip.definition

    @property
    def exact(self) -> bool:
        return self.scenario.solve.theory == "exact"

    def with_scenario(self, scn: Scenario) -> ExplorerState:
        return ExplorerState.of(scn, self.display, like=self)


@dataclass(frozen=True)
class Control:
    """One control of the explorer (see the module docstring).

    ``kind``: "slider", "number", "checkbox" or "dropdown"; ``options`` the dropdown's labels;
    ``target`` the scenario (or display) key it edits, as in a scenario file; ``interactive``:
    while it moves the explorer renders coarse frames; ``resync``: after it changes, every
    control is read back from the state (its change may alter others)."""

    key: str
    name: str
    unit: str
    kind: str
    tab: str
    folder: str | None
    target: str
    get: Callable[[ExplorerState], Any]
    set: Callable[[ExplorerState, Any], ExplorerState]
    initial: Any = None
    min: float | None = None
    max: float | None = None
    step: float | None = None
    options: tuple[str, ...] = ()
    visible: Callable[[ExplorerState], bool] | None = None
    disabled: Callable[[ExplorerState], bool] | None = None
    interactive: bool = False
    resync: bool = False

    @property
    def label(self) -> str:
        """The label shown: the name and the unit in brackets ("σy lateral (-)")."""
        return f"{self.name} ({self.unit})" if self.unit else self.name

    def clamp(self, value: Any) -> Any:
        """``value`` within the control's range (an integer for an integer slider)."""
        if self.kind not in ("slider", "number") or self.min is None or self.max is None:
            return value
        v = min(max(float(value), self.min), self.max)
        return int(round(v)) if isinstance(self.initial, int) and not isinstance(self.initial, bool) else v


# ---------------------------------------------------------------------------------------------
# slip
def _slip_table(st: ExplorerState) -> dict[str, Any]:
    return dict(st.scenario.slip.to_dict())


def _with_slip(st: ExplorerState, table: dict[str, Any], **kw: Any) -> ExplorerState:
    return replace(st, scenario=st.scenario.replace(slip=table), **kw)


def _drop_alternatives(table: dict[str, Any], key: str) -> None:
    for group in _SLIP_GROUPS:
        if key in group:
            for k in group:
                if k != key:
                    table.pop(k, None)


def _set_translational(key: str) -> Callable[[ExplorerState, Any], ExplorerState]:
    def set_(st: ExplorerState, v: Any) -> ExplorerState:
        t = _slip_table(st)
        _drop_alternatives(t, key)
        t[key] = float(v)
        return _with_slip(st, t)

    return set_


def _get_slip(key: str) -> Callable[[ExplorerState], float]:
    """The slider value of a slip key: the user's value, else its equivalent (1.9)-(1.12)."""

    def get(st: ExplorerState) -> float:
        s = st.scenario.slip
        vals = s.values
        if key in vals:
            return float(vals[key])
        if key == "alpha_deg" and "alpha" in vals:
            return math.degrees(vals["alpha"])
        if key == "alpha_deg" and "kappa_y" in vals:
            return math.degrees(math.atan(vals["kappa_y"]))
        if key == "gamma_deg" and "gamma" in vals:
            return math.degrees(vals["gamma"])
        th = {"sigma_x": s.sigma_x, "sigma_y": s.sigma_y, "phi": s.phi, "phi_gamma": s.phi_gamma,
              "phi_psi": s.phi_psi}  # fmt: skip
        if key in th:
            return float(th[key])
        if s.definition == "geometrical":
            return 0.0
        g = slip_in_definition(s, "geometrical", st.scenario.tyre, GAMMA_MAX_DEG)
        conv = {"kappa_x": g["kappa_x"], "alpha_deg": math.degrees(g["alpha"]),
                "gamma_deg": math.degrees(g["gamma"]), "phi_psi": g["phi_psi"]}  # fmt: skip
        return float(conv.get(key, 0.0))

    return get


def _set_total_spin(st: ExplorerState, v: Any) -> ExplorerState:
    """The classic theory's ϕ slider: the total spin (1.7), split with the kept χγ (1.8)."""
    t = _slip_table(st)
    for k in ("phi", "phi_gamma", "phi_psi"):
        t.pop(k, None)
    phi = float(v)
    if st.chi_gamma == 0.0:
        t["phi"] = phi
    else:
        t["phi_gamma"], t["phi_psi"] = st.chi_gamma * phi, (1.0 - st.chi_gamma) * phi
    return _with_slip(st, t)


def _set_spin_part(key: str) -> Callable[[ExplorerState, Any], ExplorerState]:
    """ϕγ or ϕψ (1.7): the other part keeps its resolved value."""

    def set_(st: ExplorerState, v: Any) -> ExplorerState:
        s = st.scenario.slip
        t = _slip_table(st)
        t.pop("phi", None)
        if s.definition != "geometrical":
            t["phi_gamma"], t["phi_psi"] = s.phi_gamma, s.phi_psi
        t[key] = float(v)
        new = _with_slip(st, t)
        sl = new.scenario.slip
        chi = sl.phi_gamma / sl.phi if sl.phi != 0.0 else st.chi_gamma
        return replace(new, chi_gamma=float(chi))

    return set_


def _set_definition(st: ExplorerState, label: Any) -> ExplorerState:
    d = _from_label(DEFINITION_LABELS, label, "slip definition")
    s = st.scenario.slip
    if d == s.definition:
        return st
    table = slip_in_definition(s, d, st.scenario.tyre, GAMMA_MAX_DEG)
    if d != "theoretical":  # the explorer's sliders take α and γ in degrees
        if "kappa_y" in table:
            table["alpha_deg"] = math.degrees(math.atan(table.pop("kappa_y")))
        if "alpha" in table:
            table["alpha_deg"] = math.degrees(table.pop("alpha"))
        if "gamma" in table:
            table["gamma_deg"] = math.degrees(table.pop("gamma"))
    return _with_slip(st, {"definition": d, **table})


def _set_theory(st: ExplorerState, label: Any) -> ExplorerState:
    theory = _from_label(THEORY_LABELS, label, "theory")
    scn = st.scenario
    solve = replace(scn.solve, theory=theory)
    s = scn.slip
    if s.definition == "geometrical":
        return replace(st, scenario=scn.replace(solve=solve))
    t = _slip_table(st)  # the spins stay what they are: ϕ alone, or ϕγ and ϕψ
    for k in ("phi", "phi_gamma", "phi_psi"):
        t.pop(k, None)
    t.update({"phi": s.phi} if s.phi_gamma == 0.0 else {"phi_gamma": s.phi_gamma, "phi_psi": s.phi_psi})
    return replace(st, scenario=scn.replace(solve=solve, slip=t))


# ---------------------------------------------------------------------------------------------
# tyre
def _tyre_table(st: ExplorerState) -> dict[str, Any]:
    return dict(st.scenario.tyre_spec or {})


def _with_tyre(st: ExplorerState, table: dict[str, Any]) -> ExplorerState:
    return st.with_scenario(st.scenario.replace(tyre=table))


def _set_tyre(key: str, cast: Callable[[Any], Any] = float) -> Callable[[ExplorerState, Any], ExplorerState]:
    def set_(st: ExplorerState, v: Any) -> ExplorerState:
        t = _tyre_table(st)
        t[key] = cast(v)
        return _with_tyre(st, t)

    return set_


def _set_mu(st: ExplorerState, v: Any) -> ExplorerState:
    if not math.isfinite(st.scenario.tyre.mu):  # μ = ∞ ticked: the slider only keeps its value
        return replace(st, mu_finite=float(v))
    return _set_tyre("mu")(st, v)


def _set_mu_inf(st: ExplorerState, v: Any) -> ExplorerState:
    t = _tyre_table(st)
    t["mu"] = math.inf if bool(v) else st.mu_finite
    return _with_tyre(st, t)


def _set_stiffness(st: ExplorerState, *, C: float | None = None, k: float | None = None,
                   ratio: float | None = None, as_C: bool | None = None) -> ExplorerState:  # fmt: skip
    """The tread stiffness from Cσ or k and the anisotropy ky/kx: one k (or Cσ) when isotropic,
    else kx and ky (Cσ = kx·(area factor)·a²b, (3.16), (3.28))."""
    tp = st.scenario.tyre
    as_C = st.stiffness_as_C if as_C is None else as_C
    r = tp.ky / tp.kx if ratio is None else float(ratio)
    t = _tyre_table(st)
    for key in ("k", "kx", "ky", "C_sigma"):
        t.pop(key, None)
    if C is not None:
        kx = float(C) / (area_factor(tp.shape, tp.thin) * tp.a * tp.a * tp.b)
    elif k is not None:
        kx = float(k)
    else:
        kx = tp.kx
    if abs(r - 1.0) < 1e-12:
        if as_C:
            t["C_sigma"] = float(C) if C is not None else kx * area_factor(tp.shape, tp.thin) * tp.a**2 * tp.b
        else:
            t["k"] = kx
    else:
        t["kx"], t["ky"] = kx, kx * r
    return replace(_with_tyre(st, t), stiffness_as_C=as_C)


def _set_compliant(st: ExplorerState, v: Any) -> ExplorerState:
    t = _tyre_table(st)
    if bool(v):
        t["Cx"], t["Cy"] = st.carcass
    else:
        t.pop("Cx", None)
        t.pop("Cy", None)
    return _with_tyre(st, t)


def _set_carcass(i: int) -> Callable[[ExplorerState, Any], ExplorerState]:
    def set_(st: ExplorerState, v: Any) -> ExplorerState:
        c = list(st.carcass)
        c[i] = float(v)
        if st.scenario.tyre.rigid_carcass:
            return replace(st, carcass=(c[0], c[1]))
        t = _tyre_table(st)
        t["Cx"], t["Cy"] = c
        return _with_tyre(st, t)

    return set_


# ---------------------------------------------------------------------------------------------
# solver and display
def _from_label(labels: dict[str, str], label: Any, what: str) -> str:
    for k, v in labels.items():
        if v == label:
            return k
    raise ValueError(f"{what} = {label!r} is not an option; valid: {', '.join(labels.values())}")


def _set_solve(**kw: Callable[[ExplorerState, Any], Any]) -> Callable[[ExplorerState, Any], ExplorerState]:
    (key, fn), = kw.items()  # fmt: skip

    def set_(st: ExplorerState, v: Any) -> ExplorerState:
        o = st.scenario.solve
        solve = SolveOptions(**{**{"theory": o.theory, "method": o.method, "grid": o.grid}, key: fn(st, v)})
        return replace(st, scenario=st.scenario.replace(solve=solve))

    return set_


def _set_display(key: str, cast: Callable[[Any], Any]) -> Callable[[ExplorerState, Any], ExplorerState]:
    def set_(st: ExplorerState, v: Any) -> ExplorerState:
        return replace(st, display=replace(st.display, **{key: cast(v)}))

    return set_


def _display_checkbox(key: str, name: str, initial: bool) -> Control:
    return Control(
        key, name, "", "checkbox", "Display", None, f"display.{key}",
        lambda st: getattr(st.display, key), _set_display(key, bool), initial,
    )  # fmt: skip


def _coulomb(st: ExplorerState) -> bool:
    """True while friction is Coulomb's law, given by the μ slider (the book's law)."""
    return st.scenario.tyre.friction.SPEC.name == "coulomb"


def _by_load(key: str) -> Callable[[ExplorerState], bool]:
    """True while a [load] law sets tyre.<key> from Fz (the control then shows, not edits)."""

    def dis(st: ExplorerState) -> bool:
        law = getattr(st.scenario, "load", None)
        return law is not None and getattr(law, key, None) is not None

    return dis


def _d(st: ExplorerState) -> str:
    return st.scenario.slip.definition


def _build() -> tuple[Control, ...]:
    E, T, D = "Explore", "Tyre", "Display"
    slip, fl, cc = "Slip", "Friction and load", "Carcass (transients)"
    tp = lambda st: st.scenario.tyre  # noqa: E731
    ctl: list[Control] = [
        Control("theory", "Theory", "", "dropdown", E, None, "solve.theory",
                lambda st: THEORY_LABELS[st.scenario.solve.theory], _set_theory,
                options=tuple(THEORY_LABELS.values()), initial=THEORY_LABELS["classic"], resync=True),
        Control("definition", "Slip definition", "", "dropdown", E, slip, "slip.definition",
                lambda st: DEFINITION_LABELS[_d(st)], _set_definition,
                options=tuple(DEFINITION_LABELS.values()), initial=DEFINITION_LABELS["theoretical"],
                resync=True),
        Control("sigma_x", "σx longitudinal", "-", "slider", E, slip, "slip.sigma_x",
                _get_slip("sigma_x"), _set_translational("sigma_x"), 0.0, -0.9, 0.9, 0.005,
                visible=lambda st: _d(st) == "theoretical", interactive=True),
        Control("sigma_y", "σy lateral", "-", "slider", E, slip, "slip.sigma_y",
                _get_slip("sigma_y"), _set_translational("sigma_y"), 0.0, -0.9, 0.9, 0.005,
                visible=lambda st: _d(st) == "theoretical", interactive=True),
        Control("kappa_x", "κx longitudinal", "-", "slider", E, slip, "slip.kappa_x",
                _get_slip("kappa_x"), _set_translational("kappa_x"), 0.0, -0.9, 0.9, 0.005,
                visible=lambda st: _d(st) != "theoretical", interactive=True),
        Control("alpha_deg", "α slip angle", "deg", "slider", E, slip, "slip.alpha_deg",
                _get_slip("alpha_deg"), _set_translational("alpha_deg"), 0.0, -45.0, 45.0, 0.1,
                visible=lambda st: _d(st) != "theoretical", interactive=True),
        Control("phi", "ϕ spin", "1/m", "slider", E, slip, "slip.phi",
                _get_slip("phi"), _set_total_spin, 0.0, -40.0, 40.0, 0.1,
                visible=lambda st: _d(st) != "geometrical" and not st.exact, interactive=True),
        Control("phi_gamma", "ϕγ camber spin", "1/m", "slider", E, slip, "slip.phi_gamma",
                _get_slip("phi_gamma"), _set_spin_part("phi_gamma"), 0.0, -40.0, 40.0, 0.01,
                visible=lambda st: _d(st) != "geometrical" and st.exact, interactive=True),
        Control("gamma_deg", "γ camber", "deg", "slider", E, slip, "slip.gamma_deg",
                _get_slip("gamma_deg"), _set_translational("gamma_deg"), 0.0, -GAMMA_MAX_DEG,
                GAMMA_MAX_DEG, 0.5, visible=lambda st: _d(st) == "geometrical", interactive=True),
        Control("phi_psi", "ϕψ turn spin", "1/m", "slider", E, slip, "slip.phi_psi",
                _get_slip("phi_psi"), _set_spin_part("phi_psi"), 0.0, -40.0, 40.0, 0.01,
                visible=lambda st: _d(st) == "geometrical" or st.exact, interactive=True),
        Control("mu", "μ friction", "-", "slider", E, fl, "tyre.mu",
                lambda st: tp(st).mu if math.isfinite(tp(st).mu) else st.mu_finite, _set_mu,
                1.0, 0.1, 2.0, 0.01, interactive=True, visible=_coulomb,
                disabled=lambda st: not math.isfinite(tp(st).mu) or _by_load("mu")(st)),
        Control("mu_inf", "μ = ∞ (vanishing sliding)", "", "checkbox", E, fl, "tyre.mu",
                lambda st: not math.isfinite(tp(st).mu), _set_mu_inf, False, resync=True, visible=_coulomb),
        Control("Fz", "Fz load", "N", "slider", E, fl, "tyre.Fz",
                lambda st: tp(st).Fz, _set_tyre("Fz"), 3000.0, 500.0, 10000.0, 50.0, interactive=True),
        # Tyre tab
        Control("shape", "Shape", "", "dropdown", T, "Contact patch", "tyre.shape",
                lambda st: tp(st).shape, _set_tyre("shape", str), options=SHAPES, initial=SHAPES[0],
                resync=True),
        Control("thin", "Thin tyre (line model, Sect. 3.4)", "", "checkbox", T, "Contact patch",
                "tyre.thin", lambda st: tp(st).thin, _set_tyre("thin", bool), False, resync=True),
        Control("a", "a half-length", "m", "slider", T, "Contact patch", "tyre.a",
                lambda st: tp(st).a, _set_tyre("a"), 0.075, 0.02, 0.2, 0.001, interactive=True,
                disabled=_by_load("a")),
        Control("b", "b half-width", "m", "slider", T, "Contact patch", "tyre.b",
                lambda st: tp(st).b, _set_tyre("b"), 0.05, 0.01, 0.2, 0.001, interactive=True),
        Control("stiff_mode", "Stiffness given as", "", "dropdown", T, "Tread", "tyre.C_sigma | tyre.k",
                lambda st: STIFFNESS_LABELS[0 if st.stiffness_as_C else 1],
                lambda st, v: _set_stiffness(st, as_C=v == STIFFNESS_LABELS[0]),
                options=STIFFNESS_LABELS, initial=STIFFNESS_LABELS[0], resync=True),
        Control("C_sigma", "Cσ slip stiffness", "N", "number", T, "Tread", "tyre.C_sigma",
                lambda st: float(tp(st).C_sigma_x), lambda st, v: _set_stiffness(st, C=float(v)),
                3.0e4, 1.0e2, 1.0e7, 100.0, visible=lambda st: st.stiffness_as_C,
                disabled=_by_load("C_sigma")),
        Control("k", "k tread stiffness", "N/m³", "number", T, "Tread", "tyre.k",
                lambda st: float(tp(st).kx), lambda st, v: _set_stiffness(st, k=float(v)),
                2.67e7, 1.0e4, 1.0e11, 1.0e5, visible=lambda st: not st.stiffness_as_C,
                disabled=_by_load("C_sigma")),
        Control("aniso", "ky/kx anisotropy", "-", "slider", T, "Tread", "tyre.ky / tyre.kx",
                lambda st: tp(st).ky / tp(st).kx, lambda st, v: _set_stiffness(st, ratio=float(v)),
                1.0, 0.25, 4.0, 0.05, interactive=True),
        Control("compliant", "Compliant carcass", "", "checkbox", T, cc, "tyre.Cx, tyre.Cy",
                lambda st: not tp(st).rigid_carcass, _set_compliant, False, resync=True),
        Control("Cx", "C′x longitudinal", "N/m", "number", T, cc, "tyre.Cx",
                lambda st: float(tp(st).Cx) if not tp(st).rigid_carcass else st.carcass[0], _set_carcass(0),
                DEFAULT_CARCASS[0], 1.0e3, 1.0e8, 1.0e4, visible=lambda st: not tp(st).rigid_carcass),
        Control("Cy", "C′y lateral", "N/m", "number", T, cc, "tyre.Cy",
                lambda st: float(tp(st).Cy) if not tp(st).rigid_carcass else st.carcass[1], _set_carcass(1),
                DEFAULT_CARCASS[1], 1.0e3, 1.0e8, 1.0e4, visible=lambda st: not tp(st).rigid_carcass),
        Control("Rr", "Rr rolling radius", "m", "number", T, "Wheel (camber)", "tyre.Rr",
                lambda st: float(tp(st).Rr), _set_tyre("Rr"), 0.3, 0.05, 2.0, 0.01),
        Control("eps_gamma", "εγ camber reduction", "-", "slider", T, "Wheel (camber)", "tyre.eps_gamma",
                lambda st: tp(st).eps_gamma, _set_tyre("eps_gamma"), 0.0, 0.0, 0.95, 0.01, interactive=True),
        Control("method", "Method", "", "dropdown", T, "Solver", "solve.method",
                lambda st: METHOD_LABELS[st.scenario.solve.method],
                _set_solve(method=lambda st, v: _from_label(METHOD_LABELS, v, "method")),
                options=tuple(METHOD_LABELS.values()), initial="auto"),
        Control("n_xi", "grid n_ξ (cells per row)", "", "slider", T, "Solver", "solve.grid[0]",
                lambda st: st.scenario.solve.grid[0],
                _set_solve(grid=lambda st, v: (int(v), st.scenario.solve.grid[1])), 100, 10, 400, 10,
                interactive=True),
        Control("n_eta", "grid n_η (rows)", "", "slider", T, "Solver", "solve.grid[1]",
                lambda st: st.scenario.solve.grid[1],
                _set_solve(grid=lambda st, v: (st.scenario.solve.grid[0], int(v))), 40, 2, 160, 2,
                interactive=True),
        # Display tab
        Control("quantity", "Surface", "", "dropdown", D, None, "display.quantity",
                lambda st: QUANTITY_LABELS[st.display.quantity],
                _set_display("quantity", lambda v: _from_label(QUANTITY_LABELS, v, "surface")),
                options=tuple(QUANTITY_LABELS.values()), initial=QUANTITY_LABELS["qt"]),
    ]  # fmt: skip
    for key, name, initial in (
        ("show_bound", "Friction bound μqz", True),
        ("show_pressure", "Pressure qz", False),
        ("show_bristles", "Bristles (root → tip)", True),
    ):
        ctl.append(_display_checkbox(key, name, initial))
    ctl.append(Control(
        "magnification", "Bristle magnification (0 = auto)", "", "slider", D, None,
        "display.bristle_magnification",
        lambda st: st.display.bristle_magnification or 0.0,
        _set_display("bristle_magnification", lambda v: None if float(v) <= 0.0 else float(v)),
        0.0, 0.0, 500.0, 1.0, interactive=True,
    ))  # fmt: skip
    for key, name in (
        ("show_edges", "Edges"),
        ("show_vectors", "Force Ft and moment Mz"),
        ("show_trajectories", "Trajectories and Cγ (exact theory)"),
        ("show_domains", "Domains P1, P2, P3 (exact theory)"),
        ("show_wheel", "Wheel outline (tilted by γ, turned by α)"),
    ):
        ctl.append(_display_checkbox(key, name, True))
    ctl.append(Control(
        "presenter", "Presenter mode (projector: larger text and lines, fewer controls)", "", "checkbox",
        D, None, "display.line_scale", lambda st: st.presenter, lambda st, v: _set_presenter(st, v), False,
        resync=True,
    ))  # fmt: skip
    ctl.append(Control(
        "opacity", "Surface opacity", "", "slider", D, None, "display.surface_opacity",
        lambda st: st.display.surface_opacity, _set_display("surface_opacity", float), 1.0, 0.2, 1.0, 0.05,
        interactive=True,
    ))  # fmt: skip
    # Transient tab (its timeline folder): the axis of the timeline and of the transient plots
    ctl.append(Control(
        "time_axis", "Timeline and plots against", "", "dropdown", "Transient", None, "display.time_axis",
        lambda st: TIME_AXIS_LABELS[time_axis_of(st)],
        _set_display("time_axis", lambda v: _from_label(TIME_AXIS_LABELS, v, "timeline axis")),
        options=tuple(TIME_AXIS_LABELS.values()), initial=TIME_AXIS_LABELS["s_bar"],
    ))  # fmt: skip
    return tuple(ctl)


TIME_AXIS_LABELS = {"s_bar": "s̄ = s/2a (-)", "s": "distance s (m)", "t": "time t = s/Vr"}


def time_axis_of(st: ExplorerState) -> str:
    """The time axis the state shows: the one chosen, else the scenario's own (t for a
    transient in time, else s̄; :func:`~patchviz.viz.viewplan.default_time_axis`)."""
    return st.display.time_axis or default_time_axis(st.scenario)


CONTROLS: tuple[Control, ...] = _build()


# ---------------------------------------------------------------------------------------------
# the pressure and friction laws: controls generated from their declarative specs
LAW_FOLDER = "Laws (beyond the book)"
LAW_LABELS = {"pressure": "Pressure law", "friction": "Friction law"}
DEFAULT_LAW = {"pressure": "parabolic", "friction": "coulomb"}
VR_RANGE = (0.5, 60.0)  # m/s, the rolling speed slider


def _law(st: ExplorerState, family: str) -> Any:
    t = st.scenario.tyre
    return t.pressure if family == "pressure" else t.friction


def _law_name(st: ExplorerState, family: str) -> str:
    return _law(st, family).SPEC.name


def _set_law(st: ExplorerState, family: str, name: Any) -> ExplorerState:
    """Choose a law by name: its parameters start at their defaults (the book's law is the
    scenario's shorthand: no [tyre.pressure] table; tyre.mu for Coulomb)."""
    from ..core.laws.spec import law_class

    cls = law_class(family, name, f"tyre.{family}.law")
    if _law_name(st, family) == name:
        return st
    t = _tyre_table(st)
    params = {p.name: p.default for p in cls.SPEC.params}
    if family == "pressure":
        t.pop("pressure", None)
        if name != DEFAULT_LAW["pressure"]:
            t["pressure"] = {"law": name, **params}
    else:
        old = _law(st, "friction")
        mu = getattr(old, "mu", getattr(old, "mu_s", 1.0))
        t.pop("friction", None)
        t.pop("mu", None)
        if name == DEFAULT_LAW["friction"]:
            t["mu"] = mu
        else:
            if "mu_s" in params and math.isfinite(mu):
                params["mu_s"] = mu
                if "mu_k" in params:
                    params["mu_k"] = min(params["mu_k"], mu)
            t["friction"] = {"law": name, **params}
    return _with_tyre(st, t)


def _set_law_param(family: str, name: str, key: str) -> Callable[[ExplorerState, Any], ExplorerState]:
    def set_(st: ExplorerState, v: Any) -> ExplorerState:
        if _law_name(st, family) != name:
            return st  # a control of a law not chosen (hidden) changes nothing
        t = _tyre_table(st)
        table = dict(t.get(family) or {"law": name})
        table[key] = float(v)
        t[family] = table
        return _with_tyre(st, t)

    return set_


def _slider_range(p: Any) -> tuple[float, float]:
    """A finite slider range inside the parameter's valid range."""
    lo = p.lo if math.isfinite(p.lo) else -10.0 * max(abs(float(p.default)), 1.0)
    hi = p.hi if math.isfinite(p.hi) else max(10.0 * abs(float(p.default)), lo + 10.0)
    if p.lo_open:
        lo += p.step
    if p.hi_open:
        hi -= p.step
    return float(lo), float(hi)


def law_controls() -> tuple[Control, ...]:
    """The law selectors and one control per float parameter of every registered law (visible
    while its law is chosen), generated from the law specs (:mod:`patchviz.core.laws.spec`):
    a law registered later (e.g. by a test) gets its controls the next time a tab is built.
    Coulomb's μ is the μ slider of "Friction and load"; the rolling speed Vr (m/s) shows with
    a speed-dependent law."""
    from ..core.laws.spec import list_laws

    out: list[Control] = []
    for family, specs in list_laws().items():
        names = tuple(specs)
        out.append(Control(
            f"{family}_law", LAW_LABELS[family], "", "dropdown", "Tyre", LAW_FOLDER, f"tyre.{family}.law",
            lambda st, f=family: _law_name(st, f), lambda st, v, f=family: _set_law(st, f, v),
            options=names, initial=DEFAULT_LAW[family] if DEFAULT_LAW[family] in names else names[0],
            resync=True,
        ))  # fmt: skip
        for name, spec in specs.items():
            if family == "friction" and name == DEFAULT_LAW["friction"]:
                continue
            for p in spec.params:
                if p.kind != "float":
                    continue  # a file or a table: given in the scenario file
                lo, hi = _slider_range(p)
                out.append(Control(
                    f"{family}.{name}.{p.name}", f"{p.label} · {name.replace('_', ' ')}", p.unit or "-",
                    "slider", "Tyre", LAW_FOLDER, f"tyre.{family}.{p.name}",
                    lambda st, f=family, n=name, k=p.name, d=float(p.default): (
                        float(getattr(_law(st, f), k)) if _law_name(st, f) == n else d
                    ),
                    _set_law_param(family, name, p.name), float(p.default), lo, hi, float(p.step),
                    visible=lambda st, f=family, n=name: _law_name(st, f) == n, interactive=True,
                ))  # fmt: skip
    out.append(Control(
        "Vr", "Vr rolling speed", "m/s", "slider", "Explore", "Friction and load", "slip.Vr",
        lambda st: float(st.scenario.slip.rolling_speed),
        lambda st, v: _with_slip(st, {**_slip_table(st), "Vr": float(v)}),
        10.0, VR_RANGE[0], VR_RANGE[1], 0.5,
        visible=lambda st: "velocity" in _law_name(st, "friction") or st.scenario.slip.Vr is not None
        or st.display.time_axis == "t",
        interactive=True,
    ))  # fmt: skip
    return tuple(out)


def all_controls() -> tuple[Control, ...]:
    """:data:`CONTROLS` and the controls of the registered laws (:func:`law_controls`)."""
    return CONTROLS + law_controls()


# what the presenter mode keeps on screen: the slips, friction, load, theory, shape, surface
PRESENTER_KEYS = frozenset({
    "presenter", "theory", "definition", "sigma_x", "sigma_y", "kappa_x", "alpha_deg", "phi", "phi_gamma",
    "gamma_deg", "phi_psi", "mu", "mu_inf", "Fz", "shape", "quantity", "time_axis",
})  # fmt: skip
PRESENTER_LINE_SCALE = 2.0  # lines on a projector


def shown(c: Control, state: ExplorerState) -> bool:
    """Whether control ``c`` is on screen in ``state``: its own rule, and in the presenter mode
    only the controls of :data:`PRESENTER_KEYS`."""
    if state.presenter and c.key not in PRESENTER_KEYS:
        return False
    return bool(c.visible(state)) if c.visible is not None else True


def _set_presenter(st: ExplorerState, v: Any) -> ExplorerState:
    on = bool(v)
    return replace(
        st, presenter=on, display=replace(st.display, line_scale=PRESENTER_LINE_SCALE if on else 1.0)
    )


BY_KEY: dict[str, Control] = {c.key: c for c in CONTROLS}
if len(BY_KEY) != len(CONTROLS):  # pragma: no cover - a programming error
    raise RuntimeError("two controls share a key")
