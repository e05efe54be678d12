"""``patchviz figures``: every preset that reproduces a figure of the book, and every preset
beyond the book, rendered as a PNG, and an index (Markdown) that sets each figure beside the
numbers the book prints (or the preset's note quotes) and the values patchviz computes.

Every shipped preset whose [meta] reference is "Fig. X.Y" is picked up (:func:`figure_presets`),
and every one whose reference starts with "Beyond the book" (keyed by its file stem, e.g.
``beyond_uniform_pressure``; drawn with the book's parabolic + Coulomb tyre dashed beside it,
from the explorer's view plan, and a transient in time against t = s/Vr);
a figure with a dedicated renderer in :data:`RENDERERS` is drawn like the book's (the same
inputs: the three slips of Fig. 3.1, the snapshots s̄ = 0, 1/3, 2/3, 1 of Fig. 4.2, ...); any
other (a preset added later) gets the generic rendering: its 3-D view and the Fy, Mz curves of a
steady state, or Fx, Fy, Mz against s̄ = s/2a of every model of a transient.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import api, sweeps
from ..core import models
from ..presets import shipped_preset_dir
from ..scenario import Scenario, load_scenario
from ..sweeps import Curve, CurveFamily
from ..viz.plots import MODEL_LABELS, make_overlay_plot_data, make_plot_data
from ..viz.scene import DisplayOptions, build_patch_scene, build_static_scene
from ..viz.viewplan import REST, book_baseline, make_time_axis, plan_view, plot_data, transient_plot_data
from . import beyond
from .book import BOOK, BookValue
from .common import Progress, axis_label, check_finite, figure_bytes, new_figure, no_progress
from .plots import draw_plot
from .view3d import default_camera, draw_scene, merge_scenes

FIG_RE = re.compile(r"Fig\.\s*(\d+)\.(\d+)")
WIDTH, HEIGHT = 1200, 800
COLORS = ("#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000")
STYLES = ("-", "--", "-.", ":", (0, (5, 1)))


@dataclass(frozen=True)
class FigureEntry:
    """One figure of the index: its number, preset, PNG file name and the book values."""

    figure: str
    path: Path
    scenario: Scenario
    png: str
    values: tuple[tuple[BookValue, float], ...]


def figure_key(reference: str) -> str | None:
    m = FIG_RE.fullmatch(reference.strip()) if reference else None
    return f"{m.group(1)}.{m.group(2)}" if m else None


def is_beyond(figure: str) -> bool:
    """True for the key of a preset beyond the book (a file stem, not "X.Y")."""
    return figure_key(f"Fig. {figure}") is None


def _sort_key(fig: str) -> tuple[int, int, int, str]:
    if is_beyond(fig):
        return 1, 0, 0, fig
    a, b = fig.split(".")
    return 0, int(a), int(b), ""


def figure_presets(folder: Path | None = None) -> list[tuple[str, Path, Scenario]]:
    """(figure, path, scenario) of every preset with ``reference = "Fig. X.Y"`` (figure "X.Y"),
    by figure, then of every preset beyond the book (figure: its file stem)."""
    folder = Path(folder) if folder is not None else shipped_preset_dir()
    out = []
    for p in sorted(folder.glob("*.toml")):
        scn = load_scenario(p)
        ref = scn.meta.get("reference", "")
        key = figure_key(ref)
        if key is None and ref.startswith(beyond.GROUP):
            key = p.stem
        if key is not None:
            out.append((key, p, scn))
    return sorted(out, key=lambda t: (_sort_key(t[0]), t[1].name))


def png_name(figure: str) -> str:
    """The PNG of a figure: ``fig_X_Y.png``, or ``<stem>.png`` beyond the book."""
    return f"{figure}.png" if is_beyond(figure) else f"fig_{figure.replace('.', '_')}.png"


def figure_name(figure: str) -> str:
    """The figure's name in messages: "Fig. X.Y", or the preset's stem beyond the book."""
    return figure if is_beyond(figure) else f"Fig. {figure}"


def with_grid(scn: Scenario, grid: tuple[int, int] | None) -> Scenario:
    """``scn`` on the grid (n_ξ, n_η) (one row for the thin tyre); unchanged for None."""
    if grid is None:
        return scn
    n_xi, n_eta = (int(g) for g in grid)
    return scn.with_solve(grid=[n_xi, 1 if scn.tyre.thin else n_eta])


# ------------------------------------------------------------------------------ drawing helpers
def _row(result: Any) -> dict[str, np.ndarray]:
    """The centre row (η nearest 0) of a result's fields: ξ̄ = ξ/ξT and the stresses in kPa."""
    f = result.fields
    y = np.asarray(f.y, dtype=float)
    j = int(np.argmin(np.abs(y[:, 0] if y.ndim == 2 else y)))
    xi = np.asarray(f.xi, dtype=float)[j]
    n = xi.size
    grid = result.grid
    if grid is not None and hasattr(grid, "row_nodes"):
        n = int(grid.row_nodes[j])
    xi = xi[:n]
    xit = float(xi[-1]) if xi[-1] > 0 else 2.0 * result.params.a
    out = {"xi_bar": xi / xit}
    for k in ("qx", "qy", "qz"):
        out[k] = np.asarray(getattr(f, k), dtype=float)[j][:n] / 1e3
    out["qt"] = np.hypot(out["qx"], out["qy"])
    return out


def _stress_axes(ax: Any, title: str, ylabel: str) -> None:
    ax.set_xlabel("ξ̄ = ξ/2a [-]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.legend(fontsize=7)


def _bound(ax: Any, row: dict[str, np.ndarray], mu: float, signed: bool) -> None:
    if not math.isfinite(mu):
        return
    ax.plot(row["xi_bar"], mu * row["qz"], color="0.45", lw=1.0, ls="--", label="±μqz" if signed else "μqz")
    if signed:
        ax.plot(row["xi_bar"], -mu * row["qz"], color="0.45", lw=1.0, ls="--")


def _curves(ax: Any, fam: Any, marker: tuple[float, float] | None = None) -> None:
    draw_plot(ax, make_plot_data(fam, marker=marker), highlight_first=False)


def _view(ax: Any, result: Any, scn: Scenario | None = None) -> None:
    opts = DisplayOptions()
    scene = merge_scenes(
        build_static_scene(result.params, opts), build_patch_scene(result, opts, scenario=scn)
    )
    draw_scene(ax, scene, default_camera(result.params.a), labels=False)


def _snapshots(fig: Any, scn: Scenario, s_bars: tuple[float, ...], key: str, title: str, pos: Any) -> Any:
    run = api.solve_transient(scn)
    ax = fig.add_subplot(*pos)
    a2 = 2.0 * scn.tyre.a
    row = None
    for i, sb in enumerate(s_bars):
        r = run.snapshot(sb * a2)
        row = _row(r)
        ax.plot(row["xi_bar"], check_finite(f"{key} at s̄ = {sb:g}", row[key]), color=COLORS[i % 7],
                ls=STYLES[i % 5], lw=1.6, label=f"s̄ = {sb:.3g}")  # fmt: skip
    if row is not None:
        _bound(ax, row, scn.tyre.mu, signed=True)
    _stress_axes(ax, title, f"{key} [kPa]")
    return run


def _transient_models(ax: Any, scn: Scenario, key: str, title: str, runs: list[tuple[str, Scenario]]) -> None:
    for i, (lab, s) in enumerate(runs):
        run = api.solve_transient(s)
        x = run.s / (2.0 * s.tyre.a)
        for j, (m, out) in enumerate(run.models.items()):
            ax.plot(x, check_finite(f"{m} {key}", out[key]), color=COLORS[j % 7], ls=STYLES[i % 5], lw=1.4,
                    label=f"{MODEL_LABELS.get(m, m)}, {lab}")  # fmt: skip
    ax.set_xlabel("s̄ = s/2a [-]")
    ax.set_ylabel(f"{key} [{'N m' if key == 'Mz' else 'N'}]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=6)


# ------------------------------------------------------------------------------ renderers
def _fig_3_1(fig: Any, scn: Scenario) -> None:
    ex, ey = (scn.slip.sigma_x, scn.slip.sigma_y)
    m = math.hypot(ex, ey) or 1.0
    ax = fig.add_subplot(1, 2, 1)
    row = None
    for i, sig in enumerate((0.07, 0.14, 0.21)):
        r = api.solve(scn.replace_slip(sigma_x=sig * ex / m, sigma_y=sig * ey / m))
        row = _row(r)
        ax.plot(row["xi_bar"], row["qt"], color=COLORS[i], lw=1.8,
                label=f"σ = {sig:g}: Ft = {100 * float(r.Ft_over_muFz):.0f} % of μFz")  # fmt: skip
    _bound(ax, row, scn.tyre.mu, signed=False)
    _stress_axes(ax, "total shear stress |qt| on the centre line", "|qt| [kPa]")
    _view(fig.add_subplot(1, 2, 2, projection="3d"), api.solve(scn))


def _fig_3_2(fig: Any, scn: Scenario) -> None:
    surf = sweeps.force_surface(scn, n=41)
    X, Y = np.meshgrid(surf.x, surf.y, indexing="ij")
    for i, (name, Z) in enumerate((("Fx", surf.Fx), ("Fy", surf.Fy), ("Ft", surf.Ft))):
        ax = fig.add_subplot(1, 3, i + 1, projection="3d")
        ax.plot_surface(X, Y, check_finite(name, Z), cmap="viridis", linewidth=0, antialiased=True)
        ax.set_xlabel("σx [-]")
        ax.set_ylabel("σy [-]")
        ax.set_zlabel(f"{name} [N]")
        ax.set_title(f"{name}(σx, σy)", fontsize=10)


def _fig_3_3(fig: Any, scn: Scenario) -> None:
    fy, mz, _ = sweeps.lateral_curves(scn, longitudinal=(0.0, 0.05, 0.1, 0.2), n=241)
    _curves(fig.add_subplot(1, 2, 1), fy)
    _curves(fig.add_subplot(1, 2, 2), mz)


def _fig_3_4(fig: Any, scn: Scenario) -> None:
    lat = (0.03, 0.06, 0.1, 0.15, 0.2, 0.3)
    for i, (d, name) in enumerate((("theoretical", "σy"), ("practical", "κy"))):
        ax = fig.add_subplot(1, 2, i + 1)
        _curves(ax, sweeps.friction_circle(scn, lateral=lat, definition=d, n=181))
        t = np.linspace(0, math.pi, 181)
        F = scn.tyre.mu * scn.tyre.Fz
        ax.plot(F * np.cos(t), F * np.sin(t), color="0.5", lw=0.8, ls=":", label="|Ft| = μFz")
        ax.set_title(f"friction circle at constant {name} ({d} slips)", fontsize=10)
        ax.set_aspect("equal", adjustable="box")
        ax.legend(fontsize=7)


def _fig_3_5(fig: Any, scn: Scenario) -> None:
    ax = fig.add_subplot(1, 1, 1)
    row = None
    for i, phi in enumerate((3.0, 15.0, 30.0)):
        r = api.solve(scn.replace_slip(sigma_x=0.0, sigma_y=0.0, phi=phi))
        row = _row(r)
        pct = 100 * float(r.Fy) / (scn.tyre.mu * scn.tyre.Fz)
        ax.plot(
            row["xi_bar"],
            row["qy"],
            color=COLORS[i],
            lw=1.8,
            label=f"ϕ = {phi:g} 1/m: Fy = {pct:.1f} % of μFz",
        )
    _bound(ax, row, scn.tyre.mu, signed=True)
    _stress_axes(ax, "lateral stress in pure spin (thin tyre)", "qy [kPa]")


def _fig_3_6(fig: Any, scn: Scenario) -> None:
    fy, mz = sweeps.spin_curves(scn.replace_slip(sigma_x=0.0, sigma_y=0.0), n=401)
    _curves(fig.add_subplot(1, 2, 1), fy)
    _curves(fig.add_subplot(1, 2, 2), mz)


def _fig_3_7(fig: Any, scn: Scenario) -> None:
    sy = np.linspace(-0.6, 0.6, 241)
    fams: dict[str, list] = {"Fy": [], "Mz": []}
    for phi in (0.0, 1.0, 2.0, 3.0):
        r = api.sweep(scn.replace_slip(phi=phi), sigma_y=sy)
        for k in fams:
            fams[k].append(sweeps.Curve("sigma_y", k, sy, np.asarray(getattr(r, k)), {"phi": phi}))
    for i, k in enumerate(("Fy", "Mz")):
        fam = sweeps.CurveFamily(k, f"{k} against σy for subcritical spins", "Fig. 3.7", tuple(fams[k]))
        _curves(fig.add_subplot(1, 2, i + 1), fam)


def _fig_4_1(fig: Any, scn: Scenario) -> None:
    run = _snapshots(fig, scn, (1.0 / 3.0,), "qy", "transient lateral stress at s̄ = 1/3", (1, 2, 1))
    ax = fig.add_subplot(1, 2, 2)
    draw_plot(ax, transient_plot_data(run, 1.0 / 3.0)["transient_Fy"])


def _four_snapshots(fig: Any, scn: Scenario) -> None:
    key = "qy"
    run = _snapshots(
        fig, scn, (0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0), key, "transient qy at s̄ = 0, 1/3, 2/3, 1", (1, 2, 1)
    )
    draw_plot(fig.add_subplot(1, 2, 2), transient_plot_data(run, 1.0)["transient_Fy"])


def _fig_4_4(fig: Any, scn: Scenario) -> None:
    sb = (0.25, 0.5, 1.0, 2.0, 4.0)
    lon = scn.replace_slip(sigma_x=0.14, sigma_y=0.0)
    lat = scn.replace_slip(sigma_x=0.0, sigma_y=0.14)
    top = scn.transient.distance / (2.0 * scn.tyre.a)
    sb = tuple(s for s in sb if s <= top)
    _snapshots(fig, lon, sb, "qx", "(a) qx(ξ, s) for σx = 0.14", (1, 2, 1))
    _snapshots(fig, lat, sb, "qy", "(b) qy(ξ, s) for σy = 0.14", (1, 2, 2))


def _fig_4_5(fig: Any, scn: Scenario) -> None:
    sb = tuple(s for s in (0.25, 0.5, 1.0, 2.0, 4.0) if s <= scn.transient.distance / (2.0 * scn.tyre.a))
    _snapshots(
        fig, scn.replace_slip(sigma_y=0.14, phi=0.07), sb, "qy", "(a) σy = 0.14, ϕ = +0.07 1/m", (1, 2, 1)
    )
    _snapshots(
        fig, scn.replace_slip(sigma_y=0.14, phi=-0.07), sb, "qy", "(b) σy = 0.14, ϕ = −0.07 1/m", (1, 2, 2)
    )


def _fig_6_1(fig: Any, scn: Scenario) -> None:
    # a polar grid up to the friction circle (σ̂ rises with infinite slope to σcr there, (6.52))
    F = scn.tyre.mu * scn.tyre.Fz
    r = F * (1.0 - 1e-9) * np.sin(np.linspace(0.0, 0.5 * math.pi, 41))
    t = np.linspace(0.0, 2.0 * math.pi, 73)
    R, T = np.meshgrid(r, t, indexing="ij")
    fx, fy = R * np.cos(T), R * np.sin(T)
    sx, sy = models.translational_slip_function(scn.tyre, fx, fy)
    for i, (name, Z) in enumerate((("σ̂x", sx), ("σ̂y", sy), ("σ̂", np.hypot(sx, sy)))):
        ax = fig.add_subplot(1, 3, i + 1, projection="3d")
        ax.plot_surface(fx, fy, check_finite(name, Z), cmap="viridis", linewidth=0)
        ax.set_xlabel("Fx [N]")
        ax.set_ylabel("Fy [N]")
        ax.set_zlabel(f"{name} [-]")
        ax.set_title(f"({'abc'[i]}) {name}(Fx, Fy) (6.52)", fontsize=10)


def _fig_6_2(fig: Any, scn: Scenario) -> None:
    ax = fig.add_subplot(1, 2, 1)
    chi = np.linspace(0.0, 1.0, 201)
    ax.plot(chi, 100.0 * (1.0 - (1.0 - chi) ** 3), color=COLORS[0], lw=1.6, label="1 − (1 − χλ)³")
    for i, c in enumerate((1.0 / 3.0, 0.57, 0.75)):
        sig = c * scn.tyre.sigma_cr / math.sqrt(2)
        r = api.solve(scn.replace_slip(sigma_x=sig, sigma_y=sig), fields=False)
        ax.plot([c], [100.0 * float(r.Ft_over_muFz)], "o", color=COLORS[i + 1],
                label=f"χλ = {c:.3g}: {100 * float(r.Ft_over_muFz):.2f} %")  # fmt: skip
    ax.set_xlabel("χλ [-]")
    ax.set_ylabel("Ft/μFz at σ = χλσcr [%]")
    ax.set_title("maximum steady force below the transient critical slip", fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=7)
    ax2 = fig.add_subplot(1, 2, 2)
    run = api.solve_transient(scn)
    F = scn.tyre.mu * scn.tyre.Fz
    t = np.linspace(0, 2 * math.pi, 361)
    ax2.plot(F * np.cos(t), F * np.sin(t), color="0.5", lw=0.8, ls=":", label="|Ft| = μFz")
    for j, (m, out) in enumerate(run.models.items()):
        ax2.plot(out["Fx"], out["Fy"], color=COLORS[j], lw=1.6, label=MODEL_LABELS.get(m, m))
    ax2.set_xlabel("Fx [N]")
    ax2.set_ylabel("Fy [N]")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_title(f"two-regime force path, χλ = {models.chi_lambda(scn.tyre):.3g}", fontsize=10)
    ax2.grid(True, lw=0.4, alpha=0.5)
    ax2.legend(fontsize=7)


def _fig_6_3(fig: Any, scn: Scenario) -> None:
    # the book's figure has the nonlinear models only (the linear single contact point tends to
    # its own linear law Cσσ, far above the others)
    keep = [m for m in scn.transient.models if m != "scp_linear"]
    scn = scn.with_overrides([("transient", "models", keep)]) if keep else scn
    runs_x = [(f"σx = {v:g}", scn.replace_slip(sigma_x=v, sigma_y=0.0)) for v in (0.07, 0.21)]
    runs_y = [(f"σy = {v:g}", scn.replace_slip(sigma_x=0.0, sigma_y=v)) for v in (0.07, 0.21)]
    _transient_models(fig.add_subplot(1, 2, 1), scn, "Fx", "(a) Fx(s), longitudinal steps", runs_x)
    _transient_models(fig.add_subplot(1, 2, 2), scn, "Fy", "(b) Fy(s), lateral steps", runs_y)


def _fig_6_4(fig: Any, scn: Scenario) -> None:
    for i, (sx, sy) in enumerate(((0.12, 0.12), (0.085, 0.14), (0.14, 0.085))):
        s = scn.replace_slip(sigma_x=sx, sigma_y=sy)
        ax = fig.add_subplot(1, 3, i + 1)
        run = api.solve_transient(s)
        x = run.s / (2.0 * s.tyre.a)
        for j, (m, out) in enumerate(run.models.items()):
            for key, ls in (("Fx", "-"), ("Fy", "--")):
                ax.plot(x, check_finite(f"{m} {key}", out[key]), color=COLORS[j % 7], ls=ls, lw=1.3,
                        label=f"{key}, {MODEL_LABELS.get(m, m)}")  # fmt: skip
        ax.set_xlabel("s̄ = s/2a [-]")
        ax.set_ylabel("Fx (solid), Fy (dashed) [N]")
        ax.set_title(f"({'abc'[i]}) σx = {sx:g}, σy = {sy:g}", fontsize=10)
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=5)


def _fig_6_5(fig: Any, scn: Scenario) -> None:
    runs_x = [(f"σx = {v:g}", scn.replace_slip(sigma_x=v, sigma_y=0.0)) for v in (0.015, 0.03)]
    runs_y = [(f"σy = {v:g}", scn.replace_slip(sigma_x=0.0, sigma_y=v)) for v in (0.015, 0.03)]
    _transient_models(fig.add_subplot(1, 2, 1), scn, "Fx", "(a) Fx(s), linear models", runs_x)
    _transient_models(fig.add_subplot(1, 2, 2), scn, "Mz", "(b) Mz(s), linear models", runs_y)


def _fig_5_2(fig: Any, scn: Scenario) -> None:
    """Domains P1, P2, P3 (5.31) seen from above, with the circles C1-C4 (5.34), trajectories
    (5.15a), and the deflection |u| along a row crossing C3 (the jump)."""
    from ..core import exact

    r = api.solve(scn)
    p, pg = scn.tyre, scn.slip.phi_gamma
    ax = fig.add_subplot(1, 2, 1)
    g = r.grid
    dom = np.asarray(r.domains)
    cols = {1: "#f0e442", 2: "#cc79a7", 3: "#009e73"}
    for d, c in cols.items():
        m = dom == d
        if m.any():
            ax.scatter(g.x[m], g.y[m], s=9, marker="s", color=c, label=f"P{d}", linewidths=0)
    for tr in exact.trajectories(p, pg, n=11):
        ax.plot(tr[:, 0], tr[:, 1], color="0.3", lw=0.6)
    cy = 1.0 / pg
    t = np.linspace(-np.pi, np.pi, 721)
    a, b, sg = p.a, p.b, math.copysign(1.0, pg)
    radii = {"C1": abs(b * sg - cy), "C2": math.hypot(b * sg - cy, a), "C3": abs(b * sg + cy),
             "C4": math.hypot(b * sg + cy, a)}  # fmt: skip
    for i, (name, R) in enumerate(radii.items()):
        x, y = R * np.sin(t), cy + R * np.cos(t)
        keep = (np.abs(x) <= a) & (np.abs(y) <= b)
        x, y = np.where(keep, x, np.nan), np.where(keep, y, np.nan)
        ax.plot(x, y, color=COLORS[i % len(COLORS)], lw=1.2, ls="--", label=name)
    ax.plot([a, a, -a, -a, a], [-b, b, b, -b, -b], color="k", lw=1.0)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(axis_label("x (m)"))
    ax.set_ylabel(axis_label("y (m)"))
    ax.set_title(f"domains of the steady solution, ϕγ = {pg:g} 1/m (Cγ at y = {cy:.3g} m)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    ax2 = fig.add_subplot(1, 2, 2)
    j = int(np.argmin(g.eta)) if sg > 0 else int(np.argmax(g.eta))  # the row nearest y = −b sgn ϕγ
    u = np.hypot(r.fields.ux[j], r.fields.uy[j]) * 1e3
    ax2.plot(g.x[j], u, color=COLORS[0], lw=1.5, label=f"|u| on the row y = {g.eta[j]:.3g} m")
    jump = np.nonzero(np.diff(dom[j]) != 0)[0]
    for k in jump:
        ax2.axvline(0.5 * (g.x[j, k] + g.x[j, k + 1]), color="0.5", ls=":", lw=1)
    ax2.invert_xaxis()
    ax2.set_xlabel(axis_label("x (m)") + " (leading edge left)")
    ax2.set_ylabel("|u| [mm]")
    ax2.set_title("deflection along a row: continuous on C2, a jump on C3", fontsize=10)
    ax2.legend(fontsize=7)


def _fig_5_3(fig: Any, scn: Scenario) -> None:
    """Classic (solid) against exact (dashed): Fy against Fx (a) and Mz against σx (b) for
    several σy (Sect. 5.2)."""
    sl = scn.slip
    sx = np.linspace(-0.6, 0.6, 61)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for i, sy in enumerate((0.02, 0.05, 0.1, 0.2, 0.3)):
        s = scn.replace_slip(sigma_x=0.0, sigma_y=sy, phi_gamma=sl.phi_gamma, phi_psi=sl.phi_psi)
        for theory, ls in (("classic", "-"), ("exact", "--")):
            r = api.sweep(s.with_solve(theory=theory), sigma_x=sx)
            check_finite(f"Fig. 5.3 {theory} curve", np.stack([r.Fx, r.Fy, r.Mz]))
            lab = f"σy = {sy:g} ({theory})"
            ax1.plot(r.Fx, r.Fy, color=COLORS[i], ls=ls, lw=1.3, label=lab)
            ax2.plot(sx, r.Mz, color=COLORS[i], ls=ls, lw=1.3, label=lab)
    F = scn.tyre.mu * scn.tyre.Fz
    t = np.linspace(0, math.pi, 181)
    ax1.plot(F * np.cos(t), F * np.sin(t), color="0.5", lw=0.8, ls=":", label="|Ft| = μFz")
    ax1.set_aspect("equal", adjustable="box")
    ax1.set_xlabel(axis_label("Fx (N)"))
    ax1.set_ylabel(axis_label("Fy (N)"))
    ax1.set_title(f"(a) Fy against Fx, ϕ = {sl.phi:.3g} 1/m, χγ = {sl.phi_gamma / sl.phi:.2g}", fontsize=10)
    ax2.set_xlabel(axis_label("σx (-)"))
    ax2.set_ylabel(axis_label("Mz (N m)"))
    ax2.set_title("(b) Mz against σx (solid: classic, dashed: exact)", fontsize=10)
    ax1.legend(fontsize=6, ncol=2)
    ax2.grid(alpha=0.3)
    ax1.grid(alpha=0.3)


def _generic(fig: Any, scn: Scenario) -> None:
    """Any other figure preset: steady 3-D view and Fy, Mz curves; transient model curves."""
    if scn.transient is not None:
        run = api.solve_transient(scn)
        top = scn.transient.distance / (2.0 * scn.tyre.a)
        plots = transient_plot_data(run, top)
        for i, k in enumerate(("Fx", "Fy", "Mz")):
            draw_plot(fig.add_subplot(1, 3, i + 1), plots[f"transient_{k}"])
        return
    r = api.solve(scn)
    _view(fig.add_subplot(1, 3, 1, projection="3d"), r, scn)
    plots = plot_data(plan_view(scn, r), REST)  # the explorer's view plan
    draw_plot(fig.add_subplot(1, 3, 2), plots["lateral_Fy"])
    draw_plot(fig.add_subplot(1, 3, 3), plots["lateral_Mz"])


# ------------------------------------------------------------------------------ beyond the book
def _row_beside_book(ax: Any, scns: list[tuple[str, Scenario]], key: str, title: str) -> None:
    """The centre-row stress ``key`` of each (label, scenario) solid with its friction bounds
    (μs·qz dotted and, for a law with a kinetic coefficient, μk·qz dash-dotted), and the book's
    tyre (parabolic pressure (3.9), Coulomb with μ = μs) of the first one dashed."""
    book = book_baseline(scns[0][1])
    rb = _row(api.solve(book))
    ax.plot(rb["xi_bar"], check_finite(f"book {key}", rb[key]), color="0.35", ls="--", lw=1.4,
            label="the book's tyre (parabola, Coulomb)")  # fmt: skip
    for i, (lab, scn) in enumerate(scns):
        row = _row(api.solve(scn))
        ax.plot(row["xi_bar"], check_finite(f"{lab} {key}", row[key]), color=COLORS[i % 7], lw=1.8, label=lab)
    mu_s = float(scns[0][1].tyre.mu)
    law = scns[0][1].tyre.friction
    ax.plot(row["xi_bar"], mu_s * row["qz"], color="0.45", lw=1.0, ls=":", label="μs·qz")
    mu_k = getattr(law, "mu_k", None)
    if mu_k is not None and mu_k < mu_s:
        ax.plot(row["xi_bar"], mu_k * row["qz"], color="0.45", lw=1.0, ls="-.", label="μk·qz")
    _stress_axes(ax, title, f"{key} [kPa]")


def _beyond_steady(fig: Any, scn: Scenario) -> None:
    """A law beyond the book, steady state: the centre-row stress beside the book's tyre, the
    3-D view and the view plan's Fy and Mz curves (the book's tyre dashed)."""
    r = api.solve(scn)
    _row_beside_book(fig.add_subplot(2, 2, 1), [(f"this law, σy = {scn.slip.sigma_y:g}", scn)], "qy",
                     "lateral stress qy on the centre line")  # fmt: skip
    _view(fig.add_subplot(2, 2, 2, projection="3d"), r, scn)
    plots = plot_data(plan_view(scn, r), REST)  # the explorer's view plan
    draw_plot(fig.add_subplot(2, 2, 3), plots["lateral_Fy"])
    draw_plot(fig.add_subplot(2, 2, 4), plots["lateral_Mz"])


def _beyond_speed(fig: Any, scn: Scenario) -> None:
    """Speed-dependent friction: the view plan's Fy(σy) at the preset's Vr, Fy(σy) at the three
    speeds of the note, and the centre-row stress at each, the book's tyre dashed."""
    r = api.solve(scn)
    plots = plot_data(plan_view(scn, r), REST)
    draw_plot(fig.add_subplot(2, 2, 1), plots["lateral_Fy"])
    at = [(f"Vr = {vr:g} m/s", scn.with_overrides([("slip", "Vr", vr)])) for vr in beyond.SPEEDS]
    fams = [sweeps.lateral_curves(s, longitudinal=(0.0,), n=121)[0] for _, s in at]
    book = sweeps.lateral_curves(book_baseline(scn), longitudinal=(0.0,), n=121)[0]
    curves = tuple(Curve(c.x_key, c.y_key, c.x, c.y, {"Vr": vr})
                   for f, vr in zip(fams, beyond.SPEEDS) for c in f.curves[:1])  # fmt: skip
    fam = CurveFamily("speeds", "Fy against σy at three rolling speeds", "", curves)
    pd = make_overlay_plot_data(fam, CurveFamily(book.name, book.title, "", book.curves[:1]),
                                tags=("this law", "book"))  # fmt: skip
    labels = [f"Vr = {vr:g} m/s" for vr in beyond.SPEEDS] + ["the book's tyre (Coulomb, μ = μs)"]
    draw_plot(fig.add_subplot(2, 2, 2), replace(pd, labels=tuple(labels[: len(pd.labels)])),
              highlight_first=False)  # fmt: skip
    _row_beside_book(
        fig.add_subplot(2, 2, 3), at, "qy", f"qy on the centre line at σy = {scn.slip.sigma_y:g}"
    )
    _view(fig.add_subplot(2, 2, 4, projection="3d"), r, scn)


def _beyond_transient(fig: Any, scn: Scenario) -> None:
    """A transient in time at two speeds: Fy against t = s/Vr (the relaxation is faster at the
    higher speed) and against s̄ = s/2a, the book's axis (nearly one curve); the steady Fy and
    its 63 % dashed, the time to reach it marked."""
    steady = float(api.solve(scn.replace(transient=None), fields=False).Fy)
    runs = [(vr, beyond.timed_run(scn, vr)) for vr in beyond.TIMED_SPEEDS]
    for k, axis in enumerate(("t", "s_bar")):
        ax = fig.add_subplot(1, 2, k + 1)
        for i, (vr, run) in enumerate(runs):
            pd = transient_plot_data(run, 0.0, axis)["transient_Fy"]  # the view plan's axis
            ta = make_time_axis(run.scenario, axis)
            x = ta.of_s(np.asarray(run.s, dtype=float))
            fy = check_finite(f"Fy at Vr = {vr:g}", run.models["full_contact_patch"]["Fy"])
            ax.plot(x, fy, color=COLORS[i], lw=1.8, label=f"Vr = {vr:g} m/s")
            t63 = beyond.rise_time(run, beyond.RISE * steady)
            if math.isfinite(t63):
                x63 = ta.of_s(t63 * vr)
                ax.plot([x63], [beyond.RISE * steady], "o", color=COLORS[i], ms=6,
                        label=f"63 % at {axis_value(ta, x63)}")  # fmt: skip
        ax.axhline(steady, color="0.35", ls="--", lw=1.2, label=f"steady Fy = {steady:.0f} N")
        ax.axhline(beyond.RISE * steady, color="0.6", ls="--", lw=0.9, label="63 % of the steady Fy")
        ax.set_xlabel(axis_label(pd.x_label))
        ax.set_ylabel(axis_label("Fy (N)"))
        ax.set_title(f"Fy against {'time t = s/Vr' if axis == 't' else 's̄ = s/2a (the book’s axis)'}",
                     fontsize=10)  # fmt: skip
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=7, loc="lower right")


def axis_value(ta: Any, x: float) -> str:
    """A value on a time axis with its unit ("13.8 ms", "s̄ = 0.92")."""
    return f"s̄ = {x:.3g}" if ta.key == "s_bar" else f"{x:.3g} {ta.unit}"


RENDERERS: dict[str, Callable[[Any, Scenario], None]] = {
    "3.1": _fig_3_1, "3.2": _fig_3_2, "3.3": _fig_3_3, "3.4": _fig_3_4, "3.5": _fig_3_5, "3.6": _fig_3_6,
    "3.7": _fig_3_7, "4.1": _fig_4_1, "4.2": _four_snapshots, "4.3": _four_snapshots, "4.4": _fig_4_4,
    "4.5": _fig_4_5, "5.2": _fig_5_2, "5.3": _fig_5_3, "5.4": _fig_5_3,
    "6.1": _fig_6_1, "6.2": _fig_6_2, "6.3": _fig_6_3, "6.4": _fig_6_4, "6.5": _fig_6_5,
    "beyond_uniform_pressure": _beyond_steady, "beyond_bimodal_pressure": _beyond_steady,
    "beyond_static_kinetic": _beyond_steady, "beyond_speed_dependence": _beyond_speed,
    "beyond_transient_time": _beyond_transient,
}  # fmt: skip


def display_title(figure: str, scn: Scenario) -> str:
    """The preset's title, prefixed with "Fig. X.Y" unless it already starts with it (beyond
    the book: the title)."""
    t = scn.title
    return t if is_beyond(figure) or t.startswith(f"Fig. {figure}") else f"Fig. {figure}: {t}"


def render_figure(figure: str, scn: Scenario, width: int = WIDTH, height: int = HEIGHT) -> bytes:
    """The PNG of one figure preset (its dedicated renderer, or the generic one; a preset beyond
    the book without one of its own: the steady or transient generic rendering)."""
    fig = new_figure(width, height)
    RENDERERS.get(figure, _generic)(fig, scn)
    fig.suptitle(display_title(figure, scn), fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return figure_bytes(fig, "png")


# ------------------------------------------------------------------------------ the command
def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "–"
    return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _values_table(e: FigureEntry, source: str) -> list[str]:
    if not e.values:
        return [f"The {source} prints no numbers for this figure.", ""]
    lines = [f"| quantity | the {source} | patchviz | unit | |", "|---|---|---|---|---|"]
    for bv, v in e.values:
        ok = bv.check(v)
        mark = "–" if ok is None else ("✓" if ok else "✗")
        lines.append(f"| {_md(bv.label)} | {_md(bv.printed)} | {_fmt(v)} | {bv.unit} | {mark} |")
    return [*lines, ""]


def write_index(entries: list[FigureEntry], out: Path, grid: tuple[int, int] | None) -> Path:
    """``index.md``: per figure the PNG, the preset's note, and a table of the book's numbers
    (beyond the book: the numbers its note quotes) against the values patchviz computed."""
    lines = [
        "# The book's figures, regenerated by patchviz",
        "",
        "L. Romano, *Advanced Brush Tyre Modelling* (Springer 2022). Each figure is rendered from its "
        "preset; the tables set the numbers the book prints beside the values patchviz computes "
        "(✓ agrees within the book's rounding, ✗ does not, – the book prints no number there).",
        "",
        f"Grid: {'each preset’s own' if grid is None else f'{grid[0]} × {grid[1]} (n_ξ × n_η)'}.",
        "",
    ]
    first_beyond = True
    for e in entries:
        scn = e.scenario
        if is_beyond(e.figure) and first_beyond:
            first_beyond = False
            lines += ["# Beyond the book", "",
                      "Presets with laws the book does not treat, or a transient in time; each drawn beside "
                      "the book's tyre (parabolic pressure, Coulomb friction with μ = μs) dashed, the tables "
                      "set the numbers the preset's note quotes beside the values computed.", ""]  # fmt: skip
        alt = e.figure if is_beyond(e.figure) else f"Fig. {e.figure}"
        lines += [f"## {_md(display_title(e.figure, scn))}", "", f"Preset: `{e.path.name}`", "",
                  f"![{alt}]({e.png})", ""]  # fmt: skip
        if scn.meta.get("note"):
            lines += [f"*What to look at:* {_md(scn.meta['note'])}", ""]
        lines += _values_table(e, "note" if is_beyond(e.figure) else "book")
    path = out / "index.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def book_values(figure: str, scn: Scenario) -> tuple[tuple[BookValue, float], ...]:
    """(book value, computed value) of one figure (beyond the book: the note's values)."""
    if is_beyond(figure):
        return beyond.note_values(figure, scn)
    return tuple((bv, float(bv.compute(scn))) for bv in BOOK.get(figure, ()))


def run_figures(
    out: str | Path,
    grid: tuple[int, int] | None = None,
    folder: Path | None = None,
    progress: Progress = no_progress,
    only: tuple[str, ...] | None = None,
) -> list[FigureEntry]:
    """Render every figure preset into ``out`` (created) as ``fig_X_Y.png`` (beyond the book:
    ``<stem>.png``) and write ``index.md``. ``only``: figures "X.Y", stems, or "beyond" (every
    preset beyond the book)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    found = figure_presets(folder)
    if only:
        found = [t for t in found if t[0] in only or ("beyond" in only and is_beyond(t[0]))]
    if not found:
        raise ValueError(
            'no preset with a figure reference (reference = "Fig. X.Y", or "Beyond the book: ...") was found'
            + (f" among {', '.join(only)}" if only else "")
        )
    entries = []
    for k, (figure, path, scn) in enumerate(found):
        progress(k / len(found), figure_name(figure))
        s = with_grid(scn, grid)
        png = png_name(figure)
        (out / png).write_bytes(render_figure(figure, s))
        entries.append(FigureEntry(figure, path, s, png, book_values(figure, s)))
    write_index(entries, out, grid)
    progress(1.0, "done")
    return entries


__all__ = ["FigureEntry", "RENDERERS", "figure_name", "figure_presets", "is_beyond", "png_name",
           "render_figure", "run_figures", "write_index", "axis_label"]  # fmt: skip
