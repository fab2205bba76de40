"""Streaming readers of particle trajectories: LAMMPS/LIGGGHTS text dumps and extended XYZ.

Both readers yield one :class:`Frame` at a time and keep nothing of the frames before it, so a
10⁶-particle, 100-frame file needs the memory of one frame (its columns as float64 plus the
parser's buffer). The numbers are parsed by :func:`numpy.loadtxt` (C, correctly rounded).

Formats
-------
* **LAMMPS dump text** (``dump custom``; LIGGGHTS writes the same): ``ITEM: TIMESTEP``, optional
  ``ITEM: TIME`` (``dump_modify time yes``) and ``ITEM: UNITS``, ``ITEM: NUMBER OF ATOMS``,
  ``ITEM: BOX BOUNDS [xy xz yz] pp pp pp`` (orthogonal or triclinic: the three lines are
  ``lo_bound hi_bound [tilt]``, converted back to lo/hi as LAMMPS documents for ``dump``),
  ``ITEM: ATOMS <names>``. Positions as ``x y z``, ``xu yu zu`` or scaled ``xs ys zs`` / ``xsu ysu zsu``.
* **Extended XYZ** (OVITO, ASE): line 1 the atom count, line 2 ``key=value`` pairs with
  ``Lattice="ax ay az bx by bz cx cy cz"`` (cell vectors a, b, c), optional ``Origin="x y z"``,
  ``Properties=name:type:count:...`` (``pos``, ``velo``, ``omega`` become ``x y z``, ``vx vy vz``,
  ``omegax omegay omegaz``; other vectors ``name[1]``, ``name[2]``, ...; ``id``, ``radius``, ``diameter`` and
  ``mass`` in any case, as OVITO's ``Radius``), ``Time=`` and ``Step=``.

Every box must be periodic and in LAMMPS' restricted triclinic form: a = (L_x, 0, 0),
b = (xy, L_y, 0), c = (xz, yz, L_z). A bad file raises :class:`TrajectoryError` naming the file,
the frame (counted from 0) and what is wrong. A file that ends inside a frame (a run killed while
writing it, a copy cut short) raises :class:`IncompleteFrame`, a TrajectoryError, or, where the reader is
given ``on_incomplete``, ends after the complete frames before it. A step (``ITEM: TIMESTEP``,
``Step=``) must be an integer >= 0, as LAMMPS' steps are.
"""

from __future__ import annotations

import gzip
import itertools
import os
import re
import shlex
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from .._validate import ParameterError

__all__ = ["Frame", "IncompleteFrame", "TrajectoryError", "detect_format", "read_frames", "read_lammps_dump",
           "read_xyz"]

#: Extended-XYZ scalar properties read whatever their case (``Radius``, ``Mass`` as well as ``radius``, ``mass``).
XYZ_SCALARS = ("id", "radius", "diameter", "mass")
#: Extended-XYZ vector properties and the column names they become.
XYZ_VECTORS = {"pos": ("x", "y", "z"), "velo": ("vx", "vy", "vz"), "vel": ("vx", "vy", "vz"),
               "velocities": ("vx", "vy", "vz"), "omega": ("omegax", "omegay", "omegaz"),
               "angular_velocity": ("omegax", "omegay", "omegaz")}


class TrajectoryError(ParameterError):
    """A trajectory file cannot be read as it stands; the message names the file, frame and problem."""


class IncompleteFrame(TrajectoryError):
    """The file ends inside a frame: the frame's header or atom lines are cut short (its last frame)."""


@dataclass
class Frame:
    """One frame of a trajectory, in the file's own units.

    Attributes
    ----------
    index : int
        Frame number in the file, from 0.
    step : int or None
        Time step (``ITEM: TIMESTEP`` or ``Step=``).
    time : float or None
        Simulated time (``ITEM: TIME`` or ``Time=``), None when the file does not say.
    n : int
        Number of particles.
    lo : (3,) float
        Lower corner of the cell (x_lo, y_lo, z_lo).
    lengths : (3,) float
        Edge lengths L_x, L_y, L_z.
    tilt : (3,) float
        Tilt factors xy, xz, yz (zero for an orthogonal box).
    columns : dict of name -> (n,) float64
        Per-particle columns by name (``id``, ``x``, ``vx``, ``radius``, ...).
    path : str
        The file it came from.
    units : str or None
        ``ITEM: UNITS`` of a LAMMPS dump (first frame), if written.
    note : str
        What a message about the frame's time should add (a key of its header not read as its step).
    """

    index: int
    step: int | None
    time: float | None
    n: int
    lo: np.ndarray
    lengths: np.ndarray
    tilt: np.ndarray
    columns: dict = field(default_factory=dict)
    path: str = ""
    units: str | None = None
    note: str = ""

    def where(self) -> str:
        """'FILE, frame K (step S)' for messages."""
        s = f" (step {self.step})" if self.step is not None else ""
        return f"{self.path}, frame {self.index}{s}"

    def column(self, name: str) -> np.ndarray:
        """A column by name, or a :class:`TrajectoryError` naming what the frame has."""
        if name not in self.columns:
            raise TrajectoryError(f"{self.where()}: no column {name!r} (columns: {' '.join(self.columns)})")
        return self.columns[name]


def _open(path: Path):
    return gzip.open(path, "rb") if path.suffix == ".gz" else open(path, "rb", buffering=1 << 20)


class _Lines:
    """A file read line by line that counts its lines (for messages) and tells how far into the file it is."""

    def __init__(self, fh):
        self.fh, self.no = fh, 0
        self._raw = getattr(fh, "fileobj", None)  # a GzipFile's compressed stream
        self.last = b"\n"  # the last line read

    def readline(self) -> bytes:
        line = self.fh.readline()
        if not self.no and line.startswith(BOM):  # a UTF-8 byte-order mark before the first line
            line = line[len(BOM):]
        self.no += bool(line)
        if line:
            self.last = line
        return line

    def take(self, n: int) -> list[bytes]:
        lines = list(itertools.islice(self.fh, n))
        self.no += len(lines)
        if lines:
            self.last = lines[-1]
        return lines

    def cut(self) -> bool:
        """Whether the file ends in the middle of the last line read (no line end, nothing after it)."""
        return not self.last.endswith(b"\n") and not self.fh.readline()

    def tell(self) -> int:
        """Bytes of the file (compressed bytes for a .gz) read so far."""
        return self._raw.tell() if self._raw is not None else self.fh.tell()


#: the UTF-8 byte-order mark that some editors write before a text file's first line
BOM = b"\xef\xbb\xbf"
#: an extended XYZ frame's first line, its atom count (a sign is refused by the reader with a message)
_XYZ_COUNT = re.compile(rb"\s*[-+]?\d+\s*")
#: what reading a ``.gz`` that is not (or no longer) gzip data raises
_GZIP_ERRORS = (gzip.BadGzipFile, EOFError, zlib.error)


def detect_format(path: str | Path) -> str:
    """``"lammps"`` or ``"xyz"`` from the first line of the file."""
    path = Path(path)
    try:
        with _open(path) as fh:
            first = b""
            for k, line in enumerate(fh):  # the first line that is not blank
                first = (line[len(BOM):] if k == 0 and line.startswith(BOM) else line).strip()
                if first:
                    break
    except _GZIP_ERRORS as exc:
        raise TrajectoryError(f"{path}: not a readable gzip file ({exc})") from None
    if first.startswith(b"ITEM:"):
        return "lammps"
    if _XYZ_COUNT.fullmatch(first):
        return "xyz"
    raise TrajectoryError(f"{path}: neither a LAMMPS text dump (first line 'ITEM: TIMESTEP') nor an extended XYZ "
                          f"file (first line the atom count); first line is {first[:60].decode(errors='replace')!r}")


def read_frames(path: str | Path, fmt: str | None = None, progress=None, on_incomplete=None) -> Iterator[Frame]:
    """Frames of ``path`` one at a time (``fmt``: "lammps", "xyz" or None to detect).

    ``progress``, if given, is called with the number of bytes read so far after each frame.
    ``on_incomplete``, if given, is called with the :class:`IncompleteFrame` of a last frame that the file
    ends inside, and the frames end with the complete ones before it; without it that frame raises the error.
    An incomplete frame followed by another (atom lines fewer than announced) is an error either way.
    """
    if not isinstance(path, (str, os.PathLike)) or (isinstance(path, str) and not path.strip()):
        raise ParameterError(f"path = {path!r} must be the path of a LAMMPS text dump or an extended XYZ file")
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"trajectory {path} is a folder, not a trajectory file")
    if not path.is_file():
        raise FileNotFoundError(f"trajectory {path} does not exist")
    fmt = detect_format(path) if fmt is None else fmt
    if fmt == "lammps":
        return read_lammps_dump(path, progress, on_incomplete)
    if fmt == "xyz":
        return read_xyz(path, progress, on_incomplete)
    raise ParameterError(f"format = {fmt!r} is unknown: use 'lammps' or 'xyz'")


def _atoms(fh: _Lines, n: int, ncols: int, usecols, where: str) -> np.ndarray:
    """n atom lines of ncols numbers (usecols of them) as a float64 (n, len(usecols)) array."""
    lines = fh.take(n)
    first = fh.no - len(lines) + 1  # line number of the first atom line
    if not lines:  # the file ends after the header (numpy would warn of an empty input)
        raise IncompleteFrame(f"{where}: truncated frame, 0 of {n} atom lines before the end of the file")
    try:
        a = np.loadtxt(lines, dtype=np.float64, usecols=usecols, ndmin=2, comments=None)
    except ValueError:
        cols = range(ncols) if usecols is None else usecols
        for k, line in enumerate(lines):
            words = line.split()
            if line.startswith(b"ITEM:") or (len(words) == 1 and words[0].isdigit() and ncols > 1):
                raise TrajectoryError(f"{where}: fewer atom lines than the {n} the header announces: the next "
                                      f"frame's header comes after {k}") from None
            at = f"{where}: line {first + k} (atom line {k + 1} of {n})"
            if len(words) < ncols or (usecols is None and len(words) != ncols):
                sep = next((c for c in (",", ";") if c.encode() in line), None)
                why = (f"fields are separated by spaces, this line by {sep!r}" if sep is not None and len(words) < ncols
                       else "a truncated or corrupt line")
                raise TrajectoryError(f"{at} has {len(words)} fields, the header names {ncols} ({why})") from None
            bad = next((words[c] for c in cols if not _is_number(words[c].decode(errors="replace"))), None)
            if bad is not None:
                raise TrajectoryError(f"{at}: field {bad.decode(errors='replace')[:40]!r} is not a number") from None
        raise TrajectoryError(f"{where}: lines {first}-{first + len(lines) - 1}: the atom lines cannot be read as "
                              f"{ncols} numbers each") from None
    if a.shape[0] < n:
        raise IncompleteFrame(f"{where}: truncated frame, {a.shape[0]} of {n} atom lines before the end of the file")
    if n and not lines[-1].endswith(b"\n"):
        raise IncompleteFrame(f"{where}: truncated frame, the last atom line has no line end (the file was cut)")
    return a


def _header_line(fh, where: str, what: str) -> str:
    line = fh.readline()
    if not line:
        raise IncompleteFrame(f"{where}: truncated frame, the file ends before {what}")
    return line.decode(errors="replace").strip()


def _frames(path: Path, progress, parse, starts_frame, on_incomplete=None) -> Iterator[Frame]:
    """Frames of ``path``: ``parse(fh, first_line, index, path)`` reads one frame after its first line;
    ``starts_frame(line)`` tells whether a line can be a frame's first (else it follows a frame's atoms).

    A frame the file ends inside (:class:`IncompleteFrame`; any error of a frame whose last line read is cut
    off by the end of the file) goes to ``on_incomplete`` and ends the frames, or is raised without it."""
    index = 0
    frame = None
    with _open(path) as raw:
        fh = _Lines(raw)
        while True:
            try:
                line = fh.readline()
                if not line:
                    return
                if not line.strip():
                    continue
                if frame is not None and not starts_frame(line):
                    raise TrajectoryError(f"{frame.where()}: more atom lines than the {frame.n} announced (line "
                                          f"{fh.no}: {line.decode(errors='replace').strip()[:60]!r})")
                try:
                    frame = parse(fh, line, index, path)
                except IncompleteFrame:
                    raise
                except TrajectoryError as exc:
                    if not fh.cut():
                        raise
                    raise IncompleteFrame(f"{exc} (the file ends inside this line)") from None
            except (IncompleteFrame, EOFError) as exc:  # EOFError: a .gz cut short
                err = exc if isinstance(exc, IncompleteFrame) else IncompleteFrame(
                    f"{path}, frame {index}: truncated frame, the gzip data ends before the frame does ({exc})")
                if on_incomplete is None:
                    raise err from None
                on_incomplete(err)
                return
            except _GZIP_ERRORS as exc:  # a .gz corrupt after its start
                raise TrajectoryError(f"{path}, frame {index}: the gzip data cannot be read on ({exc})") from None
            yield frame
            if progress is not None:
                progress(fh.tell())
            index += 1


def read_lammps_dump(path: str | Path, progress=None, on_incomplete=None) -> Iterator[Frame]:
    """Frames of a LAMMPS text dump (module docstring)."""
    units: list[str | None] = [None]  # ITEM: UNITS comes with the first frame only

    def parse(fh, line, index, path) -> Frame:
        where = f"{path}, frame {index}"
        step = time = n = lo = hi = tilt = None
        while True:
            item = line.decode(errors="replace").strip()
            if not item.startswith("ITEM:"):
                raise TrajectoryError(f"{where}: expected an 'ITEM:' line, got {item[:60]!r}")
            key = item[5:].strip()
            if key.startswith("TIMESTEP"):
                step = _step(_int(_header_line(fh, where, "the time step"), where, "ITEM: TIMESTEP"), where,
                             "ITEM: TIMESTEP")
                where = f"{path}, frame {index} (step {step})"
            elif key.startswith("TIME"):
                time = _float(_header_line(fh, where, "the time"), where, "ITEM: TIME")
                _finite_time(time, where, "ITEM: TIME")
            elif key.startswith("UNITS"):
                units[0] = _header_line(fh, where, "the units")
            elif key.startswith("NUMBER OF ATOMS"):
                n = _int(_header_line(fh, where, "the number of atoms"), where, "ITEM: NUMBER OF ATOMS")
            elif key.startswith("BOX BOUNDS"):
                lo, hi, tilt = _lammps_box(fh, key, where)
            elif key.startswith("ATOMS"):
                names = key[5:].split()
                break
            else:  # an ITEM this reader does not use: skip its one value line
                _header_line(fh, where, f"the value of ITEM: {key}")
            line = fh.readline()
            if not line:
                raise IncompleteFrame(f"{where}: truncated frame, the file ends inside the header")
        if n is None:
            raise TrajectoryError(f"{where}: no 'ITEM: NUMBER OF ATOMS' before 'ITEM: ATOMS'")
        _count(n, where, "ITEM: NUMBER OF ATOMS")
        if lo is None:
            raise TrajectoryError(f"{where}: no 'ITEM: BOX BOUNDS' before 'ITEM: ATOMS'")
        if not names:
            raise TrajectoryError(f"{where}: 'ITEM: ATOMS' names no columns")
        _unique(names, where, "'ITEM: ATOMS'")
        data = _atoms(fh, n, len(names), None, where)
        if data.shape[1] != len(names):
            raise TrajectoryError(f"{where}: atom lines have {data.shape[1]} numbers, the header names "
                                  f"{len(names)} ({' '.join(names)})")
        cols = {name: data[:, k] for k, name in enumerate(names)}
        return Frame(index=index, step=step, time=time, n=n, lo=lo, lengths=hi - lo, tilt=tilt, columns=cols,
                     path=str(path), units=units[0])

    return _frames(Path(path), progress, parse, lambda line: line.startswith(b"ITEM:"), on_incomplete)


def _count(n: int, where: str, what: str) -> None:
    if n < 0:
        raise TrajectoryError(f"{where}: {what} is {n}: an atom count cannot be negative")
    if n == 0:
        raise TrajectoryError(f"{where}: the frame has no atoms ({what} is 0)")


def _unique(names: list[str], where: str, what: str) -> None:
    """Refuse a column named twice: which of the two is meant cannot be told."""
    dup = next((c for k, c in enumerate(names) if c in names[:k]), None)
    if dup is not None:
        raise TrajectoryError(f"{where}: {what} names the column {dup!r} twice ({' '.join(names)})")


def _step(step: int, where: str, what: str) -> int:
    """Refuse a negative time step: LAMMPS counts steps from 0 up (``reset_timestep`` takes N >= 0)."""
    if step < 0:
        raise TrajectoryError(f"{where}: {what} is {step}: a time step must be an integer >= 0 (LAMMPS counts steps "
                              "from 0)")
    return step


def _int(text: str, where: str, what: str) -> int:
    try:
        return int(text.split()[0])
    except (ValueError, IndexError):
        raise TrajectoryError(f"{where}: {what} is not an integer: {text[:60]!r}") from None


def _float(text: str, where: str, what: str) -> float:
    try:
        return float(text.split()[0])
    except (ValueError, IndexError):
        raise TrajectoryError(f"{where}: {what} is not a number: {text[:60]!r}") from None


def _finite_time(time: float, where: str, what: str) -> None:
    if not np.isfinite(time):
        raise TrajectoryError(f"{where}: {what} is {time!r}: a frame's time must be a finite number")


def _lammps_box(fh, key: str, where: str):
    words = key.split()[2:]  # after 'BOX BOUNDS'
    if "abc" in words or "origin" in words:
        raise TrajectoryError(f"{where}: a general triclinic box ('BOX BOUNDS {' '.join(words)}') is not supported: "
                              "dump the restricted triclinic box (dump_modify ... triclinic/general no, the default)")
    triclinic = words[:3] == ["xy", "xz", "yz"]
    flags = words[3:] if triclinic else words
    if flags and flags != ["pp", "pp", "pp"]:
        raise TrajectoryError(f"{where}: the box must be periodic in x, y and z ('pp pp pp'), the dump says "
                              f"{' '.join(flags)!r}")
    rows = []
    for axis in "xyz":
        parts = _header_line(fh, where, f"the {axis} box bounds").split()
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise TrajectoryError(f"{where}: {axis} box bounds are not numbers: {' '.join(parts)!r}") from None
        if len(rows[-1]) != (3 if triclinic else 2):
            raise TrajectoryError(f"{where}: the {axis} box bounds line needs {3 if triclinic else 2} numbers, "
                                  f"has {len(rows[-1])}")
    b = np.array(rows)
    if not np.all(np.isfinite(b)):
        raise TrajectoryError(f"{where}: box bounds must be finite numbers, the dump has {b.tolist()}")
    tilt = b[:, 2].copy() if triclinic else np.zeros(3)
    xy, xz, yz = tilt
    lo = b[:, 0].copy()
    hi = b[:, 1].copy()
    if triclinic:  # bounding box -> box (LAMMPS' dump convention)
        lo[0] -= min(0.0, xy, xz, xy + xz)
        hi[0] -= max(0.0, xy, xz, xy + xz)
        lo[1] -= min(0.0, yz)
        hi[1] -= max(0.0, yz)
    if np.any(hi <= lo):
        raise TrajectoryError(f"{where}: box bounds give non-positive edge lengths {(hi - lo).tolist()}")
    return lo, hi, tilt


def _parse_xyz_comment(text: str, where: str) -> dict:
    try:
        words = shlex.split(text)
    except ValueError as exc:
        raise TrajectoryError(f"{where}: the comment line cannot be parsed as key=value pairs ({exc})") from None
    out = {}
    for w in words:
        if "=" in w:
            k, val = w.split("=", 1)
            out[k.strip().lower()] = val.strip()
    return out


def _xyz_properties(spec: str, where: str) -> tuple[list[str], list[int], int]:
    """Column names and the file columns they come from, for a Properties= value."""
    parts = spec.split(":")
    if len(parts) % 3:
        raise TrajectoryError(f"{where}: Properties={spec!r} is not a list of name:type:count triples")
    names, usecols = [], []
    col = 0
    for k in range(0, len(parts), 3):
        name, typ, count = parts[k], parts[k + 1].upper(), parts[k + 2]
        try:
            count = int(count)
        except ValueError:
            raise TrajectoryError(f"{where}: Properties: the count of {name!r} is not an integer: {count!r}") from None
        if count < 1:
            raise TrajectoryError(f"{where}: Properties: the count of {name!r} must be at least 1, got {count}")
        if typ not in ("S", "R", "I", "L"):
            raise TrajectoryError(f"{where}: Properties: the type of {name!r} is {parts[k + 1]!r}; extended XYZ types "
                                  "are S (string), R (real), I (integer) and L (logical)")
        if typ in ("R", "I") or (typ == "L"):
            if typ == "L":  # logical T/F columns cannot go through the float parser
                col += count
                continue
            key = name.lower()
            if key in XYZ_VECTORS and count == 3:
                sub = list(XYZ_VECTORS[key])
            elif count == 1:
                sub = [key if key in XYZ_SCALARS else name]
            else:
                sub = [f"{name}[{j + 1}]" for j in range(count)]
            names += sub
            usecols += list(range(col, col + count))
        col += count
    return names, usecols, col


def read_xyz(path: str | Path, progress=None, on_incomplete=None) -> Iterator[Frame]:
    """Frames of an extended XYZ file (module docstring)."""

    def parse(fh, line, index, path) -> Frame:
        where = f"{path}, frame {index}"
        n = _int(line.decode(errors="replace").strip(), where, "atom count (line 1 of the frame)")
        _count(n, where, "the atom count (line 1 of the frame)")
        comment = fh.readline()
        if not comment:
            raise IncompleteFrame(f"{where}: truncated frame, the file ends before the comment line")
        info = _parse_xyz_comment(comment.decode(errors="replace"), where)
        step = None
        if "step" in info:
            if not info["step"].lstrip("-").isdigit():
                raise TrajectoryError(f"{where}: Step= must be an integer time step, got {info['step']!r}")
            step = _step(int(info["step"]), where, "Step=")
        if step is not None:
            where = f"{path}, frame {index} (step {step})"
        if "lattice" not in info:
            raise TrajectoryError(f"{where}: no Lattice=\"...\" on the comment line (the periodic cell is needed)")
        try:
            lat = np.array([float(x) for x in info["lattice"].split()]).reshape(3, 3)
        except ValueError:
            raise TrajectoryError(f"{where}: Lattice must hold 9 numbers, got {info['lattice']!r}") from None
        pbc = info.get("pbc", "T T T").upper().split()
        if pbc != ["T", "T", "T"]:
            raise TrajectoryError(f"{where}: the cell must be periodic in x, y and z (pbc=\"T T T\"), got "
                                  f"pbc=\"{info.get('pbc')}\"")
        if abs(lat[0, 1]) + abs(lat[0, 2]) + abs(lat[1, 2]) > 1e-12 * float(np.abs(lat).max()):
            raise TrajectoryError(f"{where}: the cell is not in LAMMPS' restricted triclinic form (a along x, "
                                  f"b in the xy plane): Lattice={info['lattice']!r}")
        if not np.all(np.isfinite(lat)):
            raise TrajectoryError(f"{where}: Lattice must hold 9 finite numbers, got {info['lattice']!r}")
        lengths = np.array([lat[0, 0], lat[1, 1], lat[2, 2]])
        if np.any(lengths <= 0):
            raise TrajectoryError(f"{where}: Lattice gives non-positive edge lengths {lengths.tolist()}")
        tilt = np.array([lat[1, 0], lat[2, 0], lat[2, 1]])
        try:
            lo = np.array([float(x) for x in info["origin"].split()]) if "origin" in info else np.zeros(3)
            time = float(info["time"]) if "time" in info else None
        except ValueError:
            text = comment.decode(errors="replace").strip()[:120]
            raise TrajectoryError(f"{where}: Origin= or Time= is not numeric: {text!r}") from None
        if time is not None:
            _finite_time(time, where, "Time=")
        if lo.shape != (3,) or not np.all(np.isfinite(lo)):
            raise TrajectoryError(f"{where}: Origin must hold 3 finite numbers, got {info['origin']!r}")
        spec = info.get("properties", "species:S:1:pos:R:3")
        names, usecols, ncols = _xyz_properties(spec, where)
        _unique(names, where, f"Properties={spec}")
        data = _atoms(fh, n, ncols, usecols, where)
        cols = {name: data[:, k] for k, name in enumerate(names)}
        odd = [k for k in info if k in ("timestep", "time_step", "frame", "iteration")]
        note = ""
        if odd and step is None and time is None:
            note = f"it has {', '.join(odd)}=: only Step= is read as the time step"
        return Frame(index=index, step=step, time=time, n=n, lo=lo, lengths=lengths, tilt=tilt, columns=cols,
                     path=str(path), note=note)

    return _frames(Path(path), progress, parse, lambda line: _XYZ_COUNT.fullmatch(line) is not None, on_incomplete)


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def read_log_thermo(path: str | Path) -> list[dict[str, np.ndarray]]:
    """The thermo tables of a LAMMPS log, one per ``run``: column name -> values (the log's units).

    A table's header is the line of column names that holds ``Step`` (anywhere: ``thermo_style custom
    cpu step ...`` prints ``CPU Step ...``); its rows are the lines of as many numbers, up to the run's
    ``Loop time`` line. The columns may differ from run to run. Tables without rows are left out.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"log {path} does not exist")
    runs: list[tuple[list[str], list[list[float]]]] = []
    cols: list[str] | None = None
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        for line in fh:
            words = line.split()
            if not words or words[0].startswith(("WARNING", "ERROR")):
                continue
            if "Step" in words and not any(_is_number(w) for w in words):
                cols = words
                runs.append((cols, []))
                continue
            if cols is None:
                continue
            if words[0] == "Loop":
                cols = None
                continue
            if len(words) != len(cols):
                continue
            try:
                runs[-1][1].append([float(w) for w in words])
            except ValueError:
                continue
    tables = [{c: a[:, k] for k, c in enumerate(names)}
              for names, rows in runs if rows for a in [np.array(rows, dtype=float)]]
    if not tables:
        raise TrajectoryError(f"{path}: no thermo table (a line of column names with 'Step' followed by rows of "
                              "numbers) in this LAMMPS log")
    return tables
