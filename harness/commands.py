"""The ``mbss`` subcommands, as data: :data:`COMMANDS` maps a name to a :class:`Subcommand`.

Each entry is a help text, a function adding its arguments to an ``argparse`` parser and a
handler ``handler(args) -> exit code``; :mod:`harness.cli` builds the parser from the table, so
adding a subcommand is adding one entry. The handlers only parse and format: the work is done by
functions that Python and the tests call directly (:func:`list_lines`, :func:`run_scenario`,
:func:`harness.check.run_and_check`, :mod:`harness.paper`,
:func:`harness.paper.report.write_report`, :mod:`harness.ssp`).

Exit codes: :data:`EXIT_OK` (0) success, :data:`EXIT_FAILED` (1) a failed simulation or check
(including an unmet expectation), :data:`EXIT_USAGE` (2) bad usage, configuration or input (any
:class:`~harness.errors.MbssError`: one line on stderr, ``mbss: error: <message>``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from harness.errors import UsageError
from harness.fmus import FMU_DIR_HELP, FMU_DIR_LOOKUP, ensure_fmus, resolve_fmu_dir
from harness.master import simulate
from harness.result import SimulationResult, write_csv
from harness.scenario import ALGORITHMS, list_scenarios, load_scenario
from harness.summary import Summary, format_summary, summarize
from harness.sweep import cli as sweep_cli

__all__ = ["COMMANDS", "EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "RunOutput", "Subcommand",
           "list_lines", "run_scenario"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


@dataclass(frozen=True)
class Subcommand:
    """One ``mbss`` subcommand: help text, ``add_arguments(parser)``, ``handler(args) -> int``."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


# ---------------------------------------------------------------------------------------------
# The functions behind list and run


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

    FMUs are taken from ``fmu_dir`` (default: the lookup order of :mod:`harness.fmus`) and built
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
# Arguments and handlers


def _fmu_dir_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--fmu-dir", metavar="DIR", help=FMU_DIR_HELP)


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
    _fmu_dir_arg(parser)


def _run(args: argparse.Namespace) -> int:
    out = run_scenario(args.scenario, output_dir=args.output_dir, algorithm=args.algorithm,
                       step=args.step, stop_time=args.stop, fmu_dir=args.fmu_dir, log=_stderr)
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


def _ensure_fmus_for(names, fmu_dir) -> Path:
    """The FMU folder, with the FMUs the scenarios need built there if missing."""
    scenarios = [load_scenario(n) for n in names]
    needed = sorted({s.plant.fmu for s in scenarios} | {s.controller.fmu for s in scenarios})
    return ensure_fmus(resolve_fmu_dir(fmu_dir), names=needed, log=_stderr)


def _check_args(parser):
    parser.add_argument("scenarios", nargs="*", metavar="NAME", help="scenarios to check")
    parser.add_argument("--all", action="store_true", help="check every shipped scenario")
    parser.add_argument("-o", "--output-dir", default="out/check", metavar="DIR",
                        help="folder for the overlay figures (default: out/check)")
    _fmu_dir_arg(parser)


def _check(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from harness.check import format_table, run_and_check
    from harness.scenario import scenario_names

    if args.all == bool(args.scenarios):
        raise UsageError("mbss check: name scenarios or give --all (not both)")
    names = scenario_names() if args.all else args.scenarios
    runs = run_and_check(names, fmu_dir=_ensure_fmus_for(names, args.fmu_dir),
                         figures_dir=args.output_dir)
    checks = [run.check for run in runs]
    print(format_table(checks))
    print(f"overlay figures: {args.output_dir}/<scenario>_check.png")
    return EXIT_OK if all(c.passed for c in checks) else EXIT_FAILED


def _paper_args(parser):
    parser.add_argument("--format", default="markdown", choices=("markdown", "json"),
                        help="output format (default: markdown)")


def _paper(args) -> int:
    from harness import paper

    print(paper.render(paper.paper_table(), args.format))
    return EXIT_OK


def _report_args(parser):
    parser.add_argument("-o", "--output-dir", default="out/report", metavar="DIR",
                        help="folder for index.html and its images (default: out/report)")
    _fmu_dir_arg(parser)


def _report(args) -> int:
    from harness.paper.report import write_report
    from harness.scenario import scenario_names

    names = scenario_names()
    report = write_report(args.output_dir, fmu_dir=_ensure_fmus_for(names, args.fmu_dir),
                          names=names)
    print(f"wrote {report.path} (open it in a browser)")
    if not report.passed:
        _stderr("mbss report: some scenarios failed their check; see section 3")
    return EXIT_OK if report.passed else EXIT_FAILED


def _ssp_args(parser):
    parser.add_argument("scenarios", nargs="*", metavar="NAME", help="scenario to package")
    parser.add_argument("--all", action="store_true", help="every paper scenario")
    parser.add_argument("-o", "--output", required=True, metavar="FILE|DIR",
                        help="the .ssp file (one scenario) or a folder (--all)")
    _fmu_dir_arg(parser)


def _ssp(args) -> int:
    from harness.ssp import write_all_ssp, write_ssp

    if args.all == bool(args.scenarios) or len(args.scenarios) > 1:
        raise UsageError("mbss ssp: name one scenario (-o FILE.ssp) or give --all (-o DIR)")
    folder = ensure_fmus(resolve_fmu_dir(args.fmu_dir), log=_stderr)
    if args.all:
        written = list(write_all_ssp(args.output, fmu_dir=folder).values())
    else:
        if not args.output.endswith(".ssp"):
            raise UsageError(f"mbss ssp: -o {args.output}: expected a file name ending in .ssp")
        written = [write_ssp(args.scenarios[0], args.output, fmu_dir=folder)]
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def _build_args(parser):
    from harness.registry import FMU_NAMES

    parser.add_argument("--dest", metavar="DIR",
                        help=f"folder for the .fmu files (default: {FMU_DIR_LOOKUP})")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=FMU_NAMES,
                        help="build only these FMUs")
    parser.add_argument("--markdown", action="store_true",
                        help="print the README's variable tables and exit (builds nothing)")


def _build(args) -> int:
    from harness.build import build_all, markdown_tables

    if args.markdown:
        print(markdown_tables())
    else:
        build_all(resolve_fmu_dir(args.dest), args.only, log=print)
    return EXIT_OK


def _bench_args(parser):
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--steps", type=_positive_int, default=20_000, metavar="N",
                        help="communication steps per run (default: 20000)")
    parser.add_argument("--repeat", type=_positive_int, default=5, metavar="R",
                        help="runs of each contender, in turns; the median is reported "
                             "(default: 5)")
    _fmu_dir_arg(parser)


def _bench(args) -> int:
    from harness import bench
    from harness.bench.cases import BENCH_SCENARIOS

    folder = _ensure_fmus_for([*BENCH_SCENARIOS, "nonlinear_state_feedback_keep_gap"],
                              args.fmu_dir)
    print(bench.main(steps=args.steps, repeat=args.repeat, fmu_dir=folder, as_json=args.json,
                     log=_stderr))
    return EXIT_OK


def _positive_int(text: str) -> int:
    """A whole number >= 1 (``--steps``, ``--repeat``)."""
    value = int(text) if text.strip().isdigit() else 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive whole number")
    return value


COMMANDS: dict[str, Subcommand] = {
    "list": Subcommand("list the scenarios with one-line descriptions", _list_args, _list),
    "run": Subcommand("run a scenario: CSV, PNG and a summary", _run_args, _run),
    "check": Subcommand("run scenarios and check them against the references", _check_args,
                        _check),
    "paper": Subcommand("the paper's printed numbers beside their recomputation", _paper_args,
                        _paper),
    "report": Subcommand("write the HTML reproduction report", _report_args, _report),
    "ssp": Subcommand("write SSP 1.0 packages of scenarios (for libcosim, Ecos, OMSimulator)",
                      _ssp_args, _ssp),
    "build": Subcommand("build the FMUs from their sources in fmu_src/ (into the FMU folder)",
                        _build_args, _build),
    "sweep": Subcommand("run a parameter sweep or a shipped study on Dask",
                        sweep_cli.add_arguments, sweep_cli.handle),
    "bench": Subcommand("time the harness beside libcosim, Ecos, fmpy, python-control, scipy "
                        "and the FMI floor", _bench_args, _bench),
}
