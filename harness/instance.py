"""One FMU instance for the harness: load, instantiate, set up, reset, log, free (fmpy FMU2Slave,
or FMU3Slave for an FMI 3.0 FMU: :class:`Instance3`).

An :class:`Instance` is made from an FMU file (its model description is read at once, nothing is
loaded) and then goes through

    load()  ->  [ setup(t0, stop)  ... a run ...  reset() ]*  ->  close()

``load`` extracts the FMU (once per process and file version, :func:`extracted`), loads its
library and instantiates it with logging on; ``reset`` is ``fmi2Reset`` (an instance that
cannot be reset is freed and instantiated again); ``close`` terminates and frees it.

Every message an FMU logs reaches :meth:`Instance.log_message` through the one C logger of the
process (:func:`_dispatch_log`); messages of status ``fmi2Error`` or worse are also appended to
a list shared by the instances of one run, which the stepping loop checks after every step.
A failed FMU call or such a message becomes an :class:`FMUFailureError`, which ends a run with
status ``"error"`` (it never leaves the harness: :mod:`harness.session` turns it into data).

:class:`Instance3` is the same for an FMI 3.0 co-simulation FMU: the same methods and the same
statuses (fmi3Error and fmi3Fatal have the numbers of fmi2Error and fmi2Fatal), set-up given to
``fmi3EnterInitializationMode``, Real variables as Float64, ``fmi3Reset``; its messages come
through a logger of its own (FMI 3 has no variadic logger, hence no proxy). The stepping loop
builds its calls from what each class says about its C functions (:attr:`Instance.C_CALLS`,
:meth:`Instance.array_args`, :meth:`Instance.step_args`), the same way for both versions.
"""

from __future__ import annotations

import ctypes
import itertools
import os
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
    fmi2Fatal,
    fmi2Real,
    fmi2True,
)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from .errors import FMUFileError, ScenarioTypeError, ScenarioValueError
from .exit_guard import install_exit_guard, track_library
from .fmu_archive import check_binary, extract_fmu, read_model_description
from .wiring import FMUInterface, kind

__all__ = ["INSTANCES", "FMUFailureError", "Instance", "Instance3", "call",
           "check_logged_errors", "extracted", "failure", "instance_class"]

_STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
_LOG_TARGETS: dict[int, Instance] = {}  # componentEnvironment -> the live instance
_ENV_IDS = itertools.count(1)


def _dispatch_log(env, instance, status, category, message) -> None:
    """The one fmi2 logger of the harness: routes each message to the instance that logged it.

    Called from C: must never raise.
    """
    try:
        inst = _LOG_TARGETS.get(env or 0)
        if inst is not None:
            inst.log_message(status, message.decode("utf-8", "replace") if message else "")
    except Exception:  # noqa: BLE001 - nothing may escape into the FMU
        pass


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)  # module-level: must outlive every instance

# What the harness calls, by what it does: (FMI 2.0 name, FMI 3.0 name). The FMU's C functions
# of the stepping loop (harness.loop), then the methods of fmpy's slave the instance uses.
_C_CALLS = {
    "get_real": ("fmi2GetReal", "fmi3GetFloat64"),
    "get_boolean": ("fmi2GetBoolean", "fmi3GetBoolean"),
    "set_real": ("fmi2SetReal", "fmi3SetFloat64"),
    "do_step": ("fmi2DoStep", "fmi3DoStep"),
}
_SLAVE_METHODS = {
    "set Real": ("setReal", "setFloat64"),
    "set Boolean": ("setBoolean", "setBoolean"),
    "set Integer": ("setInteger", "setInt32"),
    "set Enumeration": ("setInteger", "setInt64"),
    "set String": ("setString", "setString"),
    "get Real": ("getReal", "getFloat64"),
    "free": ("fmi2FreeInstance", "fmi3FreeInstance"),
}


def _column(table: Mapping[str, tuple[str, str]], fmi_version: int) -> Mapping[str, str]:
    """One FMI version's names of a table of (FMI 2.0 name, FMI 3.0 name) pairs."""
    return MappingProxyType({use: names[fmi_version - 2] for use, names in table.items()})


_EXTRACTED: dict[tuple, str] = {}


def extracted(path: Path) -> str:
    """Folder the FMU file is extracted to, once per process and file version.

    The archive is checked first (:mod:`harness.fmu_archive`: no extraction of a truncated or
    non-zip file, of members outside the folder, of links) and goes to a private temporary
    folder removed at exit.
    """
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    folder = _EXTRACTED.get(key)
    if folder is None or not os.path.isdir(folder):  # a cleaned-up temporary root: extract again
        folder = _EXTRACTED[key] = extract_fmu(path)
    return folder


class Instance:
    """One FMU in a role: its interface, its fmpy slave and the messages it logged.

    Parameters
    ----------
    role : str
        ``"plant"`` or ``"controller"`` (also the fmi2 instance name).
    path : Path
        The ``.fmu`` file.
    errors : list
        Shared with the other instance of the run: ``(instance, message)`` of every message
        of status ``fmi2Error`` or worse, in the order logged.

    Raises
    ------
    ScenarioTypeError
        The FMU has an output that is neither Real nor Boolean (the loop records only those).
    ScenarioValueError
        The FMU is not of this class's FMI version (:attr:`FMI_VERSION`).
    """

    FMI_VERSION = 2
    C_CALLS = _column(_C_CALLS, FMI_VERSION)  # the C functions of the stepping loop, by use
    C_BOOLEAN = fmi2Boolean  # the C type of a Boolean value
    _SLAVE = FMU2Slave  # fmpy's slave class, and the methods of it the instance calls:
    _METHODS = _column(_SLAVE_METHODS, FMI_VERSION)

    def __init__(self, role: str, path: Path, errors: list):
        self.role = role
        self.path = path
        self.md = read_model_description(path)  # the archive checked first
        if not str(self.md.fmiVersion).startswith(f"{self.FMI_VERSION}."):
            raise ScenarioValueError(
                f"fmi_version: {path} is an FMI {self.md.fmiVersion} FMU; expected an FMI "
                f"{self.FMI_VERSION}.0 FMU (fmi_version = {self.FMI_VERSION})"
            )
        self.interface = FMUInterface.of(self.md)
        self.name = self.interface.name
        self.vars = self.interface.variables
        self.real_outputs = self.interface.real_outputs
        self.bool_outputs = self.interface.bool_outputs
        self.real_inputs = self.interface.real_inputs
        self.messages: list[tuple[int, str]] = []
        self._errors = errors
        self.slave: FMU2Slave | FMU3Slave | None = None
        self.callbacks = None
        self.env = 0  # componentEnvironment of this instance (see _dispatch_log)
        self.initialized = False  # enterInitializationMode was called since the last reset
        self.fatal = False  # a call returned fmi2Fatal: the instance may only be freed
        unsupported = [v for v in self.interface.outputs if v not in self.real_outputs
                       and v not in self.bool_outputs]
        if unsupported:
            raise ScenarioTypeError(
                f"{self.name}.{unsupported[0]}: only Real and Boolean outputs are supported"
            )

    def log_message(self, status: int, text: str) -> None:
        """Record one message the FMU logged (called through :func:`_dispatch_log`)."""
        self.messages.append((int(status), text))
        if status >= fmi2Error:
            self._errors.append((self, text))

    def load(self) -> None:
        """Extract and load the FMU and instantiate it (logging on, messages captured)."""
        install_exit_guard()  # before loading: see harness.exit_guard
        check_binary(self.path, self.md)  # this platform's, and a library: before extracting
        cwd = os.getcwd()  # fmpy changes into the binary's folder and, if loading fails, stays
        try:
            self.slave = self._SLAVE(guid=self.md.guid, unzipDirectory=extracted(self.path),
                                     modelIdentifier=self.name, instanceName=self.role)
        except Exception as exc:  # noqa: BLE001 - fmpy wraps the loader's OSError in Exception
            os.chdir(cwd)  # relative output paths keep meaning what the user meant
            raise FMUFileError(f"{self.path}: its binary cannot be loaded "
                               f"({' '.join(str(exc).split())})") from None
        track_library(self.slave.dll)
        self.env = next(_ENV_IDS)
        _LOG_TARGETS[self.env] = self
        self.callbacks = self._callbacks()
        self._instantiate()

    def _callbacks(self):
        return _callbacks(self.env)

    def _instantiate(self) -> None:
        # pythonfmu forwards no message at all (not even errors) unless logging is on.
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.initialized = self.fatal = False

    def setup(self, start_time: float, stop_time: float) -> None:
        """``fmi2SetupExperiment(t0, stop)`` (no tolerance)."""
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)

    def enter_initialization(self) -> None:
        """``fmi2EnterInitializationMode`` (after :meth:`setup`)."""
        self.slave.enterInitializationMode()

    def array_args(self, comp: ctypes.c_void_p, vrs: ctypes.Array, values: ctypes.Array) -> tuple:
        """The arguments of a get/set call of the loop (:attr:`C_CALLS`) on ``values``."""
        return comp, vrs, ctypes.c_size_t(len(values)), values

    def step_args(self, comp: ctypes.c_void_p, time: ctypes.c_double, h: float) -> tuple:
        """The arguments of the loop's doStep at the time ``time`` holds, step ``h`` [s]."""
        return comp, time, fmi2Real(h), fmi2Boolean(fmi2True)

    def reset(self) -> None:
        """Back to the state right after instantiation, for the next run.

        ``fmi2Reset`` (pythonfmu builds a fresh Python slave); an instance that returned
        ``fmi2Fatal`` or that cannot be reset is freed and instantiated again instead.
        """
        if not self.fatal:
            try:
                self.slave.reset()
            except FMICallException:
                pass  # the instance is unusable: start it afresh below
            else:
                self.initialized = False
                return
        self._free()
        self._instantiate()

    def set_parameters(self, values: Mapping[str, object]) -> None:
        """Set parameters by name with the FMU's type (call in initialisation mode)."""
        for name, value in values.items():
            var = self.vars[name]
            fmi_type = kind(var.type)
            setter = getattr(self.slave, self._METHODS.get(f"set {fmi_type}",
                                                           self._METHODS["set String"]))
            setter([var.valueReference], [_CASTS.get(fmi_type, str)(value)])

    def read_reals(self, causalities: tuple[str, ...]) -> dict[str, float]:
        """Current values of the Real variables of the given causalities, by name."""
        names = [
            v.name
            for v in self.md.modelVariables
            if kind(v.type) == "Real" and v.causality in causalities
        ]
        values = getattr(self.slave, self._METHODS["get Real"])(
            [self.vars[n].valueReference for n in names])
        return dict(zip(names, values, strict=True))

    def _free(self) -> None:
        """Terminate (if initialised and not fatal) and free the instance."""
        slave = self.slave
        if slave is None or slave.component is None:
            return
        try:
            if self.initialized and not self.fatal:
                slave.terminate()
        except FMICallException:
            pass  # the failure that got us here is already recorded
        finally:
            getattr(slave, self._METHODS["free"])(slave.component)
            slave.component = None

    def close(self) -> None:
        """Terminate and free the instance (idempotent); the library stays loaded.

        fmpy's ``freeInstance()`` also unloads the shared library; here the library stays
        loaded and the extraction is cached per FMU file (:func:`extracted`), so a second
        instance of the same FMU reuses the same handle instead of loading yet another copy.
        The exit problem of pythonfmu libraries left loaded is handled by
        :func:`harness.exit_guard.install_exit_guard`.
        """
        try:
            self._free()
        finally:
            self.slave = None
            _LOG_TARGETS.pop(self.env, None)

    def clear_log(self) -> None:
        """Forget the messages logged so far (the shared error list is cleared by its owner)."""
        self.messages.clear()

    def formatted_log(self) -> list[str]:
        """The messages as ``"[STATUS] <FMU>: message"``, in the order logged."""
        return [f"[{_STATUS_LABELS[s]}] {self.name}: {m}" for s, m in self.messages]


_CASTS = {"Real": float, "Boolean": bool, "Integer": int, "Enumeration": int}


class Instance3(Instance):
    """One FMI 3.0 co-simulation FMU in a role: :class:`Instance` through fmpy's FMU3Slave.

    The same life cycle and messages; what differs is said here: set-up goes to
    ``fmi3EnterInitializationMode`` (no tolerance, the stop time defined), Reals are Float64,
    Booleans ``fmi3Boolean`` (one byte), the get/set calls give the number of values twice, and
    ``fmi3DoStep`` reports through four flags (kept here, read by no one: the FMUs use no
    events, early return or requested termination, and a failed step is its status).
    """

    FMI_VERSION = 3
    C_CALLS = _column(_C_CALLS, FMI_VERSION)
    C_BOOLEAN = fmi3Boolean
    _SLAVE = FMU3Slave
    _METHODS = _column(_SLAVE_METHODS, FMI_VERSION)

    def __init__(self, role: str, path: Path, errors: list):
        super().__init__(role, path, errors)
        self._times = (0.0, None)  # (start, stop) [s] of the next initialisation
        # doStep's output flags: eventHandlingNeeded, terminateSimulation, earlyReturn (bool),
        # lastSuccessfulTime (s)
        self._flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())

    def _callbacks(self):
        env = self.env  # fmpy's FMU3Slave instantiates with no instance environment

        def log(_env, status, category, message) -> None:  # called from C; never raises
            _dispatch_log(env, None, status, category, message)

        return log  # fmpy keeps the C callback made of it with the slave

    def _instantiate(self) -> None:
        self.slave.instantiate(loggingOn=True, logMessage=self.callbacks)
        self.initialized = self.fatal = False

    def setup(self, start_time: float, stop_time: float) -> None:
        """Remember the times for :meth:`enter_initialization` (FMI 3 has no set-up call)."""
        self._times = (start_time, stop_time)

    def enter_initialization(self) -> None:
        """``fmi3EnterInitializationMode`` with the times of :meth:`setup` (no tolerance)."""
        start, stop = self._times
        self.slave.enterInitializationMode(startTime=start, stopTime=stop)

    def array_args(self, comp: ctypes.c_void_p, vrs: ctypes.Array, values: ctypes.Array) -> tuple:
        n = ctypes.c_size_t(len(values))  # as many values as variables: scalars only
        return comp, vrs, n, values, n

    def step_args(self, comp: ctypes.c_void_p, time: ctypes.c_double, h: float) -> tuple:
        # noSetFMUStatePriorToCurrentPoint = true, as fmi2DoStep's; then the flags' addresses
        return (comp, time, fmi3Float64(h), fmi3Boolean(True),
                *(ctypes.byref(flag) for flag in self._flags))


#: The instance class of each FMI version (``Scenario.fmi_version``).
INSTANCES = MappingProxyType({2: Instance, 3: Instance3})


def instance_class(fmi_version: int) -> type[Instance]:
    """The class of an FMU instance of ``fmi_version``; ScenarioValueError for another value."""
    if type(fmi_version) is not int or fmi_version not in INSTANCES:
        raise ScenarioValueError(f"fmi_version: expected one of "
                                 f"{', '.join(map(str, INSTANCES))}, got {fmi_version!r}")
    return INSTANCES[fmi_version]


def _callbacks(env: int) -> fmi2CallbackFunctions:
    """The fmi2 callbacks of one instance; ``env`` is handed back with every message."""
    from fmpy import calloc, free
    from fmpy.logging import addLoggerProxy

    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = env
    # fmpy's proxy formats the variadic message in C, then calls the ONE logger it was last
    # given (a static in fmpy's logging library): hence one dispatcher for all instances.
    addLoggerProxy(ctypes.byref(cb))
    return cb  # kept by the instance as long as it lives


class FMUFailureError(Exception):
    """An FMU call failed or an FMU logged an error; ends the run with status "error"."""

    def __init__(self, inst: Instance, what: str, t: float, *, from_log: bool = False):
        super().__init__(what)
        self.inst, self.what, self.t, self.from_log = inst, what, t, from_log
        self.initialisation = False  # raised by harness.loop.initialise: a refused setting

    def message(self) -> str:
        """One line: the FMU, its role, the time, what failed and what the FMU logged."""
        text = f"{self.inst.name} ({self.inst.role}) failed at t = {self.t:.9g} s: {self.what}"
        if self.from_log:
            return text
        logged = [m for s, m in self.inst.messages if s >= fmi2Error] or [
            m for _, m in self.inst.messages[-1:]
        ]
        return text + (f"; FMU log: {' | '.join(logged)}" if logged else "; the FMU logged nothing")

    def refusal(self) -> str:
        """One line for a failure at initialisation: the FMU, its role and the reason it gave
        (which names the parameter), e.g. ``<model> (plant) refused its configuration at
        initialisation: exitInitializationMode: M must be > 0, got -1.0``."""
        logged = [m for s, m in self.inst.messages if s >= fmi2Error]
        reason = (self.what.removeprefix("logged an error: ") if self.from_log else
                  " | ".join(logged) or f"{self.what}; the FMU logged nothing")
        return f"{self.inst.name} ({self.inst.role}) refused its configuration at " \
               f"initialisation: {reason}"


def failure(inst: Instance, exc: FMICallException, t: float) -> FMUFailureError:
    """The :class:`FMUFailureError` of a failed fmpy call (marks a fatal instance)."""
    if exc.status == fmi2Fatal:
        inst.fatal = True
    return FMUFailureError(inst, str(exc), t)


def call(inst: Instance, t: float, fn, *args):
    """Call a setup-time FMU function; an fmpy FMICallException becomes an FMUFailureError."""
    try:
        return fn(*args)
    except FMICallException as exc:
        raise failure(inst, exc, t) from None


def check_logged_errors(errors: list, t: float) -> None:
    """Raise an :class:`FMUFailureError` for the first error-status message, if any."""
    if errors:
        inst, text = errors[0]
        raise FMUFailureError(inst, f"logged an error: {text}", t, from_log=True)
