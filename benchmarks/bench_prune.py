"""The pruned pair list on and off, on the state of a saved run, interleaved in one process.

The engine prunes its neighbour list to the entries that can touch before the next prune wherever
lists last 40 steps or more (stiff particles), aiming at a prune every ``Engine.prune_steps`` steps
(0: never). This script builds one engine per value of ``--prune-steps`` from the checkpoint of a
finished or interrupted run (its folder holds ``checkpoint.npz`` and ``case.resolved.toml``, as
``sskt dem run`` writes it, or ``case.toml``, as in the reproduction's ``_dem`` cache), runs them in
turn in bursts of ``--steps`` steps, round after round, and prints per value: ns per particle-step
(min and median of the bursts), the median of the per-round ratios to the first value, steps per
list build and per prune, the list entries and the kept entries per particle, and a hash of the
final positions and velocities (equal hashes: bit-identical runs, as they must be).

    python benchmarks/bench_prune.py out/full/_dem/<run> --prune-steps 0,10,20
"""

from __future__ import annotations

import argparse
import hashlib
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="a run folder with checkpoint.npz and case.resolved.toml (or case.toml)")
    ap.add_argument("--prune-steps", default="0,10", help="comma-separated values; the first is the baseline")
    ap.add_argument("--steps", type=int, default=5000, help="steps per burst (default 5000)")
    ap.add_argument("--rounds", type=int, default=8, help="bursts per value (default 8)")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    try:
        values = [int(v) for v in args.prune_steps.split(",")]
    except ValueError:
        ap.error(f"--prune-steps: {args.prune_steps!r} is not a comma-separated list of integers")
    if any(v < 0 for v in values) or args.steps < 1 or args.rounds < 1 or args.threads < 1:
        ap.error("--prune-steps must be >= 0, and --steps, --rounds, --threads >= 1")

    from sskt.dem.engine.engine import set_threads
    from sskt.dem.run import checkpoint
    from sskt.dem.run.case import load_case
    from sskt.dem.run.stepper import Stepper

    case_file = next((args.run / f for f in ("case.resolved.toml", "case.toml") if (args.run / f).is_file()), None)
    if case_file is None:
        ap.error(f"{args.run} holds no case.resolved.toml or case.toml: not a run folder")
    try:
        ck = checkpoint.load(args.run, None)
    except checkpoint.CheckpointError as exc:
        ap.error(str(exc))
    case = load_case(case_file)
    set_threads(args.threads)
    engines = []
    for v in values:
        e = Stepper(case, ck.state, log=lambda line: None).engine
        e.prune_steps = v
        engines.append(e)
    t0 = time.perf_counter()
    for e in engines:
        e.advance(300)
    print(f"{args.run}: N = {engines[0].n}, {args.threads} thread(s), warmed up in {time.perf_counter() - t0:.1f} s")
    times = np.zeros((len(values), args.rounds))
    builds = np.zeros(len(values))
    prunes = np.zeros(len(values))
    for r in range(args.rounds):
        for k in (range(len(values)) if r % 2 == 0 else reversed(range(len(values)))):
            e = engines[k]
            nb, npr = e.n_rebuilds, e.n_prunes
            t = time.perf_counter()
            e.advance(args.steps)
            times[k, r] = time.perf_counter() - t
            builds[k] += e.n_rebuilds - nb
            prunes[k] += e.n_prunes - npr
    n = engines[0].n
    total = args.steps * args.rounds
    print(f"{'prune_steps':>11} {'ns/ps min':>10} {'median':>7} {'ratio':>6} {'steps/build':>11} {'steps/prune':>11} "
          f"{'entries':>7} {'kept':>5}  state hash")
    for k, v in enumerate(values):
        e = engines[k]
        ns = times[k] / (args.steps * n) * 1e9
        kept = int(sum(e.send[q] - e.off2[e.cur][e.pstart[q]] for q in range(e.send.size)))
        h = hashlib.sha1(e.x.tobytes() + e.v.tobytes()).hexdigest()[:12]
        per_prune = f"{total / prunes[k]:11.1f}" if prunes[k] else f"{'-':>11}"
        print(f"{v:11d} {ns.min():10.2f} {np.median(ns):7.2f} {np.median(times[k] / times[0]):6.3f} "
              f"{total / max(builds[k], 1):11.0f} {per_prune} {e.off2[e.cur][n] / n:7.2f} {kept / n:5.2f}  {h}")
    print("ratio: median over the rounds of (this value's burst) / (the first value's burst of the same round); "
          "entries and kept: per particle, at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
