"""Radial distribution functions: limits, reference values, ranges, registry."""

import numpy as np
import pytest

from sskt import ParameterError, rdf


@pytest.mark.parametrize("name", list(rdf.RDFS))
def test_dilute_limit_is_one(name):
    g0 = rdf.get(name)
    assert g0(1e-9) == pytest.approx(1.0, abs=1e-6 if name != "sinclair-jackson" else 2e-3)


@pytest.mark.parametrize("name", list(rdf.RDFS))
def test_increasing_finite_and_positive(name):
    g0 = rdf.get(name)
    phi = np.linspace(1e-4, 0.62, 400)
    vals = g0(phi)
    assert np.all(np.isfinite(vals)) and np.all(vals >= 1.0 - 1e-12)
    assert np.all(np.diff(vals) > 0)


def test_carnahan_starling_reference():
    assert rdf.carnahan_starling(0.49) == pytest.approx(5.691627, abs=1e-6)  # conventions §10
    assert rdf.carnahan_starling(0.2) == pytest.approx(0.9 / 0.512)


def test_torquato_continuous_and_dense_branch():
    lo, hi = rdf.torquato(0.49 - 1e-12), rdf.torquato(0.49 + 1e-12)
    assert lo == pytest.approx(hi, rel=1e-9)
    assert rdf.torquato(0.6, phi_c=0.64) == pytest.approx(5.691627 * 0.15 / 0.04, rel=1e-6)
    assert rdf.torquato(0.3) == pytest.approx(rdf.carnahan_starling(0.3))


def test_chialvo_sundaresan_is_cs_plus_divergent_term():
    phi, pc = 0.55, 0.61
    assert rdf.chialvo_sundaresan(phi, pc) == pytest.approx(rdf.carnahan_starling(phi) + 0.58 * phi**2 / (pc - phi) ** 1.5)


@pytest.mark.parametrize(
    "call",
    [
        lambda: rdf.carnahan_starling(0.0),
        lambda: rdf.carnahan_starling(-0.1),
        lambda: rdf.carnahan_starling(0.64),
        lambda: rdf.torquato(0.64),
        lambda: rdf.torquato(0.62, phi_c=0.61),
        lambda: rdf.torquato(0.3, phi_f=0.7, phi_c=0.64),
        lambda: rdf.chialvo_sundaresan(0.634, 0.634),
        lambda: rdf.lun_savage(0.65),
        lambda: rdf.ma_ahmadi(0.7),
        lambda: rdf.sinclair_jackson(np.array([0.1, 0.7])),
        lambda: rdf.carnahan_starling(np.nan),
    ],
)
def test_out_of_range_is_a_clear_error(call):
    with pytest.raises(ParameterError, match=r"phi|phi_f|phi_c"):
        call()


def test_registry_errors():
    with pytest.raises(ParameterError, match="unknown"):
        rdf.get("percus-yevick-typo")
    with pytest.raises(ParameterError, match="no parameter"):
        rdf.get("carnahan-starling", phi_c=0.6)


def test_array_broadcast_equals_scalar():
    phi = np.array([0.05, 0.3, 0.55])
    for name in rdf.RDFS:
        g0 = rdf.get(name)
        np.testing.assert_allclose(g0(phi), [g0(float(p)) for p in phi], rtol=1e-15)
