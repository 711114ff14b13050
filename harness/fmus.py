"""Where the built FMUs live, and building them when they are missing.

The FMU folder is the same for every command (run, check, report, ssp, sweep, bench): the first
of

1. an explicit folder (``--fmu-dir DIR``, the ``fmu_dir`` argument);
2. the environment variable ``MBSS_FMU_DIR``;
3. ``dist/`` of the repository when mbss runs from a clone (:func:`clone_root`);
4. the per-user data folder of an installed mbss (:func:`user_fmu_dir`, e.g.
   ``~/.local/share/mbss/<version>/fmus`` on Linux, or under ``$XDG_DATA_HOME``).

FMU files are named after their model identifier: ``<dir>/<Name>.fmu``, and their FMI 3.0
editions ``<dir>/fmi3/<Name>.fmu`` (:data:`FMI_FOLDERS`); the native (C) editions are in
``<dir>/native/`` the same way (:data:`EDITION_FOLDERS`: ``native/<Name>.fmu``,
``native/fmi3/<Name>.fmu``). A missing FMU is built into that
folder on first use (:func:`ensure_fmus`), so an installed mbss never writes into its own
site-packages.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path

from .errors import (
    FMUBuildError,
    FMUFileError,
    FMUNotFoundError,
    ScenarioValueError,
    nearest,
)
from .exit_guard import install_exit_guard, release_pythonfmu_libraries, track_library
from .paths import input_kind, output_dir
from .registry import FMU_NAMES
from .version import package_version

__all__ = [
    "FMU_DIR_HELP",
    "FMU_DIR_LOOKUP",
    "FMU_NAMES",
    "BUILD_HINTS",
    "EDITION_FOLDERS",
    "FMI_FOLDERS",
    "REPO_ROOT",
    "clone_root",
    "default_fmu_dir",
    "ensure_fmus",
    "fmu_path",
    "install_exit_guard",
    "missing_fmus",
    "package_version",
    "release_pythonfmu_libraries",
    "resolve_fmu_dir",
    "track_library",
    "user_fmu_dir",
]

#: The folder above the package: the repository in a clone, site-packages when installed.
REPO_ROOT = Path(__file__).resolve().parents[1]
#: The lookup order in words, for help texts; ``FMU_DIR_HELP`` is that of every ``--fmu-dir``.
FMU_DIR_LOOKUP = ("$MBSS_FMU_DIR, else dist/ of the repository clone, else the per-user data "
                  "folder of an installed mbss")
FMU_DIR_HELP = f"FMU folder (default: {FMU_DIR_LOOKUP})"
#: Where the FMUs of each FMI version are, relative to the FMU folder.
FMI_FOLDERS = {2: ".", 3: "fmi3"}
#: Where the FMUs of each edition are, relative to the FMU folder (then :data:`FMI_FOLDERS`).
EDITION_FOLDERS = {"python": ".", "native": "native"}
#: How to build the FMUs of each FMI version into a folder DIR (for "no FMU file" messages).
BUILD_HINTS = {2: "`mbss build --dest DIR`",
               3: "`mbss build --dest DIR` (FMI 3.0 editions only: --fmi-version 3)"}
_EDITION_HINT = {"python": "", "native": " (native editions only: --edition native)"}


def clone_root() -> Path | None:
    """The repository when mbss runs from a clone, else None.

    A clone is recognised by the folder above the package holding ``build_fmu.py`` and
    ``pyproject.toml``, outside any ``site-packages``/``dist-packages`` folder.
    """
    installed = {"site-packages", "dist-packages"} & set(REPO_ROOT.parts)
    markers = all((REPO_ROOT / f).is_file() for f in ("build_fmu.py", "pyproject.toml"))
    return REPO_ROOT if markers and not installed else None


def user_fmu_dir() -> Path:
    """The FMU folder of an installed mbss: ``<user data dir>/mbss/<version>/fmus``.

    One folder per version, so FMUs built by an older mbss are never picked up by a newer one.
    """
    from platformdirs import user_data_path

    return user_data_path("mbss", appauthor=False, version=package_version()) / "fmus"


def default_fmu_dir() -> Path:
    """``$MBSS_FMU_DIR`` if set, else ``<clone>/dist`` in a clone, else :func:`user_fmu_dir`."""
    given = os.environ.get("MBSS_FMU_DIR")
    if given:
        return Path(given)
    root = clone_root()
    return root / "dist" if root is not None else user_fmu_dir()


def resolve_fmu_dir(fmu_dir: str | Path | None) -> Path:
    """The explicit folder if given, else :func:`default_fmu_dir` (the module's lookup order).

    Raises :class:`~harness.errors.OutputError` if it exists and is not a folder (a file given
    as ``--fmu-dir`` or ``$MBSS_FMU_DIR``), before anything is looked for or built there.
    """
    folder = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    return output_dir(folder, "--fmu-dir" if fmu_dir is not None else "MBSS_FMU_DIR"
                      if os.environ.get("MBSS_FMU_DIR") else "the FMU folder")


def fmu_path(
    name: str,
    *,
    fmu_dir: str | Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
    fmi_version: int = 2,
    edition: str = "python",
) -> Path:
    """Path of the FMU ``name`` (a model identifier, or a path ending in ``.fmu``).

    Parameters
    ----------
    name : str
        Model identifier such as ``"MaglevPlant"``, or a path to an ``.fmu`` file.
    fmu_dir : path, optional
        Folder to look in (default: :func:`resolve_fmu_dir`'s lookup order).
    fmu_paths : mapping, optional
        ``{model identifier: path}`` that takes precedence over ``fmu_dir``
        (e.g. what :func:`harness.build.build_all` returns).
    fmi_version : int
        2 (``<dir>/<Name>.fmu``) or 3 (``<dir>/fmi3/<Name>.fmu``, the FMI 3.0 edition).
    edition : str
        "python" (the pythonfmu editions) or "native" (``<dir>/native/...``).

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
        path = _version_dir(resolve_fmu_dir(fmu_dir), fmi_version, edition) / f"{name}.fmu"
    kind = input_kind(path)
    if kind == "":
        return path
    if kind:  # a folder or a FIFO named NAME.fmu: named for what it is, never opened
        where = "" if str(path) == name else f"{path} "
        raise FMUFileError(f"{name}: {where}is {kind}; expected an FMU file (a zip archive)")
    folder = path.parent
    present = sorted(p.stem for p in folder.glob("*.fmu")) if folder.is_dir() else []
    hint = nearest(name, list(FMU_NAMES) + present)
    if name not in FMU_NAMES and not name.endswith(".fmu"):
        expected = f"expected one of {', '.join(FMU_NAMES)}"
    else:
        expected = f"build it with {BUILD_HINTS[fmi_version]}{_EDITION_HINT[edition]}"
    held = f"{folder} holds {', '.join(present)}" if present else f"{folder} holds no FMUs"
    raise FMUNotFoundError(f"{name}: no FMU file {path}{hint} ({held}; {expected})")


def _version_dir(folder: Path, fmi_version: int, edition: str = "python") -> Path:
    """The folder of the FMUs of ``fmi_version`` and ``edition`` in the FMU folder
    (:data:`EDITION_FOLDERS`, :data:`FMI_FOLDERS`)."""
    if fmi_version not in FMI_FOLDERS:
        raise ScenarioValueError(f"fmi_version: expected one of "
                                 f"{', '.join(map(str, FMI_FOLDERS))}, got {fmi_version!r}")
    if edition not in EDITION_FOLDERS:
        raise ScenarioValueError(f"edition: expected one of {', '.join(EDITION_FOLDERS)}, got "
                                 f"{edition!r}")
    return folder / EDITION_FOLDERS[edition] / FMI_FOLDERS[fmi_version]


def missing_fmus(fmu_dir: str | Path | None, names: Iterable[str] = FMU_NAMES, *,
                 fmi_version: int = 2, edition: str = "python") -> list[str]:
    """The model identifiers among ``names`` that have no ``<dir>/<Name>.fmu`` (FMI 3:
    ``<dir>/fmi3/<Name>.fmu``; native: under ``<dir>/native/``)."""
    folder = _version_dir(resolve_fmu_dir(fmu_dir), fmi_version, edition)
    return [n for n in names if not (folder / f"{n}.fmu").is_file()]


def ensure_fmus(
    fmu_dir: str | Path | None = None,
    *,
    names: Iterable[str] = FMU_NAMES,
    log=None,
    fmi_version: int = 2,
    edition: str = "python",
) -> Path:
    """Make sure the named FMUs exist in the folder; build all of them there if any is missing.

    Parameters
    ----------
    fmu_dir : path, optional
        Folder (default: :func:`resolve_fmu_dir`'s lookup order).
    names : iterable of str
        The FMUs needed; only names of the registry (:data:`FMU_NAMES`) trigger a build.
    log : callable, optional
        ``log(message)`` told about a build in one line (the CLI passes a printer to stderr).
    fmi_version, edition : int, str
        What is needed: FMI 2 or 3 (``<dir>/fmi3/``), "python" (pythonfmu) or "native" (the C
        editions, ``<dir>/native/``); a build makes both FMI versions of that edition.

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    FMUBuildError
        The build failed.
    """
    folder = resolve_fmu_dir(fmu_dir)
    missing = missing_fmus(folder, [n for n in names if n in FMU_NAMES], fmi_version=fmi_version,
                           edition=edition)
    if not missing:
        return folder
    if log is not None:
        log(f"FMUs missing in {folder} ({', '.join(missing)}): building them (mbss build"
            f"{' --edition native' if edition == 'native' else ''})")
    try:
        if edition == "native":
            from .native_build import build_native

            build_native(folder)  # both FMI versions
        else:
            _import_build_fmu().build_all(dest=folder)  # both FMI versions
    except Exception as exc:  # a failed build is reported, whatever raised it
        raise FMUBuildError(f"mbss build: building into {folder} failed: {exc}") from exc
    return folder


def _import_build_fmu():
    """The build code, :mod:`harness.build` (imported on first use: it pulls in pythonfmu)."""
    from . import build

    return build
