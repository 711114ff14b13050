"""Command line: ``mbss <subcommand>`` (also ``python -m harness``).

The CLI only parses and formats; the work is done by functions that tests call directly
(:func:`list_lines`, :func:`run_scenario`). Subcommands are data: :data:`SUBCOMMANDS` maps a
name to its help text, a function adding its arguments and a handler returning the exit code.
To add one, add an entry (``SUBCOMMANDS["name"] = Subcommand(help, add_arguments, handler)``).

Exit codes: 0 success, 1 a failed simulation (including an unmet expectation), 2 bad usage
or configuration (one line on stderr: ``mbss: error: <message>``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from harness.commands import COMMANDS
from harness.errors import ConfigurationError, UsageError
from harness.fmus import ensure_fmus, resolve_fmu_dir
from harness.master import simulate
from harness.result import SimulationResult, write_csv
from harness.scenario import ALGORITHMS, list_scenarios, load_scenario
from harness.summary import Summary, format_summary, summarize

__all__ = ["EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "SUBCOMMANDS", "Subcommand", "RunOutput",
           "list_lines", "main", "run_scenario"]  # fmt: skip

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


# ---------------------------------------------------------------------------------------------
# The functions behind the subcommands


def list_lines() -> list[str]:
    """One line per shipped scenario: name and the first line of its description."""
    scenarios = list_scenarios()
    width = max((len(s.name) for s in scenarios), default=0)
    return [f"{s.name:<{width}}  {s.title}" for s in scenarios]


@dataclass(frozen=True)
class RunOutput:
    """What :func:`run_scenario` produced. ``csv``/``png`` are None if nothing was written."""

    result: SimulationResult
    summary: Summary
    csv: Path | None
    png: Path | None


def run_scenario(
    name_or_file: str | Path,
    *,
    output_dir: str | Path = "out",
    algorithm: str | None = None,
    step: float | None = None,
    stop_time: float | None = None,
    fmu_dir: str | Path | None = None,
    build: bool = True,
    log: Callable[[str], None] | None = None,
) -> RunOutput:
    """Load a scenario, run it, write ``<output_dir>/<name>.csv`` and ``.png``, summarise it.

    FMUs are taken from ``fmu_dir`` (default ``$MBSS_FMU_DIR`` or ``<repo>/dist``) and built
    there first if missing (``build=True``; ``log`` is told). A failed simulation (status
    ``error``) writes nothing: a trace that ends early is never left as if it were a result.

    Raises
    ------
    ConfigurationError
        (subclasses of) for a bad scenario name/file, override, FMU, parameter or connection.
    """
    scenario = load_scenario(name_or_file).with_overrides(
        algorithm=algorithm, step=step, stop_time=stop_time
    )
    folder = resolve_fmu_dir(fmu_dir)
    if build:
        names = (scenario.plant.fmu, scenario.controller.fmu)
        folder = ensure_fmus(folder, names=names, log=log)
    result = simulate(scenario, fmu_dir=folder)
    summary = summarize(result, scenario)
    csv = png = None
    if result.ok:
        out = Path(output_dir)
        csv = write_csv(result, out / f"{scenario.name}.csv")
        from harness.plot import plot_result

        png = plot_result(result, out / f"{scenario.name}.png", title=scenario.title)
    return RunOutput(result=result, summary=summary, csv=csv, png=png)


# ---------------------------------------------------------------------------------------------
# Subcommands: arguments and handlers


def _list_args(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def _list(args: argparse.Namespace) -> int:
    for line in list_lines():
        print(line)
    return EXIT_OK


def _run_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="NAME|FILE", help="scenario name or .toml file")
    parser.add_argument("-o", "--output-dir", default="out", metavar="DIR",
                        help="folder for NAME.csv and NAME.png (default: out)")  # fmt: skip
    parser.add_argument("--algorithm", choices=ALGORITHMS, help="override the master algorithm")
    parser.add_argument("--step", type=_positive_float, metavar="H",
                        help="override the communication step [s]")  # fmt: skip
    parser.add_argument("--stop", type=_positive_float, metavar="T",
                        help="override the stop time [s]")  # fmt: skip
    parser.add_argument("--fmu-dir", metavar="DIR",
                        help="FMU folder (default: $MBSS_FMU_DIR or <repo>/dist)")  # fmt: skip


def _run(args: argparse.Namespace) -> int:
    out = run_scenario(
        args.scenario,
        output_dir=args.output_dir,
        algorithm=args.algorithm,
        step=args.step,
        stop_time=args.stop,
        fmu_dir=args.fmu_dir,
        log=_stderr,
    )
    print(format_summary(out.summary))
    if out.csv is not None:
        print(f"wrote:          {out.csv}, {out.png}")
    else:
        _stderr(f"mbss: {out.result.scenario}: simulation failed, no output written")
    return EXIT_OK if out.summary.success else EXIT_FAILED


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive number")
    return value


@dataclass(frozen=True)
class Subcommand:
    """One ``mbss`` subcommand: help text, ``add_arguments(parser)``, ``handler(args) -> int``."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


SUBCOMMANDS: dict[str, Subcommand] = {
    "list": Subcommand("list the scenarios with one-line descriptions", _list_args, _list),
    "run": Subcommand("run a scenario: CSV, PNG and a summary", _run_args, _run),
}

# check, paper, report (and ssp) live in harness.commands; registered here, as data
SUBCOMMANDS.update({name: Subcommand(*entry) for name, entry in COMMANDS.items()})


# ---------------------------------------------------------------------------------------------
# Parser and entry point


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises UsageError instead of exiting (main stays in-process)."""

    def error(self, message: str):
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The ``mbss`` parser with every subcommand of :data:`SUBCOMMANDS`."""
    parser = _Parser(prog="mbss", description="Magnetic ball suspension system co-simulation.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, command in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=command.help, description=command.help)
        command.add_arguments(p)
        p.set_defaults(_handler=command.handler)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``mbss`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return args._handler(args)
    except ConfigurationError as exc:
        _stderr(f"mbss: error: {' '.join(str(exc).split())}")
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version exit through argparse
        return exc.code if isinstance(exc.code, int) else EXIT_OK
