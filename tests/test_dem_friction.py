"""Frictional contacts: μ = 0 is the frictionless engine exactly, oblique collisions, energy accounting, restart."""

import math

import numpy as np
import pytest

from sskt import Material
from sskt.dem import case_from_dict, run
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine
from sskt.dem.engine.engine_shear import ShearEngine
from sskt.dem.engine.friction import FrictionParams, sphere_inertia
from sskt.dem.run.init import maxwellian, random_packing
from sskt.dem.engine.lees_edwards import streaming_velocity
from sskt.dem.engine.state import State

D, RHO, RATE = 1e-3, 2500.0, 10.0


def dense_state(mat, n=500, phi=0.5, seed=2, rate=0.0, T=1e-3):
    x, box = random_packing(n, phi, seed=seed, d=D)
    mass = np.full(n, mat.mass)
    v = maxwellian(n, T, mass, np.random.default_rng([seed, 3]))
    v[:, 0] += streaming_velocity(x[:, 1], rate, box)
    return State(x=x, v=v, radius=0.5 * D, mass=mass, box=box)


# ------------------------------------------------------------------------------------------ μ = 0
def test_mu_zero_frictional_kernel_is_the_frictionless_kernel_bit_for_bit():
    mat = Material.from_k_star(d=D, rho=RHO, k_star=1e4, shear_rate=RATE, e=0.7, mu=0.0)
    st = dense_state(mat, rate=RATE, T=(D * RATE) ** 2)
    dt, skin = mat.contact_time / 50, 0.1 * D
    plain = ShearEngine(st, ContactParams.from_material(mat), dt, skin, shear_rate=RATE)
    fric = ShearEngine(st, ContactParams.from_material(mat), dt, skin, shear_rate=RATE,
                       friction=FrictionParams.from_material(mat))
    for eng in (plain, fric):
        eng.advance(3000)
    assert np.array_equal(plain.x, fric.x) and np.array_equal(plain.velocities(), fric.velocities())
    assert np.all(fric.spins() == 0.0)
    assert plain.take_events().tolist() == fric.take_events().tolist()


def test_unsheared_frictionless_kernel_reproduces_the_periodic_engine():
    """γ̇ = 0, μ = 0: the Lees–Edwards kernel is the periodic engine (bit for bit when both build
    their rows in the same order; in any case to rounding over a short run)."""
    mat = Material(d=D, rho=RHO, k=1e3, e=0.8)
    st = dense_state(mat, T=1e-2)
    dt, skin = mat.contact_time / 50, 0.1 * D
    per = Engine(st, ContactParams.from_material(mat), dt, skin)
    she = ShearEngine(st, ContactParams.from_material(mat), dt, skin, shear_rate=0.0)
    per.advance(400)
    she.advance(400)
    a = per.to_state().sorted_by_id()
    b = she.to_state().sorted_by_id()
    assert np.allclose(a.x, b.x, rtol=0, atol=1e-12 * D)
    assert np.allclose(a.v, b.v, rtol=1e-9, atol=1e-12)
    assert per.take_events()[:3].tolist() == she.take_events()[:3].tolist()


# ------------------------------------------------------------------------------------------ one collision
def spin_collision(e, mu, spin_speed, V=0.5, k=1e3, n_per_tc=200):
    """Head-on approach at V; sphere 0 spins about z so its contact point moves tangentially (y).

    Returns (material, u_t before, u_t after, Δv_n, engine, E_before).
    """
    mat = Material(d=D, rho=RHO, k=k, e=e, mu=mu)
    r = 0.5 * D
    L = 12 * D
    x = np.array([[0.5 * L - 0.52 * D, 0.5 * L, 0.5 * L], [0.5 * L + 0.52 * D, 0.5 * L, 0.5 * L]])
    v = np.array([[0.5 * V, 0.0, 0.0], [-0.5 * V, 0.0, 0.0]])
    omega = np.array([[0.0, 0.0, spin_speed / r], [0.0, 0.0, 0.0]])
    st = State(x=x, v=v, radius=r, mass=mat.mass, box=np.full(3, L), omega=omega)
    dt = mat.contact_time / n_per_tc
    eng = ShearEngine(st, ContactParams.from_material(mat), dt, 0.1 * D,
                      friction=FrictionParams.from_material(mat), steps_per_contact=n_per_tc)
    I = sphere_inertia(mat.mass, r)

    def contact_point_velocity():
        o = np.argsort(eng.ids)
        vv, ww = eng.velocities()[o], eng.spins()[o]
        n = np.array([-1.0, 0.0, 0.0])  # from 1 to 0 (normal of the pair (0, 1)) before/after, head-on
        return (vv[0] - vv[1]) - np.cross(r * ww[0] + r * ww[1], n), vv[0] - vv[1]

    def energy():
        return 0.5 * mat.mass * float((eng.velocities() ** 2).sum()) + 0.5 * I * float((eng.spins() ** 2).sum())

    u0, w0 = contact_point_velocity()
    E0 = energy()
    steps = int((0.04 * D / V + 2 * mat.contact_time) / dt)
    eng.advance(steps)
    u1, w1 = contact_point_velocity()
    return mat, u0, u1, w1[0] - w0[0], eng, E0, energy()


def test_sticking_collision_reverses_tangential_velocity_at_e1():
    """k_t/k_n = 2/7, solid spheres: tangential and normal periods match, so with μ → ∞ and no
    damping the contact-point tangential velocity is exactly reversed (tangential restitution +1)."""
    mat, u0, u1, dvn, eng, E0, E1 = spin_collision(1.0, 1e6, 0.02)
    assert u1[1] / u0[1] == pytest.approx(-1.0, abs=1e-2)
    assert E1 == pytest.approx(E0, rel=1e-3)
    ev = eng.take_events()
    assert ev[0] == 1 and ev[1] == 1


def test_sticking_collision_with_damping_matches_the_tangential_oscillator():
    """e = 0.7, η_t = ½η_n: the tangential oscillator (mass m/7, k_t, η_t) over one contact time t_c."""
    mat, u0, u1, dvn, eng, E0, E1 = spin_collision(0.7, 1e6, 0.02)
    m_t = mat.mass / 7.0
    fr = FrictionParams.from_material(mat)
    w0 = math.sqrt(fr.k_t / m_t)
    beta = fr.eta_t / (2.0 * math.sqrt(fr.k_t * m_t))
    wd = w0 * math.sqrt(1.0 - beta**2)
    tc = mat.contact_time
    want = math.exp(-beta * w0 * tc) * (math.cos(wd * tc) - beta / math.sqrt(1 - beta**2) * math.sin(wd * tc))
    assert u1[1] / u0[1] == pytest.approx(want, abs=1e-2)
    assert abs(dvn) / 0.5 == pytest.approx(1.0 + 0.7, rel=5e-3)  # normal restitution unchanged


def test_sliding_collision_obeys_the_coulomb_impulse():
    """e = 1, μ = 0.1, fast spin: sliding throughout, so the tangential impulse is μ × the normal one and
    the contact-point tangential velocity changes by 3.5 μ |Δv_n| (identical solid spheres)."""
    mu = 0.1
    mat, u0, u1, dvn, eng, E0, E1 = spin_collision(1.0, mu, 0.5)
    change = abs(u1[1] - u0[1])
    assert change == pytest.approx(3.5 * mu * abs(dvn), rel=5e-3)
    assert abs(u1[1]) < abs(u0[1]) and np.sign(u1[1]) == np.sign(u0[1]), "still sliding the same way"
    assert E1 < E0


@pytest.mark.parametrize("e, mu, spin", [(0.8, 0.3, 0.3), (0.7, 0.1, 0.5), (0.9, 0.5, 0.05)])
def test_energy_dissipated_equals_dashpot_and_sliding_work(e, mu, spin):
    mat, u0, u1, dvn, eng, E0, E1 = spin_collision(e, mu, spin)
    d = eng.take_dissipation()
    lost = E0 - E1
    assert lost > 0
    assert d.sum() == pytest.approx(lost, rel=1e-2), f"normal {d[0]:.4g}, tangential {d[1]:.4g}, sliding {d[2]:.4g} J"


# ------------------------------------------------------------------------------------------ runs
def frictional_case(mu=0.3, strain=2.0, n=400):
    return case_from_dict({
        "material": {"d": D, "rho": RHO, "k_star": 1e4, "e": 0.7, "mu": mu},
        "system": {"n_particles": n, "phi": 0.5, "seed": 3},
        "initial": {"T_k": 0.5 * (D * RATE) ** 2},
        "run": {"strain": strain, "sample_every": strain / 40 / RATE},
        "flow": {"kind": "shear", "shear_rate": RATE, "steady_after_strain": strain / 3},
        "output": {"checkpoint_every": strain / 4 / RATE},
    })


def test_frictional_shear_resumes_bit_identically(tmp_path):
    case = frictional_case()
    full = run(case, progress=False, out=tmp_path / "full")
    part = run(case, progress=False, out=tmp_path / "part", stop_after_steps=case.n_steps // 2)
    assert part.summary["run"]["stopped_early"]
    resumed = run(None, resume=tmp_path / "part", progress=False)
    for c in ("T_k", "p", "tau_xy", "T_r", "sliding_fraction", "coordination"):
        assert np.array_equal(full.series[c], resumed.series[c], equal_nan=True), c
    s = full.summary["mean"]
    assert 0 < s["sliding_fraction"] < 1 and s["T_r"] > 0 and s["coordination"] > 0


def test_frictional_shear_energy_balance():
    """Frictional sheared run: shear work = Δ(kinetic + rotational + elastic) + dissipation (2 %)."""
    mat = Material.from_k_star(d=D, rho=RHO, k_star=1e4, shear_rate=RATE, e=0.7, mu=0.5)
    st = dense_state(mat, n=400, phi=0.45, rate=RATE, T=(D * RATE) ** 2)
    eng = ShearEngine(st, ContactParams.from_material(mat), mat.contact_time / 50, 0.1 * D, shear_rate=RATE,
                      friction=FrictionParams.from_material(mat))
    V = float(np.prod(eng.box))
    E, W = [], []
    diss = 0.0
    for it in range(801):
        if it:
            eng.advance(4)
            diss += eng.take_dissipation().sum()
        m = eng.measure()
        E.append(m["E_kin"] + m["E_el"] + m["E_el_t"] + m["E_rot"])
        # heating rate −P_yx γ̇ V with P_yx = P_xy(sym) − P_xy_antisym
        W.append(-(-m["tau_xy"] - m["P_xy_antisym"]) * RATE * V)
    E, W = np.array(E), np.array(W)
    work = float(np.sum(0.5 * (W[1:] + W[:-1])) * 4 * eng.dt)
    assert work == pytest.approx(E[-1] - E[0] + diss, rel=2e-2)
