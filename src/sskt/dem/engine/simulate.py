"""Integration: velocity-Verlet over the state arrays, with the pair loop written once for every
boundary and contact law.

Two choices are fixed per run and passed to every kernel as flags that are fixed when it compiles:
the literal True for on, None for off (:mod:`sskt.dem.engine.specialize`). Each combination is its own
compiled, cached specialization, and the branches of an option that is off (tested ``flag is not
None``) are removed before Numba types the function, so their code is not compiled at all:

* ``le``: Lees–Edwards sliding-brick boundaries (flow x, gradient y; :mod:`sskt.dem.engine.lees_edwards`),
  else the periodic cube. Pair separations and relative velocities come from
  :func:`~sskt.dem.engine.lees_edwards.le_min_image` (the image row's velocity jump γ̇L_y included), particles
  are wrapped through the sliding boundary by :func:`~sskt.dem.engine.lees_edwards.le_wrap_particle`, and the
  rebuild bound runs on peculiar speeds. With γ̇ = 0 every one of these operations gives the periodic
  result bit for bit.
* ``fric``: the tangential law :func:`sskt.dem.engine.friction.tangential_force` per contact (its spring in
  the contact history, fields :data:`~sskt.dem.engine.partition.HIST_SPRING` .. + 2 and
  :data:`~sskt.dem.engine.partition.HIST_SLIDING`), torques, and spins ω integrated like v with
  I = m d²/10. With μ = 0 the tangential force and torques are exactly zero.

The step (merged half-kicks, as in a leapfrog, which is algebraically velocity-Verlet):

1. ``v ← v + Δt F/m`` (v holds v(t − Δt/2) on entry, v(t + Δt/2) after), ``x ← x + Δt v``, wrapped;
   ``vp ← v + ½Δt F/m`` is the predicted full-step velocity v(t + Δt) used by the dashpot (the
   force is velocity dependent; using the half-step velocity instead would shift e and t_c by
   O(β ω₀ Δt), about 0.3 % at e = 0.7 and n = 50); spins likewise (ω, ωp from the torque). The same
   pass zeroes F, the torque and the contact counts the pair loop accumulates into.
2. If the running bound Σ (max|c| + ½γ̇ r_cut) Δt since the last rebuild exceeds skin/2 (c the
   peculiar velocity; c = v in a periodic box), rebuild the list (cell sort, list, history
   transfer). Every overlapping pair is then guaranteed to be listed.
3. Pair loop over the half list (each pair once, Newton's third law): the normal force
   :func:`sskt.dem.engine.contact.lsd_normal` (and the tangential force and both torques), added to i and
   subtracted from j, and the contact events (begin, end, duration, binary flag) and the energy
   dissipated (normal dashpot, tangential dashpot, Coulomb sliding; sheared or frictional runs)
   accumulated per chunk. Where lists last long, the loop visits the pruned list instead, the entries
   that can touch before the next prune (:func:`select_entries`), which gives the same result bit for bit.

The full-step velocity is v(t) = v(t − Δt/2) + ½Δt F(t)/m, formed only when measuring.

Chunks, threads and determinism. Particles are sorted by cell, z-plane by z-plane, and the
(backward) half-stencil puts the partners of a row of plane q in plane q or q − 1 (plane 0's in
the last plane, across the periodic seam; the sliding boundary is in y and changes none of this).
The pair loop runs over chunks of at least :data:`sskt.dem.engine.partition.MIN_CHUNK_PLANES` consecutive
planes, each in two parts:

* first part: the rows of every plane of the chunk but its first. They write forces of the
  chunk's own planes only;
* second part: the rows of the chunk's first plane, which write that plane and the last plane of
  the chunk before, so it must follow the first part of both chunks. With at least two planes per
  chunk, no two second parts write the same plane.

Each thread takes a contiguous block of chunks and does both parts of each chunk in turn, while
its data are still in cache; the second part of a block's first chunk waits until every block is
done (:func:`_sweep`). A force (and a torque) therefore receives its terms in an order fixed by the
chunks, which depend on the cell grid alone: results are bit-identical for any thread count.

The fused step. Between two list builds (all but the step that rebuilds), the first part of a
chunk does the kick/drift of step 1 as well, plane by plane just ahead of the rows that need it:
kick plane q, then the rows of plane q, which read planes q and q − 1, both just kicked
(:func:`fused_step`). A plane's force and torque from the previous step are complete before it is
kicked, since the rows that add to them (planes q and q + 1) all ran in the previous step. The
pair loop then reads from cache what the kick has just written, instead of from memory a second
time, which keeps the cost per particle-step nearly flat once the arrays outgrow the last-level
cache. The arithmetic and the order of every sum are those of the unfused step (kick pass, then
:func:`force_step`), so the two agree bitwise. A step may be fused only if it cannot trigger a
rebuild, which is known beforehand from a rigorous bound on max|c| (see :func:`advance`); spins
do not move particles, so they do not enter it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .contact import lsd_normal, pair_damping_scale
from .friction import tangential_force
from .lees_edwards import le_wrap_particle, offset_at, pair_separation
from .prefetch import prefetch_read, prefetch_write, prefetch_write1
from .partition import (
    ACTIVE_ABOVE,
    HIST_NONBINARY,
    HIST_SLIDING,
    HIST_SPRING,
    HIST_START,
    INACTIVE,
    build_half_list,
    build_half_list_serial,
    build_list_brute,
    build_list_brute_serial,
    cell_sort,
    compact_rows,
    compact_rows_serial,
    row_offsets,
    transfer_history_csr,
    transfer_history_csr_serial,
)
from .space import wrap
from .specialize import serial_twin

#: Compile options of the kernels that run every step: Numba's reference counting off. With it on,
#: each call between compiled functions counts a reference to every array it is handed, on entry and
#: again on exit (an atomic add each: about 30 arrays a call, 20–30 calls a step), which cost 15–17 %
#: of a step of a 2000-particle gas and 3.5–9 % of a dense sheared one (benchmarks/results/README.md).
#: These kernels allocate nothing and keep no array beyond the call, so the references their caller
#: holds suffice; the list build (:func:`rebuild`), which allocates, keeps it on. Bitwise the same results.
STEP_KERNEL = {"cache": True}
try:  # a private option of Numba's CPU target (there in 0.68); without it the kernels only run slower
    from numba.core.cpu import CPUTargetOptions as _Options

    if hasattr(_Options, "_nrt"):
        STEP_KERNEL["_nrt"] = False
except ImportError:  # pragma: no cover
    pass

# event accumulator columns (per chunk)
EV_BEGUN = 0
EV_ENDED = 1
EV_ENDED_BINARY = 2
EV_DURATION_SUM = 3  # [steps]
EV_DURATION_BINARY_SUM = 4  # [steps]
EV_FIELDS = 5

# energy accumulator columns (per chunk) [J]
DISS_NORMAL = 0
DISS_TANGENTIAL = 1
DISS_SLIDING = 2
DISS_FIELDS = 3

#: Entries per block of the pair loop's prefetching (:func:`_pair_entries`): the live contacts of the
#: next block are prefetched before a block runs, 16–32 entries (150–300 ns at 10 ns an entry) ahead.
PREFETCH_BLOCK = 16
#: Frictional runs of at least this many particles prefetch in the pair loop (:class:`sskt.dem.engine.engine.Engine`
#: sets ``prefetch``). At N = 10⁵ (20 MB of particle arrays) the pair loop waits on the spring history and the
#: partner's vp, ω_p, torque and force, which are not in cache; prefetching them made the frictional step
#: 3–5 % quicker (a prefetch per entry instead of per block: 5–13 %, but 3 % slower with it off, at the
#: recipes' dense N = 2000). Where the arrays fit in the cache the prefetches are overhead: per entry, 2–4 %
#: slower at N = 10⁴ and 4·10⁴ (benchmarks/results/README.md).
PREFETCH_FROM = 65_536

# driver status codes
OK = 0
OVERFLOW = 1
LOST_CONTACT = 2
NOT_FINITE = 3


@njit(inline="always", cache=True)
def _kicked(v, f, i, h):
    """Kick of one particle by the force (or torque) f with h = Δt/m (Δt/I): the new v and the predicted
    full-step value v + ½ h f (step 1 of the module docstring)."""
    a0 = h * f[i, 0]
    a1 = h * f[i, 1]
    a2 = h * f[i, 2]
    v0 = v[i, 0] + a0
    v1 = v[i, 1] + a1
    v2 = v[i, 2] + a2
    return v0, v1, v2, v0 + 0.5 * a0, v1 + 0.5 * a1, v2 + 0.5 * a2


@njit(inline="always", cache=True)
def _put3(a, i, a0, a1, a2):
    """a[i] = (a0, a1, a2), a row of an (N, 3) array."""
    a[i, 0] = a0
    a[i, 1] = a1
    a[i, 2] = a2


@njit(inline="always", cache=True)
def max_keep_nan(m, s):
    """max(m, s), NaN as soon as either is NaN, and kept once there: a running maximum over values any
    of which may be NaN ends NaN if one was. (``m if s <= m else s`` is not that: it drops a NaN ``m``
    for the next finite ``s``, so that a non-finite velocity in the middle of a chunk would go unnoticed.)
    Bit for bit the plain maximum on finite values."""
    if s > m or s != s:
        return s
    return m


@njit(**STEP_KERNEL)
def _kick_range(lo, hi, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, box, shear_rate, offset, dt,
                c_next, c_last, vm, net):
    """Kick/drift particles [lo, hi) (step 1 of the module docstring).

    ``c_next`` holds, on entry, the contact counts of the pair loop before last, and is zeroed for the
    coming one; ``c_last`` holds those of the last pair loop.

    Returns (max(vm, max |c|²), net + upward crossings of the sliding boundary − downward ones), c the
    peculiar velocity v − γ̇ (y − L_y/2) x̂ after the kick, at the position before the drift (c = v in
    a periodic box).

    Spins (``fric``) are kicked only for the particles that touched another in one of the last two
    pair loops, about 15 % of a granular gas's. The others' are left as they are, which is what the
    kick would give bit for bit: a particle without contact in the last pair loop has zero torque (the
    kick before zeroed it, and no pair added to it), so ω ← ω + 0 and ω_p ← ω; and if it had no contact
    in the one before either, ω_p already equals ω and the torque is already zero. (The one exception,
    ω = −0.0, which the kick would turn into +0.0, changes no result.) :class:`sskt.dem.engine.engine.Engine`
    marks the particles of a given state for which this does not hold yet. The particles to kick are
    collected in ``c_next[lo:]`` as the loop over [lo, hi) passes them (the count of each is read
    before its slot is overwritten), then kicked, then ``c_next[lo:hi]`` is zeroed. Streaming the spin
    arrays (ω, ω_p, the torque, 1/I) of every particle cost more than reaching those of the few kicked,
    and a branch per particle on the counts cost more still (benchmarks/results/README.md).
    """
    lx, ly, lz = box[0], box[1], box[2]
    jump = shear_rate * ly
    half_ly = 0.5 * ly
    n_kick = np.uint64(lo)  # c_next[lo:n_kick]: the particles whose spins are kicked
    for i in range(np.uint64(lo), np.uint64(hi)):  # unsigned: no wraparound code (see _pair_entries)
        v0, v1, v2, p0, p1, p2 = _kicked(v, f, i, dt * inv_mass[i])
        if le is not None:
            c0 = v0 - shear_rate * (x[i, 1] - half_ly)
            x0, x1, x2, v0n, crossed = le_wrap_particle(x[i, 0] + dt * v0, x[i, 1] + dt * v1, x[i, 2] + dt * v2,
                                                        v0, lx, ly, lz, offset, jump)
            if crossed != 0:
                p0 = p0 + (v0n - v0)
                net += crossed
            v[i, 0] = v0n
            x[i, 0] = x0
            x[i, 1] = x1
            x[i, 2] = x2
        else:
            c0 = v0
            v[i, 0] = v0
            x[i, 0] = wrap(x[i, 0] + dt * v0, lx)
            x[i, 1] = wrap(x[i, 1] + dt * v1, ly)
            x[i, 2] = wrap(x[i, 2] + dt * v2, lz)
        v[i, 1] = v1
        v[i, 2] = v2
        _put3(vp, i, p0, p1, p2)
        _put3(f, i, 0.0, 0.0, 0.0)
        if fric is not None:
            # without a branch: the slot n_kick ≤ i has been read (it is i or a particle before it)
            touched = (c_last[i] | c_next[i]) != 0
            c_next[n_kick] = np.int32(i)
            n_kick += np.uint64(touched)
        else:
            c_next[i] = 0
        vm = max_keep_nan(vm, c0 * c0 + v1 * v1 + v2 * v2)
    if fric is not None:
        for m in range(np.uint64(lo), n_kick):
            i = np.uint64(c_next[m])
            o0, o1, o2, q0, q1, q2 = _kicked(w, tq, i, dt * inv_inertia[i])
            _put3(w, i, o0, o1, o2)
            _put3(wp, i, q0, q1, q2)
            _put3(tq, i, 0.0, 0.0, 0.0)
        for i in range(np.uint64(lo), np.uint64(hi)):
            c_next[i] = 0
    return vm, net


@njit(parallel=True, cache=True)
def kick_drift(le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, box, shear_rate, offset, dt, chunk_lo,
               vmax_chunk, cross, c_next, c_last):
    """Step 1: merged kick + drift + predicted velocities; returns max |c(t+Δt/2)| [m/s] (peculiar).

    Zeroes ``f`` and ``c_next`` (the contact counts of the coming step; ``c_last`` are the last step's)
    and leaves ``tq`` zero, which :func:`force_step` accumulates into; ``cross[c]`` accumulates chunk
    c's net upward crossings of the sliding boundary. ``offset`` is the image offset δ [m] at the new time.
    """
    nchunk = chunk_lo.shape[0] - 1
    for c in prange(nchunk):
        vmax_chunk[c], cross[c] = _kick_range(chunk_lo[c], chunk_lo[c + 1], le, fric, x, v, vp, f, w, wp, tq,
                                              inv_mass, inv_inertia, box, shear_rate, offset, dt, c_next, c_last,
                                              0.0, cross[c])
    m = 0.0
    for c in range(nchunk):
        m = max_keep_nan(m, vmax_chunk[c])
    return math.sqrt(m)


kick_drift_serial = serial_twin(kick_drift)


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
def contact_point_velocity(wp, ri, rj, i, j, n0, n1, n2, w0, w1, w2):
    """Tangential relative velocity of the contact points of i and j [m/s]:
    v_t = v_c − (v_c·n) n with v_c = (v_i − v_j) − (r_i ω_i + r_j ω_j) × n (w: v_i − v_j incl. the image jump)."""
    a0 = ri * wp[i, 0] + rj * wp[j, 0]
    a1 = ri * wp[i, 1] + rj * wp[j, 1]
    a2 = ri * wp[i, 2] + rj * wp[j, 2]
    u0 = w0 - (a1 * n2 - a2 * n1)
    u1 = w1 - (a2 * n0 - a0 * n2)
    u2 = w2 - (a0 * n1 - a1 * n0)
    un = u0 * n0 + u1 * n1 + u2 * n2
    return u0 - un * n0, u1 - un * n1, u2 - un * n2


@njit(**STEP_KERNEL)
def _pair_entries(e0, e1, le, fric, sel, rowid, nbj, x, v, vp, w, wp, radius, hist, c_prev, c_now, f, tq, law, box,
                  shear_rate, offset, dt, step, track, prefetch, acc_c, dur_c, diss_c, bins_per_step, fnm, cm):
    """The pair loop over the entries ``sel[e0:e1]`` of the half list (entry e is the pair (rowid[e],
    nbj[e])); events into ``acc_c``, ``dur_c``, dissipated energy (sheared or frictional runs) into ``diss_c``.
    ``sel`` is the pruned list (:func:`select_entries`): every entry that can touch before the next prune.

    ``law`` = (k, η_n, clip, μ, k_t, η_t, g, 1/m): with g > 0 each pair's η_n and η_t are scaled by
    :func:`sskt.dem.engine.contact.pair_damping_scale` (particles of unequal masses). The force on i (normal, plus the tangential force F_t
    when ``fric``) is added to i and subtracted from j; the torques (−r_i n) × F_t on i and
    (−r_j n) × F_t on j are written once here too. The spring in the entry's history is that of the
    (row, partner) order (:func:`sskt.dem.engine.partition.transfer_history_csr` keeps it so).

    ``prefetch`` (frictional runs): prefetch the data of the next :data:`PREFETCH_BLOCK` entries' live
    contacts before each block of as many (:mod:`sskt.dem.engine.prefetch`); it changes no result.

    Returns (max(fnm, max contact force bound) [N], max(cm, largest contact count reached)), from
    which :func:`advance` bounds the next step's max|c| (the bound is |F_n| + |F_t|₁ ≥ |F| per contact).

    One flat loop over the entries rather than a loop over rows with an inner loop over each row's
    0–3 entries: a row's length is unpredictable, so the inner loop's exit costs a branch miss per
    particle, and the per-row loads and force updates are paid even by the many rows without a
    contact. Here a particle's force is touched only by the pairs in contact. Measured at N = 10⁵,
    1 thread: the pair pass alone, on a fresh state, 6.7 ns per particle against 15.8 ns for the row
    loop; whole runs of the benchmark case, 19.6 against 27.9 ns per particle-step.
    """
    k, eta_n, clip, mu, k_t, eta_t, g, inv_m = law
    nb = dur_c.shape[0]
    ilx, ily, ilz = 1.0 / box[0], 1.0 / box[1], 1.0 / box[2]
    jump = shear_rate * box[1]
    # unsigned indices (here and in the kick): Numba then omits the negative-index wraparound of every
    # array access, a shift, an and and an add each, and the registers they hold (this loop alone: 13 %
    # of the dense sheared frictional step; bitwise the same result)
    ue1 = np.uint64(e1)
    lo = np.uint64(e0)
    while lo < ue1:
        hi = min(lo + np.uint64(PREFETCH_BLOCK), ue1)
        if fric is not None:
            if prefetch:
                # the next block's live contacts (most contacts of a step were live at the last): their
                # spring history and the partner's arrays, which (unlike the row's particle, just kicked)
                # are scattered over two planes; a hint only, the result is the same bit for bit. Once a
                # block, so that a run without it pays one test per block, not one per entry
                for mp in range(hi, min(hi + np.uint64(PREFETCH_BLOCK), ue1)):
                    kp = np.uint64(sel[mp])
                    if track and hist[HIST_START, kp] > ACTIVE_ABOVE:
                        jp = np.uint64(nbj[kp])
                        prefetch_read(vp, jp, np.uint64(0))
                        prefetch_read(wp, jp, np.uint64(0))
                        prefetch_write(f, jp, np.uint64(0))
                        prefetch_write(tq, jp, np.uint64(0))
                        prefetch_write1(c_now, jp)
                        for fld in range(HIST_SPRING, HIST_SLIDING + 1):
                            prefetch_write(hist, np.uint64(fld), kp)
        for m in range(lo, hi):
            kk = np.uint64(sel[m])
            i = np.uint64(rowid[kk])
            j = np.uint64(nbj[kk])
            d0, d1, d2, ny = pair_separation(le, x, i, j, box, ilx, ily, ilz, offset)
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            sig = radius[i] + radius[j]
            # read for every entry (when tracking): a sequential stream, where reads of the contacts'
            # entries alone would be scattered misses once the list outgrows the cache
            live = track and hist[HIST_START, kk] > ACTIVE_ABOVE
            if r2 < sig * sig:
                r = math.sqrt(r2)
                inv_r = 1.0 / r
                n0 = d0 * inv_r
                n1 = d1 * inv_r
                n2 = d2 * inv_r
                w0 = vp[i, 0] - vp[j, 0]
                if le is not None:
                    w0 = w0 - ny * jump
                w1 = vp[i, 1] - vp[j, 1]
                w2 = vp[i, 2] - vp[j, 2]
                xi = sig - r
                xi_dot = -(w0 * n0 + w1 * n1 + w2 * n2)
                eta_p = eta_n
                eta_tp = eta_t
                if g > 0.0:  # unequal masses: every pair with the material pair's damping ratio
                    sc = pair_damping_scale(g, inv_m[i], inv_m[j])
                    eta_p = eta_n * sc
                    eta_tp = eta_t * sc
                fn, _ = lsd_normal(xi, xi_dot, k, eta_p, clip)
                g0 = fn * n0
                g1 = fn * n1
                g2 = fn * n2
                afn = abs(fn)
                if le is not None or fric is not None:  # sheared or frictional runs
                    if clip and fn == 0.0:
                        # clipped: no force, and the elastic energy the overlap gives up is not returned
                        diss_c[DISS_NORMAL] -= k * xi * xi_dot * dt
                    else:
                        diss_c[DISS_NORMAL] += eta_p * xi_dot * xi_dot * dt
                start = 0.0
                if track and not live:  # the contact began in this step: where its overlap crossed zero
                    start = _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, xi, step)
                if fric is not None:
                    ri = radius[i]
                    rj = radius[j]
                    vt0, vt1, vt2 = contact_point_velocity(wp, ri, rj, i, j, n0, n1, n2, w0, w1, w2)
                    # the spring is advanced by the half-step velocities that moved the pair in this step
                    # (friction.py): v and ω hold v(t − Δt/2), ω(t − Δt/2) during the pair loop
                    h0 = v[i, 0] - v[j, 0]
                    if le is not None:
                        h0 = h0 - ny * jump
                    ut0, ut1, ut2 = contact_point_velocity(w, ri, rj, i, j, n0, n1, n2, h0, v[i, 1] - v[j, 1],
                                                           v[i, 2] - v[j, 2])
                    # a contact that began in this step is stretched over the part of the step since it began
                    dt_s = (step - start) * dt if track and not live else dt
                    s0, s1, s2, ft0, ft1, ft2, sliding, wd, ws = tangential_force(
                        hist[HIST_SPRING, kk], hist[HIST_SPRING + 1, kk], hist[HIST_SPRING + 2, kk], ut0, ut1, ut2,
                        vt0, vt1, vt2, n0, n1, n2, fn, k_t, eta_tp, mu, dt, dt_s)
                    hist[HIST_SPRING, kk] = s0
                    hist[HIST_SPRING + 1, kk] = s1
                    hist[HIST_SPRING + 2, kk] = s2
                    hist[HIST_SLIDING, kk] = sliding
                    g0 += ft0
                    g1 += ft1
                    g2 += ft2
                    # torques (−r_i n) × F_t on i and (−r_j n) × F_t on j
                    q0 = n1 * ft2 - n2 * ft1
                    q1 = n2 * ft0 - n0 * ft2
                    q2 = n0 * ft1 - n1 * ft0
                    tq[i, 0] -= ri * q0
                    tq[i, 1] -= ri * q1
                    tq[i, 2] -= ri * q2
                    tq[j, 0] -= rj * q0
                    tq[j, 1] -= rj * q1
                    tq[j, 2] -= rj * q2
                    afn += abs(ft0) + abs(ft1) + abs(ft2)
                    diss_c[DISS_TANGENTIAL] += wd
                    diss_c[DISS_SLIDING] += ws
                f[i, 0] += g0
                f[i, 1] += g1
                f[i, 2] += g2
                f[j, 0] -= g0
                f[j, 1] -= g1
                f[j, 2] -= g2
                fnm = max_keep_nan(fnm, afn)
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
                        hist[HIST_NONBINARY, kk] = 1.0
                else:
                    hist[HIST_START, kk] = start
                    hist[HIST_NONBINARY, kk] = 0.0
                    acc_c[EV_BEGUN] += 1.0
            elif live:  # a live contact that no longer overlaps has ended
                t0 = hist[HIST_START, kk]
                nonbinary = hist[HIST_NONBINARY, kk]
                if c_prev[i] > 1 or c_prev[j] > 1:
                    nonbinary = 1.0
                w0 = vp[i, 0] - vp[j, 0]
                if le is not None:
                    w0 = w0 - ny * jump
                w1 = vp[i, 1] - vp[j, 1]
                w2 = vp[i, 2] - vp[j, 2]
                dur = _crossing_step(d0, d1, d2, w0, w1, w2, dt, sig, sig - math.sqrt(r2), step) - t0
                acc_c[EV_ENDED] += 1.0
                acc_c[EV_DURATION_SUM] += dur
                if nonbinary == 0.0:
                    acc_c[EV_ENDED_BINARY] += 1.0
                    acc_c[EV_DURATION_BINARY_SUM] += dur
                dur_c[_duration_bin(dur, bins_per_step, nb)] += 1.0
                hist[HIST_START, kk] = INACTIVE
                hist[HIST_NONBINARY, kk] = 0.0
                if fric is not None:
                    # the energy left in the spring is lost with the contact (friction.py)
                    sp0 = hist[HIST_SPRING, kk]
                    sp1 = hist[HIST_SPRING + 1, kk]
                    sp2 = hist[HIST_SPRING + 2, kk]
                    diss_c[DISS_SLIDING] += 0.5 * k_t * (sp0 * sp0 + sp1 * sp1 + sp2 * sp2)
                    hist[HIST_SPRING, kk] = 0.0
                    hist[HIST_SPRING + 1, kk] = 0.0
                    hist[HIST_SPRING + 2, kk] = 0.0
                    hist[HIST_SLIDING, kk] = 0.0
        lo = hi
    return fnm, cm


@njit(**STEP_KERNEL)
def _select_plane(q, le, x, radius, box, offset, rowid, nbj, hist, off, pstart, reach, track, sel, send):
    """:func:`select_entries` for the rows of z-plane q: their kept entries from ``off[pstart[q]]`` on."""
    lo = np.uint64(off[pstart[q]])
    hi = np.uint64(off[pstart[q + 1]])
    m = lo
    if reach == np.inf:
        for kk in range(lo, hi):
            sel[kk] = kk
        send[q] = hi
        return
    ilx, ily, ilz = 1.0 / box[0], 1.0 / box[1], 1.0 / box[2]
    for kk in range(lo, hi):
        i = np.uint64(rowid[kk])
        j = np.uint64(nbj[kk])
        d0, d1, d2, _ = pair_separation(le, x, i, j, box, ilx, ily, ilz, offset)
        rc = radius[i] + radius[j] + reach
        keep = d0 * d0 + d1 * d1 + d2 * d2 < rc * rc
        if track:
            keep = keep | (hist[HIST_START, kk] > ACTIVE_ABOVE)
        # branch-free: kk always goes into the next slot, which only a kept entry keeps
        sel[m] = kk
        m += np.uint64(keep)
    send[q] = m


@njit(parallel=True, cache=True)
def select_entries(le, fric, x, radius, box, offset, rowid, nbj, hist, off, pstart, reach, track, sel, send):
    """Prune the half list: the entries of each z-plane's rows whose gap |d| − r_i − r_j is below
    ``reach`` [m] now, and every live contact (``track``), in list order; plane q's are
    ``sel[off[pstart[q]]:send[q]]``. ``reach`` = inf keeps every entry.

    Between two prunes a pair's gap shrinks by at most twice the displacement bound accumulated since
    the prune (the argument of the Verlet list, :func:`advance`), so while that stays below
    ``reach`` / 2 no entry left out can come into contact: the pair loop over the kept entries gives
    the forces, torques and events of the whole list, bit for bit (the kept entries keep their order,
    and the others add nothing). ``offset``: the image offset δ [m] now. ``fric`` is unused (the
    kernels' common flag pair).
    """
    for q in prange(pstart.shape[0] - 1):
        _select_plane(np.int64(q), le, x, radius, box, offset, rowid, nbj, hist, off, pstart, reach, track, sel,
                      send)


select_entries_serial = serial_twin(select_entries)


@njit(**STEP_KERNEL)
def _first_plane(c, le, fric, x, v, vp, w, wp, radius, box, shear_rate, offset, nbj, off, rowid, sel, send, hist, c_prev,
                 c_now, f, tq, law, dt, step, fplanes, pstart, acc, dur_hist, diss, bins_per_step, track, prefetch,
                 fbound):
    """Second part of chunk c: the rows of its first plane (they write the chunk before, too)."""
    q = fplanes[c]
    fnm, cm = _pair_entries(off[pstart[q]], send[q], le, fric, sel, rowid, nbj, x, v, vp, w, wp, radius, hist,
                            c_prev, c_now, f, tq, law, box, shear_rate, offset, dt, step, track, prefetch, acc[c],
                            dur_hist[c], diss[c], bins_per_step, fbound[c, 1], int(fbound[c, 2]))
    fbound[c, 1] = fnm
    fbound[c, 2] = cm


@njit(**STEP_KERNEL)
def _chunk_rest(c, fuse, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate, offset,
                nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist, diss,
                bins_per_step, track, prefetch, fbound, cross):
    """First part of chunk c: the rows of all its planes but the first, which write the chunk's own
    planes only. ``fuse``: kick/drift each plane just before its rows (:func:`fused_step`); its
    crossings of the sliding boundary go to ``cross[c]``."""
    q0 = fplanes[c]
    vm = 0.0
    net = np.int64(0)  # not the literal 0: one specialization of the callees for every call site
    fnm = 0.0
    cm = np.int64(0)
    for q in range(q0, fplanes[c + 1]):
        if fuse:
            vm, net = _kick_range(pstart[q], pstart[q + 1], le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia,
                                  box, shear_rate, offset, dt, c_now, c_prev, vm, net)
        if q > q0:
            fnm, cm = _pair_entries(off[pstart[q]], send[q], le, fric, sel, rowid, nbj, x, v, vp, w, wp, radius, hist,
                                    c_prev, c_now, f, tq, law, box, shear_rate, offset, dt, step, track, prefetch,
                                    acc[c], dur_hist[c], diss[c], bins_per_step, fnm, cm)
    if fuse:
        fbound[c, 0] = vm
        cross[c] += net
    fbound[c, 1] = fnm
    fbound[c, 2] = cm


@njit(**STEP_KERNEL)
def _block(t, nblock, fuse, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate, offset,
           nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist, diss,
           bins_per_step, track, prefetch, fbound, cross):
    """Block t of ``nblock`` (:func:`_sweep`): both parts of each of its chunks, but the second part
    of its first chunk."""
    nchunk = fplanes.shape[0] - 1
    c0 = t * nchunk // nblock
    for c in range(c0, (t + 1) * nchunk // nblock):
        _chunk_rest(c, fuse, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate, offset,
                    nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist,
                    diss, bins_per_step, track, prefetch, fbound, cross)
        if c > c0:
            _first_plane(c, le, fric, x, v, vp, w, wp, radius, box, shear_rate, offset, nbj, off, rowid, sel, send, hist,
                         c_prev, c_now, f, tq, law, dt, step, fplanes, pstart, acc, dur_hist, diss, bins_per_step,
                         track, prefetch, fbound)


@njit(parallel=True, cache=True)
def _sweep(fuse, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate, offset, nbj, off,
           rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist, diss, bins_per_step,
           track, prefetch, fbound, cross, nblock):
    """The pair loop (and with ``fuse`` the kick/drift) over all chunks, on ``nblock`` threads.

    Chunk c is done in two parts (see the module docstring): its rows but the first plane's, then
    the first plane's, which must wait for chunk c − 1's first part. Each thread takes a contiguous
    block of chunks and does both parts of each chunk in turn, so that the second part finds its
    data still in cache; only the first chunk of a block waits for its second part until all
    blocks are done. Every force still receives its terms in the same order (first part, then
    second part, chunk by chunk), whatever ``nblock`` is.
    """
    # The two parallel loops are two functions, not two loops of one: Numba may fuse adjacent parallel
    # loops of the same length into one, and then a block's second part would no longer wait for the
    # other blocks' first parts (a race that only some compilations of the loops showed).
    for t in prange(nblock):
        # np.int64: the prange index is typed differently inside and outside the parallel region; one
        # type keeps the callees to one compiled specialization
        _block(np.int64(t), nblock, fuse, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box,
               shear_rate, offset, nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc,
               dur_hist, diss, bins_per_step, track, prefetch, fbound, cross)
    _sweep_first_planes(le, fric, x, v, vp, w, wp, radius, box, shear_rate, offset, nbj, off, rowid, sel, send, hist, c_prev,
                        c_now, f, tq, law, dt, step, fplanes, pstart, acc, dur_hist, diss, bins_per_step, track,
                        prefetch, fbound, nblock)


@njit(parallel=True, cache=True)
def _sweep_first_planes(le, fric, x, v, vp, w, wp, radius, box, shear_rate, offset, nbj, off, rowid, sel, send, hist, c_prev,
                        c_now, f, tq, law, dt, step, fplanes, pstart, acc, dur_hist, diss, bins_per_step, track,
                        prefetch, fbound, nblock):
    """The second part of :func:`_sweep`: the first plane of each block's first chunk, on ``nblock`` threads."""
    nchunk = fplanes.shape[0] - 1
    for t in prange(nblock):
        _first_plane(np.int64(t) * nchunk // nblock, le, fric, x, v, vp, w, wp, radius, box, shear_rate, offset, nbj, off,
                     rowid, sel, send, hist, c_prev, c_now, f, tq, law, dt, step, fplanes, pstart, acc, dur_hist, diss,
                     bins_per_step, track, prefetch, fbound)


@njit(**STEP_KERNEL)
def _sweep_any(fuse, le, fric, par, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate, offset,
               nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist, diss,
               bins_per_step, track, prefetch, fbound, cross, nthreads):
    """:func:`_sweep` on ``min(nthreads, chunks)`` threads; on one, the same two calls without a
    parallel region (its launch, about 1 µs each, is a few ns per particle-step at N = 10³). With
    ``par`` None (the run is on one thread, :func:`advance`) the parallel sweep is not even compiled."""
    if par is not None:
        nblock = max(1, min(nthreads, fplanes.shape[0] - 1))
        if nblock > 1:
            _sweep(fuse, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate, offset, nbj,
                   off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist, diss,
                   bins_per_step, track, prefetch, fbound, cross, nblock)
            return
    _block(np.int64(0), np.int64(1), fuse, le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box,
           shear_rate, offset, nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc,
           dur_hist, diss, bins_per_step, track, prefetch, fbound, cross)
    _first_plane(np.int64(0), le, fric, x, v, vp, w, wp, radius, box, shear_rate, offset, nbj, off, rowid, sel, send,
                 hist, c_prev, c_now, f, tq, law, dt, step, fplanes, pstart, acc, dur_hist, diss, bins_per_step,
                 track, prefetch, fbound)


@njit(**STEP_KERNEL)
def force_step(le, fric, par, x, v, vp, w, wp, tq, radius, box, shear_rate, offset, nbj, off, rowid, sel, send, hist, c_prev,
               c_now, f, law, dt, step, fplanes, pstart, acc, dur_hist, diss, bins_per_step, track, prefetch, fbound,
               nthreads):
    """Step 3: the pair loop — forces, torques and contact events at step ``step``.

    ``f``, ``tq`` and ``c_now`` must be zero on entry (:func:`kick_drift` zeroes them); each listed pair
    (i, j) of the half list adds its force to i and subtracts it from j (:func:`_pair_entries`),
    and counts one contact for each. A pair that was not in contact begins one (start time
    interpolated within the step); a live contact is marked non-binary if either partner touched a
    third particle at the previous step (``c_prev`` > 1); a live contact that no longer overlaps
    ends, and its duration (interpolated ends) and binary flag are accumulated.

    ``fplanes`` are the chunks' z-plane boundaries and ``pstart`` the first particle of each plane
    (a brute-force list is one chunk of one plane); the rows of plane q are the entries
    ``off[pstart[q]]:off[pstart[q + 1]]``, of which the pair loop visits those of the pruned list,
    ``sel[off[pstart[q]]:send[q]]`` (:func:`select_entries`), in the order of :func:`_sweep`. ``fbound[c, 1:3]``
    receive chunk c's largest contact force bound [N] and contact count.
    ``track = False`` computes forces only (no history, no events): for benchmarks of the cost of
    the contact statistics, frictionless runs only (the spring is history); a run always tracks.
    ``prefetch``: prefetch in the pair loop (:data:`PREFETCH_FROM`; never changes the result).
    ``nthreads``: the Numba thread count (it sets how the chunks are shared out, never the result);
    ``par``: True if it is above 1, else None (:func:`advance`).
    """
    # inv_mass, inv_inertia and cross are not used unfused: arrays of the same types stand in (for cross the
    # int64 fplanes, never written unfused), and ``fuse`` is a run-time flag (np.bool_, not the literal
    # False), so that the fused and the unfused sweep are one compiled specialization (each takes several
    # seconds to compile)
    _sweep_any(np.bool_(False), le, fric, par, x, v, vp, f, w, wp, tq, radius, radius, radius, box, shear_rate,
               offset, nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist,
               diss, bins_per_step, track, prefetch, fbound, fplanes, nthreads)


@njit(**STEP_KERNEL)
def fused_step(le, fric, par, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate, offset, nbj, off,
               rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist, diss,
               bins_per_step, track, prefetch, fbound, cross, nthreads):
    """Steps 1 and 3 in one sweep (no rebuild): bitwise the same as :func:`kick_drift` then
    :func:`force_step`; returns max |c(t+Δt/2)| [m/s].

    ``c_now`` is zeroed plane by plane by the kick (it is the ``c_next`` of :func:`kick_drift`);
    ``cross[c]`` receives chunk c's crossings of the sliding boundary.
    """
    _sweep_any(np.bool_(True), le, fric, par, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate,
               offset, nbj, off, rowid, sel, send, hist, c_prev, c_now, law, dt, step, fplanes, pstart, acc, dur_hist,
               diss, bins_per_step, track, prefetch, fbound, cross, nthreads)
    m = 0.0
    for c in range(fbound.shape[0]):
        m = max_keep_nan(m, fbound[c, 0])
    return math.sqrt(m)


@njit(cache=True)
def accel_bound(fbound, inv_mass_max):
    """Upper bound of max_i |F_i|/m_i [m/s²] after a pair loop: largest contact count × largest contact
    force bound / m_min.

    |F_i| ≤ Σ_j |F_ij| ≤ c_i max |F_ij|; NaN if a force was not finite.
    """
    fnm = 0.0
    cm = 0.0
    for c in range(fbound.shape[0]):
        fnm = max_keep_nan(fnm, fbound[c, 1])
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


_gather3_serial = serial_twin(_gather3)
_copy3_serial = serial_twin(_copy3)


@njit(cache=True)
def _permute3(par, a, order, tmp3):
    if par is not None:
        _gather3(a, order, tmp3)
        _copy3(tmp3, a)
    else:
        _gather3_serial(a, order, tmp3)
        _copy3_serial(tmp3, a)


@njit(parallel=True, cache=True)
def _permute1_parallel(a, order, tmp1):
    n = order.shape[0]
    for k in prange(n):
        tmp1[k] = a[order[k]]
    for k in prange(n):
        a[k] = tmp1[k]


_permute1_serial = serial_twin(_permute1_parallel)


@njit(cache=True)
def _permute1(par, a, order, tmp1):
    if par is not None:
        _permute1_parallel(a, order, tmp1)
    else:
        _permute1_serial(a, order, tmp1)


@njit(cache=True)
def rebuild(le, fric, par, x, v, vp, f, w, wp, tq, radius, mass, inv_mass, inertia, inv_inertia, ids, touch, rows,
            count, nbj2, off2, rowid, hist2, cur, box, offset, ncell, use_cells, skin, cell_of, cell_start, order,
            inv_order, tmp3, tmp1, pstart, strict=True, kicked_row=-1):
    """Sort particles by cell, build the half list into buffer 1 − cur, carry the history over.

    ``offset``: the image offset δ [m] now (Lees–Edwards). Also sets ``pstart``, the first particle
    of each z-plane of cells (with a brute-force list, the single "plane" [0, N)).

    Returns (status, largest row, total entries). On OVERFLOW (a row longer than ``rows.shape[1]``
    or more entries than ``nbj2.shape[1]``) nothing has changed (particles unsorted, old list
    intact): grow and call again. On success the particle arrays (spins too, with ``fric``) are
    permuted and the caller must switch to list buffer 1 − cur. ``par``: True for the parallel
    kernels, None for their serial twins (:func:`advance`). ``kicked_row`` ≥ 0: the rebuild comes
    between a kick and the pair loop (:func:`advance`), so ``f``, ``tq`` and ``touch[kicked_row]`` (the
    coming pair loop's contact counts) are zero, and they are left as they are rather than permuted.
    """
    n = x.shape[0]
    sheared = le is not None  # the list builders take a plain bool (one compiled build for every combination)
    new = 1 - cur
    cell_sort(x, box, ncell, cell_of, cell_start, order)
    if par is not None:
        _gather3(x, order, tmp3)
    else:
        _gather3_serial(x, order, tmp3)
    for k in range(n):
        tmp1[k] = radius[order[k]]
    if use_cells:  # each pair once
        if par is not None:
            mx = build_half_list(tmp3, tmp1, box, ncell, cell_start, skin, rows, count, sheared, offset)
        else:
            mx = build_half_list_serial(tmp3, tmp1, box, ncell, cell_start, skin, rows, count, sheared, offset)
    elif par is not None:
        mx = build_list_brute(tmp3, tmp1, box, skin, rows, count, True, sheared, offset)
    else:
        mx = build_list_brute_serial(tmp3, tmp1, box, skin, rows, count, True, sheared, offset)
    if mx > rows.shape[1]:
        return OVERFLOW, mx, 0
    total = row_offsets(count, off2[new])  # writes only the new buffer: the current list stays intact
    if total > nbj2.shape[1]:
        return OVERFLOW, mx, total
    if par is not None:
        compact_rows(rows, count, off2[new], nbj2[new], rowid)
    else:
        compact_rows_serial(rows, count, off2[new], nbj2[new], rowid)
    if use_cells:
        plane = ncell[0] * ncell[1]
        for q in range(pstart.shape[0]):
            pstart[q] = cell_start[q * plane]
    else:
        pstart[0] = 0
        pstart[1] = n
    for k in range(n):
        inv_order[order[k]] = k
    if par is not None:
        lost = transfer_history_csr(inv_order, nbj2[cur], off2[cur], hist2[cur], nbj2[new], off2[new],
                                    hist2[new])
    else:
        lost = transfer_history_csr_serial(inv_order, nbj2[cur], off2[cur], hist2[cur], nbj2[new], off2[new],
                                           hist2[new])
    if lost > 0 and strict:  # not strict: history is not being tracked (benchmarks)
        return LOST_CONTACT, mx, total
    if par is not None:
        _copy3(tmp3, x)
    else:
        _copy3_serial(tmp3, x)
    zero = kicked_row >= 0
    _permute3(par, v, order, tmp3)
    _permute3(par, vp, order, tmp3)
    if not zero:
        _permute3(par, f, order, tmp3)
    if fric is not None:
        _permute3(par, w, order, tmp3)
        _permute3(par, wp, order, tmp3)
        if not zero:
            _permute3(par, tq, order, tmp3)
        _permute1(par, inertia, order, tmp1)
        _permute1(par, inv_inertia, order, tmp1)
    _permute1(par, radius, order, tmp1)
    _permute1(par, mass, order, tmp1)
    _permute1(par, inv_mass, order, tmp1)
    _permute1(par, ids, order, np.empty_like(ids))
    tmp_touch = np.empty_like(touch[0])
    for row in range(2):
        if row != kicked_row:
            _permute1(par, touch[row], order, tmp_touch)
    return OK, mx, total


#: steps between two prunes of the list the engine aims at (:func:`prune_reach`)
PRUNE_STEPS = 10


@njit(cache=True)
def prune_reach(skin, life, prune_steps):
    """Reach [m] of the prunes of a new list (:func:`select_entries`) from the life of the last one
    (``life`` steps, list skin ``skin`` [m]): skin × prune_steps / life, so that a prune falls about
    every ``prune_steps`` steps. inf (no pruning) when lists last less than 4 × prune_steps steps or
    ``prune_steps`` ≤ 0: then a prune costs more than the entries it leaves out save.
    """
    if prune_steps <= 0 or life < 4.0 * prune_steps:
        return np.inf
    return skin * prune_steps / life


@njit(cache=True)
def image_offset_at(le, shear_rate, box, t):
    """The image offset δ(t) [m] the kernels use (0 in a periodic box)."""
    if le is not None:
        return offset_at(shear_rate, box[0], box[1], t)
    return 0.0


@njit(**STEP_KERNEL)
def advance(le, fric, par, n_steps, step, t0, bound, cur, pending, need, vmax, amax, x, v, vp, f, w, wp, tq, radius,
            mass, inv_mass, inertia, inv_inertia, ids, touch, rows, count, nbj2, off2, rowid, hist2, sel, send, prune,
            box, shear_rate, ncell, use_cells, skin, rcut, cell_of, cell_start, order, inv_order, tmp3, tmp1, fplanes,
            pstart, fbound, inv_mass_max, law, dt, chunk_lo, vmax_chunk, cross, acc, dur_hist, diss, bins_per_step,
            track, prefetch, nthreads, prune_steps, fuse=True):
    """Advance up to ``n_steps`` velocity-Verlet steps; the whole loop runs compiled.

    ``le``, ``fric`` (the boundary and the contact law) are flags, True or None, fixed when the
    kernels compile: the specialization for the run's choice is compiled (and cached) once. ``par`` is True when the run
    is on several threads (``nthreads`` > 1) and None on one, a type of its own, so that it too is
    fixed when the kernels compile (:func:`sskt.dem.engine.specialize.parallel_flag`): with None every
    kernel called is a serial twin (:func:`sskt.dem.engine.specialize.serial_twin`) and no parallel
    region is compiled. ``t0`` [s] is the time of step 0 (the image offset at step s is δ(t0 + sΔt));
    ``cross`` holds the per-chunk crossings of the sliding boundary, the unfused kick's chunks first,
    then the fused sweep's.

    Returns (status, steps_done, step, bound, cur, pending, need, vmax, amax, largest_row,
    total_entries, n_rebuilds, n_fused). ``pending``/``need`` describe a step interrupted by a list
    overflow (drift done, rebuild and forces not): after growing the capacity the caller passes
    them back and the step is redone. ``vmax`` [m/s] is max|c| after the last kick and ``amax``
    [m/s²] an upper bound of max|F|/m after the last pair loop (:func:`accel_bound`); pass ``inf``
    when unknown.

    The next kick gives |c| ≤ vmax (1 + γ̇Δt) + Δt·amax (c changes by Δt F/m − γ̇Δt v_y x̂ between two
    kicks, and |v_y| ≤ vmax; a crossing of the sliding boundary leaves c unchanged), so when
    bound + (vmax (1 + γ̇Δt) + Δt·amax + ½γ̇ r_cut)Δt ≤ skin/2 the step cannot trigger a rebuild and
    is fused (:func:`fused_step`); otherwise it is taken unfused, and the rebuild rule decides on
    the exact max|c| as always. Fusing therefore never changes when the list is rebuilt, and the
    trajectory is bitwise that of unfused steps (with γ̇ = 0 the bound is the periodic one, bit for
    bit). ``fuse = False`` takes every step unfused (for benchmarks and tests); ``nthreads`` is the
    Numba thread count, which shares out the chunks (:func:`_sweep`) but never changes a result.

    The pair loop runs over the pruned list ``sel``/``send`` (:func:`select_entries`), which is
    pruned again, in an unfused step, when the displacement bound since the last prune (``prune[0]``
    [m], accumulated like ``bound``) would pass half the prune's reach ``prune[1]`` [m] (inf: no
    pruning); ``prune[2]`` counts the steps since the last rebuild, ``prune[3]`` the prunes. At a
    rebuild the reach is set from how long the last list lasted (:func:`prune_reach`, aiming at a
    prune every ``prune_steps`` steps). Neither changes a result, only how many entries the pair
    loop visits.
    """
    half_skin = 0.5 * skin
    affine = 0.5 * shear_rate * rcut if le is not None else 0.0
    grow = 1.0 + shear_rate * dt if le is not None else 1.0
    nk = chunk_lo.shape[0] - 1
    cross_kick = cross[:nk]
    cross_fused = cross[nk:]
    done = 0
    rebuilds = 0
    fused = 0
    mx = 0
    total = 0
    while done < n_steps:
        # the relative margin covers the rounding of the bound (a few ulps)
        inc = (vmax * grow + dt * amax + affine) * dt * (1.0 + 1e-9)
        if fuse and not pending and bound + inc <= half_skin and prune[0] + inc <= 0.5 * prune[1]:
            s = step + 1
            offset = image_offset_at(le, shear_rate, box, t0 + s * dt)
            vmax = fused_step(le, fric, par, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, radius, box, shear_rate,
                              offset, nbj2[cur], off2[cur], rowid, sel, send, hist2[cur], touch[(s - 1) % 2],
                              touch[s % 2], law, dt, s, fplanes, pstart, acc, dur_hist, diss, bins_per_step, track,
                              prefetch, fbound, cross_fused, nthreads)
            step = s
            if not math.isfinite(vmax):
                return NOT_FINITE, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
            bound += (vmax + affine) * dt
            prune[0] += (vmax + affine) * dt
            prune[2] += 1.0
            amax = accel_bound(fbound, inv_mass_max)
            done += 1
            fused += 1
            continue
        if not pending:
            offset = image_offset_at(le, shear_rate, box, t0 + (step + 1) * dt)
            c_next = touch[(step + 1) % 2]
            if par is not None:
                vmax = kick_drift(le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, box, shear_rate, offset, dt,
                                  chunk_lo, vmax_chunk, cross_kick, c_next, touch[step % 2])
            else:
                vmax = kick_drift_serial(le, fric, x, v, vp, f, w, wp, tq, inv_mass, inv_inertia, box, shear_rate,
                                         offset, dt, chunk_lo, vmax_chunk, cross_kick, c_next, touch[step % 2])
            if not math.isfinite(vmax):
                return NOT_FINITE, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
            bound += (vmax + affine) * dt
            prune[0] += (vmax + affine) * dt
            prune[2] += 1.0
            step += 1
            pending = True
            need = bound > half_skin
        offset = image_offset_at(le, shear_rate, box, t0 + step * dt)
        fresh = False
        if need:
            status, mx, total = rebuild(le, fric, par, x, v, vp, f, w, wp, tq, radius, mass, inv_mass, inertia,
                                        inv_inertia, ids, touch, rows, count, nbj2, off2, rowid, hist2, cur, box,
                                        offset, ncell, use_cells, skin, cell_of, cell_start, order, inv_order, tmp3,
                                        tmp1, pstart, track, step % 2)
            if status != OK:
                return status, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
            cur = 1 - cur
            bound = 0.0
            need = False
            rebuilds += 1
            prune[1] = prune_reach(skin, prune[2] - 1.0, prune_steps)  # the last list lasted prune[2] − 1 steps
            prune[2] = 1.0  # this step is the new list's first
            fresh = True
        if fresh or prune[0] > 0.5 * prune[1]:
            if par is not None:
                select_entries(le, fric, x, radius, box, offset, rowid, nbj2[cur], hist2[cur], off2[cur], pstart,
                               prune[1], track, sel, send)
            else:
                select_entries_serial(le, fric, x, radius, box, offset, rowid, nbj2[cur], hist2[cur], off2[cur], pstart,
                                      prune[1], track, sel, send)
            prune[0] = 0.0
            if not fresh:
                prune[3] += 1.0
        force_step(le, fric, par, x, v, vp, w, wp, tq, radius, box, shear_rate, offset, nbj2[cur], off2[cur], rowid, sel,
                   send, hist2[cur], touch[(step - 1) % 2], touch[step % 2], f, law, dt, step, fplanes, pstart, acc,
                   dur_hist, diss, bins_per_step, track, prefetch, fbound, nthreads)
        amax = accel_bound(fbound, inv_mass_max)
        pending = False
        done += 1
    return OK, done, step, bound, cur, pending, need, vmax, amax, mx, total, rebuilds, fused
