"""``mbss bench``: the harness beside other ways to run the same closed loop (not a test).

    mbss bench [--json] [--steps N] [--repeat R] [--fmu-dir DIR]
    python -m harness.bench ...        (the same)

On ``nonlinear_state_feedback`` and ``linear_state_feedback`` (the same FMUs, h = 1 ms, N
communication steps) every contender runs R times, the contenders taking turns, and the report
gives per contender the median wall and CPU time per communication step, the ratio to the mbss
harness (Gauss-Seidel) and the worst difference of its trace from a reference, relative to each
signal's range:

* the mbss harness, Gauss-Seidel (against the stored reference) and Jacobi (against the Jacobi
  loop computed by the independent reference generator), its Python loop; the compiled loop
  (:mod:`harness.cloop`), Gauss-Seidel, on the same pythonfmu FMUs;
* libcosim and Ecos on the same FMU files (Jacobi engines: the Jacobi reference);
* a naive fmpy loop (per-variable ``getReal``/``setReal``; the stored reference);
* python-control's ``input_output_response`` and scipy's ``solve_ivp`` of the continuous loop
  (no FMUs; the stored continuous reference);
* the floors: both FMUs' ``fmi2DoStep`` alone, and one empty ``fmi2GetReal``/``fmi2SetReal``
  (per call): what the FMUs cost before the harness does anything;
* on the native edition of the same FMUs (``<FMU folder>/native/``, when built; else each row
  says it is skipped and why): the compiled loop, the Python loop, libcosim and Ecos, so that
  every ratio comes from one run; the report states the compiled loop's speed-ups in words.

Then what one point of a sweep costs in an open session (instances reused,
:func:`measure_session`) and the start-up of ``mbss run`` as a new process
(:func:`measure_startup`). Packages that are not installed are skipped with a line saying so.
Modules: :mod:`.cases` (scenarios, references), :mod:`.contenders` (the harness-side ones),
:mod:`.external` (engines, FMU-free loops), :mod:`.run` (timing, medians).
"""

from __future__ import annotations

import json

import numpy as np

from .measure import BenchReport, Row, measure_session, measure_startup, run_bench

__all__ = ["BenchReport", "Row", "format_report", "main", "measure", "measure_session",
           "measure_startup", "run_bench"]


def _row(r: Row, width: int) -> str:
    if r.skipped:
        return f"  {r.contender:<{width}}  {r.skipped}"
    unit = "" if r.unit == "step" else f" per {r.unit}"
    ratio = f"{r.ratio:7.2f}" if r.ratio is not None else " " * 7
    worst = (f"{r.worst:9.1e} ({r.worst_signal})" if r.compared_with else " " * 13)
    return (f"  {r.contender:<{width}}  {r.wall_us:8.2f} {r.cpu_us:8.2f} {ratio}  "
            f"{worst:<14} {r.compared_with}{unit}")


#: (faster, slower) contenders whose ratio the report states in words, when both ran.
SPEEDUPS = (("mbss compiled loop, gauss-seidel", "mbss gauss-seidel"),
            ("mbss compiled loop, gauss-seidel on native FMUs",
             "mbss python loop, gauss-seidel on native FMUs"),
            ("mbss compiled loop, gauss-seidel on native FMUs",
             "libcosim (libcosimpy) on native FMUs"),
            ("mbss compiled loop, gauss-seidel on native FMUs",
             "Ecos (ecospy), trace by get_real on native FMUs"))


def _speedups(rows: list[Row]) -> list[str]:
    """``"  <a>: 12.3x faster than <b>"`` for the pairs of :data:`SPEEDUPS` measured here."""
    wall = {r.contender: r.wall_us for r in rows if r.wall_us}
    return [f"  {a}: {wall[b] / wall[a]:.1f}x faster than {b} (wall time, measured in turns)"
            for a, b in SPEEDUPS if a in wall and b in wall]


def format_report(report: BenchReport) -> str:
    """The report as text: one table per scenario, then the sweep point and the start-up."""
    width = max(len(r.contender) for rows in report.cases.values() for r in rows)
    lines = [f"mbss bench: {report.steps} communication steps (h = 1 ms), median of "
             f"{report.repeat}, the contenders taking turns",
             f"machine: {report.machine}; {report.date}"]
    for name, rows in report.cases.items():
        lines += ["", f"{name:<{width + 2}}  us/step   CPU us  / mbss  worst |diff|/range  "
                  "compared with", *(_row(r, width) for r in rows), *_speedups(rows)]
    sp, st = report.sweep_point, report.startup
    lines += ["", f"sweep point ({sp['scenario']}, {sp['steps']} steps, CPU ms per point): "
              f"Session.run {sp['run_ms']:.1f} (of which the loop {sp['loop_ms']:.1f}), "
              f"a fresh simulate() {sp['simulate_ms']:.1f}",
              f"start-up ({st['command']}, a new process): {st['wall_s']:.2f} s wall, "
              f"{st['cpu_s']:.2f} s CPU"]
    return "\n".join(lines)


def main(*, steps: int, repeat: int, fmu_dir, as_json: bool, log=None) -> str:
    """Run the bench and return its report (text, or JSON with ``as_json``); ``steps`` over the
    trace limit (:func:`harness.limits.check_rows`) is refused before anything runs."""
    from ..limits import check_rows

    check_rows("mbss bench", stop_time=float(steps), start_time=0.0, step=1.0,
               n_rows=steps + 1, n_columns=8,  # every contender's trace: time + 8 columns
               why=f"--steps {steps:,} + 1")
    report = run_bench(steps=steps, repeat=repeat, fmu_dir=fmu_dir, log=log)
    return json.dumps(report.as_dict(), indent=2) if as_json else format_report(report)


def measure(scenario_name: str = "linear_state_feedback", *, steps: int = 20_000,
            repeat: int = 3, fmu_dir=None) -> dict[str, float]:
    """The harness's loop, the naive loop and the doStep floor on one scenario (best of R).

    Returns ``lean_us``, ``naive_us``, ``steps_only_us`` (microseconds per communication step),
    ``ratio`` (naive / lean), ``overhead_ratio`` ((naive - floor) / (lean - floor)) and
    ``steps``. Raises RuntimeError if the lean and the naive loop give different traces.
    """
    from ..fmus import resolve_fmu_dir
    from ..loop import run_loop
    from ..scenario import load_scenario
    from ..session import Session
    from .contenders import naive_loop

    base = load_scenario(scenario_name)
    scenario = base.with_overrides(stop_time=base.start_time + steps * base.step)
    best, traces = {}, {}
    loops = {"lean": lambda lp: (run_loop(lp, jacobi=False), lp.data)[1],
             "naive": naive_loop, "steps_only": _steps_only}
    with Session(scenario, fmu_dir=resolve_fmu_dir(fmu_dir)) as session:
        for _ in range(repeat):
            for name, loop in loops.items():
                lp = session.prepare()
                seconds, traces[name] = _timed(loop, lp)
                best[name] = min(best.get(name, np.inf), seconds / steps * 1e6)
    if not np.array_equal(traces["lean"], traces["naive"]):
        raise RuntimeError("the lean and the naive loop produced different traces")
    floor = best["steps_only"]
    return {"lean_us": best["lean"], "naive_us": best["naive"], "steps_only_us": floor,
            "ratio": best["naive"] / best["lean"],
            "overhead_ratio": (best["naive"] - floor) / max(best["lean"] - floor, 1e-9),
            "steps": steps}


def _timed(loop, lp):
    import time

    t0 = time.perf_counter()
    out = loop(lp)
    return time.perf_counter() - t0, out


def _steps_only(lp) -> None:
    ps, cs = lp.plant.inst.slave, lp.controller.inst.slave
    for k in range(lp.n):
        ps.doStep(lp.t0 + k * lp.h, lp.h)
        cs.doStep(lp.t0 + k * lp.h, lp.h)
