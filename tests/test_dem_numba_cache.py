"""The Numba kernel cache is dropped when any engine source changes (stale inlined kernels)."""

from pathlib import Path

import sskt.dem
from sskt.dem import _numba_cache


def _package(tmp_path):
    """A package with kernels cached at its top and in a subpackage (as ``dem/`` and ``dem/engine/``)."""
    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "k.py").write_text("def law(): return 1\n")
    kernels = [pkg / "__pycache__" / "a.kernel-1.py311.nbi", pkg / "sub" / "__pycache__" / "k.law-1.py311.nbi",
               pkg / "sub" / "__pycache__" / "k.law-1.py311.1.nbc"]
    return pkg, kernels


def _write(kernels):
    for kernel in kernels:
        kernel.write_text("cached")


def test_cache_dropped_on_source_change(tmp_path):
    pkg, kernels = _package(tmp_path)
    _write(kernels)
    assert _numba_cache.refresh(pkg)  # no stamp yet: drop and record
    assert not any(k.exists() for k in kernels)
    _write(kernels)
    assert not _numba_cache.refresh(pkg)  # same sources: keep
    assert all(k.exists() for k in kernels)
    (pkg / "b.py").write_text("def law(): return 2\n")  # another module changed
    assert _numba_cache.refresh(pkg)
    assert not any(k.exists() for k in kernels)


def test_cache_dropped_on_subpackage_source_change(tmp_path):
    """A kernel cached in the top ``__pycache__`` goes when a module of a subpackage changes, and back."""
    pkg, kernels = _package(tmp_path)
    _numba_cache.refresh(pkg)
    _write(kernels)
    (pkg / "sub" / "k.py").write_text("def law(): return 3\n")
    assert _numba_cache.refresh(pkg)
    assert not any(k.exists() for k in kernels)
    other = pkg / "__pycache__" / "a.cpython-311.pyc"  # byte code is Python's business, not ours
    other.write_text("pyc")
    _write(kernels)
    (pkg / "sub" / "new.py").write_text("y = 2\n")
    assert _numba_cache.refresh(pkg)
    assert other.exists()


def test_digest_covers_the_engine_subpackages():
    """The installed DEM package hashes the sources of its engine and run subpackages too."""
    pkg = Path(sskt.dem.__file__).parent
    assert (pkg / "engine" / "simulate.py").exists()
    files = {p.relative_to(pkg).as_posix() for p in pkg.rglob("*.py")}
    assert {"engine/simulate.py", "engine/contact.py", "run/runner.py", "lammps/deck.py"} <= files
    assert _numba_cache.source_digest(pkg) == _numba_cache.source_digest()
