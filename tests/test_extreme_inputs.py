"""Valid but extreme cases: what the engine cannot represent or use is refused (or warned of) before the
first step, in one line that names the key; what it accepts runs to finite outputs."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from sskt._validate import ParameterError
from sskt.dem.run.case import case_from_dict

BASE = {
    "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
    "system": {"n_particles": 200, "phi": 0.2, "seed": 1},
    "initial": {"T_k": 0.01},
    "run": {"duration": 1e-3},
}
SHEAR = {
    "material": {"d": 1e-3, "rho": 2500.0, "k_star": 1e4, "e": 0.7},
    "system": {"n_particles": 200, "phi": 0.5, "seed": 1},
    "initial": {"T_k": 5e-5},
    "run": {"strain": 0.5},
    "flow": {"kind": "shear", "shear_rate": 10.0},
}


def _with(data: dict, **changes) -> dict:
    """A copy of ``data`` with ``section__key=value`` changes."""
    out = {s: dict(v) for s, v in data.items()}
    for dotted, value in changes.items():
        sec, key = dotted.split("__")
        out.setdefault(sec, {})[key] = value
    return out


def _refusal(data: dict) -> str:
    with pytest.raises(ParameterError) as info:
        case_from_dict(data)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("T_k", [1e-320, 1e-200, 1e-31])
def test_an_initial_temperature_below_the_representable_scales_is_refused(T_k):
    # at T_k = 1e-320 the velocities underflow: the run would start at T_k = 0, not at the T_k asked for
    msg = _refusal(_with(BASE, initial__T_k=T_k))
    assert "[initial] T_k" in msg and "[1e-30, 1e+30]" in msg


def test_the_coldest_initial_temperature_accepted_starts_at_that_temperature():
    import sskt.dem

    case = case_from_dict(_with(BASE, initial__T_k=1e-30, run__duration=2e-5))
    res = sskt.dem.run(case, progress=False)
    T = np.asarray(res.series["T_k"])
    assert T[0] == pytest.approx(1e-30, rel=1e-9)
    assert np.isfinite(T).all()


def test_steady_after_strain_in_a_periodic_case_is_refused_not_ignored():
    msg = _refusal(_with(BASE, flow__steady_after_strain=5.0))
    assert "[flow] steady_after_strain" in msg and "shear" in msg and "[run] average_after" in msg
    case_from_dict(_with(BASE, flow__steady_after_strain=0.0))  # the default is no request


def test_a_shear_that_dissipates_nothing_is_warned_of():
    with pytest.warns(UserWarning, match=r"\[material\] e = 1 with mu = 0 under shear dissipates nothing"):
        case_from_dict(_with(SHEAR, material__e=1.0))
    for data in (_with(SHEAR, material__e=1.0, material__mu=0.3), SHEAR, _with(BASE, material__e=1.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            case_from_dict(data)
