"""The models this package implements a second time: the one table the reference keys on.

Every branch of the reference that differs between FMUs reads a property of an entry of
:data:`MODELS` (its role, whether a plant is the linear model, the plant outputs a controller
reads, the inputs no connection feeds, what a ``[design]`` sets), never an FMU name. The table is
the reference's own (nothing here imports ``fmu_src`` or ``harness``); tests/test_fmu_registry.py
checks it against the FMU registry: the same names and roles, parameters and defaults, inputs,
and the properties the model classes declare (harness/CONTRACT.md, "Add an FMU").

Extra models: each folder of ``$MBSS_MODEL_PATH`` (the FMU registry's extra model folders,
``os.pathsep`` separated) may hold ``<Name>_reference.py`` files, each defining ``MODEL``, a
:class:`Model`; the table then has it under ``<Name>``.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from types import MappingProxyType

from . import models
from .components import Controller, Plant
from .errors import ScenarioError
from .servo import Y_REF_START, ServoController

__all__ = ["MODELS", "MODEL_PATH_VARIABLE", "PLANT_OUTPUTS", "Model", "controllers", "plants"]

#: The environment variable naming extra model folders (the FMU registry's too).
MODEL_PATH_VARIABLE = "MBSS_MODEL_PATH"
#: The plant outputs, in the order a controller's ``inputs`` index them.
PLANT_OUTPUTS = ("y", "v", "i")
_SUFFIX = "_reference.py"


@dataclass(frozen=True)
class Model:
    """One FMU as the reference implements it.

    Attributes
    ----------
    role : {"plant", "controller"}
        The scenario table it fills.
    parameters : mapping
        ``{parameter: default}``: the FMU's parameters (a scenario may set only these).
    make : callable
        A plant: ``make(fmu, params, h) -> Plant``; a controller: ``make(fmu, params, h,
        inputs, y_ref0) -> controller`` with the interface of
        :class:`reference.components.Controller` (``inputs``: the plant-output index of each
        of its inputs; ``y_ref0``: the set point at the start time).
    linear : bool
        A plant stepped by its exact zero-order hold (the linear model, eq. 20).
    inputs : tuple of str
        A controller: the plant outputs it reads (connected by name by default).
    free_inputs : mapping
        ``{input: start value}``: its inputs that no connection feeds, which ``[inputs]`` may
        drive.
    design : {"operating_point", "set_point", None}
        What a ``[design]`` sets on it (harness/CONTRACT.md, "Designing for the plant"): the
        model and an equilibrium y_op, i_op, e_op (a plant: that equilibrium only); a
        controller designed at the equilibrium of its set point with
        ``consistent_operating_point``: the model only; None: nothing (a controller: no design).
    state_from_inputs : bool
        A controller's state that its step advances from the inputs held over the step (an
        integral of an error).
    """

    role: str
    parameters: Mapping[str, float | bool]
    make: Callable
    linear: bool = False
    inputs: tuple[str, ...] = PLANT_OUTPUTS
    free_inputs: Mapping[str, float] = field(default_factory=dict)
    design: str | None = None
    state_from_inputs: bool = False


def _state_feedback(gain: str = "place", observer: bool = False) -> Callable:
    def make(fmu, params, h, inputs, y_ref0):
        del y_ref0  # designed at y_op, i_op, e_op
        return Controller(fmu, params, h, inputs, gain=gain, observer=observer)
    return make


def _servo(fmu, params, h, inputs, y_ref0):
    return ServoController(fmu, params, h, inputs, y_ref0)


_PARAMETERS = models.FMU_PARAMETERS
_FORCE = {"f_d": 0.0}
_BUILT_IN = {
    "MaglevPlant": Model("plant", _PARAMETERS["MaglevPlant"], Plant, free_inputs=_FORCE),
    "MaglevLinearPlant": Model("plant", _PARAMETERS["MaglevLinearPlant"],
                               partial(Plant, linear=True), linear=True, free_inputs=_FORCE,
                               design="operating_point"),
    "MaglevStateFeedback": Model("controller", _PARAMETERS["MaglevStateFeedback"],
                                 _state_feedback(), design="operating_point"),
    "MaglevLQR": Model("controller", _PARAMETERS["MaglevLQR"], _state_feedback("lqr"),
                       design="operating_point"),
    "MaglevObserverController": Model("controller", _PARAMETERS["MaglevObserverController"],
                                      _state_feedback(observer=True), inputs=("y",),
                                      design="operating_point"),
    "MaglevServoController": Model("controller", _PARAMETERS["MaglevServoController"], _servo,
                                   free_inputs={"y_ref": Y_REF_START}, design="set_point",
                                   state_from_inputs=True),
}


def extra_models(environ: Mapping[str, str] = os.environ) -> dict[str, Model]:
    """The models of the ``<Name>_reference.py`` files in the folders of ``$MBSS_MODEL_PATH``
    (one that does not exist is left out). A name implemented already keeps its first model,
    with a warning; a file without a valid ``MODEL`` is a ScenarioError."""
    found: dict[str, Model] = {}
    for folder in (Path(p) for p in environ.get(MODEL_PATH_VARIABLE, "").split(os.pathsep) if p):
        for path in sorted(folder.glob(f"*{_SUFFIX}")):
            name = path.name[:-len(_SUFFIX)]
            if name in _BUILT_IN or name in found:
                warnings.warn(f"{path}: {name} is implemented already; this one is left out "
                              "(expected one reference model per name)", stacklevel=2)
                continue
            spec = importlib.util.spec_from_file_location(f"reference_model_{name}", path)
            module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            model = getattr(module, "MODEL", None)
            if not isinstance(model, Model) or model.role not in ("plant", "controller"):
                raise ScenarioError(f"{path}: expected MODEL = reference.implemented.Model(...) "
                                    "with role 'plant' or 'controller'")
            found[name] = model
    return found


#: ``{FMU name: Model}``: the built-in models, then those of ``$MBSS_MODEL_PATH``.
MODELS = MappingProxyType({**_BUILT_IN, **extra_models()})


def plants() -> tuple[str, ...]:
    """The plant FMUs of :data:`MODELS`, in table order."""
    return tuple(n for n, m in MODELS.items() if m.role == "plant")


def controllers() -> tuple[str, ...]:
    """The controller FMUs of :data:`MODELS`, in table order."""
    return tuple(n for n, m in MODELS.items() if m.role == "controller")
