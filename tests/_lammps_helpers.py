"""Helpers for the LAMMPS backend tests: a State-like object built without the built-in engine."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from sskt.dem.run.case import Case, case_from_dict


@dataclass
class SimpleState:
    """Same fields as ``sskt.dem.engine.state.State`` (the built-in engine's contract)."""

    x: np.ndarray
    v: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    box: np.ndarray
    t: float = 0.0
    step: int = 0
    omega: np.ndarray | None = field(default=None)


def make_case(**over) -> Case:
    """A small periodic case; keyword overrides as 'section__key'."""
    data = {
        "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
        "system": {"n_particles": 500, "phi": 0.3, "seed": 3},
        "initial": {"T_k": 1e-2},
        "run": {"duration": 1e-2},
    }
    for key, val in over.items():
        sec, name = key.split("__")
        data.setdefault(sec, {})[name] = val
    return case_from_dict(data)


def lattice_state(case: Case, seed: int = 0) -> SimpleState:
    """Simple cubic lattice filling the box (first N sites) + Maxwellian velocities at exactly T_k0."""
    n = case.system.n_particles
    L = case.box_length
    d = case.material.d
    m = case.material_obj().mass
    per_side = int(math.ceil(n ** (1.0 / 3.0)))
    a = L / per_side
    assert a > d, "lattice too dense for this phi"
    idx = np.arange(n)
    x = (np.column_stack([idx % per_side, (idx // per_side) % per_side, idx // per_side**2]) + 0.5) * a
    rng = np.random.default_rng(seed)
    v = rng.standard_normal((n, 3))
    v -= v.mean(axis=0)
    v *= math.sqrt(case.initial.T_k / (np.sum(v**2) / (3 * n)))
    return SimpleState(
        x=x, v=v, radius=np.full(n, d / 2), mass=np.full(n, m), box=np.full(3, L)
    )


def head_on_state(case: Case, V: float, gap: float = 0.05) -> SimpleState:
    """Two spheres approaching head-on along x at relative speed V, ``gap`` diameters apart."""
    d = case.material.d
    m = case.material_obj().mass
    L = case.box_length
    c = L / 2
    s = d * (1 + gap) / 2
    x = np.array([[c - s, c, c], [c + s, c, c]])
    v = np.array([[V / 2, 0.0, 0.0], [-V / 2, 0.0, 0.0]])
    return SimpleState(x=x, v=v, radius=np.full(2, d / 2), mass=np.full(2, m), box=np.full(3, L))


def need_lammps(np_ranks: int = 1):
    """Skip (with the reason) when this environment cannot run LAMMPS."""
    from sskt.dem.lammps import find_lammps

    ok, why = find_lammps().can_run(np_ranks)
    if not ok:
        pytest.skip(f"LAMMPS backend unavailable: {why}")
