"""Research-size DEM checks (``pytest -m slow``): they print what they measure.

They compare with the *independent DEM* of conventions §11 (an external reference for the same
model), not with the paper's theory; where the paper's relations fail, that is a result.
"""

import math

import numpy as np
import pytest

from sskt.dem import case_from_dict, run

from test_dem_physics import haff_theta, make_case

pytestmark = pytest.mark.slow


def measure_elastic(tc_over_tf, n=3000, phi=0.3, tf_total=30.0):
    case = make_case(n=n, phi=phi, e=1.0, tc_over_tf=tc_over_tf, duration_tf=tf_total, samples=300)
    data = case.to_dict()
    data["run"]["average_after"] = 5.0 / tf_total * case.duration
    res = run(case_from_dict(data), progress=False)
    sm = res.summary
    mat = case.material_obj()
    tc_tf = sm["reference"]["tc_over_tf_KT"]
    m, se = sm["mean"], sm["stderr"]
    ratio = m["T_e"] / m["T_k"] / (mat.H * tc_tf)
    ratio_se = ratio * math.hypot(se["T_e"] / m["T_e"], se["T_k"] / m["T_k"])
    return {"tc_tf": tc_tf, "Te_Tk_over_Htctf": ratio, "se": ratio_se,
            "contacts_over_tctf": m["contacts_per_particle"] / tc_tf,
            "f_over_fKT": sm["events"]["collision_rate"] * mat.contact_time / tc_tf,
            "binary_fraction": sm["events"]["binary_fraction"], "P_binary_paper": math.exp(-2 * tc_tf),
            "mean_duration_over_tc": sm["events"]["mean_contact_duration"] / mat.contact_time,
            "sskt_factor": 1.0 / (1.0 + (1.0 - phi) * tc_tf)}


@pytest.mark.parametrize("tc_tf, independent", [(0.05, 0.985), (0.2, 0.88), (0.35, 0.82)])
def test_elastic_Te_over_Tk_against_independent_dem(tc_tf, independent):
    r = measure_elastic(tc_tf)
    print(f"\n t_c/t_f = {r['tc_tf']:.4f}: (T_e/T_k)/(H t_c/t_f) = {r['Te_Tk_over_Htctf']:.4f} ± {r['se']:.4f} "
          f"(independent DEM {independent}, SSKT factor {r['sskt_factor']:.4f}); contacts/(t_c/t_f) = "
          f"{r['contacts_over_tctf']:.4f}; f t_c/(t_c/t_f) = {r['f_over_fKT']:.4f}; binary fraction "
          f"{r['binary_fraction']:.3f} (paper exp(-2 t_c/t_f) = {r['P_binary_paper']:.3f}); mean duration/t_c = "
          f"{r['mean_duration_over_tc']:.4f}")
    assert r["Te_Tk_over_Htctf"] == pytest.approx(independent, abs=0.03 + 3 * r["se"])


def test_haff_law_research_size():
    phi, e = 0.1, 0.8
    case = make_case(n=20000, phi=phi, e=e, tc_over_tf=0.01, duration_tf=4.0, samples=40)
    s = run(case, progress=False).series
    g0 = (1 - phi / 2) / (1 - phi) ** 3
    T0 = s["T_k"][0]
    tau = 8.0 / 1e-3 * (1 - e**2) * phi * g0 * np.sqrt(T0 / np.pi) * s["t"]
    rel = s["T_k"] / T0 / haff_theta(tau) - 1.0
    sel = s["T_k"] / T0 >= 0.5
    print(f"\n Haff N = 20000: max |T_k/Haff - 1| while T_k >= T_k0/2: {np.max(np.abs(rel[sel])):.4f}; "
          f"at the end (T_k/T_k0 = {s['T_k'][-1] / T0:.3f}): {rel[-1]:+.4f}")
    assert np.max(np.abs(rel[sel])) < 0.03


def test_inelastic_Te_over_Tk_vs_H():
    """e = 0.7, φ = 0.3, t_c/t_f = 0.05 cooling: (T_e/T_k)/(t_c/t_f) near H_exact, not the printed H (§2)."""
    case = make_case(n=4000, phi=0.3, e=0.7, tc_over_tf=0.05, duration_tf=6.0, samples=240)
    res = run(case, progress=False)
    s = res.series
    mat = case.material_obj()
    from sskt.theory.scales import tc_over_tf

    sel = s["t"] > 0.5 * case.duration / 6.0
    tc_tf = np.array([tc_over_tf(mat, case.system.phi, T) for T in s["T_k"][sel]])
    ratio = float(np.mean(s["T_e"][sel] / s["T_k"][sel] / tc_tf))
    print(f"\n e = 0.7: (T_e/T_k)/(t_c/t_f) = {ratio:.4f}; H printed {mat.H:.4f}, H_exact {mat.H_exact:.4f}")
    assert abs(ratio - mat.H_exact) < abs(ratio - mat.H)
