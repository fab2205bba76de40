"""Closure functions of Table 1 of Duan & Feng, one small function per quantity.

Each function uses the paper's symbols, broadcasts over NumPy arrays and does no validation
(the model classes in :mod:`sskt.theory.models` validate their inputs once and then call these).
Conventions (conventions §3): f_KT is the number of *pair* collision events per second divided
by the number of particles, t_f = 1/f_KT; the Enskog single-particle frequency is twice that.

References used throughout:

- [DF] Y. Duan, Z.-G. Feng, "A new kinetic theory model of granular flows that incorporates
  particle stiffness", Phys. Fluids.
- [BJ15] D. Berzi, J. T. Jenkins, "Steady shearing flows of deformable, inelastic spheres",
  Soft Matter 11, 4799 (2015).
- [GD99] V. Garzó, J. W. Dufty, "Dense fluid transport for inelastic hard spheres",
  Phys. Rev. E 59, 5895 (1999).
- [CS13] S. Chialvo, S. Sundaresan, Phys. Fluids 25, 070603 (2013).
"""

from __future__ import annotations

import numpy as np

SQRT_PI = float(np.sqrt(np.pi))


def collision_frequency_kt(d, phi, g0, T_k):
    """Hard-sphere collision frequency per particle, the paper's convention [DF, Eq. 3.14a].

    .. math:: f_{KT} = t_f^{-1} = \\frac{12}{d}\\,\\phi\\, g_0 \\sqrt{T_k/\\pi}

    Parameters
    ----------
    d : float [m]
    phi : float or array [-]
    g0 : float or array [-]
    T_k : float or array [m^2/s^2]

    Returns
    -------
    f_KT : float or array [1/s]

    Examples
    --------
    >>> round(float(collision_frequency_kt(1e-3, 0.3, 2.0, 1e-2)), 4)
    406.2165
    """
    return (12.0 / d) * phi * g0 * np.sqrt(T_k / np.pi)


def enskog_frequency(d, phi, g0, T_k):
    """Enskog frequency with which *one* particle is hit, 2 f_KT [BJ15; conventions §3].

    .. math:: t_{f,BJ}^{-1} = \\frac{24}{d}\\,\\phi\\, g_0 \\sqrt{T_k/\\pi}

    Parameters
    ----------
    d : float [m]
    phi, g0 : float or array [-]
    T_k : float or array [m^2/s^2]

    Returns
    -------
    float or array [1/s]
    """
    return (24.0 / d) * phi * g0 * np.sqrt(T_k / np.pi)


def contact_time_bj(d, rho, k):
    """Berzi & Jenkins' fitted contact duration [BJ15; DF, Table 1].

    .. math:: t_{c,BJ} = \\frac{d}{5}\\left(\\frac{\\rho\\pi d}{4k}\\right)^{1/2}

    Parameters
    ----------
    d : float [m]
    rho : float [kg/m^3]
    k : float [N/m]

    Returns
    -------
    t_c,BJ : float [s]
        About 0.11 of the LSD contact time at e = 0.7 (conventions §6).

    Examples
    --------
    >>> round(float(contact_time_bj(1e-3, 2500.0, 1e3)) * 1e6, 4)
    8.8623
    """
    return (d / 5.0) * np.sqrt(rho * np.pi * d / (4.0 * k))


def frequency_ratio_sskt(phi, tc_tf):
    """SSKT reduced collision frequency [DF, Eq. 3.21].

    .. math:: \\frac{f}{f_{KT}} = \\frac{1}{1 + (1-\\phi)\\, t_c/t_f}

    Parameters
    ----------
    phi : float or array [-]
    tc_tf : float or array [-]
        t_c/t_f with the LSD contact time and the paper's t_f.

    Examples
    --------
    >>> round(float(frequency_ratio_sskt(0.3, 0.2)), 6)
    0.877193
    """
    return 1.0 / (1.0 + (1.0 - phi) * tc_tf)


def frequency_ratio_bj(tc_tf_bj):
    """Berzi & Jenkins' reduced collision frequency [BJ15; DF, Table 1].

    .. math:: \\frac{f}{f_{KT}} = \\frac{1}{1 + t_{c,BJ}/t_{f,BJ}}

    with t_c,BJ from :func:`contact_time_bj` and t_f,BJ from :func:`enskog_frequency`.

    Parameters
    ----------
    tc_tf_bj : float or array [-]
        t_c,BJ/t_f,BJ.

    Returns
    -------
    f/f_KT : float or array [-]
    """
    return 1.0 / (1.0 + tc_tf_bj)


def elastic_temperature(H, tc_tf, T_k):
    """Elastic granular temperature [DF, Eq. 3.18 and Table 1].

    .. math:: T_e = H\\,\\frac{t_c}{t_f}\\,T_k = K H T_k^{3/2}

    Parameters
    ----------
    H : float [-]
        Elastic-energy factor (printed or exact, conventions §2).
    tc_tf : float or array [-]
    T_k : float or array [m^2/s^2]

    Returns
    -------
    T_e : float or array [m^2/s^2]
    """
    return H * tc_tf * T_k


def dissipation_rate(d, rho, phi, g0, e, T_k):
    """Collisional dissipation rate of fluctuation energy for hard spheres [DF, Eq. 3.13].

    .. math:: \\Gamma = \\frac{12}{d\\sqrt{\\pi}}\\,\\rho\\,\\phi^2 g_0 (1-e^2)\\, T_k^{3/2}

    Parameters
    ----------
    d : float [m]
    rho : float [kg/m^3]
    phi, g0, e : float or array [-]
    T_k : float or array [m^2/s^2]

    Returns
    -------
    Gamma : float or array [W/m^3] = [kg/(m s^3)]
    """
    return 12.0 / (d * SQRT_PI) * rho * phi**2 * g0 * (1.0 - e * e) * T_k**1.5


def kinetic_pressure(rho, phi, T_k):
    """Kinetic (streaming) pressure, p_kin = ρ φ T_k [Pa] [DF, Table 1]; not frequency-corrected.
    ρ [kg/m^3], φ [-], T_k [m^2/s^2]."""
    return rho * phi * T_k


def collisional_pressure(rho, phi, g0, e, T_k):
    """Collisional pressure of hard spheres [DF, Table 1; BJ15 Eq. 25].

    .. math:: p_{col} = 2\\rho(1+e)\\phi^2 g_0 T_k

    Parameters
    ----------
    rho : float [kg/m^3]
    phi, g0, e : float or array [-]
    T_k : float or array [m^2/s^2]

    Returns
    -------
    float or array [Pa]
    """
    return 2.0 * rho * (1.0 + e) * phi**2 * g0 * T_k


def shear_stress(d, rho, phi, g0, J, T_k, shear_rate):
    """Shear stress of hard spheres [DF, Table 1; BJ15 Eq. 26].

    .. math:: \\tau = \\frac{8}{5}\\rho d \\phi^2 g_0 J \\sqrt{T_k/\\pi}\\,\\dot\\gamma

    Parameters
    ----------
    d : float [m]
    rho : float [kg/m^3]
    phi, g0, J : float or array [-]
    T_k : float or array [m^2/s^2]
    shear_rate : float or array [1/s]

    Returns
    -------
    float or array [Pa]
    """
    return 1.6 * rho * d * phi**2 * g0 * J * np.sqrt(T_k / np.pi) * shear_rate


def J_dense(e):
    """Dense-limit viscosity factor J∞(e) of Table 1 [DF; conventions §6].

    .. math:: J = \\frac{1+e}{2} + \\frac{\\pi(1+e)^2(3e-1)}{96 - 24(1-e)^2 - 20(1-e^2)}

    e [-] (float or array) is the normal restitution; J [-] is returned.

    Examples
    --------
    >>> round(float(J_dense(0.7)), 6)   # conventions §10
    0.969406
    """
    return 0.5 * (1.0 + e) + np.pi * (1.0 + e) ** 2 * (3.0 * e - 1.0) / (
        96.0 - 24.0 * (1.0 - e) ** 2 - 20.0 * (1.0 - e * e)
    )


def J_garzo_dufty(e, G):
    """Full Garzó–Dufty viscosity factor J(e, G = φ g0), kinetic part included [GD99; conventions §6].

    .. math:: J = \\frac{1+e}{2} + \\frac{\\pi}{32}\\,
              \\frac{[5 + 2(1+e)(3e-1)G]\\,[5 + 4(1+e)G]}{[24 - 6(1-e)^2 - 5(1-e^2)]\\,G^2}

    Tends to :func:`J_dense` as G → ∞. e [-] and G = φ g0 [-] (floats or arrays); J [-] is returned.

    Examples
    --------
    >>> round(float(J_garzo_dufty(0.7, 1e9)), 6)
    0.969406
    """
    return 0.5 * (1.0 + e) + _garzo_dufty_kinetic(e, G) / (G * G)


def _garzo_dufty_kinetic(e, G):
    """G² times the kinetic part of :func:`J_garzo_dufty`:
    (π/32)[5 + 2(1+e)(3e−1)G][5 + 4(1+e)G]/[24 − 6(1−e)² − 5(1−e²)] [-]."""
    num = (5.0 + 2.0 * (1.0 + e) * (3.0 * e - 1.0) * G) * (5.0 + 4.0 * (1.0 + e) * G)
    return (np.pi / 32.0) * num / (24.0 - 6.0 * (1.0 - e) ** 2 - 5.0 * (1.0 - e * e))


def shear_stress_garzo_dufty(d, rho, phi, g0, e, T_k, shear_rate):
    """Shear stress of hard spheres with the full Garzó–Dufty J [GD99; DF, Table 1; conventions §6].

    :func:`shear_stress` with J = :func:`J_garzo_dufty` (e, G = φ g0), the product φ² g0 J formed with
    φ² g0 / G² = 1/g0, so that it stays finite as φ → 0, where J ∝ 1/G² overflows:

    .. math:: \\tau = \\frac{8}{5}\\rho d\\sqrt{T_k/\\pi}\\,\\dot\\gamma\\,\\Big[\\frac{1+e}{2}\\phi^2 g_0
              + \\frac{\\pi}{32}\\,\\frac{[5 + 2(1+e)(3e-1)G]\\,[5 + 4(1+e)G]}{[24 - 6(1-e)^2 - 5(1-e^2)]\\,g_0}\\Big]

    Its dilute limit is the kinetic (Chapman–Enskog) shear stress,
    (8/5)(π/32) 25/[24 − 6(1−e)² − 5(1−e²)] ρ d √(T_k/π) γ̇.

    Parameters
    ----------
    d : float [m]
    rho : float [kg/m^3]
    phi, g0, e : float or array [-]
    T_k : float or array [m^2/s^2]
    shear_rate : float or array [1/s]

    Returns
    -------
    float or array [Pa]
    """
    kinetic = _garzo_dufty_kinetic(e, phi * g0) / g0  # φ² g0 × the kinetic part of J, as φ² g0 / G² = 1/g0
    return 1.6 * rho * d * (0.5 * (1.0 + e) * phi**2 * g0 + kinetic) * np.sqrt(T_k / np.pi) * shear_rate


def binary_fraction(tc_tf):
    """Probability that a collision is binary, P = exp(−2 t_c/t_f) [-] of t_c/t_f [-] [DF, Eq. 3.19; conventions §9]."""
    return np.exp(-2.0 * tc_tf)


def effective_restitution(e, mu):
    """Chialvo–Sundaresan effective restitution for frictional dissipation [CS13; conventions §8].

    .. math:: e_{eff} = e - \\tfrac{3}{2}\\mu\\,e^{-3\\mu}

    e [-] and μ [-] (floats or arrays); e_eff [-] is returned.

    Examples
    --------
    >>> round(float(effective_restitution(0.7, 0.5)), 6)
    0.532652
    """
    return e - 1.5 * mu * np.exp(-3.0 * mu)


def steady_shear_temperature(J, e, ell=1.0):
    """Reduced steady simple-shear temperature from Γ/ℓ = τγ̇ [conventions §7].

    .. math:: T^* = \\frac{T_k}{(d\\dot\\gamma)^2} = \\frac{2 J \\ell}{15(1-e^2)}

    (f/f_KT cancels, so it holds for every model of Table 1.) Undefined at e = 1. J [-], e [-] and
    ℓ = L/d [-] (floats or arrays); T* [-] is returned.

    Examples
    --------
    >>> round(float(steady_shear_temperature(J_dense(0.7), 0.7)), 6)   # conventions §10
    0.253439
    """
    return 2.0 * J * ell / (15.0 * (1.0 - e * e))
