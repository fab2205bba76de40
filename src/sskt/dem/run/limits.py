"""What a DEM run must pass before its first step: its length, its memory and its initial speeds.

* :data:`STEP_LIMIT` steps: a longer run is refused unless the caller says it is meant (``--yes`` on
  the command line, ``confirm=True`` in :func:`sskt.dem.run`): 10⁸ steps is days of CPU even for a
  small box, and a duration or a step count given in the wrong unit is a common mistake. More than
  :data:`MAX_STEPS` steps (where the step counter and the time t = step Δt stop being exact) are
  refused always.
* the memory estimate (:func:`memory_estimate`) must fit in the memory the machine has available
  (:func:`available_memory`); the message gives both.
* the initial temperature must be one the engine resolves: the fastest of N Maxwellian particles
  (at most q_N √T_k but for a chance of 1 %, :func:`speed_quantile`) below the engine's speed limit
  (:func:`sskt.dem.engine.guard.speed_limit`): see :func:`hottest_T_k`.
* the normal contact (and with friction the tangential spring and dashpot) must be integrated stably by the
  step where a particle has many contacts (:func:`contact_resolution`).
* typical touching pairs must not cross the neighbour list's skin in one step (:func:`check_skin`).

The first two need the machine and the caller's intent and are checked by :func:`check_run`; the
last three depend on the case alone and are part of its validation (:mod:`sskt.dem.run.case`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..._validate import ParameterError, available_memory
from ..engine.guard import (
    MANY_CONTACTS,
    check_overlaps,
    check_state,
    contact_problem,
    list_problem,
    normal_rates,
    resolves,
    speed_fix,
    speed_limit,
    tangential_rates,
)
from ..engine.partition import HIST_SPRING, cell_counts

#: Smallest tangential/normal stiffness ratio. At the Coulomb limit the spring is reset to
#: ξ_t = −(F_t + η_t v_t)/k_t (:mod:`sskt.dem.engine.friction`), so its length grows as 1/k_t while the
#: force k_t ξ_t stays bounded; below about 10⁻¹⁵⁰ its square overflows and the run ends in NaN. A spring
#: a millionth as stiff as the normal one carries no force that matters, and nothing overflows above it.
KT_OVER_KN_MIN = 1e-6
#: Steps a run may take without confirmation.
STEP_LIMIT = 100_000_000
#: Steps no run may take (2^53: the last integer a float64 step index or time holds exactly).
MAX_STEPS = 2**53


def speed_quantile(n: int) -> float:
    """q_N: the speed, in units of √T_k, that the fastest of N Maxwellian particles exceeds with a
    chance of 1 % [-].

    The speed |c|/√T_k of a Maxwellian is χ-distributed with 3 degrees of freedom; q_N solves
    P(|c| > q_N √T_k) = 0.01/N. About 4.6 at N = 100, 5.5 at 10⁴, 6.3 at 10⁶.
    """
    from scipy.stats import chi

    return float(chi(3).isf(0.01 / max(int(n), 1)))


def hottest_T_k(case) -> float:
    """The highest [initial] T_k [m^2/s^2] whose fastest particle the engine resolves (module docstring)."""
    mat = case.material_obj()
    lim = speed_limit(mat.k, mat.mass, 0.5 * mat.d, case.dt)
    return (lim / speed_quantile(case.system.n_particles)) ** 2


def check_initial_speed(case) -> str | None:
    """The problem with [initial] T_k, or None (see :func:`hottest_T_k`)."""
    T_max = hottest_T_k(case)
    T = case.initial.T_k
    if T < T_max:
        return None
    mat = case.material_obj()
    q = speed_quantile(case.system.n_particles)
    v = q * math.sqrt(T)
    lim = speed_limit(mat.k, mat.mass, 0.5 * mat.d, case.dt)
    omega0 = math.sqrt(2.0 * mat.k / mat.mass)
    fix = speed_fix(mat.k, mat.mass, 0.5 * mat.d, case.dt, k_name="[material] k")
    return (f"[initial] T_k = {T:.4g} m^2/s^2 is too hot for the stiffness and the time step: the fastest of "
            f"{case.system.n_particles} particles moves at up to {v:.4g} m/s ({q:.3g} sqrt(T_k)), above the {lim:.4g} m/s "
            f"the engine resolves (a head-on hit would overlap {v / omega0 / mat.d:.3g} d, two such particles approach "
            f"{2 * v * case.dt / mat.d:.3g} d per step; limits 1 d and 0.5 d): T_k must be below {T_max:.4g} m^2/s^2, "
            f"or raise {fix}")


#: The largest [neighbor] skin the case schema allows [d].
SKIN_MAX = 1.0


def check_skin(case) -> str | None:
    """The problem with [neighbor] skin, or None.

    A contact is carried from one list to the next only if its pair is still within the list's reach
    d + skin: a pair that touched at the last step must not separate by more than the skin in one step.
    Two touching particles one above the other separate by γ̇ (d + skin) Δt a step under shear, and a pair
    of thermal speeds by up to 2 |c| Δt; a skin below γ̇ (d + skin) Δt + 2 √(3 T_k) Δt (the root mean square
    speed at the initial T_k) is lost by typical pairs from the first steps on, and is refused. (Faster
    pairs, or a flow heated beyond its initial T_k, stop a run with the engine's own message.)
    """
    d = case.material.d
    s = case.neighbor.skin * d
    dt = case.dt
    rate = (case.flow.shear_rate or 0.0) if case.flow.kind == "shear" else 0.0
    thermal = 2.0 * math.sqrt(3.0 * case.initial.T_k) * dt
    sep = rate * (d + s) * dt + thermal  # [m] what typical touching pairs separate in one step
    if sep < s:
        return None
    grow = 1.0 - rate * dt
    need = (rate * d * dt + thermal) / grow if grow > 0 else math.inf
    sheared = f" and the shear rate {rate:.4g} 1/s" if rate else ""
    head = (f"[neighbor] skin = {case.neighbor.skin:.4g} (in d) is smaller than what two touching particles separate in "
            f"one step at the initial T_k{sheared} (Δt = {dt:.4g} s): {sep / d:.3g} d, so "
            f"contacts would leave the neighbour list while they last")
    if need <= SKIN_MAX * d:
        return f"{head}: must be more than {need / d:.3g}"
    # no skin the schema allows holds them: the step must be shorter (what pairs separate in a step is ∝ Δt)
    n_min = case.run.dt_per_contact * sep / s
    unit = 10.0 ** (math.floor(math.log10(n_min)) - 2)
    n_min = (math.floor(n_min / unit) + 1) * unit
    lower = "[flow] shear_rate or [initial] T_k" if rate else "[initial] T_k"
    return (f"{head}, and no skin up to the largest, {SKIN_MAX:g} d, holds them: at this skin [run] dt_per_contact = "
            f"{case.run.dt_per_contact:g} must be more than {n_min:.3g}, or lower {lower}")


def _largest(ok, lo: float, hi: float) -> float:
    """The largest y in [lo, hi], to a relative 10⁻⁴ and on its safe side, with ``ok(y)``: ``ok`` true at lo
    and, above some y, false (bisection in log y); ``hi`` if ``ok(hi)``."""
    if ok(hi):
        return hi
    while hi > lo * (1.0 + 1e-4):
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def _smallest_steps(ok, n: float) -> float:
    """The smallest [run] dt_per_contact m ≥ n, rounded up to 3 significant digits, with ``ok(n/m)``: ``ok(y)``
    says whether the step's rates, each proportional to Δt, are resolved when scaled by y ≤ 1."""
    m = n / _largest(ok, 1e-12, 1.0)
    unit = 10.0 ** (math.floor(math.log10(m)) - 2)
    return math.ceil(m / unit) * unit


def _floor_digits(x: float, digits: int = 4) -> float:
    """x rounded down to ``digits`` significant digits (a bound quoted in a message stays on its safe side)."""
    unit = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return math.floor(x / unit) * unit


def contact_resolution(case) -> str | None:
    """The problem with the time step or the tangential contact parameters, or None.

    The step must integrate the normal contact, and with friction the tangential spring and dashpot, stably
    where a particle has many contacts (:func:`sskt.dem.engine.guard.resolves`: at
    :data:`~sskt.dem.engine.guard.NETWORK_FACTOR` times a pair's rates). Δt = t_c/n, and t_c grows as
    √(π² + ln² e)/ω₀ for small e, so this limits n there. The tangential spring of two equal spheres oscillates
    at ω_t = √(7 k_t / (2 k)) ω₀ and its dashpot relaxes at 7 (η_t/η_n) β ω₀
    (:func:`sskt.dem.engine.guard.tangential_rates`). The message gives the smallest [run] dt_per_contact
    that works, and, for the tangential spring and dashpot, the largest ratios that do.
    """
    mat = case.material_obj()
    dt = case.dt
    n = case.run.dt_per_contact
    w, d = normal_rates(mat.k, mat.eta_n, mat.mass, dt)
    frictional = case.material.mu > 0
    r, re = case.contact.kt_over_kn, case.contact.etat_over_etan
    w_t, w_d = tangential_rates(r * mat.k, re * mat.eta_n, mat.mass, dt)

    def resolved(y: float = 1.0) -> bool:  # everything, at the step scaled by y
        if not resolves(w * y, d * y):
            return False
        return not frictional or resolves(w_t * y, w_d * y)

    if resolved():
        return None
    n_min = _smallest_steps(resolved, n)
    fix = f"the step does not integrate it stably {MANY_CONTACTS}, and a dense flow then heats itself or blows up"
    if not resolves(w, d):
        why = (" (t_c = sqrt(pi^2 + ln^2 e)/omega_0 grows as e falls, the contact's rates do not)"
               if mat.e < 0.1 else "")
        return (f"[run] dt_per_contact = {n:g} at [material] e = {mat.e:.4g} is too coarse: the step t_c/{n:g} = "
                f"{dt:.4g} s turns the normal spring {w:.3g} rad and damps {d:.3g} of a pair's relative velocity, and "
                f"{fix}: must be at least {n_min:.4g}{why}")
    at = f"at [run] dt_per_contact = {n:g} (or raise that to at least {n_min:.4g})"

    def spring(x: float) -> float:  # ω_t Δt at kt_over_kn = x
        return w_t * math.sqrt(x / r)

    if resolves(spring(KT_OVER_KN_MIN), w_d):  # a softer spring would do
        r_max = _floor_digits(_largest(lambda x: resolves(spring(x), w_d), KT_OVER_KN_MIN, r))
        return (f"[contact] kt_over_kn = {r:.4g} (tangential/normal stiffness ratio) is too stiff for the step: the "
                f"tangential spring turns {w_t:.3g} rad per step, and {fix}: must be in [{KT_OVER_KN_MIN:g}, "
                f"{r_max:.4g}] {at}")
    if resolves(w_t, 0.0):  # a weaker dashpot would do
        re_max = _floor_digits(_largest(lambda x: resolves(w_t, w_d * x / re), re * 1e-12, re))
        return (f"[contact] etat_over_etan = {re:.4g} (tangential/normal damping ratio) is too high for the step: the "
                f"tangential dashpot damps {w_d:.3g} of the contact points' sliding velocity per step, and {fix}: "
                f"must be in [0, {re_max:.4g}] {at}")
    return (f"[contact] kt_over_kn = {r:.4g} and etat_over_etan = {re:.4g} are too high for the step: the tangential "
            f"spring turns {w_t:.3g} rad and its dashpot damps {w_d:.3g} per step, and {fix}: [run] dt_per_contact = "
            f"{n:g} must be at least {n_min:.4g}, or both ratios lower")


def memory_estimate(case, state=None) -> int:
    """Bytes a built-in run of ``case`` holds at its peak (engine arrays, list, series), an estimate.

    From a given ``state`` the run holds the state's particles in the state's box: its N, box and solid
    fraction φ replace the case's.

    Per particle: about 220 B of state and scratch arrays plus 44 B per neighbour-list entry (two
    buffers of indices and two history fields, and the entry's row) and 4 B per slot of the build
    rows; friction adds spins, their half-step copy and torques (72 B per particle) and four more
    history fields (64 B per entry over the two buffers); the Lees–Edwards boundary adds nothing.
    Then 30 % for the initial packing and the state copies, plus 16 B per number of the sampled
    series (about 40 columns per sample), plus the neighbour search's cell grid: 8 B per cell of the
    grid the engine makes (:func:`sskt.dem.engine.partition.cell_counts`), up to
    :data:`~sskt.dem.engine.partition.CELLS_PER_PARTICLE` cells per particle, so up to 512 B per
    particle. A dilute gas (φ ≲ 0.02) gets the most cells the cap allows, and there the grid is the
    largest array of the run.
    """
    n = case.system.n_particles
    phi = case.system.phi
    box = np.full(3, case.box_length)
    if state is not None:
        n, box, phi = state.n, np.asarray(state.box, dtype=float), state.phi
    cut = 1.0 + case.neighbor.skin  # list cutoff in diameters
    ncell, _ = cell_counts(box, cut * case.material.d, n)
    grid = 8.0 * (float(np.prod(ncell.astype(np.float64))) + 1.0)  # the engine's cell_start
    entries = 8.0 * phi * cut**3 * 0.75
    rows = 8.0 * phi * cut**3 * 1.5 * 1.5 + 6
    per_particle = 220.0 + 44.0 * entries + 4.0 * rows
    if case.material.mu > 0:
        per_particle += 72.0 + 64.0 * entries
    n_samples = case.n_steps // max(1, case.sample_every_steps) + 2
    return int(1.3 * n * per_particle + 16.0 * 40 * n_samples + grid)


def _gib(b: float) -> str:
    return f"{b / 2**30:.3g} GiB" if b >= 2**27 else f"{b / 2**20:.3g} MiB"


def _warn_light_pairs(case, state) -> None:
    """Warn when the lightest pair of a given state has fewer than 20 steps per contact: its contact lasts
    t_c √(m_eff/(m/2)) (conventions §1), shorter than the material's t_c that sets Δt."""
    mass = np.asarray(state.mass, dtype=float)
    if mass.size == 0 or not np.isfinite(mass).all() or mass.min() <= 0:
        return
    mat = case.material_obj()
    steps = case.run.dt_per_contact * math.sqrt(0.5 * float(mass.min()) / mat.m_eff)
    if steps < 20.0:
        need = case.run.dt_per_contact * 20.0 / steps
        warnings.warn(f"given state: its lightest pair (m_eff = {0.5 * float(mass.min()):.4g} kg, the material's "
                      f"{mat.m_eff:.4g} kg) is in contact for {steps:.3g} time steps only, which resolves it "
                      f"coarsely; [run] dt_per_contact = {need:.3g} or more gives it 20", stacklevel=4)


def _warn_dropped_friction(case, state) -> None:
    """Warn when a frictionless case is given a frictional state: the tangential springs of its contacts
    (and its spins) are not taken in by the frictionless engine."""
    if case.material.mu > 0:
        return
    hist = np.asarray(state.contacts_hist, dtype=float)
    springs = (int(np.count_nonzero(np.any(hist[:, HIST_SPRING:HIST_SPRING + 3] != 0.0, axis=1)))
               if hist.ndim == 2 and hist.shape[1] > HIST_SPRING else 0)
    spins = state.omega is not None and bool(np.any(np.asarray(state.omega) != 0.0))
    if not springs and not spins:
        return
    what = " and ".join(part for part, has in ((f"the tangential springs of its {springs} contacts", springs),
                                               ("its spins", spins)) if has)
    warnings.warn(f"given state: {what} are dropped: [material] mu = 0 runs without friction (a frictionless "
                  "contact has no tangential spring and no torque)", stacklevel=4)


def check_run(case, *, confirm: bool = False, state=None, backend: str = "builtin", packing_bytes: int = 0) -> None:
    """Refuse a run that is too long (unless ``confirm``), too large for memory, or starts from a
    given ``state`` with particles (nearly) at one position or radii too large for its box's neighbour list;
    raises ParameterError. ``packing_bytes``: what
    making the initial state takes beside the run (:func:`sskt.dem.run.init.packing_grid_bytes`; 0 for a
    given state)."""
    steps = case.n_steps
    if steps > MAX_STEPS:
        raise ParameterError(
            f"[run] duration {case.duration:.4g} s is {steps:.4g} time steps of {case.dt:.4g} s: at most {MAX_STEPS:.4g} "
            "steps can be counted exactly; shorten the run")
    if steps > STEP_LIMIT and not confirm:
        raise ParameterError(
            f"[run] duration {case.duration:.4g} s is {steps:,} time steps of {case.dt:.4g} s, more than the "
            f"{STEP_LIMIT:,} a run takes without confirmation: pass --yes (confirm=True in Python) if this is meant, "
            "or shorten [run] duration (strain) or lower [run] dt_per_contact")
    if state is not None:
        _warn_light_pairs(case, state)
        _warn_dropped_friction(case, state)
        if int(state.step) + steps > MAX_STEPS:
            raise ParameterError(f"given state: its step {int(state.step)} plus the case's {steps} steps is more "
                                 f"than the {MAX_STEPS:.4g} steps that can be counted exactly")
        shear_rate = case.flow.shear_rate if case.flow.kind == "shear" else 0.0
        check_state(state, case.k, case.dt, shear_rate=shear_rate or 0.0, what="given state")
        check_overlaps(state, what="given state", shear_rate=shear_rate or 0.0)
        problem = list_problem(state.box, float(state.radius.max()), case.neighbor.skin * case.material.d,
                               what="given state")
        if problem:
            raise ParameterError(problem)
        if backend == "builtin":  # the engine's own check, for the state's lightest pair, before any file
            from .stepper import contact_laws

            mat = case.material_obj()
            params, friction = contact_laws(case)
            m_min = float(np.min(state.mass))
            problem = contact_problem(params, friction, m_min, case.dt)
            if problem:
                n_min = _smallest_steps(lambda y: contact_problem(params, friction, m_min, case.dt * y) is None,
                                        case.run.dt_per_contact)
                raise ParameterError(f"given state: its lightest pair (m_eff = {0.5 * m_min:.4g} kg, the material's "
                                     f"{mat.m_eff:.4g} kg): {problem} ([run] dt_per_contact = "
                                     f"{case.run.dt_per_contact:g} must be at least {n_min:.4g} for it)")
    if backend == "builtin":
        check_memory(case, state, packing_bytes)


def check_memory(case, state=None, packing_bytes: int = 0, what: str = "the given state") -> None:
    """Refuse a built-in run whose :func:`memory_estimate` (of ``state``, ``what``, or of the case's
    particles) plus ``packing_bytes`` exceeds the memory available; raises ParameterError."""
    grid = packing_bytes
    need = memory_estimate(case, state) + grid
    have = available_memory()
    if have is not None and need > have:
        packing = (f"; the initial packing's cell grid alone {_gib(grid)}, ∝ n_particles/phi at [system] phi = "
                   f"{case.system.phi:g}" if grid > 0.5 * need else "")
        who = (f"{what}'s N = {state.n}" if state is not None else
               f"[system] n_particles = {case.system.n_particles}")
        raise ParameterError(
            f"the run needs about {_gib(need)} of memory ({who}, "
            f"{case.n_steps // max(1, case.sample_every_steps) + 1} samples{packing}) but {_gib(have)} are "
            "available: use fewer particles, a denser gas or sample less often")
