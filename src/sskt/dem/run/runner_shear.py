"""``sskt.dem.run`` for simple shear (Lees–Edwards) and frictional cases: series, steady statistics, profile.

:func:`sskt.dem.run` hands a case here when ``[flow] kind = "shear"`` or ``[material] mu > 0``.
The files and :class:`~sskt.dem.run.common.Result` are those of the periodic runner, with more columns
(:data:`SHEAR_COLUMNS`) and more in ``summary.json``:

* ``window``: the steady-state window, t > max(``[run] average_after``, ``[flow] steady_after_strain``/γ̇);
  ``mean`` / ``stderr``: block-averaged means and standard errors of *every* series column in it
  (:func:`sskt.dem.engine.quantity.block_average`), including T*, p*, τ*, τ/p, coordination number,
  sliding fraction, T_r and t_DEM/t_c (mean contact duration of the contacts that ended in each
  sampling interval, over t_c);
* ``shear``: shear rate, strain, the events' t_DEM/t_c over the window, and ``profile`` — the
  measured mean velocity profile u_x(y) (``velocity_profile.csv`` too) with its homogeneity test.

Shear-banding criterion (documented contract): the window mean of u_x in each of ``nbins`` slabs of
y is compared with the imposed γ̇ (y − L_y/2). The flow is flagged *not linear* when the largest
deviation exceeds both 5 % of the velocity difference across the box, 0.05 γ̇ L_y, and three
standard errors of that slab's mean; a warning is then issued and logged (``linear = false``).

Initial state (no ``state`` given): the periodic packing and Maxwellian of :func:`sskt.dem.run.init.initial_state`
plus the linear profile u_x = γ̇ (y − L_y/2); a given state is taken as lab-frame velocities.
"""

from __future__ import annotations

import datetime as _dt
import math
import platform
import time
import warnings
from pathlib import Path

import numba
import numpy as np

from ...theory.scales import reduced_stiffness
from ..engine.contact import ContactParams
from ..engine.engine import Engine, set_threads
from ..engine.friction import FrictionParams
from ..engine.lees_edwards import streaming_velocity
from ..engine.quantity import block_average
from ..engine.state import State
from .case import Case, load_case
from .common import Result, drive, dump_frame, summarize
from .trajectory import trajectory_name, truncate_trajectory
from .init import initial_state
from .io import EXTRA_COLUMNS, SERIES_COLUMNS, Series, write_json

#: Extra series columns of sheared/frictional runs (SI unless reduced; see sskt.dem.engine.quantity).
SHEAR_COLUMNS = ("strain", "T_star", "p_star", "tau_star", "tau_over_p", "P_xy_antisym", "coordination",
                 "sliding_fraction", "T_r", "E_rot", "E_el_t", "omega_z", "tDEM_over_tc",
                 "dissipation_normal", "dissipation_tangential", "dissipation_sliding")
#: Banding test thresholds: fraction of γ̇ L_y and number of standard errors.
BANDING_FRACTION = 0.05
BANDING_SIGMAS = 3.0


def profile_bins(case: Case) -> int:
    """Number of y slabs of the velocity profile: about two diameters each, between 4 and 20."""
    return int(max(4, min(20, math.floor(case.box_length / (2.0 * case.material.d)))))


def profile_test(profiles: np.ndarray, shear_rate: float, ly: float) -> dict:
    """Window-mean velocity profile and its linearity test (module docstring).

    ``profiles`` (samples, bins): slab-mean u_x [m/s] per sample (NaN for an empty slab).
    """
    nb = profiles.shape[1]
    y = (np.arange(nb) + 0.5) / nb * ly
    mean = np.full(nb, math.nan)
    se = np.full(nb, math.nan)
    for b in range(nb):
        mean[b], se[b], _ = block_average(profiles[:, b])
    imposed = streaming_velocity(y, shear_rate, np.array([ly, ly, ly]))
    dev = mean - imposed
    scale = shear_rate * ly
    ok = np.isfinite(dev)
    slope = float(np.polyfit(y[ok], mean[ok], 1)[0]) if ok.sum() >= 2 else math.nan
    limit = np.maximum(BANDING_FRACTION * scale, BANDING_SIGMAS * np.nan_to_num(se, nan=0.0))
    worst = float(np.nanmax(np.abs(dev) / scale)) if ok.any() else math.nan
    linear = bool(np.all(np.abs(dev[ok]) <= limit[ok])) if ok.any() else True
    return {
        "y_over_L": (y / ly).tolist(), "u_over_gdotL": (mean / scale).tolist(),
        "u_over_gdotL_stderr": (se / scale).tolist(), "imposed_over_gdotL": (imposed / scale).tolist(),
        "slope_over_shear_rate": slope / shear_rate if shear_rate > 0 else math.nan,
        "max_deviation_over_gdotL": worst, "linear": linear,
        "criterion": f"|u - gdot (y - L/2)| <= max({BANDING_FRACTION:g} gdot L, {BANDING_SIGMAS:g} stderr) "
                     "in every slab",
        "samples": int(profiles.shape[0]),
    }


class _Log:
    def __init__(self, out: Path | None, append: bool):
        self.out = out
        self.lines: list[str] = []
        self.fh = open(out / "run.log", "a" if append else "w") if out is not None else None

    def __call__(self, msg: str) -> None:
        self.lines.append(msg)
        if self.fh:
            self.fh.write(f"{_dt.datetime.now().isoformat(timespec='seconds')} {msg}\n")
            self.fh.flush()

    def close(self) -> None:
        if self.fh:
            self.fh.close()


def _checkpoint(out: Path, engine: Engine, series: Series, events: list, diss: list, profiles: list,
                last_sample: int) -> None:
    engine.rebuild()  # a rebuilt list is reproducible from the saved state alone
    engine.to_state().save(out / "checkpoint.npz")
    counts, _ = engine.duration_histogram()
    nb = len(profiles[0]) if profiles else 0
    np.savez(out / "checkpoint_run.tmp.npz", events=np.array(events).reshape(-1, 5), dur_hist=counts,
             diss=np.array(diss).reshape(-1, 3), profiles=np.array(profiles).reshape(-1, nb),
             cross=engine.cross_chunk, last_sample=np.int64(last_sample), n_rebuilds=np.int64(engine.n_rebuilds),
             **{"col_" + c: series[c] for c in series.columns})
    (out / "checkpoint_run.tmp.npz").replace(out / "checkpoint_run.npz")
    series.to_csv(out / "series.csv")


def run_shear(case: Case | str | Path, *, state: State | None = None, out: str | Path | None = None,
              progress: bool = True, resume: str | Path | None = None, threads: int | None = None,
              stop_after_steps: int | None = None):
    """Run a sheared and/or frictional case; same contract as :func:`sskt.dem.run.runner.run` (builtin backend)."""
    if resume is not None:
        resume = Path(resume)
        case = load_case(resume / "case.resolved.toml")
    elif not isinstance(case, Case):
        case = load_case(case)
    out = Path(out) if out is not None else (resume if resume is not None else None)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    nthreads = set_threads(threads if threads is not None else case.neighbor.threads)
    log = _Log(out, append=resume is not None)

    mat = case.material_obj()
    shear_rate = float(case.flow.shear_rate) if case.flow.kind == "shear" else 0.0
    params = ContactParams.from_material(mat, case.contact.clip_attractive)
    friction = None
    if mat.mu > 0:
        friction = FrictionParams.from_material(mat, case.contact.kt_over_kn, case.contact.etat_over_etan)
    dt = case.dt
    S = case.sample_every_steps
    n_total = case.n_steps
    C = 0
    if case.output.checkpoint_every > 0:
        C = max(1, int(math.ceil(round(case.output.checkpoint_every / dt) / S))) * S
    Tr = max(1, int(round(case.output.trajectory_every / dt))) if case.output.trajectory_every > 0 else 0
    columns = SERIES_COLUMNS + EXTRA_COLUMNS + SHEAR_COLUMNS
    nbins = profile_bins(case)
    traj = None
    if out is not None and Tr:
        name = trajectory_name(case.output.trajectory_format)
        if resume is not None:
            with np.load(resume / "checkpoint.npz") as z:
                truncate_trajectory(out / name, case.output.trajectory_format, int(z["step"]))
        traj = open(out / name, "a" if resume is not None else "w")

    if resume is not None:
        state = State.load(resume / "checkpoint.npz")
        with np.load(resume / "checkpoint_run.npz") as z:
            series = Series(columns, data={c: z["col_" + c] for c in columns})
            events = [row for row in z["events"]]
            diss = [row for row in z["diss"]]
            profiles = [row for row in z["profiles"]]
            cross0 = z["cross"].copy()
            last_sample = int(z["last_sample"])
            dur_hist0 = z["dur_hist"].copy()
        log(f"resumed from {resume} at step {state.step}")
    else:
        if state is None:
            t0 = time.perf_counter()
            state = initial_state(case)
            if shear_rate > 0:
                state.v[:, 0] += streaming_velocity(state.x[:, 1], shear_rate, state.box)
            log(f"initial state: N = {state.n}, phi = {state.phi:.4f}, packing {time.perf_counter() - t0:.2f} s; "
                "velocities = linear profile + Maxwellian")
        series = Series(columns)
        events, diss, profiles = [], [], []
        cross0 = None
        last_sample = state.step
        dur_hist0 = None
    if out is not None:
        (out / "case.resolved.toml").write_text(case.to_toml())
    log(f"sskt DEM builtin (shear rate {shear_rate:g} 1/s, mu = {mat.mu:g}): N = {state.n}, dt = {dt:.6g} s "
        f"(t_c/{case.run.dt_per_contact:g}), {n_total} steps, sample every {S}, threads = {nthreads}, "
        f"python {platform.python_version()}, numba {numba.__version__}")

    t_build = time.perf_counter()
    engine = Engine(state, params, dt, case.neighbor.skin * mat.d, shear_rate=shear_rate, friction=friction,
                         steps_per_contact=case.run.dt_per_contact, log=log)
    if dur_hist0 is not None:
        engine.dur_hist[0] += dur_hist0
    if cross0 is not None and cross0.shape == engine.cross_chunk.shape:
        engine.cross_chunk[:] = cross0
    log(f"engine ready in {time.perf_counter() - t_build:.2f} s (list capacity {engine.capacity})")
    n = engine.n
    d, rho, t_c = mat.d, mat.rho, mat.contact_time

    def sample() -> None:
        nonlocal last_sample
        row = engine.measure(d, rho)
        ev = engine.take_events()
        de = engine.take_dissipation()
        row["t"] = engine.t
        row["strain"] = shear_rate * engine.t
        interval = (engine.step - last_sample) * dt
        if interval > 0:
            row["collision_rate"] = ev[0] / (n * interval)
            row["binary_fraction"] = ev[2] / ev[1] if ev[1] else math.nan
            row["mean_contact_duration"] = ev[3] / ev[1] * dt if ev[1] else math.nan
            row["tDEM_over_tc"] = row["mean_contact_duration"] / t_c
            row["dissipation_normal"] = de[0] / interval
            row["dissipation_tangential"] = de[1] / interval
            row["dissipation_sliding"] = de[2] / interval
        prof = engine.velocity_profile(nbins)
        with np.errstate(invalid="ignore", divide="ignore"):
            profiles.append(np.where(prof[:, 0] > 0, prof[:, 1] / np.maximum(prof[:, 0], 1.0), np.nan))
        series.append(row)
        events.append(ev)
        diss.append(de)
        last_sample = engine.step

    if resume is None:
        sample()
        if traj:
            dump_frame(traj, engine, case)

    def checkpoint() -> None:
        _checkpoint(out, engine, series, events, diss, profiles, last_sample)

    start_step, wall, pps, stopped = drive(
        engine, n_total, S, Tr=Tr, C=C, sample=sample,
        dump=(lambda: dump_frame(traj, engine, case)) if traj else None,
        checkpoint=checkpoint if out is not None else None, log=log, progress=progress,
        stop_after_steps=stop_after_steps, postfix=lambda: f"strain {shear_rate * engine.t:.3g}")

    t_from = case.run.average_after
    if shear_rate > 0:
        t_from = max(t_from, case.flow.steady_after_strain / shear_rate)
    ev_arr = np.array(events).reshape(-1, 5)
    summary = summarize(case, series, ev_arr, t_from=t_from, n_particles=n)
    sel = (series["t"] > t_from) & (np.arange(len(series)) > 0)
    ev = summary["events"]
    summary["shear"] = {
        "shear_rate": shear_rate, "strain": shear_rate * engine.t,
        "steady_after_strain": shear_rate * t_from, "mu": mat.mu,
        "k_star": reduced_stiffness(mat.k, rho, d, shear_rate) if shear_rate > 0 else math.nan,
        "tDEM_over_tc": ev["mean_contact_duration"] / t_c,
        "net_crossings_up": engine.net_crossings,
        "stress_convention": "P_ab = (sum m c_a c_b + sum_{i<j} r_a F_b)/V, symmetric part stored; tau = -P_xy; "
                             "c = v - gdot (y - L/2) x",
    }
    if shear_rate > 0 and sel.any():
        prof = profile_test(np.array(profiles)[sel], shear_rate, float(engine.box[1]))
        summary["shear"]["profile"] = prof
        if not prof["linear"]:
            msg = (f"velocity profile is not linear (max deviation {prof['max_deviation_over_gdotL']:.3f} gdot L, "
                   f"slope {prof['slope_over_shear_rate']:.3f} gdot): shear banding or an unsteady flow")
            warnings.warn(msg, stacklevel=2)
            log("WARNING " + msg)
    summary["run"] = {"n_particles": n, "steps": engine.step, "wall_s": wall, "particle_steps_per_s": pps,
                      "threads": nthreads, "list_builds": engine.n_rebuilds, "overflows": engine.n_overflows,
                      "stopped_early": stopped, "backend": "builtin", "kernel": engine.kernel}
    counts, edges = engine.duration_histogram()
    hist = {"counts": counts, "edges_over_tc": edges}
    if out is not None:
        if not stopped:
            _checkpoint(out, engine, series, events, diss, profiles, last_sample)
        series.to_csv(out / "series.csv")
        write_json(out / "summary.json", summary)
        if shear_rate > 0 and "profile" in summary["shear"]:
            p = summary["shear"]["profile"]
            lines = ["y_over_L,u_over_gdotL,u_over_gdotL_stderr,imposed_over_gdotL"]
            lines += [f"{a!r},{b!r},{c!r},{e!r}" for a, b, c, e in zip(p["y_over_L"], p["u_over_gdotL"],
                                                                        p["u_over_gdotL_stderr"],
                                                                        p["imposed_over_gdotL"])]
            (out / "velocity_profile.csv").write_text("\n".join(lines) + "\n")
        if case.output.contact_histogram:
            lines = ["duration_over_tc_low,duration_over_tc_high,count"]
            lines += [f"{a!r},{b!r},{c!r}" for a, b, c in zip(edges[:-1], edges[1:], counts)]
            (out / "contact_durations.csv").write_text("\n".join(lines) + "\n")
    log.close()
    if traj:
        traj.close()
    return Result(series=series, summary=summary, state=engine.to_state(), case=case, histogram=hist,
                  log=log.lines)
