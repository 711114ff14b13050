"""Benchmark (not a test): sweep throughput and the per-point overhead over a single run.

    python -m harness.sweep.throughput [--points N] [--stop T] [--workers 1 2] [--fmu-dir DIR]

Runs N points of a 5 s scenario at 1 ms (state feedback at the keep-gap point, y_start spread
over +-2 mm so every point is a full run) in this process, then on local clusters of the given
sizes, and prints points per second end to end (cluster start included) and in the workers
(the sum of the points' own times). The per-point overhead is the median time a point takes in
the sweep (run on the worker's Session, metrics, row) minus the same run done directly with
:meth:`harness.session.Session.run`, back to back in the same process (here and on a Dask
worker), so that a busy machine slows both alike; end to end, the Dask scheduling, transfer
and CSV writes come on top (the machine's other load too). A fresh
:func:`harness.session.simulate` (load and instantiate every time) is shown beside them.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from ..scenario import load_scenario
from ..session import Session, simulate
from .engine import SweepOptions, make_job, run_point, run_sweep
from .spec import parse_spec
from .store import read_results
from .validate import check_sweep

SCENARIO = "nonlinear_state_feedback_keep_gap"


def _spec(points: int, stop: float):
    return parse_spec({"sweep": {"scenario": SCENARIO, "stop_time": stop},
                       "grid": {"plant.y_start": {"start": 0.058, "stop": 0.062, "num": points}}},
                      name="bench")


def _single_runs(points: int, stop: float, fmu_dir) -> tuple[float, float]:
    """Median seconds of Session.run and of a fresh simulate() for the same points."""
    scenario = load_scenario(SCENARIO).with_overrides(stop_time=stop)
    starts = [0.058 + 0.004 * k / max(1, points - 1) for k in range(points)]
    with Session(scenario, fmu_dir=fmu_dir) as session:
        session.run()  # the first run pays for nothing the others do not; keep it out
        runs = []
        for y in starts:
            t0 = time.perf_counter()
            session.run({"plant.y_start": y})
            runs.append(time.perf_counter() - t0)
    fresh = []
    for _ in range(3):
        t0 = time.perf_counter()
        simulate(scenario, fmu_dir=fmu_dir)
        fresh.append(time.perf_counter() - t0)
    return statistics.median(runs), statistics.median(fresh)


def interleaved(job, pts) -> list[float]:
    """Per point: seconds of run_point minus seconds of the bare Session.run, back to back
    on the same process (so that a busy machine slows both alike)."""
    from . import engine

    run_point(job, pts[0])  # opens this process's Session
    session = next(iter(engine._SESSIONS.values()))
    extra = []
    for point in pts:
        t0 = time.perf_counter()
        session.run(dict(point.values), stop_time=dict(job.settings).get("stop_time"))
        t1 = time.perf_counter()
        run_point(job, point)
        extra.append((time.perf_counter() - t1) - (t1 - t0))
    return extra


def _overheads(points: int, stop: float, fmu_dir) -> tuple[float, float]:
    """Median per-point overhead of run_point over Session.run: here and on a Dask worker."""
    from .cluster import local_cluster

    checked = check_sweep(_spec(points, stop), fmu_dir=fmu_dir)
    job = make_job(checked)
    here = statistics.median(interleaved(job, checked.points))
    with local_cluster(1) as client:
        there = statistics.median(client.submit(interleaved, job, checked.points,
                                                pure=False).result())
    return here, there


def _cluster_start(workers: int) -> float:
    """Seconds to start and stop a local cluster of ``workers`` processes (0: none)."""
    if workers == 0:
        return 0.0
    from .engine import _client

    t0 = time.perf_counter()
    with _client(SweepOptions(workers=workers)):
        pass
    return time.perf_counter() - t0


def _sweep(points: int, stop: float, workers: int, fmu_dir) -> tuple[float, float, float]:
    """(points/s end to end, points/s in the workers, median seconds per point)."""
    with tempfile.TemporaryDirectory() as out:
        outcome = run_sweep(_spec(points, stop), Path(out),
                            options=SweepOptions(workers=workers, fmu_dir=fmu_dir,
                                                 progress=False))
        walls = read_results(out)["wall_s"]
    # the first point of each worker opens its Session: leave those out of the median
    steady = sorted(walls)[: max(1, len(walls) - max(1, workers))]
    busy = float(walls.sum()) / max(1, workers)
    return outcome.ran / outcome.wall_s, outcome.ran / busy, statistics.median(steady)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m harness.sweep.throughput")
    parser.add_argument("--points", type=int, default=40)
    parser.add_argument("--stop", type=float, default=5.0)
    parser.add_argument("--workers", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--fmu-dir")
    args = parser.parse_args(argv)
    run, fresh = _single_runs(min(args.points, 10), args.stop, args.fmu_dir)
    print(f"single run, {args.stop:g} s at 1 ms: Session.run {run * 1e3:.1f} ms, "
          f"fresh simulate() {fresh * 1e3:.1f} ms")
    here, there = _overheads(min(args.points, 20), args.stop, args.fmu_dir)
    print(f"per-point overhead of the sweep's run_point over Session.run (same point, back to "
          f"back): {here * 1e3:+.2f} ms in this process, {there * 1e3:+.2f} ms on a Dask worker")
    for workers in [0, *args.workers]:
        start = _cluster_start(workers)
        end_to_end, busy, per_point = _sweep(args.points, args.stop, workers, args.fmu_dir)
        where = "in this process" if workers == 0 else f"{workers} worker(s)"
        # end to end, less the cluster's start and stop, per point and worker
        net = (args.points / end_to_end - start) / args.points * max(1, workers)
        print(f"{args.points} points, {where}: {end_to_end:.2f} points/s end to end "
              f"(cluster start and stop {start:.1f} s), {busy:.2f} points/s in the workers; "
              f"per point in a worker {per_point * 1e3:.1f} ms ({(per_point - run) * 1e3:+.1f} ms "
              f"over Session.run), end to end {net * 1e3:.1f} ms ({(net - run) * 1e3:+.1f} ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
