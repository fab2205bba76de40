"""Turning LAMMPS output into sskt's series columns (SI), and reading its timings.

The deck's ``fix ave/time`` file has one row per sample: step, T (LAMMPS units, unused), the kinetic
pressure tensor Σ m c c / V (6 components: xx yy zz xy xz yz), the pair (contact) virial tensor
Σ r F / V (6 components), and over the pairs in contact Σ r, Σ r² and mean r. From these, with
M = Σ m, V the box volume and (monodisperse) d the diameter:

.. math::

    E_{kin} = \\tfrac12 V\\,\\mathrm{tr}\\,P^{kin}, \\quad T_k = V\\,\\mathrm{tr}\\,P^{kin}/(3M), \\quad
    N_c = Σr / \\bar r, \\quad Σξ^2 = N_c d^2 - 2dΣr + Σr^2, \\quad
    E_{el} = \\tfrac12 k Σξ^2, \\quad T_e = 2E_{el}/M, \\quad T_g = T_k + T_e/3,

(spheres of unequal radii: Σξ² summed over each pair of sizes with its contact distance r_a + r_b,
:func:`series_from_lammps`'s ``radii``),

p_kin = tr P^kin/3, p_col = tr P^col/3, p = p_kin + p_col and τ_xy = −(P^kin_xy + P^col_xy)
(the shear stress, positive when it resists u_x = γ̇ y with γ̇ > 0). Sheared or frictional runs also
get strain γ̇t, coordination 2N_c/N, τ_xy/p, E_rot = ½ΣIω² (columns 17–20: E_rot and the mean spin
ω̄), T_r = (2E_rot − I_tot|ω̄|²)/(3M), ω̄_z and, under shear, T* = T_k/(dγ̇)², p* = p/(ρd²γ̇²),
τ* = τ_xy/(ρd²γ̇²).

LAMMPS cannot tell when a contact began or ended without per-step pair lists, so the columns
``collision_rate``, ``binary_fraction`` and ``mean_contact_duration`` are only present when the run
tracked contacts (``track_contacts``, serial Python-module runs; see :mod:`sskt.dem.lammps.run`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..run.columns import EVENT_COLUMNS, EXTRA_COLUMNS, SERIES_COLUMNS

__all__ = ["BASE_COLUMNS", "EVENT_COLUMNS", "read_ave_time", "series_from_lammps", "loop_time", "log_version",
           "log_ranks"]

#: columns every LAMMPS run gives (the built-in engine's contract minus the contact-event columns)
BASE_COLUMNS = tuple(c for c in SERIES_COLUMNS if c not in EVENT_COLUMNS) + EXTRA_COLUMNS
#: the built-in engine's column order
CONTRACT_ORDER = SERIES_COLUMNS


def read_ave_time(path: str | Path) -> np.ndarray:
    """Rows of a ``fix ave/time`` file (mode scalar), comment lines skipped; shape (rows, columns)."""
    rows = []
    with open(path) as fh:
        for line in fh:
            if line.startswith("#") or not line.strip():
                continue
            rows.append([float(x) for x in line.split()])
    return np.array(rows, dtype=float).reshape(len(rows), -1)


def series_from_lammps(raw: np.ndarray, *, dt: float, t0: float, step0: int, volume: float,
                       total_mass: float, n_particles: int, d: float, k: float, rho: float | None = None,
                       shear_rate: float = 0.0, extended: bool = False, radii=None,
                       inertia_total: float | None = None) -> dict[str, np.ndarray]:
    """The series columns (SI) from the deck's ave/time rows (module docstring).

    ``radii`` (a deck of spheres other than the case's, :func:`sskt.dem.lammps.deck.radius_species`):
    the distinct radii [m] of atom types 1, 2, ...; the rows then end with (Σr, mean r) of the pairs in
    contact in each group of :func:`sskt.dem.lammps.deck.size_pairs`, and Σξ² = Σ over pairs of sizes
    (a, b) of N_ab D_ab² − 2 D_ab Σr_ab, plus Σr², with D_ab = r_a + r_b. Their spin columns are Σ I ω,
    divided by ``inertia_total`` = Σ I [kg m²] for the I-weighted mean spin.

    ``extended`` (a sheared or frictional case) adds the shear columns that follow from these rows:
    strain, coordination, tau_over_p, E_rot, T_r, omega_z (decks that measure spins) and, under shear
    (``shear_rate`` > 0, ``rho`` given), T_star, p_star, tau_star."""
    step = raw[:, 0]
    pk = raw[:, 2:8]
    pc = raw[:, 8:14]
    rsum, r2sum, rmean = raw[:, 14], raw[:, 15], raw[:, 16]
    tr_k = pk[:, 0] + pk[:, 1] + pk[:, 2]

    def count(total, mean):
        return np.where(mean > 0, np.rint(total / np.where(mean > 0, mean, 1.0)), 0.0)

    n_c = count(rsum, rmean)
    if radii is None:
        xi2 = np.maximum(n_c * d * d - 2.0 * d * rsum + r2sum, 0.0)
    else:
        from .deck import size_pairs

        groups = size_pairs(len(radii))
        col = {gr: (raw[:, 21 + 2 * i], count(raw[:, 21 + 2 * i], raw[:, 22 + 2 * i])) for i, gr in enumerate(groups)}
        xi2 = r2sum.copy()
        for gr, (s_r, n_r) in col.items():
            if len(gr) == 2:  # the pairs of two sizes: the group of both minus each alone
                s_r = s_r - col[gr[:1]][0] - col[gr[1:]][0]
                n_r = n_r - col[gr[:1]][1] - col[gr[1:]][1]
            dist = radii[gr[0]] + radii[gr[-1]]
            xi2 += n_r * dist * dist - 2.0 * dist * s_r
        xi2 = np.maximum(xi2, 0.0)
    E_kin = 0.5 * volume * tr_k
    T_k = volume * tr_k / (3.0 * total_mass)
    E_el = 0.5 * k * xi2
    T_e = 2.0 * E_el / total_mass
    P = pk + pc
    s = {
        "t": t0 + (step - step0) * dt,
        "T_k": T_k,
        "T_e": T_e,
        "T_g": T_k + T_e / 3.0,
        "E_kin": E_kin,
        "E_el": E_el,
        "n_contacts": n_c.astype(np.int64),
        "contacts_per_particle": n_c / n_particles,
        "p_kin": tr_k / 3.0,
        "p_col": (pc[:, 0] + pc[:, 1] + pc[:, 2]) / 3.0,
        "p": (P[:, 0] + P[:, 1] + P[:, 2]) / 3.0,
        "tau_xy": -P[:, 3],
    }
    for i, name in enumerate(("P_xx", "P_yy", "P_zz", "P_xy", "P_xz", "P_yz")):
        s[name] = P[:, i]
    if extended:
        s["strain"] = shear_rate * s["t"]
        s["coordination"] = 2.0 * n_c / n_particles
        with np.errstate(invalid="ignore", divide="ignore"):
            s["tau_over_p"] = np.where(s["p"] != 0, s["tau_xy"] / np.where(s["p"] != 0, s["p"], 1.0), np.nan)
        if raw.shape[1] >= 21:  # E_rot and the mean spin (identical spheres, I = m d²/10 each)
            e_rot, spin = raw[:, 17], raw[:, 18:21]
            inertia = 0.1 * total_mass * d * d
            if radii is not None:  # the deck's Σ I ω
                inertia = float(inertia_total)
                spin = spin / inertia
            s["E_rot"] = e_rot
            s["T_r"] = (2.0 * e_rot - inertia * np.einsum("ij,ij->i", spin, spin)) / (3.0 * total_mass)
            s["omega_z"] = spin[:, 2]
        if shear_rate > 0 and rho is not None:
            scale = rho * d * d * shear_rate**2
            s["T_star"] = s["T_k"] / (d * shear_rate) ** 2
            s["p_star"] = s["p"] / scale
            s["tau_star"] = s["tau_xy"] / scale
    s["step"] = step.astype(np.int64)
    return s


_LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def loop_time(log_text: str) -> list[tuple[float, int, int, int]]:
    """(seconds, ranks, steps, atoms) of every ``run`` in a LAMMPS log (its own timer, setup excluded)."""
    return [(float(a), int(b), int(c), int(d)) for a, b, c, d in _LOOP.findall(log_text)]


_VERSION = re.compile(r"^LAMMPS \((.+)\)\s*$", re.M)
_TASKS = re.compile(r"with (\d+) MPI tasks")


def log_version(log_text: str) -> str | None:
    """The version banner of a LAMMPS log's first line ("22 Jul 2025 - Update 4"), or None."""
    m = _VERSION.search(log_text)
    return m.group(1).strip() if m else None


def log_ranks(log_text: str) -> int | None:
    """The MPI ranks a LAMMPS log reports ("... with N MPI tasks ..." or its loop time line), or None."""
    loops = loop_time(log_text)
    if loops:
        return loops[-1][1]
    m = _TASKS.findall(log_text)
    return int(m[-1]) if m else None
