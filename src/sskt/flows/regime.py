"""Frictional regime maps from T_e/T_k (paper §IV.A, Fig. 6).

For steady simple shear of frictional spheres the paper uses Chialvo & Sundaresan's (2013)
modifications (conventions §8):

.. math::
    g_{0,\\mu} = \\frac{1-\\phi/2}{(1-\\phi)^3} + \\frac{0.58\\,\\phi^2}{(\\phi_c(\\mu)-\\phi)^{3/2}},\\qquad
    T^* = \\max\\Big[\\frac{2J}{15(1-e_{eff}^2)},\\; \\frac{0.06}{\\sqrt{\\phi_c(\\mu)-\\phi}}\\Big],\\qquad
    e_{eff} = e - \\tfrac32\\mu e^{-3\\mu},

and the ratio of elastic to kinetic temperature is SSKT's T_e/T_k = H t_c/t_f, which in reduced
variables is (conventions §8)

.. math:: \\frac{T_e}{T_k} = 2\\sqrt{3}\\,H\\phi g_0\\sqrt{\\frac{T^*(\\pi^2 + \\ln^2 e)}{k^*}},
          \\qquad\\text{so the contour } T_e/T_k = c \\text{ is }
          k^* = \\frac{12 H^2\\phi^2 g_0^2 T^*(\\pi^2+\\ln^2 e)}{c^2}.

The grid is evaluated through :class:`sskt.theory.models.SSKT` (one material per k*, d = ρ = γ̇ = 1), and
the contours are found twice — from the grid (interpolation of ln(T_e/T_k) along ln k* at each φ,
and, optionally, matplotlib's marching squares) and from the closed form above — so the two
computations check each other.

Choices (stated here because the paper leaves them implicit):

- e in H, in t_c (the ln²e) and in J is the *particle's* normal restitution e: it sets the LSD
  contact (duration and the damped overlap that H averages). e_eff only replaces e in the
  dissipation, i.e. in the first branch of T*.
- J is the dense-limit J∞(e) of Table 1 (the model default).
- φ_c(μ) defaults are :data:`PHI_C_DEFAULTS` (commonly quoted, not verified here; override them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as v
from ..theory import closures as c
from ..theory import rdf as rdf_module
from ..theory.material import Material
from ..theory.models import SSKT

#: Friction coefficient μ → φ_c(μ) used by default (conventions §8: commonly quoted values,
#: unverified here; φ_c(0) ≈ 0.634). Other μ are interpolated linearly in μ (constant beyond 1).
PHI_C_DEFAULTS: dict[float, float] = {0.0: 0.634, 0.1: 0.61, 0.5: 0.587, 1.0: 0.58}

#: The contour levels the paper draws (blue, green, red).
LEVELS = (0.1, 0.2, 0.5)


def phi_c_default(mu: float) -> float:
    """Default jamming fraction φ_c(μ) [-] from :data:`PHI_C_DEFAULTS` (linear in μ between entries).

    Examples
    --------
    >>> phi_c_default(0.5), phi_c_default(2.0)
    (0.587, 0.58)
    """
    mu = v.non_negative("mu", mu, scalar=True)
    keys = sorted(PHI_C_DEFAULTS)
    return float(np.interp(mu, keys, [PHI_C_DEFAULTS[k] for k in keys]))


def shear_temperature_cs(phi, e, mu, phi_c):
    """Chialvo–Sundaresan steady-shear temperature T* = T_k/(dγ̇)² [-] (conventions §8).

    .. math:: T^* = \\max\\Big[\\frac{2J_\\infty(e)}{15(1-e_{eff}^2)},\\; \\frac{0.06}{\\sqrt{\\phi_c-\\phi}}\\Big]

    Examples
    --------
    >>> round(float(shear_temperature_cs(0.3, 0.7, 0.0, 0.634)), 6)   # collisional branch: conventions §10
    0.253439
    """
    phi = np.asarray(v.in_range("phi", phi, 0.0, phi_c), dtype=float)
    e_eff = c.effective_restitution(e, mu)
    if not np.all((e_eff > -1.0) & (e_eff < 1.0)):
        raise v.ParameterError(f"effective restitution e_eff = {e_eff:.6g} must be in (-1, 1) (e = 1 and mu = 0 has no steady state)")
    collisional = 2.0 * c.J_dense(e) / (15.0 * (1.0 - e_eff**2))
    return v.scalar_or_array(np.maximum(collisional, 0.06 / np.sqrt(phi_c - phi)))


def contour_closed_form(phi, level, e, mu, phi_c, H: str = "paper"):
    """k* on the contour T_e/T_k = c, in closed form [-] (conventions §8).

    .. math:: k^* = \\frac{12 H^2 \\phi^2 g_0^2\\, T^* (\\pi^2 + \\ln^2 e)}{c^2}

    Examples
    --------
    >>> round(float(contour_closed_form(0.5, 0.2, 0.7, 0.5, 0.587)), 1)
    20438.3
    """
    level = v.positive("level", level, scalar=True)
    if H not in ("paper", "exact"):
        raise v.ParameterError(f"H = {H!r} is unknown: choose one of paper, exact")
    mat = Material(d=1.0, rho=1.0, k=1.0, e=e, mu=mu)
    Hval = mat.H if H == "paper" else mat.H_exact
    g0 = np.asarray(rdf_module.chialvo_sundaresan(phi, phi_c), dtype=float)
    T = np.asarray(shear_temperature_cs(phi, e, mu, phi_c), dtype=float)
    ln_e = np.log(e)
    try:
        level2 = level**2
    except OverflowError:  # a Python float's ** raises past c ≈ 1e154: then k* = 0, below every grid of k*
        level2 = math.inf
    # below c ≈ 1e-154 the square underflows to 0: k* = inf, above every grid of k* (no division warning)
    with np.errstate(divide="ignore"):
        return v.scalar_or_array(12.0 * Hval**2 * np.asarray(phi) ** 2 * g0**2 * T * (np.pi**2 + ln_e**2) / level2)


@dataclass
class RegimeMap:
    """T_e/T_k on a (φ, k*) grid for one μ, with its contour lines.

    ``ratio[i, j]`` is T_e/T_k at ``phi[i]``, ``k_star[j]``. ``contours[c]`` has arrays
    ``phi``, ``k_star_grid`` (from the grid; NaN where the level is off the k* range),
    ``k_star_closed`` (closed form) and ``rel_diff``.
    """

    mu: float
    e: float
    e_eff: float
    phi_c: float
    H_form: str
    H: float
    phi: np.ndarray
    k_star: np.ndarray
    T_star: np.ndarray
    g0: np.ndarray
    ratio: np.ndarray
    contours: dict = field(default_factory=dict)

    def max_rel_diff(self) -> float:
        """Largest |k*_grid/k*_closed − 1| over all levels and φ where the grid has the level."""
        diffs = [np.nanmax(np.abs(c["rel_diff"])) for c in self.contours.values() if np.any(np.isfinite(c["rel_diff"]))]
        return float(max(diffs)) if diffs else float("nan")


def _grid_contour(phi, k_star, ratio, level):
    # ln(T_e/T_k) is linear in ln k* along each φ (T_e/T_k ∝ k*^{-1/2}): interpolate there
    lk = np.log(k_star)
    out = np.full(phi.shape, np.nan)
    for i in range(phi.size):
        lr = np.log(ratio[i])
        if not (lr.min() <= np.log(level) <= lr.max()):
            continue
        order = np.argsort(lr)
        out[i] = np.exp(np.interp(np.log(level), lr[order], lk[order]))
    return out


def marching_squares_contour(rmap: RegimeMap, level: float):
    """The contour T_e/T_k = level from matplotlib's marching squares on (φ, log10 k*) [-].

    Returns the vertices (φ, k*) of all paths; a second, independent route from the grid.
    """
    import contourpy

    gen = contourpy.contour_generator(np.log10(rmap.k_star), rmap.phi, np.log(rmap.ratio))
    lines = gen.lines(np.log(level))
    if not lines:
        return np.empty(0), np.empty(0)
    pts = np.concatenate(lines)
    return pts[:, 1], 10.0 ** pts[:, 0]


def regime_map(
    mu,
    e,
    phi,
    k_star,
    phi_c: float | None = None,
    *,
    levels=LEVELS,
    H: str = "paper",
) -> RegimeMap:
    """T_e/T_k of sheared frictional spheres on a (φ, k*) grid, and its contours (paper Fig. 6).

    .. math:: \\frac{T_e}{T_k} = H\\frac{t_c}{t_f}
              = 2\\sqrt{3}\\,H\\phi g_{0,\\mu}\\sqrt{\\frac{T^*(\\pi^2+\\ln^2 e)}{k^*}}

    Parameters
    ----------
    mu : float [-]
        Friction coefficient (≥ 0).
    e : float [-]
        Particle normal restitution, 0 < e < 1 (or e = 1 with μ > 0). This e — not e_eff — goes
        into H, t_c (ln² e) and J; :math:`e_{eff} = e - \\tfrac32 μ e^{-3μ}` only into the dissipation.
    phi : array [-]
        Solid fractions, 0 < φ < φ_c.
    k_star : array [-]
        Reduced stiffnesses k/(ρd³γ̇²) > 0, increasing.
    phi_c : float [-], optional
        Jamming fraction φ_c(μ); default :func:`phi_c_default` (0.61, 0.587, 0.58 at μ = 0.1,
        0.5, 1.0: commonly quoted, not verified here).
    levels : sequence of float
        Contour levels of T_e/T_k (default 0.1, 0.2, 0.5).
    H : {"paper", "exact"}
        Printed H (default) or H_exact (conventions §2).

    Returns
    -------
    RegimeMap

    Examples
    --------
    >>> import numpy as np
    >>> r = regime_map(0.5, 0.7, np.linspace(0.3, 0.58, 15), np.logspace(2, 9, 50))
    >>> r.phi_c, r.max_rel_diff() < 1e-10
    (0.587, True)
    """
    mu = v.non_negative("mu", mu, scalar=True)
    e = v.restitution(e, scalar=True)
    phi_c = phi_c_default(mu) if phi_c is None else v.in_range("phi_c", phi_c, 0.0, 1.0, scalar=True)
    if H not in ("paper", "exact"):
        raise v.ParameterError(f"H = {H!r} is unknown: choose one of paper, exact")
    phi = np.atleast_1d(np.asarray(v.in_range("phi", phi, 0.0, phi_c, unit=f"[-] (0 < phi < phi_c = {phi_c:g})"), dtype=float))
    k_star = np.atleast_1d(np.asarray(v.positive("k_star", k_star), dtype=float))
    if phi.ndim != 1 or k_star.ndim != 1 or k_star.size < 2 or np.any(np.diff(k_star) <= 0):
        raise v.ParameterError("k_star must be an increasing 1-d sequence of at least 2 values")
    levels = [float(x) for x in np.atleast_1d(v.positive("levels", levels))]

    T_star = np.asarray(shear_temperature_cs(phi, e, mu, phi_c), dtype=float)
    ratio = np.empty((phi.size, k_star.size))
    for j, ks in enumerate(k_star):
        mat = Material.from_k_star(d=1.0, rho=1.0, k_star=ks, shear_rate=1.0, e=e, mu=mu)
        m = SSKT(mat, rdf="chialvo-sundaresan", rdf_params={"phi_c": phi_c}, H=H)
        ratio[:, j] = m.elastic_temperature(phi, T_star) / T_star
    mat1 = Material(d=1.0, rho=1.0, k=1.0, e=e, mu=mu)
    rmap = RegimeMap(
        mu=mu,
        e=e,
        e_eff=float(c.effective_restitution(e, mu)),
        phi_c=phi_c,
        H_form=H,
        H=mat1.H if H == "paper" else mat1.H_exact,
        phi=phi,
        k_star=k_star,
        T_star=T_star,
        g0=np.asarray(rdf_module.chialvo_sundaresan(phi, phi_c), dtype=float),
        ratio=ratio,
    )
    for level in levels:
        grid = _grid_contour(phi, k_star, ratio, level)
        closed = np.asarray(contour_closed_form(phi, level, e, mu, phi_c, H), dtype=float)
        rmap.contours[level] = {"phi": phi, "k_star_grid": grid, "k_star_closed": closed, "rel_diff": grid / closed - 1.0}
    return rmap
