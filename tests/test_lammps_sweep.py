"""``sskt dem sweep``: grid expansion, parallel workers, skipping finished cases, interruption, table."""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import pytest

from sskt._validate import ParameterError
from sskt.dem.run.sweep import expand, is_finished, load_sweep, run_sweep, sweep_from_dict

SWEEP = """
[sweep]
folder = "out"
workers = 2

[base.material]
d = 1e-3
rho = 2500.0
k = 1e3
e = 0.9
[base.system]
n_particles = 100
phi = 0.3
[base.initial]
T_k = 1e-2
[base.run]
duration = 1e-3

[grid]
"system.phi" = [0.1, 0.3]
"material.e" = [0.7, 0.9, 1.0]
"""


def fake_runner(case_toml: str, folder: str, backend: str, np: int) -> dict:
    """Stands in for the engine: writes what a run writes, fails for e = 0.7 at phi = 0.1."""
    import tomllib

    data = tomllib.loads(case_toml)
    if data["material"]["e"] == 0.7 and data["system"]["phi"] == 0.1:
        raise RuntimeError("boom")
    marker = Path(folder).parent / "calls.txt"
    with open(marker, "a") as fh:
        fh.write(Path(folder).name + "\n")
    summary = {"mean": {"T_k": data["material"]["e"] * data["system"]["phi"]}, "run": {"backend": backend}}
    (Path(folder) / "case.resolved.toml").write_text(case_toml)
    (Path(folder) / "summary.json").write_text(json.dumps(summary))
    return summary


def slow_runner(case_toml, folder, backend, np):
    time.sleep(0.2)
    return fake_runner(case_toml, folder, backend, np)


@pytest.fixture
def sweep_file(tmp_path):
    p = tmp_path / "sweep.toml"
    p.write_text(SWEEP)
    return p


def test_grid_expands_to_validated_cases(sweep_file):
    spec = load_sweep(sweep_file)
    pts = expand(spec)
    assert len(pts) == 6 and len({p.case_id for p in pts}) == 6
    assert {(p.case.system.phi, p.case.material.e) for p in pts} == {(a, b) for a in (0.1, 0.3) for b in (0.7, 0.9, 1.0)}
    assert all(p.folder.parent == sweep_file.parent / "out" for p in pts)


def test_bad_grid_points_are_named(tmp_path):
    with pytest.raises(ParameterError, match="phi"):
        expand(sweep_from_dict({"base": {"material": {"d": 1e-3, "rho": 1.0, "k": 1.0, "e": 0.9},
                                         "system": {"n_particles": 10, "phi": 0.3}, "initial": {"T_k": 1.0},
                                         "run": {"duration": 1.0}},
                                "grid": {"system.phi": [0.3, 0.9]}}, root=tmp_path))
    with pytest.raises(ParameterError, match="section.key"):
        sweep_from_dict({"grid": {"phi": [0.1]}})


def test_sweep_runs_skips_finished_and_gathers_one_table(sweep_file):
    spec = load_sweep(sweep_file)
    res = run_sweep(spec, runner=fake_runner)
    assert sorted(r["status"] for r in res) == ["done"] * 5 + ["failed"]
    rows = list(csv.DictReader(open(spec.folder / "summary.csv")))
    assert len(rows) == 6 and {"case_id", "status", "system.phi", "material.e", "mean.T_k", "run.backend"} <= rows[0].keys()
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 1 and "boom" in failed[0]["error"]
    calls = (spec.folder / "calls.txt").read_text().split()
    # second invocation: only the failed case runs again
    res2 = run_sweep(spec, runner=fake_runner)
    assert (spec.folder / "calls.txt").read_text().split() == calls
    assert [r["status"] for r in res2].count("done") == 5


def test_changed_case_is_not_finished(sweep_file):
    spec = load_sweep(sweep_file)
    run_sweep(spec, runner=fake_runner)
    p = [p for p in expand(spec) if p.case.material.e == 0.9][0]
    assert is_finished(p)
    spec.base["run"]["duration"] = 2e-3
    p2 = [q for q in expand(spec) if q.case_id == p.case_id][0]
    assert not is_finished(p2)


def test_interrupted_sweep_continues(sweep_file, monkeypatch):
    """Ctrl-C after the first finished case: the table says so; the next run does only the rest."""
    spec = load_sweep(sweep_file)
    seen = []

    def echo(msg):
        seen.append(msg)
        if msg.strip().startswith("done"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, workers=1, runner=slow_runner, echo=echo)
    rows = list(csv.DictReader(open(spec.folder / "summary.csv")))
    assert sum(r["status"] == "done" for r in rows) >= 1
    assert any(r["status"] == "interrupted" for r in rows)
    n_first = len((spec.folder / "calls.txt").read_text().split())
    res = run_sweep(spec, workers=2, runner=fake_runner)
    assert [r["status"] for r in res].count("done") == 5
    assert len((spec.folder / "calls.txt").read_text().split()) == n_first + (5 - n_first) + 0  # each success once


def test_lammps_sweep_refuses_more_ranks_than_cpus_before_any_folder(tmp_path):
    import os
    import tomllib

    cpus = len(os.sched_getaffinity(0))
    data = tomllib.loads(SWEEP)
    data["sweep"].update(folder=str(tmp_path / "out"), backend="lammps", np=1, workers=cpus + 1)
    spec = sweep_from_dict(data, source="s.toml")
    with pytest.raises(ParameterError, match=rf"\[sweep\] np = 1 × {cpus + 1} workers needs {cpus + 1} CPUs"):
        run_sweep(spec, runner=fake_runner)
    assert not (tmp_path / "out").exists()
