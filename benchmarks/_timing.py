"""Timing helpers shared by the benchmark scripts (``bench_dem.py``, ``bench_dem_shear.py``).

The scripts import this module by name: ``benchmarks/`` is on ``sys.path`` when a script there runs.
"""

from __future__ import annotations

import time


def timed_steps(eng, steps: int, measure=None) -> tuple[float, float]:
    """Wall and CPU seconds of ``steps`` steps of ``eng`` in blocks of 100 (the reference case's sampling
    interval), calling ``measure(eng)`` and taking the events after each block unless ``measure`` is None."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    done = 0
    while done < steps:
        k = min(100, steps - done)
        eng.advance(k)
        done += k
        if measure is not None:
            measure(eng)
            eng.take_events()
    return time.perf_counter() - t0, time.process_time() - c0
