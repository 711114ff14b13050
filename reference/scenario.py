"""Scenario TOML files (harness/CONTRACT.md schema) -> a :class:`Scenario` to simulate.

Read with :mod:`tomllib` directly and validated against the one scenario schema
(:mod:`reference.schema`, which the harness's reader uses too); nothing from ``harness`` is
imported.  On top of the schema this reader checks what only the FMUs' interfaces decide: the
FMU names, their parameters, the connections and the signals named in ``[check.<signal>]`` and
``[expect]``.  Parameters a scenario omits take the FMU's documented default
(:data:`reference.implemented.MODELS`, the one table of what differs between the FMUs).
Every error is a
:class:`~reference.errors.ScenarioError` whose message starts with the scenario name, then the
offending table or key.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10 (pyproject allows it)
    import tomli as tomllib

from . import schema
from .components import Controller, Plant
from .errors import ScenarioError
from .implemented import MODELS, PLANT_OUTPUTS, Model, controllers, plants
from .servo import Y_REF_START

__all__ = [
    "ALGORITHMS",
    "CONTROLLER_FMUS",
    "PLANT_FMUS",
    "PLANT_OUTPUTS",
    "Controller",
    "Plant",
    "Scenario",
    "load_scenario",
    "parse_scenario",
]

ALGORITHMS = schema.ALGORITHMS
# The FMUs this package implements a second time, by role (reference.implemented.MODELS; a test
# checks them against the FMU registry).
PLANT_FMUS = plants()
CONTROLLER_FMUS = controllers()
_UNBOUNDED = {"e_min", "e_max"}


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario: grid t_k = start_time + k step, k = 0..n_steps."""

    name: str
    source: str
    sha256: str
    description: str
    start_time: float
    stop_time: float
    step: float
    n_steps: int
    algorithm: str
    plant: Plant
    controller: Controller
    y_max: float
    check: dict  # signal -> (rtol, atol)
    expect: dict
    inputs: dict = field(default_factory=dict)  # "role.input" -> ((t, value), ...), [inputs]
    #: the FMI version the harness runs the FMUs under: recorded only, as the models (and so
    #: the reference) are the same under FMI 2 and FMI 3
    fmi_version: int = schema.default("fmi_version")
    #: the edition of the FMUs (pythonfmu or native C): recorded only, the same models
    edition: str = schema.default("edition")

    @property
    def signals(self) -> tuple[str, ...]:
        """Every recorded signal, in the harness's column order (contact may be dropped later):
        the outputs, then the driven inputs under their own names (plant's first)."""
        return (PLANT_OUTPUTS + ("contact",) + self.controller.output_names
                + tuple(key.partition(".")[2] for key in self.inputs))

    def inputs_at(self, t: float) -> dict:
        """The [inputs] values held over [t, t + h]: for each driven input, the value of the
        last step at or before t (1e-9 h of slack for the grid's rounding; before the first
        step, the first value)."""
        return {key: _first_value(steps, t, self.step) for key, steps in self.inputs.items()}


def load_scenario(path: str | Path) -> Scenario:
    """Read and parse one scenario file; the name is the file stem."""
    path = Path(path)
    raw = path.read_bytes()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"{path}: not a valid TOML file: {exc}") from exc
    return parse_scenario(data, name=path.stem, sha256=hashlib.sha256(raw).hexdigest(),
                          source=str(path))


def parse_scenario(data: dict, *, name: str, sha256: str = "", source: str = "") -> Scenario:
    """Validate a scenario dict (the TOML document) and build its plant and controller."""
    who, source = f"scenario {name!r}", source or name
    found = schema.problems(data)
    if found:
        raise ScenarioError(f"{who}: {schema.message(found, source)}")
    t0 = float(data.get("start_time", schema.default("start_time")))
    stop, h = float(data["stop_time"]), float(data["step"])
    plant_fmu, plant_params = _component(data, "plant", PLANT_FMUS, who)
    ctrl_fmu, ctrl_params = _component(data, "controller", CONTROLLER_FMUS, who)
    pair = MappingProxyType({"plant": MODELS[plant_fmu], "controller": MODELS[ctrl_fmu]})
    inputs = _connections(data.get("connections", {}), pair["controller"], who)
    driven = _inputs(data.get("inputs", {}), pair, who)
    y_ref = driven.get("controller.y_ref")  # a set-point design's set point: the value at t0
    start = pair["controller"].free_inputs.get("y_ref", Y_REF_START)
    y_ref0 = start if y_ref is None else _first_value(y_ref, t0, h)
    if "design" in data:
        _apply_design(data, {"plant": plant_params, "controller": ctrl_params}, pair, y_ref0,
                      (plant_fmu, ctrl_fmu), who)
    plant = pair["plant"].make(plant_fmu, plant_params, h)
    controller = pair["controller"].make(ctrl_fmu, ctrl_params, h, inputs, y_ref0)
    signals = (PLANT_OUTPUTS + ("contact",) + controller.output_names
               + tuple(k.partition(".")[2] for k in driven))
    return Scenario(
        name=name, source=source, sha256=sha256, description=data["description"],
        start_time=t0, stop_time=stop, step=h, n_steps=round((stop - t0) / h),
        algorithm=data.get("algorithm", schema.default("algorithm")), plant=plant,
        controller=controller, y_max=float(data.get("bounds", {}).get("y_max", math.inf)),
        check=_check(data.get("check", {}), signals, plant_fmu, who),
        expect=_expect(data.get("expect", {}), signals, who), inputs=driven,
        fmi_version=data.get("fmi_version", schema.default("fmi_version")),
        edition=data.get("edition", schema.default("edition")),
    )


def _design_point(mode: str, p: dict, kept: float, who: str) -> tuple[float, float, float]:
    """(y_op, i_op, e_op) of eq. 9 at rest: keep_gap keeps y_op = ``kept``, keep_voltage
    keeps e_op = ``kept``."""
    for name in ("M", "K", "R", "g"):
        if not p[name] > 0:
            raise ScenarioError(f"{who}: [design] needs a positive plant {name}, got {p[name]!r}")
    if not kept > 0:
        what = "y_op" if mode == "keep_gap" else "e_op"
        raise ScenarioError(f"{who}: [design] {mode} needs a positive {what}, got {kept!r}")
    if mode == "keep_gap":
        current = kept * math.sqrt(p["M"] * p["g"] / p["K"])
        return kept, current, p["R"] * current
    current = kept / p["R"]
    return current * math.sqrt(p["K"] / (p["g"] * p["M"])), current, kept


def _apply_design(data: dict, params: dict, pair: Mapping[str, Model], y_ref0: float,
                  fmus: tuple[str, str], who: str) -> None:
    """Write the parameters of ``[design]`` into ``params`` (by role; see the schema's notes),
    as the models' ``design`` says: the controller's M, K, R, L, g from the plant,
    paper_matrices = false (if it has one) and a consistent operating point (a plant with
    ``design`` "operating_point", the linear one, follows); a "set_point" controller with
    consistent_operating_point gets the model only; a controller with none is refused. A value
    the file gives otherwise is an error."""
    table, ctrl_fmu = data["design"], fmus[1]
    mode, plant, ctrl = table["operating_point"], params["plant"], params["controller"]
    kind = pair["controller"].design
    if kind is None:
        raise ScenarioError(f"{who}: [design]: {ctrl_fmu} has no model-based design; expected "
                            "no [design] table for it")
    wrong = "e_op" if mode == "keep_gap" else "y_op"
    if wrong in table:
        raise ScenarioError(f"{who}: [design] {wrong} is computed with {mode}; give "
                            f"{'y_op' if wrong == 'e_op' else 'e_op'} instead")
    new = {("controller", n): plant[n] for n in ("M", "K", "R", "L", "g")}
    if kind == "set_point" and ctrl["consistent_operating_point"]:
        if mode != "keep_gap" or "y_op" in table:
            raise ScenarioError(f"{who}: [design] {ctrl_fmu} designs at the equilibrium of its "
                                "y_ref; expected operating_point = keep_gap without y_op")
        point = _design_point("keep_gap", plant, y_ref0, who)
    else:
        kept = "y_op" if mode == "keep_gap" else "e_op"
        point = _design_point(mode, plant, float(table.get(kept, ctrl[kept])), who)
        new.update({("controller", n): v for n, v in zip(("y_op", "i_op", "e_op"), point)})
        if "paper_matrices" in ctrl:
            new["controller", "paper_matrices"] = False
    if pair["plant"].design == "operating_point":
        new.update({("plant", n): v for n, v in zip(("y_op", "i_op", "e_op"), point)})
    for (role, name), value in new.items():
        given = data[role].get("parameters", {}).get(name)
        if given is not None and not _agrees(given, value):
            raise ScenarioError(f"{who}: [{role}.parameters] {name} = {given!r}, but [design] "
                                f"sets it to {value!r}; remove one of them")
        params[role][name] = value


def _agrees(given, value) -> bool:
    if isinstance(value, bool) or isinstance(given, bool):
        return given is value
    return abs(given - value) <= 1e-9 * abs(value)


def _inputs(table: dict, pair: Mapping[str, Model], who: str) -> dict:
    """The [inputs] signals, plant's first: ``{"role.input": ((t, value), ...)}``."""
    free = [f"{role}.{name}" for role in ("plant", "controller")
            for name in pair[role].free_inputs]
    for key in table:
        if key not in free:
            raise ScenarioError(f"{who}: [inputs] {key!r} is not an unconnected input; "
                                f"expected one of {free}")
    return {key: tuple((float(t), float(v)) for t, v in table[key]["steps"])
            for key in free if key in table}


def _first_value(steps, t: float, h: float) -> float:
    """The value of the piecewise-constant ``steps`` held from t (s) on."""
    value = steps[0][1]
    for t_s, v in steps:
        if t_s <= t + 1e-9 * h:
            value = v
    return value


def _number(value, who: str, *, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{who} must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ScenarioError(f"{who} must be finite, got {value!r}")
    return value


def _component(data: dict, role: str, fmus: tuple[str, ...], who: str) -> tuple[str, dict]:
    table = data[role]
    if table["fmu"] not in fmus:
        raise ScenarioError(f"{who}: [{role}] fmu {table['fmu']!r} is unknown; expected one of "
                            f"{list(fmus)}")
    return table["fmu"], _parameters(table["fmu"], table.get("parameters", {}),
                                     f"{who}: [{role}.parameters]")


def _parameters(fmu: str, given: dict, who: str) -> dict:
    defaults = MODELS[fmu].parameters
    params = dict(defaults)
    for key, value in given.items():
        if key not in defaults:
            raise ScenarioError(f"{who}: {key!r} is not a parameter of {fmu}; expected one of "
                                f"{sorted(defaults)}")
        if isinstance(defaults[key], bool):  # paper_matrices, limit_voltage, the servo's switches
            if not isinstance(value, bool):
                raise ScenarioError(f"{who}: {key} must be true or false, got {value!r}")
            params[key] = value
        else:
            params[key] = _number(value, f"{who}: {key}", allow_inf=key in _UNBOUNDED)
    return params


def _connections(table: dict, ctrl: Model, who: str) -> tuple[int, ...]:
    """Plant-output index feeding each controller input (default: same name)."""
    ctrl_inputs = ctrl.inputs
    mapping = {f"controller.{n}": f"plant.{n}" for n in ctrl_inputs}
    mapping["plant.e"] = "controller.e"
    for key, value in table.items():
        if key not in mapping:
            raise ScenarioError(f"{who}: [connections] input {key!r} is unknown; expected one of "
                                f"{sorted(mapping)}")
        allowed = ["controller.e"] if key == "plant.e" else [f"plant.{n}" for n in PLANT_OUTPUTS]
        if value not in allowed:
            raise ScenarioError(f"{who}: [connections] {key} = {value!r} is not supported; "
                                f"expected one of {allowed}")
        mapping[key] = value
    return tuple(PLANT_OUTPUTS.index(mapping[f"controller.{n}"][len("plant."):])
                 for n in ctrl_inputs)


def _check(table: dict, signals, plant_fmu: str, who: str) -> dict:
    """Per-signal (rtol, atol); ``[check]`` rtol/atol apply to all, ``[check.<signal>]`` to one."""
    pair, per_signal = schema.check_tolerances(table, plant_fmu)
    unknown = sorted(set(per_signal) - set(signals))
    if unknown:
        raise ScenarioError(f"{who}: [check.{unknown[0]}] names no signal of this scenario; "
                            f"expected one of {list(signals)}")
    return {s: per_signal.get(s, pair) for s in signals}


def _expect(table: dict, signals, who: str) -> dict:
    """The ``[expect]`` table with its defaults filled in ({} without one)."""
    if not table:
        return {}
    table = {"signal": schema.default("expect.signal"), **table}
    if table["outcome"] == "settles" and table["signal"] not in signals:
        raise ScenarioError(f"{who}: [expect] signal {table['signal']!r} is not one of "
                            f"{list(signals)}")
    return table
