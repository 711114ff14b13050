"""Command line: ``mbss <subcommand>`` (also ``python -m harness``).

The CLI only parses and formats: the subcommands are the table :data:`harness.commands.COMMANDS`
(help, arguments, handler, the shared options it takes: :data:`harness.cli_args.SHARED`,
each defined once), and the work is done by functions that tests call directly. To add a
subcommand, add one entry there.

Exit codes (:mod:`harness.commands`): 0 success, 1 a failed simulation or check (including an
unmet expectation), 2 bad usage, configuration or input: every
:class:`~harness.errors.MbssError` becomes one line on stderr, ``mbss: error: <message>``, and so
does an operating-system error about the place written (a full disk, a read-only file system:
:func:`harness.paths.os_error_message`).
"""

from __future__ import annotations

import argparse
import sys

from .cli_args import shared_options
from .commands import COMMANDS, EXIT_OK, EXIT_USAGE
from .errors import MbssError, UsageError
from .fmus import package_version
from .paths import os_error_message

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises UsageError instead of exiting (main stays in-process)."""

    def error(self, message: str):
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The ``mbss`` parser with every subcommand of :data:`~harness.commands.COMMANDS`."""
    parser = _Parser(prog="mbss", description="Magnetic ball suspension system co-simulation.")
    parser.add_argument("--version", action="version", version=f"mbss {package_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, command in COMMANDS.items():
        p = sub.add_parser(name, help=command.help, description=command.help,
                           parents=[shared_options(command.options)])
        command.add_arguments(p)
        p.set_defaults(_handler=command.handler)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``mbss`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return args._handler(args)
    except MbssError as exc:
        print(f"mbss: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # a full disk, a read-only place, where no typed check caught it
        if (message := os_error_message(exc)) is None:
            raise  # not about the place: a bug, with its traceback
        print(f"mbss: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version exit through argparse
        return exc.code if isinstance(exc.code, int) else EXIT_OK
