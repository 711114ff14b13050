"""What the native-edition tests share: the built native FMUs (once per test session).

``native_fmu_dir(tmp_path_factory)`` is an FMU folder holding the native editions in
``native/`` and ``native/fmi3/`` and the pythonfmu editions beside them (what the comparisons
need): ``$MBSS_FMU_DIR`` when it holds them all (built there by ``mbss build``), else a fresh
build into a temporary folder. Without a C compiler every native test skips, saying why.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from harness.native_build import find_compiler
from harness.registry import FMU_NAMES

_BUILT: dict[str, Path] = {}


def require_compiler() -> str:
    cc = find_compiler()
    if cc is None:
        pytest.skip("no C compiler ($CC, cc, gcc, clang): the native editions cannot be built")
    return cc


def native_paths(folder: Path, version: int) -> dict[str, Path]:
    sub = "native" if version == 2 else "native/fmi3"
    return {name: folder / sub / f"{name}.fmu" for name in FMU_NAMES}


def _complete(folder: Path) -> bool:
    return all(p.is_file() for v in (2, 3) for p in native_paths(folder, v).values()) and all(
        (folder / f).is_file() for n in FMU_NAMES for f in (f"{n}.fmu", f"fmi3/{n}.fmu"))


def remember(folder: Path) -> None:
    """The session's FMU folder (tests/conftest.py): used here when it holds every edition."""
    if find_compiler() is not None and _complete(folder):
        _BUILT["dir"] = folder


def native_fmu_dir(tmp_path_factory) -> Path:
    """The FMU folder with both editions of every FMU in both FMI versions (see the module)."""
    require_compiler()
    if "dir" in _BUILT:
        return _BUILT["dir"]
    given = os.environ.get("MBSS_FMU_DIR")
    if given and _complete(Path(given)):
        _BUILT["dir"] = Path(given)
        return _BUILT["dir"]
    from harness.build_cli import build_requested

    folder = tmp_path_factory.mktemp("native_fmus")
    if given and all((Path(given) / f"{n}.fmu").is_file() for n in FMU_NAMES):
        for sub in ("", "fmi3"):  # the pythonfmu editions of the given folder, as they are
            (folder / sub).mkdir(exist_ok=True)
            for name in FMU_NAMES:
                shutil.copyfile(Path(given) / sub / f"{name}.fmu", folder / sub / f"{name}.fmu")
        build_requested(folder, edition="native", log=lambda _line: None)
    else:
        build_requested(folder, edition="all", log=lambda _line: None)
    _BUILT["dir"] = folder
    return folder
