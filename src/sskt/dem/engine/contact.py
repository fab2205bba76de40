"""The normal contact law, written once: linear spring–dashpot (LSD), conventions §1.

A contact law maps (overlap ξ [m], overlap rate ξ̇ [m/s], parameters) to the normal force
magnitude on the pair (positive = repulsive) and the elastic energy stored in the contact. Every
kernel (force loop, measurements, tests) evaluates contacts through :func:`lsd_normal`.

.. math:: F_n = k\\,\\xi + \\eta_n\\,\\dot\\xi , \\qquad E_{el} = \\tfrac12 k \\xi^2

with η_n from (k, e) as in :attr:`sskt.Material.eta_n`. By default F_n is *not* clipped, so a
binary contact lasts exactly t_c and restitutes exactly e. With ``clip_attractive`` the force is
set to max(F_n, 0): the contact ends slightly earlier and the restitution is slightly higher than e.
"""

from __future__ import annotations

from dataclasses import dataclass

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
        Normal dashpot coefficient.
    clip_attractive : bool
        Clip the (attractive) negative normal force to zero.
    """

    k: float
    eta_n: float
    clip_attractive: bool = False

    @classmethod
    def from_material(cls, material: Material, clip_attractive: bool = False) -> "ContactParams":
        """LSD parameters of identical spheres of ``material`` (η_n from k and e, Eq. 3.4)."""
        return cls(k=material.k, eta_n=material.eta_n, clip_attractive=bool(clip_attractive))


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
