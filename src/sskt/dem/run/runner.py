"""``sskt.dem.run``: a case → time series, summary and final state (and files, if asked).

One loop runs every case; a sheared or frictional case adds its columns, statistics and files
through :class:`sskt.dem.run.sheared.ShearAdditions`, and the engine is reached only through
:class:`sskt.dem.run.stepper.Stepper`.

Files written to ``out`` (all optional in Python, always with the CLI): ``case.resolved.toml``
(every default filled in), ``series.csv`` (columns and units in :mod:`sskt.dem.run.columns`),
``summary.json`` (window means ± block-averaging standard errors, units, provenance), ``run.log``,
``checkpoint.npz`` and ``checkpoint.prev.npz`` (resume with ``resume=out``), ``trajectory.dump`` or
``trajectory.xyz``, ``contact_durations.csv`` and ``velocity_profile.csv`` on request.

What a crash costs: ``series.csv`` and the trajectory are appended as they are sampled, one whole
row or frame per write; checkpoints (:mod:`sskt.dem.run.checkpoint`) are single files replaced
atomically, the previous one kept; ``summary.json`` is written last, so its presence means the
run's files are complete. A run killed at any moment resumes from its newest good checkpoint, cuts
``series.csv`` and the trajectory back to it, and ends with the files of the uninterrupted run.
While a run writes to a folder it holds a lock there (:class:`sskt.dem.run.files.FolderLock`).

Checkpoints fall on sampling steps and force a neighbour-list rebuild, so a resumed run repeats
the uninterrupted one bit for bit (the engine's sums do not depend on the thread count).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import os
import platform
import time
import warnings
from pathlib import Path

import numba
import numpy as np

from ..._validate import ParameterError
from ..engine.contact import clipped_binary_collision
from ..engine.engine import duration_edges, set_threads
from ..engine.guard import check_state
from ..engine.state import State
from . import checkpoint as ckpt
from .case import Case, check_case, load_case
from .columns import columns_for
from .common import Result, drive, finish_summary, frame_text, summarize
from .files import AppendFile, FolderLock, file_crc32, os_error, truncate, write_atomic
from .init import initial_state, packing_grid_bytes
from .io import Series, write_json
from .limits import check_memory, check_run
from .sheared import PeriodicAdditions, ShearAdditions
from .stepper import Stepper, extended
from .trajectory import trajectory_name, whole_frames


class _Log:
    """``run.log`` (appended, one timestamped line per message) and the in-memory list of messages."""

    def __init__(self, out: Path | None, fresh: bool):
        self.lines: list[str] = []
        self.file = AppendFile(out / "run.log", label="run.log", fresh=fresh) if out is not None else None

    def __call__(self, msg: str) -> None:
        self.lines.append(msg)
        if self.file is not None:
            self.file.write(f"{_dt.datetime.now().isoformat(timespec='seconds')} {msg}\n")

    def close(self) -> None:
        if self.file is not None:
            self.file.close()


def _open_series(out: Path, series: Series, ck, elsewhere: bool = False) -> AppendFile:
    """``series.csv`` ready for appending: new, or cut back to the checkpoint it resumes from (rebuilt from
    the checkpoint when the run resumes into another folder than its own, ``elsewhere``)."""
    path = out / "series.csv"
    if ck is None:
        return AppendFile(path, label="series", fresh=True, header=series.header_text())
    size = int(ck.meta["series_bytes"])
    text = series.csv_text().encode()  # what the file held at the checkpoint, from the checkpoint's samples
    if (not elsewhere and len(text) == size and path.is_file() and path.stat().st_size >= size
            and _head(path, size) == text):
        truncate(path, size, "series")
    else:  # missing, shorter than at the checkpoint, changed, or another file: rebuilt from the checkpoint
        if not elsewhere and path.is_file() and path.stat().st_size >= size:  # (shorter: not yet on disk at a crash)
            warnings.warn(f"{path} differs from the samples of the checkpoint it resumes from: rebuilt from the "
                          "checkpoint", stacklevel=3)
        write_atomic(path, text, label="series.rebuilt")
    return AppendFile(path, label="series", fresh=False)


def _open_trajectory(out: Path, case: Case, ck, log, source: Path | None = None) -> AppendFile:
    """The trajectory ready for appending: new, or cut back to the checkpoint; a run resumed into another
    folder than its own, ``source``, takes the frames up to the checkpoint from the trajectory there."""
    name = trajectory_name(case.output.trajectory_format)
    path = out / name
    if ck is None:
        return AppendFile(path, label="trajectory", fresh=True)
    size = ck.meta.get("trajectory_bytes")
    origin = path if source is None else source / name
    if size is not None and origin.is_file() and origin.stat().st_size >= size:
        if source is None:
            truncate(path, int(size), "trajectory")
        else:
            write_atomic(path, _head(origin, int(size)), label="trajectory.copied")
        # its first size bytes were checked against the checkpoint's CRC (_check_trajectory_end), where it has one
        return AppendFile(path, label="trajectory", fresh=False, crc=ck.meta.get("trajectory_crc32"))
    msg = f"{origin} is shorter than at the checkpoint: frames up to step {ck.step} are missing from {path}"
    if origin.is_file():  # what it holds, cut back to its last whole frame (a part of one would end it for readers)
        whole = whole_frames(_head(origin, origin.stat().st_size), case.output.trajectory_format, ck.state.n)
        if len(whole) < origin.stat().st_size:
            msg += " (a part of a frame at its end is dropped)"
        if source is not None or len(whole) < origin.stat().st_size:
            write_atomic(path, whole, label="trajectory.copied")
    warnings.warn(msg, stacklevel=3)
    log("WARNING " + msg)
    fresh = not path.is_file() or (source is not None and not origin.is_file())
    return AppendFile(path, label="trajectory", fresh=fresh)


def _head(path: Path, size: int) -> bytes:
    """The first ``size`` bytes of ``path``."""
    try:
        with open(path, "rb") as fh:
            return fh.read(size)
    except OSError as exc:
        raise os_error(path, exc) from None


def _check_run_data(case: Case, columns, extra_keys):
    """The check of a checkpoint's state and run data against its header and its case (for
    :func:`sskt.dem.run.checkpoint.load`): a state the engine would refuse, a start after the
    checkpoint's step, or a time that disagrees with its step and its series."""
    shear_rate = float(case.flow.shear_rate) if case.flow.kind == "shear" else 0.0

    def check(ck) -> None:
        a, m = ck.arrays, ck.meta
        missing = [k for k in ("events", "last_sample", "dur_hist", "n_rebuilds", "n_overflows", *extra_keys,
                               *("col_" + c for c in columns)) if k not in a]
        if missing or "series_bytes" not in m:
            raise ckpt.CheckpointError(f"{ck.path} lacks {', '.join(missing) or 'series_bytes'} (another kind of run?)")
        sizes = {k: m.get(k) for k in ("n_samples", "series_bytes", "trajectory_bytes", "trajectory_crc32")}
        if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0
                   for k, v in sizes.items() if v is not None or k not in ("trajectory_bytes", "trajectory_crc32")):
            raise ckpt.CheckpointError(f"{ck.path}: its header's counts are not whole numbers >= 0 "
                                       f"({', '.join(f'{k} = {v!r}' for k, v in sizes.items())})")
        _check_trajectory_end(ck, case)
        n = m["n_samples"]
        lengths = {len(a["col_" + c]) for c in columns} | {len(a["events"])} | {len(a[k]) for k in extra_keys}
        if lengths != {n} or int(a["last_sample"]) != ck.step:
            raise ckpt.CheckpointError(f"{ck.path}: its parts disagree (samples {sorted(lengths)} vs {n}, last "
                                       f"sample at step {int(a['last_sample'])} vs step {ck.step})")
        try:
            check_state(ck.state, case.k, case.dt, shear_rate=shear_rate, what=str(ck.path))
        except ParameterError as exc:
            raise ckpt.CheckpointError(str(exc)) from None
        start_step, start_t = m.get("start_step", 0), m.get("start_t", 0.0)
        ok = (isinstance(start_step, int) and isinstance(start_t, (int, float)) and 0 <= start_step <= ck.step
              and math.isfinite(start_t) and start_t >= 0.0)
        t_end = float(start_t) - start_step * case.dt + ck.step * case.dt if ok else math.nan  # as the engine counts
        t = a["col_t"]
        close = (lambda x, y: abs(x - y) <= 1e-9 * max(abs(x), abs(y), case.dt))
        if not (ok and n > 0 and close(float(t[0]), float(start_t)) and close(float(t[-1]), ck.state.t)
                and close(ck.state.t, t_end)):
            raise ckpt.CheckpointError(
                f"{ck.path}: its start (step {start_step}, t = {start_t!r} s), its step {ck.step} at t = "
                f"{ck.state.t!r} s and its series (t = {float(t[0]) if n else math.nan!r} to "
                f"{float(t[-1]) if n else math.nan!r} s) disagree at dt = {case.dt!r} s")
    return check


def _check_trajectory_end(ck, case: Case) -> None:
    """Refuse a checkpoint whose trajectory_bytes do not fall at the end of a frame of the trajectory beside
    it (where that is as long): cut back there, the trajectory would lose frames and end in a part of one.
    Refuse it too where the trajectory's first trajectory_bytes are not what the run had written when it
    checkpointed (their CRC-32 differs from the checkpoint's ``trajectory_crc32``): frames changed or
    damaged since, which the run would carry on from as if they were its own. A damage after the previous
    checkpoint's end leaves that one to resume from (:func:`sskt.dem.run.checkpoint.load`), and the run
    writes the frames after it again."""
    size = ck.meta.get("trajectory_bytes")
    path = ck.path.parent / trajectory_name(case.output.trajectory_format)
    if size is None or not path.is_file() or path.stat().st_size < size:
        return
    start = b"ITEM: TIME\n" if case.output.trajectory_format == "lammps" else f"{ck.state.n}\n".encode()
    try:
        with open(path, "rb") as fh:
            fh.seek(max(size - 1, 0))
            around = fh.read(1 + len(start))
    except OSError as exc:
        raise os_error(path, exc) from None
    before, after = (around[:1], around[1:]) if size else (b"\n", around[:len(start)])
    if before != b"\n" or (after and after != start[:len(after)]):
        raise ckpt.CheckpointError(f"{ck.path}: its trajectory_bytes = {size} do not fall at the end of a frame "
                                   f"of {path}")
    crc = ck.meta.get("trajectory_crc32")
    got = file_crc32(path, size) if crc is not None else None
    if got is not None and got != crc:
        raise ckpt.CheckpointError(
            f"{ck.path}: the first {size} bytes of {path} are not the frames the run had written when it "
            f"checkpointed (CRC-32 {got:08x}, the checkpoint's {crc:08x}): changed or damaged "
            "since; restore them, or move the file aside to resume without the frames before the checkpoint")


def _remove(path: Path) -> None:
    try:
        path.unlink(missing_ok=True)
    except OSError as exc:
        raise os_error(path, exc) from None


def _finished_summary(out: Path, n_total: int) -> dict | None:
    """The summary of a finished run in ``out`` (None if there is none, or it is not of a finished run)."""
    try:
        summary = json.loads((out / "summary.json").read_text())
        done = summary["run"]["steps"] == n_total and not summary["run"]["stopped_early"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return summary if done else None


def _short(value) -> str:
    """``value`` for a one-line message: its repr, or an array's shape and dtype."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def given_state(state) -> State | None:
    """A given initial ``state`` checked afresh: a :class:`State` whose fields were set after it was made
    (``state.v = ...``) is rebuilt, so that every array has the dtype (float64) and shape the engine takes
    or is refused by name, before any kernel reads it. The caller's arrays are never written to."""
    if state is None:
        return None
    if not isinstance(state, State):
        raise ParameterError(f"state = {_short(state)} ({type(state).__name__}) must be a sskt.dem.State, e.g. "
                             "State(x=..., v=..., radius=..., mass=..., box=...) or the state of an earlier Result")
    return dataclasses.replace(state)


def run(case: Case | str | Path | None, *, state: State | None = None, out: str | Path | None = None,
        progress: bool = True, resume: str | Path | None = None, backend: str = "builtin",
        threads: int | None = None, stop_after_steps: int | None = None,
        backend_options: dict | None = None, confirm: bool = False) -> Result:
    """Run a DEM case and return its :class:`Result`.

    Parameters
    ----------
    case : Case or path to a TOML case file (None with ``resume``)
    state : State, optional
        Initial state (default :func:`sskt.dem.run.init.initial_state`). The run starts at the state's
        step and time t_0 (``Result.state`` of an earlier run continues it) and makes the case's
        ``n_steps`` steps from there, ``[run] duration`` (or ``strain``) long; its averaging window is
        t > t_0 + :attr:`Case.window_after <sskt.dem.run.case.Case.window_after>`. The same on both backends.
    out : folder, optional
        Write the output files there (none if omitted); the folder is locked while the run writes.
    progress : bool
        Show a progress bar (simulated time, ETA, particle-steps/s).
    resume : folder, optional
        Continue the run whose checkpoint is in this folder (its case.resolved.toml is used; a
        ``case`` given too must be the same case; output goes to ``out`` or, by default, the same
        folder). A finished run is left as it is (``Result.already_finished``).
    backend : "builtin" or "lammps"
    threads : int, optional
        Numba threads (default ``[neighbor] threads``, 0 = all); an integer >= 0. More than Numba has
        (``numba.config.NUMBA_NUM_THREADS``) runs on those it has, with a warning.
    stop_after_steps : int, optional
        Stop at the first sampling step at or after this step (simulates an interruption).
    backend_options : dict, optional
        Passed to the backend: for "lammps", ``np`` (MPI ranks), ``track_contacts``, ``via``
        (see :func:`sskt.dem.lammps.run`).
    confirm : bool
        The run is meant even though it is longer than :data:`sskt.dem.run.limits.STEP_LIMIT` steps
        (``--yes`` on the command line); without it such a run is refused before it starts.
    """
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 0):
        raise ParameterError(f"threads = {threads!r} (--threads): must be an integer >= 0 (0: all available)")
    if resume is not None:
        resume = Path(resume)
        if (resume / "in.lammps").is_file() and not (resume / ckpt.CURRENT).is_file():
            raise ParameterError(f"resume {resume}: that folder holds a LAMMPS run, and LAMMPS runs cannot be resumed "
                                 "(they write no checkpoint): run the case again")
        recorded = load_case(resume / "case.resolved.toml")
        if case is not None:
            given = case if isinstance(case, Case) else load_case(case)
            diff = ckpt.case_difference(given, recorded)
            if diff:
                more = f" and {len(diff) - 4} more" if len(diff) > 4 else ""
                raise ParameterError(f"resume {resume}: the case given is not the case of that run: "
                                     f"{'; '.join(diff[:4])}{more}")
        case = recorded
    elif isinstance(case, Case):
        check_case(case)
    elif isinstance(case, (str, os.PathLike)):
        case = load_case(case)
    else:
        raise ParameterError(f"case = {_short(case)} ({type(case).__name__}) must be a Case (sskt.dem.load_case, "
                             "sskt.dem.case_from_dict) or the path of a TOML case file")
    if stop_after_steps is not None and (isinstance(stop_after_steps, bool)
                                         or not isinstance(stop_after_steps, (int, np.integer)) or stop_after_steps < 0):
        raise ParameterError(f"stop_after_steps = {stop_after_steps!r}: must be a whole number of steps >= 0")
    state = given_state(state)
    packing = packing_grid_bytes(case.system.n_particles, case.system.phi) if state is None and resume is None else 0
    check_run(case, confirm=confirm, state=state, backend=backend, packing_bytes=packing)  # length, memory, a state
    if backend not in ("builtin", "lammps"):
        raise ValueError(f"backend = {backend!r} is not known: use 'builtin' or 'lammps'")
    if backend == "lammps" and resume is not None:
        raise ParameterError("the LAMMPS backend cannot resume a run (LAMMPS runs restart from the case)")
    if backend == "lammps" and threads is not None:
        raise ParameterError(f"threads = {threads} (--threads) sets the built-in engine's Numba threads: a LAMMPS "
                             "run uses MPI ranks instead (--np)")
    if backend == "lammps":  # refused before the folder is made
        from ..lammps.run import preflight

        preflight(case, state, **{k: v for k, v in (backend_options or {}).items()
                                  if k in ("np", "track_contacts", "via")})
    folder = Path(out) if out is not None else resume
    if backend == "lammps" and folder is None:  # no files, as the built-in engine's run without out
        from .. import lammps

        return lammps.run(case, state=state, out=None, progress=progress, **(backend_options or {}))
    if folder is None:
        return _run(case, state, None, None, threads, progress, stop_after_steps)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise os_error(folder, exc) from None
    with FolderLock(folder):
        if backend == "lammps":
            from .. import lammps  # owned by the LAMMPS backend

            return lammps.run(case, state=state, out=folder, progress=progress, **(backend_options or {}))
        return _run(case, state, folder, resume, threads, progress, stop_after_steps)


def _run(case: Case, state: State | None, out: Path | None, resume: Path | None, threads: int | None,
         progress: bool, stop_after_steps: int | None) -> Result:
    """The built-in engine's run (``out`` locked by the caller)."""
    ext = extended(case)
    adds = ShearAdditions(case) if ext else PeriodicAdditions(case)
    columns = columns_for(ext)
    dt = case.dt
    S = case.sample_every_steps
    C = 0
    if case.output.checkpoint_every > 0:
        C = max(1, int(math.ceil(round(case.output.checkpoint_every / dt) / S))) * S
    Tr = case.trajectory_every_steps
    case_hash = ckpt.identity_hash(case)
    case_identity = ckpt.identity(case)

    ck = None
    # resumed into another folder than the run's own: nothing of what that folder holds is the run's
    elsewhere = resume is not None and out is not None and Path(out).resolve() != Path(resume).resolve()
    # the run makes the case's n_steps steps from where it starts: step 0 at t = 0, or a given state's
    # step and time (kept in the checkpoints, so that a resume ends where the run would have)
    start_step, start_t = (0, 0.0) if state is None else (int(state.step), float(state.t))
    given = state is not None  # a given state has its own N, φ and T_k, not the case's [system] and [initial]
    if resume is not None:
        ck = ckpt.load(resume, case_hash, check=_check_run_data(case, columns, tuple(adds.save())),
                       expect_case=case_identity)
        start_step, start_t = int(ck.meta.get("start_step", 0)), float(ck.meta.get("start_t", 0.0))
        given = bool(ck.meta.get("given_state", False))
        if given:  # its particles are not the case's: the memory check before the run was of the case's
            check_memory(case, ck.state, what="the checkpoint's state")
    n_total = start_step + case.n_steps
    if resume is not None:
        done = _finished_summary(out, n_total) if ck.step >= n_total and out is not None and not elsewhere else None
        if done is not None:
            series = Series(columns, {c: ck.arrays["col_" + c] for c in columns})
            edges = duration_edges()
            return Result(series=series, summary=done, state=ck.state, case=case,
                          histogram={"counts": ck.arrays["dur_hist"], "edges_over_tc": edges},
                          log=[f"the run in {out} is finished ({ck.step} steps): nothing to resume"],
                          already_finished=True)
    asked = threads if threads is not None else case.neighbor.threads
    nthreads = set_threads(asked)
    files: list[AppendFile] = []
    if elsewhere and (Path(resume) / "run.log").is_file():  # the run's log goes on in the new folder
        write_atomic(Path(out) / "run.log", _head(Path(resume) / "run.log", (Path(resume) / "run.log").stat().st_size),
                     label="run.log.copied")
    log = _Log(out, fresh=resume is None or (elsewhere and not (Path(resume) / "run.log").is_file()))
    try:
        if asked > nthreads:
            name = (f"[neighbor] threads = {asked}" if threads is None or threads == case.neighbor.threads
                    else f"threads = {asked} (--threads)")
            msg = f"{name} asked, {nthreads} available to Numba: running on {nthreads}"
            warnings.warn(msg, stacklevel=3)
            log("WARNING " + msg)
        if out is not None:
            ckpt.remove_temporary(out)
            # what a finished run leaves is stale now (summary.json is written again, last)
            stale = (["summary.json", "contact_durations.csv", *adds.files_names()]
                     + ([] if ck is not None and not elsewhere else [ckpt.CURRENT, ckpt.PREVIOUS]))
            for name in stale:
                _remove(out / name)
            toml = case.to_toml()
            path = out / "case.resolved.toml"
            if not path.is_file() or path.read_text() != toml:
                write_atomic(path, toml)
        if ck is not None:
            for w in ck.warnings:
                warnings.warn(w, stacklevel=3)
                log("WARNING " + w)
            if out is not None and not elsewhere and ck.path.name == ckpt.PREVIOUS:
                # the refused checkpoint.npz goes: the next checkpoint would keep it as the previous one in place
                # of the good one resumed from, and between its two renames the folder would hold no good one
                _remove(out / ckpt.CURRENT)
            state = ck.state
            series = Series(columns, {c: ck.arrays["col_" + c] for c in columns})
            events = list(ck.arrays["events"])
            last_sample = int(ck.arrays["last_sample"])
            adds.restore(ck.arrays)
            log(f"resumed from {ck.path} at step {state.step}")
        else:
            series = Series(columns)
            events = []
            if state is None:
                t0 = time.perf_counter()
                state = initial_state(case)
                note = adds.prepare(state)
                log(f"initial state: N = {state.n}, phi = {state.phi:.4f}, packing {time.perf_counter() - t0:.2f} s"
                    + note)
            last_sample = state.step
            if given:
                log(f"given state: N = {state.n}, phi = {state.phi:.6g} (the case's [system] n_particles and phi "
                    "and [initial] T_k do not describe this run)")
        phi = state.phi if given else None
        series_file = traj_file = None
        if out is not None:
            series_file = _open_series(out, series, ck, elsewhere)
            files.append(series_file)
            if Tr:
                traj_file = _open_trajectory(out, case, ck, log, Path(resume) if elsewhere else None)
                files.append(traj_file)
        log(f"sskt DEM builtin{adds.describe()}: N = {state.n}, dt = {dt:.6g} s (t_c/{case.run.dt_per_contact:g}), "
            f"{case.n_steps} steps" + (f" from step {start_step} (t = {start_t:.6g} s)" if start_step else "")
            + f", sample every {S}, threads = {nthreads}, "
            f"python {platform.python_version()}, numba {numba.__version__}")
        if case.contact.clip_attractive:
            e_clip, dur = clipped_binary_collision(case.material.e)
            log(f"note: [contact] clip_attractive: a binary contact restitutes {e_clip:.4g} (not e = "
                f"{case.material.e:.4g}) and lasts {dur:.4g} t_c")

        t_build = time.perf_counter()
        # the time of step 0 as the run being continued has it (from its start, not the state's rounded t)
        stp = Stepper(case, state, log, t0=start_t - start_step * dt if ck is not None else None)
        if ck is not None:
            stp.restore(ck.arrays)
        log(f"engine ready in {time.perf_counter() - t_build:.2f} s (list capacity {stp.facts()['capacity']})")
        n = stp.n

        def sample() -> None:
            nonlocal last_sample
            row = stp.measure()
            ev = stp.take_events()
            row["t"] = stp.t
            interval = (stp.step - last_sample) * dt
            if interval > 0:
                row["collision_rate"] = ev[0] / (n * interval)
                row["binary_fraction"] = ev[2] / ev[1] if ev[1] else math.nan
                row["mean_contact_duration"] = ev[3] / ev[1] * dt if ev[1] else math.nan
            adds.sample(row, stp, interval)
            series.append(row)
            events.append(ev)
            last_sample = stp.step
            if series_file is not None:
                series_file.write(series.row_text(len(series) - 1))

        def dump() -> None:
            traj_file.write(frame_text(stp, case.output.trajectory_format))

        def checkpoint() -> None:
            stp.settle()  # a rebuilt list is reproducible from the saved state alone
            if traj_file is not None:  # the series needs no fsync: a resume rebuilds what it lacks
                traj_file.sync()
            arrays = {"events": np.array(events).reshape(-1, 5), "last_sample": np.int64(last_sample),
                      **stp.save(), **adds.save(), **{"col_" + c: series[c] for c in columns}}
            meta = {"case_hash": case_hash, "case": case_identity, "start_step": start_step, "start_t": start_t,
                    "given_state": given,
                    "n_samples": len(series), "series_bytes": series_file.size,
                    "trajectory_bytes": traj_file.size if traj_file is not None else None,
                    "trajectory_crc32": traj_file.crc if traj_file is not None else None}
            ckpt.save(out, stp.state(), arrays, meta)

        if ck is None:
            sample()
            if traj_file is not None:
                dump()

        _, wall, pps, stopped = drive(
            stp, n_total, S, Tr=Tr, C=C, sample=sample, dump=dump if traj_file is not None else None,
            checkpoint=checkpoint if out is not None else None, log=log, progress=progress,
            stop_after_steps=stop_after_steps, postfix=lambda: adds.postfix(stp), origin=start_step)
        if out is not None and not stopped and (ck is None or stp.step > ck.step):
            checkpoint()  # the final state (before the summary, which counts its list build)

        summary = summarize(case, series, np.array(events).reshape(-1, 5), t_from=adds.t_from(start_t),
                            n_particles=n, phi=phi, T_k0=float(series["T_k"][0]) if given and len(series) else None)
        adds.summarize(summary, stp, series, log, t_start=start_t)
        facts = stp.facts()
        summary["run"] = {"n_particles": n, "phi": case.system.phi if phi is None else phi, "start_step": start_step,
                          "start_t": start_t, "steps": stp.step, "wall_s": wall, "particle_steps_per_s": pps,
                          "threads": nthreads, "list_builds": facts["list_builds"],
                          "list_prunes": facts["list_prunes"], "overflows": facts["overflows"],
                          "stopped_early": stopped, "backend": "builtin", "kernel": adds.kernel}
        finish_summary(summary, case, columns)
        counts, edges = stp.duration_histogram()
        if out is not None:
            for name, text in adds.files(summary).items():
                write_atomic(out / name, text)
            if case.output.contact_histogram:
                lines = ["duration_over_tc_low,duration_over_tc_high,count"]
                lines += [f"{float(a)!r},{float(b)!r},{int(c)}" for a, b, c in zip(edges[:-1], edges[1:], counts)]
                write_atomic(out / "contact_durations.csv", "\n".join(lines) + "\n")
            write_json(out / "summary.json", summary)  # last: the run's files are complete
    finally:
        for f in files:
            f.close()
        log.close()
    return Result(series=series, summary=summary, state=stp.state(), case=case,
                  histogram={"counts": counts, "edges_over_tc": edges}, log=log.lines)
