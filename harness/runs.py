"""One scenario run with overrides, as the commands and the report do it.

:func:`run_session` opens a :class:`harness.session.Session` on a scenario, runs it once with
the given overrides and settings (checked by the session: the one place that checks them) and
closes it. A problem the session finds in the scenario file's own tables (a parameter the FMU
lacks, a value of the wrong type, a connection to nowhere, an FMU that does not exist) is
re-raised with the file and the table named, as the scenario reader's errors are.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from pathlib import Path

from harness.describe import describe_roles
from harness.errors import ConfigurationError
from harness.result import SimulationResult
from harness.scenario import Scenario
from harness.session import Session
from harness.wiring import ROLES

__all__ = ["describe_roles", "run_session", "scenario_table"]


def run_session(scenario: Scenario, overrides: Mapping[str, object] | None = None, *,
                fmu_dir: str | Path | None = None, fmu_paths: Mapping[str, Path] | None = None,
                **settings: float | str | None) -> SimulationResult:
    """Run ``scenario`` once with ``overrides`` (``{"controller.p1": -3.0}``) and ``settings``
    (``algorithm``, ``step``, ``stop_time``, ``start_time``; None keeps the scenario's).

    Returns
    -------
    SimulationResult
        As :meth:`Session.run`; ``wall_time`` includes loading and freeing the FMUs [s].

    Raises
    ------
    ConfigurationError
        (subclasses of) as :class:`Session` and :meth:`Session.run` raise them; those about the
        scenario file name the file and the table (:func:`scenario_table`).
    """
    t_start = time.perf_counter()
    try:
        session = Session(scenario, fmu_dir=fmu_dir, fmu_paths=fmu_paths)
    except ConfigurationError as exc:
        raise type(exc)(f"{exc}{scenario_table(str(exc), scenario)}") from None
    with session:
        result = session.run(overrides, **settings)
    return dataclasses.replace(result, wall_time=time.perf_counter() - t_start)


def scenario_table(message: str, scenario: Scenario) -> str:
    """``" (in [controller.parameters] of FILE)"``: where the name a message leads with is
    written in the scenario file (``""`` for a scenario that has no file)."""
    if scenario.path is None:
        return ""
    name = message.partition(":")[0].strip()
    tables = [f"[{role}.parameters]" for role in ROLES
              if name in getattr(scenario, role).parameters]
    tables += [f"[{role}] fmu" for role in ROLES if name == getattr(scenario, role).fmu]
    if name in scenario.connections or name in scenario.connections.values():
        tables.append("[connections]")
    if name == "bounds.y_max":
        tables.append("[bounds]")
    where = f"{tables[0]} of " if tables else ""
    return f" (in {where}{scenario.path})"
