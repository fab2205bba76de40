"""Figures 8–9 and the ``h-exact`` check: homogeneous cooling in a periodic cube.

Paper setting (§III.B): φ = 0.2, e = 0.99, k = 10²–10⁴ N/m, T_k0 = 2×10⁻⁴ m²/s² (t_c/t_f < 0.05) and
2×10⁻² m²/s² (t_c/t_f > 0.1); Fig. 9b has t_c/t_f = 0.46. The paper does not give d or ρ: we take
ρ = 2500 kg/m³ and solve for d so that k = 10² N/m at T_k0 = 2×10⁻² m²/s² has t_c/t_f = 0.46 (only the
product ρd enters t_c/t_f; d sets the time unit).

Initial condition of the theory curves. The DEM starts with no overlaps, so T_e = 0 and
T_g = T_k0; within a few t_c part of that energy moves into T_e. The theories are started at the
same *energy*: T_k(0) solves T_k + T_e,model(T_k)/3 = T_k0 (for classical KT, T_k(0) = T_k0). The
paper-literal start T_k(0) = T_k0 is reported beside it (``*_literal`` metrics). θ = T_k/T_k0 and the
rescaled time τ = (8/d)(1−e²)φg0√(T_k0/π) t use the DEM's T_k0 for every curve.

Statistical errors: independent seeds (the initial packing and velocities); every DEM point is the
seed mean ± its standard error.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .. import Material, model
from ..theory.scales import haff_rate
from .core import ERR_SEEDS, Context, Sample, block_mean, claim, derive, figure, flows_function, \
    recipe, rms, rms_rel_err, save_figure, seed_mean, write_csv
from .gas import STYLE, stiffness_for

PHI, E, RHO = 0.2, 0.99, 2500.0
T_HIGH, T_LOW = 2e-2, 2e-4
K_VALUES = (1e2, 1e3, 1e4)
KAPPA_9B = 0.46
COOLING_MODELS = ("classical", "berzi-jenkins", "berzi-jenkins-extended", "sskt", "sskt-corrected")


def cooling_diameter() -> float:
    """d [m] such that k = 10² N/m, T_k0 = 2×10⁻² m²/s², φ = 0.2, e = 0.99, ρ = 2500 give t_c/t_f = 0.46."""

    def kappa(d):
        return model("classical", Material(d=d, rho=RHO, k=K_VALUES[0], e=E), rdf="carnahan-starling").tc_over_tf(PHI, T_HIGH)

    return brentq(lambda d: kappa(d) - KAPPA_9B, 1e-4, 1.0, xtol=1e-12)


def _material(k: float, e: float = E, d: float | None = None) -> Material:
    return Material(d=d or cooling_diameter(), rho=RHO, k=k, e=e)


def _model(name: str, mat: Material):
    return model(name, mat, rdf="carnahan-starling")


def cooling_case(mat: Material, phi: float, T_k0: float, tau_max: float, n: int, seed: int, samples: int = 60) -> dict:
    rate = haff_rate(mat, phi, T_k0, g0=_model("classical", mat).g0(phi))
    duration = tau_max / rate
    return {
        "material": {"d": mat.d, "rho": mat.rho, "k": mat.k, "e": mat.e, "mu": 0.0},
        "system": {"n_particles": int(n), "phi": float(phi), "seed": int(seed)},
        "initial": {"T_k": float(T_k0)},
        "run": {"dt_per_contact": 50.0, "duration": duration, "sample_every": duration / samples},
        "flow": {"kind": "periodic"},
    }


def cooling_runs(mat: Material, phi: float, T_k0: float, tau_max: float, n: int, seeds, tag: str) -> list[tuple[dict, str]]:
    """The DEM runs of :func:`dem_cooling`: one per seed."""
    return [(cooling_case(mat, phi, T_k0, tau_max, n, s), f"{tag}_seed{s}") for s in seeds]


def dem_cooling(ctx: Context, mat: Material, phi: float, T_k0: float, tau_max: float, n: int, seeds, tag: str) -> dict:
    """Seed-averaged DEM cooling curve: t, τ, θ = T_k/T_k0, T_e/T_k0 (means and standard errors)."""
    runs = [ctx.dem(case, t) for case, t in cooling_runs(mat, phi, T_k0, tau_max, n, seeds, tag)]
    m = min(len(r["t"]) for r in runs)
    t = runs[0]["t"][:m]
    T0 = np.mean([r["T_k"][0] for r in runs])
    th, th_se = seed_mean([r["T_k"][:m] / T0 for r in runs])
    te, te_se = seed_mean([r["T_e"][:m] / T0 for r in runs])
    rate = haff_rate(mat, phi, T0, g0=_model("classical", mat).g0(phi))
    sample = Sample.from_seeds([{"theta": r["T_k"][:m] / T0, "Te": r["T_e"][:m] / T0} for r in runs])
    return {"t": t, "tau": rate * t, "theta": th, "theta_se": th_se, "Te": te, "Te_se": te_se, "T_k0": T0,
            "kappa0": _model("classical", mat).tc_over_tf(phi, T0), "n_seeds": len(runs), "_sample": sample}


def theory_cooling(name: str, mat: Material, phi: float, T_k0: float, t, literal: bool = False) -> dict:
    """θ(t) and T_e/T_k0 of a model from ``sskt.flows.homogeneous_cooling`` (energy-matched start)."""
    cool = flows_function("homogeneous_cooling")
    m = _model(name, mat)
    start = T_k0
    if not literal:
        start = brentq(lambda T: m.total_temperature(phi, T) - T_k0, 0.3 * T_k0, T_k0 * (1 + 1e-12), xtol=1e-15 * T_k0)
    r = cool(m, phi, start, t=np.asarray(t, float))
    return {"theta": np.asarray(r.T_k) / T_k0, "Te": np.asarray(r.T_e) / T_k0}


def _sizes(ctx: Context) -> dict:
    return ctx.pick(
        tiny=dict(n=250, seeds=(1, 2), tau_high=0.6, tau_low=0.3, k_high=(1e2,), k_low=(1e2,)),
        quick=dict(n=600, seeds=(1, 2), tau_high=2.0, tau_low=0.7, k_high=(1e2, 1e3), k_low=(1e2,)),
        full=dict(n=2000, seeds=(1, 2, 3, 4), tau_high=4.0, tau_low=2.0, k_high=K_VALUES, k_low=K_VALUES),
    )


def _choices(ctx: Context, d: float) -> dict:
    sz = _sizes(ctx)
    return {
        "particles": f"rho = {RHO:g} kg/m^3 and d = {d:.5g} m, chosen so that k = 1e2 N/m at T_k0 = 2e-2 m^2/s^2 gives "
                     f"t_c/t_f = {KAPPA_9B} (the paper gives neither d nor rho)",
        "flow": f"phi = {PHI}, e = {E}, g0 Carnahan-Starling, frictionless LSD, dt = t_c/50",
        "run": f"N = {sz['n']}, seeds {list(sz['seeds'])}; high T_k0 to tau = {sz['tau_high']:g} for k = "
               f"{', '.join(f'{k:g}' for k in sz['k_high'])} N/m; low T_k0 to tau = {sz['tau_low']:g} for k = "
               f"{', '.join(f'{k:g}' for k in sz['k_low'])} N/m",
        "theory_start": "energy-matched: T_k(0) + T_e(T_k(0))/3 = T_k0 of the DEM (paper-literal start in *_literal)",
        "errors": "standard error over independent seeds",
    }


def _curve_runs(ctx, cases) -> list[tuple[dict, str]]:
    """The DEM runs of :func:`_curves` for each (k, T0, tau_max) of ``cases``."""
    sz = _sizes(ctx)
    return [run for k, T0, tau_max in cases
            for run in cooling_runs(_material(k), PHI, T0, tau_max, sz["n"], sz["seeds"], f"cool_T{T0:g}_k{k:g}")]


def _curves(ctx, k, T0, tau_max, names):
    sz = _sizes(ctx)
    mat = _material(k)
    dem = dem_cooling(ctx, mat, PHI, T0, tau_max, sz["n"], sz["seeds"], f"cool_T{T0:g}_k{k:g}")
    th = {}
    for n in names:
        th[n] = theory_cooling(n, mat, PHI, dem["T_k0"], dem["t"])
        th[n + "_literal"] = theory_cooling(n, mat, PHI, dem["T_k0"], dem["t"], literal=True)
    return mat, dem, th


def _errors(dem, th, names, key="theta") -> dict:
    sel = dem["t"] > 0
    out = {}
    for n in names:
        for suffix in ("", "_literal"):
            out[n + suffix] = rms_rel_err(th[n + suffix][key][sel], dem[key][sel])
    return out


def _rms_fn(dem, th, name, key="theta"):
    """``fn(means)``: RMS relative error of model ``name``'s curve against the seed-mean DEM curve."""
    sel = dem["t"] > 0
    return lambda m: rms_rel_err(th[name][key][sel], m[key][sel])


def _end_fn(th, name):
    """``fn(means)``: the model's T_k over the DEM's at the last sample, minus 1."""
    return lambda m: th[name]["theta"][-1] / m["theta"][-1] - 1


def _end_err(dem, th, name) -> tuple[float, float]:
    """Model/DEM − 1 of T_k at the last sample, and its standard error over seeds."""
    return derive(_end_fn(th, name), dem["_sample"])


def _write(ctx, fname, blocks, header):
    cols = {}
    for label, (dem, th) in blocks.items():
        cols[f"tau_{label}"] = dem["tau"]
        cols[f"theta_dem_{label}"] = dem["theta"]
        cols[f"theta_dem_se_{label}"] = dem["theta_se"]
        cols[f"Te_dem_{label}"] = dem["Te"]
        cols[f"Te_dem_se_{label}"] = dem["Te_se"]
        for n, r in th.items():
            cols[f"theta_{n}_{label}"] = r["theta"]
            cols[f"Te_{n}_{label}"] = r["Te"]
    write_csv(ctx.out / fname, cols, header)


def _write_haff(ctx, fname, tau):
    """The classical-KT line the figure draws, Haff's law T_k/T_k0 = (1 + τ/2)⁻² on its grid of τ."""
    write_csv(ctx.out / fname, {"tau": tau, "theta_classical_haff": (1 + tau / 2) ** -2},
              {"curve": "Haff's law, T_k/T_k0 = (1 + tau/2)^-2 (classical KT, conventions §5)", "phi": PHI, "e": E})


# ------------------------------------------------------------------------------------------ fig 8
def _fig8_panels(ctx: Context):
    """fig8's panels: (which, T_k0, the k, tau_max) of each."""
    sz = _sizes(ctx)
    return (("low", T_LOW, sz["k_low"], sz["tau_low"]), ("high", T_HIGH, sz["k_high"], sz["tau_high"]))


@recipe("fig8", "Homogeneous cooling, phi = 0.2, e = 0.99: DEM vs classical KT at low and high T_k0",
        runs=lambda ctx: _curve_runs(ctx, [(k, T0, tau) for _, T0, ks, tau in _fig8_panels(ctx) for k in ks]))
def fig8(ctx: Context) -> dict:
    sz = _sizes(ctx)
    d = cooling_diameter()
    fig, ax = figure(2)
    blocks, metrics, missing = {}, {"low": {}, "high": {}}, []
    fits = {"low": {}, "high": {}}  # (DEM, theory) of each case, for the claims' errors
    tau_line = np.linspace(0, max(sz["tau_high"], sz["tau_low"]), 100)
    for j, (which, T0, ks, tau_max) in enumerate(_fig8_panels(ctx)):
        a = ax[0, j]
        for i, k in enumerate(ks):
            mat, dem, th = _curves(ctx, k, T0, tau_max, ("classical",))
            blocks[f"{which}_k{k:g}"] = (dem, th)
            a.errorbar(dem["tau"], dem["theta"], yerr=dem["theta_se"], fmt="o", ms=3, color=f"C{i}",
                       label=f"DEM k = {k:g} N/m (t_c/t_f0 = {dem['kappa0']:.3f})")
            err = _errors(dem, th, ("classical",))["classical"]
            end, end_se = _end_err(dem, th, "classical")
            metrics[which][f"{k:g}"] = {"kappa0": dem["kappa0"], "classical_rms_rel_err": err,
                                        "classical_end_rel_err": end, "end_rel_se": end_se, "tau_end": float(dem["tau"][-1])}
            fits[which][f"{k:g}"] = (dem, th)
        a.plot(tau_line, (1 + tau_line / 2) ** -2, "k-", label="classical KT (Haff)")
        a.set(xlabel="τ = (8/d)(1−e²)φ g0 √(T_k0/π) t", ylabel="T_k / T_k0",
              title=f"fig8{'ab'[j]}: T_k0 = {T0:g} m²/s²")
        a.legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig8.png")
    _write(ctx, "fig8.csv", blocks, {"phi": PHI, "e": E, "d [m]": d, "rho [kg/m^3]": RHO})
    _write_haff(ctx, "fig8_curves.csv", tau_line)
    claims = []
    low = metrics["low"]
    if low:
        ks = list(low)
        fns = [_end_fn(fits["low"][k][1], "classical") for k in ks]
        worst, worst_se = derive(lambda *m: max(abs(f(x)) for f, x in zip(fns, m)), *[fits["low"][k][0]["_sample"] for k in ks])
        claims.append(claim("kt-low", "classical KT matches DEM when t_c/t_f < 0.05 (fig. 8a; Haff's law)",
                            "KT matches; k has almost no impact",
                            quantity=(f"largest |KT/DEM − 1| of T_k at the last sample (τ = {low[ks[0]]['tau_end']:.2g}) over "
                                      f"k = {', '.join(ks)} N/m (t_c/t_f0 ≤ {max(v['kappa0'] for v in low.values()):.3f})"),
                            measured=100 * worst, error=100 * worst_se, unit="%", error_kind=ERR_SEEDS, test="<",
                            threshold=5.0))
        if len(ks) >= 2:
            spread, spread_se = derive(lambda *m: max(x["theta"][-1] for x in m) / min(x["theta"][-1] for x in m) - 1,
                                       *[fits["low"][k][0]["_sample"] for k in ks])
            claims.append(claim("k-no-impact-low", "at t_c/t_f < 0.05 the stiffness has almost no impact on cooling (fig. 8a)",
                                "'k has almost no impact'",
                                quantity=f"largest over smallest DEM T_k/T_k0 at τ = {low[ks[0]]['tau_end']:.2g} among k = {', '.join(ks)} N/m, − 1",
                                measured=100 * spread, error=100 * spread_se, unit="%", error_kind=ERR_SEEDS, test="<",
                                threshold=5.0))
    high = metrics["high"]
    if high:
        soft = min(high, key=lambda k: float(k))
        m = high[soft]
        claims.append(claim("kt-fails-high", "classical KT fails at t_c/t_f > 0.1 in cooling (fig. 8b)",
                            "'the classical KT model can fail at low solid volume fractions'",
                            quantity=f"KT/DEM − 1 of T_k at τ = {m['tau_end']:.2g} (k = {soft} N/m, t_c/t_f0 = {m['kappa0']:.3f})",
                            measured=100 * m["classical_end_rel_err"], error=100 * m["end_rel_se"], unit="%",
                            error_kind=ERR_SEEDS, test="|x|>", threshold=5.0))
    return {"title": "Homogeneous cooling vs classical KT (fig. 8)", "choices": _choices(ctx, d), "metrics": metrics,
            "claims": claims, "figures": [png], "missing": missing}


# ------------------------------------------------------------------------------------------ fig 9
@recipe("fig9", "Homogeneous cooling: SSKT for each k, and T_k, T_e at t_c/t_f = 0.46 vs the other models",
        runs=lambda ctx: _curve_runs(ctx, [(k, T_HIGH, _sizes(ctx)["tau_high"]) for k in _sizes(ctx)["k_high"]]))
def fig9(ctx: Context) -> dict:
    sz = _sizes(ctx)
    d = cooling_diameter()
    fig, ax = figure(2)
    blocks, missing = {}, []
    errs, table, fits = {}, [], {}
    for i, k in enumerate(sz["k_high"]):
        mat, dem, th = _curves(ctx, k, T_HIGH, sz["tau_high"], COOLING_MODELS)
        blocks[f"k{k:g}"] = (dem, th)
        c = f"C{i}"
        ax[0, 0].errorbar(dem["tau"], dem["theta"], yerr=dem["theta_se"], fmt="o", ms=3, color=c,
                          label=f"DEM k = {k:g} N/m (t_c/t_f0 = {dem['kappa0']:.2f})")
        ax[0, 0].plot(dem["tau"], th["sskt"]["theta"], "--", color=c, label=f"SSKT k = {k:g}")
        e_theta = _errors(dem, th, COOLING_MODELS)
        e_te = _errors(dem, th, tuple(n for n in COOLING_MODELS if n not in ("classical", "berzi-jenkins")), key="Te")
        rs = dem["theta_se"][1:] / dem["theta"][1:]
        rel_se = float(np.mean(rs[np.isfinite(rs)])) if np.isfinite(rs).any() else math.nan
        fits[f"{k:g}"] = (dem, th)
        errs[f"{k:g}"] = {"kappa0": dem["kappa0"], "theta_rms_rel_err": e_theta, "Te_rms_rel_err": e_te,
                          "dem_theta_rel_se_mean": rel_se,
                          "theta_end_rel_err": {n: _end_err(dem, th, n)[0] for n in COOLING_MODELS},
                          "theta_end_rel_se": _end_err(dem, th, "classical")[1], "tau_end": float(dem["tau"][-1])}
        for n in COOLING_MODELS:
            table.append({"k": k, "kappa0": dem["kappa0"], "model": n, "theta_rms": e_theta[n],
                          "theta_end": errs[f"{k:g}"]["theta_end_rel_err"][n], "Te_rms": e_te.get(n, math.nan),
                          "dem_se": rel_se})
        if i == 0:  # fig 9b: the softest case, all models, T_k and T_e
            b = ax[0, 1]
            b.errorbar(dem["tau"], dem["theta"], yerr=dem["theta_se"], fmt="o", ms=3, color="k", label="DEM T_k/T_k0")
            b.errorbar(dem["tau"], dem["Te"], yerr=dem["Te_se"], fmt="s", ms=3, color="gray", label="DEM T_e/T_k0")
            for n in COOLING_MODELS:
                b.plot(dem["tau"], th[n]["theta"], **STYLE[n])
                if n not in ("classical", "berzi-jenkins"):
                    st = dict(STYLE[n]); st["label"] = None
                    b.plot(dem["tau"], th[n]["Te"], **st, alpha=0.7)
            b.set(xlabel="τ", ylabel="T / T_k0", title=f"fig9b: k = {k:g} N/m, t_c/t_f0 = {dem['kappa0']:.3f}")
            b.legend(fontsize=7)
    tl = np.linspace(0, sz["tau_high"], 100)
    ax[0, 0].plot(tl, (1 + tl / 2) ** -2, "k-", label="classical KT")
    ax[0, 0].set(xlabel="τ", ylabel="T_k / T_k0", title=f"fig9a: T_k0 = {T_HIGH:g} m²/s²")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "fig9.png")
    _write(ctx, "fig9.csv", blocks, {"phi": PHI, "e": E, "d [m]": d, "rho [kg/m^3]": RHO, "T_k0 [m^2/s^2]": T_HIGH})
    _write_haff(ctx, "fig9_curves.csv", tl)
    claims = []
    if errs:
        ks = list(errs)
        soft = min(errs, key=float)
        v = errs[soft]
        dem_s, th_s = fits[soft]
        gaps = [(_rms_fn(*fits[k], "classical"), _rms_fn(*fits[k], "sskt")) for k in ks]
        beat, beat_se = derive(lambda *m: min(kt(x) - sk(x) for (kt, sk), x in zip(gaps, m)), *[fits[k][0]["_sample"] for k in ks])
        claims.append(claim("sskt-beats-kt", "SSKT beats classical KT in cooling (fig. 9a)", "SSKT 'provides better predictions'",
                            quantity=("smallest over k = " + ", ".join(ks) + " N/m of (KT's RMS relative error of T_k(τ) "
                                      "minus SSKT's)" + f" (at k = {soft}: KT {100 * v['theta_rms_rel_err']['classical']:.1f} %, "
                                      f"SSKT {100 * v['theta_rms_rel_err']['sskt']:.1f} %)"),
                            measured=100 * beat, error=100 * beat_se, unit="%", error_kind=ERR_SEEDS, test=">", threshold=0.0))
        tk, tk_se = derive(_rms_fn(dem_s, th_s, "sskt"), dem_s["_sample"])
        te, te_se = derive(_rms_fn(dem_s, th_s, "sskt", "Te"), dem_s["_sample"])
        # fig. 9b's claim has two parts; each gets its own row so the number shown is the one judged
        claims.append(claim("sskt-9b-Tk", f"SSKT 'correctly predicts' T_k at t_c/t_f = {v['kappa0']:.2f} (fig. 9b)",
                            "SSKT correct; B&J fails; extended B&J closer",
                            quantity=f"SSKT's RMS relative error of T_k(τ) against the DEM (k = {soft} N/m)",
                            measured=100 * tk, error=100 * tk_se, unit="%", error_kind=ERR_SEEDS, test="<", threshold=5.0))
        claims.append(claim("sskt-9b-Te", f"SSKT 'correctly predicts' T_e at t_c/t_f = {v['kappa0']:.2f} (fig. 9b)",
                            "SSKT correct (squares: T_e)",
                            quantity=(f"SSKT's RMS relative error of T_e(τ) against the DEM (k = {soft} N/m; sskt-corrected: "
                                      f"{100 * v['Te_rms_rel_err']['sskt-corrected']:.1f} %)"),
                            measured=100 * te, error=100 * te_se, unit="%", error_kind=ERR_SEEDS, test="<", threshold=15.0))
        order = v["theta_rms_rel_err"]
        bj, bj_se = derive(_rms_fn(dem_s, th_s, "berzi-jenkins"), dem_s["_sample"])
        claims.append(claim("bj-fails-cooling", f"Berzi & Jenkins does not agree with the DEM in cooling at t_c/t_f = {v['kappa0']:.2f} (fig. 9b)",
                            "'its prediction does not agree with the DEM simulations results'",
                            quantity=f"Berzi & Jenkins' RMS relative error of T_k(τ) against the DEM (k = {soft} N/m)",
                            measured=100 * bj, error=100 * bj_se, unit="%", error_kind=ERR_SEEDS, test=">", threshold=5.0))
        f_bj, f_ext, f_sk = (_rms_fn(dem_s, th_s, n) for n in ("berzi-jenkins", "berzi-jenkins-extended", "sskt"))
        gap, gap_se = derive(lambda m: min(f_bj(m) - f_ext(m), f_ext(m) - f_sk(m)), dem_s["_sample"])
        claims.append(claim("bj-order", "B&J worse than extended B&J, which is worse than SSKT (fig. 9b)",
                            "B&J > extended B&J > SSKT in error",
                            quantity=(f"smaller of (B&J − extended B&J) and (extended B&J − SSKT) in RMS relative error of T_k(τ) "
                                      f"(B&J {100 * order['berzi-jenkins']:.1f} %, extended {100 * order['berzi-jenkins-extended']:.1f} %, "
                                      f"SSKT {100 * order['sskt']:.1f} %; k = {soft} N/m)"),
                            measured=100 * gap, error=100 * gap_se, unit="%", error_kind=ERR_SEEDS, test=">", threshold=0.0))
    return {"title": "Homogeneous cooling: SSKT and the other models vs DEM (fig. 9)", "choices": _choices(ctx, d),
            "metrics": {"by_k": errs, "table": table, "vs_corrected": _vs_corrected(fits)}, "claims": claims,
            "figures": [png], "missing": missing}


def _vs_corrected(fits: dict) -> list[dict]:
    """fig9: the paper's SSKT against sskt-corrected in T_k(τ) and T_e(τ) at each k, errors over seeds."""
    out = []
    for k, (dem, th) in fits.items():
        for key, label in (("theta", "T_k(τ)"), ("Te", "T_e(τ)")):
            fs, fc = _rms_fn(dem, th, "sskt", key), _rms_fn(dem, th, "sskt-corrected", key)
            sk, sk_se = derive(fs, dem["_sample"])
            co, co_se = derive(fc, dem["_sample"])
            diff, diff_se = derive(lambda m: fs(m) - fc(m), dem["_sample"])
            out.append({"where": f"fig9 cooling, k = {k} N/m (t_c/t_f0 = {dem['kappa0']:.2f})", "quantity": label,
                        "sskt": sk, "sskt_se": sk_se, "corrected": co, "corrected_se": co_se, "diff": diff, "diff_se": diff_se})
    return out


def _pct(x, signed=False) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{100 * x:+.1f}%" if signed else f"{100 * x:.1f}%"


def fig9_table(result: dict) -> str:
    """The model-vs-DEM error table of fig9, as text (what ``sskt reproduce fig9`` prints)."""
    rows = result.get("metrics", {}).get("table", [])
    if not rows:
        return "fig9: no DEM/theory comparison (" + "; ".join(result.get("missing", [])) + ")"
    lines = ["Homogeneous cooling, phi = 0.2, e = 0.99, T_k0 = 2e-2 m^2/s^2: each model against the DEM",
             "(T_k rms / T_e rms: RMS relative error over the DEM samples; T_k end: model/DEM - 1 at the last sample;",
             " DEM +-: mean relative standard error of the DEM T_k over seeds)",
             f"{'k [N/m]':>8} {'t_c/t_f0':>8}  {'model':<24}{'T_k rms':>9}{'T_k end':>9}{'T_e rms':>9}{'DEM +-':>9}"]
    last = None
    for r in rows:
        if last is not None and r["k"] != last:
            lines.append("")
        last = r["k"]
        lines.append(f"{r['k']:>8g} {r['kappa0']:>8.3f}  {r['model']:<24}{_pct(r['theta_rms']):>9}"
                     f"{_pct(r['theta_end'], True):>9}{_pct(r.get('Te_rms')):>9}{_pct(r.get('dem_se')):>9}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------ h-exact
HEXACT_PHI, HEXACT_T0, HEXACT_D = 0.3, 1e-2, 1e-3


def _hexact_grid(ctx: Context):
    """h-exact's N, seeds, e and t_c/t_f targets."""
    return (ctx.pick(tiny=250, quick=600, full=3000), ctx.pick(tiny=(1,), quick=(1, 2), full=(1, 2, 3)),
            ctx.pick(tiny=(0.7,), quick=(0.7, 0.9), full=(0.7, 0.8, 0.9)),
            ctx.pick(tiny=(0.1,), quick=(0.05, 0.2), full=(0.05, 0.1, 0.2, 0.3)))


def _hexact_case(e: float, kappa: float, n: int, seed: int) -> tuple[dict, str, Material, float]:
    """One h-exact run: a gas cooling until T_k ≈ 0.3 T_k0 (Haff: tau ≈ 1.65); (case, tag, material, duration)."""
    phi, T0, d = HEXACT_PHI, HEXACT_T0, HEXACT_D
    k = stiffness_for(kappa, phi, T0, e=e)
    mat = Material(d=d, rho=RHO, k=k, e=e)
    dur = 1.65 / haff_rate(mat, phi, T0, g0=model("classical", mat).g0(phi))
    case = {"material": {"d": d, "rho": RHO, "k": k, "e": e, "mu": 0.0},
            "system": {"n_particles": n, "phi": phi, "seed": seed}, "initial": {"T_k": T0},
            "run": {"dt_per_contact": 50.0, "duration": dur, "sample_every": dur / 100}, "flow": {"kind": "periodic"}}
    return case, f"hexact_e{e:g}_tctf{kappa:g}_seed{seed}", mat, dur


def _hexact_runs(ctx: Context) -> list[tuple[dict, str]]:
    n, seeds, es, kappas = _hexact_grid(ctx)
    return [_hexact_case(e, kappa, n, s)[:2] for e in es for kappa in kappas for s in seeds]


@recipe("h-exact", "T_e/T_k vs t_c/t_f at e = 0.7 and 0.9: printed H or H_exact? (beyond the paper)", runs=_hexact_runs)
def h_exact(ctx: Context) -> dict:
    n, seeds, es, kappas = _hexact_grid(ctx)
    phi, T0, d = HEXACT_PHI, HEXACT_T0, HEXACT_D
    pts = []
    for e in es:
        for kappa in kappas:
            R, Rc, K = [], [], []  # per seed: the ratio, the corrected model's, the mean t_c/t_f
            for s in seeds:
                case, tag, mat, dur = _hexact_case(e, kappa, n, s)
                kt = model("classical", mat)
                corr = model("sskt-corrected", mat)
                f0 = kt.collision_frequency_kt(phi, T0)
                ser = ctx.dem(case, tag)  # averaged from 5 t_c on
                sel = ser["t"] >= 5 * mat.contact_time
                Tk, Te = ser["T_k"][sel], ser["T_e"][sel]
                kap = kt.tc_over_tf(phi, Tk)
                R.append(block_mean(Te / Tk / kap, 4)[0])
                Rc.append(float(np.mean(corr.elastic_temperature(phi, Tk) / Tk / kap)))
                K.append(float(np.mean(kap)))
            mR, seR = seed_mean([[r] for r in R])
            pts.append({"e": e, "kappa_target": kappa, "kappa_mean": float(np.mean(K)), "R": float(mR[0]),
                        "R_se": float(seR[0]), "H_paper": mat.H, "H_exact": mat.H_exact,
                        "_sample": Sample.from_seeds([{"R": r} for r in R]),
                        "R_corrected_model": float(np.mean(Rc)), "n_collisions_per_particle_f0": f0 * dur})
    fig, ax = figure()
    for i, e in enumerate(es):
        q = [p for p in pts if p["e"] == e]
        ax[0, 0].errorbar([p["kappa_mean"] for p in q], [p["R"] for p in q], yerr=[p["R_se"] for p in q], fmt="o",
                          color=f"C{i}", label=f"DEM e = {e:g}")
        ax[0, 0].axhline(q[0]["H_paper"], color=f"C{i}", ls="--", lw=1)
        ax[0, 0].axhline(q[0]["H_exact"], color=f"C{i}", ls=":", lw=1)
        ax[0, 0].plot([p["kappa_mean"] for p in q], [p["R_corrected_model"] for p in q], "x-", color=f"C{i}", lw=0.8)
    ax[0, 0].set(xlabel="t_c/t_f (mean over the window)", ylabel="(T_e/T_k) / (t_c/t_f)",
                 title="h-exact: φ = 0.3 cooling (-- printed H, : H_exact, x corrected)")
    ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "h-exact.png")
    write_csv(ctx.out / "h-exact.csv", {k: [p[k] for p in pts] for k in pts[0] if not k.startswith("_")},
              {"phi": phi, "d [m]": d, "rho [kg/m^3]": RHO, "T_k0 [m^2/s^2]": T0, "N": n, "seeds": list(seeds),
               "window": "t >= 5 t_c until T_k ~ 0.3 T_k0"})
    claims = []
    for e in es:
        p = min((p for p in pts if p["e"] == e), key=lambda p: p["kappa_target"])
        dev, dev_se = derive(lambda m: m["R"] / p["H_paper"] - 1, p["_sample"])
        claims.append(claim(f"h-e{e:g}", f"printed H (Eq. 3.9) holds at e = {e:g}: (T_e/T_k)/(t_c/t_f) = {p['H_paper']:.4f}",
                            f"'the relation ... is still valid at e < 1' (printed H = {p['H_paper']:.4f}; H_exact = {p['H_exact']:.4f})",
                            quantity=(f"DEM (T_e/T_k)/(t_c/t_f) over the printed H − 1 at t_c/t_f ≈ {p['kappa_mean']:.3f} "
                                      f"(DEM {p['R']:.4f} ± {p['R_se']:.2g})"),
                            measured=100 * dev, error=100 * dev_se, unit="%", error_kind=ERR_SEEDS, test="|x|<", threshold=5.0))
        # closer to H_exact than to H ⇔ past their midpoint on H_exact's side: a smooth function of the DEM value
        # (|DEM − H| − |DEM − H_exact| is constant once the DEM is beyond both, and its error then 0)
        mid, side = 0.5 * (p["H_paper"] + p["H_exact"]), math.copysign(1.0, p["H_paper"] - p["H_exact"])
        closer, closer_se = derive(lambda m: side * (mid - m["R"]), p["_sample"])
        claims.append(claim(f"h-exact-e{e:g}", f"H_exact = (1−e²)/(2|ln e|) describes the DEM better than the printed H at e = {e:g}",
                            "beyond the paper (conventions §2)",
                            quantity=(f"how far the DEM (T_e/T_k)/(t_c/t_f) at t_c/t_f ≈ {p['kappa_mean']:.3f} lies past the "
                                      f"midpoint (H + H_exact)/2 = {mid:.4f}, toward H_exact (positive: closer to H_exact)"),
                            measured=closer, error=closer_se, error_kind=ERR_SEEDS, test=">", threshold=0.0))
    vs = []
    for e in es:
        q = [p for p in pts if p["e"] == e]
        fs = lambda *m, q=q: rms([p["H_paper"] / x["R"] - 1 for p, x in zip(q, m)])  # noqa: E731
        fc = lambda *m, q=q: rms([p["R_corrected_model"] / x["R"] - 1 for p, x in zip(q, m)])  # noqa: E731
        samples = [p["_sample"] for p in q]
        (sk, sk_se), (co, co_se) = derive(fs, *samples), derive(fc, *samples)
        diff, diff_se = derive(lambda *m: fs(*m) - fc(*m), *samples)
        vs.append({"where": f"h-exact cooling, e = {e:g}", "quantity": "(T_e/T_k)/(t_c/t_f)", "sskt": sk, "sskt_se": sk_se,
                   "corrected": co, "corrected_se": co_se, "diff": diff, "diff_se": diff_se})
    pts = [{k: v for k, v in p.items() if not k.startswith("_")} for p in pts]
    return {"title": "Printed H vs H_exact at e < 1", "metrics": {"points": pts, "vs_corrected": vs}, "claims": claims, "figures": [png],
            "choices": {"particles": f"d = {d:g} m, rho = {RHO:g} kg/m^3, T_k0 = {T0:g} m^2/s^2, phi = {phi}; k from the target t_c/t_f",
                        "run": f"N = {n}, seeds {list(seeds)}, cooling until T_k ≈ 0.3 T_k0, window from 5 t_c",
                        "errors": "standard error over seeds"}}
