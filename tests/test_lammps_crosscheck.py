"""Cross-check: the built-in engine and LAMMPS run the same case from the same initial state.

Cases: homogeneous gas, N = 2000, φ = 0.3, initial t_c/t_f = 0.1 (paper's f_KT),
Δt = t_c/50, e = 1 (steady) and e = 0.9 (cooling), 12 initial collision times, sampled every 30 steps.

Error estimate: the series is cut into 10 time blocks; the statistical error of a block mean of a
quantity q is taken from R = 3 *replicas* of the built-in engine started from independent initial
states (other seeds, same N, φ, T_k0): σ_rel = rms over blocks of the replicas' relative standard
deviation (ddof = 1), pooled over the 10 blocks (20 degrees of freedom). The two engines start from
one state, so their difference is at most that of two independent runs, √2 σ. Tolerance: every
block mean agrees within 4 √2 σ_rel (relative), for q = T_k, T_e/T_k and contacts per particle;
with contact tracking on, also the collision rate and the mean contact duration.
Measured: e = 1, every block within 1 σ; e = 0.9, within 1.8 σ (T_k, T_e/T_k), 2.4 σ (contacts,
collision rate), 2.9 σ (mean contact duration, σ_rel = 0.3 %; 8.074e-5 vs 8.068e-5 s); the e = 1 trajectories coincide to 1e-15 at
first (same arithmetic), the e = 0.9 ones part at ~1e-5 after the first contacts (the engines
evaluate the dashpot velocity differently) and then decorrelate, as chaotic dynamics must.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _lammps_helpers import need_lammps
from sskt.dem.run.case import case_from_dict

pytestmark = pytest.mark.lammps

N, PHI, N_BLOCKS, REPLICAS = 2000, 0.3, 10, 3
QUANTITIES = ("T_k", "T_e/T_k", "contacts_per_particle", "collision_rate", "mean_contact_duration")


def _case(e: float, seed: int = 1):
    d = 1e-3
    g0 = (1 - PHI / 2) / (1 - PHI) ** 3
    data = {"material": {"d": d, "rho": 2500.0, "k": 1e3, "e": e}, "system": {"n_particles": N, "phi": PHI, "seed": seed},
            "initial": {"T_k": 1.0}, "run": {"duration": 1.0}}
    t_c = case_from_dict(data).material_obj().contact_time
    data["initial"]["T_k"] = math.pi * (0.1 / (t_c * 12 / d * PHI * g0)) ** 2  # t_c/t_f = 0.1 at t = 0
    data["run"].update(duration=12 * t_c / 0.1, sample_every_steps=30)
    return case_from_dict(data)


def _blocks(series, q):
    x = series["T_e"] / series["T_k"] if q == "T_e/T_k" else series[q]
    x = np.asarray(x, dtype=float)[1:]  # drop t = 0 (no interval, no events)
    return np.array([np.nanmean(b) for b in np.array_split(x, N_BLOCKS)])


@pytest.fixture(scope="module", params=[1.0, 0.9], ids=["e=1", "e=0.9"])
def both(request):
    need_lammps()
    from sskt.dem.run import runner as dem
    from sskt.dem.run.init import initial_state
    from sskt.dem.lammps import run as lammps_run

    case = _case(request.param)
    state = initial_state(case)
    builtin = dem.run(case, state=state, progress=False)
    lammps = lammps_run(case, state=state, track_contacts=True)
    replicas = [dem.run(_case(request.param, seed=s), progress=False) for s in range(11, 11 + REPLICAS)]
    return request.param, builtin, lammps, replicas


@pytest.mark.parametrize("q", QUANTITIES)
def test_engines_agree_within_statistical_error(both, q):
    e, builtin, lammps, replicas = both
    b, l = _blocks(builtin.series, q), _blocks(lammps.series, q)
    reps = np.array([_blocks(r.series, q) for r in replicas])
    sigma_rel = math.sqrt(np.mean((reps.std(axis=0, ddof=1) / reps.mean(axis=0)) ** 2))
    dev = np.abs(b / l - 1)
    assert np.all(dev <= 4 * math.sqrt(2) * sigma_rel), (
        f"e = {e}, {q}: block deviations {np.round(dev / sigma_rel, 2)} σ (σ_rel = {sigma_rel:.3g})")


def test_same_state_same_start(both):
    """Both engines read the same state: equal T_k, E_el and contacts at t = 0 and at the first sample."""
    e, builtin, lammps, _ = both
    for c in ("T_k", "E_el", "n_contacts"):
        assert builtin.series[c][0] == pytest.approx(lammps.series[c][0], rel=1e-12, abs=1e-30), c
    assert builtin.series["T_k"][1] == pytest.approx(lammps.series["T_k"][1], rel=1e-3)


def test_contact_events_follow_the_identity(both):
    """contacts per particle = collision rate × mean duration of all contacts, on LAMMPS too."""
    _, _, lammps, _ = both
    m = lammps.summary["mean"]
    assert m["collision_rate"] * m["mean_contact_duration"] == pytest.approx(m["contacts_per_particle"], rel=0.05)


@pytest.mark.parametrize("e, clip", [(1.0, False), (0.9, False), (0.7, False), (0.7, True)])
def test_head_on_collision_same_on_both_engines(tmp_path, e, clip):
    """One head-on collision from the same state: the restitution (final relative velocity) and the
    number of steps in contact agree between the engines (and with e, t_c of conventions §1).

    Measured e_meas/e (built-in, LAMMPS): e = 1: 0.99999, 0.99999 (identical bits); e = 0.9: 0.99979,
    0.99973; e = 0.7: 0.9992, 1.0106 -- LAMMPS' velocity Verlet puts the half-step velocity in the
    dashpot, an O(Δt) error the built-in engine avoids, whose sign and size depend on the phase of the
    step at which the contact starts: 0.9958 to 1.0107 over five phases at Δt = t_c/50; steps in
    contact 50, 50 (49 for LAMMPS at 0.7 from this state).
    With the attractive dashpot force clipped (``pair_style granular ... limit_damping`` on LAMMPS):
    e = 0.7: 1.0320, 1.0316; e = 0.9: 1.00057, 1.00072."""
    need_lammps()
    from sskt.dem.run import runner as dem
    from _lammps_helpers import head_on_state, make_case
    from sskt.dem.lammps import run as lammps_run
    from sskt.dem.engine.state import State

    case = make_case(material__e=e, system__n_particles=2, system__phi=0.01)
    V = 0.1
    case = make_case(material__e=e, system__n_particles=2, system__phi=0.01, contact__clip_attractive=clip,
                     run__duration=3 * case.material_obj().contact_time + 0.05 * case.material.d / V,
                     run__sample_every_steps=1)
    s = head_on_state(case, V)
    state = State(x=s.x, v=s.v, radius=s.radius, mass=s.mass, box=s.box)
    out = []
    for runner in (lambda: dem.run(case, state=state, progress=False), lambda: lammps_run(case, state=state)):
        r = runner()
        fin = r.state.sorted_by_id() if hasattr(r.state, "sorted_by_id") else r.state
        e_meas = (fin.v[1, 0] - fin.v[0, 0]) / V
        steps = int(np.sum(np.asarray(r.series["n_contacts"]) > 0))
        out.append((e_meas, steps))
    (e_b, n_b), (e_l, n_l) = out
    assert e_b == pytest.approx(e_l, rel=0.015) and abs(n_b - n_l) <= 1
    assert n_l * case.dt == pytest.approx(case.material_obj().contact_time, abs=1.01 * case.dt)


def test_sheared_case_agrees_on_both_engines():
    """Simple shear φ = 0.5, e = 0.7, k* = 10⁴, N = 512 from one state (sskt's Lees–Edwards vs LAMMPS'
    fix deform/remap v): steady T*, p*, τ* agree within 3 combined standard errors (each engine's
    Flyvbjerg–Petersen error of its window mean; the runs decorrelate within a few strain units, so
    they are treated as independent). Measured at strain 20 (run here: strain 12) (window from strain 5): T* 0.264 ± 0.004
    vs 0.266 ± 0.003, p* 1.92 ± 0.04 vs 1.91 ± 0.02, τ* 0.82 ± 0.03 vs 0.84 ± 0.02 (built-in vs LAMMPS)."""
    need_lammps()
    from sskt.dem.run import runner as dem
    from sskt.dem.lammps import run as lammps_run
    from sskt.dem.lammps.run import _default_state

    g, d, rho = 10.0, 1e-3, 2500.0
    case = case_from_dict({"material": {"d": d, "rho": rho, "k_star": 1e4, "e": 0.7},
                           "system": {"n_particles": 512, "phi": 0.5, "seed": 4},
                           "initial": {"T_k": 0.25 * (d * g) ** 2},
                           "flow": {"kind": "shear", "shear_rate": g, "steady_after_strain": 4.0},
                           "run": {"strain": 12.0}})
    state = _default_state(case)
    b = dem.run(case, state=state, progress=False)
    lm = lammps_run(case, state=state)
    assert b.series["T_k"][0] == pytest.approx(lm.series["T_k"][0], rel=1e-10)
    for q in ("T_k", "p", "tau_xy", "contacts_per_particle"):
        mb, sb = b.summary["mean"][q], b.summary["stderr"][q]
        ml, sl = lm.summary["mean"][q], lm.summary["stderr"][q]
        assert abs(mb - ml) <= 3 * math.hypot(sb, sl), f"{q}: {mb:.4g} ± {sb:.2g} vs {ml:.4g} ± {sl:.2g}"
    assert lm.summary["mean"]["tau_xy"] > 0


@pytest.mark.parametrize("mu, b", [(0.1, 0.5), (0.5, 0.3), (0.5, 0.8)])
def test_oblique_frictional_collision_same_on_both_engines(mu, b):
    """Friction (gran/hooke/history, k_t = 2/7 k, γ_t = ½ γ_n, Coulomb cap μ|F_n|) against the built-in
    tangential law: one oblique collision (impact parameter b d, e = 0.8) gives the same final
    velocities within 1 % of V and spins within 3 % of V/d. Measured: sliding (μ = 0.1): 3e-4 V and
    6e-5 V/d; sticking (μ = 0.5): up to 3e-3 V and 2e-2 V/d (the spin differs by ~2 %) — the engines
    differ in how the stored tangential displacement is turned into the new tangent plane and in the
    half-step velocity LAMMPS' velocity Verlet puts into the dashpots."""
    need_lammps()
    from sskt.dem.run import runner as dem
    from _lammps_helpers import make_case
    from sskt.dem.lammps import run as lammps_run
    from sskt.dem.engine.state import State

    V, d = 0.1, 1e-3
    t_c = make_case().material_obj().contact_time
    case = make_case(material__e=0.8, material__mu=mu, system__n_particles=2, system__phi=0.01,
                     run__duration=4 * t_c + 0.6 * d / V, run__sample_every_steps=10)
    L, m = case.box_length, case.material_obj().mass
    x = np.array([[L / 2 - 0.55 * d, L / 2 - b * d / 2, L / 2], [L / 2 + 0.55 * d, L / 2 + b * d / 2, L / 2]])
    v = np.array([[V / 2, 0, 0], [-V / 2, 0, 0]])
    state = State(x=x, v=v, radius=np.full(2, d / 2), mass=np.full(2, m), box=np.full(3, L))
    fb = dem.run(case, state=state, progress=False).state.sorted_by_id()
    fl = lammps_run(case, state=state).state.sorted_by_id()
    assert np.abs(fb.v[0, 0] - V / 2) > 0.1 * V  # they did collide
    assert np.max(np.abs(fb.v - fl.v)) <= 0.01 * V
    assert np.max(np.abs(fb.omega - fl.omega)) <= 0.03 * V / d
