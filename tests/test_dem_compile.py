"""``sskt dem compile``: the kernels of each boundary × contact-law combination, compiled ahead."""

import pytest

from sskt.cli import main
from sskt.dem import case_from_dict
from sskt.dem.run.combination import COMBINATIONS, combination
from sskt.dem.run.compile import compile_kernels

GAS = {"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9}, "system": {"n_particles": 200, "phi": 0.2},
       "initial": {"T_k": 0.01}, "run": {"duration": 1e-3}}


@pytest.mark.parametrize("mu, shear, name", [(0.0, False, "periodic/frictionless"), (0.4, False, "periodic/frictional"),
                                             (0.0, True, "lees-edwards/frictionless"),
                                             (0.4, True, "lees-edwards/frictional")])
def test_combination_names_the_kernels_a_case_runs_on(mu, shear, name):
    data = {k: dict(v) for k, v in GAS.items()}
    data["material"]["mu"] = mu
    if shear:
        data["flow"] = {"kind": "shear", "shear_rate": 10.0}
    case = case_from_dict(data)
    assert combination(case) == name and name in COMBINATIONS
    from sskt.dem.run.sheared import PeriodicAdditions, ShearAdditions

    adds = ShearAdditions(case) if (mu > 0 or shear) else PeriodicAdditions(case)
    assert adds.kernel == name  # the label summary.json's run.kernel carries


def test_compile_command_runs_each_combination_asked_for(capsys):
    rc = main(["dem", "compile", "--only", "periodic/frictionless", "--threads", "1"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "compiled periodic/frictionless (serial):" in out and "1 kernel set(s) ready" in out
    assert "frictional" not in out and "parallel" not in out


def test_compile_kernels_refuses_an_unknown_combination():
    with pytest.raises(ValueError, match="unknown kernel combination 'sheared'"):
        compile_kernels(["sheared"])
