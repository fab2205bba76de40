"""Material and LSD contact mechanics: reference values, analytic limits, validation."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sskt import Material, ParameterError


def make(e=0.7, k=1e3, d=1e-3, rho=2500.0):
    return Material(d=d, rho=rho, k=k, e=e)


def test_reference_numbers_of_conventions_10():
    # conventions §10 (e = 0.7)
    m = make(e=0.7)
    assert m.beta == pytest.approx(0.112808, abs=1e-6)
    assert m.H == pytest.approx(0.993618, abs=1e-6)
    assert m.H_exact == pytest.approx(0.714937, abs=1e-6)


@pytest.mark.parametrize("e, H_exact, H_printed", [(0.99, 0.9900, 0.99999), (0.9, 0.9017, 0.9994), (0.7, 0.7149, 0.9936)])
def test_H_values_of_conventions_2(e, H_exact, H_printed):
    m = make(e=e)
    assert m.H_exact == pytest.approx(H_exact, abs=1e-4)
    assert m.H == pytest.approx(H_printed, abs=1e-4)


def test_contact_time_k_star_reference():
    # conventions §10: t_c * shear_rate = 5.1158e-2 at k* = 1e3, e = 0.7
    m = Material.from_k_star(d=2e-3, rho=1200.0, k_star=1e3, shear_rate=7.0, e=0.7)
    assert m.contact_time * 7.0 == pytest.approx(5.1158e-2, rel=1e-4)
    assert m.k_star(7.0) == pytest.approx(1e3)


@pytest.mark.parametrize("e", [1.0, 0.95, 0.8, 0.5, 0.2, 0.05])
def test_lsd_ode_gives_t_c_e_and_H_exact(e):
    """Integrate Eq. 3.1 from xi = 0, xi' = V: returns to zero at t_c with restitution e, and
    the time average of k xi^2 over the contact is (m/4) V^2 H_exact (conventions §2)."""
    m = make(e=e, k=2.3e4, d=3e-3, rho=1800.0)
    V = 0.37
    w = m.k / m.m_eff
    c = m.eta_n / m.m_eff

    def rhs(t, y):
        return [y[1], -w * y[0] - c * y[1], y[0] ** 2]

    hit = lambda t, y: y[0]
    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(rhs, [0, 10 * m.contact_time], [0.0, V, 0.0], events=hit, rtol=1e-11, atol=1e-16, max_step=m.contact_time / 200)
    t_end = sol.t_events[0][0]
    y_end = sol.y_events[0][0]
    assert t_end == pytest.approx(m.contact_time, rel=1e-7)
    assert -y_end[1] / V == pytest.approx(e, rel=1e-7)
    mean_k_xi2 = m.k * y_end[2] / t_end
    assert mean_k_xi2 == pytest.approx(0.25 * m.mass * V**2 * m.H_exact, rel=1e-6)


def test_H_limits_e_to_1():
    for e in [1 - 1e-4, 1 - 1e-7]:
        m = make(e=e)
        assert m.H == pytest.approx(1.0, abs=1e-6)
        assert m.H_exact == pytest.approx(1.0, abs=2 * (1 - e))  # H_exact = 1 - (1-e) + O((1-e)^2)
    m = make(e=1.0)
    assert m.H == 1.0 and m.H_exact == 1.0 and m.eta_n == 0.0 and m.beta == 0.0
    assert m.contact_time == pytest.approx(math.pi * math.sqrt(m.m_eff / m.k))


def test_derived_masses():
    m = make(d=2e-3, rho=3000.0)
    assert m.mass == pytest.approx(3000.0 * math.pi * 8e-9 / 6)
    assert m.m_eff == pytest.approx(m.mass / 2)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(d=0.0), "d"),
        (dict(d=-1e-3), "d"),
        (dict(d=float("nan")), "d"),
        (dict(rho=0.0), "rho"),
        (dict(rho=float("inf")), "rho"),
        (dict(k=-5.0), "k"),
        (dict(e=0.0), "e"),
        (dict(e=1.0001), "e"),
        (dict(e=-0.5), "e"),
        (dict(mu=-0.1), "mu"),
        (dict(d="abc"), "d"),
    ],
)
def test_invalid_material_names_parameter(kwargs, name):
    base = dict(d=1e-3, rho=2500.0, k=1e3, e=0.9)
    base.update(kwargs)
    with pytest.raises(ParameterError) as err:
        Material(**base)
    assert str(err.value).startswith(f"{name} ")
    assert isinstance(err.value, ValueError)


def test_error_message_states_range():
    with pytest.raises(ParameterError, match=r"must be in \(0, 1\]"):
        Material(d=1e-3, rho=2500.0, k=1e3, e=1.5)
    with pytest.raises(ParameterError, match=r"must be in \[1e-30, 1e\+30\] \[N/m\]"):
        Material(d=1e-3, rho=2500.0, k=-1, e=0.5)


NAN, INF = float("nan"), float("inf")
MAT = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda s: s.tc_over_tf(MAT, NAN, 1e-2), "phi"),
        (lambda s: s.tc_over_tf(MAT, -0.3, 1e-2), "phi"),
        (lambda s: s.tc_over_tf(MAT, 1.2, 1e-2), "phi"),
        (lambda s: s.tc_over_tf(MAT, 0.3, -1e-2), "T_k"),
        (lambda s: s.tc_over_tf(MAT, 0.3, INF), "T_k"),
        (lambda s: s.tc_over_tf(MAT, 0.3, 1e-2, g0=NAN), "g0"),
        (lambda s: s.tc_over_tf(MAT, 0.3, 1e-2, g0=-2.0), "g0"),
        (lambda s: s.T_k_for_tc_over_tf(MAT, 0.3, -0.1), "tc_over_tf"),  # was 1.5 m^2/s^2, as for +0.1
        (lambda s: s.T_k_for_tc_over_tf(MAT, 0.3, NAN), "tc_over_tf"),
        (lambda s: s.T_k_for_tc_over_tf(MAT, "abc", 0.1), "phi"),
        (lambda s: s.k_for_tc_over_tf(MAT, 0.3, 1e-2, -0.1), "tc_over_tf"),  # was a positive k
        (lambda s: s.k_for_tc_over_tf(MAT, 0.3, 0.0, 0.1), "T_k"),
        (lambda s: s.k_for_tc_over_tf(MAT, 0.3, NAN, 0.1), "T_k"),
        (lambda s: s.haff_rate(MAT, 0.3, -1e-2), "T_k0"),
        (lambda s: s.haff_rate(MAT, INF, 1e-2), "phi"),
    ],
)
def test_derived_scales_refuse_a_bad_state_naming_the_parameter(call, name):
    from sskt.theory import scales

    with pytest.raises(ParameterError) as err:
        call(scales)
    assert str(err.value).startswith(f"{name} ") and "\n" not in str(err.value)


def test_derived_scales_invert_each_other():
    from sskt.theory import scales

    T = scales.T_k_for_tc_over_tf(MAT, 0.3, 0.1)
    assert scales.tc_over_tf(MAT, 0.3, T) == pytest.approx(0.1, rel=1e-12)
    assert scales.tc_over_tf(MAT, 0.3, 0.0) == 0.0
    k = scales.k_for_tc_over_tf(MAT, 0.3, 1e-2, 0.2, g0=3.0)
    assert scales.tc_over_tf(Material(d=1e-3, rho=2500.0, k=k, e=0.9), 0.3, 1e-2, g0=3.0) == pytest.approx(0.2, rel=1e-12)
