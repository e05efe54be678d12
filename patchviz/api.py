"""Public API: ``solve`` one scenario, ``sweep`` a batch of slip points in one vectorised call.

Both take a :class:`patchviz.scenario.Scenario`, a path to a TOML/JSON scenario file, or a dict
of the same schema. The route is chosen by ``[solve] method``: "closed_form" (Sects. 3.2-3.5,
an error when none applies), "numerical" (the march of :mod:`patchviz.core.steady`) or "auto"
(the closed form when one applies exactly, the numerical solver otherwise).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .core import closed, exact, slips
from .core.grid import make_grid
from .core.result import SteadyResult
from .core.steady import solve_numerical
from .scenario import ALL_SLIP_KEYS, METHODS, SLIP_KEYS, THEORIES, Scenario, load_scenario, slip_in_definition

THEORETICAL_KEYS = SLIP_KEYS["theoretical"]
PRACTICAL_KEYS = SLIP_KEYS["practical"]
GEOMETRICAL_KEYS = SLIP_KEYS["geometrical"]
SWEEP_KEYS = ALL_SLIP_KEYS


def _coerce(scenario: Scenario | str | os.PathLike | Mapping) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    return load_scenario(scenario)


def _check_theory(scn: Scenario) -> None:
    if scn.solve.theory not in THEORIES:
        raise ValueError(
            f"solve.theory = {scn.solve.theory!r} is not available; valid values: {', '.join(THEORIES)}"
        )
    if scn.solve.theory == "exact":
        exact.check_admissible(scn.tyre, scn.slip.phi_gamma)


def _route(
    scn: Scenario,
    sigma_x: Any,
    sigma_y: Any,
    phi: Any,
    method: str,
    fields: bool,
    richardson: bool | None = None,
    phi_gamma: Any = None,
) -> SteadyResult:
    """Solve by the scenario's theory. ``phi`` is the total spin; the exact theory splits it into
    ``phi_gamma`` (default: the scenario's camber spin) and ϕψ = ϕ − ϕγ. ``richardson`` (default:
    ``[solve] richardson``) applies to the classic numerical march."""
    if richardson is None:
        richardson = scn.solve.use_richardson
    if method not in METHODS:
        raise ValueError(f"solve.method = {method!r} is not valid; valid values: {', '.join(METHODS)}")
    params = scn.tyre
    n_xi, n_eta = scn.solve.grid
    grid = make_grid(params, n_xi, n_eta)
    Vr = scn.slip.rolling_speed
    notes = law_notes(params)
    if scn.solve.theory == "exact":
        pg = np.asarray(scn.slip.phi_gamma if phi_gamma is None else phi_gamma, dtype=float)
        pp = np.asarray(phi, dtype=float) - pg
        res = exact.solve_exact(
            params, sigma_x, sigma_y, pg, pp, grid=grid, method=method, fields=fields, Vr=Vr
        )
        return replace(res, notes=tuple(res.notes) + notes, My=params.My) if notes or params.My else res
    res = None
    if method in ("auto", "closed_form"):
        try:
            res = closed.closed_form(params, sigma_x, sigma_y, phi, grid=grid if fields else None)
        except ValueError as e:
            if method == "closed_form":
                raise
            if not params.book_laws:
                notes = notes + (f"{e} -- solved by the numerical route (method = 'auto')",)
    if res is None:
        res = solve_numerical(
            params, sigma_x, sigma_y, phi, grid=grid, fields=fields, richardson=richardson, Vr=Vr
        )
    if notes or params.My:
        res = replace(res, notes=tuple(res.notes) + notes, My=params.My)
    if phi_gamma is not None:  # the classic theory uses ϕ only; keep the split for the wheel and readouts
        pg = np.broadcast_to(np.asarray(phi_gamma, dtype=float), np.shape(res.Fx)).copy()
        res = replace(res, phi_gamma=pg, phi_psi=np.asarray(res.phi, dtype=float) - pg)
    return res


def law_notes(params: Any) -> tuple[str, ...]:
    """Notes on the tyre's laws that a reader of the result must know (e.g. a pressure that is
    not concave, for which the book's lemmata do not hold)."""
    out: list[str] = []
    if not params.pressure.concave:
        out.append(
            f"pressure law {params.pressure.name!r} is not concave along the rows: the book's Assumption "
            "3.1.2 does not hold, nor the lemmata of Sect. 3.2 built on it (one adhesion zone then one "
            "sliding zone per row); sliding zones may split and re-adhesion occur without spin"
        )
    return tuple(out)


def solve(
    scenario: Scenario | str | os.PathLike | Mapping,
    *,
    method: str | None = None,
    fields: bool = True,
) -> SteadyResult:
    """Solve the steady state of one scenario.

    Returns a :class:`~patchviz.core.result.SteadyResult` (forces in N, Mz in N·m about O, fields
    on the (ξ, η) grid, edges as polylines) whose ``to_dict()`` holds the keys of
    ``patchviz solve --json``. ``method`` overrides ``[solve] method``.
    """
    scn = _coerce(scenario)
    _check_theory(scn)
    s = scn.slip
    m = method or scn.solve.method
    res = _route(scn, s.sigma_x, s.sigma_y, s.phi, m, fields, phi_gamma=s.phi_gamma)
    _check_finite(res)
    t = scn.tyre
    if abs(float(res.Fy)) <= 1e-12 * t.Fz and abs(float(res.Mz)) <= 1e-12 * t.Fz * t.a:
        # zero lateral force and moment: the trail −Mz/Fy (3.17) is its limit as σy → 0, from a
        # point a millionth of the critical slip away (the same route), not a misleading 0
        eps = 1e-4 * (t.sigma_cr if math.isfinite(t.sigma_cr) else 0.3)

        def tp(d: float) -> float:
            near = _route(scn, s.sigma_x, s.sigma_y + d, s.phi, m, False, phi_gamma=s.phi_gamma)
            return -(float(near.Mz) - float(res.Mz)) / (float(near.Fy) - float(res.Fy))

        limit = 2.0 * tp(eps) - tp(2.0 * eps)  # tp(ε) = tp(0) + cε + O(ε²): Richardson
        if math.isfinite(limit):
            res = replace(res, trail_limit=limit)
    return res


@dataclass(frozen=True)
class SweepResult:
    """A batch of steady states: ``inputs`` holds the swept keys (their own units), ``result``
    the batched :class:`SteadyResult` (arrays of the sweep's shape)."""

    inputs: dict[str, np.ndarray]
    result: SteadyResult
    definition: str
    extra: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        if name in ("inputs", "result", "definition", "extra"):
            raise AttributeError(name)
        return getattr(self.result, name)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(np.shape(self.result.Fx))

    def to_dict(self) -> dict[str, Any]:
        d = self.result.to_dict()
        d.update({k: np.asarray(v).tolist() for k, v in self.inputs.items()})
        d["definition"] = self.definition
        return d


def _theoretical_batch(scn: Scenario, overrides: dict[str, np.ndarray]) -> tuple[str, np.ndarray, ...]:
    """Combine the scenario's slip spec with swept arrays and convert to theoretical slips:
    (definition, σx, σy, ϕγ, ϕψ)."""
    spec = scn.slip
    keys = set(overrides)
    definition = spec.definition
    if keys & {"sigma_x", "sigma_y"}:
        definition = "theoretical"
    elif keys & {"gamma", "gamma_deg"}:
        definition = "geometrical"
    elif keys & {"kappa_x", "kappa_y", "alpha", "alpha_deg"} and definition == "theoretical":
        definition = "practical"
    allowed = SLIP_KEYS[definition]
    for k in keys:
        if k not in allowed:
            raise ValueError(
                f"sweep key {k!r} does not belong to {definition} slips; valid keys: {', '.join(allowed)}"
            )
    t = scn.tyre
    base = dict(spec.values) if definition == spec.definition else slip_in_definition(spec, definition, t)
    v = {k: np.asarray(val, dtype=float) for k, val in base.items()}
    for k, arr in overrides.items():
        if k.endswith("_deg"):
            v.pop(k[:-4], None)
        elif k + "_deg" in v:
            v.pop(k + "_deg")
        if k == "phi":
            v.pop("phi_gamma", None)
            v.pop("phi_psi", None)
        if k in ("phi_gamma", "phi_psi"):
            v.pop("phi", None)
        v[k] = arr

    def g(name: str) -> np.ndarray:
        if name in v:
            return v[name]
        if name.endswith("_deg"):
            return np.asarray(0.0)
        if name + "_deg" in v:
            return np.deg2rad(v[name + "_deg"])
        return np.asarray(0.0)

    def gang(name: str) -> np.ndarray:
        return np.deg2rad(v[name + "_deg"]) if name + "_deg" in v else g(name)

    def spin() -> tuple[np.ndarray, np.ndarray]:
        """(ϕγ, ϕψ). A swept total spin ϕ keeps the scenario's camber ratio χγ = ϕγ/ϕ (1.8) (pure
        turn spin when the scenario has no spin); the classic theory only uses the sum."""
        if "phi" in v:
            total = spec.phi_gamma + spec.phi_psi
            chi_g = spec.phi_gamma / total if total != 0.0 else 0.0
            return chi_g * v["phi"], (1.0 - chi_g) * v["phi"]
        return g("phi_gamma"), g("phi_psi")

    if definition == "theoretical":
        return (definition, g("sigma_x"), g("sigma_y"), *spin())
    if definition == "practical":
        kappa_y = np.tan(gang("alpha")) if ("alpha" in v or "alpha_deg" in v) else g("kappa_y")
        sx, sy = slips.practical_to_theoretical(g("kappa_x"), kappa_y)
        return (definition, sx, sy, *spin())
    sx, sy, pg, pp = slips.geometrical_to_theoretical(
        g("kappa_x"), gang("alpha"), gang("gamma"), g("phi_psi"), t.Rr, t.eps_gamma
    )
    return definition, sx, sy, np.asarray(pg), np.asarray(pp)


def sweep(
    scenario: Scenario | str | os.PathLike | Mapping,
    *,
    method: str | None = None,
    richardson: bool | None = None,
    **arrays: Any,
) -> SweepResult:
    """Evaluate a batch of slip points in one vectorised call.

    Give one slip key as an array (a curve) or two (a grid, ``indexing="ij"``: the first key
    varies along axis 0), e.g. ``sweep(scn, sigma_y=np.linspace(-0.5, 0.5, 101))`` or
    ``sweep(scn, kappa_x=..., alpha_deg=...)``. Keys: the scenario slip keys (theoretical,
    practical or geometrical; angles in rad, or ``*_deg``). The other slips keep the
    scenario's values. Returns a :class:`SweepResult` with arrays under the keys of ``solve``.
    ``richardson`` overrides ``[solve] richardson`` (classic numerical route).
    """
    scn = _coerce(scenario)
    _check_theory(scn)
    if not arrays:
        raise ValueError(
            f"sweep needs one or two slip keys given as arrays; valid keys: {', '.join(SWEEP_KEYS)}"
        )
    if len(arrays) > 2:
        raise ValueError(f"sweep takes one or two slip keys, got {len(arrays)}: {', '.join(arrays)}")
    unknown = [k for k in arrays if k not in SWEEP_KEYS]
    if unknown:
        raise ValueError(f"sweep key {unknown[0]!r} is not a slip key; valid keys: {', '.join(SWEEP_KEYS)}")
    vals = {}
    for k, a in arrays.items():
        try:
            arr = np.asarray(a, dtype=float)
        except (TypeError, ValueError, OverflowError):
            shown = repr(a) if len(repr(a)) <= 60 else repr(a)[:57] + "..."
            raise ValueError(
                f"sweep key {k} = {shown} is not an array of numbers; valid: a 1-D array"
            ) from None
        if arr.ndim != 1 or arr.size == 0:
            raise ValueError(f"sweep key {k} must be a non-empty 1-D array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"sweep key {k} holds non-finite values; valid range: finite numbers")
        vals[k] = arr
    if len(vals) == 2:
        (k1, a1), (k2, a2) = vals.items()
        g1, g2 = np.meshgrid(a1, a2, indexing="ij")
        vals = {k1: g1, k2: g2}
    definition, sx, sy, pg, pp = _theoretical_batch(scn, vals)
    sx, sy, pg, pp = np.broadcast_arrays(sx, sy, pg, pp)
    res = _route(
        scn, sx, sy, pg + pp, method or scn.solve.method, fields=False, richardson=richardson, phi_gamma=pg
    )
    _check_finite(res)
    return SweepResult(inputs=vals, result=res, definition=definition)


def _check_finite(res: SteadyResult) -> None:
    for name in ("Fx", "Fy", "Mz", "adhesion_fraction"):
        a = np.asarray(getattr(res, name))
        if not (math.isfinite(float(a)) if a.ndim == 0 else np.all(np.isfinite(a))):
            raise ValueError(
                f"the solution has non-finite {name}; check the inputs (slips and tyre parameters)"
            )


def brush_model(
    scenario: Scenario | str | os.PathLike | Mapping,
    *,
    method: str | None = None,
) -> Callable[[Any, Any, Any, Any], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The scenario's steady-state brush model as ``model(σx, σy, ϕγ, ϕψ) -> (Fx, Fy, Mz)``.

    Vectorised over arrays (one batched solve per call); the classic theory depends on the total
    spin ϕ = ϕγ + ϕψ only, the exact theory (Ch. 5) on both. This is the model signature of the
    stiffness functions of :mod:`patchviz.core.slips` ((1.26), (1.31), (1.34)).
    """
    scn = _coerce(scenario)
    _check_theory(scn)
    m = method or scn.solve.method

    def model(sx: Any, sy: Any, pg: Any, pp: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pg = np.asarray(pg, dtype=float)
        r = _route(scn, sx, sy, pg + np.asarray(pp, dtype=float), m, fields=False, phi_gamma=pg)
        return np.asarray(r.Fx), np.asarray(r.Fy), np.asarray(r.Mz)

    return model


def stiffness(
    scenario: Scenario | str | os.PathLike | Mapping,
    *,
    definition: str = "theoretical",
    method: str | None = None,
) -> slips.TheoreticalStiffness | slips.PracticalStiffness | slips.GeometricalStiffness:
    """Generalised slip stiffnesses at the scenario's operating point (1.26), (1.31) or (1.34),
    by central differences of :func:`brush_model` in one batched call."""
    scn = _coerce(scenario)
    model = brush_model(scn, method=method)
    s, t = scn.slip, scn.tyre
    if definition == "theoretical":
        return slips.theoretical_stiffness(model, s.sigma_x, s.sigma_y, s.phi_gamma, s.phi_psi)
    if definition == "practical":
        kx, ky = slips.theoretical_to_practical(s.sigma_x, s.sigma_y)
        return slips.practical_stiffness(model, kx, ky, s.phi_gamma, s.phi_psi)
    if definition == "geometrical":
        kx, al, ga, pp = slips.theoretical_to_geometrical(
            s.sigma_x, s.sigma_y, s.phi_gamma, s.phi_psi, t.Rr, t.eps_gamma
        )
        return slips.geometrical_stiffness(model, kx, al, ga, pp, t.Rr, t.eps_gamma)
    raise ValueError(
        f"definition = {definition!r} is not valid; valid values: theoretical, practical, geometrical"
    )


# ---------------------------------------------------------------------------------------------
# transients (Ch. 4 and Ch. 6)
@dataclass(frozen=True)
class TransientRun:
    """A transient run of a scenario's [transient] section.

    ``s`` (m) is the common output grid; ``models[name]`` holds "Fx", "Fy" (N) and "Mz" (N·m)
    on it for every model asked for. ``full`` is the full-contact-patch result of
    :func:`patchviz.core.transient.solve_transient` (fields and edges at every stored s), or
    None when that model was not run.
    """

    scenario: Scenario
    s: np.ndarray
    models: dict[str, dict[str, np.ndarray]]
    full: Any = None
    t: np.ndarray | None = None  # time t = s/Vr, s (when the scenario gives slip.Vr or an input in t)

    def snapshot(self, s: float) -> SteadyResult:
        """The full contact patch at travelled distance ``s`` (m, clamped to the run) as a result
        the scene builder, the readout and the exports draw: the fields and edges stored nearest
        ``s``, the forces and the adhesion share interpolated at ``s``. For the exact theory
        (Sect. 5.1.2) it carries the spins ϕγ, ϕψ and the slips at ``s``, so the trajectories
        about the cambering centre (5.10) are drawn. The one snapshot of a run: the live
        timeline, the offline playback and every export use it. ValueError without the full
        contact patch model."""
        full = self.full
        if full is None:
            raise ValueError(
                "the transient run has no full contact patch model; its fields are not available "
                '(valid: a run with models = ["full_contact_patch", ...])'
            )
        p = self.scenario.tyre
        fs = np.asarray(full.s, dtype=float)
        s = min(max(float(s), float(fs[0])), float(fs[-1]))

        def at(values: Any) -> np.ndarray:
            return np.asarray(float(np.interp(s, fs, np.asarray(values, dtype=float))))

        common = dict(
            params=p, Fx=at(full.Fx), Fy=at(full.Fy), Mz=at(full.Mz),
            adhesion_fraction=at(full.adhesion_fraction), method="transient",
            equations=tuple(full.equations), grid=full.grid, fields=full.fields_at(s),
            edges=tuple(full.edges_at(s)),
        )  # fmt: skip
        if getattr(full, "theory", "classic") == "exact":
            sig = np.asarray(full.sigma, dtype=float)
            pg, pp = at(full.phi_gamma), at(full.phi_psi)
            return SteadyResult(
                sigma_x=at(sig[:, 0]), sigma_y=at(sig[:, 1]), phi=np.asarray(float(pg) + float(pp)),
                model="exact_transient", theory="exact", phi_gamma=pg, phi_psi=pp, **common,
            )  # fmt: skip
        sp = self.scenario.slip
        return SteadyResult(
            sigma_x=np.asarray(sp.sigma_x), sigma_y=np.asarray(sp.sigma_y), phi=np.asarray(sp.phi),
            model="full_contact_patch", **common,
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        tr = self.scenario.transient
        d: dict[str, Any] = {
            "s": self.s.tolist(),
            "models": {
                m: {k: np.asarray(v).tolist() for k, v in out.items()} for m, out in self.models.items()
            },
            "distance": tr.distance,
            "initial": tr.initial,
        }
        if self.t is not None:
            d["t"] = self.t.tolist()
            d["Vr"] = self.scenario.slip.rolling_speed
        if self.full is not None:
            d["sigma_prime"] = _resample(self.full.s, np.asarray(self.full.sigma_prime), self.s).tolist()
            d["delta"] = _resample(self.full.s, np.asarray(self.full.delta), self.s).tolist()
        return d


def _resample(s_src: np.ndarray, values: np.ndarray, s_out: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``values`` (n,) or (n, k) from ``s_src`` onto ``s_out``."""
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        return np.interp(s_out, s_src, v)
    return np.stack([np.interp(s_out, s_src, v[:, j]) for j in range(v.shape[1])], axis=1)


def _two_regime_slip(choice: str, params: Any, phi: np.ndarray) -> str:
    """The two-regime model's slip functions (Sect. 6.2): "auto" takes Example 6.2.1's (6.52)
    where it applies (no spin, isotropic tread, finite μ), the linear ones (6.58) for μ = ∞ (the
    small-slip models of Fig. 6.5, with the moment) and the inverse of the brush model (6.32)
    otherwise."""
    if choice != "auto":
        return choice
    if math.isinf(params.mu):
        return "linear"
    if params.kx == params.ky and not np.any(np.asarray(phi) != 0.0):
        return "translational"
    return "inverse"


def carries_time(scn: Scenario) -> bool:
    """True when a transient of ``scn`` carries the time t = s/Vr (s): the scenario gives the
    rolling speed ``slip.Vr`` or an input program in time (``[transient.input] t = [...]``)."""
    tr = scn.transient
    return scn.slip.Vr is not None or (tr is not None and tr.input is not None and "t" in tr.input)


def solve_transient(scenario: Scenario | str | os.PathLike | Mapping) -> TransientRun:
    """Run every model of the scenario's [transient] section on the same s grid.

    The input program is [transient.input] (slips against s, interpolated linearly) or the [slip]
    values applied as a step at s = 0; the initial condition is the undeformed tyre or the steady
    state of [transient.initial_slip]. The carcass is compliant when [tyre] gives Cx and Cy.
    Models: "full_contact_patch" (Ch. 4, :mod:`patchviz.core.transient`; with ``theory = "exact"``
    the exact theory of Sect. 5.1.2, :func:`patchviz.core.exact.solve_exact_transient`, rigid
    carcass only) and the Ch. 6 models "scp_full", "scp_semi", "scp_linear", "two_regime"
    (:mod:`patchviz.core.models`, which use the total spin ϕ whatever the theory).
    """
    from .core import models as ode
    from .core import transient as pde

    scn = _coerce(scenario)
    _check_theory(scn)
    tr = scn.transient
    if tr is None:
        raise ValueError("the scenario has no [transient] section; add one with at least distance = ... (m)")
    params = scn.tyre
    knots, sx, sy, ph = scn.transient_program()
    if tr.input is None:
        program = pde.TransientInput.step(float(sx[0]), float(sy[0]), float(ph[0]))
    else:
        program = pde.TransientInput.table(knots, sigma_x=sx, sigma_y=sy, phi=ph)
    prog_ode = ode.SlipProgram.from_input(program)  # one program for the patch and the Ch. 6 models
    s_out = np.linspace(0.0, tr.distance, tr.n_out)
    n_xi, n_eta = scn.solve.grid
    initial_pde: Any = "undeformed"
    initial_ode: Any = None
    if tr.initial == "steady":
        i0 = tr.initial_slip
        initial_pde = ("steady", (i0.sigma_x, i0.sigma_y, i0.phi))
        st = _route(scn, i0.sigma_x, i0.sigma_y, i0.phi, "auto", fields=False, phi_gamma=i0.phi_gamma)
        initial_ode = {"Fx": float(st.Fx), "Fy": float(st.Fy), "Mz": float(st.Mz)}
    out: dict[str, dict[str, np.ndarray]] = {}
    full = None
    exact_theory = scn.solve.theory == "exact"
    for name in tr.models:
        if name == "full_contact_patch" and exact_theory:
            _, esx, esy, epg, epp = scn.transient_program(split_spin=True)
            init_exact: Any = "undeformed"
            if tr.initial == "steady":
                i0 = tr.initial_slip
                init_exact = ("steady", (i0.sigma_x, i0.sigma_y, i0.phi_gamma, i0.phi_psi))
            full = exact.solve_exact_transient(
                params, knots, esx, esy, epg, epp, tr.distance, n_out=tr.n_out, n_xi=n_xi, n_eta=n_eta,
                initial=init_exact, Vr=scn.slip.rolling_speed,
            )  # fmt: skip
            out[name] = {k: np.asarray(getattr(full, k), dtype=float) for k in ("Fx", "Fy", "Mz")}
        elif name == "full_contact_patch":
            full = pde.solve_transient(
                params,
                program,
                tr.distance,
                n_xi=n_xi,
                n_eta=n_eta,
                initial=initial_pde,
                Vr=scn.slip.rolling_speed,
            )
            out[name] = {k: _resample(np.asarray(full.s), np.asarray(getattr(full, k)), s_out)
                         for k in ("Fx", "Fy", "Mz")}  # fmt: skip
        else:
            opts = (
                {"slip_function": _two_regime_slip(tr.two_regime_slip, params, ph)}
                if name == "two_regime"
                else {}
            )
            r = ode.simulate(name, params, prog_ode, tr.distance, n_out=tr.n_out, initial=initial_ode, **opts)
            out[name] = {
                k: _resample(np.asarray(r.s), np.asarray(getattr(r, k)), s_out) for k in ("Fx", "Fy", "Mz")
            }
    for name, vals in out.items():
        for k, v in vals.items():
            if not np.all(np.isfinite(v)):
                raise ValueError(f"the {name} model gave non-finite {k}; check the inputs")
    t_out = s_out / scn.slip.rolling_speed if carries_time(scn) else None
    return TransientRun(scenario=scn, s=s_out, models=out, full=full, t=t_out)
