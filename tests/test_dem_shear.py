"""Lees–Edwards simple shear: geometry, crossings, momentum, energy balance, dilute kinetic theory, steady run."""

import math

import numpy as np
import pytest

from sskt import Material
from sskt.dem import case_from_dict, run
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine
from sskt.dem.run.init import maxwellian, random_packing
from sskt.dem.engine.lees_edwards import (explicit_image_distance, image_offset, le_min_image, peculiar,
                                          streaming_velocity)
from sskt.dem.engine.partition import brute_force_contacts
from sskt.dem.engine.state import State

D, RHO, RATE = 1e-3, 2500.0, 10.0


def sheared_state(n, phi, T_star, seed=1, mat=None):
    """A packing with the linear profile u_x = γ̇ (y − L/2) plus a Maxwellian at T = T* (dγ̇)²."""
    x, box = random_packing(n, phi, seed=seed, d=D)
    mass = np.full(n, mat.mass)
    v = maxwellian(n, T_star * (D * RATE) ** 2, mass, np.random.default_rng([seed, 7]))
    v[:, 0] += streaming_velocity(x[:, 1], RATE, box)
    return State(x=x, v=v, radius=0.5 * D, mass=mass, box=box)


def engine_for(state, mat, rate=RATE, skin=0.1):
    return Engine(state, ContactParams.from_material(mat), mat.contact_time / 50, skin * D, shear_rate=rate)


# ------------------------------------------------------------------------------------------ geometry
def test_le_min_image_equals_explicit_images():
    rng = np.random.default_rng(3)
    box = np.array([5.0, 4.0, 6.0])
    for _ in range(400):
        xi, xj = rng.uniform(0, 1, 3) * box, rng.uniform(0, 1, 3) * box
        offset = rng.uniform(0, box[0])
        d0, d1, d2, _ = le_min_image(*(xi - xj), *box, *(1.0 / box), offset)
        r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        brute = explicit_image_distance(xi, xj, box, offset)
        # the LE minimum image is the nearest image whenever that image lies within half a box edge
        if brute < 0.5 * box.min():
            assert r == pytest.approx(brute, rel=1e-12, abs=1e-12)
        else:
            assert r >= brute - 1e-12


def test_le_min_image_reduces_to_periodic_at_zero_offset():
    from sskt.dem.engine.space import min_image

    rng = np.random.default_rng(4)
    box = np.array([3.0, 3.0, 3.0])
    for _ in range(100):
        d = rng.uniform(-3, 3, 3)
        got = le_min_image(*d, *box, *(1.0 / box), 0.0)[:3]
        assert got == tuple(min_image(d[a], box[a], 1.0 / box[a]) for a in range(3))


@pytest.mark.parametrize("seed", [1, 2])
def test_neighbour_list_contacts_equal_brute_force_as_offset_slides(seed):
    mat = Material.from_k_star(d=D, rho=RHO, k_star=1e4, shear_rate=RATE, e=0.7)
    eng = engine_for(sheared_state(600, 0.55, 0.3, seed=seed, mat=mat), mat)
    for _ in range(4):
        eng.advance(700)  # strain ≈ 0.23 each: the offset sweeps a good part of the box
        ij, _ = eng.contacts()
        got = {tuple(p) for p in np.sort(ij, axis=1)}
        want = {tuple(p) for p in brute_force_contacts(eng.x, eng.radius, eng.box, True, eng.offset)}
        assert got == want and len(want) > 50


def test_single_particle_crossing_keeps_its_peculiar_velocity():
    mat = Material(d=D, rho=RHO, k=1e3, e=0.7)
    L = 8 * D
    box = np.full(3, L)
    x = np.array([[0.3 * L, L - 0.01 * D, 0.5 * L], [0.8 * L, 0.4 * L, 0.1 * L]])
    v = np.array([[0.01, 0.2, 0.003], [0.0, 0.0, 0.0]])
    v[:, 0] += streaming_velocity(x[:, 1], RATE, box)
    st = State(x=x, v=v, radius=0.5 * D, mass=mat.mass, box=box)
    eng = engine_for(st, mat)
    c0 = peculiar(eng.x, eng.velocities(), RATE, box)[eng.ids == 0][0]
    x0 = eng.x[eng.ids == 0][0].copy()
    eng.advance(40)
    k = int(np.nonzero(eng.ids == 0)[0][0])
    assert eng.net_crossings == 1 and eng.x[k, 1] < 0.5 * L, "crossed through y = L once"
    c1 = peculiar(eng.x, eng.velocities(), RATE, box)[k]
    travelled = 40 * eng.dt
    # a free particle's peculiar velocity drifts as dc_x/dt = −γ̇ c_y (it moves through the mean
    # profile); across the boundary it is continuous: without the γ̇L jump it would be off by γ̇L
    want_c = c0 - np.array([RATE * c0[1] * travelled, 0.0, 0.0])
    assert np.allclose(c1, want_c, rtol=0, atol=1e-12)
    # it re-entered at the bottom shifted back by the image offset δ (mod L)
    want_x = (x0[0] + travelled * (c0[0] + RATE * (x0[1] - 0.5 * L)) - eng.offset) % L
    assert eng.x[k, 0] == pytest.approx(want_x, abs=1e-12)


def test_image_offset_is_shear_rate_box_time_mod_box():
    box = np.array([2.0, 3.0, 1.0])
    assert image_offset(0.5, box, 1.0) == pytest.approx(1.5)
    assert image_offset(0.5, box, 2.0) == pytest.approx(1.0)  # 3.0 mod 2.0


# ------------------------------------------------------------------------------------------ momentum, energy
def _sheared_elastic(n=400, phi=0.3, k_star=1e5, T_star=1.0):
    mat = Material.from_k_star(d=D, rho=RHO, k_star=k_star, shear_rate=RATE, e=1.0)
    return mat, engine_for(sheared_state(n, phi, T_star, mat=mat), mat)


def test_x_momentum_changes_only_by_boundary_crossings():
    mat, eng = _sheared_elastic(phi=0.45, k_star=1e4)
    P0 = (eng.mass[:, None] * eng.velocities()).sum(axis=0)
    eng.advance(4000)
    P1 = (eng.mass[:, None] * eng.velocities()).sum(axis=0)
    jump = mat.mass * RATE * eng.box[1]
    assert eng.net_crossings != 0
    assert P1[0] - P0[0] == pytest.approx(-jump * eng.net_crossings, abs=1e-12 * jump * 400)
    assert abs(P1[1] - P0[1]) < 1e-14 and abs(P1[2] - P0[2]) < 1e-14


def test_elastic_stiff_shear_heating_equals_tau_gamma_dot():
    """e = 1, frictionless, k* = 1e5: d(E_kin + E_el)/dt from peculiar velocities = τ γ̇ V (1 %)."""
    mat, eng = _sheared_elastic()
    V = float(np.prod(eng.box))
    E, W = [], []
    for _ in range(1200):  # strain ≈ 0.6
        m = eng.measure()
        E.append(m["E_kin"] + m["E_el"])
        W.append(m["tau_xy"] * RATE * V)
        eng.advance(5)
    E, W = np.array(E), np.array(W)
    dt = 5 * eng.dt
    heating = float(np.sum(0.5 * (W[1:] + W[:-1])) * dt)
    gain = E[-1] - E[0]
    assert gain > 0.2 * E[0], "the gas heats up appreciably"
    assert gain == pytest.approx(heating, rel=1e-2)


# ------------------------------------------------------------------------------------------ kinetic theory, steady
def shear_case(n, phi, e, k_star, strain, mu=0.0, sample=200, seed=1, T_star0=0.5):
    return case_from_dict({
        "material": {"d": D, "rho": RHO, "k_star": k_star, "e": e, "mu": mu},
        "system": {"n_particles": n, "phi": phi, "seed": seed},
        "initial": {"T_k": T_star0 * (D * RATE) ** 2},
        "run": {"strain": strain, "sample_every": strain / sample / RATE},
        "flow": {"kind": "shear", "shear_rate": RATE, "steady_after_strain": strain / 3},
    })


def test_dilute_shear_approaches_kinetic_theory():
    """φ = 0.05, e = 0.8, k* = 1e4 (t_c/t_f ≈ 0.02) against classical kinetic theory (Garzó–Dufty J, ℓ = 1).

    Two statements with their tolerances:

    * the collisional dissipation Γ(φ, T_k) of kinetic theory evaluated at the DEM's own T_k equals the
      DEM's heating rate τγ̇ (energy balance of the steady state): 5 %. This is the Enskog dissipation
      and holds in the dilute, stiff limit.
    * T* and τ* against the Navier–Stokes (Table-1) steady state: T* within 30 %, τ* within 40 %.
      Measured: T* 11.7 ± 0.3 vs 15.0 (−22 %), τ* 0.282 ± 0.010 vs 0.402 (−30 %; −26 % in a longer
      N = 600 run). At e = 0.8 dilute simple shear is non-Newtonian (P_xx/p = 1.28, P_yy/p = 0.84
      measured) and the viscosity at the DEM's T_k is ~20 % below the Navier–Stokes one (shear
      thinning), so these are measured deviations of the theory, stated, not agreement; closer to
      e = 1 they shrink (slow test at e = 0.95: T* −8 to −10 %).
    """
    case = shear_case(400, 0.05, 0.8, 1e4, strain=12.0, T_star0=12.0)
    _check_dilute(case, tol_state=0.30, tol_tau=0.40)


def _check_dilute(case, tol_state, tol_tau=None):
    from sskt import model
    from sskt.flows import steady_shear

    res = run(case, progress=False)
    m = res.summary["mean"]
    mat = case.material_obj()
    phi = case.system.phi
    kt = model("classical", mat, J="garzo-dufty")
    gamma = float(kt.dissipation(phi, m["T_k"]))
    heating = m["tau_xy"] * RATE
    theory = steady_shear(kt, phi, RATE, correlation_length="one")
    T_th, tau_th = float(theory.T_star), float(theory.tau_star)
    se = res.summary["stderr"]
    msg = (f"DEM T* = {m['T_star']:.4g} ± {se['T_star']:.2g}, tau* = {m['tau_star']:.4g} ± {se['tau_star']:.2g}; "
           f"KT T* = {T_th:.4g}, tau* = {tau_th:.4g}; Gamma_KT(T_k DEM) = {gamma:.4g} vs tau gdot = {heating:.4g} "
           f"± {se['tau_xy'] * RATE:.2g} W/m^3")
    print(msg)
    # 5 % or three standard errors of the DEM's window mean, whichever is larger
    assert abs(gamma - heating) <= max(0.05 * heating, 3 * se["tau_xy"] * RATE), msg
    assert m["T_star"] == pytest.approx(T_th, rel=tol_state), msg
    assert m["tau_star"] == pytest.approx(tau_th, rel=tol_tau if tol_tau is not None else tol_state), msg
    return m, T_th, tau_th


@pytest.mark.slow
def test_quasi_elastic_dilute_shear_approaches_kinetic_theory():
    """e = 0.95, φ = 0.05, k* = 1e6: closer to the Navier–Stokes kinetic theory than at e = 0.8.

    Measured (two runs, N = 400 and 600, strain 30): T* 48.9 ± 0.3 and 47.9 vs KT 53.4 (−8 to −10 %,
    against −20 % at e = 0.8); τ* 0.67 and 0.59 vs 0.73 (−8 to −20 %: the shear stress of a dilute gas
    is noisy and its block error underestimates the run-to-run spread). Tolerances: T* 12 %, τ* 25 %.
    Stiff on purpose: at k* = 1e4 this hot gas has t_c/t_f ≈ 0.04 and the collision rate is reduced
    by the soft contacts (SSKT's f/f_KT; conventions §11), which is not a hard-sphere result.
    """
    _check_dilute(shear_case(400, 0.05, 0.95, 1e6, strain=30.0, T_star0=40.0), tol_state=0.12, tol_tau=0.25)


def test_quick_steady_state_run(tmp_path):
    """N = 1000, φ = 0.5, e = 0.7, k* = 1e4: a steady, homogeneous shear with error bars on every column."""
    res = run(shear_case(1000, 0.5, 0.7, 1e4, strain=5.0, sample=100), progress=False, out=tmp_path)
    s = res.summary
    for c in ("T_star", "p_star", "tau_star", "tau_over_p", "coordination", "tDEM_over_tc", "P_xx", "P_yz"):
        assert math.isfinite(s["mean"][c]) and math.isfinite(s["stderr"][c]), c
    assert s["stderr"]["T_star"] < 0.05 * s["mean"]["T_star"]
    assert s["shear"]["profile"]["linear"]
    assert abs(s["shear"]["profile"]["slope_over_shear_rate"] - 1.0) < 0.1
    assert 0.1 < s["mean"]["tau_over_p"] < 1.0
    assert s["mean"]["tDEM_over_tc"] > 1.0  # dense: contacts outlast a binary t_c
    assert abs(s["mean"]["P_xy_antisym"]) < 1e-12 * s["mean"]["p"]  # central forces: symmetric to rounding
    for f in ("series.csv", "summary.json", "velocity_profile.csv", "case.resolved.toml", "checkpoint.npz"):
        assert (tmp_path / f).is_file()
    # the stress is positive-definite-ish: normal stresses dominate, p = tr P / 3
    m = s["mean"]
    assert m["p"] == pytest.approx((m["P_xx"] + m["P_yy"] + m["P_zz"]) / 3, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("k_star", [1e3, 1e5])
def test_table2_case_research_size(k_star, tmp_path):
    """φ = 0.6, e = 0.7 (Table 2): reported, not asserted against the paper (the DEM is the judge).

    Measured (N = 2000; strain 40 at k* = 1e3, 20 at 1e5; window from a third of it):
    k* = 1e3: T* 0.580 ± 0.003, p* 11.21 ± 0.06, τ* 3.28 ± 0.02, τ/p 0.293 ± 0.001, t_DEM/t_c 2.58
    (Table 2 quotes 0.58, 11.14, 3.26, 0.2926); k* = 1e5: T* 0.81 ± 0.01, p* 41.5 ± 0.9,
    τ* 11.8 ± 0.3, τ/p 0.284 ± 0.002, t_DEM/t_c 2.22 (N = 4000: 0.794 ± 0.006, 40.5 ± 0.5, 11.5 ± 0.1).
    """
    strain = 40.0 if k_star < 1e4 else 20.0
    res = run(shear_case(2000, 0.6, 0.7, k_star, strain=strain, sample=400), progress=False, out=tmp_path)
    s = res.summary
    assert s["shear"]["profile"]["linear"]
    print({c: (s["mean"][c], s["stderr"][c]) for c in ("T_star", "p_star", "tau_star", "tau_over_p", "tDEM_over_tc")})


def test_examples_load_and_cli_runs_a_small_shear_case(tmp_path):
    from pathlib import Path

    from sskt.cli import main
    from sskt.dem import load_case

    root = Path(__file__).resolve().parents[1] / "examples"
    c = load_case(root / "shear.toml")
    assert c.flow.kind == "shear" and c.k == pytest.approx(1e3 * RHO * D**3 * RATE**2)
    assert load_case(root / "shear_friction.toml").material.mu == 0.5
    small = tmp_path / "small.toml"
    small.write_text((root / "shear.toml").read_text().replace("n_particles = 2000", "n_particles = 250")
                     .replace("strain = 40.0", "strain = 0.5").replace("steady_after_strain = 10.0",
                                                                       "steady_after_strain = 0.1"))
    out = tmp_path / "out"
    assert main(["dem", "run", str(small), "--out", str(out), "--quiet"]) == 0
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["shear"]["k_star"] == pytest.approx(1e3) and "profile" in s["shear"]


def test_banding_criterion_flags_a_nonlinear_profile():
    from sskt.dem.run.sheared import profile_test

    rng = np.random.default_rng(0)
    L, nb = 0.01, 8
    y = (np.arange(nb) + 0.5) / nb * L
    linear = RATE * (y - 0.5 * L) + 1e-4 * RATE * L * rng.normal(size=(200, nb))
    ok = profile_test(linear, RATE, L)
    assert ok["linear"] and abs(ok["slope_over_shear_rate"] - 1) < 0.01
    # a band: the lower half at rest, all the shear in the upper half
    band = np.where(y < 0.5 * L, -0.5 * RATE * L, RATE * (2 * y - 1.5 * L))
    bad = profile_test(band + 1e-4 * RATE * L * rng.normal(size=(200, nb)), RATE, L)
    assert not bad["linear"] and bad["max_deviation_over_gdotL"] > 0.1
