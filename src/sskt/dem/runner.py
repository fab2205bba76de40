"""``sskt.dem.run``: a case → time series, summary and final state (and files, if asked).

Files written to ``out`` (all optional in Python, always with the CLI):
``case.resolved.toml`` (every default filled in), ``series.csv`` (see :data:`sskt.dem.io.SERIES_COLUMNS`),
``summary.json`` (window means ± block-averaging standard errors), ``run.log``,
``checkpoint.npz`` + ``checkpoint_run.npz`` (resume with ``resume=out``), ``trajectory.dump`` or
``trajectory.xyz`` and ``contact_durations.csv`` on request.

Checkpoints fall on sampling steps and force a neighbour-list rebuild, so a resumed run repeats
the uninterrupted one bit for bit (same thread count; the engine's sums do not depend on it).
"""

from __future__ import annotations

import datetime as _dt
import math
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from .case import Case, load_case
from .contact import ContactParams
from .engine import Engine, set_threads
from .init import initial_state
from .io import SERIES_COLUMNS, Series, write_json
from .state import State
from .trajectory import trajectory_name, truncate_trajectory, write_frame


@dataclass
class Result:
    """What a run returns.

    Attributes
    ----------
    series : Series
        The sampled time series (``series["T_k"]``, ``series.columns``, ``series.to_csv(path)``).
    summary : dict
        Window means with standard errors, event totals over the window, run facts.
    state : State
        The final state (engine particle order; ``state.sorted_by_id()`` for id order).
    case : Case
    histogram : dict
        Contact-duration histogram over the whole run (``counts``, ``edges_over_tc``).
    log : list of str
    """

    series: Series
    summary: dict
    state: State
    case: Case
    histogram: dict = field(default_factory=dict)
    log: list = field(default_factory=list)


def _tc_over_tf_kt(case: Case, T_k: float) -> float:
    """The paper's t_c/t_f with f_KT = (12/d) φ g0 √(T_k/π) and Carnahan–Starling g0 (physics-notes §3)."""
    phi, d = case.system.phi, case.material.d
    g0 = (1.0 - 0.5 * phi) / (1.0 - phi) ** 3
    return case.material_obj().contact_time * 12.0 / d * phi * g0 * math.sqrt(T_k / math.pi)


def T_k_for_tc_over_tf(material, phi: float, tc_over_tf: float) -> float:
    """Kinetic temperature [m^2/s^2] at which the paper's t_c/t_f (f_KT, Carnahan–Starling g0) has a given value.

    .. math:: T_k = \\pi \\left(\\frac{t_c/t_f}{t_c\\,(12/d)\\,\\phi\\, g_0}\\right)^2

    Examples
    --------
    >>> from sskt import Material
    >>> round(T_k_for_tc_over_tf(Material(d=1e-3, rho=2500.0, k=1e3, e=1.0), 0.3, 0.05), 6)
    0.015277
    """
    g0 = (1.0 - 0.5 * phi) / (1.0 - phi) ** 3
    return math.pi * (tc_over_tf / (material.contact_time * 12.0 / material.d * phi * g0)) ** 2


def summarize(case: Case, series: Series, events: np.ndarray, t_from: float | None = None,
              n_particles: int | None = None) -> dict:
    """Window means ± standard errors of every column, and event totals over the window.

    The window is t > ``t_from`` (default ``[run] average_after``); the t = 0 row is never included.
    """
    from .quantity import block_average

    t = series["t"]
    t_from = case.run.average_after if t_from is None else t_from
    sel = (t > t_from) & (np.arange(len(t)) > 0)
    out: dict = {"window": {"t_from": float(t_from), "t_to": float(t[-1]) if len(t) else math.nan,
                            "n_samples": int(sel.sum())}, "mean": {}, "stderr": {}}
    for c in series.columns:
        if c == "t":
            continue
        m, se, _ = block_average(series[c][sel])
        out["mean"][c] = m
        out["stderr"][c] = se
    ev = events[sel].sum(axis=0) if len(events) else np.zeros(5)
    dt = case.dt
    n = case.system.n_particles if n_particles is None else n_particles
    span = float(t[sel][-1] - t[np.nonzero(sel)[0][0] - 1]) if sel.any() else math.nan
    out["events"] = {
        "begun": float(ev[0]),
        "ended": float(ev[1]),
        "ended_binary": float(ev[2]),
        "collision_rate": ev[0] / (n * span) if span > 0 else math.nan,
        "binary_fraction": ev[2] / ev[1] if ev[1] else math.nan,
        "mean_contact_duration": ev[3] / ev[1] * dt if ev[1] else math.nan,
        "mean_binary_contact_duration": ev[4] / ev[2] * dt if ev[2] else math.nan,
    }
    mat = case.material_obj()
    T_k = out["mean"].get("T_k", math.nan)
    out["reference"] = {
        "t_c": mat.contact_time, "dt": dt, "H": mat.H, "H_exact": mat.H_exact,
        "tc_over_tf_KT": _tc_over_tf_kt(case, T_k) if T_k == T_k else math.nan,
        "tc_over_tf_KT_initial": _tc_over_tf_kt(case, case.initial.T_k),
    }
    return out


class _Files:
    def __init__(self, out: Path | None, case: Case, append: bool):
        self.out = out
        self.traj = None
        if out is None:
            return
        out.mkdir(parents=True, exist_ok=True)
        self.log_fh = open(out / "run.log", "a" if append else "w")
        if case.output.trajectory_every > 0:
            self.traj = open(out / trajectory_name(case.output.trajectory_format), "a" if append else "w")

    def log(self, msg: str) -> None:
        if self.out is not None:
            stamp = _dt.datetime.now().isoformat(timespec="seconds")
            self.log_fh.write(f"{stamp} {msg}\n")
            self.log_fh.flush()

    def close(self) -> None:
        if self.out is not None:
            self.log_fh.close()
            if self.traj:
                self.traj.close()


def _save_checkpoint(out: Path, engine: Engine, case: Case, series: Series, events: list, last_sample: int) -> None:
    engine.rebuild()  # a rebuilt list is reproducible from the saved state alone
    engine.to_state().save(out / "checkpoint.npz")
    counts, _ = engine.duration_histogram()
    np.savez(out / "checkpoint_run.tmp.npz", events=np.array(events).reshape(-1, 5), dur_hist=counts,
             last_sample=np.int64(last_sample), n_rebuilds=np.int64(engine.n_rebuilds),
             **{"col_" + c: series[c] for c in series.columns})
    (out / "checkpoint_run.tmp.npz").replace(out / "checkpoint_run.npz")
    series.to_csv(out / "series.csv")


def run(case: Case | str | Path, *, state: State | None = None, out: str | Path | None = None,
        progress: bool = True, resume: str | Path | None = None, backend: str = "builtin",
        threads: int | None = None, stop_after_steps: int | None = None,
        backend_options: dict | None = None) -> Result:
    """Run a DEM case and return its :class:`Result`.

    Parameters
    ----------
    case : Case or path to a TOML case file
    state : State, optional
        Initial state (default :func:`sskt.dem.init.initial_state`).
    out : folder, optional
        Write the output files there (none if omitted).
    progress : bool
        Show a progress bar (simulated time, ETA, particle-steps/s).
    resume : folder, optional
        Continue the run whose checkpoint is in this folder (its case.resolved.toml is used;
        output goes to ``out`` or, by default, the same folder).
    backend : "builtin" or "lammps"
    threads : int, optional
        Numba threads (default ``[neighbor] threads``, 0 = all).
    stop_after_steps : int, optional
        Stop at the first sampling step at or after this step (simulates an interruption).
    backend_options : dict, optional
        Passed to the backend: for "lammps", ``np`` (MPI ranks), ``track_contacts``, ``via``
        (see :func:`sskt.dem.lammps.run`).
    """
    if resume is not None:
        resume = Path(resume)
        case = load_case(resume / "case.resolved.toml")
    elif not isinstance(case, Case):
        case = load_case(case)
    if backend == "lammps":
        from . import lammps  # owned by the LAMMPS backend

        if resume is not None:
            raise ValueError("the LAMMPS backend cannot resume a run (LAMMPS runs restart from the case)")
        return lammps.run(case, state=state, out=out, progress=progress, **(backend_options or {}))
    if backend != "builtin":
        raise ValueError(f"backend = {backend!r} is not known: use 'builtin' or 'lammps'")
    if case.flow.kind == "shear" or case.material.mu > 0:
        from .runner_shear import run_shear  # Lees–Edwards and/or frictional kernel

        return run_shear(case, state=state, out=out, progress=progress, resume=resume, threads=threads,
                         stop_after_steps=stop_after_steps)

    out = Path(out) if out is not None else (resume if resume is not None else None)
    nthreads = set_threads(threads if threads is not None else case.neighbor.threads)
    if resume is not None and out is not None and case.output.trajectory_every > 0:
        fmt = case.output.trajectory_format
        with np.load(resume / "checkpoint.npz") as z:
            truncate_trajectory(out / trajectory_name(fmt), fmt, int(z["step"]))
    files = _Files(out, case, append=resume is not None)
    log_lines: list[str] = []

    def log(msg: str) -> None:
        log_lines.append(msg)
        files.log(msg)

    mat = case.material_obj()
    params = ContactParams.from_material(mat, case.contact.clip_attractive)
    dt = case.dt
    S = case.sample_every_steps
    n_total = case.n_steps
    C = 0
    if case.output.checkpoint_every > 0:
        C = max(1, int(math.ceil(round(case.output.checkpoint_every / dt) / S))) * S
    Tr = max(1, int(round(case.output.trajectory_every / dt))) if case.output.trajectory_every > 0 else 0

    if resume is not None:
        state = State.load(resume / "checkpoint.npz")
        with np.load(resume / "checkpoint_run.npz") as z:
            series = Series(data={c: z["col_" + c] for c in Series().columns})
            events = [row for row in z["events"]]
            last_sample = int(z["last_sample"])
            dur_hist0 = z["dur_hist"].copy()
        log(f"resumed from {resume} at step {state.step}")
    else:
        if state is None:
            t0 = time.perf_counter()
            state = initial_state(case)
            log(f"initial state: N = {state.n}, phi = {state.phi:.4f}, packing {time.perf_counter() - t0:.2f} s")
        series = Series()
        events = []
        last_sample = state.step
        dur_hist0 = None
    if out is not None:
        (out / "case.resolved.toml").write_text(case.to_toml())
    log(f"sskt DEM builtin: N = {state.n}, dt = {dt:.6g} s (t_c/{case.run.dt_per_contact:g}), "
        f"{n_total} steps, sample every {S}, threads = {nthreads}, "
        f"python {platform.python_version()}, numba {numba.__version__}")

    t_build = time.perf_counter()
    engine = Engine(state, params, dt, case.neighbor.skin * mat.d, case.run.dt_per_contact, log=log)
    if dur_hist0 is not None:
        engine.dur_hist[0] += dur_hist0
    log(f"engine ready in {time.perf_counter() - t_build:.2f} s (list capacity {engine.capacity})")
    n = engine.n

    def sample() -> None:
        nonlocal last_sample
        row = engine.measure()
        ev = engine.take_events()
        row["t"] = engine.t
        interval = (engine.step - last_sample) * dt
        if interval > 0:
            row["collision_rate"] = ev[0] / (n * interval)
            row["binary_fraction"] = ev[2] / ev[1] if ev[1] else math.nan
            row["mean_contact_duration"] = ev[3] / ev[1] * dt if ev[1] else math.nan
        series.append(row)
        events.append(ev)
        last_sample = engine.step

    if resume is None:
        sample()
        if files.traj and Tr:
            _dump(files.traj, engine, case)

    def checkpoint() -> None:
        _save_checkpoint(out, engine, case, series, events, last_sample)

    start_step, wall, pps, stopped = drive(
        engine, n_total, S, Tr=Tr, C=C, sample=sample,
        dump=(lambda: _dump(files.traj, engine, case)) if files.traj else None,
        checkpoint=checkpoint if out is not None else None, log=log, progress=progress,
        stop_after_steps=stop_after_steps, postfix=lambda: f"t = {engine.t:.4g} s")

    ev_arr = np.array(events).reshape(-1, 5)
    summary = summarize(case, series, ev_arr, n_particles=n)
    summary["run"] = {"n_particles": n, "steps": engine.step, "wall_s": wall, "particle_steps_per_s": pps,
                      "threads": nthreads, "list_builds": engine.n_rebuilds, "overflows": engine.n_overflows,
                      "stopped_early": stopped, "backend": "builtin"}
    counts, edges = engine.duration_histogram()
    hist = {"counts": counts, "edges_over_tc": edges}
    if out is not None:
        if not stopped:
            _save_checkpoint(out, engine, case, series, events, last_sample)
        series.to_csv(out / "series.csv")
        write_json(out / "summary.json", summary)
        if case.output.contact_histogram:
            lines = ["duration_over_tc_low,duration_over_tc_high,count"]
            lines += [f"{a!r},{b!r},{c!r}" for a, b, c in zip(edges[:-1], edges[1:], counts)]
            (out / "contact_durations.csv").write_text("\n".join(lines) + "\n")
    files.close()
    return Result(series=series, summary=summary, state=engine.to_state(), case=case, histogram=hist, log=log_lines)


def drive(engine, n_total: int, S: int, *, Tr: int = 0, C: int = 0, sample, dump=None, checkpoint=None,
          log, progress: bool = True, stop_after_steps: int | None = None, postfix=lambda: ""):
    """Advance ``engine`` to step ``n_total``, calling ``sample()`` every S steps (and at the end),
    ``dump()`` every Tr steps and ``checkpoint()`` every C steps, with a progress bar.

    Shared by the periodic and the Lees–Edwards runners. Returns
    ``(start_step, wall_s, particle_steps_per_s, stopped_early)``.
    """
    from tqdm import tqdm

    n = engine.n
    start_step = engine.step
    builds0 = engine.n_rebuilds
    bar = tqdm(total=n_total, initial=start_step, unit="step", disable=not progress, dynamic_ncols=True,
               bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} steps [{elapsed}<{remaining}] {postfix}")
    wall0 = time.perf_counter()
    stopped = False
    try:
        while engine.step < n_total:
            s = engine.step
            nxt = min((s // S + 1) * S, n_total)
            if Tr:
                nxt = min(nxt, (s // Tr + 1) * Tr)
            engine.advance(nxt - s)
            s = engine.step
            if s % S == 0 or s == n_total:
                sample()
            if dump is not None and Tr and s % Tr == 0:
                dump()
            if C and checkpoint is not None and s % C == 0 and s < n_total:
                checkpoint()
                log(f"checkpoint at step {s}")
            wall = time.perf_counter() - wall0
            bar.update(s - bar.n)
            if wall > 0:
                bar.set_postfix_str(f"{postfix()}, {n * (s - start_step) / wall:.3g} particle-steps/s", refresh=False)
            if stop_after_steps is not None and s >= stop_after_steps and s % S == 0 and s < n_total:
                stopped = True
                log(f"stopped at step {s} (stop_after_steps)")
                break
    finally:
        bar.close()
    wall = time.perf_counter() - wall0
    pps = n * (engine.step - start_step) / wall if wall > 0 else math.nan
    log(f"{engine.step - start_step} steps in {wall:.3f} s: {pps:.4g} particle-steps/s; "
        f"{engine.n_rebuilds} list builds, {engine.n_overflows} capacity overflows handled")
    d_mean = 2.0 * float(np.mean(engine.radius))
    hint = skin_hint(engine.step - start_step, engine.n_rebuilds - builds0, engine.skin / d_mean)
    if hint:
        log(hint)
    return start_step, wall, pps, stopped


def skin_hint(steps: int, builds: int, skin_d: float) -> str | None:
    """A note for the run log when the Verlet skin ``skin_d`` [d] is far from its best, judged from
    the steps per list build of the run (``benchmarks/bench_skin.py`` measures the trade-off: in
    dilute gases rebuilt every 2.5–11 steps at 0.1 d, a skin of 0.5 d ran 1.5–1.9× faster; at
    φ = 0.3–0.5 and 27–60 steps per build, 0.1 d was the fastest). None otherwise.
    """
    if steps < 200 or builds < 1:
        return None
    per_build = steps / builds
    if per_build < 12:
        return (f"note: the neighbour list was rebuilt every {per_build:.1f} steps (skin {skin_d:g} d): the "
                "particles move far per step, and a larger [neighbor] skin is likely faster (about 0.5 d in dilute "
                "gases; see 'Choosing the skin' in the README)")
    if per_build > 300 and skin_d > 0.15:
        return (f"note: the neighbour list was rebuilt only every {per_build:.0f} steps (skin {skin_d:g} d): a "
                "smaller [neighbor] skin (0.1-0.2 d) is likely faster (see 'Choosing the skin' in the README)")
    return None


def _dump(fh, engine, case: Case) -> None:
    """One trajectory frame of the engine's state (sheared runs: the box tilt and peculiar velocities)."""
    write_frame(fh, case.output.trajectory_format, engine.step, engine.to_state(),
                shear_rate=getattr(engine, "shear_rate", 0.0), offset=getattr(engine, "offset", 0.0))
