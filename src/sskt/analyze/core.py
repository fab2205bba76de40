"""``sskt.analyze``: a DEM trajectory (anyone's) → series, steady-window statistics and every model judged.

Files written to ``out``: ``series.csv`` (the columns of a built-in run, SI, those the trajectory
can give), ``summary.json`` (the window, block-averaged means ± standard errors of every column,
contact events or the statement why there are none, the shear facts, the inputs and provenance),
``comparison.csv`` / ``comparison.md`` / ``comparison.png`` / ``comparison.json`` (every registered
model at the measured state, :mod:`sskt.analyze.compare`).

Frames evenly spaced in time: the block averages and the MSER detection weigh every frame alike, so the
frames of the window (every frame, for a detected window) must be evenly spaced to :data:`SPACING_RTOL`
of their spacing, or are refused naming where the spacing changes (:func:`even_stretches`). A frame's
time is its own (``ITEM: TIME``, ``Time=``), or its step's under the time step (``dt``, the case's, or the
LAMMPS log's ``timestep`` commands, each from the step it was issued at, :class:`StepClock`).

Steady window: t_from ≤ t ≤ t_to as given, or detected by the MSER rule (White 1997): the start d
minimising the variance of the remaining mean of T_k, :math:`\\sum_{i \\ge d} (x_i - \\bar x_d)^2/(n - d)^2`, over batches of
:data:`MSER_BATCH` frames and d in the first half of the series; when the minimum lies at the end of
that range, MSER has found no start, and the record is flagged ``steady = false`` (a trend over the whole
record, e.g. a cooling gas) only if the least-squares slope of T_k over the frames differs from zero at
95 % (:func:`trend_test`). On a short record MSER alone finds no start for many stationary series: of
21 frames, 39 % when they are uncorrelated and 47 % when correlated as :math:`x_{k+1} = 0.8 x_k` + noise; with
the slope test 2 % and 26 %, while a decay to a ninth of the first value, five times the noise, is
flagged as often as by MSER alone. Without a significant trend the record is taken as steady and its
second half averaged.

Standard errors: block averages (Flyvbjerg–Petersen, as a built-in run's summary), which halve the
series down to 8 blocks. Frames correlated over a time comparable to the window cannot be blocked
that far: the error bar then comes out low (for T_k correlated from frame to frame as
:math:`x_{i+1} = 0.9 x_i` + noise, 40 frames give a median 0.37 of the true standard error). Each column's
integrated autocorrelation time τ_int [frames] is estimated (:func:`correlation_time`) and the columns with fewer
than :data:`N_EFF_MIN` effectively independent frames n/(2 τ_int) are named in ``stderr_check``:
their standard errors can be low (a note says so).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .._validate import ParameterError, is_number, magnitude, positive
from ..dem.run.io import EXTRA_COLUMNS, SERIES_COLUMNS, Series, write_json
from ..dem.engine.quantity import block_average
from ..dem.run.columns import SHEAR_COLUMNS
from ..dem.run.sheared import profile_bins, profile_test
from ..theory.material import Material
from ..provenance import KEY as PROVENANCE_KEY
from ..provenance import provenance
from .events import ContactEvents
from .measure import Units, fitted_shear_rate, frame_arrays, measure
from .reader import IncompleteFrame, TrajectoryError, _is_number, detect_format, read_frames, read_log_thermo

#: Frames per batch of the MSER window detection.
MSER_BATCH = 5
#: LAMMPS unit systems with fixed SI scales (length [m], mass [kg], time [s]); "lj" needs the scales given.
UNIT_SYSTEMS = {"si": (1.0, 1.0, 1.0), "cgs": (1e-2, 1e-3, 1.0), "micro": (1e-6, 1e-15, 1e-6),
                "nano": (1e-9, 1e-21, 1e-9)}
#: Relative tolerance of box and rate consistency checks.
BOX_RTOL = 1e-9
RATE_RTOL = 1e-2
#: Relative tolerance of a given density against the file's masses and radii (their printed digits).
RHO_RTOL = 1e-3
#: Relative tolerance of the frames' spacing in time: block averages and the MSER detection weigh every frame
#: alike, which holds for frames evenly spaced (to this fraction of the spacing).
SPACING_RTOL = 1e-2
#: Relative tolerance of a given diameter against the file's mean diameter (its printed digits: ``%g`` keeps 6).
D_RTOL = 1e-3
CONTACT_LAW = ("k", "e", "mu")
#: Fewest effectively independent frames n/(2 τ_int) of the window for which a standard error is taken as it is.
N_EFF_MIN = 16
#: Sokal's window: the autocorrelation sum runs to the first lag W >= SOKAL_C τ_int(W).
SOKAL_C = 5.0
#: The columns named on the command line when their standard errors are lower bounds (the models' state and
#: the quantities they are judged on).
STDERR_SHOWN = ("phi", "T_k", "T_e", "T_g", "p_kin", "p_col", "p", "tau_xy", "collision_rate", "binary_fraction",
                "contacts_per_particle")


@dataclass
class Analysis:
    """What :func:`analyze` returns: the series, the summary and the model comparison rows."""

    series: Series
    summary: dict
    comparison: list = field(default_factory=list)


def mser_start(x: np.ndarray, batch: int = MSER_BATCH) -> tuple[int, bool]:
    """Index where the steady part of ``x`` starts (MSER over batch means) and whether one was found.

    Examples
    --------
    >>> x = np.r_[np.linspace(10, 1, 20), np.ones(80) + 0.01 * np.sin(np.arange(80))]
    >>> mser_start(x)
    (20, True)
    """
    x = np.asarray(x, dtype=float)
    nb = x.size // batch
    if nb < 4 or not np.all(np.isfinite(x[: nb * batch])):
        return 0, nb >= 4
    b = x[: nb * batch].reshape(nb, batch).mean(axis=1)
    best, dbest = math.inf, 0
    half = nb // 2
    for d in range(half + 1):
        rest = b[d:]
        stat = float(np.sum((rest - rest.mean()) ** 2)) / rest.size**2
        if stat < best:
            best, dbest = stat, d
    return dbest * batch, dbest < half


def trend_test(x: np.ndarray) -> dict:
    """Whether ``x`` trends: the least-squares slope of ``x`` against the sample index, as Student's
    t = slope / standard error, significant beyond the two-sided 95 % quantile. The standard error is
    that of independent residuals times √(2 τ_int), τ_int the integrated autocorrelation time of the
    residuals (:func:`correlation_time`), with n/(2 τ_int) − 2 degrees of freedom (at least 1), so that a
    stationary series correlated from sample to sample is not taken for a trend as often as it would be
    otherwise. Needs 3 samples or more (``significant`` None otherwise).

    Examples
    --------
    >>> trend_test(np.arange(20.0) + np.tile([0.0, 1.0], 10))["significant"]
    True
    >>> trend_test(np.tile([1.0, 2.0, 2.0, 1.0], 5))["significant"]
    False
    """
    from scipy import stats

    x = np.asarray(x, dtype=float)
    n = x.size
    out = {"t": math.nan, "critical": math.nan, "tau_int": math.nan, "significant": None}
    if n < 3 or not np.all(np.isfinite(x)):
        return out
    k = np.arange(n, dtype=float) - 0.5 * (n - 1)
    kk = float(np.dot(k, k))
    slope = float(np.dot(k, x - x.mean())) / kk
    resid = x - x.mean() - slope * k
    tau, _ = correlation_time(resid)
    se = math.sqrt(float(np.dot(resid, resid)) / (n - 2) / kk * 2.0 * tau)
    crit = float(stats.t.ppf(0.975, max(n / (2.0 * tau) - 2.0, 1.0)))
    t = slope / se if se > 0 else (0.0 if slope == 0 else math.copysign(math.inf, slope))
    out.update(t=t, critical=crit, tau_int=tau, significant=bool(abs(t) > crit))
    return out


def correlation_time(x: np.ndarray, c: float = SOKAL_C) -> tuple[float, bool]:
    """Integrated autocorrelation time τ_int [samples] of ``x`` and whether its estimate is closed.

    :math:`τ_{int} = 1/2 + \\sum_{t=1}^{W} ρ(t)`, with ρ the sample autocorrelation and W the first lag with
    W ≥ c τ_int(W) (Sokal's self-consistent window); ``False`` where no such lag lies inside the
    series (the correlation outlasts it). The standard error of the mean of n samples is
    σ √(2 τ_int / n): n/(2 τ_int) samples are effectively independent. At least 1/2 (uncorrelated);
    a constant series gives (0.5, True).

    Examples
    --------
    >>> correlation_time(np.tile([1.0, -1.0], 50))
    (0.5, True)
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    y = x - x.mean()
    var = float(np.dot(y, y)) / n if n else 0.0
    if n < 2 or not var > 0:
        return 0.5, True
    f = np.fft.rfft(y, 2 * n)
    acf = np.fft.irfft(f * np.conj(f), 2 * n)[:n] / (n * var)
    tau = 0.5
    for w in range(1, n):
        tau += float(acf[w])
        if w >= c * tau:
            return max(tau, 0.5), True
    return max(tau, 0.5), False


def even_stretches(t: np.ndarray, rtol: float = SPACING_RTOL) -> list[tuple[int, int]]:
    """The stretches (first, last frame index) of frames at times ``t`` [s] evenly spaced to ``rtol``.

    A stretch keeps the spacing of its first interval: a frame whose next interval differs from it by more
    than ``rtol`` of it starts the next stretch (a slow drift of the spacing too, once it adds up to that).

    Examples
    --------
    >>> even_stretches(np.array([0.0, 1.0, 2.0, 5.0, 8.0, 11.0]))
    [(0, 2), (2, 5)]
    """
    t = np.asarray(t, dtype=float)
    if t.size < 3:
        return [(0, max(t.size - 1, 0))]
    d = np.diff(t)
    out, first, ref = [], 0, d[0]
    for i in range(1, d.size):
        if abs(d[i] - ref) > rtol * ref:
            out.append((first, i))
            first, ref = i, d[i]
    out.append((first, t.size - 1))
    return out


def stderr_check(series, cols, sel) -> dict:
    """Effectively independent frames n/(2 τ_int) of each column in the window, and the columns whose
    block-averaged standard errors are lower bounds (fewer than :data:`N_EFF_MIN`, or a correlation that
    outlasts the window). Columns constant over the window (to 1e-12 of their mean) have an exact mean."""
    n_eff, low = {}, []
    for c in cols:
        if c == "t":
            continue
        x = np.asarray(series[c], dtype=float)[sel]
        x = x[np.isfinite(x)]
        if x.size < 2 or not float(np.std(x)) > 1e-12 * abs(float(np.mean(x))):
            continue
        tau, closed = correlation_time(x)
        n_eff[c] = x.size / (2.0 * tau)
        if n_eff[c] < N_EFF_MIN or not closed:
            low.append(c)
    return {"n_effective": n_eff, "lower_bound": low,
            "criterion": f"n/(2 tau_int) >= {N_EFF_MIN} effectively independent frames (tau_int: integrated "
                         f"autocorrelation time, Sokal window W >= {SOKAL_C:g} tau_int)"}


def _units(units: str, scales: dict | None, file_units: str | None, where: str) -> Units:
    name = (units or "si").lower()
    if file_units and file_units.lower() != name:
        raise ParameterError(f"{where} is in LAMMPS units {file_units!r} but units = {name!r} was given: "
                             f"give units = {file_units!r}" + (" with its length, mass and time scales"
                                                               if file_units.lower() == "lj" else ""))
    scales = {k: v for k, v in (scales or {}).items() if v is not None}
    if name == "lj":
        missing = [k for k in ("length", "mass", "time") if k not in scales]
        if missing:
            raise ParameterError(f"units = 'lj' (reduced) needs the SI value of one unit of {', '.join(missing)}: "
                                 "give length [m], mass [kg] and time [s] scales (e.g. --length-scale = d)")
        for k in ("length", "mass", "time"):
            _real(f"{k} scale", scales[k])
        vals = [float(scales[k]) for k in ("length", "mass", "time")]
    elif name in UNIT_SYSTEMS:
        if scales:
            raise ParameterError(f"units = {name!r} has fixed scales; length/mass/time scales are for units = 'lj'")
        vals = list(UNIT_SYSTEMS[name])
    else:
        raise ParameterError(f"units = {units!r} is not supported: use 'si', 'cgs', 'micro', 'nano' or 'lj' "
                             "(with its scales)")
    for k, v in zip(("length", "mass", "time"), vals):
        if not (v > 0 and math.isfinite(v)):
            raise ParameterError(f"{k} scale = {v!r} is out of range: must be > 0")
    return Units(*vals)


class StepClock:
    """The time [s] of a step of a run whose time step changes between its runs.

    ``pieces``: (s_k, Δt_k [s]), Δt_k from step s_k on (s_0 None: from the start). The time of step s in
    piece k is t_k + (s − s_k) Δt_k, with t_0 = s_0 Δt_0 (one Δt gives t = s Δt) and
    :math:`t_{k+1} = t_k + (s_{k+1} - s_k) Δt_k`: LAMMPS' elapsed time, which a ``timestep`` command between runs changes the rate of
    from then on. A step before s_0 (s_0 not None) ran with a time step that is not known.

    Examples
    --------
    >>> StepClock([(None, 1e-3), (1000, 5e-4)]).time(3000)
    2.0
    """

    def __init__(self, pieces):
        pieces = list(pieces)
        s0, dt0 = pieces[0]
        self.starts = [s0 if s0 is not None else 0] + [s for s, _ in pieces[1:]]
        self.dts = [dt for _, dt in pieces]
        self.t0 = [self.starts[0] * dt0]
        for k in range(1, len(pieces)):
            self.t0.append(self.t0[-1] + (self.starts[k] - self.starts[k - 1]) * self.dts[k - 1])
        self.open_start = s0 is None

    @property
    def single(self) -> float | None:
        """Δt [s] where one time step holds for every step, else None."""
        return self.dts[0] if len(self.dts) == 1 else None

    def known(self, step) -> bool:
        return self.open_start or step >= self.starts[0]

    def time(self, step: int) -> float:
        """The time [s] of ``step`` (NaN before the first piece of a clock whose start is a step)."""
        if not self.known(step):
            return math.nan
        k = max(0, int(np.searchsorted(self.starts, step, side="right")) - 1)
        return self.t0[k] + (step - self.starts[k]) * self.dts[k]

    def times(self, steps: np.ndarray) -> np.ndarray:
        return np.array([self.time(float(s)) for s in np.asarray(steps)], dtype=float)


def _log_facts(path: Path) -> dict:
    """``units``, ``timestep`` and ``reset_timestep`` commands echoed in a LAMMPS log, and its thermo tables.

    ``timesteps``: (step, value) of each ``timestep`` command, the step the run was at when it was issued
    (the last thermo row before it: LAMMPS prints the last step of every run; None before the first row),
    a value equal to the one before left out. ``reset_timestep``: whether the log resets the step counter.
    """
    facts: dict = {"thermo": read_log_thermo(path), "timesteps": [], "reset_timestep": False}
    step_col, ncols, step = None, 0, None
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        for line in fh:
            w = line.split()
            if not w:
                continue
            if len(w) >= 2 and w[0] == "units":
                facts["units"] = w[1]
            elif len(w) >= 2 and w[0] == "dimension" and w[1] == "2":
                raise TrajectoryError(f"{path}: the run is two-dimensional ('dimension 2'); sskt analyze measures "
                                      "three-dimensional gases of spheres only")
            elif len(w) >= 2 and w[0] == "timestep":
                try:
                    value = float(w[1])
                except ValueError:  # the line as written, before LAMMPS substitutes its variables
                    continue
                ts = facts["timesteps"]
                if not ts or ts[-1][1] != value:
                    ts.append((step, value))
                facts["timestep"] = value
            elif w[0] == "reset_timestep":
                facts["reset_timestep"] = True
            elif "Step" in w and not any(_is_number(x) for x in w):
                step_col, ncols = w.index("Step"), len(w)
            elif step_col is not None and w[0] == "Loop":
                step_col = None
            elif step_col is not None and len(w) == ncols and _is_number(w[step_col]):
                step = float(w[step_col])
    return facts


def _real(name: str, value) -> None:
    """Refuse a ``value`` given for the number ``name`` that is not one real number (None passes)."""
    if value is None or is_number(value):
        return
    raise ParameterError(f"{name} = {value!r} must be a number")


def _resolve_material(material, case) -> tuple[dict, object]:
    """(contact-law dict with k, e, mu and optional d, rho, clip_attractive; the Case or None)."""
    if case is not None:
        from ..dem.run.case import Case, load_case

        case = case if isinstance(case, Case) else load_case(case)
        mat = case.material_obj()
        law = {"d": mat.d, "rho": mat.rho, "k": mat.k, "e": mat.e, "mu": mat.mu,
               "clip_attractive": case.contact.clip_attractive}
        if material:
            raise ParameterError("give the material or a case file, not both")
        return law, case
    if isinstance(material, Material):
        return {**material.as_dict(), "clip_attractive": False}, None
    if material is not None and not isinstance(material, dict):
        raise ParameterError(f"material = {material!r} must be a dict of k [N/m], e [-], mu [-] (and d [m], rho "
                             "[kg/m^3]) or an sskt.Material")
    law = dict(material or {})
    unknown = set(law) - {"d", "rho", "k", "e", "mu", "clip_attractive"}
    if unknown:
        raise ParameterError(f"material: unknown key(s) {', '.join(sorted(unknown))}; the keys are d [m], rho [kg/m^3], "
                             "k [N/m], e [-], mu [-]")
    for key in ("d", "rho", "k", "e", "mu"):
        _real(f"material: {key}", law.get(key))
    for key, unit in (("d", "[m]"), ("rho", "[kg/m^3]")):
        if law.get(key) is not None:
            magnitude(key, law[key], unit)
    missing = [k for k in CONTACT_LAW if law.get(k) is None]
    if missing:
        raise ParameterError(f"the contact law's parameters are not given: {', '.join(missing)} (k [N/m], e [-], "
                             "mu [-]); a trajectory cannot say them and sskt does not guess them: give them "
                             "(--material k=...,e=...,mu=...) or a case file")
    Material(d=1.0, rho=1.0, k=law["k"], e=law["e"], mu=law["mu"])  # their ranges, before the file is read
    if not isinstance(law.get("clip_attractive", False), bool):
        raise ParameterError(f"material: clip_attractive = {law['clip_attractive']!r} must be True or False")
    return law, None


def analyze(trajectory: str | Path, *, material: dict | Material | None = None, case=None, out: str | Path | None = None,
            fmt: str | None = None, log: str | Path | None = None, dt: float | None = None,
            shear_rate: float | None = None, profile: str = "box", t_from: float | None = None,
            t_to: float | None = None, units: str = "si", scales: dict | None = None,
            stress_columns: str | None = None, tolerance: float = 0.10, tilt_lag: int = 0,
            drop_incomplete_last: bool = False, progress: bool = True) -> Analysis:
    """Analyse a DEM trajectory and judge every registered model against it.

    Parameters
    ----------
    trajectory : LAMMPS/LIGGGHTS text dump or extended XYZ file (``.gz`` too)
    material : dict or Material
        The contact law: ``k`` [N/m], ``e`` [-], ``mu`` [-] (required: never guessed); ``rho``
        [kg/m^3] (required when the file has no mass column) and ``d`` [m] (default: the mean
        diameter in the file); ``clip_attractive`` as in a case file.
    case : a case file or :class:`sskt.dem.Case` instead of ``material`` (its box and N are checked
        against the trajectory; its Δt and shear rate are used).
    out : folder for the files (module docstring); none if omitted.
    fmt : "lammps", "xyz" or None (detected).
    log : LAMMPS log (its ``units`` and ``timestep`` commands and thermo tables are read; each ``timestep``
        command sets Δt from the step it was issued at on, :class:`StepClock`; a log that also resets the step
        counter while Δt changes is refused).
    dt : time step [s] of the run (needed when the frames carry steps but no time).
    shear_rate : γ̇ [1/s] of the streaming profile u_x = γ̇ (y − L_y/2) (default: the case's, else from the box);
        negative for a box whose tilt decreases. Checked against the box tilt's rate of change (refused where it
        differs, and for a box whose tilt stays 0).
    profile : "box" (γ̇ from the rate of change of the box tilt xy, 0 for a fixed box), or "fit"
        (the least-squares slope of v_x(y) in each frame). Ignored when γ̇ is given.
    t_from, t_to : steady window [s] (default: detected, module docstring); its frames must be evenly spaced in
        time (:data:`SPACING_RTOL`).
    units : the file's units, "si" (default), "cgs", "micro", "nano" or "lj" with ``scales``
        ``{"length": [m], "mass": [kg], "time": [s]}``.
    stress_columns : prefix of per-atom stress columns (``c_s`` reads ``c_s[1]`` .. ``c_s[6]``,
        LAMMPS ``compute stress/atom NULL virial``): the contact stress from them.
    tolerance : relative tolerance of the model verdicts.
    tilt_lag : steps (an integer ≥ 0) by which the image offset across the y boundary of a sheared box lags
        the frame's tilt xy: the contacts, overlaps, T_e, contact stress and contact events of a frame at step
        n > 0 are measured with the offset xy − min(n, tilt_lag) γ̇ L_y Δt (a frame at step 0 with xy). 0
        (default): the tilt as written. 1 for a dump of LAMMPS ``fix deform ... xy erate``, whose forces at
        step n use the tilt of step n − 1 (docs/guide/lammps.md); sskt's built-in engine writes the offset its
        forces used (0). Needs a sheared box, Δt (``dt``, the log's timestep or the case's) and the frames'
        steps. γ̇ is the rate analysed (from the box tilt or given; with ``profile="fit"`` the box tilt's).
    drop_incomplete_last : analyse the complete frames of a file that ends inside its last frame (a run killed
        while writing it): that frame is left out, and the summary's ``input.incomplete_last_frame`` and
        ``input.frames_note`` say so. False (default): such a file is refused. A frame cut short anywhere else
        is refused either way.
    progress : show a progress bar (bytes read) when stderr is a terminal.
    """
    from tqdm import tqdm

    if not isinstance(trajectory, (str, os.PathLike)) or (isinstance(trajectory, str) and not trajectory.strip()):
        raise ParameterError(f"trajectory = {trajectory!r} must be the path of a LAMMPS text dump or an extended XYZ file")
    trajectory = Path(trajectory)
    if trajectory.is_dir():
        raise ParameterError(f"trajectory {trajectory} is a folder, not a trajectory file")
    for name, value in (("tolerance", tolerance), ("dt", dt), ("shear_rate", shear_rate), ("t_from", t_from),
                        ("t_to", t_to)):
        _real(name, value)
    if not isinstance(units, str):
        raise ParameterError(f"units = {units!r} must be one of the names 'si', 'cgs', 'micro', 'nano', 'lj'")
    if profile not in ("box", "fit"):
        raise ParameterError(f"profile = {profile!r} is unknown: use 'box' or 'fit'")
    if not 0 < tolerance < 10:
        raise ParameterError(f"tolerance = {tolerance!r} is out of range: must be in (0, 10)")
    if dt is not None:
        positive("dt", dt, "[s]")
    if not isinstance(drop_incomplete_last, bool):
        raise ParameterError(f"drop_incomplete_last = {drop_incomplete_last!r} must be True or False")
    if isinstance(tilt_lag, bool) or not isinstance(tilt_lag, (int, np.integer)) or tilt_lag < 0:
        raise ParameterError(f"tilt_lag = {tilt_lag!r} is out of range: must be a whole number of steps >= 0 (1 for "
                             "a LAMMPS fix deform dump, 0 for the tilt as written)")
    for name, value in (("t_from", t_from), ("t_to", t_to)):
        if value is not None and not math.isfinite(value):
            raise ParameterError(f"{name} = {value!r} is out of range: must be a finite time [s]")
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise ParameterError(f"out = {out} exists and is not a folder")
    law, case_obj = _resolve_material(material, case)
    log_facts = _log_facts(Path(log)) if log is not None else {}
    if dt is None and case_obj is not None:
        dt = case_obj.dt
    rate_given = shear_rate
    if rate_given is None and case_obj is not None and case_obj.flow.kind == "shear":
        rate_given = float(case_obj.flow.shear_rate)
    if rate_given is not None and not math.isfinite(rate_given):
        raise ParameterError(f"shear_rate = {rate_given!r} is out of range: must be a finite number [1/s]")
    if not trajectory.is_file():
        raise FileNotFoundError(f"trajectory {trajectory} does not exist")
    size = trajectory.stat().st_size
    # disable=None: no bar where stderr is not a terminal (a log, a pipe), so an error there stays one line
    bar = tqdm(total=size, unit="B", unit_scale=True, disable=None if progress else True, dynamic_ncols=True,
               desc=f"analyze {trajectory.name}")
    done = [0]

    def tick(pos: int) -> None:
        bar.update(pos - done[0])
        done[0] = pos

    fmt = detect_format(trajectory) if fmt is None else fmt
    incomplete: list[IncompleteFrame] = []
    frames = read_frames(trajectory, fmt, progress=tick,
                         on_incomplete=incomplete.append if drop_incomplete_last else None)
    try:
        state = _Loop(law, case_obj, log_facts, units, scales, dt, rate_given, profile, stress_columns, int(tilt_lag),
                      fmt)
        prev = None
        try:
            for frame in frames:
                if prev is not None:
                    state.add(prev, nxt=frame)
                prev = frame
        except IncompleteFrame as exc:
            raise IncompleteFrame(f"{exc}; drop_incomplete_last=True (--drop-incomplete-last) analyses the "
                                  "complete frames before it") from None
        if prev is None:
            raise TrajectoryError(f"{trajectory}: no frames" + (
                f" but an incomplete one ({incomplete[0]})" if incomplete else ""))
        state.add(prev, nxt=None)
    finally:
        bar.close()
    state.incomplete = str(incomplete[0]) if incomplete else None
    return state.finish(trajectory, out, t_from, t_to, tolerance)


def _profile_slope(p) -> float:
    """The velocity profile's slope dv_x/dy [1/s] if it differs from 0 by more than 3 standard errors, else 0.

    A hint only (:meth:`_Loop._box_rate`): the thermal scatter of a gas gives a slope of order
    √T_k/(L √N), which must not be taken for a shear rate.
    """
    y = p.x[:, 1] - p.x[:, 1].mean()
    syy = float(np.dot(y, y))
    if p.n < 3 or not syy > 0:
        return 0.0
    slope = fitted_shear_rate(p)
    r = p.v[:, 0] - p.v[:, 0].mean() - slope * y
    se = math.sqrt(float(np.dot(r, r)) / (p.n - 2) / syy)
    return slope if math.isfinite(slope) and abs(slope) > 3.0 * se else 0.0


class _Loop:
    """The frame loop's state: checks against the first frame, the rows, events and profiles."""

    def __init__(self, law, case, log_facts, units, scales, dt, rate_given, profile, stress_columns, tilt_lag=0,
                 fmt=None):
        self.law, self.case, self.log_facts = law, case, log_facts
        self.units_name, self.scales = units, scales
        self.dt, self.rate_given, self.profile = dt, rate_given, profile
        self.stress_columns = stress_columns
        self.tilt_lag, self.fmt = tilt_lag, fmt
        self.sskt_columns = False  # the peculiar-velocity columns sskt's built-in engine writes under shear
        self.rows: list[dict] = []
        self.steps: list[int | None] = []  # each frame's step (None: not in the file)
        self.profiles: list[np.ndarray] = []
        self.first = None
        self.events = None
        self.units = None
        self.rates: list[float] = []
        self.box_rates: list[float] = []
        self.clock = StepClock([(None, dt)]) if dt is not None else None  # a step's time
        self.incomplete: str | None = None  # the incomplete last frame left out (drop_incomplete_last)

    def _setup(self, frame, p) -> None:
        where = frame.where()
        law = self.law
        d_file = float(2.0 * np.mean(p.radius))
        d = float(law.get("d") or d_file)
        if abs(d / d_file - 1.0) > D_RTOL:
            raise TrajectoryError(f"{where}: the mean particle diameter {d_file:.9g} m differs from the given d = "
                                  f"{d:.9g} m by more than {100 * D_RTOL:g} % (omit d to take the file's)")
        rho = law.get("rho")
        if "mass" in frame.columns:
            rho_file = float(np.sum(p.mass) / np.sum(4.0 / 3.0 * math.pi * p.radius**3))
            if rho is not None and abs(rho / rho_file - 1.0) > RHO_RTOL:
                given = "the case's" if self.case is not None else "the given"
                raise TrajectoryError(f"{where}: the masses and radii give a density sum(m)/sum(V) = {rho_file:.6g} "
                                      f"kg/m^3, {given} rho = {rho:.6g} kg/m^3 (omit rho to take the file's)")
            rho = rho_file if rho is None else rho
        self.material = Material(d=d, rho=float(rho), k=float(law["k"]), e=float(law["e"]), mu=float(law["mu"]))
        self.poly = float(np.std(2.0 * p.radius) / d_file)
        self.events = ContactEvents(self.material.contact_time)
        if self.case is not None:
            c = self.case
            if p.n != c.system.n_particles:
                raise TrajectoryError(f"{where}: {p.n} particles, the case has n_particles = {c.system.n_particles}")
            L = c.box_length
            if np.any(np.abs(p.box / L - 1.0) > 1e-6):
                raise TrajectoryError(f"{where}: box {p.box.tolist()} m does not match the case's box edge {L:.9g} m "
                                      f"(n_particles = {c.system.n_particles}, phi = {c.system.phi:g})")
        if self.dt is None and self.log_facts.get("timesteps"):
            pieces = self.log_facts["timesteps"]
            for _, ts in pieces:
                if not (ts > 0 and math.isfinite(ts)):
                    raise ParameterError(f"the LAMMPS log's timestep = {ts!r} is out of range: must be a finite number "
                                         "> 0 (or give dt [s])")
            if len(pieces) > 1 and self.log_facts.get("reset_timestep"):
                said = ", ".join(f"{ts:g}" for _, ts in pieces)
                raise ParameterError(
                    f"the LAMMPS log changes the time step between runs (timestep {said}) and resets the step counter "
                    "(reset_timestep): a frame's step does not tell its time; dump the frames' times (dump_modify ... "
                    "time yes, ITEM: TIME), or give dt [s] (--dt) if one time step holds for every frame")
            self.clock = StepClock([(s, ts * self.units.time) for s, ts in pieces])
            self.dt = self.clock.single
        if self.tilt_lag and self.clock is None:
            raise ParameterError(f"tilt_lag = {self.tilt_lag} needs the time step: give dt [s] (--dt), the LAMMPS log "
                                 "with its timestep command (--log) or a case file (--case)")
        self.sskt_columns = "vx_pec" in frame.columns or "peculiar_velo[1]" in frame.columns

    def _time(self, frame) -> float:
        if frame.time is not None:
            return float(frame.time) * self.units.time
        if frame.step is not None and self.clock is not None:
            if not self.clock.known(frame.step):
                s0 = self.clock.starts[0]
                raise TrajectoryError(f"{frame.where()}: the LAMMPS log's first timestep command comes after a run, at "
                                      f"step {s0:.0f}: the steps before it ran with a time step the log does not give; "
                                      "give dt [s] (--dt), or dump the frames' times (dump_modify ... time yes)")
            return self.clock.time(frame.step)
        if frame.step is None:
            raise TrajectoryError(f"{frame.where()}: the frame has neither a time nor a time step (Time= or Step= on "
                                  "an extended XYZ comment line, ITEM: TIME or ITEM: TIMESTEP in a LAMMPS dump): "
                                  "its time is unknown" + (f" ({frame.note})" if frame.note else ""))
        raise TrajectoryError(f"{frame.where()}: the frame carries no time and the time step is not known: give dt "
                              "[s] (or a case file, or the LAMMPS log with its timestep command)")

    def _box_rate(self, frame, nxt, p, near: float) -> float | None:
        """γ̇ from the tilt change to the next frame (or from the previous one for the last frame).

        The tilt is known only modulo L_x (LAMMPS' ``flip yes`` shifts it by L_x, and the Lees–Edwards
        offset wraps at L_x), so its change between frames is that of every rate (Δxy + n L_x)/(L_y Δt):
        the one nearest ``near`` [1/s] is taken, the slope of the frame's velocity profile
        (:func:`_profile_slope`; 0 where it is not significant or the box is not tilted, which takes the
        smallest change). A given shear rate is checked against this rate, never used to choose it.
        Frames a whole strain apart, a common dump interval, move the tilt by exactly L_x: the change
        alone would read γ̇ = 0.
        """
        if nxt is None:
            return self.box_rates[-1] if self.box_rates else None
        dxy = (nxt.tilt[0] - frame.tilt[0]) * self.units.length
        lx, ly = p.box[0], p.box[1]
        tdiff = self._time(nxt) - self._time(frame)
        if not tdiff > 0:
            raise TrajectoryError(f"{nxt.where()}: time does not increase from the frame before")
        dxy += lx * round((near * ly * tdiff - dxy) / lx)
        rate = dxy / (ly * tdiff)
        self.box_rates.append(rate)
        return rate

    def _lag_offset(self, frame, nxt, p, rate: float) -> None:
        """Measure the frame with the image offset xy − min(n, lag) γ̇ L_y Δt (``tilt_lag``; step n ≥ 0)."""
        where = frame.where()
        if rate == 0:
            raise ParameterError(f"{where}: tilt_lag = {self.tilt_lag} is for a sheared box, and this one is not "
                                 "(shear rate 0): omit tilt_lag")
        if frame.step is None:
            raise TrajectoryError(f"{where}: tilt_lag = {self.tilt_lag} needs each frame's step (ITEM: TIMESTEP, or "
                                  "Step= on an extended XYZ comment line); the frame has none")
        steps = min(max(int(frame.step), 0), self.tilt_lag)
        if self.rate_source == "fitted":  # the offset moves at the box tilt's rate, not at the profile's slope
            brate = self._box_rate(frame, nxt, p, rate)
            rate = rate if brate is None else brate
        n, lo = int(frame.step), int(frame.step) - steps
        # the Δt of those steps summed (the first time step's before the log gives one)
        lag = self.clock.time(n) - self.clock.time(lo) if self.clock.known(lo) else steps * self.clock.dts[0]
        p.shift_offset(rate * float(p.box[1]) * lag)

    def _check_given_rate(self, frame, nxt, p, rate: float) -> None:
        """Refuse a given shear rate [1/s] that the box tilt's change between frames does not show."""
        where = frame.where()
        if nxt is None and not self.box_rates:
            return  # a single frame: its tilt says nothing of a rate
        tilted = nxt is not None and (frame.tilt[0] != 0.0 or nxt.tilt[0] != 0.0)
        if nxt is not None and not tilted:
            self._box_rate(frame, nxt, p, 0.0)
            if rate != 0:
                raise TrajectoryError(f"{where}: the box tilt xy is 0 here and in {nxt.where()}: the tilt never "
                                      f"changes, the box is not sheared, but the given shear rate is {rate:.6g} 1/s "
                                      "(give 0 or no shear rate)")
            return
        brate = self._box_rate(frame, nxt, p, _profile_slope(p) if tilted else 0.0)
        if rate == 0 and brate != 0:
            raise TrajectoryError(f"{where}: the box tilt changes (shear rate {brate:.6g} 1/s) but the shear rate "
                                  "given is 0")
        if rate != 0 and abs(brate - rate) > RATE_RTOL * abs(rate):
            if brate == 0:
                raise TrajectoryError(f"{where}: the box tilt does not change to the next frame (modulo L_x, and the "
                                      f"velocity profile has no significant slope): shear rate 0, but the given "
                                      f"shear rate is {rate:.6g} 1/s")
            raise TrajectoryError(f"{where}: the box tilt changes at a shear rate of {brate:.6g} 1/s (of the rates "
                                  "(dxy + n L_x)/(L_y dt) its change allows, the one nearest the velocity profile's "
                                  f"slope), the given shear rate is {rate:.6g} 1/s")

    def add(self, frame, nxt) -> None:
        if self.first is None:
            self.units = _units(self.units_name, self.scales, frame.units or self.log_facts.get("units"), frame.where())
        p = frame_arrays(frame, self.units, self.law.get("rho"), self.stress_columns)
        where = frame.where()
        if self.first is None:
            self._setup(frame, p)
            self.first = (p.n, p.ids.copy(), p.box.copy(), frame.where())
        else:
            n0, ids0, box0, w0 = self.first
            if p.n != n0:
                raise TrajectoryError(f"{where}: {p.n} atoms, {w0} had {n0}: the analysis needs the same particles "
                                      "in every frame")
            if not np.array_equal(p.ids, ids0):
                raise TrajectoryError(f"{where}: the atom ids differ from those of {w0}")
            if np.any(np.abs(p.box / box0 - 1.0) > BOX_RTOL):
                raise TrajectoryError(f"{where}: box edges {p.box.tolist()} m differ from {box0.tolist()} m in {w0}: "
                                      "the box must keep its size (only the xy tilt may change, as under fix deform xy)")
        t = self._time(frame)
        if self.rate_given is not None:
            rate = float(self.rate_given)
            self._check_given_rate(frame, nxt, p, rate)
            source = "given"
        elif self.profile == "fit":
            rate = fitted_shear_rate(p)
            if p.rows is not None and np.any(p.rows):  # refit with the moved particles' own image velocities
                p.shift_velocities(rate, where)
                p.rows = np.zeros_like(p.rows)
                rate = fitted_shear_rate(p)
            source = "fitted"
        else:
            # the profile's slope picks among the rates a tilt change allows only where the cell is tilted: an
            # unsheared box (tilt 0 in both frames) keeps γ̇ = 0 whatever large-scale flow its gas develops
            tilted = nxt is not None and (frame.tilt[0] != 0.0 or nxt.tilt[0] != 0.0)
            brate = self._box_rate(frame, nxt, p, _profile_slope(p) if tilted else 0.0)
            if brate is None:
                if frame.tilt[0] != 0.0:
                    raise TrajectoryError(f"{where}: a tilted box in a single frame: its deformation rate is unknown; "
                                          "give the shear rate or use the fitted profile")
                brate = 0.0
            rate, source = brate, "box"
        self.rate_source = source
        p.shift_velocities(rate, where)
        self.rates.append(rate)
        if self.tilt_lag:
            self._lag_offset(frame, nxt, p, rate)
        mat = self.material
        row, pairs = measure(p, k=mat.k, eta_n=mat.eta_n, shear_rate=rate,
                             frictional=mat.mu > 0, d=mat.d, rho=mat.rho,
                             clip_attractive=bool(self.law.get("clip_attractive", False)), m_eff=mat.m_eff)
        row["t"] = t
        self.steps.append(frame.step)
        if abs(rate) > 0:
            row["strain"] = rate * t
            if row.get("T_k") is not None:
                row["T_star"] = row["T_k"] / (mat.d * rate) ** 2
        ev = self.events.frame(t, p.ids, pairs)
        row.update(ev)
        if "mean_contact_duration" in ev:
            row["tDEM_over_tc"] = ev["mean_contact_duration"] / mat.contact_time
        self.rows.append(row)
        nb = profile_bins(SimpleNamespace(box_length=float(p.box[1]), material=SimpleNamespace(d=mat.d)))
        b = np.minimum((p.x[:, 1] / p.box[1] * nb).astype(np.int64), nb - 1)
        cnt = np.bincount(b, minlength=nb)
        with np.errstate(invalid="ignore", divide="ignore"):
            # slab means of v_x less the mean of all (a Galilean shift: LAMMPS' profile is gdot (y − y_lo))
            u = p.v[:, 0] - float(np.average(p.v[:, 0], weights=p.mass))
            self.profiles.append(np.bincount(b, weights=u, minlength=nb) / np.where(cnt > 0, cnt, np.nan))
        self.box = p.box.copy()
        self.n = p.n

    def _log_window(self, t_from: float, t_to: float) -> dict:
        """The log's thermo columns (its own units) averaged over the window: block means ± standard errors.

        The rows are those in the window of every run of the log (a step repeated at a run boundary once),
        over the columns all those runs print; a log whose steps do not cover the window says so in a note.
        """
        timed = []
        for th in self.log_facts.get("thermo", []):
            if self.clock is not None:  # exact, where the printed Time is rounded
                t = self.clock.times(th["Step"])
                known = np.isfinite(t)  # rows before the log's first timestep command have no known time
                if known.any():
                    timed.append(({c: a[known] for c, a in th.items()}, t[known]))
            elif "Time" in th:
                timed.append((th, th["Time"] * self.units.time))
        if not timed:
            return {"note": "the thermo tables have neither Time nor Step with a known time step: not averaged"}
        eps = 1e-9 * max(abs(t_to), abs(t_from))
        span = [f"steps {th['Step'][0]:.0f}-{th['Step'][-1]:.0f} (t = {t[0]:.6g} to {t[-1]:.6g} s)" for th, t in timed]
        window = f"the window {t_from:.6g} s <= t <= {t_to:.6g} s"
        if self.clock is not None and self.clock.single is not None:
            window += f" (steps {t_from / self.dt:.0f}-{t_to / self.dt:.0f})"
        used = [(th, (t >= t_from - eps) & (t <= t_to + eps)) for th, t in timed]
        used = [(th, sel) for th, sel in used if sel.any()]
        out: dict = {"rows": 0, "units": self.log_facts.get("units", "si"), "runs": span, "mean": {}, "stderr": {}}
        if not used:
            out["note"] = f"the log's thermo rows ({', '.join(span)}) do not cover {window}: not averaged"
            return out
        if min(t[0] for _, t in timed) > t_from + eps or max(t[-1] for _, t in timed) < t_to - eps:
            out["note"] = (f"the log's thermo rows ({', '.join(span)}) cover only part of {window}: averaged over "
                           "the rows in it")
        names = [c for c in used[0][0] if all(c in th for th, _ in used)]
        if any(set(th) != set(names) for th, _ in used):
            out["left_out"] = sorted(set().union(*(th for th, _ in used)) - set(names))
        cols: dict = {c: [] for c in names}
        last = None
        for th, sel in used:
            keep = sel & (th["Step"] != last)  # the last step of the run before, printed again
            for c in names:
                cols[c].append(th[c][keep])
            last = th["Step"][sel][-1]
        bad = {}
        for c in names:
            values = np.concatenate(cols[c])
            finite = np.isfinite(values)
            if not finite.all():  # LAMMPS prints nan or inf where a compute has no value
                bad[c] = int((~finite).sum())
            m, se, _ = block_average(values[finite])
            out["mean"][c], out["stderr"][c] = m, se
        out["rows"] = int(sum(a.size for a in cols["Step"]))
        if bad:
            out["non_finite_rows"] = bad
            said = ", ".join(f"{c} ({k} of {out['rows']})" for c, k in bad.items())
            out["note"] = ((out["note"] + "; ") if "note" in out else "") + (
                f"rows of nan or inf in {said} are left out of those columns' means")
        return out

    def _check_spacing(self, trajectory, t: np.ndarray, sel: np.ndarray, detected: bool) -> None:
        """Refuse frames of the window (``sel``; every frame for a detected window, which MSER scans) that are
        not evenly spaced in time (:data:`SPACING_RTOL`), naming the frames where the spacing changes."""
        idx = np.nonzero(sel)[0]
        parts = even_stretches(t[idx])
        if len(parts) == 1:
            return

        def at(k: int) -> str:
            step = self.steps[k]
            return f"frame {k} (" + (f"step {step}, " if step is not None else "") + f"t = {t[k]:.6g} s)"

        changes = [idx[first] for first, _ in parts[1:]]
        said = "; ".join(f"{at(k)}: {t[k] - t[k - 1]:.6g} s before, {t[k + 1] - t[k]:.6g} s after"
                         for k in changes[:3])
        more = f" and {len(changes) - 3} more" if len(changes) > 3 else ""
        first, last = max(parts, key=lambda p: p[1] - p[0])
        a, b = idx[first], idx[last]
        what = ("the frames" if detected else
                f"the frames of the window {float(t[idx[0]]):.6g} s <= t <= {float(t[idx[-1]]):.6g} s")
        uses = ("the block averages and the steady-window detection (MSER) weigh every frame alike"
                if detected else "the block averages weigh every frame alike")
        raise TrajectoryError(
            f"{trajectory}: {what} are not evenly spaced in time: the spacing changes at {said}{more}; {uses}, which "
            f"needs frames evenly spaced (to {100 * SPACING_RTOL:g} %): give a window of evenly spaced frames with "
            f"t_from and t_to (--t-from, --t-to), e.g. the longest, --t-from {float(t[a])!r} --t-to {float(t[b])!r} "
            f"({b - a + 1} frames)")

    def finish(self, trajectory, out, t_from, t_to, tolerance) -> Analysis:
        from .compare import compare_models, write_comparison

        order = SERIES_COLUMNS + EXTRA_COLUMNS + SHEAR_COLUMNS + ("phi",)
        present = set().union(*self.rows)
        cols = tuple(c for c in order if c in present)
        series = Series(cols)
        for r in self.rows:
            series.append(r)
        t = series["t"]
        if np.any(np.diff(t) <= 0):
            k = int(np.nonzero(np.diff(t) <= 0)[0][0]) + 1
            raise TrajectoryError(f"{trajectory}, frame {k}: time {t[k]:.6g} s does not increase (frame before: "
                                  f"{t[k - 1]:.6g} s)")
        detected = t_from is None and t_to is None
        if detected:
            self._check_spacing(trajectory, t, np.ones(t.size, dtype=bool), detected)
            start, steady = mser_start(series["T_k"])
            mser_found = steady
            trend = None
            if not steady and len(t) >= 4 * MSER_BATCH:
                trend = trend_test(series["T_k"])
                steady = not trend["significant"]
            t_from = float(t[start])
            t_to = float(t[-1])
        else:
            steady = mser_found = trend = None
            t_from = float(t[0]) if t_from is None else float(t_from)
            t_to = float(t[-1]) if t_to is None else float(t_to)
        sel = (t >= t_from) & (t <= t_to)
        if not sel.any():
            raise ParameterError(f"the window {t_from:g} s <= t <= {t_to:g} s holds no frame (frames span "
                                 f"{t[0]:g} to {t[-1]:g} s)")
        if not detected:
            self._check_spacing(trajectory, t, sel, detected)
        mean, stderr = {}, {}
        for c in cols:
            if c == "t":
                continue
            m, se, _ = block_average(series[c][sel])
            mean[c], stderr[c] = m, se
        mat = self.material
        rate = float(np.mean(np.asarray(self.rates)[sel]))
        summary: dict = {
            "window": {"t_from": t_from, "t_to": t_to, "n_samples": int(sel.sum()),
                       "chosen": ("given" if not detected else "detected (MSER on T_k)" if mser_found
                                  else "second half (MSER on T_k found no start; no significant trend)" if steady
                                  else "not detected (MSER on T_k)"),
                       **({"steady": steady} if detected else {}),
                       **({"trend": trend} if detected and trend is not None else {})},
            "mean": mean, "stderr": stderr,
            "events": self.events.summary(sel),
            "reference": {"t_c": mat.contact_time, "H": mat.H, "H_exact": mat.H_exact},
            "input": {"trajectory": str(trajectory), "frames": len(self.rows), "n_particles": self.n,
                      "box": self.box.tolist(), "units": self.units_name,
                      "scales_SI": {"length": self.units.length, "mass": self.units.mass, "time": self.units.time},
                      "material": mat.as_dict(), "clip_attractive": bool(self.law.get("clip_attractive", False)),
                      "polydispersity": self.poly,
                      "contact_stress": ("per-atom stress columns" if self.stress_columns else
                                         "LSD normal law on the frame's overlaps and velocities" if mat.mu == 0 else
                                         "absent (friction: the tangential forces are not in the frames)")},
            "shear": {"shear_rate": rate, "source": self.rate_source,
                      "convention": "c = v - gdot (y - L_y/2) x, mean of c removed; tau = -P_xy"},
        }
        if rate != 0:
            summary["shear"]["tilt_lag"] = self.tilt_lag
            summary["shear"]["image_offset"] = (
                "xy, the frame's box tilt" if not self.tilt_lag else
                f"xy - min(n, {self.tilt_lag}) gdot L_y dt at step n, xy the frame's box tilt")
            if not self.tilt_lag and not self.sskt_columns and (self.log_facts or self.fmt == "lammps"):
                why = ("a LAMMPS log is given" if self.log_facts else "a LAMMPS dump without the vx_pec columns that "
                       "sskt's built-in engine writes under shear")
                summary["shear"]["tilt_note"] = (
                    f"the image offset across the y boundary is the frames' box tilt xy ({why}); if the frames are "
                    "from LAMMPS fix deform, its forces and its own measurements at step n > 0 used the tilt of step "
                    "n - 1, xy - gdot L_y dt, and the contacts across that boundary, T_e and the contact stress can "
                    "differ from LAMMPS' own: tilt_lag = 1 (--tilt-lag 1) measures with that offset "
                    "(docs/guide/lammps.md)")
        if detected and not steady and len(t) < 4 * MSER_BATCH:
            summary["window"]["note"] = (f"{len(t)} frames are too few to detect a steady state (at least "
                                         f"{4 * MSER_BATCH}): the whole record is averaged")
        elif detected and not steady:
            summary["window"]["note"] = (
                f"no steady state detected: T_k trends over the whole record (its slope over the frames: t = "
                f"{trend['t']:.3g}, beyond +-{trend['critical']:.3g} at 95 %); the means are over the second half "
                "and the model comparison holds at the mean state only")
        elif detected and not mser_found:
            summary["window"]["note"] = (
                f"MSER on T_k found no steady start in the first half of the record, but T_k shows no significant "
                f"trend (its slope over the frames: t = {trend['t']:.3g}, within +-{trend['critical']:.3g} at "
                "95 %): taken as steady, the means are over the second half")
        if rate != 0 and sel.sum() >= 2:
            sign = 1.0 if rate > 0 else -1.0  # the linearity test is written for gdot > 0
            prof = profile_test(sign * np.array(self.profiles)[sel], abs(rate), float(self.box[1]))
            summary["shear"]["profile"] = prof
            if not prof["linear"]:
                slope = prof["slope_over_shear_rate"]
                why = (f"its slope is {slope:.2g} γ̇, as if the x velocities of the frames were peculiar already (T_k "
                       "is of v − γ̇ (y − L_y/2) x̂ with v the lab-frame velocity)" if abs(slope) < 0.5 else
                       "shear banding, or a flow that is not simple shear")
                summary["shear"]["note"] = (
                    f"the velocity profile is not the imposed u_x = γ̇ (y − L_y/2) (largest slab deviation "
                    f"{prof['max_deviation_over_gdotL']:.2g} γ̇ L_y): {why}; T_k and p_kin then include the difference")
        check = stderr_check(series, cols, sel)
        named = [c for c in STDERR_SHOWN if c in check["lower_bound"]]
        if named:
            worst = min(check["n_effective"][c] for c in named)
            nsel = int(sel.sum())
            check["note"] = (
                f"the standard errors of {', '.join(named)} can be low: " + (
                    f"the window holds {nsel} frames, too few to tell whether they are correlated (at least "
                    f"{N_EFF_MIN})" if nsel < N_EFF_MIN else
                    f"the frames are correlated over a time comparable to the window (as few as {worst:.3g} "
                    f"effectively independent frames of {nsel}, fewer than {N_EFF_MIN}), too long for the block "
                    "averages to reach") +
                "; widen the window or give a longer run (closer frames add nothing once they are correlated)")
        summary["stderr_check"] = check
        if self.incomplete is not None:
            summary["input"]["incomplete_last_frame"] = self.incomplete
            summary["input"]["frames_note"] = (
                f"{len(self.rows)} complete frames read; the last frame of the file is incomplete and left out "
                f"({self.incomplete})")
        if self.poly > 0.01:
            summary["input"]["note"] = (f"polydisperse ({100 * self.poly:.1f} % spread of d): the models are for "
                                        "monodisperse spheres of the mean diameter")
        if self.log_facts:
            summary["log_thermo"] = self._log_window(t_from, t_to)
        rows = compare_models(mat, mean.get("phi", math.nan), mean["T_k"], stderr["T_k"], mean, stderr,
                              rate, tolerance)
        summary["models"] = {"state": {"phi": mean.get("phi"), "T_k": mean["T_k"], "T_k_stderr": stderr["T_k"],
                                       "shear_rate": rate}, "tolerance": tolerance}
        # the measurements are made by sskt's own kernels: the builtin backend, at the running version
        summary[PROVENANCE_KEY] = provenance(self.case.to_dict() if self.case is not None else None, backend="builtin")
        st = Path(trajectory).stat()
        summary["input"]["file"] = {"bytes": st.st_size, "modified": st.st_mtime}
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            series.to_csv(out / "series.csv")
            write_json(out / "summary.json", summary)
            header = {"phi": mean.get("phi"), "T_k [m^2/s^2]": mean["T_k"], "shear_rate [1/s]": rate,
                      **mat.as_dict(), "window": f"{t_from:g} s <= t <= {t_to:g} s", "trajectory": str(trajectory)}
            write_comparison(out, rows, header)
            write_json(out / "comparison.json", {"state": summary["models"]["state"], "rows": rows})
        return Analysis(series=series, summary=summary, comparison=rows)
