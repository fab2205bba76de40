"""Initial states: a disordered, non-overlapping packing at any φ ≤ 0.62 and Maxwellian velocities.

Packing ("soft-repulsion compression then relaxation"): N points are placed uniformly at random
in the box (seeded), and the harmonic overlap energy :math:`U = \\sum_{i<j} \\tfrac12 (σ - r_{ij})^2` of spheres of a
slightly enlarged diameter σ = d(1 + δ) is minimised with FIRE (Bitzek et al. 2006) while σ grows
in stages up to the target. Below jamming (φ_J ≈ 0.64 for such quenches) the minimum has U = 0, so
the relaxed packing has no overlaps at the true diameter d. Random sequential addition cannot reach
φ > ~0.38; this reaches 0.62 (:data:`sskt.dem.run.case.PHI_MAX_INIT`). At φ ≤ 0.3 random sequential
addition is used instead: relaxed packings carry many pairs at exactly touching distance, which
start a dilute gas with a burst of collisions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..._validate import ParameterError
from .case import PHI_MAX_INIT, Case
from ..engine.partition import brute_force_contacts, build_list, build_list_brute, cell_buffers, cell_sort
from ..engine.space import min_image, wrap
from ..engine.specialize import serial_twin, threaded
from ..engine.state import State

#: Relative enlargement δ of the diameter during relaxation (real gaps ≥ 0 once overlaps < δ d).
DELTA = 2.0e-3


class PackingStalled(RuntimeError):
    """The FIRE relaxation did not remove the overlaps (a small box jams below the bulk φ_J)."""


@njit(parallel=True, cache=True)
def _overlap_forces(x, sigma, box, nbj, count, f):
    """Harmonic overlap forces (unit stiffness) of spheres of diameter sigma; returns the max overlap."""
    n = x.shape[0]
    worst = np.zeros(n)
    for i in prange(n):
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        w = 0.0
        for kk in range(count[i]):
            j = nbj[i, kk]
            d0 = min_image(x[i, 0] - x[j, 0], box[0], 1.0 / box[0])
            d1 = min_image(x[i, 1] - x[j, 1], box[1], 1.0 / box[1])
            d2 = min_image(x[i, 2] - x[j, 2], box[2], 1.0 / box[2])
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            if r2 < sigma * sigma:
                r = math.sqrt(r2)
                ov = sigma - r
                if r > 0.0:
                    s = ov / r
                    f0 += s * d0
                    f1 += s * d1
                    f2 += s * d2
                else:
                    f0 += ov
                if ov > w:
                    w = ov
        f[i, 0] = f0
        f[i, 1] = f1
        f[i, 2] = f2
        worst[i] = w
    m = 0.0
    for i in range(n):  # worst.max() written out (np.max compiles a second for what this loop does)
        if not worst[i] <= m:
            m = worst[i]
            if m != m:  # NaN, as np.max gives it
                break
    return m


_overlap_forces_serial = serial_twin(_overlap_forces)


@njit(cache=True)
def _fire_step(x, v, f, box, state, max_move):
    """One FIRE iteration (serial reductions: deterministic). state = [dt, alpha, n_positive]."""
    n = x.shape[0]
    p = 0.0
    vv = 0.0
    ff = 0.0
    for i in range(n):
        for a in range(3):
            p += f[i, a] * v[i, a]
            vv += v[i, a] * v[i, a]
            ff += f[i, a] * f[i, a]
    dt, alpha, npos = state[0], state[1], state[2]
    if p > 0.0:
        scale = alpha * math.sqrt(vv / ff) if ff > 0.0 else 0.0
        for i in range(n):
            for a in range(3):
                v[i, a] = (1.0 - alpha) * v[i, a] + scale * f[i, a]
        npos += 1.0
        if npos > 5.0:
            dt = min(dt * 1.1, 0.2)
            alpha *= 0.99
    else:
        for i in range(n):
            for a in range(3):
                v[i, a] = 0.0
        dt *= 0.5
        alpha = 0.1
        npos = 0.0
    moved = 0.0
    for i in range(n):
        for a in range(3):
            v[i, a] += dt * f[i, a]
            dx = dt * v[i, a]
            if dx > max_move:
                dx = max_move
            elif dx < -max_move:
                dx = -max_move
            x[i, a] = wrap(x[i, a] + dx, box[a])
        m = 0.0
        for a in range(3):
            m += (dt * v[i, a]) ** 2
        if m > moved:
            moved = m
    state[0], state[1], state[2] = dt, alpha, npos
    return min(math.sqrt(moved), max_move * math.sqrt(3.0))


def relax_packing(x: np.ndarray, box: np.ndarray, sigma: float, tol: float, max_iter: int = 200_000,
                  patience: int = 20_000) -> np.ndarray:
    """Minimise the overlap energy of spheres of diameter ``sigma`` until every overlap < ``tol``.

    Units are arbitrary but shared (the caller uses d = 1). Returns the relaxed positions. Raises
    :class:`PackingStalled` after ``max_iter`` iterations, or once the largest overlap has not
    fallen below 0.999 of its lowest value for ``patience`` iterations (a jammed box).
    """
    n = x.shape[0]
    skin = 0.3 * sigma
    cutoff = sigma + skin
    ncell, use_cells, cell_of, cell_start, order = cell_buffers(box, cutoff, n)
    cap = 48
    v = np.zeros_like(x)
    f = np.zeros_like(x)
    fire = np.array([0.05, 0.1, 0.0])
    moved = math.inf
    nbj = count = None
    lowest, improved = math.inf, 0
    # the parallel kernels, or on one thread their serial twins (the same results)
    full_list, brute_list, overlap_forces = threaded(build_list), threaded(build_list_brute), threaded(_overlap_forces)
    for it in range(max_iter):
        if moved > 0.5 * skin:
            cell_sort(x, box, ncell, cell_of, cell_start, order)
            x = x[order].copy()
            v = v[order].copy()
            while True:
                nbj = np.zeros((n, cap), dtype=np.int32)
                count = np.zeros(n, dtype=np.int32)
                if use_cells:
                    mx = full_list(x, np.full(n, 0.5 * sigma), box, ncell, cell_start, cell_of, skin, nbj, count)
                else:
                    mx = brute_list(x, np.full(n, 0.5 * sigma), box, skin, nbj, count)
                if mx <= cap:
                    break
                cap = int(mx * 1.25) + 4
            moved = 0.0
        worst = overlap_forces(x, sigma, box, nbj, count, f)
        if worst < tol:
            return x
        if worst < 0.999 * lowest:
            lowest, improved = worst, it
        elif it - improved > patience:
            raise PackingStalled(f"packing stalled: the largest overlap stayed at {worst:.3g} sigma for {patience} "
                                 "iterations")
        moved += 2.0 * _fire_step(x, v, f, box, fire, 0.05 * sigma)
    raise PackingStalled(f"packing did not relax within {max_iter} iterations (max overlap {worst:.3g} sigma)")


@njit(cache=True)
def _rsa(x, placed, grid, L, candidates):
    """Random sequential addition of unit-diameter spheres in a periodic cube, continued.

    ``grid`` has cells of edge ≤ 1/√3 (a cell holds at most one centre, index or −1); ``x[:placed]``
    are the spheres so far; ``candidates`` supplies uniform numbers in [0, 1), 3 per try. Returns the
    new number placed.
    """
    n = x.shape[0]
    nc = grid.shape[0]
    a = L / nc
    used = 0
    total = candidates.shape[0]
    reach = int(math.ceil(1.0 / a))
    while placed < n and used + 3 <= total:
        p0 = candidates[used] * L
        p1 = candidates[used + 1] * L
        p2 = candidates[used + 2] * L
        used += 3
        c0 = min(int(p0 / a), nc - 1)
        c1 = min(int(p1 / a), nc - 1)
        c2 = min(int(p2 / a), nc - 1)
        ok = grid[c0, c1, c2] < 0
        if ok:
            for d0 in range(-reach, reach + 1):
                for d1 in range(-reach, reach + 1):
                    for d2 in range(-reach, reach + 1):
                        j = grid[(c0 + d0) % nc, (c1 + d1) % nc, (c2 + d2) % nc]
                        if j >= 0:
                            e0 = min_image(p0 - x[j, 0], L, 1.0 / L)
                            e1 = min_image(p1 - x[j, 1], L, 1.0 / L)
                            e2 = min_image(p2 - x[j, 2], L, 1.0 / L)
                            if e0 * e0 + e1 * e1 + e2 * e2 < 1.0:
                                ok = False
                                break
                    if not ok:
                        break
                if not ok:
                    break
        if ok:
            x[placed, 0] = p0
            x[placed, 1] = p1
            x[placed, 2] = p2
            grid[c0, c1, c2] = placed
            placed += 1
    return placed


#: Below this φ the packing is made by random sequential addition (no relaxation artefacts).
PHI_RSA = 0.3


def packing_grid_bytes(n: int, phi: float) -> int:
    """Bytes of the cell grid that :func:`random_packing` allocates for n spheres at solid fraction φ
    (random sequential addition, dilute gases: one cell of edge ≤ d/√3 per centre, ∝ n/φ), else 0."""
    L = (n * math.pi / (6.0 * phi)) ** (1.0 / 3.0)
    if not (phi <= PHI_RSA and L > 3.0):
        return 0
    return 8 * (int(L * math.sqrt(3.0)) + 1) ** 3


def random_packing(n: int, phi: float, seed: int = 0, d: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Disordered non-overlapping positions of n spheres of diameter d at solid fraction φ.

    Returns (positions (n, 3) [m] in [0, L), box (3,) [m]). Reproducible from ``seed``.

    Examples
    --------
    >>> x, box = random_packing(200, 0.5, seed=1)
    >>> len(brute_force_contacts(x, np.full(200, 0.5), box))
    0
    """
    if not 0.0 < phi <= PHI_MAX_INIT:
        raise ParameterError(f"phi = {phi:g} is out of range: the initialiser reaches (0, {PHI_MAX_INIT:g}]")
    rng = np.random.default_rng(seed)
    L = (n * math.pi / (6.0 * phi)) ** (1.0 / 3.0)  # in units of d
    box = np.full(3, L)
    if phi <= PHI_RSA and L > 3.0:
        # random sequential addition: the standard structure of a dilute random gas
        nc = int(L * math.sqrt(3.0)) + 1
        grid = np.full((nc, nc, nc), -1, dtype=np.int64)
        x = np.empty((n, 3))
        placed = 0
        for _ in range(10_000):
            if placed == n:
                return x * d, box * d
            placed = _rsa(x, placed, grid, L, rng.uniform(0.0, 1.0, size=3 * max(4 * (n - placed), 3000)))
        raise RuntimeError("random sequential addition did not place every sphere")  # pragma: no cover
    x = rng.uniform(0.0, L, size=(n, 3))
    # grow the spheres in stages: each stage starts close to a relaxed packing
    stages = [p for p in (0.3, 0.45, 0.55, 0.6) if p < phi] + [phi]
    for p in stages:
        sigma = (p / phi) ** (1.0 / 3.0) * (1.0 + DELTA)
        try:
            x = relax_packing(x, box, sigma, tol=0.5 * DELTA * sigma)
        except PackingStalled as exc:
            raise ParameterError(
                f"[system] the initialiser could not pack n_particles = {n} at phi = {phi:g} without overlaps "
                f"(stalled at phi = {p:g}: {exc}); a periodic box only {L:.3g} d wide can jam below the bulk "
                "phi_J = 0.64: use more particles, a lower phi or another seed") from None
    return x * d, box * d


def maxwellian(n: int, T_k: float, mass: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Maxwellian velocities with zero total momentum, rescaled so that T_k = Σ m c²/(3 Σ m) exactly."""
    v = rng.normal(size=(n, 3))
    v -= (mass[:, None] * v).sum(axis=0) / mass.sum()
    T = float((mass[:, None] * v * v).sum() / (3.0 * mass.sum()))
    return v * math.sqrt(T_k / T)


def initial_state(case: Case) -> State:
    """The initial state of a case: random disordered packing at [system] phi, Maxwellian at [initial] T_k.

    Reproducible from ``[system] seed`` (positions and velocities use independent streams).
    """
    mat = case.material_obj()
    n, phi, seed = case.system.n_particles, case.system.phi, case.system.seed
    x, box = random_packing(n, phi, seed=seed, d=mat.d)
    mass = np.full(n, mat.mass)
    v = maxwellian(n, case.initial.T_k, mass, np.random.default_rng([seed, 1]))
    # the box follows from (N, phi, d) exactly as Case.box_length
    scale = case.box_length / box[0]
    return State(x=np.mod(x * scale, case.box_length), v=v, radius=np.full(n, 0.5 * mat.d), mass=mass,
                 box=np.full(3, case.box_length))
