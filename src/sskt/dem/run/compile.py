"""Compile the engine's kernels ahead of the first run: ``sskt dem compile``.

The engine's kernels are compiled by Numba on first use, one specialization per boundary and
contact law (:mod:`sskt.dem.engine.simulate`), and cached on disk beside the package; each takes
under a minute from an empty cache (all four 2½–3½ minutes). Runs on one thread use serial twins of
the parallel kernels (:func:`sskt.dem.engine.specialize.serial_twin`), compiled apart: the kernels of
a combination for one thread and for several are two sets. :func:`compile_kernels` runs a tiny case
of each combination asked for (periodic or sheared, frictionless or frictional), on the threads
asked for, in this process, so the cache holds them all afterwards.

Numba's disk cache is not safe against two processes compiling the same kernel at the same time
(the index of one and the data of the other can end up side by side: a crash, or the wrong code,
on a later load; reported to Numba as "Cache causes Segmentation Faults when generated in
parallel"). So the kernels are compiled here, in one process, and
:func:`sskt.dem.run.sweep.run_sweep` calls this for the combinations of its cases before it starts
its worker processes; start concurrent runs of your own only after ``sskt dem compile``.
"""

from __future__ import annotations

import time
from typing import Callable, Iterable

from .combination import COMBINATIONS

def _tiny_case(sheared: bool, frictional: bool):
    from .case import case_from_dict

    mu = 0.5 if frictional else 0.0
    if sheared:
        data = {"material": {"d": 1e-3, "rho": 2500.0, "k_star": 1e4, "e": 0.7, "mu": mu},
                "system": {"n_particles": 300, "phi": 0.4, "seed": 1}, "initial": {"T_k": 1e-6},
                "run": {"strain": 0.05}, "flow": {"kind": "shear", "shear_rate": 10.0}}
    else:
        data = {"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.7, "mu": mu},
                "system": {"n_particles": 300, "phi": 0.3, "seed": 1}, "initial": {"T_k": 1e-4},
                "run": {"duration": 1e-3}}
    return case_from_dict(data)


def compile_kernels(names: Iterable[str] | None = None, log: Callable[[str], None] | None = None,
                    threads: int | None = None) -> dict[str, float]:
    """Compile (or load from the disk cache) the kernels of the named combinations (default: all
    four) by running a tiny case of each on ``threads`` Numba threads (default: all; 1 compiles the
    serial kernels of one-thread runs, more than 1 the parallel ones); returns the seconds each took."""
    from .runner import run

    names = list(COMBINATIONS) if names is None else list(dict.fromkeys(names))
    kind = "serial" if not runs_parallel(0 if threads is None else threads) else "parallel"
    out = {}
    for name in names:
        if name not in COMBINATIONS:
            raise ValueError(f"unknown kernel combination {name!r}: one of {', '.join(COMBINATIONS)}")
        t0 = time.perf_counter()
        run(_tiny_case(*COMBINATIONS[name]), progress=False, threads=threads)
        out[name] = time.perf_counter() - t0
        if log is not None:
            log(f"{name} ({kind}): {out[name]:.1f} s")
    return out


def runs_parallel(threads: int) -> bool:
    """Whether a run asking for ``threads`` Numba threads (0: all) gets more than one, and so runs the
    parallel kernels rather than their serial twins."""
    import numba

    avail = numba.config.NUMBA_NUM_THREADS
    return (avail if threads <= 0 else min(threads, avail)) > 1


def compile_for(cases: Iterable, log: Callable[[str], None] | None = None) -> None:
    """Compile the kernels that runs of ``cases`` need: the combination of each, serial or parallel
    as its ``[neighbor] threads`` asks (:func:`compile_kernels`)."""
    from .combination import combination

    for name, par in sorted({(combination(c), runs_parallel(c.neighbor.threads)) for c in cases}):
        compile_kernels([name], log, threads=0 if par else 1)
