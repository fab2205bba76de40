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


def test_clipping_shortens_the_contact_and_raises_restitution():
    eng_c, mat = collide(0.7, clip=True)
    ev = eng_c.take_events()
    v = eng_c.velocities()
    order = np.argsort(eng_c.ids)
    e_clipped = (v[order[1], 0] - v[order[0], 0]) / 0.5
    assert ev[3] * eng_c.dt < mat.contact_time
    assert e_clipped > 0.7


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
