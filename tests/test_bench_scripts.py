"""The benchmark scripts that take a run's output start from the folder `sskt dem run` writes (no timing
is asserted: speed is measured by running the scripts, never in the tests)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from sskt.dem import case_from_dict, run

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_prune_starts_from_a_dem_run_folder(tmp_path, capsys):
    case = case_from_dict({
        "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
        "system": {"n_particles": 200, "phi": 0.3, "seed": 1},
        "initial": {"T_k": 1e-2},
        "run": {"duration": 1e-3},
    })
    folder = tmp_path / "run"
    run(case, out=folder, progress=False, threads=1)
    assert not (folder / "case.toml").exists() and (folder / "case.resolved.toml").is_file()
    rc = _script("bench_prune").main([str(folder), "--prune-steps", "0,10", "--steps", "20", "--rounds", "1"])
    out = capsys.readouterr().out
    assert rc == 0 and f"{folder}: N = 200" in out, out


def test_bench_dem_passes_split_sorts_every_step_by_its_kind(capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))  # the script imports bench_dem by name, as when run from benchmarks/
    script = _script("bench_dem_passes")
    rc = script.main(["--size", "1e3", "--split", "--rounds", "1", "--warm-steps", "5"])
    lines = [ln for ln in capsys.readouterr().out.splitlines() if not ln.startswith("#")]
    assert rc == 0 and [ln.split()[0] for ln in lines] == ["periodic", "sheared", "periodic", "sheared"], lines
    for ln in lines:
        words = ln.split()
        steps = [int(words[words.index(kind) + 1]) for kind in script.SPLIT_KINDS]
        assert sum(steps) == script.SPLIT_STEPS, ln
        assert float(words[-1]) > 0.0
