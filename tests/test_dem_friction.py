"""Frictional contacts: μ = 0 is the frictionless law exactly, γ̇ = 0 the periodic boundary exactly, oblique collisions, energy accounting, restart."""

import math

import numpy as np
import pytest

from sskt import Material
from sskt.dem import case_from_dict, run
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine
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


# ------------------------------------------------------------------------------------------ invariants
def _assert_same_run(a, b):
    assert a.n_rebuilds == b.n_rebuilds and a.n_fused == b.n_fused
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v) and np.array_equal(a.f, b.f)
    assert np.array_equal(a.ids, b.ids)
    assert a.take_events().tolist() == b.take_events().tolist()
    assert np.array_equal(a.duration_histogram()[0], b.duration_histogram()[0])
    ha, hb = a.hist2[a.cur], b.hist2[b.cur]
    assert np.array_equal(ha[:2], hb[:2])  # start step and binary flag of every entry


@pytest.mark.parametrize("rate", [0.0, RATE])
def test_mu_zero_frictional_law_is_the_frictionless_law_bit_for_bit(rate):
    """μ = 0 with the tangential law and spins on: the same trajectory, events and histories, bit for bit,
    periodic and sheared."""
    mat = Material.from_k_star(d=D, rho=RHO, k_star=1e4, shear_rate=RATE, e=0.7, mu=0.0)
    st = dense_state(mat, rate=rate, T=(D * RATE) ** 2)
    dt, skin = mat.contact_time / 50, 0.1 * D
    plain = Engine(st, ContactParams.from_material(mat), dt, skin, shear_rate=rate)
    fric = Engine(st, ContactParams.from_material(mat), dt, skin, shear_rate=rate,
                  friction=FrictionParams.from_material(mat))
    for eng in (plain, fric):
        eng.advance(3000)
    _assert_same_run(plain, fric)
    assert np.all(fric.spins() == 0.0)
    assert plain.n_rebuilds > 5 and plain.n_fused > 2000


@pytest.mark.parametrize("rate", [0.0, RATE])
def test_every_spin_step_is_the_leapfrog_update(rate):
    """Every spin and its prediction are ω += Δt τ/I, ω̂ = ω + ½Δt τ/I bit for bit, step by step (fused
    and unfused steps, rebuilds, a gas where most particles have no torque at a given step)."""
    mat = Material(d=D, rho=RHO, k=1e3, e=0.8, mu=0.4)
    st = dense_state(mat, n=400, phi=0.25, T=1e-2, rate=rate)
    st.omega = np.random.default_rng(7).normal(size=(st.n, 3)) * 1e-1 / D
    eng = Engine(st, ContactParams.from_material(mat), mat.contact_time / 50, 0.1 * D, shear_rate=rate,
                 friction=FrictionParams.from_material(mat))
    skipped = 0
    for _ in range(400):
        order = np.argsort(eng.ids)
        w, tq, inv_i = eng.w[order].copy(), eng.tq[order].copy(), eng.inv_inertia[order].copy()
        eng.advance(1)
        now = np.argsort(eng.ids)
        a = (eng.dt * inv_i)[:, None] * tq
        assert np.array_equal(eng.w[now], w + a)
        assert np.array_equal(eng.wp[now], (w + a) + 0.5 * a)
        skipped += int(np.sum(np.all(tq == 0.0, axis=1)))
    assert skipped > 0.5 * 400 * st.n  # most particles are out of contact at a step
    assert eng.n_rebuilds > 3 and 0 < eng.n_fused < 400
    assert np.abs(eng.spins()).max() > 0


@pytest.mark.parametrize("friction", [False, True])
def test_unsheared_lees_edwards_boundary_is_the_periodic_boundary_bit_for_bit(friction):
    """γ̇ = 0: the Lees–Edwards kernels (sliding-boundary wrap, image offset, peculiar-speed bound, the
    half list's shifted seam rows) give the periodic engine's run bit for bit, frictionless and frictional."""
    mat = Material(d=D, rho=RHO, k=1e3, e=0.8, mu=0.4)
    st = dense_state(mat, T=1e-2)
    st.omega = np.random.default_rng(5).normal(size=(st.n, 3)) * 1e-1 / D
    dt, skin = mat.contact_time / 50, 0.1 * D
    fr = FrictionParams.from_material(mat) if friction else None
    per = Engine(st, ContactParams.from_material(mat), dt, skin, friction=fr)
    she = Engine(st, ContactParams.from_material(mat), dt, skin, friction=fr, shear_rate=0.0, lees_edwards=True)
    assert she.sheared and not per.sheared
    per.advance(1500)
    she.advance(1500)
    _assert_same_run(per, she)
    assert np.array_equal(per.hist2[per.cur], she.hist2[she.cur])
    if friction:
        assert np.array_equal(per.spins(), she.spins()) and np.abs(per.spins()).max() > 0
    assert per.n_rebuilds > 3


def test_spring_history_is_independent_of_the_neighbour_list_schedule():
    """A dense sheared frictional packing with skins 0.1 d and 0.3 d: different rebuild steps, so pairs
    move between the two partners' rows at different times (the spring negated in the transfer). The
    two runs agree to rounding; a spring carried with the wrong sign would change the forces at O(1)."""
    mat = Material.from_k_star(d=D, rho=RHO, k_star=1e4, shear_rate=RATE, e=0.7, mu=0.5)
    st = dense_state(mat, n=600, phi=0.55, rate=RATE, T=(D * RATE) ** 2)
    dt = mat.contact_time / 50
    runs = []
    for skin in (0.1, 0.3):
        eng = Engine(st, ContactParams.from_material(mat), dt, skin * D, shear_rate=RATE,
                     friction=FrictionParams.from_material(mat))
        eng.advance(400)
        o = np.argsort(eng.ids)
        ij, h = eng.contacts()
        runs.append((eng.x[o], eng.velocities()[o], eng.spins()[o], eng.n_rebuilds, ij, h, eng.ids))
    (x1, v1, w1, nb1, ij1, h1, id1), (x2, v2, w2, nb2, ij2, h2, id2) = runs
    assert nb1 > nb2 >= 1
    assert np.abs(x1 - x2).max() < 1e-9 * D
    assert np.abs(w1 - w2).max() < 1e-6 * np.abs(w1).max()
    # the contacts' springs, by particle identities, in the (lower id, higher id) orientation
    def springs(ij, h, ids):
        a, b = ids[ij[:, 0]], ids[ij[:, 1]]
        s = np.where((a < b)[:, None], 1.0, -1.0) * h[:, 2:5]
        return {(min(p, q), max(p, q)): s[m] for m, (p, q) in enumerate(zip(a.tolist(), b.tolist()))}
    s1, s2 = springs(ij1, h1, id1), springs(ij2, h2, id2)
    assert s1.keys() == s2.keys() and len(s1) > 300
    scale = max(np.abs(v).max() for v in s1.values())
    assert max(np.abs(s1[k] - s2[k]).max() for k in s1) < 1e-6 * scale


# ------------------------------------------------------------------------------------------ one collision
def spin_collision(e, mu, spin_speed, V=0.5, k=1e3, n_per_tc=200, size_ratio=1.0):
    """Head-on approach at V; sphere 0 spins about z so its contact point moves tangentially (y).
    ``size_ratio``: radius of sphere 1 over that of sphere 0 (d/2), the same density.

    Returns (material, u_t before, u_t after, Δv_n, engine, E_before, E_after).
    """
    mat = Material(d=D, rho=RHO, k=k, e=e, mu=mu)
    r = 0.5 * D * np.array([1.0, size_ratio])
    mass = RHO * 4.0 / 3.0 * np.pi * r**3
    L = 12 * D
    gap = 1.04 * (r[0] + r[1])
    x = np.array([[0.5 * L - 0.5 * gap, 0.5 * L, 0.5 * L], [0.5 * L + 0.5 * gap, 0.5 * L, 0.5 * L]])
    v = np.array([[0.5 * V, 0.0, 0.0], [-0.5 * V, 0.0, 0.0]])
    omega = np.array([[0.0, 0.0, spin_speed / r[0]], [0.0, 0.0, 0.0]])
    st = State(x=x, v=v, radius=r, mass=mass, box=np.full(3, L), omega=omega)
    dt = mat.contact_time / n_per_tc
    eng = Engine(st, ContactParams.from_material(mat), dt, 0.1 * D, steps_per_contact=n_per_tc,
                 friction=FrictionParams.from_material(mat))
    I = sphere_inertia(mass, r)

    def contact_point_velocity():
        o = np.argsort(eng.ids)
        vv, ww = eng.velocities()[o], eng.spins()[o]
        n = np.array([-1.0, 0.0, 0.0])  # from 1 to 0 (normal of the pair (0, 1)) before/after, head-on
        return (vv[0] - vv[1]) - np.cross(r[0] * ww[0] + r[1] * ww[1], n), vv[0] - vv[1]

    def energy():
        o = np.argsort(eng.ids)
        return (0.5 * float((mass * (eng.velocities()[o] ** 2).sum(axis=1)).sum())
                + 0.5 * float((I * (eng.spins()[o] ** 2).sum(axis=1)).sum()))

    def angular_momentum():
        """(L_z of the pair about the origin, I ω_z of sphere 0) [kg m²/s]."""
        o = np.argsort(eng.ids)
        xx, vv, ww = eng.x[o], eng.velocities()[o], eng.spins()[o]
        return float((mass * (xx[:, 0] * vv[:, 1] - xx[:, 1] * vv[:, 0])).sum() + (I * ww[:, 2]).sum()), I[0] * ww[0, 2]

    u0, w0 = contact_point_velocity()
    E0 = energy()
    L0 = angular_momentum()
    steps = int((0.06 * D / V + 2 * mat.contact_time) / dt)
    eng.advance(steps)
    u1, w1 = contact_point_velocity()
    L1 = angular_momentum()
    eng.angular_momentum_change = (L1[0] - L0[0], L1[1] - L0[1])  # (of the pair, exchanged by sphere 0's spin)
    return mat, u0, u1, w1[0] - w0[0], eng, E0, energy()


def test_sticking_collision_reverses_tangential_velocity_at_e1():
    """k_t/k_n = 2/7, solid spheres: tangential and normal periods match, so with μ → ∞ and no
    damping the contact-point tangential velocity is exactly reversed (tangential restitution +1)."""
    mat, u0, u1, dvn, eng, E0, E1 = spin_collision(1.0, 1e6, 0.02)
    assert u1[1] / u0[1] == pytest.approx(-1.0, abs=1e-2)
    assert E1 == pytest.approx(E0, rel=1e-3)
    ev = eng.take_events()
    assert ev[0] == 1 and ev[1] == 1


@pytest.mark.parametrize("size_ratio", [0.6, 0.8])
def test_sticking_collision_of_unequal_spheres_reverses_tangential_velocity(size_ratio):
    """Unequal solid spheres: the tangential effective mass is m*/(1 + m*(r_i²/I_i + r_j²/I_j)) = (2/7) m*
    whatever the radii, so with k_t/k_n = 2/7, μ → ∞ and e = 1 the contact-point tangential velocity is
    reversed as for equal ones, if each sphere's torque arm, I and spin enter with its own radius. (Not
    exactly: the pair's normal turns during the contact, which the linear analysis leaves out; the
    reversal converges to 1.004–1.006 here, as for equal spheres, the same from 200 steps per t_c on.)"""
    mat, u0, u1, dvn, eng, E0, E1 = spin_collision(1.0, 1e6, 0.02, size_ratio=size_ratio, n_per_tc=800)
    assert u1[1] / u0[1] == pytest.approx(-1.0, abs=7e-3)
    assert E1 == pytest.approx(E0, rel=5e-5)
    # the pair's angular momentum: the torque arms r_i + r_j exceed the distance r_i + r_j − ξ between the
    # centres, so it changes by −∫ ξ n × F_t dt, about ξ/d of what the spins exchange (1–2 % here); the arm
    # r_i used for sphere j as well would change it by (r_i − r_j)/r_i of it (23 % at a ratio of 0.8)
    dL, exchanged = eng.angular_momentum_change
    assert abs(dL) < 0.05 * abs(exchanged)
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


@pytest.mark.parametrize("e, mu, spin", [(0.8, 0.3, 0.3), (0.7, 0.1, 0.5), (0.9, 0.5, 0.05), (0.95, 0.05, 1.0),
                                         (0.68, 0.18, 2.0), (0.9, 1e6, 0.05)])
@pytest.mark.parametrize("n_per_tc", [50, 400])
def test_energy_dissipated_equals_dashpot_and_sliding_work(e, mu, spin, n_per_tc):
    """The tallies of one collision (normal dashpot, tangential dashpot, sliding, and the spring energy a
    contact takes with it when it ends) add up to the kinetic and rotational energy lost, to ~10⁻³ at
    the default Δt = t_c/50 and as Δt² below it, sticking, sliding or both, at small μ too."""
    mat, u0, u1, dvn, eng, E0, E1 = spin_collision(e, mu, spin, n_per_tc=n_per_tc)
    d = eng.take_dissipation()
    lost = E0 - E1
    assert lost > 0
    tol = 3e-3 if n_per_tc == 50 else 1e-4
    assert d.sum() == pytest.approx(lost, rel=tol), f"normal {d[0]:.4g}, tangential {d[1]:.4g}, sliding {d[2]:.4g} J"
    if mu > 1e3:  # sticking throughout: no sliding loss but the spring energy the contact ends with
        assert d[2] < 1e-3 * d.sum()


@pytest.mark.parametrize("e", [0.7, 0.2])
def test_energy_dissipated_by_a_clipped_contact_equals_the_energy_lost(e):
    """With clip_attractive the normal force is zero at the end of a contact while the overlap closes: the
    elastic energy it gives up is lost, and the dashpot does no work. The tallies add up to the kinetic and
    rotational energy lost to 10⁻³ at Δt = t_c/200 (counting η_n ξ̇² there instead: several per cent too much)."""
    from sskt.dem.engine.friction import sphere_inertia

    mat = Material(d=D, rho=RHO, k=1e3, e=e, mu=0.3)
    r, m, L, V = 0.5 * D, mat.mass, 12 * D, 0.05
    n = 200
    dt = mat.contact_time / n
    x = np.array([[0.5 * L - r - 1.3 * V * dt, 0.5 * L, 0.5 * L], [0.5 * L + r + 1.3 * V * dt, 0.5 * L, 0.5 * L]])
    v = np.array([[0.5 * V, 0.2 * V, 0.0], [-0.5 * V, -0.2 * V, 0.0]])
    omega = np.array([[0.0, 0.0, 0.3 * V / r], [0.0, 0.0, 0.0]])
    st = State(x=x, v=v, radius=[r, r], mass=[m, m], box=np.full(3, L), omega=omega)
    eng = Engine(st, ContactParams.from_material(mat, clip_attractive=True), dt, 0.1 * D, steps_per_contact=n,
                 friction=FrictionParams.from_material(mat))
    inertia = sphere_inertia(m, r)

    def energy():
        return 0.5 * m * float((eng.velocities() ** 2).sum()) + 0.5 * inertia * float((eng.spins() ** 2).sum())

    E0 = energy()
    eng.advance(3 * n)
    ev = eng.take_events()
    assert ev[0] == 1 and ev[1] == 1
    d = eng.take_dissipation()
    assert d.sum() == pytest.approx(E0 - energy(), rel=1e-3)


@pytest.mark.parametrize("e", [0.9, 0.7])
def test_the_tangential_contact_is_as_accurate_as_the_normal_one(e):
    """A sticking collision (μ → ∞) of small amplitude (overlap 10⁻⁶ d) against the exact tangential
    oscillator (mass (2/7) m_eff, k_t, η_t) over t_c, averaged over 8 places in a step where the contact
    begins: at Δt = t_c/50 the contact-point velocity is restored to 2·10⁻³, at t_c/100 to 5·10⁻⁴, second
    order (the spring advanced by the half-step velocities that moved the pair; advanced by the predicted
    full-step velocity instead, it is 5 % off)."""
    k = 1e3
    mat = Material(d=D, rho=RHO, k=k, e=e, mu=1e6)
    r = 0.5 * D
    m_eff = 0.5 * mat.mass
    fr = FrictionParams.from_material(mat)
    m_t = m_eff / 3.5
    w0 = math.sqrt(fr.k_t / m_t)
    beta = fr.eta_t / (2.0 * math.sqrt(fr.k_t * m_t))
    wd = w0 * math.sqrt(1.0 - beta**2)
    tc = mat.contact_time
    want = math.exp(-beta * w0 * tc) * (math.cos(wd * tc) - beta / math.sqrt(1 - beta**2) * math.sin(wd * tc))
    for n, tol in ((50, 2e-3), (100, 5e-4)):
        dt = tc / n
        V = 1e-6 * D * math.sqrt(k / m_eff)
        L = 12 * D
        u = np.array([0.5 * V, 0.25 * V, 0.0])
        got = []
        for phase in (np.arange(8) + 0.5) / 8:
            gap = (1.5 + 0.5 * phase) * V * dt  # each sphere's; the overlap begins at this fraction of the fourth step
            st = State(x=[[0.5 * L - r - gap, 0.5 * L, 0.5 * L], [0.5 * L + r + gap, 0.5 * L, 0.5 * L]],
                       v=[u, -u], radius=[r, r], mass=[mat.mass, mat.mass], box=np.full(3, L), omega=np.zeros((2, 3)))
            eng = Engine(st, ContactParams.from_material(mat), dt, 0.1 * D, friction=fr)
            eng.advance(3 * n)
            o = np.argsort(eng.ids)
            v, w = eng.velocities()[o], eng.spins()[o]
            vc = (v[0] - v[1]) - np.cross(r * w[0] + r * w[1], np.array([-1.0, 0.0, 0.0]))
            got.append(vc[1] / (0.5 * V))
        assert np.mean(got) == pytest.approx(want, rel=tol), n


def test_a_contact_starts_its_tangential_spring_where_its_overlap_begins():
    """A sticking collision (μ → ∞) of unequal spheres at e = 0.25, small amplitude (overlap 10⁻⁵ d), against
    the exact tangential oscillator (mass (2/7) m_eff, k_t, η_t of the pair) over the pair's t_c, averaged over
    8 places in a step where the contact begins: the mean is within 10⁻⁴ of the exact value at Δt = t_c/50
    and t_c/100. A spring advanced over the whole step in which the contact begins starts as if the contact
    had begun up to a step earlier: 2.8·10⁻³ and 1.4·10⁻³ off, an error of first order in Δt."""
    e, k = 0.25, 300.0
    mat = Material(d=D, rho=RHO, k=k, e=e, mu=1e6)
    r = np.array([0.5 * D, 0.8 * D])
    mass = np.array([RHO, 3000.0]) * 4.0 / 3.0 * np.pi * r**3
    m_eff = mass[0] * mass[1] / mass.sum()
    ln_e = math.log(e)
    beta_t = 1.75 * -ln_e / math.sqrt(math.pi**2 + ln_e**2)  # η_t = ½ η_n on the mass (2/7) m_eff
    wd_tc = math.sqrt(1.0 - beta_t**2) * math.sqrt(math.pi**2 + ln_e**2)  # ω₀ = 1, t_c = √(π² + ln² e)
    want = math.exp(-beta_t * math.sqrt(math.pi**2 + ln_e**2)) * (
        math.cos(wd_tc) - beta_t / math.sqrt(1 - beta_t**2) * math.sin(wd_tc))
    w0 = math.sqrt(k / m_eff)
    tc = math.sqrt(math.pi**2 + ln_e**2) / w0
    V = 1e-5 * D * w0
    u = np.array([V, 0.6 * V, 0.0])  # relative velocity of sphere 0 to sphere 1
    L = 12 * D
    for n in (50, 100):
        dt = tc / n
        got = []
        for phase in (np.arange(8) + 0.5) / 8:
            gap = r.sum() + (2.0 + phase) * V * dt  # the overlap begins at this fraction of the third step
            x = np.array([[0.5 * L - mass[1] / mass.sum() * gap, 0.5 * L, 0.5 * L],
                          [0.5 * L + mass[0] / mass.sum() * gap, 0.5 * L, 0.5 * L]])
            v = np.array([mass[1] * u, -mass[0] * u]) / mass.sum()
            st = State(x=x, v=v, radius=r, mass=mass, box=np.full(3, L), omega=np.zeros((2, 3)))
            eng = Engine(st, ContactParams.from_material(mat), dt, 0.1 * D, steps_per_contact=n,
                         friction=FrictionParams.from_material(mat))
            eng.advance(2 * n)
            ev = eng.take_events()
            assert ev[0] == 1 and ev[1] == 1
            o = np.argsort(eng.ids)
            vv, w = eng.velocities()[o], eng.spins()[o]
            vc = (vv[0] - vv[1]) - np.cross(r[0] * w[0] + r[1] * w[1], np.array([-1.0, 0.0, 0.0]))
            got.append(vc[1] / u[1])
        assert np.mean(got) == pytest.approx(want, abs=1e-4), n


def test_a_frictional_engine_at_mu_zero_holds_no_tangential_spring():
    """μ = 0 with the tangential law on (Python API): the Coulomb limit is zero, so the spring stores
    nothing (no tangential elastic energy) and nothing is tallied as tangential or sliding loss."""
    mat = Material(d=D, rho=RHO, k=1e3, e=0.7, mu=0.0)
    r = 0.5 * D
    L = 12 * D
    x = np.array([[0.5 * L - 0.52 * D, 0.5 * L, 0.5 * L], [0.5 * L + 0.52 * D, 0.5 * L, 0.5 * L]])
    v = np.array([[0.25, 0.3, 0.0], [-0.25, -0.3, 0.0]])
    st = State(x=x, v=v, radius=np.full(2, r), mass=np.full(2, mat.mass), box=np.full(3, L),
               omega=np.array([[0.0, 0.0, 500.0], [0.0, 0.0, 0.0]]))
    dt = mat.contact_time / 50
    eng = Engine(st, ContactParams.from_material(mat), dt, 0.1 * D, friction=FrictionParams(0.0, 2 / 7 * mat.k,
                                                                                           0.5 * mat.eta_n))
    seen = False
    for _ in range(200):
        eng.advance(1)
        m = eng.measure(D, RHO)
        if m["n_contacts"]:
            seen = True
            assert m["E_el_t"] == 0.0
    assert seen
    d = eng.take_dissipation()
    assert d[0] > 0 and d[1] == 0.0 and d[2] == 0.0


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


def test_a_frictional_state_given_to_a_frictionless_case_is_warned_of_dropping_its_springs():
    """A frictionless case runs without the tangential springs and spins of a frictional run's state, and
    says so; a frictional case takes them in without a word."""
    import warnings

    st = run(frictional_case(strain=0.5, n=200), progress=False).state
    assert st.contacts_ij.shape[0] and np.any(st.contacts_hist[:, 2:5] != 0.0)
    m = int(np.count_nonzero(np.any(st.contacts_hist[:, 2:5] != 0.0, axis=1)))
    frictionless = frictional_case(mu=0.0, strain=0.1, n=200)
    with pytest.warns(UserWarning, match=rf"^given state: the tangential springs of its {m} contacts and its spins "
                                         r"are dropped: \[material\] mu = 0 runs without friction"):
        run(frictionless, state=st, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run(frictional_case(strain=0.1, n=200), state=st, progress=False)


def test_the_softest_tangential_spring_allowed_runs_to_the_end_with_finite_results(tmp_path):
    """At [contact] kt_over_kn = KT_OVER_KN_MIN the spring the Coulomb cap leaves, −(F_t + η_t v_t)/k_t, is 10⁶
    times longer than at k_t = k; the run still ends with every sampled quantity finite (the first sample's
    sliding fraction aside, 0/0 before the first contact), and slides."""
    from sskt.dem.run.limits import KT_OVER_KN_MIN

    case = case_from_dict({**frictional_case(mu=0.5).model_dump(), "contact": {"kt_over_kn": KT_OVER_KN_MIN}})
    res = run(case, progress=False, out=tmp_path)
    for c in ("T_k", "T_e", "p", "tau_xy", "T_r", "sliding_fraction"):
        assert np.all(np.isfinite(res.series[c][1:])), c
    m = res.summary["mean"]
    assert m["sliding_fraction"] > 0 and m["T_r"] > 0 and m["p"] > 0


@pytest.mark.parametrize("poly", [False, True])
def test_frictional_shear_energy_balance(poly):
    """Frictional sheared run: shear work = Δ(kinetic + rotational + elastic) + dissipation (2 %); with
    ``poly``, radii spread over 0.75–1 of d/2 with masses and moments of inertia per particle. (A torque
    arm wrong by r_i − r_j cancels out of this budget over the many pairs of either order; the collision
    of two unequal spheres above is the test of the arms.)"""
    mat = Material.from_k_star(d=D, rho=RHO, k_star=1e4, shear_rate=RATE, e=0.7, mu=0.5)
    st = dense_state(mat, n=400, phi=0.45, rate=RATE, T=(D * RATE) ** 2)
    if poly:
        s = np.random.default_rng(7).uniform(0.75, 1.0, st.n)  # shrunk from the packing: no overlap
        st = State(x=st.x, v=st.v, radius=0.5 * D * s, mass=st.mass * s**3, box=st.box)
    eng = Engine(st, ContactParams.from_material(mat), mat.contact_time / 50, 0.1 * D, shear_rate=RATE,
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
    if poly:
        assert np.ptp(eng.radius) > 0.1 * D and np.ptp(eng.inertia) > 0
        assert np.allclose(eng.inertia, sphere_inertia(eng.mass, eng.radius), rtol=1e-15, atol=0)
        assert eng.measure()["E_rot"] > 0


def test_cli_prints_no_steady_shear_line_for_a_periodic_frictional_run(tmp_path, capsys):
    """A frictional gas is not sheared: `sskt dem run` prints its window means, not "steady shear: n/a"."""
    from sskt.cli import main

    case = case_from_dict({
        "material": {"d": D, "rho": RHO, "k": 1e3, "e": 0.9, "mu": 0.3},
        "system": {"n_particles": 200, "phi": 0.3, "seed": 3},
        "initial": {"T_k": 1e-2},
        "run": {"duration": 1e-3},
    })
    (tmp_path / "case.toml").write_text(case.to_toml())
    rc = main(["dem", "run", str(tmp_path / "case.toml"), "--out", str(tmp_path / "o"), "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "window means T_k" in out and "steady shear" not in out, out
