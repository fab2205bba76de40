"""Where a step's time goes, combination by combination: the kick and the pair pass timed alone.

For each of ``bench_dem.py``'s four combinations of the reference case (periodic or sheared at the
kinetic-theory balanced rate, frictionless or with μ = 0.5) at N particles, an :class:`Engine` is run
``--warm-steps`` steps (250: the middle of the window ``bench_dem_shear.py`` times, where the gas, which
starts without contacts, has its 0.08–0.09 contacts per particle), and then, round after round and
combination after combination (interleaved, so that a drift of the machine's speed hits all alike), the
two passes of an unfused step are timed on its state: the kick/drift pass with Δt = 0 (every array is
read and written as in a step, nothing moves) and the pair pass (forces, torques, contact events) twice
in a row — right after the kick, as in an unfused step, and again at once, with what the first left in
the cache. Prints the best of the rounds in ns per particle and its ratio to the periodic frictionless
case, with the list entries and contacts per particle.

The fused step of a run does both passes in one sweep, so a whole step costs less than the sum;
this script says which pass an option makes dearer and by how much.

``--rebuild`` times the pieces of a list build instead, on one thread (the serial kernels that
``simulate.rebuild`` calls, one by one on each combination's state, 25 steps on from the last
round's): the cell sort, the half-list
build, the compaction into the entry list, the history transfer, one (N, 3) and one (N,) permutation,
and the whole rebuild; ns per particle per build.

``--split`` times the whole steps of a run instead, one ``advance(1)`` at a time (50 steps a round per
combination, interleaved), and sorts them by what they did: fused (kick/drift inside the pair sweep),
rebuilding the list, or unfused without a rebuild. It prints, per kind, the steps of each kind and their
mean cost in ns per particle, and what each kind adds to the mean cost of a step: where a combination's
extra cost over the periodic frictionless one lies, in the steps that rebuild or in the others. The call
per step adds a few µs (a few per cent at N = 10⁵) to every kind alike.

    python benchmarks/bench_dem_passes.py --size 1e5 --threads 1 --rounds 25
    python benchmarks/bench_dem_passes.py --size 1e5 --rebuild --rounds 15
    python benchmarks/bench_dem_passes.py --size 1e5 --split --rounds 10
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

import bench_dem
from sskt.dem.engine import partition, simulate, specialize
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine, set_threads

COMBINATIONS = ("periodic", "sheared", "periodic frictional", "sheared frictional")


def _kick(e: Engine, sim=simulate, spec=specialize) -> None:
    """The kick/drift pass of ``e`` with Δt = 0; ``sim``, ``spec``: the ``simulate`` and ``specialize`` modules of
    the sskt that built ``e`` (``bench_engine_ab.py`` passes another version's)."""
    kernel = sim.kick_drift if numba.get_num_threads() > 1 else sim.kick_drift_serial
    spec.call(kernel, e.sheared, e.frictional, e.x, e.v, e.vp, e.f, e.w, e.wp, e.tq, e.inv_mass,
              e.inv_inertia, e.box, e.shear_rate, e.offset, 0.0, e.chunk_lo, e.vmax_chunk, e.cross_chunk,
              e.touch[e.step % 2], e.touch[(e.step - 1) % 2])


def _pairs(e: Engine, sim=simulate, spec=specialize) -> None:
    """The pair pass of ``e`` (forces, torques, contact events) at its step; modules as for :func:`_kick`."""
    c, s = e.cur, e.step
    spec.call(sim.force_step, e.sheared, e.frictional, spec.parallel_flag(), e.x, e.v, e.vp, e.w, e.wp, e.tq,
              e.radius, e.box, e.shear_rate, e.offset, e.nbj2[c], e.off2[c], e.rowid, e.sel, e.send, e.hist2[c],
              e.touch[(s - 1) % 2], e.touch[s % 2], e.f, e._law(), e.dt, s, e.fplanes, e.pstart, e.acc,
              e.dur_hist, e.diss, e.bins_per_step, True, bool(e.prefetch), e.fbound, numba.get_num_threads())


def _rebuild_pieces(e: Engine) -> dict:
    """One list build of ``e`` piece by piece (serial kernels), then a whole rebuild; seconds per piece."""
    t = {}

    def timed(key, fn, *a):
        t0 = time.perf_counter()
        out = fn(*a)
        t[key] = time.perf_counter() - t0
        return out

    n = e.n
    cur = e.cur
    new = 1 - cur
    timed("cell sort", partition.cell_sort, e.x, e.box, e.ncell, e.cell_of, e.cell_start, e.order)
    simulate._gather3_serial(e.x, e.order, e.tmp3)
    e.tmp1[:] = e.radius[e.order]
    mx = timed("half-list build", partition.build_half_list_serial, e.tmp3, e.tmp1, e.box, e.ncell, e.cell_start,
               e.skin, e.rows, e.count, e.sheared, e.offset)
    if mx > e.rows.shape[1] or partition.row_offsets(e.count, e.off2[new]) > e.nbj2.shape[1]:
        raise SystemExit("the list outgrew its buffers: run the engine longer before timing")
    timed("compaction", partition.compact_rows_serial, e.rows, e.count, e.off2[new], e.nbj2[new], e.rowid)
    e.inv_order[e.order] = np.arange(n)
    timed("history transfer", partition.transfer_history_csr_serial, e.inv_order, e.nbj2[cur], e.off2[cur],
          e.hist2[cur], e.nbj2[new], e.off2[new], e.hist2[new])
    # the engine's own list is untouched so far (rowid aside, which the rebuild below writes again)
    timed("permutation (N, 3)", simulate._permute3, None, e.v.copy(), e.order, e.tmp3)
    timed("permutation (N,)", simulate._permute1, None, e.radius.copy(), e.order, e.tmp1)
    timed("whole rebuild", e.rebuild)
    return t


def rebuild_report(engines: dict, rounds: int, n: int) -> None:
    times: dict[str, dict[str, list[float]]] = {name: {} for name in engines}
    for _ in range(rounds):
        for name, e in engines.items():
            for key, sec in _rebuild_pieces(e).items():
                times[name].setdefault(key, []).append(sec)
            e.advance(25)  # the particles move on, as between two builds of a run
    print(f"# N = {n}, 1 thread, best of {rounds} interleaved rounds; ns per particle per list build")
    keys = list(next(iter(times.values())))
    print(f"{'':20s}  " + "  ".join(f"{k:>18s}" for k in keys))
    for name, d in times.items():
        print(f"{name:20s}  " + "  ".join(f"{min(d[k]) / n * 1e9:18.1f}" for k in keys))


SPLIT_STEPS = 50  # steps of a combination per round of --split
SPLIT_KINDS = ("fused", "rebuild", "unfused")


def split_report(engines: dict, rounds: int, n: int, threads: int) -> None:
    """Whole steps, one at a time, summed by kind (fused, rebuilding, unfused without a rebuild)."""
    sums = {name: dict.fromkeys(SPLIT_KINDS, 0.0) for name in engines}
    counts = {name: dict.fromkeys(SPLIT_KINDS, 0) for name in engines}
    for _ in range(rounds):
        for name, e in engines.items():
            for _ in range(SPLIT_STEPS):
                builds, fused = e.n_rebuilds, e.n_fused
                t0 = time.perf_counter()
                e.advance(1)
                sec = time.perf_counter() - t0
                kind = "fused" if e.n_fused > fused else "rebuild" if e.n_rebuilds > builds else "unfused"
                sums[name][kind] += sec
                counts[name][kind] += 1
    steps = rounds * SPLIT_STEPS
    print(f"# N = {n}, {threads} thread(s), {rounds} interleaved rounds of {SPLIT_STEPS} steps per combination; "
          "per kind of step: steps, mean ns per particle, ns per particle-step it adds to the mean step")
    for name in engines:
        parts = []
        for kind in SPLIT_KINDS:
            c = counts[name][kind]
            mean = sums[name][kind] / c / n * 1e9 if c else float("nan")
            parts.append(f"{kind} {c:4d} × {mean:7.2f} → {sums[name][kind] / steps / n * 1e9:6.2f}")
        total = sum(sums[name].values()) / steps / n * 1e9
        print(f"{name:20s}  " + "   ".join(parts) + f"   step {total:6.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", default="1e5", help="N (default 1e5)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=25)
    ap.add_argument("--rebuild", action="store_true", help="time the pieces of a list build (1 thread)")
    ap.add_argument("--split", action="store_true",
                    help="time whole steps one at a time, by kind: fused, rebuilding the list, unfused")
    ap.add_argument("--warm-steps", type=int, default=250,
                    help="steps run before timing (default 250, the middle of bench_dem_shear.py's 500-step window)")
    args = ap.parse_args(argv)
    n = int(float(args.size))
    if n < 1000 or args.threads < 1 or args.rounds < 1:
        ap.error("--size must be at least 1e3, --threads and --rounds at least 1")
    threads = set_threads(1 if args.rebuild else args.threads)
    s = bench_dem.setups(n)
    case = s["case"]
    engines = {}
    for name in COMBINATIONS:
        st, kw = s[name]
        e = Engine(st, ContactParams.from_material(bench_dem.MAT), case.dt, case.neighbor.skin * bench_dem.MAT.d, **kw)
        e.advance(args.warm_steps)
        engines[name] = e
    if args.rebuild:
        rebuild_report(engines, args.rounds, n)
        return 0
    if args.split:
        split_report(engines, args.rounds, n, threads)
        return 0
    times = {name: np.full((3, args.rounds), np.inf) for name in COMBINATIONS}
    for r in range(args.rounds):
        for name, e in engines.items():
            # Δt = 0: nothing moves, so each round sees the state after the warm-up (the kick zeroes the forces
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
