"""sskt analyze: round trips through the built-in engine's trajectories, measurements against direct sums,
contact events, units, and the errors for bad files and missing parameters."""

import json
import math
import warnings

import numpy as np
import pytest

from sskt import Material, ParameterError
from sskt.analyze import TrajectoryError, analyze, read_frames
from sskt.analyze.core import mser_start
from sskt.cli import main
from sskt.dem import case_from_dict, run
from sskt.dem.run.trajectory import write_lammps_dump, write_xyz

D, RHO, K, E = 1e-3, 2500.0, 1e3, 0.9
LAW = {"k": K, "e": E, "mu": 0.0, "rho": RHO}


def _case(n=400, phi=0.3, steps=600, every=20, fmt="lammps", shear=None, mu=0.0, traj_every=None):
    data = {"material": {"d": D, "rho": RHO, "k": K, "e": E, "mu": mu},
            "system": {"n_particles": n, "phi": phi, "seed": 2}, "initial": {"T_k": 1e-2},
            "run": {"duration": 1.0, "sample_every_steps": every}}
    if shear:
        data["flow"] = {"kind": "shear", "shear_rate": shear}
    dt = case_from_dict(data).dt
    data["run"]["duration"] = steps * dt
    data["output"] = {"trajectory_every": (traj_every or every) * dt, "trajectory_format": fmt}
    return case_from_dict(data)


def _built_in(tmp_path_factory, kind, fmt):
    case = _case(fmt=fmt, shear=40.0 if kind == "shear" else None)
    out = tmp_path_factory.mktemp(kind)
    res = run(case, out=out, progress=False)
    name = "trajectory.dump" if fmt == "lammps" else "trajectory.xyz"
    return kind, case, res, out / name


@pytest.fixture(scope="module")
def sheared(tmp_path_factory):
    return _built_in(tmp_path_factory, "shear", "xyz")


@pytest.fixture(scope="module", params=["gas-dump", "shear-xyz"])
def built_in(request, tmp_path_factory):
    if request.param == "shear-xyz":
        return request.getfixturevalue("sheared")
    return _built_in(tmp_path_factory, "periodic", "lammps")


def _on_common_times(res, ana, col):
    t_run, t_an = res.series["t"], ana.series["t"]
    common, i, j = np.intersect1d(t_run, t_an, return_indices=True)
    assert common.size >= 10
    return res.series[col][i], ana.series[col][j]


@pytest.mark.parametrize("col", ["T_k", "T_e", "contacts_per_particle", "n_contacts", "E_kin", "E_el"])
def test_round_trip_gives_the_run_series(built_in, col, tmp_path):
    kind, case, res, traj = built_in
    ana = analyze(traj, material=LAW, dt=case.dt, shear_rate=case.flow.shear_rate if kind == "shear" else None,
                  progress=False)
    a, b = _on_common_times(res, ana, col)
    if col in ("n_contacts", "contacts_per_particle"):
        assert np.array_equal(a, b)
    else:
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-15 * np.abs(a).max())


def test_round_trip_of_a_sheared_run_with_the_rate_from_the_box_tilt(sheared):
    kind, case, res, traj = sheared
    ana = analyze(traj, material=LAW, progress=False)  # time from the file, γ̇ from the tilt's rate of change
    assert ana.summary["shear"]["source"] == "box"
    assert ana.summary["shear"]["shear_rate"] == pytest.approx(case.flow.shear_rate, rel=1e-9)
    a, b = _on_common_times(res, ana, "T_k")
    np.testing.assert_allclose(b, a, rtol=1e-9)
    with_case = analyze(traj, case=case, progress=False)  # the case's Δt, γ̇, box and N (checked)
    np.testing.assert_allclose(_on_common_times(res, with_case, "T_e")[1], _on_common_times(res, ana, "T_e")[1],
                               rtol=1e-12)
    fit = analyze(traj, material=LAW, profile="fit", progress=False)
    assert fit.summary["shear"]["source"] == "fitted"
    assert fit.summary["shear"]["shear_rate"] == pytest.approx(case.flow.shear_rate, rel=0.2)


@pytest.mark.parametrize("strain_per_frame", [1.0, 1.5])
def test_frames_a_whole_strain_apart_give_the_shear_rate_not_zero(tmp_path, strain_per_frame):
    """Frames one strain apart move the tilt by exactly L_x, which reads γ̇ = 0 from the tilt alone (and
    1.5 strains apart, ±½ L_x, which reads ±γ̇/3): the rate nearest the velocity profile's slope, or the
    given one, is taken, so the peculiar velocities and T_k are the run's."""
    rate = 40.0
    base = _case(shear=rate)
    steps = int(round(strain_per_frame / rate / base.dt))
    case = _case(shear=rate, steps=4 * steps, every=steps, traj_every=steps)
    res = run(case, out=tmp_path / "run", progress=False)
    traj = tmp_path / "run" / "trajectory.dump"
    for ana in (analyze(traj, material=LAW, progress=False), analyze(traj, case=case, progress=False)):
        assert ana.summary["shear"]["shear_rate"] == pytest.approx(rate, rel=1e-6)
        t_run, t_an = res.series["t"], ana.series["t"]
        common, i, j = np.intersect1d(t_run, t_an, return_indices=True)
        assert common.size == 5
        np.testing.assert_allclose(ana.series["T_k"][j], res.series["T_k"][i], rtol=1e-9)


def test_an_unsheared_box_keeps_a_zero_shear_rate_whatever_its_velocity_profile(tmp_path):
    """The profile's slope picks among the tilt's aliases only in a tilted cell: two frames of an orthogonal
    box whose gas streams as v_x = c (y − L/2), c Δt = 1 (which in a sheared cell would read γ̇ = c), are
    analysed as unsheared, their streaming counted in T_k."""
    L, c, n = 0.01, 100.0, 200
    rng = np.random.default_rng(3)
    frames = []
    for t in (0.0, 1.0 / c):
        x = rng.uniform(0.05, 0.95, (n, 3)) * L
        v = rng.normal(0.0, 0.01, (n, 3))
        v[:, 0] += c * (x[:, 1] - L / 2)
        frames.append(_S(x, v, [L] * 3, t=t, radius=0.1 * D))
    ana = analyze(_dump(tmp_path / "g.dump", frames), material=LAW, progress=False)
    assert ana.summary.get("shear", {}).get("shear_rate", 0.0) == 0.0
    m = Material(d=D, rho=RHO, k=K, e=E).mass
    u = frames[1].v - frames[1].v.mean(axis=0)
    assert ana.series["T_k"][1] == pytest.approx(m * np.sum(u * u) / (3 * n * m), rel=1e-9)


def test_sheared_trajectory_is_a_triclinic_cell_with_the_offset_as_tilt(sheared):
    kind, case, res, traj = sheared
    frames = list(read_frames(traj))
    L = frames[0].lengths[1]
    for f in frames:
        offset = case.flow.shear_rate * L * f.time % f.lengths[0]
        assert f.tilt[0] == pytest.approx(offset, rel=1e-12, abs=1e-15)
        # positions inside the parallelepiped a = (L, 0, 0), b = (δ, L, 0), c = (0, 0, L)
        x, y = f.columns["x"], f.columns["y"]
        s = (x - f.tilt[0] * y / L) / f.lengths[0]
        assert np.all((s >= -1e-12) & (s < 1 + 1e-12))
        c = f.columns["peculiar_velo[1]"]
        np.testing.assert_allclose(c, f.columns["vx"] - case.flow.shear_rate * (y - L / 2), atol=1e-12)


def test_frictional_trajectory_has_spins_and_gives_T_r(tmp_path):
    case = _case(n=300, steps=200, mu=0.5)
    res = run(case, out=tmp_path / "run", progress=False)
    f = next(read_frames(tmp_path / "run" / "trajectory.dump"))
    assert {"omegax", "omegay", "omegaz"} <= set(f.columns)
    ana = analyze(tmp_path / "run" / "trajectory.dump", material={**LAW, "mu": 0.5}, progress=False)
    a, b = _on_common_times(res, ana, "T_r")
    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-18)
    a, b = _on_common_times(res, ana, "T_e")  # the normal overlaps: T_e is the normal elastic energy
    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-18)
    assert "p_col" not in ana.series.columns  # tangential forces are not in a frame: never faked
    assert "absent" in ana.summary["input"]["contact_stress"]


# ------------------------------------------------------------------------------------------ hand-made frames
class _S:
    """A State-like frame for the writers."""

    def __init__(self, x, v, box, t=0.0, radius=0.5 * D, omega=None):
        n = len(x)
        self.x, self.v = np.asarray(x, float), np.asarray(v, float)
        self.radius = np.full(n, radius)
        self.mass = np.full(n, RHO * 4.0 / 3.0 * math.pi * radius**3)
        self.box, self.t, self.n, self.ids, self.omega = np.asarray(box, float), t, n, np.arange(n), omega

    def sorted_by_id(self):
        return self


def _dump(path, frames, fmt="lammps", **kw):
    with open(path, "w") as fh:
        for k, s in enumerate(frames):
            (write_lammps_dump if fmt == "lammps" else write_xyz)(fh, k * 10, s, **kw)
    return path


def _pair(xi, L=0.01):
    """Two particles overlapping by xi [m] along x, at rest, in a cube of edge L (plus one far away)."""
    c = L / 2
    x = [[c - (D - xi) / 2, c, c], [c + (D - xi) / 2, c, c], [0.1 * L, 0.1 * L, 0.1 * L]]
    return x


def test_T_e_contacts_and_stress_equal_the_direct_sums(tmp_path):
    L, xi = 0.01, 2e-6
    v = np.array([[1e-3, 0, 0], [-1e-3, 0, 0], [0, 2e-3, 0]])
    frames = [_S(_pair(xi, L), v, [L] * 3, t=k * 1e-4) for k in range(3)]
    ana = analyze(_dump(tmp_path / "a.dump", frames), material=LAW, progress=False)
    m = Material(d=D, rho=RHO, k=K, e=E)
    assert ana.series["n_contacts"][0] == 1
    assert ana.series["T_e"][0] == pytest.approx(K * xi**2 / (m.mass * 3), rel=1e-6)
    # contact stress Σ r F / V of the LSD law: F = k ξ + η_n ξ̇, ξ̇ = relative approach speed 2e-3 m/s
    F = K * xi + m.eta_n * 2e-3
    assert ana.series["p_col"][0] == pytest.approx(F * (D - xi) / (3 * L**3), rel=1e-6)
    assert ana.series["coordination"][0] == pytest.approx(2 / 3)


def test_contact_stress_from_per_atom_stress_columns(tmp_path):
    """LAMMPS ``compute s all stress/atom NULL virial``: s_ab = −(per-atom virial), P^col = −Σ s / V."""
    L, xi = 0.01, 2e-6
    v = np.array([[1e-3, 0, 0], [-1e-3, 0, 0], [0, 2e-3, 0]])
    frame = _S(_pair(xi, L), v, [L] * 3)
    plain = analyze(_dump(tmp_path / "a.dump", [frame]), material=LAW, progress=False).series
    W = float(plain["p_col"][0]) * 3 * L**3  # the pair's virial r F (along x only)
    text = (tmp_path / "a.dump").read_text().replace("vz\n", "vz c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]\n")
    lines = text.splitlines()
    k = lines.index(next(t for t in lines if t.startswith("ITEM: ATOMS"))) + 1
    for i, share in enumerate((0.5, 0.5, 0.0)):
        lines[k + i] += f" {-share * W!r} 0 0 0 0 0"
    (tmp_path / "s.dump").write_text("\n".join(lines) + "\n")
    for mu in (0.0, 0.5):  # with friction, the per-atom stress is the only source of the contact stress
        got = analyze(tmp_path / "s.dump", material={**LAW, "mu": mu}, stress_columns="c_s", progress=False).series
        assert got["p_col"][0] == pytest.approx(plain["p_col"][0], rel=1e-12)
        assert got["P_xx"][0] == pytest.approx(plain["P_xx"][0], rel=1e-12)
    with pytest.raises(TrajectoryError, match=r"c_t\[1\].*missing"):
        analyze(tmp_path / "s.dump", material=LAW, stress_columns="c_t", progress=False)


def test_contact_across_the_sliding_boundary_is_found(tmp_path):
    L, xi, offset = 0.01, 3e-6, 0.0037
    # A just below y = L; B just above y = 0 at x_A − δ, so that B's image in the row above (x + δ, y + L)
    # touches A; without the offset they would be 3.7 d apart
    h = (D - xi) / 2
    x = [[0.006, L - h, 0.005], [0.006 - offset, h, 0.005], [0.001, 0.005, 0.001]]
    v = np.zeros((3, 3))
    ana = analyze(_dump(tmp_path / "s.dump", [_S(x, v, [L] * 3)], shear_rate=1.0, offset=offset), material=LAW,
                  shear_rate=1.0, progress=False)
    assert ana.series["n_contacts"][0] == 1
    m = Material(d=D, rho=RHO, k=K, e=E)
    assert ana.series["T_e"][0] == pytest.approx(K * xi**2 / (m.mass * 3), rel=1e-5)


def test_a_particle_outside_the_sheared_cell_counts_with_its_image_velocity(tmp_path):
    """LAMMPS dumps positions up to a skin outside the cell between list builds; moved in through the
    sliding boundary, a particle takes the velocity of its image (v_x − γ̇ L_y)."""
    L, rate, offset = 0.01, 5.0, 0.0031
    rng = np.random.default_rng(7)
    x = rng.uniform(0.1, 0.9, (5, 3)) * L
    v = rng.normal(0, 0.01, (5, 3))
    v[:, 0] += rate * (x[:, 1] - L / 2)
    inside = _dump(tmp_path / "in.dump", [_S(x, v, [L] * 3)], shear_rate=rate, offset=offset)
    text = inside.read_text().splitlines()
    atoms = text.index(next(t for t in text if t.startswith("ITEM: ATOMS"))) + 1
    w = text[atoms].split()  # id type radius mass x y z vx vy vz ...: move particle 1 one row up
    w[4], w[5], w[7] = repr(float(w[4]) + offset), repr(float(w[5]) + L), repr(float(w[7]) + rate * L)
    text[atoms] = " ".join(w)
    outside = tmp_path / "out.dump"
    outside.write_text("\n".join(text) + "\n")
    a = analyze(inside, material=LAW, shear_rate=rate, progress=False).series
    b = analyze(outside, material=LAW, shear_rate=rate, progress=False).series
    for c in ("T_k", "T_e", "n_contacts", "P_xy"):
        assert b[c][0] == pytest.approx(a[c][0], rel=1e-9, abs=1e-300)
    unwrapped = tmp_path / "u.dump"
    unwrapped.write_text(outside.read_text().replace(" x y z ", " xu yu zu "))
    with pytest.raises(TrajectoryError, match="image flags"):
        analyze(unwrapped, material=LAW, shear_rate=rate, progress=False)


def _lagged_seam_pair(path, rate=20.0, dt=1e-3, L=0.01, xi=3e-6, steps=(0, 10, 20), pec=True, outside=False):
    """A sheared dump (tilt xy = γ̇ L t at t = n Δt) with a pair across the y boundary that touches, with
    overlap xi, through the offset xy − γ̇ L Δt at steps n > 0 and through xy at step 0 (as LAMMPS' fix
    deform forces do). The dump's tilt is γ̇ L Δt = 0.2 d further on: the pair does not touch through it.
    ``outside``: the upper sphere is written as its image one row down, outside the cell, beside the other."""
    h = (D - xi) / 2
    with open(path, "w") as fh:
        for n in steps:
            xy = rate * L * n * dt
            seam = xy - (rate * L * dt if n > 0 else 0.0)
            x = np.array([[0.006, L - h, 0.005], [0.006 - seam, h, 0.005], [0.001, 0.005, 0.001]])
            if outside:
                x[0] -= [seam, L, 0.0]
            v = np.zeros((3, 3))
            v[:, 0] = rate * (x[:, 1] - L / 2)
            write_lammps_dump(fh, n, _S(x, v, [L] * 3, t=n * dt), shear_rate=rate, offset=xy % L)
    if not pec:  # LAMMPS' own dump: no peculiar-velocity columns
        lines = path.read_text().splitlines()
        out = [t.replace(" vx_pec vy_pec vz_pec", "") if t.startswith("ITEM: ATOMS") else t for t in lines]
        out = [" ".join(t.split()[:10]) if len(t.split()) == 13 else t for t in out]
        path.write_text("\n".join(out) + "\n")
    return path


def test_tilt_lag_measures_a_seam_contact_with_the_offset_of_the_steps_before(tmp_path):
    """tilt_lag = 1: frames after step 0 are measured with the offset xy − γ̇ L_y Δt (LAMMPS fix deform's
    forces); the pair across the y boundary that touches only there is found, with its T_e; the step-0 frame
    keeps its tilt. The peculiar velocities (T_k) and the shear rate do not depend on the lag."""
    dt = 1e-3
    p = _lagged_seam_pair(tmp_path / "s.dump", dt=dt)
    m = Material(d=D, rho=RHO, k=K, e=E)
    te = K * (3e-6) ** 2 / (m.mass * 3)
    plain = analyze(p, material=LAW, dt=dt, progress=False)
    lag = analyze(p, material=LAW, dt=dt, tilt_lag=1, progress=False)
    assert plain.series["n_contacts"].tolist() == [1, 0, 0]
    assert lag.series["n_contacts"].tolist() == [1, 1, 1]
    np.testing.assert_allclose(lag.series["T_e"], te, rtol=1e-6)
    assert np.all(plain.series["T_e"][1:] == 0) and lag.series["p_col"][2] > 0 == plain.series["p_col"][2]
    np.testing.assert_array_equal(lag.series["T_k"], plain.series["T_k"])
    assert lag.summary["shear"]["shear_rate"] == plain.summary["shear"]["shear_rate"] == pytest.approx(20.0)
    assert lag.summary["shear"]["tilt_lag"] == 1 and plain.summary["shear"]["tilt_lag"] == 0
    # a sphere written outside the cell, in contact with the other in space, is in contact with either offset
    out = _lagged_seam_pair(tmp_path / "o.dump", dt=dt, outside=True)
    for k in (0, 1):
        got = analyze(out, material=LAW, dt=dt, tilt_lag=k, progress=False).series
        assert got["n_contacts"].tolist() == [1, 1, 1]
        np.testing.assert_allclose(got["T_e"], te, rtol=1e-6)
    # a given rate, or the fitted profile, applies the same offset
    for kw in ({"shear_rate": 20.0}, {"profile": "fit"}):
        got = analyze(p, material=LAW, dt=dt, tilt_lag=1, progress=False, **kw).series
        assert got["n_contacts"].tolist() == [1, 1, 1]
    # sskt's own dumps (vx_pec columns) get no note; LAMMPS-like ones and runs with a log do, without the lag
    assert "tilt_note" not in plain.summary["shear"]
    bare = _lagged_seam_pair(tmp_path / "b.dump", dt=dt, pec=False)
    assert "tilt_lag = 1" in analyze(bare, material=LAW, dt=dt, progress=False).summary["shear"]["tilt_note"]
    assert "tilt_note" not in analyze(bare, material=LAW, dt=dt, tilt_lag=1, progress=False).summary["shear"]
    assert main(["analyze", str(bare), "--out", str(tmp_path / "o"), "--material", "k=1e3,e=0.9,mu=0,rho=2500",
                 "--dt", repr(dt), "--tilt-lag", "1", "--quiet"]) == 0
    with open(tmp_path / "o" / "series.csv") as fh:
        assert "n_contacts" in fh.readline()


@pytest.mark.parametrize("lag, dt, match", [(-1, 1e-3, "tilt_lag = -1 is out of range"),
                                            (1.5, 1e-3, "tilt_lag = 1.5 is out of range"),
                                            (True, 1e-3, "tilt_lag = True is out of range"),
                                            (1, None, "tilt_lag = 1 needs the time step")])
def test_tilt_lag_is_refused_where_it_cannot_apply(tmp_path, lag, dt, match):
    p = _lagged_seam_pair(tmp_path / "s.dump")
    with pytest.raises(ParameterError, match=match):
        analyze(p, material=LAW, dt=dt, tilt_lag=lag, progress=False)


def test_tilt_lag_is_refused_for_an_unsheared_box_and_on_the_command_line(tmp_path, capsys):
    L = 0.01
    frames = [_S(_pair(2e-6, L), np.zeros((3, 3)), [L] * 3, t=k * 1e-2) for k in range(2)]
    p = _dump(tmp_path / "o.dump", frames)
    with pytest.raises(ParameterError, match=r"frame 0 \(step 0\): tilt_lag = 1 is for a sheared box"):
        analyze(p, material=LAW, dt=1e-3, tilt_lag=1, progress=False)
    args = ["analyze", str(p), "--out", str(tmp_path / "out"), "--material", "k=1e3,e=0.9,mu=0,rho=2500", "--quiet"]
    for extra, said in ((["--dt", "1e-3", "--tilt-lag", "-1"], "tilt_lag = -1 is out of range"),
                        (["--tilt-lag", "1"], "tilt_lag = 1 needs the time step"),
                        (["--dt", "1e-3", "--tilt-lag", "1"], "tilt_lag = 1 is for a sheared box")):
        assert main(args + extra) == 2
        err = capsys.readouterr().err
        assert err.startswith("sskt: error:") and said in err and err.count("\n") == 1


def test_reduced_units_with_their_scales_give_the_SI_result(tmp_path):
    L = 0.01
    rng = np.random.default_rng(1)
    v = rng.normal(0, 0.05, (3, 3))
    frames = [_S(_pair(2e-6, L), v, [L] * 3, t=k * 1e-4) for k in range(3)]
    si = analyze(_dump(tmp_path / "si.dump", frames), material=LAW, progress=False)
    sig, mass, tau = D, Material(d=D, rho=RHO, k=K, e=E).mass, 1e-3  # one unit of length, mass, time in SI
    red = [_S(np.asarray(f.x) / sig, np.asarray(f.v) * tau / sig, np.asarray(f.box) / sig, t=f.t / tau, radius=0.5)
           for f in frames]
    for r in red:
        r.mass = np.full(3, 1.0)
    path = _dump(tmp_path / "lj.dump", red)
    with pytest.raises(ValueError, match="lj"):
        analyze(path, material=LAW, units="lj", progress=False)
    lj = analyze(path, material=LAW, units="lj", scales={"length": sig, "mass": mass, "time": tau}, progress=False)
    for c in ("T_k", "T_e", "p", "n_contacts"):
        np.testing.assert_allclose(lj.series[c], si.series[c], rtol=1e-12)


def test_contact_events_from_close_frames_match_the_engine(tmp_path):
    case = _case(n=300, phi=0.35, steps=1500, every=500, traj_every=5)
    res = run(case, out=tmp_path / "run", progress=False)
    ana = analyze(tmp_path / "run" / "trajectory.dump", material=LAW, t_from=0.0, progress=False)
    ev = ana.summary["events"]
    assert ev["resolved_intervals"] == ev["intervals"]
    engine_begun = res.summary["events"]["begun"]
    # the engine counts every contact begun; frames 5 steps (t_c/10) apart miss only those shorter than that
    assert ev["begun"] == pytest.approx(engine_begun, rel=0.01)
    assert ev["mean_contact_duration"] == pytest.approx(res.summary["events"]["mean_contact_duration"], rel=0.01)
    # a touch of a third particle that starts and ends between two frames is not seen
    assert ev["binary_fraction"] == pytest.approx(res.summary["events"]["binary_fraction"], abs=0.05)
    assert ana.summary["mean"]["collision_rate"] > 0


@pytest.mark.parametrize("e", [0.5, 0.7, 1.0])
def test_frames_exactly_t_c_over_5_apart_are_all_resolved(e):
    """Frames every 10 steps at Δt = t_c/50 are t_c/5 apart; their time differences scatter by ulps around it."""
    from sskt.analyze.events import ContactEvents

    tc = Material(d=D, rho=RHO, k=0.25, e=e, mu=0.0).contact_time
    dt = tc / 50
    ev = ContactEvents(tc)
    for k in range(300):
        ev.frame(k * 10 * dt, np.arange(4), np.zeros((0, 2), dtype=np.int64))
    assert ev.resolved == ev.intervals == 299


def test_the_summary_events_are_those_of_the_window_as_in_a_built_in_run(tmp_path):
    case = _case(n=300, phi=0.35, steps=1500, every=10, traj_every=10)
    res = run(case, out=tmp_path / "run", progress=False)
    t_from = float(res.series["t"][50])
    ana = analyze(tmp_path / "run" / "trajectory.dump", material=LAW, dt=case.dt, t_from=t_from, progress=False)
    ev, ref = ana.summary["events"], res.summary["events"]
    t = ana.series["t"]
    assert ev["intervals"] == ev["resolved_intervals"] == int(np.count_nonzero(t >= t_from))
    whole = analyze(tmp_path / "run" / "trajectory.dump", material=LAW, dt=case.dt, t_from=0.0, progress=False)
    assert ev["begun"] < whole.summary["events"]["begun"]
    # the built-in run's window (t > average_after, here 0) holds every interval: the same contacts begun
    assert whole.summary["events"]["begun"] == pytest.approx(ref["begun"], rel=0.01)
    assert whole.summary["events"]["collision_rate"] == pytest.approx(ref["collision_rate"], rel=0.01)
    assert ev["collision_rate"] == pytest.approx(ana.summary["mean"]["collision_rate"], rel=0.05)


def test_far_apart_frames_give_a_statement_instead_of_rates(tmp_path):
    L = 0.01
    frames = [_S(_pair(2e-6, L), np.zeros((3, 3)), [L] * 3, t=k * 1.0) for k in range(4)]
    ana = analyze(_dump(tmp_path / "a.dump", frames), material=LAW, progress=False)
    assert "collision_rate" not in ana.series.columns
    assert "too far apart" in ana.summary["events"]["statement"]


def _gas_of_temperatures(path, temps, L=0.01, n=200, seed=11):
    """Frames of a resting lattice gas (no contacts) whose Maxwellian velocities have the given T_k [m^2/s^2]."""
    rng = np.random.default_rng(seed)
    g = (np.indices((6, 6, 6)).reshape(3, -1).T[:n] + 0.5) * (L / 6)
    return _dump(path, [_S(g, rng.normal(0.0, math.sqrt(T), (n, 3)), [L] * 3, t=k * 1e-3)
                        for k, T in enumerate(temps)])


def test_a_short_stationary_record_is_steady_unless_t_k_trends(tmp_path):
    """21 frames of a gas at one temperature (its T_k scatters by the 200 particles' sampling, ~6 %): MSER
    finds no start in the first half of this one, which is no trend; a gas cooling to a ninth over as many
    frames is one."""
    flat = analyze(_gas_of_temperatures(tmp_path / "s.dump", [1e-4] * 21, seed=1), material=LAW,
                   progress=False).summary["window"]
    assert mser_start(_measured_T_k(tmp_path / "s.dump")) == (10, False)  # MSER alone: no start
    assert flat["steady"] is True and flat["trend"]["significant"] is False
    assert flat["chosen"].startswith("second half") and "no significant trend" in flat["note"]
    assert flat["t_from"] == pytest.approx(0.010)
    cool = analyze(_gas_of_temperatures(tmp_path / "c.dump", [1e-4 / (1 + 0.1 * k) ** 2 for k in range(21)], seed=1),
                   material=LAW, progress=False).summary["window"]
    assert cool["steady"] is False and cool["trend"]["significant"] is True
    assert cool["chosen"] == "not detected (MSER on T_k)" and "T_k trends over the whole record" in cool["note"]


def _measured_T_k(path):
    return analyze(path, material=LAW, t_from=0.0, progress=False).series["T_k"]


def test_frames_correlated_over_the_window_say_their_standard_errors_can_be_low(tmp_path, capsys):
    """T_k that wanders as x_{k+1} = 0.95 x_k + noise (τ_int ≈ 20 frames) over 40 frames: the block average
    reaches blocks of 4 frames only and its error bar is low. The summary and the command line name the
    columns; independent frames get no note."""
    rng = np.random.default_rng(4)
    a, temps = 0.0, []
    for _ in range(40):
        a = 0.95 * a + math.sqrt(1 - 0.95**2) * rng.normal()
        temps.append(1e-4 * (1 + 0.1 * a))
    p = _gas_of_temperatures(tmp_path / "c.dump", temps)
    ana = analyze(p, material=LAW, t_from=0.0, progress=False)
    check = ana.summary["stderr_check"]
    assert "T_k" in check["lower_bound"] and check["n_effective"]["T_k"] < 16
    assert "standard errors of T_k" in check["note"] and "correlated" in check["note"]
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--material", "k=1e3,e=0.9,mu=0,rho=2500",
                 "--t-from", "0", "--quiet"]) == 0
    assert "sskt: note: the standard errors of T_k" in capsys.readouterr().err
    indep = analyze(_gas_of_temperatures(tmp_path / "i.dump", [1e-4] * 64), material=LAW, t_from=0.0,
                    progress=False)
    assert indep.summary["stderr_check"]["lower_bound"] == []
    assert indep.summary["stderr_check"]["n_effective"]["T_k"] > 32
    assert "note" not in indep.summary["stderr_check"]


def test_the_correlation_time_of_a_known_series():
    """τ_int of an AR(1) series x_{k+1} = ρ x_k + noise is (1 + ρ)/(2 (1 − ρ)): 4.5 for ρ = 0.8."""
    from sskt.analyze.core import correlation_time

    rng = np.random.default_rng(0)
    x = np.empty(200_000)
    x[0] = 0.0
    e = rng.normal(size=x.size)
    for k in range(1, x.size):
        x[k] = 0.8 * x[k - 1] + e[k]
    tau, closed = correlation_time(x)
    assert closed and tau == pytest.approx(4.5, rel=0.05)
    assert correlation_time(rng.normal(size=10_000))[0] == pytest.approx(0.5, abs=0.05)
    assert correlation_time(np.ones(10)) == (0.5, True)
    assert 30 / (2 * correlation_time(np.arange(30.0))[0]) < 5  # a trend: few independent frames


def test_mser_finds_the_end_of_a_transient_and_flags_a_trend():
    x = np.r_[np.linspace(10, 1, 30), 1 + 0.01 * np.random.default_rng(0).standard_normal(170)]
    start, steady = mser_start(x)
    assert 25 <= start <= 40 and steady
    _, steady = mser_start(np.linspace(10, 1, 200))
    assert not steady


# ------------------------------------------------------------------------------------------ errors
def _write(path, text):
    path.write_text(text)
    return path


HEADER = "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n0 0.01\n0 0.01\n0 0.01\n"


def _frame(step, n, cols="id type radius x y z vx vy vz", drop=0):
    rows = "".join(f"{i + 1} 1 0.0005 {0.001 * (i + 1)} 0.005 {0.004 + 0.001 * i:.3g} 0.1 0 0\n" for i in range(n - drop))
    return HEADER.format(step=step, n=n).replace("pp pp pp\n", "pp pp pp\n") + f"ITEM: ATOMS {cols}\n" + rows


def test_truncated_frame_names_file_and_frame(tmp_path):
    p = _write(tmp_path / "t.dump", _frame(0, 3) + _frame(10, 3, drop=1))
    with pytest.raises(TrajectoryError, match=r"t\.dump, frame 1 \(step 10\): truncated frame, 2 of 3"):
        list(read_frames(p))
    text = _frame(0, 3)
    p = _write(tmp_path / "u.dump", text + text[: len(text) - 15])
    with pytest.raises(TrajectoryError, match=r"frame 1 \(step 0\).*(truncated|numbers)"):
        list(read_frames(p))


def test_short_frame_followed_by_the_next_header(tmp_path):
    p = _write(tmp_path / "t.dump", _frame(0, 3, drop=1) + _frame(10, 3))
    with pytest.raises(TrajectoryError, match="frame 0 .*fewer atom lines than the 3"):
        list(read_frames(p))


def test_missing_columns_are_named(tmp_path):
    p = _write(tmp_path / "m.dump", _frame(0, 3, cols="id type x y z vx vy vz radius").replace(" 0 0\n", " 0\n"))
    with pytest.raises(TrajectoryError, match="frame 0"):
        analyze(p, material=LAW, dt=1e-6, progress=False)
    rows = "".join(f"{i + 1} 1 {0.001 * (i + 1)} 0.005 {0.004 + 0.001 * i:.3g} 0.1 0 0\n" for i in range(3))
    p = _write(tmp_path / "r.dump", HEADER.format(step=0, n=3) + "ITEM: ATOMS id type x y z vx vy vz\n" + rows)
    with pytest.raises(TrajectoryError, match=r"r\.dump, frame 0 \(step 0\): no particle size \(column radius or "
                                              r"diameter\)"):
        analyze(p, material=LAW, dt=1e-6, progress=False)
    rows = "".join(f"{i + 1} 1 0.0005 {0.001 * (i + 1)} 0.005 0.005 0.1 0\n" for i in range(3))
    p = _write(tmp_path / "v.dump", HEADER.format(step=0, n=3) + "ITEM: ATOMS id type radius x y z vx vy\n" + rows)
    with pytest.raises(TrajectoryError, match="no velocities \\(missing column vz\\)"):
        analyze(p, material=LAW, dt=1e-6, progress=False)


def test_changing_atom_count_and_box_are_refused(tmp_path):
    p = _write(tmp_path / "n.dump", _frame(0, 3) + _frame(10, 2))
    with pytest.raises(TrajectoryError, match=r"frame 1 \(step 10\): 2 atoms, .*frame 0 \(step 0\) had 3"):
        analyze(p, material=LAW, dt=1e-6, progress=False)
    p = _write(tmp_path / "b.dump", _frame(0, 3) + _frame(10, 3).replace("0 0.01\n0 0.01\n0 0.01", "0 0.01\n0 0.02\n0 0.01"))
    with pytest.raises(TrajectoryError, match=r"frame 1 \(step 10\): box edges"):
        analyze(p, material=LAW, dt=1e-6, progress=False)
    p = _write(tmp_path / "w.dump", _frame(0, 3).replace("pp pp pp", "pp ff pp"))
    with pytest.raises(TrajectoryError, match="periodic"):
        list(read_frames(p))


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "1e400", "0", "-0.0005"])
def test_a_size_mass_or_box_that_is_not_a_finite_positive_number_is_refused(tmp_path, bad):
    """A non-finite mass would give NaN temperatures and a non-finite box bound a crash in the cell
    grid; each is refused with the file, the frame and the column named."""
    rows = [f"{i + 1} 1 0.0005 1.3e-6 {0.002 * (i + 1)} 0.005 {0.004 + 0.001 * i:.3g} 0.1 0 0" for i in range(3)]
    for col, at in [("radius", 2), ("mass", 3)]:
        bad_rows = [r.split() for r in rows]
        bad_rows[1][at] = bad
        text = (HEADER.format(step=0, n=3) + "ITEM: ATOMS id type radius mass x y z vx vy vz\n"
                + "".join(" ".join(r) + "\n" for r in bad_rows))
        p = _write(tmp_path / f"{col}.dump", text)
        with pytest.raises(TrajectoryError, match=rf"{col}\.dump, frame 0 \(step 0\): {col} must be a finite "
                                                  rf"number > 0 .*atom line 2 "):
            analyze(p, material=LAW, dt=1e-6, progress=False)
    if bad not in ("0", "-0.0005"):
        p = _write(tmp_path / "b.dump", _frame(0, 3).replace("0 0.01\n0 0.01\n0 0.01", f"0 0.01\n0 {bad}\n0 0.01"))
        with pytest.raises(TrajectoryError, match=r"frame 0 \(step 0\): box bounds must be finite"):
            analyze(p, material=LAW, dt=1e-6, progress=False)


def test_two_atoms_at_the_same_position_are_refused_naming_them(tmp_path):
    """Two spheres at distance 0 have no contact normal: the contact kernels divided by 0 (an internal error,
    or in a parallel kernel no contact at all)."""
    rows = [f"{i + 1} 1 0.0005 {0.002 * (i + 1)} 0.005 0.005 0.1 0 {0.01 * i}" for i in range(3)]
    rows[2] = "3 1 0.0005 0.012 0.005 0.005 0.1 0 0.02"  # atom 1's position, one box edge on
    p = _write(tmp_path / "s.dump", HEADER.format(step=0, n=3) + "ITEM: ATOMS id type radius x y z vx vy vz\n"
               + "\n".join(rows) + "\n")
    with pytest.raises(TrajectoryError, match=r"s\.dump, frame 0 \(step 0\): the atoms of id 1 and 3 are at the "
                                              r"same position \(0\.002 0\.005 0\.005 m in the cell\)"):
        analyze(p, material=LAW, dt=1e-6, progress=False)


@pytest.mark.parametrize("bad", ["1.5", "nan", "inf", "1e300"])
def test_an_atom_id_that_is_not_an_integer_is_refused(tmp_path, bad):
    """An id is cast to an integer to sort the atoms: 1.5 would be taken as 1, NaN as some huge number."""
    rows = [f"{i + 1} 1 0.0005 1.3e-6 {0.002 * (i + 1)} 0.005 {0.004 + 0.001 * i:.3g} 0.1 0 0" for i in range(3)]
    rows[1] = bad + rows[1][1:]
    text = HEADER.format(step=0, n=3) + "ITEM: ATOMS id type radius mass x y z vx vy vz\n" + "\n".join(rows) + "\n"
    p = _write(tmp_path / "id.dump", text)
    with pytest.raises(TrajectoryError, match=r"id\.dump, frame 0 \(step 0\): atom ids must be integers; atom line 2 "):
        analyze(p, material=LAW, dt=1e-6, progress=False)


@pytest.mark.parametrize("comment, words", [
    ('Lattice="0.01 0 0 0 0.01 0 0 0 0.01" Properties=species:S:1:pos:Q:3 Step=0', "the type of 'pos' is 'Q'"),
    ('Lattice="0.01 0 0 0 0.01 0 0 0 0.01" Properties=species:S:1:pos:R:0:velo:R:3', "count of 'pos' must be at least 1"),
    ('Lattice="0.01 0 0 0 0.01 0 0 0 0.01" Properties=species:S:1:pos:R:3:velo:R:3 Step=x', "Step= must be an integer"),
    ('Lattice="0.01 0 0 0 0.01 0 0 0 0.01" Properties=species:S:1:pos:R:3:velo:R:3 Step=1.5', "Step= must be an integer"),
])
def test_an_extended_xyz_header_with_an_unknown_type_a_zero_count_or_a_step_that_is_not_an_integer_is_refused(
        tmp_path, comment, words):
    text = f"2\n{comment}\nA 0.002 0.005 0.005 0.1 0 0\nA 0.006 0.005 0.005 -0.1 0 0\n"
    p = _write(tmp_path / "h.xyz", text)
    with pytest.raises(TrajectoryError, match="h\\.xyz, frame 0.*" + words.replace("(", "\\(").replace("'", ".")):
        list(read_frames(p))


def test_a_gz_that_is_not_gzip_or_is_cut_short_is_refused_naming_the_file(tmp_path):
    import gzip

    p = _write(tmp_path / "a.dump.gz", "ITEM: TIMESTEP\n0\n")  # a text file with a .gz name
    with pytest.raises(TrajectoryError, match=r"a\.dump\.gz: not a readable gzip file"):
        list(read_frames(p))
    whole = gzip.compress(("".join(_frame(10 * k, 200) for k in range(40))).encode())
    cut = tmp_path / "b.dump.gz"
    cut.write_bytes(whole[: len(whole) // 2])
    with pytest.raises(TrajectoryError, match=r"b\.dump\.gz, frame \d+: (the gzip data cannot be read|truncated)"):
        list(read_frames(cut))
    good = tmp_path / "c.dump.gz"
    good.write_bytes(whole)
    assert len(list(read_frames(good))) == 40


def test_box_that_does_not_match_the_case(tmp_path):
    case = _case(n=3, phi=0.01)
    p = _write(tmp_path / "c.dump", _frame(0, 3))
    with pytest.raises(TrajectoryError, match="does not match the case"):
        analyze(p, case=case, progress=False)


def test_no_time_and_no_dt_asks_for_dt(tmp_path):
    p = _write(tmp_path / "d.dump", _frame(0, 3) + _frame(10, 3))
    with pytest.raises(TrajectoryError, match="give dt"):
        analyze(p, material=LAW, progress=False)


@pytest.mark.parametrize("given, match", [({"dt": -1e-6}, r"dt = -1e-06 is out of range: must be > 0 \[s\]"),
                                          ({"dt": 0.0}, r"dt = 0 is out of range"),
                                          ({"material": {**LAW, "d": 0.0}}, r"d = 0 is out of range"),
                                          ({"material": {**LAW, "d": -1e-3}}, r"d = -0.001 is out of range"),
                                          ({"material": {**LAW, "rho": 0.0}}, r"rho = 0 is out of range")])
def test_a_time_step_size_or_density_out_of_range_is_refused_though_the_file_could_do_without(tmp_path, given,
                                                                                           match):
    """The frames carry times and sizes, so dt and d are not needed here; given out of range they are still
    refused (d = 0 was taken as 'not given', a negative dt ignored)."""
    p = _write(tmp_path / "g.dump", _frame(0, 3).replace("ITEM: TIMESTEP", "ITEM: TIME\n0.0\nITEM: TIMESTEP"))
    kw = {"material": LAW, **given}
    with pytest.raises(ParameterError, match=match):
        analyze(p, progress=False, **kw)


@pytest.mark.parametrize("ts", ["0", "-1e-6", "nan"])
def test_a_log_timestep_that_is_not_a_finite_positive_number_is_refused(tmp_path, ts):
    p = _write(tmp_path / "d.dump", _frame(0, 3) + _frame(10, 3))
    log = _write(tmp_path / "log.lammps", f"units si\ntimestep {ts}\nStep Temp\n0 1\n10 1\nLoop time of 1\n")
    with pytest.raises(ParameterError, match=r"the LAMMPS log's timestep = .* is out of range: must be a finite "
                                             r"number > 0"):
        analyze(p, material=LAW, log=log, progress=False)


@pytest.mark.parametrize("given, match", [({"t_from": math.nan}, r"t_from = nan is out of range: must be a finite time"),
                                          ({"t_to": math.inf}, r"t_to = inf is out of range: must be a finite time"),
                                          ({"material": {**LAW, "k": "stiff"}}, r"material: k = 'stiff' must be a number"),
                                          ({"material": {**LAW, "e": [0.9, 0.8]}},
                                           r"material: e = \[0.9, 0.8\] must be a number"),
                                          ({"tolerance": "0.1"}, r"tolerance = '0.1' must be a number"),
                                          ({"t_from": "0"}, r"t_from = '0' must be a number"),
                                          ({"dt": True}, r"dt = True must be a number"),
                                          ({"units": 3}, r"units = 3 must be one of the names"),
                                          ({"units": "lj", "scales": {"length": "a", "mass": 1.0, "time": 1.0}},
                                           r"length scale = 'a' must be a number"),
                                          ({"material": {**LAW, "clip_attractive": "no"}},
                                           r"clip_attractive = 'no' must be True or False")])
def test_a_window_bound_contact_law_or_clip_flag_of_the_wrong_kind_is_refused_naming_it(tmp_path, given, match):
    p = _write(tmp_path / "g.dump", _frame(0, 3) + _frame(10, 3))
    kw = {"material": LAW, "dt": 1e-6, **given}
    with pytest.raises(ParameterError, match=match):
        analyze(p, progress=False, **kw)


def test_a_material_key_given_twice_is_refused(tmp_path, capsys):
    p = _write(tmp_path / "g.dump", _frame(0, 3) + _frame(10, 3))
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--dt", "1e-6", "--quiet",
                 "--material", "k=1e3,e=0.9,mu=0,rho=2500,rho=3000"]) == 2
    assert "sskt: error: --material: rho is given twice" in capsys.readouterr().err


def test_contact_law_never_guessed(tmp_path):
    p = _write(tmp_path / "d.dump", _frame(0, 3))
    with pytest.raises(ValueError, match="contact law's parameters are not given: k, mu"):
        analyze(p, material={"e": 0.9, "rho": RHO}, dt=1e-6, progress=False)
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--dt", "1e-6"]) == 2
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--material", "k=1e3,e=0.9"]) == 2


def test_cli_writes_series_summary_and_comparison(tmp_path, capsys):
    L = 0.01
    rng = np.random.default_rng(3)
    frames = [_S(_pair(2e-6, L), rng.normal(0, 0.05, (3, 3)), [L] * 3, t=k * 1e-4) for k in range(8)]
    p = _dump(tmp_path / "a.xyz", frames, fmt="xyz")
    out = tmp_path / "out"
    assert main(["analyze", str(p), "--out", str(out), "--material", "k=1e3,e=0.9,mu=0,rho=2500", "--quiet"]) == 0
    for name in ("series.csv", "summary.json", "comparison.csv", "comparison.md", "comparison.json", "comparison.png"):
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    assert s["provenance"]["sskt"] and s["input"]["frames"] == 8
    assert "too few to detect a steady state" in s["window"]["note"] and s["window"]["n_samples"] == 8
    assert s["window"]["chosen"] == "not detected (MSER on T_k)"
    rows = json.loads((out / "comparison.json").read_text())["rows"]
    assert {r["model"] for r in rows} >= {"classical", "sskt", "sskt-corrected", "berzi-jenkins"}
    r = next(r for r in rows if r["model"] == "classical" and r["quantity"] == "p_kin")
    assert math.isfinite(r["rel_err_percent"])
    assert "| sskt | T_e [m^2/s^2] |" in capsys.readouterr().out
    assert main(["analyze", str(p), "--out", str(p), "--material", "k=1e3,e=0.9,mu=0,rho=2500"]) == 2


def test_cli_prints_no_nan_for_a_window_too_short_for_an_error_bar(tmp_path, capsys):
    L = 0.01
    rng = np.random.default_rng(3)
    frames = [_S(_pair(2e-6, L), rng.normal(0, 0.05, (3, 3)), [L] * 3, t=k * 1e-4) for k in range(8)]
    p = _dump(tmp_path / "a.xyz", frames, fmt="xyz")
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--material", "k=1e3,e=0.9,mu=0,rho=2500",
                 "--t-to", "0", "--quiet"]) == 0
    out, err = capsys.readouterr()
    head = out.splitlines()[1]
    assert "T_k = " in head and "nan" not in head
    assert "no error bar" in err


# ------------------------------------------------------------------------------------------ shear rate, given
def _sheared_gas(path, rate, times, L=0.01, n=200, seed=5):
    """Frames of a gas streaming as v_x = γ̇ (y − L/2) in a cell whose tilt is the Lees–Edwards offset γ̇ L t mod L."""
    rng = np.random.default_rng(seed)
    with open(path, "w") as fh:
        for k, t in enumerate(times):
            x = rng.uniform(0.05, 0.95, (n, 3)) * L
            v = rng.normal(0.0, 0.01, (n, 3))
            v[:, 0] += rate * (x[:, 1] - L / 2)
            write_lammps_dump(fh, 10 * k, _S(x, v, [L] * 3, t=t, radius=0.1 * D), shear_rate=rate,
                              offset=(rate * L * t) % L)
    return path


def test_x_velocities_that_are_peculiar_already_are_named_in_a_note(tmp_path, capsys):
    """A sheared cell whose frames hold peculiar x velocities (no streaming) reads a flat profile: the summary
    and the command line say so, since T_k then holds the imposed streaming; a gas that streams gets no note."""
    rate, dt, L, n = 50.0, 1e-3, 0.01, 400
    times = [k * dt for k in range(12)]
    streaming = analyze(_sheared_gas(tmp_path / "s.dump", rate, times, n=n), material=LAW, progress=False)
    assert streaming.summary["shear"]["profile"]["linear"]
    assert "note" not in streaming.summary["shear"]
    rng = np.random.default_rng(9)
    with open(tmp_path / "p.dump", "w") as fh:
        for k, t in enumerate(times):
            x = rng.uniform(0.05, 0.95, (n, 3)) * L
            v = rng.normal(0.0, 0.01, (n, 3))  # peculiar: no γ̇ (y − L/2) in v_x
            write_lammps_dump(fh, 10 * k, _S(x, v, [L] * 3, t=t, radius=0.1 * D), shear_rate=rate,
                              offset=(rate * L * t) % L)
    flat = analyze(tmp_path / "p.dump", material=LAW, progress=False)
    assert flat.summary["shear"]["shear_rate"] == pytest.approx(rate, rel=1e-9)
    assert not flat.summary["shear"]["profile"]["linear"]
    assert "peculiar already" in flat.summary["shear"]["note"]
    assert main(["analyze", str(tmp_path / "p.dump"), "--out", str(tmp_path / "o"), "--material",
                 "k=1e3,e=0.9,mu=0,rho=2500", "--quiet"]) == 0
    assert "sskt: note: the velocity profile is not the imposed" in capsys.readouterr().err


def test_a_given_shear_rate_that_is_an_alias_of_the_tilt_change_is_refused(tmp_path):
    """The tilt's change Δxy allows the rates (Δxy + n L_x)/(L_y Δt): a given rate one alias away (here
    γ̇ + 1000 1/s) must not be taken for the box's, which would put the streaming into T_k."""
    rate, dt = 5.0, 1e-3
    p = _sheared_gas(tmp_path / "s.dump", rate, [k * dt for k in range(4)])
    right = analyze(p, material=LAW, shear_rate=rate, progress=False)
    box = analyze(p, material=LAW, progress=False)
    np.testing.assert_allclose(right.series["T_k"], box.series["T_k"], rtol=1e-9)
    with pytest.raises(TrajectoryError, match=r"frame 0 \(step 0\): the box tilt changes at a shear rate of 5 1/s.*"
                                              r"given shear rate is 1005 1/s"):
        analyze(p, material=LAW, shear_rate=rate + 1.0 / dt, progress=False)


def test_a_negative_shear_rate_is_taken_where_the_tilt_decreases_and_refused_where_it_grows(tmp_path):
    dt = 1e-3
    neg = _sheared_gas(tmp_path / "n.dump", -5.0, [k * dt for k in range(4)])
    box = analyze(neg, material=LAW, progress=False)
    assert box.summary["shear"]["shear_rate"] == pytest.approx(-5.0, rel=1e-9)
    given = analyze(neg, material=LAW, shear_rate=-5.0, progress=False)
    assert given.summary["shear"]["source"] == "given"
    np.testing.assert_allclose(given.series["T_k"], box.series["T_k"], rtol=1e-9)
    pos = _sheared_gas(tmp_path / "p.dump", 5.0, [k * dt for k in range(4)])
    with pytest.raises(TrajectoryError, match="shear rate of 5 1/s.*given shear rate is -5 1/s"):
        analyze(pos, material=LAW, shear_rate=-5.0, progress=False)


def test_a_shear_rate_given_for_a_box_that_never_tilts_is_refused(tmp_path):
    """Frames 2 s apart in an orthogonal box: γ̇ = 0.5 1/s would move the tilt by exactly L_x, an alias of no
    change at all, but a tilt that is 0 in every frame is an unsheared box."""
    L = 0.01
    rng = np.random.default_rng(4)
    frames = [_S(rng.uniform(0.1, 0.9, (50, 3)) * L, rng.normal(0, 0.01, (50, 3)), [L] * 3, t=2.0 * k,
                 radius=0.1 * D) for k in range(3)]
    p = _dump(tmp_path / "o.dump", frames)
    with pytest.raises(TrajectoryError, match=r"frame 0 \(step 0\): the box tilt xy is 0 here and in .*frame 1 "
                                              r"\(step 10\): the tilt never changes.*given shear rate is 0.5 1/s"):
        analyze(p, material=LAW, shear_rate=0.5, progress=False)
    assert analyze(p, material=LAW, shear_rate=0.0, progress=False).summary["shear"]["shear_rate"] == 0.0


def test_a_given_diameter_is_checked_to_the_printed_digits_of_the_file(tmp_path):
    """A dump that prints d = 1.0000049 mm as 0.001 (``%g``, 6 digits) agrees with the d given to 0.1 %, as a
    given rho with the masses; a d 1 % off is refused naming both."""
    L, n, dd = 0.01, 27, 1.0000049e-3
    g = (np.indices((3, 3, 3)).reshape(3, -1).T + 0.5) * (L / 3)
    p = tmp_path / "g.dump"
    with open(p, "w") as fh:
        for k in range(3):
            fh.write(f"ITEM: TIMESTEP\n{k}\nITEM: TIME\n{k * 1e-3}\nITEM: NUMBER OF ATOMS\n{n}\n"
                     f"ITEM: BOX BOUNDS pp pp pp\n" + f"0 {L}\n" * 3 + "ITEM: ATOMS id x y z vx vy vz diameter\n")
            fh.writelines(f"{i + 1} {x:g} {y:g} {z:g} 0.01 {-0.01 * (i % 2):g} 0 {dd:g}\n"
                          for i, (x, y, z) in enumerate(g))
    ana = analyze(p, material={**LAW, "d": dd}, progress=False)
    assert ana.summary["input"]["material"]["d"] == dd
    with pytest.raises(TrajectoryError, match=r"mean particle diameter 0.001 m differs from the given d = 0.00101 m"):
        analyze(p, material={**LAW, "d": 1.01e-3}, progress=False)


def test_a_density_that_contradicts_the_masses_in_the_file_is_refused(tmp_path):
    """The dump's masses and radii fix ρ = Σm/ΣV; a different ρ given would scale the reduced columns and
    the models' state without a word."""
    L = 0.01
    frames = [_S(_pair(2e-6, L), np.zeros((3, 3)), [L] * 3, t=k * 1e-4) for k in range(2)]
    p = _dump(tmp_path / "m.dump", frames)
    assert analyze(p, material=LAW, progress=False).summary["input"]["material"]["rho"] == pytest.approx(RHO)
    with pytest.raises(TrajectoryError, match=r"m\.dump, frame 0 \(step 0\): the masses and radii give a density "
                                              r"sum\(m\)/sum\(V\) = 2500 kg/m\^3, the given rho = 1000 kg/m\^3"):
        analyze(p, material={**LAW, "rho": 1000.0}, progress=False)
    case = case_from_dict({"material": {"d": D, "rho": 1000.0, "k": K, "e": E, "mu": 0.0},
                           "system": {"n_particles": 3, "phi": 3 * math.pi * D**3 / 6 / L**3, "seed": 1},
                           "initial": {"T_k": 1e-2}, "run": {"duration": 1e-3}})
    with pytest.raises(TrajectoryError, match="the case's rho = 1000 kg/m"):
        analyze(p, case=case, progress=False)


def test_a_two_dimensional_run_is_refused(tmp_path):
    """LAMMPS ``dimension 2`` writes z and v_z unchanged (0): measured as 3-D, T_k would be 2/3 of the discs'."""
    L = 0.01
    rng = np.random.default_rng(2)
    x = rng.uniform(0.1, 0.9, (20, 3)) * L
    x[:, 2] = 0.5 * L
    v = rng.normal(0, 0.01, (20, 3))
    v[:, 2] = 0.0
    p = _dump(tmp_path / "2d.dump", [_S(x, v, [L] * 3, radius=0.1 * D)])
    with pytest.raises(TrajectoryError, match=r"2d\.dump, frame 0 \(step 0\): every particle has the same z and "
                                              r"v_z = 0: a two-dimensional run"):
        analyze(p, material=LAW, progress=False)
    v[:, 2] = rng.normal(0, 0.01, 20)
    p3 = _dump(tmp_path / "3d.dump", [_S(x, v, [L] * 3, radius=0.1 * D)])
    log = _write(tmp_path / "log.lammps", "units si\ndimension 2\nStep Temp\n0 1.0\nLoop time of 0.1\n")
    with pytest.raises(TrajectoryError, match=r"log\.lammps: the run is two-dimensional \('dimension 2'\)"):
        analyze(p3, material=LAW, log=log, progress=False)
    assert analyze(p3, material=LAW, progress=False).series["T_k"][0] > 0


@pytest.mark.parametrize("tilt", [0.0, 0.009])
def test_a_box_too_small_for_one_image_per_contact_is_refused(tmp_path, tilt):
    """With an edge under 2 max(r_i + r_j) a pair touches through two images, and the minimum image counts one."""
    L, r = 0.01, 0.26 * 0.01
    x = [[0.002, 0.002, 0.002], [0.007, 0.002, 0.002], [0.002, 0.007, 0.007]]
    p = _dump(tmp_path / "s.dump", [_S(x, np.zeros((3, 3)) + 0.01, [L] * 3, radius=r)], shear_rate=1.0 if tilt else 0.0,
              offset=tilt)
    with pytest.raises(TrajectoryError, match=r"s\.dump, frame 0 \(step 0\): box edge L_x = 0.01 m is shorter than "
                                              r"twice the largest contact distance, 2 max\(r_i \+ r_j\) = 0.0104 m"):
        analyze(p, material=LAW, shear_rate=1.0 if tilt else None, progress=False)
    ok = _dump(tmp_path / "ok.dump", [_S(x, np.zeros((3, 3)) + 0.01, [L] * 3, radius=0.24 * L)])
    assert analyze(ok, material=LAW, progress=False).series["n_contacts"][0] == 0


@pytest.mark.parametrize("column", ["omegay", "c_s[4]"])
def test_a_non_finite_angular_velocity_or_per_atom_stress_is_refused(tmp_path, column):
    L = 0.01
    x = _pair(2e-6, L)
    frames = [_S(x, np.zeros((3, 3)) + 0.01, [L] * 3, t=k * 1e-4, omega=np.ones((3, 3))) for k in range(2)]
    stress = " ".join(f"c_s[{k}]" for k in range(1, 7))
    text = _dump(tmp_path / "a.dump", frames).read_text().replace("vz ", f"vz {stress} ")
    lines = text.splitlines()
    for k, line in enumerate(lines):
        if line.startswith("ITEM: ATOMS"):
            names = line.split()[2:]
            for j in range(1, 4):
                w = lines[k + j].split()
                w[names.index("vz") + 1:names.index("vz") + 1] = ["0"] * 6
                lines[k + j] = " ".join(w)
    w = lines[-1].split()
    w[names.index(column)] = "nan"
    lines[-1] = " ".join(w)
    p = _write(tmp_path / "n.dump", "\n".join(lines) + "\n")
    what = "angular velocities" if column.startswith("omega") else "per-atom stresses"
    with pytest.raises(TrajectoryError, match=rf"n\.dump, frame 1 \(step 10\): non-finite {what}: the atom of id 3 "
                                              "has "):
        analyze(p, material={**LAW, "mu": 0.5}, stress_columns="c_s", progress=False)


def _atoms_text(step, t, ids, x, v, radius, L=0.01):
    """A LAMMPS dump frame with the given ids, positions, velocities and radii (masses from RHO)."""
    head = HEADER.format(step=step, n=len(ids)).replace("ITEM: TIMESTEP", f"ITEM: TIME\n{t!r}\nITEM: TIMESTEP")
    head = head.replace("0 0.01\n0 0.01\n0 0.01", f"0 {L!r}\n0 {L!r}\n0 {L!r}")
    m = RHO * 4 / 3 * math.pi * radius**3
    rows = "".join(f"{i} 1 {radius!r} {m!r} {' '.join(repr(float(c)) for c in xi)} "
                   f"{' '.join(repr(float(c)) for c in vi)}\n" for i, xi, vi in zip(ids, np.asarray(x, float),
                                                                                    np.asarray(v, float)))
    return head + "ITEM: ATOMS id type radius mass x y z vx vy vz\n" + rows


def test_contact_events_of_large_atom_ids_do_not_collide(tmp_path):
    """Pairs (1, 2³¹ + 5) and (2, 5) have the same key lo·2³¹ + hi: one's end and the other's start, one frame
    apart, would be seen as one contact going on."""
    ids = [1, 2, 5, 2**31 + 5]
    r = 0.1 * D
    far = {1: [0.002, 0.002, 0.002], 2: [0.006, 0.006, 0.006], 5: [0.006, 0.006 + 3 * r, 0.006],
           2**31 + 5: [0.002 + 3 * r, 0.002, 0.002]}
    text = ""
    for k in range(5):
        x = {i: list(p) for i, p in far.items()}
        if k in (1, 2):
            x[2**31 + 5] = [0.002 + 1.9 * r, 0.002, 0.002]  # touches 1
        elif k > 2:
            x[5] = [0.006, 0.006 + 1.9 * r, 0.006]  # touches 2
        text += _atoms_text(10 * k, k * 1e-7, ids, [x[i] for i in ids], np.full((4, 3), 1e-3), r)
    ana = analyze(_write(tmp_path / "ids.dump", text), material=LAW, t_from=0.0, progress=False)
    ev = ana.summary["events"]
    assert ev["resolved_intervals"] == 4
    assert (ev["begun"], ev["ended"]) == (2, 1)  # (1, 2³¹ + 5) begins and ends, (2, 5) begins
    assert ev["mean_contact_duration"] == pytest.approx(2e-7, rel=1e-6)
    assert list(ana.series["n_contacts"]) == [0, 1, 1, 1, 1]


def test_a_quantity_measured_as_zero_is_left_out_of_the_plot_with_the_reason(tmp_path):
    """A dilute gas whose frames see no contact: T_e, p_col and the collision rate are 0, model/DEM has no value."""
    L = 0.01
    rng = np.random.default_rng(8)
    x = np.array([[0.002, 0.002, 0.002], [0.006, 0.006, 0.006], [0.002, 0.007, 0.004]])
    frames = [_S(x + 1e-9 * k, rng.normal(0, 0.01, (3, 3)), [L] * 3, t=k * 1e-7, radius=0.1 * D) for k in range(6)]
    out = tmp_path / "out"
    assert main(["analyze", str(_dump(tmp_path / "g.dump", frames)), "--out", str(out), "--material",
                 "k=1e3,e=0.9,mu=0", "--quiet"]) == 0
    assert (out / "comparison.png").is_file()
    rows = json.loads((out / "comparison.json").read_text())["rows"]
    zero = [r for r in rows if r["quantity"] == "collision_rate"]
    assert zero and all(r["dem"] == 0.0 and "not in comparison.png" in r["note"] for r in zero)


@pytest.mark.parametrize("second", ["CPU Step Temp Press", "Step Temp Press"])
def test_a_log_whose_thermo_columns_change_between_runs_is_averaged_over_every_run(tmp_path, second):
    """Runs print their own columns (and ``thermo_style custom cpu step ...`` puts Step second): each run's
    table is read, the window's rows of all of them averaged over the columns they share."""
    L = 0.01
    frames = [_S(_pair(2e-6, L), np.zeros((3, 3)) + 0.01, [L] * 3, t=k * 1e-4) for k in range(4)]
    p = _dump(tmp_path / "a.dump", frames)
    extra = "0.5 " if second.startswith("CPU") else ""
    log = _write(tmp_path / "log.lammps", "units si\ntimestep 1e-5\nStep Temp\n0 1.0\n10 2.0\nLoop time of 1.0\n"
                 f"{second}\n{extra}10 2.0 9.0\n{extra}20 3.0 9.0\n{extra}30 4.0 9.0\nLoop time of 1.0\n")
    lg = analyze(p, material=LAW, log=log, progress=False).summary["log_thermo"]
    assert lg["rows"] == 4 and lg["mean"]["Temp"] == pytest.approx(2.5)
    assert "Press" in lg["left_out"] and "note" not in lg


def test_a_log_row_of_nan_is_left_out_of_its_column_and_said(tmp_path):
    L = 0.01
    frames = [_S(_pair(2e-6, L), np.zeros((3, 3)) + 0.01, [L] * 3, t=k * 1e-4) for k in range(4)]
    p = _dump(tmp_path / "a.dump", frames)
    log = _write(tmp_path / "log.lammps", "units si\ntimestep 1e-5\nStep Temp Press\n0 1.0 nan\n10 2.0 4.0\n"
                 "20 3.0 inf\n30 4.0 6.0\nLoop time of 1.0\n")
    lg = analyze(p, material=LAW, log=log, progress=False).summary["log_thermo"]
    assert lg["rows"] == 4 and lg["mean"]["Temp"] == pytest.approx(2.5) and lg["mean"]["Press"] == pytest.approx(5.0)
    assert lg["non_finite_rows"] == {"Press": 2}
    assert lg["note"] == "rows of nan or inf in Press (2 of 4) are left out of those columns' means"


def test_a_log_that_does_not_cover_the_window_says_so(tmp_path, capsys):
    L = 0.01
    frames = [_S(_pair(2e-6, L), np.zeros((3, 3)) + 0.01, [L] * 3, t=k * 1e-4) for k in range(4)]
    p = _dump(tmp_path / "a.dump", frames)
    log = _write(tmp_path / "log.lammps", "units si\ntimestep 1e-5\nStep Temp\n100 1.0\n200 2.0\nLoop time of 1.0\n")
    out = tmp_path / "out"
    assert main(["analyze", str(p), "--out", str(out), "--material", "k=1e3,e=0.9,mu=0", "--log", str(log),
                 "--quiet"]) == 0
    lg = json.loads((out / "summary.json").read_text())["log_thermo"]
    assert lg["rows"] == 0 and lg["mean"] == {}
    note = ("the log's thermo rows (steps 100-200 (t = 0.001 to 0.002 s)) do not cover the window 0 s <= t <= "
            "0.0003 s (steps 0-30): not averaged")
    assert lg["note"] == note
    assert note in capsys.readouterr().err


# ------------------------------------------------------------------------------------------ reader messages
def _xyz_frame(n, lines=None, comment='Lattice="0.01 0 0 0 0.01 0 0 0 0.01" Properties=species:S:1:pos:R:3:velo:R:3 '
                                      'Time=0.0'):
    rows = "".join(f"A {0.001 * (i + 1)} 0.005 {0.004 + 0.001 * i:.3g} 0.1 0 0\n" for i in range(n if lines is None
                                                                                              else lines))
    return f"{n}\n{comment}\n{rows}"


@pytest.mark.parametrize("name, text, match", [
    ("neg.dump", _frame(0, 3).replace("ATOMS\n3\n", "ATOMS\n-3\n"),
     r"neg\.dump, frame 0 \(step 0\): ITEM: NUMBER OF ATOMS is -3: an atom count cannot be negative"),
    ("neg.xyz", _xyz_frame(-2, lines=0), r"neg\.xyz, frame 0: the atom count \(line 1 of the frame\) is -2"),
    ("zero.dump", _frame(0, 0), r"zero\.dump, frame 0 \(step 0\): the frame has no atoms"),
    ("zero.xyz", _xyz_frame(0), r"zero\.xyz, frame 0: the frame has no atoms"),
    ("more.dump", _frame(0, 3).replace("ATOMS\n3\n", "ATOMS\n2\n") + _frame(10, 3),
     r"more\.dump, frame 0 \(step 0\): more atom lines than the 2 announced \(line 12: '3 1 0.0005"),
    ("more.xyz", _xyz_frame(2, lines=3) + _xyz_frame(2), r"more\.xyz, frame 0: more atom lines than the 2 announced "
                                                          r"\(line 5: 'A 0.003"),
    ("cut.dump", _frame(0, 3) + _frame(10, 3)[:-9], r"cut\.dump, frame 1 \(step 10\): line 24 \(atom line 3 of 3\) "
                                                    r"has 6 fields, the header names 9"),
    ("comma.dump", _frame(0, 3).replace("2 1 0.0005 0.002 0.005 0.005 0.1 0 0", "2,1,0.0005,0.002,0.005,0.005,0.1,0,0"),
     r"comma\.dump, frame 0 \(step 0\): line 11 \(atom line 2 of 3\) has 1 fields, the header names 9 \(fields are "
     r"separated by spaces, this line by ','\)"),
    ("cut.xyz", _xyz_frame(3)[:-6], r"cut\.xyz, frame 0: line 5 \(atom line 3 of 3\) has 5 fields, the header names 7"),
    ("word.dump", _frame(0, 3).replace("0.1 0 0\n3 1", "0.1 0 zero\n3 1"),
     r"word\.dump, frame 0 \(step 0\): line 11 \(atom line 2 of 3\): field 'zero' is not a number"),
    ("twice.dump", _frame(0, 3, cols="id type radius x y z vx vy vx"),
     r"twice\.dump, frame 0 \(step 0\): 'ITEM: ATOMS' names the column 'vx' twice \(id type radius x y z vx vy vx\)"),
    ("twice.xyz", _xyz_frame(2, comment='Lattice="0.01 0 0 0 0.01 0 0 0 0.01" '
                                        'Properties=species:S:1:pos:R:3:vx:R:1:vx:R:1:vz:R:1 Time=0.0'),
     r"twice\.xyz, frame 0: Properties=species:S:1:pos:R:3:vx:R:1:vx:R:1:vz:R:1 names the column 'vx' twice"),
    ("nan.dump", _frame(0, 3).replace("ITEM: TIMESTEP", "ITEM: TIME\nnan\nITEM: TIMESTEP"),
     r"nan\.dump, frame 0: ITEM: TIME is nan: a frame's time must be a finite number"),
    ("inf.xyz", _xyz_frame(2).replace("Time=0.0", "Time=inf Step=3"),
     r"inf\.xyz, frame 0 \(step 3\): Time= is inf: a frame's time must be a finite number"),
    ("head.dump", HEADER.format(step=0, n=3) + "ITEM: ATOMS id type radius x y z vx vy vz\n",
     r"head\.dump, frame 0 \(step 0\): truncated frame, 0 of 3 atom lines"),
    ("general.dump", _frame(0, 3).replace("BOX BOUNDS pp pp pp\n0 0.01\n0 0.01\n0 0.01",
                                          "BOX BOUNDS abc origin pp pp pp\n0.01 0 0 0\n0 0.01 0 0\n0 0 0.01 0"),
     r"general\.dump, frame 0 \(step 0\): a general triclinic box .* is not supported"),
])
def test_a_bad_count_or_atom_line_is_named_with_its_file_frame_and_line(tmp_path, name, text, match):
    with pytest.raises(TrajectoryError, match=match):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no numpy warning on the way
            list(read_frames(_write(tmp_path / name, text)))


def test_a_leading_blank_line_is_skipped(tmp_path):
    frames = list(read_frames(_write(tmp_path / "b.dump", "\n  \n" + _frame(0, 3) + _frame(10, 3))))
    assert [f.step for f in frames] == [0, 10]


def test_a_byte_order_mark_before_the_first_line_is_skipped(tmp_path):
    """Editors on Windows write a UTF-8 byte-order mark before the first line (with CRLF line ends)."""
    bom = b"\xef\xbb\xbf"
    for name, text in [("b.dump", _frame(0, 3) + _frame(10, 3)),
                       ("b.xyz", _xyz_frame(3) + _xyz_frame(3).replace("Time=0.0", "Time=1.0"))]:
        p = tmp_path / name
        p.write_bytes(bom + text.replace("\n", "\r\n").encode())
        assert len(list(read_frames(p))) == 2
    log = tmp_path / "log.lammps"
    log.write_bytes(bom + b"units cgs\nStep Temp\n0 1\n10 1\nLoop time of 1\n")
    p = _write(tmp_path / "c.dump", _frame(0, 3) + _frame(10, 3))
    with pytest.raises(ParameterError, match="in LAMMPS units 'cgs' but units = 'si' was given"):
        analyze(p, material=LAW, log=log, dt=1e-6, progress=False)


def test_xyz_scalar_properties_are_read_whatever_their_case(tmp_path):
    """OVITO names its per-particle properties with a capital (Radius, Mass); they are the columns radius, mass."""
    comment = ('Lattice="0.01 0 0 0 0.01 0 0 0 0.01" Properties=species:S:1:pos:R:3:velo:R:3:Radius:R:1:Mass:R:1 '
               'Time=0.0')
    rows = "".join(f"A {0.002 * (i + 1)} 0.005 {0.004 + 0.001 * i:.3g} 0.1 0 0.01 0.0005 2e-6\n" for i in range(3))
    p = _write(tmp_path / "o.xyz", f"3\n{comment}\n{rows}")
    (frame,) = read_frames(p)
    assert frame.columns["radius"].tolist() == [0.0005] * 3 and frame.columns["mass"].tolist() == [2e-6] * 3
    twice = comment.replace(":Mass:R:1", ":radius:R:1")
    p = _write(tmp_path / "t.xyz", f"3\n{twice}\n{rows}")
    with pytest.raises(TrajectoryError, match="radius"):
        list(read_frames(p))


def test_an_xyz_frame_without_time_or_step_says_so_though_dt_is_given(tmp_path):
    comment = 'Lattice="0.01 0 0 0 0.01 0 0 0 0.01" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1 Timestep=5'
    rows = "".join(f"A {0.002 * (i + 1)} 0.005 {0.004 + 0.001 * i:.3g} 0.1 0 0.01 0.0005\n" for i in range(3))
    p = _write(tmp_path / "n.xyz", f"3\n{comment}\n{rows}")
    with pytest.raises(TrajectoryError, match=r"n\.xyz, frame 0: the frame has neither a time nor a time step \(Time= "
                                              r"or Step=.*its time is unknown \(it has timestep=: only Step="):
        analyze(p, material=LAW, dt=1e-6, progress=False)


def test_the_progress_of_a_gz_counts_compressed_bytes(tmp_path):
    import gzip

    p = tmp_path / "a.dump.gz"
    p.write_bytes(gzip.compress(("".join(_frame(10 * k, 200) for k in range(20))).encode()))
    seen = []
    assert len(list(read_frames(p, progress=seen.append))) == 20
    assert seen == sorted(seen) and 0 < seen[-1] <= p.stat().st_size


@pytest.mark.parametrize("fmt", ["lammps", "xyz"])
@pytest.mark.parametrize("cut", ["mid-line", "line-end", "header", "gz"])
def test_an_incomplete_last_frame_is_refused_or_left_out_as_asked(tmp_path, capsys, fmt, cut):
    """A file that ends inside its last frame (a killed run): refused with a hint, or, with
    drop_incomplete_last (--drop-incomplete-last), its complete frames analysed and the cut frame named."""
    import gzip

    rng = np.random.default_rng(3)
    L, n = 0.01, 200
    g = (np.indices((6, 6, 6)).reshape(3, -1).T[:n] + 0.5) * (L / 6)
    whole = _dump(tmp_path / "w", [_S(g, rng.normal(0.0, 0.01, (n, 3)), [L] * 3, t=k * 1e-3) for k in range(7)],
                  fmt=fmt).read_bytes()
    frame = len(whole) // 7
    keep = {"mid-line": 6 * frame + frame // 2 + 7, "line-end": whole.rindex(b"\n", 0, 6 * frame + frame // 2) + 1,
            "header": 6 * frame + 20, "gz": len(whole)}[cut]
    data = whole[:keep]
    name = "cut.dump" if fmt == "lammps" else "cut.xyz"
    if cut == "gz":
        z = gzip.compress(whole)
        data, name = z[: len(z) - 40], name + ".gz"
    p = tmp_path / name
    p.write_bytes(data)
    with pytest.raises(TrajectoryError, match=r"frame 6.*truncated.*--drop-incomplete-last"):
        analyze(p, material=LAW, progress=False)
    ana = analyze(p, material=LAW, drop_incomplete_last=True, progress=False)
    full = analyze(tmp_path / "w", material=LAW, fmt=fmt, t_from=0.0, t_to=5e-3, progress=False)
    assert ana.summary["input"]["frames"] == 6 and len(ana.series) == 6
    assert ana.summary["input"]["incomplete_last_frame"].startswith(f"{p}, frame 6")
    assert "6 complete frames read; the last frame of the file is incomplete" in ana.summary["input"]["frames_note"]
    assert np.array_equal(ana.series["T_k"], full.series["T_k"][:6])
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--material", "k=1e3,e=0.9,mu=0,rho=2500",
                 "--quiet"]) == 2
    assert "--drop-incomplete-last" in capsys.readouterr().err
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--material", "k=1e3,e=0.9,mu=0,rho=2500",
                 "--drop-incomplete-last", "--quiet"]) == 0
    cap = capsys.readouterr()
    assert "6 frames of 200 particles, the last frame of the file incomplete and left out" in cap.out
    assert "sskt: note: 6 complete frames read; the last frame of the file is incomplete" in cap.err


def test_an_incomplete_frame_before_the_last_is_refused_even_when_the_last_may_be_dropped(tmp_path):
    p = _write(tmp_path / "mid.dump", _frame(0, 3) + _frame(10, 3, drop=1) + _frame(20, 3))
    with pytest.raises(TrajectoryError, match=r"frame 1 \(step 10\): fewer atom lines than the 3"):
        analyze(p, material=LAW, dt=1e-4, drop_incomplete_last=True, progress=False)
    p = _write(tmp_path / "word.dump", _frame(0, 3) + _frame(10, 3).replace("0.1 0 0\n3 1", "0.1 0 zero\n3 1"))
    with pytest.raises(TrajectoryError, match=r"field 'zero' is not a number"):
        analyze(p, material=LAW, dt=1e-4, drop_incomplete_last=True, progress=False)


@pytest.mark.parametrize("name, text", [("neg.dump", _frame(0, 3) + _frame(-1000, 3)),
                                        ("neg.xyz", _xyz_frame(3, comment='Lattice="0.01 0 0 0 0.01 0 0 0 0.01" '
                                                                          'Properties=species:S:1:pos:R:3:velo:R:3 '
                                                                          'Step=-5'))])
def test_a_negative_time_step_is_refused(tmp_path, name, text):
    p = _write(tmp_path / name, text)
    with pytest.raises(TrajectoryError, match=r"is -(1000|5): a time step must be an integer >= 0"):
        list(read_frames(p))


def test_frames_unevenly_spaced_in_time_are_refused_naming_where_the_spacing_changes(tmp_path, capsys):
    """Steps 0, 1000, 2000, 5000, 20000: block averages (and MSER) weigh every frame alike, so the window is
    refused, naming the frames where the spacing changes and the longest evenly spaced stretch; a window given
    over evenly spaced frames is analysed."""
    p = _write(tmp_path / "u.dump", "".join(_frame(s, 3) for s in (0, 1000, 2000, 5000, 20000)))
    with pytest.raises(TrajectoryError, match=r"not evenly spaced in time: the spacing changes at frame 2 \(step 2000, "
                                              r"t = 0.2 s\): 0.1 s before, 0.3 s after; frame 3 \(step 5000.*"
                                              r"--t-from 0\.0 --t-to 0\.2 \(3 frames\)"):
        analyze(p, material=LAW, dt=1e-4, progress=False)
    with pytest.raises(TrajectoryError, match=r"the frames of the window 0.2 s <= t <= 2 s are not evenly spaced"):
        analyze(p, material=LAW, dt=1e-4, t_from=0.15, progress=False)
    ana = analyze(p, material=LAW, dt=1e-4, t_from=0.0, t_to=0.2, progress=False)
    assert ana.summary["window"]["n_samples"] == 3
    assert main(["analyze", str(p), "--out", str(tmp_path / "o"), "--material", "k=1e3,e=0.9,mu=0,rho=2500",
                 "--dt", "1e-4", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sskt: error:") and "--t-from" in err[0]


def test_a_slow_drift_of_the_frame_spacing_is_refused_and_printed_times_within_the_tolerance_are_not(tmp_path):
    """Spacing that grows by 0.3 % a frame (fix dt/reset) adds up past 1 %; times printed to 6 digits, which
    scatter the spacing by less, pass."""
    times, dtf = [0.0], 1e-3
    for _ in range(30):
        times.append(times[-1] + dtf)
        dtf *= 1.003
    text = "".join(_frame(k, 3).replace("ITEM: TIMESTEP", f"ITEM: TIME\n{tk:.12g}\nITEM: TIMESTEP")
                   for k, tk in enumerate(times))
    with pytest.raises(TrajectoryError, match="not evenly spaced in time"):
        analyze(_write(tmp_path / "drift.dump", text), material=LAW, progress=False)
    text = "".join(_frame(k, 3).replace("ITEM: TIMESTEP", f"ITEM: TIME\n{0.3 + k / 3e3:.6g}\nITEM: TIMESTEP")
                   for k in range(30))
    ana = analyze(_write(tmp_path / "printed.dump", text), material=LAW, progress=False)
    assert ana.summary["input"]["frames"] == 30


def _two_run_log(path, first="timestep 1e-5", second="timestep 5e-6", between=""):
    return _write(path, f"units si\n{first}\nrun 2000\nStep Temp\n0 1\n1000 1\n2000 1\nLoop time of 1\n{between}"
                        f"{second}\nrun 2000\nStep Temp\n2000 1\n3000 2\n4000 2\nLoop time of 1\n")


def test_each_timestep_command_of_a_log_sets_the_times_of_the_steps_after_it(tmp_path):
    """timestep 1e-5 for steps 0-2000, then 5e-6 for 2000-4000: the frames' times are LAMMPS' elapsed times
    (0.02 s at step 2000, 0.03 s at step 4000), and the log's rows are averaged over the window by them."""
    p = _write(tmp_path / "d.dump", "".join(_frame(s, 3) for s in (0, 1000, 2000, 2500, 3000, 3500, 4000)))
    log = _two_run_log(tmp_path / "log.lammps")
    ana = analyze(p, material=LAW, log=log, t_from=0.02, progress=False)
    assert np.allclose(ana.series["t"], [0.0, 0.01, 0.02, 0.0225, 0.025, 0.0275, 0.03], rtol=1e-12, atol=0)
    assert ana.summary["window"]["n_samples"] == 5
    lt = ana.summary["log_thermo"]
    assert lt["rows"] == 3 and lt["mean"]["Temp"] == pytest.approx(5 / 3)
    with pytest.raises(TrajectoryError, match=r"spacing changes at frame 2 \(step 2000, t = 0.02 s\): 0.01 s before, "
                                              r"0.0025 s after"):
        analyze(p, material=LAW, log=log, progress=False)


def test_a_log_that_changes_the_timestep_and_resets_the_step_counter_is_refused(tmp_path):
    p = _write(tmp_path / "d.dump", "".join(_frame(s, 3) for s in (0, 1000, 2000)))
    log = _two_run_log(tmp_path / "log.lammps", between="reset_timestep 0\n")
    with pytest.raises(ParameterError, match=r"changes the time step between runs \(timestep 1e-05, 5e-06\) and "
                                             r"resets the step counter.*dump_modify"):
        analyze(p, material=LAW, log=log, progress=False)
    same = _two_run_log(tmp_path / "same.lammps", second="timestep 1e-5", between="reset_timestep 0\n")
    assert analyze(p, material=LAW, log=same, progress=False).series["t"][-1] == pytest.approx(0.02)


def test_frames_before_a_log_s_first_timestep_command_have_no_known_time(tmp_path):
    """A run before the first timestep command used a time step the log does not give (LAMMPS' default, or a
    restart file's): its frames are refused, the later ones timed from that command on."""
    log = _two_run_log(tmp_path / "log.lammps", first="")
    with pytest.raises(TrajectoryError, match=r"frame 0 \(step 0\): the LAMMPS log's first timestep command comes "
                                              r"after a run, at step 2000"):
        analyze(_write(tmp_path / "a.dump", "".join(_frame(s, 3) for s in (0, 1000, 2000))), material=LAW, log=log,
                progress=False)
    late = analyze(_write(tmp_path / "b.dump", "".join(_frame(s, 3) for s in (2000, 3000, 4000))), material=LAW,
                   log=log, progress=False)
    assert np.allclose(late.series["t"], [2000 * 5e-6, 3000 * 5e-6, 4000 * 5e-6], rtol=1e-12, atol=0)
