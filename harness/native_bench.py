"""What the native (C) FMUs cost beside the pythonfmu editions, in the harness's own loop.

``python -m harness.native_bench [--steps N] [--repeat R] [--fmu-dir DIR] [NAME ...]`` opens each
scenario (default: linear_state_feedback, nonlinear_state_feedback_keep_gap) twice, with the
pythonfmu and with the native FMI 2.0 editions, and times the harness's contenders of ``mbss
bench`` (:func:`harness.bench.contenders.harness_contenders`: the harness's Gauss-Seidel and
Jacobi loops, the naive fmpy loop, the doStep floor and the empty get/set floor) on both, in
turns (every contender of both editions once per repeat, so the machine's load falls on all
alike); it prints the median wall time per step (per call for the get/set floor) of each and
the ratio python / native, measured side by side. Traces are checked against the stored
references as ``mbss bench`` does (the worst difference is printed).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

__all__ = ["main", "measure"]

SCENARIOS = ("linear_state_feedback", "nonlinear_state_feedback_keep_gap")


def _case(name: str, steps: int, fmu_dir: Path, edition: str):
    """:func:`harness.bench.cases.open_case` for the FMUs of ``edition``."""
    from .bench import cases
    from .fmus import fmu_path
    from .scenario import load_scenario
    from .session import Session

    base = load_scenario(name).with_overrides(edition=edition)
    scenario = base.with_overrides(stop_time=base.start_time + steps * base.step)
    paths = {role: fmu_path(getattr(scenario, role).fmu, fmu_dir=fmu_dir, edition=edition)
             for role in ("plant", "controller")}
    references = {"gauss-seidel": cases._stored(scenario, "ref", "stored reference"),
                  "continuous": cases._stored(scenario, "ct", "stored continuous reference"),
                  "jacobi": cases._jacobi(name, steps)}
    case = cases.Case(name, scenario, Path(fmu_dir), paths,
                      Session(scenario, fmu_paths=cases._by_model(scenario, paths)), references)
    case.stack.callback(case.session.close)
    return case


def measure(name: str, *, steps: int, repeat: int, fmu_dir: Path) -> list[dict]:
    """``[{contender, unit, python_us, native_us, ratio, worst_python, worst_native}]``."""
    from .bench.cases import worst_difference
    from .bench.contenders import harness_contenders
    from .bench.measure import _timed

    todo = [c for c in harness_contenders()]
    opened = {e: _case(name, steps, fmu_dir, e) for e in ("python", "native")}
    times = {(c.name, e): [] for c in todo for e in opened}
    worst = {}
    try:
        for _ in range(repeat):
            for c in todo:
                for edition, case in opened.items():
                    wall, _cpu, trace = _timed(c, case)
                    times[c.name, edition].append(wall * 1e6)
                    if trace is not None and c.reference and (c.name, edition) not in worst:
                        worst[c.name, edition] = worst_difference(
                            trace, case.references[c.reference])[0]
    finally:
        for case in opened.values():
            case.stack.close()
    rows = []
    for c in todo:
        py, nat = (statistics.median(times[c.name, e]) for e in ("python", "native"))
        rows.append({"contender": c.name, "unit": c.unit, "python_us": py, "native_us": nat,
                     "ratio": py / nat, "worst_python": worst.get((c.name, "python")),
                     "worst_native": worst.get((c.name, "native"))})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m harness.native_bench",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", metavar="NAME", default=list(SCENARIOS))
    parser.add_argument("--steps", type=int, default=20_000, metavar="N")
    parser.add_argument("--repeat", type=int, default=5, metavar="R")
    parser.add_argument("--fmu-dir", metavar="DIR", help="FMU folder (default: mbss's)")
    args = parser.parse_args(argv)
    from .fmus import resolve_fmu_dir

    folder = resolve_fmu_dir(args.fmu_dir)
    for name in args.scenarios:
        print(f"{name}, {args.steps} steps, median of {args.repeat} (wall us per unit):")
        print(f"  {'contender':42} {'unit':5} {'python':>9} {'native':>9} {'python/native':>13}"
              f"  worst |trace - ref| / range (python, native)")
        for r in measure(name, steps=args.steps, repeat=args.repeat, fmu_dir=folder):
            worst = ("" if r["worst_python"] is None else
                     f"  {r['worst_python']:.2g}, {r['worst_native']:.2g}")
            print(f"  {r['contender']:42} {r['unit']:5} {r['python_us']:9.3f} "
                  f"{r['native_us']:9.3f} {r['ratio']:13.1f}{worst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
