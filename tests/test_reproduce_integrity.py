"""`sskt reproduce` trusts nothing it finds in OUT without checking it: a damaged DEM cache entry is
run again, a torn result.json is made again, a result of another size is never read as this one's,
and a recipe that fails is a non-zero exit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from _fake_dem import fake_engine as _fake_engine
from sskt.reproduce import run_recipe


def _counting():
    calls = []

    def engine(case, out=None, progress=False):
        calls.append(case)
        return _fake_engine(case)

    return engine, calls


def _damage_series(folder: Path) -> None:
    data = (folder / "series.npz").read_bytes()
    (folder / "series.npz").write_bytes(data[: len(data) // 2])


def _damage_meta(folder: Path) -> None:
    (folder / "meta.json").write_text('{"wall_s": 1.0, "n_par')


def _drop_column(folder: Path) -> None:
    with np.load(folder / "series.npz") as npz:
        data = {k: npz[k] for k in npz.files if k != "t"}
    np.savez(folder / "series.npz", **data)


@pytest.mark.parametrize("damage", [_damage_series, _damage_meta, _drop_column],
                         ids=["series.npz truncated", "meta.json torn", "series.npz without t"])
def test_a_damaged_cache_entry_is_run_again(tmp_path, damage):
    engine, calls = _counting()
    assert run_recipe("fig1", tmp_path, "tiny", engine=engine, log=lambda m: None)["status"] == "ok"
    n = len(calls)
    entries = sorted((tmp_path / "_dem").iterdir())
    damage(entries[0])
    logs = []
    res = run_recipe("fig1", tmp_path, "tiny", engine=engine, force=True, log=logs.append)
    assert res["status"] == "ok", res["missing"]
    assert len(calls) == n + 1  # that run alone made again, the others taken from the cache
    assert any(str(entries[0]) in line and "run again" in line for line in logs), logs
    with np.load(entries[0] / "series.npz") as npz:
        assert "t" in npz.files


def test_a_torn_result_json_is_made_again(tmp_path):
    engine, _ = _counting()
    run_recipe("fig1", tmp_path, "tiny", engine=engine, log=lambda m: None)
    path = tmp_path / "fig1" / "result.json"
    path.write_text(path.read_text()[:100])
    res = run_recipe("fig1", tmp_path, "tiny", engine=engine, log=lambda m: None)
    assert res["status"] == "ok"
    assert json.loads(path.read_text())["status"] == "ok"


def test_a_recipe_never_reads_the_result_of_another_size(tmp_path, monkeypatch):
    """corrected reads fig2b, fig4, ...: a --quick result there is not taken for a --tiny (or --full) one."""
    import sskt.reproduce.corrected as corrected
    from sskt.reproduce.core import RECIPES, Recipe

    made = []

    def fake_source(ctx):
        made.append((ctx.out.name, ctx.size))
        return {"metrics": {"model_rms_rel_err_Te_Tk": {m: 0.5 for m in corrected.MODELS}}, "claims": []}

    for rid in corrected.SOURCES:
        monkeypatch.setitem(RECIPES, rid, Recipe(rid, rid, fake_source))
        (tmp_path / rid).mkdir()
        (tmp_path / rid / "result.json").write_text(json.dumps(
            {"recipe": rid, "size": "quick", "status": "ok", "options": {}, "claims": [],
             "metrics": {"model_rms_rel_err_Te_Tk": {m: 0.1 for m in corrected.MODELS}}}))
    res = run_recipe("corrected", tmp_path, "tiny", log=lambda m: None)
    assert sorted(made) == sorted((rid, "tiny") for rid in corrected.SOURCES)  # each made again at this size
    assert res["size"] == "tiny"
    for rid in corrected.SOURCES:
        assert json.loads((tmp_path / rid / "result.json").read_text())["size"] == "tiny"


def test_cli_a_failing_recipe_exits_non_zero(tmp_path, capsys, monkeypatch):
    import sskt.reproduce.core as core
    from sskt.cli import main

    def failing(case, out=None, progress=False, threads=None):
        raise RuntimeError("the engine broke")

    monkeypatch.setattr(core, "dem_engine", lambda: failing)
    rc = main(["reproduce", "fig3", "--tiny", "--jobs", "1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "fig3" in err.splitlines()[-1] and "failed" in err.splitlines()[-1]


def test_cli_an_unknown_recipe_makes_no_folder(tmp_path, capsys):
    from sskt.cli import main

    rc = main(["reproduce", "fig99", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "fig99" in err and "fig1" in err
    assert not (tmp_path / "o").exists()


def test_cli_a_second_reproduction_into_a_busy_out_is_refused(tmp_path, capsys):
    from sskt.cli import main
    from sskt.dem.run.files import FolderLock

    out = tmp_path / "o"
    out.mkdir()
    lock = FolderLock(out)  # a reproduction running there
    try:
        rc = main(["reproduce", "fig1", "--tiny", "--out", str(out)])
        err = capsys.readouterr().err
    finally:
        lock.release()
    assert rc == 1, err
    assert len(err.strip().splitlines()) == 1 and "--out" in err and "another sskt reproduce" in err, err
    assert not (out / "fig1").exists()


def test_a_result_made_by_other_code_is_made_again(tmp_path, monkeypatch):
    import sskt.reproduce.runner as runner

    engine, calls = _counting()
    run_recipe("fig1", tmp_path, "tiny", engine=engine, log=lambda m: None)
    logs = []
    run_recipe("fig1", tmp_path, "tiny", engine=engine, log=logs.append)
    assert any("done already" in line for line in logs)  # same code: skipped
    n = len(calls)
    monkeypatch.setattr(runner, "code_version", lambda: "0123456789ab")  # sskt edited or upgraded
    logs.clear()
    res = run_recipe("fig1", tmp_path, "tiny", engine=engine, log=logs.append)
    assert not any("done already" in line for line in logs), logs
    assert res["code"] == "0123456789ab" and res["status"] == "ok"
    assert len(calls) == n  # the DEM runs of an unchanged engine still come from the cache


def test_cli_an_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    from sskt.cli import main

    monkeypatch.chdir(tmp_path)
    rc = main(["reproduce", "fig1", "--tiny", "--out", ""])
    err = capsys.readouterr().err
    assert rc == 2 and "--out ''" in err and "empty" in err, err
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder
