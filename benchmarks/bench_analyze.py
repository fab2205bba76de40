"""Speed and memory of ``sskt analyze``'s reader on a 10⁵-particle LAMMPS dump, beside ``cat`` of the file.

The dump is written by sskt's trajectory writer (``id type radius mass x y z vx vy vz``, 17 digits, a
sheared run's triclinic cell with peculiar-velocity columns): a jittered lattice at φ = 0.4 with
Maxwellian velocities plus a linear profile, ``--frames`` frames. In each of ``--rounds`` interleaved
rounds it times, on the same file:

* ``cat FILE > /dev/null`` (what it costs just to read the bytes),
* the reader alone (:func:`sskt.analyze.read_frames`: parse every frame to float64 columns),
* the whole analysis (:func:`sskt.analyze.analyze`: parse, contact list, measurements, events,
  statistics and the model comparison; no files written),

and prints frames/s and MB/s of the best round of each, with the ratio to ``cat``. Then the peak
resident memory (VmHWM) of a fresh process analysing the first 2 frames and all frames: bounded
memory means the two are about equal.

    python benchmarks/bench_analyze.py                  # N = 1e5, 6 frames, 3 rounds
    python benchmarks/bench_analyze.py --n 1e6 --frames 4 --rounds 1
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

D, RHO, K, E, RATE, PHI = 1e-3, 2500.0, 1e3, 0.9, 10.0, 0.4


class _Frame:
    """A State-like frame for the writer."""

    def __init__(self, x, v, box, t):
        n = len(x)
        self.x, self.v, self.box, self.t, self.n = x, v, box, t, n
        self.radius = np.full(n, 0.5 * D)
        self.mass = np.full(n, RHO * math.pi * D**3 / 6)
        self.ids = np.arange(n)
        self.omega = None

    def sorted_by_id(self):
        return self


def write_dump(path: Path, n: int, frames: int) -> None:
    from sskt.dem.run.trajectory import write_lammps_dump

    side = int(math.ceil(n ** (1 / 3)))
    L = (n * math.pi * D**3 / (6 * PHI)) ** (1 / 3)
    a = L / side
    rng = np.random.default_rng(1)
    idx = np.arange(n)
    base = (np.column_stack([idx % side, (idx // side) % side, idx // side**2]) + 0.5) * a
    box = np.full(3, L)
    with open(path, "w") as fh:
        for f in range(frames):
            x = np.mod(base + rng.uniform(-0.02, 0.02, (n, 3)) * D, L)
            v = rng.normal(0.0, D * RATE, (n, 3))
            v[:, 0] += RATE * (x[:, 1] - 0.5 * L)
            t = f * 0.01
            write_lammps_dump(fh, f * 100, _Frame(x, v, box, t), shear_rate=RATE, offset=(RATE * L * t) % L)


def time_cat(path: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(["cat", str(path)], stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def time_reader(path: Path) -> tuple[float, int]:
    from sskt.analyze import read_frames

    t0 = time.perf_counter()
    k = sum(1 for _ in read_frames(path))
    return time.perf_counter() - t0, k


def time_analysis(path: Path) -> tuple[float, int]:
    from sskt.analyze import analyze

    t0 = time.perf_counter()
    res = analyze(path, material={"k": K, "e": E, "mu": 0.0}, shear_rate=RATE, t_from=0.0, progress=False)
    return time.perf_counter() - t0, len(res.series)


def peak_rss_mb(path: Path, frames: int | None) -> float:
    """VmHWM [MB] of a fresh process analysing the first ``frames`` frames (all: None) of ``path``."""
    code = f"""
import itertools, sys
from pathlib import Path
import sskt.analyze.core as core
from sskt.analyze import reader
path = Path({str(path)!r})
if {frames!r} is not None:  # a file with the first frames only, read through the same code
    out = path.with_name("head.dump")
    with open(path, "rb") as src, open(out, "wb") as dst:
        k = -1
        for line in src:
            if line.startswith(b"ITEM: TIME\\n"):
                k += 1
                if k == {frames!r}:
                    break
            dst.write(line)
    path = out
core.analyze(path, material={{"k": {K!r}, "e": {E!r}, "mu": 0.0}}, shear_rate={RATE!r}, t_from=0.0, progress=False)
print([l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1])
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1]) / 1024.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", default="1e5", help="particles")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--keep", default=None, help="write the dump here and keep it")
    args = ap.parse_args(argv)
    n = int(float(args.n))
    if n < 1000 or args.frames < 2 or args.rounds < 1:
        ap.error("--n must be >= 1000, --frames >= 2, --rounds >= 1")
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_analyze_"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bench.dump"
    t0 = time.perf_counter()
    write_dump(path, n, args.frames)
    size = path.stat().st_size
    print(f"dump: N = {n}, {args.frames} frames, {size / 1e6:.1f} MB ({size / (n * args.frames):.0f} bytes/particle), "
          f"written in {time.perf_counter() - t0:.1f} s; python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"cpus {os.cpu_count()}")
    time_analysis(path)  # compile and cache the kernels outside the timed rounds
    best = {"cat": math.inf, "reader": math.inf, "analyze": math.inf}
    for r in range(args.rounds):
        best["cat"] = min(best["cat"], time_cat(path))
        tr, k = time_reader(path)
        best["reader"] = min(best["reader"], tr)
        ta, _ = time_analysis(path)
        best["analyze"] = min(best["analyze"], ta)
        print(f"  round {r + 1}: cat {best['cat']:.3f} s, reader {tr:.3f} s, analyze {ta:.3f} s")
    print(f"best of {args.rounds} interleaved rounds:")
    for name, t in best.items():
        print(f"  {name:<8} {t:8.3f} s  {args.frames / t:9.2f} frames/s  {size / t / 1e6:9.1f} MB/s  "
              f"{n * args.frames / t:.3g} particles/s  ({t / best['cat']:.1f}x cat)")
    rss2 = peak_rss_mb(path, 2)
    rssall = peak_rss_mb(path, None)
    frame_mb = size / args.frames / 1e6
    print(f"peak resident memory: {rss2:.0f} MB analysing 2 frames, {rssall:.0f} MB analysing {args.frames} "
          f"(one frame is {frame_mb:.1f} MB of text)")
    if not args.keep:
        for p in folder.iterdir():
            p.unlink()
        folder.rmdir()
    return 0


if __name__ == "__main__":
    sys.exit(main())
