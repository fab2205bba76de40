"""Integration under Lees–Edwards shear, with optional friction and rotation (velocity-Verlet).

The same step as :mod:`sskt.dem.engine.simulate` (merged half-kicks; predicted full-step velocities vp and
spins ωp for the velocity-dependent forces; rebuild past a running bound), with:

* positions wrapped through the sliding boundary by :func:`sskt.dem.engine.lees_edwards.le_wrap_particle`
  (x ∓ δ, v_x ∓ γ̇L_y) and pair separations and relative velocities from
  :func:`~sskt.dem.engine.lees_edwards.le_min_image` (the image row's velocity jump γ̇L_y included);
* the rebuild bound Σ (max|c| + ½ γ̇ r_cut) Δt > skin/2 on peculiar speeds |c| (see
  :mod:`sskt.dem.engine.lees_edwards` for why this covers the sliding offset);
* if ``frictional``: the tangential law :func:`sskt.dem.engine.friction.tangential_force` per contact, its
  spring in the contact history (fields :data:`HIST_SPRING` .. +2, :data:`HIST_SLIDING`), torques,
  and spins ω integrated like v with I = m d²/10.

The normal law is :func:`sskt.dem.engine.contact.lsd_normal` and the contact events are those of the
periodic kernel. Energy dissipated by kind is accumulated per chunk (``acc_e``: normal dashpot,
tangential dashpot, Coulomb sliding [J]). With γ̇ = 0 and μ = 0 every operation reduces to the
periodic kernel's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .contact import lsd_normal
from .friction import tangential_force
from .lees_edwards import build_list_le, build_list_le_brute, le_min_image, le_wrap_particle, offset_at
from .partition import ACTIVE_ABOVE, HIST_NONBINARY, HIST_START, INACTIVE, cell_sort, transfer_history
from .simulate import (EV_BEGUN, EV_DURATION_BINARY_SUM, EV_DURATION_SUM, EV_ENDED, EV_ENDED_BINARY,
                       LOST_CONTACT, NOT_FINITE, OK, OVERFLOW, _crossing_step, _duration_bin)

#: History fields of the frictional model, after the periodic ones (start, nonbinary).
HIST_SPRING = 2
HIST_SLIDING = 5
HIST_FIELDS_FRICTION = 6
#: Names of the history columns, frictionless and frictional.
HIST_NAMES_FRICTION = ("start_step", "nonbinary", "spring_x", "spring_y", "spring_z", "sliding")

# energy accumulator columns (per chunk) [J]
DISS_NORMAL = 0
DISS_TANGENTIAL = 1
DISS_SLIDING = 2
DISS_FIELDS = 3


@njit(parallel=True, cache=True)
def kick_drift_le(x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, box, dt, shear_rate, offset, rotate,
                  chunk_lo, vmax_chunk, cross_chunk):
    """Merged kick + drift + predicted velocities, wrapped through the sliding boundary.

    Returns the largest peculiar speed max|c| [m/s] (c = v − γ̇(y − L_y/2) x̂ before the drift).
    ``cross_chunk[c]`` accumulates the net number of upward crossings (through y = L_y).
    """
    nchunk = chunk_lo.shape[0] - 1
    lx, ly, lz = box[0], box[1], box[2]
    jump = shear_rate * ly
    half_ly = 0.5 * ly
    for c in prange(nchunk):
        vm = 0.0
        net = 0
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            h = dt * inv_mass[i]
            a0 = h * f[i, 0]
            a1 = h * f[i, 1]
            a2 = h * f[i, 2]
            v0 = v[i, 0] + a0
            v1 = v[i, 1] + a1
            v2 = v[i, 2] + a2
            p0 = v0 + 0.5 * a0
            c0 = v0 - shear_rate * (x[i, 1] - half_ly)
            x0, x1, x2, v0n, crossed = le_wrap_particle(x[i, 0] + dt * v0, x[i, 1] + dt * v1, x[i, 2] + dt * v2,
                                                        v0, lx, ly, lz, offset, jump)
            if crossed != 0:
                p0 = p0 + (v0n - v0)
                net += crossed
            v[i, 0] = v0n
            v[i, 1] = v1
            v[i, 2] = v2
            vp[i, 0] = p0
            vp[i, 1] = v1 + 0.5 * a1
            vp[i, 2] = v2 + 0.5 * a2
            x[i, 0] = x0
            x[i, 1] = x1
            x[i, 2] = x2
            if rotate:
                g = dt * inv_inertia[i]
                b0 = g * tq[i, 0]
                b1 = g * tq[i, 1]
                b2 = g * tq[i, 2]
                w[i, 0] += b0
                w[i, 1] += b1
                w[i, 2] += b2
                wp[i, 0] = w[i, 0] + 0.5 * b0
                wp[i, 1] = w[i, 1] + 0.5 * b1
                wp[i, 2] = w[i, 2] + 0.5 * b2
            s = c0 * c0 + v1 * v1 + v2 * v2
            if not s <= vm:  # also propagates NaN
                vm = s
        vmax_chunk[c] = vm
        cross_chunk[c] += net
    m = 0.0
    for c in range(nchunk):
        if not vmax_chunk[c] <= m:
            m = vmax_chunk[c]
    return math.sqrt(m)


@njit(parallel=True, cache=True)
def force_step_le(x, vp, wp, radius, box, nbj, count, hist, c_prev, c_now, f, tq, k, eta_n, clip,
                  frictional, mu, k_t, eta_t, shear_rate, offset, dt, step, chunk_lo, acc, acc_e, dur_hist,
                  bins_per_step):
    """The pair loop under Lees–Edwards: normal (+ tangential) forces, torques and contact events.

    As :func:`sskt.dem.engine.simulate.force_step` (events counted for i < j). Relative velocities of a
    pair across the sliding boundary include the image's jump −n_y γ̇ L_y x̂. With ``frictional``
    the spring in ``hist[..., HIST_SPRING:HIST_SPRING+3]`` is advanced (each copy of a pair holds
    its own sign, the (j, i) copy the negative of the (i, j) one, to the bit) and reset when the
    contact ends.
    """
    nchunk = chunk_lo.shape[0] - 1
    nb = dur_hist.shape[1]
    lx, ly, lz = box[0], box[1], box[2]
    ilx, ily, ilz = 1.0 / lx, 1.0 / ly, 1.0 / lz
    jump = shear_rate * ly
    for c in prange(nchunk):
        begun = 0.0
        ended = 0.0
        ended_bin = 0.0
        dsum = 0.0
        dsum_bin = 0.0
        e_n = 0.0
        e_t = 0.0
        e_s = 0.0
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            fx = 0.0
            fy = 0.0
            fz = 0.0
            tx = 0.0
            ty = 0.0
            tz = 0.0
            ntouch = 0
            xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
            vi0, vi1, vi2 = vp[i, 0], vp[i, 1], vp[i, 2]
            ri = radius[i]
            for kk in range(count[i]):
                j = nbj[i, kk]
                d0, d1, d2, ny = le_min_image(xi0 - x[j, 0], xi1 - x[j, 1], xi2 - x[j, 2], lx, ly, lz, ilx, ily,
                                              ilz, offset)
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                sig = ri + radius[j]
                if r2 < sig * sig:
                    t0 = hist[i, kk, HIST_START]
                    r = math.sqrt(r2)
                    inv_r = 1.0 / r
                    n0 = d0 * inv_r
                    n1 = d1 * inv_r
                    n2 = d2 * inv_r
                    w0 = vi0 - vp[j, 0] - ny * jump
                    w1 = vi1 - vp[j, 1]
                    w2 = vi2 - vp[j, 2]
                    xi = sig - r
                    xi_dot = -(w0 * n0 + w1 * n1 + w2 * n2)
                    fn, _ = lsd_normal(xi, xi_dot, k, eta_n, clip)
                    fx += fn * n0
                    fy += fn * n1
                    fz += fn * n2
                    if i < j:
                        e_n += eta_n * xi_dot * xi_dot * dt
                    if frictional:
                        rj = radius[j]
                        a0 = ri * wp[i, 0] + rj * wp[j, 0]
                        a1 = ri * wp[i, 1] + rj * wp[j, 1]
                        a2 = ri * wp[i, 2] + rj * wp[j, 2]
                        u0 = w0 - (a1 * n2 - a2 * n1)
                        u1 = w1 - (a2 * n0 - a0 * n2)
                        u2 = w2 - (a0 * n1 - a1 * n0)
                        un = u0 * n0 + u1 * n1 + u2 * n2
                        s0, s1, s2, g0, g1, g2, sliding, wd, ws = tangential_force(
                            hist[i, kk, HIST_SPRING], hist[i, kk, HIST_SPRING + 1], hist[i, kk, HIST_SPRING + 2],
                            u0 - un * n0, u1 - un * n1, u2 - un * n2, n0, n1, n2, fn, k_t, eta_t, mu, dt)
                        hist[i, kk, HIST_SPRING] = s0
                        hist[i, kk, HIST_SPRING + 1] = s1
                        hist[i, kk, HIST_SPRING + 2] = s2
                        hist[i, kk, HIST_SLIDING] = sliding
                        fx += g0
                        fy += g1
                        fz += g2
                        # torque on i: (−r_i n) × F_t
                        tx -= ri * (n1 * g2 - n2 * g1)
                        ty -= ri * (n2 * g0 - n0 * g2)
                        tz -= ri * (n0 * g1 - n1 * g0)
                        if i < j:
                            e_t += wd
                            e_s += ws
                    ntouch += 1
                    if t0 > ACTIVE_ABOVE:
                        if c_prev[i] > 1 or c_prev[j] > 1:
                            hist[i, kk, HIST_NONBINARY] = 1.0
                    else:
                        hist[i, kk, HIST_START] = _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, xi, step)
                        hist[i, kk, HIST_NONBINARY] = 0.0
                        if i < j:
                            begun += 1.0
                elif c_prev[i] > 0 and hist[i, kk, HIST_START] > ACTIVE_ABOVE:
                    # live contacts of i are exactly its pairs that overlapped at the previous step:
                    # with c_prev[i] == 0 no separating pair needs its history read
                    t0 = hist[i, kk, HIST_START]
                    nonbinary = hist[i, kk, HIST_NONBINARY]
                    if c_prev[i] > 1 or c_prev[j] > 1:
                        nonbinary = 1.0
                    if i < j:
                        w0 = vi0 - vp[j, 0] - ny * jump
                        w1 = vi1 - vp[j, 1]
                        w2 = vi2 - vp[j, 2]
                        dur = _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, sig - math.sqrt(r2), step) - t0
                        ended += 1.0
                        dsum += dur
                        if nonbinary == 0.0:
                            ended_bin += 1.0
                            dsum_bin += dur
                        dur_hist[c, _duration_bin(dur, bins_per_step, nb)] += 1.0
                    hist[i, kk, HIST_START] = INACTIVE
                    hist[i, kk, HIST_NONBINARY] = 0.0
                    if frictional:
                        hist[i, kk, HIST_SPRING] = 0.0
                        hist[i, kk, HIST_SPRING + 1] = 0.0
                        hist[i, kk, HIST_SPRING + 2] = 0.0
                        hist[i, kk, HIST_SLIDING] = 0.0
            f[i, 0] = fx
            f[i, 1] = fy
            f[i, 2] = fz
            if frictional:
                tq[i, 0] = tx
                tq[i, 1] = ty
                tq[i, 2] = tz
            c_now[i] = ntouch
        acc[c, EV_BEGUN] += begun
        acc[c, EV_ENDED] += ended
        acc[c, EV_ENDED_BINARY] += ended_bin
        acc[c, EV_DURATION_SUM] += dsum
        acc[c, EV_DURATION_BINARY_SUM] += dsum_bin
        acc_e[c, 0] += e_n
        acc_e[c, 1] += e_t
        acc_e[c, 2] += e_s


@njit(parallel=True, cache=True)
def _permute(order, vecs, nvec, scal, ids, touch, vtmp, stmp, itmp, ttmp):
    """Gather every per-particle array into the new (cell) order in one parallel pass, then copy back."""
    n = order.shape[0]
    ns = scal.shape[0]
    for k in prange(n):
        o = order[k]
        for q in range(nvec):
            vtmp[q, k, 0] = vecs[q, o, 0]
            vtmp[q, k, 1] = vecs[q, o, 1]
            vtmp[q, k, 2] = vecs[q, o, 2]
        for q in range(ns):
            stmp[q, k] = scal[q, o]
        itmp[k] = ids[o]
        ttmp[0, k] = touch[0, o]
        ttmp[1, k] = touch[1, o]
    for k in prange(n):
        for q in range(nvec):
            vecs[q, k, 0] = vtmp[q, k, 0]
            vecs[q, k, 1] = vtmp[q, k, 1]
            vecs[q, k, 2] = vtmp[q, k, 2]
        for q in range(ns):
            scal[q, k] = stmp[q, k]
        ids[k] = itmp[k]
        touch[0, k] = ttmp[0, k]
        touch[1, k] = ttmp[1, k]


@njit(cache=True)
def rebuild_le(x, vecs, nvec, scal, ids, touch, nbj2, count2, hist2, cur, box, ncell, use_cells, skin, offset,
               cell_of, cell_start, order, inv_order, tmp3, tmp1, vtmp, stmp, itmp, ttmp):
    """Sort particles by cell, build the Lees–Edwards list into buffer 1 − cur, carry the history over.

    ``vecs[:nvec]`` (N, 3 each) are the per-particle vectors to permute besides x (v, vp, f, and ω, ωp,
    torque when they are in use: nvec = 6, else 3),
    ``scal`` (S, N) the scalars (radius first, then mass, 1/m, 1/I, ...). Returns (status, largest
    row); on OVERFLOW nothing has changed (see :func:`sskt.dem.engine.simulate.rebuild`). ``vtmp``, ``stmp``,
    ``itmp``, ``ttmp`` are scratch arrays shaped like ``vecs``, ``scal``, ``ids`` and ``touch``.
    """
    n = x.shape[0]
    new = 1 - cur
    cell_sort(x, box, ncell, cell_of, cell_start, order)
    for k in range(n):
        tmp3[k, 0] = x[order[k], 0]
        tmp3[k, 1] = x[order[k], 1]
        tmp3[k, 2] = x[order[k], 2]
        tmp1[k] = scal[0, order[k]]
    if use_cells:
        mx = build_list_le(tmp3, tmp1, box, ncell, cell_start, cell_of, skin, offset, nbj2[new], count2[new])
    else:
        mx = build_list_le_brute(tmp3, tmp1, box, skin, offset, nbj2[new], count2[new])
    if mx > nbj2.shape[2]:
        return OVERFLOW, mx
    for k in range(n):
        inv_order[order[k]] = k
    lost = transfer_history(order, inv_order, nbj2[cur], count2[cur], hist2[cur], nbj2[new], count2[new],
                            hist2[new])
    if lost > 0:
        return LOST_CONTACT, mx
    for k in range(n):
        x[k, 0] = tmp3[k, 0]
        x[k, 1] = tmp3[k, 1]
        x[k, 2] = tmp3[k, 2]
    _permute(order, vecs, nvec, scal, ids, touch, vtmp, stmp, itmp, ttmp)
    return OK, mx


@njit(cache=True)
def advance_le(n_steps, step, bound, cur, pending, need, t0, x, vecs, scal, ids, touch, nbj2, count2, hist2,
               box, ncell, use_cells, skin, rcut, cell_of, cell_start, order, inv_order, tmp3, tmp1, vtmp, stmp,
               itmp, ttmp, k, eta_n,
               clip, frictional, mu, k_t, eta_t, shear_rate, dt, chunk_lo, vmax_chunk, cross_chunk, acc, acc_e,
               dur_hist, bins_per_step):
    """Advance up to ``n_steps`` steps under Lees–Edwards; same contract as :func:`sskt.dem.engine.simulate.advance`.

    ``vecs`` = [v, vp, f, ω, ωp, torque] (views, permuted in place by rebuilds), ``scal`` =
    [radius, mass, 1/m, 1/I, I]. The offset at step s is δ(t0 + s Δt).
    """
    half_skin = 0.5 * skin
    affine = 0.5 * shear_rate * rcut
    lx, ly = box[0], box[1]
    done = 0
    rebuilds = 0
    mx = 0
    v = vecs[0]
    vp = vecs[1]
    f = vecs[2]
    w = vecs[3]
    wp = vecs[4]
    tq = vecs[5]
    radius = scal[0]
    inv_mass = scal[2]
    inv_inertia = scal[3]
    while done < n_steps:
        if not pending:
            offset = offset_at(shear_rate, lx, ly, t0 + (step + 1) * dt) if shear_rate != 0.0 else 0.0
            vmax = kick_drift_le(x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, box, dt, shear_rate, offset,
                                 frictional, chunk_lo, vmax_chunk, cross_chunk)
            if not math.isfinite(vmax):
                return NOT_FINITE, done, step, bound, cur, pending, need, mx, rebuilds
            bound += (vmax + affine) * dt
            step += 1
            pending = True
            need = bound > half_skin
        offset = offset_at(shear_rate, lx, ly, t0 + step * dt) if shear_rate != 0.0 else 0.0
        if need:
            status, mx = rebuild_le(x, vecs, 6 if frictional else 3, scal, ids, touch, nbj2, count2, hist2, cur,
                                    box, ncell, use_cells, skin, offset, cell_of, cell_start, order, inv_order,
                                    tmp3, tmp1, vtmp, stmp, itmp, ttmp)
            if status != OK:
                return status, done, step, bound, cur, pending, need, mx, rebuilds
            cur = 1 - cur
            bound = 0.0
            need = False
            rebuilds += 1
        force_step_le(x, vp, wp, radius, box, nbj2[cur], count2[cur], hist2[cur], touch[(step - 1) % 2],
                      touch[step % 2], f, tq, k, eta_n, clip, frictional, mu, k_t, eta_t, shear_rate, offset, dt,
                      step, chunk_lo, acc, acc_e, dur_hist, bins_per_step)
        pending = False
        done += 1
    return OK, done, step, bound, cur, pending, need, mx, rebuilds
