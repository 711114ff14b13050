"""The stepping loop of the harness: initialisation, the initial exchange, Gauss-Seidel or Jacobi.

Semantics (harness/CONTRACT.md, "Sampled-data semantics of the harness"):

* grid t_k = t0 + k h, k = 0..N, N = round((stop - t0)/h), computed from k (never t += h);
* initialisation: setupExperiment(t0, stop), enterInitializationMode, parameters set by name
  with the FMU's type, exitInitializationMode, then one initial exchange (plant outputs ->
  controller inputs, controller outputs -> plant inputs);
* ``gauss-seidel``: at t_k read the plant, set the controller inputs, read the controller,
  set the plant inputs, step both; ``jacobi``: read both, then set both, then step both;
* row k records the plant outputs and the controller outputs as read at t_k; at t_N the same
  exchange is done without a step;
* the end conditions (:func:`end_conditions`, the one place they are written): a non-finite
  value ends the run with status "error", a contact with "contact", y > y_max with "bound";
  an FMU error, discard or error-status log message ends it with "error".

The loop is deliberately lean. Each FMU is a :class:`Side`: its Real outputs are a slice of one
buffer shared by both FMUs (so a row is recorded with one copy), its connected inputs are one
buffer, and per step it makes one ``fmi2GetReal`` (plus one ``fmi2GetBoolean`` if it has Boolean
outputs), one ``fmi2SetReal`` (plus one for the scenario's ``[inputs]`` that drive it, if any:
see :mod:`harness.inputs`) and one ``fmi2DoStep``, bound once per run (:meth:`Side.bind`) as plain
ctypes calls whose status is checked here (fmpy's wrappers add two Python frames per call).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Boolean, fmi2Real, fmi2True, fmi2ValueReference, fmi2Warning

from harness.instance import Instance, call, check_logged_errors, failure
from harness.scenario import Scenario
from harness.wiring import Connection

__all__ = ["Loop", "Side", "end_conditions", "initial_exchange", "initialise", "make_sides",
           "run_loop"]

_C_ARGS = {  # the four calls of the loop, with their C signatures (status fmi2Status = int)
    "fmi2GetReal": (ctypes.c_void_p, ctypes.POINTER(fmi2ValueReference), ctypes.c_size_t,
                    ctypes.POINTER(fmi2Real)),
    "fmi2GetBoolean": (ctypes.c_void_p, ctypes.POINTER(fmi2ValueReference), ctypes.c_size_t,
                       ctypes.POINTER(fmi2Boolean)),
    "fmi2SetReal": (ctypes.c_void_p, ctypes.POINTER(fmi2ValueReference), ctypes.c_size_t,
                    ctypes.POINTER(fmi2Real)),
    "fmi2DoStep": (ctypes.c_void_p, fmi2Real, fmi2Real, fmi2Boolean),
}


class _CallError(Exception):
    """A loop call of ``inst`` returned a status above fmi2Warning (``exc`` says which)."""

    def __init__(self, inst: Instance, exc: FMICallException):
        super().__init__(str(exc))
        self.inst, self.exc = inst, exc


def _c_function(dll, name: str):
    """A fresh ctypes function object of ``name`` (fmpy's own objects stay untouched)."""
    fn = dll[name]
    fn.argtypes, fn.restype = _C_ARGS[name], ctypes.c_int
    return fn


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
        Its connected Real inputs (:attr:`inputs`) as last written.
    plan : list of (int, int)
        ``(j, i)``: ``inp[j]`` takes the shared output buffer's ``i``-th value at each exchange.
    read, write, step : callable
        Bound by :meth:`bind` for the current fmi2 component: ``read()`` gets the outputs into
        ``out`` / ``bool_out``, ``write()`` copies the plan into ``inp`` and sets the inputs,
        ``step(t, h)`` is ``fmi2DoStep``. They raise ``_CallError`` on a status above
        fmi2Warning (warnings stay in the FMU's log).
    """

    inst: Instance
    out: ctypes.Array
    bool_out: ctypes.Array
    inp: ctypes.Array
    inputs: tuple = ()  # the names of inp: the connected Real inputs
    plan: list = field(default_factory=list)
    read: Callable[[], None] = None
    write: Callable[[], None] = None
    step: Callable[[float, float], None] = None
    _functions: tuple = ()  # (the library, its four loop functions), made once per library

    def bind(self, shared_out: ctypes.Array) -> None:
        """Bind :attr:`read`, :attr:`write` and :attr:`step` to the instance's component."""
        inst, dll, comp = self.inst, self.inst.slave.dll, self.inst.slave.component
        if not self._functions or self._functions[0] is not dll:
            self._functions = (dll, tuple(_c_function(dll, name) for name in _C_ARGS))
        get_real, get_bool, set_real, do_step = self._functions[1]
        out, n_out, out_vr = self.out, len(self.out), _vrs(inst, inst.real_outputs)
        bout, n_bool, bool_vr = self.bool_out, len(self.bool_out), _vrs(inst, inst.bool_outputs)
        inp, n_in, in_vr, plan = self.inp, len(self.inp), _vrs(inst, self.inputs), self.plan

        def fail(name: str, status: int):
            raise _CallError(inst, FMICallException(name, status))

        def read() -> None:
            if (s := get_real(comp, out_vr, n_out, out)) > fmi2Warning:
                fail("fmi2GetReal", s)
            if n_bool and (s := get_bool(comp, bool_vr, n_bool, bout)) > fmi2Warning:
                fail("fmi2GetBoolean", s)

        def write() -> None:
            for j, i in plan:
                inp[j] = shared_out[i]
            if n_in and (s := set_real(comp, in_vr, n_in, inp)) > fmi2Warning:
                fail("fmi2SetReal", s)

        def step(t: float, h: float) -> None:
            if (s := do_step(comp, t, h, fmi2True)) > fmi2Warning:
                fail("fmi2DoStep", s)

        self.read, self.write, self.step = read, write, step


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
    bool_out = (fmi2Boolean * sum(n_bool.values()))()
    first = {"plant": 0, "controller": n_real["plant"]}  # offset of each FMU in `out`
    # the connected inputs, in model-description order; the others keep their start values
    # (or are driven by the scenario's [inputs], with a call of their own)
    fed = {(c.dst_role, c.dst) for c in conns}
    inputs = {r: tuple(n for n in i.real_inputs if (r, n) in fed) for r, i in insts.items()}
    bfirst = {"plant": 0, "controller": n_bool["plant"]}
    sides = {
        role: Side(
            inst=inst,
            out=(fmi2Real * n_real[role]).from_buffer(out, ctypes.sizeof(fmi2Real) * first[role]),
            bool_out=(fmi2Boolean * n_bool[role]).from_buffer(
                bool_out, ctypes.sizeof(fmi2Boolean) * bfirst[role]),
            inp=(fmi2Real * len(inputs[role]))(),
            inputs=inputs[role],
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
    bdata: np.ndarray  # (N+1, n_bool_out_plant + n_bool_out_controller) int32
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

    Raises FMUFailureError for a failed call or an error-status log message.
    """
    t0, stop = scenario.start_time, scenario.stop_time
    specs = {"plant": scenario.plant, "controller": scenario.controller}
    for inst in insts.values():
        call(inst, t0, inst.setup, t0, stop)
    for inst in insts.values():
        call(inst, t0, inst.slave.enterInitializationMode)
        inst.initialized = True
    for role, inst in insts.items():
        call(inst, t0, inst.set_parameters, specs[role].parameters)
    for role, feed in feeds.items():  # [inputs] at t0: an FMU may design from them
        inst = insts[role]
        vrs = [inst.vars[name].valueReference for name in feed.names]
        call(inst, t0, inst.slave.setReal, vrs, [float(x) for x in feed.values[0]])
    for inst in insts.values():
        call(inst, t0, inst.slave.exitInitializationMode)
    # Design errors are logged with fmi2Error while exitInitializationMode returns OK.
    check_logged_errors(errors, t0)


def initial_exchange(lp: Loop) -> None:
    """Plant outputs -> controller inputs, controller outputs -> plant inputs (once, at t0)."""
    try:
        lp.plant.read()
        lp.controller.write()
        lp.controller.read()
        lp.plant.write()
    except _CallError as exc:
        raise failure(exc.inst, exc.exc, lp.t0) from None
    check_logged_errors(lp.errors, lp.t0)


def _fed_write(side: Side, feed) -> Callable[[], None]:
    """``side.write`` preceded by one fmi2SetReal of the next grid row of ``feed`` (it is
    called once per t_k, k = 0, 1, ...); ``side.write`` itself when nothing is fed."""
    write = side.write
    if feed is None:
        return write
    inst, rows = side.inst, iter(feed.values.tolist())
    vrs, set_real = [inst.vars[n].valueReference for n in feed.names], inst.slave.setReal

    def fed_write() -> None:
        try:
            set_real(vrs, next(rows))
        except FMICallException as exc:
            raise _CallError(inst, exc) from None
        write()

    return fed_write


def end_conditions(lp: Loop) -> Callable[[int, float], tuple | None]:
    """The end conditions of a run, the one place they are written.

    Returns ``ended(k, t)``, called after row k (at t = t_k) is recorded: ``(n_rows, status,
    message)`` if the run ends there, else None. In order: a non-finite recorded value
    (status "error", row k dropped), the plant's ``contact`` output ("contact"), the plant's
    ``y`` above ``y_max`` ("bound"; rows k kept). Works on the output buffers, without numpy
    in the common case (it runs every step).
    """
    plant = lp.plant.inst
    out, data, isfinite = lp.out, lp.data, math.isfinite
    iy = plant.real_outputs.index("y") if "y" in plant.real_outputs else None
    ic = plant.bool_outputs.index("contact") if "contact" in plant.bool_outputs else None
    contact = lp.bool_out if ic is not None else (fmi2Boolean * 1)()  # never true without one
    ic = ic or 0
    y_max = math.inf if lp.y_max is None else lp.y_max
    iy_max = iy if lp.y_max is not None else 0  # y_max needs a "y" output (checked before)
    names = [f"{s.inst.name}.{n}" for s in (lp.plant, lp.controller) for n in s.inst.real_outputs]

    def ended(k: int, t: float):
        if not isfinite(sum(out)):  # a NaN or inf makes the sum non-finite
            bad = [n for n, x in zip(names, data[k], strict=True) if not isfinite(x)]
            if bad:  # (none only if a sum of huge finite values overflowed)
                return k, "error", f"non-finite value of {', '.join(bad)} at t = {t:.9g} s"
        if contact[ic]:
            y = out[iy] if iy is not None else float("nan")
            return k + 1, "contact", f"ball at the magnet face (y = {y:.6g} m) at t = {t:.9g} s"
        if out[iy_max] > y_max:
            y = out[iy_max]
            return k + 1, "bound", f"y = {y:.6g} m exceeds y_max = {y_max:g} m at t = {t:.9g} s"
        return None

    return ended


def run_loop(lp: Loop, *, jacobi: bool) -> tuple[int, str, str]:
    """Step from t_0 to t_N; returns (n_rows, status, message), raises FMUFailureError.

    Gauss-Seidel: read the plant, set the controller inputs, read the controller, set the
    plant inputs, step both (u_k = f(x_k)). Jacobi: read both, set both, step both (a
    feedthrough controller's output then lags one step: u_k = f(x_{k-1}) for k >= 1).
    The sides must be bound and the initial exchange done.
    """
    plant, controller = lp.plant, lp.controller
    p_read, p_write, p_step = plant.read, plant.write, plant.step
    c_read, c_write, c_step = controller.read, controller.write, controller.step
    if lp.feeds:  # [inputs]: without any, the loop below is the same as ever
        p_write = _fed_write(plant, lp.feeds.get("plant"))
        c_write = _fed_write(controller, lp.feeds.get("controller"))
    row_view, brow_view = np.ctypeslib.as_array(lp.out), np.ctypeslib.as_array(lp.bool_out)
    data, bdata, errors, has_bool = lp.data, lp.bdata, lp.errors, len(lp.bool_out) > 0
    ended = end_conditions(lp)
    t0, h, n = lp.t0, lp.h, lp.n
    t, rows = t0, 0
    try:
        for k in range(n + 1):
            t = t0 + k * h  # from k, never accumulated
            p_read()
            if jacobi:  # read everything before any input is set
                c_read()
            c_write()
            if not jacobi:  # the controller output now sees x_k (feedthrough)
                c_read()
            # (Jacobi: the buffers still hold what was read at t_k, before any set.)
            p_write()
            data[k] = row_view
            if has_bool:
                bdata[k] = brow_view
            rows = k + 1
            if (end := ended(k, t)) is not None:
                return end
            if k == n:  # at t_N the exchange is done, without a step
                break
            p_step(t, h)
            c_step(t, h)
            if errors:
                check_logged_errors(errors, t)
    except _CallError as exc:
        raise failure(exc.inst, exc.exc, t) from None
    finally:
        lp.rows = rows
    return n + 1, "ok", ""

