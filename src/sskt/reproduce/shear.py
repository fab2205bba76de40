"""Table 2, figures 6 and 7: steady simple shear (Lees–Edwards DEM) and frictional regime maps.

The theory side comes from ``sskt.flows`` (``table2``, ``steady_shear``, ``regime_map``). The DEM side
runs ``[flow] kind = "shear"`` cases (k* given, strain-controlled) on the built-in engine. The paper's
quoted Table-2 numbers are labelled as such.

Parameter choice for the DEM cases (the paper gives φ, e and k* only): d = 1 mm, ρ = 2500 kg/m³,
γ̇ = 10 s⁻¹, k from k*; frictionless except in fig6.
"""

from __future__ import annotations

import math

import numpy as np

from .. import Material, model
from ..theory.scales import reduced_pressure, reduced_shear_stress, reduced_temperature, temperature_from_reduced
from .core import FAILS, HOLDS, UNTESTED, Context, block_mean, claim, figure, flows_function, \
    recipe, save_figure, unavailable_note, write_csv
from .gas import STYLE

D, RHO, RATE = 1e-3, 2500.0, 10.0
SHEAR_MODELS = ("classical", "berzi-jenkins", "sskt", "sskt-corrected")


def shear_case(phi: float, k_star: float, e: float, mu: float, n: int, strain: float, seed: int = 1) -> dict:
    return {
        "material": {"d": D, "rho": RHO, "k_star": float(k_star), "e": float(e), "mu": float(mu)},
        "system": {"n_particles": int(n), "phi": float(phi), "seed": int(seed)},
        "initial": {"T_k": float(temperature_from_reduced(0.5, D, RATE))},
        "run": {"dt_per_contact": 50.0, "strain": float(strain), "sample_every": float(strain / 100 / RATE)},
        "flow": {"kind": "shear", "shear_rate": RATE, "steady_after_strain": float(strain / 3)},
    }


def dem_shear_point(ctx: Context, phi, k_star, e, mu, n, strain, tag, events: bool = False) -> dict:
    """Steady means ± block errors of T*, p*, τ*, τ/p (and t_DEM/t_c with ``events``) of one sheared case."""
    case = shear_case(phi, k_star, e, mu, n, strain)
    s = ctx.dem(case, tag, events=events)
    out_backend = ctx.dem_runs[-1].get("backend", "?")
    t0 = case["flow"]["steady_after_strain"] / RATE
    sel = s["t"] >= t0
    mat = Material.from_k_star(d=D, rho=RHO, k_star=k_star, shear_rate=RATE, e=e, mu=mu)
    out = {"phi": phi, "k_star": k_star, "e": e, "mu": mu, "backend": out_backend, "n_particles": n, "strain": strain}
    out["T_star"], out["T_star_se"] = block_mean(reduced_temperature(s["T_k"][sel], D, RATE))
    out["p_star"], out["p_star_se"] = block_mean(reduced_pressure(s["p"][sel], RHO, D, RATE))
    out["tau_star"], out["tau_star_se"] = block_mean(reduced_shear_stress(s["tau_xy"][sel], RHO, D, RATE))
    out["tau_over_p"], out["tau_over_p_se"] = block_mean(s["tau_xy"][sel] / s["p"][sel])
    out["Te_Tk"], out["Te_Tk_se"] = block_mean(s["T_e"][sel] / s["T_k"][sel])
    if "mean_contact_duration" in s:
        out["tDEM_tc"], out["tDEM_tc_se"] = block_mean(s["mean_contact_duration"][sel] / mat.contact_time)
    return out


# ------------------------------------------------------------------------------------------ table 2
@recipe("table2", "Simple shear at phi = 0.6, e = 0.7: p*, tau*, T*, tau/p vs Table 2 and the models")
def table2(ctx: Context) -> dict:
    from ..flows.shear import TABLE2_DEM

    t2 = flows_function("table2")
    k_stars = ctx.pick(tiny=(1e3, 1e4), quick=(1e3, 1e5), full=(1e3, 1e5, 1e7))  # steps grow as sqrt(k*)
    rows = t2(models=SHEAR_MODELS, k_stars=tuple(sorted(set(k_stars) | {1e3, 1e7})))
    missing, dem = [], {}
    n = ctx.pick(tiny=250, quick=500, full=2000)
    strain = ctx.pick(tiny=3.0, quick=5.0, full=50.0)
    for ks in k_stars:
        dem[ks] = dem_shear_point(ctx, 0.6, ks, 0.7, 0.0, n, strain, f"table2_kstar{ks:g}")
    for ks, pt in dem.items():  # the models fed our DEM's T*
        mat = Material.from_k_star(d=D, rho=RHO, k_star=ks, shear_rate=RATE, e=0.7)
        pt["models"] = {}
        for name in SHEAR_MODELS:
            m = flows_function("steady_shear")(model(name, mat, rdf="torquato"), 0.6, RATE, T_k=temperature_from_reduced(pt["T_star"], D, RATE))
            pt["models"][name] = {"p_star": float(m.p_star), "tau_star": float(m.tau_star)}
    cols = {k: [r.get(k, math.nan) for r in rows] for k in rows[0]}
    write_csv(ctx.out / "table2.csv", cols, {"source": "models: sskt.flows.table2 (Torquato g0, phi_c default); "
                                             "dem_*: Vescovi & Luding 2016 as quoted by the paper (Table 2)"})
    fig, ax = figure()
    for i, name in enumerate(SHEAR_MODELS):
        q = [r for r in rows if r["model"] == name]
        ax[0, 0].plot([r["k_star"] for r in q], [r.get("p_star_at_dem_T", math.nan) for r in q], marker="o", **STYLE[name])
    ax[0, 0].plot([r["k_star"] for r in TABLE2_DEM], [r["p_star"] for r in TABLE2_DEM], "k*", ms=12, label="Table 2 DEM (paper-quoted)")
    if dem:
        ax[0, 0].errorbar(list(dem), [v["p_star"] for v in dem.values()], yerr=[v["p_star_se"] for v in dem.values()],
                          fmt="s", color="tab:blue", label="our DEM")
    ax[0, 0].set(xscale="log", xlabel="k*", ylabel="p* at the DEM's T*", title="table2: φ = 0.6, e = 0.7")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "table2.png")
    quoted = {r["k_star"]: r for r in TABLE2_DEM}
    sk = {r["k_star"]: r for r in rows if r["model"] == "sskt"}
    bj = {r["k_star"]: r for r in rows if r["model"] == "berzi-jenkins"}
    claims = []
    if len(dem) >= 2:
        ks = sorted(dem)
        a, b = dem[ks[0]], dem[ks[-1]]
        diff = b["tau_over_p"] - a["tau_over_p"]
        se = math.hypot(a["tau_over_p_se"], b["tau_over_p_se"])
        claims.append(claim("tau-p-k", "τ/p independent of k at φ = 0.6", "0.2926 vs 0.2927 (paper-quoted DEM)",
                            diff, se, HOLDS if abs(diff) <= max(2 * se, 0.01) else FAILS,
                            f"our DEM: τ/p(k* = {ks[-1]:g}) − τ/p(k* = {ks[0]:g}) within 2 SE or 0.01"))
        # the paper's other half of the argument: T_k does not depend on stiffness (T_soft/T_hard = 1)
        dev = {k: dem[k]["T_star"] / a["T_star"] - 1 for k in ks[1:]}
        k_worst = max(dev, key=lambda k: abs(dev[k]))
        se_T = abs(dev[k_worst] + 1) * math.hypot(a["T_star_se"] / a["T_star"], dem[k_worst]["T_star_se"] / dem[k_worst]["T_star"])
        claims.append(claim("T-k", "T_k independent of k at φ = 0.6", "T* = 0.58 vs 0.66 at k* = 10³, 10⁷ ('less than 11 %')",
                            100 * dev[k_worst], 100 * se_T, HOLDS if abs(dev[k_worst]) <= 0.11 else FAILS,
                            f"our DEM: largest |T*(k*)/T*(k* = {ks[0]:g}) − 1| over k* = {', '.join(f'{k:g}' for k in ks[1:])} "
                            f"≤ 11 % (value in %, at k* = {k_worst:g})"))
    if 1e3 in dem:
        a = dem[1e3]
        for key, label in (("T_star", "T*"), ("p_star", "p*"), ("tau_star", "τ*")):
            ref = quoted[1e3][key]
            claims.append(claim(f"dem-vs-table2-{key}", f"our DEM reproduces Table 2's {label} at k* = 10³ (check of our DEM)",
                                f"{label} = {ref} (Vescovi & Luding, paper-quoted)", a[key], a[key + "_se"],
                                HOLDS if abs(a[key] / ref - 1) <= 0.05 else FAILS, "within 5 % of the quoted value"))
        for name in ("classical", "sskt"):
            e_m = a["models"][name]["p_star"] / a["p_star"] - 1
            claims.append(claim(f"{name}-p-ourdem", f"{name} p* at our DEM's T* vs our DEM p* (k* = 10³)",
                                "SSKT matches, KT over-predicts", 100 * e_m, 100 * a["p_star_se"] / a["p_star"],
                                HOLDS if (abs(e_m) <= 0.10) == (name == "sskt") else FAILS,
                                ("|model/DEM − 1| ≤ 10 %" if name == "sskt" else "model/DEM − 1 > 10 %") + " (value in %)"))
    r = sk[1e3]
    e_p = r["p_star_at_dem_T"] / r["dem_p_star"] - 1
    claims.append(claim("table2-sskt-p", "SSKT p* at the DEM's T* matches Table 2 (k* = 10³)",
                        f"p* = {r['dem_p_star']} (paper-quoted DEM)", 100 * e_p, None, HOLDS if abs(e_p) <= 0.10 else FAILS,
                        "|SSKT/DEM − 1| ≤ 10 % (value in %), model fed the quoted T*; DEM value is the paper's, not ours"))
    d_bj = sk[1e3]["p_star_at_dem_T"] / bj[1e3]["p_star_at_dem_T"] - 1
    claims.append(claim("sskt-vs-bj-shear", "SSKT and Berzi & Jenkins differ little in steady shear",
                        "'not much difference'", 100 * d_bj, None, HOLDS if abs(d_bj) <= 0.10 else FAILS,
                        "|p*_SSKT/p*_BJ − 1| ≤ 10 % at k* = 10³, at the quoted DEM T* (value in %)"))
    return {"title": "Table 2: steady shear at phi = 0.6", "metrics": {"rows": rows, "dem": list(dem.values())},
            "claims": claims, "figures": [png], "missing": missing,
            "choices": {"dem": f"d = {D:g} m, rho = {RHO:g} kg/m^3, shear rate {RATE:g} 1/s, N = {n}, strain {strain:g}",
                        "quoted": "Table 2 DEM numbers are Vescovi & Luding (2016) as quoted by the paper (conventions §7)",
                        "backend": ", ".join(sorted({v["backend"] for v in dem.values()})) or "none"}}


# ------------------------------------------------------------------------------------------ fig 6
@recipe("fig6", "Regime maps for mu = 0.1, 0.5, 1.0: SSKT T_e/T_k contours and DEM t_DEM/t_c")
def fig6(ctx: Context) -> dict:
    rmap = flows_function("regime_map")
    mus = (0.1, 0.5, 1.0)
    e = 0.7
    fig, ax = figure(3)
    cols, metrics, missing = {}, {}, []
    dem_pts = ctx.pick(tiny=[], quick=[(mu, 0.5, 1e4) for mu in mus],
                       full=[(mu, phi, ks) for mu in mus for phi in (0.4, 0.5, 0.55) for ks in (1e4, 1e5, 1e6)])
    n = ctx.pick(tiny=250, quick=500, full=2000)
    strain = ctx.pick(tiny=3.0, quick=5.0, full=30.0)
    for j, mu in enumerate(mus):
        phi = np.linspace(0.3, 0.6, 40)
        from ..flows.regime import phi_c_default

        phi = phi[phi < phi_c_default(mu) - 0.005]
        r = rmap(mu, e, phi, np.logspace(2, 9, 60))
        for lev, c in r.contours.items():
            ax[0, j].plot(c["phi"], c["k_star_closed"], label=f"T_e/T_k = {lev:g}")
            cols[f"mu{mu:g}_phi"] = c["phi"]
            cols[f"mu{mu:g}_kstar_{lev:g}"] = c["k_star_closed"]
        metrics[f"{mu:g}"] = {"phi_c": r.phi_c, "e_eff": r.e_eff, "grid_vs_closed_max_rel_diff": r.max_rel_diff()}
        pts = [p for p in dem_pts if p[0] == mu]
        got = []
        for _, ph, ks in pts:
            g = dem_shear_point(ctx, ph, ks, e, mu, n, strain, f"fig6_mu{mu:g}_phi{ph:g}_kstar{ks:g}", events=True)
            g["Te_Tk_map"] = float(rmap(mu, e, np.array([ph]), np.array([ks, 1.001 * ks])).ratio[0, 0])
            got.append(g)
        if got:
            sc = ax[0, j].scatter([g["phi"] for g in got], [g["k_star"] for g in got], c=[g.get("tDEM_tc", math.nan) for g in got],
                                  s=60, edgecolors="k", zorder=3, vmin=1.0, vmax=2.5)
            fig.colorbar(sc, ax=ax[0, j], label="DEM t_DEM/t_c")
            for g in got:
                # two short lines, so the labels of neighbouring φ do not run into each other
                ax[0, j].annotate(f"{g.get('tDEM_tc', math.nan):.2f}\nT_e/T_k {g['Te_Tk']:.2f}", (g["phi"], g["k_star"]),
                                  fontsize=5.5, xytext=(5, -3), textcoords="offset points", va="center",
                                  linespacing=1.0)
            metrics[f"{mu:g}"]["dem"] = got
        else:
            unavailable_note(ax[0, j], "DEM t_DEM/t_c points only in --full")
        ax[0, j].set(yscale="log", xlabel="φ", ylabel="k*", title=f"fig6: μ = {mu:g}, e = {e} (φ_c = {r.phi_c:g})")
        ax[0, j].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig6.png")
    write_csv(ctx.out / "fig6.csv", cols, {"e": e, "source": "sskt.flows.regime_map, closed-form contours"})
    pts = [g for mu in mus for g in metrics[f"{mu:g}"].get("dem", [])]
    if pts:
        dcols = {k: [g.get(k, math.nan) for g in pts] for k in ("mu", "phi", "k_star", "tDEM_tc", "tDEM_tc_se", "Te_Tk", "Te_Tk_se",
                                                                  "Te_Tk_map", "T_star", "p_star", "tau_star")}
        write_csv(ctx.out / "fig6_dem.csv", dcols, {"e": e, "N": n, "strain": strain, "backend": pts[0]["backend"]})
    pairs = [(a, b) for i, a in enumerate(pts) for b in pts[i + 1:] if "tDEM_tc" in a and "tDEM_tc" in b]
    if pairs:
        conc = sum(1 for a, b in pairs if (a["tDEM_tc"] - b["tDEM_tc"]) * (a["Te_Tk_map"] - b["Te_Tk_map"]) > 0) / len(pairs)
        rel = [g["Te_Tk_map"] / g["Te_Tk"] - 1 for g in pts]
        claims = [claim("regime-map", "SSKT's T_e/T_k and Campbell's t_DEM/t_c rank the flows alike (fig. 6)", "'a very similar profile'",
                        100 * conc, None, HOLDS if conc == 1.0 else FAILS,
                        f"per cent of DEM point pairs where t_DEM/t_c and the map's T_e/T_k are ordered alike ({len(pairs)} pairs)"),
                  claim("regime-te", "the map's T_e/T_k matches the DEM's T_e/T_k at the DEM points", "T_e/T_k = H t_c/t_f in shear",
                        100 * float(np.sqrt(np.mean(np.square(rel)))), None,
                        HOLDS if float(np.max(np.abs(rel))) <= 0.2 else FAILS,
                        "RMS relative error (value in %); holds if every point is within 20 %")]
    else:
        note = "; ".join(sorted(set(missing))) or "no DEM points at this size"
        claims = [claim("regime-map", "SSKT's T_e/T_k and Campbell's t_DEM/t_c rank the flows alike (fig. 6)", "'a very similar profile'",
                        None, None, UNTESTED, "DEM t_DEM/t_c at a set of (φ, k*) points", note)]
    return {"title": "Regime maps", "metrics": metrics, "claims": claims, "figures": [png], "missing": sorted(set(missing)),
            "choices": {"phi_c": "flows' documented defaults (unverified, conventions §8)",
                        "dem": f"frictional LSD (mu as in the panel), e = {e}, N = {n}, strain {strain:g}, d = {D:g} m, "
                               f"rho = {RHO:g} kg/m^3, shear rate {RATE:g} 1/s; DEM points {len(dem_pts)}"}}


# ------------------------------------------------------------------------------------------ fig 7
@recipe("fig7", "p* and tau* vs phi for k* = 1e3, 1e4, 1e5 (e = 0.7): DEM and the models")
def fig7(ctx: Context) -> dict:
    shear = flows_function("steady_shear")
    k_stars = (1e3, 1e4, 1e5)
    phi = np.linspace(0.1, 0.6, 26)
    fig, ax = figure(2)
    cols = {"phi": phi}
    missing, dem = [], []
    dem_pts = ctx.pick(tiny=[(0.5, 1e3)], quick=[(0.3, 1e3), (0.5, 1e3), (0.58, 1e3)],
                       full=[(ph, ks) for ks in k_stars for ph in (0.2, 0.3, 0.4, 0.5, 0.55, 0.58, 0.6)])
    n = ctx.pick(tiny=250, quick=500, full=2000)
    strain = ctx.pick(tiny=3.0, quick=5.0, full=50.0)
    for i, ks in enumerate(k_stars):
        mat = Material.from_k_star(d=D, rho=RHO, k_star=ks, shear_rate=RATE, e=0.7)
        for name in SHEAR_MODELS:
            r = shear(model(name, mat, rdf="torquato"), phi, RATE)
            cols[f"p_star_{name}_k{ks:g}"] = r.p_star
            cols[f"tau_star_{name}_k{ks:g}"] = r.tau_star
            if name in ("sskt", "classical"):
                st = dict(STYLE[name]); st["color"] = f"C{i}"; st["lw"] = 0.8
                st["label"] = f"{STYLE[name]['label']}, own T*, k* = {ks:g}"
                ax[0, 0].plot(phi, r.p_star, **st)
                ax[0, 1].plot(phi, r.tau_star, **st)
        for ph, kk in dem_pts:
            if kk != ks:
                continue
            pt = dem_shear_point(ctx, ph, ks, 0.7, 0.0, n, strain, f"fig7_phi{ph:g}_kstar{ks:g}")
            T_k = temperature_from_reduced(pt["T_star"], D, RATE)
            pt["models"] = {}
            for name in SHEAR_MODELS:
                m = shear(model(name, mat, rdf="torquato"), ph, RATE, T_k=T_k)
                pt["models"][name] = {"p_star": float(m.p_star), "tau_star": float(m.tau_star)}
            dem.append(pt)
        q = [p for p in dem if p["k_star"] == ks]
        if q:
            for j, key in enumerate(("p_star", "tau_star")):
                ax[0, j].errorbar([p["phi"] for p in q], [p[key] for p in q], yerr=[p[key + "_se"] for p in q], fmt="o",
                                  color=f"C{i}", label=f"DEM k* = {ks:g} ({q[0]['backend']})")
                for name, mk in (("classical", "x"), ("sskt", "+")):
                    ax[0, j].plot([p["phi"] for p in q], [p["models"][name][key] for p in q], mk, color=f"C{i}", ms=9,
                                  label=f"{STYLE[name]['label']} at DEM T*" if j == 0 else None)
    ax[0, 0].set(yscale="log", xlabel="φ", ylabel="p*", title="fig7a: e = 0.7 (lines: models' own T*)")
    ax[0, 1].set(yscale="log", xlabel="φ", ylabel="τ*", title="fig7b (x: KT, +: SSKT, at the DEM T*)")
    ax[0, 0].legend(fontsize=6)
    png = save_figure(fig, ctx.out / "fig7.png")
    write_csv(ctx.out / "fig7.csv", cols, {"e": 0.7, "T*": "each model's own steady-state T*", "g0": "Torquato"})
    if dem:
        dcols = {k: [p[k] for p in dem] for k in ("phi", "k_star", "T_star", "T_star_se", "p_star", "p_star_se", "tau_star", "tau_star_se")}
        for name in SHEAR_MODELS:
            for key in ("p_star", "tau_star"):
                dcols[f"{key}_{name}_at_dem_T"] = [p["models"][name][key] for p in dem]
        write_csv(ctx.out / "fig7_dem.csv", dcols, {"e": 0.7, "backend": dem[0]["backend"], "N": n, "strain": strain})
    errs = {}
    for name in SHEAR_MODELS:
        for key in ("p_star", "tau_star"):
            errs[f"{name}_{key}"] = [p["models"][name][key] / p[key] - 1 for p in dem]
    claims = []
    if dem:
        dense = max(dem, key=lambda p: (p["phi"], -p["k_star"]))
        kt_e = dense["models"]["classical"]["p_star"] / dense["p_star"] - 1
        sk_e = dense["models"]["sskt"]["p_star"] / dense["p_star"] - 1
        se = dense["p_star_se"] / dense["p_star"]
        claims.append(claim("kt-overpredicts-dense", "classical KT over-predicts p at large φ (fig. 7)", "KT over-predicts p and τ",
                            100 * kt_e, 100 * se, HOLDS if kt_e > 0.10 else FAILS,
                            f"KT/DEM − 1 of p* > 10 % at φ = {dense['phi']:g}, k* = {dense['k_star']:g} (value in %), at the DEM T*"))
        claims.append(claim("sskt-shear-p", "SSKT matches the DEM pressure at large φ (fig. 7)", "SSKT matches the DEM",
                            100 * sk_e, 100 * se, HOLDS if abs(sk_e) <= 0.10 else FAILS,
                            f"|SSKT/DEM − 1| of p* ≤ 10 % at φ = {dense['phi']:g}, k* = {dense['k_star']:g} (value in %), at the DEM T*"))
    return {"title": "p*, tau* vs phi", "metrics": {"dem": dem, "rel_err_at_dem_T": errs}, "claims": claims, "figures": [png],
            "missing": sorted(set(missing)),
            "choices": {"models": "lines: each model's own steady T*; markers: models fed the DEM-measured T_k (as the paper)",
                        "dem": f"d = {D:g} m, rho = {RHO:g} kg/m^3, shear rate {RATE:g} 1/s, N = {n}, strain {strain:g} "
                               "(first third discarded), frictionless, e = 0.7"}}


def table2_text(result: dict) -> str:
    """Table 2 as text: our DEM, the paper-quoted DEM, and the models at each DEM's T*."""
    from ..flows.shear import TABLE2_DEM

    m = result.get("metrics", {})
    lines = ["Simple shear, phi = 0.6, e = 0.7, frictionless (p*, tau* in rho d^2 gamma^2; T* = T_k/(d gamma)^2)",
             f"{'source':<34}{'k*':>8}{'T*':>14}{'p*':>14}{'tau*':>14}{'tau/p':>16}"]
    for d in m.get("dem", []):
        lines.append(f"{'our DEM (' + d.get('backend', '?') + ')':<34}{d['k_star']:>8.0e}{d['T_star']:>8.3f} ± {d['T_star_se']:<4.2f}"
                     f"{d['p_star']:>8.2f} ± {d['p_star_se']:<4.2f}{d['tau_star']:>8.2f} ± {d['tau_star_se']:<4.2f}"
                     f"{d['tau_over_p']:>9.4f} ± {d['tau_over_p_se']:.4f}")
        for name, v in d.get("models", {}).items():
            lines.append(f"{'  ' + name + ' at this T*':<34}{'':>8}{'':>14}{v['p_star']:>8.2f}{'':>6}{v['tau_star']:>8.2f}")
    for r in TABLE2_DEM:
        lines.append(f"{'Vescovi & Luding (paper-quoted)':<34}{r['k_star']:>8.0e}{r['T_star']:>8.3f}{'':>6}{r['p_star']:>8.2f}{'':>6}"
                     f"{r['tau_star']:>8.2f}{'':>6}{r['tau_over_p']:>9.4f}")
    return "\n".join(lines)
