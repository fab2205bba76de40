"""Table 2, figures 6 and 7: steady simple shear (Lees–Edwards DEM) and frictional regime maps.

The theory side comes from ``sskt.flows`` (``table2``, ``steady_shear``, ``regime_map``). The DEM side
runs ``[flow] kind = "shear"`` cases (k* given, strain-controlled, Lees–Edwards boundaries) on the
built-in engine. The paper's quoted Table-2 numbers are labelled as such. The models' dense-shear
numbers depend on g0: every model-dependent claim is evaluated under each g0 of :data:`G0_CHOICES`
(the ``g0`` option picks the one shown first) and the report shows them side by side.

Parameter choice for the DEM cases (the paper gives φ, e and k* only): d = 1 mm, ρ = 2500 kg/m³,
γ̇ = 10 s⁻¹, k from k*; frictionless except in fig6.
"""

from __future__ import annotations

import math

import numpy as np

from .. import Material, model
from ..theory.scales import reduced_pressure, reduced_shear_stress, reduced_temperature, temperature_from_reduced
from .core import ERR_BLOCKS, ERR_COUNT, ERR_JACKKNIFE, ERR_NONE_MODELS, ERR_NONE_QUOTED, ERR_RATIO, FAILS, HOLDS, \
    UNDECIDED, UNTESTED, Context, Sample, block_mean, by_g0, claim, derive, figure, flows_function, \
    not_measured, recipe, rms, save_figure, unavailable_note, write_csv
from .gas import STYLE

D, RHO, RATE = 1e-3, 2500.0, 10.0
SHEAR_MODELS = ("classical", "berzi-jenkins", "sskt", "sskt-corrected")

#: the radial distribution functions the dense-shear verdicts are shown under: name -> (rdf, its
#: parameters, label). The first is the default; ``sskt reproduce table2 --g0 NAME`` picks another.
G0_CHOICES = {
    "torquato": ("torquato", {"phi_c": 0.64}, "Torquato, φ_c = 0.64"),
    "chialvo-sundaresan": ("chialvo-sundaresan", {"phi_c": 0.634}, "Chialvo–Sundaresan, φ_c = 0.634"),
}
DEFAULT_G0 = "torquato"
REGIME_CRITERION = ("holds if every resolved pair is ordered alike; does not hold if one is not; undecided if no pair "
                    "is resolved")


def g0_order(ctx: Context) -> list[str]:
    """The g0 names, the one chosen for this run (``ctx.options["g0"]``) first."""
    first = ctx.options.get("g0", DEFAULT_G0)
    if first not in G0_CHOICES:
        raise ValueError(f"g0 {first!r} is unknown: choose one of {', '.join(G0_CHOICES)}")
    return [first] + [g for g in G0_CHOICES if g != first]


def shear_model(name: str, mat: Material, g0: str = DEFAULT_G0):
    """Model ``name`` with the g0 ``g0`` of :data:`G0_CHOICES`."""
    rdf, params, _ = G0_CHOICES[g0]
    return model(name, mat, rdf=rdf, rdf_params=dict(params))


def at_dem_T(name: str, mat: Material, phi: float, g0: str, key: str):
    """``fn(means)``: the model's steady-shear ``key`` (p_star, tau_star, f_over_f_KT) at the DEM's T*."""
    shear = flows_function("steady_shear")
    mdl = shear_model(name, mat, g0)
    return lambda m: float(getattr(shear(mdl, phi, RATE, T_k=temperature_from_reduced(m["T_star"], D, RATE)), key))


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
    cols = {"T_star": reduced_temperature(s["T_k"][sel], D, RATE), "p_star": reduced_pressure(s["p"][sel], RHO, D, RATE),
            "tau_star": reduced_shear_stress(s["tau_xy"][sel], RHO, D, RATE), "tau_over_p": s["tau_xy"][sel] / s["p"][sel],
            "Te_Tk": s["T_e"][sel] / s["T_k"][sel]}
    if "mean_contact_duration" in s:
        out["tDEM_tc"], out["tDEM_tc_se"] = block_mean(s["mean_contact_duration"][sel] / mat.contact_time)
        cols["tDEM_tc"] = s["mean_contact_duration"][sel] / mat.contact_time
    out["_sample"] = Sample.from_series(cols)
    out["_material"] = mat
    return out


def _public(pt: dict) -> dict:
    """A DEM point without its in-memory objects (for result.json)."""
    return {k: v for k, v in pt.items() if not k.startswith("_")}


def _model_rel(pt: dict, name: str, g0: str, key: str):
    """``fn(means)``: model ``name`` (g0 ``g0``) at the DEM's T* over the DEM's ``key`` − 1."""
    pred = at_dem_T(name, pt["_material"], pt["phi"], g0, key)
    return lambda m: pred(m) / m[key] - 1


# ------------------------------------------------------------------------------------------ table 2
def _table2_grid(ctx: Context):
    """Table 2's DEM runs: the k*, N and strain."""
    k_stars = ctx.pick(tiny=(1e3, 1e4), quick=(1e3, 1e5), full=(1e3, 1e5, 1e7))  # steps grow as sqrt(k*)
    return k_stars, ctx.pick(tiny=250, quick=500, full=2000), ctx.pick(tiny=3.0, quick=5.0, full=50.0)


def _table2_runs(ctx: Context) -> list[tuple[dict, str]]:
    k_stars, n, strain = _table2_grid(ctx)
    return [(shear_case(0.6, ks, 0.7, 0.0, n, strain), f"table2_kstar{ks:g}") for ks in k_stars]


@recipe("table2", "Simple shear at phi = 0.6, e = 0.7: p*, tau*, T*, tau/p vs Table 2 and the models", runs=_table2_runs)
def table2(ctx: Context) -> dict:
    from ..flows.shear import TABLE2_DEM

    t2 = flows_function("table2")
    g0s = g0_order(ctx)
    rdf0, params0, label0 = G0_CHOICES[g0s[0]]
    k_stars, n, strain = _table2_grid(ctx)
    rows_by_g0 = {g: t2(models=SHEAR_MODELS, k_stars=tuple(sorted(set(k_stars) | {1e3, 1e7})), rdf=G0_CHOICES[g][0],
                        rdf_params=dict(G0_CHOICES[g][1])) for g in g0s}
    rows = rows_by_g0[g0s[0]]
    missing, dem = [], {}
    for ks in k_stars:
        dem[ks] = dem_shear_point(ctx, 0.6, ks, 0.7, 0.0, n, strain, f"table2_kstar{ks:g}")
    for ks, pt in dem.items():  # the models fed our DEM's T*
        mat = Material.from_k_star(d=D, rho=RHO, k_star=ks, shear_rate=RATE, e=0.7)
        pt["models_by_g0"] = {}
        for g in g0s:
            pt["models_by_g0"][g] = {}
            for name in SHEAR_MODELS:
                m = flows_function("steady_shear")(shear_model(name, mat, g), 0.6, RATE, T_k=temperature_from_reduced(pt["T_star"], D, RATE))
                pt["models_by_g0"][g][name] = {"p_star": float(m.p_star), "tau_star": float(m.tau_star),
                                               "f_over_f_KT": float(m.f_over_f_KT)}
        pt["models"] = pt["models_by_g0"][g0s[0]]
    cols = {k: [r.get(k, math.nan) for r in rows] for k in rows[0]}
    write_csv(ctx.out / "table2.csv", cols, {"source": f"models: sskt.flows.table2 (g0 {label0}); "
                                             "dem_*: Vescovi & Luding 2016 as quoted by the paper (Table 2)"})
    if dem:
        dcols = {k: [pt[k] for pt in dem.values()] for k in ("k_star", "T_star", "T_star_se", "p_star", "p_star_se",
                                                              "tau_star", "tau_star_se", "tau_over_p", "tau_over_p_se")}
        for g in g0s:
            dcols[f"f_over_f_KT_sskt_{g}"] = [pt["models_by_g0"][g]["sskt"]["f_over_f_KT"] for pt in dem.values()]
        write_csv(ctx.out / "table2_dem.csv", dcols, {"phi": 0.6, "e": 0.7, "N": n, "strain": strain,
                                                      "f_over_f_KT": "SSKT at the DEM's T*, per g0"})
    fig, ax = figure()
    for i, name in enumerate(SHEAR_MODELS):
        q = [r for r in rows if r["model"] == name]
        ax[0, 0].plot([r["k_star"] for r in q], [r.get("p_star_at_dem_T", math.nan) for r in q], marker="o", **STYLE[name])
    ax[0, 0].plot([r["k_star"] for r in TABLE2_DEM], [r["p_star"] for r in TABLE2_DEM], "k*", ms=12, label="Table 2 DEM (paper-quoted)")
    if dem:
        ax[0, 0].errorbar(list(dem), [v["p_star"] for v in dem.values()], yerr=[v["p_star_se"] for v in dem.values()],
                          fmt="s", color="tab:blue", label="our DEM")
    else:
        unavailable_note(ax[0, 0], "our DEM: no sheared run")
    ax[0, 0].set(xscale="log", xlabel="k*", ylabel="p* at the DEM's T*", title=f"table2: φ = 0.6, e = 0.7 (g0 {label0})")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "table2.png")
    quoted = {r["k_star"]: r for r in TABLE2_DEM}
    claims = []
    if len(dem) >= 2:
        ks = sorted(dem)
        a, b = dem[ks[0]], dem[ks[-1]]
        span = f"k* = {ks[0]:g} and {ks[-1]:g}"
        r_tp, r_tp_se = derive(lambda x, y: y["tau_over_p"] / x["tau_over_p"] - 1, a["_sample"], b["_sample"])
        claims.append(claim("tau-p-k", "τ/p independent of k at φ = 0.6", "'the difference between the τ/p values is less than 2 %'",
                            quantity=f"our DEM τ/p at k* = {ks[-1]:g} over that at {ks[0]:g}, − 1",
                            measured=100 * r_tp, error=100 * r_tp_se, unit="%", error_kind=ERR_RATIO, test="|x|<",
                            threshold=2.0))
        # the paper's other half of the argument: T_k does not depend on stiffness (T_soft/T_hard = 1)
        others = ks[1:]
        dev, dev_se = derive(lambda x, *ys: max(abs(y["T_star"] / x["T_star"] - 1) for y in ys), a["_sample"],
                             *[dem[k]["_sample"] for k in others])
        claims.append(claim("T-k", "T_k independent of k at φ = 0.6", "T* = 0.58 vs 0.66 at k* = 10³, 10⁷ ('less than 11 %')",
                            quantity=f"largest |T*(k*)/T*(k* = {ks[0]:g}) − 1| over k* = {', '.join(f'{k:g}' for k in others)}",
                            measured=100 * dev, error=100 * dev_se, unit="%", error_kind=ERR_RATIO, test="|x|<", threshold=11.0))
        # Table 2's central statement: p and τ change by the ratio of f/f_KT between the two stiffnesses
        for key, label, pct in (("p_star", "p", 75), ("tau_star", "τ", 72)):
            rows_g = {}
            for g in g0s:
                fa = at_dem_T("sskt", a["_material"], 0.6, g, "f_over_f_KT")
                fb = at_dem_T("sskt", b["_material"], 0.6, g, "f_over_f_KT")
                val, err = derive(lambda x, y: (y[key] / x[key]) / (fb(y) / fa(x)) - 1, a["_sample"], b["_sample"])
                ratio_dem = b[key] / a[key]
                ratio_f = b["models_by_g0"][g]["sskt"]["f_over_f_KT"] / a["models_by_g0"][g]["sskt"]["f_over_f_KT"]
                rows_g[g] = claim(f"{label.replace('τ', 'tau')}-ratio-f", f"{label} changes by the ratio of f/f_KT between {span} (Table 2)",
                                  f"{label}_soft/{label}_hard = f/f_KT; {label} differs by as much as {pct} % between k* = 10³ and 10⁷",
                                  quantity=(f"our DEM {label}(k* = {ks[-1]:g})/{label}(k* = {ks[0]:g}) = {ratio_dem:.3f} over SSKT's "
                                            f"f/f_KT ratio {ratio_f:.3f} at the DEM's T*, − 1"),
                                  measured=100 * val, error=100 * err, unit="%", error_kind=ERR_RATIO, test="|x|<",
                                  threshold=10.0)
            claims.append(by_g0(rows_g))
    else:
        claims.append(not_measured("tau-p-k", "τ/p independent of k at φ = 0.6",
                                   f"{quoted[1e3]['tau_over_p']} vs {quoted[1e7]['tau_over_p']} (paper-quoted DEM)",
                                   "our DEM τ/p ratio between two k*", "; ".join(missing) or "fewer than two k*",
                                   threshold=2.0, unit="%", error_kind=ERR_RATIO))
    for ks in sorted(set(dem) & set(quoted)):
        a = dem[ks]
        for key, label in (("T_star", "T*"), ("p_star", "p*"), ("tau_star", "τ*")):
            ref = quoted[ks][key]
            val, err = derive(lambda m: m[key] / ref - 1, a["_sample"])
            claims.append(claim(f"dem-vs-table2-{key}-k{ks:g}", f"our DEM reproduces Table 2's {label} at k* = {ks:g} (check of our DEM)",
                                f"{label} = {ref} (Vescovi & Luding, paper-quoted)",
                                quantity=f"our DEM {label} over the quoted value − 1", measured=100 * val, error=100 * err,
                                unit="%", error_kind=ERR_BLOCKS, test="|x|<", threshold=5.0))
    if 1e3 in dem:
        a = dem[1e3]
        for name in ("classical", "sskt"):
            rows_g = {}
            for g in g0s:
                val, err = derive(_model_rel(a, name, g, "p_star"), a["_sample"])
                rows_g[g] = claim(f"{name}-p-ourdem", f"{name} p* at our DEM's T* vs our DEM p* (k* = 10³)",
                                  "SSKT matches, KT over-predicts", quantity=f"{name} p* at our DEM's T* over our DEM's − 1",
                                  measured=100 * val, error=100 * err, unit="%", error_kind=ERR_JACKKNIFE,
                                  test="|x|<" if name == "sskt" else ">", threshold=10.0)
            claims.append(by_g0(rows_g))
    rows_p, rows_bj = {}, {}
    for g in g0s:
        sk = {r["k_star"]: r for r in rows_by_g0[g] if r["model"] == "sskt"}
        bj = {r["k_star"]: r for r in rows_by_g0[g] if r["model"] == "berzi-jenkins"}
        r = sk[1e3]
        e_p = r["p_star_at_dem_T"] / r["dem_p_star"] - 1
        rows_p[g] = claim("table2-sskt-p", "SSKT p* at the DEM's T* matches Table 2 (k* = 10³)",
                          f"p* = {r['dem_p_star']} (paper-quoted DEM)",
                          quantity="SSKT p* at the quoted T* over the quoted p* − 1", measured=100 * e_p, error=None,
                          unit="%", error_kind=ERR_NONE_QUOTED, test="|x|<", threshold=10.0)
        d_bj = sk[1e3]["p_star_at_dem_T"] / bj[1e3]["p_star_at_dem_T"] - 1
        rows_bj[g] = claim("sskt-vs-bj-shear", "SSKT and Berzi & Jenkins differ little in steady shear", "'not much difference'",
                           quantity="p*_SSKT/p*_BJ − 1 at k* = 10³, both at the quoted DEM T*", measured=100 * d_bj, error=None,
                           unit="%", error_kind=ERR_NONE_MODELS, test="|x|<", threshold=10.0)
    claims += [by_g0(rows_p), by_g0(rows_bj)]
    return {"title": "Table 2: steady shear at phi = 0.6", "metrics": {"rows": rows, "rows_by_g0": rows_by_g0,
                                                                       "dem": [_public(v) for v in dem.values()]},
            "claims": claims, "figures": [png], "missing": missing,
            "choices": {"dem": f"d = {D:g} m, rho = {RHO:g} kg/m^3, shear rate {RATE:g} 1/s, N = {n}, strain {strain:g}",
                        "g0": f"{label0} (verdicts under {', '.join(G0_CHOICES[g][2] for g in g0s[1:])} beside it)",
                        "quoted": "Table 2 DEM numbers are Vescovi & Luding (2016) as quoted by the paper (conventions §7)",
                        "backend": ", ".join(sorted({v["backend"] for v in dem.values()})) or "none"}}


# ------------------------------------------------------------------------------------------ fig 6
FIG6_MUS, FIG6_E = (0.1, 0.5, 1.0), 0.7


def _fig6_grid(ctx: Context):
    """fig6's DEM runs: the (mu, phi, k*) points, N and strain."""
    mus = FIG6_MUS
    dem_pts = ctx.pick(tiny=[], quick=[(mu, 0.5, 1e4) for mu in mus],
                       full=[(mu, phi, ks) for mu in mus for phi in (0.4, 0.5, 0.55) for ks in (1e4, 1e5, 1e6)])
    return dem_pts, ctx.pick(tiny=250, quick=500, full=2000), ctx.pick(tiny=3.0, quick=5.0, full=30.0)


def _fig6_runs(ctx: Context) -> list[tuple[dict, str]]:
    dem_pts, n, strain = _fig6_grid(ctx)
    return [(shear_case(ph, ks, FIG6_E, mu, n, strain), f"fig6_mu{mu:g}_phi{ph:g}_kstar{ks:g}") for mu, ph, ks in dem_pts]


@recipe("fig6", "Regime maps for mu = 0.1, 0.5, 1.0: SSKT T_e/T_k contours and DEM t_DEM/t_c", runs=_fig6_runs)
def fig6(ctx: Context) -> dict:
    rmap = flows_function("regime_map")
    mus, e = FIG6_MUS, FIG6_E
    fig, ax = figure(3)
    cols, metrics, missing = {}, {}, []
    dem_pts, n, strain = _fig6_grid(ctx)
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
        elif pts:
            unavailable_note(ax[0, j], "DEM t_DEM/t_c: no DEM run")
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
    claims = []
    if pairs:
        # a pair counts only where the DEM resolves the order of t_DEM/t_c (difference beyond 2 SE)
        resolved = [(a, b) for a, b in pairs
                    if abs(a["tDEM_tc"] - b["tDEM_tc"]) > 2 * math.hypot(a["tDEM_tc_se"], b["tDEM_tc_se"])]
        conc = sum(1 for a, b in resolved if (a["tDEM_tc"] - b["tDEM_tc"]) * (a["Te_Tk_map"] - b["Te_Tk_map"]) > 0)
        share = 100 * conc / len(resolved) if resolved else None
        verdict = UNDECIDED if not resolved else (HOLDS if conc == len(resolved) else FAILS)
        claims.append(claim("regime-map", "SSKT's T_e/T_k and Campbell's t_DEM/t_c rank the flows alike (fig. 6)",
                            "'a very similar profile'",
                            quantity=(f"share of DEM point pairs ordered alike by t_DEM/t_c and the map's T_e/T_k, among the "
                                      f"{len(resolved)} of {len(pairs)} pairs whose t_DEM/t_c differ by more than 2 SE"),
                            measured=share, error=None, unit="%", error_kind=ERR_COUNT, test=">", threshold=100.0,
                            verdict=verdict, criterion=REGIME_CRITERION))
        fns = [(lambda ratio: (lambda m: ratio / m["Te_Tk"] - 1))(g["Te_Tk_map"]) for g in pts]
        worst, worst_se = derive(lambda *m: max(abs(f(x)) for f, x in zip(fns, m)), *[g["_sample"] for g in pts])
        claims.append(claim("regime-te", "the map's T_e/T_k matches the DEM's T_e/T_k at the DEM points", "T_e/T_k = H t_c/t_f in shear",
                            quantity=f"largest |map T_e/T_k over DEM T_e/T_k − 1| over {len(pts)} frictional sheared runs "
                                     f"(RMS {100 * rms([f(g['_sample'].full) for f, g in zip(fns, pts)]):.1f} %)",
                            measured=100 * worst, error=100 * worst_se, unit="%", error_kind=ERR_JACKKNIFE, test="<",
                            threshold=20.0))
    else:
        note = "; ".join(sorted(set(missing))) or "no DEM points at this size"
        claims.append(not_measured("regime-map", "SSKT's T_e/T_k and Campbell's t_DEM/t_c rank the flows alike (fig. 6)",
                                   "'a very similar profile'", "share of DEM point pairs ordered alike", note,
                                   error_kind=ERR_COUNT, unit="%", criterion=REGIME_CRITERION))
    for mu in mus:
        metrics[f"{mu:g}"]["dem"] = [_public(g) for g in metrics[f"{mu:g}"].get("dem", [])]
    return {"title": "Regime maps", "metrics": metrics, "claims": claims, "figures": [png], "missing": sorted(set(missing)),
            "choices": {"phi_c": "flows' documented defaults (unverified, conventions §8)",
                        "dem": f"frictional LSD (mu as in the panel), e = {e}, N = {n}, strain {strain:g}, d = {D:g} m, "
                               f"rho = {RHO:g} kg/m^3, shear rate {RATE:g} 1/s; DEM points {len(dem_pts)}"}}


# ------------------------------------------------------------------------------------------ fig 7
FIG7_K_STARS = (1e3, 1e4, 1e5)


def _fig7_grid(ctx: Context):
    """fig7's DEM runs: the (phi, k*) points, N and strain."""
    dem_pts = ctx.pick(tiny=[(0.5, 1e3)], quick=[(0.3, 1e3), (0.5, 1e3), (0.58, 1e3)],
                       full=[(ph, ks) for ks in FIG7_K_STARS for ph in (0.2, 0.3, 0.4, 0.5, 0.55, 0.58, 0.6)])
    return dem_pts, ctx.pick(tiny=250, quick=500, full=2000), ctx.pick(tiny=3.0, quick=5.0, full=50.0)


def _fig7_runs(ctx: Context) -> list[tuple[dict, str]]:
    dem_pts, n, strain = _fig7_grid(ctx)
    return [(shear_case(ph, ks, 0.7, 0.0, n, strain), f"fig7_phi{ph:g}_kstar{ks:g}") for ph, ks in dem_pts]


@recipe("fig7", "p* and tau* vs phi for k* = 1e3, 1e4, 1e5 (e = 0.7): DEM and the models", runs=_fig7_runs)
def fig7(ctx: Context) -> dict:
    shear = flows_function("steady_shear")
    g0s = g0_order(ctx)
    label0 = G0_CHOICES[g0s[0]][2]
    k_stars = FIG7_K_STARS
    phi = np.linspace(0.1, 0.6, 26)
    fig, ax = figure(2)
    cols = {"phi": phi}
    missing, dem = [], []
    dem_pts, n, strain = _fig7_grid(ctx)
    for i, ks in enumerate(k_stars):
        mat = Material.from_k_star(d=D, rho=RHO, k_star=ks, shear_rate=RATE, e=0.7)
        for name in SHEAR_MODELS:
            r = shear(shear_model(name, mat, g0s[0]), phi, RATE)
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
                m = shear(shear_model(name, mat, g0s[0]), ph, RATE, T_k=T_k)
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
    if not dem:
        unavailable_note(ax[0, 0], "no DEM run;\ncurves use each model's own T*")
    ax[0, 0].set(yscale="log", xlabel="φ", ylabel="p*", title="fig7a: e = 0.7 (lines: models' own T*)")
    ax[0, 1].set(yscale="log", xlabel="φ", ylabel="τ*", title="fig7b (x: KT, +: SSKT, at the DEM T*)")
    ax[0, 0].legend(fontsize=6)
    png = save_figure(fig, ctx.out / "fig7.png")
    write_csv(ctx.out / "fig7.csv", cols, {"e": 0.7, "T*": "each model's own steady-state T*", "g0": label0})
    if dem:
        dcols = {k: [p[k] for p in dem] for k in ("phi", "k_star", "T_star", "T_star_se", "p_star", "p_star_se", "tau_star", "tau_star_se")}
        for name in SHEAR_MODELS:
            for key in ("p_star", "tau_star"):
                dcols[f"{key}_{name}_at_dem_T"] = [p["models"][name][key] for p in dem]
        write_csv(ctx.out / "fig7_dem.csv", dcols, {"e": 0.7, "backend": dem[0]["backend"], "N": n, "strain": strain,
                                                    "g0": label0})
    errs = {}
    for name in SHEAR_MODELS:
        for key in ("p_star", "tau_star"):
            errs[f"{name}_{key}"] = [p["models"][name][key] / p[key] - 1 for p in dem]
    claims = []
    if dem:
        dense = max(dem, key=lambda p: (p["phi"], -p["k_star"]))
        dilute = min(dem, key=lambda p: (p["phi"], -p["k_star"]))
        where = f"φ = {dense['phi']:g}, k* = {dense['k_star']:g}"
        for key, label in (("p_star", "p"), ("tau_star", "τ")):
            kt_rows, sk_rows = {}, {}
            for g in g0s:
                v, e = derive(_model_rel(dense, "classical", g, key), dense["_sample"])
                kt_rows[g] = claim(f"kt-overpredicts-dense-{label.replace('τ', 'tau')}",
                                   f"classical KT over-predicts {label} at large φ (fig. 7)", "KT over-predicts p and τ",
                                   quantity=f"KT/DEM − 1 of {label}* at {where}, KT at the DEM's T*", measured=100 * v,
                                   error=100 * e, unit="%", error_kind=ERR_JACKKNIFE, test=">", threshold=10.0)
                v, e = derive(_model_rel(dense, "sskt", g, key), dense["_sample"])
                sk_rows[g] = claim(f"sskt-shear-{label.replace('τ', 'tau')}", f"SSKT matches the DEM {label} at large φ (fig. 7)",
                                   "SSKT matches the DEM",
                                   quantity=f"SSKT/DEM − 1 of {label}* at {where}, SSKT at the DEM's T*", measured=100 * v,
                                   error=100 * e, unit="%", error_kind=ERR_JACKKNIFE, test="|x|<", threshold=10.0)
            claims += [by_g0(kt_rows), by_g0(sk_rows)]
        if dilute["phi"] <= 0.3:
            rows_g = {}
            for g in g0s:
                fk, fs = _model_rel(dilute, "classical", g, "p_star"), _model_rel(dilute, "sskt", g, "p_star")
                v, e = derive(lambda m: max(abs(fk(m)), abs(fs(m))), dilute["_sample"])
                rows_g[g] = claim("dilute-shear-both", "at small φ both KT and SSKT match the DEM (fig. 7)",
                                  "'the results from both KT model and SSKT model could match the DEM results well'",
                                  quantity=f"larger of |KT/DEM − 1| and |SSKT/DEM − 1| of p* at φ = {dilute['phi']:g}, "
                                           f"k* = {dilute['k_star']:g}", measured=100 * v, error=100 * e, unit="%",
                                  error_kind=ERR_JACKKNIFE, test="<", threshold=10.0)
            claims.append(by_g0(rows_g))
        phi_d = dense["phi"]
        same = sorted((p for p in dem if p["phi"] == phi_d), key=lambda p: p["k_star"])
        if len(same) >= 2:
            soft, stiff = same[0], same[-1]
            rows_g = {}
            for g in g0s:
                fa, fb = _model_rel(soft, "classical", g, "p_star"), _model_rel(stiff, "classical", g, "p_star")
                v, e = derive(lambda x, y: fa(x) - fb(y), soft["_sample"], stiff["_sample"])
                rows_g[g] = claim("kt-softer-worse", "smaller k increases the KT discrepancy (fig. 7)",
                                  "'smaller k results in larger t_c/t_f and further increases the discrepancy'",
                                  quantity=f"KT/DEM − 1 of p* at k* = {soft['k_star']:g} minus that at {stiff['k_star']:g} (φ = {phi_d:g})",
                                  measured=100 * v, error=100 * e, unit="%", error_kind=ERR_JACKKNIFE, test=">", threshold=0.0)
            claims.append(by_g0(rows_g))
    else:
        claims.append(not_measured("kt-overpredicts-dense-p", "classical KT over-predicts p and τ at large φ (fig. 7)",
                                   "KT over-predicts", "KT/DEM − 1 of p*", "; ".join(sorted(set(missing))),
                                   test=">", threshold=10.0, unit="%"))
    dem = [_public(p) for p in dem]
    return {"title": "p*, tau* vs phi", "metrics": {"dem": dem, "rel_err_at_dem_T": errs}, "claims": claims, "figures": [png],
            "missing": sorted(set(missing)),
            "choices": {"models": "lines: each model's own steady T*; markers: models fed the DEM-measured T_k (as the paper)",
                        "g0": f"{label0} (verdicts under {', '.join(G0_CHOICES[g][2] for g in g0s[1:])} beside it)",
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
