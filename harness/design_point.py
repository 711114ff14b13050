"""Design for this plant at this gap: ``[design]`` or ``--design`` as plain FMU parameters.

A design on the plant's model sets the controller's model parameters (M, K, R, L, g) to the
plant's, ``paper_matrices = false`` (the analytic Jacobian: the paper's printed matrices are
those of the nominal rig), and a consistent operating point, an equilibrium of eq. 9:

* ``keep_gap``: the gap ``y_op`` is kept (the design's, else the controller's);
  ``i_op = y_op sqrt(M g / K)``, ``e_op = R i_op``;
* ``keep_voltage``: the voltage ``e_op`` is kept (the design's, else the controller's);
  ``i_op = e_op / R``, ``y_op = i_op sqrt(K / (M g))``.

What a design sets on each FMU is what its model class declares as ``DESIGN``
(:func:`harness.registry.declared`): a plant with ``"operating_point"`` (the linear plant) gets
the same ``y_op``, ``i_op``, ``e_op``; a controller with ``"set_point"`` (the servo) and
``consistent_operating_point = true`` designs at the equilibrium of its own ``y_ref``: it gets
the model parameters only; a controller that declares ``None`` has no model-based design and a
design for it is refused. Both FMUs still receive plain parameters only, so each stays usable
alone; :func:`derive` is the one computation (:mod:`reference.scenario` makes it a second time,
independently). A parameter the design sets that is also given (in the scenario file or by
``--set``) with another value is an error naming both.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from .errors import ScenarioValueError, UsageError
from .registry import declared
from .scenario import Design, Scenario

__all__ = ["MODEL_PARAMETERS", "DesignError", "defaults_of", "derive",
           "design_overrides", "designed_parameters", "fmu_defaults",
           "with_design", "operating_point", "y_ref_start"]

#: The physical parameters of eq. 9 a design copies from the plant: kg, N m^2/A^2, ohm, H, m/s^2.
MODEL_PARAMETERS = ("M", "K", "R", "L", "g")
#: Values within this relative distance of the design's count as the same (no conflict).
SAME = 1e-9


class DesignError(ScenarioValueError):
    """A design that cannot be made (a parameter out of range, a conflict, a bad mode)."""


def operating_point(mode: str, *, M: float, K: float, R: float, g: float,
                    y_op: float | None = None, e_op: float | None = None
                    ) -> tuple[float, float, float]:
    """The equilibrium ``(y_op [m], i_op [A], e_op [V])`` of eq. 9 that ``mode`` keeps.

    Raises DesignError for a parameter that is not positive and finite (M, K, R, g, and the
    kept y_op or e_op).
    """
    for name, value in (("M", M), ("K", K), ("R", R), ("g", g)):
        if not (math.isfinite(value) and value > 0):
            raise DesignError(f"{name}: the design needs a positive finite {name}, got {value!r}")
    kept, name = (y_op, "y_op") if mode == "keep_gap" else (e_op, "e_op")
    if mode not in ("keep_gap", "keep_voltage"):
        raise DesignError(f"operating_point: expected keep_gap or keep_voltage, got {mode!r}")
    if kept is None or not (math.isfinite(kept) and kept > 0):
        raise DesignError(f"{name}: {mode} needs a positive finite {name}, got {kept!r}")
    if mode == "keep_gap":
        i_op = y_op * math.sqrt(M * g / K)
        return y_op, i_op, R * i_op
    i_op = e_op / R
    return i_op * math.sqrt(K / (M * g)), i_op, e_op


def derive(design: Design, *, plant_fmu: str, plant: Mapping[str, object], controller_fmu: str,
           controller: Mapping[str, object], y_ref0: float) -> dict[str, object]:
    """The parameters ``design`` sets, ``{"controller.M": 0.25, ..., "plant.y_op": ...}``.

    ``plant`` and ``controller`` are the parameters in force (FMU defaults, the scenario's,
    the overrides); ``y_ref0`` [m] the set point at the start time of a ``"set_point"``
    controller.
    """
    kind = declared(controller_fmu, "controller")["DESIGN"]
    if kind is None:
        raise DesignError(f"{design.source}: {controller_fmu} has no model-based design (its "
                          "model class declares DESIGN = None); expected no [design] table and "
                          "no --design for it")
    model = {name: float(plant[name]) for name in MODEL_PARAMETERS}
    out = {f"controller.{name}": value for name, value in model.items()}
    if kind == "set_point" and bool(controller["consistent_operating_point"]):
        if design.operating_point != "keep_gap" or design.y_op is not None \
                or design.e_op is not None:
            raise DesignError(
                f"{design.source}: {controller_fmu} designs at the equilibrium of its y_ref "
                "(consistent_operating_point = true); expected operating_point = keep_gap "
                "without y_op or e_op (the set point is y_ref)")
        point = operating_point("keep_gap", **_rig(model), y_op=y_ref0)
    else:
        _check_kept(design)
        y_op = design.y_op if design.y_op is not None else float(controller["y_op"])
        e_op = design.e_op if design.e_op is not None else float(controller["e_op"])
        point = operating_point(design.operating_point, **_rig(model), y_op=y_op, e_op=e_op)
        out.update({f"controller.{n}": v for n, v in zip(("y_op", "i_op", "e_op"), point)})
        if "paper_matrices" in controller:
            out["controller.paper_matrices"] = False
    if declared(plant_fmu, "plant")["DESIGN"] == "operating_point":
        out.update({f"plant.{n}": v for n, v in zip(("y_op", "i_op", "e_op"), point)})
    return out


def _rig(model: Mapping[str, float]) -> dict[str, float]:
    return {name: model[name] for name in ("M", "K", "R", "g")}


def _check_kept(design: Design) -> None:
    if design.operating_point == "keep_gap" and design.e_op is not None:
        raise DesignError(f"{design.source}: e_op is computed when keeping the gap; give y_op "
                          "(or operating_point = keep_voltage)")
    if design.operating_point == "keep_voltage" and design.y_op is not None:
        raise DesignError(f"{design.source}: y_op is computed when keeping the voltage; give "
                          "e_op (or operating_point = keep_gap)")


def defaults_of(variables) -> dict[str, object]:
    """The start values of an FMU's variables, typed (``variables``: a mapping or iterable of
    model-description variables with ``name``, ``type``, ``start``)."""
    items = variables.values() if isinstance(variables, Mapping) else variables
    typed = {}
    for v in items:
        if v.start is None or v.start == "":
            continue
        if v.type == "Boolean":
            typed[v.name] = str(v.start).lower() in ("true", "1")
        elif v.type in ("Real", "Float64"):
            typed[v.name] = float(v.start)
    return typed


def fmu_defaults(scenario: Scenario, *, fmu_dir=None) -> dict[str, dict[str, object]]:
    """``{role: {name: start value}}`` of the scenario's two FMUs (from their descriptions)."""
    from .describe import describe_roles

    return {role: defaults_of(fmu.variables)
            for role, fmu in describe_roles(scenario, fmu_dir=fmu_dir).items()}


def y_ref_start(scenario: Scenario, default: float) -> float:
    """The servo's set point at the start time [m]: the scenario's [inputs] y_ref, else
    ``default`` (the FMU's start value)."""
    steps = scenario.inputs.get("controller.y_ref")
    if not steps:
        return default
    value = steps[0][1]
    for t, v in steps:
        if t <= scenario.start_time + 1e-9 * scenario.step:
            value = v
    return value


def _derived(design: Design, scenario: Scenario, params: Mapping[str, Mapping],
             defaults: Mapping[str, Mapping]) -> dict[str, object]:
    force = {role: {**defaults[role], **params[role]} for role in ("plant", "controller")}
    return derive(design, plant_fmu=scenario.plant.fmu, plant=force["plant"],
                  controller_fmu=scenario.controller.fmu, controller=force["controller"],
                  y_ref0=y_ref_start(scenario, float(defaults["controller"].get("y_ref", 0.06))))


def designed_parameters(scenario: Scenario, params: Mapping[str, Mapping],
                        defaults: Mapping[str, Mapping]) -> dict[str, dict]:
    """``params`` (``{role: {name: value}}``, the scenario's with the overrides) with the
    scenario's ``[design]`` applied (unchanged without one); ``defaults`` the FMUs' start
    values by role. Raises DesignError for a given value the design contradicts."""
    out = {role: dict(values) for role, values in params.items()}
    if scenario.design is None:
        return out
    for key, value in _derived(scenario.design, scenario, params, defaults).items():
        role, _, name = key.partition(".")
        if name in out[role] and not _same(out[role][name], value):
            raise DesignError(
                f"{key}: {scenario.design.source} (operating_point = "
                f"{scenario.design.operating_point}) sets it to {value!r}, but it is given as "
                f"{out[role][name]!r}; remove one of them")
        out[role][name] = value
    return out


def design_overrides(scenario: Scenario, mode: str, overrides: Mapping[str, object],
                     defaults: Mapping[str, Mapping]) -> dict[str, object]:
    """``overrides`` with those of ``--design MODE`` added: the design is made once, on the
    scenario's plant with ``overrides``; the scenario file's values it replaces are replaced,
    an override it contradicts is an error (UsageError)."""
    if scenario.design is not None:
        raise UsageError(f"--design {mode}: scenario '{scenario.name}' has a [design] table "
                         f"already (operating_point = {scenario.design.operating_point})")
    params = {role: dict(getattr(scenario, role).parameters) for role in ("plant", "controller")}
    for key, value in overrides.items():
        role, _, name = key.partition(".")
        if role in params:
            params[role][name] = value
    design = Design(operating_point=mode, source=f"--design {mode}")
    derived = _derived(design, scenario, params, defaults)
    for key, value in derived.items():
        if key in overrides and not _same(overrides[key], value):
            raise UsageError(f"--set {key}={overrides[key]!r}: --design {mode} sets {key} to "
                             f"{value!r}; give one of them")
    return {**overrides, **derived}


def with_design(scenario: Scenario, mode: str | None, overrides: Mapping[str, object], *,
                fmu_dir=None) -> dict[str, object]:
    """``overrides`` with those of ``--design MODE`` (:func:`design_overrides`; None: as
    they are)."""
    if mode is None:
        return dict(overrides)
    return design_overrides(scenario, mode, overrides, fmu_defaults(scenario, fmu_dir=fmu_dir))


def _same(given: object, value: object) -> bool:
    if isinstance(value, bool) or isinstance(given, bool):
        return given is value
    try:
        return abs(float(given) - float(value)) <= SAME * max(abs(float(value)), 1e-300)
    except (TypeError, ValueError):
        return False
