"""Safe output files of a run: atomic replacement, appended logs that survive a crash, and the
lock that keeps two runs out of one folder.

* :func:`write_atomic` (from :mod:`sskt._atomic`, shared by every writer of sskt) writes a temporary
  file beside the target, flushes and fsyncs it, renames it over the target and fsyncs the folder: a
  reader (or a resumed run) sees the old file or the new one, never a part. On an OS error (full
  disk, permissions) or an interruption the temporary file is removed and :class:`OutputError`
  names the path.
* :class:`AppendFile` appends whole records (a series row, a trajectory frame) with one unbuffered
  write each; if a write fails, the file is cut back to its last complete record, so what was
  already written stays intact.
* :class:`FolderLock` holds an exclusive ``flock`` on ``<folder>/.sskt.lock`` (with the holder's
  pid in it) for as long as a run writes there. The kernel drops the lock when the process dies,
  so a lock file left by a killed run does not block the next one; whoever takes the lock removes
  the temporary files that a killed writer left in the folder.

Every completed write, fsync and rename passes through :func:`io_point` (also from
:mod:`sskt._atomic`), a no-op unless the test hook ``SSKT_TEST_IO`` is set (see there): that is how
the tests kill a run deterministically between any two file operations.
"""

from __future__ import annotations

import errno
import fcntl
import os
import zlib
from pathlib import Path

from ..._atomic import (TMP_SUFFIX, OutputError, _counts, fsync_dir, io_point, os_error,  # noqa: F401
                        remove_stale_temporaries, write_atomic)
from ..._validate import RunError

#: Name of the lock file inside an output folder.
LOCK_NAME = ".sskt.lock"


class FolderBusy(RunError):
    """Another live run holds the output folder."""


def file_crc32(path: Path, size: int | None = None) -> int:
    """CRC-32 (:func:`zlib.crc32`) of the first ``size`` bytes of ``path`` (all of it by default), read in
    pieces of 4 MiB."""
    crc = 0
    left = size
    try:
        with open(path, "rb") as fh:
            while left is None or left > 0:
                piece = fh.read(1 << 22 if left is None else min(1 << 22, left))
                if not piece:
                    break
                crc = zlib.crc32(piece, crc)
                if left is not None:
                    left -= len(piece)
    except OSError as exc:
        raise os_error(path, exc) from None
    return crc


class AppendFile:
    """A file written in whole records; each :meth:`write` is complete on disk or not there at all.

    ``fresh=True`` starts the file with ``header`` (written atomically); otherwise the file is
    opened for appending (it must exist). ``crc`` is the running CRC-32 of everything the file holds
    (a checkpoint keeps it, so that a resume can tell the file is still what the run wrote): given for a
    file whose content is known, else computed from the file.
    """

    def __init__(self, path: Path, *, label: str, fresh: bool, header: str = "", crc: int | None = None):
        self.path = Path(path)
        self.label = label
        if fresh:
            write_atomic(self.path, header, label=label + ".header")
            crc = zlib.crc32(header.encode())
        try:
            self.fh = open(self.path, "ab", buffering=0)
            self.size = os.fstat(self.fh.fileno()).st_size
        except OSError as exc:
            raise os_error(self.path, exc) from None
        self.crc = file_crc32(self.path) if crc is None else crc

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
        self.crc = zlib.crc32(data, self.crc)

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
        remove_stale_temporaries(self.folder)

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
