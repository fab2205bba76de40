"""Parameter sweeps: a grid of DEM cases run in parallel worker processes, gathered into one table.

A sweep file (TOML)::

    [sweep]
    folder = "runs/phi-k-e"   # each case runs in folder/<case id>/; the table is folder/summary.csv
    workers = 2               # worker processes (concurrent.futures.ProcessPoolExecutor)
    backend = "builtin"       # or "lammps"
    np = 1                    # MPI ranks per case (lammps)

    [base]                    # the case every grid point starts from:
    case = "base.toml"        #   a case file (relative to the sweep file) ...
    [base.material]           #   ... and/or inline sections, which override it
    e = 0.9

    [grid]                    # dotted case keys -> lists of values; the sweep is their product
    "system.phi" = [0.1, 0.3, 0.5]
    "material.k" = [1e3, 1e4]
    "material.e" = [0.7, 0.9]

Every grid point is validated before anything runs. A case is *finished* when its folder holds a
``summary.json`` and a ``case.resolved.toml`` equal to the resolved case; finished cases are skipped, so an
interrupted sweep (Ctrl-C, a killed job) is continued by running the same command again: cases
that were running resume from their newest checkpoint (``[output] checkpoint_every``), or restart
from their beginning where they wrote none. A failing case is recorded (status ``failed`` and its
error) and does not stop the others. One sweep at a time writes a folder (it holds the folder's
``.sskt.lock``), and a case folder holding the finished run of another case (after an edit of
``[base]``, say) is refused before anything runs rather than overwritten. ``summary.csv`` is rewritten after every case: one
row per grid point with its id, status, grid values and every summary value.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import itertools
import json
import re
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

import click
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..._atomic import atomic_open
from ..._jsonable import jsonable
from ..._validate import ParameterError, read_toml, writable_folder
from .case import Case, case_from_dict
from .files import FolderBusy, FolderLock
from .init import packing_grid_bytes
from .limits import check_run
from .workers import run_in_workers, threads_per_worker

__all__ = ["SweepSpec", "SweepPoint", "load_sweep", "expand", "run_sweep", "sweep"]


class SweepSection(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)  # types as in case files: no coercion
    folder: str = Field(default="runs/sweep", min_length=1, description="sweep folder")
    workers: int = Field(default=1, ge=1, description="worker processes")
    backend: Literal["builtin", "lammps"] = "builtin"
    np: int = Field(default=1, ge=1, description="MPI ranks per case (lammps)")


@dataclass
class SweepPoint:
    """One grid point: its id, its grid values and its resolved case."""

    case_id: str
    values: dict[str, Any]
    case: Case
    folder: Path
    backend: str = "builtin"
    _hash: str | None = field(default=None, repr=False, compare=False)

    @property
    def case_hash(self) -> str:
        """The provenance hash of its case (worked out once: the table is rewritten after every case)."""
        if self._hash is None:
            from ...provenance import case_hash

            self._hash = case_hash(self.case)
        return self._hash


@dataclass
class SweepSpec:
    """A validated sweep: settings, the base case (as a dict) and the grid."""

    settings: SweepSection
    base: dict[str, Any]
    grid: dict[str, list]
    source: str = "sweep"
    root: Path = field(default_factory=Path.cwd)

    @property
    def folder(self) -> Path:
        f = Path(self.settings.folder)
        return f if f.is_absolute() else self.root / f


def _merge(a: dict, b: dict) -> dict:
    out = copy.deepcopy(a)
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def sweep_from_dict(data: dict, source: str = "sweep", root: Path | None = None) -> SweepSpec:
    """Validate a sweep read from TOML (see the module docstring)."""
    root = root or Path.cwd()
    unknown = set(data) - {"sweep", "base", "grid"}
    if unknown:
        raise ParameterError(f"{source}: unknown section(s) {sorted(unknown)} (expected [sweep], [base], [grid])")
    try:
        settings = SweepSection.model_validate(data.get("sweep", {}))
    except ValidationError as err:
        raise ParameterError(f"{source}: [sweep] " + "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors())) from None
    for name in ("sweep", "base", "grid"):
        if name in data and not isinstance(data[name], dict):
            raise ParameterError(f"{source}: {name} = {data[name]!r} must be a table [{name}], not a "
                                 f"{type(data[name]).__name__}")
    base_in = dict(data.get("base", {}))
    base: dict = {}
    if "case" in base_in:
        if not isinstance(base_in["case"], str):
            raise ParameterError(f"{source}: [base] case = {base_in['case']!r} must be a string (the path of a case "
                                 "file)")
        path = Path(base_in.pop("case"))
        path = path if path.is_absolute() else root / path
        base = read_toml(path, f"{source}: [base] case file")
    base = _merge(base, base_in)
    grid = data.get("grid", {})
    if not grid:
        raise ParameterError(f"{source}: [grid] is empty: give at least one 'section.key' = [values]")
    for key, vals in grid.items():
        if key.count(".") != 1:
            raise ParameterError(f"{source}: [grid] key {key!r} must be 'section.key' (e.g. 'system.phi')")
        sec = key.split(".")[0]
        if sec not in Case.model_fields:
            raise ParameterError(f"{source}: [grid] key {key!r}: [{sec}] is not a section of a case (choose one of "
                                 f"{', '.join(Case.model_fields)})")
        if key == "output.folder":
            raise ParameterError(f"{source}: [grid] key 'output.folder' cannot vary: each case runs in "
                                 "<[sweep] folder>/<case id>")
        if not isinstance(vals, list) or not vals:
            raise ParameterError(f"{source}: [grid] {key!r} must be a non-empty list of values")
        seen = set()
        for val in vals:  # a value twice would be one case run twice, into the same folder
            rep = json.dumps(val, sort_keys=True, default=str)
            if rep in seen:
                raise ParameterError(f"{source}: [grid] {key!r} lists {rep} more than once")
            seen.add(rep)
    return SweepSpec(settings=settings, base=base, grid=dict(grid), source=source, root=root)


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file."""
    path = Path(path)
    data = read_toml(path, "sweep file")
    return sweep_from_dict(data, source=str(path), root=path.parent.resolve())


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _case_id(values: dict[str, Any]) -> str:
    name = "_".join(f"{k.split('.')[1]}={_fmt(v)}" for k, v in values.items())
    name = re.sub(r"[^A-Za-z0-9=._+-]", "-", name)
    digest = hashlib.sha1(json.dumps(values, sort_keys=True, default=str).encode()).hexdigest()[:6]
    return f"{name}_{digest}"


def expand(spec: SweepSpec) -> list[SweepPoint]:
    """Every grid point as a validated case (errors name the grid point)."""
    keys = list(spec.grid)
    points = []
    for combo in itertools.product(*(spec.grid[k] for k in keys)):
        values = dict(zip(keys, combo))
        data = copy.deepcopy(spec.base)
        for k, v in values.items():
            sec, name = k.split(".")
            data.setdefault(sec, {})[name] = v
        cid = _case_id(values)
        folder = spec.folder / cid
        data.setdefault("output", {})["folder"] = str(folder)
        case = case_from_dict(data, source=f"{spec.source} [grid] point {cid}")
        points.append(SweepPoint(case_id=cid, values=values, case=case, folder=folder,
                                 backend=spec.settings.backend))
    first: dict[str, str] = {}
    for p in points:  # e.g. n_particles = 100 and 100.0: two folders, one case (a thread count alone may differ)
        d = p.case.model_dump()
        d["output"].pop("folder", None)
        key = json.dumps(d, sort_keys=True, default=str)
        if key in first:
            raise ParameterError(f"{spec.source}: [grid] points {first[key]} and {p.case_id} are the same case")
        first[key] = p.case_id
    return points


def _recorded_run(point: SweepPoint) -> tuple[Any, Case] | None:
    """The summary.json and resolved case of the run in the point's folder, or None where either is
    missing or unreadable (half-written or foreign: not a finished run)."""
    summ, case_file = point.folder / "summary.json", point.folder / "case.resolved.toml"
    if not (summ.is_file() and case_file.is_file()):
        return None
    try:
        return json.loads(summ.read_text()), case_from_dict(tomllib.loads(case_file.read_text()))
    except Exception:  # noqa: BLE001
        return None


def is_finished(point: SweepPoint) -> bool:
    """Finished: a readable summary.json and the same resolved case (thread count aside) in the folder."""
    found = _recorded_run(point)
    if found is None:  # run again
        return False
    summary, recorded = found
    run = summary.get("run") if isinstance(summary, dict) else None
    if isinstance(run, dict) and run.get("stopped_early"):  # a run stopped before its end (--stop-after)
        return False
    return _physics(recorded) == _physics(point.case) and _backend_of(summary) in (None, point.backend)


def _backend_of(summary) -> str | None:
    """The backend that made a summary (None where it does not say)."""
    run = summary.get("run") if isinstance(summary, dict) else None
    return run.get("backend") if isinstance(run, dict) else None


def _physics(case: Case) -> dict:
    """The resolved case without settings that do not change results (thread count, and the folder
    it ran in: a sweep folder moved elsewhere still holds its finished cases)."""
    d = case.model_dump()
    d["neighbor"].pop("threads", None)
    d["output"].pop("folder", None)
    return d


def _other_finished_case(point: SweepPoint) -> str | None:
    """What differs between this point's case and the finished run of another case its folder holds
    (None: the folder holds no finished run, or one of this case)."""
    found = _recorded_run(point)
    if found is None:  # not a readable finished run: nothing to keep
        return None
    summary, recorded = found
    from .checkpoint import case_difference

    diff = case_difference(point.case, recorded)
    backend = _backend_of(summary)
    if backend is not None and backend != point.backend:
        diff.append(f"backend ({point.backend} vs {backend})")
    return "; ".join(diff[:3]) + (f" and {len(diff) - 3} more" if len(diff) > 3 else "") if diff else None


def run_point(case_toml: str, folder: str, backend: str, np: int) -> dict:
    """Run one case in a worker process; returns its summary (default runner).

    A built-in run interrupted before (its folder holds a checkpoint of this case) resumes from its
    newest good checkpoint, ending with the files of the uninterrupted run; without a usable one
    the case runs from its beginning.
    """
    from .checkpoint import CURRENT, PREVIOUS, CheckpointError
    from .runner import run as dem_run  # the engine entry point, imported in the worker

    case = case_from_dict(tomllib.loads(case_toml))
    # the sweep checked every point's length before starting (run_sweep), so it is meant here
    kwargs: dict[str, Any] = {"out": folder, "progress": False, "confirm": True}
    if backend != "builtin":
        kwargs["backend"] = backend
        kwargs["backend_options"] = {"np": np}
    out = Path(folder)
    if backend == "builtin" and (out / "case.resolved.toml").is_file() and \
            ((out / CURRENT).is_file() or (out / PREVIOUS).is_file()):
        try:
            result = dem_run(case, resume=out, threads=case.neighbor.threads or None, **kwargs)
            return dict(result.summary)
        except (CheckpointError, ParameterError):  # no good checkpoint of this case: from the beginning
            pass
    result = dem_run(case, **kwargs)
    return dict(result.summary)


def _flatten(d: dict, prefix: str = "") -> dict:
    """Nested summary dicts as dotted scalar columns (``mean.T_k``, ``stderr.T_k``, ``run.wall_s``)."""
    out: dict = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out[key] = v
    return out


def _write_table(path: Path, points: list[SweepPoint], status: dict[str, dict]) -> None:
    rows = []
    for p in points:
        st = status.get(p.case_id, {"status": "pending"})
        row: dict[str, Any] = {"case_id": p.case_id, "status": st["status"]}
        row.update(p.values)
        summary = {k: v for k, v in (st.get("summary") or {}).items() if k != "units"}  # units: in summary.json
        for k, v in _flatten(summary).items():
            row.setdefault(k, v)
        if st.get("error"):
            row["error"] = st["error"]
        rows.append(row)
    cols = ["case_id", "status", *points[0].values.keys()] if points else ["case_id", "status"]
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    with atomic_open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, restval="")
        w.writeheader()
        w.writerows(rows)
    _write_meta(path.with_suffix(".json"), points, status, cols)


def _case_unit(key: str) -> str | None:
    """Unit of a case key ``section.name`` from the case schema's description ("... [m]")."""
    sec, _, name = key.partition(".")
    model = Case.model_fields.get(sec)
    fields = getattr(model.annotation, "model_fields", {}) if model is not None else {}
    desc = fields[name].description if name in fields else None
    m = re.search(r"\[([^\]]+)\]", desc or "")
    return m.group(1) if m else None


def _write_meta(path: Path, points: list[SweepPoint], status: dict[str, dict], cols: list[str]) -> None:
    """``summary.json`` beside ``summary.csv``: the provenance of the sweep, the unit of every column of
    the table, and each case's status and case hash."""
    from ...provenance import provenance
    from .columns import unit_of_key
    from .io import write_json

    units = {}
    for c in cols:
        u = unit_of_key(c) or _case_unit(c)
        if u is not None:
            units[c] = u
    cases = {p.case_id: {"status": status.get(p.case_id, {}).get("status", "pending"), "case_hash": p.case_hash}
             for p in points}
    write_json(path, {"provenance": provenance(backend=points[0].backend if points else "builtin"),
                      "units": units, "cases": cases})


def _worker_threads(case: Case, workers: int) -> Case:
    """Split the CPUs between workers unless the case fixes its thread count."""
    if case.neighbor.threads == 0 and workers > 1:
        case = case.model_copy(deep=True)
        case.neighbor.threads = threads_per_worker(workers)
    return case


def run_sweep(spec: SweepSpec, *, workers: int | None = None, runner: Callable[..., dict] | None = None,
              echo: Callable[[str], None] = lambda s: None, confirm: bool = False) -> list[dict]:
    """Run every unfinished grid point; returns one status dict per point (also in summary.csv).

    ``runner(case_toml, folder, backend, np) -> summary`` runs one case in a worker process (default
    :func:`run_point`); it must be picklable (a module-level function). Every point is checked as
    :func:`sskt.dem.run` would before any runs (a point longer than the step limit needs ``confirm``).
    """
    points = expand(spec)
    for p in points:
        try:
            check_run(p.case, confirm=confirm, backend=spec.settings.backend,
                      packing_bytes=packing_grid_bytes(p.case.system.n_particles, p.case.system.phi))
        except ParameterError as exc:
            raise ParameterError(f"{spec.source} [grid] point {p.case_id}: {exc}") from None
    workers = workers or spec.settings.workers
    if spec.settings.backend == "lammps":  # once, before any folder is made
        from ..lammps.deck import check_case
        from ..lammps.run import check_available

        try:
            check_available(spec.settings.np, workers=workers, what="[sweep] np")
            for p in points:
                check_case(p.case)
        except ParameterError as exc:
            raise ParameterError(f"{spec.source}: {exc}") from None
    writable_folder(spec.folder, f"{spec.source}: [sweep] folder")
    try:  # two sweeps writing one folder would run the same cases and overwrite each other's table
        lock = FolderLock(spec.folder)
    except FolderBusy as exc:
        holder = re.search(r"\(pid (\d+)\)", str(exc))
        raise FolderBusy(f"{spec.source}: [sweep] folder {spec.folder} is in use by another sweep"
                         f"{f' (pid {holder.group(1)})' if holder else ''}: wait for it to end, or set another "
                         "[sweep] folder") from None
    try:
        return _run_locked(spec, points, workers, runner, echo)
    finally:
        lock.release()


def _run_locked(spec: SweepSpec, points: list[SweepPoint], workers: int, runner: Callable[..., dict] | None,
                echo: Callable[[str], None]) -> list[dict]:
    for p in points:  # a finished run of another case (an edited [base], another sweep) is not overwritten
        diff = _other_finished_case(p)
        if diff is not None:
            raise ParameterError(f"{spec.source} [grid] point {p.case_id}: {p.folder} holds the finished run of "
                                 f"another case (this sweep vs that run: {diff}): move it away, or set another [sweep] folder")
    table = spec.folder / "summary.csv"
    runner = runner or run_point
    status: dict[str, dict] = {}
    todo = []
    for p in points:
        if is_finished(p):
            status[p.case_id] = {"status": "done", "summary": json.loads((p.folder / "summary.json").read_text())}
        else:
            todo.append(p)
    echo(f"sweep: {len(points)} cases, {len(points) - len(todo)} already finished, {len(todo)} to run on {workers} workers")
    _write_table(table, points, status)
    if not todo:
        return [status[p.case_id] | {"case_id": p.case_id} for p in points]
    if spec.settings.backend == "builtin" and runner is run_point and workers > 1:
        # the workers would compile the same kernels at once, which Numba's disk cache does not survive
        from .compile import compile_for

        echo("sweep: compiling the engine's kernels for these cases (loaded from the cache if compiled before)")
        compile_for([_worker_threads(p.case, workers) for p in todo], log=lambda line: echo(f"  kernels {line}"))
    tasks = []
    for p in todo:
        case = _worker_threads(p.case, workers)
        p.folder.mkdir(parents=True, exist_ok=True)
        tasks.append((case.to_toml(), str(p.folder), spec.settings.backend, spec.settings.np))
        status[p.case_id] = {"status": "queued"}

    t0, ended = time.perf_counter(), [0]

    def done(i: int, summary, exc) -> None:
        p = todo[i]
        ended[0] += 1
        where = f"[{ended[0]}/{len(todo)}, {time.perf_counter() - t0:.0f} s]"  # progress: cases ended, wall time
        if exc is None:  # as summary.json holds it (NaN as null): the table reads the same when read back
            status[p.case_id] = {"status": "done", "summary": jsonable(summary)}
            echo(f"  done   {p.case_id}  {where}")
        else:  # one failing case must not stop the sweep
            status[p.case_id] = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            echo(f"  FAILED {p.case_id}: {exc}  {where}")
        _write_table(table, points, status)

    def interrupted(unfinished: list[int]) -> None:
        for i in unfinished:
            status[todo[i].case_id] = {"status": "interrupted"}
        _write_table(table, points, status)

    run_in_workers(runner, tasks, workers, done, interrupted)
    return [status[p.case_id] | {"case_id": p.case_id} for p in points]


@click.command("sweep")
@click.argument("sweep_file", type=click.Path(dir_okay=False))
@click.option("--workers", type=click.IntRange(min=1), default=None, help="worker processes (default: [sweep] workers)")
@click.option("--dry-run", is_flag=True, help="list the cases and whether each is finished, run nothing")
@click.option("--yes", is_flag=True, help="run cases longer than the step limit (10^8 steps) without asking")
def sweep(sweep_file: str, workers: int | None, dry_run: bool, yes: bool) -> None:
    """Run a grid of DEM cases (SWEEP_FILE: [sweep], [base], [grid]); skips finished cases,
    continues after an interruption, gathers every summary into <folder>/summary.csv."""
    spec = load_sweep(sweep_file)
    if dry_run:
        for p in expand(spec):
            other = None if is_finished(p) else _other_finished_case(p)
            if other is not None:  # what the run would refuse
                click.echo(f"held   {p.case_id}  (its folder holds the finished run of another case: {other})")
                continue
            click.echo(f"{'done ' if is_finished(p) else 'to do'}  {p.case_id}  ({p.case.n_steps} steps)")
        return
    res = run_sweep(spec, workers=workers, echo=click.echo, confirm=yes)
    failed = [r for r in res if r["status"] == "failed"]
    click.echo(f"sweep: table in {spec.folder / 'summary.csv'}" + (f"; {len(failed)} failed" if failed else ""))
    if failed:  # after every other case has run: exit 1, naming the failed cases
        raise click.ClickException(
            f"{len(failed)} of {len(res)} sweep cases failed: " + "; ".join(f"{r['case_id']} ({r['error']})" for r in failed))
