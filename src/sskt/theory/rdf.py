"""Radial distribution functions at contact, g0(φ).

Every function takes the solid fraction φ [-] (scalar or array), checks it lies inside the
function's range of definition and raises :class:`sskt.ParameterError` otherwise — never a NaN,
an infinity or a negative g0. The registry :data:`RDFS` maps names to functions, and
:func:`get` turns a name (or a callable) plus parameters into a ready ``g0(phi)`` callable.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import _validate as v

#: Random close packing of monodisperse frictionless spheres, the usual φ_c default.
PHI_RCP = 0.64
#: Freezing point of the hard-sphere fluid, where Carnahan–Starling stops being accurate.
PHI_FREEZE = 0.49


def _cs(phi):
    return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3


def _phi(phi, high: float, what: str):
    return v.in_range("phi", phi, 0.0, high, unit=f"[-] ({what})")


def carnahan_starling(phi):
    """Carnahan–Starling radial distribution function at contact [1]_.

    .. math:: g_0 = \\frac{1 - \\phi/2}{(1-\\phi)^3}

    Parameters
    ----------
    phi : float or array [-]
        Solid volume fraction, 0 < φ < 0.64.

    Returns
    -------
    g0 : float or array [-]

    Notes
    -----
    Accurate for the hard-sphere fluid below freezing, φ < 0.49; it stays finite up to φ = 1 and
    so misses the divergence at random close packing. Accepted up to φ = 0.64 (beyond it no
    disordered packing exists). Used by the paper for homogeneous cooling (conventions §5).

    Examples
    --------
    >>> round(carnahan_starling(0.49), 6)   # conventions §10
    5.691627

    References
    ----------
    .. [1] N. F. Carnahan, K. E. Starling, "Equation of state for nonattracting rigid spheres",
       J. Chem. Phys. 51, 635 (1969).
    """
    p = _phi(phi, PHI_RCP, "Carnahan-Starling: 0 < phi < 0.64")
    return v.scalar_or_array(_cs(p))


def torquato(phi, phi_f: float = PHI_FREEZE, phi_c: float = PHI_RCP):
    """Torquato's radial distribution function at contact [1]_.

    .. math::
        g_0 = \\begin{cases} \\dfrac{1-\\phi/2}{(1-\\phi)^3} & \\phi \\le \\phi_f \\\\[4pt]
              \\dfrac{1-\\phi_f/2}{(1-\\phi_f)^3}\\,\\dfrac{\\phi_c-\\phi_f}{\\phi_c-\\phi} & \\phi_f < \\phi < \\phi_c
              \\end{cases}

    Parameters
    ----------
    phi : float or array [-]
        Solid volume fraction, 0 < φ < φ_c.
    phi_f : float [-]
        Freezing point where the dense branch starts (default 0.49).
    phi_c : float [-]
        Packing fraction at which g0 diverges (default 0.64; conventions §7 makes it an input).

    Examples
    --------
    >>> round(torquato(0.3), 6) == round(carnahan_starling(0.3), 6)
    True
    >>> round(torquato(0.6), 4)
    21.3436

    References
    ----------
    .. [1] S. Torquato, "Nearest-neighbor statistics for packings of hard spheres and disks",
       Phys. Rev. E 51, 3170 (1995).
    """
    phi_c = v.in_range("phi_c", phi_c, 0.0, 1.0, scalar=True)
    phi_f = v.in_range("phi_f", phi_f, 0.0, phi_c, unit="(must be below phi_c)", scalar=True)
    p = _phi(phi, phi_c, f"Torquato: 0 < phi < phi_c = {phi_c:g}")
    dense = _cs(phi_f) * (phi_c - phi_f) / (phi_c - np.maximum(p, phi_f))
    return v.scalar_or_array(np.where(p <= phi_f, _cs(p), dense))


def chialvo_sundaresan(phi, phi_c: float = 0.634):
    """Chialvo & Sundaresan's radial distribution function for (frictional) spheres [1]_.

    .. math:: g_{0} = \\frac{1-\\phi/2}{(1-\\phi)^3} + \\frac{0.58\\,\\phi^2}{(\\phi_c - \\phi)^{3/2}}

    Parameters
    ----------
    phi : float or array [-]
        Solid volume fraction, 0 < φ < φ_c.
    phi_c : float [-]
        Friction-dependent jamming fraction φ_c(μ); 0.634 for frictionless spheres
        (conventions §8 lists commonly quoted values for μ > 0).

    Examples
    --------
    >>> round(chialvo_sundaresan(0.6, 0.634), 3)
    44.243

    References
    ----------
    .. [1] S. Chialvo, S. Sundaresan, "A modified kinetic theory for frictional granular flows in
       dense and dilute regimes", Phys. Fluids 25, 070603 (2013).
    """
    phi_c = v.in_range("phi_c", phi_c, 0.0, 1.0, scalar=True)
    p = _phi(phi, phi_c, f"Chialvo-Sundaresan: 0 < phi < phi_c = {phi_c:g}")
    return v.scalar_or_array(_cs(p) + 0.58 * p**2 / (phi_c - p) ** 1.5)


def lun_savage(phi, phi_max: float = PHI_RCP):
    """Lun & Savage's radial distribution function [1]_.

    .. math:: g_0 = \\left(1 - \\frac{\\phi}{\\phi_{max}}\\right)^{-2.5\\,\\phi_{max}}

    Parameters
    ----------
    phi : float or array [-]
        Solid volume fraction, 0 < φ < φ_max.
    phi_max : float [-]
        Maximum packing (default 0.64).

    Notes
    -----
    Its virial expansion starts 1 + 2.5φ, the exact second virial coefficient; less accurate
    than Carnahan–Starling at moderate φ.

    Examples
    --------
    >>> round(lun_savage(0.3), 4)
    2.7512

    References
    ----------
    .. [1] C. K. K. Lun, S. B. Savage, "The effects of an impact velocity dependent coefficient
       of restitution on stresses developed by sheared granular materials", Acta Mech. 63, 15 (1986).
    """
    phi_max = v.in_range("phi_max", phi_max, 0.0, 1.0, scalar=True)
    p = _phi(phi, phi_max, f"Lun-Savage: 0 < phi < phi_max = {phi_max:g}")
    return v.scalar_or_array((1.0 - p / phi_max) ** (-2.5 * phi_max))


def ma_ahmadi(phi, phi_max: float = 0.64356):
    """Ma & Ahmadi's radial distribution function [1]_.

    .. math:: g_0 = \\frac{1 + 2.5\\phi + 4.5904\\phi^2 + 4.515439\\phi^3}
                         {\\left[1 - (\\phi/\\phi_{max})^3\\right]^{0.67802}}

    Parameters
    ----------
    phi : float or array [-]
        Solid volume fraction, 0 < φ < φ_max.
    phi_max : float [-]
        Maximum packing (default 0.64356, the fit's value).

    Examples
    --------
    >>> round(ma_ahmadi(0.3), 4)
    2.4567

    References
    ----------
    .. [1] D. Ma, G. Ahmadi, "An equation of state for dense rigid sphere gases",
       J. Chem. Phys. 84, 3449 (1986).
    """
    phi_max = v.in_range("phi_max", phi_max, 0.0, 1.0, scalar=True)
    p = _phi(phi, phi_max, f"Ma-Ahmadi: 0 < phi < phi_max = {phi_max:g}")
    num = 1.0 + 2.5 * p + 4.5904 * p**2 + 4.515439 * p**3
    return v.scalar_or_array(num / (1.0 - (p / phi_max) ** 3) ** 0.67802)


def sinclair_jackson(phi, phi_max: float = PHI_RCP):
    """Sinclair & Jackson's (Bagnold-type) radial distribution function [1]_.

    .. math:: g_0 = \\left[1 - (\\phi/\\phi_{max})^{1/3}\\right]^{-1}

    Parameters
    ----------
    phi : float or array [-]
        Solid volume fraction, 0 < φ < φ_max.
    phi_max : float [-]
        Maximum packing (default 0.64).

    Notes
    -----
    A common choice in two-fluid codes (MFiX, Fluent); it tends to 1 as φ → 0 but rises far too
    quickly in dilute flow (g0(0.01) ≈ 1.33).

    Examples
    --------
    >>> round(sinclair_jackson(0.3), 4)
    4.4804

    References
    ----------
    .. [1] J. L. Sinclair, R. Jackson, "Gas-particle flow in a vertical pipe with particle-particle
       interactions", AIChE J. 35, 1473 (1989).
    """
    phi_max = v.in_range("phi_max", phi_max, 0.0, 1.0, scalar=True)
    p = _phi(phi, phi_max, f"Sinclair-Jackson: 0 < phi < phi_max = {phi_max:g}")
    return v.scalar_or_array(1.0 / (1.0 - (p / phi_max) ** (1.0 / 3.0)))


@dataclass(frozen=True)
class RDFInfo:
    """Registry entry: the function, its tunable parameters and its validity note."""

    function: Callable
    parameters: tuple[str, ...]
    validity: str


#: name → registry entry. Names are what the CLI and case files accept.
RDFS: dict[str, RDFInfo] = {
    "carnahan-starling": RDFInfo(carnahan_starling, (), "accurate for phi < 0.49"),
    "torquato": RDFInfo(torquato, ("phi_f", "phi_c"), "0 < phi < phi_c (default 0.64)"),
    "chialvo-sundaresan": RDFInfo(chialvo_sundaresan, ("phi_c",), "0 < phi < phi_c(mu) (default 0.634)"),
    "lun-savage": RDFInfo(lun_savage, ("phi_max",), "0 < phi < phi_max (default 0.64)"),
    "ma-ahmadi": RDFInfo(ma_ahmadi, ("phi_max",), "0 < phi < phi_max (default 0.64356)"),
    "sinclair-jackson": RDFInfo(sinclair_jackson, ("phi_max",), "0 < phi < phi_max (default 0.64)"),
}


def get(rdf="torquato", **params) -> Callable:
    """Return a ``g0(phi)`` callable from a registry name (with parameters) or a callable.

    >>> g0 = get("torquato", phi_c=0.634)
    >>> round(g0(0.6), 3)
    24.106

    An unknown name or parameter raises :class:`sskt.ParameterError` listing the valid ones.
    """
    if callable(rdf):
        return functools.partial(rdf, **params) if params else rdf
    name = str(rdf).lower().replace("_", "-")
    if name not in RDFS:
        raise v.ParameterError(f"rdf = {rdf!r} is unknown: choose one of {', '.join(RDFS)}")
    info = RDFS[name]
    unknown = set(params) - set(info.parameters)
    if unknown:
        allowed = ", ".join(info.parameters) or "none"
        raise v.ParameterError(f"rdf {name!r} has no parameter {', '.join(sorted(unknown))} (allowed: {allowed})")
    if not params:
        return info.function
    return functools.partial(info.function, **params)
