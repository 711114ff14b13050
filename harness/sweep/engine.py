"""Run a sweep's points on Dask: a local cluster of worker processes, or a running cluster.

:func:`run_sweep` checks the spec (:mod:`harness.sweep.validate`) before anything runs, opens
the results folder (:mod:`harness.sweep.store`), submits the points still to do in batches
(one Dask task per batch, so the scheduler handles tens of tasks, not thousands), and appends
each batch's rows as it finishes. On a worker, :func:`run_batch` runs its points one by one on
a co-simulation kept in a process-wide cache per (scenario, bound, FMU files): the FMUs are
loaded and instantiated once per worker and reset between points.

Failures are data: a point whose run fails (design error, contact, bound, non-finite value,
an FMU discard) or raises is a row with its status and message. A batch whose worker dies is
run once more elsewhere (a local cluster's scheduler has ``allowed-failures = 1``: the second
death ends the task with ``KilledWorker``; a running cluster keeps its own setting, Dask's
default is 3) and a batch whose task raises is resubmitted once (``retries=1``); if it fails
again its points become rows with status ``error`` naming what happened.

SIGINT or SIGTERM (within :func:`harness.interrupt.stop_on_signals`) stops the sweep: the rows
already appended stay (each batch's are fsynced as it finishes); a local cluster's workers end
their runs at the next communication point and their batches return the points done (the one
cut short is left out), within :data:`STOP_GRACE` seconds, else they are cancelled; no batch
starts, and ``--resume`` goes on from the rows written.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import SchedulerError
from ..folder_lock import hold
from ..interrupt import REQUESTED
from ..limits import check_workers
from ..paths import output_dir
from ..scenario import SCENARIO_DIR, Bounds, Scenario, load_scenario
from .metrics import METRICS, point_metrics
from .spec import RUN_KEYS, Point, SweepSpec, load_spec
from .store import ResultsStore
from .validate import CheckedSweep, check_sweep

__all__ = ["SweepJob", "SweepOptions", "SweepOutcome", "run_batch", "run_point", "run_sweep"]

#: A batch holds at most this many points (and at least one).
MAX_BATCH = 64
#: Aim for this many batches per worker, so that fast workers take more of them.
BATCHES_PER_WORKER = 4
#: Seconds an interrupted sweep waits for its local workers' batches to return their rows.
STOP_GRACE = 2.0


@dataclass(frozen=True)
class SweepJob:
    """What a worker needs besides the points (picklable: plain strings, numbers, tuples).

    ``sources`` maps each scenario name of the spec to what :func:`load_scenario` is given on
    the worker (the name of a shipped scenario, else an absolute path); ``settings`` are the
    run settings of [sweep]; ``fmu_paths`` the FMU files of each scenario name,
    ``(scenario, ((model identifier, path), ...))`` (scenarios may run other FMI versions or
    editions of one FMU);
    ``overrides`` the base parameter overrides (``--set``), under each point's own values.
    """

    scenario: str
    sources: tuple[tuple[str, str], ...]
    settings: tuple[tuple[str, Any], ...]
    fmu_paths: tuple[tuple[str, tuple[tuple[str, str], ...]], ...]
    overrides: tuple[tuple[str, Any], ...] = ()
    engine: str | None = None  # the stepping loop of every point (harness.cloop.ENGINES)
    fmi_version: int | None = None  # the FMUs' FMI version (None: each scenario's)


@dataclass(frozen=True)
class SweepOptions:
    """How to run: ``workers`` local worker processes (0: in this process, no Dask; None:
    one per core), or the ``scheduler`` address of a running cluster; ``progress`` True/False
    forces the bar on/off (None: on a terminal). ``overrides`` (``{"role.name": value}``, the
    ``--set`` of ``mbss sweep``) change the base scenario of every point; a point's own values
    win over them. They are checked with the spec and are part of what identifies the sweep
    (``--resume`` refuses a folder made with other overrides). ``dashboard``: serve the local
    cluster's dashboard (on 127.0.0.1; none by default); ``scheduler_timeout``: seconds a
    ``scheduler`` has to answer (default :data:`harness.sweep.cluster.PROBE_TIMEOUT`);
    ``max_points``: the most points run (default: :mod:`harness.limits`)."""

    workers: int | None = None
    scheduler: str | None = None
    resume: bool = False
    fmu_dir: str | Path | None = None
    fmu_paths: Mapping[str, Path] | None = None
    progress: bool | None = None
    overrides: Mapping[str, Any] | None = None
    dashboard: bool = False
    scheduler_timeout: float | None = None
    max_points: int | None = None
    edition: str | None = None  # the FMUs' edition ("python", "native"; None: the scenario's)
    fmi_version: int | None = None  # the FMUs' FMI version (2, 3; None: the scenario's)
    engine: str | None = None  # "compiled", "python", "auto" (None: auto or $MBSS_ENGINE)


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did: its points, how many were reused from an earlier run, the counts."""

    name: str
    folder: Path
    files: list[Path]
    n_points: int
    reused: int
    ran: int
    statuses: Mapping[str, int]
    wall_s: float
    lost_batches: int = 0
    where: str = ""
    spec: SweepSpec | None = field(default=None, repr=False)
    dropped: tuple[str, ...] = ()  # rows of results.csv that --resume did not reuse, and why

    def kept(self, resume: str) -> str:
        """What a sweep stopped by a signal kept, and the command that goes on (``resume``)."""
        return (f"{self.reused + self.ran} of {self.n_points} points written to "
                f"{self.files[0]}; go on with: {resume}")

    def summary_line(self) -> str:
        """One line: points, reused, statuses, time, rate, where the results are."""
        counts = ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items()))
        rate = self.ran / self.wall_s if self.wall_s > 0 else math.nan
        lost = (f"; {self.lost_batches} batch(es) lost with their worker"
                if self.lost_batches else "")
        return (f"mbss sweep {self.name}: {self.n_points} points ({self.reused} reused, "
                f"{self.ran} run{self.where}) in {self.wall_s:.1f} s ({rate:.1f} points/s): "
                f"{counts or 'nothing run'}{lost}; results in {self.files[0]}")


# ---------------------------------------------------------------------------------------------
# On a worker

_SESSIONS: dict[tuple, Any] = {}  # worker-process-wide: (source, y_max, its FMUs) -> Session


def _base_scenario(source: str, y_max: float | None, fmi_version: int | None = None
                   ) -> Scenario:
    scenario = load_scenario(source).with_overrides(fmi_version=fmi_version)
    if y_max is not None:
        scenario = dataclasses.replace(scenario, bounds=Bounds(y_max=float(y_max)))
    return scenario


def _session(job: SweepJob, name: str, y_max: float | None):
    """This worker's Session for (scenario ``name``, bound, its FMU files), opened on first
    use."""
    from ..session import Session

    source, files = dict(job.sources)[name], dict(job.fmu_paths)[name]
    key = (source, y_max, files)
    session = _SESSIONS.get(key)
    if session is None or session.closed:
        session = Session(_base_scenario(source, y_max, job.fmi_version),
                          fmu_paths={k: Path(v) for k, v in files})
        _SESSIONS[key] = session
    return session


def _simulate_point(job: SweepJob, settings: Mapping[str, Any], overrides: Mapping[str, Any]):
    """The one place a point meets the co-simulation: returns its SimulationResult."""
    session = _session(job, settings["scenario"], settings.get("y_max"))
    return session.run(overrides, stop_time=settings.get("stop_time"), step=settings.get("step"),
                       algorithm=settings.get("algorithm"), engine=job.engine)


def close_sessions() -> None:
    """Close this process's cached sessions (registered to run at exit)."""
    while _SESSIONS:
        _SESSIONS.popitem()[1].close()


atexit.register(close_sessions)


def run_point(job: SweepJob, point: Point) -> dict[str, Any]:
    """Run one point; its row (``point``, its values, :data:`METRICS`). Never raises."""
    t0 = time.perf_counter()
    settings = {"scenario": job.scenario, **dict(job.settings)}
    settings.update({k: v for k, v in point.values.items() if k in RUN_KEYS})
    overrides = {**dict(job.overrides),
                 **{k: v for k, v in point.values.items() if k not in RUN_KEYS}}
    row: dict[str, Any] = {"point": point.index, **point.values}
    try:
        result = _simulate_point(job, settings, overrides)
        row.update(point_metrics(result, wall_s=0.0))
    except Exception as exc:  # noqa: BLE001 - a failing point is a row, never a stopped sweep
        row.update(_error_metrics(f"{type(exc).__name__}: {exc}"))
    row["wall_s"] = time.perf_counter() - t0
    return row


def run_batch(job: SweepJob, batch: Sequence[Point]) -> list[dict[str, Any]]:
    """Rows of the points of one batch, in order (the Dask task); once a stop is asked for
    (:mod:`harness.interrupt`), the rows so far (the point cut short has status
    ``interrupted``)."""
    rows = []
    for point in batch:
        if REQUESTED[0]:
            break
        rows.append(run_point(job, point))
    return rows


def _error_metrics(message: str) -> dict[str, Any]:
    row = {m: math.nan for m in METRICS}
    row.update(status="error", message=" ".join(message.split()))
    return row


# ---------------------------------------------------------------------------------------------
# On the client


def make_job(checked: CheckedSweep) -> SweepJob:
    """The picklable job of a checked sweep."""
    sources = []
    for name, scenario in checked.scenarios.items():
        shipped = scenario.path is not None and scenario.path.parent == SCENARIO_DIR
        sources.append((name, name if shipped else str(Path(scenario.path).resolve())))
    spec = checked.spec
    return SweepJob(scenario=spec.scenario, sources=tuple(sources),
                    settings=tuple(sorted(spec.settings.items())),
                    fmu_paths=tuple((name, tuple(sorted(files.items())))
                                    for name, files in sorted(checked.fmu_paths.items())),
                    overrides=tuple(checked.overrides.items()))


def batches(pending: Sequence[Point], n_workers: int) -> list[list[Point]]:
    """Consecutive points in batches of about ``len / (BATCHES_PER_WORKER * n_workers)``."""
    size = math.ceil(len(pending) / (BATCHES_PER_WORKER * max(1, n_workers)))
    size = max(1, min(MAX_BATCH, size))
    return [list(pending[i:i + size]) for i in range(0, len(pending), size)]


def _connected(client_class, address: str, timeout: float):
    """A Client connected to ``address`` (a ``tls://`` or ``ws://`` one, that
    :func:`~harness.sweep.cluster.probe_scheduler` cannot probe byte by byte); a connection
    that fails or times out is a :class:`SchedulerError` naming the address."""
    try:
        return client_class(address, timeout=f"{timeout:g}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:  # TypeError: no TLS settings
        raise SchedulerError(f"--scheduler {address}: cannot connect to a Dask scheduler "
                             f"(timeout {timeout:g} s): {' '.join(str(exc).split())}") from None


@contextlib.contextmanager
def _client(options: SweepOptions):
    """A dask.distributed Client: to ``options.scheduler`` (which :func:`run_sweep` probed
    before the results folder was made), or on a new LocalCluster bound to 127.0.0.1
    (:mod:`harness.sweep.cluster`)."""
    import dask
    from distributed import Client

    from .cluster import PROBE_TIMEOUT, local_cluster

    if options.scheduler:
        timeout = options.scheduler_timeout or PROBE_TIMEOUT
        with _connected(Client, options.scheduler, timeout) as client:
            yield client, f" on {options.scheduler}"
        return
    n = options.workers or os.cpu_count() or 1
    # a task whose worker dies is rescheduled once, then reported (KilledWorker)
    # one task at a time per worker thread: a dying worker takes no queued batch with it
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            local_cluster(n, dashboard=options.dashboard,
                          log=lambda m: print(m, file=sys.stderr)) as client:
        yield client, f" on {n} local worker process{'es' if n > 1 else ''}"


def _batch_rows(future, batch) -> list[dict] | None:
    """The rows of a finished batch; error rows if it failed for good; None if its result
    was lost with a worker that died after running it (Dask computes it again)."""
    if future.status != "error":
        try:
            return future.result()
        except Exception:  # noqa: BLE001 - whatever happened, the status below says it
            if future.status != "error":
                return None
    why = f"worker failed twice running this batch: {future.exception()!r}"
    return [{"point": p.index, **p.values, **_error_metrics(why)} for p in batch]


def _run_on_dask(job, todo, store, progress, options, task) -> tuple[int, str]:
    from distributed import as_completed

    lost = 0
    with _client(options) as (client, where):
        n_workers = max(1, sum(client.nthreads().values()))
        groups = batches(todo, n_workers)
        futures = {client.submit(task, job, b, retries=1, pure=False): b for b in groups}
        pending = as_completed(futures)
        stop_by = math.inf
        while not pending.is_empty():
            if REQUESTED[0] and stop_by == math.inf:  # SIGINT/SIGTERM
                stop_by = time.monotonic() + _stop_workers(client, options)
            if time.monotonic() > stop_by:  # the rows so far are kept, the rest never run
                client.cancel(list(futures), force=True)
                break
            if not pending.has_ready():
                time.sleep(0.05)  # (a blocking next() would not see the signal)
                continue
            future = next(pending)
            rows = _batch_rows(future, futures[future])
            if rows is None:
                pending.add(future)  # yielded again once it is recomputed
                continue
            lost += future.status == "error"
            del futures[future]
            _append(store, rows, progress)
    return lost, where


def _stop_workers(client, options) -> float:
    """Tell a local cluster's workers to stop their runs (at the next communication point,
    their batches then return the rows done); the seconds to wait for them. A cluster of the
    user's own (``--scheduler``) is not told: its tasks are cancelled at once."""
    if options.scheduler:
        return 0.0
    from ..interrupt import request_stop

    try:
        client.run(request_stop, REQUESTED[0])
    except Exception:  # noqa: BLE001 - a worker gone or not answering: cancel at once
        return 0.0
    return STOP_GRACE


def _append(store, rows, progress) -> None:
    """The complete rows into ``store``: a point a signal cut short is run again on --resume."""
    rows = [row for row in rows if row.get("status") != "interrupted"]
    store.append(rows)
    progress(len(rows))


def _run_here(job, todo, store, progress, task) -> tuple[int, str]:
    for batch in batches(todo, 1):
        if REQUESTED[0]:  # SIGINT/SIGTERM
            break
        _append(store, task(job, batch), progress)
    return 0, " in this process"


def _run_points(job, todo, store, options, task, *, total: int, reused: int) -> tuple[int, str]:
    """Run ``todo`` (here, or on Dask) into ``store``; (batches lost, where it ran)."""
    with _progress(total, reused, options.progress) as progress:
        try:
            if not todo or REQUESTED[0]:  # (a signal while the spec was checked: no cluster)
                return 0, ""
            if options.workers == 0 and not options.scheduler:
                return _run_here(job, todo, store, progress, task)
            return _run_on_dask(job, todo, store, progress, options, task)
        finally:
            store.close()


def run_sweep(spec: SweepSpec | str | Path, out_dir: str | Path, *,
              options: SweepOptions = SweepOptions(),
              task: Callable = run_batch) -> SweepOutcome:
    """Run every point of ``spec`` not yet in ``out_dir``; results in ``out_dir/results.csv``.

    Parameters
    ----------
    spec : SweepSpec, shipped name or path
        The sweep.
    out_dir : path
        The results folder (see :mod:`harness.sweep.store`).
    options : SweepOptions
        Workers or scheduler, ``resume``, FMU folder, progress bar.
    task : callable
        ``task(job, batch) -> rows``, :func:`run_batch` (replaceable for tests of failures).

    Raises
    ------
    ConfigurationError
        (subclasses) for a bad spec, parameter, scenario or FMU, or a results folder of a
        different spec; nothing has run then.
    """
    t0 = time.perf_counter()
    checked = _checked(spec, out_dir, options)
    name = checked.spec.name
    columns = ["point", *checked.spec.columns, *METRICS]
    store = ResultsStore(out_dir, columns, {"name": name, "digest": checked.digest,
                                            "points": len(checked.points),
                                            "overrides": dict(checked.overrides)})
    with hold(out_dir, f"mbss sweep {name}"):
        reused = store.open(resume=options.resume, points=checked.points)
        todo = [p for p in checked.points if p.index not in store.done]
        job = dataclasses.replace(make_job(checked), engine=options.engine,
                                  fmi_version=options.fmi_version)
        lost, where = _run_points(job, todo, store, options, task,
                                  total=len(checked.points), reused=reused)
        files = store.finish()
    ran = [p for p in todo if p.index in store.done]  # all of them, unless interrupted
    statuses = Counter(store.done[p.index][columns.index("status")] for p in ran)
    return SweepOutcome(name=name, folder=Path(out_dir), files=files,
                        n_points=len(checked.points), reused=reused, ran=len(ran),
                        statuses=dict(statuses), wall_s=time.perf_counter() - t0,
                        lost_batches=lost, where=where, spec=checked.spec,
                        dropped=tuple(store.dropped))


def _checked(spec: SweepSpec | str | Path, out_dir: str | Path,
             options: SweepOptions) -> CheckedSweep:
    """Every refusal that comes before the results folder is touched: the output place, the
    number of workers, the spec with its FMUs and overrides, the scheduler."""
    output_dir(out_dir, "-o")  # a file there: refused before anything is checked or run
    check_workers(options.workers)  # --workers 100000 would start as many processes
    spec = spec if isinstance(spec, SweepSpec) else load_spec(spec)
    checked = check_sweep(spec, fmu_dir=options.fmu_dir, fmu_paths=options.fmu_paths,
                          overrides=options.overrides, max_points=options.max_points,
                          edition=options.edition, fmi_version=options.fmi_version)
    if options.scheduler is not None:  # refused before the results folder is touched ("" too)
        from .cluster import probe_scheduler

        probe_scheduler(options.scheduler, timeout=options.scheduler_timeout)
    return checked


@contextlib.contextmanager
def _progress(total: int, initial: int, enabled: bool | None):
    """``update(n)`` of a tqdm bar on stderr when it is a terminal (or when forced)."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        yield lambda n: None
        return
    from tqdm import tqdm

    with tqdm(total=total, initial=initial, unit="pt", file=sys.stderr, smoothing=0.1,
              dynamic_ncols=True) as bar:
        yield bar.update
