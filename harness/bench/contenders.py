"""The contenders of ``mbss bench`` that drive the FMUs through the harness's own session.

Each contender is a :class:`Contender`: its name, the reference its trace is judged against
(None for a floor, which records nothing) and ``prepare(case) -> Job``. A :class:`Job` is what
one repeat times: ``run()`` is timed, ``trace()`` (untimed, after it) returns the recorded
``{signal: values on the grid}``. Everything a job needs that is not the co-simulation itself
(resetting and initialising the FMUs for the loops that step them by hand, building an engine's
execution) is done by ``prepare``, untimed.

Here: the mbss harness (:meth:`harness.session.Session.run`, Gauss-Seidel and Jacobi), a naive
fmpy loop (fmpy's per-variable ``getReal``/``setReal``, what a first host looks like), and the
floors (what the FMUs cost when the harness does nothing else): ``fmi2DoStep`` of both FMUs
only, and an empty ``fmi2GetReal``/``fmi2SetReal`` (no variable), through the same ctypes
calls as the harness's loop. The other engines and the FMU-free loops: :mod:`.external`.
"""

from __future__ import annotations

import ctypes
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from fmpy.fmi2 import fmi2Real, fmi2ValueReference

from ..loop import c_library
from .cases import SIGNALS, Case

__all__ = ["Contender", "Job", "harness_contenders", "naive_loop", "native_contenders"]


@dataclass
class Job:
    """One timed repeat of a contender.

    Attributes
    ----------
    run : callable
        The timed part.
    trace : callable
        After ``run``: ``{signal: ndarray}`` on the grid (prefix), or None for a floor.
    units : int
        How many units ``run`` did (communication steps, or FMI calls for a per-call floor).
    close : callable
        Frees what ``prepare`` opened (untimed).
    """

    run: Callable[[], None]
    trace: Callable[[], dict | None]
    units: int
    close: Callable[[], None] = lambda: None


@dataclass(frozen=True)
class Contender:
    """A way to run the case's closed loop.

    ``reference`` names the case's reference its trace is compared with (None: a floor);
    ``requires`` the modules it imports (it is skipped, with a line saying so, if one is not
    installed); ``unit`` is what its time is divided by ("step" or "call").
    """

    name: str
    reference: str | None
    prepare: Callable[[Case], Job]
    requires: tuple[str, ...] = ()
    unit: str = "step"
    native: bool = False  # runs on the native FMUs (Case.native)


def _columns(rows: np.ndarray, names) -> dict:
    return {name: rows[:, j] for j, name in enumerate(names) if name in SIGNALS}


def _mbss(algorithm: str, engine: str = "python") -> Callable[[Case], Job]:
    def prepare(case: Case) -> Job:
        out = {}

        def run() -> None:
            out["result"] = case.session.run(algorithm=algorithm, engine=engine)

        def trace() -> dict:
            result = out["result"]
            if not result.ok or result.engine != engine:
                raise RuntimeError(f"mbss {algorithm} on {case.name} ({result.engine} loop, "
                                   f"{engine} asked): {result.message}")
            return {s: result[s] for s in SIGNALS}

        return Job(run, trace, case.n)

    return prepare


def naive_loop(lp) -> np.ndarray:
    """Gauss-Seidel with fmpy's per-variable calls; rows of the Real outputs, plant first.

    ``lp`` is a :class:`harness.loop.Loop` after :meth:`Session.prepare` (default wiring:
    controller inputs from plant outputs, plant inputs from controller outputs).
    """
    plant, ctrl = lp.plant.inst, lp.controller.inst
    ps, cs = plant.slave, ctrl.slave
    vr = {(r, n): i.vars[n].valueReference for r, i in (("p", plant), ("c", ctrl)) for n in i.vars}
    p_real, c_real, p_bool = plant.real_outputs, ctrl.real_outputs, plant.bool_outputs
    n_p = len(p_real)  # a plan's source index counts the plant's Real outputs first
    if any(i >= n_p for _, i in lp.controller.plan) or any(i < n_p for _, i in lp.plant.plan):
        raise ValueError("the naive loop supports the default plant <-> controller wiring only")
    # a plan's input index counts the side's connected inputs (Side.inputs)
    c_conn = [(lp.controller.inputs[j], i) for j, i in lp.controller.plan]
    p_conn = [(lp.plant.inputs[j], i - n_p) for j, i in lp.plant.plan]
    rows = []
    for k in range(lp.n + 1):
        t = lp.t0 + k * lp.h
        x = [ps.getReal([vr["p", n]])[0] for n in p_real]
        for n in p_bool:
            ps.getBoolean([vr["p", n]])
        for name, i in c_conn:
            cs.setReal([vr["c", name]], [x[i]])
        u = [cs.getReal([vr["c", n]])[0] for n in c_real]
        for name, i in p_conn:
            ps.setReal([vr["p", name]], [u[i]])
        rows.append(x + u)
        if k == lp.n:
            break
        ps.doStep(t, lp.h)
        cs.doStep(t, lp.h)
    return np.array(rows)


def _naive(case: Case) -> Job:
    lp, out = case.session.prepare(algorithm="gauss-seidel"), {}

    def run() -> None:
        out["rows"] = naive_loop(lp)

    names = (*lp.plant.inst.real_outputs, *lp.controller.inst.real_outputs)
    return Job(run, lambda: _columns(out["rows"], names), case.n)


def _do_step_only(case: Case) -> Job:
    """Both FMUs' fmi2DoStep, the loop's own calls, nothing exchanged (the FMUs' own cost)."""
    lp = case.session.prepare()
    steps, clocks = lp.plant.step + lp.controller.step, (lp.plant.time, lp.controller.time)

    def run() -> None:
        for k in range(lp.n):
            for clock in clocks:
                clock.value = lp.t0 + k * lp.h
            for fn, args, _, name in steps:
                if fn(*args) > 1:
                    raise RuntimeError(f"{name} failed in the doStep floor")

    return Job(run, lambda: None, case.n)


def _empty_get_set(case: Case) -> Job:
    """fmi2GetReal and fmi2SetReal of no variable on both FMUs: the price of one FMI call."""
    lp, calls = case.session.prepare(), []
    vr, value = (fmi2ValueReference * 1)(), (fmi2Real * 1)()
    for side in (lp.plant, lp.controller):
        lib, comp = c_library(side.inst.slave.dll), ctypes.c_void_p(side.inst.slave.component)
        none = ctypes.c_size_t(0)
        calls += [(lib.fmi2GetReal, (comp, vr, none, value)),
                  (lib.fmi2SetReal, (comp, vr, none, value))]

    def run() -> None:
        for _ in range(lp.n):
            for fn, args in calls:
                fn(*args)

    return Job(run, lambda: None, len(calls) * case.n)


def harness_contenders() -> list[Contender]:
    """The contenders of this module, in the order of the report."""
    return [
        Contender("mbss gauss-seidel", "gauss-seidel", _mbss("gauss-seidel")),
        Contender("mbss jacobi", "jacobi", _mbss("jacobi")),
        Contender("mbss compiled loop, gauss-seidel", "gauss-seidel",
                  _mbss("gauss-seidel", "compiled")),
        Contender("naive fmpy loop (per-variable get/set)", "gauss-seidel", _naive),
        Contender("floor: fmi2DoStep of both FMUs only", None, _do_step_only),
        Contender("floor: one empty fmi2GetReal/SetReal", None, _empty_get_set, unit="call"),
    ]


def native_contenders(engines: list[Contender]) -> list[Contender]:
    """The contenders on the native FMUs: the compiled and the Python loop of mbss, and the
    engines among ``engines`` (libcosim, Ecos) on the same native FMU files."""
    on = " on native FMUs"
    return [
        Contender("mbss compiled loop, gauss-seidel" + on, "gauss-seidel",
                  _mbss("gauss-seidel", "compiled"), native=True),
        Contender("mbss python loop, gauss-seidel" + on, "gauss-seidel", _mbss("gauss-seidel"),
                  native=True),
        *(dataclasses.replace(c, name=c.name + on, native=True) for c in engines),
    ]
