"""``sskt dem ...``: run DEM cases from the command line."""

from __future__ import annotations

import math
from pathlib import Path

import click

from .._validate import ParameterError, writable_folder
from ..reproduce.core import pm
from .run.combination import COMBINATIONS


@click.group("dem")
def dem() -> None:
    """Soft-sphere DEM engine (built-in, Numba): periodic gases or Lees–Edwards shear, frictionless or frictional."""


@dem.command("run")
@click.argument("case_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="output folder (default: [output] folder of the case)")
@click.option("--resume", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="continue the interrupted run whose checkpoint is in this folder")
@click.option("--threads", type=click.IntRange(min=0), default=None, help="Numba threads (0: all)")
@click.option("--backend", type=click.Choice(["builtin", "lammps"]), default="builtin", show_default=True)
@click.option("--np", "np_ranks", type=click.IntRange(min=1), default=1, show_default=True,
              help="MPI ranks (--backend lammps)")
@click.option("--track-contacts", is_flag=True,
              help="--backend lammps: also measure contact events (collision rate, durations; 1 rank, slower)")
@click.option("--quiet", is_flag=True, help="no progress bar")
@click.option("--yes", is_flag=True, help="run even if longer than the step limit (10^8 steps) without asking")
@click.option("--overwrite", is_flag=True,
              help="start afresh (or, with --resume DIR, go on) in a folder that holds a finished run or a checkpoint "
                   "(they are replaced)")
def run_cmd(case_file: Path | None, out: Path | None, resume: Path | None, threads: int | None, backend: str,
            np_ranks: int, track_contacts: bool, quiet: bool, yes: bool, overwrite: bool) -> None:
    """Run CASE_FILE (TOML); write series.csv, summary.json, case.resolved.toml, run.log and checkpoints."""
    from .run.case import load_case
    from .run.runner import run

    if resume is not None:
        if not (resume / "case.resolved.toml").is_file():
            raise ParameterError(f"--resume {resume}: no case.resolved.toml there: not the folder of a run, so no "
                                 "checkpoint to resume from")
        writable_folder(out if out is not None else resume, "--out" if out is not None else "--resume")
        if out is not None and out.resolve() != resume.resolve() and not overwrite:
            _refuse_to_replace(out, "--out")  # another folder: what it holds is not this run's
        res = run(case_file, resume=resume, out=out, progress=not quiet, threads=threads, backend=backend,
                  confirm=yes)
        if res.already_finished:
            click.echo(f"{out or resume}: the run is finished ({res.summary['run']['steps']} steps); nothing to "
                       "resume, its files are as they were")
            return
    else:
        if case_file is None:
            raise ParameterError("give a CASE_FILE (or --resume DIR)")
        case = load_case(case_file)
        folder = out if out is not None else Path(case.output.folder)
        opts = {"np": np_ranks, "track_contacts": track_contacts} if backend == "lammps" else None
        if backend != "lammps" and (np_ranks != 1 or track_contacts):
            raise ParameterError("--np and --track-contacts need --backend lammps")
        if backend == "lammps":  # refused before the folder is made
            from .lammps.run import preflight

            if threads is not None:
                raise ParameterError(f"--threads {threads} sets the built-in engine's Numba threads: a LAMMPS run "
                                     "uses MPI ranks instead (--np)")
            preflight(case, np=np_ranks, track_contacts=track_contacts)
        label = "--out" if out is not None else f"{case_file}: [output] folder"
        writable_folder(folder, label)
        if not overwrite:
            _refuse_to_replace(folder, label)
        res = run(case, out=folder, progress=not quiet, threads=threads, backend=backend, backend_options=opts,
                  confirm=yes)
        out = folder
    s = res.summary
    m = s["mean"]
    click.echo(f"wrote {out or resume}: {len(res.series)} samples; "
               f"{s['run']['particle_steps_per_s']:.3g} particle-steps/s; window means T_k = {m['T_k']:.4g} m^2/s^2, "
               f"T_e = {m['T_e']:.4g} m^2/s^2, p = {m['p']:.4g} Pa")
    if (s.get("shear") or {}).get("shear_rate"):  # sheared run: steady reduced means ± standard errors
        e = s["stderr"]
        # a LAMMPS run has no tDEM_over_tc; a periodic frictional run has a shear block at rate 0
        names = [c for c in ("T_star", "p_star", "tau_star", "tau_over_p", "tDEM_over_tc") if c in m]
        click.echo("steady shear: " + ", ".join(f"{c} = {pm(m[c], e.get(c), 4)}" for c in names)
                   + ("" if s["shear"].get("profile", {}).get("linear", True) else "; WARNING: velocity profile not linear"))
        if any(_finite(m[c]) and not _finite(e.get(c)) for c in names):
            click.echo("sskt: note: no error bar where fewer than 2 finite samples fall in the steady window; run longer "
                       "past [flow] steady_after_strain or sample more often ([run] sample_every)", err=True)
    for line in res.log:  # advice from the run (e.g. on the neighbour skin), also in run.log
        if isinstance(line, str) and line.startswith("note: "):
            click.echo(f"sskt: {line}", err=True)


run_cmd.name = "run"


def _refuse_to_replace(folder: Path, what: str) -> None:
    """A fresh run would replace what a run left in ``folder``: refuse a finished run's results and a
    checkpoint (an interrupted run, which ``--resume`` continues) unless ``--overwrite`` is given."""
    from .run.checkpoint import CURRENT, PREVIOUS
    from .run.files import FolderLock

    FolderLock(folder).release()  # a folder a live run writes to is named as such, not as its files suggest
    if (folder / "summary.json").is_file():
        raise ParameterError(f"{what} {folder} holds the results of a finished run (summary.json): give another "
                             "folder, or --overwrite to replace them")
    held = [name for name in (CURRENT, PREVIOUS) if (folder / name).is_file()]
    if held:
        raise ParameterError(f"{what} {folder} holds an interrupted run ({held[0]}): continue it with "
                             f"'sskt dem run --resume {folder}', or give --overwrite to start afresh")


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


@dem.command("compile")
@click.option("--only", "only", multiple=True,
              type=click.Choice(list(COMBINATIONS)),
              help="compile these boundary/contact-law combinations only (repeatable; default: all four)")
@click.option("--threads", "threads", multiple=True, type=click.IntRange(min=0),
              help="compile the kernels of runs on this many threads: 1 the serial ones, more than 1 (or 0, "
                   "all CPUs) the parallel ones (repeatable; default: both, on a machine with several CPUs)")
def compile_cmd(only: tuple[str, ...], threads: tuple[int, ...]) -> None:
    """Compile the engine's kernels now (under a minute each from an empty cache; cached on disk).

    Run it once after installing or upgrading, before starting several runs at once: Numba's disk
    cache does not survive two processes compiling the same kernel together. ``sskt dem sweep`` and
    ``sskt reproduce`` do this by themselves before they start their workers. Runs on one thread use
    serial kernels, runs on several the parallel ones: each is compiled apart.
    """
    import time

    from .run.compile import compile_kernels, runs_parallel

    t0 = time.perf_counter()
    kinds = {runs_parallel(t): t for t in (threads or (1, 0))}  # one thread count per kind of kernels
    done = 0
    for t in kinds.values():
        done += len(compile_kernels(only or None, log=lambda line: click.echo(f"compiled {line}"), threads=t))
    click.echo(f"{done} kernel set(s) ready in {time.perf_counter() - t0:.1f} s")


def _register_optional() -> None:
    """Subcommands owned by other modules (sweeps, LAMMPS run folders)."""
    from .lammps.cli import collect, deck
    from .run.sweep import sweep

    for cmd in (sweep, deck, collect):
        dem.add_command(cmd)


_register_optional()
