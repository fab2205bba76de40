"""The provenance block: versions, git state of the source tree, backend, case hash."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sskt
from sskt import provenance as prov

needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _git(cwd, *args):
    subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                        "GIT_COMMITTER_EMAIL": "t@t", "HOME": str(cwd), "PATH": "/usr/bin:/bin:/usr/local/bin"})


@pytest.fixture
def repo(tmp_path):
    """A git repository holding a package folder ``pkg`` with one commit."""
    pkg = tmp_path / "src" / "pkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("x = 1\n")
    (tmp_path / ".gitignore").write_text("__pycache__/\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "commit", "-q", "-m", "one")
    return tmp_path, pkg


def test_block_has_every_key_and_is_json():
    case = {"material": {"d": 1e-3, "rho": 2500.0}, "system": {"n_particles": 10}}
    b = prov.provenance(case, backend="builtin")
    assert b["sskt"] == sskt.__version__
    assert b["versions"]["numpy"] == np.__version__
    import numba

    assert b["versions"]["numba"] == numba.__version__
    assert b["python"].count(".") == 2
    assert b["backend"] == {"name": "builtin", "version": sskt.__version__}
    assert b["case_hash"] == prov.case_hash(case) and len(b["case_hash"]) == 64
    assert b["schema"] == prov.SCHEMA
    assert json.loads(json.dumps(b, allow_nan=False)) == b
    assert "case_hash" not in prov.provenance()


def test_lammps_backend_carries_its_version():
    b = prov.provenance(backend="lammps", backend_version="22 Jul 2025 - Update 1")
    assert b["backend"] == {"name": "lammps", "version": "22 Jul 2025 - Update 1"}
    assert prov.backend_info("lammps") == {"name": "lammps", "version": None}
    assert prov.backend_info("builtin", "0.0.9") == {"name": "builtin", "version": "0.0.9"}
    with pytest.raises(ValueError, match="backend 'gromacs' is unknown"):
        prov.provenance(backend="gromacs")


def test_with_provenance_adds_the_block_under_its_key():
    out = prov.with_provenance({"a": 1}, case={"x": 1.0})
    assert out["a"] == 1 and out[prov.KEY]["case_hash"] == prov.case_hash({"x": 1.0})


def test_case_hash_is_canonical():
    a = {"material": {"d": 1e-3, "e": 0.7}, "system": {"n_particles": 1000, "phi": 0.3}, "tags": (1, 2)}
    b = {"tags": [1, 2], "system": {"phi": 0.3, "n_particles": 1000}, "material": {"e": 0.7, "d": 1e-3}}
    assert prov.case_hash(a) == prov.case_hash(b)
    # NumPy scalars and arrays hash as their values
    c = {"material": {"d": np.float64(1e-3), "e": 0.7}, "system": {"n_particles": np.int64(1000), "phi": 0.3},
         "tags": np.array([1, 2])}
    assert prov.case_hash(c) == prov.case_hash(a)
    # a pinned value: SHA-256 of the canonical text (same on every machine)
    assert prov.canonical_json({"b": 1.5, "a": [0.1, None, True]}) == '{"a":[0.1,null,true],"b":1.5}'
    import hashlib

    assert prov.case_hash({"b": 1.5, "a": [0.1, None, True]}) == hashlib.sha256(b'{"a":[0.1,null,true],"b":1.5}').hexdigest()


@pytest.mark.parametrize("change", [
    lambda c: c["material"].__setitem__("e", 0.7000000000000001),   # the last bit of a float
    lambda c: c["system"].__setitem__("n_particles", 1001),
    lambda c: c["system"].__setitem__("phi", 0.30000000000000004),
    lambda c: c.__setitem__("flow", {"kind": "shear"}),
    lambda c: c["material"].pop("e"),
])
def test_case_hash_changes_with_any_value(change):
    base = {"material": {"d": 1e-3, "e": 0.7}, "system": {"n_particles": 1000, "phi": 0.3}}
    other = json.loads(json.dumps(base))
    change(other)
    assert prov.case_hash(other) != prov.case_hash(base)


def test_case_hash_of_a_resolved_case_object_is_that_of_its_dict():
    from sskt.dem import case_from_dict

    case = case_from_dict({"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
                           "system": {"n_particles": 100, "phi": 0.2}, "initial": {"T_k": 1e-2},
                           "run": {"duration": 1e-3}, "flow": {"kind": "periodic"}})
    assert prov.case_hash(case) == prov.case_hash(case.to_dict())


@pytest.mark.parametrize("bad, match", [
    ({"a": float("nan")}, r"case value a = nan is not finite"),
    ({"a": {"b": [1.0, float("inf")]}}, r"case value a\.b\[1\] = inf is not finite"),
])
def test_case_hash_refuses_non_finite_values(bad, match):
    with pytest.raises(ValueError, match=match):
        prov.case_hash(bad)


def test_case_hash_refuses_what_has_no_json_form():
    with pytest.raises(TypeError, match="case value a has type object"):
        prov.case_hash({"a": object()})
    with pytest.raises(TypeError, match="is not a string"):
        prov.case_hash({1: 2})
    with pytest.raises(TypeError, match="a case is a dict"):
        prov.case_hash(42)


@needs_git
def test_git_state_clean_then_dirty(repo):
    root, pkg = repo
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
    assert prov.git_state(pkg) == {"commit": head, "dirty": False}
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "x.pyc").write_bytes(b"\0")  # ignored: still clean
    assert prov.git_state(pkg)["dirty"] is False
    (pkg / "__init__.py").write_text("x = 2\n")  # a tracked file edited
    assert prov.git_state(pkg) == {"commit": head, "dirty": True}
    _git(root, "checkout", "--", ".")
    (pkg / "new.py").write_text("y = 1\n")  # a new source file not yet committed
    assert prov.git_state(pkg)["dirty"] is True


@needs_git
def test_git_state_dirty_covers_the_source_folder_only(repo):
    root, pkg = repo
    (root / "notes.txt").write_text("outside the package\n")
    (root / ".gitignore").write_text("__pycache__/\nout/\n")  # a tracked file outside the package edited
    assert prov.git_state(pkg)["dirty"] is False


@needs_git
def test_git_state_absent_outside_a_checkout_or_untracked(tmp_path, repo):
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / "__init__.py").write_text("")
    other = tmp_path.parent / (tmp_path.name + "-elsewhere")
    other.mkdir(exist_ok=True)
    (other / "__init__.py").write_text("")
    assert prov.git_state(other) is None  # not a git work tree
    root, _ = repo
    assert prov.git_state(root / "plain") is None  # inside the checkout but not tracked by it
    assert prov.git_state(tmp_path / "missing") is None


def test_git_state_absent_without_git(monkeypatch, repo):
    _, pkg = repo
    monkeypatch.setattr(prov.shutil, "which", lambda name: None)
    assert prov.git_state(pkg) is None
    assert "git" not in prov.provenance()


def test_git_state_absent_when_git_fails(monkeypatch, repo):
    _, pkg = repo

    def broken(*a, **k):
        raise subprocess.TimeoutExpired("git", 5)

    monkeypatch.setattr(prov.subprocess, "run", broken)
    assert prov.git_state(pkg) is None


@needs_git
def test_this_checkout_is_reported():
    """Run from the project's own checkout, the block names its HEAD commit."""
    src = Path(sskt.__file__).resolve().parent
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=src, capture_output=True, text=True)
    tracked = subprocess.run(["git", "ls-files", "--error-unmatch", "__init__.py"], cwd=src, capture_output=True)
    if head.returncode != 0 or tracked.returncode != 0:
        pytest.skip("sskt is not imported from a git checkout")
    assert prov.provenance()["git"]["commit"] == head.stdout.strip()
