"""Running a case on LAMMPS and collecting sskt's series and summary.

Two ways to run the same deck:

* in process, through the LAMMPS Python module (one rank): the default when the module loads. Only
  this way can contact events be tracked (``track_contacts``): after every step the list of pairs
  in contact (``compute property/local patom1 patom2 cutoff radius``) is compared with the previous
  one, which gives contact starts (``collision_rate``), ends, durations (``mean_contact_duration``)
  and whether a partner touched a third particle during the contact (``binary_fraction``), with the
  built-in engine's definitions. It costs a rebuilt pair list every step (about 2–4× the run time),
  so it is off by default; without it those three columns are absent from the series.
* the ``lmp`` executable, under ``mpirun -np N`` when N > 1 (also what a cluster run uses:
  ``mpirun -np N lmp -in in.lammps`` in the output folder).

Outputs in the run folder: ``data.lammps``, ``in.lammps``, ``log.lammps``, the raw
``lammps_series.txt``, and sskt's ``series.csv``, ``case.toml`` (resolved) and ``summary.json``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import subprocess
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy
import numpy as np

from ..._atomic import atomic_open, write_atomic
from ..._validate import ParameterError, RunError
from ..run.case import Case
from . import deck as _deck
from ..run.columns import units_line
from . import parse as _parse
from .env import find_lammps, load_module, subprocess_env

__all__ = ["LammpsRun", "check_available", "collect", "prepare", "run", "run_case", "window_start",
           "write_series_csv", "summarize"]


@dataclass
class LammpsRun:
    """What a LAMMPS run produced: the series (column → array, SI), its summary and its folder."""

    series: dict[str, np.ndarray]
    summary: dict
    folder: Path
    wall_s: float = 0.0
    loop_s: float | None = None
    events: np.ndarray | None = None  # per-sample [begun, ended, ended binary, Σ dur, Σ binary dur] (steps)
    facts: dict = field(default_factory=dict)


def available_cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def check_available(np_ranks: int = 1, *, workers: int = 1, what: str = "--np"):
    """The LAMMPS found (:func:`sskt.dem.lammps.env.find_lammps`) if it can run ``np_ranks`` ranks
    (``workers`` such runs at once) on the CPUs available; raises ParameterError otherwise."""
    cpus = available_cpus()
    if np_ranks * workers > cpus:
        runs = f" × {workers} workers" if workers > 1 else ""
        raise ParameterError(f"{what} = {np_ranks}{runs} needs {np_ranks * workers} CPUs but {cpus} are available: "
                             f"use at most {cpus // workers if workers > 1 else cpus} rank(s)"
                             + (" per worker, or fewer workers" if workers > 1 else ""))
    info = find_lammps()
    ok, why = info.can_run(np_ranks)
    if not ok:
        if np_ranks > 1 and info.available and info.mpirun is None:
            why = "running on more than one rank needs mpirun (none found); use --np 1"
        raise ParameterError(f"the LAMMPS backend is not available for {what} = {np_ranks}: {why}")
    return info


def preflight(case: Case, state=None, *, np: int = 1, track_contacts: bool = False, via: str = "auto"):
    """Every refusal of a LAMMPS run that needs no file: LAMMPS available for ``np`` ranks on the CPUs
    there are, contact tracking on one rank through the module, the trajectory format, the number of steps, a
    given state of at most :data:`sskt.dem.lammps.deck.MAX_RADII` distinct radii. Raises ParameterError; returns the LAMMPS found."""
    info = check_available(np)
    if via == "auto":
        via = "module" if (np == 1 and info.module) else "executable"
    if track_contacts and (via != "module" or np != 1):
        raise ParameterError("--track-contacts (track_contacts) needs a one-rank run (--np 1) through the LAMMPS "
                             "Python module")
    _deck.check_case(case)
    if state is not None:
        _deck.check_state(case, state)
    return info


def window_start(case: Case, t0: float = 0.0) -> float:
    """Start of the averaging window [s] of a run that starts at ``t0`` [s]: the built-in engine's rule,
    t0 + ``[run] average_after`` or, under shear, t0 + max(average_after, ``[flow] steady_after_strain``/γ̇)
    (:attr:`Case.window_after <sskt.dem.run.case.Case.window_after>`)."""
    return t0 + case.window_after


def _log_tail(folder: Path, extra: str = "", lines: int = 15) -> str:
    log = (folder / "log.lammps").read_text(errors="replace") if (folder / "log.lammps").exists() else ""
    return "\n".join((log or extra).strip().splitlines()[-lines:])


@contextlib.contextmanager
def _cwd(path: Path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def _default_state(case: Case):
    """The built-in engine's initial state: packing + Maxwellian (+ u_x = γ̇ (y − L_y/2) under shear)."""
    from ..run.init import initial_state  # the built-in engine's initialiser

    state = initial_state(case)
    if case.flow.kind == "shear":
        state.v[:, 0] += case.flow.shear_rate * (state.x[:, 1] - 0.5 * state.box[1])
    return state


class _ContactTracker:
    """Contact starts, ends, durations and binary flags from successive pair lists (IDs 1..N)."""

    def __init__(self, n: int, dt: float):
        self.n, self.dt = n, dt
        self.active = np.empty(0, dtype=np.int64)
        self.start = np.empty(0, dtype=np.int64)
        self.multi = np.empty(0, dtype=bool)
        self.began = 0
        self.durations: list[np.ndarray] = []
        self.binary: list[np.ndarray] = []
        self.all_durations: list[np.ndarray] = []
        self.all_binary: list[np.ndarray] = []

    def update(self, pairs: np.ndarray, step: int) -> None:
        n1 = self.n + 1
        if len(pairs):
            i = np.minimum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
            j = np.maximum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
            keys, first = np.unique(i * n1 + j, return_index=True)
            i, j = i[first], j[first]
            deg = np.bincount(np.concatenate([i, j]), minlength=n1)
            multi = (deg[i] > 1) | (deg[j] > 1)
        else:
            keys = np.empty(0, dtype=np.int64)
            multi = np.empty(0, dtype=bool)
        pos = np.searchsorted(self.active, keys)
        found = np.zeros(len(keys), dtype=bool)
        ok = pos < len(self.active)
        found[ok] = self.active[pos[ok]] == keys[ok]
        still = np.zeros(len(self.active), dtype=bool)
        still[pos[found]] = True
        ended = ~still
        if ended.any():
            d = (step - self.start[ended]).astype(float)  # steps in contact (unbiased over contact phases)
            b = ~self.multi[ended]
            self.durations.append(d)
            self.binary.append(b)
        new_start = np.full(len(keys), step, dtype=np.int64)
        new_multi = multi.copy()
        new_start[found] = self.start[pos[found]]
        new_multi[found] |= self.multi[pos[found]]
        self.began += int((~found).sum())
        self.active, self.start, self.multi = keys, new_start, new_multi

    def flush(self) -> tuple[int, np.ndarray, np.ndarray]:
        """Contacts begun, and durations [steps]/binary flags of contacts ended, since the last flush."""
        began = self.began
        d = np.concatenate(self.durations) if self.durations else np.empty(0)
        b = np.concatenate(self.binary) if self.binary else np.empty(0, dtype=bool)
        self.all_durations.append(d)
        self.all_binary.append(b)
        self.began, self.durations, self.binary = 0, [], []
        return began, d, b


def _asarray(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _run_module(deck_text: str, folder: Path, n_steps: int, every: int, n: int, dt: float,
                track: bool, progress: bool) -> tuple[float, dict[str, list]]:
    lammps = load_module()
    lines = deck_text.rstrip().split("\n")
    at = min(i for i, line in enumerate(lines) if line.startswith("run "))  # the run (a "run 0" may follow)
    setup, post = "\n".join(lines[:at]), "\n".join(lines[at + 1 :])
    events: dict[str, list] = {"collision_rate": [], "binary_fraction": [], "mean_contact_duration": [], "rows": []}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, unit="step", desc="lammps", dynamic_ncols=True)
    with _cwd(folder):
        lmp = lammps.lammps(cmdargs=["-log", "log.lammps", "-screen", "none", "-nocite"])
        try:
            _lammps_commands(lmp.commands_string, setup, folder)
            # the run goes in pieces (per step when contacts are tracked, else for the progress bar) with
            # "pre no", which does not set fix deform up again: each piece must name the whole run's first
            # and last step, or the box tilt would restart from its value at the first piece in each
            s0 = int(lmp.extract_global("ntimestep"))
            span = f" start {s0} stop {s0 + n_steps}"
            t0 = time.perf_counter()
            if track:
                lmp.command("compute sskt_pairs all property/local patom1 patom2 cutoff radius")
                from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

                tracker = _ContactTracker(n, dt)

                def pairs():
                    a = lmp.numpy.extract_compute("sskt_pairs", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
                    return np.empty((0, 2)) if a is None else np.asarray(a).reshape(-1, 2)

                lmp.command("run 0 post no" + span)
                tracker.update(pairs(), 0)
                tracker.flush()  # contacts present at t = 0 did not begin in any interval
                for step in range(1, n_steps + 1):
                    lmp.command("run 1 pre no post no" + span)
                    tracker.update(pairs(), step)
                    if step % every == 0 or step == n_steps:
                        began, dur, binary = tracker.flush()
                        span_steps = step - every * ((step - 1) // every)
                        events["collision_rate"].append(began / (n * span_steps * dt))
                        events["binary_fraction"].append(binary.mean() if len(binary) else math.nan)
                        events["mean_contact_duration"].append(dur.mean() * dt if len(dur) else math.nan)
                        # the built-in engine's event row: begun, ended, ended binary, Σ durations, Σ binary durations [steps]
                        events["rows"].append([began, len(dur), int(binary.sum()), dur.sum(), dur[binary].sum()])
                    if bar is not None:
                        bar.update(1)
            else:
                done = 0
                chunk = max(every, n_steps // 100) if progress else n_steps
                while done < n_steps:
                    m = min(chunk, n_steps - done)
                    lmp.command(f"run {m}" + (" pre no" if done else "") + (" post no" if done + m < n_steps else "") + span)
                    done += m
                    if bar is not None:
                        bar.update(m)
            wall = time.perf_counter() - t0
            if post.strip():
                _lammps_commands(lmp.commands_string, post, folder)
        finally:
            lmp.close()
            if bar is not None:
                bar.close()
    return wall, events


def _lammps_commands(run_commands, text: str, folder: Path) -> None:
    """Run deck lines through the LAMMPS module; a LAMMPS error becomes a RunError with the log's tail."""
    try:
        run_commands(text)
    except Exception as exc:  # the module raises its own exception class (or plain Exception)
        raise RunError(f"LAMMPS failed in {folder}: {' '.join(str(exc).split())}; log.lammps ends:\n"
                       f"{_log_tail(folder)}") from None


def _run_executable(folder: Path, np_ranks: int, timeout: float | None = None) -> float:
    info = find_lammps()
    if info.executable is None:
        raise ParameterError(f"the LAMMPS backend is not available: no LAMMPS executable: {info.executable_reason}")
    cmd = [info.executable, "-in", _deck.DECK_FILE, "-log", "log.lammps", "-screen", "none", "-nocite"]
    if np_ranks > 1:
        if info.mpirun is None:
            raise ParameterError(f"--np = {np_ranks}: running on more than one rank needs mpirun (none found); "
                                 "use --np 1")
        cmd = [info.mpirun, "-np", str(np_ranks)] + cmd
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=folder, env=subprocess_env(), capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RunError(f"LAMMPS failed in {folder} (exit {proc.returncode}); log.lammps ends:\n"
                       f"{_log_tail(folder, proc.stdout + proc.stderr)}")
    return wall


def _shear_args(case: Case) -> dict:
    """What :func:`sskt.dem.lammps.parse.series_from_lammps` needs for the shear columns."""
    from ..run.stepper import extended

    rate = float(case.flow.shear_rate or 0.0) if case.flow.kind == "shear" else 0.0
    return {"rho": case.material.rho, "shear_rate": rate, "extended": bool(extended(case))}


def _size_args(case: Case, state) -> dict:
    """What :func:`sskt.dem.lammps.parse.series_from_lammps` needs for a deck of spheres other than the
    case's (their distinct radii and Σ I = Σ (2/5) m r²); nothing for the case's identical spheres.
    ``state``: the run's initial state (``x``, ``radius``, ``mass``)."""
    species = _deck.radius_species(case, state)
    if species is None:
        return {}
    radius, mass = _deck._radius_mass(state)
    return {"radii": species, "inertia_total": float(numpy.sum(0.4 * mass * radius**2))}


def _read_series(folder: Path) -> np.ndarray:
    """The deck's ave/time rows, with the last step's sample where it was written separately."""
    raw = _parse.read_ave_time(folder / _deck.SERIES_FILE)
    last = folder / _deck.FINAL_SERIES_FILE
    if last.exists():
        extra = _parse.read_ave_time(last)
        if len(extra) and (not len(raw) or extra[-1, 0] > raw[-1, 0]):
            raw = np.vstack([raw, extra[-1:]]) if len(raw) else extra[-1:]
    return raw


def write_series_csv(path: str | Path, series: dict[str, np.ndarray]) -> Path:
    """Write the series as CSV: the contract's columns first, in order, then any extra ones."""
    names = [c for c in _parse.CONTRACT_ORDER if c in series] + [
        c for c in series if c not in _parse.CONTRACT_ORDER and c != "step"
    ]
    data = np.column_stack([np.asarray(series[c], dtype=float) for c in names])
    with atomic_open(path, "wb") as fh:
        np.savetxt(fh, data, delimiter=",", header=",".join(names) + "\n" + units_line(names), comments="",
                   fmt="%.10g")
    return Path(path)


def summarize(series: dict[str, np.ndarray], case: Case, *, extra: dict | None = None, t0: float = 0.0) -> dict:
    """Means (and standard errors from 10 blocks) of every column over the averaging window of a run
    that starts at ``t0`` [s]."""
    t = series["t"]
    sel = t >= window_start(case, t0)
    out: dict = {"backend": "lammps", "n_samples": int(sel.sum()),
                 "window": [float(t[sel][0]) if sel.any() else None, float(t[-1]) if len(t) else None]}
    for name, col in series.items():
        if name in ("t", "step"):
            continue
        x = np.asarray(col, dtype=float)[sel]
        x = x[np.isfinite(x)]
        if len(x) == 0:
            continue
        out[f"{name}_mean"] = float(x.mean())
        nb = min(10, len(x))
        if nb >= 2:
            blocks = np.array([b.mean() for b in np.array_split(x, nb)])
            out[f"{name}_sem"] = float(blocks.std(ddof=1) / math.sqrt(nb))
    if extra:
        out.update(extra)
    return out


def run_case(case: Case, state=None, *, out: str | Path | None = None, np: int = 1, progress: bool = False,
             track_contacts: bool = False, via: str = "auto", timeout: float | None = None,
             write: bool = True, given: bool | None = None) -> LammpsRun:
    """Run ``case`` on LAMMPS from ``state`` (default: the built-in initialiser's) and parse its output.

    :func:`run` is the entry point with the built-in engine's result and files.

    Parameters
    ----------
    case : resolved case
    state : initial state (``x, v, radius, mass, box``, optionally ``t``, ``step``, ``omega``)
    out : run folder (default ``case.output.folder``)
    np : MPI ranks (> 1 runs ``mpirun -np N lmp``)
    progress : show a progress bar (Python-module runs)
    track_contacts : also measure collision_rate, binary_fraction, mean_contact_duration (module, 1 rank)
    via : "module", "executable" or "auto" (module when np == 1 and it loads)
    write : write sskt's series.csv, summary.json (this module's format) and case.toml
    given : whether ``state`` was given to the run (default: whether it is not None); recorded in the data file
    """
    info = preflight(case, state, np=np, track_contacts=track_contacts, via=via)
    given = state is not None if given is None else bool(given)
    if via == "auto":
        via = "module" if (np == 1 and info.module) else "executable"
    if state is None:
        state = _default_state(case)
    folder = Path(out if out is not None else case.output.folder)
    folder.mkdir(parents=True, exist_ok=True)
    n_steps, every = case.n_steps, case.sample_every_steps
    version = info.module_version if via == "module" else info.executable_version
    deck_path = _deck.write_deck(folder, case, state, n_steps=n_steps, sample_every_steps=every,
                                 lammps_version=version, given=given)
    if write:
        write_atomic(folder / "case.toml", case.to_toml())
    series_file = folder / _deck.SERIES_FILE
    for stale in (series_file, folder / _deck.FINAL_SERIES_FILE, folder / _deck.FINAL_DATA_FILE):
        stale.unlink(missing_ok=True)
    n = len(_asarray(state.x))
    events: dict[str, list] = {}
    if via == "module":
        wall, events = _run_module(deck_path.read_text(), folder, n_steps, every, n, case.dt, track_contacts, progress)
    else:
        wall = _run_executable(folder, np, timeout=timeout)
    log = (folder / "log.lammps").read_text() if (folder / "log.lammps").exists() else ""
    loops = _parse.loop_time(log)
    raw = _read_series(folder)
    mass = _asarray(numpy.broadcast_to(_asarray(state.mass), (n,)))
    box = _asarray(getattr(state, "box", numpy.full(3, case.box_length)))
    t0 = _deck.start_of(state)[0]
    series = _parse.series_from_lammps(
        raw, dt=case.dt, t0=t0, step0=0, volume=float(numpy.prod(box)),
        total_mass=float(mass.sum()), n_particles=n, d=case.material.d, k=case.k, **_shear_args(case),
        **_size_args(case, state),
    )
    rows = numpy.zeros((len(series["t"]), 5))
    if events.get("collision_rate"):
        # the ave/time file also has the step-0 row; events start with the first interval
        m = len(series["t"])
        for name in _parse.EVENT_COLUMNS:
            vals = events[name]
            col = numpy.full(m, numpy.nan)
            col[m - len(vals):] = vals
            series[name] = col
        rows[m - len(events["rows"]):] = events["rows"]
    loop_s = sum(x[0] for x in loops) if loops else None
    facts = {"np": np, "via": via, "wall_s": wall, "loop_s": loop_s, "n_steps": n_steps, "n_particles": n,
             # the log's banner ("22 Jul 2025 - Update 4"), as collect reads it, where the log has one
             "lammps_version": _parse.log_version(log) or info.version or version,
             "contact_events": bool(track_contacts),
             "pps": n * n_steps / loop_s if loop_s else None}
    summary = summarize(series, case, extra=facts, t0=t0)
    if write:
        write_series_csv(folder / "series.csv", series)
        write_atomic(folder / "summary.json", json.dumps(summary, indent=2) + "\n")
    return LammpsRun(series=series, summary=summary, folder=folder, wall_s=wall, loop_s=loop_s,
                     events=rows, facts=facts)




def _springs_left_behind(case: Case, state) -> list[str]:
    """A note when a frictional ``state`` has tangential springs in its contacts, which a LAMMPS data
    file cannot carry (the run starts them at zero)."""
    hist = getattr(state, "contacts_hist", None)
    if case.material.mu <= 0 or hist is None or numpy.ndim(hist) != 2 or numpy.shape(hist)[1] <= 2:
        return []
    live = int(numpy.count_nonzero(numpy.any(numpy.asarray(hist)[:, 2:] != 0.0, axis=1)))
    if not live:
        return []
    return [f"note: the given state has {live} contacts with a tangential spring; LAMMPS starts them without it "
            "(a data file cannot carry the spring history), so their first tangential forces start at zero"]


def _result(case: Case, folder: Path, r: LammpsRun, *, t0: float, step0: int, track_contacts: bool,
            write: bool, notes=(), given=None):
    """The built-in engine's Result (and files) from a parsed LAMMPS run."""
    from ..engine.state import State
    from ..run.common import Result, finish_summary
    from ..run.common import summarize as builtin_summarize
    from ..run.columns import SHEAR_COLUMNS
    from ..run.io import EXTRA_COLUMNS, SERIES_COLUMNS, Series, write_json

    cols = [c for c in SERIES_COLUMNS + EXTRA_COLUMNS + SHEAR_COLUMNS if c in r.series]
    series = Series(cols, {c: r.series[c] for c in cols})
    t_from = window_start(case, t0)
    # a given state (``given``) has its own φ and T_k at the start; its N is the run's in any case
    phi = case.system.phi
    if given is not None:
        phi = _deck.state_phi(case, given)
    summary = builtin_summarize(case, series, r.events, t_from=t_from, n_particles=int(r.facts["n_particles"]),
                                phi=phi,
                                T_k0=float(series["T_k"][0]) if given is not None and len(series) else None)
    if not track_contacts:
        summary["events"] = {k: None for k in summary["events"]}
        summary["events"]["note"] = "LAMMPS run without track_contacts: contact events not measured"
    if "strain" in cols:  # the built-in engine's shear block, less what LAMMPS does not measure
        from ...theory.scales import reduced_stiffness

        mat = case.material_obj()
        rate = _shear_args(case)["shear_rate"]
        t_end = t0 + case.n_steps * case.dt
        mean_dur = summary["events"].get("mean_contact_duration")
        summary["shear"] = {
            "shear_rate": rate, "strain": rate * t_end, "steady_after_strain": rate * (t_from - t0), "mu": mat.mu,
            "k_star": reduced_stiffness(mat.k, mat.rho, mat.d, rate) if rate > 0 else math.nan,
            "tDEM_over_tc": mean_dur / mat.contact_time if mean_dur is not None else None,
            "net_crossings_up": None,
            "stress_convention": "P_ab = (sum m c_a c_b + sum_{i<j} r_a F_b)/V from LAMMPS' compute pressure "
                                 "(ke, pair); tau = -P_xy; c = v - gdot (y - L/2) x",
            "not_measured": "LAMMPS run: no velocity profile, no crossing count",
        }
    summary["run"] = {**r.facts, "phi": phi,
                      "backend": "lammps", "start_step": step0, "start_t": t0,
                      "steps": step0 + r.facts["n_steps"],
                      "particle_steps_per_s": r.facts["pps"]}
    finish_summary(summary, case, cols, backend="lammps", backend_version=r.facts["lammps_version"])
    final_state = None
    if (folder / _deck.FINAL_DATA_FILE).exists():
        final = _deck.read_data(folder / _deck.FINAL_DATA_FILE, case)
        final_state = State(x=final["x"], v=final["v"], radius=final["radius"], mass=final["mass"],
                            box=final["box"], t=t0 + case.n_steps * case.dt, step=step0 + case.n_steps,
                            ids=final["ids"])
        if case.material.mu > 0 and hasattr(final_state, "omega"):
            final_state.omega = final["omega"]
    log = [f"LAMMPS {r.facts['lammps_version']} via {r.facts['via']} on {r.facts['np']} rank(s): "
           f"{case.n_steps} steps in {r.facts['loop_s']} s loop time", *notes]
    unused = [(k, what) for k, what, on in (
        ("checkpoint_every", "no checkpoint", case.output.checkpoint_every > 0),
        ("contact_histogram", "no contact-duration histogram", case.output.contact_histogram)) if on]
    if unused:  # the same case file runs on both backends: said, not refused
        log.append(f"note: [output] {' and '.join(k for k, _ in unused)} {'are' if len(unused) > 1 else 'is'} the "
                   f"built-in engine's: this LAMMPS run wrote {' and '.join(w for _, w in unused)}")
    if write:
        series.to_csv(folder / "series.csv")
        write_json(folder / "summary.json", summary)
        write_atomic(folder / "case.resolved.toml", case.to_toml())
        write_atomic(folder / "run.log", "\n".join(log) + "\n")
    return Result(series=series, summary=summary, state=final_state, case=case, log=log)


def run(case: Case, *, state=None, out: str | Path | None = None, progress: bool = False, np: int = 1,
        track_contacts: bool = False, via: str = "auto", timeout: float | None = None):
    """``sskt.dem.run(case, backend="lammps")``: the built-in engine's :class:`~sskt.dem.run.common.Result`.

    Same series columns and summary layout as the built-in engine, except that without
    ``track_contacts`` the contact-event columns (``collision_rate``, ``binary_fraction``,
    ``mean_contact_duration``) are absent from the series and the summary's ``events`` are null:
    LAMMPS does not report contact starts and ends. Files in ``out`` (a temporary folder when
    omitted): ``series.csv``, ``summary.json``, ``case.resolved.toml``, ``run.log`` and LAMMPS' own
    ``in.lammps``, ``data.lammps``, ``log.lammps``, ``final.data``.
    """
    import tempfile

    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="sskt-lammps-")
        folder = Path(tmp.name)
    else:
        folder = Path(out)
    try:
        given = state
        if state is None:
            state = _default_state(case)
        notes = _springs_left_behind(case, state)
        for note in notes:
            warnings.warn(note, stacklevel=3)
        r = run_case(case, state, out=folder, np=np, progress=progress, track_contacts=track_contacts,
                     via=via, timeout=timeout, write=False, given=given is not None)
        t0, step0 = _deck.start_of(state)
        return _result(case, folder, r, t0=t0, step0=step0, track_contacts=track_contacts, write=out is not None,
                       notes=notes, given=given)
    finally:
        if tmp is not None:
            tmp.cleanup()


def prepare(case: Case, out: str | Path, *, state=None, np: int = 1, slurm: bool = True,
            walltime: str = "24:00:00", lammps_version: int | None = None) -> Path:
    """Write a self-contained LAMMPS run folder (deck, data file, resolved case, Slurm script).

    Run it anywhere with ``mpirun -np N lmp -in in.lammps`` (or ``sbatch run.slurm``) inside the
    folder, then ``sskt dem collect FOLDER`` (:func:`collect`) turns its output into sskt's files.
    """
    folder = Path(out)
    given = state is not None
    if state is None:
        state = _default_state(case)
    for note in _springs_left_behind(case, state):
        warnings.warn(note, stacklevel=2)
    _deck.write_deck(folder, case, state, lammps_version=lammps_version, given=given)
    write_atomic(folder / "case.resolved.toml", case.to_toml())
    if slurm:
        _deck.write_slurm(folder, np=np, walltime=walltime, job_name=folder.name)
    return folder


def collect(folder: str | Path):
    """Parse a finished LAMMPS run folder (from :func:`prepare`) into sskt's Result and files.

    A folder prepared from a given state (its data file's title line says so, or its atom count differs from
    the case's ``n_particles``) is reported with the state's own N, φ and initial T_k, as the built-in
    engine's run from that state; one prepared from the case's initial state with the case's.
    """
    from ..run.case import load_case

    folder = Path(folder)
    case = load_case(folder / "case.resolved.toml")
    if not (folder / _deck.SERIES_FILE).exists():
        raise FileNotFoundError(f"{folder}: no {_deck.SERIES_FILE}: has LAMMPS run in this folder?")
    log = (folder / "log.lammps").read_text(errors="replace") if (folder / "log.lammps").exists() else ""
    loops = _parse.loop_time(log)
    raw = _read_series(folder)
    last = int(raw[-1, 0]) if len(raw) else None
    deck_text = (folder / _deck.DECK_FILE).read_text() if (folder / _deck.DECK_FILE).exists() else ""
    # a deck written before the last step was sampled separately ends at the last multiple of the interval
    every = case.sample_every_steps
    want = case.n_steps if (_deck.FINAL_SERIES_FILE in deck_text or case.n_steps % every == 0) else \
        every * (case.n_steps // every)
    missing = [what for what, gone in (
        ("no 'Loop time' line in log.lammps", not loops),
        (f"no {_deck.FINAL_DATA_FILE}", not (folder / _deck.FINAL_DATA_FILE).exists()),
        (f"its last sample is at step {last}, not {want}", last != want)) if gone]
    if missing:
        raise RunError(f"{folder}: the LAMMPS run there is not finished ({'; '.join(missing)}): run it to its end "
                       f"(mpirun -np N lmp -in {_deck.DECK_FILE} in that folder), then collect it")
    init = _deck.read_data(folder / _deck.DATA_FILE, case)
    start = SimpleNamespace(**init)  # the run's initial state
    n = len(init["x"])
    series = _parse.series_from_lammps(raw, dt=case.dt, t0=init["t"], step0=0, volume=float(numpy.prod(init["box"])),
                                       total_mass=float(init["mass"].sum()), n_particles=n,
                                       d=case.material.d, k=case.k, **_shear_args(case),
                                       **_size_args(case, start))
    loop_s = sum(x[0] for x in loops)
    facts = {"np": _parse.log_ranks(log), "via": "collect", "wall_s": None, "loop_s": loop_s, "n_steps": case.n_steps,
             "n_particles": n, "lammps_version": _parse.log_version(log), "contact_events": False,
             "pps": n * case.n_steps / loop_s if loop_s else None}
    r = LammpsRun(series=series, summary={}, folder=folder, loop_s=loop_s,
                  events=numpy.zeros((len(series["t"]), 5)), facts=facts)
    given = start if init["given"] or n != case.system.n_particles else None
    return _result(case, folder, r, t0=init["t"], step0=init["step"], track_contacts=False, write=True, given=given)
