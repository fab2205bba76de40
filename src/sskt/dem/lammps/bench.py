"""Timing LAMMPS on a case: particle-steps per second of the run loop (setup excluded)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from ..run.case import Case
from . import deck as _deck
from . import parse as _parse
from .env import find_lammps
from .run import _run_executable

__all__ = ["benchmark"]


def benchmark(case: Case, state, n_steps: int, np: int = 1, *, sample_every_steps: int = 100,
              thermo_every: int = 100, repeats: int = 1, folder: str | Path | None = None,
              timeout: float | None = None) -> dict:
    """Time ``n_steps`` of ``case`` from ``state`` on LAMMPS with ``np`` MPI ranks.

    The deck is the one a real run uses (``pair_style gran/hooke``, ``fix nve/sphere``, the same Δt and
    skin) with its measurements (stress tensors, the contact pair list) sampled every
    ``sample_every_steps`` and thermo output every ``thermo_every`` steps, as in the reference
    benchmark case. The time is LAMMPS' own "Loop time" of the ``run`` (setup, file writing and
    process start excluded), so 1 and 2 ranks are measured alike. With ``repeats`` > 1 the deck runs
    ``n_steps`` that many times in a row (the gas evolves on) and the fastest run counts.

    Returns
    -------
    dict with ``available`` (bool), ``reason`` (why not, '' when available), ``pps``
    (particle-steps per second), ``wall_s`` (loop time [s]), ``np``, ``n_particles``, ``n_steps``,
    ``version``.
    """
    info = find_lammps()
    ok, why = info.can_run(np)
    res = {"available": ok, "reason": why, "pps": None, "wall_s": None, "np": np, "n_steps": int(n_steps),
           "n_particles": None, "version": info.version}
    if not ok or info.executable is None:
        if ok:
            res.update(available=False, reason="benchmarking needs the lmp executable")
        return res
    with tempfile.TemporaryDirectory(prefix="sskt-lammps-bench-") as tmp:
        where = Path(folder) if folder is not None else Path(tmp)
        deck = _deck.write_deck(where, case, state, n_steps=n_steps, sample_every_steps=sample_every_steps,
                                thermo_every=thermo_every, lammps_version=info.executable_version, run=False)
        with open(deck, "a") as fh:
            fh.write(f"run {int(n_steps)}\n" * max(1, int(repeats)))
        try:
            _run_executable(where, np, timeout=timeout)
        except Exception as exc:  # report, do not crash the benchmark script
            res.update(available=False, reason=f"LAMMPS run failed: {exc}")
            return res
        loops = _parse.loop_time((where / "log.lammps").read_text())
    if not loops:
        res.update(available=False, reason="no 'Loop time' in the LAMMPS log")
        return res
    sec, ranks, steps, atoms = min(loops)
    res.update(pps=atoms * steps / sec, wall_s=sec, n_particles=atoms, np=ranks, repeats=len(loops))
    return res
