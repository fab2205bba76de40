"""``sskt dem sweep`` keeps what its folder holds: one sweep at a time in a folder, a finished run of
another case is not overwritten, and a case interrupted after a checkpoint resumes from it."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import tomli_w

from sskt._validate import ParameterError
from sskt.dem.run.files import FolderBusy, FolderLock
from sskt.dem.run.sweep import expand, load_sweep, run_sweep

BASE = {
    "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
    "system": {"n_particles": 100, "phi": 0.2, "seed": 1},
    "initial": {"T_k": 0.01},
    "run": {"duration": 2e-3},
}


def fake_runner(case_toml: str, folder: str, backend: str, np: int) -> dict:
    import tomllib

    data = tomllib.loads(case_toml)
    summary = {"mean": {"T_k": data["material"]["e"] * data["system"]["phi"]}, "run": {"backend": backend}}
    (Path(folder) / "case.resolved.toml").write_text(case_toml)
    (Path(folder) / "summary.json").write_text(json.dumps(summary))
    return summary


def _sweep(tmp_path, base=BASE, grid=None) -> Path:
    f = tmp_path / "sweep.toml"
    f.write_text(tomli_w.dumps({"sweep": {"folder": "sw"}, "base": base, "grid": grid or {"system.phi": [0.1, 0.2]}}))
    return f


def test_a_second_sweep_into_a_busy_folder_is_refused(tmp_path, capsys):
    from sskt.cli import main

    f = _sweep(tmp_path)
    (tmp_path / "sw").mkdir()
    lock = FolderLock(tmp_path / "sw")  # a sweep running there
    try:
        with pytest.raises(FolderBusy, match=r"\[sweep\] folder .* in use by another sweep"):
            run_sweep(load_sweep(f), runner=fake_runner)
        rc = main(["dem", "sweep", str(f)])
        err = capsys.readouterr().err
        assert rc == 1 and len(err.strip().splitlines()) == 1 and "another sweep" in err, err
        assert not (tmp_path / "sw" / "summary.csv").exists()  # nothing ran, no table written
    finally:
        lock.release()
    assert [r["status"] for r in run_sweep(load_sweep(f), runner=fake_runner)] == ["done", "done"]
    assert not (tmp_path / "sw" / ".sskt.lock").exists()  # released at the end


def test_the_finished_run_of_another_case_is_not_overwritten(tmp_path):
    run_sweep(load_sweep(_sweep(tmp_path)), runner=fake_runner)
    kept = {p: p.read_bytes() for p in (tmp_path / "sw").glob("*/summary.json")}
    edited = {**BASE, "material": {**BASE["material"], "e": 0.8}}  # same grid, same folders, another case
    with pytest.raises(ParameterError, match=r"\[grid\] point .* holds the finished run of another case .*\[material\] e \(0\.8 vs 0\.9\)"):
        run_sweep(load_sweep(_sweep(tmp_path, base=edited)), runner=fake_runner)
    assert {p: p.read_bytes() for p in (tmp_path / "sw").glob("*/summary.json")} == kept


def test_a_case_killed_after_a_checkpoint_resumes_from_it(tmp_path, monkeypatch):
    """The worker is killed at its second checkpoint; the next invocation resumes the case there and
    ends with the files of an uninterrupted run."""
    base = {**BASE, "output": {"checkpoint_every": 5e-4}}
    ref = tmp_path / "ref"
    ref.mkdir()
    run_sweep(load_sweep(_sweep(ref, base=base, grid={"system.phi": [0.2]})), workers=1)
    f = _sweep(tmp_path, base=base, grid={"system.phi": [0.2]})
    monkeypatch.setenv("SSKT_TEST_IO", "kill=checkpoint:replaced#2")  # the worker dies there
    assert [r["status"] for r in run_sweep(load_sweep(f), workers=1)] == ["failed"]
    monkeypatch.delenv("SSKT_TEST_IO")
    assert [r["status"] for r in run_sweep(load_sweep(f), workers=1)] == ["done"]
    (point,) = expand(load_sweep(f))
    assert "resumed from" in (point.folder / "run.log").read_text()
    ref_folder = ref / "sw" / point.case_id
    assert (point.folder / "series.csv").read_bytes() == (ref_folder / "series.csv").read_bytes()
    a, b = (json.loads((d / "summary.json").read_text()) for d in (point.folder, ref_folder))
    assert a["mean"] == b["mean"] and a["stderr"] == b["stderr"]


def nan_runner(case_toml: str, folder: str, backend: str, np: int) -> dict:
    """A run whose window was too short for an error: NaN in the summary (null in summary.json)."""
    from sskt.dem.run.io import write_json

    summary = {"mean": {"T_k": 1.0}, "stderr": {"T_k": float("nan")}, "run": {"backend": backend}}
    (Path(folder) / "case.resolved.toml").write_text(case_toml)
    write_json(Path(folder) / "summary.json", summary)
    return summary


def test_the_table_reads_the_same_whether_its_cases_ran_now_or_before(tmp_path):
    f = _sweep(tmp_path)
    run_sweep(load_sweep(f), runner=nan_runner)
    first = (tmp_path / "sw" / "summary.csv").read_text()
    run_sweep(load_sweep(f), runner=nan_runner)  # every case finished: read back from summary.json
    assert (tmp_path / "sw" / "summary.csv").read_text() == first
    assert "nan" not in first.lower()


def test_rewriting_the_table_does_not_hash_every_case_again(tmp_path, monkeypatch):
    """summary.csv and summary.json are rewritten after every case: on a grid of thousands of points
    hashing every case each time made the gathering quadratic."""
    import sskt.provenance as provenance

    calls = []
    real = provenance.case_hash
    monkeypatch.setattr(provenance, "case_hash", lambda case: calls.append(1) or real(case))
    f = _sweep(tmp_path, grid={"system.phi": [0.1, 0.15, 0.2, 0.25]})
    run_sweep(load_sweep(f), runner=fake_runner)
    assert len(calls) == 4  # once per point, not once per point per rewrite


def test_a_moved_sweep_folder_keeps_its_finished_cases(tmp_path):
    f = _sweep(tmp_path)
    run_sweep(load_sweep(f), runner=fake_runner)
    (tmp_path / "sw").rename(tmp_path / "moved")
    f.write_text(f.read_text().replace('folder = "sw"', 'folder = "moved"'))
    calls = []
    res = run_sweep(load_sweep(f), runner=fake_runner, echo=calls.append)
    assert [r["status"] for r in res] == ["done", "done"]
    assert "2 already finished, 0 to run" in calls[0], calls


def test_a_finished_run_of_another_backend_is_not_taken_for_this_one(tmp_path):
    f = _sweep(tmp_path)
    run_sweep(load_sweep(f), runner=fake_runner)
    for summ in (tmp_path / "sw").glob("*/summary.json"):  # as a LAMMPS sweep of the same cases leaves them
        data = json.loads(summ.read_text())
        data["run"]["backend"] = "lammps"
        summ.write_text(json.dumps(data))
    with pytest.raises(ParameterError, match=r"holds the finished run of another case .*backend \(builtin vs lammps\)"):
        run_sweep(load_sweep(f), runner=fake_runner)


def test_each_case_that_ends_says_how_many_have(tmp_path):
    lines = []
    run_sweep(load_sweep(_sweep(tmp_path, grid={"system.phi": [0.1, 0.15, 0.2]})), runner=fake_runner,
              echo=lines.append)
    ends = [ln for ln in lines if ln.lstrip().startswith("done")]
    assert len(ends) == 3 and sorted(ln.split("[")[1].split(",")[0] for ln in ends) == ["1/3", "2/3", "3/3"], lines


def test_a_dry_run_shows_the_folders_a_run_would_refuse(tmp_path, capsys):
    from sskt.cli import main

    run_sweep(load_sweep(_sweep(tmp_path)), runner=fake_runner)
    edited = {**BASE, "material": {**BASE["material"], "e": 0.8}}
    f = _sweep(tmp_path, base=edited)
    assert main(["dem", "sweep", str(f), "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and all(ln.startswith("held") and "[material] e (0.8 vs 0.9)" in ln for ln in out), out


def test_a_run_stopped_before_its_end_is_not_finished(tmp_path):
    f = _sweep(tmp_path)
    run_sweep(load_sweep(f), runner=fake_runner)
    (point, _) = expand(load_sweep(f))
    summ = point.folder / "summary.json"
    data = json.loads(summ.read_text())
    data["run"]["stopped_early"] = True  # as `sskt dem run --stop-after` leaves it
    summ.write_text(json.dumps(data))
    res = run_sweep(load_sweep(f), runner=fake_runner)
    assert [r["status"] for r in res] == ["done", "done"]
    assert "stopped_early" not in json.loads(summ.read_text())["run"]  # run again
