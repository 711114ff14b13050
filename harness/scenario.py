"""Scenario files: harness/scenarios/<name>.toml, schema and semantics in harness/CONTRACT.md.

:func:`load_scenario` reads and validates one file into a frozen :class:`Scenario`;
:func:`list_scenarios` lists the shipped ones. Validation is the schema's
(:mod:`reference.schema`, data in ``reference/scenario_schema.toml``), the same one the
reference generator reads: every unknown key, wrong type or out-of-range value raises one of the
typed exceptions of :mod:`harness.errors`, naming the key, the file and what was expected.
"""

from __future__ import annotations

import copyreg
import dataclasses
import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .errors import (
    ScenarioSyntaxError,
    ScenarioTypeError,
    ScenarioValueError,
    UnknownKeyError,
    UnknownScenarioError,
    nearest,
)
from .layers import schema
from .paths import read_toml, resolve_input

__all__ = [
    "ALGORITHMS",
    "FMI_VERSIONS",
    "OUTCOMES",
    "PAPER_SCENARIOS",
    "RUN_SETTINGS",
    "SCENARIO_DIR",
    "Bounds",
    "Check",
    "Design",
    "Expectation",
    "FMUSpec",
    "Sanity",
    "Scenario",
    "accepts",
    "list_scenarios",
    "load_scenario",
    "run_changes",
    "scenario_names",
]

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
#: The six scenarios of the paper's figures (sec. IV): each controller on each plant.
PAPER_SCENARIOS = (
    "linear_state_feedback",
    "linear_observer",
    "linear_lqr",
    "nonlinear_state_feedback",
    "nonlinear_observer",
    "nonlinear_lqr",
)
#: The run settings a run may change over its scenario file, as Scenario attributes.
RUN_SETTINGS = ("algorithm", "start_time", "stop_time", "step", "fmi_version", "edition")
ALGORITHMS = schema.ALGORITHMS
FMI_VERSIONS = schema.FMI_VERSIONS
OUTCOMES = schema.OUTCOMES
# The exception for each kind of schema problem (reference.schema.Problem.kind).
_ERRORS = {
    "missing": ScenarioValueError,
    "unknown": UnknownKeyError,
    "type": ScenarioTypeError,
    "value": ScenarioValueError,
}


@dataclass(frozen=True)
class FMUSpec:
    """One FMU of a scenario: its model identifier and the parameters to set by name."""

    fmu: str
    parameters: Mapping[str, bool | int | float | str] = field(default_factory=dict)


@dataclass(frozen=True)
class Bounds:
    """Physical bounds; crossing one ends the run (status "bound"). y_max in m, None = none."""

    y_max: float | None = None


@dataclass(frozen=True)
class Design:
    """``[design]``: design the controller on the plant's model at a consistent operating point
    (:mod:`harness.design_point` turns it into plain parameters of both FMUs).

    ``operating_point``: ``"keep_gap"`` (the gap ``y_op`` [m] is kept: this table's, else the
    controller's) or ``"keep_voltage"`` (the voltage ``e_op`` [V] is kept: this table's, else
    the controller's); ``source`` names where it came from in messages.
    """

    operating_point: str
    model: str = schema.default("design.model")
    y_op: float | None = None
    e_op: float | None = None
    source: str = "[design]"


@dataclass(frozen=True)
class Sanity:
    """``[sanity]``: what the run summary warns about (never ends a run): ``|e|`` above
    ``e_abs_max`` [V], ``|i|`` above ``i_abs_max`` [A], y above ``y_max`` [m] (and below the
    plant's ``y_min``, the magnet face, always)."""

    e_abs_max: float = schema.default("sanity.e_abs_max")
    i_abs_max: float = schema.default("sanity.i_abs_max")
    y_max: float = schema.default("sanity.y_max")


@dataclass(frozen=True)
class Expectation:
    """Declared outcome of a scenario.

    ``settles``: the run reaches its stop time and the final value of ``signal`` is within
    ``atol`` of ``value``. ``crosses_bound``: the run ends on the gap bound (status "bound",
    y > y_max) at a time ``<= by`` seconds. ``contact``: the run ends with the ball at the magnet
    face (status "contact") at a time ``<= by`` seconds.
    """

    outcome: str
    signal: str = schema.default("expect.signal")
    value: float | None = None
    atol: float | None = None
    by: float | None = None


@dataclass(frozen=True)
class Check:
    """Tolerances of the reference check: rtol relative to each signal's range, atol in the
    signal's unit; ``signals`` holds the ``[check.<signal>]`` pairs, by signal name."""

    rtol: float = schema.default_rtol("*")
    atol: float = schema.default("check.atol")
    signals: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def tolerance(self, signal: str) -> tuple[float, float]:
        """``(rtol, atol)`` of ``signal``: its own ``[check.<signal>]`` pair or the table's."""
        return self.signals.get(signal, (self.rtol, self.atol))


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see harness/CONTRACT.md). Times in s."""

    name: str
    description: str
    stop_time: float
    step: float
    plant: FMUSpec
    controller: FMUSpec
    start_time: float = schema.default("start_time")
    algorithm: str = schema.default("algorithm")
    connections: Mapping[str, str] = field(default_factory=dict)
    bounds: Bounds = field(default_factory=Bounds)
    expect: Expectation | None = None
    check: Check = field(default_factory=Check)
    path: Path | None = None
    #: ``[inputs]``: ``{"role.input": ((t, value), ...)}``, piecewise constant, times increasing
    inputs: Mapping[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    #: the FMI version of the FMUs run: 2 (``<dir>/<Name>.fmu``) or 3 (``<dir>/fmi3/<Name>.fmu``)
    fmi_version: int = schema.default("fmi_version")
    #: the edition of the FMUs run: "python" (pythonfmu) or "native" (C, ``<dir>/native/...``)
    edition: str = schema.default("edition")
    #: ``[design]``: the controller designed on the plant's model (None: as its parameters say)
    design: Design | None = None
    sanity: Sanity = field(default_factory=Sanity)
    #: ``{"role.name": value}``: the overrides applied over the file's tables (configured
    #: scenarios only, :func:`harness.overrides.configure`; ``design`` is then in the tables)
    overrides: Mapping[str, object] = field(default_factory=dict)
    #: the scenario as read from its file, before settings and overrides (None: this is it)
    origin: Scenario | None = field(default=None, compare=False, repr=False)

    @functools.cached_property
    def changes(self) -> dict[str, object]:
        """What this scenario changes over the one read from its file (:func:`run_changes`)."""
        return run_changes(self)

    @property
    def title(self) -> str:
        """The first line of the description."""
        return self.description.strip().splitlines()[0] if self.description.strip() else ""

    @property
    def n_steps(self) -> int:
        """N = round((stop - t0) / h): the grid is t_k = t0 + k h, k = 0..N."""
        return round((self.stop_time - self.start_time) / self.step)

    def with_overrides(
        self,
        *,
        algorithm: str | None = None,
        step: float | None = None,
        stop_time: float | None = None,
        fmi_version: int | None = None,
        edition: str | None = None,
        start_time: float | None = None,
    ) -> Scenario:
        """Return a copy with the given run settings replaced (None keeps the current one);
        the copy remembers the scenario as read from its file (``origin``, for
        :attr:`changes`).

        Raises ScenarioValueError for a setting out of range (e.g. ``fmi_version`` not 2 or 3,
        ``edition`` not "python" or "native").
        """
        given = {"algorithm": algorithm, "step": step, "stop_time": stop_time,
                 "fmi_version": fmi_version, "edition": edition, "start_time": start_time}
        changes = {k: v for k, v in given.items() if v is not None}
        new = dataclasses.replace(self, **changes, origin=self.origin or self)
        _check_run_settings(new, where=f"scenario '{self.name}'")
        return new


def run_changes(scenario: Scenario) -> dict[str, object]:
    """What ``scenario`` changes over its ``origin`` (the scenario as read from its file):
    ``{"stop_time": 5.0, "controller.p1": -3.0}``, the settings that differ and the overrides
    that change a value (a Boolean is not the number 1); ``{}`` for a scenario as read."""
    origin = scenario.origin or scenario
    changes = {key: getattr(scenario, key) for key in RUN_SETTINGS
               if getattr(scenario, key) != getattr(origin, key)}
    for key, value in scenario.overrides.items():
        role, _, name = key.partition(".")
        own = getattr(origin, role).parameters if role in ("plant", "controller") else {}
        same = (name in own and own[name] == value
                and isinstance(own[name], bool) == isinstance(value, bool))
        if not same:
            changes[key] = value
    return changes


def scenario_names() -> list[str]:
    """Names (file stems) of the scenarios shipped in harness/scenarios/, sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def accepts(fmi_type: str, value: object) -> bool:
    """Whether a scenario value (from TOML) fits an FMU variable of ``fmi_type``."""
    is_bool = isinstance(value, bool)
    return {
        "Real": isinstance(value, (int, float)) and not is_bool,
        "Boolean": is_bool,
        "Integer": isinstance(value, int) and not is_bool,
        "Enumeration": isinstance(value, int) and not is_bool,
        "String": isinstance(value, str),
    }.get(fmi_type, False)


def list_scenarios() -> list[Scenario]:
    """All shipped scenarios, loaded and validated, sorted by name."""
    return [load_scenario(name) for name in scenario_names()]


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by name (harness/scenarios/<name>.toml) or by file path.

    Raises
    ------
    UnknownScenarioError
        Neither an existing file nor a shipped scenario name.
    ScenarioSyntaxError, UnknownKeyError, ScenarioTypeError, ScenarioValueError
        The file is not valid TOML or does not follow the schema.
    """
    path = _resolve(name_or_path)
    try:  # not a regular file, too large, not UTF-8, nested too deeply: harness.paths
        data = read_toml(path, "scenario")
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioSyntaxError(_syntax_message(path, exc)) from None
    _raise_first(schema.problems(data), where=str(path))
    return _build(data, path)


def _resolve(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    path = resolve_input(text, SCENARIO_DIR, "scenario", UnknownScenarioError)
    if path is not None:
        return path
    known = scenario_names()
    raise UnknownScenarioError(
        f"{text}: unknown scenario{nearest(text, known)} (known: {', '.join(known)})"
    )


def _syntax_message(path: Path, exc: Exception) -> str:
    # tomllib/tomli end their messages with "(at line L, column C)"; lead with file:line.
    msg = str(exc)
    m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
    if m:
        what, line, col = msg[: m.start()].strip(), m.group(1), m.group(2)
        return f"{path}:{line}: TOML syntax error at line {line}, column {col}: {what}"
    return f"{path}: TOML syntax error: {msg}"


def _raise_first(problems: list[schema.Problem], *, where: str) -> None:
    if problems:
        raise _ERRORS[problems[0].kind](schema.message(problems, where))


def _read_only(table: dict) -> Mapping:
    return MappingProxyType(table)


# A scenario pickles (its tables are read-only views of dicts): results cross process pools.
copyreg.pickle(MappingProxyType, lambda view: (_read_only, (dict(view),)))


def _build(data: dict, path: Path) -> Scenario:
    """The Scenario of a document that :func:`reference.schema.problems` found valid."""

    def spec(table: dict) -> FMUSpec:
        return FMUSpec(table["fmu"], MappingProxyType(dict(table.get("parameters", {}))))

    expect = None
    if "expect" in data:
        e = data["expect"]
        expect = Expectation(
            outcome=e["outcome"],
            signal=e.get("signal", schema.default("expect.signal")),
            value=_float(e.get("value")),
            atol=_float(e.get("atol")),
            by=_float(e.get("by")),
        )
    (rtol, atol), per_signal = schema.check_tolerances(data.get("check", {}), data["plant"]["fmu"])
    return Scenario(
        name=path.stem,
        description=data["description"],
        start_time=float(data.get("start_time", schema.default("start_time"))),
        stop_time=float(data["stop_time"]),
        step=float(data["step"]),
        algorithm=data.get("algorithm", schema.default("algorithm")),
        plant=spec(data["plant"]),
        controller=spec(data["controller"]),
        connections=MappingProxyType(dict(data.get("connections", {}))),
        bounds=Bounds(y_max=_float(data.get("bounds", {}).get("y_max"))),
        expect=expect,
        check=Check(rtol=rtol, atol=atol, signals=MappingProxyType(per_signal)),
        path=path,
        inputs=MappingProxyType({
            key: tuple((float(t), float(v)) for t, v in table["steps"])
            for key, table in data.get("inputs", {}).items()
        }),
        fmi_version=data.get("fmi_version", schema.default("fmi_version")),
        edition=data.get("edition", schema.default("edition")),
        design=_design(data.get("design")),
        sanity=Sanity(**{k: float(v) for k, v in data.get("sanity", {}).items()}),
    )


def _design(table: dict | None) -> Design | None:
    if table is None:
        return None
    return Design(operating_point=table["operating_point"],
                  model=table.get("model", schema.default("design.model")),
                  y_op=_float(table.get("y_op")), e_op=_float(table.get("e_op")))


def _float(value: float | int | None) -> float | None:
    return None if value is None else float(value)


def _check_run_settings(s: Scenario, *, where: str) -> None:
    problems = schema.run_setting_problems(start_time=s.start_time, stop_time=s.stop_time,
                                           step=s.step, algorithm=s.algorithm,
                                           fmi_version=s.fmi_version, edition=s.edition)
    _raise_first(problems, where=where)
