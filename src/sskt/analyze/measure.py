"""Per-frame measurements on particle arrays read from a trajectory, with the DEM engine's own kernels.

A frame is turned into SI arrays (:func:`frame_arrays`), put into the primary cell of the
Lees–Edwards geometry (:func:`to_primary_cell`: a LAMMPS-style box with tilt xy is the sliding
brick with image offset δ = xy mod L_x, conventions §4), and measured by the engine's measurement
kernels (:mod:`sskt.dem.engine.quantity`, Lees–Edwards geometry; γ̇ = 0 is the periodic box):

* T_k, E_kin and the kinetic stress from the peculiar velocities c = v − γ̇ (y − L_y/2) x̂ (the mean
  of c removed), T_e = Σ k ξ²/(m N) and E_el from the overlaps of the LSD law, contacts per particle
  and the coordination number Z = 2 N_c/N, the contact stress Σ r F/V of the LSD normal law
  (frictionless contacts: the dashpot force from the relative velocities in the frame), T_r and
  E_rot from the angular velocities (solid spheres, I = 2 m r²/5).
* With friction the tangential forces depend on a spring history that no frame holds: the contact
  stress then comes only from per-atom stress columns (LAMMPS ``compute stress/atom NULL virial``:
  s_ab = −(virial per atom) in pressure·volume units, so P^col_ab = −Σ s_ab / V), or is absent.

The contacts of a frame are the pairs with |r_ij| < r_i + r_j, found with the engine's cell list
(skin 0) — the same criterion as the engine's contact count — and returned as particle-id pairs for
the contact events of :mod:`sskt.analyze.events`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import positive
from ..dem.engine import quantity as qs
from ..dem.engine import specialize
from ..dem.engine.contact import ContactParams, pair_damping
from ..dem.engine.partition import build_half_list, build_list_brute, cell_buffers, cell_sort
from ..dem.engine.state import State
from .reader import Frame, TrajectoryError

#: Columns a frame must have (one of each group).
POSITION_NAMES = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))
VELOCITY_NAMES = ("vx", "vy", "vz")
OMEGA_NAMES = ("omegax", "omegay", "omegaz")


@dataclass(frozen=True)
class Units:
    """SI value of one length, mass and time unit of the file (1, 1, 1 for SI files).

    LAMMPS ``units lj`` (and any reduced units) need all three scales, e.g. σ = d [m],
    m [kg] and τ = σ √(m/ε) [s]; velocities scale by σ/τ, angular velocities by 1/τ,
    per-atom stress (pressure·volume = energy) by m σ²/τ².
    """

    length: float = 1.0
    mass: float = 1.0
    time: float = 1.0

    def __post_init__(self) -> None:
        for name, unit in (("length", "m"), ("mass", "kg"), ("time", "s")):  # frozen: set through object
            object.__setattr__(self, name, positive(f"Units: {name}", getattr(self, name), unit, scalar=True))

    @property
    def velocity(self) -> float:
        """SI value of one velocity unit of the file [m/s]."""
        return self.length / self.time

    @property
    def energy(self) -> float:
        """SI value of one energy unit of the file [J]."""
        return self.mass * self.length**2 / self.time**2


@dataclass
class Particles(State):
    """SI arrays of one frame (a :class:`~sskt.dem.engine.state.State`, particles in id order, positions
    in the primary cell of :func:`to_primary_cell`) plus the image offset δ ∈ [0, L_x) [m] and the
    per-atom stress s_ab (N, 6) [J] (xx yy zz xy xz yz) when the file has it."""

    stress: np.ndarray | None = None
    offset: float = 0.0
    #: rows of the sliding brick each particle was moved down to enter the cell (None: not known)
    rows: np.ndarray | None = None
    #: the same rows as counted for the positions (kept when ``rows`` is reset), for :meth:`shift_offset`
    cell_rows: np.ndarray | None = None

    def shift_offset(self, shift: float) -> None:
        """Take the image offset δ − ``shift`` [m] (mod L_x) for every image across the y boundary.

        The contact search, the overlaps and the contact stress read the offset and the positions in the
        cell; a particle moved into the cell by k rows (:func:`to_primary_cell`) moves with it, to
        x + k ``shift`` (mod L_x). The velocities do not change (an image k rows down moves with
        v_x − k γ̇ L_y whatever the offset).
        """
        if shift == 0.0:
            return
        lx = float(self.box[0])
        off = self.offset - shift
        off = float(off - lx * math.floor(off / lx))
        self.offset = 0.0 if off >= lx else off
        k = self.cell_rows
        if k is not None and np.any(k):
            col = np.mod(self.x[:, 0] + k * shift, lx)
            col[(col >= lx) | (col < 0.0)] = 0.0
            self.x[:, 0] = col

    def shift_velocities(self, shear_rate: float, where: str) -> None:
        """Give a particle moved down by k rows the velocity of that image, v_x − k γ̇ L_y (conventions §4)."""
        if shear_rate == 0:
            return
        if self.rows is None:
            raise TrajectoryError(f"{where}: unwrapped positions under shear need the image flags (columns ix iy iz) "
                                  "to tell which image each velocity belongs to; dump x y z (or add ix iy iz)")
        if np.any(self.rows):
            self.v[:, 0] -= self.rows * shear_rate * self.box[1]


def _positive_finite(a: np.ndarray, name: str, unit: str, where: str) -> None:
    """Refuse a per-atom column with a value that is not a finite number > 0 (naming the first such)."""
    bad = ~((a > 0) & np.isfinite(a))
    if np.any(bad):
        k = int(np.argmax(bad))
        raise TrajectoryError(f"{where}: {name} must be a finite number > 0 [{unit}]; atom line {k + 1} of the "
                              f"frame has {float(a[k]):.6g}")


def _pick(frame: Frame, groups) -> tuple[str, ...] | None:
    for g in groups:
        if all(c in frame.columns for c in g):
            return g
    return None


def frame_arrays(frame: Frame, units: Units, rho: float | None, stress_prefix: str | None = None) -> Particles:
    """The SI particle arrays of a frame (sorted by id), or a :class:`TrajectoryError` naming what is missing.

    Radius from ``radius`` or ``diameter``; mass from ``mass`` or, when the file has none, from the
    density ``rho`` [kg/m^3] as ρ π d³/6. ``stress_prefix`` ``c_s`` reads columns ``c_s[1]`` .. ``c_s[6]``.
    """
    where = frame.where()
    cols = frame.columns
    pos = _pick(frame, POSITION_NAMES)
    if pos is None:
        raise TrajectoryError(f"{where}: no positions (columns x y z, xu yu zu, xs ys zs or xsu ysu zsu); "
                              f"the frame has {' '.join(cols)}")
    missing = [c for c in VELOCITY_NAMES if c not in cols]
    if missing:
        raise TrajectoryError(f"{where}: no velocities (missing column{'s' if len(missing) > 1 else ''} "
                              f"{' '.join(missing)}); the frame has {' '.join(cols)}")
    if "radius" in cols:
        radius = cols["radius"] * units.length
    elif "diameter" in cols:
        radius = 0.5 * cols["diameter"] * units.length
    else:
        raise TrajectoryError(f"{where}: no particle size (column radius or diameter); the frame has {' '.join(cols)}")
    _positive_finite(radius, "radius", "m", where)
    if "mass" in cols:
        mass = cols["mass"] * units.mass
        _positive_finite(mass, "mass", "kg", where)
    elif rho is not None:
        mass = rho * 4.0 / 3.0 * math.pi * radius**3
    else:
        raise TrajectoryError(f"{where}: no mass column and no density given")
    n = frame.n
    if "id" in cols:
        raw = cols["id"]
        bad = ~(np.isfinite(raw) & (raw == np.round(raw)) & (np.abs(raw) < 2.0**53))
        if np.any(bad):
            k = int(np.argmax(bad))
            raise TrajectoryError(f"{where}: atom ids must be integers; atom line {k + 1} of the frame has id "
                                  f"{float(raw[k]):.17g}")
        ids = raw.astype(np.int64)
    else:
        ids = np.arange(1, n + 1, dtype=np.int64)
    order = np.argsort(ids, kind="stable")
    ids = ids[order]
    if n > 1 and np.any(ids[1:] == ids[:-1]):
        dup = int(ids[1:][ids[1:] == ids[:-1]][0])
        raise TrajectoryError(f"{where}: atom id {dup} appears twice")
    r = np.column_stack([cols[c] for c in pos])[order]
    if pos[0] in ("xs", "xsu"):  # scaled (fractional) coordinates -> Cartesian (LAMMPS' h matrix)
        L, t = frame.lengths, frame.tilt
        r = np.column_stack([frame.lo[0] + r[:, 0] * L[0] + r[:, 1] * t[0] + r[:, 2] * t[1],
                             frame.lo[1] + r[:, 1] * L[1] + r[:, 2] * t[2], frame.lo[2] + r[:, 2] * L[2]])
    r = (r - frame.lo) * units.length
    known = pos[0] in ("x", "xs")  # stored (wrapped) positions: the velocity is that of this image
    if not known and all(c in cols for c in ("ix", "iy", "iz")):  # unwrapped: back to the stored image
        img = np.column_stack([cols[c] for c in ("ix", "iy", "iz")])[order]
        L, t = frame.lengths * units.length, frame.tilt * units.length
        r = r - np.column_stack([img[:, 0] * L[0] + img[:, 1] * t[0] + img[:, 2] * t[1],
                                 img[:, 1] * L[1] + img[:, 2] * t[2], img[:, 2] * L[2]])
        known = True
    v = np.column_stack([cols[c] for c in VELOCITY_NAMES])[order] * units.velocity
    omega = None
    if all(c in cols for c in OMEGA_NAMES):
        omega = np.column_stack([cols[c] for c in OMEGA_NAMES])[order] / units.time
    stress = None
    if stress_prefix:
        names = [f"{stress_prefix}[{k}]" for k in range(1, 7)]
        gone = [c for c in names if c not in cols]
        if gone:
            raise TrajectoryError(f"{where}: per-atom stress columns {' '.join(gone)} are missing; the frame has "
                                  f"{' '.join(cols)}")
        stress = np.column_stack([cols[c] for c in names])[order] * units.energy
    box = frame.lengths * units.length
    xy, xz, yz = frame.tilt * units.length
    if xz != 0.0 or yz != 0.0:
        raise TrajectoryError(f"{where}: tilt xz = {xz:g}, yz = {yz:g}: only an xy tilt (shear flow in x, gradient "
                              "in y) is supported")
    if n > 1 and np.all(r[:, 2] == r[0, 2]) and np.all(v[:, 2] == 0.0):
        raise TrajectoryError(f"{where}: every particle has the same z and v_z = 0: a two-dimensional run (LAMMPS "
                              "dimension 2); sskt analyze measures three-dimensional gases of spheres only")
    # two images of a particle differ by a lattice vector i a + n b + m c, whose y component is n L_y whatever
    # the tilt: none is shorter than the shortest edge
    contact = 2.0 * float(radius.max())  # the largest r_i + r_j
    if np.any(box < 2.0 * contact):
        k = int(np.argmin(box))
        raise TrajectoryError(f"{where}: box edge L_{'xyz'[k]} = {box[k]:.6g} m is shorter than twice the largest "
                              f"contact distance, 2 max(r_i + r_j) = {2.0 * contact:.6g} m: a pair could touch through "
                              "two periodic images, and the minimum-image contact search counts one")
    offset = float(xy - box[0] * math.floor(xy / box[0]))
    if offset >= box[0]:
        offset = 0.0
    x, rows = to_primary_cell(r, box, offset)
    for name, a in (("positions", x), ("velocities", v), ("angular velocities", omega),
                    ("per-atom stresses", stress)):
        if a is not None and not np.all(np.isfinite(a)):
            k = int(np.argmax(~np.all(np.isfinite(a), axis=1)))
            raise TrajectoryError(f"{where}: non-finite {name}: the atom of id {int(ids[k])} has "
                                  f"{' '.join(f'{float(c):.6g}' for c in a[k])}")
    if n > 1:  # a pair at distance 0 has no contact normal (the kernels would divide by 0)
        s = np.lexsort((x[:, 2], x[:, 1], x[:, 0]))
        same = np.all(x[s[1:]] == x[s[:-1]], axis=1)
        if np.any(same):
            k = int(np.argmax(same))
            a, b = sorted((int(ids[s[k]]), int(ids[s[k + 1]])))
            raise TrajectoryError(f"{where}: the atoms of id {a} and {b} are at the same position "
                                  f"({' '.join(f'{float(c):.6g}' for c in x[s[k]])} m in the cell): two spheres at "
                                  "distance 0 have no contact normal (a corrupt frame, or one atom written twice)")
    return Particles(ids=ids, x=x, v=np.ascontiguousarray(v), radius=np.ascontiguousarray(radius[order]),
                     mass=np.ascontiguousarray(mass[order]), omega=omega, stress=stress, box=box, offset=offset,
                     rows=rows if known else None, cell_rows=rows)


def to_primary_cell(r: np.ndarray, box: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions r (N, 3) [m] relative to the cell's lower corner, moved into [0, L_x)×[0, L_y)×[0, L_z),
    and the number of rows k each was moved down.

    A shift by one row in y is the lattice vector (δ, L_y, 0) (the image offset δ), a shift in x or z
    one edge: the moved positions are images of the same particles (LAMMPS dumps hold positions up to
    a skin outside the cell between neighbour-list builds; under shear such an image moves with
    v_x − k γ̇ L_y, see :meth:`Particles.shift_velocities`).
    """
    x = np.array(r, dtype=np.float64, copy=True)
    nb = np.floor(x[:, 1] / box[1])
    x[:, 1] -= nb * box[1]
    x[:, 0] -= nb * offset
    x[:, 0] = np.mod(x[:, 0], box[0])
    x[:, 2] = np.mod(x[:, 2], box[2])
    for k in range(3):  # rounding: a coordinate equal to the edge is the origin
        col = x[:, k]
        col[(col >= box[k]) | (col < 0.0)] = 0.0
    return x, nb.astype(np.int64)


def fitted_shear_rate(p: Particles) -> float:
    """Least-squares slope dv_x/dy [1/s] of the lab velocities across the cell (the fitted streaming profile)."""
    y = p.x[:, 1] - p.x[:, 1].mean()
    return float(np.dot(y, p.v[:, 0] - p.v[:, 0].mean()) / np.dot(y, y))


def _chunks(n: int) -> np.ndarray:
    nchunk = int(max(1, min(256, math.ceil(n / 128))))
    return np.linspace(0, n, nchunk + 1).round().astype(np.int64)


def contact_list(p: Particles) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cell-sorted order and the half contact list of a frame (each pair once): (order, nbj, off, pairs).

    Row i (cell-sorted index) of the list is ``nbj[off[i]:off[i + 1]]``. ``pairs`` (M, 2) int64 are the
    particle *indices* (id order) of the pairs in contact, i < j.
    """
    n = p.n
    rmax = float(p.radius.max())
    ncell, use_cells, cell_of, cell_start, order = cell_buffers(p.box, 2.0 * rmax, n)
    cell_sort(p.x, p.box, ncell, cell_of, cell_start, order)
    xs = np.ascontiguousarray(p.x[order])
    rs = np.ascontiguousarray(p.radius[order])
    cap = 16
    while True:
        rows = np.zeros((n, cap), dtype=np.int32)
        count = np.zeros(n, dtype=np.int32)
        if use_cells:
            mx = build_half_list(xs, rs, p.box, ncell, cell_start, 0.0, rows, count, True, p.offset)
        else:
            mx = build_list_brute(xs, rs, p.box, 0.0, rows, count, True, True, p.offset)
        if mx <= cap:
            break
        cap = int(mx) + 4
    off = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(count, out=off[1:])
    valid = np.arange(cap)[None, :] < count[:, None]
    nbj = rows[valid]  # row-major: the CSR entries in row order
    a, b = order[np.repeat(np.arange(n), count)], order[nbj.astype(np.int64)]
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    return order, nbj, off, pairs


def measure(p: Particles, *, k: float, eta_n: float, shear_rate: float, frictional: bool, d: float, rho: float,
            clip_attractive: bool = False, m_eff: float | None = None) -> tuple[dict, np.ndarray]:
    """Instantaneous quantities of one frame (module docstring) and its contact pairs (indices, i < j).

    k [N/m], η_n [kg/s]: the LSD normal law, η_n for a pair of reduced mass ``m_eff`` [kg] and scaled
    to each pair's own as the engine does (:func:`sskt.dem.engine.contact.pair_damping`; None: η_n for
    every pair); γ̇ [1/s]: the streaming profile's rate; d [m], ρ [kg/m^3]
    for the reduced columns. Columns the frame cannot give are left out.
    """
    n = p.n
    order, nbj, off, pairs = contact_list(p)
    xs = np.ascontiguousarray(p.x[order])
    vs = np.ascontiguousarray(p.v[order])
    rs = np.ascontiguousarray(p.radius[order])
    ms = np.ascontiguousarray(p.mass[order])
    chunk_lo = _chunks(n)
    zeros = np.zeros((n, 3))
    kin = qs.kinetic_sums(xs, vs, zeros, 1.0 / ms, ms, 0.0, shear_rate, p.box[1], chunk_lo).sum(axis=0)
    ws = zeros if p.omega is None else np.ascontiguousarray(p.omega[order])
    hist = np.zeros((2, 1))  # no spring history in a frame: the frictionless law
    scale, g = pair_damping(ContactParams(float(k), float(eta_n), bool(clip_attractive), m_eff), ms)
    law = (float(k), float(eta_n) * scale, bool(clip_attractive), 0.0, 0.0, 0.0, g, 1.0 / ms)
    con = specialize.call(qs.contact_sums, True, False, xs, vs, ws, rs, p.box, shear_rate, p.offset, nbj, off,
                          hist, law, chunk_lo).sum(axis=0)
    spin = None
    if p.omega is not None:
        inertia = 0.4 * ms * rs**2
        spin = qs.spin_sums(ws, zeros, 1.0 / inertia, inertia, 0.0, chunk_lo).sum(axis=0)
    stress_known = not frictional
    if p.stress is not None:  # the contact stress from the file's per-atom virial (P_col = −Σ s / V)
        s = -p.stress.sum(axis=0)
        con[2:11] = [s[0], s[3], s[4], s[3], s[1], s[5], s[4], s[5], s[2]]
        stress_known = True
    row = qs.instantaneous(kin, con, spin, n, p.volume, shear_rate, d, rho)
    row["phi"] = p.phi
    row.pop("E_el_t", None)  # tangential springs are not in a frame
    row.pop("sliding_fraction", None)
    if spin is None:
        for c in ("E_rot", "T_r", "omega_z"):
            row.pop(c, None)
    if not stress_known:
        for c in [c for c in row if c.startswith("P_") or c in ("p_col", "p", "tau_xy", "tau_over_p", "p_star",
                                                                  "tau_star")]:
            row.pop(c)
    if p.stress is not None:
        row.pop("P_xy_antisym", None)  # the per-atom virial of LAMMPS is symmetric
    if shear_rate <= 0:
        for c in ("T_star", "p_star", "tau_star"):
            row.pop(c, None)
    return row, pairs
