"""Finding LAMMPS: the Python module, the ``lmp`` executable, MPI, and what each can do.

Two installs are supported:

* the ``lammps`` wheel from PyPI (``pip install sskt[lammps]``: ``lammps[mpi]==2025.7.22.*`` plus the
  ``mpich`` wheel). Its ``liblammps.so`` and ``lmp`` are linked against MPICH's ``libmpi.so.12``, which
  the ``mpich`` wheel installs into the environment's ``lib/`` -- a folder the dynamic loader does not
  search. Without help, creating a ``lammps.lammps()`` instance fails with "libmpi.so.12: cannot open
  shared object file". :func:`load_module` preloads that library with ``RTLD_GLOBAL`` before the
  first instance is made; :func:`subprocess_env` puts the folder on ``LD_LIBRARY_PATH`` for the
  executable.
* any LAMMPS with the GRANULAR package on ``PATH`` (``lmp``, ``lmp_serial``, ``lmp_mpi``; e.g. the
  Debian package ``lammps``), run under ``mpirun``/``mpiexec`` from ``PATH`` when more than one rank
  is asked for.

Environment variables override the search: ``SSKT_LAMMPS_EXE`` (path of an ``lmp`` executable) and
``SSKT_MPIRUN`` (path of ``mpirun``).
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["LammpsInfo", "find_lammps", "load_module", "mpi_lib_dirs", "subprocess_env", "find_mpirun"]


def mpi_lib_dirs() -> list[Path]:
    """Folders that hold the ``mpich`` wheel's ``libmpi.so.12`` (the environment's ``lib/``)."""
    dirs: list[Path] = []
    candidates = [Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"]
    try:  # where the mpich wheel says its files are
        from importlib import metadata

        for f in metadata.files("mpich") or []:
            if f.name.startswith("libmpi.so"):
                candidates.insert(0, Path(f.locate()).parent)
    except Exception:  # mpich wheel not installed: nothing to add
        pass
    for d in candidates:
        d = d.resolve()
        if (d / "libmpi.so.12").exists() and d not in dirs:
            dirs.append(d)
    return dirs


_preloaded: list[ctypes.CDLL] = []


def _preload_mpi() -> None:
    """Load ``libmpi.so.12`` with RTLD_GLOBAL so that ``liblammps.so`` finds its symbols."""
    if _preloaded:
        return
    for d in mpi_lib_dirs():
        try:
            _preloaded.append(ctypes.CDLL(str(d / "libmpi.so.12"), mode=ctypes.RTLD_GLOBAL))
            return
        except OSError:
            continue


def _module_spec_dir() -> Path | None:
    spec = importlib.util.find_spec("lammps")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(list(spec.submodule_search_locations)[0])


@functools.lru_cache(maxsize=1)
def load_module():
    """Import the LAMMPS Python module, preloading MPICH first; returns the module.

    Raises ``ImportError`` with the reason when it cannot be used.
    """
    if _module_spec_dir() is None:
        raise ImportError("the 'lammps' Python module is not installed (pip install 'sskt[lammps]')")
    _preload_mpi()
    import lammps  # noqa: PLC0415  (optional dependency)

    try:  # instantiating is what loads liblammps.so: check it now, once
        lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        lmp.close()
    except OSError as exc:
        raise ImportError(f"the 'lammps' Python module cannot load liblammps: {exc}") from exc
    return lammps


def subprocess_env() -> dict[str, str]:
    """Environment for a LAMMPS executable: MPICH's lib folder on LD_LIBRARY_PATH, one OpenMP thread."""
    env = dict(os.environ)
    extra = [str(d) for d in mpi_lib_dirs()]
    if extra:
        old = env.get("LD_LIBRARY_PATH", "")
        env["LD_LIBRARY_PATH"] = ":".join(extra + ([old] if old else []))
    env.setdefault("OMP_NUM_THREADS", "1")
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        # containers and CI run as root; Open MPI's mpirun refuses that unless told (MPICH does not care)
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    return env


def _wheel_executable() -> Path | None:
    d = _module_spec_dir()
    if d is not None and (d / "lmp").is_file() and os.access(d / "lmp", os.X_OK):
        return d / "lmp"
    return None


def find_executable() -> Path | None:
    """The ``lmp`` executable: $SSKT_LAMMPS_EXE, the wheel's binary, or lmp/lmp_serial/lmp_mpi on PATH."""
    env = os.environ.get("SSKT_LAMMPS_EXE")
    if env:
        return Path(env)
    wheel = _wheel_executable()
    if wheel is not None:
        return wheel
    for name in ("lmp", "lmp_mpi", "lmp_serial"):
        found = shutil.which(name)
        if found:
            return Path(found)
    return None


def find_mpirun(exe: Path | None = None) -> Path | None:
    """``mpirun``: ``$SSKT_MPIRUN``, the one beside this Python (mpich wheel) for the wheel's binary, or PATH."""
    env = os.environ.get("SSKT_MPIRUN")
    if env:
        return Path(env)
    wheel = _wheel_executable()
    if exe is None or (wheel is not None and Path(exe) == wheel):
        for name in ("mpirun", "mpiexec"):
            p = Path(sys.prefix) / "bin" / name
            if p.exists():
                return p
    for name in ("mpirun", "mpiexec"):
        found = shutil.which(name)
        if found:
            return Path(found)
    return None


@dataclass
class LammpsInfo:
    """What LAMMPS this environment has (see :func:`find_lammps`)."""

    module: bool = False
    module_reason: str = ""
    executable: str | None = None
    executable_reason: str = ""
    version: str | None = None
    granular: bool = False
    mpi: bool = False
    mpirun: str | None = None
    packages: list[str] = field(default_factory=list)
    module_version: int | None = None  # yyyymmdd
    executable_version: int | None = None  # yyyymmdd

    @property
    def available(self) -> bool:
        """True when sskt can run a case on LAMMPS (module or executable, with GRANULAR)."""
        return (self.module or self.executable is not None) and self.granular

    @property
    def reason(self) -> str:
        """Why LAMMPS is not available ('' when it is)."""
        if self.available:
            return ""
        if not self.module and self.executable is None:
            return f"no LAMMPS: {self.module_reason}; {self.executable_reason}"
        return "LAMMPS was found but lacks the GRANULAR package"

    def can_run(self, np: int) -> tuple[bool, str]:
        """Whether a run on ``np`` MPI ranks is possible, and why not."""
        if not self.available:
            return False, self.reason
        if np > 1 and (self.executable is None or self.mpirun is None):
            return False, "more than one rank needs an lmp executable and mpirun"
        return True, ""


_MONTHS = {m: i for i, m in enumerate(("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"), 1)}


def version_number(text: str) -> int | None:
    """LAMMPS' version banner ("29 Sep 2021 - Update 2") as yyyymmdd (20210929)."""
    m = re.match(r"\s*(\d{1,2})\s*([A-Z][a-z]{2})\s*(\d{4})", text)
    if not m or m.group(2) not in _MONTHS:
        return None
    return int(m.group(3)) * 10000 + _MONTHS[m.group(2)] * 100 + int(m.group(1))


def _exe_help(exe: Path) -> str:
    try:
        out = subprocess.run(
            [str(exe), "-h"], capture_output=True, text=True, timeout=60, env=subprocess_env(), stdin=subprocess.DEVNULL
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise OSError(f"cannot run {exe}: {exc}") from exc
    if out.returncode != 0 and "Installed packages" not in out.stdout:
        raise OSError(f"{exe} -h failed: {(out.stderr or out.stdout).strip()[-300:]}")
    return out.stdout


@functools.lru_cache(maxsize=1)
def find_lammps() -> LammpsInfo:
    """Probe the environment once: the Python module, the executable, GRANULAR, MPI."""
    info = LammpsInfo()
    try:
        mod = load_module()
        lmp = mod.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        info.module = True
        info.version = str(lmp.version())
        info.module_version = int(lmp.version())
        info.packages = list(lmp.installed_packages)
        info.granular = "GRANULAR" in info.packages
        info.mpi = bool(lmp.has_mpi_support)
        lmp.close()
    except ImportError as exc:
        info.module_reason = str(exc)
    except Exception as exc:  # a broken install must be reported, not crash the probe
        info.module_reason = f"the 'lammps' Python module failed: {exc}"
    exe = find_executable()
    if exe is None:
        info.executable_reason = "no lmp executable found (set SSKT_LAMMPS_EXE or put lmp on PATH)"
    else:
        try:
            text = _exe_help(exe)
            info.executable = str(exe)
            m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)", text)
            if m:
                info.executable_version = version_number(m.group(1))
                if info.version is None:
                    info.version = m.group(1).strip()
            pk = re.search(r"Installed packages:\s*\n\s*\n(.*?)\n\s*\n", text, re.S)
            if pk:
                exe_pkgs = pk.group(1).split()
                info.granular = info.granular or "GRANULAR" in exe_pkgs
                if not info.packages:
                    info.packages = exe_pkgs
            info.mpi = info.mpi or "MPI v" in text or "MPICH" in text or "Open MPI" in text
        except OSError as exc:
            info.executable_reason = str(exc)
    mpirun = find_mpirun(Path(info.executable) if info.executable else None)
    info.mpirun = str(mpirun) if mpirun else None
    return info
