"""sskt analyze on a LAMMPS run that sskt did not write: a deck written here by hand.

Steady simple shear of N = 11³ = 1331 frictionless LSD spheres, φ = 0.4, e = 0.7, k* = k/(ρd³γ̇²) = 10³:
LAMMPS ``pair_style gran/hooke`` with ``fix deform xy erate γ̇ remap v`` (Lees–Edwards), started from a
jittered simple-cubic lattice with random velocities plus the linear profile, dumped with
``dump custom`` every 0.25 strain. sskt's built-in engine runs the same physical case from its own
initial state (the steady state does not depend on it). After 4 strain units both are steady; over
strain 4–14 the analysed dump and the built-in run agree within 3 combined standard errors
(block averages) in T_k, T_e and contacts per particle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _lammps_helpers import need_lammps
from sskt import Material
from sskt.analyze import analyze
from sskt.dem import case_from_dict, run

pytestmark = pytest.mark.lammps

D, RHO, E, K_STAR, RATE, PHI, SIDE = 1e-3, 2500.0, 0.7, 1e3, 10.0, 0.4, 11
STRAIN, STEADY = 14.0, 4.0
KB = 1.380649e-23  # J/K: LAMMPS' units si Boltzmann constant, for 'velocity create'


def _deck(folder, mat: Material, L: float, dt: float, steps: int, every: int) -> str:
    gamma_n = mat.eta_n / mat.m_eff  # gran/hooke: F_n = k ξ − m_eff γ_n v_n
    T0 = (0.5 * D * RATE) ** 2 * mat.mass / KB  # initial fluctuations ~ (d γ̇ / 2)²
    return f"""# simple shear of LSD spheres, by hand
units si
atom_style sphere
dimension 3
boundary p p p
comm_modify vel yes
lattice sc {L / SIDE!r}
region box prism 0 {L!r} 0 {L!r} 0 {L!r} 0 0 0 units box
create_box 1 box
create_atoms 1 box
set type 1 diameter {D!r}
set type 1 density {RHO!r}
displace_atoms all random {0.03 * D!r} {0.03 * D!r} {0.03 * D!r} 8123 units box
velocity all create {T0!r} 4928459 dist gaussian mom yes rot no
velocity all ramp vx 0.0 {RATE * L!r} y 0.0 {L!r} sum yes units box
pair_style gran/hooke {mat.k!r} 0.0 {gamma_n!r} 0.0 0.0 0
pair_coeff * *
neighbor {0.2 * D!r} bin
neigh_modify delay 0 every 1 check yes
timestep {dt!r}
fix 1 all nve/sphere
fix 2 all deform 1 xy erate {RATE!r} remap v flip yes
compute T all temp/deform
thermo_style custom step time c_T ke
thermo {every}
dump d all custom {every} {folder}/shear.dump id type radius mass x y z vx vy vz
dump_modify d time yes format float %.12g
run {steps}
"""


def test_lammps_shear_dump_agrees_with_the_builtin_engine(tmp_path):
    need_lammps()
    from sskt.dem.lammps.env import load_module

    n = SIDE**3
    L = (n * math.pi * D**3 / (6 * PHI)) ** (1 / 3)
    data = {"material": {"d": D, "rho": RHO, "k_star": K_STAR, "e": E},
            "system": {"n_particles": n, "phi": PHI, "seed": 5}, "initial": {"T_k": (0.5 * D * RATE) ** 2},
            "flow": {"kind": "shear", "shear_rate": RATE, "steady_after_strain": STEADY},
            "run": {"strain": STRAIN, "sample_every": 0.05 / RATE}}
    case = case_from_dict(data)
    mat = case.material_obj()
    assert case.box_length == pytest.approx(L, rel=1e-12)
    every = int(round(0.25 / RATE / case.dt))
    steps = int(round(STRAIN / RATE / case.dt))
    deck = tmp_path / "in.shear"
    deck.write_text(_deck(tmp_path, mat, L, case.dt, steps, every))
    lmp = load_module().lammps(cmdargs=["-log", str(tmp_path / "log.lammps"), "-screen", "none", "-nocite"])
    try:
        lmp.file(str(deck))
        assert lmp.get_natoms() == n
    finally:
        lmp.close()

    law = {"k": mat.k, "e": E, "mu": 0.0}  # masses and diameters are in the dump
    ana = analyze(tmp_path / "shear.dump", material=law, log=tmp_path / "log.lammps", t_from=STEADY / RATE,
                  progress=False)
    assert ana.summary["shear"]["source"] == "box"
    assert ana.summary["shear"]["shear_rate"] == pytest.approx(RATE, rel=1e-6)
    # LAMMPS' own peculiar-velocity temperature (compute temp/deform, dof 3N − 3) in the log, over the same
    # window, is the T_k the reader finds: T_k = k_B T (3N − 3)/(3N m)
    lg = ana.summary["log_thermo"]
    assert lg["rows"] >= 30
    T_log = KB * lg["mean"]["c_T"] * (3 * n - 3) / (3 * n * mat.mass)
    assert T_log == pytest.approx(ana.summary["mean"]["T_k"], rel=1e-3)
    builtin = run(case, progress=False)
    for q in ("T_k", "T_e", "contacts_per_particle"):
        a, sa = ana.summary["mean"][q], ana.summary["stderr"][q]
        b, sb = builtin.summary["mean"][q], builtin.summary["stderr"][q]
        assert abs(a - b) <= 3 * math.hypot(sa, sb), (
            f"{q}: LAMMPS dump {a:.5g} ± {sa:.2g}, built-in {b:.5g} ± {sb:.2g}: {abs(a - b) / math.hypot(sa, sb):.2f} SE")
    # the same analysis reads the built-in engine's own kind of file the same way: T* of the two agree too
    assert ana.summary["mean"]["T_star"] == pytest.approx(builtin.summary["mean"]["T_star"], rel=0.1)
    assert np.isfinite(ana.summary["mean"]["p"]) and ana.summary["mean"]["tau_xy"] > 0


def test_tilt_lag_gives_the_contacts_and_T_e_of_a_sheared_lammps_run(tmp_path):
    """A sheared LAMMPS run (N = 343, φ = 0.5, e = 0.7, k* = 10⁴, γ̇ L_y Δt = 0.0023 d) sampled and dumped
    every 25 steps to strain 0.5. LAMMPS' forces and series at step n > 0 use the image offset
    xy − γ̇ L_y Δt, the dump carries xy (docs/guide/lammps.md): with tilt_lag = 1 the analysis has the series'
    contacts in every frame and its T_e to 10⁻⁹ (measured 8·10⁻¹⁰; the series' Σξ² comes from contact
    distances, N_c d² − 2 d Σr + Σr²); with the dump's tilt 11 of 62 frames miss or gain contacts across the
    boundary and T_e is up to 40 % off. T_k is the same either way."""
    need_lammps()
    from _lammps_helpers import lattice_state, make_case
    from sskt.dem.lammps.run import run as lammps_run

    g, d, every = 10.0, 1e-3, 25
    kw = dict(material__k=None, material__k_star=1e4, material__e=0.7, system__phi=0.5, system__n_particles=343,
              flow__kind="shear", flow__shear_rate=g, run__duration=None, run__strain=0.5,
              initial__T_k=0.25 * (d * g) ** 2)
    dt = make_case(**kw).dt
    case = make_case(**kw, run__sample_every_steps=every, output__trajectory_every=every * dt)
    st = lattice_state(case)
    st.v[:, 0] += g * (st.x[:, 1] - 0.5 * st.box[1])
    r = lammps_run(case, state=st, out=tmp_path)
    dump = tmp_path / "trajectory.dump"
    plain = analyze(dump, case=case, progress=False)
    lag = analyze(dump, case=case, tilt_lag=1, progress=False)
    assert "tilt_lag = 1" in plain.summary["shear"]["tilt_note"] and "tilt_note" not in lag.summary["shear"]
    steps, i, j = np.intersect1d(np.round(r.series["t"] / dt), np.round(lag.series["t"] / dt), return_indices=True)
    assert steps.size == 62 and steps[0] == 0
    n_lmp, te_lmp = r.series["n_contacts"][i], r.series["T_e"][i]
    np.testing.assert_array_equal(lag.series["n_contacts"][j], n_lmp)
    np.testing.assert_allclose(lag.series["T_e"][j], te_lmp, rtol=2e-9, atol=0)
    assert n_lmp.max() > 150
    # the dump's own tilt: contacts across the y boundary that LAMMPS did not have, or lacks ones it had
    missed = plain.series["n_contacts"][j] != n_lmp
    assert missed.sum() >= 3
    with np.errstate(invalid="ignore", divide="ignore"):
        assert np.nanmax(np.abs(plain.series["T_e"][j] / te_lmp - 1)) > 0.05
    for a in (plain, lag):
        np.testing.assert_allclose(a.series["T_k"][j], r.series["T_k"][i], rtol=1e-12)
    np.testing.assert_array_equal(lag.series["T_k"], plain.series["T_k"])
    assert lag.summary["shear"]["shear_rate"] == plain.summary["shear"]["shear_rate"] == g
