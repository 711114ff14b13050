"""Independent jobs (one scenario each) on every core: a small process pool.

:func:`run_parallel` calls ``fn(task)`` for every task in worker processes and returns the
results in task order, telling ``on_done`` as each one finishes (the CLI prints a progress line
per scenario). Each worker process loads its own FMUs: pythonfmu FMUs share one interpreter per
process and their calls hold the GIL, so processes, not threads, use the cores.

Workers are started by the ``forkserver`` method where there is one (a clean process that has
imported the harness once, forked for each worker: no FMU library and no thread of the caller
is inherited), else ``spawn``. They leave through ``os._exit``, so the pythonfmu exit problem of
:mod:`harness.fmus` cannot abort them. As with any such pool, a script that starts one needs the
``if __name__ == "__main__":`` guard (the workers import the main module; ``mbss`` and
``python -m harness`` have it). In a worker, SIGINT and SIGTERM end the job's run at its next
communication point (:func:`harness.interrupt.worker_stops_on_signals`), never with an
exception inside an FMU.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from .interrupt import REQUESTED, worker_stops_on_signals

__all__ = ["NOT_RUN", "default_workers", "run_parallel", "start_workers"]



class _NotRun:
    """What a worker returns for a job it did not start because a signal asked it to stop
    (one object per process: compared by type, since it comes back pickled)."""

    def __repr__(self) -> str:
        return "NOT_RUN"


NOT_RUN = _NotRun()
#: Seconds the jobs under way have, once a signal asked to stop, to return what they computed.
STOP_GRACE = 2.0

#: Modules the fork server imports once, so that every worker starts with them loaded.
PRELOAD = ["numpy", "fmpy", "fmpy.fmi2", f"{__package__}.check", f"{__package__}.session",
           "matplotlib.figure", "matplotlib.backends.backend_agg"]


def default_workers() -> int:
    """The cores this process may use (its CPU affinity where the OS tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def start_workers(preload: Sequence[str] = ()) -> None:
    """Start the fork server now, so that it imports :data:`PRELOAD` and ``preload`` (module
    names) while the caller prepares its jobs; :func:`run_parallel` forks its workers from it.

    Without a fork server (``spawn``) this does nothing; once the server runs, a later
    ``preload`` is not imported by it.
    """
    _context(preload)


def run_parallel(fn: Callable[[Any], Any], tasks: Sequence[Any], *, workers: int | None = None,
                 cost: Callable[[Any], float] | None = None,
                 on_done: Callable[[int, Any], None] | None = None,
                 meanwhile: Callable[[], None] | None = None) -> list:
    """``[fn(task) for task in tasks]``, computed in up to ``workers`` processes.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled by reference); its tasks and results must
        pickle.
    tasks : sequence
        One job each.
    workers : int, optional
        Processes to use (default :func:`default_workers`); 1 runs everything here, in order.
    cost : callable, optional
        ``cost(task)``, an estimate of a task's run time: the dearest are started first, so
        the last job to finish is a short one.
    on_done : callable, optional
        ``on_done(index, result)`` in this process as each task finishes.
    meanwhile : callable, optional
        ``meanwhile()`` in this process once the tasks are handed out, before waiting for them
        (work that needs none of their results; with one worker, before the tasks).

    Returns
    -------
    list
        The results in task order; after SIGINT or SIGTERM, None where a job never ended.

    Raises
    ------
    Exception
        The first exception a task raised (the others are cancelled or waited for).
    """
    workers = min(default_workers() if workers is None else workers, len(tasks))
    order = sorted(range(len(tasks)), key=lambda k: -cost(tasks[k])) if cost else range(len(tasks))
    if workers <= 1:
        return _run_here(fn, tasks, order, on_done, meanwhile)
    with ProcessPoolExecutor(max_workers=workers, mp_context=_context(),
                             initializer=worker_stops_on_signals) as pool:
        try:
            futures = {pool.submit(_guarded, fn, tasks[k]): k for k in order}
            if meanwhile is not None:
                meanwhile()
            return _collect(pool, futures, len(tasks), on_done)
        except BaseException as exc:
            _give_up(pool)
            if REQUESTED[0] and isinstance(exc, Exception):  # the pool broke on the signal
                return [None] * len(tasks)
            raise


def _give_up(pool) -> None:
    """Shut ``pool`` down after an exception: the jobs not yet started never run; after a
    signal (a second one: the user insists) no job is waited for."""
    if REQUESTED[0]:
        _forward(pool, signal.SIGKILL)
    pool.shutdown(wait=True, cancel_futures=True)


def _guarded(fn, task):
    """``fn(task)`` in a worker, unless a signal asked it to stop before (:data:`NOT_RUN`)."""
    return NOT_RUN if REQUESTED[0] else fn(task)


def _collect(pool, futures: dict, n: int, on_done) -> list:
    """The results of ``futures`` (``{future: task index}``) as they finish; once a signal
    asks to stop (:data:`harness.interrupt.REQUESTED`, set in this process by
    :func:`harness.interrupt.stop_on_signals`), the jobs not started are cancelled, the signal
    is passed on to the workers (their runs end at the next communication point), and what
    the running jobs return within :data:`STOP_GRACE` seconds is still collected; then the
    workers still busy (with work that is not a run: a table, a figure) are killed. What
    never finished stays None."""
    results: list = [None] * n
    pending, stop_by = set(futures), math.inf
    rank = {future: i for i, future in enumerate(futures)}  # the order they were submitted
    while pending:
        if time.monotonic() > stop_by:  # a job that is no run (a table, a figure) goes on
            _forward(pool, signal.SIGKILL)
            break
        done, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
        for future in sorted(done, key=rank.__getitem__):  # a set: report in submission order
            if future.cancelled():
                continue
            try:
                value = future.result()
            except BaseException:
                if REQUESTED[0]:  # a worker stopped, or died, on the signal: not finished
                    continue
                raise
            if not isinstance(value, _NotRun):
                results[futures[future]] = value
                if on_done is not None:
                    on_done(futures[future], value)
        if REQUESTED[0]:
            if stop_by == math.inf:
                stop_by = time.monotonic() + STOP_GRACE
                for future in pending:
                    future.cancel()
            _forward(pool, REQUESTED[0])  # again each time: a worker still starting ignores it
    return results


def _forward(pool, signum: int) -> None:
    """Send ``signum`` to the pool's worker processes (a ``kill`` reached this process only)."""
    for pid in list(getattr(pool, "_processes", None) or {}):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signum)


def _run_here(fn, tasks, order, on_done, meanwhile) -> list:
    """:func:`run_parallel` with one worker: every task in this process, in ``order``; none
    is started once a signal asked to stop."""
    if meanwhile is not None:
        meanwhile()
    results: list = [None] * len(tasks)
    for k in order:
        if REQUESTED[0]:
            break
        results[k] = fn(tasks[k])
        if on_done is not None:
            on_done(k, results[k])
    return results


def _short_temp_dir() -> bool:
    """Whether the fork server's socket fits under the temporary folder: its path (the folder,
    ``pymp-XXXXXXXX/listener-XXXXXXXX``) must fit an AF_UNIX address (107 bytes on Linux); a
    longer TMPDIR gets workers started by ``spawn`` instead of a traceback."""
    import tempfile

    return len(os.fsencode(tempfile.gettempdir())) + 34 <= 107


def _context(preload: Sequence[str] = ()):
    from .fmu_archive import temp_root

    temp_root()  # before any worker (or the fork server) starts: they inherit it
    if "forkserver" in multiprocessing.get_all_start_methods() and _short_temp_dir():
        from multiprocessing import forkserver

        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([*PRELOAD, *preload])
        # Started with SIGINT ignored, which passes to the server and to every worker it
        # forks: a Ctrl-C during its second of imports would kill it with a traceback, and a
        # worker heeds the signal once its handler is in place (worker_stops_on_signals). In
        # this process SIGINT is ignored only for the milliseconds of the spawn.
        if threading.current_thread() is threading.main_thread():
            before = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                forkserver.ensure_running()
            finally:
                signal.signal(signal.SIGINT, before)
        return ctx
    return multiprocessing.get_context("spawn")
