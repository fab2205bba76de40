"""``sskt cooling``, ``sskt shear`` and ``sskt regime-map``.

Each command takes its parameters as options or from a TOML file (``--config FILE``; keys are the
option names with ``_`` or ``-``, optionally grouped in tables such as ``[material]``; options
given on the command line win), writes ``<name>.png``, ``<name>.csv`` (every plotted number) and
``<name>.json`` (every parameter) into ``--out DIR``, and prints a short summary table.
Bad input raises a ParameterError/click error, which ``sskt.cli.main`` prints as one line with
exit code 2.
"""

from __future__ import annotations

import math
from pathlib import Path

import click
import numpy as np

from .. import _validate as v
from ..theory.material import Material
from ..theory.models import MODELS
from ..theory_cli import build_models, material_options, model_options, model_names as names
from . import plotting
from .cooling import homogeneous_cooling, rescaled_time_rate
from .regime import LEVELS, phi_c_default
from .regime import regime_map as solve_regime_map
from .shear import CORRELATION_LENGTHS, TABLE2_DEM, TABLE2_E, TABLE2_PHI, format_table2, steady_shear, table2


# ---------------------------------------------------------------------------- shared helpers
def _config_value(path: str, key: str, value, param: click.Parameter):
    """A value of a --config file checked strictly against its option's type (a TOML boolean is not a
    number, a string is not a number, a number is not a flag); lists are kept for list options."""
    kind = param.type
    if getattr(param, "is_flag", False) or isinstance(kind, click.types.BoolParamType):
        ok, want = isinstance(value, bool), "true or false"
    elif isinstance(kind, (click.types.IntParamType, click.IntRange)):
        ok, want = isinstance(value, int) and not isinstance(value, bool), "an integer"
    elif isinstance(kind, (click.types.FloatParamType, v.FiniteFloat)):
        ok, want = isinstance(value, (int, float)) and not isinstance(value, bool), "a number"
    elif isinstance(value, list):  # a comma-separated option given as a TOML list
        ok = all(isinstance(x, (int, float, str)) and not isinstance(x, bool) for x in value)
        want = "a list of numbers or names"
    else:
        ok, want = isinstance(value, str), "a string"
    if not ok:
        raise click.BadParameter(f"key {key!r} in {path} must be {want}, got {value!r} ({type(value).__name__})",
                                 param_hint="--config")
    return value


def _load_config(path: str, command: click.Command) -> dict:
    data = v.read_toml(path, "config file")
    flat: list = []  # (key, value, where)
    for key, value in data.items():
        if isinstance(value, dict):  # one level of grouping, e.g. [material]
            for k2, v2 in value.items():
                flat.append((k2, v2, f"[{key}]"))
        else:
            flat.append((key, value, "the top level"))
    keys: dict[str, str] = {}  # option flag without "--", "_" for "-", lower case → parameter name
    shown: list[str] = []  # the same keys as the options spell them (T_k0, J), for the message
    params = {p.name: p for p in command.params}
    for p in command.params:
        if isinstance(p, click.Option) and p.name != "config":
            for opt in p.opts:
                if opt.startswith("--"):
                    keys[opt[2:].replace("-", "_").lower()] = p.name
                    shown.append(opt[2:].replace("-", "_"))
    out = {}
    seen: dict[str, str] = {}  # parameter name → where its key was
    for key, value, where in flat:
        name = keys.get(key.replace("-", "_").lower())
        if name is None:
            allowed = ", ".join(sorted(shown, key=str.lower))
            raise click.BadParameter(f"unknown key {key!r} in {path}; allowed keys: {allowed}", param_hint="--config")
        here = f"{key!r} at {where}" if where == "the top level" else f"{key!r} in {where}"
        if name in seen:
            raise click.BadParameter(f"one option is given twice in {path}, as {seen[name]} and as {here}: give it "
                                     "once", param_hint="--config")
        seen[name] = here
        if isinstance(value, dict):
            raise click.BadParameter(f"key {key!r} in {path} must be a value, not a table", param_hint="--config")
        value = _config_value(path, key, value, params[name])
        if isinstance(value, list):
            value = ",".join(str(x) for x in value)
        out[name] = value
    return out


def config_option(f):
    """``--config FILE``: option values from a TOML file (validated; the command line wins)."""

    def callback(ctx, _param, value):
        if value is not None:
            ctx.default_map = {**(ctx.default_map or {}), **_load_config(value, ctx.command)}
        return value

    return click.option(
        "--config",
        type=click.Path(exists=True, dir_okay=False),
        is_eager=True,
        expose_value=False,
        callback=callback,
        help="TOML file with option values (keys = option names)",
    )(f)


def out_option(default: str):
    return click.option(
        "--out", type=click.Path(file_okay=False), default=default, show_default=True, help="output folder"
    )


def floats(name: str, text) -> list[float]:
    """Parse a comma-separated list of numbers (or a list from TOML)."""
    if isinstance(text, (list, tuple)):
        items = list(text)
    else:
        items = [s for s in str(text).replace(" ", "").split(",") if s]
    try:
        vals = [float(s) for s in items]
    except ValueError:
        raise v.ParameterError(f"{name} must be comma-separated numbers, got {text!r}") from None
    if not vals:
        raise v.ParameterError(f"{name} is empty")
    bad = [x for x in vals if not math.isfinite(x)]
    if bad:
        raise v.ParameterError(f"{name} = {text!r}: every value must be a finite number, got {bad[0]!r}")
    return vals


def _table(head: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
    line = lambda r: "  ".join(s.ljust(w) if i == 0 else s.rjust(w) for i, (s, w) in enumerate(zip(r, widths)))
    return "\n".join([line(head), "  ".join("-" * w for w in widths)] + [line(r) for r in rows])


# ---------------------------------------------------------------------------- sskt cooling
@click.command(short_help="Homogeneous cooling T_k(t) of several models (paper Figs. 8-9).")
@config_option
@material_options
@click.option("--phi", type=v.FLOAT, default=0.2, show_default=True, help="solid volume fraction [-]")
@click.option("--T-k0", "T_k0", type=v.FLOAT, required=True, help="initial kinetic temperature [m^2/s^2]")
@click.option(
    "--models",
    "model_names",
    default="classical,berzi-jenkins,berzi-jenkins-extended,sskt",
    show_default=True,
    help=f"comma-separated, from: {', '.join(MODELS)}",
)
@click.option("--k-values", default="", help="extra SSKT curves at these stiffnesses [N/m], comma-separated")
@click.option("--tau-max", type=v.FLOAT, default=20.0, show_default=True, help="end of the rescaled time tau [-] (or of t f_KT0 [-] at e = 1)")
@click.option("--n-points", type=click.IntRange(2, 100000), default=201, show_default=True, help="output times")
@model_options(rdf="carnahan-starling")  # the paper's g0 for cooling (conventions §5), as homogeneous_cooling's
@out_option("sskt-out/cooling")
def cooling(d, rho, k, e, mu, phi, T_k0, model_names, k_values, tau_max, n_points, rdf, phi_c, J, out):
    """Homogeneous cooling T_k(t) of several models (paper Figs. 8-9); theta vs rescaled time."""
    material = Material(d=d, rho=rho, k=k, e=e, mu=mu)
    v.in_range("T_k0", T_k0, 0.0, v.SI_MAX, high_open=False, unit="[m^2/s^2]")
    v.positive("tau_max", tau_max)
    built = build_models(material, names(model_names), rdf, phi_c, J)
    v.writable_folder(out)
    curves = [(n, m) for n, m in built.items()]
    for kv in floats("k_values", k_values) if k_values else []:
        mk = Material(d=d, rho=rho, k=kv, e=e, mu=mu)
        curves.append((f"sskt k={kv:g}", build_models(mk, ["sskt"], rdf, phi_c, J)["sskt"]))
    grid = np.linspace(0.0, tau_max, n_points)
    first = curves[0][1]
    rate = rescaled_time_rate(first, phi, T_k0)
    if rate > 0:
        kw, x, xlabel = {"tau": grid}, None, None
    else:  # e = 1: no cooling, tau is identically 0; use collision times instead
        f0 = first.collision_frequency_kt(phi, T_k0)
        kw, x, xlabel = {"t": grid / f0}, grid, "t f_KT0 (e = 1: no cooling)"
    results = [homogeneous_cooling(m, phi, T_k0, **kw) for _, m in curves]
    labels = [n if n.startswith("sskt k=") else f"{n} (k={k:g})" for n, _ in curves]
    fig, cols = plotting.cooling_figure(results, labels, x=x, xlabel=xlabel)
    params = {
        "command": "cooling",
        "material": material.as_dict(),
        "phi": phi,
        "T_k0": T_k0,
        "models": [n for n, _ in curves],
        "k_values": floats("k_values", k_values) if k_values else [],
        "rdf": rdf,
        "phi_c": phi_c,
        "J": J,
        "tau_max": tau_max,
        "n_points": n_points,
        "tau_rate_per_s": rate,
        "g0": results[0].g0,
        "equation": "(3/2) rho phi (1 + dT_e/dT_k / 3) dT_k/dt = -Gamma (conventions §5, sign corrected)",
    }
    paths = plotting.write_figure(Path(out), "cooling", fig, cols, params)
    rows = []
    for lab, r in zip(labels, results):
        # tau at which theta = 1/2, located by the integrator; a model that has not cooled to half by
        # tau_max says so
        half = f"{r.tau_half:.4g}" if np.isfinite(r.tau_half) else f"> {tau_max:g}"
        rows.append(
            [
                lab,
                f"{r.tc_over_tf[0]:.4g}",
                f"{r.T_e[0] / r.T_k0:.4g}",
                f"{r.theta[-1]:.5g}",
                half,
            ]
        )
    click.echo(f"homogeneous cooling: phi = {phi:g}, e = {e:g}, T_k0 = {T_k0:g} m^2/s^2, g0 = {results[0].g0:.5g} ({rdf})")
    axis = "tau" if rate > 0 else "t f_KT0"  # e = 1: the grid is in collision times
    click.echo(_table(["model", "t_c/t_f(0)", "T_e/T_k(0)", f"theta({axis}={tau_max:g})", "tau_1/2"], rows))
    click.echo("wrote " + ", ".join(str(p) for p in paths))


# ---------------------------------------------------------------------------- sskt shear
@click.command(short_help="Steady simple shear (paper Table 2, Fig. 7): T*, p*, tau* vs phi.")
@config_option
@click.option("--e", "e", type=v.FLOAT, default=TABLE2_E, show_default=True, help="normal restitution [-], 0 < e < 1")
@click.option("--d", "d", type=v.FLOAT, default=1.0, show_default=True, help="particle diameter [m]")
@click.option("--rho", type=v.FLOAT, default=1.0, show_default=True, help="particle density [kg/m^3]")
@click.option("--shear-rate", type=v.FLOAT, default=1.0, show_default=True, help="shear rate [1/s]")
@click.option("--k-star", "k_star", default="1e3,1e7", show_default=True, help="reduced stiffnesses k* = k/(rho d^3 gamma^2) [-], comma-separated")
@click.option("--phi-point", type=v.FLOAT, default=TABLE2_PHI, show_default=True, help="phi of the summary table [-]")
@click.option("--phi-min", type=v.FLOAT, default=0.3, show_default=True, help="first solid fraction of the curves [-]")
@click.option("--phi-max", type=v.FLOAT, default=0.62, show_default=True, help="last solid fraction of the curves [-]")
@click.option("--n-phi", type=click.IntRange(2, 10000), default=33, show_default=True)
@click.option("--models", "model_names", default="classical,berzi-jenkins,sskt", show_default=True, help=f"from: {', '.join(MODELS)}")
@click.option("--ell", default="paper", show_default=True, type=click.Choice(list(CORRELATION_LENGTHS)), help="correlation length l = L/d [-]")
@click.option("--g0-f", type=v.FLOAT, default=None, help="g0 [-] at phi_f = 0.49 for --ell paper (default: the g0's own)")
@model_options
@out_option("sskt-out/shear")
def shear(e, d, rho, shear_rate, k_star, phi_point, phi_min, phi_max, n_phi, model_names, ell, g0_f, rdf, phi_c, J, out):
    """Steady simple shear (paper Table 2, Fig. 7): T*, p*, tau* vs phi, and the Table-2 comparison."""
    if e == 1.0:
        raise v.ParameterError("e = 1: simple shear of elastic spheres has no steady state (nothing dissipates)")
    ks = floats("k_star", k_star)
    for x in ks:
        v.positive("k_star", x)
    if not phi_min < phi_max:
        raise v.ParameterError(f"phi_min = {phi_min:g} must be below phi_max = {phi_max:g}")
    mods = names(model_names)
    v.writable_folder(out)
    phis = np.linspace(phi_min, phi_max, n_phi)
    results, labels = [], []
    for kx in ks:
        mat = Material.from_k_star(d=d, rho=rho, k_star=kx, shear_rate=shear_rate, e=e)
        for n, m in build_models(mat, mods, rdf, phi_c, J).items():
            results.append(steady_shear(m, phis, shear_rate, ell, g0_f=g0_f))
            labels.append(f"{n} k*={kx:g}")
    fig, cols = plotting.shear_figure(results, labels)
    if abs(phi_point - TABLE2_PHI) < 1e-12 and abs(e - TABLE2_E) < 1e-12:
        ax = fig.axes
        for row in TABLE2_DEM:
            ax[0].plot([TABLE2_PHI], [row["p_star"]], "ko", ms=4)
            ax[1].plot([TABLE2_PHI], [row["tau_star"]], "ko", ms=4)
            ax[2].plot([TABLE2_PHI], [row["T_star"]], "ko", ms=4)
        fig.suptitle("dots: Vescovi & Luding (2016) DEM, k* = 1e3 (lower) and 1e7", fontsize=9)
    rdf_params = {"phi_c": phi_c} if phi_c is not None else {}
    g0_note = f"g0 = {rdf}{' phi_c = %g' % phi_c if phi_c is not None else ''}, ell = {ell}, J = {J}"
    rows = table2(mods, rdf=rdf, rdf_params=rdf_params, correlation_length=ell, J=J, phi=phi_point, e=e, k_stars=ks, g0_f=g0_f)
    params = {
        "command": "shear",
        "e": e,
        "d": d,
        "rho": rho,
        "shear_rate": shear_rate,
        "k_star": ks,
        "phi": phis,
        "phi_point": phi_point,
        "models": mods,
        "correlation_length": ell,
        "g0_f": g0_f,
        "rdf": rdf,
        "phi_c": phi_c,
        "J": J,
        "balance": "Gamma/ell = tau * shear_rate (conventions §7)",
        "table": rows,
    }
    paths = plotting.write_figure(Path(out), "shear", fig, cols, params)
    tcols = {key: [r.get(key, float("nan")) for r in rows] for key in rows[0]}
    for r in rows:
        for key in r:
            if key not in tcols:
                tcols[key] = [rr.get(key, float("nan")) for rr in rows]
    plotting.write_csv(Path(out) / "shear_table.csv", {k: np.asarray(vv, dtype=object) for k, vv in tcols.items()})
    click.echo(format_table2(rows, g0_note))
    click.echo("wrote " + ", ".join(str(p) for p in paths + [Path(out) / "shear_table.csv"]))


# ---------------------------------------------------------------------------- sskt regime-map
@click.command("regime-map", short_help="Regime maps T_e/T_k on (k*, phi) for frictional spheres (paper Fig. 6).")
@config_option
@click.option("--mu", "mu_list", default="0.1,0.5,1.0", show_default=True, help="friction coefficients [-], one panel each")
@click.option("--e", "e", type=v.FLOAT, default=0.7, show_default=True, help="particle normal restitution [-] (in H, t_c, J)")
@click.option("--phi-c", "phi_c_list", default="", help="phi_c(mu) [-], comma-separated, one per mu (default: documented table)")
@click.option("--levels", default=",".join(str(x) for x in LEVELS), show_default=True, help="T_e/T_k contour levels [-]")
@click.option("--H", "H", default="paper", show_default=True, type=click.Choice(["paper", "exact"]),
              help="elastic-energy factor H [-]: printed Eq. 3.9 or exact")
@click.option("--k-star-min", type=v.FLOAT, default=1.0, show_default=True, help="smallest reduced stiffness k* [-]")
@click.option("--k-star-max", type=v.FLOAT, default=1e10, show_default=True, help="largest reduced stiffness k* [-]")
@click.option("--n-k-star", type=click.IntRange(2, 100000), default=161, show_default=True)
@click.option("--phi-min", type=v.FLOAT, default=0.05, show_default=True, help="smallest solid fraction [-]")
@click.option("--phi-max", type=v.FLOAT, default=None, help="largest solid fraction [-] (default: phi_c(mu) - 0.002)")
@click.option("--n-phi", type=click.IntRange(2, 100000), default=120, show_default=True)
@out_option("sskt-out/regime-map")
def regime_map_cmd(mu_list, e, phi_c_list, levels, H, k_star_min, k_star_max, n_k_star, phi_min, phi_max, n_phi, out):
    """Regime maps T_e/T_k on (k*, phi) for frictional spheres (paper Fig. 6), one panel per mu."""
    mus = floats("mu", mu_list)
    pcs = floats("phi_c", phi_c_list) if phi_c_list else [phi_c_default(m) for m in mus]
    if len(pcs) == 1 and len(mus) > 1:
        pcs = pcs * len(mus)
    if len(pcs) != len(mus):
        raise v.ParameterError(f"phi_c has {len(pcs)} values for {len(mus)} values of mu")
    lv = floats("levels", levels)
    v.positive("k_star_min", k_star_min)
    if not k_star_min < k_star_max:
        raise v.ParameterError(f"k_star_min = {k_star_min:g} must be below k_star_max = {k_star_max:g}")
    ks = np.logspace(np.log10(k_star_min), np.log10(k_star_max), n_k_star)
    # the grids of every panel (T*, g0, T_e/T_k, contours, and the grid CSV's columns): about 12 float64 per point
    need = 12 * 8 * n_k_star * n_phi * len(mus)
    have = v.available_memory()
    if have is not None and need > have:
        raise v.ParameterError(f"n_k_star = {n_k_star} and n_phi = {n_phi} over {len(mus)} panel(s) need about "
                               f"{need / 2**30:.3g} GiB, more than the {have / 2**30:.3g} GiB available: use coarser grids")
    v.writable_folder(out)
    maps = []
    for mu, pc in zip(mus, pcs):
        top = pc - 0.002 if phi_max is None else phi_max
        if not phi_min < top:
            raise v.ParameterError(f"phi_min = {phi_min:g} must be below phi_max = {top:g} (phi_c = {pc:g})")
        maps.append(solve_regime_map(mu, e, np.linspace(phi_min, top, n_phi), ks, phi_c=pc, levels=lv, H=H))
    fig, cols = plotting.regime_figure(maps)
    params = {
        "command": "regime-map",
        "mu": mus,
        "phi_c": pcs,
        "e": e,
        "e_eff": [m.e_eff for m in maps],
        "H": H,
        "H_value": maps[0].H,
        "levels": lv,
        "k_star": [k_star_min, k_star_max, n_k_star],
        "phi": [phi_min, phi_max, n_phi],  # phi_max null: phi_c(mu) - 0.002, as phi_max_used says
        "phi_max_used": [float(m.phi[-1]) for m in maps],
        "g0": "chialvo-sundaresan",
        "T_star": "max[2 J(e)/(15(1-e_eff^2)), 0.06/sqrt(phi_c-phi)] (conventions §8)",
        "closed_form": "k* = 12 H^2 phi^2 g0^2 T* (pi^2 + ln^2 e)/c^2",
        "nan": "k_star_grid and rel_diff are nan at a phi where the level T_e/T_k lies outside the grid's k* range "
               "(no grid value there); k_star_closed is defined at every phi",
    }
    paths = plotting.write_figure(Path(out), "regime_map", fig, cols, params)
    plotting.write_csv(Path(out) / "regime_map_grid.csv", plotting.regime_grid_columns(maps))
    rows = []
    off = []  # contours that miss the grid
    for m in maps:
        for level, cl in m.contours.items():
            ok = np.isfinite(cl["k_star_grid"])
            i5 = int(np.argmin(np.abs(m.phi - 0.5)))
            rows.append(
                [
                    f"{m.mu:g}",
                    f"{m.phi_c:g}",
                    f"{level:g}",
                    f"{cl['k_star_closed'][i5]:.4g}",
                    f"{m.phi[i5]:.3f}",
                    f"{int(ok.sum())}/{ok.size}",
                    f"{np.nanmax(np.abs(cl['rel_diff'])):.2e}" if ok.any() else "n/a",
                ]
            )
            if not ok.any():
                off.append(f"T_e/T_k = {level:g} (mu = {m.mu:g})")
    click.echo(f"regime map: e = {e:g}, H = {H} ({maps[0].H:.6f}), g0 = Chialvo-Sundaresan")
    click.echo(_table(["mu", "phi_c", "T_e/T_k", "k* at phi", "phi", "phi on grid", "max |grid/closed-1|"], rows))
    if off:
        click.echo(f"sskt: note: no point of the grid (k* in [{k_star_min:g}, {k_star_max:g}]) lies on the contour "
                   f"{', '.join(off)}: its k* at phi is the closed form's alone", err=True)
    click.echo("wrote " + ", ".join(str(p) for p in paths + [Path(out) / "regime_map_grid.csv"]))


#: the name sskt.cli registers
regime_map = regime_map_cmd
