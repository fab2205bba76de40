"""Checkpoints: one file per checkpoint, written atomically, checked against its case on resume.

A checkpoint is one ``.npz`` file (``checkpoint.npz``) holding the engine state (``state.*``), the
run's accumulated data (``run.*``: the series, event counts, ...) and a JSON header (``meta``):
format and version, the case hash (:func:`identity_hash`) and the case itself (:func:`identity`), N,
the step, the number of samples and the byte lengths of ``series.csv`` and of the trajectory at that
step. It is written to a temporary
file, which is fsynced with its folder before it takes the place of the previous one (kept as
``checkpoint.prev.npz``); the folder is fsynced again after the renames. Once the first checkpoint
is written, the folder holds a complete one at every moment (between the two renames, the previous).

:func:`load` checks what it reads: a file that is not a complete checkpoint (torn, corrupt, another
format), one that belongs to another case, one whose state arrays are not of the types it saves them
in, or one whose parts disagree (N, step, sample counts) is
refused with a message naming the file and the reason, and so is one that the caller's ``check``
refuses (the runner's: a state the engine would refuse, a start or time that disagrees with its step
and series); the previous checkpoint is then used if it is good, and the refusal is reported as a
warning.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..._validate import RunError
from .files import TMP_SUFFIX, fsync_dir, io_point, os_error
from ..engine.state import State

FORMAT = "sskt-checkpoint"
VERSION = 1
CURRENT = "checkpoint.npz"
PREVIOUS = "checkpoint.prev.npz"

#: Types of the saved state's arrays that are not float64 (:meth:`sskt.dem.engine.state.State.arrays`).
_STATE_DTYPES = {"step": "int64", "ids": "int64", "contacts_ij": "int64", "n_touching": "int32"}
#: Case keys that do not change what a run computes (a resumed run may change them).
_FREE_KEYS = (("output", "folder"), ("neighbor", "threads"))


class CheckpointError(RunError):
    """No usable checkpoint (the message names the file(s) and what is wrong)."""


def identity(case) -> dict:
    """The resolved case without the keys a run may change on resume ([output] folder, [neighbor] threads)."""
    d = case.to_dict()
    for sec, key in _FREE_KEYS:
        d.get(sec, {}).pop(key, None)
    return d


def identity_hash(case) -> str:
    """SHA-256 of :func:`identity` (see :func:`sskt.provenance.case_hash`)."""
    from ...provenance import case_hash

    return case_hash(identity(case))


def case_difference(a, b) -> list[str]:
    """Dotted keys whose values differ between the identities of two cases."""
    return _difference(identity(a), identity(b))


def _difference(da: dict, db: dict) -> list[str]:
    out = []
    for sec in sorted(set(da) | set(db)):
        sa, sb = da.get(sec, {}), db.get(sec, {})
        for key in sorted(set(sa) | set(sb)):
            if sa.get(key) != sb.get(key):
                out.append(f"[{sec}] {key} ({sa.get(key)!r} vs {sb.get(key)!r})")
    return out


@dataclass
class Checkpoint:
    """A loaded checkpoint: its header, the engine state and the run's arrays."""

    path: Path
    meta: dict
    state: State
    arrays: dict = field(default_factory=dict)
    #: refusals of newer files that were skipped to get here (one line each)
    warnings: list = field(default_factory=list)

    @property
    def step(self) -> int:
        return int(self.meta["step"])


def save(folder: Path, state: State, arrays: dict, meta: dict) -> None:
    """Write a checkpoint (module docstring); ``meta`` gets format, version, N and step added."""
    folder = Path(folder)
    path = folder / CURRENT
    tmp = folder / (CURRENT + TMP_SUFFIX)
    head = {"format": FORMAT, "version": VERSION, "n_particles": state.n, "step": int(state.step), **meta}
    payload = {"meta": np.frombuffer(json.dumps(head, sort_keys=True).encode(), dtype=np.uint8)}
    payload.update({"state." + k: v for k, v in state.arrays().items()})
    payload.update({"run." + k: np.asarray(v) for k, v in arrays.items()})
    try:
        try:
            with open(tmp, "wb") as fh:
                np.savez(fh, **payload)
                fh.flush()
                os.fsync(fh.fileno())
            fsync_dir(folder)
            io_point("checkpoint:written")
            if path.exists():
                os.replace(path, folder / PREVIOUS)
                io_point("checkpoint:previous-kept")
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        io_point("checkpoint:replaced")
        fsync_dir(folder)
        io_point("checkpoint:folder-synced")
    except OSError as exc:
        raise os_error(path, exc) from None


def _read(path: Path, expect_hash: str | None, expect_case: dict | None = None) -> Checkpoint:
    """Read and check one checkpoint file; raises CheckpointError with the reason (for another case, the
    keys that differ from ``expect_case``, the :func:`identity` expected, where the header has its own)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            if "meta" not in names:
                raise CheckpointError(f"{path} is not an sskt checkpoint (no header)")
            data = {k: z[k] for k in names}  # reads every member: a torn or corrupt one fails its CRC here
    except CheckpointError:
        raise
    except FileNotFoundError:
        raise CheckpointError(f"{path} does not exist") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise CheckpointError(f"{path} is torn or corrupt ({type(exc).__name__}: {exc})") from None
    try:
        meta = json.loads(bytes(data.pop("meta")).decode())
    except (ValueError, UnicodeDecodeError):
        raise CheckpointError(f"{path} has a corrupt header") from None
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise CheckpointError(f"{path} is not an sskt checkpoint of version {VERSION} "
                              f"(format {meta.get('format')!r}, version {meta.get('version')!r})")
    if expect_hash is not None and meta.get("case_hash") != expect_hash:
        diff = (_difference(meta["case"], json.loads(json.dumps(expect_case)))  # as the header holds it
                if isinstance(meta.get("case"), dict) and expect_case is not None else [])
        if diff:
            more = f" and {len(diff) - 4} more" if len(diff) > 4 else ""
            raise CheckpointError(f"{path} belongs to another case: {'; '.join(diff[:4])}{more} (the checkpoint's "
                                  "value vs this case's)")
        raise CheckpointError(f"{path} belongs to another case (case hash {str(meta.get('case_hash'))[:12]}…, "
                              f"this case {expect_hash[:12]}…)")
    saved = {k[6:]: v for k, v in data.items() if k.startswith("state.")}
    wrong = [f"{k} is {v.dtype}, not {_STATE_DTYPES.get(k, 'float64')}" for k, v in sorted(saved.items())
             if v.dtype != np.dtype(_STATE_DTYPES.get(k, "float64"))]
    if wrong:  # a checkpoint keeps the state's exact bits: converted, the run would not go on as it was
        raise CheckpointError(f"{path}: the saved state has arrays of other types ({'; '.join(wrong[:3])})")
    try:
        state = State.from_arrays(saved)
    except (KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(f"{path}: the saved state is incomplete ({exc})") from None
    arrays = {k[4:]: v for k, v in data.items() if k.startswith("run.")}
    if state.n != meta.get("n_particles") or state.step != meta.get("step"):
        raise CheckpointError(f"{path}: the header (N = {meta.get('n_particles')}, step {meta.get('step')}) does "
                              f"not match the saved state (N = {state.n}, step {state.step})")
    return Checkpoint(path=path, meta=meta, state=state, arrays=arrays)


def load(folder: Path, expect_hash: str | None, check=None, expect_case: dict | None = None) -> Checkpoint:
    """The newest good checkpoint in ``folder``: ``checkpoint.npz``, else ``checkpoint.prev.npz``.

    ``check(ckpt)`` may raise :class:`CheckpointError` for a checkpoint whose run data are not
    consistent; ``expect_case`` (the case's :func:`identity`) lets the refusal of a checkpoint of another
    case name the keys that differ. Raises :class:`CheckpointError` naming every file and its fault when
    none is good.
    """
    folder = Path(folder)
    faults: list[str] = []
    for name in (CURRENT, PREVIOUS):
        path = folder / name
        if not path.exists():
            if name == CURRENT:
                faults.append(f"{path} does not exist")
            continue
        try:
            ck = _read(path, expect_hash, expect_case)
            if check is not None:
                check(ck)
        except CheckpointError as exc:
            faults.append(str(exc))
            continue
        ck.warnings = [f"{f}; resuming from the previous checkpoint {path}" for f in faults]
        return ck
    if len(faults) == 1 and faults[0].endswith("does not exist"):
        raise CheckpointError(f"no checkpoint in {folder}: the run stopped before its first checkpoint "
                              "(run the case again; [output] checkpoint_every sets how often a run checkpoints)")
    raise CheckpointError("no usable checkpoint: " + "; ".join(faults))


def remove_temporary(folder: Path) -> None:
    """Remove a temporary checkpoint left by a run killed while writing it."""
    (Path(folder) / (CURRENT + TMP_SUFFIX)).unlink(missing_ok=True)


__all__ = ["CURRENT", "Checkpoint", "CheckpointError", "PREVIOUS", "case_difference", "identity",
           "identity_hash", "load", "remove_temporary", "save"]
