"""pythonfmu 0.7.0 and process exit: every loaded pythonfmu library released while Python lives.

Every pythonfmu binary keeps a static std::shared_ptr<PyState> and also resets it in a library
destructor, finalizePythonInterpreter. At process exit glibc runs the C++ static destructors
(__cxa_atexit, which release the PyState) *before* the library destructors (_dl_fini), so the
second release decrements a counter in freed memory: valgrind shows the invalid access, and
now and then the process aborts in free() ("corrupted double-linked list", PythonFMU #228)
after all its work is done -- an exit code 134 that would fail CI at random. Resetting the
pointer once, while Python is still alive, makes both later releases no-ops. The PyState
destructor does nothing when Python was already running (our case: the host is Python), so
calling finalizePythonInterpreter from an atexit handler is harmless.
The FMUs register that call themselves since (fmu_src/mbss_host_exit.py); this guard stays for
FMUs built before, and for pythonfmu binaries of other FMUs loaded in the same process.
"""

from __future__ import annotations

import os

__all__ = ["install_exit_guard", "release_pythonfmu_libraries", "track_library"]

_TRACKED_LIBRARIES: list = []
_GUARD_INSTALLED = False


def track_library(dll) -> None:
    """Remember a loaded FMU library (a ctypes CDLL) for :func:`release_pythonfmu_libraries`."""
    if getattr(dll, "_name", None) and dll not in _TRACKED_LIBRARIES:
        _TRACKED_LIBRARIES.append(dll)


def release_pythonfmu_libraries() -> list[str]:
    """Call finalizePythonInterpreter of every loaded pythonfmu library; returns their paths.

    Covers the libraries passed to :func:`track_library` and, on Linux, every ``*.so`` under
    a ``binaries/`` folder mapped into the process (FMUs loaded by other code). Libraries
    that are not pythonfmu binaries (no such symbol) are left alone.
    """
    import ctypes

    paths = {dll._name for dll in _TRACKED_LIBRARIES}
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                parts = line.split(maxsplit=5)
                path = parts[5].strip().removesuffix(" (deleted)") if len(parts) == 6 else ""
                if path.endswith(".so") and "/binaries/" in path:
                    paths.add(path)
    except OSError:
        pass  # not Linux: only the tracked libraries
    released = []
    for path in sorted(paths):
        try:  # RTLD_NOLOAD: only a library that is still loaded, never load one
            dll = ctypes.CDLL(path, mode=getattr(os, "RTLD_NOLOAD", 0) | os.RTLD_LAZY)
        except OSError:
            continue
        finalize = getattr(dll, "finalizePythonInterpreter", None)
        if finalize is not None:
            finalize.restype = None
            finalize()
            released.append(path)
    return released


def install_exit_guard() -> None:
    """Register :func:`release_pythonfmu_libraries` to run at interpreter exit (once)."""
    global _GUARD_INSTALLED
    if not _GUARD_INSTALLED:
        import atexit

        atexit.register(release_pythonfmu_libraries)
        _GUARD_INSTALLED = True
