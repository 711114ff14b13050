"""The compiled loop on the native edition of the FMUs (``<FMU folder>/native/``, FMI 2.0, and
``native/fmi3/``, FMI 3.0): bit for bit the Python loop on every shipped scenario, both
algorithms, both FMI versions; and the default engine there is the compiled one. Skipped, with
the reason, where the native edition is not built."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_cloop import ALGORITHMS, assert_same, both

from harness.scenario import load_scenario, scenario_names
from harness.session import Session


def native_paths(fmu_dir, scenario) -> dict[str, Path]:
    """``{model identifier: native .fmu}`` of the scenario's FMI version; skips if missing."""
    folder = Path(fmu_dir) / "native" / ("fmi3" if scenario.fmi_version == 3 else "")
    paths = {fmu: folder / f"{fmu}.fmu" for fmu in (scenario.plant.fmu, scenario.controller.fmu)}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        pytest.skip(f"the native edition is not built: no {', '.join(missing)} "
                    "(mbss build --edition native)")
    return paths


def compare(name: str, fmi_version: int, fmu_dir, **settings) -> None:
    scenario = load_scenario(name).with_overrides(fmi_version=fmi_version)
    with Session(scenario, fmu_paths=native_paths(fmu_dir, scenario)) as session:
        assert session.engine == "compiled"  # the default on native FMUs
        for algorithm in ALGORITHMS:
            assert_same(*both(session, algorithm=algorithm, **settings))


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", (2, 3))
@pytest.mark.parametrize("name", scenario_names())
def test_every_shipped_scenario_on_native_fmus(name, fmi_version, fmu_dir):
    compare(name, fmi_version, fmu_dir)


@pytest.mark.parametrize("fmi_version", (2, 3))
def test_every_shipped_scenario_on_native_fmus_first_steps(fmi_version, fmu_dir):
    for name in scenario_names():
        scenario = load_scenario(name)
        compare(name, fmi_version, fmu_dir, stop_time=scenario.start_time + 300 * scenario.step)
