"""Benchmark of the exact theory for large camber and turn spin (book Ch. 5).

Prints, for several grids: the time of one steady solve by integration along the trajectories
(fields stored) and of the closed form (5.16)-(5.43), the node-field error of the numerical route
against the closed form with its fitted order, the cost of a batched Gough curve relative to the
classic march on the same grid (ratios in one run: timings on shared machines are noisy), and the
time of a transient run (5.22)-(5.26) with limited friction by the march along the circles and by
the traced reference route, with their ratio and the largest force differences between the two.

Run:  python benchmarks/bench_exact.py [--repeat 20] [--only steady|gough|transient]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
from dataclasses import replace

import numpy as np
from bench_steady import best_time  # the same timing helper (this folder is on sys.path)

from patchviz.core import exact, table_6_1
from patchviz.core.grid import make_grid
from patchviz.core.steady import solve_numerical

PG, PP = 3.0, 0.333  # Figs. 5.3/5.4


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument(
        "--only", choices=("steady", "gough", "transient"), default=None, help="run one section only"
    )
    args = ap.parse_args()
    cpu = "cpu"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"machine: {platform.machine()}, {cpu}, {os.cpu_count()} cores, python {platform.python_version()}")
    if args.only in (None, "steady"):
        steady_section(args)
    if args.only in (None, "gough"):
        gough_section(args)
    if args.only in (None, "transient"):
        transient_section(args)


def steady_section(args) -> None:
    print("\n== steady state, phi_gamma = 3, phi_psi = 0.333 1/m, sigma = (0.05, 0.08) ==")
    print(f"{'shape':>12} {'grid':>8} {'numerical':>10} {'closed':>9} {'field err':>10} {'order':>6}")
    for shape in ("rectangular", "elliptical"):
        p = replace(table_6_1(shape), mu=math.inf)
        hs, errs = [], []
        for n, m in ((25, 10), (50, 20), (100, 40), (200, 80)):
            g = make_grid(p, n, m)
            tn = best_time(
                lambda p=p, g=g: exact.solve_exact_numerical(p, 0.05, 0.08, PG, PP, grid=g), args.repeat
            )
            tc = best_time(
                lambda p=p, g=g: exact.solve_exact_closed_form(p, 0.05, 0.08, PG, PP, grid=g), args.repeat
            )
            rn = exact.solve_exact_numerical(p, 0.05, 0.08, PG, PP, grid=g)
            rc = exact.solve_exact_closed_form(p, 0.05, 0.08, PG, PP, grid=g)
            same = rn.domains == rc.domains
            e = np.hypot(rn.fields.ux - rc.fields.ux, rn.fields.uy - rc.fields.uy)[same]
            err = float(np.quantile(e, 0.99) / np.abs(np.hypot(rc.fields.ux, rc.fields.uy)).max())
            hs.append(exact.grid_step(g))
            errs.append(err)
            order = np.polyfit(np.log(hs), np.log(errs), 1)[0] if len(hs) > 1 else float("nan")
            print(
                f"{shape:>12} {n:>4}x{m:<3} {tn * 1e3:>8.2f}ms {tc * 1e3:>7.2f}ms {err:>10.2e} {order:>6.2f}"
            )


def gough_section(args) -> None:
    print("\n== Gough curve: 60 points, limited friction (mu = 1), exact / classic march on the same grid ==")
    print(f"{'shape':>12} {'grid':>8} {'exact':>10} {'classic':>10} {'ratio':>7} {'ns/bristle':>11}")
    sx = np.linspace(-0.5, 0.5, 60)
    for shape in ("rectangular", "elliptical"):
        p = table_6_1(shape)
        for n, m in ((30, 12), (50, 16), (100, 40)):
            g = make_grid(p, n, m)
            r = max(2, args.repeat // 4)
            te = best_time(
                lambda p=p, g=g: exact.solve_exact_numerical(p, sx, 0.05, PG, PP, grid=g, fields=False), r
            )
            tc = best_time(lambda p=p, g=g: solve_numerical(p, sx, 0.05, PG + PP, grid=g, fields=False), r)
            ns = te / (sx.size * g.x.size) * 1e9
            print(
                f"{shape:>12} {n:>4}x{m:<3} {te * 1e3:>8.1f}ms {tc * 1e3:>8.2f}ms {te / tc:>7.0f} {ns:>11.0f}"
            )


def transient_section(args) -> None:
    print("\n== transient (61 outputs over 0.3 m, limited friction), step input: march / traced route ==")
    print(
        f"{'shape':>12} {'grid':>8} {'march':>9} {'traced':>9} {'ratio':>6} {'dF/muFz':>9} {'dMz/muFza':>10}"
    )
    for shape in ("rectangular", "elliptical"):
        p = table_6_1(shape)
        for n, m in ((40, 16), (60, 24), (100, 40)):
            g = make_grid(p, n, m)

            def run(route, p=p, g=g):
                return exact.solve_exact_transient(
                    p, [0.0], 0.05, 0.1, PG, PP, 0.3, n_out=61, grid=g, route=route
                )

            tm = best_time(lambda: run("march"), max(3, args.repeat // 2))
            tt = best_time(lambda: run("traced"), 3)
            rm, rt = run("march"), run("traced")
            df = max(np.abs(rm.Fx - rt.Fx).max(), np.abs(rm.Fy - rt.Fy).max()) / (p.mu * p.Fz)
            dm = np.abs(rm.Mz - rt.Mz).max() / (p.mu * p.Fz * p.a)
            row = f"{shape:>12} {n:>4}x{m:<3} {tm * 1e3:>7.1f}ms {tt * 1e3:>7.0f}ms {tt / tm:>6.1f}"
            print(f"{row} {df:>9.1e} {dm:>10.1e}")


if __name__ == "__main__":
    main()
