"""``sskt analyze TRAJ ...``: judge every kinetic-theory model against a DEM trajectory."""

from __future__ import annotations

import math
from pathlib import Path

import click

from .._validate import FLOAT, ParameterError, writable_folder
from ..reproduce.core import pm

_MATERIAL_KEYS = ("d", "rho", "k", "e", "mu")


def parse_material(text: str | None) -> dict:
    """``"k=1e3,e=0.9,mu=0,rho=2500"`` -> dict of floats (keys d [m], rho [kg/m^3], k [N/m], e [-], mu [-]).

    >>> parse_material("k=1e3, e=0.9,mu=0")
    {'k': 1000.0, 'e': 0.9, 'mu': 0.0}
    """
    out: dict = {}
    if not text:
        return out
    for part in text.replace(" ", "").split(","):
        if not part:
            continue
        key, sep, val = part.partition("=")
        if not sep or key not in _MATERIAL_KEYS:
            raise ParameterError(f"--material: {part!r} is not KEY=VALUE with KEY one of {', '.join(_MATERIAL_KEYS)}")
        if key in out:
            raise ParameterError(f"--material: {key} is given twice")
        try:
            out[key] = float(val)
        except ValueError:
            raise ParameterError(f"--material: {key} = {val!r} is not a number") from None
        if not math.isfinite(out[key]):
            raise ParameterError(f"--material: {key} = {val!r} must be finite")
    return out


@click.command("analyze")
@click.argument("trajectory", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--material", "material", default=None, metavar="KEY=VALUE,...",
              help="the contact law, never guessed: k [N/m], e [-], mu [-]; rho [kg/m^3] unless the file has masses; "
                   "d [m] (default: the file's mean diameter). Example: k=1e3,e=0.9,mu=0,rho=2500")
@click.option("--case", "case_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="a case file instead of --material (its box, N, time step and shear rate are used and checked)")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True, help="output folder")
@click.option("--log", "log_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="LAMMPS log: its units, timestep commands (each from the step it is issued at) and thermo tables")
@click.option("--format", "fmt", type=click.Choice(["lammps", "xyz"]), default=None, help="default: detected")
@click.option("--dt", type=FLOAT, default=None, help="time step [s] (when the frames carry steps but no time)")
@click.option("--shear-rate", type=FLOAT, default=None,
              help="shear rate [1/s] of the streaming profile u_x = gdot (y - L_y/2) (default: from the box tilt)")
@click.option("--fit-profile", is_flag=True, help="fit the streaming profile's rate to v_x(y) in each frame")
@click.option("--t-from", type=FLOAT, default=None, help="steady window start [s] (default: detected)")
@click.option("--t-to", type=FLOAT, default=None, help="steady window end [s] (default: the last frame)")
@click.option("--units", default="si", show_default=True,
              help="the file's units: si, cgs, micro, nano, or lj with --length-scale, --mass-scale, --time-scale")
@click.option("--length-scale", type=FLOAT, default=None, help="units lj: one length unit in [m]")
@click.option("--mass-scale", type=FLOAT, default=None, help="units lj: one mass unit in [kg]")
@click.option("--time-scale", type=FLOAT, default=None, help="units lj: one time unit in [s]")
@click.option("--stress-columns", default=None, metavar="PREFIX",
              help="per-atom stress columns PREFIX[1]..PREFIX[6] (compute stress/atom NULL virial) for the contact stress")
@click.option("--tolerance", type=FLOAT, default=0.10, show_default=True, help="relative tolerance of the verdicts")
@click.option("--tilt-lag", type=int, default=0, show_default=True, metavar="STEPS",
              help="under shear, measure contacts across the y boundary with the image offset xy - STEPS gdot L_y dt "
                   "of the steps before (xy: the frame's box tilt; none at step 0): 1 for a LAMMPS fix deform dump, "
                   "whose forces use the tilt of the step before; 0 for the tilt as written (sskt's own dumps). "
                   "Needs the time step (--dt, --log or --case)")
@click.option("--drop-incomplete-last", is_flag=True,
              help="a file that ends inside its last frame (a killed run): analyse the complete frames before it and "
                   "say so (default: refuse the file)")
@click.option("--quiet", is_flag=True, help="no progress bar")
def analyze_cmd(trajectory, material, case_file, out, log_file, fmt, dt, shear_rate, fit_profile, t_from, t_to, units,
                length_scale, mass_scale, time_scale, stress_columns, tolerance, tilt_lag, drop_incomplete_last,
                quiet) -> None:
    """Analyse TRAJECTORY (LAMMPS/LIGGGHTS text dump or extended XYZ): series.csv, summary.json and every
    registered model at the measured state (comparison.csv/.md/.json/.png) in --out."""
    from .compare import comparison_text
    from .core import analyze

    if material is None and case_file is None:
        raise ParameterError("the contact law's parameters are not given: --material k=...,e=...,mu=... (and rho) "
                             "or --case CASE.toml; a trajectory cannot say them and sskt does not guess them")
    if fit_profile and shear_rate is not None:
        raise ParameterError("give either --shear-rate or --fit-profile, not both")
    writable_folder(out)
    scales = {"length": length_scale, "mass": mass_scale, "time": time_scale}
    res = analyze(trajectory, material=parse_material(material) or None, case=case_file, out=out, fmt=fmt,
                  log=log_file, dt=dt, shear_rate=shear_rate, profile="fit" if fit_profile else "box", t_from=t_from,
                  t_to=t_to, units=units, scales=scales, stress_columns=stress_columns, tolerance=tolerance,
                  tilt_lag=tilt_lag, drop_incomplete_last=drop_incomplete_last, progress=not quiet)
    s = res.summary
    m, e = s["mean"], s["stderr"]
    w = s["window"]
    cut = ", the last frame of the file incomplete and left out" if s["input"].get("incomplete_last_frame") else ""
    click.echo(f"wrote {out}: {s['input']['frames']} frames of {s['input']['n_particles']} particles{cut}; window "
               f"{w['t_from']:.6g} s <= t <= {w['t_to']:.6g} s ({w['n_samples']} frames, {w['chosen']})")
    shown = [c for c in ("phi", "T_k", "T_e", "contacts_per_particle") if c in m]
    click.echo("  " + ", ".join(f"{c} = {pm(m[c], e.get(c), 4)}" for c in shown))
    if any(m[c] is not None and math.isfinite(m[c]) and not (e.get(c) is not None and math.isfinite(e[c]))
           for c in shown):
        click.echo("sskt: note: no error bar: the window holds too few frames for one; widen it (--t-from, --t-to) "
                   "or give more frames", err=True)
    for note in (s["input"].get("frames_note"), w.get("note"), s.get("shear", {}).get("note"), s.get("shear", {}).get("tilt_note"),
                 s.get("log_thermo", {}).get("note"), s.get("stderr_check", {}).get("note")):
        if note:
            click.echo(f"sskt: note: {note}", err=True)
    click.echo(f"  events: {s['events']['statement']}")
    click.echo(comparison_text(res.comparison))


analyze_cmd.name = "analyze"
