"""The built-in engine: owns the state arrays, the neighbour list and the event accumulators.

:class:`Engine` wraps the compiled kernels of :mod:`sskt.dem.engine.simulate` for the run's boundary
(periodic cube, or Lees–Edwards shear at a rate γ̇ > 0) and contact law (frictionless LSD, or LSD
with the tangential spring, Coulomb limit and spins); both are fixed when the engine is made and
select the kernels' compiled specialization. It handles what must not be silent — list-capacity
overflow (grow, redo the interrupted step), lost contacts, non-finite values — and converts to and
from :class:`sskt.dem.engine.state.State`.

Contact history per pair (``hist`` fields: :data:`sskt.dem.engine.partition.HIST_NAMES_FRICTION` when
frictional, else the first two) lives in the half list, oriented as its entry (row, partner), and
goes through a :class:`~sskt.dem.engine.state.State` as i < j rows with the (i, j) orientation's spring.
"""

from __future__ import annotations

import math
from typing import Callable

import numba
import numpy as np

from ..._validate import ParameterError, RunError
from . import guard, quantity, simulate, specialize
from .contact import ContactParams, pair_damping
from .friction import FrictionParams, sphere_inertia
from .lees_edwards import offset_at
from .partition import (ACTIVE_ABOVE, HIST_FIELDS, HIST_FIELDS_FRICTION, HIST_SPRING, INACTIVE, cell_buffers,
                        force_planes, initial_capacity)
from .state import State

#: Contact-duration histogram: bins per t_c and number of bins (last bin: ≥ 3 t_c).
HIST_BINS_PER_TC = 20
HIST_NBINS = 61


def duration_edges() -> np.ndarray:
    """Bin edges of the contact-duration histogram in units of t_c [-]: t_c/20 wide, and the last bin
    open, counting every contact of (HIST_NBINS − 1)/HIST_BINS_PER_TC = 3 t_c or longer (upper edge
    ``inf``)."""
    edges = np.arange(HIST_NBINS + 1) / HIST_BINS_PER_TC
    edges[-1] = np.inf
    return edges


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


class Engine:
    """Velocity-Verlet DEM of LSD spheres (optionally frictional, with spins) in a periodic or a
    Lees–Edwards sheared box.

    Parameters
    ----------
    state : State
        Initial state (copied); lab-frame velocities. If it carries ``v_half`` and ``force`` (and,
        when frictional, ``omega_half`` and ``torque``: a checkpoint) the run continues
        bit-identically; otherwise the force at t is computed first.
    params : ContactParams
        Normal contact law parameters.
    dt : float [s]
        Time step.
    skin : float [m]
        Verlet skin.
    shear_rate : float [1/s]
        γ̇ ≥ 0 of the Lees–Edwards boundaries (flow x, gradient y); 0: the periodic cube.
    friction : FrictionParams or None
        None: frictionless, no spins. Given (even with μ = 0): the tangential law and spins run.
    lees_edwards : bool, optional
        Run the Lees–Edwards kernels (default: when γ̇ > 0). With γ̇ = 0 they give the periodic
        result bit for bit; forcing them on is for tests of that invariant.
    t0 : float, optional
        The time [s] of step 0, t = t0 + step Δt (default: state.t − state.step Δt). A resumed run gives
        the t0 of the run it continues: recomputed from its state's t, it may differ in the last bit.
    """

    def __init__(self, state: State, params: ContactParams, dt: float, skin: float, steps_per_contact: float = 50.0,
                 log: Callable[[str], None] | None = None, *, shear_rate: float = 0.0,
                 friction: FrictionParams | None = None, lees_edwards: bool | None = None,
                 t0: float | None = None):
        self.params = params
        self.friction = friction
        self.frictional = friction is not None
        self.shear_rate = float(shear_rate)
        if not self.shear_rate >= 0.0 or not math.isfinite(self.shear_rate):
            raise ValueError(f"shear_rate = {shear_rate!r} 1/s: must be finite and >= 0")
        #: Lees–Edwards kernels (a periodic box when γ̇ = 0)
        self.sheared = bool(self.shear_rate > 0.0 if lees_edwards is None else lees_edwards)
        self.dt = float(dt)
        self.skin = float(skin)
        self.log = log or (lambda msg: None)
        guard.check_state(state, params.k, self.dt, shear_rate=self.shear_rate, what="state")  # before any kernel
        problem = guard.contact_problem(params, friction, float(state.mass.min()), self.dt)
        if problem:
            raise ParameterError(problem)
        n = state.n
        self.n = n
        self.box = state.box.copy()
        self.step = int(state.step)
        # t = t0 + step dt (t0 = 0 for a fresh run)
        self.t0 = float(state.t) - self.step * self.dt if t0 is None else float(t0)
        self.x = state.x.copy()
        self.radius = state.radius.copy()
        self.mass = state.mass.copy()
        self.inv_mass = 1.0 / self.mass
        #: (scale, g) of the dashpots (:func:`sskt.dem.engine.contact.pair_damping`)
        self.damping = pair_damping(params, self.mass)
        self.ids = state.ids.copy()
        self.v = state.v.copy() if state.v_half is None else state.v_half.copy()
        self.f = np.zeros((n, 3)) if state.force is None else state.force.copy()
        self.vp = state.v.copy()
        # spins: ω(t − Δt/2), predicted ω(t + Δt) and torque (empty when frictionless)
        if self.frictional:
            omega = np.zeros((n, 3)) if state.omega is None else state.omega
            self.w = omega.copy() if state.omega_half is None else state.omega_half.copy()
            self.wp = omega.copy()
            self.tq = np.zeros((n, 3)) if state.torque is None else state.torque.copy()
            self.inertia = sphere_inertia(self.mass, self.radius)
            self.inv_inertia = 1.0 / self.inertia
        else:
            self.w = np.zeros((0, 3))
            self.wp = np.zeros((0, 3))
            self.tq = np.zeros((0, 3))
            self.inertia = np.zeros(0)
            self.inv_inertia = np.zeros(0)
        #: prefetch in the frictional pair loop (large runs, :data:`sskt.dem.engine.simulate.PREFETCH_FROM`;
        #: a hint to the memory system: the same result either way)
        self.prefetch = bool(self.frictional and n >= simulate.PREFETCH_FROM)
        self.touch = np.zeros((2, n), dtype=np.int32)
        self.touch[self.step % 2] = state.n_touching
        self.rcut = 2.0 * float(self.radius.max()) + self.skin
        problem = guard.list_problem(self.box, float(self.radius.max()), self.skin)
        if problem:
            raise ParameterError(problem)
        self.ncell, self.use_cells, self.cell_of, self.cell_start, self.order = cell_buffers(self.box, self.rcut, n)
        self.inv_order = np.zeros(n, dtype=np.int64)
        self.tmp3 = np.zeros((n, 3))
        self.tmp1 = np.zeros(n)
        self.hist_fields = HIST_FIELDS_FRICTION if self.frictional else HIST_FIELDS
        d_mean = 2.0 * float(self.radius.mean())
        cap = initial_capacity(state.phi, self.rcut / d_mean)
        # a half list: each pair once (half the neighbours within the cutoff, with head-room)
        self._alloc_list(cap, max(64, int(n * 8.0 * state.phi * (self.rcut / d_mean) ** 3 * 0.75)), keep=False)
        self.cur = 0
        nchunk = _n_chunks(n)
        self.chunk_lo = np.linspace(0, n, nchunk + 1).round().astype(np.int64)
        self.vmax_chunk = np.zeros(nchunk)
        #: pair-loop chunks: z-plane boundaries (fixed by the cell grid)
        self.fplanes = force_planes(self.ncell, self.use_cells)
        nplanes = int(self.ncell[2]) if self.use_cells else 1
        self.pstart = np.zeros(nplanes + 1, dtype=np.int64)  # first particle of each z-plane (set by rebuild)
        #: end of each z-plane's entries in the pruned list ``sel`` (they start at off[pstart[q]])
        self.send = np.zeros(nplanes, dtype=np.int64)
        #: pruning (simulate.advance): displacement bound since the last prune [m], the prunes' reach [m]
        #: (inf: none), steps since the last list build, prunes so far
        self.prune = np.array([0.0, math.inf, 0.0, 0.0])
        #: steps between prunes aimed at (0: never prune; the results are the same either way)
        self.prune_steps = simulate.PRUNE_STEPS
        #: per pair-loop chunk: max |c|² after the kick [m²/s²], max contact force [N], largest contact count
        self.fbound = np.zeros((self.fplanes.size - 1, 3))
        self.inv_mass_max = float(self.inv_mass.max())
        #: max |c| after the last kick [m/s] and a bound of max |F|/m after the last pair loop
        #: [m/s²] (inf: unknown, the next step is not fused; see simulate.advance)
        self.vmax = math.inf
        self.amax = math.inf
        nf = self.fplanes.size - 1
        self.acc = np.zeros((nf, simulate.EV_FIELDS))
        self.dur_hist = np.zeros((nf, HIST_NBINS))
        #: energy dissipated per chunk [J]: normal dashpot, tangential dashpot, Coulomb sliding
        #: (accumulated in sheared or frictional runs)
        self.diss = np.zeros((nf, simulate.DISS_FIELDS))
        #: net upward crossings of the sliding boundary per chunk (unfused kick's chunks, then the sweep's)
        self.cross_chunk = np.zeros(nchunk + nf, dtype=np.int64)
        self.bins_per_step = HIST_BINS_PER_TC / float(steps_per_contact)
        self.n_overflows = 0
        #: Contact history and event statistics on (always, except in benchmarks of their cost; a
        #: frictional run always tracks, since the tangential spring is contact history).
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
            self.select_entries(math.inf)
        if state.force is None or state.v_half is None or (self.frictional and state.omega_half is None):
            self._initial_force()
        if self.frictional:
            self._mark_spins()

    def _mark_spins(self) -> None:
        """Mark the particles whose spins the next two kicks must take although they had no contact.

        The kick leaves alone the spins of the particles with no contact in the last two pair loops
        (:func:`sskt.dem.engine.simulate._kick_range`), which is exact when their torque is zero and
        ω_p = ω. A state from this engine (a checkpoint, or the first forces of a fresh one) has that
        for every particle without contact; one given otherwise (a torque, or ω(t) ≠ ω(t − Δt/2),
        on a particle with no contact) may not. Those particles get a count of 1 in the row of the
        pair loop before last, which only the next kick reads (then zeroes), and, where they have a
        torque, in the last pair loop's row, which the next pair loop reads only to ask whether a
        count exceeds 1 and the next two kicks read: so both kicks take them, and no result
        differs from kicking every particle.
        """
        s = self.step
        torque = (self.tq != 0.0).any(axis=1)
        odd = torque | (self.wp != self.w).any(axis=1)
        last = self.touch[s % 2]
        self.touch[(s + 1) % 2][odd] = 1
        last[torque & (last == 0)] = 1

    # ------------------------------------------------------------------ buffers
    def _alloc_list(self, capacity: int, entries: int, keep: bool) -> None:
        """Scratch rows (N × capacity) and the two CSR buffers (``entries`` each)."""
        n = self.n
        self.rows = np.zeros((n, capacity), dtype=np.int32)
        self.count = np.zeros(n, dtype=np.int32)
        nbj2 = np.zeros((2, entries), dtype=np.int32)
        rowid = np.zeros(entries, dtype=np.int32)  # row of each entry of the current list
        sel = np.zeros(entries, dtype=np.int32)  # the pruned list: entries of the current list (select_entries)
        hist2 = np.zeros((2, self.hist_fields, entries))  # field-major (see sskt.dem.engine.partition)
        hist2[:, 0, :] = INACTIVE
        if keep:
            old = self.nbj2.shape[1]
            nbj2[:, :old] = self.nbj2
            rowid[:old] = self.rowid
            sel[:old] = self.sel
            hist2[:, :, :old] = self.hist2
        else:
            self.off2 = np.zeros((2, n + 1), dtype=np.int64)
        self.nbj2, self.rowid, self.hist2, self.sel = nbj2, rowid, hist2, sel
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

    def _law(self) -> tuple:
        """(k, η_n, clip, μ, k_t, η_t, g, 1/m) as the kernels take it: the dashpots of the particles' pair
        when they all have one mass, or g > 0 and each pair's scaled in the kernels
        (:func:`sskt.dem.engine.contact.pair_damping`)."""
        p, fr = self.params, self.friction
        mu, k_t, eta_t = (fr.mu, fr.k_t, fr.eta_t) if fr is not None else (0.0, 0.0, 0.0)
        scale, g = self.damping
        return (float(p.k), float(p.eta_n) * scale, bool(p.clip_attractive), float(mu), float(k_t),
                float(eta_t) * scale, float(g), self.inv_mass)

    @property
    def _track(self) -> bool:
        return bool(self.track_contacts or self.frictional)

    # ------------------------------------------------------------------ list
    def rebuild(self) -> None:
        """Sort particles by cell and rebuild the neighbour list now (history carried over)."""
        par = specialize.parallel_flag()  # the parallel kernels, or on one thread their serial twins
        while True:
            status, mx, total = specialize.call(
                simulate.rebuild, self.sheared, self.frictional, par, self.x, self.v, self.vp, self.f, self.w, self.wp,
                self.tq, self.radius, self.mass, self.inv_mass, self.inertia, self.inv_inertia, self.ids, self.touch,
                self.rows, self.count, self.nbj2, self.off2, self.rowid, self.hist2, self.cur, self.box, self.offset, self.ncell,
                self.use_cells, self.skin, self.cell_of, self.cell_start, self.order, self.inv_order, self.tmp3,
                self.tmp1, self.pstart, self._track, -1)
            if status == simulate.OVERFLOW:
                self._grow(mx, total)
                continue
            self._check(status)
            break
        self.cur = 1 - self.cur
        self.bound = 0.0
        self.n_rebuilds += 1
        self.select_entries(float(simulate.prune_reach(self.skin, float(self.prune[2]), self.prune_steps)))
        self.prune[2] = 0.0

    def select_entries(self, reach: float) -> None:
        """Prune the current list to the entries within ``reach`` [m] of contact (inf: all of them)."""
        c = self.cur
        specialize.call(specialize.threaded(simulate.select_entries), self.sheared, self.frictional, self.x,
                        self.radius, self.box, self.offset, self.rowid, self.nbj2[c], self.hist2[c], self.off2[c], self.pstart, float(reach),
                        self._track, self.sel, self.send)
        self.prune[0] = 0.0
        self.prune[1] = reach

    @property
    def n_prunes(self) -> int:
        """Prunes of the neighbour list so far (not counting those at list builds)."""
        return int(self.prune[3])

    def _insert_history(self, ij: np.ndarray, values: np.ndarray) -> None:
        """Put a State's pair history (indices of the state's order, the (i, j) orientation) into the
        current half list, negating the spring where the pair is listed in j's row."""
        a = self.inv_order[ij[:, 0]]
        b = self.inv_order[ij[:, 1]]
        nbj, off, hist = self.nbj2[self.cur], self.off2[self.cur], self.hist2[self.cur]
        nf = min(values.shape[1], self.hist_fields)
        for m in range(a.size):
            for p, q, sign in ((a[m], b[m], 1.0), (b[m], a[m], -1.0)):  # listed in one of the two rows
                lo = off[p]
                hit = np.nonzero(nbj[lo: off[p + 1]] == q)[0]
                if hit.size:
                    row = values[m, :nf].copy()
                    if nf > HIST_SPRING:
                        row[HIST_SPRING:HIST_SPRING + 3] *= sign
                    hist[:nf, lo + hit[0]] = row
                    break
            else:
                raise EngineError("state contact history names a pair that is not within the list cutoff")

    def _initial_force(self) -> None:
        c = self.cur
        s = self.step
        self.f[:] = 0.0  # the pair loop accumulates into f, the torques and the contact counts
        self.tq[:] = 0.0
        self.touch[s % 2] = 0
        # v and vp both hold v(t) here (the spring's increment in this first pair loop is v(t) Δt)
        specialize.call(simulate.force_step, self.sheared, self.frictional, specialize.parallel_flag(), self.x,
                        self.v, self.vp, self.w, self.wp, self.tq, self.radius, self.box, self.shear_rate, self.offset, self.nbj2[c], self.off2[c], self.rowid,
                        self.sel, self.send, self.hist2[c], self.touch[(s - 1) % 2], self.touch[s % 2], self.f,
                        self._law(), self.dt, s,
                        self.fplanes, self.pstart, self.acc, self.dur_hist, self.diss, self.bins_per_step, True,
                        bool(self.prefetch), self.fbound, numba.get_num_threads())
        self.v -= 0.5 * self.dt * self.f * self.inv_mass[:, None]
        if self.frictional:
            self.w -= 0.5 * self.dt * self.tq * self.inv_inertia[:, None]
        self.acc[:] = 0.0
        self.diss[:] = 0.0

    # ------------------------------------------------------------------ stepping
    def advance(self, n_steps: int) -> None:
        """Advance ``n_steps`` time steps."""
        left = int(n_steps)
        law = self._law()
        par = specialize.parallel_flag()
        while left > 0:
            (status, done, self.step, self.bound, self.cur, self.pending, self.need, self.vmax, self.amax, mx, total,
             nreb, nfused) = specialize.call(
                simulate.advance, self.sheared, self.frictional, par, left, self.step, self.t0, self.bound, self.cur,
                self.pending, self.need, self.vmax, self.amax, self.x, self.v, self.vp, self.f, self.w, self.wp, self.tq, self.radius,
                self.mass, self.inv_mass, self.inertia, self.inv_inertia, self.ids, self.touch, self.rows, self.count,
                self.nbj2, self.off2, self.rowid, self.hist2, self.sel, self.send, self.prune, self.box,
                self.shear_rate, self.ncell, self.use_cells, self.skin, self.rcut, self.cell_of, self.cell_start,
                self.order, self.inv_order, self.tmp3, self.tmp1,
                self.fplanes, self.pstart, self.fbound, self.inv_mass_max, law, self.dt, self.chunk_lo,
                self.vmax_chunk, self.cross_chunk, self.acc, self.dur_hist, self.diss, self.bins_per_step,
                self._track, bool(self.prefetch), numba.get_num_threads(), int(self.prune_steps), self.fuse_steps)
            self.n_rebuilds += nreb
            self.n_fused += nfused
            left -= done
            if status == simulate.OVERFLOW:
                self._grow(mx, total)
                continue
            self._check(status)
        vmax = self.vmax  # max |c| after the last kick (peculiar speeds)
        if not math.isfinite(vmax):
            c = self.v.copy()
            c[:, 0] -= self.shear_rate * (self.x[:, 1] - 0.5 * float(self.box[1]))
            vmax = float(np.sqrt(np.einsum("ij,ij->i", c, c)).max())
        problem = guard.too_fast(self.step, self.params.k, self.dt, self.radius, self.mass, vmax)
        if problem:
            raise EngineError(problem)

    def _check(self, status: int) -> None:
        if status == simulate.LOST_CONTACT:
            msg = f"step {self.step}: a live contact is missing from the rebuilt neighbour list"
            if 2.0 * self.bound > self.skin:
                # a pair that touched at the last step is now more than a skin apart: its two particles,
                # each of which moved at most `bound` since the last build, moved apart by more than the
                # skin in one step, which only a too coarse step allows
                d = 2.0 * float(np.mean(self.radius))
                raise EngineError(
                    f"{msg}: particles moved up to {self.bound / d:.3g} d since the last list build, so a pair up to "
                    f"{2.0 * self.bound / d:.3g} d, more than the skin of {self.skin / d:.3g} d. The time step is too "
                    "coarse for these speeds (the initial T_k is too high for the stiffness k, or the run went "
                    "unstable): raise [run] dt_per_contact or [neighbor] skin, or lower [initial] T_k")
            raise EngineError(f"{msg} (particles moved {self.bound:.3g} m since the last build, skin "
                              f"{self.skin:.3g} m): please report this as a bug")
        if status == simulate.NOT_FINITE:
            raise EngineError(f"step {self.step}: non-finite velocity (time step too large or bad state?): raise "
                              "[run] dt_per_contact or lower [initial] T_k")

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.t0 + self.step * self.dt

    @property
    def offset(self) -> float:
        """Current image offset δ(t) [m] of the box above (same expression as the kernels'; 0 unsheared)."""
        if not self.sheared:
            return 0.0
        return float(offset_at(self.shear_rate, float(self.box[0]), float(self.box[1]), self.t))

    @property
    def kernel(self) -> str:
        """The compiled combination this engine runs: boundary and contact law."""
        return (("lees-edwards" if self.sheared else "periodic") + "/"
                + ("frictional" if self.frictional else "frictionless"))

    @property
    def net_crossings(self) -> int:
        """Net number of crossings through y = L_y (upward minus downward) since the start."""
        return int(self.cross_chunk.sum())

    # ------------------------------------------------------------------ measuring
    def measure(self, d: float | None = None, rho: float | None = None) -> dict:
        """Instantaneous quantities at the current step (see :mod:`sskt.dem.engine.quantity`); the reduced
        ones (sheared runs) use the diameter d [m] and density ρ [kg/m³] (default: from the particles)."""
        c = self.cur
        kin = specialize.threaded(quantity.kinetic_sums)(self.x, self.v, self.f, self.inv_mass, self.mass, self.dt,
                                                         self.shear_rate, self.box[1], self.chunk_lo).sum(axis=0)
        con = specialize.call(specialize.threaded(quantity.contact_sums), self.sheared, self.frictional, self.x, self.vp,
                              self.wp, self.radius, self.box, self.shear_rate, self.offset, self.nbj2[c], self.off2[c],
                              self.hist2[c], self._law(), self.chunk_lo).sum(axis=0)
        spin = None
        if self.frictional:
            spin = specialize.threaded(quantity.spin_sums)(self.w, self.tq, self.inv_inertia, self.inertia, self.dt,
                                                           self.chunk_lo).sum(axis=0)
        d = 2.0 * float(self.radius.mean()) if d is None else d
        rho = float(self.mass.mean() / (np.pi / 6.0 * d**3)) if rho is None else rho
        return quantity.instantaneous(kin, con, spin, self.n, float(np.prod(self.box)), self.shear_rate, d, rho)

    def take_events(self) -> np.ndarray:
        """Event totals since the last call [begun, ended, ended binary, Σ duration, Σ binary duration] (steps)."""
        tot = self.acc.sum(axis=0)
        self.acc[:] = 0.0
        return tot

    def take_dissipation(self) -> np.ndarray:
        """Energy dissipated since the last call [J]: [normal dashpot, tangential force below the Coulomb
        limit, at the limit and with the springs of contacts that end] (:mod:`sskt.dem.engine.friction`;
        accumulated in sheared or frictional runs; zeros in a periodic frictionless one)."""
        tot = self.diss.sum(axis=0)
        self.diss[:] = 0.0
        return tot

    def duration_histogram(self) -> tuple[np.ndarray, np.ndarray]:
        """Counts of ended contacts by duration, and the bin edges (:func:`duration_edges`)."""
        return self.dur_hist.sum(axis=0), duration_edges()

    def velocity_profile(self, nbins: int) -> np.ndarray:
        """[count, Σ v_x] in nbins slabs of y (full-step lab velocities)."""
        return quantity.profile_sums(self.x, self.v, self.f, self.inv_mass, self.dt, self.box[1], int(nbins))

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Live contacts (i < j) in the current particle order and their history rows (the spring of
        the (i, j) orientation)."""
        c = self.cur
        nbj, off, hist = self.nbj2[c], self.off2[c], self.hist2[c]
        total = int(off[-1])
        i = np.repeat(np.arange(self.n), np.diff(off))
        e = np.nonzero(hist[0, :total] > ACTIVE_ABOVE)[0]
        i, j = i[e], nbj[e].astype(np.int64)
        h = hist[:, e].T.copy()
        if self.hist_fields > HIST_SPRING:
            h[i > j, HIST_SPRING:HIST_SPRING + 3] *= -1.0
        return np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1).astype(np.int64), h

    def neighbors(self) -> tuple[np.ndarray, np.ndarray]:
        """The current half list as (offsets (N+1,), neighbour indices): row i is nbj[off[i]:off[i+1]].

        Each pair within the cutoff appears once, in the row of one of its two particles.
        """
        c = self.cur
        return self.off2[c].copy(), self.nbj2[c, : self.off2[c, -1]].copy()

    def velocities(self) -> np.ndarray:
        """Full-step lab velocities v(t) [m/s]."""
        return self.v + 0.5 * self.dt * self.f * self.inv_mass[:, None]

    def spins(self) -> np.ndarray:
        """Full-step angular velocities ω(t) [rad/s] (zeros when frictionless)."""
        if not self.frictional:
            return np.zeros((self.n, 3))
        return self.w + 0.5 * self.dt * self.tq * self.inv_inertia[:, None]

    def to_state(self) -> State:
        """The current state, in the engine's particle order, with everything needed to resume."""
        ij, hist = self.contacts()
        st = State(x=self.x.copy(), v=self.velocities(), radius=self.radius.copy(), mass=self.mass.copy(),
                   box=self.box.copy(), t=self.t, step=self.step, ids=self.ids.copy(), contacts_ij=ij,
                   contacts_hist=hist, n_touching=self.touch[self.step % 2].copy(), v_half=self.v.copy(),
                   force=self.f.copy())
        if self.frictional:
            st.omega = self.spins()
            st.omega_half = self.w.copy()
            st.torque = self.tq.copy()
        return st
