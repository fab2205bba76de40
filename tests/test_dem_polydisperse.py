"""A given state of spheres of unequal radii and masses: what the run reports of it (its own N, φ and T_k,
not the case's), its sheared trajectory read back against the LAMMPS dump conventions, and its resume."""

import filecmp
import math

import numpy as np

from sskt.dem import case_from_dict, run
from sskt.dem.engine.lees_edwards import streaming_velocity
from sskt.dem.engine.state import State
from sskt.dem.run.init import maxwellian, random_packing
from sskt.dem.run.io import SERIES_COLUMNS
from sskt.theory.scales import tc_over_tf

D, RHO, RATE = 1e-3, 2500.0, 10.0


def bidisperse_state(n=200, phi_big=0.3, ratio=3.0, seed=1, T=(D * RATE) ** 2, rate=RATE):
    """Spheres of diameters D and ratio·D (about half each, one density), packed at the larger diameter."""
    x, box = random_packing(n, phi_big, seed=seed, d=ratio * D)
    rng = np.random.default_rng(seed)
    radius = np.where(rng.random(n) < 0.5, 0.5 * D, 0.5 * ratio * D)
    mass = RHO * 4.0 / 3.0 * np.pi * radius**3
    v = maxwellian(n, T, mass, rng)
    v[:, 0] += streaming_velocity(x[:, 1], rate, box)
    return State(x=x, v=v, radius=radius, mass=mass, box=box)


def sheared_case(**output):
    return case_from_dict({
        "material": {"d": D, "rho": RHO, "k_star": 1e4, "e": 0.7, "mu": 0.5},
        # the case's own N, φ and T_k, which a given state replaces
        "system": {"n_particles": 1000, "phi": 0.5, "seed": 1},
        "initial": {"T_k": 1e-6},
        "flow": {"kind": "shear", "shear_rate": RATE, "steady_after_strain": 0.2},
        "run": {"strain": 0.6, "sample_every_steps": 40},
        "output": output,
    })


def read_dump(path):
    """Frames of a LAMMPS dump text file, parsed here without sskt: (time, step, bounds (3, 3), columns, data)."""
    lines = path.read_text().split("\n")
    frames, i = [], 0
    while i < len(lines) and lines[i]:
        assert lines[i] == "ITEM: TIME" and lines[i + 2] == "ITEM: TIMESTEP" and lines[i + 4] == "ITEM: NUMBER OF ATOMS"
        n = int(lines[i + 5])
        assert lines[i + 6] == "ITEM: BOX BOUNDS xy xz yz pp pp pp"
        bounds = np.array([[float(v) for v in lines[i + 7 + k].split()] for k in range(3)])
        assert lines[i + 10].startswith("ITEM: ATOMS ")
        cols = lines[i + 10].split()[2:]
        data = np.array([[float(v) for v in row.split()] for row in lines[i + 11:i + 11 + n]])
        frames.append((float(lines[i + 1]), int(lines[i + 3]), bounds, cols, data))
        i += 11 + n
    return frames


def test_a_given_polydisperse_state_is_reported_with_its_own_phi_and_temperature_and_resumes_to_the_same_end(
        tmp_path):
    st = bidisperse_state()
    phi = float(np.sum(4.0 / 3.0 * np.pi * st.radius**3) / np.prod(st.box))
    assert abs(phi - 0.5) > 0.2  # the state is far from the case's φ
    case = sheared_case(trajectory_every=0.01, checkpoint_every=0.02)
    full = run(case, state=st, out=tmp_path / "full", progress=False)
    sm = full.summary
    assert sm["run"]["n_particles"] == st.n
    assert math.isclose(sm["run"]["phi"], phi, rel_tol=1e-12)
    mat = case.material_obj()
    T0 = float(full.series["T_k"][0])
    assert math.isclose(T0, (D * RATE) ** 2, rel_tol=1e-9)  # the state's T_k, not [initial] T_k = 1e-6
    ref = sm["reference"]
    assert math.isclose(ref["tc_over_tf_KT_initial"], tc_over_tf(mat, phi, T0), rel_tol=1e-12)
    assert math.isclose(ref["tc_over_tf_KT"], tc_over_tf(mat, phi, sm["mean"]["T_k"]), rel_tol=1e-12)
    assert any("given state: N = 200" in line for line in full.log)

    # interrupted after a checkpoint and resumed: the same files, the same reference block
    part = run(case, state=st, out=tmp_path / "part", progress=False, stop_after_steps=1000)
    assert part.summary["run"]["stopped_early"] and (tmp_path / "part" / "checkpoint.npz").is_file()
    resumed = run(None, resume=tmp_path / "part", progress=False)
    for name in ("series.csv", "trajectory.dump", "velocity_profile.csv"):
        assert filecmp.cmp(tmp_path / "full" / name, tmp_path / "part" / name, shallow=False), name
    assert resumed.summary["reference"] == ref and resumed.summary["run"]["phi"] == sm["run"]["phi"]
    a, b = full.state.sorted_by_id(), resumed.state.sorted_by_id()
    for name in ("x", "v", "omega", "v_half", "force", "omega_half", "torque"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name

    # the trajectory: LAMMPS' triclinic bounds (xlo_bound = xlo + min(0, xy), xhi_bound = xhi + max(0, xy)),
    # xy the Lees–Edwards offset γ̇ L_y t mod L_x, every atom inside the tilted cell, the radii and masses
    # of the state, peculiar velocities c = v − γ̇ (y − L_y/2) x̂ and the state's peculiar momentum zero
    frames = read_dump(tmp_path / "full" / "trajectory.dump")
    steps = [f[1] for f in frames]
    assert steps == sorted(set(steps)) and len(frames) == len(steps) >= 5
    order = np.argsort(st.ids)
    L = st.box
    for t, step, bounds, cols, data in frames:
        c = {name: k for k, name in enumerate(cols)}
        xy = bounds[0, 2]
        assert bounds[0, 0] == min(0.0, xy) and math.isclose(bounds[0, 1], L[0] + max(0.0, xy), rel_tol=1e-15)
        assert 0.0 <= xy < L[0] and abs(xy - (RATE * L[1] * t) % L[0]) < 1e-12 * L[0]
        x, y = data[:, c["x"]], data[:, c["y"]]
        s = (x - xy * y / L[1]) / L[0]
        assert s.min() >= 0.0 and s.max() < 1.0 and y.min() >= 0.0 and y.max() < L[1]
        assert np.array_equal(data[:, c["radius"]], st.radius[order]) and np.array_equal(data[:, c["mass"]],
                                                                                          st.mass[order])
        vx_pec = data[:, c["vx"]] - RATE * (y - 0.5 * L[1])
        assert np.allclose(vx_pec, data[:, c["vx_pec"]], rtol=0, atol=1e-15)
        m = data[:, c["mass"]]
        p = (m[:, None] * data[:, [c["vx_pec"], c["vy_pec"], c["vz_pec"]]]).sum(axis=0)
        assert np.abs(p).max() < 1e-9 * m.sum() * D * RATE
        assert {"omegax", "omegay", "omegaz"} <= c.keys()


def test_a_lammps_run_of_a_given_state_counts_its_collision_rate_per_particle_of_the_state(tmp_path):
    """The LAMMPS backend's summary divides the contacts begun by the state's N, not [system] n_particles."""
    from sskt.dem.lammps.run import LammpsRun, _result

    case = case_from_dict({
        "material": {"d": D, "rho": RHO, "k": 1e3, "e": 0.9},
        "system": {"n_particles": 2000, "phi": 0.3, "seed": 1},
        "initial": {"T_k": 1e-2},
        "run": {"duration": 0.01, "sample_every_steps": 10},
    })
    n, rows = 500, 11
    t = np.arange(rows) * 10 * case.dt
    series = {c: np.full(rows, 1.0) for c in SERIES_COLUMNS}
    series["t"] = t
    events = np.zeros((rows, 5))
    events[1:, 0] = 7.0
    facts = {"np": 1, "via": "test", "wall_s": 0.0, "loop_s": 1.0, "n_steps": 100, "n_particles": n,
             "lammps_version": "test", "contact_events": True, "pps": 1.0}
    r = LammpsRun(series=series, summary={}, folder=tmp_path, events=events, facts=facts)
    res = _result(case, tmp_path, r, t0=0.0, step0=0, track_contacts=True, write=False)
    window = res.summary["window"]
    span = t[-1] - t[np.searchsorted(t, window["t_from"], side="right") - 1]
    assert math.isclose(res.summary["events"]["collision_rate"], 7.0 * window["n_samples"] / (n * span),
                        rel_tol=1e-12)
