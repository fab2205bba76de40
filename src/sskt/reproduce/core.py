"""Machinery shared by the recipes: registry, run context, DEM and flow adapters, statistics, output.

A *recipe* reproduces one figure or table of the paper. It is a function ``recipe(ctx) -> dict``
registered with :func:`recipe`; the dict it returns becomes ``result.json`` in its folder, next to
the PNG, the CSV of every plotted point and the resolved DEM cases (``cases/*.toml``). The dict has
the keys of :data:`RESULT_KEYS`; ``claims`` holds one row per claim of the paper (see :func:`claim`).

DEM runs go through :meth:`Context.dem`, which calls the built-in engine ``sskt.dem.run`` (contract:
``run(case, *, out, progress) -> Result`` with ``Result.series`` holding the columns of
:data:`SERIES_COLUMNS`, SI units) for periodic and sheared (Lees–Edwards) cases alike, and caches each
run by the hash of its resolved case, its backend and the DEM engine's source digest (an edited engine
re-runs), so recipes that share a run (figs 2–5 share the e = 1 gases) do it once and ``all`` is
resumable.

Every claim row carries its measured value, the standard error of the kind it names, its threshold and
a three-way verdict (:mod:`sskt.reproduce.stats`). Every ``result.json`` carries the provenance block
of :mod:`sskt.provenance`, and each of its DEM runs the hash of its resolved case.
"""

from __future__ import annotations

import csv
import functools
import importlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import provenance
from .._atomic import atomic_open, save_figure_atomic, write_atomic
from .._jsonable import jsonable
from .._validate import ParameterError

#: the sizes a recipe runs at (``Context.size``): "quick" (``--quick``), "full" (the paper's sizes,
#: ``--full``) and "tiny", smaller than quick, for the tests
SIZES = ("tiny", "quick", "full")

#: columns of the DEM series (the engine's contract), SI units
SERIES_COLUMNS = (
    "t", "T_k", "T_e", "T_g", "E_kin", "E_el", "n_contacts", "contacts_per_particle", "collision_rate",
    "binary_fraction", "mean_contact_duration", "p_kin", "p_col", "p", "tau_xy",
)

#: keys every result.json has
RESULT_KEYS = ("recipe", "title", "size", "status", "choices", "metrics", "claims", "figures", "missing", "runtime_s")

from .stats import (  # noqa: F401  (re-exported: the recipes' vocabulary)
    ERR_BLOCKS, ERR_COUNT, ERR_JACKKNIFE, ERR_NONE_MODELS, ERR_NONE_QUOTED, ERR_RATIO, ERR_SEEDS, FAILS, HOLDS, TESTS,
    UNDECIDED, UNTESTED, VERDICTS, Sample, derive, judge, margin, mean_se, rms)


# ---------------------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class Recipe:
    """A registered recipe: its id and title, the function that makes its result, the recipes whose
    ``result.json`` it reads (``needs``) and the DEM runs it makes (``runs``)."""

    id: str
    title: str
    func: Callable[["Context"], dict]
    needs: tuple[str, ...] = ()  # recipes whose result.json this one reads
    runs: Callable[["Context"], list[tuple[dict, str]]] | None = None  # its DEM runs: (case dict, tag)


#: recipe id -> :class:`Recipe`, filled as the recipe modules are imported (:func:`recipe`);
#: :func:`~sskt.reproduce.runner.recipe_ids` imports them all
RECIPES: dict[str, Recipe] = {}


def recipe(id: str, title: str, needs: tuple[str, ...] = (), runs: Callable | None = None):
    """Register ``func(ctx) -> dict`` as the recipe ``id``.

    ``runs(ctx) -> [(case_dict, tag), ...]`` lists the DEM runs ``func`` asks :meth:`Context.dem` for,
    so that they can be run ahead, side by side in worker processes (:func:`prefetch`), before
    ``func`` reads them from the cache.
    """

    def deco(func):
        RECIPES[id] = Recipe(id, title, func, tuple(needs), runs)
        return func

    return deco


# ---------------------------------------------------------------------------------------- statistics
def block_mean(x, n_blocks: int = 8) -> tuple[float, float]:
    """Mean and its standard error from ``n_blocks`` consecutive blocks (correlated samples).

    .. math:: \\bar x = \\frac1n\\sum_i x_i, \\qquad \\mathrm{SE} = \\frac{s(\\bar x_b)}{\\sqrt B}\\ \\text{(equal blocks)}

    The same blocks and estimator as the claims' errors (:meth:`Sample.from_series` and
    :func:`~sskt.reproduce.stats.mean_se`, the delete-one-block jackknife), so that a CSV's value ± error
    is the one a claim judges. NaNs are dropped; with fewer than 2 samples the error is NaN.
    """
    return mean_se(Sample.from_series({"x": x}, n_blocks), "x")


def seed_mean(values) -> tuple[np.ndarray, np.ndarray]:
    """Mean over independent seeds (axis 0) and its standard error (NaN with one seed)."""
    a = np.asarray(values, dtype=float)
    mean = a.mean(axis=0)
    if a.shape[0] < 2:
        return mean, np.full_like(mean, np.nan)
    return mean, a.std(axis=0, ddof=1) / math.sqrt(a.shape[0])


def rel_err(model, dem) -> float:
    """Relative error (model − DEM)/DEM of a scalar, as a float."""
    return float((model - dem) / dem)


def rms_rel_err(model, dem) -> float:
    """Root-mean-square relative error of a model curve against DEM points."""
    model, dem = np.asarray(model, float), np.asarray(dem, float)
    ok = np.isfinite(model) & np.isfinite(dem) & (dem != 0)
    return float(np.sqrt(np.mean(((model[ok] - dem[ok]) / dem[ok]) ** 2))) if ok.any() else math.nan


def fnum(x, digits: int = 3) -> str:
    """A number for tables: ``digits`` significant digits, 'n/a' for None/NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}"


def pm(x, err, digits: int = 3) -> str:
    """'x ± err' with the error to 2 significant digits (or just x when there is no error)."""
    if err is None or not math.isfinite(err):
        return fnum(x, digits)
    return f"{fnum(x, digits)} ± {err:.2g}"


def criterion_text(test: str, threshold: float, unit: str = "", center: float = 0.0) -> str:
    """'holds if |value| < 5 %'-style text of a test (see :data:`sskt.reproduce.stats.TESTS`)."""
    def num(x):
        return f"{x:g}{(' ' + unit) if unit else ''}"

    lhs = "value" if center == 0 else f"value − {center:g}"
    if test.startswith("|x|"):
        lhs = f"|{lhs}|"
    return f"holds if {lhs} {test[-1]} {num(threshold)}"


def claim(id: str, statement: str, paper: str, *, quantity: str, measured: float | None, error: float | None,
          error_kind: str, test: str, threshold: float, unit: str = "", center: float = 0.0, note: str = "",
          verdict: str | None = None, criterion: str | None = None) -> dict:
    """One row of the claims table: the paper's claim, the number that judges it, its error and verdict.

    ``quantity`` says what ``measured`` is (in ``unit``); ``error`` is its standard error, of the kind
    ``error_kind`` names (one of the ``ERR_*`` texts of :mod:`sskt.reproduce.stats`). The verdict is
    :func:`~sskt.reproduce.stats.judge` of ``test`` against ``threshold``: "holds", "does not hold",
    or "undecided" when the threshold lies within two standard errors of the value (also when a
    statistical error was expected and could not be estimated); "not measured" without a value.
    Claims judged by counting (``error_kind`` :data:`~sskt.reproduce.stats.ERR_COUNT`) pass their
    ``verdict`` and the ``criterion`` text that states how it was reached.
    """
    if test not in TESTS:
        raise ValueError(f"claim {id}: test {test!r} is unknown: choose one of {', '.join(TESTS)}")
    measured, error = _finite_or_none(measured), _finite_or_none(error)
    if verdict is None:
        verdict = judge(measured, error, test, threshold, center=center, needs_error=not error_kind.startswith("none"))
    elif verdict not in VERDICTS:
        raise ValueError(f"claim {id}: verdict {verdict!r} is not one of {VERDICTS}")
    if measured is None:
        verdict = UNTESTED
    return {
        "id": id, "statement": statement, "paper": paper, "quantity": quantity, "measured": measured,
        "error": error, "unit": unit, "error_kind": error_kind, "test": test, "threshold": float(threshold),
        "center": float(center), "criterion": criterion or criterion_text(test, threshold, unit, center),
        "margin_se": margin(measured, error, test, threshold, center), "verdict": verdict, "note": note,
    }


def not_measured(id: str, statement: str, paper: str, quantity: str, why: str, *, test: str = "|x|<",
                 threshold: float = 0.0, unit: str = "", error_kind: str = ERR_BLOCKS, criterion: str | None = None) -> dict:
    """A claim row for a claim that this run could not measure (``why`` says what was missing)."""
    return claim(id, statement, paper, quantity=quantity, measured=None, error=None, error_kind=error_kind,
                 test=test, threshold=threshold, unit=unit, note=why, criterion=criterion)


def by_g0(rows: dict[str, dict]) -> dict:
    """One claim evaluated under several g0 (``{g0 name: claim row}``): the first row, with the
    measured value, error and verdict of every g0 under ``"by_g0"``."""
    first = dict(next(iter(rows.values())))
    first["by_g0"] = {name: {k: r[k] for k in ("measured", "error", "verdict", "margin_se")} for name, r in rows.items()}
    return first


def _finite_or_none(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


# ---------------------------------------------------------------------------------------- adapters
def flows_function(name: str) -> Callable:
    """``sskt.flows.<name>``: the flow solver a recipe draws its theory curves from."""
    return getattr(importlib.import_module("sskt.flows"), name)


def dem_engine() -> Callable:
    """The built-in DEM engine's ``run``."""
    return importlib.import_module("sskt.dem").run


def cache_key(case_dict: dict, backend: str) -> str:
    """Folder name of a DEM run in the cache: the first 16 hex digits of the provenance case hash of
    the case together with its backend and the DEM engine's source digest."""
    return provenance.case_hash({**case_dict, "_backend": backend, "_engine": _engine_version()})[:16]


def _series_to_arrays(series) -> dict[str, np.ndarray]:
    if not isinstance(series, dict) and hasattr(series, "columns"):  # sskt.dem.run.io.Series or a DataFrame
        series = {c: series[c] for c in series.columns}
    return {str(k): np.asarray(v, dtype=float) for k, v in dict(series).items()}


# ---------------------------------------------------------------------------------------- context
@dataclass
class Context:
    """Where and how large a recipe runs; hands out cached DEM runs."""

    out: Path  # the recipe's folder
    size: str = "quick"
    cache: Path | None = None  # shared DEM run cache (default: <out>/../_dem)
    progress: bool = False
    log: Callable[[str], None] = print
    engine: Callable | None = None  # override of sskt.dem.run (tests)
    options: dict = field(default_factory=dict)  # recipe options (``g0`` of the shear recipes)
    dem_runs: list = field(default_factory=list)
    dem_seconds: float = 0.0  # DEM seconds this invocation ran for the recipe
    declared: set | None = None  # cache keys of the runs given to prefetch
    undeclared: list = field(default_factory=list)  # tags of runs asked for but not given to prefetch

    def __post_init__(self):
        if not isinstance(self.size, str) or self.size not in SIZES:  # before any folder is made
            raise ParameterError(f"size = {self.size!r} is unknown: choose one of {', '.join(SIZES)}")
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)
        if self.cache is None:
            self.cache = self.out.parent / "_dem"
        self.cache = Path(self.cache)

    def pick(self, **by_size):
        """The value for this run size: ``ctx.pick(tiny=.., quick=.., full=..)`` (tiny falls back to quick)."""
        if self.size in by_size:
            return by_size[self.size]
        if self.size == "tiny" and "quick" in by_size:
            return by_size["quick"]
        raise KeyError(f"no value for size {self.size!r}")

    def dem(self, case_dict: dict, tag: str, events: bool = False) -> dict[str, np.ndarray]:
        """Run (or load from the cache) one DEM case; returns its series as column → array (SI).

        The resolved case is written to ``<recipe>/cases/<tag>.toml``; the run's entry in
        ``dem_runs`` records its tag, cache key, the provenance hash of the resolved case, backend,
        size and wall time. ``events`` is kept for callers that need contact events (the built-in engine
        always records them). A run that :func:`prefetch` made is read from the cache.
        """
        from ..dem import case_from_dict

        del events
        backend = self._backend
        key, folder, case_dict = _resolve(case_dict, backend, self.cache)
        if self.declared is not None and key not in self.declared:
            self.undeclared.append(tag)
        case = case_from_dict(case_dict, source=tag)
        (self.out / "cases").mkdir(exist_ok=True)
        write_atomic(self.out / "cases" / f"{tag}.toml", case.to_toml())
        if not _is_cached(folder, self.log):
            meta = run_into_cache(case_dict, tag, folder, backend, engine=self.engine, progress=self.progress)
            self.log(_run_line(meta))
            self.dem_seconds += meta["wall_s"]
        meta = json.loads((folder / "meta.json").read_text())
        data = dict(np.load(folder / "series.npz"))
        self.dem_runs.append({"tag": tag, "key": key, **meta})
        return data

    @property
    def _backend(self) -> str:
        return "injected" if self.engine is not None else "builtin"

    def prefetch(self, runs: list[tuple[dict, str]], jobs: int | None = None) -> None:
        """Run ahead, side by side, the DEM runs of ``runs`` not in the cache yet (:func:`prefetch`);
        :meth:`dem` then reads them. Later :meth:`dem` calls for runs not listed here are noted in
        ``undeclared``."""
        self.declared = {_resolve(c, self._backend, self.cache)[0] for c, _ in runs}
        self.dem_seconds += prefetch(runs, self.cache, jobs=jobs, log=self.log, engine=self.engine)


# ---------------------------------------------------------------------------------------- DEM runs side by side
def _resolve(case_dict: dict, backend: str, cache: Path) -> tuple[str, Path, dict]:
    """(cache key, cache folder, case dict with that folder as its output folder) of one DEM run."""
    case_dict = json.loads(json.dumps(case_dict))  # deep copy, plain types
    # the same case on another engine, or on another version of the engine, is another run: an
    # upgraded or edited DEM never silently reuses series made by the old one
    key = cache_key(case_dict, backend)
    folder = Path(cache) / key
    case_dict.setdefault("output", {})["folder"] = str(folder)
    return key, folder, case_dict


#: keys of a cache entry's meta.json (:func:`run_into_cache`)
META_KEYS = ("wall_s", "n_particles", "n_steps", "tag", "backend", "case_hash", "sskt")


def cache_problem(folder: Path) -> str | None:
    """What is wrong with the cache entry ``folder`` (None: it holds a finished run): ``meta.json``
    unreadable or lacking a key, ``series.npz`` unreadable, truncated or without the time column, or
    its columns of unequal length. (The folder's name is the key of its case, backend and engine.)"""
    meta_path, series_path = folder / "meta.json", folder / "series.npz"
    if not meta_path.is_file():
        return "no meta.json"
    if not series_path.is_file():
        return "no series.npz"
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError) as exc:
        return f"meta.json is unreadable ({type(exc).__name__}: {exc})"
    if not isinstance(meta, dict) or any(k not in meta for k in META_KEYS):
        return "meta.json lacks " + ", ".join(k for k in META_KEYS if not isinstance(meta, dict) or k not in meta)
    try:
        with np.load(series_path) as npz:
            lengths = {name: npz[name].shape for name in npz.files}
    except Exception as exc:  # noqa: BLE001  (a torn zip, a bad member: the entry is run again)
        return f"series.npz is unreadable ({type(exc).__name__}: {exc})"
    if "t" not in lengths:
        return "series.npz lacks the time column t"
    if len({shape for shape in lengths.values()}) != 1 or len(lengths["t"]) != 1:
        return "series.npz holds columns of unequal lengths"
    return None


def _is_cached(folder: Path, log: Callable[[str], None] | None = None) -> bool:
    """Whether ``folder`` holds a finished run; a damaged entry is logged and its meta.json removed, so
    that the run is made again."""
    if not (folder / "meta.json").exists() and not (folder / "series.npz").exists():
        return False
    problem = cache_problem(folder)
    if problem is None:
        return True
    if log is not None:
        log(f"    DEM cache {folder}: {problem}: run again")
    (folder / "meta.json").unlink(missing_ok=True)
    return False


def _run_line(meta: dict) -> str:
    return (f"    DEM {meta['tag']} ({meta['backend']}): N = {meta['n_particles']}, {meta['n_steps']} steps, "
            f"{meta['wall_s']:.1f} s")


def run_into_cache(case_dict: dict, tag: str, folder: str | Path, backend: str = "builtin", *,
                   engine: Callable | None = None, progress: bool = False, threads: int | None = None) -> dict:
    """Run one DEM case (its dict as :func:`_resolve` returns it) into its cache folder and return its
    ``meta``: wall time [s], N, steps, tag, backend, case hash, sskt version.

    ``series.npz``, ``case.toml`` and ``meta.json`` are each written atomically, ``meta.json`` last: a
    folder with both ``series.npz`` and ``meta.json`` holds a finished run. ``threads``: Numba threads
    of the built-in engine (default: the case's).
    """
    from ..dem import case_from_dict

    folder = Path(folder)
    case = case_from_dict(case_dict, source=tag)
    t0 = time.perf_counter()
    if engine is not None:
        result = engine(case, out=folder, progress=progress)
    else:
        result = dem_engine()(case, out=folder, progress=progress, threads=threads)
    wall = time.perf_counter() - t0
    data = _series_to_arrays(result.series)
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(folder / "series.npz", writer=lambda fh: np.savez_compressed(fh, **data))
    meta = {"wall_s": wall, "n_particles": case.system.n_particles, "n_steps": case.n_steps, "tag": tag,
            "backend": backend, "case_hash": provenance.case_hash(case), "sskt": provenance.sskt_version()}
    write_atomic(folder / "case.toml", case.to_toml())
    write_atomic(folder / "meta.json", json.dumps(meta))
    return meta


def _run_in_worker(case_dict: dict, tag: str, folder: str, threads: int) -> dict:
    """:func:`run_into_cache` on the built-in engine in a worker process of :func:`prefetch`."""
    return run_into_cache(case_dict, tag, folder, "builtin", threads=threads)


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds >= 90 else f"{seconds:.0f} s"


def run_cost(case) -> float:
    """Relative cost of a built-in run, to start the longest first: N × steps × (1 + φ g0_CS(φ)),
    the last factor standing for the contacts each particle has to check (Carnahan–Starling g0)."""
    phi = case.system.phi
    g0 = (1 - phi / 2) / (1 - phi) ** 3
    return case.system.n_particles * case.n_steps * (1 + phi * g0)


def default_jobs() -> int:
    """Worker processes for side-by-side DEM runs: one per CPU."""
    return max(1, os.cpu_count() or 1)


def prefetch(runs: list[tuple[dict, str]], cache: Path, *, jobs: int | None = None, log: Callable[[str], None] = print,
             engine: Callable | None = None) -> float:
    """Run the DEM runs of ``runs`` (``(case_dict, tag)``) that ``cache`` lacks, ``jobs`` at a time in
    worker processes of one Numba thread each (CPUs / jobs), longest first; returns the sum of their
    wall times [s].

    The engine scales poorly with threads at the recipes' sizes (N ≈ 2000–3000: a second thread gains
    nothing on a gas and 1.4–1.55× on a dense sheared run), so independent runs side by side, one
    thread each, use the cores better. The kernels the runs
    need are compiled in this process (:func:`sskt.dem.run.compile.compile_kernels`), one boundary ×
    contact law after the other, while the workers run those compiled already: workers compiling the
    same kernel at once could corrupt Numba's cache. Nothing runs ahead with an injected
    ``engine``, with ``jobs`` = 1 or with one run to make: :meth:`Context.dem` runs those when asked. A
    run that fails is logged and left to :meth:`Context.dem`, which runs it again and records the error.
    """
    from ..dem import case_from_dict
    from ..dem.run.combination import combination
    from ..dem.run.compile import compile_kernels
    from ..dem.run.workers import run_in_workers, threads_per_worker

    jobs = default_jobs() if jobs is None else jobs
    if engine is not None or jobs <= 1:
        return 0.0
    todo: dict[str, tuple[dict, str, Path]] = {}
    for case_dict, tag in runs:
        key, folder, resolved = _resolve(case_dict, "builtin", cache)
        if key not in todo and not _is_cached(folder, log):
            todo[key] = (resolved, tag, folder)
    if len(todo) <= 1:
        return 0.0
    cases = {key: case_from_dict(c, source=tag) for key, (c, tag, _) in todo.items()}
    cost = {key: run_cost(case) for key, case in cases.items()}
    by_name: dict[str, list[str]] = {}
    for key in sorted(todo, key=lambda k: -cost[k]):  # longest first
        by_name.setdefault(combination(cases[key]), []).append(key)
    workers = min(jobs, len(todo))
    threads = threads_per_worker(workers)
    log(f"  DEM: {len(todo)} runs on {workers} worker processes, {threads} thread{'s' * (threads > 1)} each, "
        "longest first")
    order: list[str] = []
    t0 = time.perf_counter()
    state = {"done": 0, "wall": 0.0, "cost": 0.0, "total": sum(cost.values())}

    def tasks():
        # the kernels of the longest runs first; each combination's runs go to the workers as soon as
        # its kernels are in the cache, while this process compiles the next (one compiling process)
        for name, keys in by_name.items():
            compile_kernels([name], log=lambda line: log(f"    kernels {line} (loaded from the cache if compiled before)"),
                            threads=threads)
            for key in keys:
                order.append(key)
                case_dict, tag, folder = todo[key]
                yield case_dict, tag, str(folder), threads

    def done(i: int, meta, exc) -> None:
        state["done"] += 1
        if exc is None:
            state["wall"] += meta["wall_s"]
            state["cost"] += cost[order[i]]
        # what is left at the seconds per unit of cost of the runs so far, shared by the workers (a guide)
        left = state["wall"] / state["cost"] * (state["total"] - state["cost"]) / workers if state["cost"] else 0.0
        where = (f"[{state['done']}/{len(todo)}, {time.perf_counter() - t0:.0f} s"
                 + (f", about {_minutes(left)} left]" if state["done"] < len(todo) else "]"))
        if exc is None:
            log(f"{_run_line(meta)}  {where}")
        else:
            log(f"    DEM {todo[order[i]][1]} FAILED: {type(exc).__name__}: {exc} {where} (run again by its recipe)")

    def interrupted(unfinished: list[int]) -> None:
        log(f"  DEM: interrupted; {len(unfinished)} runs unfinished (finished ones are in {cache})")

    run_in_workers(_run_in_worker, tasks(), workers, done, interrupted)
    return state["wall"]


@functools.lru_cache(maxsize=1)
def _engine_version() -> str:
    """First 12 hex digits of the DEM package's source digest (:func:`sskt.dem._numba_cache.source_digest`)."""
    from ..dem._numba_cache import source_digest

    return source_digest()[:12]


# ---------------------------------------------------------------------------------------- output
def write_csv(path: Path, columns: dict[str, Any], header: dict[str, Any] | None = None) -> Path:
    """CSV of equal-length columns, the parameters first as ``# key = value`` lines (written atomically)."""
    path = Path(path)
    names = list(columns)
    cols = [np.atleast_1d(np.asarray(columns[n], dtype=object)) for n in names]
    n = max((len(c) for c in cols), default=0)
    with atomic_open(path, "w", newline="") as fh:
        for k, v in (header or {}).items():
            fh.write(f"# {k} = {v}\n")
        w = csv.writer(fh)
        w.writerow(names)
        for i in range(n):
            w.writerow([_cell(c[i]) if i < len(c) else "" for c in cols])
    return path


def _cell(x):
    if isinstance(x, (float, np.floating)):
        return "" if not np.isfinite(x) else f"{float(x):.8g}"
    return x


def write_json(path: Path, data: dict) -> Path:
    """Write ``data`` as indented JSON (NaN and infinities as null), atomically."""
    write_atomic(Path(path), json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")
    return Path(path)


def figure(ncols: int = 1, nrows: int = 1, size=(5.2, 4.0)):
    """A matplotlib figure (Agg backend) with ``nrows × ncols`` axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=(size[0] * ncols, size[1] * nrows), squeeze=False)
    return fig, axes


def save_figure(fig, path: Path) -> str:
    """Write ``fig`` to ``path`` (atomically, in the format of its suffix), close it; returns the file's name."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        save_figure_atomic(fig, path, dpi=110)
    finally:
        plt.close(fig)
    return Path(path).name


def unavailable_note(ax, text: str) -> None:
    """Write a note on an axis where there is no curve to draw (for example no DEM points at this size)."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=8, wrap=True,
            bbox={"facecolor": "#fff3cd", "edgecolor": "#c8a100"})
