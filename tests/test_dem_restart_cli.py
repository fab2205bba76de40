"""Checkpoint/restart is bit-identical; case files and the CLI fail with one clear line."""

import numpy as np
import pytest

from sskt.cli import main
from sskt.dem import case_from_dict, load_case, run
from sskt.dem.run.io import SERIES_COLUMNS, Series
from sskt.dem.engine.state import State

BASE = {
    "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
    "system": {"n_particles": 600, "phi": 0.35, "seed": 3},
    "initial": {"T_k": 0.05},
    "run": {"duration": 0.004, "sample_every_steps": 40},
}


def write_case(path, data):
    import tomli_w

    path.write_text(tomli_w.dumps(data))
    return path


def test_resumed_run_equals_uninterrupted(tmp_path):
    data = {**BASE, "output": {"checkpoint_every": 0.001, "trajectory_every": 0.0005}}
    case = case_from_dict(data)
    full = run(case, out=tmp_path / "full", progress=False)
    # stops at step 1560, after the checkpoint at 1280 and a trajectory frame at 1555
    part = run(case, out=tmp_path / "part", progress=False, stop_after_steps=1560)
    assert part.summary["run"]["stopped_early"]
    assert len(part.series) < len(full.series)
    resumed = run(None, resume=tmp_path / "part", progress=False)
    a, b = full.series, resumed.series
    assert len(a) == len(b)
    for c in a.columns:
        assert np.array_equal(a[c], b[c], equal_nan=True), c
    assert np.array_equal(full.state.x, resumed.state.x)
    assert np.array_equal(full.state.v, resumed.state.v)
    # the CSV on disk is the same (lossless floats)
    assert (tmp_path / "full" / "series.csv").read_text() == (tmp_path / "part" / "series.csv").read_text()
    # the trajectory of the resumed run has the same frames (those after the checkpoint rewritten once)
    assert (tmp_path / "full" / "trajectory.dump").read_text() == (tmp_path / "part" / "trajectory.dump").read_text()
    # a checkpoint is a loadable State with contact history
    st = State.load(tmp_path / "full" / "checkpoint.npz")
    assert st.n == 600 and st.contacts_hist.shape[1] >= 2


def test_a_given_state_runs_the_case_from_its_step_and_is_resumed_to_the_same_end(tmp_path):
    """A run from an earlier run's final state makes the case's n_steps steps from the state's step
    (as the LAMMPS backend does), averages over t > t_0 + average_after, and an interrupted such run
    resumes to the same end, bit for bit."""
    first = run(case_from_dict(BASE), progress=False)
    st = first.state
    s0, t0 = st.step, st.t
    assert s0 > 0
    later = case_from_dict({**BASE, "run": {"duration": 0.0025, "sample_every_steps": 40, "average_after": 0.001},
                            "output": {"checkpoint_every": 0.0005}})
    full = run(later, state=st, out=tmp_path / "full", progress=False)
    assert full.state.step == s0 + later.n_steps
    assert full.series["t"][0] == t0 and full.series["t"][-1] == pytest.approx(t0 + later.n_steps * later.dt)
    assert full.summary["window"]["t_from"] == pytest.approx(t0 + 0.001)
    assert full.summary["run"]["start_step"] == s0 and full.summary["run"]["start_t"] == t0
    inside = full.series["t"] > t0 + 0.001
    assert full.summary["window"]["n_samples"] == inside.sum() > 0
    assert full.summary["mean"]["T_k"] == pytest.approx(full.series["T_k"][inside].mean())
    # interrupted after a checkpoint, then resumed: the same series and end
    part = run(later, state=st, out=tmp_path / "part", progress=False, stop_after_steps=s0 + 1000)
    assert part.summary["run"]["stopped_early"] and part.state.step < full.state.step
    resumed = run(None, resume=tmp_path / "part", progress=False)
    assert resumed.state.step == full.state.step
    for c in full.series.columns:
        assert np.array_equal(full.series[c], resumed.series[c], equal_nan=True), c
    assert resumed.summary["window"] == full.summary["window"]
    again = run(None, resume=tmp_path / "part", progress=False)
    assert again.already_finished


def test_a_run_resumed_into_another_folder_replaces_nothing_there_and_takes_its_own_files(tmp_path, capsys):
    """--resume A --out B: B holding another run's results is refused without --overwrite (nothing of B
    changes); with it, or into an empty B, B ends with the files of the uninterrupted run (series,
    trajectory) and A's log continued, and A is left as it was."""
    data = {**BASE, "output": {"checkpoint_every": 0.001, "trajectory_every": 0.0005}}
    other = {**data, "material": {**BASE["material"], "e": 0.95}}
    f_case = write_case(tmp_path / "c.toml", data)
    f_other = write_case(tmp_path / "o.toml", other)
    full = tmp_path / "full"
    assert main(["dem", "run", str(f_case), "--out", str(full), "--quiet"]) == 0
    run(load_case(f_case), out=tmp_path / "A", progress=False, stop_after_steps=1560)
    a_before = {p.name: p.read_bytes() for p in (tmp_path / "A").iterdir() if p.is_file()}
    assert main(["dem", "run", str(f_other), "--out", str(tmp_path / "B"), "--quiet"]) == 0
    b_before = {p.name: p.read_bytes() for p in (tmp_path / "B").iterdir() if p.is_file()}
    capsys.readouterr()
    assert main(["dem", "run", "--resume", str(tmp_path / "A"), "--out", str(tmp_path / "B"), "--quiet"]) == 2
    assert "holds the results of a finished run" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in (tmp_path / "B").iterdir() if p.is_file()} == b_before
    for target, extra in ((tmp_path / "B", ["--overwrite"]), (tmp_path / "C", [])):
        assert main(["dem", "run", "--resume", str(tmp_path / "A"), "--out", str(target), "--quiet", *extra]) == 0
        for name in ("series.csv", "trajectory.dump"):
            assert (target / name).read_bytes() == (full / name).read_bytes(), (target, name)
        assert "\ne = 0.9\n" in (target / "case.resolved.toml").read_text()
        log = (target / "run.log").read_text()
        assert log.startswith(a_before["run.log"].decode()) and "resumed from" in log
    assert {p.name: p.read_bytes() for p in (tmp_path / "A").iterdir() if p.is_file()} == a_before


def test_a_folder_a_live_run_writes_to_is_named_busy_not_interrupted(tmp_path, capsys):
    """A second run into a folder that a live run holds (its lock) is told that, with the pid, not that the
    folder holds an interrupted run to resume (its checkpoint is the live run's)."""
    from sskt.dem.run.files import FolderLock

    f_case = write_case(tmp_path / "c.toml", BASE)
    (tmp_path / "D").mkdir()
    (tmp_path / "D" / "checkpoint.npz").write_bytes(b"")
    lock = FolderLock(tmp_path / "D")
    try:
        assert main(["dem", "run", str(f_case), "--out", str(tmp_path / "D"), "--quiet"]) != 0
        err = capsys.readouterr().err
        assert "in use by another run" in err and "interrupted" not in err
    finally:
        lock.release()


def test_a_series_changed_before_the_checkpoint_is_rebuilt_on_resume(tmp_path):
    """A row of series.csv before the checkpoint changed on disk: the resumed run's series.csv is the
    uninterrupted run's again (rebuilt from the checkpoint's samples), and the resume says so."""
    case = case_from_dict({**BASE, "output": {"checkpoint_every": 0.001}})
    full = run(case, out=tmp_path / "full", progress=False)
    run(case, out=tmp_path / "part", progress=False, stop_after_steps=1560)
    path = tmp_path / "part" / "series.csv"
    lines = path.read_text().splitlines(keepends=True)
    lines[4] = "9" + lines[4][1:]
    path.write_text("".join(lines))
    with pytest.warns(UserWarning, match="differs from the samples of the checkpoint"):
        run(None, resume=tmp_path / "part", progress=False)
    assert path.read_text() == (tmp_path / "full" / "series.csv").read_text()
    assert len(full.series) > 4


def _damage_a_digit(path, lo, hi):
    """Change one digit of ``path`` between byte offsets lo and hi (the frames keep their layout)."""
    data = bytearray(path.read_bytes())
    k = next(i for i in range((lo + hi) // 2, hi) if chr(data[i]).isdigit())
    data[k] = ord("1") if data[k] != ord("1") else ord("2")
    path.write_bytes(bytes(data))


def test_a_trajectory_changed_before_a_checkpoint_is_not_carried_on_from(tmp_path):
    """The checkpoints hold the CRC-32 of the trajectory they end: frames damaged after the previous
    checkpoint's end make the run resume from that one and write them again (the uninterrupted run's
    trajectory, byte for byte); frames damaged before it leave no checkpoint to resume from, and the
    refusal says what to do; without the file the run resumes with a warning."""
    from sskt.dem.run import checkpoint as ckpt
    from sskt.dem.run.checkpoint import CheckpointError

    case = case_from_dict({**BASE, "output": {"checkpoint_every": 0.001, "trajectory_every": 0.0005}})
    run(case, out=tmp_path / "full", progress=False)
    expected = (tmp_path / "full" / "trajectory.dump").read_bytes()
    ends = {}
    for tag in ("tail", "head"):
        part = tmp_path / tag
        run(case, out=part, progress=False, stop_after_steps=1560)
        ends = {name: ckpt._read(part / name, None, None).meta["trajectory_bytes"]
                for name in (ckpt.CURRENT, ckpt.PREVIOUS)}
        assert 0 < ends[ckpt.PREVIOUS] < ends[ckpt.CURRENT]
    _damage_a_digit(tmp_path / "tail" / "trajectory.dump", ends[ckpt.PREVIOUS], ends[ckpt.CURRENT])
    with pytest.warns(UserWarning, match="not the frames the run had written"):
        run(None, resume=tmp_path / "tail", progress=False)
    assert (tmp_path / "tail" / "trajectory.dump").read_bytes() == expected

    _damage_a_digit(tmp_path / "head" / "trajectory.dump", 0, ends[ckpt.PREVIOUS])
    with pytest.raises(CheckpointError, match="move the file aside to resume without the frames"):
        run(None, resume=tmp_path / "head", progress=False)
    (tmp_path / "head" / "trajectory.dump").rename(tmp_path / "damaged.dump")
    with pytest.warns(UserWarning, match="frames up to step 1280 are missing"):
        res = run(None, resume=tmp_path / "head", progress=False)
    assert np.array_equal(res.state.x, State.load(tmp_path / "full" / "checkpoint.npz").x)


def test_resumed_run_prunes_its_list_as_the_uninterrupted_one(tmp_path):
    """Stiff frictional particles, lists that last long enough to be pruned: the checkpoint keeps the
    pruning's state, so the resumed run prunes when the uninterrupted one does (the same counts in the
    summary), besides giving the same series and state bit for bit."""
    data = {**BASE, "material": {**BASE["material"], "mu": 0.5}, "initial": {"T_k": 2e-4},
            "run": {"duration": 0.006, "sample_every_steps": 100}, "output": {"checkpoint_every": 0.0015}}
    case = case_from_dict(data)
    full = run(case, out=tmp_path / "full", progress=False)
    assert full.summary["run"]["list_prunes"] > 20 and full.summary["run"]["list_builds"] >= 3
    part = run(case, out=tmp_path / "part", progress=False, stop_after_steps=case.n_steps * 2 // 3)
    assert part.summary["run"]["stopped_early"]
    resumed = run(None, resume=tmp_path / "part", progress=False)
    for key in ("list_builds", "list_prunes", "steps"):
        assert resumed.summary["run"][key] == full.summary["run"][key], key
    for c in full.series.columns:
        assert np.array_equal(full.series[c], resumed.series[c], equal_nan=True), c
    assert np.array_equal(full.state.x, resumed.state.x) and np.array_equal(full.state.omega, resumed.state.omega)


def test_run_writes_the_contract_files(tmp_path):
    data = {**BASE, "output": {"trajectory_every": 0.002, "trajectory_format": "xyz", "contact_histogram": True}}
    case_file = write_case(tmp_path / "c.toml", data)
    rc = main(["dem", "run", str(case_file), "--out", str(tmp_path / "o"), "--threads", "1", "--quiet"])
    assert rc == 0
    o = tmp_path / "o"
    for name in ("series.csv", "case.resolved.toml", "summary.json", "run.log", "checkpoint.npz",
                 "trajectory.xyz", "contact_durations.csv"):
        assert (o / name).is_file(), name
    header = (o / "series.csv").read_text().splitlines()[0].split(",")
    assert tuple(header[: len(SERIES_COLUMNS)]) == SERIES_COLUMNS
    s = Series.read_csv(o / "series.csv")
    assert s["t"][0] == 0.0 and len(s) == -(-load_case(o / "case.resolved.toml").n_steps // 40) + 1
    # the resolved case loads back to the same case
    assert load_case(o / "case.resolved.toml").to_dict() == case_from_dict(data).to_dict()
    first = (o / "trajectory.xyz").read_text().splitlines()
    assert first[0].strip() == "600" and "Lattice=" in first[1]
    # the contact-duration histogram is plain numbers (no NumPy reprs such as np.float64(0.05))
    hist = np.loadtxt(o / "contact_durations.csv", delimiter=",", skiprows=1)
    assert hist.ndim == 2 and hist.shape[1] == 3 and np.all(hist[1:, 0] == hist[:-1, 1])
    assert np.all(hist[:, 2] == np.round(hist[:, 2])) and hist[:, 2].sum() > 0
    # bins of t_c/20; the last one counts every contact of 3 t_c or longer, so its upper edge is inf
    assert hist[-1, 0] == 3.0 and hist[-1, 1] == np.inf and np.allclose(np.diff(hist[:-1, 0]), 0.05)


@pytest.mark.parametrize(
    "patch, words",
    [
        ({"material": {**BASE["material"], "e": 1.5}}, "[material] e"),
        ({"system": {**BASE["system"], "phi": 0.7}}, "[system] phi"),
        ({"system": {**BASE["system"], "colour": 1}}, "unknown key"),
        ({"run": {"duration": 0.01, "dt_per_contact": 0.5}}, "[run] dt_per_contact"),
        ({"initial": {}}, "[initial] T_k"),
        # a box narrower than twice the list cutoff; the message names the smallest N that fits
        ({"system": {**BASE["system"], "n_particles": 6, "phi": 0.3}}, "use n_particles >= 7"),
        # a box so small that the packing jams below phi_J: a clear error, not a traceback
        ({"system": {**BASE["system"], "n_particles": 14, "phi": 0.62, "seed": 4}}, "could not pack n_particles = 14"),
    ],
)
def test_invalid_case_gives_one_line_error(tmp_path, capsys, patch, words):
    case_file = write_case(tmp_path / "bad.toml", {**BASE, **patch})
    rc = main(["dem", "run", str(case_file), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert words in err
    assert len(err.strip().splitlines()) == 1


def test_coarse_time_step_warns(tmp_path, capsys):
    with pytest.warns(UserWarning, match="dt_per_contact"):
        case_from_dict({**BASE, "run": {"duration": 0.01, "dt_per_contact": 10}})
    # the CLI shows it as one line, without a source path or code line
    case_file = write_case(tmp_path / "coarse.toml", {**BASE, "run": {"duration": 1e-4, "dt_per_contact": 10}})
    assert main(["dem", "run", str(case_file), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "dt_per_contact" in line]
    assert len(err) == 1 and err[0].startswith("sskt: warning:") and ".py:" not in err[0]


def test_a_too_coarse_step_for_the_speeds_is_a_one_line_error(tmp_path, capsys):
    """Particles that cross the skin between two list builds lose contacts: the run stops with a
    message that says so and what to change (exit 1), not with a traceback. A skin that typical pairs
    cross in a step, and an initial temperature the step cannot resolve at all, are refused before the
    first step (exit 2). At skin 0.026 d typical pairs (2 √(3 T_k) Δt = 0.025 d a step) stay listed, and a
    fast one leaves the list at step 159."""
    case_file = write_case(tmp_path / "thin.toml", {**BASE, "initial": {"T_k": 20.0}, "neighbor": {"skin": 0.002}})
    rc = main(["dem", "run", str(case_file), "--out", str(tmp_path / "o0"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "[neighbor] skin" in err[0] and "must be more than" in err[0]
    case_file = write_case(tmp_path / "hot.toml", {**BASE, "initial": {"T_k": 20.0}, "neighbor": {"skin": 0.026}})
    rc = main(["dem", "run", str(case_file), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1
    assert len(err) == 1 and err[0].startswith("sskt: error:")
    assert "time step is too coarse" in err[0] and "dt_per_contact" in err[0]
    case_file = write_case(tmp_path / "hotter.toml", {**BASE, "initial": {"T_k": 1e5}})
    rc = main(["dem", "run", str(case_file), "--out", str(tmp_path / "o2"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "[initial] T_k = 1e+05" in err[0] and "must be below" in err[0]


def test_cli_errors_for_missing_file_and_resume(tmp_path, capsys):
    assert main(["dem", "run", str(tmp_path / "nope.toml")]) == 2
    assert main(["dem", "run", "--resume", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("sskt: error:") for line in err)


def test_example_cases_load():
    from pathlib import Path

    files = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))
    assert files
    for f in files:
        case = load_case(f)
        assert case.n_steps > 0


def test_skin_hint_thresholds():
    from sskt.dem.run.common import skin_hint

    assert "larger [neighbor] skin" in skin_hint(300, 100, 0.1)  # 3 steps per build
    assert skin_hint(300, 10, 0.1) is None  # 30 steps per build: fine
    assert "smaller [neighbor] skin" in skin_hint(2000, 4, 0.5)  # 500 steps per build at 0.5 d
    assert skin_hint(2000, 4, 0.1) is None  # the default skin is never called too large
    assert skin_hint(100, 50, 0.1) is None  # too short a run to judge


def test_run_log_suggests_a_larger_skin_when_list_builds_dominate(tmp_path, capsys):
    """A dilute, hot gas rebuilds its list every few steps at the default skin: run.log and the
    CLI (one line on stderr) say so; the moderate case (about 30 steps per build) gets no note."""
    import json

    from sskt import Material
    from sskt.theory.scales import T_k_for_tc_over_tf

    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=0.75)
    hot = {**BASE, "material": mat.as_dict(), "system": {"n_particles": 800, "phi": 0.076, "seed": 2},
           "initial": {"T_k": T_k_for_tc_over_tf(mat, 0.076, 0.18)},
           "run": {"duration": 300 * mat.contact_time / 50, "sample_every_steps": 100}}
    out = tmp_path / "hot"
    assert main(["dem", "run", str(write_case(tmp_path / "hot.toml", hot)), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["steps"] / summary["run"]["list_builds"] < 12
    notes = [ln for ln in capsys.readouterr().err.splitlines() if "larger [neighbor] skin" in ln]
    assert len(notes) == 1 and notes[0].startswith("sskt: note:")
    assert "larger [neighbor] skin" in (out / "run.log").read_text()
    calm = {**BASE, "run": {"duration": 300 * mat.contact_time / 50, "sample_every_steps": 100}}
    assert not any("skin" in line for line in run(case_from_dict(calm), progress=False).log)
