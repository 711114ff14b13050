"""A whole ``mbss`` command in a fresh process, signalled as a user would, and what it left.

:class:`Command` starts ``python -m harness ...`` in a new session (its own process group, as
a terminal's foreground job), with a private, empty ``TMPDIR``; its stderr is read as it comes.
:meth:`Command.signal` sends SIGINT to the whole group (what Ctrl-C in a terminal does: every
process of the job gets it, worker processes too) and SIGTERM to the command's process only
(what ``kill PID`` does). :meth:`Command.finish` waits for the exit and returns what the test
asserts: the exit code, stdout, stderr, the processes of the tree still alive, and what is
left in the ``TMPDIR``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Finished:
    code: int
    stdout: str
    stderr: str
    alive: list  # processes of the command's tree still alive 10 s after it exited
    left: list[str]  # entries of its TMPDIR
    latency: float  # seconds from the signal to the exit (reported, never asserted)


class Command:
    """``mbss ARGS`` in a new session with ``TMPDIR=tmp`` (made, must be empty)."""

    def __init__(self, args, tmp: Path, env: dict | None = None):
        tmp.mkdir(parents=True, exist_ok=True)
        self.tmp = tmp
        environ = {k: v for k, v in os.environ.items() if k != "MBSS_TEMP_ROOT"}
        environ.update(TMPDIR=str(tmp), **(env or {}))
        self.proc = subprocess.Popen([sys.executable, "-m", "harness", *map(str, args)],
                                     cwd=ROOT, env=environ, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, start_new_session=True)
        self.err: list[str] = []
        self.out: list[str] = []
        self._readers = [threading.Thread(target=self._read, args=(s, b), daemon=True)
                         for s, b in ((self.proc.stderr, self.err), (self.proc.stdout, self.out))]
        for reader in self._readers:
            reader.start()
        self.tree: list[psutil.Process] = []
        self.sent_at = time.monotonic()

    @staticmethod
    def _read(stream, into: list[str]) -> None:
        for line in stream:
            into.append(line)

    def wait_until(self, ready, what: str, timeout: float = 180) -> None:
        """Until ``ready(self)`` holds (polled every 50 ms); fails if the command ended."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"the command ended before {what}: "
                                     f"{''.join(self.err)[-2000:]}")
            if ready(self):
                return
            time.sleep(0.05)
        raise AssertionError(f"not {what} within {timeout} s")

    def cpu(self, *, workers: bool = False) -> float:
        """CPU seconds of the command's process (``workers``: of the busiest grandchild, a
        pool worker forked by the fork server, which itself spends seconds on its imports)."""
        me = psutil.Process(self.proc.pid)
        procs = ([g for c in me.children() for g in _children(c)] if workers else [me])
        times = []
        for p in procs:
            try:
                t = p.cpu_times()
                times.append(t.user + t.system)
            except psutil.NoSuchProcess:
                pass
        return max(times, default=0.0)

    def signal(self, signum: int) -> None:
        """SIGINT to the process group (Ctrl-C), any other signal to the process (kill)."""
        self.tree = [psutil.Process(self.proc.pid),
                     *psutil.Process(self.proc.pid).children(recursive=True)]
        self.sent_at = time.monotonic()
        if signum == signal.SIGINT:
            os.killpg(self.proc.pid, signum)
        else:
            self.proc.send_signal(signum)

    def finish(self, timeout: float = 120) -> Finished:
        try:
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        latency = time.monotonic() - self.sent_at
        for reader in self._readers:
            reader.join(timeout=10)
        _, alive = psutil.wait_procs(self.tree[1:], timeout=10)
        alive = [p for p in alive if _running(p)]
        return Finished(self.proc.returncode, "".join(self.out), "".join(self.err), alive,
                        sorted(p.name for p in self.tmp.iterdir()), latency)


def _children(p: psutil.Process) -> list[psutil.Process]:
    try:
        return p.children()
    except psutil.NoSuchProcess:
        return []


def _running(p: psutil.Process) -> bool:
    try:
        return p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def report(what: str, runs: list[Finished]) -> None:
    """One line for the test log: exit codes and the signal-to-exit latencies."""
    lat = sorted(r.latency for r in runs)
    print(f"\n[reliability] {what}: exit codes {sorted({r.code for r in runs})}, signal to exit "
          f"{lat[0]:.2f}-{lat[-1]:.2f} s (median {lat[len(lat) // 2]:.2f} s) over {len(runs)}")
