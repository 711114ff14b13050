"""Atomic file output: a file appears complete or not at all.

The one implementation in the project: the reference generator writes its files with it, and
the harness (:func:`harness.result.atomic_output`) wraps it for traces, figures, reports and SSP
packages. It lives in reference/ because reference/ is the lowest layer: the harness may import
it, while reference/ imports nothing from harness/ or fmu_src/.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_output"]


@contextlib.contextmanager
def atomic_output(path: str | Path, *, mode: int | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it onto ``path``.

    The final file appears complete or not at all (``os.replace`` is atomic on one file
    system); on an exception the temporary file is removed. The folder is created if missing.

    Parameters
    ----------
    path : str or Path
        The file to write.
    mode : int, optional
        Permission bits of the final file. Default: those of any file the user creates,
        ``0o666`` less the process's umask (``mkstemp`` creates the temporary file 0600, which
        would otherwise end up on the final file).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _default_mode() if mode is None else mode)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _default_mode() -> int:
    """``0o666 & ~umask``: the mode ``open(path, "w")`` would give a new file."""
    # The umask can only be read by setting it; it is put back at once.
    umask = os.umask(0o077)
    os.umask(umask)
    return 0o666 & ~umask
