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
import dataclasses
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from harness import build_cli, cli_args, container_cli
from harness.cli_args import loop_args, positive_float, positive_int
from harness.errors import UsageError
from harness.fmus import FMU_DIR_HELP, ensure_fmus, resolve_fmu_dir
from harness.interrupt import exit_code, interrupted, signal_name, stop_on_signals, stopped
from harness.result import SimulationResult, write_csv
from harness.scenario import ALGORITHMS, list_scenarios, load_scenario
from harness.summary import RUN_EPILOG, Summary, format_summary, summarize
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
    """What :func:`run_scenario` produced. ``csv``/``json``/``png`` are None if not written."""

    result: SimulationResult
    summary: Summary
    csv: Path | None
    png: Path | None
    json: Path | None = None
    record: dict | None = None


def run_scenario(
    name_or_file: str | Path,
    *,
    output_dir: str | Path = "out",
    overrides: Mapping[str, object] | None = None,
    algorithm: str | None = None,
    step: float | None = None,
    stop_time: float | None = None,
    name: str | None = None,
    plot: bool = False,
    fmu_dir: str | Path | None = None, build: bool = True,
    log: Callable[[str], None] | None = None,
    fmi_version: int | None = None, edition: str | None = None, engine: str | None = None,
    expect: bool = True,
) -> RunOutput:
    """Load a scenario, run it with ``overrides``, write its CSV and JSON sidecar, summarise it.

    The outputs are ``<output_dir>/<stem>.csv`` and ``<stem>.json`` (and ``<stem>.png`` with
    ``plot=True``); the stem is ``name`` or the scenario's name, with a short hash of what the
    run changed, if anything (:func:`harness.record.output_stem`). ``overrides`` are
    ``{"controller.p1": -3.0, ...}``. FMUs are taken from ``fmu_dir`` (:mod:`harness.fmus`'s
    lookup) and built there if missing (``build=True``; ``log`` is told), in ``fmi_version``
    and ``edition`` if given; ``expect=False`` reports the ``[expect]`` verdict without failing
    on it. A failed run (status ``error``) writes nothing: a trace cut short is no result.

    Raises
    ------
    ConfigurationError
        (subclasses of) for a bad scenario name/file, override, FMU, parameter or connection.
    """
    from harness.runs import describe_roles, run_session

    base = load_scenario(name_or_file)
    scenario = base.with_overrides(fmi_version=fmi_version, edition=edition)
    folder = resolve_fmu_dir(fmu_dir)
    if build:
        folder = ensure_fmus(folder, names=(scenario.plant.fmu, scenario.controller.fmu),
                             log=log, fmi_version=scenario.fmi_version, edition=scenario.edition)
    overrides = dict(overrides or {})
    result = run_session(scenario, overrides, fmu_dir=folder, algorithm=algorithm, step=step,
                         stop_time=stop_time, engine=engine)
    fmus = describe_roles(scenario, fmu_dir=folder)
    summary = summarize(result, scenario, calculated=_calculated(result, fmus),
                        overrides=overrides, fmus=fmus, expect=expect)
    if not result.ok:
        return RunOutput(result=result, summary=summary, csv=None, png=None)
    return _written(RunOutput(result=result, summary=summary, csv=None, png=None), scenario,
                    overrides, fmus, Path(output_dir), name=name, plot=plot,
                    fmi_changed=(scenario.fmi_version, scenario.edition)
                    != (base.fmi_version, base.edition))


def _written(out: RunOutput, scenario, overrides, fmus, folder: Path, *, name: str | None,
             plot: bool, fmi_changed: bool = False) -> RunOutput:
    """``out`` with its CSV, JSON sidecar (and PNG) written into ``folder``."""
    from harness.record import SETTINGS, output_stem, run_changes, run_record, write_record

    result = out.result
    changes = run_changes(scenario, {k: getattr(result, k) for k in SETTINGS}, overrides)
    changes.update({"fmi_version": scenario.fmi_version, "edition": scenario.edition}
                   if fmi_changed else {})  # not the file's
    stem = output_stem(scenario.name, changes, name=name)  # may hold dots: "--name run.v2"
    files = {"csv": write_csv(result, folder / f"{stem}.csv")}
    if plot:
        from harness.plot import plot_result

        files["png"] = plot_result(result, folder / f"{stem}.png", overrides=overrides,
                                   summary=out.summary)
    record = {**run_record(scenario, result, overrides=overrides, fmus=fmus, files=files),
              "fmi_version": scenario.fmi_version, "edition": scenario.edition}
    return dataclasses.replace(out, csv=files["csv"], png=files.get("png"),
                               json=write_record(record, folder / f"{stem}.json"),
                               record=record)


def _calculated(result, fmus) -> dict[str, tuple[float, str]]:
    """``{name: (value, unit)}`` of the calculated parameters read back (for the summary)."""
    from harness.record import calculated_parameters

    units = {v.name: v.unit for fmu in fmus.values() for v in fmu.variables}
    return {name: (value, units.get(name, "")) for values in
            calculated_parameters(result, fmus).values() for name, value in values.items()}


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


def _set_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="ROLE.NAME=VALUE",
                        help="override a parameter for this run, e.g. --set controller.p1=-3 "
                             "--set plant.M=0.22 (typed by the FMU's variable; repeatable)")


def _run_args(parser: argparse.ArgumentParser) -> None:
    parser.epilog = RUN_EPILOG
    parser.add_argument("scenario", metavar="NAME|FILE", help="scenario name or .toml file")
    parser.add_argument("-o", "--output-dir", default="out", metavar="DIR",
                        help="folder for the outputs (default: out)")
    parser.add_argument("--name", metavar="STEM",
                        help="file stem of the outputs (default: the scenario's name, plus a "
                             "short hash of the overrides and settings when there are any)")
    _set_arg(parser)
    parser.add_argument("--algorithm", choices=ALGORITHMS, help="override the master algorithm")
    parser.add_argument("--step", type=positive_float, metavar="H",
                        help="override the communication step [s]")  # fmt: skip
    parser.add_argument("--stop", type=positive_float, metavar="T",
                        help="override the stop time [s]")  # fmt: skip
    parser.add_argument("--plot", action="store_true",
                        help="also draw STEM.png (output, input and states)")
    cli_args.design_arg(parser)
    cli_args.no_expect_arg(parser)
    loop_args(parser)
    _fmu_dir_arg(parser)


def _run(args: argparse.Namespace) -> int:
    folder, overrides = _prepared(args.scenario, args)
    with stop_on_signals():  # SIGINT/SIGTERM: the run stops, what it computed is written
        out = run_scenario(args.scenario, output_dir=args.output_dir, overrides=overrides,
                           algorithm=args.algorithm, step=args.step, stop_time=args.stop,
                           name=args.name, plot=args.plot, fmu_dir=folder, build=False,
                           fmi_version=args.fmi_version, edition=args.edition,
                           engine=args.engine, expect=not args.no_expect)
    print(format_summary(out.summary))
    if out.csv is not None:
        written = [p for p in (out.csv, out.json, out.png) if p is not None]
        print(f"wrote:          {', '.join(str(p) for p in written)}")
    else:
        _stderr(f"mbss: {out.result.scenario}: simulation failed, no output written")
    if signum := interrupted():  # a compiled run ends before it sees one: it ran to its end
        done = ("the trace so far written" if out.result.status == "interrupted" else
                f"{signal_name(signum)} came when the run had ended; its trace written")
        _stderr(f"mbss: {out.result.scenario}: {out.result.message or 'stopped'}; {done}")
        return exit_code(signum)
    return EXIT_OK if out.summary.success else EXIT_FAILED


def _prepared(scenario: str, args: argparse.Namespace) -> tuple[Path, dict[str, object]]:
    """The FMU folder (FMUs built there if missing) and the typed ``--set`` overrides."""
    from harness.overrides import parse_sets, typed_overrides

    sets = parse_sets(args.set)  # syntax errors before anything is built
    version = getattr(args, "fmi_version", None)  # mbss ssp has no --fmi-version
    loaded = load_scenario(scenario).with_overrides(fmi_version=version,
                                                    edition=getattr(args, "edition", None))
    folder = ensure_fmus(resolve_fmu_dir(args.fmu_dir), fmi_version=loaded.fmi_version,
                         names=(loaded.plant.fmu, loaded.controller.fmu), log=_stderr,
                         edition=loaded.edition)
    from harness.design_point import with_design  # --design (mbss ssp has none)

    overrides = typed_overrides(sets, loaded, fmu_dir=folder)
    return folder, with_design(loaded, getattr(args, "design", None), overrides, fmu_dir=folder)


def _ensure_fmus_for(names, fmu_dir, fmi_version: int | None = None,
                     edition: str | None = None) -> Path:
    """The FMU folder, with the FMUs the scenarios need (of their FMI version and edition)
    built if missing."""
    scenarios = [load_scenario(n).with_overrides(fmi_version=fmi_version, edition=edition)
                 for n in names]
    folder = resolve_fmu_dir(fmu_dir)
    for version, kind in sorted({(s.fmi_version, s.edition) for s in scenarios}):
        needed = sorted({fmu for s in scenarios if (s.fmi_version, s.edition) == (version, kind)
                         for fmu in (s.plant.fmu, s.controller.fmu)})
        folder = ensure_fmus(folder, names=needed, log=_stderr, fmi_version=version,
                             edition=kind)
    return folder


def _check_args(parser):
    parser.add_argument("scenarios", nargs="*", metavar="NAME|FILE",
                        help="scenarios to check (shipped names or .toml files)")
    parser.add_argument("--all", action="store_true", help="check every shipped scenario")
    parser.add_argument("--references", metavar="DIR",
                        help="folder of the references (NAME_ref.csv, NAME_ref.opt), e.g. from "
                             "python -m reference.generate FILE --out DIR (default: the "
                             "package's)")
    _set_arg(parser)
    parser.add_argument("-o", "--output-dir", metavar="DIR",
                        help="also draw an overlay figure per scenario into DIR")
    cli_args.design_arg(parser)
    cli_args.no_expect_arg(parser)
    loop_args(parser)
    _fmu_dir_arg(parser)


def _check(args) -> int:
    from harness.check import format_table, run_and_check
    from harness.expect import expectation_lines
    from harness.scenario import scenario_names

    if args.all == bool(args.scenarios):
        raise UsageError("mbss check: name scenarios or give --all (not both)")
    names = scenario_names() if args.all else args.scenarios
    if (args.set or args.design) and len(names) > 1:
        raise UsageError("mbss check: --set and --design apply to one scenario; name exactly one")
    folder = _ensure_fmus_for(names, args.fmu_dir, args.fmi_version, args.edition)
    overrides = _prepared(names[0], args)[1] if args.set or args.design else None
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
    return EXIT_OK if all(c.passed for c in checks) and not unmet else EXIT_FAILED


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
    _fmu_dir_arg(parser)


def _report(args) -> int:
    from harness.paper.report import write_report
    from harness.paper.study_page import StudyPlan
    from harness.scenario import scenario_names

    names = scenario_names()
    studies = None if args.no_studies else StudyPlan(sweep_dir=Path(args.sweep_dir))
    folder = _ensure_fmus_for(names, args.fmu_dir)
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
    _set_arg(parser)
    _fmu_dir_arg(parser)


def _ssp(args) -> int:
    from harness.overrides import apply_overrides
    from harness.ssp import write_all_ssp, write_ssp

    if args.all == bool(args.scenarios) or len(args.scenarios) > 1:
        raise UsageError("mbss ssp: name one scenario (-o FILE.ssp) or give --all (-o DIR)")
    if args.all and args.set:
        raise UsageError("mbss ssp: --set applies to one scenario; name it instead of --all")
    folder = ensure_fmus(resolve_fmu_dir(args.fmu_dir), log=_stderr)
    if args.all:
        written = list(write_all_ssp(args.output, fmu_dir=folder).values())
    else:
        if not args.output.endswith(".ssp"):
            raise UsageError(f"mbss ssp: -o {args.output}: expected a file name ending in .ssp")
        overrides = _prepared(args.scenarios[0], args)[1]
        # write_ssp checks every parameter value against the FMUs (harness.wiring)
        scenario = apply_overrides(load_scenario(args.scenarios[0]), overrides, fmu_dir=folder)
        written = [write_ssp(scenario, args.output, fmu_dir=folder)]
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def _fmu_args(parser):
    parser.add_argument("fmu", metavar="NAME|FILE",
                        help="model identifier (e.g. MaglevPlant) or a path to an .fmu")
    _fmu_dir_arg(parser)


def _fmu(args) -> int:
    from harness.describe import describe_fmu, format_description
    from harness.registry import FMU_NAMES

    folder = resolve_fmu_dir(args.fmu_dir)
    if args.fmu in FMU_NAMES:
        folder = ensure_fmus(folder, names=[args.fmu], log=_stderr)
    print(format_description(describe_fmu(args.fmu, fmu_dir=folder)))
    return EXIT_OK


def _bench_args(parser):
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--steps", type=positive_int, default=20_000, metavar="N",
                        help="communication steps per run (default: 20000)")
    parser.add_argument("--repeat", type=positive_int, default=5, metavar="R",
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
    "container": Subcommand("write a scenario's closed loop as one FMU (fmu-manipulation-toolbox)",
                            container_cli.add_arguments, container_cli.handle),
    "fmu": Subcommand("describe a built FMU: its equations and its variables (causality, unit, "
                      "default, description)", _fmu_args, _fmu),
    "build": Subcommand("build the FMUs from their sources in fmu_src/ (into the FMU folder)",
                        build_cli.add_arguments, build_cli.handle),
    "sweep": Subcommand("run a parameter sweep or a shipped study on Dask",
                        sweep_cli.add_arguments, sweep_cli.handle),
    "bench": Subcommand("time the harness beside libcosim, Ecos, fmpy, python-control, scipy "
                        "and the FMI floor", _bench_args, _bench),
}
