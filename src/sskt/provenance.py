"""What made an output: the one place that says which software, source tree and backend produced it.

Every JSON file sskt writes (``summary.json`` of a DEM run, ``result.json`` of a reproduction recipe,
sweep summaries, the report) embeds the block of :func:`provenance` under the key
``"provenance"`` (:data:`KEY`):

>>> block = provenance({"material": {"d": 1e-3}}, backend="builtin")
>>> sorted(k for k in block if k != "git")  # "git" too, in a git checkout
['backend', 'case_hash', 'created', 'python', 'schema', 'sskt', 'versions']
>>> block["backend"]["name"], block["backend"]["version"] == block["sskt"]
('builtin', True)

* ``sskt``: the installed package's version (``importlib.metadata``).
* ``git``: ``{"commit": <40 hex digits>, "dirty": bool}`` of the git checkout the imported package
  lives in, when it is one (an editable install); ``dirty`` is true when a tracked file under the
  package's source folder differs from the commit or an untracked, not ignored file sits there. The key
  is absent for an installed wheel, when git is missing, or when the package is not tracked by the
  repository around it (for example a virtual environment inside someone else's checkout).
* ``python``: the interpreter's version; ``versions``: NumPy's and Numba's (and any
  ``extra_versions`` the caller adds).
* ``backend``: ``{"name": "builtin", "version": <sskt version>}`` for sskt's own DEM engine, or
  ``{"name": "lammps", "version": <LAMMPS version string>}`` when the run used LAMMPS.
* ``case_hash``: :func:`case_hash` of the resolved case (absent when no case is given).
* ``created``: UTC time of the call, ISO 8601.

The case hash is the SHA-256 of the case's *canonical JSON* (:func:`canonical_json`: keys sorted,
no insignificant white space, floats as their shortest round-trip repr, tuples as lists), so the same
case gives the same hash on every machine and Python version, and any change of any value changes it.
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import json
import math
import os
import platform
import shutil
import subprocess
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

#: the key under which JSON outputs carry the block
KEY = "provenance"

#: version of the block's layout (bumped when a key changes meaning)
SCHEMA = 1

_GIT_TIMEOUT_S = 5.0


# ------------------------------------------------------------------------------------------ versions
@functools.lru_cache(maxsize=None)
def package_version(name: str) -> str | None:
    """Installed version of the distribution ``name`` (``importlib.metadata``), None if not installed.

    >>> package_version("sskt") is not None
    True
    >>> package_version("no-such-distribution-here") is None
    True
    """
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def sskt_version() -> str:
    """sskt's installed version; the package's ``__version__`` when it runs from a source tree only."""
    v = package_version("sskt")
    if v is None:  # pragma: no cover - running from an uninstalled source tree
        from . import __version__ as v
    return v


def runtime_versions() -> dict[str, str | None]:
    """Versions of the numerical stack: ``{"numpy": ..., "numba": ...}`` (None where not installed)."""
    return {"numpy": package_version("numpy"), "numba": package_version("numba")}


# ------------------------------------------------------------------------------------------ git
def _git(args: list[str], cwd: Path) -> str | None:
    """stdout of ``git <args>`` run in ``cwd``, None on any failure (no git, not a checkout, timeout)."""
    exe = shutil.which("git")
    if exe is None:
        return None
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0", "LC_ALL": "C"}  # read-only: never take the index lock
    try:
        res = subprocess.run([exe, *args], cwd=cwd, capture_output=True, text=True, timeout=_GIT_TIMEOUT_S,
                             env=env, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout if res.returncode == 0 else None


def git_state(path: str | os.PathLike | None = None) -> dict[str, Any] | None:
    """``{"commit": sha, "dirty": bool}`` of the git checkout holding the source folder ``path``.

    ``path`` defaults to the folder of the imported ``sskt`` package. None when ``path`` is not inside a
    git work tree, when its ``__init__.py`` (or ``path`` itself, if a file) is not tracked there, or when
    git is missing. ``dirty`` covers ``path`` only: a modified or staged tracked file, or an untracked
    file that ``.gitignore`` does not hide, below it.
    """
    src = Path(path) if path is not None else Path(__file__).resolve().parent
    src = src.resolve()
    folder = src if src.is_dir() else src.parent
    if not folder.is_dir():
        return None
    probe = src / "__init__.py" if src.is_dir() else src
    if _git(["ls-files", "--error-unmatch", "--", str(probe)], folder) is None:
        return None  # not a checkout, or this package is not what the checkout tracks
    commit = _git(["rev-parse", "--verify", "HEAD"], folder)
    if commit is None:
        return None  # a repository without a commit yet
    status = _git(["status", "--porcelain", "--untracked-files=normal", "--", str(src)], folder)
    return {"commit": commit.strip(), "dirty": bool(status and status.strip())}


# ------------------------------------------------------------------------------------------ backend
def backend_info(name: str = "builtin", version: str | int | None = None) -> dict[str, str | None]:
    """The DEM backend as ``{"name", "version"}``.

    ``"builtin"`` is sskt's own engine, whose version is sskt's: the running one by default, or the
    ``version`` recorded with stored data made by another release; ``"lammps"`` takes the LAMMPS
    version string when known (None otherwise).

    >>> backend_info("lammps", "22 Jul 2025")
    {'name': 'lammps', 'version': '22 Jul 2025'}
    >>> backend_info("ansys")
    Traceback (most recent call last):
    ...
    ValueError: backend 'ansys' is unknown: choose 'builtin' or 'lammps'
    """
    if name == "builtin":
        return {"name": "builtin", "version": sskt_version() if version is None else str(version)}
    if name == "lammps":
        return {"name": "lammps", "version": None if version is None else str(version)}
    raise ValueError(f"backend {name!r} is unknown: choose 'builtin' or 'lammps'")


# ------------------------------------------------------------------------------------------ case hash
def _plain(x: Any, where: str) -> Any:
    """``x`` as JSON types only (dict with str keys, list, str, int, float, bool, None)."""
    if isinstance(x, Mapping):
        out = {}
        for k, v in x.items():
            if not isinstance(k, str):
                raise TypeError(f"case key {k!r} at {where or 'top level'} is not a string")
            out[k] = _plain(v, f"{where}.{k}" if where else k)
        return out
    if isinstance(x, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, int):
        return int(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            raise ValueError(f"case value {where} = {x!r} is not finite: a resolved case holds finite numbers only")
        return float(x)
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if hasattr(x, "item") and callable(x.item) and getattr(x, "shape", None) == ():  # a NumPy scalar
        return _plain(x.item(), where)
    if hasattr(x, "tolist") and callable(x.tolist):  # a NumPy array
        return _plain(x.tolist(), where)
    raise TypeError(f"case value {where} has type {type(x).__name__}, which has no JSON form")


def _as_dict(case: Any) -> Mapping:
    if isinstance(case, Mapping):
        return case
    for attr in ("to_dict", "model_dump"):
        fn = getattr(case, attr, None)
        if callable(fn):
            return fn()
    raise TypeError(f"a case is a dict or has to_dict(); got {type(case).__name__}")


def canonical_json(case: Any) -> str:
    """The canonical JSON text of a case (a dict, or an object with ``to_dict()`` such as
    :class:`sskt.dem.Case`): keys sorted, separators without spaces, floats as Python's shortest
    round-trip repr, tuples and NumPy values as plain JSON. Non-finite numbers are refused.

    >>> canonical_json({"b": (1, 2.5), "a": {"y": True, "x": None}})
    '{"a":{"x":null,"y":true},"b":[1,2.5]}'
    """
    return json.dumps(_plain(_as_dict(case), ""), sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False)


def case_hash(case: Any) -> str:
    """SHA-256 (64 hex digits) of :func:`canonical_json` of the case: equal cases, equal hashes.

    >>> case_hash({"a": 1, "b": 2.0}) == case_hash({"b": 2.0, "a": 1})
    True
    >>> case_hash({"a": 1}) == case_hash({"a": 1.0})  # an int and a float are different values
    False
    """
    return hashlib.sha256(canonical_json(case).encode("utf-8")).hexdigest()


# ------------------------------------------------------------------------------------------ the block
def provenance(case: Any = None, *, backend: str = "builtin", backend_version: str | int | None = None,
               extra_versions: Mapping[str, str | None] | None = None) -> dict[str, Any]:
    """The provenance block of an output, as a JSON-ready dict (embed it as ``out[KEY] = ...``).

    Parameters
    ----------
    case : dict or Case, optional
        The resolved case the output was made from; its :func:`case_hash` is recorded.
    backend : {"builtin", "lammps"}
        The DEM backend that made the data; see :func:`backend_info`.
    backend_version : str, optional
        The LAMMPS version string for ``backend="lammps"``; for ``"builtin"`` the sskt version that
        made stored data (default: the running one).
    extra_versions : mapping, optional
        Further ``{package: version}`` entries for ``versions`` (for example ``{"jinja2": "3.1.4"}``).
    """
    block: dict[str, Any] = {
        "schema": SCHEMA,
        "sskt": sskt_version(),
        "python": platform.python_version(),
        "versions": {**runtime_versions(), **dict(extra_versions or {})},
        "backend": backend_info(backend, backend_version),
        "created": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
    }
    git = git_state()
    if git is not None:
        block["git"] = git
    if case is not None:
        block["case_hash"] = case_hash(case)
    return block


def with_provenance(data: Mapping[str, Any], **kwargs) -> dict[str, Any]:
    """A copy of ``data`` with ``data[KEY] = provenance(**kwargs)`` added (keyword arguments as
    :func:`provenance`)."""
    return {**data, KEY: provenance(**kwargs)}


__all__ = ["KEY", "SCHEMA", "backend_info", "canonical_json", "case_hash", "git_state", "package_version",
           "provenance", "runtime_versions", "sskt_version", "with_provenance"]
