"""One scenario, one run: :func:`simulate`, the harness's entry point for a single co-simulation.

A thin wrapper over :class:`harness.session.Session` (load and instantiate both FMUs, run once,
free them). The semantics of a run (harness/CONTRACT.md, "Sampled-data semantics of the
harness") are implemented in :mod:`harness.loop`; parameter and connection checks in
:mod:`harness.wiring`; the FMU instances and their logs in :mod:`harness.instance`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from pathlib import Path

from harness.result import SimulationResult
from harness.scenario import Scenario
from harness.session import Session

__all__ = ["simulate"]


def simulate(
    scenario: Scenario,
    *,
    fmu_dir: str | Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
    engine: str | None = None,
) -> SimulationResult:
    """Co-simulate the scenario's plant and controller FMUs on the fixed communication grid.

    Parameters
    ----------
    scenario : Scenario
        What to run (see :func:`harness.scenario.load_scenario`).
    fmu_dir : path, optional
        Folder with ``<Name>.fmu`` (default ``$MBSS_FMU_DIR`` or ``<repo>/dist``).
    fmu_paths : mapping, optional
        ``{model identifier: path}``, taking precedence over ``fmu_dir``.
    engine : str, optional
        The stepping loop, ``"auto"`` (default, or ``$MBSS_ENGINE``), ``"compiled"`` or
        ``"python"``: the same trace bit for bit (:mod:`harness.cloop`).

    Returns
    -------
    SimulationResult
        The trace, ``N + 1`` rows for a complete run; status ``ok``, ``bound``, ``contact``
        or ``error`` (an FMU failure or a non-finite value: the trace up to that point).
        ``wall_time`` includes reading, loading, instantiating and freeing the FMUs.

    Raises
    ------
    ConfigurationError
        (subclasses of) for a missing FMU file, an unknown parameter or connection endpoint,
        or a value of the wrong type; nothing is instantiated then.
    """
    t_start = time.perf_counter()
    with Session(scenario, fmu_dir=fmu_dir, fmu_paths=fmu_paths, engine=engine) as session:
        result = session.run()
    return dataclasses.replace(result, wall_time=time.perf_counter() - t_start)
