"""``mbss container NAME|SCENARIO.toml [-o FILE] [--algorithm A] [--set ...]``: the arguments
and the handler of the subcommand (registered in :data:`harness.commands.COMMANDS`); the work is
:func:`harness.container.write_container`."""

from __future__ import annotations

import argparse
import sys

from harness.cli_args import edition_arg
from harness.container import assembly_node, write_container
from harness.fmus import FMU_DIR_HELP, ensure_fmus, resolve_fmu_dir
from harness.overrides import parse_sets, typed_overrides
from harness.scenario import ALGORITHMS, load_scenario

__all__ = ["add_arguments", "handle"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The subcommand's arguments."""
    parser.add_argument("scenario", metavar="NAME|FILE", help="scenario name or .toml file")
    parser.add_argument("-o", "--output", metavar="FILE",
                        help="the container FMU to write (default: out/<scenario>.fmu)")
    parser.add_argument("--algorithm", choices=ALGORITHMS,
                        help="the container's schedule (default: the scenario's): jacobi = the "
                             "toolbox's default mode, gauss-seidel = its sequential mode")
    parser.add_argument("--set", action="append", default=[], metavar="ROLE.NAME=VALUE",
                        help="override a parameter (written as a start value; repeatable)")
    edition_arg(parser)
    parser.add_argument("--fmu-dir", metavar="DIR", help=FMU_DIR_HELP)


def handle(args: argparse.Namespace) -> int:
    """Write the container; print its file and interface; the toolbox's warnings on stderr."""
    assembly_node()  # the missing extra first, before FMUs are built
    sets = parse_sets(args.set)
    scenario = load_scenario(args.scenario).with_overrides(edition=args.edition)
    folder = ensure_fmus(resolve_fmu_dir(args.fmu_dir),
                         names=(scenario.plant.fmu, scenario.controller.fmu),
                         log=lambda line: print(line, file=sys.stderr), edition=scenario.edition)
    out = write_container(args.scenario, output=args.output, algorithm=args.algorithm,
                          overrides=typed_overrides(sets, scenario, fmu_dir=folder),
                          fmu_dir=folder, build=False, edition=scenario.edition)
    for message in out.messages:
        print(f"mbss container: fmu-manipulation-toolbox {message}", file=sys.stderr)
    print(f"wrote {out.path} ({out.scenario}, {out.algorithm}, step {out.step} s; "
          f"inputs: {', '.join(out.inputs) or 'none'}; outputs: {', '.join(out.outputs)})")
    return 0
