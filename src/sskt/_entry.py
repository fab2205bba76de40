"""The ``sskt`` console script's entry point (and ``python -m sskt``).

It imports nothing but the standard library before it is ready for an interruption: Ctrl-C or
SIGTERM at any moment, the imports of the commands included, ends the command with one line
("sskt: interrupted", exit 130; "sskt: terminated", exit 143) and no traceback.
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
