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
from .core import FAILS, HOLDS, UNTESTED, Context, block_mean, claim, figure, fnum, pm, recipe, rms_rel_err, \
    save_figure, write_csv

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
    out["models"] = {}
    for name in MODEL_NAMES:
        m = model(name, mat)
        T = out["T_k"]
        out["models"][name] = {
            "Te_Tk": m.elastic_temperature(phi, T) / T, "f_fKT": m.frequency_ratio(phi, T),
            "f": m.collision_frequency(phi, T), "p_kin": m.kinetic_pressure(phi, T), "p_col": m.collisional_pressure(phi, T),
        }
    return out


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


def gas_points(ctx: Context, phis=None, kappas=None) -> list[dict]:
    """Run (or load) the shared e = 1 gases and analyse them."""
    sz = gas_sizes(ctx)
    pts = []
    for phi in phis or sz["phis"]:
        for kappa in kappas or sz["kappas"]:
            case, mat = gas_case(ctx, phi, kappa, n=sz["n"], equil=equilibration(sz, phi), average=sz["average"])
            series = ctx.dem(case, f"gas_phi{phi:g}_tctf{kappa:g}")
            p = analyse_gas(series, mat, phi, sz["n"], case["run"]["average_after"])
            p["kappa_target"] = kappa
            p["series"] = {"t": series["t"], "Te_Tk": series["T_e"] / series["T_k"],
                           "Te_Tk_eq318": [model("sskt", mat).elastic_temperature(phi, T) / T for T in series["T_k"]]}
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


def _model_errors(pts, quantity: str, names=MODEL_NAMES) -> dict:
    dem = np.array([p.get(quantity, math.nan) for p in pts])
    return {n: rms_rel_err([p["models"][n][quantity] for p in pts], dem) for n in names}


def _strip(pts):
    return [{k: v for k, v in p.items() if k != "series"} for p in pts]


# ------------------------------------------------------------------------------------------ fig 1
@recipe("fig1", "N T_e/(N_col T_k) at several initial T_g, e = 1, phi = 0.2 (Eq. 3.17)")
def fig1(ctx: Context) -> dict:
    sz = gas_sizes(ctx)
    n = ctx.pick(tiny=250, quick=1000, full=2984)
    phi = 0.2
    k = stiffness_for(0.1, phi, T0)  # one material; T_g0 varied as in the paper
    T_list = ctx.pick(tiny=(T0,), quick=(0.25 * T0, T0, 4 * T0), full=(0.1 * T0, 0.25 * T0, T0, 4 * T0, 10 * T0))
    pts = []
    fig, ax = figure()
    for T_g0 in T_list:
        case, mat = gas_case(ctx, phi, 0.0, T_k0=T_g0, k=k, n=n, equil=equilibration(sz, phi), average=sz["average"])
        series = ctx.dem(case, f"fig1_Tg{T_g0:g}")
        p = analyse_gas(series, mat, phi, n, case["run"]["average_after"])
        p["T_g0"] = T_g0
        pts.append(p)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = series["T_e"] / (series["T_k"] * series["n_contacts"] / n)
        ax[0, 0].plot(series["t"] / mat.contact_time, r, ".", ms=3, label=f"DEM, T_g0 = {T_g0:g} m²/s² (t_c/t_f = {p['kappa']:.2f})")
    H = pts[0]["models"]["sskt"]["Te_Tk"] / pts[0]["kappa"]  # = material H (printed); 1 at e = 1
    mat = Material(d=D, rho=RHO, k=k, e=1.0)
    ax[0, 0].axhline(mat.H, color="tab:red", ls="--", label=f"Eq. 3.17: H = {mat.H:.3f}")
    ax[0, 0].set(xlabel="t / t_c", ylabel="N T_e / (N_col T_k)", ylim=(0, 1.6), title="fig1: e = 1, φ = 0.2")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig1.png")
    write_csv(ctx.out / "fig1.csv", _point_columns(pts, ["T_g0", "T_k", "T_k_se", "kappa", "Ncol_N", "Ncol_N_se", "eq317", "eq317_se"]),
              {"phi": phi, "e": 1.0, "k [N/m]": k, "N": n, "H": mat.H})
    vals = np.array([p["eq317"] for p in pts])
    errs = np.array([p["eq317_se"] for p in pts])
    mean = float(vals.mean())
    err = float(np.sqrt(np.nansum(errs**2)) / len(errs))
    worst = float(np.max(np.abs(vals / mat.H - 1)))
    del H
    return {
        "title": "N T_e/(N_col T_k) vs time at several T_g0 (e = 1, phi = 0.2)",
        "choices": _choices(ctx, f"fig1: k = {k:.4g} N/m fixed, T_g0 = {', '.join(f'{t:g}' for t in T_list)} m^2/s^2, N = {n}"),
        "metrics": {"H": mat.H, "ratio_mean": mean, "ratio_mean_se": err, "max_rel_dev": worst, "points": _strip(pts)},
        "claims": [claim("eq3.17", "Eq. 3.17: N T_e/(N_col T_k) = H at e = 1, whatever T_g",
                         "'good agreement' with H (= 1 at e = 1)", mean, err,
                         HOLDS if worst <= 0.05 else FAILS, "every T_g0 within 5 % of H",
                         f"largest deviation {100 * worst:.1f} %")],
        "figures": [png],
    }


# ------------------------------------------------------------------------------------------ fig 2a
@recipe("fig2a", "T_e/T_k vs time at several t_c/t_f, vs Eq. 3.18")
def fig2a(ctx: Context) -> dict:
    kappas = ctx.pick(tiny=(0.1, 0.38), quick=(0.07, 0.22, 0.38), full=(0.07, 0.16, 0.22, 0.30, 0.38))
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
    rel = [p["models"]["sskt"]["Te_Tk"] / p["Te_Tk"] - 1 for p in pts]
    rel_se = [p["Te_Tk_se"] / p["Te_Tk"] for p in pts]
    return {
        "title": "T_e/T_k vs time (phi = 0.3, e = 1) vs Eq. 3.18",
        "choices": _choices(ctx, "phi = 0.3 (the paper does not state it for fig. 2a)"),
        "metrics": {"kappa": [p["kappa"] for p in pts], "Te_Tk": [p["Te_Tk"] for p in pts],
                    "Te_Tk_se": [p["Te_Tk_se"] for p in pts], "eq318_rel_err": rel, "eq318_rel_err_se": rel_se},
        "claims": [claim("eq3.18-small", "Eq. 3.18 T_e/T_k = H t_c/t_f 'matches very well' at the smallest t_c/t_f",
                         f"t_c/t_f = {kappas[0]}: very good", 100 * rel[0], 100 * rel_se[0],
                         HOLDS if abs(rel[0]) <= 0.05 else FAILS, "model within 5 % of DEM (value: model/DEM − 1 in %)"),
                   claim("eq3.18-deteriorates", "Eq. 3.18 deteriorates as t_c/t_f grows",
                         "error grows with t_c/t_f", 100 * rel[-1], 100 * rel_se[-1],
                         HOLDS if abs(rel[-1]) > abs(rel[0]) else FAILS, "|error| at the largest t_c/t_f > at the smallest (%)")],
        "figures": [png],
    }


# ------------------------------------------------------------------------------------------ fig 2b
@recipe("fig2b", "T_e/T_k vs t_c/t_f for phi = 0.1-0.5, vs H t_c/t_f")
def fig2b(ctx: Context) -> dict:
    pts = gas_points(ctx)
    fig, ax = figure(2)
    x = np.linspace(0, 0.45, 50)
    mat1 = Material(d=D, rho=RHO, k=1e3, e=1.0)
    ax[0, 0].plot(x, mat1.H * x, "k--", label="H t_c/t_f (printed H = H_exact at e = 1)")
    for i, phi in enumerate(sorted({p["phi"] for p in pts})):
        q = [p for p in pts if p["phi"] == phi]
        ax[0, 0].errorbar([p["kappa"] for p in q], [p["Te_Tk"] for p in q], yerr=[p["Te_Tk_se"] for p in q], fmt="o",
                          color=f"C{i}", label=f"DEM φ = {phi:g}")
        ax[0, 0].plot(x, mat1.H * x / (1 + (1 - phi) * x), ":", color=f"C{i}", lw=1)
        ax[0, 1].errorbar([p["kappa"] for p in q], [p["Te_Tk_over_kappa"] for p in q],
                          yerr=[p["Te_Tk_over_kappa_se"] for p in q], fmt="o", color=f"C{i}", label=f"DEM φ = {phi:g}")
        ax[0, 1].plot(x, 1 / (1 + (1 - phi) * x), ":", color=f"C{i}", lw=1)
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
    # the paper's 10 % claim at t_c/t_f = 0.4: the phi = 0.3 point nearest 0.4 (or any phi if none)
    cand = [p for p in pts if p["phi"] == 0.3] or pts
    p4 = min(cand, key=lambda p: abs(p["kappa"] - 0.4))
    rel = p4["models"]["sskt"]["Te_Tk"] / p4["Te_Tk"] - 1
    rel_se = p4["Te_Tk_se"] / p4["Te_Tk"] * (1 + rel)
    dil = [p for p in pts if p["phi"] <= 0.1]
    claims = [claim("te-10pct", "SSKT T_e/T_k within 10 % of DEM at t_c/t_f ≈ 0.4",
                    "< 10 % difference at t_c/t_f = 0.4", 100 * rel, 100 * rel_se, HOLDS if abs(rel) <= 0.10 else FAILS,
                    f"|model/DEM − 1| ≤ 10 % (value in %; phi = {p4['phi']:g}, measured t_c/t_f = {p4['kappa']:.3f})")]
    if dil:
        pd = max(dil, key=lambda p: p["kappa"])
        claims.append(claim("te-dilute", "Eq. 3.18 at phi = 0.1 (beyond the paper's fit range)",
                            "dots for phi = 0.1–0.5 follow H t_c/t_f", pd["Te_Tk_over_kappa"], pd["Te_Tk_over_kappa_se"],
                            HOLDS if abs(pd["Te_Tk_over_kappa"] - 1) <= 0.10 else FAILS,
                            f"(T_e/T_k)/(t_c/t_f) within 10 % of H = 1 at t_c/t_f = {pd['kappa']:.3f}"))
    return {
        "title": "T_e/T_k vs t_c/t_f, phi = 0.1-0.5 (e = 1)",
        "choices": _choices(ctx),
        "metrics": {"model_rms_rel_err_Te_Tk": _model_errors(pts, "Te_Tk"), "points": _strip(pts)},
        "claims": claims, "figures": [png],
    }


# ------------------------------------------------------------------------------------------ fig 3
@recipe("fig3", "Fraction of binary collisions vs t_c/t_f, vs exp(-2 t_c/t_f)")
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
    dev = np.array([p["P_binary"] - math.exp(-2 * p["kappa"]) for p in pts])
    i = int(np.argmax(np.abs(dev))) if len(dev) else 0
    cand = [p for p in pts if p["phi"] == 0.3] or pts
    p4 = min(cand, key=lambda p: abs(p["kappa"] - 0.4)) if cand else None
    claims = [
        claim("p-binary", "P_binary = exp(−2 t_c/t_f) (Eq. 3.19)", "Eq. 3.19 from probability analysis",
              float(dev[i]) if len(dev) else None, pts[i]["P_binary_se"] if pts else None,
              (HOLDS if abs(dev[i]) <= 0.05 else FAILS) if len(dev) else UNTESTED,
              "largest |DEM − exp(−2 t_c/t_f)| ≤ 0.05 (value: that difference)"),
        claim("nonbinary-65", "about 65 % of collisions are non-binary at t_c/t_f = 0.4", "≈ 65 %",
              100 * (1 - p4["P_binary"]) if p4 else None, 100 * p4["P_binary_se"] if p4 else None,
              (HOLDS if abs(100 * (1 - p4["P_binary"]) - 65) <= 10 else FAILS) if p4 else UNTESTED,
              f"DEM non-binary % within 10 points of 65 % (at measured t_c/t_f = {p4['kappa']:.3f}, phi = {p4['phi']:g})" if p4 else ""),
    ]
    return {"title": "Binary collisions vs t_c/t_f", "choices": _choices(ctx),
            "metrics": {"max_abs_dev": float(np.max(np.abs(dev))) if len(dev) else None, "points": _strip(pts)},
            "claims": claims, "figures": [png]}


# ------------------------------------------------------------------------------------------ fig 4
@recipe("fig4", "f/f_KT vs t_c/t_f at phi = 0.3, 0.4, 0.5 and the rescaled ratio")
def fig4(ctx: Context) -> dict:
    sz = gas_sizes(ctx)
    phis = tuple(p for p in sz["phis"] if p >= 0.3) or (0.3,)
    if ctx.size == "full":
        phis = (0.3, 0.4, 0.5)
    pts = [p for p in gas_points(ctx, phis=phis) if "f_fKT" in p]
    fig, ax = figure(2)
    x = np.linspace(0, 0.45, 50)
    bj_ratio = model("berzi-jenkins", Material(d=D, rho=RHO, k=1e3, e=1.0))
    ratio_bj_tc = bj_ratio.contact_time_bj / bj_ratio.material.contact_time  # t_c,BJ / t_c (material-free at e = 1)
    for i, phi in enumerate(phis):
        q = [p for p in pts if p["phi"] == phi]
        c = f"C{i}"
        kx = [p["kappa"] for p in q]
        ax[0, 0].errorbar(kx, [p["f_fKT"] for p in q], yerr=[p["f_fKT_se"] for p in q], fmt="o", color=c, label=f"DEM φ = {phi:g}")
        ax[0, 0].plot(x, 1 / (1 + (1 - phi) * x), "--", color=c)
        ax[0, 1].errorbar(kx, [(1 + (1 - phi) * p["kappa"]) * p["f_fKT"] for p in q],
                          yerr=[(1 + (1 - phi) * p["kappa"]) * p["f_fKT_se"] for p in q], fmt="o", color=c, label=f"φ = {phi:g}")
    ax[0, 0].plot(x, 1 / (1 + 2 * ratio_bj_tc * x), "-.", color="tab:green", label="Berzi & Jenkins")
    ax[0, 0].set(xlabel="t_c/t_f", ylabel="f / f_KT", title="fig4a (dashed: SSKT 1/(1+(1−φ)t_c/t_f))")
    ax[0, 1].axhline(1, color="k", ls="--")
    ax[0, 1].set(xlabel="t_c/t_f", ylabel="(1+(1−φ) t_c/t_f) f/f_KT", title="fig4b", ylim=(0.7, 1.2))
    ax[0, 0].legend(fontsize=7)
    ax[0, 1].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig4.png")
    cols = _point_columns(pts, ["phi", "kappa", "f_fKT", "f_fKT_se"])
    for n in MODEL_NAMES:
        cols[f"f_fKT_{n}"] = [p["models"][n]["f_fKT"] for p in pts]
    write_csv(ctx.out / "fig4.csv", cols, {"e": 1.0, "f_DEM": "new contacts per particle per second (paper's convention)"})
    err = _model_errors(pts, "f_fKT")
    resc = np.array([(1 + (1 - p["phi"]) * p["kappa"]) * p["f_fKT"] - 1 for p in pts])
    worst = float(np.max(np.abs(resc))) if len(resc) else math.nan
    iw = int(np.argmax(np.abs(resc))) if len(resc) else 0
    return {
        "title": "Reduced collision frequency f/f_KT", "choices": _choices(ctx),
        "metrics": {"model_rms_rel_err_f_fKT": err, "rescaled_max_abs_dev": worst, "points": _strip(pts)},
        "claims": [
            claim("f-sskt", "f/f_KT = 1/(1+(1−φ) t_c/t_f) at φ = 0.3–0.5", "'nicely correlated' by the DEM",
                  100 * err["sskt"], None, HOLDS if err["sskt"] <= 0.05 else FAILS,
                  f"RMS relative error ≤ 5 % (value in %; worst rescaled deviation {100 * worst:.1f} % "
                  f"± {100 * pts[iw]['f_fKT_se']:.1f} %)" if pts else ""),
            claim("f-sskt-vs-bj", "SSKT's frequency closer to the DEM than Berzi & Jenkins'", "SSKT 'matches better'",
                  100 * err["berzi-jenkins"], None, HOLDS if err["sskt"] < err["berzi-jenkins"] else FAILS,
                  f"RMS error of B&J (value, %) > SSKT's ({100 * err['sskt']:.1f} %)"),
        ],
        "figures": [png],
    }


# ------------------------------------------------------------------------------------------ fig 5
@recipe("fig5", "Collision frequency, p_kin and p_col vs t_c/t_f at phi = 0.3")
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
    write_csv(ctx.out / "fig5.csv", cols, {"phi": 0.3, "e": 1.0, "d [m]": D, "rho [kg/m^3]": RHO})
    errs = {q: _model_errors(pts, q) for q in ("f", "p_col", "p_kin")}
    pc_worst = float(max(abs(p["models"]["sskt"]["p_col"] / p["p_col"] - 1) for p in pts)) if pts else math.nan
    return {
        "title": "f, p_kin, p_col at phi = 0.3", "choices": _choices(ctx),
        "metrics": {"model_rms_rel_err": errs, "points": _strip(pts)},
        "claims": [
            claim("pcol-sskt", "SSKT p_col (reduced-frequency Table 1 form) within 10 % of the DEM at φ = 0.3",
                  "p_col 'varies along with the reduced collision frequency'", 100 * pc_worst, None,
                  HOLDS if pc_worst <= 0.10 else FAILS,
                  "largest |SSKT/DEM − 1| of p_col over the points (value in %; models at the DEM T_k)"),
            claim("pcol-reduced", "p_col follows the reduced frequency (SSKT beats classical KT)", "p_col varies with f",
                  100 * errs["p_col"]["sskt"], None,
                  HOLDS if errs["p_col"]["sskt"] < errs["p_col"]["classical"] else FAILS,
                  f"SSKT RMS rel. error (value, %) < classical KT's ({100 * errs['p_col']['classical']:.1f} %)"),
        ],
        "figures": [png],
    }


__all__ = ["gas_points", "stiffness_for", "analyse_gas", "fnum", "pm"]
