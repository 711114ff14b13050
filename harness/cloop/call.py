"""One run of the compiled loop: a :class:`harness.loop.Loop` described to C, the C loop called,
its end turned into what :func:`harness.loop.run_loop` returns or raises.

The C side (``mbss_loop.c``) gets for each FMU the addresses of its FMI functions, taken from
the library the harness loaded with fmpy (the same handle: nothing is loaded again), its
component, its value references and the addresses of the loop's own buffers: the shared output
buffers of :func:`harness.loop.make_sides` (so that after the run they hold what was last read,
as after the Python loop), the trace arrays of the :class:`~harness.loop.Loop` and the
``[inputs]`` values. Everything that is not the stepping (initialisation, the initial exchange,
the messages) stays in Python; the end messages are made by :func:`harness.loop.end_conditions`,
the one place they are written, from the same buffers.

SIGINT and SIGTERM reach the C loop through :data:`harness.interrupt.STOP_FLAG`, a C int it
reads after every row (set at once, also while the loop runs native FMUs without the GIL):
the run ends there with status ``interrupted``, as the Python loop's would.

Error-status log messages reach Python through the FMU's logger callback; the run's error list
(:class:`ErrorList`, the :class:`harness.session.Session`'s) also sets a C int that the loop reads
after every step, where the Python loop checks its list.
"""

from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi1 import FMICallException

from ..instance import check_logged_errors, failure
from ..interrupt import REQUESTED, STOP_FLAG

__all__ = ["ErrorList", "MbssRun", "MbssSide", "layout_matches", "python_hosted", "run_compiled"]

ABI = 2
_I64, _P, _D = ctypes.c_int64, ctypes.c_void_p, ctypes.c_double
# mbss_run.end
END_OK, END_NONFINITE, END_CONTACT, END_BOUND, END_CALL, END_LOGGED, END_INTERRUPTED = range(7)
_CALLS = ("get_real", "get_boolean", "set_real", "do_step")  # mbss_run.fail_call


class MbssSide(ctypes.Structure):
    """``mbss_side`` of mbss_loop.c."""

    _fields_ = [("component", _P), ("get_real", _P), ("get_boolean", _P), ("set_real", _P),
                ("do_step", _P), ("out_vrs", _P), ("out", _P), ("n_out", _I64),
                ("bool_vrs", _P), ("bool_out", _P), ("n_bool", _I64), ("in_vrs", _P),
                ("in_", _P), ("in_src", _P), ("n_in", _I64), ("feed_vrs", _P), ("feed", _P),
                ("n_feed", _I64)]


class MbssRun(ctypes.Structure):
    """``mbss_run`` of mbss_loop.c."""

    _fields_ = [("abi", ctypes.c_int32), ("fmi_version", ctypes.c_int32),
                ("jacobi", ctypes.c_int32), ("reserved", ctypes.c_int32),
                ("side", MbssSide * 2), ("shared", _P), ("n_shared", _I64),
                ("shared_bool", _P), ("n_shared_bool", _I64), ("data", _P), ("bdata", _P),
                ("t0", _D), ("h", _D), ("n", _I64), ("iy", _I64), ("ic", _I64),
                ("y_max", _D), ("log_flag", _P), ("stop_flag", _P), ("rows", _I64),
                ("k", _I64),
                ("end", ctypes.c_int32), ("fail_side", ctypes.c_int32),
                ("fail_call", ctypes.c_int32), ("fail_status", ctypes.c_int32)]


def layout_matches(info: dict) -> bool:
    """Whether a library's ``describe()`` agrees with these structures."""
    return (info["abi"] == ABI and info["sizeof_run"] == ctypes.sizeof(MbssRun)
            and info["sizeof_side"] == ctypes.sizeof(MbssSide))


class ErrorList(list):
    """The error-status messages of a run (``(instance, text)``), as a list; its ``flag`` (a C
    int) is 1 while the list is not empty, for the compiled loop to read."""

    def __init__(self, *args):
        super().__init__(*args)
        self.flag = ctypes.c_int32(int(len(self) > 0))

    def append(self, item) -> None:
        super().append(item)
        self.flag.value = 1

    def extend(self, items) -> None:
        super().extend(items)
        self.flag.value = int(len(self) > 0)

    def clear(self) -> None:
        super().clear()
        self.flag.value = 0


def python_hosted(inst) -> bool:
    """True for an FMU made by pythonfmu or pythonfmu3 (it runs Python at every call)."""
    return str(inst.md.generationTool or "").startswith("PythonFMU")


def _addr(obj) -> int:
    return ctypes.addressof(obj)


def _vrs(inst, names, keep: list) -> int:
    arr = (ctypes.c_uint * len(names))(*(inst.vars[n].valueReference for n in names))
    keep.append(arr)
    return _addr(arr)


def _inputs(side) -> tuple[list[str], list[int]]:
    """(input names in the order of the set call, their shared-buffer indices), as
    :meth:`harness.loop.Side._write` makes the call: in source order when the inputs take a
    contiguous block of the buffer, else in the inputs' own order."""
    plan, inputs = sorted(side.plan, key=lambda p: p[1]), side.inputs
    first = plan[0][1] if plan else 0
    if len(plan) == len(side.inp) and [i for _, i in plan] == list(range(first,
                                                                         first + len(plan))):
        return [inputs[j] for j, _ in plan], [i for _, i in plan]
    source = dict(plan)
    return list(inputs), [source[j] for j in range(len(inputs))]


def _side(side, feed, keep: list) -> MbssSide:
    """The C description of one bound :class:`harness.loop.Side` (``keep`` holds the arrays)."""
    inst, dll = side.inst, side._library[0]
    fn = {what: ctypes.cast(getattr(dll, name), _P).value for what, name in inst.C_CALLS.items()}
    names, src = _inputs(side)
    s = MbssSide(component=ctypes.c_void_p(inst.slave.component).value, **fn)
    s.out_vrs, s.out, s.n_out = (_vrs(inst, inst.real_outputs, keep), _addr(side.out),
                                 len(side.out))
    s.bool_vrs, s.bool_out, s.n_bool = (_vrs(inst, inst.bool_outputs, keep),
                                        _addr(side.bool_out), len(side.bool_out))
    source = (ctypes.c_int64 * len(src))(*src)
    keep.append(source)
    s.in_vrs, s.in_, s.in_src, s.n_in = (_vrs(inst, names, keep), _addr(side.inp),
                                         _addr(source), len(names))
    if feed is not None:
        values = np.ascontiguousarray(feed.values, dtype=np.float64)
        keep.append(values)
        s.feed_vrs, s.feed, s.n_feed = (_vrs(inst, feed.names, keep), values.ctypes.data,
                                        len(feed.names))
    return s


def _describe(lp, *, jacobi: bool, keep: list) -> MbssRun:
    """The C description of a run of ``lp`` (its sides bound, the initial exchange done)."""
    plant = lp.plant.inst
    for arr in (lp.data, lp.bdata):  # written by C in place: must be what the Loop holds
        if not (arr.flags.c_contiguous and arr.flags.writeable):
            raise ValueError("the compiled loop needs C-contiguous writeable trace arrays")
    r = MbssRun(abi=ABI, fmi_version=plant.FMI_VERSION, jacobi=int(jacobi))
    r.side[0] = _side(lp.plant, lp.feeds.get("plant"), keep)
    r.side[1] = _side(lp.controller, lp.feeds.get("controller"), keep)
    r.shared, r.n_shared = _addr(lp.out), len(lp.out)
    r.shared_bool, r.n_shared_bool = _addr(lp.bool_out), len(lp.bool_out)
    r.data, r.bdata = lp.data.ctypes.data, lp.bdata.ctypes.data
    r.t0, r.h, r.n = lp.t0, lp.h, lp.n
    # the end conditions' own choice of indices (harness.loop.end_conditions)
    r.iy = plant.real_outputs.index("y") if lp.y_max is not None else -1
    r.ic = plant.bool_outputs.index("contact") if "contact" in plant.bool_outputs else -1
    r.y_max = float("inf") if lp.y_max is None else lp.y_max
    flag = getattr(lp.errors, "flag", None)
    if flag is None:
        raise TypeError("the compiled loop needs the run's errors as a harness.cloop.ErrorList")
    flag.value = int(len(lp.errors) > 0)
    r.log_flag = _addr(flag)
    r.stop_flag = _addr(STOP_FLAG)  # SIGINT/SIGTERM (harness.interrupt)
    return r


def run_compiled(lp, *, jacobi: bool, library) -> tuple[int, str, str]:
    """:func:`harness.loop.run_loop` in C: the same result, the same FMUFailureError.

    ``library`` is a :class:`harness.cloop.library.LoopLibrary`. The C call keeps the GIL when
    an FMU runs Python itself (pythonfmu), else releases it for the run.
    """
    from ..loop import end_conditions

    keep: list = []
    r = _describe(lp, jacobi=jacobi, keep=keep)
    hold = python_hosted(lp.plant.inst) or python_hosted(lp.controller.inst)
    end = (library.run_holding_gil if hold else library.run)(ctypes.byref(r))
    lp.rows = r.rows
    if end < 0:
        raise RuntimeError(f"the compiled loop {library.path} refused the run (ABI {ABI})")
    t = lp.t0 + r.k * lp.h  # as the Python loop computes it
    if end == END_CALL:
        side = (lp.plant, lp.controller)[r.fail_side]
        name = side.inst.C_CALLS[_CALLS[r.fail_call]]
        raise failure(side.inst, FMICallException(name, r.fail_status), t)
    if end == END_LOGGED:
        check_logged_errors(lp.errors, t)
        raise RuntimeError("the compiled loop saw a logged error the run's list does not hold")
    if end == END_INTERRUPTED and not REQUESTED[0]:  # the watcher saw it; the handler is next
        REQUESTED[0] = STOP_FLAG.value
    if end in (END_NONFINITE, END_CONTACT, END_BOUND, END_INTERRUPTED):
        found = end_conditions(lp)(r.k, t)
        if found is None:
            raise RuntimeError(f"the compiled loop ended at t = {t:.9g} s (end {end}) where "
                               "the harness's end conditions see no end")
        return found
    return lp.n + 1, "ok", ""
