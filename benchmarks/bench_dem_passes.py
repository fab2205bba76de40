"""Where a step's time goes, combination by combination: the kick and the pair pass timed alone.

For each of ``bench_dem.py``'s four combinations of the reference case (periodic or sheared at the
kinetic-theory balanced rate, frictionless or with μ = 0.5) at N particles, an :class:`Engine` is
run 20 steps, and then, round after round and combination after combination (interleaved, so that a
drift of the machine's speed hits all alike), the two passes of an unfused step are timed on its
state: the kick/drift pass with Δt = 0 (every array is read and written as in a step, nothing moves)
and the pair pass (forces, torques, contact events) twice in a row — right after the kick, as in an
unfused step, and again at once, with what the first left in the cache. Prints the best of the
rounds in ns per particle and its ratio to the periodic frictionless case, with the list entries and
contacts per particle.

The fused step of a run does both passes in one sweep, so a whole step costs less than the sum;
this script says which pass an option makes dearer and by how much.

    python benchmarks/bench_dem_passes.py --size 1e5 --threads 1 --rounds 25
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

import bench_dem
from sskt.dem.engine import simulate, specialize
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine, set_threads

COMBINATIONS = ("periodic", "sheared", "periodic frictional", "sheared frictional")


def _kick(e: Engine) -> None:
    kernel = simulate.kick_drift if numba.get_num_threads() > 1 else simulate.kick_drift_serial
    specialize.call(kernel, e.sheared, e.frictional, e.x, e.v, e.vp, e.f, e.w, e.wp, e.tq, e.inv_mass,
                    e.inv_inertia, e.box, e.shear_rate, e.offset, 0.0, e.chunk_lo, e.vmax_chunk, e.cross_chunk,
                    e.touch[e.step % 2])


def _pairs(e: Engine) -> None:
    c, s = e.cur, e.step
    specialize.call(simulate.force_step, e.sheared, e.frictional, specialize.parallel_flag(), e.x, e.vp, e.wp, e.tq,
                    e.radius, e.box, e.shear_rate, e.offset, e.nbj2[c], e.off2[c], e.rowid, e.sel, e.send, e.hist2[c],
                    e.touch[(s - 1) % 2], e.touch[s % 2], e.f, e._law(), e.dt, s, e.fplanes, e.pstart, e.acc,
                    e.dur_hist, e.diss, e.bins_per_step, True, bool(e.prefetch), e.fbound, numba.get_num_threads())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", default="1e5", help="N (default 1e5)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=25)
    args = ap.parse_args(argv)
    n = int(float(args.size))
    if n < 1000 or args.threads < 1 or args.rounds < 1:
        ap.error("--size must be at least 1e3, --threads and --rounds at least 1")
    threads = set_threads(args.threads)
    s = bench_dem.setups(n)
    case = s["case"]
    engines = {}
    for name in COMBINATIONS:
        st, kw = s[name]
        e = Engine(st, ContactParams.from_material(bench_dem.MAT), case.dt, case.neighbor.skin * bench_dem.MAT.d, **kw)
        e.advance(20)
        engines[name] = e
    times = {name: np.full((3, args.rounds), np.inf) for name in COMBINATIONS}
    for r in range(args.rounds):
        for name, e in engines.items():
            # Δt = 0: nothing moves, so each round sees the state of step 20 (the kick zeroes the forces
            # and counts the pair passes add to; the second pass adds them again, which is all the same
            # to its cost)
            t0 = time.perf_counter()
            _kick(e)
            t1 = time.perf_counter()
            _pairs(e)
            t2 = time.perf_counter()
            _pairs(e)
            t3 = time.perf_counter()
            times[name][:, r] = (t1 - t0, t2 - t1, t3 - t2)
    print(f"# N = {n}, {threads} thread(s), best of {args.rounds} interleaved rounds; ns per particle "
          f"(ratio to periodic frictionless)")
    base = times["periodic"].min(axis=1)
    for name, e in engines.items():
        best = times[name].min(axis=1)
        rel = best / base
        _kick(e)
        _pairs(e)  # once: the counts of one pair pass
        contacts = float(np.sum(e.touch[e.step % 2])) / 2 / n
        print(f"{name:20s}  kick {best[0] / n * 1e9:6.2f} ({rel[0]:.2f})  pair pass {best[1] / n * 1e9:6.2f} "
              f"({rel[1]:.2f})  again {best[2] / n * 1e9:6.2f} ({rel[2]:.2f})  entries/particle "
              f"{e.off2[e.cur, -1] / n:.2f}  contacts/particle {contacts:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
