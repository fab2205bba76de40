"""LAMMPS backend: parameter mapping, deck round trip, head-on collision, series identities, MPI.

Tests that need LAMMPS skip with the reason when it is absent (``pip install -e '.[lammps]'``).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from _lammps_helpers import head_on_state, lattice_state, make_case, need_lammps
from sskt.dem.lammps import benchmark, contact_parameters, find_lammps, run_case, write_data, write_deck


# ----------------------------------------------------------------------------- no LAMMPS needed
def test_gran_hooke_coefficients_follow_the_conventions():
    case = make_case(material__e=0.7)
    mat = case.material_obj()
    p = contact_parameters(case)
    assert p.pair_style == "gran/hooke"
    assert p.kn == mat.k
    # LAMMPS' dashpot is m_eff γ_n v_n, so γ_n = η_n/m_eff = 2 β ω0 (conventions §1)
    assert p.gamma_n == pytest.approx(mat.eta_n / mat.m_eff, rel=1e-15)
    assert p.gamma_n == pytest.approx(2 * mat.beta * mat.omega0, rel=1e-14)
    # the damped oscillator with these coefficients lasts t_c: π / sqrt(kn/m_eff − γ_n²/4)
    assert math.pi / math.sqrt(p.kn / p.m_eff - p.gamma_n**2 / 4) == pytest.approx(mat.contact_time, rel=1e-13)


def test_friction_and_clipping_pick_the_matching_pair_style():
    p = contact_parameters(make_case(material__mu=0.5))
    assert p.pair_style == "gran/hooke/history"
    assert p.kt == pytest.approx(2 / 7 * p.kn) and p.gamma_t == pytest.approx(0.5 * p.gamma_n)
    assert p.pair_commands()[0].split()[-2:] == ["0.5", "1"]
    q = contact_parameters(make_case(contact__clip_attractive=True))
    assert q.pair_style == "granular" and "limit_damping" in q.pair_commands()[1]


def test_data_file_round_trips_positions_and_velocities_exactly(tmp_path):
    case = make_case(system__n_particles=64)
    st = lattice_state(case)
    st.x += np.random.default_rng(1).uniform(-1e-5, 1e-5, st.x.shape)
    write_data(tmp_path / "data.lammps", case, st)
    text = (tmp_path / "data.lammps").read_text().split("\n")
    a = text.index("Atoms # sphere")
    b = text.index("Velocities")
    atoms = np.loadtxt(text[a + 2 : b - 1])
    vel = np.loadtxt(text[b + 2 :])
    assert np.array_equal(atoms[:, 0], np.arange(1, 65))
    assert np.array_equal(atoms[:, 4:7], st.x) and np.array_equal(vel[:, 1:4], st.v)
    assert np.allclose(atoms[:, 3] * math.pi / 6 * atoms[:, 2] ** 3, st.mass, rtol=1e-15)


def test_deck_states_the_mapping(tmp_path):
    case = make_case(material__e=0.8)
    deck = write_deck(tmp_path, case, lattice_state(case)).read_text()
    p = contact_parameters(case)
    for needle in ("atom_style sphere", "fix integrate all nve/sphere", "comm_modify vel yes",
                   f"timestep {case.dt!r}", "gamma_n = eta_n/m_eff", f"{p.gamma_n!r}",
                   f"neighbor {0.1 * case.material.d!r} bin", f"run {case.n_steps}"):
        assert needle in deck, needle
    shear = make_case(flow__kind="shear", flow__shear_rate=10.0)
    deck = write_deck(tmp_path / "s", shear, lattice_state(shear)).read_text()
    assert "xy erate 10.0 remap v" in deck and "temp/deform" in deck
    assert "xy xz yz" in (tmp_path / "s" / "data.lammps").read_text()


def test_deck_dumps_the_trajectory_the_case_asks_for_and_refuses_xyz(tmp_path):
    from sskt import ParameterError

    assert "dump " not in write_deck(tmp_path / "none", make_case(), lattice_state(make_case())).read_text()
    case = make_case(output__trajectory_every=1e-3)
    deck = write_deck(tmp_path / "t", case, lattice_state(case)).read_text()
    assert (f"dump traj all custom {case.trajectory_every_steps} trajectory.dump id type radius mass x y z vx vy vz "
            "omegax omegay omegaz") in deck
    assert case.trajectory_every_steps == round(1e-3 / case.dt) and "dump_modify traj sort id time yes" in deck
    xyz = make_case(output__trajectory_every=1e-3, output__trajectory_format="xyz")
    with pytest.raises(ParameterError, match=r"\[output\] trajectory_format = 'xyz'.*built-in engine only"):
        write_deck(tmp_path / "x", xyz, lattice_state(xyz))
    assert not (tmp_path / "x" / "data.lammps").exists()  # refused before any file is written


def test_sheared_deck_says_its_dump_tilt_is_one_step_ahead_of_the_forces(tmp_path):
    """The deck of a sheared case with a trajectory states that the dump's tilt is fix deform's at the end
    of the step and that the step's forces used xy − γ̇ L_y Δt (docs/guide/lammps.md), with that shift."""
    case = make_case(flow__kind="shear", flow__shear_rate=10.0, output__trajectory_every=1e-3)
    st = lattice_state(case)
    deck = write_deck(tmp_path, case, st).read_text()
    assert f"used the tilt of the step before, xy - gdot L_y dt = xy - {float(10.0 * st.box[1] * case.dt)!r} m" in deck
    plain = make_case(output__trajectory_every=1e-3)
    assert "tilt of the step before" not in write_deck(tmp_path / "p", plain, lattice_state(plain)).read_text()


def test_benchmark_reports_why_when_unavailable(monkeypatch):
    from sskt.dem.lammps import bench, env

    monkeypatch.setattr(bench, "find_lammps", lambda: env.LammpsInfo(module_reason="none", executable_reason="none"))
    case = make_case()
    r = benchmark(case, lattice_state(case), 10)
    assert r["available"] is False and "no LAMMPS" in r["reason"] and r["pps"] is None


# ----------------------------------------------------------------------------- with LAMMPS
def _head_on(case, V=0.1, steps=None):
    """Contact time and restitution of one head-on collision on LAMMPS, from free-flight crossings."""
    from sskt.dem.lammps.env import load_module

    lammps = load_module()
    st = head_on_state(case, V)
    folder = write_deck(case.output.folder, case, st, measure=False, run=False).parent
    d, dt = case.material.d, case.dt
    steps = steps or int(3 * case.run.dt_per_contact + 0.05 * d / V / dt + 10)
    old = os.getcwd()
    os.chdir(folder)
    try:
        lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        lmp.file("in.lammps")
        lmp.command("run 0 post no")
        sep, vrel = [], []
        for _ in range(steps):
            lmp.command("run 1 pre no post no")
            ids = lmp.numpy.extract_atom("id")[:2]
            o = np.argsort(ids)
            x = lmp.numpy.extract_atom("x")[:2][o]
            v = lmp.numpy.extract_atom("v")[:2][o]
            sep.append(x[1, 0] - x[0, 0])
            vrel.append(v[1, 0] - v[0, 0])
        lmp.close()
    finally:
        os.chdir(old)
    sep, vrel = np.array(sep), np.array(vrel)
    t = (np.arange(steps) + 1) * dt
    touching = np.flatnonzero(sep < d)
    first, last = touching[0], touching[-1]
    assert last + 1 < steps, "collision not over"
    t_in = t[first - 1] + (sep[first - 1] - d) / -vrel[first - 1]  # free flight is exact
    t_out = t[last + 1] - (sep[last + 1] - d) / vrel[last + 1]
    return t_out - t_in, vrel[-1] / V


@pytest.mark.lammps
@pytest.mark.parametrize("e, n, tol", [(1.0, 50, 0.005), (0.9, 50, 0.005), (0.7, 50, 0.015), (0.7, 200, 0.005)])
def test_head_on_collision_gives_t_c_and_e(tmp_path, e, n, tol):
    """conventions §1: t_c = √(m_eff(π² + ln²e)/k), restitution e.

    LAMMPS' velocity Verlet evaluates the dashpot with the half-step velocity, an O(Δt) error in the
    restitution: measured +1.1 % at e = 0.7 with n = t_c/Δt = 50 (−0.1 % at n = 200), +0.03 % at e = 0.9.
    """
    need_lammps()
    case = make_case(material__e=e, system__n_particles=2, system__phi=0.01, run__dt_per_contact=n,
                     output__folder=str(tmp_path))
    t_c, e_meas = _head_on(case)
    assert t_c == pytest.approx(case.material_obj().contact_time, rel=tol)
    assert e_meas == pytest.approx(e, rel=tol)


@pytest.mark.lammps
def test_series_identities_and_contact_events(tmp_path):
    """Hand-checkable identities on a short e = 1 run (N = 500): p_kin = ρφT_k, T_e = 2E_el/(mN),
    T_g = T_k + T_e/3, energy conservation, and contacts = collision rate × mean contact duration."""
    need_lammps()
    case = make_case(material__e=1.0, run__duration=1.5e-2, run__sample_every_steps=25)
    st = lattice_state(case)
    r = run_case(case, st, out=tmp_path, track_contacts=True)
    s = r.series
    m, n = case.material_obj().mass, case.system.n_particles
    rho, phi = case.material.rho, case.system.phi
    assert s["T_k"][0] == pytest.approx(case.initial.T_k, rel=1e-12)
    assert np.allclose(s["p_kin"], rho * phi * s["T_k"], rtol=1e-10)
    assert np.allclose(s["T_e"], 2 * s["E_el"] / (m * n), rtol=1e-12)
    assert np.allclose(s["T_g"], s["T_k"] + s["T_e"] / 3, rtol=1e-12)
    E = s["E_kin"] + s["E_el"]
    assert np.max(np.abs(E / E[0] - 1)) < 2e-3  # velocity Verlet at Δt = t_c/50, e = 1
    assert s["n_contacts"][-1] > 0
    # the contacts present at any time: rate of starts × mean duration
    late = s["t"] > 0.5 * s["t"][-1]
    cpp = s["contacts_per_particle"][late].mean()
    rate = np.nanmean(s["collision_rate"][late])
    dur = np.nanmean(s["mean_contact_duration"][late])
    assert rate * dur == pytest.approx(cpp, rel=0.25)
    # at e = 1 an isolated binary contact lasts t_c (within the sampling grain of one step)
    assert dur == pytest.approx(case.material_obj().contact_time, rel=0.1)
    for f in ("series.csv", "summary.json", "case.toml", "in.lammps", "data.lammps", "log.lammps"):
        assert (tmp_path / f).exists()
    header = (tmp_path / "series.csv").read_text().split("\n")[0].split(",")
    assert header[:11] == ["t", "T_k", "T_e", "T_g", "E_kin", "E_el", "n_contacts", "contacts_per_particle",
                           "collision_rate", "binary_fraction", "mean_contact_duration"]


@pytest.mark.lammps
def test_two_ranks_give_the_one_rank_series(tmp_path):
    need_lammps(2)
    case = make_case(run__duration=1e-3, run__sample_every_steps=50)  # 622 steps: MPI crawls on busy cores
    st = lattice_state(case)
    one = run_case(case, st, out=tmp_path / "one", via="executable")
    two = run_case(case, st, out=tmp_path / "two", np=2)
    assert two.summary["np"] == 2
    for col in ("T_k", "E_el", "p"):
        assert np.allclose(one.series[col], two.series[col], rtol=1e-9, atol=1e-30), col
    assert np.array_equal(one.series["n_contacts"], two.series["n_contacts"])


@pytest.mark.lammps
def test_benchmark_times_the_run_loop():
    need_lammps()
    case = make_case(system__n_particles=1000)
    r = benchmark(case, lattice_state(case), 200)
    assert r["available"] and r["reason"] == ""
    assert r["n_particles"] == 1000 and r["n_steps"] == 200 and r["pps"] > 1e5 and r["wall_s"] > 0


def test_find_lammps_reports_a_reason_or_granular():
    info = find_lammps()
    assert info.available == (info.reason == "")
    if info.available:
        assert info.granular and info.version


@pytest.mark.lammps
def test_sheared_case_reaches_the_kinetic_theory_temperature(tmp_path):
    """φ = 0.5, e = 0.7, k* = 10⁴ under fix deform/remap v (Lees–Edwards): the steady T* from
    peculiar velocities is near the energy-balance value 2J∞ℓ/(15(1 − e²)) = 0.256 (conventions §7,
    ℓ = 1.01); measured 0.262 ± 0.003 (N = 512, strain 20). τ_xy resists the shear."""
    need_lammps()
    g, d = 10.0, 1e-3
    case = make_case(material__k=None, material__k_star=1e4, material__e=0.7, system__phi=0.5,
                     system__n_particles=512, flow__kind="shear", flow__shear_rate=g, run__duration=None,
                     run__strain=10.0, flow__steady_after_strain=4.0, initial__T_k=0.25 * (d * g) ** 2)
    st = lattice_state(case)
    st.v[:, 0] += g * (st.x[:, 1] - 0.5 * st.box[1])  # sskt's lab frame: u_x = γ̇ (y − L/2)
    r = run_case(case, st, out=tmp_path)
    s, sm = r.series, r.summary
    assert s["T_k"][0] == pytest.approx(case.initial.T_k, rel=1e-10)  # peculiar velocities from temp/deform
    T_star = sm["T_k_mean"] / (d * g) ** 2
    assert T_star == pytest.approx(0.256, rel=0.15)
    assert sm["tau_xy_mean"] > 0 and 0.2 < sm["tau_xy_mean"] / sm["p_mean"] < 0.7


@pytest.mark.lammps
def test_sheared_trajectory_from_lammps_analyses_to_its_own_series(tmp_path):
    """A LAMMPS run with [output] trajectory_every writes trajectory.dump (fix deform's tilt, lab velocities);
    sskt analyze of it, given the case, gives LAMMPS' own T_k (temp/deform) at the frames' times, frames a
    whole strain apart included. The case's checkpoint interval, the built-in engine's, is said to be unused."""
    need_lammps()
    from sskt.analyze import analyze
    from sskt.dem.lammps.run import run as lammps_run

    g, d = 10.0, 1e-3
    kw = dict(material__k=None, material__k_star=1e4, material__e=0.7, system__phi=0.4, system__n_particles=300,
              flow__kind="shear", flow__shear_rate=g, run__duration=None, run__strain=3.0,
              initial__T_k=0.25 * (d * g) ** 2)
    dt = make_case(**kw).dt
    every = round(0.5 / g / dt)  # samples every half strain, frames every 2 samples: (nearly) a whole strain
    case = make_case(**kw, run__sample_every_steps=every, output__trajectory_every=2 * every * dt,
                     output__checkpoint_every=1.0 / g)
    st = lattice_state(case)
    st.v[:, 0] += g * (st.x[:, 1] - 0.5 * st.box[1])
    r = lammps_run(case, state=st, out=tmp_path)
    assert any(line.startswith("note: [output] checkpoint_every is the built-in engine's") for line in r.log)
    ana = analyze(tmp_path / "trajectory.dump", case=case, progress=False)
    assert len(ana.series["t"]) == 4 and ana.summary["shear"]["shear_rate"] == g
    common, i, j = np.intersect1d(np.round(r.series["t"] / case.dt), np.round(ana.series["t"] / case.dt),
                                  return_indices=True)
    assert common.size == 4
    np.testing.assert_allclose(ana.series["T_k"][j], r.series["T_k"][i], rtol=2e-2)


@pytest.mark.lammps
def test_prepared_folder_runs_with_lmp_and_collects(tmp_path):
    """The cluster path: `sskt dem deck` folder, plain `mpirun -np 2 lmp -in in.lammps`, `sskt dem collect`."""
    need_lammps(2)
    from sskt.dem.lammps import collect, prepare
    from sskt.dem.lammps.run import _run_executable

    case = make_case(run__duration=1e-3, run__sample_every_steps=100)
    folder = prepare(case, tmp_path / "job", state=lattice_state(case), np=2)
    assert "srun lmp -in in.lammps" in (folder / "run.slurm").read_text()
    _run_executable(folder, 2)
    res = collect(folder)
    assert (folder / "series.csv").exists() and (folder / "summary.json").exists()
    assert res.series["T_k"][0] == pytest.approx(case.initial.T_k, rel=1e-12)
    assert "collision_rate" not in res.series.columns and res.summary["run"]["np"] == 2
    assert res.state is not None and res.state.x.shape == (case.system.n_particles, 3)


@pytest.mark.lammps
def test_a_run_and_its_collected_deck_name_the_same_lammps_version(tmp_path):
    """Both read LAMMPS' banner from its log: the summary's run.lammps_version and the provenance's backend
    version are the same string whether LAMMPS ran from sskt or from the deck by hand."""
    need_lammps()
    from sskt import dem
    from sskt.dem.lammps import collect, prepare
    from sskt.dem.lammps.run import _run_executable

    case = make_case(run__duration=5e-4, run__sample_every_steps=100)
    ran = dem.run(case, backend="lammps", progress=False, out=tmp_path / "ran")
    folder = prepare(case, tmp_path / "job", state=lattice_state(case))
    _run_executable(folder, 1)
    got = collect(folder)
    a, b = ran.summary["run"]["lammps_version"], got.summary["run"]["lammps_version"]
    assert isinstance(a, str) and a == b and any(ch.isalpha() for ch in a)
    assert ran.summary["provenance"]["backend"] == got.summary["provenance"]["backend"]


@pytest.mark.lammps
def test_cli_runs_a_case_on_lammps_with_two_ranks(tmp_path, capsys):
    """`sskt dem run CASE --backend lammps --np 2` writes the built-in engine's files."""
    need_lammps(2)
    import json

    from sskt.cli import main

    case = make_case(run__duration=1e-3, run__sample_every_steps=100, output__folder=str(tmp_path / "run"))
    (tmp_path / "case.toml").write_text(case.to_toml())
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps", "--np", "2", "--quiet"]) == 0
    out = tmp_path / "run"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["backend"] == "lammps" and summary["run"]["np"] == 2
    assert summary["events"]["collision_rate"] is None  # not measured, not faked
    header = (out / "series.csv").read_text().split("\n")[0].split(",")
    assert "collision_rate" not in header and header[:3] == ["t", "T_k", "T_e"]
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--np", "2"]) == 2  # --np needs --backend lammps
    capsys.readouterr()
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps", "--np", "2", "--track-contacts",
                 "--out", str(tmp_path / "tracked")]) == 2
    assert "--track-contacts (track_contacts) needs a one-rank run (--np 1)" in capsys.readouterr().err


@pytest.mark.lammps
@pytest.mark.parametrize("pieces", ["progress", "track_contacts"])
def test_a_sheared_lammps_run_in_pieces_is_the_run_in_one_piece(tmp_path, pieces):
    """With a progress bar the Python-module run goes in pieces (about 100), and with contact tracking one
    step at a time, each ``run ... pre no``: fix deform must tilt the box on across them as in one ``run``,
    so the series is the one-piece run's (the same LAMMPS arithmetic; a tilt restarted at each piece
    heats the flow and breaks the image offset)."""
    need_lammps()
    from sskt.dem.lammps.run import run as lammps_run

    g, d = 10.0, 1e-3
    case = make_case(material__k=None, material__k_star=1e4, material__e=0.7, system__phi=0.4, system__n_particles=200,
                     flow__kind="shear", flow__shear_rate=g, run__duration=None, run__strain=1.0,
                     initial__T_k=0.25 * (d * g) ** 2)
    st = lattice_state(case)
    st.v[:, 0] += g * (st.x[:, 1] - 0.5 * st.box[1])
    one = lammps_run(case, state=st, out=tmp_path / "one", via="module")
    kw = {"progress": True} if pieces == "progress" else {"track_contacts": True}
    many = lammps_run(case, state=st, out=tmp_path / "many", via="module", **kw)
    for q in ("T_k", "p", "tau_xy"):
        np.testing.assert_allclose(many.series[q], one.series[q], rtol=1e-9, err_msg=q)


# ----------------------------------------------------------------------------- refusals and run bookkeeping
def _sheared_case(tmp_path, **over):
    d = {"material__k": 1.0, "material__e": 0.9, "system__n_particles": 300, "system__phi": 0.3,
         "system__seed": 5, "initial__T_k": 1e-4, "flow__kind": "shear", "flow__shear_rate": 10.0,
         "run__duration": None, "run__strain": 0.5, "run__sample_every": 0.01,
         "output__folder": str(tmp_path / "case_folder")}
    d.update(over)
    return make_case(**d)


def test_unequal_spheres_get_the_per_pair_damping_and_a_group_per_size(tmp_path):
    """Spheres other than the case's: pair_style granular with damping coeff_restitution (every pair the
    material's e, as the built-in engine's pair_damping_scale), one atom type per radius, and the
    contact sums of every group of one or two sizes."""
    case = make_case(system__n_particles=8, system__phi=0.01, material__mu=0.3)
    st = lattice_state(case)
    st.radius = st.radius.copy()
    st.radius[1::2] *= 2.0
    st.mass = st.mass * (2 * st.radius / case.material.d) ** 3
    deck = write_deck(tmp_path / "deck", case, st).read_text()
    mat = case.material_obj()
    assert (f"pair_coeff * * hooke {mat.k!r} {mat.e!r} tangential linear_history {2 / 7 * mat.k!r} 0.5 0.3 "
            "damping coeff_restitution\n") in deck
    for group in ("size1 type 1", "size2 type 2", "size1_2 type 1 2"):
        assert f"group {group}\n" in deck
    assert "c_rsum_size1_2 c_rmean_size1_2 file" in deck and "compute spin all reduce sum v_Iwx v_Iwy v_Iwz" in deck
    data = (tmp_path / "deck" / "data.lammps").read_text()
    assert "\n2 atom types\n" in data
    block = data.split("Atoms # sphere\n\n")[1].split("\n\n")[0]
    atoms = np.array([[float(x) for x in line.split()] for line in block.splitlines()])
    assert np.array_equal(atoms[:, 1], np.where(atoms[:, 2] > 1.5 * case.material.d, 2, 1))


def test_a_state_of_too_many_radii_or_a_massless_sphere_is_refused_before_any_file(tmp_path):
    from sskt._validate import ParameterError
    from sskt.dem.lammps.deck import MAX_RADII

    case = make_case(system__n_particles=8, system__phi=0.01)
    st = lattice_state(case)
    st.radius = st.radius * (1 + 0.05 * np.arange(8))
    with pytest.raises(ParameterError, match=f"8 distinct radii .* at most {MAX_RADII} distinct radii"):
        write_deck(tmp_path / "deck", case, st)
    st = lattice_state(case)
    st.mass = st.mass.copy()
    st.mass[3] = 0.0
    with pytest.raises(ParameterError, match="particle 3 has mass 0 kg"):
        write_deck(tmp_path / "deck", case, st)
    assert not (tmp_path / "deck").exists()


def _two_unequal(case, V, b):
    """Spheres of diameters d and 2d (equal density) approaching along x at relative speed V, impact
    parameter b (r_1 + r_2), their surfaces 0.1 d apart along x."""
    from sskt.dem.engine.state import State

    d, L = case.material.d, case.box_length
    r = np.array([d / 2, d])
    mass = case.material_obj().mass * (2 * r / d) ** 3
    s = r.sum()
    dy = b * s
    dx = math.sqrt(s * s - dy * dy) + 0.1 * d
    x = np.array([[L / 2 - dx / 2, L / 2 - dy / 2, L / 2], [L / 2 + dx / 2, L / 2 + dy / 2, L / 2]])
    v = np.array([[V / 2, 0.0, 0.0], [-V / 2, 0.0, 0.0]])
    return State(x=x, v=v, radius=r, mass=mass, box=np.full(3, L))


@pytest.mark.lammps
@pytest.mark.parametrize("mu, b", [(0.0, 0.0), (0.5, 0.3), (0.1, 0.5)])
def test_collision_of_unequal_spheres_same_on_both_engines(mu, b):
    """Diameters d and 2d (masses m and 8m, reduced mass 8m/9), e = 0.8: the restitution along the line of
    centres is e (head-on) and the contact lasts the pair's t_c = √(m_ij (π² + ln²e)/k) (4/3 of the material pair's)
    on both engines; final velocities within 1 % of V and spins within 3 % of V/d of each other; the
    series' contacts, E_el and T_e (Σξ² from each pair's radii) within 2 % of the peak.
    Measured: head-on, e_meas 0.7979 (built-in) and 0.7972 (LAMMPS), 67 steps in contact on both; oblique
    (μ = 0.5, b = 0.3; μ = 0.1, b = 0.5): velocities within 6e-4 V, spins within 2e-3 V/d; E_el within 0.6 %
    of its peak (the identical-sphere collision differs as much: LAMMPS' half-step dashpot velocity)."""
    need_lammps()
    from sskt.dem.run import runner as dem
    from sskt.dem.lammps import run as lammps_run

    V, d = 0.1, 1e-3
    t_c = make_case().material_obj().contact_time
    case = make_case(material__e=0.8, material__mu=mu, system__n_particles=2, system__phi=0.01,
                     run__duration=6 * t_c + 0.3 * d / V, run__sample_every_steps=1)
    state = _two_unequal(case, V, b)
    rb = dem.run(case, state=state, progress=False)
    rl = lammps_run(case, state=state)
    fb, fl = rb.state.sorted_by_id(), rl.state.sorted_by_id()
    assert np.abs(fb.v[0, 0] - V / 2) > 0.1 * V  # they did collide
    assert np.max(np.abs(fb.v - fl.v)) <= 0.01 * V
    if mu > 0:
        assert np.max(np.abs(fb.omega - fl.omega)) <= 0.03 * V / d
    m_ij = state.mass[0] * state.mass[1] / state.mass.sum()
    mat = case.material_obj()
    t_pair = math.sqrt(m_ij * (math.pi**2 + math.log(mat.e) ** 2) / mat.k)
    n_unit = np.diff(state.x, axis=0)[0] / np.linalg.norm(np.diff(state.x, axis=0)[0])
    for r in (rb, rl):
        f = r.state.sorted_by_id()
        steps = int(np.sum(np.asarray(r.series["n_contacts"]) > 0))
        assert steps * case.dt == pytest.approx(t_pair, abs=1.01 * case.dt)
        if b == 0:
            assert (f.v[1] - f.v[0]) @ n_unit / V == pytest.approx(mat.e, rel=0.015)
    for q in ("n_contacts", "E_el", "T_e"):
        sb, sl = np.asarray(rb.series[q], float), np.asarray(rl.series[q], float)
        assert len(sb) == len(sl)
        assert np.max(np.abs(sb - sl)) <= 0.02 * np.max(sb), q
        assert np.max(sb) > 0


@pytest.mark.lammps
@pytest.mark.parametrize("clip", [False, True])
def test_a_collision_of_two_spheres_larger_than_the_case_s_same_on_both_engines(clip):
    """Two spheres of diameter 2d (mass 8m each, the case's are d and m) head-on, e = 0.5: one size, so
    one group, on the per-pair deck: contact for the pair's t_c (√8 times the material pair's, 141 steps)
    and restitution within 1.5 % of each other on both engines; its E_el peak within 2 %. Measured
    unclipped: restitution 0.5019 (built-in) and 0.4995 (LAMMPS), 141 steps on both, E_el peaks 0.6 % apart;
    clipped (limit_damping): 0.5502 and 0.5496, 141 and 140 steps."""
    need_lammps()
    from sskt.dem.engine.state import State
    from sskt.dem.run import runner as dem
    from sskt.dem.lammps import run as lammps_run

    V, d = 0.1, 1e-3
    t_c = make_case(material__e=0.5).material_obj().contact_time
    case = make_case(material__e=0.5, system__n_particles=2, system__phi=0.01, contact__clip_attractive=clip,
                     run__duration=4 * t_c + 0.3 * d / V, run__sample_every_steps=1)
    L = case.box_length
    x = np.array([[L / 2 - 1.05 * d, L / 2, L / 2], [L / 2 + 1.05 * d, L / 2, L / 2]])
    state = State(x=x, v=np.array([[V / 2, 0, 0], [-V / 2, 0, 0]]), radius=np.full(2, d),
                  mass=np.full(2, 8 * case.material_obj().mass), box=np.full(3, L))
    out = []
    for res in (dem.run(case, state=state, progress=False), lammps_run(case, state=state)):
        f = res.state.sorted_by_id()
        out.append(((f.v[1, 0] - f.v[0, 0]) / V, int(np.sum(np.asarray(res.series["n_contacts"]) > 0)),
                    float(np.max(res.series["E_el"]))))
    (e_b, n_b, el_b), (e_l, n_l, el_l) = out
    assert e_b == pytest.approx(e_l, rel=0.015) and abs(n_b - n_l) <= 1 and el_l == pytest.approx(el_b, rel=0.02)
    if not clip:  # the pair of reduced mass 4m: √8 times the material pair's t_c
        assert n_l * case.dt == pytest.approx(math.sqrt(8) * case.material_obj().contact_time, abs=1.01 * case.dt)
        assert e_l == pytest.approx(0.5, rel=0.015)


def _bidisperse_gas(seed, n=400, phi=0.2, T0=1e-2):
    """Equal numbers of spheres of diameters d and 2d (one density) placed at random without overlap at
    solid fraction φ, Maxwellian velocities at T_k = T0 (equipartition: ⟨m v²⟩ the same for both)."""
    from sskt.dem.engine.state import State

    d = 1e-3
    r = np.where(np.arange(n) % 2 == 0, d / 2, d)
    L = (np.sum(4 / 3 * np.pi * r**3) / phi) ** (1 / 3)
    rng = np.random.default_rng(seed)
    x = np.zeros((n, 3))
    for i in range(n):
        while True:
            p = rng.uniform(0, L, 3)
            dx = x[:i] - p
            dx -= L * np.rint(dx / L)
            if np.all(np.sum(dx**2, axis=1) > (r[:i] + r[i]) ** 2):
                break
        x[i] = p
    mass = 2500.0 * np.pi / 6 * (2 * r) ** 3
    v = rng.standard_normal((n, 3)) / np.sqrt(mass / mass.mean())[:, None]
    v -= (mass[:, None] * v).sum(axis=0) / mass.sum()
    v *= math.sqrt(T0 / (np.sum(mass[:, None] * v**2) / (3 * mass.sum())))
    return State(x=x, v=v, radius=r, mass=mass, box=np.full(3, L))


@pytest.mark.lammps
def test_a_bidisperse_frictional_gas_cools_the_same_on_both_engines():
    """N = 400 (diameters d and 2d), φ = 0.2, e = 0.9, μ = 0.3, cooling from T_k = 0.01 m²/s² for 0.05 s
    (T_k falls to about a fifth) from one state: the block means (5 blocks) of T_k, T_e, p and T_r agree within
    4 √2 σ, σ the relative spread of the built-in engine's block means over 3 replicas from other states
    (the crosscheck's rule, tests/test_lammps_crosscheck.py)."""
    need_lammps()
    from sskt.dem.run import runner as dem
    from sskt.dem.lammps import run as lammps_run

    case = make_case(material__e=0.9, material__mu=0.3, system__n_particles=400, system__phi=0.2,
                     run__duration=0.05, run__sample_every_steps=20)
    quantities = ("T_k", "T_e", "p", "T_r")

    def blocks(series):
        return {q: np.array([np.mean(b) for b in np.array_split(np.asarray(series[q], float)[1:], 5)])
                for q in quantities}

    state = _bidisperse_gas(1)
    rb = blocks(dem.run(case, state=state, progress=False).series)
    rl = blocks(lammps_run(case, state=state).series)
    reps = [blocks(dem.run(case, state=_bidisperse_gas(s), progress=False).series) for s in (2, 3, 4)]
    for q in quantities:
        spread = np.array([r[q] for r in reps])
        sigma = math.sqrt(np.mean((spread.std(axis=0, ddof=1) / spread.mean(axis=0)) ** 2))
        rel = np.abs(rb[q] - rl[q]) / np.abs(rb[q])
        assert np.all(rel <= 4 * math.sqrt(2) * sigma), f"{q}: {rel} vs sigma {sigma:.3g}"
        assert np.all(rb[q] > 0)


@pytest.mark.lammps
def test_a_prepared_folder_of_unequal_spheres_collects_the_series_of_the_module_run(tmp_path):
    """`sskt dem deck` + `mpirun -np 2 lmp` + `collect` of a bidisperse frictional state: collect takes the
    radii and Σ I from the folder's data file and gives the module run's contacts, E_el, T_e and T_r."""
    need_lammps(2)
    from sskt.dem.lammps import collect, prepare
    from sskt.dem.lammps import run as lammps_run
    from sskt.dem.lammps.run import _run_executable

    case = make_case(material__e=0.9, material__mu=0.3, system__n_particles=400, system__phi=0.2,
                     run__duration=4e-3, run__sample_every_steps=50)
    state = _bidisperse_gas(7)
    folder = prepare(case, tmp_path / "job", state=state, np=2)
    _run_executable(folder, 2)
    cut = collect(folder).series
    mod = lammps_run(case, state=state).series
    assert np.asarray(mod["n_contacts"])[1:].max() > 0 and np.asarray(mod["T_r"])[-1] > 0
    for q in ("n_contacts", "E_el", "T_e", "T_k", "T_r"):
        np.testing.assert_allclose(np.asarray(cut[q], float), np.asarray(mod[q], float), rtol=1e-6,
                                   atol=1e-9 * np.max(np.abs(np.asarray(mod[q], float))), err_msg=q)


def test_a_sheared_state_at_t_gets_the_box_tilt_of_its_image_offset(tmp_path):
    from sskt.dem.engine.lees_edwards import image_offset

    case = make_case(system__n_particles=8, system__phi=0.01, flow__kind="shear", flow__shear_rate=10.0)
    st = lattice_state(case)
    L = st.box[0]
    for t, want in ((0.0, 0.0), (0.2 * L / (10.0 * L), 0.2 * L), (0.7 * L / (10.0 * L), -0.3 * L)):
        st.t = t
        write_data(tmp_path / "d.lammps", case, st)
        line = next(x for x in (tmp_path / "d.lammps").read_text().split("\n") if x.endswith("xy xz yz"))
        xy = float(line.split()[0])
        assert xy == pytest.approx(want, abs=1e-12 * L)
        assert (xy - image_offset(10.0, st.box, t)) / L == pytest.approx(round((xy - image_offset(10.0, st.box, t)) / L))
        assert -0.5 * L <= xy <= 0.5 * L


def test_overlap_check_of_a_sheared_state_uses_the_sliding_images():
    from sskt._validate import ParameterError
    from sskt.dem.engine.guard import check_overlaps, coincident_pairs

    case = make_case(system__n_particles=8, system__phi=0.01)
    st = lattice_state(case)
    L, d = st.box[0], case.material.d
    st.x = np.array([[0.2 * L, 0.1 * d, 0.5 * L], [0.5 * L, L - 0.1 * d, 0.5 * L], [0.8 * L, 0.5 * L, 0.5 * L]])
    st.v, st.radius, st.mass = np.zeros((3, 3)), st.radius[:3], st.mass[:3]
    st.ids = np.arange(3)
    # particle 1's image one box down sits at x − δ: on top of particle 0 for δ = 0.3 L, not for δ = 0
    st.t = 0.3 * L / (10.0 * L)
    assert coincident_pairs(st).size == 0
    assert coincident_pairs(st, offset=0.3 * L).tolist() == [[0, 1]]
    with pytest.raises(ParameterError, match="particles 0 and 1 are 0.0002 m apart"):
        check_overlaps(st, shear_rate=10.0)
    st.x[1, 0] = 0.2 * L  # on top of 0 across the plain periodic boundary: apart under the sliding one
    check_overlaps(st, shear_rate=10.0)
    with pytest.raises(ParameterError):
        check_overlaps(st)


def test_collect_refuses_an_unfinished_run(tmp_path):
    from sskt._validate import RunError
    from sskt.cli import main
    from sskt.dem.lammps import collect, prepare

    case = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e-3, run__sample_every_steps=10)
    folder = prepare(case, tmp_path / "job", state=lattice_state(case))
    rows = "\n".join(" ".join([str(s)] + ["1.0"] * 16) for s in (0, 10, 20))
    (folder / "lammps_series.txt").write_text("# fix series\n" + rows + "\n")
    (folder / "log.lammps").write_text("LAMMPS (22 Jul 2025 - Update 4)\nStep Time\n0 0\n")
    with pytest.raises(RunError, match="not finished.*Loop time.*final.data.*step 20, not"):
        collect(folder)
    assert main(["dem", "collect", str(folder)]) == 1
    assert not (folder / "summary.json").exists()


def test_collect_refuses_a_data_file_that_is_not_lammps_spheres(tmp_path, capsys):
    from sskt.cli import main
    from sskt.dem.lammps import prepare

    case = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e-3, run__sample_every_steps=10)
    folder = prepare(case, tmp_path / "job", state=lattice_state(case))
    rows = "\n".join(" ".join([str(s)] + ["1.0"] * 16) for s in [*range(0, case.n_steps, 10), case.n_steps])
    (folder / "lammps_series.txt").write_text("# fix series\n" + rows + "\n")
    (folder / "log.lammps").write_text("LAMMPS (22 Jul 2025 - Update 4)\n"
                                       f"Loop time of 0.01 on 1 procs for {case.n_steps} steps with 8 atoms\n")
    (folder / "final.data").write_text("")
    (folder / "data.lammps").write_text("not a data file\n")
    assert main(["dem", "collect", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "no Atoms section: not a LAMMPS data file" in err and len(err.splitlines()) == 1
    assert not (folder / "summary.json").exists()


def test_a_missing_lammps_or_too_many_ranks_is_refused_before_the_folder(tmp_path, monkeypatch):
    import importlib

    lrun = importlib.import_module("sskt.dem.lammps.run")  # the module (the package's `run` is its function)
    from sskt._validate import ParameterError
    from sskt.cli import main
    from sskt.dem.lammps import env

    case = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e-3, output__folder=str(tmp_path / "o"))
    (tmp_path / "case.toml").write_text(case.to_toml())
    cpus = len(os.sched_getaffinity(0))
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps", "--np", str(cpus + 1)]) == 2
    with pytest.raises(ParameterError, match=f"--np = {cpus + 1} needs {cpus + 1} CPUs but {cpus} are available"):
        lrun.check_available(cpus + 1)
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps", "--threads", "2"]) == 2
    missing = env.LammpsInfo(module_reason="the 'lammps' Python module is not installed",
                             executable_reason="no lmp executable found")
    monkeypatch.setattr(lrun, "find_lammps", lambda: missing)
    with pytest.raises(ParameterError, match="LAMMPS backend is not available.*not installed"):
        lrun.run_case(case, out=tmp_path / "o")
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps"]) == 2
    assert not (tmp_path / "o").exists()


def test_a_lammps_error_is_a_run_error_with_the_log(tmp_path):
    from sskt._validate import RunError
    from sskt.dem.lammps.run import _lammps_commands

    (tmp_path / "log.lammps").write_text("LAMMPS (22 Jul 2025)\nERROR: Unknown command: bogus (src/input.cpp:314)\n")

    def fails(text):
        raise Exception("ERROR: Unknown command: bogus")

    with pytest.raises(RunError, match="LAMMPS failed.*bogus(.|\n)*Unknown command"):
        _lammps_commands(fails, "bogus", tmp_path)


def test_xyz_trajectory_refusal_leaves_no_folder(tmp_path):
    from sskt.cli import main

    case = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e-3, output__trajectory_every=1e-4,
                     output__trajectory_format="xyz", output__folder=str(tmp_path / "o"))
    (tmp_path / "case.toml").write_text(case.to_toml())
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps"]) == 2
    assert main(["dem", "deck", str(tmp_path / "case.toml"), "--out", str(tmp_path / "d")]) == 2
    assert not (tmp_path / "o").exists() and not (tmp_path / "d").exists()


@pytest.mark.lammps
def test_sheared_lammps_run_averages_over_the_built_in_window_and_samples_the_last_step(tmp_path):
    """[flow] steady_after_strain starts the window as in the built-in engine; n_steps not a multiple of
    the sampling interval still ends the series at n_steps, with the built-in engine's rows."""
    need_lammps()
    import sskt.dem as dem

    case = _sheared_case(tmp_path, flow__steady_after_strain=0.2, run__strain=0.5, run__sample_every_steps=None,
                         run__sample_every=0.0037)
    assert case.n_steps % case.sample_every_steps
    lam = dem.run(case, backend="lammps", progress=False, out=tmp_path / "lam")
    ref = dem.run(case, progress=False)
    assert lam.summary["window"] == ref.summary["window"]
    assert lam.summary["window"]["t_from"] == pytest.approx(0.2 / 10.0)
    assert len(lam.series) == len(ref.series) and lam.series["t"][-1] == pytest.approx(ref.series["t"][-1], rel=1e-12)
    assert lam.series["T_k"][-1] == pytest.approx(lam.state and np.mean(
        np.sum((lam.state.v - np.column_stack([10.0 * (lam.state.x[:, 1] - lam.state.box[1] / 2), 0 * lam.state.x[:, :2]]))
               ** 2, axis=1)) / 3, rel=1e-9)


@pytest.mark.lammps
def test_collected_sheared_run_has_the_window_last_sample_and_provenance(tmp_path):
    need_lammps()
    from sskt.dem.lammps import collect, prepare
    from sskt.dem.lammps.run import _run_executable

    case = _sheared_case(tmp_path, flow__steady_after_strain=0.2, run__strain=0.3, run__sample_every_steps=None,
                         run__sample_every=0.0037)
    folder = prepare(case, tmp_path / "job", state=lattice_state(case))
    _run_executable(folder, 1)
    res = collect(folder)
    assert res.summary["window"]["t_from"] == pytest.approx(0.02)
    assert res.series["t"][-1] == pytest.approx(case.n_steps * case.dt, rel=1e-12)
    assert len(res.series) == case.n_steps // case.sample_every_steps + 2
    run = res.summary["run"]
    assert run["np"] == 1 and run["lammps_version"] and "None" not in res.log[0]


@pytest.mark.lammps
def test_a_sheared_built_in_state_continues_on_lammps_where_it_was(tmp_path):
    """A built-in run sheared to strain 1.3 (image offset ≠ 0), then LAMMPS from its final state: the
    first LAMMPS sample is the built-in engine's at that state."""
    need_lammps()
    import sskt.dem as dem

    first = dem.run(_sheared_case(tmp_path, run__strain=1.3), progress=False)
    st = first.state
    assert 0.05 * st.box[0] < (10.0 * st.box[1] * st.t) % st.box[0] < 0.95 * st.box[0]
    later = _sheared_case(tmp_path, run__strain=0.05)
    lam = dem.run(later, state=st, backend="lammps", progress=False)
    ref = dem.run(later, state=st, progress=False)
    assert lam.series["n_contacts"][0] == ref.series["n_contacts"][0] > 0
    for c in ("E_el", "p", "p_col", "tau_xy", "T_k"):
        assert lam.series[c][0] == pytest.approx(ref.series[c][0], rel=1e-9), c
    # both run the case's steps from the state's step, and average over the same window
    assert ref.state.step == lam.state.step == st.step + later.n_steps
    assert np.array_equal(lam.series["t"], ref.series["t"])
    assert lam.summary["window"] == ref.summary["window"]
    assert lam.summary["window"]["t_from"] == pytest.approx(st.t + later.window_after)
    for key in ("strain", "steady_after_strain"):
        assert lam.summary["shear"][key] == pytest.approx(ref.summary["shear"][key]), key
    assert lam.summary["run"]["start_step"] == ref.summary["run"]["start_step"] == st.step


@pytest.mark.lammps
def test_a_prepared_folder_from_a_later_state_is_collected_at_that_state_s_time(tmp_path):
    """`prepare` from a state at t_0 > 0, run, `collect`: the series starts at t_0 and the window at
    t_0 + average_after, as the built-in engine's run from that state."""
    need_lammps()
    import sskt.dem as dem
    from sskt.dem.lammps import collect, prepare
    from sskt.dem.lammps.run import _run_executable

    case = make_case(system__n_particles=64, system__phi=0.05, run__duration=2e-3, run__average_after=1e-3)
    st = dem.run(case, progress=False).state
    folder = prepare(case, tmp_path / "job", state=st)
    _run_executable(folder, 1)
    res = collect(folder)
    ref = dem.run(case, state=st, progress=False)
    assert res.series["t"][0] == st.t > 0
    assert np.allclose(res.series["t"], ref.series["t"], rtol=1e-12, atol=0)
    assert res.summary["window"] == ref.summary["window"]
    assert res.state.step == ref.state.step == st.step + case.n_steps


@pytest.mark.lammps
def test_python_run_on_lammps_without_out_writes_no_files(tmp_path, monkeypatch):
    need_lammps()
    import sskt.dem as dem

    monkeypatch.chdir(tmp_path)
    case = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e-3, output__folder=str(tmp_path / "o"))
    res = dem.run(case, backend="lammps", progress=False)
    assert len(res.series) > 1 and not (tmp_path / "o").exists() and list(tmp_path.iterdir()) == []


@pytest.mark.lammps
def test_resuming_a_lammps_folder_says_lammps_runs_cannot_be_resumed(tmp_path):
    need_lammps()
    from sskt.cli import main

    case = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e-3, output__folder=str(tmp_path / "o"))
    (tmp_path / "case.toml").write_text(case.to_toml())
    assert main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps", "--quiet"]) == 0
    from sskt._validate import ParameterError
    from sskt.dem.run.runner import run

    with pytest.raises(ParameterError, match="LAMMPS runs cannot be resumed"):
        run(None, resume=tmp_path / "o")
    assert main(["dem", "run", "--resume", str(tmp_path / "o")]) == 2


@pytest.mark.lammps
def test_sheared_frictional_lammps_run_has_the_shear_columns_that_follow_from_its_measurements(tmp_path):
    """Continuing a built-in sheared frictional state (spins ≠ 0): LAMMPS' first row has the built-in
    engine's strain, T*, coordination, E_rot, T_r and ω_z; p*, τ*, τ/p follow from p, τ; and the
    summary has the shear block."""
    need_lammps()
    import sskt.dem as dem
    from sskt.dem.run.columns import SHEAR_COLUMNS

    first = dem.run(_sheared_case(tmp_path, material__mu=0.5, run__strain=0.4), progress=False)
    later = _sheared_case(tmp_path, material__mu=0.5, run__strain=0.05)
    with pytest.warns(UserWarning, match="tangential spring"):
        lam = dem.run(later, state=first.state, backend="lammps", progress=False)
    ref = dem.run(later, state=first.state, progress=False)
    assert ref.series["E_rot"][0] > 0
    for c in ("strain", "T_star", "coordination", "E_rot", "T_r", "omega_z"):
        assert lam.series[c][0] == pytest.approx(ref.series[c][0], rel=1e-9, abs=1e-300), c
    s, scale = lam.series, 2500.0 * 1e-6 * 100.0
    assert np.allclose(s["p_star"], s["p"] / scale, rtol=1e-12) and np.allclose(s["tau_star"], s["tau_xy"] / scale, rtol=1e-12)
    assert np.allclose(s["tau_over_p"], s["tau_xy"] / s["p"], rtol=1e-12)
    missing = [c for c in SHEAR_COLUMNS if c not in lam.series.columns]
    assert missing == ["P_xy_antisym", "sliding_fraction", "E_el_t", "tDEM_over_tc", "dissipation_normal",
                       "dissipation_tangential", "dissipation_sliding"]
    sh = lam.summary["shear"]
    assert sh["steady_after_strain"] == ref.summary["shear"]["steady_after_strain"] and sh["mu"] == 0.5
    assert sh["k_star"] == pytest.approx(ref.summary["shear"]["k_star"])


@pytest.mark.lammps
def test_sheared_lammps_dump_has_the_built_in_engines_lab_frame(tmp_path):
    """The dump's velocities are sskt's lab frame u_x = γ̇ (y − L_y/2) (zero mean momentum), as the
    built-in engine's dump and final state; the last frame's are the final state's."""
    need_lammps()
    import sskt.dem as dem
    from sskt.analyze import read_frames

    case = _sheared_case(tmp_path, run__strain=0.2, output__trajectory_every=0.01)
    res = dem.run(case, backend="lammps", progress=False, out=tmp_path / "lam")
    frames = list(read_frames(tmp_path / "lam" / "trajectory.dump"))
    last = frames[-1]
    v = np.column_stack([last.columns["vx"], last.columns["vy"], last.columns["vz"]])
    scale = case.flow.shear_rate * res.state.box[1]
    assert abs(v[:, 0].mean()) < 0.02 * scale
    order = np.argsort(res.state.ids)
    np.testing.assert_allclose(v, res.state.v[order], rtol=0, atol=1e-12 * scale)


@pytest.mark.lammps
def test_sheared_lammps_forces_across_the_seam_use_the_tilt_of_the_step_before(tmp_path):
    """Two spheres in contact across the y boundary of a sheared box, sampled and dumped every step: from
    step 1 on, the series' overlap (T_e, from compute pair/local dist) is that of the dumped positions with
    the image offset xy − γ̇ L_y Δt, not with the dumped tilt xy: LAMMPS' ghost atoms carry the tilt fix
    deform set at the end of the step before (docs/guide/lammps.md). Step 0 (the setup) uses the data
    file's tilt. The shift γ̇ L_y Δt = 0.026 d here changes the overlap by about 10 %."""
    need_lammps()
    from sskt.analyze import read_frames
    from sskt.dem.lammps.run import run as lammps_run

    from _lammps_helpers import SimpleState

    g, d, n = 50.0, 1e-3, 10
    kw = dict(material__k=1.0, material__e=0.9, system__n_particles=2, system__phi=1e-3, flow__kind="shear",
              flow__shear_rate=g, run__sample_every_steps=1)
    dt = make_case(**kw).dt
    case = make_case(**kw, run__duration=n * dt, output__trajectory_every=dt)
    L, mat = case.box_length, case.material_obj()
    x = np.array([[0.5 * L, 0.3 * d, 0.5 * L], [0.5 * L + 0.424 * d, L - 0.55 * d, 0.5 * L]])  # 1's image below
    v = np.zeros((2, 3))
    v[:, 0] = g * (x[:, 1] - 0.5 * L)
    st = SimpleState(x=x, v=v, radius=np.full(2, d / 2), mass=np.full(2, mat.mass), box=np.full(3, L))
    r = lammps_run(case, state=st, out=tmp_path)

    def T_e(frame, offset):
        a, b = (np.array([frame.columns[c][i] for c in ("x", "y", "z")]) for i in (0, 1))
        sep = a - (b - np.array([offset, L, 0.0]))
        sep[0] -= L * np.rint(sep[0] / L)
        xi = max(d - np.linalg.norm(sep), 0.0)
        return mat.k * xi**2 / (2 * mat.mass)

    frames = list(read_frames(tmp_path / "trajectory.dump"))
    steps = np.round(r.series["t"] / dt).astype(int)
    assert len(frames) == n + 1 and steps.tolist() == [f.step for f in frames]
    shift = g * L * dt
    for f, te in zip(frames, r.series["T_e"]):
        assert te > 0  # in contact throughout
        xy = f.tilt[0]
        if f.step == 0:
            assert T_e(f, xy) == pytest.approx(te, rel=1e-9)
        else:
            assert T_e(f, xy - shift) == pytest.approx(te, rel=1e-9)
            assert abs(T_e(f, xy) / te - 1) > 0.05

def test_a_case_longer_than_one_lammps_run_command_is_refused_before_any_file(tmp_path, capsys):
    from sskt._validate import ParameterError
    from sskt.cli import main
    from sskt.dem.lammps.deck import MAX_RUN_STEPS

    case = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e4, output__folder=str(tmp_path / "o"))
    assert case.n_steps > MAX_RUN_STEPS == 2**31 - 1  # LAMMPS' run N is a 32-bit integer
    f = tmp_path / "c.toml"
    f.write_text(case.to_toml())
    assert main(["dem", "deck", str(f), "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err
    assert "more than the 2,147,483,647 steps LAMMPS runs in one run command" in err and len(err.splitlines()) == 1
    with pytest.raises(ParameterError, match="one run command"):
        write_deck(tmp_path / "w", case, lattice_state(case))
    assert main(["dem", "run", str(f), "--backend", "lammps", "--yes"]) == 2
    assert not any((tmp_path / name).exists() for name in ("d", "w", "o"))
    short = make_case(system__n_particles=8, system__phi=0.01, run__duration=1e-3)
    write_deck(tmp_path / "ok", short, lattice_state(short))  # a case within the limit is written


@pytest.mark.parametrize("walltime, ok", [("24:00:00", True), ("90", True), ("30:00", True), ("2-00:00:00", True),
                                          ("1-12", True), ("1:2:3:4", False), ("abc", False), ("", False),
                                          ("-1:00:00", False), ("0:00:00", False)])
def test_the_slurm_time_limit_is_checked_before_anything_is_written(tmp_path, capsys, walltime, ok):
    from sskt.cli import main

    case = make_case()
    f = tmp_path / "c.toml"
    f.write_text(case.to_toml())
    rc = main(["dem", "deck", str(f), "--out", str(tmp_path / "d"), "--walltime", walltime])
    if ok:
        assert rc == 0 and f"#SBATCH --time={walltime}" in (tmp_path / "d" / "run.slurm").read_text()
    else:
        assert rc == 2 and "Slurm time limit" in capsys.readouterr().err and not (tmp_path / "d").exists()


@pytest.mark.lammps
def test_a_frictional_state_continued_on_lammps_says_its_springs_are_left_behind(tmp_path):
    need_lammps()
    import sskt.dem as dem

    case = make_case(system__n_particles=200, system__phi=0.45, material__mu=0.5, run__duration=1e-3)
    st = dem.run(case, progress=False).state
    live = int(np.count_nonzero(np.any(st.contacts_hist[:, 2:] != 0.0, axis=1)))
    assert live > 0
    with pytest.warns(UserWarning, match=f"{live} contacts with a tangential spring"):
        res = dem.run(case, state=st, backend="lammps", progress=False)
    assert any("tangential spring" in line for line in res.log)
    frictionless = make_case(system__n_particles=200, system__phi=0.45, run__duration=1e-3)
    st0 = dem.run(frictionless, progress=False).state
    import warnings as _w

    with _w.catch_warnings():
        _w.simplefilter("error")
        dem.run(frictionless, state=st0, backend="lammps", progress=False)


@pytest.mark.lammps
def test_cli_prints_the_steady_shear_means_of_a_sheared_lammps_run(tmp_path, capsys):
    """A sheared LAMMPS run has no tDEM_over_tc column: `sskt dem run` prints the means it has."""
    need_lammps()
    from sskt.cli import main

    case = _sheared_case(tmp_path, system__n_particles=200, run__strain=0.3, flow__steady_after_strain=0.1)
    (tmp_path / "case.toml").write_text(case.to_toml())
    rc = main(["dem", "run", str(tmp_path / "case.toml"), "--backend", "lammps", "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    line = next(ln for ln in out.splitlines() if ln.startswith("steady shear:"))
    assert "T_star = " in line and "tDEM_over_tc" not in line, line


@pytest.mark.lammps
def test_a_prepared_folder_from_a_given_state_is_collected_with_the_state_s_n_phi_and_temperature(tmp_path):
    """`prepare` from a given state of other N, φ and T_k than the case's, run, `collect`: the summary
    reports the state's (as the built-in engine's run from that state), and the deck's header its φ."""
    need_lammps()
    import sskt.dem as dem
    from sskt.dem.lammps import collect, prepare
    from sskt.dem.lammps.run import _run_executable

    case = make_case(system__n_particles=27, system__phi=0.02, initial__T_k=1e-2, run__duration=1e-3)
    other = make_case(system__n_particles=64, system__phi=0.05, initial__T_k=4e-2)
    ls = lattice_state(other)
    st = dem.State(x=ls.x, v=ls.v, radius=ls.radius, mass=ls.mass, box=ls.box)
    phi = float(np.sum(4.0 / 3.0 * np.pi * st.radius**3) / np.prod(st.box))
    folder = prepare(case, tmp_path / "job", state=st, slurm=False)
    assert "(phi = 0.05)" in (folder / "in.lammps").read_text()
    _run_executable(folder, 1)
    res = collect(folder)
    ref = dem.run(case, state=st, progress=False)
    assert res.summary["run"]["n_particles"] == ref.summary["run"]["n_particles"] == 64
    assert math.isclose(res.summary["run"]["phi"], phi, rel_tol=1e-12)
    assert math.isclose(ref.summary["run"]["phi"], phi, rel_tol=1e-12)
    for key in ("tc_over_tf_KT_initial",):
        assert math.isclose(res.summary["reference"][key], ref.summary["reference"][key], rel_tol=1e-6), key


def test_a_deck_from_a_given_state_records_it_and_names_the_state_s_phi(tmp_path):
    """The data file's title line records a given state (read back by collect); the deck's header gives the
    state's φ, not the case's."""
    from sskt.dem.lammps.deck import read_data
    from sskt.dem.lammps.run import prepare

    case = make_case(system__n_particles=27, system__phi=0.02)
    st = lattice_state(make_case(system__n_particles=64, system__phi=0.05))
    folder = prepare(case, tmp_path / "given", state=st, slurm=False)
    assert read_data(folder / "data.lammps", case)["given"]
    header = (folder / "in.lammps").read_text()
    assert "(phi = 0.05)" in header and "N = 64" in header
    default = prepare(case, tmp_path / "default", slurm=False)
    assert not read_data(default / "data.lammps", case)["given"]
    assert "(phi = 0.02)" in (default / "in.lammps").read_text()
