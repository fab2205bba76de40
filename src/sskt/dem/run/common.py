"""What the runner and the LAMMPS backend share: :class:`Result`, the window summary with its units
and provenance, the step loop and trajectory frames.

The built-in runner (:mod:`~sskt.dem.run.runner`) and the LAMMPS backend (:mod:`sskt.dem.lammps`)
return the same :class:`Result` with the same :func:`summarize` and :func:`finish_summary`; the
runner advances its engine with :func:`drive`.
"""

from __future__ import annotations

import io
import math
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from ...provenance import provenance
from ...theory.scales import tc_over_tf
from ..engine.contact import clipped_binary_collision
from ..engine.quantity import block_average
from ..engine.state import State
from .case import Case
from .columns import summary_units
from .io import Series
from .trajectory import write_frame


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
        Contact-duration histogram over the whole run (``counts``, ``edges_over_tc``; the last bin is
        open, its upper edge ``inf``).
    log : list of str
    already_finished : bool
        True when ``resume`` found the run finished (its files were left as they were).
    """

    series: Series
    summary: dict
    state: State
    case: Case
    histogram: dict = field(default_factory=dict)
    log: list = field(default_factory=list)
    already_finished: bool = False


def finish_summary(summary: dict, case: Case, columns, *, backend: str = "builtin",
                   backend_version: str | None = None) -> dict:
    """Add the ``units`` block (every column, every other quantity) and the ``provenance`` block."""
    summary["units"] = summary_units(columns)
    summary["provenance"] = provenance(case, backend=backend, backend_version=backend_version)
    return summary


def summarize(case: Case, series: Series, events: np.ndarray, t_from: float | None = None,
              n_particles: int | None = None, phi: float | None = None, T_k0: float | None = None) -> dict:
    """Window means ± standard errors of every column, and event totals over the window.

    The window is t > ``t_from`` (default ``[run] average_after``); the t = 0 row is never included.
    ``n_particles``, ``phi`` [-] and ``T_k0`` [m²/s²] (the T_k at the start) are those of the particles
    run, by default the case's ``[system]`` and ``[initial]`` ones: a given state has its own. The
    ``reference`` block's t_c/t_f take φ and T_k from them (with the material's d: for a polydisperse
    state, the estimate of a gas of the material's spheres at the state's φ).
    """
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
    phi = case.system.phi if phi is None else phi
    T_k0 = case.initial.T_k if T_k0 is None else T_k0
    out["reference"] = {
        "t_c": mat.contact_time, "dt": dt, "H": mat.H, "H_exact": mat.H_exact,
        "tc_over_tf_KT": tc_over_tf(mat, phi, T_k) if math.isfinite(T_k) else math.nan,
        "tc_over_tf_KT_initial": tc_over_tf(mat, phi, T_k0) if math.isfinite(T_k0) else math.nan,
    }
    if case.contact.clip_attractive:  # what a binary contact gives then: not e and t_c
        e_clip, dur = clipped_binary_collision(mat.e)
        out["reference"]["clipped_binary_contact"] = {"restitution": e_clip, "duration": dur * mat.contact_time}
    return out


def drive(engine, n_total: int, S: int, *, Tr: int = 0, C: int = 0, sample, dump=None, checkpoint=None,
          log, progress: bool = True, stop_after_steps: int | None = None, postfix=lambda: "", origin: int = 0):
    """Advance ``engine`` (a :class:`~sskt.dem.run.stepper.Stepper`) to step ``n_total``, calling ``sample()``
    every S steps (and at the end), ``dump()`` every Tr steps and ``checkpoint()`` every C steps, counted
    from step ``origin`` (where the run started: 0, or a given state's step), with a progress bar. Returns
    ``(start_step, wall_s, particle_steps_per_s, stopped_early)``.
    """

    n = engine.n
    start_step = engine.step
    builds0 = engine.facts()["list_builds"]
    bar = tqdm(total=n_total - origin, initial=start_step - origin, unit="step", disable=not progress, dynamic_ncols=True,
               bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} steps [{elapsed}<{remaining}] {postfix}")
    wall0 = time.perf_counter()
    stopped = False
    try:
        while engine.step < n_total:
            s = engine.step - origin
            nxt = min((s // S + 1) * S, n_total - origin)
            if Tr:
                nxt = min(nxt, (s // Tr + 1) * Tr)
            engine.advance(nxt - s)
            s = engine.step - origin
            if s % S == 0 or s == n_total - origin:
                sample()
            if dump is not None and Tr and s % Tr == 0:
                dump()
            s = engine.step
            if C and checkpoint is not None and (s - origin) % C == 0 and s < n_total:
                checkpoint()
                log(f"checkpoint at step {s}")
            wall = time.perf_counter() - wall0
            bar.update(s - origin - bar.n)
            if wall > 0:
                bar.set_postfix_str(f"{postfix()}, {n * (s - start_step) / wall:.3g} particle-steps/s", refresh=False)
            if stop_after_steps is not None and s >= stop_after_steps and (s - origin) % S == 0 and s < n_total:
                stopped = True
                log(f"stopped at step {s} (stop_after_steps)")
                break
    finally:
        bar.close()
    wall = time.perf_counter() - wall0
    pps = n * (engine.step - start_step) / wall if wall > 0 else math.nan
    facts = engine.facts()
    log(f"{engine.step - start_step} steps in {wall:.3f} s: {pps:.4g} particle-steps/s; "
        f"{facts['list_builds']} list builds, {facts['list_prunes']} list prunes, {facts['overflows']} capacity "
        "overflows handled")
    hint = skin_hint(engine.step - start_step, facts["list_builds"] - builds0, facts["skin"] / facts["d_mean"])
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
                "gases; see 'Choosing the skin' in the DEM guide, docs/guide/dem.md)")
    if per_build > 300 and skin_d > 0.15:
        return (f"note: the neighbour list was rebuilt only every {per_build:.0f} steps (skin {skin_d:g} d): a "
                "smaller [neighbor] skin (0.1-0.2 d) is likely faster (see 'Choosing the skin' in the DEM guide, "
                "docs/guide/dem.md)")
    return None


def frame_text(stepper, fmt: str) -> str:
    """The stepper's current state as one trajectory frame (``fmt``: "lammps" dump text or "xyz"); a
    sheared run's box is written with its tilt and peculiar velocities (:mod:`~sskt.dem.run.trajectory`)."""
    buf = io.StringIO()
    write_frame(buf, fmt, stepper.step, stepper.state(), shear_rate=stepper.shear_rate, offset=stepper.offset)
    return buf.getvalue()
