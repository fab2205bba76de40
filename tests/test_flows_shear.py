"""Steady simple shear: T* = 2 J l/(15(1-e^2)) for every model, stiffness scaling, Table 2."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sskt import Material, ParameterError, model
from sskt.theory.closures import J_dense, steady_shear_temperature
from sskt.flows import CORRELATION_LENGTHS, correlation_length, steady_shear, table2
from sskt.flows.shear import TABLE2_DEM, format_table2

ALL_MODELS = ["classical", "berzi-jenkins", "berzi-jenkins-extended", "sskt", "sskt-corrected"]


@settings(max_examples=25, deadline=None)
@given(
    name=st.sampled_from(ALL_MODELS),
    ell=st.sampled_from(list(CORRELATION_LENGTHS)),
    J=st.sampled_from(["dense", "garzo-dufty"]),
    phi=st.floats(0.02, 0.62),
    e=st.floats(0.2, 0.99),
    k_star=st.floats(10.0, 1e9),
    rate=st.floats(0.1, 100.0),
    d=st.floats(1e-4, 1e-1),
)
def test_temperature_closed_form_every_model(name, ell, J, phi, e, k_star, rate, d):
    m = model(name, Material.from_k_star(d=d, rho=2500.0, k_star=k_star, shear_rate=rate, e=e), J=J)
    r = steady_shear(m, phi, rate, ell)
    expected = steady_shear_temperature(m.J(phi), e, correlation_length(ell, m, phi))
    assert float(r.T_star) == pytest.approx(float(expected), rel=1e-12)
    assert abs(float(r.balance_residual)) < 1e-10
    assert float(r.T_k) == pytest.approx(float(expected) * (d * rate) ** 2, rel=1e-12)


def test_reference_values():
    m = Material.from_k_star(d=1.0, rho=1.0, k_star=1e3, shear_rate=1.0, e=0.7)
    # conventions §10: 2 J∞/(15(1-e²)) = 0.253439 where l = 1 (phi < 0.49)
    assert float(steady_shear("sskt", 0.3, 1.0, material=m).T_star) == pytest.approx(0.253439, abs=5e-7)
    # conventions §7: Torquato, phi_c = 0.64: T* = 0.41 at phi = 0.6
    r = steady_shear("sskt", 0.6, 1.0, material=m, rdf_params={"phi_c": 0.64})
    assert float(r.T_star) == pytest.approx(0.41, abs=0.005)
    # conventions §10: t_c gamma = 5.1158e-2 at k* = 1e3
    assert m.contact_time == pytest.approx(5.1158e-2, rel=1e-4)


@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5, 0.6])
@pytest.mark.parametrize("name", ["berzi-jenkins", "sskt", "sskt-corrected"])
def test_stiffness_scaling(phi, name):
    """T* independent of k*; p_col and tau are the classical ones times f/f_KT; p_kin is not reduced."""
    out = {}
    for ks in (1e3, 1e9):
        mat = Material.from_k_star(d=2e-3, rho=2500.0, k_star=ks, shear_rate=10.0, e=0.8)
        out[ks] = (steady_shear(name, phi, 10.0, material=mat), steady_shear("classical", phi, 10.0, material=mat))
    soft, hard = out[1e3]
    assert float(soft.T_star) == pytest.approx(float(out[1e9][0].T_star), rel=1e-12)
    assert float(soft.T_k) == pytest.approx(float(hard.T_k), rel=1e-12)
    f = float(soft.f_over_f_KT)
    assert f < 1.0
    assert float(soft.p_col / hard.p_col) == pytest.approx(f, rel=1e-12)
    assert float(soft.tau / hard.tau) == pytest.approx(f, rel=1e-12)
    assert float(soft.p_kin) == pytest.approx(float(hard.p_kin), rel=1e-12)


def test_given_temperature():
    mat = Material.from_k_star(d=1.0, rho=1.0, k_star=1e7, shear_rate=1.0, e=0.7)
    solved = steady_shear("classical", 0.6, 1.0, material=mat)
    given_T = steady_shear("classical", 0.6, 1.0, material=mat, T_k=0.66)
    assert given_T.given_T_k and float(given_T.T_star) == pytest.approx(0.66)
    # the residual measures how far the measured T_k is from the balance
    assert float(given_T.balance_residual) == pytest.approx(0.66 / float(solved.T_star) - 1.0, rel=1e-10)


def test_vectorised_over_phi():
    mat = Material.from_k_star(d=1.0, rho=1.0, k_star=1e4, shear_rate=1.0, e=0.7)
    phis = np.linspace(0.1, 0.6, 11)
    r = steady_shear("sskt", phis, 1.0, material=mat)
    for i, p in enumerate(phis):
        ri = steady_shear("sskt", p, 1.0, material=mat)
        assert r.p[i] == pytest.approx(float(ri.p), rel=1e-13)
    assert set(r.columns()) >= {"phi", "T_star", "p_star", "tau_star", "tau_over_p", "T_e", "tc_over_tf"}


def test_correlation_lengths():
    m = model("classical", Material(1.0, 1.0, 1e3, 0.7), rdf="torquato")
    assert float(correlation_length("paper", m, 0.3)) == 1.0  # below phi_f: max(., 1)
    assert float(correlation_length("paper", m, 0.6)) == pytest.approx(1 + 0.04 * (m.g0(0.6) - 5.691627), rel=1e-6)
    assert float(correlation_length("paper", m, 0.6, g0_f=1.0)) == pytest.approx(1 + 0.04 * (m.g0(0.6) - 1.0))
    assert float(correlation_length("one", m, 0.6)) == 1.0
    assert float(correlation_length("jenkins-2007", m, 0.6)) == float(correlation_length("jenkins2007", m, 0.6))
    jk = float(correlation_length("jenkins2007", m, 0.6))
    assert jk == pytest.approx(0.5 * (15 * 0.51 * 0.36 / J_dense(0.7)) ** (1 / 3) * (0.6 * m.g0(0.6)) ** (2 / 9))
    assert float(correlation_length(1.7, m, 0.4)) == 1.7
    assert float(correlation_length(lambda p: 1 + p, m, 0.4)) == pytest.approx(1.4)
    # l enters T* linearly
    mat = Material(1.0, 1.0, 1e3, 0.7)
    a = steady_shear("sskt", 0.55, 1.0, "one", material=mat)
    b = steady_shear("sskt", 0.55, 1.0, 2.5, material=mat)
    assert float(b.T_star / a.T_star) == pytest.approx(2.5)


def test_table2():
    rows = table2(rdf="chialvo-sundaresan", rdf_params={"phi_c": 0.634})
    assert len(rows) == 6 and {r["k_star"] for r in rows} == {1e3, 1e7}
    for name in ("classical", "berzi-jenkins", "sskt"):
        a, b = (next(r for r in rows if r["model"] == name and r["k_star"] == ks) for ks in (1e3, 1e7))
        assert a["T_star"] == pytest.approx(b["T_star"], rel=1e-12)
        assert a["p_star"] / b["p_star"] == pytest.approx(a["f_over_f_KT"] / b["f_over_f_KT"], rel=0.05)
        assert "dem_p_star" in a
    assert rows[0]["dem_p_star"] in {r["p_star"] for r in TABLE2_DEM}
    text = format_table2(rows, "g0 = chialvo-sundaresan phi_c = 0.634")
    assert "DEM" in text and "chialvo-sundaresan" in text and "40.48" in text
    # away from Table 2's state there are no DEM columns
    assert "dem_p_star" not in table2(phi=0.5)[0]


MAT = Material(1.0, 1.0, 1e3, 0.7)
BAD = [
    (dict(model="sskt", phi=0.3, shear_rate=1.0, material=Material(1.0, 1.0, 1e3, 1.0)), "no steady state"),
    (dict(model="sskt", phi=0.3, shear_rate=0.0, material=MAT), "shear_rate"),
    (dict(model="sskt", phi=0.65, shear_rate=1.0, material=MAT), "phi"),
    (dict(model="sskt", phi=0.3, shear_rate=1.0, material=MAT, correlation_length="nope"), "correlation_length"),
    (dict(model="sskt", phi=0.3, shear_rate=1.0, material=MAT, correlation_length=-1.0), "correlation length"),
    (dict(model="sskt", phi=0.3, shear_rate=1.0, material=MAT, T_k=-1.0), "T_k"),
    (dict(model="sskt", phi=0.3, shear_rate=1.0), "material"),
]


@pytest.mark.parametrize("kwargs,match", BAD)
def test_invalid_inputs(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        steady_shear(**kwargs)


@pytest.mark.parametrize("name", ["classical", "berzi-jenkins", "sskt"])
def test_dilute_limit_holds_down_to_where_float64_underflows_then_phi_is_refused_by_name(name):
    """T* is φ-independent in the dilute limit down to φ = 1e-150 (Γ and τ ∝ φ², both still normal floats
    at d = 1 mm); at φ = 1e-170 both underflow to 0 and the 0/0 balance is refused naming phi, not a NaN."""
    mat = Material.from_k_star(d=1e-3, rho=2500.0, k_star=1e3, shear_rate=1.0, e=0.7)
    t = [float(steady_shear(name, phi, 1.0, material=mat).T_star) for phi in (1e-8, 1e-80, 1e-150)]
    assert np.isfinite(t).all() and t[1] == pytest.approx(t[0], rel=1e-6) and t[2] == pytest.approx(t[0], rel=1e-6)
    for kw in ({}, {"T_k": 1e-3}):
        with pytest.raises(ParameterError, match=r"phi = 1e-170.*dissipation.*shear stress"):
            steady_shear(name, 1e-170, 1.0, material=mat, **kw)
    with pytest.raises(ParameterError, match=r"phi = 1e-200"):
        steady_shear(name, np.array([0.3, 1e-200]), 1.0, material=mat)


def test_elastic_with_measured_temperature_works():
    r = steady_shear("sskt", 0.3, 1.0, material=Material(1.0, 1.0, 1e3, 1.0), T_k=0.2)
    assert np.isfinite(float(r.p)) and float(r.balance_residual) == -1.0  # nothing dissipates


def test_chialvo_sundaresan_dense_temperature_with_either_freezing_value():
    """conventions §7: CS g0 (phi_c = 0.634) at Table 2's state gives T* = 0.618 with its own g0(0.49),
    0.644 with the hard-sphere fluid's 5.691627."""
    m = Material.from_k_star(d=1.0, rho=1.0, k_star=1e3, shear_rate=1.0, e=0.7)
    kw = dict(material=m, rdf="chialvo-sundaresan", rdf_params={"phi_c": 0.634})
    own = steady_shear("sskt", 0.6, 1.0, **kw)
    assert float(model("sskt", m, rdf="chialvo-sundaresan", rdf_params={"phi_c": 0.634}).g0(0.49)) == pytest.approx(
        8.240, abs=5e-4)
    assert float(own.T_star) == pytest.approx(0.618, abs=5e-4)
    assert float(steady_shear("sskt", 0.6, 1.0, g0_f=5.691627, **kw).T_star) == pytest.approx(0.644, abs=5e-4)


def test_a_g0_undefined_at_the_freezing_point_is_named_not_the_users_phi():
    m = Material(1.0, 1.0, 1e3, 0.7)
    with pytest.raises(ParameterError, match=r"g0_f = g0\(phi_f = 0.49\).*lun-savage.*give g0_f"):
        steady_shear("sskt", 0.3, 1.0, material=m, rdf="lun-savage", rdf_params={"phi_max": 0.45})
    # with g0_f given, or another correlation length, it runs
    assert np.isfinite(float(steady_shear("sskt", 0.3, 1.0, material=m, rdf="lun-savage", rdf_params={"phi_max": 0.45},
                                          g0_f=5.691627).T_star))
    assert np.isfinite(float(steady_shear("sskt", 0.3, 1.0, "one", material=m, rdf="lun-savage",
                                          rdf_params={"phi_max": 0.45}).T_star))


@pytest.mark.parametrize("phi, T_k", [(0.3, [1e-3, 1e-2, 1e-1]), ([0.2, 0.3, 0.4], 1e-2), ([0.2, 0.3, 0.4], [1e-3, 1e-2, 1e-1])])
def test_every_column_has_one_length_when_phi_or_T_k_is_an_array(phi, T_k):
    mat = Material(1e-3, 2500.0, 1e3, 0.7)
    r = steady_shear("sskt", phi, 10.0, material=mat, T_k=T_k)
    assert {np.shape(c) for c in r.columns().values()} == {(3,)}
    for i in range(3):
        one = steady_shear("sskt", np.broadcast_to(phi, 3)[i], 10.0, material=mat, T_k=np.broadcast_to(T_k, 3)[i])
        assert r.tau[i] == pytest.approx(float(one.tau), rel=1e-13)
        assert r.g0[i] == pytest.approx(float(one.g0), rel=1e-13)
