"""Scenario TOML files (harness/CONTRACT.md schema) -> a :class:`Scenario` to simulate.

Read with :mod:`tomllib` directly and validated against the one scenario schema
(:mod:`reference.schema`, which the harness's reader uses too); nothing from ``harness`` is
imported.  On top of the schema this reader checks what only the FMUs' interfaces decide: the
FMU names, their parameters, the connections and the signals named in ``[check.<signal>]`` and
``[expect]``.  Parameters a scenario omits take the FMU's documented default
(:data:`reference.models.FMU_PARAMETERS`).  Every error is a
:class:`~reference.errors.ScenarioError` whose message starts with the scenario name, then the
offending table or key.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10 (pyproject allows it)
    import tomli as tomllib

import numpy as np

from reference import models, schema
from reference.errors import DivergenceError, ScenarioError
from reference.servo import SERVO_FMU, Y_REF_START, ServoController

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
# The FMUs this package implements a second time, by role (a test checks them against the FMU
# scripts in fmu_src/, the registry of the FMUs).
PLANT_FMUS = ("MaglevPlant", "MaglevLinearPlant")
CONTROLLER_FMUS = ("MaglevStateFeedback", "MaglevObserverController", "MaglevLQR", SERVO_FMU)
PLANT_OUTPUTS = ("y", "v", "i")
# The inputs no connection feeds, which [inputs] may drive, and their start values.
FREE_INPUTS = {"plant.f_d": 0.0, "controller.y_ref": Y_REF_START}
_UNBOUNDED = {"e_min", "e_max"}


@dataclass(frozen=True, eq=False)
class Plant:
    """One plant FMU, stepped exactly over a hold interval h (s).

    Internal state ``s`` (3,): the absolute state for MaglevPlant, the deviation dx for
    MaglevLinearPlant; :meth:`output` always returns the absolute (y, v, i).
    """

    fmu: str
    params: dict
    h: float
    linear: bool = field(init=False)
    A: np.ndarray | None = field(init=False, default=None)
    B: np.ndarray | None = field(init=False, default=None)
    Ad: np.ndarray | None = field(init=False, default=None)
    Bd: np.ndarray | None = field(init=False, default=None)
    Fd: np.ndarray | None = field(init=False, default=None)  # ZOH of the force f_d (N)
    x_op: np.ndarray = field(init=False)

    def __post_init__(self):
        p = self.params
        set_ = object.__setattr__  # frozen dataclass: derived fields are set once, here
        set_(self, "linear", self.fmu == "MaglevLinearPlant")
        set_(self, "_f", models.maglev_rhs(p))
        if self.linear:
            A, B = models.plant_matrices(p)
            Ad, Bd = models.zoh(A, B, self.h)
            _, Fd = models.zoh(A, np.array([[0.0], [1.0 / p["M"]], [0.0]]), self.h)
            for name, value in (("A", A), ("B", B[:, 0]), ("Ad", Ad), ("Bd", Bd[:, 0]),
                                ("Fd", Fd[:, 0])):
                set_(self, name, value)
            set_(self, "x_op", np.array([p["y_op"], 0.0, p["i_op"]]))
        else:
            set_(self, "x_op", np.zeros(3))

    @property
    def y_min(self) -> float:
        return self.params["y_min"]

    def initial_state(self) -> np.ndarray:
        p = self.params
        return np.array([p["y_start"], p["v_start"], p["i_start"]]) - self.x_op

    def output(self, s: np.ndarray) -> np.ndarray:
        return self.x_op + s if self.linear else s

    def step(self, s: np.ndarray, e: float, f_d: float = 0.0) -> tuple[np.ndarray, bool]:
        """Advance one hold interval with e (V) and the force f_d (N) held; returns (state,
        contact at the end)."""
        if self.linear:
            s_new = self.Ad @ s + self.Bd * (e - self.params["e_op"])
            return (s_new + self.Fd * f_d if f_d else s_new), False
        f = models.maglev_rhs(self.params, f_d) if f_d else self._f
        try:
            x = models.advance_nonlinear(f, s, e, self.h)
            if x[0] > self.y_min + models.CONTACT_MARGIN:
                return x, False
        except DivergenceError:
            pass  # e.g. the free flight ran through the face towards the y = 0 singularity
        return models.advance_with_contact(f, s, e, self.h, self.params, f_d=f_d)

    def deriv(self, s: np.ndarray, e: float, f_d: float = 0.0) -> np.ndarray:
        if self.linear:
            return (self.A @ s + self.B * (e - self.params["e_op"])
                    + np.array([0.0, f_d / self.params["M"], 0.0]))
        return (models.maglev_rhs(self.params, f_d) if f_d else self._f)(0.0, s, e)

    def held_current_deriv(self, i: float, e: float) -> float:
        """i' (A/s) while the ball is held at the face (nonlinear plant only)."""
        p = self.params
        return (p["y_min"] / p["L"]) * (e - p["R"] * i)


@dataclass(frozen=True, eq=False)
class Controller:
    """One controller FMU: gains designed on its own (A, B); ``inputs`` index plant outputs.

    Uniform interface for both kinds (and :class:`reference.servo.ServoController`):
    ``output(z, xin, ext) -> (e, extra)`` where ``extra`` is () or (y_hat, v_hat, i_hat);
    ``step(z, e, xin, ext) -> z``; ``deriv(z, e, xin, ext) -> z'``; ``ext``, the held
    [inputs] values, is not used by these three.  ``z`` is
    the observer's deviation estimate (3,), None for the static controllers.
    """

    fmu: str
    params: dict
    h: float
    inputs: tuple[int, ...]
    observer: bool = field(init=False)
    K: np.ndarray = field(init=False)
    G: np.ndarray | None = field(init=False, default=None)

    def __post_init__(self):
        p, who = self.params, f"controller {self.fmu}"
        set_ = object.__setattr__
        A, B = models.plant_matrices(p)
        set_(self, "observer", self.fmu == "MaglevObserverController")
        set_(self, "_A", A)
        set_(self, "_B", B[:, 0])
        set_(self, "x_op", np.array([p["y_op"], 0.0, p["i_op"]]))
        if self.fmu == "MaglevLQR":
            Q = np.diag([p["Q1"], p["Q2"], p["Q3"]])
            set_(self, "K", models.lqr_gain(A, B, Q, p["Ru"], who=who))
        else:
            set_(self, "K", models.place_gain(A, B, [p["p1"], p["p2"], p["p3"]], who=who))
        if self.observer:
            G = models.observer_gain(A, models.C_OUT, [p["q1"], p["q2"], p["q3"]], who=who)
            Phi, Gam = models.observer_zoh(A, B, models.C_OUT, G, self.h)
            set_(self, "G", G)
            set_(self, "_Ao", A + np.outer(G, models.C_OUT.ravel()))
            set_(self, "_Phi", Phi)
            set_(self, "_Gam", Gam)

    @property
    def feedthrough(self) -> bool:
        return not self.observer

    @property
    def n_state(self) -> int:
        """Length of the controller state z (0: none)."""
        return 3 if self.observer else 0

    @property
    def output_names(self) -> tuple[str, ...]:
        return ("e", "y_hat", "v_hat", "i_hat") if self.observer else ("e",)

    def initial_state(self) -> np.ndarray | None:
        if not self.observer:
            return None
        p = self.params
        if p["estimate_from_operating_point"]:
            return np.array([0.0, p["v_hat_start"], 0.0])
        return np.array([p["y_hat_start"], p["v_hat_start"], p["i_hat_start"]]) - self.x_op

    def _voltage(self, dx: np.ndarray) -> float:
        p = self.params
        return models.clip_voltage(p["e_op"] + float(self.K @ dx), p["e_min"], p["e_max"],
                                   limit=p["limit_voltage"])

    def output(self, z, xin, ext=None) -> tuple[float, tuple]:
        if self.observer:
            return self._voltage(z), tuple(self.x_op + z)
        return self._voltage(xin - self.x_op), ()

    def step(self, z, e: float, xin, ext=None):
        if not self.observer:
            return None
        p = self.params
        return self._Phi @ z + self._Gam @ np.array([e - p["e_op"], xin[0] - p["y_op"]])

    def deriv(self, z, e: float, xin, ext=None):
        if not self.observer:
            return None
        p = self.params
        return self._Ao @ z + self._B * (e - p["e_op"]) - self.G * (xin[0] - p["y_op"])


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
    inputs = _connections(data.get("connections", {}), ctrl_fmu, who)
    driven = _inputs(data.get("inputs", {}), ctrl_fmu, who)
    y_ref = driven.get("controller.y_ref")  # the servo design's set point: the value at t0
    y_ref0 = Y_REF_START if y_ref is None else _first_value(y_ref, t0, h)
    if "design" in data:
        _apply_design(data, {"plant": plant_params, "controller": ctrl_params},
                      (plant_fmu, ctrl_fmu), y_ref0, who)
    plant = Plant(plant_fmu, plant_params, h)
    if ctrl_fmu == SERVO_FMU:
        controller = ServoController(ctrl_fmu, ctrl_params, h, inputs, y_ref0)
    else:
        controller = Controller(ctrl_fmu, ctrl_params, h, inputs)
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


def _apply_design(data: dict, params: dict, fmus: tuple[str, str], y_ref0: float,
                  who: str) -> None:
    """Write the parameters of ``[design]`` into ``params`` (by role; see the schema's notes):
    the controller's M, K, R, L, g from the plant, paper_matrices = false and a consistent
    operating point (a linear plant's follows); the servo with consistent_operating_point
    gets the model only. A value the file gives otherwise is an error."""
    table, (plant_fmu, ctrl_fmu) = data["design"], fmus
    mode, plant, ctrl = table["operating_point"], params["plant"], params["controller"]
    wrong = "e_op" if mode == "keep_gap" else "y_op"
    if wrong in table:
        raise ScenarioError(f"{who}: [design] {wrong} is computed with {mode}; give "
                            f"{'y_op' if wrong == 'e_op' else 'e_op'} instead")
    new = {("controller", n): plant[n] for n in ("M", "K", "R", "L", "g")}
    if ctrl_fmu == SERVO_FMU and ctrl["consistent_operating_point"]:
        if mode != "keep_gap" or "y_op" in table:
            raise ScenarioError(f"{who}: [design] {SERVO_FMU} designs at the equilibrium of its "
                                "y_ref; expected operating_point = keep_gap without y_op")
        point = _design_point("keep_gap", plant, y_ref0, who)
    else:
        kept = "y_op" if mode == "keep_gap" else "e_op"
        point = _design_point(mode, plant, float(table.get(kept, ctrl[kept])), who)
        new.update({("controller", n): v for n, v in zip(("y_op", "i_op", "e_op"), point)})
        if ctrl_fmu != SERVO_FMU:
            new["controller", "paper_matrices"] = False
    if plant_fmu == "MaglevLinearPlant":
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


def _inputs(table: dict, ctrl_fmu: str, who: str) -> dict:
    """The [inputs] signals, plant's first: ``{"role.input": ((t, value), ...)}``."""
    free = [k for k in FREE_INPUTS if k != "controller.y_ref" or ctrl_fmu == SERVO_FMU]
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
    defaults = models.FMU_PARAMETERS[fmu]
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


def _connections(table: dict, ctrl_fmu: str, who: str) -> tuple[int, ...]:
    """Plant-output index feeding each controller input (default: same name)."""
    ctrl_inputs = ("y",) if ctrl_fmu == "MaglevObserverController" else PLANT_OUTPUTS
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
