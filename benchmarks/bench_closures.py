"""Closure throughput: every closure of every Table-1 model on 10^6 random states.

Prints evaluations per second (one evaluation = one closure at one state) per model and overall,
and, as the baseline measured in the same invocation, a plain-Python scalar loop over the same
closures on a subsample, so the vectorisation speed-up is a ratio that does not drift with the
machine. Run:  .venv/bin/python benchmarks/bench_closures.py [--states N]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from sskt import Material, model  # noqa: E402
from sskt.theory.models import TABLE1  # noqa: E402

CLOSURES_2 = [
    "collision_frequency", "collision_frequency_kt", "frequency_ratio", "tc_over_tf", "elastic_temperature",
    "total_temperature", "pressure", "kinetic_pressure", "collisional_pressure", "dissipation",
]


def run_all(m, phi, T, rate):
    for name in CLOSURES_2:
        getattr(m, name)(phi, T)
    m.shear_stress(phi, T, rate)
    return len(CLOSURES_2) + 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    n = args.states
    phi = rng.uniform(0.01, 0.62, n)
    T = 10.0 ** rng.uniform(-6, 1, n)
    rate = rng.uniform(0.1, 100.0, n)
    mat = Material(d=1e-3, rho=2500.0, k=1e4, e=0.8)
    print(f"states: {n:,}; closures per model: {len(CLOSURES_2) + 1}; best of {args.repeat}")
    total_evals, total_time = 0, 0.0
    for name in TABLE1:
        m = model(name, mat)
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            k = run_all(m, phi, T, rate)
            best = min(best, time.perf_counter() - t0)
        total_evals += k * n
        total_time += best
        print(f"  {name:16s} {k * n / best:12.3e} closure evaluations/s (vectorised)")
    vec_rate = total_evals / total_time
    # baseline in the same invocation: scalar calls
    ns = 2000
    t0 = time.perf_counter()
    evals = 0
    for name in TABLE1:
        m = model(name, mat)
        for i in range(ns):
            evals += run_all(m, float(phi[i]), float(T[i]), float(rate[i]))
    scalar_rate = evals / (time.perf_counter() - t0)
    print(f"all three models: {vec_rate:.3e} evaluations/s vectorised (target >= 1e7 on one core)")
    print(f"scalar-call baseline: {scalar_rate:.3e} evaluations/s; vectorised/scalar = {vec_rate / scalar_rate:.0f}x")


if __name__ == "__main__":
    main()
