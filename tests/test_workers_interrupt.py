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
