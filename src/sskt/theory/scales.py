"""Derived scales of a granular state: t_c/t_f, the state or stiffness that gives it, the Haff rate,
and the reduced units of simple shear.

Every quantity here is the theory's, used by the DEM runners, the reproduction recipes and the
benchmarks alike. SI units in and out; the reduced units (T*, p*, τ*, k*) are named as such.

Conventions (conventions §3): f_KT = (12/d) φ g0 √(T_k/π) counts pair collision events per second
divided by the number of particles, t_f = 1/f_KT; t_c is the LSD binary contact time (Eq. 3.5,
:attr:`sskt.Material.contact_time`). ``g0`` defaults to Carnahan–Starling, the paper's choice for
homogeneous gases (conventions §5); pass a model's own g0(φ) (e.g. ``model.g0(phi)``) otherwise.

References: [DF] Y. Duan, Z.-G. Feng, "A new kinetic theory model of granular flows that incorporates
particle stiffness", Phys. Fluids; [Haff83] P. K. Haff, J. Fluid Mech. 134, 401 (1983);
[VL16] D. Vescovi, S. Luding, Soft Matter 12, 8616 (2016) (reduced units of simple shear).
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as v
from .closures import collision_frequency_kt


def _g0_cs(phi: float) -> float:
    """Carnahan–Starling g0 = (1 − φ/2)/(1 − φ)³ [-], unvalidated scalar form."""
    return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3


def _state(phi, g0) -> tuple[float, float]:
    """φ in (0, 1) and g0 > 0 (Carnahan–Starling at φ when None), checked, as floats."""
    phi = v.in_range("phi", phi, 0.0, 1.0, unit="[-]", scalar=True)
    return phi, (_g0_cs(phi) if g0 is None else v.positive("g0", g0, "[-]", scalar=True))


def tc_over_tf(material, phi: float, T_k: float, g0: float | None = None) -> float:
    """Ratio of the contact time to the mean free time, t_c/t_f = t_c f_KT [-] [DF, Eq. 3.14a].

    .. math:: \\frac{t_c}{t_f} = t_c\\,\\frac{12}{d}\\,\\phi\\, g_0 \\sqrt{T_k/\\pi}

    Parameters
    ----------
    material : Material
        Uses its d [m] and contact time t_c [s].
    phi : float [-]
        Solid volume fraction.
    T_k : float [m^2/s^2]
        Kinetic granular temperature.
    g0 : float [-], optional
        Radial distribution function at contact (default Carnahan–Starling at ``phi``).

    Examples
    --------
    >>> from sskt import Material
    >>> mat = Material(d=1e-3, rho=2500.0, k=1e3, e=1.0)
    >>> round(tc_over_tf(mat, 0.3, T_k_for_tc_over_tf(mat, 0.3, 0.05)), 12)
    0.05
    """
    phi, g0 = _state(phi, g0)
    T_k = v.non_negative("T_k", T_k, "[m^2/s^2]", scalar=True)
    return material.contact_time * 12.0 / material.d * phi * g0 * math.sqrt(T_k / math.pi)


def T_k_for_tc_over_tf(material, phi: float, tc_over_tf: float, g0: float | None = None) -> float:
    """Kinetic temperature T_k [m^2/s^2] at which t_c/t_f (f_KT, g0 default Carnahan–Starling) has a given value.

    The inverse of :func:`tc_over_tf` in T_k [DF, Eq. 3.14a]:

    .. math:: T_k = \\pi \\left(\\frac{t_c/t_f}{t_c\\,(12/d)\\,\\phi\\, g_0}\\right)^2

    Examples
    --------
    >>> from sskt import Material
    >>> round(T_k_for_tc_over_tf(Material(d=1e-3, rho=2500.0, k=1e3, e=1.0), 0.3, 0.05), 6)
    0.015277
    """
    phi, g0 = _state(phi, g0)
    tc_over_tf = v.positive("tc_over_tf", tc_over_tf, "[-]", scalar=True)
    ratio = tc_over_tf / (material.contact_time * 12.0 / material.d * phi * g0)
    T_k = math.pi * ratio * ratio  # a product, not **2: a Python float's ** raises OverflowError past 1e154
    if not v.SI_MIN <= T_k <= v.SI_MAX:
        raise v.ParameterError(f"tc_over_tf = {tc_over_tf:g} at phi = {phi:g} (t_c = {material.contact_time:.4g} s, "
                               f"d = {material.d:g} m) needs T_k = {T_k:.4g} m^2/s^2: must be in "
                               f"[{v.SI_MIN:g}, {v.SI_MAX:g}] m^2/s^2")
    return T_k


def k_for_tc_over_tf(material, phi: float, T_k: float, tc_over_tf: float, g0: float | None = None) -> float:
    """Normal stiffness k [N/m] at which t_c f_KT(φ, T_k) has a given value [DF, Eqs. 3.5, 3.14a].

    The inverse of :func:`tc_over_tf` in k, with the LSD contact time t_c = √(m_eff(π² + ln²e)/k):

    .. math:: k = m_{eff}\\,(\\pi^2 + \\ln^2 e)\\,\\left(\\frac{f_{KT}}{t_c/t_f}\\right)^2

    Parameters
    ----------
    material : Material
        Uses its d [m], m_eff [kg] and e [-]; its own k is not used.
    phi : float [-]
    T_k : float [m^2/s^2]
    tc_over_tf : float [-]
        The target t_c/t_f.
    g0 : float [-], optional
        Radial distribution function at contact (default Carnahan–Starling at ``phi``).

    Examples
    --------
    >>> from sskt import Material
    >>> probe = Material(d=1e-3, rho=2500.0, k=1.0, e=0.9)
    >>> k = k_for_tc_over_tf(probe, 0.2, 1e-2, 0.1)
    >>> round(tc_over_tf(Material(d=1e-3, rho=2500.0, k=k, e=0.9), 0.2, 1e-2), 12)
    0.1
    """
    phi, g0 = _state(phi, g0)
    T_k = v.positive("T_k", T_k, "[m^2/s^2]", scalar=True)
    tc_over_tf = v.positive("tc_over_tf", tc_over_tf, "[-]", scalar=True)
    t_c = tc_over_tf / float(collision_frequency_kt(material.d, phi, g0, T_k))
    with np.errstate(over="ignore", divide="ignore"):  # checked below: k outside [SI_MIN, SI_MAX] is refused
        k = float(np.float64(material.m_eff) * (math.pi**2 + math.log(material.e) ** 2) / np.float64(t_c) ** 2)
    if not v.SI_MIN <= k <= v.SI_MAX:
        raise v.ParameterError(f"tc_over_tf = {tc_over_tf:g} at phi = {phi:g}, T_k = {T_k:g} m^2/s^2 needs "
                               f"k = {k:.4g} N/m: a Material's k must be in [{v.SI_MIN:g}, {v.SI_MAX:g}] N/m")
    return k


def haff_rate(material, phi: float, T_k0: float, g0: float | None = None) -> float:
    """Haff's cooling rate, the rate of the paper's rescaled time dτ/dt [1/s] [Haff83; DF, caption of Fig. 8].

    .. math:: \\frac{d\\tau}{dt} = \\frac{8}{d}(1-e^2)\\,\\phi\\, g_0 \\sqrt{T_{k0}/\\pi}

    A hard-sphere gas then cools as T_k = T_k0 (1 + τ/2)⁻² (Haff's law, conventions §5). Zero at
    e = 1 (no cooling).

    Parameters
    ----------
    material : Material
        Uses its d [m] and e [-].
    phi : float [-]
    T_k0 : float [m^2/s^2]
        Initial kinetic temperature.
    g0 : float [-], optional
        Radial distribution function at contact (default Carnahan–Starling at ``phi``).

    Examples
    --------
    >>> from sskt import Material
    >>> round(haff_rate(Material(d=1e-3, rho=2500.0, k=1e3, e=0.99), 0.2, 2e-2), 5)
    4.46566
    """
    phi, g0 = _state(phi, g0)
    T_k0 = v.positive("T_k0", T_k0, "[m^2/s^2]", scalar=True)
    return (8.0 / material.d) * (1.0 - material.e**2) * phi * g0 * math.sqrt(T_k0 / math.pi)


# ---------------------------------------------------------------------- reduced units of simple shear


def stress_scale(rho: float, d: float, shear_rate: float) -> float:
    """Stress unit of simple shear ρ d² γ̇² [Pa] (ρ [kg/m^3], d [m], γ̇ [1/s]) [VL16]."""
    return rho * d * d * shear_rate * shear_rate


def reduced_temperature(T_k, d: float, shear_rate: float):
    """Reduced temperature T* = T_k/(d γ̇)² [-] of T_k [m^2/s^2] at diameter d [m] and shear rate γ̇ [1/s] [VL16].

    >>> reduced_temperature(4e-6, 1e-3, 2.0)
    1.0
    """
    return T_k / (d * shear_rate) ** 2


def temperature_from_reduced(T_star, d: float, shear_rate: float):
    """Kinetic temperature T_k = T* (d γ̇)² [m^2/s^2] of the reduced temperature T* [-] (d [m], γ̇ [1/s]) [VL16]."""
    return T_star * (d * shear_rate) ** 2


def reduced_pressure(p, rho: float, d: float, shear_rate: float):
    """Reduced pressure p* = p/(ρ d² γ̇²) [-] of p [Pa] (ρ [kg/m^3], d [m], γ̇ [1/s]) [VL16]."""
    return p / stress_scale(rho, d, shear_rate)


def reduced_shear_stress(tau, rho: float, d: float, shear_rate: float):
    """Reduced shear stress τ* = τ_xy/(ρ d² γ̇²) [-] of τ_xy [Pa] (ρ [kg/m^3], d [m], γ̇ [1/s]) [VL16]."""
    return tau / stress_scale(rho, d, shear_rate)


def reduced_stiffness(k: float, rho: float, d: float, shear_rate: float) -> float:
    """Reduced stiffness k* = k/(ρ d³ γ̇²) [-] of k [N/m] (ρ [kg/m^3], d [m], γ̇ [1/s]) [VL16].

    >>> round(reduced_stiffness(stiffness_from_reduced(1e4, 2500.0, 1e-3, 5.0), 2500.0, 1e-3, 5.0), 9)
    10000.0
    """
    return k / (rho * d**3 * shear_rate**2)


def stiffness_from_reduced(k_star: float, rho: float, d: float, shear_rate: float) -> float:
    """Normal stiffness k = k* ρ d³ γ̇² [N/m] of the reduced stiffness k* [-] (ρ [kg/m^3], d [m], γ̇ [1/s]) [VL16]."""
    return k_star * rho * d**3 * shear_rate**2
