"""Measurements under Lees–Edwards shear: peculiar kinetics, spins, the full contact stress, velocity profile.

Conventions (:mod:`sskt.dem.engine.lees_edwards`): peculiar velocities c = v − γ̇ (y − L_y/2) x̂; pair
separations r_ij (i minus the nearest Lees–Edwards image of j) and F_ij the total (normal +
tangential) contact force on i. Then

.. math::

    P_{ab} = \\frac1V\\Big(\\sum_i m_i c_{i,a} c_{i,b} + \\sum_{i<j} r_{ij,a} F_{ij,b}\\Big),\\qquad
    p = \\tfrac13\\mathrm{tr}P,\\qquad \\tau = -\\tfrac12 (P_{xy} + P_{yx})

(the contact part is not symmetric with friction; the six stored components xx, yy, zz, xy, xz, yz
are those of the symmetric part, and ``P_xy_antisym`` = ½(P_xy − P_yx) is kept). τ > 0 in the
imposed shear u_x = γ̇ y: the stress the particles exert resists it. The rate of viscous heating
per unit volume is −P_yx γ̇ (= τγ̇ for central forces).

Spins: E_rot = ½ Σ I ω², and the rotational temperature from fluctuations about the mean spin ⟨ω⟩
(I-weighted): T_r = Σ I |ω − ⟨ω⟩|² / (3 Σ m), so that ½ I ⟨|ω−⟨ω⟩|²⟩ = (3/2) m T_r per particle.
Coordination number Z = 2 n_contacts / N; sliding fraction = contacts at the Coulomb limit / contacts
(NaN without friction).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ...theory.scales import reduced_pressure, reduced_shear_stress, reduced_temperature
from .contact import lsd_normal
from .lees_edwards import le_min_image
from .quantity import TENSOR_ORDER, instantaneous
from .simulate_shear import HIST_SLIDING, HIST_SPRING


@njit(parallel=True, cache=True)
def kinetic_sums_le(x, v_half, f, inv_mass, mass, dt, shear_rate, ly, chunk_lo):
    """Per-chunk [Σm, Σm c (3), Σ m c_a c_b (6: xx yy zz xy xz yz)] of the peculiar full-step velocity."""
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, 10))
    half_ly = 0.5 * ly
    for c in prange(nchunk):
        s = np.zeros(10)
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            h = 0.5 * dt * inv_mass[i]
            a = v_half[i, 0] + h * f[i, 0] - shear_rate * (x[i, 1] - half_ly)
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
def spin_sums(w_half, tq, inv_inertia, inertia, dt, chunk_lo):
    """Per-chunk [Σ I, Σ I ω (3), Σ I ω²] of the full-step spins ω = ω_half + ½Δt T/I."""
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, 5))
    for c in prange(nchunk):
        s = np.zeros(5)
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            h = 0.5 * dt * inv_inertia[i]
            a = w_half[i, 0] + h * tq[i, 0]
            b = w_half[i, 1] + h * tq[i, 1]
            g = w_half[i, 2] + h * tq[i, 2]
            I = inertia[i]
            s[0] += I
            s[1] += I * a
            s[2] += I * b
            s[3] += I * g
            s[4] += I * (a * a + b * b + g * g)
        out[c, :] = s
    return out


@njit(parallel=True, cache=True)
def contact_sums_le(x, vp, wp, radius, box, nbj, count, hist, k, eta_n, clip, frictional, k_t, eta_t,
                    shear_rate, offset, chunk_lo):
    """Per-chunk [n_contacts, E_el normal, Σ r_a F_b (9, row-major a,b ∈ x,y,z), E_el tangential, n_sliding].

    The same laws as the force loop: the tangential force is −k_t ξ_t − η_t v_t from the stored
    (post-step) spring, which equals the force used, at or below the Coulomb limit.
    """
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, 14))
    lx, ly, lz = box[0], box[1], box[2]
    ilx, ily, ilz = 1.0 / lx, 1.0 / ly, 1.0 / lz
    jump = shear_rate * ly
    for c in prange(nchunk):
        s = np.zeros(14)
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            for kk in range(count[i]):
                j = nbj[i, kk]
                if j < i:
                    continue
                d0, d1, d2, ny = le_min_image(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2], lx, ly, lz,
                                              ilx, ily, ilz, offset)
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                sig = radius[i] + radius[j]
                if r2 < sig * sig:
                    r = math.sqrt(r2)
                    n0, n1, n2 = d0 / r, d1 / r, d2 / r
                    w0 = vp[i, 0] - vp[j, 0] - ny * jump
                    w1 = vp[i, 1] - vp[j, 1]
                    w2 = vp[i, 2] - vp[j, 2]
                    xi_dot = -(w0 * n0 + w1 * n1 + w2 * n2)
                    fn, en = lsd_normal(sig - r, xi_dot, k, eta_n, clip)
                    F0, F1, F2 = fn * n0, fn * n1, fn * n2
                    if frictional:
                        ri, rj = radius[i], radius[j]
                        a0 = ri * wp[i, 0] + rj * wp[j, 0]
                        a1 = ri * wp[i, 1] + rj * wp[j, 1]
                        a2 = ri * wp[i, 2] + rj * wp[j, 2]
                        u0 = w0 - (a1 * n2 - a2 * n1)
                        u1 = w1 - (a2 * n0 - a0 * n2)
                        u2 = w2 - (a0 * n1 - a1 * n0)
                        un = u0 * n0 + u1 * n1 + u2 * n2
                        q0 = hist[i, kk, HIST_SPRING]
                        q1 = hist[i, kk, HIST_SPRING + 1]
                        q2 = hist[i, kk, HIST_SPRING + 2]
                        F0 += -k_t * q0 - eta_t * (u0 - un * n0)
                        F1 += -k_t * q1 - eta_t * (u1 - un * n1)
                        F2 += -k_t * q2 - eta_t * (u2 - un * n2)
                        s[11] += 0.5 * k_t * (q0 * q0 + q1 * q1 + q2 * q2)
                        s[12] += hist[i, kk, HIST_SLIDING]
                    s[0] += 1.0
                    s[1] += en
                    s[2] += d0 * F0
                    s[3] += d0 * F1
                    s[4] += d0 * F2
                    s[5] += d1 * F0
                    s[6] += d1 * F1
                    s[7] += d1 * F2
                    s[8] += d2 * F0
                    s[9] += d2 * F1
                    s[10] += d2 * F2
        out[c, :] = s
    return out


@njit(cache=True)
def profile_sums(x, v_half, f, inv_mass, dt, ly, nbins):
    """[count, Σ v_x] per y bin (nbins equal slabs of the box) of the full-step velocities."""
    out = np.zeros((nbins, 2))
    for i in range(x.shape[0]):
        b = int(x[i, 1] / ly * nbins)
        if b >= nbins:
            b = nbins - 1
        elif b < 0:
            b = 0
        out[b, 0] += 1.0
        out[b, 1] += v_half[i, 0] + 0.5 * dt * inv_mass[i] * f[i, 0]
    return out


def instantaneous_shear(kin: np.ndarray, con: np.ndarray, spin: np.ndarray | None, n: int, volume: float,
                        shear_rate: float, d: float, rho: float) -> dict:
    """All instantaneous quantities of a sheared (and/or frictional) state, SI and reduced.

    ``kin``, ``con``, ``spin``: the summed :func:`kinetic_sums_le`, :func:`contact_sums_le`,
    :func:`spin_sums`. Reduced forms (:mod:`sskt.theory.scales`) if γ̇ > 0:
    T* = T_k/(dγ̇)², p* = p/(ρd²γ̇²), τ* = τ/(ρd²γ̇²).
    """
    V = con[2:11].reshape(3, 3)
    sym = 0.5 * (V + V.T)
    con6 = np.array([con[0], con[1], sym[0, 0], sym[1, 1], sym[2, 2], sym[0, 1], sym[0, 2], sym[1, 2]])
    row = instantaneous(kin, con6, n, volume)
    mtot = kin[0]
    row["P_xy_antisym"] = 0.5 * (V[0, 1] - V[1, 0]) / volume
    row["E_el_t"] = float(con[11])
    row["coordination"] = 2.0 * float(con[0]) / n
    row["sliding_fraction"] = float(con[12]) / float(con[0]) if con[0] > 0 and spin is not None else math.nan
    if spin is not None:
        Itot = spin[0]
        wm = spin[1:4] / Itot
        row["E_rot"] = 0.5 * spin[4]
        row["T_r"] = (spin[4] - Itot * float(wm @ wm)) / (3.0 * mtot)
        row["omega_z"] = float(wm[2])
    else:
        row["E_rot"] = 0.0
        row["T_r"] = 0.0
        row["omega_z"] = 0.0
    row["tau_over_p"] = row["tau_xy"] / row["p"] if row["p"] != 0 else math.nan
    if shear_rate > 0:
        row["T_star"] = reduced_temperature(row["T_k"], d, shear_rate)
        row["p_star"] = reduced_pressure(row["p"], rho, d, shear_rate)
        row["tau_star"] = reduced_shear_stress(row["tau_xy"], rho, d, shear_rate)
    return row


__all__ = ["TENSOR_ORDER", "contact_sums_le", "instantaneous_shear", "kinetic_sums_le", "profile_sums", "spin_sums"]
