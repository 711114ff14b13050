"""A sweep spec checked against its scenarios and the FMUs' model descriptions, before any run.

Every varied ``plant.<name>`` / ``controller.<name>`` must be a settable parameter of that FMU
in every scenario the sweep runs, and every value must fit its type (an int given for a Real
parameter is applied as that float, and recorded so). Run settings are checked point by point
as the harness would (a step that does not divide the run, an unknown algorithm, ...). The
errors are the harness's typed ones (:mod:`harness.errors`), raised before any point runs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ScenarioTypeError, UnknownParameterError, nearest
from ..fmu_archive import check_binary, read_model_description
from ..fmus import fmu_path
from ..limits import check_points
from ..overrides import overrides_text
from ..scenario import Scenario, accepts, load_scenario
from ..wiring import kind
from .metrics import METRICS
from .spec import RUN_KEYS, Axis, Point, SweepSpec, points

__all__ = ["CheckedSweep", "check_sweep", "run_settings"]


@dataclass(frozen=True)
class CheckedSweep:
    """A spec that passed every check, its points, and what a results folder is keyed by.

    ``fmu_paths`` maps each scenario name to ``{model identifier: FMU file}``, the files its
    points use: per scenario, because scenarios of one sweep may run other FMI versions or
    editions of the same FMU (each file is checked once, however many scenarios use it).
    ``digest`` hashes the spec's data together with the scenario files it names (a changed
    scenario is a different sweep) and the base ``overrides`` (``--set``: applied to every
    point under the point's own values, checked and typed like the varied parameters).
    """

    spec: SweepSpec
    points: list[Point]
    fmu_paths: Mapping[str, Mapping[str, str]]
    scenarios: Mapping[str, Scenario]
    digest: str
    overrides: Mapping[str, Any] = dataclasses.field(default_factory=dict)


def run_settings(spec: SweepSpec, point: Point) -> dict[str, Any]:
    """The scenario and run settings of one point: [sweep]'s, with the point's own on top."""
    settings = {"scenario": spec.scenario, **spec.settings}
    settings.update({k: v for k, v in point.values.items() if k in RUN_KEYS})
    return settings


def check_sweep(spec: SweepSpec, *, fmu_dir=None, fmu_paths=None,
                overrides: Mapping[str, Any] | None = None,
                max_points: int | None = None,
                edition: str | None = None, fmi_version: int | None = None) -> CheckedSweep:
    """Check ``spec`` and the base ``overrides`` (``{"role.name": value}``) against its
    scenarios and FMUs (of ``edition`` and ``fmi_version``, default each scenario's: their
    files are what the workers load); returns the normalised sweep. ``max_points``: the most
    points allowed (default :func:`harness.limits.check_points`'s), checked before any point
    is made.

    Raises
    ------
    UnknownScenarioError, UnknownParameterError, ScenarioTypeError, ScenarioValueError,
    FMUNotFoundError
        The first problem found, naming the spec key and what was expected.
    LimitError
        More points than ``max_points``.
    """
    check_points(f"sweep {spec.name!r}", spec.n_points,
                 n_columns=1 + len(spec.columns) + len(METRICS), most=max_points)
    names = _scenario_names(spec)
    scenarios = {n: load_scenario(n).with_overrides(edition=edition, fmi_version=fmi_version)
                 for n in names}
    paths, tables = _fmu_files(scenarios, fmu_dir, fmu_paths)
    types = _column_types(spec.columns, scenarios, tables)
    spec = _normalised(spec, types)
    base = _checked_overrides(dict(overrides or {}), scenarios, tables, spec)
    pts = points(spec)
    _check_run_settings(spec, pts, scenarios)
    return CheckedSweep(spec=spec, points=pts, fmu_paths=paths, scenarios=scenarios,
                        digest=_digest(spec, scenarios, base), overrides=base)


def _fmu_files(scenarios: Mapping[str, Scenario], fmu_dir, fmu_paths):
    """``({scenario: {model identifier: path}}, {scenario: {role: parameter table}})``: the
    FMU files of each scenario's FMI version and edition, each file's table read once."""
    paths: dict[str, dict[str, str]] = {}
    tables: dict[str, dict[str, dict]] = {}
    by_file: dict[str, dict] = {}  # resolved path -> its parameters: one check per file
    for name, scenario in scenarios.items():
        paths[name], tables[name] = {}, {}
        for role in ("plant", "controller"):
            fmu = getattr(scenario, role).fmu
            path = fmu_path(fmu, fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                            fmi_version=scenario.fmi_version,  # FMI 3: <dir>/fmi3/
                            edition=scenario.edition)  # native: <dir>/native/
            key = str(path.resolve())
            if key not in by_file:
                by_file[key] = _parameters(path)
            paths[name][fmu], tables[name][role] = key, by_file[key]
    return paths, tables


def _scenario_names(spec: SweepSpec) -> list[str]:
    names = [spec.scenario]
    for axis in spec.axes:
        if "scenario" in axis.columns:
            j = axis.columns.index("scenario")
            names += [level[j] for level in axis.levels]
    return list(dict.fromkeys(names))


def _parameters(path: Path) -> dict[str, str]:
    """Settable parameters of the FMU file: name -> FMI type."""
    md = read_model_description(path)  # the archive checked first, as for mbss run
    check_binary(path, md)  # a binary the workers can load: refused here, not once per point
    return {v.name: kind(v.type) for v in md.modelVariables
            if v.causality == "parameter" and v.variability != "constant"}


def _column_types(columns, scenarios: Mapping[str, Scenario],
                  tables: Mapping[str, Mapping[str, dict]]) -> dict[str, str]:
    """FMI type of every varied parameter, the same in every scenario that runs it
    (``tables``: ``{scenario: {role: parameters of its FMU file}}``)."""
    types = {}
    for column in columns:
        if column in RUN_KEYS:
            continue
        role, _, name = column.partition(".")
        if role not in ("plant", "controller"):
            raise UnknownParameterError(f"{column}: expected 'plant.<parameter>' or "
                                        f"'controller.<parameter>'")
        for key, scenario in scenarios.items():
            fmu = getattr(scenario, role).fmu
            table = tables[key][role]
            if name not in table:
                raise UnknownParameterError(
                    f"{column}: {name!r} is not a settable parameter of {fmu} ({role} of "
                    f"scenario {scenario.name}){nearest(name, table)}; expected one of: "
                    f"{', '.join(table)}")
            types.setdefault(column, table[name])
    return types


def _normalised(spec: SweepSpec, types: Mapping[str, str]) -> SweepSpec:
    """Values checked against their FMI types; numbers for Real parameters made floats."""
    axes = []
    for axis in spec.axes:
        levels = tuple(tuple(_applied(c, v, types, spec) for c, v in zip(axis.columns, level))
                       for level in axis.levels)
        axes.append(Axis(axis.name, axis.columns, levels))
    for d in spec.distributions:
        if types.get(d.column) != "Real":
            raise ScenarioTypeError(f"{d.column}: a distribution gives Real values; the "
                                    f"parameter is {types.get(d.column)} in {_where(spec)}")
    return dataclasses.replace(spec, axes=tuple(axes))


def _applied(column: str, value, types: Mapping[str, str], spec: SweepSpec):
    kind = types.get(column)
    if kind is None:  # a run setting
        return float(value) if RUN_KEYS[column] == "number" else value
    if not accepts(kind, value):
        raise ScenarioTypeError(f"{column}: expected a {kind} value in {_where(spec)}, "
                                f"got {type(value).__name__} {value!r}")
    return float(value) if kind == "Real" else value


def _checked_overrides(overrides: dict[str, Any], scenarios: Mapping[str, Scenario],
                       tables: Mapping[str, dict], spec: SweepSpec) -> dict[str, Any]:
    """The base overrides, each a parameter of its role's FMU in every scenario, of its type
    (a number for a Real parameter made a float), in name order."""
    types = _column_types([k for k in overrides if k not in RUN_KEYS], scenarios, tables)
    wrong = [k for k in overrides if k in RUN_KEYS]
    if wrong:
        raise UnknownParameterError(f"{wrong[0]}: a run setting, not a parameter; expected "
                                    f"'plant.<parameter>' or 'controller.<parameter>'")
    return {k: _applied(k, overrides[k], types, spec) for k in sorted(overrides)}


def _check_run_settings(spec: SweepSpec, pts: list[Point],
                        scenarios: Mapping[str, Scenario]) -> None:
    """Each distinct (scenario, stop_time, step, algorithm) as the harness would check it."""
    seen = set()
    for point in pts:
        s = run_settings(spec, point)
        key = (s["scenario"], s.get("stop_time"), s.get("step"), s.get("algorithm"))
        if key in seen:
            continue
        seen.add(key)
        scenarios[s["scenario"]].with_overrides(
            stop_time=s.get("stop_time"), step=s.get("step"), algorithm=s.get("algorithm"))
        y_max = s.get("y_max")
        if y_max is not None and not (math.isfinite(y_max) and y_max > 0):
            raise ScenarioTypeError(f"sweep.y_max: expected a positive number in "
                                    f"{_where(spec)}, got {y_max!r}")


def _where(spec: SweepSpec) -> str:
    return str(spec.path) if spec.path is not None else f"sweep {spec.name!r}"


def _digest(spec: SweepSpec, scenarios: Mapping[str, Scenario],
            overrides: Mapping[str, Any]) -> str:
    h = hashlib.sha256(spec.digest.encode())
    for name in sorted(scenarios):
        path = scenarios[name].path
        h.update(name.encode() + b"\0" + (path.read_bytes() if path else b""))
    if overrides:  # a sweep without overrides keeps the digest it always had
        h.update(b"\0overrides\0" + overrides_text(overrides).encode())
    editions = sorted({s.edition for s in scenarios.values()} - {"python"})
    if editions:  # so does one of the pythonfmu editions; a native one is another sweep
        h.update(b"\0edition\0" + ",".join(editions).encode())
    versions = sorted({str(s.fmi_version) for s in scenarios.values()} - {"2"})
    if versions:  # likewise a sweep of the FMI 3.0 editions
        h.update(b"\0fmi_version\0" + ",".join(versions).encode())
    return h.hexdigest()
