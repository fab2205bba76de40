"""One binary LSD collision against the closed form (conventions §1): t_c and e within 0.5 % at n = 50."""

import math

import numpy as np
import pytest

from sskt import Material
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine
from sskt.dem.engine.state import State


def collide(e: float, n_per_tc: float = 50.0, clip: bool = False, impact_parameter: float = 0.0, V: float = 0.5):
    """Two spheres approaching at relative speed V [m/s]; returns (engine, material, V_out_normal)."""
    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=e)
    L = 12 * mat.d
    b = impact_parameter * mat.d
    x = np.array([[0.5 * L - 0.55 * mat.d, 0.5 * L, 0.5 * L], [0.5 * L + 0.55 * mat.d, 0.5 * L + b, 0.5 * L]])
    v = np.array([[0.5 * V, 0.0, 0.0], [-0.5 * V, 0.0, 0.0]])
    st = State(x=x, v=v, radius=0.5 * mat.d, mass=mat.mass, box=np.full(3, L))
    dt = mat.contact_time / n_per_tc
    eng = Engine(st, ContactParams.from_material(mat, clip), dt=dt, skin=0.1 * mat.d, steps_per_contact=n_per_tc)
    steps = int(((1.1 - math.sqrt(1 - impact_parameter**2)) * mat.d / V + 3 * mat.contact_time) / dt)
    eng.advance(steps)
    return eng, mat


@pytest.mark.parametrize("e", [1.0, 0.9, 0.7])
def test_head_on_contact_time_and_restitution(e):
    V = 0.5
    eng, mat = collide(e, V=V)
    ev = eng.take_events()
    assert ev[0] == 1 and ev[1] == 1, "exactly one contact began and ended"
    duration = ev[3] / ev[1] * eng.dt
    assert duration == pytest.approx(mat.contact_time, rel=5e-3)
    v = eng.velocities()
    order = np.argsort(eng.ids)
    v_rel = v[order[1], 0] - v[order[0], 0]
    assert v_rel / V == pytest.approx(e, rel=5e-3)
    # total momentum is conserved exactly (to rounding)
    assert abs(v[:, 0].sum()) < 1e-12


def test_isolated_binary_contact_lasts_tc_at_e1():
    eng, mat = collide(1.0)
    ev = eng.take_events()
    assert ev[2] == 1, "an isolated contact is binary"
    assert ev[4] / ev[2] * eng.dt == pytest.approx(mat.contact_time, rel=2e-3)


@pytest.mark.parametrize("e", [0.9, 0.7, 0.4, 0.1])
def test_clipping_shortens_the_contact_and_raises_restitution(e):
    """The clipped contact against the exact clipped equation of motion (contact.clipped_binary_collision):
    restitution within 1 % (the force's kink where it is clipped makes the step's error first order) and
    duration within a step; far above e at small e (0.25 at e = 0.1)."""
    from sskt.dem.engine.contact import clipped_binary_collision

    eng_c, mat = collide(e, clip=True)
    ev = eng_c.take_events()
    v = eng_c.velocities()
    order = np.argsort(eng_c.ids)
    e_clipped = (v[order[1], 0] - v[order[0], 0]) / 0.5
    want_e, want_dur = clipped_binary_collision(e)
    assert e_clipped == pytest.approx(want_e, rel=1e-2)
    assert e_clipped > e
    # the engine's contact lasts while the overlap does; the force reaches zero inside the last step
    assert ev[3] * eng_c.dt == pytest.approx(want_dur * mat.contact_time, abs=1.01 * eng_c.dt)
    assert ev[3] * eng_c.dt < mat.contact_time


def test_a_clipped_run_says_what_a_binary_contact_does(tmp_path):
    from sskt.dem import case_from_dict, run
    from sskt.dem.engine.contact import clipped_binary_collision

    case = case_from_dict({"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.4},
                           "system": {"n_particles": 100, "phi": 0.1, "seed": 2}, "initial": {"T_k": 1e-4},
                           "contact": {"clip_attractive": True}, "run": {"duration": 2e-3}})
    r = run(case, out=tmp_path, progress=False)
    want_e, want_dur = clipped_binary_collision(0.4)
    ref = r.summary["reference"]["clipped_binary_contact"]
    assert ref["restitution"] == pytest.approx(want_e) and ref["duration"] == pytest.approx(want_dur * case.material_obj().contact_time)
    assert any("clip_attractive: a binary contact restitutes 0.472" in line for line in (tmp_path / "run.log").read_text().splitlines())


def test_oblique_contact_is_shorter_than_tc():
    # a grazing impact: the normal rotates, the overlap ends before t_c (conventions §11)
    eng, mat = collide(1.0, impact_parameter=0.8)
    ev = eng.take_events()
    assert ev[1] == 1
    assert ev[3] * eng.dt < mat.contact_time
    # elastic: the kinetic energy is restored after the contact, up to the O((ω₀Δt)²) error of
    # velocity-Verlet across the force kink at ξ = 0 (1.8e-4 measured at b = 0.8 d, n = 50)
    v = eng.velocities()
    assert 0.5 * mat.mass * (v**2).sum() == pytest.approx(0.5 * mat.mass * 2 * 0.25**2, rel=1e-3)


def test_time_step_resolution_converges():
    errs = []
    for n in (25, 50, 100):
        eng, mat = collide(0.7, n_per_tc=n)
        v = eng.velocities()
        order = np.argsort(eng.ids)
        errs.append(abs((v[order[1], 0] - v[order[0], 0]) / 0.5 - 0.7))
    assert errs[2] < errs[0]
    assert math.isfinite(errs[1])


# ---------------------------------------------------------------- what the step integrates stably


def _scheme_restitution(e: float, n_per_tc: float, x_before: float) -> float:
    """A head-on LSD collision advanced by guard._amplification's matrix alone, in units ω₀ = 1 and approach
    speed 1, from the last step before contact, at overlap ``x_before`` < 0: the restitution it gives."""
    from sskt.dem.engine.guard import _amplification

    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=e)
    w = mat.omega0 * mat.contact_time / n_per_tc
    d = mat.eta_n / mat.m_eff * mat.contact_time / n_per_tc
    m = _amplification(w, d)
    u = m @ np.array([x_before, w, 0.0])  # (overlap, Δt·velocity, Δt²·acceleration): no force before contact
    while u[0] > 0.0:
        u = m @ u
    return -u[1] / w  # the separation speed after the step that ended the contact, which no force changes


@pytest.mark.parametrize("e, n", [(0.7, 50), (1e-4, 50), (1e-12, 50), (0.9, 3.0)])
def test_the_amplification_matrix_is_the_engines_step(e, n, monkeypatch):
    """guard._amplification, which decides what the step integrates stably, is the engine's own scheme: a
    binary collision iterated with it restores what the engine gives, whether the step resolves the
    contact (e = 0.7) or not (e = 1e-12 at n = 50 leaves with more speed than it came with). The engine
    refuses the last three; here its check is bypassed to show what it would integrate."""
    from sskt.dem.engine import guard

    monkeypatch.setattr(guard, "contact_problem", lambda *args: None)
    V = 0.05
    eng, mat = collide(e, n_per_tc=n, V=V)
    v = eng.velocities()
    order = np.argsort(eng.ids)
    e_engine = (v[order[1], 0] - v[order[0], 0]) / V
    # collide() starts the pair 0.1 d apart; the overlap after k steps is k Δt V − 0.1 d
    dt = mat.contact_time / n
    k = math.floor(0.1 * mat.d / (V * dt))  # the last step without overlap
    x_before = (k * dt * V - 0.1 * mat.d) * mat.omega0 / V
    assert _scheme_restitution(e, n, x_before) == pytest.approx(e_engine, rel=1e-6, abs=1e-9)


def test_the_step_is_stable_where_the_leapfrog_and_the_explicit_dashpot_are():
    from sskt.dem.engine.guard import step_is_stable

    assert step_is_stable(1.99, 0.0) and not step_is_stable(2.01, 0.0)  # undamped: the leapfrog's ω Δt < 2
    assert step_is_stable(0.1, 0.98)
    assert not step_is_stable(0.1, 1.01)  # a dashpot that overshoots in one step
    assert not step_is_stable(math.inf, 0.0) and not step_is_stable(0.1, math.nan)


def test_the_network_factor_is_the_fastest_mode_of_the_densest_packing_of_equal_spheres():
    """fcc, central springs k between the 12 neighbours: the largest eigenvalue of the dynamical matrix
    over the Brillouin zone is NETWORK_FACTOR times a pair's 2k/m."""
    import itertools

    from sskt.dem.engine.guard import NETWORK_FACTOR

    nb = {p for s in itertools.product((1, -1), repeat=2) for p in itertools.permutations((s[0], s[1], 0))}
    r = np.array(sorted(nb), dtype=float)  # the 12 neighbours, |r| = √2 (cube edge 2)
    nn = r / np.linalg.norm(r, axis=1)[:, None]
    q = np.array(list(itertools.product(np.linspace(0, np.pi, 9), repeat=3)))
    lam = 0.0
    for qq in q:
        dyn = np.einsum("p,pi,pj->ij", 1 - np.cos(r @ qq), nn, nn)  # k = m = 1
        lam = max(lam, np.linalg.eigvalsh(dyn).max())
    assert len(r) == 12
    assert lam / 2.0 == pytest.approx(NETWORK_FACTOR, rel=1e-12)


def test_the_engine_refuses_a_step_that_cannot_integrate_a_dense_contact():
    """At small e, t_c (and with it Δt = t_c/n) grows as √(π² + ln² e)/ω₀ while the contact's rates do not."""
    from sskt import ParameterError

    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=1e-5)
    st = State(x=np.array([[1e-3, 1e-3, 1e-3], [3e-3, 3e-3, 3e-3]]), v=np.zeros((2, 3)), radius=0.5 * mat.d,
               mass=mat.mass, box=np.full(3, 6e-3))
    with pytest.raises(ParameterError, match="normal contact.*not integrate it stably"):
        Engine(st, ContactParams.from_material(mat), dt=mat.contact_time / 50, skin=0.1 * mat.d)
    Engine(st, ContactParams.from_material(mat), dt=mat.contact_time / 100, skin=0.1 * mat.d)


@pytest.mark.parametrize("ratio,e", [(2.0, 0.9), (3.0, 0.9), (5.0, 0.7), (3.0, 0.3)])
def test_unequal_spheres_restitute_e_in_their_own_contact_time(ratio, e):
    """Spheres of radii r and r/ratio (one density) collide head-on: every pair's dashpot is the material
    pair's scaled to its own reduced mass m_eff = m_i m_j/(m_i + m_j) (η = η_n √(m_eff/(m/2)), the same
    damping ratio β), so the pair restitutes the material's e and its contact lasts
    t_c √(m_eff/(m/2)) = √(m_eff (π² + ln² e)/k), both within 0.5 % at 100 steps of it (the contact's end
    falls between steps, an error of first order in Δt), with the momentum kept to rounding. With one η_n
    for every pair the lighter pair's β would be larger: e = 0.9 would give 0.799 at ratio 2 and e = 0.7
    0.0018 at ratio 5."""
    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=e)
    ri, rj = 0.5 * mat.d, 0.5 * mat.d / ratio
    mi, mj = mat.rho * 4.0 / 3.0 * math.pi * ri**3, mat.rho * 4.0 / 3.0 * math.pi * rj**3
    m_eff = mi * mj / (mi + mj)
    t_c = math.sqrt(m_eff * (math.pi**2 + math.log(e) ** 2) / mat.k)
    assert t_c == pytest.approx(mat.contact_time * math.sqrt(m_eff / mat.m_eff), rel=1e-12)
    L, V = 12 * mat.d, 0.5
    gap = 1.05 * (ri + rj)
    x = np.array([[0.5 * L - gap, 0.5 * L, 0.5 * L], [0.5 * L, 0.5 * L, 0.5 * L]])
    v = np.array([[V * mj / (mi + mj), 0.0, 0.0], [-V * mi / (mi + mj), 0.0, 0.0]])  # zero total momentum
    st = State(x=x, v=v, radius=[ri, rj], mass=[mi, mj], box=np.full(3, L))
    dt = t_c / 100.0
    # the Lees–Edwards kernels at γ̇ = 0 (the periodic result bit for bit) tally the dissipation
    eng = Engine(st, ContactParams.from_material(mat), dt=dt, skin=0.1 * mat.d, steps_per_contact=t_c / dt,
                 lees_edwards=True)
    eng.advance(int((0.05 * (ri + rj) / V + 3.0 * t_c) / dt))
    ev = eng.take_events()
    assert ev[0] == 1 and ev[1] == 1
    assert ev[3] * dt == pytest.approx(t_c, rel=5e-3)
    order = np.argsort(eng.ids)
    vel = eng.velocities()[order]
    assert (vel[1, 0] - vel[0, 0]) / V == pytest.approx(e, rel=5e-3)
    p = eng.mass[order] @ vel
    assert np.all(np.abs(p) <= 1e-15 * mi * V)
    # the dissipation tally is the energy the pair lost
    lost = 0.5 * m_eff * V**2 * (1.0 - ((vel[1, 0] - vel[0, 0]) / V) ** 2)
    assert eng.take_dissipation()[0] == pytest.approx(lost, rel=2e-3)


def test_particles_of_one_mass_other_than_the_material_s_restitute_e():
    """A state of identical spheres lighter than the material's (another density): their pair's dashpot is
    scaled to their reduced mass, so they restitute e and not the 0.5 that the material's η_n would give."""
    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=0.8)
    r = 0.5 * mat.d
    m = 0.25 * mat.mass
    L, V = 12 * mat.d, 0.5
    x = np.array([[0.5 * L - 2.1 * r, 0.5 * L, 0.5 * L], [0.5 * L, 0.5 * L, 0.5 * L]])
    st = State(x=x, v=np.array([[0.5 * V, 0, 0], [-0.5 * V, 0, 0]]), radius=[r, r], mass=[m, m], box=np.full(3, L))
    t_c = mat.contact_time * 0.5
    eng = Engine(st, ContactParams.from_material(mat), dt=t_c / 100, skin=0.1 * mat.d, steps_per_contact=100.0)
    eng.advance(int((0.1 * r / V + 3.0 * t_c) / (t_c / 100)))
    vel = eng.velocities()[np.argsort(eng.ids)]
    assert (vel[1, 0] - vel[0, 0]) / V == pytest.approx(0.8, rel=5e-3)


def test_the_material_s_own_spheres_keep_its_dashpot_exactly():
    """Particles of the material's mass get scale 1.0 exactly (the former one-η_n result bit for bit);
    one other mass one scale; unequal masses the per-pair scaling with g = 1/m_eff."""
    from sskt.dem.engine.contact import pair_damping

    rng = np.random.default_rng(7)
    for _ in range(200):
        mat = Material(d=10 ** rng.uniform(-5, -1), rho=10 ** rng.uniform(2, 4), k=1e3, e=0.7)
        p = ContactParams.from_material(mat)
        assert pair_damping(p, np.full(5, mat.mass)) == (1.0, 0.0)
        scale, g = pair_damping(p, np.full(5, 4.0 * mat.mass))
        assert g == 0.0 and scale == pytest.approx(2.0, rel=1e-15)
        assert pair_damping(p, np.array([mat.mass, 2.0 * mat.mass])) == (1.0, 1.0 / mat.m_eff)
