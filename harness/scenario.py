"""Scenario files: harness/scenarios/<name>.toml, schema and semantics in harness/CONTRACT.md.

:func:`load_scenario` reads and validates one file into a frozen :class:`Scenario`;
:func:`list_scenarios` lists the shipped ones. Validation is driven by the table ``SCHEMA``
below (data, not code): every unknown key, wrong type or out-of-range value raises one of the
typed exceptions of :mod:`harness.errors`, naming the key, the file and what was expected.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from harness.errors import (
    ScenarioSyntaxError,
    ScenarioTypeError,
    ScenarioValueError,
    UnknownKeyError,
    UnknownScenarioError,
    nearest,
)

__all__ = [
    "ALGORITHMS",
    "OUTCOMES",
    "PAPER_SCENARIOS",
    "SCENARIO_DIR",
    "Bounds",
    "Check",
    "Expectation",
    "FMUSpec",
    "Scenario",
    "accepts",
    "list_scenarios",
    "load_scenario",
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
ALGORITHMS = ("gauss-seidel", "jacobi")
OUTCOMES = ("settles", "crosses_bound", "contact")

# Value kinds of the schema: name -> (accepted Python types, wording for messages).
# bool is a subclass of int in Python, so it is excluded from numbers explicitly.
_KINDS = {
    "number": ((int, float), "a number"),
    "string": ((str,), "a string"),
    "parameter": ((bool, int, float, str), "a boolean, number or string"),
}

# The schema as data: key -> kind, or a nested dict for a table. "*" means any key.
SCHEMA: dict[str, Any] = {
    "description": "string",
    "start_time": "number",
    "stop_time": "number",
    "step": "number",
    "algorithm": "string",
    "plant": {"fmu": "string", "parameters": {"*": "parameter"}},
    "controller": {"fmu": "string", "parameters": {"*": "parameter"}},
    "connections": {"*": "string"},
    "bounds": {"y_max": "number"},
    "expect": {
        "outcome": "string",
        "signal": "string",
        "value": "number",
        "atol": "number",
        "by": "number",
    },
    "check": {"rtol": "number", "atol": "number"},
}
_REQUIRED = {
    "": ("description", "stop_time", "step", "plant", "controller"),
    "plant": ("fmu",),
    "controller": ("fmu",),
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
class Expectation:
    """Declared outcome of a scenario.

    ``settles``: the run reaches its stop time and the final value of ``signal`` is within
    ``atol`` of ``value``. ``crosses_bound``: the run ends on the gap bound (status "bound",
    y > y_max) at a time ``<= by`` seconds. ``contact``: the run ends with the ball at the magnet
    face (status "contact") at a time ``<= by`` seconds.
    """

    outcome: str
    signal: str = "y"
    value: float | None = None
    atol: float | None = None
    by: float | None = None


@dataclass(frozen=True)
class Check:
    """Tolerances for the reference check: relative to each signal's range, plus absolute."""

    rtol: float = 1e-9
    atol: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see harness/CONTRACT.md). Times in s."""

    name: str
    description: str
    stop_time: float
    step: float
    plant: FMUSpec
    controller: FMUSpec
    start_time: float = 0.0
    algorithm: str = "gauss-seidel"
    connections: Mapping[str, str] = field(default_factory=dict)
    bounds: Bounds = field(default_factory=Bounds)
    expect: Expectation | None = None
    check: Check = field(default_factory=Check)
    path: Path | None = None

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
    ) -> Scenario:
        """Return a copy with the given run settings replaced (None keeps the current one)."""
        changes = {
            k: v
            for k, v in {"algorithm": algorithm, "step": step, "stop_time": stop_time}.items()
            if v is not None
        }
        new = dataclasses.replace(self, **changes)
        _check_run_settings(new, where=f"scenario '{self.name}'")
        return new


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
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioSyntaxError(_syntax_message(path, exc)) from None
    _validate_table(data, SCHEMA, path=path, prefix="")
    return _build(data, path)


def _resolve(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    candidate = Path(text)
    if candidate.is_file():
        return candidate
    if text.endswith(".toml") or "/" in text or "\\" in text:
        raise UnknownScenarioError(f"{text}: no such scenario file")
    shipped = SCENARIO_DIR / f"{text}.toml"
    if shipped.is_file():
        return shipped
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


def _validate_table(data: Mapping, schema: Mapping, *, path: Path, prefix: str) -> None:
    table = prefix.rstrip(".")
    for key in _REQUIRED.get(table, ()):
        if key not in data:
            raise ScenarioValueError(
                f"{prefix}{key}: missing required key in {path}"
                + (f" (table [{table}])" if table else "")
            )
    for key, value in data.items():
        full = f"{prefix}{key}"
        spec = schema.get(key, schema.get("*"))
        if spec is None:
            where = f"table [{table}]" if table else "the top level"
            raise UnknownKeyError(
                f"{full}: unknown key in {path} ({where}){nearest(key, schema)}; "
                f"expected one of: {', '.join(schema)}"
            )
        if isinstance(spec, dict):
            if not isinstance(value, dict):
                raise ScenarioTypeError(
                    f"{full}: expected a table in {path}, got {type(value).__name__} {value!r}"
                )
            _validate_table(value, spec, path=path, prefix=f"{full}.")
        else:
            types, wording = _KINDS[spec]
            if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
                raise ScenarioTypeError(
                    f"{full}: expected {wording} in {path}, got {type(value).__name__} {value!r}"
                )


def _build(data: dict, path: Path) -> Scenario:
    def spec(table: dict) -> FMUSpec:
        return FMUSpec(table["fmu"], MappingProxyType(dict(table.get("parameters", {}))))

    expect = None
    if "expect" in data:
        e = data["expect"]
        expect = Expectation(
            outcome=e.get("outcome", ""),
            signal=e.get("signal", "y"),
            value=_float(e.get("value")),
            atol=_float(e.get("atol")),
            by=_float(e.get("by")),
        )
    check = data.get("check", {})
    scenario = Scenario(
        name=path.stem,
        description=data["description"],
        start_time=float(data.get("start_time", 0.0)),
        stop_time=float(data["stop_time"]),
        step=float(data["step"]),
        algorithm=data.get("algorithm", "gauss-seidel"),
        plant=spec(data["plant"]),
        controller=spec(data["controller"]),
        connections=MappingProxyType(dict(data.get("connections", {}))),
        bounds=Bounds(y_max=_float(data.get("bounds", {}).get("y_max"))),
        expect=expect,
        check=Check(rtol=float(check.get("rtol", 1e-9)), atol=float(check.get("atol", 0.0))),
        path=path,
    )
    _check_run_settings(scenario, where=str(path))
    _check_expectation(scenario, where=str(path))
    return scenario


def _float(value: float | int | None) -> float | None:
    return None if value is None else float(value)


def _check_run_settings(s: Scenario, *, where: str) -> None:
    if s.algorithm not in ALGORITHMS:
        raise ScenarioValueError(
            f"algorithm: expected one of {', '.join(ALGORITHMS)} in {where}, got {s.algorithm!r}"
            f"{nearest(s.algorithm, ALGORITHMS)}"
        )
    for key in ("start_time", "stop_time", "step"):
        if not math.isfinite(getattr(s, key)):
            raise ScenarioValueError(f"{key}: expected a finite number in {where}")
    if not s.step > 0:
        raise ScenarioValueError(f"step: expected a positive number in {where}, got {s.step!r}")
    if not s.stop_time > s.start_time:
        raise ScenarioValueError(
            f"stop_time: expected a time after start_time = {s.start_time!r} in {where}, "
            f"got {s.stop_time!r}"
        )
    n = s.n_steps
    # The grid must end exactly at stop_time: (stop - t0) must be a whole number of steps.
    if abs(n * s.step - (s.stop_time - s.start_time)) > 1e-9 * max(1.0, abs(s.stop_time)):
        raise ScenarioValueError(
            f"step: expected (stop_time - start_time) to be a whole number of steps in {where}, "
            f"got {(s.stop_time - s.start_time) / s.step!r} steps"
        )


def _check_expectation(s: Scenario, *, where: str) -> None:
    e = s.expect
    if e is None:
        return
    if e.outcome not in OUTCOMES:
        raise ScenarioValueError(
            f"expect.outcome: expected one of {', '.join(OUTCOMES)} in {where}, "
            f"got {e.outcome!r}{nearest(e.outcome, OUTCOMES)}"
        )
    needed = ("value", "atol") if e.outcome == "settles" else ("by",)
    for key in needed:
        if getattr(e, key) is None:
            raise ScenarioValueError(
                f"expect.{key}: required for outcome = {e.outcome!r} in {where}"
            )
    if e.outcome == "crosses_bound" and s.bounds.y_max is None:
        raise ScenarioValueError(
            f"expect.outcome: 'crosses_bound' needs bounds.y_max in {where} (the bound to cross)"
        )
    if e.outcome == "settles" and e.atol is not None and e.atol < 0:
        raise ScenarioValueError(f"expect.atol: expected >= 0 in {where}, got {e.atol!r}")
