"""SIGTERM handled as Ctrl-C is: :class:`Terminated`, a :class:`KeyboardInterrupt`, is raised in the
main thread, so every ``except KeyboardInterrupt`` and ``finally`` of a run (its files closed, its
output folder's lock released, the workers of a sweep stopped) serves both.

Only the standard library is imported here: the ``sskt`` entry point installs the handler before it
imports anything else.
"""

from __future__ import annotations

import signal

#: Exit code of a process ended by SIGTERM (128 + 15), as a shell reports it.
TERMINATED_EXIT = 128 + signal.SIGTERM
#: Exit code of a process ended by Ctrl-C (128 + SIGINT).
INTERRUPTED_EXIT = 128 + signal.SIGINT


class Terminated(KeyboardInterrupt):
    """The process was sent SIGTERM (``kill``, a batch system ending a job)."""


def _raise_terminated(signum, frame) -> None:
    # once: what follows is the interruption's own clean-up, which a second SIGTERM must not cut short
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated()


def raise_on_sigterm() -> None:
    """From now on SIGTERM raises :class:`Terminated` in the main thread (call it from there)."""
    signal.signal(signal.SIGTERM, _raise_terminated)


def ignore_interruptions() -> None:
    """Ignore Ctrl-C and SIGTERM (while a process reports that it was interrupted and exits)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):  # not the main thread
            pass


def exit_code(exc: KeyboardInterrupt) -> tuple[str, int]:
    """The one-line message and the exit code of an interruption."""
    if isinstance(exc, Terminated):
        return "sskt: terminated", TERMINATED_EXIT
    return "sskt: interrupted", INTERRUPTED_EXIT
