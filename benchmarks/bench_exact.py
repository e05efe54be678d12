"""Benchmark of the exact theory for large camber and turn spin (book Ch. 5).

Prints, in one run so that the ratios are not spoilt by a shared machine's noise:

1. the cost of a 60-point Gough curve (σx from −0.5 to 0.5, σy = 0.05, ϕγ = 3, ϕψ = 0.333 1/m,
   μ = 1) by the march along the circles (:func:`patchviz.core.exact.solve_exact_numerical`),
   by the per-node reference route that retraces every node's circle
   (:func:`patchviz.core.exact.solve_exact_traced`, the route before the march) and by the
   classic march on the same grid, timed interleaved (best of ``--repeat``);
2. the accuracy of the forces at 100 × 40 against converged references: the closed forms
   (5.16)-(5.43) on a 1600 × 640 grid for μ = ∞, and for limited friction the march on
   200 × 80 ... 1600 × 640 with a Richardson extrapolation at the fitted order;
3. the fitted order of the field error against the closed forms (μ = ∞, grids n × 16 as in the
   tests and n × 0.4n);
4. the time of a transient (61 outputs over 0.3 m at 100 × 40, limited friction).

Run:  python benchmarks/bench_exact.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from dataclasses import replace

import numpy as np

from patchviz.core import exact, table_6_1
from patchviz.core.grid import make_grid
from patchviz.core.steady import solve_numerical

PG, PP = 3.0, 0.333  # Figs. 5.3/5.4


def interleaved(fns: dict, repeat: int) -> dict:
    """Best time (s) of each function, the functions run in turn ``repeat`` times."""
    for f in fns.values():
        f()
    best = {k: math.inf for k in fns}
    for _ in range(repeat):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def forces(p, n: int, m: int, route=exact.solve_exact_numerical) -> np.ndarray:
    r = route(p, 0.05, 0.08, PG, PP, grid=make_grid(p, n, m), fields=False)
    return np.array([float(r.Fx), float(r.Fy), float(r.Mz)])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    cpu = "cpu"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"machine: {platform.machine()}, {cpu}, {os.cpu_count()} cores, python {platform.python_version()}")

    print("\n== 1. Gough curve, 60 points, mu = 1: march / traced / classic on the same grid ==")
    print(f"{'shape':>12} {'grid':>8} {'march':>9} {'traced':>9} {'classic':>9} {'march/cl':>9} "
          f"{'traced/cl':>9} {'geometry':>9}")  # fmt: skip
    sx = np.linspace(-0.5, 0.5, 60)
    for shape in ("rectangular", "elliptical"):
        p = table_6_1(shape)
        for n, m in ((30, 12), (50, 16), (100, 40)):
            g = make_grid(p, n, m)

            def fresh(p=p, g=g):  # the march with its geometry (circles, weights) built anew
                exact._NODE_CACHE.clear()
                exact.exact_march.circle_family.cache_clear()
                exact.solve_exact_numerical(p, sx, 0.05, PG, PP, grid=g, fields=False)

            t = interleaved(
                {
                    "march": lambda p=p, g=g: exact.solve_exact_numerical(
                        p, sx, 0.05, PG, PP, grid=g, fields=False
                    ),
                    "traced": lambda p=p, g=g: exact.solve_exact_traced(
                        p, sx, 0.05, PG, PP, grid=g, fields=False
                    ),
                    "classic": lambda p=p, g=g: solve_numerical(p, sx, 0.05, PG + PP, grid=g, fields=False),
                    "fresh": fresh,
                },
                args.repeat,
            )
            fresh = (t["fresh"] - t["march"]) * 1e3
            print(f"{shape:>12} {n:>4}x{m:<3} {t['march'] * 1e3:>7.2f}ms {t['traced'] * 1e3:>7.1f}ms "
                  f"{t['classic'] * 1e3:>7.2f}ms {t['march'] / t['classic']:>9.2f} "
                  f"{t['traced'] / t['classic']:>9.1f} {fresh:>7.2f}ms")  # fmt: skip

    print("\n== 2. forces at 100x40 against converged references (sigma = (0.05, 0.08)) ==")
    print("   errors of Fx, Fy in % of mu Fz (Fz for mu = inf), Mz in % of mu Fz a")
    print(f"{'shape':>12} {'mu':>5} {'route':>7} {'dFx %':>8} {'dFy %':>8} {'dMz %':>8} {'order':>6}")
    for shape in ("rectangular", "elliptical"):
        for mu in (math.inf, 1.0, 0.3, 0.05):
            p = replace(table_6_1(shape), mu=mu)
            scale = np.array([1.0, 1.0, p.a]) * p.Fz * (1.0 if math.isinf(mu) else mu)
            if math.isinf(mu):
                ref = forces(p, 1600, 640, exact.solve_exact_closed_form)
                order = float("nan")
            else:
                fs = {n: forces(p, n, int(0.4 * n)) for n in (200, 400, 800, 1600)}
                d1 = np.linalg.norm(fs[400] - fs[200])
                d2 = np.linalg.norm(fs[800] - fs[400])
                order = math.log2(d1 / d2) if d2 > 0 else 2.0
                q = 2.0 ** max(order, 1.0)
                ref = fs[1600] + (fs[1600] - fs[800]) / (q - 1.0)
            for name, route in (("march", exact.solve_exact_numerical), ("traced", exact.solve_exact_traced)):
                e = (forces(p, 100, 40, route) - ref) / scale * 100
                print(f"{shape:>12} {mu:>5g} {name:>7} {e[0]:>8.3f} {e[1]:>8.3f} {e[2]:>8.3f} {order:>6.2f}")

    print("\n== 3. field error against the closed forms (mu = inf), 99 % quantile, fitted order ==")
    for shape in ("rectangular", "elliptical"):
        p = replace(table_6_1(shape), mu=math.inf)
        for label, grids in (("n x 16", [(n, 16) for n in (24, 48, 96, 192)]),
                             ("n x 0.4n", [(n, int(0.4 * n)) for n in (25, 50, 100, 200)])):  # fmt: skip
            hs, errs = [], []
            for n, m in grids:
                g = make_grid(p, n, m)
                rn = exact.solve_exact_numerical(p, 0.05, 0.08, PG, PP, grid=g)
                rc = exact.solve_exact_closed_form(p, 0.05, 0.08, PG, PP, grid=g)
                same = rn.domains == rc.domains
                e = np.hypot(rn.fields.ux - rc.fields.ux, rn.fields.uy - rc.fields.uy)[same]
                hs.append(exact.grid_step(g))
                errs.append(float(np.quantile(e, 0.99)))
            order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
            print(f"{shape:>12} {label:>9}: " + " ".join(f"{v:.2e}" for v in errs) + f"  order {order:.2f}")

    print("\n== 4. transient (limited friction), step input, 0.3 m, 61 outputs ==")
    p = table_6_1("rectangular")
    for n, m in ((40, 16), (100, 40)):
        g = make_grid(p, n, m)
        t = interleaved(
            {
                "t": lambda g=g: exact.solve_exact_transient(
                    p, [0.0], 0.05, 0.1, PG, PP, 0.3, n_out=61, grid=g
                )
            },
            3,
        )
        print(f"  grid {n}x{m}: {t['t'] * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
