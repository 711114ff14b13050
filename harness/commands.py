"""The ``mbss`` subcommands beyond ``list`` and ``run``: check, paper, report, ssp.

Each is ``(help, add_arguments, handler)``; :mod:`harness.cli` registers them.  The handlers only
parse and format: the work is done by :func:`harness.check.run_and_check`, :mod:`harness.paper`,
:func:`harness.report.write_report` and :mod:`harness.ssp`.
"""

from __future__ import annotations

import sys

from harness.errors import UsageError
from harness.sweep import cli as sweep_cli

__all__ = ["COMMANDS"]

EXIT_OK, EXIT_FAILED = 0, 1


def _ensure_fmus_for(names, fmu_dir):
    """The FMU folder, with the FMUs the scenarios need built there if missing."""
    from harness.fmus import ensure_fmus, resolve_fmu_dir
    from harness.scenario import load_scenario

    scenarios = [load_scenario(n) for n in names]
    needed = sorted({s.plant.fmu for s in scenarios} | {s.controller.fmu for s in scenarios})
    return ensure_fmus(resolve_fmu_dir(fmu_dir), names=needed,
                       log=lambda msg: print(msg, file=sys.stderr))


def _fmu_dir_arg(parser):
    parser.add_argument("--fmu-dir", metavar="DIR",
                        help="FMU folder (default: $MBSS_FMU_DIR or <repo>/dist)")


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
    from harness.report import write_report
    from harness.scenario import scenario_names

    names = scenario_names()
    report = write_report(args.output_dir, fmu_dir=_ensure_fmus_for(names, args.fmu_dir),
                          names=names)
    print(f"wrote {report.path} (open it in a browser)")
    if not report.passed:
        print("mbss report: some scenarios failed their check; see section 3", file=sys.stderr)
    return EXIT_OK if report.passed else EXIT_FAILED


def _ssp_args(parser):
    parser.add_argument("scenarios", nargs="*", metavar="NAME", help="scenario to package")
    parser.add_argument("--all", action="store_true", help="every paper scenario")
    parser.add_argument("-o", "--output", required=True, metavar="FILE|DIR",
                        help="the .ssp file (one scenario) or a folder (--all)")
    _fmu_dir_arg(parser)


def _ssp(args) -> int:
    from harness.fmus import ensure_fmus, resolve_fmu_dir
    from harness.ssp import write_all_ssp, write_ssp

    if args.all == bool(args.scenarios) or len(args.scenarios) > 1:
        raise UsageError("mbss ssp: name one scenario (-o FILE.ssp) or give --all (-o DIR)")
    folder = ensure_fmus(resolve_fmu_dir(args.fmu_dir), log=lambda m: print(m, file=sys.stderr))
    if args.all:
        written = list(write_all_ssp(args.output, fmu_dir=folder).values())
    else:
        if not args.output.endswith(".ssp"):
            raise UsageError(f"mbss ssp: -o {args.output}: expected a file name ending in .ssp")
        written = [write_ssp(args.scenarios[0], args.output, fmu_dir=folder)]
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


COMMANDS: dict[str, tuple[str, object, object]] = {
    "check": ("run scenarios and check them against the references", _check_args, _check),
    "paper": ("the paper's printed numbers beside their recomputation", _paper_args, _paper),
    "report": ("write the HTML reproduction report", _report_args, _report),
    "ssp": ("write SSP 1.0 packages of scenarios (for libcosim, Ecos, OMSimulator)", _ssp_args,
            _ssp),
    "sweep": ("run a parameter sweep or a shipped study on Dask", sweep_cli.add_arguments,
              sweep_cli.handle),
}
