"""The tangential contact law, written once: linear spring with Coulomb limit and a dashpot (MFiX defaults).

For a contact with unit normal n (from j to i), normal force magnitude F_n and relative velocity of
the contact points

.. math:: v_c = (v_i - v_j) - (r_i \\omega_i + r_j \\omega_j) \\times n,\\qquad v_t = v_c - (v_c\\cdot n)\\,n

the tangential spring displacement ξ_t (contact history, per pair) is first turned into the current
tangent plane (projected, its length kept), then advanced and used (Cundall & Strack 1979, as LAMMPS'
``gran/hooke/history``):

.. math::

    \\xi_t \\leftarrow \\xi_t + u_t\\,\\Delta t,\\qquad F_t = -k_t\\,\\xi_t - \\eta_t\\,v_t,\\qquad
    |F_t| > \\mu |F_n| \\Rightarrow F_t \\leftarrow \\mu|F_n|\\,\\frac{F_t}{|F_t|},\\;
    \\xi_t \\leftarrow -\\frac{F_t + \\eta_t v_t}{k_t}

with k_t = (2/7) k and η_t = ½ η_n by default (``[contact] kt_over_kn``, ``etat_over_etan``). The two
velocities are those of the normal contact's step (:mod:`sskt.dem.engine.simulate`): the spring is
advanced by u_t, the contact-point velocity of the half-step velocities v(t − Δt/2), ω(t − Δt/2) that
moved the particles in the step (as the normal overlap follows from the drifted positions), and the
dashpot acts on v_t, that of the predicted full-step velocities, as the normal dashpot does. The
tangential contact is then integrated to second order in Δt like the normal one, and with the same
stability limits; a spring advanced by v_t instead leads by half a step, an extra damping k_t Δt/2
that made the tangential restitution of a sticking collision 5 % too small at Δt = t_c/50. In the step
a contact begins, the spring is advanced by u_t over the part of the step since the overlap crossed zero
(the interpolated crossing that also times the contact), not over the whole step: a whole step starts
the spring as if the contact had begun up to a step earlier, an error of first order in Δt in the
tangential restitution of a sticking collision (2 % too large at e = 0.25 and Δt = t_c/50, averaged over
where in a step the contact begins).
With a Coulomb limit of zero (μ = 0, or F_n = 0) the spring holds nothing: F_t = 0 and ξ_t = 0.

F_t is the tangential force on i; the torque on i is (−r_i n) × F_t and on j (−r_j n) × F_t. The
elastic energy of the tangential spring is ½ k_t |ξ_t|². With μ = 0 the force and torques are exactly
zero, so a frictional run with μ = 0 is the frictionless run bit for bit.

Energy dissipated in one step: the work the particles lose to the tangential force, −F_t·v_t Δt,
less what the spring stores, ½ k_t (|ξ_t,new|² − |ξ_t,old|²) (the old spring after its turn into the
tangent plane, which keeps its length). It is counted as tangential dashpot loss in a step below the
Coulomb limit and as sliding loss in a step at it; when a contact ends, the energy left in its spring
is lost with it and is counted as sliding too (:mod:`sskt.dem.engine.simulate`). With the normal
dashpot's η_n ξ̇² Δt this closes the energy balance of a binary frictional collision to ~10⁻³ at
Δt = t_c/50, converging as Δt² (kinetic and rotational energy lost against the tallies).

Moment of inertia of a solid sphere: I = m d²/10 (:func:`sphere_inertia`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ...theory.material import Material


def sphere_inertia(mass: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Moment of inertia I = (2/5) m r² = m d²/10 [kg m²] of solid spheres."""
    return 0.4 * np.asarray(mass) * np.asarray(radius) ** 2


@dataclass(frozen=True)
class FrictionParams:
    """Tangential contact parameters, captured once per run.

    Parameters
    ----------
    mu : float [-]
        Coulomb friction coefficient.
    k_t : float [N/m]
        Tangential spring stiffness (default (2/7) k).
    eta_t : float [kg/s]
        Tangential dashpot coefficient (default ½ η_n).
    """

    mu: float
    k_t: float
    eta_t: float

    @classmethod
    def from_material(cls, material: Material, kt_over_kn: float = 2.0 / 7.0,
                      etat_over_etan: float = 0.5) -> "FrictionParams":
        """MFiX defaults k_t = (2/7) k, η_t = ½ η_n unless the ratios are given."""
        return cls(mu=float(material.mu), k_t=kt_over_kn * material.k, eta_t=etat_over_etan * material.eta_n)


@njit(inline="always", cache=True)
def tangential_force(s0, s1, s2, u0, u1, u2, vt0, vt1, vt2, n0, n1, n2, fn, k_t, eta_t, mu, dt, dt_spring):
    """Advance one contact's tangential spring and return its force.

    Parameters
    ----------
    s0, s1, s2 : float [m]
        Spring displacement from the last step (any plane; it is turned into the tangent plane).
    u0, u1, u2 : float [m/s]
        Tangential relative velocity of the contact points (i minus j) from the half-step velocities,
        in the tangent plane: the spring's increment is u Δt.
    vt0, vt1, vt2 : float [m/s]
        The same from the predicted full-step velocities: the dashpot's velocity.
    n0, n1, n2 : float
        Unit normal from j to i.
    fn : float [N]
        Normal force magnitude (its absolute value sets the Coulomb limit).
    k_t, eta_t, mu, dt : float
        Tangential stiffness [N/m], damping [kg/s], friction [-], time step [s].
    dt_spring : float [s]
        The time the spring is advanced by, u Δt_spring: Δt, or in the step a contact begins the part of
        the step since its overlap crossed zero.

    Returns
    -------
    (s0, s1, s2, f0, f1, f2, sliding, dissipated_dashpot, dissipated_sliding)
        New spring [m], tangential force on i [N], 1.0 if at the Coulomb limit, and the energy [J]
        dissipated in this step (module docstring): all of it below the limit in the first, at the
        limit in the second.
    """
    # turn the old spring into the current tangent plane, keeping its length
    sn = s0 * n0 + s1 * n1 + s2 * n2
    old2 = s0 * s0 + s1 * s1 + s2 * s2
    p0 = s0 - sn * n0
    p1 = s1 - sn * n1
    p2 = s2 - sn * n2
    new2 = p0 * p0 + p1 * p1 + p2 * p2
    if new2 > 0.0:
        scale = math.sqrt(old2 / new2)
        p0 *= scale
        p1 *= scale
        p2 *= scale
    turned2 = p0 * p0 + p1 * p1 + p2 * p2  # the stored energy before this step is ½ k_t turned2
    p0 += u0 * dt_spring
    p1 += u1 * dt_spring
    p2 += u2 * dt_spring
    f0 = -k_t * p0 - eta_t * vt0
    f1 = -k_t * p1 - eta_t * vt1
    f2 = -k_t * p2 - eta_t * vt2
    ft2 = f0 * f0 + f1 * f1 + f2 * f2
    limit = mu * abs(fn)
    sliding = 0.0
    if ft2 > limit * limit:
        sliding = 1.0
        if limit > 0.0:
            r = limit / math.sqrt(ft2)
            f0 *= r
            f1 *= r
            f2 *= r
            if k_t > 0.0:
                p0 = -(f0 + eta_t * vt0) / k_t
                p1 = -(f1 + eta_t * vt1) / k_t
                p2 = -(f2 + eta_t * vt2) / k_t
        else:  # no friction to hold a spring
            f0 = f1 = f2 = 0.0
            p0 = p1 = p2 = 0.0
    loss = -(f0 * vt0 + f1 * vt1 + f2 * vt2) * dt - 0.5 * k_t * (p0 * p0 + p1 * p1 + p2 * p2 - turned2)
    return p0, p1, p2, f0, f1, f2, sliding, (1.0 - sliding) * loss, sliding * loss
