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
        self.x = np.ascontiguousarray(self.x, dtype=np.float64).reshape(-1, 3)
        n = self.x.shape[0]
        self.v = np.ascontiguousarray(self.v, dtype=np.float64).reshape(n, 3)
        self.radius = np.ascontiguousarray(np.broadcast_to(self.radius, (n,)), dtype=np.float64)
        self.mass = np.ascontiguousarray(np.broadcast_to(self.mass, (n,)), dtype=np.float64)
        self.box = np.ascontiguousarray(np.broadcast_to(self.box, (3,)), dtype=np.float64)
        if self.ids is None:
            self.ids = np.arange(n, dtype=np.int64)
        self.ids = np.ascontiguousarray(self.ids, dtype=np.int64)
        if self.n_touching is None:
            self.n_touching = np.zeros(n, dtype=np.int32)
        self.contacts_ij = np.ascontiguousarray(self.contacts_ij, dtype=np.int64).reshape(-1, 2)
        hist = np.ascontiguousarray(self.contacts_hist, dtype=np.float64)
        m = self.contacts_ij.shape[0]
        self.contacts_hist = hist.reshape(m, -1) if hist.size else np.zeros((m, HIST_FIELDS))
        if np.any(self.radius <= 0) or np.any(self.mass <= 0) or np.any(self.box <= 0):
            raise ValueError("State: radius, mass and box must be > 0")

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
