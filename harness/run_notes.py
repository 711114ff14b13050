"""What a run's summary says about its design, and the warnings a control engineer needs.

:func:`run_notes` returns :class:`RunNotes`: the lines saying what the controller's design was
made on (its model parameters, or the paper's printed matrices, and its operating point, as
read back from the FMU) and one warning line each for

* the controller's model differing from the plant's (the values side by side);
* an operating point that is not an equilibrium of the plant (the residual acceleration
  ``g - K i_op^2 / (M y_op^2)`` in m/s^2 and the residual voltage ``e_op - R i_op`` in V);
* parameters set (away from the FMU's default) that have no effect in this configuration;
* voltage, current or gap beyond physical sanity during the run (``[sanity]``; the gap also
  below the plant's ``y_min``, the magnet face).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .design_point import MODEL_PARAMETERS, y_ref_start
from .overrides import configure
from .registry import declared
from .result import SimulationResult
from .scenario import Scenario

__all__ = ["NO_EFFECT", "RunNotes", "in_force", "run_notes"]

UNITS = {"M": "kg", "K": "N m^2/A^2", "R": "ohm", "L": "H", "g": "m/s^2", "y_op": "m",
         "i_op": "A", "e_op": "V"}
NOMINAL = {"M": 0.2, "K": 0.01, "R": 10.0, "L": 0.5, "g": 9.8}  # eq. 9's rig, eq. 20's matrices
#: An operating point with a residual below these is an equilibrium (m/s^2, V).
RESIDUAL_ACCELERATION, RESIDUAL_VOLTAGE = 1e-9, 1e-9

#: (role, switch, value that leaves them unused, names, why): parameters that have no effect
#: while the switch, a parameter of the FMU, has that value.
NO_EFFECT = (
    ("plant", "paper_matrices", True, MODEL_PARAMETERS,
     "the linear plant then runs the paper's printed matrices (eq. 20)"),
    ("controller", "paper_matrices", True, MODEL_PARAMETERS,
     "the design then uses the paper's printed matrices (eq. 20)"),
    ("controller", "limit_voltage", False, ("e_min", "e_max", "anti_windup"),
     "the voltage is not limited"),
    ("controller", "consistent_operating_point", True,
     ("y_op", "i_op", "e_op"), "the servo designs at the equilibrium of its y_ref"),
    ("controller", "use_lqr", True, ("p1", "p2", "p3", "p4"),
     "the servo's gains are then LQR's"),
    ("controller", "use_lqr", False, ("Q1", "Q2", "Q3", "Qz", "Ru"),
     "the servo's gains are then placed poles'"),
    ("controller", "estimate_from_operating_point", True,
     ("y_hat_start", "i_hat_start"), "the estimate then starts at the operating point"),
)


@dataclass(frozen=True)
class RunNotes:
    """``design``: lines saying what the design was made on; ``warnings``: one line each;
    ``switches``: the Booleans in force, by role (``{"controller": {"use_lqr": True}}``);
    ``set_point``: the servo's y_ref [m] when no [inputs] drive it (its start value, which the
    servo regulates to; y_op has no effect there), else None."""

    design: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    switches: dict = field(default_factory=dict)
    set_point: float | None = None


def in_force(scenario: Scenario, defaults: Mapping[str, Mapping]) -> tuple[dict, dict]:
    """``(set, force)`` by role: the parameters ``scenario`` sets (a configured one's tables;
    a ``[design]`` not yet made is made, :func:`harness.overrides.configure`) and those in
    force (the FMU defaults under them)."""
    if scenario.design is not None:
        scenario = configure(scenario, defaults=defaults)
    given = {role: dict(getattr(scenario, role).parameters) for role in ("plant", "controller")}
    return given, {role: {**defaults[role], **given[role]} for role in given}


def run_notes(result: SimulationResult, scenario: Scenario,
              defaults: Mapping[str, Mapping]) -> RunNotes:
    """The notes of ``result``, run from ``scenario`` (the configured one, or one as read);
    ``defaults`` are the FMUs' start values by role (:func:`harness.design_point.defaults_of`)."""
    given, force = in_force(scenario, defaults)
    for role in force:  # the values the FMUs report win (they are what ran)
        force[role].update(result.parameters.get(role, {}))
    ctrl_fmu = scenario.controller.fmu
    switches = {role: {n: v for n, v in values.items() if isinstance(v, bool)}
                for role, values in force.items()}
    others = [*_no_effect(scenario, given, force, defaults),
              *_sanity(result, scenario, force["plant"])]
    if _design_kind(scenario) is None:
        return RunNotes(design=[f"none: {ctrl_fmu} has no model-based design (its model class "
                                "declares DESIGN = None)"], warnings=others, switches=switches)
    point = _operating_point(scenario, force["controller"], defaults)
    plant_model = _plant_model(force["plant"])
    warnings = [*_model_warning(scenario, force), *_equilibrium_warning(plant_model, point),
                *others]
    servo_ref = _design_kind(scenario) == "set_point" and "controller.y_ref" not in scenario.inputs
    return RunNotes(design=_design_lines(scenario, force["controller"], point),
                    warnings=warnings, switches=switches,
                    set_point=float(defaults["controller"].get("y_ref", 0.06)) if servo_ref
                    else None)


def _design_kind(scenario: Scenario) -> str | None:
    """The controller's declared DESIGN (harness.registry.declared)."""
    return declared(scenario.controller.fmu, "controller")["DESIGN"]


def _at_set_point(scenario: Scenario, ctrl: Mapping) -> bool:
    """Whether the controller designs at the equilibrium of its set point y_ref."""
    return _design_kind(scenario) == "set_point" and bool(ctrl.get("consistent_operating_point"))


def _controller_model(ctrl: Mapping) -> dict[str, float]:
    """The model the controller designs on: the paper's matrices stand for the nominal rig."""
    paper = bool(ctrl.get("paper_matrices"))
    return dict(NOMINAL) if paper else {n: float(ctrl[n]) for n in MODEL_PARAMETERS}


def _plant_model(plant: Mapping) -> dict[str, float]:
    paper = bool(plant.get("paper_matrices"))  # a parameter of the linear plant only
    return dict(NOMINAL) if paper else {n: float(plant[n]) for n in MODEL_PARAMETERS}


def _operating_point(scenario: Scenario, ctrl: Mapping, defaults) -> tuple[float, float, float]:
    """The controller's linearisation point (y [m], i [A], e [V])."""
    if _at_set_point(scenario, ctrl):
        y = y_ref_start(scenario, float(defaults["controller"].get("y_ref", 0.06)))
        i = y * math.sqrt(ctrl["M"] * ctrl["g"] / ctrl["K"])
        return y, i, ctrl["R"] * i
    return float(ctrl["y_op"]), float(ctrl["i_op"]), float(ctrl["e_op"])


def _design_lines(scenario: Scenario, ctrl: Mapping, point) -> list[str]:
    if bool(ctrl.get("paper_matrices")):
        model = "the paper's printed matrices (eq. 20; the nominal rig at 0.06 m, 0.8 A)"
    else:
        model = "the analytic Jacobian of " + _values({n: ctrl[n] for n in MODEL_PARAMETERS})
    y, i, e = point
    if _at_set_point(scenario, ctrl):
        where = f"at the equilibrium of y_ref(t0) = {y:.6g} m: i = {i:.6g} A, e = {e:.6g} V"
    else:
        where = f"at y_op = {y:.6g} m, i_op = {i:.6g} A, e_op = {e:.6g} V"
    design = (scenario.origin or scenario).design
    source = "" if design is None else f" ([design] operating_point = {design.operating_point})"
    return [f"on {model}", where + source]


def _values(values: Mapping[str, float]) -> str:
    return ", ".join(f"{n} = {float(v):.6g} {UNITS.get(n, '')}".rstrip()
                     for n, v in values.items())


def _differs(a: float, b: float) -> bool:
    return abs(a - b) > 1e-9 * max(abs(a), abs(b))


def _model_warning(scenario: Scenario, force: Mapping) -> list[str]:
    ctrl_model = _controller_model(force["controller"])
    plant_model = _plant_model(force["plant"])
    diffs = [f"{n} = {ctrl_model[n]:.6g} vs {plant_model[n]:.6g} {UNITS[n]}"
             for n in MODEL_PARAMETERS if _differs(ctrl_model[n], plant_model[n])]
    if declared(scenario.plant.fmu, "plant")["DESIGN"] == "operating_point":
        diffs += [f"{n} = {float(force['controller'][n]):.6g} vs {float(force['plant'][n]):.6g} "
                  f"{UNITS[n]}" for n in ("y_op", "i_op", "e_op")
                  if _design_kind(scenario) != "set_point"
                  and _differs(float(force["controller"][n]), float(force["plant"][n]))]
    if not diffs:
        return []
    return [f"the controller's model differs from the plant's (controller vs plant): "
            f"{', '.join(diffs)}; to design on the plant: --design keep_gap or a [design] table"]


def _equilibrium_warning(plant: Mapping, point) -> list[str]:
    y, i, e = point
    p = {n: float(plant[n]) for n in MODEL_PARAMETERS}
    if not (y > 0 and p["M"] > 0):
        return [f"the operating point y = {y:.6g} m is not a gap (expected y > 0)"]
    accel = p["g"] - p["K"] * i ** 2 / (p["M"] * y ** 2)
    volts = e - p["R"] * i
    parts = []
    if abs(accel) > RESIDUAL_ACCELERATION * p["g"]:
        parts.append(f"residual acceleration g - K i^2/(M y^2) = {accel:.4g} m/s^2")
    if abs(volts) > RESIDUAL_VOLTAGE * max(abs(e), 1.0):
        parts.append(f"residual voltage e - R i = {volts:.4g} V")
    if not parts:
        return []
    return [f"the operating point (y = {y:.6g} m, i = {i:.6g} A, e = {e:.6g} V) is not an "
            f"equilibrium of the plant: {', '.join(parts)}"]


def _no_effect(scenario: Scenario, given: Mapping, force: Mapping, defaults) -> list[str]:
    lines = []
    drives_force = any(v for _, v in scenario.inputs.get("plant.f_d", ()))
    for role, switch, unused_when, names, why in NO_EFFECT:
        if switch not in force[role] or bool(force[role][switch]) != unused_when:
            continue
        shown = [n for n in names if n in given[role] and n in defaults[role]
                 and given[role][n] != defaults[role][n]
                 and not (role == "plant" and n == "M" and drives_force)]  # M scales f_d
        if shown:
            values = ", ".join(f"{role}.{n} = {given[role][n]!r}" for n in shown)
            lines.append(f"{values}: no effect, because {switch} = "
                         f"{str(unused_when).lower()} ({why})")
    return lines


def _sanity(result: SimulationResult, scenario: Scenario, plant: Mapping) -> list[str]:
    arr, names, s = result.array, result.names, scenario.sanity
    checks = [("|e|", "e", np.abs, s.e_abs_max, "V", "[sanity] e_abs_max"),
              ("|i|", "i", np.abs, s.i_abs_max, "A", "[sanity] i_abs_max"),
              ("y", "y", None, s.y_max, "m", "[sanity] y_max")]
    lines = []
    for label, col, f, limit, unit, key in checks:
        if col not in names or not len(arr):
            continue
        values = f(arr[col]) if f is not None else arr[col]
        lines += _beyond(arr["time"], values, limit, label, unit, key, above=True)
    y_min = plant.get("y_min")
    if "y" in names and len(arr) and y_min is not None:
        lines += _beyond(arr["time"], arr["y"], float(y_min), "y", "m",
                         "the plant's y_min, the magnet face", above=False)
    return lines


def _beyond(t, values, limit: float, label: str, unit: str, key: str, *, above: bool):
    outside = values > limit if above else values < limit - 1e-12 * max(abs(limit), 1.0)
    hits = np.flatnonzero(outside)
    if not hits.size:
        return []
    worst = hits[np.argmax(values[hits])] if above else hits[np.argmin(values[hits])]
    side = "above" if above else "below"
    return [f"{label} beyond physical sanity: {side} {limit:g} {unit} ({key}) from "
            f"t = {t[hits[0]]:g} s, {'peak' if above else 'lowest'} {values[worst]:.4g} {unit} "
            f"at t = {t[worst]:g} s"]
