"""Benchmark of the built-in DEM engine (and LAMMPS on the same case and initial state).

Reference case: φ = 0.3, e = 0.9, frictionless LSD, initial t_c/t_f = 0.1, Δt = t_c/50,
2000 steps, statistics sampled every 100 steps, skin 0.1 d. Prints particle-steps per second (pps)
for the built-in engine at 1 and 2 threads and for LAMMPS at 1 and 2 MPI ranks (when
``sskt.dem.lammps.benchmark`` is available), their ratios, the cost of the contact statistics, the
cost per particle-step from N = 10³ to 10⁶, memory per particle (the engine's arrays, and the peak
resident memory of a whole run) and the Numba compile time; then the four boundary × contact-law
combinations (periodic or Lees–Edwards sheared at the kinetic-theory balanced rate, frictionless or
μ = 0.5) in interleaved rounds with their cost relative to periodic frictionless, and LAMMPS on the
sheared frictional case (:func:`four_combinations`).

Machines here are shared: only ratios taken in one invocation are meaningful.

    python benchmarks/bench_dem.py                       # N = 1e4, 1e5; scaling 1e3..1e5
    python benchmarks/bench_dem.py --scaling 1e3,1e4,1e5,1e6
    python benchmarks/bench_dem.py --sizes 1e4 --steps 500 --no-lammps --scaling ""   # quick
"""

from __future__ import annotations

import argparse
import math
import os
import re
import resource
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np
from numba import njit

from sskt import Material, model
from sskt.dem import case_from_dict, initial_state
from sskt.dem.engine import simulate, specialize
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine, set_threads
from sskt.dem.engine.friction import FrictionParams
from sskt.dem.engine.lees_edwards import streaming_velocity
from sskt.theory.scales import T_k_for_tc_over_tf
from sskt.dem.engine.state import State
from sskt.flows import steady_shear

from _timing import timed_steps  # noqa: E402  (benchmarks/ is on sys.path when run from there)

MAT = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)


def reference_case(n: int, steps: int):
    T = T_k_for_tc_over_tf(MAT, 0.3, 0.1)
    dt = MAT.contact_time / 50
    return case_from_dict({
        "material": MAT.as_dict(), "system": {"n_particles": n, "phi": 0.3, "seed": 1}, "initial": {"T_k": T},
        "run": {"dt_per_contact": 50, "duration": steps * dt, "sample_every_steps": 100},
        "neighbor": {"skin": 0.1},
    })


def time_builtin(case, state, steps: int, threads: int, stats: bool = True) -> dict:
    """pps of ``steps`` steps from ``state`` (engine setup excluded); one run (callers interleave rounds)."""
    set_threads(threads)
    eng = Engine(state, ContactParams.from_material(case.material_obj()), case.dt, case.neighbor.skin * MAT.d)
    eng.track_contacts = stats
    eng.advance(5)  # compile/warm (excluded)
    eng.measure()
    eng.take_events()
    builds0 = eng.n_rebuilds
    fused0 = eng.n_fused
    wall, cpu = timed_steps(eng, steps, (lambda e: e.measure()) if stats else None)
    # cpu_pps: particle-steps per CPU-second of this process (all threads): on a shared machine this
    # is what one uncontended core would give at 1 thread
    return {"pps": state.n * steps / wall, "wall_s": wall, "rebuilds": eng.n_rebuilds, "mem": eng.memory_bytes(),
            "cpu_pps": state.n * steps / cpu, "entries": float(eng.off2[eng.cur, -1]) / state.n,
            "steps_per_build": steps / max(1, eng.n_rebuilds - builds0), "step_bytes": step_bytes(eng),
            "fused": (eng.n_fused - fused0) / steps}


@njit(cache=True)
def _triad(a, b, c, s):
    for i in range(a.size):
        a[i] = b[i] + s * c[i]


def stream_probe(nbytes: int, min_seconds: float = 0.3) -> float:
    """Seconds to stream ``nbytes`` once (triad a = b + s c over three float64 arrays; best sweep)."""
    m = max(64, int(nbytes) // 24)
    a, b, c = np.zeros(m), np.ones(m), np.full(m, 2.0)
    _triad(a, b, c, 0.5)
    best, spent = math.inf, 0.0
    while spent < min_seconds:
        t0 = time.perf_counter()
        _triad(a, b, c, 0.5)
        dt = time.perf_counter() - t0
        best, spent = min(best, dt), spent + dt
    return best


@njit(cache=True)
def _gather(x, radius, nbj, rowid, e1, f):
    """The pair loop's memory pattern without its physics: both partners' x and radius for every entry."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for kk in range(e1):
        i = rowid[kk]
        j = nbj[kk]
        s0 += x[i, 0] + x[j, 0] + radius[i] + radius[j]
        s1 += x[i, 1] + x[j, 1]
        s2 += x[i, 2] + x[j, 2]
    f[0, 0] = s0
    f[0, 1] = s1
    f[0, 2] = s2


def gather_probe(case, state, threads: int, sweeps: int = 5) -> float:
    """ns per particle for the engine's per-step memory pattern stripped of all arithmetic.

    One kick/drift pass (dt = 0, so nothing moves) plus :func:`_gather` over the engine's own
    cell-sorted arrays and neighbour list: what the memory system charges for the step's accesses
    (those of the pairs not in contact; a contact also reads and writes both partners' vp and F).
    """
    set_threads(threads)
    eng = Engine(state, ContactParams.from_material(case.material_obj()), case.dt, case.neighbor.skin * MAT.d)
    eng.advance(5)
    c = eng.cur
    f = np.zeros_like(eng.f)
    args = (eng.x, eng.radius, eng.nbj2[c], eng.rowid, int(eng.off2[c, -1]), f)
    _gather(*args)
    best = math.inf
    for _ in range(sweeps):
        t0 = time.perf_counter()
        specialize.call(specialize.threaded(simulate.kick_drift), False, False, eng.x, eng.v, eng.vp, eng.f, eng.w, eng.wp, eng.tq,
                        eng.inv_mass, eng.inv_inertia, eng.box, 0.0, 0.0, 0.0, eng.chunk_lo, eng.vmax_chunk,
                        eng.cross_chunk, eng.touch[(eng.step + 1) % 2], eng.touch[eng.step % 2])
        _gather(*args)
        best = min(best, time.perf_counter() - t0)
    return best / eng.n * 1e9


def step_bytes(eng: Engine) -> float:
    """Bytes per particle the step streams: what kick/drift and the pair loop read and write."""
    n = eng.n
    per_particle = 4 * 24 + 2 * 8 + 2 * 4  # x, v, vp, f; radius, inv_mass; touch (2 rows)
    entries = float(eng.off2[eng.cur, -1]) / n  # nbj, rowid (int32) + history per list entry
    return per_particle + entries * (4 + 4 + eng.hist2.shape[1] * 8)


def build_probe(case, state, threads: int, builds: int = 3) -> float:
    """ns per particle for one list build of the engine (cell sort, list, history transfer,
    permutation of the particle arrays), best of ``builds``, each after 10 steps of motion."""
    set_threads(threads)
    eng = Engine(state, ContactParams.from_material(case.material_obj()), case.dt, case.neighbor.skin * MAT.d)
    eng.advance(5)
    best = math.inf
    for _ in range(builds):
        eng.advance(10)
        t0 = time.perf_counter()
        eng.rebuild()
        best = min(best, time.perf_counter() - t0)
    return best / eng.n * 1e9


def power_law_exponent(n, cost) -> float:
    """Least-squares slope α of log(cost) against log(N): cost ∝ N^α (α = 0 is flat, 1 would be O(N²))."""
    return float(np.polyfit(np.log(np.asarray(n, dtype=float)), np.log(np.asarray(cost, dtype=float)), 1)[0])


def scaling_report(sizes: list[int], steps: int, threads: int, rounds: int, lammps: bool = True,
                   out: str | None = None) -> dict:
    """Cost per particle-step from N = 10^3 upwards, with the work and the memory traffic behind it.

    The rounds run interleaved over all N (a drift of the shared machine's speed hits every N alike);
    min and median over rounds are printed. Beside each N: the work per particle-step that an O(N)
    engine keeps constant (list entries per particle, the cost of one list build per particle), the
    one rate that grows with N (list builds per step: the fastest of N Maxwellian particles sets the
    running bound, and its speed grows like √(ln N)), the cost split into list builds and the steps
    between them, and a probe of the machine — the time to stream the step's bytes once (triad) — so a
    rise of the cost with N can be read against the rise of the machine's own memory cost. The
    exponent α of a fit cost ∝ N^α sums it up (for LAMMPS too, on the same cases). With ``out``, the
    table goes to ``out/scaling.csv`` (parameters in its header) and a log-log plot to
    ``out/scaling.png``.
    """
    print(f"\n## cost per particle-step ({threads} thread, {steps} steps, stats ON, {rounds} interleaved rounds)")
    states = {}
    for n in sizes:
        case = reference_case(n, steps)
        states[n] = (case, initial_state(case))
    runs = {n: [] for n in sizes}
    info = {}
    for _ in range(rounds):
        for n in sizes:
            case, state = states[n]
            r = time_builtin(case, state, steps, threads)
            runs[n].append(r)
            info[n] = r
    probe, gather, build = {}, {}, {}
    for n in sizes:
        probe[n] = stream_probe(int(info[n]["step_bytes"] * n)) / n * 1e9
        gather[n] = gather_probe(*states[n], threads)
        build[n] = build_probe(*states[n], threads)
    best = {n: min(1e9 / r["pps"] for r in runs[n]) for n in sizes}
    median = {n: float(np.median([1e9 / r["pps"] for r in runs[n]])) for n in sizes}
    base = sizes[0]
    share = {n: build[n] / info[n]["steps_per_build"] for n in sizes}
    between = {n: best[n] - share[n] for n in sizes}
    print(f"{'N':>9} {'min':>7} {'median':>7} {'rel':>5}  {'entries/p':>9} {'build ns/p':>10} {'steps/build':>11} "
          f"{'builds':>6} {'steps':>6} {'rel':>5}  {'B/p-step':>8} {'stream ns/p':>11} {'rel':>5} "
          f"{'gather ns/p':>11} {'engine B/p':>10}")
    for n in sizes:
        r = info[n]
        print(f"{n:>9d} {best[n]:7.1f} {median[n]:7.1f} {best[n] / best[base]:5.2f}  {r['entries']:9.2f} "
              f"{build[n]:10.0f} {r['steps_per_build']:11.1f} {share[n]:6.1f} {between[n]:6.1f} "
              f"{between[n] / between[base]:5.2f}  {r['step_bytes']:8.0f} {probe[n]:11.2f} {probe[n] / probe[base]:5.2f} "
              f"{gather[n]:11.2f} {r['mem'] / n:10.0f}")
    alpha = power_law_exponent(sizes, [best[n] for n in sizes]) if len(sizes) > 1 else math.nan
    print("(ns per particle-step, wall; rel = relative to the smallest N. entries/p: neighbour-list entries per "
          "particle; build ns/p: one list build, per particle (best of 3); steps/build: steps between builds; "
          "builds = build ns/p / steps/build and steps = min - builds: the cost per particle-step of the list builds "
          "and of the steps between them; B/p-step: bytes the step streams per particle; stream ns/p: the machine's "
          "time to stream those bytes once per particle (triad); gather ns/p: the step's own access pattern with no "
          "arithmetic (a kick/drift pass plus both partners' x and radius for every list entry, on the engine's "
          f"arrays); load average {os.getloadavg()[0]:.2f})")
    print(f"built-in: cost ∝ N^α with α = {alpha:.3f} (least squares over N = {sizes[0]:.0e} … {sizes[-1]:.0e}; "
          f"α = 0 is flat, 1 would be O(N²)); dearest / cheapest N = {max(best.values()) / min(best.values()):.2f}")
    lm: dict[int, float] = {}
    if lammps:
        for n in sizes:
            r = time_lammps(*states[n], steps, 1)
            if not r.get("available") or not r.get("pps"):
                print(f"LAMMPS cost per particle-step: skipped ({r.get('reason')})")
                lm = {}
                break
            lm[n] = 1e9 / r["pps"]
    if lm:
        lalpha = power_law_exponent(sizes, [lm[n] for n in sizes]) if len(sizes) > 1 else math.nan
        print("LAMMPS, 1 rank, same cases and initial states, one run each: "
              + ", ".join(f"N = {n}: {lm[n]:.1f} ns ({lm[n] / lm[sizes[0]]:.2f})" for n in sizes)
              + "; built-in/LAMMPS cost ratio " + ", ".join(f"{lm[n] / best[n]:.2f}" for n in sizes)
              + f"; LAMMPS α = {lalpha:.3f}, dearest / cheapest N = {max(lm.values()) / min(lm.values()):.2f}")
    if out:
        _save_scaling(out, sizes, steps, threads, rounds, best, median, info, build, share, between, probe, lm)
    return {"best": best, "median": median, "alpha": alpha, "lammps": lm}


def _save_scaling(out, sizes, steps, threads, rounds, best, median, info, build, share, between, probe, lm) -> None:
    """scaling.csv (the table, parameters in the header) and scaling.png (log-log cost against N)."""
    from sskt.reproduce.core import figure, save_figure, write_csv

    os.makedirs(out, exist_ok=True)
    nan = math.nan
    cols = {
        "N": sizes,
        "ns_per_particle_step_min": [best[n] for n in sizes],
        "ns_per_particle_step_median": [median[n] for n in sizes],
        "list_build_ns_per_particle": [build[n] for n in sizes],
        "steps_per_build": [info[n]["steps_per_build"] for n in sizes],
        "builds_ns_per_particle_step": [share[n] for n in sizes],
        "steps_ns_per_particle_step": [between[n] for n in sizes],
        "entries_per_particle": [info[n]["entries"] for n in sizes],
        "stream_ns_per_particle": [probe[n] for n in sizes],
        "lammps_ns_per_particle_step": [lm.get(n, nan) for n in sizes],
    }
    header = {"case": "phi = 0.3, e = 0.9, frictionless LSD, t_c/t_f(0) = 0.1, dt = t_c/50, skin 0.1 d, stats every "
                      "100 steps", "steps": steps, "threads": threads, "rounds": rounds,
              "alpha_builtin": f"{power_law_exponent(sizes, cols['ns_per_particle_step_min']):.4f}",
              "date": time.strftime("%Y-%m-%d %H:%M"), "command": " ".join(sys.argv)}
    if lm:
        header["alpha_lammps"] = f"{power_law_exponent(sizes, cols['lammps_ns_per_particle_step']):.4f}"
    write_csv(os.path.join(out, "scaling.csv"), cols, header)
    fig, axes = figure()
    ax = axes[0][0]
    ax.loglog(sizes, cols["ns_per_particle_step_min"], "o-", label="built-in (min over rounds)")
    ax.loglog(sizes, cols["steps_ns_per_particle_step"], "s--", ms=4, label="built-in: steps between list builds")
    ax.loglog(sizes, cols["builds_ns_per_particle_step"], "^--", ms=4, label="built-in: list builds")
    if lm:
        ax.loglog(sizes, cols["lammps_ns_per_particle_step"], "D-", label="LAMMPS, 1 rank")
    ax.set_xlabel("N")
    ax.set_ylabel("cost per particle-step [ns]")
    ax.set_title(f"{threads} thread, {steps} steps, stats on", fontsize=9)
    ax.legend(fontsize=7)
    save_figure(fig, os.path.join(out, "scaling.png"))
    print(f"scaling table and plot: {os.path.join(out, 'scaling.csv')}, {os.path.join(out, 'scaling.png')}")


def time_lammps(case, state, steps: int, np_ranks: int) -> dict:
    """``sskt.dem.lammps.benchmark`` plus the "% CPU use" LAMMPS reports (to normalise for contention)."""
    try:
        from sskt.dem.lammps import benchmark
    except ImportError as exc:
        return {"available": False, "reason": f"sskt.dem.lammps.benchmark not importable ({exc})"}
    with tempfile.TemporaryDirectory(prefix="sskt-bench-lammps-") as tmp:
        try:
            res = benchmark(case, state, steps, np=np_ranks, folder=tmp)
        except TypeError:  # an older benchmark() without folder=
            res = benchmark(case, state, steps, np=np_ranks)
        except Exception as exc:  # report, never crash the benchmark
            return {"available": False, "reason": f"LAMMPS benchmark failed: {exc}"}
        log = os.path.join(tmp, "log.lammps")
        cpu = re.findall(r"([0-9.]+)% CPU use with", open(log).read()) if os.path.isfile(log) else []
    res["cpu_fraction"] = float(cpu[-1]) / 100.0 if cpu else math.nan
    return res


def compile_times() -> tuple[float, float]:
    """Seconds to import + compile + run a tiny case: with an empty Numba cache, then cached."""
    code = textwrap.dedent("""
        import time; t = time.perf_counter()
        from sskt.dem import case_from_dict, run
        case = case_from_dict({"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
                               "system": {"n_particles": 300, "phi": 0.3, "seed": 1}, "initial": {"T_k": 0.05},
                               "run": {"duration": 2e-4, "sample_every_steps": 20}})
        run(case, progress=False)
        print(time.perf_counter() - t)
    """)
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            out.append(float(r.stdout.strip().splitlines()[-1]))
    return out[0], out[1]


_PEAK_CODE = """
import resource, sys
sys.path.insert(0, {here!r})
import bench_dem as b
from sskt.dem.engine.engine import Engine
from sskt.dem.engine.contact import ContactParams
from sskt.dem import initial_state
n = int(sys.argv[1])
case = b.reference_case(n, 200)
state = initial_state(case)
eng = Engine(state, ContactParams.from_material(case.material_obj()), case.dt, case.neighbor.skin * b.MAT.d)
eng.advance(200)
eng.measure()
try:  # this process's own high-water mark (ru_maxrss would include the parent's, inherited at fork)
    hwm = [ln for ln in open("/proc/self/status") if ln.startswith("VmHWM:")][0]
    print(int(hwm.split()[1]) * 1024)
except (OSError, IndexError):
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def peak_memory_per_particle(n: int, base_n: int = 1000) -> float:
    """Peak resident memory per particle [bytes] of a whole run at N = ``n`` (initial packing, engine
    setup, 200 steps, one measurement), in a fresh process each, less that of the same run at
    ``base_n`` (the interpreter, the libraries and the compiled code)."""
    code = _PEAK_CODE.format(here=os.path.dirname(os.path.abspath(__file__)))
    peaks = []
    for m in (base_n, n):
        r = subprocess.run([sys.executable, "-c", code, str(m)], capture_output=True, text=True, check=True)
        peaks.append(int(r.stdout.strip().splitlines()[-1]))
    return (peaks[1] - peaks[0]) / (n - base_n)


# ------------------------------------------------------------------ the four boundary × contact-law combinations
PHI = 0.3
MU = 0.5
#: the four combinations, in the order printed; the first is the baseline of the ratios
COMBINATIONS = ("periodic", "sheared", "periodic frictional", "sheared frictional")


def shear_reference_state(n: int):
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


def lammps_case(n: int, steps: int, rate: float, T: float):
    """The sheared frictional reference case as a case file (for the LAMMPS deck)."""
    fmat = Material(d=MAT.d, rho=MAT.rho, k=MAT.k, e=MAT.e, mu=MU)
    return case_from_dict({
        "material": fmat.as_dict(), "system": {"n_particles": n, "phi": PHI, "seed": 1}, "initial": {"T_k": T},
        "run": {"dt_per_contact": 50, "strain": steps * MAT.contact_time / 50 * rate, "sample_every_steps": 100},
        "neighbor": {"skin": 0.1}, "flow": {"kind": "shear", "shear_rate": rate},
    })


def tiled_z(st: State, k: int) -> State:
    """``st`` repeated ``k`` times along z: a box k times as tall with the same cell planes (x, y) as
    ``st``'s (positions, velocities and particles copied; the copies start identical)."""
    shift = np.arange(k)[:, None, None] * np.array([0.0, 0.0, st.box[2]])
    return State(x=(st.x[None] + shift).reshape(-1, 3), v=np.tile(st.v, (k, 1)), radius=np.tile(st.radius, k),
                 mass=np.tile(st.mass, k), box=st.box * np.array([1.0, 1.0, k]))


def setups(n: int, tile_z: int = 1) -> dict:
    """name -> (state, engine keywords) of the four combinations, from one initial state.

    ``tile_z`` > 1: the state of n / tile_z particles repeated tile_z times along z (:func:`tiled_z`),
    so that N is the same but each z-plane of cells holds the particles of the smaller box."""
    if tile_z > 1:
        if n % tile_z:
            raise SystemExit(f"--tile-z {tile_z}: N = {n} must be a multiple of it")
        case, st, T0 = shear_reference_state(n // tile_z)
        st = tiled_z(st, tile_z)
    else:
        case, st, T0 = shear_reference_state(n)
    rate = balanced_shear_rate(T0)
    v = st.v.copy()
    v[:, 0] += streaming_velocity(st.x[:, 1], rate, st.box)
    sheared = State(x=st.x, v=v, radius=st.radius, mass=st.mass, box=st.box)
    fric = FrictionParams.from_material(Material(d=MAT.d, rho=MAT.rho, k=MAT.k, e=MAT.e, mu=MU))
    return {"case": case, "T0": T0, "rate": rate, "sheared_state": sheared,
            "periodic": (st, {}), "sheared": (sheared, {"shear_rate": rate}),
            "periodic frictional": (st, {"friction": fric}),
            "sheared frictional": (sheared, {"shear_rate": rate, "friction": fric})}


def time_combination(case, state, kw: dict, steps: int, threads: int) -> dict:
    """pps of ``steps`` steps (engine setup and 5 warm-up steps excluded), measuring every 100 steps."""
    set_threads(threads)
    eng = Engine(state, ContactParams.from_material(MAT), case.dt, case.neighbor.skin * MAT.d, **kw)
    eng.advance(5)  # compile / warm (excluded)
    eng.measure()
    fused0 = eng.n_fused
    wall, cpu = timed_steps(eng, steps, lambda e: e.measure())
    # cpu_pps: particle-steps per CPU-second of all threads (what one uncontended core would give at
    # 1 thread); on a shared machine the wall-clock pps of 2 threads is not meaningful
    return {"pps": eng.n * steps / wall, "cpu_pps": eng.n * steps / cpu, "wall_s": wall,
            "rebuilds": eng.n_rebuilds, "fused": (eng.n_fused - fused0) / steps, "engine": eng}


def four_combinations(n: int, steps: int, threads: list[int], rounds: int = 3, tile_z: int = 1) -> dict:
    """Best-of-``rounds`` timings {(combination, threads): result}, all interleaved within each round
    (``tile_z``: see :func:`setups`)."""
    s = setups(n, tile_z)
    best: dict = {}
    per_round: dict = {}  # (combination, threads) -> pps of each round
    for _ in range(max(1, rounds)):
        for th in threads:
            for name in COMBINATIONS:
                st, kw = s[name]
                r = time_combination(s["case"], st, kw, steps, th)
                per_round.setdefault((name, th), []).append(r["pps"])
                if (name, th) not in best or r["pps"] > best[name, th]["pps"]:
                    best[name, th] = r
    m = best["sheared", threads[0]]["engine"].measure()
    return {"n": n, "steps": steps, "threads": threads, "rounds": rounds, "rate": s["rate"], "tile_z": tile_z,
            "T_end_over_T0": m["T_k"] / s["T0"], "best": best, "per_round": per_round, "setups": s}


def round_ratios(res: dict, name: str, th: int) -> list[float]:
    """Cost of ``name`` over periodic frictionless in each round (the two measured a few seconds apart)."""
    base = res["per_round"]["periodic", th]
    return [b / x for b, x in zip(base, res["per_round"][name, th])]


def report_combinations(res: dict, lammps: bool = False) -> dict:
    """Print the table of :func:`four_combinations` (and LAMMPS on the sheared frictional case); returns the ratios."""
    n, best = res["n"], res["best"]
    k, box = res["tile_z"], res["setups"]["sheared_state"].box
    tiled = (f" (the state of N/{k} repeated {k}× along z: cell planes of {box[0] / MAT.d:.1f} d × "
             f"{box[1] / MAT.d:.1f} d)" if k > 1 else "")
    print(f"\n## four combinations, N = {n:.3g}{tiled}, {res['steps']} steps, best of {res['rounds']} interleaved rounds "
          f"(shear rate {res['rate']:.4g} 1/s, T_k(end)/T_k(0) = {res['T_end_over_T0']:.3f} sheared; mu = {MU}; "
          f"load average {os.getloadavg()[0]:.2f})")
    ratios = {}
    for th in res["threads"]:
        base = best["periodic", th]["pps"]
        for name in COMBINATIONS:
            r = best[name, th]
            ratios[name, th] = base / r["pps"]
            rr = sorted(round_ratios(res, name, th))
            spread = (f"; per round: median {rr[len(rr) // 2]:.2f}, {rr[0]:.2f}–{rr[-1]:.2f}"
                      if len(rr) > 1 and name != "periodic" else "")
            print(f"  {th} thread{'s' if th > 1 else ' '}  {name:20s} {r['pps']:10.3e} particle-steps/s "
                  f"({r['rebuilds']} list builds, {100 * r['fused']:.0f} % fused)  cost / periodic frictionless = "
                  f"{ratios[name, th]:.2f}{spread}")
    if lammps:
        s = res["setups"]
        lcase = lammps_case(n, res["steps"], s["rate"], s["T0"])
        for th in res["threads"]:
            lm = time_lammps(lcase, s["sheared_state"], res["steps"], th)
            if not lm.get("available") or not lm.get("pps"):
                print(f"  LAMMPS {th} rank{'s' if th > 1 else ' '}: skipped ({lm.get('reason')})")
                continue
            mine = best["sheared frictional", th]["pps"]
            ratios["lammps", th] = mine / lm["pps"]
            print(f"  LAMMPS {th} rank{'s' if th > 1 else ' '} sheared frictional (gran/hooke/history, fix deform): "
                  f"{lm['pps']:.3e} particle-steps/s ({lm['wall_s']:.2f} s loop) -> built-in {th} thread"
                  f"{'s' if th > 1 else ''} / LAMMPS = {ratios['lammps', th]:.2f}")
    return ratios


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1e4,1e5", help="N for the reference comparison")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--scaling", default="1e3,1e4,1e5", help="N for cost per particle-step ('' to skip)")
    ap.add_argument("--scaling-steps", type=int, default=500)
    ap.add_argument("--scaling-rounds", type=int, default=3,
                    help="rounds over all N, interleaved (min and median reported)")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--out", default=None, help="folder for scaling.csv and scaling.png (cost per particle-step)")
    ap.add_argument("--no-compile", action="store_true", help="skip the cold-compile measurement")
    ap.add_argument("--no-shear", action="store_true",
                    help="skip the four boundary x contact-law combinations (and LAMMPS on the sheared frictional case)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="interleaved rounds of the built-in runs of the reference case (best reported)")
    a = ap.parse_args(argv)
    threads = [int(t) for t in a.threads.split(",") if t]
    print(f"# sskt DEM benchmark  (python {sys.version.split()[0]}, {os.cpu_count()} CPUs visible, "
          f"load average {os.getloadavg()[0]:.2f})")
    if not a.no_compile:
        cold, warm = compile_times()
        print(f"compile: first run {cold:.1f} s (empty Numba cache), cached {warm:.1f} s (import + tiny run)")
    for n in [int(float(s)) for s in a.sizes.split(",") if s]:
        case = reference_case(n, a.steps)
        t0 = time.perf_counter()
        state = initial_state(case)
        print(f"\n## reference case N = {n}: {a.steps} steps, dt = t_c/50, t_c/t_f(0) = 0.1, skin 0.1 d "
              f"(initial state {time.perf_counter() - t0:.1f} s)")
        # interleaved rounds (1 thread, 2 threads, no statistics, again ...), best of each: a drift of
        # the shared machine's speed then hits all three alike
        res, lean = {}, None
        for _ in range(max(1, a.repeat)):
            for th in threads:
                r = time_builtin(case, state, a.steps, th)
                if th not in res or r["pps"] > res[th]["pps"]:
                    res[th] = r
            r = time_builtin(case, state, a.steps, threads[0], stats=False)
            if lean is None or r["pps"] > lean["pps"]:
                lean = r
        print(f"(built-in: best of {max(1, a.repeat)} interleaved rounds; LAMMPS: one run each)")
        for th in threads:
            r = res[th]
            print(f"builtin  {th} thread{'s' if th > 1 else ' '}: {r['pps']:.3g} particle-steps/s "
                  f"({r['wall_s']:.2f} s, {r['rebuilds']} list builds, {100 * r['fused']:.0f} % of steps fused, "
                  f"stats ON; per CPU-second of all threads {r['cpu_pps']:.3g}; load average "
                  f"{os.getloadavg()[0]:.2f})")
        if 1 in res and 2 in res:
            print(f"builtin  2 threads / 1 thread = {res[2]['pps'] / res[1]['pps']:.2f}")
        with_ = res[threads[0]]
        print(f"contact statistics cost ({threads[0]} thread, per CPU-second): {with_['cpu_pps']:.3g} pps with, "
              f"{lean['cpu_pps']:.3g} without -> {100 * (lean['cpu_pps'] / with_['cpu_pps'] - 1):.1f} % "
              f"(wall: {with_['pps']:.3g} vs {lean['pps']:.3g})")
        print(f"engine memory: {res[threads[0]]['mem'] / n:.0f} bytes/particle in the engine's arrays; peak "
              f"resident memory of a whole run (packing, setup, steps): {peak_memory_per_particle(n):.0f} "
              "bytes/particle (fresh processes, less a run of N = 1000)")
        if a.no_lammps:
            print("LAMMPS: skipped (--no-lammps)")
            continue
        for th in threads:
            lm = time_lammps(case, state, a.steps, th)
            if not lm.get("available") or not lm.get("pps"):
                print(f"LAMMPS   {th} rank{'s' if th > 1 else ' '}: skipped ({lm.get('reason')})")
                continue
            ratio = res[th]["pps"] / lm["pps"] if th in res else math.nan
            cpu = lm.get("cpu_fraction", math.nan)
            # contention-normalised: LAMMPS pps per CPU-second of each rank vs builtin pps per CPU-second
            # of all its threads times the thread count (both as if each worker had its own core)
            l_cpu = lm["pps"] / cpu if cpu == cpu and cpu > 0 else math.nan
            b_cpu = res[th]["cpu_pps"] * th if th in res else math.nan
            print(f"LAMMPS   {th} rank{'s' if th > 1 else ' '}: {lm['pps']:.3g} particle-steps/s "
                  f"({lm['wall_s']:.2f} s loop, {100 * cpu:.0f} % CPU)  -> builtin/LAMMPS = {ratio:.2f} wall, "
                  f"{b_cpu / l_cpu:.2f} per CPU-second ({b_cpu:.3g} vs {l_cpu:.3g})")
    scaling = [int(float(s)) for s in a.scaling.split(",") if s]
    if scaling:
        scaling_report(scaling, a.scaling_steps, threads[0], a.scaling_rounds, lammps=not a.no_lammps, out=a.out)
    # ---------------------------------------------------------------- the four combinations
    if not a.no_shear:
        for n in [int(float(s)) for s in a.sizes.split(",") if s]:
            report_combinations(four_combinations(n, a.steps, threads, a.repeat), lammps=not a.no_lammps)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(f"\npeak RSS of this process: {peak / 1e6:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
