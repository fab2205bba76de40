"""Homogeneous cooling of a granular gas (paper §III.B, Figs. 8–9).

The energy balance of a homogeneous, unforced gas is (conventions §4–5)

.. math:: \\frac{3}{2}\\rho\\phi\\,\\frac{dT_g}{dt} = -\\Gamma(\\phi, T_k),\\qquad
          T_g = T_k + \\tfrac{1}{3}T_e(T_k),

so that, with the model's own dT_e/dT_k,

.. math:: \\frac{dT_k}{dt} = -\\frac{\\Gamma}{\\tfrac{3}{2}\\rho\\phi\\,(1 + \\tfrac{1}{3}\\,dT_e/dT_k)} .

Erratum: the paper's printed ODE (between its Eqs. cooling2 and Fig. 8) lacks the minus sign;
conventions §5 restores it, and this module follows the conventions page.

Every model of :data:`sskt.theory.models.MODELS` is integrated by the same code: classical KT gives
Haff's law, Berzi–Jenkins its reduced dissipation, "extended" Berzi–Jenkins and SSKT add the
elastic heat capacity. The solver integrates :math:`u = θ^{-1/2}` (θ = T_k/T_k0), for which Haff's law is
the straight line u = 1 + τ/2 and every model has du/dτ = R/2 with 0 < R ≤ 1 (R the model's
dissipation relative to Haff's, divided by dT_g/dT_k): the problem is smooth, not stiff, and
θ > 0 by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .. import _validate as v
from ..theory.models import KineticModel
from ..theory.scales import haff_rate
from ._common import resolve_model, scalar_phi, times

_METHODS = ("DOP853", "Radau", "LSODA", "RK45", "BDF")
_RTOL_MIN = 100.0 * float(np.finfo(np.float64).eps)


def rescaled_time_rate(model: KineticModel, phi: float, T_k0: float) -> float:
    """Rate of the paper's rescaled time, dτ/dt [1/s] (caption of Fig. 8; :func:`sskt.theory.scales.haff_rate`).

    .. math:: \\frac{d\\tau}{dt} = \\frac{8}{d}(1-e^2)\\,\\phi\\, g_0 \\sqrt{T_{k0}/\\pi}

    Zero at e = 1 (no cooling).

    Examples
    --------
    >>> from sskt import Material, model
    >>> kt = model("classical", Material(d=1e-3, rho=2500.0, k=1e3, e=0.99), rdf="carnahan-starling")
    >>> round(rescaled_time_rate(kt, 0.2, 2e-2), 5)
    4.46566
    """
    T_k0 = v.non_negative("T_k0", T_k0, "[m^2/s^2]", scalar=True)
    return float(haff_rate(model.material, phi, T_k0, g0=model.g0(phi)))


def cooling_tau_limit(T_k0: float) -> float:
    """Largest rescaled time τ [-] to which :func:`homogeneous_cooling` integrates from T_k0 [m^2/s^2].

    The solver evaluates :math:`θ^{3/2} T_{k0}` (θ = T_k/T_k0); it must stay a normal float64, and θ ≥ 1e-200.
    Every model cools no faster than Haff's law :math:`θ = (1 + τ/2)^{-2}` (its dissipation relative to
    Haff's is R ≤ 1), so the τ at which Haff's θ reaches that floor bounds them all.

    Examples
    --------
    >>> f"{cooling_tau_limit(1e-2):.3g}"
    '2e+96'
    """
    theta_min = max(1e-200, (1e-290 / float(T_k0)) ** (2.0 / 3.0))
    return 2.0 * (theta_min**-0.5 - 1.0)


def haff_theta(tau):
    """Haff's law in rescaled time, θ = T_k/T_k0 = :math:`(1 + τ/2)^{-2}` [-] (conventions §5).

    .. math:: \\theta(\\tau) = \\left(1 + \\tau/2\\right)^{-2}

    Examples
    --------
    >>> float(haff_theta(2.0))
    0.25
    """
    tau = v.non_negative("tau", tau, "[-]")
    return v.scalar_or_array((1.0 / (1.0 + 0.5 * tau)) ** 2)  # the square of the ratio: no overflow at large tau


#: Largest τ [-] :func:`sskt_cooling_theta` inverts: Haff's θ there, (1 + τ/2)^{-2} = 1e-300, is
#: still a normal float64 (the softer models' θ is larger).
_TAU_CLOSED_MAX = 2.0 * (1e150 - 1.0)


def _cooling_constants(phi, kappa0, H) -> tuple[float, float, float]:
    """φ in [0, 1), κ0 >= 0 and H >= 0 of the closed-form cooling ODE, checked, as floats."""
    return (v.in_range("phi", phi, 0.0, 1.0, low_open=False, unit="[-]", scalar=True),
            v.at_most("kappa0", kappa0, v.SI_MAX, "[-]", scalar=True),
            v.at_most("H", H, v.SI_MAX, "[-]", scalar=True))


def sskt_cooling_time(theta, phi, kappa0, H):
    """Closed-form rescaled time τ(θ) of the dimensionless SSKT cooling ODE (conventions §5).

    The dimensionless ODE of conventions §5

    .. math:: \\frac{d\\theta}{d\\tau} = -\\frac{\\theta^{3/2}}
              {(1 + \\tfrac12 H\\kappa_0\\theta^{1/2})(1 + (1-\\phi)\\kappa_0\\theta^{1/2})}

    separates; with a = Hκ0/2 and b = (1−φ)κ0,

    .. math:: \\tau(\\theta) = 2(\\theta^{-1/2} - 1) - (a + b)\\ln\\theta + 2ab(1 - \\theta^{1/2}).

    An independent check of :func:`homogeneous_cooling` for Table-1 SSKT (T_e from f_KT).

    Parameters
    ----------
    theta : float or array [-]
        T_k/T_k0, in (0, 1].
    phi : float [-]
    kappa0 : float [-]
        Initial :math:`t_c/t_f = K T_{k0}^{1/2}`.
    H : float [-]
        Elastic-energy factor.

    Examples
    --------
    >>> round(float(sskt_cooling_time(0.25, 0.2, 0.0, 1.0)), 12)   # Haff: tau = 2
    2.0
    """
    theta = v.in_range("theta", theta, 0.0, 1.0, high_open=False, unit="[-] (T_k/T_k0)")
    phi, kappa0, H = _cooling_constants(phi, kappa0, H)
    a, b = 0.5 * H * kappa0, (1.0 - phi) * kappa0
    s = np.sqrt(theta)
    return v.scalar_or_array(2.0 * (1.0 / s - 1.0) - (a + b) * np.log(theta) + 2.0 * a * b * (1.0 - s))


def sskt_cooling_theta(tau, phi, kappa0, H):
    """θ(τ) of the dimensionless SSKT cooling ODE, by inverting :func:`sskt_cooling_time` [-].

    τ [-] (float or array, 0 <= τ <= 2e150), φ [-], κ0 [-] and H [-] as in :func:`sskt_cooling_time`.

    Examples
    --------
    >>> round(float(sskt_cooling_theta(2.0, 0.2, 0.0, 1.0)), 12)
    0.25
    """
    tau = v.at_most("tau", tau, _TAU_CLOSED_MAX, "[-]")
    phi, kappa0, H = _cooling_constants(phi, kappa0, H)
    scalar = np.ndim(tau) == 0
    tau = np.atleast_1d(tau)
    out = np.empty_like(tau)
    for i, ti in enumerate(tau):
        if ti == 0.0:
            out[i] = 1.0
            continue
        lo = (1.0 + 0.5 * ti) ** -2  # the soft gas cools more slowly than Haff's: θ ≥ θ_Haff
        out[i] = brentq(lambda th: sskt_cooling_time(th, phi, kappa0, H) - ti, lo * (1 - 1e-12), 1.0, xtol=1e-300, rtol=1e-15)
    return float(out[0]) if scalar else out


@dataclass
class CoolingResult:
    """Homogeneous-cooling history of one model at the requested times (SI; τ and θ reduced).

    Attributes
    ----------
    t : array [s]
    tau : array [-]
        Rescaled time (8/d)(1−e²)φ g0 √(T_k0/π) t.
    theta : array [-]
        T_k/T_k0.
    T_k, T_e, T_g : array [m^2/s^2]
    tc_over_tf, f_over_f_KT : array [-]
    kappa0 : float [-]
        Initial t_c/t_f, at T_k0 (whatever the first output time).
    t_half : float [s]
        Time at which T_k = T_k0/2, located by the integrator (not interpolated on the output times);
        inf when the gas has not cooled to half by the last output time (and at e = 1).
    tau_half : float [-]
        The same in the rescaled time τ (inf likewise).
    """

    model: str
    label: str
    phi: float
    T_k0: float
    g0: float
    t: np.ndarray
    tau: np.ndarray
    theta: np.ndarray
    T_k: np.ndarray
    T_e: np.ndarray
    T_g: np.ndarray
    tc_over_tf: np.ndarray
    f_over_f_KT: np.ndarray
    kappa0: float
    t_half: float
    tau_half: float
    solver: dict = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """Every time series, keyed by CSV column name."""
        return {
            "t": self.t,
            "tau": self.tau,
            "theta": self.theta,
            "T_k": self.T_k,
            "T_e": self.T_e,
            "T_g": self.T_g,
            "tc_over_tf": self.tc_over_tf,
            "f_over_f_KT": self.f_over_f_KT,
        }


def homogeneous_cooling(
    model,
    phi,
    T_k0,
    t=None,
    *,
    tau=None,
    material=None,
    method: str = "DOP853",
    rtol: float = 1e-12,
    **model_kwargs,
) -> CoolingResult:
    """Integrate the homogeneous-cooling energy balance of any registered model (paper §III.B).

    .. math:: \\frac{3}{2}\\rho\\phi\\Big(1 + \\frac{1}{3}\\frac{dT_e}{dT_k}\\Big)\\frac{dT_k}{dt}
              = -\\Gamma(\\phi, T_k)

    (conventions §5: the printed equation lacks the minus sign). For SSKT this is
    :math:`\\tfrac32 (1 + \\tfrac12 K H T_k^{1/2})\\, dT_k/dt
    = -\\frac{12}{d\\sqrt{\\pi}} \\phi g_0 (1-e^2) T_k^{3/2} / [1 + (1-\\phi) K T_k^{1/2}]`;
    for classical KT it is Haff's law :math:`θ = (1 + τ/2)^{-2}`.

    Parameters
    ----------
    model : str or KineticModel
        A model object, or a name from :data:`sskt.theory.models.MODELS` together with ``material``.
    phi : float [-]
        Solid fraction (constant: the gas is homogeneous).
    T_k0 : float [m^2/s^2]
        Initial kinetic temperature, > 0.
    t : array [s], optional
        Output times (non-decreasing, ≥ 0); the integration starts at t = 0.
    tau : array [-], optional
        Output times in the rescaled time τ instead of t (not at e = 1, where τ ≡ 0).
    material : Material, optional
        Needed when ``model`` is a name.
    method : str
        :func:`scipy.integrate.solve_ivp` method (default DOP853; Radau, LSODA, BDF, RK45).
    rtol : float [-]
        Relative tolerance on :math:`u = θ^{-1/2}`, in [2.2e-14, 0.01) (default 1e-12).
    **model_kwargs
        With a name: ``rdf`` (default ``"carnahan-starling"``, the paper's choice for cooling),
        ``rdf_params``, ``J``, ``H``, ...

    Returns
    -------
    CoolingResult

    Notes
    -----
    At e = 1 nothing is dissipated: T_k stays T_k0 (the right-hand side is exactly zero, nothing
    is divided by 1 − e²) and τ ≡ 0.

    Examples
    --------
    >>> from sskt import Material
    >>> m = Material(d=1e-3, rho=2500.0, k=1e2, e=0.99)
    >>> r = homogeneous_cooling("classical", 0.2, 2e-2, tau=[0.0, 2.0], material=m)
    >>> round(float(r.theta[-1]), 10)   # Haff: (1 + 2/2)^-2
    0.25
    >>> s = homogeneous_cooling("sskt", 0.2, 2e-2, tau=[0.0, 2.0], material=m)
    >>> round(s.kappa0, 3), bool(s.theta[-1] > 0.25)   # initial t_c/t_f; softer gas cools slower
    (0.086, True)
    """
    model = resolve_model(model, material, "carnahan-starling", **model_kwargs)
    phi = scalar_phi(model, phi)
    # a dimensional scale like every other: above SI_MAX the elastic temperature, ∝ T_k^{3/2}, overflows;
    # below SI_MIN the floor of cooling_tau_limit, θ^{3/2} T_k0 ≥ 1e-290, leaves no room to cool
    T_k0 = v.magnitude("T_k0", T_k0, "[m^2/s^2]", scalar=True)
    if method not in _METHODS:
        raise v.ParameterError(f"method = {method!r} is unknown: choose one of {', '.join(_METHODS)}")
    # below 100 machine epsilons scipy raises rtol itself, with a warning
    rtol = v.in_range("rtol", rtol, _RTOL_MIN, 1e-2, low_open=False, scalar=True)
    rate = rescaled_time_rate(model, phi, T_k0)
    if (t is None) == (tau is None):
        raise v.ParameterError("give exactly one of t [s] and tau [-]")
    if tau is not None:
        tau_out = times("tau", tau)
        if rate == 0.0:
            raise v.ParameterError("e = 1: the rescaled time tau is identically 0 (no cooling); give t [s]")
        t_out = tau_out / rate
    else:
        t_out = times("t", t)
        tau_out = rate * t_out

    tau_end = float(tau_out[-1])
    tau_lim = cooling_tau_limit(T_k0)
    if rate > 0.0 and not tau_end <= tau_lim:
        name = "tau" if tau is not None else f"t = {float(t_out[-1]):.4g} s, i.e. tau"
        raise v.ParameterError(
            f"{name} = {tau_end:.4g} is out of range: must be in [0, {tau_lim:.4g}] at T_k0 = {T_k0:.4g} m^2/s^2 "
            f"(by then T_k/T_k0 < {(1.0 + 0.5 * tau_lim) ** -2:.3g} under Haff's law, and the softer models cool "
            "more slowly: beyond it T_k leaves the range float64 integrates)")
    rho = model.material.rho

    def rhs(_t, u):
        theta = 1.0 / (u[0] * u[0])
        T_k = T_k0 * theta
        gamma = model.dissipation(phi, T_k)
        capacity = 1.5 * rho * phi * (1.0 + model.elastic_temperature_slope(phi, T_k) / 3.0)
        # du/dt = -(1/2) θ^{-3/2} (dT_k/dt)/T_k0
        return [0.5 * gamma / capacity / (T_k0 * theta**1.5)]

    def half(_t, u):  # θ = 1/2, i.e. u = √2 (u rises monotonically: at most one crossing)
        return u[0] - math.sqrt(2.0)

    t_end = float(t_out[-1])
    info = {"method": method, "rtol": rtol, "variable": "u = (T_k/T_k0)^(-1/2)"}
    t_half = math.inf
    if t_end == 0.0:
        u = np.ones_like(t_out)
        info["nfev"] = 0
    else:
        # a time scale for the first step: the Haff rate, or the collision time at e = 1
        scale = rate if rate > 0 else model.collision_frequency_kt(phi, T_k0)
        sol = solve_ivp(
            rhs,
            (0.0, t_end),
            [1.0],
            method=method,
            t_eval=t_out,
            rtol=rtol,
            atol=1e-14,
            first_step=min(1e-3 / scale, t_end),
            events=half if rate > 0.0 else None,
        )
        if not sol.success:  # pragma: no cover - the problem is smooth
            raise RuntimeError(f"cooling integration failed: {sol.message}")
        u = sol.y[0]
        if rate > 0.0 and sol.t_events[0].size:
            t_half = float(sol.t_events[0][0])
        info["nfev"] = int(sol.nfev)
    theta = 1.0 / (u * u)
    T_k = T_k0 * theta
    return CoolingResult(
        model=model.name,
        label=model.label,
        phi=phi,
        T_k0=T_k0,
        g0=model.g0(phi),
        t=t_out,
        tau=tau_out,
        theta=theta,
        T_k=T_k,
        T_e=np.asarray(model.elastic_temperature(phi, T_k), dtype=float),
        T_g=np.asarray(model.total_temperature(phi, T_k), dtype=float),
        tc_over_tf=np.asarray(model.tc_over_tf(phi, T_k), dtype=float),
        f_over_f_KT=np.asarray(model.frequency_ratio(phi, T_k), dtype=float),
        kappa0=float(model.tc_over_tf(phi, T_k0)),
        t_half=t_half,
        tau_half=rate * t_half if math.isfinite(t_half) else math.inf,
        solver=info,
    )
