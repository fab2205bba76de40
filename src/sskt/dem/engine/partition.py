"""Neighbour search: counting-sort cell lists, spatial sorting and the Verlet list with contact history.

Layout (all fixed capacity, allocated outside the hot loop, grown on overflow — never silent).

* The engine uses a *half* list, each pair once, compact (CSR, see :func:`compact_rows`):
  row i is ``nbj[off[i]:off[i+1]]`` and its history ``hist[:, off[i]:off[i+1]]``; ``rowid[e]``
  names the row of entry e (the pair loop runs over entries).
  :func:`build_half_list` fills a fixed-stride scratch buffer ``rows[i, :count[i]]`` first with the
  j of the backward half-stencil (the j that precede i in cell order); :func:`build_list_brute`
  with ``half=True`` (j < i) serves boxes with fewer than 3 cells per side. Under Lees–Edwards
  shear (``le``) the rows of cells across the sliding y boundary are searched around the x cell of
  x_i ∓ δ (the offset only shifts that x range); the rest of the stencil is the periodic one.
* :func:`build_list` (the initialiser) uses the *full* fixed-stride list
  ``nbj[i, :count[i]]`` (int32): every j with |x_i − x_j| < r_i + r_j + skin, so each pair appears
  twice, (i, j) and (j, i).
* ``hist[:, e]`` (float64, ``HIST_FIELDS`` rows, one column per entry e, stored field-major so
  that the pair loop's per-entry read of ``HIST_START`` streams 8 bytes per entry whatever the
  number of fields): the history of the contact of an entry. Field
  ``HIST_START`` holds the (fractional) step at which the current overlap began, or
  :data:`INACTIVE`; ``HIST_NONBINARY`` is 1.0 once either partner touched a third particle during
  the contact. A frictional model adds fields (e.g. a tangential spring displacement) by widening
  ``HIST_FIELDS`` (:data:`HIST_FIELDS_FRICTION`): the history transfer copies every field of a live
  contact across rebuilds (negating the spring when the pair moves to the other partner's row), and
  :mod:`sskt.dem.engine.state` saves all of them.

Rebuilds sort the particles by cell (a stable counting sort), so neighbours are close in memory.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .lees_edwards import pair_separation_bool
from .specialize import serial_twin

#: History field: fractional step index at which the overlap began (INACTIVE if not in contact).
HIST_START = 0
#: History field: 1.0 once either partner touched a third particle during this contact.
HIST_NONBINARY = 1
#: Number of history fields per neighbour-list entry (frictionless contact law).
HIST_FIELDS = 2
#: History fields of the frictional law, after the two above: the tangential spring (3 components,
#: oriented for the entry's (row, partner) order) and 1.0 while the contact slides at the Coulomb limit.
HIST_SPRING = 2
HIST_SLIDING = 5
HIST_FIELDS_FRICTION = 6
#: Names of the history columns of the frictional law (the frictionless law has the first two).
HIST_NAMES_FRICTION = ("start_step", "nonbinary", "spring_x", "spring_y", "spring_z", "sliding")
#: Fewest z-planes of cells in a pair-loop chunk (:func:`force_planes`).
MIN_CHUNK_PLANES = 2
#: Sentinel of HIST_START for a pair that is not in contact.
INACTIVE = -1.0e300
#: Test for an active contact: ``hist[HIST_START, e] > ACTIVE_ABOVE``.
ACTIVE_ABOVE = -1.0e299


def cell_grid(box: np.ndarray, cutoff: float) -> np.ndarray:
    """Number of cells per dimension, each cell edge ≥ ``cutoff`` [m] (at least 1)."""
    return np.maximum(1, np.floor(np.asarray(box, dtype=np.float64) / cutoff).astype(np.int64))


#: The cell grid holds at most this many cells per particle (or :data:`MIN_CELL_CAP` cells): a dilute
#: gas's grid of cells of edge ``cutoff`` has ∝ L³ cells, far more than particles (its memory and the
#: counting sort's time would grow as 1/φ); larger cells only add empty candidates to the stencil.
CELLS_PER_PARTICLE = 64
#: The fewest cells the cap of :data:`CELLS_PER_PARTICLE` leaves a grid (16³).
MIN_CELL_CAP = 4096


def cell_counts(box: np.ndarray, cutoff: float, n: int) -> tuple[np.ndarray, bool]:
    """Cells per dimension of the grid for list cutoff ``cutoff`` [m] and ``n`` particles, and whether
    cells are used: (ncell, use_cells).

    Cells have edges ≥ ``cutoff``, and there are at most max(:data:`CELLS_PER_PARTICLE` n,
    :data:`MIN_CELL_CAP`) of them, or 3 per side of a side that has more (a dilute gas gets cells larger
    than the cutoff). Cells are used
    when every dimension has at least 3 (the stencil must not see a cell twice); otherwise ``ncell``
    is (1, 1, 1) and the lists are built by brute force.
    """
    ncell = cell_grid(box, cutoff)
    cap = max(CELLS_PER_PARTICLE * int(n), MIN_CELL_CAP)
    for _ in range(3):  # fewer, larger cells (every edge stays ≥ cutoff); a side of 3 or fewer is kept
        total = float(np.prod(ncell.astype(np.float64)))
        wide = ncell > 3
        if total <= cap or not wide.any():
            break
        scale = (cap / total) ** (1.0 / int(wide.sum()))
        ncell = np.where(wide, np.maximum(3, np.floor(ncell * scale)), ncell).astype(np.int64)
    use_cells = bool(np.all(ncell >= 3))
    if not use_cells:
        ncell = np.ones(3, dtype=np.int64)
    return ncell, use_cells


def cell_buffers(box: np.ndarray, cutoff: float, n: int):
    """The cell grid for list cutoff ``cutoff`` [m] (:func:`cell_counts`) and the arrays :func:`cell_sort`
    fills for ``n`` particles: (ncell, use_cells, cell_of, cell_start, order)."""
    ncell, use_cells = cell_counts(box, cutoff, n)
    return (ncell, use_cells, np.zeros(n, dtype=np.int64), np.zeros(int(np.prod(ncell)) + 1, dtype=np.int64),
            np.zeros(n, dtype=np.int64))


@njit(cache=True)
def cell_sort(x, box, ncell, cell_of, cell_start, order):
    """Stable counting sort of particles by cell: ``order[k]`` is the k-th particle in cell order.

    ``cell_start[c]:cell_start[c+1]`` is the range of sorted positions in cell c; ``cell_of[k]``
    the cell of the k-th *sorted* particle.
    """
    n = x.shape[0]
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    sx, sy, sz = nx / box[0], ny / box[1], nz / box[2]
    ncells = nx * ny * nz
    for c in range(ncells + 1):
        cell_start[c] = 0
    tmp = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx = min(int(x[i, 0] * sx), nx - 1)
        cy = min(int(x[i, 1] * sy), ny - 1)
        cz = min(int(x[i, 2] * sz), nz - 1)
        c = (cz * ny + cy) * nx + cx
        tmp[i] = c
        cell_start[c + 1] += 1
    for c in range(ncells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncells].copy()
    for i in range(n):
        c = tmp[i]
        order[fill[c]] = i
        cell_of[fill[c]] = c
        fill[c] += 1


@njit(inline="always", cache=True)
def _scan(x, radius, nbj, cap, i, m, lo, hi, xi0, xi1, xi2, ri, s0, s1, s2, skin):
    """Append to row i every j in sorted range [lo, hi) (shifted by s) within the cutoff; return the row
    length. ``i``, ``m`` and ``cap`` are unsigned (np.uint64): no negative-index wraparound per access."""
    for j in range(np.uint64(lo), np.uint64(hi)):
        d0 = xi0 - (x[j, 0] + s0)
        d1 = xi1 - (x[j, 1] + s1)
        d2 = xi2 - (x[j, 2] + s2)
        rc = ri + radius[j] + skin
        # branch-free append: j always goes into the next free slot, which only a hit keeps (about one
        # candidate in ten is a hit, so a branch on it would mispredict often)
        if m < cap:
            nbj[i, m] = j
        m += np.uint64((d0 * d0 + d1 * d1 + d2 * d2 < rc * rc) & (j != i))
    return m


@njit(cache=True)
def longest_row(count):
    """The largest row length of a list's ``count``."""
    mx = 0
    for i in range(count.shape[0]):
        if count[i] > mx:
            mx = count[i]
    return mx


@njit(inline="always", cache=True)
def _cell_image(c, nc, length):
    """Cell index c ∈ [−1, nc] wrapped into [0, nc) and the shift [m] that puts its particles beside the
    unwrapped position (−L below 0, +L at nc, 0 inside)."""
    if c < 0:
        return c + nc, -length
    if c >= nc:
        return c - nc, length
    return c, 0.0


@njit(cache=True)
def _full_row(i, x, radius, box, ncell, cell_start, cell_of, skin, nbj, count):
    """Row i of the full list (:func:`build_list`)."""
    cap = np.uint64(nbj.shape[1])
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    lx, ly, lz = box[0], box[1], box[2]
    c = cell_of[i]
    cx = c % nx
    cy = (c // nx) % ny
    cz = c // (nx * ny)
    xi0, xi1, xi2, ri = x[i, 0], x[i, 1], x[i, 2], radius[i]
    i = np.uint64(i)
    m = np.uint64(0)
    for dz in range(-1, 2):
        z, s2 = _cell_image(cz + dz, nz, lz)
        for dy in range(-1, 2):
            y, s1 = _cell_image(cy + dy, ny, ly)
            rb = (z * ny + y) * nx
            if cx == 0:
                m = _scan(x, radius, nbj, cap, i, m, cell_start[rb], cell_start[rb + 2],
                          xi0, xi1, xi2, ri, 0.0, s1, s2, skin)
                m = _scan(x, radius, nbj, cap, i, m, cell_start[rb + nx - 1], cell_start[rb + nx],
                          xi0, xi1, xi2, ri, -lx, s1, s2, skin)
            elif cx == nx - 1:
                m = _scan(x, radius, nbj, cap, i, m, cell_start[rb + nx - 2], cell_start[rb + nx],
                          xi0, xi1, xi2, ri, 0.0, s1, s2, skin)
                m = _scan(x, radius, nbj, cap, i, m, cell_start[rb], cell_start[rb + 1],
                          xi0, xi1, xi2, ri, lx, s1, s2, skin)
            else:
                m = _scan(x, radius, nbj, cap, i, m, cell_start[rb + cx - 1], cell_start[rb + cx + 2],
                          xi0, xi1, xi2, ri, 0.0, s1, s2, skin)
    count[i] = m


@njit(parallel=True, cache=True)
def build_list(x, radius, box, ncell, cell_start, cell_of, skin, nbj, count):
    """Fill the full Verlet list of the (cell-sorted) positions; return the largest row length.

    Needs at least 3 cells per side. Cells are numbered x-fastest and particles sorted by cell, so
    the three cells of a row (cx − 1, cx, cx + 1) are one contiguous range of particles (two at the
    periodic seam); the periodic image of a neighbour cell is a fixed shift, so no per-pair minimum
    image is needed. A row longer than the capacity ``nbj.shape[1]`` is counted but not written:
    the caller must compare the returned maximum with the capacity, grow it and rebuild.
    """
    for i in prange(x.shape[0]):
        # one call per particle: the parallel region's body stays small, which is what makes it quick to compile
        _full_row(np.int64(i), x, radius, box, ncell, cell_start, cell_of, skin, nbj, count)
    return longest_row(count)


build_list_serial = serial_twin(build_list)


@njit(parallel=True, cache=True)
def build_list_brute(x, radius, box, skin, nbj, count, half=False, le=False, offset=0.0):
    """O(N²) version of :func:`build_list` for boxes with fewer than 3 cells per side.

    ``half``: list only the j < i, each pair once (the engine's half list). ``le``: Lees–Edwards
    images with the offset δ = ``offset`` [m] (:func:`sskt.dem.engine.lees_edwards.le_min_image`).
    """
    n = x.shape[0]
    cap = nbj.shape[1]
    ilx, ily, ilz = 1.0 / box[0], 1.0 / box[1], 1.0 / box[2]
    for i in prange(n):
        m = 0
        for j in range(0, i if half else n):
            if j == i:
                continue
            d0, d1, d2, _ = pair_separation_bool(le, x, i, j, box, ilx, ily, ilz, offset)
            rc = radius[i] + radius[j] + skin
            if d0 * d0 + d1 * d1 + d2 * d2 < rc * rc:
                if m < cap:
                    nbj[i, m] = j
                m += 1
        count[i] = m
    return longest_row(count)


build_list_brute_serial = serial_twin(build_list_brute)


@njit(cache=True)
def brute_force_contacts(x, radius, box, le=False, offset=0.0):
    """All overlapping pairs (i < j) by the O(N²) double loop, as an (M, 2) array (for tests); ``le``:
    Lees–Edwards images with the offset δ = ``offset`` [m]."""
    n = x.shape[0]
    out = []
    ilx, ily, ilz = 1.0 / box[0], 1.0 / box[1], 1.0 / box[2]
    for i in range(n):
        for j in range(i + 1, n):
            d0, d1, d2, _ = pair_separation_bool(le, x, i, j, box, ilx, ily, ilz, offset)
            s = radius[i] + radius[j]
            if d0 * d0 + d1 * d1 + d2 * d2 < s * s:
                out.append((i, j))
    res = np.empty((len(out), 2), dtype=np.int64)
    for k in range(len(out)):
        res[k, 0] = out[k][0]
        res[k, 1] = out[k][1]
    return res


def initial_capacity(phi_local: float, cutoff_over_d: float) -> int:
    """A first guess of the list capacity (neighbours within the cutoff, with head-room)."""
    expected = 8.0 * phi_local * cutoff_over_d**3 * 1.5
    return int(max(8, math.ceil(1.5 * expected + 6)))


# ---------------------------------------------------------------------------------------------
# Compact (CSR) half list used by the periodic engine: row i is nbj[off[i]:off[i+1]], history
# hist[:, off[i]:off[i+1]]. Rows are built into a fixed-stride scratch buffer by build_half_list,
# then compacted, so the hot loop streams only the entries that exist.


@njit(cache=True)
def row_offsets(count, off):
    """Prefix sum of the row lengths into ``off`` (length N + 1); returns the total."""
    off[0] = 0
    for i in range(count.shape[0]):
        off[i + 1] = off[i] + count[i]
    return off[count.shape[0]]


@njit(parallel=True, cache=True)
def compact_rows(rows, count, off, nbj, rowid):
    """Copy the fixed-stride rows into the CSR array ``nbj`` at offsets ``off``; ``rowid[e]`` is the
    row (the particle i) of entry e, so the pair loop can run over entries instead of rows."""
    for i in prange(count.shape[0]):
        o = off[i]
        for k in range(count[i]):
            nbj[o + k] = rows[i, k]
            rowid[o + k] = i


compact_rows_serial = serial_twin(compact_rows)


#: list entries per task of :func:`transfer_history_csr`'s parallel loop
TRANSFER_BLOCK = 1024


@njit(cache=True)
def _transfer_entries(lo, hi, inv_order, old_nbj, old_off, old_hist, new_nbj, new_off, new_hist):
    """The live contacts among the old entries [lo, hi), carried over (:func:`transfer_history_csr`);
    returns how many found no entry."""
    nf = new_hist.shape[0]
    lost = 0
    io = np.searchsorted(old_off, lo, side="right") - 1  # the old row of entry lo
    for eo in range(lo, hi):
        if old_hist[0, eo] > ACTIVE_ABOVE:
            # the old row of the entry, found from the last live one's: the rows are walked only
            # where a live entry lies, not one by one in a loop whose exit (a row holds 0-3 entries in
            # a gas) is a branch miss per particle
            while old_off[io + 1] <= eo:
                io += 1
            i = inv_order[io]
            jn = inv_order[old_nbj[eo]]
            hit = -1
            for e in range(new_off[i], new_off[i + 1]):
                if new_nbj[e] == jn:
                    hit = e
                    break
            flip = False
            if hit < 0:
                for e in range(new_off[jn], new_off[jn + 1]):
                    if new_nbj[e] == i:
                        hit = e
                        flip = True
                        break
            if hit < 0:
                lost += 1
            else:
                for f in range(nf):
                    new_hist[f, hit] = old_hist[f, eo]
                if flip and nf > HIST_SPRING:
                    for f in range(HIST_SPRING, HIST_SPRING + 3):
                        new_hist[f, hit] = -old_hist[f, eo]
    return lost


@njit(parallel=True, cache=True)
def transfer_history_csr(inv_order, old_nbj, old_off, old_hist, new_nbj, new_off, new_hist):
    """Carry every live contact's history (all fields) from the old half list to the new one.

    ``inv_order[i]`` is the new index of old particle i (the inverse of the cell sort's order). A
    pair listed in row i of the old list may be listed in the row of either partner in the new one
    (the half-stencil depends on the cells), so both rows are searched; a pair that moved to the other
    partner's row has its separation, and so its tangential spring (fields
    :data:`HIST_SPRING` .. + 2, when the history has them), reversed: the spring is negated. All new
    entries are reset first; each live pair then writes its one new entry (no two writers, so the
    result does not depend on the order in which the pairs are carried over).
    Returns the number of live contacts with no entry in the new list (must be 0: the skin
    guarantees it).
    """
    n = inv_order.shape[0]
    nf = new_hist.shape[0]
    for e in prange(new_off[n]):  # flat loops over the entries: no exit of a short loop per row
        new_hist[0, e] = INACTIVE
        for f in range(1, nf):
            new_hist[f, e] = 0.0
    lost = 0
    total = old_off[n]
    nblock = (total + TRANSFER_BLOCK - 1) // TRANSFER_BLOCK
    for b in prange(nblock):
        # one call per block of entries: the parallel region's body stays small, which is what makes it
        # quick to compile, and the call is paid once per block
        lost += _transfer_entries(np.int64(b) * TRANSFER_BLOCK, min(total, (np.int64(b) + 1) * TRANSFER_BLOCK),
                                  inv_order, old_nbj, old_off, old_hist, new_nbj, new_off, new_hist)
    return lost


transfer_history_csr_serial = serial_twin(transfer_history_csr)


@njit(inline="always", cache=True)
def _row_pieces(rb, cx, nx):
    """The three cells cx − 1, cx, cx + 1 of the row of cells starting at cell ``rb``: one contiguous run
    of cells [a0, a1), and at the periodic x seam a second one [b0, b1) whose particles lie ``side`` L_x
    away (side 0: no second run). Scalars only, so that no array reference is counted per cell."""
    if cx == 0:
        return rb, rb + 2, rb + nx - 1, rb + nx, -1.0
    if cx == nx - 1:
        return rb + nx - 2, rb + nx, rb, rb + 1, 1.0
    return rb + cx - 1, rb + cx + 2, rb, rb, 0.0


@njit(cache=True)
def _half_list_plane(cz, x, radius, box, ncell, cell_start, skin, rows, count, le, offset):
    """The rows of the particles of z-plane ``cz`` of cells (:func:`build_half_list`).

    For each cell, the candidate ranges of the backward half-stencil in a fixed order: the rows of
    cells (dz, dy) = (−1, −1), (−1, 0), (−1, +1), (0, −1) (each three-cell run one range, two at the
    periodic x seam), at the seam the own row's cell cx − 1, and last the own row's range that ends at
    particle i (the cell cx − 1 and the own cell's j < i as one range; the own cell alone at the seam).
    Under Lees–Edwards (``le``) a row across the sliding y boundary is searched around the x cell of
    x_i − sh, where its image lies at x_j + sh with sh = ±δ (wrapped into the box; the image row
    above is shifted by +δ, the one below by −δ): with cells of edge ≥ the cutoff only that image of
    those three cells can lie within it. With δ = 0 the ranges are the periodic ones. The ranges
    are found once per cell (per particle in the cells next to the sliding boundary, whose shifted
    x cell depends on x_i).

    The set-up of the ranges is written out in this function and hands no array to a helper: Numba
    counts a reference for every array handed to an inlined function, two atomic updates each, which
    per cell cost more than the whole scan. The scan itself is the shared :func:`_scan` (written out
    here too, the build took 0.88 of the time, at the price of a second copy).
    """
    cap = np.uint64(rows.shape[1])
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    lx, ly, lz = box[0], box[1], box[2]
    sxc = nx / lx
    # at most 4 rows × 2 pieces + the cell cx − 1 + the own range: 10 ranges
    rlo = np.empty(10, dtype=np.int64)
    rhi = np.empty(10, dtype=np.int64)
    sx = np.empty(10)
    sy = np.empty(10)
    sz = np.empty(10)
    for cy in range(ny):
        per_particle = le and (cy == 0 or cy == ny - 1)
        for cx in range(nx):
            c = (cz * ny + cy) * nx + cx
            lo = cell_start[c]
            hi = cell_start[c + 1]
            nr = 0
            ulo = np.uint64(lo)
            for i in range(ulo, np.uint64(hi)):  # unsigned: no wraparound code per access
                xi0, xi1, xi2, ri = x[i, 0], x[i, 1], x[i, 2], radius[i]
                if i == ulo or per_particle:
                    nr = 0
                    for t in range(4):  # rows (dz, dy) = (−1, −1), (−1, 0), (−1, +1), (0, −1)
                        dz = -1
                        dy = t - 1
                        if t == 3:
                            dz = 0
                            dy = -1
                        z, s2 = _cell_image(cz + dz, nz, lz)
                        y, s1 = _cell_image(cy + dy, ny, ly)
                        rb = (z * ny + y) * nx
                        cxs = cx
                        sh = 0.0
                        if le and y != cy + dy:
                            sh = offset if s1 > 0.0 else -offset
                            xs = xi0 - sh
                            wrapk = math.floor(xs / lx)
                            xs = xs - lx * wrapk
                            sh = sh + lx * wrapk
                            cxs = min(max(int(xs * sxc), 0), nx - 1)
                        a0, a1, b0, b1, side = _row_pieces(rb, cxs, nx)
                        rlo[nr] = cell_start[a0]
                        rhi[nr] = cell_start[a1]
                        sx[nr] = sh
                        sy[nr] = s1
                        sz[nr] = s2
                        nr += 1
                        if side != 0.0:
                            rlo[nr] = cell_start[b0]
                            rhi[nr] = cell_start[b1]
                            sx[nr] = sh + side * lx
                            sy[nr] = s1
                            sz[nr] = s2
                            nr += 1
                    if cx == 0:
                        rb = (cz * ny + cy) * nx
                        rlo[nr] = cell_start[rb + nx - 1]
                        rhi[nr] = cell_start[rb + nx]
                        sx[nr] = -lx
                        sy[nr] = 0.0
                        sz[nr] = 0.0
                        nr += 1
                        rlo[nr] = lo
                    else:
                        rlo[nr] = cell_start[c - 1]
                    sx[nr] = 0.0
                    sy[nr] = 0.0
                    sz[nr] = 0.0
                rhi[nr] = np.int64(i)  # the own range ends at i
                m = np.uint64(0)
                for r in range(nr + 1):
                    m = _scan(x, radius, rows, cap, i, m, rlo[r], rhi[r], xi0, xi1, xi2, ri, sx[r], sy[r], sz[r],
                              skin)
                count[i] = m


@njit(parallel=True, cache=True)
def build_half_list(x, radius, box, ncell, cell_start, skin, rows, count, le=False, offset=0.0):
    """Each pair within the cutoff once: row i holds the j of the *backward* half-stencil.

    The backward half of the 27 neighbour cells is the 9 cells at dz = −1, the 3 at (dz, dy) = (0, −1),
    the cell cx − 1 of the own row, and the own cell with j < i (13 cells and a half), so each
    unordered pair of cells is visited from one side only (this holds for ≥ 3 cells per side, and
    under Lees–Edwards too: which side sees a pair depends on its (dz, dy) alone, and the sliding
    offset only moves the x cells of the rows across the y boundary, :func:`_half_list_plane`).
    Cells are numbered x-fastest and particles sorted by cell, so away from the periodic seams every
    j of row i precedes i in memory: the pair loop, sweeping i upwards, re-reads neighbour data it
    touched a moment before (still in cache) instead of making its first touch of the next z-plane
    by scattered reads (measured at N = 10⁶, 1 thread, on the same fresh state: 13 ns per particle
    for the pair pass with this stencil against 19 ns with the mirror-image forward stencil).

    The work is organised by cell (z-planes in parallel): the candidate ranges of a cell — each
    three-cell run of one row of cells is one contiguous range of particles, split in two at the
    periodic x seam — and their periodic shifts are found once and scanned for every particle of
    the cell (under Lees–Edwards the cells next to the sliding boundary find them per particle,
    since the shifted x cell depends on x_i).
    Returns the largest row length (rows longer than ``rows.shape[1]`` are counted, not written).
    """
    for cz in prange(ncell[2]):
        # one call per plane: the parallel region's body stays small, which is what makes it quick to compile
        _half_list_plane(np.int64(cz), x, radius, box, ncell, cell_start, skin, rows, count, le, offset)
    return longest_row(count)


build_half_list_serial = serial_twin(build_half_list)


def force_planes(ncell: np.ndarray, use_cells: bool, max_chunks: int = 64) -> np.ndarray:
    """z-plane boundaries of the pair-loop chunks (see :mod:`sskt.dem.engine.simulate`).

    A power-of-two number of chunks (at most ``max_chunks``, so that 1, 2, 4, … threads share them
    evenly) of at least :data:`MIN_CHUNK_PLANES` planes each, or one chunk when there are fewer
    than 2 × MIN_CHUNK_PLANES planes; a brute-force list (fewer than 3 cells per side) is one chunk
    of one "plane". Two planes per chunk keep the two parts of the pair loop free of write
    conflicts. Depends on the cell grid only, never on the thread count, so that every sum's order
    is fixed.
    """
    if not use_cells:
        return np.array([0, 1], dtype=np.int64)
    nz = int(ncell[2])
    most = min(nz // MIN_CHUNK_PLANES, max_chunks)
    nchunk = 1
    while 2 * nchunk <= most:
        nchunk *= 2
    return np.linspace(0, nz, nchunk + 1).round().astype(np.int64)
