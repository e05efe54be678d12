"""Benchmark of the steady-state numerical solver (book Ch. 3).

Prints, for several grids: the time of one solve (fields stored, as the explorer asks for it, and
forces only), the cost of a batched Gough curve in ns per bristle evaluation, and the error of the
forces against the closed forms (3.31) (rectangle) and the row-by-row ellipse solution.

Then, when the core has the law registry (patchviz.core.laws), the cost of each pressure and
friction law on the 100 × 40 grid relative to the parabolic/Coulomb path; and the second-order
(BDF2) friction step against the plain return mapping (``second_order=False``) at 100 × 40,
timed alternately in this one run: one solve with fields and a 100-point Gough curve, with
spin, and the error against a converged reference (fine grid + Richardson).

Run:  python benchmarks/bench_steady.py [--repeat 50] [--points 200] [--only-order]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from patchviz.core import closed, table_6_1
from patchviz.core.grid import make_grid
from patchviz.core.steady import march, solve_numerical


def best_time(fn, repeat: int) -> float:
    fn()  # warm-up (JIT, caches)
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--only-order", action="store_true", help="only the second-order comparison")
    args = ap.parse_args()
    if args.only_order:
        order_timing(args.repeat)
        return
    print(
        f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, python {platform.python_version()}"
    )
    grids = [(50, 20), (100, 40), (200, 80), (400, 160)]
    pts = [(0.0, 0.1), (0.1, 0.1), (0.2, -0.05)]
    print(
        f"{'shape':12s} {'grid':>9s} {'1 solve+fields':>15s} {'1 solve':>9s} {'batch ns/bristle':>17s} "
        f"{'max |dF|/muFz':>14s} {'max |dMz|/muFz a':>17s}"
    )
    for shape in ("rectangular", "elliptical"):
        p = table_6_1(shape)
        for n_xi, n_eta in grids:
            g = make_grid(p, n_xi, n_eta)
            t_fields = best_time(lambda p=p, g=g: solve_numerical(p, 0.05, 0.1, 1.0, grid=g), args.repeat)
            t_one = best_time(lambda p=p, g=g: march(p, 0.05, 0.1, 1.0, g), args.repeat)
            sy = np.linspace(-0.6, 0.6, args.points)
            t_b = best_time(lambda p=p, g=g, sy=sy: march(p, 0.05, sy, 1.0, g), max(3, args.repeat // 10))
            ns_b = t_b / (args.points * n_eta * n_xi) * 1e9
            ef = em = 0.0
            for sx, syv in pts:
                ex = closed.translational(p, sx, syv)
                r = march(p, sx, syv, 0.0, g)
                ef = max(ef, abs(float(r["Fx"]) - ex.Fx), abs(float(r["Fy"]) - ex.Fy))
                em = max(em, abs(float(r["Mz"]) - ex.Mz))
            mufz = p.mu * p.Fz
            print(
                f"{shape:12s} {n_xi:4d}x{n_eta:<4d} {t_fields * 1e3:12.3f} ms {t_one * 1e3:6.3f} ms "
                f"{ns_b:17.1f} {ef / mufz:14.2e} {em / (mufz * p.a):17.2e}"
            )
    laws_timing(args.repeat, args.points)
    order_timing(args.repeat)


def order_timing(repeat: int) -> None:
    """The BDF2 friction step against the plain return mapping: cost and accuracy at 100 × 40."""
    p = table_6_1("rectangular")
    g = make_grid(p, 100, 40)
    sy = np.linspace(-0.6, 0.6, 100)
    cases = [("sx 0.05 phi 1", 0.05, 0.1, 1.0), ("pure spin phi 400", 0.0, 0.0, 100.0 * p.phi_cr)]
    print("\n== second-order friction step vs plain return mapping, rectangle 100 x 40 ==")
    print(f"{'case':20s} {'step':6s} {'1 solve+fields':>15s} {'gough ns/bristle':>17s} {'|dF|/muFz':>10s}")
    for label, sx, syv, ph in cases:
        fine = [march(p, sx, syv, ph, make_grid(p, n, 40)) for n in (3200, 6400)]
        ref = [(4.0 * float(fine[1][k]) - float(fine[0][k])) / 3.0 for k in ("Fx", "Fy")]
        tf = {True: [], False: []}
        tb = {True: [], False: []}
        for _ in range(5):  # alternate, so that both see the same machine load
            for so in (False, True):
                tf[so].append(
                    best_time(
                        lambda a=(sx, syv, ph), so=so: march(p, *a, g, store=True, second_order=so), repeat
                    )
                )
                tb[so].append(
                    best_time(
                        lambda a=(sx, sy, ph), so=so: march(p, *a, g, second_order=so), max(3, repeat // 10)
                    )
                )
        for so in (False, True):
            r = march(p, sx, syv, ph, g, second_order=so)
            err = max(abs(float(r["Fx"]) - ref[0]), abs(float(r["Fy"]) - ref[1])) / (p.mu * p.Fz)
            t1 = float(np.median(tf[so]))
            nb = float(np.median(tb[so])) / (100 * 40 * 100) * 1e9
            print(f"{label:20s} {'BDF2' if so else 'plain':6s} {t1 * 1e3:12.3f} ms {nb:17.1f} {err:10.2e}")
        print(f"{'':20s} ratio  {np.median(tf[True]) / np.median(tf[False]):12.2f} x "
              f"{np.median(tb[True]) / np.median(tb[False]):15.2f} x")  # fmt: skip


def laws_timing(repeat: int, points: int) -> None:
    try:
        from patchviz.core import laws
    except ImportError:  # a core without the law registry
        return
    base = table_6_1("rectangular")
    cases = [
        ("parabolic + coulomb", base),
        ("uniform", base.replace(pressure=laws.Uniform())),
        ("power n = 2.5", base.replace(pressure=laws.Power(2.5))),
        ("asymmetric 0.1", base.replace(pressure=laws.Asymmetric(0.1))),
        ("bimodal 0.2", base.replace(pressure=laws.Bimodal(0.2))),
        ("table (5 knots)", base.replace(pressure=laws.Table(s=(0, 0.2, 0.5, 0.8, 1), q=(0, 1, 1.2, 1, 0)))),
        ("static_kinetic 1/0.7", base.replace(friction=laws.StaticKinetic(1.0, 0.7))),
        ("velocity 1/0.7, vS 3", base.replace(friction=laws.Velocity(1.0, 0.7, 3.0, 1.0))),
    ]
    sy = np.linspace(-0.6, 0.6, points)
    print(f"\n== laws: batched Gough curve, 100 x 40, {points} points, phi = 1 1/m, sigma_x = 0.05 ==")
    ref = None
    for label, p in cases:
        g = make_grid(p, 100, 40)
        t = best_time(lambda p=p, g=g: march(p, 0.05, sy, 1.0, g, Vr=10.0), max(3, repeat // 10))
        ns = t / (points * 40 * 100) * 1e9
        ref = ns if ref is None else ref
        print(f"{label:24s} {ns:8.1f} ns/bristle  {ns / ref:5.2f} x")


if __name__ == "__main__":
    main()
