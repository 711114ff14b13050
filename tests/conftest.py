"""Shared fixtures: the FMU sources on sys.path for in-process slaves, and the built FMUs."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FMU_SRC = ROOT / "fmu_src"
if str(FMU_SRC) not in sys.path:
    # the FMU scripts import their shared modules by top-level name, as inside the FMU
    sys.path.insert(0, str(FMU_SRC))
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
# The tests import the clone's top-level packages (harness, reference, fmu_src), which an install
# names mbss, mbss.reference and mbss.fmu_src: the Python processes they start find them too.
_PATH = os.environ.get("PYTHONPATH", "")
if str(ROOT) not in _PATH.split(os.pathsep):
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), _PATH) if p)

# pythonfmu 0.7.0 binaries still loaded at process exit release their PyState twice and abort
# the process in about one run in five, after every test has passed (see harness.exit_guard).
from harness.exit_guard import install_exit_guard  # noqa: E402

install_exit_guard()


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory) -> dict[str, Path]:
    """``{model identifier: path}`` of every FMU of the registry (FMI 2.0, pythonfmu), built
    once per test session with the other editions beside them.

    With ``MBSS_FMU_DIR`` set, the FMUs already in that folder are used instead.
    """
    from harness.build_cli import build_requested
    from harness.registry import FMU_NAMES
    from tests import native_support

    given = os.environ.get("MBSS_FMU_DIR")
    if given:
        paths = {name: Path(given) / f"{name}.fmu" for name in FMU_NAMES}
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            pytest.fail(f"MBSS_FMU_DIR={given} lacks {missing}; run mbss build --dest {given}")
        return paths
    folder = tmp_path_factory.mktemp("fmus")
    # every edition: the pythonfmu ones, and the native ones and the compiled loop where a C
    # compiler is found (their tests skip, saying why, where none is)
    built = build_requested(folder, edition="all", log=lambda _line: None)
    native_support.remember(folder)
    return built["python"][2]


@pytest.fixture(scope="session")
def fmu_dir(built_fmus) -> Path:
    """The folder holding the five built FMUs."""
    return next(iter(built_fmus.values())).parent


@pytest.fixture(scope="session")
def harness_run(fmu_dir):
    """``harness_run(name, algorithm=None)``: the SimulationResult of a shipped scenario.

    Each (scenario, algorithm) is simulated once per session and shared by every test that
    asks for it (a 50 s run at 1 ms takes a second or two).
    """
    from harness.scenario import load_scenario
    from harness.session import simulate

    cache = {}

    def run(name: str, algorithm: str | None = None):
        scenario = load_scenario(name).with_overrides(algorithm=algorithm)
        key = (name, scenario.algorithm)
        if key not in cache:
            cache[key] = simulate(scenario, fmu_dir=fmu_dir)
        return cache[key]

    return run
