"""Steady homogeneous simple shear (paper §III.A, Table 2, Fig. 7).

With a correlation length ℓ = L/d (dimensionless), the energy balance of steady simple shear is
(conventions §7; the paper's Eq. "balance" writes Γ d/L with L a length)

.. math:: \\Gamma/\\ell = \\tau\\,\\dot\\gamma .

For every model of Table 1, Γ and τ carry the same factor f/f_KT, which cancels, so

.. math:: T^* = \\frac{T_k}{(d\\dot\\gamma)^2} = \\frac{2 J \\ell}{15 (1 - e^2)}

does not depend on stiffness, while p_col and τ are multiplied by f/f_KT (p_kin is not). The
solver does not assume the cancellation: it starts from this T* and Newton-iterates the balance
with the model's own Γ and τ (for the registered models no iteration is needed).

Reduced quantities: T* = T_k/(dγ̇)², p* = p/(ρd²γ̇²), τ* = τ/(ρd²γ̇²), k* = k/(ρd³γ̇²).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import _validate as v
from ..theory import closures as c
from ..theory.material import Material
from ..theory.models import KineticModel
from ..theory.models import model as make_model
from ..theory.rdf import PHI_FREEZE
from ..theory.scales import reduced_pressure, reduced_shear_stress, reduced_temperature, temperature_from_reduced
from ._common import resolve_model


# ---------------------------------------------------------------------------- correlation lengths
def ell_paper(model: KineticModel, phi, g0_f: float | None = None):
    """The paper's correlation length (its Eq. after "balance", from Berzi 2014) [-].

    .. math:: \\ell = \\max\\Big[\\frac{2(1-e)}{15}\\,(g_0 - g_{0,f}) + 1,\\; 1\\Big]

    with :math:`g_{0,f} = g_0(φ_f = 0.49)` of the *model's own* g0 (5.691627 for Carnahan–Starling and
    Torquato, conventions §7), unless ``g0_f`` is given.

    Examples
    --------
    >>> from sskt import Material, model
    >>> m = model("classical", Material(d=1.0, rho=1.0, k=1e3, e=0.7), rdf="torquato")
    >>> round(float(ell_paper(m, 0.6)), 6)
    1.626079
    """
    e = model.material.e
    g0 = np.asarray(model.g0(phi), dtype=float)
    if g0_f is None:
        try:
            g0_f = model.g0(PHI_FREEZE)
        except v.ParameterError:
            raise v.ParameterError(
                f"the paper's correlation length needs g0_f = g0(phi_f = {PHI_FREEZE}), which this g0 "
                f"({model.rdf_name}) does not define: give g0_f, or choose another correlation_length "
                f"({', '.join(k for k in CORRELATION_LENGTHS if k != 'paper')} or a number)") from None
    else:
        g0_f = v.positive("g0_f", g0_f, scalar=True)
    return np.maximum(2.0 * (1.0 - e) / 15.0 * (g0 - g0_f) + 1.0, 1.0)


def ell_one(model: KineticModel, phi, g0_f=None):
    """No velocity correlation, ℓ = 1 [-] (classical kinetic theory)."""
    return np.ones_like(np.asarray(phi, dtype=float))


def ell_jenkins2007(model: KineticModel, phi, g0_f=None):
    """Cube-root correlation length of Jenkins (2007) for extended kinetic theory [-].

    .. math:: \\ell = \\max\\Big[1,\\; \\frac{1}{2}\\Big(\\frac{15(1-e^2)\\,\\phi^2}{J_\\infty(e)}\\Big)^{1/3}
              (\\phi g_0)^{2/9}\\Big]

    Notes
    -----
    This form is not checked against the original paper (J. T. Jenkins, "Dense inclined flows of
    inelastic spheres", Granular Matter 10, 47–52, 2007). It is the one coded
    in SedFoam's extended kinetic theory (Chauchat et al., Geosci. Model Dev. 10, 4367, 2017,
    ``kineticTheoryModel.C``, "extended kinetic theory Jenkins (2007)"), written as
    :math:`\\tfrac12 [30(1-e) φ^2/\\hat J]^{1/3} (φ g_0)^{2/9}`. There Ĵ is printed as 1 + π(1+e)(3e−1)/D with
    D = 1 − (1−e)²/4 − 5(1−e²)/24; its own earlier variant (kept there as a comment) uses
    Ĵ(e = 1) = 1 + π/12 = J∞(1), which needs π(1+e)(3e−1)/(48D), i.e. Ĵ = 2J∞/(1+e). This
    module uses that normalisation, so 30(1−e)/Ĵ = 15(1−e²)/J∞. It is an option, not the
    paper's choice; verify against the original before relying on its coefficient.

    Examples
    --------
    >>> from sskt import Material, model
    >>> m = model("classical", Material(d=1.0, rho=1.0, k=1e3, e=0.7), rdf="torquato")
    >>> round(float(ell_jenkins2007(m, 0.6)), 4)
    1.248
    """
    e = model.material.e
    g0 = np.asarray(model.g0(phi), dtype=float)  # validates phi
    phi = np.asarray(phi, dtype=float)
    core = 0.5 * np.cbrt(15.0 * (1.0 - e * e) * phi**2 / c.J_dense(e)) * (phi * g0) ** (2.0 / 9.0)
    return np.maximum(core, 1.0)


@dataclass(frozen=True)
class CorrelationLengthInfo:
    """Registry entry: ℓ(model, φ, g0_f) and a one-line description."""

    function: Callable
    description: str


#: name → correlation length ℓ = L/d; :func:`correlation_length` is the dispatcher.
CORRELATION_LENGTHS: dict[str, CorrelationLengthInfo] = {
    "paper": CorrelationLengthInfo(ell_paper, "max[2(1-e)/15 (g0 - g0(0.49)) + 1, 1] (paper, Berzi 2014)"),
    "one": CorrelationLengthInfo(ell_one, "1 (no velocity correlation)"),
    "jenkins2007": CorrelationLengthInfo(ell_jenkins2007, "max[1, 1/2 (15(1-e^2)phi^2/J)^(1/3) (phi g0)^(2/9)]"),
}


def correlation_length(spec, model: KineticModel, phi, g0_f: float | None = None) -> np.ndarray:
    """ℓ [-] at φ: ``spec`` is a name of :data:`CORRELATION_LENGTHS`, a number, or a callable ℓ(φ).

    Examples
    --------
    >>> from sskt import Material, model
    >>> m = model("sskt", Material(d=1.0, rho=1.0, k=1e3, e=0.7))
    >>> float(correlation_length("one", m, 0.55)), float(correlation_length(lambda p: 2 * p, m, 0.55))
    (1.0, 1.1)
    """
    if isinstance(spec, str):
        key = spec.lower().replace("_", "").replace("-", "")
        if key not in CORRELATION_LENGTHS:
            raise v.ParameterError(
                f"correlation_length = {spec!r} is unknown: choose one of {', '.join(CORRELATION_LENGTHS)} or give a callable"
            )
        ell = CORRELATION_LENGTHS[key].function(model, phi, g0_f)
    elif callable(spec):
        ell = spec(np.asarray(phi, dtype=float))
    else:
        ell = spec
    # ℓ = L/d, a number of diameters: bounded like a dimensional scale, so that T* ∝ ℓ stays representable
    ell = np.asarray(v.magnitude("correlation length", ell, "[-] (L/d)"), dtype=float)
    if np.shape(ell) != np.shape(phi):
        try:
            return np.broadcast_to(ell, np.shape(phi)).copy()
        except ValueError:
            raise v.ParameterError(f"correlation length has shape {np.shape(ell)}, phi has shape {np.shape(phi)}: "
                                   "give one number, or one value per phi") from None
    return ell


_correlation_length = correlation_length  # steady_shear's argument shadows the name


# ---------------------------------------------------------------------------- the solver
@dataclass
class ShearResult:
    """Steady simple shear state(s) of one model (SI, plus the reduced T*, p*, τ*).

    Arrays have the shape of φ. ``balance_residual`` is Γ/ℓ/(τγ̇) − 1 at the returned T_k
    (≈ 0 for a solved state; whatever it is for a given, measured T_k).
    """

    model: str
    label: str
    phi: np.ndarray
    shear_rate: float
    k_star: float
    g0: np.ndarray
    J: np.ndarray
    ell: np.ndarray
    T_k: np.ndarray
    T_e: np.ndarray
    tc_over_tf: np.ndarray
    f_over_f_KT: np.ndarray
    p_kin: np.ndarray
    p_col: np.ndarray
    p: np.ndarray
    tau: np.ndarray
    balance_residual: np.ndarray
    T_star: np.ndarray
    p_star: np.ndarray
    tau_star: np.ndarray
    given_T_k: bool = False

    @property
    def tau_over_p(self):
        """Stress ratio τ/p [-] (independent of stiffness, paper Table 2)."""
        return self.tau / self.p

    @property
    def T_e_over_T_k(self):
        """Elastic to kinetic temperature T_e/T_k [-]."""
        return self.T_e / self.T_k

    def columns(self) -> dict[str, np.ndarray]:
        """Every quantity as 1-d arrays keyed by CSV column name."""
        names = ["phi", "g0", "J", "ell", "T_k", "T_e", "tc_over_tf", "f_over_f_KT", "p_kin", "p_col", "p", "tau"]
        cols = {n: np.atleast_1d(getattr(self, n)) for n in names}
        cols["tau_over_p"] = np.atleast_1d(self.tau_over_p)
        for n in ("T_star", "p_star", "tau_star", "balance_residual"):
            cols[n] = np.atleast_1d(getattr(self, n))
        return cols


def _balance(model: KineticModel, phi, T_k, ell, rate):
    # Γ/ℓ/(τγ̇) − 1
    return model.dissipation(phi, T_k) / ell / (model.shear_stress(phi, T_k, rate) * rate) - 1.0


def _checked_balance(model: KineticModel, phi, T_k, ell, rate) -> np.ndarray:
    """:func:`_balance`, refusing the states where it is not a number (ParameterError naming φ).

    Both Γ and τ scale as φ² in the dilute limit, so far below any φ of interest (φ ≲ 1e-150 at
    laboratory scales) both underflow to 0 and their ratio, finite in exact arithmetic, is 0/0.
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        res = np.asarray(_balance(model, phi, T_k, ell, rate), dtype=float)
    bad = ~np.isfinite(res)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        ph = float(np.broadcast_to(phi, res.shape).flat[k])
        Tk = float(np.broadcast_to(T_k, res.shape).flat[k])
        with np.errstate(all="ignore"):
            gam = float(model.dissipation(ph, Tk))
            tau = float(model.shear_stress(ph, Tk, rate))
        raise v.ParameterError(
            f"phi = {ph:.4g}: the {model.name} model's dissipation ({gam:.4g} W/m^3) and shear stress ({tau:.4g} Pa) "
            f"at T_k = {Tk:.4g} m^2/s^2 do not give a steady-shear balance in float64 (both scale as phi^2 and "
            "underflow at very small phi, or overflow at extreme scales); choose a larger phi")
    return res


def steady_shear(
    model,
    phi,
    shear_rate,
    correlation_length="paper",
    *,
    T_k=None,
    material: Material | None = None,
    g0_f: float | None = None,
    **model_kwargs,
) -> ShearResult:
    """Steady homogeneous simple shear of any registered model (conventions §7).

    .. math:: \\Gamma/\\ell = \\tau\\dot\\gamma \\;\\Rightarrow\\;
              T^* = \\frac{T_k}{(d\\dot\\gamma)^2} = \\frac{2 J \\ell}{15(1-e^2)}

    then T_e, t_c/t_f, f/f_KT, p_kin = ρφT_k, p_col, p, τ from the model (Table 1).

    Parameters
    ----------
    model : str or KineticModel
        A model object, or a name of :data:`sskt.theory.models.MODELS` with ``material``; g0 is the
        model's (``rdf="torquato", rdf_params={"phi_c": 0.64}`` by default with a name).
    phi : float or array [-]
    shear_rate : float [1/s]
        γ̇, in [1e-30, 1e30].
    correlation_length : str, float or callable
        ℓ = L/d [-]: ``"paper"`` (default), ``"one"``, ``"jenkins2007"``, a number, or ℓ(φ); in [1e-30, 1e30].
    T_k : float or array [m^2/s^2], optional
        Evaluate at this (e.g. DEM-measured) kinetic temperature instead of solving the
        balance; the residual of the balance is reported.
    material : Material, optional
        Needed with a model name.
    g0_f : float, optional
        g0 at φ_f = 0.49 for ``"paper"`` (default: the model's own g0(0.49)).

    Returns
    -------
    ShearResult

    Raises
    ------
    ParameterError
        e = 1 without a given T_k (no dissipation: no steady state), φ outside the g0's range.

    Examples
    --------
    Table 2's state (φ = 0.6, e = 0.7), Torquato g0 with φ_c = 0.64 (conventions §7):

    >>> from sskt import Material
    >>> m = Material.from_k_star(d=1.0, rho=1.0, k_star=1e7, shear_rate=1.0, e=0.7)
    >>> r = steady_shear("sskt", 0.6, 1.0, material=m)
    >>> round(float(r.T_star), 3)
    0.412
    """
    model = resolve_model(model, material, "torquato", **model_kwargs)
    mat = model.material
    rate = v.magnitude("shear_rate", shear_rate, "[1/s]", scalar=True)
    phi_arr = np.asarray(v._as_float_array("phi", phi), dtype=float)
    g0 = np.asarray(model.g0(phi_arr), dtype=float)  # validates φ
    J = np.asarray(model.J(phi_arr), dtype=float)
    ell = _correlation_length(correlation_length, model, phi_arr, g0_f)
    if T_k is None:
        if mat.e == 1.0:
            raise v.ParameterError(
                "e = 1: elastic particles dissipate nothing, so simple shear has no steady state "
                "(Gamma/ell = tau*shear_rate has no solution); give a measured T_k to evaluate the closures"
            )
        Tk = np.asarray(temperature_from_reduced(c.steady_shear_temperature(J, mat.e, ell), mat.d, rate), dtype=float)
        # Newton in ln T_k on the model's own balance (no-op when f/f_KT cancels, as in Table 1)
        for _ in range(50):
            res = _checked_balance(model, phi_arr, Tk, ell, rate)
            if np.all(np.abs(res) < 1e-12):
                break
            h = 1e-6
            dres = (np.asarray(_balance(model, phi_arr, Tk * np.exp(h), ell, rate)) - res) / h
            Tk = Tk * np.exp(-res / np.where(dres == 0, 1.0, dres))
        else:  # pragma: no cover
            raise RuntimeError("steady shear balance did not converge")
        given = False
    else:
        Tk = np.asarray(v.magnitude("T_k", T_k, "[m^2/s^2]"), dtype=float)
        # one shape for every column: an array of T_k at one φ, or one T_k at an array of φ
        try:
            phi_arr, Tk, g0, J, ell = (np.array(a) for a in np.broadcast_arrays(phi_arr, Tk, g0, J, ell))
        except ValueError:
            raise v.ParameterError(f"phi (shape {phi_arr.shape}) and T_k (shape {Tk.shape}) cannot be broadcast to one "
                                   "shape: give arrays of the same shape, or one of them a number") from None
        given = True
    res = _checked_balance(model, phi_arr, Tk, ell, rate)
    p = np.asarray(model.pressure(phi_arr, Tk), dtype=float)
    tau = np.asarray(model.shear_stress(phi_arr, Tk, rate), dtype=float)
    return ShearResult(
        model=model.name,
        label=model.label,
        phi=phi_arr,
        shear_rate=rate,
        k_star=mat.k_star(rate),
        g0=g0,
        J=J,
        ell=np.asarray(ell, dtype=float),
        T_k=Tk,
        T_e=np.asarray(model.elastic_temperature(phi_arr, Tk), dtype=float),
        tc_over_tf=np.asarray(model.tc_over_tf(phi_arr, Tk), dtype=float),
        f_over_f_KT=np.asarray(model.frequency_ratio(phi_arr, Tk), dtype=float),
        p_kin=np.asarray(model.kinetic_pressure(phi_arr, Tk), dtype=float),
        p_col=np.asarray(model.collisional_pressure(phi_arr, Tk), dtype=float),
        p=p,
        tau=tau,
        balance_residual=res,
        T_star=reduced_temperature(Tk, mat.d, rate),
        p_star=reduced_pressure(p, mat.rho, mat.d, rate),
        tau_star=reduced_shear_stress(tau, mat.rho, mat.d, rate),
        given_T_k=given,
    )


# ---------------------------------------------------------------------------- Table 2
#: Vescovi & Luding (2016) DEM, frictionless LSD, e = 0.7, φ = 0.6 (paper Table 2; conventions §7).
TABLE2_DEM = (
    {"k_star": 1e3, "p_star": 11.14, "tau_star": 3.26, "T_star": 0.58, "tau_over_p": 0.2926},
    {"k_star": 1e7, "p_star": 40.48, "tau_star": 11.85, "T_star": 0.66, "tau_over_p": 0.2927},
)
TABLE2_PHI = 0.6
TABLE2_E = 0.7


def table2(
    models=("classical", "berzi-jenkins", "sskt"),
    *,
    rdf: str = "torquato",
    rdf_params: dict | None = None,
    correlation_length="paper",
    J: str = "dense",
    phi: float = TABLE2_PHI,
    e: float = TABLE2_E,
    k_stars=(1e3, 1e7),
    g0_f: float | None = None,
) -> list[dict]:
    """Reproduce the paper's Table-2 argument: model numbers beside Vescovi & Luding's DEM.

    At fixed φ, T* and τ/p do not depend on k* (f/f_KT cancels in Γ/ℓ = τγ̇), while p* and τ*
    scale with f/f_KT. Each row is one (k*, model): the solved T*, p*, τ*, τ/p, f/f_KT, and p*, τ*
    evaluated at the DEM's measured T* (how the paper compares with DEM data). Units: d = ρ = γ̇ = 1.

    Examples
    --------
    >>> rows = table2(models=("sskt",), rdf_params={"phi_c": 0.64})
    >>> [round(r["T_star"], 3) for r in rows]          # the same at both stiffnesses
    [0.412, 0.412]
    >>> round(rows[0]["p_star"] / rows[1]["p_star"], 3), round(rows[0]["f_over_f_KT"] / rows[1]["f_over_f_KT"], 3)
    (0.485, 0.473)
    """
    dem = {row["k_star"]: row for row in TABLE2_DEM}
    rows = []
    for ks in k_stars:
        mat = Material.from_k_star(d=1.0, rho=1.0, k_star=ks, shear_rate=1.0, e=e)
        for name in models:
            mdl = make_model(name, mat, rdf=rdf, rdf_params=rdf_params, J=J)
            r = steady_shear(mdl, phi, 1.0, correlation_length, g0_f=g0_f)
            row = {
                "phi": phi,
                "e": e,
                "k_star": ks,
                "model": name,
                "g0": float(r.g0),
                "ell": float(r.ell),
                "T_star": float(r.T_star),
                "p_star": float(r.p_star),
                "tau_star": float(r.tau_star),
                "tau_over_p": float(r.tau_over_p),
                "f_over_f_KT": float(r.f_over_f_KT),
                "tc_over_tf": float(r.tc_over_tf),
            }
            ref = dem.get(ks) if (phi == TABLE2_PHI and e == TABLE2_E) else None
            if ref is not None:
                m = steady_shear(mdl, phi, 1.0, correlation_length, T_k=ref["T_star"], g0_f=g0_f)
                row.update(
                    {
                        "p_star_at_dem_T": float(m.p_star),
                        "tau_star_at_dem_T": float(m.tau_star),
                        "dem_T_star": ref["T_star"],
                        "dem_p_star": ref["p_star"],
                        "dem_tau_star": ref["tau_star"],
                        "dem_tau_over_p": ref["tau_over_p"],
                    }
                )
            rows.append(row)
    return rows


def format_table2(rows: list[dict], g0_note: str) -> str:
    """Plain-text Table 2: model numbers, the same at the DEM's T*, and the DEM's, per k*."""
    head = ["k*", "model", "T*", "p*", "tau*", "tau/p", "f/f_KT", "p*@T*_DEM", "tau*@T*_DEM"]
    lines = []
    body = []
    for r in rows:
        body.append(
            [
                f"{r['k_star']:.0e}",
                r["model"],
                f"{r['T_star']:.3f}",
                f"{r['p_star']:.2f}",
                f"{r['tau_star']:.2f}",
                f"{r['tau_over_p']:.4f}",
                f"{r['f_over_f_KT']:.3f}",
                # no DEM reference at this (k*, phi, e): the columns say so instead of printing NaN
                f"{r['p_star_at_dem_T']:.2f}" if "p_star_at_dem_T" in r else "n/a",
                f"{r['tau_star_at_dem_T']:.2f}" if "tau_star_at_dem_T" in r else "n/a",
            ]
        )
    seen = set()
    for r in rows:
        if "dem_T_star" in r and r["k_star"] not in seen:
            seen.add(r["k_star"])
            body.append(
                [f"{r['k_star']:.0e}", "DEM (V&L 2016)", f"{r['dem_T_star']:.3f}", f"{r['dem_p_star']:.2f}",
                 f"{r['dem_tau_star']:.2f}", f"{r['dem_tau_over_p']:.4f}", "", "", ""]
            )
    body.sort(key=lambda b: float(b[0]))
    widths = [max(len(x[i]) for x in [head] + body) for i in range(len(head))]
    fmt = lambda x: "  ".join(s.rjust(w) if i not in (1,) else s.ljust(w) for i, (s, w) in enumerate(zip(x, widths)))
    lines.append(f"Table 2 (phi = {rows[0]['phi']:g}, e = {rows[0]['e']:g}; {g0_note}); p*, tau* in units of rho d^2 gamma^2")
    lines.append(fmt(head))
    lines.append("  ".join("-" * w for w in widths))
    lines += [fmt(b) for b in body]
    # the stiffness argument: ratios between the two k*
    ks = sorted({r["k_star"] for r in rows})
    if len(ks) == 2:
        lo, hi = ks
        lines.append(f"stiffness ratios k* = {lo:.0e} / {hi:.0e}:")
        for name in dict.fromkeys(r["model"] for r in rows):
            a = next(r for r in rows if r["model"] == name and r["k_star"] == lo)
            b = next(r for r in rows if r["model"] == name and r["k_star"] == hi)
            lines.append(
                f"  {name:<24} T*: {a['T_star'] / b['T_star']:.3f}  tau/p: {a['tau_over_p'] / b['tau_over_p']:.3f}  "
                f"p: {a['p_star'] / b['p_star']:.3f}  tau: {a['tau_star'] / b['tau_star']:.3f}  "
                f"f/f_KT: {a['f_over_f_KT'] / b['f_over_f_KT']:.3f}"
            )
        d = {r["k_star"]: r for r in TABLE2_DEM}
        if lo in d and hi in d:
            lines.append(
                f"  {'DEM (V&L 2016)':<24} T*: {d[lo]['T_star'] / d[hi]['T_star']:.3f}  tau/p: "
                f"{d[lo]['tau_over_p'] / d[hi]['tau_over_p']:.3f}  p: {d[lo]['p_star'] / d[hi]['p_star']:.3f}  "
                f"tau: {d[lo]['tau_star'] / d[hi]['tau_star']:.3f}"
            )
    return "\n".join(lines)
