"""``sskt predict``: every Table-1 closure of the models, side by side, at one state."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from . import _validate as v
from ._atomic import atomic_open, save_figure_atomic, write_atomic
from .theory.material import Material
from .theory.models import MODELS, TABLE1, model
from .theory.rdf import PHI_FREEZE, RDFS

#: (key in KineticModel.summary, label, unit) in table order.
QUANTITIES = [
    ("g0", "g0", "-"),
    ("t_c", "t_c", "s"),
    ("tc_over_tf", "t_c/t_f", "-"),
    ("f_KT", "f_KT", "1/s"),
    ("f", "f", "1/s"),
    ("f_over_f_KT", "f/f_KT", "-"),
    ("T_k", "T_k", "m^2/s^2"),
    ("T_e", "T_e", "m^2/s^2"),
    ("T_e_over_T_k", "T_e/T_k", "-"),
    ("T_g", "T_g", "m^2/s^2"),
    ("p_kin", "p_kin", "Pa"),
    ("p_col", "p_col", "Pa"),
    ("p", "p", "Pa"),
    ("tau", "tau", "Pa"),
    ("Gamma", "Gamma", "W/m^3"),
]


def material_options(f):
    """Click options shared by the commands that take a material (SI units)."""
    for opt in reversed(
        [
            click.option("--d", "d", type=v.FLOAT, required=True, help="particle diameter [m]"),
            click.option("--rho", type=v.FLOAT, required=True, help="particle density [kg/m^3]"),
            click.option("--k", "k", type=v.FLOAT, required=True, help="normal stiffness [N/m]"),
            click.option("--e", "e", type=v.FLOAT, required=True, help="normal restitution [-], 0 < e <= 1"),
            click.option("--mu", type=v.FLOAT, default=0.0, show_default=True, help="friction coefficient [-]"),
        ]
    ):
        f = opt(f)
    return f


def model_options(f=None, *, rdf: str = "torquato"):
    """Click options that choose the g0 (default ``rdf``) and the optional closures; ``@model_options``
    or ``@model_options(rdf=...)``."""
    if f is None:
        return lambda g: model_options(g, rdf=rdf)
    for opt in reversed(
        [
            click.option("--rdf", default=rdf, show_default=True, type=click.Choice(list(RDFS)),
                         help="radial distribution function at contact g0(phi) [-]"),
            click.option("--phi-c", type=v.FLOAT, default=None, help="g0 divergence phi_c [-] (torquato, chialvo-sundaresan)"),
            click.option("--J", "J", default="dense", show_default=True, type=click.Choice(["dense", "garzo-dufty"]),
                         help="viscosity factor J [-]: dense limit or full Garzo-Dufty"),
        ]
    ):
        f = opt(f)
    return f


def model_names(text: str) -> list[str]:
    """The model names of a comma-separated option, each registered (:data:`MODELS`), at least one."""
    items = [s.strip() for s in str(text).split(",") if s.strip()]
    bad = [s for s in items if s not in MODELS]
    if bad or not items:
        raise v.ParameterError(f"models = {text!r}: unknown {', '.join(bad) or '(none given)'}; choose from {', '.join(MODELS)}")
    return items


def build_models(material: Material, names, rdf: str, phi_c: float | None, J: str):
    """Construct the named models with one g0 (and φ_c) for all."""
    params = {}
    if phi_c is not None:
        if "phi_c" not in RDFS[rdf].parameters:
            raise click.BadParameter(f"rdf {rdf!r} takes no phi_c", param_hint="--phi-c")
        if rdf == "torquato" and not (PHI_FREEZE < phi_c < 1.0):  # its form switches at phi_f below phi_c
            raise click.BadParameter(f"{phi_c!r} is out of range for rdf torquato: must be in ({PHI_FREEZE}, 1), above "
                                     "the freezing point phi_f where its form switches", param_hint="--phi-c")
        params["phi_c"] = phi_c
    return {n: model(n, material, rdf=rdf, rdf_params=params, J=J) for n in names}


def _fmt(x: float) -> str:
    return f"{x:.5g}"


def format_table(results: dict[str, dict]) -> str:
    """Plain-text table: one row per quantity, one column per model."""
    names = list(results)
    head = ["quantity", "unit"] + names
    rows = [[label, unit] + [_fmt(results[n][key]) for n in names] for key, label, unit in QUANTITIES]
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
    line = lambda r: "  ".join(s.ljust(w) if i < 2 else s.rjust(w) for i, (s, w) in enumerate(zip(r, widths)))
    return "\n".join([line(head), "  ".join("-" * w for w in widths)] + [line(r) for r in rows])


@click.command()
@material_options
@click.option("--phi", type=v.FLOAT, required=True, help="solid volume fraction [-]")
@click.option("--T-k", "T_k", type=v.FLOAT, required=True, help="kinetic granular temperature [m^2/s^2]")
@click.option("--shear-rate", type=v.FLOAT, default=0.0, show_default=True, help="shear rate [1/s]")
@model_options
@click.option(
    "--models", default=",".join(TABLE1), show_default=True, help=f"comma-separated, from: {', '.join(MODELS)}"
)
@click.option("--json", "as_json", is_flag=True, help="print one JSON object keyed by model and quantity")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="also write CSV/JSON and a plot here")
def predict(d, rho, k, e, mu, phi, T_k, shear_rate, rdf, phi_c, J, models, as_json, out):
    """Evaluate the closures of the models (--models) at one state (phi, T_k[, shear rate])."""
    material = Material(d=d, rho=rho, k=k, e=e, mu=mu)
    T_k = v.at_most("T_k", T_k, v.SI_MAX, "[m^2/s^2]", scalar=True)
    shear_rate = v.at_most("shear_rate", shear_rate, v.SI_MAX, "[1/s]", scalar=True)
    built = build_models(material, model_names(models), rdf, phi_c, J)
    T_sweep = None
    if out is not None:
        T_sweep = sweep_temperatures(next(iter(built.values())), phi)  # refused before anything is printed
        v.writable_folder(out)
    results = {n: m.summary(phi, T_k, shear_rate) for n, m in built.items()}
    for n, res in results.items():  # the inputs are in range; a closure that still overflows says so
        v.all_finite(f"model {n} at phi = {phi:g}, T_k = {T_k:g} m^2/s^2", res)
    if as_json:
        click.echo(json.dumps(results, indent=2))
    else:
        click.echo(
            f"d = {d:g} m, rho = {rho:g} kg/m^3, k = {k:g} N/m, e = {e:g}, phi = {phi:g}, "
            f"T_k = {T_k:g} m^2/s^2, shear rate = {shear_rate:g} 1/s, g0: {rdf}"
        )
        click.echo(format_table(results))
    if out is not None:
        write_prediction(Path(out), material, built, phi, T_k, shear_rate, results, T_sweep)
        if not as_json:
            click.echo(f"wrote {out}/predict.csv, predict.json, predict_sweep.csv, predict_sweep.png")


def sweep_temperatures(any_model, phi) -> np.ndarray:
    """T_k [m^2/s^2] at which t_c/t_f spans 1e-3 .. 1 at this phi (t_c/t_f ∝ T_k^1/2), the sweep of
    ``predict --out``; a sweep beyond SI_MAX is refused (ParameterError)."""
    kappa = any_model.tc_over_tf(phi, 1.0)  # t_c/t_f at T_k = 1 m^2/s^2
    with np.errstate(over="ignore", divide="ignore"):  # checked just below
        T_sweep = (np.logspace(-3, 0, 121) / kappa) ** 2
    if not (np.all(np.isfinite(T_sweep)) and T_sweep[-1] <= v.SI_MAX):
        raise v.ParameterError(
            f"--out: the sweep t_c/t_f = 1e-3 .. 1 at phi = {phi:g} needs T_k up to {T_sweep[-1]:.3g} m^2/s^2, beyond "
            f"{v.SI_MAX:g}: with this material no such sweep is representable (leave out --out)")
    return T_sweep


def write_prediction(out: Path, material, built, phi, T_k, shear_rate, results, T_sweep=None) -> None:
    """Write the table (CSV, JSON with parameters) and a sweep over t_c/t_f with its plot."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    any_model = next(iter(built.values()))
    x_here = any_model.tc_over_tf(phi, T_k)
    if T_sweep is None:
        T_sweep = sweep_temperatures(any_model, phi)
    out.mkdir(parents=True, exist_ok=True)
    params = {"material": material.as_dict(), "phi": phi, "T_k": T_k, "shear_rate": shear_rate}
    params["rdf"] = any_model.rdf_name
    params["rdf_params"] = any_model.rdf_params
    params["J"] = any_model.J_form
    params["models"] = list(built)
    params["units"] = {"phi": "-", "T_k": "m^2/s^2", "shear_rate": "1/s", "tc_over_tf": "-",
                       "ratios (f_over_f_KT, T_e_over_T_k, p_over_p_classical)": "-"}
    with atomic_open(out / "predict.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["quantity", "unit"] + list(results))
        for key, label, unit in QUANTITIES:
            w.writerow([label, unit] + [repr(results[n][key]) for n in results])
    write_atomic(out / "predict.json", json.dumps({"parameters": params, "results": results}, indent=2))

    x = any_model.tc_over_tf(phi, T_sweep)
    cols = {"tc_over_tf": x, "T_k": T_sweep}
    for n, m in built.items():
        cols[f"f_over_f_KT[{n}]"] = m.frequency_ratio(phi, T_sweep)
        cols[f"T_e_over_T_k[{n}]"] = m.elastic_temperature(phi, T_sweep) / T_sweep
    classical = model("classical", material, rdf=any_model.rdf_name, rdf_params=any_model.rdf_params)
    p_kt = classical.pressure(phi, T_sweep)
    for n, m in built.items():
        cols[f"p_over_p_classical[{n}]"] = m.pressure(phi, T_sweep) / p_kt
    with atomic_open(out / "predict_sweep.csv", "w", newline="") as fh:
        fh.write("# " + json.dumps(params) + "\n")
        w = csv.writer(fh)
        w.writerow(list(cols))
        for row in zip(*cols.values()):
            w.writerow([repr(float(v)) for v in row])

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    for n, m in built.items():
        axes[0].plot(x, cols[f"f_over_f_KT[{n}]"], label=m.label)
        axes[1].plot(x, cols[f"T_e_over_T_k[{n}]"], label=m.label)
        axes[2].plot(x, cols[f"p_over_p_classical[{n}]"], label=m.label)
    for ax, yl in zip(axes, ["$f/f_{KT}$", "$T_e/T_k$", "$p/p_{KT}$"]):
        ax.set_xscale("log")
        ax.set_xlabel("$t_c/t_f$")
        ax.set_ylabel(yl)
        if x_here > 0:
            ax.axvline(x_here, color="0.6", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
    axes[0].legend(frameon=False)
    fig.suptitle(f"phi = {phi:g}, e = {material.e:g}, k = {material.k:g} N/m, d = {material.d:g} m (dotted: given T_k)")
    try:
        save_figure_atomic(fig, out / "predict_sweep.png", dpi=130)
    finally:
        plt.close(fig)
