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
