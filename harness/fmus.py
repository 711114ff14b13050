"""Where the built FMUs live, and building them when they are missing.

The FMU folder is, in this order: an explicit argument (``--fmu-dir``), the environment
variable ``MBSS_FMU_DIR``, or ``<repo>/dist``. FMU files are named after their model
identifier: ``<dir>/<Name>.fmu``.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

from harness.errors import FMUBuildError, FMUNotFoundError, nearest

__all__ = [
    "FMU_NAMES",
    "REPO_ROOT",
    "default_fmu_dir",
    "ensure_fmus",
    "fmu_path",
    "missing_fmus",
    "resolve_fmu_dir",
]

REPO_ROOT = Path(__file__).resolve().parents[1]
#: The five model identifiers of spec/CONTRACT.md (build_fmu.py builds exactly these).
FMU_NAMES = (
    "MaglevPlant",
    "MaglevLinearPlant",
    "MaglevStateFeedback",
    "MaglevObserverController",
    "MaglevLQR",
)


def default_fmu_dir() -> Path:
    """``$MBSS_FMU_DIR`` if set, else ``<repo>/dist``."""
    given = os.environ.get("MBSS_FMU_DIR")
    return Path(given) if given else REPO_ROOT / "dist"


def resolve_fmu_dir(fmu_dir: str | Path | None) -> Path:
    """The explicit folder if given, else :func:`default_fmu_dir`."""
    return Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()


def fmu_path(
    name: str,
    *,
    fmu_dir: str | Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
) -> Path:
    """Path of the FMU ``name`` (a model identifier, or a path ending in ``.fmu``).

    Parameters
    ----------
    name : str
        Model identifier such as ``"MaglevPlant"``, or a path to an ``.fmu`` file.
    fmu_dir : path, optional
        Folder to look in (default: :func:`default_fmu_dir`).
    fmu_paths : mapping, optional
        ``{model identifier: path}`` that takes precedence over ``fmu_dir``
        (e.g. what ``build_fmu.build_all`` returns).

    Raises
    ------
    FMUNotFoundError
        The file does not exist; the message lists what the folder holds.
    """
    if fmu_paths and name in fmu_paths:
        path = Path(fmu_paths[name])
    elif name.endswith(".fmu"):
        path = Path(name)
    else:
        path = resolve_fmu_dir(fmu_dir) / f"{name}.fmu"
    if path.is_file():
        return path
    folder = path.parent
    present = sorted(p.stem for p in folder.glob("*.fmu")) if folder.is_dir() else []
    hint = nearest(name, list(FMU_NAMES) + present)
    if name not in FMU_NAMES and not name.endswith(".fmu"):
        expected = f"expected one of {', '.join(FMU_NAMES)}"
    else:
        expected = "build it with `python build_fmu.py --dest DIR`"
    held = f"{folder} holds {', '.join(present)}" if present else f"{folder} holds no FMUs"
    raise FMUNotFoundError(f"{name}: no FMU file {path}{hint} ({held}; {expected})")


def missing_fmus(fmu_dir: str | Path | None, names: Iterable[str] = FMU_NAMES) -> list[str]:
    """The model identifiers among ``names`` that have no ``<dir>/<Name>.fmu``."""
    folder = resolve_fmu_dir(fmu_dir)
    return [n for n in names if not (folder / f"{n}.fmu").is_file()]


def ensure_fmus(
    fmu_dir: str | Path | None = None,
    *,
    names: Iterable[str] = FMU_NAMES,
    log=None,
) -> Path:
    """Make sure the named FMUs exist in the folder; build all five there if any is missing.

    Parameters
    ----------
    fmu_dir : path, optional
        Folder (default: :func:`default_fmu_dir`).
    names : iterable of str
        The FMUs needed; only names among the five buildable ones trigger a build.
    log : callable, optional
        ``log(message)`` told about a build (the CLI passes a printer to stderr).

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    FMUBuildError
        build_fmu.py is not available or the build failed.
    """
    folder = resolve_fmu_dir(fmu_dir)
    missing = missing_fmus(folder, [n for n in names if n in FMU_NAMES])
    if not missing:
        return folder
    if log is not None:
        log(f"FMUs missing in {folder} ({', '.join(missing)}): building them with build_fmu.py")
    build_fmu = _import_build_fmu()
    try:
        build_fmu.build_all(dest=folder)
    except Exception as exc:  # a failed build is reported, whatever raised it
        raise FMUBuildError(f"build_fmu.build_all: building into {folder} failed: {exc}") from exc
    return folder


def _import_build_fmu():
    script = REPO_ROOT / "build_fmu.py"
    if "build_fmu" in sys.modules:
        return sys.modules["build_fmu"]
    if not script.is_file():
        raise FMUBuildError(
            f"build_fmu.py: not found at {script} (the FMUs can only be built from the repository)"
        )
    spec = importlib.util.spec_from_file_location("build_fmu", script)
    module = importlib.util.module_from_spec(spec)
    sys.modules["build_fmu"] = module
    spec.loader.exec_module(module)
    return module
