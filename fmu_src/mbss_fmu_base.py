"""Base class shared by the MBSS FMU models: one variable table, one error policy, full state.

Each FMU script defines its model under its own name, FMI-independent (``class
MaglevPlant(PlantModel)``), and each FMI edition puts its front end behind it: :mod:`mbss_fmi2`
(pythonfmu 0.7.0, FMI 2.0) or :mod:`mbss_fmi3` (pythonfmu3 0.3.4, FMI 3.0), as in ``class
MaglevPlant(model.MaglevPlant, Fmi2Slave)``.  The front end only maps the FMI calls: it
registers the variables of the table with its package, names the get/set calls after its
package and maps the log status.  Nothing here imports pythonfmu or pythonfmu3, so the FMI 2
and the FMI 3 edition of an FMU share these modules when both are loaded into one interpreter.

The calls that change the FMI state, their refusals and the error state are
:mod:`mbss_fmi_states`'s (neither package keeps an FMI state).  The get/set calls are here: a
bad value reference logs an error (a get returns NaN for it), a refused set (a fixed parameter
after initialisation, any variable after fmi2Terminate, a non-finite input) ignores the value.
The value reference of a variable is its index in the table, in both editions.
"""

from __future__ import annotations

import functools
import math
import operator
from dataclasses import dataclass

import mbss_host_exit
import mbss_host_log
from mbss_fmi_states import INSTANTIATED, TERMINATED, FmiStateMachine, Status, reason

__all__ = ["MbssModel", "Var", "PARAMETER", "INPUT", "OUTPUT", "CALCULATED", "INDEPENDENT",
           "OPERATING_POINT_VARIABLES", "DEFAULT_EXPERIMENT", "description_attributes",
           "edition"]

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"
CALCULATED = "calculatedParameter"
INDEPENDENT = "independent"  # FMI 3's time variable (pythonfmu3 needs one; FMI 2 has none)

_INF = math.inf
_FAST_CALLS = 64  # the value-reference lists an instance remembers per type (get) and for set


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

#: The ``DefaultExperiment`` of every FMU: 0..50 s at a 1 ms communication step [s].
DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 50.0, "step_size": 0.001}

#: causality -> (variability, initial) of its variables, in FMI 2 and FMI 3 alike
_ATTRIBUTES = {
    PARAMETER: ("fixed", None),
    INPUT: ("continuous", None),
    OUTPUT: ("continuous", None),
    CALCULATED: ("fixed", "calculated"),
    INDEPENDENT: ("continuous", None),
}


def description_attributes(var: Var) -> tuple[str, str | None]:
    """``(variability, initial)`` of ``var`` in the model description (``initial`` None: the
    default).  A Boolean cannot be continuous: a Boolean output is discrete."""
    variability, initial = _ATTRIBUTES[var.causality]
    if var.kind == "Boolean" and var.causality == OUTPUT:
        variability = "discrete"
    return variability, initial


class MbssModel(FmiStateMachine):
    """Common machinery: variable table, guarded callbacks, full FMU state.

    A front end (:mod:`mbss_fmi2`, :mod:`mbss_fmi3`) follows it in the method resolution order:
    it provides ``log(msg, status)``, ``register_table_variable(var, getter, setter)`` (returns
    the getter its package keeps), ``EXTRA_VARIABLES`` (variables of its edition only, after the
    table's: FMI 3's ``time``), ``FMI``, ``SETUP_CALL`` (:class:`~mbss_fmi_states.FmiStateMachine`)
    ``TYPE_NAMES`` (the FMI type name of each ``Var.kind`` in its messages) and
    ``PER_STEP_CALLS`` (its names of the calls a master makes at every step, :func:`hoist`-ed
    into each FMU class).  ``table`` is ``VARIABLES + EXTRA_VARIABLES``: a value reference is
    an index in it.
    Subclasses define ``VARIABLES`` (a tuple of :class:`Var`), ``STATE`` (names of the internal
    attributes, beyond the registered variables, that make up the full state) and implement
    ``initialise()`` (called at the end of initialisation; raise ``ValueError`` naming the
    parameter on bad input) and ``step(t, h) -> None``.  Outputs that are computed on read
    (direct feedthrough) are properties.
    """

    VARIABLES: tuple[Var, ...] = ()
    STATE: tuple[str, ...] = ()
    # Declared properties: literals that harness.registry reads from the source (without
    # importing it), this class's values being the defaults; harness/CONTRACT.md, "Add an FMU".
    ROLE = ""  # "plant" or "controller": the scenario table the FMU fills
    #: A phrase naming the state ``step`` advances from the inputs held over the step (an
    #: integral of an error), or None. With an output that depends on its inputs directly, such
    #: a controller has no exact Gauss-Seidel container (harness.container).
    STATE_FROM_INPUTS: str | None = None
    #: What a scenario's [design] sets on the FMU: "operating_point" (a controller: the plant's
    #: M, K, R, L, g and an equilibrium y_op, i_op, e_op; a plant: that y_op, i_op, e_op),
    #: "set_point" (a controller linearised at the equilibrium of its set point: the model
    #: only), None (a plant: nothing; a controller: it has no model-based design to make).
    DESIGN: str | None = None
    #: The cost of one communication step relative to a few matrix products (scheduling only).
    STEP_COST = 1.0
    #: The C model file of its native edition (in native/models/), or None: no native edition.
    NATIVE_MODEL: str | None = None
    author = "mbss developers"
    license = "MIT"
    version = "0.1.0"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # (no default here: this class comes before the front end in an FMU class's MRO)
        hoist(cls, getattr(cls, "PER_STEP_CALLS", ()))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = kwargs.get("resources")
        library = mbss_host_exit.library_path(resources, type(self).__name__)
        self.host_log = mbss_host_log.HostLog(self.FMI, kwargs.get("logger"), type(self).__name__,
                                              str(kwargs.get("instance_name", "")),
                                              None if library is None else str(library))
        mbss_host_exit.drop_repeated_path(resources)
        for module, loaded, own in mbss_host_exit.foreign_modules(resources):
            self.log(f"{module}: this process runs the module loaded from {loaded}, not "
                     f"{type(self).__name__}'s own {own}; expected FMUs of one mbss build per "
                     "process (FMUs share their Python modules by name)", Status.warning)
        mbss_host_exit.protect_host_exit(resources, type(self).__name__)
        self.failure = ""  # set: the error state, with its first cause
        self.initialised = False
        self.phase = INSTANTIATED
        self.time = getattr(self, "time", 0.0)  # [s] the end of the last step (a plant's own)
        self.bad_outputs: set[str] = set()  # outputs that read 0.0 for want of a finite value
        self.table = self.VARIABLES + self.EXTRA_VARIABLES
        self.variable_units = {v.name: v.unit for v in self.table}
        self._inputs = {v.name for v in self.VARIABLES if v.causality == INPUT}
        self._getters = []
        self._setters = []
        # the fast paths of get/set (see read_real): {value references: getter} per type, and
        # {value references: names} of the lists of Real inputs only
        self._fast_reads = {"Real": {}, "Boolean": {}}
        self._fast_writes = {}
        for var in self.VARIABLES:
            if var.start is not None:
                setattr(self, var.name, var.start)
            elif not hasattr(type(self), var.name):
                setattr(self, var.name, False if var.kind == "Boolean" else 0.0)
        for var in self.table:
            self._register(var)

    def note_on_stderr(self, msg: str, status, key=None) -> None:
        """After the front end queued ``msg``: write it to standard error if it is an error
        the host's logger drops (:class:`mbss_host_log.HostLog`; once per ``key``)."""
        host = getattr(self, "host_log", None)
        if host is not None and status >= Status.error:
            queue = getattr(self, "log_queue", None)
            category = getattr(queue[-1], "category", "") if queue else ""
            host.note(msg, status, category or "", key)

    # -- registration -----------------------------------------------------------------------

    def _register(self, var: Var) -> None:
        name = var.name
        setter = None
        if var.causality in (PARAMETER, INPUT):
            setter = self._make_setter(var)
        getter = self.register_table_variable(var, lambda n=name: getattr(self, n), setter)
        self._getters.append(getter)
        self._setters.append(setter)

    def _make_setter(self, var: Var):
        """The guarded setter of a parameter or an input (a refused value is logged)."""
        name, call = var.name, f"{self.FMI}Set{self.TYPE_NAMES[var.kind]}"
        if var.causality == INPUT and var.kind == "Real":
            def set_input(value):  # set at every step: the usual case is one comparison each
                if -math.inf < value < math.inf and self.phase != TERMINATED:
                    setattr(self, name, value)
                else:
                    self._refuse_set(call, name, value)

            return set_input

        def setter(value):
            if self.phase == TERMINATED or (var.causality == PARAMETER and self.initialised):
                self._refuse_set(call, name, value)
            else:
                setattr(self, name, value)

        return setter

    def _refuse_set(self, call: str, name: str, value) -> None:
        if self.phase == TERMINATED:
            why = (f"the instance is terminated: only {self.FMI}Reset and {self.FMI}FreeInstance "
                   "follow")
        elif self.initialised and name not in self._inputs:
            why = "parameter is fixed after initialisation"
        else:
            why = f"an input must be a finite number, got {value!r}"
        self.log(f"{call} refused: {name}: {why}; value {value!r} ignored", Status.error,
                 key=(call, name, why.split(",")[0].split(":")[0]))

    # get/set: a fast path for the value references of a call seen before (the same list at
    # every step: one dict lookup gives a C-level attribute getter, or the names of the Real
    # inputs to update), the table path for a first call (one lookup per reference in the
    # table of that type, _access) and the checked path (_get/_set) for everything else, which
    # logs the variable and the reason. Each gives the same values and the same refusals; the
    # faster ones only skip checks already made (a set with any value that is not finite, or
    # after fmi2Terminate, takes the table path, which refuses it as ever).

    def _reader(kind, convert, fallback):  # noqa: N805 - a method factory, used below
        def read(self, vrs):
            try:
                getter, n = self._fast_reads[kind][tuple(vrs)]
            except Exception:  # noqa: BLE001 - a first call, or a bad reference: see _read
                return self._read(vrs, kind, convert, fallback)
            try:
                return [convert(getter(self))] if n == 1 else list(map(convert, getter(self)))
            except Exception:  # noqa: BLE001 - a failing getter: logged by the checked path
                return self._get(vrs, kind, convert, fallback)

        return read

    read_real = _reader("Real", float, math.nan)
    read_boolean = _reader("Boolean", bool, False)
    del _reader

    def write_real(self, vrs, values):
        try:
            names = self._fast_writes[tuple(vrs)]
            values = list(map(float, values))
        except Exception:  # noqa: BLE001 - not Real inputs only (or a first call), or a
            # value that is not convertible: the table path, with the values as given
            return self._write(vrs, values)
        # (a finite sum has no NaN or inf term; a sum that overflows takes the table path)
        # (zip pairs the references and the values as the table path does)
        if -_INF < sum(values) < _INF and self.phase != TERMINATED:
            self.__dict__.update(zip(names, values))  # what each input's setter does then
        else:
            self._fast_set(vrs, values, "Real", float)

    def write_boolean(self, vrs, values):
        self._fast_set(vrs, values, "Boolean", bool)

    def _read(self, vrs, kind, convert, fallback):
        """The table path of a get; remembers the references of a valid call (fast path)."""
        try:
            readers = self._access[kind][0]
            values = [convert(readers[vr]()) for vr in vrs]
        except Exception:  # noqa: BLE001 - a bad reference or a failing getter: logged below
            return self._get(vrs, kind, convert, fallback)
        key, fast = tuple(vrs), self._fast_reads[kind]
        if len(fast) < _FAST_CALLS:  # (an empty list too: a host may ask for nothing each step)
            fast[key] = (self.fast_getter(tuple(self.table[vr].name for vr in key)), len(key))
        return values

    def fast_getter(self, names: tuple[str, ...]):
        """``getter(self)``: the values of the variables ``names`` (a tuple of them, or the
        value itself for one name), as their getters give them.  A subclass may answer a list
        it reads at every step with something cheaper that gives the same values."""
        return operator.attrgetter(*names) if names else _nothing

    def _write(self, vrs, values):
        """The table path of a Real set; remembers references that are all Real inputs."""
        self._fast_set(vrs, values, "Real", float)
        try:
            key = tuple(vrs)
            variables = [self.table[vr] for vr in key if vr >= 0]
        except Exception:  # noqa: BLE001 - not a sequence of references: nothing to remember
            return
        if (len(variables) == len(key) and len(self._fast_writes) < _FAST_CALLS
                and all(v.causality == INPUT and v.kind == "Real"
                        and not hasattr(type(self), v.name) for v in variables)):
            self._fast_writes[key] = tuple(v.name for v in variables)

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
        for vr, var in enumerate(self.table):
            readers, writers = tables.setdefault(var.kind, ({}, {}))
            prop = getattr(type(self), var.name, None)
            readers[vr] = (prop.fget.__get__(self) if isinstance(prop, property)
                           else functools.partial(getattr, self, var.name))
            if self._setters[vr] is not None:  # an input's or a parameter's guarded setter
                writers[vr] = self._setters[vr]
        return tables

    def _get(self, vrs, kind, convert, fallback):
        out = []
        for vr in vrs:
            try:
                self._require_kind(vr, kind)
                out.append(convert(self._getters[vr]()))
            except Exception as exc:  # noqa: BLE001 - nothing may escape into pythonfmu
                self.log(f"get{self.TYPE_NAMES[kind]}: value reference {vr!r}: {reason(exc)}",
                         Status.error)
                out.append(fallback)
        return out

    def _set(self, vrs, values, kind, convert):
        for vr, value in zip(vrs, values):
            try:
                self._require_kind(vr, kind)
                setter = self._setters[vr]
                if setter is None:
                    var = self.table[vr]
                    raise ValueError(f"{var.name} ({var.causality}) cannot be set; only "
                                     "inputs and parameters can")
                setter(convert(value))
            except Exception as exc:  # noqa: BLE001
                self.log(f"set{self.TYPE_NAMES[kind]}: value reference {vr!r}: {reason(exc)}",
                         Status.error)

    def _require_kind(self, vr, kind):
        if not 0 <= vr < len(self.table):
            raise ValueError(f"no such variable; expected 0..{len(self.table) - 1}")
        var = self.table[vr]
        if var.kind != kind:
            names = self.TYPE_NAMES
            raise ValueError(f"{var.name} is a {names[var.kind]} variable, not a {names[kind]}")

    # -- full FMU state (registered variables *and* internal state) ---------------------------

    def _state_names(self):
        names = [v.name for v in self.VARIABLES if v.causality in (PARAMETER, INPUT)]
        return names + ["failure", "initialised", "phase", *self.STATE]

    def _get_fmu_state(self):
        try:
            return {name: _plain(getattr(self, name)) for name in self._state_names()}
        except Exception as exc:  # noqa: BLE001
            self.log(f"getFMUstate: {reason(exc)}", Status.error)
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
            self.fail(f"setFMUstate: {reason(exc)}")

    def state_restored(self) -> None:
        """Hook: rebuild derived caches after a state was set (default: nothing)."""

    # -- helpers for subclasses and in-process use ----------------------------------------------

    def value_reference(self, name: str) -> int:
        """The value reference of the variable ``name`` (as in the model description)."""
        for vr, var in enumerate(self.table):
            if var.name == name:
                return vr
        raise KeyError(f"{name}: no such variable in {type(self).__name__}")

    def require_finite(self, *names: str) -> None:
        for name in names:
            value = getattr(self, name)
            if isinstance(value, bool) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")


@functools.cache
def edition(model: type, front: type) -> type:
    """``class <model's name>(model, front)``: what an FMU script of that edition defines.

    ``front`` is an FMI front end (``mbss_fmi2.Fmi2Slave``, ``mbss_fmi3.Fmi3Slave``); the class
    keeps the model's name (the model identifier), module and docstring.  One class per pair.
    """
    namespace = {"__module__": model.__module__, "__doc__": model.__doc__,
                 "__qualname__": model.__name__}
    return type(model.__name__, (model, front), namespace)


def _nothing(_slave) -> tuple:
    """The getter of an empty list of value references."""
    return ()


def hoist(cls: type, names: tuple[str, ...]) -> None:
    """Put the attributes ``names`` of ``cls``, as its MRO resolves them, into ``cls`` itself.

    pythonfmu's C++ finds the method of every FMI call by a name string it makes afresh, which
    the type's method cache never holds: each call walks the MRO (an FMU class has eight
    classes) until a class defines it.  Hoisted, the walk stops at the first.  Nothing else
    changes: the same objects, found first where they were found anyway.
    """
    for name in names:
        for klass in cls.__mro__:
            if name in vars(klass):
                setattr(cls, name, vars(klass)[name])
                break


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
