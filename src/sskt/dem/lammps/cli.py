"""``sskt dem deck`` and ``sskt dem collect``: LAMMPS run folders for clusters, and reading them back."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("deck")
@click.argument("case_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True, help="run folder to write")
@click.option("--np", "np_ranks", type=click.IntRange(min=1), default=1, show_default=True, help="MPI ranks (Slurm script)")
@click.option("--walltime", default="24:00:00", show_default=True, help="Slurm time limit")
def deck(case_file: Path, out: Path, np_ranks: int, walltime: str) -> None:
    """Write a LAMMPS run folder for CASE_FILE (in.lammps, data.lammps, case.resolved.toml, run.slurm)
    without running it; run it with `mpirun -np N lmp -in in.lammps` there, then `sskt dem collect`."""
    from ..._validate import writable_folder
    from ..run.case import load_case
    from .run import prepare

    from .deck import check_case, check_walltime

    check_walltime(walltime)
    case = load_case(case_file)
    check_case(case)  # before the folder is made
    writable_folder(out)
    folder = prepare(case, out, np=np_ranks, walltime=walltime)
    click.echo(f"wrote {folder}: cd {folder} && mpirun -np {np_ranks} lmp -in in.lammps  (or sbatch run.slurm)")


@click.command("collect")
@click.argument("folder", type=click.Path(file_okay=False, exists=True, path_type=Path))
def collect(folder: Path) -> None:
    """Turn the output of a LAMMPS run in FOLDER (from `sskt dem deck`) into series.csv and summary.json."""
    from ..._validate import writable_folder
    from .run import collect as _collect

    writable_folder(folder, "FOLDER")
    res = _collect(folder)
    m = res.summary["mean"]
    click.echo(f"wrote {folder}/series.csv, summary.json: {len(res.series)} samples; window means "
               f"T_k = {m['T_k']:.4g} m^2/s^2, T_e = {m['T_e']:.4g} m^2/s^2, p = {m['p']:.4g} Pa")
