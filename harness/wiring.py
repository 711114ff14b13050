"""What two FMUs look like from outside, and how the harness wires them (no FMU is loaded here).

Everything in this module works on model descriptions only, so the master, the session and the
SSP writer (:mod:`harness.ssp`) check a scenario the same way before anything is instantiated:

* :class:`FMUInterface` -- the variables of one FMU and its Real/Boolean inputs and outputs
  (an FMI 3.0 ``Float64`` is a Real here: :func:`kind`);
* :func:`check_parameters` -- a scenario's parameter values against the FMU's parameters;
* :func:`default_connections` and :func:`plan_connections` -- which output feeds which input;
* :func:`column_names` -- the columns of the recorded trace.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from .errors import ScenarioTypeError, UnknownParameterError, UnknownVariableError, nearest
from .scenario import accepts

__all__ = [
    "ROLES",
    "Connection",
    "FMUInterface",
    "check_parameters",
    "column_names",
    "default_connections",
    "kind",
    "plan_connections",
]

#: The two FMUs of every scenario, in the order they are set up, stepped and recorded.
ROLES = ("plant", "controller")

#: The harness's kind of each FMI 3.0 type (FMI 2.0 names its types by kind already).
_FMI3_KINDS = {"Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer",
               "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer",
               "Int64": "Integer", "UInt64": "Integer"}


def kind(fmi_type: str) -> str:
    """The FMI 2.0 name of a variable's type: ``"Real"`` for FMI 3.0's ``"Float64"``, ...;
    an FMI 2.0 type (and Boolean, String, Enumeration of both) is its own."""
    return _FMI3_KINDS.get(fmi_type, fmi_type)


@dataclass(frozen=True)
class Connection:
    """Input ``dst_role.dst`` takes its value from output ``src_role.src`` at every exchange."""

    dst_role: str
    dst: str
    src_role: str
    src: str

    def __str__(self) -> str:
        return f"{self.dst_role}.{self.dst} <- {self.src_role}.{self.src}"


@dataclass(frozen=True)
class FMUInterface:
    """The variables of one FMU as its model description declares them.

    Attributes
    ----------
    name : str
        The model identifier (e.g. ``"MaglevPlant"``).
    variables : mapping
        ``{name: fmpy ScalarVariable}`` of every model variable.
    real_inputs, real_outputs, bool_outputs, outputs : tuple of str
        Names in model-description order (``outputs``: of every type).
    """

    name: str
    variables: Mapping[str, object]
    real_inputs: tuple[str, ...]
    real_outputs: tuple[str, ...]
    bool_outputs: tuple[str, ...]
    outputs: tuple[str, ...]

    @classmethod
    def of(cls, md) -> FMUInterface:
        """The interface of an fmpy ``ModelDescription``."""
        mv = md.modelVariables

        def names(causality: str, type_: str | None = None) -> tuple[str, ...]:
            return tuple(
                v.name for v in mv if v.causality == causality and type_ in (None, kind(v.type))
            )

        return cls(
            name=md.coSimulation.modelIdentifier,
            variables={v.name: v for v in mv},
            real_inputs=names("input", "Real"),
            real_outputs=names("output", "Real"),
            bool_outputs=names("output", "Boolean"),
            outputs=names("output"),
        )


def check_parameters(variables: Mapping[str, object], values: Mapping[str, object],
                     who: str) -> None:
    """Raise if a scenario value names no settable parameter or has the wrong type.

    ``variables`` maps names to the FMU's model-description variables; ``who`` names the FMU
    in the messages (e.g. ``"MaglevPlant (plant)"``).

    Raises
    ------
    UnknownParameterError
        A name that is not a settable (non-constant) parameter; the message suggests the
        nearest one and lists them all.
    ScenarioTypeError
        A value that does not fit the parameter's FMI type.
    """
    settable = {
        n: v
        for n, v in variables.items()
        if v.causality == "parameter" and v.variability != "constant"
    }
    for name, value in values.items():
        if name not in settable:
            if name in variables:
                v = variables[name]
                what = f"is a{'n' if v.causality[0] in 'aeiou' else ''} {v.causality} variable"
            else:
                what = "is not a variable"
            raise UnknownParameterError(
                f"{name}: {what} of {who}{nearest(name, settable)}; "
                f"expected a parameter, one of: {', '.join(settable)}"
            )
        fmi_type = kind(settable[name].type)
        if not accepts(fmi_type, value):
            raise ScenarioTypeError(
                f"{name}: expected a {fmi_type} value for {who}, "
                f"got {type(value).__name__} {value!r}"
            )


def default_connections(plant: FMUInterface, controller: FMUInterface) -> list[Connection]:
    """Each Real input takes the other FMU's Real output of the same name, if it has one."""
    conns = [
        Connection("controller", n, "plant", n)
        for n in controller.real_inputs
        if n in plant.real_outputs
    ]
    conns += [
        Connection("plant", n, "controller", n)
        for n in plant.real_inputs
        if n in controller.real_outputs
    ]
    return conns


def plan_connections(
    plant: FMUInterface, controller: FMUInterface, overrides: Mapping[str, str]
) -> list[Connection]:
    """The defaults, with each ``"role.input" = "role.output"`` of the scenario replacing
    the default source of that input.

    Raises
    ------
    UnknownVariableError
        An endpoint that names no role, or no Real input/output of that FMU.
    """
    sides = {"plant": plant, "controller": controller}
    conns = {(c.dst_role, c.dst): c for c in default_connections(plant, controller)}
    for key, value in overrides.items():
        dst_role, dst = _endpoint(key, sides, "input", f"connections key {key!r}")
        src_role, src = _endpoint(value, sides, "output", f"connections[{key!r}]")
        conns[(dst_role, dst)] = Connection(dst_role, dst, src_role, src)
    return list(conns.values())


def _endpoint(text: str, sides: Mapping[str, FMUInterface], causality: str, where: str):
    role, _, name = text.partition(".")
    if role not in sides or not name:
        raise UnknownVariableError(
            f"{text}: expected 'plant.<{causality}>' or 'controller.<{causality}>' in {where}"
        )
    side = sides[role]
    names = side.real_inputs if causality == "input" else side.real_outputs
    if name not in names:
        raise UnknownVariableError(
            f"{text}: {side.name} ({role}) has no Real {causality} {name!r}"
            f"{nearest(name, names)} in {where}; its Real {causality}s: {', '.join(names)}"
        )
    return role, name


def column_names(plant: FMUInterface, controller: FMUInterface) -> list[tuple[str, str, str]]:
    """(role, variable, column name) of every output; clashing names get a role prefix."""
    clash = set(plant.outputs) & set(controller.outputs)
    cols = [("plant", n, f"plant.{n}" if n in clash else n) for n in plant.outputs]
    cols += [
        ("controller", n, f"controller.{n}" if n in clash else n) for n in controller.outputs
    ]
    return cols
