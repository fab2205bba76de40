"""Writing a resolved sskt case and its initial state as a LAMMPS data file and input deck.

Physics mapping (also written into every generated deck as comments):

* ``units si``, ``atom_style sphere``, a periodic cube of edge L = (N π d³/(6φ))^(1/3) (triclinic
  under shear), no gravity, the same Δt = t_c/n.
* Normal contact: the linear spring–dashpot of conventions §1. LAMMPS' ``gran/hooke`` force is

  .. math:: F_n = k_n ξ - m_{eff} γ_n v_n ,  \\qquad m_{eff} = m_i m_j/(m_i + m_j),

  so ``Kn = k`` [N/m] and ``gamma_n = η_n / m_eff`` [1/s], with η_n = 2√(m_eff k) β. LAMMPS does not
  clip the attractive dashpot force in ``gran/hooke``, like sskt's default, so the restitution is
  exactly e and the contact lasts exactly t_c. With ``[contact] clip_attractive = true`` the deck uses
  ``pair_style granular`` (``hooke`` normal model with absolute damping η_n, ``limit_damping``).
* Spheres other than the case's (unequal radii or masses, at most :data:`MAX_RADII` distinct radii):
  ``pair_style granular`` with ``hooke k e ... damping coeff_restitution``, which gives a pair of
  reduced mass m_ij the dashpot η_n = 2 β √(m_ij k), β = |ln e|/√(π² + ln²e): the material pair's
  damping ratio, restitution e and contact duration √(m_ij (π² + ln²e)/k), as the built-in engine's
  pairs (:func:`sskt.dem.engine.contact.pair_damping_scale`); friction ``tangential linear_history k_t
  η_t/η_n μ`` (η_t of each pair in the same ratio to its η_n). Each radius gets an atom type and a group;
  Σ r and mean r of the pairs in contact in every group of one and of two sizes give the contacts and
  Σ ξ² of every pair of sizes, with its contact distance r_a + r_b; the mean spin is Σ I ω / Σ I.
* Friction (μ > 0): ``gran/hooke/history`` with ``Kt = kt_over_kn · k`` (default 2/7 k),
  ``gamma_t = etat_over_etan · η_n / m_eff`` (default ½), ``xmu = μ``, tangential damping on. LAMMPS
  caps the *total* tangential force (spring + dashpot) at μ|F_n| and rescales the stored tangential
  displacement accordingly; the normal force in that cap includes the dashpot term. sskt's
  tangential law (:mod:`sskt.dem.engine.friction`) follows the same scheme; the two differ in how the
  stored displacement follows the rotating tangent plane and in the half-step velocity LAMMPS puts
  into the dashpots: after one sticking oblique collision the spins differ by about 2 %
  (``tests/test_lammps_crosscheck.py``).
* ``fix nve/sphere`` (velocity Verlet, translations and rotations), ``comm_modify vel yes``
  (ghost velocities for the dashpot), ``neighbor`` skin = ``[neighbor] skin`` · d, binned, checked
  every step.
* Shear: ``fix deform ... xy erate γ̇ remap v flip yes`` on a triclinic box is LAMMPS' Lees–Edwards
  boundary (its ghost atoms carry the tilt of the step before: the force at step n uses the image offset
  δ(t_n) − γ̇ L_y Δt, a constant phase shift of sskt's, and a dump's tilt is one step ahead of it;
  ``docs/guide/lammps.md``); temperatures and the kinetic stress use ``compute temp/deform`` (peculiar velocities
  relative to u_x = γ̇ (y − y_lo), y_lo = 0). sskt's states use u_x = γ̇ (y − L_y/2), so the data
  file's velocities are shifted by ½ γ̇ L_y in x (and shifted back when read).
* Measurements, written every ``sample_every_steps`` steps by ``fix ave/time``: the kinetic pressure
  tensor Σ m c c / V (``compute pressure T ke``), the contact (pair virial) tensor Σ r F / V
  (``compute pressure NULL pair``), and from ``compute pair/local dist cutoff radius`` (the pairs in
  contact) the sums Σ r, Σ r² and the mean r, from which sskt gets the number of contacts and
  Σ ξ² = N_c d² − 2 d Σ r + Σ r² (the case's spheres); the rotational energy ½ Σ I ω²
  (``compute erotate/sphere``) and the mean spin (``compute reduce ave`` of ω).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..engine.friction import FrictionParams
from ..._atomic import atomic_open, write_atomic
from ..._validate import ParameterError
from ..run.case import Case
from ..run.trajectory import trajectory_name

__all__ = ["ContactParameters", "contact_parameters", "read_data", "write_data", "write_deck", "write_slurm", "SERIES_FILE", "DATA_FILE", "DECK_FILE"]

DATA_FILE = "data.lammps"
DECK_FILE = "in.lammps"
FINAL_DATA_FILE = "final.data"
#: first LAMMPS version (yyyymmdd) whose ``compute reduce`` needs ``inputs local`` for local vectors
INPUTS_LOCAL_SINCE = 20220602
#: first LAMMPS version (yyyymmdd) with ``dump_modify colname`` (the dump's x velocity in sskt's frame)
COLNAME_SINCE = 20220915
#: file written by ``fix ave/time`` in the deck, parsed by :mod:`sskt.dem.lammps.parse`
SERIES_FILE = "lammps_series.txt"
#: the sample at the last step when it is not a multiple of the sampling interval (``fix ave/time``
#: writes at multiples of its interval only): one more ``fix ave/time`` and ``run 0`` after the run
FINAL_SERIES_FILE = "lammps_series_last.txt"
#: the trajectory a deck writes where ``[output] trajectory_every`` > 0 (``dump custom``, LAMMPS text), named
#: as the built-in engine's
TRAJECTORY_FILE = trajectory_name("lammps")


def _num(x: float) -> str:
    """The shortest text that reads back as exactly the same double."""
    return repr(float(x))


@dataclass(frozen=True)
class ContactParameters:
    """The LAMMPS granular coefficients equivalent to a case's contact law (SI)."""

    pair_style: str  # "gran/hooke", "gran/hooke/history" or "granular"
    kn: float  # [N/m]
    kt: float  # [N/m]
    gamma_n: float  # η_n / m_eff [1/s]
    gamma_t: float  # η_t / m_eff [1/s]
    eta_n: float  # [kg/s]
    eta_t: float  # [kg/s]
    mu: float  # [-]
    m_eff: float  # [kg]
    #: e [-] where every pair gets the damping ratio of the material's pair (``damping coeff_restitution``,
    #: spheres of unequal masses); None: the absolute η_n, η_t above
    restitution: float | None = None
    clip: bool = False  # ``limit_damping``: no attractive normal force

    def pair_commands(self) -> list[str]:
        """The ``pair_style``/``pair_coeff`` lines."""
        g = _num
        if self.pair_style == "granular":
            tangential = (
                f"tangential linear_history {g(self.kt)} {g(self.eta_t / self.eta_n if self.eta_n else 0.0)} {g(self.mu)}"
                if self.mu > 0
                else "tangential linear_nohistory 0.0 0.0"
            )
        if self.pair_style == "granular" and self.restitution is not None:
            return [
                "pair_style granular",
                f"pair_coeff * * hooke {g(self.kn)} {g(self.restitution)} {tangential} damping coeff_restitution"
                + (" limit_damping" if self.clip else ""),
            ]
        if self.pair_style == "granular":
            return [
                "pair_style granular",
                f"pair_coeff * * hooke {g(self.kn)} {g(self.eta_n)} {tangential} damping velocity limit_damping",
            ]
        if self.pair_style == "gran/hooke/history":
            return [f"pair_style gran/hooke/history {g(self.kn)} {g(self.kt)} {g(self.gamma_n)} {g(self.gamma_t)} {g(self.mu)} 1", "pair_coeff * *"]
        return [f"pair_style gran/hooke {g(self.kn)} 0.0 {g(self.gamma_n)} 0.0 0.0 0", "pair_coeff * *"]


def contact_parameters(case: Case, *, per_pair: bool = False) -> ContactParameters:
    """Convert sskt's (k, e, μ) contact law to LAMMPS' granular coefficients (module docstring).

    ``per_pair`` (spheres other than the case's): ``pair_style granular`` with ``hooke k e ... damping
    coeff_restitution``, whose pair of reduced mass m_ij gets η_n = 2 β √(m_ij k) with β = |ln e|/√(π² + ln²e)
    and η_t = (η_t/η_n) η_n (``linear_history``'s x_γ,t): the built-in engine's per-pair damping
    (:func:`sskt.dem.engine.contact.pair_damping_scale`). The other fields keep the material's pair's values.

    Examples
    --------
    >>> from sskt.dem.run.case import case_from_dict
    >>> c = case_from_dict({"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
    ...                     "system": {"n_particles": 2, "phi": 0.01}, "initial": {"T_k": 1e-2},
    ...                     "run": {"duration": 1e-3}})
    >>> p = contact_parameters(c)
    >>> p.pair_style, p.kn, round(p.gamma_n, 3)   # γ_n = η_n/m_eff = 2 β √(k/m_eff)
    ('gran/hooke', 1000.0, 2620.352)
    """
    mat = case.material_obj()
    m_eff = mat.m_eff
    eta_n = mat.eta_n
    tangential = FrictionParams.from_material(mat, case.contact.kt_over_kn, case.contact.etat_over_etan)
    eta_t = tangential.eta_t
    kt = tangential.k_t
    if case.contact.clip_attractive or per_pair:
        style = "granular"
    elif mat.mu > 0:
        style = "gran/hooke/history"
    else:
        style = "gran/hooke"
    return ContactParameters(
        pair_style=style,
        kn=mat.k,
        kt=kt,
        gamma_n=eta_n / m_eff,
        gamma_t=eta_t / m_eff,
        eta_n=eta_n,
        eta_t=eta_t,
        mu=mat.mu,
        m_eff=m_eff,
        restitution=mat.e if per_pair else None,
        clip=bool(case.contact.clip_attractive),
    )


#: the most distinct radii a LAMMPS deck measures Σξ² for: it sums the contact distances of every pair
#: of sizes in its own group of atoms, K(K+1)/2 ``compute pair/local`` for K radii
MAX_RADII = 4


def _radius_mass(state) -> tuple[np.ndarray, np.ndarray]:
    n = len(np.asarray(state.x))
    radius = np.broadcast_to(np.asarray(state.radius, dtype=float), (n,))
    mass = np.broadcast_to(np.asarray(state.mass, dtype=float), (n,))
    return radius, mass


def identical(case: Case, state) -> bool:
    """Whether every sphere of ``state`` is the case's (diameter d, mass ρπd³/6, to 1e-9 relative)."""
    mat = case.material_obj()
    radius, mass = _radius_mass(state)
    return bool(np.all(np.abs(radius - 0.5 * mat.d) <= 1e-9 * 0.5 * mat.d)
                and np.all(np.abs(mass - mat.mass) <= 1e-9 * mat.mass))


def radius_species(case: Case, state) -> tuple[float, ...] | None:
    """The distinct radii [m] of a state of unequal spheres, ascending (atom type i + 1 has the i-th);
    None for a state of the case's identical spheres (:func:`identical`)."""
    if state is None or identical(case, state):
        return None
    return tuple(float(r) for r in np.unique(_radius_mass(state)[0]))


def size_pairs(n_radii: int) -> list[tuple[int, ...]]:
    """The atom groups (tuples of 0-based size indices) whose in-contact distances a deck of unequal
    spheres sums: each size alone, then each two sizes together, in that order (:mod:`.parse`
    recovers the pairs of two sizes by subtracting the sizes alone)."""
    return [(a,) for a in range(n_radii)] + [(a, b) for a in range(n_radii) for b in range(a + 1, n_radii)]


def check_state(case: Case, state) -> None:
    """Refuse a state a deck cannot measure: spheres of more than :data:`MAX_RADII` distinct radii, or of
    non-positive radius or mass; raises ParameterError.

    Spheres other than the case's run on ``pair_style granular`` with ``damping coeff_restitution``
    (every pair restitutes the material's e, as the built-in engine's pairs,
    :func:`sskt.dem.engine.contact.pair_damping_scale`); the deck gets Σξ² from the contact distances of
    every pair of sizes, which needs a group of atoms per size.
    """
    radius, mass = _radius_mass(state)
    for name, values, unit in (("radius", radius, "m"), ("mass", mass, "kg")):
        bad = ~(values > 0) | ~np.isfinite(values)
        if bad.any():
            i = int(np.argmax(bad))
            raise ParameterError(f"given state: particle {i} has {name} {values[i]:.6g} {unit}; a sphere's {name} "
                                 "must be finite and > 0")
    species = radius_species(case, state)
    if species is not None and len(species) > MAX_RADII:
        raise ParameterError(
            f"given state: its spheres have {len(species)} distinct radii ({min(species):.6g} to {max(species):.6g} m): "
            f"the LAMMPS backend runs spheres of at most {MAX_RADII} distinct radii (its deck measures the elastic "
            "energy Sum xi^2 from the contact distances of each pair of sizes, one atom group per size); run such a "
            "state on the built-in engine")


def check_trajectory_format(case: Case) -> None:
    """Refuse a trajectory format other than LAMMPS' own dump; raises ParameterError."""
    if case.trajectory_every_steps and case.output.trajectory_format != "lammps":
        raise ParameterError(
            f"[output] trajectory_format = {case.output.trajectory_format!r} is written by the built-in engine only: "
            "a LAMMPS run writes its trajectory as a LAMMPS dump (trajectory_format = 'lammps')")


#: the most steps one LAMMPS ``run`` command takes (its N is a 32-bit integer)
MAX_RUN_STEPS = 2**31 - 1


def check_case(case: Case) -> None:
    """Refuse a case a LAMMPS deck cannot run: a trajectory format other than LAMMPS' dump
    (:func:`check_trajectory_format`), or more steps than one ``run`` command takes
    (:data:`MAX_RUN_STEPS`); raises ParameterError."""
    check_trajectory_format(case)
    if case.n_steps > MAX_RUN_STEPS:
        raise ParameterError(
            f"the case is {case.n_steps:,} time steps of {case.dt:.4g} s, more than the {MAX_RUN_STEPS:,} steps LAMMPS "
            "runs in one run command: shorten [run] duration (strain) or lower [run] dt_per_contact, or run it on the "
            "built-in engine")


def tilt(case: Case, state) -> float:
    """The box tilt xy [m] of a sheared state at its time t: sskt's image offset δ = γ̇ L_y t mod L_x
    (:func:`sskt.dem.engine.lees_edwards.image_offset`) in LAMMPS' range [−L_x/2, L_x/2].

    The image of a particle one box up is at x + (δ, L_y, 0) in sskt and at x + (xy, L_y, 0) in
    LAMMPS' triclinic box, so xy ≡ δ (mod L_x) gives the same lattice of images; positions in
    [0, L)³ are then the same points, which LAMMPS' read_data remaps into its tilted box.
    """
    from ..engine.lees_edwards import image_offset

    box = _box(case, state)
    t = start_of(state)[0]
    xy = image_offset(case.flow.shear_rate, box, t)
    if xy > 0.5 * box[0]:
        xy -= box[0]
    return xy


def _box(case: Case, state) -> np.ndarray:
    box = np.asarray(getattr(state, "box", None) if state is not None else None, dtype=float)
    if box.ndim == 0:
        box = np.full(3, case.box_length)
    return box


def state_phi(case: Case, state) -> float:
    """The solid fraction of ``state``: Σ (4/3) π r_i³ over its box volume [-]."""
    radius = _radius_mass(state)[0]
    return float(np.sum(4.0 / 3.0 * np.pi * radius**3) / np.prod(_box(case, state)))


def write_data(path: str | Path, case: Case, state, *, given: bool = False) -> Path:
    """Write ``state`` (positions in [0, L), velocities, radii, masses) as a LAMMPS data file.

    ``given``: the state was given to the run (not the case's initial state from the built-in
    initialiser); the title line says so, and :func:`read_data` returns it, so that a collected run
    reports the state's own N, φ and initial T_k as the built-in engine does.

    Atom IDs are 1 + the state's particle ids (``state.ids``, default the index), so per-particle
    results map back one to one. Spheres other than the case's get atom type i + 1 for the i-th of their
    distinct radii (:func:`radius_species`; the deck's groups per size), the case's spheres type 1. Under shear the
    state's velocities are lab-frame velocities in sskt's convention (streaming profile
    u_x = γ̇ (y − L_y/2), zero mean momentum, :mod:`sskt.dem.engine.lees_edwards`); LAMMPS' ``fix deform ...
    remap v`` and ``compute temp/deform`` assume u_x = γ̇ y, so the file gets v + ½ γ̇ L_y ê_x (a
    Galilean shift: the same peculiar velocities). Numbers are written
    with 17 significant digits: LAMMPS reads back exactly the same doubles.
    """
    path = Path(path)
    x = np.asarray(state.x, dtype=float)
    v = np.asarray(state.v, dtype=float)
    n = len(x)
    radius, mass = _radius_mass(state)
    diameter = 2.0 * radius
    density = mass / (math.pi / 6.0 * diameter**3)
    omega = np.asarray(getattr(state, "omega", None) if hasattr(state, "omega") else np.zeros((n, 3)), dtype=float)
    if omega.shape != (n, 3):
        omega = np.zeros((n, 3))
    box = _box(case, state)
    shear = case.flow.kind == "shear"
    if shear:  # sskt's frame: u_x = γ̇ (y − L_y/2); LAMMPS' (fix deform, temp/deform): u_x = γ̇ y
        v = v.copy()
        v[:, 0] += 0.5 * case.flow.shear_rate * box[1]
    ids = np.asarray(getattr(state, "ids", None) if getattr(state, "ids", None) is not None else np.arange(n)) + 1
    with atomic_open(path, "w") as fh:
        # the title line (LAMMPS skips it) keeps where the run starts, for collect's times and window
        t0, step0 = start_of(state)
        mark = ", given state" if given else ""
        fh.write(f"LAMMPS data file written by sskt (atom_style sphere, SI units; t = {t0:.17g} s, step {step0}{mark})"
                 "\n\n")
        species = radius_species(case, state)
        types = np.ones(n) if species is None else 1 + np.searchsorted(np.asarray(species), radius)
        fh.write(f"{n} atoms\n{1 if species is None else len(species)} atom types\n\n")
        for lo_hi, length in zip(("xlo xhi", "ylo yhi", "zlo zhi"), box):
            fh.write(f"0.0 {length:.17g} {lo_hi}\n")
        if shear:
            fh.write(f"{tilt(case, state):.17g} 0.0 0.0 xy xz yz\n")
        fh.write("\nAtoms # sphere\n\n")
        atoms = np.column_stack([ids, types, diameter, density, x])
        np.savetxt(fh, atoms, fmt=["%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g", "%.17g"])
        fh.write("\nVelocities\n\n")
        vel = np.column_stack([ids, v, omega])
        np.savetxt(fh, vel, fmt=["%d"] + ["%.17g"] * 6)
    return path


def _gname(group: tuple[int, ...]) -> str:
    """The LAMMPS group of atom types 1 + ``group`` (:func:`size_pairs`)."""
    return "size" + "_".join(str(a + 1) for a in group)


def write_deck(
    folder: str | Path,
    case: Case,
    state,
    *,
    n_steps: int | None = None,
    sample_every_steps: int | None = None,
    thermo_every: int | None = None,
    data_file: str = DATA_FILE,
    series_file: str = SERIES_FILE,
    write_data_file: bool = True,
    measure: bool = True,
    run: bool = True,
    lammps_version: int | None = None,
    given: bool = False,
) -> Path:
    """Write ``data.lammps`` and ``in.lammps`` for ``case`` starting from ``state`` into ``folder``.

    Parameters
    ----------
    folder : output folder (created)
    case : resolved :class:`sskt.dem.Case`
    state : initial state (``x, v, radius, mass, box``), e.g. ``sskt.dem.run.init.initial_state(case)``
    n_steps : steps to run (default ``case.n_steps``)
    sample_every_steps : sampling interval (default ``case.sample_every_steps``)
    thermo_every : thermo output interval (default: the sampling interval)
    measure : include the measurement computes and the series file
    run : end the deck with ``run n_steps`` (False: the caller issues it, e.g. to time it)
    lammps_version : yyyymmdd of the LAMMPS that will run the deck (None: a current one). LAMMPS
        before mid-2022 (e.g. Debian 12's 29Sep2021) reduces local vectors without ``inputs local``.
    given : the state was given to the run (recorded in the data file's title line, :func:`write_data`)

    Returns the path of the input deck.
    """
    check_case(case)  # before any file is written
    if state is not None:
        check_state(case, state)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if write_data_file:
        write_data(folder / data_file, case, state, given=given)
    mat = case.material_obj()
    species = radius_species(case, state)
    p = contact_parameters(case, per_pair=species is not None)
    n_steps = case.n_steps if n_steps is None else int(n_steps)
    every = case.sample_every_steps if sample_every_steps is None else int(sample_every_steps)
    thermo = every if thermo_every is None else int(thermo_every)
    shear = case.flow.kind == "shear"
    skin = case.neighbor.skin * mat.d
    n = len(np.asarray(state.x))
    g = _num
    inputs_local = " inputs local" if (lammps_version is None or lammps_version >= INPUTS_LOCAL_SINCE) else ""
    values = "c_Tp c_pkin[*] c_pcol[*] c_rsum c_r2sum c_rmean c_erot c_spin[*]"
    groups = size_pairs(len(species)) if species is not None else []
    values += "".join(f" c_rsum_{_gname(gr)} c_rmean_{_gname(gr)}" for gr in groups)

    lines = [
        "# LAMMPS input deck written by sskt from a resolved case (see sskt.dem.lammps.deck).",
        "#",
        "# Physics mapping:",
    ]
    if species is not None:
        radius, mass = _radius_mass(state)
        lines += [
            f"#   unequal spheres: {len(species)} radi{'us' if len(species) == 1 else 'i'} "
            f"({', '.join(g(r) for r in species)} m, atom types 1 to {len(species)}), masses {g(float(mass.min()))} "
            f"to {g(float(mass.max()))} kg, N = {n},",
            f"#   periodic {'triclinic ' if shear else ''}cube L = {g(_box(case, state)[0])} m (phi = {state_phi(case, state):.10g}), no gravity.",
            "#   Linear spring-dashpot normal contact (conventions §1), every pair with the material's damping ratio:",
            f"#     k = {g(mat.k)} N/m, e = {g(mat.e)}; a pair of reduced mass m_ij = m_i m_j/(m_i + m_j) gets",
            "#     eta_n = 2 sqrt(m_ij k) |ln e|/sqrt(pi^2 + ln^2 e), restitution e, contact time sqrt(m_ij (pi^2 + ln^2 e)/k)",
            "#     (the built-in engine's pair_damping_scale): pair_style granular, hooke k e, damping coeff_restitution.",
            "#   The dashpot force is not clipped (restitution exactly e)"
            if not case.contact.clip_attractive
            else "#   clip_attractive: limit_damping (no attractive normal force).",
        ]
        if p.mu > 0:
            lines += [
                f"#   Friction mu = {g(p.mu)}: linear_history Kt = {g(case.contact.kt_over_kn)} k = {g(p.kt)} N/m, "
                f"eta_t = {g(case.contact.etat_over_etan)} eta_n of the pair,",
                "#   Coulomb cap on the total tangential force (spring + dashpot) at mu |F_n| (LAMMPS' convention).",
            ]
        else:
            lines.append("#   Frictionless: tangential linear_nohistory 0 0 (no tangential force).")
    else:
        lines += [
        f"#   monodisperse spheres d = {g(mat.d)} m, rho = {g(mat.rho)} kg/m^3, m = {g(mat.mass)} kg, N = {n},",
        f"#   periodic {'triclinic ' if shear else ''}cube L = {g(_box(case, state)[0])} m (phi = {state_phi(case, state):.10g}), no gravity.",
        "#   Linear spring-dashpot normal contact (conventions §1):",
        f"#     k = {g(mat.k)} N/m, e = {g(mat.e)}, m_eff = m/2 = {g(p.m_eff)} kg,",
        f"#     eta_n = 2 sqrt(m_eff k) |ln e|/sqrt(pi^2 + ln^2 e) = {g(p.eta_n)} kg/s,",
        f"#     t_c = sqrt(m_eff (pi^2 + ln^2 e)/k) = {g(mat.contact_time)} s.",
        "#   LAMMPS gran/hooke: F_n = Kn xi - m_eff gamma_n v_n, so Kn = k and gamma_n = eta_n/m_eff [1/s].",
        "#   The dashpot force is not clipped (restitution exactly e, contact time exactly t_c)"
        if not case.contact.clip_attractive
        else "#   clip_attractive: pair_style granular, absolute damping eta_n, limit_damping (no attractive normal force).",
        ]
        if p.mu > 0:
            lines += [
                f"#   Friction mu = {g(p.mu)}: Kt = {g(case.contact.kt_over_kn)} k = {g(p.kt)} N/m, gamma_t = {g(case.contact.etat_over_etan)} gamma_n = {g(p.gamma_t)} 1/s,",
                "#   Coulomb cap on the total tangential force (spring + dashpot) at mu |F_n| (LAMMPS' convention).",
            ]
        else:
            lines.append("#   Frictionless: Kt, gamma_t and xmu are zero (no tangential force).")
    lines += [
        f"#   Time step dt = t_c/{g(case.run.dt_per_contact)} = {g(case.dt)} s; velocity Verlet (fix nve/sphere).",
        f"#   Neighbour skin {g(case.neighbor.skin)} d = {g(skin)} m, binned, checked every step.",
    ]
    if shear:
        lines.append(
            f"#   Simple shear: fix deform xy erate {g(case.flow.shear_rate)} remap v (Lees-Edwards), peculiar velocities by temp/deform."
        )
    lines += [
        "",
        "units si",
        "dimension 3",
        "boundary p p p",
        "atom_style sphere",
        "atom_modify map array",
        "comm_modify vel yes",
        f"read_data {data_file}",
        "",
        *p.pair_commands(),
        f"neighbor {g(skin)} bin",
        "neigh_modify delay 0 every 1 check yes",
        f"timestep {g(case.dt)}",
        "",
        "fix integrate all nve/sphere",
    ]
    if shear:
        lines += [
            f"fix shear all deform 1 xy erate {g(case.flow.shear_rate)} remap v flip yes",
            "compute Tp all temp/deform",
        ]
    else:
        lines.append("compute Tp all temp")
    lines.append("compute_modify Tp extra/dof 0")
    if measure:
        lines += [
            "",
            "# kinetic stress tensor sum(m c c)/V and contact stress tensor sum(r F)/V, components xx yy zz xy xz yz",
            "compute pkin all pressure Tp ke",
            "compute pcol all pressure NULL pair",
            "# pairs in contact (r < r_i + r_j): sum r, sum r^2, mean r -> number of contacts and sum xi^2",
            "compute contacts all pair/local dist cutoff radius",
            f"compute rsum all reduce sum c_contacts{inputs_local}",
            f"compute r2sum all reduce sumsq c_contacts{inputs_local}",
            f"compute rmean all reduce ave c_contacts{inputs_local}",
            "# rotational kinetic energy sum(I w^2)/2 and the mean spin (identical spheres: the I-weighted mean)",
            "compute erot all erotate/sphere",
        ]
        if species is None:
            lines += [
                "compute omega all property/atom omegax omegay omegaz",
                "compute spin all reduce ave c_omega[1] c_omega[2] c_omega[3]",
            ]
        else:
            lines += [
                "# unequal spheres: sum(I w) with I = 2/5 m r^2 (sskt divides by sum I for the I-weighted mean spin)",
                "compute omega all property/atom omegax omegay omegaz",
                *(f"variable Iw{c} atom 0.4*mass*radius*radius*c_omega[{i}]" for i, c in enumerate("xyz", 1)),
                "compute spin all reduce sum v_Iwx v_Iwy v_Iwz",
                "# unequal spheres: one group per size and per two sizes; the sums of r and mean r over the pairs",
                "# in contact in each give the contacts and sum r of every pair of sizes (contact distance r_i + r_j)",
            ]
            for gr in groups:
                name = _gname(gr)
                lines += [
                    f"group {name} type {' '.join(str(a + 1) for a in gr)}",
                    f"compute contacts_{name} {name} pair/local dist cutoff radius",
                    f"compute rsum_{name} all reduce sum c_contacts_{name}{inputs_local}",
                    f"compute rmean_{name} all reduce ave c_contacts_{name}{inputs_local}",
                ]
        lines += [
            f"fix series all ave/time {every} 1 {every} {values} file {series_file} format ' %.17g'",
        ]
    if case.trajectory_every_steps:
        vx, rename = "vx", []
        if shear and (lammps_version is None or lammps_version >= COLNAME_SINCE):
            # sskt's lab frame u_x = gdot (y - L_y/2), as the built-in engine's dump (LAMMPS' is u_x = gdot y)
            lines += ["", f"variable sskt_vx atom vx-{g(0.5 * case.flow.shear_rate * _box(case, state)[1])}"]
            vx, rename = "v_sskt_vx", ["colname v_sskt_vx vx"]
        frame = ("sskt's lab-frame velocities, u_x = gdot (y - L_y/2) under shear" if vx != "vx" or not shear
                 else "LAMMPS' lab-frame velocities, u_x = gdot y")
        lines += [
            "",
            f"# the trajectory, named as the built-in engine's ({frame}), for sskt analyze, OVITO or VMD",
        ]
        if shear:
            lines += [
                "# under shear the box tilt xy is fix deform's at the end of the step: the step's forces and",
                f"# measurements used the tilt of the step before, xy - gdot L_y dt = xy - {g(case.flow.shear_rate * _box(case, state)[1] * case.dt)} m",
            ]
        lines += [
            f"dump traj all custom {case.trajectory_every_steps} {TRAJECTORY_FILE} id type radius mass x y z {vx} vy vz "
            "omegax omegay omegaz",
            " ".join(["dump_modify traj sort id time yes format float %.17g"] + rename),
        ]
    lines += [
        "",
        "thermo_style custom step time c_Tp ke press cpu tpcpu",
        "thermo_modify norm no flush yes",
        f"thermo {thermo}",
    ]
    if run:
        lines.append(f"run {n_steps}")
        if measure and n_steps % every:
            lines += ["", f"# the sample at the last step ({n_steps}, not a multiple of {every})", "unfix series",
                      f"fix series_last all ave/time 1 1 1 {values} file {FINAL_SERIES_FILE} format ' %.17g'",
                      f"run 0 start 0 stop {n_steps} post no"]
        lines += ["", "# the final state, read back by sskt", f"write_data {FINAL_DATA_FILE} nocoeff"]
    path = folder / DECK_FILE
    write_atomic(path, "\n".join(lines) + "\n")
    return path


def read_data(path: str | Path, case: Case):
    """Read a LAMMPS data file (``write_data``, atom_style sphere) back as arrays sorted by atom ID.

    Returns ``ids`` (atom ID − 1), ``x`` (wrapped into the box), ``v`` (under shear in sskt's frame
    u_x = γ̇ (y − L_y/2), the inverse of :func:`write_data`), ``omega``, ``radius``, ``mass``, ``box``,
    the ``t`` [s] and ``step`` the state was at (from :func:`write_data`'s title line; 0 otherwise), and
    ``given``: whether the title line says the state was given to the run (False otherwise).
    """
    text = Path(path).read_text().split("\n")
    box = np.zeros(3)
    for line in text[:40]:
        parts = line.split()
        for i, tag in enumerate(("xhi", "yhi", "zhi")):
            if len(parts) == 4 and parts[3] == tag:
                box[i] = float(parts[1]) - float(parts[0])

    def section(name):
        start = next((i for i, line in enumerate(text) if line.strip().startswith(name)), None)
        if start is None:
            raise ParameterError(f"{path}: no {name} section: not a LAMMPS data file of spheres (atom_style sphere)")
        rows = []
        for line in text[start + 2 :]:
            if not line.strip():
                break
            rows.append([float(x) for x in line.split()])
        a = np.array(rows)
        return a[np.argsort(a[:, 0])]

    atoms, vel = section("Atoms"), section("Velocities")
    diameter, density = atoms[:, 2], atoms[:, 3]
    x = np.mod(atoms[:, 4:7], box)
    v = vel[:, 1:4].copy()
    if case.flow.kind == "shear":
        v[:, 0] -= 0.5 * case.flow.shear_rate * box[1]
    start = _START.search(text[0]) if text else None
    return {
        "ids": atoms[:, 0].astype(np.int64) - 1, "x": x, "v": v, "omega": vel[:, 4:7],
        "radius": diameter / 2, "mass": density * math.pi / 6 * diameter**3, "box": box,
        "t": float(start.group(1)) if start else 0.0, "step": int(start.group(2)) if start else 0,
        "given": bool(start and start.group(3)),
    }


#: the state's time and step in the title line of a data file written by :func:`write_data`
_START = re.compile(r"; t = (\S+) s, step (\d+)(, given state)?\)")


def start_of(state) -> tuple[float, int]:
    """The time [s] and step a state is at (0, 0 for a state without them)."""
    return float(getattr(state, "t", 0.0) or 0.0), int(getattr(state, "step", 0) or 0)


#: Slurm's --time formats: minutes, minutes:seconds, hours:minutes:seconds, days-hours, days-hours:minutes,
#: days-hours:minutes:seconds (the fields after the first of two digits at most)
SLURM_TIME = re.compile(r"(\d+|\d+:\d{1,2}|\d+:\d{1,2}:\d{1,2}|\d+-\d{1,2}|\d+-\d{1,2}:\d{1,2}|\d+-\d{1,2}:\d{1,2}:\d{1,2})")


def check_walltime(walltime: str) -> str:
    """``walltime`` if it is a Slurm time limit (:data:`SLURM_TIME`, not zero), else a ParameterError."""
    if not SLURM_TIME.fullmatch(str(walltime)) or not any(c not in "0:-" for c in str(walltime)):
        raise ParameterError(f"walltime = {walltime!r} is not a Slurm time limit: give minutes, MM:SS, HH:MM:SS or "
                             "D-HH[:MM[:SS]], above zero (e.g. 24:00:00, 2-00:00:00)")
    return str(walltime)


def write_slurm(folder: str | Path, *, np: int = 1, walltime: str = "24:00:00", job_name: str = "sskt-lammps",
                exe: str = "lmp") -> Path:
    """A Slurm batch script that runs the deck in ``folder`` on ``np`` MPI ranks (edit to taste)."""
    walltime = check_walltime(walltime)
    folder = Path(folder)
    text = f"""#!/bin/bash
#SBATCH --job-name={job_name}
#SBATCH --ntasks={np}
#SBATCH --cpus-per-task=1
#SBATCH --time={walltime}
#SBATCH --output=slurm-%j.out
# Written by sskt. Needs a LAMMPS with the GRANULAR package ('{exe}'; e.g. 'module load lammps', or
# the pip wheel: pip install 'sskt[lammps]'). After the job: sskt dem collect <this folder>
set -euo pipefail
cd "$SLURM_SUBMIT_DIR"
export OMP_NUM_THREADS=1
srun {exe} -in {DECK_FILE} -log log.lammps -screen none -nocite
"""
    path = folder / "run.slurm"
    write_atomic(path, text)
    return path
