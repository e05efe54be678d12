"""Benchmark of the transient solver (book Ch. 4).

1. Time of a full transient over three contact lengths (distance = 6a) on the default grid
   (100 × 40 cells, step = one cell, 300 steps), Table 6.1 tyre, rigid and compliant carcass
   (C'x = 6·10⁵, C'y = 2.4·10⁵ N/m), with every step's fields stored (default) and forces only.
2. Errors against the closed forms of Ch. 4 at several grids:
   vanishing sliding (4.11) (node values; the ellipse's partial trailing cells included),
   travelling-edge velocity (4.16) (ellipse, |y| < 0.75b), pure-lateral transient forces from
   (4.17)-(4.19), sliding edge (4.28) and its speed (4.23)/(4.31), pure-spin sliding edge (4.39)
   and speed (4.38)/(4.41) (thin tyre), constant input at s = 2a against the steady solver (4.11),
   compliant steady state against the rigid one.

3. When the core has the law registry (patchviz.core.laws): the cost of each law's transient
   (rigid and compliant carcass, 100 × 40, 300 steps, forces only) relative to Coulomb's.

Run:  python benchmarks/bench_transient.py [--repeat 30]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import numpy as np

from patchviz.core import make_grid, table_6_1
from patchviz.core.steady import solve_numerical
from patchviz.core.transient import (
    TransientInput,
    lateral_closed_forces,
    make_transient_grid,
    sliding_edge_lateral,
    sliding_edge_lateral_velocity,
    sliding_edge_spin,
    sliding_edge_spin_velocity,
    solve_transient,
    steady_field,
    travelling_edge_velocity,
    vanishing_sliding_field,
)


def median_time(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm-up (JIT cache load)
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), float(np.min(ts))


def timings(repeat: int) -> None:
    rigid = table_6_1("rectangular")
    comp = table_6_1("rectangular", compliant=True)
    a = rigid.a
    print(f"\n== timing: distance 6a = {6 * a:.3f} m, grid 100 x 40, 300 steps, medians of {repeat} runs ==")
    print(f"{'carcass':10s} {'input':28s} {'store':6s} {'median':>10s} {'min':>10s} {'passes/step':>12s}")
    for name, p in (("rigid", rigid), ("compliant", comp)):
        for label, prog in (
            ("sigma_y = 0.14 (Fig. 4.4)", TransientInput.step(0.0, 0.14, 0.0)),
            ("(0.05, 0.1), phi = 1 1/m", TransientInput.step(0.05, 0.1, 1.0)),
        ):
            for store in ("all", "none"):

                def run(p=p, prog=prog, store=store):
                    return solve_transient(p, prog, 6 * a, store=store)

                med, mn = median_time(run, repeat)
                r = solve_transient(p, prog, 6 * a, store="none")
                passes = r.newton_iterations[1:].mean()
                print(
                    f"{name:10s} {label:28s} {store:6s} {med * 1e3:7.2f} ms {mn * 1e3:7.2f} ms {passes:12.2f}"
                )


def errors() -> None:
    rect, ell, thin = table_6_1("rectangular"), table_6_1("elliptical"), table_6_1("rectangular", thin=True)
    a = rect.a
    mufz = rect.mu * rect.Fz
    print("\n== errors against the closed forms (max over the run) ==")
    cols = (
        "grid", "vs rect", "vs ell", "trav v", "Fy/muFz", "Mz/muFz a", "xiS/a", "vS", "spin xiS/a", "spin vS",
        "2a vs st", "comp st",
    )  # fmt: skip
    print(" ".join(f"{c:>10s}" for c in cols))
    for n_xi, n_eta in ((25, 10), (50, 20), (100, 40), (200, 80)):
        row = [f"{n_xi}x{n_eta}"]
        # (4.11) vanishing sliding, nonzero initial field (steady state of another input)
        sl, sl0 = (0.05, -0.08, 2.0), (0.0, 0.1, -3.0)
        for p in (rect, ell):
            pv = p.replace(mu=math.inf)
            g = make_transient_grid(pv, n_xi, n_eta)
            r = solve_transient(pv, TransientInput.step(*sl), 2 * a, grid=g, initial=("steady", sl0))
            xl = g.xL[:, None]

            def u0(xi, eta, xl=xl, sl0=sl0):  # steady state (4.11a) of the initial input
                return sl0[0] * xi - sl0[2] * eta * xi, sl0[1] * xi + sl0[2] * xi * (xl - 0.5 * xi)

            e = 0.0
            for k in range(r.s.size):
                ux, uy = vanishing_sliding_field(pv, g, sl, r.s[k], u0)
                e = max(e, np.abs(r.ux[k] - ux)[g.valid].max(), np.abs(r.uy[k] - uy)[g.valid].max())
            scale = max(np.abs(r.ux).max(), np.abs(r.uy).max())
            row.append(f"{e / scale:.2e}")
        # (4.16) travelling edge velocity, ellipse
        g = make_transient_grid(ell, n_xi, n_eta)
        r = solve_transient(ell, TransientInput.step(0.0, 0.1, 0.0), 1.5 * a, grid=g, store="all")
        v = r.edge_velocity("travelling")
        ve = travelling_edge_velocity(ell, g.eta)
        ok = np.isfinite(v[..., 0]) & (np.abs(g.eta) < 0.75 * ell.b)[None, :]
        row.append(f"{np.abs(v - ve[None])[ok].max():.2e}")
        # (4.17)-(4.19), (4.28), (4.31): pure lateral slip from zero, rectangle
        sy = 0.1
        g = make_transient_grid(rect, n_xi, n_eta)
        r = solve_transient(rect, TransientInput.step(0.0, sy, 0.0), 2 * a, grid=g)
        fy, mz = lateral_closed_forces(rect, sy, r.s)
        row += [f"{np.abs(r.Fy - fy).max() / mufz:.2e}", f"{np.abs(r.Mz - mz).max() / (mufz * a):.2e}"]
        lad = 2 * a * (1 - sy / rect.sigma_cr)
        sel = (r.s > 0.1 * a) & (r.s < lad - 0.05 * a)
        xi = r.edge_positions("sliding")[sel]
        row.append(f"{np.nanmax(np.abs(xi - sliding_edge_lateral(rect, sy, r.s[sel])[:, None])) / a:.2e}")
        vs = r.edge_velocity("sliding")[sel, :, 0]
        row.append(
            f"{np.nanmax(np.abs(vs - sliding_edge_lateral_velocity(rect, sy, r.s[sel])[:, None])):.2e}"
        )
        # (4.39), (4.41): pure spin from zero, thin tyre
        phi = 2.0
        gt = make_transient_grid(thin, 2 * n_xi, 1)
        r = solve_transient(thin, TransientInput.step(0.0, 0.0, phi), 2 * a, grid=gt)
        sel = (r.s > 0.05 * a) & (r.s < 1.7 * a)
        xi = r.edge_positions("sliding")[sel, 0]
        row.append(f"{np.nanmax(np.abs(xi - sliding_edge_spin(thin, phi, r.s[sel]))) / a:.2e}")
        vs = r.edge_velocity("sliding")[sel, 0, 0]
        row.append(f"{np.nanmax(np.abs(vs - sliding_edge_spin_velocity(thin, phi, r.s[sel]))):.2e}")
        # (4.11): constant input ends at s = 2a, equal to the steady solver there
        slc = (0.06, 0.11, 1.5)
        ini = ("steady", (-0.05, -0.2, -2.0))
        r = solve_transient(rect, TransientInput.step(*slc), 2 * a, grid=g, initial=ini, store="none")
        st = solve_numerical(rect, *slc, grid=make_grid(rect, n_xi, n_eta), fields=False)
        d = max(abs(r.Fx[-1] - st.Fx), abs(r.Fy[-1] - st.Fy), abs(r.Mz[-1] - st.Mz) / a) / mufz
        row.append(f"{d:.2e}")
        # compliant steady state equals the rigid one (60 a travelled)
        comp = table_6_1("rectangular", compliant=True)
        r = solve_transient(comp, TransientInput.step(*slc), 60 * a, grid=g, store="none")
        F = steady_field(rect, g, *slc)[2]
        d = max(abs(r.Fx[-1] - F[0]), abs(r.Fy[-1] - F[1]), abs(r.Mz[-1] - F[2]) / a) / mufz
        row.append(f"{d:.2e}")
        print(" ".join(f"{c:>10s}" for c in row))
    print(
        "columns: vs = vanishing sliding (4.11), max node error / max |u|;\n"
        "  trav v = travelling-edge velocity (4.16), ellipse, |y| < 0.75 b;\n"
        "  Fy, Mz = pure lateral transient (4.17)-(4.19); xiS, vS = sliding edge (4.28), its speed (4.23);\n"
        "  spin = thin tyre on a 2 n_xi line, (4.39), (4.41);\n"
        "  2a vs st = constant input at s = 2a against the steady solver;\n"
        "  comp st = compliant carcass after 60a against the rigid steady state (forces / muFz, Mz / muFz a)"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, "
        f"numpy {np.__version__}"
    )
    timings(args.repeat)
    errors()
    laws_timing(args.repeat)


def laws_timing(repeat: int) -> None:
    try:
        from patchviz.core import laws
    except ImportError:  # a core without the law registry
        return
    print(f"\n== laws: distance 6a, grid 100 x 40, 300 steps, store none, medians of {repeat} runs ==")
    prog = TransientInput.step(0.05, 0.1, 1.0)
    for carcass in ("rigid", "compliant"):
        base = table_6_1("rectangular", compliant=carcass == "compliant")
        cases = [
            ("parabolic + coulomb", base),
            ("bimodal 0.2", base.replace(pressure=laws.Bimodal(0.2))),
            ("static_kinetic 1/0.7", base.replace(friction=laws.StaticKinetic(1.0, 0.7))),
            ("velocity 1/0.7, vS 3", base.replace(friction=laws.Velocity(1.0, 0.7, 3.0, 1.0))),
        ]
        ref = None
        for label, p in cases:
            med, _ = median_time(lambda p=p: solve_transient(p, prog, 6 * p.a, store="none", Vr=10.0), repeat)
            ref = med if ref is None else ref
            print(f"{carcass:10s} {label:24s} {med * 1e3:8.2f} ms  {med / ref:5.2f} x")


if __name__ == "__main__":
    main()
