"""Base class shared by the MBSS FMU slaves: one variable table, one error policy, full state.

Each FMU script subclasses it (through the plant or controller base) under its own name::

    from mbss_plant_core import PlantSlave

    class MaglevPlant(PlantSlave):
        ...

pythonfmu 0.7.0 finds the model class both at build time and in its native loader as the class of
the script whose ``__mro__`` holds pythonfmu's ``Fmi2Slave`` and is the longest, so the bases in
between may carry names of their own.

The error policy: no exception ever escapes a callback.  pythonfmu 0.7.0 returns fmi2Fatal for an
escaping Python exception (the instance is then unusable), fmi2Discard for a falsy ``do_step``
and fmi2OK for everything else; it forwards the log messages only while debug logging is on
(``loggingOn`` / ``fmi2SetDebugLogging``), whatever their status.  It cannot return fmi2Error, and
it tracks no FMI state: the slave does (``phase``), and

* a call the FMI 2 state machine forbids now, or one with a bad argument, is *refused*: it
  changes nothing and logs, with status ``fmi2Error``, the call with its own arguments and the
  reason ("fmi2DoStep at t = 0.0 s with step_size = 0.0 s refused: step_size must be ...");
* a refused call of the state machine (setupExperiment, enter/exitInitializationMode, doStep)
  and a failure (``exitInitializationMode`` finds an impossible design or a bad start value,
  ``doStep`` a non-finite input or a diverging integration) put the instance in the *error state*
  (``failure``, FMI 2's "error"): every later fmi2DoStep returns fmi2Discard (pythonfmu also
  reports fmi2Terminated = true) and logs its own arguments and the first cause.  fmi2Reset
  (pythonfmu builds a fresh slave) or fmi2SetFMUstate with a state saved before leave it;
* a refused set (a fixed parameter after initialisation, any variable after fmi2Terminate, a
  non-finite input) ignores the value; a bad value reference in a get/set call logs an error (a
  get returns NaN for it);
* an output that cannot be computed as a finite number reads 0.0 and logs why, so no output is
  ever non-finite with status fmi2OK.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mbss_host_exit
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Variability, Real
from pythonfmu import Fmi2Slave as _PythonFmuSlave
from pythonfmu.enums import Fmi2Initial, Fmi2Status

__all__ = ["MbssSlave", "Var", "PARAMETER", "INPUT", "OUTPUT", "CALCULATED",
           "OPERATING_POINT_VARIABLES", "INSTANTIATED", "INITIALISATION", "STEPPING",
           "TERMINATED"]

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"
CALCULATED = "calculatedParameter"

# The FMI 2 co-simulation states the slave goes through (``MbssSlave.phase``); the error state is
# ``MbssSlave.failure`` being set, in any of them.
INSTANTIATED = "instantiated"
INITIALISATION = "initialization mode"
STEPPING = "initialized"  # stepComplete: doStep allowed
TERMINATED = "terminated"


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
        resources = kwargs.get("resources")
        mbss_host_exit.drop_repeated_path(resources)
        mbss_host_exit.protect_host_exit(resources, type(self).__name__)
        self.failure = ""  # set: the error state, with its first cause
        self.initialised = False
        self.phase = INSTANTIATED
        self.bad_outputs: set[str] = set()  # outputs that read 0.0 for want of a finite value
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
        name, call = var.name, f"fmi2Set{var.kind}"
        fixed = var.causality == PARAMETER
        real_input = var.causality == INPUT and var.kind == "Real"

        def setter(value):
            if self.phase == TERMINATED:
                why = "the instance is terminated: only fmi2Reset and fmi2FreeInstance follow"
            elif fixed and self.initialised:
                why = "parameter is fixed after initialisation"
            elif real_input and not math.isfinite(value):
                why = f"an input must be a finite number, got {value!r}"
            else:
                setattr(self, name, value)
                return
            self.log(f"{call} refused: {name}: {why}; value {value!r} ignored", Fmi2Status.error)

        return setter

    # -- guarded FMI callbacks ----------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment; returns True when accepted (a subclass then does its part)."""
        call = f"fmi2SetupExperiment(startTime={start_time!r})"
        if self.refused(call, (INSTANTIATED,)) or self.refused_if(
                not math.isfinite(start_time), call, "startTime must be finite"):
            return False
        self.start_time = float(start_time)
        return True

    def enter_initialization_mode(self):
        if not self.refused("fmi2EnterInitializationMode", (INSTANTIATED,)):
            self.phase = INITIALISATION

    def exit_initialization_mode(self):
        if self.refused("fmi2ExitInitializationMode", (INITIALISATION,)):
            return
        try:
            self.initialise()
        except Exception as exc:  # noqa: BLE001 - nothing may escape into pythonfmu
            note = self.initialisation_failed()
            self.fail(f"exitInitializationMode: {_reason(exc)}{note}")
        self.initialised = True
        self.phase = STEPPING

    def terminate(self):
        if not self.refused("fmi2Terminate", (STEPPING,), error_state_ok=True):
            self.phase = TERMINATED

    def do_step(self, current_time, step_size):
        # the usual case is checked first, without formatting anything
        if (self.failure or self.phase != STEPPING or not 0.0 < step_size < math.inf
                or not -math.inf < current_time < math.inf):
            return self._refuse_step(current_time, step_size)
        try:
            self.step(float(current_time), float(step_size))
            return True
        except Exception as exc:  # noqa: BLE001
            self.fail(f"{_step_call(current_time, step_size)}: {_reason(exc)}")
            return False

    def _refuse_step(self, t, h) -> bool:
        call = _step_call(t, h)
        if not self.refused(call, (STEPPING,)):
            why = ("step_size must be positive and finite" if not 0.0 < h < math.inf
                   else "currentCommunicationPoint must be finite")
            self.refused_if(True, call, why)
        return False

    def refused(self, call: str, phases: tuple[str, ...], *, error_state_ok=False) -> bool:
        """Refuse ``call`` (log, enter the error state) unless the FMU is in one of ``phases``
        and, unless ``error_state_ok``, not in the error state; returns True when refused."""
        if self.failure and not error_state_ok:
            why = (f"the instance is in the error state since {self.failure}; fmi2Reset (or "
                   "fmi2SetFMUstate with a state saved before) continues")
        elif self.phase not in phases:
            why = f"not allowed in the state {self.phase!r} (allowed in: {', '.join(phases)})"
        else:
            return False
        self.log(f"{call} refused: {why}", Fmi2Status.error)
        if not self.failure:
            self.failure = f"{call} refused: {why}"
        return True

    def refused_if(self, condition: bool, call: str, why: str) -> bool:
        """Refuse ``call`` for a bad argument (``why``) when ``condition`` holds."""
        if condition:
            self.fail(f"{call} refused: {why}")
        return condition

    def fail(self, message: str) -> None:
        """Enter the error state: log with status error; every later doStep is discarded."""
        if not self.failure:
            self.failure = message
        self.log(message, Fmi2Status.error)

    def finite_output(self, name: str, value: float) -> float:
        """``value`` if finite; else 0.0, the reason logged (once until it is finite again)."""
        if math.isfinite(value):
            if self.bad_outputs:
                self.bad_outputs.discard(name)
            return value
        if name not in self.bad_outputs:
            self.bad_outputs.add(name)
            cause = f" (the error state since {self.failure})" if self.failure else ""
            self.log(f"{name}: the output is not a finite number ({value!r}) with the parameters "
                     f"and inputs as set{cause}; it reads 0.0", Fmi2Status.error)
        return 0.0

    def get_real(self, vrs):
        return self._get(vrs, "Real", float, math.nan)

    def set_real(self, vrs, values):
        self._set(vrs, values, "Real", float)

    def get_boolean(self, vrs):
        return self._get(vrs, "Boolean", bool, False)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, "Boolean", bool)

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
        return names + ["failure", "initialised", "phase", *self.STATE]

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

    @property
    def stepping(self) -> bool:
        """Initialised and not in the error state: the state a doStep may advance."""
        return self.initialised and not self.failure

    def initialisation_failed(self) -> str:
        """Hook: ``initialise()`` raised; returns a note for the message (default: nothing)."""
        return ""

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


def _step_call(t, h) -> str:
    return f"fmi2DoStep at t = {t!r} s with step_size = {h!r} s"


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
