"""One writer per output folder: ``DIR/.mbss.lock``, held with ``flock`` while a command writes.

The file says who holds it (command, process id, host, since when) so that a refusal can name
the owner. The lock itself is the kernel's ``flock`` on that file: it ends with the process
that took it, however that process ends (a crash or SIGKILL included), so a lock file left
behind by a dead process is stale by construction and the next writer simply takes it over.
A process may take the lock of a folder it holds already (nested writers of one command).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from .errors import FolderInUseError

__all__ = ["LOCK_NAME", "hold"]

LOCK_NAME = ".mbss.lock"
_HELD: dict[Path, int] = {}  # folder -> nesting depth, in this process


def _owner_text(path: Path) -> str:
    try:
        owner = json.loads(path.read_text(encoding="utf-8"))
        return (f"{owner.get('command', 'mbss')} (pid {owner.get('pid', '?')} on "
                f"{owner.get('host', '?')}, since {owner.get('since', '?')})")
    except (OSError, ValueError, AttributeError):
        return "another mbss process"


@contextlib.contextmanager
def hold(folder, command: str):
    """Hold ``folder``'s lock (creating the folder) for the ``with`` block.

    Raises
    ------
    FolderInUseError
        Another live process holds it: the message names that process and what to do.
    """
    folder = Path(folder).resolve()
    if folder in _HELD:
        _HELD[folder] += 1
        try:
            yield folder
        finally:
            _HELD[folder] -= 1
        return
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    fd = _take(path)
    try:
        owner = {"command": command, "pid": os.getpid(), "host": socket.gethostname(),
                 "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "argv": sys.argv[1:]}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(owner) + "\n").encode(), 0)
        _HELD[folder] = 1
        try:
            yield folder
        finally:
            del _HELD[folder]
            with contextlib.suppress(OSError):
                path.unlink()  # while still locked; a waiter that opened it re-checks (_take)
    finally:
        os.close(fd)


def _take(path: Path) -> int:
    """An open descriptor of ``path`` holding its flock; refuses if a live process holds it.

    A lock file can be unlinked by its holder between another process's open and flock: the
    lock taken is then on a file no longer at ``path``, so it is dropped and taken again."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderInUseError(
                f"{path.parent}: in use by {_owner_text(path)}; wait for it to finish or write "
                "into another folder (-o DIR)") from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)
