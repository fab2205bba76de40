"""Lees–Edwards (sliding-brick) boundaries for simple shear: flow in x, gradient in y, vorticity in z.

Convention (stated once, used by every kernel and measurement):

* The imposed streaming velocity is :math:`u_x(y) = \\dot\\gamma\\,(y - L_y/2)`, so the box has zero
  mean momentum and the peculiar velocity of a particle is :math:`c = v - \\dot\\gamma (y - L_y/2)\\,\\hat x`.
* The periodic image of the box above (y + L_y) is shifted in x by the *image offset*
  :math:`\\delta(t) = \\dot\\gamma L_y t \\bmod L_x` and moves with the velocity jump
  :math:`+\\dot\\gamma L_y \\hat x`; the image below by −δ and −γ̇L_y.
* A pair separation is :math:`d = x_i - x_j - n_y (\\delta, L_y, 0)` (then ordinary minimum image in
  x and z), with :math:`n_y = \\mathrm{rint}((y_i - y_j)/L_y)`; the relative velocity of i and that
  image of j is :math:`v_i - v_j - n_y \\dot\\gamma L_y \\hat x` (:func:`le_min_image` returns n_y).
* A particle leaving through y = L_y re-enters at y − L_y with x − δ and v_x − γ̇L_y (through y = 0:
  +δ, +γ̇L_y), so its peculiar velocity is unchanged (:func:`le_wrap_particle`).

Neighbour lists stay correct while δ slides: a pair's separation changes at the rate
:math:`c_i - c_j + \\dot\\gamma d_y \\hat x`, so the rebuild bound of :mod:`sskt.dem.engine.simulate_shear`
accumulates :math:`(\\max|c| + \\tfrac12\\dot\\gamma r_{cut})\\Delta t` and rebuilds past skin/2 — the
offset's change enters through the :math:`\\dot\\gamma d_y` term. Cells across the y boundary are
searched around the *shifted* x cell (:func:`build_list_le`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .partition import _scan
from .space import min_image, wrap


@njit(cache=True)
def offset_at(shear_rate, lx, ly, t):
    """Image offset δ(t) = γ̇ L_y t mod L_x ∈ [0, L_x) [m] (t ≥ 0); the one expression every kernel uses."""
    s = shear_rate * ly * t
    o = s - lx * math.floor(s / lx)
    if o >= lx:
        o -= lx
    if o < 0.0:
        o = 0.0
    return o


def image_offset(shear_rate: float, box: np.ndarray, t: float) -> float:
    """Image offset δ = γ̇ L_y t mod L_x [m] of the box above at time t [s]."""
    return float(offset_at(float(shear_rate), float(box[0]), float(box[1]), float(t)))


@njit(inline="always", cache=True)
def le_min_image(d0, d1, d2, lx, ly, lz, ilx, ily, ilz, offset):
    """Lees–Edwards minimum image of the raw separation (d0, d1, d2) = x_i − x_j [m].

    Returns (d0', d1', d2', n_y) with n_y the image row of j (0: same row). With offset = 0 the
    result equals :func:`sskt.dem.engine.space.min_image` in every component, bit for bit.
    """
    ny = np.rint(d1 * ily)
    d1 = d1 - ly * ny
    d0 = d0 - ny * offset
    d0 = min_image(d0, lx, ilx)
    d2 = min_image(d2, lz, ilz)
    return d0, d1, d2, ny


@njit(inline="always", cache=True)
def le_wrap_particle(x0, x1, x2, v0, lx, ly, lz, offset, jump):
    """Wrap one particle into the box through the sliding boundary; returns (x0, x1, x2, v0, crossed).

    ``crossed`` is +1 if it left through y = L_y (x0 − δ, v0 − γ̇L_y), −1 through y = 0, 0 otherwise.
    ``jump`` = γ̇ L_y [m/s].
    """
    crossed = 0
    if x1 >= ly:
        x0 = x0 - offset
        v0 = v0 - jump
        crossed = 1
    elif x1 < 0.0:
        x0 = x0 + offset
        v0 = v0 + jump
        crossed = -1
    x1 = wrap(x1, ly)
    x0 = wrap(x0, lx)  # δ ∈ [0, L_x) and one step's drift: one box length at most
    x2 = wrap(x2, lz)
    return x0, x1, x2, v0, crossed


@njit(parallel=True, cache=True)
def build_list_le(x, radius, box, ncell, cell_start, cell_of, skin, offset, nbj, count):
    """Full Verlet list of cell-sorted positions under Lees–Edwards; returns the largest row length.

    As :func:`sskt.dem.engine.partition.build_list` (needs ≥ 3 cells per side): for neighbour cells across
    the y boundary the x cells are searched around the cell of x_i ∓ δ (the sliding image). Each
    neighbour cell is reached through one known image, so its shift (±L_x at the x seam, ±L_y with
    ±δ across the y boundary, ±L_z) is applied to the whole cell instead of a per-pair minimum image;
    with ≥ 3 cells per side only that image can lie within the cutoff. A row longer than the
    capacity is counted but not written (the caller grows the capacity and rebuilds).
    """
    n = x.shape[0]
    cap = nbj.shape[1]
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    lx, ly, lz = box[0], box[1], box[2]
    ilx = 1.0 / lx
    sx = nx / lx
    for i in prange(n):
        c = cell_of[i]
        cx = c % nx
        cy = (c // nx) % ny
        cz = c // (nx * ny)
        xi0, xi1, xi2, ri = x[i, 0], x[i, 1], x[i, 2], radius[i]
        m = 0
        for dz in range(-1, 2):
            z = cz + dz
            s2 = 0.0
            if z < 0:
                z += nz
                s2 = -lz
            elif z >= nz:
                z -= nz
                s2 = lz
            for dy in range(-1, 2):
                y = cy + dy
                s1 = 0.0
                sh = 0.0
                cxs = cx
                if y < 0 or y >= ny:
                    # the image row below (y < 0: x_j − δ ≈ x_i) or above (x_j + δ ≈ x_i)
                    if y < 0:
                        y += ny
                        s1 = -ly
                        sh = -offset
                    else:
                        y -= ny
                        s1 = ly
                        sh = offset
                    xs = xi0 - sh
                    wrapk = math.floor(xs * ilx)
                    xs = xs - lx * wrapk
                    sh = sh + lx * wrapk  # the image of a j near xs lies at x_j + sh
                    cxs = min(max(int(xs * sx), 0), nx - 1)
                rb = (z * ny + y) * nx
                # cells are numbered x-fastest and particles sorted by cell: the three x cells of a
                # row are one contiguous range of particles, split in two at the periodic x seam
                if cxs == 0:
                    m = _scan(x, radius, nbj, cap, i, m, cell_start[rb + nx - 1], cell_start[rb + nx],
                              xi0, xi1, xi2, ri, sh - lx, s1, s2, skin)
                    m = _scan(x, radius, nbj, cap, i, m, cell_start[rb], cell_start[rb + 2],
                              xi0, xi1, xi2, ri, sh, s1, s2, skin)
                elif cxs == nx - 1:
                    m = _scan(x, radius, nbj, cap, i, m, cell_start[rb + nx - 2], cell_start[rb + nx],
                              xi0, xi1, xi2, ri, sh, s1, s2, skin)
                    m = _scan(x, radius, nbj, cap, i, m, cell_start[rb], cell_start[rb + 1],
                              xi0, xi1, xi2, ri, sh + lx, s1, s2, skin)
                else:
                    m = _scan(x, radius, nbj, cap, i, m, cell_start[rb + cxs - 1], cell_start[rb + cxs + 2],
                              xi0, xi1, xi2, ri, sh, s1, s2, skin)
        count[i] = m
    mx = 0
    for i in range(n):
        if count[i] > mx:
            mx = count[i]
    return mx


@njit(parallel=True, cache=True)
def build_list_le_brute(x, radius, box, skin, offset, nbj, count):
    """O(N²) version of :func:`build_list_le` for boxes with fewer than 3 cells per side."""
    n = x.shape[0]
    cap = nbj.shape[1]
    lx, ly, lz = box[0], box[1], box[2]
    ilx, ily, ilz = 1.0 / lx, 1.0 / ly, 1.0 / lz
    for i in prange(n):
        m = 0
        for j in range(n):
            if j == i:
                continue
            d0, d1, d2, _ = le_min_image(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2], lx, ly, lz,
                                         ilx, ily, ilz, offset)
            rc = radius[i] + radius[j] + skin
            if d0 * d0 + d1 * d1 + d2 * d2 < rc * rc:
                if m < cap:
                    nbj[i, m] = j
                m += 1
        count[i] = m
    mx = 0
    for i in range(n):
        if count[i] > mx:
            mx = count[i]
    return mx


def explicit_image_distance(xi: np.ndarray, xj: np.ndarray, box: np.ndarray, offset: float,
                            reach: int = 2) -> float:
    """Shortest distance from x_i to any explicit Lees–Edwards image of x_j (for tests; slow).

    The images are x_j + (a L_x + b δ, b L_y, c L_z) for integers |a|, |b|, |c| ≤ ``reach`` (+ one
    extra row of a to cover the offset).
    """
    best = math.inf
    for b in range(-reach, reach + 1):
        for a in range(-reach - 1, reach + 2):
            for c in range(-reach, reach + 1):
                img = xj + np.array([a * box[0] + b * offset, b * box[1], c * box[2]])
                best = min(best, float(np.linalg.norm(xi - img)))
    return best


@njit(cache=True)
def brute_force_contacts_le(x, radius, box, offset):
    """All overlapping pairs (i < j) under Lees–Edwards by the O(N²) double loop (for tests)."""
    n = x.shape[0]
    out = []
    lx, ly, lz = box[0], box[1], box[2]
    for i in range(n):
        for j in range(i + 1, n):
            d0, d1, d2, _ = le_min_image(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2], lx, ly, lz,
                                         1.0 / lx, 1.0 / ly, 1.0 / lz, offset)
            s = radius[i] + radius[j]
            if d0 * d0 + d1 * d1 + d2 * d2 < s * s:
                out.append((i, j))
    res = np.empty((len(out), 2), dtype=np.int64)
    for k in range(len(out)):
        res[k, 0] = out[k][0]
        res[k, 1] = out[k][1]
    return res


def streaming_velocity(y: np.ndarray, shear_rate: float, box: np.ndarray) -> np.ndarray:
    """Imposed u_x = γ̇ (y − L_y/2) [m/s] at heights y [m]."""
    return shear_rate * (np.asarray(y) - 0.5 * float(box[1]))


def peculiar(x: np.ndarray, v: np.ndarray, shear_rate: float, box: np.ndarray) -> np.ndarray:
    """Peculiar velocities c = v − γ̇ (y − L_y/2) x̂ [m/s] of positions x and velocities v (N, 3)."""
    c = np.array(v, dtype=np.float64, copy=True)
    c[:, 0] -= streaming_velocity(x[:, 1], shear_rate, box)
    return c
