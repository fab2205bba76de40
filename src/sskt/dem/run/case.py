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
import os
import warnings
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from ..._validate import SI_MAX, SI_MIN, ParameterError, read_toml
from ...theory.material import Material
from .limits import KT_OVER_KN_MIN, MAX_STEPS, SKIN_MAX, check_initial_speed, check_skin, contact_resolution
from ...theory.scales import stiffness_from_reduced

#: Highest solid fraction the initialiser can reach with a disordered packing.
PHI_MAX_INIT = 0.62


def _integral(value):
    """An integral float (TOML ``n_particles = 1e5``) as an int; anything else unchanged (strictly checked)."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 2**63:
        return int(value)
    return value


# An integer key: an int or an integral float, never a boolean or a string.
Int = Annotated[int, BeforeValidator(_integral)]


class _Section(BaseModel):
    # strict: a TOML boolean is not a number and a string is not a number or an integer (no coercion);
    # no inf/nan anywhere
    model_config = ConfigDict(extra="forbid", validate_assignment=True, strict=True, allow_inf_nan=False)

    def __setattr__(self, name, value):
        # a key set in Python (case.run.duration = ...): refused as in a case file, naming [section] key
        try:
            super().__setattr__(name, value)
        except ValidationError as err:
            raise ParameterError(_format_errors(err, "case", _section_name(type(self)))) from None


class MaterialSection(_Section):
    d: float = Field(ge=SI_MIN, le=SI_MAX, description="particle diameter [m]")
    rho: float = Field(ge=SI_MIN, le=SI_MAX, description="particle density [kg/m^3]")
    k: float | None = Field(default=None, ge=SI_MIN, le=SI_MAX, description="normal stiffness [N/m]")
    k_star: float | None = Field(default=None, ge=SI_MIN, le=SI_MAX,
                                 description="reduced stiffness k/(rho d^3 shear_rate^2) [-]")
    e: float = Field(gt=0, le=1, description="normal restitution [-]")
    mu: float = Field(default=0.0, ge=0, le=SI_MAX, description="Coulomb friction [-]")

    @model_validator(mode="after")
    def _one_stiffness(self):
        if self.k is None and self.k_star is None:
            raise ValueError("give the stiffness as k [N/m] (or k_star under shear)")
        if self.k is not None and self.k_star is not None:
            raise ValueError("give either k or k_star, not both")
        return self


class SystemSection(_Section):
    n_particles: Int = Field(ge=2, le=50_000_000, description="number of particles")
    # from SI_MIN: below it the box edge (N pi d^3/(6 phi))^(1/3) and its cell grid are not representable
    phi: float = Field(ge=SI_MIN, le=PHI_MAX_INIT,
                       description="solid volume fraction [-]; the initialiser packs up to 0.62")
    seed: Int = Field(default=0, ge=0, description="random seed of the initial state")


class InitialSection(_Section):
    T_k: float = Field(ge=SI_MIN, le=SI_MAX, description="initial kinetic granular temperature [m^2/s^2]")


class RunSection(_Section):
    dt_per_contact: float = Field(default=50.0, gt=1, le=1e9, description="time steps per contact duration, n = t_c/dt")
    duration: float | None = Field(default=None, gt=0, description="simulated time [s]")
    strain: float | None = Field(default=None, gt=0, description="total shear strain (shear flows) [-]")
    sample_every: float | None = Field(default=None, gt=0, description="sampling interval [s]")
    sample_every_steps: Int | None = Field(default=None, ge=1, description="sampling interval [steps]")
    average_after: float = Field(default=0.0, ge=0, description="start of the averaging window [s]")


class OutputSection(_Section):
    folder: str = Field(default="runs/case", min_length=1, description="output folder")
    trajectory_every: float = Field(default=0.0, ge=0, description="trajectory dump interval [s] (0: none)")
    trajectory_format: Literal["lammps", "xyz"] = "lammps"
    checkpoint_every: float = Field(default=0.0, ge=0, description="checkpoint interval [s] (0: end only)")
    contact_histogram: bool = Field(default=False, description="write a histogram of contact durations")


class FlowSection(_Section):
    kind: Literal["periodic", "shear"] = "periodic"
    shear_rate: float | None = Field(default=None, ge=SI_MIN, le=SI_MAX, description="imposed shear rate [1/s]")
    steady_after_strain: float = Field(default=0.0, ge=0, description="strain discarded before averaging [-]")


class ContactSection(_Section):
    clip_attractive: bool = Field(default=False, description="clip the attractive dashpot force to zero")
    kt_over_kn: float = Field(default=2.0 / 7.0, ge=KT_OVER_KN_MIN, le=SI_MAX,
                             description="tangential/normal stiffness ratio")
    etat_over_etan: float = Field(default=0.5, ge=0, le=SI_MAX, description="tangential/normal damping ratio")


class NeighborSection(_Section):
    skin: float = Field(default=0.1, gt=0, le=SKIN_MAX, description="Verlet skin [d]")
    threads: Int = Field(default=0, ge=0, description="Numba threads (0: all available)")


class Case(_Section):
    """A validated DEM case; every field is filled in (see module docstring).

    Make one with :func:`case_from_dict` (the sections as dicts, with the keys of a case file) or
    :func:`load_case`: a problem is a :class:`ParameterError` naming ``[section] key`` and its range. A key
    set afterwards (``case.run.duration = 0.1``) is checked alone, at once; :func:`sskt.dem.run` checks the
    case as a whole again before it starts.
    """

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
        if not shear and self.flow.steady_after_strain > 0:
            raise ValueError(f"[flow] steady_after_strain = {self.flow.steady_after_strain:g} is only used with "
                             "kind = 'shear'; a periodic run starts its window at [run] average_after [s]")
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
        self._check_scales()
        for problem in (contact_resolution(self), check_initial_speed(self), check_skin(self)):
            if problem:
                raise ValueError(problem)
        return self

    def _check_scales(self) -> None:
        """Derived scales the run needs: representable, and step counts that can be counted."""
        if self.material.k_star is not None and not SI_MIN <= self.k <= SI_MAX:
            raise ValueError(f"[material] k_star = {self.material.k_star:g} at shear_rate = {self.flow.shear_rate:g} 1/s "
                             f"gives k = {self.k:.4g} N/m: must be in [{SI_MIN:g}, {SI_MAX:g}] N/m")
        dt = self.dt
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"the time step t_c/dt_per_contact = {dt!r} s is not representable: lower [run] dt_per_contact")
        intervals = [("[run] duration" if self.run.duration is not None else "[run] strain", self.duration),
                     ("[run] sample_every", self.run.sample_every or 0.0),
                     ("[output] checkpoint_every", self.output.checkpoint_every),
                     ("[output] trajectory_every", self.output.trajectory_every)]
        for name, seconds in intervals:
            steps = seconds / dt
            if not steps <= MAX_STEPS:
                value = self.run.strain if name == "[run] strain" else seconds
                raise ValueError(f"{name} = {value:.4g} is {steps:.4g} time steps of {dt:.4g} s: must be at most "
                                 f"{MAX_STEPS:.4g} steps ({MAX_STEPS * dt:.4g} s)")
        # the averaging window must hold samples: it starts before the end of the run
        t_end = self.n_steps * dt
        t_from, why = self.window_after, f"[run] average_after = {self.run.average_after:g} s"
        if t_from > self.run.average_after:
            why = (f"[flow] steady_after_strain = {self.flow.steady_after_strain:g} "
                   f"(t = {t_from:.4g} s at {self.flow.shear_rate:g} 1/s)")
        if t_from >= t_end:
            total = (f"total strain {t_end * self.flow.shear_rate:.4g}, " if self.flow.kind == "shear" else "")
            raise ValueError(f"{why} starts the averaging window at or after the end of the run ({total}"
                             f"t_end = {t_end:.4g} s): the window would hold no sample; it must start before t_end")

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
    def window_after(self) -> float:
        """Time from the start of the run to the start of its averaging window [s]: ``[run] average_after``
        or, under shear, max(``average_after``, ``[flow] steady_after_strain``/γ̇). A run from a given state
        at time t_0 averages over t > t_0 + ``window_after``."""
        t_from = self.run.average_after
        if self.flow.kind == "shear" and (self.flow.shear_rate or 0.0) > 0:
            t_from = max(t_from, self.flow.steady_after_strain / self.flow.shear_rate)
        return t_from

    @property
    def sample_every_steps(self) -> int:
        """Sampling interval in steps (default: n_steps // 100, at least 1)."""
        if self.run.sample_every_steps is not None:
            return self.run.sample_every_steps
        if self.run.sample_every is not None:
            return max(1, int(round(self.run.sample_every / self.dt)))
        return max(1, self.n_steps // 100)

    @property
    def trajectory_every_steps(self) -> int:
        """Trajectory interval in steps ([output] trajectory_every / Δt, at least 1); 0: no trajectory."""
        if self.output.trajectory_every <= 0:
            return 0
        return max(1, int(round(self.output.trajectory_every / self.dt)))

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


#: Messages of pydantic's strict type errors (TOML types: a boolean is not a number, a string is not an integer).
_TYPE_MESSAGES = {
    "float_type": "must be a number (a TOML float or integer, not a boolean or a string)",
    "int_type": "must be an integer (not a boolean, a string or a fractional number)",
    "int_from_float": "must be an integer (not a fractional number)",
    "bool_type": "must be true or false",
    "string_type": "must be a string (in quotes)",
    "finite_number": "must be a finite number (not inf or nan)",
    "literal_error": None,
}
_TYPE_MESSAGES = {k: v for k, v in _TYPE_MESSAGES.items() if v}


def _range(section, key) -> str:
    """The allowed interval of ``[section] key`` from its schema, e.g. ``(0, 1]``."""
    sec = Case.model_fields.get(str(section))
    model = getattr(sec, "annotation", None) if sec is not None else None
    info = getattr(model, "model_fields", {}).get(str(key))
    lo, hi, lb, hb = "-inf", "inf", "(", ")"
    for m in getattr(info, "metadata", []) if info is not None else []:
        for attr, br in (("gt", "("), ("ge", "[")):
            if getattr(m, attr, None) is not None:
                lo, lb = f"{getattr(m, attr):g}", br
        for attr, br in (("lt", ")"), ("le", "]")):
            if getattr(m, attr, None) is not None:
                hi, hb = f"{getattr(m, attr):g}", br
    return f"{lb}{lo}, {hi}{hb}"


def _toml(value) -> str:
    """A value as it reads in a TOML file (true, inf, "text")."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if value != value else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    return repr(value)


def _section_name(model) -> str | None:
    """The name of the case's section whose model is ``model`` (None for the Case itself)."""
    for name, info in Case.model_fields.items():
        if info.annotation is model:
            return name
    return None


def _missing_section(section) -> str:
    """What a case without ``[section]`` lacks: the section, and the keys it must hold."""
    info = Case.model_fields.get(str(section))
    fields = getattr(getattr(info, "annotation", None), "model_fields", {})
    keys = [k for k, f in fields.items() if f.is_required()]
    if section == "material":  # the stiffness is one of two optional keys
        keys.append("k (or k_star under shear)")
    if not keys:
        return "the section is missing"
    listed = keys[0] if len(keys) == 1 else ", ".join(keys[:-1]) + " and " + keys[-1]
    return f"the section is missing: {listed} {'is' if len(keys) == 1 else 'are'} required"


def _format_errors(err: ValidationError, source: str, section: str | None = None) -> str:
    lines = []
    for item in err.errors():
        loc = item.get("loc", ())
        if section is not None:  # the error of one section's model: its keys are that section's
            loc = (section, *loc)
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
        kind = item.get("type", "")
        if kind in _TYPE_MESSAGES:
            msg = _TYPE_MESSAGES[kind]
        elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal") and len(loc) >= 2:
            msg = f"is out of range: must be in {_range(loc[0], loc[1])}"
        if item.get("type") == "extra_forbidden":
            msg = "unknown key"
        elif item.get("type") == "missing" and len(loc) == 1:  # a whole section: what it must hold
            where, msg = f"[{loc[0]}]", _missing_section(loc[0])
        elif item.get("type") == "missing":
            msg = "required key is missing"
        elif kind == "model_type" and len(loc) == 1:
            msg = "must be a table of keys ([section] with key = value lines)"
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        inp = item.get("input")
        got = "" if item.get("type") in ("missing", "extra_forbidden") or isinstance(inp, dict) else f" (got {_toml(inp)})"
        lines.append(f"{where}: {msg}{got}" if where != "case" else f"{msg}{got}")
    return f"{source}: " + "; ".join(lines)


def case_from_dict(data: dict[str, Any], source: str = "case") -> Case:
    """Validate a nested dict (as read from TOML) into a :class:`Case`.

    Raises :class:`ParameterError` with every problem named by section and key.
    Warns when Δt is coarse (fewer than 20 steps per contact), when the run is shorter than one step (it
    makes one), when a sampling or trajectory interval is under half a step (it is every step), and when a
    sheared case dissipates nothing
    (e = 1 without friction: the work of the shear heats it without bound, so it has no steady state).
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
    if case.duration / case.dt < 1.0 - 1e-9:
        length = (f"[run] duration = {case.run.duration:.4g} s" if case.run.duration is not None else
                  f"[run] strain = {case.run.strain:.4g} ({case.duration:.4g} s at shear_rate = "
                  f"{case.flow.shear_rate:g} 1/s)")
        warnings.warn(
            f"{source}: {length} is shorter than one time step (Δt = {case.dt:.4g} s): the run makes one step, "
            f"{case.dt:.4g} s long",
            stacklevel=2,
        )
    for key, value in (("[run] sample_every", case.run.sample_every),
                       ("[output] trajectory_every", case.output.trajectory_every)):  # ≤ 0: no trajectory
        if value is not None and 0.0 < value < 0.5 * case.dt:
            warnings.warn(
                f"{source}: {key} = {value:.4g} s is shorter than half a time step (Δt = {case.dt:.4g} s): "
                "it is taken as every step",
                stacklevel=2,
            )
    if case.flow.kind == "shear" and case.material.e == 1.0 and case.material.mu == 0.0:
        warnings.warn(
            f"{source}: [material] e = 1 with mu = 0 under shear dissipates nothing: the work of the shear heats the "
            "flow without bound (it has no steady state, and its window means are of a transient) until its "
            "particles move too fast for the contact model and the run stops; use e < 1 or mu > 0",
            stacklevel=2,
        )
    return case


def check_case(case: Case, source: str = "case") -> None:
    """Validate a :class:`Case` as a whole again: setting one key of a section (``case.run.dt_per_contact =
    ...``) checks that key alone, not what it must agree with (the box, the time step, the window).
    Raises :class:`ParameterError` as :func:`case_from_dict` does."""
    try:
        Case.model_validate(case.model_dump())
    except ValidationError as err:
        raise ParameterError(_format_errors(err, source)) from None


def load_case(path: str | Path) -> Case:
    """Read and validate a TOML case file; see the module docstring for its sections."""
    if not isinstance(path, (str, os.PathLike)) or (isinstance(path, str) and not path.strip()):
        raise ParameterError(f"case file = {path!r} must be the path of a TOML case file")
    path = Path(path)
    return case_from_dict(read_toml(path, "case file"), source=str(path))
