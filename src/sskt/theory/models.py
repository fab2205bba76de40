"""The three kinetic-theory models of Table 1 of Duan & Feng, and their variants.

- :class:`ClassicalKT` — hard, instantaneous collisions: T_e = 0, f/f_KT = 1.
- :class:`BerziJenkins` — Berzi & Jenkins (2015): collisional terms × 1/(1 + t_c,BJ/t_f,BJ) with
  their fitted contact time; T_e = 0 (``elastic=True`` gives the paper's "extended" variant of
  Fig. 9b, with T_e and T_g = T_k + T_e/3).
- :class:`SSKT` — soft-sphere kinetic theory: collisional terms × 1/(1 + (1−φ) t_c/t_f) with the
  LSD contact time, and the elastic temperature T_e = H t_c f_KT T_k (Table 1).

Every method broadcasts over arrays of φ [-], T_k [m^2/s^2] (and shear rate [1/s]) and checks its
inputs once (φ inside the g0's range, 0 ≤ T_k ≤ 1e30, |shear rate| ≤ 1e30, finite values).
``t_c/t_f`` always means the LSD contact time of the material times the paper's f_KT (conventions §3),
whatever the model, so that all models are compared at the same state.

Options the paper implies but does not print (each off by default):

- ``J="garzo-dufty"``: the full Garzó–Dufty J(e, φg0) instead of the dense-limit J∞ (conventions §6).
- SSKT ``H="exact"``: H = (1−e²)/(2|ln e|) instead of the printed H (conventions §2).
- SSKT ``elastic_frequency="reduced"``: T_e = H t_c f T_k with the model's reduced f, which is
  what an independent DEM measures (conventions §11), instead of Table 1's T_e = H t_c f_KT T_k.

:func:`model` is the registry dispatcher (names in :data:`MODELS`).
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import _validate as v
from . import closures as c
from . import rdf as rdf_module
from .material import Material

_J_FORMS = ("dense", "garzo-dufty")


class KineticModel:
    """Common machinery of the Table-1 models (not used directly; see the subclasses).

    Parameters
    ----------
    material : Material
        Particle properties (SI).
    rdf : str or callable
        Radial distribution function: a name from :data:`sskt.theory.rdf.RDFS` or a callable g0(φ).
        Default ``"torquato"`` (equal to Carnahan–Starling below φ = 0.49).
    rdf_params : dict, optional
        Parameters of the named g0, e.g. ``{"phi_c": 0.634}``.
    J : {"dense", "garzo-dufty"}
        Viscosity factor: Table 1's dense limit (default) or the full Garzó–Dufty form.
    """

    name = "kinetic-model"
    label = "kinetic model"

    def __init__(self, material: Material, rdf="torquato", rdf_params: dict | None = None, J: str = "dense"):
        if not isinstance(material, Material):
            raise v.ParameterError(f"material must be a sskt.Material, got {type(material).__name__}")
        if J not in _J_FORMS:
            raise v.ParameterError(f"J = {J!r} is unknown: choose one of {', '.join(_J_FORMS)}")
        self.material = material
        self.rdf_name = rdf if isinstance(rdf, str) else getattr(rdf, "__name__", "custom")
        if rdf_params is not None and not isinstance(rdf_params, dict):
            raise v.ParameterError(f"rdf_params must be a dict of the g0's parameters, got {type(rdf_params).__name__}")
        self.rdf_params = dict(rdf_params or {})
        self._g0: Callable = rdf_module.get(rdf, **self.rdf_params)
        self.J_form = J

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.material!r}, rdf={self.rdf_name!r}, J={self.J_form!r})"

    # ------------------------------------------------------------------ input handling
    def _state(self, phi, T_k):
        phi = v._as_float_array("phi", phi)
        g0 = self._g0_checked(phi)  # validates phi against the g0's range
        # a dimensional scale bounded like every other: up to SI_MAX the closures (∝ T_k^{3/2} at most) stay finite
        T_k = v.at_most("T_k", T_k, v.SI_MAX, "[m^2/s^2]")
        try:
            phi, g0, T_k = np.broadcast_arrays(phi, g0, T_k)
        except ValueError:
            raise v.ParameterError(f"phi (shape {np.shape(phi)}) and T_k (shape {np.shape(T_k)}) cannot be "
                                   "broadcast to one shape: give arrays of the same shape, or one of them a number") from None
        return phi, g0, T_k

    def _g0_checked(self, phi) -> np.ndarray:
        """g0(φ) as float64; a callable g0 that returns anything but finite positive numbers is refused."""
        g0 = np.asarray(self._g0(phi), dtype=np.float64)
        if g0.ndim == 0 and 0.0 < float(g0) < math.inf:  # one good value: without the array checks
            return g0
        if not np.all(np.isfinite(g0) & (g0 > 0.0)):
            bad = ~(np.isfinite(g0) & (g0 > 0.0))
            k = int(np.flatnonzero(bad)[0])
            at = float(np.broadcast_to(phi, g0.shape).flat[k]) if g0.ndim else float(phi)
            raise v.ParameterError(f"g0 ({self.rdf_name}) = {float(g0.flat[k]):g} at phi = {at:g}: "
                                   "a radial distribution function must be finite and > 0")
        return g0

    @staticmethod
    def _out(x):
        return float(x) if np.ndim(x) == 0 else x

    # ------------------------------------------------------------------ building blocks
    def g0(self, phi):
        """Radial distribution function at contact g0(φ) [-] of this model; φ [-]."""
        return self._out(self._g0_checked(phi))

    def J(self, phi):
        """Viscosity factor J [-] at φ [-]: J∞(e), or Garzó–Dufty J(e, φ g0) when ``J="garzo-dufty"``.

        φ is checked against the g0's range with either form. The Garzó–Dufty J grows as 1/(φ g0)²
        in the dilute limit; where that exceeds float64 (φ ≲ 1e-154) it is refused.
        """
        e = self.material.e
        g0 = self._g0_checked(phi)  # validates phi, as every other closure does
        if self.J_form == "dense":
            return self._out(np.broadcast_to(c.J_dense(e), np.shape(g0)).astype(np.float64))
        phi = np.asarray(phi, dtype=np.float64)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            J = np.asarray(c.J_garzo_dufty(e, phi * g0), dtype=np.float64)
        if not np.all(np.isfinite(J)):
            k = int(np.flatnonzero(~np.isfinite(J))[0])
            at = float(np.broadcast_to(phi, J.shape).flat[k])
            raise v.ParameterError(f"phi = {at:g}: the Garzo-Dufty J, which grows as 1/(phi g0)^2 as phi -> 0, "
                                   "is not representable in float64 there; choose a larger phi or J = 'dense'")
        return self._out(J)

    def collision_frequency_kt(self, phi, T_k):
        """Hard-sphere collision frequency f_KT = (12/d) φ g0 √(T_k/π) [1/s] (paper's convention)."""
        phi, g0, T_k = self._state(phi, T_k)
        return self._out(c.collision_frequency_kt(self.material.d, phi, g0, T_k))

    def tc_over_tf(self, phi, T_k):
        """t_c/t_f = t_c f_KT [-], with the LSD contact time (Eq. 3.5) and the paper's f_KT."""
        phi, g0, T_k = self._state(phi, T_k)
        return self._out(self.material.contact_time * c.collision_frequency_kt(self.material.d, phi, g0, T_k))

    def _ratio(self, phi, g0, T_k):  # f/f_KT on validated arrays
        return np.ones_like(phi)

    def _elastic(self, phi, g0, T_k):  # T_e on validated arrays
        return np.zeros_like(phi)

    def _elastic_slope(self, phi, g0, T_k):  # dT_e/dT_k on validated arrays (numerical fallback)
        h = 1e-6 * np.maximum(T_k, 1e-30)
        lo = np.maximum(T_k - h, 0.0)
        return (self._elastic(phi, g0, T_k + h) - self._elastic(phi, g0, lo)) / (T_k + h - lo)

    def elastic_temperature_slope(self, phi, T_k):
        """Slope of the elastic temperature at fixed φ, dT_e/dT_k [-].

        .. math:: \\frac{dT_g}{dT_k} = 1 + \\frac{1}{3}\\frac{dT_e}{dT_k}

        is the factor that multiplies dT_k/dt in the energy balance of homogeneous cooling
        (conventions §5). 0 for the hard-sphere models; each soft model gives it analytically
        (this base implementation is a central difference, for subclasses that do not).

        Examples
        --------
        >>> from sskt import Material
        >>> s = SSKT(Material(d=1e-3, rho=2500.0, k=1e3, e=0.9), rdf="carnahan-starling")
        >>> round(s.elastic_temperature_slope(0.3, 1e-2) / (s.elastic_temperature(0.3, 1e-2) / 1e-2), 6)
        1.5
        """
        return self._out(self._elastic_slope(*self._state(phi, T_k)))

    def frequency_ratio(self, phi, T_k):
        """Reduced collision frequency f/f_KT [-] of this model (1 for classical KT)."""
        return self._out(self._ratio(*self._state(phi, T_k)))

    def collision_frequency(self, phi, T_k):
        """Collision frequency f = f_KT × (f/f_KT) [1/s] (number of new contacts per particle per second)."""
        phi, g0, T_k = self._state(phi, T_k)
        return self._out(c.collision_frequency_kt(self.material.d, phi, g0, T_k) * self._ratio(phi, g0, T_k))

    def elastic_temperature(self, phi, T_k):
        """Elastic granular temperature T_e = Σ k ξ²/(m N) [m^2/s^2] (0 for hard-sphere models)."""
        return self._out(self._elastic(*self._state(phi, T_k)))

    def total_temperature(self, phi, T_k):
        """Total granular temperature T_g = T_k + T_e/3 [m^2/s^2] (conventions §4)."""
        phi, g0, T_k = self._state(phi, T_k)
        return self._out(T_k + self._elastic(phi, g0, T_k) / 3.0)

    def kinetic_pressure(self, phi, T_k):
        """Kinetic pressure p_kin = ρ φ T_k [Pa] (not frequency-corrected: conventions §6)."""
        phi, g0, T_k = self._state(phi, T_k)
        return self._out(c.kinetic_pressure(self.material.rho, phi, T_k))

    def collisional_pressure(self, phi, T_k):
        """Collisional pressure p_col = 2ρ(1+e)φ² g0 T_k × f/f_KT [Pa] (Table 1)."""
        phi, g0, T_k = self._state(phi, T_k)
        m = self.material
        return self._out(c.collisional_pressure(m.rho, phi, g0, m.e, T_k) * self._ratio(phi, g0, T_k))

    def pressure(self, phi, T_k):
        """Total pressure p = p_kin + p_col [Pa] (Table 1)."""
        phi, g0, T_k = self._state(phi, T_k)
        m = self.material
        return self._out(
            c.kinetic_pressure(m.rho, phi, T_k) + c.collisional_pressure(m.rho, phi, g0, m.e, T_k) * self._ratio(phi, g0, T_k)
        )

    def shear_stress(self, phi, T_k, shear_rate):
        """Shear stress τ = (8/5) ρ d φ² g0 J √(T_k/π) γ̇ × f/f_KT [Pa] (Table 1); γ̇ in [1/s]."""
        phi, g0, T_k = self._state(phi, T_k)
        rate = v.at_most("shear_rate", shear_rate, v.SI_MAX, "[1/s]", low=-v.SI_MAX)
        m = self.material
        if self.J_form == "dense":
            tau = c.shear_stress(m.d, m.rho, phi, g0, self.J(phi), T_k, rate)
        else:  # φ² g0 J as one closed form: J alone overflows as φ → 0
            tau = c.shear_stress_garzo_dufty(m.d, m.rho, phi, g0, m.e, T_k, rate)
        return self._out(tau * self._ratio(phi, g0, T_k))

    def dissipation(self, phi, T_k):
        """Dissipation rate Γ = 12/(d√π) ρ φ² g0 (1−e²) :math:`T_k^{3/2}` × f/f_KT [W/m^3] (Table 1)."""
        phi, g0, T_k = self._state(phi, T_k)
        m = self.material
        return self._out(c.dissipation_rate(m.d, m.rho, phi, g0, m.e, T_k) * self._ratio(phi, g0, T_k))

    def binary_fraction(self, phi, T_k):
        """Fraction of binary collisions exp(−2 t_c/t_f) [-] (Eq. 3.19), with this model's state."""
        return self._out(c.binary_fraction(np.asarray(self.tc_over_tf(phi, T_k))))

    def summary(self, phi, T_k, shear_rate=0.0) -> dict:
        """Every closure at one state φ [-], T_k [m^2/s^2], γ̇ [1/s], as a dict of floats (SI); the CLI's
        ``predict`` table. Each argument must be one number (the closures themselves take arrays)."""
        phi_f = v._one("phi", v._as_float_array("phi", phi))
        T_f = v.at_most("T_k", T_k, v.SI_MAX, "[m^2/s^2]", scalar=True)
        shear_rate = v.at_most("shear_rate", shear_rate, v.SI_MAX, "[1/s]", low=-v.SI_MAX, scalar=True)
        T_e = self.elastic_temperature(phi_f, T_f)
        return {
            "g0": self.g0(phi_f),
            "t_c": self.material.contact_time,
            "tc_over_tf": self.tc_over_tf(phi_f, T_f),
            "f_KT": self.collision_frequency_kt(phi_f, T_f),
            "f": self.collision_frequency(phi_f, T_f),
            "f_over_f_KT": self.frequency_ratio(phi_f, T_f),
            "T_k": T_f,
            "T_e": T_e,
            "T_e_over_T_k": T_e / T_f if T_f > 0 else 0.0,
            "T_g": self.total_temperature(phi_f, T_f),
            "p_kin": self.kinetic_pressure(phi_f, T_f),
            "p_col": self.collisional_pressure(phi_f, T_f),
            "p": self.pressure(phi_f, T_f),
            "tau": self.shear_stress(phi_f, T_f, shear_rate),
            "Gamma": self.dissipation(phi_f, T_f),
        }


class ClassicalKT(KineticModel):
    """Classical kinetic theory (Table 1, first column): instantaneous binary collisions.

    T_g = T_k, T_e = 0, f/f_KT = 1. Γ, p and τ as in Berzi & Jenkins (2015) Eqs. 25–26 with the
    dense-limit J.

    Examples
    --------
    >>> from sskt import Material
    >>> kt = ClassicalKT(Material(d=1e-3, rho=2500.0, k=1e3, e=0.7), rdf="carnahan-starling")
    >>> kt.frequency_ratio(0.3, 1e-2), kt.elastic_temperature(0.3, 1e-2)
    (1.0, 0.0)
    >>> round(kt.collisional_pressure(0.3, 1e-2), 4)   # 2 rho (1+e) phi^2 g0 T_k
    18.9577
    """

    name = "classical"
    label = "classical KT"


class BerziJenkins(KineticModel):
    """Berzi & Jenkins (2015) soft-sphere extension (Table 1, second column).

    Collisional pressure, shear stress and dissipation are multiplied by
    f/f_KT = 1/(1 + t_c,BJ/t_f,BJ), with the fitted duration :math:`t_{c,BJ} = (d/5)(ρπd/(4k))^{1/2}` and the
    Enskog t_f,BJ⁻¹ = (24/d) φ g0 √(T_k/π) (conventions §6). T_e = 0.

    Parameters
    ----------
    elastic : bool
        False (default): Table 1's model. True: the paper's "extended Berzi & Jenkins" of Fig. 9b,
        which adds T_e = H (t_c/t_f) T_k (SSKT's Table-1 form, printed H) and T_g = T_k + T_e/3
        (conventions §5).

    Examples
    --------
    >>> from sskt import Material
    >>> bj = BerziJenkins(Material(d=1e-3, rho=2500.0, k=1e3, e=0.7))
    >>> round(bj.frequency_ratio(0.3, 1e-2), 6)
    0.991158
    """

    name = "berzi-jenkins"
    label = "Berzi & Jenkins"

    def __init__(self, material: Material, rdf="torquato", rdf_params=None, J="dense", elastic: bool = False):
        super().__init__(material, rdf=rdf, rdf_params=rdf_params, J=J)
        self.elastic = bool(elastic)
        if self.elastic:
            self.name, self.label = "berzi-jenkins-extended", "extended Berzi & Jenkins"

    @property
    def contact_time_bj(self) -> float:
        """Berzi & Jenkins' fitted contact duration :math:`(d/5)(ρπd/(4k))^{1/2}` [s]."""
        m = self.material
        return float(c.contact_time_bj(m.d, m.rho, m.k))

    def tc_over_tf_bj(self, phi, T_k):
        """Berzi & Jenkins' own group t_c,BJ/t_f,BJ = t_c,BJ (24/d) φ g0 √(T_k/π) [-]."""
        phi, g0, T_k = self._state(phi, T_k)
        return self._out(self.contact_time_bj * c.enskog_frequency(self.material.d, phi, g0, T_k))

    def _ratio(self, phi, g0, T_k):
        return c.frequency_ratio_bj(self.contact_time_bj * c.enskog_frequency(self.material.d, phi, g0, T_k))

    def _elastic(self, phi, g0, T_k):
        if not self.elastic:
            return np.zeros_like(phi)
        m = self.material
        tc_tf = m.contact_time * c.collision_frequency_kt(m.d, phi, g0, T_k)
        return c.elastic_temperature(m.H, tc_tf, T_k)

    def _elastic_slope(self, phi, g0, T_k):
        # T_e = H K T_k^{3/2}  =>  dT_e/dT_k = (3/2) T_e/T_k = (3/2) H t_c/t_f
        if not self.elastic:
            return np.zeros_like(phi)
        m = self.material
        return 1.5 * m.H * m.contact_time * c.collision_frequency_kt(m.d, phi, g0, T_k)

    def __repr__(self) -> str:
        return f"{super().__repr__()[:-1]}, elastic={self.elastic})"


_H_FORMS = ("paper", "exact")
_ELASTIC_FREQ = ("kt", "reduced")


class SSKT(KineticModel):
    """Soft-sphere kinetic theory of Duan & Feng (Table 1, third column).

    .. math::
        T_g = T_k + T_e/3,\\qquad T_e = H\\,t_c f_{KT}\\,T_k = K H T_k^{3/2},\\qquad
        \\frac{f}{f_{KT}} = \\frac{1}{1 + (1-\\phi)\\,t_c/t_f}

    with the LSD contact time t_c (Eq. 3.5); p_col, τ and Γ are the hard-sphere forms × f/f_KT.

    Parameters
    ----------
    H : {"paper", "exact"}
        Elastic-energy factor: the printed Eq. 3.9 (default) or the exact average (1−e²)/(2|ln e|)
        (conventions §2; they agree only at e = 1).
    elastic_frequency : {"kt", "reduced"}
        T_e from f_KT (Table 1, default) or from the model's reduced f (conventions §11).

    Examples
    --------
    >>> from sskt import Material
    >>> m = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)
    >>> s = SSKT(m, rdf="carnahan-starling")
    >>> x = s.tc_over_tf(0.3, 1e-2)
    >>> round(x, 5), round(s.frequency_ratio(0.3, 1e-2), 5)
    (0.04048, 0.97245)
    >>> round(s.elastic_temperature(0.3, 1e-2) / 1e-2 / x, 6) == round(m.H, 6)
    True
    """

    name = "sskt"
    label = "SSKT"

    def __init__(
        self,
        material: Material,
        rdf="torquato",
        rdf_params=None,
        J="dense",
        H: str = "paper",
        elastic_frequency: str = "kt",
    ):
        super().__init__(material, rdf=rdf, rdf_params=rdf_params, J=J)
        if H not in _H_FORMS:
            raise v.ParameterError(f"H = {H!r} is unknown: choose one of {', '.join(_H_FORMS)}")
        if elastic_frequency not in _ELASTIC_FREQ:
            raise v.ParameterError(
                f"elastic_frequency = {elastic_frequency!r} is unknown: choose one of {', '.join(_ELASTIC_FREQ)}"
            )
        self.H_form = H
        self.elastic_frequency = elastic_frequency
        if H == "exact" and elastic_frequency == "reduced":
            self.name, self.label = "sskt-corrected", "SSKT (corrected)"

    @property
    def H(self) -> float:
        """The elastic-energy factor in use [-]."""
        return self.material.H if self.H_form == "paper" else self.material.H_exact

    def K(self, phi):
        """K = (12/d) φ g0 √π :math:`(k/m_{eff} - η_n^2/(4 m_{eff}^2))^{-1/2}` [s/m], so t_c/t_f = :math:`K T_k^{1/2}` (Table 1)."""
        m = self.material
        phi = np.asarray(phi, dtype=np.float64)
        g0 = self._g0_checked(phi)
        return self._out((12.0 / m.d) * phi * g0 * m.contact_time / np.sqrt(np.pi))

    def _ratio(self, phi, g0, T_k):
        m = self.material
        return c.frequency_ratio_sskt(phi, m.contact_time * c.collision_frequency_kt(m.d, phi, g0, T_k))

    def _elastic(self, phi, g0, T_k):
        m = self.material
        tc_tf = m.contact_time * c.collision_frequency_kt(m.d, phi, g0, T_k)
        if self.elastic_frequency == "reduced":
            tc_tf = tc_tf * c.frequency_ratio_sskt(phi, tc_tf)
        return c.elastic_temperature(self.H, tc_tf, T_k)

    def _elastic_slope(self, phi, g0, T_k):
        # x = t_c/t_f = K T_k^{1/2}. Table 1: T_e = H x T_k, dT_e/dT_k = (3/2) H x.
        # Reduced f: T_e = H x T_k/(1 + (1-φ)x), dT_e/dT_k = H x/(1 + (1-φ)x) [1 + 1/(2(1 + (1-φ)x))].
        m = self.material
        x = m.contact_time * c.collision_frequency_kt(m.d, phi, g0, T_k)
        if self.elastic_frequency == "kt":
            return 1.5 * self.H * x
        q = 1.0 + (1.0 - phi) * x
        return self.H * x / q * (1.0 + 0.5 / q)

    def __repr__(self) -> str:
        return f"{super().__repr__()[:-1]}, H={self.H_form!r}, elastic_frequency={self.elastic_frequency!r})"


@dataclass(frozen=True)
class ModelInfo:
    """Registry entry: constructor, fixed keyword arguments and a one-line description."""

    factory: type
    fixed: dict
    description: str


#: name → registry entry; :func:`model` is the dispatcher.
MODELS: dict[str, ModelInfo] = {
    "classical": ModelInfo(ClassicalKT, {}, "classical kinetic theory (hard spheres, T_e = 0)"),
    "berzi-jenkins": ModelInfo(BerziJenkins, {}, "Berzi & Jenkins 2015 (fitted t_c, Enskog t_f, T_e = 0)"),
    "berzi-jenkins-extended": ModelInfo(
        BerziJenkins, {"elastic": True}, "Berzi & Jenkins frequency with SSKT's T_e (paper Fig. 9b)"
    ),
    "sskt": ModelInfo(SSKT, {}, "soft-sphere kinetic theory, Table 1 (printed H, T_e from f_KT)"),
    "sskt-corrected": ModelInfo(
        SSKT, {"H": "exact", "elastic_frequency": "reduced"}, "SSKT with H_exact and T_e from the reduced f"
    ),
}

#: The three models of Table 1, in the paper's order.
TABLE1 = ("classical", "berzi-jenkins", "sskt")


def model(name: str, material: Material, **kwargs) -> KineticModel:
    """Construct a registered model by name.

    Parameters
    ----------
    name : str
        One of :data:`MODELS`: ``"classical"``, ``"berzi-jenkins"``, ``"berzi-jenkins-extended"``,
        ``"sskt"``, ``"sskt-corrected"``.
    material : Material
    **kwargs
        Passed to the model's constructor (``rdf``, ``rdf_params``, ``J``, ``H``, ...).

    Examples
    --------
    >>> from sskt import Material
    >>> m = model("sskt-corrected", Material(d=1e-3, rho=2500.0, k=1e3, e=0.7))
    >>> m.H_form, m.elastic_frequency
    ('exact', 'reduced')
    """
    key = str(name).lower().replace("_", "-")
    if key not in MODELS:
        raise v.ParameterError(f"model = {name!r} is unknown: choose one of {', '.join(MODELS)}")
    info = MODELS[key]
    clash = set(kwargs) & set(info.fixed)
    if clash:
        raise v.ParameterError(f"model {key!r} fixes {', '.join(sorted(clash))}; use 'sskt' to choose them")
    allowed = [p for p in inspect.signature(info.factory).parameters if p != "material" and p not in info.fixed]
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise v.ParameterError(f"model {key!r} has no option {', '.join(unknown)} (allowed: {', '.join(allowed)})")
    return info.factory(material, **info.fixed, **kwargs)
