"""Measurements: temperatures, energies, contact counts, the pressure tensor, spins and the velocity
profile (conventions §§3–4), for every boundary and contact law of :mod:`sskt.dem.engine.simulate`.

Formulas (N particles of mean mass m in a box of volume V; c = v − u are peculiar velocities, u the
mass-averaged velocity plus, under Lees–Edwards shear, the imposed profile γ̇ (y − L_y/2) x̂
(:mod:`sskt.dem.engine.lees_edwards`; γ̇ = 0 is the periodic box); pairs i < j in contact with overlap ξ,
separation r_ij (i minus the nearest image of j), unit normal n from j to i and F_ij the total
(normal + tangential) contact force on i):

.. math::

    E_{kin} = \\tfrac12 \\sum_i m_i c_i^2,\\quad T_k = \\frac{2 E_{kin}}{3 m N},\\quad
    E_{el} = \\sum_{i<j} \\tfrac12 k \\xi_{ij}^2,\\quad T_e = \\frac{\\sum k\\xi^2}{mN} = \\frac{2E_{el}}{mN},
    \\quad T_g = T_k + T_e/3

    P_{ab} = \\frac1V\\Big(\\sum_i m_i c_{i,a} c_{i,b} + \\sum_{i<j} r_{ij,a} F_{ij,b}\\Big),\\qquad
    p = \\tfrac13 \\mathrm{tr}\\,P,\\quad \\tau_{xy} = -\\tfrac12 (P_{xy} + P_{yx})

(the kinetic part of p is p_kin = ρ φ T_k; τ_xy is the shear stress, positive in a simple shear
u_x = γ̇ y: the stress the particles exert resists it). The contact part is not symmetric with
friction: the six stored components (order xx, yy, zz, xy, xz, yz) are those of the symmetric
part, and ``P_xy_antisym`` = ½(P_xy − P_yx) is kept. The rate of viscous heating per unit volume is
−P_yx γ̇ (= τγ̇ for central forces).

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
from .contact import lsd_normal, pair_damping_scale
from .lees_edwards import pair_separation
from .partition import HIST_SLIDING, HIST_SPRING
from .simulate import contact_point_velocity
from .specialize import serial_twin

TENSOR_ORDER = ("xx", "yy", "zz", "xy", "xz", "yz")
#: Columns of :func:`contact_sums`: contacts, normal elastic energy [J], Σ r_a F_b (9, row-major), tangential
#: elastic energy [J], sliding contacts.
CONTACT_SUM_FIELDS = 13


@njit(inline="always", cache=True)
def _full_step(v_half, f, i, h):
    """Full-step value v_half + h f of particle i (h = ½Δt/m, or ½Δt/I for spins)."""
    return v_half[i, 0] + h * f[i, 0], v_half[i, 1] + h * f[i, 1], v_half[i, 2] + h * f[i, 2]


@njit(inline="always", cache=True)
def _store_row(out, c, s):
    """``out[c, :] = s`` written out: the slice assignment would compile Numba's shape-mismatch error
    (its message formatting takes seconds to compile), which these shapes can never meet."""
    for k in range(s.shape[0]):
        out[c, k] = s[k]


@njit(parallel=True, cache=True)
def kinetic_sums(x, v_half, f, inv_mass, mass, dt, shear_rate, ly, chunk_lo):
    """Per-chunk [Σm, Σm c (3), Σ m c_a c_b (6: xx yy zz xy xz yz)] of the full-step velocity
    v = v_half + ½Δt F/m less the imposed profile γ̇ (y − L_y/2) x̂ (γ̇ = 0: the lab velocity)."""
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, 10))
    half_ly = 0.5 * ly
    for c in prange(nchunk):
        s = np.zeros(10)
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            a, b, g = _full_step(v_half, f, i, 0.5 * dt * inv_mass[i])
            a -= shear_rate * (x[i, 1] - half_ly)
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
        _store_row(out, c, s)
    return out


kinetic_sums_serial = serial_twin(kinetic_sums)


@njit(parallel=True, cache=True)
def spin_sums(w_half, tq, inv_inertia, inertia, dt, chunk_lo):
    """Per-chunk [Σ I, Σ I ω (3), Σ I ω²] of the full-step spins ω = ω_half + ½Δt T/I."""
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, 5))
    for c in prange(nchunk):
        s = np.zeros(5)
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            a, b, g = _full_step(w_half, tq, i, 0.5 * dt * inv_inertia[i])
            I = inertia[i]
            s[0] += I
            s[1] += I * a
            s[2] += I * b
            s[3] += I * g
            s[4] += I * (a * a + b * b + g * g)
        _store_row(out, c, s)
    return out


spin_sums_serial = serial_twin(spin_sums)


@njit(cache=True)
def _contact_chunk(c, le, fric, x, vp, wp, radius, nbj, off, hist, law, box, offset, jump, ilx, ily, ilz, chunk_lo,
                   out):
    """Row c of :func:`contact_sums`: the sums over the contacts of chunk c's rows."""
    k, eta_n, clip, mu, k_t, eta_t, g, inv_m = law
    s = np.zeros(CONTACT_SUM_FIELDS)
    for i in range(chunk_lo[c], chunk_lo[c + 1]):
        for kk in range(off[i], off[i + 1]):
            j = nbj[kk]
            d0, d1, d2, ny = pair_separation(le, x, i, j, box, ilx, ily, ilz, offset)
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            sig = radius[i] + radius[j]
            if r2 < sig * sig:
                r = math.sqrt(r2)
                n0, n1, n2 = d0 / r, d1 / r, d2 / r
                w0 = vp[i, 0] - vp[j, 0]
                if le is not None:
                    w0 = w0 - ny * jump
                w1 = vp[i, 1] - vp[j, 1]
                w2 = vp[i, 2] - vp[j, 2]
                xi_dot = -(w0 * n0 + w1 * n1 + w2 * n2)
                eta_p = eta_n
                eta_tp = eta_t
                if g > 0.0:  # unequal masses (sskt.dem.engine.contact.pair_damping)
                    sc = pair_damping_scale(g, inv_m[i], inv_m[j])
                    eta_p = eta_n * sc
                    eta_tp = eta_t * sc
                fn, en = lsd_normal(sig - r, xi_dot, k, eta_p, clip)
                F0, F1, F2 = fn * n0, fn * n1, fn * n2
                if fric is not None:
                    vt0, vt1, vt2 = contact_point_velocity(wp, radius[i], radius[j], i, j, n0, n1, n2, w0, w1, w2)
                    q0 = hist[HIST_SPRING, kk]
                    q1 = hist[HIST_SPRING + 1, kk]
                    q2 = hist[HIST_SPRING + 2, kk]
                    F0 += -k_t * q0 - eta_tp * vt0
                    F1 += -k_t * q1 - eta_tp * vt1
                    F2 += -k_t * q2 - eta_tp * vt2
                    s[11] += 0.5 * k_t * (q0 * q0 + q1 * q1 + q2 * q2)
                    s[12] += hist[HIST_SLIDING, kk]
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
    _store_row(out, c, s)


@njit(parallel=True, cache=True)
def contact_sums(le, fric, x, vp, wp, radius, box, shear_rate, offset, nbj, off, hist, law, chunk_lo):
    """Per-chunk sums over the pairs in contact (columns :data:`CONTACT_SUM_FIELDS`), same laws as the forces.

    ``nbj``/``off``/``hist`` is the engine's half list (each pair once); ``law`` = (k, η_n, clip, μ, k_t,
    η_t, g, 1/m) as for :func:`sskt.dem.engine.simulate.force_step`.
    The tangential force is −k_t ξ_t − η_t v_t from the stored (post-step) spring, which equals the
    force used, at or below the Coulomb limit.
    """
    nchunk = chunk_lo.shape[0] - 1
    out = np.zeros((nchunk, CONTACT_SUM_FIELDS))
    ilx, ily, ilz = 1.0 / box[0], 1.0 / box[1], 1.0 / box[2]
    jump = shear_rate * box[1]
    for c in prange(nchunk):
        # one call per chunk: the parallel region's body stays small, which is what makes it quick to compile
        _contact_chunk(np.int64(c), le, fric, x, vp, wp, radius, nbj, off, hist, law, box, offset, jump, ilx, ily, ilz,
                       chunk_lo, out)
    return out


contact_sums_serial = serial_twin(contact_sums)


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


def instantaneous(kin: np.ndarray, con: np.ndarray, spin: np.ndarray | None, n: int, volume: float,
                  shear_rate: float = 0.0, d: float = math.nan, rho: float = math.nan) -> dict:
    """Instantaneous quantities from the summed :func:`kinetic_sums`, :func:`contact_sums` and
    :func:`spin_sums` (None without spins), SI and, if γ̇ > 0, reduced (:mod:`sskt.theory.scales`; d [m],
    ρ [kg/m³]): T* = T_k/(dγ̇)², p* = p/(ρd²γ̇²), τ* = τ/(ρd²γ̇²)."""
    mtot = kin[0]
    u = kin[1:4] / mtot
    pk = np.array([kin[4] - mtot * u[0] * u[0], kin[5] - mtot * u[1] * u[1], kin[6] - mtot * u[2] * u[2],
                   kin[7] - mtot * u[0] * u[1], kin[8] - mtot * u[0] * u[2], kin[9] - mtot * u[1] * u[2]])
    V = con[2:11].reshape(3, 3)
    sym = 0.5 * (V + V.T)
    pc = np.array([sym[0, 0], sym[1, 1], sym[2, 2], sym[0, 1], sym[0, 2], sym[1, 2]])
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
