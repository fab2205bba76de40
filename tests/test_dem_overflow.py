"""Capacity overflow is detected, the buffers regrown and the step redone: same result as ample capacity."""

import numpy as np

from sskt import Material
from sskt.dem import case_from_dict, initial_state
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine


def test_overflow_regrows_and_redoes_the_step():
    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=0.8)
    case = case_from_dict({"material": mat.as_dict(), "system": {"n_particles": 800, "phi": 0.5, "seed": 4},
                           "initial": {"T_k": 0.05}, "run": {"duration": 1e-3}})
    st = initial_state(case)
    params = ContactParams.from_material(mat)
    ref = Engine(st, params, case.dt, 0.1e-3)
    ref.advance(300)
    messages = []
    small = Engine.__new__(Engine)
    # squeeze the capacities before the first build: every build then overflows until regrown
    orig = Engine._alloc_list

    def tiny(self, capacity, entries, keep):
        if not keep:
            capacity, entries = 1, 8
        orig(self, capacity, entries, keep)

    Engine._alloc_list = tiny
    try:
        small.__init__(st, params, case.dt, 0.1e-3, log=messages.append)
    finally:
        Engine._alloc_list = orig
    n_init = small.n_overflows
    small.advance(100)
    # squeeze the scratch rows again: the next rebuild inside the compiled loop overflows mid-step
    small.rows = np.zeros((small.n, 1), dtype=np.int32)
    small.capacity = 1
    small.advance(200)
    assert small.n_overflows > n_init >= 1 and any("overflow" in m for m in messages)
    assert np.array_equal(ref.x, small.x) and np.array_equal(ref.v, small.v)
    assert np.array_equal(ref.take_events(), small.take_events())
