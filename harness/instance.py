"""One FMU instance for the harness: load, instantiate, set up, reset, log, free (fmpy FMU2Slave).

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
"""

from __future__ import annotations

import ctypes
import itertools
from collections.abc import Mapping
from pathlib import Path

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
    fmi2Fatal,
)

from harness.errors import ScenarioTypeError
from harness.fmu_archive import extract_fmu, read_model_description
from harness.fmus import install_exit_guard, track_library
from harness.wiring import FMUInterface

__all__ = ["FMUFailureError", "Instance", "call", "check_logged_errors", "extracted", "failure"]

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
_EXTRACTED: dict[tuple, str] = {}


def extracted(path: Path) -> str:
    """Folder the FMU file is extracted to, once per process and file version.

    The archive is checked first (:mod:`harness.fmu_archive`: no extraction of a truncated or
    non-zip file, of members outside the folder, of links) and goes to a private temporary
    folder removed at exit.
    """
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract_fmu(path)
    return _EXTRACTED[key]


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
    """

    def __init__(self, role: str, path: Path, errors: list):
        self.role = role
        self.path = path
        self.md = read_model_description(path)  # the archive checked first
        self.interface = FMUInterface.of(self.md)
        self.name = self.interface.name
        self.vars = self.interface.variables
        self.real_outputs = self.interface.real_outputs
        self.bool_outputs = self.interface.bool_outputs
        self.real_inputs = self.interface.real_inputs
        self.messages: list[tuple[int, str]] = []
        self._errors = errors
        self.slave: FMU2Slave | None = None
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
        install_exit_guard()  # before loading: see harness.fmus on pythonfmu and exit
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=extracted(self.path),
            modelIdentifier=self.name,
            instanceName=self.role,
        )
        track_library(self.slave.dll)
        self.env = next(_ENV_IDS)
        _LOG_TARGETS[self.env] = self
        self.callbacks = _callbacks(self.env)
        self._instantiate()

    def _instantiate(self) -> None:
        # pythonfmu forwards no message at all (not even errors) unless logging is on.
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.initialized = self.fatal = False

    def setup(self, start_time: float, stop_time: float) -> None:
        """``fmi2SetupExperiment(t0, stop)`` (no tolerance)."""
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)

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
            vr = [var.valueReference]
            if var.type == "Real":
                self.slave.setReal(vr, [float(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean(vr, [bool(value)])
            elif var.type in ("Integer", "Enumeration"):
                self.slave.setInteger(vr, [int(value)])
            else:
                self.slave.setString(vr, [str(value)])

    def read_reals(self, causalities: tuple[str, ...]) -> dict[str, float]:
        """Current values of the Real variables of the given causalities, by name."""
        names = [
            v.name
            for v in self.md.modelVariables
            if v.type == "Real" and v.causality in causalities
        ]
        values = self.slave.getReal([self.vars[n].valueReference for n in names])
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
            slave.fmi2FreeInstance(slave.component)
            slave.component = None

    def close(self) -> None:
        """Terminate and free the instance (idempotent); the library stays loaded.

        fmpy's ``freeInstance()`` also unloads the shared library; here the library stays
        loaded and the extraction is cached per FMU file (:func:`extracted`), so a second
        instance of the same FMU reuses the same handle instead of loading yet another copy.
        The exit problem of pythonfmu libraries left loaded is handled by
        :func:`harness.fmus.install_exit_guard`.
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

    def message(self) -> str:
        """One line: the FMU, its role, the time, what failed and what the FMU logged."""
        text = f"{self.inst.name} ({self.inst.role}) failed at t = {self.t:.9g} s: {self.what}"
        if self.from_log:
            return text
        logged = [m for s, m in self.inst.messages if s >= fmi2Error] or [
            m for _, m in self.inst.messages[-1:]
        ]
        return text + (f"; FMU log: {' | '.join(logged)}" if logged else "; the FMU logged nothing")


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
