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
``python -m harness`` have it).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

__all__ = ["default_workers", "run_parallel", "start_workers"]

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
    ctx = _context(preload)
    if ctx.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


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

    Raises
    ------
    Exception
        The first exception a task raised (the others are cancelled or waited for).
    """
    workers = min(default_workers() if workers is None else workers, len(tasks))
    order = sorted(range(len(tasks)), key=lambda k: -cost(tasks[k])) if cost else range(len(tasks))
    results: list = [None] * len(tasks)
    if workers <= 1:
        return _run_here(fn, tasks, order, on_done, meanwhile)
    with ProcessPoolExecutor(max_workers=workers, mp_context=_context()) as pool:
        futures = {pool.submit(fn, tasks[k]): k for k in order}
        try:
            if meanwhile is not None:
                meanwhile()
            for future in as_completed(futures):
                k = futures[future]
                results[k] = future.result()
                if on_done is not None:
                    on_done(k, results[k])
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)  # the jobs not yet started never run
            raise
    return results


def _run_here(fn, tasks, order, on_done, meanwhile) -> list:
    """:func:`run_parallel` with one worker: every task in this process, in ``order``."""
    if meanwhile is not None:
        meanwhile()
    results: list = [None] * len(tasks)
    for k in order:
        results[k] = fn(tasks[k])
        if on_done is not None:
            on_done(k, results[k])
    return results


def _context(preload: Sequence[str] = ()):
    from .fmu_archive import temp_root

    temp_root()  # before any worker (or the fork server) starts: they inherit it
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([*PRELOAD, *preload])
        return ctx
    return multiprocessing.get_context("spawn")
