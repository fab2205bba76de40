"""Benchmark of the engine's four boundary × contact-law combinations on the periodic reference case,
and of the sheared frictional one against LAMMPS.

Reference case: φ = 0.3, e = 0.9, LSD, initial t_c/t_f = 0.1, Δt = t_c/50, statistics sampled every
100 steps, skin 0.1 d. Sheared at the γ̇ at which kinetic theory's steady T* = T_k/(dγ̇)² equals the
initial T_k (classical model, Garzó–Dufty J, ℓ = 1), so T_k stays near its initial value; frictional
with μ = 0.5 (k_t = 2/7 k, η_t = ½ η_n). Prints particle-steps per second (pps) of

* periodic frictionless, sheared frictionless, periodic frictional, sheared frictional,

best of interleaved rounds (every combination and thread count once per round, so a drift of a
shared machine's speed hits all alike), and each one's cost per particle-step relative to periodic
frictionless at the same thread count (from the best of each, and, with more than one round, the
median and range of the ratios taken within each round, a few seconds apart: at N = 10⁵ the
arrays outgrow the caches and a shared machine's memory system makes single timings swing by a
factor of two, so many short rounds say more than a few long ones); with ``--lammps``, LAMMPS on the sheared frictional case
(``gran/hooke/history``, ``fix deform xy erate ... remap v``, the deck the LAMMPS backend writes,
the same initial state) at 1 and 2 ranks against 1 and 2 threads. Only ratios taken in one
invocation are meaningful (shared machines).

    python benchmarks/bench_dem_shear.py                    # N = 1e4, 2000 steps, 1 and 2 threads
    python benchmarks/bench_dem_shear.py --sizes 1e4,1e5 --threads 1,2 --rounds 3 --lammps
    python benchmarks/bench_dem_shear.py --sizes 1e5 --steps 500 --threads 1 --rounds 10
    python benchmarks/bench_dem_shear.py --sizes 1e5 --tile-z 8 --steps 500 --threads 1 --rounds 10
"""

from __future__ import annotations

import argparse

from bench_dem import four_combinations, report_combinations  # noqa: E402  (benchmarks/ is on sys.path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1e4")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--lammps", action="store_true", help="also time LAMMPS on the sheared frictional case")
    ap.add_argument("--tile-z", type=int, default=1, metavar="K",
                    help="run the state of N/K particles repeated K times along z: the same N in a box K times as "
                         "tall, each z-plane of cells as small as N/K's (does the cost follow N or the plane?)")
    a = ap.parse_args(argv)
    if a.tile_z < 1:
        ap.error(f"--tile-z must be at least 1, got {a.tile_z}")
    if a.tile_z > 1 and a.lammps:
        ap.error("--tile-z and --lammps: the LAMMPS comparison is of the cubic reference case only")
    threads = [int(t) for t in a.threads.split(",") if t]
    for s in a.sizes.split(","):
        report_combinations(four_combinations(int(float(s)), a.steps, threads, a.rounds, a.tile_z), lammps=a.lammps)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
