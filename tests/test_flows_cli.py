"""Quick runs of sskt cooling / shear / regime-map: files, CSV columns, --config, one-line errors."""

import csv
import json
import math

import pytest

from sskt.cli import main


def _run(capsys, *args):
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def _header(path):
    with open(path) as fh:
        return next(csv.reader(fh))


MAT = ["--d", "1e-3", "--rho", "2500", "--k", "1e2", "--e", "0.99"]


def test_cooling(tmp_path, capsys):
    rc, out, err = _run(capsys, "cooling", *MAT, "--T-k0", "2e-2", "--k-values", "1e4", "--n-points", "21", "--out", str(tmp_path))
    assert rc == 0, err
    for f in ("cooling.png", "cooling.csv", "cooling.json"):
        assert (tmp_path / f).stat().st_size > 0
    head = _header(tmp_path / "cooling.csv")
    assert head[:2] == ["tau", "theta_haff"]
    assert "theta[sskt (k=100)]" in head and "T_e_over_T_k0[sskt k=10000]" in head and "theta[classical (k=100)]" in head
    params = json.loads((tmp_path / "cooling.json").read_text())
    assert params["material"]["k"] == 100.0 and params["T_k0"] == 0.02
    assert "t_c/t_f(0)" in out and "sskt" in out


def test_cooling_elastic(tmp_path, capsys):
    rc, out, err = _run(capsys, "cooling", "--d", "1e-3", "--rho", "2500", "--k", "1e3", "--e", "1", "--T-k0", "1e-2",
                        "--n-points", "5", "--out", str(tmp_path))
    assert rc == 0, err
    assert _header(tmp_path / "cooling.csv")[0] == "x"


def test_shear(tmp_path, capsys):
    rc, out, err = _run(capsys, "shear", "--n-phi", "5", "--rdf", "chialvo-sundaresan", "--phi-c", "0.634", "--out", str(tmp_path))
    assert rc == 0, err
    for f in ("shear.png", "shear.csv", "shear.json", "shear_table.csv"):
        assert (tmp_path / f).stat().st_size > 0
    head = _header(tmp_path / "shear.csv")
    assert head[0] == "phi" and "p_star[sskt k*=1000]" in head and "tau_star[classical k*=1e+07]" in head
    assert {"k_star", "model", "T_star", "p_star", "tau_star", "tau_over_p", "dem_p_star"} <= set(_header(tmp_path / "shear_table.csv"))
    assert "DEM" in out and "chialvo-sundaresan" in out


def test_printed_tables_have_no_nan(tmp_path, capsys):
    """A model that has not cooled to half by tau_max says "> tau_max"; a k* without a DEM reference
    says "n/a" in the columns at the DEM's T* (never a bare NaN on screen)."""
    rc, out, err = _run(capsys, "cooling", "--d", "1e-3", "--rho", "2500", "--k", "10", "--e", "0.3", "--phi", "0.6",
                        "--T-k0", "1.0", "--n-points", "21", "--out", str(tmp_path / "c"))
    assert rc == 0, err
    assert "> 20" in out and "nan" not in out.lower()
    rc, out, err = _run(capsys, "shear", "--e", "0.99", "--k-star", "10,1e9", "--n-phi", "5", "--out", str(tmp_path / "s"))
    assert rc == 0, err
    assert "n/a" in out and "nan" not in out.lower()


def test_regime_map(tmp_path, capsys):
    rc, out, err = _run(capsys, "regime-map", "--n-phi", "12", "--n-k-star", "20", "--out", str(tmp_path))
    assert rc == 0, err
    for f in ("regime_map.png", "regime_map.csv", "regime_map.json", "regime_map_grid.csv"):
        assert (tmp_path / f).stat().st_size > 0
    assert _header(tmp_path / "regime_map.csv") == ["mu", "phi_c", "level", "phi", "k_star_grid", "k_star_closed", "rel_diff"]
    assert _header(tmp_path / "regime_map_grid.csv") == ["mu", "phi", "k_star", "T_star", "g0", "Te_over_Tk"]
    params = json.loads((tmp_path / "regime_map.json").read_text())
    assert params["phi_c"] == [0.61, 0.587, 0.58]
    assert params["phi_max_used"] == pytest.approx([0.608, 0.585, 0.578])  # phi_c(mu) - 0.002 when not given


def test_regime_map_csv_has_nan_only_where_the_grid_misses_the_level_and_says_so(tmp_path, capsys):
    rc, out, err = _run(capsys, "regime-map", "--n-phi", "5", "--n-k-star", "5", "--out", str(tmp_path))
    assert rc == 0, err
    params = json.loads((tmp_path / "regime_map.json").read_text())
    assert "k_star_grid" in params["nan"] and "outside the grid's k* range" in params["nan"]
    lo, hi, _ = params["k_star"]
    rows = list(csv.DictReader(open(tmp_path / "regime_map.csv")))
    grid = list(csv.DictReader(open(tmp_path / "regime_map_grid.csv")))
    missing = [r for r in rows if math.isnan(float(r["k_star_grid"]))]
    assert missing and all(math.isfinite(float(r["k_star_closed"])) for r in rows)
    for r in rows:
        ratios = [float(g["Te_over_Tk"]) for g in grid if g["mu"] == r["mu"] and g["phi"] == r["phi"]]
        assert len(ratios) == 5
        on_grid = min(ratios) <= float(r["level"]) <= max(ratios)
        assert math.isnan(float(r["k_star_grid"])) == (not on_grid) == math.isnan(float(r["rel_diff"])), r
        if on_grid:
            assert lo <= float(r["k_star_grid"]) <= hi


def test_config_file(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('T_k0 = 2e-2\nphi = 0.3\nmodels = ["classical", "sskt"]\nn_points = 11\n[material]\nd = 1e-3\nrho = 2500.0\nk = 1e3\ne = 0.9\n')
    rc, out, err = _run(capsys, "cooling", "--config", str(cfg), "--e", "0.8", "--out", str(tmp_path / "o"))
    assert rc == 0, err
    params = json.loads((tmp_path / "o" / "cooling.json").read_text())
    assert params["phi"] == 0.3 and params["material"]["e"] == 0.8  # the command line wins
    assert params["models"] == ["classical", "sskt"]


@pytest.mark.parametrize(
    "args,match",
    [
        (["cooling", *MAT[:-1], "1.5", "--T-k0", "1e-2"], "e = 1.5"),
        (["cooling", *MAT, "--T-k0", "-1"], "T_k0"),
        (["cooling", *MAT, "--T-k0", "1e-2", "--phi", "0.7"], "phi"),
        (["cooling", *MAT, "--T-k0", "1e-2", "--models", "sskt,foo"], "foo"),
        (["cooling", *MAT, "--T-k0", "1e-2", "--k-values", "1e3,abc"], "k_values"),
        (["cooling", *MAT], "T-k0"),
        (["shear", "--e", "1"], "steady state"),
        (["shear", "--k-star", "-5"], "k_star"),
        (["shear", "--phi-max", "0.7"], "phi"),
        (["shear", "--phi-min", "0.5", "--phi-max", "0.4"], "phi_min"),
        (["shear", "--ell", "nope"], "nope"),
        (["regime-map", "--mu", "0.1,0.5", "--phi-c", "0.6,0.6,0.6"], "phi_c"),
        (["regime-map", "--e", "0"], "e = 0"),
        (["regime-map", "--phi-max", "0.7"], "phi"),
        (["regime-map", "--k-star-min", "10", "--k-star-max", "1"], "k_star_min"),
    ],
)
def test_invalid_inputs(tmp_path, capsys, args, match):
    rc, out, err = _run(capsys, *args, "--out", str(tmp_path))
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sskt: error:") and match in lines[0], err


def test_config_errors(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("T_k0 = 1e-2\nbogus = 3\n")
    rc, out, err = _run(capsys, "cooling", "--config", str(bad), *MAT)
    assert rc == 2 and "bogus" in err and len(err.strip().splitlines()) == 1
    broken = tmp_path / "broken.toml"
    broken.write_text("T_k0 = = 1\n")
    rc, out, err = _run(capsys, "cooling", "--config", str(broken), *MAT)
    assert rc == 2 and "TOML" in err and len(err.strip().splitlines()) == 1
    typed = tmp_path / "typed.toml"
    typed.write_text('T_k0 = "hot"\n')
    rc, out, err = _run(capsys, "cooling", "--config", str(typed), *MAT)
    assert rc == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "cmd,cfg,small",
    [
        ("cooling", "cooling_fig8.toml", ["--n-points", "11"]),
        ("shear", "shear_table2.toml", ["--n-phi", "4"]),
        ("regime-map", "regime_fig6.toml", ["--n-phi", "8", "--n-k-star", "10"]),
    ],
)
def test_example_configs(tmp_path, capsys, cmd, cfg, small):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "flows" / cfg
    rc, out, err = _run(capsys, cmd, "--config", str(path), *small, "--out", str(tmp_path))
    assert rc == 0, err


def test_cooling_half_time_is_exact_on_a_coarse_grid_and_the_g0_is_the_apis(tmp_path, capsys):
    """tau_1/2 of classical KT is Haff's 2(sqrt 2 - 1) whatever --tau-max and --n-points are, and the
    command's default g0 is Carnahan-Starling, as homogeneous_cooling's (conventions §5)."""
    from sskt import Material
    from sskt.flows import homogeneous_cooling

    rc, out, err = _run(capsys, "cooling", "--d", "1e-3", "--rho", "2500", "--k", "100", "--e", "0.9", "--phi", "0.55",
                        "--T-k0", "2e-2", "--tau-max", "1000", "--n-points", "11", "--models", "classical,sskt",
                        "--out", str(tmp_path))
    assert rc == 0, err
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.startswith(("classical", "sskt"))}
    assert float(rows["classical"][-1]) == pytest.approx(0.8284, abs=1e-4)
    api = homogeneous_cooling("sskt", 0.55, 2e-2, tau=[0.0, 1000.0], material=Material(1e-3, 2500.0, 100.0, 0.9))
    assert float(rows["sskt"][-1]) == pytest.approx(api.tau_half, rel=1e-3)
    assert "(carnahan-starling)" in out
    assert json.loads((tmp_path / "cooling.json").read_text())["g0"] == pytest.approx(api.g0, rel=1e-14)
