"""Independent runs in worker processes: the process pool of ``sskt dem sweep`` and ``sskt reproduce``.

The workers are spawned, not forked (no Numba thread pool or MPI state copied into them), ignore
Ctrl-C (the parent handles it: it notes what was unfinished, stops its own workers and re-raises;
they hold no named semaphore then, so none is left behind),
and each task's outcome reaches the parent as it ends, in the order the tasks end.

Start the workers only once the kernels their tasks need are in Numba's disk cache
(:func:`sskt.dem.run.compile.compile_kernels`): two processes compiling the same kernel at once can
leave a corrupt cache behind.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import threading
from typing import Any, Callable, Iterable

from tqdm import tqdm


def threads_per_worker(workers: int) -> int:
    """Numba threads for each of ``workers`` processes sharing this machine's CPUs (at least 1)."""
    return max(1, (os.cpu_count() or 1) // max(1, workers))


def _init_worker() -> None:
    """Set up a worker process: it leaves Ctrl-C to the parent, which records what was unfinished and
    stops it, and its progress bars lock with a thread lock.

    tqdm's default lock includes a multiprocessing lock, a named semaphore that the resource tracker
    is told of; a worker stopped by the parent never releases it, and the tracker then warns of a
    "leaked semaphore" at exit. The workers' bars share no lock with other processes, so a thread
    lock is all they need.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    tqdm.set_lock(threading.RLock())


def run_in_workers(fn: Callable[..., Any], tasks: Iterable[tuple], workers: int,
                   on_done: Callable[[int, Any, BaseException | None], None],
                   on_interrupt: Callable[[list[int]], None] | None = None) -> None:
    """Call ``fn(*task)`` for every task of ``tasks`` in ``workers`` spawned processes, started in the
    order given; ``i`` below is a task's place in that order.

    ``tasks`` may be a generator: each task is handed to the workers as soon as it is drawn, so work
    done between two tasks (compiling the kernels the next ones need, say) overlaps the runs already
    handed out. ``fn`` must be picklable (a module-level function). ``on_done(i, result, None)`` or
    ``on_done(i, None, error)`` is called in this process as each task ends (a task that raised, or
    whose worker died, does not stop the others). On Ctrl-C, ``on_interrupt`` gets the places of the
    tasks that had not ended; on Ctrl-C, or an error raised while drawing tasks, the workers are
    terminated and the exception raised again.
    """
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx, initializer=_init_worker)
    futures: dict[cf.Future, int] = {}
    try:
        for i, args in enumerate(tasks):
            futures[pool.submit(fn, *args)] = i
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
        for proc in procs:
            proc.join(timeout=10)
        pool.shutdown(wait=True)  # the pool is broken now; this only tidies up (no cancel: CPython 3.11 bug)
        raise
    pool.shutdown(wait=True)
