"""Measurements: temperatures, energies, contact counts and the pressure tensor (conventions §§3–4).

Formulas (N particles of mean mass m in a box of volume V; c = v − u are peculiar velocities,
u the mass-averaged velocity; pairs i < j in contact with overlap ξ, unit normal n from j to i and
normal force F_n, so F_ij = F_n n is the force on i):

.. math::

    E_{kin} = \\tfrac12 \\sum_i m_i c_i^2,\\quad T_k = \\frac{2 E_{kin}}{3 m N},\\quad
    E_{el} = \\sum_{i<j} \\tfrac12 k \\xi_{ij}^2,\\quad T_e = \\frac{\\sum k\\xi^2}{mN} = \\frac{2E_{el}}{mN},
    \\quad T_g = T_k + T_e/3

    P_{ab} = \\frac1V\\Big(\\sum_i m_i c_{i,a} c_{i,b} + \\sum_{i<j} r_{ij,a} F_{ij,b}\\Big),\\qquad
    p = \\tfrac13 \\mathrm{tr}\\,P,\\quad \\tau_{xy} = -P_{xy}

(the kinetic part of p is p_kin = ρ φ T_k; τ_xy is the shear stress, positive in a simple shear
u_x = γ̇ y). Tensor components are stored in the order xx, yy, zz, xy, xz, yz.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .contact import lsd_normal
from .space import min_image

TENSOR_ORDER = ("xx", "yy", "zz", "xy", "xz", "yz")


@njit(parallel=True, cache=True)
def kinetic_sums(v_half, f, inv_mass, mass, dt, chunk_lo):
    """Per-chunk [Σm, Σm v (3), Σ m v_a v_b (6)] of the full-step velocity v = v_half + ½Δt F/m."""
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, 10))
    for c in prange(nchunk):
        s = np.zeros(10)
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            h = 0.5 * dt * inv_mass[i]
            a = v_half[i, 0] + h * f[i, 0]
            b = v_half[i, 1] + h * f[i, 1]
            g = v_half[i, 2] + h * f[i, 2]
            m = mass[i]
            s[0] += m
            s[1] += m * a
            s[2] += m * b
            s[3] += m * g
            s[4] += m * a * a
            s[5] += m * b * b
            s[6] += m * g * g
            s[7] += m * a * b
            s[8] += m * a * g
            s[9] += m * b * g
        out[c, :] = s
    return out


@njit(parallel=True, cache=True)
def contact_sums(x, vp, radius, box, nbj, off, k, eta_n, clip, chunk_lo):
    """Per-chunk [n_contacts, E_el, Σ r_a F_b (6)] over the pairs in contact (same law as the forces).

    ``nbj``/``off`` is the engine's half list: each pair once.
    """
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, 8))
    lx, ly, lz = box[0], box[1], box[2]
    for c in prange(nchunk):
        s = np.zeros(8)
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            for kk in range(off[i], off[i + 1]):
                j = nbj[kk]
                d0 = min_image(x[i, 0] - x[j, 0], lx, 1.0 / lx)
                d1 = min_image(x[i, 1] - x[j, 1], ly, 1.0 / ly)
                d2 = min_image(x[i, 2] - x[j, 2], lz, 1.0 / lz)
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                sig = radius[i] + radius[j]
                if r2 < sig * sig:
                    r = math.sqrt(r2)
                    n0, n1, n2 = d0 / r, d1 / r, d2 / r
                    xi_dot = -((vp[i, 0] - vp[j, 0]) * n0 + (vp[i, 1] - vp[j, 1]) * n1 + (vp[i, 2] - vp[j, 2]) * n2)
                    fn, en = lsd_normal(sig - r, xi_dot, k, eta_n, clip)
                    w = fn * r
                    s[0] += 1.0
                    s[1] += en
                    s[2] += w * n0 * n0
                    s[3] += w * n1 * n1
                    s[4] += w * n2 * n2
                    s[5] += w * n0 * n1
                    s[6] += w * n0 * n2
                    s[7] += w * n1 * n2
        out[c, :] = s
    return out


def instantaneous(kin: np.ndarray, con: np.ndarray, n: int, volume: float) -> dict:
    """Instantaneous quantities from the summed :func:`kinetic_sums` and :func:`contact_sums`."""
    mtot = kin[0]
    u = kin[1:4] / mtot
    pk = np.array([kin[4] - mtot * u[0] * u[0], kin[5] - mtot * u[1] * u[1], kin[6] - mtot * u[2] * u[2],
                   kin[7] - mtot * u[0] * u[1], kin[8] - mtot * u[0] * u[2], kin[9] - mtot * u[1] * u[2]])
    pc = con[2:8]
    m_mean = mtot / n
    e_kin = 0.5 * (pk[0] + pk[1] + pk[2])
    e_el = con[1]
    T_k = 2.0 * e_kin / (3.0 * mtot)
    T_e = 2.0 * e_el / (m_mean * n)
    P = (pk + pc) / volume
    row = {
        "T_k": T_k,
        "T_e": T_e,
        "T_g": T_k + T_e / 3.0,
        "E_kin": e_kin,
        "E_el": e_el,
        "n_contacts": float(con[0]),
        "contacts_per_particle": float(con[0]) / n,
        "p_kin": (pk[0] + pk[1] + pk[2]) / (3.0 * volume),
        "p_col": (pc[0] + pc[1] + pc[2]) / (3.0 * volume),
        "p": (P[0] + P[1] + P[2]) / 3.0,
        "tau_xy": -P[3],
    }
    for name, val in zip(TENSOR_ORDER, P):
        row["P_" + name] = val
    return row


def block_average(x: np.ndarray, min_blocks: int = 8) -> tuple[float, float, int]:
    """Mean and standard error of a correlated series by Flyvbjerg–Petersen block averaging.

    The series is halved repeatedly (pairs of neighbours averaged); the standard error is the
    largest estimate over levels with at least ``min_blocks`` blocks (a conservative plateau).
    NaNs are dropped. Returns (mean, standard error, number of samples).

    Examples
    --------
    >>> m, se, n = block_average(np.ones(64))
    >>> m, se, n
    (1.0, 0.0, 64)
    """
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return math.nan, math.nan, 0
    mean = float(np.mean(x))
    if n < 2:
        return mean, math.nan, n
    best = float(np.std(x, ddof=1) / math.sqrt(n))
    y = x
    while y.size // 2 >= min_blocks:
        m = y.size // 2
        y = 0.5 * (y[: 2 * m : 2] + y[1 : 2 * m : 2])
        se = float(np.std(y, ddof=1) / math.sqrt(y.size))
        best = max(best, se)
    return mean, best, n
