"""The Numba kernel cache is dropped when a kernel module changes (stale inlined kernels), and only then."""

from pathlib import Path

import sskt.dem
from sskt.dem import _numba_cache

KERNEL = "from numba import njit\n\n\n@njit(cache=True)\ndef law():\n    return {}\n"


def _package(tmp_path):
    """A package with kernels cached at its top and in a subpackage (as ``dem/`` and ``dem/engine/``)."""
    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")  # plain Python around the kernels
    (pkg / "sub" / "k.py").write_text(KERNEL.format(1))
    kernels = [pkg / "__pycache__" / "a.kernel-1.py311.nbi", pkg / "sub" / "__pycache__" / "k.law-1.py311.nbi",
               pkg / "sub" / "__pycache__" / "k.law-1.py311.1.nbc"]
    return pkg, kernels


def _write(kernels):
    for kernel in kernels:
        kernel.write_text("cached")


def test_cache_dropped_when_a_kernel_module_changes(tmp_path):
    pkg, kernels = _package(tmp_path)
    _write(kernels)
    assert _numba_cache.refresh(pkg)  # no stamp yet: drop and record
    assert not any(k.exists() for k in kernels)
    _write(kernels)
    assert not _numba_cache.refresh(pkg)  # same sources: keep
    assert all(k.exists() for k in kernels)
    (pkg / "b.py").write_text(KERNEL.format(2))  # another kernel module appeared
    assert _numba_cache.refresh(pkg)
    assert not any(k.exists() for k in kernels)


def test_cache_kept_when_only_python_around_the_kernels_changes(tmp_path):
    pkg, kernels = _package(tmp_path)
    _numba_cache.refresh(pkg)
    _write(kernels)
    (pkg / "a.py").write_text("x = 2\n")
    (pkg / "sub" / "runner.py").write_text("import numba\n\nthreads = numba.get_num_threads\n")
    assert not _numba_cache.refresh(pkg)
    assert all(k.exists() for k in kernels)
    assert _numba_cache.source_digest(pkg) != _numba_cache.source_digest(pkg, kernels_only=True)


def test_cache_dropped_on_subpackage_kernel_change(tmp_path):
    """A kernel cached in the top ``__pycache__`` goes when a kernel module of a subpackage changes."""
    pkg, kernels = _package(tmp_path)
    _numba_cache.refresh(pkg)
    _write(kernels)
    (pkg / "sub" / "k.py").write_text(KERNEL.format(3))
    assert _numba_cache.refresh(pkg)
    assert not any(k.exists() for k in kernels)
    other = pkg / "__pycache__" / "a.cpython-311.pyc"  # byte code is Python's business, not ours
    other.write_text("pyc")
    _write(kernels)
    (pkg / "sub" / "k.py").write_text(KERNEL.format(4))
    assert _numba_cache.refresh(pkg)
    assert other.exists()


def test_digest_covers_the_engine_subpackages():
    """The installed DEM package's kernel digest covers the engine's kernel modules; the full digest
    (the engine's version in reproduction caches) covers every module."""
    pkg = Path(sskt.dem.__file__).parent
    files = {p.relative_to(pkg).as_posix() for p in pkg.rglob("*.py")}
    assert {"engine/simulate.py", "engine/contact.py", "run/runner.py", "lammps/deck.py"} <= files
    kernel_files = {p.relative_to(pkg).as_posix() for p in pkg.rglob("*.py") if b"@njit" in p.read_bytes()}
    assert {"engine/simulate.py", "engine/contact.py", "engine/friction.py", "engine/partition.py",
            "engine/quantity.py", "engine/lees_edwards.py", "engine/space.py"} <= kernel_files
    assert "run/runner.py" not in kernel_files and "engine/engine.py" not in kernel_files
    assert _numba_cache.source_digest(pkg) == _numba_cache.source_digest()
