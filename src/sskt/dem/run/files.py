"""Safe output files of a run: atomic replacement, appended logs that survive a crash, and the
lock that keeps two runs out of one folder.

* :func:`write_atomic` writes a temporary file beside the target, flushes and fsyncs it, renames
  it over the target and fsyncs the folder: a reader (or a resumed run) sees the old file or the
  new one, never a part. On an OS error (full disk, permissions) the temporary file is removed and
  :class:`OutputError` names the path.
* :class:`AppendFile` appends whole records (a series row, a trajectory frame) with one unbuffered
  write each; if a write fails, the file is cut back to its last complete record, so what was
  already written stays intact.
* :class:`FolderLock` holds an exclusive ``flock`` on ``<folder>/.sskt.lock`` (with the holder's
  pid in it) for as long as a run writes there. The kernel drops the lock when the process dies,
  so a lock file left by a killed run does not block the next one.

Every completed write, fsync and rename passes through :func:`io_point`, a no-op unless the test
hook ``SSKT_TEST_IO`` is set (see there): that is how the tests kill a run deterministically
between any two file operations.
"""

from __future__ import annotations

import errno
import fcntl
import os
import signal
from pathlib import Path

from ..._validate import RunError

#: Name of the lock file inside an output folder.
LOCK_NAME = ".sskt.lock"
#: Suffix of the temporary files of :func:`write_atomic`.
TMP_SUFFIX = ".tmp"

_counts: dict[str, int] = {}


class OutputError(RunError):
    """An output file could not be written (full disk, permissions); the message names the path."""


class FolderBusy(RunError):
    """Another live run holds the output folder."""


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


def write_atomic(path: Path, data: bytes | str, *, label: str | None = None, writer=None) -> None:
    """Replace ``path`` by ``data`` (or by what ``writer(fh)`` writes) atomically and durably.

    A previous version of the file is replaced in one rename; on an OS error the temporary file is
    removed and :class:`OutputError` names ``path``.
    """
    path = Path(path)
    label = label or path.name
    tmp = path.with_name(path.name + TMP_SUFFIX)
    try:
        try:
            with open(tmp, "wb") as fh:
                if writer is not None:
                    writer(fh)
                else:
                    fh.write(data.encode() if isinstance(data, str) else data)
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


class AppendFile:
    """A file written in whole records; each :meth:`write` is complete on disk or not there at all.

    ``fresh=True`` starts the file with ``header`` (written atomically); otherwise the file is
    opened for appending (it must exist).
    """

    def __init__(self, path: Path, *, label: str, fresh: bool, header: str = ""):
        self.path = Path(path)
        self.label = label
        if fresh:
            write_atomic(self.path, header, label=label + ".header")
        try:
            self.fh = open(self.path, "ab", buffering=0)
            self.size = os.fstat(self.fh.fileno()).st_size
        except OSError as exc:
            raise os_error(self.path, exc) from None

    def write(self, text: str) -> None:
        """Append one record (on failure the file is cut back to the previous record)."""
        data = memoryview(text.encode())
        try:
            done = 0
            while done < len(data):
                done += self.fh.write(data[done:])
            io_point(self.label)
        except OSError as exc:
            try:
                os.ftruncate(self.fh.fileno(), self.size)
            except OSError:
                pass
            raise os_error(self.path, exc) from None
        self.size += len(data)

    def sync(self) -> None:
        """fsync the file (called before a checkpoint that refers to what it holds)."""
        try:
            os.fsync(self.fh.fileno())
        except OSError as exc:
            raise os_error(self.path, exc) from None

    def close(self) -> None:
        self.fh.close()


def truncate(path: Path, size: int, label: str) -> None:
    """Cut ``path`` to ``size`` bytes (a resumed run drops what followed its checkpoint)."""
    try:
        os.truncate(path, size)
    except OSError as exc:
        raise os_error(path, exc) from None
    io_point(label + ":truncated")


class FolderLock:
    """An exclusive lock on an output folder, held until :meth:`release` (or the process ends).

    Raises :class:`FolderBusy` naming the folder and the holder's pid when another live process
    holds it.
    """

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.fd: int | None = None
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise os_error(self.path, exc) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    raise os_error(self.path, exc) from None
                holder = self._holder()
                raise FolderBusy(f"output folder {self.folder} is in use by another run"
                                 f"{f' (pid {holder})' if holder else ''}: wait for it to end, or write elsewhere "
                                 "with --out") from None
            # the file may have been removed by a run that ended meanwhile: lock the one that is there
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self.fd = fd

    def _holder(self) -> str | None:
        try:
            text = self.path.read_text().strip()
        except OSError:
            return None
        return text if text.isdigit() else None

    def release(self) -> None:
        """Remove the lock file and drop the lock."""
        if self.fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> "FolderLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


__all__ = ["AppendFile", "FolderBusy", "FolderLock", "LOCK_NAME", "OutputError", "fsync_dir", "io_point",
           "os_error", "truncate", "write_atomic"]
