"""``mbss container NAME|SCENARIO.toml [-o FILE] [--algorithm A] [--set ...]``: the arguments
and the handler of the subcommand (registered in :data:`harness.commands.COMMANDS`); the work is
:func:`harness.container.write_container`."""

from __future__ import annotations

import argparse
import sys

from .cli_args import prepare
from .container import assembly_node, write_container
from .scenario import ALGORITHMS

__all__ = ["add_arguments", "handle"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The subcommand's own arguments (``--set`` and the other shared ones:
    :data:`harness.cli_args.SHARED`; ``--set`` values become start values)."""
    parser.epilog = ("--set and --design values are written into the container as the "
                     "embedded FMUs' start values.")
    parser.add_argument("scenario", metavar="NAME|FILE", help="scenario name or .toml file")
    parser.add_argument("-o", "--output", metavar="FILE",
                        help="the container FMU to write (default: out/<scenario>.fmu)")
    parser.add_argument("--algorithm", choices=ALGORITHMS,
                        help="the container's schedule (default: the scenario's): jacobi = the "
                             "toolbox's default mode, gauss-seidel = its sequential mode")


def handle(args: argparse.Namespace) -> int:
    """Write the container; print its file and interface; the toolbox's warnings on stderr."""
    assembly_node()  # the missing extra first, before FMUs are built
    prep = prepare(args, args.scenario)
    out = write_container(prep.scenario, output=args.output, algorithm=args.algorithm,
                          overrides=prep.overrides, fmu_dir=prep.fmu_dir, build=False)
    for message in out.messages:
        print(f"mbss container: fmu-manipulation-toolbox {message}", file=sys.stderr)
    print(f"wrote {out.path} ({out.scenario}, {out.algorithm}, step {out.step} s; "
          f"inputs: {', '.join(out.inputs) or 'none'}; outputs: {', '.join(out.outputs)})")
    return 0
