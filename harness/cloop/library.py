"""The compiled loop's shared library: compiled from ``mbss_loop.c``, found, checked, loaded.

A plain C99 shared library called through ctypes (no new dependency; see docs/compiled-loop.md
for why not cffi). Where it comes from, the first that is there and was built from the shipped
source (its ``mbss_loop_source_hash()`` equals the hash of ``mbss_loop.c``: a library left by
another version of mbss is never used):

1. ``<FMU folder>/native/libmbss_loop.so``, written by the build step (``mbss build``,
   ``python build_fmu.py``: :func:`build_loop`);
2. ``<user data dir>/mbss/<version>/cloop/libmbss_loop-<hash>.so``, compiled there on first
   use (:func:`loop_library`).

The compiler is ``$CC`` or the first of ``cc``, ``gcc``, ``clang`` on PATH; with none (or if
it fails) :func:`loop_library` returns None and says so once, in one line on stderr, and the
harness runs its Python loop.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ..errors import FMUBuildError

__all__ = ["SOURCE", "LoopLibrary", "build_loop", "compile_loop", "compiler", "library_name",
           "loop_library", "source_hash"]

#: The C source of the loop (package data).
SOURCE = Path(__file__).with_name("mbss_loop.c")

#: Flags of every build: C99, no floating-point contraction (t0 + k h must be Python's double).
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden")

_LOADED: dict[str, LoopLibrary | None] = {}  # key: str(fmu folder) -> the library (or None)
_NOTICES: set[str] = set()


def source_hash() -> str:
    """The first 16 hex digits of the SHA-256 of ``mbss_loop.c``."""
    return hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]


def library_name(tag: str = "") -> str:
    """``libmbss_loop<tag>.so`` (``.dylib`` on macOS, ``.dll`` on Windows)."""
    suffix = {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")
    return f"libmbss_loop{tag}{suffix}"


def compiler() -> list[str] | None:
    """The C compiler command (``$CC`` split like a shell word list), or None."""
    given = os.environ.get("CC", "").strip()
    if given:
        words = shlex.split(given)
        return words if shutil.which(words[0]) else None
    for name in ("cc", "gcc", "clang"):
        if (path := shutil.which(name)) is not None:
            return [path]
    return None


def compile_loop(dest: Path) -> Path:
    """Compile ``mbss_loop.c`` into the file ``dest`` (atomically: a complete file or none).

    Raises
    ------
    FMUBuildError
        No C compiler was found, or it failed (its first lines of output in the message).
    """
    cc = compiler()
    if cc is None:
        raise FMUBuildError("the compiled loop: no C compiler found ($CC, cc, gcc or clang); "
                            "expected one on PATH")
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", dir=dest.parent)
    os.close(fd)
    try:
        proc = subprocess.run([*cc, *CFLAGS, f'-DMBSS_LOOP_HASH="{source_hash()}"', str(SOURCE),
                               "-o", tmp, "-lm"], capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            lines = (proc.stderr or proc.stdout).strip().splitlines()[:3]
            raise FMUBuildError(f"the compiled loop: {cc[0]} failed (exit {proc.returncode}): "
                                f"{' | '.join(lines)}")
        os.replace(tmp, dest)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return dest


def build_loop(fmu_dir: str | Path, log=print) -> Path | None:
    """The build step's hook: ``<fmu_dir>/native/libmbss_loop.so``; None (and one line said)
    where no C compiler is found, so that the build of the FMUs goes on."""
    dest = Path(fmu_dir) / "native" / library_name()
    if compiler() is None:
        log("the compiled loop: no C compiler found ($CC, cc, gcc or clang); mbss runs its "
            "Python loop")
        return None
    compile_loop(dest)
    log(f"the compiled loop: {dest}")
    return dest


class LoopLibrary:
    """The loaded library: ``run`` (GIL released during the call) and ``run_holding_gil``
    (for FMUs that run Python themselves: they would take it right back at every call)."""

    def __init__(self, path: Path):
        self.path = path
        self._cdll = ctypes.CDLL(str(path))
        self._pydll = ctypes.PyDLL(str(path), handle=self._cdll._handle)
        for lib in (self._cdll, self._pydll):
            lib.mbss_run_loop.restype = ctypes.c_int
            lib.mbss_run_loop.argtypes = (ctypes.c_void_p,)
        self.run = self._cdll.mbss_run_loop
        self.run_holding_gil = self._pydll.mbss_run_loop

    def describe(self) -> dict:
        """``abi``, ``sizeof_run``, ``sizeof_side``, ``source_hash`` as the library says."""
        lib = self._cdll
        lib.mbss_loop_source_hash.restype = ctypes.c_char_p
        lib.mbss_loop_sizeof_run.restype = lib.mbss_loop_sizeof_side.restype = ctypes.c_size_t
        return {"abi": lib.mbss_loop_abi(), "sizeof_run": lib.mbss_loop_sizeof_run(),
                "sizeof_side": lib.mbss_loop_sizeof_side(),
                "source_hash": lib.mbss_loop_source_hash().decode()}

    def run_loop(self, lp, *, jacobi: bool) -> tuple[int, str, str]:
        """:func:`harness.loop.run_loop` of ``lp`` in this library
        (:func:`harness.cloop.call.run_compiled`)."""
        from .call import run_compiled

        return run_compiled(lp, jacobi=jacobi, library=self)


def _user_dir() -> Path:
    from platformdirs import user_data_path

    from ..version import package_version

    return user_data_path("mbss", appauthor=False, version=package_version()) / "cloop"


def _usable(path: Path) -> LoopLibrary | None:
    """The library at ``path`` if it exists and was built from the shipped source, else None."""
    from .call import layout_matches

    if not path.is_file():
        return None
    try:
        lib = LoopLibrary(path)
    except OSError:
        return None
    info = lib.describe()
    return lib if info["source_hash"] == source_hash() and layout_matches(info) else None


def _notice(text: str) -> None:
    if text not in _NOTICES:
        _NOTICES.add(text)
        print(f"mbss: {text}", file=sys.stderr)


def loop_library(fmu_dir: str | Path | None = None) -> LoopLibrary | None:
    """The compiled loop, loaded (once per process and FMU folder); None where it cannot be
    built here (said once, in one line on stderr)."""
    key = str(fmu_dir)
    if key in _LOADED:
        return _LOADED[key]
    candidates = [Path(fmu_dir) / "native" / library_name()] if fmu_dir is not None else []
    cached = _user_dir() / library_name(f"-{source_hash()}")
    lib = next((found for p in (*candidates, cached) if (found := _usable(p))), None)
    if lib is None:
        try:
            lib = _usable(compile_loop(cached))
        except (FMUBuildError, OSError) as exc:
            _notice(f"{exc}; the Python loop is used")
        else:
            if lib is None:
                _notice(f"the compiled loop built at {cached} does not match its source; the "
                        "Python loop is used")
    _LOADED[key] = lib
    return lib
