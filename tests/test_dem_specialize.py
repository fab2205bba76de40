"""Kernels with flags fixed when they compile (the literal True or None), called from Python: one
compile or cache look-up per flags and argument types, and the branches of an option that is off never typed."""

import numpy as np
import pytest
from numba import njit

from sskt.dem.engine import specialize


@njit
def _scale(a, s):
    return a * s


@njit
def _scaled_sum(flag, a, s):
    t = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if flag is not None:
                t += _scale(a[i, j], s)
            else:
                t += a[i, j]
    return t


def test_flags_are_passed_as_the_literal_true_or_none_and_looked_up_once(monkeypatch):
    a = np.arange(12.0).reshape(3, 4)
    assert specialize.call(_scaled_sum, True, a, 2.0, n_flags=1) == 2.0 * a.sum()
    assert specialize.call(_scaled_sum, False, a, 2.0, n_flags=1) == a.sum()
    assert specialize.call(_scaled_sum, np.bool_(False), a, 2.0, n_flags=1) == a.sum()
    flag_types = {str(sig[0]) for sig in _scaled_sum.overloads}
    assert flag_types == {"Literal[bool](True)", "none"}

    def no_compile(*args, **kws):
        raise AssertionError("the dispatcher was asked to compile again")

    monkeypatch.setattr(_scaled_sum, "compile", no_compile)
    monkeypatch.setattr(_scaled_sum, "_compile_for_args", no_compile)
    for _ in range(3):
        assert specialize.call(_scaled_sum, True, a, 3.0, n_flags=1) == 3.0 * a.sum()
        assert specialize.call(_scaled_sum, False, a, 3.0, n_flags=1) == a.sum()


def test_the_code_of_an_option_that_is_off_is_not_compiled():
    """Numba removes a branch that ``flag is not None`` decides before typing: with the flag None the
    callee in the on-branch is never compiled, with the literal True the off-branch is gone."""

    @njit
    def on_only(x):
        return 2.0 * x

    @njit
    def off_only(x):
        return x + 1.0

    @njit
    def kernel(flag, x):
        if flag is not None:
            return on_only(x)
        return off_only(x)

    assert specialize.call(kernel, False, 1.5, n_flags=1) == 2.5
    assert not on_only.signatures and off_only.signatures
    assert specialize.call(kernel, True, 1.5, n_flags=1) == 3.0
    assert on_only.signatures and len(off_only.signatures) == 1


def test_other_argument_types_get_their_own_specialization():
    a = np.arange(12.0).reshape(3, 4)
    f = np.asfortranarray(a)
    strided = np.arange(24.0).reshape(3, 8)[:, ::2]
    for arr in (a, f, strided, a.astype(np.float32)):
        assert specialize.call(_scaled_sum, True, arr, 0.5, n_flags=1) == pytest.approx(0.5 * float(arr.sum()))
    sigs = {tuple(sig) for sig in _scaled_sum.overloads}
    assert len({s[1] for s in sigs}) >= 4  # C, F, strided and float32 arrays: each compiled for itself


def test_flag():
    assert specialize.flag(True) is True and specialize.flag(False) is None and specialize.flag(np.bool_(1)) is True
