"""Benchmark (not a test): the master's lean stepping loop against a naive fmpy loop.

    python -m harness.bench [--scenario NAME] [--steps N] [--repeat R] [--fmu-dir DIR]
    python -m harness.bench --session [--scenario NAME] [--stop T] [--repeat R]

Both loops run the same two FMUs, set up the same way, with the same Gauss-Seidel exchange,
and must produce the same trace (checked). The lean loop is :func:`harness.loop.run_loop`:
one ``fmi2GetReal``/``fmi2SetReal`` per FMU and step on preallocated ctypes buffers. The naive
loop uses fmpy's convenience methods per variable (``slave.getReal([vr])[0]``,
``slave.setReal([vr], [value])``, ``getBoolean``), which build ctypes arrays and Python lists
on every call, and appends rows to a list. A third loop that only calls ``doStep`` on both FMUs
gives the floor: what the FMUs themselves cost (exact for the linear plant, whose step costs
the same on any trajectory; only indicative for the nonlinear one, whose adaptive RK follows
the open-loop trajectory there). Each FMI call into a pythonfmu FMU costs a few microseconds
inside the FMU (C++ into Python), so the lean loop's five calls per step dominate what is left
above the floor. Times are the best of ``--repeat`` runs, in microseconds per communication step.
All loops run in one :class:`harness.session.Session` (reset between them).

``--session`` measures instead what one point of a sweep costs: a fresh
:func:`harness.master.simulate` against :meth:`harness.session.Session.run` in an open session
and against the stepping loop alone, in CPU milliseconds per run up to ``--stop``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from harness.fmus import resolve_fmu_dir
from harness.loop import run_loop
from harness.master import simulate
from harness.scenario import load_scenario
from harness.session import Session

__all__ = ["measure", "measure_session", "main"]


def _lean(lp) -> np.ndarray:
    n_rows, status, message = run_loop(lp, jacobi=False)
    if status != "ok":
        raise RuntimeError(f"lean loop ended {status}: {message}")
    return lp.data[:n_rows]


def _naive(lp) -> np.ndarray:
    """Gauss-Seidel with fmpy's per-variable convenience calls (what a first host looks like)."""
    plant, ctrl = lp.plant.inst, lp.controller.inst
    ps, cs = plant.slave, ctrl.slave
    vr = {(r, n): i.vars[n].valueReference for r, i in (("p", plant), ("c", ctrl)) for n in i.vars}
    p_real, c_real = plant.real_outputs, ctrl.real_outputs
    p_bool = plant.bool_outputs
    # (input name, index of the source output); the benchmark scenarios use the default
    # wiring: controller inputs from plant outputs, plant inputs from controller outputs.
    # A plan's source index i counts the plant's Real outputs first, then the controller's.
    n_p = len(p_real)
    if any(i >= n_p for _, i in lp.controller.plan) or any(i < n_p for _, i in lp.plant.plan):
        raise ValueError("the naive loop supports the default plant <-> controller wiring only")
    c_conn = [(ctrl.real_inputs[j], i) for j, i in lp.controller.plan]
    p_conn = [(plant.real_inputs[j], i - n_p) for j, i in lp.plant.plan]
    rows = []
    for k in range(lp.n + 1):
        t = lp.t0 + k * lp.h
        x = [ps.getReal([vr["p", n]])[0] for n in p_real]
        for n in p_bool:
            ps.getBoolean([vr["p", n]])
        for name, i in c_conn:
            cs.setReal([vr["c", name]], [x[i]])
        u = [cs.getReal([vr["c", n]])[0] for n in c_real]
        for name, i in p_conn:
            ps.setReal([vr["p", name]], [u[i]])
        rows.append(x + u)
        if k == lp.n:
            break
        ps.doStep(t, lp.h)
        cs.doStep(t, lp.h)
    return np.array(rows)


def _steps_only(lp) -> None:
    ps, cs = lp.plant.inst.slave, lp.controller.inst.slave
    for k in range(lp.n):
        t = lp.t0 + k * lp.h
        ps.doStep(t, lp.h)
        cs.doStep(t, lp.h)


def measure(
    scenario_name: str = "linear_state_feedback",
    *,
    steps: int = 20_000,
    repeat: int = 3,
    fmu_dir=None,
) -> dict[str, float]:
    """Best-of-``repeat`` microseconds per communication step of each loop.

    Returns
    -------
    dict
        ``lean_us``, ``naive_us``, ``steps_only_us`` (the FMUs' own cost), ``ratio``
        (naive / lean), ``overhead_ratio`` (naive - floor) / (lean - floor), ``steps``.
    """
    base = load_scenario(scenario_name)
    scenario = base.with_overrides(stop_time=base.start_time + steps * base.step)
    traces = {}

    def timed(name, loop):
        def job() -> float:
            lp = session.prepare()  # reset, initialised, after the initial exchange
            t0 = time.perf_counter()
            traces[name] = loop(lp)
            return time.perf_counter() - t0

        return job

    loops = {"lean": _lean, "naive": _naive, "steps_only": _steps_only}
    with Session(scenario, fmu_dir=resolve_fmu_dir(fmu_dir)) as session:
        best = _best_times(repeat, {name: timed(name, loop) for name, loop in loops.items()})
    if not np.array_equal(traces["lean"], traces["naive"]):
        raise RuntimeError("the lean and the naive loop produced different traces")
    us = {k: v / steps * 1e6 for k, v in best.items()}
    floor = us["steps_only"]
    return {
        "lean_us": us["lean"],
        "naive_us": us["naive"],
        "steps_only_us": floor,
        "ratio": us["naive"] / us["lean"],
        "overhead_ratio": (us["naive"] - floor) / max(us["lean"] - floor, 1e-9),
        "steps": steps,
    }


def _best_times(repeat: int, jobs) -> dict[str, float]:
    """Best of ``repeat`` of each ``job()`` (which returns the seconds it timed), by name.

    The jobs take turns, so drifting machine load hits all of them alike.
    """
    best = dict.fromkeys(jobs, np.inf)
    for _ in range(repeat):
        for name, job in jobs.items():
            best[name] = min(best[name], job())
    return best


def _cpu_seconds(fn, *args, **kwargs) -> float:
    """CPU seconds of this process spent in ``fn(*args, **kwargs)`` (other load hardly counts)."""
    t0 = time.process_time()
    fn(*args, **kwargs)
    return time.process_time() - t0


def measure_session(
    scenario_name: str = "nonlinear_state_feedback_keep_gap",
    *,
    stop_time: float = 5.0,
    fmu_dir=None,
    repeat: int = 3,
) -> dict[str, float]:
    """What one point of a sweep costs: CPU milliseconds per run up to ``stop_time``, best of
    ``repeat``, in one open session against a fresh :func:`harness.master.simulate`.

    Returns a dict of ``simulate_ms`` (a fresh :func:`harness.master.simulate`: read, load,
    instantiate, run, free), ``run_ms`` (:meth:`harness.session.Session.run`: reset,
    initialise, run, result), ``loop_ms`` (the stepping loop alone), ``overhead_ms``
    (``run_ms - loop_ms``: what a point of a sweep costs above its steps) and ``steps``.
    """
    scenario = load_scenario(scenario_name).with_overrides(stop_time=stop_time)
    folder = resolve_fmu_dir(fmu_dir)
    jacobi = scenario.algorithm == "jacobi"
    with Session(scenario, fmu_dir=folder) as session:
        session.run()  # the first run of a session: no reset before it
        best = _best_times(repeat, {
            "run": lambda: _cpu_seconds(session.run),
            "loop": lambda: _cpu_seconds(run_loop, session.prepare(), jacobi=jacobi),
            "simulate": lambda: _cpu_seconds(simulate, scenario, fmu_dir=folder),
        })  # fmt: skip
    ms = {f"{k}_ms": v * 1e3 for k, v in best.items()}
    return {**ms, "overhead_ms": ms["run_ms"] - ms["loop_ms"], "steps": scenario.n_steps}


def _print_session(args) -> None:
    name = args.scenario or "nonlinear_state_feedback_keep_gap"
    r = measure_session(name, stop_time=args.stop, repeat=args.repeat, fmu_dir=args.fmu_dir)
    print(f"scenario {name}, stop {args.stop:g} s ({r['steps']} communication steps), "
          f"best of {args.repeat}")  # fmt: skip
    print(f"  fresh simulate() (load, instantiate, run, free): {r['simulate_ms']:8.2f} ms/point")
    print(f"  Session.run() (reset, initialise, run):          {r['run_ms']:8.2f} ms/point")
    print(f"  the stepping loop alone:                         {r['loop_ms']:8.2f} ms/point")
    print(f"  overhead of Session.run() over the loop:         {r['overhead_ms']:8.2f} ms/point")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m harness.bench", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--scenario", default=None,
                        help="default linear_state_feedback (nonlinear_state_feedback_keep_gap "
                             "with --session)")  # fmt: skip
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--fmu-dir", default=None)
    parser.add_argument("--session", action="store_true",
                        help="measure the cost of a point: fresh simulate() vs Session.run()")
    parser.add_argument("--stop", type=float, default=5.0, help="stop time with --session [s]")
    args = parser.parse_args(argv)
    if args.session:
        _print_session(args)
        return 0
    args.scenario = args.scenario or "linear_state_feedback"
    r = measure(args.scenario, steps=args.steps, repeat=args.repeat, fmu_dir=args.fmu_dir)
    print(f"scenario {args.scenario}, {r['steps']} communication steps, best of {args.repeat}")
    print(f"  lean loop  (master):         {r['lean_us']:8.2f} us/step")
    print(f"  naive loop (fmpy per var):   {r['naive_us']:8.2f} us/step")
    print(f"  doStep only (the FMUs' cost): {r['steps_only_us']:7.2f} us/step")
    print(f"  naive / lean: {r['ratio']:.2f}x; exchange overhead naive / lean: "
          f"{r['overhead_ratio']:.1f}x")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
