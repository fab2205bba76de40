"""Ctrl-C during runs in worker processes: the parent names the unfinished tasks, exits, and leaves
nothing behind for Python's resource tracker to clean up (no "leaked semaphore" warning)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

TASK = '''
import time
from pathlib import Path

from tqdm import tqdm


def task(folder, i):
    # as a run does: its progress bar (disabled in a worker) takes tqdm's lock
    with tqdm(total=1, disable=True):
        Path(folder, f"started{i}").touch()
        time.sleep(120)
'''

MAIN = '''
import sys

sys.path.insert(0, {folder!r})
from slow_task import task

from sskt.dem.run.workers import run_in_workers

if __name__ == "__main__":  # the spawned workers import this file too
    unfinished = []
    try:
        run_in_workers(task, [({folder!r}, i) for i in range(2)], 2, lambda i, result, error: None,
                       unfinished.extend)
    except KeyboardInterrupt:
        print("unfinished", sorted(unfinished))
        sys.exit(130)
'''


def _default_sigint() -> None:
    # a test run started in the background may have SIGINT ignored, which the child would inherit
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_stops_the_workers_and_leaves_no_semaphore(tmp_path):
    (tmp_path / "slow_task.py").write_text(TASK)
    script = tmp_path / "main.py"
    script.write_text(MAIN.format(folder=str(tmp_path)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 120
        while not all((tmp_path / f"started{i}").exists() for i in range(2)):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the workers did not start"
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "unfinished [0, 1]" in out
    assert "leaked" not in err, err


SLOW_IMPORT = '''
import os
import time
from pathlib import Path

# a worker importing this (as it unpickles the task) waits here, in its start-up, until told to go on
HERE = Path(__file__).parent
if os.environ.get("SSKT_TEST_WORKER"):
    (HERE / f"importing.{os.getpid()}").touch()
    while not (HERE / "go").exists():
        time.sleep(0.05)


def task(i):
    return i * 10
'''

SLOW_MAIN = '''
import os
import sys

sys.path.insert(0, {folder!r})
from slow_import import task

from sskt.dem.run.workers import run_in_workers

if __name__ == "__main__":
    os.environ["SSKT_TEST_WORKER"] = "1"  # the spawned workers inherit it; this process has imported already
    results = {{}}
    run_in_workers(task, [(i,) for i in range(2)], 1, lambda i, result, error: results.update({{i: (result, error)}}))
    print("results", sorted(results.items()))
'''


def test_ctrl_c_reaching_a_worker_while_it_starts_does_not_end_it(tmp_path):
    """Ctrl-C goes to the whole process group; a worker still importing when it comes ignores it."""
    (tmp_path / "slow_import.py").write_text(SLOW_IMPORT)
    script = tmp_path / "main.py"
    script.write_text(SLOW_MAIN.format(folder=str(tmp_path)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob("importing.*")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the worker did not start"
            time.sleep(0.05)
        worker = int(next(tmp_path.glob("importing.*")).suffix[1:])
        os.kill(worker, signal.SIGINT)  # the worker's share of a Ctrl-C, while it is starting
        (tmp_path / "go").touch()
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert proc.returncode == 0, err
    assert "results [(0, (0, None)), (1, (10, None))]" in out


DYING_TASK = '''
import os
import signal
import time


def task(i):
    if i == 1:
        os.kill(os.getpid(), signal.SIGKILL)  # as the kernel's out-of-memory killer does
    time.sleep(0.2)
    return i * 10
'''

DYING_MAIN = '''
import sys

sys.path.insert(0, {folder!r})
from dying_task import task

from sskt.dem.run.workers import run_in_workers

if __name__ == "__main__":
    results = {{}}
    run_in_workers(task, [(i,) for i in range(5)], 2, lambda i, result, error: results.update({{i: (result, error)}}))
    for i, (result, error) in sorted(results.items()):
        print(i, result, type(error).__name__ if error else None, error or "")
'''


def test_a_worker_that_dies_fails_its_own_task_alone(tmp_path):
    (tmp_path / "dying_task.py").write_text(DYING_TASK)
    script = tmp_path / "main.py"
    script.write_text(DYING_MAIN.format(folder=str(tmp_path)))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "0 0 None " and lines[2:] == ["2 20 None ", "3 30 None ", "4 40 None "], proc.stdout
    assert lines[1].startswith("1 None WorkerDied") and "SIGKILL" in lines[1], proc.stdout
