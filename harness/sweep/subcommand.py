"""``mbss sweep NAME|SPEC.toml [-o DIR] [--workers N] [--scheduler ADDRESS] [--resume]
[--set ROLE.NAME=VALUE ...]``.

Also ``mbss sweep --list`` (the shipped specs) and ``mbss sweep --studies [-o ROOT]`` (the
studies' figures, headline numbers and the paper's claims judged, from ``ROOT/<spec>/``).
Parses and formats only: the work is :func:`harness.sweep.engine.run_sweep` and
:mod:`harness.sweep.studies`. Exit code 0 when every point has a row (failed points are rows
too), 2 for a bad spec, option or folder.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import UsageError
from ..interrupt import interrupted, stop_on_signals, stopped

__all__ = ["add_arguments", "handle", "list_lines", "studies_lines"]

EXIT_OK = 0


def list_lines() -> list[str]:
    """One line per shipped spec: name, number of points, first line of its description."""
    from .spec import load_spec, spec_names

    specs = [load_spec(name) for name in spec_names()]
    width = max((len(s.name) for s in specs), default=0)
    return [f"{s.name:<{width}}  {s.n_points:>6} points  {s.title}" for s in specs]


def studies_lines(root: str, *, fmu_dir=None) -> list[str]:
    """The studies' sections (figures written under ROOT/figures) and the verdicts, as text
    (``fmu_dir``: the FMUs of a study that runs a scenario of its own)."""
    from .studies import claim_verdicts, study_sections

    lines = []
    for section in study_sections(root, fmu_dir=fmu_dir):
        lines += [f"## {section.title}", f"   ({section.source})"]
        lines += ["   " + " | ".join(row) for row in section.table]
        lines += [f"   {what}: {value}" for what, value in section.numbers]
        lines += [f"   figure: {path}" for path in section.figures]
    lines.append("## The paper's claims")
    for v in claim_verdicts(root):
        lines += [f"   [{v.verdict}] \"{v.claim}\" ({v.where})", f"      {v.evidence}"]
    return lines


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number >= 0")
    return value


def _positive(text: str) -> int:
    value = _count(text)
    if value == 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number > 0")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number of seconds") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a finite number of seconds > 0")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``mbss sweep``."""
    parser.add_argument("spec", nargs="?", metavar="NAME|SPEC.toml",
                        help="a shipped sweep (see --list) or a spec file")
    parser.add_argument("-o", "--output-dir", metavar="DIR",
                        help="results folder (default: out/sweep/NAME)")
    parser.add_argument("--workers", type=_count, metavar="N",
                        help="local Dask worker processes (default: one per core; "
                             "0: run in this process, without Dask)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on an existing Dask cluster, e.g. tcp://HOST:8786")
    parser.add_argument("--scheduler-timeout", type=_seconds, metavar="S",
                        help="seconds the --scheduler has to answer as a Dask scheduler "
                             "(default 20)")
    parser.add_argument("--dashboard", action="store_true",
                        help="serve the local cluster's Dask dashboard on 127.0.0.1 and print "
                             "its link (default: no dashboard)")
    parser.add_argument("--max-points", type=_positive, metavar="N",
                        help="refuse a sweep of more than N points before it starts "
                             "(default 1,000,000 or $MBSS_MAX_POINTS)")
    parser.add_argument("--resume", action="store_true",
                        help="keep the rows already in DIR, run only the missing points")
    parser.epilog = ("--set changes the base scenario of every point (a point's own values "
                     "win); --design is made once, on the base plant with --set, and every "
                     "point then runs that design.")
    parser.add_argument("--list", action="store_true", help="list the shipped sweeps")
    parser.add_argument("--studies", action="store_true",
                        help="figures, headline numbers and verdicts of the shipped studies "
                             "from the results under -o ROOT (default: out/sweep)")


def handle(args: argparse.Namespace) -> int:
    """Run the sweep the arguments name (or list the shipped ones)."""
    if args.list:
        for line in list_lines():
            print(line)
        return EXIT_OK
    if args.studies:
        for line in studies_lines(args.output_dir or "out/sweep", fmu_dir=args.fmu_dir):
            print(line)
        return EXIT_OK
    if not args.spec:
        raise UsageError("mbss sweep: name a sweep or a SPEC.toml (or give --list)")
    if args.scheduler and args.workers is not None:
        raise UsageError("mbss sweep: --workers is for a local cluster; not with --scheduler")
    if args.scheduler and args.dashboard:
        raise UsageError("mbss sweep: --dashboard is for a local cluster; a --scheduler "
                         "cluster serves its own")
    from ..cli_args import prepare
    from ..fmus import ensure_fmus
    from .engine import SweepOptions, run_sweep
    from .spec import load_spec

    spec = load_spec(args.spec, max_points=args.max_points)
    prep = prepare(args, spec.scenario)  # the base scenario: --set typed, --design made
    base = prep.scenario  # and every FMU of its FMI version and edition: points may vary it
    ensure_fmus(prep.fmu_dir, fmi_version=base.fmi_version, edition=base.edition,
                log=lambda m: print(m, file=sys.stderr))
    out = args.output_dir or f"out/sweep/{spec.name}"
    options = SweepOptions(workers=args.workers, scheduler=args.scheduler,
                           resume=args.resume, fmu_dir=prep.fmu_dir, overrides=prep.overrides,
                           dashboard=args.dashboard, scheduler_timeout=args.scheduler_timeout,
                           max_points=args.max_points, edition=args.edition,
                           fmi_version=args.fmi_version, engine=args.engine)
    with stop_on_signals():  # SIGINT/SIGTERM: the rows so far kept, for --resume
        outcome = run_sweep(spec, out, options=options)
    if args.resume:
        dropped = (f"; {len(outcome.dropped)} row(s) of it dropped and run again:"
                   if outcome.dropped else "")
        print(f"resumed: {outcome.reused} of {outcome.n_points} points reused from {out}"
              f"{dropped}")
        for why in outcome.dropped:
            print(f"  {why}")
    print(outcome.summary_line())
    if signum := interrupted():
        return stopped("sweep", signum, outcome.kept(f"mbss sweep {args.spec} -o {out} --resume"))
    return EXIT_OK
