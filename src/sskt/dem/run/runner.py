"""``sskt.dem.run``: a case → time series, summary and final state (and files, if asked).

Files written to ``out`` (all optional in Python, always with the CLI):
``case.resolved.toml`` (every default filled in), ``series.csv`` (see :data:`sskt.dem.run.io.SERIES_COLUMNS`),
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
from pathlib import Path

import numba
import numpy as np

from ..engine.contact import ContactParams
from ..engine.engine import Engine, set_threads
from ..engine.state import State
from .case import Case, load_case
from .common import Result, drive, dump_frame, summarize
from .init import initial_state
from .io import SERIES_COLUMNS, Series, write_json
from .limits import check_run
from .runner_shear import run_shear
from .trajectory import trajectory_name, truncate_trajectory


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
        backend_options: dict | None = None, confirm: bool = False) -> Result:
    """Run a DEM case and return its :class:`Result`.

    Parameters
    ----------
    case : Case or path to a TOML case file
    state : State, optional
        Initial state (default :func:`sskt.dem.run.init.initial_state`).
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
    confirm : bool
        The run is meant even though it is longer than :data:`sskt.dem.run.limits.STEP_LIMIT` steps
        (``--yes`` on the command line); without it such a run is refused before it starts.
    """
    if resume is not None:
        resume = Path(resume)
        case = load_case(resume / "case.resolved.toml")
    elif not isinstance(case, Case):
        case = load_case(case)
    check_run(case, confirm=confirm, state=state, backend=backend)  # length, memory, a given state
    if backend == "lammps":
        from .. import lammps  # owned by the LAMMPS backend

        if resume is not None:
            raise ValueError("the LAMMPS backend cannot resume a run (LAMMPS runs restart from the case)")
        return lammps.run(case, state=state, out=out, progress=progress, **(backend_options or {}))
    if backend != "builtin":
        raise ValueError(f"backend = {backend!r} is not known: use 'builtin' or 'lammps'")
    if case.flow.kind == "shear" or case.material.mu > 0:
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
            dump_frame(files.traj, engine, case)

    def checkpoint() -> None:
        _save_checkpoint(out, engine, case, series, events, last_sample)

    start_step, wall, pps, stopped = drive(
        engine, n_total, S, Tr=Tr, C=C, sample=sample,
        dump=(lambda: dump_frame(files.traj, engine, case)) if files.traj else None,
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


