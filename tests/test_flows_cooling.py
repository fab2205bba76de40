"""Homogeneous cooling: Haff's law, the closed-form SSKT solution, monotonicity, limits, errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sskt import Material, ParameterError, model
from sskt.flows import haff_theta, homogeneous_cooling, rescaled_time_rate, sskt_cooling_theta, sskt_cooling_time

ALL_MODELS = ["classical", "berzi-jenkins", "berzi-jenkins-extended", "sskt", "sskt-corrected"]
TAU = np.concatenate([[0.0], np.logspace(-3, 2, 60)])

params = dict(
    phi=st.floats(0.01, 0.48),
    e=st.floats(0.3, 0.999),
    T_k0=st.floats(1e-5, 1.0),
    k=st.floats(10.0, 1e6),
    d=st.floats(1e-4, 1e-2),
)


@settings(max_examples=15, deadline=None)
@given(**params)
def test_classical_is_haff_to_1e8(phi, e, T_k0, k, d):
    m = Material(d=d, rho=2500.0, k=k, e=e)
    r = homogeneous_cooling("classical", phi, T_k0, tau=TAU, material=m)
    assert np.max(np.abs(r.theta / haff_theta(TAU) - 1.0)) < 1e-8
    assert np.allclose(r.T_e, 0.0) and np.allclose(r.T_g, r.T_k)


def test_classical_in_physical_time():
    m = Material(d=1e-3, rho=2500.0, k=1e3, e=0.8)
    kt = model("classical", m, rdf="carnahan-starling")
    rate = rescaled_time_rate(kt, 0.1, 1e-2)
    t = np.linspace(0.0, 30.0 / rate, 50)
    r = homogeneous_cooling(kt, 0.1, 1e-2, t=t)
    assert np.allclose(r.tau, rate * t, rtol=1e-14)
    assert np.max(np.abs(r.theta / haff_theta(rate * t) - 1.0)) < 1e-8


def test_haff_reference_values():
    # conventions §5: theta = (1 + tau/2)^-2
    assert haff_theta(0.0) == 1.0
    assert haff_theta(2.0) == pytest.approx(0.25, rel=1e-15)
    assert sskt_cooling_time(0.25, 0.3, 0.0, 0.9) == pytest.approx(2.0, rel=1e-14)


@settings(max_examples=15, deadline=None)
@given(**params)
def test_sskt_matches_closed_form(phi, e, T_k0, k, d):
    """The general solver on SSKT equals the separable dimensionless ODE of conventions §5."""
    m = Material(d=d, rho=2500.0, k=k, e=e)
    r = homogeneous_cooling("sskt", phi, T_k0, tau=TAU, material=m)
    ref = sskt_cooling_theta(TAU, phi, r.kappa0, m.H)
    assert np.max(np.abs(r.theta / ref - 1.0)) < 1e-8


def test_dimensionless_form_depends_on_kappa0_only():
    # two materials with the same initial t_c/t_f, H and phi cool identically in tau
    a = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)
    ra = homogeneous_cooling("sskt", 0.3, 1e-2, tau=TAU, material=a)
    # t_c/t_f ∝ sqrt(T_k0/k): scale both by 7
    b = Material(d=1e-3, rho=2500.0, k=7e3, e=0.9)
    rb = homogeneous_cooling("sskt", 0.3, 7e-2, tau=TAU, material=b)
    assert rb.kappa0 == pytest.approx(ra.kappa0, rel=1e-12)
    assert np.allclose(ra.theta, rb.theta, rtol=1e-9)


@settings(max_examples=20, deadline=None)
@given(name=st.sampled_from(ALL_MODELS), **params)
def test_monotone_and_positive(name, phi, e, T_k0, k, d):
    m = Material(d=d, rho=2500.0, k=k, e=e)
    r = homogeneous_cooling(name, phi, T_k0, tau=TAU, material=m)
    assert np.all(r.T_k > 0.0)
    assert np.all(np.diff(r.T_k) < 0.0)
    assert np.all(np.diff(r.T_g) < 0.0)  # the total energy only decreases
    assert r.theta[0] == 1.0
    # t_c/t_f ∝ T_k^1/2 at fixed phi
    assert np.allclose(r.tc_over_tf / r.tc_over_tf[0], np.sqrt(r.theta), rtol=1e-10)


@pytest.mark.parametrize("phi,e,T_k0", [(0.2, 0.99, 2e-2), (0.4, 0.7, 1e-1), (0.05, 0.5, 1e-3)])
def test_soft_cools_slower_and_tends_to_classical(phi, e, T_k0):
    kt = homogeneous_cooling("classical", phi, T_k0, tau=TAU, material=Material(1e-3, 2500.0, 1e3, e))
    gaps = []
    for k in (1e2, 1e4, 1e6, 1e8, 1e12):
        s = homogeneous_cooling("sskt", phi, T_k0, tau=TAU, material=Material(1e-3, 2500.0, k, e))
        assert np.all(s.theta[1:] > kt.theta[1:])  # finite k: slower
        gaps.append(np.max(s.theta / kt.theta - 1.0))
    assert all(b < a for a, b in zip(gaps, gaps[1:]))  # monotone in k
    assert gaps[-1] < 1e-5  # k -> infinity: classical


def test_model_ordering_soft_gas():
    # extended BJ adds the elastic heat capacity to BJ: slower still; SSKT's stronger frequency
    # reduction (t_c,LSD >> t_c,BJ) slows it most (paper Fig. 9b)
    m = Material(d=1e-3, rho=2500.0, k=1e2, e=0.99)
    th = {n: homogeneous_cooling(n, 0.2, 2e-2, tau=TAU, material=m).theta[-1] for n in ALL_MODELS[:4]}
    assert th["classical"] < th["berzi-jenkins"] < th["berzi-jenkins-extended"] < th["sskt"]


def test_elastic_no_cooling():
    m = Material(d=1e-3, rho=2500.0, k=1e3, e=1.0)
    for name in ALL_MODELS:
        r = homogeneous_cooling(name, 0.3, 1e-2, t=[0.0, 1.0, 10.0], material=m)
        assert np.all(r.T_k == 1e-2)
        assert np.all(r.tau == 0.0)
        assert np.all(np.isfinite(r.T_e))


@pytest.mark.parametrize("name", ALL_MODELS)
def test_the_half_time_is_located_exactly_and_kappa0_is_there_whatever_the_output_times(name):
    """Classical: Haff's theta = (1 + tau/2)^-2 halves at tau = 2(sqrt 2 - 1), however coarse the output
    grid; every model's theta at its half time is 1/2; kappa0 is t_c/t_f at T_k0 even when the output
    times do not start at 0."""
    m = Material(d=1e-3, rho=2500.0, k=1e2, e=0.9)
    coarse = homogeneous_cooling(name, 0.2, 1e-2, tau=[0.0, 5.0, 1000.0], material=m)
    fine = homogeneous_cooling(name, 0.2, 1e-2, tau=[0.0, coarse.tau_half], material=m)
    assert fine.theta[-1] == pytest.approx(0.5, rel=1e-9)
    assert coarse.t_half == pytest.approx(coarse.tau_half / coarse.tau[1] * coarse.t[1], rel=1e-12)
    if name == "classical":
        assert coarse.tau_half == pytest.approx(2 * (np.sqrt(2) - 1), rel=1e-9)
    late = homogeneous_cooling(name, 0.2, 1e-2, tau=[1.0, 2.0], material=m)
    assert late.kappa0 == pytest.approx(float(model(name, m).tc_over_tf(0.2, 1e-2)), rel=1e-14)
    assert late.kappa0 == coarse.kappa0
    # not cooled to half by the last output time, and no cooling at e = 1: inf
    assert homogeneous_cooling(name, 0.2, 1e-2, tau=[0.0, 0.5], material=m).tau_half == np.inf
    assert homogeneous_cooling(name, 0.2, 1e-2, t=[0.0, 1.0], material=Material(1e-3, 2500.0, 1e2, 1.0)).t_half == np.inf


def test_t_zero_only():
    r = homogeneous_cooling("sskt", 0.3, 1e-2, t=[0.0], material=Material(1e-3, 2500.0, 1e3, 0.8))
    assert r.theta.tolist() == [1.0]


@pytest.mark.parametrize("name", ALL_MODELS)
@pytest.mark.parametrize("T_k", [1e-6, 1e-3, 1e-1])
def test_elastic_temperature_slope_matches_difference(name, T_k):
    m = model(name, Material(d=1e-3, rho=2500.0, k=1e3, e=0.8), rdf="carnahan-starling")
    h = 1e-5 * T_k
    num = (m.elastic_temperature(0.35, T_k + h) - m.elastic_temperature(0.35, T_k - h)) / (2 * h)
    assert m.elastic_temperature_slope(0.35, T_k) == pytest.approx(num, rel=1e-6, abs=1e-14)


M = Material(d=1e-3, rho=2500.0, k=1e3, e=0.8)
BAD = [
    (dict(model="sskt", phi=0.3, T_k0=-1.0, tau=[0, 1], material=M), "T_k0"),
    (dict(model="sskt", phi=0.3, T_k0=0.0, tau=[0, 1], material=M), "T_k0"),
    # above 1e30 m^2/s^2 the elastic temperature, ∝ T_k^{3/2}, overflows (a NaN once, not a refusal)
    (dict(model="sskt", phi=0.3, T_k0=1.1e30, tau=[0, 1], material=M), r"T_k0 = 1.1e\+30 .*\[1e-30, 1e\+30\]"),
    # below 1e-30 m^2/s^2 the integrator's floor on θ^{3/2} T_k0 would leave no τ > 0 to integrate to
    (dict(model="sskt", phi=0.3, T_k0=1e-300, tau=[0, 1], material=M), r"T_k0 = 1e-300 .*\[1e-30, 1e\+30\]"),
    (dict(model="classical", phi=0.3, T_k0=1e-31, t=[0, 1], material=M), r"T_k0 = 1e-31 .*\[1e-30, 1e\+30\]"),
    (dict(model="sskt", phi=0.3, T_k0=1e300, tau=[0, 1], material=M), "T_k0"),
    (dict(model="sskt", phi=0.7, T_k0=1e-2, tau=[0, 1], material=M), "phi"),
    (dict(model="sskt", phi=[0.2, 0.3], T_k0=1e-2, tau=[0, 1], material=M), "phi"),
    (dict(model="sskt", phi=0.3, T_k0=1e-2, tau=[1, 0], material=M), "non-decreasing"),
    (dict(model="sskt", phi=0.3, T_k0=1e-2, tau=[-1, 0], material=M), "tau"),
    (dict(model="sskt", phi=0.3, T_k0=1e-2, material=M), "exactly one"),
    (dict(model="sskt", phi=0.3, T_k0=1e-2, t=[0, 1], tau=[0, 1], material=M), "exactly one"),
    (dict(model="nope", phi=0.3, T_k0=1e-2, tau=[0, 1], material=M), "unknown"),
    (dict(model="sskt", phi=0.3, T_k0=1e-2, tau=[0, 1]), "material"),
    (dict(model="sskt", phi=0.3, T_k0=1e-2, tau=[0, 1], material=M, method="Euler"), "method"),
    (dict(model="sskt", phi=0.3, T_k0=1e-2, tau=[0, 1], material=Material(1e-3, 2500.0, 1e3, 1.0)), "e = 1"),
    (dict(model=model("sskt", M), phi=0.3, T_k0=1e-2, tau=[0, 1], material=M), "model name"),
]


@pytest.mark.parametrize("kwargs,match", BAD)
def test_invalid_inputs(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        homogeneous_cooling(**kwargs)


def test_the_coldest_start_allowed_cools_as_haff_says():
    tau = [0.0, 1.0, 20.0]
    kt = homogeneous_cooling("classical", 0.3, 1e-30, tau=tau, material=M)
    assert kt.theta == pytest.approx(haff_theta(np.array(tau)), rel=1e-9)
    soft = homogeneous_cooling("sskt", 0.3, 1e-30, tau=tau, material=M)
    assert soft.theta == pytest.approx(haff_theta(np.array(tau)), rel=1e-9)  # t_c/t_f ~ 1e-16: hard spheres


def test_the_hottest_start_allowed_gives_finite_temperatures():
    """T_k0 = 1e30 m^2/s^2: kinetic theory follows Haff's law; SSKT, at t_c/t_f ~ 1e15, barely cools in τ."""
    tau = [0.0, 1.0, 20.0]
    kt = homogeneous_cooling("classical", 0.3, 1e30, tau=tau, material=M)
    assert kt.theta == pytest.approx(haff_theta(np.array(tau)), rel=1e-6)
    soft = homogeneous_cooling("sskt", 0.3, 1e30, tau=tau, material=M)
    assert np.all(np.isfinite(soft.T_e)) and soft.kappa0 > 1e14
    assert np.all(np.diff(soft.theta) <= 0) and 1.0 - soft.theta[-1] < 1e-6
