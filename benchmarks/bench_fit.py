"""Benchmark of the brush-parameter fit (patchviz.tyres.fit).

Cases (synthetic brush data from patchviz itself, 1 % Gaussian noise on Fy and Mz):
  (1) 3 parameters (C_sigma, mu, a) to 200 points at one load (|alpha| <= 12 deg);
  (2) 5 parameters (C_sigma, C_sigma_exponent, mu, mu_slope, a) to 1000 points at 5 loads;
  (3) 2 parameters (C_sigma, mu) to the Magic Formula Fy0 of the test tyre (49 points).
Prints the median wall time of --repeat runs, the number of residual evaluations and the error of
the fitted values against the truth.

Run:  python benchmarks/bench_fit.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from patchviz.scenario import default_scenario, scenario_from_dict
from patchviz.tyres.fit import fit_brush, synthetic_data
from patchviz.tyres.sources import load_tyre_data

TIR = Path(__file__).resolve().parents[1] / "tests" / "data" / "passenger_205_60R15.tir"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "cpu"


def timed(fn, repeat: int):
    fn()  # warm-up (numba, caches)
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    machine = f"{platform.machine()}, {os.cpu_count()} cores, {cpu_model()}"
    print(f"machine: {machine}, python {platform.python_version()}")

    truth1 = default_scenario().with_tyre(C_sigma=5.0e4, mu=0.95, a=0.07, Fz=4000.0)
    d1 = synthetic_data(truth1, np.linspace(-12.0, 12.0, 200), noise=0.01, seed=1)
    t1, r1 = timed(lambda: fit_brush(d1, params=["C_sigma", "mu", "a"]), args.repeat)
    e1 = max(abs(r1.values[k] / v - 1) for k, v in (("C_sigma", 5e4), ("mu", 0.95), ("a", 0.07)))

    law = {
        "Fz_ref": 4000.0,
        "a": 0.07,
        "mu": 1.0,
        "mu_slope": -0.1,
        "C_sigma": 6.0e4,
        "C_sigma_exponent": 0.8,
    }
    d = default_scenario().to_dict()
    d["load"] = law
    truth2 = scenario_from_dict(d)
    d2 = synthetic_data(truth2, np.linspace(-12.0, 12.0, 200), loads=[2000, 3000, 4000, 5000, 6000],
                        noise=0.01, seed=2)  # fmt: skip
    names = ["C_sigma", "C_sigma_exponent", "mu", "mu_slope", "a"]
    t2, r2 = timed(lambda: fit_brush(d2, params=names, Fz_ref=4000.0), args.repeat)
    e2 = max(abs(r2.values[k] - law[k]) / abs(law[k]) for k in names)

    td = load_tyre_data(TIR, channels=("Fy",))
    t3, r3 = timed(lambda: fit_brush(td.datasets, reference=td.mf), args.repeat)

    print(f"{'case':58s} {'points':>7s} {'time':>9s} {'nfev':>5s} {'max rel. error':>15s}")
    print(f"{'(1) 3 parameters, 1 load, Fy + Mz':58s} {d1.n_points:7d} {t1:8.3f}s {r1.nfev:5d} {e1:15.2e}")
    case2 = "(2) 5 parameters, 5 loads, Fy + Mz (load laws)"
    print(f"{case2:58s} {d2.n_points:7d} {t2:8.3f}s {r2.nfev:5d} {e2:15.2e}")
    rms = r3.residuals["Fy"].rms_percent
    print(f"{'(3) 2 parameters to the MF Fy0 (RMS % of peak)':58s} {r3.n_points:7d} {t3:8.3f}s {r3.nfev:5d} "
          f"{rms:14.2f}%")  # fmt: skip


if __name__ == "__main__":
    main()
