"""Limits checked before work starts: the rows of a trace, the points and workers of a sweep.

A run whose trace would not fit in memory, or a sweep whose point list would not, is refused
before anything is allocated or run, with the number, the limit, what it would take and how to
raise the limit. Each limit has a default sized for this kind of machine (a few GB of memory)
and an environment variable that raises (or lowers) it for every command and every Dask worker
started from that environment; ``mbss sweep --max-points`` sets the sweep's for one command.
"""

from __future__ import annotations

import os

from .errors import LimitError

__all__ = ["MAX_POINTS", "MAX_ROWS", "check_points", "check_rows", "check_workers", "limit",
           "max_workers"]

#: Rows of one trace (communication points + 1), env ``MBSS_MAX_ROWS``: 5e6 rows is a 5000 s
#: run at 1 ms; its buffers take about 0.5 GB with the default columns.
MAX_ROWS = 5_000_000
#: Points of one sweep (grid product plus samples), env ``MBSS_MAX_POINTS``.
MAX_POINTS = 1_000_000

_BYTES_PER_CELL_MEMORY = 16  # the loop's buffer and the result's structured copy, float64 each
_BYTES_PER_CELL_CSV = 22  # a shortest round-trip float and its comma
_BYTES_PER_POINT = 600  # a point's values in memory (a small dict) plus its results row


def limit(name: str, default: int) -> int:
    """The limit in force: ``$name`` when set (a whole number > 0), else ``default``."""
    text = os.environ.get(name)
    if text is None or not text.strip():
        return default
    try:
        value = int(float(text)) if "e" in text.lower() else int(text)
    except (ValueError, OverflowError):  # not a number; 1e400 (inf)
        value = 0
    if value <= 0:
        raise LimitError(f"{name}={text!r}: expected a whole number > 0")
    return value


def _size(n_bytes: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} B"


def _count(n: int) -> str:
    """``n`` with thousands separators, or as ``1e+300`` when it has more than 18 digits."""
    return f"{n:,}" if n < 10**18 else f"{float(n):.3g}"


def check_rows(who: str, *, stop_time: float, start_time: float, step: float,
               n_rows: int, n_columns: int, why: str | None = None) -> None:
    """Raise :class:`LimitError` if a trace of ``n_rows`` x ``n_columns`` is over the limit
    (``why``: where the rows come from, default the run's times)."""
    most = limit("MBSS_MAX_ROWS", MAX_ROWS)
    if n_rows <= most:
        return
    cells = n_rows * (n_columns + 1)  # + time
    memory, csv = _size(cells * _BYTES_PER_CELL_MEMORY), _size(cells * _BYTES_PER_CELL_CSV)
    why = why or f"(stop_time {stop_time:g} - start_time {start_time:g}) / step {step:g} s"
    raise LimitError(
        f"{who}: {_count(n_rows)} rows ({why}) exceed the limit of {most:,} rows; the trace "
        f"would take about {memory} of memory and {csv} as CSV. Shorten the run, take a longer "
        f"step, or raise the limit: MBSS_MAX_ROWS=N")


def max_workers() -> int:
    """Local worker processes allowed (``$MBSS_MAX_WORKERS``, default 4 per core, at least 8):
    each is a Python process of about 150 MB, and the runs are CPU-bound."""
    return limit("MBSS_MAX_WORKERS", max(8, 4 * (os.cpu_count() or 1)))


def check_workers(n_workers: int | None, option: str = "--workers") -> None:
    """Raise :class:`LimitError` if ``n_workers`` local processes are over :func:`max_workers`."""
    most = max_workers()
    if n_workers is not None and n_workers > most:
        raise LimitError(f"{option} {n_workers:,}: more than the limit of {most} local worker "
                         f"processes ({os.cpu_count() or 1} cores here; each worker is a process "
                         "of about 150 MB); give fewer, or raise the limit: MBSS_MAX_WORKERS=N")


def check_points(who: str, n_points: int, *, n_columns: int, most: int | None = None) -> None:
    """Raise :class:`LimitError` if a sweep of ``n_points`` is over the limit (``most``, or
    ``$MBSS_MAX_POINTS``, or :data:`MAX_POINTS`)."""
    most = limit("MBSS_MAX_POINTS", MAX_POINTS) if most is None else most
    if n_points <= most:
        return
    raise LimitError(
        f"{who}: {_count(n_points)} points exceed the limit of {most:,} points; their list and "
        f"results would take about {_size(n_points * _BYTES_PER_POINT)} of memory and "
        f"{_size(n_points * n_columns * _BYTES_PER_CELL_CSV)} of results.csv. Use a coarser "
        f"grid or fewer samples, or raise the limit: --max-points N or MBSS_MAX_POINTS=N")
