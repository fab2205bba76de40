"""The built-in engine: owns the state arrays, the neighbour list and the event accumulators.

:class:`Engine` wraps the compiled kernels of :mod:`sskt.dem.engine.simulate`; it handles what must not
be silent — list-capacity overflow (grow, redo the interrupted step), lost contacts, non-finite
values — and converts to and from :class:`sskt.dem.engine.state.State`.
"""

from __future__ import annotations

import math
from typing import Callable

import numba
import numpy as np

from ..._validate import ParameterError, RunError
from . import guard, quantity, simulate
from .contact import ContactParams
from .partition import ACTIVE_ABOVE, HIST_FIELDS, INACTIVE, cell_grid, force_planes, initial_capacity
from .state import State

#: Contact-duration histogram: bins per t_c and number of bins (last bin: ≥ 3 t_c).
HIST_BINS_PER_TC = 20
HIST_NBINS = 61


class EngineError(RunError):
    """The simulation cannot continue (non-finite values, a contact lost by the neighbour list)."""


def set_threads(threads: int | None) -> int:
    """Set the Numba thread count (None or 0: all available); return the count in use."""
    if threads:
        numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
    else:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return numba.get_num_threads()


def _n_chunks(n: int) -> int:
    return int(max(1, min(256, math.ceil(n / 128))))


class EngineCommon:
    """What :class:`Engine` and the Lees–Edwards engine share: contact-event accumulators and the
    check of a kernel's status code.

    Needs ``self.step``, ``self.acc`` (chunks × 5: begun, ended, ended binary, Σ duration, Σ binary duration, in
    steps) and ``self.dur_hist`` (chunks × HIST_NBINS), filled by the kernels.
    """

    def take_events(self) -> np.ndarray:
        """Event totals since the last call [begun, ended, ended binary, Σ duration, Σ binary duration] (steps)."""
        tot = self.acc.sum(axis=0)
        self.acc[:] = 0.0
        return tot

    def duration_histogram(self) -> tuple[np.ndarray, np.ndarray]:
        """Counts of ended contacts by duration; bin edges in units of t_c (last bin open)."""
        edges = np.arange(HIST_NBINS + 1) / HIST_BINS_PER_TC
        return self.dur_hist.sum(axis=0), edges

    def _check(self, status: int) -> None:
        if status == simulate.LOST_CONTACT:
            msg = f"step {self.step}: a live contact is missing from the rebuilt neighbour list"
            if self.bound > self.skin:
                # a pair that touched at the last step is now more than a skin apart: it moved
                # through the skin between two builds, which only a too coarse step allows
                d = 2.0 * float(np.mean(self.radius))
                raise EngineError(
                    f"{msg}: particles moved up to {self.bound / d:.3g} d since the last list build, more than the "
                    f"skin of {self.skin / d:.3g} d. The time step is too coarse for these speeds (the initial T_k is "
                    "too high for the stiffness k, or the run went unstable): raise [run] dt_per_contact or "
                    "[neighbor] skin, or lower [initial] T_k")
            raise EngineError(f"{msg} (particles moved {self.bound:.3g} m since the last build, skin "
                              f"{self.skin:.3g} m): please report this as a bug")
        if status == simulate.NOT_FINITE:
            raise EngineError(f"step {self.step}: non-finite velocity (time step too large or bad state?): raise "
                              "[run] dt_per_contact or lower [initial] T_k")


class Engine(EngineCommon):
    """Velocity-Verlet DEM of LSD spheres in a periodic box.

    Parameters
    ----------
    state : State
        Initial state (copied). If it carries ``v_half`` and ``force`` (a checkpoint) the run
        continues bit-identically; otherwise the force at t is computed first.
    params : ContactParams
        Contact law parameters.
    dt : float [s]
        Time step.
    skin : float [m]
        Verlet skin.
    steps_per_contact : float
        t_c/Δt, used only to bin the contact-duration histogram.
    log : callable, optional
        Receives one-line messages (capacity growth, ...).
    """

    def __init__(self, state: State, params: ContactParams, dt: float, skin: float,
                 steps_per_contact: float = 50.0, log: Callable[[str], None] | None = None):
        self.params = params
        self.dt = float(dt)
        self.skin = float(skin)
        self.log = log or (lambda msg: None)
        guard.check_state(state, params.k, self.dt, what="state")  # before any kernel sees it
        problem = guard.contact_problem(params, None, float(state.mass.min()), self.dt)
        if problem:
            raise ParameterError(problem)
        n = state.n
        self.n = n
        self.box = state.box.copy()
        self.step = int(state.step)
        self.t0 = float(state.t) - self.step * self.dt  # t = t0 + step dt (t0 = 0 for a fresh run)
        self.x = state.x.copy()
        self.radius = state.radius.copy()
        self.mass = state.mass.copy()
        self.inv_mass = 1.0 / self.mass
        self.ids = state.ids.copy()
        self.v = state.v.copy() if state.v_half is None else state.v_half.copy()
        self.f = np.zeros((n, 3)) if state.force is None else state.force.copy()
        self.vp = state.v.copy()
        self.touch = np.zeros((2, n), dtype=np.int32)
        self.touch[self.step % 2] = state.n_touching
        cutoff = 2.0 * float(self.radius.max()) + self.skin
        if cutoff >= 0.5 * float(self.box.min()):
            raise ValueError(f"box edge {self.box.min():.4g} m must exceed twice the list cutoff {cutoff:.4g} m")
        ncell = cell_grid(self.box, cutoff)
        self.use_cells = bool(np.all(ncell >= 3))
        self.ncell = ncell if self.use_cells else np.ones(3, dtype=np.int64)
        ncells = int(np.prod(self.ncell))
        self.cell_of = np.zeros(n, dtype=np.int64)
        self.cell_start = np.zeros(ncells + 1, dtype=np.int64)
        self.order = np.zeros(n, dtype=np.int64)
        self.inv_order = np.zeros(n, dtype=np.int64)
        self.tmp3 = np.zeros((n, 3))
        self.tmp1 = np.zeros(n)
        d_mean = 2.0 * float(self.radius.mean())
        cap = initial_capacity(state.phi, cutoff / d_mean)
        # a half list: each pair once (half the neighbours within the cutoff, with head-room)
        self._alloc_list(cap, max(64, int(n * 8.0 * state.phi * (cutoff / d_mean) ** 3 * 0.75)), keep=False)
        self.cur = 0
        nchunk = _n_chunks(n)
        self.chunk_lo = np.linspace(0, n, nchunk + 1).round().astype(np.int64)
        self.vmax_chunk = np.zeros(nchunk)
        #: pair-loop chunks: z-plane boundaries (fixed by the cell grid)
        self.fplanes = force_planes(self.ncell, self.use_cells)
        nplanes = int(self.ncell[2]) if self.use_cells else 1
        self.pstart = np.zeros(nplanes + 1, dtype=np.int64)  # first particle of each z-plane (set by rebuild)
        #: per pair-loop chunk: max |v|² after the kick [m²/s²], max |F_n| [N], largest contact count
        self.fbound = np.zeros((self.fplanes.size - 1, 3))
        self.inv_mass_max = float(self.inv_mass.max())
        #: max |v| after the last kick [m/s] and a bound of max |F|/m after the last pair loop
        #: [m/s²] (inf: unknown, the next step is not fused; see simulate.advance)
        self.vmax = math.inf
        self.amax = math.inf
        self.acc = np.zeros((self.fplanes.size - 1, simulate.EV_FIELDS))
        self.dur_hist = np.zeros((self.fplanes.size - 1, HIST_NBINS))
        self.bins_per_step = HIST_BINS_PER_TC / float(steps_per_contact)
        self.n_overflows = 0
        #: Contact history and event statistics on (always, except in benchmarks of their cost).
        self.track_contacts = True
        #: Fuse the kick/drift into the pair sweep where no rebuild can fall (bitwise the same
        #: result; off only in benchmarks and tests of the fused step).
        self.fuse_steps = True
        self.bound = 0.0
        self.pending = False
        self.need = False
        self.n_rebuilds = 0
        #: steps taken fused (kick/drift inside the pair sweep; all but those that rebuild, ideally)
        self.n_fused = 0
        self.rebuild()
        if state.contacts_ij.shape[0]:
            self._insert_history(state.contacts_ij, state.contacts_hist)
        if state.force is None or state.v_half is None:
            self._initial_force()

    # ------------------------------------------------------------------ buffers
    def _alloc_list(self, capacity: int, entries: int, keep: bool) -> None:
        """Scratch rows (N × capacity) and the two CSR buffers (``entries`` each)."""
        n = self.n
        self.rows = np.zeros((n, capacity), dtype=np.int32)
        self.count = np.zeros(n, dtype=np.int32)
        nbj2 = np.zeros((2, entries), dtype=np.int32)
        rowid = np.zeros(entries, dtype=np.int32)  # row of each entry of the current list
        hist2 = np.zeros((2, entries, HIST_FIELDS))
        hist2[..., 0] = INACTIVE
        if keep:
            old = self.nbj2.shape[1]
            nbj2[:, :old] = self.nbj2
            rowid[:old] = self.rowid
            hist2[:, :old, :] = self.hist2
        else:
            self.off2 = np.zeros((2, n + 1), dtype=np.int64)
        self.nbj2, self.rowid, self.hist2 = nbj2, rowid, hist2
        self.capacity = capacity
        self.entries = entries

    def _grow(self, row: int, total: int) -> None:
        cap, ent = self.capacity, self.entries
        if row > cap:
            cap = int(math.ceil(row * 1.25)) + 4
        if total > ent:
            ent = int(math.ceil(total * 1.25)) + 64
        self.log(f"step {self.step}: neighbour list overflow (row {row}, entries {total}; capacity "
                 f"{self.capacity}/{self.entries}) grown to {cap}/{ent}, step redone")
        self._alloc_list(cap, ent, keep=True)
        self.n_overflows += 1

    def memory_bytes(self) -> int:
        """Bytes held in the engine's arrays."""
        return int(sum(a.nbytes for a in vars(self).values() if isinstance(a, np.ndarray)))

    # ------------------------------------------------------------------ list
    def rebuild(self) -> None:
        """Sort particles by cell and rebuild the neighbour list now (history carried over)."""
        while True:
            status, mx, total = simulate.rebuild(
                self.x, self.v, self.vp, self.f, self.radius, self.mass, self.inv_mass, self.ids, self.touch,
                self.rows, self.count, self.nbj2, self.off2, self.rowid, self.hist2, self.cur, self.box, self.ncell,
                self.use_cells, self.skin, self.cell_of, self.cell_start, self.order, self.inv_order, self.tmp3,
                self.tmp1, self.pstart, self.track_contacts)
            if status == simulate.OVERFLOW:
                self._grow(mx, total)
                continue
            self._check(status)
            break
        self.cur = 1 - self.cur
        self.bound = 0.0
        self.n_rebuilds += 1

    def _insert_history(self, ij: np.ndarray, values: np.ndarray) -> None:
        """Put a State's pair history (indices of the state's order) into the current (half) list."""
        a = self.inv_order[ij[:, 0]]
        b = self.inv_order[ij[:, 1]]
        nbj, off, hist = self.nbj2[self.cur], self.off2[self.cur], self.hist2[self.cur]
        nf = min(values.shape[1], HIST_FIELDS)
        for m in range(a.size):
            for p, q in ((a[m], b[m]), (b[m], a[m])):  # the pair is listed in one of the two rows
                lo = off[p]
                hit = np.nonzero(nbj[lo: off[p + 1]] == q)[0]
                if hit.size:
                    hist[lo + hit[0], :nf] = values[m, :nf]
                    break
            else:
                raise EngineError("state contact history names a pair that is not within the list cutoff")

    def _initial_force(self) -> None:
        c = self.cur
        s = self.step
        self.f[:] = 0.0  # the pair loop accumulates into f and the contact counts
        self.touch[s % 2] = 0
        simulate.force_step(self.x, self.vp, self.radius, self.box, self.nbj2[c], self.off2[c], self.rowid,
                            self.hist2[c], self.touch[(s - 1) % 2], self.touch[s % 2], self.f, self.params.k,
                            self.params.eta_n, self.params.clip_attractive, self.dt, s, self.fplanes, self.pstart,
                            self.acc, self.dur_hist, self.bins_per_step, True, self.fbound, numba.get_num_threads())
        self.v -= 0.5 * self.dt * self.f * self.inv_mass[:, None]
        self.acc[:] = 0.0

    # ------------------------------------------------------------------ stepping
    def advance(self, n_steps: int) -> None:
        """Advance ``n_steps`` time steps."""
        left = int(n_steps)
        p = self.params
        while left > 0:
            (status, done, self.step, self.bound, self.cur, self.pending, self.need, self.vmax, self.amax, mx, total,
             nreb, nfused) = simulate.advance(
                left, self.step, self.bound, self.cur, self.pending, self.need, self.vmax, self.amax, self.x, self.v,
                self.vp, self.f,
                self.radius, self.mass, self.inv_mass, self.ids, self.touch, self.rows, self.count, self.nbj2,
                self.off2, self.rowid, self.hist2,
                self.box, self.ncell, self.use_cells, self.skin, self.cell_of, self.cell_start, self.order,
                self.inv_order, self.tmp3, self.tmp1, self.fplanes, self.pstart, self.fbound, self.inv_mass_max, p.k,
                p.eta_n, p.clip_attractive,
                self.dt, self.chunk_lo,
                self.vmax_chunk, self.acc, self.dur_hist, self.bins_per_step, self.track_contacts,
                numba.get_num_threads(), self.fuse_steps)
            self.n_rebuilds += nreb
            self.n_fused += nfused
            left -= done
            if status == simulate.OVERFLOW:
                self._grow(mx, total)
                continue
            self._check(status)
        vmax = self.vmax if math.isfinite(self.vmax) else float(np.sqrt(np.einsum("ij,ij->i", self.v, self.v)).max())
        problem = guard.too_fast(self.step, self.params.k, self.dt, self.radius, self.mass, vmax)
        if problem:
            raise EngineError(problem)

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.t0 + self.step * self.dt

    # ------------------------------------------------------------------ measuring
    def measure(self) -> dict:
        """Instantaneous quantities at the current step (see :mod:`sskt.dem.engine.quantity`)."""
        c = self.cur
        p = self.params
        kin = quantity.kinetic_sums(self.v, self.f, self.inv_mass, self.mass, self.dt, self.chunk_lo).sum(axis=0)
        con = quantity.contact_sums(self.x, self.vp, self.radius, self.box, self.nbj2[c], self.off2[c],
                                    p.k, p.eta_n, p.clip_attractive, self.chunk_lo).sum(axis=0)
        return quantity.instantaneous(kin, con, self.n, float(np.prod(self.box)))

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Live contacts (i < j) in the current particle order and their history rows."""
        c = self.cur
        nbj, off, hist = self.nbj2[c], self.off2[c], self.hist2[c]
        total = int(off[-1])
        i = np.repeat(np.arange(self.n), np.diff(off))
        e = np.nonzero(hist[:total, 0] > ACTIVE_ABOVE)[0]
        i, j = i[e], nbj[e].astype(np.int64)
        return np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1).astype(np.int64), hist[e, :].copy()

    def neighbors(self) -> tuple[np.ndarray, np.ndarray]:
        """The current half list as (offsets (N+1,), neighbour indices): row i is nbj[off[i]:off[i+1]].

        Each pair within the cutoff appears once, in the row of one of its two particles.
        """
        c = self.cur
        return self.off2[c].copy(), self.nbj2[c, : self.off2[c, -1]].copy()

    def velocities(self) -> np.ndarray:
        """Full-step velocities v(t) [m/s]."""
        return self.v + 0.5 * self.dt * self.f * self.inv_mass[:, None]

    def to_state(self) -> State:
        """The current state, in the engine's particle order, with everything needed to resume."""
        ij, hist = self.contacts()
        return State(x=self.x.copy(), v=self.velocities(), radius=self.radius.copy(), mass=self.mass.copy(),
                     box=self.box.copy(), t=self.t, step=self.step, ids=self.ids.copy(), contacts_ij=ij,
                     contacts_hist=hist, n_touching=self.touch[self.step % 2].copy(), v_half=self.v.copy(),
                     force=self.f.copy())
