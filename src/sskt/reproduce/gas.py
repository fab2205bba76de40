"""Figures 1–5: elastic (e = 1) homogeneous gases in a periodic cube.

With e = 1 nothing is dissipated: the total temperature T_g = T_k + T_e/3 stays at the initial T_k0
while part of it moves into elastic energy, and after a few collisions per particle the gas is
steady. The paper measures, at steady state, N T_e/(N_col T_k) (fig. 1, Eq. 3.17), T_e/T_k
(figs. 2a–b, Eq. 3.18), the fraction of binary collisions (fig. 3, Eq. 3.19), the collision
frequency f/f_KT (fig. 4, its Eq. for f) and f, p_kin, p_col (fig. 5).

Parameter choice (the paper gives only φ and t_c/t_f): d = 1 mm, ρ = 2500 kg/m³, T_k0 = 10⁻² m²/s²,
and k chosen so that t_c f_KT(T_k0) hits the target t_c/t_f (for fig. 1: k fixed, T_g0 varied, as
the paper does). Every model is evaluated at the DEM-measured (φ, T_k), and the x axis is the
*measured* t_c/t_f = t_c f_KT(T_k) (lower than the target, as T_e takes up energy).

All recipes here share one set of runs (cached by case hash), so ``all`` runs each gas once.
"""

from __future__ import annotations

import math

import numpy as np

from .. import Material, model
from ..theory.scales import k_for_tc_over_tf
from .core import ERR_JACKKNIFE, Context, Sample, block_mean, claim, derive, figure, fnum, not_measured, pm, recipe, \
    rms, rms_rel_err, save_figure, write_csv

D, RHO, T0 = 1e-3, 2500.0, 1e-2
MODEL_NAMES = ("classical", "berzi-jenkins", "sskt", "sskt-corrected")
STYLE = {
    "classical": dict(color="k", ls="-", label="classical KT"),
    "berzi-jenkins": dict(color="tab:green", ls="-.", label="Berzi & Jenkins"),
    "berzi-jenkins-extended": dict(color="tab:olive", ls=":", label="extended B&J"),
    "sskt": dict(color="tab:red", ls="--", label="SSKT (paper)"),
    "sskt-corrected": dict(color="tab:purple", ls=":", label="SSKT corrected"),
}


def stiffness_for(kappa: float, phi: float, T_k0: float, e: float = 1.0, d: float = D, rho: float = RHO) -> float:
    """k [N/m] such that t_c f_KT(φ, T_k0) = κ, with the classical model's g0 (Eq. 3.5; :mod:`sskt.theory.scales`)."""
    probe = Material(d=d, rho=rho, k=1.0, e=e)
    return k_for_tc_over_tf(probe, phi, T_k0, kappa, g0=model("classical", probe).g0(phi))


def gas_case(ctx: Context, phi: float, kappa: float, *, e: float = 1.0, T_k0: float = T0, k: float | None = None,
             n: int, seed: int = 1, equil: float, average: float, samples: int = 60) -> tuple[dict, Material]:
    """A periodic-gas case: equilibrate ``equil`` and average ``average`` collisions per particle."""
    if k is None:
        k = stiffness_for(kappa, phi, T_k0, e)
    mat = Material(d=D, rho=RHO, k=k, e=e)
    f0 = model("classical", mat).collision_frequency_kt(phi, T_k0)
    t_eq, t_av = equil / f0, average / f0
    case = {
        "material": {"d": D, "rho": RHO, "k": float(k), "e": float(e), "mu": 0.0},
        "system": {"n_particles": int(n), "phi": float(phi), "seed": int(seed)},
        "initial": {"T_k": float(T_k0)},
        "run": {"dt_per_contact": 50.0, "duration": t_eq + t_av, "sample_every": t_av / samples,
                "average_after": t_eq},
        "flow": {"kind": "periodic"},
    }
    return case, mat


def analyse_gas(series: dict, mat: Material, phi: float, n: int, t_avg: float) -> dict:
    """Steady-state means ± block standard errors of everything figs 1–5 plot, and the models there."""
    sel = series["t"] >= t_avg * (1 - 1e-9)
    s = {c: np.asarray(v)[sel] for c, v in series.items()}
    kt = model("classical", mat)
    out: dict = {"phi": phi, "k": mat.k, "t_c": mat.contact_time, "n_samples": int(sel.sum())}
    out["T_k"], out["T_k_se"] = block_mean(s["T_k"])
    out["T_e"], out["T_e_se"] = block_mean(s["T_e"])
    out["Te_Tk"], out["Te_Tk_se"] = block_mean(s["T_e"] / s["T_k"])
    out["kappa"] = kt.tc_over_tf(phi, out["T_k"])  # measured t_c/t_f
    f_kt = kt.collision_frequency_kt(phi, s["T_k"])
    out["kappa_se"] = 0.5 * out["kappa"] * out["T_k_se"] / out["T_k"]
    ncol = s["n_contacts"] / n
    out["Ncol_N"], out["Ncol_N_se"] = block_mean(ncol)
    with np.errstate(divide="ignore", invalid="ignore"):
        out["eq317"], out["eq317_se"] = block_mean(s["T_e"] / (s["T_k"] * ncol))
    out["Te_Tk_over_kappa"], out["Te_Tk_over_kappa_se"] = block_mean(s["T_e"] / s["T_k"] / (mat.contact_time * f_kt))
    if "collision_rate" in s:
        out["f"], out["f_se"] = block_mean(s["collision_rate"])
        out["f_fKT"], out["f_fKT_se"] = block_mean(s["collision_rate"] / f_kt)
    if "binary_fraction" in s:
        out["P_binary"], out["P_binary_se"] = block_mean(s["binary_fraction"])
    if "mean_contact_duration" in s:
        out["tDEM_tc"], out["tDEM_tc_se"] = block_mean(s["mean_contact_duration"] / mat.contact_time)
    for c in ("p_kin", "p_col"):
        out[c], out[c + "_se"] = block_mean(s[c])
    cols = {"T_k": s["T_k"], "T_e": s["T_e"], "Te_Tk": s["T_e"] / s["T_k"], "p_kin": s["p_kin"], "p_col": s["p_col"]}
    for c, src in (("f", "collision_rate"), ("P_binary", "binary_fraction")):
        if src in s:
            cols[c] = s[src]
    if "collision_rate" in s:
        cols["f_fKT"] = s["collision_rate"] / f_kt
    with np.errstate(divide="ignore", invalid="ignore"):
        cols["eq317"] = s["T_e"] / (s["T_k"] * ncol)
    out["_sample"] = Sample.from_series(cols)
    out["models"], out["rel"], out["_model_objs"] = {}, {}, {}
    for name in MODEL_NAMES:
        m = model(name, mat)
        out["_model_objs"][name] = m
        T = out["T_k"]
        out["models"][name] = {
            "Te_Tk": m.elastic_temperature(phi, T) / T, "f_fKT": m.frequency_ratio(phi, T),
            "f": m.collision_frequency(phi, T), "p_kin": m.kinetic_pressure(phi, T), "p_col": m.collisional_pressure(phi, T),
        }
        # model at the measured T_k over the DEM value − 1, with the jackknife error of both
        out["rel"][name] = {q: list(derive(model_rel(m, phi, q), out["_sample"])) for q in MODEL_QUANTITIES if q in cols}
    return out


#: what a model predicts of a gas, as (model method, DEM column): model(φ, T_k) against the DEM mean
MODEL_QUANTITIES = {
    "Te_Tk": (lambda m, phi, T: m.elastic_temperature(phi, T) / T, "Te_Tk"),
    "f_fKT": (lambda m, phi, T: m.frequency_ratio(phi, T), "f_fKT"),
    "f": (lambda m, phi, T: m.collision_frequency(phi, T), "f"),
    "p_col": (lambda m, phi, T: m.collisional_pressure(phi, T), "p_col"),
    "p_kin": (lambda m, phi, T: m.kinetic_pressure(phi, T), "p_kin"),
}


def model_rel(m, phi: float, quantity: str):
    """``fn(means)``: the model's ``quantity`` at the measured T_k over the DEM's mean, minus 1."""
    pred, col = MODEL_QUANTITIES[quantity]
    return lambda mm: float(pred(m, phi, mm["T_k"])) / mm[col] - 1.0


def rel_stat(pts, name: str, quantity: str, stat=rms) -> tuple[float, float]:
    """``stat`` (default RMS) over the points of model ``name``'s relative error in ``quantity``, and its
    jackknife error (each point an independent run)."""
    mats = [p["_model_objs"][name] for p in pts]
    fns = [model_rel(m, p["phi"], quantity) for m, p in zip(mats, pts)]
    return derive(lambda *means: stat([f(mm) for f, mm in zip(fns, means)]), *[p["_sample"] for p in pts])


def rel_diff(pts, worse: str, better: str, quantity: str) -> tuple[float, float]:
    """RMS relative error of model ``worse`` minus that of ``better`` (positive: ``better`` is closer),
    with its jackknife error (the two share the DEM points)."""
    fw = [model_rel(p["_model_objs"][worse], p["phi"], quantity) for p in pts]
    fb = [model_rel(p["_model_objs"][better], p["phi"], quantity) for p in pts]
    return derive(lambda *means: rms([f(m) for f, m in zip(fw, means)]) - rms([f(m) for f, m in zip(fb, means)]),
                  *[p["_sample"] for p in pts])


def gas_sizes(ctx: Context) -> dict:
    return ctx.pick(
        tiny=dict(n=250, equil=2.0, average=4.0, phis=(0.3,), kappas=(0.1, 0.38)),
        quick=dict(n=800, equil=3.0, average=10.0, phis=(0.1, 0.3, 0.5), kappas=(0.07, 0.22, 0.38)),
        full=dict(n=3000, equil=5.0, average=30.0, phis=(0.1, 0.2, 0.3, 0.4, 0.5), kappas=(0.07, 0.16, 0.22, 0.30, 0.38)),
    )


def equilibration(sz: dict, phi: float) -> float:
    """Collisions per particle discarded before averaging: the initial packing's structure relaxes
    slowly when dense (at phi = 0.5, f/f_KT is 12 % high after 3 collisions and within 2 % after 20)."""
    return sz["equil"] + 60.0 * phi**2


def gas_specs(ctx: Context, phis=None, kappas=None) -> list[tuple[float, float, dict, Material, str]]:
    """The shared e = 1 gases: (phi, t_c/t_f target, case, material, tag) of each."""
    sz = gas_sizes(ctx)
    specs = []
    for phi in phis or sz["phis"]:
        for kappa in kappas or sz["kappas"]:
            case, mat = gas_case(ctx, phi, kappa, n=sz["n"], equil=equilibration(sz, phi), average=sz["average"])
            specs.append((phi, kappa, case, mat, f"gas_phi{phi:g}_tctf{kappa:g}"))
    return specs


def gas_runs(ctx: Context, phis=None, kappas=None) -> list[tuple[dict, str]]:
    """The DEM runs of :func:`gas_points` (for :func:`sskt.reproduce.core.recipe`'s ``runs``)."""
    return [(case, tag) for _, _, case, _, tag in gas_specs(ctx, phis, kappas)]


def gas_points(ctx: Context, phis=None, kappas=None) -> list[dict]:
    """Run (or load) the shared e = 1 gases and analyse them."""
    sz = gas_sizes(ctx)
    pts = []
    for phi, kappa, case, mat, tag in gas_specs(ctx, phis, kappas):
        series = ctx.dem(case, tag)
        p = analyse_gas(series, mat, phi, sz["n"], case["run"]["average_after"])
        p["kappa_target"] = kappa
        tk = series["T_k"]
        p["series"] = {"t": series["t"], "Te_Tk": series["T_e"] / tk,
                       "Te_Tk_eq318": model("sskt", mat).elastic_temperature(phi, tk) / tk}
        pts.append(p)
    return pts


def _choices(ctx: Context, extra: str = "") -> dict:
    sz = gas_sizes(ctx)
    return {
        "particles": f"d = {D:g} m, rho = {RHO:g} kg/m^3 (the paper gives only phi and t_c/t_f)",
        "stiffness": f"k chosen so that t_c f_KT(T_k0) equals the target t_c/t_f; T_k0 = {T0:g} m^2/s^2; e = 1",
        "run": f"N = {sz['n']}, dt = t_c/50, equilibrate {sz['equil']:g} + 60 phi^2 and average {sz['average']:g} collisions per particle",
        "errors": "standard errors from 8 block means of the averaging window",
        "x_axis": "t_c/t_f from the DEM-measured T_k", **({"note": extra} if extra else {}),
    }


def _point_columns(pts, keys) -> dict:
    cols = {}
    for k in keys:
        cols[k] = [p.get(k, math.nan) for p in pts]
    return cols


def _model_errors(pts, quantity: str, names=MODEL_NAMES) -> tuple[dict, dict]:
    """RMS relative error of each model over the points, and its jackknife standard error."""
    got = {n: rel_stat(pts, n, quantity) for n in names} if pts else {n: (math.nan, math.nan) for n in names}
    return {n: v[0] for n, v in got.items()}, {n: v[1] for n, v in got.items()}


def vs_corrected(pts, where: str, quantity: str, label: str) -> dict:
    """The paper's SSKT against sskt-corrected in ``quantity`` over the points: both RMS relative
    errors and their difference (SSKT − corrected, positive: corrected closer) with jackknife errors."""
    sk, sk_se = rel_stat(pts, "sskt", quantity)
    co, co_se = rel_stat(pts, "sskt-corrected", quantity)
    diff, diff_se = rel_diff(pts, "sskt", "sskt-corrected", quantity)
    return {"where": where, "quantity": label, "sskt": sk, "sskt_se": sk_se, "corrected": co, "corrected_se": co_se,
            "diff": diff, "diff_se": diff_se}


def _strip(pts):
    """The points without their series and in-memory objects (for result.json)."""
    return [{k: v for k, v in p.items() if k != "series" and not k.startswith("_")} for p in pts]


# ------------------------------------------------------------------------------------------ fig 1
def _fig1_specs(ctx: Context):
    """fig1's parameters (N, phi, k, the T_g0) and its runs: (T_g0, case, material, tag) of each."""
    sz = gas_sizes(ctx)
    n = ctx.pick(tiny=250, quick=1000, full=2984)
    phi = 0.2
    k = stiffness_for(0.1, phi, T0)  # one material; T_g0 varied as in the paper
    T_list = ctx.pick(tiny=(T0,), quick=(0.25 * T0, T0, 4 * T0), full=(0.1 * T0, 0.25 * T0, T0, 4 * T0, 10 * T0))
    specs = []
    for T_g0 in T_list:
        case, mat = gas_case(ctx, phi, 0.0, T_k0=T_g0, k=k, n=n, equil=equilibration(sz, phi), average=sz["average"])
        specs.append((T_g0, case, mat, f"fig1_Tg{T_g0:g}"))
    return n, phi, k, T_list, specs


def _fig1_runs(ctx: Context) -> list[tuple[dict, str]]:
    return [(case, tag) for _, case, _, tag in _fig1_specs(ctx)[-1]]


@recipe("fig1", "N T_e/(N_col T_k) at several initial T_g, e = 1, phi = 0.2 (Eq. 3.17)", runs=_fig1_runs)
def fig1(ctx: Context) -> dict:
    n, phi, k, T_list, specs = _fig1_specs(ctx)
    pts = []
    fig, ax = figure()
    traces = {}  # the plotted DEM series, one pair of columns per T_g0
    for i, (T_g0, case, mat, tag) in enumerate(specs):
        series = ctx.dem(case, tag)
        p = analyse_gas(series, mat, phi, n, case["run"]["average_after"])
        p["T_g0"] = T_g0
        pts.append(p)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = series["T_e"] / (series["T_k"] * series["n_contacts"] / n)
        traces[f"t_over_tc_{i}"] = series["t"] / mat.contact_time
        traces[f"NTe_NcolTk_dem_{i}"] = r
        ax[0, 0].plot(series["t"] / mat.contact_time, r, ".", ms=3, label=f"DEM, T_g0 = {T_g0:g} m²/s² (t_c/t_f = {p['kappa']:.2f})")
    H = pts[0]["models"]["sskt"]["Te_Tk"] / pts[0]["kappa"]  # = material H (printed); 1 at e = 1
    mat = Material(d=D, rho=RHO, k=k, e=1.0)
    ax[0, 0].axhline(mat.H, color="tab:red", ls="--", label=f"Eq. 3.17: H = {mat.H:.3f}")
    ax[0, 0].set(xlabel="t / t_c", ylabel="N T_e / (N_col T_k)", ylim=(0, 1.6), title="fig1: e = 1, φ = 0.2")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig1.png")
    write_csv(ctx.out / "fig1.csv", _point_columns(pts, ["T_g0", "T_k", "T_k_se", "kappa", "Ncol_N", "Ncol_N_se", "eq317", "eq317_se"]),
              {"phi": phi, "e": 1.0, "k [N/m]": k, "N": n, "H": mat.H})
    write_csv(ctx.out / "fig1_series.csv", traces,
              {"phi": phi, "e": 1.0, "k [N/m]": k, "N": n, "H": mat.H, "T_g0 [m^2/s^2]": [p["T_g0"] for p in pts],
               "columns": "t_over_tc_i = t/t_c and NTe_NcolTk_dem_i = N T_e/(N_col T_k) (reduced) of the run at the "
                          "i-th T_g0; empty: no contact at that time (0/0)"})
    mean, err = derive(lambda *m: np.mean([x["eq317"] for x in m]), *[p["_sample"] for p in pts])
    worst, worst_se = derive(lambda *m: max(abs(x["eq317"] / mat.H - 1) for x in m), *[p["_sample"] for p in pts])
    del H
    return {
        "title": "N T_e/(N_col T_k) vs time at several T_g0 (e = 1, phi = 0.2)",
        "choices": _choices(ctx, f"fig1: k = {k:.4g} N/m fixed, T_g0 = {', '.join(f'{t:g}' for t in T_list)} m^2/s^2, N = {n}"),
        "metrics": {"H": mat.H, "ratio_mean": mean, "ratio_mean_se": err, "max_rel_dev": worst, "points": _strip(pts)},
        "claims": [claim("eq3.17", "Eq. 3.17: N T_e/(N_col T_k) = H at e = 1, whatever T_g",
                         "'good agreement' with H (= 1 at e = 1)",
                         quantity=f"largest |(N T_e/(N_col T_k))/H − 1| over T_g0 = {', '.join(f'{t:g}' for t in T_list)} m²/s²",
                         measured=100 * worst, error=100 * worst_se, unit="%", error_kind=ERR_JACKKNIFE,
                         test="|x|<", threshold=5.0, note=f"mean over T_g0 {mean:.4f} ± {err:.2g} (H = {mat.H:.4f})")],
        "figures": [png],
    }


# ------------------------------------------------------------------------------------------ fig 2a
def _fig2a_kappas(ctx: Context) -> tuple:
    return ctx.pick(tiny=(0.1, 0.38), quick=(0.07, 0.22, 0.38), full=(0.07, 0.16, 0.22, 0.30, 0.38))


@recipe("fig2a", "T_e/T_k vs time at several t_c/t_f, vs Eq. 3.18",
        runs=lambda ctx: gas_runs(ctx, phis=(0.3,), kappas=_fig2a_kappas(ctx)))
def fig2a(ctx: Context) -> dict:
    kappas = _fig2a_kappas(ctx)
    pts = gas_points(ctx, phis=(0.3,), kappas=kappas)
    fig, ax = figure()
    cols = {}
    for i, p in enumerate(pts):
        s = p["series"]
        c = f"C{i}"
        ax[0, 0].plot(s["t"] / p["t_c"], s["Te_Tk"], ".", ms=3, color=c, label=f"DEM t_c/t_f = {p['kappa']:.2f}")
        ax[0, 0].plot(s["t"] / p["t_c"], s["Te_Tk_eq318"], "-", color=c, lw=1)
        cols[f"t_over_tc_{i}"] = s["t"] / p["t_c"]
        cols[f"Te_Tk_dem_{i}"] = s["Te_Tk"]
        cols[f"Te_Tk_eq318_{i}"] = s["Te_Tk_eq318"]
    ax[0, 0].set(xlabel="t / t_c", ylabel="T_e / T_k", title="fig2a: φ = 0.3, e = 1 (lines: Eq. 3.18)")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig2a.png")
    write_csv(ctx.out / "fig2a.csv", cols, {"phi": 0.3, "e": 1.0, "kappa_targets": list(kappas)})
    rel = [p["rel"]["sskt"]["Te_Tk"][0] for p in pts]
    rel_se = [p["rel"]["sskt"]["Te_Tk"][1] for p in pts]
    f_first, f_last = (model_rel(pts[i]["_model_objs"]["sskt"], 0.3, "Te_Tk") for i in (0, -1))
    grow, grow_se = derive(lambda a, b: abs(f_last(b)) - abs(f_first(a)), pts[0]["_sample"], pts[-1]["_sample"])
    return {
        "title": "T_e/T_k vs time (phi = 0.3, e = 1) vs Eq. 3.18",
        "choices": _choices(ctx, "phi = 0.3 (the paper does not state it for fig. 2a)"),
        "metrics": {"kappa": [p["kappa"] for p in pts], "Te_Tk": [p["Te_Tk"] for p in pts],
                    "Te_Tk_se": [p["Te_Tk_se"] for p in pts], "eq318_rel_err": rel, "eq318_rel_err_se": rel_se},
        "claims": [claim("eq3.18-small", "Eq. 3.18 T_e/T_k = H t_c/t_f 'matches very well' at the smallest t_c/t_f",
                         f"t_c/t_f = {kappas[0]}: very good",
                         quantity=f"Eq. 3.18 at the DEM's T_k over the DEM's T_e/T_k − 1 (measured t_c/t_f = {pts[0]['kappa']:.3f})",
                         measured=100 * rel[0], error=100 * rel_se[0], unit="%", error_kind=ERR_JACKKNIFE,
                         test="|x|<", threshold=5.0),
                   claim("eq3.18-deteriorates", "Eq. 3.18 deteriorates as t_c/t_f grows",
                         "error grows with t_c/t_f",
                         quantity=(f"|Eq. 3.18/DEM − 1| at t_c/t_f = {pts[-1]['kappa']:.3f} minus that at "
                                   f"{pts[0]['kappa']:.3f} (at the largest: {100 * rel[-1]:+.1f} ± {100 * rel_se[-1]:.1f} %)"),
                         measured=100 * grow, error=100 * grow_se, unit="%", error_kind=ERR_JACKKNIFE,
                         test=">", threshold=0.0)],
        "figures": [png],
    }


# ------------------------------------------------------------------------------------------ fig 2b
@recipe("fig2b", "T_e/T_k vs t_c/t_f for phi = 0.1-0.5, vs H t_c/t_f", runs=gas_runs)
def fig2b(ctx: Context) -> dict:
    pts = gas_points(ctx)
    fig, ax = figure(2)
    x = np.linspace(0, 0.45, 50)
    mat1 = Material(d=D, rho=RHO, k=1e3, e=1.0)
    curves = {"tc_over_tf": x, "Te_Tk_H_kappa": mat1.H * x}
    ax[0, 0].plot(x, curves["Te_Tk_H_kappa"], "k--", label="H t_c/t_f (printed H = H_exact at e = 1)")
    for i, phi in enumerate(sorted({p["phi"] for p in pts})):
        q = [p for p in pts if p["phi"] == phi]
        curves[f"Te_Tk_corrected_phi{phi:g}"] = mat1.H * x / (1 + (1 - phi) * x)
        curves[f"Te_Tk_over_kappa_corrected_phi{phi:g}"] = 1 / (1 + (1 - phi) * x)
        ax[0, 0].errorbar([p["kappa"] for p in q], [p["Te_Tk"] for p in q], yerr=[p["Te_Tk_se"] for p in q], fmt="o",
                          color=f"C{i}", label=f"DEM φ = {phi:g}")
        ax[0, 0].plot(x, curves[f"Te_Tk_corrected_phi{phi:g}"], ":", color=f"C{i}", lw=1)
        ax[0, 1].errorbar([p["kappa"] for p in q], [p["Te_Tk_over_kappa"] for p in q],
                          yerr=[p["Te_Tk_over_kappa_se"] for p in q], fmt="o", color=f"C{i}", label=f"DEM φ = {phi:g}")
        ax[0, 1].plot(x, curves[f"Te_Tk_over_kappa_corrected_phi{phi:g}"], ":", color=f"C{i}", lw=1)
    ax[0, 0].set(xlabel="t_c/t_f (measured T_k)", ylabel="T_e / T_k", title="fig2b (dotted: corrected, reduced f)")
    ax[0, 1].axhline(1.0, color="k", ls="--", label="Eq. 3.18 (H = 1)")
    ax[0, 1].set(xlabel="t_c/t_f", ylabel="(T_e/T_k) / (t_c/t_f)", title="dotted: 1/(1+(1−φ) t_c/t_f)")
    ax[0, 0].legend(fontsize=7)
    ax[0, 1].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig2b.png")
    keys = ["phi", "kappa_target", "kappa", "kappa_se", "T_k", "T_k_se", "Te_Tk", "Te_Tk_se", "Te_Tk_over_kappa", "Te_Tk_over_kappa_se"]
    cols = _point_columns(pts, keys)
    for n in MODEL_NAMES:
        cols[f"Te_Tk_{n}"] = [p["models"][n]["Te_Tk"] for p in pts]
    write_csv(ctx.out / "fig2b.csv", cols, {"e": 1.0, "H": mat1.H})
    write_csv(ctx.out / "fig2b_curves.csv", curves,
              {"e": 1.0, "H": mat1.H, "columns": "the plotted lines (reduced): H t_c/t_f and, at each phi, the corrected "
                                                  "H t_c/t_f/(1+(1-phi) t_c/t_f) and 1/(1+(1-phi) t_c/t_f)"})
    # the paper's 10 % claim at t_c/t_f = 0.4: the phi = 0.3 point nearest 0.4 (or any phi if none)
    cand = [p for p in pts if p["phi"] == 0.3] or pts
    p4 = min(cand, key=lambda p: abs(p["kappa"] - 0.4))
    rel, rel_se = p4["rel"]["sskt"]["Te_Tk"]
    dil = [p for p in pts if p["phi"] <= 0.1]
    claims = [claim("te-10pct", "SSKT T_e/T_k within 10 % of DEM at t_c/t_f ≈ 0.4",
                    "< 10 % difference at t_c/t_f = 0.4",
                    quantity=f"SSKT at the DEM's T_k over the DEM's T_e/T_k − 1 (φ = {p4['phi']:g}, measured t_c/t_f = {p4['kappa']:.3f})",
                    measured=100 * rel, error=100 * rel_se, unit="%", error_kind=ERR_JACKKNIFE, test="|x|<", threshold=10.0)]
    if dil:
        pd = max(dil, key=lambda p: p["kappa"])
        kt = model("classical", pd["_model_objs"]["sskt"].material)
        dev, dev_se = derive(lambda m: m["Te_Tk"] / (mat1.H * kt.tc_over_tf(pd["phi"], m["T_k"])) - 1, pd["_sample"])
        claims.append(claim("te-dilute", "Eq. 3.18 at phi = 0.1 (beyond the paper's fit range)",
                            "dots for phi = 0.1–0.5 follow H t_c/t_f",
                            quantity=f"(T_e/T_k)/(H t_c/t_f) − 1 of the DEM at φ = {pd['phi']:g}, measured t_c/t_f = {pd['kappa']:.3f}",
                            measured=100 * dev, error=100 * dev_se, unit="%", error_kind=ERR_JACKKNIFE, test="|x|<",
                            threshold=10.0))
    rms_te, rms_te_se = _model_errors(pts, "Te_Tk")
    return {
        "title": "T_e/T_k vs t_c/t_f, phi = 0.1-0.5 (e = 1)",
        "choices": _choices(ctx),
        "metrics": {"model_rms_rel_err_Te_Tk": rms_te, "model_rms_rel_err_Te_Tk_se": rms_te_se, "points": _strip(pts),
                    "vs_corrected": [vs_corrected(pts, "fig2b gases, e = 1", "Te_Tk", "T_e/T_k")]},
        "claims": claims, "figures": [png],
    }


# ------------------------------------------------------------------------------------------ fig 3
@recipe("fig3", "Fraction of binary collisions vs t_c/t_f, vs exp(-2 t_c/t_f)", runs=gas_runs)
def fig3(ctx: Context) -> dict:
    pts = [p for p in gas_points(ctx) if "P_binary" in p]
    fig, ax = figure()
    x = np.linspace(0, 0.45, 50)
    ax[0, 0].plot(x, np.exp(-2 * x), "k--", label="Eq. 3.19: exp(−2 t_c/t_f)")
    for i, phi in enumerate(sorted({p["phi"] for p in pts})):
        q = [p for p in pts if p["phi"] == phi]
        ax[0, 0].errorbar([p["kappa"] for p in q], [p["P_binary"] for p in q], yerr=[p["P_binary_se"] for p in q],
                          fmt="o", color=f"C{i}", label=f"DEM φ = {phi:g}")
    ax[0, 0].set(xlabel="t_c/t_f", ylabel="binary contacts / all contacts", title="fig3 (e = 1)")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig3.png")
    cols = _point_columns(pts, ["phi", "kappa", "P_binary", "P_binary_se", "tDEM_tc", "tDEM_tc_se"])
    cols["exp_m2kappa"] = [math.exp(-2 * p["kappa"]) for p in pts]
    write_csv(ctx.out / "fig3.csv", cols, {"e": 1.0, "definition": "contacts whose partners touched no third particle during the contact"})
    write_csv(ctx.out / "fig3_curves.csv", {"tc_over_tf": x, "exp_m2kappa": np.exp(-2 * x)},
              {"e": 1.0, "columns": "the plotted line (reduced): Eq. 3.19, exp(-2 t_c/t_f)"})
    dev = np.array([p["P_binary"] - math.exp(-2 * p["kappa"]) for p in pts])
    cand = [p for p in pts if p["phi"] == 0.3] or pts
    p4 = min(cand, key=lambda p: abs(p["kappa"] - 0.4)) if cand else None
    kts = [model("classical", p["_model_objs"]["sskt"].material) for p in pts]

    def worst_dev(*means):  # t_c/t_f from each run's own T_k, so its error enters too
        return max(abs(m["P_binary"] - math.exp(-2 * kt.tc_over_tf(p["phi"], m["T_k"]))) for m, kt, p in zip(means, kts, pts))

    if pts:
        wd, wd_se = derive(worst_dev, *[p["_sample"] for p in pts])
        nb, nb_se = derive(lambda m: 100 * (1 - m["P_binary"]), p4["_sample"])
        claims = [
            claim("p-binary", "P_binary = exp(−2 t_c/t_f) (Eq. 3.19)", "Eq. 3.19 from probability analysis",
                  quantity=f"largest |DEM P_binary − exp(−2 t_c/t_f)| over {len(pts)} gases (t_c/t_f from the DEM's T_k)",
                  measured=wd, error=wd_se, error_kind=ERR_JACKKNIFE, test="|x|<", threshold=0.05),
            claim("nonbinary-65", "about 65 % of collisions are non-binary at t_c/t_f = 0.4", "≈ 65 %",
                  quantity=f"DEM non-binary share of contacts at measured t_c/t_f = {p4['kappa']:.3f}, φ = {p4['phi']:g}",
                  measured=nb, error=nb_se, unit="%", center=65.0, error_kind=ERR_JACKKNIFE, test="|x|<", threshold=10.0),
        ]
    else:
        claims = [not_measured("p-binary", "P_binary = exp(−2 t_c/t_f) (Eq. 3.19)", "Eq. 3.19",
                               "largest |DEM P_binary − exp(−2 t_c/t_f)|", "the engine records no contact events")]
    return {"title": "Binary collisions vs t_c/t_f", "choices": _choices(ctx),
            "metrics": {"max_abs_dev": float(np.max(np.abs(dev))) if len(dev) else None, "points": _strip(pts)},
            "claims": claims, "figures": [png]}


# ------------------------------------------------------------------------------------------ fig 4
def _rescaled(p, key: str) -> float:
    """(1 + (1 − φ) t_c/t_f) times the point's ``key`` (fig4b)."""
    return (1 + (1 - p["phi"]) * p["kappa"]) * p[key]


def _fig4_phis(ctx: Context) -> tuple:
    if ctx.size == "full":
        return (0.3, 0.4, 0.5)
    return tuple(p for p in gas_sizes(ctx)["phis"] if p >= 0.3) or (0.3,)


@recipe("fig4", "f/f_KT vs t_c/t_f at phi = 0.3, 0.4, 0.5 and the rescaled ratio",
        runs=lambda ctx: gas_runs(ctx, phis=_fig4_phis(ctx)))
def fig4(ctx: Context) -> dict:
    phis = _fig4_phis(ctx)
    pts = [p for p in gas_points(ctx, phis=phis) if "f_fKT" in p]
    fig, ax = figure(2)
    x = np.linspace(0, 0.45, 50)
    bj_ratio = model("berzi-jenkins", Material(d=D, rho=RHO, k=1e3, e=1.0))
    ratio_bj_tc = bj_ratio.contact_time_bj / bj_ratio.material.contact_time  # t_c,BJ / t_c (material-free at e = 1)
    curves = {"tc_over_tf": x}
    for i, phi in enumerate(phis):
        q = [p for p in pts if p["phi"] == phi]
        c = f"C{i}"
        kx = [p["kappa"] for p in q]
        ax[0, 0].errorbar(kx, [p["f_fKT"] for p in q], yerr=[p["f_fKT_se"] for p in q], fmt="o", color=c, label=f"DEM φ = {phi:g}")
        curves[f"f_fKT_sskt_phi{phi:g}"] = 1 / (1 + (1 - phi) * x)
        ax[0, 0].plot(x, curves[f"f_fKT_sskt_phi{phi:g}"], "--", color=c)
        ax[0, 1].errorbar(kx, [_rescaled(p, "f_fKT") for p in q],
                          yerr=[_rescaled(p, "f_fKT_se") for p in q], fmt="o", color=c, label=f"φ = {phi:g}")
    curves["f_fKT_berzi-jenkins"] = 1 / (1 + 2 * ratio_bj_tc * x)
    ax[0, 0].plot(x, curves["f_fKT_berzi-jenkins"], "-.", color="tab:green", label="Berzi & Jenkins")
    ax[0, 0].set(xlabel="t_c/t_f", ylabel="f / f_KT", title="fig4a (dashed: SSKT 1/(1+(1−φ)t_c/t_f))")
    ax[0, 1].axhline(1, color="k", ls="--")
    ax[0, 1].set(xlabel="t_c/t_f", ylabel="(1+(1−φ) t_c/t_f) f/f_KT", title="fig4b", ylim=(0.7, 1.2))
    ax[0, 0].legend(fontsize=7)
    ax[0, 1].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig4.png")
    cols = _point_columns(pts, ["phi", "kappa", "f_fKT", "f_fKT_se"])
    for n in MODEL_NAMES:
        cols[f"f_fKT_{n}"] = [p["models"][n]["f_fKT"] for p in pts]
    cols["f_fKT_rescaled"] = [_rescaled(p, "f_fKT") for p in pts]
    cols["f_fKT_rescaled_se"] = [_rescaled(p, "f_fKT_se") for p in pts]
    write_csv(ctx.out / "fig4.csv", cols, {"e": 1.0, "f_DEM": "new contacts per particle per second (paper's convention)",
                                           "f_fKT_rescaled": "(1 + (1 - phi) t_c/t_f) f/f_KT (fig4b)"})
    write_csv(ctx.out / "fig4_curves.csv", curves,
              {"e": 1.0, "columns": "the plotted lines (reduced): SSKT's f/f_KT = 1/(1+(1-phi) t_c/t_f) at each phi "
                                    "and Berzi & Jenkins' 1/(1+2 (t_c,BJ/t_c) t_c/t_f)"})
    err, err_se = _model_errors(pts, "f_fKT")
    resc = np.array([_rescaled(p, "f_fKT") - 1 for p in pts])
    worst = float(np.max(np.abs(resc))) if len(resc) else math.nan
    diff, diff_se = rel_diff(pts, "berzi-jenkins", "sskt", "f_fKT") if pts else (math.nan, math.nan)
    where = f"{len(pts)} gases at φ = {', '.join(f'{p:g}' for p in phis)}"
    return {
        "title": "Reduced collision frequency f/f_KT", "choices": _choices(ctx),
        "metrics": {"model_rms_rel_err_f_fKT": err, "model_rms_rel_err_f_fKT_se": err_se, "rescaled_max_abs_dev": worst,
                    "vs_corrected": [vs_corrected(pts, "fig4 gases, phi >= 0.3", "f_fKT", "f/f_KT")] if pts else [],
                    "points": _strip(pts)},
        "claims": [
            claim("f-sskt", "f/f_KT = 1/(1+(1−φ) t_c/t_f) at φ = 0.3–0.5", "'nicely correlated' by the DEM",
                  quantity=f"RMS over {where} of SSKT's f/f_KT at the DEM's T_k over the DEM's − 1",
                  measured=100 * err["sskt"], error=100 * err_se["sskt"], unit="%", error_kind=ERR_JACKKNIFE,
                  test="<", threshold=5.0, note=f"largest rescaled deviation {100 * worst:.1f} %"),
            _below_kt(pts),
            claim("f-sskt-vs-bj", "SSKT's frequency closer to the DEM than Berzi & Jenkins'", "SSKT 'matches better'",
                  quantity=(f"RMS relative error of B&J's f/f_KT minus SSKT's over {where} (B&J "
                            f"{100 * err['berzi-jenkins']:.1f} %, SSKT {100 * err['sskt']:.1f} %)"),
                  measured=100 * diff, error=100 * diff_se, unit="%", error_kind=ERR_JACKKNIFE, test=">", threshold=0.0),
        ],
        "figures": [png],
    }


def _below_kt(pts) -> dict:
    """Claim row: the DEM's collision frequency falls below f_KT at the largest t_c/t_f measured."""
    if not pts:
        return not_measured("f-below-kt", "the DEM's collision frequency falls below f_KT as t_c/t_f grows", "",
                            "1 − DEM f/f_KT", "no contact events", test=">", unit="%")
    p = max(pts, key=lambda p: p["kappa"])
    v, e = derive(lambda m: 1 - m["f_fKT"], p["_sample"])
    return claim("f-below-kt", "the DEM's collision frequency falls below f_KT as t_c/t_f grows (fig. 4a)",
                 "'the actual collision frequency is less than the value predicted by the classical KT'",
                 quantity=f"1 − DEM f/f_KT at the largest measured t_c/t_f = {p['kappa']:.3f} (φ = {p['phi']:g})",
                 measured=100 * v, error=100 * e, unit="%", error_kind=ERR_JACKKNIFE, test=">", threshold=0.0)


# ------------------------------------------------------------------------------------------ fig 5
@recipe("fig5", "Collision frequency, p_kin and p_col vs t_c/t_f at phi = 0.3",
        runs=lambda ctx: gas_runs(ctx, phis=(0.3,)))
def fig5(ctx: Context) -> dict:
    pts = [p for p in gas_points(ctx, phis=(0.3,)) if "f" in p]
    fig, ax = figure(2)
    kx = [p["kappa"] for p in pts]
    ax[0, 0].errorbar(kx, [p["f"] for p in pts], yerr=[p["f_se"] for p in pts], fmt="o", color="k", label="DEM")
    ax[0, 1].errorbar(kx, [p["p_col"] for p in pts], yerr=[p["p_col_se"] for p in pts], fmt="o", color="k", label="DEM p_col")
    ax[0, 1].errorbar(kx, [p["p_kin"] for p in pts], yerr=[p["p_kin_se"] for p in pts], fmt="s", color="gray", label="DEM p_kin")
    for n in MODEL_NAMES:
        st = STYLE[n]
        ax[0, 0].plot(kx, [p["models"][n]["f"] for p in pts], marker="x", **st)
        ax[0, 1].plot(kx, [p["models"][n]["p_col"] for p in pts], marker="x", **st)
    ax[0, 1].plot(kx, [p["models"]["sskt"]["p_kin"] for p in pts], marker="+", color="gray", ls="-", label="p_kin = ρφT_k (all)")
    ax[0, 0].set(xlabel="t_c/t_f", ylabel="f [1/s]", title="fig5a: φ = 0.3 (models at DEM T_k)")
    ax[0, 1].set(xlabel="t_c/t_f", ylabel="pressure [Pa]", title="fig5b")
    ax[0, 0].legend(fontsize=7)
    ax[0, 1].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig5.png")
    cols = _point_columns(pts, ["kappa", "T_k", "f", "f_se", "p_kin", "p_kin_se", "p_col", "p_col_se"])
    for n in MODEL_NAMES:
        for q in ("f", "p_col"):
            cols[f"{q}_{n}"] = [p["models"][n][q] for p in pts]
    cols["p_kin_sskt"] = [p["models"]["sskt"]["p_kin"] for p in pts]  # p_kin = rho phi T_k, the same for all
    write_csv(ctx.out / "fig5.csv", cols, {"phi": 0.3, "e": 1.0, "d [m]": D, "rho [kg/m^3]": RHO})
    both = {q: _model_errors(pts, q) for q in ("f", "p_col", "p_kin")}
    errs = {q: v[0] for q, v in both.items()}
    pc_worst, pc_worst_se = rel_stat(pts, "sskt", "p_col", stat=lambda r: max(abs(x) for x in r))
    diff, diff_se = rel_diff(pts, "classical", "sskt", "p_col")
    f_diff, f_diff_se = rel_diff(pts, "classical", "sskt", "f")
    return {
        "title": "f, p_kin, p_col at phi = 0.3", "choices": _choices(ctx),
        "metrics": {"model_rms_rel_err": errs, "model_rms_rel_err_se": {q: v[1] for q, v in both.items()},
                    "vs_corrected": [vs_corrected(pts, "fig5 gases, phi = 0.3", q, q) for q in ("f", "p_col")] if pts else [],
                    "points": _strip(pts)},
        "claims": [
            claim("pcol-sskt", "SSKT p_col (reduced-frequency Table 1 form) within 10 % of the DEM at φ = 0.3",
                  "p_col 'varies along with the reduced collision frequency'",
                  quantity=f"largest |SSKT/DEM − 1| of p_col over {len(pts)} gases, SSKT at the DEM's T_k",
                  measured=100 * pc_worst, error=100 * pc_worst_se, unit="%", error_kind=ERR_JACKKNIFE, test="<",
                  threshold=10.0),
            claim("f-sskt-vs-kt", "SSKT's collision frequency matches the DEM's reduced frequency better than KT's (fig. 5a)",
                  "SSKT 'could match the reduced collision frequency better as t_c/t_f increases'",
                  quantity=(f"RMS relative error of classical KT's f minus SSKT's over {len(pts)} gases at φ = 0.3 "
                            f"(KT {100 * errs['f']['classical']:.1f} %, SSKT {100 * errs['f']['sskt']:.1f} %)"),
                  measured=100 * f_diff, error=100 * f_diff_se, unit="%", error_kind=ERR_JACKKNIFE, test=">", threshold=0.0),
            claim("pcol-reduced", "p_col follows the reduced frequency (SSKT beats classical KT)", "p_col varies with f",
                  quantity=(f"RMS relative error of classical KT's p_col minus SSKT's (KT {100 * errs['p_col']['classical']:.1f} %, "
                            f"SSKT {100 * errs['p_col']['sskt']:.1f} %)"),
                  measured=100 * diff, error=100 * diff_se, unit="%", error_kind=ERR_JACKKNIFE, test=">", threshold=0.0),
        ],
        "figures": [png],
    }


__all__ = ["gas_points", "stiffness_for", "analyse_gas", "fnum", "pm"]
