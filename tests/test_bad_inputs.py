"""Bad input, command by command: one line that names the parameter or the file, a non-zero exit, no
traceback, and promptly.

Each row of the tables is (command line, files it reads, expected exit code, words the message must
contain). Most rows run in-process through :func:`sskt.cli.main` (cheap); the inputs that used to crash
the interpreter (a segmentation fault, a heap-corruption abort) run in a subprocess, so that a crash
would fail the test instead of the test session. ``test_row_counts`` prints how many rows each command
has.
"""

from __future__ import annotations

import collections
import errno
import math
import re
import warnings
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from _cases import BASE
from sskt.cli import main

#: seconds an in-process row may take (refusals are immediate; the limit catches a hang)
PROMPT_S = 60

SHEAR = {
    "material": {"d": 1e-3, "rho": 2500.0, "k_star": 1e4, "e": 0.7, "mu": 0.3},
    "system": {"n_particles": 200, "phi": 0.5, "seed": 1},
    "initial": {"T_k": 1e-6},
    "run": {"strain": 1.0},
    "flow": {"kind": "shear", "shear_rate": 10.0},
}
MAT = ["--d", "1e-3", "--rho", "2500", "--k", "1e3", "--e", "0.9"]
PREDICT = ["predict", *MAT, "--phi", "0.3", "--T-k", "0.01"]
COOLING = ["cooling", *MAT, "--T-k0", "0.01", "--n-points", "5"]
SHEAR_CMD = ["shear", "--n-phi", "3"]
REGIME = ["regime-map", "--n-k-star", "3", "--n-phi", "3", "--mu", "0.5"]
ANALYZE = ["analyze", "/etc/hostname", "--material", "k=1e3,e=0.9,mu=0", "--quiet"]


# ---------------------------------------------------------------------------- building the rows
def _set(data: dict, dotted: str, value) -> dict:
    out = {s: dict(v) if isinstance(v, dict) else v for s, v in data.items()}
    sec, key = dotted.split(".")
    out.setdefault(sec, {})
    if value is _DROP:
        out[sec].pop(key, None)
    else:
        out[sec][key] = value
    return out


_DROP = object()

#: (dotted key, kind, low end refused or None, high end refused or None); every key of the case schema
CASE_KEYS = [
    ("material.d", float, 0.0, 1e300), ("material.rho", float, -1.0, 1e300), ("material.k", float, 0.0, 1e31),
    ("material.e", float, 0.0, 1.5), ("material.mu", float, -0.1, 1e31),
    ("system.n_particles", int, 1, 10**8), ("system.phi", float, 0.0, 0.7), ("system.seed", int, -1, None),
    ("initial.T_k", float, 0.0, 1e300),
    ("run.dt_per_contact", float, 1.0, 1e10), ("run.duration", float, 0.0, None),
    ("run.sample_every", float, 0.0, None), ("run.sample_every_steps", int, 0, None),
    ("run.average_after", float, -1.0, None),
    ("output.trajectory_every", float, -1.0, None), ("output.checkpoint_every", float, -1.0, None),
    ("contact.kt_over_kn", float, 0.0, 1e31), ("contact.etat_over_etan", float, -1.0, 1e31),
    ("neighbor.skin", float, 0.0, 2.0), ("neighbor.threads", int, -1, None),
]
SHEAR_KEYS = [("material.k_star", float, 0.0, 1e31), ("run.strain", float, 0.0, None),
              ("flow.shear_rate", float, 0.0, 1e31), ("flow.steady_after_strain", float, -1.0, None)]
BOOL_KEYS = ["output.contact_histogram", "contact.clip_attractive"]
STR_KEYS = ["output.folder", "output.trajectory_format", "flow.kind"]

#: values of the wrong type or not finite, for a numeric key
NOT_A_NUMBER = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "true": True, "false": False,
                "string": "1", "list": [1.0], "table": {"x": 1.0}}


def case_rows() -> list[tuple[str, dict, list[str]]]:
    """(id, case data, words) for every key of the case schema and every bad value."""
    rows = []
    for keys, base in ((CASE_KEYS, BASE), (SHEAR_KEYS, SHEAR)):
        for dotted, kind, low, high in keys:
            sec, key = dotted.split(".")
            words = [f"[{sec}] {key}"]
            for name, bad in NOT_A_NUMBER.items():
                rows.append((f"{dotted}={name}", _set(base, dotted, bad), words))
            if kind is int:
                rows.append((f"{dotted}=fraction", _set(base, dotted, 2.5), words + ["integer"]))
            if low is not None:
                rows.append((f"{dotted}=low", _set(base, dotted, low), words + ["range"]))
            if high is not None:
                rows.append((f"{dotted}=high", _set(base, dotted, high), words + ["range"]))
    for dotted in BOOL_KEYS:
        sec, key = dotted.split(".")
        for name, bad in {"one": 1, "string": "true", "float": 0.0}.items():
            rows.append((f"{dotted}={name}", _set(BASE, dotted, bad), [f"[{sec}] {key}", "true or false"]))
    for dotted in STR_KEYS:
        sec, key = dotted.split(".")
        for name, bad in {"number": 1, "bool": True}.items():
            rows.append((f"{dotted}={name}", _set(BASE, dotted, bad), [f"[{sec}] {key}"]))
    rows.append(("flow.kind=unknown", _set(BASE, "flow.kind", "couette"), ["[flow] kind"]))
    rows.append(("output.folder=empty", _set(BASE, "output.folder", ""), ["[output] folder", "at least 1 character"]))
    rows.append(("output.trajectory_format=unknown", _set(BASE, "output.trajectory_format", "vtk"),
                 ["[output] trajectory_format"]))
    # keys and sections
    for dotted in ("material.d", "material.rho", "material.e", "system.n_particles", "system.phi", "initial.T_k"):
        sec, key = dotted.split(".")
        rows.append((f"{dotted}=missing", _set(BASE, dotted, _DROP), [f"[{sec}] {key}", "missing"]))
    rows.append(("material.k=missing", _set(BASE, "material.k", _DROP), ["stiffness", "k"]))
    rows.append(("unknown key", _set(BASE, "material.diameter", 1e-3), ["[material] diameter", "unknown key"]))
    rows.append(("unknown section", {**BASE, "materials": {"d": 1.0}}, ["[materials]", "unknown key"]))
    rows.append(("section not a table", {**BASE, "run": 1.0}, ["[run]"]))
    return rows


def derived_rows() -> list[tuple[str, dict, list[str]]]:
    """Cases whose keys are each valid but which the engine cannot represent or integrate together."""
    rows = []
    for T in (1e3, 1e4, 1e5, 1e8, 1e12, 1e30):
        rows.append((f"hot T_k={T:g}", _set(BASE, "initial.T_k", T), ["[initial] T_k", "must be below", "m^2/s^2"]))
    soft = _set(BASE, "material.k", 1e-2)
    rows.append(("hot for a soft k", _set(soft, "initial.T_k", 1e-2), ["[initial] T_k", "must be below"]))
    rows.append(("hot, coarse step", _set(_set(BASE, "run.dt_per_contact", 5.0), "initial.T_k", 20.0),
                 ["[initial] T_k"]))
    for e in (1e-5, 1e-30, 1e-300):  # t_c, and Δt = t_c/50 with it, grows as ln(1/e)/ω₀
        rows.append((f"e={e:g} at the default step", _set(BASE, "material.e", e),
                     ["[run] dt_per_contact", "[material] e", "must be at least"]))
    rows.append(("dt_per_contact=2", _set(BASE, "run.dt_per_contact", 2.0), ["[run] dt_per_contact", "must be at least"]))
    for data, what in ((SHEAR, "sheared"), (BASE, "periodic")):  # pairs leave the list within a step or two
        rows.append((f"skin=1e-6 {what}", _set(data, "neighbor.skin", 1e-6), ["[neighbor] skin", "must be more than"]))
    fric = _set(BASE, "material.mu", 0.5)
    rows.append(("e=0.01 with friction at the default step", _set(fric, "material.e", 0.01),
                 ["[contact] etat_over_etan", "must be in", "dt_per_contact", "at least"]))
    for r in (1e3, 1e8, 1e30):
        rows.append((f"kt_over_kn={r:g} with friction", _set(fric, "contact.kt_over_kn", r),
                     ["[contact] kt_over_kn", "must be in"]))
    for r in (1e3, 1e30):
        rows.append((f"etat_over_etan={r:g} with friction", _set(fric, "contact.etat_over_etan", r),
                     ["[contact] etat_over_etan", "must be in"]))
    rows.append(("kt_over_kn=inf with friction", _set(fric, "contact.kt_over_kn", math.inf), ["[contact] kt_over_kn"]))
    for r in (1e-7, 1e-200, 1e-300):  # the spring reset at the Coulomb limit, ~1/k_t, would overflow below ~1e-150
        rows.append((f"kt_over_kn={r:g} with friction", _set(fric, "contact.kt_over_kn", r),
                     ["[contact] kt_over_kn", "range", "1e-06"]))
    rows.append(("average_after beyond the end", _set(BASE, "run.average_after", 1.0),
                 ["[run] average_after", "end of the run", "t_end"]))
    rows.append(("average_after past the last sample", _set(BASE, "run.average_after", 1.001e-3), ["[run] average_after"]))
    rows.append(("steady_after_strain beyond the strain", _set(SHEAR, "flow.steady_after_strain", 5.0),
                 ["[flow] steady_after_strain", "total strain"]))
    for dur in (1e300, 1e100):
        rows.append((f"duration={dur:g}", _set(BASE, "run.duration", dur), ["[run] duration", "steps"]))
    rows.append(("strain=1e300", _set(SHEAR, "run.strain", 1e300), ["[run] strain", "steps"]))
    for key in ("run.sample_every", "output.checkpoint_every", "output.trajectory_every"):
        sec, k = key.split(".")
        rows.append((f"{key}=1e300", _set(BASE, key, 1e300), [f"[{sec}] {k}", "steps"]))
    rows.append(("k_star gives k out of range", _set(_set(SHEAR, "material.k_star", 1e30), "flow.shear_rate", 1e20),
                 ["k_star", "N/m"]))
    rows.append(("both k and k_star", _set(SHEAR, "material.k", 1.0), ["k_star"]))
    rows.append(("k_star without shear", _set(_set(BASE, "material.k", _DROP), "material.k_star", 1e3), ["k_star"]))
    rows.append(("strain without shear", _set(_set(BASE, "run.duration", _DROP), "run.strain", 1.0), ["[run] strain"]))
    rows.append(("duration and strain", _set(SHEAR, "run.duration", 1.0), ["duration", "strain"]))
    rows.append(("shear without rate", _set(SHEAR, "flow.shear_rate", _DROP), ["shear_rate"]))
    rows.append(("rate without shear", _set(BASE, "flow.shear_rate", 1.0), ["shear_rate"]))
    rows.append(("two sampling keys", _set(_set(BASE, "run.sample_every", 1e-4), "run.sample_every_steps", 10),
                 ["sample_every"]))
    rows.append(("box too small", _set(BASE, "system.n_particles", 2), ["n_particles", "box"]))
    return rows


def write_case(path: Path, data: dict) -> Path:
    path.write_text(tomli_w.dumps(data))
    return path


def run_main(argv: list[str], capsys) -> tuple[int, str, str]:
    """sskt.cli.main in-process, with an alarm against a hang."""

    def hang(*_):
        raise TimeoutError(f"sskt {' '.join(argv)} took more than {PROMPT_S} s")

    old = signal.signal(signal.SIGALRM, hang)
    signal.alarm(PROMPT_S)
    try:
        rc = main(argv)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line(rc: int, err: str, code: int, words: list[str]) -> None:
    assert rc == code, f"exit {rc} (expected {code}): {err}"
    assert "Traceback" not in err and "internal error" not in err, err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("sskt: warning:")]
    assert len(lines) == 1 and lines[0].startswith("sskt: error:"), err
    for w in words:
        assert w.lower() in lines[0].lower(), f"{w!r} not in: {lines[0]}"


# ---------------------------------------------------------------------------- sskt dem run / deck / sweep
CASE_ROWS = case_rows() + derived_rows()


@pytest.mark.parametrize("name,data,words", CASE_ROWS, ids=[r[0] for r in CASE_ROWS])
def test_dem_run_refuses_bad_case(tmp_path, capsys, name, data, words):
    case = write_case(tmp_path / "case.toml", data)
    rc, out, err = run_main(["dem", "run", str(case), "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert_one_line(rc, err, 2, [str(case)] + words)
    assert not (tmp_path / "o" / "series.csv").exists()


DECK_ROWS = [r for r in CASE_ROWS if r[0].endswith(("=nan", "=true", "=string", "=high")) or r[0].startswith("hot")]


@pytest.mark.parametrize("name,data,words", DECK_ROWS, ids=[r[0] for r in DECK_ROWS])
def test_dem_deck_refuses_bad_case(tmp_path, capsys, name, data, words):
    case = write_case(tmp_path / "case.toml", data)
    rc, out, err = run_main(["dem", "deck", str(case), "--out", str(tmp_path / "o")], capsys)
    assert_one_line(rc, err, 2, [str(case)] + words)


SWEEP_GRID_ROWS = [(n, d, w) for n, d, w in CASE_ROWS if n.endswith(("=nan", "=true", "=string", "=low"))
                   and d is not SHEAR and "shear" not in str(d.get("flow", {}))]


@pytest.mark.parametrize("name,data,words", SWEEP_GRID_ROWS, ids=[r[0] for r in SWEEP_GRID_ROWS])
def test_dem_sweep_names_the_bad_grid_point(tmp_path, capsys, name, data, words):
    dotted = name.split("=")[0]
    sec, key = dotted.split(".")
    from sskt.dem import Case

    good = BASE.get(sec, {}).get(key, Case.model_fields[sec].annotation.model_fields[key].default)
    values = [data[sec][key]] if good is None else [good, data[sec][key]]
    sweep = {"sweep": {"folder": str(tmp_path / "sw")}, "base": BASE, "grid": {dotted: values}}
    f = tmp_path / "sweep.toml"
    f.write_text(tomli_w.dumps(sweep))
    rc, out, err = run_main(["dem", "sweep", str(f)], capsys)
    assert_one_line(rc, err, 2, [str(f), "[grid] point"] + words)


def _sweep_file(tmp_path, **over) -> dict:
    data = {"sweep": {"folder": str(tmp_path / "sw")}, "base": BASE, "grid": {"system.phi": [0.1, 0.2]}}
    for k, v in over.items():
        data[k] = v
    return data


SWEEP_ROWS = [
    ("workers=true", {"sweep": {"workers": True}}, ["[sweep]", "workers"]),
    ("workers=string", {"sweep": {"workers": "2"}}, ["[sweep]", "workers"]),
    ("workers=0", {"sweep": {"workers": 0}}, ["[sweep]", "workers"]),
    ("workers=1.5", {"sweep": {"workers": 1.5}}, ["[sweep]", "workers"]),
    ("np=true", {"sweep": {"np": True}}, ["[sweep]", "np"]),
    ("backend=1", {"sweep": {"backend": 1}}, ["[sweep]", "backend"]),
    ("backend unknown", {"sweep": {"backend": "gromacs"}}, ["[sweep]", "backend"]),
    ("folder=1", {"sweep": {"folder": 1}}, ["[sweep]", "folder"]),
    ("unknown sweep key", {"sweep": {"threads": 2}}, ["[sweep]", "threads"]),
    ("unknown section", {"runs": {}}, ["unknown section", "runs"]),
    ("empty grid", {"grid": {}}, ["[grid]", "empty"]),
    ("grid key without section", {"grid": {"phi": [0.1]}}, ["[grid]", "phi"]),
    ("grid value not a list", {"grid": {"system.phi": 0.1}}, ["[grid]", "list"]),
    ("grid empty list", {"grid": {"system.phi": []}}, ["[grid]", "list"]),
    ("grid unknown key", {"grid": {"system.radius": [1.0]}}, ["[grid] point", "[system] radius"]),
    ("grid unknown section", {"grid": {"sweep.workers": [1, 2]}}, ["[grid] key 'sweep.workers'", "[sweep] is not a section",
                                                                   "material", "neighbor"]),
    ("grid over output.folder", {"grid": {"output.folder": ["a", "b"]}}, ["[grid] key 'output.folder'", "cannot vary"]),
    ("folder empty", {"sweep": {"folder": ""}}, ["[sweep] folder", "at least 1 character"]),
    # one case twice would run twice, into one folder (or two folders of the same case)
    ("grid value twice", {"grid": {"system.phi": [0.1, 0.2, 0.1]}}, ["[grid]", "'system.phi'", "0.1", "more than once"]),
    ("grid int and float", {"grid": {"system.n_particles": [300, 300.0]}}, ["[grid] points", "the same case"]),
    ("base case missing", {"base": {"case": "nope.toml"}}, ["[base] case file", "nope.toml", "does not exist"]),
    ("too long without --yes", {"grid": {"run.duration": [1e-3, 1e3]}}, ["[grid] point", "--yes", "steps"]),
    ("folder under a file", {"sweep": {"folder": "/etc/hostname/sw"}}, ["[sweep] folder", "/etc/hostname"]),
    ("folder /dev/null", {"sweep": {"folder": "/dev/null"}}, ["[sweep] folder", "/dev/null"]),
    ("base case not a string", {"base": {"case": 5}}, ["[base] case = 5", "string"]),
    ("grid not a table", {"grid": 5}, ["grid = 5", "table"]),
    ("base not a table", {"base": 5}, ["base = 5", "table"]),
]


@pytest.mark.parametrize("name,over,words", SWEEP_ROWS, ids=[r[0] for r in SWEEP_ROWS])
def test_dem_sweep_refuses_bad_sweep_file(tmp_path, capsys, name, over, words):
    data = _sweep_file(tmp_path)
    for sec, val in over.items():
        data[sec] = {**data[sec], **val} if sec == "sweep" else val
    f = tmp_path / "sweep.toml"
    f.write_text(tomli_w.dumps(data))
    rc, out, err = run_main(["dem", "sweep", str(f)], capsys)
    assert_one_line(rc, err, 2, words)
    assert not (tmp_path / "sw" / "summary.csv").exists()


# ---------------------------------------------------------------------------- broken files, every reader
BROKEN = {
    "binary": b"\x00\x01\x02\xff\xfe",
    "latin-1": "[material]\nd = 1e-3 # diamètre\n".encode("latin-1"),
    "bad toml": b"[material\nd = 1e-3\n",
    "duplicate key": b"[material]\nd = 1\nd = 2\n",
    "utf-16": "[material]\nd = 1e-3\n".encode("utf-16"),
}
BROKEN_WORDS = {"binary": ["binary"], "latin-1": ["UTF-8", "line 2"], "bad toml": ["not valid TOML"],
                "duplicate key": ["not valid TOML"], "utf-16": ["binary"]}
READERS = {  # command line with {f} for the broken file
    "dem run": ["dem", "run", "{f}", "--out", "{tmp}/o"],
    "dem deck": ["dem", "deck", "{f}", "--out", "{tmp}/o"],
    "dem sweep": ["dem", "sweep", "{f}"],
    "dem sweep base": ["dem", "sweep", "{tmp}/sweep.toml"],
    "cooling --config": ["cooling", "--config", "{f}", *MAT, "--T-k0", "0.01", "--out", "{tmp}/o"],
    "shear --config": ["shear", "--config", "{f}", "--out", "{tmp}/o"],
    "regime-map --config": ["regime-map", "--config", "{f}", "--out", "{tmp}/o"],
}
FILE_ROWS = [(r, b) for r in READERS for b in BROKEN]


@pytest.mark.parametrize("reader,broken", FILE_ROWS, ids=[f"{r}:{b}" for r, b in FILE_ROWS])
def test_broken_files_are_named(tmp_path, capsys, reader, broken):
    f = tmp_path / "broken.toml"
    f.write_bytes(BROKEN[broken])
    if reader == "dem sweep base":
        (tmp_path / "sweep.toml").write_text(tomli_w.dumps(
            {"sweep": {"folder": str(tmp_path / "sw")}, "base": {"case": str(f)}, "grid": {"system.phi": [0.1]}}))
    argv = [a.format(f=f, tmp=tmp_path) for a in READERS[reader]]
    rc, out, err = run_main(argv, capsys)
    assert_one_line(rc, err, 2, [str(f)] + BROKEN_WORDS[broken])


MISSING_ROWS = [
    ("dem run: no file", ["dem", "run", "{tmp}/nope.toml"], ["nope.toml", "does not exist"]),
    ("dem run: a folder", ["dem", "run", "{tmp}"], [""]),
    ("dem run: no case", ["dem", "run"], ["CASE_FILE"]),
    ("dem run --resume: empty folder", ["dem", "run", "--resume", "{tmp}"], ["--resume", "checkpoint"]),
    ("dem run --resume: a file", ["dem", "run", "--resume", "{tmp}/case.toml"], ["--resume"]),
    ("dem sweep: no file", ["dem", "sweep", "{tmp}/nope.toml"], ["nope.toml", "does not exist"]),
    ("dem deck: no file", ["dem", "deck", "{tmp}/nope.toml", "--out", "{tmp}/o"], ["nope.toml", "does not exist"]),
    ("dem collect: no folder", ["dem", "collect", "{tmp}/nope"], ["nope"]),
    ("dem collect: empty folder", ["dem", "collect", "{tmp}"], [""]),
    ("cooling --config: no file", ["cooling", "--config", "{tmp}/nope.toml"], ["nope.toml"]),
    ("dem run --np without lammps", ["dem", "run", "{tmp}/case.toml", "--np", "2", "--out", "{tmp}/o"], ["--np"]),
    ("dem run --threads -1", ["dem", "run", "{tmp}/case.toml", "--threads", "-1"], ["--threads"]),
    ("dem run --backend x", ["dem", "run", "{tmp}/case.toml", "--backend", "x"], ["--backend"]),
    ("dem sweep --workers 0", ["dem", "sweep", "{tmp}/case.toml", "--workers", "0"], ["--workers"]),
    ("reproduce: unknown recipe", ["reproduce", "fig99", "--out", "{tmp}/r"], ["fig99"]),
    ("reproduce: two sizes", ["reproduce", "fig1", "--full", "--quick", "--out", "{tmp}/r"], ["--quick and --full"]),
    ("analyze: no file", ["analyze", "{tmp}/nope.xyz", "--material", "k=1,e=0.9,mu=0", "--out", "{tmp}/a"], ["nope.xyz"]),
    ("analyze: binary trajectory", ["analyze", "{tmp}/bin.xyz", "--material", "k=1,e=0.9,mu=0,d=1e-3,rho=2500",
                                    "--out", "{tmp}/a", "--quiet"], ["bin.xyz", "neither"]),
    ("analyze: truncated trajectory", ["analyze", "{tmp}/trunc.xyz", "--material", "k=1,e=0.9,mu=0,d=1e-3,rho=2500",
                                       "--out", "{tmp}/a", "--quiet"], ["trunc.xyz", "truncated"]),
    ("analyze: empty trajectory", ["analyze", "{tmp}/empty.xyz", "--material", "k=1,e=0.9,mu=0,d=1e-3,rho=2500",
                                   "--out", "{tmp}/a", "--quiet"], ["empty.xyz"]),
    ("analyze: binary case", ["analyze", "{tmp}/trunc.xyz", "--case", "{tmp}/bin.xyz", "--out", "{tmp}/a"],
     ["bin.xyz", "binary"]),
    ("analyze: no material", ["analyze", "{tmp}/trunc.xyz", "--out", "{tmp}/a"], ["material"]),
]


@pytest.mark.parametrize("name,argv,words", MISSING_ROWS, ids=[r[0] for r in MISSING_ROWS])
def test_missing_files_and_bad_options(tmp_path, capsys, name, argv, words):
    write_case(tmp_path / "case.toml", BASE)
    (tmp_path / "bin.xyz").write_bytes(b"\x00\x01\x02binary")
    (tmp_path / "trunc.xyz").write_text('2\nLattice="1 0 0 0 1 0 0 0 1"\nA 0 0 0\n')
    (tmp_path / "empty.xyz").write_text("")
    rc, out, err = run_main([a.format(tmp=tmp_path) for a in argv], capsys)
    assert_one_line(rc, err, 2, [w.format(tmp=tmp_path) for w in words])


# ---------------------------------------------------------------------------- numbers on the command line
def _option_rows(cmd: str, base: list[str], options: dict[str, list[str]]) -> list[tuple[str, list[str], list[str]]]:
    rows = []
    for opt, bad_values in options.items():
        for bad in bad_values:
            argv = list(base)
            if opt in argv:
                argv[argv.index(opt) + 1] = bad
            else:
                argv += [opt, bad]
            rows.append((f"{cmd} {opt} {bad}", argv, [opt.lstrip("-").replace("-", "_").lower()[:4]]))
    return rows


NON_FINITE = ["nan", "inf", "-inf", "1e400", "abc", "true", ""]
OPTION_ROWS = (
    _option_rows("predict", PREDICT, {
        "--d": NON_FINITE + ["0", "-1", "1e31", "1e-31"], "--rho": NON_FINITE + ["0", "1e31"],
        "--k": NON_FINITE + ["0", "1e300"], "--e": NON_FINITE + ["0", "1.5"], "--mu": NON_FINITE + ["-1", "1e31"],
        "--phi": NON_FINITE + ["0", "-0.1", "0.7", "1"], "--T-k": NON_FINITE + ["-1", "1e31", "1e300"],
        "--shear-rate": NON_FINITE + ["-1", "1e300"], "--phi-c": NON_FINITE + ["0.2", "0.3", "0.49"],
        "--models": ["", ",", "sskt,nope"]})
    + _option_rows("cooling", COOLING, {
        "--d": NON_FINITE + ["0", "1e300"], "--rho": ["nan", "0"], "--k": ["inf", "-1", "1e300"], "--e": ["nan", "2"],
        "--phi": NON_FINITE + ["0", "0.9"], "--T-k0": NON_FINITE + ["0", "-1"],
        "--tau-max": NON_FINITE + ["0", "-1", "1e100", "1e300"], "--n-points": ["1", "1e9", "abc", "2.5"],
        "--k-values": ["nan", "1,inf", "abc", "-1", "1e300"], "--phi-c": ["nan", "0.1"]})
    + _option_rows("shear", SHEAR_CMD, {
        "--e": NON_FINITE + ["0", "1", "1.5"], "--d": ["nan", "0", "1e300"], "--rho": ["inf", "-1"],
        "--shear-rate": NON_FINITE + ["0", "1e300"], "--k-star": ["nan", "1,inf", "0", "-1", "abc", ""],
        "--phi-min": ["nan", "0.7"], "--phi-max": ["inf", "0.1"], "--n-phi": ["1", "abc"],
        "--phi-point": ["nan", "inf"], "--g0-f": ["nan", "inf"]})
    + _option_rows("analyze", ANALYZE, {
        "--dt": NON_FINITE, "--shear-rate": NON_FINITE, "--t-from": NON_FINITE, "--t-to": NON_FINITE,
        "--tolerance": NON_FINITE, "--length-scale": NON_FINITE[:4], "--mass-scale": NON_FINITE[:4],
        "--time-scale": NON_FINITE[:4],
        "--material": ["k=nan,e=0.9,mu=0", "k=inf,e=0.9,mu=0", "k", "k=1e3,e=0.9,mu=0,zz=1", "k=abc,e=0.9,mu=0"],
        "--format": ["pdb"], "--units": ["cgs"]})
    + _option_rows("regime-map", REGIME, {
        "--mu": ["nan", "1,inf", "abc", ""], "--e": NON_FINITE + ["0", "2"], "--phi-c": ["nan", "0.5,0.6"],
        "--levels": ["nan", "inf", "abc"], "--k-star-min": ["nan", "0", "-1", "1e20"], "--k-star-max": ["inf", "0.5"],
        "--n-k-star": ["1", "abc"], "--phi-min": ["nan", "0.7"], "--phi-max": ["inf", "0.01"]})
)


@pytest.mark.parametrize("name,argv,words", OPTION_ROWS, ids=[r[0] for r in OPTION_ROWS])
def test_theory_commands_refuse_bad_numbers(tmp_path, capsys, name, argv, words):
    if argv[0] != "predict":
        argv = argv + ["--out", str(tmp_path / "o")]
    rc, out, err = run_main(argv, capsys)
    assert_one_line(rc, err, 2, [])
    assert "nan" not in out.lower().split() and "inf" not in out.lower().split()


@pytest.mark.parametrize("argv", [
    ["predict", *MAT, "--phi", "0.3", "--T-k", "1e30"],
    ["predict", "--d", "1e-30", "--rho", "1e30", "--k", "1e-30", "--e", "0.9", "--phi", "0.6", "--T-k", "1e30",
     "--shear-rate", "1e30"],
    ["predict", "--d", "1e30", "--rho", "1e-30", "--k", "1e30", "--e", "1e-300", "--phi", "1e-9", "--T-k", "1e-300"],
    ["predict", *MAT, "--phi", "0.3", "--T-k", "0", "--json"],
], ids=["T_k=1e30", "extreme-high", "extreme-low", "T_k=0"])
def test_predict_extremes_print_no_nan(capsys, argv):
    """Extreme but representable inputs: numbers, never nan or inf."""
    rc, out, err = run_main(argv, capsys)
    assert rc == 0, err
    assert "nan" not in out.lower() and "inf" not in out.lower().replace("infinity", "")


CONFIG_ROWS = [
    ("cooling", {"e": True}, ["'e'", "number"]), ("cooling", {"material": {"e": True}}, ["'e'", "number"]),
    ("cooling", {"e": "0.9"}, ["'e'", "number"]), ("cooling", {"n_points": 2.5}, ["n_points", "integer"]),
    ("cooling", {"n_points": True}, ["n_points", "integer"]), ("cooling", {"n_points": "5"}, ["n_points", "integer"]),
    ("cooling", {"tau_max": math.inf}, ["tau-max", "finite"]), ("cooling", {"tau_max": math.nan}, ["tau-max"]),
    ("cooling", {"tau_max": 1e300}, ["tau = 1e+300", "out of range"]),
    ("cooling", {"k_values": [1e3, True]}, ["k_values"]), ("cooling", {"models": 1}, ["models", "string"]),
    ("cooling", {"rdf": True}, ["rdf", "string"]), ("cooling", {"bogus": 1}, ["bogus", "unknown key"]),
    ("cooling", {"material": {"sub": {"e": 1}}}, ["sub"]),
    ("shear", {"e": False}, ["'e'", "number"]), ("shear", {"n_phi": 3.0}, ["n_phi", "integer"]),
    ("shear", {"k_star": [1e3, "x"]}, ["k_star"]), ("shear", {"ell": 2}, ["ell", "string"]),
    ("shear", {"phi_min": "0.3"}, ["phi_min", "number"]),
    ("regime-map", {"n_k_star": True}, ["n_k_star", "integer"]), ("regime-map", {"e": "0.7"}, ["'e'", "number"]),
    ("regime-map", {"mu": [0.5, False]}, ["mu"]), ("regime-map", {"H": 1}, ["'h'", "string"]),
    ("regime-map", {"k_star_max": math.inf}, ["k-star-max", "finite"]),
]


@pytest.mark.parametrize("cmd,config,words", CONFIG_ROWS, ids=[f"{c[0]} {c[1]}" for c in CONFIG_ROWS])
def test_config_files_are_typed_strictly(tmp_path, capsys, cmd, config, words):
    f = tmp_path / "config.toml"
    f.write_text(tomli_w.dumps(config))
    base = {"cooling": COOLING, "shear": SHEAR_CMD, "regime-map": REGIME}[cmd]
    drop = ("--e", "0.9") if cmd == "cooling" and ("e" in config or "e" in config.get("material", {})) else ()
    argv = [cmd, "--config", str(f)] + [a for a in base[1:] if a not in drop]
    rc, out, err = run_main(argv + ["--out", str(tmp_path / "o")], capsys)
    assert_one_line(rc, err, 2, words)



def test_an_unknown_config_key_is_answered_with_the_keys_as_the_options_spell_them(tmp_path, capsys):
    """The allowed keys are listed as a config file writes them (``T_k0``, ``J``, as the docs say:
    the option's name without ``--``, ``_`` for ``-``), not folded to lower case."""
    f = tmp_path / "config.toml"
    f.write_text(tomli_w.dumps({"bogus": 1}))
    rc, out, err = run_main(["cooling", "--config", str(f)] + COOLING[1:] + ["--out", str(tmp_path / "o")], capsys)
    assert_one_line(rc, err, 2, ["bogus", "unknown key"])
    allowed = err.split("allowed keys:")[1].split()
    assert "T_k0," in allowed and "J," in allowed and "k_values," in allowed, err
    assert "t_k0," not in allowed and "j," not in allowed, err


def test_a_config_key_given_twice_is_refused_not_resolved_to_the_last(tmp_path, capsys):
    """The same option at the top level and under a table (or as two spellings of one key) is ambiguous:
    refused, naming both places."""
    for text, words in (("e = 0.9\n[material]\ne = 0.8\n", ["'e' at the top level", "'e' in [material]"]),
                        ("T_k0 = 1e-3\nt_k0 = 2e-3\n", ["'T_k0' at the top level", "'t_k0' at the top level"])):
        f = tmp_path / "config.toml"
        f.write_text(text)
        rc, out, err = run_main(["cooling", "--config", str(f)] + COOLING[1:] + ["--out", str(tmp_path / "o")], capsys)
        assert_one_line(rc, err, 2, ["given twice", *words])
        assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------- where the output goes
WRITERS = {
    "predict --out": PREDICT + ["--out", "{o}"],
    "cooling --out": COOLING + ["--out", "{o}"],
    "shear --out": SHEAR_CMD + ["--out", "{o}"],
    "regime-map --out": REGIME + ["--out", "{o}"],
    "dem run --out": ["dem", "run", "{tmp}/case.toml", "--out", "{o}", "--quiet"],
    "dem run [output] folder": ["dem", "run", "{tmp}/folder.toml", "--quiet"],
    "dem deck --out": ["dem", "deck", "{tmp}/case.toml", "--out", "{o}"],
    "dem sweep [sweep] folder": ["dem", "sweep", "{tmp}/sweep.toml"],
    "reproduce --out": ["reproduce", "fig1", "--out", "{o}"],
    "analyze --out": ["analyze", "{tmp}/case.toml", "--material", "k=1e3,e=0.9,mu=0", "--out", "{o}", "--quiet"],
}
PLACES = {
    "/dev/null": ("/dev/null", ["/dev/null"]),
    "under a file": ("{tmp}/case.toml/out", ["case.toml"]),
    "under /dev/null": ("/dev/null/out", ["/dev/null"]),
    "in /proc": ("/proc/sskt-out", ["/proc/sskt-out"]),
    "a file": ("{tmp}/case.toml", ["case.toml"]),
}
WRITE_ROWS = [(w, p) for w in WRITERS for p in PLACES]


@pytest.mark.parametrize("writer,place", WRITE_ROWS, ids=[f"{w}:{p}" for w, p in WRITE_ROWS])
def test_unwritable_output_is_refused_up_front(tmp_path, capsys, writer, place):
    write_case(tmp_path / "case.toml", BASE)
    target = PLACES[place][0].format(tmp=tmp_path)
    write_case(tmp_path / "folder.toml", _set(BASE, "output.folder", target))
    (tmp_path / "sweep.toml").write_text(tomli_w.dumps(
        {"sweep": {"folder": target}, "base": BASE, "grid": {"system.phi": [0.1, 0.2]}}))
    argv = [a.format(tmp=tmp_path, o=target) for a in WRITERS[writer]]
    rc, out, err = run_main(argv, capsys)
    assert_one_line(rc, err, 2, [w.format(tmp=tmp_path) for w in PLACES[place][1]])


@pytest.mark.parametrize("writer", list(WRITERS), ids=list(WRITERS))
def test_permission_denied_is_refused_up_front(tmp_path, capsys, monkeypatch, writer):
    """Tests run as root, which may write anywhere: the refusal of a folder without permission is
    checked by making the write probe fail as it would for another user."""
    import tempfile

    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", kwargs.get("dir") or args[-1])

    write_case(tmp_path / "case.toml", BASE)
    target = str(tmp_path / "locked")
    write_case(tmp_path / "folder.toml", _set(BASE, "output.folder", target))
    (tmp_path / "sweep.toml").write_text(tomli_w.dumps(
        {"sweep": {"folder": target}, "base": BASE, "grid": {"system.phi": [0.1, 0.2]}}))
    monkeypatch.setattr(tempfile, "mkstemp", denied)
    rc, out, err = run_main([a.format(tmp=tmp_path, o=target) for a in WRITERS[writer]], capsys)
    assert_one_line(rc, err, 2, ["locked", "Permission denied"])


DISK_FULL = {
    "predict --out": ("sskt.theory_cli", "write_prediction"),
    "cooling --out": ("sskt.flows.plotting", "write_figure"),
    "shear --out": ("sskt.flows.plotting", "write_figure"),
    "regime-map --out": ("sskt.flows.plotting", "write_figure"),
}


@pytest.mark.parametrize("writer", list(DISK_FULL), ids=list(DISK_FULL))
def test_a_later_os_error_is_one_line_naming_the_path(tmp_path, capsys, monkeypatch, writer):
    import importlib

    mod, attr = DISK_FULL[writer]
    where = str(tmp_path / "o" / "file.csv")

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", where)

    monkeypatch.setattr(importlib.import_module(mod), attr, full)
    rc, out, err = run_main([a.format(tmp=tmp_path, o=tmp_path / "o") for a in WRITERS[writer]], capsys)
    assert_one_line(rc, err, 1, [where, "No space left on device"])


# ---------------------------------------------------------------------------- a run's folder is not replaced unasked
def test_a_fresh_run_into_the_folder_of_another_run_is_refused_unless_overwrite(tmp_path, capsys):
    """A finished run's results, or a checkpoint that --resume would continue, are not replaced by a fresh
    run into the same folder unless --overwrite is given (main() directly: no 60 s alarm over the compile)."""
    case = write_case(tmp_path / "case.toml", BASE)
    other = write_case(tmp_path / "other.toml", _set(BASE, "system.seed", 2))
    out = tmp_path / "o"
    assert main(["dem", "run", str(case), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    rc, _, err = run_main(["dem", "run", str(other), "--out", str(out), "--quiet"], capsys)
    assert_one_line(rc, err, 2, ["--out", "finished run", "summary.json", "--overwrite"])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    (out / "summary.json").unlink()  # as a run killed after its last checkpoint leaves it
    assert (out / "checkpoint.npz").is_file()
    rc, _, err = run_main(["dem", "run", str(other), "--out", str(out), "--quiet"], capsys)
    assert_one_line(rc, err, 2, ["interrupted run", "checkpoint.npz", f"--resume {out}", "--overwrite"])
    rc, _, err = run_main(["dem", "run", str(other), "--out", str(out), "--quiet", "--overwrite"], capsys)
    assert rc == 0, err
    assert "seed = 2" in (out / "case.resolved.toml").read_text()
    assert (out / "summary.json").is_file()


# ---------------------------------------------------------------------------- long runs need --yes
def test_a_run_beyond_the_step_limit_needs_yes(tmp_path, capsys):
    from sskt.dem import case_from_dict

    data = _set(BASE, "run.duration", 1e3)
    steps = case_from_dict(data).n_steps
    case = write_case(tmp_path / "long.toml", data)
    rc, out, err = run_main(["dem", "run", str(case), "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert_one_line(rc, err, 2, ["[run] duration", f"{steps:,}", "--yes"])


def test_python_run_beyond_the_step_limit_needs_confirm():
    from sskt._validate import ParameterError
    from sskt.dem import case_from_dict, run

    with pytest.raises(ParameterError, match="confirm=True"):
        run(case_from_dict(_set(BASE, "run.duration", 1e3)), progress=False)


# ---------------------------------------------------------------------------- threads
def test_more_threads_than_numba_has_run_on_those_it_has_and_say_so(tmp_path, capsys):
    """--threads and [neighbor] threads above Numba's thread count run on that count, with one warning
    naming the parameter, the count asked for and the count used; a count Numba has runs silently."""
    import warnings as _w

    import numba

    from sskt.dem import case_from_dict, run

    have = numba.config.NUMBA_NUM_THREADS
    case = write_case(tmp_path / "case.toml", BASE)
    rc, out, err = run_main(["dem", "run", str(case), "--out", str(tmp_path / "o"), "--quiet", "--threads",
                             str(have + 6)], capsys)
    assert rc == 0, err
    said = [ln for ln in err.splitlines() if "asked" in ln]
    assert said == [f"sskt: warning: threads = {have + 6} (--threads) asked, {have} available to Numba: running on "
                    f"{have}"], err
    assert f"threads = {have + 6} (--threads) asked" in (tmp_path / "o" / "run.log").read_text()
    with pytest.warns(UserWarning, match=rf"^\[neighbor\] threads = {have + 1} asked, {have} available to Numba: "
                                         rf"running on {have}$"):
        res = run(case_from_dict(_set(BASE, "neighbor.threads", have + 1)), progress=False)
    assert res.summary["run"]["threads"] == have
    with _w.catch_warnings():
        _w.simplefilter("error")
        run(case_from_dict(_set(BASE, "neighbor.threads", have)), progress=False)


@pytest.mark.parametrize("threads", [-1, 1.5, True])
def test_python_run_with_a_thread_count_that_is_not_one_is_refused_before_any_file(tmp_path, threads):
    from sskt._validate import ParameterError
    from sskt.dem import case_from_dict, run

    with pytest.raises(ParameterError, match=r"threads = .* must be an integer >= 0"):
        run(case_from_dict(BASE), out=tmp_path / "o", threads=threads, progress=False)
    assert not (tmp_path / "o").exists()


def test_a_gas_too_dilute_for_the_initial_packing_is_refused_naming_phi(tmp_path, capsys):
    """The packing's cell grid grows as n_particles/phi: at phi = 1e-7, 300 particles would need 61 GiB."""
    case = write_case(tmp_path / "case.toml", _set(_set(BASE, "system.phi", 1e-7), "system.n_particles", 300))
    rc, out, err = run_main(["dem", "run", str(case), "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert_one_line(rc, err, 2, ["memory", "GiB", "cell grid", "[system] phi = 1e-07"])


def test_a_regime_map_beyond_memory_is_refused_and_a_contour_off_the_grid_is_said(tmp_path, capsys):
    rc, out, err = run_main(["regime-map", "--n-k-star", "100000", "--n-phi", "100000", "--mu", "0.5", "--out",
                             str(tmp_path / "r")], capsys)
    assert_one_line(rc, err, 2, ["n_k_star = 100000", "n_phi = 100000", "GiB"])
    rc, out, err = run_main([*REGIME, "--levels", "1e30", "--out", str(tmp_path / "r2")], capsys)
    assert rc == 0 and "nan" not in out and "n/a" in out and "no point of the grid" in err


def test_a_run_beyond_memory_is_refused_with_the_estimate(tmp_path, capsys, monkeypatch):
    from sskt.dem.run import limits

    monkeypatch.setattr(limits, "available_memory", lambda: 50_000)
    case = write_case(tmp_path / "case.toml", BASE)
    rc, out, err = run_main(["dem", "run", str(case), "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert_one_line(rc, err, 2, ["memory", "MiB", "n_particles = 200"])


@pytest.mark.parametrize("data", [BASE, SHEAR, _set(SHEAR, "material.mu", 0.0), _set(BASE, "system.phi", 0.01),
                                  _set(BASE, "system.phi", 0.001)],
                         ids=["gas", "sheared-frictional", "sheared", "dilute", "very-dilute"])
def test_the_memory_estimate_is_about_what_the_engine_holds(data):
    """The estimate is above the engine's own array bytes and within a factor 2.5 of them, for every
    boundary and contact law, and in a dilute gas, whose largest array is the cell grid."""
    from sskt.dem import case_from_dict, initial_state
    from sskt.dem.engine.contact import ContactParams
    from sskt.dem.engine.engine import Engine
    from sskt.dem.engine.friction import FrictionParams
    from sskt.dem.run.limits import memory_estimate

    case = case_from_dict(_set(data, "system.n_particles", 2000))
    mat = case.material_obj()
    rate = case.flow.shear_rate if case.flow.kind == "shear" else 0.0
    eng = Engine(initial_state(case), ContactParams.from_material(mat), case.dt, case.neighbor.skin * mat.d,
                 shear_rate=rate, friction=FrictionParams.from_material(mat) if mat.mu > 0 else None)
    est = memory_estimate(case)
    assert eng.memory_bytes() < est < 2.5 * eng.memory_bytes()


def test_the_memory_estimate_of_a_run_from_a_given_state_counts_the_state_s_particles(monkeypatch, tmp_path):
    """A given state of more particles than the case's n_particles (in its own box) is estimated, and refused,
    with its own N: the memory check does not pass it on the case's smaller count."""
    from sskt._validate import ParameterError
    from sskt.dem import State, case_from_dict
    from sskt.dem.run import limits
    from sskt.dem.run.runner import run as dem_run

    case = case_from_dict(_set(BASE, "system.n_particles", 8))
    k = 10
    box = k * 2e-3
    g = (np.arange(k) + 0.5) * (box / k)
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    n = len(x)
    m = 2500.0 * math.pi * 1e-9 / 6
    st = State(x=x, v=np.zeros((n, 3)), radius=np.full(n, 5e-4), mass=np.full(n, m), box=np.full(3, box))
    own = limits.memory_estimate(case)
    with_state = limits.memory_estimate(case, st)
    assert with_state > 3 * own
    monkeypatch.setattr(limits, "available_memory", lambda: 2 * own)
    with pytest.raises(ParameterError, match=f"the given state's N = {n}"):
        dem_run(case, state=st, progress=False)
    # a run of that state resumed: the check is of the checkpoint's particles, not the case's
    monkeypatch.undo()
    often = case_from_dict(_set(_set(BASE, "system.n_particles", 8), "output.checkpoint_every", 1e-9))
    dem_run(often, state=st, out=tmp_path / "r", progress=False, stop_after_steps=st.step + 2 * often.sample_every_steps)
    monkeypatch.setattr(limits, "available_memory", lambda: 2 * own)
    with pytest.raises(ParameterError, match=f"the checkpoint's state's N = {n}"):
        dem_run(None, resume=tmp_path / "r", progress=False)


# ---------------------------------------------------------------------------- given states (Python)
def _state(n=64, box=8e-3, seed=0):
    from sskt.dem import State

    rng = np.random.default_rng(seed)
    g = np.arange(4) * (box / 4) + box / 8
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)[:n]
    m = 2500.0 * math.pi * 1e-9 / 6
    return State(x=x, v=0.01 * rng.standard_normal((n, 3)), radius=np.full(n, 5e-4), mass=np.full(n, m),
                 box=np.full(3, box))


STATE_ROWS = [
    ("NaN velocity", lambda s: s.v.__setitem__((3, 1), math.nan), ["velocity", "v of particle 3", "finite"]),
    ("inf velocity", lambda s: s.v.__setitem__((5, 0), math.inf), ["v of particle 5"]),
    ("NaN position", lambda s: s.x.__setitem__((2, 2), math.nan), ["x of particle 2"]),
    ("outside the box", lambda s: s.x.__setitem__((7, 0), -1e-3), ["particle 7", "outside the box"]),
    ("beyond the box", lambda s: s.x.__setitem__((7, 1), 9e-3), ["particle 7", "outside the box"]),
    ("coincident", lambda s: s.x.__setitem__(9, s.x[8]), ["particles", "same position"]),
    ("nearly coincident", lambda s: s.x.__setitem__(9, s.x[8] + 1e-5), ["particles", "apart"]),
    ("too fast", lambda s: s.v.__setitem__((4, 0), 1e4), ["particle 4", "m/s", "resolve"]),
    ("NaN time", lambda s: setattr(s, "t", math.nan), ["time t = nan", "finite and >= 0"]),
    ("negative step", lambda s: setattr(s, "step", -3), ["step = -3", "finite and >= 0"]),
    ("step past counting", lambda s: setattr(s, "step", 2**53), ["step 9007199254740992", "counted exactly"]),
    # one sphere of radius 2 mm: the list's cutoff 2 r_max + skin = 4.1 mm is more than half the 8 mm box
    ("radius too large for the box", lambda s: setattr(s, "radius", np.where(np.arange(s.n) == 10, 2e-3, s.radius)),
     ["largest radius 0.002 m", "[neighbor] skin", "0.0041 m", "must exceed twice", "below 0.00195 m"]),
]


@pytest.mark.parametrize("name,spoil,words", STATE_ROWS, ids=[r[0] for r in STATE_ROWS])
def test_a_bad_given_state_is_refused_before_any_step(tmp_path, name, spoil, words):
    from sskt._validate import ParameterError
    from sskt.dem import case_from_dict, run

    case = case_from_dict(_set(_set(BASE, "system.n_particles", 64), "system.phi", 0.13))
    state = _state()
    spoil(state)
    with pytest.raises(ParameterError) as info:
        run(case, state=state, out=tmp_path / "o", progress=False)
    msg = str(info.value).replace("velocity", "v")
    for w in words:
        assert w.replace("velocity", "v") in msg, msg
    assert not (tmp_path / "o" / "series.csv").exists()


def test_an_engine_that_heats_mid_run_stops_with_one_clear_error():
    """A state heated far beyond what the step resolves (here by hand, in a run by an instability)
    stops the engine with its error, before the wrap or the cell sort can go wrong."""
    from sskt.dem.engine.contact import ContactParams
    from sskt.dem.engine.engine import Engine, EngineError
    from sskt.dem import case_from_dict, initial_state

    case = case_from_dict(BASE)
    eng = Engine(initial_state(case), ContactParams.from_material(case.material_obj()), case.dt,
                 case.neighbor.skin * case.material.d)
    eng.advance(5)
    eng.v *= 1e5  # |v| ~ 10 m/s -> 1e6 m/s: several box lengths per step
    eng.vmax = math.inf
    with pytest.raises(EngineError, match="faster than|too coarse for these speeds"):
        eng.advance(3)
    # a state as fast but without contacts to lose: the speed check itself stops it
    eng2 = Engine(initial_state(case), ContactParams.from_material(case.material_obj()), case.dt,
                  case.neighbor.skin * case.material.d)
    eng2.advance(1)
    eng2.v[:] = 0.0
    eng2.v[0] = [1e6, 0.0, 0.0]  # one particle a few box lengths per step, through empty space
    eng2.vmax = math.inf
    with pytest.raises(EngineError, match="faster than"):
        eng2.advance(1)


@pytest.mark.filterwarnings("ignore:.*resolves a contact coarsely")  # the steps of e = 1 and 0.5 are coarse
@pytest.mark.parametrize("e, mu, kt", [(1e-5, 0.0, None), (1e-3, 0.0, None), (1.0, 0.0, None), (0.01, 0.5, None),
                                       (1e-4, 0.5, None), (0.9, 0.5, 1e3), (0.5, 0.3, 0.01)])
def test_the_step_a_refusal_asks_for_is_the_coarsest_that_runs(e, mu, kt):
    """A step too coarse for the contact is refused naming the smallest [run] dt_per_contact that works (to
    its three digits), and for friction the largest etat_over_etan or kt_over_kn at this step: each is
    accepted, and a step or a ratio 1 % beyond it is refused again."""
    from sskt._validate import ParameterError
    from sskt.dem import case_from_dict

    case = _set(_set(BASE, "material.e", e), "material.mu", mu)
    if kt is not None:
        case = _set(case, "contact.kt_over_kn", kt)

    def refusal(data):
        try:
            case_from_dict(data)
        except ParameterError as err:
            return str(err)
        return None

    n = {1.0: 3.0, 0.5: 6.0}.get(e, 50.0)  # the coarsest steps that are refused at these e
    msg = refusal(_set(case, "run.dt_per_contact", n))
    assert msg is not None
    n_min = float(re.search(r"at least ([0-9.e+]+)", msg).group(1))
    assert n_min > n
    assert refusal(_set(case, "run.dt_per_contact", n_min)) is None
    assert refusal(_set(case, "run.dt_per_contact", 0.99 * n_min)) is not None
    at_n = _set(case, "run.dt_per_contact", n)
    for key in ("etat_over_etan", "kt_over_kn"):
        if f"[contact] {key}" in msg:
            bound = float(re.search(r"must be in \[[0-9.e+-]+, ([0-9.e+-]+)\]", msg).group(1))
            assert refusal(_set(at_n, f"contact.{key}", bound)) is None
            assert refusal(_set(at_n, f"contact.{key}", 1.01 * bound)) is not None
            break
    else:
        assert mu == 0.0 or "[run] dt_per_contact" in msg, msg


@pytest.mark.filterwarnings("ignore:.*resolves a contact coarsely")
def test_a_too_hot_start_is_told_the_fix_that_helps():
    """The fastest particle is limited by the overlap of a head-on hit (set by k alone) or by its approach
    per step (set by Δt too): the refusal suggests a finer step only where the step is what binds."""
    from sskt._validate import ParameterError
    from sskt.dem import case_from_dict

    hot = _set(BASE, "initial.T_k", 100.0)
    for n, step_helps in ((50.0, False), (5.0, True)):
        with pytest.raises(ParameterError) as info:
            case_from_dict(_set(hot, "run.dt_per_contact", n))
        msg = str(info.value)
        assert "[initial] T_k" in msg and "[material] k" in msg, msg
        assert ("dt_per_contact" in msg) == step_helps, msg


def test_a_skin_a_step_crosses_is_refused_and_the_one_it_asks_for_is_accepted():
    from sskt._validate import ParameterError
    from sskt.dem import case_from_dict

    for data in (SHEAR, BASE):
        with pytest.raises(ParameterError) as info:
            case_from_dict(_set(data, "neighbor.skin", 1e-6))
        need = float(re.search(r"must be more than ([0-9.e+-]+)", str(info.value)).group(1))
        case_from_dict(_set(data, "neighbor.skin", 1.01 * need))
        with pytest.raises(ParameterError, match=r"\[neighbor\] skin"):
            case_from_dict(_set(data, "neighbor.skin", 0.99 * need))


@pytest.mark.parametrize("shear_rate", [4e5, 1e6])
def test_a_shear_no_skin_can_hold_asks_for_a_shorter_step_that_is_accepted(shear_rate):
    # at 4e5 1/s the skin needed is above the largest allowed (1 d); at 1e6 1/s the shear moves a layer more
    # than its spacing per step and no skin at all would do (the message asked for a skin "more than inf")
    from sskt._validate import ParameterError
    from sskt.dem import case_from_dict

    data = _set(_set(_set(BASE, "flow.kind", "shear"), "flow.shear_rate", shear_rate), "run.duration", _DROP)
    data = _set(data, "run.strain", 1.0)
    with pytest.raises(ParameterError) as info:
        case_from_dict(data)
    msg = str(info.value)
    assert "[neighbor] skin" in msg and "inf" not in msg and "no skin up to the largest, 1 d" in msg, msg
    n = float(re.search(r"dt_per_contact = 50 must be more than ([0-9.e+-]+)", msg).group(1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a run shorter than one step
        case_from_dict(_set(data, "run.dt_per_contact", n))
        with pytest.raises(ParameterError, match=r"\[neighbor\] skin"):
            case_from_dict(_set(data, "run.dt_per_contact", 0.99 * n))


def test_a_pair_that_separates_by_more_than_the_skin_in_one_step_is_called_a_coarse_step_not_a_bug():
    """A contact's two particles each move at most the displacement bound since the last build, so the
    pair separates by up to twice it: a pair in contact that leaves the list while each of its particles
    moved between half the skin and the skin is the step being too coarse, not an engine fault."""
    from sskt import Material
    from sskt.dem.engine.contact import ContactParams
    from sskt.dem.engine.engine import Engine, EngineError
    from sskt.dem.engine.state import State

    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)
    L = 12 * mat.d
    dt = mat.contact_time / 50
    u = 0.06 * mat.d / dt  # each 0.06 d per step: the pair 0.12 d apart after one step, skin 0.1 d
    x = np.array([[0.5 * L - 0.499 * mat.d, 0.5 * L, 0.5 * L], [0.5 * L + 0.499 * mat.d, 0.5 * L, 0.5 * L]])
    st = State(x=x, v=np.array([[-u, 0.0, 0.0], [u, 0.0, 0.0]]), radius=0.5 * mat.d, mass=mat.mass,
               box=np.full(3, L))
    eng = Engine(st, ContactParams.from_material(mat), dt=dt, skin=0.1 * mat.d)
    with pytest.raises(EngineError) as info:
        eng.advance(5)
    msg = str(info.value)
    assert "too coarse for these speeds" in msg and "dt_per_contact" in msg, msg
    assert "bug" not in msg, msg


def test_wrap_handles_any_number_of_box_lengths():
    from sskt.dem.engine.space import wrap

    L = 2.0
    for x in (-7.3, -2.0, -1e-17, 0.0, 1.999, 2.0, 4.5, 1e6, -1e6):
        y = wrap(x, L)
        assert 0.0 <= y < L, (x, y)
        gap = abs(y - x % L)
        assert min(gap, L - gap) < 1e-9 * max(1.0, abs(x)), (x, y)


# ---------------------------------------------------------------------------- solvers (Python)
def test_cooling_to_an_absurd_tau_is_refused_promptly():
    from sskt import Material
    from sskt._validate import ParameterError
    from sskt.flows import homogeneous_cooling

    mat = Material(d=1e-3, rho=2500.0, k=1e3, e=0.9)
    for tau in (1e97, 1e150, 1e300):
        with pytest.raises(ParameterError, match=r"tau = .* is out of range: must be in \[0, "):
            homogeneous_cooling("sskt", 0.2, 1e-2, tau=[0.0, tau], material=mat)
    r = homogeneous_cooling("sskt", 0.2, 1e-2, tau=[0.0, 1e90], material=mat)
    assert np.all(np.isfinite(r.theta)) and 0 < r.theta[-1] < 1e-170


# ---------------------------------------------------------------------------- crashes, in a subprocess
CRASH_ROWS = [
    ("hot T_k=1e8", _set(BASE, "initial.T_k", 1e8), ["[initial] T_k"]),
    ("hot T_k=1e10 shear", _set(SHEAR, "initial.T_k", 1e10), ["[initial] T_k"]),
    ("kt_over_kn=inf, friction", _set(_set(BASE, "material.mu", 0.5), "contact.kt_over_kn", math.inf),
     ["[contact] kt_over_kn"]),
    ("kt_over_kn=1e300, friction", _set(_set(BASE, "material.mu", 0.5), "contact.kt_over_kn", 1e300),
     ["[contact] kt_over_kn"]),
    ("d=1e300", _set(BASE, "material.d", 1e300), ["[material] d"]),
    ("duration=inf", _set(BASE, "run.duration", math.inf), ["[run] duration"]),
    ("steps=1e10", _set(BASE, "run.duration", 1e10 * 1.6e-6), ["--yes"]),
]


@pytest.mark.parametrize("name,data,words", CRASH_ROWS, ids=[r[0] for r in CRASH_ROWS])
def test_inputs_that_crashed_the_process_are_refused(tmp_path, name, data, words):
    case = write_case(tmp_path / "case.toml", data)
    p = subprocess.run([sys.executable, "-m", "sskt", "dem", "run", str(case), "--out", str(tmp_path / "o"), "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert_one_line(p.returncode, p.stderr, 2, words)


# ---------------------------------------------------------------------------- a sweep with a failing case
def failing_runner(case_toml: str, folder: str, backend: str, np: int) -> dict:
    import tomllib

    data = tomllib.loads(case_toml)
    if data["system"]["phi"] > 0.15:
        raise RuntimeError("this case fails")
    return {"mean": {"T_k": 1.0}, "run": {"backend": backend}}


def test_sweep_exits_nonzero_and_names_the_failed_cases(tmp_path, capsys, monkeypatch):
    import importlib

    sweep_mod = importlib.import_module("sskt.dem.run.sweep")

    monkeypatch.setattr(sweep_mod, "run_point", failing_runner)
    f = tmp_path / "sweep.toml"
    f.write_text(tomli_w.dumps({"sweep": {"folder": str(tmp_path / "sw")}, "base": BASE,
                                "grid": {"system.phi": [0.1, 0.2, 0.3]}}))
    rc, out, err = run_main(["dem", "sweep", str(f)], capsys)
    assert_one_line(rc, err, 1, ["2 of 3", "phi=0.2", "phi=0.3", "this case fails"])
    assert "done   phi=0.1" in out  # the others ran


# ---------------------------------------------------------------------------- the tally
def test_row_counts(capsys):
    """How many bad inputs each command is tried with (printed with ``pytest -s``)."""
    tally = collections.Counter()
    tally["dem run"] += len(CASE_ROWS) + len(CRASH_ROWS) + 2  # + the step and memory limits
    # given states, FrictionParams, confirm, heating, wrap, tau, and the rest of the API
    tally["python api"] += len(STATE_ROWS) + 5 + 4 + len(API_ROWS)
    tally["dem deck"] += len(DECK_ROWS)
    tally["dem sweep"] += len(SWEEP_GRID_ROWS) + len(SWEEP_ROWS) + 1
    for r, _ in FILE_ROWS:
        tally[" ".join(r.split()[:2]) if r.startswith("dem") else r.split()[0]] += 1
    for name, argv, _ in MISSING_ROWS:
        tally[" ".join(argv[:2]) if argv[0] == "dem" else argv[0]] += 1
    for name, argv, _ in OPTION_ROWS:
        tally[argv[0]] += 1
    for cmd, _, _ in CONFIG_ROWS:
        tally[cmd] += 1
    for w, _ in WRITE_ROWS:
        tally[" ".join(w.split()[:2]) if w.startswith("dem") else w.split()[0]] += 1
    for w in list(WRITERS) + list(DISK_FULL):
        tally[" ".join(w.split()[:2]) if w.startswith("dem") else w.split()[0]] += 1
    with capsys.disabled():
        print("\nbad inputs tried, by command: " + ", ".join(f"{k} {v}" for k, v in sorted(tally.items()))
              + f"; total {sum(tally.values())}")
    assert sum(tally.values()) > 400


ENGINE_SCRIPT = """
import dataclasses, math, sys
from sskt._validate import ParameterError
from sskt.dem import case_from_dict, initial_state
from sskt.dem.engine.contact import ContactParams
from sskt.dem.engine.engine import Engine
from sskt.dem.engine.friction import FrictionParams
case = case_from_dict({"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9, "mu": 0.5},
                       "system": {"n_particles": 200, "phi": 0.2, "seed": 1}, "initial": {"T_k": 0.01},
                       "run": {"duration": 1e-3}})
mat = case.material_obj()
fp = dataclasses.replace(FrictionParams.from_material(mat), **{sys.argv[1]: float(sys.argv[2])})
try:
    Engine(initial_state(case), ContactParams.from_material(mat), case.dt, 1e-4, friction=fp)
except ParameterError as exc:
    print(exc)
    sys.exit(2)
"""


@pytest.mark.parametrize("field,value", [("k_t", "inf"), ("k_t", "1e12"), ("eta_t", "nan"), ("eta_t", "1e6"),
                                         ("mu", "inf")])
def test_the_frictional_engine_refuses_unresolvable_tangential_parameters(field, value):
    """Python users can build FrictionParams by hand: the engine itself refuses what it cannot
    integrate (k_t = inf ended in a segmentation fault inside the kernel)."""
    p = subprocess.run([sys.executable, "-c", ENGINE_SCRIPT, field, value], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr[-2000:]
    assert field in p.stdout or "tangential" in p.stdout, p.stdout


@pytest.mark.parametrize("value", [0.3, np.float64(0.3), np.asarray(0.3), np.array([0.1, 0.3]), [0.2, 0.4]])
def test_a_single_number_takes_the_quick_check_and_gets_the_same_answer(value):
    """One float64 number is range-checked without NumPy's array machinery (a jackknife evaluates the
    models thousands of times); it must return what the general check returns, and refuse the same."""
    from sskt import _validate as v

    got = v.in_range("phi", value, 0.0, 0.64)
    assert isinstance(got, np.ndarray) and got.dtype == np.float64
    assert np.array_equal(got, np.asarray(value, dtype=np.float64))
    assert np.array_equal(v.positive("T_k", value), got) and np.array_equal(v.non_negative("T_k", value), got)
    if type(value) is np.ndarray:
        assert got is value  # as np.asarray gives it back
    for bad, check in [(0.0, lambda x: v.positive("k", x)), (-1e-300, lambda x: v.non_negative("T_k", x)),
                       (0.64, lambda x: v.in_range("phi", x, 0.0, 0.64)),
                       (1.0 + 1e-16 * 3, lambda x: v.restitution(x)), (math.inf, lambda x: v.positive("k", x)),
                       (math.nan, lambda x: v.non_negative("T_k", x)), (math.nan, lambda x: v.restitution(x))]:
        for form in (bad, np.float64(bad), np.asarray(bad)):
            with pytest.raises(v.ParameterError):
                check(form)
    assert float(v.restitution(1.0)) == 1.0 and float(v.at_most("x", 2.0, 2.0)) == 2.0  # closed ends
    with pytest.raises(v.ParameterError, match=r"e = 0 is out of range: must be in \(0, 1\]"):
        v.restitution(0.0)


def test_a_sheared_run_too_short_for_error_bars_prints_no_nan(tmp_path, capsys):
    """A sheared run whose steady window holds too few samples for a standard error prints its means
    without "± nan", and says why and what to change. (Not under :func:`run_main`'s alarm: the run may
    have to compile the sheared frictional kernels first.)"""
    data = _set(_set(_set(SHEAR, "run.strain", 0.05), "run.sample_every", 0.01), "flow.steady_after_strain", 0.01)
    case = write_case(tmp_path / "case.toml", data)
    rc = main(["dem", "run", str(case), "--out", str(tmp_path / "o"), "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    line = next(ln for ln in out.splitlines() if ln.startswith("steady shear:"))
    assert "nan" not in line.lower() and "T_star = " in line, line
    assert "no error bar" in err and "sample_every" in err, err


def test_a_given_state_whose_lightest_pair_the_step_resolves_coarsely_is_warned_of(tmp_path):
    """Spheres of a third of the material's radius (one density) have contacts √27 times shorter than
    t_c: at t_c/50 their pair gets 9.6 steps; the run says so and names the dt_per_contact for 20."""
    import warnings as _w

    from sskt.dem import State, case_from_dict, run

    case = case_from_dict(_set(_set(BASE, "system.n_particles", 64), "system.phi", 0.13))
    st = _state()
    r = np.where(np.arange(st.n) % 2 == 0, 5e-4, 5e-4 / 3)
    poly = State(x=st.x, v=st.v, radius=r, mass=2500.0 * 4.0 / 3.0 * math.pi * r**3, box=st.box)
    with pytest.warns(UserWarning, match=r"lightest pair .* 9\.62 time steps only.*dt_per_contact = 104"):
        run(case, state=poly, progress=False)
    with _w.catch_warnings():
        _w.simplefilter("error")
        run(case, state=_state(), progress=False)


def test_a_given_state_whose_lightest_pair_the_step_cannot_integrate_is_refused_before_any_file(tmp_path):
    """Spheres of a tenth of the material's radius (one density): their pair's contact is 1000^½ times
    faster than the material's, beyond what t_c/50 integrates; refused before the folder is made, with the
    dt_per_contact the lightest pair needs."""
    from sskt._validate import ParameterError
    from sskt.dem import State, case_from_dict, run

    case = case_from_dict(_set(_set(BASE, "system.n_particles", 64), "system.phi", 0.13))
    st = _state()
    r = np.where(np.arange(st.n) % 2 == 0, 5e-4, 5e-5)
    poly = State(x=st.x, v=0.0 * st.v, radius=r, mass=2500.0 * 4.0 / 3.0 * math.pi * r**3, box=st.box)
    with pytest.warns(UserWarning, match="lightest pair"), pytest.raises(ParameterError) as info:
        run(case, state=poly, out=tmp_path / "o", progress=False)
    msg = str(info.value)
    assert "lightest pair" in msg and "dt_per_contact = 50 must be at least" in msg and "\n" not in msg
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------- the Python API
def _api_rows() -> list[tuple[str, object, list[str]]]:
    from sskt import Material, model, rdf
    from sskt.flows import (contour_closed_form, correlation_length, haff_theta, homogeneous_cooling, regime_map,
                            sskt_cooling_theta, sskt_cooling_time, steady_shear)
    from sskt.theory import scales

    m = Material(d=1e-3, rho=2500.0, k=1e3, e=0.7)
    s = model("sskt", m)
    two = np.array([0.1, 0.2])
    return [
        # an array, a list, None or a boolean where one number is expected
        ("Material d array", lambda: Material(d=np.array([1e-3]), rho=2500.0, k=1e3, e=0.7), ["d", "single number"]),
        ("Material d list", lambda: Material(d=[1e-3, 2e-3], rho=2500.0, k=1e3, e=0.7), ["d", "single number"]),
        ("Material d None", lambda: Material(d=None, rho=2500.0, k=1e3, e=0.7), ["d", "number", "None"]),
        ("Material e True", lambda: Material(d=1e-3, rho=2500.0, k=1e3, e=True), ["e", "number", "True"]),
        ("torquato phi_c array", lambda: rdf.torquato(0.3, phi_c=[0.6, 0.7]), ["phi_c", "single number"]),
        ("g0 phi True", lambda: rdf.carnahan_starling(True), ["phi", "number"]),
        ("g0 phi [0.1, nan]", lambda: rdf.carnahan_starling([0.1, np.nan]), ["phi", "nan at index 1"]),
        ("scales.tc_over_tf T_k array", lambda: scales.tc_over_tf(m, 0.3, two), ["T_k", "single number"]),
        ("scales.haff_rate phi list", lambda: scales.haff_rate(m, [0.1, 0.2], 1e-2), ["phi", "single number"]),
        ("steady_shear rate array", lambda: steady_shear("sskt", 0.3, two, material=m), ["shear_rate", "single number"]),
        ("regime_map e array", lambda: regime_map(0.5, two, [0.3, 0.4], [1e2, 1e3]), ["e", "single number"]),
        ("contour level array", lambda: contour_closed_form(0.5, two, 0.7, 0.5, 0.587), ["level", "single number"]),
        ("cooling T_k0 array", lambda: homogeneous_cooling("sskt", 0.2, two, tau=[0, 1], material=m), ["T_k0", "single"]),
        ("summary phi array", lambda: s.summary(two, 1e-2), ["phi", "single number"]),
        # shapes that do not broadcast
        ("pressure phi (2,) T_k (3,)", lambda: s.pressure(two, [1e-2, 1e-3, 1e-4]), ["phi", "T_k", "broadcast"]),
        ("steady_shear phi (2,) T_k (3,)", lambda: steady_shear("sskt", two, 1.0, material=m, T_k=[1.0, 2.0, 3.0]),
         ["phi", "T_k", "broadcast"]),
        ("correlation length (3,) for phi (2,)",
         lambda: steady_shear("sskt", [0.3, 0.4], 1.0, material=m, correlation_length=np.ones(3)),
         ["correlation length", "shape"]),
        ("correlation length callable nan",
         lambda: steady_shear("sskt", [0.3, 0.4], 1.0, material=m, correlation_length=lambda p: p * np.nan),
         ["correlation length", "finite"]),
        # magnitudes beyond float64's reach of the closures
        ("pressure T_k 1e300", lambda: s.dissipation(0.3, 1e300), ["T_k", "1e+30"]),
        ("shear_stress rate 1e300", lambda: s.shear_stress(0.3, 1e-2, 1e300), ["shear_rate", "1e+30"]),
        ("steady_shear rate 1e300", lambda: steady_shear("sskt", 0.3, 1e300, material=m), ["shear_rate", "1e+30"]),
        ("steady_shear ell 1e-300", lambda: steady_shear("sskt", 0.3, 1.0, material=m, correlation_length=1e-300),
         ["correlation length", "1e-30"]),
        ("garzo-dufty J at phi 1e-200", lambda: model("sskt", m, J="garzo-dufty").J(1e-200), ["phi", "garzo-dufty"]),
        ("dense J phi out of range", lambda: s.J(0.7), ["phi", "0.64"]),
        ("T_k_for_tc_over_tf 1e300", lambda: scales.T_k_for_tc_over_tf(m, 0.3, 1e300), ["tc_over_tf", "T_k", "1e+30"]),
        ("k_for_tc_over_tf 1e300", lambda: scales.k_for_tc_over_tf(m, 0.3, 1e-2, 1e300), ["tc_over_tf", "k", "N/m"]),
        ("k_for_tc_over_tf 1e-300", lambda: scales.k_for_tc_over_tf(m, 0.3, 1e-2, 1e-300), ["tc_over_tf", "k", "N/m"]),
        # the closed-form cooling laws
        ("haff_theta tau -3", lambda: haff_theta(-3.0), ["tau", ">= 0"]),
        ("haff_theta tau nan", lambda: haff_theta(np.nan), ["tau", "finite"]),
        ("sskt_cooling_time theta 0", lambda: sskt_cooling_time(0.0, 0.2, 0.1, 1.0), ["theta", "(0, 1]"]),
        ("sskt_cooling_time theta 2", lambda: sskt_cooling_time(2.0, 0.2, 0.1, 1.0), ["theta", "(0, 1]"]),
        ("sskt_cooling_theta tau -1", lambda: sskt_cooling_theta(-1.0, 0.2, 0.1, 1.0), ["tau"]),
        ("sskt_cooling_theta tau inf", lambda: sskt_cooling_theta(np.inf, 0.2, 0.1, 1.0), ["tau", "finite"]),
        ("sskt_cooling_theta kappa0 -1", lambda: sskt_cooling_theta(1.0, 0.2, -1.0, 1.0), ["kappa0"]),
        ("sskt_cooling_theta phi array", lambda: sskt_cooling_theta(1.0, two, 0.1, 1.0), ["phi", "single number"]),
        ("sskt_cooling_theta phi nan", lambda: sskt_cooling_theta(1.0, np.nan, 0.1, 1.0), ["phi", "finite"]),
        ("cooling rtol 1e-300", lambda: homogeneous_cooling("sskt", 0.2, 1e-2, tau=[0, 1], material=m, rtol=1e-300),
         ["rtol"]),
        ("cooling rtol text", lambda: homogeneous_cooling("sskt", 0.2, 1e-2, tau=[0, 1], material=m, rtol="x"),
         ["rtol", "number"]),
        # options of the models, and a callable g0
        ("model unknown option", lambda: model("sskt", m, foo=1), ["foo", "allowed", "rdf"]),
        ("classical with H", lambda: model("classical", m, H="exact"), ["H", "classical"]),
        ("rdf_params a list", lambda: model("sskt", m, rdf_params=[1]), ["rdf_params", "dict"]),
        ("g0 callable nan", lambda: model("sskt", m, rdf=lambda p: p * np.nan).pressure(0.3, 1.0), ["g0", "finite"]),
        ("g0 callable negative", lambda: model("sskt", m, rdf=lambda p: 0 * p - 1).pressure(0.3, 1.0), ["g0", "> 0"]),
        ("contour H unknown", lambda: contour_closed_form(0.5, 0.2, 0.7, 0.5, 0.587, H="foo"), ["H", "paper, exact"]),
        ("jenkins2007 phi text", lambda: correlation_length("jenkins2007", s, "x"), ["phi", "number"]),
    ]


def assert_refused_by_name(call, words, name=""):
    """``call()`` raises a one-line ParameterError whose message holds every one of ``words`` (any case)."""
    from sskt import ParameterError

    with pytest.raises(ParameterError) as info:
        call()
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:
        assert w.lower() in msg.lower(), f"{name}: {w!r} not in: {msg}"


API_ROWS = _api_rows()


@pytest.mark.parametrize("name,call,words", API_ROWS, ids=[r[0] for r in API_ROWS])
def test_the_python_api_refuses_bad_values_by_name(name, call, words):
    """A ParameterError (a ValueError) that names the parameter, in one line, with no NumPy warning on the
    way: not a TypeError, an IndexError, a SciPy root-finder error, an OverflowError or a silent NaN."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert_refused_by_name(call, words)


@pytest.mark.parametrize("argv,folder", [
    ([*COOLING, "--k-values", "1e3,abc"], "c/a/b"),
    ([*COOLING, "--phi", "0"], "c"),
    ([*SHEAR_CMD, "--g0-f", "-1"], "s/x"),
    (["predict", *MAT, "--phi", "1e-200", "--T-k", "0.01", "--J", "garzo-dufty", "--shear-rate", "1"], "p"),
])
def test_a_refused_command_leaves_no_output_folder_behind(tmp_path, capsys, argv, folder):
    """The output folder is made up front (to check it can be written); a command refused after that
    removes the folders it made while they are empty, and prints only the error (no table before it)."""
    out = tmp_path / "run"
    rc, stdout, err = run_main([*argv, "--out", str(out / folder)], capsys)
    assert_one_line(rc, err, 2, [])
    assert "sskt: warning" not in err
    assert stdout == ""
    assert not out.exists(), sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))


def test_a_refused_command_keeps_a_folder_that_existed(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    rc, _, err = run_main([*COOLING, "--phi", "0", "--out", str(out / "sub")], capsys)
    assert rc == 2
    assert out.is_dir() and not (out / "sub").exists()


def test_analyze_of_a_file_that_is_not_a_trajectory_is_one_line_without_a_progress_bar(tmp_path, capsys):
    bad = tmp_path / "g.dump"
    bad.write_text("garbage\n")
    argv = ["analyze", str(bad), "--material", "k=1e3,e=0.9,mu=0,rho=2500", "--out", str(tmp_path / "a")]
    rc, _, err = run_main(argv, capsys)
    assert_one_line(rc, err, 2, ["g.dump", "first line"])
    assert "%|" not in err


# ---------------------------------------------------------------------------- the DEM, analyze and reproduce APIs
def _small_case():
    from sskt.dem import case_from_dict

    return case_from_dict(_set(_set(BASE, "system.n_particles", 64), "system.phi", 0.13))


def _set_field(name, value):
    """A valid state with ``name`` set to ``value`` after it was made (a dataclass field, checked by run())."""
    state = _state()
    setattr(state, name, value(state) if callable(value) else value)
    return state


def _assigned(section, key, value):
    case = _small_case()
    setattr(getattr(case, section), key, value)
    return case


def _dem_api_rows() -> list[tuple[str, object, list[str]]]:
    from sskt.dem import State, load_case, run

    st = _state()
    fields = dict(x=st.x, v=st.v, radius=st.radius, mass=st.mass, box=st.box)
    make = lambda **kw: State(**{**fields, **kw})  # noqa: E731
    go = lambda case=None, **kw: run(_small_case() if case is None else case, progress=False, **kw)  # noqa: E731
    return [
        ("run case None", lambda: run(None, progress=False), ["case = None", "Case", "path"]),
        ("run case int", lambda: run(5, progress=False), ["case = 5", "Case"]),
        ("run case dict", lambda: run({"material": {}}, progress=False), ["case", "dict", "case_from_dict"]),
        ("load_case None", lambda: load_case(None), ["case file = None", "path"]),
        ("load_case empty", lambda: load_case(""), ["case file = ''", "path"]),
        ("state a dict", lambda: go(state={"x": 1}), ["state", "dict", "sskt.dem.State"]),
        ("state an array", lambda: go(state=np.zeros((64, 3))), ["state", "ndarray", "sskt.dem.State"]),
        ("stop_after_steps -1", lambda: go(stop_after_steps=-1), ["stop_after_steps = -1", ">= 0"]),
        ("stop_after_steps text", lambda: go(stop_after_steps="a"), ["stop_after_steps = 'a'", "whole number"]),
        ("State x (N, 2)", lambda: make(x=st.x[:, :2]), ["x has shape (64, 2)", "(N, 3)"]),
        ("State x flat", lambda: make(x=st.x.ravel()), ["x has shape (192,)", "(N, 3)"]),
        ("State v of 10 rows", lambda: make(v=st.v[:10]), ["v has shape (10, 3)", "(64, 3)"]),
        ("State radius of 10", lambda: make(radius=st.radius[:10]), ["radius has shape (10,)", "(64,)"]),
        ("State box of 2", lambda: make(box=st.box[:2]), ["box has shape (2,)", "(3,)"]),
        ("State radius 0", lambda: make(radius=0.0), ["radius of particle 0 is 0 m", "> 0"]),
        ("State mass -1", lambda: make(mass=np.where(np.arange(64) == 7, -1.0, st.mass)),
         ["mass of particle 7 is -1 kg", "> 0"]),
        ("State v complex", lambda: make(v=st.v + 1j), ["v must be real numbers", "complex"]),
        ("State x text", lambda: make(x=np.full((64, 3), "a")), ["x must be real numbers", "strings"]),
        ("State x None", lambda: make(x=None), ["x is required"]),
        ("State step 1.5", lambda: make(step=1.5), ["step = 1.5", "whole number"]),
        ("State t text", lambda: make(t="0"), ["t = '0'", "number"]),
        ("State ids fractional", lambda: make(ids=np.arange(64) + 0.5), ["ids", "whole numbers"]),
        ("State contacts_hist of another length", lambda: make(contacts_ij=[[0, 1]], contacts_hist=np.zeros((2, 2))),
         ["contacts_hist has shape (2, 2)", "(1, "]),
        # fields set after the state was made reach run(), which checks them as the constructor does
        ("set v of 10 rows", lambda: go(state=_set_field("v", lambda s: s.v[:10].copy())), ["v has shape (10, 3)"]),
        ("set radius of 10", lambda: go(state=_set_field("radius", lambda s: s.radius[:10].copy())),
         ["radius has shape (10,)"]),
        ("set mass 0", lambda: go(state=_set_field("mass", np.zeros(64))), ["mass of particle 0 is 0 kg"]),
        ("set box text", lambda: go(state=_set_field("box", "big")), ["box must be real numbers"]),
        # a key set on a section is checked with what it must agree with when the case runs
        ("set [run] dt_per_contact 1.5", lambda: go(case=_assigned("run", "dt_per_contact", 1.5)),
         ["[run] dt_per_contact = 1.5", "too coarse"]),
        ("set [system] n_particles 2", lambda: go(case=_assigned("system", "n_particles", 2)),
         ["[system] n_particles = 2", "n_particles >="]),
        ("set [system] n_particles -3", lambda: _assigned("system", "n_particles", -3),
         ["[system] n_particles", "out of range", "[2, 5e+07]", "got -3"]),
        ("set [material] e 2", lambda: _assigned("material", "e", 2.0), ["[material] e", "(0, 1]"]),
    ]


DEM_API_ROWS = _dem_api_rows()


@pytest.mark.parametrize("name,call,words", DEM_API_ROWS, ids=[r[0] for r in DEM_API_ROWS])
def test_the_dem_api_refuses_bad_values_by_name(name, call, words):
    """sskt.dem's run, load_case, State and Case: a one-line ParameterError naming the field and what it must
    be, never an AttributeError, a NumPy reshape or broadcast error, a pydantic report or a silent truncation."""
    assert_refused_by_name(call, words)


SET_AFTER_ROWS = [  # a per-particle array of the wrong length set on a made state reached the kernels
    ("v of 32 rows", "state.v = state.v[:32].copy()", ["v has shape (32, 3)", "(64, 3)"]),
    ("v of 96 rows", "state.v = np.zeros((96, 3))", ["v has shape (96, 3)", "(64, 3)"]),
    ("radius of 32", "state.radius = state.radius[:32].copy()", ["radius has shape (32,)", "(64,)"]),
    ("mass of 32", "state.mass = state.mass[:32].copy()", ["mass has shape (32,)", "(64,)"]),
]


@pytest.mark.parametrize("name,spoil,words", SET_AFTER_ROWS, ids=[r[0] for r in SET_AFTER_ROWS])
def test_a_state_array_of_the_wrong_length_set_after_it_was_made_is_refused_not_a_crash(name, spoil, words):
    """In a subprocess: the kernels indexing past such an array corrupted the heap and killed the process."""
    script = f"""
import sys, warnings; sys.path.insert(0, {str(Path(__file__).parent)!r})
warnings.simplefilter("ignore")
import numpy as np
from test_bad_inputs import _small_case, _state
from sskt import ParameterError
from sskt.dem import run
state = _state()
{spoil}
try:
    run(_small_case(), state=state, progress=False)
    print("RAN")
except ParameterError as exc:
    print("REFUSED", exc)
"""
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.startswith("REFUSED"), p.stdout + p.stderr[-2000:]
    for w in words:
        assert w in p.stdout, p.stdout


def test_a_given_state_is_run_in_float64_and_the_callers_arrays_are_left_alone():
    """Arrays of another dtype or order, set on a state after it was made, run as their float64 values
    (the same steps, bit for bit, as the state made from float64 arrays), and the caller's arrays, read-only
    or not, are not written to."""
    from sskt.dem import State, run

    case = _small_case()
    ref = _state()
    x32, v32 = ref.x.astype(np.float32), ref.v.astype(np.float32)
    exact = State(x=x32.astype(np.float64), v=v32.astype(np.float64), radius=ref.radius, mass=ref.mass, box=ref.box)
    r0 = run(case, state=exact, progress=False)
    odd = _state()
    odd.x, odd.v = x32, np.asfortranarray(v32)
    odd.radius = 5e-4  # one number for every particle
    for arr in (x32, odd.v):
        arr.flags.writeable = False
    before = (x32.copy(), v32.copy())
    r1 = run(case, state=odd, progress=False)
    assert r1.state.x.dtype == np.float64 and r1.state.v.dtype == np.float64
    assert np.array_equal(r1.state.x, r0.state.x) and np.array_equal(r1.state.v, r0.state.v)
    assert np.array_equal(r1.series["T_k"], r0.series["T_k"])
    assert np.array_equal(x32, before[0]) and np.array_equal(odd.v, before[1])
    assert odd.x is x32  # the caller's state keeps what it was given


def test_the_result_summary_is_what_summary_json_holds(tmp_path):
    import json

    from sskt.dem import run

    r = run(_small_case(), out=tmp_path / "o", progress=False)
    on_disk = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert json.loads(json.dumps(r.summary, default=float)) == on_disk
    assert on_disk["units"]["columns"]["T_k"] == "m^2/s^2"


def test_a_case_file_without_a_section_names_the_keys_it_must_hold(tmp_path, capsys):
    data = {k: v for k, v in BASE.items() if k != "system"}
    rc, out, err = run_main(["dem", "run", str(write_case(tmp_path / "c.toml", data)), "--out",
                             str(tmp_path / "o"), "--quiet"], capsys)
    assert_one_line(rc, err, 2, ["[system]", "n_particles and phi are required"])
    rc, out, err = run_main(["dem", "run", str(write_case(tmp_path / "m.toml", {k: v for k, v in BASE.items()
                                                                               if k != "material"})),
                             "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert_one_line(rc, err, 2, ["[material]", "d, rho, e and k (or k_star under shear) are required"])


@pytest.mark.parametrize("cmd,base,keys", [
    ("cooling", COOLING, ["T_k0", "J", "k_values", "tau_max"]),
    ("regime-map", REGIME, ["H", "k_star_min", "n_k_star"]),
    ("shear", SHEAR_CMD, ["k_star", "g0_f", "phi_point"]),
])
def test_an_unknown_config_key_is_told_the_keys_as_a_config_file_spells_them(tmp_path, capsys, cmd, base, keys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("bogus = 1\n")
    rc, out, err = run_main([cmd, "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    assert_one_line(rc, err, 2, ["unknown key 'bogus'", "allowed keys"])
    listed = err.split("allowed keys:")[1].replace(",", " ").split()
    for k in keys:
        assert k in listed, err


def _analyze_reproduce_rows(tmp: Path) -> list[tuple[str, object, list[str]]]:
    from sskt.analyze import Units, analyze, read_frames
    from sskt.reproduce import Context, run_all, run_recipe

    def never(*a, **k):
        raise AssertionError("a DEM run started")

    mat = {"k": 1e3, "e": 0.9, "mu": 0.0, "rho": 2500.0}
    (tmp / "a_file").write_text("x")
    return [
        ("analyze trajectory None", lambda: analyze(None, material=mat, progress=False), ["trajectory = None", "path"]),
        ("analyze trajectory a folder", lambda: analyze(tmp, material=mat, progress=False), ["is a folder"]),
        ("analyze material a list", lambda: analyze(tmp / "a_file", material=[1, 2], progress=False),
         ["material = [1, 2]", "dict", "k [N/m]"]),
        ("read_frames None", lambda: list(read_frames(None)), ["path = None"]),
        ("read_frames a folder", lambda: list(read_frames(tmp)), ["is a folder"]),
        ("Units length -1", lambda: Units(length=-1.0), ["length = -1", "> 0 m"]),
        ("Units time text", lambda: Units(time="s"), ["time", "number"]),
        ("run_recipe size huge", lambda: run_recipe("fig1", tmp / "r1", size="huge", engine=never),
         ["size = 'huge'", "tiny, quick, full"]),
        ("run_recipe out a file", lambda: run_recipe("fig1", tmp / "a_file", engine=never), ["a_file", "a file"]),
        ("run_recipe out None", lambda: run_recipe("fig1", None, engine=never), ["out = None"]),
        ("run_recipe options a list", lambda: run_recipe("fig1", tmp / "r2", options=["g0"], engine=never),
         ["options = ['g0']", "dict"]),
        ("run_recipe jobs -1", lambda: run_recipe("table2", tmp / "r3", size="tiny", jobs=-1, engine=never),
         ["jobs = -1", ">= 1"]),
        ("run_recipe jobs 1.5", lambda: run_recipe("table2", tmp / "r3", size="tiny", jobs=1.5, engine=never),
         ["jobs = 1.5", ">= 1"]),
        ("run_all an unknown id among others", lambda: run_all(tmp / "r4", "tiny", only=["fig9", "bogus"], engine=never),
         ["recipe 'bogus' is unknown"]),
        ("run_all size x", lambda: run_all(tmp / "r5", "x", engine=never), ["size = 'x'"]),
        ("Context size x", lambda: Context(out=tmp / "r6", size="x"), ["size = 'x'"]),
    ]


@pytest.mark.parametrize("row", range(16))
def test_analyze_and_reproduce_refuse_bad_arguments_by_name_before_any_work(tmp_path, row):
    """A ParameterError naming the argument, before any folder is made (a refused size or id leaves none)
    or any DEM run started (run_all checks every id first, not after the DEM runs of the others)."""
    rows = _analyze_reproduce_rows(tmp_path)
    assert len(rows) == 16
    name, call, words = rows[row]
    before = sorted(p.name for p in tmp_path.iterdir())
    assert_refused_by_name(call, words, name)
    assert sorted(p.name for p in tmp_path.iterdir()) == before, name
