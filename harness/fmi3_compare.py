"""The FMI 2.0 and FMI 3.0 editions of the FMUs side by side: every scenario run under both.

:func:`compare_results` measures two traces of one scenario against each other: for each signal
the largest difference relative to that signal's range in the FMI 2 trace (max - min; for a
constant signal its largest magnitude, or 1 when it is 0 everywhere), a Boolean signal
(``contact``) by the rows where the two differ. :func:`compare` runs one scenario under both
versions and measures it; :func:`markdown` is the table of them in docs/fmi3.md.

Run it as ``python -m harness.fmi3_compare [--fmu-dir DIR] [--workers N] [NAME ...]`` (default:
every shipped scenario; the FMI 3.0 editions in ``DIR/fmi3/``). It prints the table, and exits
with 1 when a scenario differs by more than :data:`TOLERANCE` of a range (or in its status, its
number of rows or a Boolean).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import MbssError
from .result import SimulationResult

__all__ = ["TOLERANCE", "VersionDifference", "compare", "compare_results", "main", "markdown"]

#: The largest difference of a signal between the FMI 2 and the FMI 3 trace, relative to its
#: range, that counts as "the same trace".
TOLERANCE = 1e-12


@dataclass(frozen=True)
class VersionDifference:
    """How the FMI 3 trace of a scenario differs from its FMI 2 trace.

    Attributes
    ----------
    scenario : str
        The scenario's name.
    signal : str
        The signal of the largest relative difference (``time`` if none differs).
    max_abs : float
        Its largest difference, in its unit.
    max_rel : float
        That difference relative to its range (``inf`` when a Boolean differs).
    rows : tuple of int
        ``(rows of the FMI 2 trace, rows of the FMI 3 trace)``.
    statuses : tuple of str
        ``(FMI 2 status, FMI 3 status)``.
    identical : bool
        Every value of every signal is the same, bit for bit.
    """

    scenario: str
    signal: str
    max_abs: float
    max_rel: float
    rows: tuple[int, int]
    statuses: tuple[str, str]
    identical: bool

    @property
    def same(self) -> bool:
        """The same status and rows, no Boolean differs, every signal within TOLERANCE."""
        return (self.rows[0] == self.rows[1] and self.statuses[0] == self.statuses[1]
                and self.max_rel <= TOLERANCE)


def _scale(values: np.ndarray) -> float:
    """The range of a signal [its unit]; a constant one's magnitude, or 1 if it is zero."""
    if not len(values):
        return 1.0
    span = float(np.max(values) - np.min(values))
    return span if span > 0 else float(np.max(np.abs(values))) or 1.0


def compare_results(fmi2: SimulationResult, fmi3: SimulationResult) -> VersionDifference:
    """Measure the FMI 3 trace ``fmi3`` against the FMI 2 trace ``fmi2`` of one scenario.

    The traces are compared over the rows both have, on the signals of the FMI 2 trace
    (``time`` included: the grid must be the same).
    """
    n = min(len(fmi2.array), len(fmi3.array))
    worst = (fmi2.names[0], 0.0, 0.0)
    identical = len(fmi2.array) == len(fmi3.array)
    for name in fmi2.array.dtype.names:
        a, b = fmi2[name][:n], fmi3[name][:n]
        identical = identical and a.tobytes() == b.tobytes()
        if a.dtype == np.bool_:
            differ = int(np.count_nonzero(a != b))
            diff = (float(differ), math.inf if differ else 0.0)
        else:
            max_abs = float(np.max(np.abs(a - b))) if n else 0.0
            diff = (max_abs, max_abs / _scale(fmi2[name]))
        if diff[1] > worst[2]:
            worst = (name, *diff)
    return VersionDifference(
        scenario=fmi2.scenario, signal=worst[0], max_abs=worst[1], max_rel=worst[2],
        rows=(len(fmi2.array), len(fmi3.array)), statuses=(fmi2.status, fmi3.status),
        identical=identical,
    )


def compare(name: str, *, fmu_dir: str | Path | None = None) -> VersionDifference:
    """Run the scenario ``name`` (a shipped name or a file) under FMI 2 and under FMI 3.

    Raises
    ------
    ConfigurationError
        (subclasses of) as :func:`harness.session.simulate` raises them, e.g. an FMI 3.0 edition
        that is not built (:class:`~harness.errors.FMUNotFoundError`).
    """
    from .scenario import load_scenario
    from .session import simulate

    scenario = load_scenario(name)
    fmi2, fmi3 = (simulate(scenario.with_overrides(fmi_version=v), fmu_dir=fmu_dir)
                  for v in (2, 3))
    return compare_results(fmi2, fmi3)


def markdown(diffs: Sequence[VersionDifference]) -> str:
    """The Markdown table: scenario, status, rows, worst signal, its differences, verdict."""
    lines = ["| scenario | status | rows | worst signal | max abs diff | max diff / range "
             "| FMI 3 = FMI 2 |",
             "|---|---|---|---|---|---|---|"]
    for d in diffs:
        status = d.statuses[0] if d.statuses[0] == d.statuses[1] else " / ".join(d.statuses)
        rows = str(d.rows[0]) if d.rows[0] == d.rows[1] else f"{d.rows[0]} / {d.rows[1]}"
        verdict = "bit for bit" if d.identical else ("yes" if d.same else "NO")
        signal = d.signal if d.max_rel > 0 else "-"  # none differs
        lines.append(f"| {d.scenario} | {status} | {rows} | {signal} | {d.max_abs:.3g} "
                     f"| {d.max_rel:.3g} | {verdict} |")
    return "\n".join(lines)


def _compare_one(job: tuple[str, str | None]) -> VersionDifference:
    name, fmu_dir = job
    return compare(name, fmu_dir=fmu_dir)


def main(argv: list[str] | None = None) -> int:
    """``python -m harness.fmi3_compare``: print the table; 1 if a scenario is not the same."""
    from .parallel import run_parallel
    from .scenario import scenario_names

    parser = argparse.ArgumentParser(prog="python -m harness.fmi3_compare",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", metavar="NAME|FILE",
                        help="scenarios to compare (default: every shipped one)")
    parser.add_argument("--fmu-dir", metavar="DIR",
                        help="FMU folder, FMI 3.0 editions in DIR/fmi3/ (default: mbss's)")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="worker processes (default: 1)")
    args = parser.parse_args(argv)
    names = args.scenarios or scenario_names()
    try:
        diffs = run_parallel(_compare_one, [(n, args.fmu_dir) for n in names],
                             workers=args.workers)
    except MbssError as exc:  # e.g. the FMI 3.0 editions not built: one line, exit 2
        print(f"{parser.prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(markdown(diffs))
    worst = max(diffs, key=lambda d: d.max_rel)
    if all(d.identical for d in diffs):
        print(f"\nall {len(diffs)} traces are the same under FMI 3 as under FMI 2, bit for bit")
    else:
        print(f"\nworst: {worst.scenario}, {worst.signal}: {worst.max_rel:.3g} of its range "
              f"(tolerance {TOLERANCE:g})")
    return 0 if all(d.same for d in diffs) else 1


if __name__ == "__main__":
    sys.exit(main())
