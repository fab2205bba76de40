"""Errors of derived quantities (jackknife over blocks and seeds) and the three-way verdict of a claim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sskt.reproduce.core import block_mean, claim
from sskt.reproduce.stats import (ERR_BLOCKS, ERR_COUNT, ERR_NONE_MODELS, FAILS, HOLDS, UNDECIDED, UNTESTED, Sample,
                                  derive, judge, mean_se, ratio_err)


# ------------------------------------------------------------------------------------------ verdicts
@pytest.mark.parametrize("value, error, expected", [
    (3.9, 1.8, UNDECIDED),   # the two full runs of fig2a's 'matches very well': both sit on the 5 % threshold
    (6.3, 1.2, UNDECIDED),
    (-6.3, 1.2, UNDECIDED),  # |x| test: the sign does not matter
    (2.0, 1.0, HOLDS),       # 3 SE inside
    (8.0, 1.0, FAILS),       # 3 SE outside
    (-8.0, 1.0, FAILS),
    (5.0, 0.0, UNDECIDED),   # exactly on the threshold
    (2.9, 1.0, HOLDS),       # 2.1 SE inside
    (3.1, 1.0, UNDECIDED),   # 1.9 SE inside
])
def test_judge_abs_test_three_ways(value, error, expected):
    assert judge(value, error, "|x|<", 5.0) == expected


def test_judge_one_sided_tests_and_centre():
    assert judge(0.5, 0.1, ">", 0.0) == HOLDS
    assert judge(-0.5, 0.1, ">", 0.0) == FAILS
    assert judge(0.1, 0.1, ">", 0.0) == UNDECIDED
    assert judge(12.0, 0.5, "<", 10.0) == FAILS
    assert judge(7.0, 1.0, "|x|>", 5.0) == UNDECIDED
    assert judge(9.0, 1.0, "|x|>", 5.0) == HOLDS
    assert judge(84.0, 1.0, "|x|<", 10.0, center=65.0) == FAILS   # 19 points from 65
    assert judge(70.0, 1.0, "|x|<", 10.0, center=65.0) == HOLDS
    assert judge(74.0, 1.0, "|x|<", 10.0, center=65.0) == UNDECIDED


def test_judge_missing_value_or_error():
    assert judge(None, 1.0, "<", 1.0) == UNTESTED
    assert judge(math.nan, 1.0, "<", 1.0) == UNTESTED
    assert judge(0.0, None, "<", 1.0) == UNDECIDED            # an error was needed and is missing
    assert judge(0.0, math.nan, "<", 1.0) == UNDECIDED
    assert judge(0.0, None, "<", 1.0, needs_error=False) == HOLDS
    with pytest.raises(ValueError, match="test '<=' is unknown"):
        judge(0.0, 1.0, "<=", 1.0)


def test_claim_row_states_its_error_and_threshold():
    row = claim("x", "s", "p", quantity="model/DEM − 1", measured=6.3, error=1.2, unit="%", error_kind=ERR_BLOCKS,
                test="|x|<", threshold=5.0)
    assert row["verdict"] == UNDECIDED and row["error_kind"] == ERR_BLOCKS
    assert row["threshold"] == 5.0 and row["criterion"] == "holds if |value| < 5 %"
    assert row["margin_se"] == pytest.approx((6.3 - 5.0) / 1.2)
    exact = claim("y", "s", "p", quantity="q", measured=12.0, error=None, unit="%", error_kind=ERR_NONE_MODELS,
                  test="|x|<", threshold=10.0)
    assert exact["verdict"] == FAILS and exact["error"] is None  # decided outright: no statistical error
    needs = claim("z", "s", "p", quantity="q", measured=1.0, error=float("nan"), error_kind=ERR_BLOCKS, test="<",
                  threshold=10.0)
    assert needs["verdict"] == UNDECIDED and needs["error"] is None
    counted = claim("c", "s", "p", quantity="n", measured=3, error=None, error_kind=ERR_COUNT, test=">", threshold=2,
                    verdict=HOLDS, criterion="holds if most are resolved in its favour")
    assert counted["verdict"] == HOLDS and counted["criterion"].startswith("holds if most")
    with pytest.raises(ValueError, match="verdict 'maybe'"):
        claim("c", "s", "p", quantity="n", measured=3, error=None, error_kind=ERR_COUNT, test=">", threshold=2,
              verdict="maybe")


# ------------------------------------------------------------------------------------------ errors
def test_mean_error_is_the_block_standard_error():
    rng = np.random.default_rng(3)
    x = rng.normal(1.0, 0.3, 1600)
    assert mean_se(Sample.from_series({"x": x}), "x") == pytest.approx(block_mean(x), rel=1e-12)


def test_ratio_of_independent_runs_matches_first_order_propagation():
    rng = np.random.default_rng(4)
    a = Sample.from_series({"p": rng.normal(10.0, 1.0, 4000)})
    b = Sample.from_series({"p": rng.normal(36.0, 2.0, 4000)})
    r, se = derive(lambda x, y: y["p"] / x["p"], a, b)
    r2, se2 = ratio_err(*mean_se(b, "p"), *mean_se(a, "p"))
    assert r == pytest.approx(r2) and se == pytest.approx(se2, rel=0.02)


def test_correlated_columns_of_one_run_keep_their_correlation():
    """y = 2x sample by sample: y/x is exactly 2, so its error is 0 — quadrature of the two block errors
    (which ignores the correlation) would give a large one."""
    rng = np.random.default_rng(5)
    x = rng.normal(1.0, 0.2, 800)
    s = Sample.from_series({"x": x, "y": 2 * x})
    r, se = derive(lambda m: m["y"] / m["x"], s)
    assert r == pytest.approx(2.0) and se < 1e-12
    naive = ratio_err(*mean_se(s, "y"), *mean_se(s, "x"))[1]
    assert naive > 1e-3


def test_model_at_the_measured_state_carries_its_error():
    """A model fed the measured T has an error even when the DEM value it is compared with is exact."""
    rng = np.random.default_rng(6)
    T = rng.normal(1.0, 0.1, 800)
    s = Sample.from_series({"T": T, "q": np.ones_like(T)})
    _, se_T = mean_se(s, "T")
    v, se = derive(lambda m: m["T"] ** 1.5 / m["q"] - 1, s)
    assert se == pytest.approx(1.5 * se_T, rel=0.05)


def test_seeds_jackknife_is_the_standard_error_of_the_mean():
    vals = [1.0, 2.0, 4.0, 7.0]
    s = Sample.from_seeds([{"R": v} for v in vals])
    m, se = mean_se(s, "R")
    assert m == pytest.approx(np.mean(vals)) and se == pytest.approx(np.std(vals, ddof=1) / 2)
    curve = Sample.from_seeds([{"c": np.array([1.0, v])} for v in vals])
    assert derive(lambda mm: mm["c"][1], curve)[1] == pytest.approx(se)
    assert derive(lambda mm: mm["c"][0], curve)[1] == 0.0


def test_no_error_from_a_single_part_but_exact_inputs_are_fine():
    one = Sample.from_seeds([{"R": 1.0}])
    assert math.isnan(derive(lambda m: m["R"], one)[1])
    ex = Sample.exact({"k": 2.0})
    rng = np.random.default_rng(7)
    s = Sample.from_series({"x": rng.normal(1, 0.1, 100)})
    v, se = derive(lambda m, k: m["x"] * k["k"], s, ex)
    assert se == pytest.approx(2 * mean_se(s, "x")[1])


def test_nonfinite_samples_are_left_out_of_their_column():
    x = np.array([1.0, np.nan, 3.0, np.inf, 5.0, 7.0, 9.0, 11.0, 13.0, 15.0])
    s = Sample.from_series({"x": x}, n_blocks=2)
    assert s.full["x"] == pytest.approx(np.mean(x[np.isfinite(x)]))
    with pytest.raises(ValueError, match="different lengths"):
        Sample.from_series({"a": [1.0, 2.0], "b": [1.0]})


def test_block_mean_is_the_claims_estimator_for_any_window_length():
    """A CSV's value ± error (block_mean) is the number a claim judges (Sample.from_series), also when
    the steady window does not split into equal blocks (67 samples: blocks of 8 and 9)."""
    rng = np.random.default_rng(8)
    x = np.linspace(1.0, 1.3, 67) + rng.normal(0.0, 0.05, 67)  # a slow drift: unequal blocks weigh it unequally
    m, se = mean_se(Sample.from_series({"x": x}), "x")
    assert m == pytest.approx(np.mean(x), rel=1e-12)
    assert block_mean(x) == pytest.approx((m, se), rel=1e-12)


def test_a_sample_with_no_finite_column_makes_no_empty_block():
    """[1, 2, NaN] in 3 blocks: two parts carry data, so the error is s/√2 of those two, not a jackknife
    over three parts of which one is empty."""
    s = Sample.from_series({"x": [1.0, 2.0, np.nan]}, n_blocks=3)
    assert s.n == 2
    assert mean_se(s, "x") == pytest.approx((1.5, np.std([1.0, 2.0], ddof=1) / math.sqrt(2)))
    assert block_mean([1.0, 2.0, np.nan]) == pytest.approx((1.5, 0.5))


def test_a_seed_without_data_is_no_part_of_the_jackknife():
    """Three seeds and a failed one (NaN): the error is that of the three, not a jackknife over four
    parts; two seeds and a failed one have an error, one seed and a failed one none."""
    vals = [1.0, 2.0, 4.0]
    m, se = mean_se(Sample.from_seeds([{"R": v} for v in vals + [math.nan]]), "R")
    assert (m, se) == pytest.approx((np.mean(vals), np.std(vals, ddof=1) / math.sqrt(3)))
    curves = Sample.from_seeds([{"c": np.array([v, 2 * v])} for v in vals] + [{"c": np.array([math.nan, math.nan])}])
    assert curves.n == 3 and derive(lambda mm: mm["c"][1], curves)[1] == pytest.approx(2 * se)
    assert math.isfinite(mean_se(Sample.from_seeds([{"R": 1.0}, {"R": 3.0}, {"R": math.nan}]), "R")[1])
    assert math.isnan(mean_se(Sample.from_seeds([{"R": 1.0}, {"R": math.nan}]), "R")[1])


def _hexact_engine(R_by_seed):
    """A cooling gas whose (T_e/T_k)/(t_c/t_f) is R_by_seed[seed] at every sample."""
    from _fake_dem import fake_engine

    from sskt import model

    def engine(case, out=None, progress=False):
        res = fake_engine(case)
        ser = res.series
        kappa = model("classical", case.material_obj()).tc_over_tf(case.system.phi, ser["T_k"])
        ser["T_e"] = R_by_seed[case.system.seed] * kappa * ser["T_k"]
        return res

    return engine


@pytest.mark.parametrize("R_by_seed, expected", [
    ({1: 0.60, 2: 0.66}, HOLDS),      # both below H_exact (0.715 at e = 0.7): 0.63 ± 0.03, 7 SE past the midpoint
    ({1: 0.40, 2: 0.71}, UNDECIDED),  # both below H_exact, 0.555 ± 0.155: the midpoint 0.854 lies within 2 SE
])
def test_h_exact_closer_claim_carries_the_dem_error(tmp_path, R_by_seed, expected):
    from sskt.reproduce import run_recipe

    res = run_recipe("h-exact", tmp_path, "quick", engine=_hexact_engine(R_by_seed), log=lambda m: None)
    row = next(c for c in res["claims"] if c["id"] == "h-exact-e0.7")
    pt = next(p for p in res["metrics"]["points"] if p["e"] == 0.7)
    assert pt["R"] == pytest.approx(np.mean(list(R_by_seed.values())), rel=1e-9)
    assert row["error"] == pytest.approx(pt["R_se"], rel=1e-9) and row["error"] > 0
    assert row["measured"] == pytest.approx((pt["H_paper"] + pt["H_exact"]) / 2 - pt["R"], rel=1e-9)
    assert row["verdict"] == expected


def test_h_exact_t_c_over_t_f_is_the_mean_over_seeds(tmp_path):
    """Seeds at different temperatures: the t_c/t_f a point is shown at is the mean over its seeds, not
    the last seed's."""
    from _fake_dem import fake_engine

    from sskt import model
    from sskt.reproduce import run_recipe

    def engine(case, out=None, progress=False):
        res = fake_engine(case)
        res.series["T_k"] = res.series["T_k"] * (1.0 if case.system.seed == 1 else 4.0)
        return res

    res = run_recipe("h-exact", tmp_path, "quick", engine=engine, log=lambda m: None)
    pt = res["metrics"]["points"][0]  # its runs are the first two: seeds 1 and 2
    from sskt.dem import load_case

    kap = []
    for run in res["dem_runs"][:2]:
        c = load_case(tmp_path / "h-exact" / "cases" / f"{run['tag']}.toml")
        ser = engine(c).series
        sel = ser["t"] >= 5 * c.material_obj().contact_time
        kap.append(np.mean(model("classical", c.material_obj()).tc_over_tf(c.system.phi, ser["T_k"][sel])))
    assert pt["kappa_mean"] == pytest.approx(np.mean(kap), rel=1e-9)
    assert kap[1] == pytest.approx(2 * kap[0], rel=1e-9)  # t_c/t_f ∝ √T_k
