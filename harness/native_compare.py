"""The native (C) and the pythonfmu editions side by side: every scenario run four times.

Each scenario is run with the pythonfmu editions and the native editions, each under FMI 2.0 and
FMI 3.0 (:data:`RUNS`), and three pairs are measured (:data:`PAIRS`): native against python
under FMI 2, native against python under FMI 3, and the native FMI 3 against the native FMI 2
trace. For every signal the largest difference is taken relative to that signal's range in the
first trace of the pair (as :mod:`harness.fmi3_compare` does; a Boolean by the rows where the
two differ). The two implementations order their arithmetic differently, so the editions are
not expected to agree bit for bit, but within the scenario's own check tolerance (its
``[check]`` rtol, by default 1e-7 of a range for the nonlinear plant, 1e-9 otherwise); the two
FMI versions of the native edition run the same C code and are expected to agree bit for bit.

Run it as ``python -m harness.native_compare [--fmu-dir DIR] [--workers N] [NAME ...]``
(default: every shipped scenario). It prints the table (scenario, signal, the three relative
differences) and exits with 1 when a pair differs beyond its tolerance, in its status or in its
number of rows.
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
from .fmi3_compare import _scale
from .result import SimulationResult

__all__ = ["PAIRS", "RUNS", "EditionDifference", "compare", "main", "markdown",
           "signal_differences"]

#: (edition, FMI version) of the four runs of a scenario.
RUNS = (("python", 2), ("python", 3), ("native", 2), ("native", 3))
#: The pairs measured: (label, first run, second run).
PAIRS = (("native vs python, FMI 2", ("python", 2), ("native", 2)),
         ("native vs python, FMI 3", ("python", 3), ("native", 3)),
         ("native FMI 3 vs FMI 2", ("native", 2), ("native", 3)))


def signal_differences(a: SimulationResult, b: SimulationResult) -> dict[str, tuple[float, float]]:
    """``{signal: (max abs difference, relative to its range in a)}`` over the rows both have
    (a Boolean: (rows that differ, inf if any))."""
    n = min(len(a.array), len(b.array))
    out = {}
    for name in a.array.dtype.names:
        x, y = a[name][:n], b[name][:n]
        if x.dtype == np.bool_:
            differ = int(np.count_nonzero(x != y))
            out[name] = (float(differ), math.inf if differ else 0.0)
        else:
            max_abs = float(np.max(np.abs(x - y))) if n else 0.0
            out[name] = (max_abs, max_abs / _scale(a[name]))
    return out


@dataclass(frozen=True)
class EditionDifference:
    """The four runs of one scenario, measured pair by pair.

    ``signals[name][k]`` is the relative difference of signal ``name`` in pair ``PAIRS[k]``;
    ``statuses`` and ``rows`` are those of the four runs (in :data:`RUNS` order); ``tolerance``
    the scenario's check rtol (the editions' allowance); ``identical[k]`` pair k is bit for bit.
    """

    scenario: str
    signals: dict[str, tuple[float, ...]]
    statuses: tuple[str, ...]
    rows: tuple[int, ...]
    tolerance: float
    identical: tuple[bool, ...]

    def worst(self, k: int) -> tuple[str, float]:
        """The signal of the largest difference in pair k and that difference."""
        name = max(self.signals, key=lambda s: self.signals[s][k])
        return name, self.signals[name][k]

    @property
    def same(self) -> bool:
        """One status and one row count; the editions within the tolerance, the native FMI
        versions bit for bit."""
        return (len(set(self.statuses)) == 1 and len(set(self.rows)) == 1
                and all(self.worst(k)[1] <= self.tolerance for k in (0, 1))
                and self.identical[2])


def compare(name: str, *, fmu_dir: str | Path | None = None) -> EditionDifference:
    """Run the scenario ``name`` four times (:data:`RUNS`) and measure the :data:`PAIRS`."""
    from .scenario import load_scenario
    from .session import simulate

    scenario = load_scenario(name)
    runs = {run: simulate(scenario.with_overrides(edition=run[0], fmi_version=run[1]),
                          fmu_dir=fmu_dir) for run in RUNS}
    diffs = [signal_differences(runs[a], runs[b]) for _, a, b in PAIRS]
    identical = tuple(len(runs[a].array) == len(runs[b].array)
                      and runs[a].array.tobytes() == runs[b].array.tobytes()
                      for _, a, b in PAIRS)
    names = [s for s in runs[RUNS[0]].array.dtype.names if s != "time"]
    return EditionDifference(
        scenario=scenario.name,
        signals={s: tuple(d[s][1] for d in diffs) for s in names},
        statuses=tuple(runs[r].status for r in RUNS), rows=tuple(len(runs[r].array) for r in RUNS),
        tolerance=scenario.check.rtol, identical=identical)


def markdown(diffs: Sequence[EditionDifference]) -> str:
    """The table: one row per scenario and signal, the relative difference of each pair."""
    head = " | ".join(label for label, _, _ in PAIRS)
    lines = [f"| scenario | status | rows | signal | {head} |",
             "|---|---|---|---|" + "---|" * len(PAIRS)]
    for d in diffs:
        status = d.statuses[0] if len(set(d.statuses)) == 1 else " / ".join(d.statuses)
        rows = str(d.rows[0]) if len(set(d.rows)) == 1 else " / ".join(map(str, d.rows))
        for k, (signal, values) in enumerate(d.signals.items()):
            cells = " | ".join(f"{v:.2g}" if v else "0" for v in values)
            first = f"{d.scenario} | {status} | {rows}" if k == 0 else " | | "
            lines.append(f"| {first} | {signal} | {cells} |")
    return "\n".join(lines)


def summary_lines(diffs: Sequence[EditionDifference]) -> list[str]:
    """The worst difference of each pair over every scenario, in words."""
    lines = []
    for k, (label, _, _) in enumerate(PAIRS):
        worst = max(diffs, key=lambda d: d.worst(k)[1])
        signal, value = worst.worst(k)
        same = sum(d.identical[k] for d in diffs)
        lines.append(f"{label}: worst {value:.3g} of a range ({worst.scenario}, {signal}); "
                     f"{same} of {len(diffs)} scenarios bit for bit")
    return lines


def _compare_one(job: tuple[str, str | None]) -> EditionDifference:
    name, fmu_dir = job
    return compare(name, fmu_dir=fmu_dir)


def main(argv: list[str] | None = None) -> int:
    """``python -m harness.native_compare``: print the table; 1 if a scenario differs."""
    from .parallel import run_parallel
    from .scenario import scenario_names

    parser = argparse.ArgumentParser(prog="python -m harness.native_compare",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", metavar="NAME|FILE",
                        help="scenarios to compare (default: every shipped one)")
    parser.add_argument("--fmu-dir", metavar="DIR",
                        help="FMU folder, native editions in DIR/native/ (default: mbss's)")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="worker processes (default: 1)")
    args = parser.parse_args(argv)
    names = args.scenarios or scenario_names()
    try:
        diffs = run_parallel(_compare_one, [(n, args.fmu_dir) for n in names],
                             workers=args.workers)
    except MbssError as exc:  # e.g. the native editions not built: one line, exit 2
        print(f"{parser.prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(markdown(diffs))
    print("\n" + "\n".join(summary_lines(diffs)))
    bad = [d.scenario for d in diffs if not d.same]
    if bad:
        print(f"beyond the tolerance (or another status, rows, or FMI 3 != FMI 2): "
              f"{', '.join(bad)}")
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
