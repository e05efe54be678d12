"""What a state shows: the view plan, one pure function shared by the explorer and every export.

:func:`plan_view` decides, from a scenario and its solution (and for a transient its run and the
current s̄), which plots the state shows, in which order, which curves each holds (the current
slip and the reference slips), where the operating point sits on each, and which plots overlay
the classic theory (dashed) over the exact one (Figs. 5.3, 5.4). :func:`plot_data` turns a plan
into :class:`~patchviz.viz.plots.PlotData` with the :mod:`patchviz.sweeps` builders, reusing
the sweeps of a :class:`SweepCache` while nothing they depend on has changed.

The live explorer (a browser tab's render worker), the Export tab, ``patchviz export`` and
``patchviz figures`` all call these two functions, so an export holds exactly the plots the
explorer shows for the same state.

Steady plots (keys): ``friction_circle`` (Fig. 3.4), ``lateral_Fy``, ``lateral_Mz`` (Fig. 3.3),
``gough`` (Mz against Fy), ``longitudinal_Fx`` (Fig. 3.2), ``longitudinal_Mz`` (Figs. 5.3b, 5.4b)
and, when spin is active or the tyre is thin, ``spin_Fy``, ``spin_Mz`` (Fig. 3.6). A transient
adds ``transient_Fx``, ``transient_Fy``, ``transient_Mz`` for every model run, against the plan's
time axis (:class:`TimeAxis`): s̄ = s/2a, the distance s (m) or the time t = s/Vr (ms or s).
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import api, sweeps
from ..scenario import Scenario
from ..sweeps import Curve, CurveFamily
from .plots import (
    MODEL_LABELS,
    PlotData,
    make_plot_data,
    overlay_base,
    plot_base,
    reference_values,
    with_marker,
)
from .scene import TIME_AXES

STEADY_KEYS = (
    "friction_circle", "lateral_Fy", "lateral_Mz", "longitudinal_Fx", "longitudinal_Mz", "gough",
    "spin_Fy", "spin_Mz",
)  # fmt: skip
TRANSIENT_KEYS = ("transient_Fx", "transient_Fy", "transient_Mz")
LATERAL_REFS = {"theoretical": (0.05, 0.1, 0.2), "geometrical": (3.0, 6.0, 12.0)}  # σy (-) or α (deg)
LONGITUDINAL_REFS = (0.0, 0.1, 0.2)  # σx or κx (-)


@dataclass(frozen=True)
class Quality:
    """Grids (n_ξ, n_η) and points per curve of the plot sweeps, the same for the classic and
    the exact theory (Ch. 5), whose march along the circles costs about twice the classic march
    on the same grid (benchmarks/RESULTS.md)."""

    name: str
    grid: tuple[int, int]
    n: int
    lateral_n: int | None = None  # points of the curves against the lateral slip (None: n)
    max_points: int = 800  # points per plot at most (thinned beyond)


DRAG = Quality("drag", (30, 8), 81)  # while a slider moves
REST = Quality("rest", (60, 16), 81)  # at rest
# the exports: the plots of REST with the curves against the lateral slip (and the Gough plot)
# sampled four times finer and never thinned, so that a printed curve is smooth (the chord
# between two points stays within 1/1000 of the axis range)
EXPORT = Quality("export", (60, 16), 81, lateral_n=321, max_points=4 * 321 + 2)


@dataclass(frozen=True)
class PlotPlan:
    """One plot: its key, the sweep family it comes from, the operating point (x, y) and
    whether the classic theory is drawn dashed over the exact one."""

    key: str
    family: str  # "friction_circle" | "lateral" | "longitudinal" | "spin"
    marker: tuple[float, float]
    overlay: bool = False


@dataclass(frozen=True)
class ViewPlan:
    """What one state shows (see the module docstring).

    ``definition`` is the slip definition of the plot axes (theoretical: σ; otherwise
    geometrical: κx and α in deg); ``lats``/``lons`` the lateral/longitudinal slips of the
    curves (the current one first, then the reference values); ``spin_x`` the operating point's
    spin on the spin plots (ϕ, or ϕψ for geometrical slips), 1/m; ``phi_max`` the spin sweep's
    range (None: 10 ϕcr)."""

    scenario: Scenario
    definition: str
    lon: float
    lat: float
    lats: tuple[float, ...]
    lons: tuple[float, ...]
    forces: tuple[float, float, float]
    spin: bool
    spin_x: float
    phi_max: float | None
    exact: bool
    plots: tuple[PlotPlan, ...]
    run: Any = None
    s_bar: float | None = None
    baseline: bool = False  # laws beyond the book: the book's parabolic + Coulomb tyre dashed
    time_axis: str = "s_bar"  # the transient plots' x axis (see TimeAxis)

    @property
    def tags(self) -> tuple[str, str]:
        """Legend tags of an overlay: (this state's curves, the dashed reference curves)."""
        return ("exact", "classic") if self.exact else ("this law", "book")

    @property
    def keys(self) -> tuple[str, ...]:
        """Every plot key the state shows, steady first, then the transient ones."""
        return tuple(p.key for p in self.plots) + (TRANSIENT_KEYS if self.run is not None else ())


def _steady(scn: Scenario) -> Scenario:
    """The scenario of the steady plots (a transient's [transient] section dropped)."""
    return scn if scn.transient is None else scn.replace(transient=None)


def plan_view(
    scn: Scenario, result: Any, run: Any = None, s_bar: float | None = None, time_axis: str | None = None
) -> ViewPlan:
    """The view plan of ``scn`` at the operating point of ``result`` (its steady solution).

    With ``run`` (a :class:`~patchviz.api.TransientRun` of ``scn``) and ``s_bar`` the plan adds
    the transient plots with their cursor at s̄ = s/2a, against ``time_axis`` ("s_bar", "s" or
    "t"; None: :func:`default_time_axis` of the run's scenario)."""
    axis = "s_bar"
    if run is not None:
        axis = make_time_axis(run.scenario, time_axis).key
    s = scn.slip
    vals = s.values
    pdef = "theoretical" if s.definition == "theoretical" else "geometrical"
    if pdef == "theoretical":
        lon, lat = s.sigma_x, s.sigma_y
    else:
        lon = vals.get("kappa_x", 0.0)
        lat = vals.get("alpha_deg", math.degrees(vals.get("alpha", math.atan(vals.get("kappa_y", 0.0)))))
    Fx, Fy, Mz = float(result.Fx), float(result.Fy), float(result.Mz)
    lats = (lat, *reference_values(lat, LATERAL_REFS[pdef]))
    lons = (lon, *reference_values(lon, LONGITUDINAL_REFS))
    ex = scn.solve.theory == "exact"
    t = scn.tyre
    base = not ex and (t.pressure.SPEC.name != "parabolic" or t.friction.SPEC.name != "coulomb")
    spin = abs(s.phi) > 0.0 or scn.tyre.thin
    phi_max = None
    if spin and ex and s.definition != "geometrical" and s.phi != 0.0 and s.phi_gamma != 0.0:
        # a swept total ϕ keeps χγ = ϕγ/ϕ; sweeps.spin_curves keeps |ϕγ| b < 1 (5.27)
        top = 10.0 * scn.tyre.phi_cr if math.isfinite(scn.tyre.phi_cr) else 40.0
        phi_max = min(top, max(abs(s.phi), 1e-9) * 1e3)
    spin_x = vals.get("phi_psi", s.phi) if s.definition == "geometrical" else s.phi
    plots = [
        PlotPlan("friction_circle", "friction_circle", (Fx, Fy), overlay=ex or base),
        PlotPlan("lateral_Fy", "lateral", (lat, Fy), overlay=base),
        PlotPlan("lateral_Mz", "lateral", (lat, Mz), overlay=base),
        PlotPlan("longitudinal_Fx", "longitudinal", (lon, Fx), overlay=base),
        PlotPlan("longitudinal_Mz", "longitudinal", (lon, Mz), overlay=ex or base),
        PlotPlan("gough", "lateral", (Fy, Mz), overlay=base),
    ]
    if spin:
        spin_plots = [PlotPlan("spin_Fy", "spin", (spin_x, Fy)), PlotPlan("spin_Mz", "spin", (spin_x, Mz))]
        # pure spin (Fig. 3.6): the spin plots are what the state is about
        pure_spin = s.sigma_x == 0.0 and s.sigma_y == 0.0 and s.phi != 0.0
        plots = spin_plots + plots if pure_spin else plots + spin_plots
    return ViewPlan(
        scenario=_steady(scn), definition=pdef, lon=lon, lat=lat, lats=lats, lons=lons,
        forces=(Fx, Fy, Mz), spin=spin, spin_x=spin_x, phi_max=phi_max, exact=ex, plots=tuple(plots),
        run=run, s_bar=s_bar, baseline=base, time_axis=axis,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# the sweeps behind the plots
RUN_WAIT = 60.0  # s a tab waits for another tab's transient run before computing it itself


class FrameCache:
    """Results and patch scenes of the tabs that show one state, a class following its lecturer
    (:mod:`patchviz.app.follow`): keyed by the scenario object the tabs share, the grid and the
    display options, so that each frame is solved and built once per process for all of them
    (their plot sweeps share a :class:`~patchviz.viz.viewplan.SweepCache`). A result and a
    scene are never changed once built, so the tabs can hold the same ones. The newest
    ``size`` are kept; thread-safe (the followers' render workers)."""

    def __init__(self, size: int = 8):
        self._lock = threading.Lock()
        self._items: dict[tuple, tuple[Any, Any]] = {}  # insertion order = age
        self._size = size
        self._runs: list[tuple[Any, Any]] = []  # (transient scenario, run), newest last
        self._building: list[tuple[Any, threading.Event]] = []  # runs being computed
        self._making: list[tuple[tuple, threading.Event]] = []  # frames being built

    def run(self, scn: Scenario, build: Callable[[], Any]) -> Any:
        """The transient run of ``scn`` (a scenario equal to one already run: its run), else
        ``build()``; the newest four are kept. The tabs of a class build their transient
        scenarios each for itself, so they are compared by value; while one tab computes a run,
        the others that need the same one wait for it instead of computing it again."""
        while True:
            with self._lock:
                for key, value in reversed(self._runs):
                    if key == scn:
                        return value
                busy = next((ev for key, ev in self._building if key == scn), None)
                if busy is None:
                    mine = threading.Event()
                    self._building.append((scn, mine))
                    break
            busy.wait(RUN_WAIT)  # then look again (or compute it, if that run failed)
        try:
            value = build()
            with self._lock:
                self._runs = [kv for kv in self._runs if kv[0] != scn][-3:] + [(scn, value)]
            return value
        finally:
            with self._lock:
                self._building = [kv for kv in self._building if kv[1] is not mine]
            mine.set()

    def get(self, scn: Scenario, grid: Any, display: Any, build: Callable[[], Any]) -> Any:
        """The (result, scene) of ``scn`` (this object) on ``grid`` with ``display``, else
        ``build()``; while one tab builds it, the others that need the same wait for it."""
        key = (id(scn), tuple(grid), display)
        while True:
            with self._lock:
                hit = self._items.get(key)
                if hit is not None and hit[0] is scn:  # the object itself is kept: its id is not reused
                    return hit[1]
                busy = next((ev for k, ev in self._making if k == key), None)
                if busy is None:
                    mine = threading.Event()
                    self._making.append((key, mine))
                    break
            busy.wait(RUN_WAIT)
        try:
            value = build()
            with self._lock:
                self._items.pop(key, None)
                self._items[key] = (scn, value)
                while len(self._items) > self._size:
                    self._items.pop(next(iter(self._items)))
            return value
        finally:
            with self._lock:
                self._making = [kv for kv in self._making if kv[1] is not mine]
            mine.set()


class SweepCache:
    """The last sweep of each family, reused while its key is unchanged.

    A key holds what the sweep depends on: the tyre, the solver options, the slip keys the
    family does not sweep, and the family's own parameters (curve slips, points, grid).
    Dragging σy therefore re-sweeps only the families that depend on σy. One cache has one
    owner (a session's render worker, one export): it is not shared between threads.
    """

    def __init__(self) -> None:
        self._store: dict[str, tuple[Any, Any]] = {}
        self._derived: dict[str, tuple[tuple, Any]] = {}

    def get(self, name: str, key: Any, compute: Callable[[], Any]) -> Any:
        hit = self._store.get(name)
        if hit is not None and hit[0] == key:
            return hit[1]
        value = compute()
        self._store[name] = (key, value)
        return value

    def derived(self, name: str, sources: tuple, compute: Callable[[], Any]) -> Any:
        """A value computed from cached objects (the aligned plot data of a family), reused
        while the very same objects come back from :meth:`get`."""
        hit = self._derived.get(name)
        if hit is not None and len(hit[0]) == len(sources) and all(a is b for a, b in zip(hit[0], sources)):
            return hit[1]
        value = compute()
        self._derived[name] = (sources, value)
        return value

    def clear(self) -> None:
        self._store.clear()
        self._derived.clear()


_TRANSLATIONAL = frozenset({"sigma_x", "sigma_y", "kappa_x", "kappa_y", "alpha", "alpha_deg"})
_SPIN = frozenset({"phi", "phi_gamma", "phi_psi"})


def _key(scn: Scenario, swept: frozenset[str], params: tuple) -> tuple:
    """A cheap, exact cache key: the frozen tyre and solver options, the unswept slip values."""
    s, o = scn.slip, scn.solve
    unswept = tuple(sorted((k, v) for k, v in s.values.items() if k not in swept))
    chi = s.phi_gamma / s.phi if s.phi != 0.0 else (0.0 if s.phi_gamma == 0.0 else math.inf)
    return (scn.tyre, o.theory, o.method, tuple(o.grid), s.definition, unswept, chi, params)


def book_baseline(scn: Scenario) -> Scenario:
    """The book's tyre beside a tyre with other laws: parabolic pressure (3.9)/(3.22) and Coulomb
    friction with μ = μs (the adhesion limit of the scenario's law), at the same Fz."""
    t = dict(scn.tyre_spec or {})
    t.pop("pressure", None)
    t.pop("friction", None)
    t["mu"] = float(scn.tyre.mu)
    return scn.replace(tyre=t)


def _grid(scn: Scenario, grid: tuple[int, int], theory: str | None = None) -> Scenario:
    n_xi, n_eta = scn.solve.grid
    g = (min(n_xi, grid[0]), min(n_eta, grid[1]))
    if tuple(scn.solve.grid) == g and (theory is None or theory == scn.solve.theory):
        return scn
    return scn.with_solve(grid=list(g), **({} if theory is None else {"theory": theory}))


def plot_data(
    plan: ViewPlan,
    quality: Quality = REST,
    cache: SweepCache | None = None,
    notes: list[str] | None = None,
    around_sweeps: Callable[[], AbstractContextManager[Any]] | None = None,
) -> dict[str, PlotData]:
    """The plots of ``plan`` (keys in display order). A family whose sweep the scenario does not
    admit (e.g. a spin sweep of the exact theory beyond ϕγ = 1/b) is left out, the reason
    appended to ``notes``. ``around_sweeps`` wraps the exact theory's sweeps (the explorer gives
    its render gate back there)."""
    cache = cache if cache is not None else SweepCache()
    scn = plan.scenario
    ex = plan.exact
    grid, n = quality.grid, quality.n
    pscn = _grid(scn, grid)
    second = ex or plan.baseline  # the dashed reference curves: classic theory, or the book's tyre
    if ex:
        cscn = _grid(scn, quality.grid, theory="classic")
    elif plan.baseline:
        cscn = _grid(book_baseline(scn), quality.grid)
    else:
        cscn = pscn
    pdef, lats, lons = plan.definition, plan.lats, plan.lons
    wrap = around_sweeps if (ex and around_sweeps is not None) else contextlib.nullcontext
    fams: dict[str, Any] = {}
    failed: dict[str, str] = {}
    needed = {p.family for p in plan.plots}

    def family(name: str, build: Callable[[], Any]) -> None:
        if name not in needed:
            return
        try:
            with wrap():
                fams[name] = build()
        except ValueError as exc:
            failed[name] = " ".join(str(exc).split())

    family("friction_circle", lambda: (
        cache.get("fc", _key(pscn, _TRANSLATIONAL, (pdef, lats, n)),
                  lambda: sweeps.friction_circle(pscn, lateral=lats, definition=pdef, n=n)),
        cache.get("fc_classic", _key(cscn, _TRANSLATIONAL, (pdef, lats, quality.n)),
                  lambda: sweeps.friction_circle(cscn, lateral=lats, definition=pdef, n=quality.n))
        if second else None,
    ))  # fmt: skip
    nl = quality.lateral_n or n
    family("lateral", lambda: (
        cache.get("lat", _key(pscn, _TRANSLATIONAL, (pdef, lons, nl)),
                  lambda: sweeps.lateral_curves(pscn, longitudinal=lons, definition=pdef, n=nl)),
        cache.get("lat_classic", _key(cscn, _TRANSLATIONAL, (pdef, lons, nl)),
                  lambda: sweeps.lateral_curves(cscn, longitudinal=lons, definition=pdef, n=nl))
        if plan.baseline else None,
    ))  # fmt: skip
    family("longitudinal", lambda: (
        cache.get("lon", _key(pscn, _TRANSLATIONAL, (pdef, lats[:3], n)),
                  lambda: sweeps.longitudinal_families(pscn, lateral=lats[:3], definition=pdef, n=n)),
        cache.get("lon_classic", _key(cscn, _TRANSLATIONAL, (pdef, lats[:3], quality.n)),
                  lambda: sweeps.longitudinal_families(cscn, lateral=lats[:3], definition=pdef, n=quality.n))
        if second else None,
    ))  # fmt: skip
    family("spin", lambda: cache.get(
        "spin", _key(pscn, _SPIN, (plan.phi_max, 2 * n + 1)),
        lambda: sweeps.spin_curves(pscn, phi_max=plan.phi_max, n=2 * n + 1),
    ))  # fmt: skip
    out: dict[str, PlotData] = {}
    for p in plan.plots:
        if p.family not in fams:
            continue
        f = fams[p.family]
        if p.family == "friction_circle":
            fam, classic = f
        elif p.family == "lateral":
            i = ("lateral_Fy", "lateral_Mz", "gough").index(p.key)
            fam, classic = f[0][i], (f[1][i] if f[1] is not None else None)
        elif p.family == "longitudinal":
            i = ("longitudinal_Fx", "longitudinal_Mz").index(p.key)
            fam, classic = f[0][i], (f[1][i] if f[1] is not None else None)
        else:
            fam, classic = f[("spin_Fy", "spin_Mz").index(p.key)], None
        if p.overlay and classic is not None:
            pair = (fam, classic)
            base = cache.derived(
                p.key, pair, lambda pair=pair: overlay_base(*pair, quality.max_points, tags=plan.tags)
            )
        else:
            base = cache.derived(p.key, (fam,), lambda fam=fam: plot_base(fam, quality.max_points))
        out[p.key] = with_marker(base, p.marker)
    if notes is not None:
        for name, why in failed.items():
            keys = ", ".join(p.key for p in plan.plots if p.family == name)
            notes.append(f"plots {keys}: left out ({why})")
    if plan.run is not None:
        out.update(transient_plot_data(plan.run, float(plan.s_bar or 0.0), plan.time_axis))
    return out


# ---------------------------------------------------------------------------------------------
# transients
TIME_AXIS_TITLES = {"s_bar": "s̄ = s/2a", "s": "s", "t": "t = s/Vr"}


@dataclass(frozen=True)
class TimeAxis:
    """The axis of a transient's timeline and plots: the travelled distance s (m) shown as
    ``value = per_metre · s``: s̄ = s/2a (-) as in the book (Ch. 4, Ch. 6), s itself (m), or the
    time t = s/Vr at the rolling speed Vr (ms for a run shorter than 1 s, else s)."""

    key: str  # "s_bar" | "s" | "t"
    symbol: str  # "s̄" | "s" | "t"
    unit: str  # "-" | "m" | "ms" | "s"
    per_metre: float  # axis units per metre travelled (> 0)
    a2: float  # 2a, m (the patch length of s̄)
    Vr: float | None = None  # m/s, the rolling speed of t = s/Vr (None for s̄ and s)

    @property
    def label(self) -> str:
        """The axis label with its unit: "s̄ = s/2a (-)", "s (m)", "t (ms)"."""
        return "s̄ = s/2a (-)" if self.key == "s_bar" else f"{self.symbol} ({self.unit})"

    def of_s(self, s: Any) -> Any:
        """The axis value of the distance ``s`` (m; a float or an array)."""
        return s * self.per_metre if isinstance(s, np.ndarray) else float(s) * self.per_metre

    def of_s_bar(self, s_bar: float) -> float:
        """The axis value of s̄ = s/2a."""
        return float(s_bar) * self.a2 * self.per_metre

    def to_s_bar(self, value: float) -> float:
        """s̄ = s/2a of the axis value ``value``."""
        return float(value) / (self.per_metre * self.a2)


def default_time_axis(scn: Scenario) -> str:
    """The time axis a scenario opens with: "t" when its transient carries the time (it gives
    slip.Vr or an input program in time, :func:`patchviz.api.carries_time`), else "s_bar"."""
    return "t" if api.carries_time(scn) else "s_bar"


def make_time_axis(scn: Scenario, key: str | None = None) -> TimeAxis:
    """The :class:`TimeAxis` ``key`` ("s_bar", "s", "t"; None: :func:`default_time_axis`) of the
    transient scenario ``scn``; t = s/Vr takes Vr = ``scn.slip.rolling_speed``."""
    key = default_time_axis(scn) if key is None else key
    a2 = 2.0 * scn.tyre.a
    if key == "s_bar":
        return TimeAxis("s_bar", "s̄", "-", 1.0 / a2, a2)
    if key == "s":
        return TimeAxis("s", "s", "m", 1.0, a2)
    if key == "t":
        vr = float(scn.slip.rolling_speed)
        distance = scn.transient.distance if scn.transient is not None else 0.0
        ms = distance / vr < 1.0
        return TimeAxis("t", "t", "ms" if ms else "s", (1e3 if ms else 1.0) / vr, a2, vr)
    raise ValueError(f"time_axis = {key!r} is not valid; valid values: {', '.join(TIME_AXES)}")


def transient_plot_data(run: Any, s_bar: float, time_axis: str | None = "s_bar") -> dict[str, PlotData]:
    """Fx, Fy and Mz of every model of ``run`` (a :class:`~patchviz.api.TransientRun`) against
    ``time_axis`` (s̄ = s/2a by default, as in the book; "s" in m; "t" = s/Vr; None: the run's
    :func:`default_time_axis`), the series named after their models (Ch. 4, Ch. 6), the cursor
    at ``s_bar`` on the first model (keys "transient_Fx", "transient_Fy", "transient_Mz")."""
    ax = make_time_axis(run.scenario, time_axis)
    x = ax.of_s(np.asarray(run.s, dtype=float))
    xc = ax.of_s_bar(s_bar)
    models = list(run.models)
    first = run.models[models[0]]
    at = f", Vr = {ax.Vr:g} m/s" if ax.Vr is not None else ""
    out = {}
    for k, unit in (("Fx", "N"), ("Fy", "N"), ("Mz", "N·m")):
        curves = tuple(Curve(ax.key, k, x, np.asarray(v[k], dtype=float), {}) for v in run.models.values())
        fam = CurveFamily(
            f"transient_{k}", f"{k} ({unit}) against {TIME_AXIS_TITLES[ax.key]}{at}", "", curves
        )
        pd = make_plot_data(fam, marker=(xc, float(np.interp(xc, x, first[k]))))
        labels = list(pd.labels)
        for i, m in enumerate(models):
            if i < len(labels) and i != pd.marker_series_index:
                labels[i] = MODEL_LABELS.get(m, m)
        if pd.marker_series_index is not None:
            labels[pd.marker_series_index] = f"current {ax.symbol}"
        out[f"transient_{k}"] = replace(pd, labels=tuple(labels), x_label=ax.label)
    return out
