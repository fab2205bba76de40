"""Benchmark of the sheared (Lees–Edwards) and frictional kernels on the periodic reference case.

Reference case: φ = 0.3, e = 0.9, frictionless LSD, initial t_c/t_f = 0.1, Δt = t_c/50,
statistics sampled every 100 steps, skin 0.1 d. Sheared at the γ̇ at which kinetic theory's steady
T* = T_k/(dγ̇)² equals the initial T_k (classical model, Garzó–Dufty J, ℓ = 1), so T_k stays near
its initial value; frictional with μ = 0.5 (k_t = 2/7 k, η_t = ½ η_n). Prints particle-steps per
second (pps) of

* the periodic engine (:class:`sskt.dem.engine.engine.Engine`),
* the Lees–Edwards kernel at γ̇ = 0 (same physics, its own code path),
* the Lees–Edwards kernel sheared (μ = 0),
* the sheared frictional kernel (μ = 0.5),

and the overheads: Lees–Edwards = pps(periodic)/pps(sheared) − 1, friction = pps(sheared)/pps(sheared
frictional) − 1, at each thread count. Only ratios taken in one invocation are meaningful (shared
machines).

    python benchmarks/bench_dem_shear.py                    # N = 1e4, 2000 steps, 1 and 2 threads
    python benchmarks/bench_dem_shear.py --sizes 1e5 --threads 1,2
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np

from sskt import Material, model
from sskt.dem import case_from_dict, initial_state
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine, set_threads
from sskt.dem.engine.engine_shear import ShearEngine
from sskt.dem.engine.friction import FrictionParams
from sskt.dem.engine.lees_edwards import streaming_velocity
from sskt.theory.scales import T_k_for_tc_over_tf
from sskt.flows import steady_shear

from _timing import timed_steps  # noqa: E402  (benchmarks/ is on sys.path when run or imported from there)

MAT = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)
PHI = 0.3


def reference_state(n: int):
    T = T_k_for_tc_over_tf(MAT, PHI, 0.1)
    case = case_from_dict({
        "material": MAT.as_dict(), "system": {"n_particles": n, "phi": PHI, "seed": 1}, "initial": {"T_k": T},
        "run": {"dt_per_contact": 50, "duration": 1.0, "sample_every_steps": 100}, "neighbor": {"skin": 0.1},
    })
    return case, initial_state(case), T


def balanced_shear_rate(T_k: float) -> float:
    """γ̇ [1/s] whose steady kinetic-theory temperature equals T_k."""
    th = steady_shear(model("classical", MAT, J="garzo-dufty"), PHI, 1.0, correlation_length="one")
    return math.sqrt(T_k / (float(th.T_star) * MAT.d**2))


def time_engine(make, steps: int, threads: int, measure) -> dict:
    set_threads(threads)
    eng = make()
    eng.advance(5)  # compile / warm (excluded)
    measure(eng)
    wall, cpu = timed_steps(eng, steps, measure)
    # cpu_pps: particle-steps per CPU-second of all threads (what one uncontended core would give at
    # 1 thread); on a shared machine the wall-clock pps of 2 threads is not meaningful
    return {"pps": eng.n * steps / wall, "cpu_pps": eng.n * steps / cpu, "wall_s": wall,
            "rebuilds": eng.n_rebuilds, "engine": eng}


def shear_overheads(n: int, steps: int, threads: list[int]) -> list[dict]:
    """Time the four kernels on the reference case; return one row per (thread count)."""
    case, st, T0 = reference_state(n)
    rate = balanced_shear_rate(T0)
    sheared = initial_state(case)
    sheared.v[:, 0] += streaming_velocity(sheared.x[:, 1], rate, sheared.box)
    params = ContactParams.from_material(MAT)
    fmat = Material(d=MAT.d, rho=MAT.rho, k=MAT.k, e=MAT.e, mu=0.5)
    fric = FrictionParams.from_material(fmat)
    dt, skin = case.dt, 0.1 * MAT.d
    rows = []
    for th in threads:
        r = {"n": n, "threads": th, "shear_rate": rate}
        r["periodic"] = time_engine(lambda: Engine(st, params, dt, skin), steps, th, lambda e: e.measure())
        r["le_static"] = time_engine(lambda: ShearEngine(st, params, dt, skin, 0.0), steps, th, lambda e: e.measure())
        r["le_sheared"] = time_engine(lambda: ShearEngine(sheared, params, dt, skin, rate), steps, th,
                                      lambda e: e.measure())
        r["le_friction"] = time_engine(lambda: ShearEngine(sheared, params, dt, skin, rate, friction=fric), steps,
                                       th, lambda e: e.measure())
        m = r["le_sheared"]["engine"].measure()
        r["T_end_over_T0"] = m["T_k"] / T0
        rows.append(r)
    return rows


def report(rows: list[dict]) -> None:
    for r in rows:
        p = {k: r[k]["cpu_pps"] for k in ("periodic", "le_static", "le_sheared", "le_friction")}
        print(f"N = {r['n']:.0e}, {r['threads']} thread(s), shear rate {r['shear_rate']:.4g} 1/s "
              f"(T_k(end)/T_k(0) = {r['T_end_over_T0']:.3f} sheared; load average {os.getloadavg()[0]:.2f}):")
        for k, v in p.items():
            print(f"  {k:12s} {r[k]['pps']:10.3e} particle-steps/s wall, {v:10.3e} per CPU-second "
                  f"({r[k]['rebuilds']} list builds)")
        print("  overheads below are per CPU-second (robust on a shared machine):")
        print(f"  Lees-Edwards overhead (periodic / sheared - 1):      {p['periodic'] / p['le_sheared'] - 1:+.1%}")
        print(f"  of which the kernel's own code path (gdot = 0):      {p['periodic'] / p['le_static'] - 1:+.1%}")
        print(f"  friction overhead (sheared / sheared frictional - 1): {p['le_sheared'] / p['le_friction'] - 1:+.1%}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1e4")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", default="1,2")
    a = ap.parse_args(argv)
    threads = [int(t) for t in a.threads.split(",") if t]
    for s in a.sizes.split(","):
        report(shear_overheads(int(float(s)), a.steps, threads))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
