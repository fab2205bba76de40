"""The series columns of a DEM run, with their units: the one table every writer and reader uses.

A run's ``series.csv`` has the columns of :data:`SERIES_COLUMNS` (the contract, SI units) and the
pressure-tensor components :data:`EXTRA_COLUMNS`; sheared and frictional runs add
:data:`SHEAR_COLUMNS`. LAMMPS runs give the contract less the contact-event columns
(:data:`EVENT_COLUMNS`) unless they tracked contacts. :data:`UNITS` maps every column to its unit
(``"-"``: dimensionless; reduced quantities are named ``*_star``); :func:`units_line` and
:func:`parse_units_line` are the units line of ``series.csv``.
"""

from __future__ import annotations

#: (name, unit, meaning) of every series column, in file order within each group.
_CONTRACT = (
    ("t", "s", "simulated time"),
    ("T_k", "m^2/s^2", "kinetic granular temperature (peculiar velocities)"),
    ("T_e", "m^2/s^2", "elastic granular temperature 2 E_el/(N m)"),
    ("T_g", "m^2/s^2", "total granular temperature T_k + T_e/3"),
    ("E_kin", "J", "peculiar kinetic energy"),
    ("E_el", "J", "elastic energy stored in normal overlaps"),
    ("n_contacts", "-", "contacts at the sampling step"),
    ("contacts_per_particle", "-", "n_contacts / N"),
    ("collision_rate", "1/s", "contacts begun per particle per second over the sampling interval"),
    ("binary_fraction", "-", "fraction of the contacts ended in the interval that stayed binary"),
    ("mean_contact_duration", "s", "mean duration of the contacts ended in the interval"),
    ("p_kin", "Pa", "kinetic pressure"),
    ("p_col", "Pa", "collisional (contact virial) pressure"),
    ("p", "Pa", "pressure p_kin + p_col"),
    ("tau_xy", "Pa", "shear stress -P_xy"),
)
_TENSOR = tuple((f"P_{c}", "Pa", f"pressure tensor component {c}") for c in ("xx", "yy", "zz", "xy", "xz", "yz"))
_SHEAR = (
    ("strain", "-", "accumulated shear strain gdot t"),
    ("T_star", "-", "reduced temperature T_k/(d gdot)^2"),
    ("p_star", "-", "reduced pressure p/(rho d^2 gdot^2)"),
    ("tau_star", "-", "reduced shear stress tau/(rho d^2 gdot^2)"),
    ("tau_over_p", "-", "stress ratio tau_xy/p"),
    ("P_xy_antisym", "Pa", "antisymmetric part (P_xy - P_yx)/2 of the contact stress"),
    ("coordination", "-", "coordination number 2 n_contacts/N"),
    ("sliding_fraction", "-", "fraction of contacts at the Coulomb limit"),
    ("T_r", "m^2/s^2", "rotational temperature"),
    ("E_rot", "J", "rotational kinetic energy"),
    ("E_el_t", "J", "elastic energy stored in tangential springs"),
    ("omega_z", "rad/s", "mean spin about z"),
    ("tDEM_over_tc", "-", "mean contact duration over t_c"),
    ("dissipation_normal", "W", "power dissipated by the normal dashpot (and, clipped, by the overlap's spring)"),
    ("dissipation_tangential", "W", "power dissipated by the tangential force below the Coulomb limit (its dashpot)"),
    ("dissipation_sliding", "W", "power dissipated at the Coulomb limit, with the spring energy of contacts that end"),
)

#: Columns that only the trajectory analysis (:mod:`sskt.analyze`) adds.
_ANALYSIS = (("phi", "-", "solid volume fraction"),)

#: The contract columns of every series (SI units).
SERIES_COLUMNS = tuple(c[0] for c in _CONTRACT)
#: The pressure-tensor components that follow them.
EXTRA_COLUMNS = tuple(c[0] for c in _TENSOR)
#: What sheared and frictional runs add.
SHEAR_COLUMNS = tuple(c[0] for c in _SHEAR)
#: Contract columns that need contact-event tracking (absent from LAMMPS runs without it).
EVENT_COLUMNS = ("collision_rate", "binary_fraction", "mean_contact_duration")
#: Unit of every column.
UNITS = {name: unit for name, unit, _ in _CONTRACT + _TENSOR + _SHEAR + _ANALYSIS}
#: One-line meaning of every column.
DESCRIPTIONS = {name: text for name, _, text in _CONTRACT + _TENSOR + _SHEAR + _ANALYSIS}

#: Start of the units line of ``series.csv`` (a comment line, right after the header row).
UNITS_PREFIX = "# units: "


def columns_for(sheared_or_frictional: bool) -> tuple[str, ...]:
    """The series columns of a run, in file order."""
    return SERIES_COLUMNS + EXTRA_COLUMNS + (SHEAR_COLUMNS if sheared_or_frictional else ())


def units_line(columns) -> str:
    """``# units: s,m^2/s^2,...``: the unit of each column, comma-separated like the header."""
    return UNITS_PREFIX + ",".join(UNITS.get(c, "?") for c in columns)


def parse_units_line(line: str, columns) -> dict[str, str] | None:
    """The units of a ``series.csv`` units line (None if ``line`` is not one)."""
    if not line.startswith(UNITS_PREFIX):
        return None
    units = line[len(UNITS_PREFIX):].strip().split(",")
    return dict(zip(columns, units)) if len(units) == len(tuple(columns)) else None


#: Units of the other quantities in ``summary.json`` (window, events, reference, run, shear).
SUMMARY_UNITS = {
    "window.t_from": "s", "window.t_to": "s", "window.n_samples": "-",
    "events.begun": "-", "events.ended": "-", "events.ended_binary": "-", "events.collision_rate": "1/s",
    "events.binary_fraction": "-", "events.mean_contact_duration": "s", "events.mean_binary_contact_duration": "s",
    "reference.t_c": "s", "reference.dt": "s", "reference.H": "-", "reference.H_exact": "-",
    "reference.tc_over_tf_KT": "-", "reference.tc_over_tf_KT_initial": "-",
    "reference.clipped_binary_contact.restitution": "-", "reference.clipped_binary_contact.duration": "s",
    "run.n_particles": "-", "run.phi": "-", "run.start_step": "-", "run.start_t": "s", "run.steps": "-", "run.wall_s": "s", "run.particle_steps_per_s": "1/s",
    "run.threads": "-", "run.list_builds": "-", "run.list_prunes": "-", "run.overflows": "-",
    "shear.shear_rate": "1/s", "shear.strain": "-", "shear.steady_after_strain": "-", "shear.mu": "-",
    "shear.k_star": "-", "shear.tDEM_over_tc": "-", "shear.net_crossings_up": "-",
}


def summary_units(columns) -> dict:
    """The ``units`` block of a summary: every series column (its ``mean`` and ``stderr``) and the
    other quantities (:data:`SUMMARY_UNITS`)."""
    return {"columns": {c: UNITS.get(c, "?") for c in columns if c != "t"}, **SUMMARY_UNITS}


def unit_of_key(key: str) -> str | None:
    """Unit of a flattened summary key (``mean.T_k``, ``stderr.p``, ``events.collision_rate``, ...)."""
    head, _, name = key.partition(".")
    if head in ("mean", "stderr"):
        return UNITS.get(name)
    return SUMMARY_UNITS.get(key)


__all__ = ["DESCRIPTIONS", "EVENT_COLUMNS", "EXTRA_COLUMNS", "SERIES_COLUMNS", "SHEAR_COLUMNS", "SUMMARY_UNITS",
           "UNITS", "UNITS_PREFIX", "columns_for", "parse_units_line", "summary_units", "unit_of_key",
           "units_line"]
