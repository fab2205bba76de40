"""Integration: velocity-Verlet over the state arrays, with the pair loop written once.

The step (merged half-kicks, as in a leapfrog, which is algebraically velocity-Verlet):

1. ``v ← v + Δt F/m`` (v holds v(t − Δt/2) on entry, v(t + Δt/2) after), ``x ← x + Δt v``, wrapped;
   ``vp ← v + ½Δt F/m`` is the predicted full-step velocity v(t + Δt) used by the dashpot (the
   force is velocity dependent; using the half-step velocity instead would shift e and t_c by
   O(β ω₀ Δt), about 0.3 % at e = 0.7 and n = 50). The same pass zeroes F and the contact counts
   the pair loop accumulates into.
2. If the running bound Σ max|v|Δt since the last rebuild exceeds skin/2, rebuild the list
   (cell sort, list, history transfer). Every overlapping pair is then guaranteed to be listed.
3. Pair loop (:func:`force_step`) over the half list (each pair once, Newton's third law): forces
   by :func:`sskt.dem.contact.lsd_normal`, added to i and subtracted from j, and the contact
   events (begin, end, duration, binary flag) accumulated per chunk.

The full-step velocity is v(t) = v(t − Δt/2) + ½Δt F(t)/m, formed only when measuring.

Threads and determinism: the pair loop runs over chunks of whole z-planes of cells. A row of chunk
c writes the force of its own particles and of their neighbours in the (backward) half-stencil,
which lie in the same or the previous z-plane, so in chunk c or c − 1 (chunk 0's in the last chunk,
across the periodic seam).
With an even number of chunks, the even chunks run in parallel first, then the odd ones: no two
running chunks write the same particle, and every sum is taken in an order fixed by the chunks
alone. Results are therefore bit-identical for any thread count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .contact import lsd_normal
from .partition import (
    ACTIVE_ABOVE,
    HIST_NONBINARY,
    HIST_START,
    INACTIVE,
    build_half_list,
    build_list_brute,
    cell_sort,
    compact_rows,
    row_offsets,
    transfer_history_csr,
)
from .space import min_image, wrap

# event accumulator columns (per chunk)
EV_BEGUN = 0
EV_ENDED = 1
EV_ENDED_BINARY = 2
EV_DURATION_SUM = 3  # [steps]
EV_DURATION_BINARY_SUM = 4  # [steps]
EV_FIELDS = 5

# driver status codes
OK = 0
OVERFLOW = 1
LOST_CONTACT = 2
NOT_FINITE = 3


@njit(parallel=True, cache=True)
def kick_drift(x, v, vp, f, inv_mass, box, dt, chunk_lo, vmax_chunk, c_next):
    """Step 1: merged kick + drift + predicted velocity; returns max |v(t+Δt/2)| [m/s].

    Zeroes ``f`` and ``c_next`` (the contact counts of the coming step), which :func:`force_step`
    accumulates into.
    """
    nchunk = chunk_lo.shape[0] - 1
    lx, ly, lz = box[0], box[1], box[2]
    for c in prange(nchunk):
        vm = 0.0
        for i in range(chunk_lo[c], chunk_lo[c + 1]):
            h = dt * inv_mass[i]
            a0 = h * f[i, 0]
            a1 = h * f[i, 1]
            a2 = h * f[i, 2]
            v0 = v[i, 0] + a0
            v1 = v[i, 1] + a1
            v2 = v[i, 2] + a2
            v[i, 0] = v0
            v[i, 1] = v1
            v[i, 2] = v2
            vp[i, 0] = v0 + 0.5 * a0
            vp[i, 1] = v1 + 0.5 * a1
            vp[i, 2] = v2 + 0.5 * a2
            x[i, 0] = wrap(x[i, 0] + dt * v0, lx)
            x[i, 1] = wrap(x[i, 1] + dt * v1, ly)
            x[i, 2] = wrap(x[i, 2] + dt * v2, lz)
            f[i, 0] = 0.0
            f[i, 1] = 0.0
            f[i, 2] = 0.0
            c_next[i] = 0
            s = v0 * v0 + v1 * v1 + v2 * v2
            if not s <= vm:  # also propagates NaN
                vm = s
        vmax_chunk[c] = vm
    m = 0.0
    for c in range(nchunk):
        if not vmax_chunk[c] <= m:
            m = vmax_chunk[c]
    return math.sqrt(m)


@njit(inline="always", cache=True)
def _crossing(xi_prev, xi_now):
    """Fraction τ ∈ [0, 1] of the last step at which the overlap crossed zero (linear interpolation)."""
    den = xi_prev - xi_now
    if den == 0.0:
        return 1.0
    tau = xi_prev / den
    if tau < 0.0:
        return 0.0
    if tau > 1.0:
        return 1.0
    return tau


@njit(inline="always", cache=True)
def _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, xi, step):
    """Fractional step at which the overlap of a pair crossed zero during step ``step``.

    d is the separation now, w the relative velocity, so d − wΔt is the separation a step ago and
    the overlap is interpolated linearly between the two (:func:`_crossing`); ``xi`` is the overlap now.
    """
    p0 = d0 - w0 * dt
    p1 = d1 - w1 * dt
    p2 = d2 - w2 * dt
    xi_prev = sig - math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    return step - 1.0 + _crossing(xi_prev, xi)


@njit(inline="always", cache=True)
def _duration_bin(dur, bins_per_step, nb):
    """Bin of the contact-duration histogram for a duration ``dur`` [steps] (last bin open)."""
    b = int(dur * bins_per_step)
    if b >= nb:
        return nb - 1
    if b < 0:
        return 0
    return b


@njit(inline="always", cache=True)
def _pair_entries(e0, e1, rowid, x, vp, radius, nbj, hist, c_prev, c_now, f, k, eta_n, clip, dt, step, box, track,
                  acc_c, dur_c, bins_per_step):
    """The pair loop over entries [e0, e1) of the half list (entry e is the pair (rowid[e], nbj[e]));
    events into ``acc_c``, ``dur_c``.

    One flat loop over the entries rather than a loop over rows with an inner loop over each row's
    0–3 entries: a row's length is unpredictable, so the inner loop's exit costs a branch miss per
    particle, and the per-row loads and force updates are paid even by the many rows without a
    contact. Here a particle's force is touched only by the pairs in contact. Measured at N = 10⁵,
    1 thread: the pair pass alone, on a fresh state, 6.7 ns per particle against 15.8 ns for the row
    loop; whole runs of the benchmark case, 19.6 against 27.9 ns per particle-step.
    """
    nb = dur_c.shape[0]
    lx, ly, lz = box[0], box[1], box[2]
    ilx, ily, ilz = 1.0 / lx, 1.0 / ly, 1.0 / lz
    for kk in range(e0, e1):
        i = rowid[kk]
        j = nbj[kk]
        d0 = min_image(x[i, 0] - x[j, 0], lx, ilx)
        d1 = min_image(x[i, 1] - x[j, 1], ly, ily)
        d2 = min_image(x[i, 2] - x[j, 2], lz, ilz)
        r2 = d0 * d0 + d1 * d1 + d2 * d2
        sig = radius[i] + radius[j]
        if r2 < sig * sig:
            r = math.sqrt(r2)
            inv_r = 1.0 / r
            n0 = d0 * inv_r
            n1 = d1 * inv_r
            n2 = d2 * inv_r
            w0 = vp[i, 0] - vp[j, 0]
            w1 = vp[i, 1] - vp[j, 1]
            w2 = vp[i, 2] - vp[j, 2]
            xi = sig - r
            xi_dot = -(w0 * n0 + w1 * n1 + w2 * n2)
            fn, _ = lsd_normal(xi, xi_dot, k, eta_n, clip)
            g0 = fn * n0
            g1 = fn * n1
            g2 = fn * n2
            f[i, 0] += g0
            f[i, 1] += g1
            f[i, 2] += g2
            f[j, 0] -= g0
            f[j, 1] -= g1
            f[j, 2] -= g2
            c_now[i] += 1
            c_now[j] += 1
            if not track:
                continue
            if hist[kk, HIST_START] > ACTIVE_ABOVE:
                if c_prev[i] > 1 or c_prev[j] > 1:
                    hist[kk, HIST_NONBINARY] = 1.0
            else:
                hist[kk, HIST_START] = _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, xi, step)
                hist[kk, HIST_NONBINARY] = 0.0
                acc_c[EV_BEGUN] += 1.0
        # a live contact overlapped at the previous step, so both partners had c_prev > 0: only
        # then can a separated pair have a history to close (and only then is it read)
        elif track and c_prev[i] > 0 and c_prev[j] > 0 and hist[kk, HIST_START] > ACTIVE_ABOVE:
            t0 = hist[kk, HIST_START]
            nonbinary = hist[kk, HIST_NONBINARY]
            if c_prev[i] > 1 or c_prev[j] > 1:
                nonbinary = 1.0
            w0 = vp[i, 0] - vp[j, 0]
            w1 = vp[i, 1] - vp[j, 1]
            w2 = vp[i, 2] - vp[j, 2]
            dur = _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, sig - math.sqrt(r2), step) - t0
            acc_c[EV_ENDED] += 1.0
            acc_c[EV_DURATION_SUM] += dur
            if nonbinary == 0.0:
                acc_c[EV_ENDED_BINARY] += 1.0
                acc_c[EV_DURATION_BINARY_SUM] += dur
            dur_c[_duration_bin(dur, bins_per_step, nb)] += 1.0
            hist[kk, HIST_START] = INACTIVE
            hist[kk, HIST_NONBINARY] = 0.0


@njit(parallel=True, cache=True)
def force_step(x, vp, radius, box, nbj, off, rowid, hist, c_prev, c_now, f, k, eta_n, clip, dt, step,
               fclo, acc, dur_hist, bins_per_step, track):
    """Step 3: the pair loop — forces and contact events at step ``step``.

    ``f`` and ``c_now`` must be zero on entry (:func:`kick_drift` zeroes them); each listed pair
    (i, j) of the half list adds its LSD force (:func:`lsd_normal`) to i and subtracts it from j,
    and counts one contact for each. A pair that was not in contact begins one (start time
    interpolated within the step); a live contact is marked non-binary if either partner touched a
    third particle at the previous step (``c_prev`` > 1); a live contact that no longer overlaps
    ends, and its duration (interpolated ends) and binary flag are accumulated.

    ``fclo`` are the chunk boundaries (whole z-planes, an even number of chunks, or one chunk for a
    brute-force list); see the module docstring for why two phases of parallel chunks are safe.
    Chunk c is the entries of its rows, ``off[fclo[c]]:off[fclo[c + 1]]`` (:func:`_pair_entries`).
    ``track = False`` computes forces only (no history, no events): for benchmarks of the cost of
    the contact statistics; a run always tracks.
    """
    nchunk = fclo.shape[0] - 1
    if nchunk == 1:
        _pair_entries(off[fclo[0]], off[fclo[1]], rowid, x, vp, radius, nbj, hist, c_prev, c_now, f, k, eta_n, clip,
                      dt, step, box, track, acc[0], dur_hist[0], bins_per_step)
        return
    for phase in range(2):
        for h in prange(nchunk // 2):
            c = 2 * h + phase
            _pair_entries(off[fclo[c]], off[fclo[c + 1]], rowid, x, vp, radius, nbj, hist, c_prev, c_now, f, k,
                          eta_n, clip, dt, step, box, track, acc[c], dur_hist[c], bins_per_step)


@njit(parallel=True, cache=True)
def _gather3(a, order, tmp):
    n = a.shape[0]
    for k in prange(n):
        o = order[k]
        tmp[k, 0] = a[o, 0]
        tmp[k, 1] = a[o, 1]
        tmp[k, 2] = a[o, 2]


@njit(parallel=True, cache=True)
def _copy3(src, dst):
    for k in prange(src.shape[0]):
        dst[k, 0] = src[k, 0]
        dst[k, 1] = src[k, 1]
        dst[k, 2] = src[k, 2]


@njit(parallel=True, cache=True)
def _permute_scalars(order, radius, mass, inv_mass, ids, touch, t1, t2, t3, ti, tt):
    n = order.shape[0]
    for k in prange(n):
        o = order[k]
        t1[k] = radius[o]
        t2[k] = mass[o]
        t3[k] = inv_mass[o]
        ti[k] = ids[o]
        tt[0, k] = touch[0, o]
        tt[1, k] = touch[1, o]
    for k in prange(n):
        radius[k] = t1[k]
        mass[k] = t2[k]
        inv_mass[k] = t3[k]
        ids[k] = ti[k]
        touch[0, k] = tt[0, k]
        touch[1, k] = tt[1, k]


@njit(cache=True)
def rebuild(x, v, vp, f, radius, mass, inv_mass, ids, touch, rows, count, nbj2, off2, rowid, hist2, cur, box, ncell,
            use_cells, skin, cell_of, cell_start, order, inv_order, tmp3, tmp1, fplanes, fclo, strict=True):
    """Sort particles by cell, build the half list into buffer 1 − cur, carry the history over.

    Also sets the pair-loop chunk boundaries ``fclo`` (the first particle of z-plane ``fplanes[c]``;
    with a brute-force list, the single chunk [0, N)).

    Returns (status, largest row, total entries). On OVERFLOW (a row longer than ``rows.shape[1]``
    or more entries than ``nbj2.shape[1]``) nothing has changed (particles unsorted, old list
    intact): grow and call again. On success the particle arrays are permuted and the caller must
    switch to list buffer 1 − cur.
    """
    n = x.shape[0]
    new = 1 - cur
    cell_sort(x, box, ncell, cell_of, cell_start, order)
    _gather3(x, order, tmp3)
    for k in range(n):
        tmp1[k] = radius[order[k]]
    if use_cells:
        mx = build_half_list(tmp3, tmp1, box, ncell, cell_start, skin, rows, count)  # each pair once
    else:
        mx = build_list_brute(tmp3, tmp1, box, skin, rows, count, True)
    if mx > rows.shape[1]:
        return OVERFLOW, mx, 0
    total = row_offsets(count, off2[new])  # writes only the new buffer: the current list stays intact
    if total > nbj2.shape[1]:
        return OVERFLOW, mx, total
    compact_rows(rows, count, off2[new], nbj2[new], rowid)
    if use_cells:
        plane = ncell[0] * ncell[1]
        for c in range(fplanes.shape[0]):
            fclo[c] = cell_start[fplanes[c] * plane]
    else:
        fclo[0] = 0
        fclo[fclo.shape[0] - 1] = n
    for k in range(n):
        inv_order[order[k]] = k
    lost = transfer_history_csr(order, inv_order, nbj2[cur], off2[cur], hist2[cur], nbj2[new], off2[new],
                                hist2[new])
    if lost > 0 and strict:  # not strict: history is not being tracked (benchmarks)
        return LOST_CONTACT, mx, total
    _copy3(tmp3, x)
    _gather3(v, order, tmp3)
    _copy3(tmp3, v)
    _gather3(vp, order, tmp3)
    _copy3(tmp3, vp)
    _gather3(f, order, tmp3)
    _copy3(tmp3, f)
    _permute_scalars(order, radius, mass, inv_mass, ids, touch, tmp1, np.empty_like(tmp1),
                     np.empty_like(tmp1), np.empty_like(ids), np.empty_like(touch))
    return OK, mx, total


@njit(cache=True)
def advance(n_steps, step, bound, cur, pending, need, x, v, vp, f, radius, mass, inv_mass, ids, touch,
            rows, count, nbj2, off2, rowid, hist2, box, ncell, use_cells, skin, cell_of, cell_start, order, inv_order,
            tmp3, tmp1, fplanes, fclo, k, eta_n, clip, dt, chunk_lo, vmax_chunk, acc, dur_hist, bins_per_step, track):
    """Advance up to ``n_steps`` velocity-Verlet steps; the whole loop runs compiled.

    Returns (status, steps_done, step, bound, cur, pending, need, largest_row, total_entries, n_rebuilds).
    ``pending``/``need`` describe a step interrupted by a list overflow (drift done, rebuild and
    forces not): after growing the capacity the caller passes them back and the step is redone.
    """
    half_skin = 0.5 * skin
    done = 0
    rebuilds = 0
    mx = 0
    total = 0
    while done < n_steps:
        if not pending:
            vmax = kick_drift(x, v, vp, f, inv_mass, box, dt, chunk_lo, vmax_chunk, touch[(step + 1) % 2])
            if not math.isfinite(vmax):
                return NOT_FINITE, done, step, bound, cur, pending, need, mx, total, rebuilds
            bound += vmax * dt
            step += 1
            pending = True
            need = bound > half_skin
        if need:
            status, mx, total = rebuild(x, v, vp, f, radius, mass, inv_mass, ids, touch, rows, count, nbj2, off2,
                                        rowid, hist2, cur,
                                 box, ncell, use_cells, skin, cell_of, cell_start, order, inv_order, tmp3, tmp1,
                                 fplanes, fclo, track)
            if status != OK:
                return status, done, step, bound, cur, pending, need, mx, total, rebuilds
            cur = 1 - cur
            bound = 0.0
            need = False
            rebuilds += 1
        force_step(x, vp, radius, box, nbj2[cur], off2[cur], rowid, hist2[cur], touch[(step - 1) % 2],
                   touch[step % 2], f, k, eta_n, clip, dt, step, fclo, acc, dur_hist, bins_per_step, track)
        pending = False
        done += 1
    return OK, done, step, bound, cur, pending, need, mx, total, rebuilds
