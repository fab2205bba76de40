"""The sheared / frictional engine: state arrays, Lees–Edwards list, spins and the kernels of simulate_shear.

:class:`ShearEngine` has the interface of :class:`sskt.dem.engine.engine.Engine` (``advance``, ``measure``,
``take_events``, ``rebuild``, ``to_state``, ...) plus the shear facts (``offset``, ``net_crossings``,
``take_dissipation``, ``velocity_profile``). Overflow (grow and redo), lost contacts and non-finite
values are handled as there, never silently.

Contact history per pair (``hist`` fields: :data:`sskt.dem.engine.simulate_shear.HIST_NAMES_FRICTION` when
frictional, else the periodic two) is carried across rebuilds by :func:`sskt.dem.engine.partition.transfer_history`
and through a :class:`~sskt.dem.engine.state.State` as i < j rows, the (i, j) copy's sign; on loading, the
(j, i) copy gets the spring negated.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..._validate import ParameterError
from . import guard
from . import quantity_shear as qs
from . import simulate_shear as ss
from .contact import ContactParams
from .engine import HIST_BINS_PER_TC, HIST_NBINS, EngineCommon, EngineError, _n_chunks
from .friction import FrictionParams, sphere_inertia
from .lees_edwards import offset_at
from .partition import ACTIVE_ABOVE, HIST_FIELDS, INACTIVE, cell_grid, initial_capacity
from .simulate import OVERFLOW
from .state import State


class ShearEngine(EngineCommon):
    """Velocity-Verlet DEM of LSD spheres (optionally frictional, with spins) under Lees–Edwards shear.

    Parameters
    ----------
    state : State
        Initial state (copied); lab-frame velocities. A checkpoint (``v_half``, ``force``,
        ``omega_half``, ``torque``) resumes bit-identically.
    params : ContactParams
    dt : float [s]
    skin : float [m]
    shear_rate : float [1/s]
        γ̇ ≥ 0 (0: a periodic box).
    friction : FrictionParams or None
        None: frictionless, no spins. Given (even with μ = 0): the tangential law and spins run.
    steps_per_contact : float
    log : callable, optional
    """

    def __init__(self, state: State, params: ContactParams, dt: float, skin: float, shear_rate: float = 0.0,
                 friction: FrictionParams | None = None, steps_per_contact: float = 50.0,
                 log: Callable[[str], None] | None = None):
        self.params = params
        self.friction = friction
        self.frictional = friction is not None
        self.shear_rate = float(shear_rate)
        self.dt = float(dt)
        self.skin = float(skin)
        self.log = log or (lambda msg: None)
        guard.check_state(state, params.k, self.dt, shear_rate=self.shear_rate, what="state")
        problem = guard.contact_problem(params, friction, float(state.mass.min()), self.dt)
        if problem:
            raise ParameterError(problem)
        n = state.n
        self.n = n
        self.box = state.box.copy()
        self.step = int(state.step)
        self.t0 = float(state.t) - self.step * self.dt
        self.x = state.x.copy()
        self.ids = state.ids.copy()
        # vectors: v(t − Δt/2), vp, F, ω(t − Δt/2), ωp, torque
        self.vecs = np.zeros((6, n, 3))
        self.vecs[0] = state.v if state.v_half is None else state.v_half
        self.vecs[1] = state.v
        if state.force is not None:
            self.vecs[2] = state.force
        omega = getattr(state, "omega", None)
        omega_half = getattr(state, "omega_half", None)
        torque = getattr(state, "torque", None)
        if omega is not None:
            self.vecs[3] = omega if omega_half is None else omega_half
            self.vecs[4] = omega
        if torque is not None:
            self.vecs[5] = torque
        inertia = sphere_inertia(state.mass, state.radius)
        # scalars: radius, mass, 1/m, 1/I, I
        self.scal = np.stack([state.radius, state.mass, 1.0 / state.mass, 1.0 / inertia, inertia])
        self.touch = np.zeros((2, n), dtype=np.int32)
        self.touch[self.step % 2] = state.n_touching
        self.rcut = 2.0 * float(state.radius.max()) + self.skin
        if self.rcut >= 0.5 * float(self.box.min()):
            raise ValueError(f"box edge {self.box.min():.4g} m must exceed twice the list cutoff {self.rcut:.4g} m")
        ncell = cell_grid(self.box, self.rcut)
        self.use_cells = bool(np.all(ncell >= 3))
        self.ncell = ncell if self.use_cells else np.ones(3, dtype=np.int64)
        self.cell_of = np.zeros(n, dtype=np.int64)
        self.cell_start = np.zeros(int(np.prod(self.ncell)) + 1, dtype=np.int64)
        self.order = np.zeros(n, dtype=np.int64)
        self.inv_order = np.zeros(n, dtype=np.int64)
        self.tmp3 = np.zeros((n, 3))
        self.tmp1 = np.zeros(n)
        self.vtmp = np.zeros_like(self.vecs)
        self.stmp = np.zeros_like(self.scal)
        self.itmp = np.zeros_like(self.ids)
        self.ttmp = np.zeros_like(self.touch)
        self.hist_fields = ss.HIST_FIELDS_FRICTION if self.frictional else HIST_FIELDS
        d_mean = 2.0 * float(state.radius.mean())
        self.capacity = initial_capacity(state.phi, self.rcut / d_mean)
        self._alloc_list(self.capacity, keep=False)
        self.cur = 0
        nchunk = _n_chunks(n)
        self.chunk_lo = np.linspace(0, n, nchunk + 1).round().astype(np.int64)
        self.vmax_chunk = np.zeros(nchunk)
        self.cross_chunk = np.zeros(nchunk, dtype=np.int64)
        self.acc = np.zeros((nchunk, 5))
        self.acc_e = np.zeros((nchunk, ss.DISS_FIELDS))
        self.dur_hist = np.zeros((nchunk, HIST_NBINS))
        self.bins_per_step = HIST_BINS_PER_TC / float(steps_per_contact)
        self.bound = 0.0
        self.pending = False
        self.need = False
        self.n_rebuilds = 0
        self.n_overflows = 0
        self.rebuild()
        if state.contacts_ij.shape[0]:
            self._insert_history(state.contacts_ij, state.contacts_hist)
        if state.force is None or state.v_half is None:
            self._initial_force()

    # ------------------------------------------------------------------ views
    @property
    def v(self) -> np.ndarray:
        return self.vecs[0]

    @property
    def f(self) -> np.ndarray:
        return self.vecs[2]

    @property
    def radius(self) -> np.ndarray:
        return self.scal[0]

    @property
    def mass(self) -> np.ndarray:
        return self.scal[1]

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.t0 + self.step * self.dt

    @property
    def offset(self) -> float:
        """Current image offset δ(t) [m] (same expression as the kernel's)."""
        if self.shear_rate == 0.0:
            return 0.0
        return float(offset_at(self.shear_rate, float(self.box[0]), float(self.box[1]), self.t))

    @property
    def net_crossings(self) -> int:
        """Net number of crossings through y = L_y (upward minus downward) since the start."""
        return int(self.cross_chunk.sum())

    # ------------------------------------------------------------------ buffers
    def _alloc_list(self, capacity: int, keep: bool) -> None:
        n = self.n
        nbj2 = np.zeros((2, n, capacity), dtype=np.int32)
        hist2 = np.zeros((2, n, capacity, self.hist_fields))
        hist2[..., 0] = INACTIVE
        if keep:
            old = self.nbj2.shape[2]
            nbj2[:, :, :old] = self.nbj2
            hist2[:, :, :old, :] = self.hist2
        else:
            self.count2 = np.zeros((2, n), dtype=np.int32)
        self.nbj2, self.hist2 = nbj2, hist2
        self.capacity = capacity

    def _grow(self, needed: int) -> None:
        new = int(math.ceil(needed * 1.25)) + 4
        self.log(f"step {self.step}: neighbour list row of {needed} > capacity {self.capacity}; "
                 f"capacity grown to {new}, step redone")
        self._alloc_list(new, keep=True)
        self.n_overflows += 1

    def memory_bytes(self) -> int:
        """Bytes held in the engine's arrays."""
        return int(sum(a.nbytes for a in vars(self).values() if isinstance(a, np.ndarray)))

    def _fparams(self) -> tuple[float, float, float]:
        fr = self.friction
        return (fr.mu, fr.k_t, fr.eta_t) if fr is not None else (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ list
    def rebuild(self) -> None:
        """Sort particles by cell and rebuild the Lees–Edwards list now (history carried over)."""
        while True:
            status, mx = ss.rebuild_le(self.x, self.vecs, 6 if self.frictional else 3, self.scal, self.ids,
                                       self.touch, self.nbj2, self.count2, self.hist2, self.cur, self.box,
                                       self.ncell, self.use_cells, self.skin, self.offset, self.cell_of,
                                       self.cell_start, self.order, self.inv_order, self.tmp3, self.tmp1,
                                       self.vtmp, self.stmp, self.itmp, self.ttmp)
            if status == OVERFLOW:
                self._grow(mx)
                continue
            self._check(status)
            break
        self.cur = 1 - self.cur
        self.bound = 0.0
        self.n_rebuilds += 1

    def _insert_history(self, ij: np.ndarray, values: np.ndarray) -> None:
        a = self.inv_order[ij[:, 0]]
        b = self.inv_order[ij[:, 1]]
        nbj, count, hist = self.nbj2[self.cur], self.count2[self.cur], self.hist2[self.cur]
        nf = min(values.shape[1], self.hist_fields)
        flipped = values.copy()
        if nf > ss.HIST_SPRING:
            flipped[:, ss.HIST_SPRING:ss.HIST_SPRING + 3] *= -1.0
        for p, q, val in ((a, b, values), (b, a, flipped)):
            for m in range(p.size):
                row = nbj[p[m], : count[p[m]]]
                hit = np.nonzero(row == q[m])[0]
                if hit.size == 0:
                    raise EngineError("state contact history names a pair that is not within the list cutoff")
                hist[p[m], hit[0], :nf] = val[m, :nf]

    def _force(self, acc: np.ndarray, acc_e: np.ndarray, dur_hist: np.ndarray) -> None:
        c, s, p = self.cur, self.step, self.params
        mu, k_t, eta_t = self._fparams()
        ss.force_step_le(self.x, self.vecs[1], self.vecs[4], self.scal[0], self.box, self.nbj2[c], self.count2[c],
                         self.hist2[c], self.touch[(s - 1) % 2], self.touch[s % 2], self.vecs[2], self.vecs[5], p.k,
                         p.eta_n, p.clip_attractive, self.frictional, mu, k_t, eta_t, self.shear_rate, self.offset,
                         self.dt, s, self.chunk_lo, acc, acc_e, dur_hist, self.bins_per_step)

    def _initial_force(self) -> None:
        self._force(self.acc, self.acc_e, self.dur_hist)
        self.vecs[0] -= 0.5 * self.dt * self.vecs[2] * self.scal[2][:, None]
        if self.frictional:
            self.vecs[3] -= 0.5 * self.dt * self.vecs[5] * self.scal[3][:, None]
        self.acc[:] = 0.0
        self.acc_e[:] = 0.0

    # ------------------------------------------------------------------ stepping
    def advance(self, n_steps: int) -> None:
        """Advance ``n_steps`` time steps."""
        left = int(n_steps)
        p = self.params
        mu, k_t, eta_t = self._fparams()
        while left > 0:
            (status, done, self.step, self.bound, self.cur, self.pending, self.need, mx, nreb) = ss.advance_le(
                left, self.step, self.bound, self.cur, self.pending, self.need, self.t0, self.x, self.vecs,
                self.scal, self.ids, self.touch, self.nbj2, self.count2, self.hist2, self.box, self.ncell,
                self.use_cells, self.skin, self.rcut, self.cell_of, self.cell_start, self.order, self.inv_order,
                self.tmp3, self.tmp1, self.vtmp, self.stmp, self.itmp, self.ttmp, p.k, p.eta_n, p.clip_attractive,
                self.frictional, mu, k_t, eta_t,
                self.shear_rate, self.dt, self.chunk_lo, self.vmax_chunk, self.cross_chunk, self.acc, self.acc_e,
                self.dur_hist, self.bins_per_step)
            self.n_rebuilds += nreb
            left -= done
            if status == OVERFLOW:
                self._grow(mx)
                continue
            self._check(status)
        c = self.vecs[0].copy()  # peculiar velocities: less the imposed profile
        c[:, 0] -= self.shear_rate * (self.x[:, 1] - 0.5 * float(self.box[1]))
        problem = guard.too_fast(self.step, self.params.k, self.dt, self.radius, self.mass,
                                 float(np.sqrt(np.einsum("ij,ij->i", c, c)).max()))
        if problem:
            raise EngineError(problem)

    # ------------------------------------------------------------------ measuring
    def measure(self, d: float | None = None, rho: float | None = None) -> dict:
        """Instantaneous quantities (see :mod:`sskt.dem.engine.quantity_shear`); reduced ones need d and ρ."""
        c, p = self.cur, self.params
        mu, k_t, eta_t = self._fparams()
        kin = qs.kinetic_sums_le(self.x, self.vecs[0], self.vecs[2], self.scal[2], self.scal[1], self.dt,
                                 self.shear_rate, self.box[1], self.chunk_lo).sum(axis=0)
        con = qs.contact_sums_le(self.x, self.vecs[1], self.vecs[4], self.scal[0], self.box, self.nbj2[c],
                                 self.count2[c], self.hist2[c], p.k, p.eta_n, p.clip_attractive, self.frictional,
                                 k_t, eta_t, self.shear_rate, self.offset, self.chunk_lo).sum(axis=0)
        spin = None
        if self.frictional:
            spin = qs.spin_sums(self.vecs[3], self.vecs[5], self.scal[3], self.scal[4], self.dt,
                                self.chunk_lo).sum(axis=0)
        d = 2.0 * float(self.scal[0].mean()) if d is None else d
        rho = float(self.scal[1].mean() / (np.pi / 6.0 * d**3)) if rho is None else rho
        return qs.instantaneous_shear(kin, con, spin, self.n, float(np.prod(self.box)), self.shear_rate, d, rho)

    def velocity_profile(self, nbins: int) -> np.ndarray:
        """[count, Σ v_x] in nbins slabs of y (full-step lab velocities)."""
        return qs.profile_sums(self.x, self.vecs[0], self.vecs[2], self.scal[2], self.dt, self.box[1], int(nbins))

    def take_dissipation(self) -> np.ndarray:
        """Energy dissipated since the last call [J]: [normal dashpot, tangential dashpot, Coulomb sliding]."""
        tot = self.acc_e.sum(axis=0)
        self.acc_e[:] = 0.0
        return tot

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Live contacts (i < j) in the current particle order and their history rows."""
        c = self.cur
        nbj, count, hist = self.nbj2[c], self.count2[c], self.hist2[c]
        valid = np.arange(self.capacity)[None, :] < count[:, None]
        live = valid & (hist[..., 0] > ACTIVE_ABOVE)
        i, k = np.nonzero(live)
        j = nbj[i, k].astype(np.int64)
        keep = i < j
        return np.stack([i[keep], j[keep]], axis=1).astype(np.int64), hist[i[keep], k[keep], :].copy()

    def velocities(self) -> np.ndarray:
        """Full-step lab velocities v(t) [m/s]."""
        return self.vecs[0] + 0.5 * self.dt * self.vecs[2] * self.scal[2][:, None]

    def spins(self) -> np.ndarray:
        """Full-step angular velocities ω(t) [rad/s]."""
        return self.vecs[3] + 0.5 * self.dt * self.vecs[5] * self.scal[3][:, None]

    def to_state(self) -> State:
        """The current state (engine particle order) with everything needed to resume."""
        ij, hist = self.contacts()
        st = State(x=self.x.copy(), v=self.velocities(), radius=self.scal[0].copy(), mass=self.scal[1].copy(),
                   box=self.box.copy(), t=self.t, step=self.step, ids=self.ids.copy(), contacts_ij=ij,
                   contacts_hist=hist, n_touching=self.touch[self.step % 2].copy(), v_half=self.vecs[0].copy(),
                   force=self.vecs[2].copy())
        if self.frictional:
            st.omega = self.spins()
            st.omega_half = self.vecs[3].copy()
            st.torque = self.vecs[5].copy()
        return st
