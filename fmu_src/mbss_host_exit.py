"""What an MBSS FMU does for the process that hosts it: a clean exit, a bounded ``sys.path``.

pythonfmu 0.7.0 and process exit
    Every pythonfmu binary keeps a static ``std::shared_ptr<PyState>`` and also resets it in a
    library destructor, ``finalizePythonInterpreter``.  When the library is still loaded at
    process exit (a script that never calls ``fmi2FreeInstance``, or a host that never unloads
    it), glibc runs the C++ static destructors (``__cxa_atexit``, which release the state) before
    the library destructors (``_dl_fini``), so the second release decrements a counter in freed
    memory; now and then the process then aborts in ``free()`` after all its work is done
    (PythonFMU #228).  Calling ``finalizePythonInterpreter`` once while Python is still
    alive makes both later releases no-ops.

    :func:`protect_host_exit` registers that call with :mod:`atexit`.  In a Python host (the
    interpreter is the host's) it does so for every FMU binary: the interpreter runs the atexit
    handlers at its own exit, before the C++ static destructors.  In a host that is not Python,
    the first pythonfmu binary instantiated started the interpreter, and its static destructor
    finalises it, which runs the atexit handlers: the call made then, for that binary only, nulls
    the pointer being released, so the later library destructor finds nothing to release (the
    other binaries' states are released before, by their own static destructors, out of reach).
    The library is found from the FMU's resources folder
    (``<fmu>/binaries/<platform>/<model identifier>.<ext>``) and opened with ``RTLD_NOLOAD`` at
    exit only, so the FMU never loads a library, never keeps one loaded, and leaves one the host
    already unloaded alone.

pythonfmu3 0.3.4 (the FMI 3.0 editions) keeps its state the same way, exports the same
    ``finalizePythonInterpreter`` and resets it in a library destructor too: the same call
    protects its binaries (``binaries/x86_64-linux/``).

Modules shared by name
    pythonfmu and pythonfmu3 import an FMU's script and its helper modules by their names into
    the host's interpreter, so every FMU loaded into one process uses the modules of the first
    one that imported them.  The FMI 2 and the FMI 3 edition of one build ship the same files
    (their scripts and front ends have names of their own), so they run side by side; an FMU of
    another build runs the first build's code.  :func:`foreign_modules` finds those modules, and
    the FMU logs a warning naming each module and both files (it runs, as before, but not
    silently; a refusal would also stop a process whose in-process copy of the sources is newer
    than its built FMUs, which is a test session's common case).

The packages of a virtual environment in a host that is not Python
    A non-Python host (``fmusim``, a C++ engine) starts the embedded interpreter of the
    libpython it loaded.  pythonfmu 0.7.0's interpreter takes its configuration from the first
    ``python3`` on ``PATH`` (a venv's brings the venv's site-packages); pythonfmu3 0.3.4's does
    not, so the FMI 3 editions imported numpy and scipy from the base installation although a
    venv was first on ``PATH``.  :func:`use_process_venv`, called by every edition script before
    it imports the model, puts that venv's site-packages ahead of the base ones: the venv named
    by ``VIRTUAL_ENV``, else the one of the first ``python3`` on ``PATH`` (a folder whose parent
    holds ``pyvenv.cfg``), if it is of the interpreter's Python version.  In a Python host, or in
    an interpreter that already runs a venv, it does nothing.

pythonfmu 0.7.0 and ``sys.path``
    Each ``fmi2Instantiate`` (and pythonfmu3's ``fmi3InstantiateCoSimulation``) inserts the
    FMU's resources folder at the front of ``sys.path`` again, so a host that instantiates an
    FMU many times grows it without bound (and every later import of a new module searches each
    copy).  :func:`drop_repeated_path` keeps the first copy.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import site
import sys
from pathlib import Path

__all__ = ["drop_repeated_path", "foreign_modules", "host_is_python", "library_path",
           "process_venv", "protect_host_exit", "use_process_venv"]

#: sys.platform prefix -> (binaries folders: FMI 2.0's, FMI 3.0's; library suffix)
_PLATFORMS = {"linux": (("linux64", "x86_64-linux"), ".so"),
              "darwin": (("darwin64", "x86_64-darwin"), ".dylib")}
_PROTECTED: set[str] = set()  # libraries whose release is registered in this process
_CHECKED: set[str] = set()  # resources folders whose modules were compared with those loaded
_LOADED: dict[tuple[str, str], bytes] = {}  # (module, file it was loaded from) -> its text


def host_is_python() -> bool:
    """True when the interpreter was started by a Python executable, i.e. the host is Python.

    ``sys.orig_argv`` holds the command line the Python executable was started with.  pythonfmu
    starts an embedded interpreter with a bare ``Py_Initialize()`` in a host that is not Python
    (a C or C++ program), and there it is empty.
    """
    return bool(getattr(sys, "orig_argv", None))


def library_path(resources: str | None, model_identifier: str) -> Path | None:
    """The FMU's own binary next to its resources folder, or None (unknown platform, no file)."""
    platform = next((v for k, v in _PLATFORMS.items() if sys.platform.startswith(k)), None)
    if not resources or platform is None:
        return None
    folders, suffix = platform
    binaries = Path(resources).resolve().parent / "binaries"
    paths = (binaries / folder / f"{model_identifier}{suffix}" for folder in folders)
    return next((path for path in paths if path.is_file()), None)


def protect_host_exit(resources: str | None, model_identifier: str) -> bool:
    """Register the early release of the FMU's binary at exit (once per file): in a Python host
    for every binary, in another host for the first one only (see the module's text).

    Returns True when a release is registered (now or before) for this FMU's binary.
    """
    path = library_path(resources, model_identifier)
    if path is None:
        return False
    key = str(path)
    if key in _PROTECTED:
        return True
    if _PROTECTED and not host_is_python():
        return False  # not the binary that started the interpreter
    _PROTECTED.add(key)
    atexit.register(release_library, key)
    return True


def release_library(path: str) -> bool:
    """Call ``finalizePythonInterpreter`` of the library at ``path`` if it is still loaded.

    Returns True when it was called.  Never loads a library, never raises (it runs at exit).
    """
    try:  # RTLD_NOLOAD: a handle only to a library that is loaded already
        dll = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
        finalize = dll.finalizePythonInterpreter
    except (OSError, AttributeError):
        return False  # unloaded by the host (its own destructor ran), or not a pythonfmu binary
    finalize.restype = None
    finalize()
    return True


def drop_repeated_path(resources: str | None) -> None:
    """Keep only the first copy of the resources folder in ``sys.path``."""
    if resources and sys.path.count(resources) > 1:
        first = sys.path.index(resources) + 1
        sys.path[first:] = [p for p in sys.path[first:] if p != resources]


def foreign_modules(resources: str | None) -> list[tuple[str, str, str]]:
    """The modules of the FMU's resources folder that this process has loaded from another file
    with other text: ``[(name, loaded file, own file)]`` (each folder is looked at once).

    The FMU's own helper modules are the ``*.py`` files at the top of ``resources``.  The text
    of a loaded module's file is kept when first seen (hosts such as ``fmpy.simulate_fmu``
    delete an FMU's folder after its run); a module whose file is gone unseen is not judged.
    """
    if not resources or resources in _CHECKED:
        return []
    _CHECKED.add(resources)
    found = []
    for path in sorted(Path(resources).glob("*.py")):
        loaded = getattr(sys.modules.get(path.stem), "__file__", None)
        if loaded is None:
            continue
        own = path.read_bytes()
        text = _LOADED.get((path.stem, loaded))
        if text is None:
            text = own if Path(loaded).resolve() == path.resolve() else _read(loaded)
            if text is None:
                continue
            _LOADED[(path.stem, loaded)] = text
        if text != own:
            found.append((path.stem, str(loaded), str(path)))
    return found


def _read(path: str) -> bytes | None:
    try:
        return Path(path).read_bytes()
    except OSError:
        return None


def process_venv(environ=None) -> Path | None:
    """The site-packages folder of the venv the process was started in, for an interpreter that
    a non-Python host started from a base installation; None when there is none to add (see
    the module's text).  A venv of another Python version is not used (its compiled packages
    would not load): None."""
    environ = os.environ if environ is None else environ
    if host_is_python() or sys.prefix != sys.base_prefix:
        return None
    root = environ.get("VIRTUAL_ENV") or _venv_on_path(environ.get("PATH", ""))
    if not root or not (Path(root) / "pyvenv.cfg").is_file():
        return None
    version = "{}.{}".format(*sys.version_info[:2])
    if _venv_version(Path(root) / "pyvenv.cfg") not in (None, version):
        return None
    folder = Path(root) / "lib" / f"python{version}" / "site-packages"
    return folder if folder.is_dir() else None


def use_process_venv() -> Path | None:
    """Put :func:`process_venv`'s site-packages (and what its ``.pth`` files add) ahead of the
    base site-packages in ``sys.path``; returns the folder added (None: nothing to do).  Never
    raises: an FMU's import must not fail over it."""
    try:
        folder = process_venv()
        if folder is None or str(folder) in sys.path:
            return None
        before = list(sys.path)
        site.addsitedir(str(folder))
        added = [p for p in sys.path if p not in before]
        rest = [p for p in sys.path if p not in added]
        first_site = next((k for k, p in enumerate(rest) if _is_site_packages(p)), len(rest))
        sys.path[:] = rest[:first_site] + added + rest[first_site:]
        return folder
    except Exception:  # noqa: BLE001 - the base packages, as before
        return None


def _venv_on_path(path: str) -> str | None:
    """The venv of the first ``python3`` on ``path``, or None (not a venv, or none found)."""
    for folder in path.split(os.pathsep):
        exe = Path(folder or ".") / "python3"
        if exe.is_file() and os.access(exe, os.X_OK):
            root = exe.parent.parent
            return str(root) if (root / "pyvenv.cfg").is_file() else None
    return None


def _venv_version(cfg: Path) -> str | None:
    """``major.minor`` of the venv's ``pyvenv.cfg`` (``version`` or ``version_info``)."""
    try:
        for line in cfg.read_text().splitlines():
            key, _, value = line.partition("=")
            if key.strip() in ("version", "version_info"):
                return ".".join(value.strip().split(".")[:2])
    except OSError:
        return None
    return None


def _is_site_packages(path: str) -> bool:
    return Path(path).name in ("site-packages", "dist-packages")
