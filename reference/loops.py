"""The two loops a reference records: the sampled-data loop and the continuous-time loop.

:func:`simulate_sampled` is the harness's loop as harness/CONTRACT.md specifies it
("Sampled-data semantics of the harness"), written from the contract alone;
:func:`simulate_continuous` is the continuous-time loop (the paper's Simulink semantics) at the
same time points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.integrate

from . import models
from .errors import ContactError, DivergenceError
from .scenario import Scenario

__all__ = ["CT_ATOL", "CT_RTOL", "Trajectory", "simulate_continuous", "simulate_sampled"]

CT_RTOL = 1e-11
CT_ATOL = 1e-14


@dataclass(frozen=True)
class Trajectory:
    """A simulated run: ``data`` is a structured array (time first, then the signals)."""

    data: np.ndarray
    status: str  # "ok", "bound" or "contact" (reference.schema.STATUSES)


def _structured(rows: np.ndarray, names) -> np.ndarray:
    out = np.empty(len(rows), dtype=[(n, np.float64) for n in ("time", *names)])
    for j, n in enumerate(("time", *names)):
        out[n] = rows[:, j]
    return out


def _check_state(sc: Scenario, t: float, x: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(x)):
        raise DivergenceError(f"scenario {sc.name!r}: {what} state non-finite at t = {t!r}: {x}; "
                              "add a [bounds] y_max")
    if x[0] <= sc.plant.y_min:
        raise ContactError(f"scenario {sc.name!r}: {what} trajectory reaches the magnet face, "
                           f"y = {float(x[0])!r} <= y_min = {sc.plant.y_min!r} at t = {t!r}; the "
                           "reference models contact only as a hit from free flight of "
                           f"MaglevPlant, not here ({sc.plant.fmu})")


def simulate_sampled(sc: Scenario) -> Trajectory:
    """The exact sampled-data loop of the harness (harness/CONTRACT.md), on the full grid.

    Columns: time, y, v, i, contact (0 or 1), then the controller outputs.
    """
    plant, ctrl = sc.plant, sc.controller
    idx = list(ctrl.inputs)
    delayed = sc.algorithm == "jacobi" and ctrl.feedthrough
    s, z, xin_prev, contact = plant.initial_state(), ctrl.initial_state(), None, False
    ext_prev, n_ext = None, len(sc.inputs)
    rows = np.empty((sc.n_steps + 1, 1 + len(sc.signals)))
    status = "ok"
    for k in range(sc.n_steps + 1):
        t = sc.start_time + k * sc.step
        x = plant.output(s)
        if not contact:
            _check_state(sc, t, x, "sampled")
        xin, ext = x[idx], sc.inputs_at(t)  # [inputs]: the values held over [t_k, t_k + h]
        # jacobi: the e read at t_k was computed from the inputs set at t_{k-1}
        late = delayed and k > 0
        e, extra = ctrl.output(z, xin_prev if late else xin, ext_prev if late else ext)
        rows[k, 0], rows[k, 1:4], rows[k, 4], rows[k, 5] = t, x, float(contact), e
        rows[k, 6:6 + len(extra)] = extra
        if n_ext:
            rows[k, 6 + len(extra):] = list(ext.values())
        if contact or x[0] > sc.y_max:
            status = "contact" if contact else "bound"
            break
        if k == sc.n_steps:
            break
        (s, contact), z = plant.step(s, e, ext.get("plant.f_d", 0.0)), ctrl.step(z, e, xin, ext)
        xin_prev, ext_prev = xin, ext
    return Trajectory(_structured(rows[: k + 1], sc.signals), status)


def _solve(sc: Scenario, rhs, span, w0, times, event, what: str):
    """One solve_ivp of the continuous loop; ``event`` is made terminal."""

    def terminal_event(t, w):
        return event(t, w)

    terminal_event.terminal = True
    sol = scipy.integrate.solve_ivp(rhs, span, w0, method="DOP853", t_eval=times, rtol=CT_RTOL,
                                    atol=CT_ATOL, events=terminal_event)
    if not sol.success:
        raise DivergenceError(f"scenario {sc.name!r}: continuous-time solve ({what}) failed: "
                              f"{sol.message}")
    return sol


class _ContinuousLoop:
    """The loop with e = f(x(t)): free flight (state [s, z]) and held at the face ([i, z])."""

    def __init__(self, sc: Scenario):
        self.sc, self.plant, self.ctrl = sc, sc.plant, sc.controller
        self.idx, self.nz = list(sc.controller.inputs), sc.controller.n_state

    def initial(self) -> np.ndarray:
        z0 = self.ctrl.initial_state()
        s0 = self.plant.initial_state()
        return s0 if z0 is None else np.concatenate([s0, z0])

    def free(self, w, t=0.0):  # w = [plant state (3), controller state (nz)] -> (x, e, extra)
        x = self.plant.output(w[:3])
        return (x, *self.ctrl.output(w[3:] if self.nz else None, x[self.idx],
                                     self.sc.inputs_at(t)))

    def held(self, w, t=0.0):  # w = [i, controller state (nz)]
        x = np.array([self.plant.y_min, 0.0, w[0]])
        return (x, *self.ctrl.output(w[1:] if self.nz else None, x[self.idx],
                                     self.sc.inputs_at(t)))

    def rhs_free(self, t, w):
        x, e, _ = self.free(w, t)
        ext = self.sc.inputs_at(t)
        ds = self.plant.deriv(w[:3], e, ext.get("plant.f_d", 0.0))
        if self.nz:
            return np.concatenate([ds, self.ctrl.deriv(w[3:], e, x[self.idx], ext)])
        return ds

    def rhs_held(self, t, w):
        x, e, _ = self.held(w, t)
        di = [self.plant.held_current_deriv(w[0], e)]
        if self.nz:
            return np.concatenate([di, self.ctrl.deriv(w[1:], e, x[self.idx],
                                                       self.sc.inputs_at(t))])
        return np.array(di)

    def face(self, t, w):
        return self.plant.output(w[:3])[0] - self.plant.y_min

    def release(self, t, w):
        f_d = self.sc.inputs_at(t).get("plant.f_d", 0.0)
        return abs(w[0]) - models.release_current(self.plant.params, f_d)


def simulate_continuous(sc: Scenario, times: np.ndarray) -> np.ndarray:
    """The continuous-time loop (e = f(x(t)), observer continuous) evaluated at ``times`` (s).

    Free flight until y reaches y_min; from there the ball is held (y = y_min, v = 0) and only
    the current (and the estimate) evolve, as in the plant FMU.  Same columns as
    :func:`simulate_sampled`.
    """
    loop, name = _ContinuousLoop(sc), sc.name
    w0 = loop.initial()
    if len(times) == 1:
        return _ct_rows(sc, loop, times, [w0[None, :]], 0)
    sol = _solve(sc, loop.rhs_free, (times[0], times[-1]), w0, times, loop.face, "free flight")
    if sol.status != 1:
        return _ct_rows(sc, loop, times, [sol.y.T], 0)
    t_c, w_c = float(sol.t_events[0][0]), sol.y_events[0][0]
    if sc.plant.linear:
        raise ContactError(f"scenario {name!r}: continuous-time ball reaches y_min at t = {t_c!r}"
                           f"; contact of {sc.plant.fmu} is not modelled by the reference")
    if loop.release(t_c, w_c) <= 0:
        raise ContactError(f"scenario {name!r}: continuous-time ball touches the face at t = "
                           f"{t_c!r} and is released at once: not modelled")
    rest = times[len(sol.t):]
    h0 = np.concatenate([[w_c[2]], w_c[3:]])
    sol2 = _solve(sc, loop.rhs_held, (t_c, rest[-1]), h0, rest, loop.release, "held at the face")
    if sol2.status == 1:
        raise ContactError(f"scenario {name!r}: continuous-time ball released from the face at "
                           f"t = {float(sol2.t_events[0][0])!r}: release is not modelled")
    return _ct_rows(sc, loop, times, [sol.y.T, sol2.y.T], len(rest))


def _ct_rows(sc: Scenario, loop: _ContinuousLoop, times, states, held_rows: int) -> np.ndarray:
    rows = np.empty((len(times), 1 + len(sc.signals)))
    n_free = len(times) - held_rows
    for k, t in enumerate(times):
        is_held = k >= n_free
        w = states[1][k - n_free] if is_held else states[0][k]
        x, e, extra = (loop.held if is_held else loop.free)(w, t)
        if not is_held:
            _check_state(sc, t, x, "continuous-time")
        rows[k, 0], rows[k, 1:4], rows[k, 4], rows[k, 5] = t, x, float(is_held), e
        rows[k, 6:6 + len(extra)] = extra
        rows[k, 6 + len(extra):] = list(sc.inputs_at(t).values())
    return _structured(rows, sc.signals)
