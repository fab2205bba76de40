"""Running recipes: one into its folder, or all of them (resumable), then the report."""

from __future__ import annotations

import functools
import json
import os
import time
import traceback
from pathlib import Path
from typing import Callable

from .. import provenance
from .._validate import ParameterError, writable_folder
from .core import RECIPES, RESULT_KEYS, SIZES, Context, prefetch, write_json


def _load_all() -> None:
    from . import cooling, corrected, gas, shear  # noqa: F401  (registration)


#: the order of `all` (the paper's order; corrected last, it reads the others)
ORDER = ("fig1", "fig2a", "fig2b", "fig3", "fig4", "fig5", "table2", "fig6", "fig7", "fig8", "fig9", "h-exact", "corrected")


def recipe_ids() -> list[str]:
    """Every registered recipe id, in the order of `all` (:data:`~sskt.reproduce.runner.ORDER`), the recipe modules imported."""
    _load_all()
    return [r for r in ORDER if r in RECIPES] + [r for r in RECIPES if r not in ORDER]


def result_path(out: Path, rid: str) -> Path:
    return Path(out) / rid / "result.json"


#: options a recipe run accepts (``options`` of :func:`run_recipe`) and their allowed values
OPTIONS = {"g0": ("torquato", "chialvo-sundaresan")}


def check_options(options: dict | None) -> dict:
    """``options`` with every key and value checked against :data:`OPTIONS` (ParameterError naming it)."""
    if options is not None and not isinstance(options, dict):
        raise ParameterError(f"options = {options!r} must be a dict, e.g. {{'g0': 'torquato'}}")
    options = dict(options or {})
    for k, v in options.items():
        if k not in OPTIONS:
            raise ParameterError(f"option {k!r} is unknown: choose one of {', '.join(OPTIONS)}")
        if v not in OPTIONS[k]:
            raise ParameterError(f"option {k} = {v!r} is not allowed: choose one of {', '.join(OPTIONS[k])}")
    return options


def _check_call(out, size: str, jobs) -> Path:
    """Refuse a size, a ``jobs`` or an output folder that cannot work before any folder is made or any DEM
    run is started (ParameterError naming it); returns ``out`` as a Path, created."""
    if not isinstance(size, str) or size not in SIZES:
        raise ParameterError(f"size = {size!r} is unknown: choose one of {', '.join(SIZES)}")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ParameterError(f"jobs = {jobs!r}: must be a whole number >= 1 (DEM runs side by side)")
    if out is None or not isinstance(out, (str, os.PathLike)):
        raise ParameterError(f"out = {out!r} must be the path of a folder")
    return writable_folder(out, option="out")


def _check_recipe(rid) -> None:
    if rid not in RECIPES:
        raise ParameterError(f"recipe {rid!r} is unknown: choose one of {', '.join(recipe_ids())} or 'all'")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """First 12 hex digits of the digest of sskt's source (every module: the engine, the models, the
    recipes), recorded in each result.json: a result made by other code is made again."""
    from ..dem._numba_cache import source_digest

    return source_digest(Path(__file__).resolve().parents[1])[:12]


def _finished(out: Path, rid: str, size: str, options: dict) -> dict | None:
    """The recipe's result.json if it holds a finished run of this size and these options, made by
    this code (:func:`code_version`)."""
    path = result_path(out, rid)
    if not path.exists():
        return None
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):  # torn or foreign: the recipe runs again and replaces it
        return None
    if (isinstance(old, dict) and old.get("size") == size and old.get("status") != "error"
            and old.get("options", {}) == options and old.get("code") == code_version()):
        return old
    return None


def run_recipe(rid: str, out: str | Path, size: str = "quick", *, force: bool = False, progress: bool = False,
               log: Callable[[str], None] = print, engine=None, options: dict | None = None,
               jobs: int | None = None) -> dict:
    """Run one recipe into ``out/<rid>/`` and return its result dict (also written as result.json).

    A finished recipe (result.json of the same size and options present) is loaded, not re-run,
    unless ``force``. DEM runs are cached in ``out/_dem`` by case hash and shared between recipes.
    ``options``: ``{"g0": "torquato" | "chialvo-sundaresan"}``, the g0 the shear recipes (table2,
    fig7) show first (both are evaluated and shown side by side). result.json carries the provenance
    block (:mod:`sskt.provenance`) under ``"provenance"``. The recipe's DEM runs go ``jobs`` at a time
    in worker processes first (default: one per CPU; :func:`sskt.reproduce.core.prefetch`). The
    workers are spawned, so a script that calls this runs it under ``if __name__ == "__main__":``.
    """
    options = check_options(options)
    _load_all()
    _check_recipe(rid)
    out = _check_call(out, size, jobs)
    path = result_path(out, rid)
    old = None if force else _finished(out, rid, size, options)
    if old is not None:
        log(f"{rid}: done already ({path}), skipped")
        return old
    rec = RECIPES[rid]
    for need in rec.needs:  # the recipes whose result.json this one reads, run first unless finished at this size
        if _finished(out, need, size, options) is None:
            run_recipe(need, out, size, log=log, engine=engine, options=options, jobs=jobs)
    ctx = Context(out=out / rid, size=size, cache=out / "_dem", progress=progress, log=log, engine=engine, options=options)
    log(f"{rid}: {rec.title} [{size}]")
    t0 = time.perf_counter()
    try:
        if rec.runs is not None:
            ctx.prefetch(rec.runs(ctx), jobs)
        res = rec.func(ctx)
        if ctx.undeclared:  # still right (run one by one), only slower
            log(f"{rid}: DEM runs not listed by its runs(): {', '.join(ctx.undeclared)}")
        status = "partial" if res.get("missing") else "ok"
    except Exception as exc:  # a failing recipe must not stop `all`; its error is recorded
        res = {"missing": [f"error: {type(exc).__name__}: {exc}"], "claims": [], "figures": [],
               "traceback": traceback.format_exc()}
        status = "error"
        log(f"{rid}: ERROR {type(exc).__name__}: {exc}")
    res.setdefault("title", rec.title)
    opts = "".join(f" --{k.replace('_', '-')} {v}" for k, v in options.items())
    res.update({"recipe": rid, "size": size, "options": options, "command": f"sskt reproduce {rid} --{size}{opts} --out {out}",
                "status": status, "code": code_version(), "runtime_s": time.perf_counter() - t0, "dem_runs": ctx.dem_runs,
                "dem_seconds": ctx.dem_seconds, provenance.KEY: provenance.provenance(backend="builtin")})
    for key in RESULT_KEYS:
        res.setdefault(key, [] if key in ("claims", "figures", "missing") else {})
    write_json(path, res)
    log(f"{rid}: {status} in {res['runtime_s']:.1f} s -> {path.parent}")
    return res


def run_all(out: str | Path, size: str = "quick", *, force: bool = False, only: list[str] | None = None,
            progress: bool = False, log: Callable[[str], None] = print, engine=None, options: dict | None = None,
            jobs: int | None = None) -> dict:
    """Run every recipe (dependencies first), skipping finished ones, then write the report.

    The DEM runs of every recipe to run go first, all together, ``jobs`` at a time in worker
    processes (longest first, so that the cores stay busy to the end); the recipes then read them
    from the cache one after the other.
    """
    from .report import write_report

    _load_all()
    options = check_options(options)
    ids = [only] if isinstance(only, str) else list(only or recipe_ids())
    for rid in ids:  # all of them before the first DEM run
        _check_recipe(rid)
    out = _check_call(out, size, jobs)
    t0 = time.perf_counter()
    runs, listed = [], 0
    for rid in ids:
        rec = RECIPES.get(rid)
        if rec is None or rec.runs is None or (not force and _finished(Path(out), rid, size, options) is not None):
            continue
        ctx = Context(out=Path(out) / rid, size=size, cache=Path(out) / "_dem", log=log, engine=engine, options=options)
        try:
            runs += rec.runs(ctx)
            listed += 1
        except Exception as exc:  # noqa: BLE001  (the recipe itself meets it again and records it)
            log(f"{rid}: its DEM runs could not be listed ({type(exc).__name__}: {exc})")
    if runs:
        log(f"all: the DEM runs of {listed} recipes first")
        prefetch(runs, Path(out) / "_dem", jobs=jobs, log=log, engine=engine)
    results = {}
    for rid in ids:
        results[rid] = run_recipe(rid, out, size, force=force, progress=progress, log=log, engine=engine,
                                  options=options, jobs=jobs)
    wall = time.perf_counter() - t0
    paths = write_report(out, results, size=size, wall_s=wall)
    log(f"report: {paths[0]} and {paths[1]} ({wall:.0f} s this invocation)")
    return results
