"""Particle material and the linear spring–dashpot (LSD) contact it implies.

The LSD normal contact between two identical spheres obeys (paper Eq. 3.1)

.. math:: \\ddot\\xi = -\\frac{k}{m_{eff}}\\xi - \\frac{\\eta_n}{m_{eff}}\\dot\\xi ,

with overlap ξ, stiffness k and dashpot η_n chosen so that the normal restitution is exactly e
when the dashpot force is not clipped (conventions §1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .. import _validate as v
from . import scales


@dataclass(frozen=True)
class Material:
    """Monodisperse spheres with a linear spring–dashpot normal contact.

    Parameters
    ----------
    d : float [m]
        Particle diameter, > 0.
    rho : float [kg/m^3]
        Particle (material) density, > 0.
    k : float [N/m]
        Normal spring stiffness k_n, > 0.
    e : float [-]
        Normal coefficient of restitution, 0 < e <= 1.
    mu : float [-]
        Coulomb friction coefficient, >= 0 (0: frictionless, as in the paper's theory).

    Examples
    --------
    The reference numbers of conventions §10 (e = 0.7):

    >>> m = Material(d=1e-3, rho=2500.0, k=1e3, e=0.7)
    >>> round(m.beta, 6), round(m.H, 6), round(m.H_exact, 6)
    (0.112808, 0.993618, 0.714937)
    """

    d: float
    rho: float
    k: float
    e: float
    mu: float = 0.0
    _ln_e: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # every scale within [SI_MIN, SI_MAX]: masses, contact times and stresses stay representable
        object.__setattr__(self, "d", v.magnitude("d", self.d, "[m]", scalar=True))
        object.__setattr__(self, "rho", v.magnitude("rho", self.rho, "[kg/m^3]", scalar=True))
        object.__setattr__(self, "k", v.magnitude("k", self.k, "[N/m]", scalar=True))
        object.__setattr__(self, "e", v.restitution(self.e, scalar=True))
        object.__setattr__(self, "mu", v.at_most("mu", self.mu, v.SI_MAX, scalar=True))
        object.__setattr__(self, "_ln_e", math.log(self.e))

    # ------------------------------------------------------------------ masses
    @property
    def mass(self) -> float:
        """Particle mass m = ρ π d³ / 6 [kg]."""
        return self.rho * math.pi * self.d**3 / 6.0

    @property
    def m_eff(self) -> float:
        """Reduced mass of a pair of identical spheres, m_eff = m/2 [kg]."""
        return 0.5 * self.mass

    # ------------------------------------------------------------------ LSD
    @property
    def beta(self) -> float:
        """Damping ratio β = η_n / (2√(k m_eff)) = |ln e| / √(π² + ln² e) [-] (conventions §1)."""
        return abs(self._ln_e) / math.sqrt(math.pi**2 + self._ln_e**2)

    @property
    def eta_n(self) -> float:
        """Normal dashpot coefficient η_n = 2√(m_eff k)|ln e|/√(π² + ln² e) [kg/s] (paper Eq. 3.4)."""
        return 2.0 * math.sqrt(self.m_eff * self.k) * self.beta

    @property
    def omega0(self) -> float:
        """Undamped angular frequency ω₀ = √(k/m_eff) [1/s]."""
        return math.sqrt(self.k / self.m_eff)

    @property
    def contact_time(self) -> float:
        """Binary contact duration t_c [s] (paper Eq. 3.5).

        .. math:: t_c = \\pi\\left(\\frac{k}{m_{eff}} - \\frac{\\eta_n^2}{4 m_{eff}^2}\\right)^{-1/2}
                      = \\sqrt{m_{eff}(\\pi^2 + \\ln^2 e)/k}

        This is the time for the overlap to return to zero with an unclipped dashpot.
        """
        return math.sqrt(self.m_eff * (math.pi**2 + self._ln_e**2) / self.k)

    @property
    def H(self) -> float:
        """Elastic-energy factor as printed in the paper (Eq. 3.9, Table 1) [-].

        .. math:: H = 1 - \\frac{\\sqrt{1-\\beta^2}}{2\\pi}\\sin\\frac{2\\pi}{\\sqrt{1-\\beta^2}}

        Erratum (conventions §2): this is the time average of ξ² only at e = 1; the paper's
        form is kept as the default for fidelity. See :attr:`H_exact`.
        """
        s = math.sqrt(1.0 - self.beta**2)
        return 1.0 - s * math.sin(2.0 * math.pi / s) / (2.0 * math.pi)

    @property
    def H_exact(self) -> float:
        """Exact time average of the damped overlap, H = (1 − e²)/(2|ln e|) [-] (conventions §2).

        Normalised so that k ξ²-average = (m/4) V² H over one contact of duration t_c; → 1 as e → 1.
        """
        if self.e == 1.0:
            return 1.0
        return (1.0 - self.e**2) / (2.0 * abs(self._ln_e))

    # ------------------------------------------------------------------ helpers
    @property
    def volume(self) -> float:
        """Particle volume π d³/6 [m^3]."""
        return math.pi * self.d**3 / 6.0

    def k_star(self, shear_rate: float) -> float:
        """Reduced stiffness k* = k/(ρ d³ γ̇²) [-] at shear rate γ̇ [1/s]."""
        g = v.magnitude("shear_rate", shear_rate, "[1/s]", scalar=True)
        return scales.reduced_stiffness(self.k, self.rho, self.d, g)

    @classmethod
    def from_k_star(cls, d: float, rho: float, k_star: float, shear_rate: float, e: float, mu: float = 0.0) -> "Material":
        """Material with k = k* ρ d³ γ̇² [N/m], for reduced shear-flow parameters."""
        ks = v.magnitude("k_star", k_star, scalar=True)
        g = v.magnitude("shear_rate", shear_rate, "[1/s]", scalar=True)
        d = v.magnitude("d", d, "[m]", scalar=True)
        rho = v.magnitude("rho", rho, "[kg/m^3]", scalar=True)
        k = scales.stiffness_from_reduced(ks, rho, d, g)  # each factor within [SI_MIN, SI_MAX]: no overflow
        if not v.SI_MIN <= k <= v.SI_MAX:
            raise v.ParameterError(f"k_star = {ks:g} at d = {d:g} m, rho = {rho:g} kg/m^3, shear_rate = {g:g} 1/s gives "
                                   f"k = {k:.4g} N/m: must be in [{v.SI_MIN:g}, {v.SI_MAX:g}] N/m")
        return cls(d=d, rho=rho, k=k, e=e, mu=mu)

    def as_dict(self) -> dict:
        """The defining parameters (SI) as a plain dict."""
        return {"d": self.d, "rho": self.rho, "k": self.k, "e": self.e, "mu": self.mu}
