"""Trajectory files of a run: LAMMPS dump text and extended XYZ, written so that OVITO shows them right.

Every frame holds the particles in id order with ``id type radius mass x y z vx vy vz`` (SI,
17 significant digits: the file reads back as the same doubles) and the frame's time.

* A sheared run's box is the Lees–Edwards sliding brick with image offset δ (conventions §4): the
  periodic lattice with vectors a = (L_x, 0, 0), b = (δ, L_y, 0), c = (0, 0, L_z). It is written as
  that triclinic cell — LAMMPS ``ITEM: BOX BOUNDS xy xz yz pp pp pp`` with xy = δ, extended XYZ
  ``Lattice="L_x 0 0 δ L_y 0 0 0 L_z"`` — and the positions are wrapped into it, so OVITO draws the
  sheared cell and its periodic images where they are. The velocities are the lab-frame ones; the
  peculiar velocities c = v − γ̇ (y − L_y/2) x̂ follow as their own columns (``vx_pec vy_pec vz_pec``,
  XYZ ``peculiar_velo``).
* A frictional run adds the angular velocities (``omegax omegay omegaz``, OVITO's Angular Velocity;
  XYZ ``omega``).

:func:`sskt.analyze.analyze` reads these files (and LAMMPS' own dumps) back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["frame_lines", "trajectory_name", "whole_frames", "write_frame", "write_lammps_dump", "write_xyz"]


def trajectory_name(fmt: str) -> str:
    """File name of a run's trajectory in format ``fmt`` ("lammps" or "xyz")."""
    return "trajectory.dump" if fmt == "lammps" else "trajectory.xyz"


def frame_lines(fmt: str, n: int) -> int:
    """Lines of one frame of ``n`` particles in ``fmt``: the header (LAMMPS dump: TIME, TIMESTEP, NUMBER OF
    ATOMS, BOX BOUNDS and ATOMS items, 11 lines; XYZ: count and comment, 2 lines) and one line per particle."""
    return (11 if fmt == "lammps" else 2) + int(n)


def whole_frames(data: bytes, fmt: str, n: int) -> bytes:
    """The longest start of a trajectory's ``data`` that ends at the end of a frame (a file cut within a
    frame loses that frame's part)."""
    per = frame_lines(fmt, n)
    ends = np.flatnonzero(np.frombuffer(data, dtype=np.uint8) == ord("\n"))
    k = ends.size // per
    return data[:int(ends[k * per - 1]) + 1] if k else b""


def _columns(state, shear_rate: float, offset: float):
    """(names, xyz property spec, data columns, fmt) of one frame, particles in id order."""
    s = state.sorted_by_id()
    box = np.asarray(s.box, dtype=np.float64)
    x = np.array(s.x, dtype=np.float64, copy=True)
    if offset:
        # wrap into the tilted cell: x − L_x floor((x − δ y/L_y)/L_x) is an image along a = (L_x, 0, 0)
        x[:, 0] -= box[0] * np.floor((x[:, 0] - offset * x[:, 1] / box[1]) / box[0])
    names = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz"]
    spec = "species:S:1:id:I:1:radius:R:1:mass:R:1:pos:R:3:velo:R:3"
    cols = [s.ids + 1, s.radius, s.mass, x, s.v]
    if shear_rate:
        c = np.array(s.v, dtype=np.float64, copy=True)
        c[:, 0] -= shear_rate * (s.x[:, 1] - 0.5 * box[1])
        names += ["vx_pec", "vy_pec", "vz_pec"]
        spec += ":peculiar_velo:R:3"
        cols.append(c)
    if getattr(s, "omega", None) is not None:
        names += ["omegax", "omegay", "omegaz"]
        spec += ":omega:R:3"
        cols.append(s.omega)
    data = np.column_stack([np.asarray(a, dtype=np.float64).reshape(s.n, -1) for a in cols])
    return s, names, spec, data


def write_lammps_dump(fh, step: int, state, *, shear_rate: float = 0.0, offset: float = 0.0) -> None:
    """Append one frame in LAMMPS dump text (module docstring); ``offset`` δ [m] is the box tilt xy.

    ``shear_rate`` γ̇ [1/s] > 0 marks a sheared run (triclinic box, peculiar-velocity columns).
    """
    s, names, _, data = _columns(state, shear_rate, offset)
    lx, ly, lz = (float(v) for v in s.box)
    fh.write(f"ITEM: TIME\n{float(s.t)!r}\nITEM: TIMESTEP\n{int(step)}\nITEM: NUMBER OF ATOMS\n{s.n}\n")
    if shear_rate:
        d = float(offset)
        fh.write(f"ITEM: BOX BOUNDS xy xz yz pp pp pp\n{min(0.0, d)!r} {lx + max(0.0, d)!r} {d!r}\n"
                 f"0.0 {ly!r} 0.0\n0.0 {lz!r} 0.0\n")
    else:
        fh.write(f"ITEM: BOX BOUNDS pp pp pp\n0.0 {lx!r}\n0.0 {ly!r}\n0.0 {lz!r}\n")
    fh.write("ITEM: ATOMS " + " ".join(names) + "\n")
    body = np.column_stack([data[:, :1], np.ones(s.n), data[:, 1:]])
    np.savetxt(fh, body, fmt=["%d", "%d"] + ["%.17g"] * (body.shape[1] - 2))


def write_xyz(fh, step: int, state, *, shear_rate: float = 0.0, offset: float = 0.0) -> None:
    """Append one frame in extended XYZ (module docstring); the Lattice's second vector carries δ [m]."""
    s, _, spec, data = _columns(state, shear_rate, offset)
    lx, ly, lz = (float(v) for v in s.box)
    d = float(offset) if shear_rate else 0.0
    fh.write(f"{s.n}\nLattice=\"{lx!r} 0.0 0.0 {d!r} {ly!r} 0.0 0.0 0.0 {lz!r}\" pbc=\"T T T\" "
             f"Properties={spec} Time={float(s.t)!r} Step={int(step)}\n")
    np.savetxt(fh, data, fmt=" ".join(["X %d"] + ["%.17g"] * (data.shape[1] - 1)))


def write_frame(fh, fmt: str, step: int, state, *, shear_rate: float = 0.0, offset: float = 0.0) -> None:
    """Append one frame in ``fmt`` ("lammps" or "xyz") and flush."""
    (write_lammps_dump if fmt == "lammps" else write_xyz)(fh, step, state, shear_rate=shear_rate, offset=offset)
    fh.flush()

