"""``sskt doctor``: which DEM backends this environment can run, and why not.

* builtin: the Numba engine (``sskt.dem``): Numba's version, its threading layer and thread count.
* lammps: the LAMMPS Python module and/or ``lmp`` executable (version, GRANULAR package, MPI,
  ``mpirun``), found as described in :mod:`sskt.dem.lammps.env`.
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import sys

import click

__all__ = ["doctor", "diagnose"]


def _builtin() -> dict:
    out: dict = {"available": False, "reason": ""}
    try:
        import numba
    except ImportError as exc:
        out["reason"] = f"numba is not installed: {exc}"
        return out
    out["numba"] = numba.__version__
    out["threads"] = int(numba.config.NUMBA_NUM_THREADS)
    out["cpus"] = os.cpu_count()
    try:
        out["threading_layer"] = numba.config.THREADING_LAYER
    except AttributeError:  # pragma: no cover - older numba
        pass
    try:
        importlib.import_module("sskt.dem")
    except Exception as exc:  # report any import failure, it is what the user needs to see
        out["reason"] = f"sskt.dem failed to import: {exc}"
        return out
    out["available"] = True
    return out


def _lammps() -> dict:
    try:
        from .dem.lammps import find_lammps
    except Exception as exc:  # the backend module itself is broken
        return {"available": False, "reason": f"sskt.dem.lammps failed to import: {exc}"}
    info = find_lammps()
    ok2, why2 = info.can_run(2)
    return {
        "available": info.available,
        "reason": info.reason,
        "python_module": info.module,
        "python_module_reason": info.module_reason,
        "executable": info.executable,
        "executable_reason": info.executable_reason,
        "version": info.version,
        "granular": info.granular,
        "mpi": info.mpi,
        "mpirun": info.mpirun,
        "multi_rank": ok2,
        "multi_rank_reason": why2,
    }


def diagnose() -> dict:
    """Everything ``sskt doctor`` reports, as a dict."""
    import numpy

    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "numpy": numpy.__version__,
        "backends": {"builtin": _builtin(), "lammps": _lammps()},
    }


def _line(ok: bool, name: str, text: str) -> str:
    return f"  [{'ok' if ok else '--'}] {name:<8} {text}"


@click.command("doctor")
@click.option("--json", "as_json", is_flag=True, help="print the report as JSON")
def doctor(as_json: bool) -> None:
    """Report which DEM backends are available (built-in Numba engine, LAMMPS) and why not."""
    rep = diagnose()
    if as_json:
        click.echo(json.dumps(rep, indent=2))
        return
    b, lm = rep["backends"]["builtin"], rep["backends"]["lammps"]
    click.echo(f"sskt doctor: Python {rep['python']}, NumPy {rep['numpy']}, {rep['platform']}")
    click.echo("DEM backends:")
    if "numba" in b:
        detail = f"Numba {b['numba']}, {b['threads']} threads ({b.get('cpus')} CPUs, layer {b.get('threading_layer', '?')})"
    else:
        detail = ""
    click.echo(_line(b["available"], "builtin", detail + (f"; {b['reason']}" if b["reason"] else "")))
    if lm["available"]:
        where = []
        if lm["python_module"]:
            where.append("Python module")
        if lm["executable"]:
            where.append(f"executable {lm['executable']}")
        mpi = f"MPI yes, mpirun {lm['mpirun']}" if lm["mpi"] and lm["mpirun"] else "serial only"
        click.echo(_line(True, "lammps", f"LAMMPS {lm['version']} with GRANULAR; {', '.join(where)}; {mpi}"))
        if not lm["python_module"]:
            click.echo(f"             (no Python module: {lm['python_module_reason']}; contact events need it)")
        if not lm["multi_rank"]:
            click.echo(f"             (--np > 1 unavailable: {lm['multi_rank_reason']})")
    else:
        click.echo(_line(False, "lammps", lm["reason"] + "  [pip install 'sskt[lammps]', or a LAMMPS with GRANULAR on PATH]"))
