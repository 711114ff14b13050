"""The numbers of one sweep point, from its :class:`~harness.result.SimulationResult`.

Columns (units m, m/s, A, V, s) after the point index and the varied parameters:

* ``status``, ``message``: the harness's (ok, bound, contact, error) and why it ended;
* ``t_end``: time of the last row; ``final_y``, ``final_v``, ``final_i``, ``final_e``: the
  last row; ``offset``: ``final_y`` minus the set point in force at the end
  (:func:`harness.summary.set_point`: the last ``y_ref`` a scenario's ``[inputs]`` applied,
  else the controller's ``y_op`` as read back);
* ``settling_time``: the 2 % settling time of y as :func:`harness.summary.settling_time`
  defines it (the band is 2 % of the total change ``|y(0) - y(t_end)|`` around the final
  value); NaN if the run did not reach its stop time, or if y entered that band only in the
  last tenth of the run (still moving at the end: not settled);
* ``overshoot``: the largest excursion of y past its final value, on the side opposite the
  start, as a fraction of ``|y(0) - y(t_end)|`` (0 for a monotone response; NaN if the run did
  not complete or y did not move);
* ``swings``: how many times y crosses from one side of its final value to the other by more
  than that 2 % band (0: no oscillation; NaN if the run did not complete or y did not move);
* ``peak_e``, ``peak_i``: ``max |e|``, ``max |i|`` over the run;
* ``effort``: ``integral of (e - e_op)^2 dt`` [V^2 s] over the run, exact for the
  zero-order-held voltage (row k's e is applied over ``[t_k, t_k + h]``);
* ``wall_s``: seconds the point took in the worker (run plus these metrics).
"""

from __future__ import annotations

import math

import numpy as np

from ..result import SimulationResult
from ..summary import set_point, settling_time

__all__ = ["METRICS", "SETTLED_FRACTION", "point_metrics"]

METRICS = ("status", "message", "t_end", "final_y", "final_v", "final_i", "final_e", "offset",
           "settling_time", "overshoot", "swings", "peak_e", "peak_i", "effort",
           "wall_s")  # fmt: skip
#: A settling time later than this fraction of the run means "not settled" (NaN).
SETTLED_FRACTION = 0.9
_NAN = math.nan


def point_metrics(result: SimulationResult, *, wall_s: float) -> dict[str, object]:
    """The :data:`METRICS` of one run, as a dict (floats, NaN where undefined)."""
    arr, names = result.array, result.names
    controller = result.parameters.get("controller", {})
    row: dict[str, object] = {"status": result.status,
                              "message": " ".join(result.message.split())}
    row["t_end"] = result.end_time
    for name in ("y", "v", "i", "e"):
        row[f"final_{name}"] = result.final(name) if name in names and len(arr) else _NAN
    target = set_point(result)
    row["offset"] = row["final_y"] - (_NAN if target is None else target)
    row["settling_time"], row["overshoot"], row["swings"] = _settling(result)
    for name in ("e", "i"):
        row[f"peak_{name}"] = float(np.max(np.abs(arr[name]))) if len(arr) else _NAN
    row["effort"] = _effort(result, controller.get("e_op", _NAN))
    row["wall_s"] = wall_s
    return row


def _settling(result: SimulationResult) -> tuple[float, float, float]:
    """Settling time [s], overshoot (fraction) and swings of y (NaN if undefined)."""
    arr = result.array
    if not result.complete or "y" not in result.names or len(arr) < 2:
        return _NAN, _NAN, _NAN
    t, y = arr["time"], arr["y"]
    change = y[0] - y[-1]
    if change == 0:
        return _NAN, _NAN, _NAN
    ts = settling_time(t, y)
    if ts > t[0] + SETTLED_FRACTION * (t[-1] - t[0]):
        ts = _NAN
    past = np.max((y[-1] - y) * math.copysign(1.0, change))  # beyond the final value
    side = np.sign(y - y[-1])[np.abs(y - y[-1]) > 0.02 * abs(change)]
    swings = float(np.count_nonzero(side[1:] != side[:-1]))
    return float(ts), max(0.0, float(past)) / float(abs(change)), swings


def _effort(result: SimulationResult, e_op: float) -> float:
    """Sum over applied steps of (e_k - e_op)^2 h; the last row's e is never applied."""
    arr = result.array
    if "e" not in result.names or len(arr) < 2:
        return 0.0 if len(arr) else _NAN
    du = arr["e"][:-1] - e_op
    return float(np.dot(du, du) * result.step)
