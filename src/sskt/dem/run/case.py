"""DEM case files: TOML schema, validation with clear errors, and the resolved case.

A case file has the sections below (SI units; names as in :class:`sskt.Material`)::

    [material]            # d [m], rho [kg/m^3], k [N/m] (or k_star under shear), e [-], mu [-]
    d = 1e-3
    rho = 2500.0
    k = 1e3
    e = 0.9
    mu = 0.0

    [system]
    n_particles = 2000
    phi = 0.3
    seed = 1

    [initial]
    T_k = 1e-2            # [m^2/s^2]

    [run]
    dt_per_contact = 50   # Δt = t_c / dt_per_contact
    duration = 0.5        # [s]  (or strain = ... under shear)
    sample_every = 1e-3   # [s]

    [output]
    folder = "runs/example"
    trajectory_every = 0.0   # [s], 0: no trajectory
    checkpoint_every = 0.0   # [s], 0: only at the end

Optional sections: ``[flow]`` (``kind = "periodic" | "shear"``, ``shear_rate`` [1/s],
``steady_after_strain``), ``[contact]`` (``clip_attractive``, tangential stiffness and damping ratios)
and ``[neighbor]`` (``skin`` in diameters, ``threads``).

:func:`load_case` returns a :class:`Case` with every default filled in; :meth:`Case.to_toml` writes
the resolved case back so that a run records exactly what it simulated.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path
from typing import Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..._validate import ParameterError
from ...theory.material import Material
from ...theory.scales import stiffness_from_reduced

#: Highest solid fraction the initialiser can reach with a disordered packing.
PHI_MAX_INIT = 0.62


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class MaterialSection(_Section):
    d: float = Field(gt=0, description="particle diameter [m]")
    rho: float = Field(gt=0, description="particle density [kg/m^3]")
    k: float | None = Field(default=None, gt=0, description="normal stiffness [N/m]")
    k_star: float | None = Field(default=None, gt=0, description="reduced stiffness k/(rho d^3 shear_rate^2) [-]")
    e: float = Field(gt=0, le=1, description="normal restitution [-]")
    mu: float = Field(default=0.0, ge=0, description="Coulomb friction [-]")

    @model_validator(mode="after")
    def _one_stiffness(self):
        if self.k is None and self.k_star is None:
            raise ValueError("give the stiffness as k [N/m] (or k_star under shear)")
        if self.k is not None and self.k_star is not None:
            raise ValueError("give either k or k_star, not both")
        return self


class SystemSection(_Section):
    n_particles: int = Field(ge=2, le=50_000_000, description="number of particles")
    phi: float = Field(gt=0, le=PHI_MAX_INIT, description="solid volume fraction [-]; the initialiser packs up to 0.62")
    seed: int = Field(default=0, ge=0, description="random seed of the initial state")


class InitialSection(_Section):
    T_k: float = Field(gt=0, description="initial kinetic granular temperature [m^2/s^2]")


class RunSection(_Section):
    dt_per_contact: float = Field(default=50.0, gt=1, description="time steps per contact duration, n = t_c/dt")
    duration: float | None = Field(default=None, gt=0, description="simulated time [s]")
    strain: float | None = Field(default=None, gt=0, description="total shear strain (shear flows) [-]")
    sample_every: float | None = Field(default=None, gt=0, description="sampling interval [s]")
    sample_every_steps: int | None = Field(default=None, ge=1, description="sampling interval [steps]")
    average_after: float = Field(default=0.0, ge=0, description="start of the averaging window [s]")


class OutputSection(_Section):
    folder: str = Field(default="runs/case", description="output folder")
    trajectory_every: float = Field(default=0.0, ge=0, description="trajectory dump interval [s] (0: none)")
    trajectory_format: Literal["lammps", "xyz"] = "lammps"
    checkpoint_every: float = Field(default=0.0, ge=0, description="checkpoint interval [s] (0: end only)")
    contact_histogram: bool = Field(default=False, description="write a histogram of contact durations")


class FlowSection(_Section):
    kind: Literal["periodic", "shear"] = "periodic"
    shear_rate: float | None = Field(default=None, gt=0, description="imposed shear rate [1/s]")
    steady_after_strain: float = Field(default=0.0, ge=0, description="strain discarded before averaging [-]")


class ContactSection(_Section):
    clip_attractive: bool = Field(default=False, description="clip the attractive dashpot force to zero")
    kt_over_kn: float = Field(default=2.0 / 7.0, gt=0, description="tangential/normal stiffness ratio")
    etat_over_etan: float = Field(default=0.5, ge=0, description="tangential/normal damping ratio")


class NeighborSection(_Section):
    skin: float = Field(default=0.1, gt=0, le=1.0, description="Verlet skin [d]")
    threads: int = Field(default=0, ge=0, description="Numba threads (0: all available)")


class Case(_Section):
    """A validated DEM case; every field is filled in (see module docstring)."""

    material: MaterialSection
    system: SystemSection
    initial: InitialSection
    run: RunSection = RunSection()
    output: OutputSection = OutputSection()
    flow: FlowSection = FlowSection()
    contact: ContactSection = ContactSection()
    neighbor: NeighborSection = NeighborSection()

    @model_validator(mode="after")
    def _consistent(self):
        shear = self.flow.kind == "shear"
        if shear and self.flow.shear_rate is None:
            raise ValueError("[flow] kind = 'shear' needs shear_rate [1/s]")
        if not shear and self.flow.shear_rate is not None:
            raise ValueError("[flow] shear_rate is only used with kind = 'shear'")
        if self.material.k_star is not None and not shear:
            raise ValueError("[material] k_star needs [flow] kind = 'shear' with a shear_rate; give k [N/m]")
        if self.run.strain is not None and not shear:
            raise ValueError("[run] strain needs [flow] kind = 'shear'; give duration [s]")
        if (self.run.duration is None) == (self.run.strain is None):
            raise ValueError("[run] give exactly one of duration [s] or strain [-]")
        if self.run.sample_every is not None and self.run.sample_every_steps is not None:
            raise ValueError("[run] give either sample_every [s] or sample_every_steps, not both")
        # the periodic cube must hold the neighbour list's cutoff d (1 + skin) twice (one image per pair)
        edge = self.box_length / self.material.d
        need = 2.0 * (1.0 + self.neighbor.skin)
        if edge <= need:
            n_min = math.floor(need**3 * 6.0 * self.system.phi / math.pi) + 1
            raise ValueError(
                f"[system] n_particles = {self.system.n_particles} at phi = {self.system.phi:g} makes a periodic box "
                f"of edge {edge:.3g} d; it must exceed 2 (1 + skin) d = {need:.3g} d: use n_particles >= {n_min}")
        return self

    # ------------------------------------------------------------------ derived
    @property
    def k(self) -> float:
        """Normal stiffness [N/m], from k or from k_star ρ d³ γ̇²."""
        m = self.material
        if m.k is not None:
            return m.k
        return stiffness_from_reduced(m.k_star, m.rho, m.d, self.flow.shear_rate)

    def material_obj(self) -> Material:
        """The :class:`sskt.Material` of this case."""
        m = self.material
        return Material(d=m.d, rho=m.rho, k=self.k, e=m.e, mu=m.mu)

    @property
    def dt(self) -> float:
        """Time step Δt = t_c / n [s]."""
        return self.material_obj().contact_time / self.run.dt_per_contact

    @property
    def duration(self) -> float:
        """Simulated time [s] (strain / γ̇ under shear)."""
        if self.run.duration is not None:
            return self.run.duration
        return self.run.strain / self.flow.shear_rate

    @property
    def n_steps(self) -> int:
        """Number of time steps, ⌈duration/Δt⌉."""
        return max(1, int(math.ceil(self.duration / self.dt - 1e-9)))

    @property
    def sample_every_steps(self) -> int:
        """Sampling interval in steps (default: 100 samples over the run)."""
        if self.run.sample_every_steps is not None:
            return self.run.sample_every_steps
        if self.run.sample_every is not None:
            return max(1, int(round(self.run.sample_every / self.dt)))
        return max(1, self.n_steps // 100)

    @property
    def box_length(self) -> float:
        """Edge of the periodic cube L = (N π d³/(6φ))^(1/3) [m]."""
        m, s = self.material, self.system
        return (s.n_particles * math.pi * m.d**3 / (6.0 * s.phi)) ** (1.0 / 3.0)

    def to_dict(self) -> dict[str, Any]:
        """The resolved case as nested dicts (None fields dropped, k resolved)."""
        data = self.model_dump(exclude_none=True)
        data["material"]["k"] = self.k
        return data

    def to_toml(self) -> str:
        """The resolved case as TOML text (loadable with :func:`load_case`)."""
        data = self.model_dump(exclude_none=True)
        return tomli_w.dumps(data)


def _describe(section, key) -> str:
    """The schema's description of ``[section] key`` (meaning and unit), or ''."""
    sec = Case.model_fields.get(str(section))
    model = getattr(sec, "annotation", None) if sec is not None else None
    fields = getattr(model, "model_fields", {})
    info = fields.get(str(key))
    return (info.description or "") if info is not None else ""


def _format_errors(err: ValidationError, source: str) -> str:
    lines = []
    for item in err.errors():
        loc = item.get("loc", ())
        if len(loc) >= 2:
            where = f"[{loc[0]}] {'.'.join(str(p) for p in loc[1:])}"
            desc = _describe(loc[0], loc[1])
            if desc and item.get("type") != "extra_forbidden":
                where += f" ({desc})"
        elif len(loc) == 1:
            where = f"[{loc[0]}]"
        else:
            where = "case"
        msg = item.get("msg", "invalid")
        if item.get("type") == "extra_forbidden":
            msg = "unknown key"
        elif item.get("type") == "missing":
            msg = "required key is missing"
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        inp = item.get("input")
        got = "" if item.get("type") in ("missing", "extra_forbidden") or isinstance(inp, dict) else f" (got {inp!r})"
        lines.append(f"{where}: {msg}{got}")
    return f"{source}: " + "; ".join(lines)


def case_from_dict(data: dict[str, Any], source: str = "case") -> Case:
    """Validate a nested dict (as read from TOML) into a :class:`Case`.

    Raises :class:`ParameterError` with every problem named by section and key.
    Warns when Δt is coarse (fewer than 20 steps per contact).
    """
    try:
        case = Case.model_validate(data)
    except ValidationError as err:
        raise ParameterError(_format_errors(err, source)) from None
    if case.run.dt_per_contact < 20:
        warnings.warn(
            f"{source}: [run] dt_per_contact = {case.run.dt_per_contact:g} < 20 resolves a contact coarsely;"
            " the restitution and contact time will be off",
            stacklevel=2,
        )
    return case


def load_case(path: str | Path) -> Case:
    """Read and validate a TOML case file; see the module docstring for its sections."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"case file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(f"{path}: not valid TOML: {err}") from None
    return case_from_dict(data, source=str(path))
