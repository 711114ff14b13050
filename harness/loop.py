"""The stepping loop in Python: initialisation, the initial exchange, Gauss-Seidel or Jacobi.

It computes what harness/CONTRACT.md specifies ("Sampled-data semantics of the harness");
:func:`end_conditions` is the one place a run's end is decided and worded, and the compiled
loop (:mod:`harness.cloop`) makes the same calls. Each FMU is a :class:`Side`: its Real outputs
a slice of one buffer both FMUs share (a row is one copy), its connected inputs read straight
from that buffer when they are one block of it, and per step one get of its Reals (and of its
Booleans, if any), one set of its connected inputs (one more per ``[inputs]`` signal driving it:
:mod:`harness.inputs`) and one step, each a :class:`Call` whose arguments are built once per run
(the FMI 3.0 functions and arguments come from :class:`harness.instance.Instance3`).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Boolean, fmi2Real, fmi2ValueReference, fmi2Warning

from .instance import FMUFailureError, Instance, call, check_logged_errors, failure
from .interrupt import REQUESTED, signal_name
from .scenario import Scenario
from .wiring import Connection

__all__ = ["Call", "Loop", "Side", "bind", "c_library", "end_conditions", "initial_exchange",
           "initialise", "make_sides", "run_loop"]


class _CallError(Exception):
    """A loop call of ``inst`` returned a status above fmi2Warning (``exc`` says which)."""

    def __init__(self, inst: Instance, exc: FMICallException):
        super().__init__(str(exc))
        self.inst, self.exc = inst, exc


class Call(NamedTuple):
    """One FMI call of the loop: ``fn(*args)`` returns its fmi2Status (an int).

    ``fn`` is the FMU's C function (or, for a gathered input, a Python function doing the copy
    and the call); ``args`` are ctypes objects made once per run, mutated in place where a value
    changes per step (the time of ``fmi2DoStep``), passed without ctypes argument conversion
    and without releasing the GIL (a pythonfmu FMU takes it right back). ``inst`` and ``name``
    say who failed.
    """

    fn: Callable[..., int]
    args: tuple
    inst: Instance
    name: str


def c_library(dll) -> ctypes.PyDLL:
    """The FMU's loaded library as a :class:`ctypes.PyDLL` (same handle, nothing loaded again).

    A pythonfmu FMU takes the GIL on entry to every call; ctypes' ordinary ``CDLL`` releases it
    first, so each call would hand it over twice. ``PyDLL`` keeps it held across the call.
    """
    return ctypes.PyDLL(dll._name, handle=dll._handle)


def _vrs(inst: Instance, names) -> ctypes.Array:
    return (fmi2ValueReference * len(names))(*(inst.vars[n].valueReference for n in names))


@dataclass(eq=False)
class Side:
    """One FMU as the stepping loop drives it.

    Attributes
    ----------
    inst : Instance
        The FMU.
    out : ctypes array of fmi2Real, shape (n_real_outputs,)
        Its Real outputs as last read: a slice of the run's shared output buffer.
    bool_out : ctypes array of fmi2Boolean, shape (n_bool_outputs,)
        Its Boolean outputs as last read: a slice of the shared Boolean buffer.
    inp : ctypes array of fmi2Real, shape (n_connected_inputs,)
        Its connected Real inputs (:attr:`inputs`) as last written (when they are gathered, see
        :meth:`bind`).
    plan : list of (int, int)
        ``(j, i)``: ``inp[j]`` takes the shared output buffer's ``i``-th value at each exchange.
    read, write, step : tuple of Call
        Made by :meth:`bind` for the current fmi2 component: ``read`` gets the outputs into
        ``out`` / ``bool_out``, ``write`` sets the inputs from the shared buffer, ``step`` is
        ``fmi2DoStep`` at the time held in :attr:`time` (a ``c_double`` the loop sets).
    """

    inst: Instance
    out: ctypes.Array
    bool_out: ctypes.Array
    inp: ctypes.Array
    inputs: tuple = ()  # the names of inp: the connected Real inputs
    plan: list = field(default_factory=list)
    read: tuple = ()
    write: tuple = ()
    step: tuple = ()
    time: ctypes.c_double = field(default_factory=fmi2Real)
    _library: tuple = ()  # (fmpy's library object, the same as a PyDLL), made once per library

    def bind(self, shared_out: ctypes.Array, h: float) -> None:
        """Make :attr:`read`, :attr:`write` and :attr:`step` for the instance's component.

        ``h`` is the communication step [s] of the run.
        """
        inst, dll = self.inst, self.inst.slave.dll
        if not self._library or self._library[0] is not dll:
            self._library = (dll, c_library(dll))
        lib, comp = self._library[1], ctypes.c_void_p(inst.slave.component)
        # the C functions and their arguments as the instance's FMI version has them
        fn = {what: (getattr(lib, name), name) for what, name in inst.C_CALLS.items()}

        def make(what: str, args: tuple) -> Call:
            return Call(fn[what][0], args, inst, fn[what][1])

        self.read = (make("get_real", inst.array_args(comp, _vrs(inst, inst.real_outputs),
                                                      self.out)),)
        if len(self.bool_out):
            self.read += (make("get_boolean", inst.array_args(
                comp, _vrs(inst, inst.bool_outputs), self.bool_out)),)
        self.write = self._write(fn["set_real"], comp, shared_out) if len(self.inp) else ()
        self.step = (make("do_step", inst.step_args(comp, self.time, h)),)

    def _write(self, set_real: tuple, comp, shared_out: ctypes.Array) -> tuple:
        """The input call (``set_real``: the C function and its name): straight from the shared
        buffer when every input takes one value of a contiguous block of it, in order; else
        gathered into :attr:`inp` first."""
        (set_real, name), inst = set_real, self.inst
        inp, plan = self.inp, sorted(self.plan, key=lambda p: p[1])
        names = [self.inputs[j] for j, _ in plan]
        first = plan[0][1] if plan else 0
        if len(plan) == len(inp) and [i for _, i in plan] == list(range(first, first + len(inp))):
            source = (fmi2Real * len(inp)).from_buffer(shared_out, ctypes.sizeof(fmi2Real) * first)
            return (Call(set_real, inst.array_args(comp, _vrs(inst, names), source), inst, name),)
        args, pairs = inst.array_args(comp, _vrs(inst, self.inputs), inp), plan

        def gather() -> int:
            for j, i in pairs:
                inp[j] = shared_out[i]
            return set_real(*args)

        return (Call(gather, (), inst, name),)


def make_sides(plant: Instance, controller: Instance, conns: list[Connection]):
    """The two :class:`Side` objects and the shared output buffers, wired by ``conns``.

    Returns
    -------
    sides : dict
        ``{"plant": Side, "controller": Side}``.
    out : ctypes array of fmi2Real, shape (n_real_plant + n_real_controller,)
        The Real outputs of both, plant first (a row of the trace, as read).
    bool_out : ctypes array of fmi2Boolean, shape (n_bool_plant + n_bool_controller,)
        The Boolean outputs of both, plant first.
    """
    insts = {"plant": plant, "controller": controller}
    n_real = {r: len(i.real_outputs) for r, i in insts.items()}
    n_bool = {r: len(i.bool_outputs) for r, i in insts.items()}
    out = (fmi2Real * sum(n_real.values()))()
    # the C type of a Boolean of the FMUs' FMI version (fmi2Boolean for FMI 2, the default)
    boolean = getattr(plant, "C_BOOLEAN", fmi2Boolean)
    bool_out = (boolean * sum(n_bool.values()))()
    first = {"plant": 0, "controller": n_real["plant"]}  # offset of each FMU in `out`
    # the connected inputs, in model-description order; the others keep their start values
    # (or are driven by the scenario's [inputs], with a call of their own)
    fed = {(c.dst_role, c.dst) for c in conns}
    inputs = {r: tuple(n for n in i.real_inputs if (r, n) in fed) for r, i in insts.items()}
    bfirst = {"plant": 0, "controller": n_bool["plant"]}
    clock = fmi2Real()  # both step at the same t_k: one time argument, set once per step
    sides = {
        role: Side(
            inst=inst,
            out=(fmi2Real * n_real[role]).from_buffer(out, ctypes.sizeof(fmi2Real) * first[role]),
            bool_out=(boolean * n_bool[role]).from_buffer(
                bool_out, ctypes.sizeof(boolean) * bfirst[role]),
            inp=(fmi2Real * len(inputs[role]))(),
            inputs=inputs[role],
            time=clock,
        )
        for role, inst in insts.items()
    }
    for c in conns:
        j = inputs[c.dst_role].index(c.dst)
        i = first[c.src_role] + insts[c.src_role].real_outputs.index(c.src)
        sides[c.dst_role].plan.append((j, i))
    return sides, out, bool_out


@dataclass
class Loop:
    """Everything one run of the stepping loop needs, prepared before it starts."""

    plant: Side
    controller: Side
    out: ctypes.Array  # the shared Real output buffer (see make_sides)
    bool_out: ctypes.Array  # the shared Boolean output buffer
    data: np.ndarray  # (N+1, n_real_out_plant + n_real_out_controller) float64
    # (N+1, n_bool_out_plant + n_bool_out_controller) int32, zeros when made: the loop copies
    # only the rows with a true value
    bdata: np.ndarray
    errors: list  # shared with both instances: error-status log messages
    t0: float
    h: float
    n: int
    y_max: float | None
    rows: int = 0  # rows of data recorded so far (kept up to date for a failure's trace)
    feeds: Mapping = field(default_factory=dict)  # role -> harness.inputs.Feed ([inputs])

    def times(self, n_rows: int) -> np.ndarray:
        """(n_rows,) the t_k = t0 + k h [s] of rows 0..n_rows-1, from k as in the loop."""
        return self.t0 + np.arange(n_rows) * self.h


def initialise(insts: Mapping[str, Instance], scenario: Scenario, errors: list, *,
               feeds: Mapping = MappingProxyType({})) -> None:
    """setupExperiment, enterInitializationMode, parameters (and the t0 values of the
    ``[inputs]`` feeds), exitInitializationMode (both FMUs).

    Raises FMUFailureError for a failed call or an error-status log message, marked as one
    of initialisation (``initialisation = True``: the FMU refused the configuration).
    """
    try:
        _initialise(insts, scenario, errors, feeds)
    except FMUFailureError as exc:
        exc.initialisation = True
        raise


def _initialise(insts: Mapping[str, Instance], scenario: Scenario, errors: list,
                feeds: Mapping) -> None:
    t0, stop = scenario.start_time, scenario.stop_time
    specs = {"plant": scenario.plant, "controller": scenario.controller}
    for inst in insts.values():
        call(inst, t0, inst.setup, t0, stop)
    for inst in insts.values():
        call(inst, t0, inst.enter_initialization)
        inst.initialized = True
    for role, inst in insts.items():
        call(inst, t0, inst.set_parameters, specs[role].parameters)
    for role, feed in feeds.items():  # [inputs] at t0: an FMU may design from them
        inst = insts[role]
        call(inst, t0, inst.set_parameters, dict(zip(feed.names, feed.values[0], strict=True)))
    for inst in insts.values():
        call(inst, t0, inst.slave.exitInitializationMode)
    # Design errors are logged with fmi2Error while exitInitializationMode returns OK.
    check_logged_errors(errors, t0)


def _run(calls) -> None:
    """Make each call in turn; raise ``_CallError`` at the first status above fmi2Warning."""
    for fn, args, inst, name in calls:
        if (status := fn(*args)) > fmi2Warning:
            raise _CallError(inst, FMICallException(name, status))


def _exchange(lp: Loop, *, jacobi: bool, feeds: Mapping = MappingProxyType({})) -> tuple:
    """The calls of one exchange at t_k, in order (see :func:`run_loop`); ``feeds`` (role ->
    tuple of Call) set a side's ``[inputs]`` just before its connected inputs."""
    plant, controller = lp.plant, lp.controller
    p_write = feeds.get("plant", ()) + plant.write
    c_write = feeds.get("controller", ()) + controller.write
    if jacobi:  # read everything before any input is set
        return plant.read + controller.read + c_write + p_write
    return plant.read + c_write + controller.read + p_write


def _feed_calls(lp: Loop) -> dict:
    """role -> (the Call that sets the next grid row of that side's ``[inputs]`` feed,): one
    fmi2SetReal per exchange, the k-th call setting row k (the sides must be bound)."""
    calls = {}
    for role, feed in lp.feeds.items():
        side = lp.plant if role == "plant" else lp.controller
        inst, n, rows = side.inst, len(feed.names), iter(feed.values.tolist())
        values = (fmi2Real * n)()
        args = inst.array_args(ctypes.c_void_p(inst.slave.component), _vrs(inst, feed.names),
                               values)
        set_real = getattr(side._library[1], inst.C_CALLS["set_real"])

        def set_next(values=values, rows=rows, args=args, set_real=set_real) -> int:
            values[:] = next(rows)
            return set_real(*args)

        calls[role] = (Call(set_next, (), inst, inst.C_CALLS["set_real"]),)
    return calls


def bind(lp: Loop) -> None:
    """Make both sides' calls for their current components (after a (re-)instantiation)."""
    for side in (lp.plant, lp.controller):
        side.bind(lp.out, lp.h)


def initial_exchange(lp: Loop) -> None:
    """Plant outputs -> controller inputs, controller outputs -> plant inputs (once, at t0)."""
    try:
        _run(_exchange(lp, jacobi=False))
    except _CallError as exc:
        raise failure(exc.inst, exc.exc, lp.t0) from None
    check_logged_errors(lp.errors, lp.t0)


def end_conditions(lp: Loop) -> Callable[[int, float], tuple | None]:
    """The end conditions of a run, the one place they are written.

    Returns ``ended(k, t)``, called after row k (at t = t_k) is recorded: ``(n_rows, status,
    message)`` if the run ends there, else None. In order: a non-finite recorded value
    (status "error", row k dropped), the plant's ``contact`` output ("contact"), the plant's
    ``y`` above ``y_max`` ("bound"; rows k kept), a stop asked for by SIGINT or SIGTERM
    ("interrupted", row k kept: :mod:`harness.interrupt`). Works on the output buffers,
    without numpy in the common case (it runs every step).
    """
    plant = lp.plant.inst
    out, data, isfinite = lp.out, lp.data, math.isfinite
    values = memoryview(out).cast("B").cast("d")  # the buffer's doubles, without a copy
    iy = plant.real_outputs.index("y") if "y" in plant.real_outputs else None
    ic = plant.bool_outputs.index("contact") if "contact" in plant.bool_outputs else None
    contact = lp.bool_out if ic is not None else (fmi2Boolean * 1)()  # never true without one
    ic = ic or 0
    y_max = math.inf if lp.y_max is None else lp.y_max
    iy_max = iy if lp.y_max is not None else 0  # y_max needs a "y" output (checked before)
    names = [f"{s.inst.name}.{n}" for s in (lp.plant, lp.controller) for n in s.inst.real_outputs]
    stop = REQUESTED  # SIGINT/SIGTERM within harness.interrupt.stop_on_signals

    def ended(k: int, t: float):
        # A NaN or inf makes the sum non-finite; a memoryview of the buffer is cheaper to sum
        # than the ctypes array or a list copied from it.
        if not isfinite(sum(values)):
            bad = [n for n, x in zip(names, data[k], strict=True) if not isfinite(x)]
            if bad:  # (none only if a sum of huge finite values overflowed)
                return k, "error", f"non-finite value of {', '.join(bad)} at t = {t:.9g} s"
        if contact[ic]:
            y = out[iy] if iy is not None else float("nan")
            return k + 1, "contact", f"ball at the magnet face (y = {y:.6g} m) at t = {t:.9g} s"
        if out[iy_max] > y_max:
            y = out[iy_max]
            return k + 1, "bound", f"y = {y:.6g} m exceeds y_max = {y_max:g} m at t = {t:.9g} s"
        if stop[0]:
            return k + 1, "interrupted", f"interrupted by {signal_name(stop[0])} at t = {t:.9g} s"
        return None

    return ended


def run_loop(lp: Loop, *, jacobi: bool, library=None) -> tuple[int, str, str]:
    """Step from t_0 to t_N; returns (n_rows, status, message), raises FMUFailureError.

    ``library``: a :class:`harness.cloop.LoopLibrary` runs the compiled loop instead (the
    same calls in the same order, the same result: :mod:`harness.cloop`); None: this one.

    Gauss-Seidel: read the plant, set the controller inputs, read the controller, set the
    plant inputs, step both (u_k = f(x_k)). Jacobi: read both, set both, step both (a
    feedthrough controller's output then lags one step: u_k = f(x_{k-1}) for k >= 1; the
    buffers still hold what was read at t_k when the inputs are set).
    The sides must be bound (:func:`bind`) and the initial exchange done.
    """
    if library is not None:  # the engine hook: the compiled loop
        return library.run_loop(lp, jacobi=jacobi)
    return _python_loop(lp, jacobi=jacobi)


def _python_loop(lp: Loop, *, jacobi: bool) -> tuple[int, str, str]:
    """The loop of :func:`run_loop`, in Python."""
    # [inputs]: without any, the exchange is the same calls as ever
    feeds = _feed_calls(lp) if lp.feeds else {}
    exchange = _exchange(lp, jacobi=jacobi, feeds=feeds)
    steps = lp.plant.step + lp.controller.step
    # the time arguments of fmi2DoStep (one, when the sides share it: make_sides)
    clocks = tuple({id(c): c for c in (lp.plant.time, lp.controller.time)}.values())
    row_view, brow_view = np.ctypeslib.as_array(lp.out), np.ctypeslib.as_array(lp.bool_out)
    data, bdata, errors, has_bool = lp.data, lp.bdata, lp.errors, len(lp.bool_out) > 0
    bool_bytes = memoryview(lp.bool_out).cast("B")  # any byte not 0: a true value to record
    ended = end_conditions(lp)
    t0, h, n = lp.t0, lp.h, lp.n
    t, rows = t0, 0
    try:
        for k in range(n + 1):
            t = t0 + k * h  # from k, never accumulated
            for fn, args, inst, name in exchange:
                if (status := fn(*args)) > fmi2Warning:
                    raise _CallError(inst, FMICallException(name, status))
            data[k] = row_view
            if has_bool and any(bool_bytes):  # (a row of false values is there already)
                bdata[k] = brow_view
            rows = k + 1
            if (end := ended(k, t)) is not None:
                return end
            if k == n:  # at t_N the exchange is done, without a step
                break
            for clock in clocks:
                clock.value = t
            for fn, args, inst, name in steps:
                if (status := fn(*args)) > fmi2Warning:
                    raise _CallError(inst, FMICallException(name, status))
            if errors:
                check_logged_errors(errors, t)
    except _CallError as exc:
        raise failure(exc.inst, exc.exc, t) from None
    finally:
        lp.rows = rows
    return n + 1, "ok", ""
