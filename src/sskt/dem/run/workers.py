"""Independent runs in worker processes: the process pool of ``sskt dem sweep`` and ``sskt reproduce``.

The workers are spawned, not forked (no Numba thread pool or MPI state copied into them), ignore
Ctrl-C (the parent handles it, and SIGTERM alike: it notes what was unfinished, stops its own workers
and re-raises; they hold no named semaphore then, so none is left behind),
and each task's outcome reaches the parent as it ends, in the order the tasks end. Each worker is a
process of its own running one task at a time (an executor of one, fed by a dispatching thread), so
a worker that dies (the out-of-memory killer, a crash) fails its own task alone and is replaced; the
other tasks go on.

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
import ctypes
import ctypes.util
import functools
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


#: The warning filter handed to Python's resource tracker (see :func:`_quiet_resource_tracker`).
TRACKER_FILTER = "ignore:resource_tracker:UserWarning"


def _quiet_resource_tracker() -> None:
    """Have the resource tracker, when it starts, not warn of "leaked semaphore objects".

    The executors' queues hold named semaphores that the tracker removes if this process dies
    without removing them itself (SIGKILL): it does the cleaning either way, but says so with a
    two-line warning on the terminal after the command has ended. The tracker is a new interpreter
    started with this one's ``-W`` options, so a filter added to them before it starts reaches it.
    """
    if TRACKER_FILTER not in sys.warnoptions:
        sys.warnoptions.append(TRACKER_FILTER)


class WorkerDied(RuntimeError):
    """The worker process running a task ended without a result (killed, out of memory, a crash)."""


def _how_it_ended(proc) -> str:
    """How a dead worker process ended, in words."""
    code = None
    if proc is not None:
        proc.join(timeout=STOP_GRACE_S)
        code = proc.exitcode
        # the executor's own thread may reap the process at the same moment (both waitpid it; the one that
        # loses gets no status and leaves the exit code unknown until the winner has stored it): ask again
        deadline = time.monotonic() + 1.0
        while code is None and time.monotonic() < deadline:
            time.sleep(0.01)
            code = proc.exitcode
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"killed by {name}" + (", out of memory?" if code == -signal.SIGKILL else "")
    return f"exit code {code}" if code is not None else "ended"


class _Slot:
    """One worker process (an executor of one) running one task at a time; a new one after it dies."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.pool: cf.ProcessPoolExecutor | None = None
        self.proc = None  # its process, once started
        self.task: int | None = None  # the task it runs (None: free)
        self.dead: list = []  # executors whose process died, shut down at the end

    def start(self) -> None:
        """Start its process, from the main thread, with Ctrl-C blocked meanwhile: a spawned process
        inherits the main thread's blocked signals (not another thread's), so a Ctrl-C sent to the
        process group while the worker still imports, before :func:`_init_worker` has it ignore
        SIGINT, does not end it with a traceback. The parent alone handles it."""
        pool = cf.ProcessPoolExecutor(max_workers=1, mp_context=self.ctx, initializer=_init_worker,
                                      initargs=(os.getpid(),))
        blocked = hasattr(signal, "pthread_sigmask")
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if blocked else None
        try:
            pool.submit(int)  # the pool starts its process now; the tasks then go to that one
            self.proc = next(iter((getattr(pool, "_processes", None) or {}).values()), None)
            self.pool = pool
        finally:
            if blocked:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)

    def submit(self, fn: Callable[..., Any], args: tuple, i: int) -> cf.Future:
        fut = self.pool.submit(_run_task, fn, args)
        self.task = i
        return fut


def run_in_workers(fn: Callable[..., Any], tasks: Iterable[tuple], workers: int,
                   on_done: Callable[[int, Any, BaseException | None], None],
                   on_interrupt: Callable[[list[int]], None] | None = None) -> None:
    """Call ``fn(*task)`` for every task of ``tasks`` in ``workers`` spawned processes, started in the
    order given; ``i`` below is a task's place in that order.

    ``tasks`` may be a generator: each task is queued as soon as it is drawn and handed to the
    first free worker, so work done between two tasks (compiling the kernels the next ones need, say)
    overlaps the runs already handed out. ``fn`` must be picklable (a module-level function).
    ``on_done(i, result, None)`` or ``on_done(i, None, error)`` is called in this process as each task
    ends (a task that raised does not stop the others). Each worker process runs one task at a time:
    one that dies (killed, out of memory, a crash) fails its own task alone, with
    :class:`WorkerDied` saying how it ended, and a new one takes its place. On Ctrl-C (or SIGTERM
    made an interruption: :class:`sskt._signals.Terminated`), ``on_interrupt`` gets the places of the
    tasks drawn that had not ended; on an interruption, or an error raised while drawing tasks, the
    workers are stopped (their tasks interrupted as by Ctrl-C, within :data:`STOP_GRACE_S` s, else
    killed) and the exception raised again. The workers end too when this process dies.
    """
    _quiet_resource_tracker()
    ctx = multiprocessing.get_context("spawn")
    slots = [_Slot(ctx) for _ in range(max(1, workers))]
    cond = threading.Condition()
    queued: list[tuple[int, tuple]] = []
    finished: list[tuple[_Slot, int, cf.Future, Any]] = []  # (slot, task, future, its process)
    state = {"stop": False, "error": None, "restart": False}

    def ended(slot: _Slot, i: int, proc, fut: cf.Future) -> None:  # in an executor's thread
        with cond:
            if isinstance(fut.exception(), cf.process.BrokenProcessPool):
                slot.dead.append(slot.pool)  # its process is gone: the next task starts a new one
                slot.pool = None
            slot.task = None
            finished.append((slot, i, fut, proc))
            cond.notify_all()

    def dispatch() -> None:  # hands queued tasks to free workers, while this process draws or waits
        try:
            with cond:
                while not state["stop"]:
                    for slot in slots:
                        if queued and slot.task is None and slot.pool is not None:
                            i, args = queued.pop(0)
                            try:
                                fut = slot.submit(fn, args, i)
                            except cf.process.BrokenProcessPool as exc:  # it died before this task began:
                                fut = cf.Future()  # the task fails (once: no loop over a worker that cannot start)
                                fut.set_exception(exc)
                                slot.dead.append(slot.pool)
                                slot.pool, slot.task = None, None
                                finished.append((slot, i, fut, slot.proc))
                                state["restart"] = True
                                continue
                            fut.add_done_callback(functools.partial(ended, slot, i, slot.proc))
                    if state["restart"]:
                        cond.notify_all()  # the main thread starts a new process
                    cond.wait()
        except BaseException as exc:  # noqa: BLE001  (raised again in the caller's thread)
            state["error"] = exc
            with cond:
                cond.notify_all()

    dispatcher = threading.Thread(target=dispatch, name="sskt-dispatch", daemon=True)
    drawn, n_ended, done_set = 0, 0, set()

    def report(block: bool) -> None:
        nonlocal n_ended
        with cond:
            if block and not finished and state["error"] is None and not state["restart"]:
                cond.wait(timeout=0.5)
            state["restart"] = False
            if state["error"] is not None:
                raise state["error"]
            items, finished[:] = list(finished), []
        for slot, i, fut, proc in items:
            n_ended += 1
            done_set.add(i)
            exc = fut.exception()
            if isinstance(exc, cf.process.BrokenProcessPool):
                on_done(i, None, WorkerDied(f"its worker process ended without a result ({_how_it_ended(proc)})"))
            elif exc is not None:
                on_done(i, None, exc)
            else:
                on_done(i, fut.result(), None)
        staff()

    def staff() -> None:
        """As many worker processes as there are tasks not ended, up to ``workers``: started lazily,
        and a new one for each that died, here in the main thread (see :meth:`_Slot.start`)."""
        with cond:
            idle = [slot for slot in slots if slot.pool is None]
            wanted = min(len(slots), drawn - n_ended) - (len(slots) - len(idle))
        for slot in idle[:max(0, wanted)]:
            slot.start()
        if wanted > 0:
            with cond:
                cond.notify_all()

    dispatcher.start()
    try:
        for i, args in enumerate(tasks):
            with cond:
                queued.append((i, args))
                drawn = i + 1
            staff()
            with cond:
                cond.notify_all()
            report(block=False)
        while n_ended < drawn:
            report(block=True)
    except BaseException as exc:
        with cond:
            state["stop"] = True
            cond.notify_all()
        dispatcher.join(timeout=STOP_GRACE_S)
        if isinstance(exc, KeyboardInterrupt) and on_interrupt is not None:
            on_interrupt([i for i in range(drawn) if i not in done_set])
        procs = [slot.proc for slot in slots if slot.proc is not None]
        for proc in procs:  # our own workers only: stop the tasks they were running
            if proc.is_alive():
                proc.terminate()
        deadline = time.monotonic() + STOP_GRACE_S
        for proc in procs:
            proc.join(timeout=max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=STOP_GRACE_S)
        for slot in slots:  # the pools are broken now; this only tidies up (no cancel: CPython 3.11 bug)
            for pool in [slot.pool, *slot.dead]:
                if pool is not None:
                    pool.shutdown(wait=True)
        raise
    with cond:
        state["stop"] = True
        cond.notify_all()
    dispatcher.join()
    for slot in slots:
        for pool in [slot.pool, *slot.dead]:
            if pool is not None:
                pool.shutdown(wait=True)
