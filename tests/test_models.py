"""Table-1 models: analytic limits, reference relations, properties over the valid domain, errors."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sskt import BerziJenkins, ClassicalKT, Material, MODELS, ParameterError, SSKT, model, rdf
from sskt.theory import closures

MAT = Material(d=1e-3, rho=2500.0, k=1e3, e=0.7)
METHODS_2 = [
    "collision_frequency", "collision_frequency_kt", "frequency_ratio", "tc_over_tf", "elastic_temperature",
    "total_temperature", "pressure", "kinetic_pressure", "collisional_pressure", "dissipation",
]


def all_models(material=MAT, **kw):
    return [model(n, material, **kw) for n in MODELS]


def test_registry_names_and_classes():
    assert set(MODELS) >= {"classical", "berzi-jenkins", "sskt", "sskt-corrected", "berzi-jenkins-extended"}
    assert isinstance(model("classical", MAT), ClassicalKT)
    assert isinstance(model("berzi-jenkins", MAT), BerziJenkins)
    s = model("sskt", MAT)
    assert isinstance(s, SSKT) and s.H_form == "paper" and s.elastic_frequency == "kt"
    c = model("sskt-corrected", MAT)
    assert c.H == pytest.approx(MAT.H_exact) and c.elastic_frequency == "reduced"


def test_classical_has_no_elastic_energy_and_full_frequency():
    kt = ClassicalKT(MAT)
    phi, T = np.array([0.1, 0.3, 0.55]), np.array([1e-4, 1e-2, 1.0])
    np.testing.assert_array_equal(kt.elastic_temperature(phi, T), 0.0)
    np.testing.assert_array_equal(kt.frequency_ratio(phi, T), 1.0)
    np.testing.assert_array_equal(kt.total_temperature(phi, T), T)


def test_table1_classical_values_by_hand():
    kt = ClassicalKT(MAT, rdf="carnahan-starling")
    phi, T, rate = 0.3, 2e-2, 40.0
    g0 = (1 - phi / 2) / (1 - phi) ** 3
    d, rho, e = MAT.d, MAT.rho, MAT.e
    assert kt.collision_frequency_kt(phi, T) == pytest.approx(12 / d * phi * g0 * math.sqrt(T / math.pi))
    assert kt.pressure(phi, T) == pytest.approx(rho * phi * T + 2 * rho * (1 + e) * phi**2 * g0 * T)
    J = 0.969406  # conventions §10
    assert kt.shear_stress(phi, T, rate) == pytest.approx(1.6 * rho * d * phi**2 * g0 * J * math.sqrt(T / math.pi) * rate, rel=1e-6)
    assert kt.dissipation(phi, T) == pytest.approx(12 / (d * math.sqrt(math.pi)) * rho * phi**2 * g0 * (1 - e**2) * T**1.5)


def test_sskt_relations():
    s = SSKT(MAT)
    phi, T = 0.4, np.logspace(-5, 0, 7)
    x = s.tc_over_tf(phi, T)
    np.testing.assert_allclose(s.frequency_ratio(phi, T), 1 / (1 + (1 - phi) * x))
    np.testing.assert_allclose(s.elastic_temperature(phi, T), MAT.H * x * T)
    # T_e = K H T_k^{3/2} (Table 1)
    np.testing.assert_allclose(s.elastic_temperature(phi, T), s.K(phi) * MAT.H * T**1.5, rtol=1e-12)
    # t_c/t_f = K T_k^{1/2}
    np.testing.assert_allclose(x, s.K(phi) * np.sqrt(T), rtol=1e-12)
    np.testing.assert_allclose(s.collision_frequency(phi, T), s.collision_frequency_kt(phi, T) * s.frequency_ratio(phi, T))
    kt = ClassicalKT(MAT)
    ratio = s.frequency_ratio(phi, T)
    np.testing.assert_allclose(s.collisional_pressure(phi, T), kt.collisional_pressure(phi, T) * ratio)
    np.testing.assert_allclose(s.shear_stress(phi, T, 3.0), kt.shear_stress(phi, T, 3.0) * ratio)
    np.testing.assert_allclose(s.dissipation(phi, T), kt.dissipation(phi, T) * ratio)
    np.testing.assert_allclose(s.kinetic_pressure(phi, T), kt.kinetic_pressure(phi, T))


def test_sskt_reduced_elastic_frequency_and_exact_H():
    base = SSKT(MAT)
    red = SSKT(MAT, H="exact", elastic_frequency="reduced")
    phi, T = 0.3, 0.05
    x = base.tc_over_tf(phi, T)
    assert red.elastic_temperature(phi, T) == pytest.approx(MAT.H_exact * x / (1 + 0.7 * x) * T)


def test_berzi_jenkins_relations():
    bj = BerziJenkins(MAT)
    phi, T = 0.3, 1e-2
    t_bj = MAT.d / 5 * math.sqrt(MAT.rho * math.pi * MAT.d / (4 * MAT.k))
    assert bj.contact_time_bj == pytest.approx(t_bj)
    assert bj.contact_time_bj / MAT.contact_time == pytest.approx(0.11, abs=0.005)  # conventions §6
    x_bj = t_bj * 2 * bj.collision_frequency_kt(phi, T)  # Enskog frequency is twice the paper's f_KT
    assert bj.tc_over_tf_bj(phi, T) == pytest.approx(x_bj)
    assert bj.frequency_ratio(phi, T) == pytest.approx(1 / (1 + x_bj))
    assert bj.elastic_temperature(phi, T) == 0.0
    ext = model("berzi-jenkins-extended", MAT)
    assert ext.frequency_ratio(phi, T) == pytest.approx(bj.frequency_ratio(phi, T))
    assert ext.elastic_temperature(phi, T) == pytest.approx(MAT.H * bj.tc_over_tf(phi, T) * T)


@pytest.mark.parametrize("name", ["sskt", "berzi-jenkins", "sskt-corrected", "berzi-jenkins-extended"])
def test_infinitely_stiff_limit_is_classical(name):
    stiff = Material(d=1e-3, rho=2500.0, k=1e16, e=0.8)
    m, kt = model(name, stiff), ClassicalKT(stiff)
    phi, T, rate = np.array([0.05, 0.3, 0.6]), np.array([1e-3, 1e-1, 10.0]), 50.0
    for meth in METHODS_2:
        if meth == "elastic_temperature":  # classical is exactly 0: compared as a ratio below
            continue
        np.testing.assert_allclose(getattr(m, meth)(phi, T), getattr(kt, meth)(phi, T), rtol=1e-5, atol=0, err_msg=meth)
    np.testing.assert_allclose(m.shear_stress(phi, T, rate), kt.shear_stress(phi, T, rate), rtol=1e-5)
    assert np.all(m.elastic_temperature(phi, T) / T < 1e-5)


def test_soft_limit_reduces_frequency_toward_zero():
    soft = Material(d=1e-3, rho=2500.0, k=1e-3, e=0.9)
    for name in ["sskt", "berzi-jenkins"]:
        r = model(name, soft).frequency_ratio(0.3, 10.0)
        assert 0 < r < 0.01


def test_total_temperature_is_T_k_plus_T_e_over_3():
    for m in all_models():
        phi, T = np.array([0.1, 0.5]), np.array([0.3, 3e-3])
        np.testing.assert_allclose(m.total_temperature(phi, T), T + m.elastic_temperature(phi, T) / 3)


def test_garzo_dufty_J_option():
    dense = ClassicalKT(MAT)
    full = ClassicalKT(MAT, J="garzo-dufty")
    assert dense.J(0.3) == pytest.approx(closures.J_dense(0.7))
    # the kinetic viscosity makes the full J larger, most in dilute flow, and it tends to J_inf when dense
    assert full.J(0.05) > full.J(0.3) > full.J(0.6) > dense.J(0.6)
    assert float(closures.J_garzo_dufty(0.7, 1e8)) == pytest.approx(float(closures.J_dense(0.7)), rel=1e-7)
    assert full.shear_stress(0.05, 1e-2, 10.0) > dense.shear_stress(0.05, 1e-2, 10.0)


@pytest.mark.parametrize("e", [0.3, 0.7, 0.99])
def test_garzo_dufty_shear_stress_tends_to_the_kinetic_limit_and_stays_finite(e):
    """tau = (8/5) rho d phi^2 g0 J sqrt(T/pi) gamma with the full J: as phi -> 0, phi^2 g0 J -> the kinetic
    (pi/32) 25/[24 - 6(1-e)^2 - 5(1-e^2)], down to phi = 1e-300, where J alone overflows; at ordinary phi
    it is the closure with J = J_garzo_dufty(e, phi g0)."""
    m = ClassicalKT(Material(d=1e-3, rho=2500.0, k=1e3, e=e), J="garzo-dufty")
    dilute = 1.6 * 2500.0 * 1e-3 * (np.pi / 32) * 25 / (24 - 6 * (1 - e) ** 2 - 5 * (1 - e * e)) * np.sqrt(1e-2 / np.pi) * 10
    for phi in (1e-300, 1e-170, 1e-20, 1e-9):
        assert float(m.shear_stress(phi, 1e-2, 10.0)) == pytest.approx(dilute, rel=1e-8)
    phi = np.array([0.05, 0.3, 0.55])
    g0 = m.g0(phi)
    np.testing.assert_allclose(m.shear_stress(phi, 1e-2, 10.0),
                               closures.shear_stress(1e-3, 2500.0, phi, g0, closures.J_garzo_dufty(e, phi * g0), 1e-2, 10.0),
                               rtol=1e-13)


def test_vectorised_equals_scalar():
    phi = np.array([0.02, 0.2, 0.45, 0.6])
    T = np.array([1e-6, 1e-3, 0.1, 5.0])
    for m in all_models():
        for meth in METHODS_2:
            vec = getattr(m, meth)(phi, T)
            sca = [getattr(m, meth)(float(p), float(t)) for p, t in zip(phi, T)]
            np.testing.assert_allclose(vec, sca, rtol=1e-14, err_msg=meth)


def test_broadcasting_grid():
    m = SSKT(MAT)
    phi = np.linspace(0.05, 0.6, 5)[:, None]
    T = np.logspace(-4, 0, 3)[None, :]
    assert m.pressure(phi, T).shape == (5, 3)
    assert m.shear_stress(phi, T, np.array([1.0, 2.0, 3.0])).shape == (5, 3)


materials = st.builds(
    Material,
    d=st.floats(1e-5, 1e-1),
    rho=st.floats(100.0, 2e4),
    k=st.floats(1e-2, 1e9),
    e=st.floats(0.01, 1.0),
)


@settings(max_examples=60, deadline=None)
@given(mat=materials, phi=st.floats(1e-4, 0.63), logT=st.floats(-8, 3), name=st.sampled_from(sorted(MODELS)))
def test_properties_over_valid_domain(mat, phi, logT, name):
    m = model(name, mat)
    T = 10.0**logT
    T2 = T * 1.5
    for meth in METHODS_2:
        val = getattr(m, meth)(phi, T)
        assert math.isfinite(val), meth
    assert m.pressure(phi, T) > 0 and m.kinetic_pressure(phi, T) > 0 and m.collisional_pressure(phi, T) > 0
    assert 0 < m.frequency_ratio(phi, T) <= 1
    assert m.elastic_temperature(phi, T) >= 0
    # monotone in T_k
    assert m.pressure(phi, T2) > m.pressure(phi, T)
    assert m.collision_frequency(phi, T2) > m.collision_frequency(phi, T)
    assert m.dissipation(phi, T2) >= m.dissipation(phi, T)
    assert m.elastic_temperature(phi, T2) >= m.elastic_temperature(phi, T)
    assert m.frequency_ratio(phi, T2) <= m.frequency_ratio(phi, T)
    assert m.shear_stress(phi, T, 10.0) > 0


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: SSKT(MAT).pressure(0.0, 1e-2), "phi"),
        (lambda: SSKT(MAT).pressure(0.64, 1e-2), "phi"),
        (lambda: SSKT(MAT, rdf="carnahan-starling").pressure(-0.2, 1e-2), "phi"),
        (lambda: SSKT(MAT).pressure(0.3, -1e-2), "T_k"),
        (lambda: SSKT(MAT).pressure(0.3, np.nan), "T_k"),
        (lambda: SSKT(MAT).shear_stress(0.3, 1e-2, np.inf), "shear_rate"),
        (lambda: SSKT(MAT, H="printed"), "H"),
        (lambda: SSKT(MAT, elastic_frequency="fast"), "elastic_frequency"),
        (lambda: ClassicalKT(MAT, J="full"), "J"),
        (lambda: ClassicalKT(MAT, rdf="nope"), "rdf"),
        (lambda: ClassicalKT(MAT, rdf="torquato", rdf_params={"phi_max": 0.6}), "parameter"),
        (lambda: ClassicalKT({"d": 1}), "material"),
        (lambda: model("hard-sphere", MAT), "model"),
        (lambda: model("sskt-corrected", MAT, H="paper"), "fixes"),
        (lambda: SSKT(MAT, rdf="torquato", rdf_params={"phi_c": 0.6}).pressure(0.61, 1e-2), "phi"),
    ],
)
def test_invalid_inputs_raise_clear_errors(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


def test_custom_rdf_callable():
    m = ClassicalKT(MAT, rdf=lambda phi: 1.0 + 0.0 * np.asarray(phi))
    assert m.g0(0.3) == 1.0
    assert m.collision_frequency_kt(0.3, 1e-2) == pytest.approx(12 / MAT.d * 0.3 * math.sqrt(1e-2 / math.pi))
