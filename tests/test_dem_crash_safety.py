"""Runs that lose nothing: kill -9 at every kind of moment and resume; locked folders; checked checkpoints.

The kill tests drive the CLI in child processes. ``SSKT_TEST_IO=kill=LABEL#K`` makes a run SIGKILL
itself right after the K-th file operation called LABEL (see :func:`sskt.dem.run.files.io_point`), so
each gap between two file operations of a checkpoint (temporary file written and fsynced → previous
checkpoint kept → new one renamed into place → folder fsynced), of the series, of the trajectory and
of the final files is hit on purpose, in the periodic, sheared and frictional runners. After the
last resume, ``series.csv``, the trajectory, ``velocity_profile.csv``/``contact_durations.csv`` and
``summary.json`` must equal the uninterrupted run's byte for byte; of ``summary.json`` only the
fields that measure the process itself are left out: ``run.wall_s``, ``run.particle_steps_per_s``
and ``provenance.created``.
"""

from __future__ import annotations

import json
import os
import random
import resource
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sskt.cli import main
from sskt.dem import case_from_dict, run
from sskt.dem.run import files as dem_files
from sskt.dem.run.files import LOCK_NAME

BASE = {
    "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
    "system": {"n_particles": 250, "phi": 0.3, "seed": 3},
    "initial": {"T_k": 0.05},
    "run": {"duration": 0.004, "sample_every_steps": 40},
    "output": {"checkpoint_every": 0.0005, "trajectory_every": 0.0005, "contact_histogram": True},
}
SHEARED = {
    "material": {"d": 1e-3, "rho": 2500.0, "k_star": 1e4, "e": 0.8},
    "system": {"n_particles": 250, "phi": 0.45, "seed": 5},
    "initial": {"T_k": 1e-4},
    "flow": {"kind": "shear", "shear_rate": 10.0},
    "run": {"strain": 0.5, "sample_every_steps": 20, "dt_per_contact": 25},
    "output": {"checkpoint_every": 0.006, "trajectory_every": 0.01, "trajectory_format": "xyz"},
}
FRICTIONAL = {**SHEARED, "material": {**SHEARED["material"], "mu": 0.5}, "system": {**SHEARED["system"], "seed": 6}}
CASES = {"periodic": BASE, "sheared": SHEARED, "frictional": FRICTIONAL}

#: Summary fields that measure the process, not the run.
PROCESS_FIELDS = (("run", "wall_s"), ("run", "particle_steps_per_s"), ("provenance", "created"))
#: Files a run writes that must not depend on interruptions.
COMPARED = ("series.csv", "trajectory.dump", "trajectory.xyz", "velocity_profile.csv", "contact_durations.csv")


def write_case(path, data):
    import tomli_w

    path.write_text(tomli_w.dumps(data))
    return path


def cli(*args, env=None, timeout=300, **kw):
    """``sskt ...`` in a child process."""
    full = {k: v for k, v in os.environ.items() if k != "SSKT_TEST_IO"}
    return subprocess.run([sys.executable, "-m", "sskt", *args], env={**full, **(env or {})}, capture_output=True, text=True,
                          timeout=timeout, **kw)


def killed_at(point, *args):
    """Run the CLI and SIGKILL it right after file operation ``point`` ("LABEL#K")."""
    res = cli(*args, "--threads", "1", "--quiet", env={"SSKT_TEST_IO": f"kill={point}"})
    assert res.returncode == -signal.SIGKILL, (point, res.returncode, res.stderr)
    return res


def summary_without_process_fields(path):
    s = json.loads(path.read_text())
    for sec, key in PROCESS_FIELDS:
        s[sec].pop(key)
    return s


def assert_same_run(ref, out):
    for name in COMPARED:
        assert (ref / name).is_file() == (out / name).is_file(), name
        if (ref / name).is_file():
            assert (ref / name).read_bytes() == (out / name).read_bytes(), name
    assert summary_without_process_fields(ref / "summary.json") == summary_without_process_fields(out / "summary.json")
    assert not list(out.glob("*.tmp")), "temporary file left behind"
    assert not (out / LOCK_NAME).exists()


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """The uninterrupted run of each case (same CLI, in this process)."""
    root = tmp_path_factory.mktemp("ref")
    out = {}
    for name, data in CASES.items():
        case = write_case(root / f"{name}.toml", data)
        assert main(["dem", "run", str(case), "--out", str(root / name), "--threads", "1", "--quiet"]) == 0
        out[name] = (case, root / name)
    return out


# kill points: (fresh start or resume, "LABEL#K"); the comment says which gap each one hits
FULL_CHAIN = [
    ("fresh", "series#3"),                     # mid-run, before any checkpoint
    ("fresh", "checkpoint:written#1"),         # first checkpoint: temporary written, not yet in place
    ("fresh", "checkpoint:replaced#1"),        # first checkpoint in place, folder not yet fsynced
    ("resume", "series:truncated#1"),          # during the resume itself, after cutting the series back
    ("resume", "checkpoint:written#1"),        # next checkpoint written, the previous one still current
    ("resume", "checkpoint:previous-kept#1"),  # between the two renames: only checkpoint.prev.npz
    ("resume", "checkpoint:folder-synced#1"),  # just after a complete checkpoint
    ("resume", "trajectory#1"),                # a frame appended after the checkpoint
    ("resume", "series#2"),                    # a row appended after the checkpoint
    ("resume", "summary.json:written#1"),      # final checkpoint and files done, summary not in place
]
SHORT_CHAIN = [
    ("fresh", "checkpoint:replaced#1"),
    ("resume", "checkpoint:written#1"),
    ("resume", "checkpoint:previous-kept#1"),
    ("resume", "checkpoint:folder-synced#1"),
    ("resume", "series#2"),
    ("resume", "summary.json:written#1"),
]


@pytest.mark.parametrize("name", ["periodic", "sheared", "frictional"])
def test_kill_at_every_kind_of_moment_then_resume(tmp_path, references, name):
    case, ref = references[name]
    out = tmp_path / "o"
    chain = FULL_CHAIN if name == "periodic" else SHORT_CHAIN
    for how, point in chain:
        args = ("dem", "run", str(case), "--out", str(out)) if how == "fresh" else ("dem", "run", "--resume", str(out))
        killed_at(point, *args)
        if point == "series#3":  # killed before the first checkpoint: nothing to resume, one clear line
            res = cli("dem", "run", "--resume", str(out), "--quiet")
            assert res.returncode == 1 and "no checkpoint in" in res.stderr
            assert len(res.stderr.strip().splitlines()) == 1
        if point == "checkpoint:previous-kept#1":  # the next resume says which checkpoint it falls back to
            res = cli("dem", "run", "--resume", str(out), "--threads", "1", "--quiet",
                      env={"SSKT_TEST_IO": "kill=checkpoint:written#1"})
            assert "checkpoint.npz does not exist" in res.stderr and "checkpoint.prev.npz" in res.stderr
    res = cli("dem", "run", "--resume", str(out), "--threads", "1", "--quiet")
    assert res.returncode == 0, res.stderr
    assert_same_run(ref, out)
    # resuming a finished run changes nothing and says so
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    res = cli("dem", "run", "--resume", str(out), "--quiet")
    assert res.returncode == 0 and "finished" in res.stdout
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_kill_at_random_moments(tmp_path, references):
    """Two kill -9 at random wall-clock moments (seeded), then resume to the end."""
    case, ref = references["periodic"]
    out = tmp_path / "o"
    rng = random.Random(15)
    env = {k: v for k, v in os.environ.items() if k != "SSKT_TEST_IO"}

    def args():
        if (out / "checkpoint.npz").exists() or (out / "checkpoint.prev.npz").exists():
            return ["--resume", str(out)]
        return [str(case), "--out", str(out)]

    for delay in (rng.uniform(0.5, 2.5), rng.uniform(0.2, 1.5)):
        proc = subprocess.Popen([sys.executable, "-m", "sskt", "dem", "run", *args(), "--threads", "1", "--quiet"],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    args = args()
    res = cli("dem", "run", *args, "--threads", "1", "--quiet")
    assert res.returncode == 0, res.stderr
    assert_same_run(ref, out)


# ---------------------------------------------------------------------------------------- checkpoints
@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A periodic run stopped after several checkpoints (checkpoint.npz and checkpoint.prev.npz there)."""
    root = tmp_path_factory.mktemp("stopped")
    data = {**BASE, "output": {"checkpoint_every": 0.0005}}
    case = case_from_dict(data)
    full = run(case, out=root / "full", progress=False, threads=1)
    run(case, out=root / "part", progress=False, threads=1, stop_after_steps=1000)
    return case, full, root / "part"


def copy_folder(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize("damage", ["truncated", "flipped byte", "not a zip", "foreign"])
def test_a_bad_checkpoint_is_named_and_the_previous_one_is_used(tmp_path, interrupted, damage):
    case, full, part = interrupted
    out = copy_folder(part, tmp_path / "o")
    ck = out / "checkpoint.npz"
    raw = ck.read_bytes()
    if damage == "truncated":
        ck.write_bytes(raw[: len(raw) // 2])
    elif damage == "flipped byte":
        i = len(raw) // 3
        ck.write_bytes(raw[:i] + bytes([raw[i] ^ 0xFF]) + raw[i + 1:])
    elif damage == "not a zip":
        ck.write_text("hello")
    else:  # the checkpoint of another case (e = 0.8)
        other = case_from_dict({**BASE, "material": {**BASE["material"], "e": 0.8},
                                "output": {"checkpoint_every": 0.0005}})
        run(other, out=tmp_path / "other", progress=False, threads=1, stop_after_steps=1000)
        ck.write_bytes((tmp_path / "other" / "checkpoint.npz").read_bytes())
    with pytest.warns(UserWarning) as rec:
        res = run(None, resume=out, progress=False, threads=1)
    msg = " ".join(str(w.message) for w in rec)
    assert str(ck) in msg and "checkpoint.prev.npz" in msg
    assert ("another case" if damage == "foreign" else "torn or corrupt") in msg
    for c in full.series.columns:
        assert np.array_equal(full.series[c], res.series[c], equal_nan=True), c
    assert (out / "series.csv").read_bytes() == full.series.csv_text().encode()


def test_a_bad_checkpoint_is_not_kept_as_the_previous_one(tmp_path, interrupted):
    # resumed from checkpoint.prev.npz, the run's next checkpoint must not keep the bad checkpoint.npz as the
    # previous one: killed between that checkpoint's two renames, the folder still holds a good checkpoint
    case, full, part = interrupted
    out = copy_folder(part, tmp_path / "o")
    ck = out / "checkpoint.npz"
    ck.write_bytes(ck.read_bytes()[:100])
    killed_at("checkpoint:previous-kept#1", "dem", "run", "--resume", str(out))
    res = cli("dem", "run", "--resume", str(out), "--threads", "1", "--quiet")
    assert res.returncode == 0, res.stderr
    assert (out / "series.csv").read_bytes() == full.series.csv_text().encode()


def test_no_good_checkpoint_is_one_line_naming_the_files(tmp_path, interrupted, capsys):
    _, _, part = interrupted
    out = copy_folder(part, tmp_path / "o")
    (out / "checkpoint.npz").write_bytes(b"PK\x03\x04 torn")
    (out / "checkpoint.prev.npz").write_bytes((out / "checkpoint.prev.npz").read_bytes()[:100])
    assert main(["dem", "run", "--resume", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "checkpoint.npz" in err[0] and "checkpoint.prev.npz" in err[0]


def test_resume_checks_the_case_file_it_is_given(tmp_path, interrupted, capsys):
    case, _, part = interrupted
    out = copy_folder(part, tmp_path / "o")
    other = write_case(tmp_path / "other.toml", {**BASE, "material": {**BASE["material"], "e": 0.8}})
    assert main(["dem", "run", str(other), "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "[material] e (0.8 vs 0.9)" in err and len(err.strip().splitlines()) == 1
    # the same case (another folder and thread count are not a difference) resumes
    same = write_case(tmp_path / "same.toml", {**BASE, "output": {"checkpoint_every": 0.0005, "folder": "x"},
                                               "neighbor": {"threads": 1}})
    assert main(["dem", "run", str(same), "--resume", str(out), "--quiet"]) == 0


# ---------------------------------------------------------------------------------------- folder lock
HOLD = "import sys, time; from sskt.dem.run.files import FolderLock; FolderLock(sys.argv[1]); print('held', flush=True); time.sleep(120)"


def test_a_second_run_into_a_busy_folder_is_refused(tmp_path, capsys):
    case = write_case(tmp_path / "c.toml", {**BASE, "run": {"duration": 0.0005}, "output": {}})
    out = tmp_path / "o"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert main(["dem", "run", str(case), "--out", str(out), "--quiet"]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(out) in err[0] and f"pid {holder.pid}" in err[0]
        assert not (out / "series.csv").exists()
    finally:
        holder.kill()
        holder.wait()
    # the holder died: its lock file is left, but it no longer blocks
    assert (out / LOCK_NAME).exists()
    assert main(["dem", "run", str(case), "--out", str(out), "--quiet"]) == 0
    assert not (out / LOCK_NAME).exists()


def test_nested_runs_into_one_folder_conflict_in_one_process(tmp_path):
    from sskt.dem.run.files import FolderBusy, FolderLock

    with FolderLock(tmp_path):
        with pytest.raises(FolderBusy, match=f"pid {os.getpid()}"):
            run(case_from_dict({**BASE, "output": {}}), out=tmp_path, progress=False)


# ---------------------------------------------------------------------------------------- full disk
def test_a_full_disk_is_one_line_and_leaves_the_data_intact(tmp_path):
    """A real OS error: the file-size limit (RLIMIT_FSIZE) makes the first checkpoint's write fail."""
    case = write_case(tmp_path / "c.toml", {**BASE, "output": {"checkpoint_every": 0.001}})
    out = tmp_path / "o"

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    res = cli("dem", "run", str(case), "--out", str(out), "--threads", "1", "--quiet", preexec_fn=limit)
    err = res.stderr.strip().splitlines()
    assert res.returncode == 1 and len(err) == 1, res.stderr
    assert f"cannot write {out / 'checkpoint.npz'}" in err[0]
    assert not list(out.glob("*.tmp")) and not (out / "checkpoint.npz").exists()
    lines = (out / "series.csv").read_text().splitlines()
    assert len(lines) > 3 and all(len(row.split(",")) == len(lines[0].split(",")) for row in lines[2:])


def test_a_failed_series_write_cuts_the_file_back_to_whole_rows(tmp_path, monkeypatch):
    monkeypatch.setenv("SSKT_TEST_IO", "fail=series#5")
    dem_files._counts.clear()
    with pytest.raises(dem_files.OutputError, match="cannot write .*series.csv"):
        run(case_from_dict({**BASE, "output": {}}), out=tmp_path, progress=False, threads=1)
    lines = (tmp_path / "series.csv").read_text().splitlines()
    assert len(lines) == 2 + 4  # header, units line and the four rows written before
    assert not (tmp_path / LOCK_NAME).exists()


# ---------------------------------------------------------------------------------------- outputs
def test_outputs_state_their_units_and_provenance(references):
    from sskt.dem import load_case
    from sskt.dem.run.columns import UNITS
    from sskt.provenance import case_hash

    for name, (_, ref) in references.items():
        s = json.loads((ref / "summary.json").read_text())
        prov = s["provenance"]
        assert prov["backend"]["name"] == "builtin" and prov["sskt"] and len(prov["case_hash"]) == 64
        assert prov["case_hash"] == case_hash(load_case(ref / "case.resolved.toml"))
        assert set(s["mean"]) <= set(s["units"]["columns"])
        assert s["units"]["columns"]["T_k"] == "m^2/s^2" and s["units"]["events.collision_rate"] == "1/s"
        text = (ref / "series.csv").read_text().splitlines()
        cols = text[0].split(",")
        assert text[1] == "# units: " + ",".join(UNITS[c] for c in cols)
        # numpy reads it with the header row as names (the units line is a comment)
        arr = np.genfromtxt(ref / "series.csv", delimiter=",", names=True)
        assert arr.dtype.names == tuple(cols) and len(arr) == len(text) - 2
        assert np.array_equal(np.loadtxt(ref / "series.csv", delimiter=",", skiprows=1)[:, 0], arr["t"])
        if name == "periodic":
            pd = pytest.importorskip("pandas")
            frame = pd.read_csv(ref / "series.csv", comment="#")
            assert list(frame.columns) == cols and len(frame) == len(text) - 2
