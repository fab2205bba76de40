"""Checkpoints and states that are readable but wrong: refused with one line naming the file and the
fault (a resume falls back to the previous checkpoint), never run on silently or ended in a traceback."""

import json
import shutil

import numpy as np
import pytest

from sskt import ParameterError
from sskt.cli import main
from sskt.dem import case_from_dict, run

BASE = {
    "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
    "system": {"n_particles": 200, "phi": 0.3, "seed": 3},
    "initial": {"T_k": 0.05},
    "run": {"duration": 0.002, "sample_every_steps": 40},
    "output": {"checkpoint_every": 0.0005, "trajectory_every": 0.0005},
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """An uninterrupted run and the same run stopped after its second checkpoint."""
    root = tmp_path_factory.mktemp("ckpt")
    case = case_from_dict(BASE)
    run(case, out=root / "full", progress=False)
    part = run(case, out=root / "part", progress=False, stop_after_steps=700)
    assert part.summary["run"]["stopped_early"]
    return root


def edit(path, change=None, header=None):
    """Rewrite the checkpoint ``path`` with its members changed by ``change(d)`` and its header by ``header(meta)``."""
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    meta = json.loads(bytes(d["meta"]).decode())
    if change is not None:
        change(d)
    if header is not None:
        header(meta)
    d["meta"] = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8)
    np.savez(path, **d)


def _set(name, index, value):
    return lambda d: d[name].__setitem__(index, value)


def _duplicate_pair(d):
    d["state.contacts_ij"] = np.vstack([d["state.contacts_ij"], d["state.contacts_ij"][:1]])
    d["state.contacts_hist"] = np.vstack([d["state.contacts_hist"], d["state.contacts_hist"][:1]])


def _same_id(d):
    d["state.ids"][0] = d["state.ids"][1]


def _self_pair(d):
    d["state.contacts_ij"][0, 1] = d["state.contacts_ij"][0, 0]


FAULTS = {
    "x not finite": (_set("state.x", (5, 0), np.nan), None, "x of particle"),
    "x outside the box": (_set("state.x", (5, 0), 1.0), None, "outside the box"),
    "pair out of range": (_set("state.contacts_ij", (0, 1), 10**6), None, "outside 0..199"),
    "negative pair index": (_set("state.contacts_ij", (0, 1), -1), None, "outside 0..199"),
    "pair with itself": (_self_pair, None, "with itself"),
    "pair twice": (_duplicate_pair, None, "more than once"),
    "history not finite": (_set("state.contacts_hist", (0, 0), np.nan), None, "contacts_hist row 0"),
    "ids repeated": (_same_id, None, "more than one particle"),
    "n_touching short": (lambda d: d.__setitem__("state.n_touching", d["state.n_touching"][:-1]), None,
                         "n_touching has shape"),
    "force short": (lambda d: d.__setitem__("state.force", d["state.force"][:-1]), None, "force has shape"),
    "x as float32": (lambda d: d.__setitem__("state.x", d["state.x"].astype(np.float32)), None, "x is float32"),
    "pairs as floats": (lambda d: d.__setitem__("state.contacts_ij", d["state.contacts_ij"] + 0.5), None,
                        "contacts_ij is float64"),
    "start after the step": (None, lambda m: m.__setitem__("start_step", 5000), "disagree"),
    "time not of its step": (lambda d: d.__setitem__("state.t", np.float64(0.5)), None, "disagree"),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_a_wrong_checkpoint_is_refused_and_the_previous_one_resumes_the_run(runs, tmp_path, capsys, fault):
    change, header, words = FAULTS[fault]
    folder = tmp_path / "run"
    shutil.copytree(runs / "part", folder)
    edit(folder / "checkpoint.npz", change, header)
    assert main(["dem", "run", "--resume", str(folder), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert f"{folder / 'checkpoint.npz'}" in err and words in err and "resuming from the previous checkpoint" in err
    assert "Traceback" not in err
    for name in ("series.csv", "trajectory.dump"):
        assert (folder / name).read_bytes() == (runs / "full" / name).read_bytes(), name


def test_two_wrong_checkpoints_are_one_line_and_exit_1(runs, tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(runs / "part", folder)
    edit(folder / "checkpoint.npz", _same_id)
    edit(folder / "checkpoint.prev.npz", _set("state.contacts_hist", (0, 0), np.inf))
    before = (folder / "series.csv").read_bytes()
    assert main(["dem", "run", "--resume", str(folder), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no usable checkpoint" in err
    assert "checkpoint.npz: particle id" in err and "checkpoint.prev.npz: contacts_hist row 0" in err
    assert (folder / "series.csv").read_bytes() == before


@pytest.mark.parametrize("fault", ["pair out of range", "pair twice", "ids repeated", "history not finite"])
def test_a_given_state_whose_arrays_do_not_fit_is_refused_before_any_file(runs, tmp_path, fault):
    from sskt.dem.engine.state import State

    change, _, words = FAULTS[fault]
    path = tmp_path / "state.npz"
    shutil.copy(runs / "full" / "checkpoint.npz", path)
    edit(path, change)
    state = State.load(path)
    with pytest.raises(ParameterError, match=words):
        run(case_from_dict(BASE), state=state, out=tmp_path / "out", progress=False)
    assert not (tmp_path / "out" / "series.csv").exists()


def test_a_run_from_a_state_whose_time_is_not_a_whole_number_of_steps_resumes_bit_for_bit(runs, tmp_path):
    """t = t0 + step dt: the resumed run takes the t0 of the run it continues, not one recomputed from the
    checkpoint's rounded t."""
    from sskt.dem.engine.state import State

    state = State.load(runs / "full" / "checkpoint.npz")
    state.t = 0.00492  # here (t0 + 1884 dt) − 1884 dt is not t0 in floating point
    case = case_from_dict(BASE)
    full = run(case, state=state, out=tmp_path / "full", progress=False)
    run(case, state=state, out=tmp_path / "part", progress=False, stop_after_steps=state.step + 700)
    resumed = run(None, resume=tmp_path / "part", progress=False)
    for c in full.series.columns:
        assert np.array_equal(full.series[c], resumed.series[c], equal_nan=True), c
    for name in ("series.csv", "trajectory.dump"):
        assert (tmp_path / "part" / name).read_bytes() == (tmp_path / "full" / name).read_bytes(), name


def test_a_trajectory_cut_within_a_frame_before_a_resume_is_cut_back_to_its_last_whole_frame(runs, tmp_path, capsys):
    """A trajectory shorter than at the checkpoint goes on from its last whole frame: no part of a frame
    is left inside the file for a reader to stop at."""
    from sskt.dem.run.trajectory import frame_lines

    folder = tmp_path / "run"
    shutil.copytree(runs / "part", folder)
    path = folder / "trajectory.dump"
    cut = len((runs / "full" / "trajectory.dump").read_bytes()) // 3
    with open(path, "r+b") as fh:
        fh.truncate(cut)
    assert main(["dem", "run", "--resume", str(folder), "--quiet"]) == 0
    assert "a part of a frame at its end is dropped" in capsys.readouterr().err
    lines = path.read_text().splitlines()
    per = frame_lines("lammps", 200)
    assert len(lines) % per == 0
    assert all(lines[i] == "ITEM: TIME" and lines[i + 10].startswith("ITEM: ATOMS") for i in range(0, len(lines), per))
    full = (runs / "full" / "trajectory.dump").read_text()
    assert full.startswith("\n".join(lines[:per]) + "\n") and full.endswith("\n".join(lines[-per:]) + "\n")


def test_whole_frames_of_an_xyz_trajectory():
    from sskt.dem.run.trajectory import whole_frames

    frame = "2\ncomment\nX 1 0.1\nX 2 0.2\n"
    data = (frame * 3).encode()
    assert whole_frames(data, "xyz", 2) == data
    assert whole_frames(data[:-1], "xyz", 2) == (frame * 2).encode()
    assert whole_frames(data[:5], "xyz", 2) == b""


def test_a_case_resolved_toml_edited_before_a_resume_is_refused_naming_the_keys_that_changed(runs, tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(runs / "part", folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    toml = folder / "case.resolved.toml"
    toml.write_text(toml.read_text().replace("\ne = 0.9\n", "\ne = 0.8\n"))
    assert main(["dem", "run", "--resume", str(folder), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "belongs to another case: [material] e (0.9 vs 0.8)" in err
    for name in ("series.csv", "trajectory.dump", "checkpoint.npz", "checkpoint.prev.npz"):
        assert (folder / name).read_bytes() == before[name], name


def test_a_resume_with_another_particle_count_is_refused_naming_both_counts_before_any_file(runs, tmp_path, capsys):
    """A case file given beside --resume, or the run's own case.resolved.toml, edited to another
    [system] n_particles after a checkpoint: refused in one line naming both counts, every file as it was."""
    import tomli_w

    folder = tmp_path / "run"
    shutil.copytree(runs / "part", folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    edited = tmp_path / "case.toml"
    edited.write_text(tomli_w.dumps({**BASE, "system": {**BASE["system"], "n_particles": 300}}))
    assert main(["dem", "run", str(edited), "--resume", str(folder), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not the case of that run: [system] n_particles (300 vs 200)" in err, err
    toml = folder / "case.resolved.toml"
    toml.write_text(toml.read_text().replace("\nn_particles = 200\n", "\nn_particles = 300\n"))
    before["case.resolved.toml"] = toml.read_bytes()
    assert main(["dem", "run", "--resume", str(folder), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "belongs to another case: [system] n_particles (200 vs 300)" in err, err
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before


@pytest.mark.parametrize("key, value, words", [
    ("trajectory_bytes", 1000, "do not fall at the end of a frame"),
    ("trajectory_bytes", "abc", "not whole numbers"),
    ("series_bytes", "abc", "not whole numbers"),
    ("n_samples", -3, "not whole numbers"),
])
def test_a_checkpoint_header_with_wrong_counts_is_refused_and_the_previous_one_resumes(runs, tmp_path, capsys,
                                                                                       key, value, words):
    folder = tmp_path / "run"
    shutil.copytree(runs / "part", folder)
    edit(folder / "checkpoint.npz", header=lambda m: m.__setitem__(key, value))
    assert main(["dem", "run", "--resume", str(folder), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert words in err and "resuming from the previous checkpoint" in err
    for name in ("series.csv", "trajectory.dump"):
        assert (folder / name).read_bytes() == (runs / "full" / name).read_bytes(), name
