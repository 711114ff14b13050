"""Interruption that loses nothing: SIGINT and SIGTERM ask the running loop to stop.

Inside :func:`stop_on_signals` the first SIGINT or SIGTERM raises nothing: it records its
number in :data:`REQUESTED` (and in :data:`STOP_FLAG`, the C int the compiled loop reads after
every row), and the stepping loop ends the run at the next communication point with status
``interrupted`` (:func:`harness.loop.end_conditions`), the rows so far kept. No Python
exception is thrown into an FMU's callback (a pythonfmu FMU would turn it into an FMU error,
and its C++ shell has been seen to crash on it), the FMUs are terminated and freed as after any
run, and the command writes what was computed and exits ``128 + signal`` (130 for SIGINT, 143
for SIGTERM). A second signal while the first is pending raises :class:`KeyboardInterrupt` at
once (the user insists).

Python runs a signal handler only in the main thread, between bytecodes: while the compiled
loop runs native FMUs without the GIL, no handler can run until it returns. So the block also
sets a wakeup file descriptor (:func:`signal.set_wakeup_fd`): the interpreter's C-level handler
writes the signal's number there at once, and a watcher thread sets :data:`STOP_FLAG` from it.

Worker processes (:mod:`harness.parallel`) call :func:`worker_stops_on_signals` once: there a
signal (the terminal's Ctrl-C reaches the whole process group; the parent forwards one it got
alone) stops the job that runs the same way, never raises, and no later job starts.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading

__all__ = ["REQUESTED", "STOP_FLAG", "exit_code", "interrupted", "signal_name", "stop_requested",
           "request_stop", "stop_on_signals", "stopped", "worker_stops_on_signals"]

#: ``REQUESTED[0]``: the number of the signal that asked to stop, 0 while none did (a list, so
#: the loop reads it without a global lookup).
REQUESTED = [0]
#: The same number as a C int, for the compiled loop (:mod:`harness.cloop`), which reads it
#: after every row; set by the handler and by the wakeup watcher.
STOP_FLAG = ctypes.c_int32(0)
SIGNALS = (signal.SIGINT, signal.SIGTERM)
_HANDLED = [0]  # signals the handler has seen in this block (the second one insists)
_LAST = [0]  # the signal that stopped the last block, for the caller after it
_WORKER = [False]  # set in a worker process: the handler never raises there


def _request(signum: int) -> None:
    REQUESTED[0] = REQUESTED[0] or signum
    STOP_FLAG.value = REQUESTED[0]


def _handler(signum, frame):
    _HANDLED[0] += 1
    if _HANDLED[0] > 1 and not _WORKER[0]:
        raise KeyboardInterrupt(f"{signal_name(signum)} again: stopping at once")
    _request(signum)


class _Watcher:
    """The wakeup file descriptor of :func:`signal.set_wakeup_fd` and the thread that reads it:
    it sets :data:`STOP_FLAG` (only: the Python handler still runs, once the main thread can)
    while the main thread is held in C."""

    def __init__(self) -> None:
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.write_fd, False)  # the interpreter requires it, and never waits
        self.before = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)
        self.thread = threading.Thread(target=self._watch, name="mbss-signal-watcher",
                                       daemon=True)
        self.thread.start()

    def _watch(self) -> None:
        while True:
            try:
                data = os.read(self.read_fd, 64)
            except OSError:
                return
            if not data:  # the write end closed: the block ended
                return
            numbers = [b for b in data if b in SIGNALS]
            if numbers and not STOP_FLAG.value:
                STOP_FLAG.value = numbers[0]

    def close(self) -> None:
        signal.set_wakeup_fd(self.before)
        os.close(self.write_fd)
        self.thread.join(timeout=5)
        os.close(self.read_fd)


def _reset() -> None:
    REQUESTED[0] = _LAST[0] = 0
    STOP_FLAG.value = 0
    _HANDLED[0] = 0


@contextlib.contextmanager
def stop_on_signals():
    """SIGINT and SIGTERM stop the loop (see the module docstring) within the block.

    Outside the main thread (where Python cannot set signal handlers) this does nothing.
    The handlers (and wakeup descriptor) in force before are restored at the end, and
    :data:`REQUESTED` is cleared (a later run outside a block is not stopped); the signal
    stays for the caller to read with :func:`interrupted` until the next block starts.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _reset()
    before = {s: signal.signal(s, _handler) for s in SIGNALS}
    watcher = _Watcher()
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)
        watcher.close()
        _LAST[0] = REQUESTED[0] or STOP_FLAG.value  # (the watcher's alone: a race at the end)
        REQUESTED[0] = STOP_FLAG.value = _HANDLED[0] = 0


def worker_stops_on_signals(*, watch: bool = True) -> bool:
    """In a worker process, for good: SIGINT and SIGTERM stop its job at the next
    communication point (never an exception), and :func:`interrupted` tells the worker not to
    start another. Call it in the worker's main thread, before its first job; ``watch=False``
    where the jobs run in another thread (a Dask worker: its main thread, free to run the
    handler, keeps its own wakeup descriptor). Returns False (nothing done) outside the main
    thread."""
    if threading.current_thread() is not threading.main_thread():
        return False
    _WORKER[0] = True
    _reset()
    for s in SIGNALS:
        signal.signal(s, _handler)
    if watch:
        _Watcher()  # lives as long as the process
    return True


def request_stop(signum: int) -> None:
    """Ask the runs of this (worker) process to stop as ``signum`` would (a local Dask
    worker, told by the sweep that got the signal)."""
    _request(signum)


def stop_requested() -> int:
    """The signal asking the running block (or this worker) to stop now, 0 while none does;
    unlike :func:`interrupted`, never the signal of a block that has ended (library code that
    decides whether to finish its work asks this: a later call in the process is not a stopped
    one)."""
    return REQUESTED[0] or STOP_FLAG.value


def interrupted() -> int:
    """The signal that asked the running or last :func:`stop_on_signals` block (or this
    worker) to stop (0: none)."""
    return REQUESTED[0] or _LAST[0]


def stopped(command: str, signum: int, what: str) -> int:
    """Tell stderr that ``mbss <command>`` was stopped by ``signum`` and ``what`` it wrote;
    the exit status to return (:func:`exit_code`)."""
    print(f"mbss {command}: interrupted by {signal_name(signum)}; {what}", file=sys.stderr)
    return exit_code(signum)


def signal_name(signum: int) -> str:
    return signal.Signals(signum).name


def exit_code(signum: int) -> int:
    """The shell's exit status of a command ended by ``signum``: 128 + its number."""
    return 128 + signum
