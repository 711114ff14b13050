"""One run written to files: :func:`run_scenario`, what ``mbss run`` does, as a library call.

The scenario is run once (:func:`harness.session.simulate`) and summarised
(:func:`harness.summary.summarize`); a run that did not fail writes ``<stem>.csv``, its JSON
sidecar ``<stem>.json`` (:mod:`harness.record`) and, with ``plot=True``, ``<stem>.png``, all
read from the scenario that ran (``result.configured``). With ``signals=True`` SIGINT and
SIGTERM stop the run and what it computed is written (:mod:`harness.interrupt`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from .describe import FMUDescription, describe_roles
from .fmus import ensure_fmus, resolve_fmu_dir
from .interrupt import interrupted, stop_on_signals
from .result import SimulationResult, write_csv
from .scenario import Scenario, load_scenario
from .session import simulate
from .summary import Summary, summarize

__all__ = ["RunOutput", "run_scenario", "write_outputs"]


@dataclass(frozen=True)
class RunOutput:
    """What :func:`run_scenario` produced. ``csv``/``json``/``png`` are None if not written;
    ``signal`` the number of a SIGINT/SIGTERM that came during the run (0: none)."""

    result: SimulationResult
    summary: Summary
    csv: Path | None
    png: Path | None
    json: Path | None = None
    record: dict | None = None
    signal: int = 0


def run_scenario(
    scenario: Scenario | str | Path,
    *,
    output_dir: str | Path = "out",
    overrides: Mapping[str, object] | None = None,
    name: str | None = None,
    plot: bool = False,
    fmu_dir: str | Path | None = None,
    build: bool = True,
    log: Callable[[str], None] | None = None,
    fmi_version: int | None = None, edition: str | None = None, engine: str | None = None,
    expect: bool = True,
    signals: bool = False,
    **settings: float | str | None,
) -> RunOutput:
    """Run a scenario with ``overrides``, write its CSV and JSON sidecar, summarise it.

    ``scenario`` is a Scenario, or a shipped name or ``.toml`` file (read here); ``overrides``
    ``{"controller.p1": -3.0, ...}`` (checked by the session); ``settings`` ``algorithm``,
    ``step``, ``stop_time``, ``start_time`` (None keeps the scenario's); ``fmi_version``,
    ``edition`` replace the scenario's, ``engine`` is the stepping loop. The outputs go into
    ``output_dir`` as ``<stem>.csv``, ``<stem>.json`` (and ``<stem>.png`` with ``plot``); the
    stem is ``name``, or the scenario's name with a short hash of what the run changed
    (:func:`harness.record.output_stem`). FMUs missing from ``fmu_dir`` (:mod:`harness.fmus`'s
    lookup) are built there with ``build=True`` (``log`` is told). ``expect=False``: the
    ``[expect]`` verdict is reported, not failed on. ``signals=True``: SIGINT/SIGTERM stop the
    run and its trace so far is written (``RunOutput.signal``). A failed run (status
    ``error``) writes nothing: a trace cut short is no result.

    Raises
    ------
    ConfigurationError
        (subclasses of) for a bad scenario name/file, override, FMU, parameter or connection.
    """
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    scenario = scenario.with_overrides(fmi_version=fmi_version, edition=edition)
    folder = resolve_fmu_dir(fmu_dir)
    if build:
        folder = ensure_fmus(folder, names=(scenario.plant.fmu, scenario.controller.fmu),
                             log=log, fmi_version=scenario.fmi_version, edition=scenario.edition)
    # a signal stops the run; one that comes later waits until the outputs are written
    with stop_on_signals() if signals else contextlib.nullcontext():
        result = simulate(scenario, overrides, fmu_dir=folder, engine=engine, **settings)
        fmus = describe_roles(scenario, fmu_dir=folder)
        summary = summarize(result, calculated=_calculated(result, fmus), fmus=fmus,
                            expect=expect)
        out = RunOutput(result=result, summary=summary, csv=None, png=None)
        if result.ok:
            out = write_outputs(out, fmus, Path(output_dir), name=name, plot=plot)
    return dataclasses.replace(out, signal=interrupted()) if signals else out


def write_outputs(out: RunOutput, fmus: Mapping[str, FMUDescription], folder: Path, *,
                  name: str | None = None, plot: bool = False) -> RunOutput:
    """``out`` with its CSV, JSON sidecar (and PNG) written into ``folder``."""
    from .record import output_stem, run_record, write_record

    result = out.result
    ran = result.configured
    stem = output_stem(ran.name, ran.changes, name=name)  # may hold dots: "--name run.v2"
    files = {"csv": write_csv(result, folder / f"{stem}.csv")}
    if plot:
        from .plot import plot_result

        files["png"] = plot_result(result, folder / f"{stem}.png", overrides=ran.overrides,
                                   summary=out.summary)
    record = run_record(result, fmus=fmus, files=files)
    return dataclasses.replace(out, csv=files["csv"], png=files.get("png"),
                               json=write_record(record, folder / f"{stem}.json"),
                               record=record)


def _calculated(result, fmus) -> dict[str, tuple[float, str]]:
    """``{name: (value, unit)}`` of the calculated parameters read back (for the summary)."""
    from .record import calculated_parameters

    units = {v.name: v.unit for fmu in fmus.values() for v in fmu.variables}
    return {name: (value, units.get(name, "")) for values in
            calculated_parameters(result, fmus).values() for name, value in values.items()}
