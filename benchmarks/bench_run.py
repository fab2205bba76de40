"""What the run around the engine costs: ``sskt.dem.run`` with its files against the bare engine.

On ``bench_dem.py``'s reference case (φ = 0.3, e = 0.9, initial t_c/t_f = 0.1, Δt = t_c/50, sampled
every 100 steps) this times, in interleaved rounds (best of ``--rounds``):

* ``engine``: the engine alone, measured and its events taken every 100 steps (``_timing.timed_steps``);
* ``run``: ``sskt.dem.run`` writing into a folder — the series row appended at every sample,
  ``--checkpoints`` checkpoints (fsynced single files), the summary — timed as the run reports it
  (``summary["run"]["particle_steps_per_s"]``: the step loop with its samples and checkpoints).

The ratio run/engine is the cost of the run's bookkeeping and files (1.0: none). Machines here are
shared: only ratios taken in one invocation are meaningful.

    python benchmarks/bench_run.py                    # N = 1e4, 2000 steps
    python benchmarks/bench_run.py --sizes 1e4,1e5 --steps 1000
"""

from __future__ import annotations

import argparse
import tempfile

from sskt import Material
from sskt.dem import case_from_dict, initial_state, run
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine, set_threads
from sskt.theory.scales import T_k_for_tc_over_tf

from _timing import timed_steps  # noqa: E402  (benchmarks/ is on sys.path when run from there)

MAT = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)


def reference_case(n: int, steps: int, checkpoints: int):
    dt = MAT.contact_time / 50
    return case_from_dict({
        "material": MAT.as_dict(), "system": {"n_particles": n, "phi": 0.3, "seed": 1},
        "initial": {"T_k": T_k_for_tc_over_tf(MAT, 0.3, 0.1)},
        "run": {"dt_per_contact": 50, "duration": steps * dt, "sample_every_steps": 100},
        "output": {"checkpoint_every": steps * dt / checkpoints if checkpoints else 0.0},
        "neighbor": {"skin": 0.1, "threads": 1},
    })


def time_engine(case, state, steps: int) -> float:
    eng = Engine(state, ContactParams.from_material(case.material_obj()), case.dt, case.neighbor.skin * MAT.d)
    eng.advance(5)  # warm (excluded)
    wall, _ = timed_steps(eng, steps, measure=lambda e: e.measure())
    return state.n * steps / wall


def time_run(case, state) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        res = run(case, state=state, out=tmp, progress=False, threads=1)
    return float(res.summary["run"]["particle_steps_per_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1e4", help="comma-separated N")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--checkpoints", type=int, default=4, help="checkpoints during the run (and one at the end)")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    set_threads(1)
    print(f"reference case, 1 thread, {args.steps} steps, sampled every 100, {args.checkpoints} checkpoints; "
          f"best of {args.rounds} interleaved rounds")
    print(f"{'N':>8} {'engine pps':>12} {'run pps':>12} {'run/engine':>11}")
    for n in (int(float(x)) for x in args.sizes.split(",")):
        case = reference_case(n, args.steps, args.checkpoints)
        state = initial_state(case)
        time_engine(case, state, 100)  # compile/warm both paths once
        time_run(reference_case(n, 200, 1), state)
        best = {"engine": 0.0, "run": 0.0}
        for _ in range(args.rounds):
            best["engine"] = max(best["engine"], time_engine(case, state, args.steps))
            best["run"] = max(best["run"], time_run(case, state))
        print(f"{n:>8} {best['engine']:>12.4g} {best['run']:>12.4g} {best['run'] / best['engine']:>11.3f}")


if __name__ == "__main__":
    main()
