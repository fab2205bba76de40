"""Regime maps: grid contours equal the closed form; T_e/T_k ∝ k*^-1/2; Chialvo–Sundaresan inputs."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sskt import Material, ParameterError
from sskt.theory.closures import J_dense, effective_restitution
from sskt.flows import PHI_C_DEFAULTS, regime_map
from sskt.flows.regime import contour_closed_form, marching_squares_contour, phi_c_default, shear_temperature_cs
from sskt.theory.rdf import chialvo_sundaresan

KS = np.logspace(0, 10, 81)


@settings(max_examples=15, deadline=None)
@given(mu=st.floats(0.0, 1.5), e=st.floats(0.3, 0.99), dphi=st.floats(0.0, 0.03), H=st.sampled_from(["paper", "exact"]))
def test_grid_contours_equal_closed_form(mu, e, dphi, H):
    pc = phi_c_default(mu) + dphi
    r = regime_map(mu, e, np.linspace(0.05, pc - 0.003, 40), KS, phi_c=pc, H=H)
    for level, cl in r.contours.items():
        ok = np.isfinite(cl["k_star_grid"])
        assert ok.sum() > 10
        assert np.max(np.abs(cl["rel_diff"][ok])) < 1e-10
        # off-grid only where the closed form is outside the k* range
        off = cl["k_star_closed"][~ok]
        assert np.all((off < KS[0] * (1 + 1e-9)) | (off > KS[-1] * (1 - 1e-9)))


def test_ratio_formula_and_scaling():
    e, mu, pc = 0.7, 0.5, 0.587
    phi = np.array([0.2, 0.4, 0.55])
    r = regime_map(mu, e, phi, KS, phi_c=pc)
    H = Material(1.0, 1.0, 1.0, e).H
    g0 = chialvo_sundaresan(phi, pc)
    T = shear_temperature_cs(phi, e, mu, pc)
    expected = 2 * np.sqrt(3) * H * phi[:, None] * g0[:, None] * np.sqrt(T[:, None] * (np.pi**2 + np.log(e) ** 2) / KS)
    assert np.allclose(r.ratio, expected, rtol=1e-12)
    # T_e/T_k ∝ k*^{-1/2}
    assert np.allclose(r.ratio[:, 1:] / r.ratio[:, :-1], np.sqrt(KS[:-1] / KS[1:]), rtol=1e-12)


def test_marching_squares_agrees_away_from_jamming():
    r = regime_map(0.5, 0.7, np.linspace(0.05, 0.585, 150), np.logspace(0, 10, 201), phi_c=0.587)
    for level in (0.1, 0.2, 0.5):
        p, k = marching_squares_contour(r, level)
        sel = p < 0.55  # near phi_c, g0 ~ (phi_c - phi)^-3/2 is too steep for linear interpolation in phi
        kc = contour_closed_form(p[sel], level, 0.7, 0.5, 0.587)
        assert np.max(np.abs(np.log(k[sel] / kc))) < 5e-3


def test_temperature_branches():
    # collisional branch uses e_eff in the dissipation, J of the particle's e
    e, mu = 0.7, 0.5
    ee = effective_restitution(e, mu)
    assert shear_temperature_cs(0.2, e, mu, 0.587) == pytest.approx(2 * J_dense(e) / (15 * (1 - ee**2)))
    # dense branch
    assert shear_temperature_cs(0.586, e, mu, 0.587) == pytest.approx(0.06 / np.sqrt(0.001))


def test_H_exact_scales_contour_by_H_squared():
    m = Material(1.0, 1.0, 1.0, 0.7)
    a = contour_closed_form(0.4, 0.2, 0.7, 0.1, 0.61, H="paper")
    b = contour_closed_form(0.4, 0.2, 0.7, 0.1, 0.61, H="exact")
    assert b / a == pytest.approx((m.H_exact / m.H) ** 2)
    assert contour_closed_form(0.4, 0.1, 0.7, 0.1, 0.61) / a == pytest.approx(4.0)  # ∝ 1/c^2


def test_a_level_too_high_or_low_for_any_contour_gives_k_star_zero_or_inf_not_an_overflow():
    """k* ∝ 1/c²: past c ≈ 1e154 the square of a float overflows; k* is then 0, below every grid. Below
    c ≈ 1e-154 it underflows to 0; k* is then inf, above every grid, with no NumPy warning."""
    a = contour_closed_form(0.4, 1e100, 0.7, 0.1, 0.61)
    assert a > 0.0 and a == pytest.approx(contour_closed_form(0.4, 0.2, 0.7, 0.1, 0.61) * (0.2 / 1e100) ** 2)
    assert contour_closed_form(0.4, 1e200, 0.7, 0.1, 0.61) == 0.0
    r = regime_map(0.5, 0.7, np.linspace(0.05, 0.5, 6), KS, levels=[1e200, 0.2])
    assert not np.isfinite(r.contours[1e200]["k_star_grid"]).any()
    assert np.all(r.contours[1e200]["k_star_closed"] == 0.0)
    assert np.isfinite(r.contours[0.2]["k_star_grid"]).sum() > 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert contour_closed_form(0.4, 1e-200, 0.7, 0.1, 0.61) == np.inf
        r = regime_map(0.5, 0.7, np.linspace(0.05, 0.5, 6), KS, levels=[1e-200])
    assert not np.isfinite(r.contours[1e-200]["k_star_grid"]).any()
    assert np.all(r.contours[1e-200]["k_star_closed"] == np.inf)


def test_phi_c_defaults():
    assert PHI_C_DEFAULTS[0.1] == 0.61 and PHI_C_DEFAULTS[0.5] == 0.587 and PHI_C_DEFAULTS[1.0] == 0.58
    assert phi_c_default(0.0) == 0.634
    assert phi_c_default(0.3) == pytest.approx(0.61 + (0.587 - 0.61) * 0.5)
    assert regime_map(1.0, 0.7, [0.3], KS).phi_c == 0.58
    assert regime_map(1.0, 0.7, [0.3], KS, phi_c=0.6).phi_c == 0.6


BAD = [
    (dict(mu=0.5, e=0.7, phi=[0.3, 0.59], k_star=KS), "phi"),
    (dict(mu=0.5, e=0.7, phi=[0.3], k_star=KS[::-1]), "increasing"),
    (dict(mu=0.5, e=0.7, phi=[0.3], k_star=[-1.0, 1.0]), "k_star"),
    (dict(mu=-0.1, e=0.7, phi=[0.3], k_star=KS), "mu"),
    (dict(mu=0.5, e=1.2, phi=[0.3], k_star=KS), "e"),
    (dict(mu=0.0, e=1.0, phi=[0.3], k_star=KS), "e_eff"),
    (dict(mu=0.5, e=0.7, phi=[0.3], k_star=KS, H="other"), "H"),
    (dict(mu=0.5, e=0.7, phi=[0.3], k_star=KS, phi_c=1.5), "phi_c"),
    (dict(mu=0.5, e=0.7, phi=[0.3], k_star=KS, levels=[0.0]), "levels"),
]


@pytest.mark.parametrize("kwargs,match", BAD)
def test_invalid_inputs(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        regime_map(**kwargs)
