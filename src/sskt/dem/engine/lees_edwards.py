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
:math:`c_i - c_j + \\dot\\gamma d_y \\hat x`, so the rebuild bound of :mod:`sskt.dem.engine.simulate`
accumulates :math:`(\\max|c| + \\tfrac12\\dot\\gamma r_{cut})\\Delta t` and rebuilds past skin/2 — the
offset's change enters through the :math:`\\dot\\gamma d_y` term. Cells across the y boundary are
searched around the *shifted* x cell (:func:`sskt.dem.engine.partition.build_half_list`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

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
def pair_separation(le, x, i, j, box, ilx, ily, ilz, offset):
    """Separation d = x_i − (nearest image of x_j) [m] of particles i, j of positions x and the image row
    n_y of j: Lees–Edwards (``le`` True, image offset δ = ``offset`` [m]) or the periodic cube (``le``
    None, n_y = 0). ``ilx`` … are 1/L. ``le`` is a kernel flag (:mod:`sskt.dem.engine.specialize`), so
    the branch not taken is never compiled; with a plain bool use :func:`pair_separation_bool`."""
    if le is not None:
        return le_min_image(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2], box[0], box[1], box[2], ilx,
                            ily, ilz, offset)
    return (min_image(x[i, 0] - x[j, 0], box[0], ilx), min_image(x[i, 1] - x[j, 1], box[1], ily),
            min_image(x[i, 2] - x[j, 2], box[2], ilz), 0.0)


@njit(inline="always", cache=True)
def pair_separation_bool(sheared, x, i, j, box, ilx, ily, ilz, offset):
    """:func:`pair_separation` with ``sheared`` a plain bool (True: Lees–Edwards images)."""
    if sheared:
        return pair_separation(True, x, i, j, box, ilx, ily, ilz, offset)
    return pair_separation(None, x, i, j, box, ilx, ily, ilz, offset)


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


def streaming_velocity(y: np.ndarray, shear_rate: float, box: np.ndarray) -> np.ndarray:
    """Imposed u_x = γ̇ (y − L_y/2) [m/s] at heights y [m]."""
    return shear_rate * (np.asarray(y) - 0.5 * float(box[1]))


def peculiar(x: np.ndarray, v: np.ndarray, shear_rate: float, box: np.ndarray) -> np.ndarray:
    """Peculiar velocities c = v − γ̇ (y − L_y/2) x̂ [m/s] of positions x and velocities v (N, 3)."""
    c = np.array(v, dtype=np.float64, copy=True)
    c[:, 0] -= streaming_velocity(x[:, 1], shear_rate, box)
    return c
