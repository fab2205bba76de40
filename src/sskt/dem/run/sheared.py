"""What a sheared (Lees–Edwards) or frictional run adds to a periodic one: columns, statistics, profile.

:func:`sskt.dem.run` uses :class:`ShearAdditions` when ``[flow] kind = "shear"`` or ``[material]
mu > 0``. The files and :class:`~sskt.dem.run.common.Result` are those of every run, with more columns
(:data:`sskt.dem.run.columns.SHEAR_COLUMNS`) and more in ``summary.json``:

* ``window``: the steady-state window, t > max(``[run] average_after``, ``[flow] steady_after_strain``/γ̇);
  ``mean`` / ``stderr``: block-averaged means and standard errors of *every* series column in it
  (:func:`sskt.dem.engine.quantity.block_average`), including T*, p*, τ*, τ/p, coordination number,
  sliding fraction, T_r and t_DEM/t_c (mean contact duration of the contacts that ended in each
  sampling interval, over t_c);
* ``shear``: shear rate, strain, the events' t_DEM/t_c over the window, and ``profile`` — the
  measured mean velocity profile u_x(y) (``velocity_profile.csv`` too) with its homogeneity test.

Shear-banding criterion (documented contract): the window mean of u_x in each of ``nbins`` slabs of
y is compared with the imposed γ̇ (y − L_y/2). The flow is flagged *not linear* when the largest
deviation exceeds both 5 % of the velocity difference across the box, 0.05 γ̇ L_y, and three
standard errors of that slab's mean; a warning is then issued and logged (``linear = false``).

Initial state (no ``state`` given): the periodic packing and Maxwellian of :func:`sskt.dem.run.init.initial_state`
plus the linear profile u_x = γ̇ (y − L_y/2); a given state is taken as lab-frame velocities.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .case import Case
from .combination import combination
from ...theory.scales import reduced_stiffness
from ..engine.lees_edwards import streaming_velocity
from ..engine.quantity import block_average

#: Banding test thresholds: fraction of γ̇ L_y and number of standard errors.
BANDING_FRACTION = 0.05
BANDING_SIGMAS = 3.0


def profile_bins(case: Case) -> int:
    """Number of y slabs of the velocity profile: about two diameters each, between 4 and 20."""
    return int(max(4, min(20, math.floor(case.box_length / (2.0 * case.material.d)))))


def profile_test(profiles: np.ndarray, shear_rate: float, ly: float) -> dict:
    """Window-mean velocity profile and its linearity test (module docstring).

    ``profiles`` (samples, bins): slab-mean u_x [m/s] per sample (NaN for an empty slab).
    """
    nb = profiles.shape[1]
    y = (np.arange(nb) + 0.5) / nb * ly
    mean = np.full(nb, math.nan)
    se = np.full(nb, math.nan)
    for b in range(nb):
        mean[b], se[b], _ = block_average(profiles[:, b])
    imposed = streaming_velocity(y, shear_rate, np.array([ly, ly, ly]))
    dev = mean - imposed
    scale = shear_rate * ly
    ok = np.isfinite(dev)
    slope = float(np.polyfit(y[ok], mean[ok], 1)[0]) if ok.sum() >= 2 else math.nan
    limit = np.maximum(BANDING_FRACTION * scale, BANDING_SIGMAS * np.nan_to_num(se, nan=0.0))
    worst = float(np.nanmax(np.abs(dev) / scale)) if ok.any() else math.nan
    linear = bool(np.all(np.abs(dev[ok]) <= limit[ok])) if ok.any() else True
    return {
        "y_over_L": (y / ly).tolist(), "u_over_gdotL": (mean / scale).tolist(),
        "u_over_gdotL_stderr": (se / scale).tolist(), "imposed_over_gdotL": (imposed / scale).tolist(),
        "slope_over_shear_rate": slope / shear_rate if shear_rate > 0 else math.nan,
        "max_deviation_over_gdotL": worst, "linear": linear,
        "criterion": f"|u - gdot (y - L/2)| <= max({BANDING_FRACTION:g} gdot L, {BANDING_SIGMAS:g} stderr) "
                     "in every slab",
        "samples": int(profiles.shape[0]),
    }


class ShearAdditions:
    """The sheared/frictional part of a run: per-sample extras, their checkpoint arrays, the
    ``shear`` block of the summary and ``velocity_profile.csv``."""

    def __init__(self, case: Case):
        self.case = case
        mat = case.material_obj()
        self.mu = mat.mu
        self.shear_rate = float(case.flow.shear_rate) if case.flow.kind == "shear" else 0.0
        self.kernel = combination(case)  #: the engine's specialization: boundary / contact law
        self.t_c = mat.contact_time
        self.nbins = profile_bins(case)
        self.diss: list = []
        self.profiles: list = []

    def describe(self) -> str:
        return f" (shear rate {self.shear_rate:g} 1/s, mu = {self.mu:g})"

    def postfix(self, stepper) -> str:
        return f"strain {self.shear_rate * stepper.t:.3g}"

    def prepare(self, state) -> str:
        """Give a generated initial state the imposed linear profile; returns a note for the log."""
        if self.shear_rate > 0:
            state.v[:, 0] += streaming_velocity(state.x[:, 1], self.shear_rate, state.box)
        return "; velocities = linear profile + Maxwellian"

    def sample(self, row: dict, stepper, interval: float) -> None:
        """Add the shear columns to a sample row (``interval``: time since the last sample [s])."""
        de = stepper.take_dissipation()
        row["strain"] = self.shear_rate * stepper.t
        if interval > 0:
            row["tDEM_over_tc"] = row["mean_contact_duration"] / self.t_c
            row["dissipation_normal"] = de[0] / interval
            row["dissipation_tangential"] = de[1] / interval
            row["dissipation_sliding"] = de[2] / interval
        prof = stepper.velocity_profile(self.nbins)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.profiles.append(np.where(prof[:, 0] > 0, prof[:, 1] / np.maximum(prof[:, 0], 1.0), np.nan))
        self.diss.append(de)

    def save(self) -> dict:
        return {"diss": np.array(self.diss).reshape(-1, 3),
                "profiles": np.array(self.profiles).reshape(-1, self.nbins)}

    def restore(self, arrays: dict) -> None:
        self.diss = list(arrays["diss"])
        self.profiles = list(arrays["profiles"])

    def t_from(self, t_start: float = 0.0) -> float:
        """Start of the steady window [s] of a run that starts at ``t_start`` [s]."""
        return t_start + self.case.window_after

    def summarize(self, summary: dict, stepper, series, log, t_start: float = 0.0) -> None:
        """Add the ``shear`` block (and the profile test) to ``summary`` (``t_start``: the run's first time [s])."""
        mat = self.case.material_obj()
        d, rho, rate = mat.d, mat.rho, self.shear_rate
        t_from = self.t_from(t_start)
        sel = (series["t"] > t_from) & (np.arange(len(series)) > 0)
        summary["shear"] = {
            "shear_rate": rate, "strain": rate * stepper.t,
            "steady_after_strain": rate * (t_from - t_start), "mu": self.mu,
            "k_star": reduced_stiffness(mat.k, rho, d, rate) if rate > 0 else math.nan,
            "tDEM_over_tc": summary["events"]["mean_contact_duration"] / self.t_c,
            "net_crossings_up": stepper.net_crossings,
            "stress_convention": "P_ab = (sum m c_a c_b + sum_{i<j} r_a F_b)/V, symmetric part stored; tau = -P_xy; "
                                 "c = v - gdot (y - L/2) x",
        }
        if rate > 0 and sel.any():
            prof = profile_test(np.array(self.profiles)[sel], rate, float(stepper.box[1]))
            summary["shear"]["profile"] = prof
            if not prof["linear"]:
                msg = (f"velocity profile is not linear (max deviation {prof['max_deviation_over_gdotL']:.3f} "
                       f"gdot L, slope {prof['slope_over_shear_rate']:.3f} gdot): shear banding or an unsteady flow")
                warnings.warn(msg, stacklevel=3)
                log("WARNING " + msg)

    def files_names(self) -> tuple[str, ...]:
        return ("velocity_profile.csv",)

    def files(self, summary: dict) -> dict[str, str]:
        """Extra output files (name → text)."""
        p = summary["shear"].get("profile")
        if p is None:
            return {}
        lines = ["y_over_L,u_over_gdotL,u_over_gdotL_stderr,imposed_over_gdotL"]
        lines += [f"{a!r},{b!r},{c!r},{e!r}" for a, b, c, e in zip(p["y_over_L"], p["u_over_gdotL"],
                                                                    p["u_over_gdotL_stderr"], p["imposed_over_gdotL"])]
        return {"velocity_profile.csv": "\n".join(lines) + "\n"}


class PeriodicAdditions:
    """A periodic frictionless run adds nothing (the same methods as :class:`ShearAdditions`)."""

    def __init__(self, case: Case):
        self.case = case
        self.kernel = combination(case)

    def describe(self) -> str:
        return ""

    def postfix(self, stepper) -> str:
        return f"t = {stepper.t:.4g} s"

    def prepare(self, state) -> str:
        return ""

    def sample(self, row: dict, stepper, interval: float) -> None:
        pass

    def save(self) -> dict:
        return {}

    def restore(self, arrays: dict) -> None:
        pass

    def t_from(self, t_start: float = 0.0) -> float:
        return t_start + self.case.window_after

    def summarize(self, summary: dict, stepper, series, log, t_start: float = 0.0) -> None:
        pass

    def files_names(self) -> tuple[str, ...]:
        return ()

    def files(self, summary: dict) -> dict[str, str]:
        return {}


__all__ = ["BANDING_FRACTION", "BANDING_SIGMAS", "PeriodicAdditions", "ShearAdditions", "profile_bins",
           "profile_test"]
