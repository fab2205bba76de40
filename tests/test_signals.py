"""Ctrl-C and SIGTERM at any moment of a command: one line, exit 130 or 143, no traceback; a run
interrupted so keeps its checkpoint and releases its folder; a sweep whose parent dies leaves no
worker behind."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

# the signal sent to itself as soon as the command imports MODULE: an interruption inside the imports
DURING_IMPORT = '''
import os, runpy, signal, sys

class Trigger:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r}:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.{sig})
        return None

sys.meta_path.insert(0, Trigger())
sys.argv = ["sskt", "predict", "--d", "1e-3", "--rho", "2500", "--k", "1e3", "--e", "0.9", "--phi", "0.3",
            "--T-k", "1e-2"]
runpy.run_module("sskt", run_name="__main__", alter_sys=True)
'''

# as DURING_IMPORT, but the interruption is raised inside code run by exec of a string (as dataclasses,
# Numba and pydantic make functions); run with python -m, as `python -m sskt` is, CPython ends such a
# process by SIGINT after it unless the command clears that (sskt._entry)
DURING_EXEC = DURING_IMPORT.replace(
    "os.kill(os.getpid(), signal.{sig})",
    "exec('import os, signal\\nos.kill(os.getpid(), signal.{sig})\\nfor _ in range(1000): pass')")

CASE = '''
[material]
d = 1e-3
rho = 2500.0
k = 1000.0
e = 0.9

[system]
n_particles = 200
phi = 0.3
seed = 1

[initial]
T_k = 0.01

[run]
duration = {duration}
sample_every = 0.005

[output]
checkpoint_every = 0.01
trajectory_every = 0.0
'''

SWEEP = '''
[sweep]
folder = {folder!r}
workers = 1

[base]
case = "base.toml"

[grid]
"material.e" = [0.9, 0.8]
'''


def _default_signals() -> None:
    # a test run started in the background may have SIGINT ignored, which the child would inherit
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _sskt(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sskt", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals)


def _wait_for(cond, proc: subprocess.Popen, what: str, timeout: float = 240) -> None:
    deadline = time.monotonic() + timeout  # the first run of a kernel compiles it
    while not cond():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, what
        time.sleep(0.1)


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("module, sig, line, code", [
    ("numpy", "SIGINT", "sskt: interrupted", 130),
    ("sskt.theory.models", "SIGINT", "sskt: interrupted", 130),
    ("sskt.theory.models", "SIGTERM", "sskt: terminated", 143),
])
def test_an_interruption_during_the_imports_is_one_line(module, sig, line, code):
    proc = subprocess.run([sys.executable, "-c", DURING_IMPORT.format(module=module, sig=sig)],
                          capture_output=True, text=True, timeout=120, preexec_fn=_default_signals)
    assert proc.returncode == code, proc.stderr
    assert proc.stderr == line + "\n"
    assert proc.stdout == ""


@pytest.mark.parametrize("module", ["numpy", "sskt.theory.models"])
def test_an_interruption_inside_an_exec_of_a_string_exits_130(tmp_path, module):
    (tmp_path / "interrupted_sskt.py").write_text(DURING_EXEC.format(module=module, sig="SIGINT"))
    proc = subprocess.run([sys.executable, "-m", "interrupted_sskt"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, preexec_fn=_default_signals)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr == "sskt: interrupted\n"


def test_sigterm_during_a_dem_run_ends_it_cleanly_and_it_resumes(tmp_path):
    (tmp_path / "c.toml").write_text(CASE.format(duration=0.3))
    out = tmp_path / "o"
    proc = _sskt("dem", "run", "c.toml", "--out", str(out), "--threads", "1", cwd=tmp_path)
    try:
        _wait_for(lambda: (out / "checkpoint.npz").exists(), proc, "the run wrote no checkpoint")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    assert err.endswith("\nsskt: terminated\n")  # the progress bar's line ended before it
    assert not (out / ".sskt.lock").exists()
    assert not (out / "summary.json").exists()
    rc = subprocess.run([sys.executable, "-m", "sskt", "dem", "run", "--resume", str(out), "--threads", "1",
                         "--quiet"], capture_output=True, text=True, timeout=300)
    assert rc.returncode == 0, rc.stderr
    assert (out / "summary.json").is_file()


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_sweep_whose_parent_ends_leaves_no_worker_and_runs_again(tmp_path, sig):
    (tmp_path / "base.toml").write_text(CASE.format(duration=0.2))
    runs = tmp_path / "runs"
    (tmp_path / "sw.toml").write_text(SWEEP.format(folder=str(runs)))
    proc = _sskt("dem", "sweep", "sw.toml", cwd=tmp_path)
    try:
        _wait_for(lambda: bool(list(runs.glob("*/checkpoint.npz"))), proc, "no case wrote a checkpoint")
        workers = _children(proc.pid)
        assert workers
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        deadline = time.monotonic() + 10
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not [pid for pid in workers if _alive(pid)], "a worker outlived the sweep"
    finally:
        if proc.poll() is None:
            proc.kill()
    if sig == signal.SIGTERM:
        assert proc.returncode == 143, err
        assert err.endswith("sskt: terminated\n") and "Traceback" not in err
    # killed or not, nothing is left for Python's resource tracker to warn of after the command ended
    assert "leaked" not in err and "resource_tracker" not in err, err
    assert not list(runs.glob("*/.sskt.lock"))  # the interrupted case released its folder
    again = subprocess.run([sys.executable, "-m", "sskt", "dem", "sweep", "sw.toml"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    rows = (runs / "summary.csv").read_text().splitlines()[1:]
    assert len(rows) == 2 and all(row.split(",")[1] == "done" for row in rows), rows
