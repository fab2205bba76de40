"""Independent runs in worker processes: the process pool of ``sskt dem sweep`` and ``sskt reproduce``.

The workers are spawned, not forked (no Numba thread pool or MPI state copied into them), ignore
Ctrl-C (the parent handles it, and SIGTERM alike: it notes what was unfinished, stops its own workers
and re-raises; they hold no named semaphore then, so none is left behind),
and each task's outcome reaches the parent as it ends, in the order the tasks end.

A worker is stopped with SIGTERM, by the parent or, when the parent dies (even by SIGKILL), by the
kernel (Linux's ``PR_SET_PDEATHSIG``; elsewhere a thread that watches the parent's pid). A task it
is running is then interrupted as by Ctrl-C (a run closes its files and releases its folder's
lock) and the worker exits; an idle worker exits at once.

Start the workers only once the kernels their tasks need are in Numba's disk cache
(:func:`sskt.dem.run.compile.compile_kernels`): two processes compiling the same kernel at once can
leave a corrupt cache behind.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import ctypes.util
import multiprocessing
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterable

from tqdm import tqdm

from ..._signals import TERMINATED_EXIT, Terminated

_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
#: Seconds between two looks at the parent's pid where the kernel cannot signal its death.
PARENT_POLL_S = 0.5
#: Seconds a stopped worker has to finish its interruption before it is killed.
STOP_GRACE_S = 10.0

_in_task = False  # in a worker: a task is running (SIGTERM interrupts it) or not (SIGTERM exits)


def threads_per_worker(workers: int) -> int:
    """Numba threads for each of ``workers`` processes sharing this machine's CPUs (at least 1)."""
    return max(1, (os.cpu_count() or 1) // max(1, workers))


def _on_sigterm(signum, frame) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if _in_task:
        raise Terminated()  # the task's own clean-up runs; _run_task then ends the worker
    _exit_worker()


def _exit_worker() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    os._exit(TERMINATED_EXIT)


def _die_with_parent(parent_pid: int) -> None:
    """Have SIGTERM sent to this process when the parent ``parent_pid`` dies."""
    libc_name = ctypes.util.find_library("c") if sys.platform.startswith("linux") else None
    armed = False
    if libc_name:
        try:
            armed = ctypes.CDLL(libc_name, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if not armed:
        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(PARENT_POLL_S)
            os.kill(os.getpid(), signal.SIGTERM)

        threading.Thread(target=watch, name="sskt-parent-watch", daemon=True).start()
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os.kill(os.getpid(), signal.SIGTERM)


def _run_task(fn: Callable[..., Any], args: tuple) -> Any:
    """``fn(*args)`` in a worker; SIGTERM meanwhile interrupts it as Ctrl-C would, then ends the worker."""
    global _in_task
    _in_task = True
    try:
        return fn(*args)
    except Terminated:
        _exit_worker()
    finally:
        _in_task = False


def _init_worker(parent_pid: int | None = None) -> None:
    """Set up a worker process: it leaves Ctrl-C to the parent, which records what was unfinished and
    stops it; SIGTERM (from the parent, or on the parent's death) stops it cleanly (see
    :func:`_run_task`); and its progress bars lock with a thread lock.

    tqdm's default lock includes a multiprocessing lock, a named semaphore that the resource tracker
    is told of; a worker stopped by the parent never releases it, and the tracker then warns of a
    "leaked semaphore" at exit. The workers' bars share no lock with other processes, so a thread
    lock is all they need.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)
    tqdm.set_lock(threading.RLock())
    if parent_pid is not None:
        _die_with_parent(parent_pid)


@contextlib.contextmanager
def _ctrl_c_held():
    """Hold Ctrl-C back (block SIGINT in this thread) meanwhile; a Ctrl-C that came is handled after.

    The pool starts its workers while a task is submitted. A spawned process inherits the blocked
    signal, so a Ctrl-C sent to the whole process group while a worker is still importing (before
    :func:`_init_worker` has it ignore SIGINT) does not end it with a traceback: the parent alone
    handles it.
    """
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def run_in_workers(fn: Callable[..., Any], tasks: Iterable[tuple], workers: int,
                   on_done: Callable[[int, Any, BaseException | None], None],
                   on_interrupt: Callable[[list[int]], None] | None = None) -> None:
    """Call ``fn(*task)`` for every task of ``tasks`` in ``workers`` spawned processes, started in the
    order given; ``i`` below is a task's place in that order.

    ``tasks`` may be a generator: each task is handed to the workers as soon as it is drawn, so work
    done between two tasks (compiling the kernels the next ones need, say) overlaps the runs already
    handed out. ``fn`` must be picklable (a module-level function). ``on_done(i, result, None)`` or
    ``on_done(i, None, error)`` is called in this process as each task ends (a task that raised, or
    whose worker died, does not stop the others). On Ctrl-C (or SIGTERM made an interruption:
    :class:`sskt._signals.Terminated`), ``on_interrupt`` gets the places of the tasks that had not
    ended; on an interruption, or an error raised while drawing tasks, the workers are stopped (their
    tasks interrupted as by Ctrl-C, within :data:`STOP_GRACE_S` s, else killed) and the exception
    raised again. The workers end too when this process dies.
    """
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx, initializer=_init_worker,
                                  initargs=(os.getpid(),))
    futures: dict[cf.Future, int] = {}
    try:
        for i, args in enumerate(tasks):
            with _ctrl_c_held():  # a worker started here ignores Ctrl-C from its first instruction
                futures[pool.submit(_run_task, fn, args)] = i
        for fut in cf.as_completed(futures):
            i = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001  (reported to the caller, the others go on)
                on_done(i, None, exc)
            else:
                on_done(i, result, None)
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt) and on_interrupt is not None:
            on_interrupt([i for fut, i in futures.items() if not fut.done()])
        procs = list((getattr(pool, "_processes", None) or {}).values())
        for proc in procs:  # our own workers only: stop the tasks they were running
            proc.terminate()
        deadline = time.monotonic() + STOP_GRACE_S
        for proc in procs:
            proc.join(timeout=max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=STOP_GRACE_S)
        pool.shutdown(wait=True)  # the pool is broken now; this only tidies up (no cancel: CPython 3.11 bug)
        raise
    pool.shutdown(wait=True)
