"""The normal contact law, written once: linear spring–dashpot (LSD), conventions §1.

A contact law maps (overlap ξ [m], overlap rate ξ̇ [m/s], parameters) to the normal force
magnitude on the pair (positive = repulsive) and the elastic energy stored in the contact. Every
kernel (force loop, measurements, tests) evaluates contacts through :func:`lsd_normal`.

.. math:: F_n = k\\,\\xi + \\eta_n\\,\\dot\\xi , \\qquad E_{el} = \\tfrac12 k \\xi^2

with η_n from (k, e) as in :attr:`sskt.Material.eta_n` for the material's pair of identical spheres and,
for a pair of other reduced mass, scaled to it (:func:`pair_damping`, conventions §1). By default F_n is *not* clipped, so a
binary contact lasts exactly t_c and restitutes exactly e. With ``clip_attractive`` the force is
set to max(F_n, 0): the force ends where it reaches 0, before the overlap does, and the contact
restitutes more than e, by a margin that grows as e falls (:func:`clipped_binary_collision`: 0.718 at
e = 0.7, 0.47 at e = 0.4, 0.25 at e = 0.1), and overlaps a little less than t_c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ...theory.material import Material


@dataclass(frozen=True)
class ContactParams:
    """Parameters of the LSD normal contact, captured once per run.

    Parameters
    ----------
    k : float [N/m]
        Normal spring stiffness.
    eta_n : float [kg/s]
        Normal dashpot coefficient of a pair of reduced mass ``m_eff``.
    clip_attractive : bool
        Clip the (attractive) negative normal force to zero.
    m_eff : float or None [kg]
        The reduced mass ``eta_n`` is given for. A pair of other reduced mass m gets
        η_n √(m/m_eff): the same damping ratio β = η/(2√(k m)), so every pair restitutes the same e
        (:func:`pair_damping_scale`). None: ``eta_n`` for every pair.
    """

    k: float
    eta_n: float
    clip_attractive: bool = False
    m_eff: float | None = None

    @classmethod
    def from_material(cls, material: Material, clip_attractive: bool = False) -> "ContactParams":
        """LSD parameters of ``material`` (η_n from k and e for its pair of identical spheres, Eq. 3.4;
        other pairs with the same damping ratio)."""
        return cls(k=material.k, eta_n=material.eta_n, clip_attractive=bool(clip_attractive), m_eff=material.m_eff)


def pair_damping(params: ContactParams, mass) -> tuple[float, float]:
    """How the kernels scale the dashpots (η_n, and η_t with it) of a run whose particles have the masses
    ``mass`` [kg]: (scale, g). With ``g`` = 0 every pair's dashpots are ``scale`` times the given ones
    (particles of one mass; scale exactly 1 for the mass ``params.m_eff`` is given for); with g > 0 a
    pair's scale is :func:`pair_damping_scale` (g, 1/m_i, 1/m_j), so that every pair has the damping
    ratio, restitution and contact duration (in units of its own √(m/k)) of the material's pair."""
    mass = np.asarray(mass, dtype=float)
    if params.m_eff is None or mass.size == 0:
        return 1.0, 0.0
    lo, hi = float(mass.min()), float(mass.max())
    if lo == hi:
        m_pair = 0.5 * lo
        return (1.0 if m_pair == params.m_eff else math.sqrt(m_pair / params.m_eff)), 0.0
    return 1.0, 1.0 / params.m_eff


@njit(inline="always", cache=True)
def pair_damping_scale(g: float, inv_mi: float, inv_mj: float) -> float:
    """√(m/m_eff) for a pair of reduced mass m = 1/(1/m_i + 1/m_j), with g = 1/m_eff [1/kg]: the factor on
    the material pair's η_n (and η_t) that keeps the pair's damping ratio β = η/(2√(k m))."""
    return math.sqrt(g / (inv_mi + inv_mj))


@njit(inline="always", cache=True)
def lsd_normal(xi: float, xi_dot: float, k: float, eta_n: float, clip: bool) -> tuple[float, float]:
    """Normal force magnitude F_n [N] (repulsive > 0) and elastic energy E [J] of one contact.

    Parameters
    ----------
    xi : float [m]
        Overlap r_i + r_j − |x_i − x_j| (> 0 in contact).
    xi_dot : float [m/s]
        Rate of overlap, −(v_i − v_j)·n with n = (x_i − x_j)/|x_i − x_j|.
    k, eta_n : float [N/m], [kg/s]
        Spring stiffness and dashpot coefficient.
    clip : bool
        If true, return max(F_n, 0).
    """
    fn = k * xi + eta_n * xi_dot
    if clip and fn < 0.0:
        fn = 0.0
    return fn, 0.5 * k * xi * xi


def clipped_binary_collision(e: float) -> tuple[float, float]:
    """Restitution [-] and duration over t_c [-] of a binary contact whose dashpot force is clipped to
    F_n ≥ 0 (``clip_attractive``), for the η_n that gives restitution ``e`` unclipped.

    In units ω₀ = √(k/m_eff) = 1 the overlap obeys ξ̈ = −max(ξ + 2ζ ξ̇, 0), ζ = |ln e|/√(π² + ln² e), from
    ξ = 0, ξ̇ = 1 (integrated with :func:`scipy.integrate.solve_ivp`, rtol 1e-12). The force reaches zero
    while the spheres still overlap, by ξ = −2ζ ξ̇; they leave with the speed they have then, and overlap
    for 2ζ more (free flight): the duration returned is that of the overlap, which is what the engine
    counts as the contact. e = 1 gives (1, 1).
    """
    from scipy.integrate import solve_ivp

    if e >= 1.0:
        return 1.0, 1.0
    ln_e = math.log(e)
    zeta = -ln_e / math.sqrt(math.pi**2 + ln_e**2)

    def force(_t, u):
        return u[0] + 2.0 * zeta * u[1]

    force.terminal = True
    force.direction = -1.0
    sol = solve_ivp(lambda t, u: [u[1], -max(force(t, u), 0.0)], (0.0, 4.0 * math.pi), [0.0, 1.0], events=force,
                    rtol=1e-12, atol=1e-14, max_step=0.01)
    t_end = float(sol.t_events[0][0])
    speed = float(sol.y_events[0][0][1])
    return -speed, (t_end + 2.0 * zeta) * math.sqrt(1.0 - zeta * zeta) / math.pi
