"""What the built-in engines refuse to start from, and the speeds at which they stop.

The engines integrate linear spring–dashpot contacts with a fixed time step Δt. They can represent a
state only if

* its arrays fit together (:func:`check_arrays`): one row per particle in each, distinct particle ids, and a
  contact history of distinct pairs of distinct particles with finite values;
* every position lies in the box [0, L) and every position, velocity and carried force is finite;
* the fastest particle (peculiar speed v_max, streaming part removed under shear) is resolved:

  - a head-on hit of a particle at rest overlaps it by at most v_max/ω₀ (ω₀ = √(k/m_eff), undamped);
    this must stay below the smallest contact distance d_min = 2 r_min, or the centres pass through
    each other and the contact pushes them on instead of apart;
  - two such particles approach by 2 v_max Δt in one step, which must stay below d_min/2, or a pair can
    step over a contact it never sees.

:func:`speed_limit` is that bound; :func:`check_state` applies it (and the rest) to a state before the
first step (a :class:`~sskt.ParameterError`), :func:`too_fast` to the velocities reached during a
run (the engine raises its EngineError: a state that heated beyond it, e.g. through an instability,
stops with one clear line rather than corrupting memory). The periodic box is wrapped by any number of box
lengths (:func:`sskt.dem.engine.space.wrap`), so even an unresolved step cannot write outside an array.

The contact itself must be integrated stably by the step, not only a binary one but a particle with many
contacts (:func:`resolves`): the step of :mod:`sskt.dem.engine.simulate` is explicit in the dashpot, and a
mode whose damping rate times Δt approaches 1 grows instead of decaying. A particle's contacts add their
stiffness and damping; in the densest packing of equal spheres (fcc, 12 contacts) the fastest vibration
has :data:`NETWORK_FACTOR` times a pair's k/m_eff and η/m_eff. Because Δt = t_c/n and t_c grows as
√(π² + ln² e)/ω₀ for small e while ω₀ and the damping rate do not, this is what limits n at small e
(about e < 2·10⁻³ at n = 50 frictionless, e < 0.03 with friction): there a run at a too coarse step heats
itself (a dense shear flow at e = 10⁻⁵, n = 50: T* = 0.63 against 0.28 at n = 200) or blows up.
"""

from __future__ import annotations

import math

import numpy as np

from ..._validate import ParameterError
from .contact import pair_damping

#: Largest overlap of a head-on hit at the fastest speed, as a fraction of d_min (centres meet at 1).
OVERLAP_LIMIT = 1.0
#: Largest approach of two particles in one step, as a fraction of d_min.
STEP_LIMIT = 0.5


def speed_limit(k: float, mass_min: float, radius_min: float, dt: float) -> float:
    """Largest peculiar speed [m/s] the engine resolves (module docstring).

    .. math:: v_{lim} = \\min\\big(d_{min}\\,\\omega_0,\\; d_{min}/(4\\Delta t)\\big),
              \\qquad \\omega_0 = \\sqrt{2k/m_{min}}

    Parameters
    ----------
    k : float [N/m]
        Normal stiffness.
    mass_min, radius_min : float [kg], [m]
        Smallest particle mass and radius (ω₀ of the lightest pair, contact distance 2 r_min).
    dt : float [s]
        Time step.
    """
    return min(_speed_limits(k, mass_min, radius_min, dt))


def _speed_limits(k: float, mass_min: float, radius_min: float, dt: float) -> tuple[float, float]:
    """The two terms of :func:`speed_limit` [m/s]: the overlap of a head-on hit, the approach per step."""
    d_min = 2.0 * radius_min
    omega0 = math.sqrt(2.0 * k / mass_min)
    return OVERLAP_LIMIT * d_min * omega0, STEP_LIMIT * d_min / (2.0 * dt)


def speed_fix(k: float, mass_min: float, radius_min: float, dt: float, k_name: str = "k") -> str:
    """What raises :func:`speed_limit`: k, and a finer step too where the approach per step is the term that
    binds (the overlap of a head-on hit changes with k only)."""
    overlap, step = _speed_limits(k, mass_min, radius_min, dt)
    return f"[run] dt_per_contact or {k_name}" if step < overlap else k_name


#: The fastest mode of a contact network in units of one pair's k/m_eff and η/m_eff: that of the densest
#: packing of equal spheres (fcc, 12 contacts a particle), whose dynamical matrix with central springs k
#: has the largest eigenvalue 8k/m against a pair's 2k/m (twice the frequency, four times the damping rate).
NETWORK_FACTOR = 4.0


def _amplification(w: float, d: float) -> np.ndarray:
    """The matrix that advances one contact mode by a step of :mod:`sskt.dem.engine.simulate` (module docstring).

    The mode ẍ = −ω² x − γ ẋ, with w = ω Δt and d = γ Δt, in the scaled variables (x, Δt v(t − Δt/2),
    Δt² a): the kick v ← v + Δt a, the elongation advanced by Δt v (the normal overlap, from the drifted
    positions; the tangential spring, by the half-step contact-point velocity,
    :mod:`sskt.dem.engine.friction`), and the dashpot acting on the predicted velocity v_p = v + ½Δt a.
    The normal and the tangential contact are therefore the same scheme, each at its own rates.
    """
    return np.array([[1.0, 1.0, 1.0], [0.0, 1.0, 1.0], [-w * w, -w * w - d, -w * w - 1.5 * d]])


def step_is_stable(w: float, d: float) -> bool:
    """Whether the step integrates the mode of angular frequency w/Δt and damping rate d/Δt [-] without
    growth: the spectral radius of :func:`_amplification` is at most 1 (within rounding; undamped, the
    leapfrog is stable for w < 2)."""
    if not (math.isfinite(w) and math.isfinite(d)):
        return False
    return float(np.abs(np.linalg.eigvals(_amplification(w, d))).max()) <= 1.0 + 1e-9


#: How a refusal names the condition :func:`resolves` checks.
MANY_CONTACTS = (f"where a particle has many contacts ({math.sqrt(NETWORK_FACTOR):g} times the frequency and "
                 f"{NETWORK_FACTOR:g} times the damping rate of a pair)")


def resolves(w: float, d: float) -> bool:
    """Whether the step integrates a contact of pair rates ω Δt = ``w``, (η/m) Δt = ``d`` [-] stably also
    where a particle has many contacts: at the square root of :data:`NETWORK_FACTOR` times the frequency and
    :data:`NETWORK_FACTOR` times the damping rate (:func:`step_is_stable`)."""
    return step_is_stable(math.sqrt(NETWORK_FACTOR) * w, NETWORK_FACTOR * d)


def normal_rates(k: float, eta_n: float, mass_min: float, dt: float) -> tuple[float, float]:
    """ω₀ Δt of the normal spring and η_n Δt/m_eff of its dashpot [-] for the lightest pair (m_eff = m/2)."""
    m_eff = 0.5 * mass_min
    return math.sqrt(k / m_eff) * dt, eta_n / m_eff * dt


def tangential_rates(k_t: float, eta_t: float, mass_min: float, dt: float) -> tuple[float, float]:
    """ω_t Δt of the tangential spring and η_t Δt/m_t of its dashpot [-] for the lightest pair.

    With rotation the contact point of two equal spheres has the effective mass m_t = (2/7) m_eff
    (m_eff = m/2), so ω_t = √(k_t/m_t); the step must resolve both (:func:`resolves`; an infinite k_t
    makes every force NaN).
    """
    m_t = (2.0 / 7.0) * 0.5 * mass_min
    return math.sqrt(k_t / m_t) * dt, eta_t / m_t * dt


def contact_problem(params, friction, mass_min: float, dt: float) -> str | None:
    """What the engine cannot integrate in the contact parameters (non-finite or negative values, a
    normal or tangential spring and dashpot the step does not resolve, :func:`resolves`), or None."""
    values = {"k": params.k, "eta_n": params.eta_n}
    if friction is not None:
        values.update(mu=friction.mu, k_t=friction.k_t, eta_t=friction.eta_t)
    for name, val in values.items():
        if not (math.isfinite(val) and val >= 0.0):
            return f"contact parameter {name} = {val!r} must be finite and >= 0"
    scale, _ = pair_damping(params, [mass_min])  # the lightest pair's dashpots, scaled to its reduced mass
    w, d = normal_rates(params.k, params.eta_n * scale, mass_min, dt)
    if not resolves(w, d):
        return (f"the normal contact k = {params.k:.4g} N/m, eta_n = {params.eta_n * scale:.4g} kg/s turns {w:.3g} rad and its "
                f"dashpot damps {d:.3g} of a pair's relative velocity per step of {dt:.4g} s: the step does not integrate "
                f"it stably {MANY_CONTACTS}; lower the time step")
    if friction is not None and friction.mu > 0:
        w_t, w_d = tangential_rates(friction.k_t, friction.eta_t * scale, mass_min, dt)
        if not resolves(w_t, w_d):
            return (f"the tangential spring k_t = {friction.k_t:.4g} N/m turns {w_t:.3g} rad and its dashpot "
                    f"eta_t = {friction.eta_t * scale:.4g} kg/s damps {w_d:.3g} per step of {dt:.4g} s: the step does not "
                    f"integrate them stably {MANY_CONTACTS}; lower k_t or eta_t or the time step")
    return None


def _why(v: float, k: float, mass_min: float, radius_min: float, dt: float) -> str:
    d_min = 2.0 * radius_min
    omega0 = math.sqrt(2.0 * k / mass_min)
    return (f"a head-on hit would overlap {v / omega0 / d_min:.3g} d (limit {OVERLAP_LIMIT:g} d) and two such "
            f"particles approach {2.0 * v * dt / d_min:.3g} d per step (limit {STEP_LIMIT:g} d)")


def _peculiar_speeds(x: np.ndarray, v: np.ndarray, shear_rate: float, box: np.ndarray) -> np.ndarray:
    if shear_rate:
        c = np.array(v, dtype=np.float64, copy=True)
        c[:, 0] -= shear_rate * (x[:, 1] - 0.5 * float(box[1]))
    else:
        c = v
    return np.sqrt(np.einsum("ij,ij->i", c, c))


def check_arrays(state, what: str = "initial state") -> None:
    """Refuse a state whose arrays do not fit together (module docstring); raises ParameterError.

    Every per-particle array has one row per particle, the ids are distinct, and the contact history
    names distinct pairs (i, j) of particles 0 <= i, j < N, i != j, each with finite values in at least
    the frictionless fields (:data:`sskt.dem.engine.partition.HIST_FIELDS`).
    """
    from .partition import HIST_FIELDS

    n = state.n
    if np.shape(state.x) != (n, 3):
        raise ParameterError(f"{what}: x has shape {np.shape(state.x)}, not (N, 3) (one row per particle)")
    for name in ("v", "v_half", "force", "omega", "omega_half", "torque"):
        arr = getattr(state, name, None)
        if arr is not None and np.shape(arr) != (n, 3):
            raise ParameterError(f"{what}: {name} has shape {np.shape(arr)}, not ({n}, 3) (one row per particle)")
    for name in ("radius", "mass", "ids", "n_touching"):
        arr = getattr(state, name)
        if np.shape(arr) != (n,):
            raise ParameterError(f"{what}: {name} has shape {np.shape(arr)}, not ({n},) (one entry per particle)")
    if np.any(state.n_touching < 0):
        raise ParameterError(f"{what}: n_touching holds a negative contact count ({int(state.n_touching.min())})")
    ids = np.sort(state.ids)
    same = ids[1:] == ids[:-1]
    if same.any():
        raise ParameterError(f"{what}: particle id {int(ids[1:][same][0])} is given to more than one particle "
                             "(ids must be distinct)")
    ij, hist = state.contacts_ij, state.contacts_hist
    m = ij.shape[0]
    if hist.shape[0] != m or hist.shape[1] < HIST_FIELDS:
        raise ParameterError(f"{what}: contacts_hist has shape {hist.shape}, not ({m}, >= {HIST_FIELDS}) "
                             f"(one row per pair of contacts_ij)")
    if not m:
        return
    bad = (ij < 0) | (ij >= n)
    if bad.any():
        r = int(np.argmax(bad.any(axis=1)))
        raise ParameterError(f"{what}: contacts_ij row {r} names particle {ij[r].tolist()} outside 0..{n - 1}")
    if np.any(ij[:, 0] == ij[:, 1]):
        r = int(np.argmax(ij[:, 0] == ij[:, 1]))
        raise ParameterError(f"{what}: contacts_ij row {r} pairs particle {int(ij[r, 0])} with itself")
    pairs = np.sort(ij, axis=1)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    dup = np.all(pairs[order][1:] == pairs[order][:-1], axis=1)
    if dup.any():
        r = int(order[1:][dup][0])
        raise ParameterError(f"{what}: contacts_ij names the pair {ij[r].tolist()} more than once")
    finite = np.isfinite(hist).all(axis=1)
    if not finite.all():
        r = int(np.argmin(finite))
        raise ParameterError(f"{what}: contacts_hist row {r} (pair {ij[r].tolist()}) is not finite "
                             f"({hist[r].tolist()})")


def check_state(state, k: float, dt: float, *, shear_rate: float = 0.0, what: str = "initial state") -> None:
    """Refuse a state the engine cannot integrate (module docstring); raises ParameterError.

    Parameters
    ----------
    state : State
    k : float [N/m]
        Normal stiffness.
    dt : float [s]
        Time step.
    shear_rate : float [1/s]
        Imposed shear rate (its streaming velocity is not peculiar).
    what : str
        How the message names the state.
    """
    check_arrays(state, what)
    if not (np.isfinite(state.t) and state.t >= 0.0) or state.step < 0:
        raise ParameterError(f"{what}: its time t = {state.t!r} s and step = {state.step!r} must be finite and >= 0")
    box = state.box
    if not np.all(np.isfinite(box)) or np.any(box <= 0):
        raise ParameterError(f"{what}: box edges must be finite and > 0 m, got {box.tolist()}")
    for name in ("x", "v", "v_half", "force", "omega", "omega_half", "torque"):
        arr = getattr(state, name, None)
        if arr is None:
            continue
        bad = ~np.isfinite(arr).all(axis=-1)
        if bad.any():
            i = int(np.argmax(bad))
            raise ParameterError(f"{what}: {name} of particle {int(state.ids[i])} is not finite "
                                 f"({np.asarray(arr[i]).tolist()}); every {name} must be a finite number")
    outside = ((state.x < 0.0) | (state.x >= box)).any(axis=1)
    if outside.any():
        i = int(np.argmax(outside))
        raise ParameterError(f"{what}: particle {int(state.ids[i])} at {state.x[i].tolist()} m lies outside the box "
                             f"[0, L) with L = {box.tolist()} m; positions must be wrapped into the box")
    if not (np.isfinite(state.radius).all() and np.isfinite(state.mass).all()):
        raise ParameterError(f"{what}: radius and mass must be finite")
    speeds = _peculiar_speeds(state.x, state.v, shear_rate, box)
    i = int(np.argmax(speeds))
    vmax = float(speeds[i])
    r_min, m_min = float(state.radius.min()), float(state.mass.min())
    lim = speed_limit(k, m_min, r_min, dt)
    if not vmax < lim:
        raise ParameterError(
            f"{what}: particle {int(state.ids[i])} moves at {vmax:.4g} m/s, faster than the {lim:.4g} m/s that the "
            f"stiffness k = {k:.4g} N/m and the time step dt = {dt:.4g} s resolve: {_why(vmax, k, m_min, r_min, dt)}; "
            f"lower the velocities ([initial] T_k) or raise {speed_fix(k, m_min, r_min, dt)}")


def _separations(state, pairs: np.ndarray, offset: float) -> np.ndarray:
    """Minimum-image separations x_i − x_j [m] of ``pairs``: Lees–Edwards with image offset ``offset``
    [m] (the image one box up is shifted by +offset in x), the plain periodic cube when it is 0."""
    box = np.asarray(state.box, dtype=np.float64)
    d = state.x[pairs[:, 0]] - state.x[pairs[:, 1]]
    ny = np.rint(d[:, 1] / box[1])
    d[:, 1] -= box[1] * ny
    d[:, 0] -= ny * offset
    d -= box * np.rint(d / box) * np.array([1.0, 0.0, 1.0])
    return d


def coincident_pairs(state, fraction: float = 0.5, offset: float = 0.0) -> np.ndarray:
    """Pairs (i, j) (indices into the state) whose centres are closer than ``fraction`` (r_i + r_j).

    A k-d tree over the periodic box (O(N log N)); for states given by a user, where two particles at
    one position (no contact normal) or nearly so (an overlap no LSD contact represents) are mistakes.
    ``offset`` [m] is the Lees–Edwards image offset δ of a sheared state
    (:func:`sskt.dem.engine.lees_edwards.image_offset`): the box above is shifted by δ in x, so the
    tree holds the rows of particles near y = 0 and y = L_y copied, shifted, across that boundary.
    """
    from scipy.spatial import cKDTree

    box = np.asarray(state.box, dtype=np.float64)
    x = np.asarray(state.x, dtype=np.float64)
    n = len(x)
    r_max = float(state.radius.max())
    reach = 2.0 * r_max * fraction
    if offset and reach < box[1]:
        lo = np.nonzero(x[:, 1] < reach)[0]
        hi = np.nonzero(x[:, 1] >= box[1] - reach)[0]
        shift = np.array([offset, box[1], 0.0])
        pts = np.concatenate([x, x[lo] + shift, x[hi] - shift])
        pts[:, 0] = np.mod(pts[:, 0], box[0])
        pts[pts[:, 0] >= box[0], 0] = 0.0
        pts[:, 1] += box[1]  # rows −1, 0, +1 in [0, 3 L_y): no wrap in y within reach
        index = np.concatenate([np.arange(n), lo, hi])
        tree = cKDTree(pts, boxsize=np.array([box[0], 3.0 * box[1], box[2]]))
        raw = tree.query_pairs(reach, output_type="ndarray").reshape(-1, 2)
        pairs = np.sort(index[raw], axis=1)
        pairs = np.unique(pairs[pairs[:, 0] != pairs[:, 1]], axis=0)
    else:
        tree = cKDTree(x, boxsize=box)
        pairs = tree.query_pairs(reach, output_type="ndarray")
    if pairs.size == 0:
        return pairs.reshape(0, 2)
    d = _separations(state, pairs, offset)
    dist = np.sqrt(np.einsum("ij,ij->i", d, d))
    close = dist < fraction * (state.radius[pairs[:, 0]] + state.radius[pairs[:, 1]])
    return pairs[close]


def check_overlaps(state, what: str = "given state", shear_rate: float = 0.0) -> None:
    """Refuse a state with two particles (nearly) at one position; raises ParameterError.

    Under shear (``shear_rate`` [1/s] > 0) distances are Lees–Edwards minimum images with the image
    offset of the state's time t."""
    offset = 0.0
    if shear_rate:
        from .lees_edwards import image_offset

        offset = image_offset(shear_rate, np.asarray(state.box, dtype=float), float(getattr(state, "t", 0.0) or 0.0))
    pairs = coincident_pairs(state, offset=offset)
    if pairs.size:
        i, j = (int(p) for p in pairs[0])
        d = _separations(state, pairs[:1], offset)[0]
        dist = float(np.sqrt(d @ d))
        kind = "at the same position" if dist == 0.0 else f"{dist:.4g} m apart"
        raise ParameterError(
            f"{what}: particles {int(state.ids[i])} and {int(state.ids[j])} are {kind} (contact distance "
            f"{state.radius[i] + state.radius[j]:.4g} m; {len(pairs)} such pair(s)): centres must be more than half a "
            "contact distance apart")


def list_problem(box: np.ndarray, radius_max: float, skin: float, what: str = "state") -> str | None:
    """What keeps the neighbour list from holding a state's pairs, or None.

    The list's cutoff is r_cut = 2 r_max + skin (the largest contact distance plus the skin), and a pair
    must meet one image of its partner only: every box edge must exceed 2 r_cut.

    Parameters
    ----------
    box : (3,) float [m]
        Box edges.
    radius_max : float [m]
        Largest particle radius.
    skin : float [m]
        Verlet skin.
    what : str
        How the message names the state.
    """
    rcut = 2.0 * float(radius_max) + float(skin)
    edge = float(np.min(box))
    if rcut < 0.5 * edge:
        return None
    largest = 0.5 * (0.5 * edge - float(skin))
    fits = f"below {largest:.4g} m" if largest > 0 else "of no size: the skin alone is too large for the box"
    return (f"{what}: its largest radius {radius_max:.4g} m and the skin {skin:.4g} m ([neighbor] skin) make a "
            f"neighbour-list cutoff 2 r_max + skin = {rcut:.4g} m, and the smallest box edge {edge:.4g} m must "
            f"exceed twice that: radii must be {fits} in this box (or the box larger)")


def too_fast(step: int, k: float, dt: float, radius: np.ndarray, mass: np.ndarray, vmax: float) -> str | None:
    """The message that stops a run whose fastest particle (peculiar speed ``vmax`` [m/s] after step
    ``step``) moves faster than the step resolves, or None. The engine raises it as its EngineError."""
    r_min, m_min = float(radius.min()), float(mass.min())
    lim = speed_limit(k, m_min, r_min, dt)
    if vmax < lim:
        return None
    return (f"step {step}: a particle moves at {vmax:.4g} m/s, faster than the {lim:.4g} m/s that k = {k:.4g} N/m "
            f"and dt = {dt:.4g} s resolve ({_why(vmax, k, m_min, r_min, dt)}): the run went unstable or heated "
            "beyond what the contact model represents; raise [run] dt_per_contact or k, or lower the energy input")
