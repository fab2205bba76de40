"""The validation report: ``report.html``, ``report.md`` and ``report.json`` from the recipes' results.

Both documents are rendered from the Jinja2 templates in ``sskt/reproduce/templates/`` with one
context (:func:`report_context`): the provenance block of the run, the verdict counts, one row per
claim of the paper (statement, the quantity that judges it, measured value ± error, the error used,
threshold, verdict), the dense-shear claims under each g0 side by side, and every recipe's figures,
choices and DEM backend. ``report.json`` holds the same context as data.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from pathlib import Path

import jinja2

from .. import provenance
from .._atomic import write_atomic
from .core import RECIPES, VERDICTS, fnum, pm, write_json
from .stats import ERROR_KINDS

#: CSS class of each verdict in the HTML report
VERDICT_CLASS = {"holds": "holds", "does not hold": "fails", "undecided": "undecided", "not measured": "untested"}


def claims_rows(results: dict) -> list[dict]:
    """Every claim of every recipe, with its recipe id."""
    rows = []
    for rid, res in results.items():
        for c in res.get("claims", []):
            rows.append({"recipe": rid, **c})
    return rows


def measured_text(row: dict) -> str:
    """'value ± error unit' of a claim row ('n/a' when not measured)."""
    if row.get("measured") is None:
        return "n/a"
    text = pm(row["measured"], row.get("error"))
    return f"{text} {row['unit']}" if row.get("unit") else text


def claims_text(results: dict) -> str:
    """Plain-text claims table for the terminal."""
    rows = claims_rows(results)
    lines = [f"{'recipe':<10}{'verdict':<15}{'measured':>22}  {'criterion':<28}  claim"]
    for r in rows:
        lines.append(f"{r['recipe']:<10}{r['verdict']:<15}{measured_text(r):>22}  {r.get('criterion', ''):<28}  {r['statement']}")
    return "\n".join(lines)


def _load_results(out: Path) -> dict:
    res = {}
    for rid in RECIPES:
        p = out / rid / "result.json"
        if p.exists():
            res[rid] = json.loads(p.read_text())
    return res


def _backends(res: dict) -> list[str]:
    """'builtin (sskt 0.1.0)'-style names of the DEM backends a recipe's runs used."""
    seen = []
    for run in res.get("dem_runs", []):
        b = run.get("backend", "?")
        name = f"built-in engine (sskt {run.get('sskt', '?')})" if b == "builtin" else b
        if name not in seen:
            seen.append(name)
    return seen


def _g0_labels() -> dict[str, str]:
    from .shear import G0_CHOICES

    return {k: v[2] for k, v in G0_CHOICES.items()}


def report_context(out, results: dict, *, size: str = "quick", wall_s: float | None = None) -> dict:
    """Everything the report templates show, as plain data."""
    out = Path(out)
    rows = claims_rows(results)
    for r in rows:
        r["measured_text"] = measured_text(r)
        r["verdict_class"] = VERDICT_CLASS.get(r["verdict"], "untested")
    counts = {v: sum(1 for r in rows if r["verdict"] == v) for v in VERDICTS}
    labels = _g0_labels()
    g0_names = []
    for r in rows:
        for g in r.get("by_g0", {}):
            if g not in g0_names:
                g0_names.append(g)
    g0_rows = []
    for r in rows:
        if "by_g0" not in r:
            continue
        cells = []
        for g in g0_names:
            c = r["by_g0"].get(g)
            if c is None:
                cells.append({"text": "—", "verdict": "not measured", "verdict_class": "untested"})
            else:
                cells.append({"text": measured_text({**r, **c}), "verdict": c["verdict"],
                              "verdict_class": VERDICT_CLASS.get(c["verdict"], "untested")})
        g0_rows.append({**r, "cells": cells})
    recipes = []
    for rid, res in results.items():
        recipes.append({
            "id": rid, "title": res.get("title", ""), "status": res.get("status", "?"),
            "runtime_s": float(res.get("runtime_s") or 0.0), "n_dem_runs": len(res.get("dem_runs", [])),
            "dem_seconds": float(res.get("dem_seconds") or 0.0), "backends": _backends(res),
            "choices": {k: str(v) for k, v in (res.get("choices") or {}).items()},
            "missing": list(res.get("missing", [])), "figures": [f"{rid}/{f}" for f in res.get("figures", [])],
            "command": res.get("command", ""), "commit": (res.get(provenance.KEY) or {}).get("git", {}).get("commit"),
        })
    backends = sorted({b for rec in recipes for b in rec["backends"]})
    block = provenance.provenance(backend="builtin", extra_versions={"jinja2": provenance.package_version("jinja2")})
    total_rt = sum(rec["runtime_s"] for rec in recipes)
    runs = {run.get("key", run.get("tag")): run for res in results.values() for run in res.get("dem_runs", [])}
    dem_s = sum(float(run.get("wall_s") or 0.0) for run in runs.values())  # each run once, cached or not
    return {
        "title": f"sskt reproduction of Duan & Feng — validation report ({size})",
        "size": size, "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "provenance": block, "provenance_json": json.dumps(block, indent=2),
        "counts": counts, "n_claims": len(rows), "n_recipes": len(results), "rows": rows,
        "g0_names": [labels.get(g, g) for g in g0_names], "g0_rows": g0_rows,
        "recipes": recipes, "backends": backends, "total_runtime_s": total_rt, "dem_seconds": dem_s,
        "wall_s": wall_s, "undecided_se": 2, "n_dem_runs": len(runs),
        "error_kinds": {k: ERROR_KINDS.get(k, k) for k in dict.fromkeys(r["error_kind"] for r in rows)},
    }


def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.PackageLoader("sskt.reproduce", "templates"),
                             autoescape=jinja2.select_autoescape(["html.j2"]), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters["md"] = lambda x: str(x).replace("|", "\\|").replace("\n", " ")
    env.filters["num"] = lambda x, d=3: fnum(x, d)
    env.filters["secs"] = lambda x: "n/a" if x is None or not math.isfinite(x) else f"{x:.0f} s"
    return env


def render(template: str, context: dict) -> str:
    """Render ``templates/<template>`` with ``context``."""
    return _env().get_template(template).render(**context)


def write_report(out, results: dict | None = None, *, size: str = "quick", wall_s: float | None = None) -> tuple[Path, Path]:
    """Write ``out/report.html``, ``out/report.md`` and ``out/report.json`` from the recipes' results
    (read from ``out/<recipe>/result.json`` when not given); returns the paths of the HTML and markdown."""
    out = Path(out)
    results = results or _load_results(out)
    ctx = report_context(out, results, size=size, wall_s=wall_s)
    write_atomic(out / "report.html", render("report.html.j2", ctx))
    write_atomic(out / "report.md", render("report.md.j2", ctx))
    write_json(out / "report.json", {k: v for k, v in ctx.items() if k not in ("provenance_json",)})
    return out / "report.html", out / "report.md"
