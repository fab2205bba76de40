"""Every registered kinetic-theory model evaluated at the measured state, against the measured values.

The DEM is the judge: each model of :data:`sskt.theory.models.MODELS` is evaluated at the measured solid
fraction φ, the window-mean kinetic temperature T_k and the shear rate γ̇ (nothing is fitted), and
each prediction is set beside the window mean ± standard error of the same quantity. The model's
own uncertainty is that of T_k propagated (the model evaluated at T_k ± its standard error). Rows
read as in the reproduction report: value = model/DEM − 1 in %, verdict "holds" when its magnitude
is at most the tolerance, "not measured" when the trajectory cannot give the quantity.
"""

from __future__ import annotations

import math

import numpy as np

from .._atomic import write_atomic
from ..theory.models import MODELS, model
from ..reproduce.core import FAILS, HOLDS, UNTESTED, pm, write_csv

#: measured column -> (label, unit, model method, needs the shear rate)
QUANTITIES = {
    "T_e": ("elastic temperature T_e", "m^2/s^2", "elastic_temperature", False),
    "T_g": ("granular temperature T_g = T_k + T_e/3", "m^2/s^2", "total_temperature", False),
    "p_kin": ("kinetic pressure p_kin", "Pa", "kinetic_pressure", False),
    "p_col": ("collisional pressure p_col", "Pa", "collisional_pressure", False),
    "p": ("pressure p", "Pa", "pressure", False),
    "tau_xy": ("shear stress tau", "Pa", "shear_stress", True),
    "collision_rate": ("collision frequency f", "1/s", "collision_frequency", False),
    "binary_fraction": ("binary fraction exp(-2 t_c/t_f)", "-", "binary_fraction", False),
}


def _predict(m, method: str, phi: float, T_k: float, shear_rate: float, needs_rate: bool) -> float:
    fn = getattr(m, method)
    return float(fn(phi, T_k, shear_rate) if needs_rate else fn(phi, T_k))


def compare_models(material, phi: float, T_k: float, T_k_se: float, mean: dict, stderr: dict, shear_rate: float,
                   tolerance: float = 0.10) -> list[dict]:
    """Rows (model × quantity) of the comparison (module docstring).

    material : :class:`sskt.Material`; φ [-], T_k ± T_k_se [m^2/s^2] the measured state; ``mean``/
    ``stderr`` the window statistics by column; γ̇ [1/s]; ``tolerance`` the relative tolerance.
    """
    rows = []
    for name, info in MODELS.items():
        m = model(name, material)
        for col, (label, unit, method, needs_rate) in QUANTITIES.items():
            if needs_rate and shear_rate == 0:
                continue
            try:
                pred = _predict(m, method, phi, T_k, shear_rate, needs_rate)
                lo = _predict(m, method, phi, max(T_k - T_k_se, 0.0), shear_rate, needs_rate) if T_k_se > 0 else pred
                hi = _predict(m, method, phi, T_k + T_k_se, shear_rate, needs_rate) if T_k_se > 0 else pred
                pred_se = 0.5 * abs(hi - lo)
            except ValueError as exc:  # the state is outside the model's range (e.g. φ beyond its g0)
                pred, pred_se = math.nan, math.nan
                note = f"model not defined here: {exc}"
            else:
                note = ""
            dem = mean.get(col)
            se = stderr.get(col)
            dem = float(dem) if dem is not None and math.isfinite(dem) else math.nan
            se = float(se) if se is not None and math.isfinite(se) else math.nan
            if not math.isfinite(dem):
                verdict, rel, nse = UNTESTED, math.nan, math.nan
                note = note or "the trajectory cannot give this quantity"
            elif not math.isfinite(pred):
                verdict, rel, nse = UNTESTED, math.nan, math.nan
            elif dem == 0.0:
                rel = math.nan
                nse = (pred - dem) / se if se > 0 else math.nan
                verdict = HOLDS if pred == 0.0 else FAILS
                note = note or "measured value is 0: relative error undefined, not in comparison.png"
            else:
                rel = pred / dem - 1.0
                comb = math.hypot(se if math.isfinite(se) else 0.0, pred_se)
                nse = (pred - dem) / comb if comb > 0 else math.nan
                verdict = HOLDS if abs(rel) <= tolerance else FAILS
            rows.append({"model": name, "description": info.description, "quantity": col, "label": label,
                         "unit": unit, "dem": dem, "dem_stderr": se, "model_value": pred, "model_stderr": pred_se,
                         "rel_err_percent": 100.0 * rel, "n_stderr": nse, "verdict": verdict,
                         "criterion": f"model within {100 * tolerance:g} % of DEM (value: model/DEM − 1 in %)",
                         "note": note})
    return rows


def comparison_text(rows: list[dict]) -> str:
    """The table for the terminal and comparison.md (markdown)."""
    lines = ["| model | quantity | DEM | model | model/DEM − 1 (%) | (model − DEM)/SE | verdict |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        rel = "n/a" if not math.isfinite(r["rel_err_percent"]) else f"{r['rel_err_percent']:+.1f}"
        ns = "n/a" if not math.isfinite(r["n_stderr"]) else f"{r['n_stderr']:+.1f}"
        lines.append(f"| {r['model']} | {r['quantity']} [{r['unit']}] | {pm(r['dem'], r['dem_stderr'])} | "
                     f"{pm(r['model_value'], r['model_stderr'])} | {rel} | {ns} | **{r['verdict']}** |")
    return "\n".join(lines)


def write_comparison(out, rows: list[dict], header: dict) -> list[str]:
    """comparison.csv (with the state as header lines), comparison.md and comparison.png; returns the names."""
    from ..reproduce.core import figure, save_figure

    names = list(rows[0]) if rows else ["model", "quantity"]
    write_csv(out / "comparison.csv", {k: [r[k] for r in rows] for k in names}, header=header)
    md = ["# Kinetic-theory models at the measured state", "",
          "The DEM is the judge: every model is evaluated at the measured φ, T_k and shear rate; nothing is tuned",
          "toward the theory. DEM values are window means ± standard errors (block averages); a model's error is that",
          "of T_k propagated.", "", *(f"- {k}: {v}" for k, v in header.items()), "", comparison_text(rows), ""]
    write_atomic(out / "comparison.md", "\n".join(md))
    # model/DEM is plotted: a quantity measured as 0 has no ratio (its rows' notes say so)
    plotted = [r for r in rows if math.isfinite(r["dem"]) and r["dem"] != 0.0 and math.isfinite(r["model_value"])]
    quantities = [q for q in QUANTITIES if any(r["quantity"] == q for r in plotted)]
    if not quantities:
        return ["comparison.csv", "comparison.md"]
    fig, ax = figure(1, 1, size=(max(5.2, 1.1 * len(quantities) + 2), 4.0))
    a = ax[0, 0]
    models = list(dict.fromkeys(r["model"] for r in rows))
    width = 0.8 / max(len(models), 1)
    for k, name in enumerate(models):
        ys, es, xs = [], [], []
        for j, q in enumerate(quantities):
            r = next((r for r in plotted if r["model"] == name and r["quantity"] == q), None)
            if r is None:
                continue
            ys.append(r["model_value"] / r["dem"])
            comb = math.hypot(r["model_stderr"], r["model_value"] * (r["dem_stderr"] / r["dem"]
                                                                     if math.isfinite(r["dem_stderr"]) else 0.0))
            es.append(comb / r["dem"])
            xs.append(j + (k - 0.5 * (len(models) - 1)) * width)
        a.errorbar(xs, ys, yerr=np.abs(es), fmt="o", label=name, capsize=2)
    a.axhline(1.0, color="k", lw=0.8)
    a.set_xticks(range(len(quantities)), quantities, rotation=30)
    a.set_ylabel("model / DEM")
    a.set_title("models at the measured state (1 = DEM)")
    a.legend(fontsize=7)
    save_figure(fig, out / "comparison.png")
    return ["comparison.csv", "comparison.md", "comparison.png"]
