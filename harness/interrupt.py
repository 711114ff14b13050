"""Interruption that loses nothing: SIGINT and SIGTERM ask the running loop to stop.

Inside :func:`stop_on_signals` the first SIGINT or SIGTERM raises nothing: it records its
number in :data:`REQUESTED`, and the stepping loop ends the run at the next communication point
with status ``interrupted`` (:func:`harness.loop.end_conditions`), the rows so far kept. No
Python exception is thrown into an FMU's callback (a pythonfmu FMU would turn it into an FMU
error, and its C++ shell has been seen to crash on it), the FMUs are terminated and freed as
after any run, and the command writes what was computed and exits ``128 + signal`` (130 for
SIGINT, 143 for SIGTERM). A second signal while the first is pending raises
:class:`KeyboardInterrupt` at once (the user insists).
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["REQUESTED", "exit_code", "interrupted", "signal_name", "stop_on_signals"]

#: ``REQUESTED[0]``: the number of the signal that asked to stop, 0 while none did (a list, so
#: the loop reads it without a global lookup).
REQUESTED = [0]
_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _handler(signum, frame):
    if REQUESTED[0]:
        raise KeyboardInterrupt(f"{signal_name(signum)} again: stopping at once")
    REQUESTED[0] = signum


@contextlib.contextmanager
def stop_on_signals():
    """SIGINT and SIGTERM stop the loop (see the module docstring) within the block.

    Outside the main thread (where Python cannot set signal handlers) this does nothing.
    The handlers in force before are restored at the end; :data:`REQUESTED` is kept for the
    caller to read (:func:`interrupted`) until the next block starts.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    REQUESTED[0] = 0
    before = {s: signal.signal(s, _handler) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)


def interrupted() -> int:
    """The signal that asked the last :func:`stop_on_signals` block to stop (0: none)."""
    return REQUESTED[0]


def signal_name(signum: int) -> str:
    return signal.Signals(signum).name


def exit_code(signum: int) -> int:
    """The shell's exit status of a command ended by ``signum``: 128 + its number."""
    return 128 + signum
