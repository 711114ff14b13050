"""Base class shared by the MBSS FMU slaves: one variable table, one error policy, full state.

Each FMU script subclasses it (through the plant or controller base) under its own name::

    from mbss_plant_core import PlantSlave

    class MaglevPlant(PlantSlave):
        ...

pythonfmu 0.7.0 finds the model class both at build time and in its native loader as the class of
the script whose ``__mro__`` holds pythonfmu's ``Fmi2Slave`` and is the longest, so the bases in
between may carry names of their own.

The error policy: no exception ever escapes a callback.  pythonfmu turns an escaping Python
exception into ``fmi2Fatal`` and leaves the instance unusable, so every callback catches, logs the
reason (status ``fmi2Error``, naming the variable) and degrades:

* a failure in ``exitInitializationMode`` (an impossible design, a bad start value) cannot be
  returned as ``fmi2Error`` by pythonfmu 0.7.0 without going fatal: the call returns ``fmi2OK``
  with an ``fmi2Error`` log message, and the instance is *failed*: every later ``fmi2DoStep``
  returns ``fmi2Discard`` and logs the reason again;
* a failure in ``fmi2DoStep`` (a non-finite input, a diverging integration) returns
  ``fmi2Discard`` and fails the instance;
* a bad value reference in a get/set call logs an error; a get returns NaN for it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Variability, Real
from pythonfmu import Fmi2Slave as _PythonFmuSlave
from pythonfmu.enums import Fmi2Initial, Fmi2Status

__all__ = ["MbssSlave", "Var", "PARAMETER", "INPUT", "OUTPUT", "CALCULATED",
           "OPERATING_POINT_VARIABLES"]

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"
CALCULATED = "calculatedParameter"


@dataclass(frozen=True)
class Var:
    """One row of an FMU's variable table.

    ``unit`` is an SI unit string (the build step writes it to the model description, which
    pythonfmu cannot), ``start`` the default for parameters and inputs, ``depends`` the names of
    the inputs an output depends on within a communication point (direct feedthrough).
    """

    name: str
    causality: str
    unit: str
    description: str
    start: float | bool | None = None
    kind: str = "Real"
    depends: tuple[str, ...] = ()


OPERATING_POINT_VARIABLES = (
    Var("y_op", PARAMETER, "m", "Operating-point gap (the set point of the controllers)", 0.06),
    Var("i_op", PARAMETER, "A", "Operating-point coil current", 0.8),
    Var("e_op", PARAMETER, "V", "Operating-point coil voltage", 8.0),
    Var("paper_matrices", PARAMETER, "",
        "True: A, B exactly as printed in eq. (20); false: the analytic Jacobian of eq. (9) at "
        "the operating point", True, kind="Boolean"),
)

_CAUSALITY = {
    PARAMETER: (Fmi2Causality.parameter, Fmi2Variability.fixed, None),
    INPUT: (Fmi2Causality.input, Fmi2Variability.continuous, None),
    OUTPUT: (Fmi2Causality.output, Fmi2Variability.continuous, None),
    CALCULATED: (Fmi2Causality.calculatedParameter, Fmi2Variability.fixed,
                 Fmi2Initial.calculated),
}


class MbssSlave(_PythonFmuSlave):
    """Common machinery: variable table, guarded callbacks, full FMU state.

    Subclasses define ``VARIABLES`` (a tuple of :class:`Var`), ``STATE`` (names of the internal
    attributes, beyond the registered variables, that make up the full state) and implement
    ``initialise()`` (called at the end of initialisation; raise ``ValueError`` naming the
    parameter on bad input) and ``step(t, h) -> None``.  Outputs that are computed on read
    (direct feedthrough) are properties.
    """

    VARIABLES: tuple[Var, ...] = ()
    STATE: tuple[str, ...] = ()
    ROLE = ""  # "plant" or "controller": the scenario table the FMU fills
    author = "mbss developers"
    license = "MIT"
    version = "0.1.0"
    # pythonfmu writes it to the modelDescription: 0..50 s at a 1 ms communication step
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=50.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.failure = ""
        self.initialised = False
        self.units = {v.name: v.unit for v in self.VARIABLES}
        self._getters = []
        self._setters = []
        for var in self.VARIABLES:
            if var.start is not None:
                setattr(self, var.name, var.start)
            elif not hasattr(type(self), var.name):
                setattr(self, var.name, False if var.kind == "Boolean" else 0.0)
        for var in self.VARIABLES:
            self._register(var)

    # -- registration -----------------------------------------------------------------------

    def _register(self, var: Var) -> None:
        causality, variability, initial = _CAUSALITY[var.causality]
        if var.kind == "Boolean":
            variability = Fmi2Variability.discrete if var.causality == OUTPUT else variability
            cls = Boolean
        else:
            cls = Real
        name = var.name
        setter = None
        if var.causality in (PARAMETER, INPUT):
            setter = self._make_setter(var)
        sv = cls(name, causality=causality, variability=variability, initial=initial,
                 description=var.description, getter=lambda n=name: getattr(self, n),
                 setter=setter)
        self.register_variable(sv)
        self._getters.append(sv.getter)
        self._setters.append(setter)

    def _make_setter(self, var: Var):
        name, fixed = var.name, var.causality == PARAMETER

        def setter(value):
            if fixed and self.initialised:
                self.log(f"{name}: parameter is fixed after initialisation; "
                         f"value {value!r} ignored", Fmi2Status.warning)
                return
            setattr(self, name, value)

        return setter

    # -- guarded FMI callbacks ----------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self.initialise()
            self.initialised = True
        except Exception as exc:  # noqa: BLE001 - nothing may escape into pythonfmu
            self.fail(f"exitInitializationMode: {_reason(exc)}")
            self.initialised = True

    def do_step(self, current_time, step_size):
        if self.failure:
            self.log(f"doStep refused at t={current_time!r}: {self.failure}", Fmi2Status.error)
            return False
        try:
            if not (step_size > 0 and math.isfinite(step_size)):
                raise ValueError(f"step_size must be positive and finite, got {step_size!r}")
            self.step(float(current_time), float(step_size))
            return True
        except Exception as exc:  # noqa: BLE001
            self.fail(f"doStep at t={current_time!r}, h={step_size!r}: {_reason(exc)}")
            return False

    def fail(self, message: str) -> None:
        """Enter the failed state: log with status error; every later doStep is discarded."""
        self.failure = message
        self.log(message, Fmi2Status.error)

    # get/set: a fast path for valid value references (one lookup each in the table of that
    # type, _access), and the checked path (_get/_set) for everything else, which logs the
    # variable and the reason. The fast path gives the same values; it only skips the checks
    # that the table lookup already made.

    def get_real(self, vrs):
        try:
            readers = self._access["Real"][0]
            return [float(readers[vr]()) for vr in vrs]
        except Exception:  # noqa: BLE001 - a bad reference or a failing getter: logged below
            return self._get(vrs, "Real", float, math.nan)

    def set_real(self, vrs, values):
        self._fast_set(vrs, values, "Real", float)

    def get_boolean(self, vrs):
        try:
            readers = self._access["Boolean"][0]
            return [bool(readers[vr]()) for vr in vrs]
        except Exception:  # noqa: BLE001
            return self._get(vrs, "Boolean", bool, False)

    def set_boolean(self, vrs, values):
        self._fast_set(vrs, values, "Boolean", bool)

    def _fast_set(self, vrs, values, kind, convert):
        done = 0
        try:
            writers = self._access[kind][1]
            for vr, value in zip(vrs, values):
                writers[vr](convert(value))
                done += 1
        except Exception:  # noqa: BLE001 - not settable or not convertible: this one and the
            # rest through the checked path (each set once, each bad one logged once)
            self._set(list(vrs)[done:], list(values)[done:], kind, convert)

    @functools.cached_property
    def _access(self):
        """``{kind: (readers, writers)}`` by value reference, made on first use.

        ``readers[vr]()`` is the variable's value (a property's getter bound to the instance,
        or the attribute); ``writers[vr](value)`` sets an input (the attribute) or a parameter
        (its guarded setter). A value reference missing from the table of a type is not a
        variable of that type, or (writers) not settable: the checked path says which.
        """
        tables = {"Real": ({}, {}), "Boolean": ({}, {})}
        for vr, var in enumerate(self.VARIABLES):
            readers, writers = tables.setdefault(var.kind, ({}, {}))
            prop = getattr(type(self), var.name, None)
            readers[vr] = (prop.fget.__get__(self) if isinstance(prop, property)
                           else functools.partial(getattr, self, var.name))
            if var.causality == INPUT:
                writers[vr] = functools.partial(setattr, self, var.name)
            elif self._setters[vr] is not None:
                writers[vr] = self._setters[vr]
        return tables

    def _get(self, vrs, kind, convert, fallback):
        out = []
        for vr in vrs:
            try:
                self._require_kind(vr, kind)
                out.append(convert(self._getters[vr]()))
            except Exception as exc:  # noqa: BLE001 - nothing may escape into pythonfmu
                self.log(f"get{kind}: value reference {vr!r}: {_reason(exc)}", Fmi2Status.error)
                out.append(fallback)
        return out

    def _set(self, vrs, values, kind, convert):
        for vr, value in zip(vrs, values):
            try:
                self._require_kind(vr, kind)
                setter = self._setters[vr]
                if setter is None:
                    var = self.VARIABLES[vr]
                    raise ValueError(f"{var.name} ({var.causality}) cannot be set; only "
                                     "inputs and parameters can")
                setter(convert(value))
            except Exception as exc:  # noqa: BLE001
                self.log(f"set{kind}: value reference {vr!r}: {_reason(exc)}", Fmi2Status.error)

    def _require_kind(self, vr, kind):
        if not 0 <= vr < len(self.VARIABLES):
            raise ValueError(f"no such variable; expected 0..{len(self.VARIABLES) - 1}")
        var = self.VARIABLES[vr]
        if var.kind != kind:
            raise ValueError(f"{var.name} is a {var.kind} variable, not a {kind}")

    # -- full FMU state (registered variables *and* internal state) ---------------------------

    def _state_names(self):
        names = [v.name for v in self.VARIABLES if v.causality in (PARAMETER, INPUT)]
        return names + ["failure", "initialised", *self.STATE]

    def _get_fmu_state(self):
        try:
            return {name: _plain(getattr(self, name)) for name in self._state_names()}
        except Exception as exc:  # noqa: BLE001
            self.log(f"getFMUstate: {_reason(exc)}", Fmi2Status.error)
            return {}

    def _set_fmu_state(self, state):
        try:
            missing = [n for n in self._state_names() if n not in state]
            if missing:
                raise ValueError(f"state is missing {missing}; expected a state of "
                                 f"{type(self).__name__}")
            for name in self._state_names():
                setattr(self, name, _restore(state[name]))
            self.state_restored()
        except Exception as exc:  # noqa: BLE001
            self.fail(f"setFMUstate: {_reason(exc)}")

    def state_restored(self) -> None:
        """Hook: rebuild derived caches after a state was set (default: nothing)."""

    # -- to implement --------------------------------------------------------------------------

    def initialise(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def step(self, t: float, h: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- helpers for subclasses and in-process use ----------------------------------------------

    def value_reference(self, name: str) -> int:
        """The value reference of the variable ``name`` (as in the model description)."""
        for vr, var in self.vars.items():
            if var.name == name:
                return vr
        raise KeyError(f"{name}: no such variable in {type(self).__name__}")

    def require_finite(self, *names: str) -> None:
        for name in names:
            value = getattr(self, name)
            if isinstance(value, bool) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")


def _reason(exc: BaseException) -> str:
    text = str(exc)
    return text if isinstance(exc, ValueError) and text else f"{type(exc).__name__}: {text}"


def _plain(value):
    """A JSON-friendly copy (pythonfmu serialises the state with json, floats round-trip)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    return float(value)


def _restore(value):
    if isinstance(value, list):
        return tuple(_restore(v) for v in value)
    return value
