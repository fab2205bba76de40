"""A stand-in for the DEM engine in the reproduction's tests: hand-computable series, no simulation."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np


def fake_engine(case, out=None, progress=False):
    """Hand-computable series: T_k = T0 e^{-t/t1}, T_e = 0.1 T_k, 10 % of particles in contact."""
    t = np.linspace(0, case.duration, 40)
    n = case.system.n_particles
    Tk = case.initial.T_k * np.exp(-t / (case.duration * 3))
    ser = {"t": t, "T_k": Tk, "T_e": 0.1 * Tk, "T_g": Tk * (1 + 0.1 / 3), "E_kin": Tk, "E_el": Tk,
           "n_contacts": np.full_like(t, 0.1 * n), "contacts_per_particle": np.full_like(t, 0.2),
           "collision_rate": np.full_like(t, 100.0), "binary_fraction": np.full_like(t, 0.5),
           "mean_contact_duration": np.full_like(t, case.material_obj().contact_time),
           "p_kin": Tk, "p_col": Tk, "p": 2 * Tk, "tau_xy": 0 * t}
    return SimpleNamespace(series=ser)
