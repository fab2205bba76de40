"""Flow solvers: homogeneous cooling, steady simple shear and frictional regime maps.

Each solver takes any model of :data:`sskt.theory.models.MODELS` (an object, or a name plus a
:class:`sskt.Material`), so the theories are compared on the same footing.

- :func:`homogeneous_cooling` — (3/2)ρφ dT_g/dt = −Γ, T_g = T_k + T_e(T_k)/3 (conventions §5).
- :func:`steady_shear` — Γ/ℓ = τγ̇ with a pluggable correlation length ℓ (conventions §7);
  :func:`table2` reproduces the paper's Table-2 argument beside the DEM numbers.
- :func:`regime_map` — T_e/T_k on a (φ, k*) grid for frictional spheres and its contours
  (conventions §8).

Figures and the ``sskt cooling | shear | regime-map`` commands live in :mod:`sskt.flows.plotting`
and :mod:`sskt.flows.cli`.
"""

from .cooling import CoolingResult, haff_theta, homogeneous_cooling, rescaled_time_rate, sskt_cooling_theta, sskt_cooling_time
from .regime import PHI_C_DEFAULTS, RegimeMap, contour_closed_form, phi_c_default, regime_map
from .shear import CORRELATION_LENGTHS, TABLE2_DEM, ShearResult, correlation_length, steady_shear, table2

__all__ = [
    "CORRELATION_LENGTHS",
    "CoolingResult",
    "PHI_C_DEFAULTS",
    "RegimeMap",
    "ShearResult",
    "TABLE2_DEM",
    "contour_closed_form",
    "correlation_length",
    "haff_theta",
    "homogeneous_cooling",
    "phi_c_default",
    "regime_map",
    "rescaled_time_rate",
    "sskt_cooling_theta",
    "sskt_cooling_time",
    "steady_shear",
    "table2",
]
