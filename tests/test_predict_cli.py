"""`sskt predict`: the table, JSON, files, and one-line errors with non-zero exit."""

import csv
import json
import subprocess
import sys

import pytest

from sskt.cli import main

ARGS = ["predict", "--d", "1e-3", "--rho", "2500", "--k", "1e3", "--e", "0.9", "--phi", "0.3", "--T-k", "1e-2"]


def test_table(capsys):
    assert main(ARGS + ["--shear-rate", "10"]) == 0
    out = capsys.readouterr().out
    for word in ["classical", "berzi-jenkins", "sskt", "t_c/t_f", "f/f_KT", "T_e", "Gamma", "W/m^3", "m^2/s^2"]:
        assert word in out


def test_json_keys(capsys):
    assert main(ARGS + ["--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"classical", "berzi-jenkins", "sskt"}
    for q in ["t_c", "tc_over_tf", "f", "f_over_f_KT", "T_e", "T_e_over_T_k", "T_g", "p_kin", "p_col", "p", "tau", "Gamma"]:
        assert q in data["sskt"]
    assert data["classical"]["T_e"] == 0.0 and data["classical"]["f_over_f_KT"] == 1.0


def test_out_files(tmp_path, capsys):
    assert main(ARGS + ["--out", str(tmp_path)]) == 0
    for f in ["predict.csv", "predict.json", "predict_sweep.csv", "predict_sweep.png"]:
        assert (tmp_path / f).stat().st_size > 0
    rows = list(csv.reader(l for l in open(tmp_path / "predict_sweep.csv") if not l.startswith("#")))
    assert rows[0][:2] == ["tc_over_tf", "T_k"] and len(rows) == 122
    params = json.loads(open(tmp_path / "predict_sweep.csv").readline()[2:])
    assert params["models"] == ["classical", "berzi-jenkins", "sskt"] and params["J"] == "dense"
    assert params["units"]["T_k"] == "m^2/s^2"
    assert main(ARGS + ["--J", "garzo-dufty", "--out", str(tmp_path / "gd")]) == 0
    assert json.loads(open(tmp_path / "gd" / "predict_sweep.csv").readline()[2:])["J"] == "garzo-dufty"


@pytest.mark.parametrize(
    "change, word",
    [
        (["--e", "1.5"], "e = 1.5"),
        (["--phi", "0.9"], "phi = 0.9"),
        (["--T-k", "-1"], "T_k"),
        (["--k", "0"], "k = 0"),
        (["--rdf", "bogus"], "rdf"),
        (["--models", "sskt,nonsense"], "model"),
    ],
)
def test_invalid_input_one_line_nonzero_exit(change, word):
    args = list(ARGS)
    for i in range(0, len(change), 2):
        if change[i] in args:
            args[args.index(change[i]) + 1] = change[i + 1]
        else:
            args += change[i : i + 2]
    proc = subprocess.run([sys.executable, "-m", "sskt", *args], capture_output=True, text=True)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert word in proc.stderr
    assert len(proc.stderr.strip().splitlines()) <= 3


def test_ctrl_c_is_one_line_and_exit_130(capsys, monkeypatch):
    import sskt.theory_cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sskt.theory_cli, "build_models", interrupted)
    assert main(ARGS) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == "sskt: interrupted"
    assert "Traceback" not in err
