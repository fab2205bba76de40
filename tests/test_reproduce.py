"""`sskt reproduce`: every recipe runs (tiny size), writes its files, and robust claims hold.

The tiny size (hidden ``--tiny``) runs the real DEM engine with N ≈ 250 and short runs; the whole
set takes well under a minute. The framework plumbing is checked separately with a fake engine.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from _fake_dem import fake_engine as _fake_engine
from sskt.reproduce import RECIPE_IDS, RESULT_KEYS, recipe_ids, run_all, run_recipe
from sskt.reproduce.core import Context, block_mean, seed_mean


def _finite_numbers(x):
    """Every number in a nested structure is finite (None marks 'not measured' and is allowed)."""
    if isinstance(x, dict):
        return all(_finite_numbers(v) for v in x.values())
    if isinstance(x, list):
        return all(_finite_numbers(v) for v in x)
    if isinstance(x, float):
        return math.isfinite(x)
    return True


# ------------------------------------------------------------------------------------------ plumbing
def test_ids_are_the_contract():
    assert set(RECIPE_IDS) <= set(recipe_ids())
    assert recipe_ids()[-1] == "corrected"


def test_block_mean_and_seed_mean():
    rng = np.random.default_rng(0)
    x = rng.normal(2.0, 1.0, 8000)
    m, se = block_mean(x)
    assert abs(m - 2.0) < 4 * se and 0.2 / math.sqrt(8000) < se < 5 / math.sqrt(8000)
    mean, err = seed_mean([[1.0, 2.0], [3.0, 2.0]])
    assert list(mean) == [2.0, 2.0] and err[1] == 0.0 and err[0] == pytest.approx(1.0)


def test_fake_engine_plumbing_and_cache(tmp_path):
    calls = []

    def engine(case, out=None, progress=False):
        calls.append(case)
        return _fake_engine(case)

    res = run_recipe("fig1", tmp_path, "tiny", engine=engine, log=lambda m: None)
    assert res["status"] == "ok" and set(RESULT_KEYS) <= set(res)
    # N T_e/(N_col T_k) = 0.1 / 0.1 = 1 exactly for the fake series
    assert res["metrics"]["ratio_mean"] == pytest.approx(1.0)
    assert (tmp_path / "fig1" / "fig1.png").exists() and (tmp_path / "fig1" / "fig1.csv").exists()
    assert list((tmp_path / "fig1" / "cases").glob("*.toml"))
    n = len(calls)
    run_recipe("fig1", tmp_path, "tiny", engine=engine, force=True, log=lambda m: None)
    assert len(calls) == n  # DEM runs come from the cache


def test_cached_runs_are_not_reused_by_another_engine_version(tmp_path, monkeypatch):
    import sskt.reproduce.core as core

    calls = []

    def engine(case, out=None, progress=False):
        calls.append(case)
        return _fake_engine(case)

    assert len(core._engine_version()) == 12  # from the DEM package's source digest
    run_recipe("fig1", tmp_path, "tiny", engine=engine, log=lambda m: None)
    n = len(calls)
    assert n > 0
    monkeypatch.setattr(core, "_engine_version", lambda: "0123456789ab")  # an edited or upgraded engine
    run_recipe("fig1", tmp_path, "tiny", engine=engine, force=True, log=lambda m: None)
    assert len(calls) == 2 * n  # every run made again, none taken from the old cache


def test_a_failing_engine_is_an_error_not_a_result(tmp_path):
    def failing(case, out=None, progress=False):
        raise RuntimeError("disk full")

    res = run_recipe("fig3", tmp_path, "tiny", engine=failing, log=lambda m: None)
    assert res["status"] == "error" and "disk full" in res["missing"][0] and res["claims"] == []


def test_result_json_carries_provenance_and_case_hashes(tmp_path):
    from sskt import provenance

    res = run_recipe("fig1", tmp_path, "tiny", engine=_fake_engine, log=lambda m: None)
    data = json.loads((tmp_path / "fig1" / "result.json").read_text())
    block = data["provenance"]
    assert block["sskt"] == provenance.sskt_version() and block["backend"]["name"] == "builtin"
    assert {"numpy", "numba"} <= set(block["versions"])
    for run in res["dem_runs"]:
        assert len(run["case_hash"]) == 64
    # the hash is that of the resolved case the run was given
    from sskt.dem import load_case

    tag = res["dem_runs"][0]["tag"]
    assert provenance.case_hash(load_case(tmp_path / "fig1" / "cases" / f"{tag}.toml")) == res["dem_runs"][0]["case_hash"]


def test_every_claim_states_value_error_threshold_and_error_kind(tmp_path):
    from sskt.reproduce.stats import TESTS, VERDICTS

    res = run_recipe("fig2a", tmp_path, "tiny", engine=_fake_engine, log=lambda m: None)
    assert res["claims"]
    for c in res["claims"]:
        assert c["verdict"] in VERDICTS and c["test"] in TESTS and isinstance(c["threshold"], float)
        assert c["error_kind"] and c["quantity"] and c["criterion"].startswith("holds if")


def test_options_are_checked_and_rerun_on_change(tmp_path):
    with pytest.raises(ValueError, match="option g0 = 'ideal-gas' is not allowed"):
        run_recipe("fig1", tmp_path, "tiny", engine=_fake_engine, options={"g0": "ideal-gas"}, log=lambda m: None)
    with pytest.raises(ValueError, match="option 'phi_c' is unknown"):
        run_recipe("fig1", tmp_path, "tiny", engine=_fake_engine, options={"phi_c": 0.6}, log=lambda m: None)
    logs = []
    run_recipe("fig1", tmp_path, "tiny", engine=_fake_engine, log=logs.append)
    run_recipe("fig1", tmp_path, "tiny", engine=_fake_engine, options={"g0": "chialvo-sundaresan"}, log=logs.append)
    assert not any("done already" in m for m in logs)  # another option is another result


# ------------------------------------------------------------------------------------------ real engine
@pytest.fixture(scope="module")
def tiny_all(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    results = run_all(out, "tiny", log=lambda m: None)
    return out, results


def test_all_tiny_writes_everything(tiny_all):
    out, results = tiny_all
    assert set(RECIPE_IDS) <= set(results)
    for rid, res in results.items():
        assert res["status"] in ("ok", "partial"), (rid, res.get("missing"))
        data = json.loads((out / rid / "result.json").read_text())
        assert set(RESULT_KEYS) <= set(data), rid
        assert _finite_numbers(data["metrics"]), rid
        for f in data["figures"]:
            assert (out / rid / f).stat().st_size > 1000
        assert list((out / rid).glob("*.csv")), rid
        for c in data["claims"]:
            assert c["verdict"] in ("holds", "does not hold", "undecided", "not measured")
        assert data["provenance"]["backend"]["name"] == "builtin"
    text = (out / "report.md").read_text()
    assert "| fig9 |" in text and "![fig9](fig9/fig9.png)" in text
    assert (out / "report.html").read_text().count("<img") >= len(RECIPE_IDS)


def test_fig9_sskt_beats_classical(tiny_all):
    _, results = tiny_all
    by_k = results["fig9"]["metrics"]["by_k"]
    for v in by_k.values():
        err = v["theta_rms_rel_err"]
        assert err["sskt"] < err["classical"]


def test_fig8_haff_in_stiff_limit(tiny_all):
    _, results = tiny_all
    for v in results["fig8"]["metrics"]["low"].values():
        assert v["kappa0"] < 0.05
        assert abs(v["classical_end_rel_err"]) < 0.05


def test_fig1_eq317_near_one(tiny_all):
    _, results = tiny_all
    assert abs(results["fig1"]["metrics"]["ratio_mean"] - 1.0) < 0.1


def test_cli_fig9_prints_table(tiny_all, capsys):
    from sskt.cli import main

    out, _ = tiny_all
    assert main(["reproduce", "fig9", "--tiny", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "sskt-corrected" in text and "T_k rms" in text and "SSKT beats classical KT" in text


def test_report_shows_every_claim_with_its_numbers(tiny_all):
    out, results = tiny_all
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    report = json.loads((out / "report.json").read_text())
    assert report["provenance"]["sskt"] and report["provenance"]["backend"]["name"] == "builtin"
    assert 'id="provenance"' in html and "Provenance" in md
    rows = [c for r in results.values() for c in r["claims"]]
    assert len(report["rows"]) == len(rows)
    for c in rows:
        assert c["criterion"] in html.replace("&lt;", "<").replace("&gt;", ">")
        assert c["error_kind"] in md
    for text in (html, md):
        assert "LAMMPS" not in text and "fall back" not in text  # every run is on the built-in engine
        assert "built-in engine (sskt " in text
    counts = report["counts"]
    assert sum(counts.values()) == len(rows)
    assert f"{counts['undecided']} undecided" in md


def test_table2_central_statement_and_g0_side_by_side(tiny_all):
    out, results = tiny_all
    claims = {c["id"]: c for c in results["table2"]["claims"]}
    for cid in ("p-ratio-f", "tau-ratio-f"):
        c = claims[cid]
        assert c["measured"] is not None and c["error"] is not None and c["error"] > 0
        assert list(c["by_g0"]) == ["torquato", "chialvo-sundaresan"]
        assert c["by_g0"]["torquato"]["measured"] != c["by_g0"]["chialvo-sundaresan"]["measured"]
    assert "tau-p-k" in claims and "T-k" in claims
    md = (out / "report.md").read_text()
    assert "Dense-shear verdicts under each g0" in md
    assert "Torquato, φ_c = 0.64" in md and "Chialvo–Sundaresan, φ_c = 0.634" in md


def test_g0_option_puts_its_verdicts_first(tiny_all, capsys):
    from sskt.cli import main

    out, results = tiny_all
    assert main(["reproduce", "table2", "--tiny", "--g0", "chialvo-sundaresan", "--out", str(out / "cs")]) == 0
    data = json.loads((out / "cs" / "table2" / "result.json").read_text())
    c = {c["id"]: c for c in data["claims"]}["p-ratio-f"]
    assert list(c["by_g0"]) == ["chialvo-sundaresan", "torquato"]
    assert c["measured"] == c["by_g0"]["chialvo-sundaresan"]["measured"]
    base = {c["id"]: c for c in results["table2"]["claims"]}["p-ratio-f"]
    assert c["by_g0"]["torquato"]["measured"] == pytest.approx(base["measured"])
    assert data["options"] == {"g0": "chialvo-sundaresan"} and "--g0 chialvo-sundaresan" in data["command"]
    capsys.readouterr()
    assert main(["reproduce", "table2", "--tiny", "--g0", "hard-spheres", "--out", str(out / "cs")]) == 2
    assert "hard-spheres" in capsys.readouterr().err


def test_cli_list(capsys):
    from sskt.cli import main

    assert main(["reproduce", "--list"]) == 0
    text = capsys.readouterr().out
    for rid in RECIPE_IDS:
        assert rid in text


def test_unknown_recipe_is_an_error(capsys):
    from sskt.cli import main

    assert main(["reproduce", "fig99", "--tiny", "--out", "/tmp/unused"]) == 2
    assert "fig99" in capsys.readouterr().err


def _csv_columns(folder: Path) -> dict[str, np.ndarray]:
    """Every column of every CSV in a recipe's folder (the '# key = value' lines skipped, empty cells NaN)."""
    import csv

    cols = {}
    for path in sorted(folder.glob("*.csv")):
        rows = list(csv.reader(line for line in path.read_text().splitlines() if not line.startswith("#")))
        for j, name in enumerate(rows[0]):
            vals = [r[j] if j < len(r) else "" for r in rows[1:]]
            try:
                cols[f"{path.name}:{name}"] = np.array([float(x) if x else math.nan for x in vals])
            except ValueError:
                pass
    return cols


@pytest.mark.parametrize("rid", ["fig1", "fig2b", "fig3", "fig4", "fig5", "fig8", "fig9"])
def test_every_plotted_series_is_a_csv_column(tmp_path, monkeypatch, rid):
    from sskt.reproduce import cooling, gas

    figs = []
    module = cooling if rid in ("fig8", "fig9") else gas
    real = module.save_figure
    monkeypatch.setattr(module, "save_figure", lambda fig, path: (figs.append(fig), real(fig, path))[1])
    assert run_recipe(rid, tmp_path, "tiny", engine=_fake_engine, log=lambda m: None)["status"] == "ok"
    cols = _csv_columns(tmp_path / rid)
    for ax in figs[0].axes:
        for line in ax.lines:
            y = np.asarray(line.get_ydata(), dtype=float)
            if y.size < 2 or line.get_transform() != ax.transData:  # axhline: the value is a header line
                continue
            hits = [n for n, c in cols.items() if c.size >= y.size and np.allclose(c[: y.size], y, rtol=1e-6, equal_nan=True)
                    and np.all(np.isnan(c[y.size:]))]
            assert hits, f"{rid}: the series {line.get_label()!r} of {ax.get_title()!r} is in no CSV column"
