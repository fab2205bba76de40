"""A/B timing of the DEM engine of two (or more) versions of sskt, interleaved in one process.

Separate invocations of a benchmark on a shared machine swing by ±30 % and more, far more than the
few per cent an engine change is worth. This script loads each version named on the command line
as its own package (a git revision's ``src/sskt`` is exported to a temporary folder and imported
under the name ``sskt_v0``, ``sskt_v1``, …; a folder is taken as a checkout), builds the same case
from the same initial state in each, and then times short bursts of ``advance`` of every version in
turn, round after round, so that a drift of the machine's speed hits all alike. It prints, per
version, the nanoseconds per particle-step (min, lower quartile, median of the bursts), the median
of the per-round ratios to the first version (the number to read), and a hash of the final
positions and velocities: equal hashes mean the versions ran bit-identical trajectories.

Name the baseline twice to see the harness's own spread (an A/A run here: 1–2 %).

``--part list-build`` times each version's half-list build (``build_half_list``) instead, all on the
baseline's positions and cell sort, and hashes the lists they build (equal hashes: the same list,
row by row, in the same order). ``--part rebuild-step`` times single steps that rebuild the list
(each version's displacement bound is set past half the skin first): the kick, the whole rebuild
(cell sort, list, history transfer, the particle arrays permuted) and the pair loop, on each
version's own state (equal state hashes: the same trajectories). ``--part pair-pass`` times the pair
pass alone (forces, torques, contact events), right after an unfused kick with Δt = 0, on each version's
own state 245 steps on (:data:`PAIR_PASS_WARM_STEPS`), restored before every round (the history and the
contact counts), so that every round sees the same contacts; the hash is then of the forces and torques
it leaves (equal hashes: the same forces, bit for bit): a change to the pair loop measured without the
kick's and the list build's share of the step.

Cases (``--case``):

* ``dense:PHI:MU[:KSTAR]`` — a sheared case of the regime-map recipe (N = 2000, e = 0.7, k* = KSTAR,
  10⁵ unless given, γ̇ fixed, friction MU), run 3000 steps before timing, so that it is in its dense
  sheared state;
* ``periodic:N``, ``sheared:N``, ``periodic-frictional:N``, ``sheared-frictional:N`` —
  ``bench_dem.py``'s four combinations of the reference case (φ = 0.3, μ = 0.5 where frictional).

Every version compiles its kernels into its own temporary copy (a minute or so each).

    python benchmarks/bench_engine_ab.py HEAD~1 HEAD --case dense:0.55:0.5
    python benchmarks/bench_engine_ab.py main main /path/to/checkout --case periodic-frictional:1e5 --steps 60
    python benchmarks/bench_engine_ab.py HEAD~1 HEAD --case periodic:1e5 --part list-build
    python benchmarks/bench_engine_ab.py HEAD~1 HEAD HEAD~1 --case periodic-frictional:1e5 --part rebuild-step
    python benchmarks/bench_engine_ab.py HEAD HEAD /path/to/checkout --case periodic-frictional:1e5 --part pair-pass
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import io
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
COMBINATION_NAMES = {"periodic": "periodic", "sheared": "sheared", "periodic-frictional": "periodic frictional",
                     "sheared-frictional": "sheared frictional"}


def export_version(spec: str, dest: Path, name: str) -> str:
    """Copy the ``src/sskt`` of ``spec`` (a checkout folder, or a git revision of this repository) to
    ``dest/name``; returns a label."""
    target = dest / name
    if os.path.isdir(spec):
        shutil.copytree(Path(spec) / "src" / "sskt", target,
                        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        return os.path.abspath(spec)
    rev = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", spec], capture_output=True, text=True,
                         check=True).stdout.strip()
    data = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", rev, "src/sskt"], capture_output=True,
                          check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        # the "data" filter where this Python has it (3.11.4 on): git's own archive, but no reason to trust more
        tar.extractall(dest / f"_{name}", **({"filter": "data"} if hasattr(tarfile, "data_filter") else {}))
    shutil.move(str(dest / f"_{name}" / "src" / "sskt"), target)
    return f"{spec} ({rev})"


def build_engine(pkg: str, case: str, threads: int):
    """The engine of ``case`` in package ``pkg``, warmed up."""
    engine_mod = importlib.import_module(pkg + ".dem.engine.engine")
    engine_mod.set_threads(threads)
    kind, _, rest = case.partition(":")
    if kind == "dense":
        vals = [float(a) for a in rest.split(":")]
        phi, mu, k_star = (vals + [1e5])[:3]
        shear = importlib.import_module(pkg + ".reproduce.shear")
        cases = importlib.import_module(pkg + ".dem.run.case")
        init = importlib.import_module(pkg + ".dem.run.init")
        stepper = importlib.import_module(pkg + ".dem.run.stepper")
        c = cases.case_from_dict(shear.shear_case(phi, k_star, 0.7, mu, 2000, 30.0))
        eng = stepper.Stepper(c, init.initial_state(c), log=lambda line: None).engine
        eng.advance(3000)
        return eng
    if kind not in COMBINATION_NAMES:
        raise SystemExit(f"--case: unknown case {case!r} (dense:PHI:MU[:KSTAR], or one of "
                         f"{', '.join(COMBINATION_NAMES)}:N)")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_dem  # the installed sskt's reference setups: the same states for every version

    n = int(float(rest))
    setups = build_engine.__dict__.setdefault("setups", {})
    if n not in setups:
        setups[n] = bench_dem.setups(n)
    s = setups[n]
    state, kw = s[COMBINATION_NAMES[kind]]
    State = importlib.import_module(pkg + ".dem.engine.state").State
    ContactParams = importlib.import_module(pkg + ".dem.engine.contact").ContactParams
    FrictionParams = importlib.import_module(pkg + ".dem.engine.friction").FrictionParams
    st = State(x=state.x.copy(), v=state.v.copy(), radius=state.radius.copy(), mass=state.mass.copy(),
               box=state.box.copy())
    kw = dict(kw)
    if "friction" in kw:
        f = kw["friction"]
        kw["friction"] = FrictionParams(mu=f.mu, k_t=f.k_t, eta_t=f.eta_t)
    mat = bench_dem.MAT
    eng = engine_mod.Engine(st, ContactParams(k=mat.k, eta_n=mat.eta_n), s["case"].dt,
                            s["case"].neighbor.skin * mat.d, **kw)
    eng.advance(5)
    return eng


def _list_build_burst(names: list[str], engines: list):
    """A function k -> one half-list build by version k, on the baseline engine's positions and cells."""
    base = engines[0]
    x, radius, cell_start = base.x.copy(), base.radius.copy(), base.cell_start.copy()
    builders = [importlib.import_module(name + ".dem.engine.partition").build_half_list for name in names]

    def burst(k: int) -> None:
        e = engines[k]
        builders[k](x, radius, e.box, e.ncell, cell_start, e.skin, e.rows, e.count, e.sheared, e.offset)

    return burst


def _rebuild_step_burst(engines: list):
    """A function k -> one step of version k that rebuilds the list (its bound set past half the skin)."""

    def burst(k: int) -> None:
        e = engines[k]
        e.bound = e.skin  # > skin/2: the step is taken unfused and rebuilds
        builds = e.n_rebuilds
        e.advance(1)
        assert e.n_rebuilds == builds + 1, "the step did not rebuild"

    return burst


#: Steps each engine runs on before ``--part pair-pass`` takes its state (after the 5 of :func:`build_engine`).
PAIR_PASS_WARM_STEPS = 245


def _pair_pass_burst(names: list[str], engines: list):
    """A function k -> the seconds of one pair pass of version k on its own state, restored first.

    The kick before it (Δt = 0: nothing moves, every array is written as in a step) zeroes the forces,
    torques and the counts the pass adds to; the history and the counts of the step before are put back
    from a copy taken now, so that every round starts from the same contacts."""
    sims = [importlib.import_module(name + ".dem.engine.simulate") for name in names]
    specs = [importlib.import_module(name + ".dem.engine.specialize") for name in names]
    for e in engines:  # the reference case starts without contacts: on to step 250, as bench_dem_passes.py
        e.advance(PAIR_PASS_WARM_STEPS)
    saved = [(e.hist2.copy(), e.touch.copy()) for e in engines]

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_dem_passes import _kick, _pairs  # the two passes, given each version's modules

    def burst(k: int) -> float:
        e, sim, spec = engines[k], sims[k], specs[k]
        hist, touch = saved[k]
        e.hist2[...] = hist
        e.touch[...] = touch
        _kick(e, sim, spec)
        t0 = time.perf_counter()
        _pairs(e, sim, spec)
        return time.perf_counter() - t0

    return burst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("versions", nargs="+", help="git revisions or checkout folders; the first is the baseline")
    ap.add_argument("--case", default="dense:0.55:0.5")
    ap.add_argument("--rounds", type=int, default=40, help="bursts per version (default 40)")
    ap.add_argument("--steps", type=int, default=200, help="steps per burst (default 200)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--part", choices=["step", "list-build", "rebuild-step", "pair-pass"], default="step",
                    help="time whole steps (default), the half-list build alone, steps that rebuild the list, or "
                         "the pair pass alone (one thread)")
    args = ap.parse_args(argv)
    if len(args.versions) < 2:
        ap.error("name at least two versions")
    if args.part == "pair-pass" and args.threads != 1:
        ap.error("--part pair-pass runs on one thread (the serial kernels)")
    tmp = Path(tempfile.mkdtemp(prefix="sskt-ab-"))
    try:
        sys.path.insert(0, str(tmp))
        names, labels, engines = [], [], []
        for k, spec in enumerate(args.versions):
            name = f"sskt_v{k}"
            labels.append(export_version(spec, tmp, name))
            print(f"[{name}] {labels[-1]}: compiling and warming up", flush=True)
            engines.append(build_engine(name, args.case, args.threads))
            names.append(name)
        burst = None  # whole steps: bursts of advance(args.steps)
        if args.part == "list-build":
            burst = _list_build_burst(names, engines)
        elif args.part == "rebuild-step":
            burst = _rebuild_step_burst(engines)
        elif args.part == "pair-pass":
            burst = _pair_pass_burst(names, engines)
        reps = 1 if burst else args.steps
        times = np.zeros((len(names), args.rounds))
        for r in range(args.rounds):
            order = range(len(names)) if r % 2 == 0 else reversed(range(len(names)))
            for k in order:
                t0 = time.perf_counter()
                if burst:
                    sec = burst(k)  # a burst may time its own part and return the seconds
                else:
                    sec = engines[k].advance(args.steps)
                times[k, r] = sec if isinstance(sec, float) else time.perf_counter() - t0
        n = engines[0].n
        ns = times / (n * reps) * 1e9
        what = {"list-build": "list builds", "rebuild-step": "steps that rebuild", "pair-pass": "pair passes"}.get(
            args.part, f"bursts of {args.steps} steps each")
        unit = {"list-build": "ns/particle-build", "pair-pass": "ns/particle-pass"}.get(args.part, "ns/particle-step")
        listed = args.part == "list-build"
        print(f"\ncase {args.case}, N = {n}, {args.threads} thread(s), {args.rounds} {what}")
        print(f"{'version':<40} {unit + ' min':>20} {'q25':>7} {'median':>7} {'ratio':>7}  "
              f"{'list hash' if listed else 'force hash' if args.part == 'pair-pass' else 'state hash'}")
        for k, label in enumerate(labels):
            ratio = float(np.median(times[k] / times[0]))
            e = engines[k]
            if listed:
                rows = [e.rows[i, :c].tobytes() for i, c in enumerate(e.count)]
                h = hashlib.sha1(e.count.tobytes() + b"".join(rows)).hexdigest()[:12]
            elif args.part == "pair-pass":
                h = hashlib.sha1(e.f.tobytes() + e.tq.tobytes()).hexdigest()[:12]
            else:
                h = hashlib.sha1(e.x.tobytes() + e.v.tobytes()).hexdigest()[:12]
            print(f"{label:<40} {ns[k].min():20.2f} {np.percentile(ns[k], 25):7.2f} {np.median(ns[k]):7.2f} "
                  f"{ratio:7.3f}  {h}")
        print("ratio: median over the rounds of (this version's burst) / (the baseline's burst of the same round)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
