"""Command-line interface: ``sskt <command>``.

Each layer owns its commands (``sskt.theory_cli``, ``sskt.flows.cli``, ``sskt.dem.cli``, ...); this
module only assembles them and turns every expected error into a one-line message and a non-zero
exit code (2 for bad input), never a traceback.
"""

from __future__ import annotations

import importlib
import os
import sys
import warnings

import click

from ._signals import exit_code
from ._validate import ParameterError, RunError, forget_created_folders, os_error_line, remove_created_folders


class SsktGroup(click.Group):
    """Top-level group that lists commands in the order they were added."""

    def list_commands(self, ctx):  # keep registration order in --help
        return list(self.commands)


@click.group(cls=SsktGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="sskt")
def cli() -> None:
    """sskt: soft-sphere kinetic theory of granular flow, its rival closures, flow solvers
    and a soft-sphere DEM engine. SI units throughout unless a name says reduced (k*, T*)."""


def _register() -> None:
    from .theory_cli import predict

    cli.add_command(predict)
    for modname, attrs in _COMMANDS:
        module = importlib.import_module(f"sskt.{modname}")
        for attr in attrs:
            cli.add_command(getattr(module, attr))


# (module, command objects) added after `predict`, in --help order
_COMMANDS: list[tuple[str, list[str]]] = [
    ("flows.cli", ["cooling", "shear", "regime_map"]),
    ("dem.cli", ["dem"]),
    ("reproduce.cli", ["reproduce"]),
    ("doctor", ["doctor"]),
    ("analyze.cli", ["analyze_cmd"]),
]


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as one line on stderr (no source path or code line, which mean nothing to a user)."""
    click.echo(f"sskt: warning: {message}", err=True)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def main(argv: list[str] | None = None) -> int:
    """Run ``sskt`` with ``argv`` (default: the command line); returns the exit code. The console
    script's entry point, :func:`sskt._entry.main`, calls it (and makes SIGTERM an interruption).

    A command that fails leaves no output folder it created and wrote nothing into."""
    rc = 1
    try:
        rc = _main(argv)
    finally:
        if rc == 0:
            forget_created_folders()
        else:
            remove_created_folders()
    return rc


def _main(argv: list[str] | None) -> int:
    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        _register()
        rc = cli.main(args=argv, prog_name="sskt", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.Abort as exc:  # click's form of Ctrl-C or SIGTERM (and of end of input at a prompt)
        if isinstance(exc.__cause__, KeyboardInterrupt):
            message, code = exit_code(exc.__cause__)
            click.echo(message, err=True)
            return code
        click.echo("sskt: aborted", err=True)
        return 130
    except click.ClickException as exc:
        click.echo(f"sskt: error: {exc.format_message()}", err=True)
        return exc.exit_code
    except (ParameterError, ValueError) as exc:
        click.echo(f"sskt: error: {_one_line(exc)}", err=True)
        return 2
    except FileNotFoundError as exc:  # a path given that does not exist
        click.echo(f"sskt: error: {os_error_line(exc)}", err=True)
        return 2
    except OSError as exc:  # reading or writing failed (disk full, permissions, ...): where, and why
        click.echo(f"sskt: error: {os_error_line(exc)}", err=True)
        return 1
    except RunError as exc:  # the input was valid but the run cannot go on (the message says why)
        click.echo(f"sskt: error: {exc}", err=True)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (sskt._signals.Terminated)
        message, code = exit_code(exc)
        click.echo(message, err=True)
        return code
    except Exception as exc:  # a bug: one line for the user, the traceback with SSKT_TRACEBACK=1
        if os.environ.get("SSKT_TRACEBACK"):
            raise
        click.echo(f"sskt: internal error: {type(exc).__name__}: {_one_line(exc)} (please report it; "
                   "SSKT_TRACEBACK=1 shows the traceback)", err=True)
        return 3
    finally:
        warnings.showwarning = shown
    # without standalone mode click returns the code of a command's Exit instead of raising it
    return rc if isinstance(rc, int) and not isinstance(rc, bool) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
