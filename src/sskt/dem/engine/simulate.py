"""Integration: velocity-Verlet over the state arrays, with the pair loop written once.

The step (merged half-kicks, as in a leapfrog, which is algebraically velocity-Verlet):

1. ``v ← v + Δt F/m`` (v holds v(t − Δt/2) on entry, v(t + Δt/2) after), ``x ← x + Δt v``, wrapped;
   ``vp ← v + ½Δt F/m`` is the predicted full-step velocity v(t + Δt) used by the dashpot (the
   force is velocity dependent; using the half-step velocity instead would shift e and t_c by
   O(β ω₀ Δt), about 0.3 % at e = 0.7 and n = 50). The same pass zeroes F and the contact counts
   the pair loop accumulates into.
2. If the running bound Σ max|v|Δt since the last rebuild exceeds skin/2, rebuild the list
   (cell sort, list, history transfer). Every overlapping pair is then guaranteed to be listed.
3. Pair loop over the half list (each pair once, Newton's third law): forces by
   :func:`sskt.dem.engine.contact.lsd_normal`, added to i and subtracted from j, and the contact events
   (begin, end, duration, binary flag) accumulated per chunk.

The full-step velocity is v(t) = v(t − Δt/2) + ½Δt F(t)/m, formed only when measuring.

Chunks, threads and determinism. Particles are sorted by cell, z-plane by z-plane, and the
(backward) half-stencil puts the partners of a row of plane q in plane q or q − 1 (plane 0's in
the last plane, across the periodic seam). The pair loop runs over chunks of at least
:data:`sskt.dem.engine.partition.MIN_CHUNK_PLANES` consecutive planes, each in two parts:

* first part: the rows of every plane of the chunk but its first. They write forces of the
  chunk's own planes only;
* second part: the rows of the chunk's first plane, which write that plane and the last plane of
  the chunk before, so it must follow the first part of both chunks. With at least two planes per
  chunk, no two second parts write the same plane.

Each thread takes a contiguous block of chunks and does both parts of each chunk in turn, while
its data are still in cache; the second part of a block's first chunk waits until every block is
done (:func:`_sweep`). A force therefore receives its terms in an order fixed by the chunks, which
depend on the cell grid alone: results are bit-identical for any thread count.

The fused step. Between two list builds (all but the step that rebuilds), the first part of a
chunk does the kick/drift of step 1 as well, plane by plane just ahead of the rows that need it:
kick plane q, then the rows of plane q, which read planes q and q − 1, both just kicked
(:func:`fused_step`). A plane's force from the previous step is complete before it is kicked,
since the rows that add to it (planes q and q + 1) all ran in the previous step. The pair loop
then reads from cache what the kick has just written, instead of from memory a second time, which
keeps the cost per particle-step nearly flat once the arrays outgrow the last-level cache. The
arithmetic and the order of every sum are those of the unfused step (kick pass, then
:func:`force_step`), so the two agree bitwise. A step may be fused only if it cannot trigger a
rebuild, which is known beforehand from a rigorous bound on max|v| (see :func:`advance`).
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


@njit(inline="always", cache=True)
def _kick_range(lo, hi, x, v, vp, f, inv_mass, lx, ly, lz, dt, c_next, vm):
    """Kick/drift particles [lo, hi) (step 1 of the module docstring); returns max(vm, max |v|²)."""
    for i in range(lo, hi):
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
    return vm


@njit(parallel=True, cache=True)
def kick_drift(x, v, vp, f, inv_mass, box, dt, chunk_lo, vmax_chunk, c_next):
    """Step 1: merged kick + drift + predicted velocity; returns max |v(t+Δt/2)| [m/s].

    Zeroes ``f`` and ``c_next`` (the contact counts of the coming step), which :func:`force_step`
    accumulates into.
    """
    nchunk = chunk_lo.shape[0] - 1
    lx, ly, lz = box[0], box[1], box[2]
    for c in prange(nchunk):
        vmax_chunk[c] = _kick_range(chunk_lo[c], chunk_lo[c + 1], x, v, vp, f, inv_mass, lx, ly, lz, dt, c_next, 0.0)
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


@njit(cache=True)
def _pair_entries(e0, e1, rowid, x, vp, radius, nbj, hist, c_prev, c_now, f, k, eta_n, clip, dt, step, box, track,
                  acc_c, dur_c, bins_per_step, fnm, cm):
    """The pair loop over entries [e0, e1) of the half list (entry e is the pair (rowid[e], nbj[e]));
    events into ``acc_c``, ``dur_c``.

    Returns (max(fnm, max |F_n| over the contacts) [N], max(cm, largest contact count reached)),
    from which :func:`advance` bounds the next step's max|v|.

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
        # read for every entry (when tracking): a sequential stream, where reads of the contacts'
        # entries alone would be scattered misses once the list outgrows the cache
        live = track and hist[kk, HIST_START] > ACTIVE_ABOVE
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
            afn = abs(fn)
            if not afn <= fnm:  # also propagates NaN
                fnm = afn
            ci = c_now[i] + 1
            cj = c_now[j] + 1
            c_now[i] = ci
            c_now[j] = cj
            if ci > cm:
                cm = ci
            if cj > cm:
                cm = cj
            if not track:
                continue
            if live:
                if c_prev[i] > 1 or c_prev[j] > 1:
                    hist[kk, HIST_NONBINARY] = 1.0
            else:
                hist[kk, HIST_START] = _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, xi, step)
                hist[kk, HIST_NONBINARY] = 0.0
                acc_c[EV_BEGUN] += 1.0
        elif live:  # a live contact that no longer overlaps has ended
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
    return fnm, cm


@njit(cache=True)
def _first_plane(c, x, vp, radius, box, nbj, off, rowid, hist, c_prev, c_now, f, k, eta_n, clip, dt, step, fplanes,
                 pstart, acc, dur_hist, bins_per_step, track, fbound):
    """Second part of chunk c: the rows of its first plane (they write the chunk before, too)."""
    q = fplanes[c]
    fnm, cm = _pair_entries(off[pstart[q]], off[pstart[q + 1]], rowid, x, vp, radius, nbj, hist, c_prev, c_now, f, k,
                            eta_n, clip, dt, step, box, track, acc[c], dur_hist[c], bins_per_step, fbound[c, 1],
                            int(fbound[c, 2]))
    fbound[c, 1] = fnm
    fbound[c, 2] = cm


@njit(cache=True)
def _chunk_rest(c, fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip,
                dt, step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound):
    """First part of chunk c: the rows of all its planes but the first, which write the chunk's own
    planes only. ``fuse``: kick/drift each plane just before its rows (:func:`fused_step`)."""
    q0 = fplanes[c]
    lx, ly, lz = box[0], box[1], box[2]
    vm = 0.0
    fnm = 0.0
    cm = 0
    for q in range(q0, fplanes[c + 1]):
        if fuse:
            vm = _kick_range(pstart[q], pstart[q + 1], x, v, vp, f, inv_mass, lx, ly, lz, dt, c_now, vm)
        if q > q0:
            fnm, cm = _pair_entries(off[pstart[q]], off[pstart[q + 1]], rowid, x, vp, radius, nbj, hist, c_prev, c_now,
                                    f, k, eta_n, clip, dt, step, box, track, acc[c], dur_hist[c], bins_per_step, fnm, cm)
    if fuse:
        fbound[c, 0] = vm
    fbound[c, 1] = fnm
    fbound[c, 2] = cm


@njit(cache=True)
def _block(t, nblock, fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip,
           dt, step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound):
    """Block t of ``nblock`` (:func:`_sweep`): both parts of each of its chunks, but the second part
    of its first chunk."""
    nchunk = fplanes.shape[0] - 1
    c0 = t * nchunk // nblock
    for c in range(c0, (t + 1) * nchunk // nblock):
        _chunk_rest(c, fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n,
                    clip, dt, step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound)
        if c > c0:
            _first_plane(c, x, vp, radius, box, nbj, off, rowid, hist, c_prev, c_now, f, k, eta_n, clip, dt, step,
                         fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound)


@njit(parallel=True, cache=True)
def _sweep(fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip, dt, step,
           fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound, nblock):
    """The pair loop (and with ``fuse`` the kick/drift) over all chunks, on ``nblock`` threads.

    Chunk c is done in two parts (see the module docstring): its rows but the first plane's, then
    the first plane's, which must wait for chunk c − 1's first part. Each thread takes a contiguous
    block of chunks and does both parts of each chunk in turn, so that the second part finds its
    data still in cache; only the first chunk of a block waits for its second part until all
    blocks are done. Every force still receives its terms in the same order (first part, then
    second part, chunk by chunk), whatever ``nblock`` is.
    """
    nchunk = fplanes.shape[0] - 1
    for t in prange(nblock):
        _block(t, nblock, fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n,
               clip, dt, step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound)
    for t in prange(nblock):
        _first_plane(t * nchunk // nblock, x, vp, radius, box, nbj, off, rowid, hist, c_prev, c_now, f, k, eta_n, clip,
                     dt, step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound)


@njit(cache=True)
def _sweep_any(fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip, dt,
               step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound, nthreads):
    """:func:`_sweep` on ``min(nthreads, chunks)`` threads; on one, the same two calls without a
    parallel region (its launch, about 1 µs each, is a few ns per particle-step at N = 10³)."""
    nblock = max(1, min(nthreads, fplanes.shape[0] - 1))
    if nblock == 1:
        _block(0, 1, fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip,
               dt, step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound)
        _first_plane(0, x, vp, radius, box, nbj, off, rowid, hist, c_prev, c_now, f, k, eta_n, clip, dt, step,
                     fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound)
    else:
        _sweep(fuse, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip, dt,
               step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound, nblock)


@njit(cache=True)
def force_step(x, vp, radius, box, nbj, off, rowid, hist, c_prev, c_now, f, k, eta_n, clip, dt, step,
               fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound, nthreads):
    """Step 3: the pair loop — forces and contact events at step ``step``.

    ``f`` and ``c_now`` must be zero on entry (:func:`kick_drift` zeroes them); each listed pair
    (i, j) of the half list adds its LSD force (:func:`lsd_normal`) to i and subtracts it from j,
    and counts one contact for each. A pair that was not in contact begins one (start time
    interpolated within the step); a live contact is marked non-binary if either partner touched a
    third particle at the previous step (``c_prev`` > 1); a live contact that no longer overlaps
    ends, and its duration (interpolated ends) and binary flag are accumulated.

    ``fplanes`` are the chunks' z-plane boundaries and ``pstart`` the first particle of each plane
    (a brute-force list is one chunk of one plane); the rows of plane q are the entries
    ``off[pstart[q]]:off[pstart[q + 1]]`` (:func:`_pair_entries`), done in the order of
    :func:`_sweep`. ``fbound[c, 1:3]`` receive chunk c's largest |F_n| [N] and contact count.
    ``track = False`` computes forces only (no history, no events): for benchmarks of the cost of
    the contact statistics; a run always tracks. ``nthreads``: the Numba thread count (it sets how
    the chunks are shared out, never the result).
    """
    # v and inv_mass are not used unfused: vp and radius stand in (same types, one compilation)
    _sweep_any(False, x, vp, vp, f, radius, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip, dt, step,
               fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound, nthreads)


@njit(cache=True)
def fused_step(x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip, dt, step,
               fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound, nthreads):
    """Steps 1 and 3 in one sweep (no rebuild): bitwise the same as :func:`kick_drift` then
    :func:`force_step`; returns max |v(t+Δt/2)| [m/s].

    ``c_now`` is zeroed plane by plane by the kick (it is the ``c_next`` of :func:`kick_drift`).
    """
    _sweep_any(True, x, v, vp, f, inv_mass, radius, box, nbj, off, rowid, hist, c_prev, c_now, k, eta_n, clip, dt,
               step, fplanes, pstart, acc, dur_hist, bins_per_step, track, fbound, nthreads)
    m = 0.0
    for c in range(fbound.shape[0]):
        if not fbound[c, 0] <= m:
            m = fbound[c, 0]
    return math.sqrt(m)


@njit(cache=True)
def accel_bound(fbound, inv_mass_max):
    """Upper bound of max_i |F_i|/m_i [m/s²] after a pair loop: largest contact count × largest |F_n| / m_min.

    |F_i| ≤ Σ_j |F_n,ij| ≤ c_i max |F_n|; NaN if a force was not finite.
    """
    fnm = 0.0
    cm = 0.0
    for c in range(fbound.shape[0]):
        if not fbound[c, 1] <= fnm:
            fnm = fbound[c, 1]
        if fbound[c, 2] > cm:
            cm = fbound[c, 2]
    return cm * fnm * inv_mass_max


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
            use_cells, skin, cell_of, cell_start, order, inv_order, tmp3, tmp1, pstart, strict=True):
    """Sort particles by cell, build the half list into buffer 1 − cur, carry the history over.

    Also sets ``pstart``, the first particle of each z-plane of cells (with a brute-force list, the
    single "plane" [0, N)).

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
        for q in range(pstart.shape[0]):
            pstart[q] = cell_start[q * plane]
    else:
        pstart[0] = 0
        pstart[1] = n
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
def advance(n_steps, step, bound, cur, pending, need, vmax, amax, x, v, vp, f, radius, mass, inv_mass, ids, touch,
            rows, count, nbj2, off2, rowid, hist2, box, ncell, use_cells, skin, cell_of, cell_start, order, inv_order,
            tmp3, tmp1, fplanes, pstart, fbound, inv_mass_max, k, eta_n, clip, dt, chunk_lo, vmax_chunk, acc, dur_hist,
            bins_per_step, track, nthreads, fuse=True):
    """Advance up to ``n_steps`` velocity-Verlet steps; the whole loop runs compiled.

    Returns (status, steps_done, step, bound, cur, pending, need, vmax, amax, largest_row,
    total_entries, n_rebuilds, n_fused). ``pending``/``need`` describe a step interrupted by a list overflow
    (drift done, rebuild and forces not): after growing the capacity the caller passes them back
    and the step is redone. ``vmax`` [m/s] is max|v| after the last kick and ``amax`` [m/s²] an upper
    bound of max|F|/m after the last pair loop (:func:`accel_bound`); pass ``inf`` when unknown.

    The next kick gives |v| ≤ vmax + Δt·amax, so when bound + (vmax + Δt·amax)Δt ≤ skin/2 the
    step cannot trigger a rebuild and is fused (:func:`fused_step`); otherwise it is taken
    unfused, and the rebuild rule decides on the exact max|v| as always. Fusing therefore never
    changes when the list is rebuilt, and the trajectory is bitwise that of unfused steps.
    ``fuse = False`` takes every step unfused (for benchmarks and tests); ``nthreads`` is the Numba
    thread count, which shares out the chunks (:func:`_sweep`) but never changes a result.
    """
    half_skin = 0.5 * skin
    done = 0
    rebuilds = 0
    fused = 0
    mx = 0
    total = 0
    while done < n_steps:
        # the relative margin covers the rounding of the bound (a few ulps)
        if fuse and not pending and bound + (vmax + dt * amax) * dt * (1.0 + 1e-9) <= half_skin:
            s = step + 1
            vmax = fused_step(x, v, vp, f, inv_mass, radius, box, nbj2[cur], off2[cur], rowid, hist2[cur],
                              touch[(s - 1) % 2], touch[s % 2], k, eta_n, clip, dt, s, fplanes, pstart, acc,
                              dur_hist, bins_per_step, track, fbound, nthreads)
            step = s
            if not math.isfinite(vmax):
                return NOT_FINITE, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
            bound += vmax * dt
            amax = accel_bound(fbound, inv_mass_max)
            done += 1
            fused += 1
            continue
        if not pending:
            vmax = kick_drift(x, v, vp, f, inv_mass, box, dt, chunk_lo, vmax_chunk, touch[(step + 1) % 2])
            if not math.isfinite(vmax):
                return NOT_FINITE, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
            bound += vmax * dt
            step += 1
            pending = True
            need = bound > half_skin
        if need:
            status, mx, total = rebuild(x, v, vp, f, radius, mass, inv_mass, ids, touch, rows, count, nbj2, off2,
                                        rowid, hist2, cur, box, ncell, use_cells, skin, cell_of, cell_start, order,
                                        inv_order, tmp3, tmp1, pstart, track)
            if status != OK:
                return status, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
            cur = 1 - cur
            bound = 0.0
            need = False
            rebuilds += 1
        force_step(x, vp, radius, box, nbj2[cur], off2[cur], rowid, hist2[cur], touch[(step - 1) % 2],
                   touch[step % 2], f, k, eta_n, clip, dt, step, fplanes, pstart, acc, dur_hist, bins_per_step, track,
                   fbound, nthreads)
        amax = accel_bound(fbound, inv_mass_max)
        pending = False
        done += 1
    return OK, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
