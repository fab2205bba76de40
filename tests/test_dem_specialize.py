"""Kernels with literal flags called from Python: one dispatcher look-up per flags and argument types."""

import numpy as np
import pytest
from numba import literally, njit

from sskt.dem.engine import specialize


@njit
def _scaled_sum(flag, a, s):
    literally(flag)
    t = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            t += a[i, j] * s if flag else a[i, j]
    return t


def test_the_literal_specialization_is_called_directly_after_the_first_call(monkeypatch):
    a = np.arange(12.0).reshape(3, 4)
    assert specialize.call(_scaled_sum, True, a, 2.0, n_flags=1) == 2.0 * a.sum()
    assert specialize.call(_scaled_sum, False, a, 2.0, n_flags=1) == a.sum()

    def no_compile(*args, **kws):
        raise AssertionError("the dispatcher was asked to compile again")

    monkeypatch.setattr(_scaled_sum, "_compile_for_args", no_compile)
    for _ in range(3):
        assert specialize.call(_scaled_sum, True, a, 3.0, n_flags=1) == 3.0 * a.sum()
        assert specialize.call(_scaled_sum, False, a, 3.0, n_flags=1) == a.sum()
    with pytest.raises(AssertionError, match="compile again"):  # the plain call pays the retry every time
        _scaled_sum(True, a, 3.0)


def test_other_argument_types_get_their_own_specialization():
    a = np.arange(12.0).reshape(3, 4)
    f = np.asfortranarray(a)
    strided = np.arange(24.0).reshape(3, 8)[:, ::2]
    for arr in (a, f, strided, a.astype(np.float32)):
        assert specialize.call(_scaled_sum, True, arr, 0.5, n_flags=1) == pytest.approx(0.5 * float(arr.sum()))
    sigs = {tuple(sig) for sig in _scaled_sum.overloads}
    assert len({s[1] for s in sigs}) >= 4  # C, F, strided and float32 arrays: each compiled for itself
