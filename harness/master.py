"""Fixed-step co-simulation master for one plant FMU and one controller FMU (fmpy FMU2Slave).

Semantics (harness/CONTRACT.md, "Sampled-data semantics of the harness"):

* grid t_k = t0 + k h, k = 0..N, N = round((stop - t0)/h), computed from k (never t += h);
* initialisation: instantiate, setupExperiment(t0, stop), enterInitializationMode, parameters
  set by name with the FMU's type, exitInitializationMode, then one initial exchange
  (plant outputs -> controller inputs, controller outputs -> plant inputs);
* ``gauss-seidel``: at t_k read the plant, set the controller inputs, read the controller,
  set the plant inputs, step both; ``jacobi``: read both, then set both, then step both;
* row k records the plant outputs and the controller outputs as read at t_k; at t_N the same
  exchange is done without a step;
* a bound (y > y_max) or contact ends the run with status "bound"/"contact"; an FMU error,
  discard, error-status log message or non-finite value ends it with status "error".

The stepping loop is deliberately lean: per FMU and step one ``fmi2GetReal`` and one
``fmi2SetReal`` on preallocated ctypes buffers (plus one ``fmi2GetBoolean`` for FMUs with
Boolean outputs), results written into a preallocated numpy array.
"""

from __future__ import annotations

import atexit
import ctypes
import itertools
import math
import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
    fmi2Real,
    fmi2True,
    fmi2ValueReference,
)

from harness.errors import ScenarioTypeError, UnknownParameterError, UnknownVariableError, nearest
from harness.fmus import fmu_path, install_exit_guard, track_library
from harness.result import SimulationResult
from harness.scenario import Scenario, accepts

__all__ = ["Connection", "check_parameters", "default_connections", "plan_connections",
           "simulate"]

ROLES = ("plant", "controller")
_STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")


@dataclass(frozen=True)
class Connection:
    """Input ``dst_role.dst`` takes its value from output ``src_role.src`` at every exchange."""

    dst_role: str
    dst: str
    src_role: str
    src: str

    def __str__(self) -> str:
        return f"{self.dst_role}.{self.dst} <- {self.src_role}.{self.src}"


@dataclass
class _Ports:
    """Preallocated ctypes value buffers of one FMU (outputs read, inputs written)."""

    real_out_vr: ctypes.Array
    real_out: ctypes.Array
    bool_out_vr: ctypes.Array
    bool_out: ctypes.Array
    real_in_vr: ctypes.Array
    real_in: ctypes.Array
    # (input index j, source buffer, source index i): real_in[j] = source[i] at each exchange
    plan: list = field(default_factory=list)


_LOG_TARGETS: dict[int, _Instance] = {}  # componentEnvironment -> the live instance
_ENV_IDS = itertools.count(1)


def _dispatch_log(env, instance, status, category, message) -> None:
    """The one fmi2 logger of the master: routes each message to the instance that logged it.

    Called from C: must never raise.
    """
    try:
        inst = _LOG_TARGETS.get(env or 0)
        if inst is not None:
            inst.log_message(status, message.decode("utf-8", "replace") if message else "")
    except Exception:  # noqa: BLE001 - nothing may escape into the FMU
        pass


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)  # module-level: must outlive every instance


class _Instance:
    """One FMU: its model description, its fmpy slave and the messages it logged."""

    def __init__(self, role: str, path: Path, errors: list):
        self.role = role
        self.path = path
        self.md = read_model_description(str(path))
        self.name = self.md.coSimulation.modelIdentifier
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.real_outputs = self._names("output", "Real")
        self.bool_outputs = self._names("output", "Boolean")
        self.real_inputs = self._names("input", "Real")
        self.messages: list[tuple[int, str]] = []
        self._errors = errors  # shared: (instance, message) of every status >= fmi2Error
        self.slave: FMU2Slave | None = None
        self.unzipdir: str | None = None
        self.callbacks = None
        self.env = 0  # componentEnvironment of this instance (see _dispatch_log)
        self.initialized = False
        unsupported = [
            v.name
            for v in self.md.modelVariables
            if v.causality == "output" and v.type not in ("Real", "Boolean")
        ]
        if unsupported:
            raise ScenarioTypeError(
                f"{self.name}.{unsupported[0]}: only Real and Boolean outputs are supported"
            )

    def _names(self, causality: str, type_: str) -> list[str]:
        return [
            v.name for v in self.md.modelVariables if v.causality == causality and v.type == type_
        ]

    def log_message(self, status: int, text: str) -> None:
        """Record one message the FMU logged (called through :func:`_dispatch_log`)."""
        self.messages.append((int(status), text))
        if status >= fmi2Error:
            self._errors.append((self, text))

    def open(self, start_time: float, stop_time: float) -> None:
        """Extract, load, instantiate (logging on, messages captured) and set up the FMU."""
        from fmpy import calloc, free
        from fmpy.logging import addLoggerProxy

        self.unzipdir = _extracted(self.path)
        install_exit_guard()  # before loading: see harness.fmus on pythonfmu and exit
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.name,
            instanceName=self.role,
        )
        track_library(self.slave.dll)
        self.env = next(_ENV_IDS)
        _LOG_TARGETS[self.env] = self
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = self.env  # handed back with every message: who logged it
        # fmpy's proxy formats the variadic message in C, then calls the ONE logger it was last
        # given (a static in fmpy's logging library): hence one dispatcher for all instances.
        addLoggerProxy(ctypes.byref(cb))
        self.callbacks = cb  # keep the callbacks alive as long as the instance
        # pythonfmu forwards no message at all (not even errors) unless logging is on.
        self.slave.instantiate(callbacks=cb, loggingOn=True)
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)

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

    def close(self) -> None:
        """Terminate (if initialised) and free the instance; the library stays loaded.

        fmpy's ``freeInstance()`` also unloads the shared library; here the library stays
        loaded and the extraction is cached per FMU file (:func:`_extracted`), so a second
        run of the same FMU reuses the same handle instead of loading yet another copy. The
        exit problem of pythonfmu libraries left loaded is handled by
        :func:`harness.fmus.install_exit_guard`.
        """
        slave, self.slave = self.slave, None
        _LOG_TARGETS.pop(self.env, None)
        if slave is None or slave.component is None:
            return
        try:
            if self.initialized:
                slave.terminate()
        except FMICallException:
            pass  # the failure that got us here is already recorded
        finally:
            slave.fmi2FreeInstance(slave.component)
            slave.component = None

    def formatted_log(self) -> list[str]:
        return [f"[{_STATUS_LABELS[s]}] {self.name}: {m}" for s, m in self.messages]


def check_parameters(variables: Mapping[str, object], values: Mapping[str, object],
                     who: str) -> None:
    """Raise if a scenario value names no settable parameter or has the wrong type.

    ``variables`` maps names to the FMU's model-description variables; ``who`` names the FMU
    in the messages (e.g. ``"MaglevPlant (plant)"``).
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
        kind = settable[name].type
        if not accepts(kind, value):
            raise ScenarioTypeError(
                f"{name}: expected a {kind} value for {who}, "
                f"got {type(value).__name__} {value!r}"
            )


def default_connections(plant: _Instance, controller: _Instance) -> list[Connection]:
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
    plant: _Instance, controller: _Instance, overrides: Mapping[str, str]
) -> list[Connection]:
    """The defaults, with each ``"role.input" = "role.output"`` of the scenario replacing
    the default source of that input. Raises UnknownVariableError for a bad endpoint."""
    insts = {"plant": plant, "controller": controller}
    conns = {(c.dst_role, c.dst): c for c in default_connections(plant, controller)}
    for key, value in overrides.items():
        dst_role, dst = _endpoint(key, insts, "input", f"connections key {key!r}")
        src_role, src = _endpoint(value, insts, "output", f"connections[{key!r}]")
        conns[(dst_role, dst)] = Connection(dst_role, dst, src_role, src)
    return list(conns.values())


def _endpoint(text: str, insts: Mapping[str, _Instance], causality: str, where: str):
    role, _, name = text.partition(".")
    if role not in insts or not name:
        raise UnknownVariableError(
            f"{text}: expected 'plant.<{causality}>' or 'controller.<{causality}>' in {where}"
        )
    inst = insts[role]
    names = inst.real_inputs if causality == "input" else inst.real_outputs
    if name not in names:
        raise UnknownVariableError(
            f"{text}: {inst.name} ({role}) has no Real {causality} {name!r}"
            f"{nearest(name, names)} in {where}; its Real {causality}s: {', '.join(names)}"
        )
    return role, name


def _column_names(plant: _Instance, controller: _Instance) -> list[tuple[str, str, str]]:
    """(role, variable, column name) of every output; clashing names get a role prefix."""
    p_out = [v.name for v in plant.md.modelVariables if v.causality == "output"]
    c_out = [v.name for v in controller.md.modelVariables if v.causality == "output"]
    clash = set(p_out) & set(c_out)
    cols = [("plant", n, f"plant.{n}" if n in clash else n) for n in p_out]
    cols += [("controller", n, f"controller.{n}" if n in clash else n) for n in c_out]
    return cols


def _ports(inst: _Instance) -> _Ports:
    def vrs(names):
        return (fmi2ValueReference * len(names))(*(inst.vars[n].valueReference for n in names))

    return _Ports(
        real_out_vr=vrs(inst.real_outputs),
        real_out=(fmi2Real * len(inst.real_outputs))(),
        bool_out_vr=vrs(inst.bool_outputs),
        bool_out=(fmi2Boolean * len(inst.bool_outputs))(),
        real_in_vr=vrs(inst.real_inputs),
        real_in=(fmi2Real * len(inst.real_inputs))(),
    )


def _wire(conns, insts: Mapping[str, _Instance], ports: Mapping[str, _Ports]) -> None:
    for c in conns:
        dst = ports[c.dst_role]
        j = insts[c.dst_role].real_inputs.index(c.dst)
        i = insts[c.src_role].real_outputs.index(c.src)
        dst.plan.append((j, ports[c.src_role].real_out, i))


_EXTRACTED: dict[tuple, str] = {}


def _extracted(path: Path) -> str:
    """Folder the FMU file is extracted to, once per process and file version."""
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(str(path))
        atexit.register(shutil.rmtree, _EXTRACTED[key], ignore_errors=True)
    return _EXTRACTED[key]


class _FMUFailureError(Exception):
    """Internal: an FMU call failed or an FMU logged an error; ends the run with "error"."""

    def __init__(self, inst: _Instance, what: str, t: float, *, from_log: bool = False):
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


def _call(inst: _Instance, t: float, fn, *args):
    """Call a setup-time FMU function, turning an fmpy FMICallException into a _FMUFailureError."""
    try:
        return fn(*args)
    except FMICallException as exc:
        raise _FMUFailureError(inst, str(exc), t) from None


def _check_logged_errors(errors: list, t: float) -> None:
    if errors:
        inst, text = errors[0]
        raise _FMUFailureError(inst, f"logged an error: {text}", t, from_log=True)


def _initialise(insts: Mapping[str, _Instance], scenario: Scenario, errors: list) -> None:
    t0, stop = scenario.start_time, scenario.stop_time
    specs = {"plant": scenario.plant, "controller": scenario.controller}
    for inst in insts.values():
        inst.open(t0, stop)
    for inst in insts.values():
        _call(inst, t0, inst.slave.enterInitializationMode)
        inst.initialized = True
    for role, inst in insts.items():
        _call(inst, t0, inst.set_parameters, specs[role].parameters)
    for inst in insts.values():
        _call(inst, t0, inst.slave.exitInitializationMode)
    # Design errors are logged with fmi2Error while exitInitializationMode returns OK.
    _check_logged_errors(errors, t0)


def _read(inst: _Instance, p: _Ports) -> None:
    slave = inst.slave
    slave.fmi2GetReal(slave.component, p.real_out_vr, len(p.real_out), p.real_out)
    if len(p.bool_out):
        slave.fmi2GetBoolean(slave.component, p.bool_out_vr, len(p.bool_out), p.bool_out)


def _feed(inst: _Instance, p: _Ports) -> None:
    for j, src, i in p.plan:
        p.real_in[j] = src[i]
    if len(p.real_in):
        inst.slave.fmi2SetReal(inst.slave.component, p.real_in_vr, len(p.real_in), p.real_in)


def _initial_exchange(lp: _Loop) -> None:
    """Plant outputs -> controller inputs, controller outputs -> plant inputs (once, at t0)."""
    _call(lp.plant, lp.t0, _read, lp.plant, lp.pp)
    _call(lp.controller, lp.t0, _feed, lp.controller, lp.cp)
    _call(lp.controller, lp.t0, _read, lp.controller, lp.cp)
    _call(lp.plant, lp.t0, _feed, lp.plant, lp.pp)
    _check_logged_errors(lp.errors, lp.t0)


@dataclass
class _Loop:
    """Everything the stepping loop needs, prepared once."""

    plant: _Instance
    controller: _Instance
    pp: _Ports
    cp: _Ports
    data: np.ndarray  # (N+1, n_real_out_plant + n_real_out_controller) float64
    bdata: np.ndarray  # (N+1, n_bool_out_plant + n_bool_out_controller) int32
    times: np.ndarray  # (N+1,) the t_k the loop used, recorded as the time column
    errors: list
    t0: float
    h: float
    n: int
    y_max: float | None
    iy: int | None  # index of the plant output y in pp.real_out
    ic: int | None  # index of the plant output contact in pp.bool_out
    rows: int = 0  # rows of data recorded so far (kept up to date for a failure's trace)


def _end_checks(lp: _Loop, k: int, t: float):
    """After row k is recorded: (n_rows, status, message) if the run ends here, else None."""
    if not math.isfinite(lp.data[k].sum()):
        bad = [n for n, x in zip(_real_names(lp), lp.data[k], strict=True) if not math.isfinite(x)]
        if bad:
            return k, "error", f"non-finite value of {', '.join(bad)} at t = {t:.9g} s"
    if lp.ic is not None and lp.pp.bool_out[lp.ic]:
        y = lp.pp.real_out[lp.iy] if lp.iy is not None else float("nan")
        return (
            k + 1,
            "contact",
            f"ball at the magnet face (y = {y:.6g} m) at t = {t:.9g} s",
        )
    if lp.y_max is not None and lp.pp.real_out[lp.iy] > lp.y_max:
        y = lp.pp.real_out[lp.iy]
        return k + 1, "bound", f"y = {y:.6g} m exceeds y_max = {lp.y_max:g} m at t = {t:.9g} s"
    return None


def _real_names(lp: _Loop) -> list[str]:
    return [f"{lp.plant.name}.{n}" for n in lp.plant.real_outputs] + [
        f"{lp.controller.name}.{n}" for n in lp.controller.real_outputs
    ]


def _bind(inst: _Instance, p: _Ports) -> tuple:
    """The raw fmpy calls and buffers of one FMU, as locals for the stepping loop."""
    s = inst.slave
    return (
        s.component, s.fmi2GetReal, s.fmi2GetBoolean, s.fmi2SetReal, s.fmi2DoStep,
        p.real_out_vr, p.real_out, len(p.real_out), p.bool_out_vr, p.bool_out, len(p.bool_out),
        p.real_in_vr, p.real_in, len(p.real_in), p.plan,
    )  # fmt: skip


def _run_loop(lp: _Loop, *, jacobi: bool):
    """Step from t_0 to t_N; returns (n_rows, status, message), raises _FMUFailureError.

    Gauss-Seidel: read the plant, set the controller inputs, read the controller, set the
    plant inputs, step both (u_k = f(x_k)). Jacobi: read both, set both, step both (a
    feedthrough controller's output then lags one step: u_k = f(x_{k-1}) for k >= 1).
    """
    (pc, p_get, p_getb, p_set, p_step, p_ovr, p_out, p_no, p_bvr, p_bout, p_nb,
     p_ivr, p_in, p_ni, p_plan) = _bind(lp.plant, lp.pp)  # fmt: skip
    (cc, c_get, c_getb, c_set, c_step, c_ovr, c_out, c_no, c_bvr, c_bout, c_nb,
     c_ivr, c_in, c_ni, c_plan) = _bind(lp.controller, lp.cp)  # fmt: skip
    p_view, c_view = np.ctypeslib.as_array(p_out), np.ctypeslib.as_array(c_out)
    pb_view, cb_view = np.ctypeslib.as_array(p_bout), np.ctypeslib.as_array(c_bout)
    data, bdata, times, errors = lp.data, lp.bdata, lp.times, lp.errors
    t0, h, n = lp.t0, lp.h, lp.n
    plant, controller = lp.plant, lp.controller
    has_bool = p_nb + c_nb > 0
    isfinite = math.isfinite
    ic = -1 if lp.ic is None else lp.ic
    iy = 0 if lp.iy is None else lp.iy  # y_max needs a "y" output (checked in _prepare)
    y_max = math.inf if lp.y_max is None else lp.y_max
    who, t, rows = plant, t0, 0
    # fmpy's _call raises FMICallException for any status above fmi2Warning, so a call that
    # returns has returned OK or Warning (warnings stay in the FMU's log).
    try:
        for k in range(n + 1):
            t = t0 + k * h  # from k, never accumulated
            who = plant
            p_get(pc, p_ovr, p_no, p_out)
            if p_nb:
                p_getb(pc, p_bvr, p_nb, p_bout)
            if jacobi:  # read everything before any input is set
                who = controller
                c_get(cc, c_ovr, c_no, c_out)
                if c_nb:
                    c_getb(cc, c_bvr, c_nb, c_bout)
            for j, src, i in c_plan:
                c_in[j] = src[i]
            who = controller
            if c_ni:
                c_set(cc, c_ivr, c_ni, c_in)
            if not jacobi:  # the controller output now sees x_k (feedthrough)
                c_get(cc, c_ovr, c_no, c_out)
                if c_nb:
                    c_getb(cc, c_bvr, c_nb, c_bout)
            # (Jacobi: the buffers still hold what was read at t_k, before any set.)
            for j, src, i in p_plan:
                p_in[j] = src[i]
            who = plant
            if p_ni:
                p_set(pc, p_ivr, p_ni, p_in)
            times[k] = t
            row = data[k]
            row[:p_no] = p_view
            row[p_no:] = c_view
            if has_bool:
                brow = bdata[k]
                brow[:p_nb] = pb_view
                brow[p_nb:] = cb_view
            rows = k + 1
            # The same conditions as _end_checks, inlined on locals (this runs every step).
            if not isfinite(row.sum()) or (ic >= 0 and p_bout[ic]) or p_out[iy] > y_max:
                end = _end_checks(lp, k, t)
                if end is not None:  # (None only if a sum of huge finite values overflowed)
                    return end
            if k == n:  # at t_N the exchange is done, without a step
                break
            p_step(pc, t, h, fmi2True)
            who = controller
            c_step(cc, t, h, fmi2True)
            if errors:
                _check_logged_errors(errors, t)
    except FMICallException as exc:
        raise _FMUFailureError(who, str(exc), t) from None
    finally:
        lp.rows = rows
    return n + 1, "ok", ""


def _prepare(scenario: Scenario, fmu_dir, fmu_paths, errors: list):
    """Read both model descriptions and check names, types and connections (no instances)."""
    insts = {
        role: _Instance(
            role,
            fmu_path(getattr(scenario, role).fmu, fmu_dir=fmu_dir, fmu_paths=fmu_paths),
            errors,
        )
        for role in ROLES
    }
    for role, inst in insts.items():
        check_parameters(inst.vars, getattr(scenario, role).parameters,
                         f"{inst.name} ({inst.role})")
    conns = plan_connections(insts["plant"], insts["controller"], scenario.connections)
    if scenario.bounds.y_max is not None and "y" not in insts["plant"].real_outputs:
        raise UnknownVariableError(
            f"bounds.y_max: {insts['plant'].name} (plant) has no Real output 'y' to bound"
        )
    return insts, conns


def _make_loop(scenario: Scenario, insts, conns, errors: list) -> _Loop:
    plant, controller = insts["plant"], insts["controller"]
    ports = {role: _ports(inst) for role, inst in insts.items()}
    _wire(conns, insts, ports)
    n = scenario.n_steps
    n_real = len(plant.real_outputs) + len(controller.real_outputs)
    n_bool = len(plant.bool_outputs) + len(controller.bool_outputs)
    return _Loop(
        plant=plant,
        controller=controller,
        pp=ports["plant"],
        cp=ports["controller"],
        data=np.zeros((n + 1, n_real)),
        bdata=np.zeros((n + 1, n_bool), dtype=np.int32),
        times=np.zeros(n + 1),
        errors=errors,
        t0=scenario.start_time,
        h=scenario.step,
        n=n,
        y_max=scenario.bounds.y_max,
        iy=plant.real_outputs.index("y") if "y" in plant.real_outputs else None,
        ic=plant.bool_outputs.index("contact") if "contact" in plant.bool_outputs else None,
    )


def _to_array(lp: _Loop, n_rows: int) -> np.ndarray:
    cols = _column_names(lp.plant, lp.controller)
    insts = {"plant": lp.plant, "controller": lp.controller}
    real_pos, bool_pos = {}, {}
    for role in ROLES:
        for name in insts[role].real_outputs:
            real_pos[(role, name)] = len(real_pos)
        for name in insts[role].bool_outputs:
            bool_pos[(role, name)] = len(bool_pos)
    dtype = [("time", np.float64)] + [
        (col, np.bool_ if (role, var) in bool_pos else np.float64) for role, var, col in cols
    ]
    arr = np.zeros(n_rows, dtype=dtype)
    arr["time"] = lp.times[:n_rows]
    for role, var, col in cols:
        if (role, var) in bool_pos:
            arr[col] = lp.bdata[:n_rows, bool_pos[(role, var)]] != 0
        else:
            arr[col] = lp.data[:n_rows, real_pos[(role, var)]]
    return arr


def simulate(
    scenario: Scenario,
    *,
    fmu_dir: str | Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
) -> SimulationResult:
    """Co-simulate the scenario's plant and controller FMUs on the fixed communication grid.

    Parameters
    ----------
    scenario : Scenario
        What to run (see :func:`harness.scenario.load_scenario`).
    fmu_dir : path, optional
        Folder with ``<Name>.fmu`` (default ``$MBSS_FMU_DIR`` or ``<repo>/dist``).
    fmu_paths : mapping, optional
        ``{model identifier: path}``, taking precedence over ``fmu_dir``.

    Returns
    -------
    SimulationResult
        The trace, ``N + 1`` rows for a complete run; status ``ok``, ``bound``, ``contact``
        or ``error`` (an FMU failure or a non-finite value: the trace up to that point).

    Raises
    ------
    ConfigurationError
        (subclasses of) for a missing FMU file, an unknown parameter or connection endpoint,
        or a value of the wrong type; nothing is instantiated then.
    """
    t_start = time.perf_counter()
    errors: list = []
    insts, conns = _prepare(scenario, fmu_dir, fmu_paths, errors)
    lp = _make_loop(scenario, insts, conns, errors)
    parameters: dict = {}
    n_rows, status, message = 0, "ok", ""
    try:
        _initialise(insts, scenario, errors)
        for role, inst in insts.items():
            parameters[role] = inst.read_reals(("parameter", "calculatedParameter"))
        _initial_exchange(lp)
        n_rows, status, message = _run_loop(lp, jacobi=scenario.algorithm == "jacobi")
    except _FMUFailureError as failure:
        status, message = "error", failure.message()
        n_rows = lp.rows
    finally:
        for inst in insts.values():
            inst.close()
    return SimulationResult(
        array=_to_array(lp, n_rows),
        status=status,
        message=message,
        scenario=scenario.name,
        algorithm=scenario.algorithm,
        step=scenario.step,
        start_time=scenario.start_time,
        stop_time=scenario.stop_time,
        parameters=parameters,
        log=tuple(insts["plant"].formatted_log() + insts["controller"].formatted_log()),
        wall_time=time.perf_counter() - t_start,
    )
