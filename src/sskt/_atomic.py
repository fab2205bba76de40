"""Atomic replacement of output files, shared by every writer of sskt (DEM runs, sweeps, the
reproduction cache and report, ``predict``/``analyze``/``cooling``/``shear``/``regime-map --out``,
LAMMPS decks and collected runs, every figure).

:func:`atomic_open` (and :func:`write_atomic`, :func:`save_figure_atomic` on top of it) writes a
temporary file beside the target, flushes and fsyncs it, renames it over the target and fsyncs the
folder: a reader sees the old file or the new one, never a part. The temporary file's name holds the
writer's pid and a serial number (``<name>.<pid>-<n>.tmp``), so two processes writing the same
target never share one; it is removed when the write fails or is interrupted (Ctrl-C, SIGTERM, an
exception of the serializer). Only a process killed outright (SIGKILL, power loss) can leave one
behind: :func:`remove_stale_temporaries` removes those whose process is gone (a run does so on
taking its output folder's lock).

Only the standard library and :mod:`sskt._validate` are imported here, so that any module can
import this one without an import cycle.
"""

from __future__ import annotations

import errno
import itertools
import os
import re
import signal
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

from ._validate import RunError

#: Suffix of the temporary files of :func:`atomic_open`.
TMP_SUFFIX = ".tmp"
#: ``<name>.<pid>-<n>.tmp``: the pid of the process that writes it.
_TMP_NAME = re.compile(r"\.(\d+)-\d+" + re.escape(TMP_SUFFIX) + "$")

_counts: dict[str, int] = {}
_serial = itertools.count()


class OutputError(RunError):
    """An output file could not be written (full disk, permissions); the message names the path."""


def os_error(path, exc: OSError) -> OutputError:
    """One line naming the path and the OS's reason."""
    return OutputError(f"cannot write {path}: {exc.strerror or exc}")


def io_point(label: str) -> None:
    """Test hook, called after each completed file operation of a run (``label`` says which).

    ``SSKT_TEST_IO`` unset: nothing. Otherwise a comma-separated list of actions:
    ``trace=FILE`` appends each label to FILE; ``kill=LABEL#K`` sends SIGKILL to this process at the
    K-th ``LABEL`` (``kill=#K``: at the K-th operation of any kind); ``fail=LABEL#K`` raises the OS
    error of a full disk there instead.
    """
    spec = os.environ.get("SSKT_TEST_IO")
    if not spec:
        return
    _counts[label] = _counts.get(label, 0) + 1
    _counts[""] = _counts.get("", 0) + 1
    for item in spec.split(","):
        action, _, arg = item.partition("=")
        if action == "trace":
            with open(arg, "a") as fh:
                fh.write(label + "\n")
            continue
        want, _, k = arg.partition("#")
        if _counts.get(want, 0) == int(k or 1) and (want == "" or want == label):
            if action == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            elif action == "fail":
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def fsync_dir(folder: Path) -> None:
    """Make the folder's entries (renames, new files) durable; a no-op where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def temporary_path(path: Path) -> Path:
    """A temporary name beside ``path`` that no other process, and no other write of this one, uses."""
    path = Path(path)
    return path.with_name(f"{path.name}.{os.getpid()}-{next(_serial)}{TMP_SUFFIX}")


@contextmanager
def atomic_open(path: Path, mode: str = "wb", *, label: str | None = None, newline: str | None = None) -> Iterator[IO]:
    """``with atomic_open(path, "w") as fh: ...`` replaces ``path`` by what the block writes, atomically
    and durably; text modes write UTF-8.

    If the block raises (an OS error, a serializer's error, Ctrl-C, SIGTERM) the temporary file is
    removed and ``path`` is left as it was; an OS error becomes :class:`OutputError` naming ``path``.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    label = label or path.name
    tmp = temporary_path(path)
    try:
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            with open(fd, mode, encoding=None if "b" in mode else "utf-8", newline=newline) as fh:
                yield fh
                fh.flush()
                os.fsync(fh.fileno())
            io_point(label + ":written")
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        io_point(label + ":replaced")
        fsync_dir(path.parent)
    except OSError as exc:
        raise os_error(path, exc) from None


def write_atomic(path: Path, data: bytes | str = b"", *, label: str | None = None, writer=None) -> None:
    """Replace ``path`` by ``data`` (or by what ``writer(fh)`` writes to a binary file) atomically and
    durably: a temporary file beside it, fsynced, renamed over it, the folder fsynced. If the write
    fails or is interrupted the temporary file is removed and ``path`` is left as it was; an OS error
    becomes :class:`OutputError` naming ``path``."""
    with atomic_open(path, "wb", label=label) as fh:
        if writer is not None:
            writer(fh)
        else:
            fh.write(data.encode() if isinstance(data, str) else data)


def save_figure_atomic(fig, path: Path, **savefig_kw) -> None:
    """``fig.savefig(path, **savefig_kw)`` through :func:`atomic_open`; the format is that of the
    suffix of ``path`` unless ``format=`` is given."""
    path = Path(path)
    fmt = savefig_kw.pop("format", None) or path.suffix.lstrip(".").lower() or None
    write_atomic(path, writer=lambda fh: fig.savefig(fh, format=fmt, **savefig_kw))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. another user's process
        return True
    return True


def remove_stale_temporaries(folder: Path) -> list[Path]:
    """Remove the temporary files of :func:`atomic_open` in ``folder`` whose writing process is gone
    (killed outright mid-write); returns the paths removed."""
    removed = []
    try:
        candidates = list(Path(folder).glob("*" + TMP_SUFFIX))
    except OSError:
        return removed
    for p in candidates:
        m = _TMP_NAME.search(p.name)
        if m is None or int(m.group(1)) == os.getpid() or _alive(int(m.group(1))):
            continue
        try:
            p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed


__all__ = ["OutputError", "TMP_SUFFIX", "atomic_open", "fsync_dir", "io_point", "os_error",
           "remove_stale_temporaries", "save_figure_atomic", "temporary_path", "write_atomic"]
