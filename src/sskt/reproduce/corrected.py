"""``corrected`` (beyond the paper): every model's error against the DEM, in one table.

Wherever the paper compares SSKT with DEM (figs. 2b, 4, 5, 9, plus ``h-exact``), the recipes already
evaluate "sskt-corrected" (H_exact, T_e from the reduced f) beside the paper's models; this recipe
gathers their RMS relative errors so a user sees which closure to trust where. It reads the other
recipes' result.json (the runner runs them first where missing: ``needs``), and runs no DEM of its own.
"""

from __future__ import annotations

import json
import math

import numpy as np

from .core import ERR_COUNT, FAILS, HOLDS, UNDECIDED, Context, claim, figure, recipe, rms_rel_err, save_figure, write_csv

MODELS = ("classical", "berzi-jenkins", "berzi-jenkins-extended", "sskt", "sskt-corrected")
SOURCES = ("fig2b", "fig4", "fig5", "fig9", "h-exact")


def _load(ctx: Context, rid: str) -> dict | None:
    """The result of recipe ``rid`` at this size (the runner has run it first if it was missing), or None."""
    path = ctx.out.parent / rid / "result.json"
    try:
        res = json.loads(path.read_text()) if path.exists() else None
    except (OSError, ValueError):
        return None
    return res if isinstance(res, dict) and res.get("size") == ctx.size else None  # never another size's result


@recipe("corrected", "Every model's error against the DEM (figs 2b, 4, 5, 9, h-exact), with sskt-corrected",
        needs=SOURCES)
def corrected(ctx: Context) -> dict:
    rows = []  # (where, quantity, {model: err})

    def add(where, qty, errs):
        rows.append({"where": where, "quantity": qty, **{m: errs.get(m) for m in MODELS}})

    res = {rid: _load(ctx, rid) for rid in SOURCES}
    missing = [f"{rid}: {', '.join(r.get('missing', [])) if r else 'no result'}" for rid, r in res.items()
               if not r or r.get("status") == "error"]
    if (r := res["fig2b"]) and "model_rms_rel_err_Te_Tk" in r.get("metrics", {}):
        add("fig2b gases, e = 1", "T_e/T_k", r["metrics"]["model_rms_rel_err_Te_Tk"])
    if (r := res["fig4"]) and "model_rms_rel_err_f_fKT" in r.get("metrics", {}):
        add("fig4 gases, phi >= 0.3", "f/f_KT", r["metrics"]["model_rms_rel_err_f_fKT"])
    if (r := res["fig5"]) and "model_rms_rel_err" in r.get("metrics", {}):
        for q in ("f", "p_col"):
            add("fig5 gases, phi = 0.3", q, r["metrics"]["model_rms_rel_err"][q])
    if (r := res["fig9"]) and r.get("metrics", {}).get("by_k"):
        for k, v in r["metrics"]["by_k"].items():
            add(f"fig9 cooling, k = {k} N/m (t_c/t_f0 = {v['kappa0']:.2f})", "T_k(τ)",
                {m: v["theta_rms_rel_err"].get(m) for m in MODELS})
            add(f"fig9 cooling, k = {k} N/m", "T_e(τ)", {m: v["Te_rms_rel_err"].get(m) for m in MODELS})
    if (r := res["h-exact"]) and r.get("metrics", {}).get("points"):
        pts = r["metrics"]["points"]
        for e in sorted({p["e"] for p in pts}):
            q = [p for p in pts if p["e"] == e]
            dem = np.array([p["R"] for p in q])
            add(f"h-exact cooling, e = {e:g}", "(T_e/T_k)/(t_c/t_f)",
                {"sskt": rms_rel_err([p["H_paper"] for p in q], dem),
                 "berzi-jenkins-extended": rms_rel_err([p["H_paper"] for p in q], dem),
                 "sskt-corrected": rms_rel_err([p["R_corrected_model"] for p in q], dem)})
    cols = {"where": [r["where"] for r in rows], "quantity": [r["quantity"] for r in rows]}
    for m in MODELS:
        cols[m] = [r[m] if r[m] is not None else math.nan for r in rows]
    write_csv(ctx.out / "corrected.csv", cols, {"value": "RMS relative error of the model against the DEM"})
    fig, ax = figure(size=(9, 4.5))
    if rows:
        x = np.arange(len(rows))
        w = 0.8 / len(MODELS)
        for i, m in enumerate(MODELS):
            ax[0, 0].bar(x + i * w, [100 * (r[m] if r[m] is not None else np.nan) for r in rows], w, label=m)
        ax[0, 0].set_xticks(x + 0.4, [f"{r['where'][:22]}\n{r['quantity']}" for r in rows], fontsize=6, rotation=30, ha="right")
        ax[0, 0].set(ylabel="RMS relative error vs DEM [%]", yscale="log", title="corrected: which closure to trust where")
        ax[0, 0].legend(fontsize=7)
    png = save_figure(fig, ctx.out / "corrected.png")
    vs = [c for rid in SOURCES if res.get(rid) for c in res[rid].get("metrics", {}).get("vs_corrected", [])]
    write_csv(ctx.out / "corrected_vs_sskt.csv", {k: [c.get(k) for c in vs] for k in (
        "where", "quantity", "sskt", "sskt_se", "corrected", "corrected_se", "diff", "diff_se")},
        {"value": "RMS relative error against the DEM; diff = SSKT's − sskt-corrected's (positive: corrected closer)",
         "errors": "jackknife standard errors (time blocks of each run, or seeds)"})
    better = sum(1 for c in vs if c["diff"] is not None and c["diff_se"] is not None and c["diff"] > 2 * c["diff_se"])
    worse = sum(1 for c in vs if c["diff"] is not None and c["diff_se"] is not None and c["diff"] < -2 * c["diff_se"])
    n = len(vs)
    verdict = HOLDS if better > n / 2 else FAILS if worse >= n / 2 else UNDECIDED
    claims = [claim("corrected-better", "sskt-corrected (H_exact, T_e from reduced f) beats the paper's SSKT against our DEM",
                    "beyond the paper", quantity=(f"comparisons (of {n}) where sskt-corrected's RMS error is smaller by more than "
                                                  f"2 SE of the difference ({worse} where it is larger by more than 2 SE)"),
                    measured=better if n else None, error=None, error_kind=ERR_COUNT, test=">", threshold=n / 2,
                    verdict=verdict, criterion=f"holds if more than half of the {n} comparisons are resolved in its favour; "
                                               "does not hold if half or more are resolved against it")]
    return {"title": "Which closure to trust where", "metrics": {"rows": rows}, "claims": claims, "figures": [png],
            "missing": missing, "choices": {"errors": "RMS relative error over each recipe's DEM points; the verdict counts "
                                                      "the comparisons resolved at 2 standard errors"}}


def corrected_table(result: dict) -> str:
    rows = result.get("metrics", {}).get("rows", [])
    head = f"{'where':<44}{'quantity':<22}" + "".join(f"{m[:14]:>15}" for m in MODELS)
    lines = ["RMS relative error of each model against the DEM [%]", head]
    for r in rows:
        lines.append(f"{r['where'][:43]:<44}{r['quantity']:<22}" + "".join(
            f"{(100 * r[m]):>14.1f}%" if r[m] is not None else f"{'-':>15}" for m in MODELS))
    return "\n".join(lines)
