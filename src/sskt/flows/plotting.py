"""Figures of the flow solvers, each written with a CSV of every plotted number and a JSON of
its parameters beside it (``<stem>.png``, ``<stem>.csv``, ``<stem>.json``).

The figure functions take solver results and return the matplotlib figure and the CSV columns;
:func:`write_figure` writes the three files, each atomically (:mod:`sskt._atomic`): an interrupted
or failed write leaves the previous file, never a part of one.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .._atomic import atomic_open, save_figure_atomic, write_atomic
from .._jsonable import jsonable


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """Columns of equal length as CSV (header = keys), floats written with full precision."""
    arrays = [np.atleast_1d(np.asarray(c)) for c in columns.values()]
    n = {a.size for a in arrays}
    if len(n) != 1:
        raise ValueError(f"CSV columns differ in length: {sorted(n)}")
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(columns))
        for row in zip(*arrays):
            w.writerow([repr(float(x)) if isinstance(x, (float, np.floating, int, np.integer)) else str(x) for x in row])


def write_figure(out: Path, stem: str, fig, columns: dict[str, np.ndarray], params: dict) -> list[Path]:
    """Write ``stem``.png, ``stem``.csv (the plotted numbers) and ``stem``.json (parameters)."""
    plt = _pyplot()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png", out / f"{stem}.csv", out / f"{stem}.json"]
    try:
        save_figure_atomic(fig, paths[0], dpi=130)
    finally:
        plt.close(fig)
    write_csv(paths[1], columns)
    write_atomic(paths[2], json.dumps(jsonable(params), indent=2) + "\n")
    return paths


# ---------------------------------------------------------------------------- cooling
def cooling_figure(results: list, labels: list[str], x=None, xlabel: str | None = None):
    """θ = T_k/T_k0 and T_e/T_k0 vs τ for several cooling results sharing the τ grid; Haff dashed.

    CSV columns: ``tau`` (or ``x`` when another abscissa is given, e.g. t f_KT0 at e = 1),
    ``theta_haff``, then ``theta[label]`` and ``T_e_over_T_k0[label]``.
    """
    from .cooling import haff_theta

    plt = _pyplot()
    tau = results[0].tau
    xs = tau if x is None else np.asarray(x, dtype=float)
    cols = {"tau" if x is None else "x": xs, "theta_haff": np.asarray(haff_theta(tau))}
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    axes[0].plot(xs, cols["theta_haff"], "k--", lw=1, label="Haff (1 + tau/2)^-2")
    for r, lab in zip(results, labels):
        if r.tau.shape != tau.shape:
            raise ValueError("cooling results must share the time grid")
        cols[f"theta[{lab}]"] = r.theta
        cols[f"T_e_over_T_k0[{lab}]"] = r.T_e / r.T_k0
        axes[0].plot(xs, r.theta, label=lab)
        axes[1].plot(xs, r.theta / cols["theta_haff"], label=lab)
        axes[2].plot(xs, r.T_e / r.T_k0, label=lab)
    axes[0].set_ylabel("$T_k/T_{k0}$")
    axes[1].set_ylabel(r"$\theta/\theta_{Haff}$")
    axes[2].set_ylabel("$T_e/T_{k0}$")
    for ax in axes:
        ax.set_xlabel(xlabel or r"$\tau = (8/d)(1-e^2)\phi g_0\sqrt{T_{k0}/\pi}\,t$")
        ax.grid(alpha=0.3)
    axes[0].set_yscale("log")
    axes[0].legend(frameon=False, fontsize=8)
    r0 = results[0]
    fig.suptitle(f"homogeneous cooling: phi = {r0.phi:g}, T_k0 = {r0.T_k0:g} m^2/s^2")
    return fig, cols


# ---------------------------------------------------------------------------- shear
def shear_figure(results: list, labels: list[str]):
    """p* and τ* (and T*) vs φ for several steady-shear results sharing the φ grid.

    CSV columns: ``phi``, then ``T_star[label]``, ``p_star[label]``, ``tau_star[label]``.
    """
    plt = _pyplot()
    phi = results[0].phi
    cols = {"phi": phi}
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    stiff = sorted({r.k_star for r in results})
    styles = ["-", "--", ":", "-."]
    for r, lab in zip(results, labels):
        cols[f"T_star[{lab}]"] = r.T_star
        cols[f"p_star[{lab}]"] = r.p_star
        cols[f"tau_star[{lab}]"] = r.tau_star
        ls = styles[min(stiff.index(r.k_star), len(styles) - 1)] if r.k_star in stiff else "-"
        axes[0].plot(phi, r.p_star, ls=ls, label=lab)
        axes[1].plot(phi, r.tau_star, ls=ls, label=lab)
        axes[2].plot(phi, r.T_star, ls=ls, label=lab)
    for ax, yl in zip(axes, [r"$p/(\rho d^2\dot\gamma^2)$", r"$\tau/(\rho d^2\dot\gamma^2)$", r"$T_k/(d\dot\gamma)^2$"]):
        ax.set_xlabel(r"$\phi$")
        ax.set_ylabel(yl)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(frameon=False, fontsize=7)
    return fig, cols


# ---------------------------------------------------------------------------- regime maps
_LEVEL_COLOURS = {0.1: "tab:blue", 0.2: "tab:green", 0.5: "tab:red"}


def regime_figure(maps: list):
    """One panel per μ: filled log10(T_e/T_k) on (k*, φ), grid contours (solid) and closed form (dashed).

    CSV (long format) columns: ``mu``, ``phi_c``, ``level``, ``phi``, ``k_star_grid``,
    ``k_star_closed``, ``rel_diff``.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(maps), figsize=(4.6 * len(maps), 4.2), constrained_layout=True, squeeze=False)
    cols = {k: [] for k in ("mu", "phi_c", "level", "phi", "k_star_grid", "k_star_closed", "rel_diff")}
    for ax, rm in zip(axes[0], maps):
        cf = ax.contourf(rm.k_star, rm.phi, np.log10(rm.ratio), levels=20, cmap="Greys", alpha=0.6)
        for level, cl in rm.contours.items():
            colour = _LEVEL_COLOURS.get(level, None)
            ax.plot(cl["k_star_grid"], cl["phi"], color=colour, lw=2, label=f"$T_e/T_k$ = {level:g} (grid)")
            ax.plot(cl["k_star_closed"], cl["phi"], color="k", lw=0.8, ls="--")
            n = cl["phi"].size
            cols["mu"] += [rm.mu] * n
            cols["phi_c"] += [rm.phi_c] * n
            cols["level"] += [level] * n
            cols["phi"] += list(cl["phi"])
            cols["k_star_grid"] += list(cl["k_star_grid"])
            cols["k_star_closed"] += list(cl["k_star_closed"])
            cols["rel_diff"] += list(cl["rel_diff"])
        ax.set_xscale("log")
        ax.set_xlim(rm.k_star[0], rm.k_star[-1])
        ax.set_xlabel(r"$k^* = k/(\rho d^3\dot\gamma^2)$")
        ax.set_ylabel(r"$\phi$")
        ax.set_title(f"mu = {rm.mu:g} (phi_c = {rm.phi_c:g}, e = {rm.e:g}, e_eff = {rm.e_eff:.3f})", fontsize=9)
    fig.colorbar(cf, ax=axes[0, -1], label=r"$\log_{10} T_e/T_k$")
    axes[0, 0].legend(frameon=False, fontsize=7, loc="lower right")
    fig.suptitle("SSKT regime map (dashed: closed form k* = 12 H^2 phi^2 g0^2 T* (pi^2 + ln^2 e)/c^2)", fontsize=10)
    return fig, {k: np.asarray(v) for k, v in cols.items()}


def regime_grid_columns(maps: list) -> dict[str, np.ndarray]:
    """The full grids in long format: ``mu``, ``phi``, ``k_star``, ``T_star``, ``g0``, ``Te_over_Tk``."""
    parts = {k: [] for k in ("mu", "phi", "k_star", "T_star", "g0", "Te_over_Tk")}
    for rm in maps:
        P, K = np.meshgrid(rm.phi, rm.k_star, indexing="ij")
        parts["mu"].append(np.full(P.size, rm.mu))
        parts["phi"].append(P.ravel())
        parts["k_star"].append(K.ravel())
        parts["T_star"].append(np.repeat(rm.T_star, rm.k_star.size))
        parts["g0"].append(np.repeat(rm.g0, rm.k_star.size))
        parts["Te_over_Tk"].append(rm.ratio.ravel())
    return {k: np.concatenate(v) for k, v in parts.items()}
