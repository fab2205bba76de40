"""Cost per particle-step against the Verlet skin, for dilute and dense, cold and hot granular gases.

The skin trades list length (entries per particle grow like (1 + skin)³ − 1) against the rate of
list builds (one per skin/2 of travel of the fastest particle). The best skin depends on φ and on
how fast particles move per step, i.e. on t_c/t_f: this script measures the trade-off on the
built-in engine so that a user can choose ``[neighbor] skin``. Each case: N particles, e = 0.75,
Δt = t_c/50, frictionless LSD, one thread, ``--steps`` steps after 10 warm-up steps, best of
``--rounds`` interleaved rounds (these machines are shared; compare numbers within one row).

    python benchmarks/bench_skin.py                      # N = 2e4, 4 cases, skins 0.1 ... 0.8 d
    python benchmarks/bench_skin.py --n 1e5 --skins 0.1,0.2,0.4
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

from sskt import Material
from sskt.dem import case_from_dict, initial_state
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine, set_threads
from sskt.theory.scales import T_k_for_tc_over_tf

#: (φ, initial t_c/t_f): dilute hot, dilute cold, moderate (the speed benchmark's case), dense hot
CASES = ((0.076, 0.18), (0.05, 0.02), (0.3, 0.1), (0.5, 0.2))


def make_case(n: int, phi: float, tc_over_tf: float, e: float = 0.75):
    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=e)
    return mat, case_from_dict({
        "material": mat.as_dict(), "system": {"n_particles": n, "phi": phi, "seed": 1},
        "initial": {"T_k": T_k_for_tc_over_tf(mat, phi, tc_over_tf)},
        "run": {"dt_per_contact": 50, "duration": 100 * mat.contact_time / 50, "sample_every_steps": 10},
    })


def time_skin(case, state, d: float, skin_d: float, steps: int) -> dict | None:
    """ns per particle-step, steps per list build and list entries per particle at one skin [d]."""
    try:
        eng = Engine(state, ContactParams.from_material(case.material_obj()), case.dt, skin_d * d)
    except ValueError:  # box too small for this cutoff
        return None
    eng.advance(10)
    b0 = eng.n_rebuilds
    t0 = time.perf_counter()
    eng.advance(steps)
    wall = time.perf_counter() - t0
    return {"ns": wall / (eng.n * steps) * 1e9, "steps_per_build": steps / max(1, eng.n_rebuilds - b0),
            "entries": float(eng.off2[eng.cur, -1]) / eng.n}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", default="2e4", help="particles per case")
    ap.add_argument("--skins", default="0.1,0.2,0.3,0.5,0.8", help="skins [d]")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    n = int(float(a.n))
    skins = [float(s) for s in a.skins.split(",") if s]
    set_threads(1)
    print(f"# cost per particle-step against the skin (N = {n}, 1 thread, {a.steps} steps, best of {a.rounds} "
          f"interleaved rounds; load average {os.getloadavg()[0]:.2f})")
    for phi, tc in CASES:
        mat, case = make_case(n, phi, tc)
        state = initial_state(case)
        best: dict[float, dict] = {}
        for _ in range(a.rounds):
            for s in skins:
                r = time_skin(case, state, mat.d, s, a.steps)
                if r is not None and (s not in best or r["ns"] < best[s]["ns"]):
                    best[s] = r
        if not best:
            print(f"phi = {phi}, t_c/t_f = {tc}: box too small for every skin")
            continue
        fastest = min(best, key=lambda s: best[s]["ns"])
        cells = "; ".join(f"{s:g} d: {r['ns']:.1f} ns ({r['steps_per_build']:.1f} steps/build, {r['entries']:.2f} "
                          f"entries/p)" for s, r in best.items())
        ref = best.get(0.1)
        gain = f", {ref['ns'] / best[fastest]['ns']:.2f}x the speed at 0.1 d" if ref else ""
        print(f"phi = {phi}, t_c/t_f = {tc}: {cells}  -> fastest {fastest:g} d{gain}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
