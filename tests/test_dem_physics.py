"""Whole-system checks: energy conservation, neighbour list = brute force, identities, limits, Haff's law.

Quick sizes (N ~ 500–2000). Tolerances come from the issue; the engine is never tuned toward a
theory: where the paper's relations fail (conventions §11) the slow tests report, not assert.
"""

import math

import numpy as np
import pytest

from sskt import Material
from sskt.dem import case_from_dict, initial_state, run
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine, set_threads
from sskt.dem.engine.partition import brute_force_contacts
from sskt.dem.engine.simulate import PRUNE_STEPS
from sskt.theory.scales import T_k_for_tc_over_tf
from sskt.dem.engine.state import State

D, RHO, K = 1e-3, 2500.0, 1e3


def make_case(n=1000, phi=0.3, e=1.0, tc_over_tf=0.05, duration_tf=5.0, samples=100, seed=1, **run):
    mat = Material(d=D, rho=RHO, k=K, e=e)
    T = T_k_for_tc_over_tf(mat, phi, tc_over_tf)
    t_f = mat.contact_time / tc_over_tf
    data = {
        "material": {"d": D, "rho": RHO, "k": K, "e": e},
        "system": {"n_particles": n, "phi": phi, "seed": seed},
        "initial": {"T_k": T},
        "run": {"duration": duration_tf * t_f, "sample_every": duration_tf * t_f / samples, **run},
    }
    return case_from_dict(data)


def test_elastic_energy_conserved_over_1e4_steps():
    case = make_case(n=500, phi=0.3, e=1.0, tc_over_tf=0.1, duration_tf=1.0)
    case = case_from_dict({**case.to_dict(), "run": {"duration": 10_000 * case.dt, "sample_every_steps": 50}})
    assert case.n_steps == 10_000
    res = run(case, progress=False)
    s = res.series
    E = s["E_kin"] + s["E_el"]
    assert s["n_contacts"][1:].mean() > 5  # contacts are actually happening
    assert np.max(np.abs(E / E[0] - 1.0)) < 1e-4
    # T_g = T_k + T_e/3 is the same conserved quantity (conventions §4)
    assert np.allclose(s["T_g"], s["T_g"][0], rtol=1e-4)


@pytest.mark.parametrize("seed,n,L_over_d,min_pairs", [(0, 400, 8.0, 50), (1, 400, 8.0, 50), (2, 400, 8.0, 50),
                                                   (3, 24, 2.6, 8)])  # the last: < 3 cells per side
def test_neighbour_list_contacts_equal_brute_force(seed, n, L_over_d, min_pairs):
    rng = np.random.default_rng(seed)
    L = L_over_d * D
    x = rng.uniform(0, L, size=(n, 3))  # random (overlapping) configuration
    radius = rng.uniform(0.35, 0.5, size=n) * D  # polydisperse on purpose
    v = rng.normal(size=(n, 3)) * 0.05
    mass = RHO * 4.0 / 3.0 * np.pi * radius**3
    st = State(x=x, v=v, radius=radius, mass=mass, box=np.full(3, L))
    mat = Material(d=D, rho=RHO, k=K, e=0.9)
    eng = Engine(st, ContactParams.from_material(mat), dt=mat.contact_time / 50, skin=0.1 * D)
    assert eng.use_cells == (L_over_d > 3.3)
    for _ in range(6):
        ij, _ = eng.contacts()
        got = {tuple(sorted(p)) for p in eng.ids[ij].tolist()}
        ref_pairs = brute_force_contacts(eng.x, eng.radius, eng.box)
        want = {tuple(sorted(p)) for p in eng.ids[ref_pairs].tolist()}
        assert got == want
        assert len(want) > min_pairs
        # Newton's third law: the pair forces sum to zero (momentum is conserved)
        assert np.abs(eng.f.sum(axis=0)).max() < 1e-12 * np.abs(eng.f).sum()
        eng.advance(7)
    assert eng.n_rebuilds > 1


@pytest.mark.parametrize("seed,n,L_over_d", [(0, 300, 3.4), (1, 500, 4.5), (2, 2000, 9.0), (3, 60, 2.6)])
def test_half_list_lists_every_pair_within_the_cutoff_exactly_once(seed, n, L_over_d):
    """The half list (3, 4 and 8 cells per side; and the brute-force path below 3) against an O(N²)
    search over all periodic pairs: each pair within r_i + r_j + skin once, in the row of the later
    particle (backward stencil, or j < i for the brute-force list) except across the periodic seams."""
    rng = np.random.default_rng(seed)
    L = L_over_d * D
    x = rng.uniform(0, L, size=(n, 3))
    radius = rng.uniform(0.35, 0.5, size=n) * D
    mass = RHO * 4.0 / 3.0 * np.pi * radius**3
    st = State(x=x, v=np.zeros((n, 3)), radius=radius, mass=mass, box=np.full(3, L))
    mat = Material(d=D, rho=RHO, k=K, e=0.9)
    skin = 0.1 * D
    eng = Engine(st, ContactParams.from_material(mat), dt=mat.contact_time / 50, skin=skin)
    off, nbj = eng.neighbors()
    rows = np.repeat(np.arange(n), np.diff(off))
    assert np.array_equal(eng.rowid[: off[-1]], rows)
    pairs = [(min(i, j), max(i, j)) for i, j in zip(rows.tolist(), nbj.tolist())]
    assert len(pairs) == len(set(pairs)), "a pair is listed twice"
    d = eng.x[:, None, :] - eng.x[None, :, :]
    d -= eng.box * np.rint(d / eng.box)
    r = np.sqrt((d**2).sum(axis=2))
    cut = eng.radius[:, None] + eng.radius[None, :] + skin
    iu, ju = np.nonzero(np.triu(r < cut, k=1))
    assert set(pairs) == set(zip(iu.tolist(), ju.tolist()))
    assert len(pairs) > n // 4
    # backward: all but the seam-crossing entries point to earlier particles
    assert np.mean(nbj < rows) > (0.99 if not eng.use_cells else 0.5)


@pytest.mark.parametrize("seed,n,L_over_d", [(0, 300, 3.4), (1, 500, 4.5), (2, 2000, 9.0), (3, 60, 2.6)])
def test_half_list_under_lees_edwards_lists_every_pair_once(seed, n, L_over_d):
    """Under Lees–Edwards shear, at several image offsets δ: every pair within r_i + r_j + skin of the nearest
    sliding image is listed exactly once (3, 4 and 8 cells per side, and the brute-force path)."""
    rng = np.random.default_rng(seed)
    L = L_over_d * D
    x = rng.uniform(0, L, size=(n, 3))
    radius = rng.uniform(0.35, 0.5, size=n) * D
    mass = RHO * 4.0 / 3.0 * np.pi * radius**3
    mat = Material(d=D, rho=RHO, k=K, e=0.9)
    skin = 0.1 * D
    box = np.full(3, L)
    for frac in (0.0, 0.37, 0.5, 0.93):
        rate = 50.0
        t = frac * L / (rate * L)  # δ = γ̇ L_y t = frac L
        st = State(x=x, v=np.zeros((n, 3)), radius=radius, mass=mass, box=box, t=t)
        eng = Engine(st, ContactParams.from_material(mat), dt=mat.contact_time / 50, skin=skin, shear_rate=rate)
        assert eng.offset == pytest.approx(frac * L, abs=1e-12 * L)
        off, nbj = eng.neighbors()
        rows = np.repeat(np.arange(n), np.diff(off))
        pairs = [(min(i, j), max(i, j)) for i, j in zip(rows.tolist(), nbj.tolist())]
        assert len(pairs) == len(set(pairs)), "a pair is listed twice"
        # O(N²) over all pairs, nearest Lees–Edwards image (vectorised le_min_image)
        d = eng.x[:, None, :] - eng.x[None, :, :]
        ny = np.rint(d[..., 1] / L)
        d[..., 1] -= L * ny
        d[..., 0] -= ny * eng.offset
        d[..., 0] -= L * np.rint(d[..., 0] / L)
        d[..., 2] -= L * np.rint(d[..., 2] / L)
        r = np.sqrt((d**2).sum(axis=2))
        cut = eng.radius[:, None] + eng.radius[None, :] + skin
        iu, ju = np.nonzero(np.triu(r < cut, k=1))
        assert set(pairs) == set(zip(iu.tolist(), ju.tolist()))
        assert len(pairs) > n // 4


def _combination(case, st, combo):
    """(state, engine keywords) of one of the four boundary × contact-law combinations on ``case``."""
    from sskt.dem.engine.friction import FrictionParams
    from sskt.dem.engine.lees_edwards import streaming_velocity

    mat = case.material_obj()
    kw = {}
    if "sheared" in combo:
        rate = 3.0 * math.sqrt(case.initial.T_k) / D  # T* ≈ 0.1: the shear matters
        st = State(x=st.x, v=st.v + np.outer(streaming_velocity(st.x[:, 1], rate, st.box), [1.0, 0.0, 0.0]),
                   radius=st.radius, mass=st.mass, box=st.box)
        kw["shear_rate"] = rate
    if "frictional" in combo:
        kw["friction"] = FrictionParams.from_material(Material(d=D, rho=RHO, k=mat.k, e=mat.e, mu=0.5))
    return st, kw


COMBINATIONS = ["periodic", "sheared", "periodic frictional", "sheared frictional"]


def _shrunk(st, smallest, seed):
    """``st`` with each radius scaled by a random factor in [smallest, 1] (no overlap is created) and each
    mass by its cube (the same density): a polydisperse state."""
    s = np.random.default_rng(seed).uniform(smallest, 1.0, st.n)
    return State(x=st.x, v=st.v, radius=st.radius * s, mass=st.mass * s**3, box=st.box)


@pytest.mark.parametrize("combo, poly", [(c, False) for c in COMBINATIONS] + [("sheared frictional", True)])
def test_bit_identical_for_any_thread_count(combo, poly):
    """The pair loop's two phases of z-plane chunks fix every sum's order: 1 and 2 threads agree bitwise,
    for both boundaries and both contact laws (and sheared frictional with unequal radii and masses)."""
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 Numba threads")
    case = make_case(n=3000, phi=0.3, e=0.9, tc_over_tf=0.1)
    st = _shrunk(initial_state(case), 0.7, 5) if poly else initial_state(case)
    st, kw = _combination(case, st, combo)
    mat = case.material_obj()
    out = []
    try:
        for threads in (1, 2):
            set_threads(threads)
            eng = Engine(st, ContactParams.from_material(mat), dt=case.dt, skin=0.1 * D, **kw)
            assert eng.fplanes.size - 1 >= 2  # several chunks, so both parts run in parallel
            eng.advance(300)
            out.append((eng.x.copy(), eng.v.copy(), eng.f.copy(), eng.spins(), eng.take_events(), eng.n_rebuilds,
                        eng.take_dissipation(), eng.hist2[eng.cur].copy(), eng.net_crossings))
    finally:
        set_threads(None)
    (x1, v1, f1, w1, ev1, nb1, d1, h1, c1), (x2, v2, f2, w2, ev2, nb2, d2, h2, c2) = out
    assert nb1 == nb2 > 2 and ev1[0] > 100  # rebuilds and contacts actually happened
    assert np.array_equal(x1, x2) and np.array_equal(v1, v2) and np.array_equal(f1, f2)
    assert np.array_equal(w1, w2) and np.array_equal(h1, h2) and c1 == c2
    assert np.array_equal(ev1, ev2) and np.array_equal(d1, d2)
    if "frictional" in combo:
        assert np.abs(w1).max() > 0
    if "sheared" in combo:
        assert c1 != 0 or np.abs(d1).sum() > 0


@pytest.mark.parametrize("combo", COMBINATIONS)
@pytest.mark.parametrize("fuse", [True, False])
def test_a_non_finite_velocity_of_any_particle_stops_the_run_with_an_error(combo, fuse):
    """A NaN or infinite velocity of a particle anywhere in a chunk (not only the last one the kick
    visits) ends the run with the engine's error at the next step, fused or not, on 1 and 2 threads:
    the running maxima the step bound is made of keep a NaN once they have seen one. (A NaN that slipped
    through would reach the cell sort at the next rebuild and index out of its arrays.)"""
    import numba

    from sskt.dem.engine.engine import EngineError

    case = make_case(n=1000, phi=0.3, e=0.9, tc_over_tf=0.1)
    st, kw = _combination(case, initial_state(case), combo)
    mat = case.material_obj()
    try:
        for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            set_threads(threads)
            for bad in (np.nan, np.inf):
                eng = Engine(st, ContactParams.from_material(mat), dt=case.dt, skin=0.1 * D, **kw)
                eng.fuse_steps = fuse
                eng.advance(5)
                k = int(eng.pstart[1]) // 2  # the middle of the first z-plane, of the first chunk
                assert 0 < k < eng.n - 1
                eng.v[k, 1] = bad
                with pytest.raises(EngineError, match="non-finite velocity"):
                    eng.advance(5)
                assert eng.step <= 6  # at the first step after the velocity went bad
    finally:
        set_threads(None)


def _pruned_and_whole(st, params, dt, steps, threads=1, spoil=False, **kw):
    """The same run with the pair loop on the pruned list (the default) and on the whole list (``spoil``:
    the pruned one only, its list cut to the contacts of the moment once and never pruned again)."""
    out = []
    try:
        set_threads(threads)
        for prune_steps in (PRUNE_STEPS,) if spoil else (PRUNE_STEPS, 0):
            eng = Engine(st, params, dt=dt, skin=0.1 * D, **kw)
            eng.prune_steps = prune_steps
            kept = []
            for _ in range(steps // 50):
                eng.advance(50)
                if spoil and prune_steps and eng.prune[1] < math.inf:
                    eng.select_entries(0.0)  # only the entries in contact now, and never pruned again
                    eng.prune[1] = math.inf
                kept.append(int(sum(eng.send[q] - eng.off2[eng.cur][eng.pstart[q]] for q in range(eng.send.size))))
            out.append((eng, kept))
    finally:
        set_threads(None)
    return out


@pytest.mark.parametrize("combo, poly, threads", [(c, False, 1) for c in COMBINATIONS]
                         + [("sheared frictional", True, 1), ("sheared frictional", False, 2)])
def test_pruned_list_gives_the_run_of_the_whole_list_bitwise(combo, poly, threads):
    """Stiff particles (t_c/t_f = 0.02: lists last hundreds of steps) let the engine prune the list to the
    entries that can touch before the next prune. The pair loop on the pruned list gives the run of the
    whole list bit for bit — positions, velocities, spins, springs, events, dissipation — for both
    boundaries and contact laws, unequal radii, and 2 threads (the prune runs by z-plane in parallel);
    and the comparison does see a pruned list that misses entries (``spoil``)."""
    import numba

    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"needs {threads} Numba threads")
    case = make_case(n=3000, phi=0.45, e=0.7, tc_over_tf=0.02)
    st = _shrunk(initial_state(case), 0.7, 5) if poly else initial_state(case)
    st, kw = _combination(case, st, combo)
    params = ContactParams.from_material(case.material_obj())
    (pruned, kept), (whole, _) = _pruned_and_whole(st, params, case.dt, 1500, threads, **kw)
    entries = int(pruned.off2[pruned.cur][pruned.n])
    assert whole.n_prunes == 0 and pruned.n_prunes > 20  # pruned about every 10 steps once a list's life is known
    assert min(kept) < 0.5 * entries  # and most entries left out
    assert pruned.n_rebuilds == whole.n_rebuilds >= 3
    ev = pruned.take_events()
    assert ev[0] > 50 and ev[1] > 50  # contacts begun and ended while pruned
    assert np.array_equal(pruned.x, whole.x) and np.array_equal(pruned.v, whole.v)
    assert np.array_equal(pruned.f, whole.f) and np.array_equal(pruned.spins(), whole.spins())
    assert np.array_equal(pruned.hist2[pruned.cur], whole.hist2[whole.cur])
    assert np.array_equal(ev, whole.take_events()) and np.array_equal(pruned.take_dissipation(),
                                                                      whole.take_dissipation())
    assert pruned.net_crossings == whole.net_crossings
    if "frictional" in combo:
        assert np.abs(pruned.spins()).max() > 0
    if combo == "sheared frictional" and not poly and threads == 1:
        ((spoilt, _),) = _pruned_and_whole(st, params, case.dt, 1500, threads, spoil=True, **kw)
        assert not np.array_equal(spoilt.x, whole.x)


def test_step_kernels_are_compiled_without_reference_counting():
    """The kernels every step runs allocate nothing and are compiled without Numba's reference
    counting, which costs two atomic adds per array argument of each call (ARCHITECTURE.md); the
    list build, which allocates, keeps it."""
    from numba.core.cpu import CPUTargetOptions

    from sskt.dem.engine import simulate

    if not hasattr(CPUTargetOptions, "_nrt"):
        pytest.skip("this Numba has no _nrt option")
    step = ["advance", "fused_step", "force_step", "_sweep_any", "_block", "_chunk_rest", "_first_plane",
            "_kick_range", "_pair_entries", "_select_plane"]
    for name in step:
        assert getattr(simulate, name).targetoptions.get("_nrt") is False, name
    assert simulate.rebuild.targetoptions.get("_nrt", True) is not False


def test_every_parallel_kernel_has_a_serial_twin_of_the_same_code():
    """Runs on one thread call serial twins of the parallel kernels: the same code (so the same result,
    the results being independent of the thread count), compiled without ``parallel`` under a name of
    its own (Numba's disk cache tells functions apart by name, not by options)."""
    import importlib
    import pkgutil

    import sskt.dem
    from numba.core.registry import CPUDispatcher

    from sskt.dem.engine import specialize

    own_serial_path = {"_sweep", "_sweep_first_planes"}  # on one thread _sweep_any runs one block itself
    found = 0
    for mod in pkgutil.walk_packages(sskt.dem.__path__, "sskt.dem."):
        for obj in vars(importlib.import_module(mod.name)).values():
            if (isinstance(obj, CPUDispatcher) and obj.targetoptions.get("parallel")
                    and obj.py_func.__name__ not in own_serial_path):
                twin = specialize._SERIAL[obj]
                found += 1
                assert twin.py_func.__code__ is obj.py_func.__code__
                assert twin.py_func.__qualname__ == obj.py_func.__qualname__ + "_serial"
                assert not twin.targetoptions.get("parallel")
    assert found >= 15


def test_one_thread_runs_compile_no_parallel_kernel(tmp_path):
    """The kernels that call parallel ones take ``par``: None on one thread, a type of its own that
    Numba prunes branches on before typing, so the parallel kernels are not even compiled; True on
    several. Checked in a fresh process with an empty kernel cache, on the list build's permutations."""
    import os
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        import numpy as np
        from sskt.dem.engine import simulate as s
        rng = np.random.default_rng(1)
        a, b, order = rng.random((50, 3)), rng.random(50), rng.permutation(50)
        a1, b1, a2, b2 = a.copy(), b.copy(), a.copy(), b.copy()
        s._permute3(None, a1, order, np.empty_like(a))
        s._permute1(None, b1, order, np.empty_like(b))
        parallel = (s._gather3, s._copy3, s._permute1_parallel)
        serial = (s._gather3_serial, s._copy3_serial, s._permute1_serial)
        assert not any(k.signatures for k in parallel) and all(k.signatures for k in serial)
        s._permute3(True, a2, order, np.empty_like(a))
        s._permute1(True, b2, order, np.empty_like(b))
        assert all(k.signatures for k in parallel)
        assert np.array_equal(a1, a[order]) and np.array_equal(b1, b[order])
        assert np.array_equal(a1, a2) and np.array_equal(b1, b2)
        print("ok")
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


def test_the_options_a_run_does_not_use_are_not_compiled(tmp_path):
    """The boundary and contact-law flags are the literal True or None, and Numba removes the branches
    ``flag is not None`` decides before it types a kernel: a periodic frictionless run's pair loop, kick
    and contact sums type no variable of the tangential law, the spins or the sliding boundary, which
    the Lees–Edwards frictional kick does. Checked in a fresh process with an empty kernel cache (the
    types of cached kernels are not kept)."""
    import os
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        import numpy as np
        from sskt.dem.engine import quantity as q, simulate as s, specialize
        from sskt.dem.run.compile import compile_kernels
        compile_kernels(["periodic/frictionless"], threads=1)

        def names(kernel, at, flags):  # the variables typed in the specialization whose flags (arguments at, at + 1) are flags
            for sig, cres in kernel.overloads.items():
                if tuple(str(t) for t in sig[at:at + 2]) == flags:
                    return {v.split(".")[0] for v in cres.type_annotation.typemap}
            raise AssertionError(f"{kernel}: no specialization for {flags}")

        unused = {"vt0", "ft0", "s0", "sliding", "o0", "q0", "ri", "crossed", "v0n"}  # friction, spins, shear
        for kernel, at in ((s._pair_entries, 2), (s._kick_range, 2), (q._contact_chunk, 1)):
            got = names(kernel, at, ("none", "none"))
            assert len(got) > 20 and not got & unused, (kernel, got & unused)
        n = 8
        z3, z1 = np.zeros((n, 3)), np.zeros(n)
        specialize.call(s.kick_drift_serial, True, True, z3.copy(), z3.copy(), z3.copy(), z3.copy(), z3.copy(),
                        z3.copy(), z3.copy(), z1 + 1.0, z1 + 1.0, np.ones(3), 1.0, 0.0, 1e-3,
                        np.array([0, n]), np.zeros(1), np.zeros(1, dtype=np.int64), np.zeros(n, dtype=np.int32),
                        np.ones(n, dtype=np.int32))
        got = names(s._kick_range, 2, ("Literal[bool](True)", "Literal[bool](True)"))
        assert {"o0", "crossed", "v0n"} <= got, got
        print("ok")
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


def test_lists_that_last_few_steps_are_not_pruned():
    """Where lists last under 4 prunes' worth of steps (the gas of t_c/t_f = 0.1: ~30 steps), pruning
    would cost more than it saves, and the engine keeps every entry."""
    from sskt.dem.engine import simulate

    assert simulate.prune_reach(1e-4, 39.0, 10) == math.inf and simulate.prune_reach(1e-4, 400.0, 0) == math.inf
    assert simulate.prune_reach(1e-4, 400.0, 10) == pytest.approx(2.5e-6)
    case = make_case(n=3000, phi=0.3, e=0.9, tc_over_tf=0.1)
    eng = Engine(initial_state(case), ContactParams.from_material(case.material_obj()), dt=case.dt, skin=0.1 * D)
    eng.advance(300)
    assert eng.n_rebuilds >= 5 and eng.n_prunes == 0 and eng.prune[1] == math.inf


def _fused_and_plain(st, params, dt, steps=300, **kw):
    """The same run with fused steps (on up to 2 threads) and with every step unfused (1 thread)."""
    import numba

    try:
        set_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        fused = Engine(st, params, dt=dt, skin=0.1 * D, **kw)
        fused.advance(steps)
        set_threads(1)
        plain = Engine(st, params, dt=dt, skin=0.1 * D, **kw)
        plain.fuse_steps = False
        plain.advance(steps)
    finally:
        set_threads(None)
    assert plain.n_fused == 0
    assert fused.n_rebuilds == plain.n_rebuilds > 1
    # all steps are fused but the first (no bound yet) and, per rebuild or prune, at most a few before it
    assert fused.n_fused >= steps - 1 - 3 * (fused.n_rebuilds + fused.n_prunes)
    assert np.array_equal(fused.x, plain.x) and np.array_equal(fused.v, plain.v)
    assert np.array_equal(fused.spins(), plain.spins())
    assert np.array_equal(fused.take_events(), plain.take_events())
    assert np.array_equal(fused.take_dissipation(), plain.take_dissipation())
    assert fused.net_crossings == plain.net_crossings
    return fused, plain


@pytest.mark.parametrize("combo", COMBINATIONS[1:])
def test_fused_steps_equal_unfused_steps_sheared_and_frictional(combo):
    """Fused = unfused bitwise under Lees–Edwards shear (bound on peculiar speeds, crossings of the sliding
    boundary inside the sweep) and with the tangential law and spins (torques kicked plane by plane)."""
    case = make_case(n=3000, phi=0.45, e=0.7, tc_over_tf=0.1)
    st, kw = _combination(case, initial_state(case), combo)
    fused, plain = _fused_and_plain(st, ContactParams.from_material(case.material_obj()), case.dt, **kw)
    assert np.array_equal(fused.f, plain.f) and np.array_equal(fused.hist2[fused.cur], plain.hist2[plain.cur])


@pytest.mark.parametrize("combo", ["periodic frictional", "sheared frictional"])
def test_prefetching_changes_no_result(combo):
    """The frictional pair loop's prefetches (on by default from PREFETCH_FROM particles) are hints to
    the memory system: a run with them is bitwise the run without, fused steps and unfused alike,
    including the first and last entries of every plane, where the entry ahead lies past the plane."""
    from sskt.dem.engine import simulate

    case = make_case(n=3000, phi=0.45, e=0.7, tc_over_tf=0.1)
    st, kw = _combination(case, initial_state(case), combo)
    params = ContactParams.from_material(case.material_obj())
    assert not Engine(st, params, dt=case.dt, skin=0.1 * D, **kw).prefetch  # below PREFETCH_FROM
    assert simulate.PREFETCH_FROM > 3000
    runs = []
    for prefetch, fuse in ((False, True), (True, True), (True, False)):
        eng = Engine(st, params, dt=case.dt, skin=0.1 * D, **kw)
        eng.prefetch, eng.fuse_steps = prefetch, fuse
        eng.advance(300)
        runs.append(eng)
    ref = runs[0]
    assert ref.n_rebuilds > 1 and int(ref.touch[ref.step % 2].sum()) > 100  # live contacts to prefetch
    events, dissipated = ref.take_events(), ref.take_dissipation()
    for eng in runs[1:]:
        assert np.array_equal(eng.x, ref.x) and np.array_equal(eng.v, ref.v) and np.array_equal(eng.f, ref.f)
        assert np.array_equal(eng.spins(), ref.spins()) and np.array_equal(eng.tq, ref.tq)
        assert np.array_equal(eng.hist2[eng.cur], ref.hist2[ref.cur])
        assert np.array_equal(eng.take_events(), events) and np.array_equal(eng.take_dissipation(), dissipated)


@pytest.mark.parametrize("combo", ["periodic", "sheared frictional"])
def test_a_rebuild_keeps_every_particle_its_counts_forces_and_spins(combo):
    """A rebuild sorts the particles: each keeps its contact counts of the last two pair loops, which
    the next decides binary contacts by, its force and torque, and so its full-step velocity and spin.

    Inside a step the rebuild follows the kick, which zeroed F, the torque and the coming pair loop's
    counts, so those are not permuted; an explicit rebuild (:meth:`Engine.rebuild`) permutes them all.
    Checked per particle id, step by step across the rebuilds of a dense run, and across explicit rebuilds.
    """
    case = make_case(n=1500, phi=0.45, e=0.7, tc_over_tf=0.1)
    st, kw = _combination(case, initial_state(case), combo)
    eng = Engine(st, ContactParams.from_material(case.material_obj()), dt=case.dt, skin=0.1 * D, **kw)

    def by_id(a):  # in the order of the particle ids (the torque is empty when frictionless)
        out = np.empty_like(a)
        out[eng.ids[:len(a)]] = a
        return out

    last = by_id(eng.touch[eng.step % 2])
    reordered = 0
    for _ in range(200):
        ids = eng.ids.copy()
        eng.advance(1)
        reordered += not np.array_equal(eng.ids, ids)
        assert np.array_equal(by_id(eng.touch[(eng.step - 1) % 2]), last)  # the previous pair loop's counts
        last = by_id(eng.touch[eng.step % 2])
    assert reordered >= 2 and eng.n_rebuilds >= 2 and np.count_nonzero(last > 1) > 50
    for _ in range(2):
        before = [by_id(a) for a in (eng.touch[0], eng.touch[1], eng.velocities(), eng.f, eng.spins(), eng.tq)]
        ids = eng.ids.copy()
        eng.x[:, 0] = (eng.x[:, 0] + 0.37 * D) % eng.box[0]  # a shift along the flow: other cells, a new order
        eng.rebuild()
        assert not np.array_equal(eng.ids, ids)
        after = [by_id(a) for a in (eng.touch[0], eng.touch[1], eng.velocities(), eng.f, eng.spins(), eng.tq)]
        assert all(np.array_equal(a, b) for a, b in zip(before, after))


@pytest.mark.parametrize("combo", ["periodic frictional", "sheared frictional"])
@pytest.mark.parametrize("given", [False, True])
def test_every_spin_is_kicked_bit_for_bit_though_only_those_in_contact_are_visited(combo, given):
    """The kick visits the spins of the particles that touched another in the last two pair loops only;
    every particle's ω and ω_p after each step must still be those of kicking all, bitwise:
    ω ← ω + (Δt/I) T and ω_p ← ω + ½ (Δt/I) T, with T the torque of the last pair loop. Checked per
    particle id, step by step, fused and unfused steps and rebuilds alike, on a dense gas; with
    ``given``, from a state that carries a torque and ω(t) ≠ ω(t − Δt/2) on particles with no contact
    (which the engine's own states never do, and which the kick must still take)."""
    case = make_case(n=1500, phi=0.45, e=0.7, tc_over_tf=0.1)
    st, kw = _combination(case, initial_state(case), combo)
    if given:
        rng = np.random.default_rng(3)
        n = st.n
        omega = rng.normal(0.0, 50.0, (n, 3))
        st = State(x=st.x, v=st.v, radius=st.radius, mass=st.mass, box=st.box, v_half=st.v.copy(),
                   force=np.zeros((n, 3)), omega=omega, omega_half=omega + rng.normal(0.0, 1.0, (n, 3)),
                   torque=rng.normal(0.0, 1e-9, (n, 3)))
    eng = Engine(st, ContactParams.from_material(case.material_obj()), dt=case.dt, skin=0.1 * D, **kw)

    def by_id(a):
        out = np.empty_like(a)
        out[eng.ids] = a
        return out

    kicked = 0
    for _ in range(150):
        h = by_id(eng.dt * eng.inv_inertia)[:, None]
        a = h * by_id(eng.tq)
        w = by_id(eng.w) + a
        wp = w + 0.5 * a
        idle = by_id((eng.touch[0] == 0) & (eng.touch[1] == 0))
        eng.advance(1)
        assert np.array_equal(by_id(eng.w), w) and np.array_equal(by_id(eng.wp), wp)
        kicked += np.count_nonzero(~idle)
    assert eng.n_rebuilds >= 2 and eng.n_fused >= 100
    assert 0 < kicked < 0.9 * 150 * eng.n  # some particles were left alone, and some were not
    assert np.abs(eng.w).max() > 0


@pytest.mark.parametrize("n, phi", [(3000, 0.3), (1500, 0.55), (60, 0.3)])
def test_fused_steps_equal_unfused_steps_bitwise(n, phi):
    """A fused step (kick/drift inside the pair sweep) is bitwise an unfused one (kick pass, then
    pair loop), with any thread count, and every step but those that rebuild is fused.

    (n, phi): several chunks; dense (many contacts, larger forces, so the bound on max|v| that
    decides fusing is tight); a box of under 3 cells per side (brute-force list, one chunk).
    """
    case = make_case(n=n, phi=phi, e=0.9, tc_over_tf=0.1)
    fused, plain = _fused_and_plain(initial_state(case), ContactParams.from_material(case.material_obj()), case.dt)
    assert np.array_equal(fused.f, plain.f) and np.array_equal(fused.vp, plain.vp)
    assert np.array_equal(fused.duration_histogram()[0], plain.duration_histogram()[0])
    assert np.array_equal(fused.hist2[fused.cur], plain.hist2[plain.cur])


def test_fused_steps_equal_unfused_steps_polydisperse_and_clipped():
    """The same bitwise equality with unequal radii and masses (the bound on max|F|/m uses the
    smallest mass) and with the attractive dashpot force clipped, dense and dissipative."""
    import dataclasses

    case = make_case(n=2500, phi=0.45, e=0.5, tc_over_tf=0.3)
    st = initial_state(case)
    st = _shrunk(st, 0.8, 3)
    params = dataclasses.replace(ContactParams.from_material(case.material_obj()), clip_attractive=True)
    _fused_and_plain(st, params, case.dt)


def _few_particle_state(n, phi, T, rate, seed=3):
    """A packing of n spheres of diameter D at φ with Maxwellian velocities of T_k = T [m²/s²], plus the
    streaming velocity of shear rate ``rate`` [1/s]."""
    from sskt.dem.engine.lees_edwards import streaming_velocity
    from sskt.dem.run.init import maxwellian, random_packing

    x, box = random_packing(n, phi, seed=seed, d=D)
    mass = np.full(n, RHO * math.pi / 6.0 * D**3)
    v = maxwellian(n, T, mass, np.random.default_rng([seed, 3]))
    v[:, 0] += streaming_velocity(x[:, 1], rate, box)
    return State(x=x, v=v, radius=0.5 * D, mass=mass, box=box)


@pytest.mark.parametrize("n, phi, gamma_dt, ncell", [(8, 0.3, 3e-3, 1), (30, 0.3, 3e-3, 3), (250, 0.55, 0.0, 5)])
def test_few_particles_and_degenerate_cell_grids_keep_every_invariant(n, phi, gamma_dt, ncell):
    """The invariants at the smallest grids: a brute-force list (a box under 3 cells wide: one chunk of one
    "plane"), 3 cells per side (one chunk) and 5 (two chunks of 2 and 3 planes), frictional, sheared at a
    strain of 3·10⁻³ per step from an image offset just below L_x (it wraps through 0 within the run) or
    periodic and dense: 1 and 2 threads, fused and unfused steps, the pruned and the whole list give the
    same run bit for bit."""
    import numba

    from sskt.dem.engine.friction import FrictionParams

    mat = Material(d=D, rho=RHO, k=K, e=0.7, mu=0.5)
    dt = mat.contact_time / 50.0
    rate = gamma_dt / dt
    st = _few_particle_state(n, phi, 1e-2 if rate == 0.0 else (0.3 * rate * D) ** 2, rate)
    if rate:
        st.t = (1.0 - 1e-3) * float(st.box[0]) / (rate * float(st.box[1]))  # δ(t) = 0.999 L_x
    out = []
    try:
        for threads, fuse, prune_steps in ((1, True, PRUNE_STEPS), (min(2, numba.config.NUMBA_NUM_THREADS), True, PRUNE_STEPS),
                                           (1, False, PRUNE_STEPS), (1, True, 0)):
            set_threads(threads)
            eng = Engine(st, ContactParams.from_material(mat), dt, 0.1 * D, shear_rate=rate,
                         friction=FrictionParams.from_material(mat))
            eng.fuse_steps = fuse
            eng.prune_steps = prune_steps
            eng.advance(1500)
            o = np.argsort(eng.ids)
            out.append((eng.x[o], eng.velocities()[o], eng.spins()[o], eng.take_events(), eng.take_dissipation(),
                        eng.net_crossings, eng.n_rebuilds))
    finally:
        set_threads(None)
    assert int(eng.ncell[0]) == ncell and eng.use_cells == (ncell >= 3)
    ref = out[0]
    assert ref[3][0] > 0 and ref[6] > 3 and np.abs(ref[2]).max() > 0  # contacts, list builds, spins
    for other in out[1:]:
        for a, b in zip(ref, other):
            assert np.array_equal(a, b)


def test_the_skin_changes_a_run_by_round_off_only():
    """Skins of 0.1 d and 0.5 d give other cell grids, particle orders and list builds, hence another order
    of each particle's force sum: the same contacts, and positions and velocities equal to round-off."""
    mat = Material(d=D, rho=RHO, k=K, e=0.9)
    st = _few_particle_state(1000, 0.3, 2e-2, 0.0)
    runs = []
    for skin in (0.1 * D, 0.5 * D):
        eng = Engine(st, ContactParams.from_material(mat), mat.contact_time / 50.0, skin)
        eng.advance(2000)
        o = np.argsort(eng.ids)
        runs.append((eng, eng.x[o], eng.velocities()[o], eng.take_events()))
    (a, xa, va, ea), (b, xb, vb, eb) = runs
    assert not np.array_equal(a.ncell, b.ncell) and a.n_rebuilds != b.n_rebuilds
    assert ea[0] > 100 and np.array_equal(ea[:3], eb[:3])  # contacts begun, ended, binary
    assert np.abs(xa - xb).max() < 1e-12 * D
    assert np.abs(va - vb).max() < 1e-12 * math.sqrt(2e-2)


def test_identities_and_small_tc_limits():
    """e = 1, φ = 0.3, t_c/t_f = 0.05: T_e/T_k → H t_c/t_f and contacts/particle → t_c/t_f within 5 %."""
    # 40 t_f after 4 t_f of equilibration: the expected ratio is ~0.966 (conventions §11: the
    # collision rate is the reduced f), so the statistical error must stay well below 1.5 %
    case = make_case(n=2000, phi=0.3, e=1.0, tc_over_tf=0.05, duration_tf=44.0, samples=440, average_after=0.0)
    case = case_from_dict({**case.to_dict(), "run": {**case.to_dict()["run"], "average_after": 4.0 * case.duration / 44}})
    res = run(case, progress=False)
    s, sm = res.series, res.summary
    mat = case.material_obj()
    m = mat.mass
    # T_e = 2 E_el/(m N), row by row (the definition, conventions §4)
    assert np.allclose(s["T_e"], 2 * s["E_el"] / (m * case.system.n_particles), rtol=1e-12, atol=0)
    # contacts per particle = collision rate × mean duration of all contacts (window totals)
    ev = sm["events"]
    cpp, cpp_se = sm["mean"]["contacts_per_particle"], sm["stderr"]["contacts_per_particle"]
    assert cpp == pytest.approx(ev["collision_rate"] * ev["mean_contact_duration"], abs=4 * cpp_se + 0.01 * cpp)
    # small-t_c/t_f limits with the measured mean T_k
    tc_tf = sm["reference"]["tc_over_tf_KT"]
    ratio_e = sm["mean"]["T_e"] / sm["mean"]["T_k"] / (mat.H * tc_tf)
    ratio_c = cpp / tc_tf
    print(f"(T_e/T_k)/(H t_c/t_f) = {ratio_e:.4f}, contacts/(t_c/t_f) = {ratio_c:.4f}, t_c/t_f = {tc_tf:.4f}")
    assert ratio_e == pytest.approx(1.0, abs=0.05)
    assert ratio_c == pytest.approx(1.0, abs=0.05)
    # The paper's P_binary = exp(-2 t_c/t_f) = 0.905 here is a claim to measure, not to test: with the
    # lifetime definition (neither partner touches a third particle while the contact lasts) this
    # engine measures about 0.73 (a third contact can begin up to t_c before or after, on either
    # partner: roughly exp(-8 t_c/t_f) = 0.67). Only check it is a sensible fraction.
    assert 0.5 < ev["binary_fraction"] < 1.0


def haff_theta(tau):
    return (1.0 + 0.5 * tau) ** -2


def test_haff_law_stiff_dilute_cooling():
    """φ = 0.1, e = 0.8, t_c/t_f = 0.01: T_k/T_k0 follows Haff's law within 3 % until it halves."""
    phi, e, n = 0.1, 0.8, 2000
    case = make_case(n=n, phi=phi, e=e, tc_over_tf=0.01, duration_tf=4.0, samples=40)
    res = run(case, progress=False)
    s = res.series
    g0 = (1 - phi / 2) / (1 - phi) ** 3
    T0 = s["T_k"][0]
    tau = 8.0 / D * (1 - e**2) * phi * g0 * np.sqrt(T0 / np.pi) * s["t"]
    theta = s["T_k"] / T0
    sel = theta >= 0.5
    assert theta[-1] < 0.55, "the run must cool to about half"
    rel = theta[sel] / haff_theta(tau[sel]) - 1.0
    assert np.max(np.abs(rel)) < 0.03, rel


def test_initial_state_packing_and_velocities():
    case = make_case(n=1000, phi=0.62)
    st = initial_state(case)
    assert st.phi == pytest.approx(0.62, rel=1e-9)
    assert len(brute_force_contacts(st.x, st.radius, st.box)) == 0
    assert np.all((st.x >= 0) & (st.x < st.box))
    T = (st.mass[:, None] * st.v**2).sum() / (3 * st.mass.sum())
    assert T == pytest.approx(case.initial.T_k, rel=1e-12)
    assert np.abs((st.mass[:, None] * st.v).sum(axis=0)).max() < 1e-12 * st.mass.sum()
    # reproducible from the seed
    st2 = initial_state(case)
    assert np.array_equal(st.x, st2.x) and np.array_equal(st.v, st2.v)
    other = initial_state(case_from_dict({**case.to_dict(), "system": {"n_particles": 1000, "phi": 0.62, "seed": 9}}))
    assert not np.array_equal(st.x, other.x)
    d = st.x[:, None, :] - st.x[None, :, :]
    d -= st.box * np.rint(d / st.box)
    r = np.sqrt((d**2).sum(-1)) + np.eye(1000) * 1e9
    assert r.min() >= D
    # disordered: coordination numbers within 1.2 d spread widely (a crystal has 12 everywhere) and
    # the global bond-orientational order Q6 is small (fcc 0.57, random ~ N_bonds^-1/2)
    z = (r < 1.2 * D).sum(axis=1)
    assert z.std() > 1.0 and z.mean() < 10
    i, j = np.nonzero(np.triu(r < 1.2 * D))
    b = d[i, j] / r[i, j][:, None]
    cos_t = b[:, 2]
    phi_b = np.arctan2(b[:, 1], b[:, 0])
    from scipy.special import lpmv
    q = 0.0
    for m in range(0, 7):
        norm = math.sqrt((2 * 6 + 1) / (4 * math.pi) * math.factorial(6 - m) / math.factorial(6 + m))
        y = norm * lpmv(m, 6, cos_t) * np.exp(1j * m * phi_b)
        q += (1 if m == 0 else 2) * abs(y.mean()) ** 2
    Q6 = math.sqrt(4 * math.pi / 13 * q)
    assert Q6 < 0.1
