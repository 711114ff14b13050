"""The ``mbss`` subcommands, as data: :data:`COMMANDS` maps a name to a :class:`Subcommand`.

:mod:`harness.cli` builds the parser from the table (help, arguments, handler). The handlers only
parse and format: the work is done by functions that Python and the tests call directly.

Exit codes: :data:`EXIT_OK` (0) success, :data:`EXIT_FAILED` (1) a failed simulation or check
(including an unmet expectation), :data:`EXIT_USAGE` (2) bad usage, configuration or input (any
:class:`~harness.errors.MbssError`: one line on stderr, ``mbss: error: <message>``), 128 + the
signal (130, 143) a run, check, sweep or report stopped by SIGINT or SIGTERM, what it had
computed written (:mod:`harness.interrupt`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from . import build_cli, container_cli, paths
from .cli_args import fmu_folder, positive_float, positive_int, prepare
from .errors import UsageError
from .interrupt import exit_code, interrupted, signal_name, stop_on_signals, stopped
from .runs import RunOutput, run_scenario
from .scenario import ALGORITHMS, list_scenarios
from .summary import RUN_EPILOG, format_summary
from .sweep import subcommand as sweep_cli

__all__ = ["COMMANDS", "EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "RunOutput", "Subcommand",
           "list_lines", "run_scenario"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


@dataclass(frozen=True)
class Subcommand:
    """One ``mbss`` subcommand: help text, ``add_arguments(parser)``, ``handler(args) -> int``."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]
    #: the shared options it takes (:data:`harness.cli_args.SHARED`), one definition each
    options: tuple[str, ...] = ()


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)

# ---------------------------------------------------------------------------------------------
# The function behind list (run: harness.runs.run_scenario)


def list_lines() -> list[str]:
    """One line per shipped scenario: name and the first line of its description."""
    scenarios = list_scenarios()
    width = max((len(s.name) for s in scenarios), default=0)
    return [f"{s.name:<{width}}  {s.title}" for s in scenarios]


# ---------------------------------------------------------------------------------------------
# Arguments and handlers (the shared options: harness.cli_args.SHARED, named in COMMANDS)


def _list_args(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def _list(args: argparse.Namespace) -> int:
    for line in list_lines():
        print(line)
    return EXIT_OK


def _run_args(parser: argparse.ArgumentParser) -> None:
    parser.epilog = RUN_EPILOG
    parser.add_argument("scenario", metavar="NAME|FILE", help="scenario name or .toml file")
    parser.add_argument("-o", "--output-dir", default="out", metavar="DIR",
                        help="folder for the outputs (default: out)")
    parser.add_argument("--name", metavar="STEM",
                        help="file stem of the outputs (default: the scenario's name, plus a "
                             "short hash of the overrides and settings when there are any)")
    parser.add_argument("--algorithm", choices=ALGORITHMS, help="override the master algorithm")
    parser.add_argument("--step", type=positive_float, metavar="H",
                        help="override the communication step [s]")  # fmt: skip
    parser.add_argument("--stop", type=positive_float, metavar="T",
                        help="override the stop time [s]")  # fmt: skip
    parser.add_argument("--plot", action="store_true",
                        help="also draw STEM.png (output, input and states)")


def _run(args: argparse.Namespace) -> int:
    paths.run_outputs(args.output_dir, args.name)  # -o a file, --name a path: refused first
    prep = prepare(args, args.scenario)
    out = run_scenario(prep.scenario, output_dir=args.output_dir, overrides=prep.overrides,
                       algorithm=args.algorithm, step=args.step, stop_time=args.stop,
                       name=args.name, plot=args.plot, fmu_dir=prep.fmu_dir, build=False,
                       engine=args.engine, expect=not args.no_expect, signals=True)
    out.result.raise_if_refused()  # a parameter an FMU refused at initialisation: exit 2
    print(format_summary(out.summary))
    if out.csv is not None:
        written = [p for p in (out.csv, out.json, out.png) if p is not None]
        print(f"wrote:          {', '.join(str(p) for p in written)}")
    else:
        _stderr(f"mbss: {out.result.scenario}: simulation failed, no output written")
    if out.signal:  # a compiled run ends before it sees one: it ran to its end
        done = ("the trace so far written" if out.result.status == "interrupted" else
                f"{signal_name(out.signal)} came when the run had ended; its trace written")
        _stderr(f"mbss: {out.result.scenario}: {out.result.message or 'stopped'}; {done}")
        return exit_code(out.signal)
    return EXIT_OK if out.summary.success else EXIT_FAILED


def _check_args(parser):
    parser.add_argument("scenarios", nargs="*", metavar="NAME|FILE",
                        help="scenarios to check (shipped names or .toml files)")
    parser.add_argument("--all", action="store_true", help="check every shipped scenario")
    parser.add_argument("--references", metavar="DIR",
                        help="folder of the references (NAME_ref.csv, NAME_ref.opt), e.g. from "
                             "python -m reference.generate FILE --out DIR (default: the "
                             "package's)")
    parser.add_argument("-o", "--output-dir", metavar="DIR",
                        help="also draw an overlay figure per scenario into DIR")


def _check(args) -> int:
    from .check import format_table, run_and_check
    from .expect import expectation_lines
    from .scenario import scenario_names

    if args.all == bool(args.scenarios):
        raise UsageError("mbss check: name scenarios or give --all (not both)")
    names = scenario_names() if args.all else args.scenarios
    if args.output_dir:  # a file there: refused before any scenario runs
        paths.output_dir(args.output_dir, "-o")
    if (args.set or args.design) and len(names) > 1:
        raise UsageError("mbss check: --set and --design apply to one scenario; name exactly one")
    if args.set or args.design:  # one scenario
        prep = prepare(args, names[0])
        folder, overrides = prep.fmu_dir, prep.overrides
    else:
        folder, overrides = fmu_folder(args, names), None
    with stop_on_signals():  # SIGINT/SIGTERM: the runs stop, the verdicts so far are printed
        runs = run_and_check(names, fmu_dir=folder, figures_dir=args.output_dir,
                             ref_dir=args.references, overrides=overrides, workers=None,
                             progress=_stderr, fmi_version=args.fmi_version,
                             edition=args.edition, engine=args.engine)
    checks = [run.check for run in runs]
    lines, unmet = expectation_lines(runs, applied=not args.no_expect)
    print("\n".join([*lines, format_table(checks)]))  # the verdict line stays last
    if args.output_dir:
        print(f"overlay figures: {args.output_dir}/<scenario>_check.png")
    if signum := interrupted():
        return stopped("check", signum, f"{len(runs)} of {len(names)} scenarios run (the "
                       "interrupted ones checked as far as they went), their verdicts above")
    for run in runs:  # an FMU refused a parameter: a configuration error (exit 2), table kept
        run.result.raise_if_refused()
    return EXIT_OK if all(c.passed for c in checks) and not unmet else EXIT_FAILED


def _paper_args(parser):
    parser.add_argument("--format", default="markdown", choices=("markdown", "json"),
                        help="output format (default: markdown)")


def _paper(args) -> int:
    from . import paper

    print(paper.render(paper.paper_table(), args.format))
    return EXIT_OK


def _report_args(parser):
    parser.add_argument("-o", "--output-dir", default="out/report", metavar="DIR",
                        help="folder for index.html and its images (default: out/report)")
    parser.add_argument("--overlays", action="store_true",
                        help="also draw each scenario's check overlay (trace, reference, "
                             "difference), linked from its line")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes running the scenarios (default: every core)")
    parser.add_argument("--sweep-dir", default="out/sweep", metavar="DIR",
                        help="where the studies' full results are (what 'mbss sweep NAME' "
                             "writes: DIR/NAME/results.csv; default: out/sweep); a study "
                             "without any is shown from a coarse run the report makes")
    parser.add_argument("--no-studies", action="store_true",
                        help="leave the Studies section (and its coarse runs) out")


def _report(args) -> int:
    from .paper.report import write_report
    from .paper.study_page import StudyPlan
    from .scenario import scenario_names

    names = scenario_names()
    studies = None if args.no_studies else StudyPlan(sweep_dir=Path(args.sweep_dir))
    folder = fmu_folder(args, names)
    with stop_on_signals():  # SIGINT/SIGTERM: the jobs stop, no page is written from a part
        report = write_report(args.output_dir, fmu_dir=folder, names=names,
                              workers=args.workers, progress=_stderr, overlays=args.overlays,
                              studies=studies)
    if signum := interrupted():
        return stopped("report", signum, report.unfinished)
    print(f"wrote {report.path} (open it in a browser); {report.wall_time:.1f} s wall time, "
          f"{report.cpu_time:.1f} s CPU time")
    if not report.passed:
        _stderr("mbss report: some scenarios failed their check; see 'Every scenario against "
                "its independent reference'")
    return EXIT_OK if report.passed else EXIT_FAILED


def _ssp_args(parser):
    parser.add_argument("scenarios", nargs="*", metavar="NAME", help="scenario to package")
    parser.add_argument("--all", action="store_true", help="every paper scenario")
    parser.add_argument("-o", "--output", required=True, metavar="FILE|DIR",
                        help="the .ssp file (one scenario) or a folder (--all)")


def _ssp(args) -> int:
    from .scenario import PAPER_SCENARIOS
    from .ssp import write_ssp

    if args.all == bool(args.scenarios) or len(args.scenarios) > 1:
        raise UsageError("mbss ssp: name one scenario (-o FILE.ssp) or give --all (-o DIR)")
    if args.all and (args.set or args.design):
        raise UsageError("mbss ssp: --set and --design apply to one scenario; name it instead "
                         "of --all")
    if not args.all and not args.output.endswith(".ssp"):
        raise UsageError(f"mbss ssp: -o {args.output}: expected a file name ending in .ssp")
    if args.all:
        paths.output_dir(args.output, "-o")  # a file of that name: refused before any build
    jobs = {name: Path(args.output) / f"{name}.ssp" for name in PAPER_SCENARIOS} if args.all \
        else {args.scenarios[0]: Path(args.output)}
    for name, target in jobs.items():
        prep = prepare(args, name)
        # write_ssp checks every parameter value against the FMUs (harness.wiring)
        print(f"wrote {write_ssp(_configured(prep), target, fmu_dir=prep.fmu_dir)}")
    return EXIT_OK


def _configured(prep):
    """The prepared scenario with its overrides (and [design]) in its tables."""
    from .design_point import fmu_defaults
    from .overrides import configure

    scenario = prep.scenario
    defaults = fmu_defaults(scenario, fmu_dir=prep.fmu_dir) if scenario.design else None
    return configure(scenario, prep.overrides, defaults=defaults)


def _fmu_args(parser):
    parser.add_argument("fmu", metavar="NAME|FILE",
                        help="model identifier (e.g. MaglevPlant) or a path to an .fmu")


def _fmu(args) -> int:
    from .describe import describe_fmu, format_description
    from .fmus import ensure_fmus, resolve_fmu_dir
    from .registry import FMU_NAMES
    from .scenario import FMI_VERSIONS

    version, edition = args.fmi_version or 2, args.edition or "python"
    if version not in FMI_VERSIONS:
        raise UsageError(f"--fmi-version {version}: expected one of "
                         f"{', '.join(map(str, FMI_VERSIONS))}")
    folder = resolve_fmu_dir(args.fmu_dir)
    if args.fmu in FMU_NAMES:
        folder = ensure_fmus(folder, names=[args.fmu], log=_stderr, fmi_version=version,
                             edition=edition)
    print(format_description(describe_fmu(args.fmu, fmu_dir=folder, fmi_version=version,
                                          edition=edition)))
    return EXIT_OK


def _bench_args(parser):
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--steps", type=positive_int, default=20_000, metavar="N",
                        help="communication steps per run (default: 20000)")
    parser.add_argument("--repeat", type=positive_int, default=5, metavar="R",
                        help="runs of each contender, in turns; the median is reported "
                             "(default: 5)")


def _bench(args) -> int:
    from . import bench
    from .bench.cases import BENCH_SCENARIOS

    folder = fmu_folder(args, [*BENCH_SCENARIOS, "nonlinear_state_feedback_keep_gap"])
    print(bench.main(steps=args.steps, repeat=args.repeat, fmu_dir=folder, as_json=args.json,
                     log=_stderr))
    return EXIT_OK


#: The shared options of the commands that run one scenario, and of those that write one.
_RUN = ("set", "design", "no-expect", "fmi-version", "edition", "engine", "fmu-dir")
_WRITE = ("set", "design", "edition", "fmu-dir")

COMMANDS: dict[str, Subcommand] = {
    "list": Subcommand("list the scenarios with one-line descriptions", _list_args, _list),
    "run": Subcommand("run a scenario: CSV, PNG and a summary", _run_args, _run, _RUN),
    "check": Subcommand("run scenarios and check them against the references", _check_args,
                        _check, _RUN),
    "paper": Subcommand("the paper's printed numbers beside their recomputation", _paper_args,
                        _paper),
    "report": Subcommand("write the HTML reproduction report", _report_args, _report,
                         ("fmu-dir",)),
    "ssp": Subcommand("write SSP 1.0 packages of scenarios (for libcosim, Ecos, OMSimulator)",
                      _ssp_args, _ssp, _WRITE),
    "container": Subcommand("write a scenario's closed loop as one FMU (fmu-manipulation-toolbox)",
                            container_cli.add_arguments, container_cli.handle, _WRITE),
    "fmu": Subcommand("describe a built FMU: its equations and its variables (causality, unit, "
                      "default, description)", _fmu_args, _fmu,
                      ("fmi-version", "edition", "fmu-dir")),
    "build": Subcommand("build the FMUs from their sources in fmu_src/ (into the FMU folder)",
                        build_cli.add_arguments, build_cli.handle),
    "sweep": Subcommand("run a parameter sweep or a shipped study on Dask",
                        sweep_cli.add_arguments, sweep_cli.handle,
                        ("set", "design", "fmi-version", "edition", "engine", "fmu-dir")),
    "bench": Subcommand("time the harness beside libcosim, Ecos, fmpy, python-control, scipy "
                        "and the FMI floor", _bench_args, _bench, ("fmu-dir",)),
}
