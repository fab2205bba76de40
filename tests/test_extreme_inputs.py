"""Valid but extreme cases: what the engine cannot represent or use is refused (or warned of) before the
first step, in one line that names the key; what it accepts runs to finite outputs."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from _cases import BASE
from sskt._validate import ParameterError
from sskt.dem.run.case import case_from_dict

SHEAR = {
    "material": {"d": 1e-3, "rho": 2500.0, "k_star": 1e4, "e": 0.7},
    "system": {"n_particles": 200, "phi": 0.5, "seed": 1},
    "initial": {"T_k": 5e-5},
    "run": {"strain": 0.5},
    "flow": {"kind": "shear", "shear_rate": 10.0},
}


def _with(data: dict, **changes) -> dict:
    """A copy of ``data`` with ``section__key=value`` changes."""
    out = {s: dict(v) for s, v in data.items()}
    for dotted, value in changes.items():
        sec, key = dotted.split("__")
        out.setdefault(sec, {})[key] = value
    return out


def _refusal(data: dict) -> str:
    with pytest.raises(ParameterError) as info:
        case_from_dict(data)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("T_k", [1e-320, 1e-200, 1e-31])
def test_an_initial_temperature_below_the_representable_scales_is_refused(T_k):
    # at T_k = 1e-320 the velocities underflow: the run would start at T_k = 0, not at the T_k asked for
    msg = _refusal(_with(BASE, initial__T_k=T_k))
    assert "[initial] T_k" in msg and "[1e-30, 1e+30]" in msg


@pytest.mark.parametrize("phi", [5e-324, 1e-300, 1e-31])
def test_a_solid_fraction_below_the_representable_scales_is_refused(phi, tmp_path, capsys):
    # at phi = 5e-324 the box edge is inf (the packing's cell grid overflowed); at 1e-300 its cell count
    # did not fit an integer
    msg = _refusal(_with(BASE, system__phi=phi))
    assert "[system] phi" in msg and "[1e-30, 0.62]" in msg
    import tomli_w
    from sskt.cli import main

    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(_with(BASE, system__phi=phi)))
    assert main(["dem", "run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "[system] phi" in err and "warning" not in err and "internal error" not in err


def test_the_coldest_initial_temperature_accepted_starts_at_that_temperature():
    import sskt.dem

    case = case_from_dict(_with(BASE, initial__T_k=1e-30, run__duration=2e-5))
    res = sskt.dem.run(case, progress=False)
    T = np.asarray(res.series["T_k"])
    assert T[0] == pytest.approx(1e-30, rel=1e-9)
    assert np.isfinite(T).all()


def test_steady_after_strain_in_a_periodic_case_is_refused_not_ignored():
    msg = _refusal(_with(BASE, flow__steady_after_strain=5.0))
    assert "[flow] steady_after_strain" in msg and "shear" in msg and "[run] average_after" in msg
    case_from_dict(_with(BASE, flow__steady_after_strain=0.0))  # the default is no request


def test_a_shear_that_dissipates_nothing_is_warned_of():
    with pytest.warns(UserWarning, match=r"\[material\] e = 1 with mu = 0 under shear dissipates nothing"):
        case_from_dict(_with(SHEAR, material__e=1.0))
    for data in (_with(SHEAR, material__e=1.0, material__mu=0.3), SHEAR, _with(BASE, material__e=1.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            case_from_dict(data)


def _two_particles_in(L: float, case):
    from sskt.dem.engine.state import State

    x = np.array([[0.1 * L, 0.1 * L, 0.1 * L], [0.1 * L + 0.00101, 0.1 * L, 0.1 * L]])
    v = np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]])
    m = case.material_obj().mass
    return State(x=x, v=v, radius=np.full(2, 5e-4), mass=np.full(2, m), box=np.full(3, L))


def test_a_given_state_in_a_box_far_wider_than_its_particles_runs():
    # a cell of edge d (1 + skin) per (1.1 d)^3 of a 2e4 d wide box is 6e12 cells: the grid is capped
    import sskt.dem

    case = case_from_dict(_with(BASE, system__n_particles=2, system__phi=0.001, run__duration=3e-4))
    res = sskt.dem.run(case, state=_two_particles_in(20.0, case), progress=False)
    assert res.summary["run"]["steps"] == case.n_steps
    assert np.asarray(res.series["n_contacts"]).max() == 1  # the pair collides
    assert np.isfinite(np.asarray(res.series["T_k"])).all()


def test_the_capped_cell_grid_keeps_edges_at_least_the_cutoff():
    from sskt.dem.engine import partition

    for box, n in ((np.full(3, 1e4), 2), (np.full(3, 300.0), 1000), (np.array([2000.0, 2000.0, 3.5]), 10)):
        ncell, use, *_ = partition.cell_buffers(box, 1.1, n)
        assert np.all(box / ncell >= 1.1)
        if use:
            assert np.prod(ncell) <= max(partition.CELLS_PER_PARTICLE * n, partition.MIN_CELL_CAP)
    ncell, use, *_ = partition.cell_buffers(np.array([2000.0, 2000.0, 3.5]), 1.1, 10)
    assert use and ncell[2] == 3  # a thin box keeps its 3 layers of cells (no fall back to brute force)


@pytest.mark.parametrize("shear", [False, True])
@pytest.mark.filterwarnings("ignore:velocity profile is not linear")  # a short dilute shear, still starting up
def test_a_dilute_gas_on_the_capped_grid_collides_as_on_the_full_grid(monkeypatch, shear):
    import sskt.dem
    from sskt.dem.engine import partition

    data = (_with(SHEAR, system__phi=0.004, system__n_particles=400, initial__T_k=1e-2, run__strain=0.02)
            if shear else _with(BASE, system__phi=0.004, system__n_particles=400, initial__T_k=0.05, run__duration=0.02))
    case = case_from_dict(data)
    capped = sskt.dem.run(case, progress=False, threads=1)
    monkeypatch.setattr(partition, "CELLS_PER_PARTICLE", 10**9)
    full = sskt.dem.run(case, progress=False, threads=1)
    events = capped.summary["events"]
    assert events == full.summary["events"]
    np.testing.assert_allclose(capped.series["T_k"], full.series["T_k"], rtol=1e-9)
    np.testing.assert_array_equal(capped.series["n_contacts"], full.series["n_contacts"])


def test_a_run_shorter_than_one_step_is_warned_of_and_makes_one_step():
    dt = case_from_dict(BASE).dt
    with pytest.warns(UserWarning, match=rf"\[run\] duration = {0.3 * dt:.4g} s is shorter than one time step "
                                         rf"\(Δt = {dt:.4g} s\): the run makes one step"):
        case = case_from_dict(_with(BASE, run__duration=0.3 * dt))
    assert case.n_steps == 1
    rate = SHEAR["flow"]["shear_rate"]
    dt_shear = case_from_dict(SHEAR).dt
    with pytest.warns(UserWarning, match=r"\[run\] strain = .* s at shear_rate = 10 1/s\) is shorter than one time "
                                         rf"step \(Δt = {dt_shear:.4g} s\)"):
        case_from_dict(_with(SHEAR, run__strain=0.5 * dt_shear * rate))
    for data in (_with(BASE, run__duration=dt), _with(SHEAR, run__strain=dt_shear * rate), BASE):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            case_from_dict(data)


@pytest.mark.parametrize("key", ["run__sample_every", "output__trajectory_every"])
def test_an_interval_under_half_a_step_is_warned_of_and_taken_as_every_step(key):
    dt = case_from_dict(BASE).dt
    name = key.replace("__", "] ").replace("run]", "[run]").replace("output]", "[output]")
    with pytest.warns(UserWarning, match=rf"\{name} = {0.2 * dt:.4g} s is shorter than half a time step "
                                         rf"\(Δt = {dt:.4g} s\): it is taken as every step"):
        case = case_from_dict(_with(BASE, **{key: 0.2 * dt}))
    assert (case.sample_every_steps if key.startswith("run") else case.trajectory_every_steps) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        case_from_dict(_with(BASE, **{key: dt}))


def test_a_dilute_gas_sampled_often_has_nan_exactly_for_intervals_no_contact_ended_in(tmp_path):
    """series.csv: the event columns of an interval with no contact ended are nan (nothing to average),
    the collision rate is a number in every interval, and the first row closes no interval."""
    import sskt.dem
    from sskt.dem.run.io import Series

    case = case_from_dict(_with(BASE, system__phi=0.05, initial__T_k=0.05, run__duration=5e-3,
                                run__sample_every_steps=10))
    res = sskt.dem.run(case, out=tmp_path, progress=False)
    s = Series.read_csv(tmp_path / "series.csv")
    for c in ("collision_rate", "binary_fraction", "mean_contact_duration"):
        assert math.isnan(s[c][0]), c
    rate, dur, frac = s["collision_rate"][1:], s["mean_contact_duration"][1:], s["binary_fraction"][1:]
    assert np.isfinite(rate).all() and (rate >= 0).all() and (rate == 0).any()
    assert np.array_equal(np.isnan(dur), np.isnan(frac))
    assert np.isnan(dur).any() and np.isfinite(dur).any()
    assert res.summary["events"]["ended"] >= np.isfinite(dur).sum()
    assert math.isfinite(res.summary["mean"]["mean_contact_duration"])
    assert math.isfinite(res.summary["events"]["mean_contact_duration"])
