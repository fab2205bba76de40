"""`sskt reproduce` runs a recipe's DEM runs ahead, side by side in worker processes.

Each recipe lists its runs (``runs=`` of :func:`sskt.reproduce.core.recipe`); these tests check that
the list is exactly what the recipe then asks for, at every size, and that a run made in a worker is
the run the recipe would have made itself (the engine is bit-identical for any thread count).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sskt.reproduce import run_all
from test_reproduce import _fake_engine  # tests/ is on the path (pytest's rootdir-relative import)
from sskt.reproduce.core import RECIPES, Context, prefetch, run_cost
from sskt.reproduce.runner import _load_all

_load_all()


def _fake(case, out=None, progress=False):
    """test_reproduce's made-up series, with a non-zero shear stress (so the shear recipes run to the end)."""
    res = _fake_engine(case)
    t, Tk = res.series["t"], res.series["T_k"]
    res.series["tau_xy"] = 0.4 * Tk * (1 + 0.01 * np.sin(t / case.duration * 40))
    return res


@pytest.mark.parametrize("size", ["tiny", "quick", "full"])
@pytest.mark.parametrize("rid", sorted(r for r in RECIPES if RECIPES[r].runs is not None))
def test_a_recipe_asks_for_exactly_the_runs_it_lists(rid, size, tmp_path):
    rec = RECIPES[rid]
    ctx = Context(out=tmp_path / rid, size=size, engine=_fake, log=lambda m: None)
    runs = rec.runs(ctx)
    assert len({tag for _, tag in runs}) == len(runs)  # tags name runs one to one
    ctx.prefetch(runs)
    try:
        rec.func(ctx)
    except (ZeroDivisionError, ValueError, FloatingPointError):  # made-up series: the analysis may give up
        pass
    assert ctx.undeclared == []
    assert {r["key"] for r in ctx.dem_runs} == ctx.declared


def test_every_recipe_with_dem_runs_lists_them():
    # the one recipe without DEM runs reads the others' results
    assert [r for r in RECIPES if RECIPES[r].runs is None] == ["corrected"]


def test_run_cost_orders_longer_and_denser_runs_first():
    from sskt.dem import case_from_dict

    def case(n, phi, duration):
        return case_from_dict({"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
                               "system": {"n_particles": n, "phi": phi, "seed": 1}, "initial": {"T_k": 1e-4},
                               "run": {"duration": duration}})

    assert run_cost(case(500, 0.3, 2e-3)) > run_cost(case(500, 0.3, 1e-3))
    assert run_cost(case(1000, 0.3, 1e-3)) == pytest.approx(2 * run_cost(case(500, 0.3, 1e-3)))
    assert run_cost(case(500, 0.5, 1e-3)) > run_cost(case(500, 0.3, 1e-3))


def _gas(seed):
    return {"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9, "mu": 0.0},
            "system": {"n_particles": 200, "phi": 0.3, "seed": seed}, "initial": {"T_k": 1e-4},
            "run": {"duration": 3e-3, "sample_every": 3e-4}, "flow": {"kind": "periodic"}}


def test_runs_made_side_by_side_are_the_runs_made_in_process(tmp_path):
    runs = [(_gas(1), "a"), (_gas(2), "b")]
    logs = []
    wall = prefetch(runs, tmp_path / "ahead", jobs=2, log=logs.append)
    assert wall > 0 and any("2 runs on 2 worker processes" in m for m in logs)
    ahead = Context(out=tmp_path / "r1", cache=tmp_path / "ahead", log=logs.append)
    here = Context(out=tmp_path / "r2", cache=tmp_path / "here", log=lambda m: None)
    for case, tag in runs:
        a = ahead.dem(case, tag)
        b = here.dem(case, tag)  # made in this process, with this process's threads
        assert set(a) == set(b) and len(a["t"]) > 5
        for col in a:
            np.testing.assert_array_equal(a[col], b[col], err_msg=col)
    assert ahead.dem_seconds == 0.0 and here.dem_seconds > 0  # the first read both from its cache
    meta = json.loads(next((tmp_path / "ahead").glob("*/meta.json")).read_text())
    assert {"wall_s", "n_steps", "case_hash", "tag"} <= set(meta)
    # a second prefetch finds everything in the cache and runs nothing
    assert prefetch(runs, tmp_path / "ahead", jobs=2, log=logs.append) == 0.0


def test_a_failing_run_ahead_is_logged_and_left_to_the_recipe(tmp_path):
    bad, good = _gas(1), _gas(2)
    logs = []
    # an out folder that cannot be made: the worker's run fails, the other run goes on
    blocker = tmp_path / "ahead"
    blocker.mkdir()
    from sskt.reproduce.core import _resolve

    key = _resolve(bad, "builtin", blocker)[0]
    (blocker / key).write_text("a file where the run's folder should be")
    prefetch([(bad, "bad"), (good, "good")], blocker, jobs=2, log=logs.append)
    assert any("DEM bad FAILED" in m for m in logs)
    assert any(m.strip().startswith("DEM good") for m in logs)


def test_run_all_lists_every_pending_recipes_runs_once(tmp_path, monkeypatch):
    import sskt.reproduce.runner as runner

    seen = []
    monkeypatch.setattr(runner, "prefetch", lambda runs, cache, **kw: seen.append([t for _, t in runs]) or 0.0)
    run_all(tmp_path, "tiny", only=["fig2a", "fig3"], engine=_fake, log=lambda m: None)
    assert len(seen) == 1
    ctx = Context(out=tmp_path / "x", size="tiny", engine=_fake, log=lambda m: None)
    assert seen[0] == [t for _, t in RECIPES["fig2a"].runs(ctx) + RECIPES["fig3"].runs(ctx)]
    # finished recipes have nothing to run
    seen.clear()
    run_all(tmp_path, "tiny", only=["fig2a", "fig3"], engine=_fake, log=lambda m: None)
    assert seen == []
