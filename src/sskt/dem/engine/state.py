"""The simulation state: a plain dataclass of float64 NumPy arrays (SI units), plus contact history.

Per-particle arrays (``radius``, ``mass``) rather than scalars, so polydispersity can come later.
The contact history is a pair list independent of any neighbour list: ``contacts_ij[m] = (i, j)``
(i < j, indices into the particle arrays) and ``contacts_hist[m, :]`` the fields named in
:data:`HIST_NAMES` order (``start_step``: fractional step at which the overlap
began; ``nonbinary``: 1.0 once either partner touched a third particle). A frictional model adds
columns (tangential spring displacement); they are carried through rebuilds and checkpoints alike.

``v_half`` and ``force`` are the integrator's carried variables (v(t − Δt/2), F(t)); a state that
has them resumes bit-identically. ``n_touching[i]`` is the number of contacts of i at the last step
(needed for the binary flag at the next step).
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .partition import HIST_FIELDS

HIST_NAMES = ("start_step", "nonbinary")


@dataclass
class State:
    """Particles in a periodic box.

    Attributes
    ----------
    x : (N, 3) float [m]
        Positions in [0, L).
    v : (N, 3) float [m/s]
        Velocities at time t.
    radius, mass : (N,) float [m], [kg]
    box : (3,) float [m]
        Box edges.
    t : float [s]
    step : int
    ids : (N,) int64
        Particle identities (the engine reorders particles for locality).
    contacts_ij : (M, 2) int64, contacts_hist : (M, HIST_FIELDS) float
        Live contacts and their history (see module docstring).
    n_touching : (N,) int32
        Contacts per particle at the last step.
    v_half, force : (N, 3) float or None
        Integrator variables v(t − Δt/2) [m/s] and F(t) [N]; None for a fresh state.
    omega, omega_half, torque : (N, 3) float or None
        Angular velocity ω(t) [rad/s], ω(t − Δt/2) and torque T(t) [N m] (frictional runs only).
    """

    x: np.ndarray
    v: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    box: np.ndarray
    t: float = 0.0
    step: int = 0
    ids: np.ndarray | None = None
    contacts_ij: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    contacts_hist: np.ndarray = field(default_factory=lambda: np.zeros((0, HIST_FIELDS)))
    n_touching: np.ndarray | None = None
    v_half: np.ndarray | None = None
    force: np.ndarray | None = None
    omega: np.ndarray | None = None
    omega_half: np.ndarray | None = None
    torque: np.ndarray | None = None

    def __post_init__(self) -> None:
        # every field as the engine takes it (float64 or integer, C order, one row per particle); a field
        # that cannot be is refused by name (a ParameterError, a ValueError) before any kernel sees it
        self.x = _floats("x", self.x, unit="m")
        if self.x.ndim != 2 or self.x.shape[1] != 3:
            raise _error(f"State: x has shape {self.x.shape}, not (N, 3) (one row of x, y, z [m] per particle)")
        n = self.x.shape[0]
        self.v = _rows("v", self.v, n, "m/s")
        self.radius = _per_particle("radius", self.radius, n, "m")
        self.mass = _per_particle("mass", self.mass, n, "kg")
        self.box = _floats("box", self.box, unit="m")
        if self.box.shape not in ((), (3,)):
            raise _error(f"State: box has shape {self.box.shape}, not (3,) (the edges L_x, L_y, L_z [m]) or one number")
        self.box = np.ascontiguousarray(np.broadcast_to(self.box, (3,)))
        for name, arr, unit in (("radius", self.radius, "m"), ("mass", self.mass, "kg"), ("box", self.box, "m")):
            bad = arr <= 0.0
            if bad.any():
                i = int(np.argmax(bad))
                where = f"entry {i}" if name == "box" else f"particle {i}"
                raise _error(f"State: {name} of {where} is {float(arr[i]):g} {unit}: every {name} must be > 0 {unit}")
        self.t = _number("t", self.t)
        self.step = _whole("step", self.step)
        self.ids = np.arange(n, dtype=np.int64) if self.ids is None else _integers("ids", self.ids, np.int64)
        self.n_touching = (np.zeros(n, dtype=np.int32) if self.n_touching is None
                           else _integers("n_touching", self.n_touching, np.int32))
        ij = _integers("contacts_ij", self.contacts_ij, np.int64)
        if ij.size == 0:
            ij = ij.reshape(0, 2)
        if ij.ndim != 2 or ij.shape[1] != 2:
            raise _error(f"State: contacts_ij has shape {ij.shape}, not (M, 2) (one row (i, j) per contact)")
        self.contacts_ij = ij
        m = ij.shape[0]
        hist = _floats("contacts_hist", self.contacts_hist)
        if hist.size == 0:  # contacts given without a history start with a zero one
            hist = np.zeros((m, HIST_FIELDS)) if hist.ndim != 2 or hist.shape[0] != m else hist
        elif hist.ndim != 2 and m and hist.size % m == 0:
            hist = hist.reshape(m, -1)
        if hist.ndim != 2 or hist.shape[0] != m:
            raise _error(f"State: contacts_hist has shape {hist.shape}, not ({m}, >= {HIST_FIELDS}) "
                         "(one row per contact of contacts_ij)")
        self.contacts_hist = hist
        for name, unit in (("v_half", "m/s"), ("force", "N"), ("omega", "rad/s"), ("omega_half", "rad/s"),
                           ("torque", "N m")):
            if getattr(self, name) is not None:
                setattr(self, name, _rows(name, getattr(self, name), n, unit))

    @property
    def n(self) -> int:
        """Number of particles N."""
        return self.x.shape[0]

    @property
    def volume(self) -> float:
        """Box volume V [m^3]."""
        return float(np.prod(self.box))

    @property
    def phi(self) -> float:
        """Solid volume fraction Σ (4/3)π r³ / V [-]."""
        return float(np.sum(4.0 / 3.0 * np.pi * self.radius**3) / self.volume)

    def sorted_by_id(self) -> "State":
        """A copy with particles in id order (contact indices remapped)."""
        order = np.argsort(self.ids, kind="stable")
        inv = np.empty_like(order)
        inv[order] = np.arange(order.size)
        ij = inv[self.contacts_ij] if self.contacts_ij.size else self.contacts_ij.copy()
        if ij.size:
            ij = np.sort(ij, axis=1)
        return State(
            x=self.x[order], v=self.v[order], radius=self.radius[order], mass=self.mass[order], box=self.box.copy(),
            t=self.t, step=self.step, ids=self.ids[order], contacts_ij=ij, contacts_hist=self.contacts_hist.copy(),
            n_touching=self.n_touching[order],
            v_half=None if self.v_half is None else self.v_half[order],
            force=None if self.force is None else self.force[order],
            omega=None if self.omega is None else self.omega[order],
            omega_half=None if self.omega_half is None else self.omega_half[order],
            torque=None if self.torque is None else self.torque[order],
        )

    # ------------------------------------------------------------------ I/O
    def arrays(self) -> dict[str, np.ndarray]:
        """Every field as a NumPy array (exact bits; the optional ones only when set)."""
        arrays = {
            "x": self.x, "v": self.v, "radius": self.radius, "mass": self.mass, "box": self.box,
            "t": np.float64(self.t), "step": np.int64(self.step), "ids": self.ids,
            "contacts_ij": self.contacts_ij, "contacts_hist": self.contacts_hist, "n_touching": self.n_touching,
        }
        for name in ("v_half", "force", "omega", "omega_half", "torque"):
            if getattr(self, name) is not None:
                arrays[name] = getattr(self, name)
        return arrays

    @classmethod
    def from_arrays(cls, z) -> "State":
        """The state of :meth:`arrays` (a dict or an open ``.npz``)."""
        return cls(
            x=z["x"], v=z["v"], radius=z["radius"], mass=z["mass"], box=z["box"], t=float(z["t"]),
            step=int(z["step"]), ids=z["ids"], contacts_ij=z["contacts_ij"], contacts_hist=z["contacts_hist"],
            n_touching=z["n_touching"],
            **{name: z[name] for name in ("v_half", "force", "omega", "omega_half", "torque") if name in z},
        )

    def save(self, path: str | Path) -> None:
        """Write the state (all fields, exact bits) to an ``.npz`` file, atomically (:mod:`sskt._atomic`)."""
        from ..._atomic import write_atomic

        arrays = self.arrays()
        write_atomic(Path(path), writer=lambda fh: np.savez(fh, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> "State":
        """Read a state written by :meth:`save`, or the state in a run's ``checkpoint.npz``; a file that is
        not one is a ParameterError naming it."""
        from ..._validate import ParameterError

        try:
            return cls._load(path)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            what = f"array {exc} is missing" if isinstance(exc, KeyError) else (str(exc) or type(exc).__name__)
            raise ParameterError(f"state file {path}: not a readable sskt state ({what})") from None

    @classmethod
    def _load(cls, path: str | Path) -> "State":
        with np.load(Path(path)) as z:
            if "x" not in z and "state.x" in z:
                return cls.from_arrays({k[6:]: z[k] for k in z.files if k.startswith("state.")})
            return cls.from_arrays(z)


def _error(msg: str):
    from ..._validate import ParameterError

    return ParameterError(msg)


def _floats(name: str, value, unit: str = "") -> np.ndarray:
    """``value`` as a C-ordered float64 array (a copy only where its dtype or order differs); booleans,
    complex numbers, strings and None are refused by name."""
    if value is None:
        raise _error(f"State: {name} is required ({name} [{unit}])" if unit else f"State: {name} is required")
    raw = value if isinstance(value, np.ndarray) else np.asarray(value)
    if raw.dtype.kind not in "fiu":
        if raw.dtype.kind == "O":
            try:
                raw = raw.astype(np.float64)
            except (TypeError, ValueError):
                raw = None
        if raw is None or raw.dtype.kind not in "fiu":
            kind = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "strings"}.get(
                getattr(raw, "dtype", np.dtype("O")).kind, "not numbers")
            raise _error(f"State: {name} must be real numbers{f' [{unit}]' if unit else ''}, got {kind} "
                         f"({type(value).__name__})")
    return np.asarray(raw, dtype=np.float64, order="C")  # (ascontiguousarray would make a 0-d array 1-d)


def _rows(name: str, value, n: int, unit: str) -> np.ndarray:
    """An (n, 3) float64 array of ``value``, or a ParameterError naming ``name`` and the shape it has."""
    arr = _floats(name, value, unit)
    if arr.shape != (n, 3):
        raise _error(f"State: {name} has shape {arr.shape}, not ({n}, 3) (one row [{unit}] per particle of x)")
    return arr


def _per_particle(name: str, value, n: int, unit: str) -> np.ndarray:
    """An (n,) float64 array of ``value`` (one number for every particle, or one each)."""
    arr = _floats(name, value, unit)
    if arr.shape not in ((), (n,), (1,)):
        raise _error(f"State: {name} has shape {arr.shape}, not ({n},) (one entry [{unit}] per particle of x) "
                     "or one number")
    return np.ascontiguousarray(np.broadcast_to(arr, (n,)))


def _integers(name: str, value, dtype) -> np.ndarray:
    """``value`` as a C-ordered integer array; fractional numbers are refused (not truncated)."""
    arr = _floats(name, value) if not (isinstance(value, np.ndarray) and value.dtype.kind in "iu") else value
    if arr.dtype.kind == "f":
        bad = ~(np.isfinite(arr) & (arr == np.round(arr)))
        if bad.any():
            raise _error(f"State: {name} must be whole numbers, got {float(arr.flat[int(np.argmax(bad))])!r}")
    return np.ascontiguousarray(arr, dtype=dtype)


def _number(name: str, value) -> float:
    from ..._validate import is_number

    if not is_number(value):
        raise _error(f"State: {name} = {value!r} must be a number [s]")
    return float(value)


def _whole(name: str, value) -> int:
    from ..._validate import is_number

    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if not is_number(value) or (isinstance(value, (float, np.floating))
                                and not (math.isfinite(value) and float(value).is_integer())):
        raise _error(f"State: {name} = {value!r} must be a whole number of steps >= 0")
    return int(value)
