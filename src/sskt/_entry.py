"""The ``sskt`` console script's entry point (and ``python -m sskt``).

It imports nothing but the standard library before it is ready for an interruption: Ctrl-C or
SIGTERM at any moment, the imports of the commands included, ends the command with one line
("sskt: interrupted", exit 130; "sskt: terminated", exit 143) and no traceback.

CPython ends a process by SIGINT, whatever exit code it was given, when the last ``exec`` or ``eval`` of
a string (dataclasses, Numba and pydantic make functions so) ended in a KeyboardInterrupt, even one
caught afterwards; :func:`main` runs one more, which ends normally, before it returns, so that an
interrupted command exits with 130 at any moment.
"""

from __future__ import annotations

import os
import sys

from ._signals import exit_code, ignore_interruptions, raise_on_sigterm


def main(argv: list[str] | None = None) -> int:
    """Run ``sskt`` with ``argv`` (default: the command line); returns the exit code."""
    try:
        raise_on_sigterm()
        from .cli import main as cli_main

        return cli_main(argv)
    except KeyboardInterrupt as exc:
        ignore_interruptions()
        message, code = exit_code(exc)
        try:
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
        try:
            os.write(2, (message + "\n").encode())
        except OSError:
            pass
        return code
    finally:
        _clear_interrupted_exec()


def _clear_interrupted_exec() -> None:
    """Clear CPython's record that an ``exec`` of a string ended in a KeyboardInterrupt (see the module
    docstring): an ``exec`` of a string resets it as it starts, and this one ends normally."""
    try:
        exec("pass")
    except KeyboardInterrupt:  # a second interruption, just now: it ends the process as it is
        pass
